"""The plots of a tab (viser's uPlot): ||e|| (log scale), the camera velocity in two plots (translation,
rotation), cond(L-hat), the feature errors, the L-hat and depth errors, a robot's commands and joints.

What each plot shows comes from the core: the curves, titles, axis labels
with their units and the y ranges with their ticks are made by
``vsdemo.views.plots`` (``error_plot``, ``twist_plots``,
``feature_error_plot``, ``condition_plot``, ``log_ticks``); this file picks
colours and dashes and sends samples. All plots have time in seconds on x,
fixed to the whole run, and grow up to the frame being shown, so playback
draws them and scrubbing rewinds them. A comparison holds up to four runs:
the error, cond and L-hat plots one curve per run in its colour
(``palette.RUN_COLORS``); the twist plots each run in its colour with the
components told apart by the dash (x solid, y dashed, z dotted). When the
runs regulate different features (PBVS's pose against IBVS's image points)
the error plot shows each one's ||e(t)|| / ||e(0)||. A run that ended
earlier stops where it ended (its later samples are sent as +inf, which
uPlot leaves undrawn: it accepts no null in viser's float arrays). The
feature plot names each component by the core's ``Result.feature_labels``.
At most ``PLOT_POINTS`` samples go to the browser.

The command plot shows what the platform was commanded, named by the core
(``Result.command_name`` and ``command_labels``) with the unit of each
component (``vsdemo.views.robots.command_units``): a free camera's twist
(the translation and rotation plots), a robot's joint velocities (rad/s or
m/s by joint kind) or torques (N m or N), one curve per joint in the joint's
colour. A comparison of two kinds of command (torques against joint
velocities) puts the second run's in a plot of its own. A robot run adds the
joint plots: each joint's position (degrees for the revolute joints, metres
for the prismatic ones on a plot of their own: one unit per axis) between its
lower and upper limits (dotted, in the joint's colour), drawn over the whole
run so a joint nearing its limit shows. Every plot zooms: drag across it for a
time span, double-click for the whole run (uPlot's own).

A run that estimates its depths on line (``control.depth = "estimated"``) adds
the depth plot: each point's |Z-hat - Z| in metres against time, on a log scale
(the helix paper's Fig. 8), from the core's ``vsdemo.views.depth_errors``.
"""

from __future__ import annotations

import dataclasses

import math
import re

import numpy as np
import viser
import viser.uplot as up

from ..control.registry import LAW_KINDS
from ..features.registry import FEATURE_TYPES
from ..sim import Result
from ..views import DepthErrors
from ..views.plots import (TRANSLATION_NAMES, AxisTicks, PlotCurves, command_ticks, condition_plot, error_plot,
                           estimate_plot, feature_error_plot, ghost_error, log_ticks, run_events, run_mark,
                           twist_plots)
from ..views.robots import RobotDrawing, command_units
from . import palette

PLOT_POINTS = 300
#: the name of the previous run's error in the error plot
GHOST_LABEL = "before the change"
#: the translation plot's series of one free-camera run (the rotation plot's are ωx, ωy, ωz)
VELOCITY_LABELS = TRANSLATION_NAMES
#: what uPlot leaves undrawn after a run's end (it draws NaN as a plunge; +inf maps off the canvas)
GAP = math.inf
#: feature types whose components are one quantity each (not per point or per line): one colour per component;
#: the registry's types drawn as one ellipse or one region (their overlay), and the laws that regulate features of
#: their own (PBVS's and 2.5D's 3D features, ``control/registry.py``)
WHOLE_IMAGE_FEATURES = tuple(name for name, entry in FEATURE_TYPES.items()
                             if entry.overlay in ("ellipse", "moments")) + tuple(
    name for name, kind in LAW_KINDS.items() if kind.regulates is not None)
#: the command plot's title for a robot's commands, by ``Result.command_name``
COMMAND_TITLES = {"joint velocities": "Joint velocities q̇", "joint torques": "Joint torques u"}
#: the line above the plots that says how they zoom
ZOOM_HINT = ('<div style="color:#666;font-size:0.85em;margin:0 12px">Drag across a plot to zoom into a time '
             'span; double-click it for the whole run.</div>')
