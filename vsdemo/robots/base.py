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
- declares its **limits** (None: none).

The law sees only e, L-hat and J; the loop only calls these methods, so a new
platform (a camera on a rail, a pan-tilt head, a SCARA) is one new class.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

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

    def initial_state(self, start: Array) -> Any: ...

    def camera_pose(self, state: Any) -> Array: ...

    def jacobian(self, state: Any) -> Array | None: ...

    def camera_twist(self, state: Any, command: Array) -> Array: ...

    def step(self, state: Any, command: Array, dt: float) -> Any: ...

    def joints(self, state: Any) -> Array | None: ...


class FreeFlyingPlatform:
    """What the free-flying platforms share: a 6-dof twist command, no joints, no limits, and a state that
    is the scenario's start pose itself."""

    dof = 6
    command_labels = TWIST_LABELS
    command_name = "camera twist"
    limits = None

    @staticmethod
    def initial_state(start: Array) -> Array:
        return np.array(start, dtype=float)

    @staticmethod
    def joints(state: Array) -> None:
        return None
