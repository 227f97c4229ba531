"""vsdemo: a teaching demonstrator for visual servoing.

Headless use, from a script or a notebook::

    import vsdemo
    scenario = vsdemo.load_scenario("lessons/ibvs-four-points.toml")
    result = vsdemo.simulate(scenario)
    print(result.stop_reason, result.iterations)
    result.to_dict()          # the JSON structure of `vsdemo run --json`
"""

from .scenario import Scenario, ScenarioError, load_scenario
from .sim import Result, Simulation, simulate

__version__ = "0.1.0"

__all__ = ["Scenario", "ScenarioError", "load_scenario", "Result", "Simulation", "simulate", "__version__"]
