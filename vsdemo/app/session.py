"""One browser tab: the presenter of its state (``tab_state.py``), and its drawing.

A session simulates a whole run up front (the core takes milliseconds) and
plays it back on the timeline; scrubbing just shows another recorded frame.
Every change of a setting, of the start pose or of the comparison re-simulates
at once. The tab owns no thread: the server's one ``Player`` (``player.py``)
asks each playing tab for the frame the wall clock says is due
(``play_frame``), so a busy server skips iterations instead of slowing every
tab down, and sends images less often than poses.

What the tab shows that is not drawing (the lesson, the variant, the start, the runs by their ids, the frame
and the playback clock, the view flags, the error, the simulations asked for) is one value, ``state``
(``tab_state.TabState``); every widget, drag and tick becomes an event that ``dispatch`` hands to
``tab_state.reduce``, then the session writes the widgets that show the new state and carries out the
effects the reducer returned: it draws, and it runs the one simulation it is asked for, answering with
``Simulated`` or ``SimulationFailed``. It keeps what the state names by key: the scenarios, the ``Run``
objects by id, the widgets, the scene, the plots and the robots.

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
The folders and tabs hold no session: the Setup folder (``panel.py``), "Keep and share" (``share.py``: its
buttons dispatch ``FileAsked``, and the session sends the file ``share.make_file`` makes of what it shows,
``share.Shown``) and "Display" (``viewpoint.py``: frames the 3D view, switches projector mode) only
dispatch events; the Basin tab (``basin_tab.py``) is given ``BasinHooks``: the tab's lock, its client, the
scenario of the Setup folder, a start to load; the page's script (``page_script.py``) adds keys and opens
links (``apply_link``). A tab opened on the default lesson shows a "Start here" card.

The camera image (frustum and panel) is either the schematic outline or the
image rendered by the core (``vsdemo.views.rendered_image``); each run's
drawing, renders included, is kept by its ``Run`` (``run.py``). The "Image
processing" tab shows a layer of the notes' chain on that image.

Threads: viser runs GUI callbacks in a pool, the player runs in its own
thread; ``lock`` (re-entrant) guards the state and the drawing. A
frame's images are made before its viser updates, which then go out in one
short ``atomic()`` block. A simulation runs in the thread whose event asked for it, outside the lock (unless
that thread holds it already); events meanwhile only change the state, and a burst of changes (a dragged
gizmo, a gain slider) costs the simulation running and one more, of the newest settings (the reducer's
``pending``). An event that comes while its own thread is dispatching waits for that dispatch to end. An
unexpected error is logged with the tab's id and becomes ``Faulted``: its message in the tab's status until
the next action.
"""

from __future__ import annotations

import collections
import functools
import logging
import math
import threading
import time
import tomllib
from dataclasses import replace
from pathlib import Path
from typing import Any, Callable, Hashable

import numpy as np
import viser

from ..geometry import pose_from_vector, pose_to_vector
from ..lessons import DEFAULT_LESSON, LessonEntry, catalogue
from ..limits import APP_MAX_ITERATIONS
from ..robots.registry import moving, rig_setup
from ..scenario import Scenario, ScenarioError, load_scenario
from .. import export, views
from ..status import error_words, format_condition
from . import frames as frames_module
from . import image_view, palette, two_views
from . import tab_state as ts
from .frames import EncodedPicture
from ..views.robots import robot_floor, robot_viewpoint
from ..views.virtual_links import link_legend
from .panel import (SETUP_KEY, VARIANT_KEY, Panel, Setup, error_message, figures_html, run_label, scenario_for,
                    status_html, with_start)
from .robot_view import Robots
from .run import Run, simulate
from .player import CALM, Pace, Player
from .plots import Plots
from .processing_tab import ProcessingTab
from .basin_tab import BasinHooks, BasinTab
from .scene import SceneView, matrix_from_wxyz_position
from .page_script import page_script_html
from .share import ShareFolder, Shown, make_file, shown_tabs
from .viewpoint import ViewFolder


LOG = logging.getLogger("vsdemo.app")

#: projector mode: the page's text (its root font size, which every size of the page follows), the 3D labels
#: and the plots' axes this many times their size (the page's median text 18.3 px at 1280 x 720); the side
#: panels narrower, folded to what a lecture needs, so that the 3D view keeps half the width
PROJECTOR_SCALE = 1.45
#: viser's page sets its root font size to 14.8 px
PROJECTOR_STYLE = f"<style>html {{ font-size: {14.8 * PROJECTOR_SCALE:.1f}px !important; }}</style>"
PANEL_WIDTHS = {"normal": (400, 440), "projector": (310, 330)}
#: a change of the 3D view's width / height (a share) that frames the view again (``Session._camera_said``)
REFRAME_ASPECT_CHANGE = 0.05
#: the card a tab opened on the default lesson shows first
INTRO_TITLE = "Start here"
INTRO = ("Left: pick a lesson, read its status, press Play (or Space). Middle: the 3D scene; drag the start "
         "camera's handles and the run is simulated again from there. Right: what the camera sees, the error, "
         "the velocities. Change a setting in Setup and watch both at once. Press ? for the keys.")
