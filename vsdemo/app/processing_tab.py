"""The "Image processing" tab: one layer of the notes' chain on the current camera image, and its numbers.

A layer picker (``vsdemo.vision.layers.LAYERS``), the picture, and a caption
with the numbers the core returned (threshold, region count, alpha, ...). The
picture is made from the rendered image of the first run at the frame shown;
the last layer made is kept, so a paused frame is never processed twice.
During playback the session refreshes it every few frames only (the heavier
layers take 10-50 ms).
"""

from __future__ import annotations

import html
import time
from typing import Callable

import numpy as np
import viser

from ..vision import layers
from . import image_view

#: the layer the tab opens with (cheap: the image itself)
DEFAULT_LAYER = "gray"


class ProcessingTab:
    """The widgets of the tab and the last layer shown."""

    def __init__(self, gui: viser.GuiApi, on_change: Callable[[], None]):
        self.gui = gui
        self.picker = gui.add_dropdown("Layer", tuple(layers.LAYERS.values()),
                                       initial_value=layers.LAYERS[DEFAULT_LAYER],
                                       hint="A step of the image-processing chain, on the current camera image")
        self.image = gui.add_image(np.zeros((360, 480, 3), np.uint8), label=None, jpeg_quality=85)
        self.caption = gui.add_html(self._caption_html("", "no image yet"))
        self._key: tuple | None = None
        self.layer: layers.Layer | None = None
        self.layers_made = 0
        self.last_seconds = 0.0  # server time to make and send the last layer

        @self.picker.on_update
        def _(_: viser.GuiEvent) -> None:
            on_change()

    @property
    def key(self) -> str:
        return next(k for k, title in layers.LAYERS.items() if title == self.picker.value)

    @staticmethod
    def _caption_html(title: str, text: str, note: str = "") -> str:
        note_html = f'<div style="color:#666;font-size:0.9em;margin-top:4px">{html.escape(note)}</div>' if note else ""
        return ('<div id="vs-processing" style="font-size:0.95em;line-height:1.4;padding:6px 8px;margin:0 12px;'
                'border:1px solid #ddd;border-radius:6px;background:#fafafa">'
                f'<div style="font-weight:600">{html.escape(title)}</div><div>{html.escape(text)}</div>'
                f"{note_html}</div>")

    def show(self, run_id: int, frame: int, iteration: int, image: np.ndarray | None, style: str,
             why: str = "this target cannot be rendered at this pose") -> None:
        """The picked layer of ``image`` (the rendered gray image at ``frame``; None: there is none, ``why``)."""
        key = (run_id, frame, self.key)
        if key == self._key:
            return
        started = time.perf_counter()
        if image is None:  # nothing to process: no picture, not the last lesson's
            self._key, self.layer = key, None
            self.image.visible = False
            self.caption.content = self._caption_html(layers.LAYERS[self.key], why)
            return
        layer = layers.make_layer(image, self.key)
        self._key, self.layer = key, layer
        self.layers_made += 1
        self.image.image = image_view.layer_view(layer.image, layer.legend, f"iteration {iteration}: {layer.title}")
        self.image.visible = True
        print_ = "dark blob" if style == "blob" else "dark dots"
        self.caption.content = self._caption_html(
            layer.title, layer.caption,
            f"The camera image at iteration {iteration} (target printed as {print_}, as rendered by "
            "vsdemo.vision.render); numbers from vsdemo.vision.processing.")
        self.last_seconds = time.perf_counter() - started

    def forget(self) -> None:
        """New runs: the next ``show`` makes its layer even for the same frame number."""
        self._key = None
