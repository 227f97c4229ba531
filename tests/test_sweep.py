"""`vsdemo sweep`: the grid and the random starts, the table, the basin map, the Dask cluster, bad input."""

import csv
import os
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import vsdemo
from vsdemo.cli import main
from vsdemo.lessons import load_lesson
from vsdemo.sweep import (OUTCOMES, RESULT_COLUMNS, Axis, SweepError, SweepTable, basin_cells, basin_figure,
                          draw_basin, lesson_axes, parse_vary, plan_sweep, random_start_vectors, run_sweep)

ROOT = Path(__file__).resolve().parent.parent
LESSON = ROOT / "lessons" / "ibvs-four-points.toml"


def need(module):
    """The ``sweep`` extra's module: skipped without it on a developer's machine, a failure under CI."""
    if os.environ.get("CI"):
        return __import__(module, fromlist=["_"])
    return pytest.importorskip(module, reason="python3 -m pip install -e '.[sweep]'")


def same_tables(a, b):
    assert list(a.columns) == list(b.columns)
    for name in a.columns:
        x, y = a.columns[name], b.columns[name]
        assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), name


def test_vary_parses_a_key_its_range_and_its_unit():
    axis = parse_vary("start.cMo[5]=-180:180:73")
    assert (axis.key, axis.dotted, axis.index, axis.count) == ("start.cMo[5]", "start.cMo", 5, 73)
    assert axis.values[0] == -180.0 and axis.values[-1] == 180.0 and axis.values[1] == -175.0
    assert axis.label == "start.cMo[5] (deg)" and parse_vary("start.cMo[2]=0.5:2:4").unit == "m"
    assert axis.words == "start roll about the optical axis, θu_z (deg)"
    for bad in ("start.cMo[5]=-180:180", "start.cMo[5]", "gain=0:1:3", "start.cMo[5]=a:1:3", "control.gain=0:1:2.5"):
        with pytest.raises(SweepError):
            parse_vary(bad)


def test_a_grid_row_is_the_run_of_its_values():
    scenario = load_lesson("ibvs-four-points").with_overrides({"control.max_iterations": 500})
    plan = plan_sweep(scenario, [parse_vary("start.cMo[5]=-180:180:9"), parse_vary("control.gain=0.5:1.5:3")])
    table = run_sweep(plan, chunk=5)
    assert len(table) == 27 and list(table.columns) == ["start.cMo[5]", "control.gain", *RESULT_COLUMNS]
    assert table.columns["start.cMo[5]"][:4].tolist() == [-180.0, -180.0, -180.0, -135.0]  # the first key slowest
    assert table.columns["control.gain"][:4].tolist() == [0.5, 1.0, 1.5, 0.5]
    for row in (0, 4, 13, 26):
        start = list(scenario.start)
        start[5] = float(table.columns["start.cMo[5]"][row])
        result = vsdemo.simulate(scenario.with_overrides({"start.cMo": start,
                                                          "control.gain": float(table.columns["control.gain"][row])}))
        assert table.columns["stop_reason"][row] == result.stop_reason
        assert table.columns["iterations"][row] == result.iterations
        assert table.columns["final_translation_error"][row] == pytest.approx(result.final_pose_error[0], abs=1e-9)
    assert {"converged", "diverged"} <= set(table.columns["stop_reason"])


def test_random_starts_are_seeded_and_are_the_columns_of_the_table():
    scenario = load_lesson("ibvs-four-points").with_overrides({"control.max_iterations": 300})
    table = run_sweep(plan_sweep(scenario, random=12, seed=4))
    again = run_sweep(plan_sweep(scenario, random=12, seed=4))
    same_tables(table, again)
    assert list(table.columns)[:6] == [f"start.cMo[{i}]" for i in range(6)]
    starts = np.column_stack([table.columns[f"start.cMo[{i}]"] for i in range(6)])
    assert np.array_equal(starts, random_start_vectors(12, seed=4))
    assert not np.array_equal(starts, random_start_vectors(12, seed=5))
    distance = np.linalg.norm([vsdemo.geometry.inverse(vsdemo.geometry.pose_from_vector(v))[:3, 3] for v in starts],
                              axis=1)
    assert ((distance > 0.45) & (distance < 1.55)).all()  # 0.5 to 1.5 m from the target's origin, aim 5 cm off


