"""Rigid-body geometry: SO(3) and SE(3) as used throughout vsdemo.

Conventions (README, "Conventions"):

- A pose is a 4x4 homogeneous matrix ``aMb``: the pose of frame b expressed in
  frame a, so that a point with coordinates ``X_b`` in frame b has coordinates
  ``X_a = aRb X_b + atb`` in frame a (course 001, "Change of frames").
- A rotation is also written as a theta-u vector: unit axis u times angle theta
  (radians in code, degrees in scenario files).
- A twist ``v = (vx, vy, vz, wx, wy, wz)`` is the camera's kinematic screw,
  expressed at the camera origin in the camera frame.

The functions that run at every control step (``exp_se3``, ``thetau_from_rotation``)
are written with scalar ``math`` on purpose: for 3-vectors it is several times
faster than numpy calls, and the tests check them against scipy's ``Rotation``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]

#: below this angle (rad) the closed forms switch to their Taylor expansions
SMALL_ANGLE = 1e-6


def skew(w: ArrayLike) -> Array:
    """The skew-symmetric matrix ``[w]x`` with ``[w]x a = w x a`` (course 001, p. 11).

    >>> skew([1.0, 2.0, 3.0])
    array([[ 0., -3.,  2.],
           [ 3.,  0., -1.],
           [-2.,  1.,  0.]])
    """
    wx, wy, wz = (float(c) for c in np.asarray(w, dtype=float).reshape(3))
    return np.array([[0.0, -wz, wy], [wz, 0.0, -wx], [-wy, wx, 0.0]])


def sinc(x: float) -> float:
    """sin(x) / x, continuous at 0 (the course's sinc, unnormalised)."""
    if abs(x) < 1e-4:
        return 1.0 - x * x / 6.0
    return math.sin(x) / x


def rotation_from_thetau(thetau: ArrayLike) -> Array:
    """Rodrigues' formula R = cos(t) I + sin(t) [u]x + (1 - cos t) u u^T (course 001, p. 11).

    ``thetau`` is the rotation vector theta * u in radians; this is the SO(3)
    exponential map.

    >>> np.round(rotation_from_thetau([0.0, 0.0, np.pi / 2]), 12)
    array([[ 0., -1.,  0.],
           [ 1.,  0.,  0.],
           [ 0.,  0.,  1.]])
    """
    wx, wy, wz = (float(c) for c in np.asarray(thetau, dtype=float).reshape(3))
    return np.array(_rodrigues(wx, wy, wz))


def _exp_coefficients(theta2: float) -> tuple[float, float, float]:
    """sin(t)/t, (1 - cos t)/t^2 and (t - sin t)/t^3 for t^2 = theta2 (their Taylor expansions below
    SMALL_ANGLE)."""
    if theta2 < SMALL_ANGLE * SMALL_ANGLE:
        return 1.0 - theta2 / 6.0, 0.5 - theta2 / 24.0, 1.0 / 6.0 - theta2 / 120.0
    theta = math.sqrt(theta2)
    sin_t = math.sin(theta)
    return sin_t / theta, (1.0 - math.cos(theta)) / theta2, (theta - sin_t) / (theta2 * theta)


def _rodrigues(wx: float, wy: float, wz: float) -> list[list[float]]:
    """Rotation matrix of the rotation vector (wx, wy, wz), as nested lists."""
    a, b, _ = _exp_coefficients(wx * wx + wy * wy + wz * wz)
    return _rotation_rows(wx, wy, wz, a, b)


def _rotation_rows(wx: float, wy: float, wz: float, a: float, b: float) -> list[list[float]]:
    """I + a [w]x + b [w]x^2 (Rodrigues' formula with a = sin(t)/t, b = (1 - cos t)/t^2), as nested lists."""
    return [
        [1.0 - b * (wy * wy + wz * wz), -a * wz + b * wx * wy, a * wy + b * wx * wz],
        [a * wz + b * wx * wy, 1.0 - b * (wx * wx + wz * wz), -a * wx + b * wy * wz],
        [-a * wy + b * wx * wz, a * wx + b * wy * wz, 1.0 - b * (wx * wx + wy * wy)],
    ]


def thetau_from_rotation(R: ArrayLike) -> Array:
    """The theta-u vector of a rotation matrix (SO(3) logarithm), theta in [0, pi].

    Accurate at and near theta = 0 (first-order expansion) and near theta = pi,
    where sin(theta) vanishes and the axis is read from the symmetric part
    ``(R + R^T) / 2 = cos(t) I + (1 - cos t) u u^T`` instead; the sign of u is
    then fixed by the antisymmetric part, and is arbitrary exactly at pi.

    >>> np.round(thetau_from_rotation(rotation_from_thetau([0.1, -0.2, 0.3])), 12)
    array([ 0.1, -0.2,  0.3])
    """
    R = np.asarray(R, dtype=float)
    r00, r01, r02 = float(R[0, 0]), float(R[0, 1]), float(R[0, 2])
    r10, r11, r12 = float(R[1, 0]), float(R[1, 1]), float(R[1, 2])
    r20, r21, r22 = float(R[2, 0]), float(R[2, 1]), float(R[2, 2])
    # 2 sin(t) u, from the antisymmetric part
    sx, sy, sz = r21 - r12, r02 - r20, r10 - r01
    cos_t = max(-1.0, min(1.0, 0.5 * (r00 + r11 + r22 - 1.0)))
    sin_t = 0.5 * math.sqrt(sx * sx + sy * sy + sz * sz)
    theta = math.atan2(sin_t, cos_t)
    if cos_t > -0.9:
        # theta < ~154 deg: theta / sin(theta) is well conditioned
        k = 0.5 * (1.0 + theta * theta / 6.0) if sin_t < 1e-6 else 0.5 * theta / sin_t
        return np.array([k * sx, k * sy, k * sz])
    # near pi: u u^T = (sym(R) - cos t I) / (1 - cos t); take its largest column
    one_minus_cos = 1.0 - cos_t
    diag = [(r00 - cos_t) / one_minus_cos, (r11 - cos_t) / one_minus_cos, (r22 - cos_t) / one_minus_cos]
    i = int(np.argmax(diag))
    sym = [[r00, 0.5 * (r01 + r10), 0.5 * (r02 + r20)],
           [0.5 * (r01 + r10), r11, 0.5 * (r12 + r21)],
           [0.5 * (r02 + r20), 0.5 * (r12 + r21), r22]]
    col = [sym[j][i] / one_minus_cos for j in range(3)]
    col[i] = diag[i]
    norm = math.sqrt(col[0] ** 2 + col[1] ** 2 + col[2] ** 2)
    u = [c / norm for c in col]
    if u[0] * sx + u[1] * sy + u[2] * sz < 0.0:
        u = [-c for c in u]
    return np.array([theta * u[0], theta * u[1], theta * u[2]])


def exp_se3(twist: ArrayLike) -> Array:
    """The pose reached by applying the constant twist ``(v, w)`` for unit time.

    SE(3) exponential: ``[[exp([w]x), J(w) v], [0, 1]]`` with the left Jacobian
    ``J = I + (1 - cos t)/t^2 [w]x + (t - sin t)/t^3 [w]x^2``. A camera at
    ``wMc`` moving with twist ``v`` (camera frame) for ``dt`` ends at
    ``wMc @ exp_se3(v * dt)``: a screw motion, not a straight line.

    >>> np.round(exp_se3([1.0, 0.0, 0.0, 0.0, 0.0, 0.0]), 12)[:3, 3]
    array([1., 0., 0.])
    """
    vx, vy, vz, wx, wy, wz = (float(c) for c in np.asarray(twist, dtype=float).reshape(6))
    return np.array(exp_se3_rows(vx, vy, vz, wx, wy, wz))


def exp_se3_rows(vx: float, vy: float, vz: float, wx: float, wy: float, wz: float) -> list[list[float]]:
    """``exp_se3`` on six scalars, as nested lists: the form the servo loop uses at every step."""
    a, b, c = _exp_coefficients(wx * wx + wy * wy + wz * wz)
    R = _rotation_rows(wx, wy, wz, a, b)
    # J v = v + b (w x v) + c (w x (w x v))
    cx, cy, cz = wy * vz - wz * vy, wz * vx - wx * vz, wx * vy - wy * vx
    ccx, ccy, ccz = wy * cz - wz * cy, wz * cx - wx * cz, wx * cy - wy * cx
    tx = vx + b * cx + c * ccx
    ty = vy + b * cy + c * ccy
    tz = vz + b * cz + c * ccz
    return [R[0] + [tx], R[1] + [ty], R[2] + [tz], [0.0, 0.0, 0.0, 1.0]]


def log_se3(T: ArrayLike) -> Array:
    """The twist ``(v, w)`` whose exponential is the pose T (inverse of ``exp_se3``)."""
    T = np.asarray(T, dtype=float)
    w = thetau_from_rotation(T[:3, :3])
    theta = float(np.linalg.norm(w))
    W = skew(w)
    if theta < SMALL_ANGLE:
        J_inv = np.eye(3) - 0.5 * W + W @ W / 12.0
    else:
        half = 0.5 * theta
        coef = (1.0 - half * math.cos(half) / math.sin(half)) / (theta * theta)
        J_inv = np.eye(3) - 0.5 * W + coef * (W @ W)
    return np.concatenate([J_inv @ T[:3, 3], w])


def pose(translation: ArrayLike = (0.0, 0.0, 0.0), thetau: ArrayLike = (0.0, 0.0, 0.0)) -> Array:
    """The 4x4 pose with the given translation (m) and theta-u rotation (rad)."""
    T = np.eye(4)
    T[:3, :3] = rotation_from_thetau(thetau)
    T[:3, 3] = np.asarray(translation, dtype=float).reshape(3)
    return T


def pose_from_vector(vector: ArrayLike) -> Array:
    """The pose of a scenario file: ``[tx, ty, tz, tux, tuy, tuz]``, metres and degrees.

    As ViSP's ``vpHomogeneousMatrix(tx, ty, tz, tux, tuy, tuz)`` but with the
    theta-u angles in degrees.

    >>> np.round(pose_from_vector([0.1, 0.0, 1.0, 0.0, 0.0, 90.0]), 12)[0]
    array([ 0. , -1. ,  0. ,  0.1])
    """
    v = np.asarray(vector, dtype=float).reshape(6)
    return pose(v[:3], np.radians(v[3:]))


def pose_to_vector(T: ArrayLike) -> Array:
    """Inverse of ``pose_from_vector``: ``[tx, ty, tz, tux, tuy, tuz]`` in metres and degrees."""
    T = np.asarray(T, dtype=float)
    return np.concatenate([T[:3, 3], np.degrees(thetau_from_rotation(T[:3, :3]))])


def inverse(T: ArrayLike) -> Array:
    """The inverse pose: ``inverse(aMb) = bMa = [[R^T, -R^T t], [0, 1]]``."""
    T = np.asarray(T, dtype=float)
    Ti = np.eye(4)
    Rt = T[:3, :3].T
    Ti[:3, :3] = Rt
    Ti[:3, 3] = -Rt @ T[:3, 3]
    return Ti


def inverse_all(aMb: ArrayLike) -> Array:
    """``inverse`` of each of a stack of poses (K, 4, 4), at once.

    >>> T = pose([1.0, 2.0, 3.0], [0.0, 0.0, 0.5])
    >>> bool(np.allclose(inverse_all(np.stack([T, T]))[1], inverse(T)))
    True
    """
    aMb = np.asarray(aMb, dtype=float)
    out = np.zeros_like(aMb)
    Rt = np.transpose(aMb[:, :3, :3], (0, 2, 1))
    out[:, :3, :3] = Rt
    out[:, :3, 3] = -np.einsum("kij,kj->ki", Rt, aMb[:, :3, 3])
    out[:, 3, 3] = 1.0
    return out


def twist_transform(aMb: ArrayLike) -> Array:
    """The 6x6 velocity twist transform ``aVb = [[aRb, [atb]x aRb], [0, aRb]]`` (course 001, p. 12).

    It maps a twist expressed at the origin of b in frame b to the same motion
    expressed at the origin of a in frame a: ``v_a = aVb v_b``.
    """
    aMb = np.asarray(aMb, dtype=float)
    R, t = aMb[:3, :3], aMb[:3, 3]
    V = np.zeros((6, 6))
    V[:3, :3] = R
    V[:3, 3:] = skew(t) @ R
    V[3:, 3:] = R
    return V


def is_rotation(R: ArrayLike, tolerance: float = 1e-6) -> bool:
    """True when R is orthonormal with determinant +1, within ``tolerance``."""
    R = np.asarray(R, dtype=float)
    return R.shape == (3, 3) and bool(
        np.allclose(R.T @ R, np.eye(3), atol=tolerance) and abs(np.linalg.det(R) - 1.0) < tolerance
    )
