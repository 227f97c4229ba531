"""Scenario files: defaults, overrides, and one-line messages for every kind of bad input."""

import pytest

from vsdemo.scenario import ScenarioError, load_scenario, parse_override

BASE = {
    "title": "base",
    "target": {"kind": "square", "size": 0.2},
    "start": {"cMo": [0.15, -0.1, 1.0, 10.0, -10.0, 50.0]},
    "goal": {"cdMo": [0.0, 0.0, 0.75, 0.0, 0.0, 0.0]},
}


def error_for(overrides=None, base=BASE):
    with pytest.raises(ScenarioError) as info:
        load_scenario(base, source="lesson.toml", overrides=overrides or {})
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith("lesson.toml: ")
    return message


def test_defaults_are_those_of_the_design():
    s = load_scenario(BASE)
    c = s.camera
    assert (c.width, c.height, c.fx, c.fy, c.cx, c.cy) == (640, 480, 800.0, 800.0, 320.0, 240.0)
    k = s.control
    assert (k.law, k.interaction, k.depth, k.gain, k.dt, k.max_iterations, k.tolerance) == \
        ("ibvs", "current", "true", 0.5, 0.04, 2000, 1e-4)
    assert s.features == "points" and k.max_condition == 1e8 and k.adaptive_gain is None


def test_principal_point_defaults_to_the_image_centre():
    s = load_scenario({**BASE, "camera": {"width": 800, "height": 600}})
    assert (s.camera.cx, s.camera.cy) == (400.0, 300.0)


@pytest.mark.parametrize("overrides, key, allowed", [
    ({"control.gain": -1.0}, "control.gain = -1.0", "> 0"),
    ({"control.gain": 0}, "control.gain = 0", "> 0"),
    ({"control.gain": "fast"}, 'control.gain = "fast"', '"adaptive"'),
    ({"control.dt": 0.0}, "control.dt = 0.0", "> 0"),
    ({"control.law": "ibs"}, 'control.law = "ibs"', '"ibvs", "pbvs", "2.5d"'),
    ({"control.interaction": "now"}, "control.interaction", '"current", "desired", "mean"'),
    ({"control.depth": "guess"}, "control.depth", '"true", "desired", "constant"'),
    ({"control.depth_value": -2.0}, "control.depth_value", "> 0"),
    ({"control.max_iterations": 2.5}, "control.max_iterations", "integer"),
    ({"control.continuous": "yes"}, "control.continuous", "true or false"),
    ({"control.tolerance": float("nan")}, "control.tolerance", "finite number"),
    ({"target.size": 0.0}, "target.size = 0.0", "> 0"),
    ({"target.kind": "cube"}, "target.kind", '"square", "points"'),
    ({"features.type": "edges"}, "features.type", '"points", "points_pixels", "points_3d", "points_polar"'),
    ({"noise.pixel_sigma": -1.0}, "noise.pixel_sigma", ">= 0"),
    ({"calibration.fx_scale": 0.0}, "calibration.fx_scale", "from 0.1 to 10"),
    ({"camera.fx": -800.0}, "camera.fx", "> 0"),
    ({"camera.width": 0}, "camera.width", "integer from 16"),
    ({"start.cMo": [0.0, 0.0, 1.0]}, "start.cMo", "6 finite numbers"),
    ({"goal.cdMo": "here"}, "goal.cdMo", "6 finite numbers"),
    ({"control.adaptive_gain.at_zero": 0.1}, "control.adaptive_gain.at_zero", "greater than at_infinity"),
    ({"lesson.show": ["stereo"]}, "lesson.show", '"stereo" is not a view; allowed: "epipolar", "homography"'),
    ({"lesson.show": "epipolar"}, "lesson.show", "must be a list of strings"),
    ({"lesson.show": ["homography"], "target.size": None, "target.kind": "points",
      "target.points": [[0, 0, 0], [0.1, 0, 0.05], [0, 0.1, 0], [0.1, 0.1, 0.02]]}, "lesson.show",
     '"homography" needs a planar target'),
    ({"lesson.show": ["epipolar"], "target.size": None, "target.kind": "sphere", "target.radius": 0.05}, "lesson.show",
     "need a target of points"),
    ({"lesson.show": ["epipolar"], "camera.mount": "eye_to_hand"}, "lesson.show", 'camera.mount is "eye_to_hand"'),
    ({"lesson.show": ["triangulation"], "camera.model": "unified", "camera.xi": 0.8}, "lesson.show",
     'drawn for pinhole cameras; camera.model is "unified"'),
])
def test_bad_values_name_the_key_and_what_is_allowed(overrides, key, allowed):
    message = error_for(overrides)
    assert key in message
    assert allowed in message


