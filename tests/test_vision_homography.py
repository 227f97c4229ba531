"""Planar homography: DLT estimate, Euclidean homography and its decomposition, visibility test and
third-view disambiguation, checked against the ground truth and against OpenCV (findHomography,
decomposeHomographyMat, filterHomographyDecompByVisibleRefpoints and OpenCV's own regression case)."""

import cv2
import numpy as np
import pytest

from vsdemo.geometry import inverse, pose
from vsdemo.vision.homography import (PlanarMotion, apply_homography, decompose_homography,
                                      decompose_homography_in_pixels, disambiguate_with_third_view,
                                      euclidean_homography, homography_design_matrix, homography_dlt,
                                      homography_in_normalised, homography_in_pixels,
                                      normalise_euclidean_homography, plane_in_camera, reference_homography,
                                      visible_solutions)

K = np.array([[800.0, 0.0, 320.0], [0.0, 780.0, 240.0], [0.0, 0.0, 1.0]])
SEEDS = range(6)


def to_pixels(x):
    return x * (K[0, 0], K[1, 1]) + (K[0, 2], K[1, 2])


def view(cMo, points_o):
    X = points_o @ cMo[:3, :3].T + cMo[:3, 3]
    assert np.all(X[:, 2] > 0.3)
    return X[:, :2] / X[:, 2:]


def plane_scene(seed, n_points=12):
    """A planar target (object z = 0) seen from a reference view 1, a view 2 and an auxiliary view a."""
    rng = np.random.default_rng(seed)
    poses = [pose(rng.uniform(-0.2, 0.2, 3) + (0.0, 0.0, z), rng.uniform(-0.45, 0.45, 3)) for z in (1.5, 1.2, 1.8)]
    points_o = np.column_stack([rng.uniform(-0.3, 0.3, (n_points, 2)), np.zeros(n_points)])
    return poses, points_o


def true_motion(cMo_1, cMo_2):
    """(c2Mc1, n1, d1) for the target plane."""
    n1, d1 = plane_in_camera(cMo_1)
    return cMo_2 @ inverse(cMo_1), n1, d1


def matches(solution, R, t, n, atol):
    return (np.allclose(solution.R, R, atol=atol) and np.allclose(solution.t_over_d, np.ravel(t), atol=atol)
            and np.allclose(solution.normal, np.ravel(n), atol=atol))


# --- estimation ---------------------------------------------------------------------------------

@pytest.mark.parametrize("seed", SEEDS)
def test_the_notes_design_matrix_has_rank_eight_and_h_in_its_null_space(seed):
    (cMo_1, cMo_2, _), points_o = plane_scene(seed)
    x1, x2 = view(cMo_1, points_o), view(cMo_2, points_o)
    H = euclidean_homography(*true_motion(cMo_1, cMo_2))
    A = homography_design_matrix(x1, x2)
    assert A.shape == (3 * len(x1), 9)
    assert np.linalg.matrix_rank(A, tol=1e-9) == 8
    assert np.abs(A @ H.ravel(order="F")).max() < 1e-12       # h: the columns of H stacked


@pytest.mark.parametrize("seed", SEEDS)
def test_dlt_recovers_the_homography_and_agrees_with_opencv_find_homography(seed):
    (cMo_1, cMo_2, _), points_o = plane_scene(seed)
    x1, x2 = view(cMo_1, points_o), view(cMo_2, points_o)
    p1, p2 = to_pixels(x1), to_pixels(x2)
    G_true = homography_in_pixels(euclidean_homography(*true_motion(cMo_1, cMo_2)), K)
    G_true = G_true / G_true[2, 2]
    G = homography_dlt(p1, p2)
    assert np.linalg.norm(G - G_true) < 1e-12 * np.linalg.norm(G_true)
    G_cv, _ = cv2.findHomography(p1, p2, 0)
    # findHomography converts the points to float32 and works on them, so it is exact only to
    # single precision (about 1e-7 relative here), not 1e-8: compare at that level, and by reprojection
    assert np.linalg.norm(G - G_cv) < 1e-6 * np.linalg.norm(G)
    assert np.abs(apply_homography(G, p1) - apply_homography(G_cv, p1)).max() < 1e-3   # pixels


