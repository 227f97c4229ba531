"""The web app in-process: a real server, tabs played by websocket clients that speak viser's protocol."""

from __future__ import annotations

import gc
import html
import math
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
import weakref
from pathlib import Path

import cv2
import numpy as np
import pytest
from viser import _messages

from vsdemo.app import App
from vsdemo.app.load import LoadTab
from vsdemo.app.frames import PICTURES, RUNS
from vsdemo.app.run import Run
from vsdemo.app.server import PortBusy, serve
from vsdemo.app.session import Session
from vsdemo.lessons import find_lesson, load_lesson

ROOT = Path(__file__).resolve().parent.parent
# a tab that closes while a frame is on its way: viser warns, and nothing is wrong
pytestmark = pytest.mark.filterwarnings("ignore:Queued a .* on a closed connection")
ROTATION_TITLE = load_lesson("rotation-180").title


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(condition, timeout: float = 10.0, what: str = "condition"):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.02)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


class Tab(LoadTab):
    """A browser tab as the server sees it (``vsdemo.app.load.LoadTab``), changing inputs by their handles.

    viser counts a client as connected at its first camera message; the tab
    keeps reading what the server sends so that the server never blocks.
    """

    @property
    def frames(self) -> int:
        """The websocket frames received."""
        return self.windows

    def set_value(self, handle, value) -> None:
        """What the browser sends when the user changes a GUI input."""
        self.send(_messages.GuiUpdateMessage(handle._impl.uuid, {"value": value}))


@pytest.fixture
def app():
    app = App(find_lesson(None), port=free_port())
    yield app
    app.stop()


def open_tab(app: App) -> tuple[Tab, object]:
    before = set(app.sessions)
    tab = Tab(app.port)
    new = wait_for(lambda: set(app.sessions) - before, what="a session for the new tab")
    session = app.sessions[new.pop()]
    wait_for(lambda: session.runs, what="the first run")
    return tab, session


def test_server_starts_on_the_requested_free_port_and_serves_the_page(app):
    assert app.host == "127.0.0.1"
    assert app.url == f"http://127.0.0.1:{app.port}"
    with urllib.request.urlopen(app.url, timeout=10) as response:
        page = response.read().decode("utf-8", "replace")
    assert response.status == 200 and "<html" in page.lower()


def test_a_busy_port_is_refused_with_one_line(capsys):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        with pytest.raises(PortBusy, match=f"port {port} on 127.0.0.1 is busy"):
            App(find_lesson(None), port=port)
        assert serve(find_lesson(None), port=port) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"vsdemo: port {port} on 127.0.0.1 is busy") and err.count("\n") == 1


def test_a_connected_tab_gets_its_own_session_with_the_default_lesson(app):
    tab, session = open_tab(app)
    try:
        assert session.base.title == "IBVS with four points"
        result = session.runs[0].result
        assert (result.stop_reason, result.iterations) == ("converged", 419)
        assert session.panel.timeline.max == 419
        assert "start: ||e|| = 0.469" in session.panel.status.content  # iteration 0: no claim about the outcome
        assert len(session.scene.predicted_paths) == 1
        wait_for(lambda: tab.frames > 0, what="messages to the tab")
    finally:
        tab.close()


def test_changing_the_gain_through_the_gui_resimulates_and_changes_the_predicted_path(app):
    tab, session = open_tab(app)
    try:
        path_before = np.array(session.scene.predicted_paths[0].points)
        simulations = session.simulations
        session.panel.gain.value = 1.0  # as the widget's handle would be changed by code
        result = session.runs[0].result
        assert result.scenario.control.gain == 1.0
        assert result.iterations == pytest.approx(419 / 2, abs=6)  # double the gain, half the iterations
        assert session.simulations == simulations + 1
        path_after = np.array(session.scene.predicted_paths[0].points)
        assert path_after.shape != path_before.shape or not np.allclose(path_after, path_before)

        tab.set_value(session.panel.gain, 2.0)  # as the browser sends it when the slider moves
        wait_for(lambda: session.runs[0].scenario.control.gain == 2.0, what="the gain from the websocket")
        with session.lock:  # the redraw is done once the lock is free
            assert session.runs[0].result.iterations < result.iterations
            assert session.panel.timeline.max == session.runs[0].result.iterations
    finally:
        tab.close()


def test_an_invalid_setting_shows_its_message_and_keeps_the_last_run(app):
    tab, session = open_tab(app)
    try:
        session.panel.depth.value = "one constant depth"
        session.panel.depth_value.value = 2.5
        assert session.runs[0].scenario.control.depth_value == 2.5
        session.panel.gain_type.value = "adaptive λ(||e||)"
        adaptive = session.runs[0].scenario.control.adaptive_gain
        assert adaptive is not None and session.runs[0].scenario.control.adaptive_gain.at_infinity == 0.4
        session.panel.at_infinity.value = 9.0  # above at_zero = 4: the core refuses
        assert "must be greater than at_infinity" in session.error
        assert "must be greater than at_infinity" in session.panel.status.content
        assert session.runs[0].scenario.control.adaptive_gain == adaptive  # the last valid run stays
        session.panel.at_infinity.value = 0.5
        assert session.error is None and session.runs[0].scenario.control.adaptive_gain.at_infinity == 0.5
    finally:
        tab.close()


def test_switching_lessons_rebuilds_the_scene_and_the_settings(app):
    tab, session = open_tab(app)
    try:
        session.panel.gain.value = 1.5
        old_paths = session.scene.predicted_paths[0]
        session.panel.lesson.value = ROTATION_TITLE
        assert session.base.title == ROTATION_TITLE
        assert session.panel.gain.value == 0.5  # the lesson's own gain, not the old tab's
        assert session.scene.predicted_paths[0] is not old_paths  # new scene nodes
        assert session.scene.start is not None
        np.testing.assert_allclose(session.scene.start.position, session.runs[0].result.camera_path[0], atol=1e-9)
        result = session.runs[0].result
        assert result.stop_reason == "diverged"
        assert "retreating along the optical axis" in session.panel.status.content
        assert "The goal is the start pose turned by 180" in session.panel.text.content
        assert "What to observe" in session.panel.text.content
    finally:
        tab.close()


