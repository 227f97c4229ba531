"""A target that moves in the world while the platform servoes on it (course 001, "Target tracking").

The motion is a displacement D(t) of the target in the world, applied to its
start pose: ``wMo(t) = D(t) wMo(0)`` (the world of a free camera is the
target's start frame: ``wMo(0) = I``). Three kinds, each from ``start_time``
on (before it the target rests):

- ``constant``: a constant twist (v, w) in the world frame, D(t) = exp((v, w) t);
- ``sinusoid``: a translation ``amplitude sin(2 pi t / period)`` along a world axis;
- ``circle``: a translation on a circle of ``radius`` about a world axis
  through the target's start position, one turn per ``period``, starting at
  the start position.

``MovingTarget`` wraps any platform: the camera pose is the platform's, seen
against the moved target, ``cMo(t) = cMo_platform inv(wMo(0)) D(t) wMo(0)``;
the law's J is the platform's (the law commands the camera, not the target);
the recorded ``velocity`` is the camera's twist relative to the target over
the step, ``v_c - cVo xi_o``, with xi_o the target's own twist (its frame)
over the same step. A tracking run never counts as converged (it lasts
``max_iterations``), and it records the target's path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from ..geometry import exp_se3, inverse, log_se3, twist_transform
from .base import Array, PlatformBase

MOTIONS = ("constant", "sinusoid", "circle")


@dataclass(frozen=True)
class TargetMotion:
    """D(t), the target's displacement in the world (module docstring). Lengths m, angles rad, times s."""

    kind: str
    twist: tuple[float, ...] = (0.0,) * 6
    axis: tuple[float, float, float] = (1.0, 0.0, 0.0)
    amplitude: float = 0.0
    radius: float = 0.0
    period: float = 1.0
    start_time: float = 0.0

    def displacement(self, t: float, start_position: Array | None = None) -> Array:
        """D(t) (4 x 4); ``start_position`` is the target's start position in the world (for the circle)."""
        tau = max(0.0, t - self.start_time)
        if self.kind == "constant":
            return exp_se3(np.array(self.twist) * tau)
        D = np.eye(4)
        axis = np.array(self.axis) / np.linalg.norm(self.axis)
        phase = 2.0 * math.pi * tau / self.period
        if self.kind == "sinusoid":
            D[:3, 3] = self.amplitude * math.sin(phase) * axis
            return D
        # circle: the start position turned about the axis through the centre one radius away from it
        u = np.cross(axis, [1.0, 0.0, 0.0])
        if np.linalg.norm(u) < 1e-6:
            u = np.cross(axis, [0.0, 1.0, 0.0])
        u = u / np.linalg.norm(u)
        w = np.cross(axis, u)
        D[:3, 3] = self.radius * ((math.cos(phase) - 1.0) * u + math.sin(phase) * w)
        return D


class MovingState(NamedTuple):
    """The wrapped platform's state and the time."""

    inner: Any
    t: float


class MovingTarget(PlatformBase):
    """A platform whose target moves (module docstring)."""

    holds_run = True

    def __init__(self, platform: Any, motion: TargetMotion, wMo0: Array | None = None):
        self.platform = platform
        self.motion = motion
        self.wMo0 = np.eye(4) if wMo0 is None else np.asarray(wMo0, dtype=float)
        self.oMw0 = inverse(self.wMo0)
        self.dof = platform.dof
        self.command_labels = platform.command_labels
        self.command_name = platform.command_name
        self.limits = platform.limits
        self.moving = "target" if platform.moving == "target" else "camera and target"
        self.world = platform.world if platform.world != PlatformBase.world else "the target's start frame"
        self.dt = 0.04  # set by initial_state's caller through step's dt; used for the recorded twist

    def __getattr__(self, name: str) -> Any:  # what the wrapped platform offers beside the protocol
        if name == "platform":
            raise AttributeError(name)
        return getattr(self.platform, name)

    def target_pose(self, t: float) -> Array:
        """wMo(t), the target in the world."""
        return self.motion.displacement(t, self.wMo0[:3, 3]) @ self.wMo0

    def _moved(self, t: float) -> Array:
        """oMo(t): the target at t in its start frame."""
        return self.oMw0 @ self.target_pose(t)

    def initial_state(self, start: Array) -> MovingState:
        return MovingState(self.platform.initial_state(start), 0.0)

    def camera_pose(self, state: MovingState) -> Array:
        return self.platform.camera_pose(state.inner) @ self._moved(state.t)

    def joint_jacobian(self, q: Array) -> Array:
        """The carried platform's J(q) (a robot's; AttributeError for a free camera)."""
        return self.platform.joint_jacobian(q)

    def jacobian(self, state: MovingState) -> Array | None:
        return self.platform.jacobian(state.inner)

    def camera_twist(self, state: MovingState, command: Array) -> Array:
        """The camera's twist relative to the target over the next step: v_c - cVo xi_o."""
        v_c = self.platform.camera_twist(state.inner, command)
        dt = self.dt
        xi_o = log_se3(inverse(self.target_pose(state.t)) @ self.target_pose(state.t + dt)) / dt
        return v_c - twist_transform(self.camera_pose(state)) @ xi_o

    def step(self, state: MovingState, command: Array, dt: float) -> MovingState:
        self.dt = dt
        return MovingState(self.platform.step(state.inner, command, dt), state.t + dt)

    def joints(self, state: MovingState) -> Array | None:
        return self.platform.joints(state.inner)

    def limit_violation(self, state: MovingState) -> str | None:
        return self.platform.limit_violation(state.inner)

    def world_poses(self, states, cMo: Array) -> tuple[Array, Array]:  # type: ignore[no-untyped-def]
        """The wrapped platform's camera in its world (the target's start frame, or the robot's base), and
        the target where its motion has taken it, wMo(t)."""
        inner = [state.inner for state in states]
        unmoved = np.array([self.platform.camera_pose(state) for state in inner])
        wMc, _ = self.platform.world_poses(inner, unmoved)
        return wMc, np.array([self.target_pose(state.t) for state in states])

    def record(self, state: MovingState) -> dict[str, Array]:
        """The target's pose wMo(t) in the world at this measurement (the app draws its path)."""
        return {"target_pose": self.target_pose(state.t)}
