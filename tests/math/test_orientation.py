"""Euler/fixed angles and axis-angle against scipy.spatial.transform.Rotation."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from pipeline import orientation as ori
from pipeline.math.transforms import rotate_x, rotate_y, rotate_z
from tests.strategies import angle, angles3, axis, point3

orders = st.sampled_from(ori.EULER_ORDERS)


def scipy_seq(order: str, intrinsic: bool) -> str:
    """scipy spells intrinsic orders in capitals, extrinsic (fixed) in lower case."""
    return order.upper() if intrinsic else order


@given(angles3, orders, st.booleans())
def test_euler_to_matrix_matches_scipy(a, order, intrinsic):
    expected = Rotation.from_euler(scipy_seq(order, intrinsic), a, degrees=True).as_matrix()
    np.testing.assert_allclose(ori.euler_to_matrix(a, order, intrinsic), expected, atol=1e-12)


@given(angles3, orders, st.booleans())
def test_matrix_to_euler_rebuilds_the_matrix(a, order, intrinsic):
    m = ori.euler_to_matrix(a, order, intrinsic)
    result = ori.matrix_to_euler(m, order, intrinsic)
    np.testing.assert_allclose(ori.euler_to_matrix(result.angles, order, intrinsic), m, atol=1e-9)


@given(angles3, orders, st.booleans())
def test_matrix_to_euler_matches_scipy_away_from_lock(a, order, intrinsic):
    m = ori.euler_to_matrix(a, order, intrinsic)
    result = ori.matrix_to_euler(m, order, intrinsic)
    proper = order[0] == order[2]
    middle = np.radians(result.angles[1])
    if (np.abs(np.sin(middle)) if proper else np.abs(np.cos(middle))) < 1e-4:
        return  # near lock the split between first and third angle is ill-conditioned
    assert not result.gimbal_lock
    expected = Rotation.from_matrix(m).as_euler(scipy_seq(order, intrinsic), degrees=True)
    diff = (result.angles - expected + 180.0) % 360.0 - 180.0  # +180 and -180 are the same angle
    np.testing.assert_allclose(diff, 0.0, atol=1e-6)


@pytest.mark.parametrize("order", ori.EULER_ORDERS)
@pytest.mark.parametrize("intrinsic", [True, False])
def test_gimbal_lock_is_reported_and_decomposition_stays_valid(order, intrinsic, rng):
    locked_middle = [0.0, 180.0] if order[0] == order[2] else [90.0, -90.0]
    for middle in locked_middle:
        a = np.array([rng.uniform(-170, 170), middle, rng.uniform(-170, 170)])
        m = ori.euler_to_matrix(a, order, intrinsic)
        result = ori.matrix_to_euler(m, order, intrinsic)
        assert result.gimbal_lock is True
        np.testing.assert_allclose(ori.euler_to_matrix(result.angles, order, intrinsic), m, atol=1e-12)
        assert abs(result.angles[2 if intrinsic else 0]) < 1e-9
    free = ori.matrix_to_euler(ori.euler_to_matrix([10, 45, 20], order, intrinsic), order, intrinsic)
    assert free.gimbal_lock is False


def test_matrix_to_euler_works_on_stacks(rng):
    a = rng.uniform(-80, 80, size=(6, 3))
    result = ori.matrix_to_euler(ori.euler_to_matrix(a, "zyx"), "zyx")
    np.testing.assert_allclose(result.angles, a, atol=1e-10)
    assert result.gimbal_lock.shape == (6,) and not result.gimbal_lock.any()


def test_lecture_euler_identity():
    # R''z(90) R'y(45) Rx(10), about the moving axes, equals Rx(10) Ry(45) Rz(90) in fixed axes.
    rx, ry, rz = rotate_x(10)[:3, :3], rotate_y(45)[:3, :3], rotate_z(90)[:3, :3]
    ry_moved = rx @ ry @ rx.T                      # y axis after the x turn: Rx(10) Ry(45) Rx(-10)
    rz_moved = (rx @ ry) @ rz @ (rx @ ry).T        # z axis after both turns
    np.testing.assert_allclose(rz_moved @ ry_moved @ rx, rx @ ry @ rz, atol=1e-15)
    np.testing.assert_allclose(ori.euler_to_matrix([10, 45, 90], "xyz", intrinsic=True), rx @ ry @ rz, atol=1e-15)
    # Fixed angles x-y-z (10, 45, 90): M = Rz(90) Ry(45) Rx(10).
    np.testing.assert_allclose(ori.euler_to_matrix([10, 45, 90], "xyz", intrinsic=False), rz @ ry @ rx, atol=1e-15)


@given(axis, angle)
def test_axis_angle_matches_scipy(ax, a):
    rotvec = ax / np.linalg.norm(ax) * np.radians(a)
    np.testing.assert_allclose(ori.axis_angle_to_matrix(ax, a), Rotation.from_rotvec(rotvec).as_matrix(), atol=1e-12)


@given(axis, st.floats(0.0, 180.0))
def test_matrix_to_axis_angle_round_trip(ax, a):
    r, t = ori.matrix_to_axis_angle(ori.axis_angle_to_matrix(ax, a))
    np.testing.assert_allclose(ori.axis_angle_to_matrix(r, t), ori.axis_angle_to_matrix(ax, a), atol=1e-9)
    assert 0.0 <= t <= 180.0
    assert abs(np.linalg.norm(r) - 1.0) < 1e-12
    expected = np.degrees(np.linalg.norm(Rotation.from_matrix(ori.axis_angle_to_matrix(ax, a)).as_rotvec()))
    assert abs(t - expected) < 1e-6


def test_matrix_to_axis_angle_at_180_degrees():
    r, t = ori.matrix_to_axis_angle(ori.axis_angle_to_matrix([1, 2, 2], 180))
    assert t == pytest.approx(180.0)
    np.testing.assert_allclose(np.abs(r), [1 / 3, 2 / 3, 2 / 3], atol=1e-12)


@given(point3, axis, angle)
def test_lecture_axis_angle_formula_on_points(p, ax, a):
    np.testing.assert_allclose(ori.rotate_axis_angle(p, ax, a), ori.axis_angle_to_matrix(ax, a) @ p, atol=1e-9)


def test_degrees_of_freedom_table(rng):
    """Numbers minus independent constraints: each representation has 3 DOF.

    The constraints' independence is measured, not assumed: the rank of the
    constraint Jacobian at a random sample.
    """
    for numbers, constraints in ori.DEGREES_OF_FREEDOM.values():
        assert numbers - constraints == 3
    eps = 1e-6

    def jacobian_rank(f, x):
        cols = [(f(x + eps * e) - f(x - eps * e)) / (2 * eps) for e in np.eye(len(x))]
        return np.linalg.matrix_rank(np.array(cols).T, tol=1e-6)

    r = Rotation.random(random_state=1).as_matrix().ravel()
    matrix_constraints = lambda m: (m.reshape(3, 3).T @ m.reshape(3, 3))[np.triu_indices(3)]
    assert ori.DEGREES_OF_FREEDOM["3x3 matrix"] == (9, jacobian_rank(matrix_constraints, r))
    q = Rotation.random(random_state=2).as_quat()
    assert ori.DEGREES_OF_FREEDOM["quaternion"] == (4, jacobian_rank(lambda v: np.array([v @ v]), q))
    aa = np.append(rng.normal(size=3), 40.0)
    aa[:3] /= np.linalg.norm(aa[:3])
    assert ori.DEGREES_OF_FREEDOM["axis-angle"] == (4, jacobian_rank(lambda v: np.array([v[:3] @ v[:3]]), aa))
    # Euler angles: 3 free numbers, so the map to matrices has rank 3 ...
    to_m = lambda v: ori.euler_to_matrix(np.degrees(v), "xyz").ravel()
    assert jacobian_rank(to_m, np.radians([10.0, 45.0, 90.0])) == 3
    # ... except at gimbal lock, where one degree of freedom is lost.
    assert jacobian_rank(to_m, np.radians([10.0, 90.0, 30.0])) == 2


@pytest.mark.parametrize("call, match", [
    (lambda: ori.euler_to_matrix([1, 2, 3], "xyy"), r"order must be one of xyz, .*got 'xyy'"),
    (lambda: ori.euler_to_matrix([1, 2, 3], "XYZ"), r"got 'XYZ'"),
    (lambda: ori.euler_to_matrix([1, 2], "xyz"), r"angles must have shape \(\.\.\., 3\)"),
    (lambda: ori.euler_to_matrix([1, np.inf, 3]), r"angles must be finite"),
    (lambda: ori.axis_angle_to_matrix([0, 0, 0], 30), r"axis must have non-zero length"),
    (lambda: ori.matrix_to_euler(np.eye(3) * 2), r"m must be a rotation \(orthonormal, det \+1\)"),
    (lambda: ori.matrix_to_axis_angle(np.diag([1.0, 1.0, -1.0])), r"m must be a rotation"),
])
def test_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()
