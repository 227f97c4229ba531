"""Tabs without a browser: websocket clients that speak viser's protocol, to load a server and see what a tab shows.

A ``LoadTab`` connects as a browser tab does (viser's subprotocol, then a
viewer-camera message), decodes every window the server sends (two 8-byte
lengths, the zstd-compressed msgpack, then the raw binary buffers) and keeps
what a classroom measurement needs: the GUI elements by label (so it can press
"Play" as a browser would), and for the "Iteration" slider when each new value
*arrived*. Frames counted here are frames a tab received, not frames the
server produced. ``classroom()`` plays N tabs at once and reports the updates
per second that reached each one; ``vsdemo bench`` and the tests use it.

Its ``mirror`` (``TabMirror``) holds everything the tab shows, applied as
viser 1.1.1's web client applies the messages (``client/src/MessageHandler.tsx``,
``SceneTreeState.ts``, ``ControlPanel/GuiState.ts``): the scene nodes with their
props, poses and visibility, the GUI elements with their values and props,
the panels, the notifications and the 3D view's camera. ``snapshot()`` gives
it without what names one connection (uuids, owner ids), for comparing two
tabs with ``differences``.
"""

from __future__ import annotations

import hashlib
import statistics
import threading
import time
from typing import Any

import msgspec
import numpy as np
import viser
import websockets.sync.client
import zstandard
from viser import _messages

from .page_script import SHOWN_TABS_LABEL
from .session import CAMERA_TAB
from .server import stopping_with_me

#: the slider whose value is the playback frame (``panel.Panel.timeline``)
TIMELINE = "Iteration"
#: the scene node of the first run's camera (its frustum shows the camera image: ``scene.SceneView``)
CAMERA_NODE = "/camera/0"
#: the uuids of ``LoadTab.sync``'s markers (updates of GUI elements that do not exist: the browser drops them)
SYNC_PREFIX = "vsdemo-sync-"


def _subclass_names(cls: type) -> frozenset[str]:
    names: set[str] = set()
    for sub in cls.__subclasses__():
        names |= {sub.__name__} | _subclass_names(sub)
    return frozenset(names)


#: the messages that create a scene node, a GUI element (the client's isSceneNodeMessage, isGuiComponentMessage)
SCENE_NODES = _subclass_names(_messages._CreateSceneNodeMessage)
GUI_ELEMENTS = _subclass_names(_messages._CreateGuiComponentMessage)
IDENTITY = {"wxyz": (1.0, 0.0, 0.0, 0.0), "position": (0.0, 0.0, 0.0)}
#: the GuiSetPanel* messages: the panel axis each one sets
PANEL_AXES = {"GuiSetPanelPositionMessage": "position", "GuiSetPanelWidthMessage": "width",
              "GuiSetPanelHeightMessage": "height", "GuiSetPanelCollapsedMessage": "collapsed"}
#: the SetCamera* messages: the field of the 3D view's camera each one sets, and where its value is
CAMERA_FIELDS = {"SetCameraPositionMessage": ("position", "position"), "SetCameraLookAtMessage": ("look_at", "look_at"),
                 "SetCameraUpDirectionMessage": ("up_direction", "position"), "SetCameraFovMessage": ("fov", "fov"),
                 "SetCameraNearMessage": ("near", "near"), "SetCameraFarMessage": ("far", "far")}


def _resolve(value: Any, buffers: list[np.ndarray]) -> Any:
    """``value`` with viser's binary placeholders (``{"__binary_index": i, "dtype": ...}``) replaced by arrays."""
    if isinstance(value, dict):
        if "__binary_index" in value and "dtype" in value:
            return buffers[value["__binary_index"]].view(np.dtype(value["dtype"]))
        return {k: _resolve(v, buffers) for k, v in value.items()}
    if isinstance(value, list):
        return [_resolve(v, buffers) for v in value]
    return value


