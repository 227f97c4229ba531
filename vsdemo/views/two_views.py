"""The two-view displays: what the triangulation, epipolar, homography and stereo lessons draw.

- ``triangulation_view(camera, c1Mo, c2Mo, points_o)``: the target's points
  triangulated from the goal view and the current view with seeded image noise,
  the rays to them and their 3D errors;
- ``epipolar_view(camera1, c1Mo, camera2, c2Mo, points_o)``: the essential
  matrix, the epipoles and the clipped epipolar lines of two views;
- ``homography_candidates(camera, c1Mo, c2Mo, points_o)``: the candidate
  motions of a plane's homography drawn as ghost cameras (true, visible
  impostor, rejected);
- ``stereo_frame(stereo_result, k)``: a stereo run's images at iteration k with
  the true and the nominal rig's epipolar lines.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..camera import PinholeCamera, project_points, transform_points
from ..geometry import inverse, inverse_all, thetau_from_rotation
from ..robots.registry import rig_setup
from ..vision.epipolar import epipolar_lines, epipoles, essential_from_pose, fundamental_from_essential
from ..vision.homography import (PlanarMotion, decompose_homography_in_pixels, homography_dlt,
                                 homography_in_normalised, normalise_euclidean_homography, visible_solutions)
from .outlines import clip_line

Array = np.ndarray


# --------------------------------------------------------------------------- triangulation

#: the image noise of the triangulation display (pixels; the triangulation lesson's figure), frozen by its seed
TRIANGULATION_NOISE_PX = 0.5
#: below this baseline (m) two views give no useful depth: the display says so instead of drawing
MIN_TRIANGULATION_BASELINE = 1e-3
#: triangulated points farther than this from the true ones (m) are not drawn (they leave the scene)
MAX_DRAWN_TRIANGULATION_ERROR = 2.0


@dataclass(frozen=True)
class TriangulationView:
    """The target's points triangulated from two noisy views (world = object frame, m).

    ``points_w`` (N, 3) the triangulated points (NaN rows when not drawn), ``rays`` (2N, 2, 3)
    the segments from each optical centre to each triangulated point, ``errors`` (N,) the 3D
    error of each point (m), ``baseline`` (m), ``readout`` (markdown). Both images get the same
    seeded noise at every frame, so what changes along a run is the geometry only.
    """

    points_w: Array
    rays: Array
    errors: Array
    baseline: float
    readout: str


def triangulation_view(camera: PinholeCamera, c1Mo: Array, c2Mo: Array, points_o: Array,
                       sigma: float = TRIANGULATION_NOISE_PX, seed: int = 0) -> TriangulationView:
    """Triangulate points_o (N, 3) seen by views 1 (c1Mo, the goal) and 2 (c2Mo, the current
    camera) through ``camera`` with ``sigma`` pixels of seeded noise (vsdemo.vision.triangulation).

    >>> from vsdemo.geometry import pose_from_vector
    >>> from vsdemo.targets import square
    >>> view = triangulation_view(PinholeCamera(), pose_from_vector([0, 0, 0.75, 0, 0, 0]),
    ...                           pose_from_vector([0.15, -0.1, 1.0, 10, -10, 50]), square(0.2).points, sigma=0.0)
    >>> bool(view.errors.max() < 1e-12), round(view.baseline, 3)
    (True, 0.35)
    """
    from ..vision.triangulation import triangulate_in_world

    points_o = np.asarray(points_o, dtype=float)
    wMc1, wMc2 = inverse(np.asarray(c1Mo, dtype=float)), inverse(np.asarray(c2Mo, dtype=float))
    baseline = float(np.linalg.norm(wMc1[:3, 3] - wMc2[:3, 3]))
    n = len(points_o)
    nothing = np.full((n, 3), np.nan)
    if baseline < MIN_TRIANGULATION_BASELINE:
        return TriangulationView(nothing, np.zeros((0, 2, 3)), np.full(n, np.nan), baseline,
                                 f"The optical centres are {baseline * 1000:.2f} mm apart: two views that close "
                                 "are too close to give a depth (the display stops below "
                                 f"{MIN_TRIANGULATION_BASELINE * 1000:g} mm).")
    rng = np.random.default_rng(seed)
    pixels = [camera.normalized_to_pixel(camera.project_normalized(transform_points(cMo, points_o)))
              + rng.normal(0.0, sigma, (n, 2)) for cMo in (c1Mo, c2Mo)]
    normalised = [camera.pixel_to_normalized(p) for p in pixels]
    with np.errstate(all="ignore"):
        found = triangulate_in_world(normalised[0], normalised[1], wMc1, wMc2)
    errors = np.linalg.norm(found - points_o, axis=1)
    drawn = np.where((errors < MAX_DRAWN_TRIANGULATION_ERROR)[:, None], found, np.nan)
    rays = np.array([[centre, point] for point in drawn if np.all(np.isfinite(point))
                     for centre in (wMc1[:3, 3], wMc2[:3, 3])]).reshape(-1, 2, 3)
    shown = errors[np.all(np.isfinite(drawn), axis=1)]
    hidden = n - len(shown)
    figures = (f"mean 3D error **{shown.mean() * 1000:.1f} mm**, largest {shown.max() * 1000:.1f} mm" if len(shown)
               else "no point within the scene")
    if hidden:
        figures += f"; {hidden} point{'s' if hidden > 1 else ''} not drawn (more than " \
                   f"{MAX_DRAWN_TRIANGULATION_ERROR:g} m off)"
    apart = f"{baseline * 1000:.0f}" if baseline >= 0.01 else f"{baseline * 1000:.1f}"
    readout = (f"Triangulated from the goal view and the current view, {apart} mm apart, with "
               f"{sigma:g} px of noise in each image: {figures}.")
    return TriangulationView(drawn, rays, errors, baseline, readout)


# --------------------------------------------------------------------------- two views and stereo

#: below this distance (m) between two optical centres the epipolar geometry is undefined (E = 0)
MIN_BASELINE = 1e-9
#: a baseline shorter than this fraction of the points' depth is "short": E is printed up to its scale and the
#: readout says how far SHORT_BASELINE_NOISE_PX of image noise would move the epipoles
SHORT_BASELINE = 1e-3
SHORT_BASELINE_NOISE_PX = 0.1
#: below this spread s1 - s3 of the normalised homography's singular values, H is a rotation (no plane information)
MIN_HOMOGRAPHY_SPREAD = 1e-6
#: below this rotation (rad) a homography with no plane information means "the two views are the same"
SAME_VIEW_ANGLE = 1e-6


def _matrix_block(name: str, M: Array) -> str:
    """A 3x3 matrix as a fenced markdown block, 3 decimals per entry."""
    rows = [" ".join(f"{x + 0.0:7.3f}" for x in row) for row in np.asarray(M, dtype=float)]
    pad = " " * (len(name) + 3)
    return "```\n" + "\n".join((f"{name} = " if i == 0 else pad) + f"[{r} ]" for i, r in enumerate(rows)) + "\n```"


def _clip_epipolar(line: Array, width: float, height: float) -> Array | None:
    """The pixel line a u + b v + c = 0 (epipolar.epipolar_lines' form) clipped to the image, or None."""
    a, b, c = (float(x) for x in line)
    if not (np.isfinite(a) and np.isfinite(b) and np.isfinite(c)):
        return None
    return clip_line(a, b, -c, width, height)


def _angle_between(a: Array, b: Array) -> float:
    """The angle (rad) between two vectors, accurate near 0 and pi."""
    return float(np.arctan2(np.linalg.norm(np.cross(a, b)), float(np.dot(a, b))))


def _pixel(p: Array | None) -> str:
    return "at infinity" if p is None else f"({p[0]:.1f}, {p[1]:.1f}) px"


@dataclass(frozen=True)
class EpipolarView:
    """The epipolar geometry of two views of the same points, in pixels.

    View 1 is the goal camera, view 2 the current one; ``E`` (3x3) is the
    essential matrix of ``c2Mc1`` (``x2~^T E x1~ = 0``, normalised points) and
    ``F`` (3x3) its pixel form (``p2~^T F p1~ = 0``). ``points1``, ``points2``
    (N, 2) are the pixels of the object points (NaN when behind that camera).
    ``lines_in_1[i]`` is the epipolar line of ``points2[i]`` in image 1,
    ``lines_in_2[i]`` that of ``points1[i]`` in image 2: a (2, 2) segment
    clipped to the image, or None when it misses the image; ``line_equations_in_1``
    / ``_in_2`` (N, 3) are the unclipped lines ``a u + b v + c = 0``, ``a^2 + b^2 = 1``
    (pixels). ``epipole1`` is camera 2's centre seen in image 1, ``epipole2``
    camera 1's in image 2 ((2,) pixels, possibly outside the image; None at
    infinity, when the baseline is parallel to that image plane). ``baseline``
    is ``||t||`` (m). ``degenerate``: the optical centres coincide (a pure
    rotation): E = F = 0, no lines, no epipoles.
    """

    E: Array
    F: Array
    points1: Array
    points2: Array
    lines_in_1: tuple[Array | None, ...]
    lines_in_2: tuple[Array | None, ...]
    line_equations_in_1: Array
    line_equations_in_2: Array
    epipole1: Array | None
    epipole2: Array | None
    baseline: float
    degenerate: bool
    readout: str


def epipolar_view(camera1: PinholeCamera, c1Mo: Array, camera2: PinholeCamera, c2Mo: Array,
                  points_o: Array) -> EpipolarView:
    """The epipolar lines, epipoles and essential matrix of views 1 (pose c1Mo) and 2 (c2Mo) of points_o (N, 3).

    >>> from vsdemo.geometry import pose_from_vector
    >>> from vsdemo.targets import square
    >>> view = epipolar_view(PinholeCamera(), pose_from_vector([0, 0, 0.75, 0, 0, 0]), PinholeCamera(),
    ...                      pose_from_vector([0.15, -0.1, 1.0, 10, -10, 50]), square(0.2).points)
    >>> view.epipole1.round(0).tolist(), view.epipole2.round(0).tolist(), round(1000 * view.baseline)
    ([1158.0, -100.0], [940.0, 438.0], 350)
    """
    points_o = np.asarray(points_o, dtype=float).reshape(-1, 3)
    c2Mc1 = np.asarray(c2Mo, dtype=float) @ inverse(np.asarray(c1Mo, dtype=float))
    points1, _ = project_points(camera1, c1Mo, points_o)
    points2, _ = project_points(camera2, c2Mo, points_o)
    baseline = float(np.linalg.norm(c2Mc1[:3, 3]))
    if baseline < MIN_BASELINE:
        n = len(points_o)
        readout = ("The two optical centres coincide (baseline below 1 nm, a pure rotation): "
                   "E = [t]× R = 0, so the epipolar geometry is undefined: no epipolar lines, no epipoles.")
        return EpipolarView(np.zeros((3, 3)), np.zeros((3, 3)), points1, points2, (None,) * n, (None,) * n,
                            np.full((n, 3), np.nan), np.full((n, 3), np.nan), None, None, baseline, True, readout)
    E = essential_from_pose(c2Mc1)
    F = fundamental_from_essential(E, camera1.K, camera2.K)
    with np.errstate(invalid="ignore"):  # NaN pixels (points behind a camera) give NaN lines
        in_1 = epipolar_lines(F, points2, from_image=2)
        in_2 = epipolar_lines(F, points1, from_image=1)
    e1, e2 = (None if e[2] == 0.0 else e[:2] for e in epipoles(F))
    depth = float(np.nanmean(transform_points(c1Mo, points_o)[:, 2]))
    if np.isfinite(depth) and depth > 0 and baseline < SHORT_BASELINE * depth:
        # E = [t]x R is ||t|| times a matrix of norm ~1: printed as is it reads 0.000; the epipoles are exact for
        # exact images, but an image error of NOISE_PX moves them by about NOISE_PX * depth / ||t|| pixels
        shift = SHORT_BASELINE_NOISE_PX * depth / baseline
        readout = (f"Baseline ‖t‖ = {1000 * baseline:.2g} mm, {100 * baseline / depth:.2g} % of the points' depth "
                   f"({depth:.2f} m): the two views nearly coincide and E = [t]× R nearly vanishes. Up to its "
                   f"scale, E / ‖t‖ (x₂ᵀ E x₁ = 0):\n\n{_matrix_block('E/‖t‖', E / baseline)}\n\n"
                   f"Epipoles: {_pixel(e1)} in view 1, {_pixel(e2)} in view 2, exact for these exact images; "
                   f"{SHORT_BASELINE_NOISE_PX:g} px of image noise would move them by about {shift:.0f} px: "
                   "so short a baseline cannot measure them.")
    else:
        readout = (f"Essential matrix of c₂Mc₁ (x₂ᵀ E x₁ = 0):\n\n{_matrix_block('E', E)}\n\n"
                   f"Epipoles: {_pixel(e1)} in view 1, {_pixel(e2)} in view 2. "
                   f"Baseline ‖t‖ = {1000 * baseline:.1f} mm.")
    return EpipolarView(E, F, points1, points2,
                        tuple(_clip_epipolar(l, camera1.width, camera1.height) for l in in_1),
                        tuple(_clip_epipolar(l, camera2.width, camera2.height) for l in in_2),
                        in_1, in_2, e1, e2, baseline, False, readout)


@dataclass(frozen=True)
class GhostCamera:
    """One candidate motion of a homography decomposition, drawn as a camera in the world (= object) frame.

    ``wMc`` (4x4, m) is where the candidate puts camera 2; ``normal_w`` (3,) its
    plane normal in the world; ``visible``: it passes the visibility test (the
    plate in front of both cameras); ``is_true``: the candidate closest to the
    true motion; ``rotation_error_deg``, ``normal_error_deg``: its rotation's and
    normal's angles to the true ones (degrees); ``motion`` the raw ``(R, t/d, n)``.
    """

    wMc: Array
    normal_w: Array
    visible: bool
    is_true: bool
    rotation_error_deg: float
    normal_error_deg: float
    label: str
    motion: PlanarMotion


@dataclass(frozen=True)
class HomographyCandidates:
    """The homography between two views of a plane and the candidate motions of its decomposition.

    ``G`` (3x3) is the pixel homography ``p2~ ~ G p1~`` estimated by the DLT,
    ``H = K^-1 G K`` (3x3) the Euclidean one, scaled to ``sigma_2(H) = 1`` and
    ``det H > 0`` (``R + t n^T / d``); both None when nothing was estimated.
    ``distance`` is the plane's distance to camera 1 (m). ``candidates`` lists
    the (up to four) ``GhostCamera`` in the decomposition's order; empty when the
    decomposition is ill-posed or impossible, ``readout`` then says why.
    """

    G: Array | None
    H: Array | None
    distance: float
    candidates: tuple[GhostCamera, ...]
    readout: str


def _plane_of(points_c: Array) -> tuple[Array, float, str | None]:
    """(unit normal pointing away from the camera, distance, None) of coplanar points, or (.., .., why not)."""
    centred = points_c - points_c.mean(axis=0)
    s, Vt = np.linalg.svd(centred)[1:]
    if s[1] <= 1e-9 * s[0]:
        return np.zeros(3), 0.0, "the points are collinear"
    if s[2] > 1e-9 * s[0]:
        return np.zeros(3), 0.0, "the points are not coplanar, so no homography relates the two views"
    n = Vt[2]
    d = float(n @ points_c.mean(axis=0))
    return (n, d, None) if d >= 0.0 else (-n, -d, None)


def homography_candidates(camera: PinholeCamera, c1Mo: Array, c2Mo: Array, points_o: Array) -> HomographyCandidates:
    """The decomposition of the homography from view 1 (pose c1Mo, the goal) to view 2 (c2Mo) of a planar target.

    The homography is estimated from the projected points (pixels, the DLT of
    ``vision.homography``) and decomposed with K into candidate ``(R, t/d, n)``.
    Each becomes a ghost camera: with the world = object frame, ``wMc1 = inv(c1Mo)``
    and the true plane distance d of view 1 (``plane_in_camera(c1Mo)`` for a
    target in its z = 0 plane), ``c2Mc1 = [R | d t/d]`` and ``wMc2 = wMc1 inv(c2Mc1)``.
    Never raises: fewer than four points, points behind a camera or not
    coplanar, a camera in the plane, or (nearly) identical views give no candidates.

    >>> from vsdemo.geometry import pose_from_vector
    >>> from vsdemo.targets import square
    >>> found = homography_candidates(PinholeCamera(), pose_from_vector([0, 0, 0.75, 0, 0, 0]),
    ...                               pose_from_vector([0.15, -0.1, 1.0, 10, -10, 50]), square(0.2).points)
    >>> [c.label for c in found.candidates]       # doctest: +NORMALIZE_WHITESPACE
    ['candidate 1: rejected, plate behind camera 1', 'candidate 2: the true motion',
     'candidate 3: visible impostor (turned 17.2°)', 'candidate 4: rejected, plate behind camera 1']
    """
    c1Mo, c2Mo = np.asarray(c1Mo, dtype=float), np.asarray(c2Mo, dtype=float)
    points_o = np.asarray(points_o, dtype=float).reshape(-1, 3)

    def none(why: str, distance: float = 0.0) -> HomographyCandidates:
        return HomographyCandidates(None, None, distance, (), f"No decomposition: {why}.")

    if len(points_o) < 4:
        return none(f"a homography needs at least 4 points, the target has {len(points_o)}")
    X1, X2 = transform_points(c1Mo, points_o), transform_points(c2Mo, points_o)
    behind = [i + 1 for i, X in enumerate((X1, X2)) if not np.all(camera.projection_depth(X) > 0.0)]
    if behind:
        return none(f"some points are behind camera {behind[0]}")
    n1, d, why = _plane_of(X1)
    if why is not None:
        return none(why)
    if d < MIN_BASELINE or _plane_of(X2)[1] < MIN_BASELINE:
        return none("a camera lies in the plate's plane, which it sees edge-on", d)
    pixels1 = camera.normalized_to_pixel(camera.project_normalized(X1))
    pixels2 = camera.normalized_to_pixel(camera.project_normalized(X2))
    G = homography_dlt(pixels1, pixels2)
    H = normalise_euclidean_homography(homography_in_normalised(G, camera.K))
    s = np.linalg.svd(H, compute_uv=False)
    if s[0] - s[2] < MIN_HOMOGRAPHY_SPREAD:
        turned = float(np.linalg.norm(thetau_from_rotation(H)))
        why = ("the two views are the same: H = I" if turned < SAME_VIEW_ANGLE else
               f"the camera only turned ({np.degrees(turned):.1f}°) about its centre: H = R")
        return HomographyCandidates(G, H, d, (), f"No decomposition: {why}, so t/d and n are undefined "
                                                 "(H = R + t nᵀ/d with t = 0 says nothing about the plane).")
    solutions = decompose_homography_in_pixels(G, camera.K)
    x1, x2 = camera.pixel_to_normalized(pixels1), camera.pixel_to_normalized(pixels2)
    visible = visible_solutions(solutions, x1, x2)
    seen_by_1 = visible_solutions(solutions, x1)
    c2Mc1 = c2Mo @ inverse(c1Mo)
    R_true, t_true = c2Mc1[:3, :3], c2Mc1[:3, 3] / d
    closest = int(np.argmin([np.linalg.norm(m.R - R_true) + np.linalg.norm(m.t_over_d - t_true)
                             + np.linalg.norm(m.normal - n1) for m in solutions]))
    wMc1 = inverse(c1Mo)
    candidates = []
    for i, motion in enumerate(solutions):
        is_visible = any(motion is v for v in visible)
        turned = float(np.degrees(np.linalg.norm(thetau_from_rotation(R_true.T @ motion.R))))
        if i == closest:
            label = "the true motion"
        elif is_visible:
            label = f"visible impostor (turned {turned:.1f}°)"
        else:
            label = f"rejected, plate behind camera {1 if not any(motion is v for v in seen_by_1) else 2}"
        candidates.append(GhostCamera(
            wMc=wMc1 @ inverse(motion.pose(d)), normal_w=wMc1[:3, :3] @ motion.normal, visible=is_visible,
            is_true=i == closest, rotation_error_deg=turned,
            normal_error_deg=float(np.degrees(_angle_between(motion.normal, n1))),
            label=f"candidate {i + 1}: {label}", motion=motion))
    lines = [f"- {c.label}" + ("" if c.is_true else f"; normal off by {c.normal_error_deg:.1f}°") for c in candidates]
    readout = (f"Euclidean homography H = K⁻¹ G K (σ₂ = 1), plate at d = {d:.3f} m from view 1:\n\n"
               f"{_matrix_block('H', H)}\n\n{len(candidates)} candidates (R, t/d, n), "
               f"{len(visible)} pass the visibility test:\n\n" + "\n".join(lines))
    return HomographyCandidates(G, H, d, tuple(candidates), readout)


@dataclass(frozen=True)
class StereoFrame:
    """What the stereo lesson draws at one iteration k of a stereo run (``camera.model = "stereo"``).

    Pixels of the left and right images: ``left``, ``right`` (2,) the measured
    point, ``left_desired``, ``right_desired`` (2,) the desired pair s*,
    ``left_track``, ``right_track`` (k + 1, 2) the image trajectories so far.
    ``wMl``, ``wMr`` (4x4, m) the true cameras in the world, ``point_w`` (3,) the
    observed point, ``rays`` (3, 2, 3) world segments from each optical centre to the
    point and between the centres (the epipolar plane). Epipolar lines, (2, 2) segments clipped to the image (None
    when they miss it), with the true rig's fundamental matrix ``F_true``
    (``p_r~^T F p_l~ = 0``): ``true_line_in_right`` of the left point,
    ``true_line_in_left`` of the right point (both pass through the matching
    point), ``desired_line_in_right`` of the desired left point (it misses the
    desired right point when the rig is misaligned); and with the nominal rig's
    ``F_nominal`` (rows ``v = v_other`` for a parallel rig): ``nominal_line_in_right``,
    ``nominal_line_in_left``.
    """

    k: int
    left: Array
    right: Array
    left_desired: Array
    right_desired: Array
    left_track: Array
    right_track: Array
    wMl: Array
    wMr: Array
    point_w: Array
    rays: Array
    F_true: Array
    F_nominal: Array
    true_line_in_right: Array | None
    true_line_in_left: Array | None
    desired_line_in_right: Array | None
    nominal_line_in_right: Array | None
    nominal_line_in_left: Array | None
    readout: str


def stereo_world_cameras(result) -> tuple[Array, Array]:  # type: ignore[no-untyped-def]
    """(wMl, wMr), (K + 1, 4, 4) each: a stereo run's true left and right cameras in the world (the point's
    frame), for drawing both frustums."""
    from ..stereo import camera_poses

    lMo, rMo = camera_poses(result)
    return inverse_all(lMo), inverse_all(rMo)


def stereo_frame(result, k: int, cameras: tuple[Array, Array] | None = None) -> StereoFrame:  # type: ignore[no-untyped-def]
    """The stereo lesson's drawing at iteration k (clamped to the run) of a stereo run ``result``;
    ``cameras`` are its ``stereo_world_cameras`` when already computed."""
    from ..stereo import depth_from_disparity, rig_fundamental

    k = int(min(max(k, 0), len(result.features) - 1))
    s, s_star = np.asarray(result.features[k], dtype=float), np.asarray(result.desired_features, dtype=float)
    setup = rig_setup(result.scenario)
    point_w = np.asarray(result.scenario.target.position, dtype=float)
    true, nominal = setup.true_rig, setup.rig
    wMl, wMr = (poses[k] for poses in (cameras or stereo_world_cameras(result)))
    F_true, F_nominal = rig_fundamental(true), rig_fundamental(nominal)

    def line(F: Array, point: Array, from_image: int) -> Array | None:
        cam = true.right if from_image == 1 else true.left
        return _clip_epipolar(epipolar_lines(F, point[None], from_image)[0], cam.width, cam.height)

    desired_gap = float(epipolar_lines(F_true, s_star[None, :2], 1)[0] @ np.append(s_star[2:], 1.0))
    centred = nominal.centred(s)  # the paper's pixels: relative to each camera's principal point
    disparity = centred[0] - centred[2]
    depth = depth_from_disparity(s, nominal) if disparity != 0.0 else np.inf
    true_depth = float((inverse(wMl) @ np.append(point_w, 1.0))[2])
    readout = (f"disparity u_l − u_r = {disparity:.1f} px → Z = {depth:.3f} m (nominal rig, Z = b F_u / disparity; "
               f"true depth {true_depth:.3f} m); "
               f"vertical offset v_l − v_r = {centred[1] - centred[3]:.2f} px (the nominal rig's epipolar constraint "
               "wants 0). "
               f"The desired pair s* is {abs(desired_gap):.2f} px off the true rig's epipolar line.")
    return StereoFrame(
        k=k, left=s[:2], right=s[2:], left_desired=s_star[:2], right_desired=s_star[2:],
        # views into the run's record, not copies: a frame per iteration must not cost K^2 memory
        left_track=result.features[:k + 1, :2], right_track=result.features[:k + 1, 2:],
        wMl=wMl, wMr=wMr, point_w=point_w, rays=np.array([[wMl[:3, 3], point_w], [wMr[:3, 3], point_w],
                                                          [wMl[:3, 3], wMr[:3, 3]]]),
        F_true=F_true, F_nominal=F_nominal,
        true_line_in_right=line(F_true, s[:2], 1), true_line_in_left=line(F_true, s[2:], 2),
        desired_line_in_right=line(F_true, s_star[:2], 1),
        nominal_line_in_right=line(F_nominal, s[:2], 1), nominal_line_in_left=line(F_nominal, s[2:], 2),
        readout=readout)


def stereo_run_drawing(result):  # type: ignore[no-untyped-def]
    """A stereo run's ``RunDrawing``: the frustum is the true left camera (the right one hangs on it at
    lMr), the image tracks are the measured pixel pairs, the path the rig's centre."""
    from .poses import scene_poses
    from .runs import RunDrawing

    cameras = stereo_world_cameras(result)
    track = result.features[:, None, :2]
    return RunDrawing(wMc=cameras[0], wMo=scene_poses(result)[1], path=result.camera_path,
                      track=track, track_front=np.ones(track.shape[:2], dtype=bool),
                      desired_track=result.desired_features[None, :2], right_track=result.features[:, None, 2:],
                      lMr=rig_setup(result.scenario).true_rig.lMr, cameras=cameras, renders=False,
                      why_not_rendered="the chain works on one camera's rendered image; a stereo rig's two images "
                                       "are drawn schematically")
