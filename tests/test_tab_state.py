"""A tab's state as a value (``vsdemo/app/tab_state.py``): the reducer checked event by event, without a server.

The playback is checked on clock readings the test chooses, as the player's decisions are in
``test_app_player.py``: a tick at a given time must give the frame the wall clock says, whatever the speed of
the machine. Simulations are answered by the test (``answer``) with runs of its own making: the reducer only
needs their identities, their last frame and their period. Random sequences of events (``random``, seeded:
the same sequences on every run) check what must hold after any of them. The last tests replay the user
actions of ``test_app_sequence.py`` and of a few tests of ``test_app.py`` against the reducer and assert what
those assert of the real session.
"""

from __future__ import annotations

import ast
import dataclasses
import itertools
import math
import random
from pathlib import Path

import pytest

from vsdemo.app import tab_state as ts
from vsdemo.app.panel import DEFAULT_SPEED, SPEEDS, Setup
from vsdemo.app.player import BUSY, CALM, FRAME_RATE
from vsdemo.app.tab_state import (ApplyProjector, BuildScene, Draw, Faulted, Follow, FrameView, LayerChanged,
                                  LessonOpened, MoveStart, Pause, Play, Refused, ResetView, Rewind, Runs, Seek,
                                  SetFollow, SetProjector, SetRenderedView, SetSpeed, SettingChanged, Settings,
                                  SetVirtualLink, ShowBusy, ShowLesson, ShowLinks, ShowProcessing, ShowRuns,
                                  ShowStatus, Simulate, Simulated, SimulationFailed, StartDragged, StartLoaded,
                                  StartReset, Step, StepBack, ShowTabs, TabsShown, TabState, Tick, VariantChosen,
                                  WakePlayer, problems, reduce)
from vsdemo.lessons import catalogue
from vsdemo.scenario import load_scenario

ROOT = Path(__file__).resolve().parent.parent
SETTINGS = Settings.of(law="ibvs", gain=0.5, dt=0.04, compare=False)
DT = 0.04
T0 = 100.0  # the test's clock at Play (not 0: a tab's drawn_at starts at 0, long before any tick)
_IDS = itertools.count(1)


def names(effects) -> list[str]:
    return [type(e).__name__ for e in effects]


def runs(last: int = 419, dt: float = DT, scenario: object = "lesson", compared: int = 0) -> Runs:
    return Runs(tuple(next(_IDS) for _ in range(1 + compared)), last, dt, scenario)


def answer(state: TabState, last: int = 419, dt: float = DT, scenario: object = None, now: float = 0.0,
           scene: object = None, compared: int = 0):
    """The simulation in flight answered with new runs (their scenario: what was asked for, unless given)."""
    ask = state.simulation.in_flight
    assert ask is not None, "no simulation in flight"
    key = scenario if scenario is not None else (ask.lesson, ask.variant, ask.settings, ask.start)
    return reduce(state, Simulated(ask.serial, runs(last, dt, key, compared), now=now, scene=scene))


def opened(name: str = "ibvs-four-points", last: int = 419, dt: float = DT, settings: Settings = SETTINGS,
           **more) -> TabState:
    """A tab with the lesson opened and its run simulated."""
    state, _ = reduce(TabState(), LessonOpened(name, settings, **more))
    state, _ = answer(state, last, dt)
    return state


def at(state: TabState, k: int) -> TabState:
    state, _ = reduce(state, Seek(k))
    assert state.playback.k == k
    return state


def playing(state: TabState, now: float = T0) -> TabState:
    state, _ = reduce(state, Play(now))
    assert state.playback.playing
    return state


# ---------------------------------------------------------------------------------------------- playback


def test_ticks_show_the_frame_the_wall_clock_says_and_draw_only_when_it_changes():
    state = playing(opened(last=419))
    assert state.playback.speed == 2.0  # 2x: 50 iterations of 0.04 s per second
    drawn = []
    # (seconds after Play, the frame due): half frames, so that no reading falls on a frame's edge
    for seconds, k in [(0.01, 0), (0.03, 1), (0.031, 1), (0.05, 2), (0.51, 25), (1.01, 50), (1.011, 50),
                       (3.0, 150)]:
        state, effects = reduce(state, Tick(T0 + seconds))
        assert state.playback.k == k
        assert state.playback.playing
        drawn.append(k if effects else None)
        if effects:
            (draw,) = effects
            assert draw.k == k and draw.images  # the calm pace: the images with every frame
            assert state.playback.served_at == T0 + seconds
    # the frames skipped (3 to 24, ...) are never drawn: a late tick shows the frame due then
    assert drawn == [None, 1, None, 2, 25, 50, None, 150]


