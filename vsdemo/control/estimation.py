"""Estimating the interaction matrix numerically (course 001, "direct numerical estimation").

- Off-line learning around the goal: N small test motions v_n from the desired
  pose, each measured as the feature change ds_n. Stacking A = [v_1 ... v_N]
  (6 x N) and B = [ds_1 ... ds_N] (k x N), L A = B gives ``L-hat = B A^+``;
  learning the pseudo-inverse directly (the course's "better method") gives
  ``L-hat^+ = A B^+``, with B^+ truncated to rank 6. Valid near s* only,
  since L is not constant.
- On-line Broyden update, at each iteration, from the last motion dx = v dt and
  the feature change it produced ds:

      L-hat <- L-hat + alpha (ds - L-hat dx) dx^T / (dx^T dx)

  which corrects L-hat along the direction just travelled. Its stability
  cannot be proven, and it depends on the starting matrix.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from ..features.base import Array
from ..geometry import exp_se3


def learn_interaction(features_at: Callable[[Array], Array], difference: Callable[[Array, Array], Array],
                      cdMo: Array, samples: int, step: float, seed: int) -> tuple[Array, Array]:
    """(L-hat = B A^+, L-hat^+ = A B^+) from ``samples`` seeded test motions of size ``step`` around the goal.

    ``features_at(cMo)`` measures s at a pose; ``difference(s, s_star)`` is the
    feature error (it wraps angles). Each test motion is a random twist with
    translation and rotation components of ``step`` (m and rad) at most, applied
    from the goal pose for one unit of time.
    """
    rng = np.random.default_rng(seed)
    s_star = features_at(cdMo)
    A = rng.uniform(-step, step, size=(6, samples))
    B = np.column_stack([difference(features_at(exp_se3(-A[:, n]) @ cdMo), s_star) for n in range(samples)])
    return B @ np.linalg.pinv(A), A @ truncated_pinv(B, rank=6)


def truncated_pinv(B: Array, rank: int) -> Array:
    """The pseudo-inverse of B keeping its ``rank`` largest singular values.

    The measured B = L A is of rank 6 only to first order: the second-order
    terms of the test motions add tiny singular values that a plain pinv would
    invert and amplify.
    """
    U, S, Vt = np.linalg.svd(B, full_matrices=False)
    r = min(rank, int(np.sum(S > 1e-12 * S[0])))
    return (Vt[:r].T / S[:r]) @ U[:, :r].T


def broyden_update(L: Array, ds: Array, dx: Array, alpha: float) -> Array:
    """One Broyden step: L + alpha (ds - L dx) dx^T / (dx^T dx); unchanged when the camera did not move.

    >>> L = broyden_update(np.zeros((1, 2)), np.array([2.0]), np.array([1.0, 0.0]), 1.0)
    >>> L
    array([[2., 0.]])
    """
    norm2 = float(dx @ dx)
    if norm2 < 1e-24:
        return L
    return L + (alpha / norm2) * np.outer(ds - L @ dx, dx)


def relative_error(estimate: Array, truth: Array) -> float:
    """||estimate - truth||_F / ||truth||_F: how far an estimated matrix is from the true one."""
    return float(np.linalg.norm(estimate - truth) / np.linalg.norm(truth))
