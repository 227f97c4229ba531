"""The lessons of the feature families (issue 4): each text's claims, run headless."""

import numpy as np
import pytest

import vsdemo
from vsdemo.lessons import load_lesson


def run(name, overrides=None):
    return vsdemo.simulate(load_lesson(name).with_overrides(overrides or {}))


def path_length(result):
    return float(np.linalg.norm(np.diff(result.camera_path, axis=0), axis=1).sum())


def only_wz(result):
    """True when every applied twist is a pure rotation about the optical axis."""
    v = result.velocity
    return bool((np.abs(v[:, :5]).max(axis=1) < 1e-9 * np.abs(v[:, 5])).all())


def test_polar_points_turn_the_half_turn_in_place():
    polar = run("polar-points")
    assert polar.converged and polar.iterations == 547
    assert only_wz(polar) and path_length(polar) < 1e-9
    assert polar.velocity[0, 5] == pytest.approx(np.radians(179.0) * 0.5, abs=1e-6)  # 1.56 rad/s
    near = run("polar-points", {"start.cMo": [1e-7, 0.0, 0.75, 0.0, 0.0, 179.99]})  # short of the seam
    assert near.converged and near.iterations == 547 and path_length(near) < 1e-6  # it only turns
    cartesian = run("polar-points", {"features.type": "points"})
    assert cartesian.stop_reason == "diverged"
    visp = run("polar-points", {"start.cMo": [0.15, -0.1, 1.0, 10.0, -10.0, 50.0]})
    assert visp.converged
    assert path_length(visp) == pytest.approx(1.40, abs=0.01)
    assert np.linalg.norm(visp.velocity, axis=1).max() == pytest.approx(4.9, abs=0.05)


def test_polar_points_exactly_180_sits_on_the_seam_of_theta():
    """The text: moved by a nanometre from the exact half turn, two theta errors are +pi and two -pi, the
    first command is 9.15 m/s and 11.8 rad/s instead of a turn about z, and what follows is chaotic."""
    variant = load_lesson("polar-points").variant("exactly-180")
    first = vsdemo.Simulation(variant.with_overrides({"control.max_iterations": 1})).run()
    theta_errors = (first.features[0] - first.desired_features)[1::2]
    np.testing.assert_allclose(np.sort(theta_errors), [-np.pi, -np.pi, np.pi, np.pi], atol=1e-6)
    v = first.velocity[0]
    assert np.linalg.norm(v[:3]) == pytest.approx(9.15, abs=0.05)
    assert np.linalg.norm(v[3:]) == pytest.approx(11.78, abs=0.05) and abs(v[5]) < 1e-9
    outcomes = set()
    for d in (1e-12, 1e-9, 1e-8, 1e-7, 1e-6):  # starts a nanometre apart: converged far away, or lost
        r = vsdemo.simulate(variant.with_overrides({"start.cMo": [d, 0.0, 0.75, 0.0, 0.0, 180.0]}))
        outcomes.add(r.stop_reason)
        assert not only_wz(r) and path_length(r) > 10.0
    assert {"converged", "behind_camera"} <= outcomes, outcomes


def test_polar_points_refuse_a_goal_at_the_principal_point():
    with pytest.raises(vsdemo.ScenarioError, match="principal point"):
        vsdemo.Simulation(load_lesson("polar-points").with_overrides({
            "target.kind": "points", "target.size": None,
            "target.points": [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0]]}))


def test_spherical_points_text_numbers():
    r = run("spherical-points")
    assert r.iterations == 418 and path_length(r) == pytest.approx(0.375, abs=0.001)
    assert r.condition.min() == pytest.approx(102, abs=1) and r.condition.max() == pytest.approx(132, abs=1)
    planar = run("spherical-points", {"features.type": "points"})
    assert path_length(planar) == pytest.approx(0.380, abs=0.001)
    half_turn = run("spherical-points", {"start.cMo": [0.0, 0.0, 0.75, 0.0, 0.0, 180.0]})
    assert half_turn.stop_reason == "diverged" and half_turn.iterations == 39


