"""Every number a lesson's text or "What to observe" list quotes is on the lesson's page.

A quoted number is a number with a unit (iterations, mm, cm, m, °, rad, %, s, ms, px, m/s, rad/s, /s, N m) or a decimal
number without one (a ||e||, a ratio); integers without a unit are counts and indices ("4 points", "class 4",
"course 001") and are left out. Each is found in one of:

- the **readout** ("Figures of the run", ``vsdemo.sim.figures.readout``) of the lesson's own run, of one of its
  variants (the Variant box) or of a run the text makes with Compare or a Setup widget (``PAGE_RUNS``, the
  page's control named), at the precision quoted: "876 mm" is found in "875.9 mm";
- the **two-view readout** under the camera image of a lesson that shows two views ([lesson] show:
  "epipolar", "triangulation", "homography"), at every 50th iteration and the last of each run: the core's
  ``readout`` of ``views.epipolar_view``, ``views.triangulation_view``, ``views.homography_candidates``, which
  the page prints as the frame plays;
- the **Basin tab** of a lesson whose map opens with it ([lesson.basin]): the share of each outcome, the
  spans of a one-axis map where each outcome lies (``SweepTable.ranges``) and the ranges of its axes, as the
  tab's legend prints them, for the lesson's run and each variant (picked in the
  Variant box, the tab's "Run the sweep" maps it);
- the lesson's **settings**, the numbers of its scenario (which the Setup folder and the scenario file show):
  "a 0.09 m square", "dt = 0.04 s";
- ``NOT_YET_ON_SCREEN``: what the page does not show yet, lesson by lesson (issue 23's open work: figures of
  runs the text describes but no variant makes, and figures the readout does not compute). The list can only
  shrink: a listed number that the page shows fails the test, so that it leaves the list.
"""

from __future__ import annotations

import math
import re
from collections import Counter
from functools import cache
from pathlib import Path

import numpy as np
import pytest

import vsdemo
from vsdemo.lessons import load_lesson
from vsdemo.sim.figures import Figure, readout

LESSONS = sorted(p.stem for p in (Path(__file__).resolve().parent.parent / "lessons").glob("*.toml"))

#: a number, then perhaps its unit
QUOTE = re.compile(r"(?<![\w.])([-+−]?\d+(?:\.\d+)?(?:e[-−]?\d+)?)\s*"
                   r"(iterations|mm|cm|m/s|m|°|deg|%|ms|s|px|N m|rad/s|rad|/s)?(?![\w/])")
#: a quoted unit -> (the readout's unit it compares with, the factor from the quoted unit to that unit)
UNITS = {"mm": ("m", 1e-3), "cm": ("m", 1e-2), "m": ("m", 1.0), "°": ("°", 1.0), "deg": ("°", 1.0),
         "rad": ("°", 180 / math.pi), "%": ("%", 1.0), "s": ("s", 1.0), "ms": ("s", 1e-3), "px": ("px", 1.0),
         "iterations": ("iterations", 1.0), "m/s": ("m/s", 1.0), "rad/s": ("rad/s", 1.0), "/s": ("/s", 1.0), "N m": ("N m", 1.0), "": ("", 1.0)}
#: the units of the figures a number quoted without a unit may be ("fx = 789.2": pixels)
UNITLESS_MATCHES = ("", "px", "iterations")
#: a readout's unit -> the unit quotes compare with, and the factor to it
SHOWN = {"mm": ("m", 1e-3)}


def quotes(text: str) -> list[tuple[str, str]]:
    """The quoted numbers of a text, as (number, unit), in order."""
    out = []
    for match in QUOTE.finditer(text):
        number, unit = match.group(1).replace("−", "-"), match.group(2) or ""
        if unit or "." in number or "e" in number:
            out.append((number, unit))
    return out


def decimals(number: str) -> int:
    """The decimals of a written number, its exponent counted: "0.09" 2, "8e-7" 7, "9.617e-06" 9, "876" 0."""
    mantissa, _, exponent = number.lower().partition("e")
    return (len(mantissa.split(".")[1]) if "." in mantissa else 0) - int(exponent or 0)


