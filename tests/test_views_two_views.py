"""vsdemo.views, the two-view lessons: epipolar view, homography candidates (ghost cameras), stereo frame.

Checked against the equations the drawings must satisfy (each epipolar line
through its matching point, each epipole the image of the other camera's
centre, the true ghost camera at the true pose) and against OpenCV
(computeCorrespondEpilines, decomposeHomographyMat,
filterHomographyDecompByVisibleRefpoints).
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from vsdemo import views
from vsdemo.camera import PinholeCamera
from vsdemo.geometry import inverse, pose, pose_from_vector, thetau_from_rotation
from vsdemo.targets import point_cloud, square

CAMERA = PinholeCamera()
OTHER_CAMERA = PinholeCamera(fx=650.0, fy=640.0, cx=300.0, cy=250.0, width=600, height=500)
#: the homography-decomposition (and epipolar-geometry) lesson's poses
START = pose_from_vector([0.15, -0.1, 1.0, 10, -10, 50])
GOAL = pose_from_vector([0, 0, 0.75, 0, 0, 0])
SQUARE = square(0.2).points
CLOUD = point_cloud(np.random.default_rng(7).uniform(-0.15, 0.15, (12, 3))).points


def random_pose(rng: np.random.Generator) -> np.ndarray:
    """A camera about 1 m in front of the object origin, looking roughly at it."""
    return pose(rng.uniform(-0.1, 0.1, 3) + (0.0, 0.0, rng.uniform(0.7, 1.3)), rng.uniform(-0.3, 0.3, 3))


def distance_to_line(point: np.ndarray, segment: np.ndarray) -> float:
    """Distance (px) of a point to the infinite line through a (2, 2) segment."""
    d = segment[1] - segment[0]
    r = point - segment[0]
    return abs(d[0] * r[1] - d[1] * r[0]) / float(np.linalg.norm(d))


def in_image(camera: PinholeCamera, p: np.ndarray) -> bool:
    return bool(np.all(np.isfinite(p)) and camera.in_image(p))


# --------------------------------------------------------------------------- epipolar view


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("points_o", [SQUARE, CLOUD], ids=["square", "cloud"])
def test_each_epipolar_line_passes_through_its_matching_point(seed, points_o):
    rng = np.random.default_rng(seed)
    view = views.epipolar_view(CAMERA, random_pose(rng), OTHER_CAMERA, random_pose(rng), points_o)
    assert not view.degenerate
    assert len(view.lines_in_1) == len(view.lines_in_2) == len(points_o)
    worst, drawn = 0.0, 0
    for i in range(len(points_o)):
        p1, p2 = view.points1[i], view.points2[i]
        # unclipped lines: signed distances (a^2 + b^2 = 1)
        worst = max(worst, abs(view.line_equations_in_1[i] @ (*p1, 1.0)), abs(view.line_equations_in_2[i] @ (*p2, 1.0)))
        for segment, point, camera in ((view.lines_in_1[i], p1, CAMERA), (view.lines_in_2[i], p2, OTHER_CAMERA)):
            if in_image(camera, point):  # a line through a point of the image crosses the image
                assert segment is not None
                assert np.all((segment >= -1e-9) & (segment <= (camera.width + 1e-9, camera.height + 1e-9)))
                worst = max(worst, distance_to_line(point, segment))
                drawn += 1
    assert drawn >= len(points_o)
    assert worst < 1e-9


@pytest.mark.parametrize("seed", range(4))
def test_epipolar_lines_agree_with_opencv(seed):
    rng = np.random.default_rng(100 + seed)
    view = views.epipolar_view(CAMERA, random_pose(rng), OTHER_CAMERA, random_pose(rng), CLOUD)
    pairs = ((1, view.points1, view.line_equations_in_2), (2, view.points2, view.line_equations_in_1))
    for which, points, ours in pairs:
        theirs = cv2.computeCorrespondEpilines(points.reshape(-1, 1, 2), which, view.F).reshape(-1, 3)
        theirs = theirs / np.linalg.norm(theirs[:, :2], axis=1, keepdims=True)
        sign = np.sign(np.sum(ours * theirs, axis=1, keepdims=True))
        assert np.max(np.abs(ours - sign * theirs)) < 1e-9


@pytest.mark.parametrize("seed", range(6))
def test_epipoles_are_the_images_of_the_other_camera_centre(seed):
    rng = np.random.default_rng(200 + seed)
    c1Mo, c2Mo = random_pose(rng), random_pose(rng)
    view = views.epipolar_view(CAMERA, c1Mo, OTHER_CAMERA, c2Mo, SQUARE)
    for camera, cMo, other, epipole in ((CAMERA, c1Mo, c2Mo, view.epipole1), (OTHER_CAMERA, c2Mo, c1Mo, view.epipole2)):
        centre = (cMo @ inverse(other))[:3, 3]  # the other camera's optical centre in this camera's frame
        expected = (camera.K @ centre)[:2] / centre[2]
        assert epipole is not None
        assert np.linalg.norm(epipole - expected) < 1e-6 * max(1.0, float(np.linalg.norm(expected)))
    c2Mc1 = c2Mo @ inverse(c1Mo)
    assert view.baseline == pytest.approx(np.linalg.norm(c2Mc1[:3, 3]), abs=1e-15)
    E = np.cross(c2Mc1[:3, 3][:, None], c2Mc1[:3, :3], axis=0)  # [t]x R, column by column
    assert np.allclose(view.E, E, atol=1e-15)
    x1 = np.column_stack([CAMERA.pixel_to_normalized(view.points1), np.ones(4)])
    x2 = np.column_stack([OTHER_CAMERA.pixel_to_normalized(view.points2), np.ones(4)])
    assert np.max(np.abs(np.einsum("ni,ij,nj->n", x2, view.E, x1))) < 1e-15


def test_the_lesson_epipoles_and_readout():
    view = views.epipolar_view(CAMERA, GOAL, CAMERA, START, SQUARE)
    assert view.epipole1.round().tolist() == [1158.0, -100.0]  # the epipolar-geometry lesson's text
    assert view.epipole2.round().tolist() == [940.0, 438.0]
    assert "(1158.3, -99.5) px" in view.readout and "349.8 mm" in view.readout
    assert f"{view.E[0, 0]:7.3f}" in view.readout


def test_a_short_baseline_prints_e_up_to_its_scale_and_says_the_epipoles_cannot_be_measured():
    nudged = pose([1e-4, 0.0, 0.0]) @ GOAL  # 0.1 mm sideways, the square 0.75 m away
    view = views.epipolar_view(CAMERA, GOAL, CAMERA, nudged, SQUARE)
    assert not view.degenerate and abs(view.baseline - 1e-4) < 1e-12
    assert "E / ‖t‖" in view.readout and "0.1 mm" in view.readout
    scaled = view.E / view.baseline
    assert f"{scaled[np.unravel_index(np.abs(scaled).argmax(), scaled.shape)]:7.3f}".strip() != "0.000"
    assert f"{scaled[1, 2]:7.3f}" in view.readout  # the matrix printed is E / ||t||, whose entries are ~1
    assert "would move them by about 750 px" in view.readout  # 0.1 px x 0.75 m / 0.1 mm
    wide = views.epipolar_view(CAMERA, GOAL, CAMERA, START, SQUARE)  # the lesson's 350 mm: E as it is
    assert "E / ‖t‖" not in wide.readout


def test_a_pure_rotation_is_degenerate_without_raising():
    turned = pose([0.0, 0.0, 0.0], np.radians([5.0, -3.0, 20.0])) @ GOAL  # same optical centre
    view = views.epipolar_view(CAMERA, GOAL, CAMERA, turned, SQUARE)
    assert view.degenerate and view.baseline < 1e-9
    assert np.all(view.E == 0.0) and np.all(view.F == 0.0)
    assert view.lines_in_1 == view.lines_in_2 == (None,) * 4
    assert view.epipole1 is None and view.epipole2 is None
    assert "coincide" in view.readout and "undefined" in view.readout
    assert np.all(np.isfinite(view.points2))


def test_sideways_motion_puts_the_epipoles_at_infinity():
    view = views.epipolar_view(CAMERA, GOAL, CAMERA, pose([-0.1, 0.05, 0.0]) @ GOAL, SQUARE)
    assert not view.degenerate
    assert view.epipole1 is None and view.epipole2 is None
    assert view.readout.count("at infinity") == 2
    for segment in view.lines_in_2:  # parallel lines, along the motion (-0.1, 0.05): slope -1/2
        d = segment[1] - segment[0]
        assert d[1] / d[0] == pytest.approx(-0.5, abs=1e-12)


def test_points_behind_a_camera_keep_the_index_correspondence():
    behind = np.vstack([SQUARE, [[0.0, 0.0, -2.0]]])  # 2 m behind the plate: behind the goal camera
    view = views.epipolar_view(CAMERA, GOAL, CAMERA, START, behind)
    assert len(view.lines_in_1) == len(view.lines_in_2) == 5
    assert view.lines_in_2[4] is None and np.all(np.isnan(view.points1[4]))
    assert all(segment is not None for segment in view.lines_in_2[:4])


# --------------------------------------------------------------------------- homography candidates


def test_the_lesson_decomposition_four_candidates_two_visible_one_true():
    found = views.homography_candidates(CAMERA, GOAL, START, SQUARE)
    assert len(found.candidates) == 4
    assert sum(c.visible for c in found.candidates) == 2
    true = [c for c in found.candidates if c.is_true]
    assert len(true) == 1 and true[0].visible
    assert np.max(np.abs(true[0].wMc - inverse(START))) < 1e-9
    assert true[0].rotation_error_deg < 1e-9 and true[0].normal_error_deg < 1e-9
    assert np.allclose(true[0].normal_w, [0.0, 0.0, 1.0], atol=1e-12)  # the plate's normal, towards the goal camera
    assert found.distance == pytest.approx(0.75, abs=1e-12)
    (impostor,) = [c for c in found.candidates if c.visible and not c.is_true]
    assert round(impostor.rotation_error_deg, 1) == 17.2  # the lesson text says so
    assert round(impostor.normal_error_deg) == 40
    assert "impostor (turned 17.2°)" in impostor.label and "true motion" in true[0].label
    assert all("rejected" in c.label for c in found.candidates if not c.visible)
    # each ghost reproduces the homography: H = R + (t/d) n^T
    for c in found.candidates:
        assert np.allclose(c.motion.homography(), found.H, atol=1e-9)
    assert "2 pass the visibility test" in found.readout


def test_the_candidate_rotations_agree_with_opencv():
    found = views.homography_candidates(CAMERA, GOAL, START, SQUARE)
    _, rotations, translations, normals = cv2.decomposeHomographyMat(found.G, CAMERA.K)
    ours = [c.motion.R for c in found.candidates]
    assert len(rotations) == len(ours)
    for R in ours:
        assert min(np.linalg.norm(R - theirs) for theirs in rotations) < 1e-9
    for theirs in rotations:
        assert min(np.linalg.norm(R - theirs) for R in ours) < 1e-9
    # and the visibility test keeps the same candidates as OpenCV's
    x1 = CAMERA.pixel_to_normalized(cv2.projectPoints(SQUARE, cv2.Rodrigues(GOAL[:3, :3])[0], GOAL[:3, 3],
                                                      CAMERA.K, None)[0].reshape(-1, 2))
    x2 = CAMERA.pixel_to_normalized(cv2.projectPoints(SQUARE, cv2.Rodrigues(START[:3, :3])[0], START[:3, 3],
                                                      CAMERA.K, None)[0].reshape(-1, 2))
    kept = np.ravel(cv2.filterHomographyDecompByVisibleRefpoints(
        rotations, normals, x1.reshape(-1, 1, 2).astype(np.float32), x2.reshape(-1, 1, 2).astype(np.float32)))
    kept_normals = [normals[i].ravel() for i in kept]
    visible = [c for c in found.candidates if c.visible]
    assert len(kept_normals) == len(visible)
    for c in visible:
        assert min(np.linalg.norm(c.motion.normal - n) for n in kept_normals) < 1e-6


@pytest.mark.parametrize("seed", range(6))
def test_the_true_ghost_is_the_true_camera_for_random_poses(seed):
    rng = np.random.default_rng(300 + seed)
    c1Mo, c2Mo = random_pose(rng), random_pose(rng)
    found = views.homography_candidates(CAMERA, c1Mo, c2Mo, SQUARE)
    assert 2 <= len(found.candidates) <= 4 and 1 <= sum(c.visible for c in found.candidates) <= 2
    (true,) = [c for c in found.candidates if c.is_true]
    assert true.visible
    assert np.max(np.abs(true.wMc - inverse(c2Mo))) < 1e-9
    for c in found.candidates:  # rotation errors measured independently
        angle = np.degrees(np.linalg.norm(thetau_from_rotation(inverse(c2Mo)[:3, :3].T @ c.wMc[:3, :3])))
        assert c.rotation_error_deg == pytest.approx(angle, abs=1e-9)


@pytest.mark.parametrize("case, c2Mo, points_o, words", [
    ("identical", GOAL, SQUARE, "the same"),
    ("rotation", pose([0.0, 0.0, 0.0], np.radians([4.0, 0.0, 10.0])) @ GOAL, SQUARE, "only turned"),
    ("three points", START, SQUARE[:3], "at least 4 points"),
    ("behind", pose([0.0, 0.0, -0.75]), SQUARE, "behind camera 2"),
    ("edge-on", pose([0.0, 0.0, 0.75], [np.pi / 2, 0.0, 0.0]), SQUARE, "edge-on"),
    ("not coplanar", START, CLOUD, "not coplanar"),
])
def test_degenerate_homographies_give_no_candidates_and_a_reason(case, c2Mo, points_o, words):
    found = views.homography_candidates(CAMERA, GOAL, c2Mo, points_o)
    assert found.candidates == ()
    assert found.readout.startswith("No decomposition") and words in found.readout


# --------------------------------------------------------------------------- stereo frame


def stereo_run(steps, **overrides):
    """The stereo lesson (its representative rig error) for ``steps`` positioning steps, no secondary task."""
    import vsdemo
    from vsdemo.lessons import load_lesson

    return vsdemo.simulate(load_lesson("stereo-seven-laws").with_overrides(
        {"control.law": "stereo_2d_point", "control.max_iterations": steps, "secondary": None, **overrides}))


@pytest.fixture(scope="module")
def misaligned_run():
    return stereo_run(40)


@pytest.mark.parametrize("k", [0, 7, 39])
def test_true_rig_epipolar_lines_pass_through_the_matching_points(misaligned_run, k):
    frame = views.stereo_frame(misaligned_run, k)
    assert frame.k == k
    assert np.array_equal(frame.left, misaligned_run.features[k, :2]) and np.array_equal(frame.right, misaligned_run.features[k, 2:])
    assert distance_to_line(frame.right, frame.true_line_in_right) < 1e-9
    assert distance_to_line(frame.left, frame.true_line_in_left) < 1e-9
    # the misaligned rig's lines are not the nominal rows: the measured pair violates v_l = v_r
    assert abs(frame.left[1] - frame.right[1]) > 1.0
    assert distance_to_line(frame.right, frame.nominal_line_in_right) > 1.0


@pytest.mark.parametrize("k", [0, 25])
def test_nominal_rig_lines_are_image_rows(misaligned_run, k):
    frame = views.stereo_frame(misaligned_run, k)
    rows = ((frame.nominal_line_in_right, frame.left[1]), (frame.nominal_line_in_left, frame.right[1]))
    for segment, v_other in rows:
        (u0, v0), (u1, v1) = segment
        assert abs(v1 - v0) < 1e-9 * abs(u1 - u0)  # slope 0
        assert v0 == pytest.approx(v_other, abs=1e-9)
        assert sorted([u0, u1]) == pytest.approx([0.0, misaligned_run.scenario.stereo.true_rig.right.width])


def test_tracks_poses_and_clamping(misaligned_run):
    frame = views.stereo_frame(misaligned_run, 12)
    assert frame.left_track.shape == frame.right_track.shape == (13, 2)
    assert np.array_equal(frame.left_track[-1], frame.left)
    assert np.array_equal(frame.right_track[0], misaligned_run.features[0, 2:])
    wMl, wMr = views.stereo_world_cameras(misaligned_run)
    assert np.array_equal(frame.wMl, wMl[12]) and np.array_equal(frame.wMr, wMr[12])
    assert np.array_equal(frame.point_w, [0.0, 0.0, 0.0])
    assert np.array_equal(frame.left_desired, misaligned_run.desired_features[:2])
    last = views.stereo_frame(misaligned_run, 10_000)
    # 40 steps: measurements 0..40 (the README's loop, "Conventions"), the last frame is k = 40
    assert last.k == 40 and last.left_track.shape == (41, 2)
    assert views.stereo_frame(misaligned_run, -3).k == 0
    # the point seen through the true left camera projects at the measured pixel
    P = (inverse(frame.wMl) @ np.append(frame.point_w, 1.0))[:3]
    assert np.allclose(misaligned_run.scenario.stereo.true_rig.left.K @ P / P[2], [*frame.left, 1.0], atol=1e-9)


def test_readout_and_the_desired_pair(misaligned_run):
    frame = views.stereo_frame(misaligned_run, 39)
    s = misaligned_run.features[39]
    assert f"{s[0] - s[2]:.1f} px" in frame.readout and f"{s[1] - s[3]:.2f} px" in frame.readout
    assert f"{misaligned_run.series['z_hat'][39]:.3f} m" in frame.readout
    # the desired pair satisfies the nominal constraint but not the misaligned rig's
    assert distance_to_line(frame.right_desired, frame.desired_line_in_right) > 1.0
    aligned = views.stereo_frame(stereo_run(5, calibration=None), 4)
    assert distance_to_line(aligned.right_desired, aligned.desired_line_in_right) < 1e-9
    assert distance_to_line(aligned.right, aligned.nominal_line_in_right) < 1e-9
