"""The feature registry: every entry builds a consistent Feature, scenario validation agrees with it,
and a feature type added from a test file alone is accepted, then gone again."""

from dataclasses import dataclass

import numpy as np
import pytest

from vsdemo.camera import PinholeCamera
from vsdemo.features import observe, point_interaction
from vsdemo.features.registry import (FEATURE_TYPES, OVERLAYS, BuildContext, FeatureType, allowed_for, default_for,
                                      feature_type, register_feature, registered, unregister_feature)
from vsdemo.geometry import exp_se3
from vsdemo.scenario import TARGET_KINDS, ScenarioError, load_scenario

#: one small target of each single-camera kind (the polygon has no symmetry, so moments are defined)
TARGETS = {
    "square": {"kind": "square", "size": 0.2},
    "points": {"kind": "points", "points": [[-0.1, -0.1, 0.0], [0.1, -0.1, 0.02], [0.1, 0.1, 0.0], [-0.1, 0.1, 0.05]]},
    "polygon": {"kind": "polygon", "points": [[-0.1, -0.1, 0.0], [0.12, -0.08, 0.0], [0.1, 0.1, 0.0],
                                              [-0.05, 0.12, 0.0], [-0.12, 0.0, 0.0]]},
    "circle": {"kind": "circle", "radius": 0.1},
    "sphere": {"kind": "sphere", "radius": 0.1},
    "cylinder": {"kind": "cylinder", "radius": 0.05, "point": [0.0, 0.0, 0.0], "direction": [0.0, 1.0, 0.0]},
    "lines": {"kind": "lines", "lines": [[0.0, 0.0, 0.0, 1.0, 0.0, 0.0], [0.0, 0.1, 0.0, 0.0, 1.0, 0.2],
                                         [0.1, 0.0, 0.0, 0.3, 1.0, 0.0]]},
}
SINGLE_CAMERA_KINDS = tuple(kind for kind in TARGET_KINDS if kind != "point")
BUILT_IN = tuple(FEATURE_TYPES)
#: kinds tried first when one target is enough: the asymmetric polygon keeps every moment defined
PREFERRED_KINDS = ("polygon", "square", "points", "circle", "sphere", "cylinder", "lines")
UNIFIED = {"model": "unified", "xi": 0.8}


def scenario_table(kind, feature=None, **sections):
    table = {"target": TARGETS[kind], "start": {"cMo": [0.05, -0.03, 1.0, 10.0, -15.0, 20.0]},
             "goal": {"cdMo": [0.0, 0.0, 0.8, 0.0, 0.0, 0.0]}, **sections}
    if feature is not None:
        table["features"] = {"type": feature}
    return table


def first_target(entry):
    return next(kind for kind in PREFERRED_KINDS if kind in entry.targets)


def built_at_start(scenario, name):
    """The registry's features for a scenario, their observation at the start pose, and the context."""
    believed = None if scenario.calibration.is_exact else scenario.believed_camera
    target = scenario.target.build()
    context = BuildContext(target=target, camera=scenario.camera, believed=believed, cdMo=scenario.cdMo)
    obs = observe(scenario.cMo, scenario.cdMo, target.points, scenario.camera, believed)
    return feature_type(name).build(context), obs


# --------------------------------------------------------------------------- every entry is consistent


@pytest.mark.parametrize("name", BUILT_IN)
def test_every_feature_type_builds_features_whose_labels_match_the_rows_of_their_interaction_matrix(name):
    entry = FEATURE_TYPES[name]
    cameras = [{}] if entry.pinhole_only else [{}, UNIFIED]
    for camera in cameras:
        scenario = load_scenario(scenario_table(first_target(entry), name, camera=camera))
        features, obs = built_at_start(scenario, name)
        assert features, name
        for feature in features:
            s = feature.value(obs)
            L = feature.interaction(s, feature.params(obs))
            assert L.shape == (len(feature.labels), 6), (name, camera)
            assert s.shape == (len(feature.labels),), (name, camera)
            assert np.isfinite(s).all() and np.isfinite(L).all(), (name, camera)
        # measured in the image (noise and calibration act) exactly when its features read the image
        assert entry.measured_in_image == all(f.uses_image for f in features), name


