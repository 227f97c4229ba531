"""The 3D view: the target, the world frame, the cameras and their paths.

What the student sees, and the scene names it uses:

- ``/world``: the world (= object) frame, axes 10 cm, and a floor grid;
- ``/target``: the target as ``vsdemo.views.scene_geometry`` describes it: a
  plate (square, polygon, circle), a sphere, a cylinder, line segments (one
  point colour per line), and one sphere per feature point (point colours);
- ``/goal``: the goal camera, a green ghost frustum;
- ``/start``: transform controls on the start camera; dragging them asks the
  session to re-simulate (``on_start_moved``);
- ``/camera/0`` (``/camera/1`` in a comparison): the current camera, a
  frustum showing its virtual image, with its optical axis;
- ``/path/0/predicted`` faded, ``/path/0/done`` bright: the camera path;
- a stereo rig: ``/goal`` and ``/camera/0`` are its left camera and
  ``/goal/right``, ``/camera/0/right`` its right one; the start gizmo is the
  end-effector frame with both frustums; ``/stereo/0/rays`` joins the two
  optical centres and the point (the epipolar plane);
- ``/robot/0`` (``/robot/1``), ``/robot_floor``: a run's robot from its URDF, and the floor it stands on
  (``robot_view.py``);
- ``/candidates/i``: ghost cameras (the candidate motions of a homography);
- ``/triangulated/point_i`` and ``/triangulated/rays``: points triangulated from two views;
- a target that moves (``[target_motion]``): the scene is the target's start frame, ``/target`` moves
  along ``/target_path/0`` (its whole path), ``/goal`` rides with it (``show_frame``);
- a planned reference (``[planning]``): ``/plan/0/path`` the planned camera path, ``/plan/0/camera`` a
  ghost frustum at the planned camera of the frame shown;
- ``/ghost/path``: the camera path of the run shown before the last change of a setting, faded grey;
- ``/virtual_link/0``: the goal's virtual link (arrows for free translations, axes with a ring for free
  rotations, tagged T1.., R1.., whose words the panel lists), riding with the target when it moves.

Poses arrive as 4x4 ``wMc`` matrices from the core; viser wants a quaternion
and a position, which ``viser.transforms`` gives (presentation, not math).

Every node this view adds has its pose sent explicitly (``PosedScene``): a new
lesson resets the scene and re-adds nodes under the same names, viser
coalesces a node's removal with its re-creation, the browser then keeps the
old node's pose, and viser sends no pose that equals the default. A goal
tilted in one lesson stayed tilted in the next, a target moved eye-to-hand
stayed moved.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
import viser
import viser.transforms as vtf

from ..stereo import StereoRig
from ..views import PlannedPath, SceneGeometry, VirtualLinkDrawing, arrow_heads, label_places, rotation_rings
from ..views.virtual_links import link_tags
from . import palette
from .frames import EncodedPicture, show_picture

FRUSTUM_SCALE = 0.1  # m, size of the drawn frustums
STEREO_FRUSTUM_SCALE = 0.04  # m, the frustums of a stereo rig
PATH_POINTS = 400  # a path is drawn with at most this many points
START_MOVED = Callable[[np.ndarray, np.ndarray, str], None]


def wxyz_position(wMc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A 4x4 pose -> (quaternion wxyz, position) for viser."""
    return vtf.SO3.from_matrix(np.asarray(wMc[:3, :3], dtype=float)).wxyz, np.asarray(wMc[:3, 3], dtype=float)


