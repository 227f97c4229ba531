"""Stereo visual servoing with a single point (Cervera, Berry & Martinet, seed 002): the rig,
the 3D point from disparity, the seven laws' interaction matrices, and what the simulation
shows about the persistent rotation about the optical axis under calibration error."""

import math

import numpy as np
import pytest

from vsdemo.geometry import exp_se3, inverse, pose
from vsdemo.stereo import (LAWS, PAPER_DESIRED_CENTRED, REPRESENTATIVE_ERROR, CalibrationError, StereoRig,
                           degrees, depth_from_disparity, figures, mean_abs_omega_z, paper_rig, phase,
                           point_depth_direct_interaction, point_from_disparity,
                           point_from_disparity_jacobian, rig_fundamental, secondary_velocity)
from vsdemo.vision.epipolar import epipolar_lines, epipolar_residuals, essential_from_pose
from vsdemo.vision.triangulation import triangulate, triangulate_parallel_rig

SEEDS = range(5)
EXACT_IN_E = [name for name, law in LAWS.items() if law.twist_frame == "e"]


def tilted_rig(seed):
    """The paper's rig, but mounted on the end-effector with an arbitrary (nominal) eMrig."""
    rng = np.random.default_rng(100 + seed)
    return StereoRig(eMrig=pose(rng.uniform(-0.1, 0.1, 3), rng.uniform(-0.3, 0.3, 3)))


def random_point_e(rig, seed):
    """A point 0.4 to 0.9 m in front of the rig, in view of both cameras, in frame e."""
    rng = np.random.default_rng(seed)
    P_rig = np.array([rng.uniform(-0.1, 0.1), rng.uniform(-0.08, 0.08), rng.uniform(0.4, 0.9)])
    P_e = rig.eMrig[:3, :3] @ P_rig + rig.eMrig[:3, 3]
    assert rig.in_images(rig.project(P_e))
    return P_e


def normalised_pair(rig, P_e):
    xy = rig.centred(rig.project(P_e)) / (rig.left.fx, rig.left.fy, rig.right.fx, rig.right.fy)
    return xy[:2].reshape(1, 2), xy[2:].reshape(1, 2)


# ---------------------------------------------------------------- the rig and the 3D point


def test_paper_numbers_and_equation_5():
    rig = paper_rig()
    assert (rig.left.fx, rig.left.fy, rig.baseline) == (300.0, 450.0, 0.118)
    X, Y, Z = 0.03, -0.02, 0.6
    ul, vl, ur, vr = rig.centred(rig.project([X, Y, Z]))
    b, Fu, Fv = 0.118, 300.0, 450.0
    assert np.allclose([ul, vl, ur, vr], [(Fu * X + Fu * b / 2) / Z, Fv * Y / Z, (Fu * X - Fu * b / 2) / Z, Fv * Y / Z],
                       atol=1e-12)
    # the desired pair (+-40, 0) is a point on the rig axis at Z* = b Fu / 80
    assert np.allclose(point_from_disparity(rig.uncentred(PAPER_DESIRED_CENTRED), rig), [0.0, 0.0, 0.4425])


@pytest.mark.parametrize("seed", SEEDS)
def test_point_from_disparity_matches_triangulation(seed):
    rig = paper_rig()
    P_e = random_point_e(rig, seed)
    s = rig.project(P_e)
    x_l, x_r = normalised_pair(rig, P_e)
    P_hat = point_from_disparity(s, rig)
    # the notes' closed form gives the point in the left camera frame: the rig frame is b/2 to its right
    parallel = triangulate_parallel_rig(x_l, x_r, rig.baseline)[0] + (-0.5 * rig.baseline, 0.0, 0.0)
    general = triangulate(x_l, x_r, rig.lMe @ rig.eMr)[0]          # c1Mc2 = lMr
    general_e = rig.eMl[:3, :3] @ general + rig.eMl[:3, 3]
    assert np.abs(P_hat - P_e).max() < 1e-12
    assert np.abs(P_hat - parallel).max() < 1e-12
    assert np.abs(P_hat - general_e).max() < 1e-12
    assert abs(depth_from_disparity(s, rig) - P_e[2]) < 1e-12


@pytest.mark.parametrize("seed", SEEDS)
def test_point_from_disparity_in_a_tilted_end_effector_frame_matches_triangulation(seed):
    rig = tilted_rig(seed)
    P_e = random_point_e(rig, seed)
    x_l, x_r = normalised_pair(rig, P_e)
    general = triangulate(x_l, x_r, rig.lMe @ rig.eMr)[0]
    assert np.abs(point_from_disparity(rig.project(P_e), rig) - (rig.eMl[:3, :3] @ general + rig.eMl[:3, 3])).max() < 1e-12