def test_after_a_lesson_switch_the_tab_holds_every_node_where_the_server_put_it(app):
    """A switch is a fresh page: the goal of a tilted-goal lesson, the target moved eye-to-hand, do not stay in
    the next lesson (viser coalesces a node's removal with its re-creation under the same name)."""
    tab = LoadTab(app.port)
    try:
        wait_for(lambda: app.sessions and all(s.runs for s in app.sessions.values()), what="the first run")
        session = next(iter(app.sessions.values()))
        for name in ("ellipse-circle", "ibvs-four-points", "eye-to-hand", "ibvs-four-points", "local-minimum",
                     "ibvs-four-points"):
            session.open_lesson_by_title(load_lesson(name).title)
            session.seek(session.last)  # the end of the run: cameras, targets and goals where they end

            def mismatched() -> list[str]:
                handles = dict(session.client.scene._handle_from_node_name)
                wrong = []
                for node, handle in handles.items():
                    held = tab.pose(node)
                    q, p = np.asarray(held["wxyz"]), np.asarray(held["position"])
                    same_rotation = min(np.abs(q - handle.wxyz).max(), np.abs(q + handle.wxyz).max()) < 1e-6
                    if not same_rotation or np.abs(p - handle.position).max() > 1e-6:
                        wrong.append(node)
                return wrong

            try:
                wait_for(lambda: not mismatched(), timeout=60, what="the tab's poses")
            except AssertionError:
                raise AssertionError(f"after opening {name}, the tab holds other poses for {mismatched()}")
    finally:
        tab.close()


def test_a_lesson_whose_image_cannot_be_processed_shows_no_picture_of_the_last_one(app):
    tab, session = open_tab(app)
    try:
        assert session.runs[0].drawing.renders  # the four points: their rendered image is processed
        assert session.processing.image.visible and session.processing.layer is not None
        session.open_lesson_by_title(load_lesson("stereo-seven-laws").title)
        assert not session.runs[0].drawing.renders
        assert session.processing.layer is None and not session.processing.image.visible
        assert "iteration" not in session.processing.caption.content  # the words of this lesson, not the last one's
    finally:
        tab.close()


def test_keep_and_share_sends_files_that_reproduce_the_run_shown(app, monkeypatch, tmp_path):
    from vsdemo import load_scenario, simulate

    tab, session = open_tab(app)
    try:
        sent: dict[str, bytes] = {}
        monkeypatch.setattr(session.client, "send_file_download",
                            lambda name, content, save_immediately=False: sent.__setitem__(name, content))
        session.panel.gain.value = 1.3
        session.load_start((0.05, -0.03, 0.8, 4.0, -6.0, 40.0))
        wait_for(lambda: session.runs[0].scenario.start[5] == 40.0, what="the run from the loaded start")
        session.seek(25)
        from vsdemo.app.share import BUTTONS
        for label in BUTTONS:  # as the browser presses them
            tab.click(label)
        wait_for(lambda: len(sent) == len(BUTTONS), 60, "the five files")
        assert sorted(session.files_sent) == sorted(sent)
        names = sorted(sent)
        assert sorted(n.rsplit(".", 1)[1] for n in names) == ["csv", "json", "png", "png", "toml"], names
        plots = cv2.imdecode(np.frombuffer(sent[next(n for n in names if n.endswith("-plots.png"))], np.uint8),
                             cv2.IMREAD_COLOR)
        assert plots.shape[0] > 1.5 * plots.shape[1]  # five plots one above the other
        setup = next(n for n in names if n.endswith(".toml"))
        (tmp_path / setup).write_bytes(sent[setup])
        assert f"vsdemo run {setup}" in sent[setup].decode()
        again = simulate(load_scenario(tmp_path / setup))
        shown = session.runs[0].result
        assert (again.iterations, again.stop_reason) == (shown.iterations, shown.stop_reason)
        np.testing.assert_array_equal(again.cMo, shown.cMo)  # the same run, to the last bit
        assert sent[next(n for n in names if n.endswith(".csv"))].decode().count("\n") == shown.iterations + 2
        picture = cv2.imdecode(np.frombuffer(sent[next(n for n in names if "iteration" in n)], np.uint8),
                               cv2.IMREAD_COLOR)
        assert picture.shape[:2] == np.asarray(session.panel_shown).shape[:2]
        assert "iteration-25" in next(n for n in names if n.endswith(".png"))
    finally:
        tab.close()


def test_the_3d_view_frames_the_run_from_each_viewpoint_and_follows_the_camera(app):
    from vsdemo import views

    tab, session = open_tab(app)
    try:
        session.open_lesson_by_title(ROTATION_TITLE)  # a diverging run: the view still frames the lesson
        run = session.runs[0]
        lens = session._lens()  # the tab's 3D view, as its client said (a narrow one frames from farther)
        position, look_at, _ = views.run_viewpoint(run.scenario, "whole", run.path, lens=lens)
        np.testing.assert_allclose(session.client.camera.position, position, atol=1e-9)
        np.testing.assert_allclose(session.client.camera.look_at, look_at, atol=1e-9)
        session.view.viewpoint.value = views.VIEWPOINTS["above"]
        position, look_at, up = views.run_viewpoint(run.scenario, "above", run.path, lens=lens)
        np.testing.assert_allclose(session.client.camera.position, position, atol=1e-9)
        session.client.camera.position = (5.0, 5.0, 5.0)  # the student orbits away
        session.frame_view(session.view.preset)  # "Reset view"
        np.testing.assert_allclose(session.client.camera.position, position, atol=1e-9)
        session.view.follow.value = True
        session.seek(20)
        position, look_at, _ = views.follow_viewpoint(run.wMc[run.frame(20)])
        np.testing.assert_allclose(session.client.camera.look_at, look_at, atol=1e-9)
        np.testing.assert_allclose(session.client.camera.position, position, atol=1e-9)
    finally:
        tab.close()


def test_projector_mode_scales_the_text_the_labels_and_the_plot_axes_and_back(app):
    from vsdemo.app.session import PROJECTOR_SCALE

    tab, session = open_tab(app)
    try:
        def goal_label_scale() -> float:
            return session.client.scene._handle_from_node_name["/goal/label"].font_screen_scale

        normal = goal_label_scale()
        session.view.projector.value = True
        assert "font-size" in session.style.content
        assert goal_label_scale() == pytest.approx(PROJECTOR_SCALE * normal)
        fonts = [axis.get("font", "") for axis in session.plots.error.axes]
        assert all(f"{12 * PROJECTOR_SCALE:.0f}px" in font for font in fonts), fonts
        assert session.runs and session.runs[0].result.iterations == 419  # the same run, drawn again
        session.view.projector.value = False
        assert session.style.content == "" and goal_label_scale() == pytest.approx(normal)
        assert all("font" not in axis for axis in session.plots.error.axes)
    finally:
        tab.close()


