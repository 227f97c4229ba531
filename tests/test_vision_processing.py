"""The hand-written image-processing chain of the notes against OpenCV on the same images."""

import cv2
import numpy as np
import pytest

from vsdemo.camera import PinholeCamera, project_points
from vsdemo.geometry import pose_from_vector
from vsdemo.targets import polygon, square
from vsdemo.vision import processing as P
from vsdemo.vision.render import (INK_LEVEL, PLATE_LEVEL, checkerboard_corners, checkerboard_plate_size,
                                  checkerboard_texture, render_plate, render_target)

CAMERA = PinholeCamera()
POLYGON = polygon([[-0.1, -0.08, 0.0], [0.12, -0.05, 0.0], [0.06, 0.1, 0.0], [-0.02, 0.04, 0.0], [-0.09, 0.09, 0.0]])
CMO = pose_from_vector([0.02, -0.01, 0.8, 20.0, -15.0, 40.0])


@pytest.fixture(scope="module")
def blob_image():
    """A dark polygon on a light plate that fills the view, with noise: a bimodal image."""
    return render_target(CAMERA, POLYGON, CMO, style="blob", background=PLATE_LEVEL, noise_sigma=6.0, seed=2)


@pytest.fixture(scope="module")
def random_image():
    return np.random.default_rng(5).integers(0, 256, (120, 160), dtype=np.uint8)


def test_histogram_equals_opencv_calchist(blob_image, random_image):
    for image in (blob_image, random_image):
        reference = cv2.calcHist([image], [0], None, [256], [0, 256]).ravel()
        assert np.array_equal(P.histogram(image), reference)
        assert np.allclose(P.normalized_histogram(image), reference.astype(float) / image.size, rtol=0, atol=1e-15)
        assert P.normalized_histogram(image).sum() == pytest.approx(1.0)


