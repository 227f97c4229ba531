"""Robots from their URDF (pinocchio): dynamics against closed forms and physics, Jacobians against finite
differences, the pan-tilt law against the course's closed form, the notes' SCARA comparison against the
lesson's text, joint limits, and the bad input a robot scenario can hold."""

import json
import math
import os
import re
import subprocess
import sys
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pinocchio")

import vsdemo  # noqa: E402
from vsdemo.geometry import inverse, log_se3, pose_from_vector  # noqa: E402
from vsdemo.robots.arm import ArmState, VelocityArm, integrate  # noqa: E402
from vsdemo.robots.model import ROBOTS_FOLDER, RobotModel  # noqa: E402
from vsdemo.robots.pan_tilt import course_law, course_law_difference  # noqa: E402
from vsdemo.scenario import ScenarioError  # noqa: E402
from vsdemo.sim import figures  # noqa: E402
from vsdemo.sim.loop import Simulation  # noqa: E402
from vsdemo.status import summary  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
LESSONS = ROOT / "lessons"
SCARA_LESSON = LESSONS / "scara-four-schemes.toml"
PAN_TILT_LESSON = LESSONS / "pan-tilt.toml"


def random_configurations(robot, n, seed):
    rng = np.random.default_rng(seed)
    lo, hi = robot.limits.lower, robot.limits.upper
    return [lo + (hi - lo) * (0.1 + 0.8 * rng.random(robot.dof)) for _ in range(n)]


# --------------------------------------------------------------------------- dynamics

def scara_link_parameters():
    """Masses, centre-of-mass distances, vertical inertias and lengths of the SCARA, read from its URDF text
    (not from pinocchio), and the reflected inertia of the wrist."""
    root = ElementTree.parse(ROBOTS_FOLDER / "scara.urdf").getroot()
    links = {}
    for link in root.iter("link"):
        inertial = link.find("inertial")
        if inertial is not None:
            links[link.get("name")] = (float(inertial.find("mass").get("value")),
                                       float(inertial.find("origin").get("xyz").split()[0]),
                                       float(inertial.find("inertia").get("izz")))
    joints = {j.get("name"): j for j in root.iter("joint")}
    a1 = float(joints["joint2"].find("origin").get("xyz").split()[0])
    a2 = float(joints["joint3"].find("origin").get("xyz").split()[0])
    return links, a1, a2


def two_link_model(q2, q1_dot, q2_dot):
    """The closed-form dynamic model of a two-link planar arm (Siciliano et al., "Robotics", eq. 7.82), with
    the quill and the wrist as a point mass plus their vertical inertia at the tip of link 2."""
    links, a1, a2 = scara_link_parameters()
    m1, l1, I1 = links["link1"]
    m2, l2, I2 = links["link2"]
    m_tip = links["link3"][0] + links["link4"][0]
    I_tip = links["link3"][2] + links["link4"][2]
    c2, s2 = math.cos(q2), math.sin(q2)
    b11 = I1 + m1 * l1 ** 2 + I2 + m2 * (a1 ** 2 + l2 ** 2 + 2 * a1 * l2 * c2) + I_tip + m_tip * (
        a1 ** 2 + a2 ** 2 + 2 * a1 * a2 * c2)
    b12 = I2 + m2 * (l2 ** 2 + a1 * l2 * c2) + I_tip + m_tip * (a2 ** 2 + a1 * a2 * c2)
    b22 = I2 + m2 * l2 ** 2 + I_tip + m_tip * a2 ** 2
    h = -(m2 * a1 * l2 + m_tip * a1 * a2) * s2
    B = np.array([[b11, b12], [b12, b22]])
    C = np.array([[h * q2_dot, h * (q1_dot + q2_dot)], [-h * q1_dot, 0.0]])
    return B, C


def test_the_first_two_scara_links_agree_with_the_closed_form_two_link_arm():
    scara = RobotModel.load("scara")
    rng = np.random.default_rng(3)
    for q in random_configurations(scara, 20, 1):
        v = rng.normal(size=4)
        B, C = two_link_model(q[1], v[0], v[1])
        np.testing.assert_allclose(scara.mass_matrix(q)[:2, :2], B, rtol=0, atol=1e-9)
        np.testing.assert_allclose(scara.coriolis_matrix(q, v)[:2, :2], C, rtol=0, atol=1e-9)
        g = scara.gravity(q)  # vertical axes: gravity acts on the quill only, as (m3 + m4) g along its axis
        links, _, _ = scara_link_parameters()
        np.testing.assert_allclose(g, [0.0, 0.0, -(links["link3"][0] + links["link4"][0]) * 9.81, 0.0],
                                   atol=1e-9)


