"""The camera image, drawn with OpenCV from pixel coordinates the core computed.

Three pictures come from here:

- ``camera_view``: what the virtual camera sees (the target: plate, body,
  outline, lines, and its points), shown on a camera's frustum in the 3D view;
  either drawn schematically from the outline, or the rendered camera image
  (``vsdemo.views.rendered_image``) with a ring around each feature point;
- ``image_view``: the same picture annotated for the lesson, shown in the
  panel: image border, desired features as crosses, each feature's image
  trajectory, current features as filled dots, a marker at the border for a
  feature outside the image, the iteration / time / error readout, pixel axes
  (ticks every 100 px), and the
  legend (two colours when two runs are compared);
- ``stereo_view``: the two images of a stereo rig side by side, each with its
  point, desired cross and trajectory, and the epipolar line of the other
  image's point (from the true rig, solid; from the nominal rig, dashed);
- ``layer_view``: a layer of the image-processing chain
  (``vsdemo.vision.layers``) scaled to the panel, with its legend and the
  iteration printed on it.

A rendered image arrives as the camera's gray levels (H, W) uint8; it is
scaled to the canvas here and drawn under the same marks as the schematic one
(current points as rings, so that the rendered dots stay visible).

Nothing is projected here: every coordinate arrives in pixels of the camera
image, from ``vsdemo.views`` (outlines, overlays, tracked points); this
module only scales them to the canvas and draws.
"""

from __future__ import annotations

import html
from dataclasses import dataclass, field
from typing import Union

import cv2
import numpy as np

from ..views import ImageOutline, Overlay
from . import palette

#: width of the panel image in pixels (the camera image is scaled to it)
VIEW_WIDTH = 480
#: width of the texture on the 3D frustum
FRUSTUM_WIDTH = 320
#: coordinates farther than this outside the canvas are clamped before drawing (keeps OpenCV's ints sane)
FAR = 20_000.0

FONT = cv2.FONT_HERSHEY_SIMPLEX
#: dash length of desired features, canvas pixels
DASH = 7.0


@dataclass(frozen=True)
class Trace:
    """One run's image data up to the frame shown.

    ``points`` (n, N, 2) pixels of the N target points at frames 0..k (n = k+1),
    ``in_front`` (N,) whether each point is in front of the camera at frame k.
    ``color`` is None for per-point colours (a single run), or one colour for all
    points of this run (a comparison).
    """

    label: str
    points: np.ndarray
    in_front: np.ndarray
    color: palette.RGB | None = None


@dataclass(frozen=True)
class ViewFrame:
    """Everything the panel image shows at one instant.

    ``outline`` is the target as the first run's camera sees it
    (``vsdemo.views.image_outline``); ``desired`` the desired pixels of the
    tracked points; ``overlays`` each run's current feature overlay (with the
    run colour in a comparison), ``desired_overlay`` the desired one (dashed).
    """

    width: int  # camera image size, pixels
    height: int
    traces: tuple[Trace, ...]
    desired: np.ndarray  # (N, 2) pixels
    outline: ImageOutline | None = None
    readout: tuple[str, ...] = ()
    legend: tuple[tuple[str, palette.RGB], ...] = field(default_factory=tuple)
    overlays: tuple[tuple[Overlay, palette.RGB | None], ...] = ()
    desired_overlay: Overlay | None = None
    #: whether the tracked points are the target's own feature points (dots, crosses) or centres (small marks)
    point_target: bool = True
    fill: palette.RGB = palette.PLATE
    #: the rendered camera image (H, W) gray uint8 under the marks, or None for the schematic outline
    background: np.ndarray | None = None
    #: extra image lines (two-view lessons): ((2, 2) pixel segment or None, colour, dashed)
    lines: tuple[tuple[np.ndarray | None, palette.RGB, bool], ...] = ()
    #: labelled marks (an epipole): ((2,) pixels, label, colour)
    marks: tuple[tuple[np.ndarray, str, palette.RGB], ...] = ()
    #: planned image tracks (a planned reference s*(t)): ((n, N, 2) pixels of the N tracked points over the
    #: whole plan, colour or None for the point colours), drawn dashed
    planned: tuple[tuple[np.ndarray, palette.RGB | None], ...] = ()


_BACKGROUNDS: dict[tuple[int, int], np.ndarray] = {}


