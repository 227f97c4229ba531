"""The server's one player (``vsdemo/app/player.py``) and the fix to viser's message events (``viser_fixes.py``),
without a browser.

The player's decisions (which tabs a tick reaches, at which pace, which it skips) are checked tick by tick on
a clock of the test's own, which fake tabs advance by what they cost to draw: the same decisions whatever the
speed of the machine running the tests. One test runs the real thread, and waits for what it must do, not for
how much of it gets done in a given time."""

from __future__ import annotations

import asyncio
import collections
import sys
import threading
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from vsdemo.app.player import BACKLOG, BUSY, BUSY_SHARE, CALM, PERIOD, REST_SHARE, Player, play_tick, rest
from vsdemo.app.viser_fixes import LoopEvent

from test_app import wait_for  # noqa: E402


class FakeClock:
    """The player's clock for a test: it moves when a fake tab draws, when the test's tick loop sleeps, and by
    ``step`` at each reading (0: reading it takes no time)."""

    def __init__(self, now: float = 100.0, step: float = 0.0):
        self.now = now  # not 0: a tab never served has served_at 0, older than any tab the clock has seen
        self.step = step

    def __call__(self) -> float:
        now = self.now
        self.now += self.step
        return now


class FakeTab:
    """What the player needs of a session: ``playing``, ``served_at``, ``backlog()`` and ``play_frame``.
    Drawing costs ``cost`` s of the clock and writes the tab's name in ``drawn`` (shared by the tabs of a test:
    the order in which the player drew them)."""

    def __init__(self, name: str, clock: FakeClock, drawn: list[str], cost: float = 0.0, backlog: int = 0,
                 fails: bool = False):
        self.tab_id, self.clock, self.drawn, self.cost = name, clock, drawn, cost
        self._backlog, self.fails = backlog, fails
        self.playing = True
        self.served_at = 0.0
        self.frames = self.attempts = 0
        self.paces: list = []

    def backlog(self) -> int:
        return self._backlog

    def play_frame(self, now: float, pace=CALM) -> bool:
        self.attempts += 1
        if self.fails:
            raise RuntimeError(f"{self.tab_id} cannot draw")
        self.served_at = now
        self.paces.append(pace)
        self.clock.now += self.cost
        self.drawn.append(self.tab_id)
        self.frames += 1
        return True


def tabs_of(count: int, clock: FakeClock, drawn: list[str], cost: float) -> list[FakeTab]:
    return [FakeTab(f"tab {i}", clock, drawn, cost) for i in range(count)]


def play_ticks(tabs: list[FakeTab], clock: FakeClock, drawn: list[str], count: int, busy: bool = False):
    """``count`` ticks as the player's thread runs them (each after the rest that follows the last one), on
    the test's clock: each tick's result and the names of the tabs it drew, in order."""
    ticks, orders = [], []
    for _ in range(count):
        drawn.clear()
        tick = play_tick([t for t in tabs if t.playing], busy, clock)
        ticks.append(tick)
        orders.append(list(drawn))
        busy = tick.busy
        clock.now += rest(clock.now - tick.started)
    return ticks, orders


def names(*indices: int) -> list[str]:
    return [f"tab {i}" for i in indices]


def test_a_busy_tick_draws_for_its_share_of_the_period_and_the_next_starts_with_the_tabs_left_out():
    # a tick may draw for 24 ms: four tabs of 7 ms (the fourth starts at 21 ms, a fifth would at 28 ms)
    assert BUSY_SHARE * PERIOD == pytest.approx(0.024)
    clock, drawn = FakeClock(), []
    tabs = tabs_of(12, clock, drawn, cost=0.007)
    ticks, orders = play_ticks(tabs, clock, drawn, 12)
    # oldest served first: three ticks go round the twelve tabs, in turn, and again
    assert orders[:4] == [names(0, 1, 2, 3), names(4, 5, 6, 7), names(8, 9, 10, 11), names(0, 1, 2, 3)]
    assert [t.frames for t in tabs] == [4] * 12
    assert all(t.reached == 4 and t.frames == 4 and t.busy for t in ticks)
    # the first tick draws at the calm pace (nothing said the server was busy), every later one at the busy pace
    assert [t.pace for t in ticks] == [CALM] + [BUSY] * 11
    assert tabs[0].paces == [CALM, BUSY, BUSY, BUSY] and tabs[4].paces == [BUSY] * 4
    # a tick of 28 ms rests 12 ms: one tick every period
    starts = [t.started for t in ticks]
    assert [b - a for a, b in zip(starts, starts[1:])] == pytest.approx([PERIOD] * 11)


