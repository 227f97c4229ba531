"""Virtual links (issue 11, part 6): the kernel of L(s*), its class, its screws and its drawing; the
centred circle of ViSP's servoSimuCircle2DCamVelocity with L(s*)."""

import math
from pathlib import Path

import numpy as np
import pytest

import vsdemo
from vsdemo.features.base import observe
from vsdemo.features.moments import EllipseMoments
from vsdemo.features.points import point_interaction
from vsdemo.features.virtual_links import (RTOL, VirtualLink, describe_twist, goal_virtual_link, kernel,
                                           virtual_link)
from vsdemo.geometry import exp_se3, pose_from_vector
from vsdemo.lessons import load_lesson
from vsdemo.sim.build import build
from vsdemo.views.virtual_links import goal_virtual_link_drawing, virtual_link_drawing

LESSON_DIR = Path(__file__).resolve().parent.parent / "lessons"
START = {"cMo": [0.1, -0.05, 1.0, 0.0, 0.0, 0.0]}


def scenario(target, cdMo, **sections):
    return vsdemo.load_scenario({"title": "virtual link", "target": target, "start": START,
                                 "goal": {"cdMo": list(cdMo)}, **sections})


def goal_parts(s):
    parts = build(s)
    s_star = parts.reference.at(0.0)[0]
    return parts, s_star, parts.task.interaction(s_star, parts.params_star)


def features_at(s, parts):
    """s(cMo) for the scenario's task, measured without noise."""
    points = s.target.build().points
    return lambda cMo: parts.task.value(observe(cMo, s.cdMo, points, s.camera))


def moved(cMo, twist, eps):
    """The pose after moving the camera by the constant twist for a time eps (README: cMo <- exp(-v dt) cMo)."""
    return np.linalg.inv(exp_se3(np.asarray(twist) * eps)) @ cMo


# the cases: a scenario (or a bare L for a single point, which no scenario target holds)
POINT = np.array([0.0, 0.0, 0.75])
OFF_AXIS_POINT = np.array([0.1, -0.05, 0.75])
LINE = scenario({"kind": "lines", "lines": [[0.0, 0.0, 0.0, 1.0, 0.0, 0.0]]}, [0.0, 0.1, 0.75, 0.0, 0.0, 0.0])
CENTRED_CIRCLE = scenario({"kind": "circle", "radius": 0.1}, [0.0, 0.0, 0.75, 0.0, 0.0, 0.0])
SPHERE = scenario({"kind": "sphere", "radius": 0.1}, [0.05, -0.02, 0.75, 0.0, 0.0, 0.0])
CASES = {
    "line": LINE,
    "centred circle": CENTRED_CIRCLE,
    "tilted circle": load_lesson("ellipse-circle"),
    "sphere": SPHERE,
    "four points": load_lesson("ibvs-four-points"),
    "cylinder": load_lesson("cylinder"),
}
#: (class N, free translations T, free rotations R, the course's name)
EXPECTED = {
    "line": (4, 2, 2, "linear rectilinear"),
    "centred circle": (3, 0, 3, "bearing"),
    "tilted circle": (1, 0, 1, "rotary"),
    "sphere": (3, 0, 3, "bearing"),
    "four points": (0, 0, 0, "rigid"),
    "cylinder": (2, 1, 1, "sliding pivot"),
}


def point_link(P):
    return virtual_link(point_interaction(P[None, :2] / P[2], P[2:]), centre_c=P, centre_name="the point")


@pytest.fixture(scope="module", params=list(CASES))
def case(request):
    s = CASES[request.param]
    parts, s_star, L = goal_parts(s)
    return request.param, s, parts, L, goal_virtual_link(s)


# --------------------------------------------------------------------------- the kernel


@pytest.mark.parametrize("P", [POINT, OFF_AXIS_POINT], ids=["centred point", "off-axis point"])
def test_a_point_is_a_linear_annular_link_of_class_4(P):
    L = point_interaction(P[None, :2] / P[2], P[2:])
    link = point_link(P)
    assert (link.dimension, link.translations, link.rotations, link.name) == (4, 1, 3, "linear annular")
    assert link.rank == 2 and not link.redundant
    K = link.basis
    assert np.abs(L @ K).max() < 1e-12 and np.allclose(K.T @ K, np.eye(4), atol=1e-12)
    sight = P / np.linalg.norm(P)
    # the canonical basis: the translation along the line of sight, the rotation about it, two about the point
    assert np.allclose(K[:, 0], np.concatenate([sight, np.zeros(3)]), atol=1e-12)
    assert np.allclose(K[:, 1], np.concatenate([np.zeros(3), sight]), atol=1e-12)
    for screw in link.screws[2:]:
        assert screw.kind == "rotation" and np.allclose(screw.point, P, atol=1e-12)
        assert abs(screw.direction @ sight) < 1e-12 and abs(screw.pitch) < 1e-12
    assert link.summary == ("virtual link of class 4 (linear annular): translation along the line of sight, "
                            "3 rotations about the point")


