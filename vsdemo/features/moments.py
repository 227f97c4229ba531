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
invariants) is a function of the raw moments; its interaction matrix is the
chain rule applied to these rows, written out by the product rule in
``_MomentSet`` so that each derivative sits next to the value it derives.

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

from .base import Array, Observation

_EMPTY = np.empty(0)
#: below this relative size, an invariant that should be positive counts as zero (symmetric region)
UNDEFINED = 1e-10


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
    weights, pairs = _polygon_weights(order)
    x0, y0 = xy[:, 0], xy[:, 1]
    following = np.r_[1:xy.shape[0], 0]
    x1, y1 = x0[following], y0[following]
    cross = x0 * y1 - x1 * y0
    exponents = np.arange(order + 1)[:, None]
    # products x0^a x1^b y0^c y1^d for every edge, as a (order+1)^4 x edges table
    px = (x0 ** exponents)[:, None, :] * (x1 ** exponents)[None, :, :]
    py = (y0 ** exponents)[:, None, :] * (y1 ** exponents)[None, :, :]
    table = (px.reshape(-1, 1, xy.shape[0]) * py.reshape(1, -1, xy.shape[0])).reshape(-1, xy.shape[0])
    values = weights @ (table @ cross)
    M = np.zeros((order + 1, order + 1))
    M[pairs[:, 0], pairs[:, 1]] = values
    if M[0, 0] < 0:
        M = -M
    return M


@lru_cache(maxsize=8)
def _polygon_weights(order: int) -> tuple[Array, Array]:
    """The coefficients of Steger's formula as a (moments x monomials) matrix, computed once per order."""
    n = order + 1
    pairs = [(p, q) for p in range(n) for q in range(n - p)]
    W = np.zeros((len(pairs), n, n, n, n))  # [moment, a = x0 power, b = x1 power, c = y0 power, d = y1 power]
    for row, (p, q) in enumerate(pairs):
        scale = 1.0 / ((p + q + 2) * (p + q + 1) * comb(p + q, p))
        for i in range(p + 1):
            for j in range(q + 1):
                W[row, p - i, i, q - j, j] += scale * comb(i + j, i) * comb(p + q - i - j, q - j)
    return W.reshape(len(pairs), -1), np.array(pairs)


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


def moment_interactions(M: Array, order: int, A: float, B: float, C: float) -> dict[tuple[int, int], Array]:
    """The rows of ``moment_interaction`` for every moment of order <= ``order`` at once (vectorised)."""
    pairs, I, J = _moment_indices(order)
    P = np.zeros((order + 4, order + 4))
    P[1:M.shape[0] + 1, 1:M.shape[1] + 1] = M  # P[i + 1, j + 1] = m_ij, zero for negative indices

    def m(di: int, dj: int) -> Array:
        return P[I + 1 + di, J + 1 + dj]

    k = I + J + 3
    m0 = m(0, 0)
    rows = np.column_stack([
        -I * (A * m0 + B * m(-1, 1) + C * m(-1, 0)) - A * m0,
        -J * (A * m(1, -1) + B * m0 + C * m(0, -1)) - B * m0,
        k * (A * m(1, 0) + B * m(0, 1) + C * m0) - C * m0,
        k * m(0, 1) + J * m(0, -1),
        -k * m(1, 0) - I * m(-1, 0),
        I * m(-1, 1) - J * m(1, -1),
    ])
    return dict(zip(pairs, rows))


@lru_cache(maxsize=8)
def _moment_indices(order: int) -> tuple[list[tuple[int, int]], Array, Array]:
    pairs = [(i, j) for i in range(order + 1) for j in range(order + 1 - i)]
    I, J = np.array(pairs).T
    return pairs, I, J


