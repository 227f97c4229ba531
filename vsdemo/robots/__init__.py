"""Platforms: what turns the law's camera twist into motion.

For now the free-flying camera (``free_camera.py``); pan-tilt, SCARA and a
6-dof arm come with their lessons.
"""

from .free_camera import FreeFlyingCamera

__all__ = ["FreeFlyingCamera"]
