"""The control panel of one tab: lesson picker, status line, playback, compare, setup, lesson text.

Widgets only: each callback sends its event (``tab_state``) to the tab's
``dispatch``, or asks the session to open a lesson or a variant (it loads them);
the session re-simulates and redraws. A lesson with named variants (``[[lesson.variants]]``,
the SCARA's schemes A-D) offers them twice: as the run shown ("Variant") and as
the second run of Compare. "Virtual link" (shown when the goal's features leave a
motion free) draws that motion in the 3D view; it opens ticked in a lesson about
virtual links (``[lesson] show = ["virtual_link"]``). A robot lesson's Setup keeps what the robot's task
needs: a diagonal gain stays a diagonal (shown, editable as a list), a torque
law takes no adaptive gain, the points a task selects keep the feature type
"points", and a dragged start replaces the lesson's start joints. ``Setup`` is the Setup folder as data, read from and
written to the widgets; the tab's settings are read from them (``settings``). When the session writes widgets
(a new lesson, the timeline during playback) ``syncing_widgets`` keeps the callbacks quiet. The Setup widgets
of scenario keys take their labels, bounds and hints from the key table (``vsdemo/scenario_keys.py``), which also says
which of them a stereo lesson shows.

The "This lesson" folder, above Setup, holds the lesson's own controls ([lesson] controls,
``lesson_controls.py``): a widget per key the Setup folder does not show, and a line naming the Setup
widgets the lesson asks for. Their values reach the run as overrides of the lesson's scenario
(``Setup.controls``, ``scenario_for``); the start pose's boxes are the dragged start: they show the start of
the run shown and an edit moves the start as a drag does (``StartLoaded``).

A browser keeps to a widget's options and range; a client speaking viser's
protocol can send anything. Every value a client sends is checked against what
its widget offers (``widget_problem``): refused, it becomes the status message
("... is not one of ...", "... must be between ...") and the widget goes back to
its last good value, as a setting the core refuses leaves the last run standing.
"""

from __future__ import annotations

import contextlib
import copy
import html
import math
import re
import threading
import time
from dataclasses import dataclass
from typing import Any, Callable, Iterator

import viser

from ..control.registry import LAW_KINDS
from ..features.registry import FEATURE_TYPES, allowed_for, default_for, feature_type
from ..lessons import LessonEntry
from ..robots.registry import platform_kind, rig_setup
from ..scenario import Scenario, ScenarioError, load_scenario, scaled_stereo_error
from ..scenario_keys import app_shows, spec
from ..stereo import LAWS as STEREO_STUDY_LAWS
from ..sim.figures import Figure
from ..status import Status
from . import palette
from .page_script import UNFOLD_LABEL
from .tab_state import (Event, Pause, Play, Refused, Rewind, Seek, SetSpeed, SettingChanged, Settings, SetUnfolded,
                        SetVirtualLink, StartLoaded, StartReset, Step)
from .lesson_controls import (CONTROLS, POSE_ANGLE_DEG, POSE_REACH_M, POSE_STEP_DEG, POSE_STEP_M, START_KEY, Control,
                              options_for, overrides, own_controls, setup_labels, value_in)


def feature_labels() -> dict[str, str]:
    """Every IBVS feature type in words, as the registry holds them now (a type registered at run time too)."""
    return {name: entry.label for name, entry in FEATURE_TYPES.items()}


#: every IBVS feature type, in words (the picker shows those valid for the lesson's target, ``allowed_for``)
FEATURES = feature_labels()
#: the single-camera laws (``control/registry.py``)
MONO_LAWS = {name: kind.title for name, kind in LAW_KINDS.items()}
#: the seven laws of the stereo study, numbered as in the paper (camera.model = "stereo")
STEREO_LAWS = {name: f"{i}. {law.title}" for i, (name, law) in enumerate(STEREO_STUDY_LAWS.items(), start=1)}
LAWS = {**MONO_LAWS, **STEREO_LAWS}
#: the largest factor of "Rig error ×" (times the stereo lesson's calibration error)
RIG_ERROR_MAX = 5.0
#: how a stereo law inverts L (control.inverse)
INVERSES = {"design_rank": "at its design rank", "plain": "plain pseudo-inverse L⁺"}
INTERACTIONS = {"current": "current L(s)", "desired": "desired L(s*)", "mean": "mean (L(s) + L(s*)) / 2",
                "learned": "learned off-line (N test motions)", "broyden": "Broyden on-line update"}
BROYDEN_STARTS = {"desired": "from L(s*)", "learned": "from the learned L"}
DEPTHS = {"true": "true depths Z", "desired": "desired depths Z*", "constant": "one constant depth",
          "estimated": "depths estimated on line"}
GAINS = {"constant": "constant λ", "adaptive": "adaptive λ(||e||)"}
#: the Speed dropdown's tooltip (``tab_state.Playback.due``: speed x (seconds of wall clock) / dt iterations)
SPEED_HINT = "1x: real time (one second of the run per second of the clock); 2x: twice as fast"
SPEEDS = {"0.25x": 0.25, "0.5x": 0.5, "1x (real time)": 1.0, "2x": 2.0, "4x": 4.0, "10x": 10.0}
DEFAULT_SPEED = "2x"
#: the one key of a tab's settings (``tab_state.Settings``): the Setup folder (a ``Setup``) and Compare's picks
SETUP_KEY = "setup"
GAIN_LABEL = spec("control.gain").widget.label
NOISE_HINT = "Gaussian noise added to each projected image point (noise.pixel_sigma)"
NOISE_IN_IMAGE = ("Off here: the features are measured in the rendered image, whose noise is "
                  "measurement.image_noise (This lesson folder)")
#: the Variant picker's first entry: the lesson's own run
LESSON_RUN = "the lesson (no variant)"
#: the key of a comparison with one of the lesson's variants (``Panel.comparison``)
VARIANT_KEY = "lesson.variant"
#: a comparison that scales the shown run's own value (the gain, dt) rather than setting one
GAIN_TIMES = {"×2": "×2", "×½": "×½"}
_FACTORS = {"×2": 2.0, "×½": 0.5}
#: the third and fourth runs of a comparison: none, or as the second
NO_RUN = "(none)"
#: the second run of a comparison: one setting changed
COMPARISONS = {
    **{f"law: {kind.label}": ("control.law", name) for name, kind in LAW_KINDS.items()},
    "L-hat: current L(s)": ("control.interaction", "current"),
    "L-hat: desired L(s*)": ("control.interaction", "desired"),
    "L-hat: mean": ("control.interaction", "mean"),
    "L-hat: learned": ("control.interaction", "learned"),
    "L-hat: Broyden": ("control.interaction", "broyden"),
    "gain: ×2": ("control.gain", GAIN_TIMES["×2"]),
    "gain: ×½": ("control.gain", GAIN_TIMES["×½"]),
    "depth: desired Z*": ("control.depth", "desired"),
    "depth: one constant depth": ("control.depth", "constant"),
    "dt: ×2": ("control.dt", GAIN_TIMES["×2"]),
}
#: the second run of a stereo comparison: another law, the other inverse, or a perfect rig
STEREO_COMPARISONS = {
    **{f"law {title}": ("control.law", name) for name, title in STEREO_LAWS.items()},
    "L⁺: plain pseudo-inverse": ("control.inverse", "plain"),
    "L⁺: at the design rank": ("control.inverse", "design_rank"),
    "rig: perfectly calibrated": ("calibration", None),
    "no secondary task": ("secondary", None),
}


