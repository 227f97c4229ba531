"""The Basin tab in-process: a sweep in the background, its map and legend, loading a cell's start (by its
indices, or by a click on the map in the 3D scene sent as the browser sends it), the lessons that open with
their basin, the maps shared by the tabs, the robot lessons' sentence."""

from __future__ import annotations

import sys
import threading
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from viser import _messages

from vsdemo.app import App
from vsdemo.app import basin_tab
from vsdemo.app.basin_tab import BOARD_NAME, COUNT, MAPS, SLOW_CHUNK, label_of
from vsdemo.lessons import find_lesson, load_lesson
from vsdemo.scenario import load_scenario
from vsdemo.sweep import Axis, lesson_axes, plan_sweep, run_sweep
from vsdemo.views.basin import basin_picture, cell_size

from test_app import Tab, free_port, open_tab, wait_for  # noqa: E402

pytestmark = pytest.mark.filterwarnings("ignore:Queued a .* on a closed connection")
LOCAL_MINIMUM = load_lesson("local-minimum").title
ROTATION_TITLE = load_lesson("rotation-180").title


@pytest.fixture
def app():
    app = App(find_lesson(None), port=free_port())
    yield app
    app.stop()


class HeldSweeps:
    """Sweeps held after each chunk they count, until ``go_on`` is set: what a tab shows while its sweep runs is
    checked for as long as the test takes (the sweep cannot end meanwhile), on a slow machine as on a fast one.
    A sweep that no tab wants any more is not held: it stops, as it would at its next chunk (and the chunks it
    queued in the worker are dropped, not run before the sweep the test waits for).
    ``counted``: (the sweep, its starts done) after each chunk, in the order they were counted."""

    def __init__(self, monkeypatch):
        self.counted: list[tuple[basin_tab.SweepJob, int]] = []
        self.go_on = threading.Event()
        count = basin_tab.SweepJob._progress

        def progress(job: basin_tab.SweepJob, n: int) -> None:
            count(job, n)
            self.counted.append((job, job.done))
            while job.wanted > 0 and not self.go_on.wait(0.05):
                pass
            count(job, 0)  # raises for a sweep nobody wants any more

        monkeypatch.setattr(basin_tab.SweepJob, "_progress", progress)

    def done(self, job: basin_tab.SweepJob) -> list[int]:
        """The starts done after each of this sweep's chunks so far."""
        return [done for counted, done in list(self.counted) if counted is job]


@pytest.fixture
def held_sweeps(monkeypatch):
    held = HeldSweeps(monkeypatch)
    MAPS.clear()  # a map already made would show without a sweep
    yield held
    held.go_on.set()


def set_grid(basin, x: tuple[int, float, float, int], y: tuple[int, float, float, int] | None) -> None:
    basin.x_key.value = label_of(x[0])
    basin.x_from.value, basin.x_to.value, basin.x_count.value = x[1:]
    if y is None:
        basin.y_key.value = "(none: one parameter)"
    else:
        basin.y_key.value = label_of(y[0])
        basin.y_from.value, basin.y_to.value, basin.y_count.value = y[1:]


def finished(session):
    return session.basin.table is not None and not session.basin.running


def test_the_basin_tab_exists_with_the_lessons_defaults(app):
    tab, session = open_tab(app)
    try:
        basin = session.basin
        labels = [getattr(t, "_label", None) for t in getattr(session.image_panel, "_tab_handles", ())]
        assert "Basin" in labels, labels
        start = session.base.start
        assert basin.x_key.value == label_of(5) and basin.y_key.value == label_of(2)
        assert (basin.x_from.value + basin.x_to.value) / 2 == pytest.approx(start[5])
        assert (basin.y_from.value + basin.y_to.value) / 2 == pytest.approx(start[2])
        assert basin.x_count.value == basin.y_count.value == COUNT
        assert basin.table is None and not basin.image.visible and basin.load_button.disabled
        session.panel.lesson.value = LOCAL_MINIMUM  # its [lesson.basin]
        assert basin.x_key.value == label_of(4) and (basin.x_from.value, basin.x_to.value) == (0.0, 80.0)
        assert basin.x_count.value == 41
        assert basin.y_key.value == label_of(5) and (basin.y_from.value, basin.y_to.value) == (-16.0, 164.0)
        assert basin.y_count.value == 31
        session.panel.lesson.value = ROTATION_TITLE  # one axis
        assert basin.x_key.value == label_of(5) and (basin.x_from.value, basin.x_to.value) == (120.0, 180.0)
        assert basin.y_key.value == "(none: one parameter)"
    finally:
        tab.close()


