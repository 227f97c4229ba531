"""A lesson's own controls ([lesson] controls): their widgets, from the key table, and their values.

A lesson names the scenario keys its text asks the student to change
(``controls = ["measurement.image_noise", "start.cMo"]``); the panel shows
each one in its "This lesson" folder as the widget ``CONTROLS`` describes (the
widget of the key's entry in ``vsdemo/scenario_keys.py``): a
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

from ..robots.registry import rig_setup
from ..scenario import Scenario, ScenarioError
from ..scenario_keys import KEYS, LESSON_CONTROL_KEYS, WIDGET_KINDS, Key, spec

#: the widget kinds (a number, a whole number, a dropdown, a checkbox, a pose, three angles)
KINDS = WIDGET_KINDS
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


def _control(entry: Key) -> Control:
    """A key's "This lesson" widget from its entry in the key table; a pose's hint says its boxes' reach."""
    w = entry.widget
    hint = w.hint if w.kind != "pose" else (f"{w.hint}, [x, y, z] in m (within ±{POSE_REACH_M:g}) and θu [x, y, z] "
                                            f"in degrees (within ±{POSE_ANGLE_DEG:g})")
    return Control(entry.key, w.label, w.kind, hint, w.low, w.high, w.step,
                   entry.choices if w.options is None else w.options, w.unsets, w.replaces)


#: every key a lesson can offer with a widget of its own (the key table's widgets outside the Setup folder)
CONTROLS: dict[str, Control] = {e.key: _control(e) for e in KEYS if e.widget is not None and not e.widget.setup}

#: the keys the Setup folder shows, and the label of its widget (a lesson's controls point to it)
SETUP: dict[str, str] = {e.key: e.widget.label for e in KEYS if e.widget is not None and e.widget.setup}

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
        return "stereo" if rig_setup(scenario) is not None else scenario.camera.model
    if key == "camera.extrinsic_error_deg":
        return tuple(float(v) for v in scenario.extrinsic_error_deg)
    settings = getattr(scenario, section)  # None for a table the scenario leaves out: [robot], [planning]
    return spec(key).default if settings is None else getattr(settings, name)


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
