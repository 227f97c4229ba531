"""Drawable geometry computed from the core: what the 3D scene and the camera image draw, for every target kind.

The web app holds no math: every coordinate it draws comes from here (or from
a recorded ``Result``). Two families of functions, pure numpy, no drawing
library:

- ``scene_geometry(target)``: the target in 3D, in the object (= world)
  frame: feature-point markers, a filled plate (a mesh of triangles), closed
  outlines, line segments, a sphere, a cylinder mesh;
- ``image_outline(target, camera, cMo)``: what the camera sees of it, in
  pixels: the filled plate, the closed outlines (polygon, circle rim, the
  sphere's ellipse, the cylinder's silhouette), the cylinder's two limb lines
  and a line target's image lines clipped to the image, the line segments;
- ``feature_overlay(feature_type, labels, values, camera)``: the image
  primitives that a feature vector stands for (image lines, ellipses,
  segments, centre of gravity with orientation), so that the current and the
  desired features of a run can be drawn from ``Result.features`` and
  ``Result.desired_features``;
- ``tracked_points(target)``: the object points whose image trajectories the
  image view draws (the points of a point target; the centre of a circle or
  sphere; the axis point of a cylinder; a point of each line);
- ``rendered_image(scenario, target, cMo, seed)``: the camera image itself, as
  ``vsdemo.vision.render`` renders it with the scenario's ``[measurement]``
  image noise and blur, in the print ``image_style(scenario)`` chooses (the
  dots of a point target, the dark blob of a polygon or of moment features);
- ``epipolar_view(camera1, c1Mo, camera2, c2Mo, points_o)``,
  ``homography_candidates(camera, c1Mo, c2Mo, points_o)`` and
  ``stereo_frame(stereo_result, k)``: the two-view lessons: the essential
  matrix, epipoles and clipped epipolar lines of two views; the candidate
  motions of a plane's homography drawn as ghost cameras (true, visible
  impostor, rejected); a stereo run's images at iteration k with the true and
  the nominal rig's epipolar lines.

>>> from vsdemo.targets import square
>>> from vsdemo.camera import PinholeCamera
>>> from vsdemo.geometry import pose_from_vector
>>> outline = image_outline(square(0.2), PinholeCamera(), pose_from_vector([0, 0, 1, 0, 0, 0]))
>>> outline.outlines[0].round(1).tolist()
[[240.0, 160.0], [400.0, 160.0], [400.0, 320.0], [240.0, 320.0]]
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .camera import PinholeCamera, project_points, transform_points
from .features.lines import CylinderLimbs, image_lines
from .features.moments import EllipseMoments, ellipse_from_conic
from .geometry import inverse, thetau_from_rotation
from .targets import Target, plane_normal
from .vision.epipolar import epipolar_lines, epipoles, essential_from_pose, fundamental_from_essential
from .vision.homography import (PlanarMotion, decompose_homography_in_pixels, homography_dlt,
                                homography_in_normalised, normalise_euclidean_homography, visible_solutions)

Array = np.ndarray

#: samples on a drawn circle, ellipse or cylinder rim
CURVE_SAMPLES = 64
#: thickness of a drawn plate (m), behind the face the goal camera sees
PLATE_THICKNESS = 0.004
#: the plate of a square or of a planar point set extends this fraction of its size beyond the points
PLATE_MARGIN = 0.25

_EMPTY2 = np.zeros((0, 2))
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


def clip_line(a: float, b: float, c: float, width: float, height: float) -> Array | None:
    """The part of the pixel line a u + b v = c inside [0, width] x [0, height]: (2, 2) end points, or None."""
    found = []
    if abs(b) > 1e-12:
        for u in (0.0, width):
            v = (c - a * u) / b
            if -1e-9 <= v <= height + 1e-9:
                found.append((u, v))
    if abs(a) > 1e-12:
        for v in (0.0, height):
            u = (c - b * v) / a
            if -1e-9 <= u <= width + 1e-9:
                found.append((u, v))
    if len(found) < 2:
        return None
    pts = np.array(found)
    direction = np.array([-b, a])
    t = pts @ direction
    ends = pts[[int(np.argmin(t)), int(np.argmax(t))]]
    if np.linalg.norm(ends[1] - ends[0]) < 1e-9:
        return None
    return ends


def clip_normalized_lines(rho_theta: Array, camera: PinholeCamera) -> Array:
    """(M, 2, 2) pixel segments of the normalised image lines x cos(theta) + y sin(theta) = rho inside the image.

    Lines that miss the image are left out.
    """
    out = []
    for rho, theta in np.asarray(rho_theta, dtype=float).reshape(-1, 2):
        if not (np.isfinite(rho) and np.isfinite(theta)):
            continue
        ct, st = np.cos(theta), np.sin(theta)
        # x = (u - cx) / fx, y = (v - cy) / fy
        a, b = ct / camera.fx, st / camera.fy
        c = rho + camera.cx * ct / camera.fx + camera.cy * st / camera.fy
        segment = clip_line(a, b, c, camera.width, camera.height)
        if segment is not None:
            out.append(segment)
    return np.array(out).reshape(-1, 2, 2)


def ellipse_points(xg: float, yg: float, n20: float, n11: float, n02: float,
                   samples: int = CURVE_SAMPLES) -> Array | None:
    """(samples, 2) normalised points on the ellipse of centre (xg, yg) and normalised centred moments n_ij.

    A uniform ellipse with centred second moments mu_ij / a = n_ij has the
    boundary (x - xg)^T N^-1 (x - xg) = 4 with N = [[n20, n11], [n11, n02]].
    None when N is not positive definite.
    """
    N = np.array([[n20, n11], [n11, n02]], dtype=float)
    if not np.all(np.isfinite(N)) or not np.isfinite(xg) or not np.isfinite(yg):
        return None
    try:
        root = np.linalg.cholesky(4.0 * N)
    except np.linalg.LinAlgError:
        return None
    t = np.linspace(0.0, 2.0 * np.pi, samples, endpoint=False)
    return np.array([xg, yg]) + np.column_stack([np.cos(t), np.sin(t)]) @ root.T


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
    if kind == "point":  # the stereo study's single point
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


# --------------------------------------------------------------------------- camera image


@dataclass(frozen=True)
class ImageOutline:
    """What the camera sees of a target at one pose, in pixels of its image.

    ``plate`` (n, 2) is the filled region (None when not wholly in front);
    ``outlines`` closed polylines; ``lines`` (M, 2, 2) infinite image lines
    clipped to the image (a cylinder's limbs, a line target's lines);
    ``segments`` (M, 2, 2) the drawn pieces of a line target (NaN when an end is
    behind the camera).
    """

    plate: Array | None = None
    outlines: tuple[Array, ...] = ()
    lines: Array = field(default_factory=lambda: np.zeros((0, 2, 2)))
    segments: Array = field(default_factory=lambda: np.zeros((0, 2, 2)))


def _project_all(camera: PinholeCamera, cMo: Array, points_o: Array) -> Array | None:
    pixels, in_front = project_points(camera, cMo, points_o)
    return pixels if in_front.all() else None


def sphere_outline(center_o: Array, radius: float, cMo: Array, camera: PinholeCamera,
                   samples: int = CURVE_SAMPLES) -> Array | None:
    """(samples, 2) pixels on the image ellipse of a sphere (its conic), or None when it is not an ellipse in front."""
    conic = EllipseMoments("sphere", np.asarray(center_o, dtype=float), float(radius)).conic(cMo)
    X0 = transform_points(cMo, np.asarray(center_o, dtype=float)[None, :])[0]
    if X0[2] <= radius:  # the sphere reaches the camera's plane: its outline is no ellipse
        return None
    return _conic_points(conic, camera, samples)


def _conic_points(conic: Array, camera: PinholeCamera, samples: int) -> Array | None:
    Q2 = conic[:2, :2]
    if np.linalg.det(Q2) <= 0:
        return None
    xg, yg, S = ellipse_from_conic(conic)
    xy = ellipse_points(xg, yg, S[0, 0], S[0, 1], S[1, 1], samples)
    return None if xy is None else camera.normalized_to_pixel(xy)


def cylinder_limbs(target: Target, cMo: Array, camera: PinholeCamera) -> Array:
    """(2, 2, 2) pixel segments of the cylinder's limb lines inside the image (fewer when a limb misses it)."""
    limbs = CylinderLimbs(target.center, target.direction, target.radius)
    if limbs.camera_inside(cMo):
        return np.zeros((0, 2, 2))
    return clip_normalized_lines(limbs.lines(cMo).reshape(-1, 2), camera)


