"""A scene file and every file it names, as bytes: what travels to a cluster's workers, which share no folder.

:meth:`SceneBundle.of` packs a loaded scene on the client: the scene file,
its mesh files (a glTF file's buffers and images too), the shaders found
next to it (bundled shaders are installed with the package on every worker)
and its textures, each by its path relative to one folder above them all, so
that ``../textures/wood.png`` still works. :meth:`SceneBundle.load` unpacks
them into a temporary folder on the worker, loads the scene there once per
process (the meshes read, the shaders compiled) and removes the folder.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from dataclasses import dataclass, field, replace
from pathlib import Path

from pipeline.errors import PipelineError, SceneError
from pipeline.scene import Scene, load_scene
from pipeline.scene import schema as s

# Scenes loaded in this process, by their bundle's digest: (the scene, the folder it was unpacked in).
_LOADED: dict[str, tuple[Scene, str]] = {}
_KEEP = 4          # a worker keeps the scenes of this many bundles loaded


@dataclass(frozen=True)
class SceneBundle:
    """The files of one scene, by path relative to a common folder; ``scene`` is the scene file's, and ``shown``
    the scene file as the user named it (errors on a worker name that, not the temporary folder)."""

    scene: str
    files: dict[str, bytes]
    shown: str
    size: tuple[int, int]
    folder: str                           # the common folder on the client, for errors on a worker
    digest: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        if not self.digest:
            h = hashlib.sha256(repr((self.scene, self.size)).encode())
            for name in sorted(self.files):
                h.update(name.encode() + b"\0" + hashlib.sha256(self.files[name]).digest())
            object.__setattr__(self, "digest", h.hexdigest())

    @property
    def nbytes(self) -> int:
        """The bytes of all its files."""
        return sum(len(b) for b in self.files.values())

    @classmethod
    def of(cls, scene: Scene) -> SceneBundle:
        """The bundle of a scene loaded from a file (at its size, :meth:`Scene.resized` included)."""
        if scene.file == "<scene>":
            raise PipelineError("a scene given as text names files relative to this folder, which a cluster's "
                                "workers do not have: save it to a file")
        path = Path(os.path.abspath(scene.file))
        named = [path, *_named_files(scene, path.parent)]
        root = Path(os.path.commonpath([p.parent for p in named]))
        files = {}
        for p in named:
            try:
                files[p.relative_to(root).as_posix()] = p.read_bytes()
            except OSError as exc:
                raise SceneError(scene.file, "", f"cannot read {str(p)!r} for the cluster: {exc.strerror}") from exc
        bundle = cls(path.relative_to(root).as_posix(), files, scene.file, scene.size, str(root))
        _remember(bundle.digest, scene, str(root))        # this process has it loaded already
        return bundle

    def load(self) -> Scene:
        """The scene, loaded in this process once per bundle (from a temporary folder, removed after)."""
        if self.digest not in _LOADED:
            folder = tempfile.mkdtemp(prefix="pipeline-scene-")
            try:
                for name, data in self.files.items():
                    target = Path(folder, name)
                    target.parent.mkdir(parents=True, exist_ok=True)
                    target.write_bytes(data)
                scene = load_scene(Path(folder, self.scene)).resized(*self.size)
            except PipelineError as exc:
                raise self.rewritten(exc, folder) from None
            finally:
                shutil.rmtree(folder, ignore_errors=True)
            _remember(self.digest, replace(scene, file=self.shown), folder)
        return _LOADED[self.digest][0]

    def rewritten(self, exc: PipelineError, folder: str | None = None) -> PipelineError:
        """``exc`` with the worker's temporary folder in its message put back as the client's folder."""
        folder = folder or _LOADED.get(self.digest, (None, None))[1]
        if not folder or folder not in str(exc):
            return exc
        text = str(exc).replace(os.path.join(folder, self.scene), self.shown).replace(folder, self.folder)
        return PipelineError(text)


def _remember(digest: str, scene: Scene, folder: str) -> None:
    _LOADED[digest] = (scene, folder)
    while len(_LOADED) > _KEEP:
        del _LOADED[next(iter(_LOADED))]


def _named_files(scene: Scene, folder: Path) -> list[Path]:
    """The files the scene's objects name: mesh files (and a glTF file's own), shaders found next to the scene
    (as the loader looks for them first) and textures; an absolute path is refused, as a worker has no such file."""
    out: list[Path] = []

    def add(key: str, name: str) -> Path:
        if os.path.isabs(name):
            raise SceneError(scene.file, key, f"{name!r} is an absolute path, which a cluster's workers do not "
                             "have; give it relative to the scene file, which travels with the files it names")
        p = Path(os.path.abspath(folder / name))
        if p not in out:
            out.append(p)
        return p

    for obj in scene.objects:
        mesh = obj.spec.mesh
        name = mesh if isinstance(mesh, str) and mesh not in s.BUILTIN_MESHES else getattr(mesh, "file", None)
        if name is not None:
            mesh_file = add(f"{obj.key}.mesh", name)
            if mesh_file.suffix.lower() == ".gltf":
                for uri in _gltf_uris(mesh_file):
                    add(f"{obj.key}.mesh", os.path.join(os.path.dirname(name), uri))
        for stage in ("vertex_shader", "fragment_shader"):
            shader = getattr(obj.spec, stage)
            if (folder / shader).is_file():
                add(f"{obj.key}.{stage}", shader)
        for sampler in obj.textures:
            value = obj.spec.uniforms[sampler]
            add(f"{obj.key}.uniforms.{sampler}", value if isinstance(value, str) else value["file"])
    for k, p in enumerate(scene.spec.passes):          # a render pass's own fragment shader
        if p.fragment_shader is not None and (folder / p.fragment_shader).is_file():
            add(f"passes[{k}].fragment_shader", p.fragment_shader)
    return out


def _gltf_uris(path: Path) -> list[str]:
    """The files a glTF file's buffers and images name (not those embedded as data: URIs)."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return []
    items = [*doc.get("buffers", []), *doc.get("images", [])]
    return [i["uri"] for i in items if isinstance(i.get("uri"), str) and not i["uri"].startswith("data:")]
