"""The one table of scenario keys (vsdemo/scenario_keys.py): README's reference is its output, `vsdemo keys`
lists every key a lesson uses and load_scenario reads, every key's default is accepted and a wrong value
refused naming the key, and the app's widgets take their ranges from it."""

import json
import re
from pathlib import Path
from types import SimpleNamespace

import pytest

from vsdemo import scenario as scenario_module
from vsdemo.app.lesson_controls import CONTROLS, SETUP
from vsdemo.app import panel
from vsdemo.app.panel import Panel
from vsdemo.cli import main
from vsdemo.lessons import catalogue, load_lesson
from vsdemo.scenario import ScenarioError, load_scenario, read_toml
from vsdemo.scenario_keys import KEYS, LESSON_CONTROL_KEYS, Key, spec, update_readme

ROOT = Path(__file__).resolve().parent.parent
REGENERATE = ('.venv/bin/python -c "import pathlib, vsdemo.scenario_keys as k; p = pathlib.Path(\'README.md\'); '
              'p.write_text(k.update_readme(p.read_text()))"')

MONO = {"title": "base", "target": {"kind": "square", "size": 0.2},
        "start": {"cMo": [0.15, -0.1, 1.0, 10.0, -10.0, 50.0]}, "goal": {"cdMo": [0.0, 0.0, 0.75, 0.0, 0.0, 0.0]}}
STEREO = {"camera": {"model": "stereo", "width": 320, "height": 240, "fx": 300.0, "fy": 450.0, "baseline": 0.118},
          "target": {"kind": "point"}, "start": {"cMo": [0.08, -0.05, 0.65, 6.0, -8.0, 17.0]},
          "goal": {"cdMo": [0.0, 0.0, 0.4425, 0.0, 0.0, 0.0]}}
EYE_TO_HAND_ROBOT = {"camera": {"mount": "eye_to_hand"}, "target": {"kind": "square", "size": 0.2},
                     "control": {"gain": 1.0, "max_iterations": 600},
                     "robot": {"model": "scara", "wMc": [1.0, 1.0, 0.2, 0.0, 0.0, 0.0],
                               "q_start": [5.0, 85.0, 0.3, -40.0], "q_goal": [0.0, 90.0, 0.4, -30.0]}}
SINUSOID = {"target_motion.kind": "sinusoid", "target_motion.amplitude": 0.05, "target_motion.period": 4.0}
TRAJECTORY = {"secondary.velocity": [0.01, 0.0, 0.0, 0.0, 0.0, 0.0]}
CYLINDER = {"target.kind": "cylinder", "target.size": None, "target.radius": 0.05, "target.point": [0.0, 0.0, 0.0],
            "target.direction": [0.0, 1.0, 0.0]}

