"""The `vsdemo` command as a user runs it: exit codes, messages, JSON on stdout and in files."""

import contextlib
import io
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import pytest

from vsdemo import cli
from vsdemo.cli import PROGRESS_EVERY, Progress

ROOT = Path(__file__).resolve().parent.parent
LESSON = ROOT / "lessons" / "ibvs-four-points.toml"


def vsdemo(*args, cwd=ROOT, timeout=600):
    """``vsdemo ARGS`` in a subprocess (the timeout only catches a hang: a loaded machine is slow, not wrong)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "vsdemo", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, env=env, timeout=timeout)


def test_run_prints_a_summary_and_exits_0():
    p = vsdemo("run", LESSON)
    assert p.returncode == 0, p.stderr
    assert "converged after 419 iterations" in p.stdout


def test_run_json_to_stdout_follows_the_contract():
    p = vsdemo("run", LESSON, "--json", "-")
    assert p.returncode == 0
    d = json.loads(p.stdout)
    assert d["stop_reason"] == "converged" and d["converged"] is True and d["iterations"] == 419
    assert d["time"] == pytest.approx(16.76)
    assert len(d["trajectory"]["cMo"]) == 420 and len(d["trajectory"]["velocity"]) == 419
    assert len(d["final_cMo"]) == 4


def test_run_json_to_a_file_also_prints_the_summary(tmp_path):
    out = tmp_path / "out.json"
    p = vsdemo("run", LESSON, "--json", out)
    assert p.returncode == 0 and "converged" in p.stdout
    assert json.loads(out.read_text())["iterations"] == 419


def test_set_overrides_a_key():
    p = vsdemo("run", LESSON, "--set", "control.gain=1.0", "--json", "-")
    assert p.returncode == 0
    assert json.loads(p.stdout)["iterations"] == 207  # ceil(ln(0.469 / 1e-4) / -ln(1 - 1.0 * 0.04))


def test_a_run_that_diverges_still_exits_0():
    p = vsdemo("run", ROOT / "lessons" / "rotation-180.toml", "--json", "-")
    assert p.returncode == 0
    assert json.loads(p.stdout)["stop_reason"] == "diverged"


POSES = '[start]\ncMo = [0, 0, 1, 0, 0, 10]\n[goal]\ncdMo = [0, 0, 0.8, 0, 0, 0]\n'


@pytest.mark.parametrize("content, expected", [
    ('title = "x"\n' + POSES + '[control]\ngain = -1\n', "control.gain = -1: must be > 0"),
    ('title = "x"\n' + POSES + '[control]\ngian = 1\n', "control.gian: unknown key (did you mean 'gain'?)"),
    ('title = "x"\n[start]\ncMo = [0, 0, -1, 0, 0, 0]\n[goal]\ncdMo = [0, 0, 1, 0, 0, 0]\n', "behind the camera"),
    ('title = "x"\n' + POSES + '[target]\nsize = 0\n', "target.size = 0: must be > 0"),
    ("title = [\n", "not valid TOML"),
    ('title = "x"\n[start]\ncMo = [0, 0, 1, 0, 0, 0]\n', "goal.cdMo: is required"),
])
def test_broken_files_exit_2_with_one_line_naming_file_and_key(tmp_path, content, expected):
    f = tmp_path / "broken.toml"
    f.write_text(content)
    for command in (("run", f), ("check", f)):
        p = vsdemo(*command)
        assert p.returncode == 2
        assert "Traceback" not in p.stderr
        lines = p.stderr.strip().splitlines()
        assert len(lines) == 1, p.stderr
        assert str(f) in lines[0] and expected in lines[0]


def test_bad_set_values_exit_2():
    for item in ("control.gain=-3", "control.law=ibs", "control.gain", "control=3"):
        p = vsdemo("run", LESSON, "--set", item)
        assert p.returncode == 2 and "Traceback" not in p.stderr and p.stderr.count("\n") == 1, (item, p.stderr)


def test_missing_file_exits_2():
    p = vsdemo("run", "no-such-file.toml")
    assert p.returncode == 2 and "no-such-file.toml: no such file" in p.stderr


def test_list_shows_every_lesson_default_first():
    p = vsdemo("list")
    assert p.returncode == 0
    lines = p.stdout.strip().splitlines()
    assert lines[0].startswith("ibvs-four-points") and "(default)" in lines[0]
    names = {line.split()[0] for line in lines}
    assert {path.stem for path in (ROOT / "lessons").glob("*.toml")} == names


def test_check_accepts_every_lesson():
    p = vsdemo("check", *sorted((ROOT / "lessons").glob("*.toml")))
    assert p.returncode == 0, p.stderr


def test_bench_quick_prints_json_with_the_measured_figures():
    p = vsdemo("bench", "--quick")
    assert p.returncode == 0, p.stderr
    report = json.loads(p.stdout)
    assert report["ibvs_step_us"] > 0 and report["run_1000_ms"] > 0
    assert report["run_1000_iterations"] == 1000
    # the app's server-side frame and re-simulation, per lesson (stdout holds the JSON only)
    assert set(report["app"]) == {"ibvs-four-points", "stereo-seven-laws", "homography-decomposition", "eye-to-hand"}
    assert all(figures["frame_ms"] > 0 and figures["resimulate_ms"] > 0 for figures in report["app"].values())


def test_find_local_minimum_reports_its_search(tmp_path):
    p = vsdemo("find-local-minimum", ROOT / "lessons" / "local-minimum.toml", "--trials", "6", "--seed", "0",
               "--json", "-")
    assert p.returncode == 0, p.stderr
    report = json.loads(p.stdout)
    assert report["trials"] == 6 and report["seed"] == 0
    for found in report["local_minima"]:
        assert found["current"]["final_error_norm"] > 1e-3


def test_find_local_minimum_says_what_it_found_in_a_line_and_counts_what_it_runs(capsys):
    from vsdemo.search import starts_in_view

    assert cli.main(["find-local-minimum", "local-minimum", "--trials", "40", "--seed", "0"]) == 0
    out, err = capsys.readouterr()
    first = out.splitlines()[0]
    fair = len(starts_in_view(cli.load_scenario("local-minimum"), 40, 0)[1])
    assert re.fullmatch(rf"40 random starts, {fair} with every point in view: \d+ end in a local minimum of IBVS "
                        r"with L\(s\) \([\d.]+ %\)(; from them L\(s\*\) converges in \d+)?", first), first
    assert len(out.splitlines()) <= 7 and "{" not in out  # the line and at most five starts, no JSON
    bar = [line for line in err.splitlines() if "/" in line]
    assert bar and bar[-1].startswith(f"find-local-minimum: {fair}/{fair} ")  # reaches its end, says whose it is


def test_a_lesson_name_works_wherever_a_file_is_taken(tmp_path, capsys):
    """From a folder outside the checkout: run, check, sweep and load_scenario take "ibvs-four-points"."""
    os.chdir(tmp_path)
    assert cli.main(["run", "ibvs-four-points"]) == 0
    assert "converged after 419 iterations" in capsys.readouterr().out
    assert cli.main(["sweep", "ibvs-four-points", "--vary", "start.cMo[5]=-180:180:37", "--out", "-"]) == 0
    rows = capsys.readouterr().out.strip().splitlines()
    assert rows[0].startswith("start.cMo[5],") and len(rows) == 1 + 37
    assert cli.load_scenario("rotation-180").title.startswith("A 180-degree rotation")


@pytest.mark.parametrize("typed, suggested", [("ibvs-four-point", "ibvs-four-points"), ("rotation-90", "rotation-180")])
def test_a_mistyped_lesson_gets_a_did_you_mean(capsys, typed, suggested):
    assert cli.main(["run", typed]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and f"did you mean {suggested}" in err


def test_a_variant_runs_and_its_line_names_it(capsys):
    assert cli.main(["run", "scara-four-schemes", "--variant", "A"]) == 0
    line = capsys.readouterr().out.strip()
    assert "[variant A: PBVS, PD + gravity compensation]: converged after" in line
    assert cli.main(["run", "scara-four-schemes", "--variant", "B"]) == 0
    assert "[variant B: PBVS, resolved velocity]: converged" in capsys.readouterr().out
    assert cli.main(["run", "scara-four-schemes"]) == 0  # the lesson's own run is variant D: say so
    assert "[variant D: IBVS, resolved velocity, the lesson's own run]" in capsys.readouterr().out
    assert cli.main(["run", "scara-four-schemes", "--variant", "E"]) == 2
    assert 'has no variant "E"; variants: "A", "B", "C", "D", "C-held"' in capsys.readouterr().err


def test_variant_then_set_then_unset_in_the_json(capsys):
    assert cli.main(["run", "hybrid-homography", "--variant", "ibvs", "--set", "control.gain=1.0", "--json", "-"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["variant"] == "ibvs" and data["law"] == "ibvs" and data["stop_reason"] == "out_of_view"
    # --unset removes the lesson's key: adaptive-gain without its gain table takes the constant gain 0.5
    assert cli.main(["run", "adaptive-gain", "--unset", "control.gain", "--unset", "control.adaptive_gain",
                     "--json", "-"]) == 0
    assert json.loads(capsys.readouterr().out)["iterations"] == 419


@pytest.mark.parametrize("args, words", [
    (["--unset", "control.adaptiv_gain"], "control.adaptiv_gain: --unset: the scenario does not set this key "
                                          "(did you mean control.adaptive_gain?)"),
    (["--unset", "control.gain", "--set", "control.gain=1"], "--unset control.gain and --set control.gain=...: "
                                                             "keep one"),
    (["--unset", "control..gain"], "--unset 'control..gain': expected section.key"),
])
def test_unset_refuses_what_it_cannot_remove(capsys, args, words):
    assert cli.main(["run", "adaptive-gain", *args]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and words in err


@pytest.mark.parametrize("args, words", [
    (["--port", "80000"], "--port 80000: must be from 1 to 65535"),
    (["--host", "999.1.1.1", "--port", "8099"], "--host 999.1.1.1: not an address, nor a name this machine can resolve"),
    (["--host", "192.0.2.1", "--port", "8099"], "--host 192.0.2.1: not an address of this machine"),
    (["--port", "abc"], "argument --port: invalid int value: 'abc'"),
    (["nosuchlesson"], "nosuchlesson: no such lesson or file"),
])
def test_serve_refuses_a_bad_argument_in_one_line_naming_the_cause(capsys, args, words):
    with pytest.raises(SystemExit) if "abc" in args else contextlib.nullcontext() as raised:
        code = cli.main(["serve", *args])
    code = raised.value.code if raised is not None else code
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and words in err, err


@pytest.mark.parametrize("override, words", [
    ("gain=1.0", "gain: unknown key (did you mean 'control.gain'?)"),
    ("features.tolerance=1e-3", "features.tolerance: unknown key (did you mean 'control.tolerance'?)"),
    ("title=true", "title = true: must be a string in quotes (TOML reads a bare true as a boolean: "
                   "--set 'title=\"true\"')"),
])
def test_set_mistakes_get_a_suggestion(capsys, override, words):
    assert cli.main(["run", "ibvs-four-points", "--set", override]) == 2
    assert words in capsys.readouterr().err


def test_a_noise_floor_is_said_once(capsys):
    assert cli.main(["run", "ibvs-four-points", "--set", "noise.pixel_sigma=0.5", "--set",
                     "control.max_iterations=800"]) == 0
    line = capsys.readouterr().out
    assert "||e|| levelled off at" in line and "pixel noise of 0.5 px (noise.pixel_sigma) keeps it there" in line
    assert line.count("||e||") == 1


def test_stereo_says_the_unit_of_each_figure(capsys):
    assert cli.main(["stereo", "--json", "-"]) == 0
    report = json.loads(capsys.readouterr().out)
    for figures in report["laws"].values():
        assert set(figures) == set(report["units"])
    assert report["units"]["omega_z_positioning"].startswith("rad/s")
    assert report["units"]["image_error_positioning"].startswith("pixels")


def test_bench_is_quiet_unless_asked(monkeypatch, capsys):
    import vsdemo.bench

    def fake_benchmarks(quick, progress, banners=None):
        for what in ("the step", "the app"):
            progress(what)
        print("viser's address box", file=banners or io.StringIO())
        return {"quick": quick}

    monkeypatch.setattr(vsdemo.bench, "run_benchmarks", fake_benchmarks)
    assert cli.main(["bench", "--quick"]) == 0
    out, err = capsys.readouterr()
    assert json.loads(out) == {"quick": True} and err == ""  # stderr is not a terminal here: nothing
    assert cli.main(["bench", "--quick", "--verbose"]) == 0
    err = capsys.readouterr().err
    assert "measuring the step..." in err and "measuring the app..." in err and "viser's address box" in err


def test_a_lost_feature_is_a_stop_reason_not_an_error():
    p = vsdemo("run", ROOT / "lessons" / "ibvs-on-measured-features.toml", "--set", "measurement.image_noise=20",
               "--json", "-")
    assert p.returncode == 0 and "Traceback" not in p.stderr
    d = json.loads(p.stdout)
    assert d["stop_reason"] == "features_lost" and d["lost_reason"].startswith("dot 3 not found")


def test_stereo_reports_the_studys_finding():
    p = vsdemo("stereo", "--json", "-")
    assert p.returncode == 0, p.stderr
    laws = json.loads(p.stdout)["laws"]
    assert len(laws) == 7
    assert laws["simplified_stereo_2d_point"]["omega_z_positioning"] == pytest.approx(0.062, abs=0.001)
    others = [v["omega_z_positioning"] for k, v in laws.items() if k != "simplified_stereo_2d_point"]
    assert max(others) < 1e-4
    calibrated = json.loads(vsdemo("stereo", "--no-error", "--json", "-").stdout)["laws"]
    assert max(v["omega_z_positioning"] for v in calibrated.values()) < 1e-5


class FakeClock:
    """A clock that advances ``step`` seconds each time it is read: a run of a few hundred iterations then
    lasts minutes of its time, so the progress lines of a long run show up in a test of a fraction of a second."""

    def __init__(self, step: float):
        self.now, self.step = 0.0, step

    def __call__(self) -> float:
        self.now += self.step
        return self.now


def progress_lines(err: str) -> list[tuple[float, str]]:
    """(seconds, line) of each progress line "... (N s)" on stderr."""
    found = [re.fullmatch(r"(.*)\.\.\. \((\d+) s\)", line) for line in err.splitlines()]
    return [(float(m.group(2)), m.group(1)) for m in found if m]


def assert_every_two_seconds(lines: list[tuple[float, str]], last: float) -> None:
    """The first line comes at 2 s at the earliest, then one at least every 2 s until ``last`` (the clock at
    the end; the lines' seconds are rounded, hence the 1 s of slack)."""
    times = [t for t, _ in lines]
    assert times and times[0] >= 2.0 - 0.5 and times[0] <= 2.0 + PROGRESS_EVERY + 1.0, lines
    assert all(b - a <= 2.0 + 1.0 for a, b in zip(times, times[1:])), times
    assert last - times[-1] <= 2.0 + 1.0, (times[-1], last)


def test_progress_is_silent_for_two_seconds_then_says_what_runs_at_least_every_two_seconds():
    clock, stream = FakeClock(0.0), io.StringIO()
    progress = Progress(stream, clock)
    progress.doing("running X", max_iterations=2000)
    clock.now = 1.9
    progress.iteration(100)
    assert stream.getvalue() == ""                                  # a short command says nothing
    clock.now = 2.0
    progress.iteration(120)
    assert stream.getvalue() == "running X: iteration 120 of at most 2000... (2 s)\n"
    clock.now = 2.5
    assert not progress.tick()                                      # not again within PROGRESS_EVERY
    clock.now = 2.0 + PROGRESS_EVERY
    progress.doing("writing the JSON result")                       # a new step: its line when one is due
    assert stream.getvalue().endswith("writing the JSON result... (3 s)\n") and stream.getvalue().count("\n") == 2
    progress.say("measuring the app")                               # a step named at once
    assert stream.getvalue().endswith("measuring the app...\n")


def test_progress_comes_from_a_thread_while_one_iteration_takes_long(monkeypatch):
    """Within one long iteration (a large measured image: seconds) the loop reports nothing: the thread does."""
    monkeypatch.setattr(cli, "PROGRESS_AFTER", 0.0)
    monkeypatch.setattr(cli, "PROGRESS_EVERY", 0.01)
    stream = io.StringIO()
    with Progress(stream) as progress:
        progress.doing("measuring one large image", max_iterations=10)
        progress.k = 3
        deadline = time.monotonic() + 10.0
        while "iteration 3 of at most 10" not in stream.getvalue() and time.monotonic() < deadline:
            time.sleep(0.01)  # the main thread busy elsewhere, not calling the progress
    assert "measuring one large image: iteration 3 of at most 10..." in stream.getvalue()


def test_the_loop_reports_every_iteration():
    from vsdemo import load_scenario, simulate

    seen = []
    result = simulate(load_scenario(LESSON), progress=seen.append)
    assert seen == list(range(1, result.iterations + 1))


@pytest.mark.parametrize("argv, words", [
    (["run", str(ROOT / "lessons" / "ibvs-on-measured-features.toml"), "--set", "control.max_iterations=40"],
     "running IBVS on features measured in the image: iteration"),
    (["check", *map(str, sorted((ROOT / "lessons").glob("*.toml")))], "checking "),
    (["stereo"], "law "),
])
def test_run_check_and_stereo_report_at_least_every_two_seconds_of_a_slow_clock(monkeypatch, capsys, argv, words):
    """Each command on a clock that advances 0.2 s per reading (a measured-image iteration reads it once:
    0.2 s an iteration); its progress lines on stderr come at least every 2 s of that clock."""
    clock = FakeClock(0.2)
    monkeypatch.setattr(cli, "time", SimpleNamespace(monotonic=clock))
    assert cli.main(argv) == 0
    lines = progress_lines(capsys.readouterr().err)
    assert any(words in line for _, line in lines), lines
    assert_every_two_seconds(lines, clock.now)
