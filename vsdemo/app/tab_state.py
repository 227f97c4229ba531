"""One tab's state as a value, and what each event does to it: a tab's behaviour without a browser or a thread.

A tab's ``Session`` (``session.py``) is its presenter: it draws; this module decides, pure: ``TabState`` (the
lesson and the variant shown, the settings, the start pose, the runs by their identities, the frame shown and
the playback clock, the view flags, the error shown, the simulation asked for and whether another waits), the
events that happen to a tab (a button, a widget, a tick of the player's clock, a drag of the start camera, a
lesson opened, a simulation answered) and ``reduce(state, event)``, which returns the next state and the effects
to carry out (simulate these settings, draw frame k, draw the status, ...). The presenter (``Session.dispatch``)
writes the widgets that show a part of the state where they differ from the new state, then carries the effects
out in order, reading the new state; it runs the simulations and answers each with ``Simulated`` or
``SimulationFailed``. (The Setup folder's widgets are still where the settings are read from: the presenter
reads them into ``Settings`` when one changes, ``Panel.settings``.)

Each event does what the session's method of the same name did before the reducer (``play``, ``pause``,
``step``, ``seek``, ``set_speed``, ``play_frame``, ``setup_changed``, ``_request``, ``_simulate``,
``choose_variant``, ``_open``, ``_start_moved``, ``set_follow``, ...), with the clock given: an event after
which the time matters carries the clock's reading (``Play.now``, ``SetSpeed.now``, ``Tick.now``,
``Simulated.now``), so that a test checks the playback on a clock of its own, as ``player.play_tick`` is
checked.

Playback keeps the wall clock: from its anchor (the time and the position where it last started, changed
speed or got new runs) the position due at ``now`` is ``anchor_position + speed (now - anchor_time) / dt``
iterations, clamped to 0..last (``Playback.due``). A tick draws only when that position's whole frame is not
the one shown, or when the end is reached: then the last frame is drawn with everything (images, plots, the
processing layer), playing stops and the status is drawn again (the page's script reads there that the tab no
longer plays). Otherwise a tick draws the images, the plots and the processing layer as often as the player's
``Pace`` says, on the times the state keeps of their last drawing.

Simulations go one at a time: an event that needs one (a setting, a drag of the start, a lesson opened...)
asks for it (``Simulate``) when none is in flight, else marks one as pending; the answer to the one in flight
draws its runs and, when one is pending, asks for one more, of the state's settings then: a burst of changes
(a dragged gizmo, a gain slider) costs the simulation running and one more, of the newest settings, as
``Session._request`` coalesced them. An answer to a simulation asked for another lesson, another variant or a
scene rebuilt since (its ``epoch``) is dropped. A refused setting (``SimulationFailed``) keeps the last runs and
shows its message; the next simulation that succeeds takes the message away.

Choices, where the session's behaviour is ambiguous or accidental (each said again at its rule):

- new runs are shown from their start (frame 0, as ``_simulate`` does) and, while playing, are played from
  there: the clock is anchored at (``Simulated.now``, 0). The session kept its old anchor, so its next tick
  jumped back to where the old run was;
- Play without runs plays nothing (the session set ``playing`` and kept it until runs came); a scene rebuilt
  for projector mode stops the playback (its runs are gone until the new ones come), as a new lesson and a
  variant do;
- the left arrow (``StepBack``) at frame 0 does nothing, as the page's script sends nothing there;
- a variant chosen drops the answer of a simulation still in flight for the variant before (the session
  could not have one: its lock serialised them);
- clearing the runs clears the ghost too (the session kept a ghost nobody drew until the next run);
- an unexpected error of a simulation (``SimulationFailed(fault=True)``) stops the playback and asks for
  nothing more until the next change, as the session's request loop stopped.

>>> state, effects = reduce(TabState(), LessonOpened("rotation-180", Settings.of(gain=0.5)))
>>> [type(e).__name__ for e in effects]
['BuildScene', 'ShowLesson', 'Simulate']
>>> runs = Runs((7,), last=38, dt=0.04, scenario="rotation-180, gain 0.5")
>>> state, effects = reduce(state, Simulated(effects[-1].serial, runs, now=10.0))
>>> [type(e).__name__ for e in effects]
['ShowRuns', 'Draw', 'FrameView']
>>> state, _ = reduce(state, Play(now=10.0))
>>> state, effects = reduce(state, Tick(now=10.25))  # 2x: 0.25 s of wall clock is 12.5 periods of 0.04 s
>>> state.playback.k, effects
(12, (Draw(k=12, images=True, plots=True, processing=True),))
>>> state, effects = reduce(state, Tick(now=11.0))  # 50 periods: past the last iteration, 38
>>> state.playback.k, state.playback.playing, [type(e).__name__ for e in effects]
(38, False, ['Draw', 'ShowStatus'])
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Iterator, Mapping
from dataclasses import dataclass, field, replace
from typing import Callable, Union

from .player import CALM, Pace

#: the speed a tab opens at: the Speed dropdown's "2x" (``panel.SPEEDS[panel.DEFAULT_SPEED]``; panel.py
#: imports viser, this module does not)
DEFAULT_SPEED = 2.0
#: the control period taken when there is no run (nothing plays then: it only keeps ``due`` defined)
NO_RUN_DT = 1.0
#: the phases of a drag of the start gizmo (viser's transform controls); the first one pauses the playback
DRAG_PHASES = ("start", "update", "end")
#: what a tick may redraw besides the poses, in the order of ``Playback.drawn_at`` (the fields of ``Pace``)
PACED = ("images", "plots", "processing")

#: the files "Keep and share" makes of the run shown (``share.make_file``)
FILE_KINDS = ("setup", "data", "result", "image", "plots")
#: a start pose as the scenario's ``start.cMo`` holds it: x, y, z (m), theta-u x, y, z (deg)
Pose = tuple[float, ...]


# ---------------------------------------------------------------------------------------------- the state


@dataclass(frozen=True)
class Settings(Mapping):
    """The Setup folder's and the This lesson folder's values and Compare's picks, as an immutable mapping of
    key to value (its pairs sorted by key). Each value must be hashable (a pose or a gain diagonal as a
    tuple), so that two states compare and hash by what they hold. The reducer reads no key: it hands the
    settings to ``Simulate`` as they are."""

    pairs: tuple[tuple[str, Hashable], ...] = ()

    def __post_init__(self) -> None:
        keys = [key for key, _ in self.pairs]
        if keys != sorted(set(keys)):
            raise ValueError(f"Settings: keys must be distinct and sorted, got {keys}")
        for key, value in self.pairs:
            try:
                hash(value)
            except TypeError:
                raise TypeError(f"Settings: {key} = {value!r} is not hashable (give a list as a tuple)") from None

    @classmethod
    def of(cls, values: Mapping[str, Hashable] | None = None, **more: Hashable) -> "Settings":
        """Settings from a mapping (``dataclasses.asdict`` of a ``panel.Setup``, say) and keywords."""
        return cls(tuple(sorted({**(values or {}), **more}.items())))

    def __getitem__(self, key: str) -> Hashable:
        for k, value in self.pairs:
            if k == key:
                return value
        raise KeyError(key)

    def __iter__(self) -> Iterator[str]:
        return (key for key, _ in self.pairs)

    def __len__(self) -> int:
        return len(self.pairs)

    def with_value(self, key: str, value: Hashable) -> "Settings":
        """These settings with ``key`` set to ``value`` (a key they did not hold is added)."""
        return Settings.of({**self, key: value})


@dataclass(frozen=True)
class Runs:
    """The runs shown, by what the state needs of them: their identities (``Run.id``; the first is the run
    shown, the others the compared ones), the playback's last frame (the longest run's last iteration,
    ``Session.last``), the first run's control period (the playback's time axis), and what the first run was
    simulated from (``scenario``: any hashable key of its scenario, its raw table made hashable say). Runs whose
    first ``scenario`` differs from the runs before, on the same time axis, leave the run before as the ghost."""

    ids: tuple[int, ...]
    last: int
    dt: float
    scenario: Hashable = None

    def __post_init__(self) -> None:
        if not self.ids:
            raise ValueError("Runs: at least one run")
        if not isinstance(self.last, int) or self.last < 0:
            raise ValueError(f"Runs: last must be a whole number >= 0, got {self.last!r}")
        if not (math.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f"Runs: dt must be a finite period > 0, got {self.dt!r}")


@dataclass(frozen=True)
class Playback:
    """The frame shown and the clock it plays on. ``anchor_time`` and ``anchor_position`` (iterations,
    fractional) are where the playback last started, changed speed or got new runs; ``served_at`` is when a
    tick last drew a frame (the player serves the tab served longest ago first); ``drawn_at`` when a tick
    last drew the camera images, the plots and the processing layer (``PACED``), which a busy player draws
    less often than the poses."""

    k: int = 0
    playing: bool = False
    speed: float = DEFAULT_SPEED
    anchor_time: float = 0.0
    anchor_position: float = 0.0
    served_at: float = 0.0
    drawn_at: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.speed) and self.speed > 0):
            raise ValueError(f"Playback: speed must be a finite factor > 0, got {self.speed!r}")

    def due(self, now: float, dt: float, last: int) -> float:
        """The position (iterations) the wall clock says is due at ``now``, within 0..last (a clock read before
        the anchor gives 0: the session's ``_due`` left that to ``_show``'s clamp)."""
        position = self.anchor_position + self.speed * (now - self.anchor_time) / dt
        return min(max(position, 0.0), float(last))


@dataclass(frozen=True)
class View:
    """The tab's view flags: the 3D view behind the current camera ("Follow the camera"), projector mode, the
    goal's virtual link drawn ("Virtual link"), the camera image rendered by the core (else schematic), and
    the image panel's tabs the page shows (by label; None until the page's script has said: then all are
    drawn). A tab not shown is not drawn frame by frame."""

    follow: bool = False
    projector: bool = False
    #: projector mode shows what a lecture needs (``folded``) until "Show every setting" is ticked (key F)
    unfolded: bool = False
    virtual_link: bool = False
    rendered_view: bool = False
    shown_tabs: frozenset[str] | None = None

    @property
    def folded(self) -> bool:
        """Do the panels show only what a lecture needs: the lesson's controls, the status, the playback, the
        camera image and the error plot (projector mode, not unfolded)?"""
        return self.projector and not self.unfolded


@dataclass(frozen=True)
class Simulation:
    """The tab's simulations: the one asked for and not answered yet, whether a change came while it ran (one
    more is asked for when it is answered), and the serial of the last one asked for (each ``Simulate``
    gets the next)."""

    in_flight: "Simulate | None" = None
    pending: bool = False
    serial: int = 0


@dataclass(frozen=True)
class TabState:
    """Everything a tab shows that is not drawing, as one value.

    ``lesson`` is the lesson's name (its file's stem) and ``variant`` the variant shown (None: the lesson's own
    run); ``settings`` what the Setup and This lesson folders hold; ``start`` a start pose dragged, loaded or
    typed (None: the lesson's own); ``scene`` a key of what the 3D scene was built from (the presenter's: a
    lesson control that moves the goal changes it, and the runs then come into a scene built again); ``runs``
    the runs shown (None: no run, its status says why); ``ghost`` the id of the run shown before the last change
    of a setting, drawn faded; ``error`` the message in the status (``fault``: an unexpected error, cleared by
    the next action, rather than a refused setting); ``generation`` counts the lessons opened (a drag tagged with
    an older one is dropped), ``epoch`` the times the runs' base changed (a lesson, a variant, a scene built
    again: answers asked for before are dropped); ``frame_whole``: frame the 3D view on the whole run when the
    lesson's first answer comes; ``simulations`` counts the runs simulated and shown."""

    lesson: str = ""
    variant: str | None = None
    settings: Settings = field(default_factory=Settings)
    start: Pose | None = None
    scene: Hashable = None
    runs: Runs | None = None
    ghost: int | None = None
    playback: Playback = field(default_factory=Playback)
    view: View = field(default_factory=View)
    error: str | None = None
    fault: bool = False
    simulation: Simulation = field(default_factory=Simulation)
    generation: int = 0
    epoch: int = 0
    frame_whole: bool = False
    simulations: int = 0

    @property
    def last(self) -> int:
        """The playback's last frame (0 without runs)."""
        return self.runs.last if self.runs is not None else 0

    @property
    def dt(self) -> float:
        """The playback's control period (s)."""
        return self.runs.dt if self.runs is not None else NO_RUN_DT


