"""A lesson's own controls ([lesson] controls): the one table of their widgets, and their values.

A lesson names the scenario keys its text asks the student to change
(``controls = ["measurement.image_noise", "start.cMo"]``); the panel shows
each one in its "This lesson" folder as the widget ``CONTROLS`` describes: a
number with its unit and the range the core accepts, a dropdown of the values
the core allows (those the lesson's scenario accepts, ``options_for``), a
checkbox, or for a pose the boxes x, y, z (m) and θu x, y, z (deg). A key that
the Setup folder already shows (``SETUP``: the gain, the law, L-hat, ...) gets
no second widget: the folder names the Setup widget to use.

What a control's widget holds reaches the run as an override of the lesson's
scenario, only when it differs from the lesson's own value (``overrides``), so
an untouched control never writes a key the lesson leaves out.

>>> from vsdemo.lessons import load_lesson
>>> s = load_lesson("omnidirectional-camera")
>>> value_in(s, "camera.model")
'unified'
>>> overrides(s, (("camera.model", "pinhole"),))
{'camera.model': 'pinhole', 'camera.xi': None}
>>> overrides(s, (("camera.model", "unified"),))
{}
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

from ..scenario import (CAMERA_MODELS, HELIX_MODIFICATIONS, HYBRID_ROTATIONS, LEARNED_MATRICES, LESSON_CONTROL_KEYS,
                        MEASURED_POSES, MEASUREMENT_SOURCES, PBVS_ROTATIONS, PBVS_TRANSLATIONS, POSE_METHODS,
                        TORQUE_UPDATES, TRACKINGS, PlanningConfig, Scenario, ScenarioError)

#: widget kinds: a number, a whole number, a dropdown, a checkbox, a pose [tx, ty, tz, tux, tuy, tuz] (m, deg),
#: three angles (theta-u, deg)
KINDS = ("number", "whole", "choice", "bool", "pose", "angles")
#: a pose's boxes: the widest translation (m) and theta-u component (deg) they take, and their steps
POSE_REACH_M, POSE_ANGLE_DEG = 10.0, 360.0
POSE_STEP_M, POSE_STEP_DEG = 0.01, 1.0
#: the control whose boxes show the run's start (a dragged start too) and set it as a drag does
START_KEY = "start.cMo"


@dataclass(frozen=True)
class Control:
    """One key's widget: its label (with its unit), the range the core accepts (``low``..``high``, ``step``)
    or its options, and what else a value changes."""

    key: str
    label: str
    kind: str
    hint: str
    low: float | None = None
    high: float | None = None
    step: float | None = None
    options: tuple[str, ...] = ()
    #: choice values that remove other keys of the lesson (camera.model "pinhole" takes no camera.xi)
    unsets: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    #: keys removed whenever this one is written (a robot's goal joints give way to a goal pose)
    replaces: tuple[str, ...] = ()


def _pose(key: str, label: str, what: str, replaces: tuple[str, ...] = ()) -> Control:
    """A pose's two boxes, "<label> x, y, z (m)" and "<label> θu x, y, z (deg)" (``POSE_REACH_M``, ...)."""
    return Control(key, label, "pose", f"{key}: {what}, [x, y, z] in m (within ±{POSE_REACH_M:g}) and θu "
                   f"[x, y, z] in degrees (within ±{POSE_ANGLE_DEG:g})", replaces=replaces)


