"""The servo loop: loop semantics, stop reasons, and the classic behaviours of the laws."""

import math

import numpy as np
import pytest

import vsdemo
from vsdemo.geometry import pose_from_vector
from vsdemo.lessons import load_lesson

VISP = {  # ViSP's servoSimuFourPoints setup (README, "What it is": 419 iterations)
    "title": "ViSP four points",
    "target": {"kind": "square", "size": 0.2},
    "start": {"cMo": [0.15, -0.1, 1.0, 10.0, -10.0, 50.0]},
    "goal": {"cdMo": [0.0, 0.0, 0.75, 0.0, 0.0, 0.0]},
    "control": {"law": "ibvs", "interaction": "current", "depth": "true", "gain": 0.5, "dt": 0.04},
}
ROTATION_180 = {"start.cMo": [0.0, 0.0, 0.75, 0.0, 0.0, 180.0]}


def run(overrides=None, base=VISP):
    return vsdemo.simulate(vsdemo.load_scenario(base, overrides=overrides or {}))


def path_deviation(path):
    """Largest distance of a polyline's points from the straight segment joining its ends, and the segment length."""
    a, b = path[0], path[-1]
    chord = np.linalg.norm(b - a)
    u = (b - a) / chord
    rel = path - a
    return float(np.linalg.norm(rel - np.outer(rel @ u, u), axis=1).max()), float(chord)


def test_visp_four_point_case_converges_in_419_iterations_at_the_goal():
    result = run()
    assert result.stop_reason == "converged"
    assert result.iterations == 419
    assert result.time == pytest.approx(16.76)
    assert result.final_error_norm < 1e-4
    assert np.abs(result.final_cMo - pose_from_vector([0, 0, 0.75, 0, 0, 0])).max() < 1e-3


def test_iteration_count_is_the_first_order_decay_prediction():
    # each step multiplies ||e|| by ~ (1 - lambda dt): k = ln(e0 / tol) / -ln(1 - lambda dt)
    result = run()
    predicted = math.log(result.error_norm[0] / 1e-4) / -math.log(1 - 0.5 * 0.04)
    assert math.ceil(predicted) == result.iterations
    ratios = result.error_norm[1:] / result.error_norm[:-1]
    assert np.allclose(ratios[20:], 0.98, atol=2e-4)


def test_runs_are_deterministic_even_with_noise():
    a = run({"noise.pixel_sigma": 0.5, "noise.seed": 3})
    b = run({"noise.pixel_sigma": 0.5, "noise.seed": 3})
    c = run({"noise.pixel_sigma": 0.5, "noise.seed": 4})
    assert a.iterations == b.iterations and np.array_equal(a.features, b.features)
    assert not np.array_equal(a.features, c.features)


def test_trajectory_has_one_entry_per_measured_iteration_and_one_velocity_per_step():
    for overrides in ({}, ROTATION_180, {**ROTATION_180, "control.interaction": "desired"},
                      {**ROTATION_180, "control.interaction": "mean"}, {"control.max_iterations": 7}):
        result = run(overrides)
        k = result.iterations
        assert len(result.t) == len(result.cMo) == len(result.features) == len(result.error_norm) == k + 1
        assert len(result.condition) == len(result.in_view) == k + 1
        assert len(result.velocity) == k


def test_loop_applies_each_velocity_as_a_constant_twist_for_dt():
    from vsdemo.geometry import exp_se3
    result = run({"control.max_iterations": 5})
    for k in range(5):
        expected = exp_se3(-result.velocity[k] * 0.04) @ result.cMo[k]
        assert np.allclose(result.cMo[k + 1], expected, atol=1e-14)


def test_max_iterations_stops_with_that_many_iterations():
    result = run({"control.max_iterations": 50})
    assert result.stop_reason == "max_iterations" and result.iterations == 50


def test_rotation_180_with_current_matrix_retreats_along_the_optical_axis():
    result = run(ROTATION_180)
    assert result.stop_reason == "diverged"
    # only vz is non-zero, and it is negative (moving away): no rotation at all
    off_axis = np.abs(result.velocity[:, [0, 1, 3, 4, 5]]).max(axis=1)
    assert (off_axis < 1e-9 * np.abs(result.velocity[:, 2])).all()
    assert (result.velocity[:, 2] < 0).all()
    assert result.final_cMo[2, 3] > 100 * 0.75 * 0.99
    assert result.final_pose_error[1] == pytest.approx(180.0, abs=1e-6)


