"""Build: a Scenario becomes the parts of a run (the only reader of a Scenario in the simulation).

``build(scenario)`` returns ``Parts``: the sensor, the task (the stacked
features), the reference s*(t), the law (gain, L-hat strategy, sequencing,
saturation, secondary task) and the platform with its start state: the one of
the scenario's kind (``robots/registry.py``, a stereo rig's too). The loop
(``loop.py``) knows nothing else.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..control.estimation import learn_interaction
from ..control.gains import AdaptiveGain, ConstantGain
from ..control.interaction import (AdaptiveDepthInteraction, BroydenInteraction, CurrentInteraction, Depths, DesiredInteraction,
                                   InteractionEstimate, LearnedInteraction, MeanInteraction)
from ..control.laws import ContinuousSequencing, ProportionalLaw, Saturation, SecondaryTask, joint_limit_gradient
from ..control.registry import law_kind
from ..control.reference import ConstantReference, Reference
from ..features import Observation, Task, observe
from ..camera import transform_points
from ..features.registry import FEATURE_TYPES
from ..features.stereo import StereoLawFeature
from ..geometry import inverse, pose_from_vector
from .. import stereo
from ..control.torque import PDGravityLaw
from ..control.helix import HelixReference, choose_plan
from ..control.tracking import build_tracking
from ..robots import Platform
from ..robots.registry import build_platform, platform_kind
from ..robots.arm import TorqueArm, UnreachableStart, VelocityArm, robot_report
from ..robots.model import RobotError, RobotModel
from ..scenario import Scenario, ScenarioError, StereoSetup
from ..targets import Target
from ..stereo import secondary_velocity
from .measure import CameraSensor, Sensor, StereoSensor

Array = np.ndarray

def build_task(scenario: Scenario, target: Target) -> Task:
    """The features a scenario's law regulates (README, "Laws and their features"): its entry of
    ``control/registry.py`` builds them (IBVS: the feature type ``features.type`` names)."""
    return law_kind(scenario.control.law).build_task(scenario, target)


def undefined_at_goal(features: str) -> str:
    """Why a feature type can be undefined at the goal, for the message ("" when it has no known reason)."""
    return FEATURE_TYPES[features].undefined_at_goal if features in FEATURE_TYPES else ""


@dataclass
class Parts:
    """What a run is made of; the loop reads nothing else."""

    sensor: Sensor
    task: Task
    reference: Reference
    law: ProportionalLaw
    platform: Platform
    start_state: Any
    #: the desired features' 3D parameters (the depths Z* of the goal)
    params_star: list[Array]
    dt: float
    max_iterations: int
    tolerance: float
    max_condition: float
    stop_out_of_view: bool
    #: the target's centroid in its own frame, for the divergence test
    centroid: Array
    #: what these parts add to the run's JSON (``Result.reports``)
    reports: tuple = ()


def build_interaction(scenario: Scenario, task: Task, depths: Depths, L_star: Array,
                      sensor: CameraSensor) -> InteractionEstimate:
    """The L-hat strategy ``control.interaction`` names, with the depths ``control.depth`` chooses
    (``L_star`` = L(s*) with those depths)."""
    c = scenario.control
    learned = None
    if c.interaction == "learned" or (c.interaction == "broyden" and c.broyden_start == "learned"):
        learned = learn_interaction(lambda cMo: task.value(sensor.observe(cMo, noisy=True)), task.error,
                                    scenario.cdMo, c.learned_samples, c.learned_step, c.learned_seed)
    if c.interaction == "current" and c.depth == "estimated":
        return AdaptiveDepthInteraction(task, c.depth_value, c.depth_adaptation)
    if c.interaction == "current":
        return CurrentInteraction(task, depths)
    if c.interaction == "desired":
        return DesiredInteraction(L_star)
    if c.interaction == "mean":
        return MeanInteraction(task, depths, L_star)
    if c.interaction == "learned":
        return LearnedInteraction(learned, c.learned_matrix)
    return BroydenInteraction(task, learned[0] if learned is not None else L_star, c.broyden_alpha)


def _diagonal(scenario: Scenario, key: str, values: tuple[float, ...] | None, rows: int,
              what: str) -> Array | None:
    """A gain matrix's diagonal checked against the size it multiplies (one entry, or ``rows`` entries)."""
    if values is None:
        return None
    if len(values) == 1:
        return np.full(rows, values[0])
    if len(values) != rows:
        raise ScenarioError(scenario.source, f"control.{key}", f"has {len(values)} entries; {what} has {rows}: "
                                                                f"give {rows} numbers, or one")
    return np.array(values)