#: the keys that a scenario takes only with others: key -> the settings it needs (``"torque"``, ``"robot"`` and
#: ``"eye_to_hand robot"`` start from a robot scenario instead)
NEEDS = {
    "camera.xi": {"camera.model": "unified"}, "camera.extrinsic_error_deg": {"camera.mount": "eye_to_hand"},
    "target.points": {"target.kind": "points", "target.size": None},
    "target.radius": {"target.kind": "sphere", "target.size": None},
    "target.center": {"target.kind": "sphere", "target.size": None, "target.radius": 0.1},
    "target.normal": {"target.kind": "circle", "target.size": None, "target.radius": 0.1},
    **{f"target.{key}": CYLINDER for key in ("point", "direction", "length")},
    "target.lines": {"target.kind": "lines", "target.size": None},
    "robot.q_start": {"start.cMo": None}, "robot.q_goal": {"goal.cdMo": None},
    "control.as_printed@stereo": {"control.law": "point_2d_z_direct"},
    "control.integral_gain": {"control.tracking": "pi"},
    "control.kalman_process_noise": {"control.tracking": "kalman"},
    "control.kalman_measurement_noise": {"control.tracking": "kalman"},
    **{f"target_motion.{key}": SINUSOID for key in ("kind", "start_time", "axis", "amplitude", "period")},
    "target_motion.velocity": {"target_motion.kind": "constant"},
    "target_motion.radius": {"target_motion.kind": "circle", "target_motion.period": 4.0},
    **{f"secondary.{key}": TRAJECTORY for key in ("kind", "start_iteration", "gain")},
    **{f"lesson.basin.{key}": {"lesson.basin.x": "start.cMo[0]"} for key in ("x_range", "x_count", "y", "set",
                                                                              "open")},
    **{f"lesson.basin.{key}": {"lesson.basin.x": "start.cMo[0]", "lesson.basin.y": "start.cMo[1]"}
       for key in ("y_range", "y_count")},
}
#: a value for the keys without a default of their own
EXAMPLES = {
    "title": "a title", "camera.xi": 1.0, "camera.baseline": 0.118, **{f"camera.{side}.{key}": value for side in
                                                                       ("left", "right") for key, value in
                                                                       (("fx", 300.0), ("fy", 450.0), ("cx", 160.0),
                                                                        ("cy", 120.0))},
    "camera.cx": 320.0, "camera.cy": 240.0, "camera.left": {}, "camera.right": {},
    "target.points": [[0.1, 0.1, 0.0], [-0.1, 0.1, 0.0], [0.0, -0.1, 0.05]], "target.radius": 0.1,
    "target.point": [0.0, 0.0, 0.0], "target.lines": [[0.0, 0.0, 0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0, 1.0, 0.0]],
    "start.cMo": MONO["start"]["cMo"], "goal.cdMo": MONO["goal"]["cdMo"], "features.type": "points",
    "features.points": [1, 2, 3, 4], "control.derivative_gain": 330.0, "control.kalman_measurement_noise": 1e-4,
    "control.adaptive_gain": {}, "control.max_linear_speed": 1.0, "control.max_angular_speed_deg": 30.0,
    "control.hybrid_desired_depth": 0.75, "robot.model": "scara", "robot.eMc": [0.0] * 6,
    "robot.wMo": [0.5, 0.0, 0.0, 0.0, 0.0, 0.0], "robot.wMc": [1.0, 1.0, 0.2, 0.0, 0.0, 0.0], "robot.eMo": [0.0] * 6,
    "robot.q_start": [5.0, 85.0, 0.3, -40.0], "robot.q_goal": [0.0, 90.0, 0.4, -30.0],
    "robot.q_seed": [5.0, 85.0, 0.3, -40.0], "target_motion.kind": "sinusoid",
    "target_motion.velocity": [0.01, 0.0, 0.0, 0.0, 0.0, 0.0], "target_motion.axis": [1.0, 0.0, 0.0],
    "target_motion.amplitude": 0.05, "target_motion.radius": 0.05, "target_motion.period": 4.0,
    "secondary.velocity": TRAJECTORY["secondary.velocity"], "lesson.expect": {},
    "lesson.expect.stop_reason": "converged", "lesson.expect.iterations": 10, "lesson.expect.local_minimum": False,
    "lesson.variants.name": "a", "lesson.variants.label": "A", "lesson.variants.set": {"control.gain": 1.0},
    "lesson.basin": {"x": "start.cMo[0]"}, "lesson.basin.x": "start.cMo[0]", "lesson.basin.x_range": [-0.1, 0.1],
    "lesson.basin.y": "start.cMo[1]", "lesson.basin.y_range": [-0.1, 0.1], "lesson.basin.set": {"control.gain": 1.0},
}


def _name(entry: Key) -> str:
    return entry.key + ("@stereo" if entry.stereo else "")


def _base(entry: Key) -> dict:
    """The scenario an entry's key is tried on: a single camera's, a stereo rig's, or a robot's."""
    if entry.stereo:
        return STEREO
    if entry.key in ("robot.wMc", "robot.eMo"):
        return EYE_TO_HAND_ROBOT
    if entry.key.startswith("robot.") or entry.key in ("control.derivative_gain", "control.damping"):
        torque = entry.key in ("control.derivative_gain", "control.damping", "robot.integration_step",
                               "robot.torque_update")
        lesson = load_lesson("scara-four-schemes")
        return dict((lesson.variant("C") if torque else lesson).raw)
    return MONO


def _settings(entry: Key, value) -> dict:
    """The overrides that set ``entry``'s key to ``value``, with what the key needs; a variant's keys in a
    variant of their own."""
    if entry.section == "lesson.variants":
        return {"lesson.variants": [{"name": "a", "label": "A", entry.name: value}]}
    return {**NEEDS.get(_name(entry), {}), entry.key: value}


def _default(entry: Key):
    return entry.default if entry.default is not None else EXAMPLES[entry.key]