#: the joint plots' axes: revolute joints in degrees, prismatic ones in metres (each on its plot)
JOINT_AXES = {"deg": "joint angle (deg)", "m": "joint position (m)"}
#: the dash of run r where the colour tells components (joints, points) apart: the first solid
RUN_DASHES: tuple[tuple[float, ...], ...] = ((), (6.0, 4.0), (2.0, 3.0), (10.0, 3.0, 2.0, 3.0))
#: the dash of twist component x, y, z where the colour tells the compared runs apart
COMPONENT_DASHES: tuple[tuple[float, ...], ...] = ((), (7.0, 4.0), (2.0, 3.0))
#: a short legend: names and colours only (uPlot's live legend repeats "name: value" for every series)
LEGEND = up.Legend(show=True, live=False)
#: a plot of one curve says what it is in its title and axis label: no legend (room for the curve)
NO_LEGEND = up.Legend(show=False)
PADDING = (14, 18, 0, 0)
#: the x axis of every plot: time in seconds, sized tight (uPlot's default leaves 80 px under the curves)
TIME_AXIS = up.Axis(label="time (s)", size=30, labelSize=20, ticks={"size": 4})


def _samples(n: int) -> np.ndarray:
    """Indices 0..n-1, at most PLOT_POINTS of them, the last one kept."""
    if n <= PLOT_POINTS:
        return np.arange(n)
    return np.unique(np.append(np.linspace(0, n - 1, PLOT_POINTS).astype(int), n - 1))


def _dash(pattern: tuple[float, ...]) -> dict[str, tuple[float, ...]]:
    return {"dash": pattern} if pattern else {}


def _run_dash(r: int) -> dict[str, tuple[float, ...]]:
    return _dash(RUN_DASHES[r % len(RUN_DASHES)])


def _dash_word(r: int) -> str:
    """How run r's curves are drawn where the colour tells components apart, in words."""
    return ("solid", "dashed", "dotted", "dash-dotted")[r % len(RUN_DASHES)]


def _x_scale(duration: float) -> up.Scale:
    return up.Scale(time=False, auto=False, range=(0.0, max(duration, 1e-6)))


def _y_scale(ticks: AxisTicks) -> up.Scale:
    """The fixed y range of ``ticks`` (log 10 when it is a log axis)."""
    if ticks.log:
        return up.Scale(distr=3, log=10, auto=False, range=(ticks.low, ticks.high))
    return up.Scale(auto=False, range=(ticks.low, ticks.high))


def _axes(label: str, ticks: AxisTicks) -> tuple[up.Axis, up.Axis]:
    """Time on x; on y the core's ticks, each labelled (uPlot's own labels round 0.0001 to "0")."""
    return (TIME_AXIS,
            up.Axis(label=label, ticks={"show": False}, splits=ticks.ticks, values=ticks.labels, size=52))


def scaled_axes(axes, scale: float) -> tuple:  # type: ignore[no-untyped-def]
    """``axes`` with their tick and label fonts, and the room they take, ``scale`` times uPlot's (projector
    mode: uPlot draws axes on a canvas, which the page's CSS does not scale)."""
    if scale == 1.0:
        return tuple(axes)
    out = []
    for axis in axes:
        axis = dict(axis)
        axis["font"] = f"{12 * scale:.0f}px system-ui, sans-serif"
        axis["labelFont"] = f"bold {12 * scale:.0f}px system-ui, sans-serif"
        axis["size"] = round(axis.get("size", 50) * scale)
        axis["labelSize"] = round(axis.get("labelSize", 20) * scale)
        out.append(up.Axis(**axis))  # type: ignore[misc]
    return tuple(out)


def _empty_plot(gui, series: str, title: str, height: int, visible: bool = True):  # type: ignore[no-untyped-def]
    """A plot of one placeholder curve, filled by ``show_runs``."""
    return gui.add_uplot(
        (np.zeros(2), np.ones(2)), (up.Series(label="t (s)"), up.Series(label=series)), title=title,
        scales={"x": _x_scale(1.0)}, axes=(TIME_AXIS, up.Axis(label="", ticks={"show": False})),
        legend=LEGEND, height=height, padding=PADDING, visible=visible)


