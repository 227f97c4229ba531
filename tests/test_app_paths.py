"""The web app in-process, for what time and the goal's kernel add to a lesson: the virtual link drawn, a
moving target and its path, a planned reference in the image and in 3D, the depth estimate's error, and a
tab that switches lessons without keeping any of it.

A real server and websocket tabs, as in ``test_app.py`` (whose helpers these tests reuse). Poses are read
back from the tab's scene nodes and compared with the core's run and with ``vsdemo.views``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_app import free_port, open_tab  # noqa: E402
from test_app_robots import NODE_ATOL, flange_node, node_names, scene_pose  # noqa: E402

from vsdemo import views  # noqa: E402
from vsdemo.app import App  # noqa: E402
from vsdemo.app.scene import matrix_from_wxyz_position  # noqa: E402
from vsdemo.control.helix import quintic  # noqa: E402
from vsdemo.features.virtual_links import goal_virtual_link  # noqa: E402
from vsdemo.lessons import find_lesson, load_lesson  # noqa: E402
from vsdemo.views.virtual_links import RING_SAMPLES  # noqa: E402

pytestmark = pytest.mark.filterwarnings("ignore:Queued a .* on a closed connection")
LINKS = load_lesson("virtual-links")
TRACKING = load_lesson("tracking-moving-target")
GAZE = load_lesson("gaze-tracking")
HELIX = load_lesson("helical-path-planning")
FOUR_POINTS = load_lesson("ibvs-four-points")


@pytest.fixture
def app():
    app = App(find_lesson(None), port=free_port())
    yield app
    app.stop()


@pytest.fixture
def tab(app):
    tab, session = open_tab(app)
    yield session
    tab.close()


def open_lesson(session, scenario) -> None:
    session.panel.lesson.value = scenario.title
    assert session.error is None, session.error
    assert session.base.title == scenario.title


def node_pose(handle) -> np.ndarray:
    return matrix_from_wxyz_position(np.array(handle.wxyz), np.array(handle.position))


def handle(session, name: str):
    return session.client.scene._handle_from_node_name.get(name)


def leftovers(session) -> list[str]:
    """Scene nodes of a planned path, a target path, a virtual link or a compared target (viser keeps the
    empty frame it made as their parent, ``/plan``, ...: not counted)."""
    return [name for name in node_names(session)
            if name.startswith(("/plan/", "/target_path/", "/virtual_link/", "/compare_target/"))]


# ---------------------------------------------------------------------------------------------- virtual links


def check_link_drawn(session, scenario) -> None:
    """The drawn link is the core's: one arrow (and its head) per free translation, one axis (and its ring)
    per free rotation, one label per free motion, at the core's coordinates."""
    link = goal_virtual_link(scenario)
    drawing = views.goal_virtual_link_drawing(scenario, link)
    assert link.dimension > 0 and session.panel.virtual_link.visible
    translations = handle(session, "/virtual_link/0/translations")
    rotations = handle(session, "/virtual_link/0/rotations")
    if link.translations:
        segments = np.array(translations.points)
        assert len(segments) == 5 * link.translations  # the shaft and four barbs of each arrow
        np.testing.assert_allclose(segments[:link.translations], drawing.arrows, atol=1e-6)
    else:
        assert translations is None
    if link.rotations:
        segments = np.array(rotations.points)
        assert len(segments) == link.rotations * (1 + RING_SAMPLES + 2)  # the axis, its ring and the ring's head
        np.testing.assert_allclose(segments[:link.rotations], drawing.axes, atol=1e-6)
    else:
        assert rotations is None
    labels = [name for name in node_names(session) if name.startswith("/virtual_link/0/label_")]
    assert len(labels) == link.dimension
    tags = sorted(handle(session, name).text for name in labels)
    assert tags == sorted([f"T{i + 1}" for i in range(link.translations)] +
                          [f"R{i + 1}" for i in range(link.rotations)])
    # the words of each tagged element, and the class, under the image
    assert session.link_text.visible and f"class {link.dimension}" in session.link_text.content
    for tag, words in zip(views.virtual_links.link_tags(drawing), drawing.labels):
        assert f"**{tag}**: {words}" in session.link_text.content