def image_outline(target: Target, camera: PinholeCamera, cMo: Array) -> ImageOutline:
    """The target in the camera image at pose cMo (pixels of ``camera``)."""
    kind = target.kind
    cMo = np.asarray(cMo, dtype=float)
    if kind in ("square", "points", "polygon"):
        corners = plate_corners(target) if kind != "polygon" else target.points
        plate = _project_all(camera, cMo, corners) if corners is not None else None
        outline = _project_all(camera, cMo, target.points) if kind != "points" else None
        return ImageOutline(plate=plate, outlines=() if outline is None else (outline,))
    if kind == "circle":
        rim = _project_all(camera, cMo, circle_points(target.center, target.normal, target.radius))
        return ImageOutline(plate=rim, outlines=() if rim is None else (rim,))
    if kind == "sphere":
        outline = sphere_outline(target.center, target.radius, cMo, camera)
        return ImageOutline(plate=outline, outlines=() if outline is None else (outline,))
    if kind == "cylinder":
        half = 0.5 * float(target.size) * np.asarray(target.direction)
        n = CURVE_SAMPLES // 2  # per rim: the hull below is plain Python, keep it cheap per frame
        rims = np.vstack([circle_points(target.center - half, target.direction, target.radius, n),
                          circle_points(target.center + half, target.direction, target.radius, n)])
        pixels = _project_all(camera, cMo, rims)
        hull = None if pixels is None else convex_hull(pixels)  # a convex body's image is its points' hull
        return ImageOutline(plate=hull, outlines=() if hull is None else (hull,),
                            lines=cylinder_limbs(target, cMo, camera))
    if kind == "lines":
        pixels, _ = project_points(camera, cMo, target.points)
        P = transform_points(cMo, target.lines[:, :3])
        d = target.lines[:, 3:] @ cMo[:3, :3].T
        rho_theta = image_lines(np.cross(P, d))
        return ImageOutline(lines=clip_normalized_lines(rho_theta, camera), segments=pixels.reshape(-1, 2, 2))
    if kind == "point":  # nothing but the point itself, which the image view draws as the tracked point
        return ImageOutline()
    raise ValueError(f"unknown target kind {kind!r}")


# --------------------------------------------------------------------------- feature overlays


