"""Helical image-path planning (seed 003): the plan against its equations, the paper's setup against the
lesson's text, the adaptive depths, the off-line field-of-view check and the new keys' messages."""

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import vsdemo
from vsdemo.control.helix import HelixPlan, HelixReference, choose_plan, plan_in_view, quintic
from vsdemo.geometry import inverse, pose_to_vector, rotation_from_thetau
from vsdemo.scenario import ScenarioError

LESSON = Path(__file__).resolve().parent.parent / "lessons" / "helical-path-planning.toml"


def example_plan(**modifications):
    R_if = rotation_from_thetau(np.radians([30.0, -50.0, 70.0]))
    return HelixPlan(R_if, np.array([0.4, -0.3, 0.5]), np.array([0.0, 0.0, 1.0]), **modifications)


def test_quintic_meets_its_six_conditions():
    h = 1e-6
    s0, v0 = quintic(0.0)
    s1, v1 = quintic(1.0)
    assert (s0, v0, s1, v1) == (0.0, 0.0, 1.0, 0.0)
    for tau in (1e-3, 1 - 1e-3):   # accelerations vanish at both ends
        assert abs(quintic(tau + h)[1] - quintic(tau - h)[1]) / (2 * h) < 0.07
    for tau in (0.2, 0.5, 0.7):    # ds/dtau is the derivative of s
        assert quintic(tau)[1] == pytest.approx((quintic(tau + h)[0] - quintic(tau - h)[0]) / (2 * h), rel=1e-6)


@pytest.mark.parametrize("modifications", [{}, {"reverse": True}])
def test_the_planned_path_is_a_helix_about_the_rotation_axis(modifications):
    plan = example_plan(**modifications)
    u = plan.axis
    samples = np.linspace(0.0, 1.0, 41)
    points = np.array([plan.translation(s) for s in samples])
    # a constant distance r to the axis (through the frame E's origin, along u)
    relative = points - plan.origin
    radial = relative - np.outer(relative @ u, u)
    np.testing.assert_allclose(np.linalg.norm(radial, axis=1), plan.radius, atol=1e-9)
    # an advance along u linear in the angle, with pitch p: z = p theta s / 2 pi
    np.testing.assert_allclose((points - points[0]) @ u, plan.pitch * plan.angle * samples / (2 * math.pi),
                               atol=1e-9)
    # it starts at the start and ends at the goal (eq. 27), as the rotation does
    np.testing.assert_allclose(points[0], 0.0, atol=1e-12)
    np.testing.assert_allclose(points[-1], plan.ts_if, atol=1e-9)
    np.testing.assert_allclose(plan.rotation(0.0), np.eye(3), atol=1e-12)
    np.testing.assert_allclose(plan.rotation(1.0), plan.R_if, atol=1e-9)
    # eq. 31: p = 2 pi (ts . u) / theta, r = |ts_ou| / (2 sin(theta / 2))
    along = plan.ts_if @ u
    assert plan.pitch == pytest.approx(2 * math.pi * along / plan.angle)
    assert plan.radius == pytest.approx(np.linalg.norm(plan.ts_if - along * u) / (2 * math.sin(plan.angle / 2)))


def test_second_modification_turns_the_other_way_and_the_first_mirrors_the_bulge():
    plan, reverse, mirror = example_plan(), example_plan(reverse=True), example_plan(mirror=True)
    np.testing.assert_allclose(reverse.axis, -plan.axis)
    assert reverse.angle == pytest.approx(2 * math.pi - plan.angle)
    np.testing.assert_allclose(reverse.rotation(1.0), plan.R_if, atol=1e-9)
    np.testing.assert_allclose(mirror.translation(1.0), plan.ts_if, atol=1e-9)
    middle, mirrored = plan.translation(0.5), mirror.translation(0.5)
    assert plan.bulge @ middle > 0 > plan.bulge @ mirrored   # the bulge is on the other side


