"""Fuzzing ``pipeline render`` with scene files: every outcome is an image or one named error, never a traceback.

Hypothesis builds TOML documents from the schema's own models (every table, key, choice and number kind,
good values and hostile ones: NaN, 1e300, 2^64, wrong types, misspelt keys), and mutates them and the
gallery's scenes as text (cut, doubled lines, hostile tokens, stray bytes). Each runs through
``pipeline render`` in this process. A short slice runs with the suite; ``make fuzz`` runs 10,000
(``PIPELINE_FUZZ_EXAMPLES``).
"""

from __future__ import annotations

import json
import math
import os
import types
import typing
from pathlib import Path
from typing import Any, Literal

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pydantic import BaseModel

import pipeline as pl
from pipeline.cli import main
from pipeline.scene import schema as s

EXAMPLES = int(os.environ.get("PIPELINE_FUZZ_EXAMPLES", "25"))
fuzz = settings(max_examples=EXAMPLES, deadline=None, derandomize="PIPELINE_FUZZ_EXAMPLES" not in os.environ,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])

GALLERY = sorted(p for p in Path(pl.scene_path("default.toml")).parent.glob("*.toml") if "million" not in p.name)
HOSTILE_NUMBERS = [0.0, -0.0, -1.0, 1e-320, 1e300, -1e300, 3.5e38, math.nan, math.inf, -math.inf]
HOSTILE_VALUES = [2**40, 2**64 + 1, -(2**63) - 1, "", "cube", "\u00e9\u0000", [], {}, True, [1.0] * 5, {"x": 1}]
NAMES = ["a", "b", "c"]
STRINGS = {   # what a string key names, so that good values come up often
    "mesh": ["cube", "sphere", "plane", "torus", "axes", "nope.ply", "../x.obj", "/dev/zero"],
    "file": ["nope.ply", "/dev/null", "uv_grid.png"],
    "vertex_shader": ["better.vert", "gouraud.vert", "mesh.vert", "nope.vert", "flat.frag"],
    "fragment_shader": ["lit.frag", "flat.frag", "checker.frag", "textured.frag", "normals.frag", "better.vert"],
    "name": NAMES, "parent": NAMES + ["nobody"],
}


def _rarely(good: st.SearchStrategy, bad: st.SearchStrategy) -> st.SearchStrategy:
    """``good`` 39 times in 40, ``bad`` the 40th: with some thirty values a scene, about half the scenes
    stay valid and reach the renderer."""
    return st.integers(0, 39).flatmap(lambda i: bad if i == 0 else good)


def _numbers(annotation: Any) -> st.SearchStrategy:
    """Numbers within the field's own bounds (its Field(ge=..., le=...)), now and then hostile ones."""
    args = typing.get_args(annotation) if typing.get_origin(annotation) is typing.Annotated else (annotation,)
    bounds = {type(m).__name__: getattr(m, type(m).__name__.lower()) for a in args[1:]
              for m in getattr(a, "metadata", []) if type(m).__name__ in ("Ge", "Gt", "Le", "Lt")}
    lo, hi = bounds.get("Ge", bounds.get("Gt", -5)), bounds.get("Le", bounds.get("Lt", 5))
    if args[0] is int:
        return _rarely(st.integers(max(lo, 1), min(hi, 16)), st.sampled_from([0, -1, 2**31, 2**63, 10**30]))
    good = st.floats(max(lo, -5.0), min(hi, 5.0), exclude_min="Gt" in bounds, exclude_max="Lt" in bounds,
                     width=32)
    return _rarely(good, st.sampled_from(HOSTILE_NUMBERS))


def value_of(annotation: Any, key: str = "", depth: int = 0) -> st.SearchStrategy:
    """Values for a field of the schema: mostly of its type, sometimes anything."""
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin is typing.Annotated:
        return value_of(args[0], key, depth) if args[0] not in (int, float) else _numbers(annotation)
    if origin in (typing.Union, types.UnionType):
        return st.one_of([value_of(a, key, depth) for a in args if a is not type(None)])
    if origin is Literal:
        return st.sampled_from(args)
    if origin is tuple:
        return st.tuples(*[value_of(a, key, depth + 1) for a in args]).map(list)
    if origin is list:
        return st.lists(value_of(args[0], key, depth + 1), max_size=3 if depth < 2 else 1)
    if origin is dict:                     # uniforms: names the shaders may declare, values of any kind
        return st.dictionaries(st.sampled_from(["color", "tex", "cells_per_unit", "color_a", "glow"]),
                               st.one_of(st.floats(0, 1), st.lists(st.floats(0, 1), max_size=4),
                                         st.sampled_from(HOSTILE_VALUES + ["uv_grid.png"])), max_size=2)
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return table(annotation, depth + 1)
    if annotation is bool:
        return st.booleans()
    if annotation in (int, float):
        return _numbers(annotation)
    if annotation is str:
        return st.sampled_from(STRINGS.get(key, NAMES))
    return st.sampled_from(HOSTILE_VALUES)


