"""Lessons say which controls they need ([lesson] controls, issue 14): every scenario key a lesson's text or its
"what to observe" items ask the student to change is on the page (a Setup widget, one of the lesson's own
controls, or set by one of its variants), and every control of every lesson, set through the app, re-simulates.
"""

from __future__ import annotations

import math
import re
import sys
from pathlib import Path

import numpy as np
import pytest

from vsdemo.app import App
from vsdemo.app.lesson_controls import (CONTROLS, KINDS, POSE_REACH_M, SETUP, START_KEY, options_for, overrides,
                                        own_controls, value_in)
from vsdemo.app.panel import COMPARISONS, STEREO_COMPARISONS
from vsdemo.lessons import find_lesson, load_lesson
from vsdemo.scenario import LESSON_CONTROL_KEYS, ScenarioError
from vsdemo.views import goal_camera_pose

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_app import free_port, open_tab, wait_for  # noqa: E402

pytestmark = pytest.mark.filterwarnings("ignore:Queued a .* on a closed connection")
LESSONS = sorted(p.stem for p in (Path(__file__).resolve().parent.parent / "lessons").glob("*.toml"))
SECTIONS = ("camera", "target", "start", "goal", "features", "control", "noise", "calibration", "measurement",
            "planning", "secondary", "robot", "target_motion")

#: the keys each lesson's "what to observe" items ask the student to change, read from the items (those named
#: in a pattern, `section.key` or "Set section.key = ...", are found by ``named_keys`` as well)
NEEDS: dict[str, set[str]] = {
    "adaptive-gain": {"control.continuous"},
    "arm-joint-limits": set(),
    "broyden": {"control.interaction", "noise.pixel_sigma"},
    "calibration": {"control.law", "measurement.pose", "calibration.fx_scale", "calibration.fy_scale",
                    "calibration.cx_offset", "calibration.cy_offset"},
    "cylinder": set(),
    "ellipse-circle": {"goal.cdMo"},
    "ellipse-sphere": set(),
    "epipolar-geometry": {"start.cMo"},
    "eye-to-hand": {"camera.extrinsic_error_deg"},
    "gaze-tracking": {"control.tracking"},
    "helical-path-planning": set(),
    "homography-decomposition": set(),
    "hybrid-homography": {"control.law", "control.as_printed"},
    "ibvs-four-points": {"control.gain"},
    "ibvs-on-measured-features": {"measurement.image_noise", "measurement.source"},
    "image-processing-chain": set(),
    "lines": set(),
    "local-minimum": {"control.interaction"},
    "moments": {"start.cMo"},
    "omnidirectional-camera": {"camera.model"},
    "pan-tilt": {"control.gain"},
    "pbvs-vs-ibvs": {"control.law"},
    "points-vs-moments": {"features.type"},
    "polar-points": {"features.type"},
    "pose-from-four-points": {"measurement.pose_method", "noise.pixel_sigma"},
    "rotation-180": {"control.interaction", "control.law"},
    "rotation-180-lines": {"features.type"},
    "scara-four-schemes": {"control.law", "robot.control"},
    "segments": {"features.type"},
    "spherical-points": {"start.cMo"},
    "stereo-seven-laws": {"control.law"},
    "tracking-moving-target": {"control.tracking", "noise.pixel_sigma"},
    "trajectory-following": set(),
    "triangulation": {"start.cMo"},
    "virtual-links": {"target.kind"},
    "wrong-depth": {"control.depth", "control.depth_value"},
}
#: the keys an item asks Compare to change: the second run must be one of the lesson's variants setting it, or
#: a comparison the panel always offers
COMPARED: dict[str, set[str]] = {
    "arm-joint-limits": {"secondary.kind"},
    "helical-path-planning": {"planning"},  # plain IBVS: the variant without the plan
    "hybrid-homography": {"control.law"},
    "points-vs-moments": {"features.type"},
    "rotation-180-lines": {"features.type"},
    "scara-four-schemes": {"control.law", "robot.control"},
    "stereo-seven-laws": {"control.law"},
    "tracking-moving-target": {"control.tracking"},
    "virtual-links": {"target.kind"},
}
#: lessons opened through a page link in the app test: the measured-image lesson's own run takes ~10 s here;
#: with 20 gray levels of noise it stops after 34 iterations (the run its text describes)
OPENED_WITH = {"ibvs-on-measured-features": "set=measurement.image_noise%3D20"}


