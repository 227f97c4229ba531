"""Features measured on rendered images against exact geometry, OpenCV, and the ways a measurement gets lost."""

import cv2
import numpy as np
import pytest

from vsdemo.camera import PinholeCamera, project_points
from vsdemo.features.moments import polygon_moments
from vsdemo.geometry import pose_from_vector
from vsdemo.targets import polygon, square
from vsdemo.vision.extraction import (Measurement, fit_edge_line, largest_dark_region, match_dots,
                                      measure_blob_moments, measure_dots, moments_to_normalized,
                                      total_least_squares_line)
from vsdemo.vision.processing import edge_map, gradient_magnitude, sobel
from vsdemo.vision.render import render_target

CAMERA = PinholeCamera()
SQUARE = square(0.2)
START = pose_from_vector([0.15, -0.1, 1.0, 10.0, -10.0, 50.0])  # ibvs-four-points
POLYGON = polygon([[-0.1, -0.08, 0.0], [0.12, -0.05, 0.0], [0.06, 0.1, 0.0], [-0.02, 0.04, 0.0], [-0.09, 0.09, 0.0]])
BLOB_POSE = pose_from_vector([0.02, -0.01, 0.8, 20.0, -15.0, 40.0])


def predicted(cMo, target=SQUARE):
    return project_points(CAMERA, cMo, target.points)[0]


def test_measured_dots_are_the_projected_points_without_noise():
    for cMo in (START, pose_from_vector([0.0, 0.0, 0.75, 0.0, 0.0, 0.0]), pose_from_vector([-0.05, 0.04, 0.8, 15, 20, -100])):
        m = measure_dots(render_target(CAMERA, SQUARE, cMo), CAMERA, predicted(cMo))
        assert m.ok and m.lost is None
        assert np.abs(m.pixels - predicted(cMo)).max() < 0.1
        assert np.allclose(m.normalized, CAMERA.pixel_to_normalized(m.pixels))
        assert m.detections.shape == (4, 2)


def test_measured_dots_with_noise_and_blur_stay_sub_pixel():
    errors = []
    for seed in range(10):
        image = render_target(CAMERA, SQUARE, START, noise_sigma=5.0, blur_sigma=0.5, seed=seed)
        m = measure_dots(image, CAMERA, predicted(START))
        assert m.ok, m.lost
        errors.append(np.hypot(*(m.pixels - predicted(START)).T))
    errors = np.concatenate(errors)
    assert errors.mean() < 0.1 and errors.max() < 0.3


def test_predictions_may_be_off_by_several_pixels():
    m = measure_dots(render_target(CAMERA, SQUARE, START), CAMERA, predicted(START) + [6.0, -4.0])
    assert m.ok and np.abs(m.pixels - predicted(START)).max() < 0.1


def test_a_missing_dot_is_lost_not_an_exception():
    far_away = predicted(START).copy()
    far_away[2] += [60.0, 0.0]
    m = measure_dots(render_target(CAMERA, SQUARE, START), CAMERA, far_away)
    assert not m.ok and m.lost.startswith("dot 3 not found")  # row 2, numbered from 1
    assert np.all(np.isnan(m.pixels[2])) and np.all(np.isfinite(m.pixels[[0, 1, 3]]))


def test_a_dot_leaving_the_image_is_lost():
    cMo = pose_from_vector([0.45, 0.0, 1.0, 0.0, 0.0, 0.0])  # the right-hand dots are cut by the border
    m = measure_dots(render_target(CAMERA, SQUARE, cMo), CAMERA, predicted(cMo))
    assert not m.ok and "not found" in m.lost


def test_two_dots_near_one_prediction_are_ambiguous():
    p = predicted(START)
    between = np.array([0.5 * (p[0] + p[1])])
    spacing = np.linalg.norm(p[0] - p[1])
    m = measure_dots(render_target(CAMERA, SQUARE, START), CAMERA, between, max_distance_px=spacing)
    assert not m.ok and m.lost.startswith("two dots near point 1")


def test_one_dot_claimed_by_two_points_is_lost():
    p = predicted(START)
    m = measure_dots(render_target(CAMERA, SQUARE, START), CAMERA, np.vstack([p[:3], p[0] + 1.0]))
    assert m.lost == "points 1 and 4 matched the same dot"


@pytest.mark.parametrize("image", [np.full((480, 640), 220, np.uint8), np.zeros((0, 0), np.uint8),
                                   np.random.default_rng(0).integers(0, 256, (480, 640)).astype(np.uint8),
                                   np.zeros((480, 640, 3), np.uint8)])
def test_measure_dots_never_raises_on_bad_images(image):
    m = measure_dots(image, CAMERA, predicted(START))
    assert isinstance(m, Measurement) and not m.ok and isinstance(m.lost, str)
    assert m.pixels.shape == (4, 2)


def test_predictions_behind_the_camera_are_lost():
    p = predicted(START)
    p[1] = np.nan
    m = measure_dots(render_target(CAMERA, SQUARE, START), CAMERA, p)
    assert m.lost == "point 2 has no predicted pixel (behind the camera)"


