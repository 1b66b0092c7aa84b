"""A loaded scene: its meshes read, its shaders compiled and linked, every name and uniform checked.

:func:`load_scene` does everything that can fail because of the file, so a
scene that loads renders at any time and size. :meth:`Scene.draw_calls`
then gives, for one moment of the animation, each object's
:class:`~pipeline.gl.draw.DrawCall`: the same calls that the NumPy pipeline
and the reference GL both draw.
"""

from __future__ import annotations

import difflib
import os
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.data import data_dir, scene_path
from pipeline.errors import InputError, PipelineError, SceneError, shown
from pipeline.gl.draw import DrawCall
from pipeline.gl.framebuffer import COLOR_FORMATS, DEPTH_FORMATS, Framebuffer
from pipeline.gl.program import Program
from pipeline.gl.stages.geometry_shader import check_draw_mode
from pipeline.gl.state import Blend, RenderState, Stencil
from pipeline.glsl.frontend.interface import DEFAULT_CURRENT
from pipeline.math import camera as cam
from pipeline.math import checks
from pipeline.math import transforms as tf
from pipeline.scene import poses
from pipeline.scene import schema as s
from pipeline.scene.load import parse_scene, read_scene_file, toml_text
from pipeline.scene.meshes import Mesh, builtin, example, read
from pipeline.textures.texture import Texture

DEFAULT_SCENE = "default.toml"
FLOAT32_MAX = float(np.finfo(np.float32).max)       # what a float uniform can hold

# What a vertex shader input may be called to get each of a mesh's arrays.
ATTRIBUTE_NAMES = {
    "positions": ("vPosition", "position"),
    "normals": ("vNormal", "normal"),
    "colors": ("vColor", "color"),
    "texcoords": ("vTexCoord", "texcoord", "uv"),
}
# The uniforms the renderer fills in for every object whose shaders declare them.
RENDERER_UNIFORMS = ("mM", "mV", "mP", "mN", "eye_world", "light_direction", "light_color", "point_position",
                     "point_color", "ambient", "albedo", "specular", "shininess", "color")


@dataclass(frozen=True)
class Node:
    """One ``[[objects]]`` entry as a node of the scene graph: a drawn object, or a group node (no mesh).

    A group draws nothing; the objects whose ``parent`` it is move with it,
    so a car's body and wheels can hang from one node that drives.
    """

    name: str
    key: str                            # where it is in the file, e.g. "objects[2]"
    spec: s.SceneObject
    transform: np.ndarray               # (4, 4) the file's transform
    parent: int | None                  # index of the parent node in Scene.nodes

    def local_matrix(self, t: float = 0.0) -> np.ndarray:
        """The node's model matrix at time ``t``, into its parent's space: the keyed pose inside the
        transform (``keyframes_space = "model"``) or outside it, in the parent's space (``"parent"``)."""
        spec = self.spec
        if not spec.keyframes:
            return self.transform
        pose = poses.keyed_pose(spec.keyframes, spec.rotation_interpolation, t)
        return pose @ self.transform if spec.keyframes_space == "parent" else self.transform @ pose


@dataclass(frozen=True)
class SceneObject:
    """One drawn object of a scene, ready to draw: its mesh, program, vertex data and state."""

    name: str
    key: str                            # where it is in the file, e.g. "objects[2]"
    spec: s.SceneObject
    node: int                           # its node in Scene.nodes, which gives its model matrix
    mesh: Mesh
    program: Program
    attributes: dict[str, np.ndarray]   # by vertex shader input name
    indices: np.ndarray | None          # the mesh's triangles, or edges for lines; None for points
    state: RenderState
    textures: dict[str, Texture] = field(default_factory=dict)   # sampler uniforms, read from image files
    instances: int = 1
    divisors: dict[str, int] = field(default_factory=dict)      # of the per-instance arrays in attributes
    pass_refs: dict[str, dict[str, Any]] = field(default_factory=dict)  # uniforms taken from a render pass
    pass_programs: dict[str, Program] = field(default_factory=dict)     # by the name of each pass it draws in