def named_keys(text: str) -> set[str]:
    """Scenario keys a text names: in backquotes (`control.gain`, `control.gain = 1`), or set in words
    (Set measurement.image_noise = 20)."""
    found = set()
    for quoted in re.findall(r"`([^`]+)`", text):
        found.update(re.findall(r"(?<![\w.])([a-z_]+\.[a-z_]+)(?![\w.(])", quoted))
    found.update(re.findall(r"(?<![\w.])([a-z_]+\.[a-z_]+)\s*=", text))
    return {key for key in found if key.split(".")[0] in SECTIONS}


def variant_keys(scenario) -> set[str]:
    return {key for _, changes in scenario.lesson.variants.values() for key in changes}


def test_every_lesson_is_reviewed_here():
    assert set(NEEDS) == set(LESSONS), "add the keys a new lesson's observe items need to NEEDS"


@pytest.mark.parametrize("name", LESSONS)
def test_every_key_a_lesson_names_is_on_its_page(name):
    scenario = load_lesson(name)
    lesson = scenario.lesson
    named = named_keys(lesson.text + "\n" + "\n".join(lesson.observe)) | NEEDS[name]
    on_page = set(SETUP) | set(lesson.controls) | variant_keys(scenario)
    assert named <= on_page, f"{name} names {sorted(named - on_page)}: add them to its [lesson] controls"
    # a key the lesson's own run uses (not a Setup key) is a control with a widget, not only a variant's
    for key in NEEDS[name] - set(SETUP) - variant_keys(scenario):
        assert key in CONTROLS and key in lesson.controls, (name, key)
    compared = {key for key, _ in {**COMPARISONS, **STEREO_COMPARISONS}.values()}
    assert COMPARED.get(name, set()) <= variant_keys(scenario) | compared, name


def test_the_named_keys_pattern_finds_keys_and_leaves_file_names():
    text = ("Set `control.stop_out_of_view = true`, see `vsdemo.vision.calibration` and `assets/robots/scara.urdf`;"
            " Set measurement.image_noise = 20 (`lessons/pbvs-vs-ibvs.toml`).")
    assert named_keys(text) == {"control.stop_out_of_view", "measurement.image_noise"}


def test_the_control_table_and_the_setup_keys_share_out_the_keys_a_lesson_may_name():
    assert set(CONTROLS) | set(SETUP) == set(LESSON_CONTROL_KEYS) and not set(CONTROLS) & set(SETUP)
    for control in CONTROLS.values():
        assert control.kind in KINDS and control.label and control.key in control.hint, control.key
        if control.kind == "choice":
            assert control.options, control.key
        if control.kind in ("number", "whole", "angles"):
            assert control.low < control.high and control.step > 0, control.key


#: key -> a lesson whose scenario takes the key, where the widget's range is checked against the core
RANGE_CASES = {
    "measurement.image_noise": "image-processing-chain", "measurement.blur_sigma": "image-processing-chain",
    "control.mu": "adaptive-gain", "control.max_iterations": "ibvs-four-points",
    "control.tolerance": "ibvs-four-points", "noise.seed": "ibvs-four-points",
    "camera.extrinsic_error_deg": "eye-to-hand",
}
#: keys whose widget range is exactly the core's: one step beyond either end is refused
EXACT_RANGES = ("measurement.image_noise", "measurement.blur_sigma", "control.max_iterations", "noise.seed")


@pytest.mark.parametrize("key", sorted(k for k, c in CONTROLS.items() if c.kind in ("number", "whole", "angles")))
def test_a_number_controls_range_is_one_the_core_accepts(key):
    control, scenario = CONTROLS[key], load_lesson(RANGE_CASES[key])

    def as_value(v: float):
        return [v, v, v] if control.kind == "angles" else int(v) if control.kind == "whole" else v

    for end in (control.low, control.high):
        assert value_in(scenario.with_overrides({key: as_value(end)}), key) == pytest.approx(as_value(end))
    if key in EXACT_RANGES:
        for beyond in (control.low - control.step, control.high + control.step):
            with pytest.raises(ScenarioError, match=re.escape(key)):
                scenario.with_overrides({key: as_value(beyond)})


