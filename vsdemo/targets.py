"""Targets: what the camera looks at, as 3D points in the object frame.

The object frame is the world frame of the simulation: the target does not
move, the camera does (``wMc = inverse(cMo)``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Target:
    """A rigid target: its kind (for drawing and lesson text) and its (N, 3) points in the object frame."""

    kind: str
    points: Array
    size: float | None = None

    @property
    def n_points(self) -> int:
        return int(self.points.shape[0])

    @property
    def is_planar(self) -> bool:
        """True when all points lie in one plane (rank of the centred point cloud below 3)."""
        centred = self.points - self.points.mean(axis=0)
        return bool(np.linalg.matrix_rank(centred, tol=1e-9) < 3)


def square(size: float) -> Target:
    """A square of side ``size`` (m), centred on the object origin, in the object's z = 0 plane.

    Corners are listed counter-clockwise seen from +z, starting at (-s/2, -s/2),
    as in ViSP's four-point IBVS tutorial.

    >>> square(0.2).points
    array([[-0.1, -0.1,  0. ],
           [ 0.1, -0.1,  0. ],
           [ 0.1,  0.1,  0. ],
           [-0.1,  0.1,  0. ]])
    """
    h = 0.5 * float(size)
    points = np.array([[-h, -h, 0.0], [h, -h, 0.0], [h, h, 0.0], [-h, h, 0.0]])
    return Target(kind="square", points=points, size=float(size))


def point_cloud(points: ArrayLike) -> Target:
    """Any rigid set of 3D points (m) given in the object frame."""
    return Target(kind="points", points=np.array(points, dtype=float).reshape(-1, 3))