def problems(state: TabState) -> list[str]:
    """What is wrong with ``state``, in words (empty: a valid state). Every state ``reduce`` returns from a
    valid one is valid; the tests check it on random sequences of events."""
    found = []
    pb, sim = state.playback, state.simulation
    if not (isinstance(pb.k, int) and 0 <= pb.k <= state.last):
        found.append(f"frame {pb.k!r} outside 0..{state.last}")
    if pb.playing and state.runs is None:
        found.append("playing without runs")
    if sim.pending and sim.in_flight is None:
        found.append("a simulation pending while none is in flight")
    if sim.in_flight is not None and sim.in_flight.serial != sim.serial:
        found.append(f"the simulation in flight is #{sim.in_flight.serial}, the last asked for #{sim.serial}")
    if state.ghost is not None and state.runs is None:  # (it may be a compared run: runs are shared by scenario)
        found.append(f"ghost {state.ghost} without runs")
    if state.fault and state.error is None:
        found.append("a fault without its message")
    if state.start is not None and len(state.start) != 6:
        found.append(f"start pose of {len(state.start)} numbers, not 6")
    return found


# ---------------------------------------------------------------------------------------------- events


@dataclass(frozen=True)
class Play:
    """Play pressed (or Space) at ``now`` on the player's clock."""

    now: float


