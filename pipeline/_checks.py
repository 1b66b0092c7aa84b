"""Input checks shared by the math modules.

Each check turns its input into a float64 array and raises
:class:`~pipeline.errors.InputError` (a ``ValueError``) that names the
argument and shows the offending value, so a user sees at once which
argument of which call was wrong.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from pipeline.errors import InputError

# Below this length an axis or a quaternion is treated as zero.
ZERO_LENGTH = 1e-12


def show(value: object) -> str:
    """A short printable form of ``value`` for error messages."""
    text = np.array2string(np.asarray(value), threshold=12) if not isinstance(value, str) else repr(value)
    return text if len(text) <= 120 else text[:117] + "..."


def finite(name: str, value: ArrayLike, last: int | None = None) -> np.ndarray:
    """``value`` as a finite float64 array, whose last axis has ``last`` entries if given."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be numeric, got {show(value)}") from exc
    if last is not None and (arr.ndim == 0 or arr.shape[-1] != last):
        raise InputError(f"{name} must have shape (..., {last}), got shape {arr.shape}: {show(value)}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} must be finite, got {show(value)}")
    return arr


def matrix(name: str, value: ArrayLike, sizes: tuple[int, ...] = (4,)) -> np.ndarray:
    """``value`` as a finite stack of square matrices, each n x n with n in ``sizes``."""
    arr = finite(name, value)
    if arr.ndim < 2 or arr.shape[-1] != arr.shape[-2] or arr.shape[-1] not in sizes:
        want = " or ".join(f"(..., {n}, {n})" for n in sizes)
        raise InputError(f"{name} must have shape {want}, got shape {arr.shape}")
    return arr


# How far from orthonormal (max |R^T R - I|) a matrix may be and still count as a rotation.
ROTATION_TOLERANCE = 1e-6


def rotation(name: str, value: ArrayLike) -> np.ndarray:
    """The upper 3x3 of a 3x3 or 4x4 matrix (stack), which must be a rotation: R^T R = I, det R = +1."""
    r = matrix(name, value, sizes=(3, 4))[..., :3, :3]
    err = np.abs(np.swapaxes(r, -1, -2) @ r - np.eye(3)).max(axis=(-1, -2))
    if np.any(err > ROTATION_TOLERANCE) or np.any(np.linalg.det(r) <= 0):
        raise InputError(f"{name} must be a rotation (orthonormal, det +1), got {show(r)}")
    return r


def unit(name: str, value: ArrayLike) -> np.ndarray:
    """``value`` (..., 3) normalised; a zero-length vector is an error."""
    arr = finite(name, value, last=3)
    length = np.linalg.norm(arr, axis=-1, keepdims=True)
    if np.any(length < ZERO_LENGTH):
        raise InputError(f"{name} must have non-zero length, got {show(value)}")
    return arr / length


EULER_ORDERS = ("xyz", "xzy", "yxz", "yzx", "zxy", "zyx",   # Tait-Bryan: three distinct axes
                "xyx", "xzx", "yxy", "yzy", "zxz", "zyz")   # proper Euler: first axis repeated


def euler_order(order: str) -> tuple[int, int, int]:
    """The axis indices (0 = x, 1 = y, 2 = z) of one of the 12 Euler orders."""
    if not isinstance(order, str) or order not in EULER_ORDERS:
        hint = ""
        if isinstance(order, str) and order.lower() in EULER_ORDERS:
            hint = (f"; scipy's {order!r} is order={order.lower()!r} with intrinsic="
                    f"{order.isupper()} here (upper case is intrinsic there, lower case extrinsic)")
        raise InputError(f"order must be one of {', '.join(EULER_ORDERS)} (lower case), got {order!r}{hint}")
    return tuple("xyz".index(c) for c in order)  # type: ignore[return-value]
