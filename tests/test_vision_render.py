"""The rendered camera image against exact geometry and against OpenCV's projection of the same points."""

import cv2
import numpy as np
import pytest
import trimesh

from vsdemo.camera import PinholeCamera, project_points
from vsdemo.features.moments import polygon_moments
from vsdemo.geometry import pose_from_vector
from vsdemo.targets import circle, cylinder, line_set, point_cloud, polygon, sphere, square
from vsdemo.vision.extraction import dot_centroids, measure_dots
from vsdemo.vision.render import (BACKGROUND_LEVEL, INK_LEVEL, PLATE_LEVEL, blob_plate_texture,
                                  checkerboard_corners, checkerboard_plate_size, checkerboard_texture,
                                  default_dot_radius, distort_normalized, dot_plate_texture, render_mesh,
                                  render_plate, render_target, undistort_normalized)

CAMERA = PinholeCamera()
MIDPOINT = 0.5 * (INK_LEVEL + PLATE_LEVEL)
#: moderate views (tilts up to ~25 degrees, 0.7 to 1.2 m): the perspective bias of a dot centroid stays < 0.1 px
MODERATE_POSES = [
    [0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
    [0.15, -0.1, 1.0, 10.0, -10.0, 50.0],  # the ibvs-four-points start
    [0.0, 0.0, 0.75, 0.0, 0.0, 0.0],  # its goal
    [-0.05, 0.04, 0.8, 15.0, 20.0, -100.0],
    [0.03, 0.02, 1.2, -20.0, 5.0, 170.0],
]
POLYGON = polygon([[-0.1, -0.08, 0.0], [0.12, -0.05, 0.0], [0.06, 0.1, 0.0], [-0.02, 0.04, 0.0], [-0.09, 0.09, 0.0]])


def random_views(n, seed, z=(0.6, 1.4), tilt_deg=35.0):
    rng = np.random.default_rng(seed)
    return [pose_from_vector([*rng.uniform(-0.08, 0.08, 2), rng.uniform(*z), *rng.uniform(-tilt_deg, tilt_deg, 2),
                              rng.uniform(-180, 180)]) for _ in range(n)]


def exact_disc_centroids(cMo, points, radius, samples=2000):
    """Centroid of the exact image of each disc (a fine polygon of its projected rim)."""
    angles = np.linspace(0.0, 2.0 * np.pi, samples, endpoint=False)
    rim = radius * np.column_stack([np.cos(angles), np.sin(angles), np.zeros(samples)])
    out = []
    for p in points:
        M = polygon_moments(project_points(CAMERA, cMo, p + rim)[0], 1)
        out.append([M[1, 0] / M[0, 0], M[0, 1] / M[0, 0]])
    return np.array(out)


@pytest.mark.parametrize("vector", MODERATE_POSES)
def test_rendered_dot_centroids_land_on_the_projected_points(vector):
    target, cMo = square(0.2), pose_from_vector(vector)
    predicted = project_points(CAMERA, cMo, target.points)[0]
    measured = measure_dots(render_target(CAMERA, target, cMo), CAMERA, predicted)
    assert measured.ok, measured.lost
    assert np.abs(measured.pixels - predicted).max() < 0.1


def test_rendered_dots_are_the_exact_images_of_the_discs():
    """At strong tilts the centroid of a disc's image leaves the image of its centre; the render follows the disc."""
    target = square(0.2)
    radius = default_dot_radius(target.points)
    checked = 0
    for cMo in random_views(12, seed=3):
        predicted = project_points(CAMERA, cMo, target.points)[0]
        if not np.all(CAMERA.in_image(predicted) & (predicted > 20).all(axis=1) & (predicted < [620, 460]).all(axis=1)):
            continue
        measured = measure_dots(render_target(CAMERA, target, cMo), CAMERA, predicted)
        assert measured.ok, measured.lost
        assert np.abs(measured.pixels - exact_disc_centroids(cMo, target.points, radius)).max() < 0.06
        checked += 1
    assert checked >= 8


@pytest.mark.parametrize("vector", [[0.0, 0.0, 1.0, 0.0, 0.0, 0.0], [0.02, -0.01, 0.8, 20.0, -15.0, 40.0],
                                    [0.05, 0.03, 1.2, -35.0, 10.0, -120.0], [0.0, 0.0, 0.5, 5.0, 0.0, 0.0]])
def test_blob_area_matches_the_exact_projected_polygon_area(vector):
    cMo = pose_from_vector(vector)
    image = render_target(CAMERA, POLYGON, cMo, style="blob")
    exact = polygon_moments(project_points(CAMERA, cMo, POLYGON.points)[0], 0)[0, 0]
    dark = np.count_nonzero(image <= MIDPOINT)
    assert abs(dark / exact - 1.0) < 1e-2


@pytest.mark.parametrize("vector", [[0.0, 0.0, 0.6, 0.0, 0.0, 0.0], [0.02, -0.01, 0.6, 20.0, -15.0, 40.0],
                                    [0.05, 0.03, 0.7, -35.0, 10.0, -120.0], [0.0, 0.0, 0.6, 0.0, 0.0, 180.0],
                                    [-0.03, 0.02, 0.7, 15.0, 0.0, 90.0]])
def test_checkerboard_corners_found_by_opencv_match_their_projection(vector):
    """Single-axis tilts beyond ~20 degrees bias cornerSubPix itself by up to 0.15 px (skewed corners).

    The renderer is exact there too: see the dot and edge-line tests.
    """
    squares, square_m = (9, 6), 0.03
    texture = checkerboard_texture(squares, square_m)
    cMo = pose_from_vector(vector)
    image = render_plate(CAMERA, cMo, texture, checkerboard_plate_size(squares, square_m))
    found, corners = cv2.findChessboardCorners(image, (squares[0] - 1, squares[1] - 1))
    assert found
    criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 100, 1e-4)
    corners = cv2.cornerSubPix(image, corners, (5, 5), (-1, -1), criteria).reshape(-1, 2)
    predicted = project_points(CAMERA, cMo, checkerboard_corners(squares, square_m))[0]
    assert np.abs(corners - predicted).max() < 0.1


