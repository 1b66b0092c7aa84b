"""RenderState: the fixed-function settings of a draw, as GL names them."""

from __future__ import annotations

from dataclasses import dataclass
from numbers import Real

import numpy as np

from pipeline.errors import InputError, InputTypeError, shown
from pipeline.math.checks import is_integer

DEPTH_FUNCS = ("never", "less", "equal", "lequal", "greater", "notequal", "gequal", "always")
CULL_MODES = ("none", "back", "front", "both")
BLEND_FACTORS = ("zero", "one", "src_color", "one_minus_src_color", "dst_color", "one_minus_dst_color",
                 "src_alpha", "one_minus_src_alpha", "dst_alpha", "one_minus_dst_alpha",
                 "constant_color", "one_minus_constant_color", "constant_alpha", "one_minus_constant_alpha",
                 "src_alpha_saturate")
STENCIL_FUNCS = DEPTH_FUNCS          # glStencilFunc takes the depth test's comparisons
STENCIL_OPS = ("keep", "zero", "replace", "incr", "incr_wrap", "decr", "decr_wrap", "invert")
LOGIC_OPS = ("clear", "and", "and_reverse", "copy", "and_inverted", "noop", "xor", "or", "nor", "equiv",
             "invert", "or_reverse", "copy_inverted", "or_inverted", "nand", "set")   # glLogicOp, GL's order
BLEND_EQUATIONS = ("add", "subtract", "reverse_subtract", "min", "max")
MAX_POINT_SIZE = 255.0      # GL_POINT_SIZE_RANGE's top, as llvmpipe reports it
MAX_LINE_WIDTH = 255.0      # GL_ALIASED_LINE_WIDTH_RANGE's top
MAX_CLIP_DISTANCES = 8      # GL_MAX_CLIP_DISTANCES
MAX_VIEWPORT_DIMS = 16384   # GL_MAX_VIEWPORT_DIMS
VIEWPORT_BOUNDS = (-32768, 32767)   # GL_VIEWPORT_BOUNDS_RANGE
POLYGON_MODES = ("fill", "line", "point")   # GL_FILL (the default), GL_LINE, GL_POINT
PROVOKING_VERTICES = ("last", "first")   # GL_LAST_VERTEX_CONVENTION (the default), GL_FIRST_VERTEX_CONVENTION
MAX_INDEX = 2**32 - 1       # glPrimitiveRestartIndex takes a GLuint
MAX_DRAW_BUFFERS = 8        # GL_MAX_DRAW_BUFFERS as llvmpipe reports it
MAX_SAMPLE_MASK = 2**32 - 1  # one 32-bit word of glSampleMaski (GL_MAX_SAMPLE_MASK_WORDS = 1 on llvmpipe)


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
class Stencil:
    """glStencilFuncSeparate, glStencilOpSeparate and glStencilMaskSeparate for one face.

    The test passes where ``(ref & value_mask) func (stencil & value_mask)``;
    then ``sfail`` applies where it fails, ``dpfail`` where it passes and the
    depth test fails, ``dppass`` where both pass; ``write_mask`` picks the
    bits the operations may change. ``ref`` is clamped to the stencil
    buffer's range (0..255) when tested, as GL clamps it.
    """

    func: str = "always"
    ref: int = 0
    value_mask: int = 0xFF
    sfail: str = "keep"
    dpfail: str = "keep"
    dppass: str = "keep"
    write_mask: int = 0xFF

    def __post_init__(self) -> None:
        if self.func not in STENCIL_FUNCS:
            raise InputError(f"stencil func must be one of {', '.join(STENCIL_FUNCS)}, got {shown(self.func)}")
        for name in ("sfail", "dpfail", "dppass"):
            if getattr(self, name) not in STENCIL_OPS:
                raise InputError(f"stencil {name} must be one of {', '.join(STENCIL_OPS)}, "
                                 f"got {shown(getattr(self, name))}")
        if not is_integer(self.ref):
            raise InputError(f"stencil ref must be a whole number, got {shown(self.ref)}")
        for name in ("value_mask", "write_mask"):
            value = getattr(self, name)
            if not (is_integer(value) and 0 <= value <= 0xFFFFFFFF):
                raise InputError(f"stencil {name} must be a whole number in [0, 0xFFFFFFFF], got {shown(value)}")
        for name in ("ref", "value_mask", "write_mask"):
            object.__setattr__(self, name, int(getattr(self, name)))