def test_a_scenario_the_batch_does_not_run_is_swept_one_start_at_a_time(capsys):
    scenario = load_lesson("ibvs-four-points").with_overrides({"control.law": "pbvs"})
    table = run_sweep(plan_sweep(scenario, [parse_vary("start.cMo[5]=0:90:3")]))
    start = list(scenario.start)
    start[5] = 90.0
    assert table.columns["iterations"][2] == vsdemo.simulate(scenario.with_overrides({"start.cMo": start})).iterations
    assert main(["sweep", str(LESSON), "--set", "control.law=pbvs", "--vary", "start.cMo[5]=0:90:2"]) == 0
    assert 'not batched, each start runs through vsdemo.simulate (control.law = "pbvs")' in capsys.readouterr().err


def test_the_table_is_csv_or_parquet_by_extension_and_the_map_a_png(tmp_path, capsys):
    pq = need("pyarrow.parquet")
    out_csv, out_parquet, picture = tmp_path / "basin.csv", tmp_path / "basin.parquet", tmp_path / "basin.png"
    args = ["sweep", str(LESSON), "--vary", "start.cMo[5]=-180:180:25", "--vary", "start.cMo[2]=0.5:2.0:4",
            "--set", "control.max_iterations=400"]
    assert main([*args, "--out", str(out_csv), "--map", str(picture)]) == 0
    summary = capsys.readouterr().out
    assert "100 starts (start.cMo[5] 25 x start.cMo[2] 4)" in summary and "converged" in summary
    assert main([*args, "--out", str(out_parquet)]) == 0
    with open(out_csv, newline="") as stream:
        rows = list(csv.DictReader(stream))
    parquet = pq.read_table(out_parquet).to_pydict()
    assert len(rows) == 100 and list(rows[0]) == ["start.cMo[5]", "start.cMo[2]", *RESULT_COLUMNS]
    assert [r["stop_reason"] for r in rows] == parquet["stop_reason"]
    assert [float(r["final_error_norm"]) for r in rows] == parquet["final_error_norm"]  # CSV keeps every digit
    assert [r["local_minimum"] == "true" for r in rows] == parquet["local_minimum"]
    from matplotlib.image import imread

    image = imread(picture)
    assert image.shape[0] > 400 and image.shape[1] > 600
    colours = {tuple(np.round(c * 255).astype(int)) for c in image[::4, ::4, :3].reshape(-1, 3)}
    for outcome in set(r["stop_reason"] for r in rows):  # every outcome of the table is painted in its colour
        hexa = OUTCOMES[outcome][1]
        assert tuple(int(hexa[i:i + 2], 16) for i in (1, 3, 5)) in colours, outcome


def map_parts(table):
    """The basin map of ``table`` read back from its matplotlib figure: the axis labels (lines), the cells
    drawn (rows, columns of the mesh), the legend's texts, the star of the lesson's start ((x, y) or None)
    and the text of the X tick at ``x``."""
    figure = basin_figure(table)
    (ax,) = figure.axes
    (mesh,) = [c for c in ax.collections if c.get_gid() == "basin-cells"]
    stars = [line for line in ax.lines if line.get_gid() == "base-start"]
    assert len(stars) <= 1
    star = (float(stars[0].get_xdata()[0]), float(stars[0].get_ydata()[0])) if stars else None
    return SimpleNamespace(ax=ax, x_label=ax.get_xlabel().splitlines(), y_label=ax.get_ylabel().splitlines(),
                           cells=np.shape(mesh.get_array()), legend=[t.get_text() for t in ax.get_legend().get_texts()],
                           star=star, x_tick=lambda x: ax.xaxis.get_major_formatter()(x, 0))


