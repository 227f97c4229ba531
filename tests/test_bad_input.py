"""Bad input that once gave tracebacks (issue 15): each gives one line naming the file and the key."""

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import vsdemo
from vsdemo.limits import MAX_JSON_BYTES, MAX_MEASURED_PIXEL_ITERATIONS, MAX_TARGET_POINTS
from vsdemo.scenario import ScenarioError, load_scenario, parse_override

ROOT = Path(__file__).resolve().parent.parent
LESSON = ROOT / "lessons" / "ibvs-four-points.toml"


def vsdemo_cli(*args):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "vsdemo", *map(str, args)], capture_output=True, text=True,
                          env=env, timeout=120)


def one_line_exit_2(p, *words):
    assert p.returncode == 2, p.stderr
    assert "Traceback" not in p.stderr and len(p.stderr.strip().splitlines()) == 1, p.stderr
    for word in words:
        assert word in p.stderr, p.stderr


def test_deep_nesting_huge_integers_and_a_byte_order_mark(tmp_path):
    deep = tmp_path / "deep.toml"
    deep.write_text("a = " + "[" * 2000 + "]" * 2000 + "\n")
    one_line_exit_2(vsdemo_cli("check", deep), "deep.toml", "nested too deeply")
    huge = tmp_path / "huge.toml"
    huge.write_text(LESSON.read_text().replace("gain = 0.5", "gain = " + "9" * 400))
    one_line_exit_2(vsdemo_cli("run", huge), "huge.toml", "control.gain", "400 digits")
    giant = tmp_path / "giant.toml"
    giant.write_text(LESSON.read_text().replace("gain = 0.5", "gain = " + "9" * 5000))
    line = LESSON.read_text().splitlines().index("gain = 0.5") + 1
    one_line_exit_2(vsdemo_cli("check", giant), "giant.toml", "not readable",
                    f"line {line} holds an integer of 5000 digits; at most 4300 can be read")
    bom = tmp_path / "bom.toml"
    bom.write_bytes(b"\xef\xbb\xbf" + LESSON.read_bytes())
    assert vsdemo_cli("check", bom).returncode == 0


def test_set_values_that_once_broke_the_run():
    one_line_exit_2(vsdemo_cli("run", LESSON, "--set", "control.gain=" + "9" * 400), "control.gain")
    one_line_exit_2(vsdemo_cli("run", LESSON, "--set", "control.gain=" + "9" * 5000), "--set control.gain",
                    "an integer of 5000 digits; at most 4300 can be read")
    one_line_exit_2(vsdemo_cli("run", LESSON, "--set", "calibration.cx_offset=1e308"), "calibration.cx_offset")
    one_line_exit_2(vsdemo_cli("run", LESSON, "--set", ".gain=1"), "each part of the key named")


def test_python_values_are_taken_as_toml_would_give_them():
    base = dict(vsdemo.load_scenario(LESSON).raw)
    control = {**base["control"], "gain": np.float32(0.5), "max_iterations": np.int64(100)}
    scenario = load_scenario({**base, "control": control, "start": {"cMo": tuple(base["start"]["cMo"])}})
    assert scenario.control.gain == 0.5 and scenario.control.max_iterations == 100
    with pytest.raises(ScenarioError, match=r"control\.gain.*is None"):
        load_scenario({**base, "control": {**base["control"], "gain": None}})
    with pytest.raises(ScenarioError, match="not a string"):
        load_scenario({**base, 3: "x"})
    with pytest.raises(ScenarioError, match=r"a scenario is a TOML file's path or a table \(a dict\); got None"):
        load_scenario(None)
    with pytest.raises(ValueError, match="each part of the key"):
        parse_override("control..gain=1")


def test_a_target_of_1000_points_loads_a_duplicate_is_named_and_20000_are_refused():
    rng = np.random.default_rng(0)
    points = rng.uniform(-0.5, 0.5, (MAX_TARGET_POINTS, 3))
    points[:, 2] = rng.uniform(0.0, 0.1, MAX_TARGET_POINTS)
    base = dict(vsdemo.load_scenario(LESSON).raw)
    poses = {"start": {"cMo": [0, 0, 3.0, 0, 0, 0]}, "goal": {"cdMo": [0, 0, 2.5, 0, 0, 0]}}
    load_scenario({**base, "target": {"kind": "points", "points": points.tolist()}, **poses})
    points[900] = points[123]
    with pytest.raises(ScenarioError, match="points 124 and 901 coincide"):
        load_scenario({**base, "target": {"kind": "points", "points": points.tolist()}, **poses})
    many = rng.uniform(-0.5, 0.5, (20000, 3)).tolist()
    with pytest.raises(ScenarioError, match=r"target\.points: has 20000 points; at most 1000 are allowed "
                                            r"\(vsdemo\.limits\.MAX_TARGET_POINTS\): use fewer points"):
        load_scenario({**base, "target": {"kind": "points", "points": many}, **poses})


