"""Free-flying end-effectors: a 6-dof flange commanded by its own twist v_e (frame e).

- ``CameraOnEndEffector``: eye-in-hand, the camera (or a stereo rig's frame)
  sits on the flange at ``eMc``. State: ``eMo``, the target in the flange
  frame; ``wMe <- wMe exp(v_e dt)``, so ``eMo <- exp(-v_e dt) eMo``; the camera
  twist is ``v_c = cVe v_e``: ``J = cVe``.
- ``TargetOnEndEffector``: eye-to-hand, the camera is fixed and the target
  rides on the flange (its frame is the flange's). State: ``cMo``;
  ``cMo <- cMo exp(v_e dt)``; the camera moves relative to the target with
  ``v_c = -cVo v_e`` (course 001: v_q = -v_o): ``J = -cVo``, computed with the
  camera pose the controller believes in (``extrinsic_error`` @ cMo).
"""

from __future__ import annotations

import numpy as np

from ..geometry import exp_se3, exp_se3_rows, inverse, twist_transform
from .base import Array, FreeFlyingPlatform


class CameraOnEndEffector(FreeFlyingPlatform):
    """Eye-in-hand: a free-flying flange carrying the camera at ``eMc`` (its state is eMo).

    >>> platform = CameraOnEndEffector(np.eye(4))
    >>> eMo = np.eye(4); eMo[2, 3] = 1.0
    >>> float(platform.step(eMo, np.array([0.0, 0.0, 0.5, 0.0, 0.0, 0.0]), 0.2)[2, 3])
    0.9
    """

    command_name = "end-effector twist"

    def __init__(self, eMc: Array):
        self.eMc = np.asarray(eMc, dtype=float)
        self.cMe = inverse(self.eMc)
        self.cVe = twist_transform(self.cMe)
        self._identity = bool(np.array_equal(self.eMc, np.eye(4)))

    def camera_pose(self, state: Array) -> Array:
        return state if self._identity else self.cMe @ state

    def jacobian(self, state: Array) -> Array | None:
        return None if self._identity else self.cVe

    def camera_twist(self, state: Array, command: Array) -> Array:
        return command if self._identity else self.cVe @ command

    def step(self, state: Array, command: Array, dt: float) -> Array:
        return np.array(exp_se3_rows(*(command * -dt).tolist())) @ state


class TargetOnEndEffector(FreeFlyingPlatform):
    """Eye-to-hand: a fixed camera, the target on a free-flying flange; the controller believes the
    camera is turned by ``extrinsic_error`` (a rotation, 4 x 4) from where it is (its state is cMo).

    >>> platform = TargetOnEndEffector(np.eye(4))
    >>> cMo = np.eye(4); cMo[2, 3] = 1.0
    >>> v_e = np.array([0.0, 0.0, 0.5, 0.0, 0.0, 0.0])          # the target moves away along z
    >>> platform.camera_twist(cMo, v_e)[:3] + 0.0               # as if the camera moved back
    array([ 0. ,  0. , -0.5])
    """

    command_name = "end-effector twist"
    moving = "target"
    world = "the target's frame at the goal (the fixed camera where the goal camera is)"

    def __init__(self, extrinsic_error: Array, wMc: Array | None = None):
        self.extrinsic_error = np.asarray(extrinsic_error, dtype=float)
        #: where the fixed camera is in the world (build: cdMo^-1, so that the target ends at the origin)
        self.wMc = np.eye(4) if wMc is None else np.asarray(wMc, dtype=float)

    def world_poses(self, states, cMo: Array) -> tuple[Array, Array]:  # type: ignore[no-untyped-def]
        """The camera stays at ``wMc``; the target is where the camera sees it: wMo = wMc cMo."""
        return np.broadcast_to(self.wMc, cMo.shape).copy(), self.wMc @ cMo

    @staticmethod
    def camera_pose(state: Array) -> Array:
        return state

    def jacobian(self, state: Array) -> Array:
        return -twist_transform(self.extrinsic_error @ state)

    @staticmethod
    def camera_twist(state: Array, command: Array) -> Array:
        return -(twist_transform(state) @ command)

    @staticmethod
    def step(state: Array, command: Array, dt: float) -> Array:
        return state @ exp_se3(command * dt)