def test_a_one_key_map_is_a_strip(tmp_path):
    plan = plan_sweep(load_lesson("rotation-180").with_overrides({"control.max_iterations": 200}),
                      [parse_vary("start.cMo[5]=0:180:7")])
    table = run_sweep(plan)
    draw_basin(table, tmp_path / "strip.png")
    assert (tmp_path / "strip.png").stat().st_size > 1000
    assert table.columns["stop_reason"][-1] == "diverged" and table.columns["stop_reason"][0] == "converged"
    drawn = map_parts(table)
    assert drawn.cells == (1, 7) and drawn.y_label == []  # half a turn: no end drawn twice, no note
    assert drawn.x_label == ["start roll about the optical axis, θu_z (deg)"]
    assert drawn.legend == ["converged: 14.3%", "max iterations: 71.4%", "diverged: 14.3%",
                            "the lesson's start (180 deg)"]
    assert drawn.star == (180.0, 0.5)  # the lesson's half turn, the last value, in the middle of the strip


def test_the_axes_are_in_words_and_a_key_without_words_is_itself():
    words = [parse_vary(f"start.cMo[{i}]=0:1:2").words for i in range(6)]
    assert words == ["start x of the target in the camera frame (m)", "start y of the target in the camera frame (m)",
                     "start distance z of the target in the camera frame (m)",
                     "start rotation about the camera's x axis, θu_x (deg)",
                     "start rotation about the camera's y axis, θu_y (deg)",
                     "start roll about the optical axis, θu_z (deg)"]
    assert parse_vary("goal.cdMo[2]=0.5:1:2").words == "goal distance z of the target in the camera frame (m)"
    assert parse_vary("control.gain=0.1:1:3").words == "gain λ (1/s)"
    assert parse_vary("control.max_iterations=100:300:3").words == "control.max_iterations"  # no words, no unit
    # a map of both: the lesson's start is off it (roll 180 outside 0 to 90), and said so in the legend
    plan = plan_sweep(load_lesson("rotation-180"), [parse_vary("start.cMo[5]=0:90:2"),
                                                   parse_vary("control.max_iterations=100:300:2")])
    drawn = map_parts(run_sweep(plan))
    assert drawn.x_label == ["start roll about the optical axis, θu_z (deg)"]
    assert drawn.y_label == ["control.max_iterations"] and drawn.cells == (2, 2)
    assert drawn.star is None and drawn.legend[-1] == "the lesson's own setting (180 deg, 2000): off this map"


def test_a_full_turn_about_the_optical_axis_is_drawn_once_with_the_lesson_start_on_it():
    """Roll -180 and +180 about the optical axis (the rest of theta-u 0) are one pose: one column, not two."""
    plan = plan_sweep(load_lesson("rotation-180"), [parse_vary("start.cMo[5]=-180:180:37")])
    table = run_sweep(plan)
    assert len(table) == 37 and table.columns["stop_reason"][0] == table.columns["stop_reason"][-1] == "diverged"
    drawn = map_parts(table)
    assert drawn.cells == (1, 36)
    assert drawn.x_label == ["start roll about the optical axis, θu_z (deg)",
                             "−180° and +180° are one pose, drawn once (at ±180)"]
    assert drawn.x_tick(-180.0) == "±180" and drawn.x_tick(90.0) == "90"
    assert drawn.ax.get_xlim() == pytest.approx((-185.0, 175.0))  # the turn from half a step before -180
    # the half turn diverges, once among 36 poses; the lesson's start, 180, is drawn on the column of ±180
    assert drawn.legend == ["converged: 97.2%", "diverged: 2.8%", "the lesson's start (180 deg)"]
    assert drawn.star == (-180.0, 0.5)


