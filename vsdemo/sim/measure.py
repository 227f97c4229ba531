"""Sensors: what the controller measures at a camera pose.

A sensor turns the pose of the target in the camera frame into an
``Observation`` (``vsdemo.features.base``), from which every feature computes
its value. It also says how deep the target lies (a run stops ``behind_camera``
at 1 mm) and how many target points the image holds.

``CameraSensor`` is the single camera: exact projection with seeded pixel
noise and the camera the controller believes in, or the features measured on
the rendered image (dots found by ``vision.extraction``), and the pose
estimated from the image points when PBVS and 2.5D ask for it, or the
homography from the desired image points to the current ones (the notes'
hybrid scheme: law 2.5D with ``measurement.pose = "goal_homography"``).
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from ..camera import PinholeCamera
from ..features import Observation
from ..features.base import Array, observe_points
from ..targets import Target


class Sensor(Protocol):
    """The interface of a sensor (see the module docstring)."""

    #: how many target points a full view holds
    n_points: int
    #: the target, its points in the object frame and the true camera that sees them (None for a sensor
    #: without a single camera and target: the stereo rig and its one point)
    target: Target | None
    points_o: Array | None
    camera: PinholeCamera | None

    def observe(self, cMo: Array, noisy: bool = True) -> Observation: ...

    def min_depth(self, obs: Observation) -> float: ...

    def count_in_view(self, cMo: Array) -> Array: ...


class CameraSensor:
    """One camera looking at the target's points (the true camera forms the image; the believed one reads it)."""

    def __init__(self, camera: PinholeCamera, believed: PinholeCamera | None, target: Target, cdMo: Array, *,
                 pixel_sigma: float = 0.0, seed: int = 0, from_image: bool = False, pose_method: str | None = None,
                 image_noise: float = 0.0, blur_sigma: float = 0.0, period: float = 0.04,
                 desired_xy: Array | None = None, normal_hint: Array | None = None):
        self.camera = camera
        self.believed = believed
        self.target = target
        self.points_o = target.points
        self.n_points = int(target.points.shape[0])
        #: the points in homogeneous coordinates: one product (points_h @ cMo[:3].T) gives R X + t
        self._points_h = np.column_stack([target.points, np.ones(self.n_points)])
        self.cdMo = cdMo
        self.pixel_sigma = pixel_sigma
        self.from_image = from_image
        self.pose_method = pose_method
        #: the control period, over which the notes' two-point estimator integrates at each measurement
        self.period = period
        #: the desired image points s* the goal homography maps from (the notes' hybrid scheme), else None
        self.desired_xy = desired_xy
        #: the plane normal n^d the decomposition's candidate is chosen by: the desired view's at first, then
        #: the one chosen at the previous sample (n^d does not change during the run)
        self.normal_hint = np.array([0.0, 0.0, 1.0]) if normal_hint is None else np.asarray(normal_hint, float)
        self._last_normal = self.normal_hint
        self.image_noise, self.blur_sigma = image_noise, blur_sigma
        self.rng = np.random.default_rng(seed)
        self._last_pose: Array | None = None
        self._last_pixels: Array | None = None
        self._view_low = np.array([-camera.cx / camera.fx, -camera.cy / camera.fy])
        self._view_high = np.array([(camera.width - camera.cx) / camera.fx, (camera.height - camera.cy) / camera.fy])
        # a unified camera sees what lies in front of its mirror: Z + xi rho > 0, not Z > 0
        self._unified = camera.projection_depth if camera.xi != 0.0 else None

    def observe(self, cMo: Array, noisy: bool = True) -> Observation:
        """What the controller measures at pose cMo (noise drawn from the sensor's seeded generator)."""
        noise = None
        if noisy and self.pixel_sigma > 0.0:
            noise = self.rng.normal(0.0, self.pixel_sigma, (self.n_points + 1, 2))
        if self.from_image:
            obs = self.observe_image(cMo, noisy)
        else:
            obs = observe_points(cMo, self.cdMo, self._points_h @ cMo[:3].T, self.camera, self.believed, noise)
        if self.pose_method is not None and obs.lost is None:
            self._estimate_pose(obs)
        if self.desired_xy is not None and obs.lost is None:
            obs = self._measure_goal_homography(obs)
        return obs

    def min_depth(self, obs: Observation) -> float:
        """The smallest projection depth of the target points, NaN when one is NaN (as numpy's min gives:
        Python's min on the list of a few depths is the cheaper call)."""
        depths = (obs.points_c[:, 2] if self._unified is None else self._unified(obs.points_c)).tolist()
        return math.nan if any(map(math.isnan, depths)) else min(depths)

    def render(self, cMo: Array, noisy: bool = True) -> np.ndarray:
        """The camera image at pose cMo (vsdemo/vision/render.py), with the scenario's image noise and blur."""
        from ..vision.render import render_target

        seed = int(self.rng.integers(2**31)) if noisy else 0
        return render_target(self.camera, self.target, cMo, noise_sigma=self.image_noise if noisy else 0.0,
                             blur_sigma=self.blur_sigma, seed=seed)

    def observe_image(self, cMo: Array, noisy: bool = True) -> Observation:
        """The observation measured on the rendered image: dot centroids matched to the target points.

        Each dot is looked for near where it was last measured (at the first
        image, near its projection: the tracker's initialisation); the pixels
        are turned into normalised coordinates with the camera the controller
        believes in.
        """
        from ..vision.extraction import measure_dots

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

    def _measure_goal_homography(self, obs: Observation) -> Observation:
        """The homography from s* to the measured points, decomposed (``vision.homography``), on the observation."""
        from ..features.homography_hybrid import HomographyObservation
        from ..vision.homography import measure_goal_homography

        try:
            with np.errstate(all="ignore"):
                measured = measure_goal_homography(self.desired_xy, obs.xy, self._last_normal)
        except (np.linalg.LinAlgError, ValueError) as error:
            obs.lost = f"the homography to the goal image cannot be computed ({error})"
            return obs
        if not (np.isfinite(measured.H).all() and np.isfinite(measured.rho).all()):
            obs.lost = "the homography to the goal image gave non-finite numbers"
            return obs
        if measured.motion.normal.any():
            self._last_normal = measured.motion.normal
        return HomographyObservation.of(obs, measured)

    def forget_tracks(self) -> None:
        """Start the next image measurement afresh (the goal image is measured before the run)."""
        self._last_pixels = None

    def _estimate_pose(self, obs: Observation) -> None:
        """The pose from the measured image points (vsdemo/vision/pose.py), started from the last estimate."""
        from ..vision.pose import estimate_pose

        try:
            with np.errstate(all="ignore"):
                last = self._last_pose
                if last is None and self.pose_method == "two_points":
                    last = self.cdMo  # the two-point estimator starts from the desired relative pose
                estimated = estimate_pose(self.points_o, obs.xy, self.pose_method, last, self.period)
        except (np.linalg.LinAlgError, ValueError) as error:
            obs.lost = f"pose estimation failed ({error})"
            return
        if not np.isfinite(estimated).all():
            obs.lost = "pose estimation gave non-finite numbers"
            return
        obs.estimated_cMo = self._last_pose = estimated
        if self.from_image:  # the origin's image point, for 2.5D, from the estimated pose
            obs._origin_xy = estimated[:2, 3] / estimated[2, 3]

    def count_in_view(self, cMo: Array) -> Array:
        """(K,) how many target points project inside the image at each of the (K, 4, 4) poses."""
        points_c = np.einsum("kij,nj->kni", cMo[:, :3, :3], self.points_o) + cMo[:, None, :3, 3]
        xy = self.camera.project_normalized(points_c)
        with np.errstate(invalid="ignore"):
            inside = ((xy >= self._view_low) & (xy <= self._view_high)).all(axis=-1)
        return inside.sum(axis=1)


