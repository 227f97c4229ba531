"""The stereo study's seven laws as features (Cervera, Berry & Martinet; vsdemo/stereo.py has the equations).

A stereo rig measures one point twice: ``s = (u_l, v_l, u_r, v_r)``, the raw
pixels of the left and the right image (eq. 1). Each law regulates its own
function of it, ``f(s)`` (the pixels themselves, the 3D point from the
disparity, the right pixel with the depth...), with its own interaction
matrix, both computed on the **nominal** rig: the "believed camera" pattern
of the single-camera features. So a stereo law is a feature whose

- ``value`` is the measurement s (recorded, and what the tolerance is on:
  ||s - s*|| in pixels),
- ``law_error`` is ``f(s) - f(s*)``, what the law drives to zero,
- ``interaction`` is the law's L(s) for the twist of the rig's frame,
- ``rank`` is the law's design rank (3 for eq. 7), or None for the plain L^+.

The twist frame of the paper's matrices is the end-effector's (F_e); with the
rig at ``eMrig`` in e, L is right-multiplied by ``eVrig`` so that the
platform's ``J = rigVe`` gives back the paper's L J = L_e.
"""

from __future__ import annotations

import numpy as np

from ..geometry import twist_transform
from ..stereo import LAWS, StereoLaw, StereoRig, depth_from_disparity, point_depth_direct_interaction
from .base import Array, Observation

#: the measurement's labels: raw pixels of the left and the right image
STEREO_LABELS = ("u_l", "v_l", "u_r", "v_r")


class StereoObservation(Observation):
    """What a stereo rig measures at one pose: the raw pixel pair and the point in both true cameras."""

    __slots__ = ("pixels", "P_left", "P_right")

    def __init__(self, cMo: Array, pixels: Array, P_left: Array, P_right: Array):
        super().__init__(cMo, cMo, np.vstack([P_left, P_right]), np.empty((0, 2)))
        self.pixels, self.P_left, self.P_right = pixels, P_left, P_right


class StereoLawFeature:
    """One of the seven laws on the nominal rig ``rig``: s = the raw pixels, e = f(s) - f(s*), L = the law's."""

    labels = STEREO_LABELS
    units = ("px",) * len(STEREO_LABELS)
    uses_image = True
    params_are_depths = False

    def __init__(self, law: str, rig: StereoRig, *, plain_inverse: bool = False, as_printed: bool = False):
        self.law: StereoLaw = LAWS[law]
        self.rig = rig
        self.rank = None if plain_inverse else self.law.design_rank
        interaction = self.law.interaction
        if law == "point_2d_z_direct" and as_printed:
            interaction = lambda s, rig: point_depth_direct_interaction(s, rig, as_printed=True)  # noqa: E731
        self._interaction = interaction
        eMrig = np.asarray(rig.eMrig, dtype=float)
        self._eVrig = None if np.array_equal(eMrig, np.eye(4)) else twist_transform(eMrig)

    def value(self, obs: Observation) -> Array:
        return obs.pixels  # type: ignore[attr-defined]

    def params(self, obs: Observation) -> Array:
        return np.empty(0)

    def error(self, s: Array, s_star: Array) -> Array:
        return s - s_star

    def law_error(self, s: Array, s_star: Array) -> Array:
        with np.errstate(divide="ignore", invalid="ignore"):
            return self.law.feature(s, self.rig) - self.law.feature(s_star, self.rig)

    def interaction(self, s: Array, params: Array) -> Array:
        with np.errstate(divide="ignore", invalid="ignore"):
            L = self._interaction(s, self.rig)
        return L if self._eVrig is None else L @ self._eVrig

    def series(self, s: Array) -> dict[str, float]:
        """z-hat, the disparity depth on the nominal rig (m)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return {"z_hat": float(depth_from_disparity(s, self.rig))}
