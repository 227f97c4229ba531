"""Drawable geometry computed from the core: what the 3D scene and the camera image draw, for every target kind.

The web app holds no math: every coordinate it draws comes from here (or from
a recorded ``Result``). Pure numpy, no drawing library, one file per concern
(import every name from ``vsdemo.views``; the files are where to read it):

- ``meshes.py``: ``scene_geometry(target)``, the target in 3D, in the object
  (= world) frame: feature-point markers, a filled plate (a mesh of
  triangles), closed outlines, line segments, a sphere, a cylinder mesh; and
  the small geometry it is built from (circle points, polygon triangulation,
  prisms, cylinder meshes, plate corners, convex hull);
- ``outlines.py``: ``image_outline(target, camera, cMo)``, what the camera
  sees of it, in pixels: the filled plate, the closed outlines (polygon,
  circle rim, the sphere's ellipse, the cylinder's silhouette), the
  cylinder's two limb lines and a line target's image lines clipped to the
  image, the line segments; and the line clipping and ellipse sampling the
  other files reuse;
- ``overlays.py``: ``feature_overlay(feature_type, labels, values, camera)``,
  the image primitives that a feature vector stands for (image lines,
  ellipses, segments, centre of gravity with orientation), so that the
  current and the desired features of a run can be drawn from
  ``Result.features`` and ``Result.desired_features``;
  ``tracked_points(target)``, the object points whose image trajectories the
  image view draws (the points of a point target; the centre of a circle or
  sphere; the axis point of a cylinder; a point of each line);
  ``rendered_image(scenario, target, cMo, seed)``, the camera image itself,
  as ``vsdemo.vision.render`` renders it with the scenario's
  ``[measurement]`` image noise and blur, in the print
  ``image_style(scenario)`` chooses (the dots of a point target, the dark
  blob of a polygon or of moment features);
- ``poses.py``: where things are drawn in the world (the scene): a finished
  run's camera and target (``scene_poses(result)``, from its ``wMc``, ``wMo``
  and ``moving``), and before any run those of the scenario's platform kind
  (``world_poses(scenario, cMo)``, the goal camera, the draggable start gizmo
  and the start it stands for), the 3D view's viewpoint on a lesson;
- ``runs.py``: ``run_drawing(scenario, result, target)``, what a recorded run
  looks like, made once per run: its camera (a rig's left one) and target in
  the world, the path drawn, the image tracks of the tracked points;
- ``time_varying.py``: what time adds: a moving target in the world (the scene drawn in the target's
  start frame, the camera and the goal riding with the target), a planned reference (``planned_path``: s*(t) at each measured time, its image
  tracks, the planned camera path in 3D), an on-line depth estimate against the true depths
  (``depth_errors``);
- ``plots.py``: what the plots of one to four runs show: ``error_plot``
  (||e|| in its unit, or ||e(t)|| / ||e(0)|| when the runs regulate
  different features), ``twist_plots`` (translation m/s, rotation rad/s),
  ``feature_error_plot``, ``condition_plot``, ``estimate_plot``, each a
  ``PlotCurves`` (title, axis label with its unit, curves, names), and the
  y axes with real ticks they use (``linear_ticks``, ``log_ticks``);
- ``virtual_links.py``: the goal's virtual link (``goal_virtual_link_drawing``: translation arrows and
  rotation axes in the world, with ``arrow_heads`` and ``rotation_rings`` to draw them);
- ``two_views.py``: the two-view lessons: ``triangulation_view`` (points
  triangulated from the goal and the current view), ``epipolar_view(camera1,
  c1Mo, camera2, c2Mo, points_o)`` (the essential matrix, epipoles and
  clipped epipolar lines of two views), ``homography_candidates(camera, c1Mo,
  c2Mo, points_o)`` (the candidate motions of a plane's homography drawn as
  ghost cameras: true, visible impostor, rejected) and
  ``stereo_frame(result, k)`` (a stereo run's images at iteration k
  with the true and the nominal rig's epipolar lines), and a stereo run's
  ``run_drawing``.

Imports go downwards: ``meshes`` <- ``outlines`` <- ``overlays`` and
``two_views``; ``poses`` and ``plots`` stand alone; ``time_varying`` reads ``overlays`` and ``poses``; ``runs`` reads
``overlays``, ``poses`` and ``time_varying``.

>>> from vsdemo.targets import square
>>> from vsdemo.camera import PinholeCamera
>>> from vsdemo.geometry import pose_from_vector
>>> outline = image_outline(square(0.2), PinholeCamera(), pose_from_vector([0, 0, 1, 0, 0, 0]))
>>> outline.outlines[0].round(1).tolist()
[[240.0, 160.0], [400.0, 160.0], [400.0, 320.0], [240.0, 320.0]]
"""

