"""Camera calibration: the three-phase method of the lecture notes, then a non-linear refinement.

The notes ("Camera Calibration") calibrate a camera from k >= 3 images of a
planar pattern (a chessboard) whose points ``(r_x, r_y, 0)`` are known:

- **phase 1**, one planar homography per view from the *pixel* coordinates
  ``c_i = (X_Ii, Y_Ii)``::

      S(c~_i) H' [r_x  r_y  1]^T = 0,      H' = Omega H,      H = [r1  r2  o_co]

  (``homographies``; the same DLT as the homography PnP, ``pose.estimate_homography``);
- **phase 2**, the intrinsic matrix Omega (our K) from the orthogonality and
  unit norm of r1 and r2::

      h1'^T Omega^-T Omega^-1 h2' = 0,     h1'^T Omega^-T Omega^-1 h1' = h2'^T Omega^-T Omega^-1 h2'

  linear in the six entries b of the symmetric ``B = Omega^-T Omega^-1``:
  ``A' b = 0`` with A' of size 2k x 6 (``intrinsic_constraints``, ``solve_b``),
  then K from B (``intrinsics_from_b``: Zhang's closed form, skew included;
  ``intrinsics_from_b_zero_skew``: the notes' formulas);
- **phase 3**, the extrinsic parameters of each view: ``H = Omega^-1 H'`` and
  the PnP decomposition of H (``extrinsics_from_homography``).

The notes warn that this is "merely conceptual": noise hurts it and lens
distortion is ignored. So, as they suggest, a **non-linear refinement**
(``refine``) minimises the pixel reprojection error of the complete model over
fx, fy, cx, cy, the radial distortion k1, k2 (OpenCV's model,
``x_d = x (1 + k1 r^2 + k2 r^4)``) and the six pose parameters of every view,
with ``scipy.optimize.least_squares``, started from phases 1-3.

``calibrate`` runs it all and returns a ``Calibration``; it is compared with
``cv2.calibrateCamera`` (flags ``CALIB_ZERO_TANGENT_DIST | CALIB_FIX_K3``, the
same model) in tests/test_vision_calibration.py. ``extrinsic_from_known_object``
is the fixed (eye-to-hand) camera case: ``T_c^b = T_o^b (T_o^c)^-1``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from ..camera import PinholeCamera
from ..geometry import Array, inverse
from .pose import (closest_rotation, estimate_homography, estimate_pose, null_vector, pose_from_homography,
                   pose_matrix)

PointsPerView = Sequence[ArrayLike]


# --------------------------------------------------------------------------- results

@dataclass(frozen=True, eq=False)
class ClosedFormCalibration:
    """Phases 1-3 of the notes: homographies, intrinsics from B, extrinsics; no distortion."""

    homographies: tuple[Array, ...]  #: phase 1: H' per view, pixels <- plane metres, ||H'||_F = 1
    b: Array                         #: phase 2: (b11, b12, b22, b13, b23, b33), scaled so that B = K^-T K^-1
    K: Array                         #: phase 2: the intrinsic matrix (skew in K[0, 1] unless forced to 0)
    skew: float                      #: K[0, 1], pixels (0 when forced)
    poses: tuple[Array, ...]         #: phase 3: cMo per view
    rms: float                       #: pixel RMS reprojection error of this model (no distortion)


@dataclass(frozen=True, eq=False)
class Calibration:
    """A calibrated camera: refined intrinsics, radial distortion, per-view poses, and the phases that led there.

    ``distortion`` uses OpenCV's layout ``(k1, k2, p1, p2, k3)`` with p1 = p2 = k3 = 0,
    so it can be passed to ``cv2.projectPoints`` or ``cv2.undistortPoints`` as is.
    ``rms`` is ``sqrt(mean_i ||u_i(model) - u_i||^2)`` in pixels over all points of
    all views, the figure ``cv2.calibrateCamera`` returns.
    """

    K: Array
    distortion: Array
    poses: tuple[Array, ...]
    rvecs: Array          #: (k, 3) theta-u vectors (rad) of the poses, OpenCV's rvecs
    tvecs: Array          #: (k, 3) translations (m)
    rms: float
    per_view_rms: Array   #: (k,) pixels
    image_size: tuple[int, int]
    closed_form: ClosedFormCalibration
    optimizer_status: str

    @property
    def fx(self) -> float:
        return float(self.K[0, 0])

    @property
    def fy(self) -> float:
        return float(self.K[1, 1])

    @property
    def cx(self) -> float:
        return float(self.K[0, 2])

    @property
    def cy(self) -> float:
        return float(self.K[1, 2])

    @property
    def camera(self) -> PinholeCamera:
        """The refined intrinsics as a ``PinholeCamera`` (distortion not included)."""
        width, height = self.image_size
        return PinholeCamera(fx=self.fx, fy=self.fy, cx=self.cx, cy=self.cy, width=int(width), height=int(height))


@dataclass(frozen=True, eq=False)
class ExtrinsicCalibration:
    """The pose of a fixed camera in the world from one view of a known object."""

    wMc: Array
    cMw: Array
    cMo: Array   #: the object pose estimated from the image (PnP)
    rms: float   #: pixel RMS reprojection error of cMo (distortion included)


@dataclass(frozen=True)
class ViewCountError:
    """Calibration errors against the truth with the first ``views`` images (for the lesson)."""

    views: int
    closed_form_focal_error: float      #: max(|fx - fx*| / fx*, |fy - fy*| / fy*), phases 1-3
    closed_form_principal_error: float  #: ||(cx, cy) - (cx*, cy*)||, pixels, phases 1-3
    focal_error: float                  #: the same after the refinement
    principal_error: float
    rms: float                          #: refined pixel RMS


# --------------------------------------------------------------------------- phase 1

def homographies(object_points_per_view: PointsPerView, image_points_per_view: PointsPerView) -> tuple[Array, ...]:
    """Phase 1: the homography ``c~_i ~ H' (r_x, r_y, 1)`` of each view, from pixels (notes, "Phase 1").

    ``object_points_per_view[v]`` is (N, 2) or (N, 3) with z = 0 (metres),
    ``image_points_per_view[v]`` the (N, 2) pixels; N >= 4 per view.
    """
    return tuple(estimate_homography(np.asarray(o, dtype=float)[:, :2], np.asarray(c, dtype=float).reshape(-1, 2))
                 for o, c in zip(object_points_per_view, image_points_per_view, strict=True))


# --------------------------------------------------------------------------- phase 2

def intrinsic_constraint_vector(H: ArrayLike, i: int, j: int) -> Array:
    """Zhang's ``v_ij`` with ``h_i^T B h_j = v_ij^T b`` and ``b = (b11, b12, b22, b13, b23, b33)``.

    ``v_ij = (h1i h1j, h1i h2j + h2i h1j, h2i h2j, h3i h1j + h1i h3j, h3i h2j + h2i h3j, h3i h3j)``
    where ``h_ki`` is row k of column i of H (columns numbered from 0 here).

    >>> intrinsic_constraint_vector(np.eye(3), 0, 0)
    array([1., 0., 0., 0., 0., 0.])
    """
    H = np.asarray(H, dtype=float)
    a, c = H[:, i], H[:, j]
    return np.array([a[0] * c[0], a[0] * c[1] + a[1] * c[0], a[1] * c[1],
                     a[2] * c[0] + a[0] * c[2], a[2] * c[1] + a[1] * c[2], a[2] * c[2]])


def intrinsic_constraints(H: ArrayLike) -> Array:
    """The notes' (2 x 6) block of ``A' b = 0`` for one view: r1 . r2 = 0 and ||r1|| = ||r2||.

    ::

        h1'^T B h2' = 0                 ->  v_12^T b = 0
        h1'^T B h1' - h2'^T B h2' = 0   ->  (v_11 - v_22)^T b = 0
    """
    v12 = intrinsic_constraint_vector(H, 0, 1)
    return np.vstack([v12, intrinsic_constraint_vector(H, 0, 0) - intrinsic_constraint_vector(H, 1, 1)])


def solve_b(homographies_per_view: Sequence[ArrayLike], zero_skew: bool = False) -> Array:
    """Phase 2: b from the stacked ``A' b = 0`` (2k x 6), by SVD, with B positive definite (b11 > 0).

    k >= 3 views give a unique solution up to scale (the notes); with
    ``zero_skew`` the unknown b12 is removed (B12 = 0 is the zero-skew B of the
    notes) and k >= 2 views suffice. The returned b has unit norm.
    """
    A = np.vstack([intrinsic_constraints(H) for H in homographies_per_view])
    if zero_skew:
        b = np.insert(null_vector(np.delete(A, 1, axis=1)), 1, 0.0)
    else:
        if A.shape[0] < 6:
            raise ValueError(f"the closed form with skew needs k >= 3 views, got {A.shape[0] // 2}")
        b = null_vector(A)
    return -b if b[0] < 0.0 else b


def b_matrix(b: ArrayLike) -> Array:
    """The symmetric B = [[b11, b12, b13], [b12, b22, b23], [b13, b23, b33]] from its six entries."""
    b11, b12, b22, b13, b23, b33 = np.asarray(b, dtype=float)
    return np.array([[b11, b12, b13], [b12, b22, b23], [b13, b23, b33]])


def intrinsics_from_b_zero_skew(b: ArrayLike) -> Array:
    """K from ``gamma B`` with zero skew: the notes' formulas (phase 2).

    ::

        X0 = -b13 / b11,   Y0 = -b23 / b22,   alpha_x = sqrt(gamma / b11),   alpha_y = sqrt(gamma / b22)

    with gamma the unknown scale of b. The notes print ``gamma = b13 + b23 + b33``;
    the scale is ``gamma = b13 X0 + b23 Y0 + b33`` (this follows from B33 =
    1 + X0^2/alpha_x^2 + Y0^2/alpha_y^2 and is what Siciliano et al. and Zhang use).

    >>> K = np.array([[800.0, 0, 320], [0, 700, 240], [0, 0, 1]])
    >>> B = 3.0 * np.linalg.inv(K).T @ np.linalg.inv(K)
    >>> np.round(intrinsics_from_b_zero_skew(B[[0, 0, 1, 0, 1, 2], [0, 1, 1, 2, 2, 2]]), 6) + 0.0
    array([[800.,   0., 320.],
           [  0., 700., 240.],
           [  0.,   0.,   1.]])
    """
    b11, _, b22, b13, b23, b33 = np.asarray(b, dtype=float)
    x0, y0 = -b13 / b11, -b23 / b22
    gamma = b13 * x0 + b23 * y0 + b33
    return np.array([[np.sqrt(gamma / b11), 0.0, x0], [0.0, np.sqrt(gamma / b22), y0], [0.0, 0.0, 1.0]])


def intrinsics_from_b(b: ArrayLike) -> tuple[Array, float]:
    """K (with skew) from ``lambda B`` by Zhang's closed form, and the skew ``K[0, 1]`` in pixels.

    ::

        v0 = (B12 B13 - B11 B23) / (B11 B22 - B12^2)
        lambda = B33 - (B13^2 + v0 (B12 B13 - B11 B23)) / B11
        alpha = sqrt(lambda / B11),   beta = sqrt(lambda B11 / (B11 B22 - B12^2))
        skew = -B12 alpha^2 beta / lambda,   u0 = skew v0 / beta - B13 alpha^2 / lambda

    With B12 = 0 these are the notes' zero-skew formulas (``intrinsics_from_b_zero_skew``).

    >>> K = np.array([[800.0, 2.0, 320], [0, 700, 240], [0, 0, 1]])
    >>> B = np.linalg.inv(K).T @ np.linalg.inv(K)
    >>> K_est, skew = intrinsics_from_b(B[[0, 0, 1, 0, 1, 2], [0, 1, 1, 2, 2, 2]])
    >>> np.round(K_est, 6) + 0.0, round(skew, 6)
    (array([[800.,   2., 320.],
           [  0., 700., 240.],
           [  0.,   0.,   1.]]), 2.0)
    """
    B11, B12, B22, B13, B23, B33 = np.asarray(b, dtype=float)
    det2 = B11 * B22 - B12 * B12
    v0 = (B12 * B13 - B11 * B23) / det2
    lam = B33 - (B13 * B13 + v0 * (B12 * B13 - B11 * B23)) / B11
    alpha = np.sqrt(lam / B11)
    beta = np.sqrt(lam * B11 / det2)
    skew = -B12 * alpha * alpha * beta / lam
    u0 = skew * v0 / beta - B13 * alpha * alpha / lam
    return np.array([[alpha, skew, u0], [0.0, beta, v0], [0.0, 0.0, 1.0]]), float(skew)


def pixel_normalisation(image_size: tuple[int, int]) -> Array:
    """N = [[s, 0, w/2], [0, s, h/2], [0, 0, 1]], s = (w + h) / 2: pixels = N (conditioned pixels).

    Phase 2 runs on ``N^-1 H'`` (entries of order 1 instead of 1 to 1e3, so the
    SVD of A' keeps its digits) and returns ``K = N K_n``; in exact arithmetic
    this changes nothing, N being an intrinsic matrix itself.
    """
    width, height = image_size
    s = 0.5 * (width + height)
    return np.array([[s, 0.0, 0.5 * width], [0.0, s, 0.5 * height], [0.0, 0.0, 1.0]])


# --------------------------------------------------------------------------- phase 3

def extrinsics_from_homography(H_pixels: ArrayLike, K: ArrayLike, plane_xy: ArrayLike | None = None) -> Array:
    """Phase 3: cMo of one view from ``H = Omega^-1 H'`` "as for the case of the solution of a PnP problem".

    ``pose.pose_from_homography``: scale from ||h1||, ||h2||, the sign that puts
    the pattern in front, r3 = r1 x r2 and the closest rotation by SVD.
    """
    H = np.linalg.solve(np.asarray(K, dtype=float), np.asarray(H_pixels, dtype=float))
    return pose_from_homography(H, plane_xy)


def closed_form_calibration(object_points_per_view: PointsPerView, image_points_per_view: PointsPerView,
                            image_size: tuple[int, int], *, zero_skew: bool = False) -> ClosedFormCalibration:
    """Phases 1-3 of the notes on k views of a planar pattern (pixels in, K and poses out; no distortion)."""
    objects = [np.asarray(o, dtype=float)[:, :2] for o in object_points_per_view]
    images = [np.asarray(c, dtype=float).reshape(-1, 2) for c in image_points_per_view]
    Hs = homographies(objects, images)
    N = pixel_normalisation(image_size)
    Hs_n = [np.linalg.solve(N, H) for H in Hs]
    b_n = solve_b(Hs_n, zero_skew=zero_skew)
    if zero_skew:
        K_n, skew_n = intrinsics_from_b_zero_skew(b_n), 0.0
    else:
        K_n, skew_n = intrinsics_from_b(b_n)
    K = N @ K_n
    K[0, 1] = 0.0 if zero_skew else K[0, 1]
    K_inv = np.linalg.inv(K)
    B = K_inv.T @ K_inv
    b = B[[0, 0, 1, 0, 1, 2], [0, 1, 1, 2, 2, 2]]
    poses = tuple(extrinsics_from_homography(H, K, o) for H, o in zip(Hs, objects))
    residuals = np.concatenate([_project_pixels(K, np.zeros(2), cMo, _with_z(o)) - c
                                for cMo, o, c in zip(poses, objects, images)])
    rms = float(np.sqrt(np.mean(np.sum(residuals ** 2, axis=1))))
    return ClosedFormCalibration(homographies=Hs, b=b, K=K, skew=float(K[0, 1]), poses=poses, rms=rms)


# --------------------------------------------------------------------------- the complete model and its refinement

def distort(xy: ArrayLike, radial: ArrayLike) -> Array:
    """OpenCV's radial distortion of normalised points: ``x_d = x (1 + k1 r^2 + k2 r^4)``, ``r^2 = x^2 + y^2``.

    >>> distort([[0.5, 0.0]], (-0.1, 0.02))
    array([[0.488125, 0.      ]])
    """
    xy = np.asarray(xy, dtype=float)
    k1, k2 = (float(k) for k in np.asarray(radial, dtype=float)[:2])
    r2 = np.sum(xy * xy, axis=-1, keepdims=True)
    return xy * (1.0 + k1 * r2 + k2 * r2 * r2)


def project_pixels(K: ArrayLike, radial: ArrayLike, cMo: ArrayLike, object_points: ArrayLike) -> Array:
    """(N, 2) pixels of object points seen from cMo through K and radial distortion (k1, k2):
    ``u~ = K (x_d, y_d, 1)``. Same as ``cv2.projectPoints`` with ``(k1, k2, 0, 0, 0)``."""
    return _project_pixels(np.asarray(K, dtype=float), np.asarray(radial, dtype=float), np.asarray(cMo, dtype=float),
                           _with_z(object_points))


def refine(closed_form: ClosedFormCalibration, object_points_per_view: PointsPerView,
           image_points_per_view: PointsPerView, image_size: tuple[int, int], *,
           radial_distortion: bool = True, max_evaluations: int = 200) -> Calibration:
    """Non-linear refinement of all parameters on the pixel reprojection error (notes: "nonlinear techniques").

    Minimises ``sum_v sum_i ||K d(Pi cMo_v r~_i; k1, k2) - c_vi||^2`` over
    ``(fx, fy, cx, cy, k1, k2, theta-u_v, t_v for each view)`` with
    ``scipy.optimize.least_squares`` (Levenberg-Marquardt, analytic Jacobian:
    ``_ReprojectionModel.jacobian``), starting from phases 1-3 and k1 = k2 = 0. Skew is fixed to zero
    (OpenCV's model has none); ``radial_distortion=False`` fixes k1 = k2 = 0.
    """
    objects = [_with_z(o) for o in object_points_per_view]
    images = [np.asarray(c, dtype=float).reshape(-1, 2) for c in image_points_per_view]
    counts = np.array([o.shape[0] for o in objects])
    view_of_point = np.repeat(np.arange(len(objects)), counts)
    points = np.concatenate(objects)
    observed = np.concatenate(images)
    n_views = len(objects)
    n_intrinsic = 6 if radial_distortion else 4

    K0 = closed_form.K
    start = [K0[0, 0], K0[1, 1], K0[0, 2], K0[1, 2]] + ([0.0, 0.0] if radial_distortion else [])
    for cMo in closed_form.poses:
        start += list(Rotation.from_matrix(closest_rotation(cMo[:3, :3])).as_rotvec()) + list(cMo[:3, 3])
    start = np.array(start)

    model = _ReprojectionModel(points, observed, view_of_point, n_views, radial_distortion)
    solution = least_squares(model.residuals, start, jac=model.jacobian, method="lm",
                             xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=max_evaluations)
    params = solution.x
    fx, fy, cx, cy = params[:4]
    radial = params[4:6] if radial_distortion else np.zeros(2)
    pose_params = params[n_intrinsic:].reshape(n_views, 6)
    poses = tuple(pose_matrix(Rotation.from_rotvec(p[:3]).as_matrix(), p[3:]) for p in pose_params)
    r = solution.fun.reshape(-1, 2)
    squared = np.sum(r * r, axis=1)
    per_view = np.array([np.sqrt(np.mean(squared[view_of_point == v])) for v in range(n_views)])
    return Calibration(
        K=np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]]),
        distortion=np.array([radial[0], radial[1], 0.0, 0.0, 0.0]),
        poses=poses, rvecs=pose_params[:, :3].copy(), tvecs=pose_params[:, 3:].copy(),
        rms=float(np.sqrt(np.mean(squared))), per_view_rms=per_view,
        image_size=(int(image_size[0]), int(image_size[1])), closed_form=closed_form,
        optimizer_status=str(solution.message))


def calibrate(object_points_per_view: PointsPerView, image_points_per_view: PointsPerView,
              image_size: tuple[int, int], *, zero_skew: bool = False, radial_distortion: bool = True) -> Calibration:
    """Calibrate a camera from k >= 3 views of a planar pattern: phases 1-3 of the notes, then ``refine``.

    ``object_points_per_view[v]``: (N_v, 3) pattern points with z = 0 (or (N_v, 2)),
    metres; ``image_points_per_view[v]``: (N_v, 2) pixels (OpenCV's (N_v, 1, 2) accepted);
    ``image_size = (width, height)``. ``zero_skew`` forces skew 0 in the closed form
    (the notes' B); otherwise the closed-form skew is estimated and reported in
    ``result.closed_form.skew``, and the refinement sets it to zero.
    """
    if len(object_points_per_view) < (2 if zero_skew else 3):
        raise ValueError(f"calibration needs k >= 3 views (2 with zero skew), got {len(object_points_per_view)}")
    closed = closed_form_calibration(object_points_per_view, image_points_per_view, image_size, zero_skew=zero_skew)
    return refine(closed, object_points_per_view, image_points_per_view, image_size,
                  radial_distortion=radial_distortion)


def intrinsic_errors(K: ArrayLike, K_true: ArrayLike) -> tuple[float, float]:
    """(focal, principal point) error of intrinsics K against K_true: the larger relative error of fx and fy,
    and the principal point's distance from the true one (pixels)."""
    K, K_true = np.asarray(K, dtype=float), np.asarray(K_true, dtype=float)
    focal = max(abs(K[0, 0] - K_true[0, 0]) / K_true[0, 0], abs(K[1, 1] - K_true[1, 1]) / K_true[1, 1])
    return float(focal), float(np.hypot(K[0, 2] - K_true[0, 2], K[1, 2] - K_true[1, 2]))


def error_vs_views(object_points_per_view: PointsPerView, image_points_per_view: PointsPerView,
                   image_size: tuple[int, int], K_true: ArrayLike, views: Sequence[int] | None = None,
                   *, zero_skew: bool = False) -> list[ViewCountError]:
    """Calibrate with the first k views for each k in ``views`` (default 3..all) and measure the errors to K_true.

    For the calibration lesson: how the closed form and the refined estimate
    improve as views are added.
    """
    K_true = np.asarray(K_true, dtype=float)
    total = len(object_points_per_view)
    views = list(range(3, total + 1)) if views is None else list(views)
    out = []
    for k in views:
        result = calibrate(object_points_per_view[:k], image_points_per_view[:k], image_size, zero_skew=zero_skew)
        cf_focal, cf_principal = intrinsic_errors(result.closed_form.K, K_true)
        focal, principal = intrinsic_errors(result.K, K_true)
        out.append(ViewCountError(views=k, closed_form_focal_error=cf_focal, closed_form_principal_error=cf_principal,
                                  focal_error=focal, principal_error=principal, rms=result.rms))
    return out


def board_corners(squares: tuple[int, int], square_m: float) -> Array:
    """Inner corners of a board of (cols, rows) squares, row by row, centred on the object origin, z = 0."""
    X = (np.arange(1, squares[0]) - 0.5 * squares[0]) * square_m
    Y = (np.arange(1, squares[1]) - 0.5 * squares[1]) * square_m
    gx, gy = np.meshgrid(X, Y)
    return np.column_stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)])


