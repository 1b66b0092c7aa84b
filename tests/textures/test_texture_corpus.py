"""The texture corpus (tests/textures/texture_corpus.py): every textured draw by us and by llvmpipe.

Both draw a 4x4 grid of quads (w from 0.5 to 2, so that the perspective
divide bends the coordinates) into a 48x40 RGBA32F target cleared to a
sentinel: the same pixels must be written with the same values, bit for
bit unless the case says otherwise.
"""

from __future__ import annotations

import warnings
import zlib

import numpy as np
import pytest

from pipeline import Framebuffer, Program, RenderState, draw
from pipeline.glsl.executor import derivatives, images
from pipeline.reference.draw import reference_draw
from pipeline.textures.texture import IncompleteTextureWarning
from tests.textures.texture_corpus import VERTEX, corpus

pytestmark = pytest.mark.usefixtures("pipeline_engine")   # every test on both engines

CASES = corpus()
SIZE = (48, 40)
SENTINEL = -1234.5
GRID = 5


def grid(rng: np.random.Generator, scale: float) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """A GRID x GRID mesh over the viewport; ``coord`` an affine map of the screen plus noise."""
    gx, gy = np.meshgrid(np.linspace(-1, 1, GRID), np.linspace(-1, 1, GRID))
    n = gx.size
    w = rng.uniform(0.5, 2.0, n)
    position = np.stack([gx.ravel() * w, gy.ravel() * w, np.zeros(n), w], axis=1).astype(np.float32)
    offset = rng.uniform(-1, 1, 4) * scale
    linear = rng.uniform(-1, 1, (4, 2)) * scale
    coord = offset + np.stack([gx.ravel(), gy.ravel()], axis=1) @ linear.T + rng.normal(0, 0.05 * scale, (n, 4))
    cells = [(r * GRID + c, r * GRID + c + 1, (r + 1) * GRID + c + 1, (r + 1) * GRID + c)
             for r in range(GRID - 1) for c in range(GRID - 1)]
    indices = np.array([[a, b, c, a, c, d] for a, b, c, d in cells], np.uint32).ravel()
    return {"position": position, "coord_in": coord.astype(np.float32)}, indices


def both_images(case) -> tuple[np.ndarray, np.ndarray]:
    """(ours, llvmpipe's) RGBA32F images of the case's draw."""
    rng = np.random.default_rng(zlib.crc32(case.id.encode()))
    program = Program(VERTEX, case.fragment)
    attributes, indices = grid(rng, case.scale)
    uniforms = case.make_uniforms()
    state = RenderState(depth_test=None, cull="none")
    with warnings.catch_warnings():       # the corpus's incomplete texture is meant: test_textures checks the warning
        warnings.simplefilter("ignore", IncompleteTextureWarning)
        trace = draw(Framebuffer(*SIZE), program, attributes, uniforms, indices, state=state, trace=True)
    ours = np.full((SIZE[1], SIZE[0], 4), SENTINEL, np.float32)      # the shader's float colour, as written
    for shaded, passed in zip(trace.shaded_fragments, trace.depth_passed):
        f, written = shaded.fragments, passed[shaded.source]
        ours[f.y[written], f.x[written]] = shaded.color[written]
    ref = reference_draw(SIZE, program, attributes, uniforms, indices, "triangles", state,
                         clear_color=(SENTINEL,) * 4, float_color=True).color
    return ours, ref


def _marked(case):
    marks = [pytest.mark.xfail(strict=True, reason=case.known)] if case.known else []
    return pytest.param(case, id=case.id, marks=marks)


@pytest.mark.parametrize("case", [_marked(c) for c in CASES])
def test_textured_draw_matches_llvmpipe(case):
    check(case)


# Cases of llvmpipe's 8-bit path (8-bit formats under repeat and clamp_to_edge): every target, both
# filters, sizes a power of two and not, offsets, mipmaps.
EIGHT_BIT = ("wrap-repeat-linear-13x7-rgba8", "wrap-clamp_to_edge-linear-16x8-rgba8", "wrap-clamp_to_edge-linear-13x7-rgba8",
             "wrap-repeat-nearest-16x8-rgba8", "filter-rg8-linear_mipmap_linear", "function-offset-rgba8",
             "1d-rgba8-linear", "3d-lod-offset", "3d-rgba8-clamp-npot", "array-rgba8-linear", "cube-rgba8-linear")


