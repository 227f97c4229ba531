"""``vsdemo serve``: one viser server, one session per browser tab.

The server binds to 127.0.0.1 unless told otherwise, shows no share button and
makes no share link: the page and its websocket never leave the machine. A
busy port is refused with a one-line message (viser alone would move to the
next free port without saying so). Ctrl-C or SIGTERM stop it cleanly.

One ``Player`` (``player.py``) plays every tab. When a tab closes, its session
is dropped (and when the last one closes, the rendered images and virtual
links the tabs shared: ``run.RENDERS``, ``run.LINKS``) and the memory it used
is handed back to the system
(``release_memory``: glibc keeps freed blocks in its arenas otherwise, and a
server that had 30 tabs would stay at its peak).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import errno
import gc
import os
import signal
import socket
import sys
import threading
import warnings
from pathlib import Path

import viser

from ..scenario import ScenarioError, load_scenario
from . import viser_fixes
from .basin_tab import shutdown_workers
from .player import Player
from .run import LINKS, RENDERS
from .session import Session


class PortBusy(RuntimeError):
    """The requested port is taken: ``str(error)`` is the message for the user."""


class CannotBind(ValueError):
    """The address cannot be listened on for a reason the user must change (not an address of this machine,
    a port out of range or reserved): ``str(error)`` is the message, naming the option and the cause."""


def check_bind(host: str, port: int) -> None:
    """Raise PortBusy or CannotBind, with the real cause, unless (host, port) can be bound right now.

    The causes are told apart because each needs its own fix: a name that does not resolve, an address
    that is not this machine's, a port that needs root, a port that another program holds.
    """
    if not 0 <= port <= 65535:
        raise CannotBind(f"--port {port}: must be from 1 to 65535 (or 0: any free port)")
    try:
        (family, kind, proto, _, address), *_ = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM,
                                                                   flags=socket.AI_PASSIVE)
    except (socket.gaierror, UnicodeError) as error:
        raise CannotBind(f"--host {host}: not an address, nor a name this machine can resolve "
                         f"({getattr(error, 'strerror', None) or error}); the default 127.0.0.1 is this machine "
                         "only, 0.0.0.0 every interface") from None
    with socket.socket(family, kind, proto) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as the server will: TIME_WAIT is not busy
        try:
            probe.bind(address)
        except OSError as error:
            if error.errno == errno.EADDRINUSE:
                raise PortBusy(f"port {port} on {host} is busy (another vsdemo or another program uses it); "
                               "choose another with --port") from None
            if error.errno == errno.EACCES:
                raise CannotBind(f"--port {port}: ports below 1024 need administrator rights here; choose "
                                 "another, e.g. --port 8080") from None
            if error.errno == errno.EADDRNOTAVAIL:
                raise CannotBind(f"--host {host}: not an address of this machine; the default 127.0.0.1 is this "
                                 "machine only, 0.0.0.0 every interface") from None
            raise CannotBind(f"--host {host} --port {port}: cannot listen there ({error.strerror})") from None


class App:
    """A running vsdemo server: ``App(lesson)`` starts it, ``sessions`` holds one Session per tab, ``stop()``."""

    def __init__(self, lesson_path: Path, host: str = "127.0.0.1", port: int = 8080):
        self.lesson_path = Path(lesson_path)
        load_scenario(self.lesson_path)  # a bad lesson fails here, with its one-line ScenarioError
        viser_fixes.install()  # before the server makes its first message buffer
        check_bind(host, port)  # viser alone would move to another port, or fail with a traceback
        self.server = viser.ViserServer(host=host, port=port, label="vsdemo", verbose=False)
        if port != 0 and self.server.get_port() != port:  # lost a race for the port: viser moved on
            self.server.stop()
            raise PortBusy(f"port {port} on {host} is busy; choose another with --port")
        self.host, self.port = host, self.server.get_port()
        self.server.gui.configure_theme(show_share_button=False, control_width="large")
        self.server.scene.world_axes.visible = False
        # the 3D view from behind and above the cameras, -y up as in the camera images
        self.server.scene.set_up_direction("-y")
        self.server.initial_camera.up = (0.0, -1.0, 0.0)
        self.server.initial_camera.position = (0.8, -0.5, -1.3)
        self.server.initial_camera.look_at = (0.1, 0.0, -0.35)
        self.sessions: dict[int, Session] = {}
        self._lock = threading.Lock()
        self.player = Player(self._playing_sessions)
        self.server.on_client_connect(self._connect)
        self.server.on_client_disconnect(self._disconnect)

    @property
    def url(self) -> str:
        """The address to open: localhost for a wildcard bind, an IPv6 address in brackets (RFC 3986).

        >>> App.url.fget(type("A", (), {"host": "::1", "port": 8094})())
        'http://[::1]:8094'
        """
        host = "localhost" if self.host in ("0.0.0.0", "::") else self.host
        if ":" in host:
            host = f"[{host}]"
        return f"http://{host}:{self.port}"

    def _playing_sessions(self) -> list[Session]:
        with self._lock:
            return list(self.sessions.values())

    def _connect(self, client: viser.ClientHandle) -> None:
        session = Session(client, self.lesson_path, self.player)
        with self._lock:
            self.sessions[client.client_id] = session
        if client.client_id not in self.server.get_clients():  # closed while it was being built
            self._disconnect(client)

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            session = self.sessions.pop(client.client_id, None)
        if session is not None:
            session.close()
            del session
            with self._lock:
                last = not self.sessions
            if last:  # nobody left: the images the tabs shared go too (a class comes back to an idle server)
                RENDERS.clear()
                LINKS.clear()
            release_memory()

    def stop(self) -> None:
        with self._lock:
            sessions, self.sessions = list(self.sessions.values()), {}
        for session in sessions:
            session.close()
        self.player.stop()
        shutdown_workers()  # the Basin tab's sweep process
        self.server.stop()


def _malloc_trim() -> "ctypes._CFuncPtr | None":
    """glibc's ``malloc_trim``, or None on another C library."""
    name = ctypes.util.find_library("c")
    try:
        return ctypes.CDLL(name).malloc_trim if name else None
    except (OSError, AttributeError):
        return None