def synthetic_views(K: ArrayLike, radial: ArrayLike, image_size: tuple[int, int], squares: tuple[int, int],
                    square_m: float, views: int = 10, noise_px: float = 0.3,
                    seed: int = 0) -> tuple[list[Array], list[Array], list[Array]]:
    """Seeded views of a checkerboard: (object points, noisy pixels, poses) per view, for lessons and tests.

    Each pose tilts the board 20-45 degrees in a random direction, 0.42-0.6 m
    away, with the whole board (plus a one-square margin) inside the image.
    """
    rng = np.random.default_rng(seed)
    K = np.asarray(K, dtype=float)
    width, height = image_size
    corners = board_corners(squares, square_m)
    margin = np.array([[sx * (squares[0] + 1), sy * (squares[1] + 1), 0.0]
                       for sx in (-0.5, 0.5) for sy in (-0.5, 0.5)]) * square_m
    from ..geometry import rotation_from_thetau

    poses: list[Array] = []
    while len(poses) < views:
        direction = rng.uniform(0.0, 2.0 * np.pi)
        tilt = np.radians(rng.uniform(20.0, 45.0)) * np.array([np.cos(direction), np.sin(direction), 0.0])
        cMo = np.eye(4)
        cMo[:3, :3] = rotation_from_thetau(tilt) @ rotation_from_thetau([0.0, 0.0, rng.uniform(-0.4, 0.4)])
        cMo[:3, 3] = rng.uniform(0.42, 0.6) * np.array([rng.uniform(-0.15, 0.15), rng.uniform(-0.12, 0.12), 1.0])
        uv = project_pixels(K, radial, cMo, margin)
        if (uv > 5).all() and (uv[:, 0] < width - 5).all() and (uv[:, 1] < height - 5).all():
            poses.append(cMo)
    images = [project_pixels(K, radial, cMo, corners) + rng.normal(scale=noise_px, size=(len(corners), 2))
              for cMo in poses]
    return [corners] * views, images, poses