def test_a_sweep_runs_in_the_background_and_shows_the_cores_map(app, held_sweeps):
    tab, session = open_tab(app)
    try:
        session.panel.lesson.value = LOCAL_MINIMUM
        basin = session.basin
        set_grid(basin, (4, 0.0, 80.0, 5), (5, 54.0, 94.0, 5))
        basin.run()
        job = basin.job
        assert job is not None and basin.running
        # the page stays responsive: while the sweep runs (held after its one chunk: it cannot end meanwhile),
        # the session's lock is free but for a progress update's moment (the timeout only ends a broken run)
        wait_for(lambda: held_sweeps.done(job) == [25], timeout=300, what="the sweep's chunk")
        assert session.lock.acquire(timeout=60), "the session's lock stayed held while the sweep ran"
        try:
            assert basin.running and not job.finished.is_set() and basin.table is None
        finally:
            session.lock.release()
        held_sweeps.go_on.set()
        wait_for(lambda: finished(session), timeout=60, what="the sweep")
        with session.lock:
            assert basin.image.visible and basin.legend.visible and not basin.progress.visible
            picture = basin.image.image
            assert picture.ndim == 3 and picture.shape[0] > 0 and picture.shape[1] > 0
            w, h = cell_size([5, 5])
            assert picture.shape[:2] == (5 * h, 5 * w)
            fractions = basin.table.fractions()
        axes = [Axis("start.cMo[4]", 0.0, 80.0, 5), Axis("start.cMo[5]", 54.0, 94.0, 5)]
        own = run_sweep(plan_sweep(load_scenario(find_lesson("local-minimum")), axes))
        assert fractions == own.fractions()
        np.testing.assert_array_equal(basin.table.outcome, own.outcome)
        assert "local_minimum" in fractions  # the lesson's point
        for name, share in fractions.items():
            assert f"{100 * share:.1f}%" in basin.legend.content
        assert basin.done == basin.total == 25
    finally:
        tab.close()


