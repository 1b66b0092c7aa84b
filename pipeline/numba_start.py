"""Numba as the package's kernels import it: set up without SciPy's linear algebra, which they never call.

Every module of the package that defines Numba functions takes ``numba``
from here (``from pipeline.numba_start import numba``, or imports a module
that does), so :func:`prepare` has run before Numba sets itself up, and only
in a process that imports Numba (importing Numba imports SciPy's top package
already; ``prepare`` then costs a few milliseconds, ``numba.np.arraymath``'s
import, which Numba's set-up no longer does).

The first function Numba compiles or loads from its disk cache in a process
sets up its CPU target (``BaseContext.refresh``), which imports
``numba.np.arraymath``, whose BLAS check (``numba.np.linalg.ensure_blas``,
Numba 0.68.1, which this was written against) runs ``import scipy.linalg.cython_blas``
where SciPy is installed. Importing that submodule runs
``scipy/linalg/__init__.py`` first, all of ``scipy.linalg`` (and, through
SciPy's array-API layer, ``numpy.f2py``): about 40% of Numba's set-up, on
every fresh process that loads a cached kernel. Numba has no switch for
the check. :func:`prepare` loads the one extension module the check imports
(``cython_blas``, from SciPy's own folder, after ``import scipy`` so that its
BLAS library is found) under its own name and runs the check then (it imports
``numba.np.arraymath``, as the set-up would): the check finds the module in
``sys.modules``, and ``prepare`` takes it out again, so that ``scipy.linalg``
is imported only by whoever uses it, as usual (Numba's ``np.dot`` and friends
import it then, and reach the same extension module: one is made per process).
Where anything differs (no SciPy, another layout, Numba set up already) it
does nothing and Numba imports what it imports.
``tests/test_numba_start.py`` fails if it stops working.

It also lets LLVM's loop vectoriser make more run-time checks (:data:`SCEV_CHECKS`): a loop
whose indices need more than its default of 16 checks on their arithmetic (SCEV assumptions,
about one for each array the loop reads or writes at a stride) stays scalar, and a kernel of
a shader with five inputs and six outputs needs more (tests/glsl/test_vectorised.py).
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import sys
from pathlib import Path

import llvmlite.binding
import numba

__all__ = ["numba", "prepare"]

BLAS = "scipy.linalg.cython_blas"
SCEV_CHECKS = 64         # run-time checks the loop vectoriser may add to a loop (LLVM's default: 16)


def prepare() -> None:
    """Make Numba's BLAS check cheap in this process (once, before any kernel loads; safe to call again)."""
    if BLAS in sys.modules or "scipy.linalg" in sys.modules or "numba.np.arraymath" in sys.modules:
        return
    try:
        package = importlib.util.find_spec("scipy")
        if package is None or not package.submodule_search_locations:
            return
        folder = Path(next(iter(package.submodule_search_locations))) / "linalg"
        path = next((folder / f"cython_blas{suffix}" for suffix in importlib.machinery.EXTENSION_SUFFIXES
                     if (folder / f"cython_blas{suffix}").is_file()), None)
        if path is None:
            return
        import scipy  # noqa: F401  (its start-up finds the BLAS library the extension links to)

        spec = importlib.util.spec_from_file_location(BLAS, path)
        if spec is None or spec.loader is None:
            return
        module = importlib.util.module_from_spec(spec)
        sys.modules[BLAS] = module
        spec.loader.exec_module(module)
        import numba.np.arraymath  # noqa: F401  (its BLAS check, now; the set-up would import it anyway)
    except Exception:                  # (ImportError, OSError, ...): Numba's own import then runs as before
        pass
    finally:
        # Checked: the import system may have the module again, bound to scipy.linalg as usual (an extension
        # module is made once a process, so it is the same module, and the one Numba's BLAS calls reach).
        sys.modules.pop(BLAS, None)


prepare()
llvmlite.binding.set_option("pipeline", f"-vectorize-scev-check-threshold={SCEV_CHECKS}")
