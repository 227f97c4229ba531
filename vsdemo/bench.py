"""`vsdemo bench`: how fast the core runs, as JSON.

Figures (the four-point case of ViSP's tutorial, ``lessons/ibvs-four-points.toml``):

- ``ibvs_step_us``: one control step, the calls the loop makes: measure the
  features at the pose, build L-hat, solve L-hat^+ e (one SVD, with the
  condition number), integrate the twist. Target: at most 40 us.
- ``loop_iteration_us`` and ``run_1000_ms``: a whole 1000-iteration run with
  the stop tests and the recording, end to end (``simulate``). Target: at most
  60 ms.
- ``planned_step_us``: one step of the helix lesson halfway along its plan
  (the planned s*(t) and ds*/dt, fed forward), and its ratio to the
  four-point step. Target: at most 2.
- ``arm_step_us``: one resolved-velocity step of four points seen from a UR5's
  flange: forward kinematics and the flange Jacobian (pinocchio), the law,
  the joint integration. Target: at most 100 us.
- ``scara_dynamics``: one second of simulated time of the SCARA under torque
  control (scheme C of the notes: 25 control periods, each integrating the
  dynamic model by RK4 at 1 ms with the joint servo's terms at every step).
  Target: at most 100 ms.
- ``family_steps``: each feature family's step next to the point step with
  as many rows (target: at most 3 times).
- ``render_ms``, ``render_and_measure`` and ``measured_feature_run``: the
  rendered image and the dot extraction per frame, and the lesson
  ``ibvs-on-measured-features`` against real time.
- ``app_frame_ms``: the web app's server drawing one frame of a lesson (scene
  poses, camera images, panel image, status, plots, two-view displays) for a
  tab connected over a websocket: ``frame_ms`` as in playback (the plots are
  redrawn every third frame), ``seek_ms`` with everything redrawn (a scrub),
  ``resimulate_ms`` a change of the gain, from the widget to the redrawn run.
  Target: a playback frame well within the 40 ms of the 25 Hz playback.
- ``classroom``: a ``vsdemo serve`` process loaded by 1, 10 and 30 tabs (twice)
  that press Play together, then by 30 tabs on a gain each (no run shared),
  each a websocket client in this process speaking viser's protocol
  (``app/load.py``) and reporting the tab it shows as the page's script
  does: the timeline updates and the camera images that *reached* each tab
  per second (median and minimum over tabs), the delay from Play to a tab's
  first update, when the runs ended against the playback's nominal duration,
  the last iteration reached (the wall clock says where it should be: frames
  are dropped, playback is not slowed), the server's CPU in cores, and its
  resident memory idle, at the peak and 3 s after the tabs closed. Targets
  (``CLASSROOM_TARGETS``): 30 tabs at least 10 updates and 2 camera images
  per second each, the first update within 0.5 s, the end within 10 %; 30
  tabs on 30 gains at least 6 updates per second each.
- ``classroom_nginx``: 60 tabs through nginx in front of two ``vsdemo serve``
  processes (``app/proxy.py``): the same figures per tab, the tabs and CPU of
  each process. Target: at least 8 updates per second to each of 60 tabs.
- ``shared_frames``: 30 tabs of an in-process server play the default lesson
  to its end: the runs they hold between them (one), the megabytes of
  pictures made of it (``app/frames.py``), and what is left after they close
  (nothing).
- ``sweep``: the batched simulation (``sim/batch.py``): ``run_step_us`` at
  N = 1000 and N = 10000 starts advanced together (the four-point lesson
  from starts near its own, none stopping), the same with ``exact=True``
  (every solve by LAPACK, as a single run), ``speedup_vs_mvtb`` (MVTB's
  ``IBVS.step`` over one batched run-step; target at least 100), and
  ``basin``: a 100 x 100 grid of ``start.cMo[5]`` (-180..180 deg) and
  ``start.cMo[2]`` (0.4..2 m) of ``ibvs-four-points`` at most 500 iterations
  each, the whole ``vsdemo.sweep`` in a fresh process: its seconds (target
  15 s) and the process' peak resident memory (target 1 GB).
- ``mvtb_step_us`` and ``speedup_vs_mvtb``: Peter Corke's Machine Vision
  Toolbox (``pip install machinevision-toolbox-python``, the ``bench`` extra)
  on the same case, measured in the same process, when it is installed:
  absolute times drift on shared machines, the ratio much less.

Each figure is the median of several repeats, each repeat the mean of many calls.
"""