def agrees(number: str, unit: str, value: float, value_unit: str) -> bool:
    """Does ``value`` (in ``value_unit``) read as the quoted ``number unit`` at the precision quoted?"""
    quoted_unit, factor = UNITS[unit]
    if quoted_unit != value_unit and (unit or value_unit not in UNITLESS_MATCHES):
        return False  # a number quoted without a unit is a ratio, a norm, a count or a pixel coordinate
    v, q = value / factor, float(number)
    if not math.isfinite(v):
        return False
    if "e" in number.lower():  # 8e-7: the same order and leading digit
        return q != 0 and abs(v - q) <= 0.5 * 10 ** math.floor(math.log10(abs(q)))
    return round(v, decimals(number)) == q or round(-v, decimals(number)) == q


def on_screen(figure: Figure, number: str, unit: str) -> bool:
    """Does the figure show the quoted number: its value agrees at the precision quoted, and its text shows at
    least that precision (a figure shown as "2.155" shows the quoted "2.16" of its value 2.1555)."""
    if figure.text == "undefined":
        return False
    value_unit, factor = SHOWN.get(figure.unit, (figure.unit, 1.0))
    if not agrees(number, unit, figure.shown * factor, value_unit):
        return False
    resolution = 10.0 ** -decimals(figure.text.split(" ")[0]) * factor
    return resolution <= 10.0 ** -decimals(number) * UNITS[unit][1] * (1 + 1e-9)


def settings_numbers(raw: dict, key: str = "") -> list[tuple[str, float]]:
    """(key, value) of every number of a scenario's tables but [lesson]; angles in degrees as they are, and
    radians also in degrees (a pose's "rpy" in rad)."""
    out = []
    for k, v in raw.items():
        full = f"{key}.{k}" if key else str(k)
        if full == "lesson":
            continue
        if isinstance(v, dict):
            out += settings_numbers(v, full)
        elif isinstance(v, (list, tuple)):
            out += settings_numbers({str(i): x for i, x in enumerate(v)}, full)
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            out.append((full, float(v)))
    return out


#: the runs a lesson's text quotes that the page makes with Compare's "Second run" or a Setup widget rather than
#: a variant (the page's control named with each): their readout is on the page once picked
RIG_ERROR_TWICE = {"calibration.left_misalignment_deg": [1.0, -1.0, 2.0], "calibration.right_misalignment_deg":
                   [-1.0, 1.0, -1.0], "calibration.left_focal_scale": [1.06, 0.94],
                   "calibration.right_focal_scale": [0.94, 1.06], "calibration.baseline_error": 0.006}
PAGE_RUNS: dict[str, list[tuple[str, dict]]] = {
    "stereo-seven-laws": [(f"Second run: law {law}", {"control.law": law}) for law in (
        "stereo_2d_point", "point_3d", "linearized_2d_point_z", "point_2d_z_end_effector", "point_2d_z_camera",
        "point_2d_z_direct")] + [("Setup: Rig error x = 2", RIG_ERROR_TWICE), ("Setup: Rig error x = 0", {"calibration": None}),
                                 ("Setup: law 1, L+ of the stereo law plain",
                                  {"control.law": "stereo_2d_point", "control.inverse": "plain"})],
    "rotation-180": [("Setup: L-hat desired L(s*)", {"control.interaction": "desired"})],
}


@cache
def lesson_runs(name: str) -> tuple:
    scenario = load_lesson(name)
    runs = [scenario] + [scenario.variant(v) for v, (_, changes) in scenario.lesson.variants.items() if changes]
    runs += [scenario.with_overrides(overrides) for _, overrides in PAGE_RUNS.get(name, [])]
    return scenario, tuple(runs), tuple(vsdemo.simulate(s) for s in runs)


#: the two-view readouts are read at every this many iterations (and at the last)
TWO_VIEW_EVERY = 50


