"""Sweeps: many starts of one scenario, as a table and a basin map (``vsdemo sweep``).

A sweep varies one or more numeric scenario keys on a grid, or draws seeded
random start poses, runs the scenario from every start, and keeps one row
per start: the varied values, ``stop_reason``, ``iterations``,
``final_error_norm``, ``final_translation_error`` (m),
``final_rotation_error_deg``, ``path_length`` (m, the camera origin's path),
``local_minimum`` and ``final_speed`` (||v|| of the last twist).

- **Keys.** ``control.gain``, ``goal.cdMo[2]``: a scenario key as in ``--set``,
  or an element of a list key by its index; ``start.cMo[5]`` is the rotation
  about the optical axis (deg), ``start.cMo[2]`` the distance along it (m).
  A column of the table is named by its key as written.
- **Grid.** ``Axis("start.cMo[5]", -180, 180, 73)``: COUNT values from START
  to STOP, ends included; several axes make their product, the first one
  varying slowest.
- **Random starts.** ``random_start`` (below): the camera 0.5 to 1.5 m from
  the target's origin, in a direction up to 70 degrees from the plate's normal
  (on its -z side, where the goals of the lessons look from), aimed at a point
  within 5 cm of the origin, with any roll about its optical axis; the six
  numbers are rounded to 4 decimals (m, deg), so that a row's start, as
  printed, reruns exactly with ``vsdemo run --set start.cMo=[...]``. The
  columns are then ``start.cMo[0]`` ... ``start.cMo[5]``; the row number is
  the draw's number, the same draws as ``vsdemo find-local-minimum``.
- **How the starts run.** The varied keys that are not ``start.cMo`` split the
  rows into groups, one scenario each (validated as ``--set`` would); each
  group's starts run in chunks of ``chunk`` through ``simulate_batch``
  (``sim/batch.py``), or, for a scenario it does not run (it says which
  setting), through ``vsdemo.simulate`` one start at a time. A start pose from
  which a target point is behind the camera is a row that stopped
  ``behind_camera`` at iteration 0. The chunks are the same in process and on
  a Dask cluster (``client``), so both give the same table.
- **The map** (``draw_basin``, a grid of one or two keys): one cell per start pose in its outcome's colour,
  for a student to read alone: the axes in words with their units (``KEY_WORDS``), the legend with the
  share of the cells of each outcome that occurs, a star at the scenario's own values of the varied keys
  (the lesson's start) when they are on the map, and the two ends of a full turn drawn once when they are
  one pose (``ends_are_one_pose``: why they may still have two outcomes, which the map says instead of
  picking one).
"""

from __future__ import annotations

import csv
import itertools
import math
import re
import sys
import textwrap
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence, TextIO

import numpy as np

from .camera import transform_points
from .geometry import inverse, pose_from_vector, pose_to_vector
from .limits import MIN_DEPTH
from .robots.registry import platform_kind
from .scenario import Scenario, ScenarioError, load_scenario
from .sim.batch import DEFAULT_CHUNK, STOP_REASONS, batch_refusal, pose_error, simulate_batch

#: a grid larger than this needs ``confirm_large`` (``vsdemo sweep --yes``)
MAX_ROWS = 10**7
#: the table's columns after the varied values
RESULT_COLUMNS = ("stop_reason", "iterations", "final_error_norm", "final_translation_error",
                  "final_rotation_error_deg", "path_length", "local_minimum", "final_speed")
#: what a row ended in, for the map: its stop reason, or "local_minimum"; label and colour of each
OUTCOMES: dict[str, tuple[str, str]] = {
    "converged": ("converged", "#2e7d32"),
    "local_minimum": ("local minimum", "#8e24aa"),
    "max_iterations": ("max iterations", "#f9a825"),
    "diverged": ("diverged", "#c62828"),
    "behind_camera": ("target behind the camera", "#4e342e"),
    "singular": ("singular L", "#1565c0"),
    "out_of_view": ("out of view", "#ef6c00"),
    "features_lost": ("features lost", "#00838f"),
    "joint_limit": ("joint limit", "#ad1457"),
}
#: the six elements of a pose key (``start.cMo``, ``goal.cdMo``: the target's pose in the camera frame,
#: [tx, ty, tz] in m and the theta-u vector in deg), in words and with their units; a theta-u element is a
#: rotation about that camera axis only while the other two are 0, so the words name the component too
_POSE_ELEMENTS = (("x of the target in the camera frame", "m"), ("y of the target in the camera frame", "m"),
                  ("distance z of the target in the camera frame", "m"),
                  ("rotation about the camera's x axis, θu_x", "deg"),
                  ("rotation about the camera's y axis, θu_y", "deg"),
                  ("roll about the optical axis, θu_z", "deg"))
#: what a key a sweep varies means, in words for a map's axis, and its unit (README, "Scenario reference"):
#: the one table of them; a key not here is shown as written, with no unit
KEY_WORDS: dict[str, tuple[str, str]] = {
    **{f"start.cMo[{i}]": (f"start {words}", unit) for i, (words, unit) in enumerate(_POSE_ELEMENTS)},
    **{f"goal.cdMo[{i}]": (f"goal {words}", unit) for i, (words, unit) in enumerate(_POSE_ELEMENTS)},
    "control.gain": ("gain λ", "1/s"),
    "control.dt": ("control period dt", "s"),
    "control.depth_value": ("constant depth Z of L-hat", "m"),
    "control.mu": ("decay rate μ of the continuous sequencing", "1/s"),
    "control.max_linear_speed": ("linear speed limit", "m/s"),
    "control.max_angular_speed_deg": ("angular speed limit", "deg/s"),
    "target.size": ("side of the square target", "m"),
    "noise.pixel_sigma": ("image noise σ", "px"),
    "calibration.cx_offset": ("error of the believed principal point, cx", "px"),
    "calibration.cy_offset": ("error of the believed principal point, cy", "px"),
    "camera.fx": ("focal length fx", "px"), "camera.fy": ("focal length fy", "px"),
    "camera.cx": ("principal point cx", "px"), "camera.cy": ("principal point cy", "px"),
}
#: the pose keys whose elements 3 to 5 are a theta-u vector (deg)
POSE_KEYS = ("start.cMo", "goal.cdMo")
_KEY = re.compile(r"^([A-Za-z_][\w]*(?:\.[A-Za-z_][\w]*)+)(?:\[(\d+)\])?$")