@pytest.mark.parametrize("seed", SEEDS)
def test_point_from_disparity_jacobian_matches_finite_differences(seed):
    rig = tilted_rig(seed)
    s = rig.project(random_point_e(rig, seed))
    h = 1e-4
    numeric = np.column_stack([(point_from_disparity(s + h * dk, rig) - point_from_disparity(s - h * dk, rig)) / (2 * h)
                               for dk in np.eye(4)])
    assert np.abs(point_from_disparity_jacobian(s, rig) - numeric).max() < 1e-9


# ---------------------------------------------------------------- epipolar geometry of the rig


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("error", [CalibrationError(), REPRESENTATIVE_ERROR], ids=["nominal", "miscalibrated"])
def test_epipolar_constraint_holds_for_the_rig_images(seed, error):
    rig = error.apply(paper_rig())
    P_e = random_point_e(paper_rig(), seed)
    s = rig.project(P_e)
    x_l, x_r = normalised_pair(rig, P_e)
    assert abs(epipolar_residuals(essential_from_pose(rig.rMl), x_l, x_r)[0]) < 1e-12
    # in pixels: the epipolar line of the left point passes through the right point
    line = epipolar_lines(rig_fundamental(rig), s[:2].reshape(1, 2), from_image=1)[0]
    assert abs(line @ np.append(s[2:], 1.0)) < 1e-9     # pixels; 1e-12 of the ~300-pixel scale
    assert abs(line @ np.append(s[2:], 1.0)) / np.abs(s).max() < 1e-12


def test_nominal_epipolar_lines_are_the_rows_and_misalignment_breaks_them():
    nominal = paper_rig()
    F = rig_fundamental(nominal)
    P_e = [0.02, 0.03, 0.5]
    good, bad = nominal.project(P_e), REPRESENTATIVE_ERROR.apply(nominal).project(P_e)
    line = epipolar_lines(F, good[:2].reshape(1, 2))[0]
    assert np.allclose(line[:2] / line[1], [0.0, 1.0]) and abs(line @ np.append(good[2:], 1.0)) < 1e-9
    # the true rig's pair is off the nominal line by pixels: v_l != v_r
    assert abs(epipolar_lines(F, bad[:2].reshape(1, 2))[0] @ np.append(bad[2:], 1.0)) > 3.0


# ---------------------------------------------------------------- interaction matrices


def feature_after(law, rig, P_e, eMe_new):
    """The law's feature measured after the end-effector moved to eMe_new (old e -> new e)."""
    P_new = (inverse(eMe_new) @ np.append(P_e, 1.0))[:3]
    return law.feature(rig.project(P_new), rig)


def twist_finite_differences(law, rig, P_e, camera_eMc=None, h=1e-6):
    """d feature / d twist (6 columns): the e twist, or the twist of the camera at ``camera_eMc``."""
    cols = []
    for k in range(6):
        moves = []
        for sign in (1.0, -1.0):
            step = exp_se3(sign * h * np.eye(6)[k])
            eMe = step if camera_eMc is None else camera_eMc @ step @ inverse(camera_eMc)
            moves.append(feature_after(law, rig, P_e, eMe))
        cols.append((moves[0] - moves[1]) / (2 * h))
    return np.column_stack(cols)


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("name", EXACT_IN_E)
def test_interaction_matrix_matches_finite_differences_along_the_end_effector_twist(name, seed):
    law, rig = LAWS[name], tilted_rig(seed)
    P_e = random_point_e(rig, seed)
    L = law.interaction(rig.project(P_e), rig)
    numeric = twist_finite_differences(law, rig, P_e)
    assert np.abs(L - numeric).max() < 1e-6 * max(1.0, np.abs(L).max())


@pytest.mark.parametrize("seed", SEEDS)
def test_simplified_stereo_blocks_are_each_cameras_own_interaction(seed):
    law, rig = LAWS["simplified_stereo_2d_point"], tilted_rig(seed)
    P_e = random_point_e(rig, seed)
    L = law.interaction(rig.project(P_e), rig)
    left = twist_finite_differences(law, rig, P_e, camera_eMc=rig.eMl)
    right = twist_finite_differences(law, rig, P_e, camera_eMc=rig.eMr)
    assert np.abs(L[:2] - left[:2]).max() < 1e-6 * np.abs(L).max()
    assert np.abs(L[2:] - right[2:]).max() < 1e-6 * np.abs(L).max()
    # and it is not the end-effector interaction: that is what eq. (11) neglects
    assert np.abs(L - twist_finite_differences(law, rig, P_e)).max() > 1e-2 * np.abs(L).max()