def build_law(scenario: Scenario, task: Task, interaction: InteractionEstimate,
              L_star: Array | None = None, platform: Platform | None = None) -> ProportionalLaw:
    """The proportional law with the gain, sequencing and saturation of ``[control]``; on a robot under
    torque control, the PD law with gravity compensation (``control/torque.py``)."""
    c = scenario.control
    rows = f"the task ({', '.join(task.labels)})"
    if scenario.robot is not None and scenario.robot.control == "torque":
        kp = _diagonal(scenario, "gain", c.gain_matrix, task.dim, rows)
        joints = f"the {scenario.robot.model} ({platform.dof} joints)" if platform is not None else "the robot"
        kd = _diagonal(scenario, "derivative_gain", c.derivative_gain,
                       task.dim if c.damping == "task" else platform.dof, rows if c.damping == "task" else joints)
        return PDGravityLaw(interaction, platform, c.gain if kp is None else kp, kd, damping=c.damping,
                            rank=task.rank, L_star=L_star)
    if c.adaptive_gain is not None:
        a = c.adaptive_gain
        gain = AdaptiveGain(a.at_zero, a.at_infinity, a.slope_at_zero)
    else:
        gain = ConstantGain(c.gain)
    saturation = None
    if c.max_linear_speed is not None or c.max_angular_speed_deg is not None:
        max_angular = None if c.max_angular_speed_deg is None else math.radians(c.max_angular_speed_deg)
        saturation = Saturation(c.max_linear_speed, max_angular)
    rank = task.goal_rank if c.interaction == "desired" and task.goal_rank is not None else task.rank
    dof = platform.dof if platform is not None else 6
    designed = min(rank if rank is not None else min(task.dim, 6), dof)
    # a redundant robot (7 joints for a 6-dof task) inverts W = L-hat J on the task's rank, not on min(k, n)
    rank = designed if designed < min(task.dim, dof) else rank
    return ProportionalLaw(interaction, gain, rank=rank, secondary=build_secondary(scenario, platform),
                           tracking=build_tracking(c.tracking, c.integral_gain, c.kalman_process_noise,
                                                   _measurement_noise(scenario)),
                           continuous=ContinuousSequencing(c.mu) if c.continuous else None, saturation=saturation,
                           L_star=L_star, gain_matrix=_diagonal(scenario, "gain", c.gain_matrix, task.dim, rows))


def _measurement_noise(scenario: Scenario) -> float:
    """The Kalman filter's measurement noise (units of e): ``control.kalman_measurement_noise``, else the
    pixel noise in normalised units (sigma / fx), else 1e-4."""
    c = scenario.control
    if c.kalman_measurement_noise is not None:
        return c.kalman_measurement_noise
    sigma = scenario.noise.pixel_sigma
    return sigma / scenario.camera.fx if sigma > 0 else 1e-4


def build_secondary(scenario: Scenario, platform: Platform | None) -> SecondaryTask | None:
    """The single camera's secondary task of ``[secondary]`` (course 001, "Hybrid tasks"), in the platform's
    command space: a camera twist to follow (mapped to the joints by J^+ on a robot), or the descent of the
    joint-limit cost's gradient (``joint_limit_gradient``)."""
    config = scenario.secondary
    if config is None:
        return None
    if config.kind == "trajectory":
        twist = np.array(config.velocity)

        def follow(t: float, state: Any) -> Array:
            J = platform.jacobian(state) if platform is not None else None
            return twist if J is None else np.linalg.pinv(J) @ twist

        return SecondaryTask(follow, config.gain, config.start_iteration, holds_run=True)
    limits = platform.limits
    gradient = joint_limit_gradient(limits.lower, limits.upper)
    return SecondaryTask(lambda t, state: -gradient(platform.joints(state)), config.gain, config.start_iteration,
                         holds_run=False)


def build_robot(scenario: Scenario) -> Platform:
    """The robot of ``[robot]`` (its URDF read by pinocchio): joint velocities or torques, eye-in-hand or
    eye-to-hand (``robots/arm.py``)."""
    r = scenario.robot
    try:
        robot = RobotModel(r.path)
    except RobotError as error:
        raise ScenarioError(scenario.source, f'robot.model = "{r.model}"', str(error)) from None
    seed = None if r.q_seed is None else np.array(r.q_seed)
    eye_to_hand = scenario.camera_mount == "eye_to_hand"
    mounted, fixed = (r.eMo, r.wMc) if eye_to_hand else (r.eMc, r.wMo)
    if r.control == "torque":
        platform: Platform = TorqueArm(robot, mounted, fixed, seed, eye_to_hand=eye_to_hand, integration_step=r.integration_step,
                         torque_update=r.torque_update)
    else:
        platform = VelocityArm(robot, mounted, fixed, seed, eye_to_hand=eye_to_hand)
    platform.q_start = None if r.q_start is None else np.array(r.q_start)
    return platform


