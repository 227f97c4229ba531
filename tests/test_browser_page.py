"""The page's own script in Chromium (``vsdemo/app/page_script.py``): a link opens its lesson with its settings,
the keys play, pause, step, go back and reset, ? lists them; projector mode's text is large enough for a room
(ticked, or asked for by ?projector=1);
the first visit shows the "Start here" card. Screenshots go to the test's tmp_path."""

from __future__ import annotations

import sys
import time
from pathlib import Path
from urllib.parse import quote

sys.path.insert(0, str(Path(__file__).resolve().parent))

from test_browser import (INPUT_JS, INPUT_VALUE_JS, PROJECTOR_VIEW_JS, ROTATION_TITLE, STATUS_JS,  # noqa: E402
                          _require_chromium, chromium_page, close_cards, free_port, input_value, pick,
                          set_checkbox, vsdemo_server)

LABEL_FONT_JS = """(label) => {
    const l = [...document.querySelectorAll('label')].find(e => e.textContent.trim() === label);
    return l ? parseFloat(getComputedStyle(l).fontSize) : 0;
}"""


def wait_for_value(page, label: str, condition: str, timeout: float = 15_000) -> str:
    """Wait until the value of the input labelled ``label`` satisfies ``condition`` (a JS expression of v)."""
    page.wait_for_function(f"(label) => {{ const v = ({INPUT_VALUE_JS})(label); return v !== null && ({condition}); }}",
                           arg=label, timeout=timeout)
    return input_value(page, label)


def settled_value(page, label: str, still: float = 1.0, timeout: float = 30.0) -> str:
    """The value of the input labelled ``label`` once it has not changed for ``still`` s (what arrives after a
    pause was drawn before it)."""
    value, since, deadline = input_value(page, label), time.monotonic(), time.monotonic() + timeout
    while time.monotonic() - since < still and time.monotonic() < deadline:
        time.sleep(0.1)
        now = input_value(page, label)
        if now != value:
            value, since = now, time.monotonic()
    return value


def test_links_keys_projector_mode_and_the_first_visit_card(tmp_path: Path):
    _require_chromium()
    port = free_port()
    with chromium_page(tmp_path / "profile") as page, vsdemo_server(port):
        page.set_viewport_size({"width": 1280, "height": 720})
        # a first visit: the default lesson and its card
        page.goto(f"http://127.0.0.1:{port}/?fixedDpr=1")
        page.get_by_text("Start here").first.wait_for(timeout=30_000)
        page.wait_for_function(f"() => ({STATUS_JS[6:]}).includes('iteration 0 of 419')", timeout=30_000)
        page.screenshot(path=str(tmp_path / "1-first-visit.png"))
        close_cards(page)

        # the keys, on the default lesson's 419 iterations: long enough that the pause comes before the end on
        # any machine (the focus on the page, not in an input; a click in the 3D view could pick a basin cell)
        page.evaluate("() => document.activeElement && document.activeElement.blur()")
        page.keyboard.press("?")
        page.wait_for_function("() => getComputedStyle(document.querySelector('#vs-keys')).display === 'block'")
        page.screenshot(path=str(tmp_path / "2-keys.png"))
        page.keyboard.press("?")
        page.keyboard.press("ArrowRight")
        wait_for_value(page, "Iteration", "v === '1'")
        page.keyboard.press("ArrowRight")
        wait_for_value(page, "Iteration", "v === '2'")
        page.keyboard.press("ArrowLeft")
        wait_for_value(page, "Iteration", "v === '1'")
        page.keyboard.press(" ")  # play
        wait_for_value(page, "Iteration", "Number(v) >= 5")
        page.keyboard.press(" ")  # pause
        page.wait_for_function("() => document.querySelector('#vs-status')?.dataset.playing === '0'")
        # the frames drawn before the pause may still be on their way: the box settles on the paused frame
        paused = settled_value(page, "Iteration")
        assert 5 <= int(paused) < 419, paused  # paused on the way, not stopped at the end
        time.sleep(0.6)
        assert input_value(page, "Iteration") == paused
        page.keyboard.press("r")
        wait_for_value(page, "Iteration", "v === '0'")

        # a link: its lesson, its gain
        query = "?lesson=rotation-180&set=" + quote("control.gain=0.8")
        page.goto(f"http://127.0.0.1:{port}/{query}&fixedDpr=1")
        page.wait_for_function(f"(t) => ({INPUT_VALUE_JS})('Lesson') === t", arg=ROTATION_TITLE, timeout=30_000)
        assert wait_for_value(page, "Gain λ (1/s)", "Number(v) === 0.8") == "0.8"
        assert "control.gain%3D0.8" in input_value(page, "Link")
        close_cards(page)

        page.keyboard.press("ArrowRight")
        wait_for_value(page, "Iteration", "v === '1'")
        page.keyboard.press("r")
        wait_for_value(page, "Iteration", "v === '0'")
        assert "iteration 0 of 25" in page.evaluate(STATUS_JS)  # the link's run (gain 0.8), from its own start

        # a number typed into the Iteration box right after a lesson switch is taken, each time (the issue saw
        # the first one ignored: that was Playwright's fill(), which the number box's formatter ignores after
        # its first use; typing keys, as a person does, is what this checks)
        for title, last in (("IBVS with four points", 419), (ROTATION_TITLE, 38)):
            pick(page, "Lesson", title)
            page.wait_for_function(f"(w) => ({STATUS_JS[6:]}).includes(w)", arg=f"iteration 0 of {last}",
                                   timeout=20_000)
            box = page.evaluate_handle(INPUT_JS, "Iteration").as_element()
            box.click()
            box.press("Control+a")
            box.type("12")
            box.press("Enter")
            page.wait_for_function(f"(w) => ({STATUS_JS[6:]}).includes(w)", arg=f"iteration 12 of {last}",
                                   timeout=10_000)
        page.evaluate("() => document.activeElement && document.activeElement.blur()")

        # projector mode at 1280 x 720 (issue 23): the 3D view is what the eye meets on at least 40 % of the
        # viewport, the camera image is inside it, the median text is at least 18 px; the panels fold to what a
        # lecture needs, and F unfolds them
        normal = page.evaluate(LABEL_FONT_JS, "Speed")
        page.get_by_text("Display", exact=True).first.click()
        set_checkbox(page, "Projector mode", True)
        page.wait_for_function(f"() => ({LABEL_FONT_JS})('Speed') >= {1.4 * normal}", timeout=10_000)
        page.wait_for_function(f"() => !({VISIBLE_LABEL_JS})('More plots')", timeout=10_000)
        page.wait_for_timeout(1500)
        close_cards(page)  # the software-WebGL notice
        page.wait_for_timeout(500)
        view = page.evaluate(PROJECTOR_VIEW_JS)
        page.screenshot(path=str(tmp_path / "3-projector-1280x720.png"))
        assert view["canvas_share"] >= 0.40, view
        left, top, right, bottom = view["image"]
        assert left >= 0 and top >= 0 and right <= 1280 and bottom <= 720, view
        assert view["median_text_px"] >= 18, view
        assert not page.evaluate(VISIBLE_LABEL_JS, "Figures of the run")
        assert page.evaluate(VISIBLE_LABEL_JS, "Show every setting")
        page.evaluate("() => document.activeElement && document.activeElement.blur()")
        page.keyboard.press("f")
        page.wait_for_function(f"() => ({VISIBLE_LABEL_JS})('More plots')", timeout=10_000)
        assert page.evaluate(VISIBLE_LABEL_JS, "Figures of the run")
        page.screenshot(path=str(tmp_path / "4-projector-unfolded.png"))
        page.keyboard.press("f")
        page.wait_for_function(f"() => !({VISIBLE_LABEL_JS})('More plots')", timeout=10_000)

        # a link to projector mode: ?projector=1 ticks it on a new page, which opens without the Start here card
        page.goto(f"http://127.0.0.1:{port}/?projector=1&fixedDpr=1")
        page.wait_for_function(f"() => ({LABEL_FONT_JS})('Speed') >= {1.4 * normal}", timeout=30_000)
        page.wait_for_timeout(1500)
        assert not page.get_by_text("Start here").first.is_visible()