def test_moving_along_a_point_s_kernel_keeps_its_image_to_second_order():
    P = OFF_AXIS_POINT
    link = point_link(P)

    def change(twist, eps):
        cMo = moved(pose_from_vector([*P, 0.0, 0.0, 0.0]), twist, eps)  # the point at the object origin
        X = cMo[:3, 3]
        return float(np.linalg.norm(X[:2] / X[2] - P[:2] / P[2]))

    eps = 1e-4
    for j in range(4):
        big, small = change(link.basis[:, j], eps), change(link.basis[:, j], eps / 2)
        assert big < 1e-14 or math.log2(big / small) == pytest.approx(2.0, abs=0.1)
    for twist in np.eye(6)[[0, 1, 3, 4]]:  # vx, vy, wx, wy move the point in the image
        big, small = change(twist, eps), change(twist, eps / 2)
        assert math.log2(big / small) == pytest.approx(1.0, abs=0.1)


def test_the_course_basis_of_a_point_spans_the_same_kernel():
    # course 001, "case of a point": S* = [x 0 Z(1+x^2+y^2) 0; y 0 0 Z(1+x^2+y^2); 1 0 0 0; 0 x -xy 1+x^2;
    # 0 y -(1+y^2) xy; 0 1 0 0]
    X, Y, Z = OFF_AXIS_POINT
    x, y = X / Z, Y / Z
    r = Z * (1 + x * x + y * y)
    course = np.array([[x, 0, r, 0], [y, 0, 0, r], [1, 0, 0, 0], [0, x, -x * y, 1 + x * x],
                       [0, y, -(1 + y * y), x * y], [0, 1, 0, 0]])
    K = point_link(OFF_AXIS_POINT).basis
    assert np.abs(point_interaction(np.array([[x, y]]), np.array([Z])) @ course).max() < 1e-12
    assert np.allclose(K @ (K.T @ course), course, atol=1e-12)  # the course's columns lie in span(K)


def test_each_case_has_the_expected_class(case):
    name, s, parts, L, link = case
    N, T, R, course_name = EXPECTED[name]
    assert (link.dimension, link.translations, link.rotations, link.name) == (N, T, R, course_name)
    assert link.rank == 6 - N == int(np.count_nonzero(link.singular_values > RTOL * link.singular_values[0]))
    assert link.features == L.shape[0]


def test_the_basis_is_an_orthonormal_basis_of_the_null_space(case):
    name, s, parts, L, link = case
    K = link.basis
    assert K.shape == (6, link.dimension)
    assert np.linalg.norm(L @ K) < 1e-12 * np.linalg.norm(L)
    assert np.allclose(K.T @ K, np.eye(link.dimension), atol=1e-12)
    # and nothing of the null space is missing: every right singular vector past the rank lies in span(K)
    _, _, Vt = np.linalg.svd(L, full_matrices=True)
    rest = Vt[link.rank:].T
    assert np.allclose(K @ (K.T @ rest), rest, atol=1e-12)
    # the first T columns are pure translations, the others rotations with mutually orthogonal axes
    assert np.all(K[3:, :link.translations] == 0.0)
    W = K[3:, link.translations:]
    assert np.all(np.linalg.norm(W, axis=0) > 1e-6)
    gram = W.T @ W
    assert np.allclose(gram - np.diag(np.diag(gram)), 0.0, atol=1e-12)


