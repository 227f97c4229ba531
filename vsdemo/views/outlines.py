"""Image outlines of targets: what the camera sees of a target at one pose, in pixels of its image.

``image_outline(target, camera, cMo)`` gives the filled plate, the closed
outlines (polygon, circle rim, the sphere's ellipse, the cylinder's
silhouette), the cylinder's two limb lines and a line target's image lines
clipped to the image, and the line segments. The image-line clipping
(``clip_line``, ``clip_normalized_lines``) and the ellipse sampling
(``ellipse_points``) that the feature overlays and the two-view displays reuse
live here too.

The normalised image line x = 0 (rho = 0, theta = 0) is the image column
through the principal point:

>>> clip_normalized_lines(np.array([[0.0, 0.0]]), PinholeCamera()).round(1).tolist()
[[[320.0, 0.0], [320.0, 480.0]]]
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..camera import PinholeCamera, project_points, transform_points
from ..features.lines import CylinderLimbs, image_lines
from ..features.moments import EllipseMoments, ellipse_from_conic
from ..targets import Target
from .meshes import CURVE_SAMPLES, circle_points, convex_hull, plate_corners

Array = np.ndarray


# --------------------------------------------------------------------------- image lines and curves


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
