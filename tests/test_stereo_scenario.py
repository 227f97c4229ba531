"""camera.model = "stereo": the scenario keys, the run through vsdemo.simulate and `vsdemo run`,
and the stereo-seven-laws lesson's text, number by number."""

import json
import math

import numpy as np
import pytest

import vsdemo
from vsdemo.cli import main
from vsdemo.lessons import find_lesson, load_lesson
from vsdemo.scenario import STEREO_LAWS, ScenarioError, load_scenario
from vsdemo.geometry import inverse
from vsdemo.stereo import (PAPER_AMPLITUDE, PAPER_BASELINE, PAPER_DT, PAPER_FU, PAPER_FV, PAPER_GAIN, PAPER_OMEGA,
                           PAPER_POSITIONING_ITERATIONS, PAPER_SECONDARY_GAIN, REPRESENTATIVE_ERROR, figures,
                           paper_start_wMe, phase)

LESSON = "stereo-seven-laws"


@pytest.fixture(scope="module")
def lesson():
    return load_lesson(LESSON)


@pytest.fixture(scope="module")
def runs(lesson):
    return {law: vsdemo.simulate(lesson.with_overrides({"control.law": law})) for law in STEREO_LAWS}


@pytest.fixture(scope="module")
def calibrated_runs(lesson):
    return {law: vsdemo.simulate(lesson.with_overrides({"control.law": law, "calibration": None}))
            for law in STEREO_LAWS}


def minimal(**sections):
    data = {"camera": {"model": "stereo", "width": 320, "height": 240, "fx": 300.0, "fy": 450.0, "baseline": 0.118},
            "target": {"kind": "point"}, "start": {"cMo": [0.08, -0.05, 0.65, 6.0, -8.0, 17.0]},
            "goal": {"cdMo": [0.0, 0.0, 0.4425, 0.0, 0.0, 0.0]}, "control": {"gain": 1.0, "dt": 0.033}}
    for name, table in sections.items():
        data[name] = {**data.get(name, {}), **table}
    return data


# ---------------------------------------------------------------- the scenario is the study's run


def test_the_lesson_is_the_studys_representative_run(lesson, runs):
    """The lesson's keys describe exactly the study's rig, error, start, goal and phases."""
    setup, c = lesson.stereo, lesson.control
    assert setup.error == REPRESENTATIVE_ERROR
    assert (setup.rig.left.fx, setup.rig.left.fy, setup.rig.baseline) == (PAPER_FU, PAPER_FV, PAPER_BASELINE)
    assert np.allclose(setup.rig.centred(runs["stereo_2d_point"].desired_features), [40.0, 0.0, -40.0, 0.0],
                       atol=1e-9)
    assert np.allclose(inverse(lesson.cMo), paper_start_wMe(), atol=1e-12)
    assert (c.dt, c.gain, c.max_iterations) == (PAPER_DT, PAPER_GAIN, 600)
    secondary = setup.secondary
    assert (secondary.kind, secondary.start_iteration, secondary.amplitude, secondary.gain) == \
        ("circle", PAPER_POSITIONING_ITERATIONS, PAPER_AMPLITUDE, PAPER_SECONDARY_GAIN)
    assert math.radians(secondary.omega_deg) == pytest.approx(PAPER_OMEGA, rel=1e-12)


def test_a_stereo_run_is_a_result_with_the_contracts_shapes(runs):
    r = runs["stereo_2d_point"]
    assert r.scenario.stereo is not None and r.feature_labels == ("u_l", "v_l", "u_r", "v_r")
    assert r.iterations == 600 and len(r.t) == 601 and r.velocity.shape == (600, 6)
    assert r.cMo.shape == (601, 4, 4) and r.features.shape == (601, 4)
    assert np.allclose(r.error, r.features - r.desired_features)
    assert np.allclose(r.error_norm, np.linalg.norm(r.error, axis=1))
    # cMo is the point in the end-effector frame: its image through the true rig is the measurement
    P_e = r.cMo[:, :3, 3]
    assert np.allclose([r.scenario.stereo.true_rig.project(P) for P in P_e[:5]], r.features[:5], atol=1e-9)
    # the command is the end-effector twist; with the rig at e (eMrig = I) it is the rig's twist too
    assert np.array_equal(r.command, r.velocity)


# ---------------------------------------------------------------- what the lesson's text says


