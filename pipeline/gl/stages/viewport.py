"""Stage 6, the viewport transform: NDC to window coordinates (glViewport, glDepthRange)."""

from __future__ import annotations

import numpy as np

from pipeline.gl.stages.ndc import perspective_divide
from pipeline.gl.stages.records import ClipPrimitives, NDCPrimitives, WindowPrimitives
from pipeline.simd.float32 import fma

F32 = np.float32


def viewport_transform(tris: NDCPrimitives, viewport: tuple[int, int, int, int],
                       depth_range: tuple[float, float], after_geometry_shader: bool = False) -> WindowPrimitives:
    """window = ndc * scale + translate per axis, in float32, with y up and z in the depth range.

    scale = (w/2, h/2, (f-n)/2) and translate = (x + w/2, y + h/2, (f+n)/2); the
    same products and sums that :func:`pipeline.math.camera.viewport` writes as a matrix.
    Rounded as llvmpipe rounds them, which matters on the 1/256-pixel grid: its
    vertex-shader epilogue uses a fused multiply-add, while Mesa's clipper (C code)
    rounds the product and the sum apart for the vertices it makes, and for every vertex
    ``after_geometry_shader`` (the epilogue runs only without one; then ``draw_pt_post_vs.c`` maps them).
    """
    scale, translate = scale_and_translate(viewport, depth_range)
    ndc = tris.pos_ndc
    pos = np.empty(ndc.shape, F32)
    for axis in range(3):              # one axis at a time: long loops for NumPy
        pos[..., axis] = fma(ndc[..., axis], scale[axis], translate[axis])
    made = tris.source.clipper_made
    if after_geometry_shader:
        made = np.ones(ndc.shape[:-1], bool)
    if made is not None and made.any():
        pos[made] = ndc[made] * scale + translate
    src = tris.source
    return WindowPrimitives(pos, tris.inv_w, np.ones(len(pos), dtype=bool), src.varyings, src.provoking,
                           src.primitive_id)


def scale_and_translate(viewport: tuple[int, int, int, int],
                        depth_range: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """(3,) float32 scale (w/2, h/2, (f-n)/2) and translate (x + w/2, y + h/2, (f+n)/2), the depth range
    clamped to [0, 1] as glDepthRange does."""
    x, y, w, h = viewport
    n, f = (min(max(float(v), 0.0), 1.0) for v in depth_range)
    return (np.array([w / 2, h / 2, (f - n) / 2], dtype=F32), np.array([x + w / 2, y + h / 2, (f + n) / 2], dtype=F32))


def clip_to_window(pos_clip: np.ndarray, viewport: tuple[int, int, int, int],
                   depth_range: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """NDC (N, 3) and window coordinates (N, 3) of single clip-space positions (N, 4), with w > 0.

    The same float32 divide and viewport transform as a draw's, for a vertex
    looked at on its own (the debugger, the comparison with llvmpipe).
    """
    clip = ClipPrimitives(np.asarray(pos_clip, np.float32)[:, None, :], {}, np.arange(len(pos_clip)), {})
    ndc = perspective_divide(clip)
    return ndc.pos_ndc[:, 0], viewport_transform(ndc, viewport, depth_range).pos_window[:, 0]