def decode_window(data: bytes) -> list[dict[str, Any]]:
    """The messages of one websocket frame sent by viser 1.1.1's server, numpy arrays (flat, as the browser's
    typed arrays) in place of its binary buffers (8-byte aligned after the compressed msgpack)."""
    inner_size = int.from_bytes(data[0:8], "little")
    compressed_size = int.from_bytes(data[8:16], "little")
    inner = msgspec.msgpack.decode(zstandard.ZstdDecompressor().decompress(
        data[16:16 + compressed_size], max_output_size=inner_size))
    lengths = inner.get("binaryBufferLengths") or ()
    if not lengths:
        return list(inner["messages"])
    buffers, offset = [], 16 + compressed_size
    for length in lengths:
        offset += (8 - offset % 8) % 8
        buffers.append(np.frombuffer(data, np.uint8, length, offset))
        offset += length
    return [_resolve(message, buffers) for message in inner["messages"]]


def _rank(node: dict[str, Any]) -> int:
    """viser's display rule between two variants of one name: real client > real broadcast > virtual client >
    virtual broadcast (``SceneTreeState.ts``, ``variantRank``)."""
    return (0 if node["virtual"] else 2) + (1 if node["owner"] else 0)


class TabMirror:
    """What a browser tab holds, built from the messages it received as viser 1.1.1's client builds it.

    Scene: one node per name, the effective variant of the name (a name may have a broadcast and a per-tab
    variant; the other one is kept aside, as ``shadow``, and its own messages update it). A node re-created
    under its name by the same owner keeps its pose and its visibility (the client keeps them for reconnect
    replays); a removal takes its pose away; a pose sent for a name with no node is kept for the node to come
    (``nodePoseData``). GUI: each element with its container, its value and its props; an update of a prop the
    element does not have is dropped, as the client drops it.
    """

    def __init__(self) -> None:
        self.nodes: dict[str, dict[str, Any]] = {}
        self.poses: dict[str, dict[str, tuple[float, ...]]] = {}  # the client's nodePoseData, by name
        self.root: dict[str, Any] = {"wxyz": None, "visible": True}
        self.gui: dict[str, dict[str, Any]] = {}  # uuid -> {"type", "container", "value", "props"}
        self.panels: dict[str, dict[str, Any]] = {}  # a standalone panel's uuid -> its props
        self.layout: dict[tuple[str, str], Any] = {}  # (panel uuid, axis) -> value
        self.notifications: dict[str, dict[str, Any]] = {}
        self.modals: dict[str, dict[str, Any]] = {}
        self.camera: dict[str, Any] = {}  # the 3D view's camera: what SetCamera* messages set
        self.initial_camera: dict[str, Any] = {}
        self.theme: dict[str, Any] = {}
        self.panel_label: str | None = None
        self.background: Any = None

    # ------------------------------------------------------------------ applying messages

    def apply(self, message: dict[str, Any]) -> None:
        kind = message.get("type", "")
        if kind in SCENE_NODES:
            self._create_node(message)
        elif kind == "RemoveSceneNodeMessage":
            self._remove_node(message["name"], message.get("owner") or "")
        elif kind == "SetOrientationMessage":
            self._update_node(message, "wxyz", tuple(message["wxyz"]))
        elif kind == "SetPositionMessage":
            self._update_node(message, "position", tuple(message["position"]))
        elif kind == "SetSceneNodeVisibilityMessage":
            self._update_node(message, "visible", bool(message["visible"]))
        elif kind == "SceneNodeUpdateMessage":
            self._update_node(message, "props", message["updates"])
        elif kind in GUI_ELEMENTS:
            self.gui[message["uuid"]] = {"type": kind, "container": message.get("container_uuid"),
                                         "value": message.get("value"), "props": dict(message["props"])}
        elif kind == "GuiUpdateMessage":
            self._update_gui(message["uuid"], message["updates"])
        elif kind == "GuiRemoveMessage":
            self.gui.pop(message["uuid"], None)  # no recursion: the server sends one per element
        elif kind == "GuiPanelMessage":
            self.panels[message["uuid"]] = dict(message["props"])
        elif kind == "GuiPanelRemoveMessage":
            self.panels.pop(message["uuid"], None)
        elif kind in PANEL_AXES:
            self.layout[(message["uuid"], PANEL_AXES[kind])] = message[PANEL_AXES[kind]]
        elif kind == "ResetGuiMessage":
            self.gui, self.panels, self.modals = {}, {}, {}
        elif kind in ("NotificationShowMessage", "NotificationUpdateMessage"):
            self.notifications[message["uuid"]] = dict(message["props"])
        elif kind == "RemoveNotificationMessage":
            self.notifications.pop(message["uuid"], None)
        elif kind == "GuiModalMessage":
            self.modals[message["uuid"]] = {"title": message["title"], "order": message["order"]}
        elif kind == "GuiCloseModalMessage":
            self.modals.pop(message["uuid"], None)
        elif kind in CAMERA_FIELDS:
            field, key = CAMERA_FIELDS[kind]
            value = message[key]
            if message.get("initial"):
                first = field not in self.initial_camera  # the first initial camera also moves the live one
                self.initial_camera[field] = value
                if not first:
                    return
            self.camera[field] = value
        elif kind == "ThemeConfigurationMessage":
            self.theme = {k: v for k, v in message.items() if k != "type"}
        elif kind == "SetGuiPanelLabelMessage":
            self.panel_label = message["label"]
        elif kind == "BackgroundImageMessage":
            self.background = message.get("rgb_data")

    def _create_node(self, message: dict[str, Any]) -> None:
        name, owner = message["name"], message.get("owner") or ""
        fresh = {"type": message["type"], "owner": owner, "virtual": bool(message.get("virtual")),
                 "props": dict(message["props"])}
        node = self.nodes.get(name)
        if node is not None and node["owner"] != owner:  # the other scope's variant of this name
            if _rank(fresh) >= _rank(node):  # the new one is shown; the old one waits aside, with its pose
                aside = {k: v for k, v in node.items() if k != "shadow"}
                aside.update(self.poses.get(name, IDENTITY))
                self.poses[name] = dict(IDENTITY)
                self.nodes[name] = {**fresh, "visible": True, "shadow": aside}
            else:
                node["shadow"] = {**fresh, "visible": True, **IDENTITY}
            return
        self.nodes[name] = {**fresh, "visible": node["visible"] if node is not None else True,
                            "shadow": node["shadow"] if node is not None else None}
        self.poses.setdefault(name, dict(IDENTITY))

    def _remove_node(self, name: str, owner: str) -> None:
        """One owner's variant of ``name`` and of the names under it (SceneTreeState's removeSceneNodeVariant)."""
        for each in [n for n in self.nodes if n == name or n.startswith(name + "/")]:
            node = self.nodes[each]
            shadow = node["shadow"]
            if node["owner"] == owner:
                if shadow is None:
                    del self.nodes[each]
                    self.poses.pop(each, None)
                    continue
                if not shadow["virtual"]:  # a promoted virtual anchor keeps the departing node's pose
                    self.poses[each] = {"wxyz": shadow["wxyz"], "position": shadow["position"]}
                self.nodes[each] = {"type": shadow["type"], "owner": shadow["owner"], "virtual": shadow["virtual"],
                                    "props": shadow["props"], "visible": True if shadow["virtual"] else
                                    shadow["visible"], "shadow": None}
            elif shadow is not None and shadow["owner"] == owner:
                node["shadow"] = None

    def _update_node(self, message: dict[str, Any], what: str, value: Any) -> None:
        name, owner = message["name"], message.get("owner") or ""
        if name == "":  # the root: one for every scope
            self.root[what] = value
            return
        node = self.nodes.get(name)
        if node is not None and node["owner"] != owner:  # for the variant aside, or for none (a removed one)
            shadow = node["shadow"]
            if shadow is not None and shadow["owner"] == owner:
                if what == "props":
                    shadow["props"].update(value)
                else:
                    shadow[what] = value
            return
        if what in ("wxyz", "position"):
            self.poses.setdefault(name, dict(IDENTITY))[what] = value
        elif node is not None and what == "props":
            node["props"].update(value)
        elif node is not None:
            node[what] = value

    def _update_gui(self, uuid: str, updates: dict[str, Any]) -> None:
        if uuid in self.panels:
            self.panels[uuid].update(updates)
            return
        element = self.gui.get(uuid)
        if element is None:
            return
        for key, value in updates.items():
            if key == "value":
                element["value"] = value
            elif key in element["props"]:
                element["props"][key] = value

    # ------------------------------------------------------------------ what the tab shows

    def pose(self, name: str) -> dict[str, tuple[float, ...]]:
        """The pose of scene node ``name`` (identity at 0 for a node never posed, as the client's default)."""
        return {**IDENTITY, **self.poses.get(name, {})}

    def shown(self, name: str) -> bool:
        """Is node ``name`` drawn: it and every node above it visible (the client's effective visibility)."""
        if not self.root["visible"]:
            return False
        parts = name.split("/")
        for i in range(2, len(parts) + 1):
            node = self.nodes.get("/".join(parts[:i]))
            if node is not None and not node["visible"]:
                return False
        return True

    def snapshot(self) -> dict[str, Any]:
        """What the tab shows, without the names of this connection: scene nodes by name (type, props, pose with
        its quaternion's sign fixed, visibility, drawn or not; not their owner), GUI elements by their place
        (``container/label``), each container's children in their order (not viser's order numbers, a counter of
        the server's), the panels, notifications, modals, the camera, theme and background."""
        scene = {}
        for name, node in self.nodes.items():
            pose = self.pose(name)
            q = np.asarray(pose["wxyz"], dtype=float)
            scene[name] = {"type": node["type"], "virtual": node["virtual"], "props": node["props"],
                           "wxyz": tuple(-q if q[np.flatnonzero(q)[0]] < 0 else q) if q.any() else tuple(q),
                           "position": tuple(pose["position"]), "visible": node["visible"], "shown": self.shown(name)}
        paths: dict[str, str] = {"root": "main"}
        panels = sorted(self.panels.items(), key=lambda item: item[1].get("order", 0))
        panel_props = {}
        for i, (uuid, props) in enumerate(panels):
            paths[uuid] = f"panel{i}"
            panel_props[f"panel{i}"] = self._tabbed(props, f"panel{i}", paths)
        gui: dict[str, Any] = {}
        children: dict[str, list[str]] = {}
        pending = ["root"] + [tab for _, props in panels for tab in props.get("_tab_container_ids", ())]
        while pending:
            container = pending.pop(0)
            path = paths.get(container)
            if path is None:
                continue
            members = sorted((e for e in self.gui.items() if e[1]["container"] == container),
                             key=lambda item: item[1]["props"].get("order", 0))
            keys = children.setdefault(path, [])
            for uuid, element in members:
                label = element["props"].get("label") or element["type"].removeprefix("Gui").removesuffix("Message")
                key = label if label not in keys else f"{label}#{sum(k.split('#')[0] == label for k in keys) + 1}"
                keys.append(key)
                paths[uuid] = f"{path}/{key}"
                props = self._tabbed(element["props"], paths[uuid], paths)
                pending.extend(element["props"].get("_tab_container_ids", ()))
                gui[paths[uuid]] = {"type": element["type"], "value": element["value"], "props": props}
                pending.append(uuid)
        layout = {f"{paths.get(uuid, '?') if uuid != 'viser-control-panel' else 'main'}:{axis}": value
                  for (uuid, axis), value in self.layout.items()}
        return {"scene": scene, "root": dict(self.root), "gui": gui, "children": children, "panels": panel_props,
                "layout": layout, "notifications": sorted(self.notifications.values(), key=repr),
                "modals": sorted(m["title"] for m in self.modals.values()), "camera": dict(self.camera),
                "initial_camera": dict(self.initial_camera), "theme": self.theme, "panel_label": self.panel_label,
                "background": self.background}

    @staticmethod
    def _tabbed(props: dict[str, Any], path: str, paths: dict[str, str]) -> dict[str, Any]:
        """``props`` without its order, its tabs' container uuids named by their labels (registered in ``paths``)."""
        out = {k: v for k, v in props.items() if k != "order"}
        if "_tab_container_ids" in out:
            names = [f"{path}/{label}" for label in props.get("_tab_labels", ())]
            for uuid, name in zip(props["_tab_container_ids"], names):
                paths[uuid] = name
            out["_tab_container_ids"] = names
        return out