def _key(choices: dict[str, str], label: str) -> str:
    """The key of an option's label ("" for a label that is not one)."""
    return next((k for k, v in choices.items() if v == label), "")


def _shown(value: object) -> str:
    """A widget value in a message: a string quoted and cut short, a number as %g."""
    if isinstance(value, float):
        return f"{value:g}"
    text = f'"{value}"' if isinstance(value, str) else repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _listed(options: tuple[str, ...], most: int = 8) -> str:
    shown = ", ".join(f'"{o}"' for o in options[:most])
    return shown + (f", ... ({len(options)} in all)" if len(options) > most else "")


def _choice(choices: dict[str, str], widget: viser.GuiDropdownHandle) -> str:
    """The key of the option a dropdown holds; a label none of ``choices`` has is a ScenarioError."""
    key = _key(choices, widget.value)
    if not key:
        raise ScenarioError("Setup", f"{widget.label} = {_shown(widget.value)}",
                            f"is not one of {_listed(tuple(choices.values()))}")
    return key


def _number(widget: viser.GuiInputHandle) -> float:
    """The value of a number widget; NaN or an infinity is a ScenarioError."""
    value = float(widget.value)
    if not math.isfinite(value):
        raise ScenarioError("Setup", f"{widget.label} = {_shown(value)}", "must be a finite number")
    return value


def widget_problem(widget: viser.GuiInputHandle, whole: bool = False) -> ScenarioError | None:
    """Why a widget holds a value it does not offer, or None. A browser keeps to the options and to min..max;
    a crafted client can send anything (viser casts it to the widget's type): an unknown option, a number
    outside min..max, NaN, a fraction for a whole number (``whole``)."""
    value = widget.value
    key = f"{widget.label} = {_shown(value)}"
    if isinstance(widget, (viser.GuiDropdownHandle, viser.GuiButtonGroupHandle)):
        if value in widget.options:
            return None
        return ScenarioError("Setup", key, f"is not one of {_listed(tuple(widget.options))}")
    if isinstance(widget, (viser.GuiNumberHandle, viser.GuiSliderHandle)):
        low, high = widget.min, widget.max
        bounded = low is not None and high is not None
        ok = math.isfinite(value) and (not whole or float(value).is_integer()) and (
            not bounded or low <= value <= high)
        if ok:
            return None
        if bounded:
            what = "a whole number " if whole else "" if math.isfinite(value) else "a number "
            return ScenarioError("Setup", key, f"must be {what}between {low:g} and {high:g}")
        return ScenarioError("Setup", key, "must be a whole number" if whole and math.isfinite(value)
                             else "must be a finite number")
    if isinstance(widget, viser.GuiVector3Handle):
        low, high = widget.min or (-math.inf,) * 3, widget.max or (math.inf,) * 3
        ok = isinstance(value, tuple) and len(value) == 3 and all(
            isinstance(v, (int, float)) and math.isfinite(v) and lo <= v <= hi for v, lo, hi in zip(value, low, high))
        if ok:
            return None
        return ScenarioError("Setup", key, f"must be three numbers, each between {min(low):g} and {max(high):g}")
    return None


@dataclass(frozen=True)
class Setup:
    """The Setup folder's values (the scenario keys they set are named in ``Session.scenario_for``)."""

    features: str
    law: str
    interaction: str
    depth: str
    depth_value: float
    adaptive: bool
    gain: float
    at_zero: float
    at_infinity: float
    slope_at_zero: float
    dt: float
    pixel_sigma: float
    fx_scale: float
    fy_scale: float
    cx_offset: float
    cy_offset: float
    learned_samples: int = 30
    broyden_alpha: float = 0.1
    broyden_start: str = "desired"
    #: stereo: how L is inverted, and how much of the lesson's rig calibration error acts (0: a perfect rig)
    inverse: str = "design_rank"
    rig_error: float = 1.0
    #: the diagonal of a gain matrix (``control.gain`` as a list, the SCARA's K_P), else None (``gain`` acts)
    gain_diagonal: tuple[float, ...] | None = None
    #: a robot under torque control: the gain is K_P of the PD law (no adaptive gain)
    torque: bool = False
    #: the values of the lesson's own controls but the start pose, (key, value) in its order (``lesson_controls``)
    controls: tuple[tuple[str, Any], ...] = ()

    @classmethod
    def from_scenario(cls, s: Scenario) -> "Setup":
        c, a = s.control, s.control.adaptive_gain
        rig, robot = rig_setup(s), platform_kind(s).robot(s)
        if rig is not None:
            return cls(features="points", law=c.law, interaction="current", depth="true", depth_value=1.0,
                       adaptive=False, gain=c.gain, at_zero=4.0, at_infinity=0.4, slope_at_zero=30.0, dt=c.dt,
                       pixel_sigma=s.noise.pixel_sigma, fx_scale=1.0, fy_scale=1.0, cx_offset=0.0, cy_offset=0.0,
                       inverse=c.inverse, rig_error=1.0 if rig.miscalibrated else 0.0,
                       controls=control_values(s))
        ibvs_features = s.features if c.law == "ibvs" else s.raw.get("features", {}).get(
            "type", default_for(s.target.kind))
        torque = robot is not None and robot.control == "torque"
        return cls(features=ibvs_features,
                   law=c.law, interaction=c.interaction, depth=c.depth, depth_value=c.depth_value,
                   adaptive=a is not None and not torque, gain=c.gain, gain_diagonal=c.gain_matrix, torque=torque,
                   at_zero=a.at_zero if a else 4.0, at_infinity=a.at_infinity if a else 0.4,
                   slope_at_zero=a.slope_at_zero if a else 30.0, dt=c.dt, pixel_sigma=s.noise.pixel_sigma,
                   fx_scale=s.calibration.fx_scale, fy_scale=s.calibration.fy_scale,
                   cx_offset=s.calibration.cx_offset, cy_offset=s.calibration.cy_offset,
                   learned_samples=c.learned_samples, broyden_alpha=c.broyden_alpha, broyden_start=c.broyden_start,
                   controls=control_values(s))