def test_checkerboard_texture_is_black_at_its_minus_x_minus_y_corner():
    texture = checkerboard_texture((3, 2), 0.01, 400.0)
    n = 4
    assert texture.shape == ((2 + 2) * n, (3 + 2) * n)
    assert texture[n, n] == 0 and texture[n, 2 * n] == 255 and texture[2 * n, n] == 255
    assert texture[0].min() == 255


@pytest.mark.parametrize("vector", [[0.05, 0.03, 0.7, 10.0, -10.0, 30.0], [-0.04, 0.03, 0.65, -10.0, 15.0, -60.0]])
def test_distorted_dots_land_where_opencv_projectpoints_puts_them(vector):
    target, cMo = square(0.2), pose_from_vector(vector)
    distortion = np.array([-0.25, 0.08, 0.001, -0.002, 0.01])
    image = render_target(CAMERA, target, cMo, distortion=distortion)
    rvec = cv2.Rodrigues(cMo[:3, :3])[0]
    expected = cv2.projectPoints(target.points, rvec, cMo[:3, 3], CAMERA.K, distortion)[0].reshape(-1, 2)
    ideal = project_points(CAMERA, cMo, target.points)[0]
    assert np.abs(ideal - expected).max() > 2.0  # the distortion is visible
    measured = measure_dots(image, CAMERA, expected, distortion=distortion)
    assert measured.ok, measured.lost
    assert np.abs(measured.pixels - expected).max() < 0.1
    # undoing the distortion gives back the ideal normalised points
    assert np.abs(CAMERA.normalized_to_pixel(measured.normalized) - ideal).max() < 0.1


def test_undistortion_inverts_opencv_distortion_model():
    rng = np.random.default_rng(0)
    xy = rng.uniform(-0.5, 0.5, (200, 2))
    distortion = [-0.3, 0.1, 0.002, -0.001, -0.02]
    xy_d = distort_normalized(xy, distortion)
    expected = cv2.projectPoints(np.column_stack([xy, np.ones(len(xy))]), np.zeros(3), np.zeros(3), np.eye(3),
                                 np.array(distortion))[0].reshape(-1, 2)
    assert np.abs(xy_d - expected).max() < 1e-12
    assert np.abs(undistort_normalized(xy_d, distortion) - xy).max() < 1e-10


