"""pipeline.math.quaternion against scipy's Rotation and Slerp and PyGLM's quat."""

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from pyglm import glm
from scipy.spatial.transform import Rotation, Slerp

from pipeline.math.orientation import EULER_ORDERS, axis_angle_to_matrix, euler_to_matrix
from pipeline.math.quaternion import Quat, lerp, slerp
from tests.strategies import angle, angles3, axis, point3, unit_quat_xyzw


def same_rotation(p: Quat, q: Quat, atol: float = 1e-9) -> bool:
    """q and -q are the same rotation."""
    return np.allclose(p.xyzw, q.xyzw, atol=atol) or np.allclose(p.xyzw, -q.xyzw, atol=atol)


@given(unit_quat_xyzw, unit_quat_xyzw)
def test_product_matches_pyglm(a, b):
    ga, gb = glm.dquat(a[3], a[0], a[1], a[2]), glm.dquat(b[3], b[0], b[1], b[2])
    g = ga * gb
    np.testing.assert_allclose((Quat(a) * Quat(b)).xyzw, [g.x, g.y, g.z, g.w], atol=1e-14)


@given(unit_quat_xyzw, unit_quat_xyzw, point3)
def test_product_rotates_by_right_operand_first(a, b, v):
    p, q = Quat(a), Quat(b)
    np.testing.assert_allclose((p * q).rotate(v), p.rotate(q.rotate(v)), atol=1e-9)


@given(unit_quat_xyzw, point3)
def test_rotate_matches_scipy_and_matrix(q, v):
    np.testing.assert_allclose(Quat(q).rotate(v), Rotation.from_quat(q).apply(v), atol=1e-9)
    np.testing.assert_allclose(Quat(q).to_matrix() @ v, Quat(q).rotate(v), atol=1e-9)


@given(unit_quat_xyzw)
def test_to_matrix_matches_scipy(q):
    np.testing.assert_allclose(Quat(q).to_matrix(), Rotation.from_quat(q).as_matrix(), atol=1e-12)
    m4 = Quat(q).to_matrix4()
    np.testing.assert_allclose(m4[:3, :3], Quat(q).to_matrix())
    np.testing.assert_array_equal(m4[3], [0, 0, 0, 1])
    np.testing.assert_array_equal(m4[:3, 3], [0, 0, 0])


@given(unit_quat_xyzw)
def test_from_matrix_round_trip_and_scipy(q):
    m = Rotation.from_quat(q).as_matrix()
    back = Quat.from_matrix(m)
    assert same_rotation(back, Quat(q))
    assert back.w >= 0
    assert same_rotation(back, Quat(Rotation.from_matrix(m).as_quat()))


@pytest.mark.parametrize("branch, xyzw", [
    ("trace (w largest)", [0.1, 0.2, 0.3, 0.9]),
    ("m00 (x largest)", [0.9, 0.2, 0.3, 0.1]),
    ("m11 (y largest)", [0.2, 0.9, 0.3, 0.1]),
    ("m22 (z largest)", [0.2, 0.3, 0.9, 0.1]),
    ("180 degrees about x", [1.0, 0.0, 0.0, 0.0]),
    ("180 degrees about y", [0.0, 1.0, 0.0, 0.0]),
    ("180 degrees about z", [0.0, 0.0, 1.0, 0.0]),
    ("180 degrees about a diagonal", [0.6, 0.0, -0.8, 0.0]),
])
def test_shepperd_branches(branch, xyzw):
    q = Quat(xyzw).normalized()
    back = Quat.from_matrix(q.to_matrix())
    assert same_rotation(back, q, atol=1e-14), branch


def test_from_matrix_stack_mixes_branches():
    qs = Quat(np.array([[0.1, 0.2, 0.3, 0.9], [0.9, 0.2, 0.3, 0.1], [0.2, 0.9, 0.3, 0.1], [0.2, 0.3, 0.9, 0.1]])).normalized()
    back = Quat.from_matrix(qs.to_matrix())
    np.testing.assert_allclose(back.xyzw, qs.xyzw, atol=1e-14)   # all these have w > 0


@given(axis, angle)
def test_from_axis_angle_matches_matrix_and_pyglm(ax, a):
    q = Quat.from_axis_angle(ax, a)
    np.testing.assert_allclose(q.to_matrix(), axis_angle_to_matrix(ax, a), atol=1e-12)
    g = glm.angleAxis(float(np.radians(a)), glm.normalize(glm.dvec3(*ax)))
    np.testing.assert_allclose(q.xyzw, [g.x, g.y, g.z, g.w], atol=1e-12)