# --------------------------------------------------------------------------- extrinsic calibration of a fixed camera

def camera_pose_from_object(wMo: ArrayLike, cMo: ArrayLike) -> Array:
    """The fixed camera's pose in the world: ``T_c^b = T_o^b (T_o^c)^-1``, i.e. ``wMc = wMo cMo^-1`` (notes).

    >>> wMo = pose_matrix(np.eye(3), [1.0, 0.0, 0.0]); cMo = pose_matrix(np.eye(3), [0.0, 0.0, 2.0])
    >>> camera_pose_from_object(wMo, cMo)[:3, 3]
    array([ 1.,  0., -2.])
    """
    return np.asarray(wMo, dtype=float) @ inverse(cMo)


def extrinsic_from_known_object(wMo: ArrayLike, object_points: ArrayLike, image_uv: ArrayLike, K: ArrayLike,
                                distortion: ArrayLike | None = None, *, method: str = "iterative") -> ExtrinsicCalibration:
    """Extrinsic calibration of a fixed (eye-to-hand) camera from a known object at the known pose wMo.

    The pixels are undistorted to normalised coordinates (``cv2.undistortPoints``
    with OpenCV's ``distortion`` layout; ``K^-1`` when there is none), cMo is
    estimated by ``pose.estimate_pose(method)`` (the notes' PnP), and
    ``wMc = wMo cMo^-1``; ``cMw`` is its inverse.
    """
    K = np.asarray(K, dtype=float)
    uv = np.asarray(image_uv, dtype=float).reshape(-1, 2)
    points = _with_z(object_points)
    if distortion is None:
        xy = (np.hstack([uv, np.ones((uv.shape[0], 1))]) @ np.linalg.inv(K).T)[:, :2]
        radial = np.zeros(2)
    else:
        import cv2

        dist = np.asarray(distortion, dtype=float).reshape(-1)
        xy = cv2.undistortPoints(uv.reshape(-1, 1, 2), K, dist).reshape(-1, 2)
        if np.any(dist[2:] != 0.0):
            radial = None
        else:
            radial = dist[:2]
    cMo = estimate_pose(points, xy, method)
    if radial is None:
        import cv2

        rvec = Rotation.from_matrix(cMo[:3, :3]).as_rotvec()
        projected = cv2.projectPoints(points, rvec, cMo[:3, 3], K, dist)[0].reshape(-1, 2)
    else:
        projected = _project_pixels(K, radial, cMo, points)
    r = projected - uv
    wMc = camera_pose_from_object(wMo, cMo)
    return ExtrinsicCalibration(wMc=wMc, cMw=inverse(wMc), cMo=cMo, rms=float(np.sqrt(np.mean(np.sum(r * r, axis=1)))))


