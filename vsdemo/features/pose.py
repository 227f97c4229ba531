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
- Euler angles phi (roll-pitch-yaw) of ``cdRc``: L = [0  T(phi)^-1 cdRc]; of ``cRcd``: L = [0  -T(phi)^-1]
"""

from __future__ import annotations

import math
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
    units = ("rad", "rad", "rad")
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

    @property
    def units(self) -> tuple[str, ...]:
        """Metres, every component."""
        return ("m",) * len(self.labels)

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

    @property
    def units(self) -> tuple[str, ...]:
        """Metres, every component."""
        return ("m",) * len(self.labels)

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


# --- Euler angles (notes 000: the PBVS error phi_{d,c} and the hybrid scheme's phi_{c,d}) -------------------

#: the Euler angles of the notes' orientation errors: roll-pitch-yaw, R = Rz(phi) Ry(theta) Rx(psi). The
#: notes leave the set open ("the particular choice of Euler angles"); ZYZ, the textbook's default, is
#: singular at R = I, which is the goal of every orientation error here, while ZYX is singular at theta = 90 deg
EULER_SEQUENCE = "ZYX"


def euler_from_rotation(R: Array) -> Array:
    """(phi, theta, psi) with ``R = Rz(phi) Ry(theta) Rx(psi)``, theta in [-pi/2, pi/2] (scipy's ``"ZYX"``).

    >>> np.round(euler_from_rotation(rotation_from_euler(np.array([0.3, -0.2, 0.1]))), 12)
    array([ 0.3, -0.2,  0.1])
    """
    return np.array([math.atan2(R[1, 0], R[0, 0]), math.atan2(-R[2, 0], math.hypot(R[2, 1], R[2, 2])),
                     math.atan2(R[2, 1], R[2, 2])])


def rotation_from_euler(angles: Array) -> Array:
    """``Rz(phi) Ry(theta) Rx(psi)`` for ``angles = (phi, theta, psi)``."""
    (cf, sf), (ct, st), (cp, sp) = ((math.cos(a), math.sin(a)) for a in angles)
    return np.array([[cf * ct, cf * st * sp - sf * cp, cf * st * cp + sf * sp],
                     [sf * ct, sf * st * sp + cf * cp, sf * st * cp - cf * sp],
                     [-st, ct * sp, ct * cp]])


def euler_rate_matrix(angles: Array) -> Array:
    """T(phi) of the notes: ``omega = T(phi) dphi/dt`` for ``R(phi) = Rz Ry Rx``, ``dR/dt = [omega]x R``.

    Singular where cos(theta) = 0 (the representation singularity of roll-pitch-yaw).

    >>> euler_rate_matrix(np.zeros(3)) + 0.0      # (+ 0.0 turns -0. into 0.)
    array([[0., 0., 1.],
           [0., 1., 0.],
           [1., 0., 0.]])
    """
    phi, theta = angles[0], angles[1]
    cf, sf, ct, st = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    return np.array([[0.0, -sf, cf * ct], [0.0, cf, sf * ct], [1.0, 0.0, -st]])


def euler_interaction(angles: Array, rotation: str = "cdRc") -> Array:
    """The (3, 6) interaction matrix of the Euler angles of ``rotation`` in {"cdRc", "cRcd"}.

    - ``cdRc`` = R_c^d (notes 000, PBVS: phi_{d,c}): ``dphi/dt = T(phi)^-1 R_c^d omega``, L = [0  T^-1 R(phi)];
    - ``cRcd`` = R_d^c (the hybrid scheme's phi_{c,d}): ``dR_d^c/dt = -[omega]x R_d^c``, so
      ``dphi/dt = -T(phi)^-1 omega``, L = [0  -T^-1].

    >>> euler_interaction(np.zeros(3))[:, 3:] + 0.0
    array([[0., 0., 1.],
           [0., 1., 0.],
           [1., 0., 0.]])
    """
    L = np.zeros((3, 6))
    T_inv = np.linalg.inv(euler_rate_matrix(angles))
    L[:, 3:] = T_inv @ rotation_from_euler(angles) if rotation == "cdRc" else -T_inv
    return L


@dataclass(frozen=True, eq=False)
class EulerAngles(ThetaU):
    """s = the Euler angles (``EULER_SEQUENCE``) of ``cdRc`` (the notes' PBVS error, default) or ``cRcd``. s* = 0.

    The rotation of theta-u's feature, in another representation: only the value and its matrix differ.
    """

    labels: tuple[str, ...] = ("phi_z", "theta_y", "psi_x")

    def value(self, obs: Observation) -> Array:
        cdRc = obs.cdMo[:3, :3] @ obs.pose[:3, :3].T
        return euler_from_rotation(cdRc if self.rotation == "cdRc" else cdRc.T)

    def interaction(self, s: Array, params: Array) -> Array:
        return euler_interaction(s, self.rotation)


def rotation_feature(name: str) -> ThetaU | EulerAngles:
    """The PBVS rotation feature ``control.pbvs_rotation`` names: ``"cdRc"``, ``"cRcd"`` (theta-u) or
    ``"euler_cdRc"``, ``"euler_cRcd"`` (Euler angles)."""
    if name.startswith("euler_"):
        return EulerAngles(name.removeprefix("euler_"))
    return ThetaU(name)
