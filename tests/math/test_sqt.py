"""SQT transforms against their own matrices."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from pipeline.math.quaternion import Quat
from pipeline.math.sqt import SQT, interpolate
from pipeline.math.transforms import compose, rotate, scale, translate
from tests.strategies import point3, unit_quat_xyzw

uniform = st.floats(0.1, 5.0)


@given(st.tuples(uniform, uniform, uniform), unit_quat_xyzw, point3)
def test_to_matrix_is_t_r_s(s, q, t):
    sqt = SQT(s, Quat(q), t)
    expected = compose(translate(*t), Quat(q).to_matrix4(), scale(*s))
    np.testing.assert_allclose(sqt.to_matrix(), expected, atol=1e-12)
    p = np.array([0.3, -2.0, 1.5])
    np.testing.assert_allclose(sqt.apply(p), (expected @ np.append(p, 1))[:3], atol=1e-9)


@given(uniform, unit_quat_xyzw, point3, st.tuples(uniform, uniform, uniform), unit_quat_xyzw, point3)
def test_composition_matches_matrix_product(sa, qa, ta, sb, qb, tb):
    a, b = SQT(sa, Quat(qa), ta), SQT(sb, Quat(qb), tb)
    np.testing.assert_allclose((a * b).to_matrix(), a.to_matrix() @ b.to_matrix(), atol=1e-8)


@given(uniform, unit_quat_xyzw, point3)
def test_inverse(s, q, t):
    a = SQT(s, Quat(q), t)
    np.testing.assert_allclose(a.inverse().to_matrix(), np.linalg.inv(a.to_matrix()), atol=1e-8)
    np.testing.assert_allclose((a * a.inverse()).to_matrix(), np.eye(4), atol=1e-8)


def test_non_uniform_scale_cannot_compose_or_invert():
    a = SQT((1, 2, 1), Quat.identity(), (0, 0, 0))
    b = SQT(1, Quat.from_axis_angle([0, 0, 1], 45), (0, 0, 0))
    with pytest.raises(ValueError, match=r"scale must be uniform to compose SQTs, got \(1.0, 2.0, 1.0\)"):
        a * b
    with pytest.raises(ValueError, match="scale must be uniform to invert"):
        a.inverse()
    # and the product really is no SQT: the 3x3 part is a shear, not R S
    m = (a.to_matrix() @ b.to_matrix())[:3, :3]
    col_dots = m.T @ m
    assert abs(col_dots[0, 1]) > 0.1


def test_interpolate_lerps_scale_and_translation_and_slerps_rotation():
    a = SQT(1.0, Quat.from_axis_angle([0, 1, 0], 0), (0, 0, 0))
    b = SQT(3.0, Quat.from_axis_angle([0, 1, 0], 90), (2, 4, -6))
    mid = interpolate(a, b, 0.25)
    np.testing.assert_allclose(mid.scale, [1.5, 1.5, 1.5])
    np.testing.assert_allclose(mid.translation, [0.5, 1.0, -1.5])
    np.testing.assert_allclose(mid.rotation.to_matrix(), rotate([0, 1, 0], 22.5)[:3, :3], atol=1e-12)


def test_bad_input():
    with pytest.raises(ValueError, match=r"scale must be non-zero on every axis"):
        SQT((1, 0, 1))
    with pytest.raises(ValueError, match=r"translation must have shape \(\.\.\., 3\)"):
        SQT(1, None, (1, 2))
    with pytest.raises(ValueError, match="rotation must be a single Quat"):
        SQT(1, np.eye(3))
