"""The servo loop: from a Scenario to a recorded Result.

Loop semantics (DESIGN.md), at iteration k = 0, 1, ...:

1. the geometry is checked at pose k: a target point at Z <= 1 mm stops the run
   (``behind_camera``); non-finite numbers or a camera-target distance above
   100 times its initial value stop it (``diverged``);
2. the features s_k are measured at pose k and recorded, with L-hat_k and its
   condition number;
3. the run stops with ``iterations = k`` when ||s_k - s*|| < tolerance
   (``converged``), when a feature left the image and ``stop_out_of_view`` is
   set (``out_of_view``), when k = max_iterations (``max_iterations``), or when
   cond(L-hat_k) > max_condition (``singular``);
4. otherwise the law computes v_k and the platform (the free-flying camera,
   ``robots/free_camera.py``) applies it for dt as a constant twist:
   ``cMo <- exp(-v_k dt) @ cMo`` (= inverse(exp(v dt)) cMo). With
   ``camera.mount = "eye_to_hand"`` the camera is fixed and the target rides on
   a free-flying end-effector: its twist is ``v_e = -eVc v_k`` (computed with
   the camera pose the controller believes in) and ``cMo <- cMo exp(v_e dt)``;
   the recorded velocities are then the end-effector's.

So a result holds iterations + 1 measurements and iterations velocities.

A scenario with ``camera.model = "stereo"`` runs the stereo study's loop
(``vsdemo.stereo.simulate_stereo``, the same semantics) and comes back as a
``StereoRun``: the same Result, with ``cMo`` the object in the end-effector
frame, the features the raw pixel pair (u_l, v_l, u_r, v_r) and its error
s - s* in pixels, whatever the law's own feature.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Callable

import numpy as np

from .camera import PinholeCamera, transform_points
from .control.gains import AdaptiveGain, ConstantGain
from .control.estimation import learn_interaction, relative_error
from .control.laws import ServoLaw
from .features import (ImagePoints, LogDepth, Observation, OriginPoint, PixelPoints, Points3D, Task, ThetaU,
                       Translation, observe)
from .features.lines import CylinderLimbs, Lines
from .features.moments import EllipseMoments, PolygonMoments, plane_parameters, polygon_moments
from .features.points import PolarPoints, SphericalPoints, UnifiedPoints
from .features.segments import Segments
from .geometry import exp_se3, inverse, pose, thetau_from_rotation, twist_transform
from .robots import FreeFlyingCamera
from .limits import DIVERGENCE_FACTOR, MIN_DEPTH
from .scenario import Scenario, ScenarioError
from . import stereo
from .targets import Target

Array = np.ndarray

#: why a feature type can be undefined at the goal, for the message
UNDEFINED_AT_GOAL = {
    "points_polar": "(a point at the principal point has no angle theta)",
    "moments": "(a centrally symmetric target, such as a square, has no invariants r1, r2 nor orientation: "
               "use a polygon without symmetry)",
    "moments_cog_area_alpha": "(a target with no principal axis, such as a square seen head-on, has no "
                              "orientation alpha: use a polygon)",
}



def build_task(scenario: Scenario, target: Target) -> Task:
    """The features a scenario's law regulates (README, "Laws and their features")."""
    control = scenario.control
    n = target.n_points
    if control.law == "pbvs":
        return Task([Translation(control.pbvs_translation), ThetaU(control.pbvs_rotation)])
    if control.law == "2.5d":
        return Task([OriginPoint(), LogDepth(), ThetaU("cdRc")])
    kind = scenario.features
    if kind == "points" and scenario.camera.xi != 0.0:
        return Task([UnifiedPoints(n, scenario.camera.xi)])
    if kind == "points":
        return Task([ImagePoints(n)])
    if kind == "points_pixels":
        return Task([PixelPoints(n, scenario.believed_camera)])
    if kind == "points_3d":
        return Task([Points3D(n)])
    if kind == "points_polar":
        return Task([PolarPoints(n)])
    if kind == "points_spherical":
        return Task([SphericalPoints(n)])
    if kind in ("segments", "segments_normalized"):
        return Task([Segments(target.edges, normalized=kind == "segments_normalized")])
    if kind == "lines":
        if target.lines is not None:
            return Task([Lines(target.lines[:, :3], target.lines[:, 3:])])
        ends = np.array(target.edges)
        return Task([Lines(target.points[ends[:, 0]], target.points[ends[:, 1]] - target.points[ends[:, 0]])])
    if kind == "ellipse":
        return Task([EllipseMoments(target.kind, target.center, target.radius,
                                    target.normal if target.normal is not None else np.array([0.0, 0.0, 1.0]))])
    if kind == "cylinder":
        return Task([CylinderLimbs(target.center, target.direction, target.radius)])
    if kind in ("moments", "moments_cog_area_alpha"):
        # the normalised area an = Z* sqrt(a* / a) needs the goal's depth and image area
        cdMo = scenario.cdMo
        goal = observe(cdMo, cdMo, target.points, scenario.camera, None if scenario.calibration.is_exact
                       else scenario.believed_camera)
        area = float(polygon_moments(goal.xy, 0)[0, 0])
        depth = 1.0 / plane_parameters(cdMo, target.normal, target.points[0])[2]
        family = "moments" if kind == "moments" else "cog_area_alpha"
        return Task([PolygonMoments(target.points, target.normal, family, desired_depth=depth, desired_area=area)])
    raise ValueError(f"unknown feature type {kind!r}")