def test_segments_text_numbers():
    r = run("segments")
    assert r.condition[0] == pytest.approx(27.8, abs=0.1) and r.condition[-1] == pytest.approx(21.4, abs=0.1)
    plain = run("segments", {"features.type": "segments"})
    assert plain.converged and plain.iterations == 487
    assert plain.condition[0] == pytest.approx(25.6, abs=0.1) and plain.condition[-1] == pytest.approx(21.7, abs=0.1)
    points = run("segments", {"features.type": "points"})
    assert points.condition.min() == pytest.approx(102, abs=1) and points.condition.max() == pytest.approx(128, abs=1)
    half_turn = run("segments", {"start.cMo": [0.0, 0.0, 0.75, 0.0, 0.0, 180.0]})
    assert half_turn.converged and path_length(half_turn) < 1e-9


def test_lines_text_numbers():
    r = run("lines")
    assert path_length(r) == pytest.approx(0.353, abs=0.001)
    assert r.condition[0] == pytest.approx(19.9, abs=0.1) and r.condition[-1] == pytest.approx(15.9, abs=0.1)


def test_rotation_180_with_lines_converges_without_retreat():
    r = run("rotation-180-lines")
    assert r.converged and r.iterations == 547
    assert only_wz(r)
    assert np.abs(r.camera_path - r.camera_path[0]).max() < 1e-9
    assert abs(r.velocity[0, 5]) == pytest.approx(np.pi * 0.5, abs=1e-6)


def test_circle_converges_up_to_the_free_rotation_about_its_axis():
    r = run("ellipse-circle")
    goal = load_lesson("ellipse-circle").cdMo
    # the disc's centre and normal are where the goal sees them
    assert np.allclose(r.final_cMo[:3, 3], goal[:3, 3], atol=1e-3)
    assert np.allclose(r.final_cMo[:3, 2], goal[:3, 2], atol=1e-3)
    translation, rotation = r.final_pose_error
    assert translation == pytest.approx(0.041, abs=0.001) and rotation == pytest.approx(7.4, abs=0.05)
    assert r.condition[-1] == pytest.approx(1.07e3, rel=0.01)
    centred = run("ellipse-circle", {"goal.cdMo": [0.0, 0.0, 0.75, 0.0, 0.0, 0.0]})
    assert centred.condition[-1] == pytest.approx(4.2e4, rel=0.02)


def test_sphere_fixes_its_centre_only():
    r = run("ellipse-sphere")
    assert np.allclose(r.final_cMo[:3, 3], [0.0, 0.0, 0.75], atol=2e-4)
    translation, rotation = r.final_pose_error
    assert translation == pytest.approx(0.063, abs=0.001) and rotation == pytest.approx(4.8, abs=0.05)
    assert r.condition[0] == pytest.approx(325, abs=1) and r.condition[-1] == pytest.approx(98, abs=1)


def test_cylinder_text_numbers():
    r = run("cylinder")
    translation, rotation = r.final_pose_error
    assert translation == pytest.approx(0.189, abs=0.001) and rotation == pytest.approx(12.3, abs=0.05)
    assert r.condition[0] == pytest.approx(28.7, abs=0.1) and r.condition[-1] == pytest.approx(25.1, abs=0.1)
    # the camera moved only along and about the axis (y of the object): its distance to the axis is the goal's
    wMc_final = np.linalg.inv(r.final_cMo)
    wMc_goal = np.linalg.inv(load_lesson("cylinder").cdMo)
    assert np.hypot(*wMc_final[[0, 2], 3]) == pytest.approx(np.hypot(*wMc_goal[[0, 2], 3]), abs=1e-3)


def test_moments_text_numbers():
    r = run("moments")
    assert r.condition[0] == pytest.approx(33.1, abs=0.1) and r.condition[-1] == pytest.approx(2.54, abs=0.01)
    assert r.final_pose_error[0] < 1e-3
    twin = run("moments", {"start.cMo": [0.1, -0.05, 1.0, 10.0, -10.0, 50.0]})
    assert twin.converged
    translation, rotation = twin.final_pose_error
    assert translation == pytest.approx(0.254, abs=0.001) and rotation == pytest.approx(19.5, abs=0.05)


