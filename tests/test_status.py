"""The status words of the web app, on real runs of the lessons."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import vsdemo
from vsdemo.lessons import load_lesson
from vsdemo.status import (NEAR_SINGULAR_CONDITION, describe, format_condition, motion_along_optical_axis,
                           stalled, summary)


@pytest.fixture(scope="module")
def four_points():
    return vsdemo.simulate(load_lesson("ibvs-four-points"))


@pytest.fixture(scope="module")
def rotation():
    scenario = load_lesson("rotation-180")
    return {choice: vsdemo.simulate(scenario.with_overrides({"control.interaction": choice}))
            for choice in ("current", "desired", "mean")}


def test_converged_run_says_converged_after_419_iterations(four_points):
    status = summary(four_points)
    assert status.kind == "converged"
    assert status.severity == "ok"
    assert status.headline == "converged after 419 iterations (t = 16.76 s)"
    assert status.warnings == ()


def test_a_converging_run_says_converging_with_its_error(four_points):
    status = describe(four_points, 100)
    assert status.kind == "converging"
    assert status.headline == f"converging: ||e|| = {four_points.error_norm[100]:.3g}"
    assert not any("retreat" in w for w in status.warnings)  # it rotates and translates in all directions


def test_rotation_180_with_current_interaction_retreats_along_the_optical_axis(rotation):
    result = rotation["current"]
    for k in (0, result.iterations // 2, result.iterations):
        status = describe(result, k)
        assert any(w.startswith("retreating along the optical axis") for w in status.warnings), status.text
        assert "vz = -" in status.text
    final = summary(result)
    assert final.kind == "diverged" and final.severity == "failure"
    assert final.headline.startswith("diverged after 38 iterations")


def test_rotation_180_retreat_becomes_near_singular_as_the_camera_goes_away(rotation):
    result = rotation["current"]
    late = describe(result, result.iterations - 1)
    assert any(w.startswith("interaction matrix near-singular (condition number") for w in late.warnings)
    assert result.condition[result.iterations - 1] > NEAR_SINGULAR_CONDITION
    assert not any("near-singular" in w for w in describe(result, 0).warnings)  # cond 119 at the start


def test_rotation_180_with_desired_interaction_advances_and_stops_behind_the_camera(rotation):
    result = rotation["desired"]
    assert any(w.startswith("advancing along the optical axis") for w in describe(result, 0).warnings)
    final = summary(result)
    assert final.kind == "behind_camera"
    assert final.headline == "stopped because the target went behind the camera after 17 iterations (t = 0.68 s)"


def test_rotation_180_with_mean_interaction_is_singular_with_its_condition_number(rotation):
    result = rotation["mean"]
    assert math.isinf(result.condition[0])
    final = summary(result)
    assert final.kind == "singular"
    assert "interaction matrix singular (condition number inf)" in final.headline
    assert "after 0 iterations" in final.headline


def test_features_outside_the_image_are_counted(rotation):
    result = rotation["desired"]
    k = int(np.flatnonzero(result.in_view < result.n_points)[0])
    outside = result.n_points - int(result.in_view[k])
    assert any(w == f"{outside} of 4 points outside the image"  # "1 of 4 points", never "1 of 4 feature"
               for w in describe(result, k).warnings)
    assert not any("outside the image" in w for w in describe(result, 0).warnings)


def test_pbvs_rotates_in_place_without_retreating():
    result = vsdemo.simulate(load_lesson("rotation-180").with_overrides({"control.law": "pbvs"}))
    assert summary(result).kind == "converged"
    assert motion_along_optical_axis(result.velocity[0]) is None


def test_a_camera_that_stops_with_the_error_left_is_a_local_minimum(four_points):
    # the run of the lesson, with its camera made to stop dead at iteration 200 while the error stays
    k = 200
    velocity = four_points.velocity.copy()
    velocity[k:] *= 1e-6
    error_norm = four_points.error_norm.copy()
    error_norm[k:] = error_norm[k]
    stuck = dataclasses.replace(four_points, velocity=velocity, error_norm=error_norm, stop_reason="max_iterations")
    assert not stalled(stuck, k - 1)
    assert stalled(stuck, k + 10)
    assert describe(stuck, k + 10).headline == f"local minimum: velocity ~ 0 while ||e|| = {error_norm[k]:.3g}"
    assert summary(stuck).kind == "local_minimum"
    # and the converging original never is one: its velocity vanishes with its error
    assert not any(stalled(four_points, j) for j in range(0, four_points.iterations, 7))


def test_condition_numbers_read_well():
    assert format_condition(118.70574) == "119"
    assert format_condition(4.35e5) == "4.35e+05"
    assert format_condition(math.inf) == "inf"
    assert format_condition(math.nan) == "inf"


def test_a_shape_partly_outside_the_image_is_not_counted_as_lost_features():
    from vsdemo.lessons import find_lesson
    from vsdemo.scenario import load_scenario

    try:
        scenario = load_scenario(find_lesson("cylinder"))
    except Exception:
        pytest.skip("no cylinder lesson")
    result = vsdemo.simulate(scenario)
    partly = np.flatnonzero(result.in_view < result.n_points)
    if not len(partly):
        pytest.skip("the cylinder stays wholly in view")
    text = describe(result, int(partly[0])).text
    assert "part of the cylinder outside the image" in text and "features outside" not in text


def test_a_stereo_run_says_when_the_rig_keeps_turning_about_its_optical_axis():
    lesson = load_lesson("stereo-seven-laws")
    simplified = vsdemo.simulate(lesson)
    kept = vsdemo.simulate(lesson.with_overrides({"control.law": "stereo_2d_point"}))
    turning = describe(simplified, 299)
    assert any("keeps turning about its optical axis (ωz = +0.0618 rad/s)" in w for w in turning.warnings)
    assert turning.severity == "warning"
    at_rest = describe(kept, 299)
    assert at_rest.kind == "local_minimum" and "cannot reach the desired pair" in at_rest.headline
    assert not any("turning" in w for w in at_rest.warnings)
    assert describe(kept, 400).kind == "secondary" and "circling the point" in describe(kept, 400).headline
    final = describe(kept, kept.iterations)
    assert final.kind == "completed" and final.headline.startswith("ran its 600 iterations")
    perfect = vsdemo.simulate(lesson.with_overrides({"calibration": None}))
    assert not any("turning" in w for k in (100, 299, 500) for w in describe(perfect, k).warnings)


def test_eye_to_hand_words_describe_the_target_moving_relative_to_the_camera():
    """The half turn eye-to-hand: the same relative motion as eye-in-hand, told of the target."""
    from vsdemo.status import camera_twist

    lesson = load_lesson("rotation-180")
    fixed = vsdemo.simulate(lesson.with_overrides({"camera.mount": "eye_to_hand"}))
    moving = vsdemo.simulate(lesson)
    assert fixed.iterations == moving.iterations == 38
    relative = np.array([camera_twist(fixed, i) for i in range(fixed.iterations)])
    # the law inverts L J (J = -cVo), not L: the same twist up to rounding (relative 1e-11 at the last
    # steps, where the retreat has reached 1000 m/s)
    difference = np.abs(relative - moving.velocity).max(axis=1)
    assert (difference <= 1e-10 * np.linalg.norm(moving.velocity, axis=1)).all()
    status = describe(fixed, 10)
    assert any(w.startswith("the target moves away along the optical axis") for w in status.warnings)
    assert not any("advancing" in w for w in status.warnings)
    assert summary(fixed).headline.endswith("the target ran away from the camera")


def test_iteration_zero_claims_nothing_about_the_outcome():
    result = vsdemo.simulate(load_lesson("rotation-180"))  # diverges, its error falling at first
    status = describe(result, 0)
    assert status.kind == "start" and status.headline.startswith("start: ||e||")
    assert describe(result, 1).kind == "converging"  # the error does fall: the retreat is the warning
    assert any("retreating" in w for w in describe(result, 1).warnings)


def test_a_local_minimum_levels_off_before_it_stops():
    result = vsdemo.simulate(load_lesson("local-minimum"))
    kinds = [describe(result, k).kind for k in range(result.iterations + 1)]
    first_levelling, first_minimum = kinds.index("levelling"), kinds.index("local_minimum")
    assert 0 < first_levelling < first_minimum  # "levelling off" comes first, then "local minimum"
    assert set(kinds[1:first_levelling]) == {"converging"}
    status = describe(result, first_levelling)
    assert status.severity == "warning" and "times slower than at its fastest" in status.headline


def test_an_exponential_decay_never_levels_off():
    result = vsdemo.simulate(load_lesson("ibvs-four-points"))
    assert all(describe(result, k).kind == "converging" for k in range(1, result.iterations))


def test_a_run_that_tracks_a_moving_target_says_tracking_and_its_steady_error_never_error_growing():
    """The status read "error growing" in orange at every iteration from 100 to 599 of this lesson, and ended
    "not converged at max_iterations" (issue 23): a tracking error rises and falls as the target moves."""
    from vsdemo.lessons import load_lesson
    from vsdemo.status import describe, steady_window

    result = vsdemo.simulate(load_lesson("tracking-moving-target"))
    assert result.tracking and result.stop_reason == "max_iterations"
    during = [describe(result, k) for k in range(1, result.iterations)]
    assert {s.kind for s in during} == {"tracking"} and {s.severity for s in during} == {"ok"}
    assert all(s.headline.startswith("tracking the moving target: ||e|| = ") for s in during)
    final = describe(result, result.iterations)
    window = steady_window(result)
    last = result.error_norm[-window:]
    assert (final.kind, final.severity) == ("tracking", "ok")
    assert f"steady error ||e|| = {np.mean(last):.3g} on average, at most {np.max(last):.3g}" in final.headline
    assert f"(the last {window} iterations)" in final.headline and "not converged" not in final.headline


def test_a_planned_reference_is_followed_not_converged_or_diverging_on_the_way():
    from vsdemo.lessons import load_lesson
    from vsdemo.status import describe

    result = vsdemo.simulate(load_lesson("helical-path-planning"))
    kinds = {describe(result, k).kind for k in range(1, result.iterations, 7)}
    assert kinds <= {"tracking", "local_minimum"} and "tracking" in kinds
    assert describe(result, 50).headline.startswith("following the planned reference s*(t): ||e|| = ")
    assert describe(result, result.iterations).kind == "converged"


@pytest.mark.parametrize("name", ["virtual-links", "trajectory-following", "ibvs-four-points"])
def test_a_normal_approach_and_an_intended_advance_are_no_warning(name):
    """"advancing into the target" was shown on a normal approach (virtual-links) and on the motion a
    lesson asks for (trajectory-following); it stays for the half turn with L(s*) (the test above)."""
    from vsdemo.lessons import load_lesson
    from vsdemo.status import describe

    result = vsdemo.simulate(load_lesson(name))
    for k in range(0, result.iterations + 1, 5):
        assert not any("advancing" in w or "into the camera" in w for w in describe(result, k).warnings), k


def test_a_robot_run_says_what_its_joints_leave_free_not_what_l_alone_leaves():
    """The pan-tilt head's status said "virtual link of class 4: translation along the line of sight, 3
    rotations" though the head cannot translate and L J (2 x 2) is invertible; the SCARA said "class 2"
    (issues 23, 24). The words come from the kernel of L(s*) J in joint space."""
    from vsdemo.features.virtual_links import goal_virtual_link
    from vsdemo.lessons import load_lesson
    from vsdemo.sim.build import build
    from vsdemo.status import joint_freedom_words, summary

    for name in ("pan-tilt", "scara-four-schemes"):
        result = vsdemo.simulate(load_lesson(name))
        assert goal_virtual_link(result.scenario).dimension > 0  # L alone leaves motions free ...
        assert joint_freedom_words(result) is None  # ... which these joints cannot make
        assert "virtual link" not in summary(result).text and "class" not in summary(result).text
    panda = vsdemo.simulate(load_lesson("arm-joint-limits"))
    words = joint_freedom_words(panda)
    assert words == ("the 7 joints leave 1 motion free (the kernel of L(s*) J at the final joints): the arm's "
                     "self-motion, which the camera does not see")
    parts = build(panda.scenario)  # an independent check: the null vector of W moves no camera
    L = parts.task.interaction(parts.reference.at(0.0)[0], parts.params_star)
    J = parts.platform.joint_jacobian(panda.joints[-1])
    k = np.linalg.svd(L @ J)[2][-1]
    assert np.linalg.norm(L @ J @ k) < 1e-9 and np.linalg.norm(J @ k) < 1e-9
    assert words in summary(panda).text


def test_a_converged_run_ends_without_motion_words():
    """The teacher's walk: scheme A of the SCARA ended "retreating along the optical axis (vz = -5.69e-05 m/s,
    no rotation)" in orange: its last step's twist is a pure retreat, of micrometres per second."""
    result = vsdemo.simulate(load_lesson("scara-four-schemes").variant("A"))
    assert result.converged and motion_along_optical_axis(result.velocity[-1]) == "retreating"
    final = describe(result, result.iterations)
    assert final.warnings == () and final.severity == "ok", final
