"""Homogeneous 4x4 transformations, built the way the lecture builds them.

Conventions (those of OpenGL): column vectors, so a matrix ``M`` maps a
point ``p`` to ``M @ p`` and in ``compose(T, R, S)`` = ``T @ R @ S`` the
rightmost matrix, ``S``, is applied first. Angles are in degrees and a
positive angle turns counter-clockwise when one looks from the positive end
of the axis towards the origin. Results are float64. Every builder takes
scalars or arrays of N values and returns a (4, 4) or (N, 4, 4) array.
"""

from __future__ import annotations

from functools import reduce

import numpy as np
from numpy.typing import ArrayLike

from pipeline.errors import InputError, shown
from pipeline.math import checks


def _stack(*args: ArrayLike) -> list[np.ndarray]:
    """Broadcast scalar-or-array arguments to one common shape."""
    return list(np.broadcast_arrays(*args))


def _identity(shape: tuple[int, ...]) -> np.ndarray:
    return np.broadcast_to(np.eye(4), shape + (4, 4)).copy()


def translate(tx: ArrayLike, ty: ArrayLike, tz: ArrayLike) -> np.ndarray:
    """T(t): moves points by (tx, ty, tz); vectors (w = 0) are unchanged."""
    t = np.stack(_stack(*(checks.finite(n, v) for n, v in (("tx", tx), ("ty", ty), ("tz", tz)))), axis=-1)
    m = _identity(t.shape[:-1])
    m[..., :3, 3] = t
    return m


def scale(sx: ArrayLike, sy: ArrayLike | None = None, sz: ArrayLike | None = None,
          about: ArrayLike | None = None) -> np.ndarray:
    """S(s): scales by (sx, sy, sz) about the origin, or about the point ``about``.

    ``scale(s)`` scales uniformly. Scaling about a point P is
    T(P) S T(-P): the point P stays where it is.
    """
    sy = sx if sy is None else sy
    sz = sx if sz is None else sz
    s = np.stack(_stack(*(checks.finite(n, v) for n, v in (("sx", sx), ("sy", sy), ("sz", sz)))), axis=-1)
    m = _identity(s.shape[:-1])
    m[..., 0, 0], m[..., 1, 1], m[..., 2, 2] = s[..., 0], s[..., 1], s[..., 2]
    return _about(m, about)


def _about(m: np.ndarray, pivot: ArrayLike | None) -> np.ndarray:
    """T(P) m T(-P): the transformation ``m`` performed about the point P."""
    if pivot is None:
        return m
    p = checks.finite("about", pivot, last=3)
    return translate(*np.moveaxis(p, -1, 0)) @ m @ translate(*np.moveaxis(-p, -1, 0))


