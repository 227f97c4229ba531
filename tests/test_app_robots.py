"""The web app with robots, in-process: the robot drawn from its URDF, its joints and commands plotted,
the lesson's variants compared, and a Setup that keeps a robot lesson runnable.

A real server and websocket tabs, as in ``test_app.py`` (whose helpers these tests reuse). Every pose
checked here is read back from the tab's scene nodes and compared with the core's run: the robot's
flange, composed from the scene graph that ``viser.extras.ViserUrdf`` built, must be where the run's
camera (or, eye-to-hand, its target) is.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_app import free_port, open_tab, wait_for  # noqa: E402

from vsdemo.app import App  # noqa: E402
from vsdemo.app.panel import FEATURES, LESSON_RUN, Setup, scenario_for  # noqa: E402
from vsdemo.app.plots import VELOCITY_LABELS  # noqa: E402
from vsdemo.app.scene import matrix_from_wxyz_position  # noqa: E402
from vsdemo.lessons import find_lesson, load_lesson  # noqa: E402
from vsdemo.scenario import load_scenario  # noqa: E402
from vsdemo.sim import simulate  # noqa: E402
from vsdemo.views import world_poses  # noqa: E402
from vsdemo.views.robots import mounted_poses, robot_drawing  # noqa: E402

pytestmark = pytest.mark.filterwarnings("ignore:Queued a .* on a closed connection")
#: poses read back from scene nodes: viser skips a pose update within np.allclose of the old one (rtol 1e-5),
#: so a node that moves by less than that per frame lags by up to ~1e-5 of its value
NODE_ATOL = 1e-4
PAN_TILT = load_lesson("pan-tilt")
SCARA = load_lesson("scara-four-schemes")
VARIANTS = {name: label for name, (label, _) in SCARA.lesson.variants.items()}


@pytest.fixture
def app():
    app = App(find_lesson(None), port=free_port())
    yield app
    app.stop()


def node_names(session) -> list[str]:
    return list(session.client.scene._handle_from_node_name)


def scene_pose(session, name: str) -> np.ndarray:
    """The world pose of a scene node: its own pose composed with every ancestor's that has a handle."""
    handles = session.client.scene._handle_from_node_name
    parts = name.strip("/").split("/")
    pose = np.eye(4)
    for i in range(1, len(parts) + 1):
        handle = handles.get("/" + "/".join(parts[:i]))
        if handle is not None:
            pose = pose @ matrix_from_wxyz_position(np.array(handle.wxyz), np.array(handle.position))
    return pose


def flange_node(session, r: int = 0) -> str:
    return next(n for n in node_names(session) if n.startswith(f"/robot/{r}/visual/") and n.endswith("/flange"))


def link_poses(session, r: int = 0) -> dict[str, np.ndarray]:
    view = session.robots.views[r]
    return {frame.name: matrix_from_wxyz_position(np.array(frame.wxyz), np.array(frame.position))
            for frame in view.urdf._joint_frames}


def joint_curves(plot) -> list[str]:
    """The joint plot's position curves (the series that are not time and not a limit)."""
    return [s["label"] for s in plot.series[1:] if not s["label"].endswith((" min", " max"))]