@dataclass(frozen=True)
class Pause:
    """Pause pressed."""


@dataclass(frozen=True)
class Step:
    """Step pressed (or the right arrow): one iteration on."""


@dataclass(frozen=True)
class StepBack:
    """The left arrow: one iteration back (the page's script types k - 1 in the Iteration box)."""


@dataclass(frozen=True)
class Rewind:
    """Reset pressed (or R): back to the start of the run."""


@dataclass(frozen=True)
class Seek:
    """The Iteration slider moved to ``k``."""

    k: int


@dataclass(frozen=True)
class SetSpeed:
    """The Speed dropdown changed to ``speed`` (times real time) at ``now``."""

    speed: float
    now: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.speed) and self.speed > 0):
            raise ValueError(f"SetSpeed: speed must be a finite factor > 0, got {self.speed!r}")


@dataclass(frozen=True)
class Tick:
    """The player's tick reaches this tab at ``now``, drawing at ``pace`` (``player.CALM`` or ``BUSY``)."""

    now: float
    pace: Pace = CALM


@dataclass(frozen=True)
class SettingChanged:
    """A widget of the Setup or the This lesson folder, or of Compare, now holds ``value``."""

    key: str
    value: Hashable


@dataclass(frozen=True)
class StartDragged:
    """The start gizmo moved to ``pose`` (``start.cMo``: the presenter turns the gizmo's pose into the
    scenario's start, ``views.start_from_gizmo``) in the drag's ``phase``; ``generation``, when given, is
    the lesson the drag began in (``TabState.generation``)."""

    pose: Pose
    phase: str = "update"
    generation: int | None = None


