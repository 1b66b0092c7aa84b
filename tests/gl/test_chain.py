"""What a draw reports of its chain, as a user reads it (``trace.chain``, ``print(chain)``): the stages in GL's
order, the engine of its stages and shaders and why, and that the stages it calls compiled are the compiled
twins (their pictures are the same bits either way, so only the report can be wrong)."""

import numpy as np
import pytest

from pipeline.gl import compiled
from pipeline.gl.chain import build_chain
from pipeline.gl.draw import draw
from pipeline.gl.framebuffer import Framebuffer
from pipeline.gl.program import Program
from pipeline.gl.state import RenderState

VS = "in vec4 pos;\nvoid main() { gl_Position = pos; }"
FS = "out vec4 c;\nvoid main() { c = vec4(1.0); }"
TRIANGLE = {"pos": np.array([[-1, -1, 0, 1], [1, -1, 0, 1], [0, 1, 0, 1]], np.float32)}


@pytest.fixture(scope="module")
def program():
    return Program(VS, FS)


def test_polygon_mode_lines_run_in_gls_order(program):
    """GL 4.6 14.6.4-14.6.5: culling, then polygon offset of the polygon's depth, then the polygon drawn as its
    edges (lines, set up as lines), then the per-fragment order of a shader that neither discards nor writes depth."""
    state = RenderState(polygon_mode="line", polygon_offset=(1.0, 1.0), polygon_offset_modes=("line",))
    chain = build_chain("triangles", state, program, "numpy")
    assert str(chain) == ("clip -> ndc -> viewport -> cull -> polygon offset -> polygon mode -> line setup -> "
                          "rasterise -> interpolate -> depth test -> fragment shader -> blend + write")


def test_a_draw_reports_its_engines_and_why(program, monkeypatch):
    monkeypatch.delenv("PIPELINE_SHADER_ENGINE", raising=False)
    monkeypatch.delenv("PIPELINE_ENGINE", raising=False)
    fb = Framebuffer(8, 8)
    chain = draw(fb, program, TRIANGLE, engine="numpy").chain
    assert (chain.engine, chain.engine_reason) == ("numpy", "asked for (engine=numpy)")
    assert (chain.shader_engine, chain.shader_engine_reason) == ("numpy", "the draw runs on the NumPy engine")
    chain = draw(fb, program, TRIANGLE, trace=True).chain
    assert (chain.engine, chain.engine_reason) == ("numpy", "a traced draw runs the reference stages")
    assert (chain.shader_engine, chain.shader_engine_reason) == ("numpy", "a traced draw runs the shader executor")
    if not compiled.available():
        pytest.skip("Numba is not installed")
    monkeypatch.setenv("PIPELINE_SHADER_ENGINE", "numpy")
    chain = draw(fb, program, TRIANGLE, engine="compiled").chain
    assert (chain.engine, chain.engine_reason) == ("compiled", "asked for (engine=compiled)")
    assert (chain.shader_engine, chain.shader_engine_reason) == ("numpy", "asked for (PIPELINE_SHADER_ENGINE=numpy)")


@pytest.mark.parametrize("mode", ["points", "lines", "triangles"])
def test_the_stages_a_chain_calls_compiled_are_the_compiled_twins(mode, program):
    if not compiled.available():
        pytest.skip("Numba is not installed")
    for engine, package in (("compiled", "pipeline.gl.compiled."), ("numpy", "pipeline.gl.stages.")):
        chain = build_chain(mode, RenderState(), program, engine)
        assert chain.engine == engine
        assert ("(compiled)" in str(chain)) == (engine == "compiled")
        wrong = [name for name, f in chain.ops._asdict().items() if not f.__module__.startswith(package)]
        assert not wrong, f"{engine} chain runs {wrong} of another engine"