# --------------------------------------------------------------------------- helpers

class _ReprojectionModel:
    """Residuals and Jacobian of the complete model, parameters (fx, fy, cx, cy[, k1, k2], (theta-u, t) per view).

    For one point: ``X = R(theta-u) r + t``, ``x = X/Z``, ``x_d = x f(r^2)`` with
    ``f = 1 + k1 r^2 + k2 r^4``, ``u = fx x_d + cx``. The chain rule uses
    ``d(R r)/d(theta-u) = -[R r]x J_l(theta-u)``, J_l the left Jacobian of SO(3).
    """

    def __init__(self, points: Array, observed: Array, view_of_point: Array, n_views: int, radial: bool) -> None:
        self.points, self.observed, self.view = points, observed, view_of_point
        self.n_views, self.radial = n_views, radial
        self.n_intrinsic = 6 if radial else 4

    def _unpack(self, params: Array) -> tuple[Array, Array, Array, Array]:
        radial = params[4:6] if self.radial else np.zeros(2)
        pose_params = params[self.n_intrinsic:].reshape(self.n_views, 6)
        R = Rotation.from_rotvec(pose_params[:, :3]).as_matrix()
        X = np.einsum("nij,nj->ni", R[self.view], self.points) + pose_params[self.view, 3:]
        return params[:4], radial, pose_params, X

    def residuals(self, params: Array) -> Array:
        (fx, fy, cx, cy), radial, _, X = self._unpack(params)
        xy_d = distort(X[:, :2] / X[:, 2:3], radial)
        return (xy_d * (fx, fy) + (cx, cy) - self.observed).reshape(-1)

    def jacobian(self, params: Array) -> Array:
        (fx, fy, _, _), (k1, k2), pose_params, X = self._unpack(params)
        n = X.shape[0]
        inv_z = 1.0 / X[:, 2]
        x, y = X[:, 0] * inv_z, X[:, 1] * inv_z
        r2 = x * x + y * y
        f = 1.0 + k1 * r2 + k2 * r2 * r2
        df = k1 + 2.0 * k2 * r2
        J = np.zeros((n, 2, params.size))
        J[:, 0, 0], J[:, 1, 1] = x * f, y * f
        J[:, 0, 2], J[:, 1, 3] = 1.0, 1.0
        if self.radial:
            J[:, 0, 4], J[:, 0, 5] = fx * x * r2, fx * x * r2 * r2
            J[:, 1, 4], J[:, 1, 5] = fy * y * r2, fy * y * r2 * r2
        # d(u, v)/d(x, y): focal lengths times the distortion's Jacobian
        D = np.empty((n, 2, 2))
        D[:, 0, 0] = f + 2.0 * x * x * df
        D[:, 0, 1] = 2.0 * x * y * df
        D[:, 1, 0] = 2.0 * x * y * df
        D[:, 1, 1] = f + 2.0 * y * y * df
        D[:, 0] *= fx
        D[:, 1] *= fy
        # d(x, y)/dX for the camera-frame point
        P = np.zeros((n, 2, 3))
        P[:, 0, 0], P[:, 0, 2] = inv_z, -x * inv_z
        P[:, 1, 1], P[:, 1, 2] = inv_z, -y * inv_z
        DP = D @ P                                            # (n, 2, 3): d(u, v)/dX
        rotated = X - pose_params[self.view, 3:]              # R r
        J_rot = -DP @ _skew_rows(rotated) @ _left_jacobians(pose_params[:, :3])[self.view]
        columns = self.n_intrinsic + 6 * self.view[:, None] + np.arange(6)[None, :]   # (n, 6)
        rows = np.arange(n)[:, None]
        J[rows, 0, columns] = np.concatenate([J_rot[:, 0], DP[:, 0]], axis=1)
        J[rows, 1, columns] = np.concatenate([J_rot[:, 1], DP[:, 1]], axis=1)
        return J.reshape(2 * n, params.size)