def test_the_virtual_links_lesson_draws_each_free_motion_and_follows_its_variants(tab):
    session = tab
    open_lesson(session, LINKS)
    assert session.panel.virtual_link.value  # a lesson about virtual links opens with them drawn
    check_link_drawn(session, session.runs[0].scenario)
    assert goal_virtual_link(session.runs[0].scenario).rotations == 3  # the centred circle: three rotations
    for name, (label, _) in LINKS.lesson.variants.items():
        session.panel.variant.value = label
        assert session.error is None
        check_link_drawn(session, LINKS.variant(name))
    # compared with another variant: the second run's link too, in its colour, unlabelled
    session.panel.variant.value = LINKS.lesson.variants["circle"][0]
    session.panel.compare_with.value = LINKS.lesson.variants["line"][0]
    session.panel.compare.value = True
    assert len(session.runs) == 2 and session.scene.links[1] is not None
    second = np.array(handle(session, "/virtual_link/1/translations").points)
    assert len(second) == 5 * goal_virtual_link(LINKS.variant("line")).translations
    assert not [n for n in node_names(session) if n.startswith("/virtual_link/1/label_")]
    session.panel.compare.value = False
    assert not [n for n in node_names(session) if n.startswith("/virtual_link/1")]
    # unticked: nothing drawn; ticked again: drawn again
    session.panel.virtual_link.value = False
    assert not [n for n in node_names(session) if n.startswith("/virtual_link/")]
    assert not session.link_text.visible
    session.panel.virtual_link.value = True
    check_link_drawn(session, session.runs[0].scenario)


def test_a_rigid_task_offers_no_virtual_link_and_other_lessons_open_without_it_drawn(tab):
    session = tab
    assert not session.panel.virtual_link.visible  # four points fix the six degrees of freedom
    assert not leftovers(session)
    open_lesson(session, load_lesson("ellipse-circle"))  # one free rotation: offered, not drawn
    assert session.panel.virtual_link.visible and not session.panel.virtual_link.value
    assert not leftovers(session)


# ---------------------------------------------------------------------------------------------- moving target


def test_the_tracking_lesson_moves_the_target_along_its_path_and_the_camera_follows_it(tab):
    session = tab
    open_lesson(session, TRACKING)
    run, scene = session.runs[0], session.scene
    wMo = run.result.series["target_pose"]  # the target's pose in the world (its start frame)
    assert scene.tracking and not scene.fixed_camera
    session.seek(0)
    target_0, camera_0, goal_0 = node_pose(scene.target_frame), node_pose(scene.cameras[0]), node_pose(scene.goal)
    np.testing.assert_allclose(target_0, np.eye(4), atol=NODE_ATOL)
    for k in (100, 350, session.last):
        session.seek(k)
        target = node_pose(scene.target_frame)
        # the target node moved by the target's own displacement, and the camera is where it sees it from
        np.testing.assert_allclose(target[:3, 3] - target_0[:3, 3], wMo[k][:3, 3] - wMo[0][:3, 3], atol=NODE_ATOL)
        np.testing.assert_allclose(target, wMo[k], atol=NODE_ATOL)
        np.testing.assert_allclose(node_pose(scene.cameras[0]), wMo[k] @ np.linalg.inv(run.result.cMo[k]),
                                   atol=NODE_ATOL)
        np.testing.assert_allclose(node_pose(scene.goal), wMo[k] @ np.linalg.inv(TRACKING.cdMo), atol=NODE_ATOL)
    assert np.linalg.norm(node_pose(scene.cameras[0])[:3, 3] - camera_0[:3, 3]) > 1.0  # it followed 1.2 m
    assert np.linalg.norm(node_pose(scene.goal)[:3, 3] - goal_0[:3, 3]) > 1.0
    # the target's whole path, drawn once per run
    path = np.array(scene.target_paths[0].points)
    np.testing.assert_allclose(path[0, 0], wMo[0][:3, 3], atol=1e-6)
    np.testing.assert_allclose(path[-1, 1], wMo[-1][:3, 3], atol=1e-6)
    # the camera path is the camera's in the world: it ends beside the target, 0.75 m in front of it
    np.testing.assert_allclose(run.path[-1], (wMo[-1] @ np.linalg.inv(run.result.cMo[-1]))[:3, 3], atol=1e-9)
    # compared with PI, the same moving target: one target stands for both runs
    session.panel.compare_with.value = TRACKING.lesson.variants["PI"][0]
    session.panel.compare.value = True
    assert len(session.runs) == 2 and scene.compare_targets == [None] and scene.target_paths[1] is None
    session.seek(300)
    second = session.runs[1]
    np.testing.assert_allclose(node_pose(scene.cameras[1]), second.result.series["target_pose"][300]
                               @ np.linalg.inv(second.result.cMo[300]), atol=NODE_ATOL)
    session.panel.compare.value = False


