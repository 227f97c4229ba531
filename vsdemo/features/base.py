"""What every visual feature shares: the observation it is computed from, its
interface, and the task that stacks several features into one vector.

A feature (ViSP's ``vpBasicFeature``, course 001 "The interaction matrix") is

- a value ``s = value(obs)`` computed from what the camera observes,
- the 3D parameters its interaction matrix needs, ``p = params(obs)`` (the
  depths Z for image points, nothing for theta-u...),
- its analytic interaction matrix ``L = interaction(s, p)`` with ``ds/dt = L v``
  for a camera twist ``v`` expressed in the camera frame,
- the error to a desired value, ``error(s, s_star)`` (``s - s*`` unless a
  feature lives on a circle).

Splitting ``L(s, p)`` this way is what lets a control law build its estimate
``L-hat`` from the current or the desired features and from true, desired or
constant depths (course 001, "Choice of L-hat").
"""

from __future__ import annotations

from typing import Protocol, Sequence

import numpy as np
from numpy.typing import NDArray

from ..camera import PinholeCamera

Array = NDArray[np.float64]


class Observation:
    """What the controller knows at one pose.

    ``xy`` and ``origin_xy`` are normalised image coordinates as the controller
    measures them: pixels from the true camera (plus noise), converted back with
    the camera the controller believes in. ``points_c`` and the poses are the
    true 3D geometry that 3D features and true depths use.

    A plain class with slots rather than a dataclass: one is built at every
    control step, and a frozen dataclass costs microseconds to construct.
    """

    __slots__ = ("cMo", "cdMo", "points_c", "xy", "_origin_xy", "estimated_cMo", "lost")

    def __init__(self, cMo: Array, cdMo: Array, points_c: Array, xy: Array, origin_xy: Array | None = None):
        self.cMo = cMo  # (4, 4) true pose of the object in the camera frame
        self.cdMo = cdMo  # (4, 4) goal pose
        self.points_c = points_c  # (N, 3) true target points in the camera frame
        self.xy = xy  # (N, 2) measured normalised coordinates of the target points
        self._origin_xy = origin_xy
        self.estimated_cMo: Array | None = None  # the pose estimated from the image, when the scenario asks
        self.lost: str | None = None  # why the measurement failed (a dot not found, a pose not computable)

    @property
    def pose(self) -> Array:
        """The pose 3D features use: the estimated one when there is one, else the true one."""
        return self.cMo if self.estimated_cMo is None else self.estimated_cMo

    @property
    def origin_xy(self) -> Array:
        """(2,) measured normalised coordinates of the object origin (computed when first asked for)."""
        if self._origin_xy is None:
            t = self.cMo[:3, 3]
            self._origin_xy = t[:2] / t[2]
        return self._origin_xy


class Feature(Protocol):
    """The interface every feature family implements (see the module docstring)."""

    #: one short label per component, e.g. ("x1", "y1", ...), for plots and JSON
    labels: tuple[str, ...]
    # optional ``units``: the unit of each component ("px", "m", "rad"); a feature without it is
    # dimensionless ("" each: normalised image coordinates, ratios, logarithms)
    #: True when the value is measured in the image (pixel noise and calibration error apply)
    uses_image: bool
    #: True when ``params`` are depths Z that a law may replace by desired or constant ones
    params_are_depths: bool

    def value(self, obs: Observation) -> Array: ...

    def params(self, obs: Observation) -> Array: ...

    def interaction(self, s: Array, params: Array) -> Array: ...

    def error(self, s: Array, s_star: Array) -> Array: ...


def units_by_name(labels: tuple[str, ...], units: dict[str, str]) -> tuple[str, ...]:
    """The unit of each component labelled ``labels``, by the label's name without its number (``units``:
    name -> unit; "" for a name it does not hold).

    >>> units_by_name(("rho1", "theta1"), {"theta": "rad"})
    ('', 'rad')
    """
    return tuple(units.get(label.rstrip("0123456789"), "") for label in labels)


