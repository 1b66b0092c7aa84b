"""Scenes: TOML files of a camera, lights and objects, rendered by our pipeline or by the reference GL."""

from pipeline.scene.frame import Frame, ObjectDraw, render
from pipeline.scene.scene import Scene, SceneObject, load_scene

__all__ = ["Frame", "ObjectDraw", "Scene", "SceneObject", "load_scene", "render"]
