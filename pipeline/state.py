"""RenderState: the fixed-function settings of a draw, as GL names them."""

from __future__ import annotations

from dataclasses import dataclass
from numbers import Real

import numpy as np

from pipeline.errors import InputError

DEPTH_FUNCS = ("never", "less", "equal", "lequal", "greater", "notequal", "gequal", "always")
CULL_MODES = ("none", "back", "front", "both")
BLEND_FACTORS = ("zero", "one", "src_color", "one_minus_src_color", "dst_color", "one_minus_dst_color",
                 "src_alpha", "one_minus_src_alpha", "dst_alpha", "one_minus_dst_alpha")
BLEND_EQUATIONS = ("add", "subtract", "reverse_subtract", "min", "max")
MAX_POINT_SIZE = 255.0      # GL_POINT_SIZE_RANGE's top, as llvmpipe reports it
MAX_LINE_WIDTH = 255.0      # GL_ALIASED_LINE_WIDTH_RANGE's top
MAX_CLIP_DISTANCES = 8      # GL_MAX_CLIP_DISTANCES


@dataclass(frozen=True)
class Blend:
    """glBlendFuncSeparate and glBlendEquationSeparate: colour = src * src_factor (op) dst * dst_factor."""

    src_rgb: str = "src_alpha"
    dst_rgb: str = "one_minus_src_alpha"
    src_alpha: str = "one"
    dst_alpha: str = "one_minus_src_alpha"
    equation_rgb: str = "add"
    equation_alpha: str = "add"

    def __post_init__(self) -> None:
        for name in ("src_rgb", "dst_rgb", "src_alpha", "dst_alpha"):
            if getattr(self, name) not in BLEND_FACTORS:
                raise InputError(f"blend {name} must be one of {', '.join(BLEND_FACTORS)}, got {getattr(self, name)!r}")
        for name in ("equation_rgb", "equation_alpha"):
            if getattr(self, name) not in BLEND_EQUATIONS:
                raise InputError(f"blend {name} must be one of {', '.join(BLEND_EQUATIONS)}, got {getattr(self, name)!r}")


@dataclass(frozen=True)
class RenderState:
    """Depth test, culling, blending, masks, viewport and depth range of one draw.

    ``depth_test=None`` turns the depth test off (and with it depth writes,
    as in GL); ``cull="none"`` draws both faces. ``viewport`` is
    (x, y, width, height) in pixels, the whole framebuffer when None.
    ``point_size`` is glPointSize, in pixels; with ``program_point_size``
    (GL_PROGRAM_POINT_SIZE) the vertex shader's gl_PointSize is used instead.
    ``line_width`` is glLineWidth, rounded to whole pixels as for aliased lines.
    ``clip_distances`` are the i of each GL_CLIP_DISTANCEi enabled (glEnable):
    primitives are clipped where the vertex shader's gl_ClipDistance[i] < 0.
    """

    depth_test: str | None = "less"
    depth_write: bool = True
    cull: str = "back"
    front_face: str = "ccw"
    blend: Blend | None = None
    color_mask: tuple[bool, bool, bool, bool] = (True, True, True, True)
    viewport: tuple[int, int, int, int] | None = None
    depth_range: tuple[float, float] = (0.0, 1.0)
    point_size: float = 1.0
    program_point_size: bool = False
    line_width: float = 1.0
    clip_distances: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        if self.depth_test is not None and self.depth_test not in DEPTH_FUNCS:
            raise InputError(f"depth_test must be None or one of {', '.join(DEPTH_FUNCS)}, got {self.depth_test!r}")
        if self.cull not in CULL_MODES:
            raise InputError(f"cull must be one of {', '.join(CULL_MODES)}, got {self.cull!r}")
        if self.front_face not in ("ccw", "cw"):
            raise InputError(f"front_face must be 'ccw' or 'cw', got {self.front_face!r}")
        if self.viewport is not None and (len(self.viewport) != 4 or self.viewport[2] < 0 or self.viewport[3] < 0):
            raise InputError(f"viewport must be (x, y, width, height) with width, height >= 0, got {self.viewport!r}")
        if not (_is_number(self.point_size) and 0 < self.point_size <= MAX_POINT_SIZE):
            raise InputError(f"point_size must be in (0, {MAX_POINT_SIZE:g}] pixels, got {self.point_size!r}")
        if not (_is_number(self.line_width) and 0 < self.line_width <= MAX_LINE_WIDTH):
            raise InputError(f"line_width must be in (0, {MAX_LINE_WIDTH:g}] pixels, got {self.line_width!r}")
        if not (isinstance(self.clip_distances, (tuple, list)) and all(
                isinstance(i, (int, np.integer)) and not isinstance(i, bool) and 0 <= i < MAX_CLIP_DISTANCES
                for i in self.clip_distances) and len(set(self.clip_distances)) == len(self.clip_distances)):
            raise InputError(f"clip_distances must be distinct plane numbers in [0, {MAX_CLIP_DISTANCES}) "
                             f"(GL_CLIP_DISTANCE0...), got {self.clip_distances!r}")
        object.__setattr__(self, "clip_distances", tuple(int(i) for i in self.clip_distances))
        if len(self.color_mask) != 4:
            raise InputError(f"color_mask must have 4 booleans, got {self.color_mask!r}")


def _is_number(value: object) -> bool:
    """A real number (NumPy scalars included), not a bool."""
    return isinstance(value, Real) and not isinstance(value, (bool, np.bool_))
