"""Extending vsdemo from a file of one's own: a platform, a feature type, a law and a reference.

Each is a small class in this file, none touches the package, and each runs
through the one loop (``vsdemo.simulate`` or ``Simulation.run``) unchanged.
README, "Extending vsdemo", shows the same code. The assertions check what the
theory predicts: the decay rate of the proportional law, the least-squares
rest point of an under-actuated platform, the lag of a P law behind a ramp.
"""

import math

import numpy as np
import pytest

import vsdemo
from vsdemo import Simulation, load_scenario
from vsdemo.camera import PinholeCamera
from vsdemo.control.laws import Command, solve_least_squares
from vsdemo.control.reference import ReferenceBase
from vsdemo.features import observe
from vsdemo.features.registry import FEATURE_TYPES, FeatureType, registered
from vsdemo.geometry import exp_se3
from vsdemo.lessons import load_lesson
from vsdemo.robots.base import PlatformBase

#: the goal of every scenario here: the 20 cm square 0.75 m straight ahead
GOAL = [0.0, 0.0, 0.75, 0.0, 0.0, 0.0]
#: the start of the lesson "IBVS with four points" (m, deg)
LESSON_START = [0.15, -0.1, 1.0, 10.0, -10.0, 50.0]


def square_scenario(start, **sections):
    """The 20 cm square seen from ``start`` (tx, ty, tz in m, theta-u in deg), regulated to GOAL."""
    return load_scenario({"title": "extending", "target": {"kind": "square", "size": 0.2},
                          "start": {"cMo": list(start)}, "goal": {"cdMo": GOAL}, **sections})


def step_ratios(result):
    """||e_{k+1}|| / ||e_k|| at every step of a run."""
    return result.error_norm[1:] / result.error_norm[:-1]


# --------------------------------------------------------------------------- a platform: a camera on a rail


class Rail(PlatformBase):
    """A camera on a linear rail along its optical axis: 1 dof, command = the rail speed (m/s).

    State: (cMo, the rail position in m, 0 at the start). J = (0, 0, 1, 0, 0, 0)^T maps the speed to the
    camera twist; moving forward by q dt brings the target closer: cMo <- exp(-J q dt) cMo.
    """

    dof, command_labels, command_name = 1, ("rail_speed",), "rail speed"
    J = np.array([[0.0], [0.0], [1.0], [0.0], [0.0], [0.0]])  # rail speed -> camera twist (vz)

    def initial_state(self, start_cMo):
        return np.array(start_cMo, dtype=float), 0.0

    def camera_pose(self, state):
        return state[0]

    def jacobian(self, state):
        return self.J

    def camera_twist(self, state, command):
        return self.J @ command

    def step(self, state, command, dt):  # forward by q dt: cMo <- exp(-J q dt) cMo
        cMo, position = state
        return exp_se3(-(self.J @ command) * dt) @ cMo, position + float(command[0]) * dt

    def joints(self, state):
        return np.array([state[1]])