def _wrong(entry: Key):
    """A value ``entry`` refuses: past its range, not one of its choices, or of the wrong type."""
    if entry.choices:
        return "nonsense"
    if entry.type in ("number", "integer") and entry.bounded:
        if entry.check is not None:
            return 0.0
        if entry.high is not None:
            return entry.high * 2 + 1
        return entry.low if entry.low_open else entry.low - 1
    return "yes" if entry.type == "boolean" else True


@pytest.mark.parametrize("entry", KEYS, ids=_name)
def test_every_key_at_its_default_is_accepted_and_a_wrong_value_refused_naming_it(entry):
    base = _base(entry)
    load_scenario(base, overrides=_settings(entry, _default(entry)))
    with pytest.raises(ScenarioError) as info:
        load_scenario(base, overrides=_settings(entry, _wrong(entry)))
    assert entry.key in re.sub(r"\[\d+\]", "", str(info.value)), str(info.value)


def test_the_readme_scenario_reference_is_the_key_tables_output():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert update_readme(readme) == readme, f"README's key tables differ from vsdemo/scenario_keys.py: {REGENERATE}"


def test_a_readme_that_differs_from_the_table_is_caught():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    changed = readme.replace("| `gain` | `0.5` |", "| `gain` | `0.7` |", 1)
    assert changed != readme and update_readme(changed) == readme


def _keys_of(table: dict, prefix: str = "") -> set[str]:
    """The dotted keys of a scenario table (a variant's or a basin's ``set`` and ``unset`` name keys too)."""
    found = set()
    for key, value in table.items():
        dotted = f"{prefix}{key}"
        found.add(dotted)
        if dotted in ("lesson.variants.set", "lesson.variants.unset", "lesson.basin.set", "lesson.controls"):
            found |= set(value)
        elif isinstance(value, dict):
            found |= _keys_of(value, dotted + ".")
        elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            for item in value:
                found |= _keys_of(item, dotted + ".")
    return found