def test_mass_matrix_is_symmetric_positive_and_carries_the_reflected_rotor_inertias():
    scara = RobotModel.load("scara")
    q = random_configurations(scara, 1, 2)[0]
    B = scara.mass_matrix(q)
    assert np.array_equal(B, B.T) and np.linalg.eigvalsh(B).min() > 0
    links, _, _ = scara_link_parameters()
    # the wrist: its own vertical inertia plus the 0.5 kg m^2 of its geared motor (<vsdemo:armature>)
    assert B[3, 3] == pytest.approx(links["link4"][2] + 0.5, abs=1e-12)


@pytest.mark.parametrize("name", ["scara", "ur5", "panda"])
def test_without_torque_or_friction_the_energy_stays_constant(name):
    robot = RobotModel.load(name)
    robot.damping[:] = 0.0
    q = random_configurations(robot, 1, 5)[0]
    v = np.random.default_rng(6).normal(scale=0.5, size=robot.dof)
    E0 = robot.energy(q, v)
    drift = {}
    for step in (2e-3, 1e-3):
        end = integrate(robot, ArmState(q, v), np.zeros(robot.dof), 0.5, step)
        drift[step] = abs(robot.energy(end.q, end.v) - E0) / abs(E0)
        assert np.abs(end.q - q).max() > 0.05  # it did move
    assert drift[1e-3] < 1e-6
    # to integration accuracy: RK4's error falls as the step's fourth power (2^4 = 16 per halving; measured
    # 20 for the UR5 and the Panda; the SCARA's is at rounding level already)
    assert drift[1e-3] < drift[2e-3] / 8 or drift[2e-3] < 1e-13


@pytest.mark.parametrize("name", ["scara", "ur5", "panda"])
def test_gravity_compensation_alone_holds_any_pose_still(name):
    robot = RobotModel.load(name)
    for q in random_configurations(robot, 5, 7):
        end = integrate(robot, ArmState(q, np.zeros(robot.dof)), lambda q_, v_: robot.gravity(q_), 1.0, 1e-3)
        assert np.abs(end.q - q).max() < 1e-10 and np.abs(end.v).max() < 1e-10
        # and without it, the arm falls (except the SCARA's joints that gravity does not act on)
        fallen = integrate(robot, ArmState(q, np.zeros(robot.dof)), np.zeros(robot.dof), 0.2, 1e-3)
        assert np.abs(fallen.q - q).max() > 1e-3


# --------------------------------------------------------------------------- Jacobians

def camera_twist_by_finite_differences(platform, q, dq, h=1e-6):
    """The camera twist (relative to the target, camera frame) of the joint motion dq, numerically:
    cMo(q + h dq) = exp(-v h) cMo(q)."""
    cMo, moved = platform.camera_pose(q), platform.camera_pose(q + h * dq)
    return log_se3(cMo @ inverse(moved)) / h


@pytest.mark.parametrize("name,eye_to_hand", [("scara", False), ("ur5", False), ("panda", False),
                                              ("ur5", True), ("pan_tilt", False)])
def test_the_platform_jacobian_is_the_derivative_of_the_camera_pose(name, eye_to_hand):
    robot = RobotModel.load(name)
    mounted = pose_from_vector([0.02, -0.03, 0.05, 10.0, -20.0, 30.0])   # a hand-eye transform that is not I
    fixed = pose_from_vector([0.4, 0.1, 0.3, 120.0, 20.0, -10.0])
    platform = VelocityArm(robot, mounted, fixed, eye_to_hand=eye_to_hand)
    rng = np.random.default_rng(11)
    for q in random_configurations(robot, 5, 12):
        dq = rng.normal(size=robot.dof)
        np.testing.assert_allclose(platform.jacobian(q) @ dq, camera_twist_by_finite_differences(platform, q, dq),
                                   atol=2e-5)