class SweepError(ValueError):
    """Invalid sweep input: ``str(error)`` is the one-line message for the user."""


class ClusterUnavailable(RuntimeError):
    """The Dask cluster cannot be reached or started (one line)."""


@dataclass(frozen=True)
class Axis:
    """One varied key: ``count`` values from ``start`` to ``stop``, ends included.

    >>> Axis("start.cMo[5]", -180, 180, 5).values
    (-180.0, -90.0, 0.0, 90.0, 180.0)
    >>> Axis("start.cMo[5]", -180, 180, 5).unit, Axis("control.gain", 0.1, 1, 10).label
    ('deg', 'control.gain (1/s)')
    >>> Axis("start.cMo[2]", 0.5, 1.5, 3).words
    'start distance z of the target in the camera frame (m)'
    """

    key: str
    start: float
    stop: float
    count: int

    def __post_init__(self) -> None:
        if _KEY.match(self.key) is None:
            raise SweepError(f"--vary {self.key}: expected a key like control.gain or start.cMo[5]")
        if self.count < 1:
            raise SweepError(f"--vary {self.key}: COUNT = {self.count}: must be at least 1")
        if not (math.isfinite(self.start) and math.isfinite(self.stop)):
            raise SweepError(f"--vary {self.key}: START and STOP must be finite numbers")

    @property
    def dotted(self) -> str:
        """The scenario key without the index: ``start.cMo``."""
        return _KEY.match(self.key).group(1)  # type: ignore[union-attr]

    @property
    def index(self) -> int | None:
        found = _KEY.match(self.key).group(2)  # type: ignore[union-attr]
        return None if found is None else int(found)

    @property
    def values(self) -> tuple[float, ...]:
        return tuple(float(v) for v in np.linspace(self.start, self.stop, self.count))

    @property
    def unit(self) -> str:
        return KEY_WORDS.get(self.key, ("", ""))[1]

    @property
    def label(self) -> str:
        """The key as written, with its unit: what the table and the command line call it."""
        return f"{self.key} ({self.unit})" if self.unit else self.key

    @property
    def words(self) -> str:
        """What the key means, with its unit (``KEY_WORDS``), for a reader who does not know the keys; a key
        without words is its ``label``."""
        if self.key not in KEY_WORDS:
            return self.label
        words, unit = KEY_WORDS[self.key]
        return f"{words} ({unit})" if unit else words

    @property
    def is_angle(self) -> bool:
        """A theta-u element of a pose (deg)."""
        return self.dotted in POSE_KEYS and self.index in (3, 4, 5)


def parse_vary(text: str) -> Axis:
    """``"start.cMo[5]=-180:180:73"`` -> Axis.

    >>> parse_vary("control.gain=0.1:1.0:10")
    Axis(key='control.gain', start=0.1, stop=1.0, count=10)
    """
    key, sep, spec = text.partition("=")
    parts = spec.split(":")
    if not sep or len(parts) != 3:
        raise SweepError(f"--vary {text}: expected KEY=START:STOP:COUNT (start.cMo[5]=-180:180:73)")
    try:
        start, stop = float(parts[0]), float(parts[1])
    except ValueError:
        raise SweepError(f"--vary {text}: START and STOP must be numbers") from None
    try:
        count = int(parts[2])
    except ValueError:
        raise SweepError(f"--vary {text}: COUNT must be an integer") from None
    return Axis(key.strip(), start, stop, count)