def test_gaze_tracking_draws_the_head_s_camera_on_its_flange_while_the_plate_swings(tab):
    session = tab
    open_lesson(session, GAZE)
    run, scene = session.runs[0], session.scene
    sMw = np.linalg.inv(GAZE.robot.wMo)  # the scene is the plate's start frame; the robot's base is there
    np.testing.assert_allclose(scene_pose(session, "/robot/0"), sMw, atol=1e-9)
    eMc = GAZE.robot.eMc
    moved = []
    for k in (0, 50, 100, session.last):
        session.seek(k)
        target = node_pose(scene.target_frame)
        np.testing.assert_allclose(target, sMw @ run.result.series["target_pose"][k], atol=NODE_ATOL)
        camera = node_pose(scene.cameras[0])
        np.testing.assert_allclose(scene_pose(session, flange_node(session)) @ eMc, camera, atol=NODE_ATOL)
        moved.append(target[:3, 3])
    assert np.ptp(np.array(moved), axis=0).max() > 0.2  # the plate swung (0.3 m either way)


# ---------------------------------------------------------------------------------------------- planned reference


def test_the_helix_lesson_draws_its_planned_camera_path_image_tracks_and_depth_error(tab):
    session = tab
    open_lesson(session, HELIX)
    run, scene = session.runs[0], session.scene
    result, plan = run.result, run.planned
    assert plan is not None and result.stop_reason == "converged"
    goal = np.linalg.inv(HELIX.cdMo)
    # 3D: the planned camera path ends at the goal camera; the run's camera follows it closely
    path = np.array(scene.plans[0][0].points)
    np.testing.assert_allclose(path[-1, 1], goal[:3, 3], atol=1e-6)
    np.testing.assert_allclose(path[0, 0], np.linalg.inv(HELIX.cMo)[:3, 3], atol=1e-6)
    np.testing.assert_allclose(plan.end, goal, atol=1e-9)
    deviation = np.linalg.norm(plan.poses[:, :3, 3] - run.path, axis=1)
    length = float(np.sum(np.linalg.norm(np.diff(run.path, axis=0), axis=1)))
    assert deviation.max() < 0.02 * length, (deviation.max(), length)  # within 2 % of its ~1 m path
    # the helix itself: the planned origin turns about the plan's axis at a constant distance (the radius)
    reference = views.time_varying.run_reference(HELIX)
    wMi = np.linalg.inv(HELIX.cMo)  # the start camera: the plan's frame i
    axis_w = wMi[:3, :3] @ reference.plan.axis
    on_axis = wMi[:3, 3] + wMi[:3, :3] @ (plan.distance * reference.plan.origin)
    offsets = plan.path - on_axis
    radial = offsets - np.outer(offsets @ axis_w, axis_w)
    np.testing.assert_allclose(np.linalg.norm(radial, axis=1), plan.distance * reference.plan.radius, rtol=1e-9)
    # the ghost of the planned camera at the frame shown
    for k in (0, 300, session.last):
        session.seek(k)
        s = quintic(result.t[k] / reference.duration)[0]
        ghost = node_pose(scene.plans[0][1])
        np.testing.assert_allclose(ghost, plan.poses[k], atol=NODE_ATOL)
        np.testing.assert_allclose(ghost[:3, 3], np.linalg.inv(HELIX.cMo)[:3, 3] + np.linalg.inv(HELIX.cMo)[:3, :3]
                                   @ (plan.distance * reference.plan.translation(s)), atol=NODE_ATOL)
    # the image: dashed planned tracks that end at s*, the desired crosses at s*(t) of the frame shown
    camera = views.overlay_camera(HELIX)
    final = camera.normalized_to_pixel(result.desired_features.reshape(-1, 2))
    for k in (0, 250, session.last):
        frame = session._view_frame(k, [k])
        assert len(frame.planned) == 1
        track = frame.planned[0][0]
        np.testing.assert_allclose(track[-1], final, atol=1e-9)
        s_star = result.features[k] - result.error[k]  # what the run regulated to at k
        np.testing.assert_allclose(frame.desired, camera.normalized_to_pixel(s_star.reshape(-1, 2)), atol=1e-9)
    assert not np.allclose(session._view_frame(0, [0]).desired, final, atol=1.0)  # s*(0) is not the goal
    # the depth estimate's error, per point, against time (the paper's Fig. 8)
    depths = session.plots.depth
    assert depths.visible and [s["label"] for s in depths.series[1:]] == ["point 1", "point 2", "point 3", "point 4"]
    session.seek(session.last)
    session.plots.show_until(session.last)
    t, *columns = depths.data
    assert len(columns) == 4 and t[-1] == pytest.approx(result.t[-1])
    assert columns[0][0] == pytest.approx(abs(HELIX.control.depth_value - result.cMo[0][2, 3]), abs=0.05)
    assert columns[0][0] > 0.3 and np.nanmin(columns[0][np.isfinite(columns[0])]) < 1e-5
    assert session.plan_text.visible and "Planned helix" in session.plan_text.content


