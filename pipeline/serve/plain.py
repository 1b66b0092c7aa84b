"""The debugger's records and reports as JSON values: arrays to lists, NaN and infinities to strings."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np


def plain(value: Any) -> Any:
    """``value`` (a dataclass, an array, a NumPy number, a dict or list of them) as lists, dicts, numbers and
    strings that ``json.dumps`` takes with ``allow_nan=False``: NaN is ``"NaN"``, infinities ``"Infinity"``
    and ``"-Infinity"``, as JavaScript prints them."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, np.ndarray):
        if value.dtype.kind != "f":
            return value.tolist() if value.dtype != object else plain(value.tolist())
        value = value + value.dtype.type(0)              # -0 shows as 0, as the prompt prints it
        finite = np.isfinite(value)
        if finite.all():
            return value.tolist()                        # whole arrays at NumPy's speed, not number by number
        spelled = value.astype(object)
        spelled[np.isnan(value)] = "NaN"
        spelled[np.isposinf(value)] = "Infinity"
        spelled[np.isneginf(value)] = "-Infinity"
        return spelled.tolist()
    if isinstance(value, np.generic):
        return plain(value.item())
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return "NaN" if math.isnan(value) else ("Infinity" if value > 0 else "-Infinity")
    return value
