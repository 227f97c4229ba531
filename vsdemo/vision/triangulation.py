"""Triangulation of points seen by two calibrated cameras, and absolute orientation.

Source: course notes 000, "Triangulation" and "Absolute orientation". The base
frame is camera 1; ``c1Mc2 = (R, o)`` is the pose of camera 2 in camera 1 (the
notes' ``R^1_2``, ``o^1_{1,2}``), and ``s_i = (X_i, Y_i)`` are normalised image
coordinates. A point ``p`` (in frame 1) satisfies

    p = lambda_1 s~_1,       p = o + lambda_2 R s~_2.

Point arrays are (N, 2) image points and (N, 3) space points.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vsdemo.geometry import inverse

Array = NDArray[np.float64]


def triangulation_system(points1: ArrayLike, points2: ArrayLike, c1Mc2: ArrayLike) -> tuple[Array, Array]:
    """The notes' four linear equations in the three unknowns of p, for each correspondence.

    Eliminating ``lambda_1`` and ``lambda_2`` (notes, "Triangulation"):

        [1  0  -X1]                 [r1^T - X2 r3^T]       [ox - oz X2]
        [0  1  -Y1] p = 0,          [r2^T - Y2 r3^T] p  =  [oy - oz Y2]

    with ``R = [r1 r2 r3]`` and ``R^T o = (ox, oy, oz)``. Returns ``(A, b)`` of
    shapes (N, 4, 3) and (N, 4) with ``A p = b``.

    >>> from vsdemo.geometry import pose
    >>> A, b = triangulation_system([[0.1, 0.05]], [[-0.1, 0.05]], pose([0.2, 0.0, 0.0]))
    >>> A[0] + 0.0, b[0] + 0.0
    (array([[ 1.  ,  0.  , -0.1 ],
           [ 0.  ,  1.  , -0.05],
           [ 1.  ,  0.  ,  0.1 ],
           [ 0.  ,  1.  , -0.05]]), array([0. , 0. , 0.2, 0. ]))
    """
    x1 = np.asarray(points1, dtype=float).reshape(-1, 2)
    x2 = np.asarray(points2, dtype=float).reshape(-1, 2)
    c1Mc2 = np.asarray(c1Mc2, dtype=float)
    R, o = c1Mc2[:3, :3], c1Mc2[:3, 3]
    r1, r2, r3 = R[:, 0], R[:, 1], R[:, 2]
    ox, oy, oz = R.T @ o
    n = len(x1)
    A = np.zeros((n, 4, 3))
    A[:, 0, 0] = 1.0
    A[:, 0, 2] = -x1[:, 0]
    A[:, 1, 1] = 1.0
    A[:, 1, 2] = -x1[:, 1]
    A[:, 2] = r1 - x2[:, :1] * r3
    A[:, 3] = r2 - x2[:, 1:] * r3
    b = np.zeros((n, 4))
    b[:, 2] = ox - oz * x2[:, 0]
    b[:, 3] = oy - oz * x2[:, 1]
    return A, b


def triangulate(points1: ArrayLike, points2: ArrayLike, c1Mc2: ArrayLike) -> Array:
    """Least-squares solution of the four equations for each point: (N, 3) points in frame 1.

    Exact data make the four equations consistent (rank 3); with noise they are
    not, and ``p = A^+ b`` minimises ``||A p - b||`` (notes: "suitable algorithms
    based on least-squares techniques").

    >>> from vsdemo.geometry import pose
    >>> triangulate([[0.1, 0.05]], [[-0.1, 0.05]], pose([0.2, 0.0, 0.0]))   # rig of baseline 0.2 m
    array([[0.1 , 0.05, 1.  ]])
    """
    A, b = triangulation_system(points1, points2, c1Mc2)
    return np.einsum("nij,nj->ni", np.linalg.pinv(A), b)


def triangulate_in_world(points1: ArrayLike, points2: ArrayLike, wMc1: ArrayLike, wMc2: ArrayLike) -> Array:
    """Triangulate with both camera poses known in a world frame: (N, 3) points in the world frame.

    ``c1Mc2 = inverse(wMc1) wMc2``, then ``p_w = wMc1 p_1``.
    """
    wMc1 = np.asarray(wMc1, dtype=float)
    p1 = triangulate(points1, points2, inverse(wMc1) @ np.asarray(wMc2, dtype=float))
    return p1 @ wMc1[:3, :3].T + wMc1[:3, 3]


def triangulate_parallel_rig(points1: ArrayLike, points2: ArrayLike, baseline: float) -> Array:
    """The notes' closed form for parallel, aligned image planes: (N, 3) points in frame 1.

    With ``R = I`` and ``R^T o = (b, 0, 0)`` (camera 2 a distance b > 0 along
    camera 1's x axis) the system solves to

        p_x = X1 b / (X1 - X2),   p_y = Y1 b / (X1 - X2),   p_z = b / (X1 - X2).

    The disparity ``X1 - X2`` is positive for points in front of the rig.

    >>> triangulate_parallel_rig([[0.1, 0.05]], [[-0.1, 0.05]], baseline=0.2)
    array([[0.1 , 0.05, 1.  ]])
    """
    x1 = np.asarray(points1, dtype=float).reshape(-1, 2)
    x2 = np.asarray(points2, dtype=float).reshape(-1, 2)
    depth = baseline / (x1[:, 0] - x2[:, 0])
    return np.column_stack([x1[:, 0] * depth, x1[:, 1] * depth, depth])


def absolute_orientation(points_a: ArrayLike, points_b: ArrayLike) -> Array:
    """The rigid motion ``aMb`` minimising ``sum ||p_i - o - R p'_i||^2`` (notes, "Absolute orientation").

    ``points_a`` are the ``p_i`` (frame a, e.g. triangulated at time t),
    ``points_b`` the same points ``p'_i`` in frame b (time t'), N >= 3 not collinear.

    - the translation is ``o = p_bar - R p'_bar`` (centroids ``p_bar``, ``p'_bar``);
    - R maximises ``tr(R^T K)``, ``K = sum (p_i - p_bar)(p'_i - p'_bar)^T``, so with
      ``K = U Sigma V^T``: ``R = U diag(1, 1, sigma) V^T``, ``sigma = det(U V^T)``
      (the notes' solution for the closest rotation; Arun, Huang & Blostein 1987;
      Umeyama 1991 without scale). The ``sigma`` fix keeps ``det R = +1`` where a
      plain ``U V^T`` would return a reflection.

    >>> from vsdemo.geometry import pose
    >>> aMb = pose([0.1, 0.2, 0.3], [0.0, 0.0, np.pi / 2])
    >>> pb = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    >>> pa = pb @ aMb[:3, :3].T + aMb[:3, 3]
    >>> bool(np.allclose(absolute_orientation(pa, pb), aMb))
    True
    """
    pa = np.asarray(points_a, dtype=float).reshape(-1, 3)
    pb = np.asarray(points_b, dtype=float).reshape(-1, 3)
    if len(pa) < 3 or len(pa) != len(pb):
        raise ValueError(f"need N >= 3 matching points in each set, got {len(pa)} and {len(pb)}")
    centroid_a, centroid_b = pa.mean(axis=0), pb.mean(axis=0)
    K = (pa - centroid_a).T @ (pb - centroid_b)
    U, _, Vt = np.linalg.svd(K)
    sigma = np.sign(np.linalg.det(U @ Vt))
    R = U @ np.diag([1.0, 1.0, sigma]) @ Vt
    aMb = np.eye(4)
    aMb[:3, :3] = R
    aMb[:3, 3] = centroid_a - R @ centroid_b
    return aMb