def test_one_pose_at_both_ends_of_a_turn_with_two_outcomes_is_drawn_once_as_such():
    """At theta-u (0, 0, +-180) the pose is one, its two matrices differ by rounding (sin(pi) is not 0 in
    floating point) and the hybrid law reads the half turn's sign from them: it turns the camera one way round
    from -180 (out of view) and the other way from +180 (converged). The map says so instead of picking one."""
    from vsdemo.geometry import pose_from_vector

    lesson = load_lesson("hybrid-homography").with_overrides({"start.cMo": [-0.1, -0.11, 0.96, 0.0, 0.0, 131.5]})
    plus, minus = (pose_from_vector([0.0, 0.0, 1.0, 0.0, 0.0, angle]) for angle in (180.0, -180.0))
    assert 0.0 < np.abs(plus - minus).max() < 1e-15
    table = run_sweep(plan_sweep(lesson, [parse_vary("start.cMo[5]=-180:180:3")]))
    assert list(table.outcome) == ["out_of_view", "converged", "converged"]
    cells = basin_cells(table)
    assert list(cells.outcomes) == ["two_outcomes", "converged"] and cells.values[0].tolist() == [-180.0, 0.0]
    drawn = map_parts(table)
    assert drawn.cells == (1, 2) and drawn.ax.get_xlim() == pytest.approx((-270.0, 90.0))
    assert drawn.star == (131.5 - 360.0, 0.5)  # the lesson's roll 131.5 lies in the cell of ±180 (-270 to -90)
    # out of view is no cell's outcome: not in the legend
    assert drawn.legend == ["converged: 50.0%", "one pose, two outcomes (the turn's ends): 50.0%",
                            "the lesson's start (131.5 deg)"]


def test_a_full_turn_of_a_tilted_start_keeps_its_two_ends():
    """With theta-u (2, tilt, roll) the rolls -180 and +180 are two poses (65 degrees apart at the lesson's tilt
    of 51): both rows stay, with their own outcomes."""
    plan = plan_sweep(load_lesson("local-minimum"), [parse_vary("start.cMo[4]=0:80:3"),
                                                      parse_vary("start.cMo[5]=-180:180:5")])
    table = run_sweep(plan)
    outcome = table.outcome.reshape(3, 5)
    assert outcome[0, 0] == "local_minimum" and outcome[0, -1] == "converged"  # tilt 0: the two ends differ
    drawn = map_parts(table)
    assert drawn.cells == (5, 3)  # five rolls (rows) by three tilts (columns)
    assert drawn.x_label == ["start rotation about the camera's y axis, θu_y (deg)"]
    assert drawn.y_label == ["start roll about the optical axis, θu_z (deg)",
                             "−180° and +180° are two poses wherever θu_x or θu_y is not 0"]
    assert drawn.legend == ["converged: 40.0%", "local minimum: 60.0%", "the lesson's start (51 deg, 74 deg)"]
    assert drawn.star == (51.0, 74.0)


def test_a_rare_outcome_is_never_shown_as_none_and_a_common_one_never_as_all():
    """1 of 3002 cells: 0.0 % and 100.0 % as printed with one decimal; the legend says <0.1 % and >99.9 %."""
    plan = plan_sweep(load_lesson("rotation-180"), [parse_vary("start.cMo[5]=-180:180:3"),
                                                   parse_vary("start.cMo[2]=0.5:1.5:1501")])
    stop_reason = np.full(plan.rows, "converged", dtype="<U16")
    stop_reason[1501 + 700] = "diverged"  # roll 0, one distance
    columns = {**plan.varied, "stop_reason": stop_reason, "local_minimum": np.zeros(plan.rows, bool)}
    table = SweepTable(plan, columns)  # the outcomes as given: a test of the legend, not of a run
    drawn = map_parts(table)
    assert drawn.cells == (1501, 2)
    assert drawn.legend == ["converged: >99.9%", "diverged: <0.1%", "the lesson's start (180 deg, 0.75 m)"]
    assert drawn.star == (-180.0, 0.75)


