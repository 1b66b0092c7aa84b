"""Pixels of the served test frame worth clicking."""

import numpy as np

from pipeline.debug import steps


def overlapped_pixel(frame):
    """A pixel where two objects made fragments (so its history has a depth test between draws)."""
    counts = np.zeros(frame.framebuffer.depth.shape, int)
    for o in frame.objects:
        for f in o.trace.fragments:
            counts[f.y, f.x] += 1
    ys, xs = np.nonzero(counts >= 2)
    for x, y in zip(xs, ys):
        if sum(bool(steps.pixel(o.trace, int(x), int(y)).fragments) for o in frame.objects) >= 2:
            return int(x), int(y)
    raise AssertionError("no pixel of the default scene has fragments of two objects")
