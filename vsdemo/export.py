"""What a run can be kept as: its scenario as a TOML file, its series as CSV, its result as the JSON of ``vsdemo run``.

``scenario_toml`` writes a scenario's table (the lesson's file with every
setting the app changed written in) so that ``vsdemo run FILE`` simulates
exactly the run shown; ``result_csv`` writes one row per iteration (time,
error, condition number, the camera pose as the scenario gives poses, the
features, the command, the joints); ``result_json`` is ``vsdemo run --json``'s
text. The app's "Keep and share" folder offers all three
(``vsdemo/app/share.py``).
"""

from __future__ import annotations

import csv
import io
import json
import math
from typing import Any, Mapping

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
