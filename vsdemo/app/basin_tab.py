"""The "Basin" tab: a sweep of one or two start parameters around the shown run's start, as a map.

Pick the parameters (``start.cMo[0..5]``: x, y, the distance along the
optical axis in m, the theta-u components in deg), their ranges and counts,
and Run: the sweep (``vsdemo.sweep.plan_sweep`` / ``run_sweep``, with the
Setup folder's settings and the start shown) runs while a progress bar counts
the starts. A lesson with a ``[lesson.basin]`` table opens with its own axes
(and its own extra settings, ``set``); with ``open = true`` its sweep starts
as the lesson opens and the map appears by itself.

Where the sweep runs: in a worker process (``SWEEP_WORKERS``, spawned once
and shared by every tab, at a lower priority), chunk by chunk, so that the
sweep never competes with the tabs for this process's GIL; a tab's own thread only waits for the
sweep's progress and draws it, taking the tab's lock for a progress
update only when it is free. Finished maps are kept in ``MAPS``, an
in-process LRU keyed by the exact scenario and axes and shared by all tabs:
thirty tabs opening the same lesson run its sweep once (a second tab asking
for a map being computed waits for the same sweep).

Picking a cell: viser 1.1.1's GUI image takes no clicks, but a scene node's
``on_click`` reports the click's ray in world coordinates. The map is also
drawn as an image node in the tab's own 3D scene (``/basin_map``: a board
in the bottom right of the 3D view as it was when the map came,
``vsdemo.views.basin.board_pose``): a click on it picks the cell the ray meets
(``cell_at_ray``) and loads that start into the main view. The numeric cell
inputs and "Load this start" remain, for the keyboard and as the fallback.

A new lesson clears the map and drops a running sweep (the sweep itself stops
when no tab wants it any more). A robot lesson gets no map, and the tab says
why in one sentence.
"""

from __future__ import annotations

import html
import json
import multiprocessing
import os
import re
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Callable, ContextManager, Sequence

import numpy as np
import viser

from .. import views
from ..robots.registry import platform_kind
from ..scenario import Scenario, ScenarioError
from ..sim.batch import batch_refusal
from ..sweep import (OUTCOMES, Axis, Plan, SweepError, SweepTable, centred_range, lesson_axes, plan_sweep,
                     run_sweep)
from ..views.basin import basin_picture, board_pose, cell_at_ray, row_of_cell
from .panel import error_message, with_start


#: the start parameters offered, by their ``start.cMo`` index
PARAMETERS = {0: "x (m)", 1: "y (m)", 2: "distance Z (m)", 3: "θu_x (deg)", 4: "θu_y (deg)", 5: "θu_z, roll (deg)"}
NONE = "(none: one parameter)"
#: the axes of a lesson without ``[lesson.basin]``: (start.cMo index, ...), ranges centred on its start
DEFAULT_AXES = (5, 2)
#: the default count per axis: batched scenarios, and those that run one start at a time
COUNT, SLOW_COUNT = 41, 11
#: starts per chunk sent to the worker (progress and abandoning are per chunk): batched, one at a time
CHUNK, SLOW_CHUNK = 512, 8
#: seconds between two progress updates sent
PROGRESS_PERIOD = 0.1
#: worker processes that run the sweeps of every tab (one core left to the server on a 2-core machine)
SWEEP_WORKERS = max(1, (os.cpu_count() or 2) - 1)
#: the workers' niceness (their priority below the server's)
SWEEP_NICENESS = 10
#: finished maps kept for all tabs
MAP_CACHE_SIZE = 16
#: the scene node of the map a student clicks, and the vertical field of view assumed before a tab reports its own
BOARD_NAME = "/basin_map"
BOARD_FOV = np.radians(50.0)
#: what a new tab's widgets hold before any lesson writes them: a range, the largest cell index, an empty map
RANGE, CELL_MAX, NO_MAP = (0.0, 1.0), 200, np.zeros((8, 8, 3), np.uint8)


def label_of(index: int) -> str:
    return f"start.cMo[{index}]: {PARAMETERS[index]}"


def index_of(label: str) -> int | None:
    return next((i for i in PARAMETERS if label_of(i) == label), None)


