"""The class server's soak: tabs opening, playing, changing settings and closing for half an hour, reported.

A server that a class keeps open for a lesson sees hundreds of tabs come and
go. What must hold after the hundredth is what held after the first: no
exception in its log, every new tab's Play plays, and the memory the closed
tabs used handed back (``server.release_memory``). A test cannot wait half an
hour, so this runs on demand, ``vsdemo bench --soak MINUTES``, and never in
the test suite (``tests/test_soak.py`` runs one short cycle of it).

``soak()`` starts a ``vsdemo serve`` process on a free port, as
``load.classroom_figures`` does, keeps everything it prints (its log), and
repeats a cycle until the time is up: ``tabs`` browserless tabs
(``load.LoadTab``) open and receive their page, press Play, a third of them
change the gain, another third switch to another lesson (the lessons taken in
turn, so that a long soak opens each one many times), the tabs play on for a
few seconds and close; the server's resident memory (``/proc``) is read once
it has settled. A last cycle checks that each of ``tabs`` new tabs' Play
advances its timeline. The report says the cycles, the tabs opened, the
exceptions found in the log (how many, and their first lines), the memory
after the first and the last close and their ratio, and whether each
criterion passed.
"""

from __future__ import annotations

import collections
import math
import os
import random
import signal
import socket
import subprocess
import sys
import threading
import time
from typing import Any, Callable

from ..lessons import catalogue
from .load import LoadTab, _rss_mb, wait_until
from .page_script import SHOWN_TABS_LABEL
from .panel import GAIN_LABEL
from .session import CAMERA_TAB
from .server import stopping_with_me

#: seconds the tabs of a cycle play (and re-simulate what was changed) before they close
PLAY_S = 5.0
#: seconds a tab is given to receive its page, and to show a new timeline value once Play is pressed
PAGE_TIMEOUT_S, PLAY_TIMEOUT_S = 120.0, 60.0
#: seconds the server is given to stop (Ctrl-C's SIGTERM) before it is killed
STOP_TIMEOUT_S = 60.0
#: the memory after the last close may exceed the memory after the first by this fraction at most
RSS_TOLERANCE = 0.25
#: how many lines of the log the report quotes around each exception, and the most exceptions it quotes
QUOTED_LINES, QUOTED_EXCEPTIONS = 6, 5
#: what a log line says when something went wrong (a traceback, viser's thread pool, asyncio, our logger)
ERROR_MARKS = ("Traceback (most recent call last)", "Task failed with exception", "Task exception was never",
               "connection handler failed", "Exception in thread", "Error", "error:")
#: what the status box says until the tab's first run is drawn (``panel.Panel``)
LOADING = "loading..."
#: the lines between two chained tracebacks
CHAINED = ("", "During handling of the above exception, another exception occurred:",
           "The above exception was the direct cause of the following exception:")
#: how the lines a healthy server prints start (vsdemo's own, viser's), and the characters of viser's box
EXPECTED_LINES = ("vsdemo: serving", "vsdemo: stopped", "(viser) Server stopped", "│", "╭", "╰")
BOX_CHARACTERS = set("│╭╮╰╯─╷╵ ")