def control_values(s: Scenario) -> tuple[tuple[str, Any], ...]:
    """The values of a lesson's own controls in ``s`` (the start pose apart: it is the session's start)."""
    return tuple((c.key, value_in(s, c.key)) for c in own_controls(s) if c.key != START_KEY)


def status_html(statuses: list[tuple[str, Status]], readout: str, error: str | None = None,
                notes: tuple[str, ...] = (), playing: bool = False) -> str:
    """The status box: one coloured headline per run, its warnings, the readout, then errors and notes;
    ``data-playing`` says whether the tab plays (the page's script reads it: Space plays or pauses)."""
    rows = []
    for label, status in statuses:
        color = palette.SEVERITY_COLORS[status.severity]
        prefix = f"{html.escape(label)}: " if label else ""
        rows.append(f'<div class="vs-status-headline" style="font-weight:600;color:{color}">'
                    f"{prefix}{html.escape(status.headline)}</div>")
        for warning in status.warnings:
            rows.append(f'<div style="color:{palette.SEVERITY_COLORS["warning"]}">⚠ {html.escape(warning)}</div>')
    rows.append(f'<div style="color:#555;margin-top:2px">{html.escape(readout)}</div>')
    if error:
        rows.append(f'<div style="color:{palette.SEVERITY_COLORS["error"]};font-weight:600">✖ {html.escape(error)}</div>')
    for note in notes:
        rows.append(f'<div style="color:#666;font-size:0.92em">note: {html.escape(note)}</div>')
    return (f'<div id="vs-status" data-playing="{int(playing)}" style="font-size:0.95em;line-height:1.4;'
            'padding:6px 8px;margin:0 12px;border:1px solid #ddd;border-radius:6px;background:#fafafa">' + "".join(rows) + "</div>")


#: the readout's groups, in the order the table shows them
FIGURE_GROUPS = {"outcome": "Outcome", "pose": "Camera pose", "paths": "Paths", "tracking": "Tracking",
                 "robot": "Robot", "planning": "Planned path", "stereo": "Stereo study",
                 "calibration": "Calibration study"}


def figures_html(runs: list[tuple[str, tuple[Figure, ...]]]) -> str:
    """The Figures table: a row per figure (by group), a column per run in its colour; a run without a figure
    shows a dash. ``runs`` is (label, its readout) per run shown."""
    if not runs:
        return ""
    names: dict[str, tuple[str, str]] = {}  # name -> (group, unit), in the order of the first run that has it
    for _, figures in runs:
        for figure in figures:
            names.setdefault(figure.name, (figure.group, figure.unit))
    values = [{figure.name: figure.text for figure in figures} for _, figures in runs]
    head = "".join(f'<th style="text-align:right;color:{palette.css(palette.run_color(r))}">'
                   f"{html.escape(label)}</th>" for r, (label, _) in enumerate(runs))
    rows = []
    for group, title in FIGURE_GROUPS.items():
        in_group = [name for name, (g, _) in names.items() if g == group]
        if not in_group:
            continue
        rows.append(f'<tr><td colspan="{len(runs) + 1}" style="font-weight:600;padding-top:4px">{title}</td></tr>')
        for name in in_group:
            cells = "".join(f'<td style="text-align:right;white-space:nowrap">{html.escape(v.get(name, "–"))}</td>'
                            for v in values)
            rows.append(f'<tr><td>{html.escape(name)}</td>{cells}</tr>')
    return ('<table id="vs-figures" style="font-size:0.9em;border-collapse:collapse;margin:0 12px;width:calc(100% - 24px)">'
            f'<tr><th></th>{head}</tr>' + "".join(rows) + "</table>")


def error_message(error: ScenarioError) -> str:
    """A ScenarioError as the panel shows it: the key and what is wrong, without the scenario file's path
    (the lesson is on screen); any other absolute path in the message is cut to its file name."""
    text = f"{error.key}: {error.message}" if error.key else error.message
    return re.sub(r"(?<![\w.])/(?:[^\s/:'\"]+/)+([^\s/:'\"]+)", r"\1", text)


def lesson_markdown(scenario: Scenario) -> str:
    text = scenario.lesson.text.strip() or scenario.lesson.summary or "(this scenario has no lesson text)"
    observe = "".join(f"\n- {item}" for item in scenario.lesson.observe)
    return text + (f"\n\n**What to observe**\n{observe}" if observe else "")


