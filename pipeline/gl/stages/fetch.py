"""Stage 1, vertex fetch: the vertices a draw uses, from attribute arrays and optional indices.

Given the vertex shader's inputs, fetch binds them as GL does: an input with
no array reads the current vertex attribute value (glVertexAttrib4f; (0, 0,
0, 1) unless the draw sets another), an array with fewer components than
its input is completed from (0, 0, 0, 1), one with more gives its first
components, integer data feeds float inputs as numbers (glVertexAttribPointer)
and integer inputs take integer data only (glVertexAttribIPointer).

The drawing commands of GL 3.3 are all one call here: glDrawArrays and
glDrawElements, their ``Instanced`` forms (each instance runs the vertex
shader again with its own gl_InstanceID; an attribute of divisor d,
glVertexAttribDivisor, reads row ``base_instance + gl_InstanceID / d``),
``BaseVertex`` (added to each index), ``BaseInstance`` (GL 4.2) and
glMultiDrawArrays / glMultiDrawElements[BaseVertex] (``first`` and ``count``
sequences). With a restart index (glPrimitiveRestartIndex or
GL_PRIMITIVE_RESTART_FIXED_INDEX) an index equal to it, compared before the
base vertex is added, ends the primitive there and starts another.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from pipeline.errors import InputError, shown
from pipeline.gl.stages.records import Vertices
from pipeline.glsl.frontend.interface import DEFAULT_CURRENT, Slot
from pipeline.math.checks import integer, is_integer

Counts = int | Sequence[int] | None


def index_type(indices: ArrayLike) -> np.dtype:
    """The GL index type an index array is sent as: GL_UNSIGNED_BYTE or _SHORT for uint8 and uint16
    arrays, GL_UNSIGNED_INT for every other integer type."""
    dtype = np.asarray(indices).dtype
    return dtype if dtype in (np.uint8, np.uint16) else np.dtype(np.uint32)


def fixed_restart_index(indices: ArrayLike) -> int:
    """GL_PRIMITIVE_RESTART_FIXED_INDEX's index: the largest value of the index type (255, 65535, 2^32 - 1)."""
    return int(np.iinfo(index_type(indices)).max)


def restart_index(indices: ArrayLike | None, primitive_restart: int | None, fixed_index: bool) -> int | None:
    """The index that restarts primitives in a draw of ``indices`` (None: none does): the fixed index
    when GL_PRIMITIVE_RESTART_FIXED_INDEX is on, else glPrimitiveRestartIndex's when GL_PRIMITIVE_RESTART is."""
    if indices is None:
        return None
    return fixed_restart_index(indices) if fixed_index else primitive_restart


