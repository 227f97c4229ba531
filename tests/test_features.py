"""Every analytic interaction matrix against a central finite difference of its own feature.

For a camera twist v held for a short time h, the object pose in the camera
frame becomes ``exp(-v h) @ cMo`` (README, "Conventions"). The derivative of the feature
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


def finite_difference(feature, cMo, cdMo, camera=CAMERA, points=TARGET):
    """Central differences of the feature along the six twists; differences taken with its error() (angles wrap)."""
    columns = []
    for j in range(6):
        twist = np.zeros(6)
        twist[j] = STEP
        plus = feature.value(observe(exp_se3(-twist) @ cMo, cdMo, points, camera))
        minus = feature.value(observe(exp_se3(twist) @ cMo, cdMo, points, camera))
        columns.append(feature.error(plus, minus) / (2 * STEP))
    return np.column_stack(columns)


def analytic(feature, cMo, cdMo, camera=CAMERA, points=TARGET):
    obs = observe(cMo, cdMo, points, camera)
    return feature.interaction(feature.value(obs), feature.params(obs))


def assert_matches_finite_differences(feature, seed, points=TARGET, with_goal=True):
    """L against central finite differences at 50 random poses (and random goals for goal-relative features)."""
    for i, cMo in enumerate(random_poses(50, seed)):
        cdMo = goal_pose(seed + i) if with_goal else cMo
        L = analytic(feature, cMo, cdMo, points=points)
        L_fd = finite_difference(feature, cMo, cdMo, points=points)
        error = np.abs(L - L_fd).max() / max(1.0, np.abs(L).max())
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


# --------------------------------------------------------------------------- the other feature families (issue 4)

from vsdemo.features.lines import CylinderLimbs, Lines, line_interaction  # noqa: E402
from vsdemo.features.moments import EllipseMoments, PolygonMoments, polygon_moments  # noqa: E402
from vsdemo.features.points import PolarPoints, SphericalPoints  # noqa: E402
from vsdemo.features.segments import Segments  # noqa: E402

POLYGON = np.array([[-0.1, -0.08, 0.0], [0.12, -0.1, 0.0], [0.09, 0.06, 0.0], [-0.02, 0.11, 0.0], [-0.11, 0.03, 0.0]])


def assert_family_matches_finite_differences(feature, points=TARGET, seed=11):
    assert_matches_finite_differences(feature, seed, points=points, with_goal=False)


def test_polar_point_interaction_matches_finite_differences():
    assert_family_matches_finite_differences(PolarPoints(len(TARGET)))


def test_polar_theta_is_undefined_at_the_principal_point_without_dividing_by_zero():
    obs = observe(pose([0.0, 0.0, 1.0]), pose([0.0, 0.0, 1.0]), np.zeros((1, 3)), CAMERA)
    feature = PolarPoints(1)
    with np.errstate(all="raise"):
        L = feature.interaction(feature.value(obs), feature.params(obs))
    assert np.isfinite(L[0]).all() and np.isnan(L[1, :2]).all()


def test_polar_theta_error_is_wrapped():
    e = PolarPoints(1).error(np.array([1.0, 3.1]), np.array([1.0, -3.1]))
    assert e[1] == pytest.approx(6.2 - 2 * np.pi)


def test_spherical_point_interaction_matches_finite_differences():
    assert_family_matches_finite_differences(SphericalPoints(len(TARGET)))


@pytest.mark.parametrize("normalized", [False, True])
def test_segment_interaction_matches_finite_differences(normalized):
    edges = ((0, 1), (1, 2), (2, 3), (3, 4), (4, 0))
    assert_family_matches_finite_differences(Segments(edges, normalized=normalized))


def test_segment_matrix_is_triangular_for_a_segment_parallel_to_the_image():
    # course 001: with Z1 = Z2 (D = 0) the vz column of xm, ym is the point's and l's is l / Z
    points = np.array([[-0.1, 0.02, 0.0], [0.1, 0.05, 0.0]])
    obs = observe(pose([0.0, 0.0, 1.0]), pose([0.0, 0.0, 1.0]), points, CAMERA)
    f = Segments(((0, 1),))
    s = f.value(obs)
    L = f.interaction(s, f.params(obs))
    assert L[2, 2] == pytest.approx(s[2] / 1.0)
    assert L[3, 2] == pytest.approx(0.0, abs=1e-15)
    assert L[3, 5] == pytest.approx(-1.0)


def test_line_interaction_matches_finite_differences():
    points = np.array([[0.0, 0.0, 0.0], [0.1, 0.05, 0.02], [-0.1, 0.0, 0.1], [0.05, -0.08, 0.0]])
    directions = np.array([[1.0, 0.0, 0.0], [0.3, 1.0, 0.2], [0.0, 0.2, 1.0], [1.0, 1.0, 0.0]])
    assert_family_matches_finite_differences(Lines(points, directions))


def test_line_matrix_does_not_depend_on_the_plane_chosen_through_the_line():
    rho, theta = np.array([0.3]), np.array([0.7])
    base = np.array([0.2, -0.4, 1.1])
    through_line = np.array([np.cos(0.7), np.sin(0.7), -0.3])  # (A1, B1, C1): vanishes on the line
    L1 = line_interaction(rho, theta, *base[:, None])
    L2 = line_interaction(rho, theta, *(base + 2.5 * through_line)[:, None])
    assert np.allclose(L1, L2)


def test_a_half_turn_about_the_optical_axis_changes_line_theta_only():
    square_edges = Lines(np.array([[0.1, -0.1, 0.0]]), np.array([[0.0, 1.0, 0.0]]))
    cMo = pose([0.0, 0.0, 1.0])
    turned = pose([0.0, 0.0, 1.0], [0.0, 0.0, np.pi])
    s = square_edges.value(observe(cMo, cMo, TARGET, CAMERA))
    s_turned = square_edges.value(observe(turned, cMo, TARGET, CAMERA))
    assert s_turned[0] == pytest.approx(s[0])
    assert abs(square_edges.error(s_turned, s)[1]) == pytest.approx(np.pi)


def test_cylinder_limb_interaction_matches_finite_differences():
    assert_family_matches_finite_differences(CylinderLimbs(np.array([0.02, 0.0, 0.1]), np.array([0.1, 1.0, 0.05]), 0.05))


@pytest.mark.parametrize("shape", ["circle", "sphere"])
def test_ellipse_interaction_matches_finite_differences(shape):
    normal = np.array([0.1, 0.2, 1.0]) / np.linalg.norm([0.1, 0.2, 1.0])
    assert_family_matches_finite_differences(EllipseMoments(shape, np.array([0.02, -0.03, 0.05]), 0.1, normal))


def test_centred_circle_matrix_is_the_rank_3_case_of_the_course():
    f = EllipseMoments("circle", np.zeros(3), 0.1)
    cMo = pose([0.0, 0.0, 1.0])
    obs = observe(cMo, cMo, TARGET, CAMERA)
    s = f.value(obs)
    L = f.interaction(s, f.params(obs))
    r2 = 0.1 ** 2
    assert s[2] == pytest.approx(r2 / 4) and s[4] == pytest.approx(r2 / 4)  # n20 = n02 = r^2 / 4
    assert np.allclose(L[3], 0.0)  # the n11 row vanishes
    assert np.linalg.matrix_rank(L, tol=1e-9) == 3
    assert L[0, 0] == pytest.approx(-1.0) and L[0, 4] == pytest.approx(-(1 + r2 / 4 * 4) * 1.0, rel=0.05)


@pytest.mark.parametrize("kind", ["moments", "cog_area_alpha"])
def test_moment_interaction_matches_finite_differences(kind):
    feature = PolygonMoments(POLYGON, np.array([0.0, 0.0, 1.0]), kind, desired_depth=0.8, desired_area=0.05)
    assert_family_matches_finite_differences(feature, POLYGON, seed=12)


def test_polygon_moments_match_opencv_on_the_same_polygon():
    import cv2
    polygon = np.array([[10.0, 20.0], [200.0, 35.0], [180.0, 160.0], [90.0, 210.0], [30.0, 120.0]])
    M = polygon_moments(polygon, 3)
    reference = cv2.moments(polygon.astype(np.float32).reshape(-1, 1, 2))
    for name in ("m00", "m10", "m01", "m20", "m11", "m02", "m30", "m21", "m12", "m03"):
        i, j = int(name[1]), int(name[2])
        assert M[i, j] == pytest.approx(reference[name], rel=1e-9)


def test_polygon_moments_match_opencv_on_a_rasterised_mask():
    """The exact contour moments against cv2.moments of the polygon filled at 8x the 640x480 resolution."""
    import cv2
    cMo = pose([0.03, -0.02, 0.7], [0.2, -0.3, 0.4])
    obs = observe(cMo, cMo, POLYGON, CAMERA)
    pixels = CAMERA.normalized_to_pixel(obs.xy)
    M = polygon_moments(pixels, 3)
    scale = 8
    mask = np.zeros((480 * scale, 640 * scale), np.uint8)
    # pixel centres sit at integer coordinates: shift by half a pixel so the fill matches the continuous polygon
    cv2.fillPoly(mask, [np.round((pixels * scale - 0.5) * 16).astype(np.int32).reshape(-1, 1, 2)], 1,
                 lineType=cv2.LINE_8, shift=4)
    m = cv2.moments(mask, binaryImage=True)
    for name in ("m00", "m10", "m01", "m20", "m11", "m02", "m30", "m21", "m12", "m03"):
        i, j = int(name[1]), int(name[2])
        raster = m[name] / scale ** (2 + i + j)  # back to pixel units
        assert raster == pytest.approx(M[i, j], rel=1e-3), name


def test_moments_matrix_is_nearly_block_diagonal_for_a_parallel_target():
    plate = np.array([[0.083, 0.033, 0.0], [0.067, 0.065, 0.0], [0.033, 0.075, 0.0], [-0.128, 0.084, 0.0],
                      [-0.077, -0.132, 0.0], [0.021, -0.125, 0.0]])  # the plate of lessons/moments.toml
    cMo = pose([0.0, 0.0, 0.75])
    obs = observe(cMo, cMo, plate, CAMERA)
    feature = PolygonMoments(plate, np.array([0.0, 0.0, 1.0]), "moments", desired_depth=0.75,
                             desired_area=float(polygon_moments(obs.xy, 0)[0, 0]))
    L = feature.interaction(feature.value(obs), feature.params(obs))
    assert np.allclose(L[:3, :3], -np.eye(3), atol=1e-9)  # xn, yn, an: like the camera position
    assert np.allclose(L[3:5, :3], 0.0, atol=1e-9)  # r1, r2: invariant to translations
    assert np.allclose(L[3:5, 5], 0.0, atol=1e-9)  # and to the rotation about the optical axis
    assert L[5, 5] == pytest.approx(-1.0)  # alpha follows wz
    assert np.linalg.cond(L) == pytest.approx(2.54, abs=0.01)


def test_moments_of_a_symmetric_target_are_undefined_not_garbage():
    square_points = np.array([[-0.1, -0.1, 0.0], [0.1, -0.1, 0.0], [0.1, 0.1, 0.0], [-0.1, 0.1, 0.0]])
    cMo = pose([0.0, 0.0, 0.75])
    obs = observe(cMo, cMo, square_points, CAMERA)
    for kind in ("moments", "cog_area_alpha"):
        feature = PolygonMoments(square_points, np.array([0.0, 0.0, 1.0]), kind)
        assert np.isnan(feature.value(obs)[-1])


def test_moments_of_a_polygon_far_off_centre_or_seen_edge_on_are_right_or_undefined_never_an_exception():
    """A target near the camera plane projects far from the image centre; one seen edge-on has no area."""
    cMo = pose([0.03, -0.02, 0.7], [0.2, -0.3, 0.4])
    near = observe(cMo, cMo, POLYGON, CAMERA)
    feature = PolygonMoments(POLYGON, np.array([0.0, 0.0, 1.0]), "moments")
    reference = feature.value(near)
    far = observe(cMo, cMo, POLYGON, CAMERA)
    far.xy = near.xy + 1e6  # the same shape a million focal lengths away: r1, r2, alpha do not move
    assert feature.value(far)[3:] == pytest.approx(reference[3:], rel=1e-4)
    edge_on = observe(cMo, cMo, POLYGON, CAMERA)
    edge_on.xy = np.column_stack([near.xy[:, 0], 2.0 * near.xy[:, 0]])  # all vertices on one line
    for kind in ("moments", "cog_area_alpha"):
        feature = PolygonMoments(POLYGON, np.array([0.0, 0.0, 1.0]), kind)
        value = feature.value(edge_on)
        assert np.isnan(value).all()
        assert np.isnan(feature.interaction(value, feature.params(edge_on))).all()


def test_raw_moment_rows_of_the_course_match_finite_differences():
    from vsdemo.features.moments import moment_interaction, plane_parameters
    rng = np.random.default_rng(13)
    for cMo in random_poses(10, 13):
        A, B, C = plane_parameters(cMo, np.array([0.0, 0.0, 1.0]), POLYGON[0])
        M = polygon_moments(observe(cMo, cMo, POLYGON, CAMERA).xy, 5)  # the row of m_ij needs order i + j + 1
        i, j = rng.integers(0, 3, size=2)
        analytic_row = moment_interaction(M, int(i), int(j), A, B, C)
        numeric = []
        for k in range(6):
            twist = np.zeros(6)
            twist[k] = STEP
            plus = polygon_moments(observe(exp_se3(-twist) @ cMo, cMo, POLYGON, CAMERA).xy, 4)[i, j]
            minus = polygon_moments(observe(exp_se3(twist) @ cMo, cMo, POLYGON, CAMERA).xy, 4)[i, j]
            numeric.append((plus - minus) / (2 * STEP))
        assert np.abs(analytic_row - numeric).max() < RELATIVE_TOLERANCE * max(1.0, np.abs(analytic_row).max())


@pytest.mark.parametrize("xi", [0.0, 0.4, 0.8, 1.0])
def test_unified_point_interaction_matches_finite_differences(xi):
    from vsdemo.features.points import UnifiedPoints
    camera = PinholeCamera(fx=300.0, fy=300.0, xi=xi)
    feature = UnifiedPoints(len(TARGET), xi)
    for i, cMo in enumerate(random_poses(50, 14)):
        L = analytic(feature, cMo, cMo, camera)
        L_fd = finite_difference(feature, cMo, cMo, camera)
        assert np.abs(L - L_fd).max() / max(1.0, np.abs(L).max()) < RELATIVE_TOLERANCE, (xi, i)


def test_unified_point_interaction_is_the_course_formula():
    """Course 001 (Barreto 2002), with eta = 1: the matrix in terms of (x0, y0) and rho."""
    from vsdemo.features.points import unified_point_interaction
    rng = np.random.default_rng(15)
    for xi in (0.0, 0.3, 0.7):
        xy = rng.uniform(-0.6, 0.6, size=(6, 2))
        rho = rng.uniform(0.5, 2.0, size=6)
        L = unified_point_interaction(xy, rho, xi).reshape(6, 2, 6)
        nu = 1.0 - xi * xi
        for (x, y), r, Lp in zip(xy, rho, L):
            g = np.sqrt(1.0 + nu * (x * x + y * y))
            a, b = (g - xi) / nu, (1.0 - xi * g) / nu
            course = np.array([
                [-(a - xi * x * x) / r, xi * x * y / r, x * g / r, x * y, -b - x * x, y],
                [xi * x * y / r, -(a - xi * y * y) / r, y * g / r, b + y * y, -x * y, -x],
            ])
            assert np.allclose(Lp, course, atol=1e-12)


def test_unified_camera_with_xi_zero_is_the_pinhole():
    from vsdemo.features.points import unified_point_interaction
    xy = np.array([[0.1, -0.2], [0.3, 0.05]])
    Z = np.array([1.2, 0.8])
    rho = np.linalg.norm(np.column_stack([xy * Z[:, None], Z]), axis=1)
    assert np.allclose(unified_point_interaction(xy, rho, 0.0), ImagePoints(2).interaction(xy.reshape(-1), Z))