class Panel:
    """The widgets of the main panel: their events go to ``dispatch``; a lesson picked by its title and a
    variant picked by its name go to ``open_lesson`` and ``choose_variant`` (the session loads them)."""

    def __init__(self, gui: viser.GuiApi, dispatch: Callable[[Event], object], lessons: list[LessonEntry],
                 lesson_title: str, open_lesson: Callable[[str], None],
                 choose_variant: Callable[[str | None], None]):
        self.gui = gui
        self.dispatch, self._open_lesson, self._choose_variant = dispatch, open_lesson, choose_variant
        self._local = threading.local()  # programmatic writes fire callbacks in the writing thread
        #: what the lesson shown offers (``set_lesson``, ``write_setup``)
        self.variants: dict[str, str] = {}
        self.task_points = False
        self.measured = self.image_measured = False
        self.torque = False
        self.has_diagonal = False
        self.titles = [entry.title for entry in lessons]
        if lesson_title not in self.titles:
            self.titles.append(lesson_title)

        self.lesson = gui.add_dropdown("Lesson", tuple(self.titles), initial_value=lesson_title,
                                       hint="Every lesson of the lessons/ folder, by title")
        self.status = gui.add_html(status_html([], "loading..."))
        #: the runs' figures (``figures_html``): what the lesson's text quotes, side by side per run
        self.figures_folder = gui.add_folder("Figures of the run", expand_by_default=False)
        with self.figures_folder:
            self.figures = gui.add_html("")

        self.playback = gui.add_button_group("Playback", ("Play", "Pause", "Step", "Reset"))
        # a float (as "Test motions N"): a fraction sent by a client is refused rather than cut by viser's cast
        self.timeline = gui.add_slider("Iteration", min=0, max=1, step=1, initial_value=0.0,
                                       hint="Scrub to any iteration of the run")
        self.speed = gui.add_dropdown("Speed", tuple(SPEEDS), initial_value=DEFAULT_SPEED,
                                      hint=SPEED_HINT)
        self.variant = gui.add_dropdown("Variant", (LESSON_RUN,), initial_value=LESSON_RUN, visible=False,
                                        hint="The lesson's named variants (its schemes): the run shown, with "
                                             "the Setup folder's settings")
        self.compare = gui.add_checkbox("Compare", False, hint="Run the same start again with one setting "
                                        "changed, or as another of the lesson's variants (up to four runs, "
                                        "each in its colour)")
        self.compare_with = gui.add_dropdown("Second run", tuple(COMPARISONS), initial_value="law: PBVS",
                                             disabled=True)
        #: up to two more runs, each with one setting changed (all four in their colours)
        self.compare_more = tuple(
            gui.add_dropdown(label, (NO_RUN, *COMPARISONS), initial_value=NO_RUN, disabled=True,
                             hint="Another run from the same start, with one setting changed")
            for label in ("Third run", "Fourth run"))
        self.virtual_link = gui.add_checkbox(
            "Virtual link", False, visible=False,
            hint="Draw the camera motions the features leave free at the goal (the kernel of L(s*), "
                 "vsdemo.features.virtual_links): an arrow per free translation, an axis with a ring per free "
                 "rotation, each named")

        #: the lesson's own controls (``set_lesson``): key -> its widgets (two boxes for a pose)
        self.lesson_folder = gui.add_folder("This lesson", visible=False)
        self.control_widgets: dict[str, tuple[viser.GuiInputHandle, ...]] = {}
        self.controls_note: viser.GuiMarkdownHandle | None = None
        #: projector mode, and its panels folded to what a lecture needs (``fold``)
        self.projector = self.folded = False

        #: the Setup widget of each scenario key it shows (``_setup_number``, ``_setup_choice``); a stereo lesson
        #: shows those of its rig's keys (``_enable_relevant``)
        self.key_widgets: dict[str, viser.GuiInputHandle] = {}
        self.setup_folder = gui.add_folder("Setup")
        with self.setup_folder:
            self.features = self._setup_choice("features.type", feature_labels())
            self.law = self._setup_choice("control.law", MONO_LAWS)
            self.interaction = self._setup_choice("control.interaction", INTERACTIONS)
            self.learned_samples = self._setup_number("control.learned_samples")
            self.broyden_alpha = self._setup_number("control.broyden_alpha")
            self.broyden_start = self._setup_choice("control.broyden_start", BROYDEN_STARTS)
            self.depth = self._setup_choice("control.depth", DEPTHS)
            self.depth_value = self._setup_number("control.depth_value")
            self.gain_type = self._setup_choice("control.adaptive_gain", GAINS)
            gain = spec("control.gain").widget
            self.gain = self.key_widgets["control.gain"] = gui.add_slider(
                GAIN_LABEL, min=gain.low, max=gain.high, step=gain.step, initial_value=spec("control.gain").default)
            self.gain_diagonal = gui.add_text("Gain diagonal", "", visible=False,
                                              hint="The diagonal of the lesson's gain matrix (K, or K_P of the "
                                                   "PD law), one number per task component, separated by commas")
            self.at_zero = self._setup_number("control.adaptive_gain.at_zero")
            self.at_infinity = self._setup_number("control.adaptive_gain.at_infinity")
            self.slope = self._setup_number("control.adaptive_gain.slope_at_zero")
            self.dt = self._setup_number("control.dt")
            self.noise = self._setup_number("noise.pixel_sigma", hint=NOISE_HINT)
            self.inverse = self._setup_choice("control.inverse", INVERSES, visible=False)
            self.rig_error = gui.add_number("Rig error × (lesson's)", 1.0, min=0.0, max=RIG_ERROR_MAX, step=0.25,
                                            visible=False,
                                            hint="The lesson's misaligned cameras and focal / baseline errors, "
                                                 "times this factor (0: a perfectly calibrated rig, 2: twice "
                                                 "the error)")
            self.calibration_folder = gui.add_folder("Calibration error", expand_by_default=False)
            with self.calibration_folder:
                self.fx_scale = self._setup_number("calibration.fx_scale")
                self.fy_scale = self._setup_number("calibration.fy_scale")
                self.cx_offset = self._setup_number("calibration.cx_offset")
                self.cy_offset = self._setup_number("calibration.cy_offset")
            self.reset_start = gui.add_button("Reset start pose", hint="Back to the lesson's start pose")

        self.text_folder = gui.add_folder("Lesson")
        with self.text_folder:
            self.text = gui.add_markdown("")
        #: projector mode's panels hold what a lecture needs; this shows the rest (key F: the page's script)
        self.unfold = gui.add_checkbox(UNFOLD_LABEL, False, visible=False,
                                       hint="Projector mode shows the lesson's controls, the status, the camera "
                                            "image and the error; tick to show every setting and plot (key F)")

        #: the widgets the Setup folder is read from (``read_setup``)
        self.setup_inputs = (self.compare_with, *self.compare_more, self.features, self.law, self.interaction, self.learned_samples,
                             self.broyden_alpha, self.broyden_start, self.depth, self.depth_value,
                             self.gain_type, self.gain, self.gain_diagonal, self.at_zero, self.at_infinity,
                             self.slope, self.dt, self.noise, self.fx_scale, self.fy_scale, self.cx_offset,
                             self.cy_offset, self.inverse, self.rig_error)
        self._whole = {id(self.learned_samples), id(self.timeline)}  # widgets of whole numbers
        #: each input's last value that passed its check (``_accepted``), keyed by id(widget)
        self._good = {id(w): w.value for w in (self.lesson, self.timeline, self.speed, self.variant,
                                                *self.setup_inputs)}
        self._wire()

    def fold(self, folded: bool, projector: bool) -> None:
        """Show only what a lecture needs (``folded``): the lesson, its status, the playback, the variant, the
        comparison's second run and the lesson's own controls (the Setup folder too when they are in it); the
        rest back when unfolded. ``projector`` shows the checkbox that unfolds."""
        self.folded, self.projector = folded, projector
        for handle in (self.figures_folder, self.text_folder, *self.compare_more):
            handle.visible = not folded
        self.setup_folder.visible = not folded or self.controls_note is not None
        self.unfold.visible = projector

    def _setup_number(self, key: str, **more: Any) -> viser.GuiNumberHandle:
        """The Setup folder's number box of ``key``, holding its default: label, bounds, step and hint from the
        key's entry (``vsdemo/scenario_keys.py``), kept in ``key_widgets``. A float even for a whole number, so
        that a fraction sent by a client is refused rather than cut to an integer by viser."""
        entry = spec(key)
        w = entry.widget
        more.setdefault("hint", w.hint or None)
        widget = self.gui.add_number(w.label, float(entry.default), min=w.low, max=w.high, step=w.step, **more)
        self.key_widgets[key] = widget
        return widget

    def _setup_choice(self, key: str, choices: dict[str, str], **more: Any) -> viser.GuiDropdownHandle:
        """The Setup folder's dropdown of ``key``: its label and hint from the key's entry, ``choices`` its
        options in words; kept in ``key_widgets``."""
        w = spec(key).widget
        widget = self.gui.add_dropdown(w.label, tuple(choices.values()), hint=w.hint or None, **more)
        self.key_widgets[key] = widget
        return widget

    # ------------------------------------------------------------------ callbacks

    def _quiet(self) -> bool:
        return getattr(self._local, "depth", 0) > 0

    def _problem(self, widget: viser.GuiInputHandle) -> ScenarioError | None:
        """Why ``widget`` holds a value it does not offer (``widget_problem``; the gain diagonal must parse)."""
        if widget is self.gain_diagonal:
            try:
                if self.has_diagonal:
                    self._read_diagonal()
            except ScenarioError as error:
                return error
            return None
        return widget_problem(widget, whole=id(widget) in self._whole)

    def _accepted(self, event: viser.GuiEvent) -> bool:
        """Is the value the widget of ``event`` now holds one it offers? What the app writes is; what a client
        sends is checked: refused, it becomes the status message and the widget goes back to its last good
        value, so the tab keeps working."""
        widget = event.target
        problem = None if event.client_id is None else self._problem(widget)
        if problem is None:
            self._good[id(widget)] = widget.value
            return True
        if id(widget) in self._good:
            with self.syncing_widgets():
                widget.value = self._good[id(widget)]
        self._refuse(problem)
        return False

    def _refuse(self, error: ScenarioError) -> None:
        """Show a refused value in the status line (the session's error), as a refused setting is shown."""
        self.dispatch(Refused(error_message(error)))

    def settings(self) -> Settings:
        """The Setup folder's values and Compare's picks, as a tab's state holds them (a value a client sent
        that a widget does not offer is a ScenarioError)."""
        compared = tuple((label, tuple(change.items())) for label, change in self.comparisons_picked())
        return Settings.of({SETUP_KEY: (self.read_setup(), compared)})

    def setup_changed(self) -> None:
        """A Setup widget, a lesson control or the comparison changed: the settings as they are now."""
        try:
            settings = self.settings()
        except ScenarioError as error:
            self._refuse(error)
            return
        self.dispatch(SettingChanged(SETUP_KEY, settings[SETUP_KEY]))

    def _wire(self) -> None:
        dispatch = self.dispatch

        @self.lesson.on_update
        def _(event: viser.GuiEvent) -> None:
            if self._accepted(event) and not self._quiet():
                self._open_lesson(self.lesson.value)

        @self.playback.on_click
        def _(event: viser.GuiEvent) -> None:
            problem = widget_problem(event.target)
            if problem is not None:
                self._refuse(problem)
                return
            button = event.target.value
            dispatch(Play(time.monotonic()) if button == "Play" else {"Pause": Pause, "Step": Step,
                                                                      "Reset": Rewind}[button]())

        @self.timeline.on_update
        def _(event: viser.GuiEvent) -> None:
            if self._accepted(event) and not self._quiet():
                dispatch(Seek(int(self.timeline.value)))

        @self.speed.on_update
        def _(event: viser.GuiEvent) -> None:
            if self._accepted(event):
                dispatch(SetSpeed(SPEEDS[self.speed.value], time.monotonic()))

        @self.variant.on_update
        def _(event: viser.GuiEvent) -> None:
            if self._accepted(event) and not self._quiet():
                self._choose_variant(self.variant_name())

        @self.virtual_link.on_update
        def _(_: viser.GuiEvent) -> None:
            if not self._quiet():
                dispatch(SetVirtualLink(bool(self.virtual_link.value)))

        @self.unfold.on_update
        def _(_: viser.GuiEvent) -> None:
            dispatch(SetUnfolded(bool(self.unfold.value)))

        @self.compare.on_update
        def _(_: viser.GuiEvent) -> None:
            for widget in (self.compare_with, *self.compare_more):
                widget.disabled = not self.compare.value
            if not self._quiet():
                self.setup_changed()

        for widget in self.setup_inputs:
            @widget.on_update
            def _(event: viser.GuiEvent) -> None:
                if not self._accepted(event):
                    return
                self._enable_relevant()
                if not self._quiet():
                    self.setup_changed()

        @self.reset_start.on_click
        def _(_: viser.GuiEvent) -> None:
            dispatch(StartReset())

    @property
    def stereo(self) -> bool:
        """Is the lesson a stereo rig's (its law picker offers the seven stereo laws)?"""
        return self.law.value in STEREO_LAWS.values()

    @property
    def comparisons(self) -> dict[str, tuple[str, str | None]]:
        """The second runs on offer: the lesson's variants (by their labels), then one setting changed."""
        own = STEREO_COMPARISONS if self.stereo else COMPARISONS
        return {**{label: (VARIANT_KEY, name) for name, label in self.variants.items()}, **own}  # type: ignore[dict-item]

    def variant_name(self) -> str | None:
        """The variant picked as the run shown, or None for the lesson's own run."""
        return next((name for name, label in self.variants.items() if label == self.variant.value), None)

    def _enable_relevant(self) -> None:
        """Show the Setup widgets of the keys the lesson's camera reads (a stereo rig's few, ``app_shows``), and
        grey out or hide what the chosen settings do not use."""
        reads = {key: app_shows(key, self.stereo) for key in self.key_widgets}
        for key, widget in self.key_widgets.items():
            widget.visible = reads[key]
        self.calibration_folder.visible = reads["calibration.fx_scale"]
        self.rig_error.visible = reads["control.inverse"]  # the rig's error scale goes with the rig's own setting
        adaptive = self.gain_type.value == GAINS["adaptive"] and not self.torque and reads["control.adaptive_gain"]
        self.gain_type.disabled = self.torque  # the PD law's K_P is a number or a diagonal
        diagonal = self.has_diagonal
        self.gain_diagonal.visible = diagonal
        self.gain.visible = not adaptive and not diagonal
        for widget in (self.at_zero, self.at_infinity, self.slope):
            widget.visible = adaptive
        ibvs = self.law.value == LAWS["ibvs"]
        # pixel noise perturbs projected features; features measured in the rendered image have its own noise
        source = self.control_widgets.get("measurement.source")
        in_image = source[0].value == "image" if source else self.image_measured
        self.noise.disabled = in_image
        self.noise.hint = NOISE_IN_IMAGE if in_image else NOISE_HINT
        self.features.disabled = not ibvs
        self.depth.disabled = not ibvs
        self.depth_value.disabled = not (ibvs and self.depth.value == DEPTHS["constant"])
        interaction = _key(INTERACTIONS, self.interaction.value) if ibvs else ""
        broyden = interaction == "broyden"
        self.broyden_alpha.visible = self.broyden_start.visible = broyden
        self.learned_samples.visible = interaction == "learned" or (
            broyden and self.broyden_start.value == BROYDEN_STARTS["learned"])

    # ------------------------------------------------------------------ reading and writing

    @contextlib.contextmanager
    def syncing_widgets(self) -> Iterator[None]:
        """Write widgets from the session without their callbacks acting."""
        self._local.depth = getattr(self._local, "depth", 0) + 1
        try:
            yield
        finally:
            self._local.depth -= 1

    def read_setup(self) -> Setup:
        """The Setup folder's values; a label no option has or a number that is not finite (a client's, not yet
        put back by ``_accepted``) is a ScenarioError; the core checks the ranges."""
        return Setup(
            features=_choice(feature_labels(), self.features), law=_choice(LAWS, self.law),
            interaction=_choice(INTERACTIONS, self.interaction), depth=_choice(DEPTHS, self.depth),
            depth_value=_number(self.depth_value), adaptive=_choice(GAINS, self.gain_type) == "adaptive",
            gain=_number(self.gain), at_zero=_number(self.at_zero),
            at_infinity=_number(self.at_infinity), slope_at_zero=_number(self.slope),
            dt=_number(self.dt), pixel_sigma=_number(self.noise),
            fx_scale=_number(self.fx_scale), fy_scale=_number(self.fy_scale),
            cx_offset=_number(self.cx_offset), cy_offset=_number(self.cy_offset),
            learned_samples=int(round(_number(self.learned_samples))),
            broyden_alpha=_number(self.broyden_alpha),
            broyden_start=_choice(BROYDEN_STARTS, self.broyden_start),
            inverse=_choice(INVERSES, self.inverse), rig_error=_number(self.rig_error),
            gain_diagonal=self._read_diagonal() if self.has_diagonal else None, torque=self.torque,
            controls=tuple((key, self._control_value(CONTROLS[key], widgets))
                           for key, widgets in self.control_widgets.items() if key != START_KEY))

    def _control_value(self, control: Control, widgets: tuple[viser.GuiInputHandle, ...]) -> Any:
        """What a lesson control's widgets hold; an option it does not offer, or numbers that are not finite (a
        client's, not yet put back by ``_accepted``), is a ScenarioError."""
        widget = widgets[0]
        if control.kind == "choice":
            if widget.value not in widget.options:
                raise ScenarioError("This lesson", f"{widget.label} = {_shown(widget.value)}",
                                    f"is not one of {_listed(tuple(widget.options))}")
            return widget.value
        if control.kind == "bool":
            return bool(widget.value)
        if control.kind in ("number", "whole"):
            value = _number(widget)
            return int(round(value)) if control.kind == "whole" else value
        values = tuple(v for w in widgets for v in w.value)
        if len(values) != 3 * len(widgets) or not all(isinstance(v, (int, float)) and math.isfinite(v)
                                                      for v in values):
            raise ScenarioError("This lesson", f"{control.label} = {_shown(values)}", "must be finite numbers")
        return tuple(float(v) for v in values)

    def _read_diagonal(self) -> tuple[float, ...]:
        text = self.gain_diagonal.value.strip().strip("[]()")
        try:
            values = tuple(float(v) for v in re.split(r"[,;\s]+", text) if v)
        except ValueError:
            values = ()
        if not values or not all(math.isfinite(v) for v in values):
            raise ScenarioError("Setup", f"Gain diagonal = {_shown(self.gain_diagonal.value)}",
                                "must be finite numbers separated by commas (one per task component, or one for all)")
        return values

    def write_setup(self, setup: Setup, keep_comparison: bool = False) -> None:
        """The Setup folder from ``setup``; the second run of Compare back to the lesson's default, unless
        ``keep_comparison`` and the one picked is still on offer (another variant shown, the same second run)."""
        with self.syncing_widgets():
            stereo = setup.law in STEREO_LAWS
            laws = tuple((STEREO_LAWS if stereo else MONO_LAWS).values())
            if tuple(self.law.options) != laws:
                self.law.options = laws
            picked = self.compare_with.value
            comparisons = (*self.variants.values(), *(STEREO_COMPARISONS if stereo else COMPARISONS))
            if tuple(self.compare_with.options) != comparisons:
                self.compare_with.options = comparisons
            more_picked = [w.value for w in self.compare_more]
            for widget in self.compare_more:
                if tuple(widget.options) != (NO_RUN, *comparisons):
                    widget.options = (NO_RUN, *comparisons)
            self.inverse.value = INVERSES[setup.inverse]
            self.rig_error.value = setup.rig_error
            # a lesson with a perfect rig has no error to scale
            self.rig_error.disabled = stereo and setup.rig_error == 0.0
            self.features.value = feature_type(setup.features).label
            self.law.value = LAWS[setup.law]
            self.interaction.value = INTERACTIONS[setup.interaction]
            self.learned_samples.value = setup.learned_samples
            self.broyden_alpha.value = setup.broyden_alpha
            self.broyden_start.value = BROYDEN_STARTS[setup.broyden_start]
            self.depth.value = DEPTHS[setup.depth]
            self.depth_value.value = setup.depth_value
            self.torque, self.has_diagonal = setup.torque, setup.gain_diagonal is not None
            self.gain_type.value = GAINS["adaptive" if setup.adaptive and not setup.torque else "constant"]
            label = "Gain K_P (PD law)" if setup.torque else GAIN_LABEL
            if self.gain.label != label:
                self.gain.label = label
            coarse = setup.torque and setup.gain >= 10.0  # a K_P of hundreds: whole numbers from 1
            self.gain.min, self.gain.step = (1.0, 1.0) if coarse else (0.05, 0.05)
            self.gain.max = max(5.0, 2.0 * setup.gain) if setup.torque else max(5.0, setup.gain)
            self.gain.value = setup.gain
            self.gain_diagonal.value = ", ".join(f"{v:g}" for v in setup.gain_diagonal or ())
            self.at_zero.value, self.at_infinity.value = setup.at_zero, setup.at_infinity
            self.slope.value = setup.slope_at_zero
            self.dt.value = setup.dt
            self.noise.value = setup.pixel_sigma
            self.fx_scale.value, self.fy_scale.value = setup.fx_scale, setup.fy_scale
            self.cx_offset.value, self.cy_offset.value = setup.cx_offset, setup.cy_offset
            if stereo:  # the study's contrast: the simplified law against the one that keeps the transforms
                other = "simplified_stereo_2d_point" if setup.law != "simplified_stereo_2d_point" else \
                    "stereo_2d_point"
                default = f"law {STEREO_LAWS[other]}"
            else:
                default = "law: PBVS" if setup.law != "pbvs" else "law: IBVS"
                if self.measured:
                    default = "L-hat: desired L(s*)"
            keep = keep_comparison and picked in comparisons and picked != self.variant.value
            self.compare_with.value = picked if keep else self._default_variant() or default
            for widget, value in zip(self.compare_more, more_picked):
                widget.value = value if keep_comparison and value in comparisons else NO_RUN
            if not keep_comparison:  # a new lesson opens with one run, as a fresh page does
                self.compare.value = False
                for widget in (self.compare_with, *self.compare_more):
                    widget.disabled = True
            for key, value in setup.controls:
                if key in self.control_widgets:
                    self._write_control(CONTROLS[key], self.control_widgets[key], value)
            self._enable_relevant()

    def _write_control(self, control: Control, widgets: tuple[viser.GuiInputHandle, ...], value: Any) -> None:
        """A lesson control's widgets from ``value`` (a choice's value the widget lacks is added to its options)."""
        if control.kind == "choice" and value not in widgets[0].options:
            widgets[0].options = (*widgets[0].options, value)
        if control.kind in ("pose", "angles"):
            for i, widget in enumerate(widgets):
                widget.value = tuple(float(v) for v in value[3 * i:3 * i + 3])
        else:
            widgets[0].value = float(value) if control.kind in ("number", "whole") else value

    def set_lesson(self, scenario: Scenario) -> None:
        """What the lesson offers: its target's feature types (only "points" when its task selects points,
        ``features.points``), its variants in the Variant picker (lesson's run first) and, through
        ``write_setup``, in Compare; its own controls in the "This lesson" folder."""
        self.set_target_kind(scenario.target.kind, points_only=scenario.task_points is not None)
        self._build_controls(scenario)
        self.task_points = scenario.task_points is not None
        #: features measured in the rendered image: PBVS would need a pose estimate, so Compare starts elsewhere
        self.measured = scenario.measurement.source == "image" and scenario.measurement.pose != "estimated"
        self.image_measured = scenario.measurement.source == "image"
        self.variants = {name: label for name, (label, _) in scenario.lesson.variants.items()}
        with self.syncing_widgets():
            options = (LESSON_RUN, *self.variants.values())
            if tuple(self.variant.options) != options:
                self.variant.options = options
            self.variant.value = LESSON_RUN
            self.variant.visible = bool(self.variants)

    def _default_variant(self) -> str | None:
        """The second run a lesson with variants compares with first: the variant after the one shown."""
        if not self.variants:
            return None
        labels = list(self.variants.values())
        shown = self.variant.value
        return labels[(labels.index(shown) + 1) % len(labels)] if shown in labels else labels[0]

    def set_target_kind(self, kind: str, points_only: bool = False) -> None:
        """Offer only the feature types that the lesson's target allows (the registry's ``allowed_for``)."""
        allowed = [f for f in allowed_for(kind) if not points_only or f == "points"]
        options = tuple(feature_type(f).label for f in allowed)
        if not options:  # target.kind "point", which no feature type takes: the picker is hidden, with a placeholder
            options = (feature_type("points").label,)
        with self.syncing_widgets():
            if tuple(self.features.options) != options:
                self.features.options = options

    def comparison(self) -> tuple[str, dict[str, Any]] | None:
        """(label, overrides) of the second run, or None when not comparing (a value None removes the key).

        A variant of the lesson comes as ``{VARIANT_KEY: name}``: the session runs that variant as the lesson
        sets it, from the same start."""
        runs = self.comparisons_picked()
        return runs[0] if runs else None

    def comparisons_picked(self) -> list[tuple[str, dict[str, Any]]]:
        """(label, overrides) of each run compared with the shown one (the second, then a third and a fourth
        when picked); empty when not comparing."""
        if not self.compare.value:
            return []
        out = []
        for widget in (self.compare_with, *self.compare_more):
            if widget is not self.compare_with and widget.value == NO_RUN:
                continue
            if widget.value not in self.comparisons:
                raise ScenarioError("Setup", f"{widget.label} = {_shown(widget.value)}",
                                    f"is not one of {_listed(tuple(self.comparisons))}")
            out.append((widget.value, self._change(*self.comparisons[widget.value])))
        return out

    def _change(self, key: str, value: Any) -> dict[str, Any]:
        """The overrides of one compared run: ``key`` set to ``value`` (scaled from the run shown, for ×2 and
        ×½), and what that change implies."""
        if value in _FACTORS:
            if key == "control.gain" and (self.has_diagonal or self.torque):
                raise ScenarioError("Setup", f"Compare: gain {value}", "this lesson's gain is a matrix or a PD "
                                    "law's: compare another setting")
            shown = float(self.gain.value if key == "control.gain" else self.dt.value)
            value = round(shown * _FACTORS[value], 6)
        change: dict[str, Any] = {key: value}
        if self.stereo and key == "control.law" and value != "point_2d_z_direct":
            change["control.as_printed"] = None  # a reading of eq. (18), meaningless for the other laws
        if self.task_points and key == "control.law" and value != "ibvs":
            change["features.points"] = None  # the points a task selects are IBVS's (as the lesson's variants do)
        return change

    def show_lesson(self, title: str, scenario: Scenario) -> None:
        with self.syncing_widgets():
            self.lesson.value = title
            self.text.content = lesson_markdown(scenario)

    def show_timeline(self, k: int, last: int, start: Any = None) -> None:
        """The timeline at frame k of ``last``, and the start pose's boxes at ``start``, the start of the run
        shown (None: no run)."""
        with self.syncing_widgets():
            if self.timeline.max != max(last, 1):
                self.timeline.max = max(last, 1)
            self.timeline.value = min(k, last)
            self._show_start(start)

    def _show_start(self, start: Any) -> None:
        """The start pose's boxes (a lesson control) hold the start of the first run shown: the lesson's, a
        dragged one, a Basin cell's; when a start is dragged, the drag wins and the boxes show it."""
        widgets = self.control_widgets.get(START_KEY)
        if widgets is None or start is None:
            return
        start = tuple(float(v) for v in start)
        position, angles = widgets
        position.value, angles.value = start[:3], start[3:]

    # ------------------------------------------------------------------ the lesson's own controls

    def _build_controls(self, scenario: Scenario) -> None:
        """The "This lesson" folder for ``scenario``: the old lesson's widgets removed, a widget per own control
        (``lesson_controls.CONTROLS``), then the Setup widgets its other controls name; hidden when empty."""
        for widgets in self.control_widgets.values():
            for widget in widgets:
                self._good.pop(id(widget), None)
                self._whole.discard(id(widget))
                widget.remove()
        if self.controls_note is not None:
            self.controls_note.remove()
        self.control_widgets, self.controls_note = {}, None
        own, labels = own_controls(scenario), setup_labels(scenario)
        with self.lesson_folder:
            for control in own:
                widgets = self._add_control(control, scenario)
                self.control_widgets[control.key] = widgets
                for widget in widgets:
                    self._good[id(widget)] = widget.value
                    if control.kind == "whole":
                        self._whole.add(id(widget))
                    self._wire_control(control, widget)
            if labels:
                named = ", ".join(f"**{html.escape(label, quote=False)}**" for label in labels)
                self.controls_note = self.gui.add_markdown(f"In the Setup folder: {named}")
        self.lesson_folder.visible = bool(own or labels)
        self.fold(self.folded, self.projector)  # the Setup folder shown when folded if this lesson points to it

    def _add_control(self, control: Control, scenario: Scenario) -> tuple[viser.GuiInputHandle, ...]:
        """The widgets of one control, holding the lesson's value (``lesson_controls.value_in``)."""
        gui, value, hint = self.gui, value_in(scenario, control.key), control.hint
        if control.kind == "choice":
            return (gui.add_dropdown(control.label, options_for(scenario, control), initial_value=value, hint=hint),)
        if control.kind == "bool":
            return (gui.add_checkbox(control.label, bool(value), hint=hint),)
        if control.kind in ("number", "whole"):  # a float, so that a client's fraction is refused, not cut
            return (gui.add_number(control.label, float(value), min=control.low, max=control.high,
                                   step=control.step, hint=hint),)
        if control.kind == "angles":
            return (gui.add_vector3(control.label, tuple(float(v) for v in value), min=(control.low,) * 3,
                                    max=(control.high,) * 3, step=control.step, hint=hint),)
        return (gui.add_vector3(f"{control.label} x, y, z (m)", tuple(float(v) for v in value[:3]),
                                min=(-POSE_REACH_M,) * 3, max=(POSE_REACH_M,) * 3, step=POSE_STEP_M, hint=hint),
                gui.add_vector3(f"{control.label} θu x, y, z (deg)", tuple(float(v) for v in value[3:]),
                                min=(-POSE_ANGLE_DEG,) * 3, max=(POSE_ANGLE_DEG,) * 3, step=POSE_STEP_DEG,
                                hint=hint))

    def _wire_control(self, control: Control, widget: viser.GuiInputHandle) -> None:
        @widget.on_update
        def _(event: viser.GuiEvent) -> None:
            if self._accepted(event) and not self._quiet():
                self._control_changed(control)

    def _control_changed(self, control: Control) -> None:
        """A lesson control changed: the start pose moves the start as a drag does; any other key simulates the
        run again (the session builds the scene again when the key is one it is built from)."""
        if control.key == START_KEY:
            position, angles = self.control_widgets[START_KEY]
            self.dispatch(StartLoaded(tuple(float(v) for v in (*position.value, *angles.value))))
            return
        self._enable_relevant()  # e.g. measurement.source decides whether the pixel noise acts
        self.setup_changed()  # a key the scene is built from (the goal, the camera model) rebuilds it there