def test_a_table_holding_itself_deep_overrides_and_a_0d_array():
    base = dict(vsdemo.load_scenario(LESSON).raw)
    looped: dict = {}
    looped["again"] = looped
    with pytest.raises(ScenarioError, match=r"nested too deeply \(more than 32 levels"):
        load_scenario({**base, "extra": looped})
    with pytest.raises(ScenarioError, match="nested too deeply"):
        load_scenario(LESSON, overrides={"control.gain": _nested(40)})
    start = np.array(base["start"]["cMo"], dtype=np.float32)
    scenario = load_scenario({**base, "control": {**base["control"], "gain": np.array(0.25),
                                                  "stop_out_of_view": np.bool_(True)}, "start": {"cMo": start}})
    assert scenario.control.gain == 0.25 and scenario.control.stop_out_of_view is True
    np.testing.assert_allclose(scenario.start, start, rtol=1e-7)


def _nested(depth: int) -> list:
    value: list = []
    for _ in range(depth):
        value = [value]
    return value


def test_1000_nested_tables_in_a_file_are_one_line_for_check_and_do_not_break_the_list(tmp_path, monkeypatch):
    from vsdemo import lessons

    tables = tmp_path / "tables.toml"
    tables.write_text("[" + ".".join(["a"] * 1000) + "]\n")
    one_line_exit_2(vsdemo_cli("check", tables), "tables.toml", "nested too deeply")
    (tmp_path / "ibvs-four-points.toml").write_text(LESSON.read_text(encoding="utf-8"), encoding="utf-8")
    monkeypatch.setattr(lessons, "lessons_dir", lambda: tmp_path)
    assert [(e.name, e.title) for e in lessons.catalogue()] == [("ibvs-four-points", "IBVS with four points"),
                                                                 ("tables", "tables")]


def test_a_measured_image_too_large_or_for_too_many_iterations_is_refused_before_the_run():
    measured = ROOT / "lessons" / "ibvs-on-measured-features.toml"
    one_line_exit_2(vsdemo_cli("run", measured, "--set", "camera.width=8192", "--set", "camera.height=8192"),
                    "ibvs-on-measured-features.toml", "camera.width x camera.height = 8192 x 8192",
                    "67.1 million pixels per measured image", "MAX_MEASURED_IMAGE_PIXELS",
                    "lower camera.width and camera.height")
    hd = {"camera.width": 1920, "camera.height": 1080, "camera.cx": 960, "camera.cy": 540}
    with pytest.raises(ScenarioError, match=r"control\.max_iterations = 5000: renders and measures up to 1\.04e\+10 "
                                            r"pixels .* lower control\.max_iterations to 2411 or less"):
        load_scenario(measured, overrides={**hd, "control.max_iterations": 5000})
    assert load_scenario(measured, overrides={**hd, "control.max_iterations": 2411}).control.max_iterations == 2411
    # by projection, no image is rendered: the same sizes are no work
    assert load_scenario(measured, overrides={**hd, "control.max_iterations": 5000,
                                              "measurement.source": "projection"}).camera.width == 1920


def test_a_json_result_too_large_is_refused_before_the_run_naming_max_iterations(tmp_path):
    out = tmp_path / "out.json"
    p = vsdemo_cli("run", ROOT / "lessons" / "local-minimum.toml", "--set", "control.max_iterations=1000000",
                   "--json", out)
    one_line_exit_2(p, "local-minimum.toml", "control.max_iterations = 1000000", "MAX_JSON_BYTES",
                    "lower control.max_iterations to", "or run without --json")
    assert not out.exists()
    allowed = int(re.search(r"lower control\.max_iterations to (\d+)", p.stderr).group(1))
    assert 50_000 < allowed < MAX_JSON_BYTES // (40 * 16)  # 40 numbers an iteration, 16 to 26 bytes each


def test_every_lesson_stays_far_within_the_limits():
    from vsdemo.cli import _json_bytes

    for path in sorted((ROOT / "lessons").glob("*.toml")):
        scenario = load_scenario(path)
        for name in (None, *scenario.lesson.variants):
            run = scenario if name is None else scenario.variant(name)
            assert len(run.target.points or ()) <= MAX_TARGET_POINTS // 100, path
            if run.measurement.source == "image":
                pixels = run.camera.width * run.camera.height
                assert pixels * run.control.max_iterations <= MAX_MEASURED_PIXEL_ITERATIONS / 5, path
            assert _json_bytes(run)[0] <= MAX_JSON_BYTES / 20, (path, name)


def test_an_unwritable_json_path_is_refused_before_the_run(tmp_path):
    missing = tmp_path / "no-such-folder" / "out.json"
    for args in (("run", LESSON), ("stereo",), ("bench", "--quick")):
        one_line_exit_2(vsdemo_cli(*args, "--json", missing), "--json", "no such folder")


def test_a_negative_seed_is_refused_by_the_argument_parser():
    p = vsdemo_cli("find-local-minimum", ROOT / "lessons" / "local-minimum.toml", "--seed", "-1")
    assert p.returncode == 2 and "Traceback" not in p.stderr and "outside 0 .. 2^32 - 1" in p.stderr
