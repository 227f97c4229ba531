"""The "Display" folder: the 3D view framed again from a chosen side or riding behind the camera; projector mode.

"Viewpoint" picks where "Reset view" looks from (``vsdemo.views.VIEWPOINTS``:
the whole run, behind the start camera, from above, from the side; a robot's
whole run is seen upright, ``vsdemo.views.robots.robot_viewpoint``); a new
lesson opens on the whole run. "Follow the camera" keeps the 3D view behind
the current camera during playback and scrubbing. "Projector mode" makes the
page readable from the back of a room: its text, the 3D labels and the plots'
axes larger, the side panels wider. This folder holds widgets: each sends its
event (``tab_state``: ``ResetView``, ``SetFollow``, ``SetProjector``) to the
tab's ``dispatch``; the session computes the viewpoints from the core.
"""

from __future__ import annotations

from typing import Callable

import viser

from ..views import VIEWPOINTS
from .page_script import PROJECTOR_LABEL
from .tab_state import Event, ResetView, SetFollow, SetProjector


class ViewFolder:
    """The widgets; their callbacks send events to ``dispatch``."""

    def __init__(self, gui: viser.GuiApi, dispatch: Callable[[Event], object]):
        with gui.add_folder("Display", expand_by_default=False):
            self.viewpoint = gui.add_dropdown("Viewpoint", tuple(VIEWPOINTS.values()),
                                              initial_value=VIEWPOINTS["whole"],
                                              hint="Where Reset view looks from")
            self.reset = gui.add_button("Reset view", icon=viser.Icon.FOCUS_CENTERED,
                                        hint="Frame the start, the goal, the path and the target again")
            self.follow = gui.add_checkbox("Follow the camera", False,
                                           hint="Keep the 3D view behind the current camera as it moves")
            self.projector = gui.add_checkbox(PROJECTOR_LABEL, False,
                                              hint="Larger text, labels and plot axes, for a classroom")

        @self.reset.on_click
        def _(_: viser.GuiEvent) -> None:
            dispatch(ResetView(self.preset))

        @self.viewpoint.on_update
        def _(_: viser.GuiEvent) -> None:
            dispatch(ResetView(self.preset))

        @self.follow.on_update
        def _(_: viser.GuiEvent) -> None:
            dispatch(SetFollow(bool(self.follow.value)))

        @self.projector.on_update
        def _(_: viser.GuiEvent) -> None:
            dispatch(SetProjector(bool(self.projector.value)))

    @property
    def preset(self) -> str:
        """The viewpoint picked, by name (a value that is not one of the options: the whole run)."""
        return next((name for name, words in VIEWPOINTS.items() if words == self.viewpoint.value), "whole")
