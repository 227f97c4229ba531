"""Batched simulation: N runs of one scenario from N start poses, advanced together as arrays.

``simulate_batch(scenario, starts)`` runs the loop of ``loop.py`` for every
start pose of ``starts`` (N, 4, 4) at once: the features, L-hat, the
least-squares solve, the exponential map and the stop tests are numpy
operations over the runs still going, and each run stops on its own, with
the loop's order of tests and stop reasons (README, "Conventions": the loop):

1. measure s_k at pose k; ``behind_camera`` (a target point at Z <= 1 mm),
   ``diverged`` (100 times farther than at the start, or ||e|| not finite);
2. ``converged`` (||e_k|| < tolerance), ``out_of_view`` (with
   ``stop_out_of_view``), ``max_iterations`` (k = max_iterations);
3. v_k = -lambda L-hat^+ e_k; ``singular`` when cond(L-hat) > max_condition
   or v_k is not finite; otherwise cMo <- exp(-v_k dt) cMo.

The tests of step 2 do not depend on v_k, so v_k is computed only for the
runs that pass them (``vsdemo.simulate`` computes it first, to record it).

What runs batched: a single pinhole camera on the free-flying platform, law
``"ibvs"`` with features ``"points"`` (all or some of the target's points,
at least three) or ``"points_pixels"``, L-hat ``"current"``, ``"desired"``
or ``"mean"``, depths ``"true"``, ``"desired"`` or ``"constant"``, a constant
scalar gain, no pixel noise, exact calibration, features measured by
projection. Anything else is refused: ``batch_refusal`` names the setting and
``simulate_batch`` raises ``BatchUnsupported`` (a ``ScenarioError``) with that
line. ``vsdemo.sweep`` then runs ``vsdemo.simulate`` one start at a time.

Equal to ``vsdemo.simulate``, run by run: every operation of the single
loop is done with the same arithmetic (numpy's stacked matmul calls the same
BLAS kernel per matrix as the single run's ``@``; the exponential map
repeats ``geometry.exp_se3_rows`` operation by operation), except the
least-squares solve. The single run calls LAPACK's SVD solver (gelss) on
each L-hat, which costs more per call than a whole batched step per run;
here L-hat^+ e comes from a Householder QR vectorised over the runs (for
L(s*), from its pseudo-inverse computed once). Both are backward stable and
differ by a few units of cond(L) x 1e-16. Whether cond(L-hat) exceeds
``max_condition`` is decided without an SVD: kappa_F = ||R||_F ||R^-1||_F
bounds cond(L) from above, so a run whose kappa_F is below half the limit
cannot be singular; the (rare) runs above it are solved by the single run's
own ``least_squares_and_spectrum``, which decides as the single run does.

Those 1e-16 differences stay there while a run converges, but a violent run
amplifies them: the image coordinates x = X / Z change as 1/Z^2 with the
pose, and a half-turn start of ``rotation-180`` with L(s*) that grazes the
camera plane at 8 mm ends, after 196 iterations, 3e-6 m away from
``vsdemo.simulate``'s final pose; a start whose first steps whip the camera
about at 100 m/s (a wrong constant depth) ends millimetres away. So the
loop marks the iterations at which a run is violent: its target nearer than
``SENSITIVE_DEPTH`` times the goal's smallest depth (or behind the camera),
or a step ||v|| dt (the 6-vector) longer than ``SENSITIVE_STEP`` times it.
A run that was violent is run again, solved by the single run's own LAPACK
call from its start to ``EXACT_MARGIN`` iterations past its last violent
one, so that it enters and leaves every violent stretch exactly as
``vsdemo.simulate`` does, and by the vectorised solve in the calm that
follows (again if it turns violent there, then exactly to its end). On 1000
random starts of each of six cases (three lessons; constant depths 0.3, 0.5
and 3 m) no run ends with another stop reason or iteration count than
``vsdemo.simulate``, and final poses agree within 1e-11 m. ``exact=True``
solves every step so: ``vsdemo.simulate``'s numbers bit for bit, at about
seven times the cost (on another machine's BLAS, ``vsdemo.simulate`` itself
would not repeat its violent runs to the last digit). ``tests/test_batch.py``
checks 600 starts of three lessons against ``vsdemo.simulate``.

>>> from vsdemo.lessons import load_lesson
>>> scenario = load_lesson("ibvs-four-points")
>>> batch = simulate_batch(scenario, np.stack([scenario.cMo, scenario.cMo]))
>>> batch.stop_reason.tolist(), batch.iterations.tolist()
(['converged', 'converged'], [419, 419])
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..control.laws import RCOND, least_squares_and_spectrum
# the single run's own LAPACK call and workspace sizes: ``lapack_least_squares`` repeats it bit for bit
from ..control.laws import _gelss, _workspace as _gelss_workspace
from ..camera import transform_points
from ..features.points import ImagePoints, PixelPoints
from ..geometry import SMALL_ANGLE, inverse, thetau_from_rotation
from ..limits import DIVERGENCE_FACTOR, MIN_DEPTH
from ..scenario import Scenario, ScenarioError
from .build import build

Array = np.ndarray

#: every stop reason of the loop, in the order of its tests; ``BatchResult.stop_code`` indexes it
STOP_REASONS = ("features_lost", "behind_camera", "diverged", "converged", "out_of_view", "max_iterations",
                "singular", "joint_limit")
_BEHIND, _DIVERGED, _CONVERGED, _OUT_OF_VIEW, _MAX_ITERATIONS, _SINGULAR = (
    STOP_REASONS.index(name) for name in ("behind_camera", "diverged", "converged", "out_of_view",
                                          "max_iterations", "singular"))
#: runs advanced together at most (memory grows with it: about 3 kB per run)
DEFAULT_CHUNK = 4096
#: a run is violent at an iteration where its target is nearer than this fraction of the goal's smallest depth
SENSITIVE_DEPTH = 0.25
#: ... or where its step ||v|| dt (the 6-vector) is longer than this fraction of that depth
SENSITIVE_STEP = 0.25
#: a violent run is run again, solved exactly until this many iterations after its last violent one
EXACT_MARGIN = 10
#: after this many passes, what is still violent past its exact part runs exactly to its end
MAX_PASSES = 4


class BatchUnsupported(ScenarioError):
    """A scenario setting that the batched simulation does not run (the message names it)."""


@dataclass(eq=False)
class BatchResult:
    """What ``simulate_batch`` keeps of each run: one entry per start, no trajectories.

    The figures are those of ``Result``: ``final_error_norm`` and ``initial_error_norm`` are ||e|| at
    the last and the first measurement, ``final_speed`` and ``max_speed`` ||v|| (the 6-vector) of the
    last and the largest applied twist (0 with no step), ``path_length`` the length of the camera
    origin's path (m, ``figures.path_length``), ``local_minimum`` the rule of ``Result.local_minimum``.
    """

    scenario: Scenario
    stop_code: Array  # (N,) int8, index into STOP_REASONS
    iterations: Array  # (N,) int
    final_cMo: Array  # (N, 4, 4)
    final_error_norm: Array
    initial_error_norm: Array
    final_speed: Array
    max_speed: Array
    path_length: Array
    #: (N,) the smallest depth of a target point over the run's measurements (m)
    nearest_depth: Array
    #: (N,) the last iteration at which the run was violent (module docstring), -1 if never
    last_violent: Array

    @property
    def stop_reason(self) -> Array:
        """(N,) the stop reasons as words."""
        return np.array(STOP_REASONS, dtype=object)[self.stop_code]

    @property
    def local_minimum(self) -> Array:
        """(N,) ``Result.local_minimum``: stopped at max_iterations, the last speed below 1% of the largest
        relative to the error's decrease, and ||e|| above 10 x tolerance."""
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = self.final_error_norm / self.initial_error_norm
            slow = self.final_speed / self.max_speed < 0.01 * ratio
        moved = (self.iterations > 0) & (self.max_speed != 0.0) & (self.initial_error_norm != 0.0)
        return ((self.stop_code == _MAX_ITERATIONS) & moved & slow
                & (self.final_error_norm > 10 * self.scenario.control.tolerance))

    @property
    def final_pose_error(self) -> tuple[Array, Array]:
        """(N,) translation (m) and (N,) rotation (deg) of the final camera from the goal camera, as
        ``Result.final_pose_error``."""
        errors = np.array([pose_error(self.scenario.cdMo, cMo) for cMo in self.final_cMo]).reshape(-1, 2)
        return errors[:, 0], errors[:, 1]