class Task:
    """A stack of features: ``s = (s_1, ..., s_n)``, ``L = [L_1; ...; L_n]`` (ViSP's vpServo)."""

    def __init__(self, features: Sequence[Feature]):
        if not features:
            raise ValueError("a task needs at least one feature")
        self.features = tuple(features)
        self.labels = tuple(label for f in self.features for label in f.labels)
        self.dim = len(self.labels)
        #: the unit of each component of s and e (the features' ``units``; "" for a dimensionless one)
        self.units = tuple(unit for f in self.features for unit in getattr(f, "units", ("",) * len(f.labels)))
        #: the features' own names joined, when every feature names itself (the hybrid scheme's, whose error is
        #: not the one its ``features.type`` describes), else None: the plots then name the features.type
        names = [getattr(f, "name", None) for f in self.features]
        self.name = ", ".join(names) if all(isinstance(n, str) for n in names) else None
        self.uses_image = any(f.uses_image for f in self.features)
        self.has_depths = any(f.params_are_depths for f in self.features)
        #: the rank of L by design when a feature declares it (a sphere's ellipse: 3), else None (full rank);
        #: a stack keeps each feature's declared rank and counts the rows of the others
        declared = [getattr(f, "rank", None) for f in self.features]
        if all(r is None for r in declared):
            self.rank = None
        elif len(self.features) == 1:
            self.rank = declared[0]
        else:
            self.rank = min(6, sum(len(f.labels) if r is None else r for f, r in zip(self.features, declared)))
        #: the rank of L(s*) when it is deficient by construction at the goal (a circle seen centred and
        #: parallel: 3), which a law inverting L(s*) throughout uses instead of ``rank``; else None
        goal = [getattr(f, "goal_rank", None) for f in self.features]
        self.goal_rank = None if all(g is None for g in goal) else min(6, sum(
            (g if g is not None else (r if r is not None else len(f.labels)))
            for f, g, r in zip(self.features, goal, declared)))
        sizes = [len(f.labels) for f in self.features]
        self._slices = [slice(a, a + n) for a, n in zip(np.cumsum([0] + sizes[:-1]), sizes)]
        self._single = self.features[0] if len(self.features) == 1 else None
        #: False when a feature regulates a function f(s) of what it measures (the stereo laws): the law's
        #: error is then ``law_error`` = f(s) - f(s*), and ``error`` = s - s* is what is recorded
        self.regulates_measurement = not any(hasattr(f, "law_error") for f in self.features)
        self._series = [f for f in self.features if hasattr(f, "series")]
        #: True when a feature reports named figures at each measurement (``series``)
        self.has_series = bool(self._series)

    def value(self, obs: Observation) -> Array:
        if self._single is not None:
            return self._single.value(obs)
        return np.concatenate([f.value(obs) for f in self.features])

    def params(self, obs: Observation) -> list[Array]:
        if self._single is not None:
            return [self._single.params(obs)]
        return [f.params(obs) for f in self.features]

    def interaction(self, s: Array, params: list[Array]) -> Array:
        if self._single is not None:
            return self._single.interaction(s, params[0])
        return np.vstack([f.interaction(s[sl], p) for f, sl, p in zip(self.features, self._slices, params)])

    def error(self, s: Array, s_star: Array) -> Array:
        if self._single is not None:
            return self._single.error(s, s_star)
        return np.concatenate([f.error(s[sl], s_star[sl]) for f, sl in zip(self.features, self._slices)])

    def law_error(self, s: Array, s_star: Array) -> Array:
        """The error the law drives to zero, whose rows the interaction matrix has: ``error`` unless a
        feature regulates f(s), then its f(s) - f(s*)."""
        if self.regulates_measurement:
            return self.error(s, s_star)
        return np.concatenate([(f.law_error if hasattr(f, "law_error") else f.error)(s[sl], s_star[sl])
                               for f, sl in zip(self.features, self._slices)])

    def series(self, s: Array) -> dict[str, float]:
        """Named figures the features report at each measurement (the stereo laws' disparity depth z-hat)."""
        out: dict[str, float] = {}
        for f in self._series:
            out.update(f.series(s[self._slices[self.features.index(f)]]))
        return out


def observe(cMo: Array, cdMo: Array, points_o: Array, camera: PinholeCamera,
            believed: PinholeCamera | None = None, pixel_noise: Array | None = None) -> Observation:
    """The observation at pose ``cMo``: true 3D points and measured image coordinates.

    ``believed`` is the camera model the controller uses to turn pixels into
    normalised coordinates (the true one when calibration is perfect);
    ``pixel_noise`` is an (N + 1, 2) array added to the pixels of the N target
    points and of the object origin.
    """
    return observe_points(cMo, cdMo, points_o @ cMo[:3, :3].T + cMo[:3, 3], camera, believed, pixel_noise)


def observe_points(cMo: Array, cdMo: Array, points_c: Array, camera: PinholeCamera,
                   believed: PinholeCamera | None = None, pixel_noise: Array | None = None) -> Observation:
    """``observe`` given the target points in the camera frame, ``points_c`` (N, 3) (a sensor transforms
    them at once from homogeneous coordinates)."""
    origin = None  # the object origin's image: a pinhole camera's observation computes it when asked
    if camera.xi == 0.0:
        xy = points_c[:, :2] / points_c[:, 2:3]
    else:  # the unified model: the points and the origin in one projection
        projected = camera.project_normalized(np.vstack([points_c, cMo[:3, 3]]))
        xy, origin = projected[:-1], projected[-1]
    if believed is None and pixel_noise is None:
        return Observation(cMo, cdMo, points_c, xy, origin)
    believed = camera if believed is None else believed
    if origin is None:
        origin = camera.project_normalized(cMo[:3, 3])
    uv = np.vstack([xy, origin]) * (camera.fx, camera.fy) + (camera.cx, camera.cy)
    if pixel_noise is not None:
        uv = uv + pixel_noise
    measured = (uv - (believed.cx, believed.cy)) / (believed.fx, believed.fy)
    return Observation(cMo, cdMo, points_c, measured[:-1], measured[-1])
