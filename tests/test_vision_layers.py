"""vsdemo.vision.layers: each picture of the image-processing chain, and its numbers, against the core and OpenCV."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from vsdemo.camera import PinholeCamera
from vsdemo.geometry import pose_from_vector
from vsdemo.targets import polygon, square
from vsdemo.vision import layers
from vsdemo.vision import processing as P
from vsdemo.vision.extraction import largest_dark_region
from vsdemo.vision.render import render_target

CAMERA = PinholeCamera()
POSE = pose_from_vector([0.03, -0.02, 0.8, 12.0, -8.0, 25.0])
L_SHAPE = [[-0.1, -0.1, 0.0], [0.12, -0.1, 0.0], [0.12, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.1, 0.0],
           [-0.1, 0.1, 0.0]]


@pytest.fixture(scope="module")
def dots() -> np.ndarray:
    return render_target(CAMERA, square(0.2), POSE, noise_sigma=4.0, blur_sigma=0.7, seed=2)


@pytest.fixture(scope="module")
def blob() -> np.ndarray:
    return render_target(CAMERA, polygon(L_SHAPE), POSE, style="blob", noise_sigma=4.0, blur_sigma=0.7, seed=2)


@pytest.mark.parametrize("key", list(layers.LAYERS))
def test_every_layer_is_an_rgb_picture_of_the_image_size_with_words(key, dots, blob):
    for image in (dots, blob):
        layer = layers.make_layer(image, key)
        assert layer.key == key and layer.title == layers.LAYERS[key]
        assert layer.image.shape == (*image.shape, 3) and layer.image.dtype == np.uint8
        assert layer.caption and layer.legend
        assert all(np.isfinite(float(v)) for v in layer.values.values())


def test_unknown_layers_and_colour_images_are_refused(dots):
    with pytest.raises(ValueError, match="unknown layer"):
        layers.make_layer(dots, "fourier")
    with pytest.raises(ValueError, match="2D gray-level"):
        layers.make_layer(np.dstack([dots] * 3), "gray")


def test_gray_layer_is_the_image_itself(dots):
    layer = layers.make_layer(dots, "gray")
    assert np.array_equal(layer.image[..., 0], dots) and np.array_equal(layer.image[..., 2], dots)
    assert layer.values["mean"] == pytest.approx(dots.mean())


def test_histogram_layer_shows_the_valley_threshold_and_otsu_from_opencv(blob):
    layer = layers.make_layer(blob, "histogram")
    valley = P.valley_threshold(P.histogram(blob))
    assert layer.values["threshold"] == valley.threshold and valley.bimodal
    assert (layer.values["mode_low"], layer.values["mode_high"]) == valley.modes
    otsu = cv2.threshold(blob, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)[0]
    assert layer.values["otsu"] == otsu
    assert f"T = {valley.threshold}" in layer.caption and f"{otsu:.0f}" in layer.caption
    assert layer.values["dark_fraction"] == pytest.approx(np.mean(blob <= valley.threshold))


def test_binary_and_regions_layers_agree_with_opencv(dots, blob):
    for image, expected in ((dots, 4), (blob, 1)):
        T = P.valley_threshold(P.histogram(image)).threshold
        binary = layers.make_layer(image, "binary")
        assert np.array_equal(binary.image[..., 0] > 0, image > T)
        regions = layers.make_layer(image, "regions")
        n_cv, _ = cv2.connectedComponents((image <= T).astype(np.uint8), connectivity=8)
        assert regions.values["regions"] == n_cv - 1 == expected
        assert f"{expected} region" in regions.caption


def test_moments_layer_gives_the_orientation_of_the_largest_dark_region(blob):
    layer = layers.make_layer(blob, "moments")
    T = P.valley_threshold(P.histogram(blob)).threshold
    mask = largest_dark_region(blob, threshold=T)
    m = cv2.moments(mask, binaryImage=True)
    assert layer.values["area"] == pytest.approx(m["m00"], rel=1e-12)
    assert (layer.values["xg"], layer.values["yg"]) == pytest.approx((m["m10"] / m["m00"], m["m01"] / m["m00"]))
    alpha = 0.5 * np.arctan2(2 * m["mu11"], m["mu20"] - m["mu02"])
    assert layer.values["alpha"] == pytest.approx(alpha, abs=1e-9)
    assert f"{np.degrees(alpha):.1f}°" in layer.caption


def test_gradient_edge_zero_crossing_and_corner_layers_count_what_the_core_finds(blob):
    magnitude = P.gradient_magnitude(*P.sobel(blob))
    edges = layers.make_layer(blob, "edges")
    assert edges.values["threshold"] == pytest.approx(layers.EDGE_FRACTION * magnitude.max())
    assert edges.values["pixels"] == int(P.edge_map(magnitude, edges.values["threshold"]).sum())
    sobel = layers.make_layer(blob, "sobel")
    assert sobel.values["max"] == pytest.approx(np.hypot(cv2.Sobel(blob, cv2.CV_64F, 1, 0),
                                                         cv2.Sobel(blob, cv2.CV_64F, 0, 1)).max())
    assert layers.make_layer(blob, "zero_crossings").values["pixels"] > 0
    corners = layers.make_layer(blob, "corners")
    found = P.corner_points(P.harris_response(blob, layers.HARRIS_BLOCK, layers.HARRIS_K), layers.CORNER_MAX,
                            layers.CORNER_QUALITY, layers.CORNER_DISTANCE)
    assert corners.values["corners"] == len(found) >= 6  # the L shape's six corners at least (and the plate's)


def test_a_plain_image_has_no_region_and_no_moments():
    flat = np.full((120, 160), 200, np.uint8)
    assert layers.make_layer(flat, "moments").values["area"] == 0.0
    assert "single mode" in layers.make_layer(flat, "histogram").caption
    assert layers.make_layer(flat, "corners").values["corners"] == 0
