"""Every shader in shaders/ through our executor and through llvmpipe."""

from pathlib import Path

import numpy as np
import pytest

import pipeline as pl
from pipeline import camera
from pipeline import transforms as tf
from pipeline.glsl import compile_shader
from pipeline.reference.shaders import run_fragment_shader, run_vertex_shader
from pipeline.reference.ulp import ulp_distance

SHADERS = Path(__file__).resolve().parents[2] / "shaders"
EPS32 = 2.0 ** -24


def scene_uniforms(rng: np.random.Generator) -> dict[str, np.ndarray]:
    """A realistic camera, model pose and lights: every uniform any shader in shaders/ declares."""
    model = tf.compose(tf.translate(0.3, -0.2, 0.1), tf.rotate([1, 2, 0.5], 35), tf.scale(1.5, 0.8, 1.2))
    eye = np.array([2.0, 1.5, 4.0])
    return {
        "mM": model, "mV": camera.look_at(eye, [0, 0, 0], [0, 1, 0]),
        "mP": camera.perspective(50, 16 / 9, 0.1, 50), "mN": tf.normal_matrix(model),
        "eye_world": eye, "light_direction": np.array([-0.3, -1.0, -0.5]), "light_color": [1.0, 0.95, 0.9],
        "point_position": [1.0, 2.0, 1.0], "point_color": [4.0, 3.0, 2.0], "ambient": [0.1, 0.1, 0.12],
        "albedo": [0.8, 0.5, 0.3], "specular": [0.5, 0.5, 0.5], "shininess": 32.0,
        "color": [0.2, 0.4, 0.6, 1.0], "cells_per_unit": 4.0, "color_a": [1.0, 1.0, 1.0], "color_b": [0.1, 0.1, 0.1],
        "tex": pl.Texture(rng.integers(0, 256, (8, 8, 4), dtype=np.uint8), min_filter="linear"),
        "light_view_projection": camera.ortho(-2, 2, -2, 2, 0.5, 10) @ camera.look_at([2, 4, 1], [0, 0, 0], [0, 1, 0]),
        "shadow_bias": 0.004,
        "shadow_map": pl.Texture(rng.uniform(0, 1, (8, 8)).astype(np.float32), format="depth_component32f",
                                 min_filter="linear", compare_mode="compare_ref_to_texture"),
        **gbuffer_maps(rng),
    }


def gbuffer_maps(rng: np.random.Generator) -> dict[str, pl.Texture]:
    """A G-buffer as deferred.frag reads it: albedo (RGBA8), world positions (w = 1: all drawn) and unit normals."""
    position = np.concatenate([rng.uniform(-2, 2, (8, 8, 3)), np.ones((8, 8, 1))], axis=-1).astype(np.float32)
    normal = rng.normal(size=(8, 8, 3))
    normal = np.concatenate([normal / np.linalg.norm(normal, axis=-1, keepdims=True), np.zeros((8, 8, 1))], axis=-1)
    nearest = {"min_filter": "nearest", "mag_filter": "nearest"}     # as a scene's pass target is read
    return {"albedo_map": pl.Texture(rng.integers(0, 256, (8, 8, 4), dtype=np.uint8), **nearest),
            "position_map": pl.Texture(position, **nearest),
            "normal_map": pl.Texture(normal.astype(np.float32), **nearest)}


