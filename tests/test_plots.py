"""The plots: what they show comes from ``vsdemo.views.plots`` (ranges with real ticks, units, names, the
normalised error of a comparison of different features), and the app's ``Plots`` draws it for 1 to 4 runs.

The app part runs a bare viser server (no browser, no session): ``Plots.show_runs`` then ``show_until``
and the handles' options and data are read back.
"""

from __future__ import annotations

import math
import re
import socket

import numpy as np
import pytest

import vsdemo
from vsdemo.features.registry import FEATURE_TYPES
from vsdemo.lessons import catalogue, load_lesson
from vsdemo.scenario import STEREO_FEATURES, ScenarioError, load_scenario
from vsdemo.views.plots import (LOG_FLOOR, MAX_TICKS, ROTATION_FLOOR, TRANSLATION_FLOOR, AxisTicks,
                                condition_plot, error_plot, error_unit, estimate_plot, feature_error_plot,
                                feature_name, linear_ticks, log_ticks, twist_plots)

INTERNAL_NAMES = re.compile(r"\b(" + "|".join(n for n in (*FEATURE_TYPES, *STEREO_FEATURES) if "_" in n) + r")\b")


def short(name: str, iterations: int = 60, **overrides):  # type: ignore[no-untyped-def]
    """A lesson cut to ``iterations``, with ``overrides`` (dotted keys)."""
    return load_lesson(name).with_overrides({"control.max_iterations": iterations, **overrides})


def assert_readable(ticks: AxisTicks) -> None:
    """At least three ticks, at most MAX_TICKS, inside the range, increasing, with distinct labels."""
    assert 3 <= len(ticks.ticks) <= MAX_TICKS, ticks
    assert len(ticks.labels) == len(ticks.ticks) == len(set(ticks.labels)), ticks
    assert ticks.low < ticks.high
    slack = 1e-9 * (ticks.high - ticks.low)
    assert all(ticks.low - slack <= t <= ticks.high + slack for t in ticks.ticks)
    assert list(ticks.ticks) == sorted(ticks.ticks)


# ---------------------------------------------------------------------------------------------- ticks


@pytest.mark.parametrize("values, floor", [
    (np.zeros(10), 0.01), (np.array([1e-14, -3e-15]), 1.0), (np.array([-0.12, 0.31]), 0.01),
    (np.array([0.0, 3.7]), 1.0), (np.array([-250.0, 12.0]), 1.0), (np.array([2e-5, 7e-4]), 1e-6),
    (np.array([0.0, 0.0101]), 0.01), (np.array([np.nan, 0.5, np.inf]), 0.01)])
def test_a_linear_axis_holds_zero_and_its_values_with_at_least_three_labelled_ticks(values, floor):
    ticks = linear_ticks(values, floor)
    assert_readable(ticks)
    finite = values[np.isfinite(values)]
    assert ticks.low <= min(finite.min(), 0.0) and ticks.high >= max(finite.max(), 0.0)
    assert "0" in ticks.labels
    assert ticks.high - ticks.low <= 4 * max(np.ptp(np.append(finite, 0.0)), floor)  # not a range far too wide


def test_linear_tick_labels_are_the_tick_values():
    for values in (np.array([-62.0, 21.0]), np.array([0.0, 1000.0]), np.array([-0.013, 0.002]),
                   np.array([3e-4, -1e-4]), np.array([0.0, 250.0])):
        ticks = linear_ticks(values, 1e-6)
        assert [float(label) for label in ticks.labels] == pytest.approx(list(ticks.ticks), abs=1e-12), ticks


def test_a_velocity_that_is_zero_gets_a_symmetric_range_of_its_floor_not_a_lone_zero():
    ticks = linear_ticks(np.full(50, 1e-17), TRANSLATION_FLOOR)
    assert (ticks.low, ticks.high) == (-TRANSLATION_FLOOR, TRANSLATION_FLOOR)
    assert ticks.labels == ("-0.01", "-0.005", "0", "0.005", "0.01")


def test_a_log_axis_is_clipped_at_a_millionth_of_its_peak_and_labels_at_most_five_decades():
    converging = 300.0 * np.exp(-np.linspace(0, 25, 400))  # 300 px down to 4e-9 px: 11 decades of data
    ticks = log_ticks(converging)
    assert_readable(ticks)
    assert ticks.log and ticks.high == 1e3 and ticks.low >= 300.0 * LOG_FLOOR / 10
    assert len(ticks.ticks) <= MAX_TICKS
    assert ticks.labels[-1] == "10³"