def test_compare_runs_a_second_law_from_the_same_start(app):
    tab, session = open_tab(app)
    try:
        session.panel.lesson.value = ROTATION_TITLE
        session.panel.compare.value = True
        assert [run.label for run in session.runs] == ["IBVS, L-hat current", "PBVS"]
        assert [run.result.stop_reason for run in session.runs] == ["diverged", "converged"]
        np.testing.assert_allclose(session.runs[0].result.cMo[0], session.runs[1].result.cMo[0])
        assert len(session.scene.predicted_paths) == len(session.scene.cameras) == 2
        assert session.panel.timeline.max == session.runs[1].result.iterations  # the longer run
        assert "PBVS: start" in session.panel.status.content
        # the Figures folder: a column per run, each run's own figures (the core's readout of its result)
        table = session.panel.figures.content
        assert table.count("<th ") == 2 and ">IBVS, L-hat current</th>" in table and ">PBVS</th>" in table
        pbvs_iterations = f"<td style=\"text-align:right;white-space:nowrap\">{session.runs[1].result.iterations} iterations"
        assert pbvs_iterations in table
        session.panel.compare_with.value = "L-hat: desired L(s*)"
        assert session.runs[1].result.stop_reason == "behind_camera"
        assert f">{html.escape(session.runs[1].label)}</th>" in session.panel.figures.content  # it follows the runs
        session.panel.compare.value = False
        assert len(session.runs) == 1 and len(session.scene.cameras) == 1
    finally:
        tab.close()


def test_a_3d_view_that_changes_shape_is_framed_again_unless_the_student_moved_it(app, monkeypatch):
    """Projector mode's panels (or a resized window) narrow the 3D view: the browser says so in its next camera
    message, and the view is framed again for its new shape, from farther; a view the student turned stays."""
    from vsdemo import views

    tab, session = open_tab(app)
    try:
        run = session.runs[0]
        session.frame_view("whole")
        before = np.array(session.client.camera.position)
        narrow = (session._lens()[0], 0.36)  # a strip 0.36 as wide as high
        monkeypatch.setattr(session, "_lens", lambda: narrow)
        session._camera_said()
        position, look_at, _ = views.run_viewpoint(run.scenario, "whole", run.path, lens=narrow)
        np.testing.assert_allclose(session.client.camera.position, position, atol=1e-9)
        distance = lambda p: np.linalg.norm(np.asarray(p) - look_at)  # noqa: E731
        assert distance(position) > 1.3 * distance(before)  # from farther
        session.client.camera.position = (5.0, 5.0, 5.0)  # the student orbits away, then the view widens
        monkeypatch.setattr(session, "_lens", lambda: (narrow[0], 1.5))
        session._camera_said()
        np.testing.assert_allclose(session.client.camera.position, (5.0, 5.0, 5.0))
    finally:
        tab.close()


def test_dragging_the_start_camera_resimulates_from_the_new_start(app):
    tab, session = open_tab(app)
    try:
        gizmo = session.scene.start
        before = session.runs[0].result
        position = np.array(gizmo.position) + (0.05, 0.0, -0.1)
        session._start_moved(np.array(gizmo.wxyz), position, "update")  # what the gizmo's callback receives
        after = session.runs[0].result
        np.testing.assert_allclose(after.camera_path[0], position, atol=1e-9)
        assert after.iterations != before.iterations or not np.allclose(after.camera_path, before.camera_path[:len(
            after.camera_path)])
        session.reset_start()
        assert session.runs[0].result.iterations == 419
    finally:
        tab.close()


def test_playback_advances_at_the_frame_rate_and_stops_at_the_end(app):
    tab, session = open_tab(app)
    try:
        session.panel.lesson.value = ROTATION_TITLE  # 38 iterations: 0.76 s at 2x
        session.play()
        wait_for(lambda: not session.playing, timeout=60, what="the end of the playback")
        assert session.k == 38
        assert session.panel.timeline.value == 38
        assert "diverged after 38 iterations" in session.panel.status.content
        session.seek(10)
        assert session.k == 10 and session.panel.timeline.value == 10
        session.step()
        assert session.k == 11
        session.rewind()
        assert session.k == 0
    finally:
        tab.close()


def press_play(app: App, tabs: list[LoadTab]) -> float:
    """Press Play in every tab as a browser does, once their pages are there; when it was pressed."""
    wait_for(lambda: len(app.sessions) == len(tabs) and all(s.runs for s in app.sessions.values())
             and all(t.timeline_uuid and t.uuid_of("Playback") for t in tabs), timeout=60, what="the tabs' pages")
    pressed = time.monotonic()
    for tab in tabs:
        tab.press("Play")
    return pressed


def play_tabs(app: App, tabs: list[LoadTab], seconds: float) -> tuple[list[float], list[float], float]:
    """Press Play in every tab as a browser does; after ``seconds``, what reached each tab: the iterations
    received and the last iteration seen, with the iteration the wall clock says is due."""
    pressed = press_play(app, tabs)
    sessions = list(app.sessions.values())
    time.sleep(seconds)
    end = time.monotonic()
    run = sessions[0].runs[0]
    due = min(sessions[0].speed * (end - pressed) / run.result.dt, run.result.iterations)
    return [t.updates_between(pressed, end) for t in tabs], [t.last_value() or 0.0 for t in tabs], due


def test_ten_tabs_play_at_once_each_in_its_own_session(app):
    tabs = [LoadTab(app.port) for _ in range(10)]
    try:
        wait_for(lambda: len(app.sessions) == 10 and all(s.runs for s in app.sessions.values()), timeout=30,
                 what="ten sessions")
        sessions = list(app.sessions.values())
        sessions[0].panel.gain.value = 2.0
        assert [s.runs[0].result.iterations for s in sessions[1:]] == [419] * 9  # the others keep theirs
        sessions[0].panel.gain.value = 0.5
        press_play(app, tabs)
        # frames counted where they arrive: every tab moves (however many frames this machine can send it: the
        # rates themselves are in `vsdemo bench`, classroom)
        wait_for(lambda: all((t.last_value() or 0.0) > 0 for t in tabs), timeout=60, what="frames in every tab")
        # and keeps the wall clock: a tab served late is shown the frame due then, the frames it missed are
        # dropped, the playback is not slowed (checked on each tab's own clock, its lock held: the player waits)
        for session in sessions:
            with session.lock:
                session.seek(0)
                session.play()
                anchored, _ = session._anchor
                dt = session.runs[0].result.dt
                assert session.play_frame(anchored + 20.5 * dt / session.speed)  # 20.5 frames' time later
                assert session.k == 20  # not frame 1, the one after the last it showed
                session.pause()
        assert not any(t.errors for t in tabs)
    finally:
        for tab in tabs:
            tab.close()


def test_a_closed_tab_releases_its_session(app):
    tab, session = open_tab(app)
    session.play()
    tab.close()
    wait_for(lambda: not app.sessions, what="the session to be released")
    assert session.closed.is_set() and not session.playing
    assert session.play_frame(time.monotonic()) is False  # the player draws nothing more for it
    gone = weakref.ref(session)
    del session
    wait_for(lambda: gc.collect() is not None and gone() is None, timeout=60, what="the session to be freed")
    assert app.player.alive  # the server's player goes on for the other tabs


