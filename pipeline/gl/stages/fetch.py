"""Stage 1, vertex fetch: the vertices a draw uses, from attribute arrays and optional indices.

Given the vertex shader's inputs, fetch binds them as GL does: an input with
no array reads the current vertex attribute value (glVertexAttrib4f; (0, 0,
0, 1) unless the draw sets another), an array with fewer components than
its input is completed from (0, 0, 0, 1), one with more gives its first
components, integer data feeds float inputs as numbers (glVertexAttribPointer)
and integer inputs take integer data only (glVertexAttribIPointer).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike

from pipeline.errors import InputError, shown
from pipeline.gl.stages.records import Vertices
from pipeline.glsl.frontend.interface import DEFAULT_CURRENT, Slot


def fetch(attributes: Mapping[str, ArrayLike], indices: ArrayLike | None = None,
          first: int = 0, count: int | None = None, inputs: Mapping[str, Slot] | None = None,
          current: Mapping[str, ArrayLike] | None = None) -> Vertices:
    """glDrawArrays(first, count) or glDrawElements(indices[first:first + count]) as a Vertices record.

    ``indices`` may have any shape ((F, 3) for triangles): they are read in
    C order. With ``inputs`` (the vertex shader's) the record holds exactly
    those inputs, bound by GL's rules (module docstring); ``current`` sets
    the current value of inputs given no array.
    """
    arrays = {name: np.asarray(a) for name, a in attributes.items()}
    lengths = {name: a.shape[0] if a.ndim else 0 for name, a in arrays.items()}
    if len(set(lengths.values())) > 1:
        raise InputError(f"attribute arrays must have the same number of vertices, got {lengths}")
    for name, a in arrays.items():
        if a.ndim not in (1, 2):
            raise InputError(f"attribute {name!r} must have shape (N,) or (N, components), got {a.shape}")
        if a.dtype.kind not in "biuf":
            raise InputError(f"attribute {name!r} must be numeric, got dtype {a.dtype}")
    if arrays:
        n = next(iter(lengths.values()))
    elif indices is None and count is not None:
        n = first + count                 # no arrays: every input reads its current value
    else:
        raise InputError("draw needs at least one vertex attribute array, or count= to draw without any")
    sequence = _sequence(n, indices, first, count)
    if inputs is not None:
        arrays = _bind(arrays, n, inputs, current or {})
    if len(sequence) and np.bincount(sequence, minlength=n).all():
        # Every vertex is used (the usual indexed mesh): keep the arrays, no sort.
        return Vertices(arrays, np.arange(n, dtype=np.int32), sequence)
    used, elements = np.unique(sequence, return_inverse=True)
    return Vertices({name: a[used] for name, a in arrays.items()}, used.astype(np.int32), elements.astype(np.int64))


def _sequence(n: int, indices: ArrayLike | None, first: int, count: int | None) -> np.ndarray:
    """The draw's vertex numbers, in order."""
    for name, value in (("first", first), ("count", count)):
        if value is not None and (not isinstance(value, (int, np.integer)) or isinstance(value, bool)):
            raise InputError(f"{name} must be an integer, got {shown(value)}")
    if indices is None:
        total = n - first if count is None else count
        if first < 0 or total < 0 or first + total > n:
            raise InputError(f"first={first}, count={count} is outside the {n} vertices given")
        return np.arange(first, first + total, dtype=np.int64)
    idx = np.asarray(indices)
    if idx.dtype.kind not in "iu":
        raise InputError(f"indices must be integers, of any shape ((F*3,) or (F, 3)), got dtype {idx.dtype}")
    idx = idx.reshape(-1)
    total = len(idx) - first if count is None else count
    if first < 0 or total < 0 or first + total > len(idx):
        raise InputError(f"first={first}, count={count} is outside the {len(idx)} indices given")
    sequence = idx[first:first + total].astype(np.int64)
    bad = (sequence < 0) | (sequence >= n)
    if bad.any():
        i = int(np.argmax(bad))
        raise InputError(f"index {int(sequence[i])} at position {first + i} is out of range for {n} vertices")
    return sequence


def _bind(arrays: dict[str, np.ndarray], n: int, inputs: Mapping[str, Slot],
          current: Mapping[str, ArrayLike]) -> dict[str, np.ndarray]:
    user = {name: slot for name, slot in inputs.items() if not slot.builtin}
    unknown = set(current) - set(user)
    if unknown:
        raise InputError(f"current attribute {sorted(unknown)[0]!r} is not a vertex shader input; "
                         f"the inputs are {sorted(user)}")
    bound = {}
    for name, slot in user.items():
        if len(slot.shape) > 1:           # matrix inputs: given whole, as (N, rows, cols)
            if name not in arrays or arrays[name].shape[1:] != slot.shape:
                raise InputError(f"input {name!r} ({slot.glsl_type}) needs an array of shape (N, {slot.shape[0]}, "
                                 f"{slot.shape[1]})")
            bound[name] = arrays[name].astype(slot.dtype)
            continue
        comps = slot.shape[0] if slot.shape else 1
        if name in arrays:
            a = arrays[name].reshape(n, int(np.prod(arrays[name].shape[1:])))
            if slot.dtype.kind in "iu" and a.dtype.kind in "fb":
                raise InputError(f"input {name!r} is {slot.glsl_type}, which takes integer data "
                                 f"(glVertexAttribIPointer); got dtype {a.dtype}")
        else:
            value = np.asarray(current.get(name, DEFAULT_CURRENT[:comps]), np.float64).reshape(-1)
            if not 1 <= len(value) <= 4 or not np.all(np.isfinite(value)):
                raise InputError(f"current value of {name!r} must be 1 to 4 finite numbers, got {shown(current[name])}")
            a = value[None, :]
        filled = np.empty((len(a), comps), slot.dtype)
        filled[:] = np.asarray(DEFAULT_CURRENT[:comps]).astype(slot.dtype)
        k = min(comps, a.shape[1])
        filled[:, :k] = a[:, :k]
        if len(filled) != n:
            filled = np.ascontiguousarray(np.broadcast_to(filled, (n, comps)))
        bound[name] = filled if slot.shape else filled[:, 0]
    return bound
