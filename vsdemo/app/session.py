"""One browser tab: its lesson, its settings, its runs and its playback.

A session simulates a whole run up front (the core takes milliseconds) and
plays it back on the timeline; scrubbing just shows another recorded frame.
Every change of a setting, of the start pose or of the comparison re-simulates
at once. The tab owns no thread: the server's one ``Player`` (``player.py``)
asks each playing tab for the frame the wall clock says is due
(``play_frame``), so a busy server skips iterations instead of slowing every
tab down, and sends images less often than poses.

A robot lesson draws each run's robot from its URDF (``robot_view.py``, from the
core's ``vsdemo.views.robots``), its joints moving with the playback frame, and
plots its commands and its joint positions against their limits; a lesson with
variants runs the one picked in "Variant" and compares with another.

A moving target ([target_motion]) is drawn moving along its path in the target's start frame, the camera
and the goal riding with it; a planned reference ([planning]) adds its planned camera path and a ghost of
the planned camera in 3D, its planned image tracks (dashed) and s*(t) as the desired crosses in the image,
and its figures under the image; an on-line depth estimate adds the depth plot; "Virtual link" draws the
goal's free motions (all from ``vsdemo.views``: ``time_varying.py``, ``virtual_links.py``).

After a change of a setting the run shown before it stays drawn faded (its path, its error: the "ghost").
"Keep and share" (``share.py``) sends the run as files and holds its link; "Display" (``viewpoint.py``)
frames the 3D view and switches projector mode; the page's script (``page_script.py``) adds keys and opens
links (``apply_link``). A tab opened on the default lesson shows a "Start here" card.

The camera image (frustum and panel) is either the schematic outline or the
image rendered by the core (``vsdemo.views.rendered_image``); each run's
drawing, renders included, is kept by its ``Run`` (``run.py``). The "Image
processing" tab shows a layer of the notes' chain on that image.

Threads: viser runs GUI callbacks in a pool, the player runs in its own
thread; ``lock`` (re-entrant) guards the session's state and its drawing. A
frame's images are made before its viser updates, which then go out in one
short ``atomic()`` block. Bursts of changes (a dragged gizmo, a gain slider)
are coalesced: while one re-simulation runs, later requests only leave the
newest value behind. An error while drawing is logged with the tab's id and
shown in the tab's status; the next action draws again.
"""

from __future__ import annotations

import functools
import logging
import math
import threading
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np
import viser

from ..geometry import pose_from_vector, pose_to_vector
from ..lessons import DEFAULT_LESSON, LessonEntry, catalogue
from ..limits import APP_MAX_ITERATIONS
from ..robots.registry import moving, rig_setup
from ..scenario import Scenario, ScenarioError, load_scenario
from .. import export, views
from ..status import describe, error_words, format_condition
from . import image_view, palette, two_views
from ..views.robots import robot_floor, robot_viewpoint
from ..views.virtual_links import link_legend
from .panel import (SPEEDS, DEFAULT_SPEED, VARIANT_KEY, Panel, Setup, error_message, run_label, scenario_for,
                    status_html, with_start)
from .robot_view import Robots
from .run import Run, simulate
from .player import CALM, Pace, Player
from .plots import Plots
from .processing_tab import ProcessingTab
from .basin_tab import BasinTab
from .scene import SceneView, matrix_from_wxyz_position
from .page_script import page_script_html
from .share import ShareFolder
from .viewpoint import ViewFolder


LOG = logging.getLogger("vsdemo.app")

#: projector mode: the page's text (its root font size, which every size of the page follows), the 3D labels
#: and the plots' axes this many times their size, the side panels wider (px)
PROJECTOR_SCALE = 1.6
#: viser's page sets its root font size to 14.8 px
PROJECTOR_STYLE = f"<style>html {{ font-size: {14.8 * PROJECTOR_SCALE:.1f}px !important; }}</style>"
PANEL_WIDTHS = {"normal": (400, 440), "projector": (470, 540)}
#: the card a tab opened on the default lesson shows first
INTRO_TITLE = "Start here"
INTRO = ("Left: pick a lesson, read its status, press Play (or Space). Middle: the 3D scene; drag the start "
         "camera's handles and the run is simulated again from there. Right: what the camera sees, the error, "
         "the velocities. Change a setting in Setup and watch both at once. Press ? for the keys.")
#: the camera-image choices: the image rendered by the core, or the outline drawn from the projected geometry
CAMERA_IMAGES = {"rendered": "rendered (vsdemo.vision.render)", "schematic": "schematic (projected outline)"}


def _scene_keys(scenario: Scenario) -> tuple:
    """What the static scene of ``SceneView.build`` depends on (a variant that keeps these keeps the scene)."""
    return (tuple(scenario.start), tuple(scenario.goal), repr(scenario.target), repr(scenario.camera),
            moving(scenario), repr(rig_setup(scenario)))


