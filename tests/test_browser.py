"""The web app in a real browser: Debian chromium, headless, driven by Python playwright.

``vsdemo serve`` runs as a subprocess on a free port; the test opens the page,
waits for the GUI and the first rendered frame, checks that the 3D canvas is
not blank, presses Play, watches the timeline and the status advance, picks
the rotation-180 lesson and reads the retreat in its status, and requires that
every request stayed on this machine. A second test opens the SCARA lesson: its
robot is drawn from the URDF, moves with the run and carries the camera, and
Compare shows two schemes with two robots. A third opens the helix lesson: its
planned camera path and planned camera in 3D beside the run's, the planned image
tracks and the depth plot, none of them left in the next lesson. Screenshots go
to the test's tmp_path.

Run on demand as a benchmark (same browser, JSON on stdout)::

    python tests/test_browser.py        # page open -> first frame, gain change -> new path, playback rates,
                                        # the gain change again while a Basin sweep runs in the same tab
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync"]
LOCAL_PREFIXES = ("http://127.0.0.1", "ws://127.0.0.1", "blob:", "data:")
VIEWPORT = {"width": 1400, "height": 850}
ROTATION_TITLE = "A 180-degree rotation about the optical axis"
STEREO_TITLE = "Stereo servoing with one point: the seven laws"
HOMOGRAPHY_TITLE = "Two views of a plane: the homography and its decompositions"
#: target kinds that are not a set of points, in the order the test prefers them
SHAPE_KINDS = ("cylinder", "circle", "sphere", "lines", "polygon")


def shape_lesson() -> tuple[str, str] | None:
    """(title, target kind) of a lesson whose target is a shape (cylinder, circle, ...), or None."""
    sys.path.insert(0, str(ROOT))
    from vsdemo.lessons import catalogue
    from vsdemo.scenario import load_scenario

    found = {}
    for entry in catalogue():
        kind = load_scenario(entry.path).target.kind
        found.setdefault(kind, entry.title)
    return next(((found[k], k) for k in SHAPE_KINDS if k in found), None)

# the value of the <input> in the same GUI row as the <label> with this text (viser renders label | input)
INPUT_VALUE_JS = """(label) => {
    const l = [...document.querySelectorAll('label')].find(e => e.textContent.trim() === label);
    if (!l) return null;
    const visible = (row) => [...row.querySelectorAll('input')].find(i => i.type === 'text');
    let row = l.parentElement;
    while (row && !visible(row)) row = row.parentElement;
    return row ? visible(row).value : null;
}"""
FRAME_JS = "() => window.__viserTestpoints?.rendererInfo?.render?.frame ?? 0"
STATUS_JS = "() => document.querySelector('#vs-status')?.innerText ?? ''"


def _require_chromium() -> None:
    if CHROMIUM.exists():
        return
    message = f"{CHROMIUM} is missing (apt-get install -y chromium)"
    if os.environ.get("CI") == "true":
        pytest.fail(message + ": the browser test must run in CI")
    pytest.skip(message)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextmanager
def vsdemo_server(port: int) -> Iterator[subprocess.Popen]:
    """``python -m vsdemo serve --port PORT`` until the block ends (then SIGINT, as Ctrl-C would)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    server = subprocess.Popen([sys.executable, "-m", "vsdemo", "serve", "--port", str(port)], cwd=ROOT, env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.monotonic() + 60
        line = ""
        while "serving" not in line:
            if time.monotonic() > deadline or server.poll() is not None:
                raise RuntimeError(f"vsdemo serve did not start: {line!r}")
            line = server.stdout.readline()
        yield server
    finally:
        server.send_signal(2)
        try:
            server.communicate(timeout=15)
        except subprocess.TimeoutExpired:
            server.kill()
            server.communicate()


@contextmanager
def chromium_page(user_data_dir: Path):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        context = playwright.chromium.launch_persistent_context(
            str(user_data_dir), executable_path=str(CHROMIUM), headless=True, args=CHROMIUM_FLAGS,
            viewport=VIEWPORT)
        try:
            page = context.pages[0] if context.pages else context.new_page()
            page.urls = []  # every request and websocket the page opens
            context.on("request", lambda request: page.urls.append(request.url))
            page.on("websocket", lambda socket_: page.urls.append(socket_.url))
            yield page
        finally:
            context.close()


def open_app(page, port: int, frames: int = 1) -> tuple[float, float]:
    """Open the page, wait for the GUI and ``frames`` rendered frames, close the software-WebGL notice.

    Returns (seconds from opening to that rendered frame, time.monotonic() of that frame).
    """
    started = time.monotonic()
    page.goto(f"http://127.0.0.1:{port}/?fixedDpr=1")
    page.wait_for_function(f"() => ({FRAME_JS[6:]}) >= {frames}", timeout=30_000, polling=10)
    first_frame = time.monotonic()
    page.get_by_text("Playback").first.wait_for(timeout=30_000)
    page.wait_for_function(f"() => ({STATUS_JS[6:]}).includes('iteration')", timeout=30_000, polling=10)
    close_cards(page)
    return first_frame - started, first_frame


def close_cards(page) -> None:
    """Close the notification cards the page shows (the software-WebGL notice, the Start here card); a card may
    go meanwhile (the Start here card goes with its lesson), and then there is nothing to close."""
    from playwright.sync_api import TimeoutError as PlaywrightTimeout

    for close in page.locator(".mantine-Notification-closeButton").all():
        try:
            if close.is_visible():
                close.click(timeout=5_000)
        except PlaywrightTimeout:
            pass


def input_value(page, label: str) -> str | None:
    return page.evaluate(INPUT_VALUE_JS, label)


def canvas_variety(page, path: Path) -> float:
    """Fraction of the 3D canvas's pixels that differ from its most common colour (the background)."""
    import cv2

    page.locator("canvas").first.screenshot(path=str(path))
    image = cv2.imread(str(path))
    colours, counts = np.unique(image.reshape(-1, 3), axis=0, return_counts=True)
    background = colours[np.argmax(counts)]
    return float(np.mean(np.any(np.abs(image.astype(int) - background) > 12, axis=2)))


def pick(page, label: str, option: str) -> None:
    """Choose ``option`` in the dropdown of the GUI row labelled ``label``."""
    current = input_value(page, label)
    page.locator(f"input[value='{current}']:not([type=hidden])").first.click()
    page.get_by_role("option", name=option, exact=True).click()


def pick_lesson(page, title: str) -> None:
    pick(page, "Lesson", title)


# the text <input> in the same GUI row as the <label> with this text, as an element handle
INPUT_JS = INPUT_VALUE_JS.replace("return row ? visible(row).value : null;", "return row ? visible(row) : null;")


def type_into(page, label: str, value: str) -> None:
    """Type a value into the number box of the GUI row labelled ``label`` and press Enter."""
    box = page.evaluate_handle(INPUT_JS, label).as_element()
    assert box is not None, f"no input labelled {label!r}"
    box.fill(value)
    box.press("Enter")


# what the right-hand panel's picture of the open tab is: the source of its visible <img>, or its SVG (the
# camera view's schematic picture goes as overlay primitives when they are smaller: session.PANEL_SVG_ID)
PANEL_IMAGE_JS = """() => {
    const images = [...document.querySelectorAll('img')].filter(i => i.offsetParent !== null && i.width > 200);
    if (images.length) return images[images.length - 1].src;
    const svgs = [...document.querySelectorAll('#vs-panel-svg')].filter(d => d.getBoundingClientRect().width > 200);
    return svgs.length ? svgs[svgs.length - 1].innerHTML : '';
}"""
PROCESSING_JS = "() => document.querySelector('#vs-processing')?.innerText ?? ''"


def check_image_processing_tab(page, shots: Path) -> None:
    """Open the Image processing tab, pick two layers: each changes the picture and says its numbers."""
    page.get_by_role("tab", name="Image processing").click()
    page.wait_for_function(f"() => ({PROCESSING_JS[6:]}).includes('gray-level image')", timeout=10_000)
    before = page.evaluate(PANEL_IMAGE_JS)
    assert before, "no image in the Image processing tab"
    for layer, words in (("histogram and thresholds", "valley between them gives the threshold"),
                         ("labelled regions", "4 regions")):
        pick(page, "Layer", layer)
        page.wait_for_function(f"(words) => ({PROCESSING_JS[6:]}).includes(words)", arg=words, timeout=10_000)
        page.wait_for_function(f"(before) => ({PANEL_IMAGE_JS})() !== before", arg=before, timeout=10_000)
        before = page.evaluate(PANEL_IMAGE_JS)
        status = page.evaluate(STATUS_JS)
        assert "✖" not in status and "cannot" not in status, status
        page.screenshot(path=str(shots / f"2b-processing-{layer.split()[0]}.png"))
    page.get_by_role("tab", name="Camera view").click()


def test_the_app_in_chromium(tmp_path):
    _require_chromium()
    port = free_port()
    with vsdemo_server(port), chromium_page(tmp_path / "profile") as page:
        open_app(page, port)
        page.wait_for_timeout(500)  # let the scene and the camera image arrive
        page.screenshot(path=str(tmp_path / "1-opened.png"))

        variety = canvas_variety(page, tmp_path / "canvas.png")
        assert variety > 0.02, f"the 3D canvas looks blank ({variety:.1%} of pixels differ from the background)"
        assert input_value(page, "Lesson") == "IBVS with four points"
        assert input_value(page, "Iteration") == "0"
        status_before = page.evaluate(STATUS_JS)
        assert "start: ||e||" in status_before and "iteration 0 of 419" in status_before

        schematic = page.evaluate(PANEL_IMAGE_JS)
        pick(page, "Camera image", "rendered (vsdemo.vision.render)")  # the camera's own gray-level image
        page.wait_for_function(f"(before) => ({PANEL_IMAGE_JS})() !== before", arg=schematic, timeout=10_000)
        page.get_by_role("button", name="Play", exact=True).click()
        page.wait_for_function(f"() => Number(({INPUT_VALUE_JS})('Iteration')) >= 40", timeout=20_000)
        status_playing = page.evaluate(STATUS_JS)
        assert status_playing != status_before and "iteration 0 of" not in status_playing
        page.get_by_role("button", name="Pause", exact=True).click()
        page.screenshot(path=str(tmp_path / "2-playing.png"))
        check_image_processing_tab(page, tmp_path)

        pick_lesson(page, ROTATION_TITLE)
        page.wait_for_function(f"() => ({STATUS_JS[6:]}).includes('retreating along the optical axis')",
                               timeout=20_000)
        assert input_value(page, "Lesson") == ROTATION_TITLE
        page.get_by_role("button", name="Play", exact=True).click()
        page.wait_for_function(f"() => ({STATUS_JS[6:]}).includes('diverged after 38 iterations')", timeout=20_000)
        status = page.evaluate(STATUS_JS)
        assert "retreating along the optical axis" in status
        assert input_value(page, "Iteration") == "38"
        page.wait_for_timeout(300)
        page.screenshot(path=str(tmp_path / "3-rotation-180.png"))

        shape = shape_lesson()
        if shape is not None:  # a lesson whose target is a shape: the page draws it and runs it without error
            title, kind = shape
            pick_lesson(page, title)
            page.wait_for_function(f"(t) => ({INPUT_VALUE_JS})('Lesson') === t && "
                                   f"({STATUS_JS[6:]}).includes('iteration 0 of')", arg=title, timeout=20_000)
            page.get_by_role("button", name="Play", exact=True).click()
            page.wait_for_function(f"() => Number(({INPUT_VALUE_JS})('Iteration')) >= 20", timeout=20_000)
            page.get_by_role("button", name="Pause", exact=True).click()
            status = page.evaluate(STATUS_JS)
            assert "✖" not in status and "cannot" not in status, status
            page.wait_for_timeout(300)
            variety = canvas_variety(page, tmp_path / f"canvas-{kind}.png")
            assert variety > 0.02, f"the 3D canvas looks blank with the {kind} target ({variety:.1%})"
            page.screenshot(path=str(tmp_path / f"4-{kind}.png"))

        # the stereo lesson: both images side by side, the seven laws, the rig turning about its axis
        pick_lesson(page, STEREO_TITLE)
        page.wait_for_function(f"() => ({STATUS_JS[6:]}).includes('iteration 0 of 600')", timeout=20_000)
        assert input_value(page, "Law") == "2. Simplified stereo 2D point"
        before = page.evaluate(PANEL_IMAGE_JS)
        type_into(page, "Iteration", "450")
        page.wait_for_function(f"() => ({STATUS_JS[6:]}).includes('keeps turning about its optical axis')",
                               timeout=20_000)
        page.wait_for_function(f"(before) => ({PANEL_IMAGE_JS})() !== before", arg=before, timeout=10_000)
        page.wait_for_timeout(300)
        variety = canvas_variety(page, tmp_path / "canvas-stereo.png")
        assert variety > 0.02, f"the 3D canvas looks blank with the stereo rig ({variety:.1%})"
        page.screenshot(path=str(tmp_path / "5-stereo.png"))

        # a two-view lesson: the homography's candidate motions, listed under the camera image
        pick_lesson(page, HOMOGRAPHY_TITLE)
        page.get_by_text("2 pass the visibility test").first.wait_for(timeout=20_000)
        page.get_by_text("candidate 3: visible impostor").first.wait_for(timeout=5_000)
        page.wait_for_timeout(300)
        page.screenshot(path=str(tmp_path / "6-homography.png"))

        outside = [url for url in page.urls if not url.startswith(LOCAL_PREFIXES)]
        assert not outside, f"the page reached outside this machine: {outside}"
        assert any(url.startswith("ws://127.0.0.1") for url in page.urls)


# ---------------------------------------------------------------------------------------------- robots

SCARA_TITLE = "SCARA: four schemes compared (A-D)"
# the scene nodes whose name starts with a prefix, as the page holds them (a removed node's name stays in
# nodeRefFromName with an empty reference: only names with an object count)
NODES_JS = """(prefix) => Object.entries(window.__viserMutable.nodeRefFromName)
    .filter(([name, node]) => node && name.startsWith(prefix)).map(([name]) => name)"""
# a scene node's pose in the page's world (its three.js matrixWorld, column-major), or null
WORLD_MATRIX_JS = """(name) => {
    const node = window.__viserMutable.nodeRefFromName[name];
    if (!node) return null;
    node.updateWorldMatrix(true, false);
    return Array.from(node.matrixWorld.elements);
}"""
# distinct iterations shown per second and rendered frames per second over ``ms`` of playback
PLAYBACK_RATE_JS = f"""async (ms) => {{
    const value = () => ({INPUT_VALUE_JS})('Iteration');
    const f0 = ({FRAME_JS})(), t0 = performance.now();
    const seen = new Set();
    while (performance.now() - t0 < ms) {{
        seen.add(value());
        await new Promise(r => requestAnimationFrame(r));
    }}
    const seconds = (performance.now() - t0) / 1000;
    return {{fps: (({FRAME_JS})() - f0) / seconds, updates: seen.size / seconds}};
}}"""


def world_matrix(page, name: str) -> np.ndarray:
    elements = page.evaluate(WORLD_MATRIX_JS, name)
    assert elements is not None, f"no scene node {name} in the page"
    return np.array(elements).reshape(4, 4).T


def set_checkbox(page, label: str, checked: bool) -> None:
    """Tick or untick the checkbox of the GUI row labelled ``label``."""
    box = page.evaluate_handle("""(label) => {
        const l = [...document.querySelectorAll('label')].find(e => e.textContent.trim() === label);
        let row = l ? l.parentElement : null;
        while (row && !row.querySelector('input[type=checkbox]')) row = row.parentElement;
        return row ? row.querySelector('input[type=checkbox]') : null;
    }""", label).as_element()
    assert box is not None, f"no checkbox labelled {label!r}"
    if box.is_checked() != checked:
        box.click()


def test_a_robot_lesson_in_chromium(tmp_path):
    """The SCARA lesson: the robot drawn from its URDF and moving with the run, its flange on the camera, the
    compare of two schemes with a second robot, and no robot left after the next lesson opens."""
    _require_chromium()
    port = free_port()
    figures = {}
    with vsdemo_server(port), chromium_page(tmp_path / "profile") as page:
        open_app(page, port)
        pick_lesson(page, SCARA_TITLE)
        page.wait_for_function(f"(t) => ({INPUT_VALUE_JS})('Lesson') === t && "
                               f"({STATUS_JS[6:]}).includes('iteration 0 of 262')", arg=SCARA_TITLE, timeout=20_000)
        page.wait_for_function(f"() => ({NODES_JS})('/robot/0/visual/').length >= 5", timeout=20_000)
        links = page.evaluate(NODES_JS, "/robot/0/visual/")
        flange = next(name for name in links if name.endswith("/flange"))
        page.wait_for_timeout(500)
        start = world_matrix(page, flange)
        np.testing.assert_allclose(start[:3, 3], world_matrix(page, "/camera/0")[:3, 3], atol=1e-4)

        page.get_by_role("button", name="Play", exact=True).click()
        page.wait_for_timeout(300)
        figures["scara_playback"] = page.evaluate(PLAYBACK_RATE_JS, 3000)
        page.wait_for_function(f"() => Number(({INPUT_VALUE_JS})('Iteration')) >= 150", timeout=30_000)
        page.get_by_role("button", name="Pause", exact=True).click()
        page.wait_for_timeout(600)
        status = page.evaluate(STATUS_JS)
        assert "✖" not in status and "cannot" not in status, status
        variety = canvas_variety(page, tmp_path / "canvas-scara.png")
        assert variety > 0.02, f"the 3D canvas looks blank with the SCARA ({variety:.1%})"
        page.screenshot(path=str(tmp_path / "7-scara.png"))
        # the robot moved with the run, and its flange still carries the camera (the page's own poses)
        moved = world_matrix(page, flange)
        assert np.linalg.norm(moved[:3, 3] - start[:3, 3]) > 0.01
        np.testing.assert_allclose(moved[:3, 3], world_matrix(page, "/camera/0")[:3, 3], atol=1e-3)

        # A against C: the two schemes side by side, a second robot see-through
        pick(page, "Variant", "A: PBVS, PD + gravity compensation")
        page.wait_for_function(f"() => ({STATUS_JS[6:]}).includes('iteration 0 of 316')", timeout=30_000)
        set_checkbox(page, "Compare", True)
        pick(page, "Second run", "C: IBVS, PD + gravity compensation")
        page.wait_for_function(f"() => ({STATUS_JS[6:]}).includes('C: IBVS') && "
                               f"({STATUS_JS[6:]}).includes('of 371')", timeout=30_000)
        page.wait_for_function(f"() => ({NODES_JS})('/robot/1/visual/').length >= 5", timeout=20_000)
        type_into(page, "Iteration", "50")  # early: the two arms still apart
        page.wait_for_function(f"() => ({STATUS_JS[6:]}).includes('iteration 50 of 371')", timeout=20_000)
        page.wait_for_timeout(600)
        page.screenshot(path=str(tmp_path / "8-scara-A-vs-C.png"))
        page.get_by_text("Joint angles (deg)").first.scroll_into_view_if_needed()
        assert page.get_by_text("Prismatic joints (m)").count() >= 1  # the quill on a plot of its own
        page.wait_for_timeout(300)
        page.screenshot(path=str(tmp_path / "9-scara-plots.png"))
        assert page.get_by_text("Joint torques u (N m, N)").count() >= 1

        set_checkbox(page, "Compare", False)
        pick_lesson(page, "IBVS with four points")
        page.wait_for_function(f"() => ({STATUS_JS[6:]}).includes('iteration 0 of 419')", timeout=20_000)
        page.wait_for_timeout(500)
        assert page.evaluate(NODES_JS, "/robot") == []  # no robot left in the page
        outside = [url for url in page.urls if not url.startswith(LOCAL_PREFIXES)]
        assert not outside, f"the page reached outside this machine: {outside}"
    (tmp_path / "robot-playback.json").write_text(json.dumps(figures, indent=2))
    print(json.dumps(figures))


# ---------------------------------------------------------------------------------------------- planned path

HELIX_TITLE = "Helical image-path planning (Fioravanti, Allotta, Rindi)"
VISIBLE_TEXT_JS = """(text) => [...document.querySelectorAll('*')].some(e => e.childElementCount === 0 &&
    e.textContent.includes(text) && e.offsetParent !== null)"""


def test_the_helix_lesson_in_chromium(tmp_path):
    """The helix lesson: the planned camera path and the ghost of the planned camera in 3D (the run's camera
    beside it), the planned image tracks, the depth plot; then the four-point lesson with none of them."""
    _require_chromium()
    port = free_port()
    with vsdemo_server(port), chromium_page(tmp_path / "profile") as page:
        open_app(page, port)
        pick_lesson(page, HELIX_TITLE)
        page.wait_for_function(f"(t) => ({INPUT_VALUE_JS})('Lesson') === t && "
                               f"({STATUS_JS[6:]}).includes('iteration 0 of 716')", arg=HELIX_TITLE, timeout=30_000)
        page.wait_for_function(f"() => ({NODES_JS})('/plan/0/').length >= 2", timeout=20_000)
        assert page.evaluate(VISIBLE_TEXT_JS, "Depth estimate error")  # the paper's Fig. 8, beside the others
        assert page.evaluate(VISIBLE_TEXT_JS, "Planned helix.")
        before = page.evaluate(PANEL_IMAGE_JS)
        type_into(page, "Iteration", "300")  # mid-way along the helix
        page.wait_for_function(f"() => ({STATUS_JS[6:]}).includes('iteration 300 of 716')", timeout=20_000)
        page.wait_for_function(f"(before) => ({PANEL_IMAGE_JS})() !== before", arg=before, timeout=10_000)
        page.mouse.move(680, 840)  # no tooltip over the screenshots
        page.wait_for_timeout(600)
        # the planned camera (its ghost) and the run's camera, a few millimetres apart, far from the goal (the
        # page's own poses, in its world)
        goal = world_matrix(page, "/goal")
        ghost, camera = world_matrix(page, "/plan/0/camera"), world_matrix(page, "/camera/0")
        assert np.linalg.norm(ghost[:3, 3] - camera[:3, 3]) < 0.02
        assert np.linalg.norm(camera[:3, 3] - goal[:3, 3]) > 0.2
        variety = canvas_variety(page, tmp_path / "canvas-helix.png")
        assert variety > 0.02, f"the 3D canvas looks blank with the helix ({variety:.1%})"
        page.screenshot(path=str(tmp_path / "10-helix.png"))
        page.get_by_text("Depth estimate error").first.scroll_into_view_if_needed()
        page.wait_for_timeout(300)
        page.screenshot(path=str(tmp_path / "11-helix-plots.png"))
        page.get_by_role("button", name="Play", exact=True).click()
        page.wait_for_function(f"() => ({STATUS_JS[6:]}).includes('converged after 716 iterations')", timeout=60_000)
        page.wait_for_timeout(600)
        np.testing.assert_allclose(world_matrix(page, "/plan/0/camera")[:3, 3], goal[:3, 3], atol=1e-3)
        np.testing.assert_allclose(world_matrix(page, "/camera/0")[:3, 3], goal[:3, 3], atol=1e-3)
        page.screenshot(path=str(tmp_path / "12-helix-end.png"))

        pick_lesson(page, "IBVS with four points")
        page.wait_for_function(f"() => ({STATUS_JS[6:]}).includes('iteration 0 of 419')", timeout=20_000)
        page.wait_for_timeout(600)
        for prefix in ("/plan/", "/target_path/", "/virtual_link/"):
            assert page.evaluate(NODES_JS, prefix) == [], prefix
        assert not page.evaluate(VISIBLE_TEXT_JS, "Depth estimate error")
        assert not page.evaluate(VISIBLE_TEXT_JS, "Planned helix.")
        page.screenshot(path=str(tmp_path / "13-four-points-after-helix.png"))
        outside = [url for url in page.urls if not url.startswith(LOCAL_PREFIXES)]
        assert not outside, f"the page reached outside this machine: {outside}"


# ---------------------------------------------------------------------------------------------- benchmark

#: what the eye meets at the viewport's 16 px grid (the 3D canvas's share), where the camera image is, and the
#: median size of the page's visible text (each text node whose centre is not under another element)
PROJECTOR_VIEW_JS = """() => {
  const W = innerWidth, H = innerHeight;
  const canvas = [...document.querySelectorAll('canvas')].filter(c => !c.closest('.uplot'))
    .sort((a, b) => b.width * b.height - a.width * a.height)[0];
  let hits = 0, n = 0;
  for (let x = 4; x < W; x += 16) for (let y = 4; y < H; y += 16) {
    n++;
    if (document.elementFromPoint(x, y) === canvas) hits++;
  }
  const sizes = [];
  const walker = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
  while (walker.nextNode()) {
    const node = walker.currentNode;
    if (!node.textContent.trim()) continue;
    const el = node.parentElement, r = el.getBoundingClientRect();
    if (r.width === 0 || r.height === 0 || r.bottom < 0 || r.top > H || r.right < 0 || r.left > W) continue;
    const cx = Math.min(Math.max(r.left + r.width / 2, 0), W - 1), cy = Math.min(Math.max(r.top + r.height / 2, 0), H - 1);
    const top = document.elementFromPoint(cx, cy);
    if (!top || !(el.contains(top) || top.contains(el))) continue;
    sizes.push(parseFloat(getComputedStyle(el).fontSize));
  }
  sizes.sort((a, b) => a - b);
  const picture = document.querySelector('#vs-panel-svg svg') ||
    [...document.querySelectorAll('img')].find(i => i.naturalWidth >= 320);
  const box = picture ? picture.getBoundingClientRect() : null;
  return {canvas_share: hits / n, median_text_px: sizes[Math.floor(sizes.length / 2)],
          image: box ? [box.left, box.top, box.right, box.bottom] : null};
}"""



BASIN_STATUS_JS = "() => document.querySelector('#vs-basin-status')?.innerText ?? ''"


def change_gain(page, gain: str) -> float:
    """Seconds from typing a gain into the slider's box to a new status on the page."""
    box = page.locator("label", has_text="Gain λ (1/s)").locator(
        "xpath=ancestor::*[.//input[not(@type='hidden')]][1]").locator("input:not([type=hidden])").first
    before = page.evaluate(STATUS_JS)
    t0 = time.monotonic()
    box.fill(gain)
    box.press("Enter")
    page.wait_for_function(f"(before) => ({STATUS_JS[6:]}) !== before", arg=before, timeout=10_000)
    return time.monotonic() - t0


def gain_changes_during_a_sweep(page) -> dict:
    """The gain change of ``benchmark`` while a Basin sweep (101 x 101 starts, Run from the page) runs in the
    same tab; only the changes that began and ended with the sweep still running count."""
    page.get_by_role("tab", name="Basin").click()
    type_into(page, "X count", "101")
    type_into(page, "Y count", "101")
    page.get_by_role("button", name="Run the sweep", exact=True).click()
    page.wait_for_function(f"() => ({BASIN_STATUS_JS[6:]}).startsWith('running')", timeout=20_000)
    page.wait_for_timeout(1000)  # the worker busy, progress updates flowing
    latencies, skipped = [], 0
    for gain in ("1", "2", "0.5", "1.5", "0.8", "1.2", "0.6", "1.8"):
        running = page.evaluate(BASIN_STATUS_JS).startswith("running")
        seconds = change_gain(page, gain)
        if running and page.evaluate(BASIN_STATUS_JS).startswith("running"):
            latencies.append(seconds)
        else:
            skipped += 1
    progress = page.evaluate(BASIN_STATUS_JS)
    page.get_by_role("tab", name="Camera view").click()
    if not latencies:
        return {"samples": 0, "skipped": skipped, "basin_status": progress}
    return {"median": round(1000 * float(np.median(latencies)), 1), "max": round(1000 * max(latencies), 1),
            "samples": len(latencies), "skipped": skipped, "basin_status": progress}


def benchmark(viewport: dict | None = None) -> dict:
    """Server start -> first rendered frame; gain change -> new run on the page; playback rates; the gain change
    again while a Basin sweep runs in the same tab."""
    report: dict = {"viewport": viewport or VIEWPORT}
    port = free_port()
    profile = Path(tempfile.mkdtemp(prefix="vsdemo-bench-"))
    try:
        with chromium_page(profile) as page:  # the browser is up before the clock starts
            page.set_viewport_size(report["viewport"])
            started = time.monotonic()
            with vsdemo_server(port):
                report["server_start_to_listening_s"] = round(time.monotonic() - started, 3)
                page_to_frame, third_frame = open_app(page, port, frames=3)
                report["page_open_to_third_frame_s"] = round(page_to_frame, 3)
                # issue 23's first render: server start to the page's third rendered frame
                report["server_start_to_third_frame_s"] = round(third_frame - started, 3)
                # and to the lesson on the page: its status box says the iteration
                report["server_start_to_lesson_status_s"] = round(time.monotonic() - started, 3)

                # a gain change typed into the slider's box, until the new run's length shows on the timeline
                latencies = [change_gain(page, gain) for gain in ("1", "2", "0.5", "1.5", "0.8")]
                report["gain_change_to_new_status_on_page_ms"] = {
                    "median": round(1000 * float(np.median(latencies)), 1), "max": round(1000 * max(latencies), 1)}

                # playback: browser frames per second and distinct iterations shown per second
                page.get_by_role("button", name="Reset", exact=True).click()
                page.get_by_role("button", name="Play", exact=True).click()
                page.wait_for_timeout(500)
                sample = page.evaluate(f"""async () => {{
                    const value = () => ({INPUT_VALUE_JS})('Iteration');
                    const f0 = ({FRAME_JS})(), t0 = performance.now();
                    const seen = new Set();
                    while (performance.now() - t0 < 4000) {{
                        seen.add(value());
                        await new Promise(r => requestAnimationFrame(r));
                    }}
                    const seconds = (performance.now() - t0) / 1000;
                    return {{fps: (({FRAME_JS})() - f0) / seconds, updates: seen.size / seconds}};
                }}""")
                report["playback_browser_frames_per_s"] = round(sample["fps"], 1)
                report["playback_timeline_updates_per_s"] = round(sample["updates"], 1)
                page.get_by_role("button", name="Pause", exact=True).click()
                report["gain_change_during_basin_sweep_ms"] = gain_changes_during_a_sweep(page)
    finally:
        shutil.rmtree(profile, ignore_errors=True)
    return report


def screenshot_set(folder: Path) -> dict:
    """The pictures a teacher would project, written to ``folder``: the default lesson, projector mode at
    1280 x 720 (with the height of its text), the stereo lesson, the homography lesson and a comparison of four
    runs. Returns what was measured on them."""
    folder.mkdir(parents=True, exist_ok=True)
    report: dict = {"folder": str(folder)}
    port = free_port()
    profile = Path(tempfile.mkdtemp(prefix="vsdemo-shots-"))
    label_px = """(label) => {
        const l = [...document.querySelectorAll('label')].find(e => e.textContent.trim() === label);
        return l ? parseFloat(getComputedStyle(l).fontSize) : 0;
    }"""
    try:
        with chromium_page(profile) as page, vsdemo_server(port):
            page.set_viewport_size(VIEWPORT)
            open_app(page, port)
            page.wait_for_timeout(1500)
            page.screenshot(path=str(folder / "1-default.png"))
            page.set_viewport_size({"width": 1280, "height": 720})
            page.get_by_text("Display", exact=True).first.click()
            normal = page.evaluate(label_px, "Speed")
            set_checkbox(page, "Projector mode", True)
            page.wait_for_function(f"() => ({label_px})('Speed') >= {1.4 * normal}", timeout=10_000)
            page.wait_for_timeout(1500)
            report["projector_label_px"] = page.evaluate(label_px, "Speed")
            # issue 23's projector figures: the 3D view's share of what the eye meets, the median text size, the
            # camera image's box (the software-WebGL notice closed: a GPU shows none)
            close_cards(page)
            page.wait_for_timeout(500)
            report["projector_view"] = page.evaluate(PROJECTOR_VIEW_JS)
            page.screenshot(path=str(folder / "2-projector-1280x720.png"))
            set_checkbox(page, "Projector mode", False)
            page.set_viewport_size(VIEWPORT)
            for name, title in (("3-stereo", STEREO_TITLE), ("4-homography", HOMOGRAPHY_TITLE)):
                pick_lesson(page, title)
                page.wait_for_function(f"() => ({STATUS_JS[6:]}).includes('iteration 0 of')", timeout=20_000)
                page.wait_for_timeout(1500)
                page.screenshot(path=str(folder / f"{name}.png"))
            pick_lesson(page, "IBVS with four points")
            page.wait_for_function(f"() => ({STATUS_JS[6:]}).includes('iteration 0 of 419')", timeout=20_000)
            set_checkbox(page, "Compare", True)
            for label, option in (("Third run", "gain: ×2"), ("Fourth run", "depth: desired Z*")):
                pick(page, label, option)
                page.wait_for_timeout(800)
            page.wait_for_function(f"() => ({STATUS_JS[6:]}).split('iteration').length > 1", timeout=20_000)
            page.get_by_role("button", name="Play", exact=True).click()
            page.wait_for_timeout(4000)
            page.screenshot(path=str(folder / "5-compare-four-runs.png"))
            report["compare_status"] = page.evaluate(STATUS_JS)
    finally:
        shutil.rmtree(profile, ignore_errors=True)
    return report


if __name__ == "__main__":
    shots = screenshot_set(Path(tempfile.gettempdir()) / "vsdemo-screenshots")
    print(json.dumps([benchmark({"width": 1280, "height": 720}), benchmark(), shots], indent=2))
