"""Rendering a scene: every object's draw call into one framebuffer, by our pipeline or by the reference GL.

``backend="numpy"`` runs :func:`pipeline.gl.draw.draw` for each object;
``backend="gl"`` gives the very same draw calls to llvmpipe through
moderngl. With ``trace=True`` each object keeps its :class:`DrawTrace`,
with the geometry stages (model, world, view and clip space, from the
object's matrices) in ``trace.geometry``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from pipeline.errors import InputError, PipelineError, SceneError
from pipeline.gl.draw import DrawCall, DrawTrace
from pipeline.gl.framebuffer import Framebuffer
from pipeline.gl.pixels import blit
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

    def save_targets(self, path: str | os.PathLike[str]) -> list[Path]:
        """Write the render targets after the picture (``[output] color``'s second and later) next to
        ``path``, as EXR files (float32) named ``STEM.target1.exr`` ...; returns their paths."""
        from pipeline.images.files import write_image

        fb = self.framebuffer
        return [write_image(target_path(path, i), fb.target_image(i)) for i in range(1, len(fb.attachments))]


def target_path(path: str | os.PathLike[str], attachment: int) -> Path:
    """Where render target ``attachment`` of a picture written to ``path`` goes: ``STEM.targetN.exr``."""
    path = Path(path)
    return path.with_name(f"{path.stem}.target{attachment}.exr")

    def _repr_png_(self) -> bytes:
        return self.framebuffer._repr_png_()


def render(scene: Scene | str | os.PathLike[str] | None = None, time: float | None = None, *,
           backend: str = "numpy", size: tuple[int, int] | None = None, trace: bool = False,
           engine: str | None = None, window: tuple[int, int, int, int] | None = None) -> Frame:
    """Render ``scene`` (a loaded Scene, a scene file, or None for the default scene) at ``time`` seconds.

    ``time=None`` is the scene's still time (``[animation] time``, default 0); ``engine`` is
    :func:`pipeline.gl.draw.draw`'s (the NumPy stages or their compiled twins: the same image).
    ``window=(x, y, width, height)`` renders only that part of the frame (window coordinates, row 0 at
    the bottom) into a framebuffer of its own size: a tile. Our pipeline draws the frame's draw calls, with
    the frame's viewport, into a framebuffer whose origin is the window's corner, so the tile's pixels are
    the whole frame's bit for bit; llvmpipe (``backend="gl"``) has no such framebuffer, so there each draw's
    viewport is moved by (-x, -y) instead, and window coordinates round relative to the tile's corner.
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
    if trace and window is not None:
        raise InputError(f"a traced render is of the whole frame (the records' pixels are window coordinates); "
                         f"leave out window={window!r} or trace")
    width, height = scene.size
    calls = scene.draw_calls(time, scene.draw_passes(time, backend, engine))
    x, y = 0, 0
    if window is not None:
        x, y, width, height = window
        frame_viewport = (-x, -y, *scene.size) if backend == "gl" else (0, 0, *scene.size)
        calls = [replace(c, state=replace(c.state, viewport=frame_viewport)) for c in calls]
    output = scene.spec.output
    depth_format, color_formats, samples = output.depth, output.color, output.samples
    fb = Framebuffer(width, height, depth=depth_format, color=color_formats, origin=(x, y))
    if backend == "gl":
        if samples:
            from pipeline.reference.multisample import reference_samples

            every, resolved = reference_samples((width, height), calls, scene.background, 1.0, depth_format,
                                                resolve=True)
            fb.color[...], fb.depth[...] = resolved, every.depth[..., 0]
            if fb.stencil is not None:
                fb.stencil[...] = every.stencil[..., 0]
            return Frame(fb, time, backend, [ObjectDraw(o.name, c) for o, c in zip(scene.objects, calls)], scene)
        from pipeline.reference.draw import reference_frame

        images = reference_frame((width, height), calls, scene.background, depth_format=depth_format,
                                 color_formats=color_formats)
        for ours, theirs in zip(fb.attachments, images.attachments):
            ours[...] = theirs
        fb.depth[...] = images.depth
        if fb.stencil is not None:
            fb.stencil[...] = images.stencil
        return Frame(fb, time, backend, [ObjectDraw(o.name, c) for o, c in zip(scene.objects, calls)], scene)
    drawn_into = Framebuffer(width, height, depth=depth_format, origin=(x, y), samples=samples) if samples else fb
    drawn_into.clear(scene.background, 1.0, stencil=0)
    drawn = []
    for index, (obj, call) in enumerate(zip(scene.objects, calls)):
        try:
            result = call.run(drawn_into, trace, engine)
        except PipelineError as exc:
            raise SceneError(scene.file, obj.key, str(exc)) from exc
        if trace:   # the matrices the shader was given (a scene may set its own mM, mV or mP)
            u = call.uniforms
            result.geometry = model_to_clip(obj.mesh.positions[result.vertices.vertex_id],
                                            u.get("mM", scene.model_matrix(index, time)),
                                            u.get("mV", scene.view_matrix(time)), u.get("mP", scene.projection_matrix()))
        drawn.append(ObjectDraw(obj.name, call, result if trace else None))
    if samples:                                   # the resolve, as glBlitFramebuffer makes it
        blit(drawn_into, fb, mask=("color", "depth", "stencil"))
    return Frame(fb, time, backend, drawn, scene)