@dataclass(frozen=True)
class StartLoaded:
    """A start put in from elsewhere, as if dragged there: the Basin tab's cell, the start pose's boxes."""

    pose: Pose


@dataclass(frozen=True)
class StartReset:
    """"Reset start pose": back to the lesson's start."""


@dataclass(frozen=True)
class LessonOpened:
    """A lesson opened: picked by title, or from a page link (``link``: its query, ``?lesson=NAME&set=...``).
    The presenter loads it and says what it opens with: its settings (the Setup folder from its scenario,
    Compare off), its scene's key, whether its camera image is the rendered one (features measured in the
    image) and whether it draws its virtual link (``[lesson] show``). A lesson or a link that cannot be
    loaded is ``Refused``."""

    name: str
    settings: Settings
    scene: Hashable = None
    rendered_view: bool = False
    virtual_link: bool = False
    link: str | None = None


@dataclass(frozen=True)
class VariantChosen:
    """The Variant picker: the lesson's variant ``name`` (None: the lesson's own run), with the settings the
    Setup folder then holds (the variant's, the comparison kept when still on offer) and its scene's key (a
    variant with another target, goal or camera builds the scene again; None: the scene shown). A variant
    that cannot be built is ``Refused``."""

    name: str | None
    settings: Settings
    scene: Hashable = None


@dataclass(frozen=True)
class Simulated:
    """The simulation ``serial`` answered, at ``now``, with ``runs``; ``scene``: the key of the scene those
    runs need (another one than the state's: the scene is built again before they are drawn; None: the scene
    shown)."""

    serial: int
    runs: Runs
    now: float
    scene: Hashable = None


@dataclass(frozen=True)
class SimulationFailed:
    """The simulation ``serial`` refused its settings (``message``: the status's words); ``fault``: it raised
    an unexpected error instead (the message is then the fault's words)."""

    serial: int
    message: str
    fault: bool = False


@dataclass(frozen=True)
class Refused:
    """A value refused before it changed anything (a client's value a widget does not offer, a lesson or a
    link that cannot be opened, a variant that cannot be built): its message in the status."""

    message: str


@dataclass(frozen=True)
class Faulted:
    """An unexpected error while carrying out an effect (drawing a frame, say): logged by the presenter,
    shown in the status; the tab stops playing and goes on at its next action."""

    message: str


@dataclass(frozen=True)
class SetFollow:
    """"Follow the camera" ticked or not."""

    on: bool


@dataclass(frozen=True)
class SetProjector:
    """"Projector mode" ticked or not."""

    on: bool


@dataclass(frozen=True)
class SetUnfolded:
    """"Show every setting" ticked or not (key F): projector mode's panels unfolded, or folded again."""

    on: bool


@dataclass(frozen=True)
class SetVirtualLink:
    """"Virtual link" ticked or not."""

    on: bool


@dataclass(frozen=True)
class SetRenderedView:
    """The Camera image dropdown: the core's rendered image (True) or the schematic outline."""

    on: bool


@dataclass(frozen=True)
class TabsShown:
    """The page shows these tabs of the image panel (``Session.set_shown_tabs``, told by the page's script)."""

    tabs: frozenset[str]


@dataclass(frozen=True)
class ResetView:
    """"Reset view", or the Viewpoint dropdown: frame the 3D view from ``preset`` (``views.VIEWPOINTS``)."""

    preset: str = "whole"


@dataclass(frozen=True)
class LayerChanged:
    """The Image processing tab's layer changed."""


@dataclass(frozen=True)
class FileAsked:
    """A button of "Keep and share": the run shown as a file of ``kind`` (``FILE_KINDS``)."""

    kind: str

    def __post_init__(self) -> None:
        if self.kind not in FILE_KINDS:
            raise ValueError(f"FileAsked: kind must be one of {', '.join(FILE_KINDS)}, got {self.kind!r}")


Event = Union[Play, Pause, Step, StepBack, Rewind, Seek, SetSpeed, Tick, SettingChanged, StartDragged, StartLoaded,
              StartReset, LessonOpened, VariantChosen, Simulated, SimulationFailed, Refused, Faulted, SetFollow,
              SetProjector, SetUnfolded, SetVirtualLink, SetRenderedView, TabsShown, ResetView, LayerChanged,
              FileAsked]