#: every key a lesson can offer with a widget of its own (the ranges are those scenario.py checks)
CONTROLS: dict[str, Control] = {c.key: c for c in (
    _pose(START_KEY, "Start", "the target in the start camera's frame (as dragging the start camera sets it)"),
    _pose("goal.cdMo", "Goal", "the target in the goal camera's frame", ("robot.q_goal",)),
    Control("camera.model", "Camera model", "choice",
            'camera.model: "pinhole", or "unified" (omnidirectional, mirror parameter camera.xi); a pinhole '
            "camera takes no camera.xi", options=tuple(m for m in CAMERA_MODELS if m != "stereo"),
            unsets={"pinhole": ("camera.xi",)}),
    Control("camera.extrinsic_error_deg", "Extrinsic error θu (deg)", "angles",
            "camera.extrinsic_error_deg: the error of the camera orientation the controller believes in (eye-to-hand), "
            "θu [x, y, z] in degrees, each within ±180", low=-180.0, high=180.0, step=5.0),
    Control("control.continuous", "Continuous start (v = 0 at t = 0)", "bool",
            "control.continuous: add λ e(0) exp(-μ t) to the law, so the velocity starts from zero"),
    Control("control.mu", "μ of the continuous start (1/s)", "number",
            "control.mu: the decay rate of the continuous start's correction, > 0 and <= 1000 1/s",
            low=0.1, high=1000.0, step=0.5),
    Control("control.stop_out_of_view", "Stop when a point leaves the image", "bool",
            "control.stop_out_of_view: end the run (out_of_view) as soon as a feature leaves the image"),
    Control("control.max_iterations", "Max iterations", "whole",
            "control.max_iterations: the run stops after this many steps, 1 to 1000000",
            low=1, high=1_000_000, step=1),
    Control("control.tolerance", "Tolerance on ||e||", "number",
            "control.tolerance: the run converges when ||s - s*|| is below it, > 0", low=1e-9, high=1.0, step=1e-5),
    Control("control.pbvs_translation", "PBVS translation", "choice",
            "control.pbvs_translation: the camera position in the goal frame (cdtc) or the target's in the camera "
            "frame (cto)", options=PBVS_TRANSLATIONS),
    Control("control.pbvs_rotation", "PBVS rotation", "choice",
            "control.pbvs_rotation: θu of cdRc or cRcd, or their Euler angles", options=PBVS_ROTATIONS),
    Control("control.hybrid_rotation", "Hybrid rotation error", "choice",
            "control.hybrid_rotation: the notes' hybrid scheme's rotation error, Euler angles or θu",
            options=HYBRID_ROTATIONS),
    Control("control.as_printed", "Equations as printed", "bool",
            "control.as_printed: read the equations as the source prints them (see the lesson text)"),
    Control("control.tracking", "Tracking of a moving target", "choice",
            "control.tracking: the estimate of ∂e/∂t the law subtracts", options=TRACKINGS),
    Control("control.learned_matrix", "Learned matrix", "choice",
            "control.learned_matrix: learn L or its pseudo-inverse off line", options=LEARNED_MATRICES),
    Control("noise.seed", "Noise seed", "whole", "noise.seed: the seed of the pixel noise, 0 to 4294967295",
            low=0, high=2**32 - 1, step=1),
    Control("measurement.source", "Feature measurement", "choice",
            'measurement.source: exact projections ("projection") or the dots found in the rendered image '
            '("image")', options=MEASUREMENT_SOURCES),
    Control("measurement.pose", "Pose used by PBVS / 2.5D", "choice",
            "measurement.pose: the true pose, the pose estimated from the image points, or the goal homography",
            options=MEASURED_POSES),
    Control("measurement.pose_method", "Pose estimation method", "choice",
            "measurement.pose_method: how the pose is estimated from the image points (vsdemo/vision/pose.py)",
            options=POSE_METHODS),
    Control("measurement.image_noise", "Image noise σ (gray levels)", "number",
            "measurement.image_noise: Gaussian noise of the rendered image, 0 to 100 gray levels",
            low=0.0, high=100.0, step=1.0),
    Control("measurement.blur_sigma", "Image blur σ (px)", "number",
            "measurement.blur_sigma: Gaussian blur of the rendered image, 0 to 20 pixels", low=0.0, high=20.0,
            step=0.1),
    Control("planning.modification", "Helix modification", "choice",
            "planning.modification: the planned helix as is, mirrored, reversed, or the first that stays in view",
            options=HELIX_MODIFICATIONS),
    Control("robot.torque_update", "Torque update", "choice",
            'robot.torque_update: the joint terms of the torque law every integration step ("servo") or held for '
            'the period ("sample"); robot.control = "torque" only', options=TORQUE_UPDATES),
)}

