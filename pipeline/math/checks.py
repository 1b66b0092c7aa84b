"""Input checks shared by the math modules.

Each check turns its input into a float64 array and raises
:class:`~pipeline.errors.InputError` (a ``ValueError``) that names the
argument and shows the offending value, so a user sees at once which
argument of which call was wrong.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from pipeline.errors import InputError, InputTypeError, shown

# Below this length an axis or a quaternion is treated as zero.
ZERO_LENGTH = 1e-12


def finite(name: str, value: ArrayLike, last: int | None = None) -> np.ndarray:
    """``value`` as a finite float64 array, whose last axis has ``last`` entries if given."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be numeric, got {shown(value)}") from exc
    if last is not None and (arr.ndim == 0 or arr.shape[-1] != last):
        raise InputError(f"{name} must have shape (..., {last}), got shape {arr.shape}: {shown(value)}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} must be finite, got {shown(value)}")
    return arr


def is_integer(value: object) -> bool:
    """Whether ``value`` is what :func:`integer` takes: an int or NumPy integer, not a bool."""
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def integer(name: str, value: object, lo: int | None = None, hi: int | None = None) -> int:
    """``value`` as a Python int, for an index or a count: an int or NumPy integer (not a bool, not 1.5, not
    "3"; InputTypeError), within [lo, hi] where given (InputError)."""
    if not is_integer(value):
        raise InputTypeError(f"{name} must be an integer, got {shown(value)}")
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        bounds = f"in [{lo}, {hi}]" if lo is not None and hi is not None else \
            f"at least {lo}" if lo is not None else f"at most {hi}"
        raise InputError(f"{name} must be {bounds}, got {int(value)}")
    return int(value)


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
        raise InputError(f"{name} must be a rotation (orthonormal, det +1), got {shown(r)}")
    return r


def unit(name: str, value: ArrayLike, last: int = 3) -> np.ndarray:
    """``value`` (..., last) normalised; the zero vector is an error.

    Scaled by its largest component first, so that no square overflows or
    underflows: (1e200, 1e200, 0) and (1e-200, 0, 0) are directions too.
    """
    arr = finite(name, value, last=last)
    if np.any(np.max(np.abs(arr), axis=-1) == 0):
        raise InputError(f"{name} must have non-zero length, got {shown(value)}")
    return normalize(arr)


def normalize(arr: np.ndarray) -> np.ndarray:
    """Non-zero vectors (..., n) divided by their length, scaled first so that no square overflows."""
    scaled = arr / np.max(np.abs(arr), axis=-1, keepdims=True)
    return scaled / np.linalg.norm(scaled, axis=-1, keepdims=True)


def length(arr: np.ndarray) -> np.ndarray:
    """The lengths of vectors (..., n), exact where squaring the components would overflow or underflow."""
    scale = np.max(np.abs(arr), axis=-1)
    safe = np.where(scale > 0, scale, 1.0)
    return scale * np.linalg.norm(arr / safe[..., None], axis=-1)


def close_points(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Whether points are the same to within rounding of their magnitude (1e-12 relative)."""
    size = np.maximum(np.max(np.abs(p), axis=-1), np.max(np.abs(q), axis=-1))
    return length(q - p) <= ZERO_LENGTH * np.maximum(size, 1.0)


def inverse3(name: str, a: np.ndarray) -> np.ndarray:
    """The inverse of 3x3 matrices (..., 3, 3); singular ones are an error.

    Singular is judged on the matrix with its columns scaled to unit length
    (``|det|`` below 1e-12 there), so that scale(1e-150) is invertible and a
    matrix of tiny, parallel columns is not.
    """
    norms = length(np.swapaxes(a, -1, -2))                        # (..., 3) column lengths
    if np.any(norms == 0):
        raise InputError(f"{name} must be invertible, its upper 3x3 is singular (a zero column): {shown(a)}")
    columns = a / norms[..., None, :]
    if np.any(np.abs(np.linalg.det(columns)) < ZERO_LENGTH):
        raise InputError(f"{name} must be invertible, its upper 3x3 is singular: {shown(a)}")
    return np.linalg.inv(columns) / norms[..., :, None]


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