def test_every_law_stops_5_to_7_pixels_short_of_the_unreachable_goal(runs, lesson):
    shortfalls = [figures(r)["image_error_positioning"] for r in runs.values()]
    assert all(r.stop_reason == "max_iterations" for r in runs.values())
    assert (round(min(shortfalls), 1), round(max(shortfalls), 1)) == (5.2, 7.2)
    assert "5.2 to 7.2 pixels short" in lesson.lesson.text


def test_the_simplified_law_keeps_turning_about_the_optical_axis(runs, lesson):
    r = runs["simplified_stereo_2d_point"]
    summary = figures(r)
    assert round(summary["omega_z_positioning"], 3) == 0.062 and round(summary["omega_z_secondary"], 3) == 0.062
    turned = math.degrees(float(np.sum(r.command[:, 5])) * r.dt)
    assert round(abs(turned)) == 73
    for figure in ("0.062 rad/s", "73°"):
        assert figure in lesson.lesson.text


@pytest.mark.parametrize("law, positioning, secondary", [
    ("stereo_2d_point", 2e-6, 3e-5), ("point_3d", 0.0, 3e-5), ("linearized_2d_point_z", 0.0, 3e-5),
    ("point_2d_z_end_effector", 2e-6, 1e-4), ("point_2d_z_camera", 2e-6, 2e-3), ("point_2d_z_direct", 2e-7, 2e-3),
])
def test_the_other_laws_stop_turning_with_the_quoted_figures(runs, law, positioning, secondary):
    """The text quotes each figure to one significant digit (0 for what is below 1e-20)."""
    summary = figures(runs[law])

    def one_digit(value):
        return 0.0 if value < 1e-20 else float(f"{value:.0e}")

    assert one_digit(summary["omega_z_positioning"]) == positioning
    assert one_digit(summary["omega_z_secondary"]) == secondary


def test_laws_6_and_7_oscillate_with_zero_mean_also_with_a_perfect_rig(runs, calibrated_runs):
    for law in ("point_2d_z_camera", "point_2d_z_direct"):
        for r in (runs[law], calibrated_runs[law]):
            w = r.command[:, 5][phase(r)[:r.iterations] == 1]
            assert np.abs(w).mean() > 1e-3 and abs(w.mean()) < 0.1 * np.abs(w).mean()


def test_without_the_calibration_error_all_seven_converge_and_none_turns(calibrated_runs):
    for law, r in calibrated_runs.items():
        summary = figures(r)
        assert summary["image_error_positioning"] < 0.0055, law          # "to 0.005 pixels"
        assert summary["omega_z_positioning"] < 1e-6, law


def test_law_1_with_the_plain_pseudo_inverse_spins_and_diverges(lesson, runs):
    design = runs["stereo_2d_point"]
    sv = design.series["singular_values"][phase(design) == 0][-1]       # at rest, end of the positioning
    assert round(sv[0] / sv[3], -2) == 4800                              # "1/4800 of the largest"
    r = vsdemo.simulate(lesson.with_overrides({"control.law": "stereo_2d_point", "control.inverse": "plain"}))
    assert r.stop_reason == "diverged"
    assert round(figures(r)["omega_z_positioning"], 1) == 15.7
    assert round(float(np.linalg.norm(r.cMo[-1, :3, 3]))) == 66         # "the point 66 m away"
    for figure in ("1/4800", "15.7 rad/s", "66 m"):
        assert figure in lesson.lesson.text


# ---------------------------------------------------------------- other settings and stop reasons


def test_without_a_secondary_task_the_tolerance_stops_the_run():
    r = vsdemo.simulate(load_scenario(minimal(control={"tolerance": 1e-3})))
    assert r.stop_reason == "converged" and r.final_error_norm < 1e-3
    assert r.error_norm[-2] >= 1e-3



def test_leaving_an_image_stops_the_run_when_asked():
    data = minimal(start={"cMo": [0.3, 0.0, 0.5, 0.0, 0.0, 0.0]}, control={"stop_out_of_view": True})
    scenario = load_scenario(data)
    r = vsdemo.simulate(scenario)
    # the point is outside the left image (u_l = 160 + 300 (0.3 + 0.059) / 0.5 = 375 > 320) from the start
    assert r.stop_reason == "out_of_view" and r.iterations == 0 and r.in_view[0] == 0
    assert vsdemo.simulate(scenario.with_overrides({"control.stop_out_of_view": False})).stop_reason == "converged"