def test_a_kernel_motion_changes_s_to_second_order_only_and_the_others_to_first(case):
    """Finite differences at the goal: along a kernel twist, halving the motion divides the change of s by
    4 (or s does not change at all); along a direction L sees, by 2."""
    name, s, parts, L, link = case
    value = features_at(s, parts)
    s_star = value(s.cdMo)

    def change(twist, eps):  # the task's error, so that an angle is compared modulo its period
        return float(np.linalg.norm(parts.task.error(value(moved(s.cdMo, twist, eps)), s_star)))

    eps = 1e-4
    for j in range(link.dimension):
        twist = link.basis[:, j]
        big, small = change(twist, eps), change(twist, eps / 2)
        if big < 1e-14:
            continue  # an exact symmetry: the rotation about a disc's axis, the translation along a line...
        assert math.log2(big / small) == pytest.approx(2.0, abs=0.1), (name, j)
        assert big < 1e-3 * eps * link.singular_values[0]
    _, S, Vt = np.linalg.svd(L, full_matrices=True)
    for i in range(link.rank):
        big, small = change(Vt[i], eps), change(Vt[i], eps / 2)
        assert math.log2(big / small) == pytest.approx(1.0, abs=0.1), (name, i)
        assert big == pytest.approx(eps * S[i], rel=0.05)


def test_the_screws_reproduce_the_twists(case):
    name, s, parts, L, link = case
    cMo = s.cdMo
    for j, screw in enumerate(link.screws):
        assert np.allclose(screw.twist, link.basis[:, j])
        assert np.allclose(screw.reconstructed(), link.basis[:, j], atol=1e-12)
        # the target-frame description is the camera-frame one moved by oMc
        assert np.allclose(cMo[:3, :3] @ screw.direction_o, screw.direction, atol=1e-12)
        if screw.kind == "rotation":
            assert np.allclose(cMo[:3, :3] @ screw.point_o + cMo[:3, 3], screw.point, atol=1e-12)
            assert abs(screw.point @ screw.direction) < 1e-12  # the axis point closest to the camera centre


@pytest.mark.parametrize("seed", range(5))
def test_describe_twist_on_random_twists(seed):
    rng = np.random.default_rng(seed)
    twist = rng.normal(size=6)
    cMo = pose_from_vector(np.concatenate([rng.normal(size=3), rng.uniform(-90, 90, size=3)]))
    screw = describe_twist(twist, cMo)
    assert screw.kind == "rotation"
    assert np.allclose(screw.reconstructed(), twist, atol=1e-12)
    v, w = twist[:3], twist[3:]
    assert screw.pitch == pytest.approx(w @ v / (w @ w))
    # the points of the axis move along it only: v + w x p = h w
    assert np.allclose(v + np.cross(w, screw.point), screw.pitch * w, atol=1e-12)
    translation = describe_twist(np.concatenate([twist[:3], np.zeros(3)]), cMo)
    assert translation.kind == "translation" and translation.pitch == math.inf
    assert np.allclose(translation.reconstructed(), np.concatenate([twist[:3], np.zeros(3)]))
    with pytest.raises(ValueError):
        describe_twist(np.zeros(6))


def test_what_the_kernels_mean_physically():
    # a sphere: the three rotations about its centre (course: a bearing)
    link = goal_virtual_link(SPHERE)
    centre = SPHERE.cdMo[:3, 3]
    for screw in link.screws:
        assert np.linalg.norm(np.cross(centre - screw.point, screw.direction)) < 1e-12
    assert link.summary == "virtual link of class 3 (bearing): 3 rotations about the sphere's centre"
    # the lesson's tilted disc: the rotation about its own axis (its normal, through its centre)
    link = goal_virtual_link(load_lesson("ellipse-circle"))
    (axis,) = link.screws
    assert np.allclose(np.abs(axis.direction_o), [0.0, 0.0, 1.0], atol=1e-9)
    assert np.allclose(axis.point_o[:2], 0.0, atol=1e-9)
    # a line: the translations in its interpretation plane, the rotations about the line and about the plane's
    # normal through the camera centre
    link = goal_virtual_link(LINE)
    P, d = LINE.cdMo[:3, 3], LINE.cdMo[:3, 0]  # the line through the object origin along its x axis
    normal = np.cross(P, d) / np.linalg.norm(np.cross(P, d))
    for screw in link.screws[:2]:
        assert abs(screw.direction @ normal) < 1e-12
    normal_axis, line_axis = link.screws[2:]
    assert abs(abs(normal_axis.direction @ normal) - 1) < 1e-12 and np.allclose(normal_axis.point, 0, atol=1e-12)
    assert abs(abs(line_axis.direction @ d) - 1) < 1e-12
    assert np.linalg.norm(np.cross(line_axis.point - P, d)) < 1e-12
    # a circle parallel to the image and centred: to first order a bearing about a point just behind the disc,
    # at depth Z (1 + R^2 / Z^2)
    link = goal_virtual_link(CENTRED_CIRCLE)
    Z, R = 0.75, 0.1
    assert link.summary == ("virtual link of class 3 (bearing): 3 rotations about the point "
                            f"(0, 0, {Z * (1 + R * R / (Z * Z)):.3g}) m")
    assert np.allclose(link.screws[1].point, [0.0, 0.0, Z * (1 + R * R / (Z * Z))], atol=1e-12)


