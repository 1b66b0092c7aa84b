"""The framebuffer as a draw's stages see it: what the draw started from, and what it left after its last stage.

A draw writes its fragments in its last stage (the depth test, or the
fragment shader after an early depth test); until then the framebuffer is
the one the draw started from (``DrawTrace.before``). What the draw left is
the next draw's ``before``, or the frame's framebuffer after the last draw.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.debug.steps import Stepper
from pipeline.errors import InputError
from pipeline.images.files import png_bytes
from pipeline.scene.frame import Frame

BUFFERS = ("color", "depth")


@dataclass(frozen=True)
class StageFramebuffer:
    """The colour (H, W, 4) uint8 and depth (H, W) float32 buffers, row 0 at the bottom, and which moment they are."""

    color: np.ndarray
    depth: np.ndarray
    written: bool              # after the draw's last stage (True) or as the draw found it (False)

    @property
    def depth_range(self) -> tuple[float, float] | None:
        """(nearest, farthest) depth below the cleared 1.0, which the depth picture spans; None if nothing is."""
        drawn = self.depth[self.depth < 1.0]
        return (float(drawn.min()), float(drawn.max())) if drawn.size else None

    def png(self, buffer: str) -> bytes:
        """``color`` or ``depth`` as a PNG, top row first; depth in grey over :attr:`depth_range`, near dark and
        the cleared depth white."""
        if buffer == "color":
            return png_bytes(self.color[::-1])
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
    stages = Stepper(trace).stages
    if stage not in stages:
        raise InputError(f"no stage {stage!r} in this trace; the stages are {', '.join(stages)}")
    if stage != stages[-1]:
        return StageFramebuffer(*trace.before, written=False)
    if index + 1 < len(frame.objects):
        return StageFramebuffer(*frame.objects[index + 1].trace.before, written=True)
    return StageFramebuffer(frame.framebuffer.color, frame.framebuffer.depth, written=True)