@dataclass(frozen=True)
class RenderState:
    """Depth test, culling, blending, masks, viewport and depth range of one draw.

    ``depth_test=None`` turns the depth test off (and with it depth writes,
    as in GL); ``cull="none"`` draws both faces. ``viewport`` is
    (x, y, width, height) in pixels, the whole framebuffer when None.
    ``point_size`` is glPointSize, in pixels; with ``program_point_size``
    (GL_PROGRAM_POINT_SIZE) the vertex shader's gl_PointSize is used instead.
    ``line_width`` is glLineWidth, rounded to whole pixels as for aliased lines (multisampled: as given).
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

    The per-fragment operations, each off by default and free when off:
    ``scissor`` (x, y, width, height) is the GL_SCISSOR_TEST box (None: off);
    ``stencil`` turns on GL_STENCIL_TEST with a :class:`Stencil` for both faces,
    ``stencil_back`` (if given) for back faces; ``polygon_offset`` (factor,
    units) is glPolygonOffset's arguments with GL_POLYGON_OFFSET_FILL enabled, and
    ``polygon_offset_modes`` names the polygon modes whose enable is on
    (GL_POLYGON_OFFSET_FILL, _LINE, _POINT: ``("fill", "line", "point")``;
    default fill alone): a triangle is offset where its ``polygon_mode`` is one of them;
    ``depth_clamp`` is GL_DEPTH_CLAMP (no near and far clipping, depth clamped
    to the depth range); ``blend_color`` is glBlendColor (unclamped: an 8-bit
    target clamps it, a float one blends it as given); ``logic_op`` turns on
    GL_COLOR_LOGIC_OP with glLogicOp's operation (it replaces blending);
    ``framebuffer_srgb`` is GL_FRAMEBUFFER_SRGB (sRGB encoding on write to
    srgb8_alpha8 attachments).

    With several colour attachments: ``draw_buffers`` is glDrawBuffers, the
    colour attachment each fragment output location (draw buffer) i writes
    (None: GL_NONE; default: location i to attachment i, as moderngl binds
    them); ``color_masks`` and ``blends`` are glColorMaski and
    glEnablei/glBlendFunci per draw buffer, in place of ``color_mask`` and
    ``blend`` where given.

    Into a multisampled framebuffer (``Framebuffer(..., samples=4)``):
    ``multisample`` is GL_MULTISAMPLE (on by default; off, every sample of a
    pixel takes the pixel centre's coverage); ``sample_coverage`` (value,
    invert) turns on GL_SAMPLE_COVERAGE with glSampleCoverage's arguments;
    ``alpha_to_coverage`` and ``alpha_to_one`` are GL_SAMPLE_ALPHA_TO_COVERAGE
    and GL_SAMPLE_ALPHA_TO_ONE; ``sample_mask`` turns on GL_SAMPLE_MASK with
    glSampleMaski(0, mask); ``min_sample_shading`` turns on GL_SAMPLE_SHADING
    with glMinSampleShading's value (the shader runs once per sample where
    value x 4 > 1). They act on multisampled framebuffers only.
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
    scissor: tuple[int, int, int, int] | None = None
    stencil: Stencil | None = None
    stencil_back: Stencil | None = None
    polygon_offset: tuple[float, float] | None = None
    polygon_offset_modes: tuple[str, ...] = ("fill",)
    depth_clamp: bool = False
    blend_color: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    logic_op: str | None = None
    framebuffer_srgb: bool = False
    draw_buffers: tuple[int | None, ...] | None = None
    color_masks: tuple[tuple[bool, bool, bool, bool], ...] | None = None
    blends: tuple[Blend | None, ...] | None = None
    multisample: bool = True
    sample_coverage: tuple[float, bool] | None = None
    alpha_to_coverage: bool = False
    alpha_to_one: bool = False
    sample_mask: int | None = None
    min_sample_shading: float | None = None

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
                is_integer(i) and 0 <= i < MAX_CLIP_DISTANCES for i in self.clip_distances)
                and len(set(self.clip_distances)) == len(self.clip_distances)):
            raise InputError(f"clip_distances must be distinct plane numbers in [0, {MAX_CLIP_DISTANCES}) "
                             f"(GL_CLIP_DISTANCE0...), got {shown(self.clip_distances)}")
        object.__setattr__(self, "clip_distances", tuple(int(i) for i in self.clip_distances))
        if self.provoking_vertex not in PROVOKING_VERTICES:
            raise InputError(f"provoking_vertex must be one of {', '.join(PROVOKING_VERTICES)}, "
                             f"got {shown(self.provoking_vertex)}")
        if self.primitive_restart is not None and not (is_integer(self.primitive_restart)
                                                       and 0 <= self.primitive_restart <= MAX_INDEX):
            raise InputError(f"primitive_restart must be None or an index in [0, {MAX_INDEX}] "
                             f"(glPrimitiveRestartIndex), got {shown(self.primitive_restart)}")
        _check_bool("primitive_restart_fixed_index", self.primitive_restart_fixed_index)
        if self.polygon_mode not in POLYGON_MODES:
            raise InputError(f"polygon_mode must be one of {', '.join(POLYGON_MODES)}, got {shown(self.polygon_mode)}")
        if self.polygon_mode == "point" and self.program_point_size:
            raise InputError("polygon_mode 'point' takes its size from point_size; with program_point_size "
                             "(gl_PointSize) it is not modelled")
        self._check_per_fragment()

    def _check_per_fragment(self) -> None:
        """The per-fragment operations' fields (see the class docstring)."""
        if self.scissor is not None:
            if not (isinstance(self.scissor, (tuple, list)) and len(self.scissor) == 4
                    and all(is_integer(v) for v in self.scissor)):
                raise InputError(f"scissor must be None or (x, y, width, height), four whole numbers, "
                                 f"got {shown(self.scissor)}")
            if self.scissor[2] < 0 or self.scissor[3] < 0:
                raise InputError(f"scissor width and height must be >= 0 (GL_INVALID_VALUE), got {shown(self.scissor)}")
            object.__setattr__(self, "scissor", tuple(int(v) for v in self.scissor))
        for name in ("stencil", "stencil_back"):
            value = getattr(self, name)
            if value is not None and not isinstance(value, Stencil):
                raise InputTypeError(f"{name} must be None or a Stencil, got {shown(value)}")
        if self.stencil is None and self.stencil_back is not None:
            raise InputError("stencil_back needs stencil (the stencil test is on when stencil is given)")
        if self.polygon_offset is not None:
            if not (isinstance(self.polygon_offset, (tuple, list)) and len(self.polygon_offset) == 2
                    and all(_is_number(v) and np.isfinite(v) for v in self.polygon_offset)):
                raise InputError(f"polygon_offset must be None or (factor, units), two finite numbers, "
                                 f"got {shown(self.polygon_offset)}")
            object.__setattr__(self, "polygon_offset", tuple(float(v) for v in self.polygon_offset))
        modes = self.polygon_offset_modes
        if not (isinstance(modes, (tuple, list)) and all(isinstance(m, str) and m in POLYGON_MODES for m in modes)
                and len(set(modes)) == len(modes)):
            raise InputError(f"polygon_offset_modes must be distinct polygon modes of {', '.join(POLYGON_MODES)} "
                             f"(GL_POLYGON_OFFSET_FILL, _LINE, _POINT), got {shown(modes)}")
        if self.polygon_offset is None and tuple(modes) != ("fill",):
            raise InputError(f"polygon_offset_modes {shown(modes)} needs polygon_offset (factor, units)")
        object.__setattr__(self, "polygon_offset_modes", tuple(modes))
        _check_bool("depth_clamp", self.depth_clamp)
        if not (isinstance(self.blend_color, (tuple, list)) and len(self.blend_color) == 4
                and all(_is_number(v) and np.isfinite(v) for v in self.blend_color)):
            raise InputError(f"blend_color must be 4 finite numbers (red, green, blue, alpha), "
                             f"got {shown(self.blend_color)}")
        # Kept as given: GL 3.0 on clamps the constant when it blends into a fixed-point target (llvmpipe
        # converts it to the target's 8 bits), not when it is set; a float target takes it unclamped.
        object.__setattr__(self, "blend_color", tuple(float(v) for v in self.blend_color))
        if self.logic_op is not None and self.logic_op not in LOGIC_OPS:
            raise InputError(f"logic_op must be None or one of {', '.join(LOGIC_OPS)}, got {shown(self.logic_op)}")
        _check_bool("framebuffer_srgb", self.framebuffer_srgb)
        self._check_draw_buffers()
        self._check_multisample()

    def _check_multisample(self) -> None:
        """multisample, sample_coverage, alpha_to_coverage, alpha_to_one and sample_mask."""
        for name in ("multisample", "alpha_to_coverage", "alpha_to_one"):
            _check_bool(name, getattr(self, name))
        if self.sample_coverage is not None:
            c = self.sample_coverage
            if not (isinstance(c, (tuple, list)) and len(c) == 2 and _is_number(c[0]) and np.isfinite(c[0])
                    and isinstance(c[1], (bool, np.bool_))):
                raise InputError(f"sample_coverage must be None or (value, invert), a finite number and a "
                                 f"boolean (glSampleCoverage), got {shown(c)}")
            # glSampleCoverage clamps the value to [0, 1].
            object.__setattr__(self, "sample_coverage", (min(max(float(c[0]), 0.0), 1.0), bool(c[1])))
        if self.min_sample_shading is not None:
            if not (_is_number(self.min_sample_shading) and np.isfinite(self.min_sample_shading)):
                raise InputError(f"min_sample_shading must be None or a finite number (glMinSampleShading), "
                                 f"got {shown(self.min_sample_shading)}")
            # glMinSampleShading clamps the value to [0, 1].
            object.__setattr__(self, "min_sample_shading", min(max(float(self.min_sample_shading), 0.0), 1.0))
        if self.sample_mask is not None and not (is_integer(self.sample_mask)
                                                 and 0 <= self.sample_mask <= MAX_SAMPLE_MASK):
            raise InputError(f"sample_mask must be None or a whole number in [0, {MAX_SAMPLE_MASK}] "
                             f"(glSampleMaski's mask, GL_MAX_SAMPLE_MASK_WORDS = 1), got {shown(self.sample_mask)}")

    def _check_draw_buffers(self) -> None:
        """draw_buffers, color_masks and blends: one entry per colour attachment, each checked."""
        if self.draw_buffers is not None:
            if not (isinstance(self.draw_buffers, (tuple, list)) and 1 <= len(self.draw_buffers) <= MAX_DRAW_BUFFERS
                    and all(b is None or (is_integer(b) and 0 <= b < MAX_DRAW_BUFFERS) for b in self.draw_buffers)):
                raise InputError(f"draw_buffers must be 1 to {MAX_DRAW_BUFFERS} colour attachments in "
                                 f"[0, {MAX_DRAW_BUFFERS}) or None (GL_NONE), got {shown(self.draw_buffers)}")
            used = [b for b in self.draw_buffers if b is not None]
            if len(set(used)) != len(used):
                raise InputError(f"draw_buffers may name each attachment once (GL_INVALID_OPERATION), "
                                 f"got {shown(self.draw_buffers)}")
            object.__setattr__(self, "draw_buffers", tuple(None if b is None else int(b) for b in self.draw_buffers))
        if self.color_masks is not None:
            if not (isinstance(self.color_masks, (tuple, list)) and 1 <= len(self.color_masks) <= MAX_DRAW_BUFFERS
                    and all(isinstance(m, (tuple, list)) and len(m) == 4
                            and all(isinstance(c, (bool, np.bool_)) for c in m) for m in self.color_masks)):
                raise InputError(f"color_masks must be one colour mask (4 booleans) per attachment, "
                                 f"got {shown(self.color_masks)}")
            object.__setattr__(self, "color_masks", tuple(tuple(bool(c) for c in m) for m in self.color_masks))
        if self.blends is not None:
            if not (isinstance(self.blends, (tuple, list)) and 1 <= len(self.blends) <= MAX_DRAW_BUFFERS
                    and all(b is None or isinstance(b, Blend) for b in self.blends)):
                raise InputError(f"blends must be a Blend or None (blending off) per attachment, got {shown(self.blends)}")
            object.__setattr__(self, "blends", tuple(self.blends))

    @property
    def back_stencil(self) -> Stencil | None:
        """The stencil state of back faces: ``stencil_back``, else ``stencil``."""
        return self.stencil_back if self.stencil_back is not None else self.stencil

    def draw_buffer(self, location: int, attachments: int) -> int | None:
        """The colour attachment (of ``attachments``) that output location ``location`` writes (None: none)."""
        if self.draw_buffers is None:
            return location if location < attachments else None
        return self.draw_buffers[location] if location < len(self.draw_buffers) else None

    def buffer_color_mask(self, location: int) -> tuple[bool, bool, bool, bool]:
        """The colour mask of draw buffer ``location``: its glColorMaski, else ``color_mask``."""
        if self.color_masks is not None and location < len(self.color_masks):
            return self.color_masks[location]
        return self.color_mask

    def buffer_blend(self, location: int) -> Blend | None:
        """The blend state of draw buffer ``location``: its glBlendFunci, else ``blend``."""
        if self.blends is not None:
            return self.blends[location] if location < len(self.blends) else None
        return self.blend


