"""Pose estimation from image points: the PnP problem of the lecture notes.

Given n points of a known object, with coordinates ``r_i`` in the object frame,
and their normalised image points ``s_i = (X_i, Y_i)``, find ``cMo`` (the
notes' ``T_o^c``) from the perspective relation (notes, "Pose Estimation",
"Analytic solution")::

    lambda_i s~_i = Pi T_o^c r~_i,     lambda_i > 0,    Pi = [I3 | 0]

Three methods, as in the notes, each a chain of small pure functions:

- coplanar points (z_o = 0): the **planar homography** ``H = [r1 r2 o_co]``
  from the linear system ``A(s) h = 0``, the scale from ``|zeta| = 1/||h1||``,
  the sign that puts the object in front, ``r3 = r1 x r2``, and the closest
  rotation by SVD (``pose_from_planar_homography``);
- six or more points in general position: the **direct linear transformation**
  ``S(s~_i) [R | o_co] r~_i = 0`` (``pose_dlt``);
- the **iterative** estimate: Gauss-Newton on the reprojection error, written as
  virtual visual servoing with the point interaction matrix (``pose_iterative``);
- for a camera that moves parallel to a planar object (the SCARA of the notes'
  comparison of schemes A-D), the notes' **numerical algorithm on two points**:
  the four parameters x_co = (x, y, z, alpha) integrated along
  ``x_dot = J_As^-1 K_s (s - s(x))`` with ``K_s = 160 I`` and a 1 ms step
  (``pose_two_points``).

Image points are normalised coordinates (x = X/Z, y = Y/Z; README, "Conventions"); divide
pixels by K first (``PinholeCamera.pixel_to_normalized``). The linear systems
are solved after Hartley's normalisation (centroid to the origin, mean distance
sqrt(2) in 2D, sqrt(3) in 3D), which changes nothing in exact arithmetic but
keeps the SVD well conditioned. Every function is checked against OpenCV's
``findHomography`` and ``solvePnP`` (ITERATIVE, IPPE) in tests/test_vision_pose.py.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike

from ..camera import PinholeCamera, project, transform_points
from ..features.points import point_interaction
from ..geometry import exp_se3, thetau_from_rotation
from ..geometry import Array

#: the estimation methods ``estimate_pose`` knows; the first three are the notes', the last two OpenCV's
POSE_METHODS = ("homography", "dlt", "iterative", "opencv_iterative", "opencv_ippe", "two_points")

#: the notes' settings of the two-point estimator (000, "Comparison Among Various Control Schemes")
TWO_POINTS_GAIN, TWO_POINTS_STEP = 160.0, 1e-3


# --------------------------------------------------------------------------- linear algebra of the notes

def skew_rows(s: ArrayLike) -> Array:
    """The skew-symmetric matrices ``S(s~_i)`` of N homogeneous image points, shape (N, 3, 3).

    ``S(a) b = a x b``, so ``S(s~_i) (lambda_i s~_i) = 0`` removes the unknown depth.

    >>> skew_rows([[1.0, 2.0, 3.0]])[0]
    array([[ 0., -3.,  2.],
           [ 3.,  0., -1.],
           [-2.,  1.,  0.]])
    """
    s = np.asarray(s, dtype=float)
    S = np.zeros((s.shape[0], 3, 3))
    S[:, 0, 1], S[:, 0, 2] = -s[:, 2], s[:, 1]
    S[:, 1, 0], S[:, 1, 2] = s[:, 2], -s[:, 0]
    S[:, 2, 0], S[:, 2, 1] = -s[:, 1], s[:, 0]
    return S


def homogeneous(points: ArrayLike) -> Array:
    """(N, d) points -> (N, d + 1) homogeneous points with a trailing 1."""
    points = np.asarray(points, dtype=float)
    return np.hstack([points, np.ones((points.shape[0], 1))])


def hartley_normalisation(points: ArrayLike) -> Array:
    """The similarity T, (d+1)x(d+1), moving N d-dimensional points to centroid 0 and mean distance sqrt(d).

    Hartley's normalisation for the DLT: the normalised points are ``T p~``.

    >>> hartley_normalisation([[0.0, 0.0], [2.0, 0.0]]) + 0.0
    array([[ 1.41421356,  0.        , -1.41421356],
           [ 0.        ,  1.41421356,  0.        ],
           [ 0.        ,  0.        ,  1.        ]])
    """
    points = np.asarray(points, dtype=float)
    d = points.shape[1]
    centroid = points.mean(axis=0)
    mean_distance = float(np.linalg.norm(points - centroid, axis=1).mean())
    scale = np.sqrt(d) / mean_distance if mean_distance > 0.0 else 1.0
    T = np.eye(d + 1)
    T[:d, :d] *= scale
    T[:d, d] = -scale * centroid
    return T


def null_vector(A: ArrayLike) -> Array:
    """The unit vector h minimising ||A h||: the right singular vector of the smallest singular value.

    This is the least-squares solution of ``A h = 0`` with ``||h|| = 1`` that
    the notes use when n > 4 (or n > 6) noisy correspondences make A full rank.
    """
    return np.linalg.svd(np.asarray(A, dtype=float))[2][-1]


def closest_rotation(Q: ArrayLike) -> Array:
    """The rotation closest to Q in the Frobenius norm (notes, "Analytic solution").

    Minimising ``||R - Q||_F`` over rotations is maximising ``Tr(R^T Q)``, solved by::

        R = U diag(1, 1, sigma) V^T,    Q = U Sigma V^T,    sigma = det(U V^T)

    where sigma makes det R = +1.

    >>> np.round(closest_rotation(np.diag([1.1, 0.9, 1.0])), 12)
    array([[1., 0., 0.],
           [0., 1., 0.],
           [0., 0., 1.]])
    """
    U, _, Vt = np.linalg.svd(np.asarray(Q, dtype=float))
    sigma = np.linalg.det(U @ Vt)
    return U @ np.diag([1.0, 1.0, sigma]) @ Vt


def pose_matrix(R: ArrayLike, t: ArrayLike) -> Array:
    """The 4x4 pose ``T = [[R, t], [0, 1]]``."""
    T = np.eye(4)
    T[:3, :3] = np.asarray(R, dtype=float)
    T[:3, 3] = np.asarray(t, dtype=float).reshape(3)
    return T


# --------------------------------------------------------------------------- coplanar points: the homography

def _normalised_dlt(object_points: Array, image_xy: Array, equations, shape: tuple[int, int]) -> Array:
    """A DLT with Hartley's conditioning: normalise both point sets (U, T_s), solve ``equations`` for the
    normalised matrix M_n by SVD, return ``T_s^-1 M_n U`` with unit Frobenius norm."""
    U = hartley_normalisation(object_points)
    T_s = hartley_normalisation(image_xy)
    object_n = homogeneous(object_points) @ U.T
    image_n = homogeneous(image_xy) @ T_s.T
    M_n = null_vector(equations(object_n[:, :-1], image_n[:, :2])).reshape(shape, order="F")
    M = np.linalg.solve(T_s, M_n) @ U
    return M / np.linalg.norm(M)


def homography_equations(plane_xy: ArrayLike, image_xy: ArrayLike) -> Array:
    """The (3N, 9) matrix A(s) of the notes' planar-homography system ``A(s) h = 0``.

    For a point ``(r_x, r_y)`` of the plane z_o = 0 and its image ``s~ = (X, Y, 1)``::

        S(s~_i) H [r_x  r_y  1]^T = 0
        A_i(s_i) = [ r_x S(s~_i)   r_y S(s~_i)   S(s~_i) ]        (3 x 9, rank 2)

    with ``h`` the 9-vector stacking the *columns* of H (``H = h.reshape(3, 3, order="F")``).

    >>> homography_equations([[0.0, 0.0]], [[0.0, 0.0]])[:, 6:]
    array([[ 0., -1.,  0.],
           [ 1.,  0., -0.],
           [-0.,  0.,  0.]])
    """
    r = homogeneous(np.asarray(plane_xy, dtype=float)[:, :2])
    S = skew_rows(homogeneous(image_xy))
    # A_i[:, 3k + j] = r_k S_i[:, j]: a Kronecker product r~^T (x) S(s~) for each point
    A = r[:, None, :, None] * S[:, :, None, :]
    return A.reshape(-1, 9)


def estimate_homography(plane_xy: ArrayLike, image_xy: ArrayLike) -> Array:
    """The 3x3 homography with ``s~_i ~ H [r_x r_y 1]^T`` from N >= 4 correspondences (DLT).

    Both point sets are Hartley-normalised (``T_o``, ``T_s``), the notes' system
    ``A(s) h = 0`` is solved by SVD for the normalised homography ``H_n`` and
    ``H = T_s^-1 H_n T_o``. The result is scaled to ``||H||_F = 1`` with ``H[2, 2] >= 0``.
    The image points may be normalised coordinates (then ``H ~ [r1 r2 o_co]``)
    or pixels (then ``H' ~ Omega H``, phase 1 of the calibration).

    >>> H = estimate_homography([[0, 0], [1, 0], [1, 1], [0, 1]], [[0, 0], [2, 0], [2, 2], [0, 2]])
    >>> np.round(H / H[2, 2], 9) + 0.0
    array([[2., 0., 0.],
           [0., 2., 0.],
           [0., 0., 1.]])
    """
    plane_xy = np.asarray(plane_xy, dtype=float)[:, :2]
    image_xy = np.asarray(image_xy, dtype=float)
    if plane_xy.shape[0] < 4 or plane_xy.shape != image_xy.shape:
        raise ValueError(f"a homography needs N >= 4 matched (N, 2) points, got {plane_xy.shape} and {image_xy.shape}")
    H = _normalised_dlt(plane_xy, image_xy, homography_equations, (3, 3))
    return -H if H[2, 2] < 0.0 else H


def pose_from_homography(H: ArrayLike, plane_xy: ArrayLike | None = None) -> Array:
    """The pose cMo from a homography ``H ~ [r1 r2 o_co]`` of normalised image points (notes, "Analytic solution").

    ::

        r1 = zeta h1,   r2 = zeta h2,   o_co = zeta h3,   |zeta| = 1/||h1|| = 1/||h2||
        r3 = r1 x r2,   Q = [r1 r2 r3],  R = closest_rotation(Q)

    With noise ||h1|| != ||h2||; we take ``|zeta| = 2 / (||h1|| + ||h2||)``. The
    sign of zeta is "the solution corresponding to the object in front of the
    camera": the depths ``zeta (H [r_x r_y 1]^T)_3`` of the points ``plane_xy``
    (or of the object origin, ``zeta h33``, when no points are given) must be positive.

    >>> np.round(pose_from_homography(-np.diag([1.0, 1.0, 2.0])), 12) + 0.0
    array([[1., 0., 0., 0.],
           [0., 1., 0., 0.],
           [0., 0., 1., 2.],
           [0., 0., 0., 1.]])
    """
    H = np.asarray(H, dtype=float)
    h1, h2, h3 = H[:, 0], H[:, 1], H[:, 2]
    zeta = 2.0 / (np.linalg.norm(h1) + np.linalg.norm(h2))
    if plane_xy is None:
        depth = H[2, 2]
    else:
        depth = float(np.sum(homogeneous(np.asarray(plane_xy, dtype=float)[:, :2]) @ H[2]))
    if depth < 0.0:
        zeta = -zeta
    r1, r2 = zeta * h1, zeta * h2
    Q = np.column_stack([r1, r2, np.cross(r1, r2)])
    return pose_matrix(closest_rotation(Q), zeta * h3)


def pose_from_planar_homography(object_xy: ArrayLike, image_xy: ArrayLike) -> Array:
    """cMo from N >= 4 coplanar object points (plane z_o = 0, no three collinear) and their normalised images.

    The notes' analytic PnP for coplanar points: ``estimate_homography`` then
    ``pose_from_homography``. ``object_xy`` is (N, 2) metres, or (N, 3) with z = 0.

    >>> square = [[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [-0.1, 0.1]]
    >>> np.round(pose_from_planar_homography(square, np.array(square) / 2.0), 9)[:3, 3] + 0.0
    array([0., 0., 2.])
    """
    object_xy = _plane_coordinates(object_xy)
    H = estimate_homography(object_xy, image_xy)
    return pose_from_homography(H, object_xy)


# --------------------------------------------------------------------------- general points: the DLT

def projection_equations(object_points: ArrayLike, image_xy: ArrayLike) -> Array:
    """The (3N, 12) matrix of the notes' DLT system ``S(s~_i) [R | o_co] r~_i = 0``.

    With ``p`` the 12-vector stacking the columns of the 3x4 matrix ``P = [R | o_co]``::

        A_i = [ r_x S(s~_i)   r_y S(s~_i)   r_z S(s~_i)   S(s~_i) ]     (3 x 12, rank 2)

    so each correspondence gives two independent equations (2N in all).
    """
    r = homogeneous(object_points)
    S = skew_rows(homogeneous(image_xy))
    A = r[:, None, :, None] * S[:, :, None, :]
    return A.reshape(-1, 12)


def estimate_projection(object_points: ArrayLike, image_xy: ArrayLike) -> Array:
    """The 3x4 matrix ``P ~ [R | o_co]`` from N >= 6 non-coplanar points (DLT with Hartley normalisation).

    Solves ``projection_equations`` on normalised data (``T_s`` 2D, ``U`` 3D) and
    returns ``P = T_s^-1 P_n U``, scaled to unit Frobenius norm.
    """
    object_points = np.asarray(object_points, dtype=float)
    image_xy = np.asarray(image_xy, dtype=float)
    if object_points.shape[0] < 6 or object_points.shape[0] != image_xy.shape[0]:
        raise ValueError(f"the DLT needs N >= 6 matched points, got {object_points.shape} and {image_xy.shape}")
    return _normalised_dlt(object_points, image_xy, projection_equations, (3, 4))


def pose_from_projection(P: ArrayLike, object_points: ArrayLike) -> Array:
    """cMo from ``P = zeta^-1 [R | o_co]``: scale, sign (object in front), closest rotation.

    ``|zeta| = 3 / (sigma_1 + sigma_2 + sigma_3)`` with sigma_k the singular values of
    the left 3x3 block (all equal to ``1/|zeta|`` without noise); the sign makes the
    depths ``zeta P_3 r~_i`` positive; ``R = closest_rotation(zeta P[:, :3])``, ``o_co = zeta P[:, 3]``.
    """
    P = np.asarray(P, dtype=float)
    M = P[:, :3]
    zeta = 3.0 / float(np.sum(np.linalg.svd(M, compute_uv=False)))
    if float(np.sum(homogeneous(object_points) @ P[2])) < 0.0:
        zeta = -zeta
    return pose_matrix(closest_rotation(zeta * M), zeta * P[:, 3])


def pose_dlt(object_points: ArrayLike, image_xy: ArrayLike) -> Array:
    """cMo from N >= 6 non-coplanar object points (N, 3) and their normalised images (N, 2), by the DLT.

    ``estimate_projection`` then ``pose_from_projection``.

    >>> cube = np.array([[x, y, z] for x in (-.1, .1) for y in (-.1, .1) for z in (-.1, .1)])
    >>> xy = (cube[:, :2] + [0.05, 0.0]) / (cube[:, 2:] + 1.0)
    >>> np.round(pose_dlt(cube, xy), 9)[:3, 3] + 0.0
    array([0.05, 0.  , 1.  ])
    """
    object_points = np.asarray(object_points, dtype=float)
    return pose_from_projection(estimate_projection(object_points, image_xy), object_points)


# --------------------------------------------------------------------------- iterative: virtual visual servoing

def project_normalised(cMo: ArrayLike, object_points: ArrayLike) -> tuple[Array, Array]:
    """The normalised image points (N, 2) and depths (N,) of object points seen from cMo: x = X/Z, y = Y/Z."""
    return project(transform_points(cMo, object_points))


def gauss_newton_twist(xy: ArrayLike, Z: ArrayLike, error: ArrayLike, gain: float = 1.0) -> Array:
    """The camera twist of one Gauss-Newton step on the reprojection error: ``v = -gain L_x^+ e``.

    ``e = s(cMo) - s*`` stacks (x1 - x1*, y1 - y1*, ...); ``L_x`` is the (2N, 6) point
    interaction matrix at the current estimate (``ds/dt = L_x v``). With gain 1
    this is Gauss-Newton: the twist minimising ``||e + L_x v||``.
    """
    L = point_interaction(np.asarray(xy, dtype=float), np.asarray(Z, dtype=float))
    return -gain * np.linalg.lstsq(L, np.asarray(error, dtype=float), rcond=None)[0]


def pose_iterative(object_points: ArrayLike, image_xy: ArrayLike, cMo_initial: ArrayLike, *,
                   iterations: int = 50, tolerance: float = 1e-12, gain: float = 1.0) -> tuple[Array, Array]:
    """Refine cMo by Gauss-Newton on the reprojection error (the notes' iterative algorithm; virtual visual servoing).

    A virtual camera starts at ``cMo_initial`` and is servoed until its view of
    the object points matches the measured ``image_xy``::

        e_k = s(cMo_k) - s*,     v_k = -gain L_x(s(cMo_k), Z_k)^+ e_k,     cMo_{k+1} = exp(-v_k) cMo_k

    (the camera twist v moves the camera, so the object in the camera frame
    moves by ``exp(v)^-1 = exp(-v)``; README, "Conventions"). It stops after ``iterations``
    steps or when ``||v_k|| < tolerance``.

    Returns the final cMo and the history of RMS residuals in normalised units,
    ``sqrt(mean_i ||s_i(cMo_k) - s_i*||^2)``, one per pose visited (initial included).

    >>> square = np.array([[-0.1, -0.1, 0], [0.1, -0.1, 0], [0.1, 0.1, 0], [-0.1, 0.1, 0]])
    >>> start = pose_matrix(np.eye(3), [0.02, -0.01, 0.9])
    >>> cMo, history = pose_iterative(square, square[:, :2] / 1.0, start)
    >>> np.round(cMo[:3, 3], 9) + 0.0, bool(history[-1] < 1e-12)
    (array([0., 0., 1.]), True)
    """
    object_points = np.asarray(object_points, dtype=float)
    target = np.asarray(image_xy, dtype=float)
    cMo = np.array(cMo_initial, dtype=float)
    n = object_points.shape[0]
    history = []
    for _ in range(iterations):
        xy, Z = project_normalised(cMo, object_points)
        error = (xy - target).reshape(-1)
        history.append(float(np.sqrt(error @ error / n)))
        v = gauss_newton_twist(xy, Z, error, gain)
        cMo = exp_se3(-v) @ cMo
        if float(np.linalg.norm(v)) < tolerance:
            break
    xy, _ = project_normalised(cMo, object_points)
    error = (xy - target).reshape(-1)
    history.append(float(np.sqrt(error @ error / n)))
    return cMo, np.array(history)


# --------------------------------------------------------------------------- residuals, errors, dispatch

def reprojection_residuals(camera: PinholeCamera, cMo: ArrayLike, object_points: ArrayLike,
                           image_uv: ArrayLike) -> Array:
    """(N, 2) pixel residuals ``u(cMo, r_i) - u_i`` of object points seen from cMo against measured pixels."""
    xy, _ = project_normalised(cMo, object_points)
    return camera.normalized_to_pixel(xy) - np.asarray(image_uv, dtype=float)


def rms_reprojection_error(camera: PinholeCamera, cMo: ArrayLike, object_points: ArrayLike,
                           image_uv: ArrayLike) -> float:
    """``sqrt(mean_i ||u(cMo, r_i) - u_i||^2)`` in pixels (the definition OpenCV's calibrateCamera reports)."""
    r = reprojection_residuals(camera, cMo, object_points, image_uv)
    return float(np.sqrt(np.mean(np.sum(r * r, axis=1))))


def rotation_error(R_estimated: ArrayLike, R_true: ArrayLike) -> float:
    """The angle (rad) of the rotation ``R_estimated R_true^T`` taking one rotation to the other.

    ``atan2(||vee(R - R^T)|| / 2, (Tr R - 1) / 2)``: unlike ``arccos``, accurate for tiny angles.

    >>> round(rotation_error(closest_rotation(np.eye(3)), np.eye(3)), 12)
    0.0
    """
    R = np.asarray(R_estimated, dtype=float)[:3, :3] @ np.asarray(R_true, dtype=float)[:3, :3].T
    sine = 0.5 * np.linalg.norm([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return float(np.arctan2(sine, 0.5 * (np.trace(R) - 1.0)))


def pose_error(cMo_estimated: ArrayLike, cMo_true: ArrayLike) -> tuple[float, float]:
    """(rotation error in rad, translation error ``||t_est - t_true||`` in m) between two poses."""
    a, b = np.asarray(cMo_estimated, dtype=float), np.asarray(cMo_true, dtype=float)
    return rotation_error(a, b), float(np.linalg.norm(a[:3, 3] - b[:3, 3]))


def is_coplanar(points: ArrayLike, tolerance: float = 1e-9) -> bool:
    """True when (N, 3) points lie in one plane (smallest singular value of the centred points, relative)."""
    points = np.asarray(points, dtype=float)
    if points.shape[1] == 2 or points.shape[0] < 4:
        return True
    singular = np.linalg.svd(points - points.mean(axis=0), compute_uv=False)
    return bool(singular[-1] <= tolerance * max(singular[0], 1e-300))


def opencv_pose(object_points: ArrayLike, image_xy: ArrayLike, flag: int) -> Array:
    """cMo from ``cv2.solvePnP`` on normalised points (K = I, no distortion) with the given SOLVEPNP_* flag."""
    import cv2

    object_points = np.asarray(object_points, dtype=float)
    if object_points.shape[1] == 2:
        object_points = np.hstack([object_points, np.zeros((object_points.shape[0], 1))])
    ok, rvec, tvec = cv2.solvePnP(object_points, np.asarray(image_xy, dtype=float), np.eye(3), None, flags=flag)
    if not ok:
        raise ValueError("cv2.solvePnP failed")
    return pose_matrix(cv2.Rodrigues(rvec)[0], tvec.reshape(3))


def estimate_pose(object_points: ArrayLike, image_xy: ArrayLike, method: str = "iterative",
                  cMo_initial: ArrayLike | None = None, period: float = 0.04) -> Array:
    """cMo by one of ``POSE_METHODS``; "iterative" starts from ``cMo_initial`` or, without one,
    from the homography (coplanar points) or the DLT (otherwise); "two_points" integrates for one control
    ``period`` from ``cMo_initial`` (required)."""
    import cv2

    if method == "two_points":
        if cMo_initial is None:
            raise ValueError("the two-point estimator starts from a previous estimate")
        return pose_two_points(object_points, image_xy, cMo_initial, duration=period)

    object_points = np.asarray(object_points, dtype=float)
    if object_points.shape[1] == 2:
        object_points = np.hstack([object_points, np.zeros((object_points.shape[0], 1))])
    if method == "homography":
        return pose_from_planar_homography(object_points, image_xy)
    if method == "dlt":
        return pose_dlt(object_points, image_xy)
    if method == "iterative":
        if cMo_initial is None:
            planar = is_coplanar(object_points) and np.allclose(object_points[:, 2], 0.0)
            cMo_initial = (pose_from_planar_homography(object_points, image_xy) if planar
                           else pose_dlt(object_points, image_xy))
        return pose_iterative(object_points, image_xy, cMo_initial)[0]
    if method == "opencv_iterative":
        return opencv_pose(object_points, image_xy, cv2.SOLVEPNP_ITERATIVE)
    if method == "opencv_ippe":
        return opencv_pose(object_points, image_xy, cv2.SOLVEPNP_IPPE)
    raise ValueError(f"unknown pose method {method!r}; allowed: {', '.join(POSE_METHODS)}")


def thetau_of(cMo: ArrayLike) -> Array:
    """The theta-u vector (rad) of a pose's rotation (convenience for reports and comparisons)."""
    return thetau_from_rotation(np.asarray(cMo, dtype=float)[:3, :3])


def _plane_coordinates(object_xy: ArrayLike) -> Array:
    object_xy = np.asarray(object_xy, dtype=float)
    if object_xy.ndim != 2 or object_xy.shape[1] not in (2, 3):
        raise ValueError(f"plane points must be (N, 2) or (N, 3), got shape {object_xy.shape}")
    if object_xy.shape[1] == 3:
        if not np.allclose(object_xy[:, 2], 0.0, atol=1e-12):
            raise ValueError("the homography PnP needs object points in the plane z_o = 0")
        object_xy = object_xy[:, :2]
    return object_xy


__all__: Sequence[str] = (
    "POSE_METHODS", "closest_rotation", "estimate_homography", "estimate_pose", "estimate_projection",
    "gauss_newton_twist", "hartley_normalisation", "homography_equations", "is_coplanar", "opencv_pose",
    "pose_dlt", "pose_error", "pose_from_homography", "pose_from_planar_homography", "pose_from_projection",
    "pose_iterative", "pose_matrix", "project_normalised", "projection_equations", "reprojection_residuals",
    "rms_reprojection_error", "rotation_error", "skew_rows", "thetau_of",
)


def two_point_parameters(cMo: ArrayLike) -> Array:
    """x_co = (x, y, z, alpha): the object's origin in the camera frame and its rotation about the optical
    axis (the object's z axis is taken parallel to the camera's)."""
    cMo = np.asarray(cMo, dtype=float)
    return np.array([cMo[0, 3], cMo[1, 3], cMo[2, 3], np.arctan2(cMo[1, 0], cMo[0, 0])])


def two_point_pose(x: ArrayLike) -> Array:
    """The pose of the parameters x_co = (x, y, z, alpha) (``two_point_parameters``' inverse)."""
    c, s = np.cos(x[3]), np.sin(x[3])
    return pose_matrix(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]), x[:3])


def two_point_features(x: ArrayLike, p1: ArrayLike, p2: ArrayLike) -> tuple[Array, Array]:
    """s(x_co) = (X1, Y1, X2, Y2), the normalised images of the object points p1, p2 (in the object's
    z = 0 plane), and its Jacobian J_As = ds/dx_co (4 x 4)."""
    c, s_ = np.cos(x[3]), np.sin(x[3])
    z = x[2]
    rows, values = [], []
    for p in (p1, p2):
        X = x[0] + c * p[0] - s_ * p[1]
        Y = x[1] + s_ * p[0] + c * p[1]
        values += [X / z, Y / z]
        rows.append([1.0 / z, 0.0, -X / z ** 2, -(Y - x[1]) / z])
        rows.append([0.0, 1.0 / z, -Y / z ** 2, (X - x[0]) / z])
    return np.array(values), np.array(rows)


def pose_two_points(object_points: ArrayLike, image_xy: ArrayLike, cMo_initial: ArrayLike, *,
                    gain: float = TWO_POINTS_GAIN, step: float = TWO_POINTS_STEP, duration: float = 0.04) -> Array:
    """The notes' numerical pose estimation from the first two object points P1 and P2 (000, "Comparison
    Among Various Control Schemes": "x_co estimated with a numerical algorithm using only P1 and P2 (J_As
    is a (4x4) square matrix), integration step of 1 ms and K_s = 160 I (converges in 0.03 s)").

    The estimate x_co = (x, y, z, alpha) follows ``x_dot = J_As(x)^-1 K_s (s - s(x))`` by Euler steps of
    ``step`` for ``duration`` (one control period), from ``cMo_initial`` (the last estimate); the error
    then decays as exp(-K_s t). It assumes the object's plane parallel to the image (a SCARA's camera).

    >>> p = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]])
    >>> truth = two_point_pose([-0.1, 0.1, 0.6, -np.pi / 3])
    >>> xy = (p @ truth[:3, :3].T + truth[:3, 3])[:, :2] / 0.6
    >>> x = two_point_parameters(pose_two_points(p, xy, two_point_pose([0.0, 0.0, 0.5, 0.0])))
    >>> bool(np.abs(x - [-0.1, 0.1, 0.6, -np.pi / 3]).max() < 1e-3)
    True
    """
    points = np.asarray(object_points, dtype=float)
    if points.shape[0] < 2 or not np.allclose(points[:2, 2], 0.0):
        raise ValueError("the two-point estimator needs P1 and P2 in the object's z = 0 plane")
    p1, p2 = points[0], points[1]
    s = np.asarray(image_xy, dtype=float)[:2].reshape(4)
    x = two_point_parameters(cMo_initial)
    for _ in range(max(1, int(round(duration / step)))):
        s_hat, J = two_point_features(x, p1, p2)
        x = x + step * gain * np.linalg.solve(J, s - s_hat)
    return two_point_pose(x)