def robot_refusal(scenario: Scenario) -> str | None:
    """Why a lesson has no basin map (its camera rides on a robot), as one sentence; None when it has one."""
    config = platform_kind(scenario).robot(scenario)
    if config is None:
        return None
    return (f"No basin map for this lesson: its camera rides on a robot ({config.model}), and the sweep "
            "moves a free camera's start pose (start.cMo) to poses that are mostly out of the robot's reach; "
            "sweeps of a robot's starts are not built yet.")


# ---------------------------------------------------------------------------------------------- the sweeps


class _Abandoned(Exception):
    """A sweep that no tab wants any more."""


_executor: ProcessPoolExecutor | None = None
_executor_lock = threading.Lock()


def _worker_pool() -> ProcessPoolExecutor:
    """The worker processes shared by every tab (spawned, not forked: this process runs threads)."""
    global _executor
    with _executor_lock:
        if _executor is None:
            _executor = ProcessPoolExecutor(max_workers=SWEEP_WORKERS, mp_context=multiprocessing.get_context("spawn"),
                                            initializer=_lower_priority, initargs=(os.getpid(),))
        return _executor


def _lower_priority(server_pid: int) -> None:
    """A worker yields the processor to the server and the browsers (``SWEEP_NICENESS``), and dies with the
    server: a server killed in the middle of a sweep would otherwise leave its worker computing a chunk no
    one will read. (Linux's parent-death signal cannot do it: it follows the thread that started the worker,
    a sweep's thread, which ends long before the server.)"""
    if hasattr(os, "nice"):
        os.nice(SWEEP_NICENESS)
    threading.Thread(target=_exit_with, args=(server_pid,), name="vsdemo-exit-with-server", daemon=True).start()


def _exit_with(server_pid: int, period_s: float = 0.5) -> None:
    while os.getppid() == server_pid:  # an orphan is adopted by another process
        time.sleep(period_s)
    os._exit(0)


def _terminate(pool: ProcessPoolExecutor) -> None:
    """Stop a pool now: pending chunks dropped, running ones killed (Python 3.14 has terminate_workers)."""
    terminate = getattr(pool, "terminate_workers", None)
    if terminate is not None:
        terminate()
        return
    processes = list((getattr(pool, "_processes", None) or {}).values())  # shutdown() forgets them
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            process.terminate()


def shutdown_workers() -> None:
    """Stop the sweep workers, dropping the chunks not started and killing the running ones (for the server's
    stop, which took some 50 s while a worker finished its chunk; the next sweep spawns them again)."""
    global _executor
    with _executor_lock:
        pool, _executor = _executor, None
    if pool is not None:
        _terminate(pool)


def _drop_pool(broken: ProcessPoolExecutor) -> None:
    global _executor
    with _executor_lock:
        if _executor is broken:
            _executor = None
    broken.shutdown(wait=False, cancel_futures=True)


class SweepJob:
    """One sweep, run once for every tab that wants its map (``wanted`` counts them)."""

    def __init__(self, key: tuple, plan: Plan, chunk: int, cache: "MapCache"):
        self.key, self.plan, self.chunk, self.cache = key, plan, chunk, cache
        self.done, self.total = 0, plan.rows
        self.table: SweepTable | None = None
        self.error: str | None = None
        self.seconds = 0.0
        self.wanted = 0
        self.finished = threading.Event()

    def start(self) -> None:
        threading.Thread(target=self._run, name="vsdemo-sweep", daemon=True).start()

    def _progress(self, n: int) -> None:
        if self.wanted <= 0:
            raise _Abandoned
        self.done = min(self.total, self.done + n)

    def _run(self) -> None:
        started = time.monotonic()
        pool = _worker_pool()
        try:
            self.table = run_sweep(self.plan, executor=pool, in_flight=SWEEP_WORKERS + 1, chunk=self.chunk,
                                   progress=self._progress)
            self.done = self.total
        except _Abandoned:
            self.error = "abandoned"
        except BrokenProcessPool:
            _drop_pool(pool)
            self.error = "the sweep's worker process stopped; Run the sweep again"
        except Exception as error:  # the core refused a start: the tab says so
            self.error = f"the sweep stopped: {_without_paths(str(error))}"
        self.seconds = time.monotonic() - started
        self.cache.finish(self)
        self.finished.set()

    def release(self) -> None:
        """A tab no longer wants this map."""
        self.cache.release(self)