def test_inverse_kinematics_finds_a_start_and_refuses_one_out_of_reach():
    robot = RobotModel.load("ur5")
    platform = VelocityArm(robot, np.eye(4), pose_from_vector([0.4, 0.2, 0.1, 180.0, 0.0, 0.0]))
    q = random_configurations(robot, 1, 21)[0]
    cMo = platform.camera_pose(q)
    found = platform.start_positions(cMo)
    np.testing.assert_allclose(platform.camera_pose(found), cMo, atol=1e-9)
    far = cMo.copy()
    far[2, 3] += 3.0  # the target 3 m farther than the arm reaches
    with pytest.raises(ValueError, match="cannot put the camera there"):
        platform.start_positions(far)


# --------------------------------------------------------------------------- pan-tilt

def test_pan_tilt_general_law_equals_the_course_closed_form_at_home():
    base = vsdemo.load_scenario(PAN_TILT_LESSON)
    for y, z in ((0.3, 0.2), (-0.4, 0.1), (0.05, -0.3), (0.0, 0.25)):
        scenario = base.with_overrides({"robot.q_start": [0.0, 0.0], "robot.q_goal": None,
                                        "goal.cdMo": [0.0, 0.0, 2.0, 0.0, 0.0, 0.0],   # s* = 0
                                        "robot.wMo": [2.0, y, 0.3 + z, -69.2820323, 69.2820323, -69.2820323],
                                        "control.max_iterations": 1})
        result = vsdemo.simulate(scenario)
        s, twist = result.features[0], result.velocity[0]
        assert np.abs(s).max() > 0.02
        np.testing.assert_allclose(twist[3:5], course_law(s, scenario.control.gain), rtol=0, atol=1e-12)
        assert np.abs(twist[:3]).max() < 1e-12 and abs(twist[5]) < 1e-12  # rotations about x and y only


def test_pan_tilt_lesson_numbers():
    scenario = vsdemo.load_scenario(PAN_TILT_LESSON)
    result = vsdemo.simulate(scenario)
    text = " ".join(scenario.lesson.text.split())
    assert result.stop_reason == "converged" and f"converges after {result.iterations} iterations" in text
    assert f"({result.time:.2f} s" in text
    assert f"‖s₀‖ = {result.error_norm[0]:.3f}" in text
    steps = math.log(result.error_norm[0] / scenario.control.tolerance) / -math.log(1 - scenario.control.gain *
                                                                                    scenario.control.dt)
    assert f"= {steps:.1f}" in text and result.iterations == math.ceil(steps)
    difference = course_law_difference(result.features[0], result.velocity[0], scenario.control.gain)
    assert f"**{100 * difference:.1f} %**" in text
    pixel = result.image_points[0, 0]
    assert f"pixel ({pixel[0]:.0f}, {pixel[1]:.0f})" in text
    assert result.in_view.min() == result.n_points  # the point never leaves the image
    lim = RobotModel.load("pan_tilt").limits
    assert ((result.joints >= lim.lower) & (result.joints <= lim.upper)).all()


# --------------------------------------------------------------------------- the SCARA comparison (notes 000)

@pytest.fixture(scope="module")
def schemes():
    base = vsdemo.load_scenario(SCARA_LESSON)
    return base, {name: vsdemo.simulate(base.variant(name)) for name in base.lesson.variants}


def test_scara_lesson_uses_the_notes_numbers(schemes):
    base, results = schemes
    d = results["D"]
    np.testing.assert_allclose(d.desired_features, [-0.1667, 0.1667, -0.0833, 0.0223], atol=5e-5)
    sim = Simulation(base)
    wMe0 = sim.platform.robot.flange_pose(sim.parts.start_state)  # the camera's pose: eMc = I
    np.testing.assert_allclose(wMe0[:3, 3], [1.0, 1.0, 1.0], atol=1e-9)         # x_c(0) = [1 1 1 pi/4]
    assert math.atan2(wMe0[1, 0], wMe0[0, 0]) == pytest.approx(math.pi / 4, abs=1e-9)
    assert wMe0[2, 2] == pytest.approx(-1.0)                                     # looking down