def build_law(scenario: Scenario, task: Task, s_star: Array, params_star: list[Array],
              simulation: "Simulation") -> ServoLaw:
    c = scenario.control
    learned = None
    if c.interaction == "learned" or (c.interaction == "broyden" and c.broyden_start == "learned"):
        learned = learn_interaction(lambda cMo: task.value(simulation.observe(cMo, noisy=True)), task.error,
                                    scenario.cdMo, c.learned_samples, c.learned_step, c.learned_seed)
    if c.adaptive_gain is not None:
        a = c.adaptive_gain
        gain = AdaptiveGain(a.at_zero, a.at_infinity, a.slope_at_zero)
    else:
        gain = ConstantGain(c.gain)
    max_angular = None if c.max_angular_speed_deg is None else math.radians(c.max_angular_speed_deg)
    return ServoLaw(task, s_star, params_star, interaction=c.interaction, depth=c.depth, depth_value=c.depth_value,
                    gain=gain, continuous=c.continuous, mu=c.mu, max_linear_speed=c.max_linear_speed,
                    max_angular_speed=max_angular, learned=learned, learned_matrix=c.learned_matrix,
                    broyden_alpha=c.broyden_alpha, broyden_start=c.broyden_start, dt=c.dt)


@dataclass(eq=False)
class Result:
    """A recorded run. Arrays have one row per measured iteration (0..iterations), velocities one per step."""

    title: str
    scenario: Scenario
    stop_reason: str
    iterations: int
    dt: float
    feature_labels: tuple[str, ...]
    desired_features: Array  # (k,)
    t: Array  # (K+1,)
    cMo: Array  # (K+1, 4, 4)
    features: Array  # (K+1, k)
    error: Array  # (K+1, k)
    error_norm: Array  # (K+1,)
    velocity: Array  # (K, 6)
    condition: Array  # (K+1,) condition number of L-hat
    in_view: Array  # (K+1,) how many target points project inside the image
    n_points: int
    #: (K+1,) ||L-hat - L||_F / ||L||_F at each iteration, for learned and Broyden estimates (else None)
    estimate_error: Array | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def converged(self) -> bool:
        return self.stop_reason == "converged"

    @property
    def time(self) -> float:
        """Time of the last measurement, s (iterations x dt)."""
        return self.iterations * self.dt

    @property
    def final_cMo(self) -> Array:
        return self.cMo[-1]

    @property
    def final_error_norm(self) -> float:
        return float(self.error_norm[-1])

    @property
    def wMc(self) -> Array:
        """(K+1, 4, 4) camera poses in the world (= object) frame."""
        R = self.cMo[:, :3, :3]
        t = self.cMo[:, :3, 3]
        out = np.zeros_like(self.cMo)
        Rt = np.transpose(R, (0, 2, 1))
        out[:, :3, :3] = Rt
        out[:, :3, 3] = -np.einsum("kij,kj->ki", Rt, t)
        out[:, 3, 3] = 1.0
        return out

    @cached_property
    def image_points(self) -> Array:
        """(K+1, N, 2) pixel coordinates of the target points in the true image (what the camera sees)."""
        points_c = np.einsum("kij,nj->kni", self.cMo[:, :3, :3], self.scenario.target.build().points)
        points_c += self.cMo[:, None, :3, 3]
        camera = self.scenario.camera
        return camera.normalized_to_pixel(camera.project_normalized(points_c))

    @cached_property
    def desired_image_points(self) -> Array:
        """(N, 2) pixel coordinates of the target points seen from the goal pose."""
        points_c = transform_points(self.scenario.cdMo, self.scenario.target.build().points)
        camera = self.scenario.camera
        return camera.normalized_to_pixel(camera.project_normalized(points_c))

    @property
    def camera_path(self) -> Array:
        """(K+1, 3) camera origin in the world (= object) frame, m."""
        return self.wMc[:, :3, 3]

    @property
    def final_pose_error(self) -> tuple[float, float]:
        """(translation m, rotation deg) between the final camera and the goal camera."""
        cdMc = self.scenario.cdMo @ inverse(self.final_cMo)
        return float(np.linalg.norm(cdMc[:3, 3])), float(np.degrees(np.linalg.norm(thetau_from_rotation(cdMc[:3, :3]))))

    @property
    def local_minimum(self) -> bool:
        """True when the camera stopped moving while the error did not vanish: L-hat^+ e ~ 0, e != 0.

        Rule: the run hit max_iterations, the last velocity is below 1% of the
        largest one relative to how much the error decreased
        (||v_K|| / max ||v|| < 0.01 ||e_K|| / ||e_0||), and ||e_K|| is still
        above 10 x tolerance.
        """
        if self.stop_reason != "max_iterations" or len(self.velocity) == 0:
            return False
        speeds = np.linalg.norm(self.velocity, axis=1)
        if speeds.max() == 0.0 or self.error_norm[0] == 0.0:
            return False
        error_ratio = self.error_norm[-1] / self.error_norm[0]
        return bool(speeds[-1] / speeds.max() < 0.01 * error_ratio
                    and self.error_norm[-1] > 10 * self.scenario.control.tolerance)

    def to_dict(self, trajectory: bool = True) -> dict[str, Any]:
        """The JSON structure of DESIGN.md (non-finite numbers become None)."""
        translation_error, rotation_error = self.final_pose_error
        out: dict[str, Any] = {
            "title": self.title,
            "source": self.scenario.source,
            "law": self.scenario.control.law,
            "features_type": self.scenario.features,
            "camera_mount": self.scenario.camera_mount,
            "stop_reason": self.stop_reason,
            "converged": self.converged,
            "local_minimum": self.local_minimum,
            "iterations": self.iterations,
            "time": self.time,
            "final_error_norm": self.final_error_norm,
            "final_cMo": self.final_cMo.tolist(),
            "final_translation_error": translation_error,
            "final_rotation_error_deg": rotation_error,
            "feature_labels": list(self.feature_labels),
            "desired_features": self.desired_features.tolist(),
            "notes": list(self.scenario.notes),
            **self.extra,
        }
        if trajectory:
            out["trajectory"] = {
                "t": self.t.tolist(),
                "error_norm": self.error_norm.tolist(),
                "cMo": self.cMo.tolist(),
                "velocity": self.velocity.tolist(),
                "features": self.features.tolist(),
                "condition": self.condition.tolist(),
                "in_view": self.in_view.tolist(),
            }
            if self.estimate_error is not None:
                out["trajectory"]["estimate_error"] = self.estimate_error.tolist()
        return _finite_or_none(out)