class MapCache:
    """Finished maps (at most ``size``, least recently used dropped) and the sweeps running, by key; guarded by
    a lock, shared by all tabs. ``computed`` counts the sweeps started."""

    def __init__(self, size: int = MAP_CACHE_SIZE):
        self.size = size
        self.lock = threading.Lock()
        self.maps: OrderedDict[tuple, SweepJob] = OrderedDict()
        self.running: dict[tuple, SweepJob] = {}
        self.computed = 0

    @staticmethod
    def key(scenario: Scenario, axes: Sequence[Axis]) -> tuple:
        """The exact scenario (its table, as loaded with every override) and the axes."""
        return (scenario.source, json.dumps(scenario.raw, sort_keys=True, default=repr),
                tuple((a.key, a.start, a.stop, a.count) for a in axes))

    def want(self, scenario: Scenario, axes: Sequence[Axis], plan: Callable[[], Plan], chunk: int) -> SweepJob:
        """The job of this map: a finished one, one running (now wanted once more), or a new one started."""
        key = self.key(scenario, axes)
        with self.lock:
            job = self.maps.get(key)
            if job is not None:
                self.maps.move_to_end(key)
                return job
            job = self.running.get(key)
            if job is None:
                job = self.running[key] = SweepJob(key, plan(), chunk, self)
                self.computed += 1
                job.wanted = 1  # before it starts: a job nobody wants stops at its first progress
                job.start()
            else:
                job.wanted += 1
            return job

    def release(self, job: SweepJob) -> None:
        with self.lock:
            job.wanted -= 1
            if job.wanted <= 0 and self.running.get(job.key) is job:
                del self.running[job.key]  # the next tab to ask starts it again

    def finish(self, job: SweepJob) -> None:
        with self.lock:
            if self.running.get(job.key) is job:
                del self.running[job.key]
            if job.table is not None:
                self.maps[job.key] = job
                self.maps.move_to_end(job.key)
                while len(self.maps) > self.size:
                    self.maps.popitem(last=False)

    def clear(self) -> None:
        with self.lock:
            self.maps.clear()


#: the maps of every tab of this process
MAPS = MapCache()


# ---------------------------------------------------------------------------------------------- the tab


@dataclass(frozen=True)
class BasinHooks:
    """What the Basin tab needs of its tab, and nothing more: the tab's lock (held while the Basin tab draws)
    and whether it closed; its client (the board goes in its 3D scene, where its camera looks); the scenario
    of the run the Setup folder makes now, with the start shown; the count of lessons opened (a sweep of an
    older lesson is dropped); the main run started from a cell's start; and the context in which writing a
    widget does not call back into the tab (``Panel.syncing_widgets``)."""

    lock: threading.RLock
    closed: threading.Event
    client: viser.ClientHandle
    scenario: Callable[[], Scenario]
    generation: Callable[[], int]
    load_start: Callable[[tuple[float, ...]], None]
    syncing: Callable[[], ContextManager[None]]


#: the swept keys that are angles (degrees): a start pose's theta-u
ANGLE_KEYS = ("start.cMo[3]", "start.cMo[4]", "start.cMo[5]")


