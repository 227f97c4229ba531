"""Scenario files: TOML -> validated, frozen dataclasses.

Every key of a scenario is read here and nowhere else, as its entry in the
table of keys says (``vsdemo/scenario_keys.py``: type, default, range or
choices, unit; README's reference is made from it); the checks across keys (a
pose in front of the camera, distinct points) are the code below. A wrong key,
type or value raises ``ScenarioError``
whose message is one line naming the file, the key, the value and what is
allowed, e.g.::

    lessons/mine.toml: control.gain = -1: must be > 0 (1/s)

Nothing is clamped or ignored silently: an unknown key is an error (with a
"did you mean" when a known key is close).
"""

from __future__ import annotations

import difflib
import math
import re
import sys
import tomllib
from dataclasses import dataclass, field, fields, replace
from functools import cached_property
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from .camera import PinholeCamera, transform_points
from .control.laws import DEPTHS, INTERACTIONS
from .features.homography_hybrid import HYBRID_ROTATIONS
from .features.registry import FEATURE_TYPES, default_for, feature_type
from .geometry import pose_from_vector, pose_to_vector
from .limits import (MAX_MEASURED_IMAGE_PIXELS, MAX_MEASURED_PIXEL_ITERATIONS, MAX_NESTING, MAX_TARGET_POINTS,
                     MIN_DEPTH)
from . import stereo, targets
from .targets import Target

# the choices of the keys, from the table of keys; imported from here by the modules that read them
from .scenario_keys import (BROYDEN_STARTS, CAMERA_MODELS, CAMERA_MOUNTS, DAMPINGS, HELIX_MODIFICATIONS, LAWS,
                            LEARNED_MATRICES, LESSON_CONTROL_KEYS, LESSON_DRAWINGS, LESSON_STUDIES, LESSON_VIEWS,
                            MAX_GAIN, MAX_TORQUE_GAIN, MEASURED_POSES, MEASUREMENT_SOURCES, PBVS_ROTATIONS, PBVS_TRANSLATIONS,
                            PLANNINGS, POSE_METHODS, ROBOT_CONTROLS, SECONDARY_KINDS, STEREO_FEATURES,
                            STEREO_INVERSES, STEREO_LAWS, STOP_REASONS, TARGET_KINDS, TARGET_MOTIONS,
                            TASK_SECONDARY_KINDS, TORQUE_UPDATES, TRACKINGS, Key, hybrid_scheme, keys, read_by, spec)

_POINT_TARGETS = ("square", "points", "polygon")
# The single-camera feature types are the registry's (vsdemo/features/registry.py); validation asks it when
# a scenario loads, so that a type registered at run time is accepted too. The tables below are its view
# when this module was imported, kept for the readers that import them.
#: the IBVS feature types and the target kinds each one can be computed from
FEATURE_TARGETS = {name: entry.targets for name, entry in FEATURE_TYPES.items()}
IBVS_FEATURES = tuple(FEATURE_TARGETS)
#: the default feature type of each target kind
DEFAULT_FEATURES = {**{kind: default_for(kind) for kind in TARGET_KINDS if default_for(kind) is not None},
                    "point": STEREO_FEATURES[0]}
#: feature types measured from the target's image points (pixel noise and calibration error act on them)
IMAGE_MEASURED = tuple(name for name, entry in FEATURE_TYPES.items() if entry.measured_in_image)
#: feature types that can be measured on the rendered image (from the dots at the target points)
IMAGE_FEATURES = tuple(name for name, entry in FEATURE_TYPES.items() if entry.on_rendered_image)


class ScenarioError(ValueError):
    """Invalid scenario input: ``str(error)`` is the one-line message for the user."""

    def __init__(self, source: str, key: str, message: str):
        self.source, self.key, self.message = source, key, message
        super().__init__(one_line(f"{source}: {key}: {message}" if key else f"{source}: {message}"))


def one_line(text: str) -> str:
    r"""``text`` with its line breaks and other control characters written as escapes, so that a message that
    quotes a user's value stays one line (a key or a value may hold any character).

    >>> one_line('control.law = "ibvs\npbvs": allowed: "ibvs"')
    'control.law = "ibvs\\npbvs": allowed: "ibvs"'
    """
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else c.encode("unicode_escape").decode("ascii") for c in text)


#: the largest magnitude a number of a scenario may have: far beyond any length (m), angle (deg), gain or
#: count a lesson uses, and small enough that the geometry computed from it stays finite
MAX_MAGNITUDE = 1e12


def _check_magnitudes(value: Any, source: str, where: str = "") -> None:
    """Refuse a number too large for the geometry (``MAX_MAGNITUDE``; an integer beyond float range too), naming
    its dotted key: a rotation of 1e200 degrees, a point 1e154 m away would fail deep in the core."""
    if isinstance(value, Mapping):
        for key, item in value.items():
            _check_magnitudes(item, source, f"{where}.{key}" if where else str(key))
    elif isinstance(value, (list, tuple)):
        for item in value:
            _check_magnitudes(item, source, where)
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        try:  # NaN and infinities are left to each key's own check, which says what the key allows
            number = float(value)
            large = math.isfinite(number) and abs(number) > MAX_MAGNITUDE
        except OverflowError:  # an integer beyond float range
            large = True
        if large:
            shown = f"{value:.3g}" if isinstance(value, float) else (str(value) if len(str(value)) < 20 else
                                                                      f"an integer of {len(str(value))} digits")
            raise ScenarioError(source, where, f"{shown} is too large: every number of a scenario is within "
                                               f"±{MAX_MAGNITUDE:g} (lengths in m, angles in degrees)")


# --------------------------------------------------------------------------- configuration


Vector3 = tuple[float, float, float]


@dataclass(frozen=True)
class TargetConfig:
    kind: str = "square"
    #: the single point of kind "point" (m, object frame)
    position: Vector3 = (0.0, 0.0, 0.0)
    size: float = 0.2
    points: tuple[Vector3, ...] | None = None
    radius: float | None = None
    center: Vector3 = (0.0, 0.0, 0.0)
    normal: Vector3 = (0.0, 0.0, 1.0)
    direction: Vector3 = (0.0, 1.0, 0.0)
    length: float = 0.5
    lines: tuple[tuple[float, ...], ...] | None = None

    def build(self) -> Target:
        if self.kind == "square":
            return targets.square(self.size)
        if self.kind == "points":
            return targets.point_cloud(self.points)
        if self.kind == "polygon":
            return targets.polygon(self.points)
        if self.kind == "point":
            return targets.Target(kind="point", points=np.array([self.position], dtype=float))
        if self.kind == "circle":
            return targets.circle(self.radius, self.center, self.normal)
        if self.kind == "sphere":
            return targets.sphere(self.radius, self.center)
        if self.kind == "cylinder":
            return targets.cylinder(self.radius, self.center, self.direction, self.length)
        return targets.line_set(self.lines)


@dataclass(frozen=True)
class AdaptiveGainConfig:
    at_zero: float = 4.0
    at_infinity: float = 0.4
    slope_at_zero: float = 30.0


@dataclass(frozen=True)
class ControlConfig:
    law: str = "ibvs"
    interaction: str = "current"
    depth: str = "true"
    depth_value: float = 1.0
    #: depth = "estimated": the fraction of the residual the adaptive estimate corrects per period
    depth_adaptation: float = 0.2
    gain: float = 0.5
    #: the diagonal of a gain matrix K (``gain = [k1, k2, ...]``, one per row of the task), else None
    gain_matrix: tuple[float, ...] | None = None
    #: the torque-level law's K_D (its diagonal), and where it damps
    derivative_gain: tuple[float, ...] | None = None
    damping: str = "task"
    #: the estimate of a moving target's de/dt the law subtracts, and its settings
    tracking: str = "none"
    integral_gain: float = 0.0025
    kalman_process_noise: float = 1e-3
    kalman_measurement_noise: float | None = None
    adaptive_gain: AdaptiveGainConfig | None = None
    continuous: bool = False
    mu: float = 4.0
    dt: float = 0.04
    max_iterations: int = 2000
    tolerance: float = 1e-4
    pbvs_translation: str = "cdtc"
    pbvs_rotation: str = "cdRc"
    max_linear_speed: float | None = None
    max_angular_speed_deg: float | None = None
    stop_out_of_view: bool = False
    max_condition: float = 1e8
    learned_samples: int = 30
    learned_step: float = 0.01
    learned_matrix: str = "pseudo_inverse"
    learned_seed: int = 0
    broyden_alpha: float = 0.1
    broyden_start: str = "desired"
    #: stereo laws: "design_rank" inverts L at the rank it has by construction, "plain" is the Moore-Penrose L^+
    inverse: str = "design_rank"
    #: stereo law point_2d_z_direct: read eq. (18) exactly as printed (vsdemo/stereo.py); the notes' hybrid
    #: scheme: the printed third rows of J_p and J_o (vsdemo/features/homography_hybrid.py)
    as_printed: bool = False
    #: the notes' hybrid scheme (law "2.5d" with measurement.pose = "goal_homography"): its rotation error,
    #: its reference point (numbered from 1), and z_d-hat, the depth of that point at the goal (None: the true one)
    hybrid_rotation: str = "euler"
    hybrid_point: int = 1
    hybrid_desired_depth: float | None = None


@dataclass(frozen=True)
class NoiseConfig:
    pixel_sigma: float = 0.0
    seed: int = 0


@dataclass(frozen=True)
class CalibrationConfig:
    fx_scale: float = 1.0
    fy_scale: float = 1.0
    cx_offset: float = 0.0
    cy_offset: float = 0.0

    @property
    def is_exact(self) -> bool:
        return (self.fx_scale, self.fy_scale, self.cx_offset, self.cy_offset) == (1.0, 1.0, 0.0, 0.0)


@dataclass(frozen=True)
class MeasurementConfig:
    source: str = "projection"
    pose: str = "true"
    pose_method: str = "iterative"
    image_noise: float = 0.0
    blur_sigma: float = 0.0


@dataclass(frozen=True)
class SecondaryConfig:
    """[secondary]: the stereo study's secondary task, projected on the null space of the positioning task."""

    kind: str = "none"
    start_iteration: int = stereo.PAPER_POSITIONING_ITERATIONS
    amplitude: float = stereo.PAPER_AMPLITUDE
    omega_deg: float = math.degrees(stereo.PAPER_OMEGA)
    gain: float = stereo.PAPER_SECONDARY_GAIN
    #: kind "trajectory": the camera twist to follow, (vx, vy, vz) m/s and (wx, wy, wz) rad/s, camera frame
    velocity: tuple[float, ...] = (0.0,) * 6