def run_label(scenario: Scenario) -> str:
    """A run's name in the legend and the status: its law (and L-hat), or a stereo law with its inverse and rig."""
    c, setup = scenario.control, rig_setup(scenario)
    if setup is not None:
        rig = "" if setup.miscalibrated else ", perfect rig"
        inverse_ = ", plain L⁺" if c.inverse == "plain" else ""
        return f"{STEREO_LAWS[c.law]}{inverse_}{rig}"
    law = LAW_KINDS[c.law]
    return f"{law.label}, L-hat {c.interaction}" if law.estimates_interaction else law.label


def scenario_for(base: Scenario, setup: Setup, start: tuple[float, ...] | None) -> Scenario:
    """The lesson's scenario with the Setup folder's values, the lesson's own controls (``Setup.controls``, as
    overrides of the values that differ from the lesson's) and a dragged start pose written in."""
    raw = copy.deepcopy(dict(base.raw))
    if rig_setup(base) is not None:
        _write_rig_setup(raw, setup)
    else:
        _write_camera_setup(raw, setup)
    if start is not None:
        write_start(raw, start)
    return load_scenario(raw, source=base.source, overrides=overrides(base, setup.controls))


def write_start(raw: dict, start: tuple[float, ...]) -> None:
    """A dragged start in a scenario table: ``start.cMo``; a robot's start joints (``robot.q_start``) give way
    to it, and become the seed of its inverse kinematics (so the arm keeps its elbow on the same side)."""
    raw["start"] = {"cMo": [float(v) for v in start]}
    robot = raw.get("robot")
    if isinstance(robot, dict) and "q_start" in robot:
        robot = dict(robot)
        q_start = robot.pop("q_start")
        robot.setdefault("q_seed", q_start)
        raw["robot"] = robot