def pose_error(cdMo: Array, cMo: Array) -> tuple[float, float]:
    """(translation m, rotation deg) of the camera at cMo from the goal camera, as ``Result.final_pose_error``."""
    cdMc = cdMo @ inverse(cMo)
    return float(np.linalg.norm(cdMc[:3, 3])), float(np.degrees(np.linalg.norm(thetau_from_rotation(cdMc[:3, :3]))))


def batch_refusal(scenario: Scenario) -> str | None:
    """Why ``scenario`` cannot run batched, as one line naming the setting; None when it can."""
    c = scenario.control
    checks = (
        (scenario.stereo is not None, 'camera.model = "stereo"'),
        (scenario.robot is not None, f'robot.model = "{scenario.robot.model}"' if scenario.robot else ""),
        (scenario.camera_mount != "eye_in_hand", f'camera.mount = "{scenario.camera_mount}"'),
        (scenario.camera.model != "pinhole", f'camera.model = "{scenario.camera.model}"'),
        (c.law != "ibvs", f'control.law = "{c.law}"'),
        (scenario.features not in ("points", "points_pixels"), f'features.type = "{scenario.features}"'),
        (c.interaction not in ("current", "desired", "mean"), f'control.interaction = "{c.interaction}"'),
        (c.adaptive_gain is not None, 'control.gain = "adaptive"'),
        (c.gain_matrix is not None, "control.gain = [...] (a gain matrix)"),
        (c.continuous, "control.continuous = true"),
        (c.max_linear_speed is not None, "control.max_linear_speed (saturation)"),
        (c.max_angular_speed_deg is not None, "control.max_angular_speed_deg (saturation)"),
        (scenario.secondary is not None, "[secondary] (a secondary task)"),
        (scenario.noise.pixel_sigma > 0.0, f"noise.pixel_sigma = {scenario.noise.pixel_sigma:g}"),
        (not scenario.calibration.is_exact, "[calibration] (a calibration error)"),
        (scenario.measurement.source != "projection", f'measurement.source = "{scenario.measurement.source}"'),
        (scenario.measurement.pose != "true", f'measurement.pose = "{scenario.measurement.pose}"'),
        (scenario.target_motion is not None, "[target_motion] (a moving target)"),
        (c.tracking != "none", f'control.tracking = "{c.tracking}"'),
        (scenario.planning is not None, "[planning] (a planned image path)"),
        (c.depth not in ("true", "desired", "constant"), f'control.depth = "{c.depth}"'),
        (scenario.task_points is not None and len(scenario.task_points) < 3,
         "features.points (fewer than 3 points: L-hat has fewer rows than the 6 of the twist)"),
    )
    for refused, setting in checks:
        if refused:
            return (f"{setting}: not batched (the batched simulation runs law \"ibvs\" with features \"points\" "
                    'or "points_pixels" on a free pinhole camera, L-hat "current", "desired" or "mean", a '
                    "constant gain, no noise, exact calibration, a fixed target)")
    return None


