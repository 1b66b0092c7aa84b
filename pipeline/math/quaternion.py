"""Quaternions for rotations, stored as (x, y, z, w) as in the lecture.

``q = w + x i + y j + z k``: ``(x, y, z)`` is the rotation axis scaled by
sin(angle / 2) and ``w`` is cos(angle / 2). A :class:`Quat` holds one
quaternion, shape (4,), or a stack, shape (..., 4); every operation works
element-wise on stacks. Angles are in degrees.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from pipeline.errors import InputError, InputTypeError, shown
from pipeline.math import checks

# Above this |dot| two unit quaternions are "nearly equal" and slerp's
# sin(theta) denominator is too small to trust: slerp falls back to lerp.
SLERP_LERP_THRESHOLD = 1.0 - 1e-9


def _axis_quat(axis: int, angle: np.ndarray) -> np.ndarray:
    """(..., 4) quaternions of rotations by ``angle`` degrees about coordinate axis 0, 1 or 2."""
    half = np.radians(angle) / 2
    xyzw = np.zeros(np.shape(angle) + (4,))
    xyzw[..., axis] = np.sin(half)
    xyzw[..., 3] = np.cos(half)
    return xyzw


def _product(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Grassmann product pq = (p_s q_s - p_v . q_v, p_s q_v + q_s p_v + p_v x q_v)."""
    pv, ps = p[..., :3], p[..., 3:]
    qv, qs = q[..., :3], q[..., 3:]
    vector = ps * qv + qs * pv + np.cross(pv, qv)
    scalar = ps * qs - np.sum(pv * qv, axis=-1, keepdims=True)
    return np.concatenate([vector, scalar], axis=-1)