def _guarded(doing: str) -> Callable[[Callable[..., None]], Callable[..., None]]:
    """A tab's action (a GUI callback's call into the session) whose unexpected error is logged with the tab's
    id and shown in the tab's status, instead of dying unseen in viser's thread pool."""
    def wrap(action: Callable[..., None]) -> Callable[..., None]:
        @functools.wraps(action)
        def guarded(self: "Session", *args: Any, **kwargs: Any) -> None:
            if self._fault is not None and self.error == self._fault:  # the next action: the fault is past
                self.error = self._fault = None
            try:
                action(self, *args, **kwargs)
            except Exception as error:
                with self.lock:
                    self.playing = False
                    self._report(error, doing)
        return guarded
    return wrap


class Session:
    """The state and the behaviour of one tab."""

    def __init__(self, client: viser.ClientHandle, lesson_path: Path, player: Player | None = None):
        self.client = client
        self.tab_id = client.client_id
        #: the server's player (None: this tab plays with one of its own, stopped at ``close``)
        self._own_player = player is None
        self.player = player if player is not None else Player(lambda: [self], name=f"vsdemo-player-{self.tab_id}")
        self.lock = threading.RLock()
        self.closed = threading.Event()
        self.lessons: list[LessonEntry] = catalogue()
        self.base: Scenario = load_scenario(lesson_path)
        #: the lesson as its file says; ``base`` is it or the variant picked (``choose_variant``)
        self.lesson_scenario: Scenario = self.base
        self.variant: str | None = None
        self.lesson_path = Path(lesson_path)
        self.start: tuple[float, ...] | None = None  # a dragged start pose, or None for the lesson's
        self.runs: list[Run] = []
        self._scene_built_for: tuple = ()  # what the scene was built from (``_scene_keys`` but the start)
        self.ghost: Run | None = None  # the run shown before the last change of a setting (drawn faded)
        self.error: str | None = None
        self.k = 0
        self.position = 0.0  # playback position in iterations (fractional)
        self.playing = False
        #: where the playback was (monotonic time, position) when it last started or changed speed
        self._anchor = (0.0, 0.0)
        #: when the player last drew this tab, and its images, plots and processing layer (monotonic s)
        self.served_at = 0.0
        self._drawn_at = {"images": 0.0, "plots": 0.0, "processing": 0.0}
        self.speed = SPEEDS[DEFAULT_SPEED]
        self.frames_shown = 0
        self.simulations = 0
        self.last_frame_seconds = 0.0  # server time to draw one frame
        self.last_simulate_seconds = 0.0  # server time from a change to its redrawn run
        self.rendered_view = False  # the camera image: rendered by the core (True) or schematic
        self.show_link = False  # draw the goal's virtual link ("Virtual link")
        self.follow = False  # keep the 3D view behind the current camera ("Follow the camera")
        self.projector = False  # text, labels and plots sized for a room ("Projector mode")
        self.frame_seconds: list[float] = []  # server time of the last frames drawn (at most 200)
        self._pending: dict[str, Any] = {}
        self._fault: str | None = None  # the words of the last unexpected error shown (``_report``)
        self.intro: viser.NotificationHandle | None = None  # the "Start here" card of the default lesson
        #: counts the lessons opened in this tab: a start pose dragged in one lesson never lands in the next
        self.generation = 0
        self._busy = False
        self._pending_lock = threading.Lock()

        with self.lock, client.atomic():
            client.gui.configure_theme(show_share_button=False, control_width="large",
                                       brand_color=palette.RUN_COLORS[0])
            client.gui.set_panel_label("vsdemo: visual servoing")
            self.panel = Panel(client.gui, self, self.lessons, self.base.title)
            #: "Keep and share": the run shown as a scenario file, CSV, JSON, a picture (``share.py``)
            self.share = ShareFolder(client.gui, self)
            #: "Display": Reset view, its viewpoints, Follow the camera, Projector mode (``viewpoint.py``)
            self.view = ViewFolder(client.gui, self)
            self.image_panel = client.gui.add_panel()
            camera_tab = self.image_panel.add_tab("Camera view", viser.Icon.CAMERA)
            features_tab = self.image_panel.add_tab("Features", viser.Icon.CHART_LINE)
            processing_tab = self.image_panel.add_tab("Image processing", viser.Icon.PHOTO)
            basin_tab = self.image_panel.add_tab("Basin", viser.Icon.GRID_DOTS)
            with camera_tab:
                self.camera_image = client.gui.add_dropdown(
                    "Camera image", tuple(CAMERA_IMAGES.values()), initial_value=CAMERA_IMAGES["schematic"],
                    hint="The image the virtual camera takes (gray levels, with the lesson's image noise and "
                         "blur), or the target's projected outline drawn in colours")
                self.image = client.gui.add_image(np.zeros((480, 640, 3), np.uint8), label=None,
                                                  jpeg_quality=85)
                #: the two-view readout (a rig, epipolar geometry, homography candidates), per frame
                self.two_view_text = client.gui.add_markdown("", visible=False)
                #: a planned reference's figures (the run's ``planning`` section), per run
                self.plan_text = client.gui.add_markdown("", visible=False)
                #: the virtual link's elements in words (T1, R1, ... as tagged in the 3D view)
                self.link_text = client.gui.add_markdown("", visible=False)
                self.plots = Plots(client.gui, features_tab)
            with processing_tab:
                self.processing = ProcessingTab(client.gui, self._processing_changed)
            with basin_tab:
                #: the convergence basin around the shown start (``basin_tab.py``)
                self.basin = BasinTab(client.gui, self)

            @self.camera_image.on_update
            def _(_: viser.GuiEvent) -> None:
                self.set_rendered_view(self.camera_image.value == CAMERA_IMAGES["rendered"])

            self.scene = SceneView(client.scene, self._start_moved)
            self.robots = Robots(client)
            self._open(self.base, self.lesson_path)
            #: the page's style sheet: empty, or projector mode's sizes
            self.style = client.gui.add_html("")
            #: the page's keyboard shortcuts and links (``page_script.py``)
            client.gui.add_html(page_script_html())
        client.gui.main_panel.dock_left()
        self.image_panel.dock_right()
        self._size_panels()

    # ------------------------------------------------------------------ lessons and settings

    @_guarded("opening a lesson")
    def open_lesson_by_title(self, title: str) -> None:
        entry = next((e for e in self.lessons if e.title == title), None)
        path = entry.path if entry is not None else self.lesson_path
        try:
            scenario = load_scenario(path)
        except ScenarioError as error:
            with self.lock:
                self.error = error_message(error)
                self._show_status()
            return
        with self.lock:
            self._open(scenario, path)

    @_guarded("opening a link")
    def apply_link(self, query: str) -> None:
        """Open the lesson of a page link with its settings (``?lesson=NAME&set=KEY=VALUE...``); a link that
        cannot be opened says why in the status and leaves the tab as it was."""
        try:
            name, overrides = export.read_link(query)
            entry = next((e for e in self.lessons if e.name == name), None)
            if entry is None:
                raise ValueError(f'no lesson "{name}"; lessons: {", ".join(e.name for e in self.lessons)}')
            scenario = load_scenario(entry.path, overrides=overrides)
            _refuse_in_the_app(scenario)
        except ScenarioError as error:
            with self.lock:
                self.error = f"this link cannot be opened: {error_message(error)}"
                self._show_status()
            return
        except ValueError as error:
            with self.lock:
                self.error = f"this link cannot be opened: {error}"
                self._show_status()
            return
        with self.lock:
            self._open(scenario, entry.path, load_scenario(entry.path))
            if self.panel.lesson.value != scenario.title:
                with self.panel.syncing_widgets():
                    self.panel.lesson.value = scenario.title

    def _open(self, scenario: Scenario, path: Path, file_scenario: Scenario | None = None) -> None:
        """A new lesson: its scene, its settings in the widgets, its text, a fresh run (``file_scenario``: the
        lesson as its file says, when ``scenario`` is it with a link's settings)."""
        self.playing = False
        self.generation += 1
        if self.intro is not None:  # the first-visit card belongs to the default lesson
            self.intro.remove()
            self.intro = None
        if Path(path).stem == DEFAULT_LESSON:  # where things are, what to do
            self.intro = self.client.add_notification(INTRO_TITLE, INTRO, with_close_button=True)
        with self._pending_lock:  # a drag still queued belongs to the old lesson
            self._pending.pop("start", None)
        self.base, self.lesson_path, self.start, self.error = scenario, Path(path), None, None
        self.lesson_scenario, self.variant = scenario, None
        # what a link's settings are counted from: the lesson's file as the Setup folder writes it
        file_scenario = scenario if file_scenario is None else file_scenario
        self.link_reference = scenario_for(file_scenario, Setup.from_scenario(file_scenario), None)
        self.runs = []  # the old lesson's runs do not belong to the new scene
        # measured features: the learner sees the image they are measured on; else the coloured outline
        self.rendered_view = scenario.measurement.source == "image"
        self.camera_image.value = CAMERA_IMAGES["rendered" if self.rendered_view else "schematic"]
        # a lesson that asks for it ([lesson] show = ["virtual_link"]) opens with its goal's link drawn
        self.show_link = "virtual_link" in scenario.lesson.show
        with self.panel.syncing_widgets():
            self.panel.virtual_link.value = self.show_link
        with self.client.atomic():
            self._build_scene(scenario)
            self.two_view_text.visible = two_views.has_readout(scenario)
            self.two_view_text.content = ""  # the old lesson's words must not stay if this one cannot run
            self.panel.set_lesson(scenario)
            self.panel.write_setup(Setup.from_scenario(scenario))
            self.panel.show_lesson(scenario.title, scenario)
            self.basin.set_lesson(scenario, Path(path).stem)  # a running sweep of the old lesson is dropped
            self._simulate()
            self.frame_view("whole", scenario)  # a new lesson opens on its whole run

    def _build_scene(self, scenario: Scenario) -> None:
        """The scene from scratch for ``scenario``: world, target, goal, start (robots come with the runs)."""
        camera = scenario.camera
        wMc_goal = views.goal_camera_pose(scenario)  # for a rig, its left camera
        start = scenario.cMo if self.start is None else pose_from_vector(self.start)  # a start dragged before
        moves = moving(scenario)  # the platform's registry says what the run moves
        self.scene.build(views.scene_geometry(scenario.target.build(), viewer=wMc_goal[:3, 3]),
                         camera.vertical_fov, camera.aspect, wMc_goal,
                         views.start_gizmo_pose(scenario, start), rig=two_views.rig(scenario),
                         fixed_camera=moves == "target", tracking=moves == "camera and target")
        self.robots.forget()  # the reset took the robots with it
        self._scene_built_for = _scene_keys(scenario)[1:]  # what the scene depends on, but the start (dragged)

    @_guarded("choosing a variant")
    def choose_variant(self, name: str | None) -> None:
        """Show the lesson's variant ``name`` (None: the lesson's own run): its settings in the Setup folder, its
        run (from the dragged start, if any), compared with the second run still picked."""
        with self.lock:
            try:
                base = self.lesson_scenario if name is None else self.lesson_scenario.variant(name)
            except ScenarioError as error:
                self.error = error_message(error)
                self._show_status()
                return
            self.playing = False
            rebuild = _scene_keys(base) != _scene_keys(self.base)
            self.base, self.variant = base, name
            with self.client.atomic():
                if rebuild:  # another target, goal, start or camera: the scene from scratch, no stale run in it
                    self.runs = []
                    self._build_scene(base)
                # the feature types the variant's target can take (a variant may change the target)
                self.panel.set_target_kind(base.target.kind, points_only=base.task_points is not None)
                self.panel.write_setup(Setup.from_scenario(base), keep_comparison=True)
                self._simulate()

    @_guarded("framing the 3D view")
    def frame_view(self, preset: str = "whole", scenario: Scenario | None = None) -> None:
        """Point the tab's 3D view at the run shown from ``preset`` (``views.VIEWPOINTS``): the lesson's target,
        goal and start, the first run's camera path, a moving target's path and a planned path (the core says
        from where: ``views.run_viewpoint``; a robot's whole run upright, ``views.robots.robot_viewpoint``)."""
        with self.lock:
            run = self.runs[0] if self.runs else None
            scenario = scenario if scenario is not None else run.scenario if run is not None else self.base
            drawing = run.robot if run is not None else None  # a robot run's URDF and joints
            if drawing is not None and preset == "whole":
                position, look_at, up = robot_viewpoint(run.scenario, drawing)
            else:
                path = also = direction = None
                if run is not None:
                    path = run.path
                    others = [p for p in (run.target_path, run.planned.path if run.planned is not None else None)
                              if p is not None]
                    also = np.vstack(others) if others else None
                    direction = run.planned.view_direction if run.planned is not None else None
                up = drawing.up if drawing is not None else None
                position, look_at, up = views.run_viewpoint(scenario, preset, path, also, up, direction)
            camera = self.client.camera
            camera.up_direction = tuple(float(v) for v in up)
            camera.position = tuple(float(v) for v in position)
            camera.look_at = tuple(float(v) for v in look_at)

    @_guarded("switching projector mode")
    def set_projector(self, on: bool) -> None:
        """Projector mode (True): every text of the page, the 3D view's labels and the plots' axes
        ``PROJECTOR_SCALE`` times larger, the side panels wider; the scene and the plots drawn again."""
        with self.lock:
            self.projector = bool(on)
            scale = PROJECTOR_SCALE if self.projector else 1.0
            with self.client.atomic():
                self.style.content = PROJECTOR_STYLE if self.projector else ""
                self._size_panels()
                self.scene.scene.label_scale = scale
                self.plots.text_scale = scale
                self.runs = []  # the scene from scratch, its labels at their new size
                self._build_scene(self.base)
                self._simulate()

    def _size_panels(self) -> None:
        left, right = PANEL_WIDTHS["projector" if self.projector else "normal"]
        self.client.gui.main_panel.set_width(left)
        self.image_panel.set_width(right)

    @_guarded("following the camera")
    def set_follow(self, follow: bool) -> None:
        """Keep the 3D view behind the current camera (True), or leave it where it is."""
        with self.lock:
            self.follow = bool(follow)
            if self.runs:
                self._follow(self.k)

    def _follow(self, k: int) -> None:
        """The 3D view behind run 0's camera at frame k, looking where it looks (with "Follow the camera")."""
        if not self.follow or not self.runs:
            return
        position, look_at, up = self.runs[0].follow_viewpoint(self.runs[0].frame(k))
        camera = self.client.camera
        camera.up_direction = tuple(float(v) for v in up)
        camera.position = tuple(float(v) for v in position)
        camera.look_at = tuple(float(v) for v in look_at)

    def scenario_for(self, setup: Setup, start: tuple[float, ...] | None) -> Scenario:
        """The lesson's scenario with the Setup folder's values (and a dragged start pose) written in."""
        return scenario_for(self.base, setup, start)

    @_guarded("changing a setting")
    def setup_changed(self) -> None:
        """A Setup widget or the comparison changed: re-simulate (coalesced)."""
        self._request(setup=True)

    @_guarded("resetting the start")
    def reset_start(self) -> None:
        with self.lock:
            self.start = None
            self.scene.move_start(views.start_gizmo_pose(self.base, self.base.cMo))
        self._request(setup=True)

    @_guarded("loading a start")
    def load_start(self, start: tuple[float, ...]) -> None:
        """Start the main run from ``start`` (``start.cMo``: m, deg), as if the start camera were dragged there
        (the Basin tab's "Load this start")."""
        with self.lock:
            self.playing = False
            generation = self.generation
            self.scene.move_start(views.start_gizmo_pose(self.base, pose_from_vector(start)))
        self._request(start=(generation, tuple(float(v) for v in start)))

    @_guarded("moving the start")
    def _start_moved(self, wxyz: np.ndarray, position: np.ndarray, phase: str) -> None:
        """The start gizmo moved (the start camera, or the target's start eye-to-hand); the scenario wants
        cMo as [t (m), theta-u (deg)]."""
        if phase == "start":
            self.pause()
        with self.lock:
            base, generation = self.base, self.generation
        cMo = views.start_from_gizmo(base, matrix_from_wxyz_position(wxyz, position))
        self._request(start=(generation, tuple(float(v) for v in pose_to_vector(cMo))))

    def _request(self, **change: Any) -> None:
        """Apply a change and re-simulate; while a re-simulation runs, later changes wait and merge."""
        with self._pending_lock:
            self._pending.update(change)
            if self._busy:
                return
            self._busy = True
        try:
            while True:
                with self._pending_lock:
                    change, self._pending = self._pending, {}
                    if not change:
                        self._busy = False
                        return
                with self.lock:
                    if self.closed.is_set():
                        continue
                    if "start" in change:
                        generation, start = change["start"]
                        if generation != self.generation:  # dragged in a lesson that is no longer open
                            continue
                        self.start = start
                    self._show_busy()
                    self._simulate()
        except BaseException:
            with self._pending_lock:
                self._busy = False
            raise

    def _simulate(self) -> None:
        """Run the scenario (and the comparison) from the current widgets, then redraw the runs."""
        started = time.perf_counter()
        try:
            setup = self.panel.read_setup()
            scenario = self.scenario_for(setup, self.start)
            _refuse_in_the_app(scenario)
            runs = [Run(self._run_label(scenario, setup), scenario, simulate(scenario))]
            rebuild = _scene_keys(scenario)[1:] != self._scene_built_for  # a lesson control moved the goal, ...
            for label, change in self.panel.comparisons_picked():
                if VARIANT_KEY in change:  # one of the lesson's variants, as the lesson sets it, from the same start
                    second = with_start(self.lesson_scenario.variant(str(change[VARIANT_KEY])), self.start)
                    second_label = label
                    if second_label == runs[0].label:
                        second_label += " (as the lesson sets it)"
                else:
                    second = scenario.with_overrides(change)
                    second_label = run_label(second)
                    if second_label in [run.label for run in runs]:  # a setting the label does not name: say which
                        second_label += " (same settings)" if second.raw == scenario.raw else f" ({label})"
                _refuse_in_the_app(second)
                runs.append(Run(second_label, second, simulate(second)))
        except ScenarioError as error:
            self.error = error_message(error)
            self._show_status()
            return
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as error:  # the core refused: say so, keep going
            self.error = f"this setting cannot be simulated: {error}"
            self._show_status()
            return
        self.simulations += 1
        self.error = None
        # the run shown before this change, drawn faded (its path, its error): "double the gain" becomes visible;
        # none after a new lesson or a new scene (the runs were cleared) or a change of dt (another time axis)
        if rebuild:  # the goal, the camera or the target changed: the scene from scratch, no run of the old one
            self.runs = []
            with self.client.atomic():
                self._build_scene(runs[0].scenario)
        previous = self.runs[0] if self.runs else None
        self.ghost = previous if previous is not None and previous.scenario.raw != runs[0].scenario.raw and \
            previous.result.dt == runs[0].result.dt else None
        self.runs = runs
        # the camera image can be the core's render only when every run's camera can be rendered
        self.camera_image.disabled = not all(run.drawing.renders for run in runs)
        with self.client.atomic():
            self.scene.show_runs([run.path for run in runs], [run.lMr for run in runs])
            first = runs[0]
            self.robots.show_runs([run.robot for run in runs],
                                  robot_floor(first.scenario, first.robot) if first.robot is not None else None)
            if self.scene.world_floor is not None:
                self.scene.world_floor.visible = not self.robots.drawn
            self.scene.show_target_paths([run.target_path if r == 0 or not _same_path(run, first) else None
                                          for r, run in enumerate(runs)])
            self.scene.show_plans([run.planned for run in runs])
            self.scene.show_ghost(self.ghost.path if self.ghost is not None else None)
            self._show_links()
            plan = first.planned
            self.plan_text.visible = plan is not None and bool(plan.readout)
            self.plan_text.content = plan.readout if plan is not None else ""
            self.plots.show_runs([run.result for run in runs], [run.label for run in runs],
                                 [run.robot for run in runs], [run.depth for run in runs],
                                 ghost=self.ghost.result if self.ghost is not None else None)
            self.position = 0.0
            self._show(0)
        sets, unsets = export.setting_changes(self.link_reference, first.scenario)
        self.share.show_link(export.link_query(self.lesson_path.stem, sets, unsets))
        self.last_simulate_seconds = time.perf_counter() - started

    def _show_busy(self) -> None:
        """Say that the run is being simulated again (a fast one replaces these words before they are sent: a
        message window is 1/60 s; a slow one, a measured-image run of seconds, shows them meanwhile)."""
        self.panel.status.content = status_html([], "simulating the run again with the new settings…", None, ())
        self.client.flush()

    def _run_label(self, scenario: Scenario, setup: Setup) -> str:
        """The shown run's name: the variant's label (saying when the Setup folder changed it), or its law."""
        if self.variant is None:
            return run_label(scenario)
        label = self.lesson_scenario.lesson.variants[self.variant][0]
        return label if setup == Setup.from_scenario(self.base) else f"{label} (Setup changed)"

    # ------------------------------------------------------------------ playback

    @property
    def last(self) -> int:
        """The last frame of the playback (the longest run's last iteration)."""
        return max((run.result.iterations for run in self.runs), default=0)

    @_guarded("starting to play")
    def play(self) -> None:
        with self.lock:
            if self.k >= self.last:
                self.position = 0.0
                self._show(0)
            self.position = float(self.k)
            self._anchor = (time.monotonic(), self.position)
            self.playing = True
        self.player.wake()

    @_guarded("pausing")
    def pause(self) -> None:
        with self.lock:
            self.playing = False
            self._show(self.k)

    @_guarded("stepping")
    def step(self) -> None:
        with self.lock:
            self.playing = False
            self.position = float(min(self.k + 1, self.last))
            self._show(int(self.position))

    @_guarded("rewinding")
    def rewind(self) -> None:
        with self.lock:
            self.playing = False
            self.position = 0.0
            self._show(0)

    @_guarded("seeking")
    def seek(self, k: int) -> None:
        with self.lock:
            self.playing = False
            self.position = float(min(max(k, 0), self.last))
            self._show(int(self.position))

    @_guarded("changing the speed")
    def set_speed(self, speed: float) -> None:
        with self.lock:
            if self.playing:  # on from where it is now, at the new speed
                self._anchor = (time.monotonic(), self._due(time.monotonic()))
            self.speed = speed

    @_guarded("drawing the virtual link")
    def set_virtual_link(self, shown: bool) -> None:
        """Draw the goal's virtual link of every run (True) or none."""
        with self.lock:
            self.show_link = bool(shown)
            if self.runs:
                with self.client.atomic():
                    self._show_links()
                    self._show(self.k, plots=False, processing=False)

    def _show_links(self) -> None:
        """The virtual links of the runs (drawn when "Virtual link" is ticked); the checkbox shows when the
        first run's goal leaves a motion free."""
        # the first run's link decides the checkbox; a compared run's is only made when drawn
        links = [run.virtual_link() if r == 0 or self.show_link else None for r, run in enumerate(self.runs)]
        self.panel.virtual_link.visible = links[0] is not None if links else False
        self.scene.show_links(links if self.show_link else [None] * len(links))
        shown = self.show_link and bool(links) and links[0] is not None
        self.link_text.visible = shown
        self.link_text.content = link_legend(links[0]) if shown else ""  # type: ignore[arg-type]

    @_guarded("changing the camera image")
    def set_rendered_view(self, rendered: bool) -> None:
        """Show the rendered camera image (True) or the schematic one, on the frustums and in the panel."""
        with self.lock:
            self.rendered_view = bool(rendered)
            label = CAMERA_IMAGES["rendered" if rendered else "schematic"]
            if self.camera_image.value != label:
                self.camera_image.value = label
            if self.runs:
                self._show(self.k, plots=False)

    @_guarded("changing the processing layer")
    def _processing_changed(self) -> None:
        with self.lock:
            if self.runs:
                self._show_processing(self.k)

    def _due(self, now: float) -> float:
        """The playback position (iterations) that the wall clock says is due at ``now``."""
        t0, p0 = self._anchor
        dt = self.runs[0].result.dt if self.runs else 1.0
        return min(p0 + self.speed * (now - t0) / dt, float(self.last))

    def backlog(self) -> int:
        """Messages waiting in this tab's viser buffer (its connection is behind when they pile up)."""
        try:
            return len(self.client._websock_connection.get_message_buffer().message_from_id)
        except AttributeError:  # another viser: no throttling
            return 0

    def play_frame(self, now: float, pace: Pace = CALM) -> bool:
        """The player's call: show the frame due at ``now`` (images, plots and the processing layer as often as
        ``pace`` says; all of them at the last frame). False when there was nothing new to show."""
        with self.lock:
            if not self.playing or self.closed.is_set() or not self.runs:
                return False
            self.position = self._due(now)
            k, done = int(self.position), self.position >= self.last
            if k == self.k and not done:
                return False
            self.served_at = now
            due = {what: done or now - self._drawn_at[what] >= getattr(pace, what) for what in self._drawn_at}
            for what, yes in due.items():
                if yes:
                    self._drawn_at[what] = now
            try:
                self._show(k, plots=due["plots"], processing=due["processing"], images=due["images"])
            except Exception as error:  # a frame that cannot be drawn stops this tab's playback, says so
                self.playing = False
                self._report(error, "playing")
                return False
            if done:  # after the last frame is shown: whoever sees playing = False sees the end too
                self.playing = False
                self._show_status()  # the page's script reads that the tab no longer plays
            return True

    def _report(self, error: BaseException, doing: str) -> None:
        """An unexpected error in this tab: logged with the tab's id, shown in its status (the session's lock
        held); the tab stays usable."""
        LOG.error("tab %s: %s: %s", self.tab_id, doing, error, exc_info=error)
        self.error = self._fault = (f"vsdemo failed while {doing} ({type(error).__name__}: {error}); this tab "
                                    "still works: press Play or change a setting to go on")
        try:
            self._show_status()
        except Exception:  # the status itself cannot be drawn: the log has it
            LOG.exception("tab %s: the status could not be shown", self.tab_id)

    # ------------------------------------------------------------------ drawing

    def _show(self, k: int, plots: bool = True, processing: bool = True, images: bool = True) -> None:
        """Show frame k of every run: cameras, timeline, status (and the camera images, the plots and the
        processing layer, unless told not to: a busy player sends them less often)."""
        if self.closed.is_set():
            return
        if not self.runs:
            self._show_status()
            return
        started = time.perf_counter()
        k = int(min(max(k, 0), self.last))
        self.k = k
        frames = [run.frame(k) for run in self.runs]
        first, f0 = self.runs[0], frames[0]
        # the images first, outside the atomic block: the tab's messages are held back only while they are sent
        if images:
            camera_images: list[np.ndarray | None] = [self._camera_image(run, f) for run, f in zip(self.runs, frames)]
            panel = self.panel_picture(k, frames)
        else:
            camera_images, panel = [None] * len(self.runs), None
        right_images, rays = two_views.scene_extras(self.runs, frames)
        moved = self.scene.fixed_camera or first.moves_target  # the targets' poses are drawn frame by frame
        targets = [(run.target_wxyz[f], run.target_positions[f]) for run, f in zip(self.runs, frames)] \
            if moved else None
        goal = (first.goal_wxyz[f0], first.goal_positions[f0]) if first.goal_wxyz is not None else None
        plans = [(run.plan_wxyz[min(f, len(run.plan_wxyz) - 1)], run.plan_positions[min(f, len(run.plan_wxyz) - 1)])
                 if run.plan_wxyz is not None else None for run, f in zip(self.runs, frames)]
        with self.client.atomic():
            self.scene.show_frame(frames, [(run.wxyz[f], run.positions[f]) for run, f in zip(self.runs, frames)],
                                  [float(run.result.cMo[f][2, 3]) for run, f in zip(self.runs, frames)],
                                  camera_images, right_images=right_images if images else None, rays=rays,
                                  target_poses=targets, goal_pose=goal, plan_poses=plans)
            self.robots.show_frame(frames)
            if panel is not None:
                self.image.image = panel
            two_views.show(self.two_view_text, self.scene, first, f0)
            self.panel.show_timeline(k, self.last)
            self._show_status()
            self._follow(k)
            if plots:
                self.plots.show_until(k)
        if processing:
            with self.client.atomic():
                self._show_processing(k)
        self.frames_shown += 1
        self.last_frame_seconds = time.perf_counter() - started
        self.frame_seconds = self.frame_seconds[-199:] + [self.last_frame_seconds]

    def panel_picture(self, k: int, frames: list[int] | None = None) -> np.ndarray:
        """The image panel's picture at playback frame k: the camera image with its tracks and readout (or a
        two-view lesson's own picture)."""
        frames = [run.frame(k) for run in self.runs] if frames is None else frames
        own = two_views.panel_image(self.runs, frames, k, self.last)
        return own if own is not None else image_view.image_view(self._view_frame(k, frames))

    def _show_processing(self, k: int) -> None:
        """The picked layer of the chain on the first run's rendered image at frame k."""
        run = self.runs[0]
        f = run.frame(k)
        if not run.drawing.renders:
            self.processing.show(run.id, f, k, None, run.style, why=run.drawing.why_not_rendered)
            return
        self.processing.show(run.id, f, k, run.rendered(f), run.style)

    def _background(self, run: Run, f: int) -> np.ndarray | None:
        return run.rendered(f) if self.rendered_view else None

    def _camera_image(self, run: Run, f: int) -> np.ndarray:
        camera = run.scenario.camera
        return image_view.camera_view(camera.width, camera.height, run.outline(f), run.track[f], run.track_front[f],
                                      point_target=run.point_target, fill=run.fill,
                                      background=self._background(run, f))

    def _view_frame(self, k: int, frames: list[int]) -> image_view.ViewFrame:
        first = self.runs[0]
        camera = first.scenario.camera
        comparing = len(self.runs) > 1
        traces, overlays = [], []
        for r, (run, f) in enumerate(zip(self.runs, frames)):
            color = palette.RUN_COLORS[r] if comparing else None
            traces.append(image_view.Trace(run.label, run.track[:f + 1], run.track_front[f], color))
            overlays.append((run.overlay(f), color))
        result = first.result
        readout = [f"iteration {k} / {self.last}    t = {k * result.dt:.2f} s",
                   "||e|| = " + "   ".join(f"{run.result.error_norm[f]:.3g}" for run, f in zip(self.runs, frames))]
        estimates = [(run, f) for run, f in zip(self.runs, frames) if run.result.estimate_error is not None]
        if estimates:
            readout.append("L-hat error = " + "   ".join(
                f"{100 * run.result.estimate_error[f]:.1f} %" for run, f in estimates))
        legend = tuple((run.label, palette.RUN_COLORS[r]) for r, run in enumerate(self.runs)) if comparing else ()
        lines, marks = two_views.epipolar_marks(first, frames[0])
        planned = tuple((run.planned_track, palette.RUN_COLORS[r] if comparing else None)
                        for r, run in enumerate(self.runs) if run.planned_track is not None)
        return image_view.ViewFrame(camera.width, camera.height, tuple(traces), first.desired_at(frames[0]),
                                    first.outline(frames[0]), tuple(readout), legend, tuple(overlays),
                                    first.desired_overlay_at(frames[0]), first.point_target, first.fill,
                                    self._background(first, frames[0]), lines=lines, marks=marks, planned=planned)

    def _show_status(self) -> None:
        statuses = []
        if self.runs:
            comparing = len(self.runs) > 1
            for run in self.runs:
                statuses.append((run.label if comparing else "", describe(run.result, run.frame(self.k))))
            first = self.runs[0].result
            f0 = self.runs[0].frame(self.k)
            readout = (f"iteration {self.k} of {self.last} · t = {self.k * first.dt:.2f} s · "
                       f"{error_words(first, float(first.error_norm[f0]))} · "
                       f"cond(L-hat) = {format_condition(float(first.condition[f0]))}")
            for run in self.runs:
                error = run.result.estimate_error
                if error is not None:
                    value = float(error[run.frame(self.k)])
                    who = f" ({run.label})" if comparing else ""
                    readout += (f" · L-hat error{who} = {100 * value:.1f} %" if math.isfinite(value)
                                else f" · L-hat error{who} undefined")
            notes = self.runs[0].scenario.notes
        else:
            readout, notes = "no run", ()
        error = self.error
        if error and self.runs and error != self._fault:  # a refused setting: what the scene still shows
            error += " (the scene shows the last run that could be simulated)"
        self.panel.status.content = status_html(statuses, readout, error, notes, playing=self.playing)

    # ------------------------------------------------------------------ end

    def close(self) -> None:
        """The tab closed: it plays no more, its sweep is dropped, its runs let go (the client's handles die
        with the connection)."""
        self.closed.set()
        with self.lock:
            self.playing = False
            self.basin.token += 1  # a running sweep is dropped
            self.runs = []
        if self._own_player:
            self.player.stop()


def _refuse_in_the_app(scenario: Scenario) -> None:
    """A run too long for a server that a class shares is refused before it starts (``vsdemo run`` runs it)."""
    n = scenario.control.max_iterations
    if n > APP_MAX_ITERATIONS:
        raise ScenarioError(scenario.source, f"control.max_iterations = {n}",
                            f"the web app simulates at most {APP_MAX_ITERATIONS} iterations a run "
                            "(vsdemo.limits.APP_MAX_ITERATIONS); vsdemo run FILE runs longer ones")


def _same_path(run: Run, first: Run) -> bool:
    """Does a compared run's target move as the first run's does (then the first one's target stands for it)?"""
    if run.target_path is None or first.target_path is None:
        return run.target_path is None and first.target_path is None
    n = min(len(run.target_path), len(first.target_path))  # a run that stopped earlier stops on the same path
    return bool(np.allclose(run.target_path[:n], first.target_path[:n]))
