"""The "Keep and share" folder: the run shown as files a teacher can keep, hand out or run again.

- "Download setup (.toml)": the scenario of the run shown, every setting of
  the page and a dragged start written in (``vsdemo.export.scenario_toml``):
  ``vsdemo run FILE`` simulates exactly this run;
- "Download data (.csv)": one row per iteration (``vsdemo.export.result_csv``);
- "Download result (.json)": what ``vsdemo run --json`` writes;
- "Save camera image (.png)": the camera image as the panel shows it;
- "Save plots (.png)": the plots of the runs shown, whole (``vsdemo.export.plots_png``, matplotlib);
- "Link": the query that opens this lesson with these settings
  (``?lesson=NAME&set=KEY=VALUE...``, ``vsdemo.export.link_query``): put after
  the page's address, it opens the page on this run (the page's script hands
  it over, ``page_script.py``); typed or pasted into the box, it opens too.

A button dispatches ``FileAsked``; the tab's presenter makes the file of what
it shows (``make_file`` of a ``Shown``: pure, tested without a browser) and
sends it with viser's ``send_file_download`` (saved at once). A compared run is
not in the files: they hold the run the Setup folder makes.
"""

from __future__ import annotations

import datetime
import re
from dataclasses import dataclass
from typing import Any, Callable

import cv2
import numpy as np
import viser

from .. import export
from .page_script import LINK_LABEL, SHOWN_TABS_LABEL, SHOWN_TABS_SEPARATOR
from .tab_state import FILE_KINDS, Event, FileAsked, TabsShown


def file_stem(title: str, variant: str | None = None) -> str:
    """A file name from a lesson's title (and the variant shown): lower case, words joined by hyphens.

    >>> file_stem("IBVS with four points", "L(s*)")
    'ibvs-with-four-points-l-s'
    """
    words = re.sub(r"[^a-z0-9]+", "-", f"{title} {variant or ''}".lower()).strip("-")
    return words[:80] or "vsdemo-run"


def shown_tabs(labels: str) -> frozenset[str]:
    """The image panel's tabs a page shows, from what its script writes (labels joined by ``|``).

    >>> sorted(shown_tabs("Camera view| Features|"))
    ['Camera view', 'Features']
    """
    return frozenset(label.strip() for label in labels.split(SHOWN_TABS_SEPARATOR) if label.strip())


#: the folder's buttons: label -> (the file's kind, ``tab_state.FILE_KINDS``; its tooltip)
BUTTONS: dict[str, tuple[str, str]] = {
    "Download setup (.toml)": ("setup", "The settings of this run as a scenario file: vsdemo run FILE simulates "
                                        "exactly this run"),
    "Download data (.csv)": ("data", "One row per iteration: time, error, cond(L), camera pose, features, command"),
    "Download result (.json)": ("result", "The JSON that vsdemo run --json writes"),
    "Save camera image (.png)": ("image", "The camera image as shown, at this iteration"),
    "Save plots (.png)": ("plots", "The error, velocity, cond(L) and feature plots of the runs shown, whole"),
}


class ShareFolder:
    """The folder's buttons (each dispatches ``FileAsked``: the presenter makes the file with ``make_file`` and
    sends it), the page's link (shown with ``show_link``; one typed or pasted goes to ``open_link``) and the
    image panel's tabs the page shows (written by the page's script, dispatched as ``TabsShown``)."""

    def __init__(self, gui: viser.GuiApi, dispatch: Callable[[Event], object], open_link: Callable[[str], None]):
        with gui.add_folder("Keep and share", expand_by_default=False):
            for label, (kind, hint) in BUTTONS.items():
                button = gui.add_button(label, icon=viser.Icon.DOWNLOAD, hint=hint)
                button.on_click(lambda _, kind=kind: dispatch(FileAsked(kind)))
            self.link = gui.add_text(LINK_LABEL, "", hint="Put it after the page's address (http://host:port/) "
                                                          "to open this lesson with these settings")
            #: written by the page's script (which hides its row): the image panel's tabs shown (page_script.py)
            self.shown_tabs = gui.add_text(SHOWN_TABS_LABEL, "", hint="The tabs of the image panel this page shows "
                                                                      "(the page writes it; nothing to type)")
        self._written = ""  # the link this folder wrote last (an update with another one came from the page)

        @self.shown_tabs.on_update
        def _(_: viser.GuiEvent) -> None:
            dispatch(TabsShown(shown_tabs(str(self.shown_tabs.value))))

        @self.link.on_update
        def _(_: viser.GuiEvent) -> None:
            value = str(self.link.value)
            if value.strip() and value != self._written:
                open_link(value)

    def show_link(self, query: str) -> None:
        """The link of the run shown."""
        self._written = query
        if self.link.value != query:
            self.link.value = query


# ---------------------------------------------------------------------------------------------- the files


@dataclass(frozen=True)
class Shown:
    """What a tab shows that its files are made of: the lesson's title and file, the variant, the runs (the
    first is the run the Setup folder makes), the frame shown, the plots' curves, and how the camera image
    is drawn at a frame (``picture(k)``: RGB)."""

    title: str
    lesson_file: str
    variant: str | None
    runs: tuple[Any, ...]
    k: int
    curves: Any
    picture: Callable[[int], np.ndarray]


def make_file(kind: str, shown: Shown) -> tuple[str, bytes]:
    """The file of ``kind`` (``tab_state.FILE_KINDS``) of what ``shown`` shows: its name and its bytes.
    Raises ValueError with the words for the status when it cannot be made (no matplotlib for the plots)."""
    if not shown.runs:
        raise ValueError("no run to keep: the settings were refused (the status says why)")
    run, stem = shown.runs[0], file_stem(shown.title, shown.variant)
    if kind == "setup":
        name = f"{stem}.toml"
        header = (f"vsdemo setup: {run.scenario.title}\n"
                  f"saved from the web app on {datetime.date.today().isoformat()}: lesson file "
                  f"{shown.lesson_file} with the page's settings ({run.label})\n"
                  f"simulate it again: vsdemo run {name}")
        return name, export.scenario_toml(run.scenario, header).encode("utf-8")
    if kind == "data":
        return f"{stem}.csv", export.result_csv(run.result).encode("utf-8")
    if kind == "result":
        return f"{stem}.json", export.result_json(run.result).encode("utf-8")
    if kind == "plots":
        png = export.plots_png(shown.curves, run.result.dt, ", ".join(r.label for r in shown.runs))
        return f"{stem}-plots.png", png
    if kind == "image":
        picture = shown.picture(shown.k)
        ok, png = cv2.imencode(".png", cv2.cvtColor(np.ascontiguousarray(picture), cv2.COLOR_RGB2BGR))
        if not ok:
            raise ValueError("the camera image could not be written as a PNG")
        return f"{stem}-iteration-{shown.k}.png", png.tobytes()
    raise ValueError(f"no file of kind {kind!r}: one of {', '.join(FILE_KINDS)}")
