"""Epipolar geometry of two views: essential and fundamental matrices, epipoles,
epipolar lines, the eight-point estimates and the decomposition of E.

Source: course notes 000, "Epipolar geometry". With two cameras 1 and 2 and a
point P, ``p^1 = o^1_{1,2} + R^1_2 p^2``; projecting (``lambda_i s~_i = p^i``)
and eliminating the depths gives the epipolar constraint

    s~_1^T E s~_2 = 0,      E = S(o^1_{1,2}) R^1_2                 (notes: "essential matrix")

where ``S(.)`` is the skew-symmetric matrix and ``(R^1_2, o^1_{1,2})`` is the
pose ``1M2`` of camera 2 in camera 1.

Convention in this module. Every function takes the pose ``c2Mc1`` (camera 1 in
camera 2, so ``X_2 = R X_1 + t``) and writes the constraint the other way round,

    x2~^T E x1~ = 0,        E = [t]x R,     (R, t) = c2Mc1,

which is the notes' equation with the labels 1 and 2 swapped, and OpenCV's
convention (``findEssentialMat``, ``recoverPose``, ``computeCorrespondEpilines``).
``x1, x2`` are normalised image points (x = X/Z, y = Y/Z); in pixels
``p~ = K x~`` and the same constraint reads ``p2~^T F p1~ = 0``.

Point arrays are (N, 2); homogeneous vectors and lines are (3,) or (N, 3).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vsdemo.geometry import inverse, skew
from vsdemo.vision.triangulation import triangulate

Array = NDArray[np.float64]

#: a rotation of -pi/2 about z (Hartley & Zisserman's W^T, OpenCV's W): E = U diag(1, 1, 0) V^T = [u3]x (U W V^T)
_W = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])


def homogeneous(points: ArrayLike) -> Array:
    """(N, 2) image points -> (N, 3) homogeneous points (x, y, 1).

    >>> homogeneous([[0.1, -0.2]])
    array([[ 0.1, -0.2,  1. ]])
    """
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    return np.hstack([points, np.ones((len(points), 1))])


def essential_from_pose(c2Mc1: ArrayLike) -> Array:
    """The essential matrix ``E = [t]x R`` of the pose ``c2Mc1 = (R, t)``: ``x2~^T E x1~ = 0``.

    This is the notes' ``E = S(o^1_{1,2}) R^1_2`` (``s~_1^T E s~_2 = 0``) with
    cameras 1 and 2 relabelled; pass ``c1Mc2`` instead to get the notes' own E.

    >>> from vsdemo.geometry import pose
    >>> essential_from_pose(pose([1.0, 0.0, 0.0]))     # pure sideways translation
    array([[ 0.,  0.,  0.],
           [ 0.,  0., -1.],
           [ 0.,  1.,  0.]])
    """
    c2Mc1 = np.asarray(c2Mc1, dtype=float)
    return skew(c2Mc1[:3, 3]) @ c2Mc1[:3, :3]


def fundamental_from_essential(E: ArrayLike, K1: ArrayLike, K2: ArrayLike | None = None) -> Array:
    """The fundamental matrix ``F = K2^-T E K1^-1``, so that ``p2~^T F p1~ = 0`` in pixels.

    ``K2`` defaults to ``K1`` (one moving camera).

    >>> K = [[800.0, 0.0, 320.0], [0.0, 800.0, 240.0], [0.0, 0.0, 1.0]]
    >>> E = [[0.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]
    >>> bool(np.allclose(fundamental_from_essential(E, K) * 800.0, [[0, 0, 0], [0, 0, -1], [0, 1, 0]]))
    True
    """
    K1 = np.asarray(K1, dtype=float)
    K2 = K1 if K2 is None else np.asarray(K2, dtype=float)
    return np.linalg.inv(K2).T @ np.asarray(E, dtype=float) @ np.linalg.inv(K1)


def epipolar_residuals(M: ArrayLike, points1: ArrayLike, points2: ArrayLike) -> Array:
    """The (N,) algebraic residuals ``x2~^T M x1~`` of the epipolar constraint (M = E or F).

    >>> E = [[0.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]
    >>> epipolar_residuals(E, [[0.1, 0.2]], [[-0.4, 0.2]])      # same row: on the epipolar line
    array([0.])
    """
    x1, x2 = homogeneous(points1), homogeneous(points2)
    return np.einsum("ni,ij,nj->n", x2, np.asarray(M, dtype=float), x1)


def epipoles(M: ArrayLike) -> tuple[Array, Array]:
    """The epipoles ``(e1, e2)`` of E or F: ``M e1 = 0`` (image 1), ``M^T e2 = 0`` (image 2).

    ``e1`` is the image of camera 2's centre in image 1, ``e2`` that of camera
    1's centre in image 2 (notes: "projections of the optical centers ... termed
    epipoles"). Each is homogeneous, scaled so that its last entry is 1 when it
    is finite; an epipole at infinity (image planes parallel to the baseline)
    comes back as a unit vector with last entry 0.

    >>> E = [[0.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]
    >>> e1, e2 = epipoles(E)            # sideways motion: both epipoles at infinity along x
    >>> np.abs(e1), np.abs(e2)
    (array([1., 0., 0.]), array([1., 0., 0.]))
    """
    U, _, Vt = np.linalg.svd(np.asarray(M, dtype=float))
    return _dehomogenise_direction(Vt[-1]), _dehomogenise_direction(U[:, -1])


def _dehomogenise_direction(e: Array, tolerance: float = 1e-12) -> Array:
    e = e / np.linalg.norm(e)
    if abs(e[2]) > tolerance:
        return e / e[2]
    e = e.copy()
    e[2] = 0.0
    return e


def epipolar_lines(M: ArrayLike, points: ArrayLike, from_image: int = 1) -> Array:
    """(N, 3) epipolar lines ``(a, b, c)``, ``a x + b y + c = 0``, scaled so ``a^2 + b^2 = 1``.

    ``from_image=1``: points of image 1, lines ``l2 = M x1~`` in image 2;
    ``from_image=2``: points of image 2, lines ``l1 = M^T x2~`` in image 1
    (OpenCV's ``computeCorrespondEpilines(points, whichImage, F)``). With M = F
    and pixel points the lines are in pixels; with M = E and normalised points
    they are in normalised coordinates. With that scaling, ``l . p~`` is the
    signed distance of a point to the line.

    >>> E = [[0.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]
    >>> epipolar_lines(E, [[0.1, 0.2]])                          # the row y = 0.2
    array([[ 0. , -1. ,  0.2]])
    """
    if from_image not in (1, 2):
        raise ValueError(f"from_image must be 1 or 2, not {from_image!r}")
    M = np.asarray(M, dtype=float)
    lines = homogeneous(points) @ (M.T if from_image == 1 else M)
    return lines / np.linalg.norm(lines[:, :2], axis=1, keepdims=True)


def hartley_normalisation(points: ArrayLike) -> tuple[Array, Array]:
    """Hartley's normalising similarity T: centroid to the origin, mean distance sqrt(2).

    Returns ``(normalised (N, 2) points, T)`` with ``x_n~ = T x~``. Used before the
    linear estimates of F, E and H so that their design matrices are well
    conditioned (Hartley 1997, "In defense of the eight-point algorithm").

    >>> pts, T = hartley_normalisation([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])
    >>> pts
    array([[-1., -1.],
           [ 1., -1.],
           [ 1.,  1.],
           [-1.,  1.]])
    """
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    centroid = points.mean(axis=0)
    mean_distance = np.linalg.norm(points - centroid, axis=1).mean()
    scale = np.sqrt(2.0) / mean_distance
    T = np.array([[scale, 0.0, -scale * centroid[0]], [0.0, scale, -scale * centroid[1]], [0.0, 0.0, 1.0]])
    return (points - centroid) * scale, T


def _epipolar_design_matrix(x1: Array, x2: Array) -> Array:
    """Rows ``kron(x2~, x1~)`` so that ``A vec_rows(M) = x2~^T M x1~`` for each correspondence."""
    return np.einsum("ni,nj->nij", homogeneous(x2), homogeneous(x1)).reshape(-1, 9)


def _null_vector_3x3(A: Array) -> Array:
    return np.linalg.svd(A)[2][-1].reshape(3, 3)


def enforce_rank_two(F: ArrayLike) -> Array:
    """The closest rank-2 matrix in Frobenius norm: SVD, smallest singular value set to 0.

    >>> enforce_rank_two(np.diag([3.0, 2.0, 1.0]))
    array([[3., 0., 0.],
           [0., 2., 0.],
           [0., 0., 0.]])
    """
    U, s, Vt = np.linalg.svd(np.asarray(F, dtype=float))
    return U @ np.diag([s[0], s[1], 0.0]) @ Vt


def project_to_essential(E: ArrayLike) -> Array:
    """The closest essential matrix: singular values ``(s1, s2, s3) -> (s, s, 0)``, ``s = (s1 + s2) / 2``.

    An essential matrix ``[t]x R`` has two equal singular values and one zero
    (Hartley & Zisserman, result 9.17).

    >>> project_to_essential(np.diag([3.0, 1.0, 0.5]))
    array([[2., 0., 0.],
           [0., 2., 0.],
           [0., 0., 0.]])
    """
    U, s, Vt = np.linalg.svd(np.asarray(E, dtype=float))
    mean = 0.5 * (s[0] + s[1])
    return U @ np.diag([mean, mean, 0.0]) @ Vt


def normalise_up_to_scale(M: ArrayLike) -> Array:
    """M divided by its Frobenius norm, sign chosen so the largest-magnitude entry is positive.

    Matrices defined up to scale and sign (E, F, H) compare equal after this.

    >>> normalise_up_to_scale([[0.0, -2.0], [0.0, 0.0]]) + 0.0
    array([[0., 1.],
           [0., 0.]])
    """
    M = np.asarray(M, dtype=float)
    M = M / np.linalg.norm(M)
    return M * np.sign(M.flat[np.argmax(np.abs(M))])


def _normalised_eight_point(points1: ArrayLike, points2: ArrayLike) -> tuple[Array, Array, Array]:
    """The eight-point system on Hartley-normalised points: (its least-squares matrix M_n, T1, T2)."""
    p1 = np.asarray(points1, dtype=float).reshape(-1, 2)
    p2 = np.asarray(points2, dtype=float).reshape(-1, 2)
    if len(p1) < 8 or len(p1) != len(p2):
        raise ValueError(f"need N >= 8 matching points in each image, got {len(p1)} and {len(p2)}")
    n1, T1 = hartley_normalisation(p1)
    n2, T2 = hartley_normalisation(p2)
    return _null_vector_3x3(_epipolar_design_matrix(n1, n2)), T1, T2


def fundamental_eight_point(pixels1: ArrayLike, pixels2: ArrayLike) -> Array:
    """The normalised eight-point estimate of F from N >= 8 pixel correspondences.

    1. Hartley-normalise each image: ``p_n~ = T_i p~``;
    2. each correspondence gives one linear equation ``p2n~^T F_n p1n~ = 0`` in the
       nine entries of F_n; the least-squares unit solution is the last right
       singular vector of the N x 9 design matrix;
    3. enforce rank 2 (the epipoles exist): zero the smallest singular value;
    4. undo the normalisation ``F = T2^T F_n T1``, scaled to ``F[2, 2] = 1`` when it
       is not zero (as OpenCV's ``FM_8POINT`` returns it), else to unit norm.
    """
    M_n, T1, T2 = _normalised_eight_point(pixels1, pixels2)
    F = T2.T @ enforce_rank_two(M_n) @ T1
    return F / F[2, 2] if abs(F[2, 2]) > 1e-12 * np.linalg.norm(F) else F / np.linalg.norm(F)


def essential_eight_point(points1: ArrayLike, points2: ArrayLike) -> Array:
    """The eight-point estimate of E from N >= 8 normalised correspondences (x2~^T E x1~ = 0).

    Same linear system as for F, on normalised coordinates (with Hartley's
    conditioning as well, which costs nothing), then projected onto the
    essential matrices: singular values ``(s, s, 0)``. Returned with unit
    Frobenius norm (so ``s = 1/sqrt(2)``); E is defined up to scale and sign.
    """
    M_n, T1, T2 = _normalised_eight_point(points1, points2)
    E = project_to_essential(T2.T @ M_n @ T1)
    return E / np.linalg.norm(E)


def decompose_essential(E: ArrayLike) -> list[Array]:
    """The four candidate poses ``c2Mc1`` of an essential matrix, translation of unit norm.

    With ``E = U diag(1, 1, 0) V^T`` (U, V rotations) and ``W`` a rotation of
    -pi/2 about z, ``E = [t]x R`` has exactly the solutions (Hartley & Zisserman, result 9.19)

        R in {R1 = U W V^T, R2 = U W^T V^T},     t = +- u3   (last column of U),

    in the order (R1, t), (R1, -t), (R2, t), (R2, -t). OpenCV's
    ``decomposeEssentialMat`` returns R1, R2 and t with the same formulas. Only
    one of the four puts the points in front of both cameras: see
    ``pose_from_essential``.
    """
    U, _, Vt = np.linalg.svd(np.asarray(E, dtype=float))
    U = U * np.sign(np.linalg.det(U))
    Vt = Vt * np.sign(np.linalg.det(Vt))
    t = U[:, 2]
    poses = []
    for R in (U @ _W @ Vt, U @ _W.T @ Vt):
        for sign in (1.0, -1.0):
            c2Mc1 = np.eye(4)
            c2Mc1[:3, :3] = R
            c2Mc1[:3, 3] = sign * t
            poses.append(c2Mc1)
    return poses


def count_in_front(c2Mc1: ArrayLike, points1: ArrayLike, points2: ArrayLike) -> int:
    """How many correspondences triangulate in front of both cameras (Z1 > 0 and Z2 > 0) for c2Mc1."""
    c2Mc1 = np.asarray(c2Mc1, dtype=float)
    p1 = triangulate(points1, points2, inverse(c2Mc1))
    p2 = p1 @ c2Mc1[:3, :3].T + c2Mc1[:3, 3]
    return int(np.count_nonzero((p1[:, 2] > 0.0) & (p2[:, 2] > 0.0)))


def pose_from_essential(E: ArrayLike, points1: ArrayLike, points2: ArrayLike) -> tuple[Array, int]:
    """The cheirality choice: the candidate ``c2Mc1`` with the most points in front of both cameras.

    Returns ``(c2Mc1, number of points in front)``; the translation has unit
    norm (the scale of a two-view reconstruction is unknown). This is what
    OpenCV's ``recoverPose`` does, up to its distance threshold.
    """
    candidates = decompose_essential(E)
    counts = [count_in_front(c2Mc1, points1, points2) for c2Mc1 in candidates]
    best = int(np.argmax(counts))
    return candidates[best], counts[best]