def test_a_speed_change_goes_on_from_where_the_playback_is_without_a_jump():
    state = playing(opened(last=419))
    state, _ = reduce(state, Tick(T0 + 0.51))  # 25.5 iterations at 2x
    state, effects = reduce(state, SetSpeed(10.0, now=T0 + 0.53))  # 26.5 due now, at the old speed
    assert effects == ()
    pb = state.playback
    assert (pb.speed, pb.anchor_time) == (10.0, T0 + 0.53) and pb.anchor_position == pytest.approx(26.5)
    state, effects = reduce(state, Tick(T0 + 0.53))
    assert state.playback.k == 26  # the frame due at the change: no jump
    state, _ = reduce(state, Tick(T0 + 0.55))  # 0.02 s at 10x: 5 iterations on
    assert state.playback.k == 31
    # a speed set while paused only waits for the next Play, which anchors at the frame shown
    state, _ = reduce(state, Pause())
    state, effects = reduce(state, SetSpeed(0.25, now=T0 + 5))
    assert effects == () and state.playback.anchor_time == T0 + 0.53
    state = playing(state, now=T0 + 10)
    state, _ = reduce(state, Tick(T0 + 10 + 0.82))  # 0.82 s at 0.25x: 5.1 iterations
    assert state.playback.k == 36


def test_pause_and_play_again_keep_the_frame_shown():
    state = playing(opened(last=419))
    state, _ = reduce(state, Tick(T0 + 0.51))
    state, effects = reduce(state, Pause())
    assert effects == (Draw(25),) and not state.playback.playing
    state, effects = reduce(state, Tick(T0 + 5.0))  # the player may still reach a tab that just paused
    assert effects == () and state.playback.k == 25
    state, effects = reduce(state, Play(T0 + 60))  # resumed a minute later: on from 25, not from the clock
    assert effects == (WakePlayer(),)
    state, _ = reduce(state, Tick(T0 + 60.03))
    assert state.playback.k == 26


def test_play_pressed_while_playing_anchors_again_at_the_whole_frame_shown():
    state = playing(opened(last=419))
    state, _ = reduce(state, Tick(T0 + 0.51))  # 25.5 due, 25 shown
    state, _ = reduce(state, Play(T0 + 0.51))
    assert (state.playback.anchor_time, state.playback.anchor_position) == (T0 + 0.51, 25.0)


def test_the_end_stops_playing_and_draws_the_last_frame_once_with_everything():
    state = playing(opened(last=38))
    state, effects = reduce(state, Tick(T0 + 0.51, BUSY))  # 25.5 due
    state, effects = reduce(state, Tick(T0 + 0.61, BUSY))  # 30.5 due: the busy pace leaves the images out
    assert effects == (Draw(30, images=False, plots=False, processing=False),)
    state, effects = reduce(state, Tick(T0 + 0.78, BUSY))  # 39 due: past the end, clamped to 38
    assert effects == (Draw(38, images=True, plots=True, processing=True), ShowStatus())
    assert state.playback.k == 38 and not state.playback.playing
    for later in (0.8, 1.0, 10.0):
        state, effects = reduce(state, Tick(T0 + later))
        assert effects == () and state.playback.k == 38


def test_play_at_the_end_starts_again_from_the_first_frame():
    state = at(opened(last=38), 38)
    state, effects = reduce(state, Play(T0))
    assert effects == (Draw(0), WakePlayer())
    assert (state.playback.k, state.playback.anchor_position, state.playback.playing) == (0, 0.0, True)


def test_a_run_of_no_iteration_plays_its_one_frame_and_stops():
    state = playing(opened(last=0))
    state, effects = reduce(state, Tick(T0))
    assert effects == (Draw(0), ShowStatus()) and not state.playback.playing


def test_a_busy_player_draws_images_plots_and_processing_at_their_pace_and_poses_every_frame():
    state = playing(opened(last=419))
    counts = {"frames": 0, "images": 0, "plots": 0, "processing": 0}
    period = 1 / FRAME_RATE
    for i in range(1, 101):  # 4 s of ticks at 25 Hz, one frame each (2x, 0.04 s: 2 iterations a tick)
        state, effects = reduce(state, Tick(T0 + i * period - 1e-9, BUSY))
        (draw,) = effects
        counts["frames"] += 1
        counts["images"] += draw.images
        counts["plots"] += draw.plots
        counts["processing"] += draw.processing
    # images every 0.3 s (8 ticks), plots every 1 s (25), the processing layer every 2 s (50): the first tick
    # draws all of them (nothing was drawn before)
    assert counts == {"frames": 100, "images": 13, "plots": 4, "processing": 2}


def test_play_without_runs_plays_nothing():
    state, _ = reduce(TabState(), LessonOpened("rotation-180", SETTINGS))
    state, effects = reduce(state, Play(T0))
    assert effects == (ShowStatus(),) and not state.playback.playing


@pytest.mark.parametrize("event, k", [(Step(), 11), (StepBack(), 9), (Seek(25), 25), (Seek(-3), 0),
                                      (Seek(10_000), 38), (Rewind(), 0), (Pause(), 10)])
def test_step_seek_and_rewind_stop_playing_and_stay_within_the_run(event, k):
    state = playing(at(opened(last=38), 10))
    state, effects = reduce(state, event)
    assert effects == (Draw(k),) and state.playback.k == k and not state.playback.playing


def test_step_stays_on_the_last_frame_and_step_back_does_nothing_at_the_first():
    state, effects = reduce(at(opened(last=38), 38), Step())
    assert effects == (Draw(38),) and state.playback.k == 38
    state, effects = reduce(at(state, 0), StepBack())
    assert effects == () and state.playback.k == 0