def _digest(data: Any) -> str:
    return hashlib.sha1(bytes(data)).hexdigest()[:10]


def differences(a: Any, b: Any, where: str = "", atol: float = 1e-9, limit: int = 40) -> list[str]:
    """Where two snapshots differ (``where`` names the place): numbers beyond ``atol``, arrays elementwise (exactly
    for integer data such as image bytes), anything else by equality; the first ``limit`` places, then how many
    more there are."""
    out: list[str] = []

    def walk(x: Any, y: Any, at: str) -> None:
        if isinstance(x, dict) and isinstance(y, dict):
            for key in sorted(set(x) | set(y), key=str):
                place = f"{at}{key}" if str(key).startswith("/") else f"{at}/{key}"  # scene names start with /
                if key not in y:
                    out.append(f"{place}: only in the first")
                elif key not in x:
                    out.append(f"{place}: only in the second")
                else:
                    walk(x[key], y[key], place)
            return
        if isinstance(x, (bytes, memoryview)) or isinstance(y, (bytes, memoryview)):
            if x is None or y is None or bytes(x) != bytes(y):
                out.append(f"{at}: {_short(x)} != {_short(y)}")
            return
        if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            if x is None or y is None:
                out.append(f"{at}: {_short(x)} != {_short(y)}")
                return
            u, v = np.asarray(x), np.asarray(y)
            if u.shape != v.shape or u.dtype != v.dtype:
                out.append(f"{at}: {_short(u)} != {_short(v)}")
            elif u.dtype.kind == "f" and not np.allclose(u, v, rtol=0.0, atol=atol, equal_nan=True):
                out.append(f"{at}: differs by up to {np.nanmax(np.abs(u - v)):.3g}")
            elif u.dtype.kind != "f" and not np.array_equal(u, v):
                out.append(f"{at}: {_short(u)} != {_short(v)}")
            return
        if isinstance(x, (list, tuple)) and isinstance(y, (list, tuple)):
            if len(x) != len(y):
                out.append(f"{at}: {len(x)} items != {len(y)} items ({_short(x)} != {_short(y)})")
                return
            for i, (u, v) in enumerate(zip(x, y)):
                walk(u, v, f"{at}[{i}]")
            return
        numbers = (int, float, np.number)
        if isinstance(x, numbers) and isinstance(y, numbers) and not isinstance(x, bool) and not isinstance(y, bool):
            if not (abs(float(x) - float(y)) <= atol or (np.isnan(float(x)) and np.isnan(float(y)))):
                out.append(f"{at}: {float(x):.12g} != {float(y):.12g}")
            return
        if x != y:
            out.append(f"{at}: {_short(x)} != {_short(y)}")

    walk(a, b, where)
    return out if len(out) <= limit else out[:limit] + [f"... and {len(out) - limit} more places"]


