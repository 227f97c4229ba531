"""The hybrid scheme of the notes (000, "Hybrid visual servoing"): features from the homography of s* and s.

Only the desired image points s* and the current ones s of a planar target
are used (no 3D model): the Euclidean homography from the goal view to the
current one, ``H = R_d^c + o^c_{c,d} n^dT / d_d``, is estimated and decomposed
at every sample (``vision.homography.measure_goal_homography``), giving the
rotation R_d^c still to undo and the depth ratio ``rho_z = z_c / z_d`` of a
reference point. The error is

    e_p = (X_d - X, Y_d - Y, ln rho_z)        (one image point: X = x_c / z_c, Y = y_c / z_c)
    e_o = phi_{c,d}, the Euler angles of R_d^c (or its theta-u)

and with ``de_p/dt = -J_p nu - J_o omega`` the notes' law is

    omega = -L_o^-1 K_o e_o,      nu = J_p^-1 (K_p e_p - J_o omega)

which is the proportional law ``v = -K L^-1 e`` on the block upper-triangular
``L = [-J_p  -J_o; 0  L_o]``: the two features below stacked in a Task are the
whole scheme, and ``notes_hybrid_law`` writes it as the notes do to show it.

Two signs differ from the notes as printed, both found by finite differences
(tests/test_hybrid_homography.py):

- the third rows of J_p and J_o: for ``e_p3 = ln(z_c / z_d)``,
  ``d e_p3/dt = -nu_z / z_c - Y omega_x + X omega_y``, so the rows are
  ``[0 0 1] / z_c`` and ``[Y  -X  0]``; the printed ``[0 0 -1] / z_c`` and
  ``[-Y  X  0]`` are those of ln(z_d / z_c) (``as_printed=True`` uses them);
- the notes' ``omega = -T(phi) K_o phi``: Euler angles of R_d^c change as
  ``dphi/dt = -T(phi)^-1 omega`` (the desired frame turns by -omega relative to
  the camera), so ``dphi/dt + K_o phi = 0`` needs ``omega = +T(phi) K_o phi``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..geometry import thetau_from_rotation
from ..vision.homography import GoalHomography, measure_goal_homography
from .base import Array, Observation, observe
from .pose import euler_from_rotation, euler_interaction, thetau_interaction

_EMPTY = np.empty(0)
#: the rotation errors of the scheme: the notes' Euler angles of R_d^c, or its theta-u
HYBRID_ROTATIONS = ("euler", "thetau")


class HomographyObservation(Observation):
    """An observation with the goal homography the sensor measured at it (``CameraSensor``)."""

    __slots__ = ("homography",)

    @classmethod
    def of(cls, obs: Observation, homography: GoalHomography) -> "HomographyObservation":
        out = cls(obs.cMo, obs.cdMo, obs.points_c, obs.xy, obs._origin_xy)
        out.estimated_cMo, out.lost, out.homography = obs.estimated_cMo, obs.lost, homography
        return out


def hybrid_jacobians(X: float, Y: float, Z: float, as_printed: bool = False) -> tuple[Array, Array]:
    """J_p and J_o of the notes, ``de_p/dt = -J_p nu - J_o omega``, at the image point (X, Y) of depth Z = z_d rho_z.

        J_p = 1/Z [-1  0  X]        J_o = [ XY     -(1+X^2)   Y ]
                  [ 0 -1  Y]              [ 1+Y^2  -XY       -X ]
                  [ 0  0  1]              [ Y      -X         0 ]

    ``as_printed``: the notes' third rows, ``[0 0 -1] / Z`` and ``[-Y  X  0]``
    (the derivative of ln(z_d / z_c), not of e_p3 = ln(z_c / z_d)).

    >>> J_p, J_o = hybrid_jacobians(0.0, 0.0, 2.0)
    >>> J_p + 0.0, J_o + 0.0
    (array([[-0.5,  0. ,  0. ],
           [ 0. , -0.5,  0. ],
           [ 0. ,  0. ,  0.5]]), array([[ 0., -1.,  0.],
           [ 1.,  0.,  0.],
           [ 0.,  0.,  0.]]))
    """
    third = -1.0 if as_printed else 1.0
    J_p = np.array([[-1.0, 0.0, X], [0.0, -1.0, Y], [0.0, 0.0, third]]) / Z
    J_o = np.array([[X * Y, -1.0 - X * X, Y], [1.0 + Y * Y, -X * Y, -X], [third * Y, -third * X, 0.0]])
    return J_p, J_o


def notes_hybrid_law(e_p: Array, e_o: Array, J_p: Array, J_o: Array, L_o: Array, K_p: Array | float,
                     K_o: Array | float) -> Array:
    """The notes' law, written as they write it: the camera twist (nu, omega).

        omega = -L_o^-1 K_o e_o        (Euler angles of R_d^c: L_o = -T^-1, so omega = T(phi) K_o phi)
        nu    = J_p^-1 (K_p e_p - J_o omega)

    Then ``de_o/dt = L_o omega = -K_o e_o`` and ``de_p/dt = -J_p nu - J_o omega = -K_p e_p``.
    ``K_p``, ``K_o``: numbers, diagonals or 3x3 matrices (symmetric positive definite).

    >>> J_p, J_o = hybrid_jacobians(0.0, 0.0, 1.0)
    >>> notes_hybrid_law(np.array([0.0, 0.0, 0.1]), np.zeros(3), J_p, J_o, -np.eye(3), 0.5, 0.5) + 0.0
    array([0.  , 0.  , 0.05, 0.  , 0.  , 0.  ])

    (10 % too far, ln rho_z = 0.1: the camera moves forward along its optical axis.)
    """
    omega = -np.linalg.solve(L_o, _gain_matrix(K_o) @ e_o)
    nu = np.linalg.solve(J_p, _gain_matrix(K_p) @ e_p - J_o @ omega)
    return np.concatenate([nu, omega])


def _gain_matrix(K: Array | float) -> Array:
    K = np.asarray(K, dtype=float)
    return K * np.eye(3) if K.ndim == 0 else np.diag(K) if K.ndim == 1 else K


_UNMEASURED = np.full(3, np.nan)


def _measured(obs: Observation, desired_xy: Array, normal_hint: Array) -> GoalHomography | None:
    """The sensor's measurement, or (an observation made without it: the goal, a finite-difference check)
    the same computed here with the desired view's normal as the only hint; None when the sensor failed."""
    measured = getattr(obs, "homography", None)
    if measured is not None or obs.lost is not None:
        return measured
    return measure_goal_homography(desired_xy, obs.xy, normal_hint)


