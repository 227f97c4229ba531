"""The notes' three-phase calibration and its non-linear refinement against cv2.calibrateCamera.

Truth: a 640x480 camera, fx = 800, fy = 790, cx = 322, cy = 238, radial
distortion k1 = -0.1, k2 = 0.02 (OpenCV's model). OpenCV runs with
``CALIB_ZERO_TANGENT_DIST | CALIB_FIX_K3`` (the model we refine: fx, fy, cx,
cy, k1, k2, no skew) on exactly the points we use. Ten views, tilted 20 to 45
degrees in random directions, 0.42 to 0.6 m away, the board and half a square
of its white margin inside the image. Two boards of the same size (25 x 17.5 cm):

- ``9x6``: 9 x 6 inner corners, 25 mm squares (54 corners);
- ``17x12``: 17 x 12 inner corners, 14 mm squares (204 corners).

What is compared:

- synthetic corners (projection + 0.3 px seeded noise), both boards: focal
  lengths within 0.5 % and principal point within 1 px of OpenCV's (they agree
  to about 1e-6 px: the same cost, the same minimum);
- the same, against the truth, 1 % / 2 px: on the 17x12 board. On the 9x6 board
  at 0.3 px the Cramer-Rao bound of cx, cy is 1.4-1.9 px (computed below from
  the Jacobian), so a 2 px bound would be a coin toss; there the test checks the
  error is within 3 sigma of that bound instead;
- corners detected on images rendered by ``vsdemo.vision.render`` (same
  distortion, blur 0.7 px, noise 2 gray levels) with ``cv2.findChessboardCorners``
  + ``cornerSubPix``, both boards: the same tolerances against OpenCV and the truth;
- noise-free: each phase is exact (homographies, B, K, poses).
"""

from dataclasses import dataclass

import cv2
import numpy as np
import pytest

from vsdemo.camera import PinholeCamera
from vsdemo.geometry import inverse, rotation_from_thetau
from vsdemo.vision.calibration import (b_matrix, calibrate, camera_pose_from_object, closed_form_calibration,
                                       error_vs_views, extrinsic_from_known_object, homographies,
                                       intrinsic_constraints, intrinsics_from_b, intrinsics_from_b_zero_skew,
                                       project_pixels, solve_b, _ReprojectionModel)
from vsdemo.vision.pose import pose_error, pose_matrix

WIDTH, HEIGHT = 640, 480
IMAGE_SIZE = (WIDTH, HEIGHT)
CAMERA = PinholeCamera(fx=800.0, fy=790.0, cx=322.0, cy=238.0, width=WIDTH, height=HEIGHT)
K_TRUE = CAMERA.K
DISTORTION = np.array([-0.1, 0.02, 0.0, 0.0, 0.0])
NOISE_PX = 0.3
OPENCV_FLAGS = cv2.CALIB_ZERO_TANGENT_DIST | cv2.CALIB_FIX_K3


@dataclass(frozen=True)
class Board:
    squares: tuple[int, int]      # (cols, rows) of squares; inner corners (cols - 1, rows - 1)
    square_m: float

    @property
    def pattern(self):
        return (self.squares[0] - 1, self.squares[1] - 1)

    @property
    def corners(self):
        """Inner corners, row by row, centred on the object origin, z = 0 (as render.checkerboard_corners)."""
        X = (np.arange(1, self.squares[0]) - 0.5 * self.squares[0]) * self.square_m
        Y = (np.arange(1, self.squares[1]) - 0.5 * self.squares[1]) * self.square_m
        gx, gy = np.meshgrid(X, Y)
        return np.column_stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)])


BOARDS = {"9x6": Board((10, 7), 0.025), "17x12": Board((18, 13), 0.014)}
SMALL, DENSE = BOARDS["9x6"], BOARDS["17x12"]
CORNERS = SMALL.corners
#: the squares plus half a square of white margin, which the detector needs in view (same for both boards)
BORDER = np.array([[sx * (SMALL.squares[0] + 1), sy * (SMALL.squares[1] + 1), 0.0]
                   for sx in (-0.5, 0.5) for sy in (-0.5, 0.5)]) * SMALL.square_m


