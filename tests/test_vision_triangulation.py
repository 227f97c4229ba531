"""Triangulation (the notes' four equations, the parallel-rig closed form) and absolute orientation,
checked against the ground truth, cv2.triangulatePoints and scipy's Rotation.align_vectors."""

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from vsdemo.geometry import inverse, pose
from vsdemo.vision.triangulation import (absolute_orientation, triangulate, triangulate_in_world,
                                         triangulate_parallel_rig, triangulation_system)

SEEDS = range(5)


def project(cMw, points_w):
    X = points_w @ cMw[:3, :3].T + cMw[:3, 3]
    assert np.all(X[:, 2] > 0.3)
    return X[:, :2] / X[:, 2:]


def scene(seed, n_points=25):
    """Two cameras with known poses about 2 m from a cloud of points; (wMc1, wMc2, points_w, x1, x2)."""
    rng = np.random.default_rng(seed)
    c1Mw = pose(rng.uniform(-0.2, 0.2, 3) + (0.0, 0.0, 2.0), rng.uniform(-0.25, 0.25, 3))
    c2Mw = pose(rng.uniform(-0.5, 0.5, 3) + (0.0, 0.0, 2.2), rng.uniform(-0.35, 0.35, 3))
    points_w = rng.uniform(-0.5, 0.5, (n_points, 3))
    return inverse(c1Mw), inverse(c2Mw), points_w, project(c1Mw, points_w), project(c2Mw, points_w)


def opencv_triangulation(x1, x2, c1Mc2):
    """cv2.triangulatePoints with P1 = [I | 0] and P2 = [c2Rc1 | c2tc1] on normalised points."""
    X = cv2.triangulatePoints(np.eye(3, 4), inverse(c1Mc2)[:3], x1.T, x2.T)
    return (X[:3] / X[3]).T


@pytest.mark.parametrize("seed", SEEDS)
def test_the_four_equations_hold_exactly_for_the_true_point(seed):
    wMc1, wMc2, points_w, x1, x2 = scene(seed)
    c1Mc2 = inverse(wMc1) @ wMc2
    A, b = triangulation_system(x1, x2, c1Mc2)
    p1 = points_w @ inverse(wMc1)[:3, :3].T + inverse(wMc1)[:3, 3]
    assert A.shape == (len(x1), 4, 3) and b.shape == (len(x1), 4)
    assert np.abs(np.einsum("nij,nj->ni", A, p1) - b).max() < 1e-12
    assert all(np.linalg.matrix_rank(np.column_stack([Ai, bi]), tol=1e-9) == 3 for Ai, bi in zip(A, b))


@pytest.mark.parametrize("seed", SEEDS)
def test_triangulation_recovers_the_points_and_matches_opencv_noise_free(seed):
    wMc1, wMc2, points_w, x1, x2 = scene(seed)
    c1Mc2 = inverse(wMc1) @ wMc2
    p1 = points_w @ inverse(wMc1)[:3, :3].T + inverse(wMc1)[:3, 3]
    ours = triangulate(x1, x2, c1Mc2)
    assert np.abs(ours - p1).max() < 1e-12 * np.abs(p1).max()
    theirs = opencv_triangulation(x1, x2, c1Mc2)
    assert np.all(np.linalg.norm(ours - theirs, axis=1) < 1e-9 * np.linalg.norm(theirs, axis=1))


def test_triangulation_in_the_world_frame():
    wMc1, wMc2, points_w, x1, x2 = scene(7)
    assert np.allclose(triangulate_in_world(x1, x2, wMc1, wMc2), points_w, atol=1e-12)


def test_triangulation_with_noise_is_statistically_equivalent_to_opencv():
    # same noisy data, 200 seeded trials: the notes' inhomogeneous least squares and OpenCV's
    # homogeneous DLT have the same error distribution (the two use the same rows, scaled alike)
    errors_ours, errors_cv, gaps = [], [], []
    for trial in range(200):
        wMc1, wMc2, points_w, x1, x2 = scene(100 + trial, n_points=10)
        rng = np.random.default_rng(trial)
        sigma = 1.0 / 800.0                                       # one pixel at f = 800
        x1n, x2n = x1 + rng.normal(0.0, sigma, x1.shape), x2 + rng.normal(0.0, sigma, x2.shape)
        c1Mc2 = inverse(wMc1) @ wMc2
        truth = points_w @ inverse(wMc1)[:3, :3].T + inverse(wMc1)[:3, 3]
        ours, theirs = triangulate(x1n, x2n, c1Mc2), opencv_triangulation(x1n, x2n, c1Mc2)
        errors_ours.append(np.linalg.norm(ours - truth, axis=1))
        errors_cv.append(np.linalg.norm(theirs - truth, axis=1))
        gaps.append(np.linalg.norm(ours - theirs, axis=1))
    errors_ours, errors_cv, gaps = (np.concatenate(e) for e in (errors_ours, errors_cv, gaps))
    # the error distributions are heavy-tailed (a few nearly degenerate points make decimetre
    # errors, and there either method may win), so compare quantiles, not the RMS
    for q in (50, 75, 90):
        assert np.isclose(np.percentile(errors_ours, q), np.percentile(errors_cv, q), rtol=0.02)
    assert np.median(gaps) < 0.1 * np.median(errors_cv)          # the two estimates differ far less than the noise
    # paired tests: neither is better more often (sign test, |z| < 3), nor better on average
    diff = errors_ours - errors_cv
    n = len(diff)
    assert abs(np.count_nonzero(diff < 0.0) - n / 2) < 3.0 * np.sqrt(n) / 2
    assert abs(diff.mean()) < 3.0 * diff.std() / np.sqrt(n)