@dataclass(frozen=True)
class StereoSetup:
    """camera.model = "stereo": the nominal rig the laws use, how the true rig differs, the secondary task."""

    rig: stereo.StereoRig
    error: stereo.CalibrationError
    secondary: SecondaryConfig = field(default_factory=SecondaryConfig)

    @cached_property
    def true_rig(self) -> stereo.StereoRig:
        """The rig that forms the images: the nominal one with the calibration error."""
        return self.error.apply(self.rig)

    @property
    def miscalibrated(self) -> bool:
        """Does the true rig differ from the nominal one (a desired pair it may not reach)?"""
        return self.error != stereo.CalibrationError()

    @property
    def has_secondary_task(self) -> bool:
        return self.secondary.kind == "circle"


@dataclass(frozen=True)
class LessonBasin:
    """[lesson.basin]: the convergence basin the app's Basin tab opens with (a sweep of start.cMo elements).

    ``axes``: one or two (key, from, to, count), ``key`` one of ``start.cMo[0]`` ... ``start.cMo[5]``
    (m, deg), ``from`` and ``to`` None for a range centred on the start; ``overrides``: ``--set``-style
    settings the sweep adds to the lesson's; ``open``: computed as soon as the lesson opens.
    """

    axes: tuple[tuple[str, float | None, float | None, int], ...]
    overrides: Mapping[str, Any] = field(default_factory=dict)
    open: bool = False


@dataclass(frozen=True)
class LessonConfig:
    summary: str = ""
    text: str = ""
    observe: tuple[str, ...] = ()
    #: two-view displays of the app (LESSON_VIEWS), drawn for the goal view and the current view
    show: tuple[str, ...] = ()
    #: what the lesson's text promises, checked by the test suite: stop_reason, iterations, local_minimum
    expect: Mapping[str, Any] = field(default_factory=dict)
    #: named variants of the lesson's run ([[lesson.variants]]): name -> (label, overrides), for Compare
    variants: Mapping[str, tuple[str, Mapping[str, Any]]] = field(default_factory=dict)
    #: the basin map the app's Basin tab opens with ([lesson.basin]), or None for the tab's defaults
    basin: LessonBasin | None = None
    #: the scenario keys the app offers in the lesson's "This lesson" folder ([lesson] controls), in order:
    #: keys of LESSON_CONTROL_KEYS, those of the Setup folder pointed to there
    controls: tuple[str, ...] = ()

    @property
    def own_variant(self) -> str | None:
        """The variant that changes nothing (scara-four-schemes' "D"), which the lesson's own run therefore is;
        None when every variant changes something."""
        return next((name for name, (_, changes) in self.variants.items() if not changes), None)


@dataclass(frozen=True)
class PlanningConfig:
    """[planning]: the helix paper's planned image path (vsdemo/control/helix.py)."""

    kind: str = "helix"
    #: t_f of the quintic time law, s
    duration: float = 10.0
    modification: str = "auto"
    #: the auxiliary view that picks the homography's decomposition: its offset from the start camera
    #: ([tx, ty, tz, tux, tuy, tuz], m and deg, in the start camera's frame)
    auxiliary: tuple[float, ...] = (0.05, 0.0, 0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True, eq=False)
class RobotConfig:
    """[robot]: the robot that carries the camera (eye-in-hand) or the target (eye-to-hand).

    Poses are 4 x 4 (from [tx, ty, tz, tux, tuy, tuz] in metres and degrees, or a 4 x 4 matrix in the file).
    """

    model: str
    #: the URDF file
    path: str
    control: str = "velocity"
    #: eye-in-hand: the camera on the flange, and the target in the robot's base frame
    eMc: np.ndarray = field(default_factory=lambda: np.eye(4))
    wMo: np.ndarray | None = None
    #: eye-to-hand: the fixed camera in the base frame, and the target on the flange
    wMc: np.ndarray | None = None
    eMo: np.ndarray = field(default_factory=lambda: np.eye(4))
    #: where inverse kinematics starts (rad and m), else the middle of the joint ranges
    q_seed: tuple[float, ...] | None = None
    #: the start and the goal as joint positions (rad and m) instead of start.cMo and goal.cdMo
    q_start: tuple[float, ...] | None = None
    q_goal: tuple[float, ...] | None = None
    #: the integration step of the dynamic model, s (control = "torque")
    integration_step: float = 1e-3
    #: when the torque law's joint terms (g(q), -D q_dot) are evaluated: "servo" (every integration step)
    #: or "sample" (the whole torque held for the period)
    torque_update: str = "servo"


@dataclass(frozen=True)
class Scenario:
    """A validated scenario. ``raw`` is the TOML table it came from (with overrides applied)."""

    title: str
    source: str
    camera: PinholeCamera
    target: TargetConfig
    start: tuple[float, ...]
    goal: tuple[float, ...]
    features: str  # the IBVS feature type; the law's own features for pbvs and 2.5d
    control: ControlConfig
    noise: NoiseConfig
    calibration: CalibrationConfig
    lesson: LessonConfig
    measurement: MeasurementConfig = field(default_factory=MeasurementConfig)
    #: "eye_in_hand" (the camera moves) or "eye_to_hand" (a fixed camera, the target on the end-effector)
    camera_mount: str = "eye_in_hand"
    #: eye-to-hand: the error (theta-u, deg) of the camera orientation the controller believes in
    extrinsic_error_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    #: camera.model = "stereo": the rig, its calibration error and the secondary task (else None);
    #: ``camera`` is then the nominal left camera, ``cMo`` the object in the end-effector frame
    stereo: StereoSetup | None = None
    #: the robot that moves the camera or the target ([robot]), else None (a free-flying platform)
    robot: RobotConfig | None = None
    #: the target points (0-based) a "points" task uses (``features.points``), else None (all)
    task_points: tuple[int, ...] | None = None
    #: a single camera's secondary task ([secondary] kind "trajectory" or "joint_limits"), else None
    secondary: SecondaryConfig | None = None
    #: how the target moves ([target_motion]), else None (a fixed target)
    target_motion: Any = None
    #: a planned reference s*(t) ([planning]), else None (s* constant)
    planning: PlanningConfig | None = None
    #: settings that the chosen law does not use, in words (printed by `vsdemo run`, shown by the app)
    notes: tuple[str, ...] = ()
    raw: Mapping[str, Any] = field(repr=False, default_factory=dict)

    @property
    def cMo(self) -> np.ndarray:
        """The start pose (object in the camera frame), 4x4."""
        return pose_from_vector(self.start)

    @property
    def cdMo(self) -> np.ndarray:
        """The goal pose (object in the desired camera frame), 4x4."""
        return pose_from_vector(self.goal)

    @property
    def believed_camera(self) -> PinholeCamera:
        """The camera model the controller uses (the true one unless [calibration] says otherwise)."""
        c = self.calibration
        return self.camera.with_error(c.fx_scale, c.fy_scale, c.cx_offset, c.cy_offset)

    def with_overrides(self, overrides: Mapping[str, Any]) -> "Scenario":
        """A new scenario with ``{"section.key": value}`` changes, validated again."""
        return load_scenario(self.raw, source=self.source, overrides=overrides)

    def variant(self, name: str) -> "Scenario":
        """The lesson's variant ``name`` ([[lesson.variants]]): this scenario with its changes."""
        if name not in self.lesson.variants:
            allowed = ", ".join(f'"{n}"' for n in self.lesson.variants) or "none"
            raise ScenarioError(self.source, "lesson.variants", f'has no variant "{name}"; variants: {allowed}')
        return self.with_overrides(self.lesson.variants[name][1])


# --------------------------------------------------------------------------- reading


def _finite(v: Any) -> bool:
    """A finite int or float (not a bool); a 400-digit integer is not finite as a float."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return False
    try:
        return math.isfinite(float(v))
    except OverflowError:
        return False


def _show(value: Any) -> str:
    """A value as it would be written in TOML, for messages."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, dict):
        return "{...}"
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10 ** 15:
        return f"{str(value)[:12]}... ({len(str(abs(value)))} digits)"
    if isinstance(value, float) and math.isfinite(value) and value == int(value) and abs(value) < 1e15:
        return repr(value)
    text = "[" + ", ".join(_show(v) for v in value) + "]" if isinstance(value, list) else repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


#: ``_Table.get`` without a default: the entry's
_TABLE_DEFAULT = object()


