"""Epipolar geometry: E and F from a known pose, epipoles and lines, eight-point estimates and the
decomposition of E, each checked against the ground truth and against OpenCV on the same data."""

import cv2
import numpy as np
import pytest

from vsdemo.geometry import inverse, pose, skew
from vsdemo.vision.epipolar import (decompose_essential, epipolar_lines, epipolar_residuals, epipoles,
                                    essential_eight_point, essential_from_pose, fundamental_eight_point,
                                    fundamental_from_essential, hartley_normalisation, homogeneous,
                                    normalise_up_to_scale, pose_from_essential, project_to_essential)

K1 = np.array([[800.0, 0.0, 320.0], [0.0, 780.0, 240.0], [0.0, 0.0, 1.0]])
K2 = np.array([[640.0, 0.0, 330.0], [0.0, 650.0, 250.0], [0.0, 0.0, 1.0]])
SEEDS = range(5)


def to_pixels(K, x):
    return x * (K[0, 0], K[1, 1]) + (K[0, 2], K[1, 2])


def scene(seed, n_points=30):
    """Two cameras about 2 m from a cloud of points, with a generic relative pose."""
    rng = np.random.default_rng(seed)
    c1Mw = pose(rng.uniform(-0.2, 0.2, 3) + (0.0, 0.0, 2.0), rng.uniform(-0.25, 0.25, 3))
    c2Mw = pose(rng.uniform(-0.4, 0.4, 3) + (0.0, 0.0, 2.2), rng.uniform(-0.35, 0.35, 3))
    points_w = rng.uniform(-0.5, 0.5, (n_points, 3))
    x = []
    for cMw in (c1Mw, c2Mw):
        X = points_w @ cMw[:3, :3].T + cMw[:3, 3]
        assert np.all(X[:, 2] > 0.5)
        x.append(X[:, :2] / X[:, 2:])
    return c2Mw @ inverse(c1Mw), x[0], x[1]


@pytest.mark.parametrize("seed", SEEDS)
def test_epipolar_constraint_holds_to_1e_12_on_exact_data(seed):
    c2Mc1, x1, x2 = scene(seed)
    E = essential_from_pose(c2Mc1)
    assert np.abs(epipolar_residuals(E, x1, x2)).max() < 1e-12
    F = fundamental_from_essential(E, K1, K2)
    residuals = epipolar_residuals(F, to_pixels(K1, x1), to_pixels(K2, x2))
    assert np.abs(residuals).max() < 1e-12 * np.linalg.norm(F) * 800.0 ** 2


def test_essential_with_the_notes_labels_satisfies_s1_E_s2():
    # notes: s1~^T E s2~ = 0 with E = S(o^1_{1,2}) R^1_2, i.e. the same function fed with c1Mc2
    c2Mc1, x1, x2 = scene(11)
    c1Mc2 = inverse(c2Mc1)
    E_notes = skew(c1Mc2[:3, 3]) @ c1Mc2[:3, :3]
    assert np.allclose(essential_from_pose(c1Mc2), E_notes)
    assert np.abs(epipolar_residuals(E_notes, x2, x1)).max() < 1e-12


@pytest.mark.parametrize("seed", SEEDS)
def test_essential_has_two_equal_singular_values_and_a_zero(seed):
    c2Mc1, _, _ = scene(seed)
    s = np.linalg.svd(essential_from_pose(c2Mc1), compute_uv=False)
    t = np.linalg.norm(c2Mc1[:3, 3])
    assert np.allclose(s, (t, t, 0.0), atol=1e-12)


@pytest.mark.parametrize("seed", SEEDS)
def test_epipoles_are_the_images_of_the_other_camera_centre(seed):
    c2Mc1, _, _ = scene(seed)
    F = fundamental_from_essential(essential_from_pose(c2Mc1), K1, K2)
    e1, e2 = epipoles(F)
    centre2_in_1 = inverse(c2Mc1)[:3, 3]
    centre1_in_2 = c2Mc1[:3, 3]
    assert np.allclose(e1, K1 @ centre2_in_1 / centre2_in_1[2], rtol=1e-9)
    assert np.allclose(e2, K2 @ centre1_in_2 / centre1_in_2[2], rtol=1e-9)