def test_dlt_from_exactly_four_points_and_in_normalised_coordinates():
    (cMo_1, cMo_2, _), points_o = plane_scene(1, n_points=4)
    x1, x2 = view(cMo_1, points_o), view(cMo_2, points_o)
    H_true = euclidean_homography(*true_motion(cMo_1, cMo_2))
    H = homography_dlt(x1, x2)
    assert np.allclose(H, H_true / H_true[2, 2], atol=1e-10)
    H_cv, _ = cv2.findHomography(x1, x2, 0)
    assert np.linalg.norm(H - H_cv) < 1e-6 * np.linalg.norm(H)
    with pytest.raises(ValueError):
        homography_dlt(x1[:3], x2[:3])


def test_dlt_with_noise_stays_close_to_opencv():
    (cMo_1, cMo_2, _), points_o = plane_scene(2, n_points=40)
    rng = np.random.default_rng(2)
    p1 = to_pixels(view(cMo_1, points_o)) + rng.normal(0.0, 0.5, (40, 2))
    p2 = to_pixels(view(cMo_2, points_o)) + rng.normal(0.0, 0.5, (40, 2))
    G, (G_cv, _) = homography_dlt(p1, p2), cv2.findHomography(p1, p2, 0)

    def rms(a, b):
        return np.sqrt(np.mean(np.sum((a - b) ** 2, axis=1)))

    # OpenCV refines the algebraic fit by Levenberg-Marquardt on the reprojection error in image 2,
    # so its residual is a little smaller; the two fits differ by less than the noise (0.5 px)
    ours, theirs = rms(apply_homography(G, p1), p2), rms(apply_homography(G_cv, p1), p2)
    assert theirs <= ours * (1.0 + 1e-9) and ours < 1.03 * theirs
    assert rms(apply_homography(G, p1), apply_homography(G_cv, p1)) < 0.5


# --- the Euclidean homography ---------------------------------------------------------------------

@pytest.mark.parametrize("seed", SEEDS)
def test_euclidean_homography_maps_view_1_to_view_2_with_the_depth_ratio(seed):
    (cMo_1, cMo_2, _), points_o = plane_scene(seed)
    H = euclidean_homography(*true_motion(cMo_1, cMo_2))
    X1 = points_o @ cMo_1[:3, :3].T + cMo_1[:3, 3]
    X2 = points_o @ cMo_2[:3, :3].T + cMo_2[:3, 3]
    m1, m2 = X1 / X1[:, 2:], X2 / X2[:, 2:]
    assert np.allclose((X2[:, 2:] / X1[:, 2:]) * m2, m1 @ H.T, atol=1e-12)   # helix paper eq. (6)


@pytest.mark.parametrize("seed", SEEDS)
def test_helix_paper_equation_7_both_forms_and_the_reference_homography(seed):
    (cMo_i, cMo_f, _), _ = plane_scene(seed)
    fMi, n_i, d_i = true_motion(cMo_i, cMo_f)
    iMf = inverse(fMi)
    ts_if = iMf[:3, 3] / d_i
    H_fi = euclidean_homography(fMi, n_i, d_i)
    assert np.allclose(iMf[:3, :3].T @ (np.eye(3) - np.outer(ts_if, n_i)), H_fi, atol=1e-12)
    # eqs. (23), (26): H_d(0) = I and H_d(1) = H_fi
    assert np.allclose(reference_homography(np.eye(3), np.zeros(3), n_i), np.eye(3))
    assert np.allclose(reference_homography(iMf[:3, :3], ts_if, n_i), H_fi, atol=1e-12)