def wxyz_positions(wMc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(K, 4, 4) poses -> (K, 4) quaternions wxyz and (K, 3) positions, for a whole run at once."""
    wMc = np.asarray(wMc, dtype=float)
    return vtf.SO3.from_matrix(wMc[:, :3, :3]).wxyz, wMc[:, :3, 3].copy()


def matrix_from_wxyz_position(wxyz: np.ndarray, position: np.ndarray) -> np.ndarray:
    """viser's (quaternion wxyz, position) -> a 4x4 pose."""
    T = np.eye(4)
    T[:3, :3] = vtf.SO3(np.asarray(wxyz, dtype=float)).as_matrix()
    T[:3, 3] = np.asarray(position, dtype=float)
    return T


class PosedScene:
    """A ``viser.SceneApi`` whose ``add_*`` calls always send the new node's pose, even the default one, and
    whose labels are ``label_scale`` times their size (projector mode)."""

    def __init__(self, scene: viser.SceneApi):
        self._scene = scene
        self.label_scale = 1.0

    def __getattr__(self, name: str):
        attribute = getattr(self._scene, name)
        if not name.startswith("add_"):
            return attribute

        def add(*args, **kwargs):
            if name == "add_label":
                kwargs["font_screen_scale"] = kwargs.get("font_screen_scale", 1.0) * self.label_scale
            handle = attribute(*args, **kwargs)
            send_pose(handle)
            return handle
        return add


def send_pose(handle) -> None:
    """Send a node's pose even when it has not changed (viser skips an assignment equal to what it holds): an
    other value first, then the pose; both in the same message window, the second replaces the first."""
    wxyz, position = np.array(handle.wxyz, dtype=float), np.array(handle.position, dtype=float)
    handle.wxyz, handle.position = -wxyz, position + 1.0  # -q: the same rotation, other numbers
    handle.wxyz, handle.position = wxyz, position


class DonePath:
    """The path a camera has travelled up to frame k, sent in pieces: the segments drawn so far go out once, in
    chunks of ``CHUNK`` that stay, and only the last chunk (at most ``CHUNK`` + 1 segments) is sent again at
    each frame. A whole path sent at each frame was the largest message of a playing tab after its camera
    image (5 KB a frame on average for the default lesson, 10 KB at its end; under 1 KB this way).

    The path is drawn with the points ``_segments`` keeps of the whole run (at most ``PATH_POINTS``), up to
    frame k, then to the camera's position at k."""

    CHUNK = 32

    def __init__(self, scene: viser.SceneApi, name: str, color: tuple[int, int, int]):
        self.scene, self.name, self.color = scene, name, color
        self.tail = scene.add_line_segments(f"{name}/tail", _segments(np.zeros((1, 3))), color, thickness=4.0,
                                            thickness_units="screen")
        self.chunks: list[viser.LineSegmentsHandle] = []
        self.set_path(np.zeros((1, 3)))

    def set_path(self, path: np.ndarray) -> None:
        """A new run's path (n, 3): the chunks of the last one go."""
        for chunk in self.chunks:
            chunk.remove()
        self.chunks = []
        self.path = np.asarray(path, dtype=float)
        finite = np.flatnonzero(np.all(np.isfinite(self.path), axis=1))
        if len(finite) > PATH_POINTS:
            finite = np.unique(np.append(finite[np.linspace(0, len(finite) - 1, PATH_POINTS).astype(int)],
                                         finite[-1]))
        #: the frames whose points the drawing keeps, in order
        self.kept = finite

    def show(self, k: int) -> None:
        kept = self.kept[: int(np.searchsorted(self.kept, k, side="right"))]  # the kept points up to frame k
        full = (len(kept) - 1) // self.CHUNK if len(kept) else 0  # chunks of CHUNK segments done whole
        while len(self.chunks) < full:
            j = len(self.chunks)
            self.chunks.append(self.scene.add_line_segments(
                f"{self.name}/{j}", _segments(self.path[kept[j * self.CHUNK:(j + 1) * self.CHUNK + 1]]), self.color,
                thickness=4.0, thickness_units="screen"))
        for j, chunk in enumerate(self.chunks):
            chunk.visible = j < full
        rest = kept[full * self.CHUNK:]
        if len(rest) and 0 <= k < len(self.path) and rest[-1] != k and np.all(np.isfinite(self.path[k])):
            rest = np.append(rest, k)  # on to the camera's position at frame k
        self.tail.points = _segments(self.path[rest])

    def remove(self) -> None:
        for chunk in self.chunks:
            chunk.remove()
        self.chunks = []
        self.tail.remove()


def _segments(path: np.ndarray) -> np.ndarray:
    """(n, 3) polyline -> (n-1, 2, 3) segments, at most PATH_POINTS points kept (the last one always)."""
    path = path[np.all(np.isfinite(path), axis=1)]
    if len(path) > PATH_POINTS:
        keep = np.unique(np.append(np.linspace(0, len(path) - 1, PATH_POINTS).astype(int), len(path) - 1))
        path = path[keep]
    if len(path) < 2:
        path = np.repeat(path[:1] if len(path) else np.zeros((1, 3)), 2, axis=0)
    return np.stack([path[:-1], path[1:]], axis=1)


def _faded(rgb: palette.RGB, amount: float = 0.6) -> palette.RGB:
    return tuple(int(c + (255 - c) * amount) for c in rgb)  # type: ignore[return-value]


class SceneView:
    """The 3D scene of one browser tab."""

    def __init__(self, scene: viser.SceneApi, on_start_moved: START_MOVED):
        self.scene = PosedScene(scene)
        self.on_start_moved = on_start_moved
        self.frustum_scale = FRUSTUM_SCALE
        self.cameras: list[viser.CameraFrustumHandle] = []
        self.axes: list[viser.LineSegmentsHandle] = []
        self.done_paths: list[DonePath] = []
        self.predicted_paths: list[viser.LineSegmentsHandle] = []
        self.start: viser.TransformControlsHandle | None = None
        self.target_frame: viser.FrameHandle | None = None
        self.world_floor: viser.GridHandle | None = None
        self.fixed_camera = False
        self.geometry: SceneGeometry | None = None
        self.compare_targets: list[viser.FrameHandle] = []
        self.triangulated: list[viser.IcosphereHandle] = []
        self.triangulation_rays: viser.LineSegmentsHandle | None = None
        self._paths: list[np.ndarray] = []
        self.right_cameras: list[viser.CameraFrustumHandle | None] = []
        self.rays: list[viser.LineSegmentsHandle | None] = []
        self.ghosts: list[tuple[viser.CameraFrustumHandle, viser.LabelHandle]] = []
        self._time_varying_reset()

    def _time_varying_reset(self) -> None:
        """No planned path, target path, virtual link or ghost drawn (the scene was just cleared)."""
        self.ghost_path: viser.LineSegmentsHandle | None = None
        self.goal: viser.CameraFrustumHandle | None = None
        #: one per run: (planned path, ghost camera or None), or None for a run without a plan
        self.plans: list[tuple[viser.LineSegmentsHandle, viser.CameraFrustumHandle | None] | None] = []
        #: one per run whose target moves on a path of its own (run 0's, and a compared run's that differs)
        self.target_paths: list[viser.LineSegmentsHandle | None] = []
        #: one frame per run whose virtual link is drawn; what each drawn node shows (the object itself, kept
        #: so that an unchanged drawing is not sent again)
        self.links: list[viser.FrameHandle | None] = []
        self._link_keys: list[object | None] = []
        self._plan_keys: list[object | None] = []
        self._target_path_keys: list[object | None] = []

    # ------------------------------------------------------------------ static parts

    def build(self, geometry: SceneGeometry, camera_fov: float, camera_aspect: float, wMc_goal: np.ndarray,
              wMc_start: np.ndarray, rig: StereoRig | None = None, fixed_camera: bool = False,
              tracking: bool = False) -> None:
        """The lesson's scene from scratch: world, target, goal and start cameras.

        With ``rig`` (a nominal stereo rig: its eMl, eMr, lMr), ``wMc_goal`` is the goal rig's left
        camera and ``wMc_start`` the start end-effector frame: both get the two frustums.
        With ``fixed_camera`` (eye-to-hand) the camera stays at ``wMc_goal``, the target moves
        (``show_frame``'s ``target_pose``), its goal is drawn at the world origin, and the start
        gizmo (``wMc_start``) is the target's start pose. With ``tracking`` (a target that moves in the
        world, eye-in-hand) the scene is the target's start frame: the target and the goal camera move
        with the run (``show_frame``'s ``target_poses`` and ``goal_pose``).
        """
        scene = self.scene
        scene.reset()
        self._time_varying_reset()
        self.fov, self.aspect = camera_fov, camera_aspect
        # a stereo rig's cameras are a baseline apart (the study's: 118 mm): smaller frustums keep them apart
        self.frustum_scale = FRUSTUM_SCALE if rig is None else STEREO_FRUSTUM_SCALE
        scene.add_frame("/world", axes_length=0.1, axes_radius=0.004, origin_radius=0.008)
        world = "world = the target at the goal" if fixed_camera else \
            "world = the target's start frame" if tracking else "world = target frame"
        # left of the origin: the right is where the x axes of the drawings at the target end (a virtual link's R2)
        scene.add_label("/world/label", world, position=(0.0, 0.02, 0.0), anchor="top-right", font_screen_scale=0.8)
        #: hidden when a robot stands on its own floor (``robot_view.Robots``)
        self.world_floor = scene.add_grid("/world/floor", width=2.0, height=2.0, plane="xz", position=(0.0, 0.3, -0.5),
                       cell_size=0.1, section_size=0.5, cell_color=(225, 225, 225), section_color=(180, 180, 180))
        # the target hangs from its own frame: still (eye-in-hand) or carried by the end-effector (eye-to-hand)
        self.target_frame = scene.add_frame("/target", show_axes=fixed_camera or tracking, axes_length=0.06,
                                            axes_radius=0.002, wxyz=(1.0, 0.0, 0.0, 0.0), position=(0.0, 0.0, 0.0))
        self._target(geometry)
        self.fixed_camera, self.tracking, self.geometry = fixed_camera, tracking, geometry
        self.compare_targets: list[viser.FrameHandle | None] = []

        wxyz, position = wxyz_position(wMc_goal)
        self.goal_label: viser.LabelHandle | None = None
        if fixed_camera:  # the camera does not move: its place is the goal camera's; the target has a goal
            self._goal_target()
        else:
            self.goal = scene.add_camera_frustum("/goal", fov=camera_fov, aspect=camera_aspect,
                                                 scale=self.frustum_scale, color=palette.GOAL_CAMERA, thickness=0.003,
                                                 wxyz=wxyz, position=position)
            self.goal_label = scene.add_label("/goal/label", "goal (riding with the target)" if tracking else "goal",
                                              position=(0.0, -0.06, 0.0), anchor="bottom-center")
        if rig is not None:
            wxyz, position = wxyz_position(rig.lMr)
            scene.add_camera_frustum("/goal/right", fov=camera_fov, aspect=camera_aspect, scale=self.frustum_scale,
                                     color=palette.GOAL_CAMERA, thickness=0.003, wxyz=wxyz, position=position)

        wxyz, position = wxyz_position(wMc_start)
        self.start = scene.add_transform_controls("/start", scale=0.15, line_width=2.0, wxyz=wxyz,
                                                  position=position, depth_test=False)
        # the gizmo is the camera, the end-effector carrying a rig's two cameras (eMl, eMr), or the target
        offsets = {} if fixed_camera else {"frustum": np.eye(4)} if rig is None else \
            {"frustum": rig.eMl, "frustum_right": rig.eMr}
        for name, offset in offsets.items():
            wxyz, position = wxyz_position(offset)
            scene.add_camera_frustum(f"/start/{name}", fov=camera_fov, aspect=camera_aspect, scale=self.frustum_scale,
                                     color=palette.START_CAMERA, thickness=0.002, wxyz=wxyz, position=position)
        self.start_label = scene.add_label("/start/label", "target start (drag me)" if fixed_camera else
                                           "start (drag me)", position=(0.0, -0.06, 0.0), anchor="bottom-center")
        self.wMc_goal, self.wMc_start = np.asarray(wMc_goal, dtype=float), np.asarray(wMc_start, dtype=float)
        self.place_labels()

        @self.start.on_update
        def _(event: viser.TransformControlsEvent) -> None:
            self.on_start_moved(np.array(event.target.wxyz), np.array(event.target.position), event.phase)

        self.cameras, self.axes, self.done_paths, self.predicted_paths, self._paths = [], [], [], [], []
        self.right_cameras, self.rays, self.ghosts = [], [], []
        self.triangulated: list[viser.IcosphereHandle] = []
        self.triangulation_rays: viser.LineSegmentsHandle | None = None

    def place_labels(self, up: np.ndarray | None = None) -> None:
        """The "start" and "goal" labels one above the other along the world's ``up`` (``views.label_places``;
        a robot's up when its run comes: ``Session._show_runs``), so that they never overlap."""
        if self.goal_label is None:  # a fixed camera: the target's goal is labelled apart
            return
        (start, start_anchor), (goal, goal_anchor) = label_places(self.wMc_start, self.wMc_goal, up)
        self.start_label.position, self.start_label.anchor = tuple(float(v) for v in start), start_anchor
        self.goal_label.position, self.goal_label.anchor = tuple(float(v) for v in goal), goal_anchor

    def _target(self, g: SceneGeometry) -> None:
        scene = self.scene
        if g.plate is not None:
            scene.add_mesh_simple("/target/plate", g.plate.vertices, g.plate.faces, color=palette.PLATE,
                                  side="double", flat_shading=True)
        if g.body is not None:
            scene.add_mesh_simple("/target/body", g.body.vertices, g.body.faces, color=palette.BODY,
                                  side="double")
        if g.sphere is not None:
            centre, radius = g.sphere
            scene.add_icosphere("/target/sphere", radius=radius, color=palette.BODY, position=tuple(centre),
                                subdivisions=4)
        for i, outline in enumerate(g.outlines):
            closed = np.stack([outline, np.roll(outline, -1, axis=0)], axis=1)
            scene.add_line_segments(f"/target/outline_{i}", closed, palette.OUTLINE, thickness=2.0,
                                    thickness_units="screen")
        if len(g.segments):
            colors = palette.LINE_AXIS if g.kind == "cylinder" else None
            segments = np.asarray(g.segments, dtype=float)
            per_segment = np.array([colors or palette.point_color(i) for i in range(len(segments))], np.uint8)
            scene.add_line_segments("/target/lines", segments, np.repeat(per_segment[:, None], 2, axis=1),
                                    thickness=2.0 if g.kind == "cylinder" else 5.0, thickness_units="screen")
        for i, point in enumerate(g.markers):
            scene.add_icosphere(f"/target/point_{i + 1}", radius=g.marker_radius, color=palette.point_color(i),
                                position=tuple(point))

    def _target_copy(self, name: str, color: palette.RGB) -> viser.FrameHandle:
        """The target's outlines and points in one colour, under a frame of its own (a compared run's target)."""
        scene, g = self.scene, self.geometry
        frame = scene.add_frame(name, show_axes=False)
        for i, outline in enumerate(g.outlines):
            closed = np.stack([outline, np.roll(outline, -1, axis=0)], axis=1)
            scene.add_line_segments(f"{name}/outline_{i}", closed, color, thickness=2.0, thickness_units="screen")
        for i, point in enumerate(g.markers):
            scene.add_icosphere(f"{name}/point_{i + 1}", radius=0.6 * g.marker_radius, color=color,
                                position=tuple(point))
        return frame

    def _goal_target(self) -> None:
        """The target where it must end (eye-to-hand): its outlines and points in the goal colour."""
        self._target_copy("/goal_target", palette.GOAL_CAMERA)
        self.scene.add_label("/goal_target/label", "target at the goal", position=(0.0, -0.04, 0.0),
                             anchor="bottom-center", font_screen_scale=0.8)

    def move_start(self, wMc_start: np.ndarray) -> None:
        if self.start is not None:
            self.start.wxyz, self.start.position = wxyz_position(wMc_start)

    # ------------------------------------------------------------------ runs

    def show_runs(self, paths: list[np.ndarray], right_cameras: list[np.ndarray | None] | None = None) -> None:
        """One predicted camera path per run ((K+1, 3), m); a camera and a path so far for each.

        ``right_cameras[r]`` (a stereo run): the right camera's pose in the left one's frame (lMr),
        drawn as a second frustum carried by run r's camera, with the rays to the point.
        """
        scene = self.scene
        for handles in (self.right_cameras, self.rays, self.compare_targets):
            for handle in handles:
                if handle is not None:
                    handle.remove()
        self.right_cameras, self.rays, self.compare_targets = [], [], []
        if self.fixed_camera:  # each further run moves its own copy of the target, in its colour
            for r in range(1, len(paths)):
                self.compare_targets.append(self._target_copy(f"/compare_target/{r}", palette.RUN_COLORS[r]))
        for handles in (self.axes, self.cameras, self.done_paths, self.predicted_paths):  # children first
            for handle in handles[len(paths):]:
                handle.remove()
            del handles[len(paths):]
        for r, path in enumerate(paths):
            color = palette.RUN_COLORS[r]
            segments = _segments(path)
            if r < len(self.predicted_paths):
                self.predicted_paths[r].points = segments
            else:
                self.predicted_paths.append(scene.add_line_segments(
                    f"/path/{r}/predicted", segments, _faded(color), thickness=2.0, thickness_units="screen"))
                self.done_paths.append(DonePath(scene, f"/path/{r}/done", color))
                self.cameras.append(scene.add_camera_frustum(
                    f"/camera/{r}", fov=self.fov, aspect=self.aspect, scale=self.frustum_scale * 1.2, color=color,
                    thickness=0.004 if r == 0 else 0.003))
                self.axes.append(scene.add_line_segments(
                    f"/camera/{r}/optical_axis", np.array([[[0.0, 0.0, 0.0], [0.0, 0.0, 0.1]]]), color,
                    thickness=1.5, thickness_units="screen"))
        self._paths = [np.asarray(p) for p in paths]
        for done, path in zip(self.done_paths, self._paths):
            done.set_path(path)
        for r, lMr in enumerate(right_cameras or []):
            if lMr is None:
                self.right_cameras.append(None)
                self.rays.append(None)
                continue
            color = palette.RUN_COLORS[r]
            wxyz, position = wxyz_position(lMr)
            self.right_cameras.append(scene.add_camera_frustum(
                f"/camera/{r}/right", fov=self.fov, aspect=self.aspect, scale=self.frustum_scale * 1.2, color=color,
                thickness=0.004 if r == 0 else 0.003, wxyz=wxyz, position=position))
            self.rays.append(scene.add_line_segments(
                f"/stereo/{r}/rays", np.zeros((3, 2, 3)), _faded(color, 0.3), thickness=1.5,
                thickness_units="screen"))

    # ------------------------------------------------------------------ time-varying runs, virtual links

    def show_ghost(self, path: np.ndarray | None) -> None:
        """The camera path of the run shown before the last change of a setting, faded (None: none)."""
        if path is None:
            if self.ghost_path is not None:
                self.ghost_path.remove()
                self.ghost_path = None
            return
        segments = _segments(path)
        if self.ghost_path is not None:
            self.ghost_path.points = segments
            return
        self.ghost_path = self.scene.add_line_segments("/ghost/path", segments, palette.GHOST_RUN, thickness=1.5,
                                                       thickness_units="screen")

    def show_target_paths(self, paths: list[np.ndarray | None]) -> None:
        """A moving target's whole path per run ((K+1, 3) m, or None: that run's target stays or moves as run
        0's does); a compared run whose target has a path of its own gets its own target copy, in its colour."""
        scene = self.scene
        if self.tracking:  # after show_runs: the compared runs' targets, aligned with runs 1, 2, ...
            for handle in self.compare_targets:
                if handle is not None:
                    handle.remove()
            self.compare_targets = []
            for r in range(1, len(paths)):
                own = paths[r] is not None
                self.compare_targets.append(
                    self._target_copy(f"/compare_target/{r}", palette.RUN_COLORS[r]) if own else None)
        for r, handle in enumerate(self.target_paths):
            if handle is not None and (r >= len(paths) or paths[r] is None):
                handle.remove()
        self.target_paths = [self.target_paths[r] if r < len(self.target_paths) and paths[r] is not None else None
                             for r in range(len(paths))]
        self._target_path_keys = (self._target_path_keys + [None] * len(paths))[:len(paths)]
        for r, path in enumerate(paths):
            if path is None:
                self._target_path_keys[r] = None
                continue
            key = path
            if self.target_paths[r] is not None and self._target_path_keys[r] is key:
                continue
            color = palette.TARGET_PATH if r == 0 else _faded(palette.RUN_COLORS[r], 0.3)
            segments = _segments(np.asarray(path, dtype=float))
            if self.target_paths[r] is not None:
                self.target_paths[r].points = segments  # type: ignore[union-attr]
            else:
                self.target_paths[r] = scene.add_line_segments(f"/target_path/{r}", segments, color, thickness=3.0,
                                                               thickness_units="screen")
            self._target_path_keys[r] = key

    def show_plans(self, plans: list[PlannedPath | None]) -> None:
        """Each run's planned reference in 3D: the planned path (what it moves: the camera, or the target
        eye-to-hand) and, for a planned camera, a ghost frustum moved by ``show_frame``; None: no plan."""
        scene = self.scene
        plans = [plan if plan is not None and len(plan.path) else None for plan in plans]  # no path: none in 3D
        for r, handles in enumerate(self.plans):
            if handles is not None and (r >= len(plans) or plans[r] is None):
                scene.remove_by_name(f"/plan/{r}")
        self.plans = [self.plans[r] if r < len(self.plans) and plans[r] is not None else None
                      for r in range(len(plans))]
        self._plan_keys = (self._plan_keys + [None] * len(plans))[:len(plans)]
        for r, plan in enumerate(plans):
            if plan is None:
                self._plan_keys[r] = None
                continue
            if self.plans[r] is not None and self._plan_keys[r] is plan:
                continue
            color = palette.PLANNED if r == 0 else _faded(palette.RUN_COLORS[r], 0.25)
            segments = _segments(plan.path)
            if self.plans[r] is not None:
                path, ghost = self.plans[r]  # type: ignore[misc]
                path.points = segments
            else:
                scene.add_frame(f"/plan/{r}", show_axes=False, wxyz=(1.0, 0.0, 0.0, 0.0), position=(0.0, 0.0, 0.0))
                path = scene.add_line_segments(f"/plan/{r}/path", segments, color, thickness=3.0,
                                               thickness_units="screen")
                ghost = None
                if plan.moves == "camera":
                    wxyz, position = wxyz_position(plan.poses[0])
                    ghost = scene.add_camera_frustum(f"/plan/{r}/camera", fov=self.fov, aspect=self.aspect,
                                                     scale=self.frustum_scale * 0.8, color=color, thickness=0.002,
                                                     wxyz=wxyz, position=position)
                    if r == 0:
                        scene.add_label(f"/plan/{r}/camera/label", "planned", position=(0.0, 0.05, 0.0),
                                        anchor="top-center", font_screen_scale=0.7)
                self.plans[r] = (path, ghost)
            self._plan_keys[r] = plan

    def show_links(self, links: list[VirtualLinkDrawing | None]) -> None:
        """Each run's virtual link at the goal: an arrow per free translation, an axis with a ring (its sense)
        per free rotation, tagged T1.., R1.. for run 0 (``link_tags``); None (or nothing free): not drawn."""
        scene = self.scene
        for r, frame in enumerate(self.links):
            if frame is not None and (r >= len(links) or links[r] is None or self._link_keys[r] is not links[r]):
                frame.remove()
                self.links[r] = None
        self.links = (self.links + [None] * len(links))[:len(links)]
        self._link_keys = (self._link_keys + [None] * len(links))[:len(links)]
        for r, link in enumerate(links):
            if link is None:
                self._link_keys[r] = None
                continue
            if self.links[r] is not None:
                continue  # the same drawing: kept
            name = f"/virtual_link/{r}"
            frame = scene.add_frame(name, show_axes=False, wxyz=(1.0, 0.0, 0.0, 0.0), position=(0.0, 0.0, 0.0))
            translation = palette.LINK_TRANSLATION if r == 0 else palette.RUN_COLORS[r]
            rotation = palette.LINK_ROTATION if r == 0 else _faded(palette.RUN_COLORS[r], 0.3)
            if len(link.arrows):
                segments = np.concatenate([link.arrows, arrow_heads(link.arrows)])
                scene.add_line_segments(f"{name}/translations", segments, translation, thickness=5.0 if r == 0 else 3.0,
                                        thickness_units="screen")
            if len(link.axes):
                rings = rotation_rings(link).reshape(-1, 2, 3)
                scene.add_line_segments(f"{name}/rotations", np.concatenate([link.axes, rings]), rotation,
                                        thickness=3.0 if r == 0 else 2.0, thickness_units="screen")
            if r == 0:  # T1, R1, ... at each element's end; their words under the image (``link_legend``)
                ends = [arrow[1] for arrow in link.arrows] + [axis[1] for axis in link.axes]
                for i, (end, tag) in enumerate(zip(ends, link_tags(link))):
                    scene.add_label(f"{name}/label_{i}", tag, position=tuple(float(c) for c in end),
                                    anchor="bottom-left", font_screen_scale=0.8)
            self.links[r] = frame
            self._link_keys[r] = link

    def show_triangulation(self, points_w: np.ndarray, rays: np.ndarray) -> None:
        """Triangulated points (N, 3; NaN rows hidden) in point colours and their rays (M, 2, 3) from the centres."""
        scene = self.scene
        for i, point in enumerate(points_w):
            if i == len(self.triangulated):
                self.triangulated.append(scene.add_icosphere(
                    f"/triangulated/point_{i + 1}", radius=0.007, color=palette.point_color(i), subdivisions=2))
            handle, shown = self.triangulated[i], bool(np.all(np.isfinite(point)))
            if handle.visible != shown:
                handle.visible = shown
            if shown:
                handle.position = tuple(float(c) for c in point)
        segments = rays if len(rays) else np.zeros((1, 2, 3))
        if self.triangulation_rays is None:
            self.triangulation_rays = scene.add_line_segments("/triangulated/rays", segments, (150, 150, 150),
                                                              thickness=1.0, thickness_units="screen")
        else:
            self.triangulation_rays.points = segments

    def show_ghosts(self, ghosts: list[tuple[np.ndarray, palette.RGB, str]]) -> None:
        """Ghost cameras (wMc, colour, label), e.g. the candidate motions of a homography; [] removes them."""
        scene = self.scene
        for frustum, label in self.ghosts[len(ghosts):]:
            label.remove()
            frustum.remove()
        del self.ghosts[len(ghosts):]
        for i, (wMc, color, text) in enumerate(ghosts):
            wxyz, position = wxyz_position(wMc)
            if i < len(self.ghosts):
                frustum, label = self.ghosts[i]
                frustum.wxyz, frustum.position = wxyz, position
                if tuple(frustum.color) != tuple(color):
                    frustum.color = color
                if label.text != text:
                    label.text = text
                continue
            frustum = scene.add_camera_frustum(f"/candidates/{i}", fov=self.fov, aspect=self.aspect,
                                               scale=self.frustum_scale, color=color, thickness=0.002, wxyz=wxyz,
                                               position=position)
            # labels staggered along the frustum's y: candidates that coincide stay readable
            label = scene.add_label(f"/candidates/{i}/label", text, position=(0.0, 0.05 + 0.03 * i, 0.0),
                                    anchor="top-center", font_screen_scale=0.7)
            self.ghosts.append((frustum, label))

    def show_frame(self, frames: list[int], poses: list[tuple[np.ndarray, np.ndarray]], depths: list[float],
                   images: list[np.ndarray | EncodedPicture | None], right_images: list[np.ndarray | None] | None = None,
                   rays: list[np.ndarray | None] | None = None,
                   target_poses: list[tuple[np.ndarray, np.ndarray]] | None = None,
                   goal_pose: tuple[np.ndarray, np.ndarray] | None = None,
                   plan_poses: list[tuple[np.ndarray, np.ndarray] | None] | None = None) -> None:
        """Each run's camera at its frame: pose (wxyz, position), image on the frustum, optical axis, path so far;
        for a stereo run the right camera's image and the rays (3, 2, 3) of the epipolar plane; the target's
        poses (wxyz, position), one per run, when it moves (eye-to-hand, or a moving target: then the goal
        camera's pose ``goal_pose`` and the virtual links ride with run 0's target); each planned camera's
        pose (``plan_poses``, None for a run without a plan)."""
        for r, pose in enumerate(target_poses or []):
            frame = self.target_frame if r == 0 else self.compare_targets[r - 1] if r - 1 < len(
                self.compare_targets) else None
            if frame is not None:
                frame.wxyz, frame.position = pose
            if self.tracking and r < len(self.links) and self.links[r] is not None:
                self.links[r].wxyz, self.links[r].position = pose if frame is not None else target_poses[0]  # type: ignore[union-attr]
        if goal_pose is not None and self.goal is not None:
            self.goal.wxyz, self.goal.position = goal_pose
        for r, pose in enumerate(plan_poses or []):
            if pose is not None and r < len(self.plans) and self.plans[r] is not None:
                ghost = self.plans[r][1]  # type: ignore[index]
                if ghost is not None:
                    ghost.wxyz, ghost.position = pose
        for r, image in enumerate(right_images or []):
            if r < len(self.right_cameras) and self.right_cameras[r] is not None and image is not None:
                self.right_cameras[r].image = image  # type: ignore[union-attr]
        for r, segments in enumerate(rays or []):
            if r < len(self.rays) and self.rays[r] is not None and segments is not None:
                self.rays[r].points = segments  # type: ignore[union-attr]
        for r, (k, pose, depth, image) in enumerate(zip(frames, poses, depths, images)):
            if r >= len(self.cameras):
                break
            camera = self.cameras[r]
            camera.wxyz, camera.position = pose
            if isinstance(image, EncodedPicture):  # drawn and encoded once for every tab (``frames``)
                show_picture(camera, image)
            elif image is not None:
                camera.image = image
            length = float(np.clip(depth, 0.02, 10.0)) if np.isfinite(depth) else 0.1
            self.axes[r].points = np.array([[[0.0, 0.0, 0.0], [0.0, 0.0, length]]])
            self.done_paths[r].show(k)