def test_valley_threshold_and_otsu_both_separate_a_rendered_bimodal_image(blob_image):
    valley = P.valley_threshold(blob_image)
    otsu, _ = cv2.threshold(blob_image, 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
    low, high = valley.modes
    assert valley.bimodal
    assert abs(low - INK_LEVEL) <= 3 and abs(high - PLATE_LEVEL) <= 3
    assert low < valley.threshold < high and low < otsu < high
    from vsdemo.features.moments import polygon_moments

    area = polygon_moments(project_points(CAMERA, CMO, POLYGON.points)[0], 0)[0, 0]
    for threshold in (valley.threshold, otsu):
        dark = P.binarize(blob_image, threshold, dark=True)
        assert abs(dark.sum() / area - 1) < 0.02
        n, labels = cv2.connectedComponents(dark, connectivity=8)
        assert np.max(np.bincount(labels.ravel())[1:]) > 0.98 * dark.sum()  # one region, nearly no speckle


def test_valley_threshold_of_a_single_mode_says_so():
    flat = np.full((10, 10), 77, np.uint8)
    valley = P.valley_threshold(flat)
    assert not valley.bimodal and valley.threshold == 77


def test_binarize_equals_opencv_threshold(blob_image):
    for t in (60, 125.5, 200):
        assert np.array_equal(P.binarize(blob_image, t), cv2.threshold(blob_image, t, 1, cv2.THRESH_BINARY)[1])
        assert np.array_equal(P.binarize(blob_image, t, dark=True),
                              cv2.threshold(blob_image, t, 1, cv2.THRESH_BINARY_INV)[1])


def same_partition(a, b):
    """Two label images describe the same regions: background matches and labels correspond one to one."""
    if not np.array_equal(a == 0, b == 0):
        return False
    pairs = np.unique(np.stack([a.ravel(), b.ravel()]), axis=1)
    return len(pairs[0]) == len(np.unique(a)) == len(np.unique(b))


@pytest.mark.parametrize("connectivity", [4, 8])
def test_region_labelling_partitions_as_opencv_connectedcomponents(connectivity, blob_image):
    rng = np.random.default_rng(connectivity)
    dots = render_target(CAMERA, square(0.2), pose_from_vector([0.0, 0.0, 1.5, 0.0, 0.0, 20.0]))
    images = [(rng.random((90, 130)) < p).astype(np.uint8) for p in (0.3, 0.5, 0.6)]
    images += [P.binarize(blob_image, 125, dark=True), P.binarize(dots, 125, dark=True),
               np.ones((5, 7), np.uint8), np.zeros((5, 7), np.uint8)]
    for binary in images:
        n, labels = P.label_regions(binary, connectivity)
        n_cv, labels_cv = cv2.connectedComponents(binary, connectivity=connectivity)
        assert n == n_cv
        assert same_partition(labels, labels_cv)


def test_labels_are_numbered_in_raster_order():
    binary = np.array([[0, 0, 1], [1, 0, 1], [1, 0, 0]], np.uint8)
    assert P.label_regions(binary, 4)[1].tolist() == [[0, 0, 1], [2, 0, 1], [2, 0, 0]]


@pytest.mark.parametrize("weighted", [False, True])
def test_region_moments_equal_opencv_moments(weighted, blob_image, random_image):
    masks = [P.binarize(blob_image, 125, dark=True), (random_image > 128).astype(np.uint8)]
    for mask in masks:
        region = mask
        if weighted:
            region = np.where(mask > 0, 255 - (blob_image if mask.shape == blob_image.shape else random_image), 0)
            region = region.astype(np.uint8)
        m = cv2.moments(region, binaryImage=not weighted)
        M = P.region_moments(region, 3)
        mu = P.central_moments(region, 3)
        for i, j in [(0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2), (3, 0), (2, 1), (1, 2), (0, 3)]:
            assert M[i, j] == pytest.approx(m[f"m{i}{j}"], rel=1e-9)
            if i + j >= 2:
                assert mu[i, j] == pytest.approx(m[f"mu{i}{j}"], rel=1e-9, abs=1e-9 * abs(m[f"mu{i}{j}"]) + 1e-6 * m["m00"])
        x_bar, y_bar = P.centroid(M)
        assert x_bar == pytest.approx(m["m10"] / m["m00"], rel=1e-12)
        assert y_bar == pytest.approx(m["m01"] / m["m00"], rel=1e-12)


def test_orientation_is_the_axis_of_the_largest_principal_moment():
    for angle_deg in (-80.0, -30.0, 0.0, 25.0, 60.0, 89.0):
        mask = np.zeros((200, 240), np.uint8)
        cv2.ellipse(mask, ((120.0, 100.0), (150.0, 50.0), angle_deg), 1, -1)
        mu = P.central_moments(mask, 2)
        alpha = P.orientation(mu)
        assert np.isclose(np.angle(np.exp(2j * (alpha - np.radians(angle_deg)))), 0.0, atol=np.radians(1.0))
        values, axes = P.principal_axes(P.inertia_tensor(mu))
        assert values[0] > values[1]
        assert abs(abs(axes[:, 0] @ [np.cos(alpha), np.sin(alpha)]) - 1) < 1e-12


def test_sobel_and_laplacian_equal_opencv(blob_image, random_image):
    for image in (blob_image, random_image):
        gx, gy = P.sobel(image)
        assert np.array_equal(gx, cv2.Sobel(image, cv2.CV_64F, 1, 0))
        assert np.array_equal(gy, cv2.Sobel(image, cv2.CV_64F, 0, 1))
        assert np.array_equal(P.laplacian(image), cv2.Laplacian(image, cv2.CV_64F))


def test_roberts_and_first_differences_equal_opencv_filter2d(random_image):
    f = random_image.astype(float)
    g1, g2 = P.roberts(random_image)
    assert np.array_equal(g1, cv2.filter2D(f, -1, P.ROBERTS_1, anchor=(0, 0)))
    assert np.array_equal(g2, cv2.filter2D(f, -1, P.ROBERTS_2, anchor=(0, 0)))
    dx, dy = P.first_differences(random_image)
    assert np.array_equal(dx[:, :-1], np.diff(f, axis=1)) and np.array_equal(dy[:-1], np.diff(f, axis=0))
    assert np.array_equal(dx, cv2.filter2D(f, -1, np.array([[-1.0, 1.0]]), anchor=(0, 0)))


def test_gradient_magnitude_and_direction_of_a_ramp():
    u, v = np.meshgrid(np.arange(20.0), np.arange(16.0))
    ramp = 3.0 * u + 4.0 * v  # gradient (3, 4) per pixel
    gx, gy = P.first_differences(ramp)
    inner = (slice(1, -1), slice(1, -1))
    assert np.allclose(P.gradient_magnitude(gx, gy)[inner], 5.0)
    assert np.allclose(P.gradient_direction(gx, gy)[inner], np.arctan2(4.0, 3.0))
    sx, sy = P.sobel(ramp)
    assert np.allclose(P.gradient_direction(sx, sy)[inner], np.arctan2(4.0, 3.0))


def test_edge_maps_and_laplacian_zero_crossings_follow_the_blob_outline():
    image = render_target(CAMERA, POLYGON, CMO, style="blob", background=PLATE_LEVEL, blur_sigma=1.2)
    outline = np.zeros(image.shape, np.uint8)
    corners = project_points(CAMERA, CMO, POLYGON.points)[0]
    cv2.polylines(outline, [np.round(corners * 16).astype(np.int32)], True, 1, 1, cv2.LINE_8, 4)
    near_outline = cv2.dilate(outline, np.ones((5, 5), np.uint8)).astype(bool)
    crossings = P.zero_crossings(P.laplacian(image), min_jump=20.0).astype(bool)
    edges = P.edge_map(P.gradient_magnitude(*P.sobel(image)), 200.0).astype(bool)
    for detected in (crossings, edges):
        assert detected.sum() > 0.8 * outline.sum()
        assert np.mean(near_outline[detected]) > 0.98
    # the crossings hug the outline: nearly one pixel per outline pixel
    assert crossings.sum() < 2.5 * outline.sum()


def test_harris_and_min_eigenvalue_equal_opencv(blob_image):
    board = checkerboard_texture((5, 4), 0.02, 1000.0)
    for image in (blob_image, board):
        R = P.harris_response(image, 3, 0.04)
        R_cv = cv2.cornerHarris(image, 3, 3, 0.04)
        assert np.abs(R - R_cv).max() <= 1e-5 * np.abs(R_cv).max()
        E = P.min_eigenvalue(image, 3)
        E_cv = cv2.cornerMinEigenVal(image, 3, 3)
        assert np.abs(E - E_cv).max() <= 1e-5 * np.abs(E_cv).max()


def test_corner_points_find_the_checkerboard_corners_as_goodfeaturestotrack():
    squares, square_m = (5, 4), 0.04
    cMo = pose_from_vector([0.01, 0.0, 0.7, 10.0, -10.0, 20.0])
    image = render_plate(CAMERA, cMo, checkerboard_texture(squares, square_m),
                         checkerboard_plate_size(squares, square_m))
    expected = project_points(CAMERA, cMo, checkerboard_corners(squares, square_m))[0]
    mine = P.corner_points(P.harris_response(image, 3, 0.04), max_corners=100, quality=0.05, min_distance=15)
    cv = cv2.goodFeaturesToTrack(image, 100, 0.05, 15, blockSize=3, useHarrisDetector=True, k=0.04).reshape(-1, 2)
    # every inner corner is found, within the pixel (the outer corners of the border squares are found too)
    for found in (mine, cv):
        assert np.linalg.norm(found[:, None] - expected[None], axis=-1).min(axis=0).max() < 1.5
    # the same corners as OpenCV, pixel for pixel, up to order
    assert len(mine) == len(cv)
    assert np.linalg.norm(mine[:, None] - cv[None], axis=-1).min(axis=1).max() <= 1.0
