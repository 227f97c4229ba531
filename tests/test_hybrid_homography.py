"""The notes' hybrid scheme (000, "Hybrid visual servoing"): the homography from s* to s, its features, its law.

Every matrix against central finite differences of its own feature along the
six twist directions, measured by the sensor the runs use (the goal
homography estimated and decomposed at each perturbed pose); the depth ratio
against the true geometry; the law against the notes' formulas; the printed
signs against the numbers; the scenario keys; the lesson's numbers.
"""

import math

import numpy as np
import pytest

import vsdemo
from vsdemo import ScenarioError, load_scenario
from vsdemo.camera import PinholeCamera
from vsdemo.features import Task, observe
from vsdemo.features.homography_hybrid import (HomographyPointError, HomographyRotationError, hybrid_features,
                                               hybrid_jacobians, notes_hybrid_law)
from vsdemo.features.pose import EulerAngles, euler_from_rotation, euler_interaction, euler_rate_matrix
from vsdemo.geometry import exp_se3, inverse, pose, rotation_from_thetau
from vsdemo.lessons import load_lesson
from vsdemo.sim.loop import Simulation
from vsdemo.sim.measure import CameraSensor
from vsdemo.targets import square
from vsdemo.vision.homography import decompose_homography, depth_ratios, measure_goal_homography

CAMERA = PinholeCamera()
TARGET = square(0.2)
STEP = 1e-6
RELATIVE_TOLERANCE = 1e-5


def poses_facing_the_plane(n, seed):
    """Random (cMo, cdMo) pairs: both cameras 0.4 to 1.6 m from the square, on the side it faces, tilted up to 50 deg."""
    rng = np.random.default_rng(seed)
    pairs = []
    while len(pairs) < n:
        pair = []
        for _ in range(2):
            tilt = rng.normal(size=3) * np.array([0.4, 0.4, 1.2])
            pair.append(pose(rng.uniform([-0.2, -0.2, 0.4], [0.2, 0.2, 1.6]), tilt))
        cMo, cdMo = pair
        in_front = all((TARGET.points @ M[:3, :3].T + M[:3, 3])[:, 2].min() > 0.2 for M in pair)
        if in_front and all(inverse(M)[2, 3] < -0.1 for M in pair):  # the camera centre on the z < 0 side
            pairs.append((cMo, cdMo))
    return pairs


def sensor_for(cdMo):
    """The run's sensor for the goal cdMo: it measures and decomposes the homography from s* to s."""
    feature = hybrid_features(TARGET.points, CAMERA, None, cdMo)[0]
    return CameraSensor(CAMERA, None, TARGET, cdMo, desired_xy=feature.desired_xy, normal_hint=feature.normal_hint)


def finite_difference(feature, sensor, cMo):
    columns = []
    for j in range(6):
        twist = np.zeros(6)
        twist[j] = STEP
        plus = feature.value(sensor.observe(exp_se3(-twist) @ cMo))
        minus = feature.value(sensor.observe(exp_se3(twist) @ cMo))
        columns.append(feature.error(plus, minus) / (2 * STEP))
    return np.column_stack(columns)


def against_finite_differences(build, seed):
    """(L, L_fd) pairs at 40 random (start, goal) pairs; ``build(cdMo)`` makes the feature for that goal."""
    for cMo, cdMo in poses_facing_the_plane(40, seed):
        feature, sensor = build(cdMo), sensor_for(cdMo)
        obs = sensor.observe(cMo)
        yield feature.interaction(feature.value(obs), feature.params(obs)), finite_difference(feature, sensor, cMo)


def relative(difference, L):
    return float(np.abs(difference).max() / max(1.0, np.abs(L).max()))


# --------------------------------------------------------------------------- finite differences


@pytest.mark.parametrize("point", [0, 2])
def test_position_error_interaction_matches_finite_differences(point):
    pairs = against_finite_differences(lambda cdMo: hybrid_features(TARGET.points, CAMERA, None, cdMo, point=point)[0],
                                       seed=1 + point)
    assert max(relative(L - L_fd, L) for L, L_fd in pairs) < RELATIVE_TOLERANCE


