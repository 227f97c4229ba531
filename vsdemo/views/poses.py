"""Where things are drawn in the world: the camera and the target along a run, the goal camera, the
draggable start gizmo, and the 3D view's viewpoint that frames a lesson.

The scene (the world the app draws) is the target's frame, at rest: its frame for a moving camera (and
a stereo rig), the frame the target reaches at the goal for a fixed camera (the camera staying where the
goal camera is), its start frame when it moves on its own. A finished run is drawn from its
``Result`` (``scene_poses``: its ``wMc``, ``wMo`` and ``moving``); what is drawn before any run
(``world_poses``, the goal camera, the start gizmo) comes from the scenario's platform kind
(``robots/registry.py``).
"""

from __future__ import annotations

import math

import numpy as np

from ..camera import transform_points
from ..geometry import inverse
from ..robots.registry import platform_kind

Array = np.ndarray


def scene_frame(result) -> Array:  # type: ignore[no-untyped-def]
    """wMs (4 x 4): the scene (module docstring) in the world of ``result`` (``Result.world``): the target
    at the first measurement, or where the goal puts it before a fixed camera (``moving`` "target")."""
    # a fixed camera stays; the target ends where the goal camera sees it
    return result.wMc[0] @ result.scenario.cdMo if result.moving == "target" else result.wMo[0]


def scene_poses(result) -> tuple[Array, Array]:  # type: ignore[no-untyped-def]
    """(sMc, sMo), (K+1, 4, 4) each: the run's camera and target in the scene (``Result.wMc``, ``wMo``
    in the ``scene_frame``)."""
    sMw = inverse(scene_frame(result))
    return sMw @ result.wMc, sMw @ result.wMo


def moving_part(wMc: Array, wMo: Array, moving: str) -> Array:
    """Of the camera poses ``wMc`` and the target poses ``wMo``, those of what the command moves (``moving``:
    "target" for a fixed camera; else the camera)."""
    return wMo if moving == "target" else wMc


def world_poses(scenario, cMo: Array) -> tuple[Array, Array]:  # type: ignore[no-untyped-def]
    """(wMc, wMo), (K, 4, 4) each: the camera and the target in the scene for poses cMo (K, 4, 4) of
    ``scenario`` (its platform kind's ``world_poses_of``: a moving camera's cMo^-1 and I; a fixed camera
    where the goal camera is, cdMo^-1, and the target at wMc cMo, at the scene's origin at the goal).

    >>> from vsdemo.lessons import load_lesson
    >>> s = load_lesson("eye-to-hand")
    >>> wMc, wMo = world_poses(s, s.cdMo[None])
    >>> bool(np.allclose(wMo[0], np.eye(4)))
    True
    """
    return platform_kind(scenario).world_poses_of(scenario, cMo)


#: the direction the 3D view looks at a lesson from (world frame: y down, the cameras on the -z side)
OVERVIEW_DIRECTION = np.array([0.7, -0.5, -0.95]) / np.linalg.norm([0.7, -0.5, -0.95])


#: a 3D view's lens: (vertical field of view, rad; width / height of its canvas)
Lens = tuple[float, float]
#: how much of the narrower half field of view the framed points' sphere fills at most
FILL = 0.8


def fit_distance(radius: float, margin: float, lens: Lens | None = None) -> float:
    """How far a view frames a sphere of ``radius``: ``margin`` radii, or farther when the viewer's ``lens`` is
    narrow (a projector's 3D view between two panels), so that the sphere fills at most ``FILL`` of the
    narrower half field of view (horizontal: atan(tan(fov/2) aspect)).

    >>> fit_distance(1.0, 2.6), fit_distance(1.0, 2.6, (math.radians(75), 1.5))  # wide enough: the margin
    (2.6, 2.6)
    >>> round(fit_distance(1.0, 2.6, (math.radians(75), 0.36)), 2)  # a strip 0.36 as wide as high
    4.69
    """
    distance = margin * radius
    if lens is not None:
        fov, aspect = lens
        if fov > 0 and aspect > 0 and math.isfinite(fov * aspect):
            half = min(fov / 2, math.atan(math.tan(fov / 2) * aspect))
            distance = max(distance, radius / (FILL * math.sin(half)))
    return distance