def test_points_against_moments_condition_numbers():
    points = run("points-vs-moments")
    assert points.condition[0] == pytest.approx(325, abs=1) and points.condition[-1] == pytest.approx(193, abs=1)
    moments = run("points-vs-moments", {"features.type": "moments"})
    assert moments.converged and moments.iterations == 460
    assert moments.condition[0] == pytest.approx(33, abs=0.5) and np.median(moments.condition) == pytest.approx(2.5, abs=0.1)
    assert np.median(points.condition) > 50 * np.median(moments.condition)


def test_broyden_corrects_a_wrong_matrix_along_the_motion():
    r = run("broyden")
    assert r.estimate_error is not None and len(r.estimate_error) == r.iterations + 1
    assert r.estimate_error[0] == pytest.approx(2.79, abs=0.01)
    assert r.estimate_error[-1] == pytest.approx(2.16, abs=0.01)
    uncorrected = run("broyden", {"control.interaction": "desired"})
    assert uncorrected.converged and uncorrected.iterations == 1683


def test_learned_interaction_text_numbers():
    from vsdemo.control.estimation import learn_interaction
    base = load_lesson("ibvs-four-points")
    sim = vsdemo.Simulation(base)
    _, pinv = learn_interaction(lambda cMo: sim.task.value(sim.observe(cMo)), sim.task.error, base.cdMo, 30, 0.01, 0)
    reference = np.linalg.pinv(sim.law.L_star)
    assert np.linalg.norm(pinv - reference) / np.linalg.norm(reference) < 0.02
    learned = vsdemo.simulate(base.with_overrides({"control.interaction": "learned"}))
    assert learned.converged and learned.iterations == 440


def test_broyden_with_noise_blows_up_as_the_text_warns():
    r = run("broyden", {"noise.pixel_sigma": 0.5})
    assert r.stop_reason == "max_iterations"
    assert np.nanmax(r.estimate_error) > 1e3


def test_pose_from_four_points_text_numbers():
    homography = run("pose-from-four-points")
    assert homography.stop_reason == "max_iterations"
    assert homography.final_pose_error[0] == pytest.approx(1.36e-3, abs=0.01e-3)
    assert homography.final_pose_error[1] == pytest.approx(0.10, abs=0.005)
    iterative = run("pose-from-four-points", {"measurement.pose_method": "iterative"})
    assert iterative.final_pose_error[0] == pytest.approx(1.18e-3, abs=0.01e-3)
    assert iterative.final_pose_error[1] == pytest.approx(0.09, abs=0.005)
    ippe = run("pose-from-four-points", {"measurement.pose_method": "opencv_ippe"})
    assert ippe.final_pose_error[0] == pytest.approx(2.64e-3, abs=0.01e-3)
    assert np.median(ippe.error_norm[-100:]) > 4 * np.median(homography.error_norm[-100:])
    exact = run("pose-from-four-points", {"noise.pixel_sigma": 0.0, "control.max_iterations": 2000})
    assert exact.converged and exact.iterations == 455


def test_ibvs_on_measured_features_text_numbers():
    r = run("ibvs-on-measured-features")
    assert r.converged and r.iterations == 431
    translation, rotation = r.final_pose_error
    assert translation == pytest.approx(0.12e-3, abs=0.01e-3) and rotation == pytest.approx(0.01, abs=0.002)
    exact = run("ibvs-on-measured-features", {"measurement.source": "projection"})
    assert exact.iterations == 419
    lost = run("ibvs-on-measured-features", {"measurement.image_noise": 20.0})
    assert lost.stop_reason == "features_lost" and lost.iterations == 34
    assert lost.extra["lost_reason"].startswith("dot 3 not found")
    assert "features_lost" in vsdemo.simulate(load_lesson("ibvs-on-measured-features").with_overrides(
        {"measurement.image_noise": 20.0})).to_dict()["stop_reason"]


