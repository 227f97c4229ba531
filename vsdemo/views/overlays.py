"""Feature overlays and what the camera image shows, in pixels.

- ``feature_overlay(feature_type, labels, values, camera)``: the image
  primitives that a feature vector stands for (image lines, ellipses,
  segments, centre of gravity with orientation), drawn as the feature type's
  registry entry says (``FeatureType.overlay``), so that the current and the
  desired features of a run can be drawn from ``Result.features`` and
  ``Result.desired_features``; ``overlay_camera(scenario)`` the camera their
  normalised coordinates refer to (the believed one for the types the
  registry says are measured in the image);
- ``tracked_points(target)``: the object points whose image trajectories the
  image view draws (the points of a point target; the centre of a circle or
  sphere; the axis point of a cylinder; a point of each line), and
  ``project_track`` their pixels along a run;
- ``rendered_image(scenario, target, cMo, seed)``: the camera image itself, as
  ``vsdemo.vision.render`` renders it with the scenario's ``[measurement]``
  image noise and blur, in the print ``image_style(scenario)`` chooses (the
  dots of a point target, the dark blob of a polygon or of moment features).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..camera import PinholeCamera
from ..features.registry import FEATURE_TYPES
from ..targets import Target
from .outlines import clip_normalized_lines, ellipse_points

Array = np.ndarray

_EMPTY2 = np.zeros((0, 2))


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


def _lines(labels: tuple[str, ...], s: Array, camera: PinholeCamera) -> Overlay:
    """Image lines clipped to the image, from (rho, theta) per line."""
    return Overlay(lines=clip_normalized_lines(s.reshape(-1, 2), camera))


def _ellipse(labels: tuple[str, ...], s: Array, camera: PinholeCamera) -> Overlay:
    """The ellipse and its centre, from (xg, yg, n20, n11, n02)."""
    xy = ellipse_points(*s[:5])
    curves = () if xy is None else (camera.normalized_to_pixel(xy),)
    return Overlay(curves=curves, centres=camera.normalized_to_pixel(s[None, :2]))


def _segments(labels: tuple[str, ...], s: Array, camera: PinholeCamera) -> Overlay:
    """Image segments from (xm, ym, l, alpha) per segment, or (xm/l, ym/l, 1/l, alpha) when the labels say so."""
    rows = s.reshape(-1, 4)
    if any(label.startswith("1/l") for label in labels):
        length = 1.0 / rows[:, 2]
        middle = rows[:, :2] * length[:, None]
    else:
        length, middle = rows[:, 2], rows[:, :2]
    half = 0.5 * length[:, None] * np.column_stack([np.cos(rows[:, 3]), np.sin(rows[:, 3])])
    ends = np.stack([middle + half, middle - half], axis=1)
    return Overlay(segments=camera.normalized_to_pixel(ends.reshape(-1, 2)).reshape(-1, 2, 2))


def _moments(labels: tuple[str, ...], s: Array, camera: PinholeCamera) -> Overlay:
    """The region's centre and orientation axis: centre (xn / an, yn / an) when there is an an, else (xg, yg)."""
    named = dict(zip(labels, s))
    if "an" in named:
        an = named["an"]
        centre = np.array([named["xn"] / an, named["yn"] / an])
    else:
        centre = np.array([named["xg"], named["yg"]])
    alpha = named["alpha"]
    half = AXIS_HALF_LENGTH * np.array([np.cos(alpha), np.sin(alpha)])
    axis = camera.normalized_to_pixel(np.array([centre - half, centre + half]))
    return Overlay(centres=camera.normalized_to_pixel(centre[None, :]), axes=axis[None])


#: how each ``FeatureType.overlay`` (``vsdemo.features.registry.OVERLAYS``) is drawn; "points" draws nothing
_DRAWINGS = {"lines": _lines, "ellipse": _ellipse, "segments": _segments, "moments": _moments}


def feature_overlay(feature_type: str, labels: tuple[str, ...], values: Array, camera: PinholeCamera) -> Overlay:
    """The drawable primitives of a feature vector ``values`` (with ``labels``), in pixels of ``camera``.

    The registry entry of ``feature_type`` says how it is drawn (its
    ``overlay``). Feature types without a picture of their own (points: the
    points are drawn from the image points) and names the registry does not
    hold (PBVS's and 2.5D's features, the stereo point) give an empty overlay.
    ``camera`` is the camera the features' normalised coordinates refer to
    (the believed camera for features measured in the image).
    """
    entry = FEATURE_TYPES.get(feature_type)
    drawing = None if entry is None else _DRAWINGS.get(entry.overlay)
    if drawing is None:
        return Overlay()
    return drawing(tuple(labels), np.asarray(values, dtype=float), camera)


def overlay_camera(scenario) -> PinholeCamera:  # type: ignore[no-untyped-def]
    """The camera whose normalised coordinates a scenario's features use: the believed one if measured in the image."""
    entry = FEATURE_TYPES.get(scenario.features)
    return scenario.believed_camera if entry is not None and entry.measured_in_image else scenario.camera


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


# --------------------------------------------------------------------------- rendered camera image

#: feature types measured on a region (its moments): the target is printed as a dark blob, not as dots. The
#: registry's view when this module was imported; ``image_style`` asks the registry itself, so that a type
#: registered at run time counts too
REGION_FEATURES = tuple(name for name, entry in FEATURE_TYPES.items() if entry.region)


def _measured_on_a_region(feature_type: str) -> bool:
    entry = FEATURE_TYPES.get(feature_type)
    return entry is not None and entry.region


def image_style(scenario) -> str:  # type: ignore[no-untyped-def]
    """How the target is printed in the rendered image: "blob" (a dark polygon) or "dots" (one dot per point).

    A polygon target is a blob, and so is a square whose features are region moments; other targets
    (points, a square with point, line or segment features; circles, spheres, ... which have their own
    look) use "dots", the only print that ``[measurement] source = "image"`` measures.
    """
    kind = scenario.target.kind
    if kind == "polygon" or (kind == "square" and _measured_on_a_region(scenario.features)):
        return "blob" if scenario.measurement.source != "image" else "dots"
    return "dots"


def rendered_image(scenario, target: Target, cMo: Array, seed: int = 0, *,  # type: ignore[no-untyped-def]
                   style: str | None = None) -> Array:
    """The camera image (H, W) uint8 at pose cMo, with the scenario's [measurement] image_noise and blur_sigma.

    ``seed`` seeds the noise (the app uses the frame index, so a frame always shows the same noise);
    ``style`` overrides ``image_style(scenario)``.
    """
    from ..vision.render import render_target

    m = scenario.measurement
    return render_target(scenario.camera, target, np.asarray(cMo, dtype=float),
                         style=style or image_style(scenario), noise_sigma=m.image_noise, blur_sigma=m.blur_sigma,
                         seed=int(seed))