def _canvas(width: int, height: int, out_width: int) -> tuple[np.ndarray, float]:
    """A fresh canvas (a copy of a cached background: filling with a colour tuple costs a millisecond)."""
    scale = out_width / width
    shape = (int(round(height * scale)), out_width)
    background = _BACKGROUNDS.get(shape)
    if background is None:
        background = np.empty((*shape, 3), np.uint8)
        background[:] = palette.IMAGE_BACKGROUND
        _BACKGROUNDS[shape] = background
    return background.copy(), scale


def _image_canvas(image: np.ndarray, out_width: int) -> tuple[np.ndarray, float]:
    """A rendered gray (or RGB) camera image scaled to ``out_width`` pixels wide, as an RGB canvas."""
    height, width = image.shape[:2]
    scale = out_width / width
    size = (out_width, int(round(height * scale)))
    scaled = cv2.resize(image, size, interpolation=cv2.INTER_AREA) if size != (width, height) else image
    canvas = cv2.cvtColor(scaled, cv2.COLOR_GRAY2RGB) if scaled.ndim == 2 else np.ascontiguousarray(scaled)
    return canvas, scale


def _px(points: np.ndarray, scale: float) -> np.ndarray:
    """Pixels of the camera image -> integer canvas coordinates (non-finite rows dropped by the caller)."""
    return np.round(np.clip(points * scale, -FAR, FAR)).astype(np.int32)


class RasterPainter:
    """Draws on an RGB uint8 canvas with OpenCV, anti-aliased: the pictures as JPEG or PNG."""

    def __init__(self, canvas: np.ndarray):
        self.canvas = canvas
        self.height, self.width = canvas.shape[:2]

    def polylines(self, paths: list[np.ndarray], closed: bool, color: palette.RGB, thickness: int) -> None:
        cv2.polylines(self.canvas, [path.reshape(-1, 1, 2) for path in paths], closed, color, thickness, cv2.LINE_AA)

    def line(self, p0: tuple[int, int], p1: tuple[int, int], color: palette.RGB, thickness: int,
             smooth: bool = True) -> None:
        cv2.line(self.canvas, p0, p1, color, thickness, cv2.LINE_AA if smooth else cv2.LINE_8)

    def fill_polygon(self, points: np.ndarray, color: palette.RGB) -> None:
        cv2.fillPoly(self.canvas, [points.reshape(-1, 1, 2)], color, lineType=cv2.LINE_AA)

    def circle(self, centre: tuple[int, int], radius: int, color: palette.RGB, thickness: int) -> None:
        """A ring ``thickness`` wide, or a disc (thickness -1)."""
        cv2.circle(self.canvas, centre, radius, color, thickness, cv2.LINE_AA)

    def rectangle(self, p0: tuple[int, int], p1: tuple[int, int], color: palette.RGB, thickness: int) -> None:
        cv2.rectangle(self.canvas, p0, p1, color, thickness)

    def text(self, text: str, origin: tuple[int, int], scale: float, color: palette.RGB) -> None:
        """Text on a dark box (the canvas darkened to a quarter under it), in the letters OpenCV has."""
        text = ascii_text(text)
        (w, h), base = cv2.getTextSize(text, FONT, scale, 1)
        x, y = origin
        box = self.canvas[max(y - h - 5, 0):y + base + 3, max(x - 4, 0):x + w + 4]
        np.right_shift(box, 2, out=box)
        cv2.putText(self.canvas, text, origin, FONT, scale, color, 1, cv2.LINE_AA)


def _rgb(color: palette.RGB) -> str:
    return "#%02x%02x%02x" % tuple(int(c) for c in color[:3])