class BasinTab:
    """The widgets of the Basin tab, its sweep and its last map."""

    def __init__(self, gui: viser.GuiApi, tab: BasinHooks):
        self.gui, self.tab = gui, tab
        self.lesson: Scenario | None = None  # the lesson's scenario (where the board stands without a view)
        #: counts sweeps started and lessons opened: a watcher whose token is not the newest gives up
        self.token = 0
        self.thread: threading.Thread | None = None
        self.job: SweepJob | None = None
        self.table: SweepTable | None = None
        self.base_start: tuple[float, ...] = ()
        self.done = self.total = 0
        self.error: str | None = None
        self.maps_shown = 0
        #: the lesson's own basin settings ([lesson.basin] set) and why this lesson has no map (a robot)
        self.overrides: dict[str, Any] = {}
        self.refusal: str | None = None
        #: the map in the 3D scene: its node, its pose and size (m)
        self.board: viser.ImageHandle | None = None
        self.board_pose = np.eye(4)
        self.board_size = (1.0, 1.0)
        self.clicks = 0
        labels = tuple(label_of(i) for i in PARAMETERS)
        self.intro = gui.add_markdown("Many starts around the run's start, each simulated with the Setup "
                                      "folder's settings: the colour says how it ended. Click a cell of the "
                                      "map in the 3D view to load its start.")
        self.x_key = gui.add_dropdown("X parameter", labels, initial_value=label_of(5))
        self.x_from = gui.add_number("X from", RANGE[0], step=0.01)
        self.x_to = gui.add_number("X to", RANGE[1], step=0.01)
        self.x_count = gui.add_number("X count", COUNT, min=1, max=201, step=1)
        self.y_key = gui.add_dropdown("Y parameter", (NONE, *labels), initial_value=label_of(2))
        self.y_from = gui.add_number("Y from", RANGE[0], step=0.01)
        self.y_to = gui.add_number("Y to", RANGE[1], step=0.01)
        self.y_count = gui.add_number("Y count", COUNT, min=1, max=201, step=1)
        self.run_button = gui.add_button("Run the sweep", icon=viser.Icon.PLAYER_PLAY)
        self.progress = gui.add_progress_bar(0.0, visible=False)
        self.status = gui.add_html(self._status_html("no map yet: Run the sweep"))
        self.image = gui.add_image(NO_MAP, label=None, format="png", visible=False)
        self.legend = gui.add_html("", visible=False)
        self.cell_i = gui.add_number("Cell i (X)", 0, min=0, max=CELL_MAX, step=1, disabled=True)
        self.cell_j = gui.add_number("Cell j (Y)", 0, min=0, max=CELL_MAX, step=1, disabled=True)
        self.cell_text = gui.add_html("")
        self.load_button = gui.add_button("Load this start", disabled=True,
                                          hint="Start the main run from the cell picked (framed in the map)")
        self._scenario_start: tuple[float, ...] = ()

        @self.x_key.on_update
        def _(_: viser.GuiEvent) -> None:
            self._centre(self.x_key, self.x_from, self.x_to)

        @self.y_key.on_update
        def _(_: viser.GuiEvent) -> None:
            self._centre(self.y_key, self.y_from, self.y_to)

        @self.run_button.on_click
        def _(_: viser.GuiEvent) -> None:
            self.run()

        for widget in (self.cell_i, self.cell_j):
            @widget.on_update
            def _(_: viser.GuiEvent) -> None:
                with self.tab.lock:
                    self._show_cell()

        @self.load_button.on_click
        def _(_: viser.GuiEvent) -> None:
            self.load_cell()

    # ------------------------------------------------------------------ the lesson's defaults

    def set_lesson(self, scenario: Scenario, stem: str) -> None:
        """A new lesson (the tab's lock held): drop a running sweep, clear the map, its axes (its
        ``[lesson.basin]``'s, else ``DEFAULT_AXES``; ``stem``, the file's name, is not needed for them); start
        its sweep at once when its ``[lesson.basin]`` says ``open = true``. Every widget the last map filled
        goes back to what a new tab holds (a disabled cell input still shows its number)."""
        self._drop_job()
        self.lesson = scenario
        self.table, self.error, self.done, self.total = None, None, 0, 0
        self.board = None  # the lesson's new scene took the old board with it
        start = tuple(float(v) for v in scenario.start)  # a robot's start joints: the camera pose they give
        self._scenario_start = start
        self.refusal = robot_refusal(scenario)
        slow = batch_refusal(scenario) is not None
        own = lesson_axes(scenario)
        basin = scenario.lesson.basin
        self.overrides = dict(basin.overrides) if basin is not None else {}
        if own is None:
            count = SLOW_COUNT if slow else COUNT
            axes = [Axis(f"start.cMo[{i}]", *centred_range(start, i), count) for i in DEFAULT_AXES]
        else:
            axes = own
        self._write_axes(axes)
        self.progress.visible = False
        self.progress.value = 0.0
        self.image.visible = self.legend.visible = False
        self.image.image, self.legend.content = NO_MAP, ""
        self.cell_i.disabled = self.cell_j.disabled = self.load_button.disabled = True
        self.cell_i.value = self.cell_j.value = 0  # no table: their callbacks draw nothing
        self.cell_i.max = self.cell_j.max = CELL_MAX
        self.cell_text.content = ""
        self.run_button.disabled = self.refusal is not None
        if self.refusal is not None:
            self.status.content = self._status_html(self.refusal, error=True)
            return
        words = "no map yet: Run the sweep"
        if slow:
            words += f" (this scenario runs one start at a time: {batch_refusal(scenario)}; slower)"
        self.status.content = self._status_html(words)
        if basin is not None and basin.open:
            self.run()

    def _write_axes(self, axes: Sequence[Axis]) -> None:
        rows = ((self.x_key, self.x_from, self.x_to, self.x_count), (self.y_key, self.y_from, self.y_to, self.y_count))
        for (key, low, high, count), axis in zip(rows, axes):
            key.value = label_of(int(axis.index))  # its callback centres the range; the axis' own after it
            low.value, high.value, count.value = axis.start, axis.stop, axis.count
        if len(axes) == 1:  # no Y: its inputs as a new tab has them
            self.y_key.value = NONE
            self.y_from.value, self.y_to.value = RANGE
            self.y_count.value = COUNT

    def _centre(self, key, low, high) -> None:
        index = index_of(key.value)
        if index is not None and self._scenario_start:
            low.value, high.value = centred_range(self._scenario_start, index)

    # ------------------------------------------------------------------ running

    def axes(self) -> list[Axis]:
        axes = [Axis(f"start.cMo[{index_of(self.x_key.value)}]", float(self.x_from.value), float(self.x_to.value),
                     int(round(float(self.x_count.value))))]
        y = index_of(self.y_key.value)
        if y is not None:
            axes.append(Axis(f"start.cMo[{y}]", float(self.y_from.value), float(self.y_to.value),
                             int(round(float(self.y_count.value)))))
        return axes

    @property
    def running(self) -> bool:
        return self.thread is not None and self.thread.is_alive()

    def run(self) -> None:
        """Plan the sweep from the widgets and the shown run's scenario: its map from ``MAPS``, or its sweep
        in the worker process, watched by a thread of this tab."""
        tab = self.tab
        with tab.lock:
            if self.refusal is not None:
                self.status.content = self._status_html(self.refusal, error=True)
                return
            try:
                scenario = tab.scenario()
                if "cMo" not in scenario.raw.get("start", {}):  # the camera pose a start given otherwise gives
                    scenario = with_start(scenario, tuple(float(v) for v in scenario.start))
                if self.overrides:
                    scenario = scenario.with_overrides(self.overrides)
                axes = self.axes()
                slow = batch_refusal(scenario) is not None
                job = MAPS.want(scenario, axes, lambda: plan_sweep(scenario, axes),
                                SLOW_CHUNK if slow else CHUNK)
            except (SweepError, ScenarioError, ValueError) as error:
                self.error = _without_paths(error_message(error) if isinstance(error, ScenarioError) else str(error))
                self.status.content = self._status_html(f"cannot run this sweep: {self.error}", error=True)
                return
            self._drop_job()
            self.job = job
            token, generation = self.token, tab.generation()
            self.table, self.error, self.done, self.total = None, None, 0, job.total
            self.base_start = tuple(float(v) for v in scenario.start)
            self.image.visible = self.legend.visible = False
            self.cell_i.disabled = self.cell_j.disabled = self.load_button.disabled = True
            self.cell_text.content = ""
            self.progress.value = 0.0
            self.progress.visible = True
            self.status.content = self._status_html(f"running: 0 / {job.total} starts"
                                                    + (" (one at a time: slower)" if slow else ""))
            self.thread = threading.Thread(target=self._watch, args=(job, token, generation, job.finished.is_set()),
                                           name="vsdemo-basin", daemon=True)
            self.thread.start()

    def _drop_job(self) -> None:
        """Stop watching the sweep shown (a new sweep, a new lesson, the tab closed)."""
        self.token += 1
        job, self.job = self.job, None
        if job is not None and not job.finished.is_set():
            job.release()

    def _stale(self, token: int, generation: int) -> bool:
        return token != self.token or generation != self.tab.generation() or self.tab.closed.is_set()

    def _watch(self, job: SweepJob, token: int, generation: int, kept: bool) -> None:
        """This tab's thread: the job's progress while it runs (the tab's lock taken only when free), then
        its map (``kept``: from ``MAPS``); gives up (and lets the job go) when the tab wants another map."""
        lock = self.tab.lock
        started = time.monotonic()
        while not job.finished.wait(PROGRESS_PERIOD):
            if self._stale(token, generation):
                if self.job is not job:
                    return  # _drop_job released it
                with lock:  # the tab closed: nobody else will release it
                    if self.job is job:
                        self.job = None
                        job.release()
                return
            self.done = job.done
            if lock.acquire(blocking=False):
                try:
                    if not self._stale(token, generation):
                        self.progress.value = 100.0 * job.done / max(1, job.total)
                        self.status.content = self._status_html(
                            f"running: {job.done} / {job.total} starts, {time.monotonic() - started:.1f} s")
                finally:
                    lock.release()
        with lock:
            if self._stale(token, generation):
                return
            self.job = None
            if job.table is None:
                self.error = job.error
                self.progress.visible = False
                self.status.content = self._status_html(job.error or "the sweep stopped", error=True)
                return
            self._show_table(job, kept)

    def _show_table(self, job: SweepJob, kept: bool = False) -> None:
        """The finished map in the tab and in the 3D scene (the tab's lock held)."""
        table, plan = job.table, job.plan
        assert table is not None
        self.table, self.done = table, len(table)
        counts = [a.count for a in plan.axes]
        self.progress.value = 100.0
        self.progress.visible = False
        c = plan.scenario.control
        extra = "".join(f", {key} = {json.dumps(value)}" for key, value in self.overrides.items())
        self.status.content = self._status_html(
            f"{len(table)} starts in {job.seconds:.1f} s{' (a map already made, shared by the tabs)' if kept else ''}"
            f", law {c.law}, L-hat {c.interaction}{extra}")
        self.legend.content = self._legend_html(table)
        self.legend.visible = True
        self.cell_i.max, self.cell_j.max = counts[0] - 1, (counts[1] - 1 if len(counts) == 2 else 0)
        self.cell_i.disabled = False
        self.cell_j.disabled = len(counts) < 2
        self.load_button.disabled = False
        with self.tab.syncing():
            self.cell_i.value = int(np.argmin([abs(v - self.base_start[plan.axes[0].index])
                                               for v in plan.axes[0].values]))
            self.cell_j.value = int(np.argmin([abs(v - self.base_start[plan.axes[1].index])
                                               for v in plan.axes[1].values])) if len(counts) == 2 else 0
        self._place_board(basin_picture(table.outcome, counts))
        self._show_cell()

    # ------------------------------------------------------------------ the map and its cells

    def cell(self) -> tuple[int, int]:
        return int(round(float(self.cell_i.value))), int(round(float(self.cell_j.value)))

    def counts(self) -> list[int]:
        assert self.table is not None
        return [a.count for a in self.table.plan.axes]

    def cell_start(self, i: int, j: int = 0) -> tuple[float, ...]:
        """The start pose (``start.cMo``) of cell (i, j) of the last map."""
        assert self.table is not None
        counts = self.counts()
        i = min(max(i, 0), counts[0] - 1)
        j = min(max(j, 0), counts[1] - 1) if len(counts) == 2 else 0
        row = row_of_cell(counts, i, j)
        start = list(self.base_start)
        for axis in self.table.plan.axes:
            start[axis.index] = float(self.table.columns[axis.key][row])
        return tuple(start)

    def _show_cell(self) -> None:
        """Frame the cell picked in the map (tab and 3D board) and say its start and its outcome (the session's
        lock held)."""
        if self.table is None:
            return
        axes = self.table.plan.axes
        counts = self.counts()
        i, j = self.cell()
        i = min(max(i, 0), counts[0] - 1)
        j = min(max(j, 0), counts[1] - 1) if len(counts) == 2 else 0
        picture = basin_picture(self.table.outcome, counts, marks=[(i, j)])
        self.image.image = picture
        self.image.visible = True
        self._show_board(picture)
        self.maps_shown += 1
        row = row_of_cell(counts, i, j)
        outcome = str(self.table.outcome[row])
        values = ", ".join(f"{a.key} = {float(self.table.columns[a.key][row]):g} {a.unit}" for a in axes)
        label, colour = OUTCOMES[outcome]
        self.cell_text.content = (f'<div id="vs-basin-cell" style="margin:0 12px;font-size:0.92em">cell ({i}, {j}): '
                                  f'{html.escape(values)}: <b style="color:{colour}">{html.escape(label)}</b> '
                                  f'after {int(self.table.columns["iterations"][row])} iterations</div>')

    def _place_board(self, picture: np.ndarray, looking: tuple | None = None) -> None:
        """Where a new map's board stands: in the bottom right of the tab's 3D view as it is now, or as
        ``looking`` (position, look_at, up) puts it (the lesson's view before the browser has said where it
        looks)."""
        camera = self.tab.client.camera
        try:
            lens = (camera.fov, camera.aspect)
            view = (camera.position, camera.look_at, camera.up_direction) if looking is None else looking
        except AssertionError:  # viser: no camera message from this tab yet
            lens = (BOARD_FOV, 1.0)
            view = looking if looking is not None else (*views.lesson_viewpoint(self.lesson), (0.0, -1.0, 0.0))
        self.board_pose, self.board_size = board_pose(picture.shape, *view, *lens)

    def reframe(self, position: Sequence[float], look_at: Sequence[float], up: Sequence[float]) -> None:
        """The tab's 3D view was framed again (the tab's lock held): the board of the map shown moves to the
        bottom right of the new view. A map served from the cache comes before the tab's first run, whose
        framing then took the view away from the board."""
        if self.table is None:
            return
        self._place_board(basin_picture(self.table.outcome, self.counts()), (position, look_at, up))
        self._show_cell()

    def _show_board(self, picture: np.ndarray) -> None:
        """The map as a board in the tab's 3D scene (re-made each time: a scene rebuilt by a variant or a lesson
        has removed the old one)."""
        wxyz = viser.transforms.SO3.from_matrix(self.board_pose[:3, :3]).wxyz
        self.board = self.tab.client.scene.add_image(
            BOARD_NAME, picture, render_width=self.board_size[0], render_height=self.board_size[1], format="png",
            wxyz=wxyz, position=self.board_pose[:3, 3])

        @self.board.on_click
        def _(event: viser.SceneNodePointerEvent) -> None:
            self.click(event.ray_origin, event.ray_direction)

    def click(self, ray_origin: Sequence[float], ray_direction: Sequence[float]) -> None:
        """A click on the board: the cell its ray meets is picked, and the main run starts from it."""
        with self.tab.lock:
            if self.table is None:
                return
            cell = cell_at_ray(ray_origin, ray_direction, self.board_pose, self.board_size, self.counts())
            if cell is None:
                return
            self.clicks += 1
            with self.tab.syncing():
                self.cell_i.value, self.cell_j.value = cell
            self._show_cell()
            start = self.cell_start(*cell)
        self.tab.load_start(start)

    def load_cell(self) -> None:
        """The main run from the picked cell's start."""
        with self.tab.lock:
            if self.table is None:
                return
            start = self.cell_start(*self.cell())
        self.tab.load_start(start)

    # ------------------------------------------------------------------ words

    @staticmethod
    def _status_html(words: str, error: bool = False) -> str:
        colour = "#c62828" if error else "#555"
        return (f'<div id="vs-basin-status" style="margin:0 12px;color:{colour};font-size:0.92em">'
                f'{html.escape(words)}</div>')

    def _legend_html(self, table: SweepTable) -> str:
        axes = table.plan.axes
        spans = table.ranges()  # a sweep of one axis: where each outcome lies on it
        unit = "°" if axes[0].key in ANGLE_KEYS else " m"
        rows = [f'<div><span style="display:inline-block;width:12px;height:12px;background:{OUTCOMES[k][1]};'
                f'margin-right:6px;vertical-align:middle"></span>{html.escape(OUTCOMES[k][0])}: {v:.1%}'
                + (" (" + ", ".join(f"{lo:g}{unit}" if lo == hi else f"{lo:g}{unit} to {hi:g}{unit}"
                                    for lo, hi in spans[k]) + ")" if k in spans else "") + "</div>"
                for k, v in table.fractions().items()]
        x = axes[0]
        where = [f"X (left to right): {html.escape(x.words)} from {x.start:g} to {x.stop:g}, {x.count} values"]
        if len(axes) == 2:
            y = axes[1]
            where.append(f"Y (bottom to top): {html.escape(y.words)} from {y.start:g} to {y.stop:g}, "
                         f"{y.count} values")
        return ('<div style="margin:0 12px;font-size:0.92em">' + "".join(rows) +
                "".join(f'<div style="color:#666">{w}</div>' for w in where) + "</div>")


def _without_paths(text: str) -> str:
    """A message without the lesson file's directories (the lesson is on screen)."""
    return re.sub(r"(?<![\w.])/(?:[^\s/:'\"]+/)+([^\s/:'\"]+)", r"\1", text)