def _finite_or_none(value: Any) -> Any:
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite_or_none(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite_or_none(v) for v in value]
    return value


class Simulation:
    """One run of a scenario: the camera, the target, the task, the law and the loop."""

    def __init__(self, scenario: Scenario):
        if scenario.stereo is not None:
            raise ValueError('a camera.model = "stereo" scenario runs the stereo loop: use vsdemo.simulate(scenario)')
        self.scenario = scenario
        self.target = scenario.target.build()
        self.points_o = self.target.points
        self.camera: PinholeCamera = scenario.camera
        believed = scenario.believed_camera
        self.believed = None if scenario.calibration.is_exact else believed
        self.task = build_task(scenario, self.target)
        self.cdMo = scenario.cdMo
        self._pose_method = scenario.measurement.pose_method if scenario.measurement.pose == "estimated" else None
        self._last_pose: Array | None = None
        self._from_image = scenario.measurement.source == "image"
        self._last_pixels: Array | None = None
        self._rng = np.random.default_rng(scenario.noise.seed)
        if self._from_image:
            # teaching by showing: the desired features are measured on the (noise-free) image at the goal
            goal = self._observe_image(self.cdMo, noisy=False)
            self._last_pixels = None
            if goal.lost is not None:
                raise ScenarioError(scenario.source, 'measurement.source = "image"',
                                    f"the dots cannot be measured in the image at the goal pose: {goal.lost}")
        else:
            goal = observe(self.cdMo, self.cdMo, self.points_o, self.camera, self.believed)
        self.s_star = self.task.value(goal).copy()
        self.params_star = [p.copy() for p in self.task.params(goal)]
        L_star = self.task.interaction(self.s_star, self.params_star)
        if not (np.isfinite(self.s_star).all() and np.isfinite(L_star).all()):
            raise ScenarioError(scenario.source, f'features.type = "{scenario.features}"',
                                "the features or their interaction matrix are undefined at the goal pose "
                                + UNDEFINED_AT_GOAL.get(scenario.features, ""))
        image_based = (self.task.uses_image or self._pose_method) and not self._from_image
        self._sigma = scenario.noise.pixel_sigma if image_based else 0.0
        self.law = build_law(scenario, self.task, self.s_star, self.params_star, self)
        c = self.camera
        self._view_low = np.array([-c.cx / c.fx, -c.cy / c.fy])
        self._view_high = np.array([(c.width - c.cx) / c.fx, (c.height - c.cy) / c.fy])
        self._centroid_o = self.points_o.mean(axis=0)
        self.lost_reason: str | None = None
        self.platform = FreeFlyingCamera()

    def observe(self, cMo: Array, noisy: bool = True) -> Observation:
        """What the controller measures at pose cMo (noise drawn from the run's seeded generator)."""
        noise = None
        if noisy and self._sigma > 0.0:
            noise = self._rng.normal(0.0, self._sigma, (self.points_o.shape[0] + 1, 2))
        if self._from_image:
            obs = self._observe_image(cMo, noisy)
        else:
            obs = observe(cMo, self.cdMo, self.points_o, self.camera, self.believed, noise)
        if self._pose_method is not None and obs.lost is None:
            self._estimate_pose(obs)
        return obs

    def render(self, cMo: Array, noisy: bool = True) -> np.ndarray:
        """The camera image at pose cMo (vsdemo/vision/render.py), with the scenario's image noise and blur."""
        from .vision.render import render_target

        m = self.scenario.measurement
        seed = int(self._rng.integers(2**31)) if noisy else 0
        return render_target(self.camera, self.target, cMo, noise_sigma=m.image_noise if noisy else 0.0,
                             blur_sigma=m.blur_sigma, seed=seed)

    def _observe_image(self, cMo: Array, noisy: bool = True) -> Observation:
        """The observation measured on the rendered image: dot centroids matched to the target points.

        Each dot is looked for near where it was last measured (at the first
        image, near its projection: the tracker's initialisation); the pixels
        are turned into normalised coordinates with the camera the controller
        believes in.
        """
        from .vision.extraction import measure_dots

        image = self.render(cMo, noisy)
        points_c = self.points_o @ cMo[:3, :3].T + cMo[:3, 3]
        predicted = self._last_pixels
        if predicted is None:
            with np.errstate(divide="ignore", invalid="ignore"):
                predicted = self.camera.normalized_to_pixel(points_c[:, :2] / points_c[:, 2:3])
        measured = measure_dots(image, self.camera, predicted)
        believed = self.believed or self.camera
        xy = believed.pixel_to_normalized(measured.pixels)
        obs = Observation(cMo, self.cdMo, points_c, xy)
        if measured.lost is not None:
            obs.lost = measured.lost
        else:
            self._last_pixels = measured.pixels
        return obs

    def _estimate_pose(self, obs: Observation) -> None:
        """The pose from the measured image points (vsdemo/vision/pose.py), started from the last estimate."""
        from .vision.pose import estimate_pose

        try:
            with np.errstate(all="ignore"):
                estimated = estimate_pose(self.points_o, obs.xy, self._pose_method, self._last_pose)
        except (np.linalg.LinAlgError, ValueError) as error:
            obs.lost = f"pose estimation failed ({error})"
            return
        if not np.isfinite(estimated).all():
            obs.lost = "pose estimation gave non-finite numbers"
            return
        obs.estimated_cMo = self._last_pose = estimated
        if self._from_image:  # the origin's image point, for 2.5D, from the estimated pose
            obs._origin_xy = estimated[:2, 3] / estimated[2, 3]

    def count_in_view(self, cMo: Array) -> Array:
        """(K,) how many target points project inside the image at each of the (K, 4, 4) poses."""
        points_c = np.einsum("kij,nj->kni", cMo[:, :3, :3], self.points_o) + cMo[:, None, :3, 3]
        xy = self.camera.project_normalized(points_c)
        with np.errstate(invalid="ignore"):
            inside = ((xy >= self._view_low) & (xy <= self._view_high)).all(axis=-1)
        return inside.sum(axis=1)

    def run(self, progress: Callable[[int], None] | None = None) -> Result:
        """Run the loop to its stop and return the recorded Result."""
        control = self.scenario.control
        dt, tolerance = control.dt, control.tolerance
        max_iterations, max_condition = control.max_iterations, control.max_condition
        stop_out_of_view = control.stop_out_of_view
        task, law, s_star = self.task, self.law, self.s_star
        n_points = self.points_o.shape[0]

        move = self.platform.move
        eye_to_hand = self.scenario.camera_mount == "eye_to_hand"
        extrinsic_error = pose((0.0, 0.0, 0.0), np.radians(self.scenario.extrinsic_error_deg))
        cMo = self.scenario.cMo
        centroid_h = np.append(self._centroid_o, 1.0)
        start_distance = float(np.linalg.norm((cMo @ centroid_h)[:3]))
        max_distance = DIVERGENCE_FACTOR * start_distance
        poses, values, errors, norms, speeds, conds, estimate_errors = [], [], [], [], [], [], []
        track_estimate = law.interaction in ("learned", "broyden")
        # a unified camera sees what lies in front of its mirror: Z + xi rho > 0, not Z > 0
        unified = self.camera.projection_depth if self.camera.xi != 0.0 else None
        stop_reason = "max_iterations"
        k = 0
        while True:
            obs = self.observe(cMo)
            s = task.value(obs)
            e = task.error(s, s_star)
            norm = math.sqrt(float(e @ e))
            poses.append(cMo)
            values.append(s)
            errors.append(e)
            norms.append(norm)
            if obs.lost is not None:
                conds.append(math.nan)
                if track_estimate:
                    estimate_errors.append(math.nan)
                stop_reason, self.lost_reason = "features_lost", obs.lost
                break
            if (obs.points_c[:, 2].min() if unified is None else unified(obs.points_c).min()) <= MIN_DEPTH:
                conds.append(math.nan)
                if track_estimate:
                    estimate_errors.append(math.nan)
                stop_reason = "behind_camera"
                break
            centroid_c = cMo @ centroid_h
            distance = math.sqrt(centroid_c[0] ** 2 + centroid_c[1] ** 2 + centroid_c[2] ** 2)
            if not (distance <= max_distance and math.isfinite(norm)):
                conds.append(math.nan)
                if track_estimate:
                    estimate_errors.append(math.nan)
                stop_reason = "diverged"
                break
            params = task.params(obs)
            L_hat = law.estimate(s, params)
            v, cond = law.velocity(L_hat, e, k * dt)
            conds.append(cond)
            if track_estimate:
                estimate_errors.append(relative_error(L_hat, task.interaction(s, params)))
            if norm < tolerance:
                stop_reason = "converged"
                break
            if stop_out_of_view and self.count_in_view(cMo[None])[0] < n_points:
                stop_reason = "out_of_view"
                break
            if k >= max_iterations:
                stop_reason = "max_iterations"
                break
            if not cond <= max_condition:
                stop_reason = "singular"
                break
            if eye_to_hand:
                # the camera is fixed; the end-effector carrying the target gets v_e = -eVc v (course 001:
                # v_q = -v_o), computed with the camera pose the controller believes in
                v = -(twist_transform(inverse(extrinsic_error @ cMo)) @ v)
                cMo = cMo @ exp_se3(v * dt)
            else:
                cMo = move(cMo, v, dt)
            speeds.append(v)
            k += 1
            if progress is not None and k % 256 == 0:
                progress(k)

        cMo_all = np.array(poses)
        return Result(
            title=self.scenario.title, scenario=self.scenario, stop_reason=stop_reason, iterations=k, dt=dt,
            feature_labels=task.labels, desired_features=s_star,
            t=np.arange(k + 1) * dt, cMo=cMo_all, features=np.array(values), error=np.array(errors),
            error_norm=np.array(norms), velocity=np.array(speeds).reshape(-1, 6), condition=np.array(conds),
            in_view=self.count_in_view(cMo_all), n_points=n_points,
            estimate_error=np.array(estimate_errors) if track_estimate else None,
            extra={"lost_reason": self.lost_reason} if self.lost_reason else {},
        )