def test_choice_options_are_those_the_lessons_scenario_accepts():
    pose = load_lesson("pose-from-four-points")
    methods = options_for(pose, CONTROLS["measurement.pose_method"])
    assert "dlt" not in methods and {"homography", "iterative", "opencv_ippe"} <= set(methods)  # a plane: no DLT
    omni = load_lesson("omnidirectional-camera")
    assert options_for(omni, CONTROLS["camera.model"]) == ("pinhole", "unified")
    pinhole = omni.with_overrides(overrides(omni, (("camera.model", "pinhole"),)))  # the pinhole takes no xi
    assert pinhole.camera.model == "pinhole" and "xi" not in pinhole.raw["camera"]
    assert overrides(omni, (("camera.model", "unified"),)) == {}  # the lesson's own value writes nothing


def another_value(control, widgets):
    """A value the widget offers other than the one it holds."""
    widget = widgets[0]
    if control.kind == "choice":
        return next(o for o in widget.options if o != widget.value)
    if control.kind == "bool":
        return not widget.value
    if control.kind in ("number", "whole"):
        up = widget.value + control.step
        return up if up <= control.high else widget.value - control.step
    x, y, z = widget.value
    return (x, y, z + (0.05 if control.kind == "pose" else control.step))


@pytest.fixture(scope="module")
def app():
    app = App(find_lesson(None), port=free_port())
    yield app
    app.stop()


@pytest.mark.parametrize("name", [n for n in LESSONS if own_controls(load_lesson(n))])
def test_each_control_of_a_lesson_set_through_the_page_resimulates(app, name):
    tab, session = open_tab(app)
    try:
        panel = session.panel
        if name in OPENED_WITH:
            session.apply_link(f"?lesson={name}&{OPENED_WITH[name]}")
        else:
            panel.lesson.value = load_lesson(name).title
        scenario = load_lesson(name)
        assert session.base.title == scenario.title and session.error is None, session.error
        assert panel.lesson_folder.visible and list(panel.control_widgets) == [
            c.key for c in own_controls(scenario)]
        for control in own_controls(scenario):
            widgets = panel.control_widgets[control.key]
            held = widgets[0].value if len(widgets) == 1 else widgets[0].value + widgets[1].value
            assert held == value_in(session.base, control.key) or control.key != START_KEY  # a start moved before
            value = another_value(control, widgets)
            simulations = session.simulations
            widgets[0].value = value  # as code changes a handle: the callback runs at once
            assert session.error is None, (name, control.key, session.error)
            assert session.simulations > simulations, (name, control.key)
            shown = value_in(session.runs[0].scenario, control.key)
            expected = tuple(value) + tuple(widgets[1].value) if len(widgets) == 2 else value
            assert shown == pytest.approx(expected), (name, control.key)
    finally:
        tab.close()


def test_the_start_boxes_and_the_dragged_start_agree(app):
    tab, session = open_tab(app)
    try:
        panel = session.panel
        panel.lesson.value = load_lesson("moments").title
        position, angles = panel.control_widgets[START_KEY]
        lesson_start = tuple(session.base.start)
        assert position.value + angles.value == pytest.approx(lesson_start)
        # the tilted start of the text, typed in: the start moves as a drag moves it, gizmo included
        position.value, angles.value = (0.1, -0.05, 1.0), (10.0, -10.0, 50.0)
        assert session.start == pytest.approx((0.1, -0.05, 1.0, 10.0, -10.0, 50.0))
        np.testing.assert_allclose(session.scene.start.position, session.runs[0].result.camera_path[0], atol=1e-9)
        assert session.runs[0].result.iterations == 463
        # a drag wins, and the boxes show it
        gizmo = session.scene.start
        session._start_moved(np.array(gizmo.wxyz), np.array(gizmo.position) + (0.05, 0.0, 0.0), "update")
        assert position.value + angles.value == pytest.approx(session.start, abs=1e-9)
        assert position.value != pytest.approx((0.1, -0.05, 1.0))
        session.reset_start()
        assert session.start is None and position.value + angles.value == pytest.approx(lesson_start)
    finally:
        tab.close()


