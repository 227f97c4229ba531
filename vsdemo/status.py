"""What a run is doing, in words: the status line of the web app.

Pure functions of a recorded ``Result`` and an iteration index ``k``; the app
shows ``describe(result, k).text`` under its timeline, and ``vsdemo`` scripts
can print the same words. Nothing here draws, nothing here simulates.

At iteration k the run has measured s_k and (unless it stopped there) is about
to apply v_k; so the motion words ("retreating along the optical axis") read
v_k, and on the last frame the last applied velocity v_(K-1).

>>> import vsdemo
>>> from vsdemo.lessons import load_lesson
>>> result = vsdemo.simulate(load_lesson("ibvs-four-points"))
>>> describe(result, result.iterations).headline
'converged after 419 iterations (t = 16.76 s)'
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .robots.registry import rig_setup
from .sim import Result
from .sim.figures import steady_window

#: cond(L-hat) above this is called near-singular (point IBVS at 1 m sits near 100)
NEAR_SINGULAR_CONDITION = 1e3
#: a motion is "along the optical axis" when |vz| is this many times larger than the rest of the twist
AXIAL_DOMINANCE = 10.0
#: target kinds whose points are the features themselves (others have sample points on their outline)
POINT_TARGETS = ("square", "points", "polygon")
#: speeds below this (m/s, rad/s) count as no motion at all
STILL_SPEED = 1e-9
#: a stereo rig "keeps turning about its optical axis" above this |omega_z| (rad/s) ...
TURNING_OMEGA_Z = 1e-2
#: ... while ||s - s*|| changed by less than this fraction over the last TURNING_WINDOW steps
TURNING_ERROR_CHANGE = 0.01
TURNING_WINDOW = 10
#: the error "levels off" when it falls, over the last LEVELLING_WINDOW steps, this many times slower (in
#: log scale) than at its fastest so far, while still above 10 x the tolerance
LEVELLING_SLOWDOWN = 10.0
LEVELLING_WINDOW = 5


@dataclass(frozen=True)
class Status:
    """The words for one iteration of a run.

    ``kind`` is one machine word (start, converging, levelling, diverging, converged, diverged,
    behind_camera, singular, out_of_view, features_lost, joint_limit, max_iterations, noise_floor,
    local_minimum, secondary, completed); ``headline`` says it for a person; ``warnings`` add what else is
    happening (retreat, near-singular matrix, features outside the image);
    ``severity`` is ok | warning | failure, for colouring.
    """

    kind: str
    headline: str
    warnings: tuple[str, ...] = ()
    severity: str = "ok"

    @property
    def text(self) -> str:
        """Headline and warnings as one line."""
        return "; ".join((self.headline, *self.warnings))


def format_condition(cond: float) -> str:
    """A condition number for people: ``118.7``, ``4.35e+05``, ``inf`` when singular.

    >>> format_condition(118.70574), format_condition(4.3e5), format_condition(float("inf"))
    ('119', '4.3e+05', 'inf')
    """
    if not math.isfinite(cond):
        return "inf"
    return f"{cond:.3g}"


#: advancing along the optical axis warns only while the error is at least this share of its start value
ADVANCING_ERROR_SHARE = 0.1


def motion_along_optical_axis(v: np.ndarray) -> str | None:
    """``"retreating"`` (vz < 0) or ``"advancing"`` (vz > 0) when the twist is a pure optical-axis translation.

    Pure means |vz| is at least ``AXIAL_DOMINANCE`` times ||(vx, vy)|| and
    ||omega|| (1 m/s against 1 rad/s: at the one-metre scale of these scenes
    that compares displacements of the image points); None otherwise.

    >>> motion_along_optical_axis(np.array([0.0, 0.0, -0.75, 0.0, 0.0, 1e-16]))
    'retreating'
    >>> motion_along_optical_axis(np.array([0.01, -0.04, -0.06, 0.07, 0.0, 0.5])) is None
    True
    """
    vz = float(v[2])
    if abs(vz) <= STILL_SPEED:
        return None
    rest = max(math.hypot(float(v[0]), float(v[1])), float(np.linalg.norm(v[3:])))
    if abs(vz) < AXIAL_DOMINANCE * rest:
        return None
    return "retreating" if vz < 0 else "advancing"


def velocity_index(result: Result, k: int) -> int | None:
    """The velocity that goes with frame k: v_k while the run goes on, the last applied one at the end."""
    n = len(result.velocity)
    if n == 0:
        return None
    return min(k, n - 1)


def stalled(result: Result, k: int) -> bool:
    """True when the camera has (nearly) stopped at iteration k while the error has not vanished.

    The rule of ``Result.local_minimum`` applied at one iteration, against the
    fastest speed so far (a run that later speeds up does not make its early
    motion look still): ||v_k|| / max_(j<=k) ||v_j|| < 0.01 ||e_k|| / ||e_0||,
    and ||e_k|| > 10 x tolerance.
    """
    i = velocity_index(result, k)
    if i is None or result.error_norm[0] == 0.0:
        return False
    speeds = np.linalg.norm(result.velocity[:i + 1], axis=1)
    top = float(speeds.max())
    if top == 0.0:
        return False
    error_ratio = float(result.error_norm[k] / result.error_norm[0])
    return bool(speeds[i] / top < 0.01 * error_ratio
                and result.error_norm[k] > 10 * result.scenario.control.tolerance)


def levelling_slowdown(result: Result, k: int) -> float | None:
    """How many times slower ||e|| falls over the last ``LEVELLING_WINDOW`` steps than over the fastest such
    window so far (a rate in log scale: an exponential decay keeps it at 1); None before two windows, for a
    reference or a target that moves (the error is then a tracking error), or when the error never fell."""
    if k < 2 * LEVELLING_WINDOW or _tracking_error(result):
        return None
    e = np.asarray(result.error_norm[:k + 1], dtype=float)
    if not np.all(np.isfinite(e)) or np.any(e <= 0.0):
        return None
    log_e = np.log(e)
    rates = log_e[:-LEVELLING_WINDOW] - log_e[LEVELLING_WINDOW:]  # the fall over each window of steps
    top = float(rates.max())
    if top <= 0.0:
        return None
    return top / max(float(rates[-1]), 1e-300)


def levelling(result: Result, k: int) -> bool:
    """True when the error levels off at iteration k above 10 x the tolerance (``levelling_slowdown``)."""
    slowdown = levelling_slowdown(result, k)
    return bool(slowdown is not None and slowdown > LEVELLING_SLOWDOWN
                and result.error_norm[k] > 10 * result.scenario.control.tolerance)


def _tracking_error(result: Result) -> bool:
    """Is e a tracking error: a target that moves on its own, or a planned reference s*(t)?"""
    return result.tracking or "planning" in result.sections


def _following(result: Result) -> str:
    """What a run with a tracking error does, in words."""
    return "tracking the moving target" if result.tracking else "following the planned reference s*(t)"


def fixed_camera(result: Result) -> bool:
    """Does the run move the target before a fixed camera (eye-to-hand: ``Result.moving`` is "target")?"""
    return result.moving == "target"


def camera_twist(result: Result, i: int) -> np.ndarray:
    """The camera twist that step i amounts to, relative to the target (camera frame): the recorded
    ``velocity``, whatever the platform was commanded (eye-to-hand: the flange's twist v_e moves the
    target, which is the camera moving by ``v = -cVo v_e``), so the words describe the relative motion."""
    return result.velocity[i]


def warnings_at(result: Result, k: int, describe_motion: bool = True) -> tuple[str, ...]:
    """What else is happening at iteration k: motion along the optical axis, a near-singular L-hat, lost features.

    ``describe_motion=False`` (a run at rest) leaves the motion words out: the last micrometres per
    second of a stopped run are no motion to speak of.
    """
    out = []
    i = velocity_index(result, k)
    if i is not None and describe_motion:
        v = camera_twist(result, i)
        motion = motion_along_optical_axis(v)
        if fixed_camera(result) and motion == "retreating":
            out.append(f"the target moves away along the optical axis (as a camera retreating at vz = "
                       f"{v[2]:+.3g} m/s, no rotation)")
        elif fixed_camera(result) and motion == "advancing" and _past_the_goal_depth(result, k):
            out.append(f"the target moves into the camera along the optical axis (as a camera advancing at "
                       f"vz = {v[2]:+.3g} m/s, no rotation)")
        elif motion == "retreating":
            out.append(f"retreating along the optical axis (vz = {v[2]:+.3g} m/s, no rotation)")
        elif motion == "advancing" and _past_the_goal_depth(result, k):
            out.append(f"advancing along the optical axis into the target (vz = {v[2]:+.3g} m/s, no rotation)")
    cond = float(result.condition[k])
    if math.isfinite(cond) and cond > NEAR_SINGULAR_CONDITION:
        out.append(f"interaction matrix near-singular (condition number {format_condition(cond)})")
    if _rig(result) and i is not None:
        turning = turning_about_optical_axis(result, k)
        if turning is not None:
            out.append(turning)
    outside = result.n_points - int(result.in_view[k])
    if outside > 0 and _rig(result):
        out.append("the point is outside an image of the rig")
    elif outside > 0:
        if result.scenario.target.kind in POINT_TARGETS:
            out.append(f"{outside} of {result.n_points} points outside the image")
        else:  # the points of a circle, sphere, cylinder or line set are samples of its outline, not features
            out.append(f"part of the {result.scenario.target.kind} outside the image "
                       f"({outside} of {result.n_points} sample points)")
    return tuple(out)


def _past_the_goal_depth(result: Result, k: int) -> bool:
    """Is the target's origin already as close along the optical axis as at the goal (or closer), with most
    of the error still to go? Advancing then runs into the target (the half turn with L(s*)). Advancing
    from farther is the approach a nearer goal asks for, and advancing with the error nearly gone (the last
    micrometres at the goal, or a camera that follows its trajectory with the task held) is no warning."""
    goal_depth = float(result.scenario.cdMo[2, 3])
    e0 = float(result.error_norm[0])
    return (float(result.cMo[k][2, 3]) <= goal_depth * (1.0 + 1e-9)
            and e0 > 0.0 and float(result.error_norm[k]) >= ADVANCING_ERROR_SHARE * e0)


def _rig(result: Result) -> bool:
    """Is it a stereo rig's run (its error in pixels, its own symptoms: its JSON's "stereo" section)?"""
    return "stereo" in result.sections


def turning_about_optical_axis(result: Result, k: int) -> str | None:
    """The stereo study's symptom at iteration k: omega_z stays while the image error does not change."""
    i = velocity_index(result, k)
    if i is None or k < TURNING_WINDOW:
        return None
    omega_z = float(result.command[i, 5])
    norms = result.error_norm[k - TURNING_WINDOW:k + 1]
    if abs(omega_z) < TURNING_OMEGA_Z or not norms.max() > 0:
        return None
    if (norms.max() - norms.min()) / norms.max() > TURNING_ERROR_CHANGE:
        return None
    return (f"the rig keeps turning about its optical axis (ωz = {omega_z:+.3g} rad/s) while ||s - s*|| stays at "
            f"{float(result.error_norm[k]):.3g} px")


