"""The framebuffer as a draw's stages see it: what the draw started from, and what it left after its last stage.

A draw writes its fragments in its last stage (the depth test, or the
fragment shader after an early depth test); until then the framebuffer is
the one the draw started from (``DrawTrace.before``). What the draw left is
the next draw's ``before``, or the frame's framebuffer after the last draw.
At the per-fragment stages before the write, the pixels the draw covers
(its ``Coverage`` records) are marked on the colour picture, as a frame
debugger's overlay shows what a draw touches.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.debug.steps import Stepper
from pipeline.errors import InputError
from pipeline.images.files import png_bytes
from pipeline.scene.frame import Frame

BUFFERS = ("color", "depth")
OVERLAY = np.array([255, 0, 255], np.uint8)


@dataclass(frozen=True)
class StageFramebuffer:
    """The colour (H, W, 4) uint8 and depth (H, W) float32 buffers, row 0 at the bottom, and which moment they are."""

    color: np.ndarray
    depth: np.ndarray
    written: bool              # after the draw's last stage (True) or as the draw found it (False)
    covered: np.ndarray | None = None   # (H, W) bool: the pixels the draw's fragments cover, marked in the picture

    @property
    def depth_range(self) -> tuple[float, float] | None:
        """(nearest, farthest) depth below the cleared 1.0, which the depth picture spans; None if nothing is."""
        drawn = self.depth[self.depth < 1.0]
        return (float(drawn.min()), float(drawn.max())) if drawn.size else None

    def png(self, buffer: str) -> bytes:
        """``color`` or ``depth`` as a PNG, top row first; depth in grey over :attr:`depth_range`, near dark and
        the cleared depth white."""
        if buffer == "color":
            color = self.color
            if self.covered is not None:                   # half way to magenta where the draw has fragments
                color = color.copy()
                color[self.covered, :3] = (color[self.covered, :3] // 2 + OVERLAY // 2).astype(np.uint8)
            return png_bytes(color[::-1])
        if buffer != "depth":
            raise InputError(f"buffer must be one of {', '.join(BUFFERS)}, got {buffer!r}")
        lo, hi = self.depth_range or (0.0, 1.0)
        t = np.where(self.depth < 1.0, (self.depth - lo) / (hi - lo if hi > lo else 1.0) * 0.9, 1.0)
        grey = np.round(np.clip(t, 0, 1) * 255).astype(np.uint8)
        return png_bytes(np.dstack([grey, grey, grey, np.full_like(grey, 255)])[::-1])


def framebuffer_at(frame: Frame, index: int, stage: str) -> StageFramebuffer:
    """The framebuffer at ``stage`` of object ``index``'s draw in ``frame`` (a traced frame)."""
    if not 0 <= index < len(frame.objects):
        raise InputError(f"object {index} does not exist; there are {len(frame.objects)}")
    trace = frame.objects[index].trace
    stepper = Stepper(trace)
    stepper.goto(stage)
    stages = stepper.stages
    if stage != stages[-1]:
        covered = None
        if isinstance(stepper.record, list):         # a per-fragment stage: its records are one per chunk
            covered = np.zeros(trace.before[1].shape, bool)
            for c in trace.coverage:
                covered[c.y, c.x] = True
        return StageFramebuffer(*trace.before, written=False, covered=covered)
    if index + 1 < len(frame.objects):
        return StageFramebuffer(*frame.objects[index + 1].trace.before, written=True)
    return StageFramebuffer(frame.framebuffer.color, frame.framebuffer.depth, written=True)