#: the events that are a student's actions: each clears a fault shown (the session's ``_guarded``); a tick,
#: an answer, a refusal and a fault are not
ACTIONS = (Play, Pause, Step, StepBack, Rewind, Seek, SetSpeed, SettingChanged, StartDragged, StartLoaded, StartReset,
           LessonOpened, VariantChosen, SetFollow, SetProjector, SetUnfolded, SetVirtualLink, SetRenderedView,
           TabsShown, ResetView, LayerChanged, FileAsked)


# ---------------------------------------------------------------------------------------------- effects


@dataclass(frozen=True)
class Simulate:
    """Simulate the lesson's scenario (its ``variant``) with ``settings`` from ``start`` (None: the lesson's),
    with the comparison the settings pick; answer with ``Simulated`` or ``SimulationFailed`` of ``serial``.
    ``epoch`` is the state's when asked (an answer for an older one is dropped)."""

    serial: int
    epoch: int
    lesson: str
    variant: str | None
    settings: Settings
    start: Pose | None


@dataclass(frozen=True)
class ShowBusy:
    """Say in the status that the run is being simulated again (a slow run shows it meanwhile)."""


@dataclass(frozen=True)
class BuildScene:
    """The 3D scene from scratch: the lesson's target, goal, world, the start gizmo at the state's start."""


@dataclass(frozen=True)
class ShowLesson:
    """What the lesson ``name`` shows besides its runs: its text, its pickers and This lesson folder, the
    Basin tab's lesson (a sweep of the old one dropped), the first-visit card of the default lesson."""

    name: str


@dataclass(frozen=True)
class ShowRuns:
    """Draw new runs: their paths, robots, target paths and plans, the ghost's path and error (``ghost``: its
    id, or None), the virtual links, the plots, the link of the settings shown."""

    runs: Runs
    ghost: int | None


@dataclass(frozen=True)
class Draw:
    """Show frame ``k`` of every run: the cameras, the timeline, the status, the followed view; and the camera
    images, the plots up to k and the processing layer when their flag says so (those of the image panel's
    tabs only when the page shows them, ``View.shown_tabs``)."""

    k: int
    images: bool = True
    plots: bool = True
    processing: bool = True


@dataclass(frozen=True)
class ShowStatus:
    """Draw the status line alone (the runs' words at the frame shown, the error, whether the tab plays)."""


@dataclass(frozen=True)
class ShowLinks:
    """Draw (or take away) the goal's virtual link of each run, as the state's flag says."""


@dataclass(frozen=True)
class ShowProcessing:
    """Draw the processing tab's layer on the first run's image at frame ``k``."""

    k: int


@dataclass(frozen=True)
class ShowTabs:
    """Draw the image panel's ``tabs`` that came into view (camera image, features' plots, processing) at
    frame ``k``."""

    k: int
    tabs: frozenset[str]


@dataclass(frozen=True)
class Follow:
    """Put the 3D view behind the first run's camera at frame ``k`` ("Follow the camera" ticked)."""

    k: int


@dataclass(frozen=True)
class FrameView:
    """Frame the 3D view on the run shown from ``preset`` (``views.VIEWPOINTS``)."""

    preset: str = "whole"


@dataclass(frozen=True)
class ApplyProjector:
    """Size the page's text, the 3D labels, the plots' axes and the panels for projector mode (``on``) or not."""

    on: bool


@dataclass(frozen=True)
class FoldPanels:
    """Show only what a lecture needs in the panels (``folded``: ``View.folded``), or everything."""

    folded: bool


@dataclass(frozen=True)
class MoveStart:
    """Put the start gizmo at ``pose`` (None: the lesson's start)."""

    pose: Pose | None


@dataclass(frozen=True)
class WakePlayer:
    """Wake the server's player: this tab plays."""


@dataclass(frozen=True)
class SendFile:
    """Send the run shown, at frame ``k``, to the browser as a file of ``kind`` (``share.make_file``)."""

    kind: str
    k: int


Effect = Union[Simulate, ShowBusy, BuildScene, ShowLesson, ShowRuns, Draw, ShowStatus, ShowLinks, ShowProcessing,
               ShowTabs, Follow, FrameView, ApplyProjector, FoldPanels, MoveStart, WakePlayer, SendFile]
Outcome = tuple[TabState, tuple[Effect, ...]]


# ---------------------------------------------------------------------------------------------- the reducer


def reduce(state: TabState, event: Event) -> tuple[TabState, tuple[Effect, ...]]:
    """The state after ``event`` and the effects to carry out, in order (each reads the new state). A
    student's action (``ACTIONS``) first clears a fault shown. Pure: the same state and event give equal
    results, and ``state`` is left as it was."""
    rule = _RULES.get(type(event))
    if rule is None:
        raise TypeError(f"reduce: {event!r} is not a tab event")
    if state.fault and isinstance(event, ACTIONS):
        state = replace(state, error=None, fault=False)
    return rule(state, event)


def _playback(state: TabState, **changes: object) -> TabState:
    return replace(state, playback=replace(state.playback, **changes))


