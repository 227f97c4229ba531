"""The two plots of the panel (viser's uPlot): ||e|| on a log scale, and the camera velocity.

Both have time in seconds on x, fixed to the whole run, and grow up to the
frame being shown, so playback draws them and scrubbing rewinds them. In a
comparison the error plot holds both runs (run colours); the velocity plot
shows the first run. At most ``PLOT_POINTS`` samples go to the browser.
"""

from __future__ import annotations

import math

import numpy as np
import viser
import viser.uplot as up

from ..sim import Result
from . import palette

PLOT_POINTS = 300
SUPERSCRIPTS = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")
VELOCITY_LABELS = ("vx (m/s)", "vy (m/s)", "vz (m/s)", "ωx (rad/s)", "ωy (rad/s)", "ωz (rad/s)")


def _samples(n: int) -> np.ndarray:
    """Indices 0..n-1, at most PLOT_POINTS of them, the last one kept."""
    if n <= PLOT_POINTS:
        return np.arange(n)
    return np.unique(np.append(np.linspace(0, n - 1, PLOT_POINTS).astype(int), n - 1))


def decade_label(exponent: int) -> str:
    """``-4`` -> ``"10⁻⁴"``; ``0`` -> ``"1"``."""
    if exponent == 0:
        return "1"
    if exponent == 1:
        return "10"
    return "10" + str(exponent).translate(SUPERSCRIPTS)


def _x_scale(duration: float) -> up.Scale:
    return up.Scale(time=False, auto=False, range=(0.0, max(duration, 1e-6)))


class Plots:
    """The error and velocity charts of one tab."""

    def __init__(self, gui: viser.GuiApi):
        self.gui = gui
        self.runs: list[Result] = []
        empty = (np.zeros(2), np.ones(2))
        self.error = gui.add_uplot(
            empty, (up.Series(label="t (s)"), up.Series(label="||e||", stroke=palette.css(palette.RUN_COLORS[0]),
                                                         width=2)),
            title="Error norm ||s - s*|| (log scale)",
            scales={"x": _x_scale(1.0), "y": up.Scale(distr=3, log=10)},
            axes=(up.Axis(label="time (s)"), up.Axis(label="||e||", ticks={"show": False}, space=20)),
            legend=up.Legend(show=True), height=180, padding=(14, 18, 0, 0))
        self.velocity = gui.add_uplot(
            (np.zeros(2), *[np.zeros(2)] * 6),
            (up.Series(label="t (s)"), *self._velocity_series()),
            title="Camera velocity v (m/s) and ω (rad/s)",
            scales={"x": _x_scale(1.0)},
            axes=(up.Axis(label="time (s)"), up.Axis(label="m/s, rad/s", ticks={"show": False})),
            legend=up.Legend(show=True), height=200, padding=(14, 18, 0, 0))

    @staticmethod
    def _velocity_series() -> list[up.Series]:
        return [up.Series(label=label, stroke=palette.css(color), width=2, **({"dash": (6.0, 4.0)} if i >= 3 else {}))
                for i, (label, color) in enumerate(zip(VELOCITY_LABELS, palette.VELOCITY_COLORS))]

    def show_runs(self, runs: list[Result], labels: list[str]) -> None:
        """New runs: series, names and the time range."""
        self.runs = runs
        duration = max(r.time for r in runs)
        series = [up.Series(label="t (s)")]
        for r, label in enumerate(labels):
            series.append(up.Series(label=f"||e|| {label}", stroke=palette.css(palette.RUN_COLORS[r]), width=2))
        if tuple(series) != tuple(self.error.series):  # each option change rebuilds the chart in the browser
            self.error.series = tuple(series)
        # fixed y ranges from the whole runs: the axes stay still while the curves grow
        errors = np.concatenate([r.error_norm for r in runs])
        errors = errors[np.isfinite(errors) & (errors > 0)]
        low, high = (float(errors.min()), float(errors.max())) if errors.size else (1e-4, 1.0)
        decades = list(range(math.floor(math.log10(low)), max(math.ceil(math.log10(high)), math.floor(
            math.log10(low)) + 1) + 1))
        self.error.scales = {"x": _x_scale(duration), "y": up.Scale(distr=3, log=10, auto=False,
                                                                       range=(10.0 ** decades[0], 10.0 ** decades[-1]))}
        # ticks at the decades, labelled 10^n (uPlot's own labels round 0.0001 to "0")
        self.error.axes = (up.Axis(label="time (s)"),
                           up.Axis(label="||e||", ticks={"show": False}, splits=tuple(10.0 ** d for d in decades),
                                   values=tuple(decade_label(d) for d in decades)))
        v = runs[0].velocity
        v = v[np.isfinite(v)]
        top = float(np.abs(v).max()) * 1.1 if v.size and np.abs(v).max() > 0 else 1.0
        self.velocity.scales = {"x": _x_scale(duration), "y": up.Scale(auto=False, range=(-top, top))}
        self.velocity.title = f"Camera velocity of {labels[0]}: v (m/s), ω (rad/s)" if len(runs) > 1 else \
            "Camera velocity: v (m/s), ω (rad/s)"

    def show_until(self, k: int) -> None:
        """The curves from t = 0 to iteration k (the runs of a comparison share dt)."""
        if not self.runs:
            return
        longest = max(self.runs, key=lambda r: r.iterations)
        k = int(min(max(k, 0), longest.iterations))
        idx = _samples(k + 1)
        t = longest.t[idx]
        columns = []
        for run in self.runs:
            # a run that stopped earlier stays flat at its last value (uPlot draws NaN as a plunge, not a gap)
            values = run.error_norm[np.minimum(idx, run.iterations)].astype(float)
            finite = np.isfinite(values) & (values > 0)
            fill = values[finite][-1] if finite.any() else 1.0
            values[~finite] = fill
            columns.append(values)
        if len(t) == 1:  # uPlot wants two samples to draw a line
            t, columns = np.repeat(t, 2), [np.repeat(c, 2) for c in columns]
        self.error.data = (t, *columns)

        first = self.runs[0]
        m = int(min(k, len(first.velocity)))
        if m == 0:
            self.velocity.data = (np.zeros(2), *[np.zeros(2)] * 6)
            return
        vidx = _samples(m)
        v, tv = first.velocity[vidx], first.t[vidx]
        if len(tv) == 1:
            tv, v = np.repeat(tv, 2), np.repeat(v, 2, axis=0)
        self.velocity.data = (tv, *[v[:, j] for j in range(6)])