@cache
def two_view_numbers(name: str) -> tuple[tuple[str, str, str], ...]:
    """(number, unit, where) of every number the lesson's two-view readouts print over its runs."""
    from vsdemo import views

    _, scenarios, results = lesson_runs(name)
    out = []
    for scenario, result in zip(scenarios, results):
        shown = scenario.lesson.show
        points = scenario.target.build().points
        for k in sorted({*range(0, result.iterations + 1, TWO_VIEW_EVERY), result.iterations}):
            texts = []
            if "epipolar" in shown:
                texts.append(views.epipolar_view(scenario.camera, scenario.cdMo, scenario.camera, result.cMo[k],
                                                 points).readout)
            if "triangulation" in shown:
                texts.append(views.triangulation_view(scenario.camera, scenario.cdMo, result.cMo[k], points).readout)
            if "homography" in shown:
                texts.append(views.homography_candidates(scenario.camera, scenario.cdMo, result.cMo[k],
                                                         points).readout)
            out += [(number, unit, f"two-view readout at iteration {k}") for text in texts
                    for number, unit in quotes(text)]
    return tuple(out)


@cache
def basin_numbers(name: str) -> tuple[tuple[str, str, str], ...]:
    """(number, unit, where) of what the Basin tab's legend prints for the lesson's map (its run and variants)."""
    from vsdemo import sweep

    lesson, scenarios, _ = lesson_runs(name)
    basin = lesson.lesson.basin
    if basin is None or not basin.open:
        return ()
    out = []
    for scenario in scenarios:
        swept = scenario.with_overrides(basin.overrides) if basin.overrides else scenario
        plan = sweep.plan_sweep(swept, sweep.lesson_axes(lesson))
        table = sweep.run_sweep(plan)
        out += [(f"{100 * v:.1f}", "%", f"Basin tab: {k}") for k, v in table.fractions().items()]
        angle = plan.axes[0].key in ("start.cMo[3]", "start.cMo[4]", "start.cMo[5]")
        out += [(f"{value:g}", "°" if angle else "m", f"Basin tab: {k} from {lo:g} to {hi:g}")
                for k, spans in table.ranges().items() for lo, hi in spans for value in (lo, hi)]
        for axis in plan.axes:
            unit = "°" if axis.key in ("start.cMo[3]", "start.cMo[4]", "start.cMo[5]") else "m"
            out += [(f"{axis.start:g}", unit, f"Basin tab: {axis.words}"), (f"{axis.stop:g}", unit,
                                                                             f"Basin tab: {axis.words}")]
    return tuple(out)


def printed(number: str, unit: str, shown: str, shown_unit: str) -> bool:
    """Does a number printed as ``shown shown_unit`` read as the quoted ``number unit`` (at its precision)?"""
    if shown_unit not in UNITS or (unit and UNITS[shown_unit][0] != UNITS[unit][0]):
        return False
    value = float(shown) * UNITS[shown_unit][1]
    quoted_unit = UNITS[unit][0] if unit else UNITS[shown_unit][0]
    resolution = 10.0 ** -decimals(shown) * UNITS[shown_unit][1]
    return agrees(number, unit, value, quoted_unit) and resolution <= 10.0 ** -decimals(number) * UNITS[unit][1] * (
        1 + 1e-9)


def where_found(name: str, number: str, unit: str) -> str | None:
    _, scenarios, results = lesson_runs(name)
    for result in results:
        for figure in readout(result):
            if on_screen(figure, number, unit):
                return f"readout: {figure.name} = {figure.text}"
    for shown, shown_unit, where in two_view_numbers(name) + basin_numbers(name):
        if printed(number, unit, shown, shown_unit):
            return f"{where}: {shown} {shown_unit}"
    for scenario in scenarios:
        for key, value in settings_numbers(scenario.raw):
            for value_unit in ("m", "°", "", "s", "px", "iterations", "m/s", "rad/s", "/s"):
                if (unit == "" or UNITS[unit][0] == value_unit) and agrees(number, unit, value, value_unit):
                    return f"setting: {key} = {value:g}"
            if unit in ("°", "deg") and agrees(number, unit, math.degrees(value), "°"):  # a pose's rpy in rad
                return f"setting: {key} = {value:g} rad"
    return None


