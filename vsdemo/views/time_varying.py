"""What a time-varying run adds to the drawing: a moving target and its path, a planned reference s*(t)
(the helix of seed 003) in the image and in 3D, and an on-line depth estimate against the true depths.

Plain numpy, computed once per run from a ``Result`` and its ``Scenario``:

- a run whose target moves on its own (``Result.tracking``) is drawn in the target's *start* frame
  (``poses.scene_poses``; the robot's base then sits at ``robot.wMo^-1``, as ``robots.robot_drawing``
  puts it): the target in the scene is ``sMo(t)``, the camera ``sMc(t) = sMo(t) cMo(t)^-1`` and the goal
  camera rides with the target, ``sMo(t) cdMo^-1``.
- ``planned_path(scenario, result)``: the planned reference of a run that has one (its ``planning``
  section: ``[planning]``; the run's
  ``Simulation(scenario).parts.reference``, a ``control.helix.HelixReference``): the reference features
  s*(t_k) at every measured time, their pixels (the planned image tracks), and the planned camera:
  the plan gives the goal in the start camera's frame i as a rotation R_d(s) and a translation scaled by
  the start camera's distance to the target plane, d_i = n_i . X for the target's points X in frame i
  (n_i the plan's normal), so the planned camera is ``iMd(s) = [R_d(s), d_i ts_d(s)]``, the target in it
  ``cMo_d(s) = iMd(s)^-1 cMo(0)``, placed in the scene like any pose of the run (``world_poses``, and
  riding on the target's path when it moves). At s = 1 it is the goal camera (the homography's
  decomposition is exact without noise).
- ``depth_errors(scenario, result)``: with ``control.depth = "estimated"`` the law records its depth
  estimates Z-hat per point (``series["depth_estimate"]``, one row per measurement the law reached); the
  true depths are the task points' Z in the camera frame of ``result.cMo``: their absolute difference
  against time is the helix paper's Fig. 8.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..camera import transform_points
from ..geometry import inverse_all
from .overlays import overlay_camera, tracked_points
from .poses import OVERVIEW_DIRECTION, moving_part, scene_poses, world_poses

Array = np.ndarray

#: samples of the planned camera path drawn in 3D (s from 0 to 1)
PLAN_SAMPLES = 240


@dataclass(frozen=True, eq=False)
class PlannedPath:
    """A planned reference as the app draws it (module docstring).

    ``features`` (K+1, k) s*(t_k) at each measured time; ``track`` (K+1, P, 2) the pixels of the reference
    points for the P tracked points of the target (NaN for a point the task does not use; its last row is
    the run's final s*); ``path`` (M, 3) what the plan moves in the scene (the planned camera's origin; the
    target's eye-to-hand) for s from 0 to 1 (at the measured times when the target moves); ``poses``
    (K+1, 4, 4) the planned camera (eye-to-hand: the planned target) at each measured time; ``moves``
    "camera", "target" or "" (a reference without a camera plan: image tracks only, ``path`` empty);
    ``end`` (4, 4) the plan's last pose in the scene; ``distance`` d_i (m); ``readout`` the plan in words,
    from the run's ``planning`` section.
    """

    features: Array
    track: Array
    path: Array
    poses: Array
    moves: str
    end: Array
    distance: float
    readout: str
    #: the direction (unit, scene frame) the 3D view looks at the plan from: along the helix's axis, from
    #: the start camera's side, tilted towards the overview's direction so that the climb shows too
    view_direction: Array | None = None


def run_reference(scenario):  # type: ignore[no-untyped-def]
    """The run's reference s*(t) (``Simulation(scenario).parts.reference``): the parts are built again."""
    from ..sim.loop import Simulation  # views sit above the simulation; import it when asked

    return Simulation(scenario).parts.reference


def reference_features(reference, times: Array) -> Array:  # type: ignore[no-untyped-def]
    """(K+1, k) s*(t) at the given times."""
    return np.array([np.asarray(reference.at(float(t))[0], dtype=float) for t in times])


def _plan_poses(plan, cMo_start: Array, distance: float, s: Array) -> Array:  # type: ignore[no-untyped-def]
    """(M, 4, 4) the target in the planned camera at path parameters s: cMo_d(s) = iMd(s)^-1 cMo(0)."""
    iMd = np.broadcast_to(np.eye(4), (len(s), 4, 4)).copy()
    for j, value in enumerate(s):
        iMd[j, :3, :3] = plan.rotation(float(value))
        iMd[j, :3, 3] = distance * np.asarray(plan.translation(float(value)), dtype=float)
    return inverse_all(iMd) @ cMo_start


def planned_path(scenario, result, reference=None) -> PlannedPath | None:  # type: ignore[no-untyped-def]
    """The planned reference of a run with a ``planning`` section (module docstring), or None without one.

    >>> import vsdemo
    >>> from vsdemo.lessons import load_lesson
    >>> s = load_lesson("helical-path-planning").with_overrides({"control.max_iterations": 700})
    >>> plan = planned_path(s, vsdemo.simulate(s))
    >>> bool(np.allclose(plan.end, np.linalg.inv(s.cdMo), atol=1e-9)), plan.track.shape[1:]
    (True, (4, 2))
    """
    if "planning" not in result.sections:
        return None
    reference = run_reference(scenario) if reference is None else reference
    times = np.asarray(result.t, dtype=float)
    features = reference_features(reference, times)
    # the reference points' pixels, on the tracked points of the target (the task may use some of them)
    target = result.scenario.target.build()
    tracked = tracked_points(target)
    used = list(scenario.task_points) if scenario.task_points is not None else list(range(len(tracked)))
    camera = overlay_camera(scenario)
    pixels = camera.normalized_to_pixel(features.reshape(-1, 2)).reshape(len(times), -1, 2)
    track = np.full((len(times), len(tracked), 2), np.nan)
    n = min(len(used), pixels.shape[1])
    track[:, used[:n]] = pixels[:, :n]

    plan = getattr(reference, "plan", None)
    cMo_start = np.asarray(scenario.cMo, dtype=float)
    if plan is None:  # a planned reference without a camera plan: the image tracks only
        eye = np.eye(4)[None]
        return PlannedPath(features, track, np.zeros((0, 3)), np.repeat(eye, len(times), 0), "",
                           np.eye(4), math.nan, "")
    normal = np.asarray(plan.normal_i, dtype=float)
    points_i = transform_points(cMo_start, target.points)
    distance = float(np.mean(points_i @ normal))
    duration = float(reference.duration)
    from ..control.helix import quintic

    s_at = np.array([quintic(float(t) / duration)[0] for t in times])
    moves = "target" if result.moving == "target" else "camera"
    sMo = scene_poses(result)[1] if result.tracking else None

    def in_scene(cMo: Array, sMo: Array | None) -> Array:
        if sMo is not None:  # the plan rides on the target along its path: sMc = sMo(t) cMo_d^-1
            return sMo @ inverse_all(cMo)
        return moving_part(*world_poses(scenario, cMo), result.moving)

    poses = in_scene(_plan_poses(plan, cMo_start, distance, s_at), sMo)
    if sMo is None:
        dense = in_scene(_plan_poses(plan, cMo_start, distance, np.linspace(0.0, 1.0, PLAN_SAMPLES)), None)
        end = dense[-1]
    else:
        dense, end = poses, poses[-1]
    return PlannedPath(features=features, track=track, path=dense[:, :3, 3].copy(), poses=poses, moves=moves,
                       end=end, distance=distance, readout=plan_words(result.sections["planning"], distance),
                       view_direction=helix_view_direction(scenario, plan, moves, sMo))


#: how much of the overview's direction the view of a helix keeps (0: straight along the helix's axis)
HELIX_VIEW_TILT = 0.5


def helix_view_direction(scenario, plan, moves: str = "camera",  # type: ignore[no-untyped-def]
                         sMo: Array | None = None) -> Array | None:
    """The direction the 3D view looks at a helix from (``PlannedPath.view_direction``), or None for a straight
    plan (no axis to look along) or a plan that ``moves`` the "target" (before a fixed camera)."""
    if plan.radius == 0.0 or moves == "target":
        return None
    wMi = np.linalg.inv(np.asarray(scenario.cMo, dtype=float))
    if sMo is not None:
        wMi = sMo[0] @ wMi
    axis = wMi[:3, :3] @ np.asarray(plan.axis, dtype=float)
    # the axis's end on the start camera's side: the camera looks at the target, the axis turns it
    side = axis if float(axis @ (wMi[:3, :3] @ np.array([0.0, 0.0, 1.0]))) < 0.0 else -axis
    direction = side + HELIX_VIEW_TILT * OVERVIEW_DIRECTION
    direction = direction / np.linalg.norm(direction)
    # the 3D view keeps the scene's -y up: looking along it, it could not; the overview's direction then
    return None if abs(float(direction[1])) > 0.95 else direction


def plan_words(section: dict | None, distance: float) -> str:  # type: ignore[type-arg]
    """The run's ``planning`` section in one paragraph (markdown)."""
    if not section:
        return ""
    axis = ", ".join(f"{v:.2f}" for v in section["axis"])
    kept = "stays in the image" if section.get("in_view") else "leaves the image (no modification keeps it in)"
    return (f"**Planned helix.** The camera turns {section['angle_deg']:.1f}° about u = ({axis}) in "
            f"{section['duration']:g} s (quintic time law) while its origin climbs a helix about u: pitch "
            f"{section['pitch']:.3f}, radius {section['radius']:.3f}, in units of the start's distance to the "
            f"plane d_i = {distance:.3f} m; modification: {section['modification']}; the planned image path "
            f"{kept}. Dashed in the image: the planned tracks x_d(t); in 3D: the planned camera path and, as a "
            f"ghost, the planned camera now.")


@dataclass(frozen=True, eq=False)
class DepthErrors:
    """An on-line depth estimate against the truth: ``t`` (M,) s, ``estimate`` and ``true`` (M, N) m,
    ``error`` = |estimate - true| (M, N), ``labels`` ("point 1", ...) by the target's point numbers."""

    t: Array
    estimate: Array
    true: Array
    error: Array
    labels: tuple[str, ...]


def depth_errors(scenario, result) -> DepthErrors | None:  # type: ignore[no-untyped-def]
    """The depth estimate's error per task point and measurement (module docstring), or None when the run
    estimates no depth.

    >>> import vsdemo
    >>> from vsdemo.lessons import load_lesson
    >>> s = load_lesson("helical-path-planning").with_overrides({"control.max_iterations": 100,
    ...                                                          "planning.duration": 1.0})
    >>> d = depth_errors(s, vsdemo.simulate(s))
    >>> d.labels, round(float(d.error[0, 0]), 2)
    (('point 1', 'point 2', 'point 3', 'point 4'), 0.32)
    """
    estimate = result.series.get("depth_estimate") if result.series else None
    if estimate is None:
        return None
    estimate = np.asarray(estimate, dtype=float)
    estimate = estimate.reshape(len(estimate), -1)
    points = result.scenario.target.build().points
    used = list(scenario.task_points) if scenario.task_points is not None else list(range(len(points)))
    used = used[:estimate.shape[1]]
    cMo = np.asarray(result.cMo, dtype=float)[:len(estimate)]
    true = (np.einsum("kij,nj->kni", cMo[:, :3, :3], points[used]) + cMo[:, None, :3, 3])[:, :, 2]
    m = len(true)
    return DepthErrors(t=np.asarray(result.t, dtype=float)[:m], estimate=estimate[:m], true=true,
                       error=np.abs(estimate[:m] - true), labels=tuple(f"point {i + 1}" for i in used))
