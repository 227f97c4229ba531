"""What a recorded run looks like, computed once per run: where its camera(s) and its target are in the
world, the path drawn, and the image trajectories of the tracked points.

``run_drawing(scenario, result, target)`` is what the app's ``Run`` keeps. A single camera's run is
drawn from its poses; a stereo rig's from its measured pixel pairs and both true cameras
(``two_views.stereo_run_drawing``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry import inverse
from ..targets import Target
from .overlays import project_track, tracked_points
from .poses import moving_part, scene_poses

Array = np.ndarray


@dataclass(frozen=True, eq=False)
class RunDrawing:
    """A run's geometry for the drawing.

    ``wMc`` (K+1, 4, 4) the camera whose frustum is drawn (a rig's left camera), ``wMo`` the target;
    ``path`` (K+1, 3) what moves (the camera, the target before a fixed camera, a rig's centre); ``track``
    (K+1, P, 2) pixels and ``track_front`` (K+1, P) of the tracked points in that camera's image,
    ``desired_track`` (P, 2) at the goal; for a rig also ``right_track`` (its right image), ``lMr`` (the
    right camera in the left one's frame) and ``cameras`` (wMl, wMr); else None. A run whose target moves
    on its own (``Result.tracking``) is drawn in the target's start frame (``poses.scene_poses``):
    ``wMo`` moves, ``target_path`` (K+1, 3) is the path of its tracked points' centre and ``goal``
    (K+1, 4, 4) the goal camera riding with it; else both None.
    """

    wMc: Array
    wMo: Array
    path: Array
    track: Array
    track_front: Array
    desired_track: Array
    right_track: Array | None = None
    lMr: Array | None = None
    cameras: tuple[Array, Array] | None = None
    #: can the core render this run's camera image (one camera)? Else ``why_not_rendered`` says why
    renders: bool = True
    why_not_rendered: str = ""
    target_path: Array | None = None
    goal: Array | None = None


def run_drawing(scenario, result, target: Target) -> RunDrawing:  # type: ignore[no-untyped-def]
    """The geometry the app draws of ``result``, a run of ``scenario`` with the built ``target``.

    >>> import vsdemo
    >>> from vsdemo.lessons import load_lesson
    >>> s = load_lesson("ibvs-four-points").with_overrides({"control.max_iterations": 3})
    >>> drawing = run_drawing(s, vsdemo.simulate(s), s.target.build())
    >>> drawing.track.shape, drawing.path.shape
    ((4, 4, 2), (4, 3))
    """
    if "stereo" in result.sections:  # a rig's run: its two cameras and its measured pixel pairs
        from .two_views import stereo_run_drawing

        return stereo_run_drawing(result)
    wMc, wMo = scene_poses(result)
    tracked = tracked_points(target)
    track, track_front = project_track(scenario.camera, result.cMo, tracked)
    desired_track = project_track(scenario.camera, scenario.cdMo[None], tracked)[0][0]
    target_path = goal = None
    if result.tracking:  # the camera follows the target through the scene, the goal camera rides with it
        target_path = wMo[:, :3, :3] @ tracked.mean(axis=0) + wMo[:, :3, 3]
        goal = wMo @ inverse(scenario.cdMo)
    return RunDrawing(wMc=wMc, wMo=wMo, path=moving_part(wMc, wMo, result.moving)[:, :3, 3].copy(), track=track,
                      track_front=track_front, desired_track=desired_track, target_path=target_path, goal=goal)
