"""Vision: from the camera image to feature parameters and poses.

Modules (import them directly, e.g. ``from vsdemo.vision import render``):

- ``render``: the synthetic camera image (textured plates, discs, meshes; distortion, noise, blur)
- ``processing``: the image-processing chain of the notes (histogram, threshold, labels, moments, gradients, corners)
- ``extraction``: features measured on images (dot centroids and matching, blob moments, edge lines)
- ``pose``: pose estimation (homography PnP, DLT, iterative / virtual visual servoing)
- ``calibration``: camera calibration (three-phase method, non-linear refinement, eye-to-hand)
- ``epipolar``, ``homography``, ``triangulation``: two-view geometry
"""