class SvgPainter:
    """The same drawing as SVG elements (``svg()``): the overlay primitives the browser draws itself, which a
    schematic picture sends in fewer bytes than its JPEG while its trajectories are short."""

    def __init__(self, width: int, height: int, background: palette.RGB):
        self.width, self.height = width, height
        self._parts = [f'<rect width="{width}" height="{height}" fill="{_rgb(background)}"/>']

    @staticmethod
    def _points(path: np.ndarray) -> str:
        return " ".join(f"{x},{y}" for x, y in path.tolist())

    def polylines(self, paths: list[np.ndarray], closed: bool, color: palette.RGB, thickness: int) -> None:
        tag = "polygon" if closed else "polyline"
        for path in paths:
            self._parts.append(f'<{tag} points="{self._points(path)}" fill="none" stroke="{_rgb(color)}" '
                               f'stroke-width="{thickness}"/>')

    def line(self, p0: tuple[int, int], p1: tuple[int, int], color: palette.RGB, thickness: int,
             smooth: bool = True) -> None:
        self._parts.append(f'<line x1="{p0[0]}" y1="{p0[1]}" x2="{p1[0]}" y2="{p1[1]}" stroke="{_rgb(color)}" '
                           f'stroke-width="{thickness}"/>')

    def fill_polygon(self, points: np.ndarray, color: palette.RGB) -> None:
        self._parts.append(f'<polygon points="{self._points(points)}" fill="{_rgb(color)}"/>')

    def circle(self, centre: tuple[int, int], radius: int, color: palette.RGB, thickness: int) -> None:
        paint = f'fill="{_rgb(color)}"' if thickness < 0 else \
            f'fill="none" stroke="{_rgb(color)}" stroke-width="{thickness}"'
        self._parts.append(f'<circle cx="{centre[0]}" cy="{centre[1]}" r="{radius}" {paint}/>')

    def rectangle(self, p0: tuple[int, int], p1: tuple[int, int], color: palette.RGB, thickness: int) -> None:
        self._parts.append(f'<rect x="{p0[0]}" y="{p0[1]}" width="{p1[0] - p0[0]}" height="{p1[1] - p0[1]}" '
                           f'fill="none" stroke="{_rgb(color)}" stroke-width="{thickness}"/>')

    def text(self, text: str, origin: tuple[int, int], scale: float, color: palette.RGB) -> None:
        (w, h), base = cv2.getTextSize(ascii_text(text), FONT, scale, 1)  # the box OpenCV's text would take
        x, y = origin
        self._parts.append(f'<rect x="{x - 4}" y="{y - h - 5}" width="{w + 8}" height="{h + base + 8}" '
                           f'fill="#000" fill-opacity="0.75"/>'
                           f'<text x="{x}" y="{y}" font-size="{round(30 * scale, 1)}" fill="{_rgb(color)}">'
                           f'{html.escape(text)}</text>')

    def svg(self) -> str:
        return (f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {self.width} {self.height}" '
                f'width="100%" font-family="Helvetica, Arial, sans-serif" stroke-linecap="round" '
                f'stroke-linejoin="round">' + "".join(self._parts) + "</svg>")


Painter = Union[RasterPainter, SvgPainter]


def _polyline(p: Painter, points: np.ndarray, scale: float, color: palette.RGB, thickness: int,
              closed: bool = False, dashed: bool = False) -> None:
    points = np.asarray(points, dtype=float)
    if len(points) < 2 or not np.all(np.isfinite(points)):
        return
    if not dashed:
        p.polylines([_px(points, scale)], closed, color, thickness)
        return
    if closed:
        points = np.vstack([points, points[:1]])
    # dashes of DASH canvas pixels along the polyline, all drawn by one call
    scaled = np.clip(points * scale, -FAR, FAR)
    s_along = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(scaled, axis=0), axis=1))])
    total = float(s_along[-1])
    if total <= 0:
        return
    starts = np.arange(0.0, total, 2 * DASH)
    ts = np.minimum(starts[:, None] + np.linspace(0.0, DASH, 3)[None, :], total).reshape(-1)
    pieces = np.column_stack([np.interp(ts, s_along, scaled[:, 0]), np.interp(ts, s_along, scaled[:, 1])])
    pieces = np.round(pieces).astype(np.int32).reshape(len(starts), 3, 2)
    p.polylines(list(pieces), False, color, thickness)


def _draw_outline(p: Painter, outline: ImageOutline | None, scale: float, lines: bool = True,
                  fill: palette.RGB = palette.PLATE) -> None:
    """The target as the camera sees it: filled plate or body, outlines, line pieces (point colours)."""
    if outline is None:
        return
    if outline.plate is not None and np.all(np.isfinite(outline.plate)):
        p.fill_polygon(_px(outline.plate, scale), fill)
    for points in outline.outlines:
        _polyline(p, points, scale, (150, 150, 140), 1, closed=True)
    if lines:
        for segment in outline.lines:
            _polyline(p, segment, scale, (120, 120, 120), 1)
    for i, segment in enumerate(outline.segments):
        _polyline(p, segment, scale, palette.point_color(i), max(2, int(round(6 * scale))))


def _inside(point: np.ndarray, width: int, height: int) -> bool:
    return bool(0.0 <= point[0] <= width and 0.0 <= point[1] <= height)


