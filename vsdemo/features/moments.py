"""Image moments of a planar region, their interaction matrices, and the features built on them.

A region D of the image (the image of a planar object) has the moments
``m_ij = integral over D of x^i y^j dx dy`` (course 001, "Moments
definition"). When the object lies in the plane ``1/Z = A x + B y + C``, the
course derives from Green's theorem the interaction matrix of every moment
("Interaction matrix for moments"):

    m_vx = -i (A m_ij + B m_i-1,j+1 + C m_i-1,j) - A m_ij
    m_vy = -j (A m_i+1,j-1 + B m_ij + C m_i,j-1) - B m_ij
    m_vz = (i+j+3)(A m_i+1,j + B m_i,j+1 + C m_ij) - C m_ij
    m_wx = (i+j+3) m_i,j+1 + j m_i,j-1
    m_wy = -(i+j+3) m_i+1,j - i m_i-1,j
    m_wz = i m_i-1,j+1 - j m_i+1,j-1

so L of a moment of order n needs the moments of order n + 1. Every feature
here (area, centre of gravity, centred and normalised moments, orientation,
invariants) is a function of the centred moments, whose rows have their own
closed form (``centred_interactions``, Chaumette 2004); the rows of the
features follow by the chain rule. ``moment_interaction`` keeps the raw-moment
row of the course for teaching and for the tests.

The same machinery serves the ellipse, image of a circle (a planar object)
and of a sphere, whose contour is the image of its limb circle lying in the
plane ``1/Z = (X0 x + Y0 y + Z0) / (X0^2 + Y0^2 + Z0^2 - R^2)`` (course 001,
"case of the sphere").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from scipy.special import comb

from .base import Array, Observation, units_by_name

_EMPTY = np.empty(0)
#: below this relative size, an invariant that should be positive counts as zero (symmetric region)
UNDEFINED = 1e-10
#: a circle whose normal is within this angle (rad) of the optical axis and whose centre is within this
#: fraction of its depth of it is seen centred and parallel (``EllipseMoments.centred_and_parallel``); L's two
#: smallest singular values there are far below ViSP's pseudo-inverse threshold (1e-6 of the largest)
CENTRED = 1e-9


# --------------------------------------------------------------------------- moments of a polygon


def polygon_moments(xy: Array, order: int) -> Array:
    """Raw moments m_ij (i + j <= order) of the polygon with vertices ``xy`` (N, 2), exact (Green's theorem).

    Returns an (order + 1, order + 1) array M with M[i, j] = m_ij (zero where
    i + j > order). The vertex order may be clockwise or counter-clockwise:
    the area comes out positive either way. This is the closed form for
    polygons (Steger 1996): for each edge (x_k, y_k) -> (x_k+1, y_k+1),

        m_pq = sum_k (x_k y_k+1 - x_k+1 y_k) / ((p+q+2)(p+q+1) C(p+q, p))
               sum_i sum_j C(i+j, i) C(p+q-i-j, q-j) x_k^(p-i) x_k+1^i y_k^(q-j) y_k+1^j

    >>> M = polygon_moments(np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]]), 2)
    >>> float(M[0, 0]), float(M[1, 0]), float(M[0, 1]), float(M[2, 0])
    (2.0, 2.0, 1.0, 2.6666666666666665)
    """
    weights, pairs, px_rows, py_rows = _polygon_weights(order)
    x0, y0 = xy[:, 0], xy[:, 1]
    x1, y1 = np.concatenate((x0[1:], x0[:1])), np.concatenate((y0[1:], y0[:1]))
    cross = x0 * y1 - x1 * y0
    exponents = np.arange(order + 1)[:, None]
    # products x0^a x1^b and y0^c y1^d for every edge, (order+1)^2 x edges each
    px = ((x0 ** exponents)[:, None, :] * (x1 ** exponents)[None, :, :]).reshape(-1, xy.shape[0])
    py = ((y0 ** exponents)[:, None, :] * (y1 ** exponents)[None, :, :]).reshape(-1, xy.shape[0])
    # the monomials x0^a x1^b y0^c y1^d the formula weighs (a + b = p, c + d = q), summed over the edges
    values = weights @ ((px[px_rows] * py[py_rows]) @ cross)
    M = np.zeros((order + 1, order + 1))
    M[pairs[:, 0], pairs[:, 1]] = values
    if M[0, 0] < 0:
        M = -M
    return M


@lru_cache(maxsize=8)
def _polygon_weights(order: int) -> tuple[Array, Array, Array, Array]:
    """The coefficients of Steger's formula as a (moments x monomials) matrix, computed once per order, with
    the (p, q) of each moment and, for each monomial x0^a x1^b y0^c y1^d it weighs, the row (a, b) of the
    x products and the row (c, d) of the y products (only 70 of the (order+1)^4 monomials of order 4 are
    weighed: a + b = p and c + d = q)."""
    n = order + 1
    pairs = [(p, q) for p in range(n) for q in range(n - p)]
    W = np.zeros((len(pairs), n, n, n, n))  # [moment, a = x0 power, b = x1 power, c = y0 power, d = y1 power]
    for row, (p, q) in enumerate(pairs):
        scale = 1.0 / ((p + q + 2) * (p + q + 1) * comb(p + q, p))
        for i in range(p + 1):
            for j in range(q + 1):
                W[row, p - i, i, q - j, j] += scale * comb(i + j, i) * comb(p + q - i - j, q - j)
    W = W.reshape(len(pairs), -1)
    weighed = np.flatnonzero(W.any(axis=0))  # the monomial (a, b, c, d) is column ((a n + b) n + c) n + d
    return W[:, weighed], np.array(pairs), weighed // (n * n), weighed % (n * n)


def raw_from_centred(mu: Array, xg: float, yg: float, order: int) -> Array:
    """Raw moments from centred ones: m_pq = sum_k,l C(p,k) C(q,l) xg^(p-k) yg^(q-l) mu_kl."""
    n = order + 1
    binomial, powers, above = _binomials(order)
    gx = binomial * xg ** powers
    gy = binomial * yg ** powers
    M = gx @ mu[:n, :n] @ gy.T  # sum over k <= p and l <= q (binomial is zero above)
    M[above] = 0.0
    return M


@lru_cache(maxsize=8)
def _binomials(order: int) -> tuple[Array, Array, Array]:
    """C(p, k), the exponents p - k (clipped at 0), and the mask of orders above ``order``."""
    n = order + 1
    binomial = np.array([[comb(p, k) for k in range(n)] for p in range(n)])
    powers = np.clip(np.arange(n)[:, None] - np.arange(n)[None, :], 0, None)
    return binomial, powers, np.add.outer(np.arange(n), np.arange(n)) > order


def moment_interaction(M: Array, i: int, j: int, A: float, B: float, C: float) -> Array:
    """The (6,) interaction row of the raw moment m_ij (course 001, formula in the module docstring).

    ``M`` holds the raw moments up to order i + j + 1; (A, B, C) are the plane parameters.
    """
    def m(p: int, q: int) -> float:
        return float(M[p, q]) if p >= 0 and q >= 0 else 0.0

    k = i + j + 3
    return np.array([
        -i * (A * m(i, j) + B * m(i - 1, j + 1) + C * m(i - 1, j)) - A * m(i, j),
        -j * (A * m(i + 1, j - 1) + B * m(i, j) + C * m(i, j - 1)) - B * m(i, j),
        k * (A * m(i + 1, j) + B * m(i, j + 1) + C * m(i, j)) - C * m(i, j),
        k * m(i, j + 1) + j * m(i, j - 1),
        -k * m(i + 1, j) - i * m(i - 1, j),
        i * m(i - 1, j + 1) - j * m(i + 1, j - 1),
    ])


#: the centred moments whose rows the features need (those of mu00, mu10, mu01 come from the course's L_a, L_xg)
SECOND_ORDER = ((2, 0), (1, 1), (0, 2))
UP_TO_THIRD = SECOND_ORDER + ((3, 0), (2, 1), (1, 2), (0, 3))


def centred_interactions(mu: list[list[float]], xg: float, yg: float, A: float, B: float, C: float,
                         pairs: tuple[tuple[int, int], ...]) -> list[list[float]]:
    """The interaction rows of the centred moments mu_ij, (i, j) in ``pairs``, six floats each.

    For a planar object 1/Z = A x + B y + C (Chaumette 2004, "Image moments: a
    general and useful set of features for visual servoing"), with
    n_ij = mu_ij / a:

        mu_vx = -(i+1) A mu_ij - i B mu_i-1,j+1
        mu_vy = -j A mu_i+1,j-1 - (j+1) B mu_ij
        mu_vz = -A mu_wy + B mu_wx + (i+j+2) C mu_ij
        mu_wx = (i+j+3) mu_i,j+1 + i xg mu_i-1,j+1 + (i+2j+3) yg mu_ij - 4i n11 mu_i-1,j - 4j n02 mu_i,j-1
        mu_wy = -(i+j+3) mu_i+1,j - (2i+j+3) xg mu_ij - j yg mu_i+1,j-1 + 4i n20 mu_i-1,j + 4j n11 mu_i,j-1
        mu_wz = i mu_i-1,j+1 - j mu_i+1,j-1

    ``mu`` holds the centred moments as nested lists (mu[i][j] = mu_ij) up to
    one order above the rows asked for: for a few dozen moments, scalar
    arithmetic on Python floats beats numpy's call overhead.
    """
    size = len(mu)
    P = [[0.0] * (size + 2)] + [[0.0] + row + [0.0] for row in mu] + [[0.0] * (size + 2)]  # P[i+1][j+1] = mu_ij
    a = P[1][1]
    n20, n11, n02 = P[3][1] / a, P[2][2] / a, P[1][3] / a
    rows = []
    for i, j in pairs:  # a loop over moments, not over image points
        r, c = i + 1, j + 1
        m0, k = P[r][c], i + j + 3
        up, down, left, right = P[r - 1][c + 1], P[r + 1][c - 1], P[r - 1][c], P[r][c - 1]
        wx = k * P[r][c + 1] + i * xg * up + (i + 2 * j + 3) * yg * m0 - 4 * i * n11 * left - 4 * j * n02 * right
        wy = -k * P[r + 1][c] - (2 * i + j + 3) * xg * m0 - j * yg * down + 4 * i * n20 * left + 4 * j * n11 * right
        rows.append([-(i + 1) * A * m0 - i * B * up,
                     -j * A * down - (j + 1) * B * m0,
                     -A * wy + B * wx + (i + j + 2) * C * m0,
                     wx, wy,
                     i * up - j * down])
    return rows


def _region_rows(a: float, xg: float, yg: float, mu: list[list[float]], order: int, A: float, B: float, C: float
                 ) -> list[list[float]]:
    """The interaction rows of a, xg, yg, mu20, mu11, mu02 (and, at order 3, mu30, mu21, mu12, mu03), given
    the centred moments as nested lists (mu[i][j] = mu_ij, to order + 1), and the plane (A, B, C).

    The rows of a, xg, yg are the course's ("Area, Center of gravity"):

        L_a  = [-a A   -a B   a (3/Zg - C)   3 a yg   -3 a xg   0]
        L_xg = [-1/Zg  0   xg/Zg + e1   xg yg + 4 n11   -(1 + xg^2 + 4 n20)   yg]
        L_yg = [0   -1/Zg   yg/Zg + e2   1 + yg^2 + 4 n02   -xg yg - 4 n11   -xg]

    with 1/Zg = A xg + B yg + C, e1 = 4 (A n20 + B n11), e2 = 4 (A n11 + B n02).
    """
    n20, n11, n02 = mu[2][0] / a, mu[1][1] / a, mu[0][2] / a
    inv_zg = A * xg + B * yg + C
    e1, e2 = 4 * (A * n20 + B * n11), 4 * (A * n11 + B * n02)
    return [
        [-a * A, -a * B, a * (3 * inv_zg - C), 3 * a * yg, -3 * a * xg, 0.0],
        [-inv_zg, 0.0, xg * inv_zg + e1, xg * yg + 4 * n11, -(1 + xg * xg + 4 * n20), yg],
        [0.0, -inv_zg, yg * inv_zg + e2, 1 + yg * yg + 4 * n02, -xg * yg - 4 * n11, -xg],
    ] + centred_interactions(mu, xg, yg, A, B, C, SECOND_ORDER if order == 2 else UP_TO_THIRD)


def _orientation(mu: list[list[float]]) -> tuple[float, list[float] | None]:
    """alpha = atan2(2 mu11, mu20 - mu02) / 2 and its gradient with respect to (mu20, mu11, mu02), from the
    centred moments as nested lists (mu[i][j] = mu_ij).

    d alpha = (d mu11 (mu20 - mu02) - mu11 (d mu20 - d mu02)) / ((mu20 - mu02)^2 + 4 mu11^2);
    NaN and None for an isotropic region (no principal axis).
    """
    d, s2 = mu[2][0] - mu[0][2], 2 * mu[1][1]
    spread = mu[2][0] + mu[0][2]
    denominator = d * d + s2 * s2
    if denominator <= UNDEFINED * spread * spread:
        return math.nan, None
    m11 = mu[1][1]
    return 0.5 * math.atan2(s2, d), [-m11 / denominator, d / denominator, m11 / denominator]


def _invariants(mu: list[list[float]]) -> tuple[list[float], list[list[float]]]:
    """I1..I4 (rotation invariants of the centred moments, given as nested lists: mu[i][j] = mu_ij) and
    their gradients (4 x 7).

    I1 = mu20 mu02 - mu11^2, I2 = (mu20 - mu02)^2 + 4 mu11^2,
    I3 = |c30|^2 = (mu30 - 3 mu12)^2 + (3 mu21 - mu03)^2,
    I4 = |c21|^2 = (mu30 + mu12)^2 + (mu21 + mu03)^2;
    the gradients are with respect to (mu20, mu11, mu02, mu30, mu21, mu12, mu03).
    """
    m20, m11, m02 = mu[2][0], mu[1][1], mu[0][2]
    m30, m21, m12, m03 = mu[3][0], mu[2][1], mu[1][2], mu[0][3]
    p3, q3 = m30 - 3 * m12, 3 * m21 - m03
    p4, q4 = m30 + m12, m21 + m03
    values = [m20 * m02 - m11 * m11, (m20 - m02) ** 2 + 4 * m11 * m11, p3 * p3 + q3 * q3, p4 * p4 + q4 * q4]
    gradient = [
        [m02, -2 * m11, m20, 0.0, 0.0, 0.0, 0.0],
        [2 * (m20 - m02), 8 * m11, -2 * (m20 - m02), 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 2 * p3, 6 * q3, -6 * p3, -2 * q3],
        [0.0, 0.0, 0.0, 2 * p4, 2 * q4, 2 * p4, 2 * q4],
    ]
    return values, gradient


def plane_parameters(cMo: Array, normal_o: Array, point_o: Array) -> tuple[float, float, float]:
    """(A, B, C) with 1/Z = A x + B y + C for the plane through ``point_o`` with normal ``normal_o`` (object frame)."""
    n = cMo[:3, :3] @ normal_o
    d = float(n @ (cMo[:3, :3] @ point_o + cMo[:3, 3]))
    return float(n[0] / d), float(n[1] / d), float(n[2] / d)


# --------------------------------------------------------------------------- features


@dataclass(frozen=True, eq=False)
class PolygonMoments:
    """Moment features of the image of a planar polygon (the target's vertices, in order).

    ``kind = "moments"``: the 6-dof set s = (xn, yn, an, r1, r2, alpha) of
    Tahri and Chaumette: the normalised area an = Z* sqrt(a* / a) and centre
    xn = an xg, yn = an yg (for a target parallel to the image they behave
    like the camera position: L = -I3 on vx, vy, vz), two invariants to image
    translation, rotation and scale r1 = ln(I1 / I2) and r2 = ln(I3 / I4)
    (they react to wx, wy only), and the orientation alpha (it reacts to wz). For a target
    parallel to the image plane L is then nearly block-diagonal.

    ``kind = "cog_area_alpha"``: the 4-dof set (xg, yg, a, alpha).

    The invariants need a region without symmetry: for a square or a disc, I2
    and the odd-order moments vanish and r1, r2 are undefined; for a shape
    with an axis of symmetry, r1 and r2 react to one rotation only. Alpha
    needs I2 > 0 (a square has no principal axis).
    """

    vertices_o: Array  # (N, 3) polygon vertices in the object frame, in order
    normal_o: Array  # (3,) plane normal in the object frame
    kind: str = "moments"
    desired_depth: float = 1.0  # Z* of the normalised area
    desired_area: float = 1.0  # a* of the normalised area
    labels: tuple[str, ...] = field(init=False)
    uses_image = True
    params_are_depths = True

    @property
    def units(self) -> tuple[str, ...]:
        """The normalised area and centre in metres (Z* scales them), alpha in radians, the rest dimensionless."""
        return units_by_name(self.labels, {"xn": "m", "yn": "m", "an": "m", "alpha": "rad"})

    def __post_init__(self) -> None:
        labels = ("xn", "yn", "an", "r1", "r2", "alpha") if self.kind == "moments" else ("xg", "yg", "a", "alpha")
        object.__setattr__(self, "labels", labels)

    @property
    def order(self) -> int:
        return 3 if self.kind == "moments" else 2

    def moments(self, obs: Observation) -> Array:
        """Centred moments mu_ij of the image polygon (to order 4 or 3)."""
        mu = self._moments_of(obs.xy)[3]
        return np.full((self.order + 2, self.order + 2), np.nan) if mu is None else np.array(mu)

    def _moments_of(self, xy: Array) -> tuple[float, float, float, list[list[float]]]:
        """(a, xg, yg, centred moments as nested lists: mu[i][j] = mu_ij) of the image polygon, remembered
        for the last vertices seen.

        A control step asks for them twice (the value, then L from the same
        measurement); the memo halves the cost.
        """
        key = xy.tobytes()
        memo = self.__dict__.setdefault("_memo", {})
        if memo.get("key") != key:
            # area and centroid by the shoelace formulas (Python floats: a few vertices), then the centred
            # moments as the moments of the polygon moved to its centroid (exact, cheaper than the binomial
            # shift)
            # about the first vertex: a polygon far from the image centre keeps its digits
            x_ref, y_ref = (float(v) for v in xy[0])
            vertices = (xy - (x_ref, y_ref)).tolist()
            twice_area = x_sum = y_sum = 0.0
            for (x0, y0), (x1, y1) in zip(vertices, vertices[1:] + vertices[:1]):
                cross = x0 * y1 - x1 * y0
                twice_area += cross
                x_sum += (x0 + x1) * cross
                y_sum += (y0 + y1) * cross
            signed = 0.5 * twice_area
            if not (math.isfinite(signed) and signed != 0.0):  # a polygon seen edge-on, or past float range
                memo["key"], memo["region"] = key, (0.0, math.nan, math.nan, None)
                return memo["region"]
            xg, yg = x_ref + x_sum / (6.0 * signed), y_ref + y_sum / (6.0 * signed)
            mu = polygon_moments(xy - (xg, yg), self.order + 1).tolist()
            memo["key"], memo["region"] = key, (abs(signed), xg, yg, mu)
        return memo["region"]

    def value(self, obs: Observation) -> Array:
        return self._features(self._moments_of(obs.xy), 0.0, 0.0, 1.0, rates=False)[0]

    def params(self, obs: Observation) -> Array:
        A, B, C = plane_parameters(obs.cMo, self.normal_o, self.vertices_o[0])
        return np.concatenate([[A, B, C], obs.xy.reshape(-1)])

    def params_for_depth(self, params: Array, depth: float) -> Array:
        """Constant depth: the plane taken parallel to the image at Z = depth (A = B = 0, C = 1/Z)."""
        return np.concatenate([[0.0, 0.0, 1.0 / depth], params[3:]])

    def interaction(self, s: Array, params: Array) -> Array:
        A, B, C = params[:3].tolist()
        return self._features(self._moments_of(params[3:].reshape(-1, 2)), A, B, C)[1]

    def _features(self, region: tuple, A: float, B: float, C: float, rates: bool = True
                  ) -> tuple[Array, Array | None]:
        """(s, L): L is one product W R, with R the rows of (a, xg, yg) and of the centred moments
        and W the chain-rule coefficients of each feature (its gradient); without ``rates``, L is None."""
        a, xg, yg, mu = region
        if mu is None:  # no area: every feature is undefined (the loop stops on a non-finite error)
            size = 6 if self.kind == "moments" else 4
            return np.full(size, np.nan), np.full((size, 6), np.nan) if rates else None
        alpha, d_alpha = _orientation(mu)
        if self.kind != "moments":
            value = np.array([xg, yg, a, alpha])
            if not rates:
                return value, None
            if d_alpha is None:
                return value, np.full((4, 6), np.nan)
            R = np.array(_region_rows(a, xg, yg, mu, 2, A, B, C))  # rows of a, xg, yg, mu20, mu11, mu02
            W = np.array([[0.0, 1.0, 0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
                          [1.0, 0.0, 0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, *d_alpha]])
            return value, W @ R
        (I1, I2, I3, I4), gradient = _invariants(mu)
        spread = mu[2][0] + mu[0][2]
        if (d_alpha is None or not spread > 0.0
                or min(I2 / spread ** 2, I3 / spread ** 2.5, I4 / spread ** 2.5) <= UNDEFINED):
            # a symmetric region: I2 or the odd-order moments vanish, r1, r2 (and alpha) are undefined;
            # a region of no spread (mu20 + mu02 <= 0: degenerate, or numbers past float range) has none either
            return np.full(6, np.nan), np.full((6, 6), np.nan) if rates else None
        # r1 = ln(I1 / I2), r2 = ln(I3 / I4): logarithms, so that both rows are relative changes of similar size
        an = self.desired_depth * math.sqrt(self.desired_area / a)
        value = np.array([an * xg, an * yg, an, math.log(I1 / I2), math.log(I3 / I4), alpha])
        if not rates:
            return value, None
        # rows of a, xg, yg, mu20, mu11, mu02, mu30, mu21, mu12, mu03
        R = np.array(_region_rows(a, xg, yg, mu, 3, A, B, C))
        # d an = -an / (2 a) d a;  d xn = xg d an + an d xg;  d r1 = dI1 / I1 - dI2 / I2 ...
        k = -0.5 * an / a
        W = np.array([
            [k * xg, an, 0.0] + [0.0] * 7,
            [k * yg, 0.0, an] + [0.0] * 7,
            [k, 0.0, 0.0] + [0.0] * 7,
            [0.0, 0.0, 0.0] + [g1 / I1 - g2 / I2 for g1, g2 in zip(gradient[0], gradient[1])],
            [0.0, 0.0, 0.0] + [g3 / I3 - g4 / I4 for g3, g4 in zip(gradient[2], gradient[3])],
            [0.0, 0.0, 0.0] + d_alpha + [0.0] * 4,
        ])
        return value, W @ R

    def error(self, s: Array, s_star: Array) -> Array:
        e = s - s_star
        e[-1] = _wrap_half_turn(e[-1])  # alpha is defined modulo pi
        return e


def _wrap_half_turn(angle: float) -> float:
    """An orientation difference brought to (-pi/2, pi/2]."""
    return float(angle - math.pi * math.ceil(angle / math.pi - 0.5))


def ellipse_from_conic(Q: Array) -> tuple[float, float, Array]:
    """(xg, yg, Sigma) of the ellipse x~^T Q x~ = 0, with Sigma = [[n20, n11], [n11, n02]] its normalised centred moments.

    For a uniform ellipse {(x - c)^T M (x - c) <= 1}, the normalised centred
    moments are Sigma = M^-1 / 4 and the area is pi / sqrt(det M). With
    Q = [[a, b, d], [b, c, e], [d, e, f]]: c = -[[a, b], [b, c]]^-1 (d, e) and
    M = [[a, b], [b, c]] / k with k = c^T [[a, b], [b, c]] c - f (closed forms, 2 x 2).
    """
    a, b, d = float(Q[0, 0]), float(Q[0, 1]), float(Q[0, 2])
    c, e, f = float(Q[1, 1]), float(Q[1, 2]), float(Q[2, 2])
    det = a * c - b * b
    xg, yg = (b * e - c * d) / det, (b * d - a * e) / det
    k = a * xg * xg + 2 * b * xg * yg + c * yg * yg - f
    scale = k / (4.0 * det)  # Sigma = (k / det) [[c, -b], [-b, a]] / 4
    return xg, yg, np.array([[c * scale, -b * scale], [-b * scale, a * scale]])


@dataclass(frozen=True, eq=False)
class EllipseMoments:
    """s = (xg, yg, n20, n11, n02): the ellipse that images a circle or a sphere (course 001, "case of a circle").

    ``shape = "circle"``: centre, unit normal and radius in the object frame.
    ``shape = "sphere"``: centre and radius (the normal is unused).
    L comes from the moments of the ellipse (its third-order centred moments
    vanish) and the plane of the contour: the circle's plane, or the sphere's
    limb plane. A sphere's image fixes 3 degrees of freedom only (course 001:
    rank L = 3), which ``rank`` declares so that the law inverts L on those three.

    For a circle parallel to the image and centred on the optical axis, the
    row of n11 is zero and those of n20 and n02 are equal: L has rank 3 there,
    whatever the radius and the depth (the two tilts of the camera about a
    point of the axis change the ellipse to second order only). When the goal
    is such a view (``centred_and_parallel``), the builder declares
    ``goal_rank = 3`` so that the law inverts L on three singular values, as
    ViSP's vpServo does in servoSimuCircle2DCamVelocity, instead of stopping
    ``singular``; the tilts and the rotation about the axis are then left free
    (``vsdemo.features.virtual_links``). The goal rank acts only when L-hat is
    L(s*) (``interaction = "desired"``): along the run the current L sees the
    tilt, and inverting it on five singular values is what converges.
    """

    shape: str
    center_o: Array
    radius: float
    normal_o: Array = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    labels: tuple[str, ...] = ("xg", "yg", "n20", "n11", "n02")
    #: the rank of L at the goal when it is deficient by construction (a circle seen centred and parallel: 3)
    goal_rank: int | None = None
    uses_image = False
    params_are_depths = False

    @property
    def rank(self) -> int | None:
        return 3 if self.shape == "sphere" else None

    def centred_and_parallel(self, cMo: Array, tolerance: float = CENTRED) -> bool:
        """True when the circle is parallel to the image plane and centred on the optical axis at pose cMo
        (its normal within ``tolerance`` rad of the optical axis, its centre within ``tolerance`` times its
        depth of it): the view where L has rank 3 by construction."""
        if self.shape != "circle":
            return False
        n = cMo[:3, :3] @ self.normal_o
        X0 = cMo[:3, :3] @ self.center_o + cMo[:3, 3]
        return bool(math.hypot(n[0], n[1]) <= tolerance and math.hypot(X0[0], X0[1]) <= tolerance * abs(X0[2]))

    def conic(self, cMo: Array) -> Array:
        """The 3x3 image conic Q (x~^T Q x~ = 0) of the circle or of the sphere's outline."""
        X0 = cMo[:3, :3] @ self.center_o + cMo[:3, 3]
        if self.shape == "sphere":
            # the cone of rays tangent to the sphere: (X0 . x~)^2 = (|X0|^2 - R^2) |x~|^2
            return np.outer(X0, X0) - (X0 @ X0 - self.radius ** 2) * np.eye(3)
        n = cMo[:3, :3] @ self.normal_o
        d = float(n @ X0)
        # rays x~ through the circle: |d x~ - (n . x~) X0|^2 = R^2 (n . x~)^2
        nX = np.outer(n, X0)
        return d * d * np.eye(3) - d * (nX + nX.T) + (X0 @ X0 - self.radius ** 2) * np.outer(n, n)

    def plane(self, cMo: Array) -> tuple[float, float, float]:
        X0 = cMo[:3, :3] @ self.center_o + cMo[:3, 3]
        if self.shape == "sphere":
            K = float(X0 @ X0 - self.radius ** 2)
            return float(X0[0] / K), float(X0[1] / K), float(X0[2] / K)
        return plane_parameters(cMo, self.normal_o, self.center_o)

    def value(self, obs: Observation) -> Array:
        xg, yg, S = ellipse_from_conic(self.conic(obs.cMo))
        return np.array([xg, yg, S[0, 0], S[0, 1], S[1, 1]])

    def params(self, obs: Observation) -> Array:
        return np.array(self.plane(obs.cMo))

    def interaction(self, s: Array, params: Array) -> Array:
        xg, yg, n20, n11, n02 = s.tolist()
        area = math.pi * 4.0 * math.sqrt(max(n20 * n02 - n11 * n11, 0.0))  # pi / sqrt(det M), M = Sigma^-1 / 4
        mu = [[area, 0.0, area * n02, 0.0], [0.0, area * n11, 0.0, 0.0], [area * n20, 0.0, 0.0, 0.0], [0.0] * 4]
        # an ellipse's centred moments are known: the rows of a, xg, yg, mu20, mu11, mu02, and n_ij = mu_ij / a
        L_a, L_xg, L_yg, L_20, L_11, L_02 = _region_rows(area, xg, yg, mu, 2, *params.tolist())
        return np.array([L_xg, L_yg, *([(m - n * l_a) / area for m, l_a in zip(L_mu, L_a)]
                                       for n, L_mu in ((n20, L_20), (n11, L_11), (n02, L_02)))])

    def error(self, s: Array, s_star: Array) -> Array:
        return s - s_star
