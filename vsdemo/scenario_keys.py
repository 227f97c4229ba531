"""The one table of scenario keys: each key's type, default, allowed values, unit, when it applies, its help
and, where the web app shows it, its widget.

``vsdemo/scenario.py`` validates every key through its entry here (the range of ``control.gain`` lives only
in ``KEYS``), the app's "This lesson" and Setup widgets take their labels, ranges and options from it,
``vsdemo keys`` prints it and README's scenario reference is its ``markdown()``. Cross-key checks (a pose
in front of the camera, distinct points) stay code in scenario.py.

A key is a dotted name (``control.gain``, ``lesson.basin.x``). A few keys mean something else with a stereo
rig (``camera.model = "stereo"``): they have two entries, ``stereo=False`` and ``stereo=True``; a key
that both cameras read alike has ``stereo=None``.

>>> spec("control.gain").allowed
'> 0 and <= 100, "adaptive", or a list (a diagonal gain matrix)'
>>> spec("control.law", stereo=True).default
'stereo_2d_point'
>>> spec("control.tolerance").widget.low >= spec("control.tolerance").low
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Iterator, Mapping

from . import stereo
from .control.laws import DEPTHS, INTERACTIONS
from .control.registry import LAW_KINDS
from .features.homography_hybrid import HYBRID_ROTATIONS
from .features.registry import FEATURE_TYPES

if TYPE_CHECKING:
    from .scenario import Scenario

#: the single-camera laws (``control/registry.py``: a law is one entry there)
LAWS = tuple(LAW_KINDS)
CAMERA_MODELS = ("pinhole", "unified", "stereo")
#: the seven laws of the stereo study (vsdemo/stereo.py), the control.law values of camera.model = "stereo"
STEREO_LAWS = tuple(stereo.LAWS)
#: how a stereo law inverts its L: at the rank L has by construction, or the plain Moore-Penrose L^+
STEREO_INVERSES = ("design_rank", "plain")
SECONDARY_KINDS = ("none", "circle")
#: the secondary tasks of a single camera (course 001, "Hybrid tasks"): a constant camera twist to follow,
#: or the gradient of a joint-limit cost (a robot's)
TASK_SECONDARY_KINDS = ("trajectory", "joint_limits")
#: what a two-view lesson shows besides the run ([lesson] show): the epipolar geometry of the goal and the
#: current views, the candidate decompositions of their homography as ghost cameras, or the target's
#: points triangulated from them
LESSON_VIEWS = ("epipolar", "homography", "triangulation")
#: what else a lesson may ask the app to draw from the start ([lesson] show): the virtual link at the goal
LESSON_DRAWINGS = ("virtual_link",)
#: the studies a lesson's readout adds ([lesson] show): the calibration lesson's
LESSON_STUDIES = ("calibration_study",)
CAMERA_MOUNTS = ("eye_in_hand", "eye_to_hand")
TARGET_KINDS = ("square", "points", "polygon", "circle", "sphere", "cylinder", "lines", "point")
#: the feature of camera.model = "stereo": the raw pixel pair (u_l, v_l, u_r, v_r) of one point (stereo study)
STEREO_FEATURES = ("stereo_point",)
BROYDEN_STARTS = ("desired", "learned")
LEARNED_MATRICES = ("L", "pseudo_inverse")
PBVS_TRANSLATIONS = ("cdtc", "cto")
#: theta-u of cdRc or cRcd, or the Euler angles (roll-pitch-yaw) the notes' PBVS error uses
PBVS_ROTATIONS = ("cdRc", "cRcd", "euler_cdRc", "euler_cRcd")
STOP_REASONS = ("converged", "max_iterations", "diverged", "out_of_view", "behind_camera", "singular",
                "features_lost", "joint_limit")
MEASUREMENT_SOURCES = ("projection", "image")
#: how a robot is driven: its joint velocities (resolved-velocity control, an ideal positioning device) or
#: its joint torques (PD with gravity compensation on its dynamic model), lecture notes 000
ROBOT_CONTROLS = ("velocity", "torque")
#: when the torque law's joint terms are evaluated (vsdemo/robots/arm.py)
TORQUE_UPDATES = ("servo", "sample")
#: the planned references (vsdemo/control/helix.py) and the helix's modifications
PLANNINGS = ("helix",)
HELIX_MODIFICATIONS = ("none", "mirror", "reverse", "mirror+reverse", "auto")
#: how the law tracks a moving target (vsdemo/control/tracking.py)
TRACKINGS = ("none", "pi", "feedforward", "kalman")
#: how a target moves (vsdemo/robots/moving_target.py)
TARGET_MOTIONS = ("constant", "sinusoid", "circle")
#: the derivative term of the torque-level law: -W^T K_D W q_dot ("task") or -K_D q_dot ("joint")
DAMPINGS = ("task", "joint")
#: the largest gain of a velocity law (1/s) and of a torque law (K_P, K_D)
MAX_GAIN, MAX_TORQUE_GAIN = 100.0, 1e6
#: where the 3D part of PBVS and 2.5D comes from: the true pose, the pose estimated from the image points,
#: or (2.5D: the notes' hybrid scheme) the homography from the goal image to the current one
MEASURED_POSES = ("true", "estimated", "goal_homography")
#: pose estimation methods (vsdemo/vision/pose.py)
POSE_METHODS = ("homography", "dlt", "iterative", "opencv_iterative", "opencv_ippe", "two_points")
#: widget kinds: a number, a whole number, a dropdown, a checkbox, a pose [tx, ty, tz, tux, tuy, tuz] (m, deg),
#: three angles (theta-u, deg)
WIDGET_KINDS = ("number", "whole", "choice", "bool", "pose", "angles")


@dataclass(frozen=True)
class Widget:
    """How the web app shows a key: its label, kind (``WIDGET_KINDS``), bounds and step, hint; ``setup``: a
    widget of the Setup folder (a lesson's controls name it), else one of the "This lesson" folder."""

    label: str
    kind: str
    hint: str = ""
    low: float | None = None
    high: float | None = None
    step: float | None = None
    #: a choice's options, when the widget offers fewer than the key allows (None: the key's choices)
    options: tuple[str, ...] | None = None
    setup: bool = False
    #: choice values that remove other keys of the lesson (camera.model "pinhole" takes no camera.xi)
    unsets: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    #: keys removed whenever this one is written (a robot's goal joints give way to a goal pose)
    replaces: tuple[str, ...] = ()


@dataclass(frozen=True)
class Key:
    """One scenario key: what it holds and accepts, in words and as data.

    ``type`` is one of "number", "integer", "boolean", "string", "choice", "vector" (``length`` numbers),
    "pose", "list" (a list of tables, points or strings: ``help`` says which) or "table". A number's range
    is ``low``..``high`` (each end open or closed; None: unbounded), said as ``allowed`` in messages;
    ``check`` replaces the range's test where a range is not an interval (a non-zero angle).
    """

    key: str
    type: str
    help: str
    #: the value load_scenario uses when the key is left out (None: none, or computed: ``default_text``)
    default: Any = None
    default_text: str = ""
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    check: Callable[[float], bool] | None = None
    choices: tuple[str, ...] = ()
    #: the words of the allowed values in messages, when not those of the range or the choices
    allowed_text: str = ""
    unit: str = ""
    #: a vector's length, and what its numbers are (the words of its messages)
    length: int = 0
    what: str = ""
    #: when it applies, in words, and (where the notes of a run need it) as a test on the loaded scenario
    applies: str = ""
    applies_to: Callable[["Scenario"], bool] | None = None
    #: None: any camera; False: a single camera only; True: a stereo rig only (camera.model = "stereo")
    stereo: bool | None = None
    widget: Widget | None = None

    @property
    def section(self) -> str:
        """The table the key sits in ("control.adaptive_gain" for control.adaptive_gain.at_zero, "" for title)."""
        return self.key.rpartition(".")[0]

    @property
    def name(self) -> str:
        """The key's own name in its table ("at_zero")."""
        return self.key.rpartition(".")[2]

    @property
    def bounded(self) -> bool:
        """Does the number have a range (ends or a ``check``)?"""
        return self.low is not None or self.high is not None or self.check is not None

    def accepts(self, value: float) -> bool:
        """Is the number ``value`` within the key's range?"""
        if self.check is not None:
            return self.check(value)
        return ((self.low is None or (value > self.low if self.low_open else value >= self.low))
                and (self.high is None or (value < self.high if self.high_open else value <= self.high)))

    @property
    def allowed(self) -> str:
        """The allowed values in words, as the messages of a wrong value say them."""
        if self.allowed_text:
            return self.allowed_text
        if self.choices:
            return ", ".join(f'"{c}"' for c in self.choices)
        if self.type == "integer":
            return f"an integer from {self.low} to {self.high}"
        if self.type == "boolean":
            return "true or false"
        if self.type == "vector":
            return f"a list of {self.length} finite numbers"
        if self.type != "number":
            return ""
        ends = [f"{'>' if self.low_open else '>='} {self.low:g}" if self.low is not None else "",
                f"{'<' if self.high_open else '<='} {self.high:g}" if self.high is not None else ""]
        return " and ".join(end for end in ends if end) or "a number"

    @property
    def default_words(self) -> str:
        """The default as the docs say it: a TOML value, or ``default_text``."""
        if self.default_text:
            return self.default_text
        if self.default is None:
            return "none"
        return _toml(self.default)


def _toml(value: Any) -> str:
    """A value as TOML writes it: "ibvs" in quotes, true, 0.5, [0, 0, 0]."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, float):
        text = f"{value:g}"
        return text + ".0" if text.lstrip("-").isdigit() else text  # 800.0, as TOML reads a float
    return str(value)


# --------------------------------------------------------------------------- shorthands of the table


def _number(key: str, default: Any, help: str, unit: str = "", **more: Any) -> Key:
    return Key(key, "number", help, default, unit=unit, **more)


def _positive(key: str, default: Any, help: str, unit: str = "", upper: float | None = None, **more: Any) -> Key:
    """A number > 0 (and <= ``upper``)."""
    return Key(key, "number", help, default, low=0.0, low_open=True, high=upper, unit=unit, **more)


def _integer(key: str, default: int, help: str, low: int, high: int, **more: Any) -> Key:
    return Key(key, "integer", help, default, low=low, high=high, **more)


def _choice(key: str, default: str, choices: tuple[str, ...], help: str, **more: Any) -> Key:
    return Key(key, "choice", help, default, choices=choices, **more)


def _boolean(key: str, default: bool, help: str, **more: Any) -> Key:
    return Key(key, "boolean", help, default, **more)


def _vector(key: str, default: Any, length: int, what: str, help: str, **more: Any) -> Key:
    return Key(key, "vector", help, default, length=length, what=what, **more)


def _pose(key: str, what: str, help: str, **more: Any) -> Key:
    return Key(key, "pose", help, what=what, **more)


def _setup(label: str, kind: str, hint: str = "", **more: Any) -> Widget:
    """A widget of the Setup folder."""
    return Widget(label, kind, hint, setup=True, **more)


def hybrid_scheme(s: "Scenario") -> bool:
    """The notes' hybrid scheme: law "2.5d" with the pose from the goal homography."""
    return s.control.law == "2.5d" and s.measurement.pose == "goal_homography"


_POSE_WORDS = "[tx, ty, tz, tux, tuy, tuz] in metres and degrees"
_POSE_HELP = ("`[tx, ty, tz, tux, tuy, tuz]`, metres and theta-u degrees (ViSP's `vpHomogeneousMatrix` with "
              "degrees)")
_MISALIGNMENT = "theta-u rotation of the camera about its optical centre, degrees"
_TORQUE_ONLY = 'robot.control = "torque"'

#: every key load_scenario accepts, in the order of README's scenario reference
KEYS: tuple[Key, ...] = (
    Key("title", "string", "shown in the app and the summary", default_text="the file name"),
    # ---------------------------------------------------------------- [camera]
    _integer("camera.width", 640, "the image width", 16, 8192, unit="pixels"),
    _integer("camera.height", 480, "the image height", 16, 8192, unit="pixels"),
    _positive("camera.fx", 800.0, "the focal length in pixels along x (a stereo rig: Fu, shared by both cameras)",
              "pixels"),
    _positive("camera.fy", 800.0, "the focal length in pixels along y (a stereo rig: Fv, shared by both cameras)",
              "pixels"),
    _number("camera.cx", None, "the principal point's u (a stereo rig: shared by both cameras)", "pixels",
            default_text="image centre"),
    _number("camera.cy", None, "the principal point's v (a stereo rig: shared by both cameras)", "pixels",
            default_text="image centre"),
    _choice("camera.model", "pinhole", CAMERA_MODELS,
            '`"unified"`: central catadioptric, x = X / (Z + xi rho); unified works with IBVS `"points"` or '
            'PBVS, measured by projection; `"stereo"`: two cameras on the end-effector servoing on one point '
            '(keys and laws under "A stereo rig" below)',
            widget=Widget("Camera model", "choice", 'camera.model: "pinhole", or "unified" (omnidirectional, mirror '
                          'parameter camera.xi); a pinhole camera takes no camera.xi',
                          options=tuple(m for m in CAMERA_MODELS if m != "stereo"),
                          unsets={"pinhole": ("camera.xi",)})),
    _positive("camera.xi", None, "the mirror parameter (1: parabolic)", upper=1.0, default_text='required with '
              '`"unified"`', applies='model = "unified"', stereo=False),
    _choice("camera.mount", "eye_in_hand", CAMERA_MOUNTS,
            '`"eye_to_hand"`: the camera is fixed, the target rides on a free-flying end-effector whose twist '
            "v_e the law commands (q = -lambda (L-hat J)^+ e with J = -cVo); `velocity` stays the camera's twist "
            "relative to the target, v_e is `command`; a stereo rig is eye-in-hand only"),
    _vector("camera.extrinsic_error_deg", [0.0, 0.0, 0.0], 3, "theta-u of the camera orientation error, degrees",
            "theta-u (deg) of the error in the camera orientation the controller believes in", unit="deg",
            applies='mount = "eye_to_hand"', stereo=False,
            widget=Widget("Extrinsic error θu (deg)", "angles", "camera.extrinsic_error_deg: the error of the camera "
                          "orientation the controller believes in (eye-to-hand), θu [x, y, z] in degrees, each within "
                          "±180", low=-180.0, high=180.0, step=5.0)),
    # ---------------------------------------------------------------- [camera] of a stereo rig
    _positive("camera.baseline", None, "b, the distance between the optical centres (the study: 0.118)", "m",
              upper=10.0, default_text="required", stereo=True),
    _vector("camera.eMrig", [0.0] * 6, 6, "the rig in the end-effector frame, " + _POSE_WORDS,
            "the rig in the end-effector frame, `[tx, ty, tz, tux, tuy, tuz]`, metres and theta-u degrees (the "
            "study: identity, e at the rig centre)", stereo=True),
    Key("camera.left", "table", "the left camera's own intrinsics, `fx`, `fy`, `cx`, `cy`; the image size stays "
        "shared", default_text="the shared values", stereo=True),
    Key("camera.right", "table", "the right camera's own intrinsics, `fx`, `fy`, `cx`, `cy`; the image size stays "
        "shared", default_text="the shared values", stereo=True),
    *(key for side in ("left", "right") for key in (
        _positive(f"camera.{side}.fx", None, f"Fu of the {side} camera", "pixels", default_text="camera.fx",
                  stereo=True),
        _positive(f"camera.{side}.fy", None, f"Fv of the {side} camera", "pixels", default_text="camera.fy",
                  stereo=True),
        _number(f"camera.{side}.cx", None, f"the principal point's u of the {side} camera", "pixels",
                default_text="camera.cx", stereo=True),
        _number(f"camera.{side}.cy", None, f"the principal point's v of the {side} camera", "pixels",
                default_text="camera.cy", stereo=True))),
    # ---------------------------------------------------------------- [target]
    _choice("target.kind", "square", TARGET_KINDS, '`"point"` with a stereo rig only (below)'),
    _positive("target.size", 0.2, "square side; the square is centred on the object origin in its z = 0 plane",
              "m", upper=100.0, applies='kind = "square"'),
    Key("target.points", "list", "`[[x, y, z], ...]` in metres, object frame; at least 3, distinct; a polygon's "
        "vertices in order, coplanar, any shape", default_text='required with `"points"`, `"polygon"`', unit="m"),
    _positive("target.radius", None, "the radius", "m", upper=100.0,
              default_text='required with `"circle"`, `"sphere"`, `"cylinder"`'),
    _vector("target.center", [0.0, 0.0, 0.0], 3, "[x, y, z] m", "circle or sphere centre", unit="m",
            applies='kind = "circle" or "sphere"'),
    _vector("target.normal", [0.0, 0.0, 1.0], 3, "[x, y, z]", "circle normal, non-zero", applies='kind = "circle"'),
    _vector("target.point", None, 3, "[x, y, z] m", "a point of the cylinder's axis", unit="m",
            default_text='required with `"cylinder"`'),
    _vector("target.direction", [0.0, 1.0, 0.0], 3, "[x, y, z]", "the direction of the cylinder's axis, non-zero",
            default_text='required with `"cylinder"`'),
    _positive("target.length", 0.5, "the length drawn and checked for visibility (the cylinder itself is "
              "infinite)", "m", upper=100.0, applies='kind = "cylinder"'),
    Key("target.lines", "list", "`[[px, py, pz, dx, dy, dz], ...]`: a point (m) and a direction per 3D line",
        default_text='required with `"lines"`'),
    _vector("target.position", [0.0, 0.0, 0.0], 3, "[x, y, z] metres", "the single point of the stereo study, "
            "object frame; a stereo rig needs kind `\"point\"`, and only a stereo rig takes it", unit="m",
            applies='kind = "point"', stereo=True),
    # ---------------------------------------------------------------- [start], [goal]
    _vector("start.cMo", None, 6, _POSE_WORDS, "the target in the start camera's frame: " + _POSE_HELP + "; a "
            "stereo rig: the object in the end-effector frame", default_text="required", unit="m, deg",
            widget=Widget("Start", "pose", "start.cMo: the target in the start camera's frame (as dragging the start "
                          "camera sets it)")),
    _vector("goal.cdMo", None, 6, _POSE_WORDS, "the target in the goal camera's frame, as `start.cMo`",
            default_text="required", unit="m, deg",
            widget=Widget("Goal", "pose", "goal.cdMo: the target in the goal camera's frame",
                          replaces=("robot.q_goal",))),
    # ---------------------------------------------------------------- [features]
    _choice("features.type", None, tuple(FEATURE_TYPES), 'for `law = "ibvs"`, one of the types below, computed '
            "from the target kinds listed", default_text='by target: `"points"`; circle, sphere: `"ellipse"`; '
            'cylinder: `"cylinder"`; lines: `"lines"`', stereo=False,
            widget=_setup("Features", "choice", "What IBVS regulates (PBVS and 2.5D use their own features)")),
    _choice("features.type", STEREO_FEATURES[0], STEREO_FEATURES, "s = (u_l, v_l, u_r, v_r), the point's pixels in "
            "the left and the right image; each law computes its own feature f(s) from it", stereo=True),
    Key("features.points", "list", 'the target points the task uses, by number from 1 (the '
        "notes' SCARA servoes on P1 and P2 of four: `[1, 2]`)", default_text="all",
        applies='features.type = "points", law "ibvs", a pinhole camera', stereo=False),
    # ---------------------------------------------------------------- [control], in the order of ControlConfig
    _choice("control.law", "ibvs", LAWS, 'the control law (see "Laws and their features" below)', stereo=False,
            widget=_setup("Law", "choice")),
    _choice("control.law", STEREO_LAWS[0], STEREO_LAWS, "one of the seven laws below", stereo=True,
            widget=_setup("Law", "choice")),
    _choice("control.interaction", "current", INTERACTIONS, 'which L-hat: `"current"` L(s), `"desired"` L(s*), '
            '`"mean"` (L(s) + L(s*)) / 2, `"learned"` (off-line from test motions), `"broyden"` (on-line update)',
            stereo=False, widget=_setup("L-hat", "choice", "Which interaction matrix the law uses")),
    _choice("control.depth", "true", DEPTHS, 'IBVS depths in L-hat: `"true"`, `"desired"` (Z*), `"constant"` (for '
            'moments: the plane parallel to the image at that depth), `"estimated"` (image points, interaction '
            '`"current"`: estimated on line from the image motion and the camera\'s twist, from `depth_value`)',
            applies='law "ibvs"', applies_to=lambda s: s.control.law == "ibvs", stereo=False,
            widget=_setup("Depth Z-hat", "choice", "The depths that go into L-hat (IBVS)")),
    _positive("control.depth_value", 1.0, 'the constant depth (with `"estimated"`: the initial guess)', "m",
              upper=1000.0, applies='depth = "constant" or "estimated"', stereo=False,
              widget=_setup("Depth value (m)", "number", low=0.01, high=1000.0, step=0.05)),
    _number("control.depth_adaptation", 0.2, 'the fraction mu of the residual the adaptive '
            "estimate of 1/Z corrects per period (`control/interaction.py`, `AdaptiveDepthInteraction`)",
            low=0.0, low_open=True, high=2.0, high_open=True,
            allowed_text="> 0 and < 2 (the fraction of the residual corrected per period)",
            applies='depth = "estimated"', stereo=False),
    _positive("control.gain", 0.5, 'lambda, or `"adaptive"` (uses `[control.adaptive_gain]`, defaults below), or a '
              "list: the diagonal of a gain matrix K, one entry per row of the task (q = -(L-hat J)^+ K e); with "
              f"`{_TORQUE_ONLY}`, K_P (a number or a diagonal, <= 1e6)", "1/s", upper=MAX_GAIN,
              allowed_text=f'> 0 and <= {MAX_GAIN:g}, "adaptive", or a list (a diagonal gain matrix)', stereo=False,
              widget=_setup("Gain λ (1/s)", "number", low=0.05, high=5.0, step=0.05)),
    _positive("control.gain", 0.5, 'lambda, constant only (`"adaptive"` and `[control.adaptive_gain]` are '
              "refused); the study: 1", "1/s", upper=MAX_GAIN, stereo=True,
              widget=_setup("Gain λ (1/s)", "number", low=0.05, high=5.0, step=0.05)),
    Key("control.derivative_gain", "number", "K_D of the PD law, a number or a diagonal (one entry per row of the "
        'task, or per joint with `damping = "joint"`)', low=0.0, low_open=True, high=MAX_TORQUE_GAIN, unit="K_D",
        default_text=f"required with `{_TORQUE_ONLY}`", applies=_TORQUE_ONLY, stereo=False),
    _choice("control.damping", "task", DAMPINGS, 'the PD law\'s derivative term: `"task"` -W^T K_D W q_dot or '
            '`"joint"` -K_D q_dot (notes 000)', applies=_TORQUE_ONLY, stereo=False),
    _choice("control.tracking", "none", TRACKINGS, "with a moving target, the estimate of ∂e/∂t the law subtracts "
            '(q = -λ W^+ e - W^+ (∂e/∂t)^): `"pi"` (I_(k+1) = I_k + μ e_k), `"feedforward"` ((e_k - e_(k-1)) '
            '/ dt - L-hat v_(k-1)), `"kalman"` (that measurement through a constant-velocity Kalman filter)',
            applies="[target_motion]", stereo=False,
            widget=Widget("Tracking of a moving target", "choice",
                          "control.tracking: the estimate of ∂e/∂t the law subtracts")),
    _positive("control.integral_gain", 0.0025, 'μ (per iteration, 1/s; critical damping near '
              "λ² dt / 4)", "1/s", upper=100.0, applies='tracking = "pi"', stereo=False),
    _positive("control.kalman_process_noise", 1e-3, 'the white-acceleration noise density q '
              "of the constant-velocity model (units of e per s², squared per s)", "units of e per s^2",
              applies='tracking = "kalman"', stereo=False),
    _positive("control.kalman_measurement_noise", None, 'the standard deviation of the '
              "measured error", "units of e", default_text="pixel_sigma / fx, else 1e-4",
              applies='tracking = "kalman"', stereo=False),
    Key("control.adaptive_gain", "table", "present, it makes the gain adaptive (then do not also give a numeric "
        "`gain`): lambda(x) = (l0 - linf) exp(-slope x / (l0 - linf)) + linf with x = ‖L-hat^+ e‖∞, as ViSP's "
        "`vpAdaptiveGain`", default_text="none (a constant gain)", stereo=False,
        widget=_setup("Gain type", "choice")),
    _positive("control.adaptive_gain.at_zero", 4.0, "l0, > `at_infinity`", "1/s", upper=100.0, stereo=False,
              widget=_setup("λ(0) (1/s)", "number", low=0.01, high=100.0, step=0.1)),
    _positive("control.adaptive_gain.at_infinity", 0.4, "linf", "1/s", upper=100.0, stereo=False,
              widget=_setup("λ(∞) (1/s)", "number", low=0.01, high=100.0, step=0.1)),
    _positive("control.adaptive_gain.slope_at_zero", 30.0, "the slope λ'(0)", stereo=False,
              widget=_setup("Slope λ'(0)", "number", low=0.01, high=1e4, step=1.0)),
    _boolean("control.continuous", False, "continuous sequencing: v = -lambda L^+ e + lambda e1(0) exp(-mu t)",
             stereo=False, widget=Widget("Continuous start (v = 0 at t = 0)", "bool", "control.continuous: add "
                                         "λ e(0) exp(-μ t) to the law, so the velocity starts from zero")),
    _positive("control.mu", 4.0, "the decay rate of the continuous start", "1/s", upper=1000.0,
              applies="continuous = true", stereo=False,
              widget=Widget("μ of the continuous start (1/s)", "number", "control.mu: the decay rate of the "
                            "continuous start's correction, > 0 and <= 1000 1/s", low=0.1, high=1000.0, step=0.5)),
    _positive("control.dt", 0.04, "control period (the stereo study: 0.033)", "s", upper=1.0,
              widget=_setup("dt (s)", "number", low=0.001, high=1.0, step=0.005)),
    _integer("control.max_iterations", 2000, "the run stops after this many steps; with a secondary task or a "
             "moving target, the run's length", 1, 1_000_000,
             widget=Widget("Max iterations", "whole", "control.max_iterations: the run stops after this many steps, "
                           "1 to 1000000", low=1, high=1_000_000, step=1)),
    _positive("control.tolerance", 1e-4, "converged when ‖s - s*‖ < tolerance (in the units of s: pixels for a "
              "stereo rig); it does not stop a run with a secondary task",
              widget=Widget("Tolerance on ||e||", "number", "control.tolerance: the run converges when ||s - s*|| is "
                            "below it, > 0", low=1e-9, high=1.0, step=1e-5)),
    _choice("control.pbvs_translation", "cdtc", PBVS_TRANSLATIONS, 'PBVS translation feature: `"cdtc"` (camera '
            'origin on a straight line) or `"cto"` (target origin on a straight image line)', applies='law "pbvs"',
            applies_to=lambda s: s.control.law == "pbvs", stereo=False,
            widget=Widget("PBVS translation", "choice", "control.pbvs_translation: the camera position in the goal "
                          "frame (cdtc) or the target's in the camera frame (cto)")),
    _choice("control.pbvs_rotation", "cdRc", PBVS_ROTATIONS, 'PBVS rotation feature: theta-u of `"cdRc"` or of '
            '`"cRcd"`, or the Euler angles (roll-pitch-yaw, R = Rz Ry Rx) the notes\' PBVS error uses, '
            '`"euler_cdRc"` (L_w = T(phi)^-1 cdRc) or `"euler_cRcd"` (L_w = -T(phi)^-1)', applies='law "pbvs"',
            applies_to=lambda s: s.control.law == "pbvs", stereo=False,
            widget=Widget("PBVS rotation", "choice", "control.pbvs_rotation: θu of cdRc or cRcd, or their Euler "
                          "angles")),
    _positive("control.max_linear_speed", None, "saturation; the whole twist is scaled uniformly", "m/s",
              stereo=False),
    _positive("control.max_angular_speed_deg", None, "saturation", "deg/s", stereo=False),
    _boolean("control.stop_out_of_view", False, "stop (`out_of_view`) when a target point leaves the image (a "
             "stereo rig: either image); otherwise it is only recorded",
             widget=Widget("Stop when a point leaves the image", "bool", "control.stop_out_of_view: end the run "
                           "(out_of_view) as soon as a feature leaves the image")),
    _number("control.max_condition", 1e8, "stop (`singular`) when cond(L-hat) exceeds it", low=1.0, low_open=True,
            stereo=False),
    _integer("control.learned_samples", 30, 'test motions for `"learned"`', 6, 10000,
             applies='interaction = "learned", or "broyden" from "learned"', stereo=False,
             widget=_setup("Test motions N", "whole", "Small motions around the goal for the least-squares estimate "
                           "of L (learned, or Broyden's start)", low=6, high=10000, step=1)),
    _positive("control.learned_step", 0.01, "the size of the test motions", "m and rad", upper=0.5,
              applies='interaction = "learned"', stereo=False),
    _choice("control.learned_matrix", "pseudo_inverse", LEARNED_MATRICES, 'learn `"L"` (L-hat = B A^+) or '
            '`"pseudo_inverse"` (L-hat^+ = A B^+)', applies='interaction = "learned"', stereo=False,
            widget=Widget("Learned matrix", "choice", "control.learned_matrix: learn L or its pseudo-inverse off "
                          "line")),
    _integer("control.learned_seed", 0, "seed of the test motions", 0, 2**32 - 1, applies='interaction = "learned"',
             stereo=False),
    _number("control.broyden_alpha", 0.1, "Broyden's gain", low=0.0, low_open=True, high=1.0,
            applies='interaction = "broyden"', stereo=False,
            widget=_setup("Broyden α", "number", "Weight of each on-line update of L-hat (0 < α <= 1)", low=0.001,
                          high=1.0, step=0.01)),
    _choice("control.broyden_start", "desired", BROYDEN_STARTS, 'the starting matrix: `"desired"` (L(s*), with the '
            'depth choice) or `"learned"`', applies='interaction = "broyden"', stereo=False,
            widget=_setup("Broyden start", "choice", "The matrix the on-line estimate starts from")),
    _choice("control.inverse", "design_rank", STEREO_INVERSES, 'how L^+ is computed: `"design_rank"` inverts L at '
            "the rank it has by construction (the law's design rank), `\"plain\"` is the Moore-Penrose L^+ (every "
            "singular value above 1e-12 of the largest)", stereo=True,
            widget=_setup("L⁺ of the stereo law", "choice", "Invert L at the rank it has by construction (3 for the "
                          "stereo 2D point law), or the plain Moore-Penrose pseudo-inverse")),
    _boolean("control.as_printed", False, "the hybrid scheme with the notes' printed third rows of J_p and J_o "
             "([0 0 -1] / Z, [-Y X 0]: the derivative of ln(z_d / z_c), not of ln rho_z)",
             applies='law "2.5d" with measurement.pose = "goal_homography"', applies_to=hybrid_scheme, stereo=False,
             widget=Widget("Equations as printed", "bool", "control.as_printed: read the equations as the source "
                           "prints them (see the lesson text)")),
    _boolean("control.as_printed", False, 'read eq. (18) as printed, entry (2, 4) '
             "Fv v / Fu instead of eq. (8)'s Fv + v^2 / Fv", applies='law "point_2d_z_direct"', stereo=True,
             widget=Widget("Equations as printed", "bool", "control.as_printed: read the equations as the source "
                           "prints them (see the lesson text)")),
    _choice("control.hybrid_rotation", "euler", HYBRID_ROTATIONS, "the notes' hybrid scheme (law `\"2.5d\"` with "
            '`measurement.pose = "goal_homography"`): its rotation error, the Euler angles of R_d^c (the notes) or '
            '`"thetau"`', applies='law "2.5d" with measurement.pose = "goal_homography"', applies_to=hybrid_scheme,
            stereo=False, widget=Widget("Hybrid rotation error", "choice", "control.hybrid_rotation: the notes' "
                                        "hybrid scheme's rotation error, Euler angles or θu")),
    _integer("control.hybrid_point", 1, "the hybrid scheme's reference point, numbered from 1 (a point of the "
             "target)", 1, 100_000, applies='law "2.5d" with measurement.pose = "goal_homography"',
             applies_to=hybrid_scheme, stereo=False),
    _positive("control.hybrid_desired_depth", None, "the hybrid scheme's z_d-hat, the depth of the reference point at "
              "the goal that J_p uses", "m", upper=1000.0, default_text="the true z_d",
              applies='law "2.5d" with measurement.pose = "goal_homography"', applies_to=hybrid_scheme, stereo=False),
    # ---------------------------------------------------------------- [noise], [calibration]
    _number("noise.pixel_sigma", 0.0, "Gaussian noise on every measured pixel, image features only (a stereo rig: "
            "on each of u_l, v_l, u_r, v_r)", "pixels", low=0.0, high=100.0,
            widget=_setup("Pixel noise σ (px)", "number", low=0.0, high=100.0, step=0.1)),
    _integer("noise.seed", 0, "the generator's seed, so a run is deterministic", 0, 2**32 - 1,
             widget=Widget("Noise seed", "whole", "noise.seed: the seed of the pixel noise, 0 to 4294967295", low=0,
                           high=2**32 - 1, step=1)),
    *(_number(f"calibration.{axis}_scale", 1.0, f"the believed {axis} over the true one", low=0.1, high=10.0,
              allowed_text="from 0.1 to 10", stereo=False,
              widget=_setup(f"{axis} scale", "number", low=0.1, high=10.0, step=0.05)) for axis in ("fx", "fy")),
    *(_number(f"calibration.{axis}_offset", 0.0, f"the believed {axis} minus the true one", "pixels",
              allowed_text=f"at most ten image {size} in size", stereo=False,
              widget=_setup(f"{axis} offset (px)", "number", step=1.0))
      for axis, size in (("cx", "widths"), ("cy", "heights"))),
    *(_vector(f"calibration.{side}_misalignment_deg", [0.0] * 3, 3, _MISALIGNMENT, f"theta-u (deg) rotation of the "
              f"{side} camera about its optical centre", unit="deg", stereo=True) for side in ("left", "right")),
    *(_vector(f"calibration.{side}_focal_scale", [1.0, 1.0], 2, "[Fu, Fv] scale factors of the true focal lengths",
              f"`[Fu, Fv]` scale factors of the {side} camera's true focal lengths",
              allowed_text="each scale from 0.1 to 10", stereo=True) for side in ("left", "right")),
    *(_vector(f"calibration.{side}_principal_offset", [0.0, 0.0], 2, "[du0, dv0] pixels", f"`[du0, dv0]` shift of "
              f"the {side} camera's true principal point", allowed_text="at most the image width / height in size",
              unit="pixels", stereo=True) for side in ("left", "right")),
    _number("calibration.baseline_error", 0.0, "added to `baseline`; the true baseline must stay > 0", "m",
            stereo=True),
    # ---------------------------------------------------------------- [measurement]
    _choice("measurement.source", "projection", MEASUREMENT_SOURCES, '`"projection"`: exact projections (plus '
            '`noise.pixel_sigma`); `"image"`: the features are measured on the rendered camera image (dots at the '
            "target points), with `features.type` points, points_pixels, points_polar, points_spherical, segments "
            "or segments_normalized", stereo=False,
            widget=Widget("Feature measurement", "choice", 'measurement.source: exact projections ("projection") or '
                          'the dots found in the rendered image ("image")')),
    _choice("measurement.pose", "true", MEASURED_POSES, '`"estimated"`: PBVS and 2.5D use the pose estimated from '
            'the measured image points; `"goal_homography"` (law 2.5D, a square or a polygon of 4+ points, '
            '`source = "projection"`): the notes\' hybrid scheme, from the homography of s* and s at each sample',
            applies='law "pbvs" or "2.5d"', stereo=False,
            widget=Widget("Pose used by PBVS / 2.5D", "choice", "measurement.pose: the true pose, the pose estimated "
                          "from the image points, or the goal homography")),
    _choice("measurement.pose_method", "iterative", POSE_METHODS, '`"homography"` (coplanar points), `"dlt"` (6+ '
            'non-coplanar points), `"iterative"` (Gauss-Newton on the reprojection error), `"opencv_iterative"`, '
            "`\"opencv_ippe\"`, `\"two_points\"` (the notes' estimate of (x, y, z, alpha) from the first two points, "
            "K_s = 160, 1 ms steps over each period, for a camera parallel to a planar object)",
            applies='pose = "estimated"', stereo=False,
            widget=Widget("Pose estimation method", "choice", "measurement.pose_method: how the pose is estimated "
                          "from the image points (vsdemo/vision/pose.py)")),
    _number("measurement.image_noise", 0.0, "gray-level noise of the rendered image", "gray levels", low=0.0,
            high=100.0, applies='source = "image"', stereo=False,
            widget=Widget("Image noise σ (gray levels)", "number", "measurement.image_noise: Gaussian noise of the "
                          "rendered image, 0 to 100 gray levels", low=0.0, high=100.0, step=1.0)),
    _number("measurement.blur_sigma", 0.0, "Gaussian blur of the rendered image", "pixels", low=0.0, high=20.0,
            applies='source = "image"', stereo=False,
            widget=Widget("Image blur σ (px)", "number", "measurement.blur_sigma: Gaussian blur of the rendered "
                          "image, 0 to 20 pixels", low=0.0, high=20.0, step=0.1)),
    # ---------------------------------------------------------------- [robot]
    Key("robot.model", "string", '`"pan_tilt"`, `"scara"`, `"ur5"`, `"panda"` (files of `assets/robots/`), or the '
        "path of a URDF file (relative to the scenario file) with a frame named `flange`", default_text="required",
        stereo=False),
    _choice("robot.control", "velocity", ROBOT_CONTROLS, '`"velocity"`: resolved-velocity control, the command is '
            'the joint velocities held for dt (an ideal positioning device); `"torque"`: PD with gravity '
            "compensation on the dynamic model, the command is the joint torques", stereo=False),
    _pose("robot.eMc", "the camera in the flange frame", "the camera in the flange frame, `[tx, ty, tz, "
          "tux, tuy, tuz]` (m, deg) or a 4 x 4 rigid matrix", default_text="identity",
          applies='camera.mount = "eye_in_hand"', stereo=False),
    _pose("robot.wMo", "the target in the robot's base frame", "the target in the robot's base frame, same forms",
          default_text="required eye-in-hand", applies='camera.mount = "eye_in_hand"', stereo=False),
    _pose("robot.wMc", "the fixed camera in the robot's base frame", "the fixed camera in the robot's base frame",
          default_text="required eye-to-hand", applies='camera.mount = "eye_to_hand"', stereo=False),
    _pose("robot.eMo", "the target in the flange frame", "the target in the flange frame",
          default_text="identity", applies='camera.mount = "eye_to_hand"', stereo=False),
    Key("robot.q_start", "vector", "the start as joint positions (deg for revolute joints, m for prismatic ones), "
        "inside the limits; instead of `start.cMo`, which is otherwise reached by inverse kinematics",
        default_text="none", allowed_text="one joint position per joint", stereo=False),
    Key("robot.q_goal", "vector", "the goal as joint positions (deg, m), inside the limits; instead of `goal.cdMo`",
        default_text="none", allowed_text="one joint position per joint", stereo=False),
    Key("robot.q_seed", "vector", "where inverse kinematics starts (deg, m): picks the elbow",
        default_text="the middle of the ranges", allowed_text="one joint position per joint", stereo=False),
    _positive("robot.integration_step", 1e-3, "the RK4 step of the dynamics", "s", upper=0.01,
              applies='control = "torque"', stereo=False),
    _choice("robot.torque_update", "servo", TORQUE_UPDATES, '`"servo"` evaluates the law\'s g(q) and -D q_dot at '
            "every integration step (a joint servo's encoders) and holds e and W from one image to the next; "
            '`"sample"` holds the whole torque for dt', applies='control = "torque"', stereo=False,
            widget=Widget("Torque update", "choice", 'robot.torque_update: the joint terms of the torque law every '
                          'integration step ("servo") or held for the period ("sample"); robot.control = "torque" '
                          "only")),
    # ---------------------------------------------------------------- [target_motion]
    Key("target_motion.kind", "choice", '`"constant"` (a constant twist), `"sinusoid"` (a translation along an '
        'axis), `"circle"` (a translation on a circle about an axis through the start position)',
        choices=TARGET_MOTIONS, default_text="required", stereo=False),
    _number("target_motion.start_time", 0.0, "when the target starts moving", "s", low=0.0, stereo=False),
    _vector("target_motion.velocity", None, 6, "the target's twist in the world: vx, vy, vz (m/s), wx, wy, wz (deg/s)",
            "`[vx, vy, vz, wx, wy, wz]`, m/s and deg/s, world frame", default_text='required with `"constant"`',
            applies='kind = "constant"', stereo=False),
    _vector("target_motion.axis", None, 3, "[x, y, z]", '`"sinusoid"`: the direction; `"circle"`: the circle\'s '
            "axis", default_text='[1, 0, 0] (`"sinusoid"`), [0, 0, 1] (`"circle"`)',
            applies='kind = "sinusoid" or "circle"', stereo=False),
    _positive("target_motion.amplitude", None, "the sinusoid's amplitude", "m", upper=100.0,
              default_text='required with `"sinusoid"`', applies='kind = "sinusoid"', stereo=False),
    _positive("target_motion.radius", None, "the circle's radius", "m", upper=100.0,
              default_text='required with `"circle"`', applies='kind = "circle"', stereo=False),
    _positive("target_motion.period", None, "the motion's period", "s", default_text='required with `"sinusoid"`, '
              '`"circle"`', applies='kind = "sinusoid" or "circle"', stereo=False),
    # ---------------------------------------------------------------- [planning]
    _choice("planning.kind", "helix", PLANNINGS, "the planned reference", stereo=False),
    _positive("planning.duration", 10.0, "t_f of the quintic, within the run (max_iterations x dt)",
              "s, the quintic time law's t_f", upper=1e4, stereo=False),
    _choice("planning.modification", "auto", HELIX_MODIFICATIONS, '`"mirror"`: the helix mirrored about the plane of '
            "its chord (the paper's first modification); `\"reverse\"`: turn the other way, 2 pi - theta (the "
            'second); `"mirror+reverse"`; `"auto"`: the first of these whose image path stays in view, checked off '
            "line", stereo=False,
            widget=Widget("Helix modification", "choice", "planning.modification: the planned helix as is, mirrored, "
                          "reversed, or the first that stays in view")),
    _vector("planning.auxiliary", [0.05, 0.0, 0.0, 0.0, 0.0, 0.0], 6, "the auxiliary view's offset from the start "
            "camera, [tx, ty, tz, tux, tuy, tuz] m, deg", "the auxiliary view's offset from the start camera (m, "
            "deg); it must translate", unit="m, deg", stereo=False),
    # ---------------------------------------------------------------- [secondary]
    _choice("secondary.kind", "trajectory", TASK_SECONDARY_KINDS, '`"trajectory"` follows the camera twist '
            "`velocity` (mapped to the joints by J^+ on a robot), and the run lasts `max_iterations`; "
            '`"joint_limits"` (a robot) descends the gradient of Liégeois\' cost ½ Σ ((q_i - q̄_i) / Δq_i)², and '
            "the run converges with the main task", stereo=False),
    _integer("secondary.start_iteration", 0, "the step at which the secondary task starts, below "
             "`control.max_iterations`", 0, 1_000_000, stereo=False),
    _vector("secondary.velocity", None, 6, "the camera twist to follow: vx, vy, vz (m/s), wx, wy, wz (deg/s)",
            "`[vx, vy, vz, wx, wy, wz]`, m/s and deg/s, camera frame", default_text='required with `"trajectory"`',
            applies='kind = "trajectory"', stereo=False),
    _positive("secondary.gain", 1.0, "the secondary task's gain", "1/s", upper=100.0, stereo=False),
    _choice("secondary.kind", "circle", SECONDARY_KINDS, "the study's circular translation, or none",
            default_text='`"circle"` (when the table is present)', stereo=True),
    _integer("secondary.start_iteration", stereo.PAPER_POSITIONING_ITERATIONS, "the step at which the secondary task "
             "starts (at least one positioning step), below `control.max_iterations`", 1, 1_000_000, stereo=True),
    _positive("secondary.amplitude", stereo.PAPER_AMPLITUDE, "A", "m", upper=100.0, stereo=True),
    _number("secondary.omega_deg", math.degrees(stereo.PAPER_OMEGA), "ω (36 = π/5 rad/s)", "deg/s", low=-3600.0,
            high=3600.0, check=lambda v: 0 < abs(v) <= 3600, allowed_text="non-zero and at most 3600 in size",
            stereo=True),
    _positive("secondary.gain", stereo.PAPER_SECONDARY_GAIN, "the secondary task's gain", "1/s", upper=100.0,
              stereo=True),
    # ---------------------------------------------------------------- [lesson]
    Key("lesson.summary", "string", "one line", default=""),
    Key("lesson.text", "string", "markdown", default=""),
    Key("lesson.observe", "list", "a list of strings: what to observe", default=[]),
    Key("lesson.show", "list", 'a list: `"epipolar"` draws the epipolar geometry of the goal and the current view in '
        'the app, `"homography"` the candidate decompositions of their homography as ghost cameras, '
        '`"triangulation"` the target\'s points triangulated from the two views with 0.5 px of noise, and their '
        "rays; all need a target of points, the homography a planar one, and an eye-in-hand pinhole camera; "
        '`"virtual_link"` opens the lesson with the goal\'s virtual link drawn; `"calibration_study"` adds the '
        "calibration lesson's study to the run's figures (ten seeded views of a checkerboard calibrated in closed "
        "form and refined, against the camera's true K: vsdemo.vision.calibration.lesson_study)", default=[],
        choices=LESSON_VIEWS + LESSON_DRAWINGS + LESSON_STUDIES),
    Key("lesson.expect", "table", "what the lesson's text promises, checked by the test suite",
        default_text="none"),
    _choice("lesson.expect.stop_reason", None, STOP_REASONS, "the reason the run stops", default_text="not checked"),
    _integer("lesson.expect.iterations", None, "the iterations the run takes", 0, 1_000_000,
             default_text="not checked"),
    _boolean("lesson.expect.local_minimum", None, "does the run end in a local minimum?", default_text="not checked"),
    Key("lesson.variants", "list", "`[[lesson.variants]]`: named versions of the lesson's run, which the app's "
        "Compare offers and `Scenario.variant(name)` builds (the SCARA lesson's schemes A to D)", default=[]),
    Key("lesson.variants.name", "string", "the variant's name, distinct", default_text="required"),
    Key("lesson.variants.label", "string", "the variant's label in the app", default_text="required"),
    Key("lesson.variants.set", "table", "a table of dotted keys and their values", default_text="none"),
    Key("lesson.variants.unset", "list", "a list of dotted keys to remove", default=[]),
    Key("lesson.basin", "table", "the convergence basin the app's Basin tab opens with; robot lessons get no map",
        default_text="the tab's defaults"),
    Key("lesson.basin.x", "choice", "the start parameter on the map's X axis (m, deg)", default_text="required",
        choices=tuple(f"start.cMo[{i}]" for i in range(6))),
    Key("lesson.basin.x_range", "list", "`[from, to]`, two finite increasing numbers", default_text="a range centred "
        "on the start: ±0.1 m, ±50 % of the distance, ±30° about x and y, ±90° of roll", unit="m or deg"),
    _integer("lesson.basin.x_count", 41, "the number of values along X", 1, 201),
    Key("lesson.basin.y", "choice", "the start parameter on the map's Y axis (m, deg)", default_text="none (a "
        "one-key map)", choices=tuple(f"start.cMo[{i}]" for i in range(6))),
    Key("lesson.basin.y_range", "list", "`[from, to]`, as `x_range`", default_text="as x_range", unit="m or deg"),
    _integer("lesson.basin.y_count", 41, "the number of values along Y", 1, 201),
    Key("lesson.basin.set", "table", "a table of dotted keys added to the lesson's settings for the sweep, e.g. "
        '`{ "control.stop_out_of_view" = true }`', default_text="none"),
    _boolean("lesson.basin.open", False, "true computes the map as soon as the lesson opens"),
    Key("lesson.controls", "list", "the scenario keys the app offers in the lesson's *This lesson* folder, in order "
        '(a list of distinct keys): those the app shows ("app:" above; `camera.model` offers `"pinhole"`, which '
        'drops `camera.xi`, and `"unified"`), `camera.extrinsic_error_deg` eye-to-hand only; the keys of the Setup '
        "folder are named rather than repeated. Any other key is refused with its close matches "
        "(`vsdemo.scenario.LESSON_CONTROL_KEYS`). `tests/test_lesson_controls.py` checks "
        "that every key a lesson's text or \"what to observe\" names is a control, a Setup widget or set by a "
        "variant", default=[]),
)

#: each key's entries: one, or a single camera's and a stereo rig's
_BY_KEY: dict[str, list[Key]] = {key: [e for e in KEYS if e.key == key] for key in dict.fromkeys(e.key for e in KEYS)}


def spec(key: str, stereo: bool = False) -> Key:
    """The entry of ``key``, the stereo rig's when ``stereo`` and the key has one for each camera kind."""
    entries = _BY_KEY[key]
    if len(entries) == 1:
        return entries[0]
    return next(e for e in entries if e.stereo in (None, stereo))


def read_by(key: str, stereo: bool) -> bool:
    """Does a single camera (``stereo`` False) or a stereo rig (True) read ``key``?"""
    return key in _BY_KEY and any(e.stereo in (None, stereo) for e in _BY_KEY[key])


def app_shows(key: str, stereo: bool) -> bool:
    """Does the web app show ``key``'s widget for a single camera (``stereo`` False) or a stereo rig (its entry
    for that camera has a widget)?"""
    return any(e.widget is not None and e.stereo in (None, stereo) for e in _BY_KEY.get(key, ()))


def keys(section: str | None = None, stereo: bool | None = None) -> Iterator[Key]:
    """The entries of one table (``"control"``; all when None), of a camera kind's (``stereo``; all when None)."""
    return (e for e in KEYS if (section is None or e.section == section)
            and (stereo is None or e.stereo in (None, stereo)))


#: the keys a lesson may offer on the app's page ([lesson] controls): the Setup folder's first, then those of
#: the "This lesson" folder
LESSON_CONTROL_KEYS = tuple(dict.fromkeys(
    [e.key for e in KEYS if e.widget is not None and e.widget.setup]
    + [e.key for e in KEYS if e.widget is not None and not e.widget.setup]))


def as_json(entry: Key) -> dict[str, Any]:
    """One entry as ``vsdemo keys --json`` prints it."""
    return {"key": entry.key, "type": entry.type, "default": entry.default, "default_text": entry.default_words,
            "allowed": entry.allowed, "unit": entry.unit, "applies": entry.applies,
            "camera": {None: "any", False: "single", True: "stereo"}[entry.stereo], "help": entry.help,
            **({"low": entry.low, "low_open": entry.low_open} if entry.low is not None else {}),
            **({"high": entry.high, "high_open": entry.high_open} if entry.high is not None else {}),
            **({"choices": list(entry.choices)} if entry.choices else {}),
            **({"widget": {"label": entry.widget.label, "kind": entry.widget.kind, "low": entry.widget.low,
                           "high": entry.widget.high, "step": entry.widget.step}} if entry.widget else {})}


def text() -> str:
    """Every key as ``vsdemo keys`` prints it: a block per key, grouped by table (a stereo rig's own keys
    after the table's), as README's tables are."""
    lines: list[str] = []
    for section, stereo in README_TABLES:
        lines += [""] if lines else []
        lines.append((f"[{section}]" if section else "(top level)") + (" (stereo rig)" if stereo else ""))
        for entry in _table(section, stereo):
            allowed = entry.allowed + (f" ({entry.unit})" if entry.unit else "")
            lines.append(f"  {entry.key}  {entry.type}, default {entry.default_words}"
                         + (f"; allowed: {allowed}" if entry.allowed else f" ({entry.unit})" if entry.unit else ""))
            if entry.applies:
                lines.append(f"      applies: {entry.applies}")
            if entry.widget is not None:
                lines.append(f"      app: {_app(entry.widget)}")
            lines.append(f"      {entry.help}")
    return "\n".join(lines) + "\n"


def _table(section: str, stereo: bool) -> Iterator[Key]:
    """The entries of one table: a single camera's and both cameras' (``stereo`` False), or a stereo rig's own."""
    return (e for e in KEYS if e.section == section and (e.stereo is True) == stereo)


def _app(widget: Widget) -> str:
    """Where the web app shows a key: its widget's label and folder."""
    return f"{widget.label}, {'Setup folder' if widget.setup else 'This lesson folder'}"


def _cell(text: str) -> str:
    """Text in a Markdown table cell (a ``|`` escaped)."""
    return text.replace("|", "\\|")


def markdown(section: str, stereo: bool = False) -> str:
    """The README table of one table's keys (a single camera's, or a stereo rig's own with ``stereo``):
    key, default, allowed (with the unit), when it applies, what it is."""
    rows = ["| key | default | allowed | applies | what it is |", "|---|---|---|---|---|"]
    for entry in _table(section, stereo):
        default = entry.default_text or f"`{entry.default_words}`"
        allowed = (", ".join(f'`"{c}"`' for c in entry.choices) if entry.choices and not entry.allowed_text
                   else entry.allowed or entry.type) + (f" ({entry.unit})" if entry.unit else "")
        what = entry.help + (f" (app: {_app(entry.widget)})" if entry.widget is not None else "")
        rows.append(f"| `{entry.name}` | {_cell(default)} | {_cell(allowed)} | {_cell(entry.applies)} | "
                    f"{_cell(what)} |")
    return "\n".join(rows)


#: the tables of README's scenario reference, in their order: (table, a stereo rig's own keys)
README_TABLES = tuple(dict.fromkeys((e.section, e.stereo is True) for e in KEYS))


#: the markers of a table's block in README: its name, and the end
_BEGIN, _END = "<!-- scenario-keys:begin {} -->", "<!-- scenario-keys:end -->"


def _block_name(section: str, stereo: bool) -> str:
    """The name of a table's block in README ("control", "stereo control", "title" for the top level)."""
    return ("stereo " if stereo else "") + (section or "title")


def readme_blocks() -> str:
    """Every README table between its markers, as ``vsdemo keys --markdown`` prints them."""
    return "".join(f"{_BEGIN.format(_block_name(*table))}\n{markdown(*table)}\n{_END}\n\n" for table in README_TABLES)


def update_readme(readme: str) -> str:
    """README's text with every table between ``<!-- scenario-keys:begin NAME -->`` and
    ``<!-- scenario-keys:end -->`` made anew from ``KEYS`` (NAME: the table, "stereo control" for a stereo
    rig's own keys). A table of ``README_TABLES`` without its markers is a ValueError."""
    for table in README_TABLES:
        begin = _BEGIN.format(_block_name(*table))
        start = readme.find(begin)
        if start < 0:
            raise ValueError(f"README has no {begin}")
        end = readme.index(_END, start)
        readme = readme[:start] + f"{begin}\n{markdown(*table)}\n" + readme[end:]
    return readme
