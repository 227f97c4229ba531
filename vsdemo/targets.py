"""Targets: what the camera looks at, described in the object frame.

The object frame is the world frame of the simulation: the target does not
move, the camera does (``wMc = inverse(cMo)``). Every target has ``points``:
the corners of a square or polygon, the points of a point set, or points
sampled on a circle, sphere, cylinder or line set. They are what the image
shows, what "in view" counts and what must stay in front of the camera; the
geometric primitives (centre, normal, radius, axis, lines) are what the
features of that target use.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]

#: how many points are sampled on a circle to draw it and to test its visibility
RIM_SAMPLES = 16


@dataclass(frozen=True, eq=False)
class Target:
    """A rigid target: its kind, its (N, 3) points in the object frame, and its primitives."""

    kind: str
    points: Array
    size: float | None = None
    center: Array | None = None  # circle, sphere
    normal: Array | None = None  # circle, polygon, square (unit)
    radius: float | None = None  # circle, sphere, cylinder
    direction: Array | None = None  # cylinder axis (unit)
    lines: Array | None = None  # (M, 6) point and unit direction per line

    @property
    def n_points(self) -> int:
        return int(self.points.shape[0])

    @property
    def is_planar(self) -> bool:
        """True when all points lie in one plane (rank of the centred point cloud below 3)."""
        centred = self.points - self.points.mean(axis=0)
        return bool(np.linalg.matrix_rank(centred, tol=1e-9) < 3)

    @property
    def edges(self) -> tuple[tuple[int, int], ...]:
        """Consecutive vertex pairs of a square or polygon, closing the loop."""
        n = self.n_points
        return tuple((i, (i + 1) % n) for i in range(n))


def square(size: float) -> Target:
    """A square of side ``size`` (m), centred on the object origin, in the object's z = 0 plane.

    Corners are listed counter-clockwise seen from +z, starting at (-s/2, -s/2),
    as in ViSP's four-point IBVS tutorial.

    >>> square(0.2).points
    array([[-0.1, -0.1,  0. ],
           [ 0.1, -0.1,  0. ],
           [ 0.1,  0.1,  0. ],
           [-0.1,  0.1,  0. ]])
    """
    h = 0.5 * float(size)
    points = np.array([[-h, -h, 0.0], [h, -h, 0.0], [h, h, 0.0], [-h, h, 0.0]])
    return Target(kind="square", points=points, size=float(size), normal=np.array([0.0, 0.0, 1.0]))


def point_cloud(points: ArrayLike) -> Target:
    """Any rigid set of 3D points (m) given in the object frame."""
    return Target(kind="points", points=np.array(points, dtype=float).reshape(-1, 3))


def plane_normal(points: ArrayLike) -> Array:
    """The unit normal of the best plane through the points (last right singular vector)."""
    pts = np.asarray(points, dtype=float)
    return np.linalg.svd(pts - pts.mean(axis=0))[2][-1]


def polygon(points: ArrayLike) -> Target:
    """A planar polygon: its vertices in order (any shape), in the object frame."""
    pts = np.array(points, dtype=float).reshape(-1, 3)
    return Target(kind="polygon", points=pts, normal=plane_normal(pts))


def _unit(v: ArrayLike) -> Array:
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def _rim(center: Array, normal: Array, radius: float, samples: int = RIM_SAMPLES) -> Array:
    """Points on the circle of given centre, normal and radius."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = _unit(np.cross(normal, helper))
    v = np.cross(normal, u)
    t = np.linspace(0.0, 2.0 * np.pi, samples, endpoint=False)
    return center + radius * (np.cos(t)[:, None] * u + np.sin(t)[:, None] * v)


def circle(radius: float, center: ArrayLike = (0.0, 0.0, 0.0), normal: ArrayLike = (0.0, 0.0, 1.0)) -> Target:
    c, n = np.asarray(center, dtype=float), _unit(normal)
    return Target(kind="circle", points=_rim(c, n, radius), center=c, normal=n, radius=float(radius))


def sphere(radius: float, center: ArrayLike = (0.0, 0.0, 0.0)) -> Target:
    """A sphere; its points are the six extreme points along the object axes."""
    c = np.asarray(center, dtype=float)
    points = c + radius * np.vstack([np.eye(3), -np.eye(3)])
    return Target(kind="sphere", points=points, center=c, radius=float(radius))


def cylinder(radius: float, point: ArrayLike, direction: ArrayLike, length: float) -> Target:
    """An infinite cylinder (axis point, direction, radius); ``length`` (m) only bounds what is drawn and checked."""
    p, d = np.asarray(point, dtype=float), _unit(direction)
    points = np.vstack([_rim(p - 0.5 * length * d, d, radius, 8), _rim(p + 0.5 * length * d, d, radius, 8)])
    return Target(kind="cylinder", points=points, center=p, direction=d, radius=float(radius), size=float(length))


def line_set(lines: ArrayLike, length: float = 0.2) -> Target:
    """3D lines given as (px, py, pz, dx, dy, dz); points at p -/+ length/2 along each direction."""
    rows = np.array(lines, dtype=float).reshape(-1, 6)
    directions = rows[:, 3:] / np.linalg.norm(rows[:, 3:], axis=1, keepdims=True)
    starts = rows[:, :3] - 0.5 * length * directions
    ends = rows[:, :3] + 0.5 * length * directions
    points = np.stack([starts, ends], axis=1).reshape(-1, 3)
    return Target(kind="lines", points=points, lines=np.column_stack([rows[:, :3], directions]), size=length)