# ---------------------------------------------------------------------------------------------- simulations


def test_settings_changed_while_a_simulation_runs_give_one_more_simulation_of_the_last():
    state = at(opened(), 100)
    state, effects = reduce(state, SettingChanged("gain", 0.6))
    assert effects[0] == ShowBusy() and isinstance(effects[1], Simulate) and len(effects) == 2
    first = effects[-1]
    assert first.settings["gain"] == 0.6 and first.lesson == "ibvs-four-points"
    for key, value in [("gain", 0.7), ("law", "pbvs"), ("gain", 0.9)]:  # the slider and the law, in flight
        state, effects = reduce(state, SettingChanged(key, value))
        assert effects == () and state.simulation.pending
    state, effects = answer(state)  # the one in flight is drawn, then one more is asked for
    assert names(effects) == ["ShowRuns", "Draw", "ShowBusy", "Simulate"]
    second = effects[-1]
    assert second.serial == first.serial + 1
    assert dict(second.settings) == {**SETTINGS, "gain": 0.9, "law": "pbvs"}
    state, effects = answer(state)
    assert names(effects) == ["ShowRuns", "Draw"]  # nothing more waits
    assert state.simulation == ts.Simulation(in_flight=None, pending=False, serial=second.serial)


def test_drags_of_the_start_coalesce_into_the_newest_pose():
    state = playing(at(opened(), 40))
    poses = [(0.01 * i, 0.0, 1.0, 0.0, 0.0, 0.0) for i in range(4)]
    state, effects = reduce(state, StartDragged(poses[0], "start"))  # the first phase pauses
    assert names(effects) == ["Draw", "ShowBusy", "Simulate"] and effects[0] == Draw(40)
    assert not state.playback.playing and effects[-1].start == poses[0]
    for pose in poses[1:]:
        state, effects = reduce(state, StartDragged(pose, "update"))
        assert effects == ()
    state, effects = answer(state)
    assert effects[-1].start == poses[-1] and state.start == poses[-1]


def test_an_answer_for_a_lesson_no_longer_open_is_dropped_and_the_new_lesson_simulated():
    state = opened()
    state, _ = reduce(state, SettingChanged("gain", 1.0))  # in flight for the four points
    state, effects = reduce(state, LessonOpened("rotation-180", SETTINGS))
    assert names(effects) == ["BuildScene", "ShowLesson"]  # its simulation waits for the one in flight
    state, effects = answer(state, last=38)
    assert state.runs is None and names(effects) == ["ShowBusy", "Simulate"]
    assert effects[-1].lesson == "rotation-180"
    state, effects = answer(state, last=38)
    assert state.runs.last == 38 and names(effects) == ["ShowRuns", "Draw", "FrameView"]


def test_an_answer_to_no_simulation_asked_for_is_ignored():
    state = opened()
    ask = state.simulation.serial
    for event in (Simulated(ask, runs(), now=0.0), Simulated(ask + 5, runs(), now=0.0),
                  SimulationFailed(ask, "late")):
        assert reduce(state, event) == (state, ())


def test_a_failed_simulation_keeps_the_runs_shown_and_says_why():
    state = playing(at(opened(), 30))
    before = state.runs
    state, effects = reduce(state, SettingChanged("at_infinity", 9.0))
    state, effects = reduce(state, SimulationFailed(effects[-1].serial, "control.adaptive_gain.at_zero: must be "
                                                                     "greater than at_infinity"))
    assert effects == (ShowStatus(),)
    assert state.runs == before and state.playback.k == 30 and state.playback.playing  # it plays on
    assert "greater than at_infinity" in state.error and not state.fault
    state, _ = reduce(state, SettingChanged("at_infinity", 0.5))
    state, _ = answer(state)
    assert state.error is None and state.runs != before


def test_a_refused_setting_with_a_change_waiting_asks_for_the_change():
    state = opened()
    state, effects = reduce(state, SettingChanged("gain", -1.0))
    serial = effects[-1].serial
    state, _ = reduce(state, SettingChanged("gain", 0.8))
    state, effects = reduce(state, SimulationFailed(serial, "control.gain: must be > 0"))
    assert names(effects) == ["ShowStatus", "ShowBusy", "Simulate"] and effects[-1].settings["gain"] == 0.8


def test_an_unexpected_error_stops_playing_until_the_next_action():
    state = playing(opened())
    state, effects = reduce(state, Faulted("vsdemo failed while playing (RuntimeError: a drawing bug)"))
    assert effects == (ShowStatus(),) and state.fault and not state.playback.playing
    assert reduce(state, Tick(T0 + 1))[1] == ()
    state, _ = reduce(state, Refused("Gain = 99: must be between 0.05 and 5"))  # a refusal replaces it
    assert state.error.startswith("Gain") and not state.fault
    state, _ = reduce(state, Faulted("failed again"))
    state, effects = reduce(state, Play(T0 + 2))  # the next action: the message is gone, it plays
    assert state.error is None and not state.fault and state.playback.playing
    # an unexpected error of a simulation: nothing more is simulated until the next change
    state, effects = reduce(state, SettingChanged("gain", 0.7))
    serial = effects[-1].serial
    state, _ = reduce(state, SettingChanged("gain", 0.8))
    state, effects = reduce(state, SimulationFailed(serial, "vsdemo failed while changing a setting", fault=True))
    assert effects == (ShowStatus(),) and state.fault and not state.playback.playing
    assert state.simulation.in_flight is None and not state.simulation.pending
    state, effects = reduce(state, SettingChanged("gain", 0.9))
    assert state.error is None and names(effects) == ["ShowBusy", "Simulate"]