def _show(state: TabState, k: int) -> Outcome:
    """Frame k (within 0..last) drawn whole, as ``Session._show``: without runs, only the status."""
    if state.runs is None:
        return state, (ShowStatus(),)
    k = min(max(int(k), 0), state.last)
    return _playback(state, k=k), (Draw(k),)


def _stopped_at(state: TabState, k: int) -> Outcome:
    """Playing stops, frame k is drawn (Pause, Step, Seek, Rewind: the session's methods do both)."""
    return _show(_playback(state, playing=False), k)


def _ask(state: TabState, busy: bool) -> Outcome:
    """A simulation of the state's settings: asked for now if none is in flight (``busy``: the status says so
    first, as ``Session._request`` did; a lesson, a variant and projector mode simulate without it), else
    pending: the answer of the one in flight asks for it, of the settings then."""
    sim = state.simulation
    if sim.in_flight is not None:
        return replace(state, simulation=replace(sim, pending=True)), ()
    ask = Simulate(sim.serial + 1, state.epoch, state.lesson, state.variant, state.settings, state.start)
    state = replace(state, simulation=Simulation(in_flight=ask, pending=False, serial=ask.serial))
    return state, ((ShowBusy(),) if busy else ()) + (ask,)


def _cleared(state: TabState) -> TabState:
    """The runs gone (a new scene): no ghost, frame 0, not playing; answers asked for before are dropped."""
    return replace(state, runs=None, ghost=None, epoch=state.epoch + 1,
                   playback=replace(state.playback, k=0, playing=False))


def _play(state: TabState, event: Play) -> Outcome:
    """Play: from the frame shown, anchored at ``now``; at the last frame, from frame 0 (drawn first). Without
    runs nothing plays, the status is drawn (choice: the session set ``playing`` and kept it until runs came).
    Pressed while playing, it anchors again at the whole frame shown (the session's ``float(self.k)``)."""
    if state.runs is None:
        return state, (ShowStatus(),)
    effects: tuple[Effect, ...] = ()
    if state.playback.k >= state.last:
        state, effects = _show(state, 0)
    state = _playback(state, playing=True, anchor_time=event.now, anchor_position=float(state.playback.k))
    return state, effects + (WakePlayer(),)


def _pause(state: TabState, _: Pause) -> Outcome:
    """Pause: playing stops, the frame shown is drawn again (whole)."""
    return _stopped_at(state, state.playback.k)


def _step(state: TabState, _: Step) -> Outcome:
    """Step: playing stops, one frame on (the last frame stays the last)."""
    return _stopped_at(state, min(state.playback.k + 1, state.last))


def _step_back(state: TabState, _: StepBack) -> Outcome:
    """The left arrow: as a seek to k - 1; at frame 0 nothing happens (the page's script sends nothing there)."""
    if state.playback.k == 0:
        return state, ()
    return _stopped_at(state, state.playback.k - 1)


def _rewind(state: TabState, _: Rewind) -> Outcome:
    return _stopped_at(state, 0)


def _seek(state: TabState, event: Seek) -> Outcome:
    """The slider: playing stops, frame ``k`` within 0..last is drawn."""
    return _stopped_at(state, min(max(int(event.k), 0), state.last))


def _set_speed(state: TabState, event: SetSpeed) -> Outcome:
    """A new speed; while playing, on from the position due now at the old speed (no jump), nothing drawn."""
    pb = state.playback
    if pb.playing:
        pb = replace(pb, anchor_time=event.now, anchor_position=pb.due(event.now, state.dt, state.last))
    return replace(state, playback=replace(pb, speed=event.speed)), ()


def _tick(state: TabState, event: Tick) -> Outcome:
    """The frame the wall clock says is due at ``now`` (``Session.play_frame``): nothing when not playing, or
    when its whole frame is the one shown and the end is not reached; else it is drawn, its images, plots and
    processing layer when the pace says they are due (all of them at the end); at the end playing stops and
    the status is drawn again."""
    pb, now = state.playback, event.now
    if not pb.playing or state.runs is None:
        return state, ()
    position = pb.due(now, state.dt, state.last)
    k, done = int(position), position >= state.last
    if k == pb.k and not done:
        return state, ()
    due = [done or now - at >= getattr(event.pace, what) for what, at in zip(PACED, pb.drawn_at)]
    drawn_at = tuple(now if yes else at for yes, at in zip(due, pb.drawn_at))
    state = _playback(state, k=k, served_at=now, drawn_at=drawn_at, playing=not done)
    draw = Draw(k, images=due[0], plots=due[1], processing=due[2])
    return state, (draw, ShowStatus()) if done else (draw,)


def _setting_changed(state: TabState, event: SettingChanged) -> Outcome:
    """A setting: simulated again (coalesced with the one in flight); the playback goes on."""
    return _ask(replace(state, settings=state.settings.with_value(event.key, event.value)), busy=True)