def simulate_batch(scenario: Scenario, starts: Array, progress: Callable[[int], None] | None = None,
                   chunk: int = DEFAULT_CHUNK, exact: bool = False) -> BatchResult:
    """Run ``scenario`` from each start pose cMo of ``starts`` (N, 4, 4), ``chunk`` runs at a time.

    ``exact``: solve every L-hat^+ e with the single run's own LAPACK call, so that each run is
    ``vsdemo.simulate``'s bit for bit (on the same machine), at about seven times the cost. Otherwise the
    vectorised solve is used, and the violent stretches of a run are run again exactly (module
    docstring). ``progress(n)`` is told each time n more runs have stopped. Raises
    ``BatchUnsupported`` for a scenario that ``batch_refusal`` refuses. A start from which a target
    point is behind the camera stops ``behind_camera`` at iteration 0 (``load_scenario`` refuses such
    a start pose).
    """
    refusal = batch_refusal(scenario)
    if refusal is not None:
        raise BatchUnsupported(scenario.source, "", refusal)
    starts = np.ascontiguousarray(starts, dtype=float).reshape(-1, 4, 4)
    model = _BatchModel(scenario)
    n = len(starts)
    out = BatchResult(scenario=scenario, stop_code=np.zeros(n, np.int8), iterations=np.zeros(n, int),
                      final_cMo=np.empty((n, 4, 4)), final_error_norm=np.empty(n), initial_error_norm=np.empty(n),
                      final_speed=np.zeros(n), max_speed=np.zeros(n), path_length=np.zeros(n),
                      nearest_depth=np.empty(n), last_violent=np.empty(n, int))
    exact_until = np.full(n, np.iinfo(int).max if exact else -1)
    for first in range(0, n, chunk):
        index = np.arange(first, min(n, first + chunk))
        model.run(starts[index], index, out, progress, exact_until[index])
        for attempt in range(MAX_PASSES):
            violent = out.last_violent[index]
            again = index[(violent >= 0) & (violent + EXACT_MARGIN > exact_until[index])]
            if not len(again):
                break
            # run again, each solve exact from the start to past the last violent step (or to the end)
            exact_until[again] = (out.last_violent[again] + EXACT_MARGIN if attempt < MAX_PASSES - 1
                                  else np.iinfo(int).max)
            model.run(starts[again], again, out, None, exact_until[again])
    return out