# ---------------------------------------------------------------------------------------------- new runs


def test_new_runs_are_shown_from_their_start_and_the_run_before_stays_as_the_ghost():
    state = at(opened(), 200)
    before = state.runs
    state, _ = reduce(state, SettingChanged("gain", 1.0))
    state, effects = answer(state, last=210)
    assert state.ghost == before.ids[0] and state.playback.k == 0
    assert effects == (ShowRuns(state.runs, before.ids[0]), Draw(0))
    # Compare ticked: the run shown is simulated from the same scenario, so no ghost
    first = state.runs
    state, _ = reduce(state, SettingChanged("compare", True))
    state, effects = answer(state, last=400, scenario=first.scenario, compared=1)
    assert state.ghost is None and len(state.runs.ids) == 2 and state.last == 400
    # another dt: another time axis, no ghost
    state, _ = reduce(state, SettingChanged("dt", 0.08))
    state, _ = answer(state, last=105, dt=0.08)
    assert state.ghost is None


def test_new_runs_arriving_while_playing_play_from_their_start():
    state = playing(opened())
    state, _ = reduce(state, Tick(T0 + 2.01))  # frame 100
    state, _ = reduce(state, SettingChanged("gain", 1.0))
    state, effects = answer(state, last=210, now=T0 + 2.5)
    assert effects[-1] == Draw(0) and state.playback.playing
    state, _ = reduce(state, Tick(T0 + 2.51))  # 0.01 s later: frame 0.5, not the old run's 125
    assert state.playback.k == 0
    state, _ = reduce(state, Tick(T0 + 2.53))
    assert state.playback.k == 1


def test_runs_that_need_another_scene_build_it_again_and_leave_no_ghost():
    state = opened(scene="goal A")
    state, _ = reduce(state, SettingChanged("goal.cdMo", (0.0, 0.0, 0.8, 0.0, 0.0, 0.0)))
    state, effects = answer(state, scene="goal B")
    assert names(effects) == ["BuildScene", "ShowRuns", "Draw"] and state.ghost is None
    assert state.scene == "goal B"


def test_a_start_loaded_or_reset_moves_the_gizmo_and_simulates_from_it():
    state = playing(opened())
    pose = (0.1, 0.0, 1.2, 0.0, 0.0, 30.0)
    state, effects = reduce(state, StartLoaded(pose))  # the Basin tab's cell: playing stops
    assert names(effects) == ["MoveStart", "ShowBusy", "Simulate"] and effects[0] == MoveStart(pose)
    assert effects[-1].start == pose and not state.playback.playing
    state, _ = answer(state)
    state = playing(state)
    state, effects = reduce(state, StartReset())  # the playback goes on
    assert effects[0] == MoveStart(None) and effects[-1].start is None and state.playback.playing


def test_a_drag_begun_in_a_lesson_closed_since_only_pauses():
    state = playing(opened())
    stale = state.generation
    state, _ = reduce(state, LessonOpened("epipolar-geometry", SETTINGS))
    state, _ = answer(state)
    state = playing(state)
    state, effects = reduce(state, StartDragged((0.3, 0.0, 1.0, 0.0, 0.0, 0.0), "start", generation=stale))
    assert effects == (Draw(0),) and state.start is None and state.simulation.in_flight is None
    state, effects = reduce(state, StartDragged((0.3, 0.0, 1.0, 0.0, 0.0, 0.0), "end", generation=stale))
    assert effects == ()


# ---------------------------------------------------------------------------------------------- view flags


def test_the_view_flags_draw_what_they_change_when_there_is_a_run():
    state = at(opened(), 20)
    state, effects = reduce(state, SetFollow(True))
    assert effects == (Follow(20),) and state.view.follow
    state, effects = reduce(state, SetFollow(False))
    assert effects == () and not state.view.follow
    state, effects = reduce(state, SetVirtualLink(True))
    assert effects == (ShowLinks(), Draw(20, plots=False, processing=False)) and state.view.virtual_link
    state, effects = reduce(state, SetRenderedView(True))
    assert effects == (Draw(20, plots=False),) and state.view.rendered_view
    assert reduce(state, ResetView("above"))[1] == (FrameView("above"),)
    # the image panel's tabs: nothing to draw the first time the page says (all were drawn); a tab that comes
    # into view is drawn at the frame shown
    state, effects = reduce(state, TabsShown(frozenset({"Camera view"})))
    assert effects == () and state.view.shown_tabs == {"Camera view"}
    state, effects = reduce(state, TabsShown(frozenset({"Features", "Camera view"})))
    assert effects == (ShowTabs(20, frozenset({"Features"})),)
    assert reduce(state, LayerChanged())[1] == (ShowProcessing(20),)
    # without a run, the flags are kept and nothing is drawn
    bare, _ = reduce(TabState(), LessonOpened("rotation-180", SETTINGS))
    for event in (SetFollow(True), SetVirtualLink(True), SetRenderedView(True), LayerChanged(),
                  TabsShown(frozenset({"Features"}))):
        assert reduce(bare, event)[1] == ()


