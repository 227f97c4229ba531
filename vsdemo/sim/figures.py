"""Figures of merit of a recorded run, the ones the lecture notes compare schemes by (000, "Comparison
Among Various Control Schemes"): how long the camera takes to settle, how long and how straight its path
is, how straight the image points move, and the peak command (torques for schemes A and C).

All are computed from a Result alone, in SI units; the lessons quote them and the tests check the quotes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..geometry import inverse_all, thetau_from_rotation
from .result import Result

Array = np.ndarray


def pose_errors(result: Result) -> tuple[Array, Array]:
    """(translation m, rotation deg) of every measured camera pose from the goal camera."""
    cdMc = result.scenario.cdMo[None] @ inverse_all(result.cMo)
    translation = np.linalg.norm(cdMc[:, :3, 3], axis=1)
    rotation = np.degrees([np.linalg.norm(thetau_from_rotation(R)) for R in cdMc[:, :3, :3]])
    return translation, np.asarray(rotation)


def settling_time(result: Result, translation: float = 1e-3, rotation_deg: float = 0.1) -> float:
    """The time after which the camera stays within ``translation`` m and ``rotation_deg`` of its goal pose
    (nan if it never settles)."""
    t_err, r_err = pose_errors(result)
    outside = np.flatnonzero((t_err > translation) | (r_err > rotation_deg))
    if len(outside) == 0:
        return 0.0
    k = int(outside[-1]) + 1
    return float(result.t[k]) if k < len(result.t) else math.nan


def path_length(result: Result) -> float:
    """The length of the camera origin's path, m."""
    return float(np.linalg.norm(np.diff(result.camera_path, axis=0), axis=1).sum())


def straight_line_deviation(result: Result) -> float:
    """The largest distance of the camera origin from the segment start -> end, over that segment's
    length (0 for a straight path)."""
    path = result.camera_path
    a, b = path[0], path[-1]
    ab = b - a
    length = float(np.linalg.norm(ab))
    u = np.clip((path - a) @ ab / length ** 2, 0.0, 1.0)
    return float(np.linalg.norm(path - (a + u[:, None] * ab), axis=1).max() / length)


def image_line_deviation(result: Result, points: tuple[int, ...] | None = None) -> float:
    """The largest distance of an image point's trajectory from the segment between its first and last
    positions, over that segment's length, over the points (all, or the task's ``points``)."""
    pixels = result.image_points
    worst = 0.0
    for i in (range(pixels.shape[1]) if points is None else points):
        track = pixels[:, i]
        a, b = track[0], track[-1]
        ab = b - a
        length = float(np.linalg.norm(ab))
        if length == 0.0:
            continue
        u = np.clip((track - a) @ ab / length ** 2, 0.0, 1.0)
        worst = max(worst, float(np.linalg.norm(track - (a + u[:, None] * ab), axis=1).max() / length))
    return worst


def peak_command(result: Result) -> Array:
    """The largest |command| of each component over the run (joint torques, N m or N, under torque
    control)."""
    command = result.command
    return np.abs(command).max(axis=0) if len(command) else np.zeros(command.shape[1])