class _BatchModel:
    """The parts of a run (``build``), read once, and the batched loop over them."""

    def __init__(self, scenario: Scenario):
        parts = build(scenario)
        c = scenario.control
        feature = parts.task.features[0]
        assert isinstance(feature, (ImagePoints, PixelPoints))
        self.points_o = parts.sensor.points_o
        self.rows = None if getattr(feature, "indices", None) is None else list(feature.indices)
        self.pixels = feature.camera if isinstance(feature, PixelPoints) else None
        self.s_star = parts.reference.at(0.0)[0]
        self.L_star = parts.law.L_star
        self.interaction, self.depth, self.depth_value = c.interaction, c.depth, c.depth_value
        self.Z_star = parts.params_star[0]
        self.gain, self.dt = c.gain, c.dt
        self.tolerance, self.max_iterations, self.max_condition = c.tolerance, c.max_iterations, c.max_condition
        self.stop_out_of_view, self.sensor = c.stop_out_of_view, parts.sensor
        self.n_points = parts.sensor.n_points
        self.centroid_h = np.append(parts.centroid, 1.0)
        self.goal_depth = float(transform_points(scenario.cdMo, self.points_o)[:, 2].min())
        if self.interaction == "desired":  # one matrix for every run and iteration: its pseudo-inverse, once
            _, self.desired_condition, _ = least_squares_and_spectrum(self.L_star, np.zeros(len(self.s_star)))
            self.desired_pinv = np.linalg.pinv(self.L_star, rcond=1e-12)

    def run(self, cMo: Array, index: Array, out: BatchResult, progress: Callable[[int], None] | None,
            exact_until: Array) -> None:
        """Advance the runs from the poses ``cMo`` (n, 4, 4) to their stops, into ``out[index]``; run i's
        solves are the single run's (exact) up to iteration ``exact_until[i]``."""
        cMo, exact_until = cMo.copy(), exact_until.copy()
        near, far_step = SENSITIVE_DEPTH * self.goal_depth, SENSITIVE_STEP * self.goal_depth / self.dt
        last_violent = np.full(len(cMo), -1)
        centroid_c = cMo @ self.centroid_h
        max_distance = DIVERGENCE_FACTOR * np.sqrt(_dots(centroid_c[:, :3]))
        position = _camera_positions(cMo)
        path, max_speed, last_speed = np.zeros(len(cMo)), np.zeros(len(cMo)), np.zeros(len(cMo))
        nearest = np.full(len(cMo), np.inf)
        k = 0
        while len(index):
            points_c = self.points_o[None] @ np.swapaxes(cMo[:, :3, :3], 1, 2) + cMo[:, None, :3, 3]
            with np.errstate(divide="ignore", invalid="ignore"):
                xy = points_c[:, :, :2] / points_c[:, :, 2:3]
            task_xy = xy if self.rows is None else xy[:, self.rows]
            s = task_xy.reshape(len(cMo), -1)
            if self.pixels is not None:
                cam = self.pixels  # PixelPoints.value: the believed camera's normalized_to_pixel
                s = (task_xy * (cam.fx, cam.fy) + (cam.cx, cam.cy)).reshape(len(cMo), -1)
            e = s - self.s_star
            norm = np.sqrt(_dots(e))
            if k == 0:
                out.initial_error_norm[index] = norm
            centroid_c = cMo @ self.centroid_h
            with np.errstate(invalid="ignore", over="ignore"):
                distance = np.sqrt(centroid_c[:, 0] ** 2 + centroid_c[:, 1] ** 2 + centroid_c[:, 2] ** 2)
            code = np.full(len(cMo), -1, np.int8)
            pending = np.ones(len(cMo), bool)

            def stop(mask: Array, reason: int) -> None:
                hit = pending & mask
                code[hit] = reason
                pending[hit] = False

            depth = points_c[:, :, 2].min(axis=1)
            np.fmin(nearest, depth, out=nearest)
            last_violent[~(depth >= near)] = k
            stop(depth <= MIN_DEPTH, _BEHIND)
            stop(~((distance <= max_distance) & np.isfinite(norm)), _DIVERGED)
            stop(norm < self.tolerance, _CONVERGED)
            if self.stop_out_of_view and pending.any():
                stop(self.sensor.count_in_view(cMo) < self.n_points, _OUT_OF_VIEW)
            if k >= self.max_iterations:
                stop(pending, _MAX_ITERATIONS)
            go = np.flatnonzero(pending)
            q = None
            if len(go):
                direction, fine = self._solve(task_xy[go], points_c[go], s[go], e[go], k <= exact_until[go])
                q = -self.gain * direction
                stop_go = ~(fine & np.isfinite(q).all(axis=1))
                code[go[stop_go]] = _SINGULAR
                pending[go[stop_go]] = False
                q = q[~stop_go]
            stopped = ~pending
            if stopped.any():
                done = index[stopped]
                out.stop_code[done] = code[stopped]
                out.iterations[done] = k
                out.final_cMo[done] = cMo[stopped]
                out.final_error_norm[done] = norm[stopped]
                out.path_length[done], out.max_speed[done] = path[stopped], max_speed[stopped]
                out.final_speed[done] = last_speed[stopped]
                out.nearest_depth[done] = nearest[stopped]
                out.last_violent[done] = last_violent[stopped]
                if progress is not None:
                    progress(len(done))
                keep = pending
                cMo, index, max_distance, position = cMo[keep], index[keep], max_distance[keep], position[keep]
                path, max_speed, nearest = path[keep], max_speed[keep], nearest[keep]
                last_violent, exact_until = last_violent[keep], exact_until[keep]
            if not len(index):
                break
            last_speed = np.sqrt(np.add.reduce(q * q, axis=1))
            np.maximum(max_speed, last_speed, out=max_speed)
            last_violent[last_speed > far_step] = k
            cMo = exp_se3_batch(q * -self.dt) @ cMo
            moved = _camera_positions(cMo)
            path += np.sqrt(np.add.reduce((moved - position) ** 2, axis=1))
            position = moved
            k += 1

    def _solve(self, xy: Array, points_c: Array, s: Array, e: Array, exact: Array) -> tuple[Array, Array]:
        """L-hat^+ e for each run (n, 6), and whether cond(L-hat) <= max_condition (n,); the runs ``exact``
        (n,) by the single run's own solve."""
        if not exact.any():
            return self._solve_fast(xy, points_c, s, e)
        direction, fine = np.empty((len(e), 6)), np.empty(len(e), bool)
        fast = np.flatnonzero(~exact)
        if len(fast):
            direction[fast], fine[fast] = self._solve_fast(xy[fast], points_c[fast], s[fast], e[fast])
        rows = np.flatnonzero(exact)
        direction[rows], cond = self._solve_each(rows, xy, points_c, s, e, np.empty((len(rows), 6)))
        fine[rows] = cond <= self.max_condition
        return direction, fine

    def _solve_fast(self, xy: Array, points_c: Array, s: Array, e: Array) -> tuple[Array, Array]:
        """The vectorised solve (module docstring); the runs it cannot vouch for by the single run's."""
        if self.interaction == "desired":
            fine = np.full(len(e), self.desired_condition <= self.max_condition)
            return e @ self.desired_pinv.T, fine
        columns = np.empty((7, len(s[0]), len(e)))  # columns[c, row, run]: L-hat's 6 columns, then e
        self._interaction_columns(xy, points_c, s, columns)
        columns[6] = e.T
        direction, kappa = solve_least_squares_batch(columns)
        fine = kappa <= 0.5 * self.max_condition
        if fine.all():
            return direction, fine
        # near-singular or not finite: the single run's own solve decides
        again = np.flatnonzero(~fine)
        direction[again], cond = self._solve_each(again, xy, points_c, s, e, direction[again])
        fine[again] = cond <= self.max_condition
        return direction, fine

    def _solve_each(self, rows: Array, xy: Array, points_c: Array, s: Array, e: Array,
                    direction: Array) -> tuple[Array, Array]:
        """The single run's solve (``least_squares_and_spectrum``) for each of the runs ``rows``."""
        if self.interaction == "desired":
            L = np.broadcast_to(self.L_star.T, (len(rows), *self.L_star.T.shape))
        else:
            L = np.empty((6, len(s[0]), len(rows)))
            self._interaction_columns(xy[rows], points_c[rows], s[rows], L)
            L = np.transpose(L, (2, 0, 1))  # (n, 6, k): each L[j].T is L-hat in Fortran order
        return lapack_least_squares(L, e[rows], direction)

    def _interaction_columns(self, xy: Array, points_c: Array, s: Array, out: Array) -> None:
        """L-hat of each run (the L-hat strategy's arithmetic) as columns: ``out[c, row, run]`` (6, k, n)."""
        if self.depth == "true":
            Z = points_c[:, :, 2] if self.rows is None else points_c[:, self.rows, 2]
        elif self.depth == "desired":
            Z = np.broadcast_to(self.Z_star, xy.shape[:2])
        else:
            Z = np.full(xy.shape[:2], self.depth_value)
        if self.pixels is not None:  # PixelPoints.interaction: the believed camera's normalised coordinates
            cam = self.pixels
            xy = (s.reshape(xy.shape) - (cam.cx, cam.cy)) / (cam.fx, cam.fy)
        _point_columns(xy[:, :, 0].T, xy[:, :, 1].T, Z.T, out)
        if self.pixels is not None:
            out[:6] *= np.tile((self.pixels.fx, self.pixels.fy), xy.shape[1])[None, :, None]
        if self.interaction == "mean":
            out[:6] = 0.5 * (out[:6] + self.L_star.T[:, :, None])