def simulate(scenario: Scenario, progress: Callable[[int], None] | None = None) -> Result:
    """Run a scenario headless: ``simulate(load_scenario("lessons/ibvs-four-points.toml"))``."""
    if scenario.stereo is not None:
        return simulate_stereo_scenario(scenario)
    return Simulation(scenario).run(progress)


# --------------------------------------------------------------------------- stereo scenarios


def stereo_config(scenario: Scenario) -> stereo.StereoConfig:
    """The stereo study's run that a ``camera.model = "stereo"`` scenario describes.

    The world is the object frame; ``start.cMo`` / ``goal.cdMo`` place the object in the
    end-effector frame; the desired pixels are the goal point projected through the nominal
    rig (what the controller believes), as the paper gives s* in pixels.
    """
    setup, control = scenario.stereo, scenario.control
    assert setup is not None, "not a stereo scenario"
    point_o = np.array(scenario.target.position, dtype=float)
    desired = setup.rig.centred(setup.rig.project(transform_points(scenario.cdMo, point_o[None])[0]))
    secondary = setup.secondary
    circle = secondary.kind == "circle"
    positioning = secondary.start_iteration if circle else control.max_iterations
    return stereo.StereoConfig(
        law=control.law, nominal=setup.rig, error=setup.error, point_w=tuple(point_o),
        wMe_start=inverse(scenario.cMo), desired_centred=tuple(desired), dt=control.dt,
        positioning_iterations=positioning, secondary_iterations=control.max_iterations - positioning,
        gain=control.gain, secondary_gain=secondary.gain, amplitude=secondary.amplitude,
        omega=math.radians(secondary.omega_deg), rank="design" if control.inverse == "design_rank" else None,
        secondary="projected" if circle else "none", as_printed=control.as_printed,
        tolerance=control.tolerance, pixel_sigma=scenario.noise.pixel_sigma,
        seed=scenario.noise.seed, stop_out_of_view=control.stop_out_of_view)