def _secondary_words(result: Result) -> tuple[str, str]:
    """(what the secondary task does, how the run went) in words: the stereo study's circle, the course's
    trajectory following, or joint-limit avoidance."""
    secondary = result.scenario.secondary
    if secondary is None:
        return "circling the point", "positioning, then the secondary task"
    if secondary.kind == "trajectory":
        v = np.array(secondary.velocity)
        return (f"following v = {_twist_words(v)} in the null space of the task",
                "the task held while the camera follows its trajectory")
    return "joint-limit avoidance in the null space", "the task with joint-limit avoidance"


def _twist_words(v: np.ndarray) -> str:
    parts = [f"{name} = {value:+.3g} {unit}" for name, value, unit in
             zip(("vx", "vy", "vz", "wx", "wy", "wz"), np.concatenate([v[:3], np.degrees(v[3:])]),
                 ("m/s",) * 3 + ("deg/s",) * 3) if value != 0.0]
    return "(" + ", ".join(parts) + ")"


def _secondary_active(result: Result, k: int) -> bool:
    """Does the secondary task act at measurement k (a run with one)?"""
    active = result.series.get("secondary_active")
    return active is not None and bool(active[min(k, len(active) - 1)])


def error_words(result: Result, norm: float) -> str:
    """``||e|| = 0.469``, or for a stereo rig ``||s - s*|| = 5.23 px`` (its error is in pixels)."""
    return f"||s - s*|| = {norm:.3g} px" if _rig(result) else f"||e|| = {norm:.3g}"