def test_a_tab_slower_than_a_whole_tick_is_still_drawn_and_viser_still_gets_its_rest():
    clock, drawn = FakeClock(), []
    tabs = tabs_of(2, clock, drawn, cost=0.050)  # longer than the period
    ticks, orders = play_ticks(tabs, clock, drawn, 4)
    assert orders == [names(0), names(1), names(0), names(1)]  # one tab per tick, in turn: none starves
    assert all(t.busy for t in ticks) and [t.pace for t in ticks] == [CALM, BUSY, BUSY, BUSY]
    # a late tick (50 ms) is followed by the least rest, not by none
    starts = [t.started for t in ticks]
    assert [b - a for a, b in zip(starts, starts[1:])] == pytest.approx([0.050 + REST_SHARE * PERIOD] * 3)


def test_a_tick_that_is_late_before_its_first_tab_still_draws_that_tab():
    clock, drawn = FakeClock(step=0.030), []  # each reading of the clock 30 ms later: a stalled process
    tabs = tabs_of(3, clock, drawn, cost=0.0)
    tick = play_tick(tabs, False, clock)
    assert drawn == names(0) and tick.reached == tick.frames == 1 and tick.busy  # one tab moves, every tick


def test_a_calm_tick_draws_every_tab_at_the_calm_pace():
    clock, drawn = FakeClock(), []
    tabs = tabs_of(3, clock, drawn, cost=0.0005)
    ticks, orders = play_ticks(tabs, clock, drawn, 10)
    assert orders == [names(0, 1, 2)] * 10
    assert all(t.reached == 3 and not t.busy and t.pace is CALM for t in ticks)
    assert all(t.paces == [CALM] * 10 for t in tabs)


def test_the_pace_follows_the_last_tick_busy_after_one_that_left_tabs_out_calm_after_one_that_did_not():
    clock, drawn = FakeClock(), []
    tabs = tabs_of(12, clock, drawn, cost=0.007)
    ticks, _ = play_ticks(tabs, clock, drawn, 2)
    assert ticks[-1].busy
    for tab in tabs[2:]:  # ten tabs pause: two are left, and they fit in a tick
        tab.playing = False
    ticks, orders = play_ticks(tabs, clock, drawn, 2, busy=ticks[-1].busy)
    assert orders == [names(0, 1)] * 2
    assert [t.busy for t in ticks] == [False, False]
    assert [t.pace for t in ticks] == [BUSY, CALM]  # one tick at the busy pace still: the last one left tabs out


def test_a_tab_whose_connection_is_behind_is_skipped_and_goes_first_once_it_has_caught_up():
    clock, drawn = FakeClock(), []
    behind = FakeTab("behind", clock, drawn, cost=0.001, backlog=BACKLOG + 1)
    others = tabs_of(3, clock, drawn, cost=0.001)
    ticks, orders = play_ticks([behind, *others], clock, drawn, 5)
    assert behind.attempts == 0  # never asked for a frame
    assert orders == [names(0, 1, 2)] * 5  # the others are drawn every tick, not slowed by it
    # it was reached (and skipped): the tick reached every tab, so the server is not busy
    assert all(t.reached == 4 and t.behind == 1 and t.frames == 3 and not t.busy for t in ticks)
    behind._backlog = BACKLOG  # its buffer has room again
    ticks, orders = play_ticks([behind, *others], clock, drawn, 1)
    assert orders == [["behind", *names(0, 1, 2)]]  # served longest ago: first
    assert ticks[0].behind == 0 and ticks[0].frames == 4


