"""Features measured on images: dot centroids matched to the target's points, blob moments, edge lines.

This is the step the servo loop runs on every rendered frame when the
features come from the image (issue 5, ``[measurement] source = "image"``):

- ``measure_dots(image, camera, predicted_pixels)``: the sub-pixel centroid of
  every dark dot, each matched to the expected point nearest to its predicted
  pixel. A missing dot, two dots near one prediction, or one dot claimed by
  two points gives a ``Measurement`` whose ``lost`` names the reason: the loop
  stops with ``features_lost``; nothing here raises on what an image contains.
- ``measure_blob_moments(image, order)``: the raw moments m_ij of the largest
  dark region (the notes' "Image interpretation"), in pixels;
  ``moments_to_normalized`` turns them into normalised coordinates.
- ``fit_edge_line(image, p0, p1)``: the straight edge near a predicted
  segment, by total least squares on the gradient-weighted pixels of a band.

Dark means ``I <= threshold``; the threshold defaults to the level halfway
between the two modes of the smoothed histogram (``dark_threshold``).
Regions touching the image border are left out: a dot cut by the border has a
biased centroid, and the scene behind the plate (darker than the plate) is
always such a region.

OpenCV's ``connectedComponentsWithStats`` does the labelling here (the loop
needs it fast); ``processing.label_regions`` is the hand-written version,
tested to give the same regions.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from math import comb

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..camera import PinholeCamera
from .processing import Valley, region_moments, valley_threshold

Array = NDArray[np.float64]


def dark_threshold(image: NDArray) -> float:
    """The default dark/light threshold of an 8-bit image for measuring: halfway between the histogram's two modes.

    The modes are those of ``valley_threshold``. The valley itself is the
    notes' segmentation threshold, but on a clean rendered image the
    histogram is nearly flat between the modes (the anti-aliased rim pixels)
    and its lowest point may sit anywhere there; halfway between the modes is
    the level of a half-covered pixel, so counting the pixels below it
    measures areas without bias. A single-mode image gives its mean level.
    """
    hist = cv2.calcHist([np.ascontiguousarray(image, dtype=np.uint8)], [0], None, [256], [0, 256]).ravel()
    valley: Valley = valley_threshold(hist)
    return 0.5 * (valley.modes[0] + valley.modes[1]) if valley.bimodal else float(np.mean(image))


# --------------------------------------------------------------------------- dots


@dataclass(frozen=True)
class Dots:
    """Dark dots found in an image: (K, 2) centroids (u, v) in pixels, their areas (pixels), the threshold used."""

    centroids: Array
    areas: NDArray[np.int64]
    threshold: float


def _dark_components(image: NDArray, threshold: float, min_area_px: int) -> tuple[NDArray[np.int32], NDArray[np.int32], list[int]]:
    """Labels, stats and the indices of the dark regions of at least ``min_area_px`` not touching the border."""
    dark = (image <= threshold).astype(np.uint8)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(dark, connectivity=8)
    rows, cols = image.shape
    keep = []
    for k in range(1, n):
        x, y, w, h, area = stats[k]
        if area < min_area_px or x == 0 or y == 0 or x + w == cols or y + h == rows:
            continue
        keep.append(k)
    return labels, stats, keep


def dot_centroids(image: ArrayLike, *, threshold: float | None = None, min_area_px: int = 4,
                  max_area_px: int | None = None, margin_px: int = 3) -> Dots:
    """Sub-pixel centroids of the dark dots (regions not touching the border), weighted by their darkness.

    Each dark region is grown by ``margin_px`` pixels (not into other dark
    regions), which takes in its anti-aliased or blurred rim; the light level
    ``L`` around it is the median of a ring two pixels wide just outside. The
    centroid is the first moment of the darkness ``w = L - I``:

        u_bar = sum w u / sum w,   v_bar = sum w v / sum w      (the notes' m_10 / m_00, m_01 / m_00)

    ``w`` is linear in the ink coverage of each pixel, so the centroid is that
    of the dot itself, to a small fraction of a pixel, whatever the
    threshold; noise on the plate pixels of the window averages out (``w`` is
    not clipped at zero, which would bias it).

    >>> img = np.full((12, 12), 220, np.uint8); img[4:7, 5:8] = 30
    >>> dot_centroids(img, threshold=125).centroids
    array([[6., 5.]])
    """
    image = np.asarray(image)
    T = dark_threshold(image) if threshold is None else float(threshold)
    labels, stats, keep = _dark_components(image, T, min_area_px)
    centroids, areas = [], []
    rows, cols = image.shape
    outer = margin_px + 2
    for k in keep:
        x, y, w, h, area = stats[k]
        if max_area_px is not None and area > max_area_px:
            continue
        x0, y0 = max(0, x - outer), max(0, y - outer)
        x1, y1 = min(cols, x + w + outer), min(rows, y + h + outer)
        crop_labels = labels[y0:y1, x0:x1]
        free = (crop_labels == k) | (crop_labels == 0)
        mine = (crop_labels == k).astype(np.uint8)
        grown = cv2.dilate(mine, np.ones((2 * margin_px + 1, 2 * margin_px + 1), np.uint8)).astype(bool) & free
        ring = cv2.dilate(mine, np.ones((2 * outer + 1, 2 * outer + 1), np.uint8)).astype(bool) & free & ~grown
        crop = image[y0:y1, x0:x1].astype(float)
        if not ring.any():
            continue
        light = float(np.median(crop[ring]))
        weights = np.where(grown, light - crop, 0.0)
        total = weights.sum()
        if total <= 0.0:
            continue
        u = x0 + (weights.sum(axis=0) @ np.arange(x1 - x0)) / total
        v = y0 + (weights.sum(axis=1) @ np.arange(y1 - y0)) / total
        centroids.append((u, v))
        areas.append(int(area))
    return Dots(np.array(centroids, dtype=float).reshape(-1, 2), np.array(areas, dtype=np.int64), T)


@dataclass(frozen=True)
class Measurement:
    """Measured image points: ``pixels`` (N, 2) in the order of the predictions, or ``lost`` (the reason).

    When ``lost`` is None every row of ``pixels`` is a matched dot and
    ``normalized`` holds (x, y) = ((u - cx)/fx, (v - cy)/fy), undistorted if a
    distortion was given. When ``lost`` is a string the rows that could not
    be matched are NaN. ``detections`` are all the dots found (for drawing).
    """

    pixels: Array
    normalized: Array
    lost: str | None
    detections: Array = field(default_factory=lambda: np.empty((0, 2)))
    threshold: float = float("nan")

    @property
    def ok(self) -> bool:
        return self.lost is None


def match_dots(detected: ArrayLike, predicted: ArrayLike, *, max_distance_px: float = 20.0,
               ambiguity_ratio: float = 2.0) -> tuple[Array, str | None]:
    """Match each predicted pixel (N, 2) to the nearest detected dot (K, 2): ((N, 2) pixels, lost reason or None).

    Point i (row i - 1 of ``predicted``) is:
    - not found when no dot lies within ``max_distance_px`` of its prediction;
    - ambiguous when a second dot lies within ``max_distance_px`` and is less
      than ``ambiguity_ratio`` times as far as the nearest;
    and two points may not claim the same dot. The first failure, in point
    order, is the reason returned (points numbered from 1, as users count);
    unmatched rows are NaN.

    >>> match_dots([[10.0, 10.0], [50.0, 50.0]], [[11.0, 10.0], [49.0, 51.0]])[1] is None
    True
    >>> match_dots([[10.0, 10.0]], [[11.0, 10.0], [49.0, 51.0]])[1]
    'dot 2 not found (none within 20 px of its predicted pixel)'
    >>> match_dots([[10.0, 10.0], [14.0, 10.0]], [[12.0, 10.0]])[1]
    'two dots near point 1 (2.0 and 2.0 px from its predicted pixel)'
    """
    detected = np.asarray(detected, dtype=float).reshape(-1, 2)
    predicted = np.asarray(predicted, dtype=float).reshape(-1, 2)
    pixels = np.full(predicted.shape, np.nan)
    reasons: list[str] = []
    owner: dict[int, int] = {}
    for i, p in enumerate(predicted):
        if not np.all(np.isfinite(p)):
            reasons.append(f"point {i + 1} has no predicted pixel (behind the camera)")
            continue
        d = np.hypot(*(detected - p).T) if len(detected) else np.empty(0)
        near = np.argsort(d)[: 2]
        near = near[d[near] <= max_distance_px]
        if len(near) == 0:
            reasons.append(f"dot {i + 1} not found (none within {max_distance_px:g} px of its predicted pixel)")
            continue
        if len(near) == 2 and d[near[1]] < ambiguity_ratio * d[near[0]]:
            reasons.append(f"two dots near point {i + 1} ({d[near[0]]:.1f} and {d[near[1]]:.1f} px from its predicted pixel)")
            continue
        j = int(near[0])
        if j in owner:
            reasons.append(f"points {owner[j] + 1} and {i + 1} matched the same dot")
            pixels[owner[j]] = np.nan
            continue
        owner[j] = i
        pixels[i] = detected[j]
    return pixels, (reasons[0] if reasons else None)


def measure_dots(image: ArrayLike, camera: PinholeCamera, predicted_pixels: ArrayLike, *,
                 max_distance_px: float = 20.0, ambiguity_ratio: float = 2.0, threshold: float | None = None,
                 min_area_px: int = 4, distortion: ArrayLike | None = None) -> Measurement:
    """The dots of ``image`` matched to the expected points: the measurement the servo loop uses.

    ``predicted_pixels`` (N, 2): where each target point is expected (for
    instance its projection at the current pose, or the previous
    measurement); NaN rows mean "not predictable" and make the result lost.
    Never raises on the image content: a missing dot, two dots near one
    prediction, a dot claimed twice, or no dot at all give ``lost`` (see
    ``match_dots``). ``distortion``: the lens model to undo when computing
    ``normalized`` (the pixels stay as measured).
    """
    image = np.asarray(image)
    predicted = np.asarray(predicted_pixels, dtype=float).reshape(-1, 2)
    if image.ndim != 2 or image.size == 0:
        nan = np.full(predicted.shape, np.nan)
        return Measurement(nan, nan, "no image (expected a 2D gray-level array)")
    if image.dtype != np.uint8:
        image = np.clip(np.rint(image), 0, 255).astype(np.uint8)
    dots = dot_centroids(image, threshold=threshold, min_area_px=min_area_px)
    if len(dots.centroids) == 0:
        nan = np.full(predicted.shape, np.nan)
        return Measurement(nan, nan, "no dot found in the image", dots.centroids, dots.threshold)
    pixels, lost = match_dots(dots.centroids, predicted, max_distance_px=max_distance_px,
                              ambiguity_ratio=ambiguity_ratio)
    normalized = camera.pixel_to_normalized(pixels)
    if distortion is not None and np.any(np.asarray(distortion, dtype=float)):
        from .render import undistort_normalized

        finite = np.all(np.isfinite(normalized), axis=1)
        normalized[finite] = undistort_normalized(normalized[finite], distortion)
    return Measurement(pixels, normalized, lost, dots.centroids, dots.threshold)


# --------------------------------------------------------------------------- blob moments


def largest_dark_region(image: ArrayLike, *, threshold: float | None = None, min_area_px: int = 4) -> NDArray[np.uint8] | None:
    """Binary mask (0/1) of the largest dark region not touching the image border, or None."""
    image = np.asarray(image)
    T = dark_threshold(image) if threshold is None else float(threshold)
    labels, stats, keep = _dark_components(image, T, min_area_px)
    if not keep:
        return None
    best = max(keep, key=lambda k: stats[k][cv2.CC_STAT_AREA])
    return (labels == best).astype(np.uint8)


def measure_blob_moments(image: ArrayLike, order: int = 4, *, threshold: float | None = None,
                         min_area_px: int = 4) -> Array | None:
    """Raw moments M[i, j] = m_ij (pixels, X = column, Y = row) of the largest dark region, or None if there is none.

    The notes' binary case: m_ij = sum over R of X^i Y^j. Returns an
    (order + 1, order + 1) array (all entries filled). Equal to
    ``cv2.moments(mask, binaryImage=True)`` for the orders OpenCV has (<= 3).

    >>> img = np.full((8, 8), 220, np.uint8); img[2:4, 3:6] = 30
    >>> M = measure_blob_moments(img, 1, threshold=125)
    >>> float(M[0, 0]), float(M[1, 0] / M[0, 0]), float(M[0, 1] / M[0, 0])
    (6.0, 4.0, 2.5)
    """
    mask = largest_dark_region(image, threshold=threshold, min_area_px=min_area_px)
    return None if mask is None else region_moments(mask, order)


def moments_to_normalized(M_px: ArrayLike, camera: PinholeCamera) -> Array:
    """Pixel moments -> moments in normalised coordinates, x = (u - cx)/fx, y = (v - cy)/fy, dA = du dv / (fx fy).

        m'_ij = 1 / (fx^(i+1) fy^(j+1)) sum_a<=i sum_b<=j C(i, a) C(j, b) (-cx)^(i-a) (-cy)^(j-b) m_ab

    (binomial expansion of the normalised coordinates in the pixel ones), so
    that m'_00 is the area in the normalised image plane, as the moment
    features of ``vsdemo.features.moments`` expect.

    >>> M = np.array([[4.0, 8.0], [8.0, 0.0]])  # area 4 px at centroid (2, 2)
    >>> moments_to_normalized(M, PinholeCamera(fx=2.0, fy=2.0, cx=2.0, cy=2.0, width=4, height=4))[:2, :2]
    array([[1., 0.],
           [0., 0.]])
    """
    M = np.asarray(M_px, dtype=float)
    n = M.shape[0]
    out = np.zeros_like(M)
    for i in range(n):
        for j in range(n - i):
            total = 0.0
            for a in range(i + 1):
                for b in range(j + 1):
                    total += comb(i, a) * comb(j, b) * (-camera.cx) ** (i - a) * (-camera.cy) ** (j - b) * M[a, b]
            out[i, j] = total / (camera.fx ** (i + 1) * camera.fy ** (j + 1))
    return out


# --------------------------------------------------------------------------- lines


@dataclass(frozen=True)
class LineFit:
    """A straight image line u cos(theta) + v sin(theta) = rho (pixels), through ``point`` along ``direction``."""

    point: Array
    direction: Array
    rho: float
    theta: float
    rms_px: float
    n_pixels: int


def total_least_squares_line(points: ArrayLike, weights: ArrayLike | None = None) -> tuple[Array, Array, float]:
    """The line minimising sum w d^2 (d: orthogonal distance): (centroid, unit direction, weighted rms distance).

    The centroid c = sum w p / sum w lies on it; its direction is the
    eigenvector of the largest eigenvalue of the scatter matrix
    S = sum w (p - c)(p - c)^T, the smallest eigenvalue being sum w d^2.
    With unit weights this is ``cv2.fitLine(points, cv2.DIST_L2, 0, ...)``.

    >>> c, d, rms = total_least_squares_line([[0.0, 1.0], [1.0, 2.0], [2.0, 3.0]])
    >>> c, np.abs(d).round(6), round(rms, 9)
    (array([1., 2.]), array([0.707107, 0.707107]), 0.0)
    """
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    w = np.ones(len(p)) if weights is None else np.asarray(weights, dtype=float).ravel()
    c = (w @ p) / w.sum()
    q = p - c
    S = (q * w[:, None]).T @ q
    values, vectors = np.linalg.eigh(S)
    return c, vectors[:, 1], float(np.sqrt(max(values[0], 0.0) / w.sum()))


def line_parameters(point: ArrayLike, direction: ArrayLike) -> tuple[float, float]:
    """(rho, theta) of the line through ``point`` along ``direction``: u cos(theta) + v sin(theta) = rho.

    theta is the angle of the normal (-d_v, d_u) rotated by pi when needed so that
    theta lies in (-pi, pi]; rho may be negative (the convention of ``features.lines``).
    """
    p = np.asarray(point, dtype=float)
    d = np.asarray(direction, dtype=float)
    normal = np.array([-d[1], d[0]]) / np.linalg.norm(d)
    theta = float(np.arctan2(normal[1], normal[0]))
    return float(p @ normal), theta


def fit_edge_line(image: ArrayLike, p0: ArrayLike, p1: ArrayLike, *, band_px: float = 4.0, trim: float = 0.15,
                  iterations: int = 2, min_pixels: int = 10) -> LineFit | None:
    """The straight edge near the predicted segment p0 -> p1 (pixels), or None if too few edge pixels.

    Pixels within ``band_px`` of the predicted line and in the middle part of
    the segment (``trim`` of its length cut at each end, away from corners)
    are weighted by their Sobel gradient magnitude above a floor (a fifth of
    the band's largest), and the line is their weighted total least squares
    fit: the weighted centroid across a symmetric edge profile lies on the
    edge, which makes the fit sub-pixel. The band is re-centred on the fit
    ``iterations`` times.
    """
    image = np.asarray(image)
    a, b = np.asarray(p0, dtype=float), np.asarray(p1, dtype=float)
    length = float(np.linalg.norm(b - a))
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))) or length < 2.0:
        return None
    rows, cols = image.shape
    pad = int(np.ceil(band_px)) + 3
    x0 = int(max(0, np.floor(min(a[0], b[0])) - pad)); x1 = int(min(cols, np.ceil(max(a[0], b[0])) + pad + 1))
    y0 = int(max(0, np.floor(min(a[1], b[1])) - pad)); y1 = int(min(rows, np.ceil(max(a[1], b[1])) + pad + 1))
    if x1 - x0 < 3 or y1 - y0 < 3:
        return None
    crop = image[y0:y1, x0:x1].astype(np.float64)
    magnitude = np.hypot(cv2.Sobel(crop, cv2.CV_64F, 1, 0), cv2.Sobel(crop, cv2.CV_64F, 0, 1))
    gu, gv = np.meshgrid(np.arange(x0, x1, dtype=float), np.arange(y0, y1, dtype=float))
    pts = np.column_stack([gu.ravel(), gv.ravel()])
    mag = magnitude.ravel()
    # keep the pixels whose 3x3 Sobel window lies inside the image
    inner = (pts[:, 0] >= 1) & (pts[:, 0] <= cols - 2) & (pts[:, 1] >= 1) & (pts[:, 1] <= rows - 2)
    centre, direction = a, (b - a) / length
    fit = None
    for _ in range(max(1, iterations)):
        normal = np.array([-direction[1], direction[0]])
        along = (pts - a) @ ((b - a) / length)
        across = (pts - centre) @ normal
        sel = inner & (np.abs(across) <= band_px) & (along >= trim * length) & (along <= (1 - trim) * length)
        if sel.sum() < min_pixels:
            return fit
        w = mag[sel]
        w = np.maximum(w - 0.2 * w.max(), 0.0)
        if np.count_nonzero(w) < min_pixels:
            return fit
        centre, direction, rms = total_least_squares_line(pts[sel], w)
        if direction @ (b - a) < 0:
            direction = -direction
        rho, theta = line_parameters(centre, direction)
        fit = LineFit(centre, direction, rho, theta, rms, int(np.count_nonzero(w)))
    return fit


# --------------------------------------------------------------------------- speed