def _json_keys(capsys) -> list[dict]:
    assert main(["keys", "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_vsdemo_keys_json_lists_every_key_the_lessons_use_with_its_type_default_and_allowed(capsys):
    entries = _json_keys(capsys)
    for entry in entries:
        assert {"key", "type", "default", "allowed", "unit", "applies", "help"} <= set(entry), entry
        assert entry["help"] and entry["type"], entry
    keys = {entry["key"] for entry in entries}
    tables = {key.rpartition(".")[0] for key in keys} | {key.split(".")[0] for key in keys}
    for lesson in catalogue():
        used = _keys_of(read_toml(lesson.path))
        unknown = {key for key in used if key not in keys and key not in tables}
        assert not unknown, (lesson.name, unknown)


def test_vsdemo_keys_lists_every_key_load_scenario_reads(capsys, monkeypatch):
    """Every key a load reads (each lesson, each of its variants, and each key of the table) is listed."""
    read: set[str] = set()
    finish = scenario_module._Table.finish

    def recording(table):
        read.update(re.sub(r"\[\d+\]", "", table.key(key)) for key in table.read)
        finish(table)

    monkeypatch.setattr(scenario_module._Table, "finish", recording)
    for lesson in catalogue():
        scenario = load_lesson(lesson.name)
        for name in scenario.lesson.variants:
            scenario.variant(name)
    for entry in KEYS:
        load_scenario(_base(entry), overrides=_settings(entry, _default(entry)))
    keys = {entry["key"] for entry in _json_keys(capsys)}
    tables = {entry.section for entry in KEYS} | {entry.key.split(".")[0] for entry in KEYS}
    assert read - keys - tables == set()
    assert {entry.key for entry in KEYS} <= read  # and nothing load_scenario does not read


def test_vsdemo_keys_prints_a_block_per_key_grouped_by_table(capsys):
    assert main(["keys"]) == 0
    out = capsys.readouterr().out
    assert "[control]\n  control.law  choice, default \"ibvs\"" in out
    assert "control.tolerance  number, default 0.0001; allowed: > 0" in out
    assert "[control] (stereo rig)" in out
    assert main(["keys", "--markdown"]) == 0
    assert "<!-- scenario-keys:begin control -->" in capsys.readouterr().out


def test_each_key_has_one_entry_per_camera_kind():
    seen = {}
    for entry in KEYS:
        for stereo in ((False, True) if entry.stereo is None else (entry.stereo,)):
            assert (entry.key, stereo) not in seen, entry.key
            seen[entry.key, stereo] = entry


# --------------------------------------------------------------------------- the app's widgets


def _inside(entry: Key, low, high) -> bool:
    return all(value is None or entry.accepts(value) for value in (low, high))


@pytest.mark.parametrize("entry", [e for e in KEYS if e.widget is not None and e.widget.low is not None],
                         ids=_name)
def test_a_widgets_range_lies_inside_the_keys_allowed_range(entry):
    assert entry.widget.low < entry.widget.high and entry.widget.step > 0
    if entry.bounded:
        assert _inside(entry, entry.widget.low, entry.widget.high), (entry.key, entry.widget, entry.allowed)


def test_the_tolerance_widget_and_its_validation_are_one_entry():
    entry = spec("control.tolerance")
    assert (CONTROLS["control.tolerance"].low, CONTROLS["control.tolerance"].high) == (entry.widget.low,
                                                                                        entry.widget.high)
    assert entry.accepts(entry.widget.low) and entry.accepts(entry.widget.high) and not entry.accepts(0.0)


@pytest.mark.parametrize("key", sorted(CONTROLS))
def test_every_this_lesson_widget_is_the_tables(key):
    control, widget = CONTROLS[key], spec(key).widget
    assert (control.label, control.kind, control.low, control.high, control.step) == (
        widget.label, widget.kind, widget.low, widget.high, widget.step)
    assert control.options == (spec(key).choices if widget.options is None else widget.options)
    assert set(control.options) <= set(spec(key).choices)


def test_the_setup_folder_takes_its_labels_and_ranges_from_the_table():
    added = []
    gui = SimpleNamespace(add_number=lambda label, value, **more: added.append((label, value, more)),
                          add_dropdown=lambda label, options, **more: added.append((label, options, more)))
    panel = SimpleNamespace(gui=gui, key_widgets={})
    for key, label in SETUP.items():
        entry = spec(key)
        if entry.widget.kind in ("number", "whole"):
            Panel._setup_number(panel, key)
            assert key in panel.key_widgets
            assert added[-1][:2] == (label, float(entry.default))
            assert (added[-1][2]["min"], added[-1][2]["max"], added[-1][2]["step"]) == (
                entry.widget.low, entry.widget.high, entry.widget.step)
    assert set(CONTROLS) | set(SETUP) == set(LESSON_CONTROL_KEYS)


def test_the_setup_dropdowns_offer_the_keys_choices_in_words():
    for key, words in (("control.interaction", panel.INTERACTIONS), ("control.depth", panel.DEPTHS),
                       ("control.broyden_start", panel.BROYDEN_STARTS), ("control.inverse", panel.INVERSES)):
        assert tuple(words) == spec(key).choices, key
    assert tuple(panel.MONO_LAWS) == spec("control.law").choices
    assert tuple(panel.STEREO_LAWS) == spec("control.law", stereo=True).choices


@pytest.mark.parametrize("section, config, stereo", [
    ("control", scenario_module.ControlConfig, False), ("noise", scenario_module.NoiseConfig, False),
    ("calibration", scenario_module.CalibrationConfig, False),
    ("measurement", scenario_module.MeasurementConfig, False),
    ("control.adaptive_gain", scenario_module.AdaptiveGainConfig, False),
    ("planning", scenario_module.PlanningConfig, False), ("target", scenario_module.TargetConfig, False),
    ("secondary", scenario_module.SecondaryConfig, True),
])
def test_the_settings_dataclasses_default_to_the_tables_defaults(section, config, stereo):
    """The dataclasses a scenario loads into keep defaults for the Python API: they are the table's."""
    defaults = config.__dataclass_fields__
    compared = 0
    for entry in KEYS:
        if entry.section != section or entry.default is None or entry.name not in defaults:
            continue
        if entry.stereo not in (None, stereo) or (section == "secondary" and entry.name == "kind"):
            continue  # [secondary] present means kind "circle"; SecondaryConfig() is no secondary task
        field = defaults[entry.name]
        value = field.default_factory() if callable(field.default_factory) else field.default
        assert value == (tuple(entry.default) if isinstance(entry.default, list) else entry.default), entry.key
        compared += 1
    assert compared