def _start_dragged(state: TabState, event: StartDragged) -> Outcome:
    """A drag of the start: its first phase pauses (frame drawn); each phase simulates from the pose (coalesced).
    A drag begun in a lesson closed since only pauses."""
    effects: tuple[Effect, ...] = ()
    if event.phase == DRAG_PHASES[0]:
        state, effects = _stopped_at(state, state.playback.k)
    if event.generation is not None and event.generation != state.generation:
        return state, effects
    state, more = _ask(replace(state, start=tuple(event.pose)), busy=True)
    return state, effects + more


def _start_loaded(state: TabState, event: StartLoaded) -> Outcome:
    """A start from the Basin tab or the start boxes: playing stops (nothing drawn: the new run draws), the
    gizmo moves there, the run is simulated from it."""
    state = replace(state, start=tuple(event.pose), playback=replace(state.playback, playing=False))
    state, effects = _ask(state, busy=True)
    return state, (MoveStart(state.start),) + effects


def _start_reset(state: TabState, _: StartReset) -> Outcome:
    """Back to the lesson's start: the gizmo moves, the run is simulated again; the playback goes on."""
    state, effects = _ask(replace(state, start=None), busy=True)
    return state, (MoveStart(None),) + effects


def _lesson_opened(state: TabState, event: LessonOpened) -> Outcome:
    """A lesson from scratch (``Session._open``): its settings, the lesson's start, no run, no ghost, no error,
    frame 0, not playing, its camera image and virtual link as it asks; the scene built and the lesson shown,
    its run simulated (its answer frames the 3D view on the whole run). The speed, following and projector mode
    stay as they were."""
    opened = TabState(lesson=event.name, settings=event.settings, scene=event.scene,
                      playback=replace(state.playback, k=0, playing=False),
                      view=replace(state.view, rendered_view=bool(event.rendered_view),
                                   virtual_link=bool(event.virtual_link)),
                      simulation=state.simulation, generation=state.generation + 1, epoch=state.epoch + 1,
                      frame_whole=True, simulations=state.simulations)
    opened, effects = _ask(opened, busy=False)
    return opened, (BuildScene(), ShowLesson(event.name)) + effects


def _variant_chosen(state: TabState, event: VariantChosen) -> Outcome:
    """A variant: playing stops, its settings replace the Setup folder's, its run is simulated (from the start
    dragged, if any); another scene key builds the scene again without the old runs. An answer still in
    flight for the variant before is dropped (choice)."""
    scene = state.scene if event.scene is None else event.scene
    rebuild = scene != state.scene
    state = replace(state, variant=event.name, settings=event.settings, scene=scene,
                    playback=replace(state.playback, playing=False))
    state = _cleared(state) if rebuild else replace(state, epoch=state.epoch + 1)
    state, effects = _ask(state, busy=False)
    return state, ((BuildScene(),) if rebuild else ()) + effects


def _simulated(state: TabState, event: Simulated) -> Outcome:
    """The answer to the simulation in flight (any other is ignored). For the runs' base still shown (its
    epoch): they replace the runs shown, the run before stays as the ghost when its scenario differs on the
    same time axis (none after a scene built again), no error; frame 0 is drawn and, while playing, played
    from there (choice: the clock is anchored at (now, 0)); a lesson's first answer frames the 3D view. Then a
    pending simulation is asked for."""
    sim, ask = state.simulation, state.simulation.in_flight
    if ask is None or event.serial != ask.serial:
        return state, ()
    state = replace(state, simulation=replace(sim, in_flight=None))
    effects: tuple[Effect, ...] = ()
    if ask.epoch == state.epoch:
        runs, before = event.runs, state.runs
        scene = state.scene if event.scene is None else event.scene
        if scene != state.scene:  # a lesson control moved the goal, the camera...: no run of the old scene
            before, effects = None, (BuildScene(),)
        ghost = before.ids[0] if before is not None and before.scenario != runs.scenario and \
            before.dt == runs.dt else None
        framed = state.frame_whole
        state = replace(state, runs=runs, ghost=ghost, scene=scene, error=None, fault=False,
                        simulations=state.simulations + 1, frame_whole=False,
                        playback=replace(state.playback, k=0, anchor_time=event.now, anchor_position=0.0))
        effects += (ShowRuns(runs, ghost), Draw(0)) + ((FrameView("whole"),) if framed else ())
    return _then(state, effects, launch=True)


def _simulation_failed(state: TabState, event: SimulationFailed) -> Outcome:
    """The simulation in flight refused its settings: for the runs' base still shown, the message in the status,
    the last runs kept (none when the scene was built again for it); a lesson's first answer still frames the
    3D view. Then a pending simulation is asked for, unless the error was unexpected (``fault``: playing stops,
    nothing more is asked for until the next change, as the session's request loop stopped)."""
    sim, ask = state.simulation, state.simulation.in_flight
    if ask is None or event.serial != ask.serial:
        return state, ()
    state = replace(state, simulation=replace(sim, in_flight=None))
    if ask.epoch != state.epoch:  # asked for a lesson or a variant no longer shown: only what waits matters
        return _then(state, (), launch=True)
    framed = state.frame_whole
    state = replace(state, error=event.message, fault=bool(event.fault), frame_whole=False)
    if event.fault:
        state = _playback(state, playing=False)
    effects = (ShowStatus(),) + ((FrameView("whole"),) if framed else ())
    return _then(state, effects, launch=not event.fault)