def test_pixel_homography_round_trip_and_determinant_is_the_distance_ratio():
    (cMo_1, cMo_2, _), _ = plane_scene(4)
    c2Mc1, n1, d1 = true_motion(cMo_1, cMo_2)
    H = euclidean_homography(c2Mc1, n1, d1)
    assert np.allclose(homography_in_normalised(homography_in_pixels(H, K), K), H)
    _, d2 = plane_in_camera(cMo_2)
    assert np.isclose(np.linalg.det(H), d2 / d1)                 # notes: d_c / d_d = det(H)
    assert np.allclose(normalise_euclidean_homography(-7.0 * H), H)
    assert np.isclose(np.linalg.svd(H, compute_uv=False)[1], 1.0)


# --- decomposition ------------------------------------------------------------------------------

@pytest.mark.parametrize("seed", SEEDS)
def test_decomposition_gives_four_motions_that_reproduce_h_and_contain_the_truth(seed):
    (cMo_1, cMo_2, _), _ = plane_scene(seed)
    c2Mc1, n1, d1 = true_motion(cMo_1, cMo_2)
    H = euclidean_homography(c2Mc1, n1, d1)
    solutions = decompose_homography(3.7 * H)                    # any scale
    assert len(solutions) == 4
    for solution in solutions:
        assert np.isclose(np.linalg.det(solution.R), 1.0) and np.allclose(solution.R.T @ solution.R, np.eye(3))
        assert np.isclose(np.linalg.norm(solution.normal), 1.0)
        assert np.allclose(solution.homography(), H, atol=1e-12)
    assert sum(matches(s, c2Mc1[:3, :3], c2Mc1[:3, 3] / d1, n1, 1e-9) for s in solutions) == 1


@pytest.mark.parametrize("seed", SEEDS)
def test_decomposition_is_the_same_set_as_opencv_decompose_homography_mat(seed):
    (cMo_1, cMo_2, _), points_o = plane_scene(seed)
    G = homography_dlt(to_pixels(view(cMo_1, points_o)), to_pixels(view(cMo_2, points_o)))
    ours = decompose_homography_in_pixels(G, K)
    count, rotations, translations, normals = cv2.decomposeHomographyMat(G, K)
    assert count == len(ours) == 4
    for solution in ours:
        assert sum(matches(solution, R, t, n, 1e-6) for R, t, n in zip(rotations, translations, normals)) == 1
    for R, t, n in zip(rotations, translations, normals):
        assert sum(matches(solution, R, t, n, 1e-6) for solution in ours) == 1


# OpenCV's regression case, modules/calib3d/test/test_homography_decomp.cpp (CV_HomographyDecompTest)
OPENCV_K = np.array([[640.0, 0.0, 320.0], [0.0, 640.0, 240.0], [0.0, 0.0, 1.0]])
OPENCV_H = np.array([[2.649157564634028, 4.583875997496426, 70.694447785121326],
                     [-1.072756858861583, 3.533262150437228, 1513.656999614321649],
                     [0.001303887589576, 0.003042206876298, 1.000000000000000]])
OPENCV_R = np.array([[0.43307983549125, 0.545749113549648, -0.717356090899523],
                     [-0.85630229674426, 0.497582023798831, -0.138414255706431],
                     [0.281404038139784, 0.67421809131173, 0.682818960388909]])
OPENCV_T = np.array([1.826751712278038, 1.264718492450820, 0.195080809998819])
OPENCV_N = np.array([0.244875830334816, 0.480857890778889, 0.841909446789566])


def test_opencv_regression_case_is_among_our_solutions():
    solutions = decompose_homography_in_pixels(OPENCV_H, OPENCV_K)
    assert len(solutions) == 4
    # OpenCV's own test accepts 1e-3 (infinity norm); we reproduce its expected motion to 1e-9
    assert sum(matches(s, OPENCV_R, OPENCV_T, OPENCV_N, 1e-9) for s in solutions) == 1