def lapack_least_squares(L_transposed: Array, e: Array, out: Array) -> tuple[Array, Array]:
    """``least_squares_and_spectrum(L, e)`` (``control/laws.py``) of each run, bit for bit: its LAPACK call
    (gelss, with the same workspace size) on Fortran-ordered copies that the call overwrites, which saves
    the copies the wrapper would make. ``L_transposed`` (n, 6, k) holds each L-hat transposed, ``e``
    (n, k). Returns L-hat^+ e (``out``, (n, 6)) and the condition numbers (n,)."""
    n, cols, rows = L_transposed.shape
    matrices = np.array(L_transposed, order="C")  # matrices[j].T: an F-ordered (k, 6) copy of L-hat
    rhs = np.array(e, order="C")
    if (rows, cols) not in _gelss_workspace:  # the workspace size the single run queries and keeps
        least_squares_and_spectrum(matrices[0].T, rhs[0])
    lwork = _gelss_workspace[(rows, cols)]
    cond = np.empty(n)
    full = min(rows, cols)
    for j in range(n):
        _, x, S, rank, _, info = _gelss(matrices[j].T, rhs[j], cond=RCOND, lwork=lwork, overwrite_a=1, overwrite_b=1)
        if info != 0 or not math.isfinite(S[0]) or S[0] == 0.0:
            out[j], cond[j] = 0.0, math.inf
        else:
            out[j], cond[j] = x[:cols], math.inf if rank < full else float(S[0] / S[full - 1])
    return out, cond


