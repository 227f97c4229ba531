"""The one servo loop: from the parts of a run to a recorded Result.

Loop semantics (README, "Conventions"), at iteration k = 0, 1, ... (t = k dt):

1. the sensor measures at the platform's camera pose k: the features s_k,
   the error e_k = s_k - s*(t_k) to the reference, and its norm, recorded;
2. the run stops when the measurement failed (``features_lost``), when the
   target is at depth <= 1 mm (``behind_camera``), or when the camera is 100
   times farther from the target than at the start or a number is not finite
   (``diverged``);
3. the L-hat strategy learns from the last motion and gives L-hat_k; the law
   gives the command q_k = -lambda (L-hat_k J_k)^+ e_k (+ its other terms)
   and the condition number of what it inverted, recorded;
4. the run stops with ``iterations = k`` when ||e_k|| < tolerance
   (``converged``; never while a secondary motion holds the run (trajectory
   following, the stereo study's circle) or the target moves, such a run
   lasts max_iterations, nor while the reference s*(t) still moves), when a target point left the image and
   ``stop_out_of_view`` is set (``out_of_view``), when k = max_iterations
   (``max_iterations``), or when the condition number exceeds max_condition
   or the command is not finite (``singular``);
5. otherwise the platform applies q_k for dt, unless that would take a joint
   past its range (``joint_limit``: the motion is not applied, iterations =
   k); the camera's twist relative to the target (``velocity``) and the
   command are recorded.

So a result holds iterations + 1 measurements and iterations steps. Nothing
here knows which feature, law, reference or platform it runs.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from ..control.estimation import relative_error
from ..limits import DIVERGENCE_FACTOR, MIN_DEPTH
from ..robots import Platform
from ..scenario import Scenario
from .build import Parts, build
from .result import Result


class Simulation:
    """One run of a scenario: its parts (``build.py``) and the loop that runs them."""

    def __init__(self, scenario: Scenario, platform: Platform | None = None):
        self.scenario = scenario
        #: the run's parts; replace ``parts.law`` or ``parts.reference`` before ``run()`` to try your own
        self.parts: Parts = build(scenario, platform)
        self.lost_reason: str | None = None
        self.limit_reason: str | None = None

    sensor = property(lambda self: self.parts.sensor)
    task = property(lambda self: self.parts.task)
    law = property(lambda self: self.parts.law)
    platform = property(lambda self: self.parts.platform)
    params_star = property(lambda self: self.parts.params_star)
    s_star = property(lambda self: self.parts.reference.at(0.0)[0], doc="s* at t = 0")
    target = property(lambda self: self.parts.sensor.target)
    points_o = property(lambda self: self.parts.sensor.points_o)
    camera = property(lambda self: self.parts.sensor.camera)

    def observe(self, cMo, noisy: bool = True):  # type: ignore[no-untyped-def]
        """What the controller measures at pose cMo (``CameraSensor.observe``)."""
        return self.sensor.observe(cMo, noisy)

    def render(self, cMo, noisy: bool = True):  # type: ignore[no-untyped-def]
        """The camera image at pose cMo (``CameraSensor.render``)."""
        return self.sensor.render(cMo, noisy)

    def count_in_view(self, cMo):  # type: ignore[no-untyped-def]
        return self.sensor.count_in_view(cMo)

    def run(self, progress: Callable[[int], None] | None = None) -> Result:
        """Run the loop to its stop and return the recorded Result; ``progress(k)`` is told each iteration k
        applied (cheap callbacks only: ``vsdemo.cli.Progress.iteration`` stores k)."""
        p = self.parts
        sensor, task, reference, law, platform = p.sensor, p.task, p.reference, p.law, p.platform
        interaction = law.interaction
        dt, tolerance, max_iterations, max_condition = p.dt, p.tolerance, p.max_iterations, p.max_condition
        stop_out_of_view, n_points = p.stop_out_of_view, sensor.n_points
        secondary = law.secondary
        reference_moves, settled = reference.moves, reference.settled
        holds_run = (secondary is not None and secondary.holds_run) or platform.holds_run
        records: list[dict] = []  # type: ignore[type-arg]  # what the platform records per measurement
        states: list = []  # type: ignore[type-arg]  # the platform's state at each measurement
        law_series: list[dict] = []  # type: ignore[type-arg]  # what the law reports per iteration
        track_estimate = interaction.learns
        law_error_differs = not task.regulates_measurement
        has_figures = task.has_series
        law_errors, spectra, figures = [], [], []

        state = p.start_state
        cMo = platform.camera_pose(state)
        centroid_h = np.append(p.centroid, 1.0)
        max_distance = DIVERGENCE_FACTOR * float(np.linalg.norm((cMo @ centroid_h)[:3]))
        poses, values, errors, norms, conds = [], [], [], [], []
        velocities, commands, estimate_errors, joints, active = [], [], [], [], []
        has_joints = platform.joints(state) is not None
        moved = None  # the camera twist (as the controller believes it) applied since the last measurement
        stop_reason = "max_iterations"
        k = 0
        while True:
            t = k * dt
            obs = sensor.observe(cMo)
            s = task.value(obs)
            s_star, s_star_rate = reference.at(t)
            e = task.error(s, s_star)
            norm = math.sqrt(float(e @ e))
            poses.append(cMo)
            values.append(s)
            errors.append(e)
            norms.append(norm)
            if has_joints:
                joints.append(platform.joints(state))
            states.append(state)
            records.append(platform.record(state))
            if obs.lost is not None:
                stop_reason, self.lost_reason = "features_lost", obs.lost
                break
            if sensor.min_depth(obs) <= MIN_DEPTH:
                stop_reason = "behind_camera"
                break
            x, y, z, _ = (cMo @ centroid_h).tolist()
            distance = math.sqrt(x ** 2 + y ** 2 + z ** 2)
            if not (distance <= max_distance and math.isfinite(norm)):
                stop_reason = "diverged"
                break
            params = task.params(obs)
            interaction.update(s, moved, dt)
            L_hat = interaction.estimate(s, params)
            J = platform.jacobian(state)
            e_law = task.law_error(s, s_star) if law_error_differs else e
            command = law.command(e_law, L_hat, J, t, k, dt, state, s_star_rate if reference_moves else None)
            conds.append(command.condition)
            active.append(command.secondary)
            if command.series is not None:
                law_series.append(command.series)
            spectra.append(command.singular_values)
            if law_error_differs:
                law_errors.append(e_law)
            if has_figures:
                figures.append(task.series(s))
            if track_estimate:
                estimate_errors.append(relative_error(L_hat, task.interaction(s, params)))
            if norm < tolerance and not holds_run and not s_star_rate.any() and (settled is None or settled(t)):
                stop_reason = "converged"
                break
            if stop_out_of_view and sensor.count_in_view(cMo[None])[0] < n_points:
                stop_reason = "out_of_view"
                break
            if k >= max_iterations:
                stop_reason = "max_iterations"
                break
            q = command.value
            if not (command.condition <= max_condition and all(map(math.isfinite, q.tolist()))):
                stop_reason = "singular"
                break
            next_state = platform.step(state, q, dt)
            self.limit_reason = platform.limit_violation(next_state)
            if self.limit_reason is not None:
                stop_reason = "joint_limit"
                break
            velocities.append(platform.camera_twist(state, q))
            commands.append(q)
            moved = q if J is None else J @ q
            state = next_state
            cMo = platform.camera_pose(state)
            k += 1
            if progress is not None:  # every iteration: one of a large measured image can take seconds
                progress(k)

        measured = len(poses)
        if len(conds) < measured:  # the measurement that stopped the run before the law
            conds.append(math.nan)
            active.append(False)
            spectra.append(None)
            if track_estimate:
                estimate_errors.append(math.nan)
            if law_error_differs:
                law_errors.append(np.full(len(law_errors[0]) if law_errors else len(s), math.nan))
            if has_figures:
                figures.append(task.series(s))
        cMo_all = np.array(poses)
        wMc, wMo = platform.world_poses(states, cMo_all)
        velocity = np.array(velocities).reshape(-1, 6)
        command_series = np.array(commands).reshape(-1, platform.dof)
        series: dict[str, np.ndarray] = {"singular_values": _rows(spectra)}
        if secondary is not None:
            series["secondary_active"] = np.array(active, dtype=bool)
        if law_error_differs:
            series["law_error"] = _rows(law_errors)
        for name in (figures[0] if figures else {}):
            series[name] = np.array([f[name] for f in figures])
        for name in (records[0] if records else {}):
            series[name] = np.array([r[name] for r in records])
        for name in (law_series[0] if law_series else {}):  # per iteration the law reached
            series[name] = np.array([f[name] for f in law_series])
        return Result(
            title=self.scenario.title, scenario=self.scenario, stop_reason=stop_reason, iterations=k, dt=dt,
            feature_labels=task.labels, desired_features=reference.at(k * dt)[0],
            t=np.arange(k + 1) * dt, cMo=cMo_all, features=np.array(values), error=np.array(errors),
            error_norm=np.array(norms), velocity=velocity, condition=np.array(conds),
            in_view=sensor.count_in_view(cMo_all), n_points=n_points,
            estimate_error=np.array(estimate_errors) if track_estimate else None,
            extra={key: value for key, value in (("lost_reason", self.lost_reason),
                                                 ("limit_reason", self.limit_reason)) if value},
            command_series=command_series, command_labels=platform.command_labels,
            command_name=platform.command_name, joints=np.array(joints) if has_joints else None, series=series,
            reports=p.reports, wMc=wMc, wMo=wMo, moving=platform.moving, world=platform.world,
            error_units=task.units, feature_name=task.name,
        )


def _rows(values: list) -> np.ndarray:  # type: ignore[type-arg]
    """Rows of equal length from a list where None (a measurement the law did not reach) becomes nan."""
    width = max((len(v) for v in values if v is not None), default=0)
    return np.array([np.full(width, math.nan) if v is None else v for v in values]).reshape(len(values), width)


def simulate(scenario: Scenario, progress: Callable[[int], None] | None = None,
             platform: Platform | None = None) -> Result:
    """Run a scenario headless: ``simulate(load_scenario("lessons/ibvs-four-points.toml"))``.

    ``platform`` replaces the platform the scenario describes (a platform of your own: README,
    "Extending vsdemo").
    """
    return Simulation(scenario, platform).run(progress)
