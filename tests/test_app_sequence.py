"""The sequence test (issue 14): every lesson opened one after another in ONE tab shows what a tab opened fresh
on that lesson shows: the same scene nodes with the same poses (to 1e-9), visibility and props, the same GUI
(values, options, visibility, disabled, markdown and HTML, images byte for byte, plots), the same panels and the
same 3D view.

One App runs in this process. The sequence tab opens each lesson of ``vsdemo.lessons.catalogue()`` in turn as a
browser does: it sets the "Lesson" dropdown (the browser's ``GuiUpdateMessage``).

What "fresh" is: a new tab whose session was built on the lesson itself, with nothing opened before it.
``App._connect`` builds every new tab's ``Session`` on ``App.lesson_path``; setting it to the lesson's file
before the tab connects is ``vsdemo serve lessons/<name>.toml`` opened in a new browser tab, without starting
a server per lesson (which would add its start-up and nothing else: tabs share no state but the Basin tab's
finished maps, ``basin_tab.MAPS``, keyed by the exact scenario and axes). A tab that opened the default lesson
and switched once would itself be a sequence of two.

Both tabs are ``vsdemo.app.load.LoadTab``: websocket clients that apply what they receive as viser's web
client does (``TabMirror``). A tab is compared once it is settled: its session idle (no re-simulation, no
sweep running), everything queued for it arrived (``LoadTab.sync``) and no message for 0.3 s since.

What may differ, and why it is ignored:
- uuids, owner ids and viser's order numbers name one connection (``TabMirror.snapshot`` drops them; the order
  of each container's children is compared instead);
- the content of a GUI element that is not shown (hidden, or in a hidden folder): only its visibility is
  compared; a hidden element shows nothing, and what makes it visible writes its content (a hidden plot keeps
  the data of the last lesson that drew it, until a lesson that shows it draws its own);
- the Basin tab's line under a finished map says how long the sweep took, and for the second tab to ask for
  the same map that it was "already made, shared by the tabs" (``basin_tab.MAPS``): the time is a measurement,
  the words say where the map came from. The map itself, its legend and cells are compared.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path
from typing import Any

import pytest

from vsdemo.app import App
from vsdemo.app.load import LoadTab, TabMirror, differences, wait_quiet
from vsdemo.lessons import catalogue, find_lesson

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_app import free_port, wait_for  # noqa: E402

pytestmark = pytest.mark.filterwarnings("ignore:Queued a .* on a closed connection")
QUIET_S = 0.3
#: the Basin tab's line under a finished map: "1271 starts in 8.4 s (a map already made, shared by the tabs), law ..."
SWEEP_TIME = re.compile(r"starts in [0-9.]+ s( \(a map already made, shared by the tabs\))?")


def open_tab(app: App) -> tuple[LoadTab, Any]:
    """A new tab on ``app`` and its session (built on ``app.lesson_path``)."""
    before = set(app.sessions)
    tab = LoadTab(app.port)
    new = wait_for(lambda: set(app.sessions) - before, 60, "a session for the new tab")
    return tab, app.sessions[new.pop()]


def settle(*tabs: tuple[LoadTab, Any], quiet: bool = True) -> None:
    """Wait until each (tab, session) is idle and its tab has received all it was sent, then (``quiet``) until
    no tab has received anything for QUIET_S."""
    while True:
        counts = []
        for tab, session in tabs:
            wait_for(lambda: not session.basin.running, 120, "the Basin tab's sweep")
            with session.lock:  # an action under way (a lesson opening, a re-simulation) holds it
                counts.append(session.simulations)
            tab.sync(session.client)
        if quiet:
            wait_quiet([tab for tab, _ in tabs], QUIET_S)
        if all(session.simulations == n and not session.basin.running for (_, session), n in zip(tabs, counts)):
            return


def seen(snapshot: dict[str, Any]) -> dict[str, Any]:
    """The snapshot as the page shows it: hidden GUI elements reduced to their type and visibility, the Basin
    tab's sweep time and provenance taken out (the reasons are in the module's docstring)."""
    gui = snapshot["gui"]
    panels = snapshot["panels"]

    def visible(path: str) -> bool:
        """It and the folders and panel it is in are visible (a label may hold a "/": ancestors by prefix)."""
        above = [p for p in gui if path.startswith(p + "/")] + [p for p in panels if path.startswith(p + "/")]
        return all((gui.get(p) or {"props": panels[p]})["props"].get("visible", True) for p in [path, *above])

    shown = {}
    for path, element in gui.items():
        if not visible(path):
            shown[path] = {"type": element["type"], "visible": False}
            continue
        props = dict(element["props"])
        if isinstance(props.get("content"), str):
            props["content"] = SWEEP_TIME.sub("starts in (time) s", props["content"])
        shown[path] = {**element, "props": props}
    return {**snapshot, "gui": shown}


@pytest.fixture(scope="module")
def app():
    app = App(find_lesson(None), port=free_port())
    yield app
    app.stop()


def compare(sequence: LoadTab, fresh: LoadTab, name: str, when: str, failures: list[str]) -> None:
    assert not sequence.errors and not fresh.errors, (sequence.errors, fresh.errors)
    found = differences(seen(sequence.snapshot()), seen(fresh.snapshot()), limit=12)
    if found:
        failures.append(f"{name} {when} (in sequence / fresh):\n    " + "\n    ".join(found))


def seek_to_end(tab: LoadTab, session) -> None:
    """Drag the "Iteration" slider to the run's last iteration, as the browser sends it (a tab with no run, its
    status saying why, has nothing to seek)."""
    if session.runs:
        last = session.last
        tab.set_input("Iteration", last)
        wait_for(lambda: session.k == last, 60, "the last iteration")


def test_every_lesson_opened_in_sequence_shows_what_a_fresh_tab_on_it_shows(app):
    """Each lesson is compared as it opens and at its run's last iteration; then the sequence tab ticks Compare
    (a second run: its cameras, paths and plot curves) before it opens the next lesson, which must show none
    of it."""
    default_path = app.lesson_path
    sequence, session = open_tab(app)
    failures: list[str] = []
    try:
        settle((sequence, session))
        for entry in catalogue():
            sequence.set_input("Lesson", entry.title)
            wait_for(lambda: session.base.title == entry.title, 60, f"the tab to open {entry.name}")
            settle((sequence, session), quiet=False)
            app.lesson_path = entry.path
            try:
                fresh, fresh_session = open_tab(app)
            finally:
                app.lesson_path = default_path
            try:
                settle((sequence, session), (fresh, fresh_session))
                compare(sequence, fresh, entry.name, "as it opens", failures)
                seek_to_end(sequence, session)
                seek_to_end(fresh, fresh_session)
                settle((sequence, session), (fresh, fresh_session))
                compare(sequence, fresh, entry.name, "at its last iteration", failures)
            finally:
                fresh.close()
            if not sequence.snapshot()["gui"]["main/Compare"]["value"]:  # (ticked still: a difference found)
                simulations = session.simulations
                sequence.set_input("Compare", True)
                wait_for(lambda: session.simulations > simulations or session.error, 60, "the compared run")
                settle((sequence, session), quiet=False)
    finally:
        sequence.close()
    assert not failures, "a lesson opened in sequence differs from the same lesson opened fresh:\n" + \
        "\n".join(failures)


def test_the_mirror_holds_what_the_browser_holds():
    """A node re-created under its name keeps its pose and visibility (viser's client keeps them); its removal
    takes them away; a GUI element is found by its place, its updates applied, a prop it lacks dropped; what
    is hidden shows only that it is hidden."""
    mirror = TabMirror()
    goal = {"type": "FrameMessage", "name": "/goal", "owner": "7", "virtual": False, "props": {"show_axes": False}}
    mirror.apply(goal)
    mirror.apply({"type": "SetOrientationMessage", "name": "/goal", "owner": "7", "wxyz": [0.0, 1.0, 0.0, 0.0]})
    mirror.apply({"type": "SetSceneNodeVisibilityMessage", "name": "/goal", "owner": "7", "visible": False})
    mirror.apply(goal)  # removed and re-created in one window: the server's buffer kept only the creation
    assert mirror.pose("/goal")["wxyz"] == (0.0, 1.0, 0.0, 0.0) and not mirror.shown("/goal")
    mirror.apply({"type": "RemoveSceneNodeMessage", "name": "/goal", "owner": "7"})
    mirror.apply(goal)
    assert mirror.pose("/goal")["wxyz"] == (1.0, 0.0, 0.0, 0.0) and mirror.shown("/goal")

    folder = {"type": "GuiFolderMessage", "uuid": "f", "container_uuid": "root",
              "props": {"order": 2.0, "label": "Setup", "visible": False, "expand_by_default": True}}
    gain = {"type": "GuiNumberMessage", "uuid": "g", "value": 0.5, "container_uuid": "f",
            "props": {"order": 3.0, "label": "Gain", "visible": True, "disabled": False}}
    lesson = {"type": "GuiDropdownMessage", "uuid": "l", "value": "a", "container_uuid": "root",
              "props": {"order": 1.0, "label": "Lesson", "visible": True, "disabled": False, "options": ["a", "b"]}}
    for message in (gain, folder, lesson):
        mirror.apply(message)
    mirror.apply({"type": "GuiUpdateMessage", "uuid": "g", "updates": {"value": 1.5, "no_such_prop": 1}})
    snapshot = mirror.snapshot()
    assert snapshot["children"]["main"] == ["Lesson", "Setup"]  # by viser's order, which is then dropped
    assert snapshot["gui"]["main/Setup/Gain"] == {"type": "GuiNumberMessage", "value": 1.5, "props": {
        "label": "Gain", "visible": True, "disabled": False}}
    assert seen(snapshot)["gui"]["main/Setup/Gain"] == {"type": "GuiNumberMessage", "visible": False}
    assert differences(snapshot, snapshot) == []