def _short(value: Any) -> str:
    if isinstance(value, (bytes, memoryview)):
        return f"<{len(bytes(value))} bytes {_digest(value)}>"
    if isinstance(value, np.ndarray):
        return f"<{value.dtype} array {value.shape} {_digest(np.ascontiguousarray(value).view(np.uint8))}>"
    text = repr(value)
    return text if len(text) <= 160 else text[:157] + "..."


class LoadTab:
    """One tab on ``ws://host:port``: what it received and shows (``mirror``), and the buttons it can press."""

    def __init__(self, port: int, host: str = "127.0.0.1"):
        self.ws = websockets.sync.client.connect(f"ws://{host}:{port}", max_size=None,
                                                 subprotocols=[f"viser-v{viser.__version__}"])
        self.lock = threading.Lock()
        self.windows = 0
        self.bytes = 0
        self.last_window_at = time.monotonic()
        self.labels: dict[str, str] = {}  # GUI uuid -> label
        self.options: dict[str, tuple[str, ...]] = {}  # a button group's uuid -> its options
        #: (arrival time, value) of every new value of the timeline slider
        self.timeline: list[tuple[float, float]] = []
        #: arrival times of the images of the first run's camera (its frustum in the 3D view, ``CAMERA_NODE``)
        self.camera_images: list[float] = []
        self.timeline_uuid: str | None = None
        #: the tab's scene, GUI, panels and camera as the browser holds them
        self.mirror = TabMirror()
        self.marks: set[str] = set()  # the ``sync`` markers received
        self._syncs = 0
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
                    self.last_window_at = now
                    for message in messages:
                        self._note(message, now)
        except websockets.exceptions.ConnectionClosed:
            pass
        except Exception as error:  # a frame this client cannot read: the measurement says so
            self.errors.append(repr(error))

    def _note(self, message: dict[str, Any], now: float) -> None:
        kind = message.get("type", "")
        if kind == "GuiUpdateMessage" and str(message.get("uuid", "")).startswith(SYNC_PREFIX):
            self.marks.add(message["uuid"])
            return
        self.mirror.apply(message)
        if kind == "SceneNodeUpdateMessage" and message.get("name") == CAMERA_NODE and \
                "_image_data" in (message.get("updates") or {}):
            self.camera_images.append(now)
        props = message.get("props") or {}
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
            return self.mirror.pose(name)

    def snapshot(self) -> dict[str, Any]:
        """What this tab shows now (``TabMirror.snapshot``)."""
        with self.lock:
            return self.mirror.snapshot()

    def sync(self, client: viser.ClientHandle, timeout: float = 30.0) -> None:
        """Return once everything the server has queued for this tab so far has arrived and been applied.

        ``client`` is this tab's handle in the server (a server in this process): a marker is queued after
        what is queued, and messages arrive in order. The marker is an update of a GUI element that does not
        exist, which the browser drops (and the mirror too)."""
        self._syncs += 1
        mark = f"{SYNC_PREFIX}{id(self)}-{self._syncs}"
        client._websock_connection.queue_message(_messages.GuiUpdateMessage(mark, {}))
        client.flush()

        def arrived() -> bool:
            with self.lock:
                return mark in self.marks
        wait_until(arrived, timeout, "the tab's messages")

    def idle_seconds(self) -> float:
        """Seconds since the last window arrived."""
        with self.lock:
            return time.monotonic() - self.last_window_at

    def wait_quiet(self, quiet: float = 0.3, timeout: float = 30.0) -> None:
        """Return once no window has arrived for ``quiet`` seconds (TimeoutError after ``timeout``)."""
        wait_quiet([self], quiet, timeout)

    def uuid_of(self, label: str) -> str | None:
        with self.lock:
            return next((u for u, name in self.labels.items() if name == label), None)

    def press(self, option: str, group: str = "Playback") -> None:
        """Press a button of a button group ("Play" of "Playback") as the browser does."""
        uuid = self.uuid_of(group)
        if uuid is None:
            raise RuntimeError(f"this tab has no {group!r} buttons (yet)")
        self._set_value(uuid, option)

    def click(self, label: str) -> None:
        """Click the button labelled ``label`` as the browser does (viser's client sends the value True)."""
        uuid = self.uuid_of(label)
        if uuid is None:
            raise RuntimeError(f"this tab has no {label!r} button (yet)")
        self.send(_messages.GuiUpdateMessage(uuid, {"value": True}))

    def set_input(self, label: str, value: Any) -> None:
        """Change the GUI input labelled ``label`` as the browser does (any value: the server must check it)."""
        uuid = self.uuid_of(label)
        if uuid is None:
            raise RuntimeError(f"this tab has no input labelled {label!r}")
        self._set_value(uuid, value)

    def _set_value(self, uuid: str, value: Any) -> None:
        """As the browser's ``setValue``: the widget takes the value at once, then the server is told."""
        with self.lock:
            self.mirror.apply({"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": value}})
        self.send(_messages.GuiUpdateMessage(uuid, {"value": value}))

    def updates_between(self, t0: float, t1: float) -> int:
        """How many new timeline values arrived in [t0, t1)."""
        with self.lock:
            return sum(1 for t, _ in self.timeline if t0 <= t < t1)

    def camera_images_between(self, t0: float, t1: float) -> int:
        """How many images of the first run's camera arrived in [t0, t1)."""
        with self.lock:
            return sum(1 for t in self.camera_images if t0 <= t < t1)

    def reached_at(self, value: float) -> float | None:
        """When the timeline first showed ``value`` (the last iteration: when the run ended), else None."""
        with self.lock:
            return next((t for t, v in self.timeline if v >= value), None)

    def first_update_after(self, t0: float) -> float | None:
        with self.lock:
            return next((t - t0 for t, _ in self.timeline if t >= t0), None)

    def timeline_max(self) -> float | None:
        """The timeline slider's last iteration as this tab holds it (None before it arrived)."""
        with self.lock:
            element = self.mirror.gui.get(self.timeline_uuid or "")
            return None if element is None else element["props"].get("max")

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