def test_projector_mode_builds_the_scene_again_and_simulates_the_run_again():
    state = playing(at(opened(), 20))
    state, _ = reduce(state, SettingChanged("gain", 1.0))
    state, _ = answer(state)
    assert state.ghost is not None
    state, effects = reduce(state, SetProjector(True))
    assert names(effects) == ["ApplyProjector", "FoldPanels", "BuildScene", "Simulate"]
    assert effects[0] == ApplyProjector(True) and effects[1] == ts.FoldPanels(True)
    assert state.view.projector and state.runs is None and state.ghost is None
    assert state.playback.k == 0 and not state.playback.playing
    state, effects = answer(state)
    assert names(effects) == ["ShowRuns", "Draw"] and state.ghost is None


def test_projector_mode_folds_the_panels_until_they_are_unfolded():
    state, effects = reduce(answer(reduce(opened(), SetProjector(True))[0])[0], ts.SetUnfolded(True))
    assert effects == (ts.FoldPanels(False),) and not state.view.folded
    frame = state.playback.k
    state, effects = reduce(state, ts.SetUnfolded(False))
    assert effects == (ts.FoldPanels(True),) and state.view.folded and state.playback.k == frame
    state, effects = reduce(state, SetProjector(False))
    assert ts.FoldPanels(False) in effects and not state.view.folded  # unfolded is projector mode's only
    state, effects = reduce(state, ts.SetUnfolded(False))
    assert effects == (ts.FoldPanels(False),)


# ---------------------------------------------------------------------------------------------- lessons


def test_a_lesson_opened_resets_what_belongs_to_the_lesson_and_keeps_the_tabs_own_settings():
    state = opened()
    state, _ = reduce(state, SetFollow(True))
    state, _ = reduce(state, SetProjector(True))
    state, _ = answer(state)
    state, _ = reduce(state, SetSpeed(4.0, now=T0))
    state, _ = reduce(state, VariantChosen("A", SETTINGS.with_value("law", "pbvs")))
    state, _ = answer(state)
    state, _ = reduce(state, StartDragged((0.2, 0.0, 1.0, 0.0, 0.0, 0.0)))
    state, _ = answer(state)
    state, _ = reduce(state, Refused("something refused"))
    state = playing(at(state, 100))
    assert state.ghost is not None and state.start is not None and state.variant == "A"

    settings = Settings.of(law="ibvs", gain=0.8, dt=0.04, compare=False)
    link = "?lesson=virtual-links&set=control.gain%3D0.8"
    state, effects = reduce(state, LessonOpened("virtual-links", settings, scene="links", virtual_link=True,
                                                link=link))
    assert effects[:2] == (BuildScene(), ShowLesson("virtual-links")) and names(effects)[2:] == ["Simulate"]
    assert (state.lesson, state.variant, state.settings, state.start, state.runs, state.ghost, state.error) == \
        ("virtual-links", None, settings, None, None, None, None)
    assert state.playback.k == 0 and not state.playback.playing
    assert state.view == ts.View(follow=True, projector=True, virtual_link=True, rendered_view=False)
    assert state.playback.speed == 4.0
    state, effects = answer(state, last=204)
    assert effects[-1] == FrameView("whole")  # a new lesson opens on its whole run, once
    state, _ = reduce(state, SettingChanged("gain", 0.9))
    state, effects = answer(state)
    assert FrameView("whole") not in effects


def test_a_lesson_that_cannot_be_simulated_still_frames_the_view_and_shows_no_run():
    state, _ = reduce(opened(), LessonOpened("rotation-180", SETTINGS))
    state, effects = reduce(state, SimulationFailed(state.simulation.serial, "a setting refused"))
    assert effects == (ShowStatus(), FrameView("whole")) and state.runs is None and state.error


def test_a_variant_keeps_the_runs_until_its_own_come_unless_its_scene_differs():
    state = playing(at(opened(scene="square"), 50))
    before = state.runs
    state, effects = reduce(state, VariantChosen("B", SETTINGS.with_value("law", "pbvs")))
    assert names(effects) == ["Simulate"] and effects[0].variant == "B" and effects[0].settings["law"] == "pbvs"
    assert state.runs == before and not state.playback.playing
    state, _ = answer(state)
    assert state.ghost == before.ids[0]  # the lesson's run, faded, next to the variant's
    state, effects = reduce(state, VariantChosen("C", SETTINGS, scene="plate"))
    assert names(effects) == ["BuildScene", "Simulate"] and state.runs is None and state.ghost is None
    # an answer still in flight for the variant before is dropped
    state, effects = reduce(state, VariantChosen(None, SETTINGS, scene="plate"))
    state, effects = answer(state)
    assert state.runs is None and names(effects) == ["ShowBusy", "Simulate"] and effects[-1].variant is None


