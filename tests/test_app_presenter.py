"""The session as the presenter of its tab's state (``vsdemo/app/session.py`` over ``tab_state.py``): a simulation
runs outside the tab's lock, changes made meanwhile only change the state, and a burst of them costs the
simulation running and one more, of the newest settings."""

from __future__ import annotations

import sys
import threading
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from test_app import app, open_tab, wait_for  # noqa: E402,F401  (app: the fixture)

from vsdemo.app import session as session_module  # noqa: E402
from vsdemo.app.tab_state import problems  # noqa: E402


def test_changes_while_a_simulation_runs_wait_without_the_lock_and_give_one_more_simulation(app, monkeypatch):
    tab, session = open_tab(app)
    try:
        simulated, release, running = [], threading.Event(), threading.Event()
        shared_run = session_module._shared_run

        def slow_shared_run(label, scenario):
            simulated.append(scenario.control.gain)
            if len(simulated) == 1:  # the first one is slow: the others come while it runs
                running.set()
                assert release.wait(30)
            return shared_run(label, scenario)

        monkeypatch.setattr(session_module, "_shared_run", slow_shared_run)
        first = threading.Thread(target=lambda: setattr(session.panel.gain, "value", 0.6), daemon=True)
        first.start()
        assert running.wait(30)
        for gain in (0.7, 0.8, 0.9):  # each returns at once: the simulation running holds no lock
            session.panel.gain.value = gain
        assert session.state.simulation.pending and session.runs[0].scenario.control.gain == 0.5
        with session.lock:  # free: the player and the other widgets go on meanwhile
            session.seek(10)
        release.set()
        first.join(30)
        assert not first.is_alive()
        assert simulated == [0.6, 0.9]  # the one running, then one of the newest settings
        assert session.runs[0].scenario.control.gain == 0.9 and session.ghost is not None
        state = session.state
        assert problems(state) == [] and state.simulation.in_flight is None and not state.simulation.pending
        assert session.k == 0 and session.simulations == 3  # the lesson's run, then the two
    finally:
        tab.close()


def test_no_folder_or_tab_of_the_page_holds_the_session():
    """The folders and tabs get ``dispatch`` (or the Basin tab its ``BasinHooks``), never the session: only the
    server (which makes the sessions) and the load tools that count what they draw name it."""
    import ast

    app_dir = Path(__file__).resolve().parent.parent / "vsdemo" / "app"
    allowed = {"session.py", "server.py", "load.py", "soak.py"}
    holders = []
    for path in sorted(app_dir.glob("*.py")):
        if path.name in allowed:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module == "session" and node.level == 1:
                holders.append(f"{path.name}:{node.lineno} imports the session module")
            elif isinstance(node, ast.Attribute) and node.attr == "session" and isinstance(node.value, ast.Name) \
                    and node.value.id == "self":
                holders.append(f"{path.name}:{node.lineno} keeps self.session")
    assert holders == []