def wait_quiet(tabs: list[LoadTab], quiet: float = 0.3, timeout: float = 30.0) -> None:
    """Return once none of ``tabs`` has received a window for ``quiet`` seconds (TimeoutError after ``timeout``)."""
    deadline = time.monotonic() + timeout
    while True:
        idle = min(tab.idle_seconds() for tab in tabs)
        if idle >= quiet:
            return
        if time.monotonic() > deadline:
            raise TimeoutError(f"tabs still received messages after {timeout:g} s")
        time.sleep(max(0.01, quiet - idle))


def classroom(port: int, tabs: int, seconds: float = 8.0, host: str = "127.0.0.1",
              gains: list[float] | None = None, nominal_s: float | None = None) -> dict[str, Any]:
    """``tabs`` tabs on one server press Play together; what reached each tab during ``seconds``.

    ``gains``: each tab first sets its own gain (a class on as many settings as tabs: no run is shared).
    ``nominal_s``: the playback's duration at the page's speed; then the tabs are also watched until their
    runs end (at most 1.5 times that), and when each ended is reported.

    Returns the median and the minimum over tabs of the timeline updates and of the camera images received
    per second while the tab played (until its run ended, or the window did), the median delay from Play to a
    tab's first update, when the runs ended, and the last iteration each tab had seen.
    """
    clients = [LoadTab(port, host) for _ in range(tabs)]
    try:
        wait_until(lambda: all(c.uuid_of("Playback") and c.timeline_uuid and c.uuid_of(SHOWN_TABS_LABEL)
                               for c in clients), 60.0, f"{tabs} tabs to receive their page")
        for client in clients:  # as the page's script reports it: the image panel opens on its camera view
            client.set_input(SHOWN_TABS_LABEL, CAMERA_TAB)
        time.sleep(0.5)  # the first runs drawn
        if gains is not None:
            from .panel import GAIN_LABEL
            for client, gain in zip(clients, gains):
                client.set_input(GAIN_LABEL, gain)
            # every tab simulated its own run and drew it (the server takes the 30 changes one after the other:
            # a short lull between two of them is not the end)
            wait_quiet(clients, quiet=2.0, timeout=120.0)
        pressed = time.monotonic()
        for client in clients:
            client.press("Play")
        time.sleep(seconds)
        end = time.monotonic()
        # each tab's rates over the time it played: a run shorter than the window (a higher gain) ends early,
        # and a tab that shows its last frame receives no more updates
        stops = []
        for c in clients:
            last, reached = c.timeline_max(), None
            if last is not None:
                reached = c.reached_at(last)
            stops.append(min(end, reached) if reached is not None and reached > pressed + 0.5 else end)
        rates = [c.updates_between(pressed, stop + 1e-6) / (stop - pressed) for c, stop in zip(clients, stops)]
        images = [c.camera_images_between(pressed, stop + 1e-6) / (stop - pressed) for c, stop in zip(clients, stops)]
        firsts = [c.first_update_after(pressed) for c in clients]
        out: dict[str, Any] = {
            "tabs": tabs, "seconds": round(end - pressed, 2),
            "updates_per_s_median": round(statistics.median(rates), 1),
            "updates_per_s_min": round(min(rates), 1),
            "camera_images_per_s_median": round(statistics.median(images), 1),
            "camera_images_per_s_min": round(min(images), 1),
            "first_update_s_median": round(statistics.median([f for f in firsts if f is not None]), 2)
            if any(f is not None for f in firsts) else None,
            "first_update_s_max": round(max(f for f in firsts if f is not None), 2)
            if any(f is not None for f in firsts) else None,
        }
        if nominal_s is not None:
            lasts = [c.timeline_max() for c in clients]
            wait_until(lambda: all(c.reached_at(m) is not None for c, m in zip(clients, lasts) if m is not None),
                       max(0.0, pressed + 1.5 * nominal_s - time.monotonic()) + 1.0, "the runs to end")
            ended = [c.reached_at(m) - pressed for c, m in zip(clients, lasts)  # type: ignore[operator]
                     if m is not None and c.reached_at(m) is not None]
            out.update({"nominal_s": round(nominal_s, 2), "ended_s_median": round(statistics.median(ended), 2),
                        "ended_s_max": round(max(ended), 2)})
        out["reached_iteration"] = [c.last_value() for c in clients]
        out["errors"] = sorted({e for c in clients for e in c.errors})
        return out
    finally:
        for client in clients:
            client.close()