def printed_rows_against_finite_differences():
    """The printed J_p, J_o against the finite differences: the worst relative error of rows 1-2, of row 3,
    and of row 3 with its sign changed."""
    pairs = list(against_finite_differences(
        lambda cdMo: hybrid_features(TARGET.points, CAMERA, None, cdMo, as_printed=True)[0], seed=7))
    return (max(relative(L[:2] - L_fd[:2], L) for L, L_fd in pairs),
            max(relative(L[2] - L_fd[2], L) for L, L_fd in pairs),
            max(relative(L[2] + L_fd[2], L) for L, L_fd in pairs))


def test_the_notes_printed_third_rows_are_the_derivative_with_the_opposite_sign():
    rows_12, row_3, row_3_flipped = printed_rows_against_finite_differences()
    assert rows_12 < RELATIVE_TOLERANCE         # the first two rows of J_p and J_o are right as printed
    assert row_3 > 0.5                          # the third rows are not the derivative of ln rho_z...
    assert row_3_flipped < RELATIVE_TOLERANCE   # ...but exactly minus it: the derivative of ln(z_d / z_c)


@pytest.mark.parametrize("rotation", ["euler", "thetau"])
def test_rotation_error_interaction_matches_finite_differences(rotation):
    pairs = against_finite_differences(lambda cdMo: hybrid_features(TARGET.points, CAMERA, None, cdMo,
                                                                    rotation=rotation)[1], seed=3)
    assert max(relative(L - L_fd, L) for L, L_fd in pairs) < RELATIVE_TOLERANCE


@pytest.mark.parametrize("rotation", ["cdRc", "cRcd"])
def test_pbvs_euler_angles_interaction_matches_finite_differences(rotation):
    feature = EulerAngles(rotation)
    for cMo, cdMo in poses_facing_the_plane(40, 4):
        obs = observe(cMo, cdMo, TARGET.points, CAMERA)
        L = feature.interaction(feature.value(obs), feature.params(obs))
        columns = []
        for j in range(6):
            twist = np.zeros(6)
            twist[j] = STEP
            plus = feature.value(observe(exp_se3(-twist) @ cMo, cdMo, TARGET.points, CAMERA))
            minus = feature.value(observe(exp_se3(twist) @ cMo, cdMo, TARGET.points, CAMERA))
            columns.append((plus - minus) / (2 * STEP))
        assert np.abs(L - np.column_stack(columns)).max() / max(1.0, np.abs(L).max()) < RELATIVE_TOLERANCE


def test_euler_angles_agree_with_scipy_and_t_maps_their_rates_to_omega():
    from scipy.spatial.transform import Rotation
    rng = np.random.default_rng(5)
    for _ in range(50):
        R = rotation_from_thetau(rng.normal(size=3))
        angles = euler_from_rotation(R)
        np.testing.assert_allclose(angles, Rotation.from_matrix(R).as_euler("ZYX"), atol=1e-12)
        rate = rng.normal(size=3)  # dR/dt = [omega]x R with omega = T(phi) dphi/dt
        R_next = Rotation.from_euler("ZYX", angles + STEP * rate).as_matrix()
        R_prev = Rotation.from_euler("ZYX", angles - STEP * rate).as_matrix()
        omega_x = (R_next - R_prev) / (2 * STEP) @ R.T
        omega = np.array([omega_x[2, 1], omega_x[0, 2], omega_x[1, 0]])
        np.testing.assert_allclose(omega, euler_rate_matrix(angles) @ rate, atol=1e-8)


def test_the_notes_omega_makes_the_euler_angles_of_r_d_c_grow():
    """omega = -T(phi) K_o phi as printed: dphi/dt = +K_o phi; omega = +T(phi) K_o phi gives -K_o phi."""
    rng = np.random.default_rng(6)
    for _ in range(20):
        phi = rng.uniform(-0.8, 0.8, 3)
        rate = euler_interaction(phi, "cRcd")[:, 3:]  # dphi/dt = L_o omega
        T = euler_rate_matrix(phi)
        np.testing.assert_allclose(rate @ (-T @ phi), phi, atol=1e-12)   # printed: grows as exp(+K_o t)
        np.testing.assert_allclose(rate @ (T @ phi), -phi, atol=1e-12)   # corrected: decays


