"""The worked facts of the lecture (shared/seed), each checked with the library."""

import numpy as np
import pytest

from pipeline import transforms as tf
from pipeline.math.orientation import euler_to_matrix, matrix_to_euler
from pipeline.math.quaternion import Quat, lerp, slerp


def test_a_plus_b_transpose():
    a = np.array([[2, 2], [2, 2]])
    b = np.array([[1, -4], [3, 2]])
    np.testing.assert_array_equal(a + b.T, [[3, 5], [-2, 4]])


def test_rotation_and_translation_do_not_commute():
    r, t = tf.rotate_z(90), tf.translate(1, 0, 0)
    assert not np.allclose(tf.compose(r, t), tf.compose(t, r))
    # translate then rotate: (0,0,0) -> (1,0,0) -> (0,1,0); rotate then translate: -> (1,0,0)
    np.testing.assert_allclose(tf.apply(tf.compose(r, t), [0, 0, 0]), [0, 1, 0], atol=1e-15)
    np.testing.assert_allclose(tf.apply(tf.compose(t, r), [0, 0, 0]), [1, 0, 0], atol=1e-15)


@pytest.mark.parametrize("theta, px, py", [(30.0, 2.0, -1.0), (-135.0, 0.5, 4.0), (90.0, 0.0, 0.0)])
def test_rotation_about_a_point_closed_form(theta, px, py):
    c, s = np.cos(np.radians(theta)), np.sin(np.radians(theta))
    closed_form = np.array([
        [c, -s, 0, px - px * c + py * s],
        [s, c, 0, py - px * s - py * c],
        [0, 0, 1, 0],
        [0, 0, 0, 1],
    ])
    m = tf.compose(tf.translate(px, py, 0), tf.rotate_z(theta), tf.translate(-px, -py, 0))
    np.testing.assert_allclose(m, closed_form, atol=1e-15)
    np.testing.assert_allclose(tf.rotate([0, 0, 1], theta, about=[px, py, 0]), closed_form, atol=1e-14)


def test_halfway_matrix_is_not_a_rotation_but_slerp_halfway_is():
    m0, m60 = tf.rotate_x(0), tf.rotate_x(60)
    half = 0.5 * m0 + 0.5 * m60
    np.testing.assert_allclose(half[1:3, 1:3], [[0.75, -np.sqrt(3) / 4], [np.sqrt(3) / 4, 0.75]], atol=1e-15)
    assert not tf.is_orthonormal(half)
    assert abs(np.linalg.det(half[:3, :3]) - 1) > 0.1
    assert np.degrees(np.arccos(0.75)) != pytest.approx(np.degrees(np.arcsin(np.sqrt(3) / 4)))
    q = slerp(Quat.from_matrix(m0), Quat.from_matrix(m60), 0.5)
    np.testing.assert_allclose(q.to_matrix4(), tf.rotate_x(30), atol=1e-15)


def test_lerping_euler_angles_is_not_interpolating_rotations():
    start, end = np.array([0.0, 90.0, 0.0]), np.array([90.0, 45.0, 90.0])
    euler_mid = 0.5 * start + 0.5 * end
    np.testing.assert_array_equal(euler_mid, [45.0, 67.5, 45.0])
    # Fixed x-y-z angles, as on the lecture's fixed-angle slide.
    a, b = Quat.from_euler(start, "xyz", intrinsic=False), Quat.from_euler(end, "xyz", intrinsic=False)
    true_mid = slerp(a, b, 0.5)
    lerped = Quat.from_euler(euler_mid, "xyz", intrinsic=False)
    assert true_mid.angle_to(lerped) > 10.0                        # a different rotation
    assert true_mid.angle_to(a) == pytest.approx(a.angle_to(b) / 2)  # slerp: truly halfway
    assert true_mid.angle_to(b) == pytest.approx(a.angle_to(b) / 2)
    assert abs(lerped.angle_to(a) - lerped.angle_to(b)) > 10.0      # the Euler lerp is not
    np.testing.assert_allclose(matrix_to_euler(true_mid.to_matrix(), "xyz", intrinsic=False).angles,
                               [90.0, 67.5, 90.0], atol=1e-9)


def test_slerp_has_constant_angular_speed_and_lerp_does_not():
    a = Quat.from_axis_angle([1, 2, 3], 10)
    b = Quat.from_axis_angle([-2, 1, 0.5], 160)
    t = np.linspace(0, 1, 11)                                        # 10 steps
    def step_angles(q):
        return np.array([q[i].angle_to(q[i + 1]) for i in range(10)])
    s_steps, l_steps = step_angles(slerp(a, b, t)), step_angles(lerp(a, b, t))
    total = a.angle_to(b)
    np.testing.assert_allclose(s_steps, total / 10, rtol=1e-9)
    assert l_steps.max() - l_steps.min() > 0.05 * total / 10        # uneven ...
    assert l_steps[5] > l_steps[0] and l_steps[4] > l_steps[9]       # ... faster in the middle
    assert l_steps.sum() == pytest.approx(total, rel=1e-9)          # on the same great arc


def test_quaternion_concatenation_order():
    # q_net = q3 q2 q1 applies q1 first: v' = q3 q2 q1 v q1^-1 q2^-1 q3^-1
    q1, q2, q3 = (Quat.from_axis_angle(ax, ang) for ax, ang in (([1, 0, 0], 90), ([0, 1, 0], 90), ([0, 0, 1], 45)))
    v = np.array([0.0, 1.0, 0.0])
    np.testing.assert_allclose((q3 * q2 * q1).rotate(v), q3.rotate(q2.rotate(q1.rotate(v))), atol=1e-15)
    m = euler_to_matrix([90, 90, 45], "xyz", intrinsic=False)         # Rz(45) Ry(90) Rx(90)
    np.testing.assert_allclose((q3 * q2 * q1).to_matrix(), m, atol=1e-15)
