"""Shared fixtures and hypothesis settings.

- ``rng``: a NumPy generator seeded per test, so failures reproduce.
- ``pytester`` (pytest's own), to run the image-regression plugin in a pytest of its own.
- ``pipeline_engine``: runs a test once on each fixed-function engine (``PIPELINE_ENGINE``); the modules
  that compare our pixels with llvmpipe's use it for all their tests (``pytestmark``).
- hypothesis profile "default": 300 examples per property, no deadline
  (the 2-core CI machines are noisy; speed is checked by benchmarks).
"""

import re
import signal
import threading
import zlib

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

pytest_plugins = ["pytester"]   # for the image-regression plugin's own tests

settings.register_profile("default", max_examples=300, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("default")


@pytest.fixture
def rng(request: pytest.FixtureRequest) -> np.random.Generator:
    """A generator seeded from the test's file name and name: the same draws on every run, and the same
    draws after the file moves to another folder of tests/ (seeded as ``tests/<file>::<test>``), and the same
    draws on both engines (``pipeline_engine``'s part of the id left out)."""
    name = request.node.nodeid.rsplit("/", 1)[-1]
    engine = getattr(request.node, "callspec", None) and request.node.callspec.params.get("pipeline_engine")
    if engine:      # both engines draw the same data: the id without the engine's part
        name = re.sub(rf"-{engine}(?=[\]-])|(?<=\[){engine}-", "", name).replace(f"[{engine}]", "")
    return np.random.default_rng(zlib.crc32(("tests/" + name).encode()))


@pytest.fixture(params=["numpy", "compiled"])
def pipeline_engine(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> str:
    """The test's draws on the NumPy stages, then on their compiled twins (``PIPELINE_ENGINE``): each engine
    checked against llvmpipe on its own, not only against the other (tests/gl/test_compiled.py)."""
    monkeypatch.setenv("PIPELINE_ENGINE", request.param)
    return request.param


@pytest.fixture
def fails_instead_of_hanging():
    """A test of threads that fails after a minute instead of hanging: a lost wake-up or a lock never released
    waits without spending CPU, so mutmut's limit on CPU time never stops it (SIGALRM on the main thread, again
    each second after, so that a join in a ``with`` block's exit is interrupted too)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def hung(signum, frame):
        raise TimeoutError("the test waited 60 s: a thread never woke or a lock was never released")

    before = signal.signal(signal.SIGALRM, hung)
    signal.setitimer(signal.ITIMER_REAL, 60, 1)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, before)