def test_image_processing_chain_text_numbers():
    import math

    import cv2

    from vsdemo.features import observe
    from vsdemo.features.moments import polygon_moments
    from vsdemo.vision import processing
    from vsdemo.vision.render import render_target

    scenario = load_lesson("image-processing-chain")
    target, camera, cMo = scenario.target.build(), scenario.camera, scenario.cMo

    def image(noise):
        return render_target(camera, target, cMo, style="blob", noise_sigma=noise, blur_sigma=0.8, seed=0)

    picture = image(4.0)
    valley = processing.valley_threshold(picture)
    assert valley.modes == (30, 170) and valley.threshold == 103
    assert cv2.threshold(picture, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)[0] == 102
    n, labels = processing.label_regions(processing.binarize(picture, valley.threshold, dark=True), 8)
    assert n - 1 == 1
    region = (labels == 1).astype(np.uint8)
    exact = polygon_moments(camera.normalized_to_pixel(observe(cMo, cMo, target.points, camera).xy), 2)
    area = int(region.sum())
    assert area == 20749 and round(exact[0, 0]) == 20885
    assert (area - exact[0, 0]) / exact[0, 0] == pytest.approx(-0.0065, abs=0.0001)
    centroid = np.array(processing.centroid(processing.region_moments(region, 1)))
    assert np.abs(centroid - exact[[1, 0], [0, 1]] / exact[0, 0]).max() < 0.02
    alpha = math.degrees(processing.orientation(processing.central_moments(region, 2)))
    a, xg, yg = exact[0, 0], exact[1, 0] / exact[0, 0], exact[0, 1] / exact[0, 0]
    exact_alpha = math.degrees(0.5 * math.atan2(2 * (exact[1, 1] - a * xg * yg),
                                                (exact[2, 0] - a * xg * xg) - (exact[0, 2] - a * yg * yg)))
    assert alpha == pytest.approx(-27.51, abs=0.005) and abs(alpha - exact_alpha) < 0.001
    noisy = image(20.0)
    assert processing.valley_threshold(noisy).threshold == 72
    assert cv2.threshold(noisy, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)[0] == 103
    n_noisy, _ = processing.label_regions(processing.binarize(noisy, 72, dark=True), 8)
    assert n_noisy - 1 == 1


def test_calibration_text_numbers():
    import cv2

    from vsdemo.vision.calibration import calibrate, error_vs_views, synthetic_views

    camera = load_lesson("calibration").camera
    objects, images, _ = synthetic_views(camera.K, [-0.1, 0.02], (640, 480), (18, 13), 0.014, 10, 0.3, 0)
    result = calibrate(objects, images, (640, 480))
    closed = result.closed_form.K
    assert (round(closed[0, 0], 1), round(closed[1, 1], 1)) == (789.2, 776.8)
    assert np.hypot(closed[0, 2] - 322.0, closed[1, 2] - 238.0) == pytest.approx(6.4, abs=0.05)
    assert (round(result.fx, 1), round(result.fy, 1)) == (801.7, 791.9)
    assert np.hypot(result.cx - 322.0, result.cy - 238.0) == pytest.approx(2.05, abs=0.01)
    assert result.rms == pytest.approx(0.42, abs=0.005)
    _, K, _, _, _ = cv2.calibrateCamera([o.astype(np.float32) for o in objects],
                                        [i.astype(np.float32).reshape(-1, 1, 2) for i in images], (640, 480),
                                        None, None, flags=cv2.CALIB_ZERO_TANGENT_DIST | cv2.CALIB_FIX_K3)
    assert np.abs(K - result.K).max() < 1e-4
    three = error_vs_views(objects, images, (640, 480), camera.K, views=[3])[0]
    assert three.closed_form_focal_error == pytest.approx(0.31, abs=0.005)
    assert three.closed_form_principal_error == pytest.approx(278, abs=1)
    assert three.focal_error < 0.002 and three.principal_error == pytest.approx(1.9, abs=0.05)
    # the calibration error of the lesson is the closed form's
    c = load_lesson("calibration").calibration
    assert c.fx_scale == pytest.approx(closed[0, 0] / 800.0, abs=1e-4)
    assert c.cx_offset == pytest.approx(closed[0, 2] - 322.0, abs=0.01)
    ibvs = run("calibration")
    assert ibvs.final_pose_error[0] == pytest.approx(0.14e-3, abs=0.01e-3)
    pbvs = run("calibration", {"control.law": "pbvs", "measurement.pose": "estimated"})
    assert pbvs.converged and pbvs.final_pose_error[0] == pytest.approx(0.013, abs=0.0005)
    exact = run("calibration", {"calibration": None, "control.law": "pbvs", "measurement.pose": "estimated"})
    assert exact.final_pose_error[0] < 1e-4


