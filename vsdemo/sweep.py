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
"""

from __future__ import annotations

import csv
import itertools
import math
import re
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence, TextIO

import numpy as np

from .camera import transform_points
from .geometry import inverse, pose_from_vector, pose_to_vector
from .limits import MIN_DEPTH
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
#: units of the keys a sweep varies most, for the map's axes (README, "Scenario reference")
UNITS = {"start.cMo": ("m", "m", "m", "deg", "deg", "deg"), "goal.cdMo": ("m", "m", "m", "deg", "deg", "deg"),
         "control.gain": "1/s", "control.dt": "s", "control.depth_value": "m", "control.mu": "1/s",
         "control.max_linear_speed": "m/s", "control.max_angular_speed_deg": "deg/s", "target.size": "m",
         "noise.pixel_sigma": "px", "calibration.cx_offset": "px", "calibration.cy_offset": "px",
         "camera.fx": "px", "camera.fy": "px", "camera.cx": "px", "camera.cy": "px"}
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
        unit = UNITS.get(self.dotted, "")
        if isinstance(unit, tuple):
            return unit[self.index] if self.index is not None and self.index < len(unit) else ""
        return unit

    @property
    def label(self) -> str:
        return f"{self.key} ({self.unit})" if self.unit else self.key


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
    if scenario.stereo is None and scenario.robot is None and (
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


def check_map(plan: Plan) -> None:
    """A basin map draws a grid of one or two keys."""
    if not plan.is_grid or len(plan.axes) > 2:
        raise SweepError("--map draws a grid of one or two --vary keys (without --random)")


def draw_basin(table: SweepTable, path: str | Path) -> None:
    """The basin picture: one cell per start, coloured by its outcome (``OUTCOMES``), a legend with the
    fractions, the axes labelled with the keys and their units; written with matplotlib's Agg canvas."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    plan = table.plan
    check_map(plan)
    names = list(OUTCOMES)
    codes = np.array([names.index(o) for o in table.outcome], dtype=float)
    cmap = ListedColormap([colour for _, colour in OUTCOMES.values()])
    norm = BoundaryNorm(np.arange(len(names) + 1) - 0.5, len(names))
    figure = Figure(figsize=(7.5, 5.5), layout="constrained")
    FigureCanvasAgg(figure)
    ax = figure.add_subplot()
    x_axis = plan.axes[0]
    if len(plan.axes) == 2:
        y_axis = plan.axes[1]
        grid = codes.reshape(x_axis.count, y_axis.count).T
        ax.pcolormesh(_edges(x_axis), _edges(y_axis), grid, cmap=cmap, norm=norm)
        ax.set_ylabel(y_axis.label)
    else:
        ax.pcolormesh(_edges(x_axis), [0.0, 1.0], codes[None, :], cmap=cmap, norm=norm)
        ax.set_yticks([])
    ax.set_xlabel(x_axis.label)
    fractions = table.fractions()
    ax.legend(handles=[Patch(color=OUTCOMES[k][1], label=f"{OUTCOMES[k][0]} ({v:.1%})") for k, v in fractions.items()],
              loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    c = plan.scenario.control
    ax.set_title(f"{plan.scenario.title}\n{len(table)} starts, law {c.law}, L-hat {c.interaction}", fontsize=10)
    figure.savefig(str(path), dpi=120)


def _edges(axis: Axis) -> np.ndarray:
    """Cell edges around the axis' values (half a step beyond each end)."""
    values = np.array(axis.values)
    if len(values) == 1:
        half = 0.5 * max(abs(values[0]) * 0.1, 1e-3)
        return np.array([values[0] - half, values[0] + half])
    middle = 0.5 * (values[1:] + values[:-1])
    return np.concatenate([[2 * values[0] - middle[0]], middle, [2 * values[-1] - middle[-1]]])


class ProgressBar:
    """A progress bar on a terminal (``\\r``-redrawn at most 10 times a second); on anything else, a line
    at every tenth of the way."""

    def __init__(self, total: int, stream: TextIO | None = None, what: str = "starts"):
        self.total, self.done, self.what = max(0, total), 0, what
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
                self.stream.write(f"\rsweep [{'#' * filled}{'.' * (30 - filled)}] {self.done}/{self.total} "
                                  f"{self.what}, {now - self.started:.1f} s")
                self.stream.flush()
        else:
            tenth = int(10 * self.done / max(1, self.total))
            if tenth > self.tenth:
                self.tenth = tenth
                print(f"sweep: {self.done}/{self.total} {self.what} ({now - self.started:.1f} s)", file=self.stream,
                      flush=True)

    def close(self) -> None:
        if self.tty and self.total:
            self.stream.write("\n")
            self.stream.flush()