from __future__ import annotations

import contextlib
import io
import os
import platform
import sys
import statistics
import time
from typing import IO, Any, Callable

import numpy as np

from .lessons import catalogue, find_lesson
from .scenario import load_scenario
from .sim import Simulation, simulate


def _median_time(fn: Callable[[], Any], calls: int, repeats: int) -> float:
    """Median over ``repeats`` of the mean time of one call (seconds)."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(calls):
            fn()
        times.append((time.perf_counter() - start) / calls)
    return statistics.median(times)


def ibvs_step_seconds(calls: int = 5000, repeats: int = 7) -> float:
    """One four-point IBVS step: measure, L, solve, integrate (the loop's own calls)."""
    return step_seconds(load_scenario(find_lesson("ibvs-four-points")), calls, repeats)


def step_seconds(scenario: Any, calls: int = 2000, repeats: int = 5, t: float = 0.0) -> float:
    """One control step of any scenario at its start pose (the reference at time t): measure, s*(t),
    L-hat, solve, integrate."""
    parts = Simulation(scenario).parts
    sensor, task, reference, law, platform = parts.sensor, parts.task, parts.reference, parts.law, parts.platform
    interaction, dt, state, moves = law.interaction, parts.dt, parts.start_state, reference.moves

    def step() -> None:  # the loop's own calls, in its order (vsdemo/sim/loop.py)
        obs = sensor.observe(platform.camera_pose(state))
        s = task.value(obs)
        s_star, rate = reference.at(t)
        e = task.error(s, s_star)
        params = task.params(obs)
        interaction.update(s, None, dt)
        command = law.command(e, interaction.estimate(s, params), platform.jacobian(state), t, 0, dt, state,
                              rate if moves else None)
        platform.camera_twist(state, command.value)
        platform.step(state, command.value, dt)

    return _median_time(step, calls, repeats)


def planned_step_seconds(calls: int = 2000, repeats: int = 5) -> float:
    """One step of the helix lesson halfway along its plan (true depths): the planned reference s*(t) and
    its rate, fed forward, beside the plain step."""
    scenario = load_scenario(find_lesson("helical-path-planning"),
                             overrides={"control.depth": "true", "control.depth_value": None,
                                        "control.depth_adaptation": None})
    return step_seconds(scenario, calls, repeats, t=scenario.planning.duration / 2)


def arm_scenario() -> Any:
    """Four points seen by a camera on a UR5's flange (6 joints, resolved velocity), 10 cm from the goal."""
    from .geometry import pose_from_vector, pose_to_vector
    from .robots.model import RobotModel

    goal = np.radians([0.0, -90.0, 90.0, -90.0, -90.0, 0.0])
    wMo = RobotModel.load("ur5").flange_pose(goal) @ pose_from_vector([0.0, 0.0, 0.5, 0.0, 0.0, 0.0])
    return load_scenario({
        "title": "UR5, four points", "target": {"kind": "square", "size": 0.2},
        "goal": {"cdMo": [0.0, 0.0, 0.5, 0.0, 0.0, 0.0]},
        "control": {"gain": 0.5, "dt": 0.04},
        "robot": {"model": "ur5", "wMo": [float(v) for v in pose_to_vector(wMo)],
                  "q_start": [0.0, -85.0, 85.0, -95.0, -85.0, 10.0]}})


def arm_step_seconds(calls: int = 2000, repeats: int = 5) -> float:
    """One resolved-velocity step on the 6-joint arm: kinematics, Jacobian, law, integration."""
    return step_seconds(arm_scenario(), calls, repeats)


def scara_dynamics_seconds(repeats: int = 5) -> dict[str, float]:
    """One second of simulated SCARA time under torque control (scheme C of the notes' comparison): the
    dynamics integrated by RK4 at 1 ms with the joint servo's terms at every step (25 periods of 40 ms);
    and the whole scheme-C run against its simulated time."""
    base = load_scenario(find_lesson("scara-four-schemes"))
    scenario = base.variant("C")
    parts = Simulation(scenario).parts
    law, platform, state, dt = parts.law, parts.platform, parts.start_state, parts.dt
    obs = parts.sensor.observe(platform.camera_pose(state))
    s = parts.task.value(obs)
    e = parts.task.error(s, parts.reference.at(0.0)[0])
    L_hat = law.interaction.estimate(s, parts.task.params(obs))
    periods = round(1.0 / dt)

    def one_second() -> None:
        current = state
        for _ in range(periods):
            command = law.command(e, L_hat, platform.jacobian(current), 0.0, 0, dt, current)
            current = platform.step(current, command.value, dt)

    second = _median_time(one_second, 1, repeats)
    started = time.perf_counter()
    run = simulate(scenario)
    elapsed = time.perf_counter() - started
    return {"simulated_second_ms": round(second * 1e3, 2), "target_ms": 100.0,
            "scheme_c_run_s": round(elapsed, 3), "scheme_c_simulated_s": round(run.time, 2),
            "scheme_c_faster_than_real_time": round(run.time / elapsed, 2)}


def run_1000_seconds(repeats: int = 7) -> tuple[float, int]:
    """A 1000-iteration four-point run with recording, end to end."""
    scenario = load_scenario(find_lesson("ibvs-four-points"),
                             overrides={"control.max_iterations": 1000, "control.tolerance": 1e-300})
    iterations = simulate(scenario).iterations
    return _median_time(lambda: simulate(scenario), 1, repeats), iterations


def mvtb_step_seconds(calls: int = 1000, repeats: int = 5) -> dict[str, Any] | None:
    """MVTB's ``IBVS.step`` on the same case, or None when the toolbox is not installed.

    MVTB applies ``v`` as a pose increment per step (no dt), so its gain is
    lambda dt = 0.5 x 0.04 = 0.02 to match ours; its camera is f = 8 mm with
    10 um pixels, i.e. 800 px, principal point (320, 240), true depths.
    """
    try:
        os.environ.setdefault("MPLBACKEND", "Agg")
        from importlib.metadata import version

        from machinevisiontoolbox import IBVS, CentralCamera
        from spatialmath import SE3
    except Exception:  # not installed, or broken: the benchmark still runs without it
        return None
    camera = CentralCamera(f=0.008, rho=1e-5, imagesize=(640, 480), pp=(320, 240))
    P = np.array([[-0.1, 0.1, 0.1, -0.1], [-0.1, -0.1, 0.1, 0.1], [0.0, 0.0, 0.0, 0.0]])
    cMo = SE3.Trans(0.15, -0.1, 1.0) * SE3.EulerVec(np.radians([10.0, -10.0, 50.0]))
    p_d = camera.project_point(P, pose=SE3.Trans(0.0, 0.0, 0.75).inv())

    def fresh() -> Any:
        ibvs = IBVS(camera, P=P, p_d=p_d, pose_0=cMo.inv(), lmbda=0.02, depth=None, graphics=False)
        ibvs.init()
        return ibvs

    times = []
    for _ in range(repeats):
        ibvs = fresh()
        start = time.perf_counter()
        for k in range(calls):
            ibvs.step(k)
        times.append((time.perf_counter() - start) / calls)
    return {"mvtb_step_us": statistics.median(times) * 1e6,
            "mvtb_version": version("machinevision-toolbox-python")}


#: one lesson per feature family, for the per-family step cost
FAMILY_LESSONS = {
    "points": "ibvs-four-points", "points_polar": "polar-points", "points_spherical": "spherical-points",
    "segments_normalized": "segments", "lines": "lines", "ellipse (circle)": "ellipse-circle",
    "ellipse (sphere)": "ellipse-sphere", "cylinder": "cylinder", "moments": "moments",
    "broyden": "broyden", "points (unified camera)": "omnidirectional-camera",
}


def family_steps(calls: int = 1000, repeats: int = 5) -> dict[str, dict[str, float]]:
    """Per feature family: its step cost, its number of rows, and the point step with as many rows (ratio)."""
    out = {}
    rng = np.random.default_rng(0)
    for family, lesson in FAMILY_LESSONS.items():
        scenario = load_scenario(find_lesson(lesson))
        rows = Simulation(scenario).task.dim
        n_points = max(3, (rows + 1) // 2)
        cloud = np.column_stack([rng.uniform(-0.1, 0.1, (n_points, 2)), rng.uniform(-0.05, 0.05, n_points)])
        points = scenario.with_overrides({"features.type": "points",
                                          "camera.model": "pinhole", "camera.xi": None,
                                          "target": {"kind": "points", "points": cloud.tolist()}, "start.cMo": [0.0, 0.0, 1.0, 5.0, 5.0, 30.0],
                                          "goal.cdMo": [0.0, 0.0, 0.8, 0.0, 0.0, 0.0],
                                          "control.interaction": "current", "control.depth": "true"})
        family_us = step_seconds(scenario, calls, repeats) * 1e6
        points_us = step_seconds(points, calls, repeats) * 1e6
        out[family] = {"rows": rows, "step_us": round(family_us, 2), "points_step_us_same_rows": round(points_us, 2),
                       "ratio": round(family_us / points_us, 2)}
    return out


def render_figures(calls: int = 20, repeats: int = 5) -> dict[str, float]:
    """Milliseconds per 640x480 rendered frame (vsdemo/vision/render.py; the target is 15 ms for plates).

    Keys: ``plate_dots_ms`` (four-point square, no noise), ``plate_dots_noise_blur_ms``
    (0.5 px blur, 2 gray-level noise), ``plate_dots_distorted_ms`` (k1 = -0.2,
    k2 = 0.05), ``checkerboard_ms`` (9x6 board), ``sphere_mesh_ms`` (icosphere, 5120 faces).
    """
    from .camera import PinholeCamera
    from .geometry import pose_from_vector
    from .targets import sphere, square
    from .vision.render import (checkerboard_plate_size, checkerboard_texture, render_mesh, render_plate,
                                render_target, target_mesh)

    camera = PinholeCamera()
    cMo = pose_from_vector([0.05, -0.03, 0.8, 10.0, -15.0, 30.0])
    target = square(0.2)
    board = checkerboard_texture((9, 6), 0.03)
    board_size = checkerboard_plate_size((9, 6), 0.03)
    ball = target_mesh(sphere(0.1))

    def ms(fn: Callable[[], Any], n: int = calls) -> float:
        fn()  # warm the caches (undistortion grid, textures)
        return _median_time(fn, n, repeats) * 1e3

    return {
        "plate_dots_ms": ms(lambda: render_target(camera, target, cMo)),
        "plate_dots_noise_blur_ms": ms(lambda: render_target(camera, target, cMo, noise_sigma=2.0, blur_sigma=0.5)),
        "plate_dots_distorted_ms": ms(lambda: render_target(camera, target, cMo,
                                                            distortion=(-0.2, 0.05, 0.0, 0.0, 0.0))),
        "checkerboard_ms": ms(lambda: render_plate(camera, cMo, board, board_size)),
        "sphere_mesh_ms": ms(lambda: render_mesh(camera, cMo, ball), max(1, calls // 4)),
    }


def render_and_measure_figures(calls: int = 20, repeats: int = 5, *, noise_sigma: float = 2.0,
                               blur_sigma: float = 0.5) -> dict[str, float]:
    """Per-frame cost (ms) of rendering the four-point square at 640x480 and measuring its dots.

    The pose is the start of the ``ibvs-four-points`` lesson. Keys:
    ``render_ms``, ``measure_ms``, ``frame_ms`` (their sum),
    ``realtime_factor_dt_0.04`` (40 ms / frame_ms), ``max_error_px`` (measured
    dots against the projections).
    """
    from .camera import PinholeCamera, project_points
    from .geometry import pose_from_vector
    from .targets import square
    from .vision.extraction import measure_dots
    from .vision.render import render_target

    camera = PinholeCamera()
    target = square(0.2)
    cMo = pose_from_vector([0.15, -0.1, 1.0, 10.0, -10.0, 50.0])
    predicted = project_points(camera, cMo, target.points)[0]
    options: dict[str, Any] = dict(noise_sigma=noise_sigma, blur_sigma=blur_sigma, seed=1)
    image = render_target(camera, target, cMo, **options)
    render_ms = _median_time(lambda: render_target(camera, target, cMo, **options), calls, repeats) * 1e3
    measure_ms = _median_time(lambda: measure_dots(image, camera, predicted), calls, repeats) * 1e3
    measured = measure_dots(image, camera, predicted)
    frame_ms = render_ms + measure_ms
    return {"render_ms": render_ms, "measure_ms": measure_ms, "frame_ms": frame_ms,
            "realtime_factor_dt_0.04": 40.0 / frame_ms,
            "max_error_px": float(np.nanmax(np.hypot(*(measured.pixels - predicted).T)))}


def lesson_run_ms(repeats: int = 3) -> dict[str, float]:
    """How long each lesson takes to simulate, whole run (what the app waits for on a change)."""
    out = {}
    for entry in catalogue():
        scenario = load_scenario(entry.path)
        out[entry.name] = round(_median_time(lambda: simulate(scenario), 1, repeats) * 1e3, 2)
    return out


#: the lessons whose app frames are timed: the plain case and the heaviest two-view displays
APP_LESSONS = ("ibvs-four-points", "stereo-seven-laws", "homography-decomposition", "eye-to-hand")


def app_frame_figures(frames: int = 40, lessons: tuple[str, ...] = APP_LESSONS) -> dict[str, dict[str, float]]:
    """Server-side time of one app frame and of a re-simulation, per lesson, for a tab on a websocket.

    The tab is a minimal viser client (it reports a viewer camera, then reads what the server
    sends); frames are drawn with ``Session.seek`` over the whole run, the re-simulation is a
    gain change through the panel. Both are medians (ms).
    """
    import socket
    import threading

    import msgspec
    import viser
    import websockets.sync.client
    from viser import _messages

    from .app import App

    def read_until_closed(ws: Any) -> None:
        try:
            while True:
                ws.recv()
        except websockets.exceptions.ConnectionClosed:
            pass

    def free_port() -> int:
        with socket.socket() as sock:
            sock.bind(("127.0.0.1", 0))
            return sock.getsockname()[1]

    out = {}
    for name in lessons:
        app = App(find_lesson(name), port=free_port())
        before = set(app.sessions)
        ws = websockets.sync.client.connect(f"ws://127.0.0.1:{app.port}", max_size=None,
                                            subprotocols=[f"viser-v{viser.__version__}"])
        threading.Thread(target=read_until_closed, args=(ws,), daemon=True).start()
        ws.send(msgspec.msgpack.encode(_messages.ViewerCameraMessage(
            wxyz=(1.0, 0.0, 0.0, 0.0), position=(0.0, 0.0, -2.0), fov=1.0, near=0.01, far=100.0, image_height=720,
            image_width=1280, look_at=(0.0, 0.0, 0.0), up_direction=(0.0, -1.0, 0.0)).as_serializable_dict()))
        try:
            deadline = time.monotonic() + 30.0
            while not set(app.sessions) - before or not app.sessions[(set(app.sessions) - before).pop()].runs:
                if time.monotonic() > deadline:
                    raise RuntimeError(f"no session for the benchmark tab of {name}")
                time.sleep(0.02)
            session = app.sessions[(set(app.sessions) - before).pop()]
            frame_ms, seek_ms = [], []
            for k in np.linspace(0, session.last, frames).astype(int):
                with session.lock:  # a playback frame: the plots and the processing layer are redrawn less often
                    session._show(int(k), plots=False, processing=False)
                frame_ms.append(session.last_frame_seconds * 1e3)
                session.seek(int(k))  # a scrub: everything, plots included
                seek_ms.append(session.last_frame_seconds * 1e3)
            jpeg_kb, svg_kb = _panel_bytes(session, frames)
            resimulate_ms = []
            for gain in (0.6, 0.7, 0.8, 0.9, 1.1):
                session.panel.gain.value = gain
                resimulate_ms.append(session.last_simulate_seconds * 1e3)
            out[name] = {"frame_ms": round(statistics.median(frame_ms), 2),
                         "seek_ms": round(statistics.median(seek_ms), 2),
                         "resimulate_ms": round(statistics.median(resimulate_ms), 1),
                         "panel_jpeg_kb": round(statistics.median(jpeg_kb), 1),
                         "panel_svg_kb": round(statistics.median(svg_kb), 1) if svg_kb else None,
                         "panel_svg_kb_max": round(max(svg_kb), 1) if svg_kb else None,
                         "panel_svg_smaller": (f"{sum(s < j for s, j in zip(svg_kb, jpeg_kb))} of {len(svg_kb)} "
                                               "frames") if svg_kb else "no schematic frame"}
        finally:
            ws.close()
            app.stop()
    return out


def _panel_bytes(session: Any, frames: int) -> tuple[list[float], list[float]]:
    """The image panel's picture at ``frames`` frames of the tab's run: its JPEG (the panel's quality) and,
    for a schematic frame, its overlay primitives as SVG (``image_view.image_view_svg``), in KB."""
    import cv2

    from .app import frames as frames_module
    from .app import image_view, two_views

    quality = frames_module.jpeg_quality(session.image) or frames_module.VISER_JPEG_QUALITY
    jpeg_kb, svg_kb = [], []
    with session.lock:
        for k in np.linspace(0, session.last, frames).astype(int):
            at = [run.frame(int(k)) for run in session.runs]
            picture = session.panel_picture(int(k), at)
            ok, jpeg = cv2.imencode(".jpeg", cv2.cvtColor(picture, cv2.COLOR_RGB2BGR),
                                    [int(cv2.IMWRITE_JPEG_QUALITY), quality])
            jpeg_kb.append(len(jpeg) / 1e3)
            if two_views.panel_image(session.runs, at, int(k), session.last) is not None:
                continue  # a two-view lesson's own picture (two images side by side): not drawn as SVG yet
            view = session._view_frame(int(k), at)
            if view.background is None:
                svg_kb.append(len(image_view.image_view_svg(view).encode()) / 1e3)
    return jpeg_kb, svg_kb


def batched_step_seconds(runs: int, iterations: int, repeats: int = 3, exact: bool = False) -> float:
    """One run-step of ``simulate_batch`` with ``runs`` four-point runs advanced together for ``iterations``
    steps (starts within 5 mm and 0.5 deg of the lesson's; the tolerance is out of reach: none stops)."""
    from .geometry import pose_from_vector
    from .sim.batch import simulate_batch

    scenario = load_scenario(find_lesson("ibvs-four-points"),
                             overrides={"control.max_iterations": iterations, "control.tolerance": 1e-300})
    rng = np.random.default_rng(0)
    vectors = np.array(scenario.start) + rng.normal(0.0, [0.005] * 3 + [0.5] * 3, (runs, 6))
    starts = np.stack([pose_from_vector(v) for v in vectors])
    simulate_batch(scenario, starts[:16], exact=exact)  # warm the caches
    return _median_time(lambda: simulate_batch(scenario, starts, chunk=runs, exact=exact), 1, repeats) / (
        runs * iterations)


#: the basin of ``vsdemo bench``'s sweep section, run in a fresh process so that its peak memory is its own
_BASIN = """
import json, resource, sys, time
from vsdemo.lessons import find_lesson
from vsdemo.scenario import load_scenario
from vsdemo.sweep import parse_vary, plan_sweep, run_sweep
side = int(sys.argv[1])
started = time.perf_counter()
scenario = load_scenario(find_lesson("ibvs-four-points"), overrides={"control.max_iterations": 500})
plan = plan_sweep(scenario, [parse_vary(f"start.cMo[5]=-180:180:{side}"), parse_vary(f"start.cMo[2]=0.4:2.0:{side}")])
table = run_sweep(plan)
seconds = time.perf_counter() - started
try:  # this process' own high-water mark (ru_maxrss would include the parent's, from before exec)
    status = open("/proc/self/status").read()
    peak_kb = int(next(line.split()[1] for line in status.splitlines() if line.startswith("VmHWM:")))
except (OSError, StopIteration):
    peak_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({"starts": len(table), "seconds": round(seconds, 2),
                  "run_steps": int(table.columns["iterations"].sum()),
                  "peak_memory_mb": round(peak_kb / 1024, 1),
                  "outcomes": {k: round(v, 4) for k, v in table.fractions().items()}}))
"""


def sweep_figures(quick: bool = False, mvtb_step_us: float | None = None) -> dict[str, Any]:
    """The ``sweep`` section (module docstring)."""
    import json
    import subprocess

    repeats = 1 if quick else 3
    steps = {runs: batched_step_seconds(runs, max(2, (20 if quick else 200) * 1000 // runs), repeats) * 1e6
             for runs in (1000, 10000)}
    exact = batched_step_seconds(1000, 5 if quick else 50, repeats, exact=True) * 1e6
    out: dict[str, Any] = {"run_step_us": {str(runs): round(us, 3) for runs, us in steps.items()},
                           "exact_run_step_us_1000": round(exact, 3)}
    if mvtb_step_us is not None:
        out["speedup_vs_mvtb"] = {str(runs): round(mvtb_step_us / us, 1) for runs, us in steps.items()}
        out["speedup_vs_mvtb_target"] = 100.0
    side = 30 if quick else 100
    done = subprocess.run([sys.executable, "-c", _BASIN, str(side)], capture_output=True, text=True, check=True)
    basin = json.loads(done.stdout)
    basin["run_step_us"] = round(basin["seconds"] / max(1, basin["run_steps"]) * 1e6, 3)
    out["basin"] = {"lesson": "ibvs-four-points", "grid": f"start.cMo[5] x start.cMo[2], {side} x {side}",
                    "max_iterations": 500, **basin, "target_seconds": 15.0, "target_memory_mb": 1024.0}
    return out


#: the issue's targets for a class on one server process (2 cores): 30 tabs playing the default lesson, each
#: receiving at least ``updates_per_s`` timeline updates and ``camera_images_per_s`` camera images per second
#: (median and minimum), its first update within ``first_update_s`` of Play, the run ending within
#: ``end_within`` of its nominal duration; 30 tabs on a gain each at least ``own_settings_updates_per_s``
CLASSROOM_TARGETS = {"target_updates_per_s_30_tabs": 10.0, "target_camera_images_per_s_30_tabs": 2.0,
                     "target_first_update_s": 0.5, "target_end_within": 0.10,
                     "target_own_settings_updates_per_s_30_tabs": 6.0}


def run_benchmarks(quick: bool = False, progress: Callable[[str], None] | None = None,
                   banners: IO[str] | None = None) -> dict[str, Any]:
    """All figures as one JSON-ready dict; ``quick`` cuts repetitions (a smoke test, not a measurement).

    ``progress(what)`` is told each section as it starts; the address boxes that viser prints when the
    app's servers start go to ``banners`` (None: nowhere; stdout carries the JSON only).
    """
    say = progress or (lambda what: None)
    scale = 10 if quick else 1
    say("the four-point IBVS step")
    step = ibvs_step_seconds(calls=max(200, 5000 // scale), repeats=3 if quick else 7)
    say("a 1000-iteration run")
    run_time, iterations = run_1000_seconds(repeats=1 if quick else 7)
    report: dict[str, Any] = {
        "ibvs_step_us": round(step * 1e6, 2),
        "ibvs_step_target_us": 40.0,
        "run_1000_ms": round(run_time * 1e3, 2),
        "run_1000_target_ms": 60.0,
        "run_1000_iterations": iterations,
        "loop_iteration_us": round(run_time / iterations * 1e6, 2),
    }
    say("a planned-reference step (the helix)")
    planned = planned_step_seconds(calls=200 if quick else 2000, repeats=1 if quick else 5)
    report["planned_step_us"] = round(planned * 1e6, 2)
    report["planned_step_over_ibvs_step"] = round(planned / step, 2)
    report["planned_step_target_ratio"] = 2.0
    say("robots: a 6-joint arm's step, the SCARA's dynamics")
    report["arm_step_us"] = round(arm_step_seconds(calls=200 if quick else 2000, repeats=1 if quick else 5) * 1e6, 2)
    report["arm_step_target_us"] = 100.0
    report["scara_dynamics"] = scara_dynamics_seconds(repeats=1 if quick else 5)
    say("the step of each feature family")
    report["family_steps"] = family_steps(calls=200 if quick else 1000, repeats=1 if quick else 5)
    report["family_step_target_ratio"] = 3.0
    say("rendering and measuring images")
    report["render_ms"] = {k: round(v, 2) for k, v in
                           render_figures(calls=5 if quick else 20, repeats=1 if quick else 5).items()}
    report["render_and_measure"] = {k: round(v, 3) for k, v in
                                    render_and_measure_figures(calls=5 if quick else 20,
                                                               repeats=1 if quick else 5).items()}
    measured = load_scenario(find_lesson("ibvs-on-measured-features"))
    started = time.perf_counter()
    run = simulate(measured)
    elapsed = time.perf_counter() - started
    report["measured_feature_run"] = {"lesson": "ibvs-on-measured-features", "iterations": run.iterations,
                                      "seconds": round(elapsed, 3), "simulated_seconds": round(run.time, 2),
                                      "faster_than_real_time": round(run.time / elapsed, 2)}
    say("every lesson")
    report["lesson_run_ms"] = lesson_run_ms(repeats=1 if quick else 3)
    say("the web app's frames")
    with contextlib.redirect_stdout(banners or io.StringIO()):  # viser's banners: stdout carries the JSON only
        report["app"] = app_frame_figures(frames=10 if quick else 40)
    report["app_frame_target_ms"] = 40.0
    say("a class on one server: 1, 10 and 30 tabs playing at once, then 30 on a gain each (frames counted where "
        "the tabs receive them)")
    from .app.load import classroom_figures, shared_frames_figures
    with contextlib.redirect_stdout(banners or io.StringIO()):
        report["classroom"] = classroom_figures((1, 10) if quick else (1, 10, 30, 30), seconds=3.0 if quick else 8.0,
                                                own_settings=() if quick else (30,))
        report["classroom"].update(CLASSROOM_TARGETS)
        if not quick:  # a whole playback, then the tabs closed: seconds that a smoke test does not need
            say("the frames 30 tabs share, and what is left when they close")
            report["shared_frames"] = shared_frames_figures(30)
    if quick:
        report["shared_frames"] = report["classroom_nginx"] = "skipped with --quick"
    else:
        say("a class behind nginx: 60 tabs on two vsdemo serve processes")
        from .app.proxy import nginx_binary, proxy_classroom_figures
        report["classroom_nginx"] = (proxy_classroom_figures(2, 60, 8.0) if nginx_binary() else
                                     "not measured: nginx is not installed (apt-get install -y nginx)")
        report["classroom_nginx_target_updates_per_s_60_tabs"] = 8.0
    if not quick:
        say("Machine Vision Toolbox's IBVS step, if installed")
    mvtb = None if quick else mvtb_step_seconds()
    if mvtb is None:
        report["mvtb"] = "not measured: install machinevision-toolbox-python (pip install -e '.[bench]')" \
            if not quick else "skipped with --quick"
    else:
        report.update({k: round(v, 2) if isinstance(v, float) else v for k, v in mvtb.items()})
        report["speedup_vs_mvtb"] = round(mvtb["mvtb_step_us"] / (step * 1e6), 2)
    say("batched sweeps: the run-step, a 10,000-start basin")
    report["sweep"] = sweep_figures(quick, mvtb_step_us=None if mvtb is None else mvtb["mvtb_step_us"])
    report["machine"] = {"python": platform.python_version(), "numpy": np.__version__,
                         "processor": platform.machine(), "cpus": os.cpu_count(), "quick": quick}
    return report
