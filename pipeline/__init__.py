"""pipeline: an OpenGL-style graphics pipeline emulated in NumPy.

>>> import pipeline as pl
>>> frame = pl.render(pl.scene_path("default.toml"), size=(64, 48))   # pl.render() is the same scene
>>> frame.image().shape            # frame.save("default.png") writes it
(48, 64, 4)

The names below are the public surface; their modules (``pipeline.gl.draw``,
``pipeline.scene``...) are importable as well. Importing the package loads
only what is used: the GLSL compiler, the scene loader (and pyvista behind
it) and the reference GL are imported on first use.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

_EXPORTS = {
    "DrawCall": "pipeline.gl.draw", "DrawTrace": "pipeline.gl.draw",
    "Program": "pipeline.gl.program", "Framebuffer": "pipeline.gl.framebuffer", "TextureImage": "pipeline.gl.framebuffer",
    "LayeredImage": "pipeline.gl.framebuffer",
    "blit": "pipeline.gl.pixels", "read_pixels": "pipeline.gl.pixels",
    "RenderState": "pipeline.gl.state", "Blend": "pipeline.gl.state", "Stencil": "pipeline.gl.state",
    "load_scene": "pipeline.scene", "render": "pipeline.scene", "Scene": "pipeline.scene", "Frame": "pipeline.scene",
    "shader_path": "pipeline.data", "scene_path": "pipeline.data",
    "PipelineError": "pipeline.errors", "SceneError": "pipeline.errors",
    "Texture": "pipeline.textures.texture",
    "Watchdog": "pipeline.glsl.executor.watchdog", "ShaderTimeout": "pipeline.glsl.executor.watchdog",
}
# The lecture's math modules, and pipeline.gl.draw: a module that can be called as its draw() function.
_MODULES = {"camera": "pipeline.math.camera", "transforms": "pipeline.math.transforms",
            "orientation": "pipeline.math.orientation", "quaternion": "pipeline.math.quaternion",
            "sqt": "pipeline.math.sqt", "draw": "pipeline.gl.draw"}

__all__ = sorted([*_EXPORTS, *_MODULES])


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    if name in _MODULES:
        return importlib.import_module(_MODULES[name])
    raise AttributeError(f"module 'pipeline' has no attribute {name!r}")


def __dir__() -> list[str]:
    return __all__