def camera_view(width: int, height: int, outline: ImageOutline | None, points: np.ndarray, in_front: np.ndarray,
                out_width: int = FRUSTUM_WIDTH, point_target: bool = True,
                fill: palette.RGB = palette.PLATE, background: np.ndarray | None = None) -> np.ndarray:
    """The virtual camera image: the target and its feature points, as the camera sees them. RGB uint8.

    With ``background`` (the rendered gray image, ``height`` x ``width``) the picture is that image with a
    ring in point colour around each feature point; without, the schematic plate with filled dots.
    """
    if background is not None:
        canvas, scale = _image_canvas(background, out_width)
    else:
        canvas, scale = _canvas(width, height, out_width)
        _draw_outline(RasterPainter(canvas), outline, scale, lines=False, fill=fill)
    if point_target:
        radius = max(3, int(round(9 * scale)))
        for i, (point, front) in enumerate(zip(points, in_front)):
            if front and np.all(np.isfinite(point)):
                if background is None:
                    cv2.circle(canvas, tuple(_px(point, scale)), radius, palette.point_color(i), -1, cv2.LINE_AA)
                else:
                    cv2.circle(canvas, tuple(_px(point, scale)), radius + 3, palette.point_color(i), 2, cv2.LINE_AA)
    return canvas


def _cross(p: Painter, centre: tuple[int, int], size: int, color: palette.RGB, thickness: int) -> None:
    x, y = centre
    p.line((x - size, y - size), (x + size, y + size), color, thickness)
    p.line((x - size, y + size), (x + size, y - size), color, thickness)


def _outside_marker(p: Painter, point: np.ndarray, color: palette.RGB) -> None:
    """A triangle at the image border pointing towards a feature outside the image."""
    h, w = p.height, p.width
    margin = 16
    centre = np.array([w / 2.0, h / 2.0])
    direction = point - centre
    if not np.all(np.isfinite(direction)) or not np.any(direction):
        return
    # walk from the centre towards the point until the inset border
    limits = np.array([w / 2.0 - margin, h / 2.0 - margin])
    t = float(np.min(limits / np.maximum(np.abs(direction), 1e-9)))
    tip = centre + direction * t
    unit = direction / np.linalg.norm(direction)
    normal = np.array([-unit[1], unit[0]])
    base = tip - 18 * unit
    triangle = np.round(np.array([tip + 4 * unit, base + 9 * normal, base - 9 * normal])).astype(np.int32)
    p.fill_polygon(triangle, color)
    p.polylines([triangle], True, (255, 255, 255), 1)


#: what OpenCV's Hershey fonts cannot draw (they print "?"), in the letters they have
ASCII = str.maketrans({"α": "alpha", "β": "beta", "θ": "theta", "λ": "lambda", "ω": "omega", "ρ": "rho",
                       "σ": "sigma", "μ": "mu", "Δ": "delta ", "‖": "||", "²": "^2", "³": "^3", "°": " deg",
                       "·": "*", "−": "-", "–": "-", "—": "-", "≈": "~", "×": "x"})


def ascii_text(text: str) -> str:
    """``text`` as OpenCV can draw it: Greek letters spelled out, other signs in ASCII, anything else "?".

    >>> ascii_text("α = 12.5°, ‖e‖ = 0.1")
    'alpha = 12.5 deg, ||e|| = 0.1'
    """
    return text.translate(ASCII).encode("ascii", "replace").decode("ascii")


#: the camera image's pixel axes: a tick every this many image pixels (twice as many past 1000 pixels)
PIXEL_TICK = 100


def _pixel_axes(p: Painter, width: int, height: int, scale: float, h: int | None = None) -> None:
    """Ticks every ``PIXEL_TICK`` image pixels on the four borders of the image (``h`` canvas pixels high: the
    canvas's height by default), labelled in px along the top (u, right of the readout) and the right border
    (v, between the readout and the legend)."""
    h = p.height if h is None else h
    w = p.width
    step = PIXEL_TICK * (2 if max(width, height) > 1000 else 1)
    labelled = []
    for u in range(step, int(width), step):
        x = int(round(u * scale))
        p.line((x, 0), (x, 6), palette.IMAGE_BORDER, 1, smooth=False)
        p.line((x, h - 7), (x, h - 1), palette.IMAGE_BORDER, 1, smooth=False)
        if 0.55 * w < x < w - 60:
            labelled.append((u, x))
    for i, (u, x) in enumerate(labelled):
        _text(p, f"{u} px" if i == len(labelled) - 1 else f"{u}", (x - 10, 20), 0.38)
    for v in range(step, int(height), step):
        y = int(round(v * scale))
        p.line((0, y), (6, y), palette.IMAGE_BORDER, 1, smooth=False)
        p.line((w - 7, y), (w - 1, y), palette.IMAGE_BORDER, 1, smooth=False)
        if 0.15 * h < y < 0.85 * h:
            _text(p, f"{v}", (w - 36, y + 4), 0.38)


