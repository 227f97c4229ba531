"""A simulated run as a tab draws it: the Result, and what the drawing needs of it, made once per run.

``Run`` keeps the core's ``views.run_drawing`` (cameras, target and tracks along the run; a moving target's
path and the goal riding with it), the planned reference (``views.planned_path``), the depth estimate's
error (``views.depth_errors``) and, when first asked, the goal's virtual link
(``views.goal_virtual_link_drawing``, shared by the runs that differ by their start only: ``LINKS``); it
makes the outlines, feature overlays, two-view frames and rendered images on first use per frame. Rendered
images are kept in a bounded cache shared by all tabs (``RENDER_CACHE_FRAMES``, keyed by what the image depends
on: camera, target, print, noise, blur, pose and seed), so replaying, scrubbing, or a class playing the
same lesson in many tabs costs one render per frame.
"""

from __future__ import annotations

import itertools
import threading
import time
import weakref
from collections import OrderedDict
from dataclasses import dataclass, field
from functools import cached_property
from typing import Callable

import cv2
import numpy as np

from .. import views
from ..robots.registry import rig_setup
from ..scenario import Scenario, ScenarioError
from ..views.robots import RobotDrawing, robot_drawing
from ..sim import Result
from ..sim import simulate as core_simulate
from ..sim.figures import Figure, readout
from ..status import Status, describe
from ..targets import Target
from . import palette
from .frames import PICTURES, EncodedPicture, encode
from .scene import wxyz_positions

cv2_error = cv2.error

#: rendered camera images kept for all the tabs together (640 x 480 gray: 0.3 MB each)
RENDER_CACHE_FRAMES = 320
_RUN_IDS = itertools.count()
#: a planned image track is drawn with at most this many samples per point
PLANNED_TRACK_POINTS = 300


class RenderCache:
    """The rendered camera images of every tab, least recently used dropped first; thread-safe."""

    def __init__(self, capacity: int = RENDER_CACHE_FRAMES):
        self.capacity = capacity
        self._images: OrderedDict[tuple, np.ndarray | None] = OrderedDict()
        self._lock = threading.Lock()
        self.hits = self.misses = 0

    def get(self, key: tuple) -> tuple[bool, np.ndarray | None]:
        with self._lock:
            if key in self._images:
                self._images.move_to_end(key)
                self.hits += 1
                return True, self._images[key]
            self.misses += 1
            return False, None

    def put(self, key: tuple, image: np.ndarray | None) -> None:
        with self._lock:
            self._images[key] = image
            while len(self._images) > self.capacity:
                self._images.popitem(last=False)

    def clear(self) -> None:
        with self._lock:
            self._images.clear()


RENDERS = RenderCache()


#: kinds whose points are the features themselves (drawn as dots); other kinds show their centres' tracks
POINT_TARGETS = ("square", "points", "polygon")


