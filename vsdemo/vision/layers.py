"""The image-processing chain as picture layers: one gray camera image in, one RGB picture and its numbers out.

Each layer is a step of the notes' chain (``vsdemo.vision.processing``, and
``vsdemo.vision.extraction`` for the measured blob) applied to the 8-bit gray
image of the camera, made into something a learner can look at:

=================  ============================================================================
``gray``           the image itself (gray levels 0 black .. 255 white) and its range
``histogram``      the histogram h(k) (log scale), its smoothed version, the two modes, the
                   valley threshold of the notes and Otsu's threshold (OpenCV) to compare
``binary``         the image binarised at the valley threshold (white: I > T)
``regions``        the connected dark regions (I <= T), one colour each, numbered, and their count
``moments``        the largest dark region not touching the border: area m00, centroid,
                   principal axes (the equivalent ellipse) and the orientation alpha
``sobel``          the Sobel gradient magnitude |grad I|
``direction``      the Sobel gradient direction atan2(g_y, g_x) as a hue, brightness |grad I|
``roberts``        the Roberts cross gradient magnitude
``zero_crossings`` the zero crossings of the Laplacian, above a jump threshold
``edges``          the edge map: |grad I| (Sobel) above a threshold
``corners``        Harris' corner response and the strongest corner points
=================  ============================================================================

``make_layer(image, key)`` returns a ``Layer``: the picture (RGB uint8, the
size of the image), a title, a caption in words, the short legend lines the
app prints on the picture, and ``values``: every number the caption or the
legend shows, by name, as the processing functions returned it. The app
draws nothing of its own on a layer but that legend.

The free choices a picture needs (the edge threshold, the zero-crossing jump,
the corner detector's settings) are the constants below, named in the
captions.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Mapping

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import processing as P
from .extraction import largest_dark_region

RGB = tuple[int, int, int]

#: the layers, in the order of the chain, with their titles
LAYERS: dict[str, str] = {
    "gray": "gray-level image",
    "histogram": "histogram and thresholds",
    "binary": "binary image (valley threshold)",
    "regions": "labelled regions",
    "moments": "region moments: centroid, axes, α",
    "sobel": "Sobel gradient magnitude",
    "direction": "Sobel gradient direction",
    "roberts": "Roberts gradient magnitude",
    "zero_crossings": "Laplacian zero crossings",
    "edges": "edge map (Sobel > threshold)",
    "corners": "Harris corners",
}
#: edge map threshold, as a fraction of the largest Sobel magnitude of the image
EDGE_FRACTION = 0.3
#: the image is smoothed by a Gaussian of this standard deviation (pixels) before its Laplacian (Marr-Hildreth)
ZERO_CROSSING_SMOOTH = 2.0
#: a zero crossing of the Laplacian counts when the jump across it exceeds this fraction of the largest |Laplacian|
ZERO_CROSSING_FRACTION = 0.1
#: corner detector: Harris' block size and k, then corner_points' settings
HARRIS_BLOCK, HARRIS_K = 5, 0.04
CORNER_MAX, CORNER_QUALITY, CORNER_DISTANCE = 50, 0.1, 10.0
#: regions labelled by number in the picture (the largest ones)
MAX_NUMBERED = 30

#: colours of the overlays (RGB)
RED: RGB = (230, 40, 40)
BLUE: RGB = (40, 110, 230)
ORANGE: RGB = (245, 140, 0)
GREEN: RGB = (40, 180, 70)
YELLOW: RGB = (250, 215, 0)
FONT = cv2.FONT_HERSHEY_SIMPLEX


@dataclass(frozen=True)
class Layer:
    """One picture of the chain: ``image`` (H, W, 3) RGB uint8, what it is, and the numbers it shows."""

    key: str
    title: str
    image: NDArray[np.uint8]
    caption: str
    legend: tuple[str, ...] = ()
    values: Mapping[str, float] = field(default_factory=dict)


def _gray(image: ArrayLike) -> NDArray[np.uint8]:
    a = np.asarray(image)
    if a.ndim != 2:
        raise ValueError(f"expected a 2D gray-level image, got shape {a.shape}")
    return a if a.dtype == np.uint8 else np.clip(np.rint(a), 0, 255).astype(np.uint8)


def _rgb(gray: NDArray[np.uint8]) -> NDArray[np.uint8]:
    return np.ascontiguousarray(np.repeat(gray[:, :, None], 3, axis=2))


def _dimmed(gray: NDArray[np.uint8], amount: float = 0.45) -> NDArray[np.uint8]:
    """The image, darker and flatter: a background for coloured marks."""
    return _rgb((40 + amount * gray.astype(np.float32)).astype(np.uint8))


def _scaled(values: NDArray[np.floating]) -> NDArray[np.uint8]:
    """Values >= 0 -> 0..255 by their maximum (a black image when all are 0)."""
    top = float(np.max(values)) if values.size else 0.0
    if top <= 0.0:
        return np.zeros(values.shape, np.uint8)
    return np.clip(np.rint(values * (255.0 / top)), 0, 255).astype(np.uint8)


def valley(gray: NDArray[np.uint8]) -> P.Valley:
    """The notes' valley threshold of the image (``processing.valley_threshold``)."""
    return P.valley_threshold(P.histogram(gray))