def test_match_dots_ratio_test():
    assert match_dots([[0.0, 0.0], [10.0, 0.0]], [[1.0, 0.0]])[1] is None  # 1 px and 9 px: clear
    assert "two dots" in match_dots([[0.0, 0.0], [10.0, 0.0]], [[4.0, 0.0]])[1]  # 4 px and 6 px: ambiguous


def test_blob_moments_equal_opencv_and_the_exact_polygon():
    image = render_target(CAMERA, POLYGON, BLOB_POSE, style="blob")
    M = measure_blob_moments(image, order=4)
    mask = largest_dark_region(image)
    m = cv2.moments(mask, binaryImage=True)
    for i, j in [(0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2), (3, 0), (2, 1), (1, 2), (0, 3)]:
        assert M[i, j] == pytest.approx(m[f"m{i}{j}"], rel=1e-9)
    exact = polygon_moments(predicted(BLOB_POSE, POLYGON), 1)
    assert M[0, 0] == pytest.approx(exact[0, 0], rel=1e-2)
    assert abs(M[1, 0] / M[0, 0] - exact[1, 0] / exact[0, 0]) < 0.1
    assert abs(M[0, 1] / M[0, 0] - exact[0, 1] / exact[0, 0]) < 0.1
    assert M.shape == (5, 5)


def test_blob_moments_in_normalised_coordinates():
    image = render_target(CAMERA, POLYGON, BLOB_POSE, style="blob")
    M = measure_blob_moments(image, order=3)
    normalized = moments_to_normalized(M, CAMERA)
    mask = largest_dark_region(image).astype(float)
    v, u = np.nonzero(mask)
    x, y = (u - CAMERA.cx) / CAMERA.fx, (v - CAMERA.cy) / CAMERA.fy
    for i in range(4):
        for j in range(4 - i):
            direct = np.sum(x ** i * y ** j) / (CAMERA.fx * CAMERA.fy)
            assert normalized[i, j] == pytest.approx(direct, rel=1e-9, abs=1e-15)
    exact = polygon_moments(CAMERA.pixel_to_normalized(predicted(BLOB_POSE, POLYGON)), 2)
    assert normalized[0, 0] == pytest.approx(exact[0, 0], rel=1e-2)


def test_no_blob_gives_none():
    assert measure_blob_moments(np.full((50, 60), 220, np.uint8)) is None
    huge = render_target(CAMERA, POLYGON, pose_from_vector([0, 0, 0.2, 0, 0, 0]), style="blob")
    assert measure_blob_moments(huge) is None  # the blob covers the border: not measurable


def test_total_least_squares_equals_opencv_fitline_on_edge_pixels():
    image = render_target(CAMERA, square(0.2), START, style="blob")
    edges = edge_map(gradient_magnitude(*sobel(image)), 150.0)
    v, u = np.nonzero(edges[:, :])
    corners = predicted(START)
    a, b = corners[0], corners[1]
    d = (b - a) / np.linalg.norm(b - a)
    dist = np.abs((np.column_stack([u, v]) - a) @ [-d[1], d[0]])
    along = (np.column_stack([u, v]) - a) @ d
    pts = np.column_stack([u, v])[(dist < 3) & (along > 20) & (along < np.linalg.norm(b - a) - 20)].astype(float)
    c, direction, _ = total_least_squares_line(pts)
    vx, vy, x0, y0 = cv2.fitLine(pts.astype(np.float32), cv2.DIST_L2, 0, 1e-7, 1e-7).ravel()
    assert abs(abs(direction @ [vx, vy]) - 1) < 1e-6
    assert abs((np.array([x0, y0]) - c) @ [-direction[1], direction[0]]) < 1e-3


@pytest.mark.parametrize("noise", [0.0, 4.0])
def test_edge_lines_fit_the_projected_edges(noise):
    image = render_target(CAMERA, square(0.2), START, style="blob", noise_sigma=noise, blur_sigma=0.7, seed=4)
    corners = predicted(START)
    for k in range(4):
        a, b = corners[k], corners[(k + 1) % 4]
        fit = fit_edge_line(image, a + [1.5, -1.0], b + [1.5, -1.0])  # a prediction a little off
        assert fit is not None
        normal = np.array([-fit.direction[1], fit.direction[0]])
        # both true endpoints lie on the fitted line (u cos(theta) + v sin(theta) = rho)
        for p in (a, b):
            assert abs(p @ [np.cos(fit.theta), np.sin(fit.theta)] - fit.rho) < 0.1
            assert abs((p - fit.point) @ normal) < 0.1


def test_fit_edge_line_without_an_edge_is_none():
    assert fit_edge_line(np.full((100, 100), 220, np.uint8), [10.0, 50.0], [90.0, 50.0]) is None
    assert fit_edge_line(np.full((100, 100), 220, np.uint8), [10.0, 50.0], [np.nan, 50.0]) is None


def test_render_and_measure_benchmark_reports_a_frame_cost():
    from vsdemo.bench import render_and_measure_figures
    figures = render_and_measure_figures(calls=1, repeats=1)
    assert figures["frame_ms"] == pytest.approx(figures["render_ms"] + figures["measure_ms"])
    assert figures["max_error_px"] < 0.3