#: the quoted numbers the page does not show yet, per lesson, with why (issue 23)
NOT_YET_ON_SCREEN: dict[str, list[tuple[str, str]]] = {
    # joint angles of the runs the text compares, at the limit hit
    "arm-joint-limits": [('166.1', '°'), ('178', '°')],
    # the learned estimate's test motions and its distance to L(s*)+
    "broyden": [('1', 'cm'), ('2', '%')],
    # the calibration's estimates and reprojection errors
    "calibration": [('0.02', ''), ('14', 'mm'), ('0.6', 'm'), ('20', '°'), ('45', '°'), ('0.3', 'px'), ('1e-4', 'px')],
    # the ellipse's moments
    "ellipse-circle": [('4.2e4', '')],
    # the two-view figures (the two-view readout, per frame)
    "epipolar-geometry": [('1e-17', ''), ('1e-13', '')],
    # the stability bound the text derives
    "eye-to-hand": [('90', '°')],
    # a ratio the text derives
    "gaze-tracking": [('1.4', '')],
    # the paper's poses (RPY, rad) and figures, the depth estimate's history
    "helical-path-planning": [('-0.8', ''), ('-0.16', ''), ('0.62', ''), ('-1.97', ''), ('0.52', ''), ('-1.2', ''), ('0.8', ''), ('-0.65', ''), ('-0.55', ''), ('90', '°'), ('-0.75', ''), ('1.5', ''), ('0.4', 'mm'), ('0.17', 'mm'), ('100', 'iterations'), ('1.7', 's'), ('8e-7', 'm')],
    # the two-view figures (the two-view readout, per frame)
    "homography-decomposition": [('1e-13', ''), ('0.2805', ''), ('0.0893', ''), ('0.3618', '')],
    # the homography's figures and the runs of other settings
    "hybrid-homography": [('1e-9', ''), ('0.7', 'px'), ('130', 'px'), ('50', 'm'), ('900', 'iterations'), ('1.02', '')],
    # the text's analytic prediction (e^(-lambda dt), the iterations it predicts)
    "ibvs-four-points": [('418.4', '')],
    # the image processing tab's measurements
    "image-processing-chain": [('0.65', '%'), ('20885', 'px'), ('-27.51', '°'), ('0.001', '°')],
    # the search and the sweeps (the Basin tab's map)
    "local-minimum": [('15', '°'), ('1.5', 'm'), ('70', '°'), ('98.8', '%'), ('24', '°'), ('76', '°')],
    # the omnidirectional camera's field of view
    "omnidirectional-camera": [('66', '°'), ('81', '°'), ('47', '°')],
    # the pan-tilt head's figures
    "pan-tilt": [('4.7', '%'), ('254.4', '')],
    # the twists and the distance of the runs the text compares
    "polar-points": [('179.99', '°')],
    # the sweep's ranges and shares (the Basin tab's map)
    "rotation-180": [('90', '°'), ('60', '°')],
    # the notes' feature values, the loop's periods, the other schemes' image paths
    "scara-four-schemes": [('-0.1667', ''), ('0.1667', ''), ('-0.0833', ''), ('0.0223', ''), ('1', 'ms'), ('1', 'ms'), ('1', 'mm'), ('32', '%'), ('30', '%'), ('60', '%'), ('30', '%')],
    # the stereo study's figures per law
    "stereo-seven-laws": [('5', 'rad/s'), ('3', '%'), ('0.005', '')],
    # the analytic rate de/dt and the noise study's statistics
    "tracking-moving-target": [('0.0667', '/s'), ('0.022', '/s'), ('0.0043', '/s'), ('5.1', '')],
    # the planned trajectory's figures
    "trajectory-following": [('4', 's'), ('2.9e-5', ''), ('0.30', 'm'), ('6', 's')],
    # the triangulation's errors (the two-view readout, per frame)
    "triangulation": [('1e-15', 'm'), ('2.6', 'mm'), ('8.8', 'mm')],
}


@pytest.mark.parametrize("name", LESSONS)
def test_every_number_the_lesson_quotes_is_on_its_page(name):
    scenario = load_lesson(name)
    text = scenario.lesson.text + "\n" + "\n".join(scenario.lesson.observe)
    listed = Counter(NOT_YET_ON_SCREEN.get(name, []))
    missing, stale = [], []
    for number, unit in quotes(text):
        found = where_found(name, number, unit)
        if found is None and listed[(number, unit)] == 0:
            missing.append(f"{number} {unit}".strip())
        elif found is not None and (number, unit) in listed:
            stale.append(f"{number} {unit}: {found}")
    assert not missing, f"{name}: quoted but not on the page: {missing}"
    assert not stale, f"{name}: on the page now, take these out of NOT_YET_ON_SCREEN: {stale}"


