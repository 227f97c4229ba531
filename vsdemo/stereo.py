"""Stereo visual servoing with a single point: the rig model and the seven control laws of
Cervera, Berry & Martinet, "Stereo visual servoing with a single point: a comparative study"
(seed 002; equation numbers below are the paper's).

Frames (all poses ``aMb`` as in the README's "Conventions"):

- ``w``: the world, where the observed point ``P`` is fixed.
- ``e``: the end-effector (the paper's control frame F_e). The controller's twist
  ``v = (vx, vy, vz, wx, wy, wz)`` is expressed in e, and a free-flying end-effector
  applies it as ``wMe <- wMe exp(v dt)``.
- ``rig``: the stereo rig: origin at the midpoint of the two optical centres, x along the
  baseline from the left to the right camera, z along the (nominal) optical axes. The paper
  puts F_e there ("the control frame F_e is located at the center of both frames", Fig. 2),
  so ``eMrig = I`` by default; another ``eMrig`` is allowed and the laws that take the frames
  into account use it.
- ``l``, ``r``: the left and right cameras (x right, y down, z forward). Nominally
  ``rigMl = trans(-b/2, 0, 0)`` and ``rigMr = trans(+b/2, 0, 0)``, which gives the paper's
  eq. (5): ``u_l = Fu (X + b/2) / Z``, ``u_r = Fu (X - b/2) / Z``, ``v_l = v_r = Fv Y / Z``.
  The paper's ``Q_1, Q_2`` (F_e -> F_l, F_r) are our ``lMe = inverse(eMl)``, ``rMe``.

The measurement is the paper's raw feature vector (eq. 1) ``s = (u_l, v_l, u_r, v_r)`` in
pixels. The paper's formulas use pixels relative to the principal point (no u0, v0 appears
in eqs. 5-18), so every law first subtracts the *nominal* principal points. The camera skew
``theta_uv`` of the paper's ``C_i`` is zero here.

Calibration error: the controller only knows a nominal ``StereoRig``; the measurements come
from a "true" rig, ``CalibrationError.apply(nominal)``: each camera rotated about its optical
centre by a small theta-u misalignment, its focal lengths scaled, its principal point shifted,
and the baseline changed.

The paper's desired image points are "(-40, 0) and (40, 0) for the left and right camera"
(Sec. 4.1.1). With eq. (5) that gives a negative disparity u_l - u_r = -80, i.e. a point
behind the rig, so the paper's sign convention for u differs from its eq. (5) somewhere.
We keep eq. (5) and the magnitudes: ``u_l* = +40, u_r* = -40, v* = 0`` (centred pixels), a
point on the rig's axis at ``Z* = b Fu / 80 = 0.4425 m``.

The study's finding, as this simulation shows it (the lesson ``stereo-seven-laws``, ``vsdemo stereo``;
left camera misaligned by (0.5, -0.5, 1) deg, right by (-0.5, 0.5, -0.5) deg, focal lengths
off by 3 %, baseline by +3 mm; mean |omega_z| in rad/s over the last 50 positioning
iterations / over the secondary task; tests/test_stereo.py asserts it):

    law 1 stereo 2D point (rank 3)        2e-6  / 3e-5
    law 2 simplified stereo 2D point      0.062 / 0.062   (keeps turning: 73 deg over the run)
    law 3 3D point                        0     / 3e-5
    law 4 linearised 2D point and Z       0     / 3e-5
    law 5 2D point and Z, end-effector    2e-6  / 1e-4
    law 6 2D point and Z, camera          2e-6  / 2e-3    (oscillates with zero mean)
    law 7 2D point and Z, direct          2e-7  / 2e-3    (oscillates with zero mean)

The misaligned cameras break the nominal epipolar constraint v_l = v_r, so s* is
unreachable; law 2's rank-4 matrix models both cameras at F_e, where a rotation about z
would separate v_l and v_r, so L^+ e never vanishes and the rig spins. What decides law 1
is the rank of its inverse: at its structural rank 3 it stops; a plain pseudo-inverse
inverts the fourth singular value that the miscalibration brings (1/1900 of the largest at the
start, 1/4800 where law 1 comes to rest at rank 3), and law 1 spins at 15.7 rad/s (mean |omega_z|
over the last 50 positioning steps) and retreats until it stops as diverged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vsdemo.camera import PinholeCamera
from vsdemo.geometry import inverse, pose, skew, twist_transform
from vsdemo.robots.registry import rig_setup
from vsdemo.vision.epipolar import essential_from_pose, fundamental_from_essential

Array = NDArray[np.float64]

#: the paper's table (Sec. 4): Fu = 300, Fv = 450 pixels, b = 118 mm. The image size and the
#: principal point are not given; a 320 x 240 image with (u0, v0) at its centre is our choice.
PAPER_FU = 300.0
PAPER_FV = 450.0
PAPER_BASELINE = 0.118
PAPER_CAMERA = PinholeCamera(fx=PAPER_FU, fy=PAPER_FV, cx=160.0, cy=120.0, width=320, height=240)
#: the paper's timing and gains (Sec. 4): 33 ms per iteration, 300 iterations of positioning,
#: then the circular secondary task with A = 0.6 m, omega = pi/5 rad/s; gains 1 and 0.2
PAPER_DT = 0.033
PAPER_POSITIONING_ITERATIONS = 300
PAPER_AMPLITUDE = 0.6
PAPER_OMEGA = math.pi / 5.0
PAPER_GAIN = 1.0
PAPER_SECONDARY_GAIN = 0.2
#: the desired image points, centred pixels (u_l, v_l, u_r, v_r): see the module docstring
PAPER_DESIRED_CENTRED = np.array([40.0, 0.0, -40.0, 0.0])


# --------------------------------------------------------------------------- the rig


@dataclass(frozen=True, eq=False)
class StereoRig:
    """Two pinhole cameras on a rig carried by the end-effector.

    ``left``/``right``: intrinsics (fx = Fu, fy = Fv, cx = u0, cy = v0, pixels).
    ``baseline``: distance between the optical centres (m).
    ``eMrig``: the rig frame in the end-effector frame (identity in the paper).
    ``left_misalignment``/``right_misalignment``: theta-u rotation (rad) of each camera about
    its own optical centre, relative to the parallel configuration: ``rigMl = trans(-b/2) R_l``.
    A nominal rig has zero misalignments; only a "true" rig built by ``CalibrationError`` has
    others (the laws assume a parallel rig, as the paper does). The frames below are computed
    once per rig (a rig is immutable: ``dataclasses.replace`` makes a new one).

    >>> rig = paper_rig()
    >>> rig.eMl[:3, 3], rig.eMr[:3, 3]
    (array([-0.059,  0.   ,  0.   ]), array([0.059, 0.   , 0.   ]))
    """

    left: PinholeCamera = PAPER_CAMERA
    right: PinholeCamera = PAPER_CAMERA
    baseline: float = PAPER_BASELINE
    eMrig: Array = field(default_factory=lambda: np.eye(4))
    left_misalignment: Array = field(default_factory=lambda: np.zeros(3))
    right_misalignment: Array = field(default_factory=lambda: np.zeros(3))

    @cached_property
    def rigMl(self) -> Array:
        return pose([-0.5 * self.baseline, 0.0, 0.0], self.left_misalignment)

    @cached_property
    def rigMr(self) -> Array:
        return pose([0.5 * self.baseline, 0.0, 0.0], self.right_misalignment)

    @cached_property
    def eMl(self) -> Array:
        """The left camera in the end-effector frame (inverse of the paper's Q_1)."""
        return np.asarray(self.eMrig) @ self.rigMl

    @cached_property
    def eMr(self) -> Array:
        """The right camera in the end-effector frame (inverse of the paper's Q_2)."""
        return np.asarray(self.eMrig) @ self.rigMr

    @cached_property
    def lMe(self) -> Array:
        return inverse(self.eMl)

    @cached_property
    def rMe(self) -> Array:
        return inverse(self.eMr)

    @cached_property
    def lVe(self) -> Array:
        """The paper's screw transform ``lM_e`` (eq. 10): ``v_l = lVe v_e``."""
        return twist_transform(self.lMe)

    @cached_property
    def rVe(self) -> Array:
        """The paper's ``rM_e`` (eq. 10): ``v_r = rVe v_e``."""
        return twist_transform(self.rMe)

    @cached_property
    def lMr(self) -> Array:
        """The right camera in the left camera's frame (how the app hangs the right frustum on the left one)."""
        return inverse(self.eMl) @ self.eMr

    @cached_property
    def rMl(self) -> Array:
        """The left camera in the right camera's frame (``X_r = rRl X_l + rtl``)."""
        return inverse(self.eMr) @ self.eMl

    def points_in_cameras(self, P_e: ArrayLike) -> tuple[Array, Array]:
        """The point (3,) of frame e in the left and right camera frames."""
        P = np.append(np.asarray(P_e, dtype=float).reshape(3), 1.0)
        return (self.lMe @ P)[:3], (self.rMe @ P)[:3]

    def project(self, P_e: ArrayLike) -> Array:
        """The measurement ``s = (u_l, v_l, u_r, v_r)`` (pixels, eq. 1) of a point given in frame e.

        >>> paper_rig().project([0.0, 0.0, 0.4425]) - [160, 120, 160, 120]
        array([ 40.,   0., -40.,   0.])
        """
        P_l, P_r = self.points_in_cameras(P_e)
        out = np.empty(4)
        for i, (P, cam) in enumerate(((P_l, self.left), (P_r, self.right))):
            out[2 * i] = cam.cx + cam.fx * P[0] / P[2]
            out[2 * i + 1] = cam.cy + cam.fy * P[1] / P[2]
        return out

    def project_all(self, P_e: ArrayLike) -> Array:
        """``project`` of each of (K, 3) points of frame e at once: (K, 4) pixels.

        >>> paper_rig().project_all([[0.0, 0.0, 0.4425]] * 2)[1] - [160, 120, 160, 120]
        array([ 40.,   0., -40.,   0.])
        """
        P = np.column_stack([np.asarray(P_e, dtype=float).reshape(-1, 3), np.ones(len(np.atleast_2d(P_e)))])
        out = np.empty((len(P), 4))
        for i, (xMe, cam) in enumerate(((self.lMe, self.left), (self.rMe, self.right))):
            X = P @ xMe.T
            out[:, 2 * i] = cam.cx + cam.fx * X[:, 0] / X[:, 2]
            out[:, 2 * i + 1] = cam.cy + cam.fy * X[:, 1] / X[:, 2]
        return out

    def centred(self, s: ArrayLike) -> Array:
        """Pixels relative to the principal points, the paper's (u_l, v_l, u_r, v_r) of eqs. 5-18."""
        s = np.asarray(s, dtype=float).reshape(4)
        return s - (self.left.cx, self.left.cy, self.right.cx, self.right.cy)

    def uncentred(self, s_centred: ArrayLike) -> Array:
        """Inverse of ``centred``: raw pixels from centred ones."""
        s_centred = np.asarray(s_centred, dtype=float).reshape(4)
        return s_centred + (self.left.cx, self.left.cy, self.right.cx, self.right.cy)

    def in_images(self, s: ArrayLike) -> bool | Array:
        """Do both images see the point(s) s (4,) or (K, 4)?"""
        s = np.asarray(s, dtype=float)
        seen = self.left.in_image(s[..., :2]) & self.right.in_image(s[..., 2:])
        return bool(seen) if s.ndim == 1 else seen


def rig_fundamental(rig: StereoRig) -> Array:
    """The rig's fundamental matrix in pixels, ``p_r~^T F p_l~ = 0`` (vsdemo.vision.epipolar's
    convention with camera 1 = left, camera 2 = right, ``c2Mc1 = rMl``).

    For the nominal parallel rig the epipolar lines are the image rows, ``v_l = v_r``; a
    misaligned true rig has other lines, and the nominal constraint no longer holds for its
    images: that is what makes the paper's desired pair s* unreachable.
    """
    E = essential_from_pose(rig.rMl)
    return fundamental_from_essential(E, rig.left.K, rig.right.K)


def paper_rig() -> StereoRig:
    """The paper's nominal rig: Fu = 300, Fv = 450, b = 118 mm, F_e at the rig centre."""
    return StereoRig()


@dataclass(frozen=True)
class CalibrationError:
    """How the true rig differs from the nominal one the controller uses.

    Misalignments are theta-u vectors in radians (rotation of each camera about its optical
    centre); focal scales multiply (Fu, Fv); principal-point offsets are pixels; the
    baseline error is added (m).

    >>> true = CalibrationError(baseline_error=0.002).apply(paper_rig())
    >>> round(true.baseline, 3)
    0.12
    """

    left_misalignment: tuple[float, float, float] = (0.0, 0.0, 0.0)
    right_misalignment: tuple[float, float, float] = (0.0, 0.0, 0.0)
    left_focal_scale: tuple[float, float] = (1.0, 1.0)
    right_focal_scale: tuple[float, float] = (1.0, 1.0)
    left_principal_offset: tuple[float, float] = (0.0, 0.0)
    right_principal_offset: tuple[float, float] = (0.0, 0.0)
    baseline_error: float = 0.0

    def apply(self, nominal: StereoRig) -> StereoRig:
        """The true rig: the nominal one with these errors."""
        def camera(cam: PinholeCamera, scale: tuple[float, float], offset: tuple[float, float]) -> PinholeCamera:
            return cam.with_error(fx_scale=scale[0], fy_scale=scale[1], cx_offset=offset[0], cy_offset=offset[1])

        return replace(
            nominal,
            left=camera(nominal.left, self.left_focal_scale, self.left_principal_offset),
            right=camera(nominal.right, self.right_focal_scale, self.right_principal_offset),
            baseline=nominal.baseline + self.baseline_error,
            left_misalignment=np.asarray(nominal.left_misalignment, dtype=float) + np.asarray(self.left_misalignment),
            right_misalignment=np.asarray(nominal.right_misalignment, dtype=float) + np.asarray(self.right_misalignment),
        )


def degrees(misalignment_deg: ArrayLike) -> tuple[float, float, float]:
    """A theta-u misalignment given in degrees, as the radians ``CalibrationError`` takes."""
    return tuple(float(a) for a in np.radians(np.asarray(misalignment_deg, dtype=float).reshape(3)))


#: the representative calibration error of our study (the paper gives none: "roughly
#: calibrated ... the cameras are not perfectly aligned"): each camera misaligned by about a
#: degree about each axis (the right camera pitched 1 deg relative to the left, so v_l != v_r),
#: focal lengths off by 3 %, baseline off by 3 mm.
REPRESENTATIVE_ERROR = CalibrationError(
    left_misalignment=degrees([0.5, -0.5, 1.0]),
    right_misalignment=degrees([-0.5, 0.5, -0.5]),
    left_focal_scale=(1.03, 0.97),
    right_focal_scale=(0.97, 1.03),
    baseline_error=0.003,
)


# --------------------------------------------------------------------------- 3D point from disparity


def _normalised(s: ArrayLike, rig: StereoRig) -> Array:
    """(x_l, y_l, x_r, y_r) = centred pixels divided by the focal lengths."""
    return rig.centred(s) / (rig.left.fx, rig.left.fy, rig.right.fx, rig.right.fy)


def point_from_disparity(s: ArrayLike, rig: StereoRig) -> Array:
    """The paper's eq. (6): the point in frame e from the raw measurement s (pixels).

    With centred pixels and identical focal lengths (the paper's case)

        X = b (u_l + u_r) / (2 (u_l - u_r)),  Y = b v_r Fu / ((u_l - u_r) Fv),  Z = b Fu / (u_l - u_r)

    in the rig frame, then ``P_e = eMrig P_rig`` (identity in the paper). Written in normalised
    coordinates ``x = u / Fu`` (``Z = b / (x_l - x_r)``), which is eq. (6) when the two cameras
    have the same focal lengths and stays exact when they do not. Y uses the right image only,
    as eq. (6) does.

    >>> point_from_disparity([200.0, 120.0, 120.0, 120.0], paper_rig())
    array([0.    , 0.    , 0.4425])
    """
    xl, _, xr, yr = _normalised(s, rig)
    d = xl - xr
    P_rig = np.array([0.5 * rig.baseline * (xl + xr) / d, rig.baseline * yr / d, rig.baseline / d])
    eMrig = np.asarray(rig.eMrig)
    return eMrig[:3, :3] @ P_rig + eMrig[:3, 3]


def point_from_disparity_jacobian(s: ArrayLike, rig: StereoRig) -> Array:
    """The (3, 4) derivative dP_e / ds of eq. (6) with respect to (u_l, v_l, u_r, v_r).

    With ``d = u_l - u_r`` (centred pixels, equal focal lengths):
    ``dX = b (-u_r du_l + u_l du_r) / d^2``, ``dY = b Fu / Fv (dv_r / d - v_r (du_l - du_r) / d^2)``,
    ``dZ = -b Fu (du_l - du_r) / d^2``; the column of v_l is zero.

    >>> np.round(point_from_disparity_jacobian([200.0, 120.0, 120.0, 120.0], paper_rig()), 6)
    array([[ 0.000737,  0.      ,  0.000737,  0.      ],
           [ 0.      ,  0.      ,  0.      ,  0.000983],
           [-0.005531,  0.      ,  0.005531,  0.      ]])
    """
    xl, _, xr, yr = _normalised(s, rig)
    b, d = rig.baseline, xl - xr
    J = np.array([  # with respect to the normalised (x_l, y_l, x_r, y_r)
        [-b * xr / d**2, 0.0, b * xl / d**2, 0.0],
        [-b * yr / d**2, 0.0, b * yr / d**2, b / d],
        [-b / d**2, 0.0, b / d**2, 0.0],
    ]) / (rig.left.fx, rig.left.fy, rig.right.fx, rig.right.fy)
    return np.asarray(rig.eMrig)[:3, :3] @ J


def depth_from_disparity(s: ArrayLike, rig: StereoRig) -> float:
    """Z-hat = b Fu / (u_l - u_r) (eq. 6), the depth of the point in the (parallel) camera frames."""
    xl, _, xr, _ = _normalised(s, rig)
    return rig.baseline / (xl - xr)


# --------------------------------------------------------------------------- interaction matrices


def pixel_point_interaction(u: float, v: float, z: float, Fu: float, Fv: float) -> Array:
    """The paper's eq. (8): the (2, 6) interaction matrix of one centred pixel point (u, v) at depth z.

        [ -Fu/z   0     u/z   u v / Fv       -Fu - u^2/Fu   v Fu / Fv ]
        [   0   -Fv/z   v/z   Fv + v^2/Fv    -u v / Fu     -u Fv / Fu ]

    It is ``diag(Fu, Fv) L_x`` of the course, for the twist of that camera in its own frame.

    >>> pixel_point_interaction(0.0, 0.0, 0.5, 300.0, 450.0) + 0.0
    array([[-600.,    0.,    0.,    0., -300.,    0.],
           [   0., -900.,    0.,  450.,    0.,    0.]])
    """
    return np.array([
        [-Fu / z, 0.0, u / z, u * v / Fv, -Fu - u * u / Fu, v * Fu / Fv],
        [0.0, -Fv / z, v / z, Fv + v * v / Fv, -u * v / Fu, -u * Fv / Fu],
    ])


def _camera_interactions(s: ArrayLike, rig: StereoRig) -> tuple[Array, Array, float]:
    """(L_l, L_r, z-hat): eq. (8) for each camera at the measured points and the disparity depth."""
    ul, vl, ur, vr = rig.centred(s)
    z = depth_from_disparity(s, rig)
    L_l = pixel_point_interaction(ul, vl, z, rig.left.fx, rig.left.fy)
    L_r = pixel_point_interaction(ur, vr, z, rig.right.fx, rig.right.fy)
    return L_l, L_r, z


def _depth_row(s: ArrayLike, rig: StereoRig, L_ul: Array, L_ur: Array) -> Array:
    """The z row of eqs. (16)-(17): ``-b Fu / (u_l - u_r)^2 (L_ul - L_ur)``, normalised form
    ``-(z^2 / b) (L_ul / Fu_l - L_ur / Fu_r)`` (the same with equal focal lengths)."""
    z = depth_from_disparity(s, rig)
    return -(z * z / rig.baseline) * (L_ul / rig.left.fx - L_ur / rig.right.fx)


def stereo_2d_point_interaction(s: ArrayLike, rig: StereoRig) -> Array:
    """Eq. (7): ``L = [L_l lM_e; L_r rM_e]`` (4 x 6), the raw measurement against the e twist.

    L_l, L_r are eq. (8) at the measured points and z-hat of eq. (6); lM_e, rM_e are the screw
    transforms of eq. (10). Nominally of rank 3 (the epipolar constraint, course 001 "Image
    point for a stereovision system"); at measurements that violate the nominal epipolar
    constraint (v_l != v_r under misalignment) it is evaluated at two slightly different
    points and has a fourth, small singular value.
    """
    L_l, L_r, _ = _camera_interactions(s, rig)
    return np.vstack([L_l @ rig.lVe, L_r @ rig.rVe])


def simplified_stereo_2d_point_interaction(s: ArrayLike, rig: StereoRig) -> Array:
    """Eq. (11): ``L = [L_l; L_r]``, both cameras treated as if they sat at F_e (4 x 6, rank 4)."""
    L_l, L_r, _ = _camera_interactions(s, rig)
    return np.vstack([L_l, L_r])


def point_3d_interaction(P_e: ArrayLike) -> Array:
    """Eq. (12): ``L = (-I3  [P]x)``, the interaction matrix of a 3D point in frame e (3 x 6).

    >>> point_3d_interaction([0.0, 0.0, 1.0]) + 0.0
    array([[-1.,  0.,  0.,  0., -1.,  0.],
           [ 0., -1.,  0.,  1.,  0.,  0.],
           [ 0.,  0., -1.,  0.,  0.,  0.]])
    """
    return np.hstack([-np.eye(3), skew(P_e)])


def linearized_feature(s: ArrayLike, rig: StereoRig) -> Array:
    """Eq. (13): ``s = (z u_r, z v_r, z)`` with z = z-hat of eq. (6), centred pixels."""
    _, _, ur, vr = rig.centred(s)
    z = depth_from_disparity(s, rig)
    return np.array([z * ur, z * vr, z])


def linearized_interaction(s: ArrayLike, rig: StereoRig) -> Array:
    """Eq. (14): ``L = diag(Fu, Fv, 1) (-I3  [P-hat]x)`` with P-hat of eq. (6) in frame e.

    ``z u_r = Fu X_r``: the feature is the point in the right camera frame scaled by
    diag(Fu, Fv, 1), so with a rig frame rotated with respect to e the exact matrix is
    ``diag(Fu, Fv, 1) rR_e (-I3 [P]x)``; we include ``rR_e``, which is the identity in the
    paper's configuration and leaves eq. (14) as printed.
    """
    K = np.diag([rig.right.fx, rig.right.fy, 1.0])
    return K @ rig.rMe[:3, :3] @ point_3d_interaction(point_from_disparity(s, rig))


def point_depth_feature(s: ArrayLike, rig: StereoRig) -> Array:
    """Eq. (15): ``s = (u_r, v_r, z)``, centred pixels of the right image and z-hat of eq. (6)."""
    _, _, ur, vr = rig.centred(s)
    return np.array([ur, vr, depth_from_disparity(s, rig)])


def point_depth_end_effector_interaction(s: ArrayLike, rig: StereoRig) -> Array:
    """Eq. (16): ``[L_r rM_e; -b Fu / (u_l - u_r)^2 (L_ul lM_e - L_ur rM_e)]`` (3 x 6), e twist."""
    L_l, L_r, _ = _camera_interactions(s, rig)
    L_r_e = L_r @ rig.rVe
    return np.vstack([L_r_e, _depth_row(s, rig, (L_l @ rig.lVe)[0], L_r_e[0])])


def point_depth_camera_interaction(s: ArrayLike, rig: StereoRig) -> Array:
    """Eq. (17): ``[L_r; -b Fu / (u_l - u_r)^2 (L_ul - L_ur)]``, the transforms neglected."""
    L_l, L_r, _ = _camera_interactions(s, rig)
    return np.vstack([L_r, _depth_row(s, rig, L_l[0], L_r[0])])


def point_depth_direct_interaction(s: ArrayLike, rig: StereoRig, as_printed: bool = False) -> Array:
    """Eq. (18): eq. (8) for the right image stacked on the z row of eq. (12), z = z-hat.

        [ -Fu/z   0     u/z   u v / Fv       -Fu - u^2/Fu   v Fu / Fv ]
        [   0   -Fv/z   v/z   Fv + v^2/Fv    -u v / Fu     -u Fv / Fu ]
        [   0     0     -1    -z v / Fv       z u / Fu        0       ]     (u, v = u_r, v_r)

    Two readings of the printed equation. (i) Its entry (2, 4) is printed ``Fv v / Fu`` where
    eq. (8), which the text says is "directly combined", has ``Fv + v^2 / Fv``: we take it as a
    typo and use eq. (8) (``as_printed=True`` gives the printed entry). (ii) Its third row is
    printed with ``z u_i / Fu`` = X in the *right camera* frame, not X-hat of eq. (6) in F_e
    (they differ by b/2), and no screw transform appears: we follow the print, so the whole
    matrix is exact for the right camera's own twist, and the law is, like eq. (17), a law
    that neglects the camera-to-end-effector transform (its twist is applied to F_e).
    """
    _, _, ur, vr = rig.centred(s)
    z = depth_from_disparity(s, rig)
    Fu, Fv = rig.right.fx, rig.right.fy
    L = np.vstack([pixel_point_interaction(ur, vr, z, Fu, Fv), [0.0, 0.0, -1.0, -z * vr / Fv, z * ur / Fu, 0.0]])
    if as_printed:
        L[1, 3] = Fv * vr / Fu
    return L


# --------------------------------------------------------------------------- the seven laws


def _inverted_rank(singular_values: Array, rank: int | None) -> int:
    """How many singular values ``pseudo_inverse`` inverts: ``rank``, or those above 1e-12 of the largest."""
    if rank is not None:
        return rank
    S = singular_values
    return int(np.count_nonzero(S > 1e-12 * S[0])) if len(S) and S[0] > 0 else 0


def pseudo_inverse(L: Array, rank: int | None = None) -> Array:
    """Moore-Penrose pseudo-inverse of L; with ``rank``, the smaller singular values are dropped.

    ``rank=None`` keeps every singular value above 1e-12 of the largest (numpy's pinv), which
    is the plain L^+ of the paper's laws.
    """
    return pseudo_inverse_from_svd(*np.linalg.svd(L, full_matrices=False), rank)


def pseudo_inverse_from_svd(U: Array, S: Array, Vt: Array, rank: int | None = None) -> Array:
    """``pseudo_inverse`` from a thin SVD ``L = U diag(S) Vt`` already computed (the loop records S too)."""
    kept = _inverted_rank(S, rank)
    return (Vt[:kept].T / S[:kept]) @ U[:, :kept].T


@dataclass(frozen=True)
class StereoLaw:
    """One of the paper's seven laws: its feature f(s), its interaction matrix L(s), v = -lambda L^+ (f - f*).

    ``twist_frame`` says which frame L's columns really refer to: ``"e"`` (exact for the
    end-effector twist: the laws that take the frames into account, and those on the 3D point)
    or ``"camera"`` (built for the cameras' own twists and applied to F_e: the laws that
    neglect the transforms). ``equations`` are the paper's numbers.

    ``design_rank`` is the rank L has by construction, the one ``rank="design"`` inverts
    (as ``solve_least_squares(L, e, task.rank)`` does for the other tasks of vsdemo): 3 for
    eq. (7), whose two camera blocks see one point (the epipolar constraint, course 001), 4
    for eq. (11), which is generically of full row rank, 3 for the 3 x 6 laws. It matters
    for eq. (7) only: at measurements that violate the nominal epipolar constraint (a
    miscalibrated rig) eq. (7) has a fourth singular value 1/1900 to 1/4800 of the largest, and
    the plain L^+ (``rank=None``) amplifies the unreachable part of the error by its inverse.
    """

    name: str
    title: str
    equations: str
    feature: Callable[[ArrayLike, StereoRig], Array]
    interaction: Callable[[ArrayLike, StereoRig], Array]
    twist_frame: str
    design_rank: int

    def error(self, s: ArrayLike, s_star: ArrayLike, rig: StereoRig) -> Array:
        return self.feature(s, rig) - self.feature(s_star, rig)

    def inverse(self, L: Array, rank: int | str | None = "design") -> Array:
        """L^+ as ``rank`` says: ``"design"`` (the law's ``design_rank``), None (plain) or a number."""
        return pseudo_inverse(L, self.design_rank if rank == "design" else rank)

    def __call__(self, s: ArrayLike, s_star: ArrayLike, rig: StereoRig, gain: float = PAPER_GAIN,
                 rank: int | str | None = "design") -> Array:
        """The end-effector twist ``v = -gain L^+ (f(s) - f(s*))`` (6,)."""
        return -gain * self.inverse(self.interaction(s, rig), rank) @ self.error(s, s_star, rig)


def _raw_feature(s: ArrayLike, rig: StereoRig) -> Array:
    return rig.centred(s)


#: Law 1, Sec. 3.1 "Stereo 2D point": f = (u_l, v_l, u_r, v_r) (eq. 1), L = [L_l lM_e; L_r rM_e]
#: (eqs. 7-10), v = -lambda L^+ (f - f*), an end-effector twist. Exact for the e twist.
stereo_2d_point = StereoLaw(
    "stereo_2d_point", "Stereo 2D point", "(1), (7)-(10)",
    _raw_feature, stereo_2d_point_interaction, "e", 3)

#: Law 2, Sec. 3.2 "Simplified stereo 2D point": the same f, L = [L_l; L_r] (eq. 11), the screw
#: transforms neglected, the twist applied to F_e. Rank 4: no rest point when s* is unreachable.
simplified_stereo_2d_point = StereoLaw(
    "simplified_stereo_2d_point", "Simplified stereo 2D point", "(1), (11)",
    _raw_feature, simplified_stereo_2d_point_interaction, "camera", 4)

#: Law 3, Sec. 3.3 "3D point": f = P-hat of eq. (6) in F_e, L = (-I3 [P-hat]x) (eq. 12).
point_3d = StereoLaw(
    "point_3d", "3D point", "(6), (12)",
    point_from_disparity, lambda s, rig: point_3d_interaction(point_from_disparity(s, rig)), "e", 3)

#: Law 4, Sec. 3.4 "Linearized 2D point and Z": f = (z u_r, z v_r, z) (eq. 13),
#: L = diag(Fu, Fv, 1) (-I3 [P-hat]x) (eq. 14; see ``linearized_interaction`` for rR_e).
linearized_2d_point_z = StereoLaw(
    "linearized_2d_point_z", "Linearized 2D point and Z", "(13), (14)",
    linearized_feature, linearized_interaction, "e", 3)

#: Law 5, Sec. 3.5.1 "Raw 2D point and Z, end-effector frame": f = (u_r, v_r, z) (eq. 15),
#: L = [L_r rM_e; -b Fu / (u_l - u_r)^2 (L_ul lM_e - L_ur rM_e)] (eq. 16). Exact for the e twist.
point_2d_z_end_effector = StereoLaw(
    "point_2d_z_end_effector", "Raw 2D point and Z (end-effector frame)", "(15), (16)",
    point_depth_feature, point_depth_end_effector_interaction, "e", 3)

#: Law 6, Sec. 3.5.2 "Raw 2D point and Z, camera frame": f as law 5, L of eq. (17) (the
#: transforms neglected), the twist applied to F_e.
point_2d_z_camera = StereoLaw(
    "point_2d_z_camera", "Raw 2D point and Z (camera frame)", "(15), (17)",
    point_depth_feature, point_depth_camera_interaction, "camera", 3)

#: Law 7, Sec. 3.5.3 "Direct combination": f as law 5, L of eq. (18) = eq. (8) for the right
#: image on the z row of eq. (12); read as printed (camera-frame X), entry (2, 4) from eq. (8);
#: see ``point_depth_direct_interaction`` for the two readings. The twist is applied to F_e.
point_2d_z_direct = StereoLaw(
    "point_2d_z_direct", "Raw 2D point and Z (direct combination)", "(15), (18)",
    point_depth_feature, point_depth_direct_interaction, "camera", 3)

#: the seven laws in the paper's order (Figs. 4-10)
LAWS: dict[str, StereoLaw] = {law.name: law for law in (
    stereo_2d_point, simplified_stereo_2d_point, point_3d, linearized_2d_point_z,
    point_2d_z_end_effector, point_2d_z_camera, point_2d_z_direct)}


# --------------------------------------------------------------------------- the study's run and figures
#
# A stereo run is an ordinary run of the one loop (vsdemo/sim/): each law is a feature
# (vsdemo/features/stereo.py) computed on the nominal rig, the rig rides on a free-flying
# end-effector (vsdemo/robots/end_effector.py), and the circle below is the law's generic
# secondary term gain (I - L^+ L) g(t). What follows is the study's own part: its start, its
# secondary motion, and the figures it reads off a run.


def paper_start_wMe() -> Array:
    """Our start pose (the paper gives none): the point at (8, -5, 65) cm in F_e, rig turned by ~20 deg."""
    return inverse(pose([0.08, -0.05, 0.65], np.radians([6.0, -8.0, 17.0])))


def secondary_velocity(t: float, amplitude: float = PAPER_AMPLITUDE, omega: float = PAPER_OMEGA) -> Array:
    """The paper's secondary task (Sec. 4): ``Tx = A w cos(w t)``, ``Ty = -A w sin(w t)`` (m/s, frame e).

    A translation on a circle of radius A; projected on the null space of the positioning
    task it becomes a motion on the sphere centred on the point ("describing a circle
    trajectory on a sphere"). t counts from the start of the secondary phase.

    The paper says only "the gain in the control laws is fixed to 1 for the primary task
    (positioning) and 0.2 for the secondary task"; we read it as lambda = 1 on -L^+ e throughout
    and 0.2 on the projected g. With the minimum-norm L^+, the projection passes only
    Z*^2 / (1 + Z*^2) = 16 % of the translation (the rest becomes rotation about the point), so
    the orbit has a radius of about 0.2 A 0.16 = 2 cm, not A.

    >>> np.round(secondary_velocity(0.0), 4) + 0.0
    array([0.377, 0.   , 0.   , 0.   , 0.   , 0.   ])
    """
    return np.array([amplitude * omega * math.cos(omega * t), -amplitude * omega * math.sin(omega * t),
                     0.0, 0.0, 0.0, 0.0])


def mean_abs_omega_z(omega_z: Array, step_phase: Array, phase: int, last: int | None = None) -> float:
    """Mean |omega_z| (rad/s) over the steps of a phase (0 positioning, 1 secondary), or over its ``last`` steps.

    >>> mean_abs_omega_z(np.array([0.3, -0.1, 0.2]), np.array([0, 0, 1]), 0)
    0.2
    """
    w = np.abs(omega_z[step_phase == phase])
    return float(np.mean(w if last is None else w[-last:])) if len(w) else math.nan


#: the unit and meaning of each figure of ``study_figures`` (``vsdemo stereo`` prints them beside the figures)
STUDY_UNITS = {
    "omega_z_positioning": "rad/s: mean |omega_z| over the last 50 steps of the positioning",
    "omega_z_secondary": "rad/s: mean |omega_z| during the secondary task",
    "image_error_positioning": "pixels: ||s - s*|| at the end of the positioning",
    "speed_positioning": "norm of the end-effector twist (m/s and rad/s together), mean over the last 50 "
                         "positioning steps",
    "image_error_secondary": "pixels: mean ||s - s*|| during the secondary task",
}


def study_figures(velocity: Array, phase: Array, image_error: Array, last: int = 50) -> dict[str, float]:
    """The study's figures from a run's records: ``velocity`` (K, 6) the end-effector twists, ``phase``
    (K + 1,) 0 positioning / 1 secondary per measurement, ``image_error`` (K + 1, 4) s - s* (pixels).

    ``omega_z_positioning``: mean |omega_z| over the last ``last`` positioning steps (rad/s);
    ``omega_z_secondary``: over the secondary task; ``image_error_positioning``: ||s - s*|| at the last
    positioning measurement (pixels); ``speed_positioning``: mean ||v|| over the last positioning steps;
    ``image_error_secondary``: mean ||s - s*|| over the secondary task (nan without one).
    """
    step_phase = phase[: len(velocity)]
    positioning = step_phase == 0
    speeds = np.linalg.norm(velocity[positioning][-last:], axis=1)
    secondary = phase == 1
    measured_positioning = image_error[phase == 0]
    return {
        "omega_z_positioning": mean_abs_omega_z(velocity[:, 5], step_phase, 0, last),
        "omega_z_secondary": mean_abs_omega_z(velocity[:, 5], step_phase, 1),
        "image_error_positioning": float(np.linalg.norm(measured_positioning[-1])) if len(measured_positioning)
        else math.nan,
        "speed_positioning": float(np.mean(speeds)) if len(speeds) else math.nan,
        "image_error_secondary": float(np.mean(np.linalg.norm(image_error[secondary], axis=1)))
        if np.any(secondary) else math.nan,
    }


def camera_poses(result) -> tuple[Array, Array]:  # type: ignore[no-untyped-def]
    """(lMo, rMo), (K + 1, 4, 4) each: the point's frame in the true left and right cameras along a stereo
    run (``result.cMo`` is it in the rig frame)."""
    true = rig_setup(result.scenario).true_rig
    eMo = np.asarray(true.eMrig) @ result.cMo
    return true.lMe @ eMo, true.rMe @ eMo


def phase(result) -> Array:  # type: ignore[no-untyped-def]
    """(K + 1,) 0 positioning, 1 the secondary task, per measurement."""
    active = result.series.get("secondary_active")
    return np.zeros(len(result.t), dtype=int) if active is None else active.astype(int)


def figures(result) -> dict[str, float]:  # type: ignore[no-untyped-def]
    """``study_figures`` of a stereo run."""
    return study_figures(result.command, phase(result), result.error)


def json_section(result, trajectory: bool) -> dict:  # type: ignore[no-untyped-def,type-arg]
    """The ``stereo`` section of a stereo run's JSON: the law, the study's figures, both true cameras at the
    end and, per measurement, the phase, z-hat and the law's own error (per step: omega_z)."""
    scenario = result.scenario
    law = LAWS[scenario.control.law]
    lMo, rMo = camera_poses(result)
    section = {
        "law": law.name, "law_title": law.title, "equations": law.equations, "twist_frame": law.twist_frame,
        "inverse": scenario.control.inverse, "design_rank": law.design_rank,
        "secondary": rig_setup(scenario).secondary.kind, **figures(result),
        "final_left_cMo": lMo[-1].tolist(), "final_right_cMo": rMo[-1].tolist(),
    }
    if trajectory:
        section["trajectory"] = {"phase": phase(result).tolist(), "z_hat": result.series["z_hat"].tolist(),
                                 "law_error": result.series["law_error"].tolist(),
                                 "omega_z": result.command[:, 5].tolist()}
    return {"stereo": section}