@pytest.mark.parametrize("seed", SEEDS)
def test_camera_frame_z_law_rows(seed):
    """Eq. (17): the image rows are the right camera's; the z row combines each camera's own u row."""
    law, rig = LAWS["point_2d_z_camera"], tilted_rig(seed)
    P_e = random_point_e(rig, seed)
    s = rig.project(P_e)
    L = law.interaction(s, rig)
    right = twist_finite_differences(law, rig, P_e, camera_eMc=rig.eMr)
    assert np.abs(L[:2] - right[:2]).max() < 1e-6 * np.abs(L).max()
    raw = LAWS["simplified_stereo_2d_point"]
    u_l = twist_finite_differences(raw, rig, P_e, camera_eMc=rig.eMl)[0]
    u_r = twist_finite_differences(raw, rig, P_e, camera_eMc=rig.eMr)[2]
    d = rig.centred(s)[0] - rig.centred(s)[2]
    assert np.abs(L[2] + rig.baseline * rig.left.fx / d**2 * (u_l - u_r)).max() < 1e-6 * np.abs(L[2]).max()


@pytest.mark.parametrize("seed", SEEDS)
def test_direct_combination_is_exact_for_the_right_camera_twist(seed):
    law, rig = LAWS["point_2d_z_direct"], tilted_rig(seed)
    P_e = random_point_e(rig, seed)
    s = rig.project(P_e)
    numeric = twist_finite_differences(law, rig, P_e, camera_eMc=rig.eMr)
    L = law.interaction(s, rig)
    assert np.abs(L - numeric).max() < 1e-6 * np.abs(L).max()
    printed = point_depth_direct_interaction(s, rig, as_printed=True)
    assert np.abs(printed - numeric).max() > 1.0          # the printed entry (2, 4) is not the derivative


def test_stereo_2d_point_interaction_has_rank_3_on_consistent_data_and_4_on_miscalibrated_data():
    nominal = paper_rig()
    L = LAWS["stereo_2d_point"].interaction
    S_good = np.linalg.svd(L(nominal.project([0.02, 0.01, 0.5]), nominal), compute_uv=False)
    S_bad = np.linalg.svd(L(REPRESENTATIVE_ERROR.apply(nominal).project([0.02, 0.01, 0.5]), nominal), compute_uv=False)
    assert S_good[3] < 1e-12 * S_good[0]
    assert 1e-4 * S_bad[0] < S_bad[3] < 1e-2 * S_bad[0]


# ---------------------------------------------------------------- the laws as pure functions


@pytest.mark.parametrize("name", list(LAWS))
def test_each_law_is_zero_at_the_goal_and_proportional_to_the_gain(name):
    law, rig = LAWS[name], paper_rig()
    s_star = rig.uncentred(PAPER_DESIRED_CENTRED)
    s = rig.project([0.03, -0.02, 0.6])
    assert np.abs(law(s_star, s_star, rig, gain=1.0)).max() == 0.0
    v1, v2 = law(s, s_star, rig, gain=1.0), law(s, s_star, rig, gain=0.5)
    assert np.allclose(v2, 0.5 * v1, rtol=1e-12, atol=1e-15) and np.linalg.norm(v1) > 0.01


def test_secondary_velocity_is_the_papers_circle():
    A, w = 0.6, math.pi / 5
    for t in (0.0, 1.3, 4.0):
        assert np.allclose(secondary_velocity(t), [A * w * math.cos(w * t), -A * w * math.sin(w * t), 0, 0, 0, 0])


# ---------------------------------------------------------------- the simulation and the finding
#
# The study's run is the stereo-seven-laws lesson on the one loop (vsdemo.simulate); ``study_run``
# sets its law, its rig error (a CalibrationError, written as the scenario's [calibration] table),
# its inverse and its phases.


def _calibration_table(error):
    return {"left_misalignment_deg": np.degrees(error.left_misalignment).tolist(),
            "right_misalignment_deg": np.degrees(error.right_misalignment).tolist(),
            "left_focal_scale": list(error.left_focal_scale), "right_focal_scale": list(error.right_focal_scale),
            "left_principal_offset": list(error.left_principal_offset),
            "right_principal_offset": list(error.right_principal_offset), "baseline_error": error.baseline_error}


