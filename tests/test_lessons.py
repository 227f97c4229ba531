"""Every lesson loads, runs headless, and ends as its text says; the specific claims of each text are checked."""

from pathlib import Path

import numpy as np
import pytest

import vsdemo
from vsdemo.lessons import DEFAULT_LESSON, catalogue, find_lesson, load_lesson

LESSONS = sorted(p.stem for p in (Path(__file__).resolve().parent.parent / "lessons").glob("*.toml"))


def path_length(path):
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


def test_the_required_lessons_exist():
    assert {"ibvs-four-points", "rotation-180", "pbvs-vs-ibvs", "wrong-depth", "adaptive-gain",
            "local-minimum"} <= set(LESSONS)
    assert catalogue()[0].name == DEFAULT_LESSON


@pytest.mark.parametrize("name", LESSONS)
def test_lesson_has_its_text_and_ends_as_it_promises(name):
    scenario = load_lesson(name)
    lesson = scenario.lesson
    assert lesson.summary and lesson.text.strip() and lesson.observe
    assert "stop_reason" in lesson.expect, "each lesson states the outcome its text promises"
    result = vsdemo.simulate(scenario)
    assert result.stop_reason == lesson.expect["stop_reason"]
    if "iterations" in lesson.expect:
        assert result.iterations == lesson.expect["iterations"]
        assert str(lesson.expect["iterations"]) in lesson.text
    if "local_minimum" in lesson.expect:
        assert result.local_minimum == lesson.expect["local_minimum"]


def test_find_lesson_by_name_file_name_or_path():
    path = find_lesson("rotation-180")
    assert find_lesson("rotation-180.toml") == path and find_lesson(str(path)) == path
    with pytest.raises(vsdemo.ScenarioError, match="no such lesson"):
        find_lesson("rotation-90")


def run(name, overrides=None, **more):
    return vsdemo.simulate(load_lesson(name).with_overrides({**(overrides or {}), **more}))


def test_rotation_180_text_all_three_interaction_choices():
    current = run("rotation-180")
    assert current.stop_reason == "diverged" and (current.velocity[:, 2] < 0).all()
    assert run("rotation-180", {"control.interaction": "desired"}).stop_reason == "behind_camera"
    mean = run("rotation-180", {"control.interaction": "mean"})
    assert mean.stop_reason == "singular" and mean.iterations == 0
    assert run("rotation-180", {"control.law": "pbvs"}).converged


def test_pbvs_vs_ibvs_text_numbers():
    pbvs = run("pbvs-vs-ibvs")
    assert pbvs.in_view.min() == 2 and int(np.argmax(pbvs.in_view < 4)) == 17
    assert path_length(pbvs.camera_path) == pytest.approx(0.669, abs=0.001)
    a, b = pbvs.camera_path[0], pbvs.camera_path[-1]
    u = (b - a) / np.linalg.norm(b - a)
    deviation = np.linalg.norm((pbvs.camera_path - a) - np.outer((pbvs.camera_path - a) @ u, u), axis=1).max()
    assert deviation == pytest.approx(0.0040, abs=0.00005)
    finer = run("pbvs-vs-ibvs", {"control.dt": 0.02, "control.max_iterations": 4000}).camera_path
    u = (finer[-1] - finer[0]) / np.linalg.norm(finer[-1] - finer[0])
    finer_deviation = np.linalg.norm((finer - a) - np.outer((finer - a) @ u, u), axis=1).max()
    assert deviation / finer_deviation == pytest.approx(2.0, rel=0.05)
    ibvs = run("pbvs-vs-ibvs", {"control.law": "ibvs"})
    assert ibvs.converged and ibvs.in_view.min() == 4
    assert path_length(ibvs.camera_path) == pytest.approx(2.65, abs=0.01)
    mixed = run("pbvs-vs-ibvs", {"control.law": "2.5d"})
    assert mixed.converged and mixed.in_view.min() == 4
    assert path_length(mixed.camera_path) == pytest.approx(0.83, abs=0.01)


def test_wrong_depth_text_numbers():
    assert run("wrong-depth", {"control.depth": "true"}).iterations == 419
    assert run("wrong-depth", {"control.depth_value": 0.75}).iterations == 440
    far = run("wrong-depth", {"control.depth_value": 3.0})
    assert far.iterations == 423
    assert path_length(far.camera_path) == pytest.approx(0.41, abs=0.005)
    assert path_length(run("wrong-depth", {"control.depth": "true"}).camera_path) == pytest.approx(0.38, abs=0.005)
    assert path_length(run("wrong-depth", {"control.depth_value": 20.0}).camera_path) == pytest.approx(0.51, abs=0.005)


def test_adaptive_gain_text_numbers():
    adaptive = run("adaptive-gain")
    assert np.linalg.norm(adaptive.velocity, axis=1).max() == pytest.approx(0.42, abs=0.005)
    constant = {"control.adaptive_gain": None}
    assert run("adaptive-gain", {**constant, "control.gain": 0.4}).iterations == 524
    fast = run("adaptive-gain", {**constant, "control.gain": 4.0})
    assert fast.iterations == 49 and np.linalg.norm(fast.velocity[0]) == pytest.approx(4.2, abs=0.05)
    smooth = run("adaptive-gain", {"control.continuous": True})
    speeds = np.linalg.norm(smooth.velocity, axis=1)
    assert speeds[0] < 1e-12 and int(np.argmax(speeds)) == 16 and smooth.iterations == 125


def test_local_minimum_text_numbers():
    stuck = run("local-minimum")
    assert stuck.local_minimum
    assert stuck.final_error_norm == pytest.approx(0.0517, abs=1e-4)
    assert np.linalg.norm(stuck.velocity[-1]) < 1e-9
    assert stuck.final_pose_error[1] == pytest.approx(61.1, abs=0.1)
    desired = run("local-minimum", {"control.interaction": "desired"})
    assert desired.converged and desired.iterations == 459 and desired.in_view.min() == 1
    mean = run("local-minimum", {"control.interaction": "mean"})
    assert mean.converged and mean.iterations == 428 and mean.in_view.min() == 4


def test_local_minimum_search_finds_the_lesson_case():
    from vsdemo.search import find_local_minima
    report = find_local_minima(load_lesson("local-minimum"), trials=20, seed=0)
    assert report["local_minima"], "the documented search finds local minima around this goal"
    for found in report["local_minima"]:
        assert found["current"]["final_error_norm"] == pytest.approx(0.0517, abs=1e-3)


def test_arm_joint_limits_text_two_points_start_outside_the_image_and_come_in():
    """The status opened with "2 of 4 points outside the image", which the text did not say (issue 23)."""
    text = load_lesson("arm-joint-limits").lesson.text
    assert "Two of\nthe four points start outside the image" in text
    result = run("arm-joint-limits")
    assert result.in_view[0] == 2 and result.in_view[-1] == 4
    stopped = run("arm-joint-limits", {"control.stop_out_of_view": True})
    assert (stopped.stop_reason, stopped.iterations) == ("out_of_view", 0)
