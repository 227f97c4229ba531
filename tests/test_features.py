"""Every analytic interaction matrix against a central finite difference of its own feature.

For a camera twist v held for a short time h, the object pose in the camera
frame becomes ``exp(-v h) @ cMo`` (DESIGN.md). The derivative of the feature
along twist direction j is estimated as (s(+h e_j) - s(-h e_j)) / 2h and must
match column j of L(s, params) at 50 random poses, relative tolerance 1e-5.
"""

import numpy as np
import pytest

from vsdemo.camera import PinholeCamera
from vsdemo.features import (ImagePoints, LogDepth, OriginPoint, PixelPoints, Points3D, Task, ThetaU, Translation,
                             observe)
from vsdemo.geometry import exp_se3, pose, rotation_from_thetau, thetau_from_rotation
from vsdemo.targets import square

CAMERA = PinholeCamera()
TARGET = np.array([[-0.1, -0.1, 0.0], [0.1, -0.1, 0.0], [0.1, 0.1, 0.0], [-0.1, 0.1, 0.05], [0.02, 0.03, -0.04]])
STEP = 1e-6
RELATIVE_TOLERANCE = 1e-5


def random_poses(n, seed, max_angle=2.5):
    """Poses with the whole target in front of the camera (0.4 to 2 m away), rotations up to ``max_angle`` rad."""
    rng = np.random.default_rng(seed)
    poses = []
    while len(poses) < n:
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        cMo = pose(rng.uniform([-0.3, -0.3, 0.4], [0.3, 0.3, 2.0]), axis * rng.uniform(0, max_angle))
        # keep the target facing-ish the camera so that all points are in front
        cMo[:3, :3] = rotation_from_thetau(axis * rng.uniform(0, 0.8)) if rng.random() < 0.5 else cMo[:3, :3]
        points_c = TARGET @ cMo[:3, :3].T + cMo[:3, 3]
        if points_c[:, 2].min() > 0.2:
            poses.append(cMo)
    return poses


def goal_pose(seed):
    rng = np.random.default_rng(seed + 1000)
    return pose(rng.uniform([-0.1, -0.1, 0.6], [0.1, 0.1, 1.0]), rng.normal(size=3) * 0.5)


def finite_difference(feature, cMo, cdMo, camera=CAMERA):
    columns = []
    for j in range(6):
        twist = np.zeros(6)
        twist[j] = STEP
        plus = feature.value(observe(exp_se3(-twist) @ cMo, cdMo, TARGET, camera))
        minus = feature.value(observe(exp_se3(twist) @ cMo, cdMo, TARGET, camera))
        columns.append((plus - minus) / (2 * STEP))
    return np.column_stack(columns)


def analytic(feature, cMo, cdMo, camera=CAMERA):
    obs = observe(cMo, cdMo, TARGET, camera)
    return feature.interaction(feature.value(obs), feature.params(obs))


def assert_matches_finite_differences(feature, seed, max_angle=2.5):
    for i, cMo in enumerate(random_poses(50, seed, max_angle)):
        cdMo = goal_pose(seed + i)
        L = analytic(feature, cMo, cdMo)
        L_fd = finite_difference(feature, cMo, cdMo)
        scale = max(1.0, np.abs(L).max())
        error = np.abs(L - L_fd).max() / scale
        assert error < RELATIVE_TOLERANCE, f"pose {i}: relative error {error:.2e}\nL =\n{L}\nfinite differences =\n{L_fd}"


def test_image_point_interaction_matches_finite_differences():
    assert_matches_finite_differences(ImagePoints(len(TARGET)), seed=1)


def test_pixel_point_interaction_matches_finite_differences():
    camera = PinholeCamera(fx=650.0, fy=820.0, cx=300.0, cy=250.0)
    feature = PixelPoints(len(TARGET), camera)
    for i, cMo in enumerate(random_poses(50, 2)):
        L = analytic(feature, cMo, cMo, camera)
        L_fd = finite_difference(feature, cMo, cMo, camera)
        assert np.abs(L - L_fd).max() / np.abs(L).max() < RELATIVE_TOLERANCE