def _dots(a: Array) -> Array:
    """(n,) a_i . a_i for the rows of a (n, k), with the BLAS dot the single loop's ``e @ e`` calls."""
    return (a[:, None, :] @ a[:, :, None])[:, 0, 0]


def _camera_positions(cMo: Array) -> Array:
    """(n, 3) the camera origins in the object frame: -R^T t."""
    return -np.einsum("kji,kj->ki", cMo[:, :3, :3], cMo[:, :3, 3])


def _point_columns(x: Array, y: Array, Z: Array, out: Array) -> None:
    """The six columns of ``point_interaction`` for (P, n) points into ``out[:6]`` (6, 2P, n), with its
    arithmetic: rows x1, y1, x2, y2, ..."""
    inv_z = 1.0 / Z
    xy_prod = x * y
    out[0, 0::2], out[0, 1::2] = -inv_z, 0.0
    out[1, 0::2], out[1, 1::2] = 0.0, -inv_z
    out[2, 0::2], out[2, 1::2] = x * inv_z, y * inv_z
    out[3, 0::2], out[3, 1::2] = xy_prod, 1.0 + y * y
    out[4, 0::2], out[4, 1::2] = -1.0 - x * x, -xy_prod
    out[5, 0::2], out[5, 1::2] = y, -x