def test_a_dask_local_cluster_gives_the_same_table():
    distributed = need("dask.distributed")
    plan = plan_sweep(load_lesson("local-minimum").with_overrides({"control.max_iterations": 400}),
                      [parse_vary("start.cMo[5]=-180:180:12"), parse_vary("start.cMo[4]=0:80:5")])
    # two worker processes: the chunks and their results cross process boundaries, as on a real cluster
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        on_cluster = run_sweep(plan, client=client, chunk=7)
        assert len(client.scheduler_info()["workers"]) == 2
    same_tables(on_cluster, run_sweep(plan, chunk=7))
    assert len(set(on_cluster.outcome)) >= 2


@pytest.mark.parametrize("args, expected", [
    (["--vary", "control.gian=0.1:1:3"], "control.gian: unknown key (did you mean 'gain'?)"),
    (["--vary", "control.law=0:1:3"], "--vary control.law: is not a number"),
    (["--vary", "start.cMo[6]=0:1:3"], "start.cMo has 6 elements"),
    (["--vary", "start.cMo[5]=0:90:0"], "COUNT = 0: must be at least 1"),
    (["--vary", "start.cMo[5]=0:90:4000", "--vary", "start.cMo[2]=0.5:2:4000"],
     "16,000,000 starts, more than 10,000,000; pass --yes"),
    (["--vary", "control.gain=-1:1:3"], "control.gain = -1: must be > 0"),
    (["--random", "5", "--vary", "start.cMo[5]=0:90:3"], "random starts draw the whole start pose"),
    (["--random", "5", "--map", "x.png"], "--map draws a grid"),
    (["--vary", "start.cMo[5]=0:90:3", "--out", "x.xlsx"], "--out x.xlsx: the table is written as .csv or .parquet"),
    ([], "nothing to sweep"),
])
def test_bad_sweep_input_is_one_line_and_exit_2(capsys, args, expected):
    assert main(["sweep", str(LESSON), *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and expected in err, err


def test_an_unreachable_dask_scheduler_is_one_line_and_exit_1():
    need("dask.distributed")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    p = subprocess.run([sys.executable, "-m", "vsdemo", "sweep", str(LESSON), "--vary", "start.cMo[5]=0:90:3",
                        "--dask", "tcp://127.0.0.1:9", "--dask-timeout", "1"], capture_output=True, text=True,
                       env=env, timeout=60)
    assert p.returncode == 1 and "Traceback" not in p.stderr
    assert p.stderr.strip().splitlines() == [p.stderr.strip()]
    assert "--dask tcp://127.0.0.1:9: cannot reach the Dask scheduler within 1 s" in p.stderr


def test_the_key_of_an_axis_must_name_a_list_element_or_a_number():
    scenario = load_lesson("ibvs-four-points")
    with pytest.raises(SweepError, match="camera.extrinsic_error_deg is not in the scenario"):
        plan_sweep(scenario, [Axis("camera.extrinsic_error_deg[0]", 0, 10, 3)])
    with pytest.raises(SweepError, match="features.type is not a list"):
        plan_sweep(scenario, [Axis("features.type[0]", 0, 10, 3)])
    assert plan_sweep(scenario, [Axis("control.max_iterations", 100, 300, 3)]).rows == 3  # integers stay integers


def test_the_local_minimum_lesson_quotes_its_basin():
    """The lesson's text quotes the sweep over the start's tilt: L(s) ends in the twin for most of it."""
    import vsdemo
    from vsdemo.sweep import parse_vary, plan_sweep, run_sweep

    lesson = vsdemo.load_scenario(Path(__file__).resolve().parent.parent / "lessons" / "local-minimum.toml")
    text = " ".join(lesson.lesson.text.split())
    axis = parse_vary("start.cMo[4]=0:80:81")
    shares = {}
    for interaction in ("current", "desired", "mean"):
        table = run_sweep(plan_sweep(lesson.with_overrides({"control.interaction": interaction}), [axis]))
        shares[interaction] = table.fractions()
    assert f"**{100 * shares['current']['local_minimum']:.1f} %**" in text
    assert shares["desired"] == {"converged": 1.0} and shares["mean"] == {"converged": 1.0} and "**all** converge" in text


def test_the_half_turn_lesson_quotes_its_basin():
    import vsdemo
    from vsdemo.sweep import parse_vary, plan_sweep, run_sweep

    lesson = vsdemo.load_scenario(Path(__file__).resolve().parent.parent / "lessons" / "rotation-180.toml")
    text = " ".join(lesson.lesson.text.split())
    axis = parse_vary("start.cMo[5]=0:180:181")
    failures = {}
    for interaction in ("current", "desired", "mean"):
        table = run_sweep(plan_sweep(lesson.with_overrides({"control.interaction": interaction}), [axis]))
        angles = table.columns["start.cMo[5]"]
        failed = angles[table.outcome != "converged"]
        failures[interaction] = failed
    current, desired, mean = failures["current"], failures["desired"], failures["mean"]
    assert f"converges up to **{current.min() - 1:.0f}°**" in text and current.max() == 180
    assert np.array_equal(current, np.arange(current.min(), 181))
    assert f"every turn from **{desired.min():.0f}°** on" in text and np.array_equal(desired, np.arange(desired.min(), 181))
    assert list(mean) == [90.0, 180.0] and "only at 90° and 180°" in text


def test_the_pbvs_lesson_quotes_its_out_of_view_region():
    import vsdemo
    from vsdemo.sweep import parse_vary, plan_sweep, run_sweep

    lesson = vsdemo.load_scenario(Path(__file__).resolve().parent.parent / "lessons" / "pbvs-vs-ibvs.toml",
                                  overrides={"control.stop_out_of_view": True})
    text = " ".join(lesson.lesson.text.split())
    axis = parse_vary("start.cMo[5]=-90:90:37")
    pbvs = run_sweep(plan_sweep(lesson, [axis]))
    kept = pbvs.columns["start.cMo[5]"][pbvs.outcome == "converged"]
    assert np.array_equal(kept, np.arange(kept.min(), kept.max() + 1, 5.0))   # one interval
    assert f"from **{kept.min():.0f}° to {kept.max():.0f}°** (**{100 * len(kept) / len(pbvs):.0f} %**" in text
    assert set(pbvs.outcome[pbvs.outcome != "converged"]) == {"out_of_view"}
    ibvs = run_sweep(plan_sweep(lesson.with_overrides({"control.law": "ibvs"}), [axis]))
    assert set(ibvs.outcome) == {"converged"} and "keeps them in every one" in text


# ---------------------------------------------------------------------------------------------- [lesson.basin]


def lesson_basin(stem, **settings):
    """The sweep of the map a lesson opens with (its [lesson.basin]), with extra ``--set`` settings."""
    lesson = load_lesson(stem)
    scenario = lesson.with_overrides({**lesson.lesson.basin.overrides, **settings})
    return run_sweep(plan_sweep(scenario, lesson_axes(lesson))), " ".join(lesson.lesson.text.split())


def test_the_local_minimum_lesson_opens_on_the_map_its_text_quotes():
    table, text = lesson_basin("local-minimum")
    assert load_lesson("local-minimum").lesson.basin.open
    tilt, roll, outcome = table.columns["start.cMo[4]"], table.columns["start.cMo[5]"], table.outcome
    assert len(table) == 41 * 31 and (tilt.min(), tilt.max(), roll.min(), roll.max()) == (0, 80, -16, 164)
    fractions = table.fractions()
    assert set(fractions) == {"converged", "local_minimum"}
    assert f"With L(s) **{100 * fractions['local_minimum']:.1f} %** of the starts end in the twin" in text
    # the lesson's point in the picture: the twin everywhere but a corner of small tilts and rolls
    converged = outcome == "converged"
    corner = (tilt <= 24) & (roll <= 76)
    assert np.count_nonzero(converged & corner) >= 0.95 * np.count_nonzero(converged)
    assert "tilts up to 24°, rolls up to 76°" in text
    assert np.all(outcome[(tilt >= 30) & (roll < 160)] == "local_minimum")
    desired = lesson_basin("local-minimum", **{"control.interaction": "desired"})[0].fractions()
    assert set(desired) == {"converged", "behind_camera"}
    assert f"**{100 * desired['converged']:.1f} %** converge and the others run the camera into the target" in text
    mean = lesson_basin("local-minimum", **{"control.interaction": "mean"})[0].fractions()
    assert mean == {"converged": 1.0} and "with the mean matrix **every start** converges" in text


def test_the_half_turn_lesson_opens_on_the_map_its_text_quotes():
    table, text = lesson_basin("rotation-180")
    angles = table.columns["start.cMo[5]"]
    assert (angles.min(), angles.max(), len(table)) == (120, 180, 61)
    failed = angles[table.outcome != "converged"]
    assert list(failed) == [178, 179, 180] and "the three from 178° on fail" in text
    assert f"with L(s) **{100 * table.fractions()['converged']:.1f} %** converge" in text
    desired, _ = lesson_basin("rotation-180", **{"control.interaction": "desired"})
    kept = desired.columns["start.cMo[5]"][desired.outcome == "converged"]
    assert np.array_equal(kept, np.arange(120, kept.max() + 1)) and f"the turns up to {kept.max():.0f}°" in text
    assert f"only **{100 * len(kept) / len(desired):.1f} %** converge" in text


def test_the_pbvs_lesson_opens_on_the_sweep_its_text_quotes():
    lesson = load_lesson("pbvs-vs-ibvs")
    basin = lesson.lesson.basin
    assert basin.open and dict(basin.overrides) == {"control.stop_out_of_view": True}
    assert lesson_axes(lesson) == [parse_vary("start.cMo[5]=-90:90:37")]  # the sweep quoted and tested above
    table, text = lesson_basin("pbvs-vs-ibvs")
    assert f"(**{100 * table.fractions()['converged']:.0f} %** of the starts)" in text
    assert "The **Basin** tab opens on this sweep" in text


def test_a_lesson_basin_without_a_range_is_centred_on_the_start():
    lesson = load_lesson("ibvs-four-points")
    raw = {**lesson.raw, "lesson": {"basin": {"x": "start.cMo[5]", "y": "start.cMo[2]", "y_count": 3}}}
    scenario = vsdemo.load_scenario(raw, source="basin.toml")
    assert lesson_axes(scenario) == [Axis("start.cMo[5]", lesson.start[5] - 90, lesson.start[5] + 90, 41),
                                     Axis("start.cMo[2]", 0.5, 1.5, 3)]
    assert not scenario.lesson.basin.open and lesson_axes(lesson) is None


@pytest.mark.parametrize("basin, expected", [
    ({"x_range": [0, 1]}, "lesson.basin.x: is required: the start parameter on the map's X axis, one of "
                          '"start.cMo[0]"'),
    ({"x": "control.gain"}, 'lesson.basin.x = "control.gain": must be an element of start.cMo: "start.cMo[0]", '),
    ({"x": "start.cMo[6]"}, 'must be an element of start.cMo: "start.cMo[0]", "start.cMo[1]", "start.cMo[2]", '
                            '"start.cMo[3]", "start.cMo[4]", "start.cMo[5]"'),
    ({"x": "start.cMo[4]", "x_range": [80.0, 0.0]}, "lesson.basin.x_range = [80.0, 0.0]: must be two finite "
                                                    "increasing numbers [from, to] (deg)"),
    ({"x": "start.cMo[2]", "x_range": [0.5, "far"]}, "lesson.basin.x_range = [0.5, \"far\"]: must be two finite "
                                                     "increasing numbers [from, to] (m)"),
    ({"x": "start.cMo[4]", "x_range": [0.0, 1e999]}, "must be two finite increasing numbers"),
    ({"x": "start.cMo[4]", "x_range": [0.0]}, "must be two finite increasing numbers"),
    ({"x": "start.cMo[4]", "x_count": 0}, "lesson.basin.x_count = 0: must be an integer from 1 to 201"),
    ({"x": "start.cMo[4]", "x_count": 202}, "lesson.basin.x_count = 202: must be an integer from 1 to 201"),
    ({"x": "start.cMo[4]", "x_count": 2.5}, "lesson.basin.x_count = 2.5: must be an integer from 1 to 201"),
    ({"x": "start.cMo[4]", "y": "start.cMo[4]"}, "lesson.basin.y = \"start.cMo[4]\": is the X parameter too"),
    ({"x": "start.cMo[4]", "y_range": [0, 1]}, "lesson.basin.y_range = [0, 1]: needs y"),
    ({"x": "start.cMo[4]", "y": "start.cMo[2]", "y_count": 500}, "lesson.basin.y_count = 500: must be an integer "
                                                                 "from 1 to 201"),
    ({"x": "start.cMo[4]", "open": "yes"}, 'lesson.basin.open = "yes": must be true or false'),
    ({"x": "start.cMo[4]", "set": {"gain": 1.0}}, "lesson.basin.set = {...}: must be a table of dotted keys"),
    ({"x": "start.cMo[4]", "xcount": 4}, "lesson.basin.xcount: unknown key (did you mean 'x_count'?); allowed "
                                         "here: open, set, x, x_count, x_range, y, y_count, y_range"),
])
def test_a_bad_lesson_basin_is_one_line_naming_the_file_the_key_and_what_is_allowed(tmp_path, capsys, basin,
                                                                                   expected):
    path = tmp_path / "basin.toml"
    table = "".join(f"{key} = {_toml(value)}\n" for key, value in basin.items())
    path.write_text((ROOT / "lessons" / "ibvs-four-points.toml").read_text(encoding="utf-8")
                    + "\n[lesson.basin]\n" + table, encoding="utf-8")
    with pytest.raises(vsdemo.ScenarioError) as caught:
        vsdemo.load_scenario(path)
    message = str(caught.value)
    assert message.startswith(f"{path}: ") and "\n" not in message and expected in message, message
    assert main(["check", str(path)]) == 2  # the command line says the same, in one line
    err = capsys.readouterr().err
    assert expected in err and err.count("\n") == 1, err


def _toml(value) -> str:
    """A TOML value (the few kinds the tests above write)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float) and value == float("inf"):
        return "inf"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f'"{k}" = {_toml(v)}' for k, v in value.items()) + " }"
    return repr(value)


def test_a_sweep_on_an_executor_gives_the_same_table_and_stops_when_its_progress_says_so():
    from concurrent.futures import ThreadPoolExecutor

    plan = plan_sweep(load_lesson("rotation-180").with_overrides({"control.max_iterations": 100}),
                      [parse_vary("start.cMo[5]=0:180:19"), parse_vary("start.cMo[2]=0.6:0.9:2")])
    with ThreadPoolExecutor(max_workers=1) as executor:
        done = []
        same_tables(run_sweep(plan, executor=executor, chunk=5, progress=done.append), run_sweep(plan, chunk=5))
        assert sum(done) == 38 and len(done) == 8  # one progress call per chunk

        class Stop(Exception):
            pass

        def stop_after_two(n):
            done.append(n)
            if len(done) == 2:
                raise Stop

        submitted = []
        real_submit = executor.submit
        executor.submit = lambda *args: submitted.append(args) or real_submit(*args)
        done.clear()
        with pytest.raises(Stop):
            run_sweep(plan, executor=executor, in_flight=2, chunk=5, progress=stop_after_two)
        assert len(submitted) <= 4 < 8  # the chunks still waiting were never handed to the executor
