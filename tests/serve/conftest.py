"""One traced frame of the default scene, small, shared by the endpoint tests and the browser tests."""

import pytest

import pipeline as pl

SIZE = (96, 72)


@pytest.fixture(scope="package")
def frame():
    return pl.render(pl.scene_path("default.toml"), size=SIZE, trace=True)

