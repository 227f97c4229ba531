"""Searching for start poses where IBVS with L(s) stops in a local minimum.

Course 001 ("Possible local minima"): with ``v = -lambda L(s)^+ (s - s*)`` and
more features than degrees of freedom (k > 6), the camera stops wherever
``s - s*`` lies in the kernel of ``L(s)^+``: the velocity vanishes while the
error does not. With the constant ``L(s*)^+`` such points are much rarer.

``find_local_minima`` draws seeded random start poses around a scenario's goal,
runs IBVS with L(s), and keeps the starts that end in a local minimum (see
``Result.local_minimum``), also running L(s*) from each of them. It is what
``vsdemo find-local-minimum`` runs; the lesson ``local-minimum`` gives the
command line that found its start.
"""

from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np

from .geometry import inverse, pose_to_vector
from .scenario import Scenario, ScenarioError
from .sim import Simulation, simulate


def random_start(rng: np.random.Generator, max_tilt_deg: float = 70.0, distance: tuple[float, float] = (0.5, 1.5),
                 aim_offset: float = 0.05) -> np.ndarray:
    """A start pose cMo for a target lying in the object's z = 0 plane, seen from its -z side.

    The camera is placed ``distance`` metres from the object origin, in a
    direction up to ``max_tilt_deg`` away from the plate's normal; it looks at a
    point within ``aim_offset`` m of the origin, with any roll about its optical
    axis (the roll is what makes image-based control hard).
    """
    tilt = math.radians(rng.uniform(0.0, max_tilt_deg))
    azimuth = rng.uniform(-math.pi, math.pi)
    direction = np.array([math.sin(tilt) * math.cos(azimuth), math.sin(tilt) * math.sin(azimuth), -math.cos(tilt)])
    position = rng.uniform(*distance) * direction
    aim = np.append(rng.uniform(-aim_offset, aim_offset, size=2), 0.0)
    z = aim - position
    z /= np.linalg.norm(z)
    helper = np.array([0.0, 1.0, 0.0]) if abs(z[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    roll = rng.uniform(-math.pi, math.pi)
    x, y = math.cos(roll) * x + math.sin(roll) * y, -math.sin(roll) * x + math.cos(roll) * y
    oMc = np.eye(4)
    oMc[:3, :3] = np.column_stack([x, y, z])
    oMc[:3, 3] = position
    return inverse(oMc)


def find_local_minima(base: Scenario, trials: int = 200, seed: int = 0, max_tilt_deg: float = 70.0,
                      progress: Callable[[int, int], None] | None = None) -> dict[str, Any]:
    """Random starts (seeded) where IBVS with L(s) ends in a local minimum, and what L(s*) does from them.

    Starts where a target point is behind the camera or outside the image are
    skipped (they are not a fair start for image-based control).
    """
    rng = np.random.default_rng(seed)
    found = []
    tried = 0
    template = Simulation(base)
    for trial in range(trials):
        cMo = random_start(rng, max_tilt_deg)
        if template.count_in_view(cMo[None])[0] < template.points_o.shape[0]:
            if progress:
                progress(trial + 1, len(found))
            continue
        start = [round(float(c), 4) for c in pose_to_vector(cMo)]
        try:
            scenario = base.with_overrides({"start.cMo": start, "control.interaction": "current"})
        except ScenarioError:
            continue
        tried += 1
        result = simulate(scenario)
        if result.local_minimum:
            desired = simulate(base.with_overrides({"start.cMo": start, "control.interaction": "desired"}))
            found.append({
                "trial": trial,
                "start_cMo": start,
                "current": {"stop_reason": result.stop_reason, "final_error_norm": result.final_error_norm,
                            "final_speed": float(np.linalg.norm(result.velocity[-1]))},
                "desired": {"stop_reason": desired.stop_reason, "iterations": desired.iterations},
            })
        if progress:
            progress(trial + 1, len(found))
    return {"base": base.source, "trials": trials, "seed": seed, "max_tilt_deg": max_tilt_deg, "starts_in_view": tried, "local_minima": found}
