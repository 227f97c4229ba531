"""What the plots of one or more runs show: curves, titles, axis labels with units, and y ranges with real ticks.

The app's charts (``vsdemo/app/plots.py``) draw what these functions return
and compute nothing of their own:

- ``error_plot(results, labels)``: ||e|| against time on a log scale, in the
  error's unit when every run regulates the same features; each run's
  ||e(t)|| / ||e(0)|| (unitless) when they do not (PBVS's pose error against
  IBVS's image error), said in the title;
- ``twist_plots(results, labels)``: the commanded twist in two plots,
  translation in m/s and rotation in rad/s (the unit of the lesson texts
  and of the status line), three curves per run;
- ``feature_error_plot(results, labels)``: the first run's s - s*, per
  component, in the feature type's unit, named by its human label;
- ``condition_plot(results, labels)``: the condition number of the matrix
  the law inverted (``Result.condition``), per iteration, log scale;
- ``estimate_plot(results, labels)``: the relative error of an estimated
  L-hat (learned, Broyden), log scale; ``command_ticks`` the y axis of a
  robot's commands.

Ranges are fixed from the whole runs (the axes stay still while the curves
grow) and always carry at least three labelled ticks: ``linear_ticks`` (zero
inside, nice steps; a curve that is ~0 everywhere gets a symmetric range of
its floor) and ``log_ticks`` (the floor clipped at ``LOG_FLOOR`` of the peak,
every decade or every other one so that at most ``MAX_TICKS`` labels fit;
1-2-5 ticks when the data spans one decade).

>>> linear_ticks(np.array([-0.12, 0.31]), floor=0.01).labels
('-0.2', '0', '0.2', '0.4')
>>> log_ticks(np.array([250.0, 1e-7])).labels   # 9 decades of data: clipped at 1e-6 of the peak
('10⁻³', '10⁻¹', '10', '10³')
>>> feature_name("stereo_point"), error_unit(("px", "px", "px", "px"))
('stereo point u, v (pixels, left and right)', 'px')
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..control.registry import LAW_KINDS
from ..features.registry import FEATURE_TYPES

Array = np.ndarray

#: a log axis starts at most this far below the peak of its data (a run that converges to 1e-9 shows 6 decades)
LOG_FLOOR = 1e-6
#: at most this many labelled ticks on a y axis (a plot is 100-200 px high)
MAX_TICKS = 5
#: the floor of a linear range: a curve that stays below it everywhere is drawn in +-floor (never a "0" alone)
TRANSLATION_FLOOR = 0.01  # m/s
ROTATION_FLOOR = 0.01  # rad/s
COMMAND_FLOOR = 1e-3
PIXEL_FLOOR = 1.0  # px
FEATURE_FLOOR = 1e-3  # normalised coordinates, rad, m
#: the marks that tell up to four compared runs apart in legends and titles
RUN_MARKS = "①②③④"
TRANSLATION_NAMES = ("vx", "vy", "vz")
ROTATION_NAMES = ("ωx", "ωy", "ωz")
SUPERSCRIPTS = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")

#: human names of the regulated features that the feature registry does not list (it holds the image features)
OTHER_FEATURE_NAMES = {
    **{name: kind.regulates for name, kind in LAW_KINDS.items() if kind.regulates is not None},
    "stereo_point": "stereo point u, v (pixels, left and right)",
}


@dataclass(frozen=True)
class AxisTicks:
    """A y axis: its range (``low``, ``high``), the tick positions inside it and their labels."""

    low: float
    high: float
    ticks: tuple[float, ...]
    labels: tuple[str, ...]
    log: bool = False


@dataclass(frozen=True, eq=False)
class PlotCurves:
    """One plot's content: a title, the y axis (label with unit, ticks) and the curves, in legend order.

    ``curves[i]`` is series i over the run's samples (one per measurement, or one per step for a command),
    named ``names[i]``, belonging to run ``runs[i]`` and being its component ``components[i]``.
    """

    title: str
    axis_label: str
    ticks: AxisTicks
    curves: tuple[Array, ...]
    names: tuple[str, ...]
    runs: tuple[int, ...]
    components: tuple[int, ...]


# ------------------------------------------------------------------------------------------------- ticks


def nice_ceiling(x: float) -> float:
    """The smallest of 1, 2, 2.5, 5 x 10^n that is >= x (x > 0).

    >>> nice_ceiling(0.31), nice_ceiling(2.0), nice_ceiling(2.2), nice_ceiling(7e-4)
    (0.5, 2.0, 2.5, 0.001)
    """
    exponent = math.floor(math.log10(x))
    for mantissa in (1.0, 2.0, 2.5, 5.0, 10.0):
        value = mantissa * 10.0 ** exponent
        if value >= x * (1 - 1e-12):
            return float(f"{value:.12g}")
    return 10.0 ** (exponent + 1)  # pragma: no cover (10 x 10^n always qualifies)


def _step_label(value: float, step: float) -> str:
    """``value`` with as many decimals as the tick step needs; "0" for zero (never "-0")."""
    if abs(value) < step * 1e-9:
        return "0"
    decimals = max(0, -math.floor(math.log10(step) + 1e-12))
    if round(step * 10 ** decimals, 9) % 1:  # 0.25, 2.5e-3: one decimal more
        decimals += 1
    text = f"{value:.{decimals}f}"
    return text.rstrip("0").rstrip(".") if "." in text else text


def linear_ticks(values: Array, floor: float) -> AxisTicks:
    """A linear range holding every finite value and zero, cut into 2-4 nice steps, each tick labelled.

    A curve whose largest magnitude is below ``floor`` gets the symmetric range +-floor (rounded up to a nice
    number), so an axis never shows a lone "0".

    >>> linear_ticks(np.zeros(5), floor=0.01).labels
    ('-0.01', '-0.005', '0', '0.005', '0.01')
    >>> linear_ticks(np.array([0.0, 3.7]), floor=1.0).labels
    ('0', '1', '2', '3', '4')
    >>> linear_ticks(np.array([-62.0, 21.0]), floor=1.0).labels
    ('-75', '-50', '-25', '0', '25')
    """
    v = np.asarray(values, dtype=float).reshape(-1)
    v = v[np.isfinite(v)]
    low, high = (min(float(v.min()), 0.0), max(float(v.max()), 0.0)) if v.size else (0.0, 0.0)
    if max(-low, high) < floor:
        top = nice_ceiling(floor)
        ticks = (-top, -top / 2, 0.0, top / 2, top)
        return AxisTicks(-top, top, ticks, tuple(_step_label(t, top / 2) for t in ticks))
    step = nice_ceiling((high - low) / (MAX_TICKS - 1))
    first, last = math.floor(low / step + 1e-9), math.ceil(high / step - 1e-9)
    while last - first + 1 > MAX_TICKS:  # the range rounded out to the step holds one tick too many
        step = nice_ceiling(step * 1.01)
        first, last = math.floor(low / step + 1e-9), math.ceil(high / step - 1e-9)
    ticks = tuple(float(f"{i * step:.12g}") for i in range(first, last + 1))
    return AxisTicks(ticks[0], ticks[-1], ticks, tuple(_step_label(t, step) for t in ticks))


def decade_label(exponent: int) -> str:
    """``-4`` -> ``"10⁻⁴"``; ``0`` -> ``"1"``; ``1`` -> ``"10"``."""
    if exponent in (0, 1):
        return ("1", "10")[exponent]
    return "10" + str(exponent).translate(SUPERSCRIPTS)


def _log_label(mantissa: int, exponent: int, plain: bool) -> str:
    """``(2, -5)`` -> ``"2·10⁻⁵"``, ``(1, -5)`` -> ``"10⁻⁵"``; with ``plain`` digits (``(5, 2)`` -> ``"500"``)."""
    if plain:
        return f"{mantissa * 10.0 ** exponent:.{max(0, -exponent)}f}"
    return decade_label(exponent) if mantissa == 1 else f"{mantissa}·{decade_label(exponent)}"


def log_ticks(values: Array, floor_ratio: float = LOG_FLOOR) -> AxisTicks:
    """A log range over the positive finite values, from the decade below max(min, floor_ratio x peak) to the
    decade above the peak; ticks at every decade, or every other one (every third...) so that at most
    ``MAX_TICKS`` are labelled, always counted from the top; a range of one decade is ticked 1, 2, 5, 10.

    >>> log_ticks(np.array([102.0, 130.0])).labels
    ('100', '200', '500', '1000')
    >>> log_ticks(np.array([0.5, 2e-4])).labels
    ('10⁻⁴', '10⁻³', '10⁻²', '10⁻¹', '1')
    """
    v = np.asarray(values, dtype=float).reshape(-1)
    v = v[np.isfinite(v) & (v > 0)]
    peak, least = (float(v.max()), float(v.min())) if v.size else (1.0, 1e-4)
    least = max(least, peak * floor_ratio)
    top = math.ceil(math.log10(peak) - 1e-9)
    bottom = min(math.floor(math.log10(least) + 1e-9), top - 1)
    if top - bottom == 1:  # one decade: 1, 2, 5, 10 (in digits between 0.01 and 1000)
        ticks = [(m, bottom) for m in (1, 2, 5)] + [(1, top)]
        plain = -2 <= bottom and top <= 3
    else:
        step = math.ceil((top - bottom) / (MAX_TICKS - 1))
        ticks = [(1, d) for d in range(top, bottom - 1, -step)][::-1]
        plain = False
    return AxisTicks(10.0 ** bottom, 10.0 ** top, tuple(m * 10.0 ** e for m, e in ticks),
                     tuple(_log_label(m, e, plain) for m, e in ticks), log=True)


# ------------------------------------------------------------------------------------------------- names and units


def feature_name(feature_type: str) -> str:
    """The human name of a ``features.type`` (the registry's picker label), never the internal name."""
    entry = FEATURE_TYPES.get(feature_type)
    if entry is not None:
        return entry.label
    return OTHER_FEATURE_NAMES.get(feature_type, feature_type.replace("_", " "))


def error_unit(units: Sequence[str]) -> str:
    """The unit of an error s - s* whose components have ``units`` (a run's ``Result.error_units``), and of its
    norm: the distinct units in order, "unitless" for a dimensionless one (normalised image coordinates).

    >>> error_unit(("m", "m", "m", "rad", "rad", "rad")), error_unit(("", "", "rad")), error_unit(())
    ('m, rad', 'unitless, rad', 'unitless')
    """
    return ", ".join(dict.fromkeys(unit or "unitless" for unit in units)) or "unitless"


def run_mark(r: int) -> str:
    """``0`` -> ``"①"``: the mark of run r of a comparison (up to four)."""
    return RUN_MARKS[r % len(RUN_MARKS)]


def same_features(results: Sequence) -> bool:  # type: ignore[type-arg]
    """Do all runs regulate the same features (same type, same components), so that their ||e|| compare?"""
    first = results[0]
    return all(r.scenario.features == first.scenario.features and tuple(r.feature_labels) == tuple(
        first.feature_labels) for r in results[1:])


def _title_runs(labels: Sequence[str]) -> str:
    return ", ".join(f"{run_mark(r)} {label}" for r, label in enumerate(labels))


# ------------------------------------------------------------------------------------------------- the plots


def error_plot(results: Sequence, labels: Sequence[str]) -> PlotCurves:  # type: ignore[type-arg]
    """||e|| of each run (log scale): in the error's unit when the runs regulate the same features, else each
    run's ||e(t)|| / ||e(0)|| (unitless), which the title says.

    >>> import vsdemo
    >>> from vsdemo.lessons import load_lesson
    >>> pbvs = load_lesson("pbvs-vs-ibvs").with_overrides({"control.max_iterations": 5})
    >>> ibvs = pbvs.with_overrides({"control.law": "ibvs"})
    >>> plot = error_plot([vsdemo.simulate(pbvs), vsdemo.simulate(ibvs)], ["PBVS", "IBVS"])
    >>> plot.axis_label, [round(float(c[0]), 6) for c in plot.curves]
    ('||e||/||e₀|| (unitless)', [1.0, 1.0])
    """
    runs = list(results)
    comparing = len(runs) > 1
    names = tuple(f"{run_mark(r)} {label}" if comparing else "||e||" for r, label in enumerate(labels))
    if same_features(runs):
        unit = error_unit(runs[0].error_units)
        curves = tuple(np.asarray(r.error_norm, dtype=float) for r in runs)
        title, axis = f"Error norm ||e|| ({unit}, log scale)", f"||e|| ({unit})"
    else:
        curves = tuple(_relative(np.asarray(r.error_norm, dtype=float)) for r in runs)
        title = "||e(t)|| / ||e(0)|| (log scale): the runs regulate different features"
        axis = "||e||/||e₀|| (unitless)"
    ticks = log_ticks(np.concatenate(curves))
    curves, floored = on_the_floor(curves, ticks.low)
    if floored:
        title += f"; values under {_log_label(1, round(math.log10(ticks.low)), False)} on the bottom line"
    return PlotCurves(title, axis, ticks, curves, names, tuple(range(len(runs))), (0,) * len(runs))


def on_the_floor(curves: Sequence[Array], low: float) -> tuple[tuple[Array, ...], bool]:
    """The curves of a log plot with every value under its axis' bottom ``low`` (and every zero) drawn on the
    bottom line, where it stays visible (an error that has reached 1e-13 left the plot empty: issue 23); and
    whether any was. Non-finite values stay as they are (the curve has a gap there)."""
    out, floored = [], False
    for curve in curves:
        c = np.array(curve, dtype=float)
        under = np.isfinite(c) & (c < low)
        floored = floored or bool(under.any())
        c[under] = low
        out.append(c)
    return tuple(out), floored


def ghost_error(plot: PlotCurves, results: Sequence, ghost) -> Array | None:  # type: ignore[no-untyped-def,type-arg]
    """The previous run's ||e||, drawn faded in ``plot`` (``error_plot(results)``) after a change of a setting:
    in the plot's unit when the ghost regulates the runs' features (over its initial value when the plot is
    normalised); None when it regulates other features (a change of features: its error is not comparable).

    >>> import vsdemo
    >>> from vsdemo.lessons import load_lesson
    >>> s = load_lesson("ibvs-four-points").with_overrides({"control.max_iterations": 3})
    >>> before, after = vsdemo.simulate(s), vsdemo.simulate(s.with_overrides({"control.gain": 1.0}))
    >>> bool(ghost_error(error_plot([after], ["λ = 1"]), [after], before)[0] == before.error_norm[0])
    True
    """
    if ghost is None or not same_features([*results, ghost]):
        return None
    norms = np.asarray(ghost.error_norm, dtype=float)
    curve = _relative(norms) if plot.axis_label.startswith("||e||/") else norms
    return on_the_floor([curve], plot.ticks.low)[0][0]  # as the runs' curves: under the axis, on its bottom line


def _relative(norms: Array) -> Array:
    """norms / norms[0]; all NaN when the run starts at zero error (nothing to normalise by)."""
    start = norms[0] if norms.size else math.nan
    if not (math.isfinite(start) and start > 0):
        return np.full(norms.shape, math.nan)
    return norms / start


def twist_plots(results: Sequence, labels: Sequence[str]) -> tuple[PlotCurves, PlotCurves]:  # type: ignore[type-arg]
    """The commanded twists of the runs in two plots: translation v (m/s) and rotation ω (rad/s, as the lesson
    texts and the status line quote it), one curve per component and run, each named vx..ωz (with the run's
    mark in a comparison).

    The plots name what moves: the camera, or the end-effector of a platform that moves a flange.
    """
    runs = list(results)
    comparing = len(runs) > 1
    mover = runs[0].command_name.split()[0].capitalize()
    key = ": x solid, y dashed, z dotted" if comparing else ""
    out = []
    for columns, component_names, unit, floor, what in (
            (slice(0, 3), TRANSLATION_NAMES, "m/s", TRANSLATION_FLOOR, "translation v"),
            (slice(3, 6), ROTATION_NAMES, "rad/s", ROTATION_FLOOR, "rotation ω")):
        curves, names, members, components = [], [], [], []
        for r, run in enumerate(runs):
            command = np.asarray(run.command, dtype=float).reshape(-1, 6)[:, columns]
            for c, name in enumerate(component_names):
                curves.append(command[:, c])
                names.append(f"{name} {run_mark(r)}" if comparing else name)
                members.append(r)
                components.append(c)
        title = f"{mover} {what} ({unit}){key}"
        ticks, curves, off = scaled_to_the_others(curves, members, floor)
        if off:
            title += "; " + ", ".join(f"{run_mark(r)} off the scale (up to {peak:.3g} {unit})" for r, peak in off) \
                + ", drawn at its edge"
        out.append(PlotCurves(title, f"{what.split()[-1]} ({unit})", ticks, tuple(curves), tuple(names),
                              tuple(members), tuple(components)))
    return out[0], out[1]


#: a compared run whose largest value is this many times the others' is plotted at the edge of their scale (a
#: run that diverged: a gain ten times larger gives velocities ten times larger, which the plot must show)
OFF_SCALE_RATIO = 100.0


def scaled_to_the_others(curves: Sequence[Array], members: Sequence[int], floor: float
                         ) -> tuple[AxisTicks, list[Array], list[tuple[int, float]]]:
    """The axis of a plot of several runs' curves (``members``: each curve's run), ranged on the runs that are
    not ``OFF_SCALE_RATIO`` times larger than all the others, when the others show something (a compared run
    that diverged at -200 m/s flattened the others' curves: issue 23); the curves of a run off that scale
    clipped to its edges. Returns
    the ticks, the curves, and (run, its largest magnitude) of each run off the scale."""
    runs = sorted(set(members))
    peaks = {}
    for r in runs:
        values = np.concatenate([np.abs(np.asarray(c, dtype=float)) for c, m in zip(curves, members) if m == r])
        values = values[np.isfinite(values)]
        peaks[r] = float(values.max()) if values.size else 0.0
    def others(r: int) -> float:
        return max(p for q, p in peaks.items() if q != r)

    # only the others' curves that show something (above the floor) are worth the rescale
    off = [r for r in runs if len(runs) > 1 and others(r) >= floor and peaks[r] > OFF_SCALE_RATIO * others(r)]
    kept = [np.asarray(c, dtype=float) for c, m in zip(curves, members) if m not in off]
    ticks = linear_ticks(np.concatenate(kept) if kept else np.zeros(0), floor)
    clipped = [np.clip(np.asarray(c, dtype=float), ticks.low, ticks.high) if m in off else c
               for c, m in zip(curves, members)]
    return ticks, clipped, [(r, peaks[r]) for r in off]


def feature_error_plot(results: Sequence, labels: Sequence[str]) -> PlotCurves:  # type: ignore[type-arg]
    """The first run's s - s*, one curve per component (named by the core's ``feature_labels``), in the unit of
    its feature type, titled with the type's human name (and the run's label in a comparison)."""
    first = results[0]
    feature_type = first.scenario.features
    unit = error_unit(first.error_units)
    error = np.asarray(first.error, dtype=float)
    curves = tuple(error[:, j] for j in range(error.shape[1]))
    floor = PIXEL_FLOOR if unit == "px" else FEATURE_FLOOR
    named = first.feature_name or feature_name(feature_type)
    title = f"Feature errors s - s*: {named}" + (f" ({labels[0]})" if len(results) > 1 else "")
    return PlotCurves(title, f"s - s* ({unit})", linear_ticks(error, floor), curves, tuple(first.feature_labels),
                      (0,) * len(curves), tuple(range(len(curves))))


def condition_plot(results: Sequence, labels: Sequence[str]) -> PlotCurves:  # type: ignore[type-arg]
    """cond of the matrix each run's law inverted (``Result.condition``: L-hat, or L-hat J on a robot's joints),
    per iteration, on a log scale (a run that stops before the law has no value at its last measurement)."""
    runs = list(results)
    comparing = len(runs) > 1
    robot = any(r.command_name.startswith("joint") for r in runs)
    curves = tuple(np.asarray(r.condition, dtype=float) for r in runs)
    names = tuple(f"{run_mark(r)} {label}" if comparing else "cond" for r, label in enumerate(labels))
    matrix = "L-hat J" if robot else "L-hat"
    return PlotCurves(f"Condition number cond({matrix}) (log scale)", "cond (unitless)",
                      log_ticks(np.concatenate(curves), floor_ratio=0.0), curves, names,
                      tuple(range(len(runs))), (0,) * len(runs))


def estimate_plot(results: Sequence, labels: Sequence[str]) -> PlotCurves | None:  # type: ignore[type-arg]
    """||L-hat - L|| / ||L|| of the runs that estimate L (learned, Broyden), log scale; None when none does."""
    members = [r for r, run in enumerate(results) if run.estimate_error is not None]
    if not members:
        return None
    comparing = len(results) > 1
    curves = tuple(np.asarray(results[r].estimate_error, dtype=float) for r in members)
    names = tuple(f"{run_mark(r)} {labels[r]}" if comparing else "L-hat error" for r in members)
    return PlotCurves("Estimated L: ||L-hat - L|| / ||L|| (log scale)", "relative error (unitless)",
                      log_ticks(np.concatenate(curves)), curves, names, tuple(members), (0,) * len(members))


def command_ticks(commands: Sequence[Array]) -> AxisTicks:
    """The y axis of a plot of robot commands (joint velocities, torques): all components, zero inside."""
    values = np.concatenate([np.asarray(c, dtype=float).reshape(-1) for c in commands]) if commands else np.zeros(0)
    return linear_ticks(values, COMMAND_FLOOR)


#: the events the error plot marks on a run's curve, in words (``run_events``)
LEAVES, BACK, SECONDARY_ON, SECONDARY_OFF, JOINT_LIMIT = (
    "a point leaves the image", "all points back in the image", "the secondary task starts",
    "the secondary task stops", "a joint limit reached")
#: at most this many events of a run are marked
MAX_EVENTS = 12


def run_events(result) -> tuple[tuple[int, str], ...]:  # type: ignore[no-untyped-def]
    """The iterations where something a lesson talks about happens, with its words: a target point leaves the
    image (all were in it the iteration before) or they are all back, the secondary task starts or stops, the
    run stops at a joint limit. At most ``MAX_EVENTS``, in order.

    >>> import vsdemo
    >>> from vsdemo.lessons import load_lesson
    >>> run_events(vsdemo.simulate(load_lesson("pbvs-vs-ibvs")))[:1]  # "from iteration 17", its text says
    ((17, 'a point leaves the image'),)
    """
    out: list[tuple[int, str]] = []
    whole = np.asarray(result.in_view) >= result.n_points
    for k in range(1, len(whole)):
        if whole[k] != whole[k - 1]:
            out.append((k, BACK if whole[k] else LEAVES))
    active = result.series.get("secondary_active") if result.series else None
    if active is not None:
        active = np.asarray(active, dtype=bool)
        for k in range(1, len(active)):
            if active[k] != active[k - 1]:
                out.append((k, SECONDARY_ON if active[k] else SECONDARY_OFF))
    if result.stop_reason == "joint_limit":
        out.append((int(result.iterations), JOINT_LIMIT))
    return tuple(sorted(out)[:MAX_EVENTS])