def _text(p: Painter, text: str, origin: tuple[int, int], scale: float = 0.5,
          color: tuple[int, int, int] = (255, 255, 255)) -> None:
    """Text on a dark box, readable on the plate and on the background alike (OpenCV's letters spell Greek
    out, ``ascii_text``; the SVG keeps it)."""
    p.text(text, origin, scale, color)


def _draw_overlay(p: Painter, overlay: Overlay, scale: float, color: palette.RGB | None,
                  dashed: bool) -> None:
    """A feature vector's picture: primitive i in point colour i (or the run's colour), desired ones dashed."""
    def pick(i: int) -> palette.RGB:
        return color or palette.point_color(i)

    width = 2
    for i, segment in enumerate(overlay.lines):
        _polyline(p, segment, scale, pick(i), width, dashed=dashed)
    for i, curve in enumerate(overlay.curves):
        _polyline(p, curve, scale, pick(i), width, closed=True, dashed=dashed)
    for i, segment in enumerate(overlay.segments):
        _polyline(p, segment, scale, pick(i), width + (0 if dashed else 1), dashed=dashed)
    for i, axis in enumerate(overlay.axes):
        _polyline(p, axis, scale, pick(i), width, dashed=dashed)
    if overlay.axes.size:  # the centre of gravity of a region: a ring
        for i, centre in enumerate(overlay.centres):
            if np.all(np.isfinite(centre)):
                p.circle(tuple(_px(centre, scale)), 6, pick(i), 2)


#: the height of a line of the legend, and the legend strip's margin (canvas pixels)
LEGEND_LINE, LEGEND_MARGIN = 19, 10


def legend_lines(frame: ViewFrame) -> tuple[tuple[str, palette.RGB], ...]:
    """The picture's legend: the key to its marks, or a line per compared run; with the features' line first
    when drawn."""
    key = "o current   x desired   - image trajectory" if frame.point_target else \
        "o centre now   x at the goal   - its image trajectory"
    if frame.planned:
        key = "o current   x desired s*(t)   - trajectory   - - planned (to its end o)"
    legend = frame.legend or ((key, (255, 255, 255)),)
    if any(not o.empty for o, _ in frame.overlays):
        legend = (("features: solid = current, dashed = desired", (255, 255, 255)),) + legend
    return legend


def legend_strip(frame: ViewFrame) -> int:
    """The height of the strip below the image that holds the legend of compared runs (0 for one run: its one
    line of key sits in the image's bottom-left corner). The runs' lines sat over the image's bottom-left,
    on the points that passed there."""
    return LEGEND_LINE * len(legend_lines(frame)) + LEGEND_MARGIN if len(frame.traces) > 1 else 0


def image_view(frame: ViewFrame, out_width: int = VIEW_WIDTH) -> np.ndarray:
    """The annotated camera image of the panel, with the compared runs' legend in a strip below it. RGB uint8,
    ``out_width`` pixels wide."""
    if frame.background is not None:
        canvas, scale = _image_canvas(frame.background, out_width)
    else:
        canvas, scale = _canvas(frame.width, frame.height, out_width)
    strip = legend_strip(frame)
    if strip:
        below = np.empty((strip, canvas.shape[1], 3), np.uint8)
        below[:] = palette.IMAGE_BACKGROUND
        canvas = np.vstack([canvas, below])
    _draw_view(RasterPainter(canvas), frame, scale)
    return canvas


def image_view_svg(frame: ViewFrame, out_width: int = VIEW_WIDTH) -> str:
    """The same annotated picture as an SVG document (``out_width`` user units wide), for a schematic frame
    (one with a rendered ``background`` is a photograph: JPEG only)."""
    if frame.background is not None:
        raise ValueError("image_view_svg: a frame with a rendered background is drawn as JPEG")
    scale = out_width / frame.width
    painter = SvgPainter(out_width, int(round(frame.height * scale)) + legend_strip(frame), palette.IMAGE_BACKGROUND)
    _draw_view(painter, frame, scale)
    return painter.svg()