#: the keys the Setup folder shows, and the label of its widget (a lesson's controls point to it)
SETUP: dict[str, str] = {
    "features.type": "Features", "control.law": "Law", "control.interaction": "L-hat",
    "control.learned_samples": "Test motions N", "control.broyden_alpha": "Broyden α",
    "control.broyden_start": "Broyden start", "control.depth": "Depth Z-hat", "control.depth_value": "Depth value (m)",
    "control.gain": "Gain λ (1/s)", "control.adaptive_gain": "Gain type", "control.adaptive_gain.at_zero": "λ(0) (1/s)",
    "control.adaptive_gain.at_infinity": "λ(∞) (1/s)", "control.adaptive_gain.slope_at_zero": "Slope λ'(0)",
    "control.dt": "dt (s)", "control.inverse": "L⁺ of the stereo law", "noise.pixel_sigma": "Pixel noise σ (px)",
    "calibration.fx_scale": "fx scale", "calibration.fy_scale": "fy scale", "calibration.cx_offset": "cx offset (px)",
    "calibration.cy_offset": "cy offset (px)",
}

if set(CONTROLS) | set(SETUP) != set(LESSON_CONTROL_KEYS) or set(CONTROLS) & set(SETUP):
    raise RuntimeError("lesson_controls: CONTROLS and SETUP must share out scenario.LESSON_CONTROL_KEYS")


def own_controls(scenario: Scenario) -> tuple[Control, ...]:
    """The lesson's controls that get a widget of their own (the others are Setup's), in the lesson's order."""
    return tuple(CONTROLS[key] for key in scenario.lesson.controls if key in CONTROLS)


def setup_labels(scenario: Scenario) -> tuple[str, ...]:
    """The labels of the Setup widgets the lesson's controls name."""
    return tuple(dict.fromkeys(SETUP[key] for key in scenario.lesson.controls if key in SETUP))


def value_in(scenario: Scenario, key: str) -> Any:
    """The value of control ``key`` in a scenario, as the core read it (a default when the file leaves it out);
    a pose or angles as a tuple of floats."""
    section, name = key.split(".", 1)
    if key == "start.cMo":
        return tuple(float(v) for v in scenario.start)
    if key == "goal.cdMo":
        return tuple(float(v) for v in scenario.goal)
    if key == "camera.model":
        return "stereo" if scenario.stereo is not None else scenario.camera.model
    if key == "camera.extrinsic_error_deg":
        return tuple(float(v) for v in scenario.extrinsic_error_deg)
    if section == "robot":  # robot.torque_update: without a robot, the default of [robot]
        return getattr(scenario.robot, name) if scenario.robot is not None else TORQUE_UPDATES[0]
    if section == "planning":
        return getattr(scenario.planning or PlanningConfig(), name)
    return getattr(getattr(scenario, section), name)


def _present(raw: Mapping[str, Any], dotted: str) -> bool:
    node: Any = raw
    for part in dotted.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return False
        node = node[part]
    return True


def overrides(base: Scenario, values: tuple[tuple[str, Any], ...]) -> dict[str, Any]:
    """The ``{"section.key": value}`` changes that put the controls' ``values`` into ``base`` (only those that
    differ from its own), with the keys they remove (None) where ``base`` has them."""
    changes: dict[str, Any] = {}
    removed: list[str] = []
    for key, value in values:
        if value == value_in(base, key):
            continue
        control = CONTROLS[key]
        changes[key] = list(value) if isinstance(value, tuple) else value
        removed += [*control.replaces, *control.unsets.get(value, ())]
    changes.update({key: None for key in removed if _present(base.raw, key)})
    return changes


def options_for(base: Scenario, control: Control) -> tuple[str, ...]:
    """The options of a choice that ``base`` accepts (the core's checks decide: pose_method "dlt" needs six
    non-coplanar points, camera.model "unified" a mirror parameter); the lesson's own value always."""
    own = value_in(base, control.key)
    accepted = []
    for option in control.options:
        try:
            if option != own:
                base.with_overrides(overrides(base, ((control.key, option),)))
        except ScenarioError:
            continue
        accepted.append(option)
    return tuple(accepted) if own in accepted else (own, *accepted)
