"""Rendering a scene: every object's draw call into one framebuffer, by our pipeline or by the reference GL.

``backend="numpy"`` runs :func:`pipeline.gl.draw.draw` for each object;
``backend="gl"`` gives the very same draw calls to llvmpipe through
moderngl. With ``trace=True`` each object keeps its :class:`DrawTrace`,
with the geometry stages (model, world, view and clip space, from the
object's matrices) in ``trace.geometry``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pipeline.errors import InputError, PipelineError, SceneError
from pipeline.gl.draw import DrawCall, DrawTrace
from pipeline.gl.framebuffer import Framebuffer
from pipeline.gl.stages.geometry import model_to_clip
from pipeline.scene.scene import Scene, load_scene

BACKENDS = ("numpy", "gl")


@dataclass(frozen=True)
class ObjectDraw:
    """One object's part of a frame: its draw call and, when traced, every record of every stage."""

    name: str
    call: DrawCall
    trace: DrawTrace | None = None


@dataclass(frozen=True)
class Frame:
    """A rendered frame: the framebuffer (row 0 at the bottom, as GL) and each object's draw."""

    framebuffer: Framebuffer
    time: float
    backend: str
    objects: list[ObjectDraw] = field(default_factory=list)
    scene: Scene | None = None          # the scene it was rendered from

    def image(self) -> np.ndarray:
        """The colour image (H, W, 4) uint8, top row first."""
        return self.framebuffer.image()

    def save(self, path: str | os.PathLike[str], depth: bool = False) -> Path:
        """Write the colour (or depth) image to a file."""
        return self.framebuffer.save(path, depth)

    def _repr_png_(self) -> bytes:
        return self.framebuffer._repr_png_()


def render(scene: Scene | str | os.PathLike[str] | None = None, time: float | None = None, *,
           backend: str = "numpy", size: tuple[int, int] | None = None, trace: bool = False,
           engine: str | None = None) -> Frame:
    """Render ``scene`` (a loaded Scene, a scene file, or None for the default scene) at ``time`` seconds.

    ``time=None`` is the scene's still time (``[animation] time``, default 0); ``engine`` is
    :func:`pipeline.gl.draw.draw`'s (the NumPy stages or their compiled twins: the same image).
    """
    if backend not in BACKENDS:
        raise InputError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if not isinstance(scene, Scene):
        scene = load_scene(scene)
    if size is not None:
        scene = scene.resized(*size)
    if time is None:
        time = scene.spec.animation.time
    if not np.isfinite(time):
        raise InputError(f"time must be finite, got {time!r}")
    width, height = scene.size
    calls = scene.draw_calls(time)
    depth_format = scene.spec.output.depth
    fb = Framebuffer(width, height, depth=depth_format)
    if backend == "gl":
        from pipeline.reference.draw import reference_frame

        images = reference_frame(scene.size, calls, scene.background, depth_format=depth_format)
        fb.color[...], fb.depth[...] = images.color, images.depth
        if fb.stencil is not None:
            fb.stencil[...] = images.stencil
        return Frame(fb, time, backend, [ObjectDraw(o.name, c) for o, c in zip(scene.objects, calls)], scene)
    fb.clear(scene.background, 1.0, stencil=0)
    drawn = []
    for index, (obj, call) in enumerate(zip(scene.objects, calls)):
        try:
            result = call.run(fb, trace, engine)
        except PipelineError as exc:
            raise SceneError(scene.file, obj.key, str(exc)) from exc
        if trace:   # the matrices the shader was given (a scene may set its own mM, mV or mP)
            u = call.uniforms
            result.geometry = model_to_clip(obj.mesh.positions[result.vertices.vertex_id],
                                            u.get("mM", scene.model_matrix(index, time)),
                                            u.get("mV", scene.view_matrix(time)), u.get("mP", scene.projection_matrix()))
        drawn.append(ObjectDraw(obj.name, call, result if trace else None))
    return Frame(fb, time, backend, drawn, scene)
