"""The thresholds at which a simulated run stops, shared by the single-camera loop (vsdemo/sim.py),
the stereo loop (vsdemo/stereo.py) and the scenario checks (vsdemo/scenario.py)."""

#: a target point closer than this to the camera plane counts as behind it (m)
MIN_DEPTH = 1e-3
#: a run is "diverged" when the camera is this many times farther from the target than at the start
DIVERGENCE_FACTOR = 100.0
