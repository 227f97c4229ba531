"""The platform kinds a scenario can name, and the wrappers that change what a platform moves.

The modes of a scenario that decide what the law moves (``camera.model = "stereo"``, ``[robot]``,
``camera.mount = "eye_to_hand"``, ``[target_motion]``) are read here (besides the scenario's reader and
the builder, ``sim/build.py``): the rest of vsdemo asks this registry, or reads the ``Result`` of a run
(``tests/test_modes_guard.py``).

- ``PLATFORM_KINDS``: the kinds, most specific first; ``platform_kind(scenario)`` is the first whose
  ``applies`` holds (the free camera always does). A kind builds its platform and answers what a view
  needs before any run: what the command moves (``moves``), the camera and the target in the scene
  (``world_poses_of``), the draggable start (``gizmo_pose``, ``start_from_gizmo``), the goal camera
  (``goal_camera_pose``), the robot to draw (``robot``) and the stereo rig (``rig``, ``rig_setup``).
- ``PLATFORM_WRAPPERS``: what wraps the kind's platform when it applies (a moving target).
  ``build_platform(scenario)`` is the kind's platform in every wrapper that applies, and
  ``moving(scenario)`` what then moves (the run's ``Result.moving``).

The scene is the frame the app draws in: the target's frame (at the goal, for a fixed camera: the
camera then stays where the goal camera is). A new kind is one entry in ``PLATFORM_KINDS``, selected
by a scenario key of ``scenario_keys.py`` (README, "Extending vsdemo").
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from ..geometry import inverse, pose
from .base import Array, Platform
from .end_effector import CameraOnEndEffector, TargetOnEndEffector
from .free_camera import FreeFlyingCamera
from .moving_target import MovingTarget


def _never(scenario: Any) -> None:
    """What a kind without a robot or a rig answers."""
    return None


@dataclass(frozen=True)
class PlatformKind:
    """One kind of platform (module docstring)."""

    #: its name, in words ("free camera", "arm", ...)
    name: str
    #: True when a scenario describes this kind
    applies: Callable[[Any], bool]
    #: the platform a scenario of this kind runs on
    build: Callable[[Any], Platform]
    #: what its command moves relative to the world: "camera", or "target" (the camera is fixed)
    moves: str = "camera"
    #: the scenario's ``[robot]`` table, to draw the robot (None: no robot)
    robot: Callable[[Any], Any] = _never
    #: the scenario's stereo setup (its nominal and true rigs; None: one camera)
    rig: Callable[[Any], Any] = _never

    def world_poses_of(self, scenario: Any, cMo: Array) -> tuple[Array, Array]:
        """(wMc, wMo), (K, 4, 4) each: the camera and the target in the scene for poses cMo (K, 4, 4).

        A moving camera: the scene is the target's frame, wMo = I and wMc = cMo^-1. A fixed camera: it
        stays where the goal camera is, wMc = cdMo^-1, and the target moves, wMo = wMc cMo (the scene's
        origin at the goal).
        """
        cMo = np.asarray(cMo, dtype=float)
        if self.moves == "camera":
            return np.linalg.inv(cMo), np.broadcast_to(np.eye(4), cMo.shape).copy()
        wMc = np.linalg.inv(scenario.cdMo)
        return np.broadcast_to(wMc, cMo.shape).copy(), wMc @ cMo

    def gizmo_pose(self, scenario: Any, cMo: Array) -> Array:
        """The pose of the app's draggable start for the start ``cMo``: what the command moves (the start
        camera, a rig's end-effector, or the target at its start)."""
        wMc, wMo = self.world_poses_of(scenario, np.asarray(cMo, dtype=float)[None])
        return (wMc if self.moves == "camera" else wMo)[0]

    def start_from_gizmo(self, scenario: Any, wMg: Array) -> Array:
        """The start cMo that a dragged gizmo pose wMg stands for (inverse of ``gizmo_pose``)."""
        wMg = np.asarray(wMg, dtype=float)
        return np.linalg.inv(wMg) if self.moves == "camera" else scenario.cdMo @ wMg

    def goal_camera_pose(self, scenario: Any) -> Array:
        """Where the goal camera is in the scene: cdMo^-1, or for a stereo rig its left camera (the
        end-effector at the goal times the nominal eMl)."""
        wMc = np.linalg.inv(scenario.cdMo)
        rig = self.rig(scenario)
        return wMc if rig is None else wMc @ rig.rig.eMl


