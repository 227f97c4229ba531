"""The control law v = -lambda L-hat^+ (s - s*) and its variants (course 001, "Control law").

With ``e = s - s*`` and an estimate ``L-hat`` of the interaction matrix, the
closed loop is ``de/dt = -lambda L L-hat^+ e``: it behaves perfectly when
``L L-hat^+ = I``, and ||e|| decreases while ``L L-hat^+ > 0``. What the laws
below change is the estimate (course 001, "Choice of L-hat"):

- ``current``: L-hat = L(s, Z-hat), recomputed at each iteration;
- ``desired``: L-hat = L(s*, Z*), constant;
- ``mean``: L-hat = (L(s, Z-hat) + L(s*, Z*)) / 2;
- ``learned``: L-hat (or L-hat^+) learned off-line from test motions around
  the goal, constant (``estimation.py``);
- ``broyden``: L-hat updated on-line by Broyden's rule, from L(s*) or the
  learned matrix;

and, for image points, which depths Z-hat go into it: the true ones, the
desired ones Z*, or one constant guess.

Options from ViSP's vpServo: an adaptive gain, the continuous sequencing term
``+ lambda e1(0) exp(-mu t)`` that starts the motion from v = 0, and a uniform
velocity saturation.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np
from scipy.linalg.lapack import get_lapack_funcs

from ..features.base import Array, Task
from .estimation import broyden_update
from .gains import ConstantGain

INTERACTIONS = ("current", "desired", "mean", "learned", "broyden")
DEPTHS = ("true", "desired", "constant")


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
    m, n = L.shape
    full = min(m, n)
    if rank is not None and rank < full:
        if not np.isfinite(L).all():
            return np.zeros(n), math.inf
        U, S, Vt, info = _gesvd(L, full_matrices=0)
        if info != 0 or S[rank - 1] <= RCOND * S[0]:
            return np.zeros(n), math.inf
        return Vt[:rank].T @ ((U[:, :rank].T @ e) / S[:rank]), float(S[0] / S[rank - 1])
    lwork = _workspace.get((m, n))
    if lwork is None:
        lwork = _workspace[(m, n)] = int(_gelss_lwork(m, n, 1)[0].real)
    if m < n:  # gelss wants room for the n-vector solution in b
        e = np.concatenate([e, np.zeros(n - m)])
    _, x, S, rank_found, _, info = _gelss(L, e, cond=RCOND, lwork=lwork)
    if info != 0 or not math.isfinite(S[0]) or S[0] == 0.0:
        return np.zeros(n), math.inf
    cond = math.inf if rank_found < full else float(S[0] / S[full - 1])
    return x[:n], cond


def saturate(v: Array, max_linear_speed: float | None, max_angular_speed: float | None) -> Array:
    """Scale the whole twist uniformly so that ||v|| <= max_linear and ||w|| <= max_angular.

    Uniform scaling keeps the direction of the motion, so the decoupling the law
    was designed for survives saturation.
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