def test_rotation_180_with_desired_matrix_runs_into_the_target():
    result = run({**ROTATION_180, "control.interaction": "desired"})
    assert result.stop_reason == "behind_camera"
    assert (result.velocity[:, 2] > 0).all()
    assert result.cMo[-1][:3, 3] @ [0, 0, 1] < 0.75


def test_rotation_180_with_mean_matrix_is_singular_at_the_start():
    result = run({**ROTATION_180, "control.interaction": "mean"})
    assert result.stop_reason == "singular"
    assert result.iterations == 0
    assert not result.condition[0] < 1e8


def test_singular_threshold_is_the_max_condition_key():
    # the ViSP case has cond(L) ~ 100: a threshold below it stops at once
    assert run({"control.max_condition": 10.0}).stop_reason == "singular"


def test_pbvs_with_cdtc_moves_the_camera_on_a_straight_line_up_to_discretisation():
    deviations = {}
    for dt in (0.04, 0.02):
        result = run({"control.law": "pbvs", "control.dt": dt, "control.max_iterations": 5000})
        assert result.converged
        deviations[dt], chord = path_deviation(result.camera_path)
        length = np.linalg.norm(np.diff(result.camera_path, axis=0), axis=1).sum()
        assert deviations[dt] < 0.005 * length
    # a constant twist over dt is a screw motion: the deviation is first order in dt
    assert deviations[0.04] / deviations[0.02] == pytest.approx(2.0, rel=0.05)


def test_pbvs_with_cto_moves_the_target_origin_on_a_straight_image_line():
    result = run({"control.law": "pbvs", "control.pbvs_translation": "cto"})
    assert result.converged
    t = result.cMo[:, :3, 3]
    deviation, chord = path_deviation(t[:, :2] / t[:, 2:3])
    assert deviation < 0.005 * chord
    # while the camera path is not straight
    camera_deviation, camera_chord = path_deviation(result.camera_path)
    assert camera_deviation > 0.02 * camera_chord


def test_ibvs_moves_image_points_on_straight_lines():
    result = run()
    for i in range(4):
        deviation, chord = path_deviation(result.image_points[:, i])
        assert deviation < 0.01 * chord


@pytest.mark.parametrize("law", ["pbvs", "2.5d"])
def test_3d_laws_turn_the_camera_by_180_degrees(law):
    result = run({**ROTATION_180, "control.law": law})
    assert result.converged
    assert result.final_pose_error[1] < 0.01


def test_2_5d_moves_the_target_origin_on_a_straight_image_line():
    result = run({"control.law": "2.5d"})
    t = result.cMo[:, :3, 3]
    deviation, chord = path_deviation(t[:, :2] / t[:, 2:3])
    assert result.converged and deviation < 0.005 * chord


@pytest.mark.parametrize("overrides", [
    {"control.interaction": "desired"}, {"control.interaction": "mean"},
    {"control.depth": "desired"}, {"control.depth": "constant", "control.depth_value": 0.5},
    {"features.type": "points_pixels", "control.tolerance": 0.08},
    {"features.type": "points_3d"},
    {"calibration.fx_scale": 1.2, "calibration.fy_scale": 0.9, "calibration.cx_offset": 15.0},
])
def test_ibvs_variants_reach_the_goal(overrides):
    result = run(overrides)
    assert result.converged, result.stop_reason
    translation, rotation = result.final_pose_error
    assert translation < 2e-3 and rotation < 0.2


def test_calibration_error_changes_the_path_but_not_the_goal():
    exact, wrong = run(), run({"calibration.fx_scale": 1.3, "calibration.cx_offset": 20.0})
    assert wrong.iterations != exact.iterations
    assert np.abs(wrong.camera_path[50] - exact.camera_path[50]).max() > 1e-3
    assert wrong.final_pose_error[0] < 1e-3


def test_pixel_noise_leaves_a_residual_error_of_the_noise_size():
    result = run({"noise.pixel_sigma": 0.5, "control.max_iterations": 600})
    assert result.stop_reason == "max_iterations"
    residual_pixels = np.median(result.error_norm[-100:]) * 800.0
    # 8 coordinates with sigma = 0.5 px each: ||noise|| ~ 0.5 * sqrt(8) ~ 1.4 px
    assert 0.5 < residual_pixels < 3.0