def _draw_view(p: Painter, frame: ViewFrame, scale: float) -> None:
    rendered = frame.background is not None
    strip = legend_strip(frame)
    h, w = p.height - strip, p.width  # the image; the legend strip below it
    if not rendered:
        _draw_outline(p, frame.outline, scale, fill=frame.fill)
    comparing = len(frame.traces) > 1
    if frame.desired_overlay is not None:
        _draw_overlay(p, frame.desired_overlay, scale, None, dashed=True)
    for overlay, color in frame.overlays:
        _draw_overlay(p, overlay, scale, color, dashed=False)

    for segment, color, dashed in frame.lines:
        if segment is not None:
            _polyline(p, segment, scale, color, 1, dashed=dashed)
    for point, label, color in frame.marks:
        _mark(p, point, scale, label, color)

    for track, color in frame.planned:
        for i in range(track.shape[1]):
            path = track[:, i]
            path = path[np.all(np.isfinite(path), axis=1)]
            _polyline(p, path, scale, color or palette.point_color(i), 1, dashed=True)
            if len(path):  # where the plan ends: the goal's point
                p.circle(tuple(_px(path[-1], scale)), 4, color or palette.point_color(i), 1)

    for i, point in enumerate(frame.desired):
        if np.all(np.isfinite(point)):
            _cross(p, tuple(_px(point, scale)), 8 if frame.point_target else 6, palette.point_color(i), 2)

    for trace in frame.traces:
        for i in range(trace.points.shape[1]):
            color = trace.color or palette.point_color(i)
            path = trace.points[:, i]
            path = path[np.all(np.isfinite(path), axis=1)]
            if len(path) > 1:
                p.polylines([_px(path, scale)], False, color, 2)

    for trace in frame.traces:
        current = trace.points[-1]
        for i, (point, front) in enumerate(zip(current, trace.in_front)):
            if not front or not np.all(np.isfinite(point)):
                continue
            color = palette.point_color(i)
            if _inside(point, frame.width, frame.height):
                centre = tuple(_px(point, scale))
                size = 7 if frame.point_target else 4
                ring = trace.color if comparing and trace.color else (255, 255, 255)
                if rendered and frame.point_target:  # a ring: the rendered dot stays visible inside
                    p.circle(centre, size + 5, ring, 1)
                    p.circle(centre, size + 3, color, 2)
                else:
                    p.circle(centre, size, color, -1)
                    p.circle(centre, size + 1, ring, 2)
            else:
                _outside_marker(p, point * scale, trace.color or color)

    p.rectangle((1, 1), (w - 2, h - 2), palette.IMAGE_BORDER, 2)
    _pixel_axes(p, frame.width, frame.height, scale, h)

    y = 22
    for line in frame.readout:
        _text(p, line, (8, y))
        y += 20
    legend = legend_lines(frame)
    y = (h + LEGEND_LINE + 4) if strip else h - LEGEND_MARGIN - LEGEND_LINE * (len(legend) - 1)
    for text, color in legend:
        if comparing and text.startswith("features:"):
            _text(p, text, (10, y), 0.45)
        elif comparing:
            p.line((10, y - 5), (34, y - 5), color, 3)
            _text(p, text, (40, y), 0.45)
        else:
            _text(p, text, (10, y), 0.45)
        y += LEGEND_LINE
    behind = [i + 1 for t in frame.traces for i, f in enumerate(t.in_front) if not f]
    if behind:
        _text(p, "target point(s) behind the camera: " + ", ".join(map(str, sorted(set(behind)))),
              (8, h // 2), 0.5, (255, 120, 120))


def _mark(p: Painter, point: np.ndarray, scale: float, label: str, color: palette.RGB) -> None:
    """A labelled diamond (an epipole), or a border arrow with the label when the point is off the canvas."""
    h, w = p.height, p.width
    if not np.all(np.isfinite(point)):
        return
    x, y = (float(c) for c in np.clip(np.asarray(point, dtype=float) * scale, -FAR, FAR))
    if 0 <= x <= w and 0 <= y <= h:
        diamond = np.array([[x, y - 7], [x + 7, y], [x, y + 7], [x - 7, y]])
        p.polylines([np.round(diamond).astype(np.int32)], True, color, 2)
        _text(p, label, (int(min(x + 10, w - 90)), int(max(y - 8, 14))), 0.42, color)
    else:
        _outside_marker(p, np.array([x, y]), color)


@dataclass(frozen=True)
class StereoTrace:
    """One stereo run at one frame (``vsdemo.views.StereoFrame``), its label and its colour (None: point colour)."""

    label: str
    frame: object  # vsdemo.views.StereoFrame
    color: palette.RGB | None = None


def stereo_view(width: int, height: int, traces: tuple[StereoTrace, ...], readout: tuple[str, ...] = (),
                out_width: int = VIEW_WIDTH) -> np.ndarray:
    """The left and right images side by side, with a text strip below. RGB uint8, ``out_width`` wide.

    In each image: the desired point (cross), the image trajectory, the current point, and the epipolar
    line of the other image's current point: solid from the true rig (it passes through the point), dashed
    from the nominal rig the laws believe in. The lines are the first run's.
    """
    half = out_width // 2
    strip = 41 + 19 * max(len(readout), 1) + (19 * len(traces) if len(traces) > 1 else 0)
    images = []
    for side in ("left", "right"):
        canvas, scale = _canvas(width, height, half)
        p = RasterPainter(canvas)
        first = traces[0].frame if traces else None
        if first is not None:
            true_line = getattr(first, f"true_line_in_{side}")
            nominal_line = getattr(first, f"nominal_line_in_{side}")
            if nominal_line is not None:
                _polyline(p, nominal_line, scale, (170, 170, 170), 1, dashed=True)
            if true_line is not None:
                _polyline(p, true_line, scale, (255, 220, 90), 1)
            desired_line = first.desired_line_in_right if side == "right" else None
            if desired_line is not None:  # where the true rig can put the right point when the left one is at s*
                _polyline(p, desired_line, scale, palette.point_color(0), 1)
            desired = getattr(first, f"{side}_desired")
            if np.all(np.isfinite(desired)):
                _cross(p, tuple(_px(desired, scale)), 6, palette.point_color(0), 2)
        for trace in traces:
            frame = trace.frame
            color = trace.color or palette.point_color(0)
            path = getattr(frame, f"{side}_track")
            path = path[np.all(np.isfinite(path), axis=1)]
            if len(path) > 1:
                p.polylines([_px(path, scale)], False, color, 2)
            point = getattr(frame, side)
            if not np.all(np.isfinite(point)):
                continue
            if _inside(point, width, height):
                centre = tuple(_px(point, scale))
                p.circle(centre, 5, color, -1)
                p.circle(centre, 6, (255, 255, 255), 1)
            else:
                _outside_marker(p, point * scale, color)
        p.rectangle((1, 1), (p.width - 2, p.height - 2), palette.IMAGE_BORDER, 1)
        _text(p, f"{side} camera", (6, 16), 0.42)
        images.append(canvas)
    top = np.hstack(images)
    bottom = np.empty((strip, top.shape[1], 3), np.uint8)
    bottom[:] = (36, 36, 40)
    strip_painter = RasterPainter(bottom)
    y = 18
    _text(strip_painter, "x desired  o current  - trajectory  - epipolar line (true rig)  -- (nominal rig)", (6, y), 0.38)
    y += 19
    _text(strip_painter, "red, right image: true epipolar line of the desired left point (x off it: unreachable)",
          (6, y), 0.38)
    y += 19
    for line in readout:
        _text(strip_painter, line, (6, y), 0.42)
        y += 19
    if len(traces) > 1:
        for trace in traces:
            strip_painter.line((8, y - 5), (30, y - 5), trace.color or palette.point_color(0), 3)
            _text(strip_painter, trace.label, (36, y), 0.42)
            y += 19
    return np.vstack([top, bottom])


def layer_view(image: np.ndarray, legend: tuple[str, ...], heading: str, out_width: int = VIEW_WIDTH) -> np.ndarray:
    """A layer of the image-processing chain (RGB, camera size) scaled to the panel, heading and legend on it."""
    canvas, _ = _image_canvas(image, out_width)
    p = RasterPainter(canvas)
    _text(p, heading, (8, 22))
    y = p.height - 10 - 19 * (len(legend) - 1)
    for line in legend:
        _text(p, line, (8, y), 0.45)
        y += 19
    return canvas
