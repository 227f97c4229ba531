"""Keeping a run: the scenario file that reproduces it, its CSV and JSON (``vsdemo/export.py``), and the app's
"Keep and share" folder that sends them (``vsdemo/app/share.py``)."""

from __future__ import annotations

import csv
import io
import json
import math
import tomllib

import numpy as np
import pytest

from vsdemo import load_scenario, simulate
from vsdemo.export import result_csv, result_json, scenario_toml
from vsdemo.geometry import pose_to_vector
from vsdemo.lessons import find_lesson

LESSONS = ["ibvs-four-points", "pbvs-vs-ibvs", "scara-four-schemes", "helical-path-planning", "stereo-seven-laws"]


@pytest.mark.parametrize("name", LESSONS)
def test_a_scenario_written_as_toml_runs_again_exactly(name, tmp_path):
    scenario = load_scenario(find_lesson(name), overrides={"control.gain": 0.7})
    text = scenario_toml(scenario, header="saved by a test\nsecond line")
    assert text.startswith("# saved by a test\n# second line\n")
    path = tmp_path / "setup.toml"
    path.write_text(text, encoding="utf-8")
    again = load_scenario(path)
    assert again.raw == scenario.raw
    first, second = simulate(scenario), simulate(again)
    assert (second.stop_reason, second.iterations) == (first.stop_reason, first.iterations)
    np.testing.assert_array_equal(second.cMo, first.cMo)


def test_a_moved_start_and_a_removed_key_are_written_as_they_are():
    base = load_scenario(find_lesson("ibvs-four-points"))
    moved = base.with_overrides({"start.cMo": [0.05, -0.02, 0.9, 5.0, -10.0, 30.0], "control.tolerance": None})
    table = tomllib.loads(scenario_toml(moved))
    assert "tolerance" not in table["control"]  # a removed key is not written: the default holds
    again = load_scenario(table)
    assert again.start == moved.start and again.control.tolerance == moved.control.tolerance


def test_the_csv_has_one_row_per_iteration_with_the_results_numbers():
    result = simulate(load_scenario(find_lesson("ibvs-four-points")))
    rows = list(csv.reader(io.StringIO(result_csv(result))))
    header, body = rows[0], rows[1:]
    assert len(body) == result.iterations + 1
    assert header[:5] == ["k", "t (s)", "||e||", "cond(L-hat)", "points in view"]
    column = {name: i for i, name in enumerate(header)}
    k = 37
    assert float(body[k][column["||e||"]]) == result.error_norm[k]
    np.testing.assert_allclose([float(body[k][column[c]]) for c in header[5:11]], pose_to_vector(result.cMo[k]),
                               rtol=0, atol=0)
    label = result.feature_labels[3]
    assert float(body[k][column[f"s {label}"]]) == result.features[k, 3]
    assert float(body[k][column["command vz"]]) == result.velocity[k, 2]
    assert body[-1][column["command vz"]] == ""  # no step after the last measurement


def test_the_json_is_what_vsdemo_run_writes(tmp_path):
    from vsdemo.cli import main

    path = tmp_path / "run.json"
    assert main(["run", "ibvs-four-points", "--json", str(path)]) == 0
    result = simulate(load_scenario(find_lesson("ibvs-four-points")))
    assert json.loads(result_json(result)) == json.loads(path.read_text())


def test_non_finite_numbers_are_empty_cells():
    result = simulate(load_scenario(find_lesson("rotation-180")))  # a diverging run: cond may be infinite
    text = result_csv(result)
    assert "inf" not in text and "nan" not in text
    assert math.isfinite(float(list(csv.reader(io.StringIO(text)))[1][1]))


def test_the_plots_picture_draws_the_cores_plots_one_above_the_other():
    import cv2

    from vsdemo import views
    from vsdemo.export import plots_png

    runs = [simulate(load_scenario(find_lesson("ibvs-four-points"))),
            simulate(load_scenario(find_lesson("ibvs-four-points"), overrides={"control.gain": 1.0}))]
    labels = ["λ = 0.5", "λ = 1"]
    translation, rotation = views.twist_plots(runs, labels)
    plots = {"error": views.error_plot(runs, labels), "translation": translation, "rotation": rotation,
             "condition": views.condition_plot(runs, labels)}
    picture = cv2.imdecode(np.frombuffer(plots_png(plots, runs[0].dt, "two gains"), np.uint8), cv2.IMREAD_COLOR)
    assert picture is not None and picture.shape[0] > picture.shape[1]  # four plots in a column
    assert (picture < 128).any(axis=2).mean() > 0.01  # drawn, not blank


@pytest.mark.parametrize("name", ["helical-path-planning", "tracking-moving-target", "adaptive-gain", "moments"])
def test_the_link_of_every_variant_runs_that_variant_again(name):
    """A page link (``setting_changes`` -> ``link_query`` -> ``read_link``) of each variant loads to the same
    scenario as the variant: the helix's plain IBVS unsets [planning] whole (its keys one by one left an empty
    table, a planned run with every default: 716 iterations instead of the 1500 of plain IBVS)."""
    from vsdemo.export import link_query, read_link, setting_changes

    lesson = load_scenario(find_lesson(name))
    for variant in lesson.lesson.variants:
        expected = lesson.variant(variant)
        lesson_name, overrides = read_link(link_query(name, *setting_changes(lesson, expected)))
        linked = load_scenario(find_lesson(lesson_name), overrides=overrides)
        assert tomllib.loads(scenario_toml(linked)) == tomllib.loads(scenario_toml(expected)), variant
    plain = setting_changes(lesson, lesson.variant("plain"))[1] if name == "helical-path-planning" else ["planning"]
    assert "planning" in plain and not any(key.startswith("planning.") for key in plain)
