"""No lesson quotes digits that rounding changes: every lesson, and each of its variants, ends alike from its
start moved by a nanometre and by a tenth of a micrometre.

A floating-point result can depend on the last bits of its input (another build of numpy's linear algebra,
another processor, a pose written with one digit more), so a number a lesson quotes must not. The test
moves the start along x by 1e-9 m and 1e-7 m (the first joint by 1e-9 and 1e-7 rad for a start given in
joints) and compares what the texts quote: the stop reason and the iterations exactly, the camera's path
length, the final pose error and the final ||e|| to 1 part in 1000 (three significant digits).

A run that is chaotic (it loses its target, or starts on a seam of its features) is no failure of a lesson
as long as its text says so and quotes ranges: those runs are in CHAOTIC, with the test that checks the
ranges, and ``test_the_chaotic_runs_are_chaotic`` checks that they are.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import vsdemo
from vsdemo.lessons import catalogue, load_lesson

#: the moves of the start (m, or rad for a start in joints)
MOVES = (1e-9, 1e-7)
#: a quoted figure "moves" when it changes by more than this fraction of itself ...
RELATIVE = 1e-3
#: ... and by more than this many times the move (m, deg, or the error's units): a camera that starts a
#: nanometre off travels a nanometre more, and a figure that small is zero to the digits a text quotes
ABSOLUTE_PER_MOVE = 10.0
#: (lesson, variant): the test that checks the ranges its text quotes
CHAOTIC = {
    ("hybrid-homography", "ibvs-not-stopped"):
        "tests/test_hybrid_homography.py::test_lesson_ibvs_let_go_on_is_chaotic_and_its_text_quotes_ranges",
    ("polar-points", "exactly-180"):
        "tests/test_feature_lessons.py::test_polar_points_exactly_180_sits_on_the_seam_of_theta",
}
#: runs of several seconds each (images rendered and measured at every iteration): checked on demand,
#: ``pytest -m slow``
SLOW = {("ibvs-on-measured-features", "")}


def _cases() -> list:
    cases = []
    for entry in catalogue():
        lesson = load_lesson(entry.name)
        for variant in ("", *lesson.lesson.variants):
            if (entry.name, variant) in CHAOTIC:
                continue
            marks = [pytest.mark.slow] if (entry.name, variant) in SLOW else []
            cases.append(pytest.param(entry.name, variant, marks=marks, id=f"{entry.name}[{variant or 'lesson'}]"))
    return cases


def moved(scenario: vsdemo.Scenario, distance: float) -> vsdemo.Scenario:
    """The scenario from its start moved by ``distance`` along x (m), or its first joint by as many rad."""
    if scenario.robot is not None and scenario.robot.q_start is not None:
        q = [float(v) for v in scenario.raw["robot"]["q_start"]]
        q[0] += math.degrees(distance)  # the file gives joints in degrees
        return scenario.with_overrides({"robot.q_start": q})
    start = list(scenario.start)
    start[0] += distance
    return scenario.with_overrides({"start.cMo": start})


def quoted(result: vsdemo.Result) -> dict[str, float | int | str]:
    """What the lesson texts quote of a run."""
    path = result.camera_path
    translation, rotation = result.final_pose_error
    return {"stop_reason": result.stop_reason, "iterations": result.iterations,
            "path_length": float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum()),
            "final_translation_error": float(translation), "final_rotation_error_deg": float(rotation),
            "final_error_norm": float(result.final_error_norm)}


def differences(a: dict, b: dict, move: float) -> list[str]:
    """The figures of b, a run from a start moved by ``move``, that moved from a's, in words."""
    out = []
    for key, x in a.items():
        y = b[key]
        if isinstance(x, str) or isinstance(x, int):
            if x != y:
                out.append(f"{key} {x} -> {y}")
        elif not (math.isnan(x) and math.isnan(y)) and \
                abs(x - y) > max(RELATIVE * max(abs(x), abs(y)), ABSOLUTE_PER_MOVE * move):
            out.append(f"{key} {x:.6g} -> {y:.6g}")
    return out


def scenario_of(name: str, variant: str) -> vsdemo.Scenario:
    lesson = load_lesson(name)
    return lesson.variant(variant) if variant else lesson


@pytest.mark.parametrize("name, variant", _cases())
def test_a_start_moved_by_a_nanometre_ends_alike(name, variant):
    scenario = scenario_of(name, variant)
    base = quoted(vsdemo.simulate(scenario))
    for distance in MOVES:
        moved_run = quoted(vsdemo.simulate(moved(scenario, distance)))
        assert not differences(base, moved_run, distance), \
            f"moved by {distance:g}: {differences(base, moved_run, distance)}"


@pytest.mark.parametrize("name, variant", sorted(CHAOTIC), ids=[f"{n}[{v}]" for n, v in sorted(CHAOTIC)])
def test_the_chaotic_runs_are_chaotic(name, variant):
    """They are left out above because their digits move: check that they do, and that their lesson's text
    says that the run is not reproducible or sits on a seam."""
    scenario = scenario_of(name, variant)
    base = quoted(vsdemo.simulate(scenario))
    assert any(differences(base, quoted(vsdemo.simulate(moved(scenario, d))), d) for d in MOVES)
    text = load_lesson(name).lesson.text
    assert "chaotic" in text