@dataclass(frozen=True)
class Overlay:
    """Image primitives that a feature vector stands for, in pixels.

    ``lines`` (M, 2, 2) clipped image lines; ``curves`` closed polylines
    (ellipses); ``segments`` (M, 2, 2) image segments; ``axes`` (M, 2, 2) an
    orientation axis through ``centres`` (M, 2).
    """

    lines: Array = field(default_factory=lambda: np.zeros((0, 2, 2)))
    curves: tuple[Array, ...] = ()
    segments: Array = field(default_factory=lambda: np.zeros((0, 2, 2)))
    centres: Array = field(default_factory=lambda: _EMPTY2)
    axes: Array = field(default_factory=lambda: np.zeros((0, 2, 2)))

    @property
    def empty(self) -> bool:
        return not (len(self.lines) or self.curves or len(self.segments) or len(self.centres))


#: half length of a drawn orientation axis, in normalised image units (80 px at f = 800)
AXIS_HALF_LENGTH = 0.1


def feature_overlay(feature_type: str, labels: tuple[str, ...], values: Array, camera: PinholeCamera) -> Overlay:
    """The drawable primitives of a feature vector ``values`` (with ``labels``), in pixels of ``camera``.

    Feature types without a picture of their own (points: the points are drawn
    from the image points) give an empty overlay. ``camera`` is the camera the
    features' normalised coordinates refer to (the believed camera for
    features measured in the image).
    """
    s = np.asarray(values, dtype=float)
    if feature_type in ("lines", "cylinder"):
        return Overlay(lines=clip_normalized_lines(s.reshape(-1, 2), camera))
    if feature_type == "ellipse":
        xy = ellipse_points(*s[:5])
        curves = () if xy is None else (camera.normalized_to_pixel(xy),)
        return Overlay(curves=curves, centres=camera.normalized_to_pixel(s[None, :2]))
    if feature_type in ("segments", "segments_normalized"):
        rows = s.reshape(-1, 4)
        if feature_type == "segments_normalized":
            length = 1.0 / rows[:, 2]
            middle = rows[:, :2] * length[:, None]
        else:
            length, middle = rows[:, 2], rows[:, :2]
        half = 0.5 * length[:, None] * np.column_stack([np.cos(rows[:, 3]), np.sin(rows[:, 3])])
        ends = np.stack([middle + half, middle - half], axis=1)
        return Overlay(segments=camera.normalized_to_pixel(ends.reshape(-1, 2)).reshape(-1, 2, 2))
    if feature_type in ("moments", "moments_cog_area_alpha"):
        named = dict(zip(labels, s))
        if feature_type == "moments":
            an = named["an"]
            centre = np.array([named["xn"] / an, named["yn"] / an])
        else:
            centre = np.array([named["xg"], named["yg"]])
        alpha = named["alpha"]
        half = AXIS_HALF_LENGTH * np.array([np.cos(alpha), np.sin(alpha)])
        axis = camera.normalized_to_pixel(np.array([centre - half, centre + half]))
        return Overlay(centres=camera.normalized_to_pixel(centre[None, :]), axes=axis[None])
    return Overlay()


def overlay_camera(scenario) -> PinholeCamera:  # type: ignore[no-untyped-def]
    """The camera whose normalised coordinates a scenario's features use: the believed one if measured in the image."""
    from .scenario import IMAGE_MEASURED

    return scenario.believed_camera if scenario.features in IMAGE_MEASURED else scenario.camera


# --------------------------------------------------------------------------- trajectories


def tracked_points(target: Target) -> Array:
    """(P, 3) object points whose image trajectories are drawn: a point target's points, else its centre(s)."""
    if target.kind in ("square", "points", "polygon", "point"):
        return np.asarray(target.points, dtype=float)
    if target.kind in ("circle", "sphere", "cylinder"):
        return np.asarray(target.center, dtype=float)[None, :]
    return np.asarray(target.lines[:, :3], dtype=float)


def project_track(camera: PinholeCamera, cMo: Array, points_o: Array) -> tuple[Array, Array]:
    """Pixels (K+1, P, 2) and in-front flags (K+1, P) of object points along poses cMo (K+1, 4, 4).

    Points behind the camera get NaN pixels.
    """
    cMo = np.asarray(cMo, dtype=float)
    points_c = np.einsum("kij,nj->kni", cMo[:, :3, :3], points_o) + cMo[:, None, :3, 3]
    in_front = camera.projection_depth(points_c) > 0.0
    return camera.normalized_to_pixel(camera.project_normalized(points_c)), in_front


#: the image noise of the triangulation display (pixels; the triangulation lesson's figure), frozen by its seed
TRIANGULATION_NOISE_PX = 0.5
#: below this baseline (m) two views give no useful depth: the display says so instead of drawing
MIN_TRIANGULATION_BASELINE = 1e-3
#: triangulated points farther than this from the true ones (m) are not drawn (they leave the scene)
MAX_DRAWN_TRIANGULATION_ERROR = 2.0


@dataclass(frozen=True)
class TriangulationView:
    """The target's points triangulated from two noisy views (world = object frame, m).

    ``points_w`` (N, 3) the triangulated points (NaN rows when not drawn), ``rays`` (2N, 2, 3)
    the segments from each optical centre to each triangulated point, ``errors`` (N,) the 3D
    error of each point (m), ``baseline`` (m), ``readout`` (markdown). Both images get the same
    seeded noise at every frame, so what changes along a run is the geometry only.
    """

    points_w: Array
    rays: Array
    errors: Array
    baseline: float
    readout: str