def _nominal_playback_s() -> float:
    """How long the default lesson plays at the page's default speed (its iterations times dt, over the speed)."""
    from ..lessons import DEFAULT_LESSON, find_lesson
    from ..scenario import load_scenario
    from ..sim import simulate
    from .panel import DEFAULT_SPEED, SPEEDS

    result = simulate(load_scenario(find_lesson(DEFAULT_LESSON)))
    return result.iterations * result.dt / SPEEDS[DEFAULT_SPEED]


def _rss_mb(pid: int) -> float:
    with open(f"/proc/{pid}/status") as status:
        line = next(line for line in status if line.startswith("VmRSS:"))
    return int(line.split()[1]) / 1024


def _cpu_s(pid: int) -> float:
    import os
    with open(f"/proc/{pid}/stat") as stat:
        fields = stat.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def classroom_figures(tab_counts: tuple[int, ...] = (1, 10, 30), seconds: float = 8.0,
                      own_settings: tuple[int, ...] = ()) -> dict[str, Any]:
    """A ``vsdemo serve`` process (the default lesson) loaded by 1, 10, 30 tabs that play at once, clients in this
    process: updates and camera images per second received by each tab, when the runs ended against the
    playback's nominal duration, the server's CPU (cores) while they play, its memory idle, at the peak, and a
    few seconds after the tabs closed. ``own_settings``: tab counts run again with a gain of its own per tab
    (``"own_settings": true`` in their figures)."""
    import socket
    import subprocess
    import sys

    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    server = subprocess.Popen([sys.executable, "-m", "vsdemo", "serve", "--port", str(port)],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=stopping_with_me())
    try:
        assert server.stdout is not None
        for line in server.stdout:  # viser's address box, then vsdemo's own line
            if "vsdemo:" in line:
                break
        if "serving" not in line:
            raise RuntimeError(f"vsdemo serve did not start: {line.strip()}")
        threading.Thread(target=server.stdout.read, daemon=True).start()  # never block the server on its output
        out: dict[str, Any] = {"idle_rss_mb": round(_rss_mb(server.pid), 1), "runs": []}
        nominal = _nominal_playback_s()
        for tabs, own in [(n, False) for n in tab_counts] + [(n, True) for n in own_settings]:
            cpu0 = _cpu_s(server.pid)
            gains = [round(0.5 + 0.02 * i, 3) for i in range(tabs)] if own else None
            figures = classroom(port, tabs, seconds, gains=gains, nominal_s=None if own else nominal)
            if own:
                figures["own_settings"] = True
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