def _skew_rows(w: Array) -> Array:
    S = np.zeros((w.shape[0], 3, 3))
    S[:, 0, 1], S[:, 0, 2], S[:, 1, 2] = -w[:, 2], w[:, 1], -w[:, 0]
    S[:, 1, 0], S[:, 2, 0], S[:, 2, 1] = w[:, 2], -w[:, 1], w[:, 0]
    return S


def _left_jacobians(thetau: Array) -> Array:
    """J_l = I + (1 - cos t)/t^2 [w]x + (t - sin t)/t^3 [w]x^2 for each row w of thetau (t = ||w||)."""
    theta = np.linalg.norm(thetau, axis=1)
    small = theta < 1e-8
    t = np.where(small, 1.0, theta)
    a = np.where(small, 0.5 - theta ** 2 / 24.0, (1.0 - np.cos(t)) / t ** 2)
    b = np.where(small, 1.0 / 6.0 - theta ** 2 / 120.0, (t - np.sin(t)) / t ** 3)
    W = _skew_rows(thetau)
    return np.eye(3) + a[:, None, None] * W + b[:, None, None] * (W @ W)


def _with_z(points: ArrayLike) -> Array:
    points = np.asarray(points, dtype=float).reshape(-1, np.shape(points)[-1])
    if points.shape[1] == 2:
        return np.hstack([points, np.zeros((points.shape[0], 1))])
    return points


