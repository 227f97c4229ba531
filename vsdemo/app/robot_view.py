"""A run's robot in a tab's 3D scene, drawn from its URDF by ``viser.extras.ViserUrdf``.

Scene names: ``/robot/0`` (``/robot/1`` for a comparison's second run) is a frame at the robot's base
pose in the scene frame (``vsdemo.views.robots.RobotDrawing.base_pose``); ViserUrdf hangs the links
under it (``/robot/0/visual/...``) and ``update_cfg`` moves them to the playback frame's joint
positions; a compared run's robot is see-through in its run's colour, without its base link (the first
robot's stands there). ``/robot_floor`` is the floor under the base. Everything is built from the core's
``RobotDrawing``: the app computes no pose.

A robot is drawn once per (URDF, base pose, colour) and kept across re-simulations, which only move
its joints; a new lesson clears the whole scene (``SceneView.build``), robots included.

Playback: ``ViserUrdf.update_cfg`` runs yourdfpy's forward kinematics and a rotation-to-quaternion per
joint at every call (1.1-1.5 ms a frame for the SCARA here, 2.4 ms for the Panda). With ten tabs
playing the SCARA that cost, taken under the GIL by every player thread, cut the frames reaching each
tab from about 9 to 2 per second. So the robot is posed with ``update_cfg`` when it is drawn, and during
playback its joint frames are set from the transforms the core made for the whole run
(``RobotDrawing.joint_poses``, equal to yourdfpy's to 1e-15; quaternions made once per run here): 0.3 ms
a frame. ``tests/test_app_robots.py`` checks that both paths put every joint frame at the same pose.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import viser

from ..views.robots import RobotDrawing
from . import palette
from .scene import wxyz_position, wxyz_positions

#: update_cfg times kept per robot (seconds), for the frame-cost figures
KEPT_TIMES = 400


class RobotView:
    """One robot in one tab's scene: a base frame at the drawing's base pose and the URDF's links under it."""

    def __init__(self, client: viser.ClientHandle, drawing: RobotDrawing, name: str,
                 color: palette.RGB | None = None):
        self.name = name
        self.key = drawing_key(drawing, color)
        wxyz, position = wxyz_position(drawing.base_pose)
        self.base = client.scene.add_frame(name, show_axes=False, wxyz=wxyz, position=position)
        override = None if color is None else (*(c / 255.0 for c in color), palette.COMPARED_ROBOT_OPACITY)
        # imported with the first robot: viser.extras brings trimesh and networkx, half a second of every
        # server's start that the lessons without a robot never need
        from viser.extras import ViserUrdf

        self.urdf = ViserUrdf(client, Path(drawing.urdf_path), root_node_name=name,
                              mesh_color_override=override)
        names = self.urdf.get_actuated_joint_names()
        if tuple(names) != drawing.joint_names:  # the core's drawing is in the URDF's order: they must agree
            raise ValueError(f"{Path(drawing.urdf_path).name}: ViserUrdf's joints {names} are not the drawing's "
                             f"{drawing.joint_names}")
        # ViserUrdf's joint frames, one per URDF joint in the file's order (as the core's joint_poses), if they
        # can be read; else every frame goes through update_cfg
        frames = list(getattr(self.urdf, "_joint_frames", ()))
        joints = [getattr(j, "name", None) for j in getattr(self.urdf, "_joint_map_values", ())]
        self.frames = frames if joints == list(drawing.urdf_joint_names) and len(frames) == len(joints) else None
        if color is not None:  # a compared run's arm: its base link stands where the first one's does
            for mesh in getattr(self.urdf, "_meshes", ()):
                if mesh.name.rsplit("/", 1)[0] == f"{name}/visual":  # a mesh of the root link: it never moves
                    mesh.visible = False
        self.update_seconds: list[float] = []
        self.shown: np.ndarray | None = None
        self.poses: tuple[np.ndarray, np.ndarray] | None = None
        self.drawing = drawing
        self.set_run(drawing)
        self.update_cfg(drawing.configuration(0))

    def set_run(self, drawing: RobotDrawing) -> None:
        """The run this robot plays: its joints' frames as quaternions and positions, (K+1, J, 4) and (K+1, J, 3)."""
        self.drawing, self.shown = drawing, None
        if drawing.joint_poses is None or self.frames is None:
            self.poses = None
            return
        k, j = drawing.joint_poses.shape[:2]
        wxyz, positions = wxyz_positions(drawing.joint_poses.reshape(k * j, 4, 4))
        self.poses = (wxyz.reshape(k, j, 4), positions.reshape(k, j, 3))

    def update_cfg(self, configuration: np.ndarray) -> None:
        """Pose the links with ViserUrdf's own forward kinematics (the reference the playback path matches)."""
        started = time.perf_counter()
        self.urdf.update_cfg(np.asarray(configuration, dtype=float))
        self.update_seconds = self.update_seconds[-(KEPT_TIMES - 1):] + [time.perf_counter() - started]

    def show(self, f: int) -> None:
        """Move the links to the run's frame f."""
        configuration = self.drawing.configuration(f)
        if self.shown is not None and np.array_equal(configuration, self.shown):
            return  # a paused or ended run: nothing moved
        if self.poses is None:
            self.update_cfg(configuration)
        else:
            started = time.perf_counter()
            f = int(min(max(f, 0), len(self.poses[0]) - 1))
            for frame, wxyz, position in zip(self.frames, self.poses[0][f], self.poses[1][f]):  # type: ignore[arg-type]
                frame.wxyz = wxyz
                frame.position = position
            self.update_seconds = self.update_seconds[-(KEPT_TIMES - 1):] + [time.perf_counter() - started]
        self.shown = configuration.copy()

    def remove(self) -> None:
        """Take the robot out of the scene (removing the base frame removes every link under it)."""
        if not self.base._impl.removed:
            self.base.remove()