def _set(plot: viser.GuiUplotHandle, curves: PlotCurves, series: list[up.Series], duration: float,
         text_scale: float = 1.0) -> None:
    """Show the core's ``curves`` in ``plot``: title, series, fixed scales, axes (each option change rebuilds
    the chart in the browser: only changed options are sent)."""
    full = (up.Series(label="t (s)"), *series)
    if full != tuple(plot.series):
        plot.series = full
    plot.scales = {"x": _x_scale(duration), "y": _y_scale(curves.ticks)}
    axes = scaled_axes(_axes(curves.axis_label, curves.ticks), text_scale)
    if axes != tuple(plot.axes or ()):
        plot.axes = axes
    if plot.title != curves.title:
        plot.title = curves.title
    legend = LEGEND if len(series) > 1 else NO_LEGEND
    if plot.legend != legend:
        plot.legend = legend


def feature_series(feature_type: str, labels: tuple[str, ...]) -> list[up.Series]:
    """One series per feature component, named by the core's label.

    Components of point i / line i / segment i share point colour i (the first
    solid, the others dashed), as in the image; whole-image features get one
    colour per component.
    """
    out = []
    seen: dict[int, int] = {}
    for c, label in enumerate(labels):
        match = re.search(r"(\d+)$", label)
        if match and feature_type not in WHOLE_IMAGE_FEATURES:
            group = int(match.group(1)) - 1
            order = seen.get(group, 0)
            seen[group] = order + 1
        else:
            group, order = c, 0
        dash = {"dash": (6.0, 4.0)} if order == 1 else ({"dash": (2.0, 3.0)} if order >= 2 else {})
        out.append(up.Series(label=label, stroke=palette.css(palette.point_color(group)), width=2, **dash))
    return out


def _run_series(curves: PlotCurves) -> list[up.Series]:
    """One series per run, in the run's colour, the runs after the first dashed (two laws that decrease their
    errors alike draw one curve over the other: both stay visible)."""
    return [up.Series(label=name, stroke=palette.css(palette.run_color(r)), width=2, **_run_dash(r))
            for name, r in zip(curves.names, curves.runs)]


def _twist_series(curves: PlotCurves) -> list[up.Series]:
    """One run: x, y, z in red, green, blue; a comparison: each run in its colour, the components dashed."""
    comparing = len(set(curves.runs)) > 1
    out = []
    for name, r, c in zip(curves.names, curves.runs, curves.components):
        if comparing:
            out.append(up.Series(label=name, stroke=palette.css(palette.run_color(r)), width=2,
                                 **_dash(COMPONENT_DASHES[c])))
        else:
            out.append(up.Series(label=name, stroke=palette.css(palette.VELOCITY_COLORS[c]), width=2))
    return out


def _column(values: np.ndarray, idx: np.ndarray, last: int) -> np.ndarray:
    """values[idx], with GAP after the run's last sample ``last``."""
    column = values[np.minimum(idx, last)].astype(float)
    column[idx > last] = GAP
    return column


def _log_column(values: np.ndarray, idx: np.ndarray, last: int) -> np.ndarray:
    """``_column`` for a log axis: zero, NaN and negatives stay undrawn."""
    column = _column(values, idx, last)
    column[~(column > 0)] = GAP
    return column