# ---------------------------------------------------------------------------------------------- the values


def test_settings_are_an_immutable_mapping_of_hashable_values():
    settings = Settings.of({"gain": 0.5}, law="ibvs")
    assert dict(settings) == {"gain": 0.5, "law": "ibvs"} and settings["law"] == "ibvs" and "gain" in settings
    changed = settings.with_value("gain", 1.0)
    assert settings["gain"] == 0.5 and changed["gain"] == 1.0 and hash(changed) != hash(settings)
    assert Settings.of(law="ibvs", gain=0.5) == settings  # by what they hold, whatever the order given
    with pytest.raises(TypeError, match="not hashable"):
        Settings.of(start=[0.0, 0.0, 1.0])
    with pytest.raises(dataclasses.FrozenInstanceError):
        settings.pairs = ()  # type: ignore[misc]
    with pytest.raises(ValueError):
        SetSpeed(0.0, now=T0)


def test_the_setup_folder_makes_settings_and_the_tab_opens_at_the_speed_dropdowns_default():
    scenario = load_scenario(catalogue()[0].path)
    settings = Settings.of(dataclasses.asdict(Setup.from_scenario(scenario)))
    assert settings["gain"] == scenario.control.gain and hash(settings)
    assert ts.DEFAULT_SPEED == SPEEDS[DEFAULT_SPEED] == TabState().playback.speed


def test_the_module_is_pure_no_viser_no_threads_no_numpy():
    tree = ast.parse((ROOT / "vsdemo" / "app" / "tab_state.py").read_text(encoding="utf-8"))
    imported = {alias.name.split(".")[0] for node in ast.walk(tree) if isinstance(node, ast.Import)
                for alias in node.names}
    imported |= {node.module.split(".")[0] for node in ast.walk(tree)
                 if isinstance(node, ast.ImportFrom) and node.module and node.level == 0}
    assert not imported & {"viser", "threading", "numpy", "time", "asyncio", "concurrent"}, imported
    relative = {node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom) and node.level}
    assert relative == {"player"}  # the Pace only (a frozen dataclass): player.py imports no viser either


# ---------------------------------------------------------------------------------------------- random sequences


LESSONS = ("ibvs-four-points", "rotation-180", "virtual-links")
POSES = tuple((0.05 * i, -0.02 * i, 1.0 + 0.1 * i, 0.0, 0.0, 10.0 * i) for i in range(4))


def test_a_file_asked_for_is_sent_of_the_frame_shown_and_nothing_without_a_run():
    state = at(opened(), 25)
    for kind in ts.FILE_KINDS:
        after, effects = reduce(state, ts.FileAsked(kind))
        assert after == state and effects == (ts.SendFile(kind, 25),)
    failed, _ = reduce(TabState(), LessonOpened("ibvs-four-points", SETTINGS))
    failed, _ = reduce(failed, SimulationFailed(failed.simulation.in_flight.serial, "gain: must be > 0"))
    assert failed.runs is None and reduce(failed, ts.FileAsked("setup"))[1] == ()
    with pytest.raises(ValueError, match="kind must be one of setup, data, result, image, plots"):
        ts.FileAsked("video")


def random_events(rng: random.Random, count: int) -> list[ts.Event]:
    """``count`` events a tab might see, in an order a tab might see them: the clock only moves on, the player
    ticks often while the tab plays, and most answers answer the simulation in flight (some answer nothing,
    some come for a lesson closed since)."""
    state, now, events = TabState(), T0, []
    for _ in range(count):
        now += rng.choice((0.0, 0.001, 0.02, 0.04, 0.3, 2.0))
        ask = state.simulation.in_flight
        roll = rng.random()
        if ask is not None and roll < 0.25:
            serial = ask.serial if rng.random() < 0.9 else ask.serial + rng.choice((-1, 1))
            if rng.random() < 0.8:
                key = (ask.lesson, ask.variant, ask.settings, ask.start)
                event = Simulated(serial, Runs((next(_IDS),), rng.choice((0, 1, 38, 419)),
                                               rng.choice((0.01, 0.04)), key), now=now,
                                  scene=rng.choice((None, None, "other")))
            else:
                event = SimulationFailed(serial, "refused", fault=rng.random() < 0.3)
        elif state.playback.playing and roll < 0.6:  # the player ticks often while the tab plays
            event = Tick(now, rng.choice((CALM, BUSY)))
        else:
            event = rng.choice((
                lambda: Play(now), lambda: Pause(), lambda: Step(), lambda: StepBack(), lambda: Rewind(),
                lambda: Seek(rng.randint(-5, 500)), lambda: SetSpeed(rng.choice(tuple(SPEEDS.values())), now),
                lambda: Tick(now, rng.choice((CALM, BUSY))), lambda: Tick(now, rng.choice((CALM, BUSY))),
                lambda: Tick(now), lambda: SettingChanged(rng.choice(("gain", "law", "compare")),
                                                          rng.choice((0.5, 1.0, "pbvs", True))),
                lambda: StartDragged(rng.choice(POSES), rng.choice(ts.DRAG_PHASES),
                                     rng.choice((None, state.generation, state.generation - 1))),
                lambda: StartLoaded(rng.choice(POSES)), lambda: StartReset(),
                lambda: LessonOpened(rng.choice(LESSONS), SETTINGS, rendered_view=rng.random() < 0.5),
                lambda: VariantChosen(rng.choice((None, "A", "B")), SETTINGS, scene=rng.choice((None, "x"))),
                lambda: Refused("refused"), lambda: Faulted("fault"), lambda: SetFollow(rng.random() < 0.5),
                lambda: SetProjector(rng.random() < 0.5), lambda: SetVirtualLink(rng.random() < 0.5),
                lambda: ts.SetUnfolded(rng.random() < 0.5),
                lambda: SetRenderedView(rng.random() < 0.5), lambda: ResetView(), lambda: LayerChanged(),
                lambda: TabsShown(frozenset(rng.sample(("Camera view", "Features", "Image processing"),
                                                       rng.randint(0, 3)))),
                lambda: ts.FileAsked(rng.choice(ts.FILE_KINDS)),
            ))()
        events.append(event)
        state, _ = reduce(state, event)
    return events