def test_stop_out_of_view_stops_when_a_point_leaves_the_image():
    base = {**VISP, "start": {"cMo": [-0.05, -0.01, 0.84, -3.7, -61.4, -120.0]}}
    free = run({"control.law": "pbvs"}, base)
    assert free.converged and free.in_view.min() < 4
    stopped = run({"control.law": "pbvs", "control.stop_out_of_view": True}, base)
    assert stopped.stop_reason == "out_of_view"
    assert stopped.iterations == int(np.argmax(free.in_view < 4))


def test_adaptive_gain_converges_faster_with_a_bounded_start():
    constant, adaptive = run(), run({"control.gain": "adaptive"})
    assert adaptive.converged and adaptive.iterations < constant.iterations / 3
    speeds = np.linalg.norm(adaptive.velocity, axis=1)
    slow = run({"control.gain": 0.4})
    assert speeds.max() == pytest.approx(np.linalg.norm(slow.velocity[0]), rel=0.01)


def test_continuous_sequencing_starts_from_zero_velocity():
    result = run({"control.continuous": True})
    assert np.abs(result.velocity[0]).max() < 1e-12
    assert np.linalg.norm(result.velocity[10]) > 0.1
    assert result.converged


def test_saturation_scales_the_whole_twist():
    free, limited = run(), run({"control.max_linear_speed": 0.05, "control.max_angular_speed_deg": 10.0})
    assert limited.converged
    linear = np.linalg.norm(limited.velocity[:, :3], axis=1)
    angular = np.degrees(np.linalg.norm(limited.velocity[:, 3:], axis=1))
    assert linear.max() <= 0.05 + 1e-12 and angular.max() <= 10.0 + 1e-9
    # uniform scaling keeps the direction of the unsaturated command
    v0, w0 = free.velocity[0], limited.velocity[0]
    assert np.allclose(w0 / np.linalg.norm(w0), v0 / np.linalg.norm(v0))


def test_condition_number_is_recorded_at_each_iteration():
    result = run()
    assert np.isfinite(result.condition).all()
    L = vsdemo.Simulation(vsdemo.load_scenario(VISP))
    obs = L.observe(vsdemo.load_scenario(VISP).cMo)
    s = L.task.value(obs)
    assert result.condition[0] == pytest.approx(np.linalg.cond(L.task.interaction(s, L.task.params(obs))))


def test_result_dictionary_follows_the_json_contract():
    d = run().to_dict()
    for key in ("title", "stop_reason", "converged", "iterations", "time", "final_error_norm", "final_cMo",
                "trajectory"):
        assert key in d
    trajectory = d["trajectory"]
    assert len(trajectory["t"]) == len(trajectory["cMo"]) == len(trajectory["features"]) == 420
    assert len(trajectory["velocity"]) == 419
    assert np.array(trajectory["cMo"]).shape == (420, 4, 4)
    assert d["converged"] is True and d["stop_reason"] == "converged"


def test_non_finite_numbers_become_null_in_the_dictionary():
    d = run({**ROTATION_180, "control.interaction": "mean"}).to_dict()
    assert d["trajectory"]["condition"] == [None]


@pytest.mark.parametrize("method", ["homography", "iterative", "opencv_ippe"])
def test_pbvs_on_the_estimated_pose_reaches_the_goal(method):
    exact = run({"control.law": "pbvs", "measurement.pose": "estimated", "measurement.pose_method": method})
    assert exact.converged and exact.iterations == run({"control.law": "pbvs"}).iterations
    noisy = run({"control.law": "pbvs", "measurement.pose": "estimated", "measurement.pose_method": method,
                 "noise.pixel_sigma": 0.3, "control.max_iterations": 800})
    translation, rotation = noisy.final_pose_error
    assert translation < 5e-3 and rotation < 0.5  # the noise floor, not a failure


def test_estimated_pose_settings_are_validated():
    with pytest.raises(vsdemo.ScenarioError, match="measurement.pose_method"):
        vsdemo.load_scenario(VISP, overrides={"measurement.pose": "estimated", "measurement.pose_method": "dlt"})
    with pytest.raises(vsdemo.ScenarioError, match="measurement.source"):
        vsdemo.load_scenario(VISP, overrides={"measurement.source": "image", "control.law": "pbvs"})