def test_every_entry_names_a_known_overlay_and_its_own_default_kinds():
    for name, entry in FEATURE_TYPES.items():
        assert entry.name == name
        assert entry.overlay in OVERLAYS, name
        assert set(entry.default_for) <= set(entry.targets), name
        assert entry.label and entry.label not in [e.label for e in FEATURE_TYPES.values() if e is not entry]


# --------------------------------------------------------------------------- scenario validation agrees


@pytest.mark.parametrize("kind", SINGLE_CAMERA_KINDS)
@pytest.mark.parametrize("name", BUILT_IN)
def test_scenario_validation_accepts_a_feature_type_exactly_for_its_registered_target_kinds(name, kind):
    entry = FEATURE_TYPES[name]
    assert (name in allowed_for(kind)) == (kind in entry.targets)
    if kind in entry.targets:
        assert load_scenario(scenario_table(kind, name)).features == name
        return
    with pytest.raises(ScenarioError) as info:
        load_scenario(scenario_table(kind, name), source="mine.toml")
    message = str(info.value)
    assert message.startswith(f'mine.toml: features.type = "{name}": cannot be computed from a target of kind '
                              f'"{kind}"; it needs target.kind ')
    assert message.endswith(", ".join(f'"{k}"' for k in entry.targets))


@pytest.mark.parametrize("kind", SINGLE_CAMERA_KINDS)
def test_a_scenario_without_a_feature_type_gets_the_registry_default_of_its_target(kind):
    assert default_for(kind) is not None
    assert [name for name, entry in FEATURE_TYPES.items() if kind in entry.default_for] == [default_for(kind)]
    assert load_scenario(scenario_table(kind)).features == default_for(kind)


@pytest.mark.parametrize("name", BUILT_IN)
def test_the_unified_camera_accepts_exactly_the_feature_types_that_are_not_pinhole_only(name):
    table = scenario_table(first_target(FEATURE_TYPES[name]), name, camera=UNIFIED)
    if not feature_type(name).pinhole_only:
        assert load_scenario(table).camera.model == "unified"
        return
    with pytest.raises(ScenarioError, match=f'features.type = "{name}" assumes a pinhole'):
        load_scenario(table)


@pytest.mark.parametrize("name", [name for name, entry in FEATURE_TYPES.items()
                                  if {"square", "polygon"} & set(entry.targets)])
def test_measurement_on_the_rendered_image_accepts_exactly_the_types_measured_on_it(name):
    kind = "square" if "square" in feature_type(name).targets else "polygon"
    table = scenario_table(kind, name, measurement={"source": "image"})
    if feature_type(name).on_rendered_image:
        assert load_scenario(table).measurement.source == "image"
        return
    with pytest.raises(ScenarioError, match=f'"image" works with features.type .*; got "{name}"'):
        load_scenario(table)


@pytest.mark.parametrize("name", BUILT_IN)
def test_pixel_noise_is_said_not_to_act_exactly_on_the_types_not_measured_in_the_image(name):
    scenario = load_scenario(scenario_table(first_target(FEATURE_TYPES[name]), name, noise={"pixel_sigma": 0.5}))
    said_unused = any("pixel noise and calibration error act on image measurements" in n for n in scenario.notes)
    assert said_unused == (not feature_type(name).measured_in_image)


# --------------------------------------------------------------------------- a toy feature type from this file