def test_kernel_of_an_empty_or_full_rank_matrix():
    K, S, rank = kernel(np.eye(6))
    assert K.shape == (6, 0) and rank == 6
    link = virtual_link(np.eye(6))
    assert isinstance(link, VirtualLink) and link.summary == ("virtual link of class 0 (rigid): no camera motion "
                                                              "leaves s unchanged")
    with pytest.raises(ValueError):
        kernel(np.full((2, 6), np.nan))


# --------------------------------------------------------------------------- the drawing


def test_the_drawing_puts_arrows_and_axes_in_the_world():
    link = point_link(POINT)
    wMc = np.linalg.inv(pose_from_vector([0.0, 0.0, 0.75, 0.0, 0.0, 0.0]))  # the goal camera, the point at the origin
    points_w = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0]])
    drawing = virtual_link_drawing(link, wMc, points_w, centre_w=np.zeros(3))
    assert drawing.arrows.shape == (1, 2, 3) and drawing.axes.shape == (3, 2, 3)
    start, end = drawing.arrows[0]
    assert np.allclose(start, wMc[:3, 3]) and np.allclose((end - start) / np.linalg.norm(end - start), [0, 0, 1])
    assert np.linalg.norm(end - start) == pytest.approx(1.5 * drawing.extent)
    # the line of sight runs from the camera past the point; the other two axes cross at the point
    sight = drawing.axes[0]
    assert sight[:, 2].min() < -0.75 and sight[:, 2].max() > 0.0 and np.allclose(sight[:, :2], 0.0)
    for a, b in drawing.axes[1:]:
        assert np.allclose(0.5 * (a + b), 0.0, atol=1e-12)
    assert drawing.labels[0] == "translation along the line of sight" and drawing.summary == link.summary


def test_the_drawing_of_a_lesson_is_scaled_to_its_target():
    scenario = load_lesson("ellipse-sphere")
    drawing = goal_virtual_link_drawing(scenario)
    assert drawing.arrows.shape == (0, 2, 3) and drawing.axes.shape == (3, 2, 3)
    # the ball's radius, 0.1 m, or 0.3 of the goal camera's distance to it if larger (a drawing the view shows)
    distance = float(np.linalg.norm(np.asarray(scenario.cdMo)[:3, 3]))
    assert drawing.extent == pytest.approx(max(0.1, 0.3 * distance)) and drawing.extent > 0.1
    assert np.allclose(drawing.axis_points, 0.0, atol=1e-12)  # all three axes through the ball's centre


# --------------------------------------------------------------------------- ViSP's centred circle