def build_sensor(scenario: Scenario, target: Target, task: Task) -> CameraSensor:
    """The camera as ``[measurement]`` says; pixel noise acts on what is measured from image points (the
    task's image features, or the image points a pose is estimated from), and the rendered image has its
    own noise instead."""
    m = scenario.measurement
    from_image = m.source == "image"
    pose_method = m.pose_method if m.pose == "estimated" else None
    image_based = (task.uses_image or pose_method is not None) and not from_image
    # the notes' hybrid scheme: the sensor measures the homography from s* (held by the task's features) to s
    hybrid = scenario.control.law == "2.5d" and m.pose == "goal_homography"
    return CameraSensor(scenario.camera, None if scenario.calibration.is_exact else scenario.believed_camera,
                        target, scenario.cdMo, pixel_sigma=scenario.noise.pixel_sigma if image_based else 0.0,
                        seed=scenario.noise.seed, from_image=from_image, pose_method=pose_method,
                        image_noise=m.image_noise, blur_sigma=m.blur_sigma, period=scenario.control.dt,
                        desired_xy=task.features[0].desired_xy if hybrid else None,
                        normal_hint=task.features[0].normal_hint if hybrid else None)


def desired_observation(scenario: Scenario, sensor: CameraSensor) -> Observation:
    """What the camera measures at the goal (noise-free): where s* comes from."""
    if sensor.from_image:
        # teaching by showing: the desired features are measured on the (noise-free) image at the goal
        goal = sensor.observe_image(scenario.cdMo, noisy=False)
        sensor.forget_tracks()
        if goal.lost is not None:
            raise ScenarioError(scenario.source, 'measurement.source = "image"',
                                f"the dots cannot be measured in the image at the goal pose: {goal.lost}")
        return goal
    return observe(scenario.cdMo, scenario.cdMo, sensor.points_o, sensor.camera, sensor.believed)


def build(scenario: Scenario, platform: Platform | None = None) -> Parts:
    """The parts of a run, on the platform of the scenario's kind (``robots/registry.py``: a stereo rig's
    run is ``rig_parts``); ``platform`` replaces the one the scenario describes."""
    platform = platform or build_platform(scenario)
    setup = platform_kind(scenario).rig(scenario)
    if setup is not None:
        return rig_parts(scenario, setup, platform)
    target = scenario.target.build()
    task = build_task(scenario, target)
    sensor = build_sensor(scenario, target, task)
    goal = desired_observation(scenario, sensor)
    s_star = task.value(goal).copy()
    params_star = [p.copy() for p in task.params(goal)]
    L_star = task.interaction(s_star, params_star)
    if not (np.isfinite(s_star).all() and np.isfinite(L_star).all()):
        raise ScenarioError(scenario.source, f'features.type = "{scenario.features}"',
                            "the features or their interaction matrix are undefined at the goal pose "
                            + undefined_at_goal(scenario.features))
    c = scenario.control
    depths = Depths(task, params_star, c.depth, c.depth_value)
    L_star_hat = task.interaction(s_star, depths(params_star))
    interaction = build_interaction(scenario, task, depths, L_star_hat, sensor)
    try:
        start_state = platform.initial_state(scenario.cMo)
    except UnreachableStart as error:
        raise ScenarioError(scenario.source, "start.cMo", str(error)) from None
    reports = (robot_report(platform),) if scenario.robot is not None else ()
    reference: Reference = ConstantReference(s_star)
    if scenario.planning is not None:
        reference = build_helix(scenario, task, sensor, s_star)
        reports = reports + (planning_report(reference),)
    return Parts(sensor=sensor, task=task, reference=reference,
                 law=build_law(scenario, task, interaction, L_star_hat, platform), platform=platform,
                 start_state=start_state, params_star=params_star, dt=c.dt, reports=reports,
                 max_iterations=c.max_iterations, tolerance=c.tolerance, max_condition=c.max_condition, stop_out_of_view=c.stop_out_of_view,
                 centroid=target.points.mean(axis=0))


