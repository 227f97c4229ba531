"""The Result of a run: what the loop recorded, as numpy arrays, and its JSON.

Arrays have one row per measured iteration k = 0..K (K = ``iterations``) and,
for what was applied between measurements, one row per step (K rows):

- ``cMo`` (K+1, 4, 4): the target in the camera frame (the platform's camera);
- ``wMc``, ``wMo`` (K+1, 4, 4): the camera and the target in the platform's world (``world``, in words:
  the target's frame, the robot's base, a moving target's start frame); ``moving`` says which of the two
  the command moves;
- ``features``, ``error`` (s - s*), ``error_norm``, ``condition`` (of the
  matrix the law inverts, L-hat J), ``in_view``; ``error_units`` names the unit
  of each component of e ("" for normalised coordinates, "px", "m", "rad");
- ``velocity`` (K, 6): always the camera's twist relative to the target, in
  the camera frame (eye-to-hand: the equivalent camera twist -cVo v_e);
- ``command`` (K, n): what the platform was commanded (the camera twist of a
  free camera, an end-effector twist, joint velocities), ``command_labels``;
- ``joints`` (K+1, n) for a platform with joints, else None;
- ``series``: named extra series (the L-hat error of learned and Broyden
  estimates, the singular values of the inverted matrix, ...);
- ``sections``: what the run's parts add to its JSON ("robot", "planning",
  "stereo"), which tells a reader what kind of run it is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Callable

import numpy as np

from ..camera import transform_points
from ..geometry import inverse, inverse_all, thetau_from_rotation
from ..scenario import Scenario

Array = np.ndarray


@dataclass(eq=False)
class Result:
    """A recorded run. Arrays have one row per measured iteration (0..iterations), velocities one per step."""

    title: str
    scenario: Scenario
    stop_reason: str
    iterations: int
    dt: float
    feature_labels: tuple[str, ...]
    desired_features: Array  # (k,)
    t: Array  # (K+1,)
    cMo: Array  # (K+1, 4, 4)
    features: Array  # (K+1, k)
    error: Array  # (K+1, k)
    error_norm: Array  # (K+1,)
    velocity: Array  # (K, 6)
    condition: Array  # (K+1,) condition number of L-hat
    in_view: Array  # (K+1,) how many target points project inside the image
    n_points: int
    #: (K+1,) ||L-hat - L||_F / ||L||_F at each iteration, for learned and Broyden estimates (else None)
    estimate_error: Array | None = None
    extra: dict[str, Any] = field(default_factory=dict)
    #: (K, n) the platform's command at each step (None, for a Result made by hand: the same as ``velocity``)
    command_series: Array | None = None
    command_labels: tuple[str, ...] = ("vx", "vy", "vz", "wx", "wy", "wz")
    #: what the command is, in words ("camera twist", "end-effector twist", "joint velocities")
    command_name: str = "camera twist"
    #: (K+1, n) joint positions of a platform with joints, else None
    joints: Array | None = None
    #: named extra series, one row per measurement or per step
    series: dict[str, Array] = field(default_factory=dict)
    #: what the run's parts add to its JSON: functions (result, trajectory) -> {key: value} (the stereo study's
    #: section)
    reports: tuple[Callable[["Result", bool], dict[str, Any]], ...] = ()
    #: (K+1, 4, 4) the camera and the target in the world at each measurement (the platform's
    #: ``world_poses``; for a Result made by hand, the target's frame: wMc = cMo^-1, wMo = I)
    wMc: Array | None = None
    wMo: Array | None = None
    #: which part moves relative to the world ("camera", "target", "camera and target"), and what the world
    #: is, in words ("the target's frame", "the robot's base", "the target's start frame")
    moving: str = "camera"
    world: str = "the target's frame"
    #: the unit of each component of e, from the task's features ("" for normalised coordinates and other
    #: dimensionless values, "px", "m", "rad"; for a Result made by hand, "" each)
    error_units: tuple[str, ...] = ()
    #: what the task's features call themselves (``Task.name``), or None: named by ``scenario.features``
    feature_name: str | None = None

    def __repr__(self) -> str:
        """One line (a notebook prints it; the dataclass's own repr printed every array, 28,028 characters)."""
        return (f"<Result {self.title!r}: {self.stop_reason} after {self.iterations} iterations "
                f"(t = {self.iterations * self.dt:.2f} s), ||e|| = {self.final_error_norm:.3g}>")

    def __post_init__(self) -> None:
        if not self.error_units:
            self.error_units = ("",) * len(self.feature_labels)
        if self.wMc is None:
            self.wMc = inverse_all(self.cMo)
        if self.wMo is None:
            self.wMo = np.broadcast_to(np.eye(4), self.cMo.shape).copy()

    @property
    def command(self) -> Array:
        """(K, n) what the platform was commanded at each step."""
        return self.velocity if self.command_series is None else self.command_series

    @property
    def converged(self) -> bool:
        return self.stop_reason == "converged"

    @property
    def time(self) -> float:
        """Time of the last measurement, s (iterations x dt)."""
        return self.iterations * self.dt

    @property
    def final_cMo(self) -> Array:
        return self.cMo[-1]

    @property
    def final_error_norm(self) -> float:
        return float(self.error_norm[-1])

    @cached_property
    def sections(self) -> dict[str, Any]:
        """What the run's parts add to its JSON without the trajectory (``reports``), by key: "robot",
        "planning", "stereo" for the runs that have them."""
        out: dict[str, Any] = {}
        for report in self.reports:
            out.update(report(self, False))
        return out

    @property
    def tracking(self) -> bool:
        """True when the camera tracks a target that moves on its own (``moving`` is "camera and
        target": a ``[target_motion]``); its pose is then ``series["target_pose"]``, ``wMo``."""
        return self.moving == "camera and target"

    @property
    def oMc(self) -> Array:
        """(K+1, 4, 4) the camera in the target's frame (its pose relative to the target, whatever moves)."""
        return inverse_all(self.cMo)

    @cached_property
    def image_points(self) -> Array:
        """(K+1, N, 2) pixel coordinates of the target points in the true image (what the camera sees)."""
        points_c = np.einsum("kij,nj->kni", self.cMo[:, :3, :3], self.scenario.target.build().points)
        points_c += self.cMo[:, None, :3, 3]
        camera = self.scenario.camera
        return camera.normalized_to_pixel(camera.project_normalized(points_c))

    @cached_property
    def desired_image_points(self) -> Array:
        """(N, 2) pixel coordinates of the target points seen from the goal pose."""
        points_c = transform_points(self.scenario.cdMo, self.scenario.target.build().points)
        camera = self.scenario.camera
        return camera.normalized_to_pixel(camera.project_normalized(points_c))

    @property
    def camera_path(self) -> Array:
        """(K+1, 3) camera origin in the target's frame, m (``oMc``): the path relative to the target."""
        return self.oMc[:, :3, 3]

    @property
    def final_pose_error(self) -> tuple[float, float]:
        """(translation m, rotation deg) between the final camera and the goal camera; for a single point
        (target kind "point"), the point's distance from its goal position and nan (it has no orientation)."""
        if self.scenario.target.kind == "point":
            position = np.array(self.scenario.target.position, dtype=float)[None]
            final, goal = transform_points(self.final_cMo, position)[0], transform_points(self.scenario.cdMo, position)[0]
            return float(np.linalg.norm(final - goal)), math.nan
        cdMc = self.scenario.cdMo @ inverse(self.final_cMo)
        return float(np.linalg.norm(cdMc[:3, 3])), float(np.degrees(np.linalg.norm(thetau_from_rotation(cdMc[:3, :3]))))

    @property
    def local_minimum(self) -> bool:
        """True when the camera stopped moving while the error did not vanish: L-hat^+ e ~ 0, e != 0.

        Rule: the run hit max_iterations, the last velocity is below 1% of the
        largest one relative to how much the error decreased
        (||v_K|| / max ||v|| < 0.01 ||e_K|| / ||e_0||), and ||e_K|| is still
        above 10 x tolerance.
        """
        if self.stop_reason != "max_iterations" or len(self.velocity) == 0:
            return False
        speeds = np.linalg.norm(self.velocity, axis=1)
        if speeds.max() == 0.0 or self.error_norm[0] == 0.0:
            return False
        error_ratio = self.error_norm[-1] / self.error_norm[0]
        return bool(speeds[-1] / speeds.max() < 0.01 * error_ratio
                    and self.error_norm[-1] > 10 * self.scenario.control.tolerance)

    def to_dict(self, trajectory: bool = True) -> dict[str, Any]:
        """The JSON structure of README's "The JSON result" (non-finite numbers become None)."""
        translation_error, rotation_error = self.final_pose_error
        out: dict[str, Any] = {
            "title": self.title,
            "source": self.scenario.source,
            "law": self.scenario.control.law,
            "features_type": self.scenario.features,
            "camera_mount": "eye_to_hand" if self.moving == "target" else "eye_in_hand",
            "stop_reason": self.stop_reason,
            "converged": self.converged,
            "local_minimum": self.local_minimum,
            "iterations": self.iterations,
            "time": self.time,
            "final_error_norm": self.final_error_norm,
            "final_cMo": self.final_cMo.tolist(),
            "final_translation_error": translation_error,
            "final_rotation_error_deg": rotation_error,
            "feature_labels": list(self.feature_labels),
            "error_units": list(self.error_units),
            "desired_features": self.desired_features.tolist(),
            "notes": list(self.scenario.notes),
            "world": self.world,
            "moving": self.moving,
            **self.extra,
        }
        if trajectory:
            out["trajectory"] = {
                "t": self.t.tolist(),
                "error_norm": self.error_norm.tolist(),
                "cMo": self.cMo.tolist(),
                "wMc": self.wMc.tolist(),
                "wMo": self.wMo.tolist(),
                "velocity": self.velocity.tolist(),
                "features": self.features.tolist(),
                "condition": self.condition.tolist(),
                "in_view": self.in_view.tolist(),
            }
            if self.estimate_error is not None:
                out["trajectory"]["estimate_error"] = self.estimate_error.tolist()
            out["trajectory"]["command"] = self.command.tolist()
            if self.joints is not None:
                out["trajectory"]["joints"] = self.joints.tolist()
        for report in self.reports:
            out.update(report(self, trajectory))
        return finite_or_none(out)


def finite_or_none(value: Any) -> Any:
    """A JSON-ready copy where every non-finite float is None."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: finite_or_none(v) for k, v in value.items()}
    if isinstance(value, list):
        return [finite_or_none(v) for v in value]
    return value