def _project_pixels(K: Array, radial: Array, cMo: Array, points: Array) -> Array:
    X = points @ cMo[:3, :3].T + cMo[:3, 3]
    xy = distort(X[:, :2] / X[:, 2:3], radial)
    return xy @ K[:2, :2].T + K[:2, 2]


__all__: Sequence[str] = (
    "Calibration", "ClosedFormCalibration", "ExtrinsicCalibration", "ViewCountError", "b_matrix", "calibrate",
    "camera_pose_from_object", "closed_form_calibration", "distort", "error_vs_views", "extrinsic_from_known_object",
    "extrinsics_from_homography", "homographies", "intrinsic_constraint_vector", "intrinsic_constraints",
    "intrinsics_from_b", "intrinsics_from_b_zero_skew", "pixel_normalisation", "project_pixels", "refine",
    "solve_b",
)


# ---------------------------------------------------------------------------------------------- the lesson's study

#: the calibration lesson's study (lessons/calibration.toml, [lesson] show = ["calibration_study"]): its camera's
#: radial distortion (k1, k2), and ten seeded views of a 17 x 12 checkerboard of 14 mm squares (18 x 13
#: corners) with 0.3 px of noise on every corner (``synthetic_views``)
STUDY_RADIAL = (-0.1, 0.02)
STUDY_CORNERS, STUDY_SQUARE_M, STUDY_VIEWS, STUDY_NOISE_PX, STUDY_SEED = (18, 13), 0.014, 10, 0.3, 0
#: the fewest views the study also calibrates from
STUDY_FEW_VIEWS = 3


