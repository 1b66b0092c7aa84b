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
import sys
from pathlib import Path
from typing import Literal

from pipeline.errors import InputError

Engine = Literal["numpy", "compiled"]
ENGINES = ("auto", "numpy", "compiled")


# Below these a draw is small: importing Numba and loading the kernels (about a second, once per process)
# would cost more than they save, so "auto" keeps the NumPy stages, until the kernels are loaded anyway.
BIG_DRAW_PIXELS = 1 << 19           # a framebuffer of 724 x 724
BIG_DRAW_PRIMITIVES = 1 << 16


def available() -> bool:
    """Whether Numba can be imported here."""
    return importlib.util.find_spec("numba") is not None


def loaded() -> bool:
    """Whether this process has loaded the compiled kernels already (so using them costs nothing more)."""
    return "pipeline.gl.compiled.per_fragment" in sys.modules


def asked_for(requested: str | None = None) -> str:
    """What a draw asks for: ``requested``, else ``PIPELINE_ENGINE``, else "auto" (not yet checked)."""
    return requested if requested is not None else os.environ.get("PIPELINE_ENGINE", "auto")


def engine(requested: str | None = None, pixels: int = 0, primitives: int = 0) -> tuple[Engine, str]:
    """The engine a draw of ``primitives`` into ``pixels`` asking for ``requested`` ("auto", "numpy",
    "compiled"; None: ``PIPELINE_ENGINE``, else "auto") runs on, and why."""
    source = "engine" if requested is not None else "PIPELINE_ENGINE"
    chosen = asked_for(requested)
    if chosen not in ENGINES:
        raise InputError(f"{source} must be one of {', '.join(ENGINES)}, got {chosen!r}")
    if chosen == "numpy":
        return "numpy", f"asked for ({source}=numpy)"
    if chosen == "compiled":
        if not available():
            raise InputError(f"{source}=compiled needs Numba, which is not installed (pip install numba)")
        return "compiled", f"asked for ({source}=compiled)"
    if not available():
        return "numpy", "Numba is not installed"
    if loaded():
        return "compiled", "the compiled kernels are loaded"
    if pixels >= BIG_DRAW_PIXELS or primitives >= BIG_DRAW_PRIMITIVES:
        return "compiled", "a big draw"
    return "numpy", "a small draw: loading the compiled kernels would cost more than they save"


def _cache_folder() -> None:
    """Numba's on-disk cache: beside the kernels when that folder is writable, else the user's cache."""
    if "NUMBA_CACHE_DIR" in os.environ or os.access(Path(__file__).parent, os.W_OK):
        return
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    os.environ["NUMBA_CACHE_DIR"] = str(base / "pipeline" / "numba")


_cache_folder()
