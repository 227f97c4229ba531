"""Frames as data: what a run shows is made once and shared by every tab that shows it.

Thirty students on the default lesson look at the same 419 frames. A tab
used to simulate its own copy of the run and draw and encode its own camera
images frame by frame, so a class cost thirty times one tab. Here:

- ``RunStore`` (one per server, ``RUNS``) holds the runs the tabs show, by
  what decides them: the run's label and its scenario's canonical TOML (and
  the file it came from, which relative asset paths are read against). A
  tab asks it for a run; the first asker simulates, the others that ask at
  the same moment wait for that run instead of simulating it again; the store
  keeps a run only as long as some tab holds it (weak references), so the
  frames of a lesson nobody shows any more are freed with it.
- ``EncodedPicture`` is a picture as the browser receives it: its JPEG (or
  PNG) bytes and, for the image panel's schematic picture, its overlay
  primitives as SVG (``image_view.image_view_svg``): the panel sends
  whichever is smaller (``goes_as_svg``; the primitives are a third to a half
  of the JPEG's bytes on the lessons' frames, ``vsdemo bench`` says per
  lesson). It is made once per frame (``Run.picture``) and kept in ``PICTURES``,
  a cache of at most ``PICTURE_BUDGET_MB`` for the whole server, least
  recently used dropped first (thirty tabs on thirty settings would hold
  thirty runs' frames otherwise: about 35 MB each for the default lesson);
  a run's pictures go when the run goes. ``show_picture`` hands those bytes
  to a viser image or camera frustum without encoding them again: the player
  only sends.

``PICTURES.bytes`` says how much the shared frames hold (``vsdemo bench``
reports it under 30 tabs).
"""

from __future__ import annotations

import threading
import weakref
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

import cv2
import numpy as np

from ..export import scenario_toml
from ..scenario import Scenario

if TYPE_CHECKING:
    from .run import Run

#: viser's JPEG quality when a handle was made without one (``viser._image_encoding``)
VISER_JPEG_QUALITY = 75
#: the most the pictures of all runs may hold together (MB)
PICTURE_BUDGET_MB = 256.0


@dataclass(frozen=True, eq=False)
class EncodedPicture:
    """An RGB picture as it goes to the browser: ``data`` holds its ``format`` ("jpeg" or "png") bytes.

    ``np.asarray(picture)`` decodes it (what the tab shows, compression included): a handle's ``image``
    reads as the picture the browser holds.

    >>> picture = encode(np.full((4, 6, 3), 200, np.uint8), 90)
    >>> picture.format, picture.shape, int(np.asarray(picture)[0, 0, 1])
    ('jpeg', (4, 6, 3), 200)
    """

    data: bytes
    format: str
    shape: tuple[int, ...]
    #: the same picture as overlay primitives (an HTML element holding an SVG), or None (a photograph)
    svg: str | None = None

    @property
    def goes_as_svg(self) -> bool:
        """Is the picture sent as its primitives (they take fewer bytes than its JPEG)?"""
        return self.svg is not None and len(self.svg.encode("utf-8")) < len(self.data)

    def __array__(self, dtype: Any = None, copy: Any = None) -> np.ndarray:
        decoded = cv2.imdecode(np.frombuffer(self.data, np.uint8), cv2.IMREAD_UNCHANGED)
        if decoded.ndim == 3:
            decoded = cv2.cvtColor(decoded, cv2.COLOR_BGRA2RGBA if decoded.shape[2] == 4 else cv2.COLOR_BGR2RGB)
        return decoded if dtype is None else decoded.astype(dtype)

    def __getitem__(self, index: Any) -> np.ndarray:
        return np.asarray(self)[index]

    @property
    def nbytes(self) -> int:
        return len(self.data) + (len(self.svg) if self.svg is not None else 0)


def encode(image: np.ndarray, jpeg_quality: int | None = None, svg: str | None = None) -> EncodedPicture:
    """An (H, W, 3) uint8 RGB picture as JPEG bytes (RGBA as PNG, as viser's "auto" format does), with its
    overlay primitives ``svg`` when it has them."""
    image = np.ascontiguousarray(image)
    if image.dtype != np.uint8:
        image = np.clip(image, 0, 255).astype(np.uint8)
    if image.ndim == 3 and image.shape[2] == 4:
        ok, data = cv2.imencode(".png", cv2.cvtColor(image, cv2.COLOR_RGBA2BGRA))
        kind = "png"
    else:
        quality = VISER_JPEG_QUALITY if jpeg_quality is None else int(jpeg_quality)
        ok, data = cv2.imencode(".jpeg", cv2.cvtColor(image, cv2.COLOR_RGB2BGR),
                                [int(cv2.IMWRITE_JPEG_QUALITY), quality])
        kind = "jpeg"
    if not ok:
        raise ValueError(f"the picture of shape {image.shape} could not be encoded")
    return EncodedPicture(data.tobytes(), kind, tuple(image.shape), svg)


