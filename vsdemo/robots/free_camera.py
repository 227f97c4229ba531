"""The free-flying camera: it applies any twist exactly (ViSP's vpSimulatorCamera).

A twist v (camera frame) held for dt moves the camera by the screw motion
exp(v dt): ``wMc <- wMc @ exp(v dt)``, so the object seen from the camera
becomes ``cMo <- exp(v dt)^-1 @ cMo = exp(-v dt) @ cMo``.
"""

from __future__ import annotations

import numpy as np

from ..geometry import exp_se3_rows


class FreeFlyingCamera:
    """A camera with no kinematic limits: velocity in, pose out."""

    dof = 6

    @staticmethod
    def move(cMo: np.ndarray, v: np.ndarray, dt: float) -> np.ndarray:
        """The object pose in the camera frame after applying twist v (camera frame) for dt seconds.

        >>> cMo = np.eye(4); cMo[2, 3] = 1.0
        >>> float(FreeFlyingCamera.move(cMo, np.array([0.0, 0.0, 0.5, 0.0, 0.0, 0.0]), 0.2)[2, 3])
        0.9
        """
        return np.array(exp_se3_rows(*(v * -dt).tolist())) @ cMo