def test_the_quote_reader_reads_numbers_units_and_leaves_counts_out():
    text = ("after 25 s it is still 876 mm and 56.4° from the goal with ‖e‖ = 0.0041; the 4 points of course "
            "001 converge after 419\niterations; 8e-7 m at the end, −1.5 m, 5 cm/s, 12 %")
    assert quotes(text) == [("25", "s"), ("876", "mm"), ("56.4", "°"), ("0.0041", ""), ("419", "iterations"),
                            ("8e-7", "m"), ("-1.5", "m"), ("12", "%")]
    assert agrees("876", "mm", 0.8759, "m") and not agrees("876", "mm", 0.8749, "m")
    assert agrees("0.09", "mm", 0.09241e-3, "m") and not agrees("0.09", "m", 0.09241e-3, "m")
    assert agrees("100.2", "°", 100.18, "°") and agrees("1.57", "rad", 90.0, "°") and not agrees("56.4", "mm", 56.4, "°")
    assert agrees("8e-7", "m", 7.6e-7, "m") and not agrees("8e-7", "m", 8e-6, "m")
    assert decimals("0.09") == 2 and decimals("8e-7") == 7 and decimals("9.617e-06") == 9 and decimals("876") == 0
    assert on_screen(Figure("f", 2.15546, ""), "2.16", "") and not on_screen(Figure("f", 2.15546, ""), "2.1555", "")
    assert on_screen(Figure("f", 0.8759, "mm"), "876", "mm") and on_screen(Figure("f", 0.8759, "mm"), "0.876", "m")


def test_the_issues_examples_are_in_the_readout():
    """What the teacher's walk found missing: the helix's plain IBVS 876 mm and 56.4°, the planned run's 0.09 mm,
    the arm's 8.0°, the virtual link's 4.9° tilt, the SCARA table's path lengths, straightness and torques."""
    for name, number, unit in [("helical-path-planning", "876", "mm"), ("helical-path-planning", "56.4", "°"),
                               ("helical-path-planning", "0.09", "mm"), ("arm-joint-limits", "8.0", "°"),
                               ("virtual-links", "4.9", "°"), ("scara-four-schemes", "0.419", "m"),
                               ("scara-four-schemes", "71.5", "%"), ("scara-four-schemes", "5.9", "%"),
                               ("scara-four-schemes", "135", "N m"), ("scara-four-schemes", "10.16", "s")]:
        found = where_found(name, number, unit)
        assert found is not None and found.startswith("readout"), (name, number, unit, found)


def test_the_readout_says_what_the_result_says():
    """The readout's figures against the Result's own numbers, computed here without vsdemo.sim.figures."""
    result = vsdemo.simulate(load_lesson("ibvs-four-points"))
    figures = {f.name: f for f in readout(result)}
    assert figures["iterations"].text == "419 iterations" and figures["time"].text == "16.76 s"
    translation, rotation = result.final_pose_error
    assert figures["end: camera's distance from the goal"].value == pytest.approx(translation)
    assert figures["end: camera's distance from the goal"].unit == "mm"
    assert figures["end: camera's rotation from the goal"].value == pytest.approx(rotation)
    path = result.camera_path
    length = sum(math.dist(a, b) for a, b in zip(path[:-1], path[1:]))
    assert figures["camera path length"].value == pytest.approx(length)
    goal_origin = [0.0, 0.0, -0.75]  # the goal camera 0.75 m in front of the square, in the target's frame
    assert figures["start: camera's distance from the goal"].value == pytest.approx(math.dist(path[0], goal_origin))
    speeds = [math.hypot(*v) for v in result.velocity]
    assert figures["largest ||v|| (the camera twist's norm)"].value == pytest.approx(max(speeds))
    assert figures["cond(L-hat) at the start"].value == pytest.approx(float(result.condition[0]))
    tolerance = result.scenario.control.tolerance
    assert figures[f"||e|| below {tolerance:g} from iteration"].value == result.iterations  # it stops on the first
    assert not any(f.group in ("tracking", "robot", "planning") for f in figures.values())


