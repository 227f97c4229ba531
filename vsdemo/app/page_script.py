"""The page's own script: keyboard shortcuts and links, which viser 1.1.1 has no API for.

viser sends no key presses to the server and never tells it the page's
address. An HTML element of the page (``gui.add_html``) is rendered with its
markup as given, so an image that fails to load runs its ``onerror`` handler
once: that installs the script below in the tab (only once per page). It

- reads the page's query (``?lesson=NAME&set=KEY=VALUE...``, ``vsdemo.export.
  link_query``) and hands it to the server through the "Link" box of the Keep
  and share folder, as if it had been typed there (the session opens that
  lesson with those settings, ``Session.apply_link``), again every second
  until the server's own link names that lesson (the page may rewrite the box
  while it is being built); ``?projector=1`` ticks "Projector mode";
- answers keys when no input has the focus: Space plays or pauses (the status
  says which: ``data-playing``), the right arrow steps, the left arrow goes one
  iteration back (through the Iteration box), R resets, F ticks or unticks
  "Show every setting" (projector mode's folded panels), ? shows or hides the
  list of keys. The script presses the page's own buttons and boxes: it adds
  no behaviour of its own;
- tells the server which tabs of the image panel are shown (viser reports no
  tab change): it writes their labels, joined by ``|``, into the "Tabs shown"
  box of the Keep and share folder, whose row it hides, at the start and after
  every click. The server then draws no hidden tab per frame (a hidden
  Features tab, Image processing tab or camera picture costs nothing) and
  draws a tab when it is shown (``Session.set_shown_tabs``).
"""

from __future__ import annotations

import html

#: the label of the Keep and share folder's box that holds the link of the settings shown
LINK_LABEL = "Link"
#: the label of the Display folder's checkbox that ``?projector=1`` ticks
PROJECTOR_LABEL = "Projector mode"
#: the label of the checkbox that unfolds projector mode's panels (key F)
UNFOLD_LABEL = "Show every setting"
#: the label of the box (in Keep and share, its row hidden by the script) where the page writes the tabs shown
SHOWN_TABS_LABEL = "Tabs shown"
#: how the script joins the labels of the tabs shown
SHOWN_TABS_SEPARATOR = "|"

SCRIPT = r"""
(() => {
  if (window.__vsdemoPage) return;
  window.__vsdemoPage = true;
  const LINK = "%(link)s";
  const PROJECTOR = "%(projector)s";
  const UNFOLD = "%(unfold)s";
  const SHOWN = "%(shown)s";
  const button = (text) => [...document.querySelectorAll("button")].find((b) => b.textContent.trim() === text);
  const textBox = (row) => [...row.querySelectorAll("input")].find((i) => i.type === "text");
  const inputOf = (label) => {
    const tag = [...document.querySelectorAll("label")].find((l) => l.textContent.trim() === label);
    let row = tag ? tag.parentElement : null;
    while (row && !textBox(row)) row = row.parentElement;
    return row ? textBox(row) : null;
  };
  const checkboxOf = (label) => {
    const tag = [...document.querySelectorAll("label")].find((l) => l.textContent.trim() === label);
    let row = tag ? tag.parentElement : null;
    while (row && !row.querySelector("input[type=checkbox]")) row = row.parentElement;
    return row ? row.querySelector("input[type=checkbox]") : null;
  };
  const type = (input, value) => {
    Object.getOwnPropertyDescriptor(HTMLInputElement.prototype, "value").set.call(input, value);
    input.dispatchEvent(new Event("input", { bubbles: true }));
  };
  const typeNumber = (input, value) => {
    input.focus();
    input.select();
    document.execCommand("insertText", false, value);
    input.blur();
  };
  const reportTabs = () => {
    const box = inputOf(SHOWN);
    if (!box) return false;
    let row = box.parentElement;
    while (row && !row.textContent.includes(SHOWN)) row = row.parentElement;
    if (row && row.style.display !== "none") row.style.display = "none";
    const shown = [...document.querySelectorAll('[role="tab"][aria-selected="true"]')]
      .map((tab) => tab.textContent.trim()).join("%(separator)s");
    if (shown && box.value !== shown) type(box, shown);
    return true;
  };
  const tabsStarted = performance.now();
  const firstReport = () => {
    if (!reportTabs() && performance.now() - tabsStarted < 30000) setTimeout(firstReport, 300);
  };
  firstReport();
  setInterval(reportTabs, 2000);
  document.addEventListener("click", () => setTimeout(reportTabs, 50), true);
  const wanted = new URLSearchParams(location.search).get("lesson");
  if (wanted) {
    const started = performance.now();
    const handOver = () => {
      const box = inputOf(LINK);
      if (box && new URLSearchParams(box.value).get("lesson") === wanted) return;
      if (box) type(box, location.search);
      if (performance.now() - started < 30000) setTimeout(handOver, 1000);
    };
    handOver();
  }
  if (new URLSearchParams(location.search).get("projector") === "1") {
    const started = performance.now();
    const tick = () => {
      const box = checkboxOf(PROJECTOR);
      if (box && box.checked) return;
      if (box) box.click();
      if (performance.now() - started < 30000) setTimeout(tick, 1000);
    };
    tick();
  }
  const help = document.createElement("div");
  help.id = "vs-keys";
  help.style.cssText = "position:fixed;left:50%%;top:30%%;transform:translate(-50%%,-50%%);z-index:10000;" +
    "background:rgba(20,20,20,0.92);color:#fff;padding:18px 26px;border-radius:10px;font:16px system-ui;" +
    "line-height:1.7;display:none";
  help.innerHTML = "<b>Keys</b><br>Space: play / pause<br>&rarr;: next iteration<br>&larr;: previous " +
    "iteration<br>R: back to the start<br>F: every setting (projector mode)<br>?: this list";
  document.body.appendChild(help);
  document.addEventListener("keydown", (event) => {
    const target = event.target;
    if (target && (target.tagName === "INPUT" || target.tagName === "TEXTAREA" || target.isContentEditable)) return;
    if (event.ctrlKey || event.metaKey || event.altKey) return;
    const status = document.querySelector("#vs-status");
    if (event.key === " ") {
      button(status && status.dataset.playing === "1" ? "Pause" : "Play")?.click();
    } else if (event.key === "ArrowRight") {
      button("Step")?.click();
    } else if (event.key === "ArrowLeft") {
      const box = inputOf("Iteration");
      if (box && Number(box.value) > 0) typeNumber(box, String(Number(box.value) - 1));
    } else if (event.key === "r" || event.key === "R") {
      button("Reset")?.click();
    } else if (event.key === "f" || event.key === "F") {
      checkboxOf(UNFOLD)?.click();
    } else if (event.key === "?") {
      help.style.display = help.style.display === "none" ? "block" : "none";
    } else {
      return;
    }
    event.preventDefault();
  });
})();
"""


def page_script_html() -> str:
    """The element that installs the script: an image without a source, whose error handler runs it (the script
    goes on one line: it holds no ``//`` comment)."""
    if "//" in SCRIPT:
        raise ValueError("the page script must hold no // comment: joined on one line, it would end there")
    script = " ".join(line.strip() for line in (SCRIPT % {"link": LINK_LABEL, "projector": PROJECTOR_LABEL, "unfold": UNFOLD_LABEL,
                                                            "shown": SHOWN_TABS_LABEL,
                                                            "separator": SHOWN_TABS_SEPARATOR})
                      .splitlines() if line.strip())
    return f'<img alt="" src="data:," style="display:none" onerror="{html.escape(script, quote=True)}">'
