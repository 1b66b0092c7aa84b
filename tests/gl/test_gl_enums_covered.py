"""GL 3.3 core's per-fragment operations and framebuffer enums: which this pipeline models, by which value,
and which it leaves out (each also in the README's list, with the reason).

A covered enum names the RenderState / Framebuffer value that stands for it; the test checks the value exists
(so a renamed or dropped one fails here) and that a test of the per-fragment files draws it.
"""

from pathlib import Path

from pipeline.gl.framebuffer import COLOR_FORMATS, DEPTH_FORMATS, LayeredImage, TextureImage
from pipeline.gl.pixels import BLIT_FILTERS, BLIT_MASKS, READ_FORMATS, READ_TYPES, blit, read_pixels
from pipeline.gl.state import (
    BLEND_EQUATIONS,
    BLEND_FACTORS,
    DEPTH_FUNCS,
    LOGIC_OPS,
    POLYGON_MODES,
    STENCIL_OPS,
    RenderState,
)

# GL enum -> what stands for it here, "kind:value" (GL_ZERO and GL_INVERT stand for two each, "a|b").
COVERED = {
    "GL_SCISSOR_TEST": "field:scissor", "GL_STENCIL_TEST": "field:stencil", "GL_DEPTH_TEST": "field:depth_test",
    "GL_BLEND": "field:blend", "GL_COLOR_LOGIC_OP": "field:logic_op", "GL_POLYGON_OFFSET_FILL": "field:polygon_offset|polygon_offset_mode:fill",
    "GL_POLYGON_OFFSET_LINE": "polygon_offset_mode:line", "GL_POLYGON_OFFSET_POINT": "polygon_offset_mode:point",
    "GL_DEPTH_CLAMP": "field:depth_clamp", "GL_FRAMEBUFFER_SRGB": "field:framebuffer_srgb",
    "GL_BLEND_COLOR": "field:blend_color", "GL_DRAW_BUFFER0": "field:draw_buffers",
    **{f"GL_{n.upper()}": f"depth_func:{n}" for n in DEPTH_FUNCS},
    **{f"GL_{n.upper()}": f"stencil_op:{n}" for n in STENCIL_OPS if n not in ("zero", "invert")},
    **{f"GL_{n.upper()}": f"blend_factor:{n}" for n in BLEND_FACTORS if n not in ("zero", "one")},
    "GL_ZERO": "blend_factor:zero|stencil_op:zero", "GL_ONE": "blend_factor:one",
    "GL_FUNC_ADD": "equation:add", "GL_FUNC_SUBTRACT": "equation:subtract",
    "GL_FUNC_REVERSE_SUBTRACT": "equation:reverse_subtract", "GL_MIN": "equation:min", "GL_MAX": "equation:max",
    **{f"GL_{n.upper()}": f"logic_op:{n}" for n in LOGIC_OPS if n not in ("and", "or", "xor", "invert")},
    "GL_AND": "logic_op:and", "GL_OR": "logic_op:or", "GL_XOR": "logic_op:xor", "GL_INVERT": "logic_op:invert|stencil_op:invert",
    "GL_DEPTH_COMPONENT16": "depth:depth16", "GL_DEPTH_COMPONENT24": "depth:depth24",
    "GL_DEPTH_COMPONENT32F": "depth:depth32f", "GL_DEPTH24_STENCIL8": "depth:depth24_stencil8",
    "GL_DEPTH32F_STENCIL8": "depth:depth32f_stencil8",
    **{f"GL_{n.upper()}": f"color:{n}" for n in COLOR_FORMATS},
    # glFramebufferTexture2D's level (and cube face) and glFramebufferTextureLayer's layer: a TextureImage's.
    "GL_FRAMEBUFFER_ATTACHMENT_TEXTURE_LEVEL": "texture_image:level",
    "GL_FRAMEBUFFER_ATTACHMENT_TEXTURE_CUBE_MAP_FACE": "texture_image:layer",
    "GL_FRAMEBUFFER_ATTACHMENT_TEXTURE_LAYER": "texture_image:layer",
    # glFramebufferTexture of a whole array, cube map or 3D texture level: a LayeredImage's.
    "GL_FRAMEBUFFER_ATTACHMENT_LAYERED": "layered_image:level",
    "GL_MULTISAMPLE": "field:multisample", "GL_SAMPLE_ALPHA_TO_COVERAGE": "field:alpha_to_coverage",
    "GL_SAMPLE_ALPHA_TO_ONE": "field:alpha_to_one", "GL_SAMPLE_COVERAGE": "field:sample_coverage",
    "GL_SAMPLE_MASK": "field:sample_mask", "GL_SAMPLE_SHADING": "field:min_sample_shading",
    "GL_READ_FRAMEBUFFER": "function:blit", "GL_DRAW_FRAMEBUFFER": "function:blit",
    **{f"GL_{n.upper()}_BUFFER_BIT": f"blit_mask:{n}" for n in BLIT_MASKS},
    **{f"GL_{n.upper()}": f"blit_filter:{n}" for n in BLIT_FILTERS},
    **{f"GL_{n.upper()}": f"read_format:{n}" for n in READ_FORMATS},
    **{f"GL_{n.upper()}": f"read_type:{n}" for n in READ_TYPES},
}
LEFT_OUT = {
    "GL_DITHER": "llvmpipe does not dither: nothing to model",
}
KINDS = {"depth_func": DEPTH_FUNCS, "polygon_offset_mode": POLYGON_MODES, "stencil_op": STENCIL_OPS, "blend_factor": BLEND_FACTORS,
         "equation": BLEND_EQUATIONS, "logic_op": LOGIC_OPS, "depth": tuple(DEPTH_FORMATS),
         "color": tuple(COLOR_FORMATS), "texture_image": ("level", "layer"),
         "layered_image": ("level",), "blit_mask": BLIT_MASKS,
         "blit_filter": BLIT_FILTERS, "read_format": tuple(READ_FORMATS), "read_type": tuple(READ_TYPES)}