def study_run(law, error=None, *, plain=False, secondary=True, gain=1.0, rank=None):
    import vsdemo
    from vsdemo.lessons import load_lesson

    overrides = {"control.law": law, "control.gain": gain, "calibration": _calibration_table(error or CalibrationError())}
    if plain:
        overrides["control.inverse"] = "plain"
    if not secondary:
        overrides.update({"secondary": None, "control.max_iterations": 300})
    simulation = vsdemo.Simulation(load_lesson("stereo-seven-laws").with_overrides(overrides))
    if rank is not None:  # a rank of our own choosing, past the scenario's design_rank | plain
        simulation.parts.law.rank = rank
    return simulation.run()


def compare_laws(error):
    return {name: study_run(name, error) for name in LAWS}


def omega_z_last_50(r):
    return mean_abs_omega_z(r.command[:, 5], phase(r)[:r.iterations], 0, 50)


@pytest.fixture(scope="module")
def calibrated():
    return compare_laws(CalibrationError())


@pytest.fixture(scope="module")
def miscalibrated():
    return compare_laws(REPRESENTATIVE_ERROR)


def test_simulation_records_one_entry_per_iteration(calibrated):
    from vsdemo.views import stereo_world_cameras

    r = calibrated["stereo_2d_point"]
    assert r.iterations == 600 and r.stop_reason == "max_iterations"
    # the README's loop ("Conventions"): measurements 0..600, steps 0..599
    assert r.cMo.shape == (601, 4, 4) and r.features.shape == (601, 4) and r.command.shape == (600, 6)
    assert r.series["law_error"].shape == (601, 4) and calibrated["point_3d"].series["law_error"].shape == (601, 3)
    assert np.allclose(np.diff(r.t), 0.033)
    assert phase(r).sum() == 301 and phase(r)[:r.iterations].sum() == 300 and r.in_view.all()
    wMl, wMr = stereo_world_cameras(r)
    assert np.allclose(np.linalg.norm(wMl[:, :3, 3] - wMr[:, :3, 3], axis=1), 0.118)
    # the first step applies v_0 exactly: wMe_1 = wMe_0 exp(v_0 dt) (the rig frame is e here)
    wMe = [inverse(eMo) for eMo in r.cMo[:2]]
    assert np.allclose(wMe[1], wMe[0] @ exp_se3(r.command[0] * 0.033))


@pytest.mark.parametrize("name", list(LAWS))
def test_every_law_converges_and_stops_rotating_without_calibration_error(calibrated, name):
    summary = figures(calibrated[name])
    assert summary["image_error_positioning"] < 0.01                 # pixels, after 300 iterations
    assert summary["omega_z_positioning"] < 1e-6
    assert summary["omega_z_secondary"] < 3e-3


def test_secondary_task_moves_the_rig_on_a_sphere_about_the_point(calibrated):
    r = calibrated["stereo_2d_point"]
    origins = np.array([inverse(eMo)[:3, 3] for eMo in r.cMo[phase(r) == 1]])
    distance = np.linalg.norm(origins, axis=1)                      # the point is the world origin
    assert np.abs(distance - 0.4425).max() < 1e-3
    # min-norm projection: the orbit's radius is about 0.2 A Z*^2 / (1 + Z*^2) = 2 cm
    radius = np.linalg.norm(origins - origins.mean(axis=0), axis=1).mean()
    assert 0.015 < radius < 0.025
    assert figures(r)["image_error_secondary"] < 0.01


def test_simplified_stereo_law_keeps_rotating_about_the_optical_axis_with_a_miscalibrated_rig(miscalibrated):
    r = miscalibrated["simplified_stereo_2d_point"]
    summary = figures(r)
    assert 0.05 < summary["omega_z_positioning"] < 0.08             # rad/s, measured 0.062
    assert 0.05 < summary["omega_z_secondary"] < 0.08
    # the image converges (to a residual set by the calibration error), the rotation does not stop
    assert summary["image_error_positioning"] < 6.0
    assert summary["speed_positioning"] == pytest.approx(summary["omega_z_positioning"], rel=1e-2)
    assert np.degrees(np.sum(r.command[:, 5] * r.dt)) > 60.0     # more than 60 degrees over the run


@pytest.mark.parametrize("name", [n for n in LAWS if n != "simplified_stereo_2d_point"])
def test_the_other_laws_stop_rotating_with_a_miscalibrated_rig(miscalibrated, name):
    summary = figures(miscalibrated[name])
    assert summary["omega_z_positioning"] < 1e-5
    assert summary["omega_z_secondary"] < 3e-3                      # laws (17), (18): a 2e-3 oscillation
    assert summary["speed_positioning"] < 1e-3
    assert summary["image_error_positioning"] < 8.0                 # the residual: s* is unreachable