def jpeg_quality(handle: Any) -> int | None:
    """The JPEG quality a viser image or frustum handle was made with (None: viser's default)."""
    return getattr(handle, "_jpeg_quality", None)


def show_picture(handle: Any, picture: EncodedPicture) -> None:
    """Show ``picture`` on a viser GUI image or camera frustum, sending its bytes as they are (the handle's
    ``image`` setter would encode the picture again, once per tab). Nothing is sent when the handle
    already shows these bytes."""
    data_prop = "_image_data" if hasattr(handle._impl.props, "_image_data") else "_data"  # a frustum's, an image's
    if getattr(handle._impl.props, data_prop) is picture.data:
        return
    object.__setattr__(handle, "_image", picture)
    handle._format = picture.format
    setattr(handle, data_prop, picture.data)


class PictureCache:
    """The encoded pictures of every run, by (run id, what the picture is), within a budget of bytes; the least
    recently used go first; thread-safe. ``drop_run`` forgets a run's pictures (when the run is freed)."""

    def __init__(self, budget_bytes: float = PICTURE_BUDGET_MB * 1e6):
        self.budget = budget_bytes
        self._pictures: OrderedDict[tuple, EncodedPicture] = OrderedDict()
        self._lock = threading.Lock()
        self.bytes = 0
        self.made = self.hits = 0

    def get(self, run_id: int, key: tuple, make: Callable[[], EncodedPicture]) -> EncodedPicture:
        """The picture ``key`` of run ``run_id``, made by ``make()`` when it is not kept (two tabs asking at once
        may both make it: the same bytes, one is kept)."""
        full = (run_id, *key)
        with self._lock:
            picture = self._pictures.get(full)
            if picture is not None:
                self._pictures.move_to_end(full)
                self.hits += 1
                return picture
        picture = make()
        with self._lock:
            if full not in self._pictures:
                self._pictures[full] = picture
                self.bytes += picture.nbytes
                self.made += 1
            while self.bytes > self.budget and len(self._pictures) > 1:
                _, dropped = self._pictures.popitem(last=False)
                self.bytes -= dropped.nbytes
        return picture

    def drop_run(self, run_id: int) -> None:
        with self._lock:
            for full in [full for full in self._pictures if full[0] == run_id]:
                self.bytes -= self._pictures.pop(full).nbytes

    def __len__(self) -> int:
        return len(self._pictures)

    def run_bytes(self, run_id: int) -> int:
        with self._lock:
            return sum(p.nbytes for full, p in self._pictures.items() if full[0] == run_id)


#: the pictures of the server's runs
PICTURES = PictureCache()


def scenario_key(label: str, scenario: Scenario) -> tuple[str, str, str]:
    """What decides a run: its label, the file it came from and its scenario's canonical TOML."""
    source = str(Path(scenario.source).resolve()) if scenario.source else ""
    return label, source, scenario_toml(scenario)


class RunStore:
    """The runs the tabs show, one copy each, shared; thread-safe.

    ``get(label, scenario, make)`` returns the run of that label and scenario, made by ``make()`` (which
    simulates) by the first tab that asks; tabs that ask while it is being made wait for it. A run is kept
    as long as a tab holds it.
    """

    def __init__(self) -> None:
        self._runs: weakref.WeakValueDictionary[tuple, Run] = weakref.WeakValueDictionary()
        self._making: dict[tuple, threading.Event] = {}
        self._lock = threading.Lock()
        self.made = self.shared = 0

    def get(self, label: str, scenario: Scenario, make: Callable[[], "Run"]) -> "Run":
        key = scenario_key(label, scenario)
        while True:
            with self._lock:
                run = self._runs.get(key)
                if run is not None:
                    self.shared += 1
                    return run
                waiting = self._making.get(key)
                if waiting is None:
                    done = self._making[key] = threading.Event()
                    break
            waiting.wait()  # another tab makes it: take its run (or make it, if that tab failed)
        try:
            run = make()
            with self._lock:
                self._runs[key] = run
                self.made += 1
            return run
        finally:
            with self._lock:
                del self._making[key]
            done.set()

    def __len__(self) -> int:
        return len(self._runs)

    def runs(self) -> list["Run"]:
        with self._lock:
            return list(self._runs.values())



#: the server's shared runs (one server per process)
RUNS = RunStore()