#: is there a label (a folder's title, a widget's label) reading ``label`` that the page shows?
VISIBLE_LABEL_JS = """(label) => {
  const walker = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
  while (walker.nextNode()) {
    const node = walker.currentNode;
    if (node.textContent.trim() === label && node.parentElement.offsetParent !== null) return true;
  }
  return false;
}"""



SHOWN_TABS_ROW_HIDDEN_JS = """(label) => {
    const l = [...document.querySelectorAll('label')].find(e => e.textContent.trim() === label);
    return l !== undefined && l.offsetParent === null;
}"""
PROCESSING_JS = "() => document.querySelector('#vs-processing')?.innerText ?? null"


def test_the_page_tells_the_server_which_tab_it_shows_and_a_hidden_tab_is_drawn_when_shown(tmp_path: Path):
    """The Image processing tab is not drawn while the camera view is shown (its caption stays on the frame it
    last showed, during a playback of many frames), and is drawn at the frame shown when it is picked."""
    _require_chromium()
    port = free_port()
    with chromium_page(tmp_path / "profile") as page, vsdemo_server(port):
        page.set_viewport_size({"width": 1280, "height": 720})
        page.goto(f"http://127.0.0.1:{port}/?fixedDpr=1")
        page.wait_for_function(f"() => ({STATUS_JS[6:]}).includes('iteration 0 of 419')", timeout=30_000)
        close_cards(page)
        assert wait_for_value(page, "Tabs shown", "v === 'Camera view'") == "Camera view"
        assert page.evaluate(SHOWN_TABS_ROW_HIDDEN_JS, "Tabs shown")  # the script's box is not for students
        page.get_by_role("tab", name="Image processing").click()
        wait_for_value(page, "Tabs shown", "v === 'Image processing'")
        page.wait_for_function(f"() => ({PROCESSING_JS[6:]} ?? '').includes('at iteration 0 (')", timeout=10_000)
        page.get_by_role("tab", name="Camera view").click()
        wait_for_value(page, "Tabs shown", "v === 'Camera view'")
        page.evaluate("() => document.activeElement && document.activeElement.blur()")
        page.keyboard.press(" ")  # play, the processing tab hidden
        wait_for_value(page, "Iteration", "Number(v) >= 60")
        page.keyboard.press(" ")
        page.wait_for_function("() => document.querySelector('#vs-status')?.dataset.playing === '0'")
        paused = settled_value(page, "Iteration")
        assert 60 <= int(paused) < 419, paused
        caption = page.evaluate(PROCESSING_JS)
        assert caption is None or "at iteration 0 (" in caption, caption  # not drawn while hidden
        page.get_by_role("tab", name="Image processing").click()
        page.wait_for_function(f"(w) => ({PROCESSING_JS[6:]} ?? '').includes(w)", arg=f"at iteration {paused} (",
                               timeout=10_000)
        page.screenshot(path=str(tmp_path / "processing-shown.png"))