def test_all_four_schemes_converge_to_x_do(schemes):
    _, results = schemes
    for name in "ABCD":
        r = results[name]
        assert r.stop_reason == "converged", name
        translation, rotation = r.final_pose_error
        assert translation < 1e-3 and rotation < 0.1, name
        # the object in the camera at x_do = [-0.1 0.1 0.6 -pi/3]
        np.testing.assert_allclose(r.final_cMo[:3, 3], [-0.1, 0.1, 0.6], atol=1e-3)
        assert math.degrees(math.atan2(r.final_cMo[1, 0], r.final_cMo[0, 0])) == pytest.approx(-60.0, abs=0.1)


def test_scheme_b_camera_follows_the_segment_and_scheme_d_image_points_nearly_straight_lines(schemes):
    _, results = schemes
    assert figures.straight_line_deviation(results["B"]) < 0.01
    assert figures.image_line_deviation(results["D"], (0, 1)) < 0.03
    # and each scheme leaves the other space to chance
    assert figures.straight_line_deviation(results["D"]) > 0.2
    assert figures.image_line_deviation(results["B"], (0, 1)) > 0.2


def test_scara_lesson_table_is_what_the_simulation_shows(schemes):
    base, results = schemes
    rows = re.findall(r"^\| ([ABCD]) \| (\d+) \| ([\d.]+) s \| ([\d.]+) m \| ([\d.]+) % \| ([\d.]+) % \| (.+?) \|$",
                      base.lesson.text, flags=re.M)
    assert [row[0] for row in rows] == list("ABCD")
    for name, iterations, settle, path, straight, image, torque in rows:
        r = results[name]
        assert r.iterations == int(iterations), name
        assert figures.settling_time(r) == pytest.approx(float(settle), abs=0.005), name
        assert figures.path_length(r) == pytest.approx(float(path), abs=0.0005), name
        assert 100 * figures.straight_line_deviation(r) == pytest.approx(float(straight), abs=0.05 if float(straight) < 1 else 0.5), name
        assert 100 * figures.image_line_deviation(r, (0, 1)) == pytest.approx(float(image), abs=0.5), name
        if name in "AC":
            assert r.command_name == "joint torques"
            assert figures.peak_command(r).max() == pytest.approx(float(torque.split()[0]), abs=0.5), name
        else:
            assert torque == "–" and r.command_name == "joint velocities"


def test_scara_lesson_other_quoted_numbers(schemes):
    base, results = schemes
    text = " ".join(base.lesson.text.split())
    true_depths = vsdemo.simulate(base.with_overrides({"control.depth": "true"}))
    assert f"still bend by {100 * figures.image_line_deviation(true_depths, (0, 1)):.1f} %" in text
    assert f"with L(s, z_d) by {100 * figures.image_line_deviation(results['D'], (0, 1)):.1f} %" in text
    longer = figures.path_length(results["D"]) / figures.path_length(results["B"]) - 1
    assert f"camera path is {100 * longer:.0f} % longer" in text
    climb = results["C"].cMo[:, 2, 3].max() - 0.6
    assert f"climbs {climb:.2f} m above its goal height" in text
    held = results["C-held"]
    assert held.stop_reason == "joint_limit" and f"after {held.iterations}" in text
    worst = max(max(results[n].final_pose_error[0] for n in "ABCD") * 1000, 0)
    assert worst < 0.05 and max(results[n].final_pose_error[1] for n in "ABCD") < 0.002


def test_a_joint_limit_stops_the_run_and_is_said_in_words_and_json(schemes):
    _, results = schemes
    held = results["C-held"]
    assert held.stop_reason == "joint_limit"
    assert "joint3" in held.extra["limit_reason"] or "joint" in held.extra["limit_reason"]
    words = summary(held)
    assert words.kind == "joint_limit" and "joint limit" in words.headline and words.severity == "failure"
    d = held.to_dict()
    assert d["stop_reason"] == "joint_limit" and d["converged"] is False
    assert d["robot"]["model"] == "scara" and d["robot"]["saturated_steps"] > 0
    assert len(d["trajectory"]["joints"]) == held.iterations + 1
    lim = RobotModel.load("scara").limits
    joints = np.array(d["trajectory"]["joints"])
    assert ((joints >= lim.lower) & (joints <= lim.upper)).all()  # the motion past the limit was not applied