@dataclass(frozen=True, eq=False)
class HomographyPointError:
    """s = e_p = (X_d - X, Y_d - Y, ln rho_z) of the target point ``point`` (0-based), rho_z from the homography.

    ``desired_xy`` are the desired image points s* (N, 2), ``desired_depth`` the
    depth z_d of the point at the goal that J_p needs (the one scalar the scheme
    must know, or guess: the notes' z_d-hat). L depends on s only: X = X_d - e_p1,
    Y = Y_d - e_p2, Z = z_d exp(e_p3). s* = 0.
    """

    desired_xy: Array
    point: int
    desired_depth: float
    as_printed: bool = False
    normal_hint: Array = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    labels: tuple[str, ...] = ("Xd - X", "Yd - Y", "ln rho_z")
    uses_image = True
    params_are_depths = False
    #: what the plots call it (``Task.name``)
    name = "image point, ln ρ_z"

    def value(self, obs: Observation) -> Array:
        m = _measured(obs, self.desired_xy, self.normal_hint)
        if m is None:
            return _UNMEASURED.copy()
        X_d, Y_d = self.desired_xy[self.point]
        X, Y = obs.xy[self.point]
        rho = m.rho[self.point]  # <= 0 only when the point is behind the camera: the loop stops there
        return np.array([X_d - X, Y_d - Y, math.log(rho) if rho > 0.0 else math.nan])

    def params(self, obs: Observation) -> Array:
        return _EMPTY

    def interaction(self, s: Array, params: Array) -> Array:
        X_d, Y_d = self.desired_xy[self.point]
        J_p, J_o = hybrid_jacobians(X_d - s[0], Y_d - s[1], self.desired_depth * math.exp(s[2]), self.as_printed)
        return -np.hstack([J_p, J_o])

    def error(self, s: Array, s_star: Array) -> Array:
        return s - s_star


