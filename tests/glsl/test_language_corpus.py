"""The language corpus (tests/glsl/language_corpus.py): every program drawn whole by us and by llvmpipe.

Both draw the same mesh of 24 triangles (shared vertices, w from 0.5 to 2
so that perspective-correct and noperspective interpolation differ) into a
32x24 RGBA32F target cleared to a sentinel; the pixels each wrote must be
the same pixels, with the same values: exactly, or within the case's bound
for floats.
"""

from __future__ import annotations

import zlib

import numpy as np
import pytest

from pipeline import Framebuffer, Program, RenderState, draw
from pipeline.debug.steps import check_draw
from pipeline.gl.draw import DrawCall
from pipeline.reference.draw import reference_draw
from pipeline.reference.ulp import ulp_distance
from tests.glsl.language_corpus import CHAPTERS, VERSIONS, corpus

CASES = corpus()
SIZE = (32, 24)
SENTINEL = -1234.5


def mesh(rng: np.random.Generator, mode: str) -> tuple[dict[str, np.ndarray], np.ndarray | None]:
    """A 6x4 grid of quads inside the view volume, each two triangles; random attributes per vertex.

    Inside, because clipping is tested on its own (tests/gl/test_pipeline_draw.py): llvmpipe's clipper makes
    NaN noperspective varyings on some edges that we do not copy (pipeline/gl/stages/clip.py)."""
    gx, gy = np.meshgrid(np.linspace(-0.95, 0.95, 7), np.linspace(-0.95, 0.95, 5))
    n = gx.size
    w = rng.uniform(0.5, 2.0, n)
    z = rng.uniform(-0.8, 0.8, n)
    position = np.stack([gx.ravel() * w, gy.ravel() * w, z * w, w], axis=1).astype(np.float32)
    attributes = {
        "position": position,
        "a": rng.uniform(-2, 2, (n, 4)).astype(np.float32),
        "b": rng.uniform(-2, 2, (n, 4)).astype(np.float32),
        "ia": rng.integers(-40, 40, (n, 4)).astype(np.int32),
        "ua": rng.integers(0, 2**32, (n, 4), dtype=np.uint64).astype(np.uint32),
    }
    if mode == "points":
        return attributes, None
    quads = [(r * 7 + c, r * 7 + c + 1, (r + 1) * 7 + c + 1, (r + 1) * 7 + c) for r in range(4) for c in range(6)]
    indices = np.array([[q[0], q[1], q[2], q[0], q[2], q[3]] for q in quads], np.uint32).ravel()
    return attributes, indices


def ours_image(trace) -> tuple[np.ndarray, np.ndarray]:
    """The colour each pixel's last written fragment had, and which pixels were written."""
    image = np.full((SIZE[1], SIZE[0], 4), SENTINEL, np.float32)
    for shaded, passed in zip(trace.shaded_fragments, trace.depth_passed):
        f = shaded.fragments
        keep = passed if len(passed) == len(f.x) else ~shaded.discarded
        image[f.y[keep], f.x[keep]] = shaded.color[keep]
    return image


def _marked(case):
    """Known differences from llvmpipe must still differ: strict xfail, so a stale entry fails."""
    marks = [pytest.mark.xfail(strict=True, reason=case.known)] if case.known else []
    return pytest.param(case, id=case.id, marks=marks)


@pytest.mark.parametrize("case", [_marked(c) for c in CASES])
def test_program_matches_llvmpipe(case):
    rng = np.random.default_rng(zlib.crc32(case.id.encode()))
    program = Program(case.vertex, case.fragment)
    attributes, indices = mesh(rng, case.mode)
    state = RenderState(**{"depth_test": None, "cull": "none", **case.state})
    fb = Framebuffer(*SIZE)
    trace = draw(fb, program, attributes, case.uniforms, indices, case.mode, state, trace=True)
    ours = ours_image(trace)
    ref = reference_draw(SIZE, program, attributes, case.uniforms, indices, case.mode, state,
                         clear_color=(SENTINEL,) * 4, float_color=True).color
    written_ours, written_ref = np.any(ours != SENTINEL, -1), np.any(ref != SENTINEL, -1)
    assert written_ref.sum() > 0, "llvmpipe drew nothing: the case tests nothing"
    # No undefined behaviour in the corpus itself (pipeline check), but where a case means it.
    findings = check_draw(DrawCall(program, attributes, case.uniforms, indices, case.mode, state), trace)
    assert bool(findings) == case.suspicious, [str(f) for f in findings]
    assert np.array_equal(written_ours, written_ref), (
        f"{(written_ours != written_ref).sum()} pixels written by one side only")
    a, b = ours[written_ref], ref[written_ref]
    ulps = ulp_distance(a, b)
    with np.errstate(invalid="ignore"):
        close = (ulps <= case.bound.ulp) | (np.abs(a.astype(np.float64) - b) <= case.bound.abs + case.bound.rel * np.abs(b))
    bad = np.flatnonzero(~np.all(close, axis=1))
    if len(bad):
        i = bad[0]
        pytest.fail(f"{len(bad)} of {len(a)} pixels differ (bound {case.bound}); first: ours {a[i].tolist()} "
                    f"llvmpipe {b[i].tolist()}")


def test_corpus_covers_every_chapter_and_version():
    assert {c.chapter for c in CASES} == set(CHAPTERS)
    seen = set()
    for case in CASES:
        for source in (case.vertex, case.fragment):
            first = source.split("\n", 1)[0]
            if first.startswith("#version"):
                seen.add(first.split()[1])
    assert seen == set(VERSIONS)
    assert len({c.id for c in CASES}) == len(CASES)