class _Table:
    """One TOML table being read: typed getters that raise ScenarioError, and a check for unknown keys."""

    def __init__(self, data: Any, name: str, source: str, family: list["_Table"] | None = None):
        self.source, self.name = source, name
        if not isinstance(data, dict):
            raise ScenarioError(source, name, f"must be a table ([{name}]), got {_show(data)}")
        self.data = data
        self.read: set[str] = set()
        #: every table of the same file read so far, this one included: an unknown key is looked up in the
        #: others too ("gain" -> "did you mean 'control.gain'?")
        self.family = family if family is not None else []
        self.family.append(self)

    def key(self, key: str) -> str:
        return f"{self.name}.{key}" if self.name else key

    def fail(self, key: str, message: str) -> ScenarioError:
        shown = f" = {_show(self.data[key])}" if key in self.data else ""
        return ScenarioError(self.source, self.key(key) + shown, message)

    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str, default: Any) -> Any:
        self.read.add(key)
        return self.data.get(key, default)

    def spec(self, key: str, stereo: bool = False) -> Key:
        """The entry of ``key`` in the table of scenario keys (``vsdemo/scenario_keys.py``); a variant's keys
        are those of ``lesson.variants``."""
        return spec(re.sub(r"\[\d+\]", "", self.key(key)), stereo)

    def get(self, key: str, default: Any = _TABLE_DEFAULT, stereo: bool = False) -> Any:
        """``key`` read as its entry says (its type, range or choices, unit and default; a stereo rig's entry
        with ``stereo``); ``default`` replaces the entry's where it is computed (the image centre)."""
        entry = self.spec(key, stereo)
        default = entry.default if default is _TABLE_DEFAULT else default
        if entry.type == "number":
            return self.number(key, default, check=entry.accepts if entry.bounded else None, allowed=entry.allowed,
                               unit=entry.unit)
        if entry.type == "integer":
            return self.integer(key, default, low=int(entry.low), high=int(entry.high))
        if entry.type == "choice":
            return self.choice(key, default, entry.choices)
        if entry.type == "boolean":
            return self.boolean(key, default)
        if entry.type == "string":
            return self.text(key, default)
        if entry.type == "vector":
            return self.vector(key, default, entry.length, entry.what)
        raise TypeError(f"{entry.key}: a {entry.type} is read by code of its own")

    def number(self, key: str, default: float | None, *, check: Callable[[float], bool] | None = None,
               allowed: str = "a number", unit: str = "") -> float | None:
        value = self.raw(key, default)
        if value is None:
            return None
        unit = f" ({unit})" if unit else ""
        if not _finite(value):
            raise self.fail(key, f"must be a finite number{' ' + allowed if check else ''}{unit}")
        if check is not None and not check(float(value)):
            raise self.fail(key, f"must be {allowed}{unit}")
        return float(value)

    def integer(self, key: str, default: int, *, low: int, high: int) -> int:
        value = self.raw(key, default)
        if isinstance(value, float) and value.is_integer() and low <= value <= high:
            value = int(value)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(key, f"must be an integer from {low} to {high}")
        if not low <= value <= high:
            raise self.fail(key, f"must be an integer from {low} to {high}")
        return int(value)

    def boolean(self, key: str, default: bool) -> bool:
        value = self.raw(key, default)
        if not isinstance(value, bool):
            raise self.fail(key, "must be true or false")
        return value

    def text(self, key: str, default: str) -> str:
        value = self.raw(key, default)
        if not isinstance(value, str):
            quoted = (f" in quotes (TOML reads a bare {_show(value)} as a "
                      f"{'boolean' if isinstance(value, bool) else 'number'}: --set '{self.key(key)}=\"{_show(value)}\"')"
                      if isinstance(value, (bool, int, float)) else "")
            raise self.fail(key, f"must be a string{quoted}")
        return value

    def choice(self, key: str, default: str, choices: tuple[str, ...]) -> str:
        value = self.raw(key, default)
        if value not in choices:
            raise self.fail(key, "allowed: " + ", ".join(f'"{c}"' for c in choices))
        return value

    def vector(self, key: str, default: Any, length: int, what: str) -> tuple[float, ...]:
        value = self.raw(key, default)
        if value is None:
            raise ScenarioError(self.source, self.key(key), f"is required: {what}")
        ok = isinstance(value, list) and len(value) == length and all(
            _finite(v) for v in value)
        if not ok:
            raise self.fail(key, f"must be a list of {length} finite numbers: {what}")
        return tuple(float(v) for v in value)

    def strings(self, key: str) -> tuple[str, ...]:
        value = self.raw(key, [])
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise self.fail(key, "must be a list of strings")
        return tuple(value)

    def table(self, key: str) -> "_Table | None":
        self.read.add(key)
        if key not in self.data:
            return None
        return _Table(self.data[key], self.key(key), self.source, self.family)

    def section(self, key: str) -> "_Table":
        """The table ``key``, empty when the file has none (its defaults are then read from it)."""
        return self.table(key) or _Table({}, self.key(key), self.source, self.family)

    def finish(self) -> None:
        """Reject keys that nothing read, suggesting the closest known key, of this table or another."""
        for key in self.data:
            if key not in self.read:
                allowed = ", ".join(sorted(self.read)) or "none"
                raise ScenarioError(self.source, self.key(key), f"unknown key{self._suggestion(key)}; "
                                                               f"allowed here: {allowed}")

    def _suggestion(self, key: str) -> str:
        """ " (did you mean 'control.gain'?)": the same key in another table first (a key put in the wrong
        section), then the closest key of this table, then the closest of the others."""
        elsewhere = {other.key(k): k for other in self.family if other is not self for k in other.read
                     if not isinstance(other.data.get(k), dict)}
        same = sorted(dotted for dotted, k in elsewhere.items() if k == key)
        close_here = difflib.get_close_matches(key, sorted(self.read), n=1)
        close_elsewhere = [dotted for k in difflib.get_close_matches(key, sorted(set(elsewhere.values())), n=1)
                           for dotted in sorted(elsewhere) if elsewhere[dotted] == k]
        best = same or close_here or close_elsewhere
        return f" (did you mean {' or '.join(repr(b) for b in best[:2])}?)" if best else ""


def _camera(t: _Table) -> tuple[PinholeCamera, str, tuple[float, ...], stereo.StereoRig | None]:
    """[camera]: the camera (the nominal left one of a stereo rig), its mount, its extrinsic error, the rig."""
    mount = t.get("mount")
    extrinsic_error = t.get("extrinsic_error_deg")
    if mount != "eye_to_hand" and t.has("extrinsic_error_deg"):
        raise t.fail("extrinsic_error_deg", 'applies to mount = "eye_to_hand" only')
    width, height, model = t.get("width"), t.get("height"), t.get("model")
    if model == "unified":
        if not t.has("xi"):
            raise ScenarioError(t.source, t.key("xi"), 'is required with model = "unified": the mirror parameter, '
                                                      "> 0 and <= 1 (1: parabolic mirror)")
        xi = t.get("xi")
    else:
        if t.has("xi"):
            raise t.fail("xi", 'applies to model = "unified" only')
        xi = 0.0
    camera = PinholeCamera(
        width=width, height=height,
        fx=t.get("fx"), fy=t.get("fy"), cx=t.get("cx", 0.5 * width), cy=t.get("cy", 0.5 * height),
        xi=xi,
    )
    rig = None
    if model == "stereo":
        if mount == "eye_to_hand":
            raise t.fail("mount", 'the stereo rig is carried by the end-effector: "eye_in_hand" only')
        rig = _stereo_rig(t, camera)
        camera = rig.left
    else:
        for key in ("baseline", "eMrig", "left", "right"):
            if t.has(key):
                raise t.fail(key, 'applies to model = "stereo" only')
    t.finish()
    return camera, mount, extrinsic_error, rig


def _stereo_rig(t: _Table, shared: PinholeCamera) -> stereo.StereoRig:
    """The nominal rig: the shared intrinsics, [camera.left] / [camera.right] overrides, baseline, eMrig."""
    if not t.has("baseline"):
        raise ScenarioError(t.source, t.key("baseline"), 'is required with model = "stereo": the distance between '
                                                        "the optical centres, m (the stereo study: 0.118)")
    baseline, eMrig = t.get("baseline"), t.get("eMrig")
    cameras = []
    for side in ("left", "right"):
        table = t.table(side)
        if table is None:
            cameras.append(shared)
            continue
        cameras.append(PinholeCamera(
            width=shared.width, height=shared.height,
            fx=table.get("fx", shared.fx), fy=table.get("fy", shared.fy), cx=table.get("cx", shared.cx),
            cy=table.get("cy", shared.cy)))
        table.finish()
    return stereo.StereoRig(left=cameras[0], right=cameras[1], baseline=baseline, eMrig=pose_from_vector(eMrig))


def _stereo_error(t: _Table, rig: stereo.StereoRig) -> stereo.CalibrationError:
    """[calibration] of a stereo rig: how the true rig differs from the nominal one of [camera]."""
    for key in ("fx_scale", "fy_scale", "cx_offset", "cy_offset"):
        if t.has(key):
            raise t.fail(key, 'is for a single camera; a stereo rig takes left_focal_scale, right_focal_scale, '
                              "left_principal_offset, right_principal_offset, left_misalignment_deg, "
                              "right_misalignment_deg, baseline_error")

    def scales(key: str) -> tuple[float, float]:
        value = t.get(key)
        if not all(0.1 <= v <= 10 for v in value):
            raise t.fail(key, "each scale must be from 0.1 to 10")
        return value  # type: ignore[return-value]

    def offsets(key: str) -> tuple[float, float]:
        value = t.get(key)
        if abs(value[0]) > rig.left.width or abs(value[1]) > rig.left.height:
            raise t.fail(key, f"must stay within the image size: |du0| <= {rig.left.width}, |dv0| <= "
                              f"{rig.left.height} pixels")
        return value  # type: ignore[return-value]

    baseline_error = t.get("baseline_error")
    if rig.baseline + baseline_error <= 0:
        raise t.fail("baseline_error", f"must be > -{rig.baseline:g} (the true baseline must stay positive)")
    error = stereo.CalibrationError(
        left_misalignment=stereo.degrees(t.get("left_misalignment_deg")),
        right_misalignment=stereo.degrees(t.get("right_misalignment_deg")),
        left_focal_scale=scales("left_focal_scale"), right_focal_scale=scales("right_focal_scale"),
        left_principal_offset=offsets("left_principal_offset"), right_principal_offset=offsets("right_principal_offset"),
        baseline_error=baseline_error,
    )
    t.finish()
    return error


def scaled_stereo_error(table: Mapping[str, Any], factor: float) -> dict[str, Any]:
    """A stereo [calibration] table with every error multiplied by ``factor`` (0: a perfect rig):
    misalignments, principal-point offsets and the baseline error scale, focal scales move
    from 1 proportionally. The result is validated like any table when the scenario loads.

    >>> scaled_stereo_error({"left_focal_scale": [1.03, 0.97], "baseline_error": 0.003}, 2.0)
    {'left_focal_scale': [1.06, 0.94], 'baseline_error': 0.006}
    """
    out: dict[str, Any] = {}
    for key, value in table.items():
        if key.endswith("_focal_scale") and isinstance(value, list):
            out[key] = [round(1.0 + (v - 1.0) * factor, 12) if isinstance(v, (int, float)) else v for v in value]
        elif isinstance(value, list):
            out[key] = [v * factor if isinstance(v, (int, float)) else v for v in value]
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            out[key] = round(value * factor, 15)
        else:
            out[key] = value
    return out


def _secondary(t: _Table, control: ControlConfig) -> SecondaryConfig:
    """[secondary]: the circular motion of the stereo study, from ``start_iteration`` to the end of the run."""
    kind = t.get("kind", stereo=True)
    start = t.get("start_iteration", stereo=True)
    if kind == "circle" and start >= control.max_iterations:
        raise t.fail("start_iteration", f"must be below control.max_iterations = {control.max_iterations} "
                                        "(the run lasts max_iterations steps)")
    config = SecondaryConfig(
        kind=kind, start_iteration=start,
        amplitude=t.get("amplitude"), omega_deg=t.get("omega_deg"), gain=t.get("gain", stereo=True),
    )
    t.finish()
    return config