#: ViSP's example/robot-simulator/camera/servoSimuCircle2DCamVelocity.cpp: a circle of radius 0.1 in the
#: object's z = 0 plane, start cMo = (0.1, 0.2, 2) without rotation, goal cMod = (0, 0, 1), lambda = 1,
#: 500 iterations of 40 ms, vpServo's default L-hat L(s*) inverted with a pseudo-inverse at 1e-6
VISP = {"start.cMo": [0.1, 0.2, 2.0, 0.0, 0.0, 0.0], "goal.cdMo": [0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
        "control.gain": 1.0, "control.dt": 0.04, "control.max_iterations": 500, "control.interaction": "desired"}


def visp_circle(**overrides):
    return vsdemo.load_scenario(LESSON_DIR / "ellipse-circle.toml", overrides={**VISP, **overrides})


def test_a_centred_parallel_circle_has_rank_3_by_construction():
    s = visp_circle()
    parts, s_star, L = goal_parts(s)
    assert parts.task.goal_rank == 3 and parts.task.rank is None and parts.law.rank == 3
    S = np.linalg.svd(L, compute_uv=False)
    assert S[:3] == pytest.approx([1.4213, 1.4213, 0.0070711], rel=1e-4) and S[3] < 1e-15 * S[0]
    assert np.all(L[3] == 0.0) and np.array_equal(L[2], L[4])  # the row of n11 vanishes, n20's and n02's agree
    # off the axis or tilted, L has rank 5 again and nothing is declared
    for goal in ([0.01, 0.0, 1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 1.0, 0.0, 0.0]):
        parts, s_star, L = goal_parts(visp_circle(**{"goal.cdMo": goal}))
        assert parts.task.goal_rank is None
        S = np.linalg.svd(L, compute_uv=False)
        assert S[4] > 1e-5 * S[0]
    feature = EllipseMoments("circle", np.zeros(3), 0.1)
    assert feature.centred_and_parallel(pose_from_vector([0, 0, 1, 0, 0, 37]))
    assert not feature.centred_and_parallel(pose_from_vector([1e-6, 0, 1, 0, 0, 0]))


def test_visp_centred_circle_converges_with_the_desired_interaction_matrix():
    s = visp_circle()
    r = vsdemo.simulate(s)
    assert r.stop_reason == "converged" and r.iterations == 204
    assert r.condition[0] == pytest.approx(201.0, abs=0.1)  # sigma_1 / sigma_3, over the three kept
    parts, s_star, L = goal_parts(s)
    assert np.linalg.norm(r.features[-1] - s_star) < s.control.tolerance
    # the disc is where the goal sees it; the camera kept a tilt about a point of its axis, a motion of the
    # kernel that changes the image to second order only
    assert np.allclose(r.final_cMo[:3, 3], [0.0, 0.0, 1.0], atol=1e-3)
    assert math.degrees(math.acos(r.final_cMo[2, 2])) == pytest.approx(4.9, abs=0.05)
    # all of ViSP's 500 iterations (a tolerance nothing reaches): the error settles at 1.08e-5 (ViSP prints
    # its square), the part L(s*) cannot see, in its left null space (n11, n20 - n02): the second-order trace
    # of the tilt, which the law leaves alone
    r = vsdemo.simulate(visp_circle(**{"control.tolerance": 1e-12}))
    assert r.stop_reason == "max_iterations" and r.iterations == 500
    e = r.features[-1] - s_star
    assert np.linalg.norm(e) == pytest.approx(1.083e-5, rel=1e-3)
    # what L(s*) sees has decayed as (1 - lambda dt)^500 = 1.4e-9 of its start; the rest stays
    assert np.abs(L.T @ e).max() < 1e-9 and np.abs(e[:2]).max() < 1e-9
    assert e[2] + e[4] == pytest.approx(0.0, abs=1e-9) and abs(e[2]) > 5e-6  # n20 - n02 and n11 stay


def test_the_run_is_visp_s_law_step_by_step():
    """The same 204 steps by hand: v = -lambda pinv(L(s*), 1e-6) e, wMc <- wMc exp(v dt)."""
    s = visp_circle()
    r = vsdemo.simulate(s)
    parts, s_star, L = goal_parts(s)
    value = features_at(s, parts)
    L_pinv = np.linalg.pinv(L, rcond=1e-6)
    cMo = s.cMo.copy()
    for k in range(r.iterations):
        v = -1.0 * L_pinv @ (value(cMo) - s_star)
        assert np.allclose(v, r.velocity[k], atol=1e-12)
        cMo = moved(cMo, v, 0.04)
    assert np.allclose(cMo, r.final_cMo, atol=1e-12)


def test_the_tilt_of_a_tilted_start_is_invisible_to_l_star():
    """From the lesson's start, tilted by 25 degrees, L(s*) of the centred circle sees no tilt at all: the run
    cannot bring the image back closer than the second-order effect of the tilt it keeps."""
    r = vsdemo.simulate(load_lesson("ellipse-circle").with_overrides(
        {"goal.cdMo": [0.0, 0.0, 0.75, 0.0, 0.0, 0.0], "control.interaction": "desired"}))
    assert r.stop_reason == "max_iterations"
    assert r.error_norm[-1] > 4e-4  # four times the tolerance
    assert math.degrees(math.acos(r.final_cMo[2, 2])) > 20.0


def test_a_stereo_rig_is_refused():
    with pytest.raises(ValueError, match="single camera"):
        goal_virtual_link(load_lesson("stereo-seven-laws"))