class StereoSensor:
    """A stereo rig looking at one point: the true rig forms both images (plus seeded pixel noise).

    The pose it is given is the point's frame in the rig frame (``rigMo``); the rig sits at
    ``eMrig`` on the end-effector, the same on the true and the nominal rig.
    """

    n_points = 1
    target = points_o = camera = None

    def __init__(self, true_rig, point_o: Array, *, pixel_sigma: float = 0.0, seed: int = 0):  # type: ignore[no-untyped-def]
        from ..features.stereo import StereoObservation

        self._observation = StereoObservation
        self.true_rig = true_rig
        self.point_h = np.append(np.asarray(point_o, dtype=float), 1.0)
        self.eMrig = np.asarray(true_rig.eMrig, dtype=float)
        self.pixel_sigma = pixel_sigma
        self.rng = np.random.default_rng(seed)

    def observe(self, cMo: Array, noisy: bool = True) -> Observation:
        P_e = (self.eMrig @ (cMo @ self.point_h))[:3]
        P_l, P_r = self.true_rig.points_in_cameras(P_e)
        with np.errstate(divide="ignore", invalid="ignore"):
            s = self.true_rig.project(P_e)
        if noisy and self.pixel_sigma > 0.0:
            s = s + self.rng.normal(0.0, self.pixel_sigma, 4)
        return self._observation(cMo, s, P_l, P_r)

    def min_depth(self, obs: Observation) -> float:
        return float(min(obs.P_left[2], obs.P_right[2]))  # type: ignore[attr-defined]

    def count_in_view(self, cMo: Array) -> Array:
        """(K,) 1 where both true images see the point, else 0."""
        P_e = np.einsum("ij,kj->ki", self.eMrig, cMo @ self.point_h)[:, :3]  # the point in frame e
        with np.errstate(divide="ignore", invalid="ignore"):
            seen = self.true_rig.in_images(self.true_rig.project_all(P_e))
        return seen.astype(int)
