"""Shared thresholds: where a simulated run stops, and how much work a scenario may ask for.

The stop thresholds are shared by the single-camera loop (vsdemo/sim/loop.py), the stereo loop
(vsdemo/stereo.py) and the scenario checks (vsdemo/scenario.py). The work limits are checked before any
work starts (vsdemo/scenario.py, and ``vsdemo run --json`` in vsdemo/cli.py); each refusal names the key
to lower. Every lesson stays far within them: 7 levels of nesting, 6 target points, a 640 x 480 measured
image for at most 2000 iterations (6.1e8 pixels), a JSON result estimated at 2.5 MB at most (README, "Limits").
"""

#: a target point closer than this to the camera plane counts as behind it (m)
MIN_DEPTH = 1e-3
#: a run is "diverged" when the camera is this many times farther from the target than at the start
DIVERGENCE_FACTOR = 100.0

#: tables and arrays nested in a scenario (a file, or a table given from Python)
MAX_NESTING = 32
#: points of a target of kind "points" or "polygon"
MAX_TARGET_POINTS = 1000
#: pixels of one measured image (measurement.source = "image"), camera.width x camera.height: 4096 x 4096
MAX_MEASURED_IMAGE_PIXELS = 4096 * 4096
#: pixels rendered and measured over a measured-image run, camera.width x camera.height x max_iterations
#: (a 640 x 480 image for 16,000 iterations, a 1920 x 1080 one for 2,400; about 40 ns per pixel here)
MAX_MEASURED_PIXEL_ITERATIONS = 5 * 10**9
#: bytes of the JSON result of ``vsdemo run --json``, estimated before the run as an upper bound (a
#: 4-point run of 96,000 iterations)
MAX_JSON_BYTES = 100 * 10**6
#: iterations of one run simulated by the web app (a server shared by a class keeps every run in memory, about
#: 2 KB an iteration for four points; `vsdemo run` has no such limit); ten times the longest lesson's 2000
APP_MAX_ITERATIONS = 20_000