class ServoLaw:
    """v = -lambda(x) L-hat^+ e (+ continuous sequencing), for one run.

    It is built once per run with the desired features and their parameters,
    then asked for an interaction estimate and a velocity at each iteration.
    It keeps one piece of state: e1(0) for the continuous sequencing term.
    """

    def __init__(self, task: Task, s_star: Array, params_star: list[Array], *,
                 interaction: str = "current", depth: str = "true", depth_value: float = 1.0,
                 gain: Callable[[float], float], continuous: bool = False, mu: float = 4.0,
                 max_linear_speed: float | None = None, max_angular_speed: float | None = None,
                 learned: tuple[Array, Array] | None = None, learned_matrix: str = "pseudo_inverse",
                 broyden_alpha: float = 0.1, broyden_start: str = "desired", dt: float = 0.04):
        if interaction not in INTERACTIONS:
            raise ValueError(f"interaction must be one of {INTERACTIONS}, not {interaction!r}")
        if depth not in DEPTHS:
            raise ValueError(f"depth must be one of {DEPTHS}, not {depth!r}")
        self.task = task
        self.s_star = s_star
        self.interaction = interaction
        self.depth = depth
        self.depth_value = depth_value
        self.gain = gain
        self.gain_varies = not isinstance(gain, ConstantGain)
        self.continuous = continuous
        self.mu = mu
        self.max_linear_speed = max_linear_speed
        self.max_angular_speed = max_angular_speed
        self.saturates = max_linear_speed is not None or max_angular_speed is not None
        self.params_star = params_star
        self._L_star = task.interaction(s_star, self._depths(params_star, params_star))
        self._e1_at_start: Array | None = None
        # estimated matrices
        self.dt = dt
        self.broyden_alpha = broyden_alpha
        self._fixed_pinv: Array | None = None
        self._fixed_cond = math.nan
        self._estimate: Array | None = None
        self._last_s: Array | None = None
        self._last_v: Array | None = None
        if interaction in ("learned", "broyden") and (interaction == "learned" or broyden_start == "learned"):
            if learned is None:
                raise ValueError("a learned interaction matrix needs the learned (L, L^+) pair")
            L_learned, pinv_learned = learned
            if interaction == "learned":
                if learned_matrix == "pseudo_inverse":
                    self._fixed_pinv = pinv_learned
                    self._fixed_cond = float(np.linalg.cond(pinv_learned))
                    self._estimate = np.linalg.pinv(pinv_learned)
                else:
                    self._estimate = L_learned
            else:
                self._estimate = L_learned.copy()
        elif interaction == "broyden":
            self._estimate = self._L_star.copy()

    def _depths(self, params: list[Array], params_star: list[Array]) -> list[Array]:
        """The parameters L-hat uses: true ones, or depths replaced as ``depth`` says."""
        if self.depth == "true":
            return params
        out = []
        for feature, p, p_star in zip(self.task.features, params, params_star):
            if not feature.params_are_depths:
                out.append(p)
            elif self.depth == "desired":
                out.append(p_star)
            elif hasattr(feature, "params_for_depth"):
                out.append(feature.params_for_depth(p, self.depth_value))
            else:
                out.append(np.full_like(p, self.depth_value))
        return out

    @property
    def L_star(self) -> Array:
        """L-hat at the desired features (what ``interaction = "desired"`` uses throughout)."""
        return self._L_star

    def estimate(self, s: Array, params: list[Array]) -> Array:
        """L-hat at the current measurement, as ``interaction`` and ``depth`` say."""
        if self.interaction == "desired":
            return self._L_star
        if self.interaction == "learned":
            return self._estimate
        if self.interaction == "broyden":
            if self._last_s is not None and self._last_v is not None:
                ds = self.task.error(s, self._last_s)
                self._estimate = broyden_update(self._estimate, ds, self._last_v * self.dt, self.broyden_alpha)
            self._last_s = s
            return self._estimate
        L = self.task.interaction(s, self._depths(params, self.params_star))
        if self.interaction == "mean":
            return 0.5 * (L + self._L_star)
        return L

    def velocity(self, L_hat: Array, e: Array, t: float) -> tuple[Array, float]:
        """(v, cond(L-hat)) for the error e at time t."""
        if self._fixed_pinv is not None:  # a learned pseudo-inverse is used as it is
            direction, cond = self._fixed_pinv @ e, self._fixed_cond
        else:
            direction, cond = solve_least_squares(L_hat, e, self.task.rank)  # L-hat^+ e
        if self.gain_varies:
            lam = self.gain(float(np.max(np.abs(direction))))
        else:
            lam = self.gain.value
        v = -lam * direction
        if self.continuous:
            if self._e1_at_start is None:
                self._e1_at_start = direction
            v = v + lam * math.exp(-self.mu * t) * self._e1_at_start
        if self.saturates:
            v = saturate(v, self.max_linear_speed, self.max_angular_speed)
        self._last_v = v
        return v, cond