def test_pixel_noise_on_features_measured_in_the_image_is_noted_and_changes_nothing():
    """noise.pixel_sigma perturbs projected features; measured features have the image's own noise instead."""
    from vsdemo.lessons import load_lesson

    base = load_lesson("ibvs-on-measured-features").with_overrides({"control.max_iterations": 30})
    noisy = base.with_overrides({"noise.pixel_sigma": 2.0})
    assert not base.notes
    assert any("measurement.image_noise" in note for note in noisy.notes)
    np.testing.assert_array_equal(vsdemo.simulate(noisy).cMo, vsdemo.simulate(base).cMo)


def test_the_omnidirectional_lessons_image_paths_are_straight_and_its_camera_path_bends():
    """What the lesson says it shows: IBVS on the unified model's x, y makes straight image paths (the screen
    drew them straight while an older text said curves); the camera's own path is far from straight."""
    from vsdemo.lessons import load_lesson
    from vsdemo.sim.figures import image_line_deviation, straight_line_deviation

    result = vsdemo.simulate(load_lesson("omnidirectional-camera"))
    assert image_line_deviation(result) < 0.02
    assert straight_line_deviation(result) > 0.05


@pytest.mark.parametrize("lesson, moving, world", [
    ("ibvs-four-points", "camera", "the target's frame"),
    ("eye-to-hand", "target", "the target's frame at the goal (the fixed camera where the goal camera is)"),
    ("pan-tilt", "camera", "the robot's base"),
    ("tracking-moving-target", "camera and target", "the target's start frame"),
    ("gaze-tracking", "camera and target", "the robot's base"),
    ("stereo-seven-laws", "camera", "the target's frame"),
])
def test_a_result_says_where_the_camera_and_the_target_are(lesson, moving, world):
    """wMc and wMo per measurement, in the platform's world: they agree with cMo (cMo = wMc^-1 wMo), the
    part that does not move stays put, and the JSON carries both."""
    from vsdemo.geometry import inverse_all

    scenario = load_lesson(lesson)
    r = vsdemo.simulate(scenario if scenario.stereo is not None else
                        scenario.with_overrides({"control.max_iterations": 60}))
    assert (r.moving, r.world) == (moving, world)
    np.testing.assert_allclose(inverse_all(r.wMc) @ r.wMo, r.cMo, atol=1e-12)
    steps_c = np.abs(np.diff(r.wMc, axis=0)).max()
    steps_o = np.abs(np.diff(r.wMo, axis=0)).max()
    assert (steps_c > 1e-6) == ("camera" in moving) and (steps_o > 1e-6) == ("target" in moving)
    if scenario.robot is not None and moving == "camera":  # the base's world: the target where the lesson puts it
        np.testing.assert_allclose(r.wMo[0], scenario.robot.wMo, atol=1e-12)
    if lesson == "eye-to-hand":  # the camera where the goal camera is: the target reaches the origin at the goal
        np.testing.assert_allclose(r.wMc[0], np.linalg.inv(scenario.cdMo), atol=1e-12)
    trajectory = r.to_dict()["trajectory"]
    assert np.array(trajectory["wMc"]).shape == np.array(trajectory["wMo"]).shape == (r.iterations + 1, 4, 4)


@pytest.mark.parametrize("lesson, units", [
    ("ibvs-four-points", ("",) * 8), ("pbvs-vs-ibvs", ("m",) * 3 + ("rad",) * 3),
    ("polar-points", ("", "rad") * 4), ("stereo-seven-laws", ("px",) * 4)])
def test_a_result_names_the_unit_of_each_error_component_and_its_json_too(lesson, units):
    result = vsdemo.simulate(load_lesson(lesson).with_overrides({"control.max_iterations": 400}))
    assert result.error_units == units and len(units) == result.error.shape[1]
    assert result.to_dict(trajectory=False)["error_units"] == list(units)


def test_a_result_prints_as_one_line_of_its_outcome():
    """A notebook prints a Result: the dataclass's repr printed every array (28,028 characters, issue 25)."""
    import vsdemo
    from vsdemo.lessons import load_lesson

    result = vsdemo.simulate(load_lesson("ibvs-four-points"))
    text = repr(result)
    assert "\n" not in text and len(text) < 200
    assert text == (f"<Result 'IBVS with four points': converged after {result.iterations} iterations "
                    f"(t = {result.iterations * result.dt:.2f} s), ||e|| = {result.final_error_norm:.3g}>")
