"""Tabs without a browser: websocket clients that speak viser's protocol, to load a server and count what arrives.

A ``LoadTab`` connects as a browser tab does (viser's subprotocol, then a
viewer-camera message), decodes every window the server sends (two 8-byte
lengths, the zstd-compressed msgpack, then raw buffers) and keeps what a
classroom measurement needs: the GUI elements by label (so it can press
"Play" as a browser would), for the "Iteration" slider when each new value
*arrived*, and the scene nodes' poses as the browser holds them (a node
re-created under its name keeps the pose it had, as viser's client does, until
a pose message or its removal arrives). Frames counted here are frames a tab received, not frames the
server produced. ``classroom()`` plays N tabs at once and reports the updates
per second that reached each one; ``vsdemo bench`` and the tests use it.
"""

from __future__ import annotations

import statistics
import threading
import time
from typing import Any

import msgspec
import viser
import websockets.sync.client
import zstandard
from viser import _messages

#: the slider whose value is the playback frame (``panel.Panel.timeline``)
TIMELINE = "Iteration"


def decode_window(data: bytes) -> list[dict[str, Any]]:
    """The messages of one websocket frame sent by viser 1.1.1's server."""
    inner_size = int.from_bytes(data[0:8], "little")
    compressed_size = int.from_bytes(data[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(data[16:16 + compressed_size], max_output_size=inner_size)
    return list(msgspec.msgpack.decode(inner)["messages"])


class LoadTab:
    """One tab on ``ws://host:port``: what it received, and the buttons it can press."""

    def __init__(self, port: int, host: str = "127.0.0.1"):
        self.ws = websockets.sync.client.connect(f"ws://{host}:{port}", max_size=None,
                                                 subprotocols=[f"viser-v{viser.__version__}"])
        self.lock = threading.Lock()
        self.windows = 0
        self.bytes = 0
        self.labels: dict[str, str] = {}  # GUI uuid -> label
        self.options: dict[str, tuple[str, ...]] = {}  # a button group's uuid -> its options
        #: (arrival time, value) of every new value of the timeline slider
        self.timeline: list[tuple[float, float]] = []
        self.timeline_uuid: str | None = None
        #: scene node name -> {"wxyz": ..., "position": ...} as the browser holds them
        self.poses: dict[str, dict[str, tuple[float, ...]]] = {}
        self.errors: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True, name="vsdemo-load-tab")
        self._reader.start()
        self.send(_messages.ViewerCameraMessage(
            wxyz=(1.0, 0.0, 0.0, 0.0), position=(0.0, 0.0, -2.0), fov=1.0, near=0.01, far=100.0,
            image_height=720, image_width=1280, look_at=(0.0, 0.0, 0.0), up_direction=(0.0, -1.0, 0.0)))

    def send(self, message: _messages.Message) -> None:
        self.ws.send(msgspec.msgpack.encode(message.as_serializable_dict()))

    def _read(self) -> None:
        try:
            while True:
                data = self.ws.recv()
                now = time.monotonic()
                if not isinstance(data, bytes):
                    continue
                messages = decode_window(data)
                with self.lock:
                    self.windows += 1
                    self.bytes += len(data)
                    for message in messages:
                        self._note(message, now)
        except websockets.exceptions.ConnectionClosed:
            pass
        except Exception as error:  # a frame this client cannot read: the measurement says so
            self.errors.append(repr(error))

    def _note(self, message: dict[str, Any], now: float) -> None:
        kind = message.get("type", "")
        props = message.get("props") or {}
        name = message.get("name")
        if kind == "RemoveSceneNodeMessage" and name is not None:
            for node in [n for n in self.poses if n == name or n.startswith(name + "/")]:
                del self.poses[node]
        elif kind == "SetOrientationMessage" and name is not None:
            self.poses.setdefault(name, {})["wxyz"] = tuple(message["wxyz"])
        elif kind == "SetPositionMessage" and name is not None:
            self.poses.setdefault(name, {})["position"] = tuple(message["position"])
        if kind.startswith("Gui") and "label" in props and "uuid" in message:
            self.labels[message["uuid"]] = props["label"]
            if "options" in props:
                self.options[message["uuid"]] = tuple(props["options"])
            if props["label"] == TIMELINE:
                self.timeline_uuid = message["uuid"]
        elif kind == "GuiUpdateMessage" and message.get("uuid") == self.timeline_uuid:
            value = (message.get("updates") or {}).get("value")
            if value is not None and (not self.timeline or self.timeline[-1][1] != value):
                self.timeline.append((now, float(value)))

    def pose(self, name: str) -> dict[str, tuple[float, ...]]:
        """The pose of scene node ``name`` as this tab holds it (viser's client default: identity at 0)."""
        with self.lock:
            held = dict(self.poses.get(name, {}))
        return {"wxyz": held.get("wxyz", (1.0, 0.0, 0.0, 0.0)), "position": held.get("position", (0.0, 0.0, 0.0))}

    def uuid_of(self, label: str) -> str | None:
        with self.lock:
            return next((u for u, name in self.labels.items() if name == label), None)

    def press(self, option: str, group: str = "Playback") -> None:
        """Press a button of a button group ("Play" of "Playback") as the browser does."""
        uuid = self.uuid_of(group)
        if uuid is None:
            raise RuntimeError(f"this tab has no {group!r} buttons (yet)")
        self.send(_messages.GuiUpdateMessage(uuid, {"value": option}))

    def set_input(self, label: str, value: Any) -> None:
        """Change the GUI input labelled ``label`` as the browser does (any value: the server must check it)."""
        uuid = self.uuid_of(label)
        if uuid is None:
            raise RuntimeError(f"this tab has no input labelled {label!r}")
        self.send(_messages.GuiUpdateMessage(uuid, {"value": value}))

    def updates_between(self, t0: float, t1: float) -> int:
        """How many new timeline values arrived in [t0, t1)."""
        with self.lock:
            return sum(1 for t, _ in self.timeline if t0 <= t < t1)

    def first_update_after(self, t0: float) -> float | None:
        with self.lock:
            return next((t - t0 for t, _ in self.timeline if t >= t0), None)

    def last_value(self) -> float | None:
        with self.lock:
            return self.timeline[-1][1] if self.timeline else None

    def close(self) -> None:
        self.ws.close()


def wait_until(condition, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise TimeoutError(f"timed out after {timeout:g} s waiting for {what}")
        time.sleep(0.02)


def classroom(port: int, tabs: int, seconds: float = 8.0, host: str = "127.0.0.1") -> dict[str, Any]:
    """``tabs`` tabs on one server press Play together; what reached each tab during ``seconds``.

    Returns the median and the minimum over tabs of the timeline updates received per second, the median
    delay from Play to a tab's first update, and the last iteration each tab had seen.
    """
    clients = [LoadTab(port, host) for _ in range(tabs)]
    try:
        wait_until(lambda: all(c.uuid_of("Playback") and c.timeline_uuid for c in clients), 60.0,
                   f"{tabs} tabs to receive their page")
        time.sleep(0.5)  # the first runs drawn
        pressed = time.monotonic()
        for client in clients:
            client.press("Play")
        time.sleep(seconds)
        end = time.monotonic()
        rates = [c.updates_between(pressed, end) / (end - pressed) for c in clients]
        firsts = [c.first_update_after(pressed) for c in clients]
        return {"tabs": tabs, "seconds": round(end - pressed, 2),
                "updates_per_s_median": round(statistics.median(rates), 1),
                "updates_per_s_min": round(min(rates), 1),
                "first_update_s_median": round(statistics.median([f for f in firsts if f is not None]), 2)
                if any(f is not None for f in firsts) else None,
                "reached_iteration": [c.last_value() for c in clients],
                "errors": sorted({e for c in clients for e in c.errors})}
    finally:
        for client in clients:
            client.close()


def _rss_mb(pid: int) -> float:
    with open(f"/proc/{pid}/status") as status:
        line = next(line for line in status if line.startswith("VmRSS:"))
    return int(line.split()[1]) / 1024


def _cpu_s(pid: int) -> float:
    import os
    with open(f"/proc/{pid}/stat") as stat:
        fields = stat.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def classroom_figures(tab_counts: tuple[int, ...] = (1, 10, 30), seconds: float = 8.0) -> dict[str, Any]:
    """A ``vsdemo serve`` process (the default lesson) loaded by 1, 10, 30 tabs that play at once, clients in this
    process: updates per second received by each tab, the server's CPU (cores) while they play, its memory idle,
    at the peak, and a few seconds after the tabs closed."""
    import socket
    import subprocess
    import sys

    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    server = subprocess.Popen([sys.executable, "-m", "vsdemo", "serve", "--port", str(port)],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert server.stdout is not None
        for line in server.stdout:  # viser's address box, then vsdemo's own line
            if "vsdemo:" in line:
                break
        if "serving" not in line:
            raise RuntimeError(f"vsdemo serve did not start: {line.strip()}")
        threading.Thread(target=server.stdout.read, daemon=True).start()  # never block the server on its output
        out: dict[str, Any] = {"idle_rss_mb": round(_rss_mb(server.pid), 1), "runs": []}
        for tabs in tab_counts:
            cpu0 = _cpu_s(server.pid)
            figures = classroom(port, tabs, seconds)
            figures["server_cpu_cores"] = round((_cpu_s(server.pid) - cpu0) / (figures["seconds"] + 1.0), 2)
            figures["peak_rss_mb"] = round(_rss_mb(server.pid), 1)
            time.sleep(3.0)
            figures["rss_after_close_mb"] = round(_rss_mb(server.pid), 1)
            last = figures.pop("reached_iteration")
            figures["reached_iteration_min"] = min((v for v in last if v is not None), default=None)
            out["runs"].append(figures)
        return out
    finally:
        server.terminate()
        try:
            server.wait(timeout=10)
        except subprocess.TimeoutExpired:
            server.kill()