#: the camera-image choices: the image rendered by the core, or the outline drawn from the projected geometry
#: the image panel's tabs whose drawings change frame by frame (drawn only while shown: ``set_shown_tabs``)
#: the HTML id of the panel's picture when it goes as SVG (the browser tests find it by it)
PANEL_SVG_ID = "vs-panel-svg"
CAMERA_TAB, FEATURES_TAB, PROCESSING_TAB = "Camera view", "Features", "Image processing"
#: the tabs that hold plots: the error, velocity and cond(L) plots are under the camera image, the features'
#: plot in Features
PLOT_TABS = frozenset((CAMERA_TAB, FEATURES_TAB))
CAMERA_IMAGES = {"rendered": "rendered (vsdemo.vision.render)", "schematic": "schematic (projected outline)"}
#: what the tab was doing when an event's effects raised (the words of its status message)
DOING: dict[type, str] = {
    ts.Play: "starting to play", ts.Pause: "pausing", ts.Step: "stepping", ts.StepBack: "stepping",
    ts.Rewind: "rewinding", ts.Seek: "seeking", ts.SetSpeed: "changing the speed", ts.Tick: "playing",
    ts.SettingChanged: "changing a setting", ts.StartDragged: "moving the start", ts.StartLoaded: "loading a start",
    ts.StartReset: "resetting the start", ts.LessonOpened: "opening a lesson", ts.VariantChosen: "choosing a variant",
    ts.Simulated: "drawing the new run", ts.SimulationFailed: "showing why the run failed",
    ts.SetFollow: "following the camera", ts.SetProjector: "switching projector mode",
    ts.SetVirtualLink: "drawing the virtual link", ts.SetRenderedView: "changing the camera image",
    ts.TabsShown: "showing a tab", ts.ResetView: "framing the 3D view",
    ts.LayerChanged: "changing the processing layer",
}


def _scene_keys(scenario: Scenario) -> tuple:
    """What the static scene of ``SceneView.build`` depends on (a variant that keeps these keeps the scene)."""
    return (tuple(scenario.start), tuple(scenario.goal), repr(scenario.target), repr(scenario.camera),
            moving(scenario), repr(rig_setup(scenario)))


def _scene_key(base: Scenario, scenario: Scenario) -> tuple:
    """The state's key of the scene ``scenario`` is drawn in: what ``SceneView.build`` depends on, but a start
    dragged (the start of the lesson or the variant ``base`` instead)."""
    return (tuple(base.start), *_scene_keys(scenario)[1:])


def _guarded(doing: str) -> Callable[[Callable[..., None]], Callable[..., None]]:
    """A tab's action whose work before its event (loading a lesson, reading widgets) may raise: an unexpected
    error is logged with the tab's id and shown in the tab's status (``Faulted``), instead of dying unseen in
    viser's thread pool."""
    def wrap(action: Callable[..., None]) -> Callable[..., None]:
        @functools.wraps(action)
        def guarded(self: "Session", *args: Any, **kwargs: Any) -> None:
            try:
                action(self, *args, **kwargs)
            except Exception as error:
                self._faulted(error, doing)
        return guarded
    return wrap


def _of_state(read: Callable[[ts.TabState], Any], doc: str) -> property:
    """A read-only attribute of the session that is a part of its state."""
    return property(lambda self: read(self.state), doc=doc)