def test_a_plate_crossing_the_camera_plane_shows_only_its_front_part():
    texture = np.full((100, 100), 200, np.uint8)
    # the camera sits at the plate's edge, looking along it, slightly tilted toward it
    cMo = pose_from_vector([0.0, 0.0, 0.2, 0.0, 80.0, 0.0])
    image = render_plate(CAMERA, cMo, texture, (1.0, 1.0), supersample=1)
    assert image.shape == (480, 640)
    assert np.count_nonzero(image == 200) > 1000 and np.count_nonzero(image == 170) > 1000
    # every plate pixel is one whose ray meets the plate in front of the camera
    u, v = np.meshgrid(np.arange(640), np.arange(480))
    rays = np.stack([(u - CAMERA.cx) / CAMERA.fx, (v - CAMERA.cy) / CAMERA.fy, np.ones(u.shape)], axis=-1)
    n_c, d = cMo[:3, 2], cMo[:3, 2] @ cMo[:3, 3]
    depth = d / (rays @ n_c)
    X_o = (rays * depth[..., None] - cMo[:3, 3]) @ cMo[:3, :3]
    on_plate = (depth > 0) & (np.abs(X_o[..., 0]) < 0.49) & (np.abs(X_o[..., 1]) < 0.49)
    off_plate = (depth < 0) | (np.abs(X_o[..., 0]) > 0.51) | (np.abs(X_o[..., 1]) > 0.51)
    assert np.all(image[on_plate] == 200)
    assert np.all(image[off_plate] == 170)


def test_noise_is_reproducible_with_its_seed():
    target, cMo = square(0.2), pose_from_vector(MODERATE_POSES[1])
    a = render_target(CAMERA, target, cMo, noise_sigma=3.0, seed=7)
    b = render_target(CAMERA, target, cMo, noise_sigma=3.0, seed=7)
    c = render_target(CAMERA, target, cMo, noise_sigma=3.0, seed=8)
    clean = render_target(CAMERA, target, cMo)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert abs(np.std(a.astype(float) - clean) - 3.0) < 0.1
    blurred = render_target(CAMERA, target, cMo, blur_sigma=1.5)
    rim = lambda image: np.count_nonzero((image > INK_LEVEL + 5) & (image < BACKGROUND_LEVEL - 20))
    assert rim(blurred) > 2 * rim(clean)  # blur widens the dots' rims
    assert np.abs(blurred.astype(float).sum() - clean.astype(float).sum()) / clean.size < 0.5  # and keeps the light


def test_circle_renders_as_the_exact_ellipse():
    target = circle(0.08)
    cMo = pose_from_vector([0.02, -0.03, 0.9, 25.0, -10.0, 15.0])
    image = render_target(CAMERA, target, cMo)
    angles = np.linspace(0, 2 * np.pi, 4000, endpoint=False)
    rim = 0.08 * np.column_stack([np.cos(angles), np.sin(angles), np.zeros(angles.size)])
    M = polygon_moments(project_points(CAMERA, cMo, rim)[0], 1)
    level = 0.5 * (INK_LEVEL + BACKGROUND_LEVEL)
    mask = (image <= level).astype(np.uint8)
    m = cv2.moments(mask, True)
    assert abs(m["m00"] / M[0, 0] - 1) < 1e-2
    assert abs(m["m10"] / m["m00"] - M[1, 0] / M[0, 0]) < 0.05
    assert abs(m["m01"] / m["m00"] - M[0, 1] / M[0, 0]) < 0.05


def test_sphere_silhouette_matches_its_exact_outline():
    R, Z = 0.1, 0.8
    image = render_target(CAMERA, sphere(R), pose_from_vector([0.0, 0.0, Z, 0.0, 0.0, 0.0]))
    silhouette = np.count_nonzero(image < BACKGROUND_LEVEL - 10)
    exact = np.pi * CAMERA.fx * CAMERA.fy * R * R / (Z * Z - R * R)
    assert abs(silhouette / exact - 1) < 1e-2
    # Lambert shading under a headlight: the centre faces the camera, the limb grazes
    assert image[240, 320] > image[240, 320 + 90]