def test_unknown_key_suggests_the_close_one():
    message = error_for({"control.gian": 1.0})
    assert "control.gian" in message and "did you mean 'gain'" in message


def test_unknown_section_is_reported():
    assert "contrl" in error_for({"contrl.gain": 1.0})


def test_start_pose_with_the_target_behind_the_camera_is_refused():
    message = error_for({"start.cMo": [0.0, 0.0, -1.0, 0.0, 0.0, 0.0]})
    assert "start.cMo" in message and "behind the camera" in message and "Z > 1 mm" in message


def test_goal_pose_behind_the_camera_is_refused():
    assert "goal.cdMo" in error_for({"goal.cdMo": [0.0, 0.0, -0.5, 0.0, 0.0, 0.0]})


def test_point_target_needs_three_distinct_points():
    base = {**BASE, "target": {"kind": "points", "points": [[0, 0, 0], [0.1, 0, 0]]}}
    assert "at least 3 are needed" in error_for(base=base)
    base = {**BASE, "target": {"kind": "points", "points": [[0, 0, 0], [0.1, 0, 0], [0, 0, 0]]}}
    assert "coincide" in error_for(base=base)
    base = {**BASE, "target": {"kind": "points", "points": [[0, 0, float("nan")], [0.1, 0, 0], [0, 1, 0]]}}
    assert "finite" in error_for(base=base)
    base = {**BASE, "target": {"kind": "points"}}
    assert "target.points" in error_for(base=base)


def test_a_square_has_no_points_key():
    assert "unknown key" in error_for({"target.points": [[0, 0, 0]] * 3})


def test_constant_gain_and_adaptive_table_conflict():
    message = error_for({"control.gain": 0.5, "control.adaptive_gain.at_zero": 4.0})
    assert "control.gain" in message and 'gain = "adaptive"' in message


def test_adaptive_gain_by_name_uses_the_table_defaults():
    s = load_scenario(BASE, overrides={"control.gain": "adaptive"})
    assert (s.control.adaptive_gain.at_zero, s.control.adaptive_gain.at_infinity,
            s.control.adaptive_gain.slope_at_zero) == (4.0, 0.4, 30.0)


