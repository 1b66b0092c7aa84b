"""Whole-frame views of a traced draw's fragment shader: a variable (or any watch) at a GLSL line over
every pixel, the pixels where a condition holds there, and how much shader each pixel ran.

What a shader debugger shows for one pixel, shown for the whole frame at
once: each view reruns the draw's fragment shader over the fragments the
trace kept (in 2x2 quads where the draw had them, so derivatives and
texture lookups are the draw's), with a hook on the executor
(:mod:`pipeline.glsl.observers.probe`). A pixel shows its last fragment in draw order
that reached the line; pixels none reached are masked.

>>> import numpy as np
>>> import pipeline as pl
>>> from pipeline.gl.draw import DrawCall
>>> program = pl.Program(pl.shader_path("lecture_old.vert"), pl.shader_path("depth.frag"))
>>> call = DrawCall(program, {"vPosition": np.array([[-1, -1, 0, 1], [1, -1, 0, 1], [-1, 1, 0, 1]], np.float32)})
>>> trace = call.run(pl.Framebuffer(8, 8), trace=True)
>>> view = frame_view(call, trace, "gl_FragCoord.x", line=6)   # depth.frag's line 6: frag_color = ...
>>> view.reached.sum(), float(view.values[view.reached].max())
(np.int64(28), 6.5)
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pipeline.errors import InputError
from pipeline.gl.draw import DrawCall, DrawTrace
from pipeline.gl.stages.fragment import shader_inputs, simd_vectors
from pipeline.glsl.observers.probe import LineProbe

# A dark-blue to yellow colour map for scalars (five stops, like viridis), and the colour of masked pixels.
_STOPS = np.array([[0.27, 0.0, 0.33], [0.23, 0.32, 0.55], [0.13, 0.57, 0.55], [0.37, 0.79, 0.38],
                   [0.99, 0.91, 0.14]])
MASKED = np.array([40, 40, 40, 255], np.uint8)


@dataclass
class FrameView:
    """A watch's value per pixel at one GLSL line: ``values`` (H, W, ...) where ``reached``, row 0 at the
    bottom as GL's; ``count`` fragments reached the line (helpers not counted)."""

    expression: str
    line: int
    values: np.ndarray
    reached: np.ndarray
    count: int

    @property
    def legend(self) -> tuple[float, float] | None:
        """(low, high) the colour map spans, for a scalar view; None for colours and conditions."""
        if self.values.ndim != 2 or self.values.dtype == bool or not self.reached.any():
            return None
        v = self.values[self.reached].astype(np.float64)
        v = v[np.isfinite(v)]
        return (float(v.min()), float(v.max())) if len(v) else None

    def image(self) -> np.ndarray:
        """(H, W, 4) uint8, top row first: scalars through the colour map over ``legend``, vec2-vec4 as
        colours (clamped to [0, 1]), conditions white where true; unreached pixels dark grey."""
        h, w = self.reached.shape
        out = np.empty((h, w, 4), np.uint8)
        out[:] = MASKED
        v = self.values
        if v.dtype == bool:
            rgb = np.where(v[..., None], 1.0, 0.25) * np.ones(3)
        elif v.ndim == 2:
            lo, hi = self.legend or (0.0, 1.0)
            t = np.clip((v.astype(np.float64) - lo) / (hi - lo if hi > lo else 1.0), 0, 1)
            t = np.where(np.isfinite(t), t, 0)
            position = t * (len(_STOPS) - 1)
            k = np.minimum(position.astype(int), len(_STOPS) - 2)
            f = (position - k)[..., None]
            rgb = _STOPS[k] * (1 - f) + _STOPS[k + 1] * f
        else:
            comps = v.reshape(h, w, -1).astype(np.float64)
            rgb = np.zeros((h, w, 3))
            rgb[..., :min(3, comps.shape[-1])] = comps[..., :3]
            rgb = np.clip(np.where(np.isfinite(rgb), rgb, 0), 0, 1)
        out[..., :3] = np.where(self.reached[..., None], np.round(rgb * 255), out[..., :3]).astype(np.uint8)
        return out[::-1]

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write :meth:`image` to ``path`` (PNG...)."""
        from pipeline.images.files import write_image

        return write_image(path, self.image())


@dataclass
class HeatMap:
    """What each pixel's fragments ran, summed over them (row 0 at the bottom): ``instructions`` (H, W)
    SPIR-V instructions, ``lines_run`` (H, W) GLSL lines (each line once per fragment); and per GLSL line,
    how many fragments ran it (``lines``)."""

    instructions: np.ndarray
    lines_run: np.ndarray
    lines: dict[int, int]
    source: list[str]

    def image(self, of: str = "instructions") -> np.ndarray:
        """(H, W, 4) uint8, top row first: ``instructions`` or ``lines`` per pixel through the colour map."""
        counts = {"instructions": self.instructions, "lines": self.lines_run}.get(of)
        if counts is None:
            raise InputError(f"a heat map shows 'instructions' or 'lines', not {of!r}")
        covered = self.instructions > 0
        return FrameView(of, 0, counts, covered, int(covered.sum())).image()

    def table(self) -> str:
        """Each line with code: fragments that ran it, and the line."""
        rows = [f"{'line':>5} {'fragments':>10}  source"]
        for line in sorted(self.lines):
            text = self.source[line - 1].strip() if 0 < line <= len(self.source) else ""
            rows.append(f"{line:>5} {self.lines[line]:>10}  {text}")
        return "\n".join(rows)


def _chunks(call: DrawCall, trace: DrawTrace):
    """Each chunk's shaded fragments with the fragment shader's inputs, uniforms and quads."""
    if not trace.shaded_fragments and trace.counts.get("fragments", 0):
        raise InputError("the draw was not traced: draw(..., trace=True) keeps what a frame view needs")
    program = call.program
    _, fs_uniforms = program.stage_uniforms(call.uniforms, call.state.depth_range)
    for shaded in trace.shaded_fragments:
        f = shaded.fragments
        if len(f.x):
            inputs, builtins = shader_inputs(f, program.fragment, trace.drawn_primitives.gl_primitive_id)
            yield f, inputs, builtins, fs_uniforms


def _size(trace: DrawTrace) -> tuple[int, int]:
    if trace.before is None:
        raise InputError("the draw was not traced: draw(..., trace=True) keeps what a frame view needs")
    return trace.before[1].shape


def frame_view(call: DrawCall, trace: DrawTrace, expression: str, line: int) -> FrameView:
    """``expression`` (a variable or any watch, GLSL names) after fragment shader line ``line``, per pixel."""
    return _view(call, trace, expression, line)[0]


def where(call: DrawCall, trace: DrawTrace, condition: str, line: int) -> FrameView:
    """A global breakpoint: the pixels whose fragment meets ``condition`` after line ``line``; ``count`` is
    how many fragments met it (each fragment once, helpers not counted)."""
    view, met = _view(call, trace, condition, line)
    if view.count and view.values.dtype != bool:
        raise InputError(f"{condition!r} is not a condition (it gives {view.values.dtype} values): "
                         "compare it, e.g. 'x > 0.5'")
    return FrameView(condition, line, view.values.astype(bool) & view.reached, view.reached, met)


def _view(call: DrawCall, trace: DrawTrace, expression: str, line: int) -> tuple[FrameView, int]:
    """The view, and how many fragments had a true value (for conditions)."""
    h, w = _size(trace)
    shader = call.program.fragment
    LineProbe(shader.module, line, expression, shader.source.name)       # a bad line or watch: say so now
    values = np.zeros((h, w))
    reached = np.zeros((h, w), bool)
    count = true = 0
    for f, inputs, builtins, uniforms in _chunks(call, trace):
        v, r = shader.view(line, expression, inputs, uniforms, builtins, count=len(f.x), quads=f.helper is not None,
                           vectors=simd_vectors(f))
        if f.helper is not None:
            r = r & ~f.helper
        if not r.any():
            continue
        if count == 0 and (values.shape[2:] != v.shape[1:] or values.dtype != v.dtype):
            values = np.zeros((h, w) + v.shape[1:], v.dtype)
        rows = np.flatnonzero(r)                         # in draw order: later fragments overwrite
        values[f.y[rows], f.x[rows]] = v[rows]
        reached[f.y[rows], f.x[rows]] = True
        count += len(rows)
        if v.dtype == bool and v.ndim == 1:
            true += int(v[rows].sum())
    return FrameView(expression, line, values, reached, count), true


def heat_map(call: DrawCall, trace: DrawTrace) -> HeatMap:
    """Instructions per pixel and fragments per GLSL line, over the traced draw's fragment shader."""
    h, w = _size(trace)
    shader = call.program.fragment
    instructions = np.zeros((h, w), np.int64)
    lines_run = np.zeros((h, w), np.int64)
    lines: dict[int, int] = {}
    for f, inputs, builtins, uniforms in _chunks(call, trace):
        profile = shader.profile(inputs, uniforms, builtins, count=len(f.x), quads=f.helper is not None,
                                 vectors=simd_vectors(f))
        live = np.ones(len(f.x), bool) if f.helper is None else ~f.helper
        per_fragment = np.zeros(len(f.x), np.int64)
        for line, ran in profile.lines.items():
            lines[line] = lines.get(line, 0) + int((ran & live).sum())
            per_fragment += ran
        np.add.at(instructions, (f.y[live], f.x[live]), profile.instructions[live])
        np.add.at(lines_run, (f.y[live], f.x[live]), per_fragment[live])
    return HeatMap(instructions, lines_run, lines, shader.source.text.splitlines())