def calibration_views(n=10, seed=0):
    """n poses of the board, tilted 20-45 degrees in random directions, 0.42-0.6 m away, all of it in the image."""
    rng = np.random.default_rng(seed)
    poses = []
    while len(poses) < n:
        direction = rng.uniform(0.0, 2.0 * np.pi)
        tilt = np.radians(rng.uniform(20.0, 45.0)) * np.array([np.cos(direction), np.sin(direction), 0.0])
        R = rotation_from_thetau(tilt) @ rotation_from_thetau([0.0, 0.0, rng.uniform(-0.4, 0.4)])
        z = rng.uniform(0.42, 0.6)
        cMo = pose_matrix(R, z * np.array([rng.uniform(-0.15, 0.15), rng.uniform(-0.12, 0.12), 1.0]))
        uv = project_pixels(K_TRUE, DISTORTION[:2], cMo, BORDER)
        if (uv > 5).all() and (uv[:, 0] < WIDTH - 5).all() and (uv[:, 1] < HEIGHT - 5).all():
            poses.append(cMo)
    return poses


VIEWS = calibration_views()


def synthetic_corners(noise_px=NOISE_PX, seed=1, distortion=DISTORTION, board=SMALL):
    rng = np.random.default_rng(seed)
    corners = board.corners
    return [project_pixels(K_TRUE, distortion[:2], cMo, corners) + rng.normal(scale=noise_px, size=(len(corners), 2))
            for cMo in VIEWS]


def opencv_calibration(objects, images):
    rms, K, dist, rvecs, tvecs = cv2.calibrateCamera(
        [np.asarray(o, np.float32) for o in objects], [np.asarray(i, np.float32).reshape(-1, 1, 2) for i in images],
        IMAGE_SIZE, None, None, flags=OPENCV_FLAGS)
    return rms, K, dist.ravel()


def assert_intrinsics_close(K, K_reference, focal_relative, principal_px):
    focal = max(abs(K[0, 0] / K_reference[0, 0] - 1.0), abs(K[1, 1] / K_reference[1, 1] - 1.0))
    principal = np.hypot(K[0, 2] - K_reference[0, 2], K[1, 2] - K_reference[1, 2])
    assert focal < focal_relative, f"focal lengths differ by {100 * focal:.3f} %"
    assert principal < principal_px, f"principal points differ by {principal:.3f} px"


# --------------------------------------------------------------------------- phases, noise-free

def test_phase_1_homographies_match_opencv_and_the_truth_noise_free():
    images = synthetic_corners(0.0, distortion=np.zeros(5))
    for H, image, cMo in zip(homographies([CORNERS] * len(VIEWS), images), images, VIEWS):
        theirs, _ = cv2.findHomography(CORNERS[:, :2], image, 0)
        truth = K_TRUE @ np.column_stack([cMo[:3, 0], cMo[:3, 1], cMo[:3, 3]])
        assert np.allclose(H / H[2, 2], truth / truth[2, 2], rtol=1e-9, atol=1e-9)
        assert np.linalg.norm(H / H[2, 2] - theirs) < 1e-6 * np.linalg.norm(theirs)


def test_phase_2_b_is_k_inverse_transposed_k_inverse_and_gives_k_noise_free():
    images = synthetic_corners(0.0, distortion=np.zeros(5))
    Hs = homographies([CORNERS] * len(VIEWS), images)
    K_inv = np.linalg.inv(K_TRUE)
    B_true = K_inv.T @ K_inv
    for zero_skew in (False, True):
        b = solve_b(Hs, zero_skew=zero_skew)
        scale = b[0] / B_true[0, 0]
        assert np.allclose(b_matrix(b), scale * B_true, rtol=1e-6, atol=1e-9 * abs(scale))
        # the notes' constraints h1^T B h2 = 0 and h1^T B h1 = h2^T B h2 hold for each view
        assert np.allclose(np.vstack([intrinsic_constraints(H) for H in Hs]) @ b, 0.0, atol=1e-12)
        K = intrinsics_from_b_zero_skew(b) if zero_skew else intrinsics_from_b(b)[0]
        assert np.allclose(K, K_TRUE, rtol=1e-7, atol=1e-5)


def test_intrinsics_from_b_recovers_skew_and_reduces_to_the_notes_without_it():
    K = np.array([[810.0, 3.5, 300.0], [0.0, 760.0, 250.0], [0.0, 0.0, 1.0]])
    B = 7.0 * np.linalg.inv(K).T @ np.linalg.inv(K)
    b = B[[0, 0, 1, 0, 1, 2], [0, 1, 1, 2, 2, 2]]
    K_est, skew = intrinsics_from_b(b)
    assert np.allclose(K_est, K) and np.isclose(skew, 3.5)
    K[0, 1] = 0.0
    B = 0.2 * np.linalg.inv(K).T @ np.linalg.inv(K)
    b = B[[0, 0, 1, 0, 1, 2], [0, 1, 1, 2, 2, 2]]
    assert np.allclose(intrinsics_from_b(b)[0], intrinsics_from_b_zero_skew(b))


