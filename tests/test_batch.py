"""The batched simulation (vsdemo/sim/batch.py) against vsdemo.simulate, run by run."""

import numpy as np
import pytest

import vsdemo
from vsdemo.control.laws import least_squares_and_spectrum
from vsdemo.features.points import point_interaction
from vsdemo.geometry import exp_se3_rows, pose_from_vector
from vsdemo.lessons import load_lesson
from vsdemo.sim.batch import (BatchUnsupported, batch_refusal, exp_se3_batch, simulate_batch,
                              solve_least_squares_batch)
from vsdemo.sim.figures import path_length
from vsdemo.sweep import random_start_vectors


def run_both(scenario, vectors, exact=False):
    """The batched runs and the single runs of ``scenario`` from the start.cMo ``vectors``."""
    batch = simulate_batch(scenario, np.stack([pose_from_vector(v) for v in vectors]), exact=exact)
    singles = [vsdemo.simulate(scenario.with_overrides({"start.cMo": [float(c) for c in v]})) for v in vectors]
    return batch, singles


def assert_same_runs(batch, singles, pose_tolerance=1e-9):
    assert batch.stop_reason.tolist() == [r.stop_reason for r in singles]
    assert batch.iterations.tolist() == [r.iterations for r in singles]
    assert batch.local_minimum.tolist() == [r.local_minimum for r in singles]
    worst = max(float(np.abs(r.final_cMo - c).max()) for r, c in zip(singles, batch.final_cMo))
    assert worst <= pose_tolerance
    for r, norm, length, speed in zip(singles, batch.final_error_norm, batch.path_length, batch.final_speed):
        assert norm == pytest.approx(r.final_error_norm, rel=1e-9, abs=1e-15)
        assert length == pytest.approx(path_length(r), rel=1e-9, abs=1e-12)
        # at a local minimum ||v|| ~ 1e-10 is what is left of L^+ e: both solves agree to their rounding, 1e-15
        assert speed == pytest.approx(np.linalg.norm(r.velocity[-1]) if len(r.velocity) else 0.0, rel=1e-9, abs=1e-13)
    return worst


@pytest.mark.parametrize("lesson, overrides", [
    ("ibvs-four-points", {}),
    ("local-minimum", {}),
    ("rotation-180", {"control.interaction": "desired"}),
])
def test_200_batched_starts_end_as_their_single_runs(lesson, overrides):
    scenario = load_lesson(lesson).with_overrides(overrides)
    batch, singles = run_both(scenario, random_start_vectors(200, seed=0))
    assert_same_runs(batch, singles)
    reasons = set(batch.stop_reason)
    # the starts are not all alike: the local-minimum lesson's goal has its minimum, the half turn runs into the plate
    assert {"local-minimum": {"max_iterations", "converged"}, "rotation-180": {"behind_camera", "converged"}}.get(
        lesson, {"converged"}) <= reasons
    if lesson == "local-minimum":
        assert batch.local_minimum.sum() > 50


@pytest.mark.parametrize("overrides", [
    {"features.type": "points_pixels", "control.tolerance": 0.05, "control.interaction": "mean"},
    {"control.depth": "desired", "control.interaction": "mean"},
    {"control.depth": "constant", "control.depth_value": 0.5},
    {"control.stop_out_of_view": True},
    {"features.points": [1, 2, 3], "control.max_iterations": 300},
    {"control.interaction": "desired", "control.depth": "constant", "control.depth_value": 2.0},
])
def test_each_batched_setting_ends_as_the_single_runs(overrides):
    scenario = load_lesson("ibvs-four-points").with_overrides({"control.max_iterations": 600, **overrides})
    batch, singles = run_both(scenario, random_start_vectors(16, seed=3))
    assert_same_runs(batch, singles)


def test_exact_mode_is_the_single_run_bit_for_bit_even_where_rounding_is_amplified():
    # a wrong constant depth from random starts: runs that tumble, where a 1e-16 difference in one solve
    # changes the stop reason; with exact=True every solve is the single run's own LAPACK call
    scenario = load_lesson("ibvs-four-points").with_overrides({"control.depth": "constant", "control.depth_value": 0.3,
                                                               "control.max_iterations": 300})
    batch, singles = run_both(scenario, random_start_vectors(24, seed=11), exact=True)
    assert_same_runs(batch, singles, pose_tolerance=0.0)