def test_a_one_parameter_sweep_and_the_picture(app):
    tab, session = open_tab(app)
    try:
        set_grid(session.basin, (2, 0.6, 1.4, 5), None)
        session.basin.run()
        wait_for(lambda: finished(session), timeout=60, what="the sweep")
        with session.lock:
            picture = session.basin.image.image
            assert picture.shape[0] > 0 and picture.shape[1] > 0
            assert len(session.basin.table) == 5
    finally:
        tab.close()
    outcomes = np.array(["converged", "local_minimum", "diverged", "converged"])
    picture = basin_picture(outcomes, [2, 2], marks=[(1, 1)])
    w, h = cell_size([2, 2])
    # cell (0, 0) bottom left, (1, 0) bottom right (row 2 of the table), (0, 1) top left
    assert tuple(picture[-1, 0]) == (0x2e, 0x7d, 0x32)
    assert tuple(picture[-1, -1]) == (0xc6, 0x28, 0x28)
    assert tuple(picture[h // 2, w // 2]) == (0x8e, 0x24, 0xaa)
    assert tuple(picture[0, -1]) == (0, 0, 0)  # the mark's frame


def test_loading_a_cell_starts_the_main_run_there(app):
    tab, session = open_tab(app)
    try:
        basin = session.basin
        set_grid(basin, (5, 20.0, 80.0, 3), (2, 0.8, 1.2, 3))
        basin.run()
        wait_for(lambda: finished(session), timeout=60, what="the sweep")
        basin.cell_i.value, basin.cell_j.value = 2, 0
        simulations = session.simulations
        basin.load_cell()
        wait_for(lambda: session.simulations > simulations, what="the re-simulation")
        with session.lock:
            expected = list(session.base.start)
            expected[5], expected[2] = 80.0, 0.8
            np.testing.assert_allclose(session.start, expected)
            np.testing.assert_allclose(session.runs[0].scenario.start, expected)
            row = 2 * 3 + 0
            assert session.runs[0].result.stop_reason == basin.table.columns["stop_reason"][row]
            assert session.runs[0].result.iterations == basin.table.columns["iterations"][row]
            assert "cell (2, 0)" in basin.cell_text.content
    finally:
        tab.close()


def test_switching_lesson_leaves_no_stale_map(app):
    tab, session = open_tab(app)
    try:
        basin = session.basin
        set_grid(basin, (5, 0.0, 90.0, 4), (2, 0.8, 1.2, 4))
        basin.run()
        wait_for(lambda: finished(session), timeout=60, what="the sweep")
        assert basin.image.visible
        session.panel.lesson.value = ROTATION_TITLE
        assert basin.table is None and not basin.image.visible and not basin.legend.visible
        assert basin.load_button.disabled

        # during a sweep: a slow one (many starts), abandoned by the switch
        set_grid(basin, (5, -180.0, 180.0, 101), (2, 0.5, 1.0, 101))
        basin.run()
        assert basin.running
        job = basin.job
        session.panel.lesson.value = LOCAL_MINIMUM  # which opens with its own map
        wait_for(lambda: job.finished.is_set(), timeout=60, what="the abandoned sweep to stop")
        assert job.table is None and job.error == "abandoned"  # nobody wanted it any more
        wait_for(lambda: finished(session), timeout=120, what="the new lesson's map")
        with session.lock:
            assert session.base.title == LOCAL_MINIMUM
            assert basin.table.plan.scenario.title == LOCAL_MINIMUM
            assert list(basin.table.plan.axes) == lesson_axes(session.base)
    finally:
        tab.close()


def test_a_scenario_the_batch_cannot_run_still_sweeps_with_its_progress(app, held_sweeps):
    """One start at a time, in chunks of ``SLOW_CHUNK``: the sweep counts its starts chunk by chunk, and the tab
    shows the count between the sweep's start and its end (checked with the sweep held after its first chunk)."""
    tab, session = open_tab(app)
    try:
        session.panel.noise.value = 0.5  # pixel noise: the batch refuses, one start at a time
        basin = session.basin
        set_grid(basin, (5, 40.0, 60.0, 4), (2, 0.9, 1.1, 4))
        basin.run()
        job = basin.job
        assert basin.progress.visible and basin.progress.value == 0.0
        assert job.chunk == SLOW_CHUNK == 8 and job.total == 16
        wait_for(lambda: held_sweeps.done(job) == [8], timeout=300, what="the sweep's first chunk")
        wait_for(lambda: basin.progress.value == 50.0 and "running: 8 / 16 starts" in basin.status.content,
                 timeout=60, what="the bar and the status at the first chunk")
        assert basin.running and basin.done == 8 and basin.table is None
        held_sweeps.go_on.set()
        wait_for(lambda: finished(session), timeout=60, what="the sweep")
        assert held_sweeps.done(job) == [8, 16]  # counted chunk by chunk, to the end
        assert basin.table is not None and len(basin.table) == 16 and basin.image.visible
        assert not basin.progress.visible
    finally:
        tab.close()


def test_a_lesson_with_an_open_basin_shows_its_map_by_itself(app):
    tab, session = open_tab(app)
    try:
        basin = session.basin
        assert basin.table is None and not basin.running  # the default lesson has no [lesson.basin]
        session.panel.lesson.value = ROTATION_TITLE
        assert basin.running or basin.table is not None  # started as the lesson opened, nothing pressed
        wait_for(lambda: finished(session), timeout=60, what="the lesson's map")
        with session.lock:
            assert basin.image.visible and basin.legend.visible
            own = run_sweep(plan_sweep(load_lesson("rotation-180"), lesson_axes(load_lesson("rotation-180"))))
            np.testing.assert_array_equal(basin.table.outcome, own.outcome)
            assert basin.table.fractions()["converged"] == pytest.approx(58 / 61)
        # the pbvs lesson's map runs with its basin's own setting: the out-of-view region shows
        session.panel.lesson.value = load_lesson("pbvs-vs-ibvs").title
        wait_for(lambda: finished(session), timeout=120, what="the pbvs map")
        with session.lock:
            assert basin.table.plan.scenario.control.stop_out_of_view
            assert set(basin.table.outcome) == {"converged", "out_of_view"}
            assert "control.stop_out_of_view = true" in basin.status.content
    finally:
        tab.close()


def test_thirty_tabs_opening_the_local_minimum_compute_its_map_once():
    MAPS.clear()
    app = App(find_lesson("local-minimum"), port=free_port())
    tabs = []
    try:
        computed = MAPS.computed
        tabs = [Tab(app.port) for _ in range(30)]
        wait_for(lambda: len(app.sessions) == 30, timeout=120, what="thirty sessions")
        sessions = list(app.sessions.values())
        wait_for(lambda: all(finished(s) for s in sessions), timeout=300, what="thirty maps")
        assert MAPS.computed == computed + 1
        tables = {id(s.basin.table) for s in sessions}
        assert len(tables) == 1  # the one table, shown by every tab
        table = sessions[0].basin.table
        assert len(table) == 41 * 31 and "local_minimum" in table.fractions()
        assert all(s.basin.image.visible for s in sessions)
    finally:
        for tab in tabs:
            tab.close()
        app.stop()


def test_the_cache_is_a_bounded_lru_keyed_by_scenario_and_axes():
    cache = basin_tab.MapCache(size=2)
    lesson = load_lesson("rotation-180").with_overrides({"control.max_iterations": 50})
    axes = [[Axis("start.cMo[5]", 0.0, 90.0, n)] for n in (2, 3, 4)]
    jobs = [cache.want(lesson, a, lambda a=a: plan_sweep(lesson, a), 8) for a in axes]
    for job in jobs:
        assert job.finished.wait(60) and job.table is not None
    assert cache.computed == 3 and len(cache.maps) == 2  # the first one dropped
    assert cache.want(lesson, axes[2], lambda: plan_sweep(lesson, axes[2]), 8) is jobs[2]
    assert cache.want(lesson, axes[0], lambda: plan_sweep(lesson, axes[0]), 8) is not jobs[0]
    assert cache.computed == 4
    other = lesson.with_overrides({"control.gain": 1.0})  # another scenario, the same axes: another map
    assert cache.key(other, axes[2]) != cache.key(lesson, axes[2])


def test_a_click_on_the_map_in_the_3d_scene_loads_that_start(app):
    tab, session = open_tab(app)
    try:
        session.panel.lesson.value = ROTATION_TITLE
        basin = session.basin
        wait_for(lambda: finished(session), timeout=60, what="the lesson's map")
        with session.lock:
            assert basin.board is not None and basin.board.name == BOARD_NAME
            wMb, (width, height) = basin.board_pose.copy(), basin.board_size
            counts = basin.counts()
        i = 50  # 120 + 50 = 170 deg
        on_board = wMb @ np.array([((i + 0.5) / counts[0] - 0.5) * width, 0.1 * height, 0.0, 1.0])
        origin = on_board[:3] - 2.0 * wMb[:3, 2]  # the viewer's side of the board (its z looks away)
        simulations, clicks = session.simulations, basin.clicks
        tab.send(_messages.SceneNodeClickMessage(
            name=BOARD_NAME, instance_index=None, ray_origin=tuple(origin), ray_direction=tuple(wMb[:3, 2]),
            screen_pos=(0.7, 0.5), modifier=None, owner=str(session.client.client_id)))
        wait_for(lambda: basin.clicks > clicks and session.simulations > simulations, what="the click's run")
        with session.lock:
            assert basin.cell() == (i, 0)
            expected = list(session.base.start)
            expected[5] = 170.0
            np.testing.assert_allclose(session.start, expected)
            assert session.runs[0].result.stop_reason == basin.table.columns["stop_reason"][i]
            assert "cell (50, 0)" in basin.cell_text.content
        clicks = basin.clicks  # a click beside the board picks nothing
        basin.click(tuple(wMb[:3, 3] - 2.0 * wMb[:3, 2] + 2.0 * width * wMb[:3, 0]), tuple(wMb[:3, 2]))
        assert basin.clicks == clicks
    finally:
        tab.close()


@pytest.mark.parametrize("stem", ["pan-tilt", "scara-four-schemes"])
def test_a_robot_lesson_says_why_it_has_no_map(app, stem):
    tab, session = open_tab(app)
    try:
        session.panel.lesson.value = load_lesson(stem).title
        basin = session.basin
        content = basin.status.content
        assert "No basin map for this lesson: its camera rides on a robot" in content
        assert load_lesson(stem).robot.model in content and "/" not in content.split(">", 1)[1].split("<")[0]
        assert basin.run_button.disabled
        basin.run()  # even asked: no sweep, the same sentence
        assert not basin.running and basin.table is None and "rides on a robot" in basin.status.content
    finally:
        tab.close()


def _worker_pids(pool) -> list[int]:
    return [process.pid for process in (pool._processes or {}).values()]


def _gone(pid: int, seconds: float = 20.0) -> bool:
    import os
    import time

    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        try:
            with open(f"/proc/{pid}/stat") as stat:
                if stat.read().rsplit(")", 1)[1].split()[0] == "Z":  # dead, not yet reaped by its parent
                    return True
        except FileNotFoundError:
            return True
        try:  # our own child: reap it, or it stays a zombie that still answers signal 0
            if os.waitpid(pid, os.WNOHANG)[0] == pid:
                return True
        except ChildProcessError:
            pass
        time.sleep(0.05)
    return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads the processes' state in /proc")
def test_the_servers_stop_kills_a_worker_busy_with_a_chunk():
    """A stop waited for the running chunk (some 50 s on a large sweep); now the worker is killed."""
    import time

    pool = basin_tab._worker_pool()
    busy = pool.submit(time.sleep, 600)
    assert wait_for(lambda: busy.running() and _worker_pids(pool), 60)
    pids = _worker_pids(pool)
    basin_tab.shutdown_workers()
    assert all(_gone(pid) for pid in pids)
    assert basin_tab._executor is None


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads the processes' state in /proc")
def test_a_worker_dies_with_a_killed_server():
    """Killed as soon as its worker is given a chunk, before or after the worker has started: it goes too."""
    import os
    import signal
    import subprocess

    script = ("import time; from vsdemo.app import basin_tab; pool = basin_tab._worker_pool(); "
              "f = pool.submit(time.sleep, 600)\n"
              "while not (f.running() and pool._processes): time.sleep(0.05)\n"
              "print(*[p.pid for p in pool._processes.values()], flush=True); time.sleep(600)")
    server = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    try:
        pids = [int(word) for word in server.stdout.readline().split()]
        assert pids
        server.send_signal(signal.SIGKILL)
        server.wait(30)
        assert all(_gone(pid) for pid in pids), "a worker outlived its killed server"
    finally:
        server.kill()
        for pid in locals().get("pids", []):
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


def test_every_tab_that_shows_a_map_holds_its_board_in_the_3d_view_and_the_board_follows_the_view():
    """The second tab is served the map from the cache: it holds its board too, in the bottom right of its
    view, and a viewpoint picked later takes the board along (it stayed where the map came)."""
    MAPS.clear()
    computed = MAPS.computed
    app = App(find_lesson("local-minimum"), port=free_port())
    tabs = []
    try:
        for count in (1, 2):  # one after the other: the second tab's map comes from the cache
            tabs.append(Tab(app.port))
            wait_for(lambda: len(app.sessions) == count, timeout=60, what="the tab's session")
            session = list(app.sessions.values())[-1]
            wait_for(lambda: finished(session) and session.runs, timeout=300, what="the tab's map and run")
        assert MAPS.computed == computed + 1
        from vsdemo.app.tab_state import ResetView
        from vsdemo.views.basin import board_pose

        for tab, session in zip(tabs, app.sessions.values()):
            wait_for(lambda: BOARD_NAME in session.client.scene._handle_from_node_name
                     and BOARD_NAME in tab.mirror.nodes, timeout=30, what="the board in the tab's 3D scene")
            for preset in (None, "above"):  # the view the first run framed, then another viewpoint
                if preset is not None:
                    session.dispatch(ResetView(preset))
                with session.lock:  # the board in the bottom right of the view
                    camera, basin = session.client.camera, session.basin
                    where, _ = board_pose(basin.image.image.shape, camera.position, camera.look_at,
                                          camera.up_direction, camera.fov, camera.aspect)
                    np.testing.assert_allclose(basin.board_pose, where, atol=1e-9)
    finally:
        for tab in tabs:
            tab.close()
        app.stop()