class _MomentSet:
    """The moment-based quantities of a region, each with its (6,) interaction row.

    Built from the raw moments up to order ``order + 1`` and the plane
    parameters; ``value[name]`` and ``rate[name]`` (its row of L) are filled
    for: a, xg, yg, mu20 mu11 mu02, n20 n11 n02, alpha, and with order 3 the
    third-order centred moments and the invariants I1..I4. With
    ``rates=False`` the rows are zeros (values only, for measuring s).
    """

    def __init__(self, M: Array, A: float, B: float, C: float, order: int, rates: bool = True):
        if rates:
            rows = moment_interactions(M, order, A, B, C)
        else:
            zero = np.zeros(6)
            rows = {(i, j): zero for i in range(order + 1) for j in range(order + 1 - i)}
        v: dict[str, float] = {}
        r: dict[str, Array] = {}

        def m(i: int, j: int) -> float:
            return float(M[i, j])

        def dm(i: int, j: int) -> Array:
            return rows[(i, j)]

        a = v["a"] = m(0, 0)
        r["a"] = dm(0, 0)
        xg = v["xg"] = m(1, 0) / a
        yg = v["yg"] = m(0, 1) / a
        r["xg"] = (dm(1, 0) - xg * r["a"]) / a
        r["yg"] = (dm(0, 1) - yg * r["a"]) / a
        dxg, dyg, da = r["xg"], r["yg"], r["a"]
        # second-order centred moments
        v["mu20"] = m(2, 0) - a * xg * xg
        v["mu11"] = m(1, 1) - a * xg * yg
        v["mu02"] = m(0, 2) - a * yg * yg
        r["mu20"] = dm(2, 0) - da * xg * xg - 2 * a * xg * dxg
        r["mu11"] = dm(1, 1) - da * xg * yg - a * (dxg * yg + xg * dyg)
        r["mu02"] = dm(0, 2) - da * yg * yg - 2 * a * yg * dyg
        for name in ("20", "11", "02"):
            v["n" + name] = v["mu" + name] / a
            r["n" + name] = (r["mu" + name] - v["n" + name] * da) / a
        # orientation of the principal axes: alpha = atan2(2 mu11, mu20 - mu02) / 2
        d, s2 = v["mu20"] - v["mu02"], 2 * v["mu11"]
        v["alpha"] = 0.5 * math.atan2(s2, d)
        denominator = d * d + s2 * s2
        spread = v["mu20"] + v["mu02"]
        if denominator > UNDEFINED * spread * spread:
            r["alpha"] = 0.5 * (2 * r["mu11"] * d - s2 * (r["mu20"] - r["mu02"])) / denominator
        else:  # isotropic region (a disc, a square seen head-on): the orientation is undefined
            v["alpha"] = math.nan
            r["alpha"] = np.full(6, np.nan)
        if order >= 3:
            # third-order centred moments
            v["mu30"] = m(3, 0) - 3 * xg * m(2, 0) + 2 * a * xg ** 3
            r["mu30"] = dm(3, 0) - 3 * dxg * m(2, 0) - 3 * xg * dm(2, 0) + 2 * da * xg ** 3 + 6 * a * xg ** 2 * dxg
            v["mu03"] = m(0, 3) - 3 * yg * m(0, 2) + 2 * a * yg ** 3
            r["mu03"] = dm(0, 3) - 3 * dyg * m(0, 2) - 3 * yg * dm(0, 2) + 2 * da * yg ** 3 + 6 * a * yg ** 2 * dyg
            v["mu21"] = m(2, 1) - 2 * xg * m(1, 1) - yg * m(2, 0) + 2 * a * xg * xg * yg
            r["mu21"] = (dm(2, 1) - 2 * dxg * m(1, 1) - 2 * xg * dm(1, 1) - dyg * m(2, 0) - yg * dm(2, 0)
                         + 2 * da * xg * xg * yg + 2 * a * (2 * xg * dxg * yg + xg * xg * dyg))
            v["mu12"] = m(1, 2) - 2 * yg * m(1, 1) - xg * m(0, 2) + 2 * a * xg * yg * yg
            r["mu12"] = (dm(1, 2) - 2 * dyg * m(1, 1) - 2 * yg * dm(1, 1) - dxg * m(0, 2) - xg * dm(0, 2)
                         + 2 * da * xg * yg * yg + 2 * a * (dxg * yg * yg + 2 * xg * yg * dyg))
            # rotation invariants (Hu-like), from the complex moments c11.. c30:
            #   I1 = mu20 mu02 - mu11^2, I2 = (mu20 - mu02)^2 + 4 mu11^2,
            #   I3 = |c30|^2 = (mu30 - 3 mu12)^2 + (3 mu21 - mu03)^2,
            #   I4 = |c21|^2 = (mu30 + mu12)^2 + (mu21 + mu03)^2
            v["I1"] = v["mu20"] * v["mu02"] - v["mu11"] ** 2
            r["I1"] = r["mu20"] * v["mu02"] + v["mu20"] * r["mu02"] - 2 * v["mu11"] * r["mu11"]
            v["I2"] = d * d + s2 * s2
            r["I2"] = 2 * d * (r["mu20"] - r["mu02"]) + 2 * s2 * 2 * r["mu11"]
            p, q = v["mu30"] - 3 * v["mu12"], 3 * v["mu21"] - v["mu03"]
            v["I3"] = p * p + q * q
            r["I3"] = 2 * p * (r["mu30"] - 3 * r["mu12"]) + 2 * q * (3 * r["mu21"] - r["mu03"])
            p, q = v["mu30"] + v["mu12"], v["mu21"] + v["mu03"]
            v["I4"] = p * p + q * q
            r["I4"] = 2 * p * (r["mu30"] + r["mu12"]) + 2 * q * (r["mu21"] + r["mu03"])
        self.value, self.rate = v, r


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

    def __post_init__(self) -> None:
        labels = ("xn", "yn", "an", "r1", "r2", "alpha") if self.kind == "moments" else ("xg", "yg", "a", "alpha")
        object.__setattr__(self, "labels", labels)

    @property
    def order(self) -> int:
        return 3 if self.kind == "moments" else 2

    def moments(self, obs: Observation) -> Array:
        return polygon_moments(obs.xy, self.order + 1)

    def value(self, obs: Observation) -> Array:
        return self._features(self.moments(obs), 0.0, 0.0, 1.0, rates=False)[0]

    def params(self, obs: Observation) -> Array:
        A, B, C = plane_parameters(obs.cMo, self.normal_o, self.vertices_o[0])
        return np.concatenate([[A, B, C], obs.xy.reshape(-1)])

    def params_for_depth(self, params: Array, depth: float) -> Array:
        """Constant depth: the plane taken parallel to the image at Z = depth (A = B = 0, C = 1/Z)."""
        return np.concatenate([[0.0, 0.0, 1.0 / depth], params[3:]])

    def interaction(self, s: Array, params: Array) -> Array:
        A, B, C = params[:3]
        M = polygon_moments(params[3:].reshape(-1, 2), self.order + 1)
        return self._features(M, A, B, C)[1]

    def _features(self, M: Array, A: float, B: float, C: float, rates: bool = True) -> tuple[Array, Array]:
        ms = _MomentSet(M, A, B, C, self.order, rates)
        v, r = ms.value, ms.rate
        if self.kind != "moments":
            return (np.array([v["xg"], v["yg"], v["a"], v["alpha"]]),
                    np.vstack([r["xg"], r["yg"], r["a"], r["alpha"]]))
        an = self.desired_depth * math.sqrt(self.desired_area / v["a"])
        dan = -0.5 * an * r["a"] / v["a"]
        # r1 = ln(I1 / I2), r2 = ln(I3 / I4): logarithms, so that both rows are relative changes of similar size
        spread = v["mu20"] + v["mu02"]
        if min(v["I2"] / spread ** 2, v["I3"] / spread ** 2.5, v["I4"] / spread ** 2.5) <= UNDEFINED:
            # a symmetric region: I2 or the odd-order moments vanish, r1 and r2 are undefined
            nan = np.full(6, np.nan)
            return np.full(6, np.nan), np.vstack([nan] * 6)
        r1, r2 = math.log(v["I1"] / v["I2"]), math.log(v["I3"] / v["I4"])
        dr1 = r["I1"] / v["I1"] - r["I2"] / v["I2"]
        dr2 = r["I3"] / v["I3"] - r["I4"] / v["I4"]
        value = np.array([an * v["xg"], an * v["yg"], an, r1, r2, v["alpha"]])
        L = np.vstack([dan * v["xg"] + an * r["xg"], dan * v["yg"] + an * r["yg"], dan, dr1, dr2, r["alpha"]])
        return value, L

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
    moments are Sigma = M^-1 / 4 and the area is pi / sqrt(det M).
    """
    Q2, q, q0 = Q[:2, :2], Q[:2, 2], Q[2, 2]
    centre = -np.linalg.solve(Q2, q)
    k = float(centre @ Q2 @ centre - q0)
    M = Q2 / k
    return float(centre[0]), float(centre[1]), np.linalg.inv(M) / 4.0


@dataclass(frozen=True, eq=False)
class EllipseMoments:
    """s = (xg, yg, n20, n11, n02): the ellipse that images a circle or a sphere (course 001, "case of a circle").

    ``shape = "circle"``: centre, unit normal and radius in the object frame.
    ``shape = "sphere"``: centre and radius (the normal is unused).
    L comes from the moments of the ellipse (its third-order centred moments
    vanish) and the plane of the contour: the circle's plane, or the sphere's
    limb plane. For a circle parallel to the image and centred on the optical
    axis, the row of n11 is zero: L has rank 3 there, a documented singular case.
    A sphere's image fixes 3 degrees of freedom only (course 001: rank L = 3),
    which ``rank`` declares so that the law inverts L on those three.
    """

    shape: str
    center_o: Array
    radius: float
    normal_o: Array = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    labels: tuple[str, ...] = ("xg", "yg", "n20", "n11", "n02")
    uses_image = False
    params_are_depths = False

    @property
    def rank(self) -> int | None:
        return 3 if self.shape == "sphere" else None

    def conic(self, cMo: Array) -> Array:
        """The 3x3 image conic Q (x~^T Q x~ = 0) of the circle or of the sphere's outline."""
        X0 = cMo[:3, :3] @ self.center_o + cMo[:3, 3]
        if self.shape == "sphere":
            return np.outer(X0, X0) - (X0 @ X0 - self.radius ** 2) * np.eye(3)
        n = cMo[:3, :3] @ self.normal_o
        d = float(n @ X0)
        return d * d * np.eye(3) - d * (np.outer(X0, n) + np.outer(n, X0)) + (X0 @ X0 - self.radius ** 2) * np.outer(n, n)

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
        xg, yg, n20, n11, n02 = s
        area = math.pi * 4.0 * math.sqrt(max(n20 * n02 - n11 * n11, 0.0))  # pi / sqrt(det M), M = Sigma^-1 / 4
        mu = np.zeros((4, 4))
        mu[0, 0], mu[2, 0], mu[1, 1], mu[0, 2] = area, area * n20, area * n11, area * n02
        M = raw_from_centred(mu, xg, yg, 3)
        ms = _MomentSet(M, *params, order=2)
        return np.vstack([ms.rate[k] for k in ("xg", "yg", "n20", "n11", "n02")])

    def error(self, s: Array, s_star: Array) -> Array:
        return s - s_star