@pytest.mark.parametrize("case", [c for c in CASES if c.id in EIGHT_BIT], ids=lambda c: c.id)
def test_the_8_bit_path_without_its_block_tables(case, monkeypatch):
    """Textures too big for 2x2 block tables read their four texels one by one: the same images."""
    from pipeline.textures import sampling

    monkeypatch.setattr(sampling, "BLOCK_TEXELS", 0)
    check(case)


def test_every_8_bit_case_named_exists():
    assert set(EIGHT_BIT) <= {c.id for c in CASES}


def check(case) -> None:
    """Our image of the case against llvmpipe's, as the case says: bit for bit, or within its limits."""
    ours, ref = both_images(case)
    written_ours, written_ref = np.any(ours != SENTINEL, -1), np.any(ref != SENTINEL, -1)
    assert (written_ours == written_ref).all(), f"{(written_ours != written_ref).sum()} pixels written by one only"
    assert written_ref.sum() > 0.9 * SIZE[0] * SIZE[1]
    a, b = ours[written_ref], ref[written_ref]
    same = (a == b) | (np.isnan(a) & np.isnan(b))
    differing = ~same.all(1)
    assert differing.mean() <= case.share, f"{differing.sum()} of {len(a)} pixels differ"
    if case.tolerance == 0:
        bad = ~same.all(1)
        assert not bad.any(), (f"{bad.sum()} of {len(a)} pixels differ; first: ours {a[bad][0]} "
                               f"llvmpipe {b[bad][0]}")
    else:
        diff = np.abs(a - b).max(1)
        assert (diff <= case.tolerance).all(), f"largest difference {diff.max()} > {case.tolerance}"


def test_corpus_exercises_every_implemented_instruction():
    """Each image and derivative instruction the executor implements is run by some case."""
    used: set[str] = set()
    for case in CASES:
        program = Program(VERTEX, case.fragment)
        used |= {inst.name for fn in program.fragment.module.functions.values()
                 for block in fn.blocks.values() for inst in block.body}
    implemented = set(images.HANDLERS) | set(derivatives.HANDLERS)
    missing = implemented - used
    assert not missing, f"implemented but exercised by no case: {sorted(missing)}"


def test_corpus_covers_every_sampler_state():
    """Every filter, wrap mode, format, target, compare function and swizzle source appears in some case's
    texture (a swizzle source in a place of its own does not count)."""
    from pipeline.textures.texture import COMPARE_FUNCS, FORMATS, MIN_FILTERS, SWIZZLES, TARGETS, WRAPS

    seen: dict[str, set] = {"min": set(), "mag": set(), "wrap": set(), "format": set(), "target": set(),
                            "compare": set(), "mipmaps": set(), "swizzle": set()}
    for tex in (t for case in CASES for t in case.textures()):
        seen["swizzle"].update(source for c, source in enumerate(tex.swizzle) if source != SWIZZLES[c])
        seen["min"].add(tex.min_filter)
        seen["mag"].add(tex.mag_filter)
        seen["wrap"].update(tex.wrap)
        seen["format"].add(tex.format)
        seen["target"].add(tex.target)
        if tex.compare_mode != "none":
            seen["compare"].add(tex.compare_func)
        seen["mipmaps"].add("generated" if tex.generated else "given" if tex.levels > 1 else "none")
    assert seen["min"] == set(MIN_FILTERS) and seen["mag"] == {"nearest", "linear"}
    assert seen["wrap"] == set(WRAPS) and seen["format"] == set(FORMATS) and seen["target"] == set(TARGETS)
    assert seen["compare"] == set(COMPARE_FUNCS) and seen["mipmaps"] == {"generated", "given", "none"}
    assert seen["swizzle"] == set(SWIZZLES)