def _then(state: TabState, effects: tuple[Effect, ...], launch: bool) -> Outcome:
    """After an answer: the simulation pending asked for (``launch``), or dropped."""
    if not state.simulation.pending:
        return state, effects
    state = replace(state, simulation=replace(state.simulation, pending=False))
    if not launch:
        return state, effects
    state, more = _ask(state, busy=True)
    return state, effects + more


def _refused(state: TabState, event: Refused) -> Outcome:
    """A refused value: its message in the status; nothing else changes (the playback goes on)."""
    return replace(state, error=event.message, fault=False), (ShowStatus(),)


def _faulted(state: TabState, event: Faulted) -> Outcome:
    """An unexpected error: playing stops, its message in the status until the next action."""
    state = replace(state, error=event.message, fault=True, playback=replace(state.playback, playing=False))
    return state, (ShowStatus(),)


def _set_follow(state: TabState, event: SetFollow) -> Outcome:
    """Follow the camera: the view goes behind the camera of the frame shown at once (when there is a run)."""
    state = replace(state, view=replace(state.view, follow=bool(event.on)))
    return state, (Follow(state.playback.k),) if state.runs is not None and event.on else ()


def _set_projector(state: TabState, event: SetProjector) -> Outcome:
    """Projector mode: the page sized for it, the scene built again (its labels at their new size) and the run
    simulated again; the playback stops (choice: the runs are gone until the new ones come)."""
    state = _cleared(replace(state, view=replace(state.view, projector=bool(event.on))))
    state, effects = _ask(state, busy=False)
    return state, (ApplyProjector(bool(event.on)), FoldPanels(state.view.folded), BuildScene()) + effects


def _set_unfolded(state: TabState, event: SetUnfolded) -> Outcome:
    """The panels unfolded (or folded again): only what they show changes, not the runs or the frame."""
    state = replace(state, view=replace(state.view, unfolded=bool(event.on)))
    return state, (FoldPanels(state.view.folded),)


def _set_virtual_link(state: TabState, event: SetVirtualLink) -> Outcome:
    """The virtual link drawn or taken away, and the frame shown drawn again without its plots and processing."""
    state = replace(state, view=replace(state.view, virtual_link=bool(event.on)))
    if state.runs is None:
        return state, ()
    return state, (ShowLinks(), Draw(state.playback.k, plots=False, processing=False))


def _set_rendered_view(state: TabState, event: SetRenderedView) -> Outcome:
    """The camera image rendered or schematic: the frame shown drawn again without its plots."""
    state = replace(state, view=replace(state.view, rendered_view=bool(event.on)))
    if state.runs is None:
        return state, ()
    return state, (Draw(state.playback.k, plots=False),)


def _tabs_shown(state: TabState, event: TabsShown) -> Outcome:
    """The image panel's tabs shown: those that came into view are drawn at the frame shown (none the first
    time the page says, when every tab was drawn already, nor without runs)."""
    before, shown = state.view.shown_tabs, frozenset(event.tabs)
    state = replace(state, view=replace(state.view, shown_tabs=shown))
    came = shown - before if before is not None else frozenset()
    if state.runs is None or not came:
        return state, ()
    return state, (ShowTabs(state.playback.k, came),)


def _reset_view(state: TabState, event: ResetView) -> Outcome:
    return state, (FrameView(event.preset),)


def _layer_changed(state: TabState, _: LayerChanged) -> Outcome:
    return state, (ShowProcessing(state.playback.k),) if state.runs is not None else ()


def _file_asked(state: TabState, event: FileAsked) -> Outcome:
    """A file of the run shown, at the frame shown; without a run there is nothing to keep (the status
    already says why)."""
    return state, (SendFile(event.kind, state.playback.k),) if state.runs is not None else ()


_RULES: dict[type, Callable[[TabState, object], Outcome]] = {
    Play: _play, Pause: _pause, Step: _step, StepBack: _step_back, Rewind: _rewind, Seek: _seek,
    SetSpeed: _set_speed, Tick: _tick, SettingChanged: _setting_changed, StartDragged: _start_dragged,
    StartLoaded: _start_loaded, StartReset: _start_reset, LessonOpened: _lesson_opened,
    VariantChosen: _variant_chosen, Simulated: _simulated, SimulationFailed: _simulation_failed,
    Refused: _refused, Faulted: _faulted, SetFollow: _set_follow, SetProjector: _set_projector,
    SetUnfolded: _set_unfolded,
    SetVirtualLink: _set_virtual_link, SetRenderedView: _set_rendered_view, TabsShown: _tabs_shown,
    ResetView: _reset_view,
    LayerChanged: _layer_changed, FileAsked: _file_asked,
}