def test_a_log_axis_of_one_decade_is_ticked_1_2_5_and_of_a_few_decades_at_each():
    assert log_ticks(np.array([102.0, 130.0])).labels == ("100", "200", "500", "1000")
    assert log_ticks(np.array([3e-6, 8e-6])).labels == ("10⁻⁶", "2·10⁻⁶", "5·10⁻⁶", "10⁻⁵")
    assert log_ticks(np.array([0.5, 2e-4])).labels == ("10⁻⁴", "10⁻³", "10⁻²", "10⁻¹", "1")
    assert_readable(log_ticks(np.array([np.nan, 0.0, -1.0])))  # nothing to draw: still an axis


# ---------------------------------------------------------------------------------------------- names and units


def test_every_feature_type_has_a_human_name_and_an_error_names_its_units():
    for name in (*FEATURE_TYPES, *STEREO_FEATURES, "pbvs", "2.5d"):
        assert not INTERNAL_NAMES.search(feature_name(name)), name
    assert error_unit(("px", "px")) == "px" and error_unit(("m",) * 3) == "m" and \
        error_unit(("m",) * 3 + ("rad",) * 3) == "m, rad" and error_unit(("", "rad") * 2) == "unitless, rad"
    assert feature_name("points_pixels") == FEATURE_TYPES["points_pixels"].label


def test_no_plot_of_any_lesson_shows_an_internal_name_and_every_axis_has_a_unit_and_three_ticks():
    for entry in catalogue():
        scenario = load_scenario(entry.path)
        try:  # a short run is enough for the names and units (a lesson whose planning or secondary task
            scenario = scenario.with_overrides({"control.max_iterations": 80})  # needs more runs whole)
        except ScenarioError:
            pass
        result = vsdemo.simulate(scenario)
        plots = [error_plot([result], ["run"]), feature_error_plot([result], ["run"]),
                 condition_plot([result], ["run"])]
        if result.command.ndim == 2 and result.command.shape[1] == 6:
            plots.extend(twist_plots([result], ["run"]))
        for plot in plots:
            assert not INTERNAL_NAMES.search(plot.title), (entry.path.name, plot.title)
            units = r"m/s|rad/s|px|m|m, rad|m, unitless, rad|unitless|unitless, rad"
            assert re.search(rf"\(({units})\)$", plot.axis_label), (
                entry.path.name, plot.axis_label)
            assert_readable(plot.ticks)


def test_pixel_features_say_px_and_their_error_plot_spans_a_sensible_number_of_decades():
    result = vsdemo.simulate(load_lesson("ibvs-four-points").with_overrides({"features.type": "points_pixels",
                                                                            "control.tolerance": 1e-6}))
    assert result.converged and result.error_norm[0] / result.error_norm[-1] > 1e7  # 8 decades of data
    error, features = error_plot([result], ["IBVS"]), feature_error_plot([result], ["IBVS"])
    assert error.axis_label == "||e|| (px)" and "px" in error.title
    assert features.axis_label == "s - s* (px)" and FEATURE_TYPES["points_pixels"].label in features.title
    decades = math.log10(error.ticks.high / error.ticks.low)
    assert decades <= 8 and len(error.ticks.ticks) <= MAX_TICKS


def test_the_stereo_feature_plot_is_named_in_words():
    result = vsdemo.simulate(load_lesson("stereo-seven-laws"))
    assert result.scenario.features == "stereo_point"
    plot = feature_error_plot([result], ["law 1"])
    assert "stereo_point" not in plot.title and "stereo point u, v" in plot.title
    assert plot.axis_label == "s - s* (px)"


# ---------------------------------------------------------------------------------------------- comparisons


def test_runs_of_different_features_compare_their_errors_relative_to_their_start():
    pbvs = vsdemo.simulate(short("pbvs-vs-ibvs", 200))
    ibvs = vsdemo.simulate(short("pbvs-vs-ibvs", 200, **{"control.law": "ibvs", "features.type": "points"}))
    assert pbvs.scenario.features != ibvs.scenario.features
    plot = error_plot([pbvs, ibvs], ["PBVS", "IBVS"])
    assert plot.axis_label == "||e||/||e₀|| (unitless)" and "||e(t)|| / ||e(0)||" in plot.title
    for curve, run in zip(plot.curves, (pbvs, ibvs)):
        np.testing.assert_allclose(curve, run.error_norm / run.error_norm[0])
    assert plot.names == ("① PBVS", "② IBVS")
    assert_readable(plot.ticks)


def test_runs_of_the_same_features_compare_their_errors_in_their_unit():
    first = vsdemo.simulate(short("ibvs-four-points", 100))
    second = vsdemo.simulate(short("ibvs-four-points", 100, **{"control.gain": 1.0}))
    plot = error_plot([first, second], ["λ = 0.5", "λ = 1"])
    assert plot.axis_label == "||e|| (unitless)"
    np.testing.assert_allclose(plot.curves[1], second.error_norm)


