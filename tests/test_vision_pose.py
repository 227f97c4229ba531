"""The notes' pose estimation (homography PnP, DLT, iterative) against OpenCV's solvePnP on the same data.

Data: a 640x480 camera (fx = fy = 800); poses 0.6 to 1.2 m away, the object
rotated freely about the optical axis and tilted up to 40 degrees. OpenCV gets
the pixels and K, our functions the same pixels divided by K (normalised).

What is compared (every hand-written vision algorithm is checked against OpenCV on the same data):

- noise-free: every method equals ``cv2.solvePnP`` (IPPE and ITERATIVE for
  coplanar points, ITERATIVE for non-coplanar ones) within 1e-6 (rotation angle
  in rad, translation in m);
- 200 seeded trials at 0.5 px Gaussian pixel noise, mean rotation error (rad)
  and mean translation error (m) to the true pose:
  * iterative (Gauss-Newton / VVS started from our homography or DLT) vs
    ITERATIVE (OpenCV's Levenberg-Marquardt on the same cost) and vs IPPE: within 10% or better;
  * the analytic homography PnP vs EPnP, OpenCV's other closed-form solver: within 10% or better;
  * the analytic homography PnP vs IPPE: IPPE is better (it is not a plain
    algebraic fit); the gap is measured and bounded, not hidden;
  * the DLT on 8 points vs ITERATIVE: the DLT is a poor estimate with few points
    and is meant as the starting point of the iterative refinement; bounded.
"""

import cv2
import numpy as np
import pytest

from vsdemo.camera import PinholeCamera, project_points
from vsdemo.features.points import point_interaction
from vsdemo.geometry import exp_se3, rotation_from_thetau
from vsdemo.vision.pose import (POSE_METHODS, closest_rotation, estimate_homography, estimate_pose, pose_dlt,
                                pose_error, pose_from_homography, pose_from_planar_homography, pose_iterative,
                                pose_matrix, project_normalised, reprojection_residuals, rms_reprojection_error)

CAMERA = PinholeCamera()
SQUARE = np.array([[-0.1, -0.1, 0.0], [0.1, -0.1, 0.0], [0.1, 0.1, 0.0], [-0.1, 0.1, 0.0]])
GRID = np.array([[x, y, 0.0] for x in (-0.1, 0.0, 0.1) for y in (-0.1, 0.0, 0.1)])
CLOUD = np.random.default_rng(3).uniform(-0.1, 0.1, size=(8, 3))
NOISE_PX = 0.5
TRIALS = 200


def random_poses(n, rng, max_tilt_deg=40.0):
    poses = []
    for _ in range(n):
        tilt = rng.normal(size=2)
        tilt *= rng.uniform(0.0, np.radians(max_tilt_deg)) / np.linalg.norm(tilt)
        R = rotation_from_thetau([0.0, 0.0, rng.uniform(-np.pi, np.pi)]) @ rotation_from_thetau([*tilt, 0.0])
        poses.append(pose_matrix(R, rng.uniform([-0.1, -0.1, 0.6], [0.1, 0.1, 1.2])))
    return poses


def observe(cMo, points, rng=None, sigma=0.0):
    """(pixels, normalised) of the points seen from cMo, with Gaussian pixel noise."""
    uv, in_front = project_points(CAMERA, cMo, points)
    assert in_front.all()
    if rng is not None and sigma > 0.0:
        uv = uv + rng.normal(scale=sigma, size=uv.shape)
    return uv, CAMERA.pixel_to_normalized(uv)


def opencv(points, uv, flag):
    ok, rvec, tvec = cv2.solvePnP(points, uv, CAMERA.K, None, flags=flag)
    assert ok
    return pose_matrix(cv2.Rodrigues(rvec)[0], tvec.ravel())


def assert_same_pose(a, b, tolerance=1e-6):
    rotation, translation = pose_error(a, b)
    assert rotation < tolerance and translation < tolerance, (rotation, translation)


# --------------------------------------------------------------------------- building blocks

