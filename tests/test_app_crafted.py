"""Crafted widget values (issue 15): a websocket client can send any value for a dropdown, a number or a slider.

A browser keeps to a widget's options and to its min..max; a client speaking viser's protocol (``Tab`` of
``test_app.py``) can send an unknown option, a number out of range, NaN or a fraction for a whole number.
Each is refused like a bad setting: the status says what is allowed, the widget goes back to its last
good value, the last run stays, and the tab keeps working.
"""

from __future__ import annotations

import html
import math
import sys
from pathlib import Path

import pytest

from vsdemo.app import App
from vsdemo.app.panel import LAWS
from vsdemo.lessons import find_lesson, load_lesson
from vsdemo.scenario import ScenarioError

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_app import free_port, open_tab, wait_for  # noqa: E402

pytestmark = pytest.mark.filterwarnings("ignore:Queued a .* on a closed connection")
SCARA_TITLE = load_lesson("scara-four-schemes").title


@pytest.fixture
def app():
    app = App(find_lesson(None), port=free_port())
    yield app
    app.stop()


def refused(tab, session, handle, value, *words):
    """Send ``value`` for ``handle`` as a client would; wait for the refusal in the status; return it."""
    good, result = handle.value, session.runs[0].result
    tab.set_value(handle, value)
    wait_for(lambda: session.error is not None and all(w in session.error for w in words),
             what=f"the refusal of {value!r} for {handle.label}")
    wait_for(lambda: handle.value == good, what=f"{handle.label} back to {good!r}")
    # the status is written right after the error, under the session's lock this thread does not hold
    wait_for(lambda: "✖" in session.panel.status.content and html.escape(words[0]) in session.panel.status.content,
             what=f"the refusal of {value!r} in the status")
    assert session.runs[0].result is result  # the last good run stays
    return session.error


def test_a_dropdown_value_outside_its_options_is_refused_and_the_tab_keeps_working(app):
    tab, session = open_tab(app)
    try:
        panel = session.panel
        error = refused(tab, session, panel.law, "bogus", 'Law = "bogus"', "is not one of", '"PBVS (position-based)"')
        assert panel.read_setup().law == "ibvs"
        refused(tab, session, panel.features, ["a", "list"], "Features = \"['a', 'list']\"", "is not one of")
        assert error.count("\n") == 0
        simulations = session.simulations
        tab.set_value(panel.law, LAWS["pbvs"])  # a good value afterwards: re-simulated, the refusal gone
        wait_for(lambda: session.simulations > simulations and session.error is None, what="the PBVS run")
        assert session.runs[0].scenario.control.law == "pbvs"
    finally:
        tab.close()


def test_numbers_out_of_range_nan_and_fractions_are_refused_with_their_range(app):
    tab, session = open_tab(app)
    try:
        panel = session.panel
        refused(tab, session, panel.dt, 5.0, "dt (s) = 5", "must be between 0.001 and 1")
        refused(tab, session, panel.dt, math.nan, "dt (s) = nan", "must be a number between 0.001 and 1")
        refused(tab, session, panel.gain, -1.0, "Gain λ (1/s) = -1", "must be between 0.05 and 5")
        refused(tab, session, panel.learned_samples, 7.5, "Test motions N = 7.5",
                "must be a whole number between 6 and 10000")
        refused(tab, session, panel.cx_offset, math.inf, "cx offset (px) = inf", "must be a finite number")
        refused(tab, session, panel.timeline, 1e9, "Iteration = 1e+09", "between 0 and 419")
        assert panel.read_setup().dt == 0.04 and session.runs[0].scenario.control.dt == 0.04
        simulations = session.simulations
        tab.set_value(panel.gain, 1.0)
        wait_for(lambda: session.simulations > simulations and session.error is None, what="the run at gain 1")
        assert session.runs[0].scenario.control.gain == 1.0
    finally:
        tab.close()


def test_the_lesson_speed_variant_compare_and_playback_refuse_what_they_do_not_offer(app):
    tab, session = open_tab(app)
    try:
        panel = session.panel
        title = session.base.title
        refused(tab, session, panel.lesson, "no such lesson", 'Lesson = "no such lesson"', "is not one of",
                "(36 in all)" if len(panel.titles) == 36 else "in all")
        assert session.base.title == title
        speed = session.speed
        refused(tab, session, panel.speed, "100x", 'Speed = "100x"', 'is not one of "0.25x"')
        assert session.speed == speed
        refused(tab, session, panel.variant, "scheme Z", 'Variant = "scheme Z"', "is not one of")
        refused(tab, session, panel.compare_with, "law: magic", 'Second run = "law: magic"', '"law: PBVS"')
        tab.set_value(panel.playback, "Explode")
        wait_for(lambda: session.error and 'Playback = "Explode"' in session.error, what="the refused button")
        tab.set_value(panel.playback, "Play")  # and Play still plays
        wait_for(lambda: session.k > 5, what="the playback")
    finally:
        tab.close()


def test_a_crafted_gain_diagonal_is_refused_and_put_back(app):
    tab, session = open_tab(app)
    try:
        session.panel.lesson.value = SCARA_TITLE
        session.panel.variant.value = session.panel.variant.options[2]  # scheme B: a diagonal gain
        good = session.panel.gain_diagonal.value
        assert good == "1, 1, 1, 2, 2, 2"
        refused(tab, session, session.panel.gain_diagonal, "1, nan", 'Gain diagonal = "1, nan"',
                "must be finite numbers separated by commas")
        assert session.panel.read_setup().gain_diagonal == (1.0, 1.0, 1.0, 2.0, 2.0, 2.0)
    finally:
        tab.close()


def test_a_value_no_widget_offers_that_reaches_the_setup_is_a_scenario_error(app):
    """Between viser storing a client's value and the callback putting it back, a re-simulation may read it:
    read_setup then raises a ScenarioError (a status message) rather than a StopIteration or a KeyError."""
    tab, session = open_tab(app)
    try:
        panel = session.panel
        with panel.syncing_widgets():
            panel.interaction.value = "L-hat of my own"
        with pytest.raises(ScenarioError, match='L-hat = "L-hat of my own": is not one of'):
            panel.read_setup()
        with panel.syncing_widgets():
            panel.interaction.value = panel.interaction.options[0]
            panel.noise.value = math.nan
        with pytest.raises(ScenarioError, match="Pixel noise σ \\(px\\) = nan: must be a finite number"):
            panel.read_setup()
    finally:
        tab.close()