def steady_window(result: Result) -> int:
    """The last iterations a tracking run's steady error is averaged over: the last tenth, at least 10."""
    return int(min(result.iterations + 1, max(10, (result.iterations + 1) // 10)))


def below_from(result: Result, level: float) -> int | None:
    """The first iteration from which ||e|| stays below ``level`` to the end of the run (None if it ends above)."""
    above = np.flatnonzero(np.asarray(result.error_norm) >= level)
    if len(above) == 0:
        return 0
    k = int(above[-1]) + 1
    return k if k < len(result.error_norm) else None


# ---------------------------------------------------------------------------------------------- the readout

#: how many significant digits the readout shows (a lesson quotes at most as many)
READOUT_DIGITS = 4
#: SI value -> shown value, per shown unit
_SHOWN = {"mm": 1e3, "%": 1e2}


@dataclass(frozen=True)
class Figure:
    """One line of a run's readout: what it is, its value in SI units (m, rad as degrees, s; a share as a
    fraction) and the unit it is shown in ("mm", "m", "°", "s", "%", "N m", "" ...)."""

    name: str
    value: float
    unit: str = ""
    #: which group of the readout it belongs to ("outcome", "pose", "paths", "tracking", "robot", "planning")
    group: str = "outcome"

    @property
    def shown(self) -> float:
        """The value in the unit it is shown in."""
        return self.value * _SHOWN.get(self.unit, 1.0)

    @property
    def text(self) -> str:
        """The value as the page prints it, with its unit: ``READOUT_DIGITS`` significant digits."""
        value = self.shown
        if not math.isfinite(value):
            return "undefined"
        if self.unit == "s" and 0.01 <= abs(value) < 1e4:  # times in hundredths, as the status says them
            number = f"{value:.2f}"
        elif self.unit == "iterations" or (float(value).is_integer() and abs(value) < 1e6 and self.unit in ("", "steps")):
            number = f"{int(value)}"
        else:  # its significant zeros kept: 160.99964 is "161.0", not "161"
            number = f"{value:#.{READOUT_DIGITS}g}".rstrip(".")
        return f"{number} {self.unit}".strip()


def readout(result: Result) -> tuple[Figure, ...]:
    """The figures a lesson quotes of a run, computed from the Result alone: the outcome (iterations, time,
    final ||e||), the camera's pose from the goal at the start and at the end, its path (length, how far off
    the straight segment, the image points' paths), the settling time, the tracking error of a run that
    follows a moving target or a planned reference, and a robot's joints and peak commands."""
    figures = [Figure("iterations", result.iterations, "iterations"),
               Figure("time", result.time, "s"),
               Figure("final ||e||", result.final_error_norm),
               Figure("largest ||e||", float(np.max(result.error_norm)))]
    if len(result.velocity):
        speeds = np.linalg.norm(result.velocity, axis=1)
        translation = np.linalg.norm(result.velocity[:, :3], axis=1)
        rotation = np.linalg.norm(result.velocity[:, 3:], axis=1)
        figures += [Figure("largest ||v|| (the camera twist's norm)", float(speeds.max())),
                    Figure("||v|| largest at iteration", int(np.argmax(speeds)), "iterations"),
                    Figure("camera speed at the start", float(translation[0]), "m/s"),
                    Figure("camera rotation speed at the start", float(rotation[0]), "rad/s"),
                    Figure("camera speed, largest", float(translation.max()), "m/s"),
                    Figure("camera rotation speed, largest", float(rotation.max()), "rad/s")]
    if result.converged and result.iterations > 0 and result.error_norm[0] > 0:
        figures.append(Figure("||e|| shrinks each iteration by (geometric mean)",
                              float((result.error_norm[-1] / result.error_norm[0]) ** (1.0 / result.iterations))))
    tolerance = result.scenario.control.tolerance
    below = below_from(result, tolerance)
    if below is not None:
        figures += [Figure(f"||e|| below {tolerance:g} from iteration", below, "iterations"),
                    Figure(f"||e|| below {tolerance:g} from t", below * result.dt, "s")]
    condition = np.asarray(result.condition, dtype=float)
    if np.isfinite(condition).any():
        finite = condition[np.isfinite(condition)]
        figures += [Figure("cond(L-hat) at the start", float(condition[0])),
                    Figure("cond(L-hat) at the end", float(condition[-1])),
                    Figure("cond(L-hat), smallest", float(finite.min())),
                    Figure("cond(L-hat), largest", float(finite.max()))]
    if result.estimate_error is not None and np.isfinite(result.estimate_error).any():
        estimate = np.asarray(result.estimate_error, dtype=float)
        figures += [Figure("L-hat error ||L-hat - L|| / ||L||, start", float(estimate[0])),
                    Figure("L-hat error ||L-hat - L|| / ||L||, end", float(estimate[-1]))]
    figures += _pose_figures(result) + _path_figures(result) + _tracking_figures(result)
    figures += _robot_figures(result) + _planning_figures(result) + _stereo_figures(result)
    figures += _calibration_figures(result)
    return tuple(figures)


def _pose_figures(result: Result) -> list[Figure]:
    distance = np.linalg.norm(result.cMo[:, :3, 3], axis=1)
    reach = [Figure("nearest the target's origin", float(distance.min()), "m", "pose"),
             Figure("farthest from the target's origin", float(distance.max()), "m", "pose")]
    if result.scenario.target.kind == "point":
        translation, _ = result.final_pose_error
        return [Figure("final distance of the point from its goal", translation, "mm", "pose"), *reach]
    t_err, r_err = pose_errors(result)
    out = [Figure("start: camera's distance from the goal", float(t_err[0]), "m", "pose"),
           Figure("start: camera's rotation from the goal", float(r_err[0]), "°", "pose"),
           Figure("end: camera's distance from the goal", float(t_err[-1]), "mm", "pose"),
           Figure("end: camera's rotation from the goal", float(r_err[-1]), "°", "pose")]
    settle = settling_time(result)
    if math.isfinite(settle):
        out.append(Figure("settles within 1 mm and 0.1° at", settle, "s", "pose"))
    return out + reach


def _path_figures(result: Result) -> list[Figure]:
    out = [Figure("camera path length", path_length(result), "m", "paths")]
    segment = float(np.linalg.norm(result.camera_path[-1] - result.camera_path[0]))
    if segment > 1e-9:
        share = straight_line_deviation(result)
        out += [Figure("camera path off the straight segment", share, "%", "paths"),
                Figure("camera path, farthest from the straight segment", share * segment, "mm", "paths")]
    if result.scenario.target.kind in ("points", "square") and result.n_points:
        pixels = result.image_points
        if np.isfinite(pixels).all():
            points = result.scenario.task_points
            out.append(Figure("image paths off straight lines" + (" (the task's points)" if points else ""),
                              image_line_deviation(result, points), "%", "paths"))
    return out


def _tracking_figures(result: Result) -> list[Figure]:
    if not (result.tracking or "planning" in result.sections):
        return []
    window = steady_window(result)
    last = np.asarray(result.error_norm[-window:], dtype=float)
    components = np.abs(np.asarray(result.error[-window:], dtype=float))
    return [Figure(f"steady ||e|| (mean of the last {window} iterations)", float(np.mean(last)), "", "tracking"),
            Figure(f"steady ||e|| (largest of the last {window} iterations)", float(np.max(last)), "", "tracking"),
            Figure(f"steady ||e|| (RMS of the last {window} iterations)", float(np.sqrt(np.mean(last ** 2))), "",
                   "tracking"),
            Figure("steady error, largest component |e_i|", float(components.max()) if components.size else 0.0, "",
                   "tracking"),
            Figure("||e|| after the first iteration, largest", float(np.max(result.error_norm[1:], initial=0.0)),
                   "", "tracking")]


def _robot_figures(result: Result) -> list[Figure]:
    robot = result.sections.get("robot")
    if not robot:
        return []
    out = []
    kinds, names = robot["joint_kinds"], robot["joint_names"]
    joints = np.asarray(result.joints, dtype=float) if result.joints is not None else None
    for j, (name, kind, q) in enumerate(zip(names, kinds, robot["final_joints"])):
        shown = math.degrees if kind == "revolute" else float
        unit = "°" if kind == "revolute" else "m"
        out.append(Figure(f"final {name}", shown(q), unit, "robot"))
        if joints is not None and j < joints.shape[1]:
            out += [Figure(f"{name}, smallest over the run", shown(float(np.min(joints[:, j]))), unit, "robot"),
                    Figure(f"{name}, largest over the run", shown(float(np.max(joints[:, j]))), unit, "robot")]
    torque = robot["control"] == "torque"
    peaks = robot["peak_command"]
    for name, kind, peak in zip(names, kinds, peaks):
        unit = ("N m" if kind == "revolute" else "N") if torque else ("rad/s" if kind == "revolute" else "m/s")
        out.append(Figure(f"peak {'torque' if torque else 'velocity'} of {name}", peak, unit, "robot"))
    if torque:
        revolute = [p for p, kind in zip(peaks, kinds) if kind == "revolute"]
        if revolute:
            out.append(Figure("peak torque (largest joint)", max(revolute), "N m", "robot"))
    if robot.get("saturated_steps"):
        out.append(Figure("steps with a saturated command", robot["saturated_steps"], "steps", "robot"))
    return out


def _planning_figures(result: Result) -> list[Figure]:
    plan = result.sections.get("planning")
    if not plan or "angle_deg" not in plan:
        return []
    return [Figure("planned rotation", plan["angle_deg"], "°", "planning"),
            Figure("helix pitch (start distance = 1)", plan["pitch"], "", "planning"),
            Figure("helix radius (start distance = 1)", plan["radius"], "", "planning")]


#: the stereo study's figures the readout shows (``vsdemo.stereo.study_figures``): name and unit
STEREO_FIGURES = {"omega_z_positioning": ("|ωz|, mean of the last 50 positioning steps", "rad/s"),
                  "omega_z_secondary": ("|ωz|, mean during the secondary task", "rad/s"),
                  "image_error_positioning": ("image error at the end of the positioning", "px"),
                  "image_error_secondary": ("image error, mean during the secondary task", "px")}


def _stereo_figures(result: Result) -> list[Figure]:
    study = result.sections.get("stereo")
    if not study:
        return []
    out = [Figure(name, float(study[key]), unit, "stereo") for key, (name, unit) in STEREO_FIGURES.items()
           if isinstance(study.get(key), (int, float))]
    turned = abs(float(np.sum(result.velocity[:, 5])) * result.dt) if len(result.velocity) else 0.0
    out.append(Figure("turned about the optical axis over the run", math.degrees(turned), "°", "stereo"))
    return out


def _calibration_figures(result: Result) -> list[Figure]:
    """The calibration lesson's study (``vsdemo.vision.calibration.lesson_study``), for a lesson that shows it."""
    scenario = result.scenario
    if "calibration_study" not in scenario.lesson.show:
        return []
    from ..vision.calibration import STUDY_FEW_VIEWS, STUDY_VIEWS, lesson_study

    camera = scenario.camera
    study = lesson_study(camera.K, (camera.width, camera.height))
    closed, refined, few = study.closed_form_K, study.refined_K, study.few
    n, m = STUDY_VIEWS, STUDY_FEW_VIEWS
    return [Figure(f"closed form, {n} views: fx", float(closed[0, 0]), "px", "calibration"),
            Figure(f"closed form, {n} views: fy", float(closed[1, 1]), "px", "calibration"),
            Figure(f"closed form, {n} views: focal length error", study.closed_form_focal_error, "%", "calibration"),
            Figure(f"closed form, {n} views: principal point error", study.closed_form_principal_error, "px",
                   "calibration"),
            Figure(f"refined, {n} views: fx", float(refined[0, 0]), "px", "calibration"),
            Figure(f"refined, {n} views: fy", float(refined[1, 1]), "px", "calibration"),
            Figure(f"refined, {n} views: focal length error", study.focal_error, "%", "calibration"),
            Figure(f"refined, {n} views: principal point error", study.principal_error, "px", "calibration"),
            Figure("refined: RMS reprojection residual", study.rms, "px", "calibration"),
            Figure("refined against OpenCV's calibrateCamera, largest difference", study.opencv_difference, "px",
                   "calibration"),
            Figure(f"closed form, {m} views: focal length error", few.closed_form_focal_error, "%", "calibration"),
            Figure(f"closed form, {m} views: principal point error", few.closed_form_principal_error, "px",
                   "calibration"),
            Figure(f"refined, {m} views: focal length error", few.focal_error, "%", "calibration"),
            Figure(f"refined, {m} views: principal point error", few.principal_error, "px", "calibration")]