def test_mean_at_the_half_turn_is_singular_at_the_first_iteration():
    scenario = load_lesson("rotation-180").with_overrides({"control.interaction": "mean"})
    batch, singles = run_both(scenario, [scenario.start])
    assert batch.stop_reason.tolist() == ["singular"] == [singles[0].stop_reason]
    assert batch.iterations.tolist() == [0]


def test_a_start_with_the_target_behind_the_camera_stops_there_at_iteration_0():
    scenario = load_lesson("ibvs-four-points")
    behind = pose_from_vector([0.0, 0.0, -1.0, 0.0, 0.0, 0.0])
    batch = simulate_batch(scenario, np.stack([scenario.cMo, behind]))
    assert batch.stop_reason.tolist() == ["converged", "behind_camera"]
    assert batch.iterations.tolist() == [419, 0]


@pytest.mark.parametrize("overrides, setting", [
    ({"control.law": "pbvs"}, 'control.law = "pbvs"'),
    ({"features.type": "points_polar"}, 'features.type = "points_polar"'),
    ({"control.interaction": "broyden"}, 'control.interaction = "broyden"'),
    ({"noise.pixel_sigma": 0.5}, "noise.pixel_sigma = 0.5"),
    ({"control.gain": "adaptive"}, 'control.gain = "adaptive"'),
    ({"calibration.fx_scale": 1.1}, "[calibration]"),
    ({"control.max_linear_speed": 0.1}, "control.max_linear_speed"),
])
def test_settings_it_does_not_run_are_refused_by_name(overrides, setting):
    scenario = load_lesson("ibvs-four-points").with_overrides(overrides)
    assert setting in batch_refusal(scenario)
    with pytest.raises(BatchUnsupported) as refused:
        simulate_batch(scenario, scenario.cMo[None])
    assert setting in str(refused.value) and "\n" not in str(refused.value)
    assert batch_refusal(load_lesson("ibvs-four-points")) is None


def test_the_vectorised_least_squares_matches_lapack_and_bounds_the_condition_number():
    rng = np.random.default_rng(0)
    n = 500
    L = np.stack([point_interaction(rng.uniform(-0.4, 0.4, (4, 2)), rng.uniform(0.3, 2.0, 4)) for _ in range(n)])
    e = rng.normal(0.0, 0.1, (n, 8))
    columns = np.concatenate([L, e[:, :, None]], axis=2).transpose(2, 1, 0).copy()
    x, kappa = solve_least_squares_batch(columns)
    for i in range(n):
        expected, cond, _ = least_squares_and_spectrum(L[i], e[i])
        assert np.abs(x[i] - expected).max() <= 1e-12 * np.abs(expected).max()
        assert cond <= kappa[i] <= 6 * cond
    # a rank-deficient matrix is flagged, not solved silently
    L[0][:, 5] = L[0][:, 4]
    singular = np.concatenate([L[:1], e[:1, :, None]], axis=2).transpose(2, 1, 0).copy()
    assert not solve_least_squares_batch(singular)[1][0] < 1e8


def test_the_batched_exponential_map_is_exp_se3_rows_bit_for_bit():
    rng = np.random.default_rng(1)
    twists = np.concatenate([rng.normal(0.0, 0.05, (200, 6)), rng.normal(0.0, 1e-8, (50, 6)), np.zeros((1, 6))])
    batched = exp_se3_batch(twists)
    single = np.array([exp_se3_rows(*t.tolist()) for t in twists])
    assert np.array_equal(batched, single)


@pytest.mark.parametrize("lesson, setting", [
    ("tracking-moving-target", "[target_motion] (a moving target)"),
    ("helical-path-planning", "[planning] (a planned image path)"),
])
def test_what_the_batch_does_not_model_is_refused_not_run_as_a_fixed_target(lesson, setting):
    """The batched loop has no moving target, no planned reference and no depth estimator: a scenario with one
    must run start by start through vsdemo.simulate, or a sweep would report the wrong outcome."""
    from vsdemo.sim.batch import batch_refusal

    refusal = batch_refusal(load_lesson(lesson))
    assert refusal is not None and refusal.startswith(setting)