def test_the_readout_of_a_robot_and_of_a_tracking_run():
    scara = vsdemo.simulate(load_lesson("scara-four-schemes").variant("C"))
    figures = {f.name: f for f in readout(scara)}
    torques = abs(scara.command).max(axis=0)
    assert figures["peak torque of joint2"].value == pytest.approx(torques[1]) and figures["peak torque of joint2"].unit == "N m"
    assert figures["peak torque of joint3"].unit == "N"  # the prismatic joint
    assert figures["peak torque (largest joint)"].value == pytest.approx(max(torques[[0, 1, 3]]))
    assert figures["final joint3"].unit == "m" and figures["final joint1"].unit == "°"
    tracking = vsdemo.simulate(load_lesson("tracking-moving-target"))
    steady = {f.name: f for f in readout(tracking) if f.group == "tracking"}
    window = len(tracking.error_norm) // 10
    mean = steady[f"steady ||e|| (mean of the last {window} iterations)"]
    assert mean.value == pytest.approx(float(tracking.error_norm[-window:].mean())) and mean.text == "0.1333"


def test_figure_texts_keep_the_digits_a_lesson_quotes():
    assert Figure("t", 10.2, "s").text == "10.20 s" and Figure("k", 419, "iterations").text == "419 iterations"
    assert Figure("d", 0.0912, "mm").text == "91.20 mm" and Figure("d", 0.8759, "m").text == "0.8759 m"
    assert Figure("q", 160.99964, "°").text == "161.0 °" and Figure("q", 60.0, "°").text == "60.00 °"
    assert Figure("r", 0.3222, "%").text == "32.22 %" and Figure("e", 9.617e-6).text == "9.617e-06"
    assert Figure("x", math.nan, "m").text == "undefined"


def test_the_readout_of_the_stereo_study_is_its_figures():
    result = vsdemo.simulate(load_lesson("stereo-seven-laws"))
    figures = {f.name: f for f in readout(result)}
    study = result.sections["stereo"]
    assert figures["|ωz|, mean of the last 50 positioning steps"].value == study["omega_z_positioning"]
    assert figures["image error at the end of the positioning"].unit == "px"
    turned = abs(sum(result.velocity[:, 5]) * result.dt)  # the simplified law keeps turning: 73 degrees
    assert figures["turned about the optical axis over the run"].value == pytest.approx(math.degrees(turned))


def test_the_calibration_lessons_readout_is_its_study_computed_again_here():
    import cv2

    from vsdemo.vision.calibration import calibrate, synthetic_views

    scenario = load_lesson("calibration")
    figures = {f.name: f for f in readout(vsdemo.simulate(scenario))}
    camera = scenario.camera
    objects, images, _ = synthetic_views(camera.K, [-0.1, 0.02], (640, 480), (18, 13), 0.014, 10, 0.3, 0)
    result = calibrate(objects, images, (640, 480))
    assert figures["closed form, 10 views: fx"].value == pytest.approx(result.closed_form.K[0, 0])
    assert figures["refined, 10 views: fy"].value == pytest.approx(result.K[1, 1])
    assert figures["refined: RMS reprojection residual"].value == pytest.approx(result.rms)
    _, K, _, _, _ = cv2.calibrateCamera([o.astype(np.float32) for o in objects],
                                        [i.astype(np.float32).reshape(-1, 1, 2) for i in images], (640, 480),
                                        None, None, flags=cv2.CALIB_ZERO_TANGENT_DIST | cv2.CALIB_FIX_K3)
    assert figures["refined against OpenCV's calibrateCamera, largest difference"].value == pytest.approx(
        np.abs(K - result.K).max())
    focal = max(abs(result.K[0, 0] - 800.0) / 800.0, abs(result.K[1, 1] - 790.0) / 790.0)
    assert figures["refined, 10 views: focal length error"].value == pytest.approx(focal)
    # a lesson that does not ask for the study has none of it
    assert not any(f.group == "calibration" for f in readout(vsdemo.simulate(load_lesson("ibvs-four-points"))))