def random_start(rng: np.random.Generator, max_tilt_deg: float = 70.0, distance: tuple[float, float] = (0.5, 1.5),
                 aim_offset: float = 0.05) -> np.ndarray:
    """A start pose cMo for a target lying in the object's z = 0 plane, seen from its -z side.

    The camera is placed ``distance`` metres from the object origin, in a
    direction up to ``max_tilt_deg`` away from the plate's normal; it looks at a
    point within ``aim_offset`` m of the origin, with any roll about its optical
    axis (the roll is what makes image-based control hard).
    """
    tilt = math.radians(rng.uniform(0.0, max_tilt_deg))
    azimuth = rng.uniform(-math.pi, math.pi)
    direction = np.array([math.sin(tilt) * math.cos(azimuth), math.sin(tilt) * math.sin(azimuth), -math.cos(tilt)])
    position = rng.uniform(*distance) * direction
    aim = np.append(rng.uniform(-aim_offset, aim_offset, size=2), 0.0)
    z = aim - position
    z /= np.linalg.norm(z)
    helper = np.array([0.0, 1.0, 0.0]) if abs(z[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    roll = rng.uniform(-math.pi, math.pi)
    x, y = math.cos(roll) * x + math.sin(roll) * y, -math.sin(roll) * x + math.cos(roll) * y
    oMc = np.eye(4)
    oMc[:3, :3] = np.column_stack([x, y, z])
    oMc[:3, 3] = position
    return inverse(oMc)


def start_vector(cMo: np.ndarray) -> list[float]:
    """A start pose as the six numbers of ``start.cMo`` (m, deg), rounded to 4 decimals."""
    return [round(float(c), 4) for c in pose_to_vector(cMo)]


def random_start_vectors(n: int, seed: int, max_tilt_deg: float = 70.0) -> np.ndarray:
    """(n, 6) seeded ``random_start`` poses as ``start.cMo`` vectors (the module docstring)."""
    rng = np.random.default_rng(seed)
    return np.array([start_vector(random_start(rng, max_tilt_deg)) for _ in range(n)]).reshape(n, 6)


#: the default half-width of a ``centred_range`` of start.cMo[i]: m, m, a fraction of the distance, deg, deg, deg
HALF_SPAN = (0.1, 0.1, 0.5, 30.0, 30.0, 90.0)


def centred_range(start: Sequence[float], index: int) -> tuple[float, float]:
    """A range of ``start.cMo[index]`` centred on the start's value (the distance: +-50 %, above 5 cm).

    >>> centred_range([0.0, 0.0, 1.0, 0.0, 0.0, 45.0], 5), centred_range([0.0, 0.0, 1.0, 0.0, 0.0, 45.0], 2)
    ((-45.0, 135.0), (0.5, 1.5))
    """
    value = float(start[index])
    if index == 2:
        return round(max(0.05, value * (1 - HALF_SPAN[2])), 4), round(value * (1 + HALF_SPAN[2]), 4)
    return round(value - HALF_SPAN[index], 4), round(value + HALF_SPAN[index], 4)


def lesson_axes(scenario: Scenario) -> list[Axis] | None:
    """The axes of the lesson's own basin (``[lesson.basin]``; a range not given is ``centred_range``), or
    None for a lesson without one. The sweep runs ``scenario.with_overrides(scenario.lesson.basin.overrides)``."""
    basin = scenario.lesson.basin
    if basin is None:
        return None
    axes = []
    for key, low, high, count in basin.axes:
        if low is None or high is None:
            low, high = centred_range(scenario.start, int(key[len("start.cMo["):-1]))
        axes.append(Axis(key, low, high, count))
    return axes


# --------------------------------------------------------------------------- the plan: which rows, in which groups


@dataclass(frozen=True)
class Group:
    """Rows that share one scenario (the varied keys other than ``start.cMo``): what one batch runs."""

    overrides: dict[str, Any]
    rows: np.ndarray  # (n,) row numbers in the table
    starts: np.ndarray  # (n, 6) start.cMo of each row


@dataclass(frozen=True)
class Plan:
    """A validated sweep: the base scenario, the varied columns and the groups of rows to run."""

    scenario: Scenario
    axes: tuple[Axis, ...]
    #: the varied values, one column per key as written (random and explicit starts: start.cMo[0..5])
    varied: dict[str, np.ndarray]
    groups: tuple[Group, ...]
    random: int | None = None
    seed: int | None = None

    @property
    def rows(self) -> int:
        return sum(len(g.rows) for g in self.groups)

    @property
    def is_grid(self) -> bool:
        """True when the rows are a grid of ``axes`` (what a basin map draws)."""
        return self.random is None and bool(self.axes) and list(self.varied) == [a.key for a in self.axes]


def plan_sweep(scenario: Scenario, axes: Sequence[Axis] = (), *, random: int | None = None, seed: int = 0,
               starts: np.ndarray | None = None, confirm_large: bool = False) -> Plan:
    """The rows of a sweep: the grid of ``axes``, times ``random`` seeded starts or the given ``starts``
    ((n, 6) ``start.cMo`` vectors). Raises SweepError or ScenarioError (one line) for bad input."""
    axes = tuple(axes)
    if random is not None and starts is not None:
        raise SweepError("give random starts or explicit starts, not both")
    if random is not None and random < 1:
        raise SweepError(f"--random {random}: must be at least 1")
    if not axes and random is None and starts is None:
        raise SweepError("nothing to sweep: give --vary KEY=START:STOP:COUNT or --random N")
    if len({a.key for a in axes}) < len(axes):
        raise SweepError("--vary: a key is given twice")
    start_axes = [a for a in axes if a.dotted == "start.cMo"]
    if start_axes and (random is not None or starts is not None):
        raise SweepError(f"--vary {start_axes[0].key}: random starts draw the whole start pose; vary other keys "
                         "with --random, or the start's elements on a grid without it")
    sample = random if random is not None else (len(starts) if starts is not None else 1)
    rows = math.prod(a.count for a in axes) * sample
    if rows > MAX_ROWS and not confirm_large:
        raise SweepError(f"the sweep has {rows:,} starts, more than {MAX_ROWS:,}; pass --yes to run it")
    for axis in axes:
        _check_key(scenario, axis)
    if random is not None:
        sampled = random_start_vectors(random, seed)
    elif starts is not None:
        sampled = np.asarray(starts, dtype=float).reshape(-1, 6)
    else:
        sampled = None
    # grid cell i has the value index[j, i] on axis j (the first axis slowest); row = cell * sample + draw
    index = np.indices([a.count for a in axes]).reshape(len(axes), -1) if axes else np.zeros((0, 1), int)
    cells = index.shape[1]
    values = [np.array(a.values)[index[j]] for j, a in enumerate(axes)]
    varied = {a.key: np.repeat(values[j], sample) for j, a in enumerate(axes)}
    if sampled is not None:
        varied.update({f"start.cMo[{i}]": np.tile(sampled[:, i], cells) for i in range(6)})
    others = [j for j, a in enumerate(axes) if a.dotted != "start.cMo"]
    group_of = (np.ravel_multi_index(index[others], [axes[j].count for j in others]) if others
                else np.zeros(cells, int))
    order = np.argsort(group_of, kind="stable")
    groups = []
    for cells_of_group in np.split(order, np.flatnonzero(np.diff(group_of[order])) + 1):
        first = cells_of_group[0]
        overrides = _overrides(scenario, [axes[j] for j in others], [values[j][first] for j in others])
        if overrides:
            _validate(scenario, overrides)
        rows = (cells_of_group[:, None] * sample + np.arange(sample)[None]).reshape(-1)
        if sampled is not None:
            group_starts = np.tile(sampled, (len(cells_of_group), 1))
        else:
            group_starts = np.tile(np.array(scenario.start, dtype=float), (len(cells_of_group), 1))
            for j, axis in enumerate(axes):
                if axis.dotted == "start.cMo":
                    group_starts[:, axis.index] = values[j][cells_of_group]
        groups.append(Group(overrides, rows, group_starts))
    return Plan(scenario, axes, varied, tuple(groups), random, seed if random is not None else None)


def _raw_value(scenario: Scenario, dotted: str) -> tuple[bool, Any]:
    node: Any = scenario.raw
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            return False, None
        node = node[part]
    return True, node


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _check_key(scenario: Scenario, axis: Axis) -> None:
    """The key exists in the scenario and is numeric (an element of a list of numbers, or a number)."""
    found, value = _raw_value(scenario, axis.dotted)
    where = scenario.source
    if axis.index is not None:
        if not found:
            raise SweepError(f"{where}: --vary {axis.key}: {axis.dotted} is not in the scenario; give it in the "
                             f"file or with --set")
        if not isinstance(value, list):
            raise SweepError(f"{where}: --vary {axis.key}: {axis.dotted} is not a list")
        if axis.index >= len(value):
            raise SweepError(f"{where}: --vary {axis.key}: {axis.dotted} has {len(value)} elements "
                             f"(indices 0 to {len(value) - 1})")
        if not _is_number(value[axis.index]):
            raise SweepError(f"{where}: --vary {axis.key}: is not a number ({value[axis.index]!r})")
        if axis.dotted != "start.cMo":
            for v in (axis.start, axis.stop):
                _validate(scenario, _overrides(scenario, [axis], (v,)))
        return
    if found and not _is_number(value):
        shown = f'"{value}"' if isinstance(value, str) else repr(value)
        raise SweepError(f"{where}: --vary {axis.key}: is not a number ({axis.key} = {shown}); --vary needs a "
                         "numeric key")
    for v in (axis.start, axis.stop):
        _validate(scenario, {axis.dotted: _number(v)})


def _validate(scenario: Scenario, overrides: dict[str, Any]) -> None:
    try:
        scenario.with_overrides(overrides)
    except ScenarioError as error:
        raise SweepError(str(error)) from None


def _number(value: float) -> int | float:
    """An integral value as an int (integer keys refuse floats), any other as a float."""
    return int(value) if float(value).is_integer() else float(value)


def _overrides(scenario: Scenario, axes: Sequence[Axis], values: Sequence[float]) -> dict[str, Any]:
    """``--set``-style overrides for the values of the axes: list elements set in a copy of the list."""
    out: dict[str, Any] = {}
    for axis, value in zip(axes, values):
        if axis.index is None:
            out[axis.dotted] = _number(value)
        else:
            if axis.dotted not in out:
                out[axis.dotted] = list(_raw_value(scenario, axis.dotted)[1])
            out[axis.dotted][axis.index] = _number(value)
    return out


# --------------------------------------------------------------------------- running the rows


@dataclass(frozen=True)
class Chunk:
    """What one batch runs (on this process or on a Dask worker): a scenario's table and some starts."""

    raw: dict[str, Any]
    source: str
    overrides: dict[str, Any]
    starts: np.ndarray  # (n, 6)
    rows: np.ndarray  # (n,)


def chunks(plan: Plan, size: int = DEFAULT_CHUNK) -> Iterator[Chunk]:
    """The plan's groups cut into chunks of at most ``size`` starts, in row order within each group."""
    raw = dict(plan.scenario.raw)
    for group in plan.groups:
        for first in range(0, len(group.rows), size):
            yield Chunk(raw, plan.scenario.source, group.overrides, group.starts[first:first + size],
                        group.rows[first:first + size])


def run_chunk(chunk: Chunk, progress: Callable[[int], None] | None = None) -> dict[str, np.ndarray]:
    """The result columns of one chunk's starts (``RESULT_COLUMNS``)."""
    scenario = load_scenario(chunk.raw, source=chunk.source, overrides=chunk.overrides)
    if batch_refusal(scenario) is None:
        starts = np.stack([pose_from_vector(v) for v in chunk.starts]) if len(chunk.starts) else np.empty((0, 4, 4))
        batch = simulate_batch(scenario, starts, progress=progress, chunk=max(1, len(starts)))
        translation, rotation = batch.final_pose_error
        return {"stop_reason": batch.stop_reason.astype(str), "iterations": batch.iterations,
                "final_error_norm": batch.final_error_norm, "final_translation_error": translation,
                "final_rotation_error_deg": rotation, "path_length": batch.path_length,
                "local_minimum": batch.local_minimum, "final_speed": batch.final_speed}
    rows = [_single_row(scenario, v) for v in chunk.starts]
    if progress is not None:
        progress(len(rows))
    return {name: np.array([row[i] for row in rows]) for i, name in enumerate(RESULT_COLUMNS)}


def _single_row(scenario: Scenario, start: np.ndarray) -> tuple:
    """One start through ``vsdemo.simulate`` (a scenario the batch does not run)."""
    from .sim import simulate
    from .sim.figures import path_length

    vector = [float(v) for v in start]
    cMo = pose_from_vector(vector)
    kind = platform_kind(scenario)
    if kind.rig(scenario) is None and kind.robot(scenario) is None and (
            scenario.camera.projection_depth(transform_points(cMo, scenario.target.build().points)) <= MIN_DEPTH).any():
        return ("behind_camera", 0, math.nan, *pose_error(scenario.cdMo, cMo), 0.0, False, 0.0)
    try:
        result = simulate(scenario.with_overrides({"start.cMo": vector}))
    except ScenarioError as error:
        raise SweepError(f"start.cMo = {vector}: {error}") from None
    translation, rotation = result.final_pose_error
    speed = float(np.linalg.norm(result.velocity[-1])) if len(result.velocity) else 0.0
    return (result.stop_reason, result.iterations, result.final_error_norm, translation, rotation,
            path_length(result), result.local_minimum, speed)


def run_sweep(plan: Plan, *, client: Any = None, executor: Any = None, in_flight: int = 2,
              chunk: int = DEFAULT_CHUNK, progress: Callable[[int], None] | None = None) -> "SweepTable":
    """Run every row of ``plan``, in this process, on the Dask ``client``'s cluster or on a
    ``concurrent.futures`` ``executor`` (chunk by chunk: the same chunks, hence the same table; at most
    ``in_flight`` chunks handed to the executor at a time, so that a stopped sweep leaves little behind).
    ``progress(n)``: n more starts done; an exception it raises stops the sweep."""
    pieces = list(chunks(plan, chunk))
    if client is not None:
        results = _run_on_cluster(client, pieces, progress)
    elif executor is not None:
        results = _run_on_executor(executor, pieces, progress, in_flight)
    else:
        results = [run_chunk(piece, progress) for piece in pieces]
    n = plan.rows
    columns: dict[str, np.ndarray] = {name: values.copy() for name, values in plan.varied.items()}
    kinds = {"stop_reason": f"<U{max(map(len, STOP_REASONS))}", "iterations": int, "local_minimum": bool}
    for name in RESULT_COLUMNS:
        column = np.empty(n, dtype=kinds.get(name, float))
        for piece, result in zip(pieces, results):
            column[piece.rows] = result[name]
        columns[name] = column
    return SweepTable(plan, columns)


def _run_on_executor(executor: Any, pieces: list[Chunk], progress: Callable[[int], None] | None,
                     in_flight: int) -> list[dict]:
    from concurrent.futures import FIRST_COMPLETED, wait

    results: list[dict | None] = [None] * len(pieces)
    waiting = iter(range(len(pieces)))
    running = {executor.submit(run_chunk, pieces[i]): i for i in itertools.islice(waiting, max(1, in_flight))}
    try:
        while running:
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            for future in done:
                i = running.pop(future)
                results[i] = future.result()
                for j in itertools.islice(waiting, 1):
                    running[executor.submit(run_chunk, pieces[j])] = j
                if progress is not None:
                    progress(len(pieces[i].rows))
        return results  # type: ignore[return-value]
    finally:
        for future in running:
            future.cancel()


def _run_on_cluster(client: Any, pieces: list[Chunk], progress: Callable[[int], None] | None) -> list[dict]:
    from dask.distributed import as_completed

    futures = client.map(run_chunk, pieces, pure=False)
    position = {future.key: i for i, future in enumerate(futures)}
    results: list[dict | None] = [None] * len(pieces)
    for future in as_completed(futures):
        i = position[future.key]
        results[i] = future.result()
        if progress is not None:
            progress(len(pieces[i].rows))
    return results  # type: ignore[return-value]


def connect(address: str, timeout: float = 10.0) -> tuple[Any, Any]:
    """A Dask client for ``address`` (``tcp://host:8786``), or for a new LocalCluster with ``"local"``
    (one single-threaded worker process per CPU). Returns (client, cluster or None); raises
    ClusterUnavailable with one line when Dask is missing or the scheduler cannot be reached."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise ClusterUnavailable("--dask needs dask.distributed: python3 -m pip install 'vsdemo[sweep]'") from None
    import logging

    logging.getLogger("distributed").setLevel(logging.ERROR)  # its retries and warnings: our line says it
    if address == "local":
        import os

        try:
            cluster = LocalCluster(n_workers=os.cpu_count() or 1, threads_per_worker=1, processes=True,
                                   dashboard_address=None)
            return Client(cluster), cluster
        except Exception as error:  # a worker that cannot start: say so in one line
            raise ClusterUnavailable(f"--dask local: cannot start a LocalCluster ({error})") from None
    try:
        return Client(address, timeout=timeout), None
    except (OSError, TimeoutError, ValueError) as error:
        reason = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise ClusterUnavailable(f"--dask {address}: cannot reach the Dask scheduler within {timeout:g} s "
                                 f"({reason})") from None


# --------------------------------------------------------------------------- the table and the map


@dataclass(eq=False)
class SweepTable:
    """The rows of a sweep: ``columns`` in table order, the varied values first."""

    plan: Plan
    columns: dict[str, np.ndarray] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.columns["stop_reason"])

    @property
    def outcome(self) -> np.ndarray:
        """(rows,) what each row ended in: its stop reason, or ``"local_minimum"``."""
        return np.where(self.columns["local_minimum"], "local_minimum", self.columns["stop_reason"])

    def fractions(self) -> dict[str, float]:
        """Outcome -> fraction of the rows, in ``OUTCOMES`` order (only those that occur)."""
        outcome, n = self.outcome, max(1, len(self))
        return {name: float(np.count_nonzero(outcome == name)) / n for name in OUTCOMES
                if np.count_nonzero(outcome == name)}

    def ranges(self) -> dict[str, tuple[tuple[float, float], ...]]:
        """For a sweep of one axis: outcome -> the spans of the axis's values where the runs end so, in order
        ((low, high) each, the values of the first and the last run of the span); empty for any other sweep.

        >>> from vsdemo.lessons import load_lesson
        >>> s = load_lesson("rotation-180").with_overrides({"control.interaction": "desired"})
        >>> table = run_sweep(plan_sweep(s, [Axis("start.cMo[5]", 120.0, 180.0, 61)]))
        >>> table.ranges()["converged"], table.ranges()["behind_camera"]  # "only the turns up to 142 deg"
        (((120.0, 142.0),), ((143.0, 180.0),))
        """
        plan = self.plan
        if not plan.is_grid or len(plan.axes) != 1:
            return {}
        values = np.asarray(self.columns[plan.axes[0].key], dtype=float)
        order = np.argsort(values, kind="stable")
        values, outcome = values[order], self.outcome[order]
        spans: dict[str, list[tuple[float, float]]] = {}
        start = 0
        for i in range(1, len(values) + 1):
            if i == len(values) or outcome[i] != outcome[start]:
                spans.setdefault(str(outcome[start]), []).append((float(values[start]), float(values[i - 1])))
                start = i
        return {name: tuple(spans[name]) for name in OUTCOMES if name in spans}

    def summary(self) -> str:
        """One line: the sweep and the fraction of each outcome."""
        plan = self.plan
        what = " x ".join(f"{a.key} {a.count}" for a in plan.axes)
        if plan.random is not None:
            what = (what + " x " if what else "") + f"{plan.random} random starts (seed {plan.seed})"
        shares = ", ".join(f"{OUTCOMES[k][0]} {v:.1%}" for k, v in self.fractions().items())
        return f"{plan.scenario.title}: {len(self)} starts ({what}); {shares}"

    def write(self, path: str | Path | TextIO) -> None:
        """The table as CSV (``.csv``, or a text stream) or Parquet (``.parquet``), by the extension."""
        if not isinstance(path, (str, Path)):
            self._write_csv(path)
            return
        suffix = Path(path).suffix.lower()
        if suffix == ".csv":
            with open(path, "w", newline="", encoding="utf-8") as stream:
                self._write_csv(stream)
        elif suffix in (".parquet", ".pq"):
            import pyarrow as pa
            import pyarrow.parquet as pq

            pq.write_table(pa.table({name: pa.array(values) for name, values in self.columns.items()}), str(path))
        else:
            raise SweepError(f"--out {path}: the table is written as .csv or .parquet")

    def _write_csv(self, stream: TextIO) -> None:
        writer = csv.writer(stream, lineterminator="\n")
        writer.writerow(self.columns)
        cells = [[_cell(v) for v in values.tolist()] for values in self.columns.values()]
        writer.writerows(zip(*cells))


def _cell(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)


def check_output(path: str) -> None:
    """Refuse an ``--out`` extension that is neither CSV nor Parquet, before the sweep runs."""
    if path != "-" and Path(path).suffix.lower() not in (".csv", ".parquet", ".pq"):
        raise SweepError(f"--out {path}: the table is written as .csv or .parquet")


# --------------------------------------------------------------------------- the basin map


#: the map's class for a pose run at both ends of a full turn that ended differently there (its label and a
#: neutral grey): the map does not pick one of the two outcomes (``ends_are_one_pose``)
TWO_OUTCOMES = "two_outcomes"
MAP_OUTCOMES: dict[str, tuple[str, str]] = {**OUTCOMES, TWO_OUTCOMES: ("one pose, two outcomes (the turn's ends)",
                                                                       "#9e9e9e")}
#: a full turn of a theta-u element, deg
FULL_TURN = 360.0
#: the tick step of an angle axis that spans at least half a turn, deg
ANGLE_TICK = 45.0
#: the characters of a line of the map's title (the figure's width)
TITLE_WIDTH = 90
#: the minus sign of the map's texts, as matplotlib writes its ticks
MINUS = "\N{MINUS SIGN}"


def check_map(plan: Plan) -> None:
    """A basin map draws a grid of one or two keys."""
    if not plan.is_grid or len(plan.axes) > 2:
        raise SweepError("--map draws a grid of one or two --vary keys (without --random)")


def spans_full_turn(axis: Axis) -> bool:
    """A theta-u element of a pose from START to STOP = START +- 360 deg, both ends on the grid."""
    return axis.is_angle and axis.count >= 2 and math.isclose(abs(axis.stop - axis.start), FULL_TURN)


def ends_are_one_pose(plan: Plan, axis: Axis) -> bool:
    """True when the two ends of ``axis`` are one pose, which the map then draws once (at START): a full turn
    of a theta-u element while the vector's other two elements are 0, in the scenario and on the grid.

    Only then: theta-u (0, 0, c) and (0, 0, c + 360) are one rotation about z, but (a, b, c) and
    (a, b, c + 360) with a or b not 0 are rotations of different angles about different axes (the
    local-minimum lesson's start, theta-u (2, 51, 74) deg, swept in roll from -180 to +180: its two ends are
    65 deg apart, and still 2.5 deg apart with the tilt 51 set to 0), so both ends stay on the map.

    The two runs of one such pose may still end differently, because its two matrices are not quite one:
    sin(pi) is 1.2e-16 in floating point, not 0, so +180 deg is a turn by pi - 1.2e-16 rad about +z and
    -180 deg the same turn about -z, and a law that reads a half turn's sign back from the pose (theta-u or
    Euler angles of a rotation by pi, whose sign is arbitrary) turns the camera the opposite ways from the
    two (the hybrid-homography lesson at theta-u (0, 0, +-180) deg: wz = +-pi/2 rad/s at its first step,
    out of view from -180, converged from +180). The map then draws that cell as ``TWO_OUTCOMES``.
    """
    if not spans_full_turn(axis):
        return False
    others = {3, 4, 5} - {axis.index}
    pose = plan.scenario.start if axis.dotted == "start.cMo" else plan.scenario.goal
    varied_too = any(a.dotted == axis.dotted and a.index in others for a in plan.axes)
    return not varied_too and all(pose[i] == 0.0 for i in others)


def base_value(scenario: Scenario, axis: Axis) -> float | None:
    """The scenario's own value of the axis' key, before the sweep (the lesson's start for ``start.cMo``),
    or None when it has no number there."""
    if axis.dotted in POSE_KEYS:
        pose = scenario.start if axis.dotted == "start.cMo" else scenario.goal
        return float(pose[axis.index]) if axis.index is not None and axis.index < len(pose) else None
    found, value = _raw_value(scenario, axis.dotted)
    if not found:  # a key the file leaves at its default: the validated scenario's value, when it has one
        value = scenario
        for part in axis.dotted.split("."):
            value = getattr(value, part, None)
    if axis.index is not None:
        value = value[axis.index] if isinstance(value, (list, tuple)) and axis.index < len(value) else None
    return float(value) if _is_number(value) else None


@dataclass(frozen=True)
class BasinCells:
    """What a basin map draws: cell ``i`` (one key) or ``(i, j)`` (two keys) at ``values[0][i]`` (and
    ``values[1][j]``) in the colour of ``outcomes[i]`` (``outcomes[i, j]``), a ``MAP_OUTCOMES`` key."""

    axes: tuple[Axis, ...]
    #: the values drawn on each axis: its grid, without the STOP end when its two ends are one pose
    values: tuple[np.ndarray, ...]
    outcomes: np.ndarray
    #: per axis: its two ends are one pose, drawn once at START (``ends_are_one_pose``)
    one_pose_ends: tuple[bool, ...]
    #: the base scenario's values of the varied keys (``base_value``)
    base: tuple[float | None, ...]
    #: where the base is drawn (a value of a full turn taken onto the turn drawn), or None: off the map
    marker: tuple[float, ...] | None
    #: the rows of the table (more than the cells when a full turn's ends were run twice)
    runs: int

    def fractions(self) -> dict[str, float]:
        """Outcome -> its share of the cells drawn, in ``MAP_OUTCOMES`` order: only those that occur."""
        counts = {name: int(np.count_nonzero(self.outcomes == name)) for name in MAP_OUTCOMES}
        return {name: count / self.outcomes.size for name, count in counts.items() if count}


def basin_cells(table: SweepTable) -> BasinCells:
    """The cells of the table's basin map (``BasinCells``): one per start pose, a full turn's two ends as one."""
    plan = table.plan
    check_map(plan)
    outcomes = table.outcome.astype(f"<U{max(map(len, MAP_OUTCOMES))}").reshape([a.count for a in plan.axes])
    one_pose = tuple(ends_are_one_pose(plan, axis) for axis in plan.axes)
    values = []
    for k, axis in enumerate(plan.axes):
        grid = np.array(axis.values)
        if one_pose[k]:
            outcomes, grid = _fold_ends(outcomes, k), grid[:-1]
        values.append(grid)
    base = tuple(base_value(plan.scenario, axis) for axis in plan.axes)
    where = [_drawn_at(axis, one_pose[k], values[k], base[k]) for k, axis in enumerate(plan.axes)]
    marker = None if any(w is None for w in where) else tuple(float(w) for w in where)  # type: ignore[arg-type]
    return BasinCells(plan.axes, tuple(values), outcomes, one_pose, base, marker, len(table))


def _fold_ends(outcomes: np.ndarray, k: int) -> np.ndarray:
    """``outcomes`` without the last index along axis ``k``, its first one holding the pose's outcome when the
    two ends agree and ``TWO_OUTCOMES`` when they do not."""
    first, last = np.take(outcomes, 0, axis=k), np.take(outcomes, -1, axis=k)
    folded = np.delete(outcomes, -1, axis=k)
    at_start: list[Any] = [slice(None)] * folded.ndim
    at_start[k] = 0
    folded[tuple(at_start)] = np.where(first == last, first, TWO_OUTCOMES)
    return folded


def _drawn_at(axis: Axis, one_pose_ends: bool, values: np.ndarray, value: float | None) -> float | None:
    """Where ``value`` of the axis stands on the map, or None when it is off it: within the grid's range, or
    on a full turn drawn once, the same angle on the turn drawn (180 deg at -180 on a turn from -180)."""
    if value is None:
        return None
    if one_pose_ends:  # the turn drawn runs from half a step before START to half a step before STOP
        direction = 1.0 if axis.stop > axis.start else -1.0
        half_step = 0.5 * abs(values[1] - values[0]) if len(values) > 1 else 0.0
        along = ((value - axis.start) * direction + half_step) % FULL_TURN - half_step
        if len(values) == 1 and not math.isclose(along, 0.0, abs_tol=1e-9):
            return None  # a turn of two values is the one pose at START
        return axis.start + direction * along
    low, high = float(values.min()), float(values.max())
    tolerance = 1e-9 * max(1.0, abs(high - low), abs(value))
    return value if low - tolerance <= value <= high + tolerance else None


def basin_figure(table: SweepTable) -> Any:
    """The basin map as a matplotlib ``Figure`` (Agg canvas): one cell per start pose coloured by its
    outcome (``MAP_OUTCOMES``), the axes in words with their units (``KEY_WORDS``), the legend with the
    share of each outcome that occurs, a star at the scenario's own start when it is on the map, and a
    note under an angle axis whose ends are one pose (drawn once) or, over a full turn, two poses."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    cells = basin_cells(table)
    scenario = table.plan.scenario
    names = list(MAP_OUTCOMES)
    codes = np.vectorize(names.index, otypes=[float])(cells.outcomes)
    cmap = ListedColormap([colour for _, colour in MAP_OUTCOMES.values()])
    norm = BoundaryNorm(np.arange(len(names) + 1) - 0.5, len(names))
    two_keys = len(cells.axes) == 2
    figure = Figure(figsize=(8.5, 6.0) if two_keys else (8.5, 3.4), layout="constrained")
    FigureCanvasAgg(figure)
    ax = figure.add_subplot()
    if two_keys:
        mesh = ax.pcolormesh(_edges(cells.values[0]), _edges(cells.values[1]), codes.T, cmap=cmap, norm=norm)
    else:
        mesh = ax.pcolormesh(_edges(cells.values[0]), [0.0, 1.0], codes[None, :], cmap=cmap, norm=norm)
        ax.set_yticks([])
    mesh.set_gid("basin-cells")
    for k, axis in enumerate(cells.axes):
        ruler = ax.xaxis if k == 0 else ax.yaxis
        ruler.set_label_text("\n".join([axis.words, *_axis_notes(cells, k)]))
        _angle_ticks(ruler, axis, cells.one_pose_ends[k])
    handles = [Patch(color=MAP_OUTCOMES[name][1], label=f"{MAP_OUTCOMES[name][0]}: {_share(share)}")
               for name, share in cells.fractions().items()]
    start_words = _base_words(scenario, cells)
    if cells.marker is not None:
        x, y = cells.marker if two_keys else (cells.marker[0], 0.5)
        (star,) = ax.plot([x], [y], linestyle="none", marker="*", markersize=17, markerfacecolor="white",
                          markeredgecolor="black", markeredgewidth=1.2, label=start_words, gid="base-start",
                          clip_on=False, zorder=5)  # whole, on a cell at the edge too
        handles.append(star)
    elif start_words:
        handles.append(Line2D([], [], linestyle="none", marker="*", markersize=12, markerfacecolor="none",
                              markeredgecolor="#777777", label=f"{start_words}: off this map"))
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False, borderaxespad=0.0)
    c = scenario.control
    drawn = cells.outcomes.size
    starts = f"{drawn} start poses (from {cells.runs} runs)" if drawn < cells.runs else f"{drawn} starts"
    # over the whole figure (legend too), wrapped: the layout makes room for it, not for an overflowing axes title
    figure.suptitle(f"{textwrap.fill(scenario.title, TITLE_WIDTH)}\n{starts}, law {c.law}, L-hat {c.interaction}",
                    fontsize=10)
    return figure


def draw_basin(table: SweepTable, path: str | Path) -> None:
    """The basin map (``basin_figure``) written as a PNG."""
    basin_figure(table).savefig(str(path), dpi=120)


def _edges(values: np.ndarray) -> np.ndarray:
    """Cell edges around the values drawn (half a step beyond each end)."""
    values = np.asarray(values, dtype=float)
    if len(values) == 1:
        half = 0.5 * max(abs(values[0]) * 0.1, 1e-3)
        return np.array([values[0] - half, values[0] + half])
    middle = 0.5 * (values[1:] + values[:-1])
    return np.concatenate([[2 * values[0] - middle[0]], middle, [2 * values[-1] - middle[-1]]])


def _number_text(value: float, signed: bool = False) -> str:
    """A tick's or a note's number as matplotlib writes ticks: a true minus sign (and a plus when asked)."""
    return (f"{value:+g}" if signed else f"{value:g}").replace("-", MINUS)


def _axis_notes(cells: BasinCells, k: int) -> list[str]:
    """The lines under an axis' words: what its two ends of a full turn are."""
    axis = cells.axes[k]
    if not spans_full_turn(axis):
        return []
    signed = min(axis.start, axis.stop) < 0
    ends = f"{_number_text(axis.start, signed)}° and {_number_text(axis.stop, signed)}°"
    if cells.one_pose_ends[k]:
        return [f"{ends} are one pose, drawn once (at {_end_tick(axis)})"]
    others = " or ".join(f"θu_{'xyz'[i - 3]}" for i in (3, 4, 5) if i != axis.index)
    return [f"{ends} are two poses wherever {others} is not 0"]


def _end_tick(axis: Axis) -> str:
    """The tick of a full turn's two ends drawn as one: ±180, or 0/360."""
    if axis.start == -axis.stop:
        return f"±{abs(axis.start):g}"
    return f"{_number_text(axis.start)}/{_number_text(axis.stop)}"


def _angle_ticks(ruler: Any, axis: Axis, one_pose_ends: bool) -> None:
    """Ticks every ``ANGLE_TICK`` on an angle axis of half a turn or more; a full turn's end drawn once is
    ticked ``_end_tick``."""
    from matplotlib.ticker import FuncFormatter, MultipleLocator

    if not axis.is_angle or abs(axis.stop - axis.start) < FULL_TURN / 2:
        return
    ruler.set_major_locator(MultipleLocator(ANGLE_TICK))
    if one_pose_ends:
        ruler.set_major_formatter(FuncFormatter(
            lambda value, _: _end_tick(axis) if math.isclose(value, axis.start, abs_tol=1e-9) else _number_text(value)))


def _share(fraction: float) -> str:
    """A share as a percentage that is never 0.0 % nor 100.0 % for an outcome that occurs but is not alone."""
    if 0.0 < fraction < 0.0005:
        return "<0.1%"
    if 0.9995 <= fraction < 1.0:
        return ">99.9%"
    return f"{fraction:.1%}"


def _base_words(scenario: Scenario, cells: BasinCells) -> str:
    """The legend's words for the scenario's own values of the varied keys (``the lesson's start (180
    deg)``), or "" when a key has none."""
    if any(value is None for value in cells.base):
        return ""
    whose = "the lesson's" if scenario.lesson.summary or scenario.lesson.text else "the scenario's"
    what = "start" if all(axis.dotted == "start.cMo" for axis in cells.axes) else "own setting"
    values = ", ".join(f"{value:g} {axis.unit}".rstrip() for axis, value in zip(cells.axes, cells.base))
    return f"{whose} {what} ({values})"


class ProgressBar:
    """A progress bar on a terminal (``\\r``-redrawn at most 10 times a second); on anything else, a line
    at every tenth of the way. ``label`` opens each (the command whose bar it is), ``what`` names what it
    counts."""

    def __init__(self, total: int, stream: TextIO | None = None, what: str = "starts", label: str = "sweep"):
        self.total, self.done, self.what, self.label = max(0, total), 0, what, label
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.started = self.last = time.monotonic()
        self.tenth = 0

    def update(self, n: int) -> None:
        self.done = min(self.total, self.done + n)
        now = time.monotonic()
        if self.tty:
            if now - self.last >= 0.1 or self.done == self.total:
                self.last = now
                filled = int(30 * self.done / max(1, self.total))
                self.stream.write(f"\r{self.label} [{'#' * filled}{'.' * (30 - filled)}] {self.done}/{self.total} "
                                  f"{self.what}, {now - self.started:.1f} s")
                self.stream.flush()
        else:
            tenth = int(10 * self.done / max(1, self.total))
            if tenth > self.tenth:
                self.tenth = tenth
                print(f"{self.label}: {self.done}/{self.total} {self.what} ({now - self.started:.1f} s)",
                      file=self.stream, flush=True)

    def close(self) -> None:
        if self.tty and self.total:
            self.stream.write("\n")
            self.stream.flush()