class Quat:
    """One quaternion or a stack of them, ``Quat(x, y, z, w)`` or ``Quat(xyzw)``.

    ``p * q`` is the Grassmann product: the rotation q followed by p, so
    ``(p * q).rotate(v) == p.rotate(q.rotate(v))``.
    """

    __slots__ = ("xyzw",)

    def __init__(self, x: ArrayLike, y: ArrayLike | None = None,
                 z: ArrayLike | None = None, w: ArrayLike | None = None) -> None:
        if y is None and z is None and w is None:
            self.xyzw = checks.finite("xyzw", x, last=4)
        elif y is None or z is None or w is None:
            raise InputError("Quat takes one (..., 4) array or four components x, y, z, w")
        else:
            self.xyzw = checks.finite("xyzw", np.stack(np.broadcast_arrays(x, y, z, w), axis=-1))

    # --- construction -----------------------------------------------------
    @classmethod
    def identity(cls) -> Quat:
        """The quaternion (0, 0, 0, 1): no rotation."""
        return cls(np.array([0.0, 0.0, 0.0, 1.0]))

    @classmethod
    def from_axis_angle(cls, axis: ArrayLike, angle: ArrayLike) -> Quat:
        """The rotation by ``angle`` degrees counter-clockwise about ``axis``."""
        r = checks.unit("axis", axis)
        half = np.radians(checks.finite("angle", angle)) / 2
        r, half = np.broadcast_arrays(r, np.asarray(half)[..., None])
        return cls(np.concatenate([r * np.sin(half), np.cos(half[..., :1])], axis=-1))

    @classmethod
    def from_euler(cls, angles: ArrayLike, order: str = "xyz", intrinsic: bool = True) -> Quat:
        """The rotation of Euler (intrinsic) or fixed (extrinsic) angles, as in :mod:`pipeline.math.orientation`.

        Intrinsic ``order`` "xyz" with angles (a, b, c) is q_x(a) q_y(b) q_z(c):
        each rotation is about an axis already turned by those before it.
        Extrinsic is the reverse product, about the fixed world axes.
        """
        axes = checks.euler_order(order)
        a = checks.finite("angles", angles, last=3)
        parts = [_axis_quat(axis, a[..., i]) for i, axis in enumerate(axes)]
        if not intrinsic:
            parts.reverse()
        return cls(_product(_product(parts[0], parts[1]), parts[2]))

    @classmethod
    def from_matrix(cls, m: ArrayLike) -> Quat:
        """The unit quaternion (w >= 0) of a rotation matrix, 3x3 or 4x4, by Shepperd's method.

        Of the four formulas, each one divides by one of 4w, 4x, 4y, 4z;
        Shepperd's method picks the one whose divisor is largest, which is
        never smaller than 1/2, so no branch loses precision.
        """
        q = _shepperd(checks.rotation("m", m))
        q = np.where(q[..., 3:] < 0, -q, q)
        return cls(q / np.linalg.norm(q, axis=-1, keepdims=True))

    # --- components -------------------------------------------------------
    @property
    def x(self) -> np.ndarray:
        return self.xyzw[..., 0]

    @property
    def y(self) -> np.ndarray:
        return self.xyzw[..., 1]

    @property
    def z(self) -> np.ndarray:
        return self.xyzw[..., 2]

    @property
    def w(self) -> np.ndarray:
        return self.xyzw[..., 3]

    @property
    def vector(self) -> np.ndarray:
        """The vector part (x, y, z), shape (..., 3)."""
        return self.xyzw[..., :3]

    @property
    def shape(self) -> tuple[int, ...]:
        """The stack shape: () for one quaternion."""
        return self.xyzw.shape[:-1]

    def __len__(self) -> int:
        if not self.shape:
            raise InputTypeError("a single Quat has no len()")
        return self.shape[0]

    def __getitem__(self, index: object) -> Quat:
        if not self.shape:
            raise InputTypeError("a single Quat cannot be indexed; use .xyzw")
        return Quat(self.xyzw[index])

    def __repr__(self) -> str:
        return f"Quat(xyzw={np.array2string(self.xyzw, precision=6)})"

    # --- algebra ----------------------------------------------------------
    def __mul__(self, other: Quat) -> Quat:
        if not isinstance(other, Quat):
            return NotImplemented
        return Quat(_product(self.xyzw, other.xyzw))

    def __neg__(self) -> Quat:
        return Quat(-self.xyzw)

    def dot(self, other: Quat) -> np.ndarray:
        """The 4D dot product; ``abs(dot) == 1`` for the same rotation (q or -q)."""
        return np.sum(self.xyzw * other.xyzw, axis=-1)

    def conjugate(self) -> Quat:
        """q* = (-x, -y, -z, w): the inverse rotation when ``norm(q) == 1``."""
        return Quat(self.xyzw * np.array([-1.0, -1.0, -1.0, 1.0]))

    def norm(self) -> np.ndarray:
        """The length sqrt(x^2 + y^2 + z^2 + w^2), scaled so that no square overflows."""
        return checks.length(self.xyzw)

    def _nonzero_norm(self) -> np.ndarray:
        n = self.norm()
        if np.any(n == 0):
            raise InputError(f"q must be a non-zero quaternion, got {shown(self.xyzw)}")
        return n

    def normalized(self) -> Quat:
        """q / norm(q), scaled first (Quat(1e200, 0, 0, 1e200) is a rotation too); the zero quaternion is an error."""
        self._nonzero_norm()
        return Quat(checks.normalize(self.xyzw))

    def inverse(self) -> Quat:
        """q^-1 = q* / norm(q)^2, so that q q^-1 = 1."""
        n = self._nonzero_norm()
        return Quat(self.conjugate().xyzw / (n * n)[..., None])

    def rotate(self, v: ArrayLike) -> np.ndarray:
        """v' = q v q* for vectors v (..., 3), with q normalised first."""
        q = self.normalized()
        v = checks.finite("v", v, last=3)
        pure = np.concatenate([v, np.zeros(v.shape[:-1] + (1,))], axis=-1)
        return _product(_product(q.xyzw, pure), q.conjugate().xyzw)[..., :3]

    def to_matrix(self) -> np.ndarray:
        """The 3x3 rotation matrix of the normalised q (the lecture's eq. 1), shape (..., 3, 3)."""
        x, y, z, w = np.moveaxis(self.normalized().xyzw, -1, 0)
        return np.stack([
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ], -2)

    def to_matrix4(self) -> np.ndarray:
        """The rotation as a 4x4 homogeneous matrix, shape (..., 4, 4)."""
        m = np.broadcast_to(np.eye(4), self.shape + (4, 4)).copy()
        m[..., :3, :3] = self.to_matrix()
        return m

    def to_axis_angle(self) -> tuple[np.ndarray, np.ndarray]:
        """(axis (..., 3), angle in [0, 180] degrees); the axis is +z for no rotation."""
        q = self.normalized().xyzw
        q = np.where(q[..., 3:] < 0, -q, q)
        s = np.linalg.norm(q[..., :3], axis=-1)
        angle = np.degrees(2 * np.arctan2(s, q[..., 3]))
        tiny = s < 1e-15
        axis = np.where(tiny[..., None], [0.0, 0.0, 1.0], q[..., :3] / np.where(tiny, 1.0, s)[..., None])
        return axis, angle

    def angle_to(self, other: Quat) -> np.ndarray:
        """The angle in degrees of the rotation that takes this orientation to ``other``, in [0, 180]."""
        return (self.inverse() * other).to_axis_angle()[1]


