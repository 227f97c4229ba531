"""Interim: a ``camera.model = "stereo"`` scenario run by the stereo study's own loop (vsdemo.stereo)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from ..camera import transform_points
from ..geometry import inverse
from ..scenario import Scenario
from .. import stereo
from .result import Result, finite_or_none

Array = np.ndarray

# --------------------------------------------------------------------------- stereo scenarios


def stereo_config(scenario: Scenario) -> stereo.StereoConfig:
    """The stereo study's run that a ``camera.model = "stereo"`` scenario describes.

    The world is the object frame; ``start.cMo`` / ``goal.cdMo`` place the object in the
    end-effector frame; the desired pixels are the goal point projected through the nominal
    rig (what the controller believes), as the paper gives s* in pixels.
    """
    setup, control = scenario.stereo, scenario.control
    assert setup is not None, "not a stereo scenario"
    point_o = np.array(scenario.target.position, dtype=float)
    desired = setup.rig.centred(setup.rig.project(transform_points(scenario.cdMo, point_o[None])[0]))
    secondary = setup.secondary
    circle = secondary.kind == "circle"
    positioning = secondary.start_iteration if circle else control.max_iterations
    return stereo.StereoConfig(
        law=control.law, nominal=setup.rig, error=setup.error, point_w=tuple(point_o),
        wMe_start=inverse(scenario.cMo), desired_centred=tuple(desired), dt=control.dt,
        positioning_iterations=positioning, secondary_iterations=control.max_iterations - positioning,
        gain=control.gain, secondary_gain=secondary.gain, amplitude=secondary.amplitude,
        omega=math.radians(secondary.omega_deg), rank="design" if control.inverse == "design_rank" else None,
        secondary="projected" if circle else "none", as_printed=control.as_printed,
        tolerance=control.tolerance, pixel_sigma=scenario.noise.pixel_sigma,
        seed=scenario.noise.seed, stop_out_of_view=control.stop_out_of_view)


#: the stereo measurement's labels, raw pixels of the left and the right image
STEREO_LABELS = ("u_l", "v_l", "u_r", "v_r")


@dataclass(eq=False)
class StereoRun(Result):
    """A stereo scenario's run: a Result whose ``cMo`` is the object in the end-effector frame
    (eMo), ``features`` the pixel pair s = (u_l, v_l, u_r, v_r) and ``error`` s - s* (pixels);
    ``study`` is the stereo study's record (both true cameras, the law's own error, z-hat, phases)."""

    study: stereo.StereoResult = field(kw_only=True)

    @property
    def law(self) -> stereo.StereoLaw:
        return stereo.LAWS[self.scenario.control.law]

    @property
    def has_secondary_task(self) -> bool:
        return self.scenario.stereo is not None and self.scenario.stereo.secondary.kind == "circle"

    @property
    def rig_miscalibrated(self) -> bool:
        """Does the true rig differ from the nominal one (a desired pair it may not reach)?"""
        return self.scenario.stereo is not None and self.scenario.stereo.error != stereo.CalibrationError()

    @cached_property
    def image_points(self) -> Array:
        """(K+1, 1, 2) the point in the left image (``right_image_points`` for the right one)."""
        return self.features[:, None, :2].copy()

    @cached_property
    def right_image_points(self) -> Array:
        return self.features[:, None, 2:].copy()

    @cached_property
    def desired_image_points(self) -> Array:
        return self.desired_features[None, :2].copy()

    @property
    def final_pose_error(self) -> tuple[float, float]:
        """(distance of the point from its goal position in frame e, m; nan: a point has no orientation)."""
        position = np.array(self.scenario.target.position, dtype=float)[None]
        final = transform_points(self.final_cMo, position)[0]
        goal = transform_points(self.scenario.cdMo, position)[0]
        return float(np.linalg.norm(final - goal)), math.nan

    def to_dict(self, trajectory: bool = True) -> dict[str, Any]:
        out = super().to_dict(trajectory)
        study, law = self.study, self.law
        wMl, wMr = study.camera_poses()
        section: dict[str, Any] = {
            "law": law.name, "law_title": law.title, "equations": law.equations, "twist_frame": law.twist_frame,
            "inverse": self.scenario.control.inverse, "design_rank": law.design_rank,
            "secondary": self.scenario.stereo.secondary.kind if self.scenario.stereo else "none",
            **study.summary(),
            "final_left_cMo": inverse(wMl[-1]).tolist(), "final_right_cMo": inverse(wMr[-1]).tolist(),
        }
        if trajectory:
            section["trajectory"] = {"phase": study.phase.tolist(), "z_hat": study.z_hat.tolist(),
                                     "law_error": study.error.tolist(), "omega_z": study.omega_z.tolist()}
        out["stereo"] = finite_or_none(section)
        return out


def simulate_stereo_scenario(scenario: Scenario) -> StereoRun:
    """Run a ``camera.model = "stereo"`` scenario (vsdemo.stereo.simulate_stereo) as a Result."""
    study = stereo.simulate_stereo(stereo_config(scenario))
    eMo = np.array([inverse(wMe) for wMe in study.wMe])
    error = study.image_error
    return StereoRun(
        title=scenario.title, scenario=scenario, stop_reason=study.stop_reason, iterations=study.iterations,
        dt=scenario.control.dt, feature_labels=STEREO_LABELS, desired_features=study.s_star, t=study.t, cMo=eMo,
        features=study.s, error=error, error_norm=np.linalg.norm(error, axis=1), velocity=study.velocity,
        condition=study.condition, in_view=study.in_view_each.astype(int), n_points=1, study=study,
        command_name="end-effector twist")