def _stereo_at_rest(result: Result, norm: float, when: str = "") -> str:
    """The words of a stereo rig that stopped short of its goal, with the cause when the rig is miscalibrated."""
    setup = rig_setup(result.scenario)
    miscalibrated = setup is not None and setup.miscalibrated
    cause = ": the true rig cannot reach the desired pair (its calibration error)" if miscalibrated else ""
    return f"at rest{when} with {error_words(result, norm)}{cause}"


def _final(result: Result) -> tuple[str, str, str]:
    """(kind, headline, severity) of the last frame, from the stop reason."""
    n, t = result.iterations, result.time
    after = f"after {n} iteration{'s' if n != 1 else ''} (t = {t:.2f} s)"
    reason = result.stop_reason
    if reason == "converged":
        return "converged", f"converged {after}", "ok"
    if reason == "diverged":
        runaway = "the target ran away from the camera" if fixed_camera(result) else \
            "the camera ran away from the target"
        return "diverged", f"diverged {after}: {runaway}", "failure"
    if reason == "behind_camera":
        return "behind_camera", f"stopped because the target went behind the camera {after}", "failure"
    if reason == "singular":
        cond = format_condition(float(result.condition[-1]))
        return ("singular", f"stopped: interaction matrix singular (condition number {cond}) {after}", "failure")
    if reason == "out_of_view":
        return "out_of_view", f"stopped: features left the image {after}", "failure"
    if reason == "features_lost":
        why = result.extra.get("lost_reason", "a measurement failed")
        return "features_lost", f"stopped: features lost ({why}) {after}", "failure"
    if reason == "joint_limit":
        why = result.extra.get("limit_reason", "a joint at its limit")
        return "joint_limit", f"stopped at a joint limit {after}: the next step would put {why}", "failure"
    rig_run = _rig(result)
    if "secondary_active" in result.series and reason == "max_iterations":
        return ("completed", f"ran its {n} iterations ({_secondary_words(result)[1]}; t = {t:.2f} s): "
                f"{error_words(result, result.final_error_norm)}", "ok")
    if rig_run and result.local_minimum:
        return "local_minimum", _stereo_at_rest(result, result.final_error_norm, f" {after}"), "warning"
    if result.local_minimum:
        return ("local_minimum", f"local minimum: the camera stopped with ||e|| = {result.final_error_norm:.3g} "
                f"{after}", "failure")
    if result.tracking and reason == "max_iterations":  # a target that keeps moving: the run has no end
        window = steady_window(result)
        last = np.asarray(result.error_norm[-window:], dtype=float)
        return ("tracking", f"{_following(result)} for {n} iterations (t = {t:.2f} s): steady error "
                f"||e|| = {float(np.mean(last)):.3g} on average, at most {float(np.max(last)):.3g} "
                f"(the last {window} iterations)", "ok")
    floor = noise_floor(result)
    if floor is not None:
        level, window, source = floor
        return ("noise_floor", f"not converged at max_iterations {after}: ||e|| levelled off at {level:.2g} "
                f"(mean of the last {window} iterations), above the tolerance "
                f"{result.scenario.control.tolerance:g}: {source} keeps it there", "warning")
    return "max_iterations", f"not converged at max_iterations {after}: " \
        f"{error_words(result, result.final_error_norm)}", "warning"