def test_phase_3_extrinsics_and_the_closed_form_are_exact_noise_free():
    images = synthetic_corners(0.0, distortion=np.zeros(5))
    closed = closed_form_calibration([CORNERS] * len(VIEWS), images, IMAGE_SIZE)
    assert np.allclose(closed.K, K_TRUE, rtol=1e-7, atol=1e-5)
    assert abs(closed.skew) < 1e-5 and closed.rms < 1e-6
    for estimated, cMo in zip(closed.poses, VIEWS):
        rotation, translation = pose_error(estimated, cMo)
        assert rotation < 1e-8 and translation < 1e-8


def test_refinement_jacobian_matches_finite_differences():
    rng = np.random.default_rng(3)
    view = np.repeat(np.arange(3), len(CORNERS))
    model = _ReprojectionModel(np.tile(CORNERS, (3, 1)), np.zeros((3 * len(CORNERS), 2)), view, 3, True)
    params = np.r_[800.0, 790.0, 322.0, 238.0, -0.1, 0.02,
                   np.concatenate([np.r_[rng.normal(scale=0.5, size=3), VIEWS[k][:3, 3]] for k in range(3)])]
    J = model.jacobian(params)
    numeric = np.empty_like(J)
    for j in range(params.size):
        h = 1e-6 * max(1.0, abs(params[j]))
        step = np.zeros(params.size)
        step[j] = h
        numeric[:, j] = (model.residuals(params + step) - model.residuals(params - step)) / (2 * h)
    assert np.abs(J - numeric).max() < 1e-6 * np.abs(J).max()


def test_project_pixels_matches_opencv_project_points():
    cMo = VIEWS[0]
    theirs = cv2.projectPoints(CORNERS, cv2.Rodrigues(cMo[:3, :3])[0], cMo[:3, 3], K_TRUE, DISTORTION)[0]
    assert np.allclose(project_pixels(K_TRUE, DISTORTION[:2], cMo, CORNERS), theirs.reshape(-1, 2), atol=1e-9)


# --------------------------------------------------------------------------- the whole method vs OpenCV

def cramer_rao_sigmas(board, noise_px=NOISE_PX):
    """Standard deviations of (fx, fy, cx, cy) at the truth: sqrt(diag(sigma^2 (J^T J)^-1)), J of the refinement."""
    corners, n = board.corners, len(VIEWS)
    model = _ReprojectionModel(np.tile(corners, (n, 1)), np.zeros((n * len(corners), 2)),
                               np.repeat(np.arange(n), len(corners)), n, True)
    params = np.r_[800.0, 790.0, 322.0, 238.0, DISTORTION[:2],
                   np.concatenate([np.r_[cv2.Rodrigues(cMo[:3, :3])[0].ravel(), cMo[:3, 3]] for cMo in VIEWS])]
    J = model.jacobian(params)
    return noise_px * np.sqrt(np.diag(np.linalg.inv(J.T @ J))[:4])


@pytest.mark.parametrize("name", BOARDS)
def test_calibration_of_synthetic_corners_matches_opencv(name):
    board = BOARDS[name]
    objects, images = [board.corners] * len(VIEWS), synthetic_corners(board=board)
    ours = calibrate(objects, images, IMAGE_SIZE)
    rms, K, dist = opencv_calibration(objects, images)
    assert_intrinsics_close(ours.K, K, 0.005, 1.0)
    assert abs(ours.rms - rms) < 1e-3 * rms
    assert np.allclose(ours.distortion[:2], dist[:2], atol=1e-3)
    assert np.allclose(ours.distortion[2:], 0.0)
    assert ours.rms < 1.5 * NOISE_PX and len(ours.poses) == len(VIEWS)
    for estimated, cMo in zip(ours.poses, VIEWS):
        rotation, translation = pose_error(estimated, cMo)
        assert rotation < np.radians(0.5) and translation < 0.005
    if board is DENSE:
        assert_intrinsics_close(ours.K, K_TRUE, 0.01, 2.0)
        assert_intrinsics_close(K, K_TRUE, 0.01, 2.0)
    else:
        sigma = cramer_rao_sigmas(board)
        assert sigma[2:].min() > 1.0     # why this board cannot promise 2 px at 0.3 px noise
        estimate = np.array([ours.fx, ours.fy, ours.cx, ours.cy])
        assert (np.abs(estimate - [800.0, 790.0, 322.0, 238.0]) < 3.0 * sigma).all()
        assert_intrinsics_close(ours.K, K_TRUE, 0.01, 3.0 * np.hypot(*sigma[2:]))