def test_torque_schemes_record_torques_and_velocity_schemes_joint_velocities(schemes):
    _, results = schemes
    a, b = results["A"], results["B"]
    assert a.command.shape == (a.iterations, 4) and a.command_labels[0] == "u_joint1"
    assert b.command_labels == ("joint1_dot", "joint2_dot", "joint3_dot", "joint4_dot")
    assert a.velocity.shape == (a.iterations, 6)  # the camera twist, as always


# --------------------------------------------------------------------------- bad input

def scara(**overrides):
    return vsdemo.load_scenario(SCARA_LESSON, overrides=overrides)


def test_bad_robot_input_names_the_key(tmp_path):
    with pytest.raises(ScenarioError, match=r"robot\.model.*no such robot; allowed: .*\"scara\""):
        scara(**{"robot.model": "scarab"})
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot name='x'><link name='a'>")
    with pytest.raises(ScenarioError, match=r"robot\.model.*not a readable URDF"):
        scara(**{"robot.model": str(broken)})
    with pytest.raises(ScenarioError, match=r"robot\.model.*no such URDF file: looked for .*missing\.urdf; or name "
                                            r"a robot of vsdemo's own: .*\"scara\""):
        scara(**{"robot.model": str(tmp_path / "missing.urdf")})
    with pytest.raises(ScenarioError, match=r"no such URDF file: looked for my_arm\.urdf in the working folder and "
                                            r"in the scenario's folder \(.*lessons\)"):
        scara(**{"robot.model": "my_arm.urdf"})
    sheared = [[1.0, 0.2, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
    with pytest.raises(ScenarioError, match=r"robot\.eMc.*not a rigid transform"):
        scara(**{"robot.eMc": sheared})
    with pytest.raises(ScenarioError, match=r"robot\.q_start.*outside the joint limits.*joint3"):
        scara(**{"robot.q_start": [0.0, 90.0, 0.9, -45.0], "start.cMo": None})
    with pytest.raises(ScenarioError, match=r"start\.cMo.*cannot put the camera there"):
        Simulation(scara(**{"start.cMo": [0.0, 0.0, 0.5, 20.0, 0.0, 0.0]}))   # a SCARA cannot tilt its camera
    with pytest.raises(ScenarioError, match=r"control\.gain.*has 3 entries"):
        Simulation(scara(**{"control.gain": [1.0, 1.0, 1.0]}))
    with pytest.raises(ScenarioError, match=r"control\.derivative_gain.*is required"):
        scara(**{"robot.control": "torque"})
    with pytest.raises(ScenarioError, match=r"control\.adaptive_gain.*torque-level law"):
        scara(**{"robot.control": "torque", "control.derivative_gain": 1.0, "control.gain": None,
                 "control.adaptive_gain": {}})
    with pytest.raises(ScenarioError, match=r"start\.cMo.*robot\.q_start both"):
        scara(**{"robot.q_start": [0.0, 90.0, 0.3, -45.0]})


def test_cli_gives_one_line_and_exit_2_for_a_bad_robot(tmp_path):
    text = SCARA_LESSON.read_text().replace('model = "scara"', 'model = "scarab"')
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    for command in ("run", "check"):
        p = subprocess.run([sys.executable, "-m", "vsdemo", command, str(bad)], capture_output=True, text=True,
                           env=env, timeout=120)
        assert p.returncode == 2 and "Traceback" not in p.stderr
        lines = p.stderr.strip().splitlines()
        assert len(lines) == 1 and "bad.toml" in lines[0] and "robot.model" in lines[0]


def test_robot_run_json_has_joints_and_the_robot_section():
    p = subprocess.run([sys.executable, "-m", "vsdemo", "run", str(PAN_TILT_LESSON), "--json", "-"],
                       capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)}, timeout=120)
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert d["stop_reason"] == "converged" and d["robot"]["model"] == "pan_tilt"
    assert len(d["trajectory"]["joints"][0]) == 2 and len(d["trajectory"]["velocity"][0]) == 6


# --------------------------------------------------------------------------- secondary tasks