def triangulation_view(camera: PinholeCamera, c1Mo: Array, c2Mo: Array, points_o: Array,
                       sigma: float = TRIANGULATION_NOISE_PX, seed: int = 0) -> TriangulationView:
    """Triangulate points_o (N, 3) seen by views 1 (c1Mo, the goal) and 2 (c2Mo, the current
    camera) through ``camera`` with ``sigma`` pixels of seeded noise (vsdemo.vision.triangulation).

    >>> from vsdemo.geometry import pose_from_vector
    >>> from vsdemo.targets import square
    >>> view = triangulation_view(PinholeCamera(), pose_from_vector([0, 0, 0.75, 0, 0, 0]),
    ...                           pose_from_vector([0.15, -0.1, 1.0, 10, -10, 50]), square(0.2).points, sigma=0.0)
    >>> bool(view.errors.max() < 1e-12), round(view.baseline, 3)
    (True, 0.35)
    """
    from .vision.triangulation import triangulate_in_world

    points_o = np.asarray(points_o, dtype=float)
    wMc1, wMc2 = inverse(np.asarray(c1Mo, dtype=float)), inverse(np.asarray(c2Mo, dtype=float))
    baseline = float(np.linalg.norm(wMc1[:3, 3] - wMc2[:3, 3]))
    n = len(points_o)
    nothing = np.full((n, 3), np.nan)
    if baseline < MIN_TRIANGULATION_BASELINE:
        return TriangulationView(nothing, np.zeros((0, 2, 3)), np.full(n, np.nan), baseline,
                                 f"The optical centres are {baseline * 1000:.2f} mm apart: two views that close "
                                 "are too close to give a depth (the display stops below "
                                 f"{MIN_TRIANGULATION_BASELINE * 1000:g} mm).")
    rng = np.random.default_rng(seed)
    pixels = [camera.normalized_to_pixel(camera.project_normalized(transform_points(cMo, points_o)))
              + rng.normal(0.0, sigma, (n, 2)) for cMo in (c1Mo, c2Mo)]
    normalised = [camera.pixel_to_normalized(p) for p in pixels]
    with np.errstate(all="ignore"):
        found = triangulate_in_world(normalised[0], normalised[1], wMc1, wMc2)
    errors = np.linalg.norm(found - points_o, axis=1)
    drawn = np.where((errors < MAX_DRAWN_TRIANGULATION_ERROR)[:, None], found, np.nan)
    rays = np.array([[centre, point] for point in drawn if np.all(np.isfinite(point))
                     for centre in (wMc1[:3, 3], wMc2[:3, 3])]).reshape(-1, 2, 3)
    shown = errors[np.all(np.isfinite(drawn), axis=1)]
    hidden = n - len(shown)
    figures = (f"mean 3D error **{shown.mean() * 1000:.1f} mm**, largest {shown.max() * 1000:.1f} mm" if len(shown)
               else "no point within the scene")
    if hidden:
        figures += f"; {hidden} point{'s' if hidden > 1 else ''} not drawn (more than " \
                   f"{MAX_DRAWN_TRIANGULATION_ERROR:g} m off)"
    apart = f"{baseline * 1000:.0f}" if baseline >= 0.01 else f"{baseline * 1000:.1f}"
    readout = (f"Triangulated from the goal view and the current view, {apart} mm apart, with "
               f"{sigma:g} px of noise in each image: {figures}.")
    return TriangulationView(drawn, rays, errors, baseline, readout)


# --------------------------------------------------------------------------- where the camera and the target are


def world_poses(scenario, cMo: Array) -> tuple[Array, Array]:  # type: ignore[no-untyped-def]
    """(wMc, wMo), (K, 4, 4) each: the camera and the target in the world along poses cMo (K, 4, 4).

    Eye-in-hand (and a stereo rig, whose cMo is the object in the end-effector frame): the world
    is the object frame, wMo = I and wMc = cMo^-1. Eye-to-hand: the camera is fixed where the
    goal camera is, wMc = cdMo^-1, and the target moves, wMo = wMc cMo, reaching the world
    origin at the goal.

    >>> from vsdemo.lessons import load_lesson
    >>> s = load_lesson("eye-to-hand")
    >>> wMc, wMo = world_poses(s, s.cdMo[None])
    >>> bool(np.allclose(wMo[0], np.eye(4)))
    True
    """
    cMo = np.asarray(cMo, dtype=float)
    if scenario.camera_mount != "eye_to_hand":
        return np.linalg.inv(cMo), np.broadcast_to(np.eye(4), cMo.shape).copy()
    wMc = np.linalg.inv(scenario.cdMo)
    return np.broadcast_to(wMc, cMo.shape).copy(), wMc @ cMo


#: the direction the 3D view looks at a lesson from (world frame: y down, the cameras on the -z side)
OVERVIEW_DIRECTION = np.array([0.7, -0.5, -0.95]) / np.linalg.norm([0.7, -0.5, -0.95])


def overview_viewpoint(points_w: Array, margin: float = 2.6) -> tuple[Array, Array]:
    """(position, look_at) of a 3D-view camera that frames the points (N, 3) of a lesson's scene:
    it looks at the centre of their bounding box from ``OVERVIEW_DIRECTION``, ``margin`` times
    their radius away (at least 0.5 m).

    >>> position, look_at = overview_viewpoint(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, -1.0]]))
    >>> look_at.tolist(), round(float(np.linalg.norm(position - look_at)), 2)
    ([0.0, 0.0, -0.5], 1.3)
    """
    points_w = np.asarray(points_w, dtype=float).reshape(-1, 3)
    points_w = points_w[np.all(np.isfinite(points_w), axis=1)]
    if not len(points_w):
        return OVERVIEW_DIRECTION.copy(), np.zeros(3)
    centre = 0.5 * (points_w.min(axis=0) + points_w.max(axis=0))
    radius = float(np.linalg.norm(points_w - centre, axis=1).max())
    return centre + max(0.5, margin * radius) * OVERVIEW_DIRECTION, centre


