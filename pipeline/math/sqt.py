"""SQT transforms: scale, rotation (a quaternion) and translation.

The compact form animation systems store per bone: 3 + 4 + 3 numbers instead
of 16, and interpolable part by part. As a matrix it is T @ R @ S: scale
first, then rotate, then translate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from pipeline.errors import InputError, shown
from pipeline.math import checks
from pipeline.math.quaternion import Quat, slerp
from pipeline.math.transforms import scale, translate


@dataclass(frozen=True, init=False)
class SQT:
    """``SQT(scale, rotation, translation)``: scale (3,) or a scalar, a Quat, a translation (3,)."""

    scale: np.ndarray
    rotation: Quat
    translation: np.ndarray

    def __init__(self, scale: ArrayLike = 1.0, rotation: Quat | None = None,
                 translation: ArrayLike = (0.0, 0.0, 0.0)) -> None:
        s = np.broadcast_to(checks.finite("scale", scale), (3,)).copy()
        if np.any(s == 0):
            raise InputError(f"scale must be non-zero on every axis, got {shown(s)}")
        r = Quat.identity() if rotation is None else rotation
        if not isinstance(r, Quat) or r.shape != ():
            raise InputError(f"rotation must be a single Quat, got {r!r}")
        object.__setattr__(self, "scale", s)
        object.__setattr__(self, "rotation", r.normalized())
        object.__setattr__(self, "translation", checks.finite("translation", translation, last=3))

    @property
    def is_uniform(self) -> bool:
        """Whether the scale is the same along x, y and z."""
        return bool(np.all(self.scale == self.scale[0]))

    def to_matrix(self) -> np.ndarray:
        """The 4x4 matrix T @ R @ S."""
        return translate(*self.translation) @ self.rotation.to_matrix4() @ scale(*self.scale)

    def apply(self, points: ArrayLike) -> np.ndarray:
        """Points (..., 3) transformed: scaled, rotated, then translated."""
        p = checks.finite("points", points, last=3)
        return self.rotation.rotate(p * self.scale) + self.translation

    def __mul__(self, other: SQT) -> SQT:
        """``a * b``: ``b`` applied first, then ``a``; the matrix is a.to_matrix() @ b.to_matrix().

        Exact only when ``a`` scales uniformly: a non-uniform scale after a
        rotation is a shear, which no SQT can hold.
        """
        if not isinstance(other, SQT):
            return NotImplemented
        if not self.is_uniform:
            raise InputError(
                f"left operand's scale must be uniform to compose SQTs, got {shown(self.scale)}; "
                "compose their matrices instead")
        return SQT(self.scale * other.scale, self.rotation * other.rotation,
                   self.apply(other.translation))

    def inverse(self) -> SQT:
        """The SQT undoing this one; needs a uniform scale, for the reason given in ``__mul__``."""
        if not self.is_uniform:
            raise InputError(f"scale must be uniform to invert an SQT, got {shown(self.scale)}")
        r_inv = self.rotation.conjugate()
        s_inv = 1.0 / self.scale
        return SQT(s_inv, r_inv, -r_inv.rotate(self.translation) * s_inv)


def interpolate(a: SQT, b: SQT, t: float) -> SQT:
    """The SQT a fraction ``t`` of the way from ``a`` to ``b``: lerp S and T, slerp R."""
    t = float(checks.finite("t", t))
    return SQT((1 - t) * a.scale + t * b.scale,
               slerp(a.rotation, b.rotation, t),
               (1 - t) * a.translation + t * b.translation)