def test_trajectory_following_lesson_numbers():
    scenario = vsdemo.load_scenario(LESSONS / "trajectory-following.toml")
    result = vsdemo.simulate(scenario)
    text = " ".join(scenario.lesson.text.split())
    assert result.stop_reason == "max_iterations" and f"runs its {result.iterations} iterations" in text
    k = round(4.0 / scenario.control.dt)
    assert f"**‖e‖ = {result.error_norm[k]:.1e}**".replace("e-0", "e-") in text
    vz = result.velocity[k:, 2]
    assert f"**v_z = {vz.mean():.3f} m/s**" in text and np.ptp(vz) < 1e-6
    assert f"{result.cMo[k, 2, 3] - result.cMo[-1, 2, 3]:.2f} m in the 6 s" in text
    assert np.abs(result.velocity[k:][:, [0, 1, 3, 4, 5]]).max() < 1e-4
    assert result.error_norm[k:].max() <= result.error_norm[k] * 1.0001   # the motion never disturbs the task
    # and without the secondary task the camera stops where the point is centred
    still = vsdemo.simulate(scenario.with_overrides({"secondary": None}))
    assert still.stop_reason == "converged" and abs(still.velocity[-1][2]) < 1e-3


def test_the_secondary_motion_lies_in_the_kernel_of_the_task():
    """(I - W^+ W) g changes nothing in the task to first order: W (I - W^+ W) g = 0."""
    scenario = vsdemo.load_scenario(LESSONS / "trajectory-following.toml")
    sim = Simulation(scenario)
    law, task = sim.parts.law, sim.parts.task
    obs = sim.sensor.observe(scenario.cMo)
    s = task.value(obs)
    L = task.interaction(s, task.params(obs))
    command = law.command(task.error(s, sim.s_star), L, None, 0.0, 0, scenario.control.dt, sim.parts.start_state)
    main = law.gain.value * -np.linalg.pinv(L) @ task.error(s, sim.s_star)
    np.testing.assert_allclose(L @ (command.value - main), 0.0, atol=1e-12)
    assert command.secondary and np.abs(command.value - main).max() > 1e-3


def test_arm_joint_limits_lesson_numbers():
    scenario = vsdemo.load_scenario(LESSONS / "arm-joint-limits.toml")
    text = " ".join(scenario.lesson.text.split())
    plain, avoiding = (vsdemo.simulate(scenario.variant(n)) for n in ("plain", "avoidance"))
    lim = RobotModel.load("panda").limits
    assert plain.stop_reason == "joint_limit" and f"after {plain.iterations} iterations" in text
    would_be = re.search(r"joint7 at ([\d.]+) deg", plain.extra["limit_reason"]).group(1)
    assert f"joint 7 to {would_be}°" in text
    assert f"still {plain.final_pose_error[1]:.1f}° from its goal" in text
    assert avoiding.stop_reason == "converged" and f"converges after {avoiding.iterations} iterations" in text
    assert ((avoiding.joints >= lim.lower) & (avoiding.joints <= lim.upper)).all()
    assert avoiding.final_pose_error[0] < 1e-3 and avoiding.final_pose_error[1] < 0.1
    assert f"joint 1 turns to {math.degrees(avoiding.joints[-1, 0]):.1f}°" in text
    assert f"never past {math.degrees(avoiding.joints[:, 6].max()):.1f}°" in text
    assert f"at {math.degrees(avoiding.joints[-1, 6]):.1f}° in the end" in text
    # the goal pose itself needs joint 7 beyond its stop in the ready posture: 178 degrees
    assert math.degrees(lim.upper[6]) < 178.0


def test_a_redundant_arm_inverts_on_the_task_rank_and_its_self_motion_is_invisible():
    scenario = vsdemo.load_scenario(LESSONS / "arm-joint-limits.toml").variant("avoidance")
    sim = Simulation(scenario)
    assert sim.law.rank == 6 and sim.platform.dof == 7
    result = sim.run()
    assert np.isfinite(result.condition[:-1]).all() and result.condition[0] < 1e3
    # the avoidance moves the joints more than the plain law would, yet the image error decays as fast
    plain = vsdemo.simulate(scenario.variant("plain"))
    k = plain.iterations
    np.testing.assert_allclose(result.error_norm[:k], plain.error_norm[:k], rtol=0.02)