class Session:
    """The presenter of one tab: its state, its widgets, its drawing."""

    k = _of_state(lambda s: s.playback.k, "the frame shown")

    @property
    def playing(self) -> bool:
        """Is the tab playing (the player reads it)? Told once the effects of the event that changed it are
        carried out: whoever sees the end of the playback sees its last frame and its status too."""
        return self._playing

    served_at = _of_state(lambda s: s.playback.served_at, "when the player last drew a frame (monotonic s)")
    speed = _of_state(lambda s: s.playback.speed, "the playback's speed (times real time)")
    _anchor = _of_state(lambda s: (s.playback.anchor_time, s.playback.anchor_position),
                        "where the playback was (monotonic time, position) when it last started or changed speed")
    position = _of_state(lambda s: float(s.playback.k), "the playback position (iterations)")
    last = _of_state(lambda s: s.last, "the last frame of the playback (the longest run's last iteration)")
    start = _of_state(lambda s: s.start, "a dragged start pose, or None for the lesson's")
    variant = _of_state(lambda s: s.variant, "the lesson's variant shown (None: its own run)")
    error = _of_state(lambda s: s.error, "the message of the status")
    generation = _of_state(lambda s: s.generation, "counts the lessons opened in this tab")
    simulations = _of_state(lambda s: s.simulations, "the runs simulated and shown")
    follow = _of_state(lambda s: s.view.follow, "the 3D view behind the current camera")
    projector = _of_state(lambda s: s.view.projector, "text, labels and plots sized for a room")
    show_link = _of_state(lambda s: s.view.virtual_link, "draw the goal's virtual link")
    rendered_view = _of_state(lambda s: s.view.rendered_view, "the camera image rendered by the core, else schematic")
    shown_tabs = _of_state(lambda s: s.view.shown_tabs, "the image panel's tabs the page shows (None: not said)")

    def __init__(self, client: viser.ClientHandle, lesson_path: Path, player: Player | None = None):
        self.client = client
        self.tab_id = client.client_id
        #: the server's player (None: this tab plays with one of its own, stopped at ``close``)
        self._own_player = player is None
        self.player = player if player is not None else Player(lambda: [self], name=f"vsdemo-player-{self.tab_id}")
        self.lock = threading.RLock()
        self.closed = threading.Event()
        self.state = ts.TabState()
        self._playing = False
        self.lessons: list[LessonEntry] = catalogue()
        self.base: Scenario = load_scenario(lesson_path)
        #: the lesson as its file says; ``base`` is it or the variant picked (``choose_variant``)
        self.lesson_scenario: Scenario = self.base
        self.lesson_path = Path(lesson_path)
        #: is the lesson shown the one its file says (not a link's settings: ``_open``)?
        self.as_its_file_says = True
        #: the runs the state names (shown, compared, the ghost), by ``Run.id``
        self._runs: dict[int, Run] = {}
        #: the runs of an answer not dispatched yet, and when their simulation began, by the ask's serial
        self._arriving: dict[int, tuple[list[Run], float]] = {}
        #: the scenario the 3D scene was last built from, and the state's key of it
        self._built: tuple[Hashable, Scenario | None] = (None, None)
        #: this thread's events waiting for the dispatch it is in (None: it is in none)
        self._local = threading.local()
        self.frames_shown = 0
        self.last_frame_seconds = 0.0  # server time to draw one frame
        self.last_simulate_seconds = 0.0  # server time from a change to its redrawn run
        self.frame_seconds: list[float] = []  # server time of the last frames drawn (at most 200)
        self.intro: viser.NotificationHandle | None = None  # the "Start here" card of the default lesson
        #: the 3D view framed last: (preset, position, look_at, the lens it was framed for) (``_frame_view``)
        self._framed: tuple[str, np.ndarray, np.ndarray, tuple[float, float] | None] | None = None

        with self.lock, client.atomic():
            client.gui.configure_theme(show_share_button=False, control_width="large",
                                       brand_color=palette.RUN_COLORS[0])
            client.gui.set_panel_label("vsdemo: visual servoing")
            self.panel = Panel(client.gui, self.dispatch, self.lessons, self.base.title,
                               open_lesson=self.open_lesson_by_title, choose_variant=self.choose_variant)
            #: "Keep and share": the run shown as a scenario file, CSV, JSON, a picture (``share.py``)
            self.share = ShareFolder(client.gui, self.dispatch, self.apply_link)
            self.files_sent: list[str] = []  # the names of the files sent to this tab, newest last
            #: "Display": Reset view, its viewpoints, Follow the camera, Projector mode (``viewpoint.py``)
            self.view = ViewFolder(client.gui, self.dispatch)
            client.camera.on_update(lambda _: self._camera_said())
            self.image_panel = client.gui.add_panel()
            camera_tab = self.image_panel.add_tab(CAMERA_TAB, viser.Icon.CAMERA)
            features_tab = self.image_panel.add_tab(FEATURES_TAB, viser.Icon.CHART_LINE)
            processing_tab = self.image_panel.add_tab(PROCESSING_TAB, viser.Icon.PHOTO)
            basin_tab = self.image_panel.add_tab("Basin", viser.Icon.GRID_DOTS)
            with camera_tab:
                self.camera_image = client.gui.add_dropdown(
                    "Camera image", tuple(CAMERA_IMAGES.values()), initial_value=CAMERA_IMAGES["schematic"],
                    hint="The image the virtual camera takes (gray levels, with the lesson's image noise and "
                         "blur), or the target's projected outline drawn in colours")
                self.image = client.gui.add_image(np.zeros((480, 640, 3), np.uint8), label=None,
                                                  jpeg_quality=85)
                #: the same picture as its overlay primitives (SVG), shown instead when they are smaller
                self.image_svg = client.gui.add_html("", visible=False)
                #: the panel's picture last shown (as JPEG or as SVG)
                self.panel_shown: EncodedPicture | None = None
                #: the two-view readout (a rig, epipolar geometry, homography candidates), per frame
                self.two_view_text = client.gui.add_markdown("", visible=False)
                #: a planned reference's figures (the run's ``planning`` section), per run
                self.plan_text = client.gui.add_markdown("", visible=False)
                #: the virtual link's elements in words (T1, R1, ... as tagged in the 3D view)
                self.link_text = client.gui.add_markdown("", visible=False)
                self.plots = Plots(client.gui, features_tab)
            with processing_tab:
                self.processing = ProcessingTab(client.gui, lambda: self.dispatch(ts.LayerChanged()))
            with basin_tab:
                #: the convergence basin around the shown start (``basin_tab.py``)
                self.basin = BasinTab(client.gui, BasinHooks(
                    self.lock, self.closed, client, lambda: self.scenario_for(self.panel.read_setup(), self.start),
                    lambda: self.generation, self.load_start, self.panel.syncing_widgets))

            @self.camera_image.on_update
            def _(_: viser.GuiEvent) -> None:
                rendered = self.camera_image.value == CAMERA_IMAGES["rendered"]
                if rendered != self.rendered_view:  # (not the session's own write of the state's flag)
                    self.set_rendered_view(rendered)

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

    # ------------------------------------------------------------------ what the state names

    @property
    def runs(self) -> list[Run]:
        """The runs shown: the first, then the compared ones (empty: no run). (Read without the lock too: the
        runs by id first, as a new state's runs are added to them before it and the others dropped after.)"""
        by_id = self._runs
        runs = self.state.runs
        return [] if runs is None else [by_id[i] for i in runs.ids]

    @property
    def ghost(self) -> Run | None:
        """The run shown before the last change of a setting (drawn faded), or None."""
        by_id = self._runs
        ghost = self.state.ghost
        return by_id.get(ghost) if ghost is not None else None

    def _tab_shown(self, label: str) -> bool:
        return self.shown_tabs is None or label in self.shown_tabs

    # ------------------------------------------------------------------ events

    def dispatch(self, event: ts.Event) -> tuple[ts.Effect, ...]:
        """Hand ``event`` to the reducer, write the widgets that show the new state, carry out its effects (the
        session's lock held), then run the simulations asked for (outside the lock, unless this thread holds
        it) and dispatch their answers. The effects of ``event`` itself are returned; an event that comes while
        this thread is dispatching (a widget's callback) waits for that dispatch to end (and returns none)."""
        local = self._local
        if getattr(local, "waiting", None) is not None:
            local.waiting.append(event)
            return ()
        if self.closed.is_set():
            return ()
        local.waiting, asks, first = collections.deque([event]), [], None
        try:
            while local.waiting or asks:
                if local.waiting:
                    effects = self._carry_out(local.waiting.popleft(), asks)
                    first = effects if first is None else first
                else:
                    local.waiting.append(self._simulated(asks.pop(0)))
        finally:
            local.waiting = None
        return first or ()

    def _carry_out(self, event: ts.Event, asks: list[ts.Simulate]) -> tuple[ts.Effect, ...]:
        """One event: the state reduced, the widgets written, the effects carried out but the simulations (added
        to ``asks``); an unexpected error becomes ``Faulted``."""
        started = None
        with self.lock:
            if isinstance(event, ts.Simulated):
                runs, started = self._arriving.pop(event.serial, ([], None))
                self._runs.update((run.id, run) for run in runs)
            effects: tuple[ts.Effect, ...] = ()
            try:
                old = self.state
                self.state, effects = ts.reduce(old, event)
                asks.extend(e for e in effects if isinstance(e, ts.Simulate))
                self._sync_widgets(old, self.state)
                for effect in effects:
                    self._do(effect)
            except Exception as error:
                self._faulted(error, DOING.get(type(event), "drawing"))
            wanted = set(self.state.runs.ids if self.state.runs is not None else ()) | {self.state.ghost}
            self._runs = {i: run for i, run in self._runs.items() if i in wanted}
            self._playing = self.state.playback.playing
            if isinstance(event, ts.Simulated) and started is not None and self.state.runs is not None:
                self.last_simulate_seconds = time.perf_counter() - started
            return effects

    def _faulted(self, error: BaseException, doing: str) -> None:
        """An unexpected error in this tab: logged with the tab's id, shown in its status (``Faulted``); the tab
        stays usable."""
        with self.lock:
            self.state, effects = ts.reduce(self.state, ts.Faulted(self._fault_words(error, doing)))
            self._playing = False
            for effect in effects:
                try:
                    self._do(effect)
                except Exception:  # the status itself cannot be drawn: the log has it
                    LOG.exception("tab %s: the status could not be shown", self.tab_id)

    def _fault_words(self, error: BaseException, doing: str) -> str:
        LOG.error("tab %s: %s: %s", self.tab_id, doing, error, exc_info=error)
        return (f"vsdemo failed while {doing} ({type(error).__name__}: {error}); this tab still works: press Play "
                "or change a setting to go on")

    def _sync_widgets(self, old: ts.TabState, new: ts.TabState) -> None:
        """The widgets that show a part of the state the state changed otherwise than through them (a lesson
        opened: its camera image, its virtual link)."""
        if new.view.rendered_view != old.view.rendered_view:
            label = CAMERA_IMAGES["rendered" if new.view.rendered_view else "schematic"]
            if self.camera_image.value != label:
                self.camera_image.value = label
        if new.view.virtual_link != self.panel.virtual_link.value:
            with self.panel.syncing_widgets():
                self.panel.virtual_link.value = new.view.virtual_link

    def _do(self, effect: ts.Effect) -> None:
        """Carry out one effect of the reducer (the lock held), reading the new state."""
        if isinstance(effect, ts.Draw):
            self._show(effect.k, plots=effect.plots, processing=effect.processing, images=effect.images)
        elif isinstance(effect, ts.ShowStatus):
            self._show_status()
        elif isinstance(effect, ts.ShowRuns):
            self._show_runs()
        elif isinstance(effect, ts.ShowBusy):
            self._show_busy()
        elif isinstance(effect, ts.BuildScene):
            with self.client.atomic():
                self._build_scene()
        elif isinstance(effect, ts.ShowLesson):
            self._show_lesson(effect.name)
        elif isinstance(effect, ts.ShowLinks):
            with self.client.atomic():
                self._show_links()
        elif isinstance(effect, ts.ShowProcessing):
            self._show_processing(effect.k)
        elif isinstance(effect, ts.ShowTabs):
            self._show_tabs(effect.k, effect.tabs)
        elif isinstance(effect, ts.Follow):
            self._follow(effect.k)
        elif isinstance(effect, ts.FrameView):
            self._frame_view(effect.preset)
        elif isinstance(effect, ts.ApplyProjector):
            self._apply_projector(effect.on)
        elif isinstance(effect, ts.FoldPanels):
            with self.client.atomic():
                self.panel.fold(effect.folded, self.projector)
                self.plots.fold(effect.folded)
        elif isinstance(effect, ts.MoveStart):
            start = self.base.cMo if effect.pose is None else pose_from_vector(effect.pose)
            self.scene.move_start(views.start_gizmo_pose(self.base, start))
        elif isinstance(effect, ts.WakePlayer):
            self.player.wake()
        elif isinstance(effect, ts.SendFile):
            self._send_file(effect.kind, effect.k)
        elif not isinstance(effect, ts.Simulate):  # (run by ``dispatch``, once the effects are carried out)
            raise TypeError(f"the session cannot carry out {effect!r}")

    def _send_file(self, kind: str, k: int) -> None:
        shown = Shown(self.lesson_scenario.title, self.lesson_path.name, self.variant, tuple(self.runs), k,
                      self.plots.curves, self.panel_picture)
        try:
            name, content = make_file(kind, shown)
        except ValueError as error:  # a file that cannot be made (a PNG encoder's failure): the status says so
            self.dispatch(ts.Refused(str(error)))
            return
        self.client.send_file_download(name, content, save_immediately=True)
        self.files_sent.append(name)

    # ------------------------------------------------------------------ lessons and settings

    @_guarded("opening a lesson")
    def open_lesson_by_title(self, title: str) -> None:
        entry = next((e for e in self.lessons if e.title == title), None)
        path = entry.path if entry is not None else self.lesson_path
        try:
            scenario = load_scenario(path)
        except ScenarioError as error:
            self.dispatch(ts.Refused(error_message(error)))
            return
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
        except (ScenarioError, ValueError) as error:
            words = error_message(error) if isinstance(error, ScenarioError) else str(error)
            self.dispatch(ts.Refused(f"this link cannot be opened: {words}"))
            return
        file_scenario = load_scenario(entry.path)
        variant = link_variant(file_scenario, scenario)
        with self.lock:
            if as_run(scenario) == as_run(file_scenario):  # the lesson as its file says (?lesson=NAME alone)
                self._open(file_scenario, entry.path, link=query)
            elif variant is None:
                self._open(scenario, entry.path, file_scenario, link=query)
            else:  # the link of a variant's run: the lesson, then that variant, named in the Variant box
                self._open(file_scenario, entry.path, link=query)
                with self.panel.syncing_widgets():
                    self.panel.variant.value = self.panel.variants[variant]
                self.choose_variant(variant)
            if self.panel.lesson.value != scenario.title:
                with self.panel.syncing_widgets():
                    self.panel.lesson.value = scenario.title

    def _open(self, scenario: Scenario, path: Path, file_scenario: Scenario | None = None,
              link: str | None = None) -> None:
        """A new lesson (``file_scenario``: the lesson as its file says, when ``scenario`` is it with a link's
        settings): what it offers and its settings in the Setup folder, then ``LessonOpened`` with them."""
        with self.lock, self.client.atomic():
            self.base, self.lesson_scenario, self.lesson_path = scenario, scenario, Path(path)
            # what a link's settings are counted from: the lesson's file as the Setup folder writes it
            file_scenario = scenario if file_scenario is None else file_scenario
            self.as_its_file_says = file_scenario is scenario
            self.link_reference = scenario_for(file_scenario, Setup.from_scenario(file_scenario), None)
            self.panel.set_lesson(scenario)
            self.panel.write_setup(Setup.from_scenario(scenario))
            # measured features: the learner sees the image they are measured on; else the coloured outline; a
            # lesson that asks for it ([lesson] show = ["virtual_link"]) opens with its goal's link drawn
            self.dispatch(ts.LessonOpened(Path(path).stem, self.panel.settings(), scene=_scene_key(scenario, scenario),
                                          rendered_view=scenario.measurement.source == "image",
                                          virtual_link="virtual_link" in scenario.lesson.show, link=link))

    def _show_lesson(self, name: str) -> None:
        """What the lesson shows besides its runs: its first-visit card, its text, its Basin tab."""
        if self.intro is not None:  # the first-visit card belongs to the default lesson
            self.intro.remove()
            self.intro = None
        if name == DEFAULT_LESSON:  # where things are, what to do
            self.intro = self.client.add_notification(INTRO_TITLE, INTRO, with_close_button=True)
        with self.client.atomic():
            self.two_view_text.visible = two_views.has_readout(self.base)
            self.two_view_text.content = ""  # the old lesson's words must not stay if this one cannot run
            self.panel.show_lesson(self.base.title, self.base)
            self.basin.set_lesson(self.base, name)  # a running sweep of the old lesson is dropped

    def _build_scene(self) -> None:
        """The scene from scratch: world, target, goal, start (robots come with the runs), for the runs shown
        (a setting moved the goal...), else the scene built last again (projector mode), else the lesson's."""
        key, built = self._built
        scenario = self.runs[0].scenario if self.runs else built if key == self.state.scene and built is not None \
            else self.base
        camera = scenario.camera
        wMc_goal = views.goal_camera_pose(scenario)  # for a rig, its left camera
        start = scenario.cMo if self.start is None else pose_from_vector(self.start)  # a start dragged before
        moves = moving(scenario)  # the platform's registry says what the run moves
        self.scene.build(views.scene_geometry(scenario.target.build(), viewer=wMc_goal[:3, 3]),
                         camera.vertical_fov, camera.aspect, wMc_goal,
                         views.start_gizmo_pose(scenario, start), rig=two_views.rig(scenario),
                         fixed_camera=moves == "target", tracking=moves == "camera and target")
        self.robots.forget()  # the reset took the robots with it
        self._built = (self.state.scene, scenario)

    @_guarded("choosing a variant")
    def choose_variant(self, name: str | None) -> None:
        """Show the lesson's variant ``name`` (None: the lesson's own run): its settings in the Setup folder, its
        run (from the dragged start, if any), compared with the second run still picked."""
        with self.lock:
            try:
                base = self.lesson_scenario if name is None else self.lesson_scenario.variant(name)
            except ScenarioError as error:
                self.dispatch(ts.Refused(error_message(error)))
                return
            rebuild = _scene_keys(base) != _scene_keys(self.base)  # another target, goal, start or camera
            self.base = base
            with self.client.atomic():
                # the feature types the variant's target can take (a variant may change the target)
                self.panel.set_target_kind(base.target.kind, points_only=base.task_points is not None)
                self.panel.write_setup(Setup.from_scenario(base), keep_comparison=True)
                scene = _scene_key(base, base) if rebuild else None
                self.dispatch(ts.VariantChosen(name, self.panel.settings(), scene))

    def frame_view(self, preset: str = "whole") -> None:
        """Point the tab's 3D view at the run shown from ``preset`` (``views.VIEWPOINTS``)."""
        self.dispatch(ts.ResetView(preset))

    def _frame_view(self, preset: str) -> None:
        """The 3D view on the run shown from ``preset``: the lesson's target, goal and start, the first run's
        camera path, a moving target's path and a planned path (the core says from where:
        ``views.run_viewpoint``; a robot's whole run upright, ``views.robots.robot_viewpoint``)."""
        run = self.runs[0] if self.runs else None
        scenario = run.scenario if run is not None else self.base
        drawing = run.robot if run is not None else None  # a robot run's URDF and joints
        lens = self._lens()  # a narrow 3D view (projector mode's, between two panels) frames from farther
        if drawing is not None and preset == "whole":
            position, look_at, up = robot_viewpoint(run.scenario, drawing, lens=lens, path=run.path)
        else:
            path = also = direction = None
            if run is not None:
                path = run.path
                others = [p for p in (run.target_path, run.planned.path if run.planned is not None else None)
                          if p is not None]
                also = np.vstack(others) if others else None
                direction = run.planned.view_direction if run.planned is not None else None
            up = drawing.up if drawing is not None else None
            position, look_at, up = views.run_viewpoint(scenario, preset, path, also, up, direction, lens=lens)
        camera = self.client.camera
        camera.up_direction = tuple(float(v) for v in up)
        camera.position = tuple(float(v) for v in position)
        camera.look_at = tuple(float(v) for v in look_at)
        self._framed = (preset, np.asarray(position, float), np.asarray(look_at, float), lens)
        self.basin.reframe(position, look_at, up)  # a map shown stays in the bottom right of the new view

    def _lens(self) -> tuple[float, float] | None:
        """The tab's 3D view: (vertical field of view, rad; its canvas's width / height), or None before the
        browser has said."""
        camera = self.client.camera
        try:
            return float(camera.fov), float(camera.aspect)
        except (AssertionError, ZeroDivisionError):  # viser: no camera message from this tab yet
            return None

    def _camera_said(self) -> None:
        """The browser sent its 3D view: when its canvas changed shape (projector mode's panels, a window
        resized) since the view was framed and nobody moved the view since, frame it again for the new shape."""
        framed = self._framed
        lens = self._lens()
        if framed is None or lens is None or self.follow or self.closed.is_set():
            return
        preset, position, look_at, framed_lens = framed
        if framed_lens is not None and abs(lens[1] / framed_lens[1] - 1.0) < REFRAME_ASPECT_CHANGE:
            return
        camera = self.client.camera
        reach = max(float(np.linalg.norm(position - look_at)), 1e-6)
        if (np.linalg.norm(np.asarray(camera.position) - position) > 1e-3 * reach
                or np.linalg.norm(np.asarray(camera.look_at) - look_at) > 1e-3 * reach):
            return  # the student turned the view: theirs
        self.dispatch(ts.ResetView(preset))

    def set_projector(self, on: bool) -> None:
        """Projector mode (True): every text of the page, the 3D view's labels and the plots' axes
        ``PROJECTOR_SCALE`` times larger, the side panels wider; the scene and the plots drawn again."""
        self.dispatch(ts.SetProjector(bool(on)))

    def _apply_projector(self, on: bool) -> None:
        scale = PROJECTOR_SCALE if on else 1.0
        if on and self.intro is not None:  # the first-visit card would sit over the projected scene
            self.intro.remove()
            self.intro = None
        with self.client.atomic():
            self.style.content = PROJECTOR_STYLE if on else ""
            self._size_panels()
            self.scene.scene.label_scale = scale
            self.plots.text_scale = scale

    def _size_panels(self) -> None:
        left, right = PANEL_WIDTHS["projector" if self.projector else "normal"]
        self.client.gui.main_panel.set_width(left)
        self.image_panel.set_width(right)

    def set_follow(self, follow: bool) -> None:
        """Keep the 3D view behind the current camera (True), or leave it where it is."""
        self.dispatch(ts.SetFollow(bool(follow)))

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
        """A Setup widget or the comparison changed: re-simulate (coalesced); a value a widget does not offer
        is refused."""
        self.panel.setup_changed()

    def reset_start(self) -> None:
        self.dispatch(ts.StartReset())

    @_guarded("loading a start")
    def load_start(self, start: tuple[float, ...]) -> None:
        """Start the main run from ``start`` (``start.cMo``: m, deg), as if the start camera were dragged there
        (the Basin tab's "Load this start")."""
        self.dispatch(ts.StartLoaded(tuple(float(v) for v in start)))

    @_guarded("moving the start")
    def _start_moved(self, wxyz: np.ndarray, position: np.ndarray, phase: str) -> None:
        """The start gizmo moved (the start camera, or the target's start eye-to-hand); the scenario wants
        cMo as [t (m), theta-u (deg)]."""
        with self.lock:
            base, generation = self.base, self.generation
        cMo = views.start_from_gizmo(base, matrix_from_wxyz_position(wxyz, position))
        self.dispatch(ts.StartDragged(tuple(float(v) for v in pose_to_vector(cMo)),
                                      phase if phase in ts.DRAG_PHASES else "update", generation))

    def _simulated(self, ask: ts.Simulate) -> ts.Event:
        """Run the scenario (and the comparison) ``ask`` says; the answer to dispatch. Its scenarios are made
        with the lock held, its runs simulated without it."""
        started = time.perf_counter()
        try:
            with self.lock:
                if ask.epoch != self.state.epoch or self.closed.is_set():  # its answer would be dropped
                    return ts.SimulationFailed(ask.serial, "no longer shown")
                setup, compared = ask.settings[SETUP_KEY]
                base = self.base
                scenario = scenario_for(base, setup, ask.start)
                _refuse_in_the_app(scenario)
                wanted = [(self._run_label(scenario, setup, ask.variant), scenario)]
                for label, change in compared:
                    change = dict(change)
                    if VARIANT_KEY in change:  # one of the lesson's variants, as the lesson sets it, from the start
                        second = with_start(self.lesson_scenario.variant(str(change[VARIANT_KEY])), ask.start)
                        second_label = label
                        if second_label == wanted[0][0]:
                            second_label += " (as the lesson sets it)"
                    else:
                        second = scenario.with_overrides(change)
                        second_label = run_label(second)
                        if second_label in [name for name, _ in wanted]:  # a setting the label does not name: say which
                            second_label += " (same settings)" if second.raw == scenario.raw else f" ({label})"
                    _refuse_in_the_app(second)
                    wanted.append((second_label, second))
                scene = _scene_key(base, scenario)  # a lesson control moved the goal, ...: another scene
            runs = [_shared_run(label, s) for label, s in wanted]
        except ScenarioError as error:
            return ts.SimulationFailed(ask.serial, error_message(error))
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as error:  # the core refused: say so, keep going
            return ts.SimulationFailed(ask.serial, f"this setting cannot be simulated: {error}")
        except Exception as error:
            return ts.SimulationFailed(ask.serial, self._fault_words(error, "simulating the run"), fault=True)
        try:
            shown = ts.Runs(tuple(run.id for run in runs), max(int(run.result.iterations) for run in runs),
                            runs[0].result.dt, frames_module.scenario_key("", runs[0].scenario))
        except Exception as error:  # (an answer it is: else the tab would wait for it for ever)
            return ts.SimulationFailed(ask.serial, self._fault_words(error, "simulating the run"), fault=True)
        with self.lock:
            self._arriving[ask.serial] = (runs, started)
        return ts.Simulated(ask.serial, shown, time.monotonic(), scene)

    def _show_runs(self) -> None:
        """Draw the new runs: their paths, robots, target paths and plans, the ghost, the virtual links, the
        plots, the link of the settings shown."""
        runs, ghost = self.runs, self.ghost
        # the camera image can be the core's render only when every run's camera can be rendered
        self.camera_image.disabled = not all(run.drawing.renders for run in runs)
        first = runs[0]
        with self.client.atomic():
            self.scene.show_runs([run.path for run in runs], [run.lMr for run in runs])
            self.robots.show_runs([run.robot for run in runs],
                                  robot_floor(first.scenario, first.robot) if first.robot is not None else None)
            if first.robot is not None:  # "start" above "goal" (or below) along the robot's up
                self.scene.place_labels(first.robot.up)
            if self.scene.world_floor is not None:
                self.scene.world_floor.visible = not self.robots.drawn
            self.scene.show_target_paths([run.target_path if r == 0 or not _same_path(run, first) else None
                                          for r, run in enumerate(runs)])
            self.scene.show_plans([run.planned for run in runs])
            self.scene.show_ghost(ghost.path if ghost is not None else None)
            self._show_links()
            plan = first.planned
            self.plan_text.visible = plan is not None and bool(plan.readout)
            self.plan_text.content = plan.readout if plan is not None else ""
            self.panel.figures.content = figures_html([(run.label, run.figures) for run in runs])
            self.plots.show_runs([run.result for run in runs], [run.label for run in runs],
                                 [run.robot for run in runs], [run.depth for run in runs],
                                 ghost=ghost.result if ghost is not None else None)
        sets, unsets = export.setting_changes(self.link_reference, first.scenario)
        self.share.show_link(export.link_query(self.lesson_path.stem, sets, unsets))

    def _show_busy(self) -> None:
        """Say that the run is being simulated again (a fast one replaces these words before they are sent: a
        message window is 1/60 s; a slow one, a measured-image run of seconds, shows them meanwhile)."""
        self.panel.status.content = status_html([], "simulating the run again with the new settings…", None, ())
        self.client.flush()

    def _run_label(self, scenario: Scenario, setup: Setup, variant: str | None) -> str:
        """The shown run's name: the variant's label (saying when the Setup folder changed it), the label of the
        variant that changes nothing for the lesson's own run (scara-four-schemes' D), or its law."""
        if variant is None:
            variant = self.lesson_scenario.lesson.own_variant if self.as_its_file_says else None
            if variant is None or setup != Setup.from_scenario(self.base):
                return run_label(scenario)
        label = self.lesson_scenario.lesson.variants[variant][0]
        return label if setup == Setup.from_scenario(self.base) else f"{label} (Setup changed)"

    # ------------------------------------------------------------------ playback

    def play(self) -> None:
        self.dispatch(ts.Play(time.monotonic()))

    def pause(self) -> None:
        self.dispatch(ts.Pause())

    def step(self) -> None:
        self.dispatch(ts.Step())

    def rewind(self) -> None:
        self.dispatch(ts.Rewind())

    def seek(self, k: int) -> None:
        self.dispatch(ts.Seek(int(k)))

    def set_speed(self, speed: float) -> None:
        self.dispatch(ts.SetSpeed(speed, time.monotonic()))

    def set_virtual_link(self, shown: bool) -> None:
        """Draw the goal's virtual link of every run (True) or none."""
        self.dispatch(ts.SetVirtualLink(bool(shown)))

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

    def set_rendered_view(self, rendered: bool) -> None:
        """Show the rendered camera image (True) or the schematic one, on the frustums and in the panel."""
        self.dispatch(ts.SetRenderedView(bool(rendered)))

    def set_shown_tabs(self, labels: str) -> None:
        """The page shows these tabs of the image panel (labels joined by ``|``: ``page_script.py``). A hidden
        tab is not drawn frame by frame; a tab that comes into view is drawn at the frame shown."""
        self.dispatch(ts.TabsShown(shown_tabs(labels)))

    def _show_tabs(self, k: int, tabs: frozenset[str]) -> None:
        if CAMERA_TAB in tabs:
            self._show_panel(self._panel(k, [run.frame(k) for run in self.runs]))
        if tabs & PLOT_TABS:
            self.plots.show_until(k)
        if PROCESSING_TAB in tabs:
            self._show_processing(k)

    def backlog(self) -> int:
        """Messages waiting in this tab's viser buffer (its connection is behind when they pile up)."""
        try:
            return len(self.client._websock_connection.get_message_buffer().message_from_id)
        except AttributeError:  # another viser: no throttling
            return 0

    def play_frame(self, now: float, pace: Pace = CALM) -> bool:
        """The player's call: show the frame due at ``now`` (images, plots and the processing layer as often as
        ``pace`` says; all of them at the last frame). False when there was nothing new to show, or it could
        not be drawn (this tab's playback then stops, its status says why)."""
        with self.lock:
            if not self.state.playback.playing or self.closed.is_set():
                return False
            drawn = any(isinstance(effect, ts.Draw) for effect in self.dispatch(ts.Tick(now, pace)))
            return drawn and not self.state.fault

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
        frames = [run.frame(k) for run in self.runs]
        first, f0 = self.runs[0], frames[0]
        # the images first, outside the atomic block: the tab's messages are held back only while they are sent
        if images:  # drawn and encoded once per run and frame, for every tab that shows them
            camera_images: list[EncodedPicture | None] = [self._camera_picture(run, f, r)
                                                          for r, (run, f) in enumerate(zip(self.runs, frames))]
            panel = self._panel(k, frames) if self._tab_shown(CAMERA_TAB) else None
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
                self._show_panel(panel)
            two_views.show(self.two_view_text, self.scene, first, f0)
            self.panel.show_timeline(k, self.last, first.scenario.start)
            self._show_status()
            self._follow(k)
            if plots and any(self._tab_shown(tab) for tab in PLOT_TABS):
                self.plots.show_until(k)
        if processing and self._tab_shown(PROCESSING_TAB):
            with self.client.atomic():
                self._show_processing(k)
        self.frames_shown += 1
        self.last_frame_seconds = time.perf_counter() - started
        self.frame_seconds = self.frame_seconds[-199:] + [self.last_frame_seconds]

    def _panel(self, k: int, frames: list[int]) -> EncodedPicture:
        """The image panel's picture at frame k, drawn and encoded once for every tab that shows these runs."""
        return self.runs[0].picture(("panel", tuple(run.id for run in self.runs[1:]), k, self.last, self.rendered_view),
                                    lambda: self.panel_picture(k, frames), frames_module.jpeg_quality(self.image),
                                    lambda: self.panel_svg(k, frames))

    def _show_panel(self, picture: EncodedPicture) -> None:
        """The panel's picture as its overlay primitives or as its JPEG, whichever is smaller (``frames.py``):
        one of the two widgets shows it, the other is hidden and keeps what it had."""
        svg = picture.goes_as_svg
        if svg:
            if self.image_svg.content is not picture.svg:
                self.image_svg.content = picture.svg
        else:
            frames_module.show_picture(self.image, picture)
        if self.image_svg.visible != svg:
            self.image_svg.visible = svg
        if self.image.visible == svg:
            self.image.visible = not svg
        self.panel_shown = picture

    def panel_svg(self, k: int, frames: list[int] | None = None) -> str | None:
        """The image panel's schematic picture at frame k as SVG in an HTML element; None for a picture that is
        a photograph (the rendered view) or a two-view lesson's own picture."""
        frames = [run.frame(k) for run in self.runs] if frames is None else frames
        if self.rendered_view or two_views.panel_image(self.runs, frames, k, self.last) is not None:
            return None
        svg = image_view.image_view_svg(self._view_frame(k, frames))
        return f'<div id="{PANEL_SVG_ID}" style="line-height:0">{svg}</div>'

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

    def _camera_picture(self, run: Run, f: int, r: int) -> EncodedPicture:
        """Run r's camera image at frame f as its frustum shows it, drawn and encoded once for every tab."""
        quality = frames_module.jpeg_quality(self.scene.cameras[r]) if r < len(self.scene.cameras) else None
        return run.picture(("camera", f, self.rendered_view), lambda: self._camera_image(run, f), quality)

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
                statuses.append((run.label if comparing else "", run.status(run.frame(self.k))))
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
        if error and self.runs and not self.state.fault:  # a refused setting: what the scene still shows
            error += " (the scene shows the last run that could be simulated)"
        self.panel.status.content = status_html(statuses, readout, error, notes, playing=self.state.playback.playing)

    # ------------------------------------------------------------------ end

    def close(self) -> None:
        """The tab closed: it plays no more, its sweep is dropped, its runs let go (the client's handles die
        with the connection)."""
        self.closed.set()
        with self.lock:
            self.state = replace(self.state, runs=None, ghost=None,
                                 playback=replace(self.state.playback, k=0, playing=False))
            self._playing = False
            self.basin.token += 1  # a running sweep is dropped
            self._runs, self._arriving = {}, {}
        if self._own_player:
            self.player.stop()


def _shared_run(label: str, scenario: Scenario) -> Run:
    """The run of ``scenario`` labelled ``label``: simulated by the first tab that asks, shared by the others
    (``frames.RUNS``)."""
    return frames_module.RUNS.get(label, scenario, lambda: Run(label, scenario, simulate(scenario)))


def as_run(scenario: Scenario) -> dict:
    """A scenario as the tab simulates it, the Setup folder's values written in, as its TOML reads back: two
    scenarios give the same run when these are equal (the same tables and values, in any order)."""
    return tomllib.loads(export.scenario_toml(scenario_for(scenario, Setup.from_scenario(scenario), None)))


def link_variant(lesson: Scenario, linked: Scenario) -> str | None:
    """The variant of ``lesson`` whose run a link's scenario ``linked`` is (``as_run``), else None (the lesson's
    own run, or settings of the link's own)."""
    shown = as_run(linked)
    for name, (_, changes) in lesson.lesson.variants.items():
        if changes:
            try:
                if as_run(lesson.variant(name)) == shown:
                    return name
            except ScenarioError:
                continue
    return None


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
