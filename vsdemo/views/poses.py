"""Where things are drawn in the world: the camera and the target along a run, the goal camera, the
draggable start gizmo, and the 3D view's viewpoint that frames a lesson.

The world is the object frame for an eye-in-hand camera (and a stereo rig); for an eye-to-hand
camera it is the frame the target reaches at the goal, the camera staying where the goal camera is
(``world_poses``).
"""

from __future__ import annotations

import numpy as np

from ..camera import transform_points

Array = np.ndarray


def world_poses(scenario, cMo: Array) -> tuple[Array, Array]:  # type: ignore[no-untyped-def]
    """(wMc, wMo), (K, 4, 4) each: the camera and the target in the world along poses cMo (K, 4, 4).

    Eye-in-hand (and a stereo rig, whose cMo is the object in the end-effector frame): the world
    is the object frame, wMo = I and wMc = cMo^-1. Eye-to-hand: the camera is fixed where the
    goal camera is, wMc = cdMo^-1, and the target moves, wMo = wMc cMo, reaching the world
    origin at the goal.

    >>> from vsdemo.lessons import load_lesson
    >>> s = load_lesson("eye-to-hand")
    >>> wMc, wMo = world_poses(s, s.cdMo[None])
    >>> bool(np.allclose(wMo[0], np.eye(4)))
    True
    """
    cMo = np.asarray(cMo, dtype=float)
    if scenario.camera_mount != "eye_to_hand":
        return np.linalg.inv(cMo), np.broadcast_to(np.eye(4), cMo.shape).copy()
    wMc = np.linalg.inv(scenario.cdMo)
    return np.broadcast_to(wMc, cMo.shape).copy(), wMc @ cMo


#: the direction the 3D view looks at a lesson from (world frame: y down, the cameras on the -z side)
OVERVIEW_DIRECTION = np.array([0.7, -0.5, -0.95]) / np.linalg.norm([0.7, -0.5, -0.95])


def overview_viewpoint(points_w: Array, margin: float = 2.6, direction: Array | None = None) -> tuple[Array, Array]:
    """(position, look_at) of a 3D-view camera that frames the points (N, 3) of a lesson's scene:
    it looks at the centre of their bounding box from ``direction`` (unit; default
    ``OVERVIEW_DIRECTION``), ``margin`` times their radius away (at least 0.5 m).

    >>> position, look_at = overview_viewpoint(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, -1.0]]))
    >>> look_at.tolist(), round(float(np.linalg.norm(position - look_at)), 2)
    ([0.0, 0.0, -0.5], 1.3)
    """
    points_w = np.asarray(points_w, dtype=float).reshape(-1, 3)
    points_w = points_w[np.all(np.isfinite(points_w), axis=1)]
    direction = OVERVIEW_DIRECTION if direction is None else np.asarray(direction, dtype=float)
    if not len(points_w):
        return direction.copy(), np.zeros(3)
    centre = 0.5 * (points_w.min(axis=0) + points_w.max(axis=0))
    radius = float(np.linalg.norm(points_w - centre, axis=1).max())
    return centre + max(0.5, margin * radius) * direction, centre


def goal_camera_pose(scenario) -> Array:  # type: ignore[no-untyped-def]
    """Where the app draws the goal camera: wMc = cdMo^-1, or for a stereo rig its left camera
    (the end-effector at the goal times the nominal eMl)."""
    wMc = np.linalg.inv(scenario.cdMo)
    return wMc @ scenario.stereo.rig.eMl if scenario.stereo is not None else wMc


def lesson_viewpoint(scenario, also: Array | None = None,  # type: ignore[no-untyped-def]
                     direction: Array | None = None) -> tuple[Array, Array]:
    """(position, look_at) of the 3D view that frames a lesson: its target at the start and at the
    goal, the goal camera and the start gizmo (``overview_viewpoint``), and the points ``also`` (N, 3)
    (a run's paths: a moving target's, a planned camera's), seen from ``direction`` (default
    ``OVERVIEW_DIRECTION``)."""
    points_o = scenario.target.build().points
    wMo_start = world_poses(scenario, scenario.cMo[None])[1][0]
    extra = np.zeros((0, 3)) if also is None else np.asarray(also, dtype=float).reshape(-1, 3)
    return overview_viewpoint(np.vstack([transform_points(wMo_start, points_o), points_o,
                                         goal_camera_pose(scenario)[None, :3, 3],
                                         start_gizmo_pose(scenario, scenario.cMo)[None, :3, 3], extra]),
                              direction=direction)


#: the viewpoints the app offers ("Reset view"): name -> words
VIEWPOINTS = {"whole": "the whole run", "behind": "behind the start camera", "above": "from above",
              "side": "from the side"}
#: the world's up in the 3D view of a free camera (the image's -y, as the app's viewer is set)
WORLD_UP = np.array([0.0, -1.0, 0.0])
#: a run's camera path is framed only as far as this many times the scene's radius from its centre (a
#: diverging camera flies off: the view keeps the lesson in sight)
PATH_REACH = 3.0


