"""The camera image of a target: what the virtual camera sees, as a gray-level image.

A pixel of the rendered image is the light of the scene point its ray meets,
through the true intrinsic matrix ``K`` (README, "Conventions": ``u = cx + fx x``,
``x = X / Z``), optionally through the lens distortion of OpenCV's model, then
blurred (optics) and corrupted by seeded Gaussian noise (sensor). Pixel
centres sit at integer coordinates (OpenCV's convention): the pixel in
column ``u``, row ``v`` covers ``[u - 1/2, u + 1/2] x [v - 1/2, v + 1/2]``.

Planar targets are textured plates. A point ``(X, Y, 0)`` of the object's
``z = 0`` plane projects through the plane-to-image homography

    p ~ K [r1 r2 t] (X, Y, 1)^T                 (pinhole model, Z = 0 plane)

where ``r1, r2`` are the first two columns of ``cRo`` and ``t = cto``. A
texture of ``W x H`` pixels on a plate of ``width_m x height_m`` centred on the
object origin maps its pixel ``(a, b)`` (column, row) to

    X = -width_m / 2 + (a + 1/2) width_m / W,    Y = -height_m / 2 + (b + 1/2) height_m / H

so **texture row 0, column 0 is the corner (-width_m/2, -height_m/2)**, columns
run along +X and rows along +Y. Seen by a camera with ``cRo = I`` (looking
along the object's +z), the texture appears upright, not mirrored.

How a plate is drawn (exactness first, then speed):

- no distortion, plate wholly in front: ``cv2.warpPerspective`` of the texture
  with ``H = S K [r1 r2 t] A`` (``A``: texture pixel -> plate metres above,
  ``S``: the supersampling grid), bilinear, into an image ``supersample``
  times larger, then ``cv2.resize(INTER_AREA)``, which averages each block of
  ``supersample x supersample`` samples: an area-weighted pixel (anti-aliased);
- with distortion (or a plate crossing the camera plane): each sample of the
  distorted image is traced back: its pixel is undistorted (the inverse of
  OpenCV's model, solved iteratively once per camera and cached) to the ray
  ``(x_u, y_u, 1)``; the ray meets the plate at ``(A^-1 [r1 r2 t]^-1 (x_u, y_u, 1))``
  when the third coordinate (``1/Z``) is positive; ``cv2.remap`` samples the
  texture there. A point therefore lands exactly where ``cv2.projectPoints``
  with the same coefficients puts it.

Other targets: a circle is a plate carrying a dark disc (its image is the exact
ellipse); non-coplanar points are dark discs of the dot radius, centred on the
projected points (painter's order); spheres, cylinders and any ``trimesh``
mesh go through a z-buffer rasteriser (flat Lambert shading under a light at
the camera); lines are anti-aliased strokes. For these, distortion is applied
by remapping an ideal image rendered over the area the distorted view needs.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any, Callable, Sequence

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..camera import PinholeCamera, transform_points
from ..geometry import pose_from_vector  # noqa: F401  (used by the docstring examples)
from ..targets import Target, plane_normal

Array = NDArray[np.float64]

#: gray levels: the light plate, the dark ink of dots, blobs and squares, the scene behind. The scene is
#: well above the ink-plate midpoint (125), so that "dark" (below the midpoint) never includes it, even with noise
PLATE_LEVEL = 220.0
INK_LEVEL = 30.0
BACKGROUND_LEVEL = 170.0
#: shading range of meshes (Lambert): grazing faces are INK_LEVEL, faces seen head-on MESH_LIT_LEVEL
MESH_LIT_LEVEL = 100.0
#: texture resolution used by ``render_target`` (pixels per metre of plate)
DEFAULT_PX_PER_M = 2000.0
#: the most texture pixels ``render_target`` builds for one plate: a larger plate gets a coarser texture
#: (2000 x 2000 pixels still puts several texture pixels under each image pixel of a plate that fills the
#: image), so a 5 m target costs a few megabytes, not a gigabyte
MAX_TEXTURE_PIXELS = 4_000_000
#: how close to the camera plane (m) geometry may come before it is clipped
NEAR_M = 1e-3


# --------------------------------------------------------------------------- textures


def _texture_shape(plate_size: tuple[float, float], px_per_m: float) -> tuple[int, int]:
    width_m, height_m = plate_size
    return max(1, int(round(height_m * px_per_m))), max(1, int(round(width_m * px_per_m)))


def texture_resolution(plate_size: tuple[float, float], px_per_m: float = DEFAULT_PX_PER_M) -> float:
    """The pixels per metre ``render_target`` uses for a plate: ``px_per_m``, lowered to keep at most
    ``MAX_TEXTURE_PIXELS`` texture pixels.

    >>> texture_resolution((0.3, 0.3))
    2000.0
    >>> round(texture_resolution((5.0, 5.0)))
    400
    """
    area_m2 = max(float(plate_size[0]) * float(plate_size[1]), 1e-12)
    return float(min(px_per_m, np.sqrt(MAX_TEXTURE_PIXELS / area_m2)))


def _texture_grid(shape: tuple[int, int], plate_size: tuple[float, float]) -> tuple[Array, Array]:
    """Plate coordinates (X of each column, Y of each row) of the texture pixel centres, metres."""
    rows, cols = shape
    width_m, height_m = plate_size
    X = -0.5 * width_m + (np.arange(cols) + 0.5) * width_m / cols
    Y = -0.5 * height_m + (np.arange(rows) + 0.5) * height_m / rows
    return X, Y


def dot_plate_texture(points_o: ArrayLike, plate_size: tuple[float, float], dot_radius_m: float,
                      px_per_m: float = DEFAULT_PX_PER_M, *, plate_level: float = PLATE_LEVEL,
                      ink_level: float = INK_LEVEL) -> NDArray[np.uint8]:
    """A light plate with a dark disc of radius ``dot_radius_m`` at each point (X, Y) of its plane.

    Each texture pixel takes the fraction of its area the disc covers,
    approximated by ``clip(r - d + 1/2, 0, 1)`` (r, d: the radius and the
    distance of the pixel centre to the dot centre, in texture pixels): the
    profile is symmetric about the dot centre, so the dot's centroid is the
    point itself. Only the first two coordinates of ``points_o`` are used.

    >>> t = dot_plate_texture([[0.0, 0.0]], (0.01, 0.01), 0.002, 1000.0)
    >>> t.shape, int(t[5, 5]), int(t[0, 0])
    ((10, 10), 30, 220)
    """
    pts = np.asarray(points_o, dtype=float).reshape(-1, np.shape(points_o)[-1])[:, :2]
    shape = _texture_shape(plate_size, px_per_m)
    X, Y = _texture_grid(shape, plate_size)
    scale = shape[1] / plate_size[0]  # texture pixels per metre along X (and Y, up to rounding)
    coverage = np.zeros(shape)
    r_px = dot_radius_m * scale
    for x0, y0 in pts:
        cols = np.nonzero(np.abs(X - x0) * scale <= r_px + 1.0)[0]
        rows = np.nonzero(np.abs(Y - y0) * scale <= r_px + 1.0)[0]
        if cols.size == 0 or rows.size == 0:
            continue
        d = np.hypot(*np.meshgrid((X[cols] - x0) * scale, (Y[rows] - y0) * scale))
        window = coverage[rows[0]:rows[-1] + 1, cols[0]:cols[-1] + 1]
        np.maximum(window, np.clip(r_px - d + 0.5, 0.0, 1.0), out=window)
    return np.round(plate_level + (ink_level - plate_level) * coverage).astype(np.uint8)


def blob_plate_texture(polygon_o: ArrayLike, plate_size: tuple[float, float],
                       px_per_m: float = DEFAULT_PX_PER_M, *, plate_level: float = PLATE_LEVEL,
                       ink_level: float = INK_LEVEL) -> NDArray[np.uint8]:
    """A light plate carrying a dark polygon (vertices (X, Y) in the plate plane, any shape, in order).

    Anti-aliased by the signed distance ``sd`` of each texture pixel centre
    to the outline (negative inside, in texture pixels): the ink coverage is
    ``clip(1/2 - sd, 0, 1)``, the exact area fraction for an edge along the
    pixel grid and unbiased for any other, so the outline sits where the
    polygon's edges are, and the ink sums to the polygon's area.

    >>> t = blob_plate_texture([[-0.002, -0.002], [0.002, -0.002], [0.002, 0.002], [-0.002, 0.002]], (0.01, 0.01), 1000.0)
    >>> int(t[5, 5]), int(t[0, 0]), int((t < 125).sum())
    (30, 220, 16)
    """
    poly = np.asarray(polygon_o, dtype=float).reshape(-1, np.shape(polygon_o)[-1])[:, :2]
    shape = _texture_shape(plate_size, px_per_m)
    X, Y = _texture_grid(shape, plate_size)
    scale = shape[1] / plate_size[0]
    px, py = np.meshgrid(X * scale, Y * scale)  # texture pixel units
    vertices = poly * scale
    inside = np.zeros(shape, bool)
    distance = np.full(shape, np.inf)
    for (x1, y1), (x2, y2) in zip(vertices, np.roll(vertices, -1, axis=0)):
        with np.errstate(divide="ignore", invalid="ignore"):
            crosses = ((y1 > py) != (y2 > py)) & (px < (x2 - x1) * (py - y1) / (y2 - y1) + x1)
        inside ^= crosses
        ex, ey = x2 - x1, y2 - y1
        t = np.clip(((px - x1) * ex + (py - y1) * ey) / max(ex * ex + ey * ey, 1e-300), 0.0, 1.0)
        np.minimum(distance, np.hypot(px - x1 - t * ex, py - y1 - t * ey), out=distance)
    signed = np.where(inside, -distance, distance)
    coverage = np.clip(0.5 - signed, 0.0, 1.0)
    return np.round(plate_level + (ink_level - plate_level) * coverage).astype(np.uint8)


def disc_texture(radius_m: float, px_per_m: float = DEFAULT_PX_PER_M, *, ink_level: float = INK_LEVEL,
                 surround_level: float = BACKGROUND_LEVEL) -> NDArray[np.uint8]:
    """A dark disc filling a square plate of side ``2 radius + 4 texture pixels``; the surround is the background level.

    Rendered by ``render_plate``, it is the exact (anti-aliased) ellipse, image of the circle.
    """
    side = 2.0 * radius_m + 4.0 / px_per_m
    return dot_plate_texture([[0.0, 0.0]], (side, side), radius_m, px_per_m,
                             plate_level=surround_level, ink_level=ink_level)


def checkerboard_texture(squares: tuple[int, int] = (9, 6), square_m: float = 0.025,
                         px_per_m: float = DEFAULT_PX_PER_M) -> NDArray[np.uint8]:
    """A checkerboard of ``squares = (cols, rows)`` squares with a white margin one square wide.

    The top-left square (texture row 0 side, column 0 side, i.e. towards
    (-X, -Y)) is black. Each square is a whole number ``n = round(square_m
    px_per_m)`` of texture pixels, so the texture's physical size is exactly
    ``checkerboard_plate_size(squares, square_m)`` and the edges need no
    anti-aliasing. With one even and one odd count the board has no
    rotational symmetry and OpenCV orders its corners unambiguously.

    >>> t = checkerboard_texture((3, 2), 0.01, 200.0)
    >>> t.shape, int(t[2, 2]), int(t[2, 4]), int(t[0, 0])
    ((8, 10), 0, 255, 255)
    """
    cols, rows = squares
    n = max(2, int(round(square_m * px_per_m)))
    board = (np.add.outer(np.arange(rows), np.arange(cols)) % 2 == 1).astype(np.uint8) * 255
    board = np.kron(board, np.ones((n, n), np.uint8))
    return np.pad(board, n, constant_values=255)


def checkerboard_plate_size(squares: tuple[int, int], square_m: float) -> tuple[float, float]:
    """Physical (width_m, height_m) of ``checkerboard_texture(squares, square_m)``, margin included."""
    return ((squares[0] + 2) * square_m, (squares[1] + 2) * square_m)


def checkerboard_corners(squares: tuple[int, int] = (9, 6), square_m: float = 0.025) -> Array:
    """The (M, 3) inner corners of the board, object frame, in the order ``cv2.findChessboardCorners`` returns them.

    For a board of ``(cols, rows)`` squares there are ``(cols - 1) x (rows - 1)``
    inner corners (the ``patternSize`` to give OpenCV); they are listed row by
    row (Y increasing), each row with X increasing, all with Z = 0:

        X_k = (k - cols/2) square_m,  Y_l = (l - rows/2) square_m,   k = 1..cols-1, l = 1..rows-1

    >>> checkerboard_corners((3, 2), 0.1)
    array([[-0.05,  0.  ,  0.  ],
           [ 0.05,  0.  ,  0.  ]])
    """
    cols, rows = squares
    X = (np.arange(1, cols) - 0.5 * cols) * square_m
    Y = (np.arange(1, rows) - 0.5 * rows) * square_m
    gx, gy = np.meshgrid(X, Y)
    return np.column_stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)])


# --------------------------------------------------------------------------- lens distortion


def distort_normalized(xy: ArrayLike, distortion: ArrayLike) -> Array:
    """OpenCV's lens model (k1, k2, p1, p2[, k3]) applied to (N, 2) ideal normalised points.

        r^2 = x^2 + y^2,  g = 1 + k1 r^2 + k2 r^4 + k3 r^6
        x_d = x g + 2 p1 x y + p2 (r^2 + 2 x^2),  y_d = y g + p1 (r^2 + 2 y^2) + 2 p2 x y

    >>> distort_normalized([[0.1, 0.0]], [-0.2, 0.0, 0.0, 0.0, 0.0]).round(6)
    array([[0.0998, 0.    ]])
    """
    xy = np.asarray(xy, dtype=float)
    k1, k2, p1, p2, k3 = (list(np.asarray(distortion, dtype=float).ravel()) + [0.0] * 5)[:5]
    x, y = xy[..., 0], xy[..., 1]
    r2 = x * x + y * y
    g = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    xd = x * g + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
    yd = y * g + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
    return np.stack([xd, yd], axis=-1)


def undistort_normalized(xy_d: ArrayLike, distortion: ArrayLike, iterations: int = 20) -> Array:
    """The ideal normalised points whose distortion is ``xy_d``: Newton's method on ``distort(x) = x_d``.

    Starts from OpenCV's ``undistortPoints`` (fixed-point iterations) and
    refines with Newton steps on the exact model (Jacobian by central
    differences), so that ``distort_normalized`` of the result matches the
    input to about 1e-12.
    """
    xy_d = np.asarray(xy_d, dtype=float)
    flat = xy_d.reshape(-1, 2)
    dist = np.asarray(distortion, dtype=float).ravel()
    start = cv2.undistortPoints(flat.reshape(-1, 1, 2), np.eye(3), dist, criteria=(
        cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-10)).reshape(-1, 2)
    xy = start.astype(float)
    h = 1e-7
    for _ in range(iterations):
        residual = distort_normalized(xy, dist) - flat
        if np.max(np.abs(residual)) < 1e-13:
            break
        jx = (distort_normalized(xy + (h, 0.0), dist) - distort_normalized(xy - (h, 0.0), dist)) / (2 * h)
        jy = (distort_normalized(xy + (0.0, h), dist) - distort_normalized(xy - (0.0, h), dist)) / (2 * h)
        det = jx[:, 0] * jy[:, 1] - jy[:, 0] * jx[:, 1]
        dx = (jy[:, 1] * residual[:, 0] - jy[:, 0] * residual[:, 1]) / det
        dy = (-jx[:, 1] * residual[:, 0] + jx[:, 0] * residual[:, 1]) / det
        xy = xy - np.column_stack([dx, dy])
    return xy.reshape(xy_d.shape)


def _distortion_key(distortion: ArrayLike | None) -> tuple[float, ...] | None:
    if distortion is None:
        return None
    d = tuple(float(v) for v in (list(np.asarray(distortion, dtype=float).ravel()) + [0.0] * 5)[:5])
    return None if not any(d) else d


@lru_cache(maxsize=8)
def _sample_rays(camera: PinholeCamera, distortion: tuple[float, ...] | None, supersample: int) -> NDArray[np.float32]:
    """(s H, s W, 2) ideal normalised ray (x_u, y_u) of every sample of the (distorted) image; cached per camera."""
    s = supersample
    u = (np.arange(camera.width * s) + 0.5) / s - 0.5
    v = (np.arange(camera.height * s) + 0.5) / s - 0.5
    gu, gv = np.meshgrid(u, v)
    xy = np.stack([(gu - camera.cx) / camera.fx, (gv - camera.cy) / camera.fy], axis=-1)
    if distortion is not None:
        xy = undistort_normalized(xy, distortion)
    return xy.astype(np.float32)


# --------------------------------------------------------------------------- plates


def _texture_to_plate(shape: tuple[int, int], plate_size: tuple[float, float]) -> Array:
    """A: texture pixel (a, b, 1) -> plate point (X, Y, 1), metres."""
    rows, cols = shape
    sx, sy = plate_size[0] / cols, plate_size[1] / rows
    return np.array([[sx, 0.0, -0.5 * plate_size[0] + 0.5 * sx],
                     [0.0, sy, -0.5 * plate_size[1] + 0.5 * sy],
                     [0.0, 0.0, 1.0]])


def _supersample_matrix(s: int) -> Array:
    """S: image pixel coordinates -> coordinates on the grid ``s`` times finer (pixel centres at integers)."""
    return np.array([[s, 0.0, 0.5 * (s - 1)], [0.0, s, 0.5 * (s - 1)], [0.0, 0.0, 1.0]])


def plate_homography(camera: PinholeCamera, cMo: ArrayLike, texture_shape: tuple[int, int],
                     plate_size: tuple[float, float]) -> Array:
    """H = K [r1 r2 t] A: texture pixel (column a, row b, 1) -> image pixel (u, v, 1), up to scale.

    >>> H = plate_homography(PinholeCamera(), pose_from_vector([0, 0, 1, 0, 0, 0]), (100, 100), (0.1, 0.1))
    >>> p = H @ [49.5, 49.5, 1.0]; (p[:2] / p[2]).round(9)
    array([320., 240.])
    """
    cMo = np.asarray(cMo, dtype=float)
    Rt = np.column_stack([cMo[:3, 0], cMo[:3, 1], cMo[:3, 3]])
    return camera.K @ Rt @ _texture_to_plate(texture_shape, plate_size)


def _finish(image: NDArray[np.floating], blur_sigma: float, noise_sigma: float, seed: int) -> NDArray[np.uint8]:
    """Optics then sensor: Gaussian blur, additive Gaussian noise (gray levels, seeded), rounding to 8 bits."""
    image = np.asarray(image, dtype=np.float32)
    if blur_sigma > 0.0:
        image = cv2.GaussianBlur(image, (0, 0), float(blur_sigma))
    if noise_sigma > 0.0:
        rng = np.random.default_rng(seed)
        image = image + rng.standard_normal(image.shape, dtype=np.float32) * np.float32(noise_sigma)
    return np.clip(np.rint(image), 0, 255).astype(np.uint8)


def _downsample(fine: NDArray[np.float32], camera: PinholeCamera, s: int) -> NDArray[np.float32]:
    if s == 1:
        return fine
    return cv2.resize(fine, (camera.width, camera.height), interpolation=cv2.INTER_AREA)


def render_plate(camera: PinholeCamera, cMo: ArrayLike, texture: NDArray, plate_size: tuple[float, float], *,
                 background: float = BACKGROUND_LEVEL, distortion: ArrayLike | None = None,
                 noise_sigma: float = 0.0, blur_sigma: float = 0.0, seed: int = 0,
                 supersample: int = 2) -> NDArray[np.uint8]:
    """The (height, width) uint8 image of a textured plate of ``plate_size = (width_m, height_m)``.

    The plate lies in the object's z = 0 plane, centred on the object origin;
    texture row 0 / column 0 is its corner (-width_m/2, -height_m/2) (see the
    module docstring). ``distortion``: OpenCV's (k1, k2, p1, p2[, k3]);
    ``noise_sigma`` and ``blur_sigma`` in gray levels and pixels; ``seed``
    makes the noise reproducible; ``supersample``: samples per pixel along
    each axis (area anti-aliasing).

    >>> from vsdemo.targets import square
    >>> tex = dot_plate_texture(square(0.2).points, (0.3, 0.3), 0.015, 1000.0)
    >>> img = render_plate(PinholeCamera(), pose_from_vector([0, 0, 1, 0, 0, 0]), tex, (0.3, 0.3))
    >>> img.shape, img.dtype.name, int(img[240, 320]), int(img[160, 240]), int(img[0, 0])
    ((480, 640), 'uint8', 220, 30, 170)
    """
    cMo = np.asarray(cMo, dtype=float)
    texture = np.asarray(texture)
    tex = texture.astype(np.float32)
    s = max(1, int(supersample))
    dist = _distortion_key(distortion)
    A = _texture_to_plate(tex.shape[:2], plate_size)
    hw, hh = 0.5 * plate_size[0], 0.5 * plate_size[1]
    corners = np.array([[-hw, -hh, 0.0], [hw, -hh, 0.0], [hw, hh, 0.0], [-hw, hh, 0.0]])
    depth = transform_points(cMo, corners)[:, 2]
    size = (camera.width * s, camera.height * s)
    if depth.max() <= NEAR_M:
        fine = np.full(size[::-1], background, np.float32)
    elif dist is None and depth.min() > NEAR_M:
        H = _supersample_matrix(s) @ plate_homography(camera, cMo, tex.shape[:2], plate_size)
        fine = cv2.warpPerspective(tex, H, size, flags=cv2.INTER_LINEAR,
                                   borderMode=cv2.BORDER_CONSTANT, borderValue=float(background))
    else:
        rays = _sample_rays(camera, dist, s)
        Rt = np.column_stack([cMo[:3, 0], cMo[:3, 1], cMo[:3, 3]])
        G = (np.linalg.inv(A) @ np.linalg.inv(Rt)).astype(np.float32)
        x, y = rays[..., 0], rays[..., 1]
        w = G[2, 0] * x + G[2, 1] * y + G[2, 2]  # 1 / Z of the plane point: positive in front
        with np.errstate(divide="ignore", invalid="ignore"):
            map_a = np.where(w > 0, (G[0, 0] * x + G[0, 1] * y + G[0, 2]) / w, -1e6).astype(np.float32)
            map_b = np.where(w > 0, (G[1, 0] * x + G[1, 1] * y + G[1, 2]) / w, -1e6).astype(np.float32)
        fine = cv2.remap(tex, map_a, map_b, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                         borderValue=float(background))
    return _finish(_downsample(fine, camera, s), blur_sigma, noise_sigma, seed)


# --------------------------------------------------------------------------- meshes (z-buffer)


def _rasterize(fine_camera: PinholeCamera, cMo: Array, vertices: Array, faces: NDArray[np.int64],
               background: float) -> NDArray[np.float32]:
    """Z-buffer of a triangle mesh at pixel centres, flat Lambert shading with the light at the camera.

    Back faces are culled; faces with a vertex closer than NEAR_M to the
    camera plane are dropped (no near-plane clipping). Each face is scanned
    row by row: the span of sample centres inside its three edges, then a
    depth test per sample, with 1/Z interpolated exactly (it is affine in
    the image). Samples on a shared edge belong to both faces; the z-test
    settles them.
    """
    W, Hh = fine_camera.width, fine_camera.height
    image = np.full((Hh, W), background, np.float32)
    Vc = transform_points(cMo, vertices)
    tri = Vc[faces]  # (F, 3, 3)
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    centroid = tri.mean(axis=1)
    facing = -np.einsum("ij,ij->i", normals, centroid)
    keep = (facing > 0) & (tri[:, :, 2].min(axis=1) > NEAR_M)
    if not keep.any():
        return image
    tri, normals, centroid, facing = tri[keep], normals[keep], centroid[keep], facing[keep]
    cos = facing / (np.linalg.norm(normals, axis=1) * np.linalg.norm(centroid, axis=1))
    shade = INK_LEVEL + (MESH_LIT_LEVEL - INK_LEVEL) * np.clip(cos, 0.0, 1.0)
    Z = tri[:, :, 2]
    u = fine_camera.cx + fine_camera.fx * tri[:, :, 0] / Z
    v = fine_camera.cy + fine_camera.fy * tri[:, :, 1] / Z
    y0 = np.clip(np.ceil(v.min(axis=1)), 0, Hh).astype(np.int64)
    y1 = np.clip(np.floor(v.max(axis=1)), -1, Hh - 1).astype(np.int64)
    # the spans: for every (face, row of samples), the columns whose centres are inside the face
    rows_per_face = np.maximum(y1 - y0 + 1, 0)
    face = np.repeat(np.arange(len(tri)), rows_per_face)
    row = (y0[face] + np.arange(rows_per_face.sum()) - np.repeat(np.cumsum(rows_per_face) - rows_per_face, rows_per_face))
    sign = np.sign((u[:, 1] - u[:, 0]) * (v[:, 2] - v[:, 0]) - (u[:, 2] - u[:, 0]) * (v[:, 1] - v[:, 0]))
    lower = np.full(len(face), -np.inf)
    upper = np.full(len(face), np.inf)
    empty = sign[face] == 0
    for i, j in ((0, 1), (1, 2), (2, 0)):
        # edge function of edge i -> j: a px + k >= 0 inside (for a face oriented by ``sign``)
        a = -(v[face, j] - v[face, i]) * sign[face]
        k = ((u[face, j] - u[face, i]) * (row - v[face, i]) + (v[face, j] - v[face, i]) * u[face, i]) * sign[face]
        with np.errstate(divide="ignore", invalid="ignore"):
            bound = -k / a
        lower = np.where(a > 0, np.maximum(lower, bound), lower)
        upper = np.where(a < 0, np.minimum(upper, bound), upper)
        empty |= (a == 0) & (k < 0)
    first = np.clip(np.ceil(lower), 0, W).astype(np.int64)
    last = np.clip(np.floor(upper), -1, W - 1).astype(np.int64)
    length = np.where(empty, 0, np.maximum(last - first + 1, 0))
    # 1/Z is affine in the image: inv_z = alpha u + beta v + gamma on each face
    M = np.stack([u, v, np.ones_like(u)], axis=-1)
    plane = np.linalg.solve(M, (1.0 / Z)[..., None])[..., 0]  # (F, 3)
    nearest = np.zeros(Hh * W)  # the z-buffer, holding 1/Z (0: nothing drawn)
    ends = np.cumsum(length)
    chunk = 2_000_000
    start = 0
    while start < len(length):
        stop = int(np.searchsorted(ends, (ends[start - 1] if start else 0) + chunk, side="right"))
        stop = max(stop, start + 1)
        _draw_spans(face[start:stop], row[start:stop], first[start:stop], length[start:stop], plane, shade,
                    W, nearest, image)
        start = stop
    return image


def _draw_spans(face: NDArray[np.int64], row: NDArray[np.int64], first: NDArray[np.int64], length: NDArray[np.int64],
                plane: Array, shade: Array, W: int, nearest: Array, image: NDArray[np.float32]) -> None:
    """Z-test the samples of the spans; keep, per pixel, the nearest face (largest 1/Z)."""
    total = int(length.sum())
    if total == 0:
        return
    span_face = np.repeat(face, length)
    py = np.repeat(row, length)
    px = np.repeat(first, length) + np.arange(total) - np.repeat(np.cumsum(length) - length, length)
    inv_z = plane[span_face, 0] * px + plane[span_face, 1] * py + plane[span_face, 2]
    pixel = py * W + px
    order = np.lexsort((-inv_z, pixel))  # per pixel, the nearest (largest 1/Z) first
    winner = order[np.unique(pixel[order], return_index=True)[1]]
    winner = winner[inv_z[winner] > nearest[pixel[winner]]]
    nearest[pixel[winner]] = inv_z[winner]
    image.ravel()[pixel[winner]] = shade[span_face[winner]]


def _fine_camera(camera: PinholeCamera, s: int, margin: tuple[int, int, int, int] = (0, 0, 0, 0)) -> PinholeCamera:
    """The camera of the s-times finer sample grid, grown by (left, top, right, bottom) image pixels."""
    left, top, right, bottom = margin
    return PinholeCamera(fx=camera.fx * s, fy=camera.fy * s,
                         cx=(camera.cx + left) * s + 0.5 * (s - 1), cy=(camera.cy + top) * s + 0.5 * (s - 1),
                         width=(camera.width + left + right) * s, height=(camera.height + top + bottom) * s)


def _render_ideal(camera: PinholeCamera, draw: Callable[[PinholeCamera], NDArray[np.float32]],
                  distortion: ArrayLike | None, supersample: int, background: float) -> NDArray[np.float32]:
    """Run an ideal (distortion-free) sample renderer, then distort by remapping; returns the (H, W) float image."""
    s = max(1, int(supersample))
    dist = _distortion_key(distortion)
    if dist is None:
        return _downsample(draw(_fine_camera(camera, s)), camera, s)
    rays = _sample_rays(camera, dist, s)
    u = camera.cx + camera.fx * rays[..., 0]
    v = camera.cy + camera.fy * rays[..., 1]
    left = int(np.ceil(max(0.0, -u.min()))) + 1
    top = int(np.ceil(max(0.0, -v.min()))) + 1
    right = int(np.ceil(max(0.0, u.max() - camera.width))) + 1
    bottom = int(np.ceil(max(0.0, v.max() - camera.height))) + 1
    big = _fine_camera(camera, s, (left, top, right, bottom))
    ideal = draw(big)
    map_u = (big.cx + big.fx * rays[..., 0]).astype(np.float32)
    map_v = (big.cy + big.fy * rays[..., 1]).astype(np.float32)
    fine = cv2.remap(ideal, map_u, map_v, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                     borderValue=float(background))
    return _downsample(fine, camera, s)


def render_mesh(camera: PinholeCamera, cMo: ArrayLike, mesh: Any, *, background: float = BACKGROUND_LEVEL,
                distortion: ArrayLike | None = None, noise_sigma: float = 0.0, blur_sigma: float = 0.0,
                seed: int = 0, supersample: int = 2) -> NDArray[np.uint8]:
    """The image of a ``trimesh.Trimesh`` (vertices in the object frame), z-buffered, flat Lambert-shaded.

    Faces are dark (INK_LEVEL at grazing incidence up to MESH_LIT_LEVEL facing
    the camera) on the background; the silhouette is exact for the mesh
    (pixel-centre sampling on the supersampled grid, area-averaged).

    >>> import trimesh
    >>> img = render_mesh(PinholeCamera(), pose_from_vector([0, 0, 1, 0, 0, 0]), trimesh.creation.box((0.1, 0.1, 0.1)))
    >>> int(img[240, 320]), int(img[0, 0])
    (100, 170)
    """
    cMo = np.asarray(cMo, dtype=float)
    vertices = np.asarray(mesh.vertices, dtype=float)
    faces = np.asarray(mesh.faces, dtype=np.int64)
    image = _render_ideal(camera, lambda cam: _rasterize(cam, cMo, vertices, faces, background),
                          distortion, supersample, background)
    return _finish(image, blur_sigma, noise_sigma, seed)


# --------------------------------------------------------------------------- other primitives


def _draw_discs(cMo: Array, points_o: Array, radius_m: float, background: float) -> Callable[[PinholeCamera], NDArray[np.float32]]:
    """Sample renderer: a dark disc of radius ``radius_m f / Z`` centred on each projected point, far ones first."""
    def draw(cam: PinholeCamera) -> NDArray[np.float32]:
        image = np.full((cam.height, cam.width), background, np.float32)
        Pc = transform_points(cMo, points_o)
        for X, Y, Z in Pc[np.argsort(-Pc[:, 2])]:
            if Z <= NEAR_M:
                continue
            u0, v0, r = cam.cx + cam.fx * X / Z, cam.cy + cam.fy * Y / Z, cam.fx * radius_m / Z
            c0, c1 = max(0, int(np.floor(u0 - r - 1))), min(cam.width, int(np.ceil(u0 + r + 2)))
            r0, r1 = max(0, int(np.floor(v0 - r - 1))), min(cam.height, int(np.ceil(v0 + r + 2)))
            if c0 >= c1 or r0 >= r1:
                continue
            d = np.hypot(*np.meshgrid(np.arange(c0, c1) - u0, np.arange(r0, r1) - v0))
            cover = np.clip(r - d + 0.5, 0.0, 1.0).astype(np.float32)
            window = image[r0:r1, c0:c1]
            window += cover * (np.float32(INK_LEVEL) - window)
        return image
    return draw


def _draw_segments(cMo: Array, segments_o: Array, width_px: float, background: float,
                   image_fx: float) -> Callable[[PinholeCamera], NDArray[np.float32]]:
    """Sample renderer: each 3D segment (clipped in front of the camera) as a dark anti-aliased stroke."""
    def draw(cam: PinholeCamera) -> NDArray[np.float32]:
        image = np.full((cam.height, cam.width), background, np.float32)
        thickness = max(1, int(round(width_px * cam.fx / image_fx)))  # image pixels -> sample pixels
        for a, b in transform_points(cMo, segments_o.reshape(-1, 3)).reshape(-1, 2, 3):
            if a[2] <= NEAR_M and b[2] <= NEAR_M:
                continue
            if a[2] <= NEAR_M or b[2] <= NEAR_M:  # clip at the near plane
                t = (NEAR_M - a[2]) / (b[2] - a[2])
                cut = a + t * (b - a)
                a, b = (cut, b) if a[2] <= NEAR_M else (a, cut)
            ends = [(cam.cx + cam.fx * p[0] / p[2], cam.cy + cam.fy * p[1] / p[2]) for p in (a, b)]
            shift = 8
            p0, p1 = (tuple(int(round(c * (1 << shift))) for c in e) for e in ends)
            cv2.line(image, p0, p1, INK_LEVEL, thickness, cv2.LINE_AA, shift)
        return image
    return draw


def render_points(camera: PinholeCamera, cMo: ArrayLike, points_o: ArrayLike, dot_radius_m: float, *,
                  background: float = BACKGROUND_LEVEL, distortion: ArrayLike | None = None,
                  noise_sigma: float = 0.0, blur_sigma: float = 0.0, seed: int = 0,
                  supersample: int = 2) -> NDArray[np.uint8]:
    """Points anywhere in space (not coplanar) as dark discs facing the camera, far ones painted first."""
    cMo = np.asarray(cMo, dtype=float)
    pts = np.asarray(points_o, dtype=float).reshape(-1, 3)
    image = _render_ideal(camera, _draw_discs(cMo, pts, dot_radius_m, background), distortion, supersample, background)
    return _finish(image, blur_sigma, noise_sigma, seed)


def _plate_frame(points_o: Array, normal: Array | None) -> Array:
    """oMp: a frame whose z = 0 plane holds the points: the object frame if they lie in its z = 0 plane."""
    if np.all(np.abs(points_o[:, 2]) < 1e-12):
        return np.eye(4)
    n = plane_normal(points_o) if normal is None else np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    centre = points_o.mean(axis=0)
    spread = points_o - centre
    spread -= np.outer(spread @ n, n)
    x = np.linalg.svd(spread)[2][0] if np.linalg.norm(spread) > 0 else np.cross(n, [1.0, 0.0, 0.0])
    x = x - (x @ n) * n
    x /= np.linalg.norm(x)
    oMp = np.eye(4)
    oMp[:3, :3] = np.column_stack([x, np.cross(n, x), n])
    oMp[:3, 3] = centre
    return oMp


def _circle_frame(center: Array, normal: Array) -> Array:
    n = normal / np.linalg.norm(normal)
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, n)
    x /= np.linalg.norm(x)
    oMp = np.eye(4)
    oMp[:3, :3] = np.column_stack([x, np.cross(n, x), n])
    oMp[:3, 3] = center
    return oMp


def default_dot_radius(points_o: ArrayLike) -> float:
    """5 % of the smallest distance between two target points (1 cm for the 0.2 m square)."""
    pts = np.asarray(points_o, dtype=float).reshape(-1, 3)
    if len(pts) < 2:
        return 0.01
    d = np.linalg.norm(pts[:, None] - pts[None], axis=-1)
    return 0.05 * float(d[d > 0].min()) if np.any(d > 0) else 0.01


_TEXTURES: dict[Any, NDArray[np.uint8]] = {}


def _cached_texture(key: Any, make: Callable[[], NDArray[np.uint8]]) -> NDArray[np.uint8]:
    if key not in _TEXTURES:
        if len(_TEXTURES) > 32:
            _TEXTURES.clear()
        _TEXTURES[key] = make()
    return _TEXTURES[key]


def target_mesh(target: Target, *, sphere_subdivisions: int = 4, cylinder_sections: int = 128) -> Any:
    """The trimesh mesh drawn for a sphere (icosphere) or a cylinder (length ``target.size``, closed ends)."""
    import trimesh

    if target.kind == "sphere":
        mesh = trimesh.creation.icosphere(subdivisions=sphere_subdivisions, radius=target.radius)
        mesh.apply_translation(target.center)
        return mesh
    if target.kind == "cylinder":
        d = target.direction / np.linalg.norm(target.direction)
        frame = _circle_frame(np.asarray(target.center, dtype=float), d)
        return trimesh.creation.cylinder(radius=target.radius, height=target.size or 1.0,
                                         sections=cylinder_sections, transform=frame)
    raise ValueError(f"no mesh for a target of kind {target.kind!r}")


def render_target(camera: PinholeCamera, target: Target, cMo: ArrayLike, *, style: str = "dots",
                  dot_radius_m: float | None = None, plate_margin_m: float | None = None,
                  px_per_m: float = DEFAULT_PX_PER_M, line_width_px: float = 2.0, mesh: Any = None,
                  **options: Any) -> NDArray[np.uint8]:
    """The camera image of a vsdemo ``Target`` seen from ``cMo``.

    - square, polygon, points (coplanar): a light plate in the points' plane
      with a dark dot at each point (``style="dots"``), or, for a square or a
      polygon with ``style="blob"``, the dark polygon itself; the plate
      extends ``plate_margin_m`` (default: 3 dot radii) beyond the points;
    - points not coplanar: dark discs of the dot radius facing the camera;
    - circle: the dark disc (its image: the exact ellipse) on the background;
    - sphere, cylinder (or any ``mesh`` given): the z-buffered trimesh mesh;
    - lines: dark strokes ``line_width_px`` wide along the target's segments.

    ``options`` go to ``render_plate`` / ``render_mesh``: background,
    distortion, noise_sigma, blur_sigma, seed, supersample.

    >>> from vsdemo.targets import square
    >>> img = render_target(PinholeCamera(), square(0.2), pose_from_vector([0, 0, 1, 0, 0, 0]))
    >>> int(img[160, 240]), int(img[240, 320])
    (30, 220)
    """
    cMo = np.asarray(cMo, dtype=float)
    if camera.xi != 0.0:
        raise ValueError("the renderer draws through a pinhole camera; a unified (omnidirectional) camera "
                         "has no rendered image yet")
    if mesh is not None or target.kind in ("sphere", "cylinder"):
        return render_mesh(camera, cMo, mesh if mesh is not None else target_mesh(target), **options)
    if target.kind == "lines":
        image = _render_ideal(camera, _draw_segments(cMo, np.asarray(target.points), line_width_px,
                                                     options.get("background", BACKGROUND_LEVEL), camera.fx),
                              options.get("distortion"), options.get("supersample", 2),
                              options.get("background", BACKGROUND_LEVEL))
        return _finish(image, options.get("blur_sigma", 0.0), options.get("noise_sigma", 0.0), options.get("seed", 0))
    if target.kind == "circle":
        oMp = _circle_frame(np.asarray(target.center, dtype=float), np.asarray(target.normal, dtype=float))
        background = options.get("background", BACKGROUND_LEVEL)
        px_per_m = texture_resolution((2.0 * target.radius, 2.0 * target.radius), px_per_m)
        texture = _cached_texture(("disc", target.radius, px_per_m, background),
                                  lambda: disc_texture(target.radius, px_per_m, surround_level=background))
        side = texture.shape[1] / px_per_m
        return render_plate(camera, cMo @ oMp, texture, (side, side), **options)
    points = np.asarray(target.points, dtype=float)
    if target.kind not in ("square", "polygon", "points"):
        raise ValueError(f"cannot render a target of kind {target.kind!r}")
    radius = default_dot_radius(points) if dot_radius_m is None else float(dot_radius_m)
    if not target.is_planar:
        return render_points(camera, cMo, points, radius, **options)
    oMp = _plate_frame(points, target.normal)
    local = transform_points(np.linalg.inv(oMp), points)
    margin = 3.0 * radius if plate_margin_m is None else float(plate_margin_m)
    half = np.abs(local[:, :2]).max(axis=0) + margin
    plate_size = (2.0 * float(half[0]), 2.0 * float(half[1]))
    px_per_m = texture_resolution(plate_size, px_per_m)
    if style == "blob" and target.kind in ("square", "polygon"):
        key = ("blob", local.tobytes(), plate_size, px_per_m)
        texture = _cached_texture(key, lambda: blob_plate_texture(local, plate_size, px_per_m))
    elif style in ("dots", "blob"):
        key = ("dots", local.tobytes(), plate_size, radius, px_per_m)
        texture = _cached_texture(key, lambda: dot_plate_texture(local, plate_size, radius, px_per_m))
    else:
        raise ValueError(f"style must be 'dots' or 'blob', not {style!r}")
    return render_plate(camera, cMo @ oMp, texture, plate_size, **options)


# --------------------------------------------------------------------------- speed


__all__: Sequence[str] = (
    "PLATE_LEVEL", "INK_LEVEL", "BACKGROUND_LEVEL", "dot_plate_texture", "blob_plate_texture", "disc_texture",
    "checkerboard_texture", "checkerboard_plate_size", "checkerboard_corners", "distort_normalized",
    "undistort_normalized", "plate_homography", "render_plate", "render_mesh", "render_points",
    "render_target", "target_mesh", "default_dot_radius", "texture_resolution", "MAX_TEXTURE_PIXELS",
)
