"""Shared fixtures and hypothesis settings.

- ``rng``: a NumPy generator seeded per test, so failures reproduce.
- ``pytester`` (pytest's own), to run the image-regression plugin in a pytest of its own.
- hypothesis profile "default": 300 examples per property, no deadline
  (the 2-core CI machines are noisy; speed is checked by benchmarks).
"""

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
    draws after the file moves to another folder of tests/ (seeded as ``tests/<file>::<test>``)."""
    return np.random.default_rng(zlib.crc32(("tests/" + request.node.nodeid.rsplit("/", 1)[-1]).encode()))
