"""3D features: rotations as theta-u, translations, 3D point coordinates, log depth.

They read the pose the controller has, ``obs.pose``: the true one, or the one
estimated from the image points (``[measurement] pose = "estimated"``).
Under the hypothesis that this 3D geometry is exact (course 001, "3D visual
features"), each has a closed-form interaction matrix:

- theta-u of ``cdRc``:  L = [0  L_w],  L_w =  I + (t/2)[u]x + (1 - sinc t / sinc^2(t/2)) [u]x^2
- theta-u of ``cRcd``:  L = [0  L_w],  L_w = -I + (t/2)[u]x - (1 - sinc t / sinc^2(t/2)) [u]x^2
- ``cdtc`` (camera origin in the goal frame):  L = [cdRc  0]
- ``cto`` (object origin in the camera frame): L = [-I  [cto]x]
- a 3D point X in the camera frame:            L = [-I  [X]x]
- log Z of the object origin (2.5D):           L = [0  0  -1/Z  -y  x  0]
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..geometry import inverse, sinc, skew, thetau_from_rotation
from .base import Array, Observation

_EMPTY = np.empty(0)


def thetau_interaction(thetau: Array, rotation: str = "cdRc") -> Array:
    """The (3, 6) interaction matrix of theta-u for ``rotation`` in {"cdRc", "cRcd"} (course 001, 3D features).

    >>> thetau_interaction(np.zeros(3))[:, 3:]
    array([[1., 0., 0.],
           [0., 1., 0.],
           [0., 0., 1.]])
    """
    theta = float(np.linalg.norm(thetau))
    L = np.zeros((3, 6))
    if theta < 1e-12:
        L[:, 3:] = np.eye(3) if rotation == "cdRc" else -np.eye(3)
        return L
    U = skew(thetau / theta)
    k = 1.0 - sinc(theta) / sinc(0.5 * theta) ** 2
    if rotation == "cdRc":
        L[:, 3:] = np.eye(3) + 0.5 * theta * U + k * (U @ U)
    else:
        L[:, 3:] = -np.eye(3) + 0.5 * theta * U - k * (U @ U)
    return L


@dataclass(frozen=True, eq=False)
class ThetaU:
    """s = theta-u of the rotation still to realise: ``cdRc`` (default) or its inverse ``cRcd``. s* = 0."""

    rotation: str = "cdRc"
    labels: tuple[str, ...] = ("tux", "tuy", "tuz")
    uses_image = False
    params_are_depths = False

    def __post_init__(self) -> None:
        if self.rotation not in ("cdRc", "cRcd"):
            raise ValueError(f"theta-u rotation must be 'cdRc' or 'cRcd', not {self.rotation!r}")

    def value(self, obs: Observation) -> Array:
        cdRc = obs.cdMo[:3, :3] @ obs.pose[:3, :3].T
        return thetau_from_rotation(cdRc if self.rotation == "cdRc" else cdRc.T)

    def params(self, obs: Observation) -> Array:
        return _EMPTY

    def interaction(self, s: Array, params: Array) -> Array:
        return thetau_interaction(s, self.rotation)

    def error(self, s: Array, s_star: Array) -> Array:
        return s - s_star


@dataclass(frozen=True, eq=False)
class Translation:
    """s = ``cdtc`` (camera origin in the goal camera frame, s* = 0) or ``cto`` (object origin in the camera frame)."""

    which: str = "cdtc"
    labels: tuple[str, ...] = field(init=False)
    uses_image = False
    params_are_depths = False

    def __post_init__(self) -> None:
        if self.which not in ("cdtc", "cto"):
            raise ValueError(f"translation must be 'cdtc' or 'cto', not {self.which!r}")
        object.__setattr__(self, "labels", tuple(f"{self.which}_{a}" for a in "xyz"))

    def value(self, obs: Observation) -> Array:
        if self.which == "cto":
            return obs.pose[:3, 3].copy()
        return (obs.cdMo @ inverse(obs.pose))[:3, 3]

    def params(self, obs: Observation) -> Array:
        # L of cdtc needs cdRc, which the value alone does not hold
        if self.which == "cto":
            return _EMPTY
        return (obs.cdMo[:3, :3] @ obs.pose[:3, :3].T).reshape(-1)

    def interaction(self, s: Array, params: Array) -> Array:
        L = np.zeros((3, 6))
        if self.which == "cto":
            L[:, :3] = -np.eye(3)
            L[:, 3:] = skew(s)
        else:
            L[:, :3] = params.reshape(3, 3)
        return L

    def error(self, s: Array, s_star: Array) -> Array:
        return s - s_star


def point3d_interaction(points_c: Array) -> Array:
    """The (3N, 6) interaction matrix of N 3D points: [-I3  [X]x] per point (course 001, 3D features)."""
    n = points_c.shape[0]
    L = np.zeros((n, 3, 6))
    L[:, 0, 0] = L[:, 1, 1] = L[:, 2, 2] = -1.0
    X, Y, Z = points_c[:, 0], points_c[:, 1], points_c[:, 2]
    L[:, 0, 4], L[:, 0, 5] = -Z, Y
    L[:, 1, 3], L[:, 1, 5] = Z, -X
    L[:, 2, 3], L[:, 2, 4] = -Y, X
    return L.reshape(-1, 6)


@dataclass(frozen=True, eq=False)
class Points3D:
    """s = (X1, Y1, Z1, ...): the target's points in the camera frame (true 3D)."""

    n_points: int
    labels: tuple[str, ...] = field(init=False)
    uses_image = False
    params_are_depths = False

    def __post_init__(self) -> None:
        labels = tuple(f"{c}{i}" for i in range(1, self.n_points + 1) for c in "XYZ")
        object.__setattr__(self, "labels", labels)

    def value(self, obs: Observation) -> Array:
        return obs.points_c.reshape(-1).copy()

    def params(self, obs: Observation) -> Array:
        return _EMPTY

    def interaction(self, s: Array, params: Array) -> Array:
        return point3d_interaction(s.reshape(-1, 3))

    def error(self, s: Array, s_star: Array) -> Array:
        return s - s_star


@dataclass(frozen=True, eq=False)
class LogDepth:
    """s = log Z of the object origin, so that e = s - s* = log(Z / Z*) (the 2.5D depth feature).

    Its matrix needs the origin's image point (x, y) and depth Z: params = (x, y, Z).
    """

    labels: tuple[str, ...] = ("log Z",)
    uses_image = False
    params_are_depths = False

    def value(self, obs: Observation) -> Array:
        return np.log(obs.pose[2:3, 3])

    def params(self, obs: Observation) -> Array:
        return np.array([obs.origin_xy[0], obs.origin_xy[1], obs.pose[2, 3]])

    def interaction(self, s: Array, params: Array) -> Array:
        x, y, Z = params
        return np.array([[0.0, 0.0, -1.0 / Z, -y, x, 0.0]])

    def error(self, s: Array, s_star: Array) -> Array:
        return s - s_star