def test_reference_features_follow_the_homography_and_their_rate_is_the_derivative():
    plan = example_plan()
    m_i = np.array([[0.1, 0.05], [-0.08, 0.02], [0.0, -0.1], [0.07, -0.06]])
    ref = HelixReference(plan, m_i, duration=4.0)
    x0, rate0 = ref.at(0.0)
    np.testing.assert_allclose(x0, m_i.reshape(-1), atol=1e-12)        # H_d(0) = I
    np.testing.assert_allclose(rate0, 0.0)
    for t in (0.7, 2.0, 3.1):
        h = 1e-5
        numeric = (ref.at(t + h)[0] - ref.at(t - h)[0]) / (2 * h)
        np.testing.assert_allclose(ref.at(t)[1], numeric, atol=1e-6)
    assert not ref.settled(3.99) and ref.settled(4.0)
    # the points of the planned view are where a camera at the planned pose sees the plane (scaled: d_i = 1)
    R, ts, n = plan.rotation(0.6), plan.translation(0.6), plan.normal_i
    points_i = np.column_stack([m_i, np.ones(4)]) / (np.column_stack([m_i, np.ones(4)]) @ n)[:, None]  # n.X = 1
    points_d = (points_i - ts) @ R   # in the planned frame: R^T (X - ts)
    np.testing.assert_allclose(plan.features(0.6, m_i), (points_d[:, :2] / points_d[:, 2:]).reshape(-1),
                               atol=1e-12)


def test_the_field_of_view_check_and_the_automatic_modification():
    plan = example_plan()
    m_i = np.array([[0.1, 0.05], [-0.08, 0.02], [0.0, -0.1], [0.07, -0.06]])
    wide = (np.full(2, -10.0), np.full(2, 10.0))
    assert plan_in_view(plan, m_i, *wide)
    assert not plan_in_view(plan, m_i, np.full(2, -0.11), np.full(2, 0.11))
    chosen, used, in_view = choose_plan(plan.R_if, plan.ts_if, plan.normal_i, "auto", m_i, *wide)
    assert used == "none" and in_view
    # bounds that only some plan meets: auto keeps the first of none, mirror, reverse, both that does
    results = {o: plan_in_view(HelixPlan(plan.R_if, plan.ts_if, plan.normal_i, mirror="mirror" in o,
                                         reverse="reverse" in o), m_i, np.full(2, -0.6), np.full(2, 0.6))
               for o in ("none", "mirror", "reverse", "mirror+reverse")}
    chosen, used, in_view = choose_plan(plan.R_if, plan.ts_if, plan.normal_i, "auto", m_i, np.full(2, -0.6),
                                        np.full(2, 0.6))
    expected = next((o for o, ok in results.items() if ok), "mirror+reverse")
    assert used == expected and in_view == any(results.values())


# --------------------------------------------------------------------------- the paper's setup, the lesson