def with_start(scenario: Scenario, start: tuple[float, ...] | None) -> Scenario:
    """``scenario`` started from a dragged start (unchanged when ``start`` is None)."""
    if start is None:
        return scenario
    raw = copy.deepcopy(dict(scenario.raw))
    write_start(raw, start)
    return load_scenario(raw, source=scenario.source)


def _write_camera_setup(raw: dict, setup: Setup) -> None:
    control = dict(raw.get("control", {}))
    control.pop("gain", None)
    control.pop("adaptive_gain", None)
    control.update(law=setup.law, interaction=setup.interaction, depth=setup.depth,
                   depth_value=setup.depth_value, dt=setup.dt, learned_samples=setup.learned_samples,
                   broyden_alpha=setup.broyden_alpha, broyden_start=setup.broyden_start)
    if setup.gain_diagonal is not None:
        control["gain"] = [float(v) for v in setup.gain_diagonal]
    elif setup.adaptive and not setup.torque:
        control["adaptive_gain"] = {"at_zero": setup.at_zero, "at_infinity": setup.at_infinity,
                                    "slope_at_zero": setup.slope_at_zero}
    else:
        control["gain"] = setup.gain
    raw["control"] = control
    raw["features"] = {**raw.get("features", {}), "type": setup.features}
    if setup.law != "ibvs":  # the points a task selects are IBVS's (the lesson's own PBVS variants drop them too)
        raw["features"].pop("points", None)
    raw["noise"] = {**raw.get("noise", {}), "pixel_sigma": setup.pixel_sigma}
    raw["calibration"] = {**raw.get("calibration", {}), "fx_scale": setup.fx_scale,
                          "fy_scale": setup.fy_scale, "cx_offset": setup.cx_offset,
                          "cy_offset": setup.cy_offset}


def _write_rig_setup(raw: dict, setup: Setup) -> None:
    """A stereo lesson's few settings: law, gain, dt, inverse, noise, rig error scale."""
    control = dict(raw.get("control", {}))
    control.update(law=setup.law, gain=setup.gain, dt=setup.dt, inverse=setup.inverse)
    if setup.law != "point_2d_z_direct":
        control.pop("as_printed", None)
    raw["control"] = control
    raw["noise"] = {**raw.get("noise", {}), "pixel_sigma": setup.pixel_sigma}
    if not 0.0 <= setup.rig_error <= RIG_ERROR_MAX:  # the browser keeps to the range; a client may not
        raise ScenarioError("Setup", f"Rig error × = {setup.rig_error:g}",
                            f"must be from 0 to {RIG_ERROR_MAX:g} (times the lesson's calibration error)")
    if setup.rig_error == 0.0:
        raw.pop("calibration", None)
    elif setup.rig_error != 1.0 and "calibration" in raw:
        raw["calibration"] = scaled_stereo_error(raw["calibration"], setup.rig_error)
