"""The user's GLSL as glslang is given it, where OpenGL SPIR-V differs from the GLSL that GL compiles.

glslang compiles desktop GLSL to SPIR-V for OpenGL (``-G``, ARB_gl_spirv),
which the GLSL specification and Mesa's own compiler do not restrict in
the same ways. Each adaptation keeps the user's line numbers:

- **No ``#version``**: compiled as ``#version 330 core`` (the lecture's
  shaders have none), with ``#line 1`` after it. GLSL would read such a
  source as 1.10; its 3.30 features (``in``/``out``) would then not compile.
- **``#version 110`` to ``150``, and any ``compatibility`` profile**: glslang
  takes only 330 and later, core profile, for OpenGL SPIR-V. The version line
  is rewritten in place to ``#version 330 core``; glslang still accepts
  ``attribute``, ``varying``, ``gl_FragColor`` and ``gl_FragData`` there, so
  ordinary older shaders compile unchanged. Compatibility-profile built-ins
  (``gl_ModelViewMatrix``, ``gl_Vertex``, ``ftransform()``...) have no
  SPIR-V equivalent: a shader using one is refused with a message naming it.
  GLSL 1.x's texture functions (``texture2D``, ``textureCube``,
  ``texture2DProj``, ``texture2DLod``...) are renamed to the overloaded ones
  that replaced them (``texture``, ``textureProj``, ``textureLod``...), here
  and in sources with no ``#version``; ``shadow2D`` and its kin, which
  returned a vec4, are refused with the rewrite to make.
- **``gl_DepthRange``**: a built-in uniform of core GLSL (4.60, 7.4) that
  OpenGL SPIR-V drops. It is renamed to ``pipeline_DepthRange``, declared as
  a uniform struct of the same members, and filled in from the draw's
  ``RenderState.depth_range``.
- **Line continuations** (a backslash ending a line, GLSL 4.20): glslang takes
  them only from 4.20, Mesa in every version. Below 4.20 the continued lines
  are joined, as the preprocessor joins them before anything else, and as
  many empty lines follow the joined one as it swallowed.
- **A location on an in/out block** (``layout(location = 1) out Blk {...}``):
  glslang takes it from 4.40 (or with ARB_enhanced_layouts), Mesa in every
  core version; below 4.40 the extension is enabled.
- **``const`` initialisers that call built-ins glslang does not fold**
  (``transpose``, ``matrixCompMult``, ``determinant``, ``inverse``, the
  hyperbolic functions, ``fma``, ``ldexp``, bit casts, packing and bit
  functions): GLSL 4.60 (4.3.3) makes such calls constant expressions, and
  glslang refuses the initialiser. The declaration loses its ``const``: the
  same value, computed when the shader runs (a name used where only a
  constant expression may stand, an array size, still fails to compile).
- **OpenGL ES (``#version 100``, ``300 es``...)** is refused: this pipeline
  runs desktop GLSL.

The reference GL (llvmpipe) is given the user's own text (:func:`reference_text`).
"""

from __future__ import annotations

import re

import numpy as np

DEFAULT_VERSION = "#version 330 core"
DEPTH_RANGE = "pipeline_DepthRange"          # what gl_DepthRange is renamed to
DEPTH_RANGE_MEMBERS = ("near", "far", "diff")
RESERVED_PREFIX = "pipeline_"                # uniforms the pipeline fills in itself

_VERSION_LINE_RE = re.compile(r"^[ \t]*#[ \t]*version[ \t]+(?P<number>\d+)(?:[ \t]+(?P<profile>\w+))?[ \t]*$",
                              re.MULTILINE)
_EXTENSION_RE = re.compile(r"^[ \t]*#[ \t]*extension\b.*$", re.MULTILINE)
_DEPTH_RANGE_RE = re.compile(r"\bgl_DepthRange\b")