@dataclass(frozen=True)
class CalibrationStudy:
    """What the calibration lesson quotes: the closed form and the refined intrinsics from ``STUDY_VIEWS``
    views, their errors against the true K (focal: the larger relative error of fx and fy; principal point:
    its distance, px), the refinement's RMS residual, its largest difference from OpenCV's ``calibrateCamera``
    on the same corners (px), and the errors from ``STUDY_FEW_VIEWS`` views."""

    closed_form_K: Array
    refined_K: Array
    closed_form_focal_error: float
    closed_form_principal_error: float
    focal_error: float
    principal_error: float
    rms: float
    opencv_difference: float
    few: ViewCountError


def _study(K_true: tuple[float, ...], image_size: tuple[int, int]) -> CalibrationStudy:
    import cv2

    K = np.array(K_true, dtype=float).reshape(3, 3)
    objects, images, _ = synthetic_views(K, STUDY_RADIAL, image_size, STUDY_CORNERS, STUDY_SQUARE_M, STUDY_VIEWS,
                                         STUDY_NOISE_PX, STUDY_SEED)
    result = calibrate(objects, images, image_size)
    closed_focal, closed_principal = intrinsic_errors(result.closed_form.K, K)
    focal, principal = intrinsic_errors(result.K, K)
    few, = error_vs_views(objects, images, image_size, K, views=[STUDY_FEW_VIEWS])
    _, K_cv, _, _, _ = cv2.calibrateCamera([o.astype(np.float32) for o in objects],
                                           [i.astype(np.float32).reshape(-1, 1, 2) for i in images], image_size,
                                           None, None, flags=cv2.CALIB_ZERO_TANGENT_DIST | cv2.CALIB_FIX_K3)
    return CalibrationStudy(closed_form_K=result.closed_form.K, refined_K=result.K,
                            closed_form_focal_error=closed_focal, closed_form_principal_error=closed_principal,
                            focal_error=focal, principal_error=principal, rms=result.rms,
                            opencv_difference=float(np.abs(K_cv - result.K).max()), few=few)


_STUDIES: dict[tuple, CalibrationStudy] = {}


def lesson_study(K_true: ArrayLike, image_size: tuple[int, int]) -> CalibrationStudy:
    """The study of a camera of intrinsics ``K_true`` (its first computation takes a quarter of a second; kept
    per camera)."""
    key = (tuple(float(v) for v in np.asarray(K_true, dtype=float).ravel()), tuple(int(v) for v in image_size))
    study = _STUDIES.get(key)
    if study is None:
        study = _STUDIES[key] = _study(*key)
    return study