def _viewport(viewport: object) -> tuple[int, int, int, int]:
    """glViewport's arguments, whole numbers, clamped as GL clamps them: width and height to
    [0, GL_MAX_VIEWPORT_DIMS], x and y to GL_VIEWPORT_BOUNDS_RANGE (llvmpipe's values)."""
    if not (isinstance(viewport, (tuple, list)) and len(viewport) == 4 and all(is_integer(v) for v in viewport)):
        raise InputError(f"viewport must be (x, y, width, height), four whole numbers, got {shown(viewport)}")
    x, y, w, h = (int(v) for v in viewport)
    if w < 0 or h < 0:
        raise InputError(f"viewport width and height must be >= 0 (GL_INVALID_VALUE), got {shown(viewport)}")
    lo, hi = VIEWPORT_BOUNDS
    return (min(max(x, lo), hi), min(max(y, lo), hi), min(w, MAX_VIEWPORT_DIMS), min(h, MAX_VIEWPORT_DIMS))


def _check_bool(name: str, value: object) -> None:
    if not isinstance(value, (bool, np.bool_)):
        raise InputTypeError(f"{name} must be True or False, got {shown(value)}")


def _is_number(value: object) -> bool:
    """A real number (NumPy scalars included), not a bool."""
    return isinstance(value, Real) and not isinstance(value, (bool, np.bool_))