# --------------------------------------------------------------------------- the homography's measurement


def test_ln_rho_z_from_the_homography_is_ln_z_over_z_star_of_the_true_geometry():
    worst = 0.0
    for cMo, cdMo in poses_facing_the_plane(100, 8):
        sensor = sensor_for(cdMo)
        m = sensor.observe(cMo).homography
        true = np.log((TARGET.points @ cMo[:3, :3].T + cMo[:3, 3])[:, 2] /
                      (TARGET.points @ cdMo[:3, :3].T + cdMo[:3, 3])[:, 2])
        worst = max(worst, float(np.abs(np.log(m.rho) - true).max()))
    assert worst < 1e-9


def test_every_candidate_gives_the_same_depth_ratio_and_it_is_h_s_d_third_row():
    for cMo, cdMo in poses_facing_the_plane(20, 9):
        desired_xy, xy = (observe(M, M, TARGET.points, CAMERA).xy for M in (cdMo, cMo))
        m = measure_goal_homography(desired_xy, xy)
        from vsdemo.vision.epipolar import homogeneous
        for candidate in decompose_homography(m.H):
            np.testing.assert_allclose(depth_ratios(m.H, candidate, desired_xy, xy), m.rho, rtol=1e-9)
        np.testing.assert_allclose(homogeneous(desired_xy) @ m.H[2], m.rho, rtol=1e-9)


def test_the_chosen_candidate_is_the_true_motion():
    for cMo, cdMo in poses_facing_the_plane(100, 10):
        m = sensor_for(cdMo).observe(cMo).homography
        np.testing.assert_allclose(m.motion.R, cMo[:3, :3] @ cdMo[:3, :3].T, atol=1e-8)  # R_d^c
        np.testing.assert_allclose(m.motion.normal, cdMo[:3, 2], atol=1e-8)             # n^d
        cMcd = cMo @ inverse(cdMo)
        d_d = float(cdMo[:3, 2] @ cdMo[:3, 3])
        np.testing.assert_allclose(m.motion.t_over_d, cMcd[:3, 3] / d_d, atol=1e-8)     # o^c_{c,d} / d_d
        assert np.linalg.det(m.H) == pytest.approx(float(cMo[:3, 2] @ cMo[:3, 3]) / d_d, rel=1e-9)  # d_c / d_d


def test_a_camera_behind_the_plane_is_a_lost_measurement_not_a_wrong_number():
    cdMo = pose([0.0, 0.0, 0.75])
    behind = pose([0.0, 0.0, 0.9], [0.0, math.radians(150.0), 0.0])  # sees the square's back face
    obs = sensor_for(cdMo).observe(behind)
    assert obs.lost is not None and "opposite" in obs.lost


# --------------------------------------------------------------------------- the law


def test_the_proportional_law_on_the_stacked_features_is_the_notes_law():
    scenario = load_lesson("hybrid-homography")
    for gain in (0.5, [0.5, 0.7, 0.9, 0.3, 0.4, 0.6]):
        sim = Simulation(scenario.with_overrides({"control.gain": gain}))
        for cMo, _ in poses_facing_the_plane(10, 12):
            obs = sim.sensor.observe(cMo)
            s = sim.task.value(obs)
            e = sim.task.error(s, sim.s_star)
            L = sim.task.interaction(s, sim.task.params(obs))
            command = sim.law.command(e, L, None, 0.0, 0, 0.04).value
            feature = sim.task.features[0]
            X_d, Y_d = feature.desired_xy[feature.point]
            J_p, J_o = hybrid_jacobians(X_d - s[0], Y_d - s[1], feature.desired_depth * math.exp(s[2]))
            K = np.full(6, gain) if np.isscalar(gain) else np.array(gain)
            notes = notes_hybrid_law(e[:3], e[3:], J_p, J_o, L[3:, 3:], K[:3], K[3:])
            np.testing.assert_allclose(command, notes, rtol=1e-9, atol=1e-12)