def random_inputs(shader, n: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    out = {}
    for name, slot in shader.interface.inputs.items():
        if slot.builtin:
            continue
        v = rng.uniform(-1.5, 1.5, size=(n,) + slot.shape).astype(np.float32)
        if name == "vPosition":
            v[:, 3] = 1.0
        if "color" in name:
            v = np.abs(v) / 1.5
        out[name] = v
    return out


def pick(uniforms: dict, shader) -> dict:
    return {k: v for k, v in uniforms.items() if k in shader.interface.uniforms}


VERTEX = sorted(p.name for p in SHADERS.glob("*.vert"))
FRAGMENT = sorted(p.name for p in SHADERS.glob("*.frag"))


def test_the_shader_set_is_complete():
    expected = {"lecture_old.vert", "lecture_red.frag", "lecture_better.vert", "mesh.vert", "gouraud.vert",
                "flat.frag", "vertex_color.frag", "normals.frag", "phong.frag", "depth.frag", "checker.frag"}
    assert expected <= set(VERTEX + FRAGMENT)


@pytest.mark.parametrize("name", VERTEX)
def test_vertex_shader_matches_llvmpipe(name, rng):
    shader = compile_shader(SHADERS / name, "vertex")
    uniforms = pick(scene_uniforms(rng), shader)
    inputs = random_inputs(shader, 500, rng)
    ours, ref = shader.run(inputs, uniforms), run_vertex_shader(shader, inputs, uniforms)
    for out_name, slot in shader.interface.outputs.items():
        if slot.builtin and out_name != "gl_Position":
            continue
        a, b = ours[out_name].astype(np.float64), ref[out_name].astype(np.float64)
        # Mesa evaluates mP * mV * mM * v as mP * (mV * (mM * v)): bound the rounding of
        # either order by a forward-error bound on the product chain's magnitude.
        scale = np.abs(b).max(axis=-1, keepdims=True) + 1.0
        assert np.all(np.abs(a - b) <= 64 * EPS32 * scale * 16), (out_name, np.abs(a - b).max())


def test_lecture_better_is_within_a_few_ulp_of_the_chain_bound(rng):
    """The lecture's better shader: each result within 2 ULP of the exact float64 chain, scaled by its terms."""
    shader = compile_shader(SHADERS / "lecture_better.vert", "vertex")
    u = pick(scene_uniforms(rng), shader)
    inputs = random_inputs(shader, 2000, rng)
    ours, ref = shader.run(inputs, u)["gl_Position"], run_vertex_shader(shader, inputs, u)["gl_Position"]
    m = [np.asarray(u[k], dtype=np.float32).astype(np.float64) for k in ("mP", "mV", "mM")]
    v = inputs["vPosition"].astype(np.float64)
    exact = v @ (m[0] @ m[1] @ m[2]).T
    magnitude = np.abs(v) @ (np.abs(m[0]) @ np.abs(m[1]) @ np.abs(m[2])).T   # sum of |terms|
    ulp_of_terms = np.spacing(magnitude.astype(np.float32)).astype(np.float64)
    for result in (ours, ref):
        assert np.all(np.abs(result - exact) <= 2 * 3 * ulp_of_terms)   # 3 products, 2 ULP of the terms each
    assert np.median(ulp_distance(ours, ref)) <= 1


@pytest.mark.parametrize("name", FRAGMENT)
def test_fragment_shader_matches_llvmpipe(name, rng):
    shader = compile_shader(SHADERS / name, "fragment")
    uniforms = pick(scene_uniforms(rng), shader)
    inputs = random_inputs(shader, 300, rng)
    if "v_normal_world" in inputs:
        inputs["v_normal_world"] += np.float32(0.1)
    ref, frag_coord, discarded = run_fragment_shader(shader, inputs, uniforms)
    builtins = {"gl_FragCoord": frag_coord, "gl_FrontFacing": np.ones(len(frag_coord), bool)}
    ours = shader.run(inputs, uniforms, builtins={k: v for k, v in builtins.items() if k in shader.interface.inputs},
                      count=len(frag_coord))
    assert not discarded.any() and not ours.discarded.any()
    for out_name, expected in ref.items():
        ulps = ulp_distance(ours[out_name], expected)
        close = np.abs(ours[out_name].astype(np.float64) - expected) <= 2e-5   # pow() in the specular term
        assert np.all((ulps <= 4) | close), (out_name, int(ulps.max()))


def test_lecture_old_and_red_draw_exactly_what_they_say(rng):
    vs = compile_shader(SHADERS / "lecture_old.vert", "vertex")
    p = rng.uniform(-1, 1, size=(10, 4)).astype(np.float32)
    np.testing.assert_array_equal(vs.run({"vPosition": p})["gl_Position"], p)
    fs = compile_shader(SHADERS / "lecture_red.frag", "fragment")
    np.testing.assert_array_equal(fs.run(count=3)["fColor"], np.tile([1.0, 0.0, 0.0, 1.0], (3, 1)))