def test_virtual_links_lesson_classes_and_the_circle_case():
    from vsdemo.features.virtual_links import goal_virtual_link

    scenario = vsdemo.load_scenario(LESSONS / "virtual-links.toml")
    text = " ".join(scenario.lesson.text.split())
    classes = {name: goal_virtual_link(scenario.variant(name)) for name in ("point", "line", "circle")}
    for name, words in (("point", "*linear annular*"), ("line", "*linear rectilinear*"), ("circle", "*bearing*")):
        link = classes[name]
        assert re.search(rf"N = {link.dimension}[,:] (a )?{re.escape(words)}", text), name
    assert classes["circle"].rank == 3 and "rank 3 there" in text
    result = vsdemo.simulate(scenario)
    assert result.stop_reason == "converged" and f"converges after {result.iterations} iterations" in text
    tilt = math.degrees(math.acos(result.final_cMo[2, 2]))
    assert f"tilted by {tilt:.1f}°" in text
    np.testing.assert_allclose(result.final_cMo[:3, 3], [0.0, 0.0, 1.0], atol=1e-3)  # the disc where the goal sees it
    # the status names the link's class at the end of the run; four points leave nothing free
    assert any(w.startswith("virtual link of class 3 (bearing)") for w in summary(result).warnings)
    rigid = vsdemo.simulate(vsdemo.load_scenario(LESSONS / "ibvs-four-points.toml"))
    assert not any("virtual link" in w for w in summary(rigid).warnings)
    # every variant converges, and ends away from the goal pose by a motion of its kernel
    for name in ("point", "line"):
        run = vsdemo.simulate(scenario.variant(name))
        assert run.stop_reason == "converged" and run.final_pose_error[0] > 0.1, name


# --------------------------------------------------------------------------- moving targets and tracking

def test_tracking_lesson_numbers():
    from vsdemo.control.tracking import steady_tracking_error

    scenario = vsdemo.load_scenario(LESSONS / "tracking-moving-target.toml")
    text = " ".join(scenario.lesson.text.split())
    runs = {name: vsdemo.simulate(scenario.variant(name)) for name in scenario.lesson.variants}
    p = runs["P"]
    # the course's steady error: each point's x lags by (dx/dt of the target) / lambda
    rate = 0.05 / 0.75
    expected = steady_tracking_error(np.tile([rate, 0.0], 4), scenario.control.gain)
    np.testing.assert_allclose(p.error[-1], expected, rtol=0.01, atol=1e-9)
    assert f"‖e‖ settles at {p.error_norm[-1]:.4f}**" in text and f"= {rate:.4f} /s" in text
    doubled = vsdemo.simulate(scenario.with_overrides({"control.gain": 2.0}))
    assert doubled.error_norm[-1] == pytest.approx(p.error_norm[-1] / 2, rel=0.01)
    for name, words in (("PI", "from iteration {} on"), ("feedforward", "from iteration {} on")):
        run = runs[name]
        settled = int(np.flatnonzero(run.error_norm >= 1e-4).max()) + 1
        assert run.error_norm[-1] < 1e-4 and words.format(settled) in text, name
    # the target really moved: 5 cm/s for 24 s, and the camera followed it
    path = p.series["target_pose"][:, :3, 3]
    np.testing.assert_allclose(path[-1], [0.05 * p.time, 0.0, 0.0], atol=1e-9)
    truth = runs["feedforward"].series["target_rate_estimate"][50:]
    raw = np.sqrt(np.mean((runs["feedforward-noisy"].series["target_rate_estimate"][50:] - truth) ** 2))
    kalman = np.sqrt(np.mean((runs["kalman-noisy"].series["target_rate_estimate"][50:] - truth) ** 2))
    assert raw >= 3 * kalman
    assert f"**{raw:.3f} /s**" in text and f"**{kalman:.4f} /s**" in text and f"{raw / kalman:.1f} times" in text
    rms = {n: math.sqrt(float(np.mean(runs[n].error_norm[100:] ** 2))) for n in ("feedforward-noisy", "kalman-noisy")}
    assert f"from {rms['feedforward-noisy']:.4f} to {rms['kalman-noisy']:.4f}" in text