# --------------------------------------------------------------------------- scenario keys


def hybrid_scenario(**control):
    data = {"target": {"kind": "square", "size": 0.2}, "start": {"cMo": [0.05, 0.02, 0.9, 5.0, -5.0, 30.0]},
            "goal": {"cdMo": [0.0, 0.0, 0.75, 0.0, 0.0, 0.0]}, "control": {"law": "2.5d", **control},
            "measurement": {"pose": "goal_homography"}}
    return data


def test_the_scheme_converges_with_either_rotation_error_and_with_noise():
    for rotation in ("euler", "thetau"):
        result = vsdemo.simulate(load_scenario(hybrid_scenario(hybrid_rotation=rotation)))
        assert result.converged and result.final_pose_error[0] < 1e-3
    noisy = hybrid_scenario(max_iterations=400)
    noisy["noise"] = {"pixel_sigma": 0.5, "seed": 1}
    result = vsdemo.simulate(load_scenario(noisy))
    assert result.stop_reason == "max_iterations" and result.final_pose_error[0] < 5e-3


@pytest.mark.parametrize("change, message", [
    ({"control": {"hybrid_rotation": "quaternion"}}, 'control.hybrid_rotation = "quaternion": allowed: "euler", '
                                                      '"thetau"'),
    ({"control": {"hybrid_point": 5}}, "control.hybrid_point = 5: must be an integer from 1 to 4"),
    ({"control": {"hybrid_point": 0}}, "control.hybrid_point = 0: must be an integer from 1 to"),
    ({"control": {"hybrid_desired_depth": -0.5}}, "control.hybrid_desired_depth = -0.5: must be > 0 and <= 1000 (m)"),
    ({"control": {"as_printed": "yes"}}, 'control.as_printed = "yes": must be true or false'),
    ({"control": {"pbvs_rotation": "euler"}}, '"cdRc", "cRcd", "euler_cdRc", "euler_cRcd"'),
    ({"measurement": {"pose": "homography"}}, '"true", "estimated", "goal_homography"'),
    ({"target": {"kind": "circle", "radius": 0.1}}, 'measurement.pose = "goal_homography": "goal_homography" needs '
                                                    'a planar target of four or more points'),
    ({"target": {"kind": "polygon", "points": [[0, 0, 0], [0.2, 0, 0], [0, 0.2, 0]]}}, "with 3 points"),
    ({"measurement": {"pose": "goal_homography", "source": "image"}}, 'measurement.source = "image": "image" is '
                                                                       'not built for pose = "goal_homography"'),
])
def test_bad_hybrid_input_names_the_file_the_key_and_what_is_allowed(change, message):
    data = hybrid_scenario()
    for section, table in change.items():
        data[section] = {**data.get(section, {}), **table} if section != "target" else table
    with pytest.raises(ScenarioError) as caught:
        load_scenario(data, source="mine.toml")
    text = str(caught.value)
    assert text.startswith("mine.toml: ") and message in text and "\n" not in text


def test_hybrid_settings_on_another_law_are_said_in_the_notes():
    ibvs = load_scenario({**hybrid_scenario(hybrid_rotation="thetau", as_printed=True),
                          "control": {"law": "ibvs", "as_printed": True}})
    assert any("measurement.pose = \"goal_homography\"" in note and "does not use it" in note for note in ibvs.notes)
    assert any("as_printed act on the notes' hybrid scheme only" in note for note in ibvs.notes)
    pbvs = load_scenario({**hybrid_scenario(), "control": {"law": "pbvs"}})
    assert any("PBVS uses the true pose" in note for note in pbvs.notes)
    assert load_scenario(hybrid_scenario()).notes == ()


def test_pbvs_with_the_notes_euler_angles_goes_straight_and_converges():
    data = hybrid_scenario(law="pbvs", pbvs_rotation="euler_cdRc")
    del data["measurement"]
    result = vsdemo.simulate(load_scenario(data))
    assert result.converged and result.feature_labels[3:] == ("phi_z", "theta_y", "psi_x")
    path = result.camera_path
    u = (path[-1] - path[0]) / np.linalg.norm(path[-1] - path[0])
    off_line = np.linalg.norm((path - path[0]) - np.outer((path - path[0]) @ u, u), axis=1).max()
    assert off_line < 2e-3


