"""pipeline.math.transforms against closed forms, PyGLM and each other."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from pyglm import glm

from pipeline import transforms as tf
from tests.strategies import angle, axis, point3


def glm_to_np(m) -> np.ndarray:
    """PyGLM stores columns: m[c][r]. Return the matrix as m[row, col]."""
    return np.array(m.to_list(), dtype=np.float64).T


@given(axis, angle)
def test_rotate_matches_pyglm(ax, a):
    expected = glm_to_np(glm.rotate(glm.dmat4(1.0), float(np.radians(a)), glm.dvec3(*ax)))
    np.testing.assert_allclose(tf.rotate(ax, a), expected, atol=1e-12)


@pytest.mark.parametrize("builder, axis_vec", [(tf.rotate_x, (1, 0, 0)), (tf.rotate_y, (0, 1, 0)), (tf.rotate_z, (0, 0, 1))])
@given(a=angle)
def test_axis_rotations_match_pyglm(builder, axis_vec, a):
    expected = glm_to_np(glm.rotate(glm.dmat4(1.0), float(np.radians(a)), glm.dvec3(*axis_vec)))
    np.testing.assert_allclose(builder(a), expected, atol=1e-12)


def test_rotate_z_is_counter_clockwise():
    # The lecture: x' = x cos t - y sin t, y' = x sin t + y cos t; +x turns to +y.
    np.testing.assert_allclose(tf.apply(tf.rotate_z(90), [1.0, 0.0, 0.0]), [0.0, 1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(tf.apply(tf.rotate_x(90), [0.0, 1.0, 0.0]), [0.0, 0.0, 1.0], atol=1e-15)
    np.testing.assert_allclose(tf.apply(tf.rotate_y(90), [0.0, 0.0, 1.0]), [1.0, 0.0, 0.0], atol=1e-15)


def test_translate_and_scale_match_pyglm():
    np.testing.assert_array_equal(tf.translate(1.5, -2, 3), glm_to_np(glm.translate(glm.dmat4(1), glm.dvec3(1.5, -2, 3))))
    np.testing.assert_array_equal(tf.scale(2, 3, -4), glm_to_np(glm.scale(glm.dmat4(1), glm.dvec3(2, 3, -4))))
    np.testing.assert_array_equal(tf.scale(2), np.diag([2.0, 2.0, 2.0, 1.0]))


@given(point3, st.tuples(*[st.floats(0.1, 10.0)] * 3))
def test_scale_about_point_keeps_the_point_fixed(pivot, s):
    m = tf.scale(*s, about=pivot)
    np.testing.assert_allclose(tf.apply(m, pivot), pivot, atol=1e-9)
    np.testing.assert_allclose(m, tf.compose(tf.translate(*pivot), tf.scale(*s), tf.translate(*-pivot)), atol=1e-12)


@given(point3, point3, angle)
def test_rotate_about_line_equals_rodrigues(p, q, a):
    if np.linalg.norm(q - p) < 1e-3:
        return
    np.testing.assert_allclose(tf.rotate_about_line(p, q, a), tf.rotate(q - p, a, about=p), atol=1e-9)


@pytest.mark.parametrize("direction", [(0, 0, 1), (0, 0, -1), (0, 1, 0), (0, -1, 0), (1, 0, 0), (0, 1e-14, 1)])
def test_rotate_about_line_with_axis_on_coordinate_axes(direction, rng):
    p = rng.normal(size=3)
    q = p + np.array(direction, dtype=float)
    for a in (-120.0, 33.0, 90.0, 180.0):
        np.testing.assert_allclose(tf.rotate_about_line(p, q, a), tf.rotate(direction, a, about=p), atol=1e-12)


def test_rotate_about_line_keeps_the_line_fixed(rng):
    p, q = rng.normal(size=3), rng.normal(size=3)
    m = tf.rotate_about_line(p, q, 77.0)
    for t in (-2.0, 0.0, 0.5, 3.0):
        on_line = p + t * (q - p)
        np.testing.assert_allclose(tf.apply(m, on_line), on_line, atol=1e-12)


def test_builders_work_on_arrays(rng):
    a = rng.uniform(-180, 180, size=7)
    stacked = tf.rotate_x(a)
    assert stacked.shape == (7, 4, 4)
    for i in range(7):
        np.testing.assert_array_equal(stacked[i], tf.rotate_x(a[i]))
    t = tf.translate(a, 0.0, 1.0)
    assert t.shape == (7, 4, 4)
    np.testing.assert_array_equal(t[:, 0, 3], a)
    axes = rng.normal(size=(7, 3))
    r = tf.rotate(axes, a)
    for i in range(7):
        np.testing.assert_allclose(r[i], tf.rotate(axes[i], a[i]), atol=1e-15)


def test_compose_applies_rightmost_first():
    t, r, s = tf.translate(1, 0, 0), tf.rotate_z(90), tf.scale(2, 1, 1)
    p = tf.point(1, 0, 0)
    np.testing.assert_allclose(tf.compose(t, r, s) @ p, t @ (r @ (s @ p)))
    # S first: (1,0,0) -> (2,0,0) -> rotated to (0,2,0) -> translated to (1,2,0)
    np.testing.assert_allclose(tf.apply(tf.compose(t, r, s), [1, 0, 0]), [1, 2, 0], atol=1e-15)


def test_translation_moves_points_not_vectors():
    m = tf.translate(5, -3, 2)
    np.testing.assert_array_equal(m @ tf.point(1, 2, 3), [6, -1, 5, 1])
    np.testing.assert_array_equal(m @ tf.vector(1, 2, 3), [1, 2, 3, 0])
    np.testing.assert_array_equal(tf.apply(m, tf.vector(1, 2, 3)), [1, 2, 3, 0])
    np.testing.assert_array_equal(tf.apply(m, [1, 2, 3]), [6, -1, 5])


def test_apply_shapes(rng):
    m = tf.compose(tf.translate(1, 2, 3), tf.rotate([1, 1, 0], 40))
    pts = rng.normal(size=(5, 3))
    out = tf.apply(m, pts)
    assert out.shape == (5, 3)
    for i in range(5):
        np.testing.assert_allclose(out[i], (m @ np.append(pts[i], 1.0))[:3])
    h = np.concatenate([pts, np.zeros((5, 1))], axis=1)
    np.testing.assert_allclose(tf.apply(m, h), h @ m.T)
    with pytest.raises(ValueError, match=r"xyz_or_xyzw must have shape"):
        tf.apply(m, np.zeros((5, 2)))


@given(axis, angle, point3, st.tuples(*[st.floats(0.1, 5.0)] * 3))
def test_inverse_affine(ax, a, t, s):
    m = tf.compose(tf.translate(*t), tf.rotate(ax, a), tf.scale(*s))
    np.testing.assert_allclose(tf.inverse_affine(m) @ m, np.eye(4), atol=1e-9)
    np.testing.assert_allclose(tf.inverse_affine(m), np.linalg.inv(m), atol=1e-9)


def test_inverse_affine_refuses_projective_and_singular():
    with pytest.raises(ValueError, match="affine"):
        tf.inverse_affine(np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, -1, 0]], float))
    with pytest.raises(ValueError, match="singular"):
        tf.inverse_affine(tf.scale(1, 0, 1))


@given(axis, angle)
def test_rotations_are_orthonormal_scales_are_not(ax, a):
    assert tf.is_orthonormal(tf.rotate(ax, a))
    assert not tf.is_orthonormal(tf.compose(tf.rotate(ax, a), tf.scale(1, 2, 1)))


def test_normal_matrix_keeps_normals_perpendicular(rng):
    m = tf.compose(tf.rotate([0, 1, 1], 30), tf.scale(3, 1, 0.5))
    tangent, normal = np.array([1.0, -1.0, 0.0]), np.array([1.0, 1.0, 0.0])   # perpendicular
    moved_tangent = m[:3, :3] @ tangent
    assert abs((m[:3, :3] @ normal) @ moved_tangent) > 1e-3                  # the model matrix tilts it
    assert abs((tf.normal_matrix(m) @ normal) @ moved_tangent) < 1e-12        # the normal matrix does not
    np.testing.assert_allclose(tf.normal_matrix(m), np.linalg.inv(m[:3, :3]).T)
    np.testing.assert_allclose(tf.normal_matrix(tf.rotate([1, 2, 3], 50))[:3, :3], tf.rotate([1, 2, 3], 50)[:3, :3])


@pytest.mark.parametrize("call, match", [
    (lambda: tf.rotate([0, 0, 0], 10), r"axis must have non-zero length, got \(0, 0, 0\)"),
    (lambda: tf.rotate([1, 0, 0], np.nan), r"angle must be finite, got nan"),
    (lambda: tf.translate(1, np.inf, 0), r"ty must be finite, got inf"),
    (lambda: tf.rotate_about_line([1, 2, 3], [1, 2, 3], 5), r"p and q must be distinct"),
    (lambda: tf.scale("big"), r"sx must be numeric, got 'big'"),
    (lambda: tf.compose(), r"compose needs at least one matrix"),
    (lambda: tf.compose(np.eye(4), np.eye(2)), r"matrices\[1\] must have shape"),
])
def test_bad_input_names_argument_and_value(call, match):
    with pytest.raises(ValueError, match=match):
        call()