def drawing_key(drawing: RobotDrawing, color: palette.RGB | None) -> tuple:
    """What a drawn robot depends on: its URDF, its base pose and its colour (not its joints)."""
    return (str(drawing.urdf_path), np.round(drawing.base_pose, 12).tobytes(), color)


class Robots:
    """The robots of a tab's runs: one per run that moves a robot (the first in its URDF colours, a compared
    run's see-through in its run colour) and the floor under the first one's base."""

    def __init__(self, client: viser.ClientHandle):
        self.client = client
        self.views: list[RobotView | None] = []
        self.floor: viser.GridHandle | None = None
        self._floor_key: tuple | None = None

    def forget(self) -> None:
        """The scene was cleared (a new lesson): the handles are gone with it."""
        self.views, self.floor, self._floor_key = [], None, None

    def show_runs(self, drawings: list[RobotDrawing | None], floor: tuple[np.ndarray, float] | None) -> None:
        """One robot per run's drawing (None: that run moves no robot); robots already drawn the same way stay."""
        scene = self.client.scene
        kept: list[RobotView | None] = []
        for r, drawing in enumerate(drawings):
            old = self.views[r] if r < len(self.views) else None
            if drawing is None:
                if old is not None:
                    old.remove()
                kept.append(None)
                continue
            color = None if r == 0 else palette.RUN_COLORS[r % len(palette.RUN_COLORS)]
            if old is not None and old.key == drawing_key(drawing, color):
                old.set_run(drawing)
                kept.append(old)
                continue
            if old is not None:
                old.remove()
            kept.append(RobotView(self.client, drawing, f"/robot/{r}", color))
        for old in self.views[len(drawings):]:
            if old is not None:
                old.remove()
        self.views = kept
        key = None if floor is None else (np.round(floor[0], 12).tobytes(), floor[1])
        if key != self._floor_key:
            if self.floor is not None and not self.floor._impl.removed:
                self.floor.remove()
            self.floor = None
            if floor is not None:
                pose, size = floor
                wxyz, position = wxyz_position(pose)
                self.floor = scene.add_grid("/robot_floor", width=size, height=size, plane="xy", wxyz=wxyz,
                                            position=position, cell_size=0.1, section_size=0.5,
                                            cell_color=(225, 225, 225), section_color=(175, 175, 175))
            self._floor_key = key

    def show_frame(self, frames: list[int]) -> None:
        """Each run's robot at its frame (``frames[r]``: run r's frame)."""
        for view, f in zip(self.views, frames):
            if view is not None:
                view.show(f)

    @property
    def drawn(self) -> bool:
        return any(view is not None for view in self.views)

    def update_seconds(self) -> list[float]:
        """The times every robot of the tab took to move its links (seconds), most recent last."""
        return [t for view in self.views if view is not None for t in view.update_seconds]