def table(model: type[BaseModel], depth: int = 0) -> st.SearchStrategy:
    """A TOML table for ``model``: its required keys, some of its optional ones, now and then a stray key or
    a value of the wrong type."""
    fields = {k: typing.Annotated[f.annotation, f] if f.metadata else f.annotation    # with its Field(gt=...)
              for k, f in model.model_fields.items()}
    needed = {k for k, f in model.model_fields.items() if f.is_required() or k in DRAWN.get(model, ())}
    required = {k: value_of(a, k, depth) for k, a in fields.items() if k in needed}
    optional = {k: value_of(a, k, depth) for k, a in fields.items() if k not in needed}
    one_of = ONE_OF.get(model)                      # tables that take exactly one of some keys
    if one_of:
        for k in one_of:
            optional.pop(k, None)
        extra = {"axis": ["angle"], "line": ["angle"], "shape": ["resolution"]}
        base = st.sampled_from(one_of).flatmap(lambda k: st.fixed_dictionaries(
            {**required, k: value_of(fields[k], k, depth)},
            optional={**{e: value_of(fields[e], e, depth) for e in extra.get(k, [])},
                      **({"about": optional["about"]} if "about" in optional and k != "line" else {})}))
    else:                                           # a few of the optional keys, as a scene writes them
        base = st.lists(st.sampled_from(sorted(optional)), max_size=3, unique=True).flatmap(
            lambda keys: st.fixed_dictionaries({**required, **{k: optional[k] for k in keys}})) if optional \
            else st.fixed_dictionaries(required)
    keys = st.sampled_from(sorted(fields) + ["colr", "trnsform"])       # a value of the wrong kind, a misspelt key
    return _rarely(base, st.tuples(base, keys, st.sampled_from(HOSTILE_VALUES)).map(lambda t: {**t[0], t[1]: t[2]}))


DRAWN = {s.SceneObject: ("mesh",)}          # a group node without children is an error: most objects draw
ONE_OF = {s.Rotation: ["euler", "fixed", "axis", "quaternion", "line", "x", "y", "z"],
          s.MeshSource: ["shape", "file", "example"]}


def _scene_table() -> st.SearchStrategy:
    """A whole scene from the schema; most with a camera that can see (a random one rarely is one)."""
    camera = st.fixed_dictionaries({"eye": st.just([0.0, 1.0, 5.0]), "target": st.just([0.0, 0.0, 0.0])},
                                   optional={"perspective": table(s.Perspective), "keyframes": st.just([])})
    return st.one_of(table(s.SceneFile),
                     st.fixed_dictionaries({"camera": _rarely(camera, table(s.Camera)),
                                            "objects": st.lists(table(s.SceneObject), min_size=1, max_size=3)},
                                           optional={"animation": table(s.Animation), "lights": table(s.Lights),
                                                     "output": table(s.Output)}))


def toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf") if math.isinf(value) else repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    return "{ " + ", ".join(f"{json.dumps(str(k))} = {toml_value(v)}" for k, v in value.items()) + " }"


def toml_document(scene: dict[str, Any]) -> str:
    """Top-level tables as [table] and [[objects]], everything inside them inline."""
    lines = []
    for key, value in scene.items():
        if key == "objects" and isinstance(value, list) and all(isinstance(o, dict) for o in value):
            for obj in value:
                lines += ["[[objects]]"] + [f"{json.dumps(k)} = {toml_value(v)}" for k, v in obj.items()]
        elif isinstance(value, dict):
            lines += [f"[{key}]"] + [f"{json.dumps(k)} = {toml_value(v)}" for k, v in value.items()]
        else:
            lines.insert(0, f"{json.dumps(key)} = {toml_value(value)}")
    return "\n".join(lines) + "\n"


TOKENS = ["1e300", "nan", "-inf", "99999999999999999999", "-1", "0", '"\\u0000"', "[[[[", "]", "{ a = 1 }", "true",
          '""', "'''", "=", "[objects]", "[[objects]]", "\\", "#", "2.5e-320", "[" * 600 + "]" * 600]


@st.composite
def mutated(draw, text: str) -> bytes:
    """``text`` cut, with a line doubled or dropped, a token swapped for a hostile one, or a stray byte."""
    lines = text.splitlines(keepends=True) or [""]
    for _ in range(draw(st.integers(1, 2))):
        i = draw(st.integers(0, len(lines) - 1))
        how = draw(st.sampled_from(["token", "token", "double", "drop", "cut", "byte"]))
        if how == "token":
            words = lines[i].split(" ")
            j = draw(st.integers(0, len(words) - 1))
            words[j] = draw(st.sampled_from(TOKENS))
            lines[i] = " ".join(words)
        elif how == "double":
            lines.insert(i, lines[i])
        elif how == "drop" and len(lines) > 1:
            del lines[i]
        elif how == "cut":
            lines[i] = lines[i][:draw(st.integers(0, len(lines[i])))]
    data = "".join(lines).encode("utf-8")
    if draw(st.integers(0, 9)) == 0:
        k = draw(st.integers(0, len(data)))
        data = data[:k] + bytes([draw(st.integers(0, 255))]) + data[k:]
    return data


@st.composite
def scene_files(draw) -> bytes:
    kind = draw(st.sampled_from(["schema", "schema", "schema", "mutated schema", "mutated gallery"]))
    if kind == "mutated gallery":
        return draw(mutated(draw(st.sampled_from(GALLERY)).read_text()))
    text = toml_document(draw(_scene_table()))
    return draw(mutated(text)) if kind == "mutated schema" else text.encode("utf-8")


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fuzz")
    (folder / "uv_grid.png").write_bytes(Path(pl.scene_path("uv_grid.png")).read_bytes())
    return folder


@fuzz
@given(scene=scene_files())
def test_render_gives_an_image_or_one_named_error(folder, capsys, scene):
    path, out = folder / "scene.toml", folder / "out.png"
    path.write_bytes(scene)
    out.unlink(missing_ok=True)
    code = main(["render", str(path), "-o", str(out), "--size", "16x12"])
    err = capsys.readouterr().err
    if code == 0:
        assert out.is_file() and not err, err
        return
    assert code == 2, err
    assert len(err.splitlines()) == 1 and err.startswith(f"pipeline render: {path}: "), err
    assert "internal error" not in err and "Traceback" not in err, err
    assert not out.exists()