def test_what_closed_tabs_held_is_freed(app):
    """Closed tabs leave nothing behind: their sessions, their runs and the runs' pictures are freed.

    This counts the objects, not the process's memory: how much of the freed memory glibc gives back depends
    on its arenas and on every test that ran before in this worker. The server's memory over cycles of 30
    tabs is the soak's (``vsdemo bench --soak``, tests/test_soak.py), measured on a ``vsdemo serve`` process.
    """
    def alive(kind: type) -> int:
        gc.collect()
        return sum(isinstance(thing, kind) for thing in gc.get_objects())

    # what other tests of this worker left may be freed meanwhile: the counts return to at most where they were
    before = {kind: alive(kind) for kind in (Session, Run)}
    runs_before = len(RUNS)
    for _ in range(2):
        tabs = [LoadTab(app.port) for _ in range(4)]
        play_tabs(app, tabs, 0.5)
        held = [run for session in app.sessions.values() for run in session.runs]
        assert held and all(PICTURES.run_bytes(run.id) > 0 for run in held[:1])  # the tabs drew pictures
        ids = [run.id for run in held]
        del held
        for tab in tabs:
            tab.close()
        wait_for(lambda: not app.sessions, timeout=20, what="the sessions to be released")
        wait_for(lambda: alive(Session) <= before[Session], timeout=30, what="the sessions to be freed")
        assert alive(Run) <= before[Run] and len(RUNS) <= runs_before
        assert all(PICTURES.run_bytes(run_id) == 0 for run_id in ids)


def test_an_error_while_playing_is_shown_in_the_tab_and_the_tab_recovers(app, monkeypatch, caplog):
    tab, session = open_tab(app)
    try:
        broken = {"yes": True}
        original = session.robots.show_frame

        def show_frame(frames):
            if broken["yes"]:
                raise RuntimeError("a drawing bug")
            original(frames)

        monkeypatch.setattr(session.robots, "show_frame", show_frame)
        with caplog.at_level("ERROR", logger="vsdemo.app"):
            session.play()
            wait_for(lambda: not session.playing, timeout=60, what="the playback to stop")
            # the lock taken: the frame that raised has finished reporting (playing goes False before the status
            # and the log are written; a slow machine shows the gap)
            with session.lock:
                assert "a drawing bug" in session.panel.status.content
                assert "this tab still works" in session.panel.status.content
        assert any(f"tab {session.tab_id}" in r.getMessage() for r in caplog.records)
        assert app.player.alive
        broken["yes"] = False
        session.play()  # the next action plays again, and the message is gone
        wait_for(lambda: session.k > 5, timeout=60, what="the playback to go on")
        with session.lock:  # the frame that set k has written its status too
            assert "a drawing bug" not in session.panel.status.content
    finally:
        tab.close()


def test_a_server_started_by_a_tool_stops_when_the_tool_is_killed():
    """The bench and the soak start servers of their own (``server.stopping_with_me``): a benchmark killed by a
    timeout left its server serving. The tool here starts one, prints its pid, and is killed."""
    port = free_port()
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    tool = ("import subprocess, sys, time; from vsdemo.app.server import stopping_with_me\n"
            f"server = subprocess.Popen([sys.executable, '-m', 'vsdemo', 'serve', '--port', '{port}'], "
            "env=stopping_with_me(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)\n"
            "print(server.pid, flush=True); time.sleep(600)")
    process = subprocess.Popen([sys.executable, "-c", tool], cwd=ROOT, env=env, stdout=subprocess.PIPE, text=True)
    pid = int(process.stdout.readline())
    try:
        wait_for(lambda: _serves(port), 60, "the tool's server")
        process.kill()
        process.wait(30)
        wait_for(lambda: not _alive(pid), 60, "the server to stop with its tool")
    finally:
        process.kill()
        if _alive(pid):
            os.kill(pid, signal.SIGKILL)


def _serves(port: int) -> bool:
    try:
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=2):
            return True
    except OSError:
        return False


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as stat:
            return stat.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def test_vsdemo_serve_stops_cleanly_on_sigint_and_refuses_a_busy_port():
    port = free_port()
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    command = [sys.executable, "-m", "vsdemo", "serve", "--port", str(port)]
    server = subprocess.Popen(command, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                              text=True)
    try:
        line = ""
        deadline = time.monotonic() + 30
        while "serving" not in line and time.monotonic() < deadline:
            line = server.stdout.readline()
        assert f"at http://127.0.0.1:{port}" in line
        busy = subprocess.run(command, cwd=ROOT, env=env, capture_output=True, text=True, timeout=60)
        assert busy.returncode == 1
        assert busy.stderr.strip() == (f"vsdemo: port {port} on 127.0.0.1 is busy (another vsdemo or another "
                                       f"program uses it); choose another with --port")
        assert "Traceback" not in busy.stdout + busy.stderr
        server.send_signal(signal.SIGINT)
        out, _ = server.communicate(timeout=15)
        assert server.returncode == 0
        assert "vsdemo: stopped" in out and "Traceback" not in out
    finally:
        if server.poll() is None:
            server.kill()
            server.wait()


# ---------------------------------------------------------------------------------------------- shapes and estimates

from vsdemo.app import plots as app_plots  # noqa: E402
from vsdemo.app.panel import FEATURES  # noqa: E402
from vsdemo.lessons import catalogue  # noqa: E402
from vsdemo.scenario import FEATURE_TARGETS, load_scenario  # noqa: E402