def test_the_plain_variant_and_the_helix_variants_draw_only_their_own_plans(tab):
    session = tab
    open_lesson(session, HELIX)
    variants = HELIX.lesson.variants
    session.panel.variant.value = variants["plain"][0]
    assert session.runs[0].planned is None and not leftovers(session)
    assert not session.plots.depth.visible and not session.plan_text.visible
    assert session._view_frame(0, [0]).planned == ()
    session.panel.variant.value = variants["reverse"][0]
    assert session.runs[0].planned is not None and session.scene.plans[0] is not None
    np.testing.assert_allclose(np.array(session.scene.plans[0][0].points)[-1, 1], np.linalg.inv(HELIX.cdMo)[:3, 3],
                               atol=1e-6)
    # the planned helix against plain IBVS: one plan drawn, the plain run's none
    session.panel.compare_with.value = variants["plain"][0]
    session.panel.compare.value = True
    assert len(session.runs) == 2 and session.scene.plans[1] is None
    assert len(session._view_frame(10, [10, 10]).planned) == 1
    session.panel.compare.value = False


# ---------------------------------------------------------------------------------------------- switching lessons


def check_like_a_fresh_four_point_lesson(session) -> None:
    """Nothing of a previous lesson: no paths, links, ghosts or extra plots; target and goal where they stand."""
    assert session.base.title == FOUR_POINTS.title and session.error is None
    scene = session.scene
    assert not leftovers(session), leftovers(session)
    assert not scene.tracking and not session.runs[0].moves_target and session.runs[0].planned is None
    assert not session.plots.depth.visible and not session.plan_text.visible
    assert not session.panel.virtual_link.visible and not session.link_text.visible
    session.seek(200)
    np.testing.assert_allclose(node_pose(scene.target_frame), np.eye(4), atol=1e-9)
    np.testing.assert_allclose(node_pose(scene.goal), np.linalg.inv(FOUR_POINTS.cdMo), atol=1e-9)
    np.testing.assert_allclose(node_pose(scene.cameras[0]), np.linalg.inv(session.runs[0].result.cMo[200]),
                               atol=NODE_ATOL)
    frame = session._view_frame(200, [200])
    assert frame.planned == ()
    np.testing.assert_allclose(frame.desired, session.runs[0].desired_track)


def test_switching_lessons_in_one_tab_leaves_nothing_behind(tab):
    session = tab
    for lesson in (TRACKING, HELIX, LINKS, GAZE):
        open_lesson(session, lesson)
        session.seek(session.last)  # the target moved away, the ghost at the goal
        assert leftovers(session)   # each of these draws something of its own
        open_lesson(session, FOUR_POINTS)
        check_like_a_fresh_four_point_lesson(session)
    open_lesson(session, TRACKING)  # and back: the moving target is drawn again
    assert session.scene.tracking and session.scene.target_paths[0] is not None
