"""How shader values live in NumPy: one array per leaf, invocations on axis 0.

A scalar of N invocations is an array (N,), a vector (N, n), a matrix
(N, columns, rows): column-major, as SPIR-V indexes it, so ``m[:, c]`` is
column c. Values that are the same for every invocation (constants,
uniforms) keep a lane axis of length 1 and broadcast. An array of a
non-struct type adds its length after the lane axis: ``float w[3]`` is
(N, 3). A struct is a list of its members' values; an array of structs is
stored as a struct of arrays, so ``lights[i].color`` is leaf ``color`` of
shape (N, count, 3) indexed on axis 1.

Masks say which invocations an operation applies to: ``None`` means all of
them, otherwise a bool array (N,).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Union

import numpy as np

from pipeline.glsl.frontend.module import Type

Value = Union[np.ndarray, list]   # a leaf array, or a list of member values (struct)
Mask = Union[np.ndarray, None]


def zeros(t: Type, lanes: int) -> Value:
    """The all-zero value of type ``t`` for ``lanes`` invocations."""
    if t.kind == "struct":
        return [zeros(m, lanes) for m in t.members]
    if t.kind == "array" and _has_struct(t):
        return [_prepend_axis(zeros(m, lanes), t.count) for m in _struct_of(t).members]
    return np.zeros((lanes,) + t.shape, dtype=t.dtype)


def _has_struct(t: Type) -> bool:
    while t.kind == "array":
        t = t.element  # type: ignore[assignment]
    return t.kind == "struct"


def _struct_of(t: Type) -> Type:
    return t.element if t.element.kind == "struct" else _struct_of(t.element)  # type: ignore[union-attr,return-value]


def _prepend_axis(v: Value, count: int) -> Value:
    """Give every leaf an array axis of ``count`` right after the lane axis."""
    return tree_map(lambda leaf: np.repeat(leaf[:, None], count, axis=1), v)


def tree_map(f: Callable[[np.ndarray], np.ndarray], v: Value) -> Value:
    """Apply ``f`` to every leaf of ``v``."""
    if isinstance(v, list):
        return [tree_map(f, m) for m in v]
    return f(v)


def tree_map2(f: Callable[[np.ndarray, np.ndarray], np.ndarray], a: Value, b: Value) -> Value:
    """Apply ``f`` to the corresponding leaves of ``a`` and ``b``."""
    if isinstance(a, list):
        return [tree_map2(f, x, y) for x, y in zip(a, b)]
    return f(a, b)


def leaves(v: Value) -> list[np.ndarray]:
    """The leaf arrays of ``v`` in member order."""
    if isinstance(v, list):
        return [leaf for m in v for leaf in leaves(m)]
    return [v]


def lane_mask(mask: np.ndarray, leaf: np.ndarray) -> np.ndarray:
    """``mask`` (N,) shaped to broadcast against ``leaf``."""
    return mask.reshape(mask.shape + (1,) * (leaf.ndim - 1))


def where(mask: Mask, new: Value, old: Value) -> Value:
    """``new`` for the invocations in ``mask``, ``old`` for the others."""
    if mask is None:
        return new
    return tree_map2(lambda n, o: np.where(lane_mask(mask, np.broadcast_to(n, np.broadcast_shapes(n.shape, o.shape))), n, o), new, old)


def stack(values: list[Value]) -> Value:
    """Array construction: elements stacked on axis 1 (struct elements member by member)."""
    if isinstance(values[0], list):
        return [stack([v[i] for v in values]) for i in range(len(values[0]))]
    counts = [v.shape[0] for v in values]
    lanes = 0 if 0 in counts else max(counts)
    return np.stack([np.broadcast_to(v, (lanes,) + v.shape[1:]) for v in values], axis=1)


def index_leaf(leaf: np.ndarray, index: int | np.ndarray) -> np.ndarray:
    """``leaf`` indexed on axis 1: by a constant, or per invocation by an array (L,)."""
    if isinstance(index, int):
        return leaf[:, index]
    index = np.clip(index, 0, leaf.shape[1] - 1)   # out of range is undefined in GLSL: stay in bounds
    lanes = max(leaf.shape[0], index.shape[0])
    rows = np.arange(lanes) if leaf.shape[0] > 1 else np.zeros(lanes, dtype=np.intp)
    return leaf[rows, np.broadcast_to(index, (lanes,))]


def gather(v: Value, indices: tuple[int | np.ndarray, ...]) -> Value:
    """``v`` indexed by ``indices`` on its axes 1, 2, ... in turn (every leaf alike)."""
    for index in indices:
        v = tree_map(lambda leaf, i=index: index_leaf(leaf, i), v)
    return v


def scatter(leaf: np.ndarray, indices: tuple[int | np.ndarray, ...], value: np.ndarray,
            mask: Mask, lanes: int) -> np.ndarray:
    """A new leaf: ``leaf`` with ``value`` written at ``indices`` for the invocations in ``mask``.

    Leaves are never changed in place, so values loaded earlier stay valid.
    """
    value = value.astype(leaf.dtype, copy=False)
    if not indices:
        return value if mask is None else where(mask, value, leaf)  # type: ignore[return-value]
    per_lane = any(not isinstance(i, int) for i in indices)
    wide = mask is not None or value.shape[0] > 1 or leaf.shape[0] > 1 or (
        per_lane and any(not isinstance(i, int) and i.shape[0] > 1 for i in indices))
    n = lanes if wide else 1
    out = np.broadcast_to(leaf, (n,) + leaf.shape[1:]).copy()
    if not per_lane:
        target = out[(slice(None),) + indices]
        if mask is None:
            target[...] = value
        else:
            target[mask] = np.broadcast_to(value, target.shape)[mask]
        return out
    rows = np.arange(n)
    idx = [np.broadcast_to(i if isinstance(i, int) else np.clip(i, 0, out.shape[1 + k] - 1), (n,))
           for k, i in enumerate(indices)]
    shape = (n,) + out.shape[1 + len(indices):]
    value = np.broadcast_to(value, shape)
    if mask is not None:
        rows, idx, value = rows[mask], [i[mask] for i in idx], value[mask]
    out[(rows, *idx)] = value
    return out


def broadcast_lanes(*arrays: np.ndarray) -> list[np.ndarray]:
    """Arrays brought to a common lane count (1 or N, N may be 0) on axis 0, other axes untouched."""
    counts = [a.shape[0] for a in arrays]
    lanes = 0 if 0 in counts else max(counts)
    return [a if a.shape[0] == lanes else np.broadcast_to(a, (lanes,) + a.shape[1:]) for a in arrays]


class Columns(list):
    """A matrix as GLSL indexes it: ``m[i]`` is column i. Traces label matrices so (a uniform given as
    m[row, col] is shown transposed), so that every matrix in a trace reads the same way."""


def to_python(v: Value, t: Type, member_names: Callable[[Type, int], str]) -> Any:
    """One invocation's value (lane 0) as plain Python: numbers, lists, dicts for structs, :class:`Columns`
    for matrices."""
    if t.kind == "matrix":
        return Columns(np.asarray(v)[0].tolist())
    if t.kind == "struct":
        return {member_names(t, i): to_python(m, mt, member_names) for i, (m, mt) in enumerate(zip(v, t.members))}
    if t.kind == "array" and isinstance(v, list):
        return [to_python(gather(v, (k,)), t.element, member_names) for k in range(t.count)]  # type: ignore[arg-type]
    return np.asarray(v)[0].tolist()