def _task_secondary(t: _Table, control: ControlConfig, robot: "RobotConfig | None") -> SecondaryConfig:
    """[secondary] of a single camera: trajectory following (a constant camera twist projected on the null
    space of the task) or joint-limit avoidance (a robot's), from ``start_iteration`` on."""
    if t.data.get("kind") in SECONDARY_KINDS:
        raise t.fail("kind", 'is the stereo study\'s secondary task, for camera.model = "stereo" only; a single '
                             'camera takes "trajectory" or "joint_limits"')
    kind = t.get("kind")
    if kind == "joint_limits" and robot is None:
        raise t.fail("kind", 'needs a [robot]: the joint limits are those of its URDF')
    start = t.get("start_iteration")
    if start >= control.max_iterations:
        raise t.fail("start_iteration", f"must be below control.max_iterations = {control.max_iterations}")
    velocity = (0.0,) * 6
    if kind == "trajectory":
        raw = t.get("velocity")
        velocity = raw[:3] + tuple(math.radians(w) for w in raw[3:])
        if not any(velocity):
            raise t.fail("velocity", "is zero: there is no motion to follow")
    elif t.has("velocity"):
        raise t.fail("velocity", 'applies to kind = "trajectory"')
    config = SecondaryConfig(kind=kind, start_iteration=start, gain=t.get("gain"), velocity=velocity)
    t.finish()
    return config


def _check_stereo_in_front(source: str, key: str, vector: tuple[float, ...], target: Target,
                           rig: stereo.StereoRig) -> None:
    """The point must lie in front of both cameras of the rig."""
    P_e = transform_points(pose_from_vector(vector), target.points)[0]
    for side, P in zip(("left", "right"), rig.points_in_cameras(P_e)):
        if P[2] <= MIN_DEPTH:
            raise ScenarioError(source, key, f"puts the point behind the {side} camera (depth {P[2]:.3g} m; it must be "
                                             f"> {MIN_DEPTH:g} m)")


def _point_list(t: _Table, key: str, width: int, what: str) -> list[list[float]]:
    if not t.has(key):
        raise ScenarioError(t.source, t.key(key), f"is required with kind = \"{t.data.get('kind')}\": {what}")
    value = t.raw(key, None)
    ok = isinstance(value, list) and all(
        isinstance(p, list) and len(p) == width and all(
            isinstance(c, (int, float)) and not isinstance(c, bool) and math.isfinite(c) for c in p)
        for p in value)
    if not ok:
        raise t.fail(key, f"must be a list of {what} with finite numbers")
    return value


def _distinct(t: _Table, key: str, pts: np.ndarray) -> None:
    """No two points within 1e-9 m of each other (a k-d tree: a target of 20,000 points checks in ms)."""
    from scipy.spatial import cKDTree

    pairs = cKDTree(pts).query_pairs(1e-9, output_type="ndarray")
    if len(pairs):
        i, j = sorted(int(v) for v in pairs[np.lexsort(pairs.T[::-1])][0])
        raise t.fail(key, f"points {i + 1} and {j + 1} coincide; all points must be distinct")


def _at_most(t: _Table, key: str, count: int, what: str) -> None:
    """A target of at most MAX_TARGET_POINTS points (or lines): the work of every iteration grows with them."""
    if count > MAX_TARGET_POINTS:
        raise ScenarioError(t.source, t.key(key), f"has {count} {what}; at most {MAX_TARGET_POINTS} are allowed "
                                                  f"(vsdemo.limits.MAX_TARGET_POINTS): use fewer {what}")


def _nonzero(t: _Table, key: str, default: Vector3 | None = None) -> Vector3:
    """A non-zero [x, y, z] (its entry's default unless ``default``)."""
    v = t.get(key) if default is None else t.get(key, list(default))
    if np.linalg.norm(v) < 1e-12:
        raise t.fail(key, "must be a non-zero vector")
    return v


def _target(t: _Table) -> TargetConfig:
    kind = t.get("kind")
    if kind == "point":
        position = t.get("position")
        t.finish()
        return TargetConfig(kind=kind, position=position)
    if kind == "square":
        size = t.get("size")
        t.finish()
        return TargetConfig(kind=kind, size=size)
    if kind in ("points", "polygon"):
        value = _point_list(t, "points", 3, "[x, y, z] points in metres")
        if len(value) < 3:
            raise t.fail("points", f"has {len(value)} point(s); at least 3 are needed")
        _at_most(t, "points", len(value), "points")
        pts = np.array(value, dtype=float)
        _distinct(t, "points", pts)
        if kind == "polygon":
            normal = targets.plane_normal(pts)
            off_plane = float(np.abs((pts - pts.mean(axis=0)) @ normal).max())
            if off_plane > 1e-6:
                raise t.fail("points", f"must be coplanar (a vertex is {off_plane * 1000:.3g} mm off their plane)")
            if targets.polygon(pts).points.shape[0] and _polygon_area(pts, normal) < 1e-9:
                raise t.fail("points", "enclose no area (the vertices are aligned)")
        t.finish()
        return TargetConfig(kind=kind, points=tuple(tuple(float(c) for c in p) for p in value))
    if kind == "lines":
        value = _point_list(t, "lines", 6, "[px, py, pz, dx, dy, dz] lines (point in m, direction)")
        if not value:
            raise t.fail("lines", "must hold at least one line")
        _at_most(t, "lines", len(value), "lines")
        for i, row in enumerate(value):
            if np.linalg.norm(row[3:]) < 1e-12:
                raise t.fail("lines", f"line {i + 1} has a zero direction")
        t.finish()
        return TargetConfig(kind=kind, lines=tuple(tuple(float(c) for c in row) for row in value))
    if not t.has("radius"):
        raise ScenarioError(t.source, t.key("radius"), f'is required with kind = "{kind}" (m)')
    radius = t.get("radius")
    if kind == "circle":
        config = TargetConfig(kind=kind, radius=radius, center=t.get("center"), normal=_nonzero(t, "normal"))
    elif kind == "sphere":
        config = TargetConfig(kind=kind, radius=radius, center=t.get("center"))
    else:
        for key in ("point", "direction"):
            if not t.has(key):
                raise ScenarioError(t.source, t.key(key), 'is required with kind = "cylinder": [x, y, z]')
        config = TargetConfig(kind=kind, radius=radius, center=t.get("point"), direction=_nonzero(t, "direction"),
                              length=t.get("length"))
    t.finish()
    return config


def _polygon_area(pts: np.ndarray, normal: np.ndarray) -> float:
    """Area of a planar polygon (shoelace formula on the vectors' cross products)."""
    total = np.zeros(3)
    for a, b in zip(pts, np.roll(pts, -1, axis=0)):
        total += np.cross(a, b)
    return 0.5 * abs(float(total @ normal))


def _gains(t: _Table, key: str, upper: float, unit: str) -> tuple[float | None, tuple[float, ...] | None]:
    """A gain as a number, or the diagonal of a gain matrix as a list: (number, None) or (1.0, diagonal)."""
    value = t.data.get(key)
    if not isinstance(value, list):
        return t.number(key, None, check=lambda v: 0 < v <= upper, allowed=f"> 0 and <= {upper:g}",
                        unit=unit), None
    t.read.add(key)
    ok = value and all(_finite(v)
                       and 0 < v <= upper for v in value)
    if not ok:
        raise t.fail(key, f"must be a number or a list of numbers (the diagonal of a gain matrix), each > 0 and "
                          f"<= {upper:g} ({unit})")
    return 1.0, tuple(float(v) for v in value)


def _pose_key(t: _Table, key: str, what: str) -> np.ndarray | None:
    """A pose key: [tx, ty, tz, tux, tuy, tuz] (metres, degrees) or a 4 x 4 matrix that must be rigid."""
    if not t.has(key):
        t.read.add(key)
        return None
    value = t.raw(key, None)
    if isinstance(value, list) and len(value) == 4 and all(isinstance(row, list) for row in value):
        ok = all(len(row) == 4 and all(_finite(v)
                                       for v in row) for row in value)
        if not ok:
            raise t.fail(key, f"must be a 4 x 4 matrix of finite numbers or [tx, ty, tz, tux, tuy, tuz]: {what}")
        T = np.array(value, dtype=float)
        R = T[:3, :3]
        if not (np.allclose(T[3], [0.0, 0.0, 0.0, 1.0]) and np.allclose(R.T @ R, np.eye(3), atol=1e-6)
                and np.linalg.det(R) > 0):
            raise t.fail(key, "is not a rigid transform: its 3 x 3 block must be a rotation (orthonormal, "
                              "determinant +1) and its last row [0, 0, 0, 1]")
        return T
    return pose_from_vector(t.vector(key, None, 6, f"[tx, ty, tz, tux, tuy, tuz] in metres and degrees: {what}"))


def _pose_or_joints(t: _Table, key: str, robot: RobotConfig | None, joints_key: str) -> tuple[float, ...]:
    """``start.cMo`` / ``goal.cdMo``, or the camera pose of the robot's ``q_start`` / ``q_goal``."""
    q = getattr(robot, joints_key) if robot is not None else None
    if q is not None:
        if t.has(key):
            raise t.fail(key, f"and robot.{joints_key} both give the {t.name}: keep one")
        value = tuple(float(v) for v in pose_to_vector(robot_camera_pose(robot, q)))
    else:
        entry = t.spec(key)
        value = t.vector(key, entry.default, entry.length,
                         entry.what + (f", or robot.{joints_key}" if robot is not None else ""))
    t.finish()
    return value


def robot_camera_pose(robot: RobotConfig, q: tuple[float, ...]) -> np.ndarray:
    """cMo for the robot's joint positions q (forward kinematics, ``robots/arm.py``)."""
    from .robots.arm import VelocityArm
    from .robots.model import RobotModel

    eye_to_hand = robot.wMc is not None
    mounted, fixed = (robot.eMo, robot.wMc) if eye_to_hand else (robot.eMc, robot.wMo)
    return VelocityArm(RobotModel(robot.path), mounted, fixed, eye_to_hand=eye_to_hand).camera_pose(np.array(q))