from .meshes import (CURVE_SAMPLES, PLATE_MARGIN, PLATE_THICKNESS, Array, Mesh, SceneGeometry, circle_points,
                     convex_hull, cylinder_mesh, plate_corners, prism, scene_geometry, triangulate_polygon)
from .outlines import (ImageOutline, clip_line, clip_normalized_lines, cylinder_limbs, ellipse_points,
                       image_outline, sphere_outline)
from .overlays import (AXIS_HALF_LENGTH, REGION_FEATURES, Overlay, feature_overlay, image_style, overlay_camera,
                       project_track, rendered_image, tracked_points)
from .poses import (OVERVIEW_DIRECTION, VIEWPOINTS, goal_camera_pose, label_places, lesson_viewpoint, overview_viewpoint,
                    run_viewpoint, follow_viewpoint, scene_poses, start_from_gizmo, start_gizmo_pose, world_poses)
from .plots import (AxisTicks, PlotCurves, command_ticks, condition_plot, error_plot, error_unit, estimate_plot,
                    feature_error_plot, feature_name, ghost_error, linear_ticks, log_ticks, twist_plots)
from .runs import RunDrawing, run_drawing
from .time_varying import DepthErrors, PlannedPath, depth_errors, planned_path
from .virtual_links import VirtualLinkDrawing, arrow_heads, goal_virtual_link_drawing, rotation_rings
from .two_views import (MAX_DRAWN_TRIANGULATION_ERROR, MIN_BASELINE, MIN_HOMOGRAPHY_SPREAD,
                        MIN_TRIANGULATION_BASELINE, SAME_VIEW_ANGLE, TRIANGULATION_NOISE_PX, EpipolarView,
                        GhostCamera, HomographyCandidates, StereoFrame, TriangulationView, epipolar_view,
                        homography_candidates, stereo_frame, stereo_run_drawing, stereo_world_cameras,
                        triangulation_view)

__all__ = [
    "Array",
    # meshes
    "CURVE_SAMPLES", "PLATE_MARGIN", "PLATE_THICKNESS", "Mesh", "SceneGeometry", "circle_points", "convex_hull",
    "cylinder_mesh", "plate_corners", "prism", "scene_geometry", "triangulate_polygon",
    # outlines
    "ImageOutline", "clip_line", "clip_normalized_lines", "cylinder_limbs", "ellipse_points", "image_outline",
    "sphere_outline",
    # overlays
    "AXIS_HALF_LENGTH", "REGION_FEATURES", "Overlay", "feature_overlay", "image_style", "overlay_camera",
    "project_track", "rendered_image", "tracked_points",
    # poses
    "OVERVIEW_DIRECTION", "VIEWPOINTS", "goal_camera_pose", "label_places", "lesson_viewpoint", "overview_viewpoint",
    "run_viewpoint", "follow_viewpoint", "start_from_gizmo",
    "scene_poses", "start_gizmo_pose", "world_poses",
    # two views
    "MAX_DRAWN_TRIANGULATION_ERROR", "MIN_BASELINE", "MIN_HOMOGRAPHY_SPREAD", "MIN_TRIANGULATION_BASELINE",
    "SAME_VIEW_ANGLE", "TRIANGULATION_NOISE_PX", "EpipolarView", "GhostCamera", "HomographyCandidates",
    "StereoFrame", "TriangulationView", "epipolar_view", "homography_candidates", "stereo_frame",
    "stereo_world_cameras", "RunDrawing", "run_drawing", "stereo_run_drawing",
    "triangulation_view",
    # time-varying runs
    "DepthErrors", "PlannedPath", "depth_errors", "planned_path",
    # plots
    "AxisTicks", "PlotCurves", "command_ticks", "condition_plot", "error_plot", "error_unit", "estimate_plot",
    "feature_error_plot", "feature_name", "ghost_error", "linear_ticks", "log_ticks", "twist_plots",
    # virtual links
    "VirtualLinkDrawing", "arrow_heads", "goal_virtual_link_drawing", "rotation_rings",
]
