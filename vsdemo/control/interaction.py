"""The choice of L-hat, the estimate of the interaction matrix a law inverts (course 001, "Choice of L-hat").

Each strategy answers two calls:

- ``estimate(s, params)``: L-hat at the current measurement; a pure read, it
  never changes the strategy;
- ``update(s, camera_twist, dt)``: told once per measurement, with the camera
  twist applied since the previous one (None at the first); only the on-line
  estimate (Broyden) learns from it.

The strategies:

- ``CurrentInteraction``: L-hat = L(s, Z-hat), recomputed at each iteration;
- ``DesiredInteraction``: L-hat = L(s*, Z*), constant;
- ``MeanInteraction``: L-hat = (L(s, Z-hat) + L(s*, Z*)) / 2;
- ``LearnedInteraction``: L-hat (or L-hat^+ directly) learned off-line from
  test motions around the goal, constant (``estimation.py``);
- ``BroydenInteraction``: L-hat updated on-line by Broyden's rule, from L(s*)
  or from the learned matrix.

``Depths`` says which depths Z-hat go into L(s, Z-hat): the true ones, the
desired ones Z*, or one constant guess; ``AdaptiveDepthInteraction`` estimates
them on line from the image motion (the helix paper's adaptive depths).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..features.base import Array, Task
from .estimation import broyden_update

INTERACTIONS = ("current", "desired", "mean", "learned", "broyden")
DEPTHS = ("true", "desired", "constant", "estimated")


@dataclass(frozen=True)
class Depths:
    """Which 3D parameters L(s, p) is evaluated with: ``"true"``, ``"desired"`` (p*) or ``"constant"``.

    Only the features whose parameters are depths (``params_are_depths``) are
    affected; a feature may say how a constant depth maps onto its parameters
    (``params_for_depth``: the moments of a plane parallel to the image).
    """

    task: Task
    params_star: list[Array]
    choice: str = "true"
    value: float = 1.0

    def __post_init__(self) -> None:
        if self.choice not in DEPTHS:
            raise ValueError(f"depth must be one of {DEPTHS}, not {self.choice!r}")

    def __call__(self, params: list[Array]) -> list[Array]:
        if self.choice in ("true", "estimated"):  # "estimated": AdaptiveDepthInteraction holds its own
            return params
        out = []
        for feature, p, p_star in zip(self.task.features, params, self.params_star):
            if not feature.params_are_depths:
                out.append(p)
            elif self.choice == "desired":
                out.append(p_star)
            elif hasattr(feature, "params_for_depth"):
                out.append(feature.params_for_depth(p, self.value))
            else:
                out.append(np.full_like(p, self.value))
        return out


class InteractionEstimate:
    """The base of every L-hat strategy: a constant or recomputed matrix, no learning."""

    name = ""
    #: True for a strategy that estimates L-hat from the motion (its error to the true L is then recorded)
    learns = False
    #: a strategy that gives L-hat^+ itself (a learned pseudo-inverse) sets it, with its condition number
    fixed_inverse: Array | None = None
    fixed_condition: float = math.nan
    #: the depths Z-hat a strategy estimates on line, which the run records (None: it estimates none)
    depth_estimate: Array | None = None

    def estimate(self, s: Array, params: list[Array]) -> Array:
        raise NotImplementedError

    def update(self, s: Array, camera_twist: Array | None, dt: float) -> None:
        """Learn from the last motion (only the on-line estimate does)."""


class CurrentInteraction(InteractionEstimate):
    """L-hat = L(s, Z-hat): the matrix at the current features, with the depths ``depths`` chooses."""

    name = "current"

    def __init__(self, task: Task, depths: Depths):
        self.task, self.depths = task, depths

    def estimate(self, s: Array, params: list[Array]) -> Array:
        return self.task.interaction(s, self.depths(params))


class DesiredInteraction(InteractionEstimate):
    """L-hat = L(s*, Z*), computed once."""

    name = "desired"

    def __init__(self, L_star: Array):
        self.L_star = L_star

    def estimate(self, s: Array, params: list[Array]) -> Array:
        return self.L_star


class MeanInteraction(CurrentInteraction):
    """L-hat = (L(s, Z-hat) + L(s*, Z*)) / 2 (Malis's choice, course 001)."""

    name = "mean"

    def __init__(self, task: Task, depths: Depths, L_star: Array):
        super().__init__(task, depths)
        self.L_star = L_star

    def estimate(self, s: Array, params: list[Array]) -> Array:
        return 0.5 * (super().estimate(s, params) + self.L_star)


class LearnedInteraction(InteractionEstimate):
    """A constant matrix learned off-line: L-hat = B A^+, or L-hat^+ = A B^+ used as it is."""

    name = "learned"
    learns = True

    def __init__(self, learned: tuple[Array, Array], matrix: str = "pseudo_inverse"):
        L_learned, pinv_learned = learned
        if matrix == "pseudo_inverse":
            self.fixed_inverse = pinv_learned
            self.fixed_condition = float(np.linalg.cond(pinv_learned))
            self.matrix = np.linalg.pinv(pinv_learned)
        else:
            self.matrix = L_learned

    def estimate(self, s: Array, params: list[Array]) -> Array:
        return self.matrix


class BroydenInteraction(InteractionEstimate):
    """L-hat corrected on-line after each motion: L <- L + alpha (ds - L dx) dx^T / (dx^T dx).

    ``update`` is told each new measurement and the camera twist that led to
    it (dx = v dt); ``estimate`` only reads the current matrix.
    """

    name = "broyden"
    learns = True

    def __init__(self, task: Task, start: Array, alpha: float):
        self.task, self.alpha = task, alpha
        self.matrix = np.array(start, dtype=float)
        self._last_s: Array | None = None

    def update(self, s: Array, camera_twist: Array | None, dt: float) -> None:
        if self._last_s is not None and camera_twist is not None:
            ds = self.task.error(s, self._last_s)
            self.matrix = broyden_update(self.matrix, ds, camera_twist * dt, self.alpha)
        self._last_s = s

    def estimate(self, s: Array, params: list[Array]) -> Array:
        return self.matrix


class AdaptiveDepthInteraction(InteractionEstimate):
    """L-hat = L(s, Z-hat) with the depths of image points estimated on line from their motion.

    The helix paper (seed 003) estimates the depths "by the adaptive law reported in [Conticelli and
    Allotta, 2001]" without printing it. This is the estimator of that family that its equations
    allow (image motion linear in 1/Z): each point moves as x_dot = (1/Z) A(x) v + B(x) w, with A the
    translation block of the point's matrix times Z and B its rotation block; knowing the camera's
    twist (v, w) over the last period and the measured x_dot = (x_k - x_(k-1)) / dt (A and B taken at
    the midpoint), the normalised least-mean-squares step

        rho <- rho + mu (A v)^T (x_dot - rho A v - B w) / (|A v|^2 + eps),    rho = 1 / Z-hat,

    moves each rho towards the value that explains the motion (mu in (0, 2): the fraction of the
    residual corrected per period). It learns only while the camera translates (A v != 0): a pure
    rotation says nothing about depth. rho is kept >= 1e-3 (depths <= 1 km).
    """

    name = "current"
    EPS = 1e-12
    RHO_MIN = 1e-3

    def __init__(self, task: Task, initial_depth: float, mu: float):
        self.task = task
        self.mu = mu
        n = len(task.labels) // 2
        self.rho = np.full(n, 1.0 / initial_depth)
        self.previous: Array | None = None

    @property
    def depth_estimate(self) -> Array:
        return 1.0 / self.rho

    def update(self, s: Array, camera_twist: Array | None, dt: float) -> None:
        previous, self.previous = self.previous, s
        if previous is None or camera_twist is None:
            return
        x, y = 0.5 * (previous[0::2] + s[0::2]), 0.5 * (previous[1::2] + s[1::2])
        x_dot = (s - previous).reshape(-1, 2) / dt
        v, w = camera_twist[:3], camera_twist[3:]
        Av = np.column_stack([-v[0] + x * v[2], -v[1] + y * v[2]])
        Bw = np.column_stack([x * y * w[0] - (1 + x * x) * w[1] + y * w[2],
                              (1 + y * y) * w[0] - x * y * w[1] - x * w[2]])
        residual = x_dot - self.rho[:, None] * Av - Bw
        step = self.mu * np.sum(Av * residual, axis=1) / (np.sum(Av * Av, axis=1) + self.EPS)
        self.rho = np.maximum(self.rho + step, self.RHO_MIN)

    def estimate(self, s: Array, params: list[Array]) -> Array:
        return self.task.interaction(s, [1.0 / self.rho])
