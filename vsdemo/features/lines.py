"""Straight lines (rho, theta) and the two limb lines of a cylinder (course 001, "case of straight lines").

An image line is x cos(theta) + y sin(theta) = rho. (rho, theta) are read
from the normal n = P x d of the line's interpretation plane (the plane
through the camera centre and the 3D line, oriented by the line's direction):
theta = atan2(n_y, n_x), rho = -n_z / ||(n_x, n_y)||. This oriented normal
moves continuously with the camera (rho may be negative), and a rotation
about the optical axis turns theta alone: at 180 degrees, theta changes by
pi and rho not at all, so a half turn is commanded as a pure rotation.
If the 3D line lies in a plane 1/Z = A x + B y + C not through the camera:

    L_rho   = [l_r c   l_r s   -l_r rho   (1 + rho^2) s   -(1 + rho^2) c    0]
    L_theta = [l_t c   l_t s   -l_t rho   -rho c          -rho s           -1]

with c = cos(theta), s = sin(theta), l_r = -(A rho c + B rho s + C) and
l_t = B c - A s. Any plane through the line gives the same matrix.

The limb lines of a cylinder lie in one such plane, its limb plane
m . X = |m|^2 - R^2 with m the foot of the perpendicular from the camera to
the axis, so they use the same formula.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .base import Array, Observation, units_by_name
from .points import wrap_angle


def line_interaction(rho: Array, theta: Array, A: Array, B: Array, C: Array) -> Array:
    """The (2N, 6) interaction matrix of N image lines (rows rho1, theta1, ...) with their plane parameters."""
    # the cosines by numpy, the rows on Python floats, two rows a line (as ``point_interaction``)
    rows: list[float] = []
    for r, c, s, a, b, k in zip(rho.tolist(), np.cos(theta).tolist(), np.sin(theta).tolist(), A.tolist(),
                                B.tolist(), C.tolist()):
        l_r = -(a * r * c + b * r * s + k)
        l_t = b * c - a * s
        r2 = 1.0 + r * r
        rows += (l_r * c, l_r * s, -l_r * r, r2 * s, -r2 * c, 0.0,
                 l_t * c, l_t * s, -l_t * r, -r * c, -r * s, -1.0)
    return np.array(rows).reshape(-1, 6)


def image_lines(normals: Array) -> Array:
    """(rho, theta) of the image lines n . (x, y, 1) = 0 for (N, 3) oriented plane normals."""
    a, b, c = normals[:, 0], normals[:, 1], normals[:, 2]
    return np.column_stack([-c / np.hypot(a, b), np.arctan2(b, a)])


def _cross(a: Array, b: Array) -> Array:
    """Row-wise cross products of (N, 3) arrays, on Python floats (np.cross costs ten times more on the few
    rows of a target, and so do nine column operations)."""
    return np.array([[a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0]
                     for (a0, a1, a2), (b0, b1, b2) in zip(a.tolist(), b.tolist())])


def _labels(n: int) -> tuple[str, ...]:
    return tuple(f"{name}{k + 1}" for k in range(n) for name in ("rho", "theta"))


@dataclass(frozen=True, eq=False)
class Lines:
    """s = (rho1, theta1, ...) of 3D lines given by a point and a direction each, in the object frame."""

    points_o: Array  # (N, 3)
    directions_o: Array  # (N, 3)
    labels: tuple[str, ...] = field(init=False)
    uses_image = False
    params_are_depths = False

    @property
    def units(self) -> tuple[str, ...]:
        """rho normalised, theta in radians."""
        return units_by_name(self.labels, {"theta": "rad"})

    def __post_init__(self) -> None:
        object.__setattr__(self, "labels", _labels(len(self.points_o)))

    def _camera_frame(self, cMo: Array) -> tuple[Array, Array]:
        R, t = cMo[:3, :3], cMo[:3, 3]
        return self.points_o @ R.T + t, self.directions_o @ R.T

    def value(self, obs: Observation) -> Array:
        P, d = self._camera_frame(obs.cMo)
        return image_lines(_cross(P, d)).reshape(-1)

    def params(self, obs: Observation) -> Array:
        """(A, B, C) per line: the plane through the line perpendicular to its interpretation plane."""
        P, d = self._camera_frame(obs.cMo)
        m = _cross(_cross(P, d), d)
        k = (m * P).sum(axis=1)
        return (m / k[:, None]).reshape(-1)

    def interaction(self, s: Array, params: Array) -> Array:
        p = params.reshape(-1, 3)
        return line_interaction(s[0::2], s[1::2], p[:, 0], p[:, 1], p[:, 2])

    def error(self, s: Array, s_star: Array) -> Array:
        e = s - s_star
        e[1::2] = wrap_angle(e[1::2])
        return e


@dataclass(frozen=True, eq=False)
class CylinderLimbs:
    """s = (rho1, theta1, rho2, theta2): the two image lines bounding a cylinder (axis point, direction, radius)."""

    point_o: Array
    direction_o: Array
    radius: float
    labels: tuple[str, ...] = ("rho1", "theta1", "rho2", "theta2")
    units = ("", "rad", "", "rad")
    uses_image = False
    params_are_depths = False

    def _axis(self, cMo: Array) -> tuple[Array, Array]:
        """The foot m of the perpendicular from the camera centre to the axis, and the axis direction."""
        R = cMo[:3, :3]
        d = R @ self.direction_o
        d = d / math.sqrt(float(d @ d))
        P = R @ self.point_o + cMo[:3, 3]
        return P - float(P @ d) * d, d

    def camera_inside(self, cMo: Array) -> bool:
        """True when the camera centre is inside the cylinder (it then sees no limbs)."""
        m, _ = self._axis(cMo)
        return bool(math.sqrt(float(m @ m)) <= self.radius)

    def lines(self, cMo: Array) -> Array:
        """(rho1, theta1, rho2, theta2) of the limb lines seen from pose cMo.

        The two tangent planes through the camera centre have the normals
        n = cos(phi) e1 +/- sin(phi) e2 with e1 = m / |m|, e2 = d x e1 and
        cos(phi) = R / |m|.
        """
        m, d = self._axis(cMo)
        distance = math.sqrt(float(m @ m))
        e1 = m / distance
        e2 = np.array([d[1] * e1[2] - d[2] * e1[1], d[2] * e1[0] - d[0] * e1[2], d[0] * e1[1] - d[1] * e1[0]])
        cos_phi = self.radius / distance
        sin_phi = math.sqrt(max(1.0 - cos_phi * cos_phi, 0.0))
        normals = np.array([cos_phi * e1 + sin_phi * e2, cos_phi * e1 - sin_phi * e2])
        return image_lines(normals).reshape(-1)

    def value(self, obs: Observation) -> Array:
        return self.lines(obs.cMo)

    def params(self, obs: Observation) -> Array:
        m, _ = self._axis(obs.cMo)
        k = float(m @ m - self.radius ** 2)
        return m / k

    def interaction(self, s: Array, params: Array) -> Array:
        A, B, C = params
        return line_interaction(s[0::2], s[1::2], np.full(2, A), np.full(2, B), np.full(2, C))

    def error(self, s: Array, s_star: Array) -> Array:
        e = s - s_star
        e[1::2] = wrap_angle(e[1::2])
        return e