@pytest.mark.parametrize("seed", range(40))
def test_any_sequence_of_events_keeps_the_state_valid_and_gives_the_same_state_again(seed):
    events = random_events(random.Random(seed), 300)
    state, seen = TabState(), []
    for event in events:
        before = state
        state, effects = reduce(state, event)
        assert problems(state) == [], (event, problems(state))
        hash(state)  # a value: hashable all the way down
        pb = state.playback
        assert 0 <= pb.k <= state.last and (not pb.playing or state.runs is not None)
        for effect in effects:
            if isinstance(effect, Draw):
                assert 0 <= effect.k <= state.last and state.runs is not None
            if isinstance(effect, Simulate):  # one at a time, of the state's settings
                assert effect == state.simulation.in_flight and effect.settings == state.settings
                assert before.simulation.in_flight is None or isinstance(event, (Simulated, SimulationFailed))
        if isinstance(event, Tick) and effects:  # a tick draws a new frame, or the end once
            assert effects[0].k != before.playback.k or (not pb.playing and effects[-1] == ShowStatus())
        if isinstance(event, Tick) and not before.playback.playing:
            assert effects == () and state == before
        seen.append((state, effects))
    # deterministic: the same events give equal states and effects, step by step
    again = TabState()
    for event, (state, effects) in zip(events, seen):
        again, more = reduce(again, event)
        assert (again, more) == (state, effects)


# ---------------------------------------------------------------------------------------------- the session's tests, replayed


def lesson_opened(entry) -> LessonOpened:
    """The lesson as ``Session._open`` opens it: the Setup folder from its scenario, Compare off, its camera
    image rendered when its features are measured in the image, its virtual link when it asks for it."""
    scenario = load_scenario(entry.path)
    settings = Settings.of(dataclasses.asdict(Setup.from_scenario(scenario)), compare=False)
    return LessonOpened(entry.name, settings, scene=entry.name,
                        rendered_view=scenario.measurement.source == "image",
                        virtual_link="virtual_link" in scenario.lesson.show)


def shown(state: TabState) -> tuple:
    """What a tab shows of its state: all but the counters and the run ids (two tabs simulate runs of their
    own), the clock's last readings and the answers awaited."""
    runs = None if state.runs is None else (len(state.runs.ids), state.runs.last, state.runs.dt, state.runs.scenario)
    pb = state.playback
    return (state.lesson, state.variant, state.settings, state.start, state.scene, runs, state.ghost, pb.k,
            pb.playing, pb.speed, state.view, state.error, state.fault)


def test_every_lesson_opened_in_sequence_is_what_a_fresh_tab_opens_on():
    """``test_app_sequence.py``: one tab opens every lesson in turn; each must show what a fresh tab on it shows,
    as it opens and at its last iteration; Compare ticked before the next lesson must leave nothing in it."""
    sequence = TabState()
    lasts = itertools.count(17, 23)  # each lesson's run: its last iteration, the same in both tabs
    for entry in catalogue():
        opening = lesson_opened(entry)
        last = next(lasts)
        sequence, opening_effects = reduce(sequence, opening)
        sequence, effects = answer(sequence, last=last, scenario=entry.name, now=T0)
        fresh, fresh_opening_effects = reduce(TabState(), opening)
        fresh, fresh_effects = answer(fresh, last=last, scenario=entry.name, now=T0)
        assert shown(sequence) == shown(fresh), entry.name
        assert names(opening_effects) == names(fresh_opening_effects) == ["BuildScene", "ShowLesson", "Simulate"]
        assert names(effects) == names(fresh_effects) == ["ShowRuns", "Draw", "FrameView"]
        assert effects[0].ghost is None and effects[1] == Draw(0)
        sequence, fresh = at(sequence, last), at(fresh, last)  # "Iteration" dragged to the end
        assert shown(sequence) == shown(fresh) and sequence.playback.k == last
        simulations = sequence.simulations
        sequence, effects = reduce(sequence, SettingChanged("compare", True))
        assert names(effects) == ["ShowBusy", "Simulate"] and effects[-1].settings["compare"] is True
        sequence, effects = answer(sequence, last=last + 5, scenario=entry.name, compared=1, now=T0)
        assert sequence.simulations == simulations + 1 and len(sequence.runs.ids) == 2 and sequence.ghost is None