@dataclass(frozen=True, eq=False)
class HomographyRotationError:
    """s = the rotation error of R_d^c from the homography: its Euler angles phi_{c,d} (the notes) or theta-u.

    L = [0  L_o]: ``L_o = -T(phi)^-1`` (``pose.euler_interaction(.., "cRcd")``) or theta-u's of cRcd. s* = 0.
    """

    desired_xy: Array
    rotation: str = "euler"
    normal_hint: Array = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    labels: tuple[str, ...] = field(init=False)
    uses_image = True
    params_are_depths = False
    units = ("rad", "rad", "rad")

    def __post_init__(self) -> None:
        if self.rotation not in HYBRID_ROTATIONS:
            raise ValueError(f"the hybrid rotation error must be one of {HYBRID_ROTATIONS}, not {self.rotation!r}")
        labels = ("phi_z", "theta_y", "psi_x") if self.rotation == "euler" else ("tux", "tuy", "tuz")
        object.__setattr__(self, "labels", labels)

    @property
    def name(self) -> str:
        """What the plots call it (``Task.name``)."""
        return "Euler angles of R_d^c" if self.rotation == "euler" else "θu of R_d^c"

    def value(self, obs: Observation) -> Array:
        m = _measured(obs, self.desired_xy, self.normal_hint)
        if m is None:
            return _UNMEASURED.copy()
        return euler_from_rotation(m.motion.R) if self.rotation == "euler" else thetau_from_rotation(m.motion.R)

    def params(self, obs: Observation) -> Array:
        return _EMPTY

    def interaction(self, s: Array, params: Array) -> Array:
        return euler_interaction(s, "cRcd") if self.rotation == "euler" else thetau_interaction(s, "cRcd")

    def error(self, s: Array, s_star: Array) -> Array:
        return s - s_star


def hybrid_features(points_o: Array, camera, believed, cdMo: Array, *, point: int = 0,  # type: ignore[no-untyped-def]
                    rotation: str = "euler", desired_depth: float | None = None,
                    as_printed: bool = False) -> tuple[HomographyPointError, HomographyRotationError]:
    """The scheme's two features for a planar target ``points_o`` (N >= 4, object frame) and the goal ``cdMo``.

    s* is what the controller measures at the goal (the camera it believes in,
    ``believed``, or the true one). What the scheme knows of the goal's
    geometry besides s* comes from ``cdMo``: z_d, the depth of the reference
    point (unless ``desired_depth`` gives a guess), and the plane's normal n^d
    that picks the homography's candidate at the first sample (a rough one
    would do: the spurious candidate's normal is far from it).
    """
    goal = observe(cdMo, cdMo, points_o, camera, believed)
    if desired_depth is None:
        desired_depth = float(goal.points_c[point, 2])
    normal = plane_normal(goal.points_c)
    return (HomographyPointError(goal.xy, point, desired_depth, as_printed=as_printed, normal_hint=normal),
            HomographyRotationError(goal.xy, rotation, normal_hint=normal))


def plane_normal(points_c: Array) -> Array:
    """The unit normal n of the plane through coplanar points (camera frame), n^T X = d > 0 on the plane.

    >>> plane_normal(np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0]]))
    array([0., 0., 1.])
    """
    centre = points_c.mean(axis=0)
    n = np.linalg.svd(points_c - centre)[2][-1]
    return n if n @ centre > 0.0 else -n
