"""Frames as data (``vsdemo/app/frames.py``): tabs on the same run share one copy of it and of its pictures, the
pictures go out as the bytes made once, a run nobody shows is freed, and a hidden tab of the image panel is not
drawn frame by frame."""

from __future__ import annotations

import gc
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from test_app import app, open_tab, wait_for  # noqa: E402,F401  (app: the fixture)

from vsdemo.app import frames  # noqa: E402
from vsdemo.app.session import CAMERA_TAB, FEATURES_TAB, PROCESSING_TAB  # noqa: E402


def test_an_encoded_picture_is_the_jpeg_opencv_makes_and_decodes_to_what_the_browser_shows():
    rng = np.random.default_rng(1)
    image = rng.integers(0, 255, (48, 64, 3), dtype=np.uint8)
    picture = frames.encode(image, 85)
    ok, reference = cv2.imencode(".jpeg", cv2.cvtColor(image, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 85])
    assert ok and picture.data == reference.tobytes() and picture.format == "jpeg"
    decoded = np.asarray(picture)
    assert decoded.shape == image.shape == picture.shape
    expected = cv2.cvtColor(cv2.imdecode(reference, cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
    assert np.array_equal(decoded, expected)
    assert np.array_equal(picture[:2, :3], expected[:2, :3])
    rgba = frames.encode(np.zeros((4, 4, 4), np.uint8))
    assert rgba.format == "png" and np.asarray(rgba).shape == (4, 4, 4)  # as viser's "auto" format: lossless


def test_tabs_on_the_same_lesson_share_one_run_and_send_the_same_bytes(app):
    (tab_a, a), (tab_b, b) = open_tab(app), open_tab(app)
    try:
        assert a.runs[0] is b.runs[0]  # one simulation, one copy of the frames
        for session in (a, b):
            session.seek(40)
        assert a.panel_shown is b.panel_shown  # the panel's picture: one JPEG and one SVG for both tabs
        assert a.panel_shown.goes_as_svg and a.image_svg.content is b.image_svg.content is a.panel_shown.svg
        assert a.scene.cameras[0]._image_data is b.scene.cameras[0]._image_data
        assert frames.PICTURES.run_bytes(a.runs[0].id) >= a.panel_shown.nbytes + len(a.scene.cameras[0]._image_data)
        b.panel.gain.value = 0.9  # a setting of its own: a run of its own, the other tab's untouched
        wait_for(lambda: b.runs and b.runs[0] is not a.runs[0], what="tab b's own run")
        assert b.runs[0].scenario.control.gain == 0.9 and a.runs[0].scenario.control.gain != 0.9
    finally:
        tab_a.close()
        tab_b.close()


def test_a_run_that_no_tab_shows_is_freed(app):
    tab, session = open_tab(app)
    key = frames.scenario_key(session.runs[0].label, session.runs[0].scenario)
    run_id = session.runs[0].id
    session.seek(10)
    assert any(frames.scenario_key(run.label, run.scenario) == key for run in frames.RUNS.runs())
    assert frames.PICTURES.run_bytes(run_id) > 0
    tab.close()
    wait_for(lambda: session.closed.is_set(), what="the tab's session to close")
    del session
    gc.collect()
    # the run may be let go by viser's thread that closed the tab: the store's weak reference and the pictures'
    # finaliser are called there, one after the other
    wait_for(lambda: frames.PICTURES.run_bytes(run_id) == 0, what="the run's pictures to go with it")
    assert not any(frames.scenario_key(run.label, run.scenario) == key for run in frames.RUNS.runs())


def test_the_picture_cache_keeps_to_its_budget_dropping_the_least_recently_used():
    cache = frames.PictureCache(budget_bytes=3000)
    pictures = {i: frames.EncodedPicture(bytes(1000), "jpeg", (1, 1, 3)) for i in range(5)}
    for i in range(3):
        cache.get(1, (i,), lambda i=i: pictures[i])
    assert cache.bytes == 3000 and len(cache) == 3
    cache.get(1, (0,), lambda: pytest.fail("kept: not made again"))  # 0 is now the most recently used
    cache.get(2, (3,), lambda: pictures[3])
    assert cache.bytes == 3000 and cache.run_bytes(1) == 2000  # picture 1 went, not 0
    cache.get(1, (0,), lambda: pytest.fail("kept: not made again"))
    cache.drop_run(1)
    assert cache.bytes == 1000 and len(cache) == 1


def test_the_store_makes_a_run_once_for_tabs_that_ask_together():
    import threading

    from vsdemo.lessons import find_lesson
    from vsdemo.scenario import load_scenario

    store = frames.RunStore()
    scenario = load_scenario(find_lesson("rotation-180"))
    made, started = [], threading.Barrier(4)

    class Made:  # stands for a Run: the store keeps weak references
        pass

    def make():
        made.append(1)
        return Made()

    results = []

    def ask():
        started.wait()
        results.append(store.get("IBVS", scenario, make))

    threads = [threading.Thread(target=ask) for _ in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(10)
    assert len(made) == 1 and len(results) == 4 and all(r is results[0] for r in results)
    assert store.get("IBVS", scenario, make) is results[0] and len(made) == 1
    assert store.get("PBVS", scenario, make) is not results[0] and len(made) == 2  # another label, another run


def test_a_hidden_tab_is_not_drawn_frame_by_frame_and_is_drawn_when_shown(app):
    tab, session = open_tab(app)
    try:
        drawn_until = []
        session.plots.show_until = lambda k, _real=session.plots.show_until: (drawn_until.append(k), _real(k))[1]
        session.set_shown_tabs(CAMERA_TAB)  # the page opens on it: its picture and the plots under it are drawn
        assert session.shown_tabs == {CAMERA_TAB}
        made = session.processing.layers_made
        session.seek(20)
        assert drawn_until[-1] == 20 and session.processing.layers_made == made  # processing hidden: not made
        session.set_shown_tabs(PROCESSING_TAB)
        assert session.processing.layers_made == made + 1  # shown: made at the frame shown
        drawn_until.clear()
        panel = session.panel_shown
        session.seek(25)
        session.seek(30)
        assert drawn_until == [] and session.panel_shown is panel  # camera view and plots hidden: not drawn
        assert session.processing.layers_made == made + 3
        session.set_shown_tabs(FEATURES_TAB)
        assert drawn_until == [30] and session.panel_shown is panel  # the plots at the frame shown, once
        session.set_shown_tabs(CAMERA_TAB)
        assert session.panel_shown is not panel  # the camera view drawn at frame 30 when it came back
    finally:
        tab.close()


@pytest.mark.parametrize("labels, shown", [("Camera view", {CAMERA_TAB}), (" Features | Basin ", {FEATURES_TAB, "Basin"}),
                                           ("", set())])
def test_the_tabs_shown_are_read_from_the_scripts_labels(app, labels, shown):
    tab, session = open_tab(app)
    try:
        session.set_shown_tabs(labels)
        assert session.shown_tabs == shown
    finally:
        tab.close()


def test_when_the_last_tab_closes_the_images_the_tabs_shared_go_too(app):
    from vsdemo.app.run import RENDERS

    tab, session = open_tab(app)
    session.set_rendered_view(True)
    session.seek(5)
    assert len(RENDERS._images) > 0
    tab.close()
    wait_for(lambda: not app.sessions and not RENDERS._images, what="the shared rendered images to go")