_TRIM = _malloc_trim()


#: glibc's ``mallopt`` parameter for the most malloc arenas (``M_ARENA_MAX`` in <malloc.h>)
M_ARENA_MAX = -8
#: the arenas a server process may use: glibc gives each thread that meets contention an arena of its own
#: (up to 8 per core), and a thread's freed memory stays in its arena, beyond ``malloc_trim``'s reach when
#: fragmented. The soak's cycles of 30 tabs (viser's handler threads, the player, the tabs' simulations)
#: grew the server by 14 MB a cycle with the default and by 1 MB with 2 arenas (5 cycles: 275 -> 330 MB
#: against 252 -> 258 MB), at no cost in speed: the threads hold the GIL while they allocate anyway.
SERVER_ARENAS = 2


def limit_malloc_arenas(arenas: int = SERVER_ARENAS) -> bool:
    """Ask glibc to use at most ``arenas`` malloc arenas (True when it took it; False on another C library,
    or when ``MALLOC_ARENA_MAX`` is set in the environment, which then decides). Call it before the
    server's threads start."""
    if os.environ.get("MALLOC_ARENA_MAX"):
        return False
    name = ctypes.util.find_library("c")
    try:
        mallopt = ctypes.CDLL(name).mallopt if name else None
    except (OSError, AttributeError):
        return False
    return bool(mallopt is not None and mallopt(M_ARENA_MAX, int(arenas)) == 1)


def release_memory() -> None:
    """Collect what a closed tab left (its runs, images, plots) and give the freed memory back to the system."""
    gc.collect()
    if _TRIM is not None:
        _TRIM(0)


#: the environment variable that names the process a ``vsdemo serve`` stops with (the load tools and the soak
#: start servers of their own: a benchmark killed by a timeout must not leave its server running)
STOP_WITH_ENV = "VSDEMO_STOP_WITH"


def stopping_with_me() -> dict[str, str]:
    """The environment for a ``vsdemo serve`` subprocess that stops when this process ends."""
    return {**os.environ, STOP_WITH_ENV: str(os.getpid())}


def _parent_gone() -> bool:
    watched = os.environ.get(STOP_WITH_ENV, "")
    return watched.isdigit() and os.getppid() != int(watched)


def serve(lesson_path: Path, host: str = "127.0.0.1", port: int = 8080) -> int:
    """Run the web app until Ctrl-C / SIGTERM. Returns the exit code: 0, 1 when the port is busy, 2 for an
    address or a lesson the user must change."""
    # a tab closing while its frame is on the way: viser warns, nothing is wrong
    warnings.filterwarnings("ignore", message="Queued a .* on a closed connection")
    stop = threading.Event()

    def on_signal(signum: int, frame: object) -> None:
        stop.set()

    # the handlers first: viser answers HTTP before the app has finished starting, and a Ctrl-C then must
    # still stop it cleanly
    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    limit_malloc_arenas()
    try:
        app = App(lesson_path, host=host, port=port)
    except (PortBusy, CannotBind, ScenarioError) as error:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        print(f"vsdemo: {error}", file=sys.stderr)
        return 1 if isinstance(error, PortBusy) else 2
    print(f"vsdemo: serving {app.lesson_path.stem} at {app.url}  (Ctrl-C to stop)", flush=True)
    try:
        while not stop.wait(0.5):
            if _parent_gone():  # the tool that started this server is gone: stop as Ctrl-C would
                break
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        app.stop()
    print("vsdemo: stopped", flush=True)
    return 0