def test_omnidirectional_camera_text_numbers():
    omni = run("omnidirectional-camera")
    assert omni.converged and omni.in_view.min() == 4
    translation, rotation = omni.final_pose_error
    assert translation == pytest.approx(0.3e-3, abs=0.05e-3) and rotation == pytest.approx(0.03, abs=0.005)
    assert omni.condition[0] == pytest.approx(22, abs=0.5) and omni.condition[-1] == pytest.approx(64, abs=0.5)
    scenario = load_lesson("omnidirectional-camera")
    points_c = scenario.target.build().points @ scenario.cMo[:3, :3].T + scenario.cMo[:3, 3]
    off_axis = np.degrees(np.arccos(points_c[:, 2] / np.linalg.norm(points_c, axis=1)))
    assert off_axis.min() == pytest.approx(66.0, abs=0.1) and off_axis.max() == pytest.approx(81.2, abs=0.1)
    pinhole = run("omnidirectional-camera", {"camera.model": "pinhole", "camera.xi": None})
    assert pinhole.stop_reason == "out_of_view" and pinhole.iterations == 0
    assert np.degrees(np.arctan(320 / 300)) == pytest.approx(47, abs=0.5)


def test_unified_camera_settings_are_validated():
    base = load_lesson("omnidirectional-camera")
    with pytest.raises(vsdemo.ScenarioError, match="camera.xi"):
        base.with_overrides({"camera.xi": None})
    with pytest.raises(vsdemo.ScenarioError, match="camera.xi"):
        base.with_overrides({"camera.xi": 1.5})
    with pytest.raises(vsdemo.ScenarioError, match='camera.model = "unified"'):
        base.with_overrides({"features.type": "lines"})
    with pytest.raises(vsdemo.ScenarioError, match="measurement.source"):
        base.with_overrides({"measurement.source": "image"})


def test_eye_to_hand_text_numbers():
    from vsdemo.geometry import inverse, twist_transform
    exact = run("eye-to-hand", {"camera.extrinsic_error_deg": [0.0, 0.0, 0.0]})
    in_hand = run("ibvs-four-points")
    assert exact.iterations == in_hand.iterations == 419
    assert np.abs(exact.features - in_hand.features).max() < 1e-12
    # the command is the end-effector's twist v_e = -eVc v; the recorded velocity is the camera's
    # twist relative to the target (README, "The JSON result"), the same as the eye-in-hand run's
    for k in (0, 100):
        expected = -(twist_transform(inverse(in_hand.cMo[k])) @ in_hand.velocity[k])
        assert np.allclose(exact.command[k], expected, atol=1e-12)
        assert np.allclose(exact.velocity[k], in_hand.velocity[k], atol=1e-12)
    assert run("eye-to-hand").iterations == 453
    assert run("eye-to-hand", {"camera.extrinsic_error_deg": [0.0, 0.0, 60.0]}).iterations == 920
    failed = run("eye-to-hand", {"camera.extrinsic_error_deg": [0.0, 0.0, 100.0]})
    assert failed.stop_reason == "behind_camera"