def test_closest_rotation_returns_a_proper_rotation_nearest_to_q():
    rng = np.random.default_rng(0)
    for _ in range(20):
        R = rotation_from_thetau(rng.normal(size=3))
        assert np.allclose(closest_rotation(R), R, atol=1e-12)
        Q = R + 0.05 * rng.normal(size=(3, 3))
        R_hat = closest_rotation(Q)
        assert np.allclose(R_hat.T @ R_hat, np.eye(3), atol=1e-12) and np.isclose(np.linalg.det(R_hat), 1.0)
        # no rotation near R_hat is closer to Q in the Frobenius norm
        for _ in range(10):
            other = rotation_from_thetau(0.01 * rng.normal(size=3)) @ R_hat
            assert np.linalg.norm(other - Q) >= np.linalg.norm(R_hat - Q) - 1e-12
    # a reflection is turned into a rotation (sigma = det(U V^T) = -1)
    assert np.isclose(np.linalg.det(closest_rotation(np.diag([1.0, 1.0, -1.0]))), 1.0)


def test_homography_matches_opencv_find_homography_noise_free():
    rng = np.random.default_rng(1)
    for cMo in random_poses(20, rng):
        for points in (SQUARE, GRID):
            uv, xy = observe(cMo, points)
            for image in (uv, xy):
                ours = estimate_homography(points[:, :2], image)
                ours = ours / ours[2, 2]
                theirs, _ = cv2.findHomography(points[:, :2], image, 0)
                truth = np.column_stack([cMo[:3, 0], cMo[:3, 1], cMo[:3, 3]])
                truth = (CAMERA.K @ truth if image is uv else truth)
                truth = truth / truth[2, 2]
                # OpenCV's findHomography stops at about 2e-7 relative; ours is exact to rounding
                assert np.linalg.norm(ours - theirs) < 1e-6 * np.linalg.norm(theirs)
                assert np.linalg.norm(ours - truth) < 1e-12 * np.linalg.norm(truth)


def test_homography_of_normalised_points_is_r1_r2_t_up_to_scale():
    cMo = random_poses(1, np.random.default_rng(2))[0]
    _, xy = observe(cMo, GRID)
    H = estimate_homography(GRID[:, :2], xy)
    expected = np.column_stack([cMo[:3, 0], cMo[:3, 1], cMo[:3, 3]])
    assert np.allclose(H / np.linalg.norm(H), expected / np.linalg.norm(expected), atol=1e-10)


def test_homography_sign_puts_the_object_in_front():
    rng = np.random.default_rng(4)
    for cMo in random_poses(20, rng, max_tilt_deg=70.0):
        _, xy = observe(cMo, GRID)
        H = estimate_homography(GRID[:, :2], xy)
        for sign in (1.0, -1.0):
            estimate = pose_from_homography(sign * H, GRID[:, :2])
            _, Z = project_normalised(estimate, GRID)
            assert (Z > 0).all()
            assert_same_pose(estimate, cMo, 1e-8)


def test_reprojection_residuals_match_opencv_project_points():
    rng = np.random.default_rng(5)
    cMo = random_poses(1, rng)[0]
    uv = rng.uniform(0, 640, size=(len(CLOUD), 2))
    projected = cv2.projectPoints(CLOUD, cv2.Rodrigues(cMo[:3, :3])[0], cMo[:3, 3], CAMERA.K, None)[0].reshape(-1, 2)
    assert np.allclose(reprojection_residuals(CAMERA, cMo, CLOUD, uv), projected - uv, atol=1e-9)
    expected_rms = np.sqrt(np.mean(np.sum((projected - uv) ** 2, axis=1)))
    assert np.isclose(rms_reprojection_error(CAMERA, cMo, CLOUD, uv), expected_rms)


# --------------------------------------------------------------------------- noise-free: equal to OpenCV