def paper_views():
    """The lesson's start and goal poses from the paper's end-effector poses and our two choices."""
    def end_effector(t, rpy):
        T = np.eye(4)
        T[:3, :3] = Rotation.from_euler("XYZ", rpy).as_matrix()   # R = Rx(phi) Ry(theta) Rz(psi)
        T[:3, 3] = t
        return T
    eMc = np.eye(4)
    eMc[:3, :3] = Rotation.from_euler("x", 90, degrees=True).as_matrix()
    wMi = end_effector([-0.8, -0.16, 0.62], [-1.97, 0.52, 0.0]) @ eMc
    wMf = end_effector([-1.2, 0.6, 0.8], [-0.65, -0.55, 0.7]) @ eMc
    z = wMi[:3, 2] + wMf[:3, 2]
    z /= np.linalg.norm(z)
    x = np.cross([0.0, 0.0, 1.0], z)
    x /= np.linalg.norm(x)
    wMo = np.eye(4)
    wMo[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    wMo[:3, 3] = [-0.75, 0.2, 1.5]
    return inverse(wMi) @ wMo, inverse(wMf) @ wMo


@pytest.fixture(scope="module")
def lesson():
    scenario = vsdemo.load_scenario(LESSON)
    return scenario, {name: vsdemo.simulate(scenario.variant(name)) for name in scenario.lesson.variants}


def test_the_lesson_poses_come_from_the_paper(lesson):
    scenario, _ = lesson
    start, goal = paper_views()
    np.testing.assert_allclose(pose_to_vector(start), scenario.start, atol=1e-5)
    np.testing.assert_allclose(pose_to_vector(goal), scenario.goal, atol=1e-5)
    c = scenario.camera
    assert (c.fx, c.fy, c.cx, c.cy, c.width, c.height) == (1120.10, 1120.19, 342.05, 199.57, 640, 480)
    assert scenario.target.size == 0.09 and scenario.control.dt == pytest.approx(1 / 60)


def test_plain_ibvs_fails_and_the_planned_law_reaches_the_goal(lesson):
    scenario, runs = lesson
    text = " ".join(scenario.lesson.text.split())
    plain, helix = runs["plain"], runs["helix"]
    assert plain.local_minimum and plain.stop_reason == "max_iterations"
    t_err, r_err = plain.final_pose_error
    assert f"still {1000 * t_err:.0f} mm and {r_err:.1f}° from the goal with ‖e‖ = {plain.final_error_norm:.2g}" in text
    assert helix.stop_reason == "converged" and f"converges after {helix.iterations} iterations" in text
    assert f"({helix.time:.2f} s)" in text
    t_err, r_err = helix.final_pose_error
    assert t_err < 1e-3 and r_err < 0.1     # within the paper's accuracy (0.4 mm, 0.1 deg)
    assert f"**{1000 * t_err:.2f} mm** and **{r_err:.3f}°**" in text
    k = round(scenario.planning.duration / scenario.control.dt)
    assert f"below **{helix.error_norm[:k].max():.2g}**" in text
    for name in ("helix-true-depths", "reverse"):
        assert runs[name].stop_reason == "converged" and runs[name].final_pose_error[0] < 1e-3, name


def test_the_plan_of_the_lesson(lesson):
    scenario, runs = lesson
    text = " ".join(scenario.lesson.text.split())
    planning = runs["helix"].to_dict(trajectory=False)["planning"]
    assert planning["modification"] == "none" and planning["in_view"]
    assert f"turns {planning['angle_deg']:.1f}°" in text and f"(axis u, {planning['angle_deg']:.1f}°)" in text
    assert f"pitch {planning['pitch']:.3f}, radius {planning['radius']:.3f}" in text
    start, goal = scenario.cMo, scenario.cdMo
    travel = np.linalg.norm((inverse(start) - inverse(goal))[:3, 3])
    assert f"travels {travel:.2f} m" in text
    # the planned translation is the true one scaled by the start camera's distance to the plane
    n_c = start[:3, 2]
    distance = float(n_c @ start[:3, 3])
    true_ts = (start @ inverse(goal))[:3, 3] / distance
    np.testing.assert_allclose(planning["ts_if"], true_ts, atol=1e-6)
    assert runs["helix"].in_view.min() == runs["helix"].n_points


def test_the_depth_estimate_converges_to_the_true_depth(lesson):
    scenario, runs = lesson
    text = " ".join(scenario.lesson.text.split())
    r = runs["helix"]
    estimate = r.series["depth_estimate"]
    points = scenario.target.build().points
    true = (np.einsum("kij,nj->kni", r.cMo[:, :3, :3], points) + r.cMo[:, None, :3, 3])[:len(estimate), :, 2]
    error = np.abs(estimate - true)
    assert error[0, 0] == pytest.approx(abs(scenario.control.depth_value - true[0, 0]))
    assert f"guess of {scenario.control.depth_value:.1f} m for a true {true[0, 0]:.2f} m" in text
    assert f"from {error[0, 0]:.2f} m to **{1000 * error[100, 0]:.2f} mm** after 100 iterations" in text
    assert error[-1].max() < 1e-5 and error[100:].max() < 0.01
    assert f"{error[-1, 0]:.0e}".replace("e-0", "e-") in text


def test_bad_planning_keys():
    cases = [({"planning.duration": 0.0}, r"planning\.duration.*> 0"),
             ({"planning.modification": "twist"}, r"planning\.modification.*allowed"),
             ({"planning.auxiliary": [0, 0, 0, 5, 0, 0]}, r"planning\.auxiliary.*must translate"),
             ({"planning.duration": 100.0}, r"planning\.duration.*longer than the run"),
             ({"features.type": "segments"}, r"planning\.kind.*features\.type = \"points\""),
             ({"control.interaction": "desired"}, r"control\.depth = \"estimated\".*interaction = \"current\"")]
    for overrides, message in cases:
        with pytest.raises(ScenarioError, match=message):
            vsdemo.load_scenario(LESSON, overrides=overrides)