def test_the_task_of_the_scheme_has_the_notes_labels():
    task = Task(hybrid_features(TARGET.points, CAMERA, None, pose([0.0, 0.0, 0.75])))
    assert task.labels == ("Xd - X", "Yd - Y", "ln rho_z", "phi_z", "theta_y", "psi_x")
    assert isinstance(task.features[0], HomographyPointError) and isinstance(task.features[1], HomographyRotationError)


# --------------------------------------------------------------------------- the lesson's numbers


@pytest.fixture(scope="module")
def lesson():
    scenario = load_lesson("hybrid-homography")
    runs = {"hybrid": vsdemo.simulate(scenario)}
    runs.update({name: vsdemo.simulate(scenario.variant(name)) for name in scenario.lesson.variants})
    return scenario, " ".join(scenario.lesson.text.split()), runs


def path_length(result):
    return float(np.linalg.norm(np.diff(result.camera_path, axis=0), axis=1).sum())


def test_lesson_start_and_reference_point(lesson):
    scenario, text, _ = lesson
    distance, angle = np.linalg.norm(scenario.start[:3]), np.linalg.norm(scenario.start[3:])
    assert f"starts {distance:.2f} m from the square, turned by {angle:.0f}°" in text
    x, y, _ = scenario.target.build().points[scenario.control.hybrid_point - 1]
    assert f"P1 (the corner at ({x:.1f}, {y:.1f}) m)" in text and scenario.control.hybrid_point == 1
    assert f"λ = {scenario.control.gain:g}" in text


def test_lesson_hybrid_run_numbers(lesson):
    scenario, text, runs = lesson
    hybrid = runs["hybrid"]
    assert hybrid.converged and f"converges after {hybrid.iterations} iterations with all four points in view" in text
    assert hybrid.in_view.min() == 4
    straight = float(np.linalg.norm(hybrid.camera_path[-1] - hybrid.camera_path[0]))
    assert f"path is {path_length(hybrid):.2f} m long beside the {straight:.2f} m of the straight line" in text
    image = hybrid.image_points[:, 0]  # P1, pixels
    u = (image[-1] - image[0]) / np.linalg.norm(image[-1] - image[0])
    off = np.linalg.norm((image - image[0]) - np.outer((image - image[0]) @ u, u), axis=1).max()
    assert f"(within {off:.1f} px over {np.linalg.norm(image[-1] - image[0]):.0f} px)" in text
    # ln rho_z from the homography against the true ln(Z / Z*) of P1, all along the run
    P1 = scenario.target.build().points[0]
    Z = hybrid.cMo[:, 2, :3] @ P1 + hybrid.cMo[:, 2, 3]
    Z_star = scenario.cdMo[2, :3] @ P1 + scenario.cdMo[2, 3]
    assert np.abs(hybrid.features[:, 2] - np.log(Z / Z_star)).max() < 1e-9 and "to 1e-9" in text


def test_lesson_visibility_leaves_two_candidates_all_along(lesson):
    scenario, text, runs = lesson
    sim = Simulation(scenario)
    assert {sim.sensor.observe(cMo).homography.visible for cMo in runs["hybrid"].cMo[::10]} == {2}
    assert "leaves two of them here" in text


def test_lesson_ibvs_and_pbvs_lose_the_target(lesson):
    _, text, runs = lesson
    for name, words in (("ibvs", "a point leaves the image at iteration"), ("pbvs", "loses a point at iteration"),
                        ("pbvs-euler", "(at iteration")):
        r = runs[name]
        assert r.stop_reason == "out_of_view" and int(np.argmax(r.in_view < 4)) == r.iterations, name
        assert f"{words} {r.iterations}" in text, name
    free = runs["ibvs-not-stopped"]
    assert free.converged and free.in_view.min() == 0
    true_depths = runs["ibvs-true-depths"]
    assert true_depths.converged and true_depths.in_view.min() == 4
    assert f"keeps the points but travels {path_length(true_depths):.2f} m" in text


