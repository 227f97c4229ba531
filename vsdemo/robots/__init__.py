"""Platforms: what turns the law's command into motion (``base.py`` says what a platform is).

- ``free_camera.py``: the free-flying camera (command: the camera twist);
- ``end_effector.py``: a free-flying flange carrying the camera or a stereo rig
  (eye-in-hand), or carrying the target in front of a fixed camera (eye-to-hand).

Pan-tilt, SCARA and arms come with their lessons; ``registry.py`` holds the platform
kinds a scenario selects (and the moving-target wrapper): what builds a run's platform.
"""

from .base import Platform
from .end_effector import CameraOnEndEffector, TargetOnEndEffector
from .free_camera import FreeFlyingCamera

__all__ = ["CameraOnEndEffector", "FreeFlyingCamera", "Platform", "TargetOnEndEffector"]
