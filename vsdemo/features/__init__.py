"""Visual features: for each family, its value and its interaction matrix.

- ``points.py``: image points, normalised (x, y) or in pixels (u, v)
- ``pose.py``: 3D features: theta-u, translations cdtc / cto, 3D points, log Z
- ``base.py``: the Feature interface, the Observation features are computed from,
  and the Task that stacks features.
"""

from .base import Feature, Observation, Task, observe
from .points import ImagePoints, OriginPoint, PixelPoints, point_interaction
from .pose import LogDepth, Points3D, ThetaU, Translation, point3d_interaction, thetau_interaction

__all__ = [
    "Feature", "Observation", "Task", "observe",
    "ImagePoints", "OriginPoint", "PixelPoints", "point_interaction",
    "LogDepth", "Points3D", "ThetaU", "Translation", "point3d_interaction", "thetau_interaction",
]