def test_extrinsic_error_needs_eye_to_hand():
    with pytest.raises(vsdemo.ScenarioError, match="camera.extrinsic_error_deg"):
        load_lesson("ibvs-four-points").with_overrides({"camera.extrinsic_error_deg": [0.0, 0.0, 5.0]})


def _two_views(points):
    """Normalised images of object points in view 1 (the goal camera) and view 2 (the start camera)."""
    from vsdemo.geometry import inverse
    scenario = load_lesson("ibvs-four-points")
    def image(M):
        pc = points @ M[:3, :3].T + M[:3, 3]
        return pc[:, :2] / pc[:, 2:3]
    return image(scenario.cdMo), image(scenario.cMo), scenario.cMo @ inverse(scenario.cdMo), scenario


def _angle_deg(R):
    from vsdemo.geometry import thetau_from_rotation
    return float(np.degrees(np.linalg.norm(thetau_from_rotation(R))))


def test_homography_decomposition_text_numbers():
    from vsdemo.vision import homography
    x1, x2, c2Mc1, scenario = _two_views(scenario_points := load_lesson("homography-decomposition").target.build().points)
    solutions = homography.decompose_homography(homography.homography_dlt(x1, x2))
    assert len(solutions) == 4
    visible = homography.visible_solutions(solutions, x1, x2)
    assert len(visible) == 2
    true = min(visible, key=lambda s: _angle_deg(s.R @ c2Mc1[:3, :3].T))
    impostor = max(visible, key=lambda s: _angle_deg(s.R @ c2Mc1[:3, :3].T))
    assert _angle_deg(true.R @ c2Mc1[:3, :3].T) < 1e-9
    assert np.allclose(true.t_over_d, c2Mc1[:3, 3] / 0.75, atol=1e-9)
    assert np.allclose(true.t_over_d, [0.2805, 0.0893, 0.3618], atol=5e-5) and np.allclose(true.normal, [0, 0, 1])
    assert _angle_deg(impostor.R @ c2Mc1[:3, :3].T) == pytest.approx(17.2, abs=0.05)
    assert np.degrees(np.arccos(impostor.normal[2])) == pytest.approx(40, abs=0.5)
    # a third view (the camera half-way through the run) confirms the true normal only
    middle = run("homography-decomposition").cMo[200]
    pc = scenario_points @ middle[:3, :3].T + middle[:3, 3]
    xa = pc[:, :2] / pc[:, 2:3]
    auxiliary = homography.visible_solutions(homography.decompose_homography(homography.homography_dlt(x1, xa)), x1, xa)
    chosen, angle = homography.disambiguate_with_third_view(visible, auxiliary)
    assert np.allclose(chosen.normal, true.normal) and angle < 1e-6


def test_epipolar_geometry_text_numbers():
    from vsdemo.vision import epipolar
    square = load_lesson("epipolar-geometry").target.build().points
    x1, x2, c2Mc1, scenario = _two_views(square)
    E = epipolar.essential_from_pose(c2Mc1)
    assert np.abs(epipolar.epipolar_residuals(E, x1, x2)).max() < 1e-15
    e1, e2 = epipolar.epipoles(epipolar.fundamental_from_essential(E, scenario.camera.K))
    assert np.allclose(e1[:2], [1158, -100], atol=1) and np.allclose(e2[:2], [940, 438], atol=1)
    assert np.linalg.norm(c2Mc1[:3, 3]) == pytest.approx(0.35, abs=0.005)
    rng = np.random.default_rng(0)
    cloud = np.column_stack([rng.uniform(-0.1, 0.1, (12, 2)), rng.uniform(-0.05, 0.05, 12)])
    X1, X2, _, _ = _two_views(cloud)
    recovered, in_front = epipolar.pose_from_essential(epipolar.essential_eight_point(X1, X2), X1, X2)
    assert in_front == 12 and _angle_deg(recovered[:3, :3] @ c2Mc1[:3, :3].T) < 1e-9
    direction = c2Mc1[:3, 3] / np.linalg.norm(c2Mc1[:3, 3])
    assert np.allclose(recovered[:3, 3] / np.linalg.norm(recovered[:3, 3]), direction, atol=1e-9)