def test_epipole_at_infinity_for_a_sideways_motion():
    e1, e2 = epipoles(essential_from_pose(pose([0.3, 0.0, 0.0])))
    assert e1[2] == 0.0 and e2[2] == 0.0
    assert np.allclose(np.abs(e1), (1.0, 0.0, 0.0)) and np.allclose(np.abs(e2), (1.0, 0.0, 0.0))


@pytest.mark.parametrize("seed", SEEDS)
def test_epipolar_lines_pass_through_the_matching_points(seed):
    c2Mc1, x1, x2 = scene(seed)
    E = essential_from_pose(c2Mc1)
    F = fundamental_from_essential(E, K1, K2)
    p1, p2 = to_pixels(K1, x1), to_pixels(K2, x2)
    # with a^2 + b^2 = 1, l . p~ is the signed distance of the point to its line
    assert np.abs(np.sum(epipolar_lines(F, p1, from_image=1) * homogeneous(p2), axis=1)).max() < 1e-9
    assert np.abs(np.sum(epipolar_lines(F, p2, from_image=2) * homogeneous(p1), axis=1)).max() < 1e-9
    assert np.abs(np.sum(epipolar_lines(E, x1, from_image=1) * homogeneous(x2), axis=1)).max() < 1e-12
    assert np.abs(np.sum(epipolar_lines(E, x2, from_image=2) * homogeneous(x1), axis=1)).max() < 1e-12
    # and every epipolar line goes through the epipole
    e1, e2 = epipoles(F)
    assert np.abs(epipolar_lines(F, p1) @ e2).max() < 1e-9 * np.linalg.norm(e2)


@pytest.mark.parametrize("which", [1, 2])
def test_epipolar_lines_match_opencv_compute_correspond_epilines(which):
    c2Mc1, x1, x2 = scene(3)
    F = fundamental_from_essential(essential_from_pose(c2Mc1), K1, K2)
    points = to_pixels(K1, x1) if which == 1 else to_pixels(K2, x2)
    ours = epipolar_lines(F, points, from_image=which)
    theirs = cv2.computeCorrespondEpilines(points.reshape(-1, 1, 2), which, F).reshape(-1, 3)
    assert np.allclose(ours, theirs, atol=1e-9)


def test_epipolar_lines_reject_a_third_image():
    with pytest.raises(ValueError):
        epipolar_lines(np.eye(3), [[0.0, 0.0]], from_image=3)


def test_hartley_normalisation_centres_and_scales():
    rng = np.random.default_rng(5)
    points = rng.uniform(0.0, 640.0, (20, 2))
    normalised, T = hartley_normalisation(points)
    assert np.allclose(normalised.mean(axis=0), 0.0, atol=1e-12)
    assert np.isclose(np.linalg.norm(normalised, axis=1).mean(), np.sqrt(2.0))
    assert np.allclose((homogeneous(points) @ T.T)[:, :2], normalised)


@pytest.mark.parametrize("seed", SEEDS)
def test_eight_point_fundamental_matches_truth_and_opencv_fm_8point(seed):
    c2Mc1, x1, x2 = scene(seed)
    p1, p2 = to_pixels(K1, x1), to_pixels(K2, x2)
    F = fundamental_eight_point(p1, p2)
    assert np.linalg.matrix_rank(F, tol=1e-10 * np.linalg.norm(F)) == 2
    truth = fundamental_from_essential(essential_from_pose(c2Mc1), K1, K2)
    assert np.abs(normalise_up_to_scale(F) - normalise_up_to_scale(truth)).max() < 1e-9
    F_cv, _ = cv2.findFundamentalMat(p1, p2, cv2.FM_8POINT)
    assert np.abs(normalise_up_to_scale(F) - normalise_up_to_scale(F_cv)).max() < 1e-6


