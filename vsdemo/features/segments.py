"""Image segments between two target points (course 001, "case of a segment").

s = (xm, ym, l, alpha) per segment: middle point, length, and orientation
alpha = atan2(y1 - y2, x1 - x2), or the better-decoupled normalised set
(xm / l, ym / l, 1 / l, alpha) the course proposes as an exercise. The
interaction matrix is the chain rule on the two end points:

    L_s = (d s / d(x1, y1, x2, y2)) [L_x1; L_y1; L_x2; L_y2]

so it needs the two end depths Z1, Z2; for a segment parallel to the image
(Z1 = Z2) it takes the course's "nice triangular form".
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .base import Array, Observation, units_by_name
from .points import point_interaction, wrap_angle


@dataclass(frozen=True, eq=False)
class Segments:
    """The segments joining the target points ``edges[k] = (i, j)`` (point 1 = i, point 2 = j)."""

    edges: tuple[tuple[int, int], ...]
    normalized: bool = False
    labels: tuple[str, ...] = field(init=False)
    uses_image = True
    params_are_depths = True

    @property
    def units(self) -> tuple[str, ...]:
        """The orientation alpha in radians, the rest normalised."""
        return units_by_name(self.labels, {"alpha": "rad"})

    def __post_init__(self) -> None:
        names = ("xm/l", "ym/l", "1/l", "alpha") if self.normalized else ("xm", "ym", "l", "alpha")
        labels = tuple(f"{name}{k + 1}" for k in range(len(self.edges)) for name in names)
        object.__setattr__(self, "labels", labels)

    @property
    def _ends(self) -> tuple[Array, Array]:
        """Index arrays of the first and second end points (built once)."""
        ends = self.__dict__.get("_end_indices")
        if ends is None:
            e = np.array(self.edges)
            ends = self.__dict__["_end_indices"] = (e[:, 0], e[:, 1])
        return ends

    def value(self, obs: Observation) -> Array:
        i, j = self._ends
        return self._from_ends(obs.xy[i], obs.xy[j])

    def _from_ends(self, p1: Array, p2: Array) -> Array:
        middle = 0.5 * (p1 + p2)
        delta = p1 - p2
        length = np.hypot(delta[:, 0], delta[:, 1])
        alpha = np.arctan2(delta[:, 1], delta[:, 0])
        if self.normalized:
            return np.column_stack([middle / length[:, None], 1.0 / length, alpha]).reshape(-1)
        return np.column_stack([middle, length, alpha]).reshape(-1)

    def params(self, obs: Observation) -> Array:
        """The end points as measured and their depths: (x1, y1, x2, y2, Z1, Z2) per segment."""
        i, j = self._ends
        return np.concatenate([obs.xy[i], obs.xy[j], obs.points_c[i, 2:], obs.points_c[j, 2:]], axis=1).reshape(-1)

    def params_for_depth(self, params: Array, depth: float) -> Array:
        p = params.reshape(-1, 6).copy()
        p[:, 4:] = depth
        return p.reshape(-1)

    def interaction(self, s: Array, params: Array) -> Array:
        p = params.reshape(-1, 6)
        n = p.shape[0]
        # both end points of every segment in one call: the rows (x, y) of each end, (n, 2, 2, 6)
        ends = point_interaction(p[:, :4].reshape(-1, 2), p[:, 4:].reshape(-1)).reshape(n, 2, 2, 6)
        L1, L2 = ends[:, 0], ends[:, 1]
        delta = p[:, 0:2] - p[:, 2:4]
        l2 = (delta * delta).sum(axis=1)[:, None]
        inv_length = 1.0 / np.sqrt(l2)
        Ld = L1 - L2  # the rows of (dx, dy), and those of the middle (xm, ym):
        Lm = 0.5 * (L1 + L2)
        dx, dy = delta[:, 0:1], delta[:, 1:2]
        Ll = (dx * Ld[:, 0] + dy * Ld[:, 1]) * inv_length
        Lalpha = (dx * Ld[:, 1] - dy * Ld[:, 0]) / l2
        if self.normalized:
            middle_over_l2 = 0.5 * (p[:, 0:2] + p[:, 2:4]) / l2
            Lm, Ll = Lm * inv_length[:, :, None] - middle_over_l2[:, :, None] * Ll[:, None, :], -Ll / l2
        return np.concatenate([Lm, Ll[:, None], Lalpha[:, None]], axis=1).reshape(-1, 6)

    def error(self, s: Array, s_star: Array) -> Array:
        e = s - s_star
        e[3::4] = wrap_angle(e[3::4])
        return e
