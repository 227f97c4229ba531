"""The image-processing chain of the notes (sections Image Processing, Image segmentation, Image interpretation).

Each step is a pure function over numpy arrays and returns an array the app
can show as an image layer (or plot): histogram -> smoothed histogram and its
valley threshold -> binary image -> region labels -> region moments, centroid,
central moments, inertia tensor, principal axes, orientation; and the
boundary-based branch: gradients (first differences, Roberts, Sobel) with their
magnitude and direction, the Laplacian and its zero crossings, thresholded
edge maps; corner points.

Conventions: an image ``I`` is a 2D array indexed ``I[row, column]``; the
notes' ``X_I`` is the column index and ``Y_I`` the row index (pixel centres
at integer coordinates, y pointing down, as in OpenCV). Borders of the
filters are reflected without repeating the edge pixel (``...cb|abc|ba...``,
OpenCV's ``BORDER_REFLECT_101`` and numpy's ``mode="reflect"``), so each filter
here equals its OpenCV counterpart pixel for pixel.

Region labelling and moments are written by hand because they are what the
notes teach; ``vsdemo.vision.extraction`` uses OpenCV's equivalents in the
servo loop for speed, and the tests check that both agree.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.ndimage import gaussian_filter1d

Array = NDArray[np.float64]
Image = NDArray


# --------------------------------------------------------------------------- histogram and threshold


def histogram(image: ArrayLike, levels: int = 256) -> NDArray[np.int64]:
    """Gray-level histogram: h(k) = number of pixels of gray level k, k = 0 .. levels - 1.

    "It provides the frequency of occurrence of each gray level in the image."

    >>> histogram(np.array([[0, 1, 1], [255, 1, 0]], np.uint8))[[0, 1, 2, 255]]
    array([2, 3, 0, 1])
    """
    return np.bincount(np.asarray(image).ravel().astype(np.int64), minlength=levels)[:levels]


def normalized_histogram(image: ArrayLike, levels: int = 256) -> Array:
    """Normalised histogram: p(k) = h(k) / N, N the number of pixels (the p(k) sum to 1).

    >>> normalized_histogram(np.array([[0, 1, 1, 3]], np.uint8), 4)
    array([0.25, 0.5 , 0.  , 0.25])
    """
    h = histogram(image, levels)
    return h / max(1, int(np.asarray(image).size))


def smooth_histogram(hist: ArrayLike, sigma_levels: float) -> Array:
    """The histogram convolved with a Gaussian of standard deviation ``sigma_levels`` gray levels.

    Edges are reflected (``mode="nearest"``), so no mass leaks off the scale; the
    kernel is cut at 4 sigma.
    """
    return gaussian_filter1d(np.asarray(hist, dtype=float), float(sigma_levels), mode="nearest", truncate=4.0)


def local_maxima(values: ArrayLike) -> NDArray[np.int64]:
    """Indices of the strict local maxima of a 1D signal; a flat top counts once, at its middle.

    >>> local_maxima([0, 2, 1, 3, 3, 3, 0])
    array([1, 4])
    """
    v = np.asarray(values, dtype=float)
    # compress plateaus: keep the first index of each run of equal values
    change = np.r_[True, v[1:] != v[:-1]]
    starts = np.nonzero(change)[0]
    ends = np.r_[starts[1:] - 1, len(v) - 1]
    runs = v[starts]
    left = np.r_[-np.inf, runs[:-1]]
    right = np.r_[runs[1:], -np.inf]
    peak = (runs > left) & (runs > right)
    return ((starts[peak] + ends[peak]) // 2).astype(np.int64)


@dataclass(frozen=True)
class Valley:
    """A valley threshold: the gray level, the two modes it separates, and the histogram it was read on."""

    threshold: int
    modes: tuple[int, int]
    sigma_levels: float
    smoothed: Array
    bimodal: bool


def valley_threshold(image_or_hist: ArrayLike, *, sigma_start: float = 1.0, sigma_growth: float = 1.25,
                     sigma_max: float = 64.0) -> Valley:
    """The threshold "at the minimum among two peaks (named modes)" of the gray-level histogram.

    Smoothing: the histogram is convolved with a Gaussian, its width growing
    from ``sigma_start`` by the factor ``sigma_growth`` until at most two local
    maxima (modes) remain (Prewitt and Mendelsohn's "minimum" method, with a
    Gaussian in place of repeated three-point means). Mode search: the modes
    are those two maxima; the threshold is the lowest point of the smoothed
    histogram between them (the middle of the lowest stretch if it is flat).
    The class of a pixel is ``I <= threshold`` (dark) or ``I > threshold``
    (light). If the histogram never becomes bimodal before ``sigma_max``
    (a single mode), ``bimodal`` is False and the threshold is that mode's
    level. If one more step of smoothing would jump from three or more modes
    to a single one, the two highest modes of the last step are used.

    Pass an image (any integer array, 0..255) or a 256-bin histogram.

    >>> img = np.r_[np.full(60, 40), np.full(40, 200)].astype(np.uint8).reshape(10, 10)
    >>> v = valley_threshold(img)
    >>> v.modes, 40 < v.threshold < 200, v.bimodal
    ((40, 200), True, True)
    """
    a = np.asarray(image_or_hist)
    hist = a.astype(float) if (a.ndim == 1 and a.size == 256) else histogram(a).astype(float)
    sigma = float(sigma_start)
    smoothed = smooth_histogram(hist, sigma)
    peaks = local_maxima(np.round(smoothed, 12))
    while len(peaks) > 2 and sigma < sigma_max:
        wider = smooth_histogram(hist, sigma * sigma_growth)
        wider_peaks = local_maxima(np.round(wider, 12))
        if len(wider_peaks) < 2:  # went from three or more modes straight to one: keep the last bimodal reading
            break
        sigma, smoothed, peaks = sigma * sigma_growth, wider, wider_peaks
    if len(peaks) < 2:
        mode = int(peaks[0]) if len(peaks) else int(np.argmax(smoothed))
        return Valley(mode, (mode, mode), sigma, smoothed, False)
    if len(peaks) > 2:  # keep the two highest
        peaks = np.sort(peaks[np.argsort(smoothed[peaks])[-2:]])
    lo, hi = int(peaks[0]), int(peaks[1])
    between = smoothed[lo:hi + 1]
    lowest = np.nonzero(between <= between.min() + 1e-12 * max(1.0, between.max()))[0]
    threshold = lo + int((lowest[0] + lowest[-1]) // 2)
    return Valley(threshold, (lo, hi), sigma, smoothed, True)


def binarize(image: ArrayLike, threshold: float, *, dark: bool = False) -> NDArray[np.uint8]:
    """Binarisation: 1 where the gray level is above the threshold (white), 0 elsewhere (black).

    With ``dark=True`` the dark pixels (``I <= threshold``) are the 1s: the
    objects of a dark-on-light image. Equal to ``cv2.threshold`` with
    ``THRESH_BINARY`` (``THRESH_BINARY_INV``) and maxval 1.

    >>> binarize(np.array([[10, 128, 200]]), 128), binarize(np.array([[10, 128, 200]]), 128, dark=True)
    (array([[0, 0, 1]], dtype=uint8), array([[1, 1, 0]], dtype=uint8))
    """
    image = np.asarray(image)
    return (image <= threshold).astype(np.uint8) if dark else (image > threshold).astype(np.uint8)


# --------------------------------------------------------------------------- region labelling


class _UnionFind:
    """Disjoint sets over 0..n-1 with path halving and union by smaller root (the equivalence table)."""

    def __init__(self, n: int) -> None:
        self.parent = list(range(n))

    def find(self, a: int) -> int:
        parent = self.parent
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    def union(self, a: int, b: int) -> None:
        ra, rb = self.find(a), self.find(b)
        if ra != rb:
            if ra < rb:
                self.parent[rb] = ra
            else:
                self.parent[ra] = rb


def label_regions(binary: ArrayLike, connectivity: int = 8) -> tuple[int, NDArray[np.int32]]:
    """Region labelling by the classical two-pass algorithm with a union-find equivalence table.

    Returns ``(n_labels, labels)`` as ``cv2.connectedComponents`` does: label 0
    is the background (pixels equal to 0), regions are 1 .. n_labels - 1,
    numbered in raster order of their first pixel. ``connectivity``: 4 or 8.

    First pass: every horizontal run of foreground pixels in a row gets a
    provisional label (a run is connected by itself); a run is equivalent to
    each run of the previous row it touches (same column for 4-connectivity,
    also the diagonal columns for 8-connectivity): the pairs go to the
    union-find table. Second pass: every provisional label is replaced by its
    set's representative, renumbered 1, 2, ... in raster order.

    >>> n, labels = label_regions(np.array([[1, 0, 1], [0, 1, 0], [1, 0, 0]]), 4)
    >>> n, labels.tolist()
    (5, [[1, 0, 2], [0, 3, 0], [4, 0, 0]])
    >>> label_regions(np.array([[1, 0, 1], [0, 1, 0], [1, 0, 0]]), 8)[0]
    2
    """
    if connectivity not in (4, 8):
        raise ValueError("connectivity must be 4 or 8")
    fg = np.asarray(binary) != 0
    rows, cols = fg.shape
    # first pass (vectorised over pixels): provisional label = index of the run
    starts = fg & ~np.pad(fg, ((0, 0), (1, 0)))[:, :-1]
    run = np.cumsum(starts.ravel()).reshape(rows, cols) * fg
    n_runs = int(run.max()) if run.size else 0
    pairs = [np.stack([run[1:][fg[1:] & fg[:-1]], run[:-1][fg[1:] & fg[:-1]]], axis=1)]
    if connectivity == 8:
        down_right = fg[1:, 1:] & fg[:-1, :-1]
        down_left = fg[1:, :-1] & fg[:-1, 1:]
        pairs.append(np.stack([run[1:, 1:][down_right], run[:-1, :-1][down_right]], axis=1))
        pairs.append(np.stack([run[1:, :-1][down_left], run[:-1, 1:][down_left]], axis=1))
    table = _UnionFind(n_runs + 1)
    for a, b in np.unique(np.concatenate(pairs), axis=0).tolist():
        table.union(a, b)
    # second pass: representative of each run, renumbered in raster order of first appearance
    roots = np.array([table.find(i) for i in range(n_runs + 1)], dtype=np.int64)
    first_seen = np.unique(roots[1:], return_index=True)
    order = np.argsort(first_seen[1])
    renumber = np.zeros(n_runs + 1, dtype=np.int32)
    new_label = np.empty(len(first_seen[0]), dtype=np.int32)
    new_label[order] = np.arange(1, len(order) + 1, dtype=np.int32)
    lookup = dict(zip(first_seen[0].tolist(), new_label.tolist()))
    renumber[1:] = [lookup[r] for r in roots[1:].tolist()]
    return len(order) + 1, renumber[run]


def region_areas(labels: ArrayLike, n_labels: int) -> NDArray[np.int64]:
    """m_00 of every label (pixel counts), label 0 included."""
    return np.bincount(np.asarray(labels).ravel(), minlength=n_labels)[:n_labels]


# --------------------------------------------------------------------------- moments


def _powers(n: int, order: int, origin: float = 0.0) -> Array:
    """(order + 1, n) table of (k - origin)^i for k = 0 .. n - 1."""
    k = np.arange(n, dtype=float) - origin
    return k[None, :] ** np.arange(order + 1)[:, None]


def region_moments(region: ArrayLike, order: int = 3) -> Array:
    """Moments m_ij = sum over R of I(X_I, Y_I) X_I^i Y_I^j, as an (order + 1, order + 1) array M[i, j].

    ``region``: a binary mask (I = 1 on the region, the notes' binary case) or
    a gray-level weight image. X_I is the column index, Y_I the row index. All
    entries are computed (also i + j > order). m_00 is the area ("mass").

    >>> M = region_moments(np.array([[0, 1, 1], [0, 1, 1]]), 2)
    >>> float(M[0, 0]), float(M[1, 0]), float(M[0, 1]), float(M[2, 0])
    (4.0, 6.0, 2.0, 10.0)
    """
    I = np.asarray(region, dtype=float)
    return _powers(I.shape[1], order) @ I.T @ _powers(I.shape[0], order).T


def centroid(M: ArrayLike) -> tuple[float, float]:
    """Centroid (position) of the region: x_bar = m_10 / m_00, y_bar = m_01 / m_00.

    >>> centroid(region_moments(np.array([[0, 1, 1], [0, 1, 1]]), 1))
    (1.5, 0.5)
    """
    M = np.asarray(M, dtype=float)
    return float(M[1, 0] / M[0, 0]), float(M[0, 1] / M[0, 0])


def central_moments(region: ArrayLike, order: int = 3) -> Array:
    """Central moments mu_ij = sum over R of I (X_I - x_bar)^i (Y_I - y_bar)^j, invariant to translation.

    Computed from their definition (about the centroid), not from the raw
    moments, which keeps every digit for large regions far from the origin.

    >>> mu = central_moments(np.array([[0, 1, 1], [0, 1, 1]]), 2)
    >>> float(mu[1, 0]), float(mu[2, 0]), float(mu[1, 1]), float(mu[0, 2])
    (0.0, 1.0, 0.0, 1.0)
    """
    I = np.asarray(region, dtype=float)
    x_bar, y_bar = centroid(region_moments(I, 1))
    return _powers(I.shape[1], order, x_bar) @ I.T @ _powers(I.shape[0], order, y_bar).T


def inertia_tensor(mu: ArrayLike) -> Array:
    """I = [[mu_20, mu_11], [mu_11, mu_02]]: the inertia tensor relative to the centre of mass.

    >>> inertia_tensor(np.array([[4.0, 0, 1], [0, 0.5, 0], [2.0, 0, 0]]))
    array([[2. , 0.5],
           [0.5, 1. ]])
    """
    mu = np.asarray(mu, dtype=float)
    return np.array([[mu[2, 0], mu[1, 1]], [mu[1, 1], mu[0, 2]]])


def principal_axes(I: ArrayLike) -> tuple[Array, Array]:
    """Principal moments of inertia (eigenvalues of I, largest first) and principal axes (unit columns).

    >>> values, axes = principal_axes([[2.0, 0.0], [0.0, 1.0]])
    >>> values, np.abs(axes)
    (array([2., 1.]), array([[1., 0.],
           [0., 1.]]))
    """
    values, vectors = np.linalg.eigh(np.asarray(I, dtype=float))
    return values[::-1], vectors[:, ::-1]


def orientation(mu: ArrayLike) -> float:
    """alpha = 1/2 tan^-1(2 mu_11 / (mu_20 - mu_02)): the angle from the X axis to the axis of the largest moment.

    Evaluated with ``atan2(2 mu_11, mu_20 - mu_02) / 2`` so that alpha lies in
    (-pi/2, pi/2] and always points along the principal axis of the largest
    eigenvalue of I (the notes' tan^-1 alone is ambiguous by pi/2). With y
    pointing down in the image, a positive alpha turns clockwise on screen.
    Undefined (0) for a region with mu_20 = mu_02 and mu_11 = 0 (a disc, a square).

    >>> round(orientation(np.array([[1.0, 0, 1], [0, 1, 0], [1, 0, 0]])), 6)   # mu_20 = mu_02 = mu_11 = 1
    0.785398
    """
    mu = np.asarray(mu, dtype=float)
    return 0.5 * float(np.arctan2(2.0 * mu[1, 1], mu[2, 0] - mu[0, 2]))


# --------------------------------------------------------------------------- gradients and edges


def correlate(image: ArrayLike, kernel: ArrayLike, anchor: tuple[int, int] | None = None) -> Array:
    """out(y, x) = sum_k,l kernel(k, l) I(y + k - ay, x + l - ax), borders reflected (BORDER_REFLECT_101).

    The discrete filtering of the notes' "convolution" step, written as
    OpenCV's ``filter2D`` computes it (a correlation: the kernel is not
    flipped). ``anchor = (ax, ay)`` defaults to the kernel centre.

    >>> correlate(np.array([[0.0, 1.0, 4.0]]), [[-1.0, 0.0, 1.0]])
    array([[0., 4., 0.]])
    """
    I = np.asarray(image, dtype=float)
    kernel = np.asarray(kernel, dtype=float)
    kh, kw = kernel.shape
    ax, ay = (kw // 2, kh // 2) if anchor is None else anchor
    padded = np.pad(I, ((ay, kh - 1 - ay), (ax, kw - 1 - ax)), mode="reflect")
    out = np.zeros_like(I)
    rows, cols = I.shape
    for k in range(kh):
        for l in range(kw):
            if kernel[k, l] != 0.0:
                out += kernel[k, l] * padded[k:k + rows, l:l + cols]
    return out


SOBEL_X = np.array([[-1.0, 0.0, 1.0], [-2.0, 0.0, 2.0], [-1.0, 0.0, 1.0]])
ROBERTS_1 = np.array([[1.0, 0.0], [0.0, -1.0]])
ROBERTS_2 = np.array([[0.0, 1.0], [-1.0, 0.0]])
LAPLACIAN_4 = np.array([[0.0, 1.0, 0.0], [1.0, -4.0, 1.0], [0.0, 1.0, 0.0]])


def sobel(image: ArrayLike) -> tuple[Array, Array]:
    """Sobel gradient (g_x, g_y): the kernels [[-1 0 1], [-2 0 2], [-1 0 1]] and its transpose.

    Equal to ``cv2.Sobel(image, cv2.CV_64F, 1, 0)`` and ``(0, 1)`` (3x3, default border).

    >>> gx, gy = sobel(np.array([[0, 0, 9, 9]] * 3, np.uint8))
    >>> gx[1].tolist(), gy[1].tolist()
    ([0.0, 36.0, 36.0, 0.0], [0.0, 0.0, 0.0, 0.0])
    """
    return correlate(image, SOBEL_X), correlate(image, SOBEL_X.T)


def roberts(image: ArrayLike) -> tuple[Array, Array]:
    """Roberts cross: g_1 = I(x, y) - I(x+1, y+1), g_2 = I(x+1, y) - I(x, y+1) (diagonal differences).

    The gradient estimate sits at the centre of the 2x2 cell (x + 1/2, y + 1/2);
    its components along the diagonals are g_1 and g_2, and its magnitude is
    sqrt(g_1^2 + g_2^2). Equal to ``cv2.filter2D`` with these kernels and
    ``anchor=(0, 0)``.

    >>> g1, g2 = roberts(np.array([[0.0, 0.0], [0.0, 8.0]]))
    >>> float(g1[0, 0]), float(g2[0, 0])
    (-8.0, 0.0)
    """
    return correlate(image, ROBERTS_1, (0, 0)), correlate(image, ROBERTS_2, (0, 0))


def first_differences(image: ArrayLike) -> tuple[Array, Array]:
    """First differences: g_x = I(x+1, y) - I(x, y), g_y = I(x, y+1) - I(x, y) (forward differences).

    >>> gx, gy = first_differences(np.array([[1.0, 4.0, 9.0]]))
    >>> gx.tolist(), gy.tolist()
    ([[3.0, 5.0, -5.0]], [[0.0, 0.0, 0.0]])
    """
    return correlate(image, [[-1.0, 1.0]], (0, 0)), correlate(image, [[-1.0], [1.0]], (0, 0))


def gradient_magnitude(gx: ArrayLike, gy: ArrayLike) -> Array:
    """|grad I| = sqrt(g_x^2 + g_y^2): the rate of change of the gray level."""
    return np.hypot(np.asarray(gx, dtype=float), np.asarray(gy, dtype=float))


def gradient_direction(gx: ArrayLike, gy: ArrayLike) -> Array:
    """atan2(g_y, g_x): the direction of the maximum variation of the gray level (radians, y down)."""
    return np.arctan2(np.asarray(gy, dtype=float), np.asarray(gx, dtype=float))


def edge_map(magnitude: ArrayLike, threshold: float) -> NDArray[np.uint8]:
    """Local edges: 1 where the gradient magnitude exceeds the threshold ("threshold to detect maximum")."""
    return (np.asarray(magnitude) > threshold).astype(np.uint8)


def laplacian(image: ArrayLike) -> Array:
    """Laplacian: I(x+1,y) + I(x-1,y) + I(x,y+1) + I(x,y-1) - 4 I(x,y), second differences along x and y.

    Equal to ``cv2.Laplacian(image, cv2.CV_64F)`` (ksize 1, default border).

    >>> laplacian(np.array([[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]]))[1, 1]
    np.float64(-4.0)
    """
    return correlate(image, LAPLACIAN_4)


def zero_crossings(lap: ArrayLike, min_jump: float = 0.0) -> NDArray[np.uint8]:
    """Edges as the zero crossings of the Laplacian: 1 where it changes sign toward the right or lower neighbour.

    A pair of neighbours (p, q) crosses zero when lap(p) and lap(q) have
    opposite signs (or one is 0 and the other is not) and |lap(p) - lap(q)| >
    ``min_jump`` (the threshold that rejects the many weak crossings noise
    makes; the notes: "sensitive to noise"); the pixel of the pair with the
    smaller |lap| is marked, as it is the closer to the crossing.

    >>> zero_crossings(np.array([[4.0, 1.0, -3.0, -3.0]])).tolist()
    [[0, 1, 0, 0]]
    """
    L = np.asarray(lap, dtype=float)
    out = np.zeros(L.shape, np.uint8)
    for axis in (0, 1):
        a = L[:-1, :] if axis == 0 else L[:, :-1]
        b = L[1:, :] if axis == 0 else L[:, 1:]
        cross = ((a * b < 0) | ((a == 0) ^ (b == 0))) & (np.abs(a - b) > min_jump)
        first = cross & (np.abs(a) <= np.abs(b))
        second = cross & ~first
        if axis == 0:
            out[:-1, :] |= first
            out[1:, :] |= second
        else:
            out[:, :-1] |= first
            out[:, 1:] |= second
    return out


# --------------------------------------------------------------------------- corners


def box_sum(image: ArrayLike, size: int) -> Array:
    """Sum over the size x size window centred on each pixel (borders reflected)."""
    return correlate(image, np.ones((size, size)))


def structure_tensor(image: ArrayLike, block_size: int = 3) -> tuple[Array, Array, Array]:
    """(A, B, C) = window sums of g_x^2, g_x g_y, g_y^2 over block_size x block_size: M = [[A, B], [B, C]].

    The gradient is Sobel's, scaled as ``cv2.cornerHarris`` scales it
    (1 / (4 block_size), and 1/255 for 8-bit images) so that the responses
    below compare with OpenCV's directly.
    """
    image = np.asarray(image)
    scale = 1.0 / (4.0 * block_size * (255.0 if image.dtype == np.uint8 else 1.0))
    gx, gy = sobel(image)
    gx, gy = gx * scale, gy * scale
    return box_sum(gx * gx, block_size), box_sum(gx * gy, block_size), box_sum(gy * gy, block_size)


def harris_response(image: ArrayLike, block_size: int = 3, k: float = 0.04) -> Array:
    """Harris and Stephens' corner measure R = det M - k (trace M)^2 of the structure tensor M.

    The notes name corners as the feature points ("relevant points of the
    object (e.g. corners)") without a detector; this is the classical one: a
    corner is where the gray level changes along both directions, i.e. where
    both eigenvalues of M are large. Equal to ``cv2.cornerHarris(image,
    block_size, 3, k)`` up to OpenCV's single precision.
    """
    A, B, C = structure_tensor(image, block_size)
    return A * C - B * B - k * (A + C) ** 2


def min_eigenvalue(image: ArrayLike, block_size: int = 3) -> Array:
    """Shi and Tomasi's corner measure: the smaller eigenvalue of M, (A + C)/2 - sqrt(((A - C)/2)^2 + B^2).

    Equal to ``cv2.cornerMinEigenVal(image, block_size, 3)`` up to single precision.
    """
    A, B, C = structure_tensor(image, block_size)
    return 0.5 * (A + C) - np.sqrt(0.25 * (A - C) ** 2 + B * B)


def corner_points(response: ArrayLike, max_corners: int = 100, quality: float = 0.01,
                  min_distance: float = 10.0) -> NDArray[np.float64]:
    """The strongest corners of a response map, as (K, 2) pixels (column, row), strongest first.

    As ``cv2.goodFeaturesToTrack``: keep the 3x3 local maxima above ``quality``
    times the best response, then, strongest first, accept a corner only if
    no accepted one lies within ``min_distance`` pixels.
    """
    R = np.asarray(response, dtype=float)
    padded = np.pad(R, 1, mode="constant", constant_values=-np.inf)
    neighbourhood = np.max([padded[1 + dy:1 + dy + R.shape[0], 1 + dx:1 + dx + R.shape[1]]
                            for dy in (-1, 0, 1) for dx in (-1, 0, 1)], axis=0)
    best = R.max() if R.size else 0.0
    rows, cols = np.nonzero((R >= neighbourhood) & (R > quality * best) & (R > 0))
    order = np.argsort(-R[rows, cols], kind="stable")
    accepted: list[tuple[float, float]] = []
    for i in order:
        p = (float(cols[i]), float(rows[i]))
        if all((p[0] - q[0]) ** 2 + (p[1] - q[1]) ** 2 >= min_distance ** 2 for q in accepted):
            accepted.append(p)
            if len(accepted) >= max_corners:
                break
    return np.array(accepted, dtype=float).reshape(-1, 2)
