"""One traced frame of the default scene, small, shared by the endpoint tests and the browser tests."""

import pytest

import pipeline as pl

SIZE = (96, 72)


@pytest.fixture(scope="package")
def frame():
    return pl.render(pl.scene_path("default.toml"), size=SIZE, trace=True)


def overlapped_pixel(frame):
    """A pixel where two objects made fragments (so its history has a depth test between draws)."""
    import numpy as np

    from pipeline.debug import steps

    counts = np.zeros(frame.framebuffer.depth.shape, int)
    for o in frame.objects:
        for f in o.trace.fragments:
            counts[f.y, f.x] += 1
    ys, xs = np.nonzero(counts >= 2)
    for x, y in zip(xs, ys):
        if sum(bool(steps.pixel(o.trace, int(x), int(y)).fragments) for o in frame.objects) >= 2:
            return int(x), int(y)
    raise AssertionError("no pixel of the default scene has fragments of two objects")