def goal_camera_pose(scenario) -> Array:  # type: ignore[no-untyped-def]
    """Where the app draws the goal camera: wMc = cdMo^-1, or for a stereo rig its left camera
    (the end-effector at the goal times the nominal eMl)."""
    wMc = np.linalg.inv(scenario.cdMo)
    return wMc @ scenario.stereo.rig.eMl if scenario.stereo is not None else wMc


def lesson_viewpoint(scenario) -> tuple[Array, Array]:  # type: ignore[no-untyped-def]
    """(position, look_at) of the 3D view that frames a lesson: its target at the start and at the
    goal, the goal camera and the start gizmo (``overview_viewpoint``)."""
    points_o = scenario.target.build().points
    wMo_start = world_poses(scenario, scenario.cMo[None])[1][0]
    return overview_viewpoint(np.vstack([transform_points(wMo_start, points_o), points_o,
                                         goal_camera_pose(scenario)[None, :3, 3],
                                         start_gizmo_pose(scenario, scenario.cMo)[None, :3, 3]]))


def start_gizmo_pose(scenario, cMo: Array) -> Array:  # type: ignore[no-untyped-def]
    """The pose of the app's draggable start: the start camera (eye-in-hand; the end-effector of a
    stereo rig), or the target at its start (eye-to-hand, the camera being fixed)."""
    wMc, wMo = world_poses(scenario, np.asarray(cMo, dtype=float)[None])
    return wMo[0] if scenario.camera_mount == "eye_to_hand" else wMc[0]


def start_from_gizmo(scenario, wMg: Array) -> Array:  # type: ignore[no-untyped-def]
    """The start cMo that a dragged gizmo pose wMg stands for (inverse of ``start_gizmo_pose``)."""
    wMg = np.asarray(wMg, dtype=float)
    return scenario.cdMo @ wMg if scenario.camera_mount == "eye_to_hand" else np.linalg.inv(wMg)


# --------------------------------------------------------------------------- rendered camera image

#: feature types measured on a region (its moments): the target is printed as a dark blob, not as dots
REGION_FEATURES = ("moments", "moments_cog_area_alpha")


def image_style(scenario) -> str:  # type: ignore[no-untyped-def]
    """How the target is printed in the rendered image: "blob" (a dark polygon) or "dots" (one dot per point).

    A polygon target is a blob, and so is a square whose features are region moments; other targets
    (points, a square with point, line or segment features; circles, spheres, ... which have their own
    look) use "dots", the only print that ``[measurement] source = "image"`` measures.
    """
    kind = scenario.target.kind
    if kind == "polygon" or (kind == "square" and scenario.features in REGION_FEATURES):
        return "blob" if scenario.measurement.source != "image" else "dots"
    return "dots"


def rendered_image(scenario, target: Target, cMo: Array, seed: int = 0, *,  # type: ignore[no-untyped-def]
                   style: str | None = None) -> Array:
    """The camera image (H, W) uint8 at pose cMo, with the scenario's [measurement] image_noise and blur_sigma.

    ``seed`` seeds the noise (the app uses the frame index, so a frame always shows the same noise);
    ``style`` overrides ``image_style(scenario)``.
    """
    from .vision.render import render_target

    m = scenario.measurement
    return render_target(scenario.camera, target, np.asarray(cMo, dtype=float),
                         style=style or image_style(scenario), noise_sigma=m.image_noise, blur_sigma=m.blur_sigma,
                         seed=int(seed))


# --------------------------------------------------------------------------- two views and stereo

#: below this distance (m) between two optical centres the epipolar geometry is undefined (E = 0)
MIN_BASELINE = 1e-9
#: below this spread s1 - s3 of the normalised homography's singular values, H is a rotation (no plane information)
MIN_HOMOGRAPHY_SPREAD = 1e-6
#: below this rotation (rad) a homography with no plane information means "the two views are the same"
SAME_VIEW_ANGLE = 1e-6


def _matrix_block(name: str, M: Array) -> str:
    """A 3x3 matrix as a fenced markdown block, 3 decimals per entry."""
    rows = [" ".join(f"{x + 0.0:7.3f}" for x in row) for row in np.asarray(M, dtype=float)]
    pad = " " * (len(name) + 3)
    return "```\n" + "\n".join((f"{name} = " if i == 0 else pad) + f"[{r} ]" for i, r in enumerate(rows)) + "\n```"


def _clip_epipolar(line: Array, width: float, height: float) -> Array | None:
    """The pixel line a u + b v + c = 0 (epipolar.epipolar_lines' form) clipped to the image, or None."""
    a, b, c = (float(x) for x in line)
    if not (np.isfinite(a) and np.isfinite(b) and np.isfinite(c)):
        return None
    return clip_line(a, b, -c, width, height)


def _angle_between(a: Array, b: Array) -> float:
    """The angle (rad) between two vectors, accurate near 0 and pi."""
    return float(np.arctan2(np.linalg.norm(np.cross(a, b)), float(np.dot(a, b))))


def _pixel(p: Array | None) -> str:
    return "at infinity" if p is None else f"({p[0]:.1f}, {p[1]:.1f}) px"