def test_a_camera_on_a_rail_reaches_a_goal_that_differs_only_by_depth_with_the_proportional_decay():
    scenario = square_scenario([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    result = vsdemo.simulate(scenario, platform=Rail())
    K = result.iterations
    assert result.converged and 100 < K < scenario.control.max_iterations
    assert result.final_cMo[2, 3] == pytest.approx(0.75, abs=1e-3)

    # the camera stays on its optical axis: no rotation, no x or y motion, only vz in the recorded twist
    np.testing.assert_allclose(result.cMo[:, :3, :3], np.broadcast_to(np.eye(3), (K + 1, 3, 3)), atol=1e-15)
    np.testing.assert_allclose(result.cMo[:, :2, 3], 0.0, atol=1e-15)
    assert result.command.shape == (K, 1) and result.command_labels == ("rail_speed",)
    assert result.command_name == "rail speed"
    np.testing.assert_allclose(result.velocity[:, [0, 1, 3, 4, 5]], 0.0, atol=0.0)
    np.testing.assert_allclose(result.velocity[:, 2], result.command[:, 0], rtol=0.0, atol=0.0)
    assert (result.command[:, 0] > 0.0).all()  # forward all the way: 1.0 m to 0.75 m, no overshoot

    # the joint is the distance travelled along the rail, measured from the start
    assert result.joints.shape == (K + 1, 1) and result.joints[0, 0] == 0.0
    np.testing.assert_allclose(result.joints[:, 0], 1.0 - result.cMo[:, 2, 3], atol=1e-12)
    np.testing.assert_allclose(result.joints[1:, 0], np.cumsum(result.command[:, 0]) * scenario.control.dt,
                               atol=1e-12)

    # e lies in the range of L J here, so de/dt = -lambda e: each step multiplies ||e|| by 1 - lambda dt
    c = scenario.control
    np.testing.assert_allclose(step_ratios(result)[-50:], 1.0 - c.gain * c.dt, rtol=1e-3)


def test_a_camera_on_a_rail_cannot_remove_a_lateral_offset_and_rests_at_the_least_squares_depth():
    scenario = square_scenario([0.05, 0.0, 1.0, 0.0, 0.0, 0.0], control={"max_iterations": 600})
    result = vsdemo.simulate(scenario, platform=Rail())
    assert result.stop_reason == "max_iterations" and result.iterations == 600
    assert result.final_error_norm > 100 * scenario.control.tolerance
    assert result.local_minimum
    np.testing.assert_allclose(result.cMo[:, 0, 3], 0.05, atol=1e-15)  # the offset is never reduced

    # the law does least squares over the one dof: it rests where sum ||X_i / Z - x*_i||^2 is smallest,
    # 1 / Z = sum X_i . x*_i / sum ||X_i||^2 with X_i the points' lateral coordinates (m), x*_i their goal image
    points = scenario.target.build().points[:, :2]
    lateral, goal_xy = points + (0.05, 0.0), points / 0.75
    best_depth = float((lateral * lateral).sum() / (lateral * goal_xy).sum())
    assert 0.75 < best_depth < 1.0
    assert result.final_cMo[2, 3] == pytest.approx(best_depth, abs=1e-5)


# --------------------------------------------------------------------------- a feature type: the image centroid


class ImageCentroid:
    """s = (xg, yg), the mean of the target points' normalised coordinates; L is the mean of their point rows:

    L_xg = (-<1/Z>, 0, <x/Z>, <x y>, -1 - <x^2>, <y>),  L_yg = (0, -<1/Z>, <y/Z>, 1 + <y^2>, -<x y>, -<x>).
    """

    labels = ("xg", "yg")
    uses_image = True  # measured in the image: pixel noise and calibration error act on it
    params_are_depths = False  # its params (x, y, 1/Z per point) are not plain depths

    def value(self, obs):
        return obs.xy.mean(axis=0)

    def params(self, obs):
        return np.column_stack([obs.xy, 1.0 / obs.points_c[:, 2]])

    def interaction(self, s, params):
        x, y, inv_z = params.T
        return np.array([[-inv_z.mean(), 0.0, (x * inv_z).mean(), (x * y).mean(), -1.0 - (x * x).mean(), y.mean()],
                         [0.0, -inv_z.mean(), (y * inv_z).mean(), 1.0 + (y * y).mean(), -(x * y).mean(), -x.mean()]])

    def error(self, s, s_star):
        return s - s_star


IMAGE_CENTROID = FeatureType(name="image_centroid", label="image centroid xg, yg", targets=("square", "polygon"),
                             build=lambda context: (ImageCentroid(),), measured_in_image=True)


def test_the_image_centroid_interaction_matches_finite_differences_at_random_poses():
    points_o = square_scenario(GOAL).target.build().points
    camera, feature, rng, h = PinholeCamera(), ImageCentroid(), np.random.default_rng(10), 1e-6

    def centroid_after(twist, cMo):  # the value once the camera moved by the twist for 1 s
        return feature.value(observe(exp_se3(-twist) @ cMo, cMo, points_o, camera))

    for _ in range(5):
        cMo = exp_se3(np.concatenate([rng.normal(0.0, 0.1, 3), rng.normal(0.0, 0.3, 3)]))
        cMo[2, 3] += 1.0
        obs = observe(cMo, cMo, points_o, camera)
        L = feature.interaction(feature.value(obs), feature.params(obs))
        numeric = np.column_stack([(centroid_after(h * d, cMo) - centroid_after(-h * d, cMo)) / (2 * h)
                                   for d in np.eye(6)])
        assert L.shape == (2, 6)
        np.testing.assert_allclose(L, numeric, atol=1e-7)


def test_a_feature_type_registered_from_a_test_runs_through_simulate_and_its_centroid_reaches_the_goal():
    with registered(IMAGE_CENTROID):
        scenario = square_scenario(LESSON_START, features={"type": "image_centroid"})
        result = vsdemo.simulate(scenario)
    assert "image_centroid" not in FEATURE_TYPES
    assert result.converged and result.feature_labels == ("xg", "yg")
    assert result.features.shape == (result.iterations + 1, 2)
    np.testing.assert_allclose(result.desired_features, 0.0, atol=1e-15)  # the square is centred at the goal
    assert np.linalg.norm(result.features[-1] - result.desired_features) < scenario.control.tolerance
    # two rows, rank 2: L L^+ = I, so the error decays at 1 - lambda dt at every step, not only at the end
    c = scenario.control
    np.testing.assert_allclose(step_ratios(result), 1.0 - c.gain * c.dt, rtol=1e-4)
    # two of six dofs fixed: the camera ends far from the goal pose although the centroid is there
    assert result.final_pose_error[0] > 0.1


# --------------------------------------------------------------------------- a law of one's own


class FastLaw:
    """q = -gain (L-hat J)^+ e, with the L-hat strategy of the law it replaces and no secondary task."""

    secondary = None

    def __init__(self, interaction, gain):
        self.interaction, self.gain = interaction, gain  # gain in 1/s

    def command(self, e, L_hat, J, t, k, dt, state=None, reference_rate=None):
        W = L_hat if J is None else L_hat @ J
        direction, condition = solve_least_squares(W, e)
        return Command(-self.gain * direction, condition)


def test_a_law_of_ones_own_with_twice_the_gain_halves_the_lessons_419_iterations():
    lesson = load_lesson("ibvs-four-points")
    sim = Simulation(lesson)
    sim.parts.law = FastLaw(sim.parts.law.interaction, gain=2 * lesson.control.gain)
    result = sim.run()
    baseline = vsdemo.simulate(lesson)
    assert baseline.iterations == 419 and result.converged
    # ||e_k|| = ||e_0|| (1 - 2 lambda dt)^k reaches 1e-4 after ln(0.469 / 1e-4) / -ln(0.96) = 207.3 steps
    c = lesson.control
    predicted = math.log(baseline.error_norm[0] / c.tolerance) / -math.log(1.0 - 2 * c.gain * c.dt)
    assert abs(result.iterations - predicted) < 2 and abs(result.iterations / 419 - 0.5) < 0.02
    np.testing.assert_allclose(result.velocity[0], 2 * baseline.velocity[0], rtol=1e-12)


# --------------------------------------------------------------------------- a reference of one's own


class Ramp(ReferenceBase):
    """s*(t) moving linearly from s_from (at time t0, s) to s_to (at t0 + duration), constant outside."""

    def __init__(self, s_from, s_to, duration, t0=0.0):
        self.s_from, self.s_to, self.duration, self.t0 = s_from, s_to, duration, t0
        self.rate = (s_to - s_from) / duration  # ds*/dt while moving, per s

    def at(self, t):
        fraction = (t - self.t0) / self.duration
        if fraction >= 1.0:
            return self.s_to, np.zeros_like(self.s_to)
        return self.s_from + max(fraction, 0.0) * (self.s_to - self.s_from), self.rate


def start_features(sim):
    """The features measured at the start of a built run (noise-free)."""
    p = sim.parts
    return p.task.value(p.sensor.observe(p.platform.camera_pose(p.start_state), noisy=False))


class UnfedRamp(Ramp):
    """The same ramp, declared as not moving: the loop gives the law no ds*/dt to feed forward."""

    moves = False


def test_a_reference_of_ones_own_is_followed_with_the_lag_of_a_proportional_law():
    lesson = load_scenario(load_lesson("ibvs-four-points").source, overrides={"control.gain": 4.0})
    sim = Simulation(lesson)
    s_goal, dt = sim.parts.reference.at(0.0)[0], lesson.control.dt
    # t0 = -dt: the ramp is one period under way at k = 0
    sim.parts.reference = ramp = UnfedRamp(start_features(sim), s_goal, duration=2.0, t0=-dt)
    result = sim.run()
    assert result.converged and result.t[-1] > 2.0
    np.testing.assert_allclose(result.features[-1], s_goal, atol=lesson.control.tolerance)

    k = round(1.0 / dt)  # t = 1 s, half way along the ramp
    to_reference = result.error_norm[k]
    to_goal = np.linalg.norm(result.features[k] - s_goal)
    assert to_reference < 0.25 * to_goal
    # a P law lags a ramp of rate r by (r / lambda)(1 - exp(-lambda t)) once it has caught up
    lam, rate = lesson.control.gain, np.linalg.norm(ramp.rate)
    assert to_reference == pytest.approx(rate / lam * (1.0 - math.exp(-lam * (1.0 + dt))), rel=0.02)


def test_a_moving_reference_is_fed_forward_and_followed_without_the_lag():
    lesson = load_scenario(load_lesson("ibvs-four-points").source, overrides={"control.gain": 4.0})
    sim = Simulation(lesson)
    s_goal, dt = sim.parts.reference.at(0.0)[0], lesson.control.dt
    sim.parts.reference = Ramp(start_features(sim), s_goal, duration=2.0, t0=-dt)
    result = sim.run()
    k = round(1.0 / dt)
    lagging = Simulation(lesson)
    lagging.parts.reference = UnfedRamp(start_features(lagging), s_goal, duration=2.0, t0=-dt)
    lag = lagging.run().error_norm[k]
    # q = -lambda W^+ e + W^+ ds*/dt: what remains is the curvature of the motion within a period
    assert result.converged and result.error_norm[k] < 0.05 * lag


def test_a_moving_reference_that_starts_at_the_start_features_is_followed_not_taken_as_converged():
    sim = Simulation(load_lesson("ibvs-four-points"))
    sim.parts.reference = Ramp(start_features(sim), sim.parts.reference.at(0.0)[0], duration=2.0)
    result = sim.run()
    assert result.iterations > round(2.0 / result.dt)