def test_pixel_noise_is_seeded_and_acts_on_the_measurement():
    base = load_scenario(minimal(control={"max_iterations": 50}))
    noisy = base.with_overrides({"noise.pixel_sigma": 0.5, "noise.seed": 3})
    a, b = vsdemo.simulate(noisy), vsdemo.simulate(noisy)
    assert np.array_equal(a.features, b.features)
    clean = vsdemo.simulate(base)
    difference = np.abs(a.features[0] - clean.features[0])            # the same pose, the noise only
    assert 0.0 < difference.max() < 5 * 0.5


def test_each_camera_has_its_own_intrinsics():
    scenario = load_scenario(minimal(camera={"right": {"fx": 330.0, "cx": 150.0}}))
    rig = scenario.stereo.rig
    assert (rig.left.fx, rig.right.fx, rig.right.cx, rig.right.fy) == (300.0, 330.0, 150.0, 450.0)
    r = vsdemo.simulate(scenario.with_overrides({"control.max_iterations": 1}))
    # the desired right pixel comes through the right camera's own K: u_r* = 150 + 330 (-0.059 / 0.4425)
    assert r.desired_features[2] == pytest.approx(150.0 - 330.0 * 0.059 / 0.4425)


def test_json_of_vsdemo_run(capsys):
    assert main(["run", str(find_lesson(LESSON)), "--set", "control.max_iterations=320", "--json", "-"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["stop_reason"] == "max_iterations" and out["iterations"] == 320
    assert len(out["trajectory"]["features"]) == 321 and len(out["trajectory"]["velocity"]) == 320
    assert out["stereo"]["law"] == "simplified_stereo_2d_point" and out["final_rotation_error_deg"] is None
    assert len(out["stereo"]["trajectory"]["phase"]) == 321 and out["stereo"]["trajectory"]["phase"][-1] == 1
    assert out["stereo"]["omega_z_positioning"] == pytest.approx(0.062, abs=1e-3)


@pytest.mark.parametrize("change, message", [
    ({"camera": {"baseline": None}}, "camera.baseline: is required"),
    ({"camera": {"baseline": -0.1}}, "camera.baseline = -0.1: must be > 0"),
    ({"target": {"kind": "square", "size": 0.2}}, 'use kind = "point"'),
    ({"calibration": {"fx_scale": 1.1}}, "is for a single camera"),
    ({"calibration": {"baseline_error": -0.2}}, "true baseline must stay positive"),
    ({"calibration": {"left_focal_scale": [1.0, 20.0]}}, "from 0.1 to 10"),
    ({"control": {"law": "ibvs"}}, '"stereo_2d_point", "simplified_stereo_2d_point"'),
    ({"control": {"gain": "adaptive"}}, "constant gain"),
    ({"control": {"as_printed": True}}, 'applies to law "point_2d_z_direct" only'),
    ({"control": {"inverse": "full"}}, '"design_rank", "plain"'),
    ({"secondary": {"start_iteration": 5000}}, "must be below control.max_iterations"),
    ({"measurement": {"source": "image"}}, "measures by projection through the true rig"),
    ({"camera": {"mount": "eye_to_hand"}}, '"eye_in_hand" only'),
    ({"start": {"cMo": [0.0, 0.0, -0.1, 0.0, 0.0, 0.0]}}, "behind the left camera"),
    ({"features": {"type": "points"}}, 'allowed: "stereo_point"'),
    ({"secondary": {"start_iteration": 0}}, "must be an integer from 1"),
    ({"control": {"adaptive_gain": {"at_zero": 5.0}}}, "take a constant gain (control.gain, 1/s)"),
    ({"calibration": {"right_principal_offset": [1e9, 0.0]}}, "must stay within the image size"),
])
def test_bad_stereo_input_names_the_key_and_what_is_allowed(change, message):
    data = minimal()
    for section, table in change.items():
        data.setdefault(section, {})
        for key, value in table.items():
            if value is None:
                data[section].pop(key, None)
            else:
                data[section][key] = value
    with pytest.raises(ScenarioError, match=None) as caught:
        load_scenario(data, source="mine.toml")
    assert str(caught.value).startswith("mine.toml: ") and message in str(caught.value)


@pytest.mark.parametrize("data, message", [
    ({"target": {"kind": "point"}}, 'single point of camera.model = "stereo"'),
    ({"camera": {"baseline": 0.1}}, 'applies to model = "stereo" only'),
    ({"secondary": {"kind": "circle"}}, 'camera.model = "stereo" only'),
    ({"control": {"inverse": "plain"}}, 'applies to camera.model = "stereo" only'),
    ({"calibration": {"left_misalignment_deg": [1, 0, 0]}}, "unknown key"),
])
def test_stereo_keys_are_refused_for_a_single_camera(data, message):
    base = {"start": {"cMo": [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]}, "goal": {"cdMo": [0.0, 0.0, 0.75, 0.0, 0.0, 0.0]}}
    with pytest.raises(ScenarioError) as caught:
        load_scenario({**base, **data}, source="mono.toml")
    assert message in str(caught.value)


def test_mono_control_keys_on_a_stereo_scenario_are_said_in_notes():
    scenario = load_scenario(minimal(control={"interaction": "desired", "depth": "constant"}))
    assert len(scenario.notes) == 1 and "control.interaction, control.depth act on the single-camera" in \
        scenario.notes[0]
    assert scenario.with_overrides({"control.depth": None}).notes[0].count("acts on") == 1


def test_without_a_secondary_task_every_frame_is_positioning(lesson):
    r = vsdemo.simulate(lesson.with_overrides({"secondary": None}))
    assert r.stop_reason == "max_iterations" and len(phase(r)) == 601
    assert phase(r).max() == 0                                         # the last frame too


def test_a_secondary_table_without_a_task_says_its_keys_do_not_act():
    scenario = load_scenario(minimal(secondary={"kind": "none", "amplitude": 0.3}))
    assert scenario.stereo.secondary.kind == "none"
    assert scenario.notes == ('secondary.kind = "none": secondary.amplitude do not act (no secondary task)',)


def test_the_condition_number_counts_the_inverted_singular_values_only(lesson, runs):
    design = runs["stereo_2d_point"]
    sv = design.series["singular_values"]
    np.testing.assert_allclose(design.condition, sv[:, 0] / sv[:, 2])       # rank 3 by design
    plain = vsdemo.simulate(lesson.with_overrides({"control.law": "stereo_2d_point", "control.inverse": "plain",
                                                    "control.max_iterations": 50, "secondary": None}))
    sv = plain.series["singular_values"]
    np.testing.assert_allclose(plain.condition, sv[:, 0] / sv[:, 3])


def test_vsdemo_run_says_the_study_figures_in_one_line(capsys):
    lesson = str(find_lesson(LESSON))
    assert main(["run", lesson]) == 0
    line = capsys.readouterr().out.strip()
    # the status line of the app's last frame (vsdemo/status.py), then the study's figures
    assert "ran its 600 iterations (positioning, then the secondary task" in line
    assert "||s - s*|| = 5.33 px" in line and "0.062 rad/s during the secondary task" in line
    assert main(["run", lesson, "--set", "secondary.kind=\"none\""]) == 0
    out = capsys.readouterr().out
    assert "not converged at max_iterations after 600 iterations" in out and "secondary task" not in out.splitlines()[0]


def test_find_local_minimum_refuses_a_stereo_scenario(capsys):
    assert main(["find-local-minimum", str(find_lesson(LESSON)), "--trials", "3"]) == 2
    err = capsys.readouterr().err
    assert 'camera.model = "stereo"' in err and "use vsdemo stereo" in err and "Traceback" not in err


def test_the_rotation_grows_with_the_rig_error(lesson):
    """The text: twice the error, 0.126 rad/s (the closed form is linear in a small misalignment)."""
    from vsdemo.scenario import scaled_stereo_error

    def omega_z(factor):
        raw = dict(lesson.raw)
        raw["calibration"] = scaled_stereo_error(lesson.raw["calibration"], factor)
        return figures(vsdemo.simulate(load_scenario(raw, source=lesson.source)))["omega_z_positioning"]

    once, twice = omega_z(1.0), omega_z(2.0)
    assert round(twice, 3) == 0.126 and "0.126 rad/s" in lesson.lesson.text
    assert twice / once == pytest.approx(2.0, rel=0.05)
    assert omega_z(0.0) < 1e-9
