"""The free-flying camera: it applies any twist exactly (ViSP's vpSimulatorCamera).

Its state is ``cMo``, the target in the camera frame; its command is the
camera twist v (camera frame), so its Jacobian is the identity. A twist held
for dt moves the camera by the screw motion exp(v dt): ``wMc <- wMc @ exp(v dt)``,
so the object seen from the camera becomes ``cMo <- exp(v dt)^-1 @ cMo = exp(-v dt) @ cMo``.
"""

from __future__ import annotations

import numpy as np

from ..geometry import exp_se3_rows
from .base import Array, FreeFlyingPlatform


class FreeFlyingCamera(FreeFlyingPlatform):
    """A camera with no kinematic limits: velocity in, pose out (its state is cMo)."""

    @staticmethod
    def move(cMo: Array, v: Array, dt: float) -> Array:
        """The object pose in the camera frame after applying twist v (camera frame) for dt seconds.

        >>> cMo = np.eye(4); cMo[2, 3] = 1.0
        >>> float(FreeFlyingCamera.move(cMo, np.array([0.0, 0.0, 0.5, 0.0, 0.0, 0.0]), 0.2)[2, 3])
        0.9
        """
        # -v dt on the six Python floats exp_se3_rows takes (cheaper than a numpy product, then tolist)
        return np.array(exp_se3_rows(*[-dt * c for c in v.tolist()])) @ cMo

    step = move

    @staticmethod
    def camera_pose(state: Array) -> Array:
        return state

    @staticmethod
    def jacobian(state: Array) -> None:
        return None

    @staticmethod
    def camera_twist(state: Array, command: Array) -> Array:
        return command