def otsu_threshold(gray: NDArray[np.uint8]) -> float:
    """Otsu's threshold, from OpenCV (``cv2.threshold`` with ``THRESH_OTSU``), to compare with the valley."""
    return float(cv2.threshold(gray, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)[0])


# --------------------------------------------------------------------------- the layers


def gray_layer(gray: NDArray[np.uint8]) -> Layer:
    low, high, mean = int(gray.min()), int(gray.max()), float(gray.mean())
    return Layer("gray", LAYERS["gray"], _rgb(gray),
                 f"The camera image: {gray.shape[1]} × {gray.shape[0]} pixels, one gray level each, "
                 f"0 (black) to 255 (white); here from {low} to {high}, mean {mean:.1f}.",
                 (f"{gray.shape[1]} x {gray.shape[0]} gray levels: min {low}, max {high}, mean {mean:.1f}",),
                 {"min": low, "max": high, "mean": mean})


def histogram_chart(hist: NDArray, smoothed: NDArray, marks: list[tuple[float, RGB, str]],
                    modes: tuple[int, ...], size: tuple[int, int] = (480, 640)) -> NDArray[np.uint8]:
    """A picture of a 256-bin histogram (log10(1 + h) bars), its smoothed curve and vertical marks. RGB uint8."""
    rows, cols = size
    chart = np.full((rows, cols, 3), 250, np.uint8)
    # room above for the marks' labels (and a heading the app may print), below for the axis and a legend
    left, right, top, bottom = 64, cols - 18, 118, rows - 100
    width, height = right - left, bottom - top
    scale_top = float(np.log10(1.0 + max(float(np.max(hist)), 1.0)))

    def x_of(level: float) -> int:
        return int(round(left + (level + 0.5) * width / 256.0))

    def y_of(count: NDArray | float) -> NDArray | float:
        return bottom - height * np.log10(1.0 + np.maximum(count, 0.0)) / scale_top

    bar = max(1, int(np.ceil(width / 256.0)))
    ys = y_of(np.asarray(hist, dtype=float))
    for k in range(256):
        if hist[k] > 0:
            x = x_of(k) - bar // 2
            cv2.rectangle(chart, (x, int(round(ys[k]))), (x + bar - 1, bottom), (120, 120, 130), -1)
    curve = np.column_stack([[x_of(k) for k in range(256)], y_of(np.asarray(smoothed, dtype=float))])
    cv2.polylines(chart, [np.round(curve).astype(np.int32).reshape(-1, 1, 2)], False, BLUE, 2, cv2.LINE_AA)
    cv2.line(chart, (left, bottom), (right, bottom), (40, 40, 40), 1)
    cv2.line(chart, (left, bottom), (left, top - 8), (40, 40, 40), 1)
    for level in (0, 64, 128, 192, 255):
        x = x_of(level)
        cv2.line(chart, (x, bottom), (x, bottom + 5), (40, 40, 40), 1)
        (w, _), _ = cv2.getTextSize(str(level), FONT, 0.65, 2)
        cv2.putText(chart, str(level), (x - w // 2, bottom + 26), FONT, 0.65, (40, 40, 40), 2, cv2.LINE_AA)
    cv2.putText(chart, "gray level k", (cols // 2 - 80, bottom + 54), FONT, 0.75, (40, 40, 40), 2, cv2.LINE_AA)
    for decade in range(int(scale_top) + 1):
        y = int(round(y_of(10.0 ** decade - 1.0)))
        cv2.line(chart, (left - 5, y), (left, y), (40, 40, 40), 1)
        label = "1" if decade == 0 else f"1e{decade}"
        cv2.putText(chart, label, (4, y + 6), FONT, 0.6, (40, 40, 40), 2, cv2.LINE_AA)
    for mode in modes:
        x = x_of(mode)
        y = int(round(float(y_of(float(smoothed[mode])))))
        cv2.drawMarker(chart, (x, y), GREEN, cv2.MARKER_TRIANGLE_DOWN, 16, 3, cv2.LINE_AA)
    # marks: vertical lines with a label at the top, staggered so that two close thresholds stay readable
    for i, (level, color, text) in enumerate(marks):
        x = x_of(level)
        cv2.line(chart, (x, top - 6), (x, bottom), color, 2, cv2.LINE_AA)
        (w, _), _ = cv2.getTextSize(text, FONT, 0.8, 2)
        tx = int(np.clip(x - w // 2, 4, cols - w - 4))
        cv2.putText(chart, text, (tx, 70 + 30 * i), FONT, 0.8, color, 2, cv2.LINE_AA)
    return chart


def histogram_layer(gray: NDArray[np.uint8]) -> Layer:
    hist = P.histogram(gray)
    v = P.valley_threshold(hist)
    otsu = otsu_threshold(gray)
    p = P.normalized_histogram(gray)
    marks = [(float(v.threshold), RED, f"valley T = {v.threshold}"), (otsu, ORANGE, f"Otsu {otsu:.0f}")]
    chart = histogram_chart(hist, v.smoothed, marks, v.modes if v.bimodal else (v.modes[0],), gray.shape)
    dark = float(p[:v.threshold + 1].sum())
    if v.bimodal:
        caption = (f"Gray-level histogram h(k) (bars, log scale) and its Gaussian smoothing (blue, σ = "
                   f"{v.sigma_levels:.2f} levels, widened until two modes remain). Modes at {v.modes[0]} and "
                   f"{v.modes[1]} (green); the valley between them gives the threshold T = {v.threshold} (red): "
                   f"{100 * dark:.1f} % of the pixels are dark (I ≤ T). Otsu's threshold (OpenCV) is "
                   f"{otsu:.0f} (orange).")
    else:
        caption = (f"Gray-level histogram h(k) (log scale): a single mode at {v.modes[0]}, no valley to "
                   f"threshold at; Otsu's threshold (OpenCV) is {otsu:.0f}.")
    legend = (f"modes {v.modes[0]}, {v.modes[1]}   valley T = {v.threshold}   Otsu = {otsu:.0f}",)
    return Layer("histogram", LAYERS["histogram"], chart, caption, legend,
                 {"threshold": v.threshold, "otsu": otsu, "mode_low": v.modes[0], "mode_high": v.modes[1],
                  "bimodal": float(v.bimodal), "sigma_levels": v.sigma_levels, "dark_fraction": dark})


def binary_layer(gray: NDArray[np.uint8]) -> Layer:
    v = valley(gray)
    binary = P.binarize(gray, v.threshold)
    white = float(binary.mean())
    return Layer("binary", LAYERS["binary"], _rgb((binary * 255).astype(np.uint8)),
                 f"Binarisation at the valley threshold T = {v.threshold}: white where I > T "
                 f"({100 * white:.1f} % of the pixels), black where I ≤ T (the dark objects).",
                 (f"T = {v.threshold}: white I > T, black I <= T",),
                 {"threshold": v.threshold, "white_fraction": white})


def region_colors(n: int) -> NDArray[np.uint8]:
    """(n, 3) RGB colours for labels 0 .. n-1: 0 (the background) dark gray, the others well apart in hue."""
    colors = np.zeros((max(n, 1), 3), np.uint8)
    colors[0] = (45, 45, 50)
    if n > 1:
        hues = (np.arange(1, n) * 0.618033988749895) % 1.0  # golden-ratio steps: neighbours differ
        hsv = np.stack([hues * 179, np.full(n - 1, 200), np.full(n - 1, 255)], axis=1).astype(np.uint8)
        colors[1:] = cv2.cvtColor(hsv[None], cv2.COLOR_HSV2RGB)[0]
    return colors


def _region_centres(labels: NDArray, n: int, areas: NDArray) -> NDArray[np.float64]:
    """(n, 2) centroid (column, row) of each label: m10 / m00 and m01 / m00 by counting."""
    rows, cols = np.indices(labels.shape)
    flat = labels.ravel()
    with np.errstate(invalid="ignore", divide="ignore"):
        u = np.bincount(flat, weights=cols.ravel(), minlength=n)[:n] / areas
        v = np.bincount(flat, weights=rows.ravel(), minlength=n)[:n] / areas
    return np.column_stack([u, v])


def _label_text(canvas: NDArray[np.uint8], text: str, centre: tuple[float, float], scale: float = 0.6,
                beside: float = 0.0) -> None:
    """White text outlined in black, centred on ``centre`` (or ``beside`` pixels to its upper right)."""
    (w, h), _ = cv2.getTextSize(text, FONT, scale, 2)
    x, y = int(round(centre[0] - w / 2)), int(round(centre[1] + h / 2))
    if beside:
        x, y = int(round(centre[0] + beside)), int(round(centre[1] - beside))
    cv2.putText(canvas, text, (x, y), FONT, scale, (0, 0, 0), 4, cv2.LINE_AA)
    cv2.putText(canvas, text, (x, y), FONT, scale, (255, 255, 255), 2, cv2.LINE_AA)


def regions_layer(gray: NDArray[np.uint8]) -> Layer:
    v = valley(gray)
    n, labels = P.label_regions(P.binarize(gray, v.threshold, dark=True), 8)
    areas = P.region_areas(labels, n)
    canvas = region_colors(n)[labels]
    centres = _region_centres(labels, n, areas)
    for k in sorted(range(1, n), key=lambda k: -areas[k])[:MAX_NUMBERED]:
        if areas[k] >= 12:
            small = areas[k] < 1500  # a dot: the number goes beside it, so that the region stays visible
            _label_text(canvas, str(k), tuple(centres[k]), 0.8, 0.6 * np.sqrt(areas[k]) + 4 if small else 0.0)
    count = n - 1
    sizes = sorted((int(a) for a in areas[1:]), reverse=True)
    shown = ", ".join(map(str, sizes[:6])) + (", ..." if len(sizes) > 6 else "")
    caption = (f"Region labelling (two passes, union-find, 8-connectivity) of the dark pixels I ≤ {v.threshold}: "
               f"{count} region{'s' if count != 1 else ''}, one colour and one number each (numbered in raster "
               f"order); areas m00 = {shown or 'none'} pixels.")
    return Layer("regions", LAYERS["regions"], np.ascontiguousarray(canvas), caption,
                 (f"{count} dark region{'s' if count != 1 else ''} (I <= {v.threshold}), 8-connected",),
                 {"threshold": v.threshold, "regions": count, "largest_area": float(sizes[0]) if sizes else 0.0})


def moments_layer(gray: NDArray[np.uint8]) -> Layer:
    v = valley(gray)
    mask = largest_dark_region(gray, threshold=v.threshold)
    canvas = _dimmed(gray, 0.6)
    if mask is None:
        return Layer("moments", LAYERS["moments"], canvas,
                     f"No dark region (I ≤ {v.threshold}) away from the image border: nothing to measure.",
                     ("no dark region away from the border",), {"threshold": v.threshold, "area": 0.0})
    M = P.region_moments(mask, 2)
    xg, yg = P.centroid(M)
    mu = P.central_moments(mask, 2)
    values, axes = P.principal_axes(P.inertia_tensor(mu))
    alpha = P.orientation(mu)
    area = float(M[0, 0])
    tint = np.array(RED, np.float32)
    region = mask.astype(bool)
    canvas[region] = (0.55 * canvas[region] + 0.45 * tint).astype(np.uint8)
    centre = np.array([xg, yg])
    # the equivalent ellipse: a uniform ellipse of semi-axis a has mu20 / m00 = a^2 / 4 along it
    for value, axis, color in zip(values, axes.T, (YELLOW, (80, 200, 255))):
        half = 2.0 * np.sqrt(max(float(value), 0.0) / area) * axis
        a, b = np.round(centre - half).astype(int), np.round(centre + half).astype(int)
        cv2.line(canvas, tuple(int(c) for c in a), tuple(int(c) for c in b), color, 3, cv2.LINE_AA)
    # alpha: from the X axis (to the right) to the major axis; y points down, so positive turns clockwise
    cv2.line(canvas, (int(round(xg)), int(round(yg))), (int(round(xg + 60)), int(round(yg))), (255, 255, 255), 1,
             cv2.LINE_AA)
    cv2.ellipse(canvas, (int(round(xg)), int(round(yg))), (40, 40), 0.0, 0.0, float(np.degrees(alpha)),
                (255, 255, 255), 2, cv2.LINE_AA)
    cv2.drawMarker(canvas, (int(round(xg)), int(round(yg))), (255, 255, 255), cv2.MARKER_CROSS, 18, 2, cv2.LINE_AA)
    deg = float(np.degrees(alpha))
    elongation = float(values[0] / values[1]) if values[1] > 0 else float("inf")
    caption = (f"The largest dark region away from the border (red): area m00 = {area:.0f} px, centroid "
               f"(x̄, ȳ) = (m10/m00, m01/m00) = ({xg:.2f}, {yg:.2f}) px; central moments μ20 = {mu[2, 0]:.0f}, "
               f"μ11 = {mu[1, 1]:.0f}, μ02 = {mu[0, 2]:.0f}; principal axes of the inertia tensor (yellow: "
               f"largest moment, blue: smallest, drawn as the equivalent ellipse's axes); orientation "
               f"α = ½ atan2(2μ11, μ20 − μ02) = {deg:.1f}° (from the X axis, clockwise on screen as y points down)"
               + (" — nearly undefined: the region is almost round" if elongation < 1.05 else "") + ".")
    legend = (f"area {area:.0f} px   centroid ({xg:.1f}, {yg:.1f})   alpha = {deg:.1f} deg",)
    return Layer("moments", LAYERS["moments"], canvas, caption, legend,
                 {"threshold": v.threshold, "area": area, "xg": xg, "yg": yg, "alpha": alpha, "alpha_deg": deg,
                  "mu20": float(mu[2, 0]), "mu11": float(mu[1, 1]), "mu02": float(mu[0, 2]),
                  "lambda1": float(values[0]), "lambda2": float(values[1])})


def sobel_layer(gray: NDArray[np.uint8]) -> Layer:
    magnitude = P.gradient_magnitude(*P.sobel(gray))
    top = float(magnitude.max())
    return Layer("sobel", LAYERS["sobel"], _rgb(_scaled(magnitude)),
                 f"Sobel gradient magnitude |∇I| = √(gx² + gy²), kernels [[-1 0 1], [-2 0 2], [-1 0 1]] and "
                 f"its transpose; white = the largest, {top:.0f} gray levels per pixel (×4: Sobel's weights).",
                 (f"|grad I| (Sobel), white = {top:.0f}",), {"max": top})


def direction_layer(gray: NDArray[np.uint8]) -> Layer:
    gx, gy = P.sobel(gray)
    magnitude = P.gradient_magnitude(gx, gy)
    direction = P.gradient_direction(gx, gy)
    hue = ((np.degrees(direction) % 360.0) / 2.0).astype(np.uint8)  # OpenCV hue: 0..179
    hsv = np.stack([hue, np.full(hue.shape, 255, np.uint8), _scaled(magnitude)], axis=2)
    canvas = cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB)
    # a colour wheel as the key, bottom right
    h, w = gray.shape
    centre, radius = (w - 50, h - 50), 34
    for angle in range(0, 360, 3):
        color = cv2.cvtColor(np.array([[[angle // 2, 255, 255]]], np.uint8), cv2.COLOR_HSV2RGB)[0, 0]
        cv2.ellipse(canvas, centre, (radius, radius), 0.0, angle, angle + 4, tuple(int(c) for c in color), 10)
    _label_text(canvas, "gx", (centre[0] + radius + 2, centre[1] - 16), 0.45)
    _label_text(canvas, "gy", (centre[0], centre[1] + radius + 4), 0.45)
    return Layer("direction", LAYERS["direction"], np.ascontiguousarray(canvas),
                 "Sobel gradient direction atan2(gy, gx), the direction of the fastest increase of the gray level, "
                 "as a colour (the wheel: red towards +x, to the right; y points down); brightness = |∇I|.",
                 ("hue = direction of grad I, brightness = |grad I|",), {"max": float(magnitude.max())})


def roberts_layer(gray: NDArray[np.uint8]) -> Layer:
    magnitude = P.gradient_magnitude(*P.roberts(gray))
    top = float(magnitude.max())
    return Layer("roberts", LAYERS["roberts"], _rgb(_scaled(magnitude)),
                 f"Roberts cross gradient magnitude √(g1² + g2²), g1 = I(x, y) − I(x+1, y+1), g2 = I(x+1, y) − "
                 f"I(x, y+1): diagonal differences of a 2×2 cell; white = {top:.0f}. Thinner and noisier than Sobel.",
                 (f"|grad I| (Roberts), white = {top:.0f}",), {"max": top})


def zero_crossings_layer(gray: NDArray[np.uint8]) -> Layer:
    smooth = cv2.GaussianBlur(gray.astype(np.float64), (0, 0), ZERO_CROSSING_SMOOTH,
                              borderType=cv2.BORDER_REFLECT_101)
    lap = P.laplacian(smooth)
    jump = ZERO_CROSSING_FRACTION * float(np.abs(lap).max())
    crossings = P.zero_crossings(lap, jump)
    canvas = _dimmed(gray)
    canvas[crossings.astype(bool)] = RED
    count = int(crossings.sum())
    return Layer("zero_crossings", LAYERS["zero_crossings"], canvas,
                 f"Zero crossings (red) of the Laplacian ∇²I = I(x+1,y) + I(x−1,y) + I(x,y+1) + I(x,y−1) − 4 I(x,y) "
                 f"of the image smoothed by a Gaussian of σ = {ZERO_CROSSING_SMOOTH:g} px (the Laplacian alone is "
                 f"very sensitive to noise), where it changes sign between neighbours by more than {jump:.1f} "
                 f"({ZERO_CROSSING_FRACTION:g} of its largest value): {count} pixels.",
                 (f"zero crossings of Laplacian (Gaussian {ZERO_CROSSING_SMOOTH:g} px), jump > {jump:.1f}: {count} px",),
                 {"smooth_sigma": ZERO_CROSSING_SMOOTH, "min_jump": jump, "pixels": count})


def edges_layer(gray: NDArray[np.uint8]) -> Layer:
    magnitude = P.gradient_magnitude(*P.sobel(gray))
    threshold = EDGE_FRACTION * float(magnitude.max())
    edges = P.edge_map(magnitude, threshold)
    count = int(edges.sum())
    return Layer("edges", LAYERS["edges"], _rgb((edges * 255).astype(np.uint8)),
                 f"Edge map: white where the Sobel magnitude |∇I| exceeds {threshold:.0f} ({EDGE_FRACTION:g} of its "
                 f"largest value): {count} edge pixels.",
                 (f"|grad I| > {threshold:.0f}: {count} edge pixels",), {"threshold": threshold, "pixels": count})


def corners_layer(gray: NDArray[np.uint8]) -> Layer:
    response = P.harris_response(gray, HARRIS_BLOCK, HARRIS_K)
    corners = P.corner_points(response, CORNER_MAX, CORNER_QUALITY, CORNER_DISTANCE)
    canvas = _dimmed(gray, 0.55)
    strong = np.clip(response / max(float(response.max()), 1e-300), 0.0, 1.0) ** 0.5
    canvas[..., 0] = np.maximum(canvas[..., 0], (255 * strong).astype(np.uint8))  # the response, in red
    for u, v in corners:
        cv2.circle(canvas, (int(round(u)), int(round(v))), 7, YELLOW, 2, cv2.LINE_AA)
    count = len(corners)
    return Layer("corners", LAYERS["corners"], canvas,
                 f"Harris corner response R = det M − {HARRIS_K:g} (trace M)² of the structure tensor M (red), and "
                 f"the {count} strongest corners (yellow): local maxima above {CORNER_QUALITY:g} of the best, at "
                 f"least {CORNER_DISTANCE:g} px apart.",
                 (f"{count} corner{'s' if count != 1 else ''} (Harris, k = {HARRIS_K:g})",),
                 {"corners": count, "max_response": float(response.max())})


MAKERS: dict[str, Callable[[NDArray[np.uint8]], Layer]] = {
    "gray": gray_layer, "histogram": histogram_layer, "binary": binary_layer, "regions": regions_layer,
    "moments": moments_layer, "sobel": sobel_layer, "direction": direction_layer, "roberts": roberts_layer,
    "zero_crossings": zero_crossings_layer, "edges": edges_layer, "corners": corners_layer,
}


def make_layer(image: ArrayLike, key: str) -> Layer:
    """The layer ``key`` (one of ``LAYERS``) of an 8-bit gray image."""
    if key not in MAKERS:
        raise ValueError(f"unknown layer {key!r}; expected one of {', '.join(LAYERS)}")
    return MAKERS[key](_gray(image))