# Compatibility-profile built-ins (GLSL 4.60, 7.1.1 and 7.4.1) and what to use instead.
COMPATIBILITY_BUILTINS = {
    **{name: "an input of your own (in vec4 ...)" for name in (
        "gl_Vertex", "gl_Normal", "gl_Color", "gl_SecondaryColor", "gl_FogCoord",
        *(f"gl_MultiTexCoord{i}" for i in range(8)))},
    **{name: "a uniform of your own" for name in (
        "gl_ModelViewMatrix", "gl_ProjectionMatrix", "gl_ModelViewProjectionMatrix", "gl_TextureMatrix",
        "gl_NormalMatrix", "gl_ModelViewMatrixInverse", "gl_ProjectionMatrixInverse",
        "gl_ModelViewProjectionMatrixInverse", "gl_ModelViewMatrixTranspose", "gl_NormalScale",
        "gl_ClipPlane", "gl_Point", "gl_FrontMaterial", "gl_BackMaterial", "gl_LightSource",
        "gl_LightModel", "gl_FrontLightModelProduct", "gl_BackLightModelProduct", "gl_FrontLightProduct",
        "gl_BackLightProduct", "gl_TextureEnvColor", "gl_EyePlaneS", "gl_EyePlaneT", "gl_ObjectPlaneS",
        "gl_ObjectPlaneT", "gl_Fog")},
    **{name: "an output (vertex) or input (fragment) of your own" for name in (
        "gl_FrontColor", "gl_BackColor", "gl_FrontSecondaryColor", "gl_BackSecondaryColor", "gl_TexCoord",
        "gl_FogFragCoord")},
    "gl_ClipVertex": "gl_ClipDistance",
    "ftransform": "a uniform model-view-projection matrix times your position input",
}
_COMPATIBILITY_RE = re.compile(r"\b(" + "|".join(sorted(COMPATIBILITY_BUILTINS, key=len, reverse=True)) + r")\b")

# GLSL 1.x texture functions (removed from the core profile in 1.40) and the overloads that replaced them.
LEGACY_TEXTURE_FUNCTIONS = {
    **{f"texture{d}": "texture" for d in ("1D", "2D", "3D", "Cube")},
    **{f"texture{d}Proj": "textureProj" for d in ("1D", "2D", "3D")},
    **{f"texture{d}Lod": "textureLod" for d in ("1D", "2D", "3D", "Cube")},
    **{f"texture{d}ProjLod": "textureProjLod" for d in ("1D", "2D", "3D")},
}
_LEGACY_TEXTURE_RE = re.compile(r"\b(" + "|".join(sorted(LEGACY_TEXTURE_FUNCTIONS, key=len, reverse=True)) + r")(?=\s*\()")
_LEGACY_SHADOW_RE = re.compile(r"\b(shadow(?:1D|2D)(?:Proj)?(?:Lod)?)\s*\(")
# A location qualifier on an in/out interface block (its block name, then a brace).
_LOCATED_BLOCK_RE = re.compile(r"\blayout\s*\([^)]*\blocation\b[^)]*\)\s*(?:(?:flat|smooth|noperspective|centroid|"
                               r"patch)\s+)*(?:in|out)\s+\w+\s*\{")
# Built-ins whose calls GLSL counts as constant expressions but glslang 13 does not fold (measured).
UNFOLDED_BUILTINS = ("transpose", "matrixCompMult", "determinant", "inverse", "cosh", "sinh", "tanh", "acosh", "asinh",
                     "atanh", "fma", "ldexp", "floatBitsToInt", "floatBitsToUint", "intBitsToFloat", "uintBitsToFloat",
                     "packUnorm2x16", "packSnorm2x16", "packUnorm4x8", "packSnorm4x8", "packHalf2x16", "unpackUnorm2x16",
                     "unpackSnorm2x16", "unpackUnorm4x8", "unpackSnorm4x8", "unpackHalf2x16", "bitfieldExtract",
                     "bitfieldInsert", "bitfieldReverse", "bitCount", "findLSB", "findMSB")
# ``const`` of a declaration whose initialiser (up to its semicolon) calls one of them.
_UNFOLDED_CONST_RE = re.compile(r"\bconst\s+(?=[^;{}()]*=[^;{}]*\b(?:" + "|".join(UNFOLDED_BUILTINS) + r")\s*\()")


class UnsupportedSource(ValueError):
    """The source cannot be compiled for OpenGL SPIR-V at all; ``line`` is where (1-based) or None."""

    def __init__(self, line: int | None, message: str) -> None:
        self.line, self.message = line, message
        super().__init__(message)


def version(text: str) -> int:
    """The number of a source's ``#version`` line (330 when it has none, as it is compiled)."""
    match = _VERSION_LINE_RE.search(text)
    return int(match["number"]) if match else 330