def noise_floor(result: Result) -> tuple[float, int, str] | None:
    """(level, window, source) when measurement noise holds ||e|| above the tolerance: the run used all its
    iterations, its noise is on, and ||e|| no longer falls (the mean of the last quarter of the run is more
    than half the mean of the quarter before). None otherwise, or for a run too short to tell."""
    scenario = result.scenario
    if result.stop_reason != "max_iterations" or result.local_minimum or _rig(result):
        return None
    sources = []
    if scenario.noise.pixel_sigma > 0:
        sources.append(f"pixel noise of {scenario.noise.pixel_sigma:g} px (noise.pixel_sigma)")
    if scenario.measurement.source == "image" and scenario.measurement.image_noise > 0:
        sources.append(f"image noise of {scenario.measurement.image_noise:g} gray levels (measurement.image_noise)")
    window = len(result.error_norm) // 4
    if not sources or window < 20:
        return None
    last = float(np.mean(result.error_norm[-window:]))
    before = float(np.mean(result.error_norm[-2 * window:-window]))
    if not (last > scenario.control.tolerance and last > 0.5 * before):
        return None
    return last, window, " and ".join(sources)


def describe(result: Result, k: int) -> Status:
    """The status of a run at iteration k (0 <= k <= result.iterations).

    >>> import vsdemo
    >>> from vsdemo.lessons import load_lesson
    >>> result = vsdemo.simulate(load_lesson("rotation-180"))
    >>> describe(result, 0).text
    'start: ||e|| = 0.754; retreating along the optical axis (vz = -0.75 m/s, no rotation)'
    >>> describe(result, 10).headline
    'converging: ||e|| = 0.622'
    """
    k = int(min(max(k, 0), result.iterations))
    # a run that converged is done: its last micrometres per second are no motion to warn about (scheme A of
    # the SCARA ended "retreating along the optical axis (vz = -5.69e-05 m/s)" in orange)
    at_rest = (result.local_minimum or result.converged) if k == result.iterations else stalled(result, k)
    warnings = warnings_at(result, k, describe_motion=not at_rest)
    if k == result.iterations:
        kind, headline, severity = _final(result)
        link = virtual_link_words(result)
        return Status(kind, headline, warnings + ((link,) if link else ()), severity)
    norm = float(result.error_norm[k])
    if _secondary_active(result, k):
        return Status("secondary", f"secondary task: {_secondary_words(result)[0]}, {error_words(result, norm)}",
                      warnings,
                      "warning" if warnings else "ok")
    if stalled(result, k) and _rig(result):
        return Status("local_minimum", _stereo_at_rest(result, norm), warnings, "warning")
    if stalled(result, k):
        return Status("local_minimum", f"local minimum: velocity ~ 0 while ||e|| = {norm:.3g}", warnings, "failure")
    if k == 0:  # nothing has happened yet: no claim about where the run goes
        return Status("start", f"start: {error_words(result, norm)}", warnings, "warning" if warnings else "ok")
    if _tracking_error(result):  # e is a tracking error: it rises and falls as the reference moves
        return Status("tracking", f"{_following(result)}: {error_words(result, norm)}", warnings,
                      "warning" if warnings else "ok")
    if norm > float(result.error_norm[k - 1]):
        return Status("diverging", f"error growing: {error_words(result, norm)}", warnings, "warning")
    if levelling(result, k):
        slowdown = levelling_slowdown(result, k)
        return Status("levelling", f"levelling off: {error_words(result, norm)}, falling "
                                   f"{slowdown:.0f} times slower than at its fastest", warnings, "warning")
    return Status("converging", f"converging: {error_words(result, norm)}", warnings,
                  "warning" if warnings else "ok")