def run_viewpoint(scenario, preset: str = "whole", path: Array | None = None,  # type: ignore[no-untyped-def]
                  also: Array | None = None, up: Array | None = None,
                  direction: Array | None = None) -> tuple[Array, Array, Array]:
    """(position, look_at, up) of the 3D view that frames a run: the lesson's scene (``lesson_viewpoint``'s
    points), the camera ``path`` (N, 3) up to ``PATH_REACH`` scene radii away, and the points ``also``, seen
    from ``preset`` (``VIEWPOINTS``): ``"whole"`` from ``direction`` (default ``OVERVIEW_DIRECTION``),
    ``"behind"`` the start camera along its optical axis, ``"above"`` down the world's up, ``"side"`` across
    the start camera's optical axis. ``up`` is the world's up (default ``WORLD_UP``; a robot's own).

    >>> from vsdemo.lessons import load_lesson
    >>> s = load_lesson("ibvs-four-points")
    >>> position, look_at, up = run_viewpoint(s, "behind")
    >>> axis = np.linalg.inv(s.cMo)[:3, 2]  # the start camera's optical axis in the world
    >>> bool(np.dot(look_at - position, axis) > 0)  # looking the way the camera looks
    True
    """
    if preset not in VIEWPOINTS:
        raise ValueError(f'no viewpoint "{preset}"; viewpoints: {", ".join(VIEWPOINTS)}')
    up = WORLD_UP if up is None else np.asarray(up, dtype=float) / np.linalg.norm(up)
    points_o = scenario.target.build().points
    wMc_start, wMo_start = world_poses(scenario, scenario.cMo[None])
    scene = np.vstack([transform_points(wMo_start[0], points_o), points_o, goal_camera_pose(scenario)[None, :3, 3],
                       start_gizmo_pose(scenario, scenario.cMo)[None, :3, 3]])
    scene = scene[np.all(np.isfinite(scene), axis=1)]
    centre = 0.5 * (scene.min(axis=0) + scene.max(axis=0))
    radius = max(float(np.linalg.norm(scene - centre, axis=1).max()), 0.05)
    extra = [np.asarray(p, dtype=float).reshape(-1, 3) for p in (path, also) if p is not None]
    if path is not None:
        near = extra[0][np.all(np.isfinite(extra[0]), axis=1)]
        extra[0] = near[np.linalg.norm(near - centre, axis=1) <= PATH_REACH * radius]
    points = np.vstack([scene, *extra])
    if preset == "whole":
        position, look_at = overview_viewpoint(points, direction=direction)
        return position, look_at, up
    centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
    radius = max(float(np.linalg.norm(points - centre, axis=1).max()), 0.05)
    axis = wMc_start[0, :3, 2]  # the start camera's optical axis (eye-to-hand: the fixed camera's)
    if preset == "behind":
        position = wMc_start[0, :3, 3] - 1.2 * radius * axis + 0.25 * radius * up
        return position, centre, up
    level = axis - (axis @ up) * up  # the optical axis, horizontal
    if np.linalg.norm(level) < 1e-6:
        level = np.cross(up, [1.0, 0.0, 0.0]) if abs(up[0]) < 0.9 else np.cross(up, [0.0, 0.0, 1.0])
    level /= np.linalg.norm(level)
    if preset == "above":  # down the up, a little from behind the cameras (never exactly along the up)
        view = up - 0.3 * level
    else:  # "side": across the optical axis, a little above
        view = np.cross(up, level) + 0.25 * up
    view /= np.linalg.norm(view)
    return centre + max(0.5, 2.6 * radius) * view, centre, up


def follow_viewpoint(wMc: Array, distance: float = 0.35) -> tuple[Array, Array, Array]:
    """(position, look_at, up) of a 3D view riding behind and above a camera at pose wMc, looking along its
    optical axis (OpenCV axes: +z forward, +y down in the image)."""
    wMc = np.asarray(wMc, dtype=float)
    axis, down, centre = wMc[:3, 2], wMc[:3, 1], wMc[:3, 3]
    return centre - distance * axis - 0.35 * distance * down, centre + distance * axis, -down


def start_gizmo_pose(scenario, cMo: Array) -> Array:  # type: ignore[no-untyped-def]
    """The pose of the app's draggable start: the start camera (eye-in-hand; the end-effector of a
    stereo rig), or the target at its start (eye-to-hand, the camera being fixed)."""
    wMc, wMo = world_poses(scenario, np.asarray(cMo, dtype=float)[None])
    return wMo[0] if scenario.camera_mount == "eye_to_hand" else wMc[0]


def start_from_gizmo(scenario, wMg: Array) -> Array:  # type: ignore[no-untyped-def]
    """The start cMo that a dragged gizmo pose wMg stands for (inverse of ``start_gizmo_pose``)."""
    wMg = np.asarray(wMg, dtype=float)
    return scenario.cdMo @ wMg if scenario.camera_mount == "eye_to_hand" else np.linalg.inv(wMg)