def fetch(attributes: Mapping[str, ArrayLike], indices: ArrayLike | None = None,
          first: Counts = 0, count: Counts = None, inputs: Mapping[str, Slot] | None = None,
          current: Mapping[str, ArrayLike] | None = None, instances: int = 1, base_instance: int = 0,
          base_vertex: Counts = 0, divisors: Mapping[str, int] | None = None,
          restart_index: int | None = None, indexing: Indexing | None = None) -> Vertices:
    """glDrawArrays(first, count) or glDrawElements(indices[first:first + count]), and their instanced,
    base-vertex and multi-draw forms (module docstring), as a Vertices record.

    ``indices`` may have any shape ((F, 3) for triangles): they are read in
    C order. With ``inputs`` (the vertex shader's) the record holds exactly
    those inputs, bound by GL's rules (module docstring); ``current`` sets
    the current value of inputs given no array. ``divisors`` maps attribute
    names to glVertexAttribDivisor (0, per vertex, for those not named).
    ``indexing`` reads the indices (:class:`Indexing`; the NumPy one by default).
    """
    arrays = {name: np.asarray(a) for name, a in attributes.items()}
    divisors = dict(divisors or {})
    _check_instancing(instances, base_instance, divisors, arrays)
    for name, a in arrays.items():
        if a.ndim not in (1, 2, 3):
            raise InputError(f"attribute {name!r} must have shape (N,), (N, components) or, for a matrix input, "
                             f"(N, rows, columns), got {a.shape}")
        if a.dtype.kind not in "biuf":
            raise InputError(f"attribute {name!r} must be numeric, got dtype {a.dtype}")
    per_vertex = {name: a for name, a in arrays.items() if not divisors.get(name)}
    lengths = {name: a.shape[0] for name, a in per_vertex.items()}
    if len(set(lengths.values())) > 1:
        raise InputError(f"attribute arrays must have the same number of vertices, got {lengths}")
    for name, d in divisors.items():
        if d and name in arrays:
            needed = base_instance + (instances - 1) // d + 1
            if len(arrays[name]) < needed:
                raise InputError(f"attribute {name!r} (divisor {d}) has {len(arrays[name])} rows; {instances} "
                                 f"instances from base_instance {base_instance} read {needed}")
    if per_vertex:
        n = next(iter(lengths.values()))
    elif indices is None and count is not None:
        n = int(np.max(np.add(first, count), initial=0))   # no per-vertex arrays: inputs read current values
    else:
        raise InputError("draw needs at least one vertex attribute array, or count= to draw without any")
    indexing = indexing or NUMPY_INDEXING
    sequence, runs = _sequence(n, indices, first, count, base_vertex, restart_index, indexing)
    if inputs is not None:
        arrays = _bind(arrays, n, inputs, current or {}, divisors)
    if instances == 1 and base_instance == 0 and not any(divisors.values()) \
            and indexing.uses_every_vertex(sequence, n):
        # Every vertex is used (the usual indexed mesh): keep the arrays, no sort.
        return Vertices(arrays, np.arange(n, dtype=np.int32), sequence, runs)
    used, elements = np.unique(sequence, return_inverse=True)
    rows = len(used)
    instance = np.repeat(np.arange(instances, dtype=np.int32), rows)
    fetched = {}
    for name, a in arrays.items():
        d = divisors.get(name, 0)
        if d:
            fetched[name] = a[base_instance + instance // d]
        else:
            fetched[name] = np.tile(a[used], (instances,) + (1,) * (a.ndim - 1)) if instances > 1 else a[used]
    elements = elements.astype(np.int64).reshape(-1)
    if instances > 1:
        elements = (np.arange(instances, dtype=np.int64)[:, None] * rows + elements).reshape(-1)
        runs = (np.arange(instances, dtype=np.int64)[:, None] * len(sequence) + runs).reshape(-1)
    return Vertices(fetched, np.tile(used.astype(np.int32), instances), elements, runs,
                    instance if instances > 1 else None)


def _check_instancing(instances: object, base_instance: object, divisors: Mapping[str, object],
                      arrays: Mapping[str, np.ndarray]) -> None:
    integer("instances", instances, 1)
    integer("base_instance", base_instance, 0)
    for name, d in divisors.items():
        if name not in arrays:
            raise InputError(f"divisor of {name!r}: no attribute array of that name; the arrays are {sorted(arrays)}")
        integer(f"divisor of {name!r} (glVertexAttribDivisor)", d, 0)


def _draws(first: Counts, count: Counts, base_vertex: Counts) -> list[tuple[int, int | None, int]]:
    """(first, count, base vertex) of each draw: one, or a multi-draw's, given as sequences."""
    multi = [v for v in (first, count) if isinstance(v, (Sequence, np.ndarray)) and not isinstance(v, (str, bytes))]
    if not multi:
        if not is_integer(base_vertex):
            raise InputError(f"base_vertex must be an integer (or, in a multi-draw, one per draw), "
                             f"got {shown(base_vertex)}")
        for name, value in (("first", first), ("count", count)):
            if value is not None:
                integer(name, value)
        return [(int(first), None if count is None else int(count), int(base_vertex))]   # type: ignore[arg-type]
    size = None
    for name, value in (("first", first), ("count", count), ("base_vertex", base_vertex)):
        if not is_integer(value):
            if not isinstance(value, (Sequence, np.ndarray)) or isinstance(value, (str, bytes)) \
                    or not all(is_integer(v) for v in value):
                raise InputError(f"{name} must be an integer or, in a multi-draw, a sequence of them, "
                                 f"got {shown(value)}")
            if size is not None and len(value) != size:
                raise InputError(f"a multi-draw's first, count and base_vertex must have one entry per draw, "
                                 f"got {shown(first)}, {shown(count)} and {shown(base_vertex)}")
            size = len(value)
    if count is None or is_integer(count):
        raise InputError(f"a multi-draw (glMultiDraw*) takes count as a sequence, one per draw, got {shown(count)}")

    def each(v: Counts) -> list[int]:
        return [int(v)] * size if is_integer(v) else [int(x) for x in v]   # type: ignore[arg-type, union-attr]
    return list(zip(each(first), each(count), each(base_vertex)))


def _sequence(n: int, indices: ArrayLike | None, first: Counts, count: Counts, base_vertex: Counts,
              restart_index: int | None, indexing: Indexing) -> tuple[np.ndarray, np.ndarray]:
    """The draw's vertex numbers, in order, and where each run of them (a draw of a multi-draw, or a
    primitive after a restart) starts."""
    draws = _draws(first, count, base_vertex)
    idx = None
    if indices is not None:
        idx = np.asarray(indices)
        if idx.dtype.kind not in "iu":
            raise InputError(f"indices must be integers, of any shape ((F*3,) or (F, 3)), got dtype {idx.dtype}")
        idx = idx.reshape(-1)
    elif any(b for _, _, b in draws):
        raise InputError("base_vertex is added to indices (glDrawElementsBaseVertex); a draw without indices "
                         "has none")
    parts, starts, at = [], [], 0
    for start, total, base in draws:
        size = n if idx is None else len(idx)
        total = size - start if total is None else total
        if start < 0 or total < 0 or start + total > size:
            what = f"the {n} vertices given" if idx is None else f"the {len(idx)} indices given"
            raise InputError(f"first={start}, count={total} is outside {what}")
        if idx is None:
            parts.append(np.arange(start, start + total, dtype=np.int64))
            starts.append(at)
            at += total
            continue
        sequence, cuts = indexing.draw_elements(idx[start:start + total], start, base, n, restart_index)
        starts += (at + cuts).tolist()
        parts.append(sequence)
        at += len(sequence)
    sequence = (parts[0] if len(parts) == 1 else np.concatenate(parts)) if parts else np.zeros(0, np.int64)
    starts_arr = np.asarray(starts, np.int64)
    # Runs with no vertices start no primitive: keep one start per distinct position below the end.
    starts_arr = np.unique(starts_arr[starts_arr < len(sequence)]) if len(sequence) else np.zeros(1, np.int64)
    return sequence, starts_arr


def draw_elements(indices: np.ndarray, start: int, base: int, n: int,
                  restart_index: int | None) -> tuple[np.ndarray, np.ndarray]:
    """One draw's vertex numbers from its ``indices`` (those at ``start`` of the index array; restart
    indices taken out, ``base`` added) and where each of its runs starts among them; an index outside
    the ``n`` vertices is refused."""
    raw = indices.astype(np.int64)
    if restart_index is not None:
        # GL compares the index as its type holds it: a signed array's -1 is 2^32 - 1 as GL_UNSIGNED_INT.
        restart = (raw & int(np.iinfo(index_type(indices)).max)) == restart_index
        cuts = np.flatnonzero(restart)
        bounds = np.r_[0, cuts + 1]
        raw = raw[~restart]
        runs = bounds - np.arange(len(bounds))
    else:
        runs = np.zeros(1, np.int64)
    sequence = raw
    if base:
        sequence += base                  # raw is fetch's own copy: in place, one array of the indices' length
    bad = (sequence < 0) | (sequence >= n)
    if bad.any():
        i = int(np.argmax(bad))
        where = int(np.flatnonzero(~restart)[i]) if restart_index is not None else i
        shift = f" + base_vertex {base}" if base else ""
        raise InputError(f"index {int(sequence[i]) - base}{shift} at position {start + where} is out of range for "
                         f"{n} vertices")
    return sequence, runs


def uses_every_vertex(sequence: np.ndarray, n: int) -> bool:
    """Whether the vertex numbers ``sequence`` name each of the ``n`` vertices at least once."""
    return bool(len(sequence)) and bool(np.bincount(sequence, minlength=n).all())


def piece_vertices(corners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The vertices a piece of a draw uses (its primitives' ``corners``, vertex numbers) in order, and each
    corner's row among them: np.unique's sorted values and inverse, without its sort (the vertices are marked
    over the span the corners cover, numbered in order, each corner looked up)."""
    if not len(corners):
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    lo = int(corners.min())
    marked = np.zeros(int(corners.max()) - lo + 1, bool)
    marked[corners - lo] = True
    used = np.flatnonzero(marked)
    rank = np.zeros(len(marked), np.int64)
    rank[used] = np.arange(len(used))
    return used + lo, rank[corners - lo]


class Indexing(NamedTuple):
    """How :func:`fetch` reads a draw's indices, and how a draw in pieces renumbers each piece's
    (:func:`pipeline.gl.draw`): these functions or their compiled twins (:mod:`pipeline.gl.compiled.fetch`),
    the same results."""

    draw_elements: Callable[[np.ndarray, int, int, int, int | None], tuple[np.ndarray, np.ndarray]]
    uses_every_vertex: Callable[[np.ndarray, int], bool]
    piece_vertices: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


NUMPY_INDEXING = Indexing(draw_elements, uses_every_vertex, piece_vertices)


def _bind(arrays: dict[str, np.ndarray], n: int, inputs: Mapping[str, Slot],
          current: Mapping[str, ArrayLike], divisors: Mapping[str, int]) -> dict[str, np.ndarray]:
    """Each input's array as the shader reads it, n rows (an instanced array: its own rows): the array given
    itself (a view of it) where it already has the input's components and type, else a filled copy."""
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
            a = arrays[name].reshape(len(arrays[name]), int(np.prod(arrays[name].shape[1:])))
            if slot.dtype.kind in "iu" and a.dtype.kind in "fb":
                raise InputError(f"input {name!r} is {slot.glsl_type}, which takes integer data "
                                 f"(glVertexAttribIPointer); got dtype {a.dtype}")
        else:
            value = np.asarray(current.get(name, DEFAULT_CURRENT[:comps]), np.float64).reshape(-1)
            if not 1 <= len(value) <= 4 or not np.all(np.isfinite(value)):
                raise InputError(f"current value of {name!r} must be 1 to 4 finite numbers, got {shown(current[name])}")
            a = value[None, :]
        if a.shape[1] == comps and a.dtype == slot.dtype and len(a) == n and a.flags.c_contiguous:
            bound[name] = a if slot.shape else a[:, 0]     # as the shader reads it already: no copy
            continue
        k = min(comps, a.shape[1])
        filled = np.empty((len(a), comps), slot.dtype)
        filled[:, k:] = np.asarray(DEFAULT_CURRENT[k:comps]).astype(slot.dtype)
        filled[:, :k] = a[:, :k]
        if len(filled) != n and not divisors.get(name):
            filled = np.ascontiguousarray(np.broadcast_to(filled, (n, comps)))
        bound[name] = filled if slot.shape else filled[:, 0]
    return bound