def summary(result: Result) -> Status:
    """The status of a whole run: its last frame."""
    return describe(result, result.iterations)


def virtual_link_words(result: Result) -> str | None:
    """The virtual link the run's features leave at the goal (course 001: the kernel of L(s*), its class
    N and its motions, ``features/virtual_links.py``), in words; None when they fix all six degrees of
    freedom or for a stereo rig. Computed once per run and kept with it."""
    if hasattr(result, "_virtual_link"):
        return result._virtual_link  # type: ignore[attr-defined,no-any-return]
    words = None
    if not _rig(result):
        from .features.virtual_links import goal_virtual_link
        from .scenario import ScenarioError

        try:
            words = joint_freedom_words(result) if result.joints is not None else None
            if result.joints is None:
                link = goal_virtual_link(result.scenario)
                words = link.summary if link.dimension > 0 else None
        except (ValueError, ScenarioError, np.linalg.LinAlgError, AttributeError):
            words = None
    object.__setattr__(result, "_virtual_link", words)
    return words


def joint_freedom_words(result: Result) -> str | None:
    """What a robot's joints leave free at the end of the run: the kernel of W = L(s*) J(q) in joint space
    (J: the camera twist per joint velocity at the final joints), in words; None when W has full column rank
    (nothing is free: a pan-tilt head's 2 x 2 W on one point). The kernel of L(s*) alone (the camera's
    virtual link) names motions a head that cannot translate cannot make (issue 24). A kernel direction the
    camera does not see (J k = 0) is the arm's self-motion; the others move the camera along the virtual
    link, within what the joints can do."""
    from .features.virtual_links import RTOL
    from .sim.build import build

    parts = build(result.scenario)
    s_star = parts.reference.at(0.0)[0]
    L = parts.task.interaction(s_star, parts.params_star)
    J = parts.platform.joint_jacobian(np.asarray(result.joints[-1], dtype=float))
    _, S, Vt = np.linalg.svd(L @ J)
    rank = int((S > RTOL * S[0]).sum()) if S.size and S[0] > 0 else 0
    K = Vt[rank:].T  # (dof, dof - rank): the joint velocities W sends to zero
    if K.shape[1] == 0:
        return None
    seen = int(np.linalg.matrix_rank(J @ K, tol=RTOL * max(1.0, float(np.linalg.norm(J)))))
    n, dof = K.shape[1], J.shape[1]
    head = (f"the {dof} joints leave {n} motion{'s' if n != 1 else ''} free (the kernel of L(s*) J at the "
            f"final joints): ")
    if not seen:
        return head + ("the arm's self-motion, which the camera does not see" if n == 1 else
                       "the arm's self-motions, which the camera does not see")
    if seen == n:
        return head + ("it moves" if n == 1 else "they move") + " the camera without changing s*"
    return head + (f"{n - seen} the arm's self-motion (the camera does not see it), {seen} moving the camera "
                   "without changing s*")
