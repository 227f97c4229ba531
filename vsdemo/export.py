"""What a run can be kept as: its scenario as a TOML file, its series as CSV, its result as the JSON of ``vsdemo run``.

``scenario_toml`` writes a scenario's table (the lesson's file with every
setting the app changed written in) so that ``vsdemo run FILE`` simulates
exactly the run shown; ``result_csv`` writes one row per iteration (time,
error, condition number, the camera pose as the scenario gives poses, the
features, the command, the joints); ``result_json`` is ``vsdemo run --json``'s
text; ``plots_png`` draws the app's plots to a picture with matplotlib; ``link_query`` and ``read_link`` write
and read the page's links. The app's "Keep and share" folder offers all three
(``vsdemo/app/share.py``).
"""

from __future__ import annotations

import csv
import io
import json
import math
from typing import Any, Mapping

import numpy as np
import tomli_w

from .geometry import pose_to_vector
from .scenario import Scenario
from .sim.result import Result


def _plain(value: Any) -> Any:
    """The table without unset keys (None), numbers as Python numbers, tuples as lists (what TOML can hold)."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items() if v is not None}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):  # a numpy scalar
        return value.item()
    return value


def scenario_toml(scenario: Scenario, header: str = "") -> str:
    """The scenario as a TOML file that ``load_scenario`` reads back to the same scenario (``header``: comment
    lines put first)."""
    comments = "".join(f"# {line}\n" if line else "#\n" for line in header.splitlines())
    return comments + ("\n" if comments else "") + tomli_w.dumps(_plain(scenario.raw))


def _number(value: float) -> str:
    return repr(float(value)) if math.isfinite(value) else ""


def result_csv(result: Result) -> str:
    """One row per iteration: k, t (s), ||e||, cond(L-hat), points in view, the camera pose cMo as [t (m), θu
    (deg)], each feature s and its error e, the command of the step that follows (empty on the last row) and
    the joint positions (rad or m) of a platform with joints."""
    command = result.command
    labels = list(result.feature_labels)
    header = ["k", "t (s)", "||e||", "cond(L-hat)", "points in view",
              "cMo tx (m)", "cMo ty (m)", "cMo tz (m)", "cMo θux (deg)", "cMo θuy (deg)", "cMo θuz (deg)",
              *[f"s {label}" for label in labels], *[f"e {label}" for label in labels],
              *[f"command {label}" for label in result.command_labels]]
    if result.joints is not None:
        header += [f"q{j + 1}" for j in range(result.joints.shape[1])]
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(header)
    for k in range(result.iterations + 1):
        row = [str(k), _number(result.t[k]), _number(result.error_norm[k]), _number(result.condition[k]),
               str(int(result.in_view[k])), *[_number(v) for v in pose_to_vector(result.cMo[k])],
               *[_number(v) for v in result.features[k]], *[_number(v) for v in result.error[k]],
               *([_number(v) for v in command[k]] if k < len(command) else [""] * command.shape[1])]
        if result.joints is not None:
            row += [_number(v) for v in result.joints[k]]
        writer.writerow(row)
    return out.getvalue()


def result_json(result: Result) -> str:
    """The text ``vsdemo run --json`` writes for this run."""
    return json.dumps(result.to_dict())


# ---------------------------------------------------------------------------------------------- links

#: the sections a link may change: the run's settings, not the lesson's words
LINK_EXCLUDED = ("lesson",)
#: the page parameters of vsdemo's page itself (``vsdemo/app/page_script.py``): projector=1
PAGE_PARAMETERS = ("projector",)
#: the page parameters viser's own page reads (a link may carry them; vsdemo leaves them to the page)
VISER_PAGE_PARAMETERS = ("fixedDpr", "darkMode", "hideViserLogo", "showStats", "logCamera", "playbackPath",
                         "forceOrbitOriginTool", "dummyWindowDimensions", "dummyWindowTitle", "websocket")
_MISSING = object()


def _flat(table: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"control": {"gain": 1}}`` -> ``{"control.gain": 1}`` (arrays, arrays of tables included, are leaves)."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(_flat(value, name + "."))
        elif value is not None:
            out[name] = _plain(value)
    return out


def toml_value(value: Any) -> str:
    """A value as TOML writes it inline (what ``--set KEY=VALUE`` and a link read back).

    >>> toml_value([0.1, -2, "a b"]), toml_value(True), toml_value(1e-4)
    ('[0.1, -2, "a b"]', 'true', '0.0001')
    """
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{json.dumps(str(k))} = {toml_value(v)}" for k, v in value.items()) + "}"
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    return repr(value)


def setting_changes(lesson: Scenario, scenario: Scenario) -> tuple[dict[str, Any], list[str]]:
    """What ``scenario`` sets differently from ``lesson`` (dotted keys -> values) and which keys it unsets,
    outside ``LINK_EXCLUDED``. A table ``scenario`` does not have at all is unset whole ("planning", not its
    keys one by one: an empty [planning] table is a planned run with every default)."""
    before, after = _flat(lesson.raw), _flat(scenario.raw)
    kept = lambda key: key.split(".", 1)[0] not in LINK_EXCLUDED  # noqa: E731
    sets = {k: v for k, v in after.items() if kept(k) and before.get(k, _MISSING) != v}
    unsets: list[str] = []
    for key in before:
        if not kept(key) or key in after:
            continue
        parts = key.split(".")
        gone = next((".".join(parts[:n]) for n in range(1, len(parts)) if _absent(".".join(parts[:n]), after)), key)
        if gone not in unsets:
            unsets.append(gone)
    return sets, unsets


def _absent(table: str, flat: Mapping[str, Any]) -> bool:
    """Is the dotted ``table`` missing from a flattened scenario (neither a key nor a key's table)?"""
    return table not in flat and not any(key.startswith(table + ".") for key in flat)


def link_query(lesson_name: str, sets: Mapping[str, Any], unsets: list[str] = ()) -> str:  # type: ignore[assignment]
    """The query part of a page link: ``?lesson=NAME&set=KEY%3DVALUE...&unset=KEY``.

    >>> link_query("ibvs-four-points", {"control.gain": 1.3})
    '?lesson=ibvs-four-points&set=control.gain%3D1.3'
    """
    from urllib.parse import urlencode

    pairs = [("lesson", lesson_name)] + [("set", f"{k}={toml_value(v)}") for k, v in sets.items()] + \
        [("unset", k) for k in unsets]
    return "?" + urlencode(pairs)


def read_link(query: str) -> tuple[str, dict[str, Any]]:
    """A page link's query -> (lesson name, overrides: key -> value, None for an unset key). A part that is not
    ``lesson=``, ``set=KEY=VALUE`` or ``unset=KEY`` is a ValueError naming it.

    >>> read_link("?lesson=ibvs-four-points&set=control.gain%3D1.3&unset=control.tolerance")
    ('ibvs-four-points', {'control.gain': 1.3, 'control.tolerance': None})
    """
    from urllib.parse import parse_qsl

    from .scenario import parse_override

    lesson, overrides = None, {}
    try:
        pairs = parse_qsl(query.lstrip("?"), keep_blank_values=True, strict_parsing=True, max_num_fields=200)
    except ValueError as error:
        raise ValueError(f"the link cannot be read ({error}); a link reads ?lesson=NAME&set=KEY=VALUE") from None
    for name, value in pairs:
        if name == "lesson":
            lesson = value.strip()
        elif name == "set":
            try:
                key, parsed = parse_override(value)
            except ValueError as error:
                raise ValueError(f"the link's set={value}: {str(error).removeprefix('--set ')}") from None
            if key.split(".", 1)[0] in LINK_EXCLUDED:
                raise ValueError(f"the link sets {key}: a link changes settings, not the lesson's own [lesson] table")
            overrides[key] = parsed
        elif name == "unset":
            overrides[value.strip()] = None
        elif name in VISER_PAGE_PARAMETERS or name in PAGE_PARAMETERS:
            continue
        else:
            raise ValueError(f'the link has "{name}={value}": a link reads lesson=NAME, set=KEY=VALUE, unset=KEY')
    if not lesson:
        raise ValueError("the link names no lesson: it must start ?lesson=NAME (vsdemo list names them)")
    return lesson, overrides


# ---------------------------------------------------------------------------------------------- plots

#: the plots a saved picture holds, in order, by their key in the app's ``Plots.curves``
PICTURE_PLOTS = ("error", "translation", "rotation", "condition", "features")


def plots_png(plots: Mapping[str, Any], dt: float, title: str = "") -> bytes:
    """The plots of a run (``views.plots.PlotCurves`` by name, as the app shows them) as one PNG, drawn with
    matplotlib: each with its title, its axis label and unit, its ticks, time in seconds (``dt`` per sample)."""
    # a Figure of its own, not pyplot's: no backend is chosen for the process (a notebook keeps its inline plots)
    from matplotlib.figure import Figure

    shown = [plots[name] for name in PICTURE_PLOTS if name in plots]
    figure = Figure(figsize=(8, 2.6 * len(shown)))
    axes = figure.subplots(len(shown), 1, squeeze=False)
    for axis, plot in zip(axes[:, 0], shown):
        comparing = len(set(plot.runs)) > 1
        per_run = len(plot.curves) // max(1, len(set(plot.runs)))
        for curve, name, run, component in zip(plot.curves, plot.names, plot.runs, plot.components):
            values = np.asarray(curve, dtype=float)
            # as the page draws them: a run in its colour, its x, y, z solid, dashed, dotted
            style = {"color": f"C{run}", "linestyle": ("-", "--", ":")[component % 3] if per_run > 1 else "-"} \
                if comparing else {}
            axis.plot(np.arange(len(values)) * dt, values, label=name, linewidth=1.5, **style)
        if plot.ticks.log:
            axis.set_yscale("log")
        axis.set_ylim(plot.ticks.low, plot.ticks.high)
        axis.set_yticks(plot.ticks.ticks, plot.ticks.labels)
        axis.set_title(plot.title, fontsize=10)
        axis.set_ylabel(plot.axis_label)
        axis.grid(alpha=0.3)
        if 1 < len(plot.curves) <= 12:
            axis.legend(fontsize=7, ncol=min(len(plot.curves), 6))
    axes[-1, 0].set_xlabel("time (s)")
    if title:
        figure.suptitle(title)
    figure.tight_layout()
    out = io.BytesIO()
    figure.savefig(out, format="png", dpi=110)
    return out.getvalue()
