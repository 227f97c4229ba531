"""The server's one player (``vsdemo/app/player.py``) and the fix to viser's message events (``viser_fixes.py``),
without a browser: fake tabs that take time to draw, an event loop in a thread."""

from __future__ import annotations

import asyncio
import collections
import threading
import time

from vsdemo.app import player as player_module
from vsdemo.app.player import BUSY, CALM, Player
from vsdemo.app.viser_fixes import LoopEvent


class FakeTab:
    """What the player needs of a session: ``playing``, ``served_at``, ``backlog()`` and ``play_frame``."""

    def __init__(self, name: str, draw_seconds: float, backlog: int = 0, fails: bool = False):
        self.name, self.draw_seconds, self._backlog, self.fails = name, draw_seconds, backlog, fails
        self.playing = True
        self.served_at = 0.0
        self.frames = 0
        self.paces: list = []

    def backlog(self) -> int:
        return self._backlog

    def play_frame(self, now: float, pace=CALM) -> bool:
        if self.fails:
            raise RuntimeError(f"{self.name} cannot draw")
        self.served_at = now
        self.paces.append(pace)
        time.sleep(self.draw_seconds)
        self.frames += 1
        return True


def run_player(tabs: list[FakeTab], seconds: float) -> Player:
    player = Player(lambda: list(tabs))
    player.wake()
    time.sleep(seconds)
    player.stop()
    return player


def test_a_busy_player_serves_every_tab_in_turn_and_says_it_is_busy():
    # 12 tabs of 8 ms: a 40 ms tick draws about 3 of them; each tab gets its turn, none starves
    tabs = [FakeTab(f"tab {i}", 0.008) for i in range(12)]
    player = run_player(tabs, 1.5)
    frames = [t.frames for t in tabs]
    assert min(frames) >= 3, frames
    assert max(frames) - min(frames) <= 2, frames  # oldest served first: turns stay even
    assert player.busy
    assert any(pace is BUSY for t in tabs for pace in t.paces)  # busy: images at a lower rate


def test_a_calm_player_serves_every_tab_each_tick_at_the_calm_pace():
    tabs = [FakeTab(f"tab {i}", 0.0005) for i in range(3)]
    run_player(tabs, 0.6)
    paces = [pace for t in tabs for pace in t.paces]
    # three quick tabs fit in every tick: the calm pace (a tick of a loaded machine may overrun, rarely)
    assert sum(pace is CALM for pace in paces) >= 0.9 * len(paces)
    frames = [t.frames for t in tabs]
    assert max(frames) - min(frames) <= 1, frames


def test_a_tab_whose_connection_is_behind_is_skipped_and_the_others_go_on():
    slow = FakeTab("behind", 0.001, backlog=player_module.BACKLOG + 1)
    others = [FakeTab(f"tab {i}", 0.001) for i in range(3)]
    run_player([slow, *others], 0.5)
    assert slow.frames == 0
    assert all(t.frames >= 5 for t in others), [t.frames for t in others]


def test_a_tab_that_raises_does_not_stop_the_player(caplog):
    broken = FakeTab("broken", 0.0, fails=True)
    fine = FakeTab("fine", 0.001)
    with caplog.at_level("ERROR", logger="vsdemo.app"):
        run_player([broken, fine], 0.4)
    assert fine.frames >= 5  # the player went on after the broken tab's error
    assert any("could not draw a frame" in r.getMessage() for r in caplog.records)


# ---------------------------------------------------------------------------------------------- viser's events


class WatchedWaiters(collections.deque):
    """A deque of waiters that records which threads walk it."""

    walkers: set

    def __iter__(self):
        self.walkers.add(threading.get_ident())
        return super().__iter__()


def test_an_event_set_from_another_thread_wakes_its_waiter_without_walking_the_waiters_there():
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
        event.set()  # from this thread, as viser's push does from a GUI callback or the player
        assert woken.wait(5), "the waiter was never woken"
        future.result(5)
        # only the loop's own thread walked the waiters (asyncio.Event.set would walk them here)
        assert threading.get_ident() not in waiters.walkers
        assert waiters.walkers == {thread.ident}
    finally:
        loop.call_soon_threadsafe(loop.stop)
        thread.join(5)
        loop.close()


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