def test_bad_motion_and_tracking_keys():
    base = LESSONS / "tracking-moving-target.toml"
    cases = [({"target_motion.kind": "spiral"}, r"target_motion\.kind.*allowed"),
             ({"target_motion.kind": "sinusoid", "target_motion.velocity": None, "target_motion.amplitude": 0.1,
               "target_motion.period": -2.0}, r"target_motion\.period.*> 0"),
             ({"target_motion.kind": "circle", "target_motion.velocity": None, "target_motion.period": 4.0},
              r"target_motion\.radius.*is required"),
             ({"target_motion.axis": [0.0, 0.0, 1.0]}, r"target_motion\.axis.*does not apply"),
             ({"control.integral_gain": 0.1}, r"control\.integral_gain.*applies to tracking = \"pi\""),
             ({"control.tracking": "magic"}, r"control\.tracking.*allowed")]
    for overrides, message in cases:
        with pytest.raises(ScenarioError, match=message):
            vsdemo.load_scenario(base, overrides=overrides)


def test_sinusoid_and_circle_motions_move_the_target_as_they_say():
    from vsdemo.robots.moving_target import TargetMotion

    sine = TargetMotion("sinusoid", axis=(0.0, 2.0, 0.0), amplitude=0.1, period=4.0, start_time=1.0)
    np.testing.assert_allclose(sine.displacement(0.5)[:3, 3], 0.0)
    np.testing.assert_allclose(sine.displacement(2.0)[:3, 3], [0.0, 0.1, 0.0], atol=1e-12)
    circle = TargetMotion("circle", axis=(0.0, 0.0, 1.0), radius=0.2, period=8.0)
    points = np.array([circle.displacement(t)[:3, 3] for t in np.linspace(0, 8, 33)])
    centre = points[:-1].mean(axis=0)  # one turn: the last point is the first
    np.testing.assert_allclose(np.linalg.norm(points[:-1] - centre, axis=1), 0.2, atol=1e-9)
    np.testing.assert_allclose(points[0], 0.0, atol=1e-12)


def test_gaze_tracking_lesson_numbers():
    scenario = vsdemo.load_scenario(LESSONS / "gaze-tracking.toml")
    text = " ".join(scenario.lesson.text.split())
    period = round(scenario.target_motion.period / scenario.control.dt)
    worst = {}
    for name in ("P", "feedforward"):
        run = vsdemo.simulate(scenario.variant(name))
        assert run.stop_reason == "max_iterations" and run.in_view.min() == run.n_points
        worst[name] = float(run.error_norm[-period:].max())
        pixels = worst[name] * scenario.camera.fx
        assert f"‖e‖ up to {worst[name]:.2g}** ({pixels:.2g} pixels" in text, name
        assert np.ptp(run.joints[:, 1]) < 1e-9   # the tilt joint does not move
    assert f"{worst['P'] / worst['feedforward']:.0f} times less" in text


@pytest.mark.parametrize("lesson, kind, moves", [
    ("ibvs-four-points", "free camera", "camera"), ("eye-to-hand", "target on a free flange", "target"),
    ("stereo-seven-laws", "stereo rig", "camera"), ("scara-four-schemes", "arm", "camera"),
    ("tracking-moving-target", "free camera", "camera and target"), ("gaze-tracking", "arm", "camera and target")])
def test_the_registry_names_each_lesson_s_platform_and_builds_what_the_run_moves(lesson, kind, moves):
    from vsdemo.lessons import load_lesson
    from vsdemo.robots.registry import build_platform, moving, platform_kind

    scenario = load_lesson(lesson)
    assert platform_kind(scenario).name == kind and moving(scenario) == moves
    platform = build_platform(scenario)
    assert platform.moving == moves and Simulation(scenario).platform.moving == moves


def test_a_platform_kind_s_gizmo_is_what_it_moves_and_gives_back_the_start():
    from vsdemo.lessons import load_lesson
    from vsdemo.robots.registry import platform_kind

    for lesson in ("ibvs-four-points", "eye-to-hand"):
        scenario = load_lesson(lesson)
        kind = platform_kind(scenario)
        wMc, wMo = kind.world_poses_of(scenario, scenario.cMo[None])
        gizmo = kind.gizmo_pose(scenario, scenario.cMo)
        np.testing.assert_allclose(gizmo, (wMc if kind.moves == "camera" else wMo)[0])
        np.testing.assert_allclose(kind.start_from_gizmo(scenario, gizmo), scenario.cMo, atol=1e-12)
