"""RenderState: the fixed-function settings of a draw, as GL names them."""

from __future__ import annotations

from dataclasses import dataclass
from numbers import Real

import numpy as np

from pipeline.errors import InputError, InputTypeError, shown

DEPTH_FUNCS = ("never", "less", "equal", "lequal", "greater", "notequal", "gequal", "always")
CULL_MODES = ("none", "back", "front", "both")
BLEND_FACTORS = ("zero", "one", "src_color", "one_minus_src_color", "dst_color", "one_minus_dst_color",
                 "src_alpha", "one_minus_src_alpha", "dst_alpha", "one_minus_dst_alpha")
BLEND_EQUATIONS = ("add", "subtract", "reverse_subtract", "min", "max")
MAX_POINT_SIZE = 255.0      # GL_POINT_SIZE_RANGE's top, as llvmpipe reports it
MAX_LINE_WIDTH = 255.0      # GL_ALIASED_LINE_WIDTH_RANGE's top
MAX_CLIP_DISTANCES = 8      # GL_MAX_CLIP_DISTANCES
MAX_VIEWPORT_DIMS = 16384   # GL_MAX_VIEWPORT_DIMS
VIEWPORT_BOUNDS = (-32768, 32767)   # GL_VIEWPORT_BOUNDS_RANGE
POLYGON_MODES = ("fill", "line", "point")   # GL_FILL (the default), GL_LINE, GL_POINT
PROVOKING_VERTICES = ("last", "first")   # GL_LAST_VERTEX_CONVENTION (the default), GL_FIRST_VERTEX_CONVENTION
MAX_INDEX = 2**32 - 1       # glPrimitiveRestartIndex takes a GLuint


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
    ``provoking_vertex`` is glProvokingVertex: the vertex whose flat varyings a
    primitive takes, its "last" (GL's default) or its "first".
    ``primitive_restart`` is glPrimitiveRestartIndex with GL_PRIMITIVE_RESTART
    enabled (None: disabled); ``primitive_restart_fixed_index`` enables
    GL_PRIMITIVE_RESTART_FIXED_INDEX (the index type's largest value restarts,
    and takes precedence). Both act on indexed draws only.
    ``polygon_mode`` is glPolygonMode(GL_FRONT_AND_BACK, ...): triangles are
    drawn filled ("fill"), as their edges ("line", ``line_width`` wide) or
    their vertices ("point", ``point_size``), after culling.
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
    provoking_vertex: str = "last"
    primitive_restart: int | None = None
    primitive_restart_fixed_index: bool = False
    polygon_mode: str = "fill"

    def __post_init__(self) -> None:
        """Check every field now, so that a bad value is named here and not found at draw time."""
        if self.depth_test is not None and self.depth_test not in DEPTH_FUNCS:
            raise InputError(f"depth_test must be None or one of {', '.join(DEPTH_FUNCS)}, got {self.depth_test!r}")
        _check_bool("depth_write", self.depth_write)
        if self.cull not in CULL_MODES:
            raise InputError(f"cull must be one of {', '.join(CULL_MODES)}, got {self.cull!r}")
        if self.front_face not in ("ccw", "cw"):
            raise InputError(f"front_face must be 'ccw' or 'cw', got {self.front_face!r}")
        if self.blend is not None and not isinstance(self.blend, Blend):
            raise InputTypeError(f"blend must be None or a Blend, got {self.blend!r}")
        if not (isinstance(self.color_mask, (tuple, list)) and len(self.color_mask) == 4
                and all(isinstance(c, (bool, np.bool_)) for c in self.color_mask)):
            raise InputError(f"color_mask must be 4 booleans (red, green, blue, alpha), got {shown(self.color_mask)}")
        object.__setattr__(self, "color_mask", tuple(bool(c) for c in self.color_mask))
        if self.viewport is not None:
            object.__setattr__(self, "viewport", _viewport(self.viewport))
        if not (isinstance(self.depth_range, (tuple, list)) and len(self.depth_range) == 2
                and all(_is_number(v) and np.isfinite(v) for v in self.depth_range)):
            raise InputError(f"depth_range must be (near, far), two finite numbers, got {shown(self.depth_range)}")
        # glDepthRange clamps both to [0, 1].
        object.__setattr__(self, "depth_range", tuple(min(max(float(v), 0.0), 1.0) for v in self.depth_range))
        if not (_is_number(self.point_size) and 0 < self.point_size <= MAX_POINT_SIZE):
            raise InputError(f"point_size must be in (0, {MAX_POINT_SIZE:g}] pixels, got {shown(self.point_size)}")
        _check_bool("program_point_size", self.program_point_size)
        if not (_is_number(self.line_width) and 0 < self.line_width <= MAX_LINE_WIDTH):
            raise InputError(f"line_width must be in (0, {MAX_LINE_WIDTH:g}] pixels, got {shown(self.line_width)}")
        if not (isinstance(self.clip_distances, (tuple, list)) and all(
                _is_integer(i) and 0 <= i < MAX_CLIP_DISTANCES for i in self.clip_distances)
                and len(set(self.clip_distances)) == len(self.clip_distances)):
            raise InputError(f"clip_distances must be distinct plane numbers in [0, {MAX_CLIP_DISTANCES}) "
                             f"(GL_CLIP_DISTANCE0...), got {shown(self.clip_distances)}")
        object.__setattr__(self, "clip_distances", tuple(int(i) for i in self.clip_distances))
        if self.provoking_vertex not in PROVOKING_VERTICES:
            raise InputError(f"provoking_vertex must be one of {', '.join(PROVOKING_VERTICES)}, "
                             f"got {shown(self.provoking_vertex)}")
        if self.primitive_restart is not None and not (_is_integer(self.primitive_restart)
                                                       and 0 <= self.primitive_restart <= MAX_INDEX):
            raise InputError(f"primitive_restart must be None or an index in [0, {MAX_INDEX}] "
                             f"(glPrimitiveRestartIndex), got {shown(self.primitive_restart)}")
        _check_bool("primitive_restart_fixed_index", self.primitive_restart_fixed_index)
        if self.polygon_mode not in POLYGON_MODES:
            raise InputError(f"polygon_mode must be one of {', '.join(POLYGON_MODES)}, got {shown(self.polygon_mode)}")
        if self.polygon_mode == "point" and self.program_point_size:
            raise InputError("polygon_mode 'point' takes its size from point_size; with program_point_size "
                             "(gl_PointSize) it is not modelled")


def _viewport(viewport: object) -> tuple[int, int, int, int]:
    """glViewport's arguments, whole numbers, clamped as GL clamps them: width and height to
    [0, GL_MAX_VIEWPORT_DIMS], x and y to GL_VIEWPORT_BOUNDS_RANGE (llvmpipe's values)."""
    if not (isinstance(viewport, (tuple, list)) and len(viewport) == 4 and all(_is_integer(v) for v in viewport)):
        raise InputError(f"viewport must be (x, y, width, height), four whole numbers, got {shown(viewport)}")
    x, y, w, h = (int(v) for v in viewport)
    if w < 0 or h < 0:
        raise InputError(f"viewport width and height must be >= 0 (GL_INVALID_VALUE), got {shown(viewport)}")
    lo, hi = VIEWPORT_BOUNDS
    return (min(max(x, lo), hi), min(max(y, lo), hi), min(w, MAX_VIEWPORT_DIMS), min(h, MAX_VIEWPORT_DIMS))


def _check_bool(name: str, value: object) -> None:
    if not isinstance(value, (bool, np.bool_)):
        raise InputTypeError(f"{name} must be True or False, got {shown(value)}")


def _is_integer(value: object) -> bool:
    """A whole number given as an integer type (NumPy's included), not a bool or a float."""
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def _is_number(value: object) -> bool:
    """A real number (NumPy scalars included), not a bool."""
    return isinstance(value, Real) and not isinstance(value, (bool, np.bool_))
