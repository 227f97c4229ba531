"""Camera models: the pinhole camera, the unified (omnidirectional) camera, their intrinsics.

A 3D point ``X = (X, Y, Z)`` in the camera frame projects to the normalised
image point ``x = X / Z, y = Y / Z`` and to the pixel

    u = cx + fx x,    v = cy + fy y          (course 001, "Image point expressed in pixels")

so pixel features have the interaction matrix ``diag(fx, fy) L_x``.

With ``xi > 0`` the camera follows the unified model of central catadioptric
cameras (course 001, "Modeling for omnidirectional vision", eta = 1): the
point is first projected on the unit sphere, then from a centre ``xi`` above
it, ``x = X / (Z + xi rho)``, ``y = Y / (Z + xi rho)`` with ``rho = ||X||``
(xi = 0: pinhole; xi = 1: parabolic mirror). Points with Z <= 0 can then be
seen, as long as ``Z + xi rho > 0``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]


@dataclass(frozen=True)
class PinholeCamera:
    """A pinhole camera: focal lengths and principal point in pixels, image size in pixels."""

    fx: float = 800.0
    fy: float = 800.0
    cx: float = 320.0
    cy: float = 240.0
    width: int = 640
    height: int = 480
    #: the unified model's mirror parameter; 0 for a pinhole camera
    xi: float = 0.0

    @property
    def model(self) -> str:
        return "pinhole" if self.xi == 0.0 else "unified"

    def projection_depth(self, points_c: ArrayLike) -> Array:
        """The denominator of the projection: Z (pinhole) or Z + xi ||X|| (unified); a point is seen when > 0."""
        points_c = np.asarray(points_c, dtype=float)
        if self.xi == 0.0:
            return points_c[..., 2]
        return points_c[..., 2] + self.xi * norms(points_c)

    def project_normalized(self, points_c: ArrayLike) -> Array:
        """(..., 2) normalised image coordinates of (..., 3) camera-frame points (NaN where not seen)."""
        points_c = np.asarray(points_c, dtype=float)
        depth = self.projection_depth(points_c)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where((depth > 0)[..., None], points_c[..., :2] / depth[..., None], np.nan)

    @property
    def K(self) -> Array:
        """The intrinsic matrix [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def vertical_fov(self) -> float:
        """Full vertical field of view in radians."""
        return 2.0 * float(np.arctan2(0.5 * self.height, self.fy))

    @property
    def aspect(self) -> float:
        return self.width / self.height

    def with_error(self, fx_scale: float = 1.0, fy_scale: float = 1.0,
                   cx_offset: float = 0.0, cy_offset: float = 0.0) -> "PinholeCamera":
        """The camera a controller believes in when calibration is off."""
        return replace(self, fx=self.fx * fx_scale, fy=self.fy * fy_scale,
                       cx=self.cx + cx_offset, cy=self.cy + cy_offset)

    def normalized_to_pixel(self, xy: ArrayLike) -> Array:
        """(N, 2) normalised coordinates -> (N, 2) pixels: u = cx + fx x, v = cy + fy y."""
        xy = np.asarray(xy, dtype=float)
        return xy * (self.fx, self.fy) + (self.cx, self.cy)

    def pixel_to_normalized(self, uv: ArrayLike) -> Array:
        """(N, 2) pixels -> (N, 2) normalised coordinates: x = (u - cx) / fx, y = (v - cy) / fy."""
        uv = np.asarray(uv, dtype=float)
        return (uv - (self.cx, self.cy)) / (self.fx, self.fy)

    def in_image(self, uv: ArrayLike) -> NDArray[np.bool_]:
        """Which pixels fall inside the image rectangle [0, width] x [0, height]."""
        uv = np.asarray(uv, dtype=float)
        return (uv[..., 0] >= 0.0) & (uv[..., 0] <= self.width) & (uv[..., 1] >= 0.0) & (uv[..., 1] <= self.height)

    def pixel_scaling(self, n_points: int) -> Array:
        """The (2N,) factors (fx, fy, fx, fy, ...) that turn L_x rows into pixel L rows."""
        return np.tile((self.fx, self.fy), n_points)


def norms(points: ArrayLike) -> Array:
    """||X|| of each of (..., 3) points, as ``np.linalg.norm(points, axis=-1)`` computes it, without its
    checks (a control step asks several times)."""
    points = np.asarray(points, dtype=float)
    return np.sqrt(np.add.reduce(points * points, axis=-1))


def transform_points(cMo: ArrayLike, points_o: ArrayLike) -> Array:
    """(N, 3) points in frame o -> (N, 3) points in frame c: X_c = cRo X_o + cto."""
    cMo = np.asarray(cMo, dtype=float)
    return np.asarray(points_o, dtype=float) @ cMo[:3, :3].T + cMo[:3, 3]


def project(points_c: ArrayLike) -> tuple[Array, Array]:
    """Perspective projection of (N, 3) camera-frame points: ((N, 2) normalised x, y; (N,) depths Z)."""
    points_c = np.asarray(points_c, dtype=float)
    Z = points_c[:, 2]
    return points_c[:, :2] / Z[:, None], Z


def project_points(camera: PinholeCamera, cMo: ArrayLike, points_o: ArrayLike) -> tuple[Array, NDArray[np.bool_]]:
    """Pixels of (N, 3) object-frame points seen from pose cMo, and which of them are seen.

    Points behind the camera (projection depth <= 0) get NaN pixels rather than a mirrored image.
    """
    points_c = transform_points(cMo, points_o)
    in_front = camera.projection_depth(points_c) > 0.0
    return camera.normalized_to_pixel(camera.project_normalized(points_c)), in_front
