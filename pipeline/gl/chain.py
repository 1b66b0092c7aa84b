"""The chain of stages a draw runs after primitive assembly, built once from the mode, the state and the program.

As Mesa's draw module validates its pipeline from the state
(``draw_pipe_validate.c``), :func:`build_chain` picks each stage once: the
clipper for the primitive kind, culling for triangles or the setup of
points and lines, and the per-fragment order (the depth test before the
fragment shader when the shader neither writes depth nor discards, after it
otherwise). :func:`pipeline.gl.draw.draw_primitives` runs the chain, the
debugger's Stepper walks it, and ``print(chain)`` shows it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from pipeline.gl.framebuffer import Framebuffer
from pipeline.gl.program import Program
from pipeline.gl.stages import records as r
from pipeline.gl.stages.clip import clip_lines, clip_points, clip_triangles
from pipeline.gl.stages.cull import cull
from pipeline.gl.stages.fragment import writes_depth_or_discards
from pipeline.gl.stages.ndc import perspective_divide
from pipeline.gl.stages.setup import line_parallelograms, point_squares
from pipeline.gl.stages.viewport import viewport_transform
from pipeline.gl.state import RenderState


@dataclass(frozen=True)
class DrawContext:
    """What every stage of one draw may read besides the record before it."""

    fb: Framebuffer
    program: Program
    state: RenderState                   # viewport resolved to (x, y, width, height)
    interpolation: Mapping[str, str]     # each varying's qualifier
    fs_uniforms: Mapping[str, Any]


@dataclass(frozen=True)
class Stage:
    """One named stage: ``run(context, records so far) -> its record``, kept as ``DrawTrace.<record>``.

    ``records`` maps the DrawTrace names of the records made before
    ("shaded", "primitives", "clipped"...) to them.
    """

    name: str
    record: str
    run: Callable[[DrawContext, Mapping[str, Any]], Any]


def _clip(clipper: Callable) -> Callable[[DrawContext, Mapping[str, Any]], r.ClipPrimitives]:
    def run(ctx: DrawContext, records: Mapping[str, Any]) -> r.ClipPrimitives:
        return clipper(records["shaded"], records["primitives"], ctx.interpolation, ctx.state.clip_distances)
    return run


def _ndc(ctx: DrawContext, records: Mapping[str, Any]) -> r.NDCPrimitives:
    return perspective_divide(records["clipped"])


def _viewport(ctx: DrawContext, records: Mapping[str, Any]) -> r.WindowPrimitives:
    return viewport_transform(records["ndc"], ctx.state.viewport, ctx.state.depth_range)


def _cull(ctx: DrawContext, records: Mapping[str, Any]) -> r.WindowPrimitives:
    return cull(records["window"], ctx.state.cull, ctx.state.front_face)


def _point_setup(ctx: DrawContext, records: Mapping[str, Any]) -> r.WindowPrimitives:
    sizes = records["clipped"].point_size     # gl_PointSize per point, where the shader writes it
    use_shader = ctx.state.program_point_size and sizes is not None
    return point_squares(records["window"], sizes if use_shader else np.float32(ctx.state.point_size))


def _line_setup(ctx: DrawContext, records: Mapping[str, Any]) -> r.WindowPrimitives:
    return line_parallelograms(records["window"], ctx.state.line_width, ctx.interpolation)


@dataclass(frozen=True)
class Chain:
    """The stages of one draw after assembly: those run once on primitives, then the per-fragment order."""

    primitive_stages: tuple[Stage, ...]
    early_z: bool                        # depth test before the fragment shader
    # Per chunk of triangles: these run in turn (pipeline.gl.draw runs chunks side by side in worker threads, the
    # depth test and the writes in draw order on the calling thread).
    fragment_stages: tuple[tuple[str, str], ...]   # (name, DrawTrace record)

    @property
    def names(self) -> list[str]:
        return [s.name for s in self.primitive_stages] + [name for name, _ in self.fragment_stages]

    def __str__(self) -> str:
        return " -> ".join(self.names)


def build_chain(mode: str, state: RenderState, program: Program) -> Chain:
    """The chain for primitives of ``mode`` ("points", "lines" or "triangles") under ``state``."""
    clipper = {"points": clip_points, "lines": clip_lines, "triangles": clip_triangles}[mode]
    last = {"points": Stage("point setup", "rasterised", _point_setup),
            "lines": Stage("line setup", "rasterised", _line_setup),
            "triangles": Stage("cull", "rasterised", _cull)}[mode]
    primitive_stages = (Stage("clip", "clipped", _clip(clipper)), Stage("ndc", "ndc", _ndc),
                        Stage("viewport", "window", _viewport), last)
    early_z = not writes_depth_or_discards(program.fragment)
    shading = [("depth test", "depth_passed"), ("fragment shader", "shaded_fragments")]
    if not early_z:
        shading.reverse()
    return Chain(primitive_stages, early_z,
                 (("rasterise", "coverage"), ("interpolate", "fragments"), *shading, ("blend + write", "")))