class Server:
    """A ``vsdemo serve`` subprocess on a free port of this machine, its output kept line by line (``log``)."""

    def __init__(self) -> None:
        with socket.socket() as probe:
            probe.bind(("127.0.0.1", 0))
            self.port = probe.getsockname()[1]
        # a session of its own: its processes (the Basin tab's sweep worker) can be stopped with it (``stop``)
        self.process = subprocess.Popen([sys.executable, "-m", "vsdemo", "serve", "--port", str(self.port)],
                                        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                        start_new_session=True, env=stopping_with_me())
        #: seconds the server took to stop once told (SIGTERM), whether it had to be killed, and the processes
        #: it started that were still running after it (killed then)
        self.stop_seconds: float | None = None
        self.killed = False
        self.left: list[int] = []
        self.log: list[str] = []
        self._lock = threading.Lock()
        assert self.process.stdout is not None
        for line in self.process.stdout:  # viser's address box, then vsdemo's own line
            if "vsdemo:" in line:
                break
        else:
            line = "(no output)"
        if "serving" not in line:
            self.stop()
            raise RuntimeError(f"vsdemo serve did not start: {line.strip()}")
        # the rest of the output, read as it comes: the server never blocks on a full pipe
        threading.Thread(target=self._read, daemon=True, name="vsdemo-soak-log").start()

    def _read(self) -> None:
        assert self.process.stdout is not None
        for line in self.process.stdout:
            with self._lock:
                self.log.append(line.rstrip("\n"))

    def lines(self) -> list[str]:
        with self._lock:
            return list(self.log)

    def rss_mb(self) -> float:
        return _rss_mb(self.process.pid)

    def settled_rss_mb(self, timeout: float = 15.0) -> float:
        """The resident memory once the closed tabs are freed: read every second until it changes by less
        than 1 MB (at most ``timeout`` s; a server freeing its tabs drops within a second or two)."""
        time.sleep(2.0)
        deadline = time.monotonic() + timeout
        last = self.rss_mb()
        while time.monotonic() < deadline:
            time.sleep(1.0)
            now = self.rss_mb()
            if abs(now - last) < 1.0:
                return now
            last = now
        return last

    def stop(self, timeout: float = STOP_TIMEOUT_S) -> None:
        """SIGTERM, as Ctrl-C; after ``timeout`` s, SIGKILL. Then the processes the server started and left
        behind (its sweep worker) are counted (``left``) and killed: none may outlive the soak."""
        if self.process.poll() is None:
            told = time.monotonic()
            self.process.terminate()
            try:
                self.process.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.killed = True
                self.process.kill()
                self.process.wait()
            self.stop_seconds = round(time.monotonic() - told, 1)
        self.left = _group(self.process.pid)
        for pid in self.left:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


def _group(pgid: int) -> list[int]:
    """The processes of process group ``pgid`` (the server's session: what it started)."""
    members = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as stat:
                    fields = stat.read().rsplit(")", 1)[1].split()
            except OSError:  # gone meanwhile
                continue
            if int(fields[2]) == pgid:
                members.append(int(entry))
    return members


def exceptions_in(lines: list[str]) -> list[list[str]]:
    """The exceptions a server's log holds, each as its first lines: a traceback counts once, quoted from the
    line before it (where the app's logger names the tab and what it was doing) or from the line that says
    what failed (viser's thread pool, asyncio)."""
    spans: list[tuple[int, int]] = []
    i = 0
    while i < len(lines):
        if not any(mark in lines[i] for mark in ERROR_MARKS):
            i += 1
            continue
        start = i
        if lines[i].startswith("Traceback") and i > 0 and (not spans or spans[-1][1] < i):
            start = i - 1
        j = i + 1
        while True:
            while j < len(lines) and (lines[j].startswith((" ", "\t", "Traceback")) or lines[j] in CHAINED):
                j += 1
            if j > i + 1 or lines[i].startswith("Traceback"):
                j = min(j + 1, len(lines))  # the exception's own line ends its traceback
            if not any(text in CHAINED[1:] for text in lines[j:j + 2]):  # no exception chained to it
                break
        spans.append((start, j))
        i = j
    return [[f"line {s + 1}: {lines[s]}", *lines[s + 1:min(e, s + QUOTED_LINES)]] for s, e in spans]


def unexpected_lines(lines: list[str]) -> list[str]:
    """The lines of a server's log besides its own start and stop lines and viser's address box."""
    return [line for line in lines if line.strip() and not line.startswith(EXPECTED_LINES)
            and not set(line.strip()) <= BOX_CHARACTERS]


def _status(tab: LoadTab) -> str:
    """The tab's status box as it shows it (``panel.status_html``)."""
    with tab.lock:
        return next((str(element["props"].get("content")) for element in tab.mirror.gui.values()
                     if 'id="vs-status"' in str(element["props"].get("content", ""))), "")


def _page_ready(tab: LoadTab) -> bool:
    """Has the tab its page and its first run (a Play pressed before the run is drawn would find nothing)?"""
    status = _status(tab)
    return bool(tab.uuid_of("Playback") and tab.uuid_of("Lesson") and tab.uuid_of(GAIN_LABEL)
                and tab.uuid_of(SHOWN_TABS_LABEL) and tab.timeline_uuid and status and LOADING not in status)