def test_a_tab_that_raises_does_not_stop_the_tick(caplog):
    clock, drawn = FakeClock(), []
    broken = FakeTab("broken", clock, drawn, fails=True)
    fine = FakeTab("fine", clock, drawn, cost=0.001)
    with caplog.at_level("ERROR", logger="vsdemo.app"):
        tick = play_tick([broken, fine], False, clock)
    assert broken.attempts == 1 and drawn == ["fine"]  # the tick went on to the next tab
    assert tick.reached == 2 and tick.frames == 1
    assert any("tab broken: the player could not draw a frame" in r.getMessage() for r in caplog.records)


def test_the_players_thread_plays_on_after_a_tab_raises_and_stops(caplog):
    """The real thread: it keeps ticking after an error (the tabs are asked again and again), and stops. It
    waits for the frames it must draw, whatever time they take."""
    clock, drawn = FakeClock(), []  # the thread keeps its own clock: this one only takes the tabs' costs
    broken = FakeTab("broken", clock, drawn, fails=True)
    fine = FakeTab("fine", clock, drawn)
    with caplog.at_level("ERROR", logger="vsdemo.app"):
        player = Player(lambda: [broken, fine])
        try:
            player.wake()
            wait_for(lambda: broken.attempts >= 3 and fine.frames >= 3, timeout=60, what="ticks after the error")
            assert player.alive and player.frames >= 3
        finally:
            player.stop()
    wait_for(lambda: not player.alive, timeout=60, what="the player to stop")
    assert any("tab broken: the player could not draw a frame" in r.getMessage() for r in caplog.records)


# ---------------------------------------------------------------------------------------------- viser's events


class WatchedWaiters(collections.deque):
    """A deque of waiters that records which threads walk it."""

    walkers: set

    def __iter__(self):
        self.walkers.add(threading.get_ident())
        return super().__iter__()


def test_an_event_set_from_another_thread_is_left_to_the_loop_and_set_from_the_loops_own_thread():
    loop = asyncio.new_event_loop()
    thread = threading.Thread(target=loop.run_forever, daemon=True)
    thread.start()
    try:
        event = LoopEvent(loop)
        woken = threading.Event()

        async def wait() -> None:
            await event.wait()
            woken.set()

        future = asyncio.run_coroutine_threadsafe(wait(), loop)
        deadline = time.monotonic() + 5
        while not event._waiters and time.monotonic() < deadline:  # the waiter is parked
            time.sleep(0.005)
        waiters = WatchedWaiters(event._waiters)
        waiters.walkers = set()
        event._waiters = waiters
        event.set()  # from this thread, as viser's push does from a GUI callback or the player: dropped
        assert not woken.wait(0.2) and not event.is_set() and not waiters.walkers
        loop.call_soon_threadsafe(event.set)  # as viser wakes its waiters: the loop's thread sets it
        assert woken.wait(5), "the waiter was never woken"
        future.result(5)
        assert waiters.walkers == {thread.ident}  # only the loop's own thread walked the waiters
    finally:
        loop.call_soon_threadsafe(loop.stop)
        thread.join(5)
        loop.close()


