"""Orientation representations: fixed and Euler angles, axis-angle.

Angles are in degrees. Matrices come back as 3x3 rotations (stacks
(..., 3, 3)); 3x3 or 4x4 matrices are accepted, of which the upper 3x3 is
used. Quaternions live in :mod:`pipeline.math.quaternion`.

Euler angles (``intrinsic=True``) turn about the axes of the body, which
move with it: order "xyz" with angles (a, b, c) is R_x(a), then R'_y(b)
about the new y, then R''_z(c) about the twice-turned z, and the lecture
shows that this equals R_x(a) R_y(b) R_z(c) in fixed axes. Fixed angles
(``intrinsic=False``) turn about the world axes, so "xyz" is
R_z(c) R_y(b) R_x(a): the same rotations in reverse order.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from pipeline.math import checks
from pipeline.math.checks import EULER_ORDERS
from pipeline.math.quaternion import Quat
from pipeline.math.transforms import rotation_matrix3

__all__ = [
    "DEGREES_OF_FREEDOM", "EULER_ORDERS", "EulerAngles", "axis_angle_to_matrix",
    "euler_to_matrix", "matrix_to_axis_angle", "matrix_to_euler", "rotate_axis_angle",
]

# Below this |cos(middle angle)| (Tait-Bryan) or |sin(middle angle)| (proper
# Euler) the first and third axes line up: gimbal lock. Taking c = 0 there
# errs by up to this much; just outside it the general formulas stay exact.
GIMBAL_LOCK_TOLERANCE = 1e-10

# The lecture's table: numbers stored and constraints between them, for
# 3 degrees of freedom in every case.
DEGREES_OF_FREEDOM = {
    "euler angles": (3, 0),
    "axis-angle": (4, 1),       # the axis has unit length
    "quaternion": (4, 1),       # the quaternion has unit length
    "3x3 matrix": (9, 6),       # three unit columns, pairwise perpendicular
}


class EulerAngles(NamedTuple):
    """A decomposition: ``angles`` (..., 3) in degrees, and whether each matrix was at gimbal lock.

    At gimbal lock only the sum (or difference) of the first and third
    angles is determined. One of them is then 0 up to rounding (the third
    for Euler angles, the first for fixed angles) and the other carries the
    whole turn, so the angles still rebuild the matrix.
    """

    angles: np.ndarray
    gimbal_lock: bool | np.ndarray


def _elementary(axis: int, angle: np.ndarray) -> np.ndarray:
    """3x3 rotations about coordinate axis ``axis`` by ``angle`` degrees."""
    a = np.radians(angle)
    c, s = np.cos(a), np.sin(a)
    m = np.broadcast_to(np.eye(3), np.shape(a) + (3, 3)).copy()
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    m[..., i, i], m[..., i, j], m[..., j, i], m[..., j, j] = c, -s, s, c
    return m


def euler_to_matrix(angles: ArrayLike, order: str = "xyz", intrinsic: bool = True) -> np.ndarray:
    """The rotation matrix of Euler (intrinsic) or fixed (extrinsic) angles, (..., 3) -> (..., 3, 3)."""
    axes = checks.euler_order(order)
    a = checks.finite("angles", angles, last=3)
    r = [_elementary(axis, a[..., i]) for i, axis in enumerate(axes)]
    return r[0] @ r[1] @ r[2] if intrinsic else r[2] @ r[1] @ r[0]


def _parity(i: int, j: int) -> float:
    """+1 when (i, j, third axis) is a cyclic permutation of (x, y, z), else -1."""
    return 1.0 if (j - i) % 3 == 1 else -1.0


def _intrinsic_angles(m: np.ndarray, axes: tuple[int, int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Angles (..., 3) with R_i(a) R_j(b) R_k(c) = m, and the gimbal-lock mask.

    a and b come from entries of m; c then comes from N = R_i(a)^T m, which
    equals R_j(b) R_k(c) and whose row j holds cos c and sin c whatever b
    is. So c always makes up for the a chosen, and the angles rebuild m to
    rounding error even next to gimbal lock, where a alone is ill-defined.
    """
    i, j, k0 = axes
    s = _parity(i, j)
    proper = k0 == i
    k = 3 - i - j
    if proper:                                    # i, j, i
        sin_b = np.hypot(m[..., i, j], m[..., i, k])
        b = np.arctan2(sin_b, m[..., i, i])
        a = np.arctan2(m[..., j, i], -s * m[..., k, i])
        locked = sin_b < GIMBAL_LOCK_TOLERANCE
    else:                                         # i, j, k distinct
        cos_b = np.hypot(m[..., i, i], m[..., i, j])
        b = np.arctan2(s * m[..., i, k], cos_b)
        a = np.arctan2(-s * m[..., j, k], m[..., k, k])
        locked = cos_b < GIMBAL_LOCK_TOLERANCE
    # At lock m depends on a +- c alone: take a as if c were 0; c then comes
    # out as 0 up to rounding, or as the small remainder just beside lock.
    a = np.where(locked, np.arctan2(s * m[..., k, j], m[..., j, j]), a)
    n = np.swapaxes(_elementary(i, np.degrees(a)), -1, -2) @ m
    if proper:
        c = np.arctan2(-s * n[..., j, k], n[..., j, j])
    else:
        c = np.arctan2(s * n[..., j, i], n[..., j, j])
    return np.degrees(np.stack([a, b, c], axis=-1)), locked


def matrix_to_euler(m: ArrayLike, order: str = "xyz", intrinsic: bool = True) -> EulerAngles:
    """Euler or fixed angles of a rotation matrix: the inverse of :func:`euler_to_matrix`.

    Ranges: first and third angle in (-180, 180]; the middle one in
    [-90, 90] for Tait-Bryan orders and [0, 180] for proper Euler orders.
    """
    axes = checks.euler_order(order)
    r = checks.rotation("m", m)
    if intrinsic:
        angles, locked = _intrinsic_angles(r, axes)
    else:
        # Fixed "ijk" by (a, b, c) is R_k(c) R_j(b) R_i(a): intrinsic "kji" by (c, b, a).
        angles, locked = _intrinsic_angles(r, axes[::-1])
        angles = angles[..., ::-1]
    return EulerAngles(angles, bool(locked) if np.ndim(locked) == 0 else locked)


def axis_angle_to_matrix(axis: ArrayLike, angle: ArrayLike) -> np.ndarray:
    """The 3x3 rotation by ``angle`` degrees counter-clockwise about ``axis`` (any length but 0)."""
    return rotation_matrix3(axis, angle)


def matrix_to_axis_angle(m: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """(unit axis (..., 3), angle in [0, 180] degrees) of a rotation matrix.

    Goes through the quaternion, which stays accurate near 0 and 180 degrees
    where the trace formula does not. With no rotation the axis is +z.
    """
    return Quat.from_matrix(m).to_axis_angle()


def rotate_axis_angle(p: ArrayLike, axis: ArrayLike, angle: ArrayLike) -> np.ndarray:
    """The lecture's R(p, r, theta) = cos(theta) p + (1 - cos(theta)) (p . r) r + sin(theta) (r x p).

    Rotates points or vectors ``p`` (..., 3) directly, with no matrix.
    """
    p = checks.finite("p", p, last=3)
    r = checks.unit("axis", axis)
    t = np.radians(checks.finite("angle", angle))[..., None]
    return np.cos(t) * p + (1 - np.cos(t)) * np.sum(p * r, axis=-1, keepdims=True) * r + np.sin(t) * np.cross(r, p)