def glslang_text(text: str) -> str:
    """``text`` as glslang is given it (see the module docstring); raises :class:`UnsupportedSource`."""
    code = _strip_comments(text)
    match = _VERSION_LINE_RE.search(text)
    if match is None:
        out = f"{DEFAULT_VERSION}\n#line 1\n{text}"
        offset = 2                    # lines glslang sees before the user's first
    else:
        number, profile = int(match["number"]), match["profile"]
        line = text.count("\n", 0, match.start()) + 1
        if number == 100 or profile == "es":
            raise UnsupportedSource(line, f"OpenGL ES GLSL ('{match[0].strip()}') is not supported: this pipeline "
                                          "runs desktop GLSL 1.10 to 4.60; write '#version 330 core' or later")
        out = text
        if number < 330 or profile == "compatibility":
            out = text[:match.start()] + DEFAULT_VERSION + text[match.end():]
        offset = 0
    legacy = match is None or int(match["number"]) < 330 or match["profile"] == "compatibility"
    if legacy:
        shadow = _LEGACY_SHADOW_RE.search(code)
        if shadow:
            line = code.count("\n", 0, shadow.start()) + 1
            raise UnsupportedSource(line, f"'{shadow[1]}' (GLSL 1.x) is not in the core profile, which OpenGL SPIR-V "
                                          f"compiles: write vec4({'textureProj' if 'Proj' in shadow[1] else 'texture'}"
                                          "(sampler, coord)) with a sampler*Shadow (it returns the float result)")
        out = _LEGACY_TEXTURE_RE.sub(lambda m: LEGACY_TEXTURE_FUNCTIONS[m[1]], out)
    found = _COMPATIBILITY_RE.search(code)
    if found:
        line = code.count("\n", 0, found.start()) + 1
        name = found[1]
        raise UnsupportedSource(line, f"'{name}' is a compatibility-profile built-in, which OpenGL SPIR-V (and the "
                                      f"core profile) does not have: use {COMPATIBILITY_BUILTINS[name]}")
    compiled = 330 if legacy else int(match["number"])  # type: ignore[index]
    if compiled < 420:
        out = _join_continued_lines(out)
    if compiled < 440 and _LOCATED_BLOCK_RE.search(code):
        out = _after_directives(out, offset, "#extension GL_ARB_enhanced_layouts : enable")
    out = _UNFOLDED_CONST_RE.sub(lambda m: " " * len(m[0]), out)
    if _DEPTH_RANGE_RE.search(code):
        out = _declare_depth_range(out, offset)
    return out


def _join_continued_lines(text: str) -> str:
    """Lines ending in a backslash joined to the next (GLSL 4.60, 3.2), each joined line followed by as
    many empty ones as it took in, so that the lines after it keep their numbers."""
    if "\\\n" not in text:
        return text
    out, swallowed = [], 0
    for line in text.split("\n"):
        if line.endswith("\\"):
            out.append(line[:-1])
            swallowed += 1
            continue
        out.append(line + "\n" * swallowed + "\n")
        swallowed = 0
    return "".join(out)[:-1]


def reference_text(text: str, max_version: int) -> str:
    """``text`` as the reference GL is given it: the user's own, but ``#version 330 core`` added where it has
    none (as glslang sees it) and a version above the GL's ``max_version`` lowered to it (llvmpipe in
    Mesa 22.3 has GLSL 4.50, not 4.60)."""
    match = _VERSION_LINE_RE.search(text)
    if match is None:
        return f"{DEFAULT_VERSION}\n#line 1\n{text}"
    if int(match["number"]) > max_version:
        lowered = f"#version {max_version}" + (f" {match['profile']}" if match["profile"] else "")
        return text[:match.start()] + lowered + text[match.end():]
    return text


def depth_range_uniforms(depth_range: tuple[float, float]) -> dict[str, float]:
    """The values of gl_DepthRange's stand-in for glDepthRange(near, far), by uniform name."""
    near, far = (float(v) for v in depth_range)
    values = {"near": near, "far": far, "diff": float(np.float32(far) - np.float32(near))}
    return {f"{DEPTH_RANGE}.{member}": values[member] for member in DEPTH_RANGE_MEMBERS}


def _declare_depth_range(text: str, offset: int) -> str:
    """Rename gl_DepthRange and declare its stand-in after the directives that must come first."""
    members = " ".join(f"float {m};" for m in DEPTH_RANGE_MEMBERS)
    return _after_directives(_DEPTH_RANGE_RE.sub(DEPTH_RANGE, text), offset,
                             f"struct {DEPTH_RANGE}Parameters {{ {members} }};\nuniform {DEPTH_RANGE}Parameters "
                             f"{DEPTH_RANGE};")


def _after_directives(text: str, offset: int, lines: str) -> str:
    """``lines`` inserted after the #version and #extension lines (which must come first), then a #line that
    gives the user's next line its own number (``offset``: lines glslang sees before the user's first)."""
    anchors = [m.end() for m in _EXTENSION_RE.finditer(text)] + [m.end() for m in _VERSION_LINE_RE.finditer(text)]
    at = max(anchors)
    next_line = text.count("\n", 0, at) + 2 - offset
    return text[:at] + f"\n{lines}\n#line {next_line}" + text[at:]


def _strip_comments(text: str) -> str:
    """``text`` with comments blanked out, newlines kept, so that a name in a comment is not a use."""
    def blank(m: re.Match) -> str:
        return re.sub(r"[^\n]", " ", m[0])
    return re.sub(r"//[^\n]*|/\*.*?\*/", blank, text, flags=re.DOTALL)
