"""The scene file's format, as pydantic models: one class per TOML table.

The models only say what may be written and check each value on its own
(types, ranges, the one-of choices); what a value means (matrices, meshes,
shaders) is worked out in :mod:`pipeline.scene.scene`. Every table forbids
unknown keys, so a misspelt key is an error that names the nearest valid one.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, Strict, field_validator, model_validator

from pipeline.gl.framebuffer import COLOR_FORMATS, DEPTH_FORMATS, MAX_SAMPLES, MAX_SIZE
from pipeline.gl.state import (
    BLEND_EQUATIONS,
    BLEND_FACTORS,
    CULL_MODES,
    DEPTH_FUNCS,
    POLYGON_MODES,
    PROVOKING_VERTICES,
    STENCIL_FUNCS,
    STENCIL_OPS,
)
from pipeline.math.checks import close_points
from pipeline.math.orientation import EULER_ORDERS

Number = Annotated[float, Strict(), Field(allow_inf_nan=False)]
Vec3 = tuple[Number, Number, Number]
Vec4 = tuple[Number, Number, Number, Number]
Unit = Annotated[float, Strict(), Field(ge=0.0, le=1.0)]
Color = tuple[Unit, Unit, Unit] | tuple[Unit, Unit, Unit, Unit]
Size = Annotated[int, Strict(), Field(ge=1, le=MAX_SIZE)]
Matrix4 = tuple[Vec4, Vec4, Vec4, Vec4]

BUILTIN_MESHES = ("cube", "sphere", "plane", "cylinder", "cone", "torus", "arrow", "axes")
MODES = ("points", "lines", "line_strip", "line_loop", "triangles", "triangle_strip", "triangle_fan")


class Table(BaseModel):
    """A TOML table: unknown keys are errors."""

    model_config = ConfigDict(extra="forbid", frozen=True)


def _exactly_one(table: BaseModel, keys: tuple[str, ...], what: str) -> str:
    given = [k for k in keys if getattr(table, k) is not None]
    if len(given) != 1:
        raise ValueError(f"{what} needs exactly one of {', '.join(keys)}; got "
                         f"{', '.join(given) if given else 'none'}")
    return given[0]


class Rotation(Table):
    """One rotation, in any of the lecture's forms, optionally about a point.

    ``euler``: intrinsic angles (degrees) about the moving axes, in ``order``;
    ``fixed``: extrinsic angles about the world's axes, in ``order``;
    ``axis`` and ``angle``: axis-angle; ``quaternion``: (x, y, z, w);
    ``line`` and ``angle``: about the line through two points, turning
    counter-clockwise seen from the second point looking at the first;
    ``x``, ``y`` or ``z``: about one coordinate axis. ``about`` moves the
    centre of rotation from the origin to that point.
    """

    euler: Vec3 | None = None
    fixed: Vec3 | None = None
    order: Literal[EULER_ORDERS] = "xyz"   # type: ignore[valid-type]
    axis: Vec3 | None = None
    angle: Number | None = None
    quaternion: Vec4 | None = None
    line: tuple[Vec3, Vec3] | None = None
    x: Number | None = None
    y: Number | None = None
    z: Number | None = None
    about: Vec3 | None = None

    @field_validator("axis")
    @classmethod
    def _axis_has_length(cls, axis: Vec3 | None) -> Vec3 | None:
        """A zero axis gives no direction to turn about (the math library would refuse it at render time)."""
        if axis is not None and not any(axis):
            raise ValueError("all 3 components are 0, so it gives no direction to turn about")
        return axis

    @field_validator("quaternion")
    @classmethod
    def _quaternion_has_length(cls, q: Vec4 | None) -> Vec4 | None:
        """The zero quaternion is no rotation: only its direction in 4D, once normalised, is one."""
        if q is not None and not any(q):
            raise ValueError("all 4 components are 0, so it is no rotation (a quaternion needs a non-zero length)")
        return q

    @field_validator("line")
    @classmethod
    def _two_points(cls, value: tuple[Vec3, Vec3] | None) -> tuple[Vec3, Vec3] | None:
        """A line needs two distinct points to have a direction."""
        if value is not None and close_points(np.asarray(value[0]), np.asarray(value[1])):
            raise ValueError("its two points are the same point, so they give no direction to turn about")
        return value

    @model_validator(mode="after")
    def _one_form(self) -> Rotation:
        form = _exactly_one(self, ("euler", "fixed", "axis", "quaternion", "line", "x", "y", "z"), "a rotation")
        if form in ("axis", "line") and self.angle is None:
            raise ValueError(f"a rotation about {'an axis' if form == 'axis' else 'a line'} needs 'angle' (degrees)")
        if form not in ("axis", "line") and self.angle is not None:
            raise ValueError("'angle' goes with 'axis' or 'line' only")
        if form == "line" and self.about is not None:
            raise ValueError("a rotation about a line already has its centre: leave out 'about'")
        return self

    @property
    def form(self) -> str:
        """Which of the forms this rotation is written in."""
        return next(k for k in ("euler", "fixed", "axis", "quaternion", "line", "x", "y", "z")
                    if getattr(self, k) is not None)


class Scale(Table):
    """A scale by ``factor`` (one number, or one per axis) about the point ``about`` (default the origin)."""

    factor: Number | Vec3
    about: Vec3 | None = None


class Transform(Table):
    """One step of a model transform: M = matrix, or T R S of the keys given (S first, as the lecture writes).

    A list of steps composes as written: [A, B, C] is A B C, so C acts first.
    ``matrix`` is written row by row, as on paper (m[row][col]).
    """

    translate: Vec3 | None = None
    rotate: Rotation | None = None
    scale: Number | Vec3 | Scale | None = None
    matrix: Matrix4 | None = None

    @model_validator(mode="after")
    def _matrix_alone(self) -> Transform:
        if self.matrix is not None and any(v is not None for v in (self.translate, self.rotate, self.scale)):
            raise ValueError("'matrix' is a whole transform: give it in a step of its own")
        return self


class Perspective(Table):
    """gluPerspective: vertical field of view in degrees; the aspect ratio comes from the output size."""

    fovy: Annotated[float, Strict(), Field(gt=0.0, lt=180.0)] = 45.0
    near: Annotated[float, Strict(), Field(gt=0.0, allow_inf_nan=False)] = 0.1
    far: Annotated[float, Strict(), Field(gt=0.0, allow_inf_nan=False)] = 100.0

    @model_validator(mode="after")
    def _far_beyond_near(self) -> Perspective:
        if self.far <= self.near:
            raise ValueError(f"far ({self.far:g}) must be greater than near ({self.near:g})")
        return self


class Orthographic(Table):
    """glOrtho: ``height`` of the view (width from the output's aspect), or left/right/bottom/top."""

    height: Annotated[float, Strict(), Field(gt=0.0, allow_inf_nan=False)] | None = None
    left: Number | None = None
    right: Number | None = None
    bottom: Number | None = None
    top: Number | None = None
    near: Number = 0.1
    far: Number = 100.0

    @model_validator(mode="after")
    def _extents(self) -> Orthographic:
        sides = [getattr(self, k) is not None for k in ("left", "right", "bottom", "top")]
        if not ((self.height is not None and not any(sides)) or (self.height is None and all(sides))):
            raise ValueError("an orthographic camera needs either 'height' or all of left, right, bottom, top")
        if self.far == self.near:
            raise ValueError("near and far must differ")
        return self


class CameraKey(Table):
    """The camera at one time of an animation: eye and target (linear), or position and rotation (slerp)."""

    time: Number
    eye: Vec3 | None = None
    target: Vec3 | None = None
    position: Vec3 | None = None
    rotate: Rotation | None = None


class Camera(Table):
    """Where the camera is: ``eye``/``target``/``up`` (look_at), or ``position`` and ``rotate``.

    A camera posed by ``rotate`` looks down its own -z with +y up, as GL's
    view space does; the view matrix is the inverse of that pose.
    """

    eye: Vec3 | None = None
    target: Vec3 | None = None
    up: Vec3 = (0.0, 1.0, 0.0)
    position: Vec3 | None = None
    rotate: Rotation | None = None
    perspective: Perspective | None = None
    orthographic: Orthographic | None = None
    keyframes: list[CameraKey] = []

    @field_validator("up")
    @classmethod
    def _up_has_length(cls, up: Vec3) -> Vec3:
        """The zero vector points nowhere, so it cannot say which way is up."""
        if not any(up):
            raise ValueError("all 3 components are 0, so it says no direction is up")
        return up

    @model_validator(mode="after")
    def _one_pose(self) -> Camera:
        look = self.eye is not None or self.target is not None
        posed = self.position is not None or self.rotate is not None
        if look == posed:
            raise ValueError("a camera needs either eye and target (look_at) or position and rotate")
        if look and (self.eye is None or self.target is None):
            raise ValueError("look_at needs both 'eye' and 'target'")
        if posed and (self.position is None or self.rotate is None):
            raise ValueError("a camera posed by position and rotate needs both 'position' and 'rotate'")
        if self.perspective is not None and self.orthographic is not None:
            raise ValueError("a camera is either perspective or orthographic, not both")
        for i, key in enumerate(self.keyframes):
            if look and (key.position is not None or key.rotate is not None):
                raise ValueError(f"keyframes[{i}]: this camera is posed by eye and target; key those")
            if posed and (key.eye is not None or key.target is not None):
                raise ValueError(f"keyframes[{i}]: this camera is posed by position and rotate; key those")
        return self


class DirectionalLight(Table):
    """Light from far away: ``direction`` is the way it travels, in world space."""

    direction: Vec3 = (-1.0, -2.0, -1.5)
    color: tuple[Number, Number, Number] = (1.0, 1.0, 1.0)


class PointLight(Table):
    """Light from a point in world space, falling off as 1 / (1 + d^2)."""

    position: Vec3 = (0.0, 3.0, 3.0)
    color: tuple[Number, Number, Number] = (0.0, 0.0, 0.0)


class Lights(Table):
    """The lights the bundled lit shaders read: ambient, one directional and one point light."""

    ambient: tuple[Number, Number, Number] = (0.15, 0.15, 0.15)
    directional: DirectionalLight = DirectionalLight()
    point: PointLight = PointLight()


class MeshSource(Table):
    """Where an object's triangles come from: a built-in ``shape``, a ``file``, or a pyvista ``example``.

    ``resolution`` sets the number of segments of a curved built-in shape.
    """

    shape: Literal[BUILTIN_MESHES] | None = None   # type: ignore[valid-type]
    file: str | None = None
    example: Literal["ant", "airplane", "nut", "sphere", "globe"] | None = None
    resolution: Annotated[int, Strict(), Field(ge=3, le=4096)] | None = None

    @model_validator(mode="after")
    def _one_source(self) -> MeshSource:
        source = _exactly_one(self, ("shape", "file", "example"), "a mesh")
        if self.resolution is not None and source != "shape":
            raise ValueError("'resolution' goes with a built-in 'shape' only")
        return self


class BlendSpec(Table):
    """glBlendFuncSeparate and glBlendEquationSeparate, in GL's names (lower case)."""

    src_rgb: Literal[BLEND_FACTORS] = "src_alpha"            # type: ignore[valid-type]
    dst_rgb: Literal[BLEND_FACTORS] = "one_minus_src_alpha"  # type: ignore[valid-type]
    src_alpha: Literal[BLEND_FACTORS] = "one"                # type: ignore[valid-type]
    dst_alpha: Literal[BLEND_FACTORS] = "one_minus_src_alpha"  # type: ignore[valid-type]
    equation_rgb: Literal[BLEND_EQUATIONS] = "add"           # type: ignore[valid-type]
    equation_alpha: Literal[BLEND_EQUATIONS] = "add"         # type: ignore[valid-type]


Byte = Annotated[int, Strict(), Field(ge=0, le=255)]


class StencilSpec(Table):
    """glStencilFunc, glStencilOp and glStencilMask of one face (see :class:`pipeline.gl.state.Stencil`)."""

    func: Literal[STENCIL_FUNCS] = "always"                   # type: ignore[valid-type]
    ref: Byte = 0
    value_mask: Byte = 0xFF
    sfail: Literal[STENCIL_OPS] = "keep"                     # type: ignore[valid-type]
    dpfail: Literal[STENCIL_OPS] = "keep"                    # type: ignore[valid-type]
    dppass: Literal[STENCIL_OPS] = "keep"                    # type: ignore[valid-type]
    write_mask: Byte = 0xFF


Fraction = Annotated[float, Strict(), Field(ge=0.0, le=1.0)]


class StateSpec(Table):
    """The render state of one object's draw (see :class:`pipeline.gl.state.RenderState`).

    ``scissor`` is (x, y, width, height) as fractions of the output's width
    and height (so that it holds at any size), rounded to whole pixels.
    """

    mode: Literal[MODES] = "triangles"                       # type: ignore[valid-type]
    depth_test: Literal[DEPTH_FUNCS + ("none",)] = "less"    # type: ignore[valid-type]
    depth_write: bool = True
    cull: Literal[CULL_MODES] = "back"                       # type: ignore[valid-type]
    front_face: Literal["ccw", "cw"] = "ccw"
    blend: bool | BlendSpec = False
    point_size: Annotated[float, Strict(), Field(gt=0.0, le=255.0)] = 1.0
    line_width: Annotated[float, Strict(), Field(gt=0.0, le=255.0)] = 1.0
    polygon_mode: Literal[POLYGON_MODES] = "fill"                # type: ignore[valid-type]
    provoking_vertex: Literal[PROVOKING_VERTICES] = "last"       # type: ignore[valid-type]
    scissor: tuple[Fraction, Fraction, Fraction, Fraction] | None = None
    stencil: StencilSpec | None = None
    stencil_back: StencilSpec | None = None
    polygon_offset: tuple[Number, Number] | None = None
    polygon_offset_modes: tuple[Literal[POLYGON_MODES], ...] = ("fill",)   # type: ignore[valid-type]
    depth_clamp: bool = False
    multisample: bool = True                                  # GL_MULTISAMPLE, with [output] samples

    @model_validator(mode="after")
    def _back_needs_front(self) -> StateSpec:
        if self.stencil_back is not None and self.stencil is None:
            raise ValueError("'stencil_back' needs 'stencil' (the stencil test is on when 'stencil' is given)")
        if len(set(self.polygon_offset_modes)) != len(self.polygon_offset_modes):
            raise ValueError(f"'polygon_offset_modes' names a mode twice: {list(self.polygon_offset_modes)}")
        if self.polygon_offset is None and self.polygon_offset_modes != ("fill",):
            raise ValueError("'polygon_offset_modes' needs 'polygon_offset' (factor and units)")
        return self


MAX_INSTANCES = 1_000_000
Row = Number | list[Number]


class Instances(Table):
    """Instancing (glDrawElementsInstanced): the mesh drawn ``count`` times, or once per cell of a ``grid``
    of (x, y, z) cells ``spacing`` apart, centred on the model's origin, x fastest (the per-instance input
    ``iOffset`` then holds each cell's centre). ``attributes`` are more per-instance inputs, one row per
    instance, or per ``divisors[name]`` instances (glVertexAttribDivisor, default 1)."""

    count: Annotated[int, Strict(), Field(ge=1, le=MAX_INSTANCES)] | None = None
    grid: tuple[Annotated[int, Strict(), Field(ge=1, le=1000)], Annotated[int, Strict(), Field(ge=1, le=1000)],
                Annotated[int, Strict(), Field(ge=1, le=1000)]] | None = None
    spacing: Vec3 = (1.0, 1.0, 1.0)
    attributes: dict[str, Annotated[list[Row], Field(min_length=1)]] = {}
    divisors: dict[str, Annotated[int, Strict(), Field(ge=1)]] = {}

    @model_validator(mode="after")
    def _one_form(self) -> Instances:
        _exactly_one(self, ("count", "grid"), "instances")
        if self.grid is not None and int(np.prod(self.grid)) > MAX_INSTANCES:
            raise ValueError(f"a grid of {self.grid} is more than {MAX_INSTANCES} instances")
        if self.count is not None and "spacing" in self.model_fields_set:
            raise ValueError("'spacing' goes with 'grid' only")
        for name in self.divisors:
            if name not in self.attributes:
                raise ValueError(f"divisors names {name!r}, which is not one of the attributes "
                                 f"({', '.join(self.attributes) or 'none'})")
        return self

    @property
    def total(self) -> int:
        """How many instances are drawn."""
        return self.count if self.count is not None else int(np.prod(self.grid))   # type: ignore[arg-type]


class ObjectKey(Table):
    """An object's pose at one time of its animation (any key left out holds its identity value)."""

    time: Number
    translate: Vec3 | None = None
    rotate: Rotation | None = None
    scale: Number | Vec3 | None = None


# The keys of an object that say how it is drawn: a group node (no mesh) draws nothing, so takes none of them.
DRAWING_KEYS = ("color", "specular", "shininess", "vertex_shader", "geometry_shader", "fragment_shader", "uniforms",
                "state", "instances")


class SceneObject(Table):
    """One mesh drawn with one program, or, with no ``mesh``, a group node that draws nothing.

    The model matrix is ``transform`` (a step or a list of steps) and, when
    there are keyframes, the animated pose K(t) = T(t) R(t) S(t): inside the
    transform (M = transform * K(t), ``keyframes_space = "model"``) or in the
    parent's space, outside it (M = K(t) * transform, ``"parent"``). With a
    ``parent``, world = parent's world * M, a group's children included.
    ``output = false``: drawn only in the render passes that name it, not into the
    output (a deferred renderer's geometry, drawn into its G-buffer alone).
    """

    name: str | None = None
    mesh: Literal[BUILTIN_MESHES] | MeshSource | str | None = None      # type: ignore[valid-type]
    color: Color = (0.8, 0.8, 0.8)
    specular: tuple[Number, Number, Number] = (0.3, 0.3, 0.3)
    shininess: Annotated[float, Strict(), Field(gt=0.0, le=4096.0)] = 32.0
    transform: Transform | list[Transform] = Transform()
    parent: str | None = None
    vertex_shader: str = "better.vert"
    geometry_shader: str | None = None       # between the vertex shader and clipping, where named
    fragment_shader: str = "lit.frag"
    uniforms: dict[str, Any] = {}
    state: StateSpec = StateSpec()
    instances: Instances | None = None
    keyframes: list[ObjectKey] = []
    keyframes_space: Literal["model", "parent"] = "model"
    rotation_interpolation: Literal["slerp", "lerp", "euler"] = "slerp"
    output: bool = True


class Output(Table):
    """The image: size in pixels, the colour it is cleared to (RGB or RGBA in [0, 1]), the depth buffer's
    format (one with stencil for objects with a stencil test), the colour targets' formats (the first is
    the picture, 8-bit RGBA; the others more render targets, ``layout(location = n) out``, saved as EXR) and
    its samples (0: one a pixel; 1 to 4: llvmpipe's 4, drawn multisampled and resolved as glBlitFramebuffer
    resolves; with the picture as the one target)."""

    width: Size = 640
    height: Size = 480
    background: Color = (0.08, 0.08, 0.1)
    depth: Literal[tuple(DEPTH_FORMATS)] = "depth32f"        # type: ignore[valid-type]
    color: Annotated[tuple[Literal[tuple(COLOR_FORMATS)], ...],  # type: ignore[valid-type]
                     Field(min_length=1, max_length=8)] = ("rgba8",)

    @field_validator("color")
    @classmethod
    def _picture_first(cls, color: tuple[str, ...]) -> tuple[str, ...]:
        if color[0] not in ("rgba8", "srgb8_alpha8"):
            raise ValueError(f"the first colour target is the picture: rgba8 or srgb8_alpha8, got {color[0]!r}")
        return color

    samples: Annotated[int, Strict(), Field(ge=0, le=MAX_SAMPLES)] = 0

    @model_validator(mode="after")
    def _one_target_multisampled(self) -> Output:
        if self.samples and len(self.color) > 1:
            raise ValueError(f"an output with samples = {self.samples} has the picture as its one colour target "
                             f"(the resolve is of the picture), got color = {list(self.color)}")
        return self


class RenderPass(Table):
    """A pass drawn before the output, into textures that the output's objects sample (render to texture):
    the ``objects`` named, seen by this pass's ``camera`` (its own view and projection, at this pass's aspect
    ratio), each with its own vertex shader and the pass's ``fragment_shader`` (default: its own), into a
    framebuffer of the ``color`` and ``depth`` formats cleared to ``background``. An object's uniform takes
    a target as ``{ pass = NAME, target = "depth" | 0 | 1 ..., texture settings }`` (a sampler) and the
    pass camera's matrices as ``{ pass = NAME, matrix = "view" | "projection" | "view_projection" }`` (a
    mat4): a shadow map and the light's matrix."""

    name: str
    width: Size = 512
    height: Size = 512
    camera: Camera
    objects: Annotated[list[str], Field(min_length=1)]
    fragment_shader: str | None = None
    color: Annotated[tuple[Literal[tuple(COLOR_FORMATS)], ...],  # type: ignore[valid-type]
                     Field(min_length=1, max_length=8)] = ("rgba8",)
    depth: Literal[tuple(DEPTH_FORMATS)] = "depth32f"        # type: ignore[valid-type]
    background: Color = (0.0, 0.0, 0.0, 0.0)


class Animation(Table):
    """Frame n (``--frames``) is at time n / fps seconds; a still image shows ``time``."""

    fps: Annotated[float, Strict(), Field(gt=0.0, le=1000.0)] = 24.0
    time: Number = 0.0


class SceneFile(Table):
    """A whole scene file."""

    output: Output = Output()
    camera: Camera
    lights: Lights = Lights()
    objects: Annotated[list[SceneObject], Field(min_length=1)]
    passes: list[RenderPass] = []
    animation: Animation = Animation()
