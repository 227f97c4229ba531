"""A robot run as the app draws it: the URDF, where its base is in the scene, its joints frame by frame.

The app draws every run in one scene frame (``poses.scene_poses``): the object frame for an
eye-in-hand camera, the goal frame of the target for an eye-to-hand camera (the camera fixed where
the goal camera is). A robot's joints and its URDF live in the robot's base frame ``w`` of the
scenario's ``[robot]`` table (the run's world, ``Result.world``), so the drawing needs the base in the
scene frame, ``sMw = poses.scene_frame(result)^-1``:

- eye-in-hand, the target is fixed in the base frame at ``wMo`` and the scene frame is the
  object's: ``sMw = wMo^-1``; the camera is then ``sMw wMe(q) eMc``, which is the run's
  ``cMo^-1``;
- eye-to-hand, the camera is fixed in the base frame at ``wMc`` and the scene puts it at
  ``cdMo^-1``: ``sMw = cdMo^-1 wMc^-1``; the target ``sMw wMe(q) eMo`` is then the run's
  ``cdMo^-1 cMo``, the moving target of ``scene_poses``.

``robot_drawing(scenario, result)`` gives that pose with the URDF file, the joint positions of every
frame in the URDF's actuated-joint order (the order ``viser.extras.ViserUrdf.update_cfg`` and
yourdfpy take: the file order of the non-fixed, non-mimic joints), every joint's transform at every
frame (``joint_transforms``: what ``update_cfg`` would set, made once for the whole run so that
playback only moves frames), the joint names, kinds and limits, and the units a plot shows them in
(degrees for revolute joints, metres for prismatic ones). ``robot_floor`` is the floor under the
base; ``command_units`` names the unit of each command component; ``robot_viewpoint`` frames the
robot, its target and its camera in the 3D view, upright.

Pure numpy (and the core's ``RobotModel``, pinocchio, for the forward kinematics that frames the
view and checks the drawing); no drawing library.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..camera import transform_points
from ..geometry import inverse
from ..robots.registry import platform_kind
from .poses import Lens, fit_distance, scene_frame, world_poses

Array = np.ndarray

#: the unit of one joint's position, of its velocity and of its effort, by joint kind
POSITION_UNITS = {"revolute": "deg", "prismatic": "m"}
VELOCITY_UNITS = {"revolute": "rad/s", "prismatic": "m/s"}
EFFORT_UNITS = {"revolute": "N m", "prismatic": "N"}
#: the units of the six components of a twist (v, w)
TWIST_UNITS = ("m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s")
#: how far above the horizon the 3D view looks down at a robot, degrees
VIEW_ELEVATION_DEG = 28.0
#: a robot's view looks this share of the way from the robot's middle to the task's (``robot_viewpoint``)
TASK_WEIGHT = 0.65
#: and frames at least this share of the robot's radius (the arm stays in sight), at least this far (m)
ROBOT_SHARE, MIN_ROBOT_VIEW = 0.55, 0.6
#: how much the 3D view looks at a robot from behind its base (0: from the side of the base-target line)
BEHIND = 0.45


def urdf_actuated_joints(path: str | Path) -> tuple[str, ...]:
    """The actuated joints of a URDF file in its own order: the file order of the ``<joint>`` elements that
    are neither fixed nor mimic joints (yourdfpy's ``actuated_joint_names``, which ViserUrdf follows)."""
    return tuple(j.name for j in urdf_joints(path) if j.kind != "fixed")


@dataclass(frozen=True, eq=False)
class UrdfJoint:
    """One ``<joint>`` of a URDF file: its kind, its origin (the child's frame in the parent link's frame at
    zero) and its axis (in the child's frame)."""

    name: str
    kind: str
    parent: str
    child: str
    origin: Array
    axis: Array


def _numbers(text: str | None, default: tuple[float, ...]) -> Array:
    return np.array([float(v) for v in text.split()]) if text else np.array(default, dtype=float)


def urdf_joints(path: str | Path) -> tuple[UrdfJoint, ...]:
    """Every joint of a URDF file, in the file's order (yourdfpy's ``joint_map``, whose order ViserUrdf's
    joint frames follow). Only revolute, prismatic and fixed joints (the kinds ``RobotModel`` accepts),
    no mimic joints."""
    from scipy.spatial.transform import Rotation

    out = []
    for j in ElementTree.parse(path).getroot().findall("joint"):
        name, kind = j.get("name", ""), j.get("type", "")
        if kind not in ("revolute", "prismatic", "fixed") or j.find("mimic") is not None:
            mimic = ", mimic" if j.find("mimic") is not None else ""
            raise ValueError(f"{Path(path).name}: joint '{name}' ({kind}{mimic}) cannot be drawn: revolute, "
                             "prismatic and fixed joints only")
        element = j.find("origin")
        origin = np.eye(4)
        if element is not None:
            origin[:3, :3] = Rotation.from_euler("xyz", _numbers(element.get("rpy"), (0.0, 0.0, 0.0))).as_matrix()
            origin[:3, 3] = _numbers(element.get("xyz"), (0.0, 0.0, 0.0))
        axis_element = j.find("axis")
        axis = _numbers(axis_element.get("xyz") if axis_element is not None else None, (1.0, 0.0, 0.0))
        parent, child = j.find("parent"), j.find("child")
        out.append(UrdfJoint(name, kind, parent.get("link", "") if parent is not None else "",
                             child.get("link", "") if child is not None else "", origin, axis))
    return tuple(out)


def joint_transforms(joints: tuple[UrdfJoint, ...], names: tuple[str, ...], q: Array) -> Array:
    """(K, J, 4, 4): for K configurations q (K, n) of the actuated joints ``names``, each URDF joint's child
    frame in its parent link's frame, ``origin @ motion(axis, q)`` (a rotation about the axis, a
    translation along it, nothing for a fixed joint): the transforms ``ViserUrdf.update_cfg`` puts on
    its joint frames, for a whole run at once."""
    from scipy.spatial.transform import Rotation

    q = np.atleast_2d(np.asarray(q, dtype=float))
    out = np.broadcast_to(np.eye(4), (len(q), len(joints), 4, 4)).copy()
    for i, joint in enumerate(joints):
        motion = np.broadcast_to(np.eye(4), (len(q), 4, 4)).copy()
        if joint.kind == "revolute":
            axis = joint.axis / np.linalg.norm(joint.axis)
            motion[:, :3, :3] = Rotation.from_rotvec(q[:, names.index(joint.name), None] * axis).as_matrix()
        elif joint.kind == "prismatic":
            motion[:, :3, 3] = q[:, names.index(joint.name), None] * joint.axis
        out[:, i] = joint.origin @ motion
    return out


@dataclass(frozen=True, eq=False)
class RobotDrawing:
    """What the app needs to draw a robot run (module docstring).

    ``joints`` (K+1, n) and every per-joint tuple are in the URDF's actuated-joint order
    (``joint_names``); ``base_pose`` (4 x 4) is the robot's base frame in the scene frame; ``flange``
    (K+1, 4, 4) the flange in the scene frame at each frame (forward kinematics), ``carries`` what
    rides on it ("camera" or "target").
    """

    urdf_path: Path
    model: str
    base_pose: Array
    joint_names: tuple[str, ...]
    joint_kinds: tuple[str, ...]
    lower: Array
    upper: Array
    velocity_limit: Array
    effort_limit: Array
    joints: Array
    flange: Array
    carries: str
    #: the columns of the run's ``Result.joints`` (the core's joint order) that make ``joints``
    order: tuple[int, ...]
    #: every joint of the URDF (fixed ones too) in the file's order, and (K+1, J, 4, 4) each one's child frame
    #: in its parent link's frame at every frame of the run (``joint_transforms``)
    urdf_joint_names: tuple[str, ...] = ()
    joint_poses: Array | None = None

    @property
    def dof(self) -> int:
        return len(self.joint_names)

    @property
    def frames(self) -> int:
        return len(self.joints)

    def configuration(self, f: int) -> Array:
        """The joint positions at frame f (rad and m), in the URDF's actuated-joint order."""
        return self.joints[int(min(max(f, 0), self.frames - 1))]

    @property
    def core_joint_kinds(self) -> tuple[str, ...]:
        """The joint kinds in the core's joint order (the order of ``Result.joints``, ``command`` and
        ``command_labels``)."""
        kinds = [""] * self.dof
        for urdf_index, core_index in enumerate(self.order):
            kinds[core_index] = self.joint_kinds[urdf_index]
        return tuple(kinds)

    @property
    def up(self) -> Array:
        """The robot's vertical (its base frame's z axis) in the scene frame."""
        return self.base_pose[:3, 2].copy()

    @property
    def units(self) -> tuple[str, ...]:
        """The unit each joint's position is shown in: "deg" (revolute) or "m" (prismatic)."""
        return tuple(POSITION_UNITS[kind] for kind in self.joint_kinds)

    def shown(self, values: Array) -> Array:
        """Joint positions (..., n) in rad and m -> the units of ``units`` (degrees and metres)."""
        scale = np.array([math.degrees(1.0) if kind == "revolute" else 1.0 for kind in self.joint_kinds])
        return np.asarray(values, dtype=float) * scale

    @property
    def shown_joints(self) -> Array:
        """(K+1, n) the joint positions in degrees and metres."""
        return self.shown(self.joints)

    @property
    def shown_limits(self) -> tuple[Array, Array]:
        """(lower, upper) of each joint in degrees and metres."""
        return self.shown(self.lower), self.shown(self.upper)


def robot_drawing(scenario, result) -> RobotDrawing | None:  # type: ignore[no-untyped-def]
    """The drawing of a robot run (module docstring), or None when the run moves no robot.

    >>> import vsdemo
    >>> from vsdemo.lessons import load_lesson
    >>> s = load_lesson("scara-four-schemes").with_overrides({"control.max_iterations": 3})
    >>> drawing = robot_drawing(s, vsdemo.simulate(s))
    >>> drawing.joint_names, drawing.joints.shape, drawing.units
    (('joint1', 'joint2', 'joint3', 'joint4'), (4, 4), ('deg', 'deg', 'm', 'deg'))
    """
    config = platform_kind(scenario).robot(scenario)
    if config is None or result.joints is None:
        return None
    from ..robots.model import RobotModel

    model = RobotModel(config.path)
    names = urdf_actuated_joints(model.path)
    if sorted(names) != sorted(model.joint_names):
        raise ValueError(f"{model.path.name}: the URDF's actuated joints {names} are not the model's "
                         f"{model.joint_names}")
    order = tuple(model.joint_names.index(name) for name in names)
    base = inverse(scene_frame(result))
    joints_core = np.asarray(result.joints, dtype=float)
    flange = np.array([base @ model.flange_pose(q) for q in joints_core])
    idx = list(order)
    limits = model.limits
    joints = joints_core[:, idx].copy()
    every = urdf_joints(model.path)
    return RobotDrawing(urdf_path=model.path, model=config.model, base_pose=base, joint_names=names,
                        joint_kinds=tuple(model.joint_kinds[i] for i in idx), lower=limits.lower[idx].copy(),
                        upper=limits.upper[idx].copy(), velocity_limit=limits.velocity[idx].copy(),
                        effort_limit=limits.effort[idx].copy(), joints=joints, flange=flange,
                        carries="target" if result.moving == "target" else "camera", order=order,
                        urdf_joint_names=tuple(j.name for j in every),
                        joint_poses=joint_transforms(every, names, joints))


def mounted_poses(scenario, drawing: RobotDrawing) -> Array:  # type: ignore[no-untyped-def]
    """(K+1, 4, 4) what rides on the drawn flange, in the scene frame: the camera (flange eMc) or the
    target (flange eMo). Equal to the run's ``world_poses`` camera or target: the check that the robot
    is drawn where the run's camera or target is."""
    config = platform_kind(scenario).robot(scenario)
    mount = config.eMo if drawing.carries == "target" else config.eMc
    return drawing.flange @ mount


def joint_origins(scenario, drawing: RobotDrawing, f: int) -> Array:  # type: ignore[no-untyped-def]
    """(n + 2, 3) the base, every joint's origin and the flange at frame f, in the scene frame (for framing)."""
    from ..robots.model import RobotModel

    model = RobotModel(drawing.urdf_path)
    q = np.empty(drawing.dof)
    q[list(drawing.order)] = drawing.configuration(f)
    model.pin.forwardKinematics(model.model, model.data, q)
    points_w = np.array([model.data.oMi[i].translation for i in range(1, model.model.njoints)]).reshape(-1, 3)
    points_w = np.vstack([np.zeros((1, 3)), points_w, model.flange_pose(q)[None, :3, 3]])
    return transform_points(drawing.base_pose, points_w)


def robot_viewpoint(scenario, drawing: RobotDrawing, margin: float = 2.8,  # type: ignore[no-untyped-def]
                    lens: Lens | None = None, path: Array | None = None) -> tuple[Array, Array, Array]:
    """(position, look_at, up) of a 3D-view camera that shows a robot run upright, framed on what moves: the
    robot's vertical up, looking ``TASK_WEIGHT`` of the way from the middle of the robot (base, joints and
    flange at the start and at the end, the target and the camera at the start and at the goal) to the middle
    of the task (the flange's path, the target and the cameras at the start and the goal, the camera ``path``),
    from the side of the line from the base to the target and a little behind the base,
    ``VIEW_ELEVATION_DEG`` above the horizon, ``margin`` times the task's radius away (at least
    ``ROBOT_SHARE`` of the robot's; farther for a narrow ``lens``: ``poses.fit_distance``). Framed on the
    whole robot, the SCARA's four camera paths (0.17 to 0.42 m) were lost beside its 1.5 m arm.
    """
    up = drawing.up
    last = drawing.frames - 1
    points_o = scenario.target.build().points
    wMc_start, wMo_start = world_poses(scenario, scenario.cMo[None])
    wMc_goal, wMo_goal = world_poses(scenario, scenario.cdMo[None])
    points = np.vstack([joint_origins(scenario, drawing, 0), joint_origins(scenario, drawing, last),
                        transform_points(wMo_start[0], points_o), transform_points(wMo_goal[0], points_o),
                        wMc_start[:, :3, 3], wMc_goal[:, :3, 3]])
    points = points[np.all(np.isfinite(points), axis=1)]
    centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
    radius = float(np.linalg.norm(points - centre, axis=1).max())
    task = [drawing.flange[:, :3, 3], transform_points(wMo_start[0], points_o), transform_points(wMo_goal[0], points_o),
            wMc_start[:, :3, 3], wMc_goal[:, :3, 3]]
    if path is not None:
        task.append(np.asarray(path, dtype=float).reshape(-1, 3))
    task_points = np.vstack(task)
    task_points = task_points[np.all(np.isfinite(task_points), axis=1)]
    task_centre = 0.5 * (task_points.min(axis=0) + task_points.max(axis=0))
    task_radius = float(np.linalg.norm(task_points - task_centre, axis=1).max())
    # the horizontal line from the base to the target, and the side of it the view looks from
    reach = wMo_goal[0, :3, 3] - drawing.base_pose[:3, 3]
    horizontal = reach - (reach @ up) * up
    if np.linalg.norm(horizontal) < 1e-6:  # the target straight above or below the base: any side
        horizontal = drawing.base_pose[:3, 0] - (drawing.base_pose[:3, 0] @ up) * up
    horizontal /= np.linalg.norm(horizontal)
    side = np.cross(horizontal, up)
    elevation = math.radians(VIEW_ELEVATION_DEG)
    # from the side, a little behind the base (so the arm's links are seen across, and the target clear of them)
    direction = math.cos(elevation) * (side - BEHIND * horizontal) / math.hypot(1.0, BEHIND) + math.sin(elevation) * up
    # the view's centre most of the way towards the task: where the camera (or the target) moves
    look_at = (1.0 - TASK_WEIGHT) * centre + TASK_WEIGHT * task_centre
    reach_of_view = max(task_radius, ROBOT_SHARE * radius)
    return look_at + max(MIN_ROBOT_VIEW, fit_distance(reach_of_view, margin, lens)) * direction, look_at, up


def robot_floor(scenario, drawing: RobotDrawing) -> tuple[Array, float]:  # type: ignore[no-untyped-def]
    """(pose, size): the floor the robot stands on, a square in its base frame's z = 0 plane (pose 4 x 4 in
    the scene frame, its xy plane the floor), centred on the base, ``size`` metres wide: twice the farthest
    horizontal distance from the base to the robot's joints, its target and its camera, plus half a metre,
    rounded up to half a metre."""
    wMc_start, wMo_start = world_poses(scenario, scenario.cMo[None])
    points = np.vstack([joint_origins(scenario, drawing, 0), transform_points(wMo_start[0], scenario.target.build().points),
                        wMc_start[:, :3, 3]])
    base = drawing.base_pose
    local = (points - base[:3, 3]) @ base[:3, :3]  # in the base frame
    reach = float(np.linalg.norm(local[:, :2], axis=1).max())
    return base.copy(), math.ceil((2.0 * reach + 0.5) / 0.5) * 0.5


def command_units(command_name: str, joint_kinds: tuple[str, ...] | None, dof: int) -> tuple[str, ...]:
    """The unit of each command component: a twist's (m/s, rad/s), a joint's velocity (rad/s or m/s by
    joint kind) or torque (N m or N); "" when the command is not known here.

    >>> command_units("joint torques", ("revolute", "prismatic"), 2)
    ('N m', 'N')
    >>> command_units("camera twist", None, 6)
    ('m/s', 'm/s', 'm/s', 'rad/s', 'rad/s', 'rad/s')
    """
    if command_name.endswith("twist") and dof == 6:
        return TWIST_UNITS
    if joint_kinds is not None and len(joint_kinds) == dof:
        if command_name == "joint velocities":
            return tuple(VELOCITY_UNITS[k] for k in joint_kinds)
        if command_name == "joint torques":
            return tuple(EFFORT_UNITS[k] for k in joint_kinds)
    return ("",) * dof