@dataclass(frozen=True)
class EpipolarView:
    """The epipolar geometry of two views of the same points, in pixels.

    View 1 is the goal camera, view 2 the current one; ``E`` (3x3) is the
    essential matrix of ``c2Mc1`` (``x2~^T E x1~ = 0``, normalised points) and
    ``F`` (3x3) its pixel form (``p2~^T F p1~ = 0``). ``points1``, ``points2``
    (N, 2) are the pixels of the object points (NaN when behind that camera).
    ``lines_in_1[i]`` is the epipolar line of ``points2[i]`` in image 1,
    ``lines_in_2[i]`` that of ``points1[i]`` in image 2: a (2, 2) segment
    clipped to the image, or None when it misses the image; ``line_equations_in_1``
    / ``_in_2`` (N, 3) are the unclipped lines ``a u + b v + c = 0``, ``a^2 + b^2 = 1``
    (pixels). ``epipole1`` is camera 2's centre seen in image 1, ``epipole2``
    camera 1's in image 2 ((2,) pixels, possibly outside the image; None at
    infinity, when the baseline is parallel to that image plane). ``baseline``
    is ``||t||`` (m). ``degenerate``: the optical centres coincide (a pure
    rotation): E = F = 0, no lines, no epipoles.
    """

    E: Array
    F: Array
    points1: Array
    points2: Array
    lines_in_1: tuple[Array | None, ...]
    lines_in_2: tuple[Array | None, ...]
    line_equations_in_1: Array
    line_equations_in_2: Array
    epipole1: Array | None
    epipole2: Array | None
    baseline: float
    degenerate: bool
    readout: str


def epipolar_view(camera1: PinholeCamera, c1Mo: Array, camera2: PinholeCamera, c2Mo: Array,
                  points_o: Array) -> EpipolarView:
    """The epipolar lines, epipoles and essential matrix of views 1 (pose c1Mo) and 2 (c2Mo) of points_o (N, 3).

    >>> from vsdemo.geometry import pose_from_vector
    >>> from vsdemo.targets import square
    >>> view = epipolar_view(PinholeCamera(), pose_from_vector([0, 0, 0.75, 0, 0, 0]), PinholeCamera(),
    ...                      pose_from_vector([0.15, -0.1, 1.0, 10, -10, 50]), square(0.2).points)
    >>> view.epipole1.round(0).tolist(), view.epipole2.round(0).tolist(), round(1000 * view.baseline)
    ([1158.0, -100.0], [940.0, 438.0], 350)
    """
    points_o = np.asarray(points_o, dtype=float).reshape(-1, 3)
    c2Mc1 = np.asarray(c2Mo, dtype=float) @ inverse(np.asarray(c1Mo, dtype=float))
    points1, _ = project_points(camera1, c1Mo, points_o)
    points2, _ = project_points(camera2, c2Mo, points_o)
    baseline = float(np.linalg.norm(c2Mc1[:3, 3]))
    if baseline < MIN_BASELINE:
        n = len(points_o)
        readout = ("The two optical centres coincide (baseline below 1 nm, a pure rotation): "
                   "E = [t]× R = 0, so the epipolar geometry is undefined: no epipolar lines, no epipoles.")
        return EpipolarView(np.zeros((3, 3)), np.zeros((3, 3)), points1, points2, (None,) * n, (None,) * n,
                            np.full((n, 3), np.nan), np.full((n, 3), np.nan), None, None, baseline, True, readout)
    E = essential_from_pose(c2Mc1)
    F = fundamental_from_essential(E, camera1.K, camera2.K)
    with np.errstate(invalid="ignore"):  # NaN pixels (points behind a camera) give NaN lines
        in_1 = epipolar_lines(F, points2, from_image=2)
        in_2 = epipolar_lines(F, points1, from_image=1)
    e1, e2 = (None if e[2] == 0.0 else e[:2] for e in epipoles(F))
    readout = (f"Essential matrix of c₂Mc₁ (x₂ᵀ E x₁ = 0):\n\n{_matrix_block('E', E)}\n\n"
               f"Epipoles: {_pixel(e1)} in view 1, {_pixel(e2)} in view 2. "
               f"Baseline ‖t‖ = {1000 * baseline:.1f} mm.")
    return EpipolarView(E, F, points1, points2,
                        tuple(_clip_epipolar(l, camera1.width, camera1.height) for l in in_1),
                        tuple(_clip_epipolar(l, camera2.width, camera2.height) for l in in_2),
                        in_1, in_2, e1, e2, baseline, False, readout)


@dataclass(frozen=True)
class GhostCamera:
    """One candidate motion of a homography decomposition, drawn as a camera in the world (= object) frame.

    ``wMc`` (4x4, m) is where the candidate puts camera 2; ``normal_w`` (3,) its
    plane normal in the world; ``visible``: it passes the visibility test (the
    plate in front of both cameras); ``is_true``: the candidate closest to the
    true motion; ``rotation_error_deg``, ``normal_error_deg``: its rotation's and
    normal's angles to the true ones (degrees); ``motion`` the raw ``(R, t/d, n)``.
    """

    wMc: Array
    normal_w: Array
    visible: bool
    is_true: bool
    rotation_error_deg: float
    normal_error_deg: float
    label: str
    motion: PlanarMotion


@dataclass(frozen=True)
class HomographyCandidates:
    """The homography between two views of a plane and the candidate motions of its decomposition.

    ``G`` (3x3) is the pixel homography ``p2~ ~ G p1~`` estimated by the DLT,
    ``H = K^-1 G K`` (3x3) the Euclidean one, scaled to ``sigma_2(H) = 1`` and
    ``det H > 0`` (``R + t n^T / d``); both None when nothing was estimated.
    ``distance`` is the plane's distance to camera 1 (m). ``candidates`` lists
    the (up to four) ``GhostCamera`` in the decomposition's order; empty when the
    decomposition is ill-posed or impossible, ``readout`` then says why.
    """

    G: Array | None
    H: Array | None
    distance: float
    candidates: tuple[GhostCamera, ...]
    readout: str