def test_forcing_zero_skew_changes_only_the_closed_form():
    objects, images = [CORNERS] * len(VIEWS), synthetic_corners()
    free, forced = calibrate(objects, images, IMAGE_SIZE), calibrate(objects, images, IMAGE_SIZE, zero_skew=True)
    assert forced.closed_form.skew == 0.0 and free.closed_form.skew != 0.0
    assert np.allclose(free.K, forced.K, rtol=1e-6, atol=1e-4)


def test_error_vs_number_of_views_is_reported_for_3_to_10_views():
    objects, images = [DENSE.corners] * len(VIEWS), synthetic_corners(board=DENSE)
    rows = error_vs_views(objects, images, IMAGE_SIZE, K_TRUE)
    assert [r.views for r in rows] == list(range(3, 11))
    assert rows[-1].focal_error < 0.01 and rows[-1].principal_error < 2.0
    # the refinement improves on the closed form once there are enough views to pin distortion down
    assert rows[-1].focal_error < rows[-1].closed_form_focal_error
    assert rows[-1].principal_error < rows[-1].closed_form_principal_error


# --------------------------------------------------------------------------- eye-to-hand extrinsics

def test_extrinsic_calibration_of_a_fixed_camera_from_a_known_object():
    rng = np.random.default_rng(7)
    wMc_true = pose_matrix(rotation_from_thetau([2.5, 0.3, -0.2]), [0.4, -0.2, 1.5])
    wMo = wMc_true @ VIEWS[3]                    # the board sits where the camera sees it as VIEWS[3]
    uv = project_pixels(K_TRUE, DISTORTION[:2], VIEWS[3], CORNERS)
    result = extrinsic_from_known_object(wMo, CORNERS, uv, K_TRUE, DISTORTION)
    assert np.allclose(result.wMc, wMc_true, atol=1e-8)
    assert np.allclose(result.cMw, inverse(wMc_true), atol=1e-8)
    assert result.rms < 1e-6
    assert np.allclose(camera_pose_from_object(wMo, VIEWS[3]), wMc_true)
    noisy = extrinsic_from_known_object(wMo, CORNERS, uv + rng.normal(scale=NOISE_PX, size=uv.shape), K_TRUE,
                                        DISTORTION)
    rotation, translation = pose_error(noisy.wMc, wMc_true)
    assert rotation < np.radians(0.3) and translation < 0.005 and noisy.rms < 1.5 * NOISE_PX


# --------------------------------------------------------------------------- rendered checkerboard images

def rendered_corners(board, blur_sigma=0.7, noise_sigma=2.0):
    render = pytest.importorskip("vsdemo.vision.render", reason="vsdemo/vision/render.py (render_plate) is missing")
    texture = render.checkerboard_texture(board.squares, board.square_m, 4000.0)
    plate_size = render.checkerboard_plate_size(board.squares, board.square_m)
    assert np.allclose(render.checkerboard_corners(board.squares, board.square_m), board.corners)
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-4)
    detected = []
    for k, cMo in enumerate(VIEWS):
        image = render.render_plate(CAMERA, cMo, texture, plate_size, distortion=DISTORTION,
                                    noise_sigma=noise_sigma, blur_sigma=blur_sigma, seed=k)
        found, corners = cv2.findChessboardCorners(image, board.pattern)
        assert found, f"view {k}: no checkerboard found"
        corners = cv2.cornerSubPix(image, corners, (5, 5), (-1, -1), criteria)
        detected.append(corners.reshape(-1, 2).astype(float))
    return detected


@pytest.mark.parametrize("name", BOARDS)
def test_calibration_of_rendered_checkerboards_matches_opencv_and_the_truth(name):
    board = BOARDS[name]
    images = rendered_corners(board)
    objects = [board.corners] * len(VIEWS)
    # detection kept OpenCV's corner order equal to the object points' order, to a fraction of a pixel
    truth = [project_pixels(K_TRUE, DISTORTION[:2], cMo, board.corners) for cMo in VIEWS]
    detection_error = np.concatenate([d - t for d, t in zip(images, truth)])
    assert np.sqrt(np.mean(np.sum(detection_error ** 2, axis=1))) < 0.2
    ours = calibrate(objects, images, IMAGE_SIZE)
    rms, K, dist = opencv_calibration(objects, images)
    assert_intrinsics_close(ours.K, K, 0.005, 1.0)
    assert_intrinsics_close(ours.K, K_TRUE, 0.01, 2.0)
    assert_intrinsics_close(K, K_TRUE, 0.01, 2.0)
    assert abs(ours.rms - rms) < 1e-3 * rms