@given(angles3, st.sampled_from(EULER_ORDERS), st.booleans())
def test_from_euler_matches_matrix(a, order, intrinsic):
    q = Quat.from_euler(a, order, intrinsic)
    np.testing.assert_allclose(q.to_matrix(), euler_to_matrix(a, order, intrinsic), atol=1e-12)


@given(unit_quat_xyzw)
def test_conjugate_inverse_norm(q):
    p = Quat(q * 3.0)
    np.testing.assert_allclose(p.norm(), 3.0)
    np.testing.assert_allclose((p * p.inverse()).xyzw, [0, 0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(p.conjugate().xyzw, [-3 * q[0], -3 * q[1], -3 * q[2], 3 * q[3]])
    np.testing.assert_allclose(p.normalized().xyzw, q, atol=1e-15)
    u = Quat(q)
    np.testing.assert_allclose(u.inverse().xyzw, u.conjugate().xyzw, atol=1e-15)


@given(unit_quat_xyzw, unit_quat_xyzw)
def test_angle_to(a, b):
    expected = np.degrees((Rotation.from_quat(a).inv() * Rotation.from_quat(b)).magnitude())
    assert abs(Quat(a).angle_to(Quat(b)) - expected) < 1e-6
    assert Quat(a).angle_to(-Quat(a)) < 1e-6          # q and -q: the same orientation


@given(unit_quat_xyzw, unit_quat_xyzw, st.floats(0.0, 1.0))
def test_slerp_matches_scipy(a, b, t):
    # Rotations exactly 180 degrees apart (dot = 0) have two shortest arcs; either is right.
    assume(abs(np.dot(a, b)) > 1e-6)
    expected = Slerp([0.0, 1.0], Rotation.from_quat([a, b]))([t]).as_quat()[0]
    assert same_rotation(slerp(Quat(a), Quat(b), t), Quat(expected), atol=1e-7)


@given(unit_quat_xyzw, st.tuples(*[st.floats(-1e-7, 1e-7)] * 4), st.floats(0.0, 1.0))
def test_slerp_near_q_and_minus_q(q, noise, t):
    a = Quat(q)
    for b in (Quat(q + np.array(noise)), Quat(-q + np.array(noise))):
        out = slerp(a, b, t)
        assert np.all(np.isfinite(out.xyzw))
        assert abs(out.norm() - 1) < 1e-12
        assert out.angle_to(a) < 1e-4                   # shortest arc: stays put, never swings 360


def test_slerp_and_lerp_take_arrays_of_t():
    a, b = Quat.from_axis_angle([0, 0, 1], 0), Quat.from_axis_angle([0, 0, 1], 90)
    t = np.linspace(0, 1, 5)
    s = slerp(a, b, t)
    assert s.shape == (5,)
    np.testing.assert_allclose(s.to_axis_angle()[1], 90 * t, atol=1e-12)
    assert lerp(a, b, t).shape == (5,)
    np.testing.assert_allclose(lerp(a, b, t)[0].xyzw, a.xyzw)
    np.testing.assert_allclose(lerp(a, b, t)[-1].xyzw, b.xyzw)


def test_lerp_takes_shortest_arc():
    a = Quat.from_axis_angle([0, 1, 0], 10)
    out = lerp(a, -Quat.from_axis_angle([0, 1, 0], 30), 0.5)
    assert abs(out.angle_to(Quat.from_axis_angle([0, 1, 0], 20))) < 1e-9


@pytest.mark.parametrize("call, match", [
    (lambda: Quat(0, 0, 0, 0).normalized(), r"q must be a non-zero quaternion, got \(0.0, 0.0, 0.0, 0.0\)"),
    (lambda: Quat(0, 0, 0, 0).inverse(), r"non-zero quaternion"),
    (lambda: Quat(0, 0, 0, 0).rotate([1, 0, 0]), r"non-zero quaternion"),
    (lambda: Quat([1, 2, 3]), r"xyzw must have shape \(\.\.\., 4\), got shape \(3,\)"),
    (lambda: Quat(1, 2, np.nan, 0), r"xyzw must be finite"),
    (lambda: Quat.from_axis_angle([0, 0, 0], 10), r"axis must have non-zero length"),
    (lambda: Quat.from_matrix(np.eye(3) * 0.5), r"m must be a rotation"),
    (lambda: Quat.from_euler([1, 2, 3], "abc"), r"order must be one of .*got 'abc'"),
    (lambda: slerp(Quat.identity(), Quat.identity(), np.inf), r"t must be finite"),
])
def test_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()
