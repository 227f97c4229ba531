"""vsdemo.views, the drawable geometry of every target kind, against independent computations.

Projected outlines are checked against OpenCV's cv2.projectPoints; curves and
lines against the equations they must satisfy (points on the conic, rays
tangent to the sphere or to the cylinder, lines through the projected 3D
line); clipping against cv2.clipLine.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

import vsdemo
from vsdemo import views
from vsdemo.camera import PinholeCamera
from vsdemo.geometry import pose_from_vector
from vsdemo.scenario import load_scenario
from vsdemo.targets import circle, cylinder, line_set, point_cloud, polygon, sphere, square

CAMERA = PinholeCamera()
POSE = pose_from_vector([0.03, -0.02, 0.8, 12.0, -8.0, 25.0])
L_SHAPE = [[-0.1, -0.1, 0.0], [0.12, -0.1, 0.0], [0.12, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.1, 0.0],
           [-0.1, 0.1, 0.0]]


def opencv_pixels(points_o: np.ndarray, cMo: np.ndarray, camera: PinholeCamera = CAMERA) -> np.ndarray:
    rvec, _ = cv2.Rodrigues(cMo[:3, :3])
    pixels, _ = cv2.projectPoints(np.asarray(points_o, float), rvec, cMo[:3, 3], camera.K, None)
    return pixels.reshape(-1, 2)


def rays(pixels: np.ndarray, camera: PinholeCamera = CAMERA) -> np.ndarray:
    """Unit viewing rays (camera frame) of pixels."""
    xy = camera.pixel_to_normalized(pixels)
    r = np.column_stack([xy, np.ones(len(xy))])
    return r / np.linalg.norm(r, axis=1, keepdims=True)


def camera_frame(cMo, points):
    return np.asarray(points) @ cMo[:3, :3].T + cMo[:3, 3]


# --------------------------------------------------------------------------- small geometry


@pytest.mark.parametrize("shape", [L_SHAPE, [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]],
                                   [[0, 0, 0], [0, 1, 0], [0.5, 0.2, 0], [1, 1, 0], [1, 0, 0]]])
def test_ear_clipping_covers_the_polygon_area_exactly(shape):
    pts = np.array(shape, float)[:, :2]
    triangles = views.triangulate_polygon(pts)
    assert triangles.shape == (len(pts) - 2, 3)
    a, b, c = pts[triangles[:, 0]], pts[triangles[:, 1]], pts[triangles[:, 2]]
    areas = 0.5 * np.abs((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
    assert areas.sum() == pytest.approx(abs(cv2.contourArea(pts.astype(np.float32))), rel=1e-6)


def test_convex_hull_matches_opencv():
    rng = np.random.default_rng(1)
    pts = rng.normal(size=(200, 2)) * (300, 100) + 320
    ours = views.convex_hull(pts)
    theirs = cv2.convexHull(pts.astype(np.float32)).reshape(-1, 2)
    assert len(ours) == len(theirs)
    assert cv2.contourArea(ours.astype(np.float32)) == pytest.approx(cv2.contourArea(theirs), rel=1e-5)


@pytest.mark.parametrize("a, b, c", [(1.0, 0.3, 200.0), (0.0, 1.0, 100.0), (1.0, 0.0, 639.0), (-0.2, 1.0, 300.0),
                                     (1.0, 1.0, 500.0)])
def test_clip_line_agrees_with_opencv(a, b, c):
    ends = views.clip_line(a, b, c, 640, 480)
    assert ends is not None
    np.testing.assert_allclose(ends @ np.array([a, b]), [c, c], atol=1e-9)  # on the line
    direction = np.array([-b, a]) / np.hypot(a, b)
    p0 = np.array([a, b]) * c / (a * a + b * b)
    far0, far1 = np.round(p0 - 5000 * direction).astype(int), np.round(p0 + 5000 * direction).astype(int)
    ok, q0, q1 = cv2.clipLine((0, 0, 641, 481), tuple(int(v) for v in far0), tuple(int(v) for v in far1))
    assert ok
    theirs = sorted([tuple(q0), tuple(q1)])
    ours = sorted(map(tuple, ends))
    np.testing.assert_allclose(np.array(ours), np.array(theirs), atol=2.0)


def test_a_line_missing_the_image_is_left_out():
    assert views.clip_line(1.0, 0.0, -10.0, 640, 480) is None
    assert views.clip_normalized_lines(np.array([[5.0, 0.0]]), CAMERA).shape == (0, 2, 2)


# --------------------------------------------------------------------------- scene geometry


@pytest.mark.parametrize("target", [square(0.2), polygon(L_SHAPE), circle(0.1), sphere(0.08),
                                    cylinder(0.03, [0, 0, 0], [0, 1, 0], 0.4),
                                    line_set([[0, 0, 0, 1, 0, 0], [0, 0.05, 0, 0, 1, 0.2]], 0.3),
                                    point_cloud([[0, 0, 0], [0.1, 0, 0.05], [0, 0.1, 0]])])
def test_every_target_kind_has_something_to_draw_in_3d(target):
    g = views.scene_geometry(target, viewer=np.array([0.0, 0.0, -0.75]))
    assert g.kind == target.kind
    assert len(g.markers) or g.plate or g.body or len(g.segments) or g.sphere
    for mesh in (g.plate, g.body):
        if mesh is not None:
            assert mesh.faces.min() >= 0 and mesh.faces.max() < len(mesh.vertices)


def test_the_plate_lies_behind_the_face_seen_by_the_goal_camera():
    g = views.scene_geometry(polygon(L_SHAPE), viewer=np.array([0.0, 0.0, -0.75]))
    assert g.plate.vertices[:, 2].min() == 0.0 and g.plate.vertices[:, 2].max() == pytest.approx(
        views.PLATE_THICKNESS)
    tri = g.plate.vertices[g.plate.faces[:len(L_SHAPE) - 2]]
    areas = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    assert areas.sum() == pytest.approx(0.22 * 0.1 + 0.1 * 0.1)  # the L's area: the front face is exact


def test_cylinder_mesh_and_axis_have_the_drawn_length():
    target = cylinder(0.03, [0.1, 0, 0.2], [0, 1, 1], 0.4)
    g = views.scene_geometry(target)
    v = g.body.vertices - target.center
    along = v @ target.direction
    radial = np.linalg.norm(v - along[:, None] * target.direction, axis=1)
    assert along.min() == pytest.approx(-0.2) and along.max() == pytest.approx(0.2)
    rim = radial > 1e-9
    np.testing.assert_allclose(radial[rim], 0.03)


# --------------------------------------------------------------------------- image outlines


@pytest.mark.parametrize("target", [square(0.2), polygon(L_SHAPE)])
def test_polygon_outlines_are_the_opencv_projection(target):
    outline = views.image_outline(target, CAMERA, POSE)
    np.testing.assert_allclose(outline.outlines[0], opencv_pixels(target.points, POSE), atol=1e-9)
    plate = views.plate_corners(target) if target.kind == "square" else target.points
    np.testing.assert_allclose(outline.plate, opencv_pixels(plate, POSE), atol=1e-9)


def test_a_plate_partly_behind_the_camera_is_not_drawn():
    behind = pose_from_vector([0.0, 0.0, 0.05, 80.0, 0.0, 0.0])
    outline = views.image_outline(square(0.2), CAMERA, behind)
    assert outline.plate is None and outline.outlines == ()


def test_circle_outline_is_its_projected_rim_and_lies_on_the_core_conic():
    target = circle(0.1, center=[0.02, 0.0, 0.0], normal=[0.2, 0.0, 1.0])
    outline = views.image_outline(target, CAMERA, POSE)
    rim = views.circle_points(target.center, target.normal, target.radius)
    np.testing.assert_allclose(outline.plate, opencv_pixels(rim, POSE), atol=1e-9)
    conic = vsdemo.features.moments.EllipseMoments("circle", target.center, target.radius, target.normal).conic(POSE)
    xy = CAMERA.pixel_to_normalized(outline.plate)
    h = np.column_stack([xy, np.ones(len(xy))])
    values = np.einsum("ni,ij,nj->n", h, conic, h)
    assert np.abs(values).max() < 1e-9 * np.abs(conic).max()


def test_sphere_outline_rays_are_tangent_to_the_sphere():
    target = sphere(0.08, center=[0.05, 0.02, 0.1])
    outline = views.image_outline(target, CAMERA, POSE)
    assert outline.plate is not None and len(outline.plate) == views.CURVE_SAMPLES
    centre_c = camera_frame(POSE, target.center[None])[0]
    cosines = rays(outline.plate) @ (centre_c / np.linalg.norm(centre_c))
    half_angle = np.arcsin(target.radius / np.linalg.norm(centre_c))
    np.testing.assert_allclose(np.arccos(np.clip(cosines, -1, 1)), half_angle, atol=1e-9)


def test_a_sphere_around_the_camera_has_no_outline():
    assert views.sphere_outline(np.zeros(3), 1.0, POSE, CAMERA) is None


def test_cylinder_limbs_are_tangent_planes_and_the_silhouette_is_the_hull_of_its_rims():
    target = cylinder(0.03, [0.0, 0.0, 0.1], [0.0, 1.0, 0.2], 0.4)
    outline = views.image_outline(target, CAMERA, POSE)
    assert outline.lines.shape == (2, 2, 2)
    axis_point = camera_frame(POSE, target.center[None])[0]
    axis_dir = POSE[:3, :3] @ target.direction
    for segment in outline.lines:
        r = rays(segment)
        normal = np.cross(r[0], r[1])
        normal /= np.linalg.norm(normal)
        # the plane through the camera centre and the limb line touches the cylinder: axis at distance R
        assert abs(normal @ axis_dir) < 1e-9
        assert abs(normal @ axis_point) == pytest.approx(target.radius, rel=1e-9)
        assert np.all((segment >= -1e-6) & (segment <= (640 + 1e-6, 480 + 1e-6)))
    half = 0.2 * target.direction
    dense = np.vstack([views.circle_points(target.center + s * half, target.direction, target.radius, 720)
                       for s in (-1, 1)])
    hull = cv2.convexHull(opencv_pixels(dense, POSE).astype(np.float32))
    assert cv2.contourArea(outline.plate.astype(np.float32)) == pytest.approx(cv2.contourArea(hull), rel=2e-3)


def test_line_target_image_lines_pass_through_the_projected_line_points():
    target = line_set([[0.0, 0.0, 0.0, 1.0, 0.0, 0.0], [0.05, 0.0, 0.0, 0.0, 1.0, 0.0],
                       [0.0, 0.0, 0.05, 1.0, 1.0, 0.3]], length=0.3)
    outline = views.image_outline(target, CAMERA, POSE)
    assert outline.lines.shape == (3, 2, 2) and outline.segments.shape == (3, 2, 2)
    np.testing.assert_allclose(outline.segments.reshape(-1, 2), opencv_pixels(target.points, POSE), atol=1e-9)
    for (a, b), (p, q) in zip(outline.lines, outline.segments):
        # the projected end points of each 3D segment lie on its clipped image line
        d = (b - a) / np.linalg.norm(b - a)
        for point in (p, q):
            offset = point - a
            assert abs(offset[0] * d[1] - offset[1] * d[0]) < 1e-6


def test_points_target_has_projected_points_only():
    target = point_cloud([[0, 0, 0], [0.1, 0, 0.05], [0, 0.1, 0]])
    outline = views.image_outline(target, CAMERA, POSE)
    assert outline.plate is None and outline.outlines == ()
    pixels, front = views.project_track(CAMERA, POSE[None], views.tracked_points(target))
    np.testing.assert_allclose(pixels[0], opencv_pixels(target.points, POSE), atol=1e-9)
    assert front.all()


# --------------------------------------------------------------------------- feature overlays from runs


def _scenario(target: dict, features: str, start=(0.04, -0.03, 0.9, 8.0, -6.0, 20.0)):
    return load_scenario({"title": "views", "target": target, "features": {"type": features},
                          "start": {"cMo": list(start)}, "goal": {"cdMo": [0.0, 0.0, 0.75, 0.0, 0.0, 0.0]},
                          "control": {"max_iterations": 5}})


def test_ellipse_overlay_lies_on_the_circle_image():
    scenario = _scenario({"kind": "circle", "radius": 0.08, "normal": [0.1, 0.0, 1.0]}, "ellipse")
    result = vsdemo.simulate(scenario)
    target = scenario.target.build()
    for values, cMo in ((result.features[0], result.cMo[0]), (result.desired_features, scenario.cdMo)):
        overlay = views.feature_overlay("ellipse", result.feature_labels, values, views.overlay_camera(scenario))
        (curve,) = overlay.curves
        conic = vsdemo.features.moments.EllipseMoments("circle", target.center, target.radius,
                                                       target.normal).conic(cMo)
        xy = CAMERA.pixel_to_normalized(curve)
        h = np.column_stack([xy, np.ones(len(xy))])
        assert np.abs(np.einsum("ni,ij,nj->n", h, conic, h)).max() < 1e-9 * np.abs(conic).max()


def test_lines_overlay_of_a_square_runs_along_its_projected_edges():
    scenario = _scenario({"kind": "square", "size": 0.2}, "lines")
    result = vsdemo.simulate(scenario)
    target = scenario.target.build()
    overlay = views.feature_overlay("lines", result.feature_labels, result.features[0], scenario.camera)
    corners = opencv_pixels(target.points, result.cMo[0])
    assert overlay.lines.shape == (4, 2, 2)
    for (a, b), (i, j) in zip(overlay.lines, target.edges):
        d = (b - a) / np.linalg.norm(b - a)
        for point in (corners[i], corners[j]):
            offset = point - a
            assert abs(offset[0] * d[1] - offset[1] * d[0]) < 1e-6


def test_segments_overlay_joins_the_projected_corners():
    for kind in ("segments", "segments_normalized"):
        scenario = _scenario({"kind": "square", "size": 0.2}, kind)
        result = vsdemo.simulate(scenario)
        target = scenario.target.build()
        overlay = views.feature_overlay(kind, result.feature_labels, result.features[0], scenario.camera)
        corners = opencv_pixels(target.points, result.cMo[0])
        for (p, q), (i, j) in zip(overlay.segments, target.edges):
            np.testing.assert_allclose(sorted(map(tuple, (p, q))), sorted(map(tuple, (corners[i], corners[j]))),
                                       atol=1e-6)


def test_moments_overlay_puts_the_centre_of_gravity_at_the_region_centroid():
    scenario = _scenario({"kind": "polygon", "points": L_SHAPE}, "moments_cog_area_alpha")
    result = vsdemo.simulate(scenario)
    overlay = views.feature_overlay(scenario.features, result.feature_labels, result.features[0], scenario.camera)
    contour = opencv_pixels(np.array(L_SHAPE), result.cMo[0]).astype(np.float32)
    m = cv2.moments(contour)
    np.testing.assert_allclose(overlay.centres[0], (m["m10"] / m["m00"], m["m01"] / m["m00"]), atol=1e-3)
    assert overlay.axes.shape == (1, 2, 2)


def test_cylinder_overlay_is_the_limbs_of_the_target():
    scenario = _scenario({"kind": "cylinder", "radius": 0.03, "point": [0.0, 0.0, 0.0],
                          "direction": [0.0, 1.0, 0.0]}, "cylinder")
    result = vsdemo.simulate(scenario)
    overlay = views.feature_overlay("cylinder", result.feature_labels, result.features[0], scenario.camera)
    outline = views.image_outline(scenario.target.build(), scenario.camera, result.cMo[0])
    assert overlay.lines.shape == outline.lines.shape == (2, 2, 2)
    np.testing.assert_allclose(np.sort(overlay.lines.reshape(2, -1), axis=0), np.sort(outline.lines.reshape(2, -1),
                                                                                     axis=0), atol=1e-6)


def test_point_features_have_no_overlay_of_their_own():
    assert views.feature_overlay("points", ("x1", "y1"), np.zeros(2), CAMERA).empty


# --------------------------------------------------------------------------- rendered camera image


def test_rendered_image_is_the_core_render_with_the_lessons_noise_and_blur():
    from vsdemo.lessons import find_lesson
    from vsdemo.vision.render import render_target

    scenario = load_scenario(find_lesson("ibvs-on-measured-features"))
    target = scenario.target.build()
    image = views.rendered_image(scenario, target, scenario.cMo, seed=7)
    m = scenario.measurement
    assert m.image_noise > 0 and m.blur_sigma > 0
    expected = render_target(scenario.camera, target, scenario.cMo, noise_sigma=m.image_noise,
                             blur_sigma=m.blur_sigma, seed=7)
    assert image.shape == (480, 640) and image.dtype == np.uint8 and np.array_equal(image, expected)
    assert not np.array_equal(image, views.rendered_image(scenario, target, scenario.cMo, seed=8))  # the noise


def test_image_style_prints_regions_as_blobs_and_points_as_dots():
    polygon_moments = _scenario({"kind": "polygon", "points": L_SHAPE}, "moments")
    square_moments = _scenario({"kind": "square", "size": 0.2}, "moments")
    square_points = _scenario({"kind": "square", "size": 0.2}, "points")
    assert views.image_style(polygon_moments) == views.image_style(square_moments) == "blob"
    assert views.image_style(square_points) == "dots"
    blob = views.rendered_image(square_moments, square_moments.target.build(), square_moments.cMo)
    dots = views.rendered_image(square_points, square_points.target.build(), square_points.cMo)
    assert (blob < 100).sum() > 20 * (dots < 100).sum()  # the whole square is dark, not four dots


def test_world_poses_keep_the_relative_pose_and_fix_the_eye_to_hand_camera():
    from vsdemo.lessons import load_lesson

    for name in ("ibvs-four-points", "eye-to-hand"):
        scenario = load_lesson(name)
        result = vsdemo.simulate(scenario)
        wMc, wMo = views.world_poses(scenario, result.cMo)
        # whatever moves, the camera sees the target where the run says: cMo = wMc^-1 wMo
        np.testing.assert_allclose(np.linalg.inv(wMc) @ wMo, result.cMo, atol=1e-12)
        moving_camera = np.ptp(wMc[:, :3, 3], axis=0).max() > 0.1
        moving_target = np.ptp(wMo[:, :3, 3], axis=0).max() > 0.1
        assert (moving_camera, moving_target) == ((False, True) if name == "eye-to-hand" else (True, False))
        gizmo = views.start_gizmo_pose(scenario, scenario.cMo)
        np.testing.assert_allclose(views.start_from_gizmo(scenario, gizmo), scenario.cMo, atol=1e-12)
    # eye-to-hand: the target ends at the world origin, the camera where the goal camera is
    np.testing.assert_allclose(wMo[-1], np.eye(4), atol=2e-3)
    np.testing.assert_allclose(wMc[0], np.linalg.inv(scenario.cdMo), atol=1e-12)


# ---------------------------------------------------------------------------------------------- viewpoints


def _in_view(position, look_at, up, points, half_fov_deg: float = 35.0) -> np.ndarray:
    """Which points a view camera at ``position`` looking at ``look_at`` sees within ``half_fov_deg``."""
    axis = (look_at - position) / np.linalg.norm(look_at - position)
    rays = points - position
    cos = rays @ axis / np.linalg.norm(rays, axis=1)
    return cos > np.cos(np.radians(half_fov_deg))


@pytest.mark.parametrize("name", ["ibvs-four-points", "rotation-180", "eye-to-hand", "local-minimum",
                                  "tracking-moving-target", "stereo-seven-laws"])
@pytest.mark.parametrize("preset", list(views.VIEWPOINTS))
def test_every_viewpoint_frames_the_target_the_goal_the_start_and_the_nearby_path(name, preset):
    from vsdemo.lessons import load_lesson
    from vsdemo.sim import simulate

    scenario = load_lesson(name)
    drawing = views.run_drawing(scenario, simulate(scenario), scenario.target.build())
    position, look_at, up = views.run_viewpoint(scenario, preset, drawing.path)
    wMc_start, wMo_start = views.world_poses(scenario, scenario.cMo[None])
    must = np.vstack([views.goal_camera_pose(scenario)[None, :3, 3], wMc_start[:, :3, 3],
                      scenario.target.build().points @ wMo_start[0, :3, :3].T + wMo_start[0, :3, 3]])
    assert _in_view(position, look_at, up, must).all(), preset
    assert abs(np.dot(up, (look_at - position) / np.linalg.norm(look_at - position))) < 0.99  # a usable up
    if preset == "whole":  # the camera path, as far as it stays near the lesson (a diverging one flies off)
        centre = 0.5 * (must.min(axis=0) + must.max(axis=0))
        near = drawing.path[np.linalg.norm(drawing.path - centre, axis=1) < 1.5 * np.linalg.norm(must - centre,
                                                                                                    axis=1).max()]
        assert _in_view(position, look_at, up, near).all()


def test_following_a_camera_looks_the_way_it_looks_from_behind_and_above():
    wMc = np.eye(4)
    wMc[:3, 3] = (0.1, -0.2, -0.8)
    position, look_at, up = views.follow_viewpoint(wMc, distance=0.4)
    np.testing.assert_allclose(look_at - wMc[:3, 3], [0.0, 0.0, 0.4])
    assert position[2] < wMc[2, 3] and position[1] < wMc[1, 3]  # behind (-z) and above (-y is up)
    np.testing.assert_allclose(up, [0.0, -1.0, 0.0])


def test_an_unknown_viewpoint_is_refused_by_name():
    from vsdemo.lessons import load_lesson

    with pytest.raises(ValueError, match="viewpoints: whole, behind, above, side"):
        views.run_viewpoint(load_lesson("ibvs-four-points"), "under")


def test_the_camera_image_has_pixel_axes_every_100_px():
    from vsdemo.app import image_view

    frame = image_view.ViewFrame(640, 480, (), np.zeros((0, 2)), None, (), (), (), None, True, None, None)
    picture = image_view.image_view(frame, out_width=640)  # one canvas pixel per image pixel
    border = np.array(image_view.palette.IMAGE_BORDER)
    for u in (100, 200, 300):  # ticks on the top and bottom borders at u = 100, 200, ...
        assert np.all(picture[3, u] == border) and np.all(picture[-4, u] == border)
    assert not np.all(picture[3, 150] == border)  # between two ticks: the background
    for v in (100, 200, 300, 400):
        assert np.all(picture[v, 3] == border) and np.all(picture[v, -4] == border)


def test_compared_runs_have_their_legend_below_the_camera_image_not_over_it():
    """The teacher's walk: with four runs the legend covered the image's bottom-left, where points pass."""
    from vsdemo.app import image_view

    runs = [(f"run {r}", image_view.palette.run_color(r)) for r in range(4)]
    track = np.array([[[600.0, 40.0]], [[610.0, 30.0]]])  # a point in the top-right corner, away from the legend
    traces = tuple(image_view.Trace(label, track, np.array([True]), color=color) for label, color in runs)
    frame = image_view.ViewFrame(640, 480, traces, np.zeros((0, 2)), legend=tuple(runs))
    picture = image_view.image_view(frame, out_width=640)
    strip = image_view.legend_strip(frame)
    assert strip == image_view.LEGEND_LINE * 4 + image_view.LEGEND_MARGIN and picture.shape[:2] == (480 + strip, 640)
    for label, color in runs:  # each run's swatch is in the strip, none over the image
        assert np.all(picture[480:, :40] == color, axis=2).any(), label
        assert not np.all(picture[300:480, :40] == color, axis=2).any(), label
    one = image_view.ViewFrame(640, 480, traces[:1], np.zeros((0, 2)))
    assert image_view.legend_strip(one) == 0 and image_view.image_view(one, out_width=640).shape[:2] == (480, 640)
    svg = image_view.image_view_svg(frame, out_width=640)
    assert f'viewBox="0 0 640 {480 + strip}"' in svg


def test_the_panel_picture_as_svg_draws_what_the_raster_draws_in_fewer_bytes():
    """The same drawing calls go to OpenCV (the JPEG) or to SVG elements (the overlay primitives)."""
    import xml.etree.ElementTree as ElementTree

    import cv2

    from vsdemo.app import image_view

    track = np.array([[[100.0, 80.0], [500.0, 90.0]], [[120.0, 100.0], [480.0, 110.0]],
                      [[140.0, 120.0], [460.0, 130.0]]])  # 2 points over 3 frames, camera pixels
    frame = image_view.ViewFrame(640, 480, (image_view.Trace("IBVS", track, np.array([True, True])),),
                                 np.array([[320.0, 240.0], [400.0, 240.0]]), readout=("iteration 2 / 2",))
    svg = image_view.image_view_svg(frame)
    raster = image_view.image_view(frame)
    root = ElementTree.fromstring(svg)
    ns = "{http://www.w3.org/2000/svg}"
    assert root.get("viewBox") == f"0 0 {raster.shape[1]} {raster.shape[0]}"
    scale = raster.shape[1] / 640
    discs = [c for c in root.iter(ns + "circle") if c.get("fill", "none") != "none"]
    assert len(discs) == 2
    for i, (disc, point) in enumerate(zip(discs, track[-1])):
        x, y = float(disc.get("cx")), float(disc.get("cy"))
        assert (x, y) == tuple(np.round(point * scale))
        assert tuple(raster[int(y), int(x)]) == image_view.palette.point_color(i)  # the raster's disc there
    paths = [[tuple(map(int, p.split(","))) for p in line.get("points").split()] for line in root.iter(ns + "polyline")
             if line.get("stroke-width") == "2"]
    assert [(100 * scale, 80 * scale), (120 * scale, 100 * scale), (140 * scale, 120 * scale)] in [
        [tuple(map(float, p)) for p in path] for path in paths]
    assert "iteration 2 / 2" in [t.text for t in root.iter(ns + "text")]
    ok, jpeg = cv2.imencode(".jpeg", raster, [cv2.IMWRITE_JPEG_QUALITY, 85])
    assert ok and len(svg.encode()) < len(jpeg)
    with pytest.raises(ValueError, match="rendered background"):
        image_view.image_view_svg(image_view.ViewFrame(640, 480, (), np.zeros((0, 2)),
                                                       background=np.zeros((480, 640), np.uint8)))