def test_eight_point_fundamental_with_noise_is_rank_two_and_agrees_with_opencv():
    c2Mc1, x1, x2 = scene(21, n_points=60)
    rng = np.random.default_rng(21)
    p1 = to_pixels(K1, x1) + rng.normal(0.0, 0.5, x1.shape)
    p2 = to_pixels(K2, x2) + rng.normal(0.0, 0.5, x2.shape)
    F = fundamental_eight_point(p1, p2)
    assert np.linalg.svd(F, compute_uv=False)[2] < 1e-12 * np.linalg.norm(F)
    F_cv, _ = cv2.findFundamentalMat(p1, p2, cv2.FM_8POINT)
    # the same least-squares problem, solved by two codes: equal well within the noise effect
    assert np.abs(normalise_up_to_scale(F) - normalise_up_to_scale(F_cv)).max() < 1e-4
    distances = np.abs(np.sum(epipolar_lines(F, p1) * homogeneous(p2), axis=1))
    assert np.median(distances) < 1.5


@pytest.mark.parametrize("seed", SEEDS)
def test_eight_point_essential_matches_truth_and_opencv_find_essential_mat(seed):
    c2Mc1, x1, x2 = scene(seed)
    E = essential_eight_point(x1, x2)
    s = np.linalg.svd(E, compute_uv=False)
    assert np.isclose(s[0], s[1]) and s[2] < 1e-12
    truth = essential_from_pose(c2Mc1)
    assert np.abs(normalise_up_to_scale(E) - normalise_up_to_scale(truth)).max() < 1e-9
    # OpenCV: five-point solver inside RANSAC, here on normalised points (K = I), noise-free
    E_cv, _ = cv2.findEssentialMat(x1, x2, np.eye(3), method=cv2.RANSAC, prob=0.999, threshold=1e-6)
    assert np.abs(normalise_up_to_scale(E) - normalise_up_to_scale(E_cv[:3])).max() < 1e-6


def test_project_to_essential_is_idempotent_on_an_essential_matrix():
    E = essential_from_pose(scene(2)[0])
    assert np.allclose(project_to_essential(E), E, atol=1e-14)


def test_eight_point_estimates_need_eight_points():
    _, x1, x2 = scene(0, n_points=7)
    with pytest.raises(ValueError):
        essential_eight_point(x1, x2)
    with pytest.raises(ValueError):
        fundamental_eight_point(x1, x2)


@pytest.mark.parametrize("seed", SEEDS)
def test_decompose_essential_matches_opencv_decompose_essential_mat(seed):
    c2Mc1, x1, x2 = scene(seed)
    E = essential_eight_point(x1, x2)
    candidates = decompose_essential(E)
    R1, R2, t = cv2.decomposeEssentialMat(E)
    # E has two equal singular values, so U and V are not unique: two SVD codes may swap R1 and R2
    # and the sign of t; the set {R1, R2} x {t, -t} is what E determines
    theirs = [(R, sign * t.ravel()) for R in (R1, R2) for sign in (1.0, -1.0)]
    for R, t_cv in theirs:
        matches = [c for c in candidates
                   if np.allclose(c[:3, :3], R, atol=1e-9) and np.allclose(c[:3, 3], t_cv, atol=1e-9)]
        assert len(matches) == 1
    for c2Mc1_candidate in candidates:
        # each candidate is a proper rigid motion that reproduces E up to scale and sign
        assert np.isclose(np.linalg.det(c2Mc1_candidate[:3, :3]), 1.0)
        assert np.abs(normalise_up_to_scale(essential_from_pose(c2Mc1_candidate))
                      - normalise_up_to_scale(E)).max() < 1e-9


@pytest.mark.parametrize("seed", SEEDS)
def test_cheirality_keeps_the_true_pose_and_matches_opencv_recover_pose(seed):
    c2Mc1, x1, x2 = scene(seed)
    E = essential_eight_point(x1, x2)
    chosen, in_front = pose_from_essential(E, x1, x2)
    assert in_front == len(x1)
    assert np.allclose(chosen[:3, :3], c2Mc1[:3, :3], atol=1e-9)
    assert np.allclose(chosen[:3, 3], c2Mc1[:3, 3] / np.linalg.norm(c2Mc1[:3, 3]), atol=1e-9)
    n_cv, R_cv, t_cv, _ = cv2.recoverPose(E, x1, x2, np.eye(3))
    assert n_cv == in_front
    assert np.allclose(chosen[:3, :3], R_cv, atol=1e-9)
    assert np.allclose(chosen[:3, 3], t_cv.ravel(), atol=1e-9)
