"""SO(3) / SE(3): round trips at random and at the singular angles, checked against scipy."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from vsdemo.geometry import (exp_se3, inverse, is_rotation, log_se3, pose, pose_from_vector, pose_to_vector,
                             rotation_from_thetau, skew, thetau_from_rotation, twist_transform)

rng = np.random.default_rng(7)


def random_unit(n):
    u = rng.normal(size=(n, 3))
    return u / np.linalg.norm(u, axis=1, keepdims=True)


def test_skew_is_the_cross_product():
    for a, b in rng.normal(size=(20, 2, 3)):
        assert np.allclose(skew(a) @ b, np.cross(a, b))


def test_rotation_from_thetau_matches_scipy_at_random():
    for w in rng.normal(size=(200, 3)) * 2.0:
        assert np.allclose(rotation_from_thetau(w), Rotation.from_rotvec(w).as_matrix(), atol=1e-13)


@pytest.mark.parametrize("angle", [0.0, 1e-12, 1e-9, 1e-7, 1e-5, 1e-3, 0.5, 2.0, 2.7, 3.0,
                                   math.pi - 1e-3, math.pi - 1e-6, math.pi - 1e-9, math.pi])
def test_thetau_round_trip_at_and_near_the_singular_angles(angle):
    for u in random_unit(20):
        w = angle * u
        R = rotation_from_thetau(w)
        w_back = thetau_from_rotation(R)
        assert is_rotation(R, 1e-12)
        # the rotation must be reproduced exactly; at pi the axis sign is arbitrary
        assert np.allclose(rotation_from_thetau(w_back), R, atol=1e-12)
        if angle < math.pi - 1e-7:
            assert np.allclose(w_back, w, atol=1e-9 + 1e-9 * angle)
        assert abs(np.linalg.norm(w_back) - angle) < 1e-8


def test_thetau_from_rotation_matches_scipy_at_random():
    for R in Rotation.random(200, random_state=3).as_matrix():
        assert np.allclose(thetau_from_rotation(R), Rotation.from_matrix(R).as_rotvec(), atol=1e-12)


def test_thetau_angle_stays_in_zero_pi():
    for w in rng.normal(size=(100, 3)) * 5.0:  # angles up to ~ 4 pi
        theta = np.linalg.norm(thetau_from_rotation(rotation_from_thetau(w)))
        assert 0.0 <= theta <= math.pi + 1e-12


def test_exp_se3_is_the_matrix_exponential_of_the_twist():
    from scipy.linalg import expm
    for xi in rng.normal(size=(50, 6)):
        M = np.zeros((4, 4))
        M[:3, :3] = skew(xi[3:])
        M[:3, 3] = xi[:3]
        assert np.allclose(exp_se3(xi), expm(M), atol=1e-12)


@pytest.mark.parametrize("scale", [1e-10, 1e-6, 1e-3, 1.0, 3.0])
def test_log_se3_inverts_exp_se3(scale):
    for xi in rng.normal(size=(50, 6)):
        xi = xi / np.linalg.norm(xi[3:]) * scale * 0.9
        assert np.allclose(log_se3(exp_se3(xi)), xi, atol=1e-10)


def test_pose_from_vector_uses_degrees_like_vispf_thetau():
    T = pose_from_vector([0.1, -0.2, 1.0, 10.0, -10.0, 50.0])
    expected = Rotation.from_rotvec(np.radians([10.0, -10.0, 50.0])).as_matrix()
    assert np.allclose(T[:3, :3], expected)
    assert np.allclose(T[:3, 3], [0.1, -0.2, 1.0])
    assert np.allclose(pose_to_vector(T), [0.1, -0.2, 1.0, 10.0, -10.0, 50.0])


def test_inverse_composes_to_identity():
    for w, t in zip(rng.normal(size=(20, 3)), rng.normal(size=(20, 3))):
        T = pose(t, w)
        assert np.allclose(inverse(T) @ T, np.eye(4), atol=1e-12)
        assert np.allclose(inverse(T), np.linalg.inv(T), atol=1e-12)


def test_twist_transform_moves_a_twist_between_frames():
    # the velocity of a point of the rigid body is the same whichever frame describes the twist
    aMb = pose(rng.normal(size=3), rng.normal(size=3))
    v_b = rng.normal(size=6)
    v_a = twist_transform(aMb) @ v_b
    p_b = rng.normal(size=3)  # a point fixed to the body, in frame b
    p_a = aMb[:3, :3] @ p_b + aMb[:3, 3]
    velocity_b = v_b[:3] + np.cross(v_b[3:], p_b)
    velocity_a = v_a[:3] + np.cross(v_a[3:], p_a)
    assert np.allclose(aMb[:3, :3] @ velocity_b, velocity_a)
    # and aVb is the adjoint: exp(aVb xi) = aMb exp(xi) bMa
    xi = rng.normal(size=6) * 0.3
    assert np.allclose(exp_se3(twist_transform(aMb) @ xi), aMb @ exp_se3(xi) @ inverse(aMb), atol=1e-12)
