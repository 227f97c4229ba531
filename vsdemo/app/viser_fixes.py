"""One fix to viser 1.1.1 that a server for a whole class needs: its message buffer's events, set from any thread.

viser's ``AsyncMessageBuffer.push`` (called by every handle update, from
whatever thread makes it) calls ``asyncio.Event.set()`` on its ``message_event``
directly, besides scheduling the same call on the event loop. ``Event.set``
walks the event's deque of waiters, which the event loop's thread changes when
its window loop starts or stops waiting: under load the walk and the change
meet, the pushing thread dies with ``RuntimeError: deque mutated during
iteration`` (seen in a tab's player thread after minutes of 30 tabs playing),
and the waiter may miss its wake-up. The direct call is redundant (viser also
calls ``call_soon_threadsafe(event.set)`` wherever a waiter needs waking, and
nothing reads the event synchronously), so a set from a thread that is not the
loop's is handed to the loop instead. ``install()`` is idempotent and is called
before the server is made (``server.App``).
"""

from __future__ import annotations

import asyncio
import functools

from viser.infra import _async_message_buffer

_INSTALLED = "_vsdemo_thread_safe_events"


class LoopEvent(asyncio.Event):
    """An ``asyncio.Event`` of ``loop`` whose ``set()`` may be called from any thread."""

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
            return
        try:
            self._owner.call_soon_threadsafe(super().set)
        except RuntimeError:  # the loop is closed (the server stopped): nobody waits any more
            pass


def install() -> None:
    """Make every message buffer created from now on use ``LoopEvent``s."""
    cls = _async_message_buffer.AsyncMessageBuffer
    if getattr(cls, _INSTALLED, False):
        return
    original = cls.__init__

    @functools.wraps(original)
    def __init__(self, *args, **kwargs) -> None:  # type: ignore[no-untyped-def]
        original(self, *args, **kwargs)
        self.message_event = LoopEvent(self.event_loop)
        self.flush_event = LoopEvent(self.event_loop)

    cls.__init__ = __init__  # type: ignore[method-assign]
    setattr(cls, _INSTALLED, True)