def _robot(t: _Table, mount: str) -> RobotConfig:
    """[robot]: the URDF model (loaded here, so a bad file is reported with the scenario), how it is driven,
    where the camera and the target are."""
    from .robots.model import RobotError, RobotModel, robot_names, robot_path

    name = t.raw("model", None)
    if not isinstance(name, str) or not name:
        names = ", ".join(f'"{n}"' for n in robot_names())
        raise ScenarioError(t.source, t.key("model"), f"is required: a robot of assets/robots ({names}) or the "
                                                       "path of a URDF file")
    path = robot_path(name)
    if not path.is_absolute() and not path.exists() and ("/" in name or name.endswith(".urdf")):
        path = Path(t.source).parent / path  # a path in a scenario file is relative to that file
    if not path.is_file() and "/" not in name and not name.endswith(".urdf"):
        names = ", ".join(f'"{n}"' for n in robot_names())
        raise t.fail("model", f"no such robot; allowed: {names}, or the path of a URDF file")
    if not path.is_file():
        names = ", ".join(f'"{n}"' for n in robot_names())
        where = (f"looked for {path}" if Path(name).is_absolute() else
                 f"looked for {name} in the working folder and in the scenario's folder ({path.parent})")
        raise t.fail("model", f"no such URDF file: {where}; or name a robot of vsdemo's own: {names}")
    try:
        model = RobotModel(path)
    except RobotError as error:
        raise t.fail("model", str(error)) from None
    control = t.get("control")
    if mount == "eye_in_hand":
        for key in ("wMc", "eMo"):
            if t.has(key):
                raise t.fail(key, 'applies to camera.mount = "eye_to_hand" (use eMc and wMo for a camera on the '
                                  "flange)")
        eMc = _pose_key(t, "eMc", "the camera in the flange frame")
        wMo = _pose_key(t, "wMo", "the target in the robot's base frame")
        if wMo is None:
            raise ScenarioError(t.source, t.key("wMo"), "is required: the target in the robot's base frame, "
                                                        "[tx, ty, tz, tux, tuy, tuz] in metres and degrees")
        wMc, eMo = None, np.eye(4)
    else:
        for key in ("wMo", "eMc"):
            if t.has(key):
                raise t.fail(key, 'applies to camera.mount = "eye_in_hand" (use wMc and eMo for a fixed camera '
                                  "and the target on the flange)")
        wMc = _pose_key(t, "wMc", "the fixed camera in the robot's base frame")
        if wMc is None:
            raise ScenarioError(t.source, t.key("wMc"), "is required with camera.mount = \"eye_to_hand\": the "
                                                        "camera in the robot's base frame")
        eMo = _pose_key(t, "eMo", "the target in the flange frame")
        eMc, wMo = None, None
    units = ", ".join("m" if kind == "prismatic" else "deg" for kind in model.joint_kinds)

    def joints(key: str, inside: bool) -> tuple[float, ...] | None:
        if not t.has(key):
            t.read.add(key)
            return None
        raw = t.vector(key, None, model.dof, f"one joint position per joint of the {model.name} ({units})")
        q = tuple(v if kind == "prismatic" else math.radians(v) for v, kind in zip(raw, model.joint_kinds))
        outside = model.outside_limits(np.array(q)) if inside else None
        if outside is not None:
            raise t.fail(key, f"is outside the joint limits of {model.path.name}: {outside}")
        return q

    q_seed, q_start, q_goal = joints("q_seed", False), joints("q_start", True), joints("q_goal", True)
    step, torque_update = t.get("integration_step"), t.get("torque_update")
    for key in ("integration_step", "torque_update"):
        if control != "torque" and t.has(key):
            raise t.fail(key, 'applies to control = "torque" (the dynamic model is integrated)')
    t.finish()
    return RobotConfig(model=name, path=str(path), control=control,
                       eMc=np.eye(4) if eMc is None else eMc, wMo=wMo, wMc=wMc,
                       eMo=np.eye(4) if eMo is None else eMo, q_seed=q_seed, q_start=q_start, q_goal=q_goal,
                       integration_step=step,
                       torque_update=torque_update)


def _planning(t: _Table, control: ControlConfig, features: str, target: TargetConfig) -> PlanningConfig:
    """[planning]: a planned reference for IBVS on the points of a planar target."""
    config = PlanningConfig(kind=t.get("kind"), duration=t.get("duration"), modification=t.get("modification"),
                            auxiliary=t.get("auxiliary"))
    if control.law != "ibvs" or features != "points":
        raise t.fail("kind", 'plans the image path of law "ibvs" with features.type = "points"')
    if target.kind not in ("square", "polygon"):
        raise t.fail("kind", f'needs a planar target (kind "square" or "polygon") for the homography; got '
                             f'"{target.kind}"')
    if not any(config.auxiliary[:3]):
        raise t.fail("auxiliary", "must translate: a view that differs by a rotation only cannot tell the "
                                  "decompositions apart")
    if config.duration > control.dt * control.max_iterations:
        raise t.fail("duration", f"is longer than the run (control.max_iterations x dt = "
                                 f"{control.dt * control.max_iterations:g} s)")
    t.finish()
    return config


def _tracking(t: _Table) -> str:
    """control.tracking, and the keys that only one tracking setting reads."""
    tracking = t.get("tracking")
    for key, needs in (("integral_gain", "pi"), ("kalman_process_noise", "kalman"),
                       ("kalman_measurement_noise", "kalman")):
        if t.has(key) and tracking != needs:
            raise t.fail(key, f'applies to tracking = "{needs}"; tracking is "{tracking}"')
    return tracking


def _target_motion(t: _Table) -> "TargetMotion":
    """[target_motion]: how the target moves in the world (vsdemo/robots/moving_target.py)."""
    from .robots.moving_target import TargetMotion

    kind = t.raw("kind", None)
    if kind not in TARGET_MOTIONS:
        raise t.fail("kind", "is required: " + ", ".join(f'"{k}"' for k in TARGET_MOTIONS)) if kind is None \
            else t.fail("kind", "allowed: " + ", ".join(f'"{k}"' for k in TARGET_MOTIONS))
    start_time = t.get("start_time")
    used = {"constant": ("velocity",), "sinusoid": ("axis", "amplitude", "period"),
            "circle": ("axis", "radius", "period")}[kind]
    for key in ("velocity", "axis", "amplitude", "radius", "period"):
        if t.has(key) and key not in used:
            raise t.fail(key, f'does not apply to kind = "{kind}" (it takes {", ".join(used)})')
    if kind == "constant":
        v = t.get("velocity")
        motion = TargetMotion(kind, twist=v[:3] + tuple(math.radians(w) for w in v[3:]), start_time=start_time)
    else:
        axis = _nonzero(t, "axis", (1.0, 0.0, 0.0) if kind == "sinusoid" else (0.0, 0.0, 1.0))
        period = t.get("period")
        if period is None:
            raise ScenarioError(t.source, t.key("period"), f'is required with kind = "{kind}": > 0 s')
        size_key = "amplitude" if kind == "sinusoid" else "radius"
        if not t.has(size_key):
            raise ScenarioError(t.source, t.key(size_key), f'is required with kind = "{kind}": > 0 m')
        size = t.get(size_key)
        motion = TargetMotion(kind, axis=axis, period=period, start_time=start_time,
                              **{size_key: size})
    t.finish()
    return motion


def _control(t: _Table, stereo_rig: bool = False, torque: bool = False) -> ControlConfig:
    c = ControlConfig()
    law = t.get("law", stereo=stereo_rig)
    if stereo_rig and t.has("gain") and t.data["gain"] == "adaptive":
        raise t.fail("gain", "the stereo laws take a constant gain: a number > 0 and <= 100 (1/s)")
    if stereo_rig and t.has("adaptive_gain"):
        raise t.fail("adaptive_gain", "the stereo laws take a constant gain (control.gain, 1/s): remove this table")
    if t.has("inverse") and not stereo_rig:
        raise t.fail("inverse", 'applies to camera.model = "stereo" only')
    # a single camera's as_printed is the notes' hybrid scheme's, said in the notes when the law does not use it
    if t.has("as_printed") and stereo_rig and law != "point_2d_z_direct":
        raise t.fail("as_printed", f'applies to law "point_2d_z_direct" only; law is "{law}"')
    interaction, depth, depth_value = t.get("interaction"), t.get("depth"), t.get("depth_value")
    adaptive_table = t.table("adaptive_gain")
    wants_adaptive = t.has("gain") and t.data["gain"] == "adaptive"
    if adaptive_table is not None and t.has("gain") and not wants_adaptive:
        raise t.fail("gain", 'a constant gain and a [control.adaptive_gain] table: remove one, '
                             'or set gain = "adaptive" to use the table')
    gain_matrix = None
    if adaptive_table is not None and torque:
        raise t.fail("adaptive_gain", 'the torque-level law takes K_P as a number or a list (its diagonal): remove '
                                      "this table")
    if wants_adaptive and torque:
        raise t.fail("gain", 'the torque-level law takes K_P as a number or a list (its diagonal), not "adaptive"')
    if wants_adaptive:
        t.read.add("gain")
        gain = c.gain
        adaptive_table = adaptive_table or _Table({}, t.key("adaptive_gain"), t.source)
    elif isinstance(t.data.get("gain"), list) and not stereo_rig:
        gain, gain_matrix = _gains(t, "gain", MAX_TORQUE_GAIN if torque else MAX_GAIN,
                                   "K_P" if torque else "1/s")
    elif torque:  # K_P of the PD law: the range of K_D
        gain = t.number("gain", c.gain, check=t.spec("derivative_gain").accepts,
                        allowed=f"> 0 and <= {MAX_TORQUE_GAIN:g}", unit="K_P")
    else:  # the single camera's words, which name the forms a stereo rig refuses above
        gain = t.get("gain")
    derivative_gain = None
    if torque:
        if not t.has("derivative_gain"):
            raise ScenarioError(t.source, t.key("derivative_gain"), "is required with robot.control = \"torque\": "
                                "K_D of the PD law, a number or a list (its diagonal)")
        number, diagonal = _gains(t, "derivative_gain", MAX_TORQUE_GAIN, "K_D")
        derivative_gain = diagonal if diagonal is not None else (float(number),)
    elif t.has("derivative_gain") or t.has("damping"):
        key = "derivative_gain" if t.has("derivative_gain") else "damping"
        raise t.fail(key, 'applies to robot.control = "torque" only (the PD law with gravity compensation)')
    adaptive = None
    if adaptive_table is not None:
        at_zero, at_infinity = adaptive_table.get("at_zero"), adaptive_table.get("at_infinity")
        slope = adaptive_table.get("slope_at_zero")
        if not at_zero > at_infinity:
            raise adaptive_table.fail("at_zero", f"must be greater than at_infinity = {at_infinity:g}")
        adaptive_table.finish()
        adaptive = AdaptiveGainConfig(at_zero, at_infinity, slope)
    values = {"law": law, "interaction": interaction, "depth": depth, "depth_value": depth_value, "gain": gain,
              "derivative_gain": derivative_gain, "adaptive_gain": adaptive}
    for name in dict.fromkeys(entry.name for entry in keys("control")):  # the others, in the table's order
        if name not in values:
            values[name] = _tracking(t) if name == "tracking" else t.get(name)
    config = ControlConfig(**values, gain_matrix=gain_matrix)
    t.finish()
    return config


