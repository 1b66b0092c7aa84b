"""Compiled twins of the NumPy stages (Numba, nopython, no fastmath): the same arithmetic in the same order,
so the same bits, in one pass over the fragments instead of a few dozen NumPy passes.

The NumPy stages stay the reference and the readable model of each stage;
the draw's chain (:func:`pipeline.gl.chain.build_chain`) picks an engine
once, as Mesa's draw module picks its fast paths when it validates the
pipeline. :func:`engine` says which engine a request gets and why: Numba
may be missing (an import error), or turned off by ``PIPELINE_ENGINE``.
Kernels compile on first use and are cached on disk, in the package folder
or, where that is not writable (an installed wheel), under the user's
cache directory.
"""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path
from typing import Literal

from pipeline.errors import InputError

Engine = Literal["numpy", "compiled"]
ENGINES = ("auto", "numpy", "compiled")


def available() -> bool:
    """Whether Numba can be imported here."""
    return importlib.util.find_spec("numba") is not None


def engine(requested: str | None = None) -> tuple[Engine, str]:
    """The engine a draw asking for ``requested`` ("auto", "numpy", "compiled"; None: ``PIPELINE_ENGINE``, else
    "auto") runs on, and why."""
    source = "engine" if requested is not None else "PIPELINE_ENGINE"
    chosen = requested if requested is not None else os.environ.get("PIPELINE_ENGINE", "auto")
    if chosen not in ENGINES:
        raise InputError(f"{source} must be one of {', '.join(ENGINES)}, got {chosen!r}")
    if chosen == "numpy":
        return "numpy", f"asked for ({source}=numpy)"
    if available():
        return "compiled", "Numba is installed" if chosen == "auto" else f"asked for ({source}=compiled)"
    if chosen == "compiled":
        raise InputError(f"{source}=compiled needs Numba, which is not installed (pip install numba)")
    return "numpy", "Numba is not installed"


def _cache_folder() -> None:
    """Numba's on-disk cache: beside the kernels when that folder is writable, else the user's cache."""
    if "NUMBA_CACHE_DIR" in os.environ or os.access(Path(__file__).parent, os.W_OK):
        return
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    os.environ["NUMBA_CACHE_DIR"] = str(base / "pipeline" / "numba")


_cache_folder()