@pytest.mark.parametrize("points", [SQUARE, GRID], ids=["square", "grid"])
def test_homography_pnp_matches_opencv_noise_free(points):
    rng = np.random.default_rng(10)
    for cMo in random_poses(30, rng):
        uv, xy = observe(cMo, points)
        ours = pose_from_planar_homography(points[:, :2], xy)
        assert_same_pose(ours, opencv(points, uv, cv2.SOLVEPNP_IPPE))
        assert_same_pose(ours, opencv(points, uv, cv2.SOLVEPNP_ITERATIVE))
        assert_same_pose(ours, cMo, 1e-8)


def test_dlt_matches_opencv_noise_free():
    rng = np.random.default_rng(11)
    for cMo in random_poses(30, rng, max_tilt_deg=80.0):
        uv, xy = observe(cMo, CLOUD)
        ours = pose_dlt(CLOUD, xy)
        assert_same_pose(ours, opencv(CLOUD, uv, cv2.SOLVEPNP_ITERATIVE))
        assert_same_pose(ours, cMo, 1e-8)


@pytest.mark.parametrize("points", [SQUARE, CLOUD], ids=["square", "cloud"])
def test_iterative_converges_from_a_wrong_start_to_opencv_noise_free(points):
    rng = np.random.default_rng(12)
    for cMo in random_poses(20, rng):
        uv, xy = observe(cMo, points)
        start = exp_se3(np.r_[rng.normal(scale=0.05, size=3), rng.normal(scale=0.15, size=3)]) @ cMo
        ours, history = pose_iterative(points, xy, start)
        assert_same_pose(ours, opencv(points, uv, cv2.SOLVEPNP_ITERATIVE))
        assert history[-1] < 1e-12 < history[0]


def test_iterative_reaches_the_minimum_opencv_approaches_on_noisy_data():
    """Gauss-Newton (VVS) and OpenCV's Levenberg-Marquardt minimise the same reprojection error.

    OpenCV's ITERATIVE stops early (poses up to ~1e-4 rad away on this set, always
    at a higher cost); ours ends where the gradient ``L^T e`` vanishes, at a cost
    never above OpenCV's.
    """
    rng = np.random.default_rng(13)
    for cMo in random_poses(20, rng):
        uv, xy = observe(cMo, GRID, rng, NOISE_PX)
        ours, history = pose_iterative(GRID, xy, pose_from_planar_homography(GRID, xy))
        theirs = opencv(GRID, uv, cv2.SOLVEPNP_ITERATIVE)
        assert rms_reprojection_error(CAMERA, ours, GRID, uv) <= rms_reprojection_error(CAMERA, theirs, GRID, uv) + 1e-12
        rotation, translation = pose_error(ours, theirs)
        assert rotation < 1e-3 and translation < 1e-4
        projected, Z = project_normalised(ours, GRID)
        gradient = point_interaction(projected, Z).T @ (projected - xy).reshape(-1)
        assert np.linalg.norm(gradient) < 1e-12
        assert np.all(np.diff(history) <= 1e-15)


def test_estimate_pose_runs_every_method_and_rejects_unknown_ones():
    cMo = random_poses(1, np.random.default_rng(14))[0]
    for points in (GRID, CLOUD):
        _, xy = observe(cMo, points)
        planar = points is GRID
        for method in POSE_METHODS:
            if method in (("dlt",) if planar else ("homography", "opencv_ippe")) or method == "two_points":
                continue  # the notes' two-point estimator needs a parallel plane and a start: tested below
            assert_same_pose(estimate_pose(points, xy, method), cMo)
    with pytest.raises(ValueError, match="allowed: homography"):
        estimate_pose(GRID, xy, "magic")