def test_pixel_interaction_is_the_focal_scaling_of_the_normalised_one():
    camera = PinholeCamera(fx=650.0, fy=820.0, cx=300.0, cy=250.0)
    cMo = random_poses(1, 3)[0]
    L_px = analytic(PixelPoints(len(TARGET), camera), cMo, cMo, camera)
    L_xy = analytic(ImagePoints(len(TARGET)), cMo, cMo, camera)
    assert np.allclose(L_px, np.repeat([[650.0], [820.0]], len(TARGET), axis=1).T.reshape(-1, 1) * L_xy)


def test_origin_point_interaction_matches_finite_differences():
    assert_matches_finite_differences(OriginPoint(), seed=4)


def test_points_3d_interaction_matches_finite_differences():
    assert_matches_finite_differences(Points3D(len(TARGET)), seed=5)


def test_log_depth_interaction_matches_finite_differences():
    assert_matches_finite_differences(LogDepth(), seed=6)


@pytest.mark.parametrize("rotation", ["cdRc", "cRcd"])
def test_thetau_interaction_matches_finite_differences(rotation):
    # up to 2.5 rad between current and goal orientation; theta-u is not differentiable at pi
    assert_matches_finite_differences(ThetaU(rotation), seed=7)


@pytest.mark.parametrize("which", ["cdtc", "cto"])
def test_translation_interaction_matches_finite_differences(which):
    assert_matches_finite_differences(Translation(which), seed=8)


def test_stacked_task_interaction_is_the_stack_of_its_features():
    task = Task([OriginPoint(), LogDepth(), ThetaU("cdRc")])  # the 2.5D task
    for i, cMo in enumerate(random_poses(10, 9)):
        cdMo = goal_pose(i)
        obs = observe(cMo, cdMo, TARGET, CAMERA)
        L = task.interaction(task.value(obs), task.params(obs))
        assert L.shape == (6, 6)
        assert np.allclose(L[3:, :3], 0.0)  # 2.5D: L is block upper-triangular
        L_fd = finite_difference(task, cMo, cdMo)
        assert np.abs(L - L_fd).max() / np.abs(L).max() < RELATIVE_TOLERANCE


def test_thetau_matrices_leave_thetau_invariant_as_the_course_says():
    # course 001: L_w theta-u = L_w^-1 theta-u = +/- theta-u
    for w in np.random.default_rng(10).normal(size=(20, 3)):
        w = w / np.linalg.norm(w) * 2.0
        for rotation, sign in (("cdRc", 1.0), ("cRcd", -1.0)):
            Lw = ThetaU(rotation).interaction(w, np.empty(0))[:, 3:]
            assert np.allclose(Lw @ w, sign * w)
            assert np.allclose(np.linalg.solve(Lw, w), sign * w)


def test_point_matrix_at_the_principal_point_is_the_course_example():
    obs = observe(pose([0.0, 0.0, 2.0]), pose([0.0, 0.0, 2.0]), np.zeros((1, 3)), CAMERA)
    L = ImagePoints(1).interaction(ImagePoints(1).value(obs), np.array([2.0]))
    assert np.allclose(L, [[-0.5, 0, 0, 0, -1, 0], [0, -0.5, 0, 1, 0, 0]])


def test_desired_features_of_the_square_at_the_vispf_goal():
    target = square(0.2)
    obs = observe(pose([0.0, 0.0, 0.75]), pose([0.0, 0.0, 0.75]), target.points, CAMERA)
    assert np.allclose(ImagePoints(4).value(obs), np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]).reshape(-1) * 0.1 / 0.75)


def test_thetau_value_is_the_rotation_left_to_do():
    cdMo = pose([0, 0, 1.0])
    cMo = pose([0, 0, 1.0], [0.0, 0.0, 0.3])
    s = ThetaU("cdRc").value(observe(cMo, cdMo, TARGET, CAMERA))
    assert np.allclose(rotation_from_thetau(s), cdMo[:3, :3] @ cMo[:3, :3].T)
    assert np.allclose(thetau_from_rotation(rotation_from_thetau(s)), [0, 0, -0.3])
