"""The colours of the page, shared by the 3D view, the camera image and the plots.

A feature point keeps one colour everywhere: its sphere on the target, its dot,
cross and trajectory in the image. The two runs of a comparison are told apart
by the colours of ``RUN_COLORS`` (up to four); velocity components by ``VELOCITY_COLORS``; a robot's joints by
``JOINT_COLORS`` (its command and its joint positions alike).
"""

from __future__ import annotations

from ..views.plots import BACK, JOINT_LIMIT, LEAVES, SECONDARY_OFF, SECONDARY_ON

RGB = tuple[int, int, int]

#: one colour per target point (cycled for more points): red, blue, green, purple, orange, teal, brown, pink
POINT_COLORS: tuple[RGB, ...] = (
    (228, 26, 28), (55, 126, 184), (77, 175, 74), (152, 78, 163),
    (255, 127, 0), (0, 150, 150), (166, 86, 40), (247, 129, 191),
)
#: the run being shown, and the second, third and fourth runs of a comparison (blue, orange, purple, teal)
RUN_COLORS: tuple[RGB, ...] = ((30, 90, 200), (235, 120, 0), (150, 50, 170), (0, 140, 130))
CURRENT_CAMERA: RGB = (30, 90, 200)
GOAL_CAMERA: RGB = (40, 170, 70)
START_CAMERA: RGB = (120, 120, 120)
PLATE: RGB = (235, 235, 225)
#: solid targets (sphere, cylinder), outlines of flat ones, a cylinder's axis
BODY: RGB = (176, 186, 204)
OUTLINE: RGB = (90, 90, 90)
LINE_AXIS: RGB = (120, 120, 120)
#: the image of the target in the camera view: plate fill, and the body of a solid target
IMAGE_BODY: RGB = (150, 160, 180)
IMAGE_BACKGROUND: RGB = (60, 60, 66)
IMAGE_BORDER: RGB = (250, 250, 250)
#: the x, y, z components of a twist (red, green, blue as a frame's axes), in the translation and the rotation
#: plot alike; all six colour a robot's joints
VELOCITY_COLORS: tuple[RGB, ...] = ((228, 26, 28), (77, 175, 74), (55, 126, 184),
                                    (255, 127, 0), (152, 78, 163), (0, 150, 150))
#: one colour per robot joint, in the command plot and the joint plot alike (the velocity hues, then two more)
JOINT_COLORS: tuple[RGB, ...] = VELOCITY_COLORS + ((166, 86, 40), (247, 129, 191))
#: the robot of a comparison's second run: drawn see-through in the second run's colour
COMPARED_ROBOT_OPACITY = 0.45
#: a planned reference: the planned camera path in 3D and its ghost camera (the image tracks are dashed in the
#: point colours)
PLANNED: RGB = (170, 60, 200)
#: a moving target's own path in 3D
TARGET_PATH: RGB = (120, 100, 60)
#: the goal's virtual link: translation arrows and rotation axes (a compared run's in its run colour)
LINK_TRANSLATION: RGB = (220, 0, 130)
LINK_ROTATION: RGB = (0, 150, 210)
#: the run shown before the last change of a setting: its path in 3D and its error, faded
GHOST_RUN: RGB = (150, 150, 150)
SEVERITY_COLORS = {"ok": "#1e7d32", "warning": "#b26a00", "failure": "#c62828", "error": "#c62828"}


def point_color(i: int) -> RGB:
    return POINT_COLORS[i % len(POINT_COLORS)]


def run_color(r: int) -> RGB:
    """The colour of run r of a comparison (cycled past the fourth)."""
    return RUN_COLORS[r % len(RUN_COLORS)]


def joint_color(i: int) -> RGB:
    return JOINT_COLORS[i % len(JOINT_COLORS)]


def css(rgb: RGB) -> str:
    """``(228, 26, 28)`` -> ``"rgb(228, 26, 28)"`` for uPlot and HTML."""
    return "rgb({}, {}, {})".format(*rgb)


#: the error plot's event markers, by kind (``vsdemo.views.plots.run_events``): leaving the image in red,
#: back in it in green, the secondary task in purple, a joint limit in black
EVENT_COLORS: dict[str, RGB] = {LEAVES: (220, 30, 30), BACK: (30, 160, 60), SECONDARY_ON: (150, 50, 170),
                                SECONDARY_OFF: (150, 50, 170), JOINT_LIMIT: (20, 20, 20)}