FUNCTIONS = {"blit": blit, "read_pixels": read_pixels}      # glBlitFramebuffer, glReadPixels
TESTS = [Path(__file__).parent / name for name in ("test_per_fragment_state.py", "test_color_attachments.py",
                                                   "test_render_to_texture.py", "test_multisample.py",
                                                   "test_layered.py")]


def meanings():
    """(enum, kind, value) of every covered enum's every meaning."""
    return [(enum, *m.split(":")) for enum, what in COVERED.items() for m in what.split("|")]


def test_every_covered_enum_stands_for_a_value_that_exists():
    fields = set(RenderState.__dataclass_fields__)
    for enum, kind, value in meanings():
        assert (value in fields) if kind == "field" else (value in FUNCTIONS) if kind == "function" \
            else (value in KINDS[kind]), enum
    assert set(KINDS["texture_image"]) < set(TextureImage.__dataclass_fields__)
    assert set(KINDS["layered_image"]) < set(LayeredImage.__dataclass_fields__)


def test_every_value_of_every_kind_is_some_gl_enum():
    named = {(kind, value) for _, kind, value in meanings()}
    for kind, values in KINDS.items():
        assert {(kind, v) for v in values} <= named, kind


def test_the_covered_fields_are_drawn_by_the_per_fragment_tests():
    text = "".join(t.read_text() for t in TESTS)
    for enum, kind, value in meanings():
        if kind == "field":
            assert f"{value}=" in text, f"{enum}: no test sets {value}"
        elif kind == "polygon_offset_mode":
            assert "polygon_offset_modes=(" in text and "polygon_mode" in text, f"{enum}: no test enables it"
        elif kind == "function":
            assert f"{value}(" in text, f"{enum}: no test calls {value}"
        elif kind in ("blit_mask", "blit_filter", "read_format", "read_type"):
            assert f'"{value}"' in text, f"{enum}: no test uses {value!r}"


def test_what_is_left_out_is_in_the_readme():
    readme = (Path(__file__).parents[2] / "README.md").read_text()
    for enum in LEFT_OUT:
        assert enum.removeprefix("GL_").lower() in readme.lower(), enum
    assert not set(COVERED) & set(LEFT_OUT)
