"""What the two-view lessons add to a tab: the stereo rig's two images and rays, the epipolar lines
and epipole in the camera image, the homography's candidate motions as ghost cameras, the
triangulated points, and the readout under the image.

Everything drawn comes from ``vsdemo.views`` (``stereo_frame``, ``epipolar_view``,
``homography_candidates``, ``triangulation_view``, ``run_drawing``) through the tab's ``Run`` records;
this module picks colours and hands the pieces to the scene, the image and the markdown.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import viser

from .. import views
from ..robots.registry import rig_setup
from ..scenario import LESSON_VIEWS
from . import image_view, palette
from .scene import SceneView

if TYPE_CHECKING:
    from .run import Run

#: the ghost cameras of the homography candidates: the true motion, a visible impostor, a rejected one
CANDIDATE_COLORS = {"true": (152, 78, 163), "visible": (255, 127, 0), "rejected": (160, 160, 160)}
#: the epipole's mark in the camera image
EPIPOLE_COLOR = (255, 220, 90)


def right_camera_image(run: Run, f: int) -> np.ndarray | None:
    """The right camera's image on its frustum (a stereo run), or None."""
    if run.rig is None:
        return None
    camera = run.rig.true_rig.right
    return image_view.camera_view(camera.width, camera.height, None, run.right_track[f], run.track_front[f])


def stereo_rays(run: Run, f: int) -> np.ndarray | None:
    """(3, 2, 3) world segments: each camera centre to the point, and the baseline (the epipolar plane)."""
    return None if run.rig is None else run.stereo_frame(f).rays


def omega_z(run: Run, f: int) -> float:
    """The rotation about the optical axis commanded after frame f (the last applied one at the end)."""
    v = run.result.command
    return float(v[min(f, len(v) - 1), 5]) if len(v) else 0.0


def rig(scenario):  # type: ignore[no-untyped-def]
    """The nominal rig the scene draws both cameras of (a stereo lesson), else None."""
    setup = rig_setup(scenario)
    return None if setup is None else setup.rig


def has_readout(scenario) -> bool:  # type: ignore[no-untyped-def]
    """Does the lesson print a two-view readout under the image (a rig, or ``[lesson] show``)?"""
    return rig_setup(scenario) is not None or any(v in LESSON_VIEWS for v in scenario.lesson.show)


def scene_extras(runs: list[Run], frames: list[int]) -> tuple[list | None, list | None]:
    """(right camera images, rays) of each run at its frame for the scene: a rig's, else (None, None)."""
    if runs[0].rig is None:
        return None, None
    return ([right_camera_image(run, f) for run, f in zip(runs, frames)],
            [stereo_rays(run, f) for run, f in zip(runs, frames)])


def panel_image(runs: list[Run], frames: list[int], k: int, last: int) -> np.ndarray | None:
    """The panel's camera image when the lesson draws its own (a rig's two images), else None."""
    return stereo_image(runs, frames, k, last) if runs[0].rig is not None else None


def stereo_image(runs: list[Run], frames: list[int], k: int, last: int) -> np.ndarray:
    """The panel image of a stereo lesson: both images of every run, and the readout."""
    first = runs[0]
    comparing = len(runs) > 1
    traces = tuple(image_view.StereoTrace(run.label, run.stereo_frame(f), palette.RUN_COLORS[r] if comparing else None)
                   for r, (run, f) in enumerate(zip(runs, frames)) if run.rig is not None)
    readout = (f"iteration {k} / {last}    t = {k * first.result.dt:.2f} s",
               "||s - s*|| = " + "   ".join(f"{run.result.error_norm[f]:.3g} px" for run, f in zip(runs, frames)),
               "omega_z = " + "   ".join(f"{omega_z(run, f):+.4f} rad/s" for run, f in zip(runs, frames)))
    camera = first.scenario.camera
    return image_view.stereo_view(camera.width, camera.height, traces, readout)


def epipolar_marks(run: Run, f: int) -> tuple[tuple, tuple]:
    """The epipolar lines of the goal image's points in the current image, and the epipole, for a ViewFrame."""
    if "epipolar" not in run.scenario.lesson.show:
        return (), ()
    view = run.epipolar(f)
    lines = tuple((segment, palette.point_color(i), False) for i, segment in enumerate(view.lines_in_2))
    marks = ((view.epipole2, "epipole (goal camera)", EPIPOLE_COLOR),) if view.epipole2 is not None else ()
    return lines, marks


def show(text: viser.GuiMarkdownHandle, scene: SceneView, run: Run, f: int) -> None:
    """The readout under the image at frame f of the first run, the ghost cameras and the triangulated points."""
    show_ = run.scenario.lesson.show
    scenario = run.scenario
    texts = []
    if run.rig is not None:
        texts.append("**Stereo rig.** " + run.stereo_frame(f).readout)
    if "epipolar" in show_:
        texts.append("**Goal view (1) and current view (2).** " + run.epipolar(f).readout)
    if "triangulation" in show_:
        found = views.triangulation_view(scenario.camera, scenario.cdMo, run.result.cMo[f], run.target.points)
        scene.show_triangulation(found.points_w, found.rays)
        texts.append("**Triangulation.** " + found.readout)
    if "homography" in show_:
        candidates = views.homography_candidates(scenario.camera, scenario.cdMo, run.result.cMo[f],
                                                 run.target.points)
        ghosts = []
        for ghost in candidates.candidates:
            kind = "true" if ghost.is_true else ("visible" if ghost.visible else "rejected")
            ghosts.append((ghost.wMc, CANDIDATE_COLORS[kind], ghost.label))
        scene.show_ghosts(ghosts)
        texts.append("**Homography from the goal view to the current view.** " + candidates.readout)
    else:
        scene.show_ghosts([])
    if texts:
        text.content = "\n\n".join(texts)