@pytest.mark.parametrize("atomic", [False, True])
def test_a_message_pushed_from_another_thread_wakes_the_buffers_consumer(atomic):
    """What the dropped set relies on: viser's push (outside an atomic block) and atomic_end wake the loop
    themselves, so a message from the player's thread reaches the window that waits for it."""
    from viser import _messages
    from viser.infra._async_message_buffer import AsyncMessageBuffer

    from vsdemo.app import viser_fixes

    viser_fixes.install()
    loop = asyncio.new_event_loop()
    thread = threading.Thread(target=loop.run_forever, daemon=True)
    thread.start()
    try:
        buffer = asyncio.run_coroutine_threadsafe(_make_buffer(loop, AsyncMessageBuffer), loop).result(5)
        assert isinstance(buffer.message_event, LoopEvent)
        woken = asyncio.run_coroutine_threadsafe(buffer.message_event.wait(), loop)
        time.sleep(0.05)
        assert not woken.done()
        message = _messages.RemoveSceneNodeMessage(name="/nothing")
        if atomic:
            buffer.atomic_start()
            buffer.push(message)
            time.sleep(0.05)
            assert not woken.done()  # inside the block, nobody is woken: the frame goes out whole at its end
            buffer.atomic_end()
        else:
            buffer.push(message)
        woken.result(5)  # raises TimeoutError when nobody woke the consumer
    finally:
        loop.call_soon_threadsafe(loop.stop)
        thread.join(5)
        loop.close()


async def _make_buffer(loop, cls):  # type: ignore[no-untyped-def]
    return cls(loop, persistent_messages=False)


def test_plain_asyncio_events_walk_their_waiters_in_the_setting_thread():
    """The hazard the fix removes, shown on asyncio's own Event (the test above would fail for it)."""
    loop = asyncio.new_event_loop()
    thread = threading.Thread(target=loop.run_forever, daemon=True)
    thread.start()
    try:
        event = asyncio.Event()
        future = asyncio.run_coroutine_threadsafe(event.wait(), loop)
        deadline = time.monotonic() + 5
        while not event._waiters and time.monotonic() < deadline:
            time.sleep(0.005)
        waiters = WatchedWaiters(event._waiters)
        waiters.walkers = set()
        event._waiters = waiters
        event.set()
        loop.call_soon_threadsafe(lambda: None)  # wake the loop: the future was resolved from this thread
        future.result(5)
        assert threading.get_ident() in waiters.walkers
    finally:
        loop.call_soon_threadsafe(loop.stop)
        thread.join(5)
        loop.close()


def test_the_server_installs_the_fix_on_every_message_buffer():
    from vsdemo.app import viser_fixes
    from viser.infra._async_message_buffer import AsyncMessageBuffer

    viser_fixes.install()
    viser_fixes.install()  # idempotent
    loop = asyncio.new_event_loop()
    try:
        buffer = AsyncMessageBuffer(loop, persistent_messages=False)
        assert isinstance(buffer.message_event, LoopEvent) and isinstance(buffer.flush_event, LoopEvent)
    finally:
        loop.close()


def test_a_server_process_limits_glibcs_malloc_arenas_unless_the_environment_says():
    """Per-thread arenas grew the soak's server 14 MB a cycle; 2 arenas keep it within 1 MB (server.py)."""
    import os
    import subprocess
    import sys

    code = "from vsdemo.app.server import limit_malloc_arenas as limit; print(limit())"
    env = {k: v for k, v in os.environ.items() if k != "MALLOC_ARENA_MAX"}
    took = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    said = subprocess.run([sys.executable, "-c", code], env={**env, "MALLOC_ARENA_MAX": "4"}, capture_output=True,
                          text=True, check=True)
    expected = "True" if sys.platform.startswith("linux") else "False"
    assert (took.stdout.strip(), said.stdout.strip()) == (expected, "False")


def test_icons_are_read_from_one_open_zip_as_viser_reads_them():
    from viser import _gui_api, _gui_handles, _icons

    from vsdemo.app import viser_fixes

    viser_fixes.install()
    assert _gui_api.svg_from_icon is viser_fixes.icon_svg and _gui_handles.svg_from_icon is viser_fixes.icon_svg
    for name in ("camera", "chart-line", "photo", "grid-dots"):
        assert viser_fixes.icon_svg(name) == _icons.svg_from_icon.__wrapped__(name)
        assert viser_fixes.icon_svg(name).startswith("<svg")
