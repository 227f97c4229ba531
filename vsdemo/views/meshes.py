"""The 3D scene geometry of targets: what the 3D view draws, in the object (= world) frame (m).

``scene_geometry(target)`` gives a target's feature-point markers, its filled
plate (a ``Mesh`` of triangles: the card behind a square or a planar point
set, a polygon, a circle's disc), closed outlines, line segments, a sphere and
a cylinder mesh. The small geometry it is built from lives here too: points on
a 3D circle, the ear-clipping triangulation of a polygon, a plate extruded as a
prism, a closed cylinder mesh, the plate corners of a planar point set and the
2D convex hull (which ``outlines`` uses for a cylinder's silhouette).

>>> from vsdemo.targets import square
>>> geometry = scene_geometry(square(0.2))
>>> geometry.plate.vertices.shape, geometry.plate.faces.shape
((8, 3), (12, 3))
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..targets import Target, plane_normal

Array = np.ndarray

#: samples on a drawn circle, ellipse or cylinder rim
CURVE_SAMPLES = 64
#: thickness of a drawn plate (m), behind the face the goal camera sees
PLATE_THICKNESS = 0.004
#: the plate of a square or of a planar point set extends this fraction of its size beyond the points
PLATE_MARGIN = 0.25

_EMPTY3 = np.zeros((0, 3))


# --------------------------------------------------------------------------- small geometry


def _frame(normal: Array) -> tuple[Array, Array]:
    """Two unit vectors spanning the plane orthogonal to ``normal``."""
    n = normal / np.linalg.norm(normal)
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(n, helper)
    u /= np.linalg.norm(u)
    return u, np.cross(n, u)


def circle_points(center: Array, normal: Array, radius: float, samples: int = CURVE_SAMPLES) -> Array:
    """(samples, 3) points on the 3D circle of given centre, normal and radius."""
    u, v = _frame(np.asarray(normal, dtype=float))
    t = np.linspace(0.0, 2.0 * np.pi, samples, endpoint=False)
    return np.asarray(center, dtype=float) + radius * (np.cos(t)[:, None] * u + np.sin(t)[:, None] * v)


def triangulate_polygon(vertices_2d: Array) -> Array:
    """(n - 2, 3) triangles (vertex indices) of a simple polygon, convex or not (ear clipping).

    >>> triangulate_polygon(np.array([[0, 0], [2, 0], [2, 2], [1, 1], [0, 2]], float)).tolist()
    [[1, 2, 3], [0, 1, 3], [0, 3, 4]]
    """
    pts = np.asarray(vertices_2d, dtype=float)
    n = len(pts)
    area = 0.5 * float(np.sum(pts[:, 0] * np.roll(pts[:, 1], -1) - np.roll(pts[:, 0], -1) * pts[:, 1]))
    order = list(range(n)) if area >= 0 else list(range(n))[::-1]  # counter-clockwise

    def cross(o: Array, a: Array, b: Array) -> float:
        return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))

    triangles = []
    guard = 0
    while len(order) > 3 and guard < 10 * n * n:
        guard += 1
        m = len(order)
        for k in range(m):
            i, j, l = order[(k - 1) % m], order[k], order[(k + 1) % m]
            a, b, c = pts[i], pts[j], pts[l]
            if cross(a, b, c) <= 1e-15:
                continue  # reflex (or flat) corner: not an ear
            inside = False
            for q in order:
                if q in (i, j, l):
                    continue
                p = pts[q]
                if cross(a, b, p) >= 0 and cross(b, c, p) >= 0 and cross(c, a, p) >= 0:
                    inside = True
                    break
            if not inside:
                triangles.append([i, j, l])
                order.pop(k)
                break
        else:  # degenerate polygon: fan out the rest
            break
    for k in range(1, len(order) - 1):
        triangles.append([order[0], order[k], order[k + 1]])
    return np.array(triangles, dtype=np.int32).reshape(-1, 3)


def prism(polygon: Array, back: Array, thickness: float = PLATE_THICKNESS) -> tuple[Array, Array]:
    """A flat plate: (vertices, faces) of the polygon (n, 3) extruded by ``thickness`` along the unit ``back``."""
    polygon = np.asarray(polygon, dtype=float)
    n = len(polygon)
    u, v = _frame(back)
    flat = np.column_stack([(polygon - polygon.mean(axis=0)) @ u, (polygon - polygon.mean(axis=0)) @ v])
    tri = triangulate_polygon(flat)
    vertices = np.vstack([polygon, polygon + thickness * back])
    sides = [[i, (i + 1) % n, n + (i + 1) % n] for i in range(n)] + [[i, n + (i + 1) % n, n + i] for i in range(n)]
    faces = np.vstack([tri, tri + n, np.array(sides, dtype=np.int32)])
    return vertices, faces.astype(np.int32)


def cylinder_mesh(p0: Array, p1: Array, radius: float, samples: int = CURVE_SAMPLES) -> tuple[Array, Array]:
    """(vertices, faces) of the closed cylinder with end centres p0, p1."""
    axis = np.asarray(p1, dtype=float) - np.asarray(p0, dtype=float)
    rim0 = circle_points(p0, axis, radius, samples)
    rim1 = circle_points(p1, axis, radius, samples)
    vertices = np.vstack([rim0, rim1, [p0], [p1]])
    i = np.arange(samples)
    j = (i + 1) % samples
    c0, c1 = 2 * samples, 2 * samples + 1
    faces = np.vstack([np.column_stack([i, j, j + samples]), np.column_stack([i, j + samples, i + samples]),
                       np.column_stack([np.full(samples, c0), j, i]),
                       np.column_stack([np.full(samples, c1), i + samples, j + samples])])
    return vertices, faces.astype(np.int32)


def plate_corners(target: Target) -> Array | None:
    """(4, 3) corners of the plate behind a square or a planar point set: the points' x-y extent plus a margin.

    None when the points are not all in one z = const plane.
    """
    points = target.points
    if np.ptp(points[:, 2]) > 1e-9:
        return None
    low, high = points[:, :2].min(axis=0), points[:, :2].max(axis=0)
    margin = PLATE_MARGIN * float(max(high - low)) if np.any(high > low) else 0.05
    (x0, y0), (x1, y1) = low - margin, high + margin
    z = float(points[0, 2])
    return np.array([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]])


def convex_hull(points: Array) -> Array:
    """(h, 2) convex hull of 2D points, counter-clockwise (Andrew's monotone chain)."""
    pts = np.unique(np.asarray(points, dtype=float), axis=0)
    if len(pts) < 3:
        return pts
    pts = pts[np.lexsort((pts[:, 1], pts[:, 0]))]

    def half(sequence: Array) -> list[Array]:
        chain: list[Array] = []
        for p in sequence:
            while len(chain) >= 2 and ((chain[-1][0] - chain[-2][0]) * (p[1] - chain[-2][1])
                                       - (chain[-1][1] - chain[-2][1]) * (p[0] - chain[-2][0])) <= 0:
                chain.pop()
            chain.append(p)
        return chain

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


# --------------------------------------------------------------------------- 3D scene


@dataclass(frozen=True)
class Mesh:
    vertices: Array  # (V, 3) m, object frame
    faces: Array  # (F, 3) int32


@dataclass(frozen=True)
class SceneGeometry:
    """What the 3D view draws of a target, in the object frame (m).

    ``markers`` are the feature points (one colour each); ``plate`` is the
    filled body of a flat target (square and planar point sets: a card with a
    margin; polygon: the polygon; circle: the disc); ``body`` the solid of a
    cylinder; ``outlines`` closed polylines (polygon edges, circle rim);
    ``segments`` (M, 2, 3) drawn line pieces (a line target, the cylinder's
    axis); ``sphere`` (centre, radius).
    """

    kind: str
    markers: Array = field(default_factory=lambda: _EMPTY3)
    plate: Mesh | None = None
    body: Mesh | None = None
    outlines: tuple[Array, ...] = ()
    segments: Array = field(default_factory=lambda: np.zeros((0, 2, 3)))
    sphere: tuple[Array, float] | None = None
    marker_radius: float = 0.012


def _back(normal: Array, centre: Array, viewer: Array | None) -> Array:
    """The unit normal pointing away from the viewer (the goal camera): the plate's thickness goes there."""
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    if viewer is not None and float(n @ (np.asarray(viewer, dtype=float) - centre)) > 0:
        n = -n
    return n


def scene_geometry(target: Target, viewer: Array | None = None) -> SceneGeometry:
    """The 3D drawing of a target; ``viewer`` (3,) is the goal camera's position (object frame), for the plate side."""
    kind = target.kind
    pts = np.asarray(target.points, dtype=float)
    scale = target.size if target.size is not None else (2 * target.radius if target.radius else float(np.ptp(pts)))
    marker_radius = max(0.004, min(0.012, 0.06 * scale)) if scale else 0.012
    if kind == "point":  # a single point (the two-camera study's)
        return SceneGeometry(kind, markers=pts, marker_radius=0.008)
    if kind in ("square", "points"):
        corners = plate_corners(target)
        plate = None
        if corners is not None:
            plate = Mesh(*prism(corners, _back(np.array([0.0, 0.0, 1.0]), corners.mean(axis=0), viewer)))
        outlines = (pts,) if kind == "square" else ()
        return SceneGeometry(kind, markers=pts, plate=plate, outlines=outlines, marker_radius=marker_radius)
    if kind == "polygon":
        normal = target.normal if target.normal is not None else plane_normal(pts)
        plate = Mesh(*prism(pts, _back(normal, pts.mean(axis=0), viewer)))
        return SceneGeometry(kind, markers=pts, plate=plate, outlines=(pts,), marker_radius=marker_radius)
    if kind == "circle":
        rim = circle_points(target.center, target.normal, target.radius)
        plate = Mesh(*prism(rim, _back(target.normal, target.center, viewer)))
        return SceneGeometry(kind, plate=plate, outlines=(rim,), markers=np.asarray(target.center)[None, :],
                             marker_radius=0.006)
    if kind == "sphere":
        return SceneGeometry(kind, sphere=(np.asarray(target.center, dtype=float), float(target.radius)))
    if kind == "cylinder":
        half = 0.5 * float(target.size) * np.asarray(target.direction)
        p0, p1 = target.center - half, target.center + half
        return SceneGeometry(kind, body=Mesh(*cylinder_mesh(p0, p1, target.radius)),
                             segments=np.array([[p0 - 0.1 * half, p1 + 0.1 * half]]))
    if kind == "lines":
        return SceneGeometry(kind, segments=pts.reshape(-1, 2, 3), markers=pts, marker_radius=0.006)
    raise ValueError(f"unknown target kind {kind!r}")