@pytest.mark.parametrize("lesson", [PAN_TILT, SCARA], ids=["pan-tilt", "scara"])
def test_a_robot_lesson_draws_its_robot_moves_it_with_the_frame_and_plays_to_the_end(app, lesson):
    tab, session = open_tab(app)
    try:
        session.panel.lesson.value = lesson.title
        assert session.error is None
        run = session.runs[0]
        drawing = run.robot
        assert drawing is not None
        n = drawing.dof
        assert drawing.joints.shape == (run.result.iterations + 1, n)
        # the robot's nodes exist: a base frame at the core's base pose, the links from the URDF under it
        names = node_names(session)
        assert "/robot/0" in names and "/robot_floor" in names
        assert sum(name.startswith("/robot/0/visual/") for name in names) >= n + 1
        np.testing.assert_allclose(scene_pose(session, "/robot/0"), drawing.base_pose, atol=1e-9)
        assert not session.scene.world_floor.visible  # the robot stands on its own floor

        session.seek(0)
        at_start = link_poses(session)
        flange = scene_pose(session, flange_node(session))
        camera = matrix_from_wxyz_position(np.array(session.scene.cameras[0].wxyz),
                                           np.array(session.scene.cameras[0].position))
        eMc = run.scenario.robot.eMc
        np.testing.assert_allclose(flange @ eMc, camera, atol=NODE_ATOL)  # the drawn flange carries the camera

        session.play()
        wait_for(lambda: not session.playing, timeout=60, what="the end of the playback")
        assert session.k == session.last == run.result.iterations
        at_end = link_poses(session)
        moved = [name for name in at_start if not np.allclose(at_start[name], at_end[name], atol=1e-9)]
        assert len(moved) >= min(n, 2), moved  # the joints moved with the frames
        np.testing.assert_allclose(session.robots.views[0].shown, drawing.joints[-1])
        assert session.robots.views[0].poses is not None  # played from the core's joint transforms
        camera = matrix_from_wxyz_position(np.array(session.scene.cameras[0].wxyz),
                                           np.array(session.scene.cameras[0].position))
        np.testing.assert_allclose(scene_pose(session, flange_node(session)) @ eMc, camera, atol=NODE_ATOL)

        # the plots: one command curve per joint, named and with units; one position curve per joint
        command = [s["label"] for s in session.plots.velocity.series[1:]]
        assert len(command) == n and command[0].startswith(run.result.command_labels[0])
        assert all(label.endswith(("(rad/s)", "(m/s)")) for label in command)
        assert session.plots.velocity.title.startswith("Joint velocities")
        # the joint plots: the revolute joints in degrees, the prismatic ones in metres on a plot of their own
        assert session.plots.joints.visible and session.plots.joints_m.visible == ("m" in drawing.units)
        for unit, plot in session.plots.joint_plots.items():
            inside = [j for j, u in enumerate(drawing.units) if u == unit]
            if not inside:
                continue
            assert joint_curves(plot) == [f"{drawing.joint_names[j]} ({unit})" for j in inside]
            data, m = plot.data, len(inside)
            assert len(data) == 1 + 3 * m
            np.testing.assert_allclose(data[1][-1], drawing.shown_joints[-1, inside[0]])
            lower, upper = drawing.shown_limits
            np.testing.assert_allclose([data[1 + m][0], data[2 + m][0]], [lower[inside[0]], upper[inside[0]]])
        assert "✖" not in session.panel.status.content

        # the robot moves during the playback, not only at its end: the frame due halfway through, drawn at the
        # time it is due on the playback's clock (held: the server's player waits, and draws nothing meanwhile)
        half = run.result.iterations // 2
        assert not np.allclose(drawing.joints[half], drawing.joints[0])
        assert not np.allclose(drawing.joints[half], drawing.joints[-1])
        with session.lock:
            session.play()  # from the start again: the playback's clock starts now
            anchored, _ = session._anchor
            assert session.play_frame(anchored + (half + 0.5) * run.result.dt / session.speed)
            assert session.k == half
            np.testing.assert_allclose(session.robots.views[0].shown, drawing.joints[half])
            np.testing.assert_allclose(scene_pose(session, flange_node(session)) @ eMc,
                                       matrix_from_wxyz_position(np.array(session.scene.cameras[0].wxyz),
                                                                 np.array(session.scene.cameras[0].position)),
                                       atol=NODE_ATOL)
            session.pause()
    finally:
        tab.close()