def solve_least_squares_batch(columns: Array) -> tuple[Array, Array]:
    """Least squares for a stack of systems by Householder QR, vectorised over the systems.

    ``columns`` (n + 1, m, N) holds, for N systems A x = b with A m x n (m >= n), the n columns of A
    and then b; it is overwritten. Returns x (N, n) = A^+ b and kappa_F (N,) = ||A||_F ||R^-1||_F,
    an upper bound of cond(A) = sigma_1 / sigma_n (at most n times it; inf or nan when A is singular).

    >>> A = np.array([[2.0, 0.0], [0.0, 1.0], [0.0, 0.0]])
    >>> x, kappa = solve_least_squares_batch(np.stack([A[:, 0], A[:, 1], [2.0, 3.0, 1.0]])[:, :, None])
    >>> x.round(12).tolist(), round(float(kappa[0]), 6)
    ([[1.0, 3.0]], 2.5)
    """
    n1, m, N = columns.shape
    n = n1 - 1
    frobenius2 = np.einsum("cmn,cmn->n", columns[:n], columns[:n])
    diagonal = np.empty((n, N))
    with np.errstate(all="ignore"):
        for j in range(n):
            v = columns[j, j:]  # becomes the Householder vector in place
            alpha = np.copysign(np.sqrt(np.einsum("mn,mn->n", v, v)), v[0])
            np.negative(alpha, out=diagonal[j])
            v[0] += alpha
            alpha *= v[0]  # v.v / 2
            rest = columns[j + 1:, j:]
            w = np.einsum("cmn,mn->cn", rest, v)
            w /= alpha
            rest -= v * w[:, None, :]
        # back substitution for x and R^-1 together: R [x | R^-1] = [Q^T b | I]
        solution = np.zeros((n, n + 1, N))
        for i in range(n - 1, -1, -1):
            row = solution[i]
            row[0] = columns[n, i]
            row[i + 1] = 1.0
            for l in range(i + 1, n):
                row -= columns[l, i] * solution[l]
            row /= diagonal[i]
        inverse_rows = solution[:, 1:]
        kappa = np.sqrt(frobenius2 * np.einsum("ikn,ikn->n", inverse_rows, inverse_rows))
    return solution[:, 0].T.copy(), kappa