def _arm(scenario: Any) -> Platform:
    """The robot of ``[robot]`` (``sim/build.py``'s ``build_robot``)."""
    from ..sim.build import build_robot  # the URDF's reading and its errors are the builder's

    return build_robot(scenario)


def _target_on_flange(scenario: Any) -> Platform:
    """The target on a free flange before a fixed camera, placed as the app draws it: the camera where the
    goal camera is, the target at the origin at the goal."""
    return TargetOnEndEffector(pose((0.0, 0.0, 0.0), np.radians(scenario.extrinsic_error_deg)),
                               wMc=inverse(scenario.cdMo))


#: the platform kinds, most specific first (``platform_kind`` takes the first that applies)
PLATFORM_KINDS: tuple[PlatformKind, ...] = (
    PlatformKind("stereo rig", lambda s: s.stereo is not None,
                 lambda s: CameraOnEndEffector(s.stereo.rig.eMrig), rig=lambda s: s.stereo),
    PlatformKind("arm, eye-to-hand", lambda s: s.robot is not None and s.camera_mount == "eye_to_hand", _arm,
                 moves="target", robot=lambda s: s.robot),
    PlatformKind("arm", lambda s: s.robot is not None, _arm, robot=lambda s: s.robot),
    PlatformKind("target on a free flange", lambda s: s.camera_mount == "eye_to_hand", _target_on_flange,
                 moves="target"),
    PlatformKind("free camera", lambda s: True, lambda s: FreeFlyingCamera()),
)


def rig_setup(scenario: Any) -> Any:
    """The stereo setup of ``scenario`` (its nominal and true rigs, its secondary task), or None for one
    camera: its platform kind's ``rig``."""
    return platform_kind(scenario).rig(scenario)


def platform_kind(scenario: Any) -> PlatformKind:
    """The kind of platform ``scenario`` runs on (the first of ``PLATFORM_KINDS`` that applies).

    >>> from vsdemo.lessons import load_lesson
    >>> platform_kind(load_lesson("eye-to-hand")).name, platform_kind(load_lesson("ibvs-four-points")).name
    ('target on a free flange', 'free camera')
    """
    return next(kind for kind in PLATFORM_KINDS if kind.applies(scenario))


@dataclass(frozen=True)
class PlatformWrapper:
    """What wraps a platform when a scenario asks for it."""

    name: str
    applies: Callable[[Any], bool]
    #: (scenario, platform) -> the wrapped platform
    wrap: Callable[[Any, Platform], Platform]
    #: what the wrapper moves besides the platform ("target": a moving target)
    moves: str


def _moving_target(scenario: Any, platform: Platform) -> Platform:
    """``[target_motion]``: the target moves from where the robot's base puts it (robot.wMo), else from the
    world's origin."""
    robot = scenario.robot
    return MovingTarget(platform, scenario.target_motion, robot.wMo if robot is not None else None)


#: the wrappers, applied in this order around the kind's platform
PLATFORM_WRAPPERS: tuple[PlatformWrapper, ...] = (
    PlatformWrapper("moving target", lambda s: s.target_motion is not None, _moving_target, moves="target"),
)


def build_platform(scenario: Any) -> Platform:
    """The platform of ``scenario``: its kind's, in every wrapper that applies."""
    platform = platform_kind(scenario).build(scenario)
    for wrapper in PLATFORM_WRAPPERS:
        if wrapper.applies(scenario):
            platform = wrapper.wrap(scenario, platform)
    return platform


def moving(scenario: Any) -> str:
    """What a run of ``scenario`` moves relative to the world (its ``Result.moving``): "camera", "target"
    (a fixed camera), or "camera and target" (a camera servoing on a moving target)."""
    parts = [platform_kind(scenario).moves]
    parts += [w.moves for w in PLATFORM_WRAPPERS if w.applies(scenario) and w.moves not in parts]
    return " and ".join(parts)