@dataclass(frozen=True)
class Scene:
    """A scene file's content with everything resolved. ``size`` is (width, height) in pixels.

    ``nodes`` is the scene graph, every ``[[objects]]`` entry in the file's
    order; ``objects`` are the ones drawn (those with a mesh), in the same order.
    """

    file: str
    spec: s.SceneFile
    nodes: tuple[Node, ...]
    objects: tuple[SceneObject, ...]
    size: tuple[int, int]

    @property
    def background(self) -> tuple[float, float, float, float]:
        """The clear colour, RGBA."""
        b = self.spec.output.background
        return (*b, 1.0) if len(b) == 3 else tuple(b)  # type: ignore[return-value]

    def resized(self, width: int, height: int) -> Scene:
        """The same scene rendered at another size (the aspect ratio follows)."""
        for name, value in (("width", width), ("height", height)):
            if not 1 <= value <= s.MAX_SIZE:
                raise SceneError(self.file, f"output.{name}", f"must be in [1, {s.MAX_SIZE}], got {value}")
        return replace(self, size=(width, height))

    def world_matrix(self, node: int, t: float = 0.0) -> np.ndarray:
        """Node ``node``'s model-to-world matrix at time ``t``: its parent's world matrix times its own."""
        n = self.nodes[node]
        m = n.local_matrix(t)
        return m if n.parent is None else self.world_matrix(n.parent, t) @ m

    def model_matrix(self, index: int, t: float = 0.0) -> np.ndarray:
        """mM of drawn object ``index`` at time ``t``: the world matrix of its node."""
        return self.world_matrix(self.objects[index].node, t)

    def view_matrix(self, t: float = 0.0) -> np.ndarray:
        """mV at time ``t``."""
        return poses.view_matrix(self.spec.camera, t)

    def projection_matrix(self) -> np.ndarray:
        """mP for this scene's output size."""
        return poses.projection_matrix(self.spec.camera, self.size[0] / self.size[1])

    def frame_time(self, frame: int) -> float:
        """The time of frame number ``frame`` at the scene's frame rate."""
        return frame / self.spec.animation.fps

    def pass_view_projection(self, name: str, t: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """mV and mP of render pass ``name``'s camera at time ``t`` (mP at the pass's aspect ratio)."""
        p = next(p for p in self.spec.passes if p.name == name)
        return poses.view_matrix(p.camera, t), poses.projection_matrix(p.camera, p.width / p.height)

    def uniforms(self, index: int, t: float = 0.0, render_pass: str | None = None,
                 targets: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """Every uniform object ``index``'s program declares, at time ``t``: the renderer's, then the file's;
        with ``render_pass``, of its program in that pass, seen by that pass's camera. ``targets`` are the
        framebuffers the passes drew (by pass name), which uniforms naming a pass's target sample."""
        obj = self.objects[index]
        program = obj.program if render_pass is None else obj.pass_programs[render_pass]
        model = self.model_matrix(index, t)
        view, projection = (self.view_matrix(t), self.projection_matrix()) if render_pass is None else \
            self.pass_view_projection(render_pass, t)
        try:                                    # keyframes and parents multiply out only now
            if np.abs(model).max() > FLOAT32_MAX:
                raise InputError(f"the model matrix reaches {np.abs(model).max():g}, past float32's range")
            normal = tf.normal_matrix(model)
        except InputError as exc:
            raise SceneError(self.file, obj.key, f"at time {t:g}: {exc}") from None
        lights, spec = self.spec.lights, obj.spec
        given = {"mM": model, "mV": view, "mP": projection, "mN": normal,
                 "eye_world": tf.inverse_affine(view)[:3, 3], "light_direction": lights.directional.direction,
                 "light_color": lights.directional.color, "point_position": lights.point.position,
                 "point_color": lights.point.color, "ambient": lights.ambient, "albedo": spec.color[:3],
                 "specular": spec.specular, "shininess": spec.shininess, "color": spec.color}
        declared = program.uniforms
        out: dict[str, Any] = {}
        for name in declared & set(given):
            value = np.asarray(given[name], np.float64)
            slot = _uniform_slot(program, name)
            if value.ndim == 1 and len(slot.shape) == 1:      # the colour for a vec3, or a vec4 with alpha 1
                value = _fit(value[None], slot.shape[0])[0]
            out[name] = value
        out.update({k: v for k, v in _user_uniforms(obj).items() if k in declared})
        for name, ref in obj.pass_refs.items():
            if name in declared:
                out[name] = self._from_pass(ref, t, targets)
        return out

    def _from_pass(self, ref: Mapping[str, Any], t: float, targets: Mapping[str, Any] | None) -> Any:
        """A uniform taken from a render pass: its camera's matrix, or a texture of one of its targets."""
        if "matrix" in ref:
            view, projection = self.pass_view_projection(ref["pass"], t)
            return {"view": view, "projection": projection, "view_projection": projection @ view}[ref["matrix"]]
        if targets is None or ref["pass"] not in targets:
            raise SceneError(self.file, "passes", f"pass {ref['pass']!r} is sampled before it is drawn")
        settings = {k: v for k, v in ref.items() if k not in ("pass", "target")}
        return targets[ref["pass"]].texture(ref["target"], **{"mag_filter": "nearest", **settings})

    def pass_calls(self, name: str, t: float = 0.0, targets: Mapping[str, Any] | None = None) -> list[DrawCall]:
        """The draw calls of render pass ``name`` at time ``t``: its objects, in the file's order, each with
        its program in the pass, seen by the pass's camera (``targets``: the passes drawn before it)."""
        p = next(p for p in self.spec.passes if p.name == name)
        return [DrawCall(obj.pass_programs[name], obj.attributes, self.uniforms(i, t, name, targets), obj.indices,
                         obj.spec.state.mode, self._sized_state(obj, (p.width, p.height)), instances=obj.instances,
                         divisors=obj.divisors)
                for i, obj in enumerate(self.objects) if name in obj.pass_programs]

    def draw_passes(self, t: float = 0.0, backend: str = "numpy", engine: str | None = None
                    ) -> dict[str, Framebuffer]:
        """Draw the render passes (``[[passes]]``) in order at time ``t``, each into a framebuffer of its
        own, by our pipeline or (``backend="gl"``) by llvmpipe: the targets, by pass name, that later passes
        and the output's objects sample."""
        targets: dict[str, Framebuffer] = {}
        for p in self.spec.passes:
            calls = self.pass_calls(p.name, t, targets)
            fb = Framebuffer(p.width, p.height, depth=p.depth, color=p.color)
            background = (*p.background, 1.0) if len(p.background) == 3 else tuple(p.background)
            if backend == "gl":
                from pipeline.reference.draw import reference_frame

                images = reference_frame((p.width, p.height), calls, background, depth_format=p.depth,
                                         color_formats=p.color)
                for ours, theirs in zip(fb.attachments, images.attachments):
                    ours[...] = theirs
                fb.depth[...] = images.depth
            else:
                fb.clear(background, 1.0, stencil=0)
                for call in calls:
                    try:
                        call.run(fb, engine=engine)
                    except PipelineError as exc:
                        raise SceneError(self.file, f"passes.{p.name}", str(exc)) from exc
            targets[p.name] = fb
        return targets

    def draw_calls(self, t: float = 0.0, targets: Mapping[str, Any] | None = None) -> list[DrawCall]:
        """Each drawn object's draw call at time ``t``, in the file's order (group nodes draw nothing; an object
        with ``output = false`` is a draw of no vertices, glDrawArrays' count 0, so that the calls stay one an
        object).

        ``targets`` are the framebuffers of the scene's render passes (by name), which uniforms may sample;
        left out, our pipeline draws the passes first (:meth:`draw_passes`)."""
        if targets is None and self.spec.passes:
            targets = self.draw_passes(t)
        return [DrawCall(obj.program, obj.attributes, self.uniforms(i, t, targets=targets), obj.indices,
                         obj.spec.state.mode, self._sized_state(obj), instances=obj.instances, divisors=obj.divisors,
                         count=None if obj.spec.output else 0)
                for i, obj in enumerate(self.objects)]

    def _sized_state(self, obj: SceneObject, size: tuple[int, int] | None = None) -> RenderState:
        """The object's state with its scissor box (fractions of the output in the file) in pixels of this size
        (or of ``size``, a pass's)."""
        box = obj.spec.state.scissor
        if box is None:
            return obj.state
        w, h = size or self.size
        x0, y0 = round(box[0] * w), round(box[1] * h)
        return replace(obj.state, scissor=(x0, y0, round((box[0] + box[2]) * w) - x0, round((box[1] + box[3]) * h) - y0))


def load_scene(path: str | os.PathLike[str] | None = None, *, text: str | None = None) -> Scene:
    """Read, check and prepare a scene file (the bundled default scene when neither is given).

    ``text`` is scene TOML itself; relative paths in it are then taken from
    the current folder. Raises :class:`~pipeline.errors.SceneError` naming
    the file, key and value of the first problem found.
    """
    if text is not None:
        spec, file, folder = parse_scene(text), "<scene>", Path.cwd()
    else:
        p = Path(path) if path is not None else scene_path(DEFAULT_SCENE)
        spec, file, folder = read_scene_file(p), str(p), p.parent
    names = _object_names(spec, file)
    parents = _parents(spec, names, file)
    _check_groups(spec, parents, file)
    _check_keyframes(spec, file)
    _check_camera(spec.camera, file)
    _check_stencil(spec, file)
    _check_passes(spec, names, file)
    nodes = tuple(Node(names[i], f"objects[{i}]", o, poses.transform_matrix(o.transform), parents[i])
                  for i, o in enumerate(spec.objects))
    for node in nodes:
        _check_model_matrix(node, file)
    objects = tuple(_prepare(node, i, folder, file, spec.passes) for i, node in enumerate(nodes)
                    if node.spec.mesh is not None)
    return Scene(file, spec, nodes, objects, (spec.output.width, spec.output.height))


def _object_names(spec: s.SceneFile, file: str) -> list[str]:
    names: list[str] = []
    for i, obj in enumerate(spec.objects):
        name = obj.name or f"objects[{i}]"
        if name in names:
            raise SceneError(file, f"objects[{i}].name", f"{name!r} is already the name of objects[{names.index(name)}]")
        names.append(name)
    return names


def _parents(spec: s.SceneFile, names: list[str], file: str) -> list[int | None]:
    parents: list[int | None] = []
    for i, obj in enumerate(spec.objects):
        if obj.parent is None:
            parents.append(None)
            continue
        if obj.parent not in names:
            raise SceneError(file, f"objects[{i}].parent", f"no object is named {obj.parent!r}; "
                             f"the names are {', '.join(repr(n) for n in names)}")
        parents.append(names.index(obj.parent))
    for i in range(len(parents)):
        seen, j = [i], parents[i]
        while j is not None:
            if j in seen:
                cycle = " -> ".join(repr(names[k]) for k in seen[seen.index(j):] + [j])
                raise SceneError(file, f"objects[{i}].parent", f"the parents make a cycle: {cycle}")
            seen.append(j)
            j = parents[j]
    return parents


def _check_groups(spec: s.SceneFile, parents: list[int | None], file: str) -> None:
    """A group node (no mesh) draws nothing: a key saying how to draw it, or a group with no children
    (an object whose mesh was forgotten, most likely), is a mistake."""
    for i, obj in enumerate(spec.objects):
        if obj.mesh is not None:
            continue
        drawing = [k for k in s.DRAWING_KEYS if k in obj.model_fields_set]
        if drawing:
            raise SceneError(file, f"objects[{i}].{drawing[0]}", "this object has no mesh, so it is a group node "
                             "that draws nothing: give it a mesh, or leave this key out")
        if i not in parents:
            raise SceneError(file, f"objects[{i}].mesh", "missing: without a mesh this object is a group node, and "
                             "no object names it as its parent, so it would do nothing")


def _check_camera(camera: s.Camera, file: str) -> None:
    """A look_at camera must have a direction to look in, not along ``up``, at every moment it is shown:
    checked here, along the keyframes' paths too, rather than at the frame that reaches a bad pose."""
    if camera.eye is None:
        return
    up = checks.unit("up", camera.up)
    if camera.keyframes:
        _check_keyed_camera(camera, up, file)
        return
    eye, target = np.asarray(camera.eye, np.float64), np.asarray(camera.target, np.float64)
    if checks.close_points(eye, target):
        raise SceneError(file, "camera.target", f"{_plain(target)} is the eye's position too, so the camera "
                         "looks in no direction; move the target off the eye")
    if _along(target - eye, up):
        raise SceneError(file, "camera.up", f"{_plain(camera.up)} is parallel to the view direction, target - eye = "
                         f"{_plain(target - eye)}, so which way is up is undefined; give an up not along the view")


def _check_keyed_camera(camera: s.Camera, up: np.ndarray, file: str) -> None:
    """The checks of :func:`_check_camera` at each keyframe, then along the straight path between two."""
    views = [(k.time, *_keyed_look(camera, k)) for k in camera.keyframes]
    for j, (time, eye, target) in enumerate(views):
        if checks.close_points(eye, target):
            raise SceneError(file, f"camera.keyframes[{j}]", f"at time {time:g} the eye and the target are both "
                             f"{_plain(eye)}, so the camera looks in no direction")
        if _along(target - eye, up):
            raise SceneError(file, f"camera.keyframes[{j}]", f"at time {time:g} the view direction, target - eye = "
                             f"{_plain(target - eye)}, is parallel to camera.up {_plain(camera.up)}, so which way "
                             "is up is undefined")
    for j in range(len(views) - 1):
        (ta, eye_a, target_a), (tb, eye_b, target_b) = views[j], views[j + 1]
        da, db = target_a - eye_a, target_b - eye_b      # the view direction is linear in time between them
        between = f"between keyframes[{j}] (time {ta:g}) and keyframes[{j + 1}] (time {tb:g})"
        u = _zero_between(da, db)
        if u is not None:
            raise SceneError(file, "camera.keyframes", f"{between} the eye passes through the target, at time "
                             f"{ta + u * (tb - ta):g}, where the camera looks in no direction")
        u = _zero_between(np.cross(da, up), np.cross(db, up))
        if u is not None:
            raise SceneError(file, "camera.keyframes", f"{between} the view direction (target - eye) turns through "
                             f"camera.up {_plain(camera.up)}, at time {ta + u * (tb - ta):g}, where which way is up "
                             "is undefined")


def _keyed_look(camera: s.Camera, key: s.CameraKey) -> tuple[np.ndarray, np.ndarray]:
    """(eye, target) at one keyframe: its own, or the camera's where the keyframe leaves one out."""
    eye = camera.eye if key.eye is None else key.eye
    target = camera.target if key.target is None else key.target
    return np.asarray(eye, np.float64), np.asarray(target, np.float64)


def _along(direction: np.ndarray, up: np.ndarray) -> bool:
    """Whether a view direction is parallel to the unit ``up``, as :func:`pipeline.math.camera.look_at` judges."""
    return bool(np.linalg.norm(np.cross(checks.normalize(direction), up)) < cam.PARALLEL_TOLERANCE)


def _zero_between(a: np.ndarray, b: np.ndarray) -> float | None:
    """Where (0 to 1) the straight path between the non-zero vectors ``a`` and ``b`` passes through zero, if it does.

    (1 - u) a + u b is zero only when ``a`` and ``b`` point opposite ways, at u = |a| / (|a| + |b|).
    """
    na, nb = float(np.linalg.norm(a)), float(np.linalg.norm(b))
    opposite = np.dot(a, b) < 0 and np.linalg.norm(np.cross(a / na, b / nb)) < cam.PARALLEL_TOLERANCE
    return na / (na + nb) if opposite else None


def _plain(vector: tuple[float, ...] | np.ndarray) -> str:
    """A vector as an error message writes it: plain numbers, no -0, e.g. (0, -5, 0)."""
    return "(" + ", ".join(f"{round(float(x), 9) + 0.0:g}" for x in vector) + ")"


def _check_keyframes(spec: s.SceneFile, file: str) -> None:
    keyed: list[tuple[str, list[Any]]] = [("camera.keyframes", spec.camera.keyframes)]
    keyed += [(f"objects[{i}].keyframes", o.keyframes) for i, o in enumerate(spec.objects)]
    for key, keys in keyed:
        times = [k.time for k in keys]
        for j in range(1, len(times)):
            if times[j] <= times[j - 1]:
                raise SceneError(file, f"{key}[{j}].time", f"keyframe times must increase, got {times[j - 1]:g} "
                                 f"then {times[j]:g}")
        for j, k in enumerate(keys):
            rot = getattr(k, "rotate", None)
            if rot is not None and (rot.about is not None or rot.form == "line"):
                raise SceneError(file, f"{key}[{j}].rotate", "keyframe rotations turn about the origin: "
                                 "leave out 'about' and 'line' (put the centre in the transform)")
    for i, obj in enumerate(spec.objects):
        _check_keyed_scales(obj.keyframes, f"objects[{i}].keyframes", file)
        if obj.rotation_interpolation != "euler":
            continue
        forms = {(k.rotate.form, k.rotate.order) for k in obj.keyframes if k.rotate is not None}
        if len(forms) > 1 or any(f not in ("euler", "fixed") for f, _ in forms):
            raise SceneError(file, f"objects[{i}].rotation_interpolation", "'euler' interpolates angles, so every "
                             f"keyframe's rotate must be euler or fixed angles of one order; got {sorted(forms)}")


def _check_keyed_scales(keys: list[s.ObjectKey], key: str, file: str) -> None:
    """A keyframe's scale of 0, or a sign change between two keys (scale is interpolated linearly, so it passes
    through 0), flattens the object at that time: an error now, not a singular matrix at render time."""
    scales = [np.broadcast_to(np.asarray(1.0 if k.scale is None else k.scale, float), 3) for k in keys]
    for j, scale in enumerate(scales):
        if not scale.all():
            raise SceneError(file, f"{key}[{j}].scale", f"a scale of 0 flattens the object at time {keys[j].time:g}, "
                             f"got {shown(keys[j].scale)}")
        if j and np.any(np.sign(scale) != np.sign(scales[j - 1])):
            raise SceneError(file, f"{key}[{j}].scale", f"the scale changes sign from {shown(scales[j - 1])} at time "
                             f"{keys[j - 1].time:g}, so it passes through 0 (flattening the object) on the way")


def _check_stencil(spec: s.SceneFile, file: str) -> None:
    """A stencil test needs a stencil buffer: the output's depth format must have one."""
    if DEPTH_FORMATS[spec.output.depth][1]:
        return
    for i, obj in enumerate(spec.objects):
        if obj.state.stencil is not None:
            raise SceneError(file, f"objects[{i}].state.stencil", "a stencil test needs a stencil buffer: set "
                             "[output] depth = \"depth24_stencil8\" (or \"depth32f_stencil8\"); "
                             f"it is {spec.output.depth!r}")


def _check_passes(spec: s.SceneFile, names: list[str], file: str) -> None:
    """Render passes have names of their own and draw objects that are there and drawn (have a mesh)."""
    seen: list[str] = []
    for k, p in enumerate(spec.passes):
        if p.name in seen:
            raise SceneError(file, f"passes[{k}].name", f"{p.name!r} is already the name of passes[{seen.index(p.name)}]")
        seen.append(p.name)
        _check_camera(p.camera, file)
        for j, name in enumerate(p.objects):
            if name not in names:
                raise SceneError(file, f"passes[{k}].objects[{j}]", f"no object is named {name!r}; "
                                 f"the names are {', '.join(repr(n) for n in names)}")
            if spec.objects[names.index(name)].mesh is None:
                raise SceneError(file, f"passes[{k}].objects[{j}]", f"{name!r} is a group node: it draws nothing")
    in_passes = {name for p in spec.passes for name in p.objects}
    for i, obj in enumerate(spec.objects):
        if not obj.output and obj.mesh is not None and obj.name not in in_passes:
            raise SceneError(file, f"objects[{i}].output", f"{shown(obj.name) if obj.name else 'this object'} is drawn neither into the "
                             f"output (output = false) nor in a render pass (no pass names it)")


PASS_MATRICES = ("view", "projection", "view_projection")
# What a uniform may say of a pass's target besides which it is: the sampler state of the texture it is read as.
PASS_TEXTURE_KEYS = ("min_filter", "mag_filter", "wrap_s", "wrap_t", "border_color", "compare_mode", "compare_func")


def _pass_refs(spec: s.SceneObject, program: Program, passes: list[s.RenderPass], file: str,
               key: str) -> dict[str, dict[str, Any]]:
    """The uniforms that name a render pass: a target of it for a sampler, a matrix of its camera for a mat4;
    each checked against the passes and the uniform's type."""
    out: dict[str, dict[str, Any]] = {}
    for name, value in spec.uniforms.items():
        if not (isinstance(value, dict) and "pass" in value) or name not in program.uniforms:
            continue
        where = f"{key}.uniforms.{name}"
        p = next((p for p in passes if p.name == value["pass"]), None)
        if p is None:
            raise SceneError(file, f"{where}.pass", f"no render pass is named {shown(value['pass'])}; the passes are "
                             f"{', '.join(repr(q.name) for q in passes) or 'none'}")
        slot = _uniform_slot(program, name)
        if slot.dtype.kind == "O":
            target = value.get("target")
            if target != "depth" and not (isinstance(target, int) and not isinstance(target, bool)
                                          and 0 <= target < len(p.color)):
                raise SceneError(file, f"{where}.target", f"\"depth\" or a colour target of pass {p.name!r} "
                                 f"(0 to {len(p.color) - 1}), got {shown(target)}")
            unknown = sorted(set(value) - {"pass", "target", *PASS_TEXTURE_KEYS})
            if unknown:
                raise SceneError(file, f"{where}.{unknown[0]}", f"not a setting of a pass's target; they are "
                                 f"{', '.join(PASS_TEXTURE_KEYS)}")
            fmt = "depth_component32f" if target == "depth" else p.color[target]
            settings = {k: v for k, v in value.items() if k in PASS_TEXTURE_KEYS}
            try:                  # the settings checked now, on a texel of the target's format
                Texture(np.zeros((1, 1, COLOR_FORMATS[fmt][0] if fmt in COLOR_FORMATS else 1),
                                 COLOR_FORMATS[fmt][1] if fmt in COLOR_FORMATS else np.float32), format=fmt,
                        **{"min_filter": "nearest", **settings})
            except (PipelineError, TypeError) as exc:
                raise SceneError(file, where, str(exc)) from None
        elif slot.glsl_type == "mat4":
            if value.get("matrix") not in PASS_MATRICES or set(value) != {"pass", "matrix"}:
                raise SceneError(file, f"{where}.matrix", f"a mat4 from a pass is {{ pass, matrix }} with matrix one "
                                 f"of {', '.join(PASS_MATRICES)}, got {toml_text(value)}")
        else:
            raise SceneError(file, where, f"a {slot.glsl_type} cannot come from a pass: a sampler takes a target, "
                             "a mat4 a matrix")
        out[name] = dict(value)
    return out


def _prepare(node: Node, index: int, folder: Path, file: str, passes: list[s.RenderPass]) -> SceneObject:
    """The drawn object of node ``index``: its mesh read, its program linked (and its program in each pass
    that draws it), its uniforms checked."""
    spec, key = node.spec, node.key
    mesh = _mesh(spec.mesh, folder, file, f"{key}.mesh")  # type: ignore[arg-type]
    program = _program(spec, folder, file, key)
    per_instance, divisors = _instance_attributes(spec, program, file, key)
    attributes = _attributes(mesh, spec, program, file, key, set(per_instance)) | per_instance
    refs = _pass_refs(spec, program, passes, file, key)
    textures = _textures(spec, program, folder, file, key, set(refs))
    _check_user_uniforms(spec, program, file, key, set(textures) | set(refs))
    pass_programs = {}
    for k, p in enumerate(passes):
        if node.name in p.objects:
            where = f"passes[{k}]"
            pass_program = _program(spec, folder, file, where, p.fragment_shader)
            missing = sorted(pass_program.uniforms - set(RENDERER_UNIFORMS) - set(spec.uniforms)
                             - set(pass_program.uniform_defaults))
            if missing:
                raise SceneError(file, f"{where}.fragment_shader", f"object {node.name!r} in this pass declares "
                                 f"uniform {missing[0]!r}, which neither the renderer nor the object gives")
            _pass_refs(spec, pass_program, passes, file, key)
            pass_programs[p.name] = pass_program
    mode = spec.state.mode
    indices = mesh.triangles.reshape(-1) if mode == "triangles" else (mesh.edges().reshape(-1) if mode == "lines" else None)
    st = spec.state
    blend = None if st.blend is False else (Blend() if st.blend is True else Blend(**st.blend.model_dump()))
    stencil, back = (None if t is None else Stencil(**t.model_dump()) for t in (st.stencil, st.stencil_back))
    state = RenderState(depth_test=None if st.depth_test == "none" else st.depth_test, depth_write=st.depth_write,
                        cull=st.cull, front_face=st.front_face, blend=blend, point_size=st.point_size,
                        line_width=st.line_width, polygon_mode=st.polygon_mode, provoking_vertex=st.provoking_vertex,
                        stencil=stencil, stencil_back=back, polygon_offset=st.polygon_offset,
                        polygon_offset_modes=st.polygon_offset_modes, depth_clamp=st.depth_clamp,
                        multisample=st.multisample)
    return SceneObject(node.name, key, spec, index, mesh, program, attributes, indices, state, textures,
                       1 if spec.instances is None else spec.instances.total, divisors, refs, pass_programs)


def _mesh(source: str | s.MeshSource, folder: Path, file: str, key: str) -> Mesh:
    if isinstance(source, str):
        if source not in s.BUILTIN_MESHES and not (folder / source).is_file():
            raise SceneError(file, key, _no_mesh_named(source, folder))
        source = s.MeshSource(shape=source) if source in s.BUILTIN_MESHES else s.MeshSource(file=source)
    try:
        if source.shape is not None:
            return _builtin(source.shape, source.resolution)
        if source.example is not None:
            return example(source.example)
        return read(folder / source.file)  # type: ignore[operator]
    except PipelineError as exc:
        raise SceneError(file, key, str(exc)) from None


def _no_mesh_named(name: str, folder: Path) -> str:
    """Why ``mesh = name`` names nothing, with the built-in meshes and the nearest of them to a bare name."""
    near = [] if Path(name).suffix else difflib.get_close_matches(name, s.BUILTIN_MESHES, n=1)
    hint = f" (did you mean {near[0]!r}?)" if near else ""
    return f"no such file {str(folder / name)!r}; the built-in meshes are {', '.join(s.BUILTIN_MESHES)}{hint}"


@lru_cache(maxsize=32)
def _builtin(shape: str, resolution: int | None) -> Mesh:
    return builtin(shape, resolution)


def _shader_file(name: str, folder: Path) -> Path:
    """A shader named in a scene: relative to the scene file's folder, else a bundled one."""
    local = folder / name
    return local if local.is_file() else data_dir("shaders") / name


def _program(spec: s.SceneObject, folder: Path, file: str, key: str, fragment: str | None = None) -> Program:
    """The object's program: its shaders, or its vertex (and geometry) shader and ``fragment`` (a pass's
    fragment shader)."""
    paths: dict[str, Path | None] = {"geometry_shader": None}
    for stage_key in ("vertex_shader", "geometry_shader", "fragment_shader"):
        name = fragment if stage_key == "fragment_shader" and fragment is not None else getattr(spec, stage_key)
        if name is None:
            continue
        path = _shader_file(name, folder)
        if not path.is_file():
            raise SceneError(file, f"{key}.{stage_key}", f"no shader file {name!r} next to the scene or "
                             f"among the bundled shaders ({', '.join(sorted(p.name for p in data_dir('shaders').iterdir()))})")
        paths[stage_key] = path
    try:
        program = _compiled(paths["vertex_shader"], paths["geometry_shader"], paths["fragment_shader"])
    except PipelineError as exc:
        raise SceneError(file, key, str(exc)) from None
    if program.geometry is not None:
        try:
            check_draw_mode(program.geometry, spec.state.mode)
        except PipelineError as exc:
            raise SceneError(file, f"{key}.geometry_shader", str(exc)) from None
    return program


@lru_cache(maxsize=64)
def _compiled(vertex: Path, geometry: Path | None, fragment: Path) -> Program:
    return Program(vertex, fragment) if geometry is None else Program(vertex, geometry, fragment)


def _instance_attributes(spec: s.SceneObject, program: Program, file: str,
                         key: str) -> tuple[dict[str, np.ndarray], dict[str, int]]:
    """The per-instance arrays of ``instances`` (a grid's ``iOffset`` included) and their divisors; each must be
    an input of the vertex shader, with rows for every instance."""
    inst = spec.instances
    if inst is None:
        return {}, {}
    arrays: dict[str, np.ndarray] = {}
    if inst.grid is not None:
        nx, ny, nz = inst.grid
        cells = np.stack(np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij"), -1)
        cells = cells.transpose(2, 1, 0, 3).reshape(-1, 3)         # x fastest, then y, then z
        arrays["iOffset"] = ((cells - (np.array(inst.grid) - 1) / 2) * np.array(inst.spacing)).astype(np.float32)
    inputs = program.vertex.interface.inputs
    for name, rows in inst.attributes.items():
        where = f"{key}.instances.attributes.{name}"
        if name not in inputs or inputs[name].builtin:
            raise SceneError(file, where, f"not an input of {spec.vertex_shader}; its inputs are "
                             f"{', '.join(n for n, sl in inputs.items() if not sl.builtin)}")
        widths = {len(r) if isinstance(r, list) else 1 for r in rows}
        if len(widths) != 1 or not 1 <= next(iter(widths)) <= 4:
            raise SceneError(file, where, "each row must be a number or a list of the same 1 to 4 numbers")
        divisor = inst.divisors.get(name, 1)
        needed = -(-inst.total // divisor)
        if len(rows) < needed:
            raise SceneError(file, where, f"{len(rows)} rows; {inst.total} instances, a row per {divisor}, need {needed}")
        arrays[name] = np.asarray(rows, np.float32).reshape(len(rows), -1)
    if "iOffset" in arrays and "iOffset" not in inputs:
        raise SceneError(file, f"{key}.instances.grid", f"{spec.vertex_shader} has no input iOffset to "
                         "place each cell's instance with (the bundled instanced.vert has)")
    return arrays, {name: inst.divisors.get(name, 1) for name in arrays}


def _attributes(mesh: Mesh, spec: s.SceneObject, program: Program, file: str, key: str,
                per_instance: set[str] | frozenset[str] = frozenset()) -> dict[str, np.ndarray]:
    """The mesh's arrays under the names the vertex shader reads (vertex fetch completes components as GL does);
    ``per_instance`` inputs come from the object's instances instead."""
    n = len(mesh.positions)
    color = np.asarray(spec.color, np.float32)
    arrays = {"positions": mesh.positions, "normals": mesh.normals,
              "colors": mesh.colors if mesh.colors is not None else np.broadcast_to(color, (n, len(color))),
              "texcoords": mesh.texcoords if mesh.texcoords is not None else np.zeros((n, 2), np.float32)}
    by_name = {name: arrays[kind] for kind, names in ATTRIBUTE_NAMES.items() for name in names}
    out = {}
    for name, slot in program.vertex.interface.inputs.items():
        if slot.builtin or name in per_instance:
            continue
        if name not in by_name or slot.dtype.kind != "f":
            known = ", ".join(f"{'/'.join(v)}" for v in ATTRIBUTE_NAMES.values())
            raise SceneError(file, f"{key}.vertex_shader", f"input {name!r} ({slot.glsl_type}) of "
                             f"{program.vertex.source.name} is not one a scene mesh gives; it gives {known}")
        out[name] = by_name[name]
    return out


def _fit(a: np.ndarray, n: int) -> np.ndarray:
    """(N, k) values as (N, n) float32: extra components dropped, missing ones from (0, 0, 0, 1), as for attributes."""
    a = np.asarray(a, np.float32)
    fitted = np.empty((len(a), n), np.float32)
    fitted[:] = np.asarray(DEFAULT_CURRENT[:n], np.float32)
    k = min(n, a.shape[1])
    fitted[:, :k] = a[:, :k]
    return fitted


def _uniform_slot(program: Program, name: str):
    """The uniform ``name`` as the first stage declaring it has it (vertex, geometry, fragment: linked, they
    agree)."""
    return next(shader.interface.uniforms[name] for shader in program.shaders if name in shader.interface.uniforms)


def _user_uniforms(obj: SceneObject) -> dict[str, Any]:
    return {name: obj.textures[name] if name in obj.textures else np.asarray(value, _uniform_slot(obj.program, name).dtype)
            for name, value in obj.spec.uniforms.items() if name not in obj.pass_refs and name in obj.program.uniforms}


# What a scene may say of a texture besides its file: pipeline.Texture's own keywords.
TEXTURE_KEYS = ("format", "min_filter", "mag_filter", "wrap_s", "wrap_t", "border_color", "mipmaps", "base_level",
                "max_level", "min_lod", "max_lod", "lod_bias")


def _textures(spec: s.SceneObject, program: Program, folder: Path, file: str, key: str,
              from_passes: set[str]) -> dict[str, Texture]:
    """The sampler uniforms' textures: an image file name (next to the scene), or a table of its ``file``
    and Texture's keywords; mipmaps are generated unless ``mipmaps = false`` (``from_passes``: those a
    render pass gives instead)."""
    out = {}
    for name, value in spec.uniforms.items():
        if name not in program.uniforms or _uniform_slot(program, name).dtype.kind != "O" or name in from_passes:
            continue
        where = f"{key}.uniforms.{name}"
        table = {"file": value} if isinstance(value, str) else value
        if not isinstance(table, dict) or not isinstance(table.get("file"), str):
            raise SceneError(file, where, f"a {_uniform_slot(program, name).glsl_type} takes an image file name or a "
                             f"table with 'file' and texture settings ({', '.join(TEXTURE_KEYS)}), got {value!r}")
        unknown = sorted(set(table) - {"file", *TEXTURE_KEYS})
        if unknown:
            raise SceneError(file, f"{where}.{unknown[0]}", f"not a texture setting; they are {', '.join(TEXTURE_KEYS)}")
        settings = {k: v for k, v in table.items() if k != "file"}
        mipmaps = settings.pop("mipmaps", True)
        if not isinstance(mipmaps, bool):
            raise SceneError(file, f"{where}.mipmaps", f"true (generate them) or false, got {mipmaps!r}")
        settings.setdefault("min_filter", "linear_mipmap_linear" if mipmaps else "linear")
        try:
            out[name] = Texture.from_file(folder / table["file"], mipmaps="generate" if mipmaps else None, **settings)
        except (PipelineError, TypeError) as exc:
            raise SceneError(file, where, str(exc)) from None
    return out


def _check_user_uniforms(spec: s.SceneObject, program: Program, file: str, key: str, textures: set[str]) -> None:
    declared = program.uniforms
    for name, value in spec.uniforms.items():
        where = f"{key}.uniforms.{name}"
        if name not in declared:
            raise SceneError(file, where, f"neither {program.vertex.source.name} nor {program.fragment.source.name} "
                             f"declares a uniform {name!r}; they declare {', '.join(sorted(declared))}")
        if name in textures:
            continue
        slot = _uniform_slot(program, name)
        try:
            array = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            raise SceneError(file, where, f"{slot.glsl_type} needs numbers, got {value!r}") from None
        lo, hi = _uniform_range(slot.dtype)
        if array.shape != slot.shape or not np.all(np.isfinite(array)) or not np.all((lo <= array) & (array <= hi)) or (
                slot.dtype.kind in "iub" and not np.all(array == np.round(array))):
            whole = slot.dtype.kind in "iub"
            what = ("one integer" if whole else "one number") if slot.shape == () else \
                f"shape {slot.shape} of {'integers' if whole else 'numbers'}"
            within = f"in [{int(lo)}, {int(hi)}]" if whole else f"finite, at most {hi:.8g} in magnitude (float32)"
            raise SceneError(file, where, f"{slot.glsl_type} needs {what}, {within}; got {toml_text(value)}")
    missing = sorted(declared - set(RENDERER_UNIFORMS) - set(spec.uniforms) - set(program.uniform_defaults))
    if missing:
        slot = _uniform_slot(program, missing[0])
        hint = "an image file name" if slot.dtype.kind == "O" else "its value"
        raise SceneError(file, f"{key}.uniforms", f"the shaders declare uniform {missing[0]!r} ({slot.glsl_type}), "
                         f"which the renderer does not fill in: give {hint} here")


def _uniform_range(dtype: np.dtype) -> tuple[float, float]:
    """The values a uniform of ``dtype`` holds: its integer type's, a bool's 0 and 1, float32's finite ones."""
    if dtype.kind == "b":
        return 0.0, 1.0
    if dtype.kind in "iu":
        return float(np.iinfo(dtype).min), float(np.iinfo(dtype).max)
    return -FLOAT32_MAX, FLOAT32_MAX


def _check_model_matrix(node: Node, file: str) -> None:
    """A model matrix that is singular, or looks transposed, is an error at load time rather than a blank image."""
    m = node.transform
    key = f"{node.key}.transform"
    if not np.all(np.isfinite(m)):
        raise SceneError(file, key, "the transform is not finite")
    if not np.allclose(m[3], [0, 0, 0, 1]) and np.allclose(m[:, 3], [0, 0, 0, 1]) and np.any(m[3, :3] != 0):
        raise SceneError(file, key, f"the matrix's last row is {m[3].tolist()} and its last column (0, 0, 0, 1): "
                         "it looks transposed (written column-major?); write it row by row, as on paper")
    if np.abs(m).max() > FLOAT32_MAX:
        raise SceneError(file, key, f"the transform reaches {np.abs(m).max():g}, past float32's range "
                         f"({FLOAT32_MAX:g}), in which GL's mat4 uniform holds it: {shown(m)}")
    biggest = float(np.abs(m[:3, :3]).max())   # divided out, so that the determinant cannot overflow
    if biggest == 0 or abs(np.linalg.det(m[:3, :3] / biggest)) * min(1.0, biggest) ** 3 < 1e-12:
        raise SceneError(file, key, f"the transform is singular (it flattens the object): {shown(np.round(m, 6))}")