def test_playback_puts_every_joint_frame_where_viser_urdf_update_cfg_puts_it(app):
    """The playback path (the core's joint transforms, set on ViserUrdf's joint frames) against ViserUrdf's
    own forward kinematics (yourdfpy, as update_cfg runs it) at several frames of both robot lessons."""
    tab, session = open_tab(app)
    try:
        for lesson in (SCARA, PAN_TILT):
            session.panel.lesson.value = lesson.title
            view, drawing = session.robots.views[0], session.runs[0].robot
            assert view.poses is not None  # the fast path is the one playing
            urdf = view.urdf._urdf
            for f in (0, 7, drawing.frames // 2, drawing.frames - 1):
                session.seek(f)
                urdf.update_cfg(drawing.configuration(f))
                for joint, frame in zip(view.urdf._joint_map_values, view.urdf._joint_frames):
                    expected = urdf.get_transform(joint.child, joint.parent)
                    shown = matrix_from_wxyz_position(np.array(frame.wxyz), np.array(frame.position))
                    np.testing.assert_allclose(shown, expected, atol=NODE_ATOL)
            np.testing.assert_allclose(drawing.joint_poses[-1, 0], urdf.get_transform(
                view.urdf._joint_map_values[0].child, view.urdf._joint_map_values[0].parent), atol=1e-12)
    finally:
        tab.close()


def test_the_scara_joint_plot_shows_the_quill_in_metres_and_the_revolute_joints_in_degrees(app):
    tab, session = open_tab(app)
    try:
        session.panel.lesson.value = SCARA.title
        drawing = session.runs[0].robot
        assert drawing.units == ("deg", "deg", "m", "deg")
        angles = {s["label"]: s for s in session.plots.joints.series[1:]}
        metres = {s["label"]: s for s in session.plots.joints_m.series[1:]}
        assert set(joint_curves(session.plots.joints_m)) == {"joint3 (m)"} and metres["joint3 (m)"]["scale"] == "m"
        assert "joint3 (m)" not in angles and angles["joint1 (deg)"]["scale"] == "deg"
        low, high = session.plots.joints_m.scales["m"]["range"]
        assert low < 0.0 and high > 0.6  # the quill's stroke, [0, 0.6] m, with a margin
        low, high = session.plots.joints.scales["deg"]["range"]
        assert low < -360.0 and high > 360.0  # the wrist's +-360 deg
        # one unit per axis, on each plot
        assert [a.get("scale") for a in session.plots.joints.axes[1:]] == ["deg"]
        assert [a.get("scale") for a in session.plots.joints_m.axes[1:]] == ["m"]
    finally:
        tab.close()


def test_switching_from_the_scara_to_a_free_camera_lesson_removes_the_robot(app):
    tab, session = open_tab(app)
    try:
        free = load_lesson("ibvs-four-points")
        velocity_title = session.plots.velocity.title
        velocity_labels = [s["label"] for s in session.plots.velocity.series]
        velocity_axes = session.plots.velocity.axes
        session.panel.lesson.value = SCARA.title
        assert any(name.startswith("/robot") for name in node_names(session))
        session.panel.lesson.value = free.title
        assert session.error is None and session.runs[0].robot is None
        assert not [name for name in node_names(session) if name.startswith("/robot")]
        assert not session.robots.drawn and session.scene.world_floor.visible
        assert not session.plots.joints.visible and not session.plots.command_second.visible
        # the free camera's plots exactly as before the robot lesson
        assert session.plots.velocity.title == velocity_title == "Camera translation v (m/s)"
        assert session.plots.rotation.visible and session.plots.rotation.title == "Camera rotation ω (rad/s)"
        assert [s["label"] for s in session.plots.velocity.series] == velocity_labels == ["t (s)", *VELOCITY_LABELS]
        assert session.plots.velocity.axes == velocity_axes and velocity_axes[1]["label"] == "v (m/s)"
        assert not session.panel.variant.visible
        assert session.panel.features.options != (FEATURES["points"],)
    finally:
        tab.close()


def test_compare_two_scara_variants_runs_both_schemes_with_two_robots_and_their_torques(app):
    tab, session = open_tab(app)
    try:
        session.panel.lesson.value = SCARA.title
        assert session.panel.variant.visible
        assert session.panel.variant.options == (LESSON_RUN, *VARIANTS.values())
        # the lesson's own run is D (the variant that changes nothing): the legend says so, not its law
        assert SCARA.lesson.own_variant == "D" and session.runs[0].label == VARIANTS["D"]
        session.panel.gain.value = 2.0  # the Setup folder changed: no longer D as the lesson sets it
        assert session.runs[0].label == "IBVS, L-hat current"
        session.panel.gain.value = float(SCARA.control.gain)
        assert session.runs[0].label == VARIANTS["D"]
        assert tuple(session.panel.compare_with.options[:len(VARIANTS)]) == tuple(VARIANTS.values())
        session.panel.variant.value = VARIANTS["A"]
        assert session.error is None
        assert session.runs[0].label == VARIANTS["A"]
        # the Setup folder keeps A's diagonal gains: the run is the variant's own
        assert (session.runs[0].result.stop_reason, session.runs[0].result.iterations) == ("converged", 316)
        assert session.panel.gain_diagonal.visible and not session.panel.gain.visible
        assert session.panel.gain_type.disabled  # a torque law: no adaptive gain
        session.panel.compare_with.value = VARIANTS["C"]
        session.panel.compare.value = True
        first, second = session.runs
        assert (first.label, second.label) == (VARIANTS["A"], VARIANTS["C"])
        assert [(r.result.stop_reason, r.result.iterations) for r in session.runs] == [("converged", 316),
                                                                                   ("converged", 371)]
        np.testing.assert_allclose(first.result.cMo[0], second.result.cMo[0], atol=1e-9)  # the same start
        assert second.robot is not None and session.robots.views[1] is not None
        assert any(name.startswith("/robot/1/visual/") for name in node_names(session))
        # both runs' torques in one plot, four joints each, the second dashed
        labels = [s["label"] for s in session.plots.velocity.series[1:]]
        assert len(labels) == 8 and labels[0] == "u_joint1 (N m) ①" and labels[6] == "u_joint3 (N) ②"
        assert session.plots.velocity.title.startswith("Joint torques u (N m, N)")
        assert not session.plots.command_second.visible
        assert len(joint_curves(session.plots.joints)) == 6 and len(joint_curves(session.plots.joints_m)) == 2
        session.seek(200)
        t, *columns = session.plots.velocity.data
        np.testing.assert_allclose(columns[0][-1], first.result.command[min(199, len(first.result.command) - 1), 0])
        # the second robot moves with its own run
        before = link_poses(session, 1)
        session.seek(360)
        after = link_poses(session, 1)
        assert any(not np.allclose(before[k], after[k]) for k in before)
        camera = matrix_from_wxyz_position(np.array(session.scene.cameras[1].wxyz),
                                           np.array(session.scene.cameras[1].position))
        np.testing.assert_allclose(scene_pose(session, flange_node(session, 1)), camera, atol=NODE_ATOL)
        # torques beside joint velocities: each kind of command in a plot of its own
        session.panel.compare_with.value = VARIANTS["D"]
        assert session.plots.command_second.visible
        assert session.plots.command_second.title.startswith("Joint velocities")
        assert len(session.plots.command_second.series) == 1 + 4 and len(session.plots.velocity.series) == 1 + 4
        # the lesson's own run again, compared with the picked variant
        session.panel.variant.value = LESSON_RUN
        assert session.runs[0].label == VARIANTS["D"] and session.runs[0].result.iterations == 262  # D: its own run
        assert session.runs[1].label.startswith(VARIANTS["D"])
    finally:
        tab.close()


def test_every_scara_variant_runs_through_the_setup_folder_as_the_lesson_sets_it():
    for name in VARIANTS:
        variant = SCARA.variant(name)
        direct = simulate(variant)
        through = simulate(scenario_for(variant, Setup.from_scenario(variant), None))
        assert (through.stop_reason, through.iterations) == (direct.stop_reason, direct.iterations), name


def test_a_robot_setup_offers_what_the_task_takes_and_says_why_a_change_cannot_apply(app):
    tab, session = open_tab(app)
    try:
        session.panel.lesson.value = SCARA.title
        assert session.panel.features.options == (FEATURES["points"],)  # the task selects P1 and P2
        session.panel.law.value = "PBVS (position-based)"  # the points belong to IBVS: they go, as in B
        assert session.error is None and session.runs[0].scenario.control.law == "pbvs"
        assert session.runs[0].scenario.task_points is None
        session.panel.law.value = "IBVS (image-based)"
        assert session.error is None and session.runs[0].result.iterations == 262

        session.panel.variant.value = VARIANTS["B"]
        assert session.panel.gain_diagonal.value == "1, 1, 1, 2, 2, 2"
        assert session.runs[0].result.iterations == 240
        session.panel.gain_diagonal.value = "one, two"
        assert "Gain diagonal" in session.error and session.runs[0].result.iterations == 240
        session.panel.gain_diagonal.value = "2, 2, 2, 4, 4, 4"
        assert session.error is None
        assert session.runs[0].scenario.control.gain_matrix == (2.0, 2.0, 2.0, 4.0, 4.0, 4.0)
        assert session.runs[0].label == VARIANTS["B"] + " (Setup changed)"

        session.panel.variant.value = VARIANTS["C"]  # a torque law with one K_P: the slider, named so
        assert session.panel.gain.visible and session.panel.gain.label == "Gain K_P (PD law)"
        assert session.panel.gain.value == 300.0 and session.panel.gain.max >= 600.0
        assert session.panel.gain_type.disabled and session.runs[0].result.iterations == 371

        session.panel.variant.value = VARIANTS["C-held"]  # the torque held for 40 ms: a joint limit, in words
        assert session.runs[0].result.stop_reason == "joint_limit"
        session.seek(session.last)
        assert "stopped at a joint limit" in session.panel.status.content
        quill = session.runs[0].robot.joint_names.index("joint3")
        curve = session.plots.joints_m.data[1]  # the quill, the prismatic joints' plot's one curve
        lower = session.runs[0].robot.shown_limits[0][quill]
        assert np.min(curve[np.isfinite(curve)]) == pytest.approx(lower, abs=0.01)  # the quill at its top end

        session.panel.variant.value = VARIANTS["A"]
        assert session.panel.gain_diagonal.visible and not session.panel.gain.visible
        kept = session.runs[0].result
        session.panel.law.value = "IBVS (image-based)"  # A's six gains do not fit the 8 rows of four image points
        assert session.error is not None and "has 6 entries" in session.error, session.error
        status = session.panel.status.content
        assert "has 6 entries" in status and "/work" not in status and str(Path.cwd()) not in status
        assert ".toml" not in session.error  # no file path in front of the students
        assert session.runs[0].result is kept  # the last valid run stays
    finally:
        tab.close()


def test_dragging_the_start_in_a_robot_lesson_replaces_the_start_joints_or_says_why_it_cannot(app):
    tab, session = open_tab(app)
    try:
        session.panel.lesson.value = PAN_TILT.title
        kept = session.runs[0].result
        gizmo = session.scene.start
        # the head only turns the camera: a start 10 cm away cannot be reached
        session._start_moved(np.array(gizmo.wxyz), np.array(gizmo.position) + (0.1, 0.0, 0.0), "update")
        assert session.error is not None and "cannot put the camera there" in session.error
        assert "start.cMo" in session.panel.status.content and "Traceback" not in session.panel.status.content
        assert session.runs[0].result is kept
        # a start turned in place (5 degrees of pan) can be reached: the run starts there
        wMg = matrix_from_wxyz_position(np.array(gizmo.wxyz), np.array(gizmo.position))
        c, s_ = np.cos(np.radians(5.0)), np.sin(np.radians(5.0))
        up = session.runs[0].robot.up
        K = np.array([[0, -up[2], up[1]], [up[2], 0, -up[0]], [-up[1], up[0], 0]])
        turn = np.eye(4)
        turn[:3, :3] = np.eye(3) + s_ * K + (1 - c) * K @ K  # about the pan axis, through the optical centre
        moved = wMg.copy()
        moved[:3, :3] = turn[:3, :3] @ wMg[:3, :3]
        from vsdemo.app.scene import wxyz_position

        session._start_moved(*wxyz_position(moved), "update")
        assert session.error is None, session.error
        run = session.runs[0]
        assert run.scenario.robot.q_start is None and "q_start" not in run.scenario.raw["robot"]
        np.testing.assert_allclose(run.result.oMc[0], moved, atol=NODE_ATOL)  # the camera relative to the target
        assert abs(np.degrees(run.result.joints[0, 0] - kept.joints[0, 0])) == pytest.approx(5.0, abs=1e-3)
        assert run.result.converged

        session.panel.lesson.value = SCARA.title  # the SCARA reaches a start 3 cm aside, elbow on the same side
        gizmo = session.scene.start
        position = np.array(gizmo.position) + (0.03, 0.0, 0.0)
        session._start_moved(np.array(gizmo.wxyz), position, "update")
        assert session.error is None, session.error
        np.testing.assert_allclose(session.runs[0].result.camera_path[0], position, atol=NODE_ATOL)
        assert session.runs[0].result.converged
    finally:
        tab.close()


def eye_to_hand_scara() -> dict:
    """The SCARA carrying a square under its flange, seen by a camera fixed below it, looking up."""
    return {"title": "SCARA, eye-to-hand", "camera": {"mount": "eye_to_hand"},
            "target": {"kind": "square", "size": 0.2},
            "control": {"law": "ibvs", "gain": 1.0, "dt": 0.04, "max_iterations": 600, "tolerance": 1e-5},
            "robot": {"model": "scara", "wMc": [1.0, 1.0, 0.2, 0.0, 0.0, 0.0],
                      "q_start": [5.0, 85.0, 0.3, -40.0], "q_goal": [0.0, 90.0, 0.4, -30.0]}}


def test_an_eye_to_hand_robot_carries_the_moving_target_and_the_camera_stays(app):
    scenario = load_scenario(eye_to_hand_scara())
    result = simulate(scenario)
    drawing = robot_drawing(scenario, result)
    assert drawing.carries == "target"
    _, wMo = world_poses(scenario, result.cMo)
    np.testing.assert_allclose(mounted_poses(scenario, drawing), wMo, atol=1e-9)  # the flange is the target

    tab, session = open_tab(app)
    try:
        with session.lock:
            session._open(scenario, session.lesson_path)
        assert session.error is None and session.scene.fixed_camera
        np.testing.assert_allclose(scene_pose(session, "/robot/0"), drawing.base_pose, atol=1e-9)
        for k in (0, session.last // 2, session.last):
            session.seek(k)
            target = scene_pose(session, "/target")
            np.testing.assert_allclose(scene_pose(session, flange_node(session)), target, atol=NODE_ATOL)
        np.testing.assert_allclose(session.scene.cameras[0].position, np.linalg.inv(scenario.cdMo)[:3, 3], atol=1e-9)
        np.testing.assert_allclose(scene_pose(session, "/target"), np.eye(4), atol=1e-4)  # at its goal
    finally:
        tab.close()


def test_a_robot_lesson_is_framed_on_what_moves():
    """The teacher's walk: the SCARA's camera paths (0.17 to 0.42 m) were lost beside its 1.5 m arm in the
    default view. The view now looks mostly at the task (the flange's and the camera's paths, the target, the
    cameras) from a distance set by the task, and keeps at least half of the robot in its reach."""
    import vsdemo
    from vsdemo.lessons import load_lesson
    from vsdemo.views.robots import joint_origins, robot_drawing, robot_viewpoint
    from vsdemo.views.poses import world_poses

    scenario = load_lesson("scara-four-schemes")
    result = vsdemo.simulate(scenario)
    drawing = robot_drawing(scenario, result)
    path = world_poses(scenario, result.cMo)[0][:, :3, 3]  # the camera's path in the scene
    position, look_at, up = robot_viewpoint(scenario, drawing, path=path)
    robot = np.vstack([joint_origins(scenario, drawing, 0), joint_origins(scenario, drawing, drawing.frames - 1)])
    robot_centre = 0.5 * (robot.min(axis=0) + robot.max(axis=0))
    task = np.vstack([drawing.flange[:, :3, 3], path])
    task_centre = 0.5 * (task.min(axis=0) + task.max(axis=0))
    # nearer the task than the robot's middle, and nearer than the whole robot's framing (2.8 of its radius)
    assert np.linalg.norm(look_at - task_centre) < np.linalg.norm(look_at - robot_centre)
    robot_radius = float(np.linalg.norm(robot - robot_centre, axis=1).max())
    assert np.linalg.norm(position - look_at) < 2.8 * robot_radius