def _played_since(tab: LoadTab, t0: float) -> bool:
    """Has a timeline value above 0 arrived since ``t0`` (Play pressed at 0 moves it on)?"""
    with tab.lock:
        return any(t >= t0 and value > 0 for t, value in tab.timeline)


def _at_the_end(tab: LoadTab) -> bool:
    """Has the tab's timeline reached the run's last iteration (it played to the end)?"""
    last, value = tab.timeline_max(), tab.last_value()
    return last is not None and value is not None and last > 0 and value >= last


def _status_says_playing(tab: LoadTab) -> bool:
    """Does the tab's status box say that it plays (``data-playing="1"``, which the page's script reads)?"""
    return 'id="vs-status" data-playing="1"' in _status(tab)


def _open(port: int, count: int) -> list[LoadTab]:
    """``count`` new tabs, once each has its page and its first run."""
    tabs = [LoadTab(port) for _ in range(count)]
    try:
        wait_until(lambda: all(_page_ready(tab) for tab in tabs), PAGE_TIMEOUT_S, f"{count} tabs to receive their page")
    except BaseException:
        _close(tabs)
        raise
    for tab in tabs:  # as a browser's page script reports it: the image panel shows its camera view
        tab.set_input(SHOWN_TABS_LABEL, CAMERA_TAB)
    return tabs


def _close(tabs: list[LoadTab]) -> None:
    for tab in tabs:
        try:
            tab.close()
        except Exception:  # a connection the server has already dropped: nothing left to close
            pass


def cycle(port: int, count: int, number: int, rng: random.Random, titles: list[str]) -> dict[str, Any]:
    """One cycle: ``count`` tabs open and press Play, a third change the gain, a third switch lesson (and press
    Play again once their new lesson has opened: it opens paused), they play for ``PLAY_S`` and close. Returns
    how many tabs were playing, or had played to the end, when they closed, and the tabs' decoding errors."""
    tabs = _open(port, count)
    try:
        for tab in tabs:
            tab.press("Play")
        switched: dict[int, float] = {}  # a tab's index -> when its lesson was switched
        lessons = [titles[0]] * count  # the lesson each tab shows (the server opens the default, listed first)
        for i, tab in enumerate(tabs):
            if i % 3 == 1:  # a setting of the Setup folder: re-simulates, plays on
                tab.set_input(GAIN_LABEL, round(rng.uniform(0.1, 2.0), 2))
            elif i % 3 == 2:  # another lesson, the catalogue in turn over the cycles
                lessons[i] = titles[(number * count + i) % len(titles)]
                tab.set_input("Lesson", lessons[i])
                switched[i] = time.monotonic()
        end = time.monotonic() + PLAY_S
        while time.monotonic() < end:
            time.sleep(0.5)
            for i in switched:
                if not _status_says_playing(tabs[i]) and time.monotonic() - switched[i] > 1.0:
                    tabs[i].press("Play")  # its new lesson has opened, paused (or is still opening)
        idle = [lesson for tab, lesson in zip(tabs, lessons) if not (_status_says_playing(tab) or _at_the_end(tab))]
        return {"played": count - len(idle), "idle_lessons": idle,
                "errors": sorted({error for tab in tabs for error in tab.errors})}
    finally:
        _close(tabs)


def final_check(port: int, count: int) -> dict[str, Any]:
    """``count`` new tabs press Play: how many show a new timeline value within ``PLAY_TIMEOUT_S``."""
    tabs = _open(port, count)
    try:
        pressed = time.monotonic()
        for tab in tabs:
            tab.press("Play")
        try:
            wait_until(lambda: all(_played_since(tab, pressed) for tab in tabs), PLAY_TIMEOUT_S,
                       f"{count} tabs to play")
        except TimeoutError:
            pass  # counted below
        return {"played": sum(_played_since(tab, pressed) for tab in tabs),
                "errors": sorted({error for tab in tabs for error in tab.errors})}
    finally:
        _close(tabs)