#: the stereo measurement's labels, raw pixels of the left and the right image
STEREO_LABELS = ("u_l", "v_l", "u_r", "v_r")


@dataclass(eq=False)
class StereoRun(Result):
    """A stereo scenario's run: a Result whose ``cMo`` is the object in the end-effector frame
    (eMo), ``features`` the pixel pair s = (u_l, v_l, u_r, v_r) and ``error`` s - s* (pixels);
    ``study`` is the stereo study's record (both true cameras, the law's own error, z-hat, phases)."""

    study: stereo.StereoResult = field(kw_only=True)

    @property
    def law(self) -> stereo.StereoLaw:
        return stereo.LAWS[self.scenario.control.law]

    @property
    def has_secondary_task(self) -> bool:
        return self.scenario.stereo is not None and self.scenario.stereo.secondary.kind == "circle"

    @property
    def rig_miscalibrated(self) -> bool:
        """Does the true rig differ from the nominal one (a desired pair it may not reach)?"""
        return self.scenario.stereo is not None and self.scenario.stereo.error != stereo.CalibrationError()

    @cached_property
    def image_points(self) -> Array:
        """(K+1, 1, 2) the point in the left image (``right_image_points`` for the right one)."""
        return self.features[:, None, :2].copy()

    @cached_property
    def right_image_points(self) -> Array:
        return self.features[:, None, 2:].copy()

    @cached_property
    def desired_image_points(self) -> Array:
        return self.desired_features[None, :2].copy()

    @property
    def final_pose_error(self) -> tuple[float, float]:
        """(distance of the point from its goal position in frame e, m; nan: a point has no orientation)."""
        position = np.array(self.scenario.target.position, dtype=float)[None]
        final = transform_points(self.final_cMo, position)[0]
        goal = transform_points(self.scenario.cdMo, position)[0]
        return float(np.linalg.norm(final - goal)), math.nan

    def to_dict(self, trajectory: bool = True) -> dict[str, Any]:
        out = super().to_dict(trajectory)
        study, law = self.study, self.law
        wMl, wMr = study.camera_poses()
        section: dict[str, Any] = {
            "law": law.name, "law_title": law.title, "equations": law.equations, "twist_frame": law.twist_frame,
            "inverse": self.scenario.control.inverse, "design_rank": law.design_rank,
            "secondary": self.scenario.stereo.secondary.kind if self.scenario.stereo else "none",
            **study.summary(),
            "final_left_cMo": inverse(wMl[-1]).tolist(), "final_right_cMo": inverse(wMr[-1]).tolist(),
        }
        if trajectory:
            section["trajectory"] = {"phase": study.phase.tolist(), "z_hat": study.z_hat.tolist(),
                                     "law_error": study.error.tolist(), "omega_z": study.omega_z.tolist()}
        out["stereo"] = _finite_or_none(section)
        return out


def simulate_stereo_scenario(scenario: Scenario) -> StereoRun:
    """Run a ``camera.model = "stereo"`` scenario (vsdemo.stereo.simulate_stereo) as a Result."""
    study = stereo.simulate_stereo(stereo_config(scenario))
    eMo = np.array([inverse(wMe) for wMe in study.wMe])
    error = study.image_error
    return StereoRun(
        title=scenario.title, scenario=scenario, stop_reason=study.stop_reason, iterations=study.iterations,
        dt=scenario.control.dt, feature_labels=STEREO_LABELS, desired_features=study.s_star, t=study.t, cMo=eMo,
        features=study.s, error=error, error_norm=np.linalg.norm(error, axis=1), velocity=study.velocity,
        condition=study.condition, in_view=study.in_view_each.astype(int), n_points=1, study=study)