def test_a_new_goal_moves_the_goal_camera(app):
    tab, session = open_tab(app)
    try:
        panel = session.panel
        panel.lesson.value = load_lesson("ellipse-circle").title
        position, angles = panel.control_widgets["goal.cdMo"]
        angles.value = (0.0, 0.0, 0.0)  # the singular case of the text: the disc parallel and centred
        assert session.error is None and session.runs[0].scenario.goal == pytest.approx((0, 0, 0.75, 0, 0, 0))
        expected = goal_camera_pose(session.runs[0].scenario)
        np.testing.assert_allclose(session.scene.goal.position, expected[:3, 3], atol=1e-9)
        assert float(session.runs[0].result.condition[-1]) > 1e4  # cond(L) climbs to 4.2e4
    finally:
        tab.close()


def test_a_crafted_control_value_is_refused_and_put_back(app):
    tab, session = open_tab(app)
    try:
        panel = session.panel
        panel.lesson.value = load_lesson("eye-to-hand").title
        (angles,) = panel.control_widgets["camera.extrinsic_error_deg"]
        result = session.runs[0].result
        for value, words in (((0.0, 0.0, 500.0), "each between -180 and 180"), ((0.0, math.nan, 0.0), "between"),
                             ((1.0, 2.0), "three numbers")):
            tab.set_value(angles, value)
            wait_for(lambda: session.error is not None and words in session.error, what=f"the refusal of {value}")
            wait_for(lambda: angles.value == (0.0, 0.0, 20.0), what="the extrinsic error back to 20 degrees")
            assert "Extrinsic error θu (deg)" in session.error and session.runs[0].result is result
        panel.lesson.value = load_lesson("pose-from-four-points").title
        (method,) = panel.control_widgets["measurement.pose_method"]
        tab.set_value(method, "dlt")  # a method the core refuses for a plane: not on offer, refused
        wait_for(lambda: session.error is not None and "is not one of" in session.error, what="the refusal of dlt")
        wait_for(lambda: method.value == "homography", what="the pose method back")
        panel.lesson.value = load_lesson("moments").title
        start_box, _ = panel.control_widgets[START_KEY]
        tab.set_value(start_box, (0.0, 0.0, 2 * POSE_REACH_M))
        wait_for(lambda: session.error is not None and "Start x, y, z (m)" in session.error, what="the refusal")
        assert session.start is None
    finally:
        tab.close()


def test_each_setup_key_names_a_widget_of_the_setup_folder(app):
    tab, session = open_tab(app)
    try:
        labels = {widget.label for widget in session.panel.setup_inputs}
        assert set(SETUP.values()) <= labels, set(SETUP.values()) - labels
    finally:
        tab.close()


def test_a_lesson_switch_leaves_no_control_of_the_last_lesson(app):
    tab, session = open_tab(app)
    try:
        panel = session.panel
        panel.lesson.value = load_lesson("eye-to-hand").title
        (old,) = panel.control_widgets["camera.extrinsic_error_deg"]
        panel.lesson.value = load_lesson("ibvs-four-points").title
        assert not panel.control_widgets and old._impl.removed and id(old) not in panel._good
        assert panel.controls_note is not None and "Gain λ (1/s)" in panel.controls_note.content
        panel.lesson.value = load_lesson("cylinder").title
        assert not panel.lesson_folder.visible and panel.controls_note is None
    finally:
        tab.close()


def test_a_control_keeps_its_value_until_the_lesson_opens_again(app):
    tab, session = open_tab(app)
    try:
        scenario = load_lesson("omnidirectional-camera")
        session.panel.lesson.value = scenario.title
        (model,) = session.panel.control_widgets["camera.model"]
        model.value = "pinhole"
        assert session.runs[0].result.stop_reason == "out_of_view" and session.runs[0].result.iterations == 0
        session.reset_start()  # a Setup action: the control keeps its value
        assert model.value == "pinhole" and session.runs[0].scenario.camera.model == "pinhole"
        session.panel.lesson.value = load_lesson("ibvs-four-points").title
        session.panel.lesson.value = scenario.title  # a fresh lesson: its own value again
        assert session.panel.control_widgets["camera.model"][0].value == "unified"
        assert session.runs[0].result.iterations == 487
    finally:
        tab.close()