def overview_viewpoint(points_w: Array, margin: float = 2.6, direction: Array | None = None,
                       lens: Lens | None = None) -> tuple[Array, Array]:
    """(position, look_at) of a 3D-view camera that frames the points (N, 3) of a lesson's scene:
    it looks at the centre of their bounding box from ``direction`` (unit; default
    ``OVERVIEW_DIRECTION``), ``margin`` times their radius away (at least 0.5 m; farther for a narrow
    ``lens``: ``fit_distance``).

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
    return centre + max(0.5, fit_distance(radius, margin, lens)) * direction, centre


def goal_camera_pose(scenario) -> Array:  # type: ignore[no-untyped-def]
    """Where the app draws the goal camera: wMc = cdMo^-1, or for a stereo rig its left camera
    (the platform kind's ``goal_camera_pose``)."""
    return platform_kind(scenario).goal_camera_pose(scenario)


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
                  direction: Array | None = None, lens: Lens | None = None) -> tuple[Array, Array, Array]:
    """(position, look_at, up) of the 3D view that frames a run: the lesson's scene (``lesson_viewpoint``'s
    points), the camera ``path`` (N, 3) up to ``PATH_REACH`` scene radii away, and the points ``also``, seen
    from ``preset`` (``VIEWPOINTS``): ``"whole"`` from ``direction`` (default ``OVERVIEW_DIRECTION``),
    ``"behind"`` the start camera along its optical axis, ``"above"`` down the world's up, ``"side"`` across
    the start camera's optical axis. ``up`` is the world's up (default ``WORLD_UP``; a robot's own); ``lens``
    the 3D view's (``fit_distance``: a narrow view frames from farther).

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
        position, look_at = overview_viewpoint(points, direction=direction, lens=lens)
        return position, look_at, up
    centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
    radius = max(float(np.linalg.norm(points - centre, axis=1).max()), 0.05)
    axis = wMc_start[0, :3, 2]  # the start camera's optical axis (eye-to-hand: the fixed camera's)
    if preset == "behind":
        back = fit_distance(radius, 1.2, lens)
        position = wMc_start[0, :3, 3] - back * axis + 0.25 * radius * up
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
    return centre + max(0.5, fit_distance(radius, 2.6, lens)) * view, centre, up


#: how far a camera's label stands off its camera (m)
LABEL_LIFT = 0.06


def label_places(wMc_start: Array, wMc_goal: Array, up: Array | None = None,
                 lift: float = LABEL_LIFT) -> tuple[tuple[Array, str], tuple[Array, str]]:
    """Where the 3D view's "start" and "goal" labels stand, as (position in their camera's frame, anchor) each:
    the higher camera's label ``lift`` above it along the world's ``up`` (default ``WORLD_UP``; a robot's
    own), the other's as far below, so that the two never overlap however close the cameras (both stood above
    their cameras in the image's up, which a robot's downward-looking camera turns sideways: one over the
    other).

    >>> start, goal = np.eye(4), np.eye(4)
    >>> goal[:3, 3] = (0.0, -0.1, 0.0)  # the goal 10 cm higher (the world's up is -y)
    >>> (s, s_anchor), (g, g_anchor) = label_places(start, goal)
    >>> s.round(2).tolist(), s_anchor, g.round(2).tolist(), g_anchor
    ([0.0, 0.06, 0.0], 'top-center', [0.0, -0.06, 0.0], 'bottom-center')
    """
    up = WORLD_UP if up is None else np.asarray(up, dtype=float) / np.linalg.norm(up)
    goal_higher = float(up @ (np.asarray(wMc_goal)[:3, 3] - np.asarray(wMc_start)[:3, 3])) >= 0.0

    def place(wMc: Array, above: bool) -> tuple[Array, str]:
        offset = (lift if above else -lift) * up
        return np.asarray(wMc, dtype=float)[:3, :3].T @ offset, "bottom-center" if above else "top-center"

    return place(wMc_start, not goal_higher), place(wMc_goal, goal_higher)


def follow_viewpoint(wMc: Array, distance: float = 0.35) -> tuple[Array, Array, Array]:
    """(position, look_at, up) of a 3D view riding behind and above a camera at pose wMc, looking along its
    optical axis (OpenCV axes: +z forward, +y down in the image)."""
    wMc = np.asarray(wMc, dtype=float)
    axis, down, centre = wMc[:3, 2], wMc[:3, 1], wMc[:3, 3]
    return centre - distance * axis - 0.35 * distance * down, centre + distance * axis, -down


def start_gizmo_pose(scenario, cMo: Array) -> Array:  # type: ignore[no-untyped-def]
    """The pose of the app's draggable start: the start camera (the end-effector of a stereo rig), or the
    target at its start before a fixed camera (the platform kind's ``gizmo_pose``)."""
    return platform_kind(scenario).gizmo_pose(scenario, cMo)


def start_from_gizmo(scenario, wMg: Array) -> Array:  # type: ignore[no-untyped-def]
    """The start cMo that a dragged gizmo pose wMg stands for (inverse of ``start_gizmo_pose``)."""
    return platform_kind(scenario).start_from_gizmo(scenario, wMg)
