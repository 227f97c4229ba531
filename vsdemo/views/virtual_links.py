"""The virtual link drawn in the 3D view: the motions of the goal camera that leave s unchanged.

``virtual_link_drawing(link, wMc, points_w)`` turns a ``VirtualLink``
(``vsdemo.features.virtual_links``: the kernel of L(s*) as screws in the goal
camera's frame) into world-frame geometry, plain numpy:

- a **translation** of the kernel is an arrow (start, end) from the goal
  camera's centre along its direction;
- a **rotation** is a segment of its axis (two endpoints on the axis through
  the screw's point p), long enough to span both the goal camera's centre
  and the target's centre as seen along the axis, plus a margin on each side:
  the line of sight of a point runs from the camera to the point, and a
  sphere's three axes cross at its centre;

both scaled to the target's size (``extent``: the largest distance of its
points from their centroid), so that a 10 cm disc and a 2 m wall both read.
A helical kernel twist (pitch h != 0) is drawn as its axis; ``pitches`` says
which.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..features.virtual_links import VirtualLink, goal_virtual_link

Array = np.ndarray

#: a translation arrow is this many target extents long
ARROW_LENGTH = 1.5
#: a rotation axis runs this many target extents past the camera and target centres' feet on it
AXIS_MARGIN = 1.5
#: the smallest extent used (m), for a target of one point
MIN_EXTENT = 0.05
#: the smallest extent as a share of the goal camera's distance to the target: a 5 cm disc seen from 1 m drew
#: its rotation axes 15 cm long, on the disc, too small to see in the 3D view (now 90 cm)
MIN_VIEW_SHARE = 0.3


@dataclass(frozen=True)
class VirtualLinkDrawing:
    """World-frame geometry of a virtual link.

    ``arrows`` (T, 2, 3): start and end of each translation arrow;
    ``axes`` (R, 2, 3): the two endpoints of each rotation axis segment;
    ``axis_points`` (R, 3): the point of each axis closest to the target's
    centre; ``pitches`` (R,): each rotation's pitch (m/rad); ``labels``: the
    words of each element, translations first (``Screw.words``); ``summary``
    the link's one line; ``extent`` the target size the drawing is scaled to.
    """

    arrows: Array
    axes: Array
    axis_points: Array
    pitches: Array
    labels: tuple[str, ...]
    summary: str
    extent: float


def target_extent(points_w: Array) -> tuple[Array, float]:
    """(centroid, extent) of target points (N, 3): extent is their largest distance from the centroid,
    at least ``MIN_EXTENT``."""
    points_w = np.asarray(points_w, dtype=float).reshape(-1, 3)
    centre = points_w.mean(axis=0)
    return centre, max(MIN_EXTENT, float(np.linalg.norm(points_w - centre, axis=1).max()))


def virtual_link_drawing(link: VirtualLink, wMc: Array, points_w: Array,
                         centre_w: Array | None = None) -> VirtualLinkDrawing:
    """The arrows and axes of ``link`` (its screws in the frame of the camera at wMc, the goal camera) in
    the world, scaled to the target whose points (N, 3, world frame) are ``points_w`` (its extent, at least
    ``MIN_VIEW_SHARE`` of the camera's distance to it); ``centre_w`` is the target's centre (default: the
    points' centroid).

    >>> from vsdemo.features.virtual_links import virtual_link
    >>> from vsdemo.features.points import point_interaction
    >>> link = virtual_link(point_interaction(np.zeros((1, 2)), np.array([1.0])))
    >>> d = virtual_link_drawing(link, np.eye(4), np.array([[0.0, 0.0, 1.0]]))
    >>> d.arrows.round(3).tolist(), d.axes.shape  # a point 1 m away: arrows 1.5 x 0.3 m long
    ([[[0.0, 0.0, 0.0], [0.0, 0.0, 0.45]]], (3, 2, 3))
    """
    wMc = np.asarray(wMc, dtype=float)
    R, t = wMc[:3, :3], wMc[:3, 3]
    centroid, extent = target_extent(points_w)
    centre = centroid if centre_w is None else np.asarray(centre_w, dtype=float)
    extent = max(extent, MIN_VIEW_SHARE * float(np.linalg.norm(centre - t)))
    arrows, axes, feet, pitches, labels = [], [], [], [], []
    for screw in link.screws:
        labels.append(screw.words(link.centre_c, link.centre_name, link.scale))
        d = R @ screw.direction
        if screw.is_translation:
            arrows.append([t, t + ARROW_LENGTH * extent * d])
            continue
        assert screw.point is not None
        p = R @ screw.point + t
        # where the camera centre and the target centre fall on the axis, and the axis foot of the centre
        ends = [float((t - p) @ d), float((centre - p) @ d)]
        low, high = min(ends) - AXIS_MARGIN * extent, max(ends) + AXIS_MARGIN * extent
        axes.append([p + low * d, p + high * d])
        feet.append(p + float((centre - p) @ d) * d)
        pitches.append(screw.pitch)
    return VirtualLinkDrawing(arrows=np.array(arrows, dtype=float).reshape(-1, 2, 3),
                              axes=np.array(axes, dtype=float).reshape(-1, 2, 3),
                              axis_points=np.array(feet, dtype=float).reshape(-1, 3),
                              pitches=np.array(pitches, dtype=float), labels=tuple(labels),
                              summary=link.summary, extent=extent)


def goal_virtual_link_drawing(scenario,  # type: ignore[no-untyped-def]
                              link: VirtualLink | None = None) -> VirtualLinkDrawing:
    """The drawing of a scenario's virtual link at its goal (``goal_virtual_link``), in the world of the
    3D view: the goal camera at wMc = cdMo^-1, the target in the object frame (eye-in-hand)."""
    link = goal_virtual_link(scenario) if link is None else link
    target = scenario.target.build()
    wMc = np.linalg.inv(np.asarray(scenario.cdMo, dtype=float))
    return virtual_link_drawing(link, wMc, target.points, target.center)


#: an arrow's head is this fraction of its length; a rotation's ring has this radius, in target extents
HEAD_FRACTION = 0.22
RING_RADIUS = 0.35
#: the ring's arc (a rotation's sense: three quarters of a turn, then its head)
RING_ARC = 1.5 * np.pi
RING_SAMPLES = 24


def _perpendiculars(d: Array) -> tuple[Array, Array]:
    """Two unit vectors orthogonal to the unit vector d and to each other."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(d[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    a = np.cross(d, helper)
    a /= np.linalg.norm(a)
    return a, np.cross(d, a)


def arrow_heads(arrows: Array, fraction: float = HEAD_FRACTION) -> Array:
    """(4 T, 2, 3) segments: four barbs at the end of each arrow (T, 2, 3), ``fraction`` of its length long,
    leaning back from the tip at 30 degrees (a cone's edges, seen from any side)."""
    out = []
    for start, end in np.asarray(arrows, dtype=float).reshape(-1, 2, 3):
        along = end - start
        length = float(np.linalg.norm(along))
        if length == 0.0:
            continue
        d = along / length
        a, b = _perpendiculars(d)
        size = fraction * length
        for side in (a, -a, b, -b):
            out.append([end, end - size * np.cos(np.pi / 6) * d + size * np.sin(np.pi / 6) * side])
    return np.array(out, dtype=float).reshape(-1, 2, 3)


def rotation_rings(drawing: VirtualLinkDrawing, radius: float = RING_RADIUS) -> Array:
    """(R, RING_SAMPLES + 2, 2, 3) segments: for each rotation axis, three quarters of a circle about it (centre
    at its ``axis_points``, ``radius`` target extents), turning positively about the axis's direction (from
    its first endpoint to its second), and a two-barb head at the arc's end: the sense of the free rotation."""
    rings = []
    r = radius * drawing.extent
    for (low, high), centre in zip(drawing.axes, drawing.axis_points):
        d = (high - low) / np.linalg.norm(high - low)
        a, b = _perpendiculars(d)
        phi = np.linspace(0.0, RING_ARC, RING_SAMPLES + 1)
        arc = centre + r * (np.cos(phi)[:, None] * a + np.sin(phi)[:, None] * b)
        segments = list(np.stack([arc[:-1], arc[1:]], axis=1))
        tip, tangent = arc[-1], -np.sin(phi[-1]) * a + np.cos(phi[-1]) * b
        outward = np.cos(phi[-1]) * a + np.sin(phi[-1]) * b
        size = 0.5 * r
        for side in (outward, -outward):
            segments.append(np.array([tip, tip - size * np.cos(np.pi / 6) * tangent + size * np.sin(np.pi / 6) * side]))
        rings.append(np.array(segments))
    return np.array(rings, dtype=float).reshape(-1, RING_SAMPLES + 2, 2, 3)


def link_tags(drawing: VirtualLinkDrawing) -> tuple[str, ...]:
    """The short names the 3D view writes at each element's end: T1, T2, ... for the translations, R1, R2, ...
    for the rotations (in the order of ``labels``)."""
    t = len(drawing.arrows)
    return tuple(f"T{i + 1}" for i in range(t)) + tuple(f"R{i + 1}" for i in range(len(drawing.axes)))


def link_legend(drawing: VirtualLinkDrawing) -> str:
    """The link in words under the image (markdown): its summary, then each element's tag and words."""
    items = "\n".join(f"- **{tag}**: {words}" for tag, words in zip(link_tags(drawing), drawing.labels))
    return f"**Virtual link at the goal.** {drawing.summary[0].upper()}{drawing.summary[1:]}.\n\n{items}"
