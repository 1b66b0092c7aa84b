"""A stage's record as a paged table: one column per per-row array, never the whole array in one answer.

A record (:mod:`pipeline.gl.stages.records`) holds arrays whose first axis is
its rows (vertices, primitives or fragments), dicts of such arrays (the
attributes, the varyings) and a few other fields (the matrices, the culled
ids). The rows' count is the length most of its arrays share; the other
fields are listed with their shapes, and their values when they are small.
"""

from __future__ import annotations

import dataclasses
from collections import Counter
from typing import Any

import numpy as np

from pipeline.debug.session import summary
from pipeline.errors import InputError
from pipeline.serve.plain import plain

PAGE = 50           # rows in a page unless asked for another number
MOST_ROWS = 500     # the most rows one answer sends
SMALL = 16          # a field with at most this many values is sent whole


def _arrays(record: Any, prefix: str = "") -> list[tuple[str, Any]]:
    """(name, value) of every field, dicts and nested records flattened to 'attributes.vPosition'; a bare array
    (the depth test's record: which fragments passed) is one column, 'value'."""
    if isinstance(record, np.ndarray):
        return [("value", record)]
    out: list[tuple[str, Any]] = []
    for f in dataclasses.fields(record):
        value = getattr(record, f.name)
        name = prefix + f.name
        if dataclasses.is_dataclass(value):
            out += _arrays(value, name + ".")
        elif isinstance(value, dict):
            out += [(f"{name}.{k}", v) for k, v in value.items()]
        else:
            out.append((name, value))
    return out


def _describe(name: str, value: Any) -> dict[str, Any]:
    if isinstance(value, np.ndarray):
        field = {"name": name, "shape": list(value.shape), "dtype": str(value.dtype)}
        if value.size <= SMALL:
            field["value"] = plain(value)
        return field
    return {"name": name, "shape": None, "dtype": type(value).__name__, "value": plain(value)}


def stage_table(record: Any, offset: int = 0, limit: int = PAGE, chunk: int = 0) -> dict[str, Any]:
    """Rows ``offset`` to ``offset + limit`` of ``record`` (of chunk ``chunk`` for the per-fragment stages, whose
    record is a list of one per chunk), with every column's name, per-row shape and type."""
    chunks = None
    if isinstance(record, list):
        chunks = len(record)
        if not record:
            return {"summary": summary(record), "chunks": 0, "chunk": 0, "rows": 0, "offset": 0, "columns": [],
                    "data": [], "fields": []}
        if not 0 <= chunk < chunks:
            raise InputError(f"chunk {chunk} does not exist; this stage has chunks 0 to {chunks - 1}")
        record = record[chunk]
    if offset < 0 or limit < 1:
        raise InputError(f"offset must be 0 or more and limit 1 or more, got offset {offset}, limit {limit}")
    limit = min(limit, MOST_ROWS)
    named = _arrays(record)
    lengths = Counter(len(v) for _, v in named if isinstance(v, np.ndarray) and v.ndim >= 1)
    rows = lengths.most_common(1)[0][0] if lengths else 0
    columns = [(n, v) for n, v in named if isinstance(v, np.ndarray) and v.ndim >= 1 and len(v) == rows]
    others = [_describe(n, v) for n, v in named if not any(n == c for c, _ in columns)]
    page = slice(offset, min(offset + limit, rows))
    data = list(zip(*(plain(v[page]) for _, v in columns))) if columns else []
    return {"summary": summary(record), "chunks": chunks, "chunk": chunk if chunks else None, "rows": rows,
            "offset": offset, "columns": [{"name": n, "shape": list(v.shape[1:]), "dtype": str(v.dtype)}
                                          for n, v in columns],
            "data": [list(row) for row in data], "fields": others}
