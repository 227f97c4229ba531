"""Virtual links: the camera motions that leave the features unchanged, the kernel of L (course 001,
"Classification of the vision-based tasks").

A task s - s* = 0 links the camera to the scene the way a mechanical joint
links two bodies: the motions it leaves free are the twists v with
ds/dt = L v = 0, the kernel S* = Ker L(s*). Its dimension N is the **class**
of the virtual link; the k features fix 6 - N degrees of freedom, and they
are redundant when k > 6 - N. The course's table names the classes by the
numbers of free translations T and rotations R (``COURSE_LINKS``): a point
(x, y) is a link of class 4, *linear annular* (T = 1, R = 3): the camera may
slide along the line of sight and turn about any axis through the point;
a sphere's image is a *bearing* (R = 3: the rotations about its centre); four
points are *rigid* (N = 0).

``virtual_link(L, cMo)`` computes it from one SVD of L. The rank of L is the
number of singular values above ``RTOL`` times the largest, ViSP's vpServo
threshold (it inverts L with a pseudo-inverse that drops the singular values
below 1e-6 of the largest): the kernel is exactly the set of motions that
ViSP's law leaves free. The basis is then made canonical, so that it reads:

1. the pure translations of the kernel (w = 0) come first, their directions
   turned towards the camera axes (the axis the subspace is closest to first);
2. the rest of the kernel, orthogonal to them, is split by the SVD of its
   rotation block: its columns are unit twists whose angular parts are
   mutually orthogonal, ordered from the axis that passes closest to the
   camera centre; equal singular values (a point's two rotations
   perpendicular to the line of sight) are turned towards the camera axes.

The basis stays orthonormal (with the plain Euclidean product on
(vx, vy, vz, wx, wy, wz): metres and radians mixed, the same units as L).
Each of its twists (v, w) is described as a screw (``Screw``): a
translation along v / |v| when w = 0, else a rotation about the axis of
direction w / |w| through p = w x v / |w|^2 (its point closest to the camera
centre), of pitch h = w . v / |w|^2, with v = p x w + h w; in the camera
frame and, given cMo, in the target frame.

The kernel is that of the linearisation at s*: a motion in it changes s to
second order only. For a circle parallel to the image and centred on the
optical axis the two tilts are in it (rank L = 3, class 3) although only the
rotation about the disc's axis leaves the image exactly unchanged.

>>> from vsdemo.features.points import point_interaction
>>> link = virtual_link(point_interaction(np.array([[0.0, 0.0]]), np.array([0.75])), centre_c=[0, 0, 0.75],
...                     centre_name="the point")
>>> link.dimension, link.name
(4, 'linear annular')
>>> link.summary
'virtual link of class 4 (linear annular): translation along the line of sight, 3 rotations about the point'
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
from numpy.typing import ArrayLike

from .base import Array, Task

#: singular values of L below RTOL times the largest count as zero (ViSP's vpServo pseudo-inverse threshold)
RTOL = 1e-6
#: a unit kernel twist whose angular part is below this norm is a pure translation
PURE_TRANSLATION = 1e-9
#: singular values of the rotation block within this relative distance are one cluster (their axes are turned
#: towards the camera axes)
SAME_SINGULAR_VALUE = 1e-6
#: two directions closer than this angle (rad) are the same direction; two points closer than this times the
#: scene's size (m) are the same point
SAME = 1e-6

#: the course's table of links: (free translations T, free rotations R) -> name; the class is T + R
COURSE_LINKS: dict[tuple[int, int], str] = {
    (0, 0): "rigid", (1, 0): "prismatic", (0, 1): "rotary", (1, 1): "sliding pivot", (2, 1): "plane-to-plane",
    (0, 3): "bearing", (2, 2): "linear rectilinear", (1, 3): "linear annular", (2, 3): "point",
}

_AXES = np.eye(3)
_AXIS_NAMES = ("x", "y", "z")


def _vector(v: ArrayLike) -> str:
    """A vector in words: (0.12, -0.5, 1) with three significant digits, no negative zeros."""
    return "(" + ", ".join(f"{float(c) + 0.0:.3g}" for c in np.round(np.asarray(v, dtype=float), 12)) + ")"


def _oriented(d: Array) -> Array:
    """The direction d or -d, whichever has its largest component positive (z, then x, then y on a tie):
    a sign that reads well (the line of sight towards the scene, an axis near x along +x)."""
    size = float(np.abs(d).max())
    i = next(i for i in (2, 0, 1) if abs(d[i]) >= size - SAME)
    return d if d[i] > 0 else -d


def kernel(L: ArrayLike, rtol: float = RTOL) -> tuple[Array, Array, int]:
    """(K, singular values, rank): an orthonormal basis K (6, N) of Ker L from its SVD, N = 6 - rank, the
    rank counting the singular values above ``rtol`` times the largest (``RTOL``, ViSP's threshold).

    >>> K, S, rank = kernel(np.array([[1.0, 0, 0, 0, 0, 0], [0, 2.0, 0, 0, 0, 0]]))
    >>> K.shape, rank
    ((6, 4), 2)
    """
    L = np.asarray(L, dtype=float).reshape(-1, 6)
    if not np.isfinite(L).all():
        raise ValueError("the interaction matrix has non-finite entries: its kernel is undefined")
    if L.shape[0] == 0:
        return np.eye(6), np.zeros(0), 0
    _, S, Vt = np.linalg.svd(L, full_matrices=L.shape[0] < 6)  # all of V; U only as wide as needed
    rank = int(np.count_nonzero(S > rtol * S[0])) if S[0] > 0 else 0
    return Vt[rank:].T.copy(), S, rank


def _toward_axes(U: Array) -> Array:
    """An orthonormal basis of span(U) (3, m) turned towards the camera axes: x, y, z in turn, those whose
    projection on the subspace is at least half their length first, each projection orthonormalised
    against the ones before (so a plane normal to the optical axis gets x and y)."""
    m = U.shape[1]
    if m == 0:
        return U
    if m == 1:
        return _oriented(U[:, 0])[:, None]
    P = U @ U.T
    lengths = np.linalg.norm(P, axis=0)
    order = [i for i in range(3) if lengths[i] >= 0.5] + [i for i in range(3) if lengths[i] < 0.5]
    out: list[Array] = []
    for i in order:
        d = P[:, i] - sum(((q @ P[:, i]) * q for q in out), np.zeros(3))
        n = float(np.linalg.norm(d))
        if n > 1e-6:
            out.append(d / n)
        if len(out) == m:
            break
    return np.column_stack(out)


def canonical_basis(K: Array) -> tuple[Array, int]:
    """(B, T): an orthonormal basis B (6, N) of span(K) that reads (module docstring): its first T columns
    are pure translations (w = 0 exactly), the others rotations whose angular parts are mutually orthogonal."""
    N = K.shape[1]
    if N == 0:
        return K.copy(), 0
    _, Sw, VwT = np.linalg.svd(K[3:], full_matrices=True)
    Sw = np.concatenate([Sw, np.zeros(N - len(Sw))])
    pure = Sw <= PURE_TRANSLATION
    Kt, Kr = K @ VwT[pure].T, K @ VwT[~pure].T
    # the translations: their directions (orthonormal, since w = 0) turned towards the camera axes
    T = Kt.shape[1]
    translations = np.vstack([_toward_axes(Kt[:3]), np.zeros((3, T))]) if T else np.zeros((6, 0))
    # the rotations: the SVD of their angular block W = U S V^T; the twists Kr V have angular parts S U
    columns = [translations]
    if Kr.shape[1]:
        U, S, VrT = np.linalg.svd(Kr[3:], full_matrices=False)
        V = VrT.T
        start = 0
        while start < len(S):
            end = start + 1
            while end < len(S) and S[end] >= S[start] * (1.0 - SAME_SINGULAR_VALUE):
                end += 1
            # a cluster of equal singular values: turn its axes (and so its twists) towards the camera axes
            D = _toward_axes(U[:, start:end])
            Q = U[:, start:end].T @ D
            twists = Kr @ (V[:, start:end] @ Q)
            for j in range(twists.shape[1]):
                w = twists[3:, j]
                if _oriented(w) @ w < 0:
                    twists[:, j] = -twists[:, j]
            columns.append(twists)
            start = end
    return np.hstack(columns), T


@dataclass(frozen=True)
class Screw:
    """One camera twist of the kernel as a screw: a translation, or a rotation about an axis.

    ``twist`` is the unit twist (v, w) in the camera frame; ``direction`` the
    translation's direction (w = 0) or the axis direction w / |w|;
    ``point`` the axis point closest to the camera centre, p = w x v / |w|^2
    (None for a translation); ``pitch`` h = w . v / |w|^2 (m/rad; 0 for a
    pure rotation, inf for a translation); ``rate`` |v| for a translation,
    |w| for a rotation. ``direction_o`` and ``point_o`` are the same in the
    target frame (None without cMo).
    """

    twist: Array
    kind: str  # "translation" | "rotation"
    direction: Array
    point: Array | None
    pitch: float
    rate: float
    direction_o: Array | None = None
    point_o: Array | None = None

    @property
    def is_translation(self) -> bool:
        return self.kind == "translation"

    def reconstructed(self) -> Array:
        """The twist the screw stands for: (rate d, 0), or w = rate d and v = p x w + h w."""
        if self.is_translation:
            return np.concatenate([self.rate * self.direction, np.zeros(3)])
        w = self.rate * self.direction
        assert self.point is not None
        return np.concatenate([np.cross(self.point, w) + self.pitch * w, w])

    def words(self, centre_c: Array | None = None, centre_name: str = "the target's centre",
              scale: float = 1.0) -> str:
        """The screw in words, in the camera frame: "translation along the line of sight",
        "rotation about the optical axis", "rotation about the axis (0, 1, 0) through (0, 0, 0.76) m"..."""
        d = self.direction
        sight = None if centre_c is None or np.linalg.norm(centre_c) == 0 else centre_c / np.linalg.norm(centre_c)
        along_sight = sight is not None and abs(abs(float(d @ sight)) - 1.0) < SAME
        along_z = abs(abs(float(d[2])) - 1.0) < SAME
        if self.is_translation:
            if along_sight:
                return "translation along the line of sight"
            if along_z:
                return "translation along the optical axis"
            return f"translation along {_vector(d)}"
        assert self.point is not None
        helical = f" with pitch {self.pitch:.3g} m/rad" if abs(self.pitch) > SAME * scale else ""
        through_camera = float(np.linalg.norm(self.point)) < SAME * scale
        if through_camera and along_sight:
            return "rotation about the line of sight" + helical
        if through_camera and along_z:
            return "rotation about the optical axis" + helical
        if centre_c is not None and _distance_to_axis(centre_c, self.point, d) < SAME * scale:
            return f"rotation about the axis {_vector(d)} through {centre_name}" + helical
        where = "the camera centre" if through_camera else f"{_vector(self.point)} m"
        return f"rotation about the axis {_vector(d)} through {where}" + helical


def _distance_to_axis(x: Array, p: Array, d: Array) -> float:
    r = x - p
    return float(np.linalg.norm(r - (r @ d) * d))


def describe_twist(twist: ArrayLike, cMo: ArrayLike | None = None) -> Screw:
    """The screw of a camera twist (v, w) (``Screw``), in the camera frame and, given cMo, the target frame.

    >>> s = describe_twist([0.0, 0.75, 0.0, 1.0, 0.0, 0.0])   # v = p x w: about x through p = (0, 0, 0.75)
    >>> s.kind, s.point.tolist(), s.pitch
    ('rotation', [0.0, 0.0, 0.75], 0.0)
    """
    t = np.asarray(twist, dtype=float).reshape(6)
    v, w = t[:3], t[3:]
    nw, nv = float(np.linalg.norm(w)), float(np.linalg.norm(v))
    if nw <= PURE_TRANSLATION * max(nv, 1e-300) or nw == 0.0:
        if nv == 0.0:
            raise ValueError("the zero twist is no motion")
        direction, point, pitch, rate = v / nv, None, math.inf, nv
    else:
        direction, rate = w / nw, nw
        point = np.cross(w, v) / (nw * nw) + 0.0
        pitch = float(w @ v) / (nw * nw) + 0.0
    direction_o = point_o = None
    if cMo is not None:
        oMc = np.linalg.inv(np.asarray(cMo, dtype=float))
        direction_o = oMc[:3, :3] @ direction
        point_o = None if point is None else oMc[:3, :3] @ point + oMc[:3, 3]
    kind = "translation" if point is None else "rotation"
    return Screw(t, kind, direction, point, pitch, rate, direction_o, point_o)


def _common_point(screws: Sequence[Screw]) -> Array | None:
    """The point closest to every rotation axis (least squares), or None when the axes are parallel."""
    A, b = np.zeros((3, 3)), np.zeros(3)
    for s in screws:
        P = np.eye(3) - np.outer(s.direction, s.direction)
        A += P
        b += P @ s.point
    if np.linalg.matrix_rank(A, tol=1e-9) < 3:
        return None
    return np.linalg.solve(A, b)


@dataclass(frozen=True)
class VirtualLink:
    """The virtual link of a task at s* (module docstring).

    ``basis`` (6, N): the canonical orthonormal basis of Ker L, its first
    ``translations`` columns pure translations; ``dimension`` N, the class;
    ``rank`` of L (6 - N); ``singular_values`` of L and the relative
    threshold ``rtol`` that decided the rank; ``screws`` one per column;
    ``name`` the course's name of the link ("" when the table has none);
    ``features`` k, the rows of L (``redundant`` when k > 6 - N);
    ``declared_rank`` the rank the task declares (``Task.rank``) or None;
    ``cMo`` the pose used for the target frame; ``centre_c`` the target's
    centre in the camera frame and ``scale`` its size (m), for the words.
    """

    basis: Array
    dimension: int
    rank: int
    singular_values: Array
    rtol: float
    translations: int
    rotations: int
    screws: tuple[Screw, ...]
    name: str
    features: int
    declared_rank: int | None = None
    cMo: Array | None = None
    centre_c: Array | None = None
    centre_name: str = "the target's centre"
    scale: float = 1.0

    @property
    def redundant(self) -> bool:
        """The course: the k features are independent when k = 6 - N, redundant when k > 6 - N."""
        return self.features > 6 - self.dimension

    @property
    def summary(self) -> str:
        """One line for the status: "virtual link of class 4 (linear annular): translation along the line
        of sight, 3 rotations about the point"."""
        head = f"virtual link of class {self.dimension}" + (f" ({self.name})" if self.name else "")
        if self.dimension == 0:
            return head + ": no camera motion leaves s unchanged"
        words = [s.words(self.centre_c, self.centre_name, self.scale) for s in self.screws[:self.translations]]
        if self.translations >= 2:
            normal = np.cross(*[s.direction for s in self.screws[:2]]) if self.translations == 2 else None
            if normal is None:
                words = ["3 translations"]
            elif abs(abs(float(normal[2])) - 1.0) < SAME:
                words = ["2 translations parallel to the image plane"]
            else:
                words = [f"2 translations in the plane normal to {_vector(_oriented(normal))}"]
        rotations = list(self.screws[self.translations:])
        common = _common_point(rotations) if len(rotations) >= 2 else None
        if common is not None and max(_distance_to_axis(common, s.point, s.direction) for s in rotations) \
                < SAME * self.scale and all(abs(s.pitch) < SAME * self.scale for s in rotations):
            at_centre = self.centre_c is not None and np.linalg.norm(common - self.centre_c) < SAME * self.scale
            where = self.centre_name if at_centre else f"the point {_vector(common)} m"
            words.append(f"{len(rotations)} rotations about {where}")
        else:
            words += [s.words(self.centre_c, self.centre_name, self.scale) for s in rotations]
        return head + ": " + ", ".join(words)


def virtual_link(L: ArrayLike, cMo: ArrayLike | None = None, *, rtol: float = RTOL,
                 declared_rank: int | None = None, centre_c: ArrayLike | None = None,
                 centre_name: str = "the target's centre", scale: float | None = None) -> VirtualLink:
    """The virtual link of the interaction matrix ``L`` (k, 6): its kernel, class and screws.

    ``cMo`` (the goal pose) adds the screws in the target frame; ``centre_c``
    (the target's centre in the camera frame, default cMo's origin) and
    ``centre_name`` let the summary say "along the line of sight" or "about
    the point"; ``scale`` (m, default |centre_c| or 1) is the size below
    which two points are the same (times ``SAME``).
    """
    L = np.asarray(L, dtype=float).reshape(-1, 6)
    K, S, rank = kernel(L, rtol)
    B, T = canonical_basis(K)
    cMo_array = None if cMo is None else np.asarray(cMo, dtype=float)
    if centre_c is None and cMo_array is not None:
        centre_c = cMo_array[:3, 3]
    centre = None if centre_c is None else np.asarray(centre_c, dtype=float)
    if scale is None:
        scale = float(np.linalg.norm(centre)) if centre is not None and np.linalg.norm(centre) > 0 else 1.0
    screws = tuple(describe_twist(B[:, j], cMo_array) for j in range(B.shape[1]))
    N = B.shape[1]
    return VirtualLink(basis=B, dimension=N, rank=rank, singular_values=S, rtol=rtol, translations=T,
                       rotations=N - T, screws=screws, name=COURSE_LINKS.get((T, N - T), ""), features=L.shape[0],
                       declared_rank=declared_rank, cMo=cMo_array, centre_c=centre, centre_name=centre_name,
                       scale=scale)


def task_virtual_link(task: Task, s_star: Array, params_star: list[Array], cMo: ArrayLike | None = None,
                      **options: Any) -> VirtualLink:
    """The virtual link of a task at its goal: the kernel of ``task.interaction(s_star, params_star)``."""
    return virtual_link(task.interaction(s_star, params_star), cMo, declared_rank=task.rank, **options)


#: how the summary names the centre of each target kind
CENTRE_NAMES = {"circle": "the disc's centre", "sphere": "the sphere's centre", "cylinder": "the axis point",
                "point": "the point"}


def goal_virtual_link(scenario: Any, **options: Any) -> VirtualLink:
    """The virtual link of a scenario's task at its goal: its parts built (``vsdemo.sim.build``), s* and the
    goal's parameters, L(s*) and its kernel, with the target's centre (its points' centroid, or the centre
    of a circle or sphere) for the words.

    The one function of this module that reads a Scenario: it imports the simulation's builder when called
    (the features layer sits below it). A stereo rig is refused (ValueError): its laws regulate a function
    of both images, with twists of the end-effector, not of one camera.
    """
    from ..sim.build import build  # a convenience for notebooks and the app: features/ does not need sim/

    if getattr(scenario, "stereo", None) is not None:
        raise ValueError("the virtual link is computed for a single camera; a stereo rig's laws regulate f(s) of "
                         "both images with end-effector twists")
    parts = build(scenario)
    s_star = parts.reference.at(0.0)[0]
    target = scenario.target.build()
    centre_o = target.center if target.center is not None else parts.centroid
    cdMo = np.asarray(scenario.cdMo, dtype=float)
    options.setdefault("centre_c", cdMo[:3, :3] @ centre_o + cdMo[:3, 3])
    options.setdefault("centre_name", CENTRE_NAMES.get(target.kind, "the target's centre"))
    return task_virtual_link(parts.task, s_star, parts.params_star, cdMo, **options)