def test_opencv_issue_4978_every_rotation_is_proper():
    # the second case of that test file: det H < 0 as given, K = I; every R must have det +1
    H = np.array([[-0.102896, 0.270191, -0.0031153], [0.0406387, 1.19569, -0.0120456], [0.445351, 0.0410889, 1.0]])
    solutions = decompose_homography(H)
    assert len(solutions) == 4
    assert all(abs(np.linalg.det(s.R) - 1.0) < 1e-9 for s in solutions)
    _, rotations, translations, normals = cv2.decomposeHomographyMat(H, np.eye(3))
    for solution in solutions:
        assert any(matches(solution, R, t, n, 1e-6) for R, t, n in zip(rotations, translations, normals))


def test_a_pure_rotation_has_one_solution_without_plane():
    R = pose(thetau=[0.1, -0.2, 0.3])[:3, :3]
    (solution,) = decompose_homography(2.0 * R)
    assert np.allclose(solution.R, R) and not solution.t_over_d.any() and not solution.normal.any()
    count, rotations, _, _ = cv2.decomposeHomographyMat(R, np.eye(3))
    assert count == 1 and np.allclose(rotations[0], R)


# --- visibility and the third view --------------------------------------------------------------

@pytest.mark.parametrize("seed", SEEDS)
def test_visibility_keeps_at_most_two_with_the_truth_as_opencv_filter_does(seed):
    (cMo_1, cMo_2, _), points_o = plane_scene(seed)
    x1, x2 = view(cMo_1, points_o), view(cMo_2, points_o)
    c2Mc1, n1, d1 = true_motion(cMo_1, cMo_2)
    solutions = decompose_homography(homography_dlt(x1, x2))
    visible = visible_solutions(solutions, x1, x2)
    assert 1 <= len(visible) <= 2
    assert sum(matches(s, c2Mc1[:3, :3], c2Mc1[:3, 3] / d1, n1, 1e-9) for s in visible) == 1
    _, rotations, translations, normals = cv2.decomposeHomographyMat(homography_dlt(x1, x2), np.eye(3))
    kept = cv2.filterHomographyDecompByVisibleRefpoints(rotations, normals, x1.reshape(-1, 1, 2).astype(np.float32),
                                                        x2.reshape(-1, 1, 2).astype(np.float32))
    kept_cv = [(rotations[i], translations[i], normals[i]) for i in np.ravel(kept)]
    assert len(kept_cv) == len(visible)
    for solution in visible:
        assert sum(matches(solution, R, t, n, 1e-6) for R, t, n in kept_cv) == 1


def test_a_third_view_keeps_the_normal_both_homographies_agree_on():
    # helix paper, section 2.2 step 4: decompose H_fi and H_ai (same reference view i), keep the
    # visible candidate of H_fi whose normal n_i one of H_ai's visible candidates confirms
    needed = 0
    for seed in range(20):
        (cMo_i, cMo_f, cMo_a), points_o = plane_scene(seed, n_points=4)
        x_i, x_f, x_a = (view(cMo, points_o) for cMo in (cMo_i, cMo_f, cMo_a))
        fMi, n_i, d_i = true_motion(cMo_i, cMo_f)
        candidates_f = visible_solutions(decompose_homography(homography_dlt(x_i, x_f)), x_i)
        candidates_a = visible_solutions(decompose_homography(homography_dlt(x_i, x_a)), x_i)
        chosen, angle = disambiguate_with_third_view(candidates_f, candidates_a)
        assert angle < 1e-6
        assert matches(chosen, fMi[:3, :3], fMi[:3, 3] / d_i, n_i, 1e-9)
        assert np.allclose(chosen.pose(d_i), fMi, atol=1e-9)
        others = [s for s in candidates_f if s is not chosen]
        if others:                                                # visibility left two: the third view decided
            needed += 1
            (other,) = others
            assert min(np.arccos(np.clip(other.normal @ s.normal, -1.0, 1.0)) for s in candidates_a) > 1e-3
    assert needed >= 10                                           # the usual case, not a corner


def test_disambiguation_needs_candidates():
    with pytest.raises(ValueError):
        disambiguate_with_third_view([], [PlanarMotion(np.eye(3), np.zeros(3), np.array([0.0, 0.0, 1.0]))])