def exp_se3_batch(twists: Array) -> Array:
    """(n, 4, 4) ``geometry.exp_se3`` of each twist of (n, 6), with ``exp_se3_rows``' arithmetic.

    >>> from vsdemo.geometry import exp_se3_rows
    >>> T = exp_se3_batch(np.array([[0.1, 0.0, 0.0, 0.0, 0.0, 0.2]]))
    >>> bool(np.array_equal(T[0], np.array(exp_se3_rows(0.1, 0.0, 0.0, 0.0, 0.0, 0.2))))
    True
    """
    vx, vy, vz, wx, wy, wz = twists.T
    theta2 = wx * wx + wy * wy + wz * wz
    small = theta2 < SMALL_ANGLE * SMALL_ANGLE
    with np.errstate(divide="ignore", invalid="ignore"):
        theta = np.sqrt(theta2)
        sin, cos = np.sin(theta), np.cos(theta)
        a = np.where(small, 1.0 - theta2 / 6.0, sin / theta)
        b = np.where(small, 0.5 - theta2 / 24.0, (1.0 - cos) / theta2)
        c = np.where(small, 1.0 / 6.0 - theta2 / 120.0, (theta - sin) / (theta2 * theta))
    T = np.zeros((len(twists), 4, 4))
    T[:, 0, 0] = 1.0 - b * (wy * wy + wz * wz)
    T[:, 0, 1] = -a * wz + b * wx * wy
    T[:, 0, 2] = a * wy + b * wx * wz
    T[:, 1, 0] = a * wz + b * wx * wy
    T[:, 1, 1] = 1.0 - b * (wx * wx + wz * wz)
    T[:, 1, 2] = -a * wx + b * wy * wz
    T[:, 2, 0] = -a * wy + b * wx * wz
    T[:, 2, 1] = a * wx + b * wy * wz
    T[:, 2, 2] = 1.0 - b * (wx * wx + wy * wy)
    cx, cy, cz = wy * vz - wz * vy, wz * vx - wx * vz, wx * vy - wy * vx
    ccx, ccy, ccz = wy * cz - wz * cy, wz * cx - wx * cz, wx * cy - wy * cx
    T[:, 0, 3] = vx + b * cx + c * ccx
    T[:, 1, 3] = vy + b * cy + c * ccy
    T[:, 2, 3] = vz + b * cz + c * ccz
    T[:, 3, 3] = 1.0
    return T