#: starts within a micrometre of the lesson's, moved along x, y and z of cMo's translation (m)
NEARBY = [(axis, d) for axis in range(3) for d in (1e-12, 1e-9, -1e-9, 1e-7)]


def test_lesson_ibvs_let_go_on_is_chaotic_and_its_text_quotes_ranges(lesson):
    """The text quotes ranges for the run that loses every point, not its digits: they change with the
    start's last digits (and with the machine's linear algebra)."""
    scenario, text, _ = lesson
    variant = scenario.variant("ibvs-not-stopped")
    assert "about 550 to 900 iterations" in text and "about 10 to 50 m" in text
    outcomes = []
    for axis, d in NEARBY:
        start = list(variant.start)
        start[axis] += d
        r = vsdemo.simulate(variant.with_overrides({"start.cMo": start}))
        assert r.converged and r.in_view.min() == 0 and int(np.argmax(r.in_view < 4)) == 28, (axis, d)
        outcomes.append((r.iterations, path_length(r)))
    iterations, paths = zip(*outcomes)
    assert 500 <= min(iterations) and max(iterations) <= 1000, iterations
    assert 5.0 <= min(paths) and max(paths) <= 60.0, paths
    assert len(set(iterations)) >= len(NEARBY) // 2, "a nanometre changes its course"


def test_lesson_thetau_variant(lesson):
    _, text, runs = lesson
    thetau = runs["hybrid-thetau"]
    assert thetau.converged and thetau.in_view.min() == 4
    assert f"{thetau.iterations} iterations, a {path_length(thetau):.2f} m path" in text


def test_lesson_printed_rows_make_ln_rho_z_grow_by_one_plus_lambda_dt(lesson):
    from vsdemo.limits import DIVERGENCE_FACTOR
    scenario, text, runs = lesson
    printed = runs["as-printed"]
    lam, dt = scenario.control.gain, scenario.control.dt
    e3 = printed.features[:, 2]
    np.testing.assert_allclose(e3[1:40] / e3[:39], 1 + lam * dt, rtol=2e-3)
    xy = np.linalg.norm(printed.features[:, :2], axis=1)  # X, Y still go to X_d, Y_d as exp(-lambda t)
    np.testing.assert_allclose(xy[1:] / xy[:-1], 1 - lam * dt, rtol=5e-3)
    assert f"1 + λ dt = {1 + lam * dt:.2f}" in text
    assert printed.stop_reason == "diverged" and f"diverged after {printed.iterations} iterations" in text
    assert f"{DIVERGENCE_FACTOR:g} times farther" in text
    rows_12, row_3, row_3_flipped = printed_rows_against_finite_differences()
    assert rows_12 < RELATIVE_TOLERANCE and row_3_flipped < RELATIVE_TOLERANCE < row_3
    assert "give exactly the opposite of their third rows" in text


def test_the_features_plot_and_the_image_legend_name_what_the_scheme_regulates():
    """The plot was titled "2.5D: image point, log depth, θu" over Euler angles, and the image legend printed
    "PBVS (thetau)" (issue 23): the hybrid task names its own features, the SVG keeps the Greek letters."""
    from vsdemo.app import image_view
    from vsdemo.views import plots

    lesson = load_lesson("hybrid-homography")
    for variant, rotation, labels in ((None, "Euler angles of R_d^c", ("phi_z", "theta_y", "psi_x")),
                                      ("hybrid-thetau", "θu of R_d^c", ("tux", "tuy", "tuz"))):
        result = vsdemo.simulate(lesson.variant(variant) if variant else lesson)
        plot = plots.feature_error_plot([result], ["run"])
        assert plot.title == f"Feature errors s - s*: image point, ln ρ_z, {rotation}"
        assert plot.names == ("Xd - X", "Yd - Y", "ln rho_z", *labels)
    frame = image_view.ViewFrame(640, 480, (), np.zeros((0, 2)), legend=(("PBVS (θu)", (255, 0, 0)),))
    assert "PBVS (θu)" in image_view.image_view_svg(frame)