def test_every_target_kind_renders():
    cMo = pose_from_vector([0.0, 0.0, 1.0, 10.0, -5.0, 20.0])
    kinds = [square(0.2), POLYGON, point_cloud([[0, 0, 0], [0.1, 0, 0.05], [0, 0.1, -0.05], [-0.1, -0.05, 0.0]]),
             circle(0.1), sphere(0.1), cylinder(0.05, [0, 0, 0], [1, 0, 0], 0.3),
             line_set([[0, 0, 0, 1, 0, 0], [0, 0.05, 0, 0, 1, 0]])]
    for target in kinds:
        image = render_target(CAMERA, target, cMo, noise_sigma=1.0, blur_sigma=0.5)
        assert image.shape == (480, 640) and image.dtype == np.uint8
        assert np.count_nonzero(image < MIDPOINT) > 50, target.kind


def test_non_coplanar_points_render_as_discs_at_their_projections():
    target = point_cloud([[0, 0, 0], [0.1, 0, 0.05], [0, 0.1, -0.05], [-0.1, -0.05, 0.02]])
    cMo = pose_from_vector([0.01, 0.02, 1.0, 10.0, -5.0, 20.0])
    predicted = project_points(CAMERA, cMo, target.points)[0]
    measured = measure_dots(render_target(CAMERA, target, cMo), CAMERA, predicted)
    assert measured.ok and np.abs(measured.pixels - predicted).max() < 0.05


def test_render_mesh_is_z_buffered():
    near = trimesh.creation.box((0.1, 0.1, 0.01))
    near.apply_translation([0.0, 0.0, -0.2])  # toward the camera, which looks along +z from z = -1
    far = trimesh.creation.box((0.3, 0.3, 0.01))
    both = trimesh.util.concatenate([far, near])
    cMo = pose_from_vector([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    image = render_mesh(CAMERA, cMo, both)
    only_far = render_mesh(CAMERA, cMo, far)
    assert image[240, 320] == only_far[240, 320]  # both faces are seen head-on: the same shade...
    reversed_order = render_mesh(CAMERA, cMo, trimesh.util.concatenate([near, far]))
    assert np.array_equal(image, reversed_order)  # ...and the face order does not matter
    # the near box's silhouette: 0.1 m at 0.8 m -> 100 px wide
    row = render_mesh(CAMERA, cMo, near)[240]
    assert abs(np.count_nonzero(row < 150) - 100) <= 1


def test_texture_makers_put_ink_where_asked():
    tex = dot_plate_texture([[0.0, 0.0, 0.0]], (0.1, 0.1), 0.01, 1000.0)
    dots = dot_centroids(tex, threshold=MIDPOINT)
    assert np.abs(dots.centroids - [[49.5, 49.5]]).max() < 1e-9
    assert abs(np.count_nonzero(tex <= MIDPOINT) - np.pi * 100) < 8
    blob = blob_plate_texture([[-0.02, -0.02], [0.03, -0.02], [0.0, 0.03]], (0.1, 0.1), 1000.0)
    assert abs(np.count_nonzero(blob <= MIDPOINT) - 0.5 * 50 * 50) < 30


def test_benchmark_render_reports_milliseconds():
    from vsdemo.bench import render_figures
    figures = render_figures(calls=1, repeats=1)
    assert {"plate_dots_ms", "plate_dots_distorted_ms", "checkerboard_ms", "sphere_mesh_ms"} <= figures.keys()
    assert all(v > 0 for v in figures.values())


def test_a_large_target_gets_a_bounded_texture_and_its_dots_still_land_on_their_projections():
    """A 5 m square (a page link can ask for one) once built a 10000 x 10000 texture: 1.3 GB for one image."""
    from vsdemo.vision import render

    render._TEXTURES.clear()
    target, cMo = square(5.0), pose_from_vector([0.1, -0.2, 20.0, 5.0, -5.0, 30.0])
    predicted = project_points(CAMERA, cMo, target.points)[0]
    measured = measure_dots(render_target(CAMERA, target, cMo), CAMERA, predicted)
    assert measured.ok, measured.lost
    assert np.abs(measured.pixels - predicted).max() < 0.1
    assert max(t.size for t in render._TEXTURES.values()) <= render.MAX_TEXTURE_PIXELS
    assert render.texture_resolution((0.3, 0.3)) == render.DEFAULT_PX_PER_M