def shared_frames_figures(tabs: int = 30, seconds: float = 10.0) -> dict[str, Any]:
    """``tabs`` tabs of an in-process server play the default lesson to its end: how many runs they hold between
    them (one: they share it), the bytes of the pictures made of it (``frames.PICTURES``), and what is left once
    every tab has closed (nothing)."""
    import gc
    import socket

    from ..lessons import DEFAULT_LESSON, find_lesson
    from . import frames
    from .server import App

    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    app = App(find_lesson(DEFAULT_LESSON), port=port)
    clients: list[LoadTab] = []
    try:
        clients = [LoadTab(port) for _ in range(tabs)]
        wait_until(lambda: len(app.sessions) == tabs and all(s.runs for s in list(app.sessions.values()))
                   and all(c.uuid_of(SHOWN_TABS_LABEL) and c.uuid_of("Playback") for c in clients), 60.0,
                   f"{tabs} sessions, their runs and their pages")
        for client in clients:
            client.set_input(SHOWN_TABS_LABEL, CAMERA_TAB)
            client.press("Play")
        wait_until(lambda: all(not s.playing and s.k == s.last for s in list(app.sessions.values())),
                   max(60.0, 4 * seconds), "every tab to play to its end")
        sessions = list(app.sessions.values())
        held = {id(run) for s in sessions for run in s.runs}
        out: dict[str, Any] = {"tabs": tabs, "runs_held": len(held), "runs_in_store": len(frames.RUNS),
                               "pictures": len(frames.PICTURES),
                               "picture_mb": round(frames.PICTURES.bytes / 1e6, 2),
                               "iterations": sessions[0].last}
        del sessions
    finally:
        for client in clients:
            client.close()
        wait_until(lambda: not app.sessions, 30.0, "the tabs to close")
        app.stop()
    gc.collect()
    wait_until(lambda: len(frames.RUNS) == 0 and frames.PICTURES.bytes == 0, 10.0, "the shared frames to be freed")
    out.update({"runs_in_store_after_close": len(frames.RUNS),
                "picture_mb_after_close": round(frames.PICTURES.bytes / 1e6, 2)})
    return out