class Plots:
    """The charts of one tab: error, velocity, cond (under the camera image), features (own tab), and the
    plots only some runs have (L-hat error, depth error, a robot's joints)."""

    def __init__(self, gui: viser.GuiApi, features_tab: object | None = None):
        """The plots in the current GUI container; the feature plot in ``features_tab``."""
        self.gui = gui
        self.runs: list[Result] = []
        #: the axes' fonts over uPlot's own (projector mode: ``Session.set_projector``)
        self.text_scale = 1.0
        #: the run before the last change of a setting, and its error as the error plot draws it
        self.ghost: Result | None = None
        self.ghost_curve: np.ndarray | None = None
        #: each run's events (``views.plots.run_events``) and the error plot's marker series, (run, kind) each
        self.events: list[tuple[tuple[int, str], ...]] = []
        self.event_series: list[tuple[int, str]] = []
        #: how to zoom (uPlot's drag and double-click: the SCARA's torque peaks take the first 0.1 s of 15 s)
        self.zoom_hint = gui.add_html(ZOOM_HINT)
        self.error = _empty_plot(gui, "||e||", "Error norm ||e|| (log scale)", 210)
        #: the plots after the error's: projector mode's folded panel shows the error alone (``fold``)
        self.more = gui.add_folder("More plots")
        with self.more:
            #: the translation velocity of a twist (a free camera's, an end-effector's), or a robot's commands
            self.velocity = _empty_plot(gui, "vx", "Camera translation v (m/s)", 190)
            #: the rotation velocity of a twist (hidden for a robot's commands)
            self.rotation = _empty_plot(gui, "ωx", "Camera rotation ω (rad/s)", 190)
            #: a comparison's second run when it commands another kind of thing (joint velocities beside torques)
            self.command_second = _empty_plot(gui, "command", "Command", 200, visible=False)
            #: a robot run's joint positions between their limits: revolute joints in degrees, prismatic ones in
            #: metres on a plot of their own (on one plot, the SCARA's quill crossed the elbow's limit line)
            self.joints = _empty_plot(gui, "joint", "Joint angles and their limits", 230, visible=False)
            self.joints_m = _empty_plot(gui, "joint", "Prismatic joints and their limits", 170, visible=False)
            #: the condition number of the matrix each run's law inverted, per iteration
            self.condition = _empty_plot(gui, "cond", "Condition number cond(L-hat) (log scale)", 180)
            #: which runs each command plot holds (``show_runs``), and whether the main one shows twists
            self.command_runs: tuple[list[int], list[int]] = ([], [])
            self.twist_command = True
            self.robots: list[RobotDrawing | None] = []
            self.joint_runs: list[int] = []
            self.estimate = _empty_plot(gui, "L-hat error", "Estimated L: ||L-hat - L|| / ||L|| (log scale)", 170,
                                        visible=False)
            self.estimate_runs: list[int] = []
            #: the depth estimate's error per point (runs with control.depth = "estimated")
            self.depth = _empty_plot(gui, "|Z-hat - Z|", "Depth estimate error |Z-hat - Z| (m, log scale)", 240,
                                     visible=False)
            self.depths: list[DepthErrors | None] = []
            self.depth_runs: list[int] = []
        #: what the error, twist, feature and cond plots show (the core's ``PlotCurves``), set by ``show_runs``
        self.curves: dict[str, PlotCurves] = {}
        if features_tab is not None:
            with features_tab:  # type: ignore[attr-defined]
                self.features = _empty_plot(gui, "s - s*", "Feature errors s - s*", 320)
        else:
            self.features = _empty_plot(gui, "s - s*", "Feature errors s - s*", 320)

    def fold(self, folded: bool) -> None:
        """The error plot alone (``folded``: projector mode's lecture), or every plot."""
        self.more.visible = not folded

    def show_runs(self, runs: list[Result], labels: list[str],
                  robots: list[RobotDrawing | None] | None = None,
                  depths: list[DepthErrors | None] | None = None, ghost: Result | None = None) -> None:
        """New runs (1 to 4): series, names, units and the time range; ``robots[r]`` the drawing of run r's
        robot (or None), ``depths[r]`` its depth estimate's error (or None); ``ghost`` the run shown before the
        last change of a setting, whose error is drawn whole, faded (``views.plots.ghost_error``)."""
        self.runs = runs
        self.robots = list(robots) if robots is not None else [None] * len(runs)
        self.depths = list(depths) if depths is not None else [None] * len(runs)
        duration = max(r.time for r in runs)
        error = error_plot(runs, labels)
        self.ghost = ghost
        self.ghost_curve = ghost_error(error, runs, ghost)
        error_series = _run_series(error)
        if self.ghost_curve is not None and ghost is not None:
            error = dataclasses.replace(error, ticks=log_ticks(np.concatenate([*error.curves, self.ghost_curve])))
            error_series.append(up.Series(label=GHOST_LABEL, stroke=palette.css(palette.GHOST_RUN), width=1.5,
                                          **_dash((6.0, 4.0))))
        error_duration = max(duration, ghost.time) if self.ghost_curve is not None and ghost is not None \
            else duration
        # the events on each run's error curve (a point leaving the image, a joint limit...): a marker per kind
        self.events = [run_events(r) for r in runs]
        self.event_series = [(r, kind) for r, events in enumerate(self.events)
                             for kind in dict.fromkeys(kind for _, kind in events)]
        for r, kind in self.event_series:
            mark = f" {run_mark(r)}" if len(runs) > 1 else ""
            color = palette.css(palette.EVENT_COLORS.get(kind, palette.run_color(r)))
            error_series.append(up.Series(label=f"◆ {kind}{mark}", stroke=color, width=0,
                                          points={"show": True, "size": 10, "fill": color, "stroke": "#222"}))
        _set(self.error, error, error_series, error_duration, self.text_scale)
        condition = condition_plot(runs, labels)
        _set(self.condition, condition, _run_series(condition), duration, self.text_scale)
        self.curves = {"error": error, "condition": condition}

        self.twist_command = all(_is_twist(r) for r in runs)
        self.rotation.visible = self.twist_command
        if self.twist_command:
            self.command_runs = (list(range(len(runs))), [])
            translation, rotation = twist_plots(runs, labels)
            _set(self.velocity, translation, _twist_series(translation), duration, self.text_scale)
            _set(self.rotation, rotation, _twist_series(rotation), duration, self.text_scale)
            self.curves.update(translation=translation, rotation=rotation)
            self.command_second.visible = False
        else:
            same = [r for r, run in enumerate(runs) if _command_kind(run) == _command_kind(runs[0])]
            other = [r for r in range(len(runs)) if r not in same]
            self.command_runs = (same, other)
            self._command_plot(self.velocity, same, labels, duration)
            self.command_second.visible = bool(other)
            if other:
                self._command_plot(self.command_second, other, labels, duration)
        self._joint_plot(labels, duration)

        features = feature_error_plot(runs, labels)
        _set(self.features, features, feature_series(runs[0].scenario.features, features.names), duration,
             self.text_scale)
        self.curves["features"] = features

        estimate = estimate_plot(runs, labels)
        self.estimate_runs = list(estimate.runs) if estimate is not None else []
        self.estimate.visible = estimate is not None
        if estimate is not None:
            _set(self.estimate, estimate, _run_series(estimate), duration, self.text_scale)
            self.curves["estimate"] = estimate
        self._depth_plot(labels, duration)

    def _depth_plot(self, labels: list[str], duration: float) -> None:
        """The depth plot of the runs that estimate their depths (hidden when none does): one curve per point
        in the point's colour, a compared run's dashed."""
        self.depth_runs = [r for r, depth in enumerate(self.depths) if depth is not None]
        self.depth.visible = bool(self.depth_runs)
        if not self.depth_runs:
            return
        comparing = len(self.runs) > 1
        series = [up.Series(label="t (s)")]
        for r in self.depth_runs:
            depth = self.depths[r]
            assert depth is not None
            for i, label in enumerate(depth.labels):
                mark = f" {run_mark(r)}" if comparing else ""
                series.append(up.Series(label=f"{label}{mark}", stroke=palette.css(palette.point_color(i)),
                                        width=2 if r == 0 else 1.5, **_run_dash(r)))
        if tuple(series) != tuple(self.depth.series):
            self.depth.series = tuple(series)
        ticks = log_ticks(np.concatenate([self.depths[r].error.reshape(-1) for r in self.depth_runs]))  # type: ignore[union-attr]
        self.depth.scales = {"x": _x_scale(duration), "y": _y_scale(ticks)}
        self.depth.axes = scaled_axes(_axes("|Z-hat - Z| (m)", ticks), self.text_scale)
        self.depth.title = "Depth estimate error |Z-hat - Z| (m, log scale)" + (
            ": " + ", ".join(f"{run_mark(r)} {labels[r]}" for r in self.depth_runs) if comparing else "")

    def _command_plot(self, plot: viser.GuiUplotHandle, members: list[int], labels: list[str],
                      duration: float) -> None:
        """A plot of the commands of runs ``members`` (one kind of command): one curve per component, in the
        joint's colour, named by the core with its unit; a compared run dashed."""
        runs = self.runs
        comparing = len(runs) > 1
        series = [up.Series(label="t (s)")]
        units_seen: list[str] = []
        for r in members:
            run = runs[r]
            units = _command_units(run, self.robots[r])
            for j, (label, unit) in enumerate(zip(run.command_labels, units)):
                name = f"{label} ({unit})" if unit else label
                if comparing:
                    name += f" {run_mark(r)}"
                series.append(up.Series(label=name, stroke=palette.css(palette.joint_color(j)),
                                        width=2 if r == 0 else 1.5, **_run_dash(r)))
                if unit and unit not in units_seen:
                    units_seen.append(unit)
        if tuple(series) != tuple(plot.series):
            plot.series = tuple(series)
        ticks = command_ticks([runs[r].command for r in members])
        plot.scales = {"x": _x_scale(duration), "y": _y_scale(ticks)}
        unit_words = ", ".join(units_seen)
        axes = scaled_axes(_axes(unit_words or "command", ticks), self.text_scale)
        if tuple(axes) != tuple(plot.axes or ()):
            plot.axes = axes
        first = runs[members[0]]
        title = COMMAND_TITLES.get(first.command_name, first.command_name.capitalize())
        title += f" ({unit_words})" if unit_words else ""
        if comparing:
            title += ": " + ", ".join(f"{run_mark(r)} {labels[r]} {_dash_word(r)}" for r in members)
        plot.title = title

    @property
    def joint_plots(self) -> dict[str, viser.GuiUplotHandle]:
        """The joint plots by unit: "deg" (revolute joints), "m" (prismatic ones)."""
        return {"deg": self.joints, "m": self.joints_m}

    def _joints_in(self, unit: str) -> list[int]:
        """The joints of the first robot run whose positions are in ``unit`` (none without a robot run)."""
        first = self.robots[self.joint_runs[0]] if self.joint_runs else None
        return [j for j, u in enumerate(first.units) if u == unit] if first is not None else []

    def _joint_plot(self, labels: list[str], duration: float) -> None:
        """The joint plots of the runs that move a robot, one per unit of the joints (hidden when none does)."""
        self.joint_runs = [r for r, robot in enumerate(self.robots) if robot is not None]
        for unit, plot in self.joint_plots.items():
            inside = self._joints_in(unit)
            plot.visible = bool(inside)
            if inside:
                self._one_joint_plot(plot, unit, inside, labels, duration)

    def _one_joint_plot(self, plot: viser.GuiUplotHandle, unit: str, inside: list[int], labels: list[str],
                        duration: float) -> None:
        """The plot of the joints ``inside`` (those in ``unit``): each run's curves, the first run's limits."""
        first = self.robots[self.joint_runs[0]]
        assert first is not None
        comparing = len(self.runs) > 1
        lower, upper = first.shown_limits
        low, high = float(lower[inside].min()), float(upper[inside].max())
        drawn = [self.robots[r] for r in self.joint_runs]
        values = [d.shown_joints[:, j] for d in drawn for j in inside if j < d.dof]  # type: ignore[union-attr]
        if values:  # a run pushed past its limit (it stops there): keep its curve on the plot
            seen = np.concatenate(values)
            seen = seen[np.isfinite(seen)]
            if seen.size:
                low, high = min(low, float(seen.min())), max(high, float(seen.max()))
        margin = 0.06 * max(high - low, 1e-6)
        scales: dict[str, up.Scale] = {"x": _x_scale(duration), unit: up.Scale(auto=False, range=(low - margin, high + margin))}
        axes = scaled_axes([TIME_AXIS, up.Axis(scale=unit, label=JOINT_AXES[unit], ticks={"show": False})],
                           self.text_scale)
        series = [up.Series(label="t (s)")]
        for r in self.joint_runs:
            robot = self.robots[r]
            assert robot is not None
            for j in inside:
                if j < robot.dof:
                    mark = f" {run_mark(r)}" if comparing else ""
                    series.append(up.Series(label=f"{robot.joint_names[j]} ({unit}){mark}", scale=unit,
                                            stroke=palette.css(palette.joint_color(j)), width=2 if r == 0 else 1.5,
                                            **_run_dash(r)))
        for j in inside:
            for end in ("min", "max"):
                series.append(up.Series(label=f"{first.joint_names[j]} {end}", scale=unit,
                                        stroke=palette.css(palette.joint_color(j)), width=1, dash=(2.0, 4.0)))
        if tuple(series) != tuple(plot.series):
            plot.series = tuple(series)
        plot.scales = scales
        if tuple(axes) != tuple(plot.axes or ()):
            plot.axes = tuple(axes)
        what = "Joint angles (deg)" if unit == "deg" else "Prismatic joints (m)"
        plot.title = f"{what} between their limits (dotted)" + (
            ": " + ", ".join(f"{run_mark(r)} {labels[r]}" for r in self.joint_runs) if comparing else "")

    def show_until(self, k: int) -> None:
        """The curves from t = 0 to iteration k (the runs of a comparison share dt)."""
        if not self.runs:
            return
        longest = max(self.runs, key=lambda r: r.iterations)
        k = int(min(max(k, 0), longest.iterations))
        idx = _samples(k + 1)
        if len(idx) == 1:  # uPlot wants two samples to draw a line
            idx = np.repeat(idx, 2)
        t = longest.t[idx]
        for name, plot, log in (("condition", self.condition, True), ("features", self.features, False),
                                ("estimate", self.estimate, True)):
            if name in self.curves:
                plot.data = (t, *self._measured(self.curves[name], idx, log))
        self._show_error(k)
        if self.depth_runs:
            columns = []
            for r in self.depth_runs:
                depth = self.depths[r]
                assert depth is not None
                for i in range(depth.error.shape[1]):
                    columns.append(_log_column(depth.error[:, i], idx, len(depth.error) - 1))
            self.depth.data = (t, *columns)
        if self.twist_command:
            self._show_twists(k)

        self._show_joints(k)
        if not self.twist_command:
            # commands u_0 .. u_(m-1) over t_0 .. t_(m-1); each run stops after its last step
            for plot, members in zip((self.velocity, self.command_second), self.command_runs):
                if members:
                    self._show_commands(plot, members, k)

    def _show_error(self, k: int) -> None:
        """The error plot up to iteration k, the events up to k on their runs' curves, and the ghost's error
        whole (its time axis as long as both)."""
        ghost, curve = self.ghost, self.ghost_curve
        if ghost is None or curve is None:
            longest = max(self.runs, key=lambda r: r.iterations)
            idx = self._with_events(_samples(k + 1), k)
            self.error.data = (longest.t[idx], *self._measured(self.curves["error"], idx, True),
                               *self._event_columns(idx, k))
            return
        last = max(k, ghost.iterations)
        idx = self._with_events(_samples(last + 1), k)
        t = idx * ghost.dt  # the runs of a tab share dt (a change of dt leaves no ghost)
        self.error.data = (t, *self._measured(self.curves["error"], idx, True, until=k),
                           _log_column(curve, idx, len(curve) - 1), *self._event_columns(idx, k))

    def _with_events(self, idx: np.ndarray, k: int) -> np.ndarray:
        """The samples ``idx`` and the iterations of the events up to k (a marker needs its own sample)."""
        ks = [e for events in self.events for e, _ in events if e <= k]
        idx = np.union1d(idx, np.array(ks, dtype=int)) if ks else idx
        return np.repeat(idx, 2) if len(idx) == 1 else idx

    def _event_columns(self, idx: np.ndarray, k: int) -> list[np.ndarray]:
        """A column per marker series: the run's error curve at its events of that kind up to k, a gap elsewhere."""
        columns = []
        error = self.curves["error"]
        for r, kind in self.event_series:
            column = np.full(len(idx), GAP)
            curve = next((c for c, run in zip(error.curves, error.runs) if run == r), None)
            for e, what in self.events[r]:
                if what == kind and e <= k and curve is not None and e < len(curve) and curve[e] > 0:
                    column[np.searchsorted(idx, e)] = float(curve[e])
            columns.append(column)
        return columns

    def _measured(self, curves: PlotCurves, idx: np.ndarray, log: bool, until: int | None = None) -> list[np.ndarray]:
        """The columns of a plot of measured quantities (one sample per iteration) at the samples ``idx``; a run
        ends at its last measurement or at iteration ``until`` (GAP after it), and a log plot leaves zero, NaN
        and negatives undrawn."""
        columns = []
        for curve, r in zip(curves.curves, curves.runs):
            last = min(len(curve), self.runs[r].iterations + 1, (until + 1) if until is not None else len(curve)) - 1
            column = _log_column(curve, idx, last) if log else _column(curve, idx, last)
            column[~np.isfinite(column)] = GAP
            columns.append(column)
        return columns or [np.full(len(idx), GAP)]

    def _show_twists(self, k: int) -> None:
        """The translation and rotation plots up to step k: twists v_0 .. v_(k-1) over t_0 .. t_(k-1)."""
        longest = max(self.runs, key=lambda r: r.iterations)
        for name, plot in (("translation", self.velocity), ("rotation", self.rotation)):
            curves = self.curves[name]
            m = int(min(k, max(len(c) for c in curves.curves)))
            if m == 0:
                plot.data = (np.zeros(2), *[np.zeros(2)] * len(curves.curves))
                continue
            vidx = _samples(m)
            if len(vidx) == 1:
                vidx = np.repeat(vidx, 2)
            plot.data = (longest.t[vidx], *[_column(c, vidx, len(c) - 1) if len(c) else np.full(len(vidx), GAP)
                                            for c in curves.curves])

    def _show_commands(self, plot: viser.GuiUplotHandle, members: list[int], k: int) -> None:
        """The commands of runs ``members`` up to step k (each run's own number of components)."""
        runs = [self.runs[r] for r in members]
        longest = max(self.runs, key=lambda r: r.iterations)
        m = int(min(k, max(len(r.command) for r in runs)))
        if m == 0:
            count = sum(r.command.shape[1] for r in runs)
            plot.data = (np.zeros(2), *[np.zeros(2)] * count)
            return
        vidx = _samples(m)
        if len(vidx) == 1:
            vidx = np.repeat(vidx, 2)
        columns = []
        for run in runs:
            n = len(run.command)
            for j in range(run.command.shape[1]):
                columns.append(_column(run.command[:, j], vidx, n - 1) if n else np.full(len(vidx), GAP))
        plot.data = (longest.t[vidx], *columns)

    def _show_joints(self, k: int) -> None:
        """Every robot run's joint positions up to iteration k, over the whole run's time axis (the limits are
        drawn from start to end), on the plot of each joint's unit."""
        if not self.joint_runs:
            return
        longest = max(self.runs, key=lambda r: r.iterations)
        idx = _samples(longest.iterations + 1)
        if len(idx) == 1:
            idx = np.repeat(idx, 2)
        first = self.robots[self.joint_runs[0]]
        assert first is not None
        lower, upper = first.shown_limits
        for unit, plot in self.joint_plots.items():
            inside = self._joints_in(unit)
            if not inside:
                continue
            columns = []
            for r in self.joint_runs:
                robot, run = self.robots[r], self.runs[r]
                assert robot is not None
                shown = robot.shown_joints
                last = min(k, run.iterations, len(shown) - 1)
                columns.extend(_column(shown[:, j], idx, last) for j in inside if j < robot.dof)
            for j in inside:
                columns.extend((np.full(len(idx), lower[j]), np.full(len(idx), upper[j])))
            plot.data = (longest.t[idx], *columns)


def _is_twist(run: Result) -> bool:
    """Is the run's command a 6-component twist (a free camera's, an end-effector's)?"""
    return run.command.ndim == 2 and run.command.shape[1] == 6 and run.command_name.endswith("twist")


def _command_kind(run: Result) -> tuple[str, int]:
    return run.command_name, int(run.command.shape[1]) if run.command.ndim == 2 else 0


def _command_units(run: Result, robot: RobotDrawing | None) -> tuple[str, ...]:
    """The unit of each of the run's command components (the joints' kinds from its robot's drawing)."""
    dof = int(run.command.shape[1]) if run.command.ndim == 2 else len(run.command_labels)
    return command_units(run.command_name, robot.core_joint_kinds if robot is not None else None, dof)
