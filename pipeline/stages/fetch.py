"""Stage 1, vertex fetch: the vertices a draw uses, from attribute arrays and optional indices."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike

from pipeline.errors import InputError
from pipeline.stages.records import Vertices


def fetch(attributes: Mapping[str, ArrayLike], indices: ArrayLike | None = None,
          first: int = 0, count: int | None = None) -> Vertices:
    """glDrawArrays(first, count) or glDrawElements(indices[first:first + count]) as a Vertices record."""
    arrays = {name: np.asarray(a) for name, a in attributes.items()}
    if not arrays:
        raise InputError("draw needs at least one vertex attribute array")
    lengths = {name: a.shape[0] if a.ndim else 0 for name, a in arrays.items()}
    if len(set(lengths.values())) != 1:
        raise InputError(f"attribute arrays must have the same number of vertices, got {lengths}")
    n = next(iter(lengths.values()))
    for name, a in arrays.items():
        if a.ndim not in (1, 2):
            raise InputError(f"attribute {name!r} must have shape (N,) or (N, components), got {a.shape}")
        if a.dtype.kind not in "biuf":
            raise InputError(f"attribute {name!r} must be numeric, got dtype {a.dtype}")
    if indices is None:
        total = n - first if count is None else count
        if first < 0 or total < 0 or first + total > n:
            raise InputError(f"first={first}, count={count} is outside the {n} vertices given")
        sequence = np.arange(first, first + total, dtype=np.int64)
    else:
        idx = np.asarray(indices)
        if idx.ndim != 1 or idx.dtype.kind not in "iu":
            raise InputError(f"indices must be a 1-D integer array, got shape {idx.shape} dtype {idx.dtype}")
        total = len(idx) - first if count is None else count
        if first < 0 or total < 0 or first + total > len(idx):
            raise InputError(f"first={first}, count={count} is outside the {len(idx)} indices given")
        sequence = idx[first:first + total].astype(np.int64)
        bad = (sequence < 0) | (sequence >= n)
        if bad.any():
            i = int(np.argmax(bad))
            raise InputError(f"index {int(sequence[i])} at position {first + i} is out of range for {n} vertices")
    if len(sequence) and np.bincount(sequence, minlength=n).all():
        # Every vertex is used (the usual indexed mesh): keep the arrays, no sort.
        return Vertices(arrays, np.arange(n, dtype=np.int32), sequence)
    used, elements = np.unique(sequence, return_inverse=True)
    return Vertices({name: a[used] for name, a in arrays.items()}, used.astype(np.int32), elements.astype(np.int64))