def test_every_lesson_opens_draws_and_plays_without_error(app):
    tab, session = open_tab(app)
    try:
        for entry in catalogue():
            scenario = load_scenario(entry.path)
            title, kind = entry.title, scenario.target.kind
            session.panel.lesson.value = title
            assert session.error is None, (kind, session.error)
            run = session.runs[0]
            assert run.target.kind == kind
            if kind == "point":  # a stereo rig: its seven laws, no single-camera feature picker
                assert not session.panel.features.visible and session.panel.stereo
            else:
                allowed = set(session.panel.features.options)
                if scenario.task_points is not None:  # a task on some of the points (features.points): "points"
                    assert allowed == {FEATURES["points"]}, title
                else:
                    assert allowed == {label for f, label in FEATURES.items() if kind in FEATURE_TARGETS[f]}, kind
                assert session.panel.features.visible and not session.panel.stereo
            session.seek(run.result.iterations // 2)
            assert "iteration" in session.panel.status.content and "✖" not in session.panel.status.content
    finally:
        tab.close()


def test_playback_never_rebuilds_the_target(app, monkeypatch):
    from vsdemo.scenario import TargetConfig

    tab, session = open_tab(app)
    try:
        calls = []
        original = TargetConfig.build
        monkeypatch.setattr(TargetConfig, "build", lambda self: calls.append(1) or original(self))
        for k in range(0, 60, 3):
            session.seek(k)
        assert calls == []
    finally:
        tab.close()


def test_features_undefined_at_the_goal_are_a_status_message_not_a_crash(app):
    tab, session = open_tab(app)
    try:
        square_moments = load_scenario({"title": "moments of a square", "target": {"kind": "square", "size": 0.2},
                                        "features": {"type": "moments"},
                                        "start": {"cMo": [0.05, -0.04, 0.9, 8.0, -6.0, 25.0]},
                                        "goal": {"cdMo": [0.0, 0.0, 0.75, 0.0, 0.0, 0.0]}})
        with session.lock:
            session._open(square_moments, session.lesson_path)
        assert "undefined at the goal" in session.error
        assert "undefined at the goal" in session.panel.status.content
        assert session.runs == []
        session.panel.features.value = "points x, y (normalised)"  # the learner picks another feature
        assert session.error is None and session.runs[0].result.converged
    finally:
        tab.close()


def test_learned_and_broyden_estimates_show_their_error(app):
    tab, session = open_tab(app)
    try:
        assert "Broyden on-line update" in session.panel.interaction.options
        session.panel.interaction.value = "Broyden on-line update"
        assert session.panel.broyden_alpha.visible and session.panel.broyden_start.visible
        result = session.runs[0].result
        assert result.scenario.control.interaction == "broyden" and result.estimate_error is not None
        assert "L-hat error = " in session.panel.status.content
        assert session.plots.estimate.visible
        session.panel.broyden_alpha.value = 0.3
        assert session.runs[0].scenario.control.broyden_alpha == 0.3
        session.panel.interaction.value = "learned off-line (N test motions)"
        assert session.panel.learned_samples.visible and not session.panel.broyden_alpha.visible
        session.panel.learned_samples.value = 12
        assert session.runs[0].scenario.control.learned_samples == 12
        assert session.runs[0].result.estimate_error is not None
        session.panel.interaction.value = "current L(s)"
        assert not session.plots.estimate.visible and "L-hat error" not in session.panel.status.content
    finally:
        tab.close()


def test_compare_shows_both_images_both_velocities_and_ends_the_shorter_run(app):
    tab, session = open_tab(app)
    try:
        session.panel.lesson.value = ROTATION_TITLE
        session.panel.compare.value = True  # IBVS diverges after 38 iterations, PBVS goes on
        short, long_ = (run.result for run in session.runs)
        assert short.iterations < long_.iterations
        session.seek(session.last)
        assert all(camera.image is not None for camera in session.scene.cameras)  # both frustums show an image
        assert len(session.plots.velocity.series) == 1 + 6  # vx, vy, vz of each run
        assert len(session.plots.rotation.series) == 1 + 6
        t, first, second = session.plots.error.data
        after = t > short.time + 1e-9
        assert after.any() and np.all(np.isinf(first[after])) and np.all(np.isfinite(second))
        velocity = session.plots.velocity.data
        assert np.isinf(velocity[1][-1]) and np.isfinite(velocity[4][-1])
        assert session.plots.features.series[1]["label"] == short.feature_labels[0]
    finally:
        tab.close()


def test_feature_plot_is_labelled_by_the_core():
    assert [s["label"] for s in app_plots.feature_series("lines", ("rho1", "theta1", "rho2", "theta2"))] == [
        "rho1", "theta1", "rho2", "theta2"]
    strokes = [s["stroke"] for s in app_plots.feature_series("points", ("x1", "y1", "x2", "y2"))]
    assert strokes[0] == strokes[1] != strokes[2] == strokes[3]  # one colour per point, as in the image


# ---------------------------------------------------------------------------------------------- camera images

from vsdemo import views as core_views  # noqa: E402
from vsdemo.stereo import figures as study_figures, phase as study_phase  # noqa: E402
from vsdemo.app import image_view as app_image_view  # noqa: E402
from vsdemo.app import frames as app_frames  # noqa: E402
from vsdemo.app.session import CAMERA_IMAGES  # noqa: E402
from vsdemo.vision import layers as core_layers  # noqa: E402
from vsdemo.vision import processing as core_processing  # noqa: E402

MEASURED_TITLE = load_lesson("ibvs-on-measured-features").title
POLYGON_TITLE = load_lesson("moments").title


def test_the_rendered_camera_image_replaces_the_schematic_one_on_the_frustum_and_in_the_panel(app):
    tab, session = open_tab(app)
    try:
        assert not session.rendered_view and session.camera_image.value == CAMERA_IMAGES["schematic"]
        session.seek(30)
        frustum_schematic = np.array(session.scene.cameras[0].image)
        panel_schematic = np.array(session.panel_shown)
        assert session.panel_shown.goes_as_svg and session.image_svg.visible and not session.image.visible
        tab.set_value(session.camera_image, CAMERA_IMAGES["rendered"])  # as the browser sends the pick
        wait_for(lambda: session.rendered_view, what="the rendered view")
        with session.lock:
            frustum = np.array(session.scene.cameras[0].image)
            panel = np.array(session.panel_shown)
            assert not session.panel_shown.goes_as_svg and session.image.visible and not session.image_svg.visible
        assert frustum.shape == frustum_schematic.shape and not np.array_equal(frustum, frustum_schematic)
        assert panel.shape == panel_schematic.shape and not np.array_equal(panel, panel_schematic)
        run = session.runs[0]
        rendered = core_views.rendered_image(run.scenario, run.target, run.result.cMo[30], seed=30)
        camera = run.scenario.camera
        expected = app_image_view.camera_view(camera.width, camera.height, run.outline(30), run.track[30],
                                              run.track_front[30], background=rendered)
        sent = np.asarray(app_frames.encode(expected, app_frames.jpeg_quality(session.scene.cameras[0])))
        assert np.array_equal(frustum, sent)  # the core's render, with rings on the feature points, as sent
        gray = np.mean(np.all(expected == expected[..., :1], axis=2))
        assert gray > 0.9  # the picture is the gray camera image (the rings are the colour)
        session.set_rendered_view(False)
        assert np.array_equal(np.array(session.scene.cameras[0].image), frustum_schematic)
    finally:
        tab.close()


def test_a_measured_feature_lesson_opens_on_the_rendered_image_and_renders_each_frame_once(app):
    tab, session = open_tab(app)
    try:
        session.panel.lesson.value = MEASURED_TITLE
        assert session.rendered_view and session.camera_image.value == CAMERA_IMAGES["rendered"]
        run = session.runs[0]
        for k in (0, 5, 10, 5, 0, 10):
            session.seek(k)
        assert run.renders_made <= 3  # frames 0, 5 and 10, each rendered once (the cache may already hold them)
        session.panel.lesson.value = ROTATION_TITLE
        assert not session.rendered_view
    finally:
        tab.close()


@pytest.mark.parametrize("title", ["IBVS with four points", POLYGON_TITLE])
def test_the_processing_tab_shows_every_layer_with_the_cores_numbers(app, title):
    tab, session = open_tab(app)
    try:
        session.panel.lesson.value = title
        session.seek(20)
        run = session.runs[0]
        gray = run.rendered(20)
        assert run.style == ("blob" if run.target.kind == "polygon" else "dots")
        seen = set()
        for key, label in core_layers.LAYERS.items():
            session.processing.picker.value = label
            layer = session.processing.layer
            assert layer is not None and layer.key == key, key
            assert layer.image.shape == (480, 640, 3)
            picture = np.array(session.processing.image.image)
            assert picture.shape == (360, 480, 3)
            seen.add(picture.tobytes())
            assert "iteration 20" in session.processing.caption.content and "✖" not in session.panel.status.content
        assert len(seen) == len(core_layers.LAYERS)  # every layer is a picture of its own
        session.processing.picker.value = core_layers.LAYERS["histogram"]
        valley = core_processing.valley_threshold(core_processing.histogram(gray))
        assert session.processing.layer.values["threshold"] == valley.threshold
        assert f"T = {valley.threshold}" in session.processing.caption.content
        session.processing.picker.value = core_layers.LAYERS["regions"]
        n, _ = cv2.connectedComponents((gray <= valley.threshold).astype(np.uint8), connectivity=8)
        assert session.processing.layer.values["regions"] == n - 1 == (1 if run.style == "blob" else 4)
        session.processing.picker.value = core_layers.LAYERS["moments"]
        assert "α" in session.processing.caption.content
        made = session.processing.layers_made
        session.seek(20)
        assert session.processing.layers_made == made  # the same frame and layer: not made again
        session.seek(21)
        assert session.processing.layers_made == made + 1
    finally:
        tab.close()


def test_ten_tabs_play_the_rendered_image_at_once(app):
    tabs = [LoadTab(app.port) for _ in range(10)]
    try:
        wait_for(lambda: len(app.sessions) == 10 and all(s.runs for s in app.sessions.values()), timeout=30,
                 what="ten sessions")
        for s in app.sessions.values():
            s.set_rendered_view(True)
        pressed = press_play(app, tabs)
        # every tab moves and receives new rendered images while it plays, however many this machine can send it
        # (the rates themselves are in `vsdemo bench`, classroom)
        wait_for(lambda: all((t.last_value() or 0.0) > 0 and t.camera_images_between(pressed, math.inf) >= 2
                             for t in tabs), timeout=120, what="rendered frames in every tab")
        assert all(s.rendered_view for s in app.sessions.values())
    finally:
        for tab in tabs:
            tab.close()


# ---------------------------------------------------------------------------------------------- two views, stereo

STEREO_TITLE = load_lesson("stereo-seven-laws").title
EPIPOLAR_TITLE = load_lesson("epipolar-geometry").title
HOMOGRAPHY_TITLE = load_lesson("homography-decomposition").title


def test_a_stereo_lesson_shows_both_cameras_both_images_and_the_seven_laws(app):
    from vsdemo.app.panel import STEREO_LAWS
    from vsdemo.geometry import inverse

    tab, session = open_tab(app)
    try:
        session.panel.lesson.value = STEREO_TITLE
        panel, run = session.panel, session.runs[0]
        # the 3D view frames the rig's small scene (the point, the start and the goal rig), not the default 1 m one
        look_at = np.array(session.client.camera.look_at)
        assert np.linalg.norm(look_at - inverse(run.scenario.cMo)[:3, 3]) < 0.5
        assert np.linalg.norm(np.array(session.client.camera.position) - look_at) < 1.5
        assert tuple(panel.law.options) == tuple(STEREO_LAWS.values()) and panel.inverse.visible
        assert not panel.features.visible and not panel.interaction.visible and panel.rig_error.visible
        assert run.label == "2. Simplified stereo 2D point"
        # the run's frustum is the true left camera, its child the right one, a baseline apart
        assert session.scene.right_cameras[0] is not None
        wMl, wMr = core_views.stereo_world_cameras(run.result)
        np.testing.assert_allclose(run.wMc, wMl)
        np.testing.assert_allclose(wMl[0] @ run.lMr, wMr[0], atol=1e-12)
        np.testing.assert_allclose(session.scene.right_cameras[0].position, run.lMr[:3, 3])
        # the start gizmo is the end-effector frame
        np.testing.assert_allclose(session.scene.start.position, inverse(run.scenario.cMo)[:3, 3], atol=1e-9)
        session.seek(450)
        image = np.asarray(session.panel_shown)
        assert image.shape[1] == 480 and image.shape[0] > 180  # two 240 x 180 images and the text strip
        left, right = image[:180, :240], image[:180, 240:]
        assert left.std() > 5 and right.std() > 5
        assert "keeps turning about its optical axis" in panel.status.content
        assert "Stereo rig." in session.two_view_text.content and session.two_view_text.visible
        rays = session.scene.rays[0].points
        np.testing.assert_allclose(rays[0, 0], wMl[450, :3, 3])   # the left centre ...
        np.testing.assert_allclose(rays[0, 1], 0.0, atol=1e-12)     # ... to the point, at the world origin
        np.testing.assert_allclose(rays[2, 1], wMr[450, :3, 3])   # and the baseline to the right centre
    finally:
        tab.close()


def test_stereo_compare_and_the_rig_error_switch(app):
    tab, session = open_tab(app)
    try:
        session.panel.lesson.value = STEREO_TITLE
        session.panel.compare.value = True
        assert session.panel.compare_with.value == "law 1. Stereo 2D point"
        first, second = (study_figures(run.result) for run in session.runs)
        assert first["omega_z_secondary"] > 0.05 > 1e-3 > second["omega_z_secondary"]
        session.panel.compare_with.value = "rig: perfectly calibrated"
        assert session.runs[1].label.endswith("perfect rig")
        assert study_figures(session.runs[1].result)["image_error_positioning"] < 0.01
        session.panel.compare_with.value = "no secondary task"
        assert study_phase(session.runs[1].result).max() == 0 and study_phase(session.runs[0].result).max() == 1
        assert session.runs[1].label == "2. Simplified stereo 2D point (no secondary task)"
        session.panel.compare.value = False
        session.panel.rig_error.value = 0.0
        assert study_figures(session.runs[0].result)["omega_z_positioning"] < 1e-6
        session.panel.rig_error.value = 2.0                     # twice the error: the rotation doubles
        assert round(study_figures(session.runs[0].result)["omega_z_positioning"], 3) == 0.126
        session.panel.inverse.value = "plain pseudo-inverse L⁺"
        session.panel.rig_error.value = 1.0
        session.panel.law.value = "1. Stereo 2D point"
        assert session.runs[0].result.stop_reason == "diverged" and "plain L⁺" in session.runs[0].label
    finally:
        tab.close()


def test_the_epipolar_lesson_draws_the_lines_and_follows_the_dragged_camera(app):
    from vsdemo import views

    tab, session = open_tab(app)
    try:
        session.panel.lesson.value = EPIPOLAR_TITLE
        assert session.two_view_text.visible and "Essential matrix" in session.two_view_text.content
        run = session.runs[0]
        frame = session._view_frame(0, [0])
        assert len(frame.lines) == 4 and all(segment is not None for segment, _, _ in frame.lines)
        # each drawn line passes through the current image of its point
        for (segment, _, _), point in zip(frame.lines, run.track[0]):
            direction = segment[1] - segment[0]
            offset = point - segment[0]
            assert abs(direction[0] * offset[1] - direction[1] * offset[0]) / np.linalg.norm(direction) < 1e-6
        before = session.two_view_text.content
        gizmo = session.scene.start
        session._start_moved(np.array(gizmo.wxyz), np.array(gizmo.position) + (0.1, 0.0, 0.0), "update")
        assert session.two_view_text.content != before
        moved = views.epipolar_view(run.scenario.camera, run.scenario.cdMo, run.scenario.camera,
                                    session.runs[0].result.cMo[0], run.target.points)
        assert f"{moved.baseline * 1000:.1f} mm" in session.two_view_text.content
    finally:
        tab.close()


def test_the_homography_lesson_shows_its_candidates_as_ghost_cameras(app):
    from vsdemo.app.two_views import CANDIDATE_COLORS
    from vsdemo.geometry import inverse

    tab, session = open_tab(app)
    try:
        session.panel.lesson.value = HOMOGRAPHY_TITLE
        ghosts = session.scene.ghosts
        assert len(ghosts) == 4
        colors = [tuple(int(c) for c in frustum.color) for frustum, _ in ghosts]
        assert colors.count(CANDIDATE_COLORS["true"]) == 1 and colors.count(CANDIDATE_COLORS["visible"]) == 1
        true = ghosts[colors.index(CANDIDATE_COLORS["true"])][0]
        np.testing.assert_allclose(true.position, inverse(session.runs[0].result.cMo[0])[:3, 3], atol=1e-9)
        assert "2 pass the visibility test" in session.two_view_text.content
        session.seek(200)  # the ghosts follow the frame
        ghosts = session.scene.ghosts
        colors = [tuple(int(c) for c in frustum.color) for frustum, _ in ghosts]
        true = ghosts[colors.index(CANDIDATE_COLORS["true"])][0]
        np.testing.assert_allclose(true.position, inverse(session.runs[0].result.cMo[200])[:3, 3], atol=1e-9)
        session.panel.lesson.value = ROTATION_TITLE
        assert session.scene.ghosts == [] and not session.two_view_text.visible
    finally:
        tab.close()


def test_an_eye_to_hand_lesson_keeps_the_camera_still_and_moves_the_target(app):
    from vsdemo import views

    tab, session = open_tab(app)
    try:
        session.panel.lesson.value = load_lesson("eye-to-hand").title
        scene, run = session.scene, session.runs[0]
        assert scene.fixed_camera
        session.seek(0)
        camera_at_start, target_at_start = np.array(scene.cameras[0].position), np.array(scene.target_frame.position)
        session.seek(session.last)
        np.testing.assert_allclose(scene.cameras[0].position, camera_at_start)
        np.testing.assert_allclose(scene.target_frame.position, 0.0, atol=2e-3)  # the target reached its goal
        assert np.linalg.norm(target_at_start) > 0.1
        # the gizmo is the target's start; dragging it starts the run from there
        np.testing.assert_allclose(scene.start.position, target_at_start, atol=1e-9)
        moved = np.array(scene.start.position) + (0.05, 0.0, 0.0)
        session._start_moved(np.array(scene.start.wxyz), moved, "update")
        np.testing.assert_allclose(session.runs[0].path[0], moved, atol=1e-9)
        wMc, _ = views.world_poses(session.runs[0].scenario, session.runs[0].result.cMo)
        np.testing.assert_allclose(wMc[0], np.linalg.inv(run.scenario.cdMo), atol=1e-12)
    finally:
        tab.close()


def test_a_start_dragged_in_a_closed_lesson_does_not_land_in_the_next(app):
    tab, session = open_tab(app)
    try:
        session.panel.lesson.value = EPIPOLAR_TITLE
        from vsdemo.app.tab_state import StartDragged

        # a drag tagged with the previous lesson
        session.dispatch(StartDragged((0.3, 0.0, 1.0, 0.0, 0.0, 0.0), "update", generation=session.generation - 1))
        assert session.start is None and session.runs[0].result.iterations == 419
    finally:
        tab.close()


def test_stereo_settings_follow_the_lesson_and_compare_from_as_printed(app):
    from vsdemo.scenario import load_scenario

    tab, session = open_tab(app)
    try:
        path = find_lesson("stereo-seven-laws")
        with session.lock:
            session._open(load_scenario(path).with_overrides({"calibration": None}), path)
        assert session.panel.rig_error.value == 0.0 and session.panel.rig_error.disabled
        assert "||s - s*|| = " in session.panel.status.content and " px" in session.panel.status.content
        with session.lock:
            session._open(load_scenario(path).with_overrides({"control.law": "point_2d_z_direct",
                                                              "control.as_printed": True}), path)
        assert session.panel.rig_error.value == 1.0 and not session.panel.rig_error.disabled
        session.panel.compare.value = True
        assert session.error is None and len(session.runs) == 2
        assert session.runs[1].scenario.control.as_printed is False and session.runs[0].scenario.control.as_printed
    finally:
        tab.close()


def test_eye_to_hand_compare_moves_a_target_per_run(app):
    tab, session = open_tab(app)
    try:
        session.panel.lesson.value = load_lesson("eye-to-hand").title
        session.panel.compare.value = True
        assert len(session.scene.compare_targets) == 1
        session.seek(100)
        second = session.runs[1]
        np.testing.assert_allclose(session.scene.compare_targets[0].position, second.target_positions[100])
        session.panel.compare.value = False
        assert session.scene.compare_targets == []
    finally:
        tab.close()


def test_the_triangulation_lesson_draws_the_triangulated_corners_and_their_rays(app):
    tab, session = open_tab(app)
    try:
        session.panel.lesson.value = load_lesson("triangulation").title
        scene = session.scene
        assert len(scene.triangulated) == 4 and all(point.visible for point in scene.triangulated)
        corners = session.runs[0].target.points
        drawn = np.array([point.position for point in scene.triangulated])
        assert np.abs(drawn - corners).max() < 0.02                    # a few mm of error at 350 mm apart
        assert scene.triangulation_rays.points.shape == (8, 2, 3)     # two rays per corner
        assert "mean 3D error **3.7 mm**" in session.two_view_text.content
        session.seek(session.last)                                     # at the goal: no baseline, no depth
        assert not any(point.visible for point in scene.triangulated)
        assert "too close to give a depth" in session.two_view_text.content
    finally:
        tab.close()


def test_a_rig_error_factor_out_of_range_is_a_status_message(app):
    tab, session = open_tab(app)
    try:
        session.panel.lesson.value = STEREO_TITLE
        before = session.runs[0].result
        tab.set_value(session.panel.rig_error, -1.0)             # what a client could send past the range
        wait_for(lambda: "✖" in session.panel.status.content, what="the refusal in the status")
        assert "Rig error × (lesson's) = -1: must be between 0 and 5" in session.error and session.runs[0].result is before
    finally:
        tab.close()


def test_dragging_the_stereo_rig_starts_the_run_from_there(app):
    from vsdemo.geometry import inverse

    tab, session = open_tab(app)
    try:
        session.panel.lesson.value = STEREO_TITLE
        gizmo = session.scene.start
        moved = np.array(gizmo.position) + (0.03, -0.02, 0.0)
        session._start_moved(np.array(gizmo.wxyz), moved, "update")
        run = session.runs[0]
        np.testing.assert_allclose(inverse(run.result.cMo[0])[:3, 3], moved, atol=1e-9)   # the end-effector
        np.testing.assert_allclose(run.wMc[0], inverse(run.result.cMo[0]) @ run.scenario.stereo.true_rig.eMl, atol=1e-9)
        assert session.error is None and run.result.stop_reason == "max_iterations"
    finally:
        tab.close()


def test_a_change_of_a_setting_leaves_a_faded_ghost_of_the_run_before_it(app):
    tab, session = open_tab(app)
    try:
        assert session.ghost is None and session.scene.ghost_path is None  # a new lesson: nothing before it
        before = session.runs[0]
        session.panel.gain.value = 1.0  # double the gain
        assert session.ghost is before
        np.testing.assert_allclose(session.scene.ghost_path.points[0, 0], before.path[0])
        series = [s["label"] for s in session.plots.error.series]
        assert series[-1] == "before the change"
        session.seek(session.last)  # the new run ends first: the ghost's error is drawn to its own end
        ghost_column = np.asarray(session.plots.error.data[-1])
        finite = ghost_column[np.isfinite(ghost_column)]
        assert finite[0] == before.result.error_norm[0] and len(ghost_column) > session.last
        assert session.runs[0].result.iterations < before.result.iterations / 1.5  # λ doubled: about half as long
        session.open_lesson_by_title(ROTATION_TITLE)
        assert session.ghost is None and session.scene.ghost_path is None
        assert "before the change" not in [s["label"] for s in session.plots.error.series]
    finally:
        tab.close()


def test_a_link_asking_for_a_run_too_long_for_a_shared_server_is_refused_before_it_runs(app):
    tab, session = open_tab(app)
    try:
        session.apply_link("?lesson=rotation-180&set=control.max_iterations%3D1000000")
        assert "control.max_iterations = 1000000" in session.error and "at most 20000" in session.error
        assert session.runs and session.runs[0].result.scenario.control.max_iterations <= 20000
        session.apply_link("?lesson=no-such-lesson")
        assert 'no lesson "no-such-lesson"' in session.error
        session.apply_link("?lesson=rotation-180&set=control.gain%3D0.8")
        assert session.error is None and session.runs[0].scenario.control.gain == 0.8
        assert session.base.title == ROTATION_TITLE and session.share.link.value.endswith("control.gain%3D0.8")
    finally:
        tab.close()


def test_the_link_of_a_variant_opens_that_variant_named_in_the_variant_box(app):
    """The teacher's walk: a shared link reproduced the run but the Variant box then said "no variant"."""
    tab, session = open_tab(app)
    other, copy = open_tab(app)
    try:
        session.apply_link("?lesson=tracking-moving-target")
        session.panel.variant.value = session.panel.variants["PI"]
        wait_for(lambda: session.state.variant == "PI" and session.runs and session.state.simulation.in_flight is None,
                 what="the PI variant")
        link = session.share.link.value
        assert "control.tracking" in link
        copy.apply_link(link)
        wait_for(lambda: copy.state.variant == "PI" and copy.runs, what="the link's run")
        assert copy.panel.variant.value == session.panel.variant.value == "PI (mu = 0.02)"
        assert copy.runs[0].label == "PI (mu = 0.02)" and copy.runs[0].result is session.runs[0].result  # shared
        # a link of settings of its own names no variant, and its run is named by its law (not the lesson's own
        # variant's label, "P: proportional")
        copy.apply_link("?lesson=tracking-moving-target")  # the lesson alone: its own run, named as it says
        wait_for(lambda: copy.state.variant is None and copy.runs and copy.runs[0].label == "P: proportional",
                 what="the lesson's own run")
        copy.apply_link("?lesson=tracking-moving-target&set=control.gain%3D2.0")
        wait_for(lambda: copy.runs and copy.runs[0].scenario.control.gain == 2.0, what="the gain 2 run")
        assert copy.state.variant is None and copy.panel.variant.value == "the lesson (no variant)"
        assert copy.runs[0].label != "P: proportional"
    finally:
        tab.close()
        other.close()


def test_compare_runs_up_to_four_runs_each_with_one_setting_changed(app):
    tab, session = open_tab(app)
    try:
        panel = session.panel
        panel.compare.value = True
        panel.compare_with.value = "law: PBVS"
        panel.compare_more[0].value = "gain: ×2"
        panel.compare_more[1].value = "depth: desired Z*"
        labels = [run.label for run in session.runs]
        assert len(labels) == len(set(labels)) == 4, labels
        first, pbvs, faster, desired = (run.scenario for run in session.runs)
        assert pbvs.control.law == "pbvs" and faster.control.gain == 2 * first.control.gain
        assert desired.control.depth == "desired"
        assert session.runs[2].result.iterations < session.runs[0].result.iterations  # twice the gain: sooner
        assert len(session.scene.cameras) == len(session.scene.predicted_paths) == 4
        assert len(session.plots.velocity.series) == 1 + 4 * 3  # vx, vy, vz of each run
        assert session.panel.status.content.count("vs-status-headline") == 4
        assert "different features" in session.plots.error.title  # PBVS's pose error with the image errors
        panel.compare_more[0].value = "(none)"
        panel.compare_more[1].value = "(none)"
        assert len(session.runs) == 2 and len(session.scene.cameras) == 2
    finally:
        tab.close()


def test_a_lesson_measured_in_the_image_compares_with_a_run_it_can_make(app):
    tab, session = open_tab(app)
    try:
        session.open_lesson_by_title(load_lesson("ibvs-on-measured-features").title)
        assert session.panel.compare_with.value == "L-hat: desired L(s*)"  # PBVS would need a pose estimate
        assert not session.panel.compare.value  # a new lesson opens with one run
        assert session.panel.noise.disabled and "measurement.image_noise" in session.panel.noise.hint
        session.open_lesson_by_title(load_lesson("ibvs-four-points").title)
        assert not session.panel.noise.disabled  # projected features: the pixel noise acts
    finally:
        tab.close()