def build_helix(scenario: Scenario, task: Task, sensor: CameraSensor, s_star: Array) -> HelixReference:
    """The helix paper's planned reference (``control/helix.py``): the homography between the start and the
    goal views (normalised points, noise-free) decomposed, the candidate an auxiliary view confirms, the
    helix and the modification ``planning.modification`` names (``"auto"``: the first whose image path
    stays in view)."""
    from ..vision.homography import (decompose_homography, disambiguate_with_third_view, homography_dlt,
                                     visible_solutions)

    config = scenario.planning
    points = sensor.points_o

    def view(cMo: Array) -> Array:
        return observe(cMo, scenario.cdMo, points, sensor.camera, sensor.believed).xy

    m_i, m_f = view(scenario.cMo), s_star.reshape(-1, 2)
    auxiliary = inverse(pose_from_vector(config.auxiliary)) @ scenario.cMo   # the start camera moved by the offset
    candidates = visible_solutions(decompose_homography(homography_dlt(m_i, m_f)), m_i, m_f)
    confirming = visible_solutions(decompose_homography(homography_dlt(m_i, view(auxiliary))), m_i)
    if not candidates or not confirming:
        raise ScenarioError(scenario.source, "planning", "the homography between the start and goal views has no "
                                                         "decomposition with the target in front of both cameras")
    motion, _ = disambiguate_with_third_view(candidates, confirming)
    R_if = motion.R.T                    # motion is fMi: the goal camera's pose in the start one is its inverse
    ts_if = -R_if @ motion.t_over_d
    camera = sensor.believed or sensor.camera
    low = np.array([-camera.cx / camera.fx, -camera.cy / camera.fy])
    high = np.array([(camera.width - camera.cx) / camera.fx, (camera.height - camera.cy) / camera.fy])
    plan, used, in_view = choose_plan(R_if, ts_if, motion.normal, config.modification, m_i, low, high)
    return HelixReference(plan, m_i, config.duration, used, in_view)


def planning_report(reference: HelixReference):  # type: ignore[no-untyped-def]
    """The ``planning`` section of the JSON: the helix and whether its image path stays in view."""
    plan = reference.plan

    def report(result, trajectory: bool) -> dict:  # type: ignore[no-untyped-def,type-arg]
        return {"planning": {
            "kind": "helix", "duration": reference.duration, "modification": reference.modification,
            "in_view": reference.in_view, "axis": plan.axis.tolist(), "angle_deg": math.degrees(plan.angle),
            "pitch": plan.pitch, "radius": plan.radius, "ts_if": np.asarray(plan.ts_if).tolist(),
            "normal_i": np.asarray(plan.normal_i).tolist(),
            "bulges_towards_the_plane": plan.bulges_towards_the_plane}}

    return report


def rig_parts(scenario: Scenario, setup: StereoSetup, platform: Platform) -> Parts:
    """``build``'s parts of a stereo rig's run (``camera.model = "stereo"``): the stereo study's run
    (vsdemo/stereo.py) on the one loop.

    The rig rides on ``platform``, a free-flying end-effector (``start.cMo`` is the point's frame in e); the
    true rig forms the images; the law is the proportional one on the chosen stereo feature (its f and L on
    the nominal rig), with the study's circle as the secondary task; s* is the goal point projected through
    the nominal rig. ``max_condition`` does not act (README).
    """
    c = scenario.control
    point_o = np.array(scenario.target.position, dtype=float)
    sensor = StereoSensor(setup.true_rig, point_o, pixel_sigma=scenario.noise.pixel_sigma, seed=scenario.noise.seed)
    task = Task([StereoLawFeature(c.law, setup.rig, plain_inverse=c.inverse == "plain", as_printed=c.as_printed)])
    s_star = setup.rig.project(transform_points(scenario.cdMo, point_o[None])[0])
    secondary = None
    if setup.secondary.kind == "circle":
        sec = setup.secondary
        amplitude, omega = sec.amplitude, math.radians(sec.omega_deg)
        secondary = SecondaryTask(lambda t, state: secondary_velocity(t, amplitude, omega), sec.gain,
                                  sec.start_iteration)
    params_star = [np.empty(0)]
    law = ProportionalLaw(CurrentInteraction(task, Depths(task, params_star)), ConstantGain(c.gain), rank=task.rank,
                          secondary=secondary, L_star=task.interaction(s_star, params_star))
    return Parts(sensor=sensor, task=task, reference=ConstantReference(s_star), law=law, platform=platform,
                 start_state=platform.initial_state(scenario.cMo), params_star=params_star, dt=c.dt,
                 max_iterations=c.max_iterations, tolerance=c.tolerance, max_condition=math.inf,
                 stop_out_of_view=c.stop_out_of_view, centroid=point_o, reports=(stereo.json_section,))
