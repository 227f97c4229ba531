"""Image points: normalised coordinates (x, y), pixel coordinates (u, v).

A 3D point X = (X, Y, Z) in the camera frame moves, when the camera has the
twist v = (v, w), with dX/dt = -v - w x X = [-I3  [X]x] v. Differentiating
x = X/Z, y = Y/Z gives the interaction matrix of a point (course 001,
"2D visual features: image point coordinates"):

    L_x = [ -1/Z    0    x/Z    xy    -(1+x^2)   y ]
          [   0   -1/Z   y/Z  1+y^2     -xy     -x ]

and in pixels, with u = cx + fx x and v = cy + fy y, L_u = diag(fx, fy) L_x.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..camera import PinholeCamera, norms
from .base import Array, Observation, units_by_name


def point_interaction(xy: Array, Z: Array) -> Array:
    """The (2N, 6) interaction matrix of N normalised image points, rows (x1, y1, x2, y2, ...).

    >>> point_interaction(np.array([[0.0, 0.0]]), np.array([2.0])) + 0.0  # (+ 0.0 turns -0. into 0.)
    array([[-0.5,  0. ,  0. ,  0. , -1. ,  0. ],
           [ 0. , -0.5,  0. ,  1. ,  0. ,  0. ]])
    """
    # Python floats, the two rows of a point at a time: for the few points of a target, one array made
    # from a list costs less than numpy's overhead on a dozen column assignments (1 / Z by numpy: a zero
    # depth gives inf, not an exception)
    rows: list[float] = []
    for (x, y), inv_z in zip(xy.tolist(), (1.0 / Z).tolist()):
        rows += (-inv_z, 0.0, x * inv_z, x * y, -1.0 - x * x, y,
                 0.0, -inv_z, y * inv_z, 1.0 + y * y, -x * y, -x)
    return np.array(rows).reshape(-1, 6)


def _point_labels(n: int, first: str, second: str) -> tuple[str, ...]:
    return tuple(f"{c}{i}" for i in range(1, n + 1) for c in (first, second))


@dataclass(frozen=True, eq=False)
class ImagePoints:
    """s = (x1, y1, ..., xN, yN): the target's points in normalised image coordinates; with ``indices``
    (0-based), only those points of the target (the notes' SCARA servoes on P1 and P2 of four)."""

    n_points: int
    labels: tuple[str, ...] = field(init=False)
    indices: tuple[int, ...] | None = field(default=None, kw_only=True)
    uses_image = True
    params_are_depths = True

    def __post_init__(self) -> None:
        if self.indices is None:
            labels = _point_labels(self.n_points, "x", "y")
        else:
            labels = tuple(f"{c}{i + 1}" for i in self.indices for c in "xy")
        object.__setattr__(self, "labels", labels)
        object.__setattr__(self, "_rows", None if self.indices is None else list(self.indices))

    def value(self, obs: Observation) -> Array:
        return (obs.xy if self._rows is None else obs.xy[self._rows]).reshape(-1)

    def params(self, obs: Observation) -> Array:
        return obs.points_c[:, 2] if self._rows is None else obs.points_c[self._rows, 2]

    def interaction(self, s: Array, params: Array) -> Array:
        return point_interaction(s.reshape(-1, 2), params)

    def error(self, s: Array, s_star: Array) -> Array:
        return s - s_star


@dataclass(frozen=True, eq=False)
class PixelPoints:
    """s = (u1, v1, ..., uN, vN): the target's points in pixels, L_u = diag(fx, fy) L_x.

    ``camera`` is the model the controller believes in; it converts the
    measured pixels to the normalised coordinates that L_x needs.
    """

    n_points: int
    camera: PinholeCamera
    labels: tuple[str, ...] = field(init=False)
    uses_image = True
    params_are_depths = True

    @property
    def units(self) -> tuple[str, ...]:
        """Pixels, every component."""
        return ("px",) * len(self.labels)

    def __post_init__(self) -> None:
        object.__setattr__(self, "labels", _point_labels(self.n_points, "u", "v"))

    def value(self, obs: Observation) -> Array:
        return self.camera.normalized_to_pixel(obs.xy).reshape(-1)

    def params(self, obs: Observation) -> Array:
        return obs.points_c[:, 2]

    def interaction(self, s: Array, params: Array) -> Array:
        xy = self.camera.pixel_to_normalized(s.reshape(-1, 2))
        return point_interaction(xy, params) * self.camera.pixel_scaling(self.n_points)[:, None]

    def error(self, s: Array, s_star: Array) -> Array:
        return s - s_star


@dataclass(frozen=True, eq=False)
class OriginPoint:
    """s = (x, y): the image of the object origin (the point of 2.5D visual servoing)."""

    labels: tuple[str, ...] = ("x", "y")
    uses_image = True
    params_are_depths = True

    def value(self, obs: Observation) -> Array:
        return obs.origin_xy

    def params(self, obs: Observation) -> Array:
        return obs.pose[2:3, 3]

    def interaction(self, s: Array, params: Array) -> Array:
        return point_interaction(s.reshape(1, 2), params)

    def error(self, s: Array, s_star: Array) -> Array:
        return s - s_star


def wrap_angle(angle: Array) -> Array:
    """Angles brought to (-pi, pi]."""
    return np.pi - np.mod(np.pi - angle, 2.0 * np.pi)


@dataclass(frozen=True, eq=False)
class PolarPoints:
    """s = (rho1, theta1, ...): image points in polar coordinates (course 001, "cylindrical coordinates").

        L_rho   = [-c/Z   -s/Z    rho/Z  (1+rho^2) s  -(1+rho^2) c   0]
        L_theta = [s/(rho Z)  -c/(rho Z)  0   c/rho   s/rho   -1]

    with c = cos(theta), s = sin(theta): vz acts on rho only and wz on theta
    only, a better decoupling than (x, y). At the principal point (rho = 0)
    theta is undefined: the theta row is then NaN and the run stops as
    ``singular`` rather than dividing by zero. Theta errors are wrapped to (-pi, pi].
    """

    n_points: int
    labels: tuple[str, ...] = field(init=False)
    uses_image = True
    params_are_depths = True

    @property
    def units(self) -> tuple[str, ...]:
        """rho normalised, theta in radians."""
        return units_by_name(self.labels, {"theta": "rad"})

    def __post_init__(self) -> None:
        object.__setattr__(self, "labels", _point_labels(self.n_points, "rho", "theta"))

    def value(self, obs: Observation) -> Array:
        x, y = obs.xy[:, 0], obs.xy[:, 1]
        return np.column_stack([np.hypot(x, y), np.arctan2(y, x)]).reshape(-1)

    def params(self, obs: Observation) -> Array:
        return obs.points_c[:, 2]

    def interaction(self, s: Array, params: Array) -> Array:
        rho, theta = s[0::2], s[1::2]
        c, sn = np.cos(theta), np.sin(theta)
        inv_z = 1.0 / params
        with np.errstate(divide="ignore", invalid="ignore"):
            inv_rho = np.where(rho > 1e-12, 1.0 / rho, np.nan)
        r2 = 1.0 + rho * rho
        L = np.zeros((self.n_points, 2, 6))
        L[:, 0, 0], L[:, 0, 1], L[:, 0, 2] = -c * inv_z, -sn * inv_z, rho * inv_z
        L[:, 0, 3], L[:, 0, 4] = r2 * sn, -r2 * c
        L[:, 1, 0], L[:, 1, 1] = sn * inv_rho * inv_z, -c * inv_rho * inv_z
        L[:, 1, 3], L[:, 1, 4], L[:, 1, 5] = c * inv_rho, sn * inv_rho, -1.0
        return L.reshape(-1, 6)

    def error(self, s: Array, s_star: Array) -> Array:
        e = s - s_star
        e[1::2] = wrap_angle(e[1::2])
        return e


@dataclass(frozen=True, eq=False)
class SphericalPoints:
    """s = (xs1, ys1, zs1, ...): points projected on the unit sphere, x_s = X / ||X|| (course 001, spherical projection).

        L_xs = [-(I - x_s x_s^T) / rho    [x_s]x],   rho = ||X||

    The rotation block does not change the norm of x_s ("passivity"). The
    measurement comes from the normalised image point: x_s = (x, y, 1) / ||(x, y, 1)||.
    """

    n_points: int
    labels: tuple[str, ...] = field(init=False)
    uses_image = True
    params_are_depths = True

    def __post_init__(self) -> None:
        labels = tuple(f"{c}{i}" for i in range(1, self.n_points + 1) for c in ("xs", "ys", "zs"))
        object.__setattr__(self, "labels", labels)

    def value(self, obs: Observation) -> Array:
        rays = np.column_stack([obs.xy, np.ones(obs.xy.shape[0])])
        return (rays / norms(rays)[:, None]).reshape(-1)

    def params(self, obs: Observation) -> Array:
        return norms(obs.points_c)

    def interaction(self, s: Array, params: Array) -> Array:
        xs = s.reshape(-1, 3)
        n = xs.shape[0]
        L = np.zeros((n, 3, 6))
        L[:, :, :3] = -(np.eye(3)[None] - xs[:, :, None] * xs[:, None, :]) / params[:, None, None]
        x, y, z = xs[:, 0], xs[:, 1], xs[:, 2]
        L[:, 0, 4], L[:, 0, 5] = -z, y
        L[:, 1, 3], L[:, 1, 5] = z, -x
        L[:, 2, 3], L[:, 2, 4] = -y, x
        return L.reshape(-1, 6)

    def error(self, s: Array, s_star: Array) -> Array:
        return s - s_star


def lift_to_sphere(xy: Array, xi: float) -> Array:
    """(N, 3) unit-sphere points whose unified projection with parameter xi is ``xy`` (N, 2).

    Inverting x = X / (Z + xi rho): x_s = (eta x, eta y, eta - xi) with
    eta = (xi + sqrt(1 + (1 - xi^2)(x^2 + y^2))) / (x^2 + y^2 + 1).
    """
    r2 = (xy * xy).sum(axis=1)
    eta = ((xi + np.sqrt(1.0 + (1.0 - xi * xi) * r2)) / (r2 + 1.0))[:, None]
    return np.concatenate([eta * xy, eta - xi], axis=1)


def unified_point_interaction(xy: Array, rho: Array, xi: float) -> Array:
    """The (2N, 6) interaction matrix of N image points of a unified camera (course 001, Barreto 2002).

    With the point X = rho x_s lifted from its image point, the chain rule on
    x = X / D, D = Z + xi rho, gives d(x, y)/dX = (1/D) [I2 | 0] - (x, y)^T (dD/dX) / D,
    dD/dX = xi X^T / rho + (0, 0, 1), and dX/dt = [-I3  [X]x] v. For xi = 0 it is the
    pinhole point matrix; the tests compare it with the course's closed form and with
    finite differences.
    """
    X = lift_to_sphere(xy, xi) * rho[:, None]
    D = X[:, 2] + xi * rho
    dD = xi * X / rho[:, None]
    dD[:, 2] += 1.0
    J = (_I2_0 - xy[:, :, None] * dD[:, None, :]) / D[:, None, None]
    point_rows = np.array([[[-1.0, 0.0, 0.0, 0.0, -z, y], [0.0, -1.0, 0.0, z, 0.0, -x], [0.0, 0.0, -1.0, -y, x, 0.0]]
                           for x, y, z in X.tolist()]).reshape(-1, 3, 6)  # dX/dt = [-I3  [X]x] v
    return (J @ point_rows).reshape(-1, 6)


#: [I2 | 0]
_I2_0 = np.eye(2, 3)


@dataclass(frozen=True, eq=False)
class UnifiedPoints(ImagePoints):
    """s = (x1, y1, ...): the target's points in the normalised image of a unified (omnidirectional) camera.

    Its matrix needs each point's distance rho = ||X|| (the unified model's
    "depth"), which the depth choices may replace by desired or constant ones.
    """

    xi: float = 0.0

    def params(self, obs: Observation) -> Array:
        return norms(obs.points_c)

    def interaction(self, s: Array, params: Array) -> Array:
        return unified_point_interaction(s.reshape(-1, 2), params, self.xi)