@dataclass
class Run:
    """A simulated run and what the drawing needs of it, computed once per run (the player reads, never rebuilds).

    ``track`` (K+1, P, 2) pixels and ``track_front`` (K+1, P) of the tracked
    points (``vsdemo.views.tracked_points``); outlines and feature overlays
    are made on first use per frame and kept.
    """

    label: str
    scenario: Scenario
    result: Result
    target: Target = field(init=False)
    wMc: np.ndarray = field(init=False)
    track: np.ndarray = field(init=False)
    track_front: np.ndarray = field(init=False)
    desired_track: np.ndarray = field(init=False)
    desired_overlay: views.Overlay = field(init=False)

    def __post_init__(self) -> None:
        scenario, result = self.scenario, self.result
        self.target = result_target(result)
        drawing = views.run_drawing(scenario, result, self.target)
        self.drawing = drawing
        self.wMc, self.wMo, self.path = drawing.wMc, drawing.wMo, drawing.path
        self.track, self.track_front, self.desired_track = drawing.track, drawing.track_front, drawing.desired_track
        #: a two-camera run: the right image's track and the right camera in the left one's frame (else None)
        self.right_track, self.lMr = drawing.right_track, drawing.lMr
        #: the rig whose two images are drawn (a stereo lesson's ``StereoSetup``), else None
        self.rig = rig_setup(scenario)
        self._rig_frames: dict[int, views.StereoFrame] = {}
        self._epipolar: tuple[int, views.EpipolarView] | None = None
        self.wxyz, self.positions = wxyz_positions(self.wMc)
        self.target_wxyz, self.target_positions = wxyz_positions(self.wMo)
        self._overlay_camera = views.overlay_camera(scenario)
        self.desired_overlay = self._overlay(result.desired_features)
        self.point_target = self.target.kind in POINT_TARGETS
        self.fill = palette.PLATE if self.target.kind not in ("sphere", "cylinder") else palette.IMAGE_BODY
        self._outlines: dict[int, views.ImageOutline] = {}
        self._overlays: dict[int, views.Overlay] = {}
        self.id = next(_RUN_IDS)
        weakref.finalize(self, PICTURES.drop_run, self.id)  # its pictures go with it
        self.style = views.image_style(scenario)
        m = scenario.measurement
        # what a rendered image depends on, besides the pose and the seed (the frame index)
        self._render_key = (repr(scenario.camera), repr(scenario.target), self.style, m.image_noise, m.blur_sigma)
        self.renders_made = 0
        self.render_seconds = 0.0  # total time spent rendering this run's frames
        #: a robot run's URDF, base pose and joints frame by frame (``vsdemo.views.robots``), else None
        self.robot: RobotDrawing | None = robot_drawing(scenario, result)
        #: a moving target's path (K+1, 3) and the goal camera riding with it, as quaternions and positions
        self.target_path = drawing.target_path
        self.goal_wxyz = self.goal_positions = None
        if drawing.goal is not None:
            self.goal_wxyz, self.goal_positions = wxyz_positions(drawing.goal)
        #: the planned reference (``views.PlannedPath``), its ghost camera's poses, its image tracks as drawn
        self.planned: views.PlannedPath | None = None
        try:
            self.planned = views.planned_path(scenario, result)
        except (ValueError, ArithmeticError, np.linalg.LinAlgError, ScenarioError):
            self.planned = None
        self.plan_wxyz = self.plan_positions = None
        self.planned_track: np.ndarray | None = None
        if self.planned is not None:
            self.plan_wxyz, self.plan_positions = wxyz_positions(self.planned.poses)
            track = self.planned.track
            keep = np.unique(np.append(np.linspace(0, len(track) - 1, min(len(track), PLANNED_TRACK_POINTS))
                                       .astype(int), len(track) - 1))
            self.planned_track = track[keep]
        self._desired_overlays: dict[int, views.Overlay] = {}
        #: the depth estimate against the true depths (``views.DepthErrors``), else None
        self.depth = views.depth_errors(scenario, result)
        self._link: tuple[views.VirtualLinkDrawing | None] | None = None
        self._statuses: dict[int, Status] = {}

    def status(self, f: int) -> Status:
        """The status words of this run at frame f (``vsdemo.status.describe``), worked out once for every tab
        that shows the run (a frame's words read the run up to f: a tenth of a playback frame's time)."""
        status = self._statuses.get(f)
        if status is None:
            status = self._statuses[f] = describe(self.result, f)
        return status

    @cached_property
    def figures(self) -> tuple[Figure, ...]:
        """The run's readout: the figures lessons quote (``vsdemo.sim.figures.readout``), once per run."""
        return readout(self.result)

    def frame(self, k: int) -> int:
        return int(min(k, self.result.iterations))

    def picture(self, key: tuple, make: Callable[[], np.ndarray], jpeg_quality: int | None = None,
                make_svg: Callable[[], str | None] | None = None) -> EncodedPicture:
        """The picture ``key`` of this run (e.g. its camera image at a frame), drawn by ``make()`` and encoded on
        first use (with its primitives, ``make_svg()``, when given), then kept (``frames.PICTURES``): the tabs
        that show this run send the same bytes."""
        return PICTURES.get(self.id, (*key, jpeg_quality),
                            lambda: encode(make(), jpeg_quality, make_svg() if make_svg is not None else None))

    @property
    def moves_target(self) -> bool:
        """Does the run's target move in the world ([target_motion])?"""
        return self.target_path is not None

    def follow_viewpoint(self, f: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position, look_at, up) of the 3D view behind this run's camera at frame f ("Follow the camera")."""
        return views.follow_viewpoint(self.wMc[f])

    def desired_at(self, f: int) -> np.ndarray:
        """(P, 2) pixels of the tracked points' desired positions at frame f: s*(t_f) of a planned reference,
        else the goal's."""
        if self.planned is None:
            return self.desired_track
        return self.planned.track[min(f, len(self.planned.track) - 1)]

    def desired_overlay_at(self, f: int) -> views.Overlay:
        """The desired features' picture at frame f (s*(t_f) of a planned reference, else the goal's)."""
        if self.planned is None:
            return self.desired_overlay
        f = min(f, len(self.planned.features) - 1)
        if f not in self._desired_overlays:
            self._desired_overlays[f] = self._overlay(self.planned.features[f])
        return self._desired_overlays[f]

    def virtual_link(self) -> views.VirtualLinkDrawing | None:
        """The goal's virtual link drawn (None when the features fix every motion, or for a stereo rig), made
        on first use; runs that differ by their start only share it (``LINKS``: a dragged start redraws
        nothing)."""
        if self._link is None:
            key = _link_key(self.scenario)
            found, drawing = LINKS.get(key)
            if not found:
                drawing = None
                if self.rig is None:
                    try:
                        drawing = views.goal_virtual_link_drawing(self.scenario)
                    except (ValueError, ArithmeticError, np.linalg.LinAlgError, ScenarioError):
                        drawing = None
                if drawing is not None and not (len(drawing.arrows) or len(drawing.axes)):
                    drawing = None
                LINKS.put(key, drawing)
            self._link = (drawing,)
        return self._link[0]

    def _overlay(self, values: np.ndarray) -> views.Overlay:
        try:
            return views.feature_overlay(self.scenario.features, self.result.feature_labels, values,
                                         self._overlay_camera)
        except (KeyError, ValueError, FloatingPointError):  # a feature vector with no picture: draw none
            return views.Overlay()

    def outline(self, f: int) -> views.ImageOutline:
        if f not in self._outlines:
            self._outlines[f] = views.image_outline(self.target, self.scenario.camera, self.result.cMo[f])
        return self._outlines[f]

    def overlay(self, f: int) -> views.Overlay:
        if f not in self._overlays:
            self._overlays[f] = self._overlay(self.result.features[f])
        return self._overlays[f]

    def epipolar(self, f: int) -> views.EpipolarView:
        """The goal view and the view at frame f as an epipolar pair (the last frame asked is kept)."""
        if self._epipolar is None or self._epipolar[0] != f:
            s = self.scenario
            self._epipolar = (f, views.epipolar_view(s.camera, s.cdMo, s.camera, self.result.cMo[f], self.target.points))
        return self._epipolar[1]

    def stereo_frame(self, f: int) -> views.StereoFrame:
        """A two-camera run's drawing at frame f (both images, epipolar lines, readout), made once per frame."""
        if f not in self._rig_frames:
            self._rig_frames[f] = views.stereo_frame(self.result, f, self.drawing.cameras)
        return self._rig_frames[f]

    def rendered(self, f: int) -> np.ndarray | None:
        """The rendered camera image at frame f (None when the core cannot render it), cached."""
        if not self.drawing.renders:
            return None
        key = (*self._render_key, self.result.cMo[f].tobytes(), f)
        found, image = RENDERS.get(key)
        if found:
            return image
        started = time.perf_counter()
        try:
            with np.errstate(all="ignore"):
                image = views.rendered_image(self.scenario, self.target, self.result.cMo[f], seed=f)
        except (ValueError, ArithmeticError, np.linalg.LinAlgError, cv2_error):
            image = None
        self.render_seconds += time.perf_counter() - started
        self.renders_made += 1
        RENDERS.put(key, image)
        return image


#: the virtual links drawn, by what they depend on (everything in the scenario but its start and its text)
LINKS = RenderCache(64)


def _link_key(scenario: Scenario) -> tuple:
    """What a scenario's goal virtual link depends on: its file's tables without the start (and the text)."""
    raw = {key: value for key, value in scenario.raw.items() if key not in ("start", "lesson")}
    table = raw.get("robot")  # without its start joints either
    if isinstance(table, dict):
        raw["robot"] = {key: value for key, value in table.items() if key != "q_start"}
    return (repr(sorted(raw.items(), key=lambda item: item[0])),)


def result_target(result: Result) -> Target:
    """The run's target, built once (``TargetConfig.build`` makes a new Target at each call)."""
    return result.scenario.target.build()


def simulate(scenario: Scenario) -> Result:
    """One run of the core (raises ScenarioError when the features are undefined at the goal)."""
    return core_simulate(scenario)
