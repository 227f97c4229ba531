"""Modes are objects: only the scenario's reader, the builder and the registries read a scenario's modes.

A scenario's modes (``stereo``, ``robot``, ``camera_mount``, ``target_motion``, ``planning``) decide what a
run is made of. The builder (``vsdemo/sim/build.py``) and the platform registry (``vsdemo/robots/registry.py``)
turn them into parts; everything else reads a finished run's ``Result`` (its ``wMc``, ``wMo``, ``moving``,
``sections``, ``error_units``) or asks the registry (``platform_kind(scenario)``). These tests fail on a
read of a mode anywhere else (with its file and line), and count the ``if`` lines that still name a mode
in the app, the views, the status and the command line.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "vsdemo"

#: the files that may read a scenario's modes, and why
ALLOWED = {
    "vsdemo/scenario.py": "the scenario's reader: it makes the modes",
    "vsdemo/scenario_keys.py": "the table of the scenario's keys",
    "vsdemo/sim/build.py": "the builder: the modes become the parts of a run",
    "vsdemo/sim/batch.py": "the batch's refusal of the modes it does not vectorise",
    "vsdemo/robots/registry.py": "the platform registry: which kind a scenario runs on",
    "vsdemo/features/registry.py": "the feature registry",
    "vsdemo/bench.py": "the benchmark times the planned reference of one lesson",
}
#: attributes only a Scenario has: any read of them is a read of a mode
SCENARIO_ONLY = {"camera_mount", "target_motion", "planning"}
#: attributes a Scenario shares with other objects (an arm platform's ``robot``, a panel's ``stereo``): a
#: read of a mode when the object is a scenario
SHARED = {"stereo", "robot"}
#: the names a scenario goes by, and the attributes that hold one (``result.scenario``, ``self.base``)
SCENARIO_NAMES = {"scenario", "s", "base", "lesson_scenario", "variant_scenario"}
SCENARIO_ATTRIBUTES = {"scenario", "base", "lesson_scenario"}
#: an ``if`` (or ``elif``) line that names a mode
MODE_IF = re.compile(r"^\s*(el)?if .*(stereo|mount|robot|target_motion|moving|planning|eye_to_hand|eye_in_hand)")
#: where the mode-naming ``if`` lines are counted, and how many may remain
COUNTED = ("vsdemo/app", "vsdemo/views", "vsdemo/status.py", "vsdemo/cli.py")
MAX_MODE_IFS = 10


def _is_scenario(node: ast.expr) -> bool:
    """Is the expression a scenario (a name or an attribute a scenario goes by)?"""
    if isinstance(node, ast.Name):
        return node.id in SCENARIO_NAMES
    return isinstance(node, ast.Attribute) and node.attr in SCENARIO_ATTRIBUTES


def mode_reads(path: Path, root: Path = ROOT) -> list[str]:
    """``file:line: expression`` of every read of a scenario's mode in the Python file ``path`` (named
    relative to ``root``)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    reads = [node for node in ast.walk(tree) if isinstance(node, ast.Attribute)
             and (node.attr in SCENARIO_ONLY or (node.attr in SHARED and _is_scenario(node.value)))]
    return [f"{path.relative_to(root)}:{node.lineno}: {ast.unparse(node)}"
            for node in sorted(reads, key=lambda node: (node.lineno, node.col_offset))]


def _files(where: str) -> list[Path]:
    path = ROOT / where
    return [path] if path.is_file() else sorted(path.rglob("*.py"))


def test_the_guard_sees_a_scenario_s_modes_and_not_an_arm_s_model(tmp_path):
    probe = tmp_path / "probe.py"
    probe.write_text("from ..stereo import rig\n"
                     "def f(scenario, platform, result):\n"
                     "    model = platform.robot\n"
                     "    if result.scenario.stereo is not None:\n"
                     "        return scenario.camera_mount\n", encoding="utf-8")
    assert mode_reads(probe, tmp_path) == ["probe.py:4: result.scenario.stereo",
                                                    "probe.py:5: scenario.camera_mount"]


def test_only_the_reader_the_builder_and_the_registries_read_a_scenario_s_modes():
    reads = [read for path in sorted(PACKAGE.rglob("*.py"))
             if str(path.relative_to(ROOT)) not in ALLOWED for read in mode_reads(path)]
    assert not reads, ("a scenario's modes read outside " + ", ".join(ALLOWED) + " (ask the platform registry, "
                       "vsdemo/robots/registry.py, or read the run's Result):\n" + "\n".join(reads))


def test_few_if_lines_name_a_mode_in_the_app_the_views_the_status_and_the_cli():
    lines = [f"{path.relative_to(ROOT)}:{n}: {line.strip()}" for where in COUNTED for path in _files(where)
             for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1) if MODE_IF.match(line)]
    assert len(lines) <= MAX_MODE_IFS, (f"{len(lines)} if lines name a mode (at most {MAX_MODE_IFS}: a mode's "
                                        "behaviour belongs to its object):\n" + "\n".join(lines))