@dataclass(frozen=True, eq=False)
class Centroid:
    """s = (xg, yg), the mean of the target points' normalised coordinates; L is the mean of their point rows."""

    n_points: int
    labels: tuple[str, ...] = ("xg", "yg")
    uses_image = True
    params_are_depths = False

    def value(self, obs):
        return obs.xy.mean(axis=0)

    def params(self, obs):
        """(x, y, Z) of each point."""
        return np.column_stack([obs.xy, obs.points_c[:, 2]]).reshape(-1)

    def interaction(self, s, params):
        p = params.reshape(-1, 3)
        return point_interaction(p[:, :2], p[:, 2]).reshape(-1, 2, 6).mean(axis=0)

    def error(self, s, s_star):
        return s - s_star


CENTROID = FeatureType(name="centroid", label="centroid xg, yg (test)",
                       build=lambda context: (Centroid(context.target.n_points),), targets=("square", "polygon"),
                       measured_in_image=True)


@pytest.fixture
def centroid():
    with registered(CENTROID) as entry:
        yield entry
    assert "centroid" not in FEATURE_TYPES


def test_a_feature_type_registered_from_a_test_is_accepted_and_gone_afterwards(centroid):
    scenario = load_scenario(scenario_table("square", "centroid"))
    assert scenario.features == "centroid"
    assert "centroid" in allowed_for("square") and "centroid" not in allowed_for("points")
    message = str(pytest.raises(ScenarioError, load_scenario, scenario_table("points", "centroid")).value)
    assert 'cannot be computed from a target of kind "points"; it needs target.kind "square", "polygon"' in message
    from vsdemo.app.panel import feature_labels

    assert feature_labels()["centroid"] == "centroid xg, yg (test)"

    # its matrix is the derivative of its value: central differences along the six twists
    (feature,), obs = built_at_start(scenario, "centroid")
    target = scenario.target.build()
    L = feature.interaction(feature.value(obs), feature.params(obs))
    step, columns = 1e-6, []
    for j in range(6):
        twist = np.zeros(6)
        twist[j] = step
        plus = feature.value(observe(exp_se3(-twist) @ scenario.cMo, scenario.cdMo, target.points, scenario.camera))
        minus = feature.value(observe(exp_se3(twist) @ scenario.cMo, scenario.cdMo, target.points, scenario.camera))
        columns.append((plus - minus) / (2 * step))
    assert L.shape == (2, 6) and np.allclose(L, np.column_stack(columns), atol=1e-7)


def test_a_removed_feature_type_is_refused_again():
    with registered(CENTROID):
        assert load_scenario(scenario_table("polygon", "centroid")).features == "centroid"
    assert "centroid" not in allowed_for("polygon")
    with pytest.raises(ScenarioError, match='features.type = "centroid": allowed: "points", '):
        load_scenario(scenario_table("polygon", "centroid"))


def test_register_refuses_a_taken_name_or_a_second_default_and_unregister_an_unknown_name(centroid):
    with pytest.raises(ValueError, match="already registered"):
        register_feature(CENTROID)
    with pytest.raises(ValueError, match="already have a default"):
        register_feature(FeatureType(name="centroid_default", label="-", build=CENTROID.build, targets=("square",),
                                     default_for=("square",)))
    with pytest.raises(ValueError, match="not among its targets"):
        FeatureType(name="stray", label="-", build=CENTROID.build, targets=("square",), default_for=("circle",))
    assert unregister_feature("centroid") is CENTROID
    with pytest.raises(KeyError, match='unknown feature type "centroid"'):
        unregister_feature("centroid")
    assert "centroid_default" not in FEATURE_TYPES


def test_an_unknown_feature_type_is_a_key_error_naming_the_known_ones():
    with pytest.raises(KeyError, match='"points", "points_pixels"'):
        feature_type("edges")


def test_the_camera_a_builder_is_given_is_the_believed_one_only_when_calibration_is_off():
    camera = PinholeCamera()
    believed = camera.with_error(fx_scale=1.1)
    target = load_scenario(scenario_table("square")).target.build()
    cdMo = np.eye(4)
    assert BuildContext(target, camera, None, cdMo).believed_camera is camera
    (pixels,) = feature_type("points_pixels").build(BuildContext(target, camera, believed, cdMo))
    assert pixels.camera is believed
