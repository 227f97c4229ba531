"""Helical image-path planning (Fioravanti, Allotta & Rindi, seed 003): a planned reference s*(t).

Off line, from the initial view I_i and the goal view I_f of a planar target
(and an auxiliary view I_a to pick the right decomposition):

1. the Euclidean homography H_fi and its decomposition (``vision/homography.py``,
   paper section 2.2), giving the goal camera in the initial one, R_if and the
   scaled translation ts_if = t_if / d_i, and the plane normal n_i;
2. the time law s(t) (eqs. 24-25): the quintic with s(0) = 0, s(t_f) = 1 and
   zero speed and acceleration at both ends, s = 10 tau^3 - 15 tau^4 + 6 tau^5;
3. the planned camera rotation R_d(s) by Rodrigues about the axis u of R_if,
   angle theta_if s (eq. 28), and the scaled translation ts_d(s) on a helix
   about u (eqs. 29-31): in a frame E with z along u, (r cos(theta s),
   r sin(theta s), p theta s / 2 pi), pitch p = 2 pi (ts_if . u) / theta,
   radius r = |ts_ou| / (2 sin(theta / 2)), E placed so that the helix leaves
   ts_d(0) = 0 and ends at ts_d(1) = ts_if;
4. the reference homography H_d(s) = R_d(s)^T (I - ts_d(s) n_i^T) (eqs. 21-23,
   26-27) and the reference features x_d(s) ~ H_d(s) m_i (eq. 22), with their
   rate dx_d/dt = dx_d/ds ds/dt.

The paper's two optional modifications (its Fig. 4): ``"mirror"`` plans on
the helix symmetric to the first one about the plane through its chord whose
normal is the helix's bulge i_W (the paper's "coordinate plane of W with unit
normal i_W": we read i_W as the direction, orthogonal to the chord, in which
the helix bulges), used when the bulge turns towards the target plane
(i_W . n_i > 0); ``"reverse"`` turns the other way round, u_mod = -u,
theta_mod = 2 pi - theta_if. The plan is checked off line: every planned
image point must stay in the image (``plan_in_view``); ``"auto"`` takes the
first of none, mirror, reverse, both that does.

The control law (eq. 18) w = J^+ (k e + dx_d/dt), with e = x_d - x, is the
proportional law with the reference's rate fed forward: in vsdemo's sign
(e = s - s*), q = -lambda (L-hat J)^+ e + (L-hat J)^+ ds*/dt.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..features.base import Array
from ..geometry import rotation_from_thetau, skew, thetau_from_rotation
from ..vision.homography import reference_homography
from .reference import ReferenceBase

MODIFICATIONS = ("none", "mirror", "reverse", "mirror+reverse", "auto")
_IDENTITY = np.eye(3)


def quintic(tau: float) -> tuple[float, float]:
    """s(tau) and ds/dtau of the quintic time law (eqs. 24-25), tau = t / t_f clipped to [0, 1].

    >>> quintic(0.5), quintic(1.0), quintic(0.0)
    ((0.5, 1.875), (1.0, 0.0), (0.0, 0.0))
    """
    if tau <= 0.0:
        return 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0
    return (10.0 * tau ** 3 - 15.0 * tau ** 4 + 6.0 * tau ** 5,
            30.0 * tau ** 2 - 60.0 * tau ** 3 + 30.0 * tau ** 4)


@dataclass(frozen=True, eq=False)
class HelixPlan:
    """The planned camera motion of the initial frame i to the goal f, scaled by the plane distance d_i."""

    R_if: Array
    ts_if: Array
    normal_i: Array
    mirror: bool = False
    reverse: bool = False
    axis: Array = field(init=False)
    angle: float = field(init=False)
    pitch: float = field(init=False)
    radius: float = field(init=False)
    #: the helix frame E in frame i: its origin (on the axis) and its rotation (columns x_E, y_E, z_E = u)
    origin: Array = field(init=False)
    frame: Array = field(init=False)
    #: the bulge direction i_W (unit, orthogonal to the chord), None for a straight path
    bulge: Array | None = field(init=False)

    def __post_init__(self) -> None:
        thetau = thetau_from_rotation(self.R_if)
        theta = float(np.linalg.norm(thetau))
        u = thetau / theta if theta > 1e-12 else np.array([0.0, 0.0, 1.0])
        if self.reverse and theta > 1e-12:
            u, theta = -u, 2.0 * math.pi - theta
        ts = np.asarray(self.ts_if, dtype=float)
        along = float(ts @ u)
        ortho = ts - along * u
        chord = float(np.linalg.norm(ortho))
        if theta > 1e-12 and chord > 1e-12:
            radius = chord / (2.0 * math.sin(theta / 2.0))                         # eq. 31
            pitch = 2.0 * math.pi * along / theta
            a = ortho / chord
            x_E = rotation_from_thetau(u * -(math.pi / 2.0 + theta / 2.0)) @ a      # so that the end is ts_if
            frame = np.column_stack([x_E, np.cross(u, x_E), u])
            origin = -radius * x_E
        else:  # a straight segment (no rotation, or a translation along the axis): r = 0
            radius, pitch, frame, origin = 0.0, 0.0, np.eye(3), np.zeros(3)
        for name, value in (("axis", u), ("angle", theta), ("pitch", pitch), ("radius", radius),
                            ("origin", origin), ("frame", frame)):
            object.__setattr__(self, name, value)
        bulge = None
        if radius > 0.0:
            middle = self._helix(0.5)
            away = middle - (middle @ ts) / (ts @ ts) * ts if ts @ ts > 0 else middle
            bulge = away / np.linalg.norm(away) if np.linalg.norm(away) > 1e-12 else None
        object.__setattr__(self, "bulge", bulge)
        U = skew(u)
        object.__setattr__(self, "_U", U)
        object.__setattr__(self, "_U2", U @ U)
        object.__setattr__(self, "_theta_U", theta * U)  # dR_d/ds = theta [u] R_d

    def _helix(self, s: float) -> Array:
        """The scaled helix (eq. 29) in frame i, before the mirror."""
        if self.radius == 0.0:
            return s * np.asarray(self.ts_if, dtype=float)
        phi = self.angle * s
        local = np.array([self.radius * math.cos(phi), self.radius * math.sin(phi),
                          self.pitch * phi / (2.0 * math.pi)])
        return self.origin + self.frame @ local

    def translation(self, s: float) -> Array:
        """ts_d(s): the planned camera origin in frame i, scaled by d_i."""
        p = self._helix(s)
        if self.mirror and self.bulge is not None:
            p = p - 2.0 * (p @ self.bulge) * self.bulge
        return p

    def translation_rate(self, s: float) -> Array:
        """d ts_d / ds."""
        if self.radius == 0.0:
            d = np.asarray(self.ts_if, dtype=float).copy()
        else:
            phi, k = self.angle * s, self.angle  # d phi / ds
            d = self.frame @ np.array([k * (-self.radius * math.sin(phi)), k * (self.radius * math.cos(phi)),
                                       k * (self.pitch / (2.0 * math.pi))])
        if self.mirror and self.bulge is not None:
            d = d - 2.0 * (d @ self.bulge) * self.bulge
        return d

    def rotation(self, s: float) -> Array:
        """R_d(s) = I + [u] sin(theta s) + [u]^2 (1 - cos(theta s)) (eq. 28)."""
        phi = self.angle * s
        return _IDENTITY + self._U * math.sin(phi) + self._U2 * (1.0 - math.cos(phi))

    def homography(self, s: float) -> Array:
        """H_d(s) = R_d(s)^T (I - ts_d(s) n_i^T) (eq. 26)."""
        return reference_homography(self.rotation(s), self.translation(s), self.normal_i)

    def features(self, s: float, m_i: Array) -> Array:
        """x_d(s): the initial normalised points (N, 2) mapped by H_d(s) (eq. 22), flattened."""
        mapped = np.column_stack([m_i, np.ones(len(m_i))]) @ self.homography(s).T
        return (mapped[:, :2] / mapped[:, 2:3]).reshape(-1)

    def features_and_rate(self, s: float, m_h: Array, m_n: Array) -> tuple[Array, Array]:
        """x_d(s) and dx_d/ds for the homogeneous initial points m_h (N, 3), given m_n = m_h n_i (N, 1).

        The points mapped by H_d = R_d^T A, A = I - ts n^T, are the rows m^T A^T R_d = p^T R_d with
        p = m - (n . m) ts; from dH_d/ds = dR_d^T/ds A - R_d^T (dts/ds) n^T and dR_d/ds = theta [u] R_d,
        their rates are m^T dH_d^T/ds = theta p^T [u] R_d - (n . m) (dts/ds)^T R_d (products of N x 3
        rows with 3 x 3 matrices: fewer small products than forming H_d and dH_d/ds).
        """
        R = self.rotation(s)
        p = m_h - m_n * self.translation(s)
        mapped = p @ R
        dmapped = p @ (self._theta_U @ R) - m_n * (self.translation_rate(s) @ R)
        w = mapped[:, 2:3]
        x = mapped[:, :2] / w
        return x.reshape(-1), ((dmapped[:, :2] - x * dmapped[:, 2:3]) / w).reshape(-1)

    @property
    def bulges_towards_the_plane(self) -> bool:
        """The paper's test for the first modification: i_W . n_i > 0."""
        return self.bulge is not None and float(self.bulge @ self.normal_i) > 0.0


