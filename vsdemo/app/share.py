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

Files go to the browser with viser's ``send_file_download`` (saved at once).
A compared run is not in the files: they hold the run the Setup folder makes.
"""

from __future__ import annotations

import datetime
import re
from typing import TYPE_CHECKING, Callable

import cv2
import numpy as np
import viser

from .. import export
from .page_script import LINK_LABEL, SHOWN_TABS_LABEL, SHOWN_TABS_SEPARATOR
from .tab_state import Event, Refused, TabsShown

if TYPE_CHECKING:
    from .session import Session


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


class ShareFolder:
    """The folder's buttons; each one sends its file to this tab's browser, made from what the session shows
    (read with its lock held). The page's link and the tabs it shows go to ``open_link`` and ``dispatch``."""

    def __init__(self, gui: viser.GuiApi, session: "Session", dispatch: Callable[[Event], object],
                 open_link: Callable[[str], None]):
        self.session = session
        self.dispatch = dispatch
        self.sent: list[str] = []  # the names of the files sent, newest last
        with gui.add_folder("Keep and share", expand_by_default=False):
            buttons = {
                "Download setup (.toml)": (self.setup_file, "The settings of this run as a scenario file: "
                                                            "vsdemo run FILE simulates exactly this run"),
                "Download data (.csv)": (self.data_file, "One row per iteration: time, error, cond(L), camera "
                                                         "pose, features, command"),
                "Download result (.json)": (self.result_file, "The JSON that vsdemo run --json writes"),
                "Save camera image (.png)": (self.image_file, "The camera image as shown, at this iteration"),
                "Save plots (.png)": (self.plots_file, "The error, velocity, cond(L) and feature plots of the "
                                                       "runs shown, whole"),
            }
            for label, (make, hint) in buttons.items():
                button = gui.add_button(label, icon=viser.Icon.DOWNLOAD, hint=hint)
                button.on_click(self._sender(make))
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
        """The link of the run shown (the session's lock held)."""
        self._written = query
        if self.link.value != query:
            self.link.value = query

    def _sender(self, make: Callable[[], tuple[str, bytes] | None]) -> Callable[[viser.GuiEvent], None]:
        def send(_: viser.GuiEvent) -> None:
            self.send(make)
        return send

    def send(self, make: Callable[[], tuple[str, bytes] | None]) -> None:
        with self.session.lock:
            made = make()
        if made is None:  # no run to keep (the settings were refused): the status already says why
            return
        name, content = made
        self.session.client.send_file_download(name, content, save_immediately=True)
        self.sent.append(name)

    # ------------------------------------------------------------------ the files (the session's lock held)

    def _run(self):
        runs = self.session.runs
        return runs[0] if runs else None

    def _stem(self) -> str:
        session = self.session
        return file_stem(session.lesson_scenario.title, session.variant)

    def setup_file(self) -> tuple[str, bytes] | None:
        run = self._run()
        if run is None:
            return None
        name = f"{self._stem()}.toml"
        session = self.session
        header = (f"vsdemo setup: {run.scenario.title}\n"
                  f"saved from the web app on {datetime.date.today().isoformat()}: lesson file "
                  f"{session.lesson_path.name} with the page's settings ({run.label})\n"
                  f"simulate it again: vsdemo run {name}")
        return name, export.scenario_toml(run.scenario, header).encode("utf-8")

    def data_file(self) -> tuple[str, bytes] | None:
        run = self._run()
        return None if run is None else (f"{self._stem()}.csv", export.result_csv(run.result).encode("utf-8"))

    def result_file(self) -> tuple[str, bytes] | None:
        run = self._run()
        return None if run is None else (f"{self._stem()}.json", export.result_json(run.result).encode("utf-8"))

    def plots_file(self) -> tuple[str, bytes] | None:
        session = self.session
        if not session.runs:
            return None
        try:
            png = export.plots_png(session.plots.curves, session.runs[0].result.dt,
                                   ", ".join(run.label for run in session.runs))
        except ValueError as error:  # no matplotlib here: say so in the status
            self.dispatch(Refused(str(error)))
            return None
        return f"{self._stem()}-plots.png", png

    def image_file(self) -> tuple[str, bytes] | None:
        session = self.session
        if not session.runs:
            return None
        picture = session.panel_picture(session.k)
        ok, png = cv2.imencode(".png", cv2.cvtColor(np.ascontiguousarray(picture), cv2.COLOR_RGB2BGR))
        if not ok:
            return None
        return f"{self._stem()}-iteration-{session.k}.png", png.tobytes()