def test_simplified_rotation_matches_the_closed_form():
    """A right camera pitched by a: v_r - v_l = Fv a at the goal; only the omega_z column of
    eq. (11) separates v_l from v_r, with weight u* Fv / Fu each, so omega_z = lambda Fu a / (2 u*)."""
    for angle_deg, gain in ((0.5, 1.0), (1.0, 1.0), (1.0, 0.5)):
        error = CalibrationError(right_misalignment=degrees([angle_deg, 0.0, 0.0]))
        predicted = gain * 300.0 * math.radians(angle_deg) / (2 * 40.0)
        r = study_run("simplified_stereo_2d_point", error, secondary=False, gain=gain)
        assert omega_z_last_50(r) == pytest.approx(predicted, rel=0.015)


@pytest.mark.parametrize("error, rotates", [
    (CalibrationError(left_focal_scale=(1.03, 0.97), right_focal_scale=(0.97, 1.03)), False),
    (CalibrationError(baseline_error=0.003), False),
    (CalibrationError(right_misalignment=degrees([0.0, 1.0, 0.0])), False),                 # yaw
    (CalibrationError(left_misalignment=degrees([1.0, 0.0, 0.0]),
                      right_misalignment=degrees([1.0, 0.0, 0.0])), False),                 # common pitch
    (CalibrationError(right_misalignment=degrees([1.0, 0.0, 0.0])), True),                  # relative pitch
    (CalibrationError(right_misalignment=degrees([0.0, 0.0, 1.0])), True),                  # relative roll
    (CalibrationError(left_principal_offset=(0.0, -5.0), right_principal_offset=(0.0, 5.0)), True),
], ids=["focal", "baseline", "yaw", "common-pitch", "relative-pitch", "relative-roll", "v0"])
def test_only_errors_that_break_the_nominal_epipolar_constraint_make_the_simplified_law_rotate(error, rotates):
    omega_z = omega_z_last_50(study_run("simplified_stereo_2d_point", error, secondary=False))
    assert (omega_z > 5e-3) if rotates else (omega_z < 1e-5)


def test_plain_pseudo_inverse_makes_the_stereo_2d_point_law_spin_and_retreat():
    """The modelling choice that decides law (1): its L has a fourth singular value (1/1900 of the
    largest at the start, 1/680 once it spins and retreats) on miscalibrated data, and the plain
    L^+ inverts it."""
    r = study_run("stereo_2d_point", REPRESENTATIVE_ERROR, plain=True)
    sv = r.series["singular_values"]
    assert omega_z_last_50(r) > 10.0                               # rad/s, measured 15.65
    assert round(sv[0, 0] / sv[0, 3], -2) == 1900
    assert r.series["z_hat"][299] > 4.0                            # from 0.56 m: it retreats
    assert (sv[299, 3] / sv[299, 0]) < 2e-3


def test_truncating_the_simplified_law_to_rank_3_removes_its_rotation():
    r = study_run("simplified_stereo_2d_point", REPRESENTATIVE_ERROR, rank=3)
    assert omega_z_last_50(r) < 1e-4 and mean_abs_omega_z(r.command[:, 5], phase(r)[:r.iterations], 1) < 1e-4


def test_plain_pseudo_inverse_changes_nothing_for_the_other_laws():
    for name in LAWS:
        if name == "stereo_2d_point":
            continue
        design = study_run(name, REPRESENTATIVE_ERROR, secondary=False)
        plain = study_run(name, REPRESENTATIVE_ERROR, secondary=False, plain=True)
        assert np.allclose(design.command, plain.command, atol=1e-9)


def test_pseudo_inverse_is_numpys_or_truncated_at_the_rank():
    from vsdemo.stereo import pseudo_inverse

    rng = np.random.default_rng(7)
    L = rng.normal(size=(4, 6))
    assert np.allclose(pseudo_inverse(L), np.linalg.pinv(L), atol=1e-12)
    U, S, Vt = np.linalg.svd(L, full_matrices=False)
    L3 = (U[:, :3] * S[:3]) @ Vt[:3]                     # the best rank-3 approximation
    assert np.allclose(pseudo_inverse(L, 3), np.linalg.pinv(L3), atol=1e-10)
    assert np.allclose(pseudo_inverse(np.zeros((4, 6))), 0.0)