@pytest.mark.parametrize("seed", SEEDS)
def test_parallel_rig_closed_form_equals_the_general_solution(seed):
    rng = np.random.default_rng(seed)
    baseline = 0.118
    c1Mc2 = pose([baseline, 0.0, 0.0])                            # R = I, R^T o = (b, 0, 0)
    p1 = rng.uniform(-0.4, 0.4, (20, 3)) + (0.0, 0.0, 1.5)
    x1 = p1[:, :2] / p1[:, 2:]
    x2 = (p1[:, :2] - (baseline, 0.0)) / p1[:, 2:]
    closed = triangulate_parallel_rig(x1, x2, baseline)
    assert np.allclose(closed, p1, atol=1e-12)
    assert np.allclose(closed, triangulate(x1, x2, c1Mc2), atol=1e-12)
    # the notes' p_y = Y1 b / (X1 - X2) = Y2 b / (X1 - X2): both rows see the same y
    assert np.allclose(x1[:, 1], x2[:, 1])


@pytest.mark.parametrize("seed", SEEDS)
def test_absolute_orientation_recovers_the_motion_noise_free(seed):
    rng = np.random.default_rng(seed)
    aMb = pose(rng.uniform(-1.0, 1.0, 3), rng.uniform(-2.0, 2.0, 3))
    points_b = rng.uniform(-1.0, 1.0, (12, 3))
    points_a = points_b @ aMb[:3, :3].T + aMb[:3, 3]
    assert np.abs(absolute_orientation(points_a, points_b) - aMb).max() < 1e-12


def test_absolute_orientation_with_noise_matches_scipy_align_vectors():
    rng = np.random.default_rng(3)
    aMb = pose([0.2, -0.1, 0.5], [0.3, -0.6, 1.2])
    points_b = rng.uniform(-1.0, 1.0, (40, 3))
    points_a = points_b @ aMb[:3, :3].T + aMb[:3, 3] + rng.normal(0.0, 0.02, (40, 3))
    ours = absolute_orientation(points_a, points_b)
    centred_a, centred_b = points_a - points_a.mean(axis=0), points_b - points_b.mean(axis=0)
    rotation, _ = Rotation.align_vectors(centred_a, centred_b)   # argmin_R sum ||a_i - R b_i||^2
    assert np.allclose(ours[:3, :3], rotation.as_matrix(), atol=1e-10)
    assert np.allclose(ours[:3, 3], points_a.mean(axis=0) - ours[:3, :3] @ points_b.mean(axis=0))
    assert np.linalg.norm(ours[:3, 3] - aMb[:3, 3]) < 0.05


def test_absolute_orientation_returns_a_rotation_where_the_plain_svd_gives_a_reflection():
    rng = np.random.default_rng(4)
    points_b = rng.uniform(-1.0, 1.0, (10, 3))
    points_a = points_b * (1.0, 1.0, -1.0)                        # a mirror image: no rotation fits exactly
    K = (points_a - points_a.mean(axis=0)).T @ (points_b - points_b.mean(axis=0))
    U, _, Vt = np.linalg.svd(K)
    assert np.linalg.det(U @ Vt) < 0.0                            # without the sigma fix: a reflection
    R = absolute_orientation(points_a, points_b)[:3, :3]
    assert np.isclose(np.linalg.det(R), 1.0) and np.allclose(R.T @ R, np.eye(3))
    rotation, _ = Rotation.align_vectors(points_a - points_a.mean(axis=0), points_b - points_b.mean(axis=0))
    assert np.allclose(R, rotation.as_matrix(), atol=1e-9)


def test_a_moving_stereo_rig_recovers_its_motion_from_two_triangulations():
    # the notes' setting: a rig measures the same points at t and t'; p_i = o + R p'_i
    rng = np.random.default_rng(9)
    baseline = 0.12
    points_w = rng.uniform(-0.3, 0.3, (15, 3))
    wMc1_t = pose([0.0, 0.0, -1.5])
    motion = pose([0.05, -0.03, 0.1], [0.05, -0.1, 0.08])       # c1(t) M c1(t')
    wMc1_t2 = wMc1_t @ motion
    triangulated = []
    for wMc1 in (wMc1_t, wMc1_t2):
        wMc2 = wMc1 @ pose([baseline, 0.0, 0.0])
        x1, x2 = project(inverse(wMc1), points_w), project(inverse(wMc2), points_w)
        triangulated.append(triangulate_parallel_rig(x1, x2, baseline))
    assert np.abs(absolute_orientation(triangulated[0], triangulated[1]) - motion).max() < 1e-12


def test_absolute_orientation_needs_three_points():
    with pytest.raises(ValueError):
        absolute_orientation(np.zeros((2, 3)), np.zeros((2, 3)))
