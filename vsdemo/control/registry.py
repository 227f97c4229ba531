"""The laws a scenario names with ``control.law``: each one's words and the task it regulates.

Every single-camera law of vsdemo is the same proportional law, ``q_dot = -lambda (L-hat J)^+ e``
(``laws.py``), on a different task e = s - s*: IBVS regulates image features (the feature type
``features.type`` names, built by its entry of ``features/registry.py``), PBVS the pose of the camera,
2.5D an image point, its log depth and a rotation. A law is therefore one entry here: its name (the
value of ``control.law``), its words for the page, and how it builds its task from a scenario. The table
of scenario keys takes its choices from ``LAW_KINDS`` (``scenario_keys.py``), the builder its task
(``sim/build.py``), the app its labels (``app/panel.py``). README, "Extending vsdemo": a law selectable
from a file.

The stereo study's seven laws are the ``control.law`` values of ``camera.model = "stereo"``; they are the
study's own (``vsdemo/stereo.py``).

>>> [kind.label for kind in LAW_KINDS.values()]
['IBVS', 'PBVS', '2.5D']
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable

from ..features import LogDepth, OriginPoint, Task, ThetaU, Translation
from ..features.homography_hybrid import hybrid_features
from ..features.pose import rotation_feature
from ..features.registry import BuildContext, feature_type

if TYPE_CHECKING:
    from ..scenario import Scenario
    from ..targets import Target


@dataclass(frozen=True)
class LawKind:
    """One law: its ``control.law`` value, its words, and its task."""

    name: str
    #: its short name, in legends and run labels ("PBVS")
    label: str
    #: its name in the Setup folder's picker ("PBVS (position-based)")
    title: str
    #: (scenario, target) -> the task the law regulates
    build_task: Callable[["Scenario", "Target"], Task]
    #: the features it regulates, in words, for a law that has its own (None: the feature type's, IBVS)
    regulates: str | None = None
    #: True when the L-hat choice (``control.interaction``) is part of the law: a run is then labelled with it
    estimates_interaction: bool = False


def _ibvs_task(scenario: "Scenario", target: "Target") -> Task:
    """The image features of ``features.type``, built by its registry entry."""
    context = BuildContext(target=target, camera=scenario.camera, cdMo=scenario.cdMo,
                           believed=None if scenario.calibration.is_exact else scenario.believed_camera,
                           points=scenario.task_points)
    return Task(feature_type(scenario.features).build(context))


def _pbvs_task(scenario: "Scenario", target: "Target") -> Task:
    """The camera's translation and rotation errors of ``control.pbvs_translation`` / ``pbvs_rotation``."""
    control = scenario.control
    return Task([Translation(control.pbvs_translation), rotation_feature(control.pbvs_rotation)])


def _hybrid_task(scenario: "Scenario", target: "Target") -> Task:
    """2.5D: an image point, its log depth and theta-u of cdRc; measured by the homography from the goal
    image (``measurement.pose = "goal_homography"``), the notes' hybrid scheme
    (``features/homography_hybrid.py``)."""
    control = scenario.control
    if scenario.measurement.pose != "goal_homography":
        return Task([OriginPoint(), LogDepth(), ThetaU("cdRc")])
    return Task(hybrid_features(target.points, scenario.camera,
                                None if scenario.calibration.is_exact else scenario.believed_camera,
                                scenario.cdMo, point=control.hybrid_point - 1, rotation=control.hybrid_rotation,
                                desired_depth=control.hybrid_desired_depth, as_printed=control.as_printed))


#: the laws, by their ``control.law`` value, in the order the page offers them
LAW_KINDS: dict[str, LawKind] = {kind.name: kind for kind in (
    LawKind("ibvs", "IBVS", "IBVS (image-based)", _ibvs_task, estimates_interaction=True),
    LawKind("pbvs", "PBVS", "PBVS (position-based)", _pbvs_task, regulates="pose error c*tc, θu (PBVS)"),
    LawKind("2.5d", "2.5D", "2.5D (hybrid)", _hybrid_task, regulates="2.5D: image point, log depth, θu"),
)}


def law_kind(name: str) -> LawKind:
    """The law ``control.law = name`` names (a loaded scenario's law is always one)."""
    return LAW_KINDS[name]
