"""The README's table of bundled shaders says what each one reads, writes and takes, as glslang sees it."""

from pathlib import Path

import pytest

from pipeline.data import bundled, shader_path
from pipeline.glsl import compile_shader

README = (Path(__file__).resolve().parents[2] / "README.md").read_text()


def table_row(name: str) -> str:
    """The row the README must hold for one bundled shader: description, inputs, outputs, uniforms."""
    stage = {".vert": "vertex", ".geom": "geometry"}.get(Path(name).suffix, "fragment")
    shader = compile_shader(shader_path(name), stage)
    i = shader.interface

    def names(slots, sort=False):
        items = [(n, s) for n, s in slots.items() if not s.builtin]
        items = sorted(items) if sort else items
        return ", ".join(f"`{s.glsl_type} {n}`" for n, s in items) or "-"

    description = next(line for line in shader_path(name).read_text().splitlines() if line.startswith("//"))[3:]
    return f"| `{name}` | {description} | {names(i.inputs)} | {names(i.outputs)} | {names(i.uniforms, sort=True)} |"


@pytest.mark.parametrize("name", bundled("shaders"))
def test_readme_lists_the_shader_as_it_is(name):
    assert table_row(name) in README, f"README's row for {name} should read:\n{table_row(name)}"