def _plane_of(points_c: Array) -> tuple[Array, float, str | None]:
    """(unit normal pointing away from the camera, distance, None) of coplanar points, or (.., .., why not)."""
    centred = points_c - points_c.mean(axis=0)
    s, Vt = np.linalg.svd(centred)[1:]
    if s[1] <= 1e-9 * s[0]:
        return np.zeros(3), 0.0, "the points are collinear"
    if s[2] > 1e-9 * s[0]:
        return np.zeros(3), 0.0, "the points are not coplanar, so no homography relates the two views"
    n = Vt[2]
    d = float(n @ points_c.mean(axis=0))
    return (n, d, None) if d >= 0.0 else (-n, -d, None)


def homography_candidates(camera: PinholeCamera, c1Mo: Array, c2Mo: Array, points_o: Array) -> HomographyCandidates:
    """The decomposition of the homography from view 1 (pose c1Mo, the goal) to view 2 (c2Mo) of a planar target.

    The homography is estimated from the projected points (pixels, the DLT of
    ``vision.homography``) and decomposed with K into candidate ``(R, t/d, n)``.
    Each becomes a ghost camera: with the world = object frame, ``wMc1 = inv(c1Mo)``
    and the true plane distance d of view 1 (``plane_in_camera(c1Mo)`` for a
    target in its z = 0 plane), ``c2Mc1 = [R | d t/d]`` and ``wMc2 = wMc1 inv(c2Mc1)``.
    Never raises: fewer than four points, points behind a camera or not
    coplanar, a camera in the plane, or (nearly) identical views give no candidates.

    >>> from vsdemo.geometry import pose_from_vector
    >>> from vsdemo.targets import square
    >>> found = homography_candidates(PinholeCamera(), pose_from_vector([0, 0, 0.75, 0, 0, 0]),
    ...                               pose_from_vector([0.15, -0.1, 1.0, 10, -10, 50]), square(0.2).points)
    >>> [c.label for c in found.candidates]       # doctest: +NORMALIZE_WHITESPACE
    ['candidate 1: rejected, plate behind camera 1', 'candidate 2: the true motion',
     'candidate 3: visible impostor (turned 17.2°)', 'candidate 4: rejected, plate behind camera 1']
    """
    c1Mo, c2Mo = np.asarray(c1Mo, dtype=float), np.asarray(c2Mo, dtype=float)
    points_o = np.asarray(points_o, dtype=float).reshape(-1, 3)

    def none(why: str, distance: float = 0.0) -> HomographyCandidates:
        return HomographyCandidates(None, None, distance, (), f"No decomposition: {why}.")

    if len(points_o) < 4:
        return none(f"a homography needs at least 4 points, the target has {len(points_o)}")
    X1, X2 = transform_points(c1Mo, points_o), transform_points(c2Mo, points_o)
    behind = [i + 1 for i, X in enumerate((X1, X2)) if not np.all(camera.projection_depth(X) > 0.0)]
    if behind:
        return none(f"some points are behind camera {behind[0]}")
    n1, d, why = _plane_of(X1)
    if why is not None:
        return none(why)
    if d < MIN_BASELINE or _plane_of(X2)[1] < MIN_BASELINE:
        return none("a camera lies in the plate's plane, which it sees edge-on", d)
    pixels1 = camera.normalized_to_pixel(camera.project_normalized(X1))
    pixels2 = camera.normalized_to_pixel(camera.project_normalized(X2))
    G = homography_dlt(pixels1, pixels2)
    H = normalise_euclidean_homography(homography_in_normalised(G, camera.K))
    s = np.linalg.svd(H, compute_uv=False)
    if s[0] - s[2] < MIN_HOMOGRAPHY_SPREAD:
        turned = float(np.linalg.norm(thetau_from_rotation(H)))
        why = ("the two views are the same: H = I" if turned < SAME_VIEW_ANGLE else
               f"the camera only turned ({np.degrees(turned):.1f}°) about its centre: H = R")
        return HomographyCandidates(G, H, d, (), f"No decomposition: {why}, so t/d and n are undefined "
                                                 "(H = R + t nᵀ/d with t = 0 says nothing about the plane).")
    solutions = decompose_homography_in_pixels(G, camera.K)
    x1, x2 = camera.pixel_to_normalized(pixels1), camera.pixel_to_normalized(pixels2)
    visible = visible_solutions(solutions, x1, x2)
    seen_by_1 = visible_solutions(solutions, x1)
    c2Mc1 = c2Mo @ inverse(c1Mo)
    R_true, t_true = c2Mc1[:3, :3], c2Mc1[:3, 3] / d
    closest = int(np.argmin([np.linalg.norm(m.R - R_true) + np.linalg.norm(m.t_over_d - t_true)
                             + np.linalg.norm(m.normal - n1) for m in solutions]))
    wMc1 = inverse(c1Mo)
    candidates = []
    for i, motion in enumerate(solutions):
        is_visible = any(motion is v for v in visible)
        turned = float(np.degrees(np.linalg.norm(thetau_from_rotation(R_true.T @ motion.R))))
        if i == closest:
            label = "the true motion"
        elif is_visible:
            label = f"visible impostor (turned {turned:.1f}°)"
        else:
            label = f"rejected, plate behind camera {1 if not any(motion is v for v in seen_by_1) else 2}"
        candidates.append(GhostCamera(
            wMc=wMc1 @ inverse(motion.pose(d)), normal_w=wMc1[:3, :3] @ motion.normal, visible=is_visible,
            is_true=i == closest, rotation_error_deg=turned,
            normal_error_deg=float(np.degrees(_angle_between(motion.normal, n1))),
            label=f"candidate {i + 1}: {label}", motion=motion))
    lines = [f"- {c.label}" + ("" if c.is_true else f"; normal off by {c.normal_error_deg:.1f}°") for c in candidates]
    readout = (f"Euclidean homography H = K⁻¹ G K (σ₂ = 1), plate at d = {d:.3f} m from view 1:\n\n"
               f"{_matrix_block('H', H)}\n\n{len(candidates)} candidates (R, t/d, n), "
               f"{len(visible)} pass the visibility test:\n\n" + "\n".join(lines))
    return HomographyCandidates(G, H, d, tuple(candidates), readout)