def _lesson(t: _Table, target: TargetConfig, mount: str = "eye_in_hand",
            camera: PinholeCamera | None = None) -> LessonConfig:
    summary, text, observe = t.get("summary"), t.get("text"), t.strings("observe")
    shown = t.strings("show")
    for view in shown:
        if view not in LESSON_VIEWS + LESSON_DRAWINGS + LESSON_STUDIES:
            raise t.fail("show", f'"{view}" is not a view; allowed: '
                         + ", ".join(f'"{v}"' for v in LESSON_VIEWS + LESSON_DRAWINGS + LESSON_STUDIES))
    show = tuple(v for v in shown if v in LESSON_VIEWS)  # the two-view displays, checked below
    if show and target.kind not in _POINT_TARGETS:
        raise t.fail("show", f'two-view displays need a target of points (kind "square", "points" or "polygon"); '
                             f'got "{target.kind}"')
    if show and camera is not None and camera.model != "pinhole":
        raise t.fail("show", f'two-view displays are drawn for pinhole cameras; camera.model is "{camera.model}"')
    if show and mount == "eye_to_hand":
        raise t.fail("show", 'draws the goal and the current camera views of an eye-in-hand camera; camera.mount is '
                             '"eye_to_hand"')
    if "homography" in show and target.kind == "points":
        raise t.fail("show", '"homography" needs a planar target: kind "square" or "polygon"')
    expect: dict[str, Any] = {}
    e = t.table("expect")
    if e is not None:
        if e.has("stop_reason"):
            expect["stop_reason"] = e.get("stop_reason")
        if e.has("iterations"):
            expect["iterations"] = e.get("iterations")
        if e.has("local_minimum"):
            expect["local_minimum"] = e.get("local_minimum")
        e.finish()
    variants: dict[str, tuple[str, dict[str, Any]]] = {}
    raw_variants = t.raw("variants", [])
    if not isinstance(raw_variants, list) or not all(isinstance(v, dict) for v in raw_variants):
        raise t.fail("variants", "must be an array of tables ([[lesson.variants]] with name, label and set)")
    for i, raw in enumerate(raw_variants):
        v = _Table(raw, f"{t.key('variants')}[{i}]", t.source)
        name, label = v.get("name", ""), v.get("label", "")
        if not name or not label:
            raise ScenarioError(t.source, v.name, "needs a name and a label")
        if name in variants:
            raise v.fail("name", "is the name of another variant")
        changes = v.raw("set", {})
        if not isinstance(changes, dict) or not all(isinstance(key, str) and "." in key for key in changes):
            raise v.fail("set", 'must be a table of dotted keys, e.g. set = { "control.gain" = 1.0 }')
        removed = v.strings("unset")
        v.finish()
        variants[name] = (label, {**changes, **{key: None for key in removed}})
    b = t.table("basin")
    basin = _lesson_basin(b) if b is not None else None
    controls = _lesson_controls(t, mount)
    t.finish()
    return LessonConfig(summary=summary, text=text, observe=observe, show=shown, expect=expect,
                        variants=variants, basin=basin, controls=controls)


def _lesson_controls(t: _Table, mount: str) -> tuple[str, ...]:
    """[lesson] controls: distinct keys of LESSON_CONTROL_KEYS (an unknown one is named with its close
    matches); camera.extrinsic_error_deg only for an eye-to-hand camera, which alone takes it."""
    value = t.raw("controls", [])
    if not isinstance(value, list) or not all(isinstance(key, str) for key in value):
        raise t.fail("controls", 'must be a list of scenario keys, e.g. ["measurement.image_noise", "start.cMo"]')
    for i, key in enumerate(value):
        if key not in LESSON_CONTROL_KEYS:
            close = difflib.get_close_matches(key, LESSON_CONTROL_KEYS, n=3, cutoff=0.6)
            hint = ("did you mean " + " or ".join(f'"{c}"' for c in close) + "?") if close else \
                "allowed: " + ", ".join(f'"{k}"' for k in LESSON_CONTROL_KEYS)
            raise t.fail("controls", f'"{key}" is not a key the page can offer; {hint}')
        if key in value[:i]:
            raise t.fail("controls", f'names "{key}" twice')
    if "camera.extrinsic_error_deg" in value and mount != "eye_to_hand":
        raise t.fail("controls", '"camera.extrinsic_error_deg" applies to camera.mount = "eye_to_hand" only')
    return tuple(value)


#: the keys a lesson's basin varies, and the most values per axis
BASIN_KEYS = spec("lesson.basin.x").choices
BASIN_MAX_COUNT = int(spec("lesson.basin.x_count").high)


def _lesson_basin(b: _Table) -> LessonBasin:
    """[lesson.basin]: x (and y) among BASIN_KEYS, their x_range / y_range ([from, to], increasing) and
    x_count / y_count (1 to BASIN_MAX_COUNT, default 41), set (dotted keys), open."""
    b.read.update(("x", "x_range", "x_count", "y", "y_range", "y_count", "set", "open"))  # all named if one is wrong
    axes = []
    for axis in ("x", "y"):
        if not b.has(axis):
            if axis == "x":
                raise ScenarioError(b.source, b.key("x"), "is required: the start parameter on the map's X axis, "
                                    "one of " + ", ".join(f'"{k}"' for k in BASIN_KEYS))
            for key in ("y_range", "y_count"):
                if b.has(key):
                    raise b.fail(key, 'needs y, the start parameter on the map\'s Y axis (e.g. y = "start.cMo[2]")')
            continue
        key = b.raw(axis, None)
        if key not in BASIN_KEYS:
            raise b.fail(axis, "must be an element of start.cMo: " + ", ".join(f'"{k}"' for k in BASIN_KEYS))
        if axes and key == axes[0][0]:
            raise b.fail(axis, "is the X parameter too: the map's two axes vary two different start.cMo elements")
        low = high = None
        if b.has(f"{axis}_range"):
            value = b.raw(f"{axis}_range", None)
            if not (isinstance(value, list) and len(value) == 2 and all(_finite(v) for v in value)
                    and float(value[0]) < float(value[1])):
                raise b.fail(f"{axis}_range", "must be two finite increasing numbers [from, to] "
                                              f"({'m' if int(key[-2]) < 3 else 'deg'})")
            low, high = float(value[0]), float(value[1])
        axes.append((key, low, high, b.get(f"{axis}_count")))
    changes = b.raw("set", {})
    if not isinstance(changes, dict) or not all(isinstance(key, str) and "." in key for key in changes):
        raise b.fail("set", 'must be a table of dotted keys, e.g. set = { "control.stop_out_of_view" = true }')
    opened = b.get("open")
    b.finish()
    return LessonBasin(axes=tuple(axes), overrides=dict(changes), open=opened)


def _check_pose_method(t: _Table, method: str, target: TargetConfig) -> None:
    """What each pose estimator needs of the target's points, checked on the points themselves (a "points"
    target may be planar too), with the methods that do suit them in the message."""
    from .vision.pose import is_coplanar

    points = target.build().points
    n = len(points)
    coplanar = is_coplanar(points)
    in_z0 = bool(np.allclose(points[:, 2], 0.0))
    suits = [m for m, ok in (("homography", in_z0 and n >= 4), ("opencv_ippe", coplanar and n >= 4),
                             ("dlt", not coplanar and n >= 6), ("iterative", n >= 4))
             if ok and m != method]
    instead = "; use " + " or ".join(f'"{m}"' for m in suits) if suits else ""
    has = f"the target has {n} points" + (" in its z = 0 plane" if in_z0 else ", all in one plane" if coplanar
                                         else ", not in one plane")
    needs = {"dlt": (not coplanar and n >= 6, "six or more points not all in one plane"),
             "homography": (in_z0 and n >= 4, "four or more points in the object's z = 0 plane"),
             "opencv_ippe": (coplanar and n >= 4, "four or more points in one plane")}
    if method in needs and not needs[method][0]:
        raise t.fail("pose_method", f'"{method}" needs {needs[method][1]}; {has}{instead}')


def _measurement(t: _Table, control: ControlConfig, ibvs_features: str, target: TargetConfig,
                 camera: PinholeCamera) -> MeasurementConfig:
    config = MeasurementConfig(**{f.name: t.get(f.name) for f in fields(MeasurementConfig)})
    if config.pose == "estimated":
        if target.kind not in ("square", "points", "polygon"):
            raise t.fail("pose", f'"estimated" needs a target of points (kind "square", "points" or "polygon"); '
                                 f'got "{target.kind}"')
        _check_pose_method(t, config.pose_method, target)
        if config.pose_method == "two_points" and not np.allclose(target.build().points[:2, 2], 0.0):
            raise t.fail("pose_method", "estimates (x, y, z, alpha) from the first two target points, which must "
                                        "lie in the object's z = 0 plane")
    if config.pose == "goal_homography":
        n_points = 4 if target.kind == "square" else len(target.points or ())
        if target.kind not in ("square", "polygon") or n_points < 4:
            raise t.fail("pose", f'"goal_homography" needs a planar target of four or more points (kind "square", '
                                 f'or a "polygon" of 4+ vertices); got "{target.kind}" with {n_points} points')
        if config.source == "image":
            raise t.fail("source", '"image" is not built for pose = "goal_homography", which measures the '
                                   'projected points: use source = "projection"')
    if config.source == "image" and camera.model != "pinhole":
        raise t.fail("source", '"image" renders through a pinhole camera; camera.model = "unified" measures '
                               'by projection only')
    if config.source == "image":
        if target.kind not in ("square", "points", "polygon"):
            raise t.fail("source", f'"image" measures the dots of a target of points (kind "square", "points" or '
                                   f'"polygon"); got "{target.kind}"')
        image_features = [name for name, entry in FEATURE_TYPES.items() if entry.on_rendered_image]
        if control.law == "ibvs" and ibvs_features not in image_features:
            allowed = ", ".join(f'"{f}"' for f in image_features)
            raise t.fail("source", f'"image" works with features.type {allowed}; got "{ibvs_features}"')
        if control.law != "ibvs" and config.pose != "estimated":
            raise t.fail("source", f'"image" with law "{control.law}" needs pose = "estimated" '
                                   "(the pose is then estimated from the measured dots)")
        _check_measured_work(t.source, camera, control)
    t.finish()
    return config