def soak(minutes: float = 30.0, tabs: int = 30, progress: Callable[[str], None] | None = None,
         seed: int = 0) -> dict[str, Any]:
    """Cycles of ``tabs`` tabs on one ``vsdemo serve`` process for ``minutes``, then a check of Play in ``tabs``
    new tabs; the report (JSON-ready) with a pass or fail per criterion. ``progress(words)`` is told each cycle."""
    if not minutes > 0 or tabs < 1:
        raise ValueError(f"soak: minutes must be > 0 and tabs >= 1 (got {minutes}, {tabs})")
    say = progress or (lambda words: None)
    titles = [entry.title for entry in catalogue()]
    rng = random.Random(seed)
    started = time.monotonic()
    end = started + minutes * 60.0
    server = Server()
    rss_after_close: list[float] = []
    opened = played = 0
    idle: collections.Counter[str] = collections.Counter()  # the lessons of the tabs not playing at a cycle's end
    client_errors: set[str] = set()
    failures: list[str] = []  # a cycle that could not be carried out (tabs that got no page, ...), and why
    check: dict[str, Any] = {"played": 0, "errors": []}
    number = 0
    try:
        rss_idle = server.rss_mb()
        while (number == 0 or time.monotonic() < end) and server.process.poll() is None:  # at least one cycle
            try:
                figures = cycle(server.port, tabs, number, rng, titles)
            except Exception as error:  # counted and reported; the next cycle tries again
                failures.append(f"cycle {number + 1}: {type(error).__name__}: {error}")
                figures = {"played": 0, "idle_lessons": [], "errors": []}
            opened += tabs
            played += figures["played"]
            idle.update(figures["idle_lessons"])
            client_errors.update(figures["errors"])
            if server.process.poll() is None:
                rss_after_close.append(round(server.settled_rss_mb(), 1))
            number += 1
            left = max(0.0, end - time.monotonic())
            say(f"cycle {number}: {figures['played']} of {tabs} tabs playing at its end; RSS after close "
                f"{rss_after_close[-1] if rss_after_close else 0:.0f} MB; {left / 60:.1f} min left")
        if server.process.poll() is None:
            say(f"checking Play in {tabs} new tabs")
            try:
                check = final_check(server.port, tabs)
            except Exception as error:
                failures.append(f"the check of Play: {type(error).__name__}: {error}")
            opened += tabs
            client_errors.update(check["errors"])
            rss_after_close.append(round(server.settled_rss_mb(), 1))
        else:
            failures.append(f"the server exited with code {server.process.returncode}")
    finally:
        server.stop()
    log = server.lines()
    exceptions = exceptions_in(log)
    unexpected = unexpected_lines(log)
    first, last = (rss_after_close[0], rss_after_close[-1]) if rss_after_close else (math.nan, math.nan)
    ratio = round(last / first, 3)
    criteria = {
        "no_exception_in_log": not exceptions,
        "every_tab_plays_at_the_end": check["played"] == tabs,
        "rss_within_25_percent": ratio <= 1.0 + RSS_TOLERANCE,
        "every_cycle_carried_out": not failures,
    }
    return {
        "minutes": round((time.monotonic() - started) / 60.0, 2),
        "cycles": number,
        "tabs_per_cycle": tabs,
        "tabs_opened": opened,
        "tabs_playing_at_cycle_ends": played,
        "lessons_not_playing_at_cycle_ends": dict(idle.most_common()),
        "final_check_played": check["played"],
        "exceptions": len(exceptions),
        "exception_lines": exceptions[:QUOTED_EXCEPTIONS],
        "client_errors": sorted(client_errors),
        "cycle_failures": failures,
        "log_lines": len(log),
        "unexpected_log_lines": len(unexpected),
        "first_unexpected_log_lines": unexpected[:QUOTED_LINES],
        "rss_idle_mb": round(rss_idle, 1),
        "rss_after_first_close_mb": first,
        "rss_after_last_close_mb": last,
        "rss_ratio": ratio,
        "rss_after_each_close_mb": rss_after_close,
        "server_stop_s": server.stop_seconds,
        "server_killed": server.killed,
        "processes_left_by_the_server": len(server.left),
        "criteria": criteria,
        "passed": all(criteria.values()),
    }