def test_two_point_estimator_converges_in_the_notes_time_and_its_jacobian_is_the_derivative():
    """Notes 000: x_co from P1 and P2 with K_s = 160 I and a 1 ms step "converges in 0.03 s"."""
    from vsdemo.vision.pose import two_point_features, two_point_parameters, two_point_pose, pose_two_points

    p = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]])
    x = np.array([0.03, -0.02, 0.55, 0.4])
    s, J = two_point_features(x, p[0], p[1])
    h = 1e-7
    numeric = np.column_stack([(two_point_features(x + h * np.eye(4)[i], p[0], p[1])[0] - s) / h
                               for i in range(4)])
    np.testing.assert_allclose(J, numeric, atol=1e-5)
    truth = two_point_pose([-0.1, 0.1, 0.6, -np.pi / 3])
    xy = (p @ truth[:3, :3].T + truth[:3, 3])[:, :2] / 0.6
    start = two_point_pose([0.0, 0.0, 0.5, 0.0])   # the notes' x_co(0)
    errors = [np.abs(two_point_parameters(pose_two_points(p, xy, start, duration=d))
                     - [-0.1, 0.1, 0.6, -np.pi / 3]).max() for d in (0.01, 0.03)]
    initial = np.abs(two_point_parameters(start) - [-0.1, 0.1, 0.6, -np.pi / 3]).max()
    assert errors[0] > 0.1 * initial            # not there after 10 ms
    assert errors[1] < 0.01 * initial           # there (to 1 %) after 30 ms: exp(-160 * 0.03) = 0.8 %


# --------------------------------------------------------------------------- noisy trials: as good as OpenCV

def noisy_trial_errors(points, methods, seed):
    """Mean (rotation rad, translation m) error of each method over TRIALS seeded noisy trials."""
    rng = np.random.default_rng(seed)
    errors = {name: [] for name in methods}
    for cMo in random_poses(TRIALS, rng):
        uv, xy = observe(cMo, points, rng, NOISE_PX)
        for name, method in methods.items():
            errors[name].append(pose_error(method(uv, xy), cMo))
    return {name: np.mean(e, axis=0) for name, e in errors.items()}


def assert_as_good(ours, theirs, factor=1.10):
    assert ours[0] <= factor * theirs[0], f"rotation: ours {ours[0]:.3e} rad vs {theirs[0]:.3e} rad"
    assert ours[1] <= factor * theirs[1], f"translation: ours {ours[1]:.3e} m vs {theirs[1]:.3e} m"


def test_coplanar_pnp_over_noisy_trials_is_as_good_as_opencv():
    points = SQUARE
    results = noisy_trial_errors(points, {
        "homography": lambda uv, xy: pose_from_planar_homography(points, xy),
        "iterative": lambda uv, xy: pose_iterative(points, xy, pose_from_planar_homography(points, xy))[0],
        "ITERATIVE": lambda uv, xy: opencv(points, uv, cv2.SOLVEPNP_ITERATIVE),
        "IPPE": lambda uv, xy: opencv(points, uv, cv2.SOLVEPNP_IPPE),
        "EPNP": lambda uv, xy: opencv(points, uv, cv2.SOLVEPNP_EPNP),
    }, seed=20)
    assert_as_good(results["iterative"], results["ITERATIVE"])
    assert_as_good(results["iterative"], results["IPPE"])
    assert_as_good(results["homography"], results["EPNP"])
    # the notes' analytic solution is an algebraic fit: IPPE beats it (measured 1.4x in rotation, 1.9x in
    # translation on this set); the refinement closes the gap (above)
    assert_as_good(results["homography"], results["IPPE"], factor=3.0)


def test_non_coplanar_pnp_over_noisy_trials_is_as_good_as_opencv():
    points = CLOUD
    results = noisy_trial_errors(points, {
        "dlt": lambda uv, xy: pose_dlt(points, xy),
        "iterative": lambda uv, xy: pose_iterative(points, xy, pose_dlt(points, xy))[0],
        "ITERATIVE": lambda uv, xy: opencv(points, uv, cv2.SOLVEPNP_ITERATIVE),
    }, seed=21)
    assert_as_good(results["iterative"], results["ITERATIVE"])
    # the DLT alone, 8 points in a 20 cm cube at ~1 m: a starting point, 12-13x worse than ITERATIVE
    assert_as_good(results["dlt"], results["ITERATIVE"], factor=20.0)
