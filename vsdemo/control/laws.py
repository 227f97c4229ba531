"""The law: the platform's command from the task error, ``q_dot = -lambda (L-hat J)^+ e`` (course 001, "Control law").

With ``e = s - s*``, an estimate ``L-hat`` of the interaction matrix and the
platform's Jacobian ``J`` (``cVe eJe``: command -> camera twist, the identity
for a free-flying camera), the closed loop is ``de/dt = -lambda L J (L-hat J)^+ e``:
it behaves perfectly when ``L J (L-hat J)^+ = I``, and ||e|| decreases while
that product is positive definite. This is ViSP's ``vpServo`` with
``L cVe eJe``.

A law is composed of small pieces, each optional:

- the gain lambda (``gains.py``: constant or adaptive);
- the L-hat strategy (``interaction.py``), which the loop asks for L-hat and
  tells of each motion;
- ``ContinuousSequencing``: ``+ lambda e1(0) exp(-mu t)``, which starts the
  motion from zero (ViSP's ``vpServo::computeControlLaw(t)``);
- ``Saturation``: the command scaled uniformly under a linear and an angular
  speed;
- ``SecondaryTask``: ``+ gain (I - W^+ W) g(t)``, a motion g projected on the
  null space of the main task W = L-hat J (the redundancy framework,
  ``vpServo::secondaryTask``);
- a tracking term ``- W^+ (de/dt)^``: the estimate of a moving target's part
  of the error rate (``tracking.py``: PI, feed-forward, Kalman).

``ProportionalLaw`` composes them; PI and feed-forward laws will be other
classes with the same ``command`` call, as the torque-level law of the notes
is (``torque.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.linalg.lapack import get_lapack_funcs

from ..features.base import Array
from .gains import ConstantGain
from .interaction import DEPTHS, INTERACTIONS, InteractionEstimate

__all__ = ["DEPTHS", "INTERACTIONS", "ContinuousSequencing", "Command", "ProportionalLaw", "Saturation",
           "SecondaryTask", "joint_limit_gradient", "least_squares_and_spectrum", "saturate", "solve_least_squares",
           "truncated_pseudo_inverse"]

_gelss, _gelss_lwork, _gesvd = get_lapack_funcs(("gelss", "gelss_lwork", "gesvd"), (np.zeros((2, 2)),))
_workspace: dict[tuple[int, int], int] = {}
#: singular values below this fraction of the largest count as zero (numpy's pinv uses 1e-15)
RCOND = 1e-12


def solve_least_squares(L: Array, e: Array, rank: int | None = None) -> tuple[Array, float]:
    """``L^+ e`` (minimum-norm least squares) and the condition number of L, from one SVD.

    ``rank`` is the rank the task has by design (fewer than 6 when the
    features leave degrees of freedom free: a sphere's image fixes 3, a
    cylinder's 4); the condition number is then sigma_1 / sigma_rank and the
    smaller singular values are treated as zero. Otherwise singular values
    below ``RCOND`` times the largest count as zero, as in numpy's ``pinv``,
    and make the condition number infinite, as do non-finite numbers in L.
    LAPACK's SVD least-squares solver (gelss) is called directly: for the small
    matrices of visual servoing, the wrappers of ``np.linalg.pinv`` cost more
    than the arithmetic.

    >>> v, cond = solve_least_squares(np.diag([2.0, 1.0]), np.array([2.0, 3.0]))
    >>> v, cond
    (array([1., 3.]), 2.0)
    """
    x, cond, _ = least_squares_and_spectrum(L, e, rank)
    return x, cond


def least_squares_and_spectrum(L: Array, e: Array, rank: int | None = None) -> tuple[Array, float, Array]:
    """``solve_least_squares`` and the singular values of L (which its SVD gives for free)."""
    m, n = L.shape
    full = min(m, n)
    if rank is not None and rank < full:
        if not np.isfinite(L).all():
            return np.zeros(n), math.inf, np.full(full, math.nan)
        U, S, Vt, info = _gesvd(L, full_matrices=0)
        if info != 0 or S[rank - 1] <= RCOND * S[0]:
            return np.zeros(n), math.inf, S
        return Vt[:rank].T @ ((U[:, :rank].T @ e) / S[:rank]), float(S[0] / S[rank - 1]), S
    lwork = _workspace.get((m, n))
    if lwork is None:
        lwork = _workspace[(m, n)] = int(_gelss_lwork(m, n, 1)[0].real)
    if m < n:  # gelss wants room for the n-vector solution in b
        e = np.concatenate([e, np.zeros(n - m)])
    _, x, S, rank_found, _, info = _gelss(L, e, RCOND, lwork)  # cond, lwork: f2py's keywords cost 0.5 us
    largest = float(S[0])
    if info != 0 or not math.isfinite(largest) or largest == 0.0:
        return np.zeros(n), math.inf, S
    return x[:n], math.inf if rank_found < full else largest / float(S[full - 1]), S


def truncated_pseudo_inverse(L: Array, rank: int | None = None) -> tuple[Array, float, Array]:
    """(L^+, its condition number, the singular values of L): with ``rank``, the singular values past it
    are dropped; without, those below ``RCOND`` of the largest (numpy's pinv). The condition number is
    sigma_1 over the smallest kept one.

    >>> P, cond, S = truncated_pseudo_inverse(np.array([[2.0, 0.0], [0.0, 1e-14]]))
    >>> P, cond
    (array([[0.5, 0. ],
           [0. , 0. ]]), 1.0)
    """
    if not np.isfinite(L).all():
        return np.zeros(L.shape[::-1]), math.nan, np.full(min(L.shape), math.nan)
    U, S, Vt = np.linalg.svd(L, full_matrices=False)
    kept = rank if rank is not None else int(np.count_nonzero(S > RCOND * S[0])) if S[0] > 0 else 0
    if kept == 0:
        return np.zeros(L.shape[::-1]), math.inf, S
    return (Vt[:kept].T / S[:kept]) @ U[:, :kept].T, float(S[0] / S[kept - 1]), S


def saturate(v: Array, max_linear_speed: float | None, max_angular_speed: float | None) -> Array:
    """Scale the whole twist uniformly so that ||v|| <= max_linear and ||w|| <= max_angular.

    Uniform scaling keeps the direction of the motion, so the decoupling the law
    was designed for survives saturation.

    >>> saturate(np.array([3.0, 4.0, 0.0, 0.0, 0.0, 1.0]), 1.0, None)
    array([0.6, 0.8, 0. , 0. , 0. , 0.2])
    """
    scale = 1.0
    if max_linear_speed is not None:
        n = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
        if n > max_linear_speed:
            scale = max_linear_speed / n
    if max_angular_speed is not None:
        n = math.sqrt(v[3] * v[3] + v[4] * v[4] + v[5] * v[5])
        if n * scale > max_angular_speed:
            scale = max_angular_speed / n
    return v * scale if scale < 1.0 else v


@dataclass(frozen=True)
class Saturation:
    """The command of a twist-driven platform scaled uniformly under ``max_linear`` (m/s) and
    ``max_angular`` (rad/s); None leaves that part free."""

    max_linear: float | None = None
    max_angular: float | None = None

    def __call__(self, command: Array) -> Array:
        return saturate(command, self.max_linear, self.max_angular)


class ContinuousSequencing:
    """ViSP's continuous sequencing: ``+ lambda e1(0) exp(-mu t)`` with e1(0) = (L-hat J)^+ e at the first
    command, so that the motion starts from zero instead of jumping (the one piece of a law with state)."""

    def __init__(self, mu: float):
        self.mu = mu
        self.start_direction: Array | None = None

    def __call__(self, direction: Array, gain: float, t: float) -> Array:
        if self.start_direction is None:
            self.start_direction = direction
        return gain * math.exp(-self.mu * t) * self.start_direction


@dataclass(frozen=True)
class SecondaryTask:
    """``gain (I - W^+ W) g``: a motion ``g(t, state)`` (a command: a camera twist, an end-effector twist or
    joint velocities) projected on the null space of the main task W = L-hat J (course 001, "Hybrid tasks":
    e = W^+ e1 + (I - W^+ W) g), from ``start_iteration`` on (t counted from there).

    ``holds_run``: a motion to follow for as long as the run lasts (the course's trajectory following, the
    stereo study's circle), during which the run never counts as converged; False for a cost that only
    shapes how the main task is reached (joint-limit avoidance): the run converges with the main task.
    """

    motion: Callable[[float, object], Array]
    gain: float
    start_iteration: int = 0
    holds_run: bool = True

    def active(self, k: int) -> bool:
        return k >= self.start_iteration

    def __call__(self, W_pinv: Array, W: Array, k: int, dt: float, state: object = None) -> Array:
        g = self.motion((k - self.start_iteration) * dt, state)
        return self.gain * (g - W_pinv @ (W @ g))


def joint_limit_gradient(lower: Array, upper: Array) -> Callable[[Array], Array]:
    """The gradient of Liegeois' joint-limit cost h(q) = 1/2 sum ((q_i - mid_i) / range_i)^2 (A. Liegeois,
    "Automatic supervisory control of the configuration and behavior of multibody mechanisms", IEEE SMC
    1977; the cost of the course's joint-limit example): g = (q - mid) / range^2. The secondary motion is
    -g, towards the middle of every range.

    >>> gradient = joint_limit_gradient(np.array([-1.0, 0.0]), np.array([1.0, 2.0]))
    >>> gradient(np.array([0.5, 1.0]))
    array([0.125, 0.   ])
    """
    middle, span = 0.5 * (lower + upper), upper - lower
    return lambda q: (q - middle) / span ** 2


@dataclass(slots=True)
class Command:
    """What a law gives at one iteration: the platform command, the condition number of the matrix it
    inverted (W = L-hat J), its singular values, and whether a secondary task acted."""

    value: Array
    condition: float
    singular_values: Array | None = None
    secondary: bool = False
    #: named figures of this iteration the run records (a tracking law's estimate of de/dt), or None
    series: dict | None = None  # type: ignore[type-arg]


class ProportionalLaw:
    """``q_dot = -lambda (L-hat J)^+ e`` (+ continuous sequencing, saturation, a secondary task).

    ``rank`` is the rank the task has by design (``Task.rank``): the law
    inverts W on that many singular values. The L-hat strategy is the law's
    ``interaction``; the loop asks it for L-hat and tells it of each motion.
    """

    def __init__(self, interaction: InteractionEstimate, gain: Callable[[float], float], *,
                 rank: int | None = None, continuous: ContinuousSequencing | None = None,
                 saturation: Saturation | None = None, secondary: SecondaryTask | None = None,
                 L_star: Array | None = None, gain_matrix: Array | None = None, tracking: object = None):
        self.interaction = interaction
        #: the estimate of the target's de/dt the law subtracts (``tracking.py``), or None
        self.tracking = tracking
        #: the diagonal of K when the gain is a matrix (``control.gain = [...]``); the scalar gain is then 1
        self.gain_matrix = None if gain_matrix is None else np.asarray(gain_matrix, dtype=float)
        #: L(s*, Z*) with the chosen depths: what L-hat "desired" uses throughout, kept for comparisons
        self.L_star = L_star
        self.gain = gain
        self.gain_varies = not isinstance(gain, ConstantGain)
        self.rank = rank
        self.continuous = continuous
        self.saturation = saturation
        self.secondary = secondary
        #: whether a moving reference's rate goes into the one solve W^+ (e - (ds*/dt) / lambda): a constant
        #: scalar gain and nothing else that uses W^+ e (whether a secondary task acts is decided per iteration)
        self._rate_in_solve = (not self.gain_varies and self.gain_matrix is None
                               and interaction.fixed_inverse is None and continuous is None)

    def command(self, e: Array, L_hat: Array, J: Array | None, t: float, k: int, dt: float,
                state: object = None, reference_rate: Array | None = None) -> Command:
        """The command for the error e at iteration k (time t): W = L-hat J, q = -lambda W^+ e + ...
        (with a diagonal gain matrix K: q = -W^+ K e; with a moving reference, + W^+ ds*/dt, the
        helix paper's eq. 18)."""
        W = L_hat if J is None else L_hat @ J
        e_raw = e
        # any() on the list of a few floats costs less than numpy's reduction (ds*/dt is zero at a plan's ends)
        moving = reference_rate is not None and any(reference_rate.tolist())
        secondary = self.secondary is not None and self.secondary.active(k)
        feed_forward_in_solve = moving and self._rate_in_solve and not secondary
        if self.gain_matrix is not None:
            e = self.gain_matrix * e
        fixed = self.interaction.fixed_inverse
        S = None
        if fixed is not None:  # a learned pseudo-inverse is used as it is
            W_pinv = fixed if J is None else np.linalg.pinv(J) @ fixed
            direction, cond = W_pinv @ e, self.interaction.fixed_condition
        elif secondary:
            W_pinv, cond, S = truncated_pseudo_inverse(W, self.rank)
            direction = W_pinv @ e
        elif feed_forward_in_solve:  # one solve: W^+ (e - (ds*/dt) / lambda), lambda constant
            direction, cond, S = least_squares_and_spectrum(W, e - reference_rate / self.gain.value, self.rank)
        else:
            direction, cond, S = least_squares_and_spectrum(W, e, self.rank)
        if not math.isfinite(cond) and not (np.isfinite(W).all() and np.isfinite(e).all()):
            cond = math.nan  # not a singular matrix: numbers that are not numbers
        lam = self.gain(float(np.max(np.abs(direction)))) if self.gain_varies else self.gain.value
        q = -lam * direction
        if self.continuous is not None:
            q = q + self.continuous(direction, lam, t)
        if self.saturation is not None:
            q = self.saturation(q)
        figures = None
        if moving and not feed_forward_in_solve:
            q = q + least_squares_and_spectrum(W, reference_rate, self.rank)[0]
        if self.tracking is not None:  # - (L-hat J)^+ (de/dt)^: the target's part of the error rate
            rate = self.tracking.estimate(e_raw, L_hat, dt)
            q = q - least_squares_and_spectrum(W, rate, self.rank)[0]
            figures = {"target_rate_estimate": rate}
        if secondary:
            q = q + self.secondary(W_pinv, W, k, dt, state)
        if self.tracking is not None:
            self.tracking.moved(q if J is None else J @ q)
        depth = self.interaction.depth_estimate
        if depth is not None:
            figures = {**(figures or {}), "depth_estimate": depth}
        return Command(q, cond, S, secondary, figures)