@dataclass(frozen=True)
class StereoFrame:
    """What the stereo lesson draws at one iteration k of a ``vsdemo.stereo.StereoResult``.

    Pixels of the left and right images: ``left``, ``right`` (2,) the measured
    point, ``left_desired``, ``right_desired`` (2,) the desired pair s*,
    ``left_track``, ``right_track`` (k + 1, 2) the image trajectories so far.
    ``wMl``, ``wMr`` (4x4, m) the true cameras in the world, ``point_w`` (3,) the
    observed point, ``rays`` (3, 2, 3) world segments from each optical centre to the
    point and between the centres (the epipolar plane). Epipolar lines, (2, 2) segments clipped to the image (None
    when they miss it), with the true rig's fundamental matrix ``F_true``
    (``p_r~^T F p_l~ = 0``): ``true_line_in_right`` of the left point,
    ``true_line_in_left`` of the right point (both pass through the matching
    point), ``desired_line_in_right`` of the desired left point (it misses the
    desired right point when the rig is misaligned); and with the nominal rig's
    ``F_nominal`` (rows ``v = v_other`` for a parallel rig): ``nominal_line_in_right``,
    ``nominal_line_in_left``.
    """

    k: int
    left: Array
    right: Array
    left_desired: Array
    right_desired: Array
    left_track: Array
    right_track: Array
    wMl: Array
    wMr: Array
    point_w: Array
    rays: Array
    F_true: Array
    F_nominal: Array
    true_line_in_right: Array | None
    true_line_in_left: Array | None
    desired_line_in_right: Array | None
    nominal_line_in_right: Array | None
    nominal_line_in_left: Array | None
    readout: str


def stereo_frame(result, k: int) -> StereoFrame:  # type: ignore[no-untyped-def]
    """The stereo lesson's drawing at iteration k (clamped to the run) of ``result`` (a ``StereoResult``)."""
    from .stereo import depth_from_disparity, rig_fundamental

    k = int(min(max(k, 0), len(result.s) - 1))
    s, s_star = np.asarray(result.s[k], dtype=float), np.asarray(result.s_star, dtype=float)
    point_w = np.asarray(result.config.point_w, dtype=float)
    true, nominal = result.true_rig, result.config.nominal
    wMl, wMr = (poses[k] for poses in result.camera_poses())
    F_true, F_nominal = rig_fundamental(true), rig_fundamental(nominal)

    def line(F: Array, point: Array, from_image: int) -> Array | None:
        cam = true.right if from_image == 1 else true.left
        return _clip_epipolar(epipolar_lines(F, point[None], from_image)[0], cam.width, cam.height)

    desired_gap = float(epipolar_lines(F_true, s_star[None, :2], 1)[0] @ np.append(s_star[2:], 1.0))
    centred = nominal.centred(s)  # the paper's pixels: relative to each camera's principal point
    disparity = centred[0] - centred[2]
    depth = depth_from_disparity(s, nominal) if disparity != 0.0 else np.inf
    true_depth = float((inverse(wMl) @ np.append(np.asarray(result.config.point_w, dtype=float), 1.0))[2])
    readout = (f"disparity u_l − u_r = {disparity:.1f} px → Z = {depth:.3f} m (nominal rig, Z = b F_u / disparity; "
               f"true depth {true_depth:.3f} m); "
               f"vertical offset v_l − v_r = {centred[1] - centred[3]:.2f} px (the nominal rig's epipolar constraint "
               "wants 0). "
               f"The desired pair s* is {abs(desired_gap):.2f} px off the true rig's epipolar line.")
    return StereoFrame(
        k=k, left=s[:2], right=s[2:], left_desired=s_star[:2], right_desired=s_star[2:],
        # views into the run's record, not copies: a frame per iteration must not cost K^2 memory
        left_track=result.s[:k + 1, :2], right_track=result.s[:k + 1, 2:],
        wMl=wMl, wMr=wMr, point_w=point_w, rays=np.array([[wMl[:3, 3], point_w], [wMr[:3, 3], point_w],
                                                          [wMl[:3, 3], wMr[:3, 3]]]),
        F_true=F_true, F_nominal=F_nominal,
        true_line_in_right=line(F_true, s[:2], 1), true_line_in_left=line(F_true, s[2:], 2),
        desired_line_in_right=line(F_true, s_star[:2], 1),
        nominal_line_in_right=line(F_nominal, s[:2], 1), nominal_line_in_left=line(F_nominal, s[2:], 2),
        readout=readout)
