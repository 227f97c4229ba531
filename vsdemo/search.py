"""Searching for start poses where IBVS with L(s) stops in a local minimum: a sweep of random starts.

Course 001 ("Possible local minima"): with ``v = -lambda L(s)^+ (s - s*)`` and
more features than degrees of freedom (k > 6), the camera stops wherever
``s - s*`` lies in the kernel of ``L(s)^+``: the velocity vanishes while the
error does not. With the constant ``L(s*)^+`` such points are much rarer.

``find_local_minima`` draws seeded random start poses around a scenario's goal
(``sweep.random_start``: the draws of ``vsdemo sweep --random N --seed S``),
keeps those that see every target point, sweeps them with IBVS and L(s), and
sweeps the starts that end in a local minimum (``Result.local_minimum``) again
with L(s*). It is what ``vsdemo find-local-minimum`` runs; the lesson
``local-minimum`` gives the command line that found its start.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

from .scenario import Scenario
from .sim import Simulation
from .sweep import plan_sweep, random_start, run_sweep, start_vector

__all__ = ["find_local_minima", "random_start", "starts_in_view", "summary"]


def starts_in_view(base: Scenario, trials: int = 200, seed: int = 0,
                   max_tilt_deg: float = 70.0) -> tuple[list[int], list[list[float]]]:
    """The seeded random starts of ``find_local_minima`` that see every target point: their trial numbers
    and their start vectors. Starts where a target point is behind the camera or outside the image are
    not a fair start for image-based control."""
    rng = np.random.default_rng(seed)
    template = Simulation(base)
    n_points = template.points_o.shape[0]
    trial_numbers, starts = [], []
    for trial in range(trials):
        cMo = random_start(rng, max_tilt_deg)
        if template.count_in_view(cMo[None])[0] == n_points:
            trial_numbers.append(trial)
            starts.append(start_vector(cMo))
    return trial_numbers, starts


def find_local_minima(base: Scenario, trials: int = 200, seed: int = 0, max_tilt_deg: float = 70.0,
                      progress: Callable[[int], None] | None = None, client: Any = None) -> dict[str, Any]:
    """Random starts (seeded) where IBVS with L(s) ends in a local minimum, and what L(s*) does from them.

    Only the starts that see every target point are run (``starts_in_view``). ``progress(n)``: n more of
    them run; ``client``: a Dask client to run the sweeps on.
    """
    trial_numbers, starts = starts_in_view(base, trials, seed, max_tilt_deg)
    found: list[dict[str, Any]] = []
    tried = 0
    if starts:
        current_law = base.with_overrides({"control.interaction": "current"})
        current = run_sweep(plan_sweep(current_law, starts=np.array(starts)), client=client, progress=progress).columns
        fair = ~((current["stop_reason"] == "behind_camera") & (current["iterations"] == 0))
        tried = int(np.count_nonzero(fair))
        stuck = np.flatnonzero(current["local_minimum"] & fair)
        if len(stuck):
            desired = run_sweep(plan_sweep(base.with_overrides({"control.interaction": "desired"}),
                                           starts=np.array(starts)[stuck]), client=client).columns
            for j, i in enumerate(stuck):
                found.append({
                    "trial": trial_numbers[i],
                    "start_cMo": starts[i],
                    "current": {"stop_reason": str(current["stop_reason"][i]),
                                "final_error_norm": float(current["final_error_norm"][i]),
                                "final_speed": float(current["final_speed"][i])},
                    "desired": {"stop_reason": str(desired["stop_reason"][j]),
                                "iterations": int(desired["iterations"][j])},
                })
    return {"base": base.source, "trials": trials, "seed": seed, "max_tilt_deg": max_tilt_deg,
            "starts_in_view": tried, "local_minima": found}


def summary(report: dict[str, Any]) -> str:
    """The search in one line: how many starts were fair, how many ended in a local minimum, what L(s*) did.

    >>> summary({"trials": 200, "starts_in_view": 191, "local_minima": [
    ...     {"desired": {"stop_reason": "converged"}}, {"desired": {"stop_reason": "out_of_view"}}]})
    '200 random starts, 191 with every point in view: 2 end in a local minimum of IBVS with L(s) (1.0 %); from them L(s*) converges in 1'
    """
    found = report["local_minima"]
    fair = report["starts_in_view"]
    share = f" ({100 * len(found) / fair:.1f} %)" if fair else ""
    line = (f"{report['trials']} random starts, {fair} with every point in view: {len(found)} end in a local "
            f"minimum of IBVS with L(s){share}")
    if found:
        converged = sum(f["desired"]["stop_reason"] == "converged" for f in found)
        line += f"; from them L(s*) converges in {converged}"
    return line