def test_triangulation_text_numbers():
    from vsdemo.geometry import inverse
    from vsdemo.vision.triangulation import triangulate
    rng = np.random.default_rng(0)
    cloud = np.column_stack([rng.uniform(-0.1, 0.1, (12, 2)), rng.uniform(-0.05, 0.05, 12)])
    X1, X2, c2Mc1, scenario = _two_views(cloud)
    truth = cloud @ scenario.cdMo[:3, :3].T + scenario.cdMo[:3, 3]
    assert np.abs(triangulate(X1, X2, inverse(c2Mc1)) - truth).max() < 1e-14
    errors = []
    for seed in range(20):
        noise = np.random.default_rng(seed)
        noisy = triangulate(X1 + noise.normal(0, 0.5 / 800, X1.shape), X2 + noise.normal(0, 0.5 / 800, X2.shape),
                            inverse(c2Mc1))
        errors.append(np.linalg.norm(noisy - truth, axis=1))
    errors = np.concatenate(errors)
    assert errors.mean() == pytest.approx(2.6e-3, abs=0.05e-3) and errors.max() == pytest.approx(8.8e-3, abs=0.05e-3)
    assert truth[:, 2].mean() == pytest.approx(0.75, abs=0.01)


def test_triangulation_display_numbers_along_the_run():
    """The app's triangulation: 3.7 mm at the start (350 mm apart), 11.7 mm at iteration 100 (72 mm),
    no depth below a millimetre; against cv2.triangulatePoints on the same noisy pixels."""
    import cv2

    from vsdemo import views

    scenario = load_lesson("triangulation")
    assert scenario.lesson.show == ("triangulation",)
    result = vsdemo.simulate(scenario)
    points = scenario.target.build().points
    text = scenario.lesson.text
    for k, baseline_mm, error_mm in ((0, 350, 3.7), (100, 72, 11.7)):
        view = views.triangulation_view(scenario.camera, scenario.cdMo, result.cMo[k], points)
        assert round(view.baseline * 1000) == baseline_mm and round(view.errors.mean() * 1000, 1) == error_mm
        assert f"{baseline_mm} mm" in text and f"{error_mm} mm" in text
    # the same pixels through OpenCV give the same points
    rng = np.random.default_rng(0)
    camera = scenario.camera
    pixels = [camera.normalized_to_pixel(camera.project_normalized(
        points @ cMo[:3, :3].T + cMo[:3, 3])) + rng.normal(0.0, 0.5, (4, 2)) for cMo in (scenario.cdMo, result.cMo[0])]
    P = [camera.K @ cMo[:3] for cMo in (scenario.cdMo, result.cMo[0])]
    X = cv2.triangulatePoints(P[0], P[1], pixels[0].T, pixels[1].T)
    opencv = (X[:3] / X[3]).T
    view = views.triangulation_view(scenario.camera, scenario.cdMo, result.cMo[0], points)
    assert np.abs(view.points_w - opencv).max() < 2e-4      # two least squares of the same rays: within 0.2 mm
    view = views.triangulation_view(scenario.camera, scenario.cdMo, result.cMo[300], points)
    assert round(view.baseline * 1000, 1) == 1.2 and round(view.errors.mean(), 1) == 0.7
    assert "iteration 300, 1.2 mm apart" in text and "0.7 m off on average" in text
    centres = np.linalg.inv(result.cMo)[:, :3, 3]
    closest = int(np.argmax(np.linalg.norm(centres - np.linalg.inv(scenario.cdMo)[:3, 3], axis=1) < 1e-3))
    assert closest > 0
    late = views.triangulation_view(scenario.camera, scenario.cdMo, result.cMo[closest], points)
    assert np.isnan(late.points_w).all() and "too close to give a depth" in late.readout and len(late.rays) == 0