def _check_measured_work(source: str, camera: PinholeCamera, control: ControlConfig) -> None:
    """A measured-image run renders and measures every image: at most MAX_MEASURED_IMAGE_PIXELS per image
    (memory) and MAX_MEASURED_PIXEL_ITERATIONS over the run (time), refused before any work starts."""
    pixels = camera.width * camera.height
    size = f"{camera.width} x {camera.height}"
    if pixels > MAX_MEASURED_IMAGE_PIXELS:
        raise ScenarioError(source, f"camera.width x camera.height = {size}",
                            f'is {pixels / 1e6:.3g} million pixels per measured image (measurement.source = "image");'
                            f" at most {MAX_MEASURED_IMAGE_PIXELS / 1e6:.3g} million (vsdemo.limits."
                            "MAX_MEASURED_IMAGE_PIXELS): lower camera.width and camera.height")
    work = pixels * control.max_iterations
    if work > MAX_MEASURED_PIXEL_ITERATIONS:
        raise ScenarioError(source, f"control.max_iterations = {control.max_iterations}",
                            f"renders and measures up to {work:.3g} pixels with images of {size} (measurement.source"
                            f' = "image"); at most {MAX_MEASURED_PIXEL_ITERATIONS:.3g} (vsdemo.limits.'
                            f"MAX_MEASURED_PIXEL_ITERATIONS): lower control.max_iterations to "
                            f"{MAX_MEASURED_PIXEL_ITERATIONS // pixels} or less, or the image size")


def _offset(t: _Table, key: str, size: int, what: str) -> float:
    """A principal-point offset of [calibration]: at most ten image sizes (``size`` pixels), a range that
    depends on the camera and so is checked here rather than by the key's entry."""
    entry = t.spec(key)
    return t.number(key, entry.default, check=lambda v: abs(v) <= 10 * size,
                    allowed=f"from -{10 * size} to {10 * size} (ten image {what})", unit=entry.unit)


def _idle(s: Scenario, *names: str) -> bool:
    """Does ``s`` set one of these [control] keys away from its default while the first one's entry says it
    does not apply (``applies_to``)?"""
    changed = any(getattr(s.control, spec(key).name) != spec(key).default for key in names)
    return changed and not spec(names[0]).applies_to(s)


def _unused_settings(s: Scenario) -> tuple[str, ...]:
    """Settings of a single camera kept in the file but not acting on its run, said in words rather than
    ignored silently (which keys act when: their entries' ``applies_to``)."""
    notes = []
    control, noise, calibration, measurement = s.control, s.noise, s.calibration, s.measurement
    law = control.law
    if _idle(s, "control.depth"):
        notes.append(f'control.depth = "{control.depth}" acts on IBVS only; law "{law}" uses true depths')
    if _idle(s, "control.pbvs_translation", "control.pbvs_rotation"):
        notes.append(f'control.pbvs_translation / pbvs_rotation act on law "pbvs" only; law is "{law}"')
    image_based = (law == "ibvs" and feature_type(s.features).measured_in_image) or law == "2.5d" or \
        measurement.pose == "estimated"
    if not image_based and (noise.pixel_sigma > 0 or not calibration.is_exact):
        what = f'law "{law}" uses the true pose' if law != "ibvs" else \
            f'features "{s.features}" are computed from the true 3D geometry'
        notes.append(f"pixel noise and calibration error act on image measurements; {what} here "
                     "(image measurement of these features is not built yet)")
    if measurement.source == "image" and noise.pixel_sigma > 0:
        notes.append(f"noise.pixel_sigma = {noise.pixel_sigma:g} adds noise to projected features; here the "
                     "features are measured in the rendered image, whose noise is measurement.image_noise "
                     f"({measurement.image_noise:g} gray levels)")
    if measurement.pose == "estimated" and law == "ibvs":
        notes.append('measurement.pose = "estimated" acts on the 3D features of law "pbvs" and "2.5d"; '
                     "IBVS does not use it")
    if measurement.pose == "goal_homography" and not hybrid_scheme(s):
        notes.append('measurement.pose = "goal_homography" measures the notes\' hybrid scheme of law "2.5d"; '
                     + ("PBVS uses the true pose" if law == "pbvs" else f'law "{law}" does not use it'))
    if _idle(s, "control.hybrid_rotation", "control.hybrid_point", "control.hybrid_desired_depth",
             "control.as_printed"):
        notes.append("control.hybrid_rotation / hybrid_point / hybrid_desired_depth / as_printed act on the notes' "
                     'hybrid scheme only (law "2.5d" with measurement.pose = "goal_homography")')
    if law == "2.5d" and measurement.pose == "true" and (noise.pixel_sigma > 0 or not calibration.is_exact):
        notes.append("with law \"2.5d\", pixel noise and calibration error act on the image point (x, y) only; "
                     "log Z and theta-u use the true 3D geometry")
    return tuple(notes)


#: the [control] keys a stereo law reads, and those of the single-camera laws only (the key table's view)
STEREO_CONTROL_KEYS = tuple(dict.fromkeys(e.name for e in keys("control", stereo=True)))
_MONO_CONTROL_KEYS = tuple(dict.fromkeys(e.name for e in keys("control") if not read_by(e.key, stereo=True)))


def _stereo_unused_settings(control_table: Mapping[str, Any], secondary_table: Mapping[str, Any],
                            control: ControlConfig, setup: StereoSetup) -> tuple[str, ...]:
    """Settings of a stereo scenario that do not act on its run, in words."""
    notes = []
    unused = [key for key in _MONO_CONTROL_KEYS if key in control_table]
    if unused:
        keys = ", ".join(f"control.{key}" for key in unused)
        verb, pronoun = ("acts", "it") if len(unused) == 1 else ("act", "them")
        notes.append(f'{keys} {verb} on the single-camera laws only; the stereo law "{control.law}" does not use '
                     f"{pronoun}")
    if setup.secondary.kind == "circle" and "tolerance" in control_table:
        notes.append("control.tolerance does not stop a run with a secondary task: it lasts max_iterations steps")
    ignored = [key for key in secondary_table if key != "kind"]
    if setup.secondary.kind == "none" and ignored:
        notes.append(f'secondary.kind = "none": secondary.{", secondary.".join(ignored)} do not act (no secondary '
                     "task)")
    return tuple(notes)


def _features(t: _Table, target_config: TargetConfig, target: Target, control: ControlConfig,
              camera: PinholeCamera, rig: stereo.StereoRig | None) -> tuple[str, str, tuple[int, ...] | None]:
    """[features]: the IBVS feature type, the features the law regulates (its own for pbvs and 2.5d) and the
    target points a "points" task selects (None: all), with what they need of the target, law and camera."""
    if rig is not None:
        ibvs_features = features = t.get("type", stereo=True)
    else:
        ibvs_features = t.choice("type", default_for(target_config.kind), tuple(FEATURE_TYPES))
        accepted = feature_type(ibvs_features).targets
        if target_config.kind not in accepted:
            allowed = ", ".join(f'"{k}"' for k in accepted)
            raise ScenarioError(t.source, f'features.type = "{ibvs_features}"',
                                f'cannot be computed from a target of kind "{target_config.kind}"; it needs '
                                f"target.kind {allowed}")
        features = ibvs_features if control.law == "ibvs" else control.law
    task_points = None
    t.read.add("points")  # an allowed key, named in the messages
    if t.has("points"):
        n_points = len(target.points)
        raw_points = t.raw("points", None)
        ok = (isinstance(raw_points, list) and raw_points and all(isinstance(i, int) and not isinstance(i, bool)
                                                                   and 1 <= i <= n_points for i in raw_points)
              and len(set(raw_points)) == len(raw_points))
        if not ok:
            raise t.fail("points", f"must list distinct target points by number, from 1 to {n_points}")
        if rig is not None or features != "points" or camera.model != "pinhole":
            raise t.fail("points", 'selects the points of features.type = "points" (pinhole camera, law "ibvs")')
        task_points = tuple(i - 1 for i in raw_points)
    if rig is None and control.hybrid_point > len(target.points):
        raise ScenarioError(t.source, f"control.hybrid_point = {control.hybrid_point}",
                            f"must be an integer from 1 to {len(target.points)}: a point of the target")
    if camera.model == "unified" and (control.law == "2.5d" or (control.law == "ibvs" and
                                                                 feature_type(ibvs_features).pinhole_only)):
        what = 'law "2.5d"' if control.law == "2.5d" else f'features.type = "{ibvs_features}"'
        unified = ", ".join(f'"{name}"' for name, entry in FEATURE_TYPES.items() if not entry.pinhole_only)
        raise ScenarioError(t.source, 'camera.model = "unified"',
                            f'works with law "ibvs" and features {unified}, or law "pbvs"; {what} assumes a pinhole')
    t.finish()
    return ibvs_features, features, task_points


def _check_in_front(source: str, key: str, vector: tuple[float, ...], target: Target,
                    camera: PinholeCamera | None = None) -> None:
    points_c = transform_points(pose_from_vector(vector), target.points)
    depth = points_c[:, 2] if camera is None else camera.projection_depth(points_c)
    behind = np.flatnonzero(depth <= MIN_DEPTH)
    if behind.size:
        i = int(behind[0])
        raise ScenarioError(source, f"{key} = {_show(list(vector))}",
                            f"target point {i + 1} is at Z = {points_c[i, 2]:.3f} m, behind the camera; "
                            f"allowed: every target point in front (Z > {MIN_DEPTH * 1000:g} mm)")


def _apply_overrides(data: dict, overrides: Mapping[str, Any], source: str) -> dict:
    data = _deep_copy(data)
    for dotted, value in overrides.items():
        parts = dotted.split(".")
        node = data
        for part in parts[:-1]:
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise ScenarioError(source, dotted, f"cannot set: '{part}' is not a table")
            node = child
        if value is None:  # Python API: None removes the key
            node.pop(parts[-1], None)
        else:
            node[parts[-1]] = _plain(value, source, dotted)
    return data


def _deep_copy(data: Any) -> Any:
    if isinstance(data, dict):
        return {k: _deep_copy(v) for k, v in data.items()}
    if isinstance(data, list):
        return [_deep_copy(v) for v in data]
    return data


def _plain(data: Any, source: str, key: str = "") -> Any:
    """A table given from Python as TOML would give it: numpy scalars as int/float, tuples and numpy arrays
    as lists; a key that is not a string, or a value None, is an error naming the key."""
    if isinstance(data, Mapping):
        out = {}
        for k, v in data.items():
            if not isinstance(k, str):
                raise ScenarioError(source, key or "the table", f"has a key {k!r} that is not a string")
            name = f"{key}.{k}" if key else k
            if v is None:
                raise ScenarioError(source, name, "is None: give a value, or leave the key out")
            out[k] = _plain(v, source, name)
        return out
    if isinstance(data, np.ndarray):  # a 0-d array is a number
        return _plain(data.tolist(), source, key)
    if isinstance(data, (list, tuple)):
        return [_plain(v, source, key) for v in data]
    if isinstance(data, np.bool_):
        return bool(data)
    if isinstance(data, np.integer):
        return int(data)
    if isinstance(data, np.floating):
        return float(data)
    return data