def _rotation_cs(axis: int, c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Rotation about coordinate axis 0, 1 or 2 given cos and sin of the angle."""
    m = _identity(np.shape(c))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    m[..., i, i], m[..., i, j] = c, -s
    m[..., j, i], m[..., j, j] = s, c
    return m


def _radians(name: str, angle: ArrayLike) -> np.ndarray:
    return np.radians(checks.finite(name, angle))


def rotate_x(angle: ArrayLike) -> np.ndarray:
    """R_x(angle): rotation about the x axis; y turns towards z."""
    a = _radians("angle", angle)
    return _rotation_cs(0, np.cos(a), np.sin(a))


def rotate_y(angle: ArrayLike) -> np.ndarray:
    """R_y(angle): rotation about the y axis; z turns towards x."""
    a = _radians("angle", angle)
    return _rotation_cs(1, np.cos(a), np.sin(a))


def rotate_z(angle: ArrayLike) -> np.ndarray:
    """R_z(angle): rotation about the z axis; x turns towards y."""
    a = _radians("angle", angle)
    return _rotation_cs(2, np.cos(a), np.sin(a))


def rotation_matrix3(axis: ArrayLike, angle: ArrayLike) -> np.ndarray:
    """The 3x3 Rodrigues matrix cos(t) I + sin(t) [r]x + (1 - cos(t)) r r^T."""
    r = checks.unit("axis", axis)
    t = _radians("angle", angle)
    r, t = np.broadcast_arrays(r, t[..., None])
    t = t[..., 0]
    c, s = np.cos(t)[..., None, None], np.sin(t)[..., None, None]
    x, y, z = r[..., 0], r[..., 1], r[..., 2]
    zero = np.zeros_like(x)
    cross = np.stack([
        np.stack([zero, -z, y], -1),
        np.stack([z, zero, -x], -1),
        np.stack([-y, x, zero], -1),
    ], -2)
    outer = r[..., :, None] * r[..., None, :]
    return c * np.eye(3) + s * cross + (1 - c) * outer


def rotate(axis: ArrayLike, angle: ArrayLike, about: ArrayLike | None = None) -> np.ndarray:
    """Rotation by ``angle`` about ``axis`` (Rodrigues' formula), through ``about`` if given."""
    r3 = rotation_matrix3(axis, angle)
    m = _identity(r3.shape[:-2])
    m[..., :3, :3] = r3
    return _about(m, about)


def rotate_about_line(p: ArrayLike, q: ArrayLike, angle: ArrayLike) -> np.ndarray:
    """Rotation by ``angle`` about the line through P and Q, built as the lecture does.

    The axis direction is v = (Q - P) / length(Q - P); the angle is counter-clockwise
    seen from Q looking towards P. The matrix is

        T(P) R_y(-theta_y) R_x(-theta_x) R_z(theta) R_x(theta_x) R_y(theta_y) T(-P)

    read right to left: move P to the origin, turn about y by theta_y
    (cos = v_z / r, sin = -v_x / r with r = sqrt(v_x^2 + v_z^2)) so that v
    lies in the yz plane, turn about x by theta_x (cos = r, sin = v_y) so that
    v lies along +z, rotate about z, then undo the alignment and the move.
    When v is already along y (r = 0) the y turn is the identity.
    """
    p = checks.finite("p", p, last=3)
    q = checks.finite("q", q, last=3)
    if np.any(checks.close_points(p, q)):
        raise InputError(f"p and q must be distinct points, got p={shown(p)} q={shown(q)}")
    v = checks.unit("q - p", q - p)
    vx, vy, vz = v[..., 0], v[..., 1], v[..., 2]
    r = np.hypot(vx, vz)
    on_y = r < checks.ZERO_LENGTH
    safe_r = np.where(on_y, 1.0, r)
    cy, sy = np.where(on_y, 1.0, vz / safe_r), np.where(on_y, 0.0, -vx / safe_r)
    align_y = _rotation_cs(1, cy, sy)             # R_y(theta_y)
    align_x = _rotation_cs(0, r, vy)              # R_x(theta_x)
    undo_y = np.swapaxes(align_y, -1, -2)         # R_y(-theta_y)
    undo_x = np.swapaxes(align_x, -1, -2)         # R_x(-theta_x)
    to_origin = translate(*np.moveaxis(-p, -1, 0))
    back = translate(*np.moveaxis(p, -1, 0))
    return compose(back, undo_y, undo_x, rotate_z(angle), align_x, align_y, to_origin)


def compose(*matrices: ArrayLike) -> np.ndarray:
    """The product of ``matrices`` in the order written: the rightmost is applied first.

    ``compose(T, R, S) @ p == T @ (R @ (S @ p))``: scale, then rotate, then
    translate.

    >>> compose(translate(1, 0, 0), rotate_z(90), scale(2)) @ point(1, 0, 0)
    array([1., 2., 0., 1.])
    """
    if not matrices:
        raise InputError("compose needs at least one matrix, got none")
    checked = [checks.matrix(f"matrices[{i}]", m, sizes=(3, 4)) for i, m in enumerate(matrices)]
    sizes = [m.shape[-1] for m in checked]
    if len(set(sizes)) > 1:
        odd = next(i for i, n in enumerate(sizes) if n != sizes[0])
        raise InputError(f"compose takes matrices of one size: matrices[0] is {sizes[0]}x{sizes[0]}, "
                                f"matrices[{odd}] is {sizes[odd]}x{sizes[odd]} (make both 4x4)")
    try:
        return reduce(np.matmul, checked)
    except ValueError as exc:              # stacks whose leading shapes do not broadcast
        raise InputError(f"compose: the stacks of matrices do not broadcast together, shapes "
                                f"{', '.join(str(m.shape) for m in checked)}") from exc


def _homogeneous(name: str, w: float, x: ArrayLike, y: ArrayLike | None, z: ArrayLike | None) -> np.ndarray:
    if y is None and z is None:          # one (..., 3) array of rows
        xyz = checks.finite(name, x, last=3)
        x, y, z = xyz[..., 0], xyz[..., 1], xyz[..., 2]
    elif y is None or z is None:
        raise InputError(f"{name} takes x, y and z, or one (..., 3) array")
    x, y, z = _stack(x, y, z)
    return checks.finite(name, np.stack([x, y, z, np.full_like(x, w, dtype=np.float64)], axis=-1))


def point(x: ArrayLike, y: ArrayLike | None = None, z: ArrayLike | None = None) -> np.ndarray:
    """The homogeneous point (x, y, z, 1): translations move it. ``point(xyz)`` takes (..., 3) rows."""
    return _homogeneous("point", 1.0, x, y, z)


def vector(x: ArrayLike, y: ArrayLike | None = None, z: ArrayLike | None = None) -> np.ndarray:
    """The homogeneous vector (x, y, z, 0): translations leave it alone. ``vector(xyz)`` takes (..., 3) rows."""
    return _homogeneous("vector", 0.0, x, y, z)


def apply(m: ArrayLike, xyz_or_xyzw: ArrayLike) -> np.ndarray:
    """``m`` applied to points or vectors given as rows: (3,), (4,), (N, 3) or (N, 4).

    Rows with three components are taken as points (w = 1) and three
    components come back, divided by w when the matrix is projective.
    Rows with four components are multiplied as they are and come back
    with four, so w = 0 vectors stay vectors.
    """
    m = checks.matrix("m", m)
    v = checks.finite("xyz_or_xyzw", xyz_or_xyzw)
    if v.ndim not in (1, 2) or v.shape[-1] not in (3, 4):
        raise InputError(f"xyz_or_xyzw must have shape (3,), (4,), (N, 3) or (N, 4), got shape {v.shape}")
    if v.shape[-1] == 4:
        return v @ np.swapaxes(m, -1, -2)
    homogeneous = np.concatenate([v, np.ones(v.shape[:-1] + (1,))], axis=-1)
    out = homogeneous @ np.swapaxes(m, -1, -2)
    return out[..., :3] / out[..., 3:]


def inverse_affine(m: ArrayLike) -> np.ndarray:
    """Inverse of an affine matrix [A t; 0 1] as [A^-1, -A^-1 t; 0 1].

    Only the 3x3 part is inverted, which is cheaper and better conditioned than
    a general 4x4 inverse. A projective matrix (bottom row not 0 0 0 1) or a
    singular A is an error.
    """
    m = checks.matrix("m", m)
    if not np.allclose(m[..., 3, :], [0.0, 0.0, 0.0, 1.0]):
        raise InputError(f"m must be affine (bottom row 0 0 0 1), got bottom row {shown(m[..., 3, :])}")
    a_inv = checks.inverse3("m", m[..., :3, :3])
    out = _identity(m.shape[:-2])
    out[..., :3, :3] = a_inv
    out[..., :3, 3] = -(a_inv @ m[..., :3, 3:])[..., 0]
    return out


def is_orthonormal(m: ArrayLike, tol: float = 1e-9) -> bool | np.ndarray:
    """Whether the upper 3x3 of ``m`` satisfies M^T M = I (a rotation or reflection)."""
    a = checks.matrix("m", m, sizes=(3, 4))[..., :3, :3]
    err = np.abs(np.swapaxes(a, -1, -2) @ a - np.eye(3)).max(axis=(-1, -2))
    return bool(err <= tol) if err.ndim == 0 else err <= tol


def normal_matrix(m: ArrayLike) -> np.ndarray:
    """The 3x3 inverse transpose of the upper 3x3 of ``m``: what transforms normals.

    Normals must stay perpendicular to surfaces; under a non-uniform scale
    the model matrix itself would tilt them.
    """
    a = checks.matrix("m", m, sizes=(3, 4))[..., :3, :3]
    return np.swapaxes(checks.inverse3("m", a), -1, -2)