def test_playback_advances_and_stops_at_the_end_then_seeks_steps_and_rewinds():
    """``test_app.py``, playback: rotation-180's 38 iterations at 2x end at 38, not playing, the status drawn;
    seek(10) shows 10, step 11, rewind 0."""
    state = opened("rotation-180", last=38, dt=load_scenario(catalogue()[1].path).control.dt)
    assert state.dt == 0.04
    state = playing(state)
    now, statuses = T0, 0
    while state.playback.playing:
        now += 1 / FRAME_RATE
        state, effects = reduce(state, Tick(now))
        statuses += ShowStatus() in effects
    assert state.playback.k == 38 and statuses == 1 and now == pytest.approx(T0 + 0.76)
    for event, k in [(Seek(10), 10), (Step(), 11), (Rewind(), 0)]:
        state, _ = reduce(state, event)
        assert state.playback.k == k


def test_a_tab_served_late_shows_the_frame_due_then():
    """``test_app.py``, ten tabs: seek(0), play, then a frame asked for 20.5 frames' time after the anchor shows
    frame 20, not frame 1."""
    state = playing(at(opened(), 0), now=T0)
    state, effects = reduce(state, Tick(T0 + 20.5 * state.dt / state.playback.speed))
    assert effects and state.playback.k == 20


def test_a_change_of_a_setting_leaves_a_ghost_that_a_new_lesson_takes_away():
    """``test_app.py``, the ghost: none as a lesson opens; the gain doubled leaves the run before; another
    lesson takes it away."""
    state = opened()
    assert state.ghost is None
    before = state.runs.ids[0]
    state, _ = reduce(state, SettingChanged("gain", 1.0))
    state, _ = answer(state, last=210)
    assert state.ghost == before
    state, _ = reduce(at(state, state.last), LessonOpened("rotation-180", SETTINGS))
    assert state.ghost is None
    state, effects = answer(state, last=38)
    assert state.ghost is None and effects[0] == ShowRuns(state.runs, None)


def test_an_invalid_setting_then_a_valid_one():
    """``test_app.py``: a value the core refuses shows its message and keeps the last run; a valid one after it
    takes the message away."""
    state = opened()
    kept = state.runs
    state, effects = reduce(state, SettingChanged("at_infinity", 9.0))
    state, _ = reduce(state, SimulationFailed(effects[-1].serial, "must be greater than at_infinity"))
    assert state.runs == kept and "greater than at_infinity" in state.error
    state, _ = reduce(state, SettingChanged("at_infinity", 0.5))
    state, _ = answer(state)
    assert state.error is None and state.runs != kept


def test_a_link_that_cannot_be_opened_keeps_the_tab_as_it_was():
    """``test_app.py``, links: a refused link says why and the run stays; a good one opens its lesson."""
    state = at(opened(), 12)
    refused, effects = reduce(state, Refused('this link cannot be opened: no lesson "no-such-lesson"'))
    assert effects == (ShowStatus(),) and refused.runs == state.runs and refused.playback.k == 12
    link = "?lesson=rotation-180&set=control.gain%3D0.8"
    state, _ = reduce(refused, LessonOpened("rotation-180", SETTINGS.with_value("gain", 0.8), link=link))
    state, _ = answer(state, last=38)
    assert state.error is None and state.lesson == "rotation-180" and state.settings["gain"] == 0.8


def test_an_error_while_playing_is_shown_and_the_next_play_goes_on():
    """``test_app.py``: a frame that cannot be drawn stops the playback with its message; the next Play plays
    again and the message is gone."""
    state = playing(opened())
    state, _ = reduce(state, Tick(T0 + 0.05))
    state, _ = reduce(state, Faulted("vsdemo failed while playing (RuntimeError: a drawing bug); this tab still "
                                     "works: press Play or change a setting to go on"))
    assert not state.playback.playing and "a drawing bug" in state.error
    state = playing(state, now=T0 + 1)
    state, _ = reduce(state, Tick(T0 + 1.2))
    assert state.playback.k > 5 and state.error is None
    assert math.isfinite(state.playback.anchor_time)


def test_the_speed_tooltip_says_what_1x_plays():
    """"1x: real time": one second of the run per second of the wall clock (the tooltip said one period)."""
    from vsdemo.app.panel import SPEED_HINT

    assert SPEED_HINT.startswith("1x: real time (one second of the run per second of the clock)")
    state, _ = reduce(playing(opened()), SetSpeed(SPEEDS["1x (real time)"], T0))
    state, _ = reduce(state, Tick(T0 + 1.0))
    assert state.playback.k == round(1.0 / DT)  # 25 iterations of 0.04 s in one second