class HelixReference(ReferenceBase):
    """s*(t) = x_d(s(t)) and ds*/dt on the plan, for ``duration`` s (``Reference`` protocol)."""

    def __init__(self, plan: HelixPlan, m_i: Array, duration: float, modification: str = "none",
                 in_view: bool = True):
        self.plan, self.m_i, self.duration = plan, np.asarray(m_i, dtype=float), duration
        #: the modification the plan uses, and whether its image path stays in view (``choose_plan``)
        self.modification, self.in_view = modification, in_view
        self._m_h = np.column_stack([self.m_i, np.ones(len(self.m_i))])
        self._m_n = (self._m_h @ np.asarray(plan.normal_i, dtype=float))[:, None]  # n_i . m, per point
        self.goal = plan.features(1.0, self.m_i)
        self._zero = np.zeros_like(self.goal)

    def settled(self, t: float) -> bool:
        """Has the reference arrived (t >= t_f)? Before, a run cannot count as converged (at t = 0 the
        quintic's rate is zero too)."""
        return t >= self.duration

    def at(self, t: float) -> tuple[Array, Array]:
        tau = t / self.duration
        if tau >= 1.0:
            return self.goal, self._zero
        s, ds_dtau = quintic(tau)
        x_d, slope = self.plan.features_and_rate(s, self._m_h, self._m_n)
        return x_d, slope * (ds_dtau / self.duration)


def plan_in_view(plan: HelixPlan, m_i: Array, low: Array, high: Array, samples: int = 101) -> bool:
    """Does every planned image point stay inside the image (normalised bounds low, high) for s in [0, 1]?"""
    for s in np.linspace(0.0, 1.0, samples):
        x = plan.features(float(s), m_i).reshape(-1, 2)
        if not ((x >= low) & (x <= high)).all():
            return False
    return True


def choose_plan(R_if: Array, ts_if: Array, normal_i: Array, modification: str, m_i: Array, low: Array,
                high: Array) -> tuple[HelixPlan, str, bool]:
    """The plan a ``planning.modification`` names, the modification used and whether it stays in view;
    ``"auto"`` tries none, mirror, reverse, mirror+reverse in that order and keeps the first in view."""
    options = ("none", "mirror", "reverse", "mirror+reverse") if modification == "auto" else (modification,)
    plan = None
    for option in options:
        plan = HelixPlan(R_if, ts_if, normal_i, mirror="mirror" in option, reverse="reverse" in option)
        if plan_in_view(plan, m_i, low, high):
            return plan, option, True
    assert plan is not None
    return plan, options[-1], False
