"""One player for every tab of a server: playback that keeps the wall-clock rate and shares the machine fairly.

A tab that plays does not own a thread. The server's single ``Player`` wakes
``FRAME_RATE`` times a second and, for each playing tab, the oldest served
first, asks the session for the frame that the wall clock says is due
(``Session.play_frame``): a tab that cannot be served at the full rate skips
iterations and stays on time, it never slows down. Each tick spends at most
``BUSY_SHARE`` of its period drawing, so that viser's event loop keeps the
rest to encode and send; the tabs not reached in a tick go first in the next.
When a tick could not serve every playing tab, the server is busy: tabs then
send their images (the camera image, the frustum's image, the plots, the
processing layer) at lower rates than their poses (``Pace``). A tab whose
connection has not taken its last frames (more than ``BACKLOG`` messages wait
in its viser buffer) is skipped until it catches up; the others are not
slowed by it.

A frame that raises is logged with the tab's id and shown in that tab's status
(``Session.play_frame`` stops its playback); the player goes on with the other
tabs, and the tab plays again at its next Play.

What a tick decides (which tabs it reaches, at which pace, which it skips) is
``play_tick``, on a clock it is given: the thread gives it the monotonic
clock, a test a clock of its own that its fake tabs advance as they draw, so
that the decisions are checked whatever the speed of the machine.
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass
from typing import Callable, Iterable, Protocol, Sequence

LOG = logging.getLogger("vsdemo.app")


class Playable(Protocol):
    """What the player needs of a tab (a ``Session``), and nothing more."""

    tab_id: int

    @property
    def playing(self) -> bool: ...

    @property
    def served_at(self) -> float: ...

    def backlog(self) -> int: ...

    def play_frame(self, now: float, pace: "Pace") -> bool: ...

#: the most playback frames a tab is sent per second
FRAME_RATE = 25.0
#: the share of each tick the player may spend drawing (the rest is viser's, to encode and send)
BUSY_SHARE = 0.6
#: a tab with more messages than this waiting in its viser buffer is skipped until it catches up
BACKLOG = 400
#: one tick (s)
PERIOD = 1.0 / FRAME_RATE
#: the least share of a tick left to viser's event loop after it, even after a tick that overran its period
REST_SHARE = 0.2


@dataclass(frozen=True)
class Pace:
    """How often a playing tab redraws what costs more than a pose (s): its camera images, plots, processing."""

    images: float
    plots: float
    processing: float


#: the pace when every playing tab was served in the last tick, and when not (the server is busy)
CALM = Pace(images=0.0, plots=3 / FRAME_RATE, processing=6 / FRAME_RATE)
BUSY = Pace(images=0.3, plots=1.0, processing=2.0)


@dataclass(frozen=True)
class Tick:
    """What one tick did: when it started (on its clock), the pace it drew at, how many playing tabs it reached
    (the oldest served first), how many of those it skipped because their connection is behind, the frames
    drawn. Counts only: a tick keeps no tab alive."""

    started: float
    pace: Pace
    reached: int
    behind: int
    frames: int
    #: it could not reach every playing tab: the next tick draws at the ``BUSY`` pace
    busy: bool


def play_tick(playing: Sequence[Playable], busy: bool, clock: Callable[[], float] = time.monotonic) -> Tick:
    """One tick: each playing tab, the oldest served first, is asked for the frame due at the clock's time,
    until ``BUSY_SHARE`` of the period is spent. The first is asked however late it is (every tick moves one
    tab at least); a tab whose buffer holds more than ``BACKLOG`` messages is reached but not drawn (it goes
    first at the next tick, having waited longest). ``busy``: the last tick could not reach every tab, so this
    one draws at the ``BUSY`` pace (one tick late: the pace follows what the last tick managed)."""
    started = clock()
    pace = BUSY if busy else CALM
    reached = behind = frames = 0
    for tab in sorted(playing, key=lambda s: s.served_at):
        now = clock()
        if reached and now - started > BUSY_SHARE * PERIOD:
            break
        reached += 1
        if tab.backlog() > BACKLOG:  # its connection is behind: let it catch up
            behind += 1
            continue
        try:
            if tab.play_frame(now, pace):
                frames += 1
        except Exception:  # play_frame shows its own errors; this is a last line of defence
            LOG.exception("tab %s: the player could not draw a frame", tab.tab_id)
    return Tick(started, pace, reached, behind, frames, busy=reached < len(playing))


def rest(elapsed: float) -> float:
    """How long the player sleeps after a tick that took ``elapsed`` s: the rest of the period, and never less
    than ``REST_SHARE`` of it, so that viser's event loop gets a moment to send even after a late tick."""
    return max(PERIOD - elapsed, REST_SHARE * PERIOD)


class Player:
    """The thread that plays every tab: ``wake()`` when a tab starts playing, ``stop()`` at the end."""

    def __init__(self, sessions: Callable[[], Iterable[Playable]], name: str = "vsdemo-player"):
        self._sessions = sessions
        self._wake = threading.Event()
        self._stop = threading.Event()
        self.busy = False  # the last tick could not serve every playing tab
        self.ticks = 0
        self.frames = 0
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def wake(self) -> None:
        self._wake.set()

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    def stop(self) -> None:
        self._stop.set()
        self._wake.set()
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout=3.0)

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                playing = [s for s in self._sessions() if s.playing]
            except Exception:  # the app's table changed under us: take it again at the next tick
                LOG.exception("the player could not list the tabs")
                playing = []
            if not playing:
                self.busy = False
                self._wake.wait(0.25)
                self._wake.clear()
                continue
            tick = play_tick(playing, self.busy)
            del playing  # a closed tab's session must not live on in this frame
            self.ticks += 1
            self.frames += tick.frames
            self.busy = tick.busy
            self._stop.wait(rest(time.monotonic() - tick.started))
