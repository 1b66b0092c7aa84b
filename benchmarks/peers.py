"""Ours against llvmpipe and the Python peers users would pick instead, DEODR and pixerise, in one run.

The cells issue 26 names: a UV sphere at 1080p (100k triangles, back faces culled and not), 2.5k
big triangles at 1080p, 100k triangles at 512x512 and a million at 4K. Each renderer draws the same
sphere through the same camera with a depth test and gives the image back as an array:

- ours and llvmpipe: mesh.vert + normals.frag (normals as colour);
- DEODR (C++ behind Cython): per-vertex colours (the same normals as colour), no anti-aliased edge
  overdraw (sigma=0), perspective-correct interpolation; its own back-face culling;
- pixerise (Numba): Gouraud shading of a directional light, its closest mode; it always culls
  back faces, so it appears in the culled cells only.

The peers take their meshes in their own camera conventions (DEODR: OpenCV's, y down and z
forward; pixerise: y up and z forward), given view-space positions so that the framing is ours.
Run: ``.venv/bin/python benchmarks/peers.py [--quick]`` (the peers come with ``pip install
'pipeline[bench]'``, which ``make bench`` does).
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from pipeline_frame import ROOT, gl_frame, our_frame, sphere, uniforms
from timing import best_of

from pipeline.gl.program import Program
from pipeline.gl.state import RenderState
from pipeline.reference import describe, reference_context

FOVY = 50.0   # uniforms()' perspective


def view_space(attributes: dict[str, np.ndarray], aspect: float) -> np.ndarray:
    """The sphere's positions in GL view space (camera at the origin looking down -z)."""
    u = uniforms(aspect)
    p = np.c_[attributes["position"], np.ones(len(attributes["position"]))]
    return (p @ (u["mV"] @ u["mM"]).T)[:, :3]


def deodr_renderer(attributes, faces, size, culled: bool) -> Callable[[], object] | None:
    """A frame of DEODR's Scene3D, or None when DEODR is not installed."""
    try:
        from deodr.differentiable_renderer import PerspectiveCamera, Scene3D
        from deodr.triangulated_mesh import ColoredTriMesh
    except ImportError:
        return None
    width, height = size
    eye = view_space(attributes, width / height) * [1, -1, -1]          # GL view space -> OpenCV camera space
    colours = attributes["normal"].astype(np.float64) * 0.5 + 0.5
    # GL's counter-clockwise front faces are clockwise once y points down.
    mesh = ColoredTriMesh(faces.reshape(-1, 3).astype(np.int32), eye, colors=colours, clockwise=True,
                          compute_adjacencies=False)
    scene = Scene3D(sigma=0, perspective_correct=True)
    scene.set_mesh(mesh)
    scene.set_light(None, 1.0)
    scene.set_background_color(np.zeros(3))
    fovx = np.degrees(2 * np.arctan(np.tan(np.radians(FOVY) / 2) * width / height))
    cam = PerspectiveCamera(width, height, fovx, np.zeros(3))
    return lambda: scene.render(cam, backface_culling=culled)


def pixerise_renderer(attributes, faces, size) -> Callable[[], object] | None:
    """A frame of pixerise's Renderer (Gouraud, back faces always culled), or None when not installed."""
    try:
        from pixerise.pixerise import Canvas, Renderer, ShadingMode, ViewPort
        from pixerise.scene import Camera, DirectionalLight, Instance, Model, Scene
    except ImportError:
        return None
    width, height = size
    eye = view_space(attributes, width / height) * [1, 1, -1]            # z forward
    normals = attributes["normal"] * [1, 1, -1]
    model = Model()
    # Mirroring z turns GL's counter-clockwise faces clockwise: pixerise's front faces.
    model.add_group(eye.astype(np.float32), faces.reshape(-1, 3)[:, ::-1].copy(), normals.astype(np.float32))
    scene = Scene()
    scene.add_model("sphere", model)
    scene.add_instance("sphere", Instance(_model="sphere"))
    scene.set_camera(Camera())
    scene.set_directional_light(DirectionalLight(_direction=np.array([0, 0, 1], np.float32), _ambient=0.2))
    canvas = Canvas(size)
    vh = 2 * np.tan(np.radians(FOVY) / 2)
    renderer = Renderer(canvas, ViewPort((vh * width / height, vh), 1, canvas))
    return lambda: (renderer.render(scene, ShadingMode.GOURAUD), canvas.color_buffer)[1]


CELLS = (("100k sphere 1080p, culled", 100_000, (1920, 1080), True),
         ("100k sphere 1080p, both faces", 100_000, (1920, 1080), False),
         ("2.5k triangles 1080p, culled", 2_500, (1920, 1080), True),
         ("100k sphere 512x512, culled", 100_000, (512, 512), True),
         ("1M sphere 4K, culled", 1_000_000, (3840, 2160), True))


def main() -> None:
    quick = "--quick" in sys.argv
    ctx = reference_context()
    program = Program(ROOT / "shaders" / "mesh.vert", ROOT / "shaders" / "normals.frag")
    print(f"reference: {describe(ctx)}; times are the best of a few frames, ratios against llvmpipe's")
    cells = CELLS[:4] if quick else CELLS
    for name, triangles, size, culled in cells:
        attributes, faces = sphere(triangles)
        u = uniforms(size[0] / size[1])
        state = RenderState(cull="back" if culled else "none")
        repeat = 1 if triangles >= 1_000_000 else 3
        theirs = gl_frame(ctx, program, attributes, faces, u, size, repeat, state)
        times = {"llvmpipe": theirs}
        for engine in ("numpy", "compiled"):
            our_frame(program, attributes, faces, u, size, 1, engine, state)          # kernels loaded
            times[f"ours ({engine})"] = our_frame(program, attributes, faces, u, size, repeat, engine, state)[0]
        peers = {"DEODR": deodr_renderer(attributes, faces, size, culled),
                 "pixerise": pixerise_renderer(attributes, faces, size) if culled else None}
        for peer, frame in peers.items():
            if frame is not None:
                times[peer] = best_of(frame, repeat)
        print(f"\n{name} ({len(faces) // 3} triangles):")
        for who, seconds in times.items():
            print(f"  {who:<16} {seconds * 1e3:9.1f} ms   {seconds / theirs:6.2f}x llvmpipe")
        missing = [p for p, f in peers.items() if f is None and (culled or p != "pixerise")]
        if missing:
            print(f"  (not installed: {', '.join(missing)}; pip install 'pipeline[bench]')")


if __name__ == "__main__":
    main()
