"""Robots that carry the camera: joints, limits and, for torque control, dynamics.

Eye-in-hand, the camera sits on the flange at the hand-eye transform
``eMc`` and the target is fixed in the robot's base frame at ``wMo``; for
joint positions q:

- camera pose: ``cMo = cMe eMw(q) wMo``;
- Jacobian: ``J = cVe eJe(q)`` (joint velocities -> camera twist, camera
  frame), so the law ``q_dot = -lambda (L-hat J)^+ e`` is the notes' two-step
  law ``v = L^-1 K e``, ``q_dot = J(q)^-1 v`` (000, "Resolved-velocity
  control") in one solve.

Eye-to-hand, the camera is fixed at ``wMc`` and the target rides on the
flange at ``eMo``: ``cMo = cMw wMe(q) eMo``, and the camera moves relative
to the target with ``v_c = -cVe v_e`` (course 001: v = -v_o), so
``J = -cVe eJe(q)`` with ``cMe = cMo oMe``.

Two platforms:

- ``VelocityArm`` (resolved velocity): the robot is an ideal positioning
  device (notes 000: "the dynamics of the velocity-controlled manipulator has
  been neglected"); the joint velocities are held for one period, so
  ``q <- q + q_dot dt`` exactly. Joint speeds past the URDF's velocity limits
  are scaled down uniformly (ViSP's ``vpRobot::saturateVelocities``), and the
  run reports how often.
- ``TorqueArm``: the command is the joint torque u, while the dynamic model
  ``B q_ddot + C q_dot + F q_dot + g = u`` is integrated by fourth-order
  Runge-Kutta with a step of ``integration_step`` (1 ms by default). With
  ``torque_update = "sample"`` the whole torque is held for the period (zero
  -order hold); with "servo" (the default) the law's terms in the joint
  state, g(q) and -D q_dot, are evaluated at every integration step, as a
  robot's joint servo does from its encoders, while the visual terms (e and
  W = L-hat J) are held from one image to the next. Torques past the URDF's
  effort limits are clipped (a drive's current limit), and the run reports how
  often.

A motion that would take a joint past its range is not applied: the loop
stops the run with ``joint_limit`` (``limit_violation``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..geometry import inverse, twist_transform
from .base import Array, PlatformBase
from .model import RobotModel

#: damped least squares for the start configuration (inverse kinematics)
_IK_ITERATIONS, _IK_DAMPING, _IK_TOLERANCE = 200, 1e-6, 1e-10


class UnreachableStart(ValueError):
    """The start pose the scenario asks for cannot be reached by the robot (the message says by how much)."""


class _Arm(PlatformBase):
    """What both arms share: the camera on the flange, the fixed target, inverse kinematics, limits."""

    world = "the robot's base"

    def __init__(self, robot: RobotModel, mounted: Array, fixed: Array, q_seed: Array | None = None, *,
                 eye_to_hand: bool = False):
        """``mounted``: eMc (eye-in-hand) or eMo (eye-to-hand); ``fixed``: wMo or wMc."""
        self.robot = robot
        self.dof = robot.dof
        self.eye_to_hand = eye_to_hand
        self.moving = "target" if eye_to_hand else "camera"
        self.mounted = np.asarray(mounted, dtype=float)
        self.fixed = np.asarray(fixed, dtype=float)
        self._mounted_inverse = inverse(self.mounted)  # cMe, or oMe
        self._fixed_inverse = inverse(self.fixed)      # oMw, or cMw
        self.cVe = twist_transform(self._mounted_inverse)
        self._mounted_is_identity = bool(np.array_equal(self.mounted, np.eye(4)))
        self._fixed_se3 = robot.pin.SE3(self.fixed)
        self._fixed_inverse_se3 = robot.pin.SE3(self._fixed_inverse)
        self._jacobian_at: tuple[bytes, Array] | None = None  # the loop asks twice per step for the same q
        self.q_seed = None if q_seed is None else np.asarray(q_seed, dtype=float)
        #: the start as joint positions when the scenario gives them (robot.q_start): used as they are
        self.q_start: Array | None = None
        self.limits = robot.limits
        #: how many periods the platform had to saturate its command (velocity or torque limits)
        self.saturated = 0

    # the state's joint positions
    @staticmethod
    def positions(state) -> Array:  # type: ignore[no-untyped-def]
        return state

    def joints(self, state) -> Array:  # type: ignore[no-untyped-def]
        return self.positions(state)

    def camera_pose(self, state) -> Array:  # type: ignore[no-untyped-def]
        wMe = self.robot.flange_placement(self.positions(state))  # pinocchio's SE3: products in C++
        if self.eye_to_hand:
            cMe = (self._fixed_inverse_se3 * wMe).homogeneous
            return cMe if self._mounted_is_identity else cMe @ self.mounted
        eMo = wMe.actInv(self._fixed_se3).homogeneous
        return eMo if self._mounted_is_identity else self._mounted_inverse @ eMo

    def world_poses(self, states, cMo: Array) -> tuple[Array, Array]:  # type: ignore[no-untyped-def]
        """In the robot's base: the fixed part where the scenario puts it (robot.wMo or robot.wMc), the
        mounted one on the flange, wMe(q) times eMc (or eMo)."""
        on_flange = np.array([self.robot.flange_pose(self.positions(state)) @ self.mounted for state in states])
        fixed = np.broadcast_to(self.fixed, on_flange.shape).copy()
        return (fixed, on_flange) if self.eye_to_hand else (on_flange, fixed)

    def jacobian(self, state) -> Array:  # type: ignore[no-untyped-def]
        return self.joint_jacobian(self.positions(state))

    def joint_jacobian(self, q: Array) -> Array:
        """J(q) (6, dof): the camera twist relative to the target (camera frame) per joint velocity."""
        q = np.asarray(q, dtype=float)
        key = q.tobytes()
        if self._jacobian_at is not None and self._jacobian_at[0] == key:
            return self._jacobian_at[1]
        if self.eye_to_hand:
            wMe, eJe = self.robot.pose_and_jacobian(q)
            cMe = self._fixed_inverse @ wMe
            J = -(twist_transform(cMe) @ eJe)
        else:
            J = self.cVe @ self.robot.flange_jacobian(q)
        self._jacobian_at = (key, J)
        return J

    def flange_goal(self, cMo: Array) -> Array:
        """The flange pose wMe that puts the target at cMo in the camera."""
        if self.eye_to_hand:
            return self.fixed @ cMo @ self._mounted_inverse
        return self.fixed @ inverse(cMo) @ self._mounted_inverse

    def limit_violation(self, state) -> str | None:  # type: ignore[no-untyped-def]
        """Which joint the state puts past its range, in words ("joint7 at 166.1 deg, outside [...]"), or
        None (the loop stops the run with ``joint_limit`` before applying such a step)."""
        return self.robot.outside_limits(self.positions(state), " at ", ", outside ")

    def start_positions(self, cMo: Array) -> Array:
        """The joint positions that put the camera at ``cMo`` (the scenario's start): damped least squares
        from the seed (``robot.q_seed``, else the middle of the joint ranges)."""
        robot = self.robot
        pin = robot.pin
        wMe_star = pin.SE3(self.flange_goal(cMo))
        lim = robot.limits
        if self.q_start is not None and np.allclose(self.camera_pose(self.q_start), cMo, atol=1e-9):
            return self.q_start.copy()
        q = self.q_seed.copy() if self.q_seed is not None else 0.5 * (lim.lower + lim.upper)
        best = (math.inf, q)
        for _ in range(_IK_ITERATIONS):
            wMe, J = robot.pose_and_jacobian(q)
            err = pin.log6(pin.SE3(wMe).actInv(wMe_star)).vector
            size = float(err @ err)
            if size < best[0]:
                best = (size, q.copy())
            if size < _IK_TOLERANCE ** 2:
                break
            q = q + J.T @ np.linalg.solve(J @ J.T + _IK_DAMPING * np.eye(6), err)
        q = best[1]
        wMe = robot.flange_pose(q)
        gap = inverse(wMe) @ wMe_star.homogeneous
        distance = float(np.linalg.norm(gap[:3, 3]))
        angle = math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(gap[:3, :3]) - 1.0) / 2.0))))
        if distance > 1e-6 or angle > 1e-5:
            raise UnreachableStart(f"the {robot.name} cannot put the camera there: its closest flange pose is "
                                   f"{1000 * distance:.1f} mm and {angle:.2f} deg away")
        q = robot.wrap_into_limits(q)
        outside = robot.outside_limits(q)
        if outside is not None:
            raise UnreachableStart(f"the {robot.name} reaches the start only with {outside} (set robot.q_seed near "
                                   "another solution, or move the start)")
        return q


class VelocityArm(_Arm):
    """A robot under resolved-velocity control: the command is the joint velocities (module docstring)."""

    command_name = "joint velocities"

    def __init__(self, robot: RobotModel, mounted: Array, fixed: Array, q_seed: Array | None = None, *,
                 eye_to_hand: bool = False):
        super().__init__(robot, mounted, fixed, q_seed, eye_to_hand=eye_to_hand)
        self.command_labels = tuple(f"{name}_dot" for name in robot.joint_names)
        self._inverse_speed = 1.0 / self.limits.velocity

    def initial_state(self, start: Array) -> Array:
        return self.start_positions(start)

    def applied(self, command: Array) -> Array:
        """The command scaled uniformly under the velocity limits (the direction of motion is kept)."""
        ratio = float((np.abs(command) * self._inverse_speed).max())
        return command / ratio if ratio > 1.0 else command

    def camera_twist(self, state: Array, command: Array) -> Array:
        return self.jacobian(state) @ self.applied(command)

    def step(self, state: Array, command: Array, dt: float) -> Array:
        applied = self.applied(command)
        if applied is not command:
            self.saturated += 1
        return state + applied * dt


class ArmState(NamedTuple):
    """The state of a torque-controlled robot: joint positions and velocities."""

    q: Array
    v: Array


class TorqueArm(_Arm):
    """A robot under torque control with its dynamic model (module docstring)."""

    command_name = "joint torques"

    def __init__(self, robot: RobotModel, mounted: Array, fixed: Array, q_seed: Array | None = None, *,
                 eye_to_hand: bool = False, integration_step: float = 1e-3, torque_update: str = "servo"):
        super().__init__(robot, mounted, fixed, q_seed, eye_to_hand=eye_to_hand)
        self.command_labels = tuple(f"u_{name}" for name in robot.joint_names)
        self.integration_step = integration_step
        if torque_update not in TORQUE_UPDATES:
            raise ValueError(f"torque_update must be one of {TORQUE_UPDATES}")
        self.torque_update = torque_update
        self._servo: tuple[Array, Array] | None = None

    def hold(self, held: Array, damping: Array) -> None:
        """For the next period, with ``torque_update = "servo"``: u(q, q_dot) = held + g(q) - damping q_dot
        at every integration step (the law calls this with its visual term and its D)."""
        self._servo = (held, damping)

    @staticmethod
    def positions(state: ArmState) -> Array:
        return state.q

    @staticmethod
    def velocities(state: ArmState) -> Array:
        return state.v

    def gravity(self, state: ArmState) -> Array:
        return self.robot.gravity(state.q)

    def initial_state(self, start: Array) -> ArmState:
        return ArmState(self.start_positions(start), np.zeros(self.dof))

    def camera_twist(self, state: ArmState, command: Array) -> Array:
        """The camera twist at the start of the period (the command changes it only through the dynamics)."""
        return self.jacobian(state) @ state.v

    def step(self, state: ArmState, command: Array, dt: float) -> ArmState:
        limit = self.limits.effort
        servo, self._servo = self._servo, None
        clipped = [False]
        if servo is None or self.torque_update == "sample":
            u = np.clip(command, -limit, limit)
            clipped[0] = bool((u != command).any())

            def torque(q: Array, v: Array) -> Array:
                return u
        else:
            held, damping = servo
            gravity = self.robot.gravity

            def torque(q: Array, v: Array) -> Array:
                wanted = held + gravity(q) - damping @ v
                applied = np.clip(wanted, -limit, limit)
                if not clipped[0] and (applied != wanted).any():
                    clipped[0] = True
                return applied
        out = integrate(self.robot, state, torque, dt, self.integration_step)
        self.saturated += clipped[0]
        return out


#: when the torque law's joint terms are evaluated: every integration step, or once per sample
TORQUE_UPDATES = ("servo", "sample")


def integrate(robot: RobotModel, state: ArmState, torque, duration: float, step: float) -> ArmState:  # type: ignore[no-untyped-def]
    """The dynamic model under the torques ``torque(q, q_dot)`` (an array: a constant torque) for
    ``duration`` s: classical RK4 with steps of at most ``step`` s (shortened so the period is met exactly);
    the torque is evaluated once per step, at its start (the servo's sample-and-hold)."""
    q, v = state.q, state.v
    accel = robot.acceleration
    constant = not callable(torque)
    n = max(1, math.ceil(duration / step - 1e-9))
    h = duration / n
    for _ in range(n):
        u = torque if constant else torque(q, v)
        a1 = accel(q, v, u)
        q2, v2 = q + 0.5 * h * v, v + 0.5 * h * a1
        a2 = accel(q2, v2, u)
        q3, v3 = q + 0.5 * h * v2, v + 0.5 * h * a2
        a3 = accel(q3, v3, u)
        q4, v4 = q + h * v3, v + h * a3
        a4 = accel(q4, v4, u)
        q = q + (h / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4)
        v = v + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    return ArmState(q, v)


def robot_report(platform: _Arm):  # type: ignore[no-untyped-def]
    """The ``robot`` section of a robot run's JSON: the model, its joints and limits, how often the
    platform saturated its command, and (per measurement, with the trajectory) the joint positions."""
    robot = platform.robot

    def report(result, trajectory: bool) -> dict:  # type: ignore[no-untyped-def,type-arg]
        command = result.command
        peak = np.abs(command).max(axis=0) if len(command) else np.zeros(robot.dof)
        limit = robot.limits.effort if isinstance(platform, TorqueArm) else robot.limits.velocity
        section = {
            "model": robot.name, "control": "torque" if isinstance(platform, TorqueArm) else "velocity",
            "joint_names": list(robot.joint_names), "joint_kinds": list(robot.joint_kinds),
            "lower": robot.limits.lower.tolist(), "upper": robot.limits.upper.tolist(),
            "velocity_limit": robot.limits.velocity.tolist(), "effort_limit": robot.limits.effort.tolist(),
            "saturated_steps": platform.saturated, "peak_command": peak.tolist(),
            "peak_command_over_limit": (peak / limit).tolist(),
            "final_joints": result.joints[-1].tolist(),
        }
        return {"robot": section}

    return report