def test_four_runs_give_two_twist_plots_in_m_per_s_and_rad_per_s_with_three_curves_each():
    gains = (0.3, 0.5, 1.0, 2.0)
    results = [vsdemo.simulate(short("ibvs-four-points", 50, **{"control.gain": g})) for g in gains]
    translation, rotation = twist_plots(results, [f"λ = {g}" for g in gains])
    assert translation.axis_label == "v (m/s)" and rotation.axis_label == "ω (rad/s)"
    assert "x solid, y dashed, z dotted" in translation.title
    assert len(translation.curves) == len(rotation.curves) == 12
    assert translation.runs == tuple(r for r in range(4) for _ in range(3))
    assert translation.components == (0, 1, 2) * 4
    assert translation.names[:4] == ("vx ①", "vy ①", "vz ①", "vx ②")
    np.testing.assert_allclose(rotation.curves[5], results[1].command[:, 5])
    np.testing.assert_allclose(translation.curves[9], results[3].command[:, 0])
    top = max(np.abs(results[3].command[:, :3]).max(), TRANSLATION_FLOOR)
    assert translation.ticks.high >= top and translation.ticks.high <= 2.5 * top
    assert_readable(translation.ticks) and assert_readable(rotation.ticks)


def test_a_pure_translation_has_a_rotation_plot_of_its_floor():
    result = vsdemo.simulate(short("ibvs-four-points", 40, **{"start.cMo": [0.1, 0.05, 1.0, 0.0, 0.0, 0.0]}))
    assert np.abs(result.command[:, 3:]).max() < 1e-8
    _, rotation = twist_plots([result], ["IBVS"])
    assert (rotation.ticks.low, rotation.ticks.high) == (-ROTATION_FLOOR, ROTATION_FLOOR)
    assert rotation.names == ("ωx", "ωy", "ωz")


def test_the_condition_plot_is_the_recorded_condition_number():
    result = vsdemo.simulate(short("ibvs-four-points", 80))
    plot = condition_plot([result], ["IBVS"])
    np.testing.assert_array_equal(plot.curves[0], result.condition)
    assert plot.title.startswith("Condition number cond(L-hat)") and plot.axis_label == "cond (unitless)"
    assert plot.ticks.log and plot.ticks.low <= np.nanmin(result.condition) <= np.nanmax(result.condition) <= \
        plot.ticks.high
    robot = vsdemo.simulate(short("scara-four-schemes", 30))
    assert "L-hat J" in condition_plot([robot], ["SCARA"]).title
    assert estimate_plot([result], ["IBVS"]) is None


# ---------------------------------------------------------------------------------------------- the app's Plots


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def plots():
    import viser

    from vsdemo.app.plots import Plots

    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    try:
        yield Plots(server.gui)
    finally:
        server.stop()


def y_axis(plot) -> dict:  # type: ignore[no-untyped-def]
    return plot.axes[1]


@pytest.mark.parametrize("n_runs", [1, 2, 3, 4])
def test_the_app_plots_one_to_four_runs_each_in_its_colour(plots, n_runs):
    from vsdemo.app import palette
    from vsdemo.app.plots import GAP

    lengths = (40, 60, 25, 50)[:n_runs]
    results = [vsdemo.simulate(short("ibvs-four-points", n, **{"control.gain": 0.5 + 0.25 * r}))
               for r, n in enumerate(lengths)]
    labels = [f"run {r}" for r in range(n_runs)]
    plots.show_runs(results, labels)
    plots.show_until(max(lengths))
    assert plots.rotation.visible and plots.condition.visible
    for plot, count in ((plots.error, n_runs), (plots.condition, n_runs), (plots.velocity, 3 * n_runs),
                        (plots.rotation, 3 * n_runs)):
        assert len(plot.series) == 1 + count and len(plot.data) == 1 + count
        assert 3 <= len(y_axis(plot)["splits"]) == len(y_axis(plot)["values"])
        assert "(" in y_axis(plot)["label"]  # the unit
    strokes = [s["stroke"] for s in plots.error.series[1:]]
    assert strokes == [palette.css(palette.RUN_COLORS[r]) for r in range(n_runs)]
    if n_runs > 1:  # each run's twist in its colour, the components dashed
        assert [s["stroke"] for s in plots.velocity.series[1:4]] == [strokes[0]] * 3
        assert [s.get("dash", ()) for s in plots.velocity.series[1:4]] == [(), (7.0, 4.0), (2.0, 3.0)]
        assert plots.error.axes[1]["label"] == "||e|| (unitless)"  # the same features: in their unit
    # a run that ended earlier stops where it ended
    t, *columns = plots.error.data
    for column, run in zip(columns, results):
        after = t > run.time + 1e-9
        assert np.all(column[after] == GAP) and np.all(np.isfinite(column[~after]))
    t, *velocity = plots.rotation.data
    shortest = int(np.argmin(lengths))
    assert velocity[3 * shortest][-1] == GAP or lengths[shortest] == max(lengths)
    np.testing.assert_allclose(velocity[0][0], results[0].command[0, 3])
    t, *condition = plots.condition.data
    np.testing.assert_allclose(condition[0][0], results[0].condition[0])


