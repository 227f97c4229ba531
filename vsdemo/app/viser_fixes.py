"""Three fixes to viser 1.1.1 that a server for a whole class needs: its message buffer's events, set from any
thread; a client's value of the wrong type, dropped with a warning rather than an error in the event loop;
and its icons, read from their zip once.

viser's ``AsyncMessageBuffer.push`` (called by every handle update, from
whatever thread makes it) calls ``asyncio.Event.set()`` on its ``message_event``
directly, besides scheduling the same call on the event loop. ``Event.set``
walks the event's deque of waiters, which the event loop's thread changes when
its window loop starts or stops waiting: under load the walk and the change
meet, the pushing thread dies with ``RuntimeError: deque mutated during
iteration`` (seen in a tab's player thread after minutes of 30 tabs playing),
and the waiter may miss its wake-up. The direct call is redundant: viser also
calls ``call_soon_threadsafe(event.set)`` wherever a waiter needs waking
(after the push outside an atomic block, at the end of an atomic block, on
flush and on close), and nothing reads the event synchronously. So a set
from a thread that is not the loop's is dropped: the loop is woken by those
calls. Handing it to the loop instead (what this fix did first) cost one
``call_soon_threadsafe``, a write to the loop's wake-up pipe, per message:
about 26 us each, 14 messages a frame, for thirty tabs. ``install()`` is
idempotent and is called before the server is made (``server.App``).

viser casts a GUI value a client sends (``float()`` for a number box) in its
event loop, before any callback of ours: a client that speaks viser's
protocol and sends a string, a list or nothing for a number (a browser never
does) made the loop log "Task exception was never retrieved" with a
traceback. ``install()`` wraps the handler of incoming messages: such a
message is dropped, with one warning line on the "vsdemo.app" logger naming
the client and the message, and the tab goes on as if it had not been sent.

viser reads each icon (``viser._icons.svg_from_icon``) by opening its zip of 30,000 icons again: 67 ms a
first use, for the central directory, 0.47 s of the first tab's 0.74 s. ``install()`` has it read the
directory once (``icon_svg``).
"""

from __future__ import annotations

import asyncio
import functools
import logging
import threading
import zipfile

from viser import _gui_api, _gui_handles, _icons
from viser.infra import _async_message_buffer, _infra

LOG = logging.getLogger("vsdemo.app")

_INSTALLED = "_vsdemo_thread_safe_events"


class LoopEvent(asyncio.Event):
    """An ``asyncio.Event`` of ``loop`` whose ``set()`` does nothing outside the loop's thread (viser wakes the
    loop itself there: module docstring), and sets it in the loop's thread."""

    def __init__(self, loop: asyncio.AbstractEventLoop):
        super().__init__()
        self._owner = loop

    def set(self) -> None:
        try:
            running = asyncio.get_running_loop()
        except RuntimeError:  # a thread that runs no event loop: a GUI callback, the player
            running = None
        if running is self._owner:
            super().set()


_ICONS: zipfile.ZipFile | None = None
_ICONS_LOCK = threading.Lock()


@functools.lru_cache(maxsize=None)
def icon_svg(icon_name: str) -> str:
    """viser's ``svg_from_icon``, reading the icons' zip once per process instead of once per icon."""
    global _ICONS
    with _ICONS_LOCK:
        if _ICONS is None:
            _ICONS = zipfile.ZipFile(_icons.ICONS_DIR / "tabler-icons.zip")
        return _ICONS.read(f"{icon_name}.svg").decode("utf-8")


def install() -> None:
    """Make every message buffer created from now on use ``LoopEvent``s; read icons from one open zip."""
    cls = _async_message_buffer.AsyncMessageBuffer
    if getattr(cls, _INSTALLED, False):
        return
    for module in (_gui_api, _gui_handles):
        module.svg_from_icon = icon_svg  # type: ignore[attr-defined]
    original = cls.__init__

    @functools.wraps(original)
    def __init__(self, *args, **kwargs) -> None:  # type: ignore[no-untyped-def]
        original(self, *args, **kwargs)
        self.message_event = LoopEvent(self.event_loop)
        self.flush_event = LoopEvent(self.event_loop)

    cls.__init__ = __init__  # type: ignore[method-assign]
    setattr(cls, _INSTALLED, True)

    handler = _infra.WebsockMessageHandler
    incoming = handler._handle_incoming_message

    @functools.wraps(incoming)
    async def _handle_incoming_message(self, client_id, message) -> None:  # type: ignore[no-untyped-def]
        try:
            await incoming(self, client_id, message)
        except (TypeError, ValueError) as error:  # a value viser cannot cast: a client's mistake, not ours
            LOG.warning("client %s sent a %s that viser cannot read (%s: %s); dropped", client_id,
                        type(message).__name__, type(error).__name__, error)

    handler._handle_incoming_message = _handle_incoming_message  # type: ignore[method-assign]
