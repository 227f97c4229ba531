"""The Basin map in a real browser: the local-minimum lesson opens with its map, which also stands in the 3D
view; a click on a green (converged) cell of the board as drawn on the page loads that start, and the Basin
tab names the cell: converged. The click's position comes from the page's pixels, not from the server's
geometry, so that the board's orientation (left-right, bottom-top) is checked too. A screenshot goes to the
test's tmp_path."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from test_browser import (NODES_JS, _require_chromium, chromium_page, free_port, open_app, pick_lesson,  # noqa: E402
                          vsdemo_server)

LOCAL_MINIMUM_TITLE = "A local minimum of point IBVS"
BOARD = "/basin_map"
# the board's mesh corners in the page's world (its geometry's bounding box through its matrixWorld), the
# camera's view and projection matrices (column-major) and the canvas' place on the page
BOARD_VIEW_JS = """(name) => {
    const m = window.__viserMutable, node = m.nodeRefFromName[name];
    if (!node) return null;
    let box = null, world = null;
    node.updateWorldMatrix(true, true);
    node.traverse((o) => {
        if (o.geometry && !box) {
            o.geometry.computeBoundingBox();
            box = o.geometry.boundingBox;
            world = Array.from(o.matrixWorld.elements);
        }
    });
    m.camera.updateMatrixWorld();
    const r = m.canvas.getBoundingClientRect();
    return {min: [box.min.x, box.min.y, box.min.z], max: [box.max.x, box.max.y, box.max.z], world,
            view: Array.from(m.camera.matrixWorldInverse.elements),
            projection: Array.from(m.camera.projectionMatrix.elements),
            canvas: [r.left, r.top, r.width, r.height]};
}"""
CELL_JS = "() => document.querySelector('#vs-basin-cell')?.innerText ?? ''"


def board_on_screen(view: dict) -> np.ndarray:
    """(4, 2) page pixels of the board's corners."""
    world, camera = (np.array(view[k]).reshape(4, 4).T for k in ("world", "view"))
    projection = np.array(view["projection"]).reshape(4, 4).T
    (x0, y0, _), (x1, y1, _) = view["min"], view["max"]
    corners = np.array([[x0, y0, 0, 1], [x1, y0, 0, 1], [x1, y1, 0, 1], [x0, y1, 0, 1]], dtype=float)
    clip = (projection @ camera @ world @ corners.T).T
    ndc = clip[:, :2] / clip[:, 3:4]
    left, top, width, height = view["canvas"]
    return np.column_stack([left + (ndc[:, 0] + 1) / 2 * width, top + (1 - ndc[:, 1]) / 2 * height])


def test_a_click_on_a_converged_cell_of_the_map_in_the_3d_view_loads_that_start(tmp_path):
    import cv2

    _require_chromium()
    port = free_port()
    with vsdemo_server(port), chromium_page(tmp_path / "profile") as page:
        open_app(page, port)
        pick_lesson(page, LOCAL_MINIMUM_TITLE)  # opens its [lesson.basin] map by itself
        page.get_by_role("tab", name="Basin").click()
        page.wait_for_function(f"(name) => ({NODES_JS})(name).length > 0", arg=BOARD, timeout=60_000)
        page.wait_for_function(f"() => ({CELL_JS[6:]}).includes('local minimum')", timeout=10_000)
        page.mouse.move(5, 5)
        page.wait_for_timeout(800)  # the board's texture drawn
        corners = board_on_screen(page.evaluate(BOARD_VIEW_JS, BOARD))
        page.screenshot(path=str(tmp_path / "1-local-minimum-map.png"))
        image = cv2.imread(str(tmp_path / "1-local-minimum-map.png"))[:, :, ::-1].astype(int)
        inside = np.zeros(image.shape[:2], np.uint8)
        cv2.fillConvexPoly(inside, np.round(corners).astype(np.int32), 1)
        r, g, b = image[..., 0], image[..., 1], image[..., 2]
        green = (inside > 0) & (g > r + 40) & (g > b + 40)
        purple = (inside > 0) & (r > g + 50) & (b > g + 50)
        assert purple.sum() > 5 * green.sum() > 0, (purple.sum(), green.sum())  # 87 % twin, a green corner
        ys, xs = np.nonzero(green)
        # the green corner is the bottom left of the board, as the map is drawn (small tilts, small rolls)
        centre = corners.mean(axis=0)
        assert np.median(xs) < centre[0] and np.median(ys) > centre[1]
        pick = np.argmin((xs - np.median(xs)) ** 2 + (ys - np.median(ys)) ** 2)
        page.mouse.click(float(xs[pick]), float(ys[pick]))
        page.wait_for_function(f"() => ({CELL_JS[6:]}).includes('converged after')", timeout=20_000)
        page.wait_for_timeout(300)
        page.screenshot(path=str(tmp_path / "2-clicked.png"))

        # a second tab on the same lesson: its map comes from the first one's sweep (the cache), and its board
        # stands in its own 3D view too (the teacher's walk saw none after 30 s in a second tab)
        second = page.context.new_page()
        second.set_viewport_size({"width": 1280, "height": 720})
        second.goto(f"http://127.0.0.1:{port}/?fixedDpr=1&lesson=local-minimum")
        second.wait_for_function("() => (document.querySelector('#vs-status')?.innerText ?? '').includes('of 2000')",
                                 timeout=30_000)
        second.wait_for_function(f"(name) => ({NODES_JS})(name).length > 0", arg=BOARD, timeout=30_000)
        second.wait_for_timeout(800)
        second.screenshot(path=str(tmp_path / "3-second-tab.png"))
        view = second.evaluate(BOARD_VIEW_JS, BOARD)
        corners = board_on_screen(view)
        left, top, width, height = view["canvas"]
        centre = corners.mean(axis=0)
        assert left <= centre[0] <= left + width and top <= centre[1] <= top + height, (corners, view["canvas"])