def test_the_app_plots_pbvs_against_ibvs_relative_to_their_start(plots):
    pbvs = vsdemo.simulate(short("pbvs-vs-ibvs", 120))
    ibvs = vsdemo.simulate(short("pbvs-vs-ibvs", 120, **{"control.law": "ibvs", "features.type": "points"}))
    plots.show_runs([pbvs, ibvs], ["PBVS", "IBVS"])
    plots.show_until(60)
    assert "||e(t)|| / ||e(0)||" in plots.error.title
    assert y_axis(plots.error)["label"] == "||e||/||e₀|| (unitless)"
    t, first, second, leaves, back = plots.error.data
    assert first[0] == pytest.approx(1.0) and second[0] == pytest.approx(1.0)
    assert plots.error.scales["y"]["range"][1] >= 1.0
    # PBVS's points leave the image at iteration 17 (its text says so), and are back at 95: a marker on its
    # curve at each, drawn once the playback reaches it
    assert [s["label"] for s in plots.error.series[1:]] == ["① PBVS", "② IBVS", "◆ a point leaves the image ①",
                                                            "◆ all points back in the image ①"]
    assert not np.isfinite(back).any()  # at iteration 60, not yet
    marked = np.flatnonzero(np.isfinite(leaves))
    assert len(marked) == 1 and t[marked[0]] == pytest.approx(17 * pbvs.dt) and leaves[marked[0]] == first[marked[0]]
    plots.show_until(10)  # before the event: no marker yet
    assert not np.isfinite(plots.error.data[3]).any()


def test_the_app_hides_the_rotation_plot_for_joint_commands_and_brings_it_back(plots):
    robot = vsdemo.simulate(short("scara-four-schemes", 40))
    plots.show_runs([robot], ["SCARA"])
    plots.show_until(40)
    assert not plots.rotation.visible
    assert 3 <= len(y_axis(plots.velocity)["splits"])  # the joint commands' axis has real ticks too
    free = vsdemo.simulate(short("ibvs-four-points", 40))
    plots.show_runs([free], ["IBVS"])
    assert plots.rotation.visible and plots.velocity.title == "Camera translation v (m/s)"
    assert plots.rotation.title == "Camera rotation ω (rad/s)"


def test_an_error_under_the_log_axis_is_drawn_on_its_bottom_line_and_the_title_says_so():
    """trajectory-following's error leaves the bottom of the log axis at 6.8 s: "stays near zero" was an empty
    plot (issue 23)."""
    import vsdemo
    from vsdemo.lessons import load_lesson
    from vsdemo.views import plots

    result = vsdemo.simulate(load_lesson("trajectory-following"))
    plot = plots.error_plot([result], ["run"])
    low = plot.ticks.low
    assert (result.error_norm < low).any()  # the run does go under the axis
    curve = plot.curves[0]
    assert np.all(curve[np.isfinite(curve)] >= low)
    under = result.error_norm < low
    np.testing.assert_array_equal(curve[under], low)
    np.testing.assert_array_equal(curve[~under], result.error_norm[~under])
    assert plot.title.endswith("on the bottom line")


def test_a_diverging_compared_run_does_not_flatten_the_others_velocity_plot():
    """A run that diverged at hundreds of m/s flattened the others' curves (issue 23): the axis is ranged on
    the others, the runaway drawn at its edge and named in the title; a run ten times faster is not clipped."""
    import vsdemo
    from vsdemo.lessons import load_lesson
    from vsdemo.views import plots

    lesson = load_lesson("ibvs-four-points")
    calm = vsdemo.simulate(lesson)
    runaway = vsdemo.simulate(load_lesson("rotation-180"))  # retreats to 1000 m/s
    v, _ = plots.twist_plots([calm, runaway], ["four points", "half turn"])
    calm_peak = np.abs(calm.command[:, :3]).max()
    assert v.ticks.high - v.ticks.low < 10 * calm_peak  # the calm run's scale
    assert "② off the scale (up to 1.04e+03 m/s), drawn at its edge" in v.title
    for curve, member in zip(v.curves, v.runs):
        assert np.all((curve >= v.ticks.low) & (curve <= v.ticks.high)) or member == 0
    fast = vsdemo.simulate(lesson.with_overrides({"control.gain": 4.9}))
    v, _ = plots.twist_plots([calm, fast], ["λ = 0.5", "λ = 4.9"])
    assert "off the scale" not in v.title
    assert max(v.ticks.high, -v.ticks.low) >= np.abs(fast.command[:, :3]).max()  # the faster run fits whole