def _shepperd(r: np.ndarray) -> np.ndarray:
    """All four Shepperd formulas, then for each matrix the one with the largest divisor."""
    r00, r11, r22 = r[..., 0, 0], r[..., 1, 1], r[..., 2, 2]
    d21, d02, d10 = r[..., 2, 1] - r[..., 1, 2], r[..., 0, 2] - r[..., 2, 0], r[..., 1, 0] - r[..., 0, 1]
    s01, s02, s12 = r[..., 0, 1] + r[..., 1, 0], r[..., 0, 2] + r[..., 2, 0], r[..., 1, 2] + r[..., 2, 1]
    trace = r00 + r11 + r22
    keys = np.stack([trace, r00, r11, r22], axis=-1)
    branch = np.argmax(keys, axis=-1)
    big = np.sqrt(np.maximum(1.0 + 2.0 * np.take_along_axis(keys, branch[..., None], -1)[..., 0] - trace, 0.0))
    # big = 4 * (the largest of |w|, |x|, |y|, |z|) / 2 = 2 * that component
    f = 0.5 / np.where(big == 0, 1.0, big)
    candidates = np.stack([
        np.stack([d21 * f, d02 * f, d10 * f, 0.5 * big], -1),     # from w
        np.stack([0.5 * big, s01 * f, s02 * f, d21 * f], -1),     # from x
        np.stack([s01 * f, 0.5 * big, s12 * f, d02 * f], -1),     # from y
        np.stack([s02 * f, s12 * f, 0.5 * big, d10 * f], -1),     # from z
    ], axis=-2)
    return np.take_along_axis(candidates, branch[..., None, None], -2)[..., 0, :]


def _interpolation_inputs(a: Quat, b: Quat, t: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit a, b on the same hemisphere (shortest arc) and t broadcast to them."""
    qa, qb = a.normalized().xyzw, b.normalized().xyzw
    qb = np.where(np.sum(qa * qb, axis=-1, keepdims=True) < 0, -qb, qb)
    t = checks.finite("t", t)[..., None]
    qa, qb, t = np.broadcast_arrays(qa, qb, t)
    return qa, qb, t[..., :1]


def lerp(a: Quat, b: Quat, t: ArrayLike) -> Quat:
    """normalize((1 - t) a + t b), along the shorter arc; ``t`` may be an array.

    Cheap, but the chord it follows makes the angular speed uneven: slower
    at the ends, faster in the middle.
    """
    qa, qb, t = _interpolation_inputs(a, b, t)
    q = (1 - t) * qa + t * qb
    return Quat(q / np.linalg.norm(q, axis=-1, keepdims=True))


def slerp(a: Quat, b: Quat, t: ArrayLike) -> Quat:
    """Spherical interpolation along the shorter great arc, at constant angular speed.

    w_a = sin((1 - t) theta) / sin(theta), w_b = sin(t theta) / sin(theta).
    Nearly equal quaternions, whose sin(theta) would be a tiny divisor, fall
    back to :func:`lerp`, which agrees with slerp to second order there.

    >>> half = slerp(Quat.identity(), Quat.from_axis_angle([0, 0, 1], 90), 0.5)
    >>> half.to_axis_angle()[1].round(6)
    np.float64(45.0)
    """
    qa, qb, t = _interpolation_inputs(a, b, t)
    d = np.clip(np.sum(qa * qb, axis=-1, keepdims=True), -1.0, 1.0)
    near = d > SLERP_LERP_THRESHOLD
    theta = np.arccos(d)
    sin_theta = np.where(near, 1.0, np.sin(theta))
    wa = np.where(near, 1 - t, np.sin((1 - t) * theta) / sin_theta)
    wb = np.where(near, t, np.sin(t * theta) / sin_theta)
    q = wa * qa + wb * qb
    return Quat(q / np.linalg.norm(q, axis=-1, keepdims=True))
