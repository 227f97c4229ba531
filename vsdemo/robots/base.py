"""What a platform is: the thing the law moves.

A platform (ViSP's ``vpRobot``, Modern Robotics' state-in, state-out steps)

- holds a **state**: an opaque value the loop passes back to it (a pose for
  the free-flying platforms; joint positions and velocities for a robot),
  starting from ``initial_state(start)``, the scenario's start pose
  (``start.cMo``);
- gives the **camera pose** for a state: ``cMo``, the target in the frame of
  the camera whose features the task measures;
- gives the **Jacobian** ``J = cVe eJe`` (6 x n) that maps its command to the
  camera's twist relative to the target, as the controller believes it (None
  means the identity: the command *is* the camera twist);
- turns a command into the **equivalent camera twist** (the true one, which a
  Result records as ``velocity``);
- applies a command for one period: ``step(state, command, dt) -> state``;
- declares its **limits** (None: none) and says when a state breaks them
  (``limit_violation``);
- says **where everything is**: ``world_poses(states, cMo)``, the camera and
  the target in its world along a run (the target's frame for a free camera,
  the robot's base for a robot, the target's start frame for a moving
  target), ``world`` in words, and which part moves (``moving``).

``PlatformBase`` gives the defaults (a fixed target whose frame is the world,
no limits, nothing more to record): a platform states only what differs.

The law sees only e, L-hat and J; the loop only calls these methods, so a new
platform (a camera on a rail, a pan-tilt head, a SCARA) is one new class.
"""

from __future__ import annotations

from typing import Any, Protocol, Sequence

import numpy as np
from numpy.typing import NDArray

from ..geometry import inverse_all

Array = NDArray[np.float64]

#: the six components of a twist, for labels
TWIST_LABELS = ("vx", "vy", "vz", "wx", "wy", "wz")


class Platform(Protocol):
    """The interface every platform implements (see the module docstring)."""

    #: the size n of the command
    dof: int
    #: one label per command component, e.g. ("vx", ..., "wz") or ("q1_dot", "q2_dot")
    command_labels: tuple[str, ...]
    #: what the command is, in words, for plots: "camera twist", "end-effector twist", "joint velocities"
    command_name: str
    #: which part the command moves relative to the world: "camera", "target", or "camera and target"
    moving: str
    #: the world frame of ``world_poses``, in words ("the target's frame", "the robot's base")
    world: str
    #: True when the run must use all its iterations (a moving target is never "converged")
    holds_run: bool

    def initial_state(self, start: Array) -> Any: ...

    def camera_pose(self, state: Any) -> Array: ...

    def jacobian(self, state: Any) -> Array | None: ...

    def camera_twist(self, state: Any, command: Array) -> Array: ...

    def step(self, state: Any, command: Array, dt: float) -> Any: ...

    def joints(self, state: Any) -> Array | None: ...

    def limit_violation(self, state: Any) -> str | None: ...

    def record(self, state: Any) -> dict[str, Array]: ...

    def world_poses(self, states: Sequence[Any], cMo: Array) -> tuple[Array, Array]: ...


class PlatformBase:
    """The defaults of the Platform protocol: the target is fixed and its frame is the world, the camera is
    what moves, there are no joint limits and nothing to record beside the camera pose."""

    moving = "camera"
    world = "the target's frame"
    holds_run = False
    limits = None

    def limit_violation(self, state: Any) -> str | None:
        """Why ``state`` is out of the platform's range, in words, or None (the loop stops ``joint_limit``)."""
        return None

    def record(self, state: Any) -> dict[str, Array]:
        """Named values the Result keeps per measurement beside the camera pose (a moving target's pose)."""
        return {}

    def world_poses(self, states: Sequence[Any], cMo: Array) -> tuple[Array, Array]:
        """(wMc, wMo), (K+1, 4, 4) each: the camera and the target in the world at each measured state, the
        camera poses ``cMo`` (K+1, 4, 4) of which the loop has already recorded. Here the world is the
        target's frame: wMo = I and wMc = cMo^-1."""
        return inverse_all(cMo), np.broadcast_to(np.eye(4), cMo.shape).copy()


class FreeFlyingPlatform(PlatformBase):
    """What the free-flying platforms share: a 6-dof twist command, no joints, no limits, and a state that
    is the scenario's start pose itself."""

    dof = 6
    command_labels = TWIST_LABELS
    command_name = "camera twist"

    @staticmethod
    def initial_state(start: Array) -> Array:
        return np.array(start, dtype=float)

    @staticmethod
    def joints(state: Array) -> None:
        return None