def test_missing_file_and_bad_toml_are_one_line_errors(tmp_path):
    with pytest.raises(ScenarioError, match="no such file"):
        load_scenario(tmp_path / "absent.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("title = [\n")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(bad)


def test_overrides_parse_values_as_toml_and_bare_words_as_strings():
    assert parse_override("control.gain=1.5") == ("control.gain", 1.5)
    assert parse_override("control.law=pbvs") == ("control.law", "pbvs")
    assert parse_override('control.law="pbvs"') == ("control.law", "pbvs")
    assert parse_override("start.cMo=[0, 0, 1, 0, 0, 10]") == ("start.cMo", [0, 0, 1, 0, 0, 10])
    assert parse_override("control.continuous=true") == ("control.continuous", True)
    with pytest.raises(ValueError):
        parse_override("control.gain")


def test_with_overrides_revalidates_and_keeps_the_source():
    s = load_scenario(BASE, source="x.toml")
    t = s.with_overrides({"control.gain": 2.0})
    assert t.control.gain == 2.0 and s.control.gain == 0.5 and t.source == "x.toml"
    with pytest.raises(ScenarioError, match="x.toml: control.gain"):
        s.with_overrides({"control.gain": -2.0})


def test_settings_the_law_does_not_use_are_said_in_notes():
    s = load_scenario(BASE, overrides={"control.law": "pbvs", "noise.pixel_sigma": 1.0})
    assert any("pixel noise" in note for note in s.notes)
    assert load_scenario(BASE).notes == ()


def test_lesson_controls_are_read_in_their_order():
    s = load_scenario(BASE, overrides={"lesson.controls": ["measurement.image_noise", "start.cMo", "control.gain"]})
    assert s.lesson.controls == ("measurement.image_noise", "start.cMo", "control.gain")
    assert load_scenario(BASE).lesson.controls == ()


@pytest.mark.parametrize("controls, words", [
    (["measurement.imagenoise"], ['lesson.controls = ["measurement.imagenoise"]', "is not a key the page can offer",
                                  'did you mean "measurement.image_noise"']),
    (["camera.extrinsic_error"], ['did you mean "camera.extrinsic_error_deg"']),
    (["target.points"], ['"target.points" is not a key the page can offer', 'allowed: "features.type"',
                         '"start.cMo"']),
    ("control.gain", ["lesson.controls", "must be a list of scenario keys"]),
    ([1, 2], ["lesson.controls", "must be a list of scenario keys"]),
    (["control.gain", "control.gain"], ['names "control.gain" twice']),
    (["camera.extrinsic_error_deg"], ['applies to camera.mount = "eye_to_hand" only']),
])
def test_a_bad_lesson_control_is_one_line_naming_the_key_and_its_close_matches(controls, words):
    message = error_for({"lesson.controls": controls})
    for word in words:
        assert word in message, message


def test_extrinsic_error_is_a_control_of_an_eye_to_hand_lesson():
    s = load_scenario(BASE, overrides={"camera.mount": "eye_to_hand",
                                       "lesson.controls": ["camera.extrinsic_error_deg"]})
    assert s.lesson.controls == ("camera.extrinsic_error_deg",)


FIVE_COPLANAR = {"title": "five points in z = 0", "target": {"kind": "points", "points": [
    [-0.1, -0.1, 0.0], [0.1, -0.1, 0.0], [0.1, 0.1, 0.0], [-0.1, 0.1, 0.0], [0.05, 0.0, 0.0]]},
    "start": {"cMo": [0.05, -0.05, 1.0, 5.0, -5.0, 20.0]}, "goal": {"cdMo": [0.0, 0.0, 0.75, 0.0, 0.0, 0.0]},
    "control": {"law": "pbvs"}, "measurement": {"pose": "estimated", "pose_method": "homography"}}


def test_the_pose_methods_read_the_points_a_points_target_in_its_plane_takes_the_homography():
    import vsdemo

    for method in ("homography", "opencv_ippe", "iterative"):
        scenario = load_scenario(FIVE_COPLANAR, overrides={"measurement.pose_method": method})
        assert vsdemo.simulate(scenario).converged, method
    with pytest.raises(ScenarioError) as refused:
        load_scenario(FIVE_COPLANAR, overrides={"measurement.pose_method": "dlt"})
    # the suggestion fits this target: no "homography" offered where it is refused, and the reverse
    assert str(refused.value).endswith('"dlt" needs six or more points not all in one plane; the target has 5 '
                                       'points in its z = 0 plane; use "homography" or "opencv_ippe" or "iterative"')
    raised = dict(FIVE_COPLANAR, target={"kind": "points", "points": [
        [-0.1, -0.1, 0.0], [0.1, -0.1, 0.05], [0.1, 0.1, 0.0], [-0.1, 0.1, 0.05], [0.0, 0.0, 0.1], [0.05, -0.05, 0.0]]})
    with pytest.raises(ScenarioError, match=r'"homography" needs four or more points in the object\'s z = 0 plane; '
                                            r'the target has 6 points, not in one plane; use "dlt" or "iterative"'):
        load_scenario(raised)