def _check_nesting(data: Any, source: str) -> None:
    """Refuse tables and arrays nested more than MAX_NESTING deep, before anything walks them recursively
    (a file of 1000 nested tables; a table given from Python that holds itself)."""
    stack = [(data, 0)]
    while stack:
        node, depth = stack.pop()
        if isinstance(node, np.ndarray):
            depth, children = depth + node.ndim, ()
        elif isinstance(node, Mapping):
            children = node.values()
        elif isinstance(node, (list, tuple)):
            children = node
        else:
            continue
        if depth > MAX_NESTING:
            raise ScenarioError(source, "", f"not readable: its tables or arrays are nested too deeply (more than "
                                            f"{MAX_NESTING} levels, vsdemo.limits.MAX_NESTING)")
        stack.extend((child, depth + 1) for child in children)


def parse_override(text: str) -> tuple[str, Any]:
    """``"section.key=value"`` -> ("section.key", value), the value parsed as TOML (a bare word is a string)."""
    if "=" not in text:
        raise ValueError(f"--set {text!r}: expected section.key=value")
    key, _, value = text.partition("=")
    key, value = key.strip(), value.strip()
    if not key or any(not part.strip() for part in key.split(".")):
        raise ValueError(f"--set {text!r}: expected section.key=value, each part of the key named (e.g. "
                         "control.gain=1.0)")
    try:
        return key, tomllib.loads(f"v = {value}")["v"]
    except (tomllib.TOMLDecodeError, RecursionError):
        return key, value
    except ValueError as error:  # an integer of thousands of digits
        raise ValueError(f"--set {key}: the value cannot be read: {_unreadable(value, error, in_file=False)}") from None


def _unreadable(text: str, error: ValueError, in_file: bool = True) -> str:
    """What Python refused to read in a TOML text, in words: an integer too long to convert, by its length
    (and its line ``in_file``; Python reads at most ``sys.get_int_max_str_digits()`` digits)."""
    most = sys.get_int_max_str_digits()
    long = re.search(r"\d{%d,}" % most, text) if most else None
    if long is None:
        return str(error)
    where = f"line {text.count(chr(10), 0, long.start()) + 1} holds " if in_file else ""
    return f"{where}an integer of {len(long.group())} digits; at most {most} can be read"


def _close_files(path: Path) -> str:
    """ " (did you mean lessons/rotation-180.toml?)" for a file name mistyped in a folder that exists."""
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        return f" (no folder {folder})"
    names = sorted(p.name for p in folder.glob("*.toml"))
    close = difflib.get_close_matches(path.name, names, n=2, cutoff=0.7)
    return f" (did you mean {' or '.join(str(folder / n) for n in close)}?)" if close else ""


def read_toml(path: str | Path) -> dict:
    """A TOML file as a dict; unreadable or malformed files raise ScenarioError."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")  # a byte-order mark (as Notepad saves) is not content
    except FileNotFoundError:
        raise ScenarioError(str(path), "", "no such file" + _close_files(path)) from None
    except (OSError, UnicodeDecodeError) as error:
        raise ScenarioError(str(path), "", f"cannot read the file ({error})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ScenarioError(str(path), "", f"not valid TOML: {error}") from None
    except RecursionError:
        raise ScenarioError(str(path), "", "not readable: its tables or arrays are nested too deeply") from None
    except ValueError as error:  # e.g. an integer of more than 4300 digits
        raise ScenarioError(str(path), "", f"not readable: {_unreadable(text, error)}") from None
    _check_nesting(data, str(path))
    return data


def _scenario_file(name: str | Path) -> str | Path:
    """A scenario file as given, or the file of a lesson given by name ("rotation-180") when no file of that
    name exists; a name that is neither is refused with the closest lesson names."""
    if Path(name).exists():
        return name
    # the catalogue sits a layer above the scenario files it lists: imported here, when a name needs it
    from .lessons import find_lesson, is_lesson_name

    return find_lesson(str(name)) if is_lesson_name(str(name)) else name


def load_scenario(scenario: str | Path | Mapping[str, Any], *, source: str | None = None,
                  overrides: Mapping[str, Any] | None = None) -> Scenario:
    """A validated Scenario from a TOML file's path, a lesson's name (``"ibvs-four-points"``, see
    ``vsdemo list``) or an already parsed table.

    ``overrides`` maps dotted keys to values (``{"control.gain": 1.0}``), as
    ``vsdemo run --set control.gain=1.0`` does; a value of None removes the key.
    """
    if isinstance(scenario, (str, Path)):
        scenario = _scenario_file(scenario)
        source = source or str(scenario)
        data = read_toml(scenario)
    else:
        source = source or "<scenario>"
        if not isinstance(scenario, Mapping):
            raise ScenarioError(source, "", f"a scenario is a TOML file's path or a table (a dict); got "
                                            f"{_show(scenario)}")
        _check_nesting(scenario, source)
        data = _plain(scenario, source)
    _check_nesting(dict(overrides or {}), source)
    data = _apply_overrides(data, overrides or {}, source)
    _check_magnitudes(data, source)
    root = _Table(data, "", source)

    title = root.get("title", Path(source).stem if source != "<scenario>" else "untitled scenario")
    camera, camera_mount, extrinsic_error, rig = _camera(root.section("camera"))
    target_config = _target(root.section("target"))
    if (target_config.kind == "point") != (rig is not None):
        if rig is None:
            raise ScenarioError(source, 'target.kind = "point"', 'is the single point of camera.model = "stereo"; a '
                                                                 'single camera needs kind "points" (three or more)')
        raise ScenarioError(source, f'target.kind = "{target_config.kind}"', 'camera.model = "stereo" servoes on one '
                                                                            'point: use kind = "point" with position')
    target = target_config.build()

    robot_table = root.table("robot")
    robot = None
    if robot_table is not None:
        if rig is not None:
            raise ScenarioError(source, "robot", 'camera.model = "stereo" rides on a free-flying end-effector; '
                                                 "[robot] is for a single camera")
        robot = _robot(robot_table, camera_mount)
        if camera_mount == "eye_to_hand" and any(extrinsic_error):
            raise ScenarioError(source, "camera.extrinsic_error_deg", "applies to the free-flying eye-to-hand "
                                                                      "platform; with [robot] it is not modelled")

    start = _pose_or_joints(root.section("start"), "cMo", robot, "q_start")
    goal = _pose_or_joints(root.section("goal"), "cdMo", robot, "q_goal")
    if rig is not None:
        _check_stereo_in_front(source, "start.cMo", start, target, rig)
        _check_stereo_in_front(source, "goal.cdMo", goal, target, rig)
    else:
        _check_in_front(source, "start.cMo", start, target, camera)
        _check_in_front(source, "goal.cdMo", goal, target, camera)

    control = _control(root.section("control"), stereo_rig=rig is not None,
                       torque=robot is not None and robot.control == "torque")
    if robot is None and control.derivative_gain is not None:
        raise ScenarioError(source, "control.derivative_gain", 'applies to robot.control = "torque" only')

    ibvs_features, features, task_points = _features(root.section("features"), target_config, target, control,
                                                     camera, rig)

    noise_table = root.section("noise")
    noise = NoiseConfig(pixel_sigma=noise_table.get("pixel_sigma"), seed=noise_table.get("seed"))
    noise_table.finish()

    calibration_table = root.section("calibration")
    stereo_setup = None
    if rig is not None:
        stereo_setup = StereoSetup(rig=rig, error=_stereo_error(calibration_table, rig))
    calibration = CalibrationConfig() if rig is not None else CalibrationConfig(
        fx_scale=calibration_table.get("fx_scale"), fy_scale=calibration_table.get("fy_scale"),
        cx_offset=_offset(calibration_table, "cx_offset", camera.width, "widths"),
        cy_offset=_offset(calibration_table, "cy_offset", camera.height, "heights"))
    calibration_table.finish()

    measurement_table = root.section("measurement")
    if rig is not None and measurement_table.data:
        raise measurement_table.fail(next(iter(measurement_table.data)), 'camera.model = "stereo" measures by '
                                     "projection through the true rig; [measurement] is for a single camera")
    measurement = _measurement(measurement_table, control, ibvs_features, target_config, camera)
    planning_table = root.table("planning")
    planning = None
    if planning_table is not None:
        if rig is not None:
            raise ScenarioError(source, "planning", 'plans the image path of a single camera')
        planning = _planning(planning_table, control, features, target_config)
    if control.depth == "estimated" and (control.interaction != "current" or features != "points"
                                         or control.law != "ibvs"):
        raise ScenarioError(source, 'control.depth = "estimated"', 'estimates the depths of image points: it '
                            'needs law "ibvs", features.type = "points" and interaction = "current"')
    motion_table = root.table("target_motion")
    target_motion = None
    if motion_table is not None:
        if rig is not None:
            raise ScenarioError(source, "target_motion", 'moves the target of a single camera; camera.model = '
                                                        '"stereo" servoes on a fixed point')
        if camera_mount == "eye_to_hand":
            raise ScenarioError(source, "target_motion", 'moves a target in the world; with camera.mount = '
                                                        '"eye_to_hand" the target rides on the end-effector')
        target_motion = _target_motion(motion_table)
    secondary_table = root.table("secondary")
    task_secondary = None
    if secondary_table is not None and stereo_setup is None:
        task_secondary = _task_secondary(secondary_table, control, robot)
    elif secondary_table is not None:
        stereo_setup = StereoSetup(rig=stereo_setup.rig, error=stereo_setup.error,
                                   secondary=_secondary(secondary_table, control))
    lesson = _lesson(root.section("lesson"), target_config, camera_mount, camera)
    root.finish()
    scenario = Scenario(title=title, source=source, camera=camera, target=target_config, start=start, goal=goal,
                        features=features, control=control, noise=noise, calibration=calibration, lesson=lesson,
                        measurement=measurement, camera_mount=camera_mount, extrinsic_error_deg=extrinsic_error,
                        stereo=stereo_setup, robot=robot, task_points=task_points, secondary=task_secondary,
                        target_motion=target_motion, planning=planning, raw=data)
    if stereo_setup is not None:
        notes = _stereo_unused_settings(root.data.get("control", {}), root.data.get("secondary", {}), control,
                                        stereo_setup)
    else:
        notes = _unused_settings(scenario)
    return replace(scenario, notes=notes)
