"""A language-coverage corpus: GLSL vertex/fragment pairs by the chapters of the GLSL 4.60 specification.

Each :class:`Program` case is drawn whole (vertex fetch to framebuffer) over
the same small mesh, by our pipeline and by llvmpipe, into an RGBA32F
target, and the pixels are compared (``tests/glsl/test_language_corpus.py``).
Integers and booleans reach the colour as small whole numbers, so they are
compared exactly; floats within the case's bound.

Most cases are a fragment shader body (:func:`fragment`) or a vertex shader
body whose result reaches the fragment shader flat (:func:`vertex`), in the
templates below; the rest are whole programs (:func:`program`). Every
``#version`` from 110 to 460 appears (``VERSIONS``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from tests.glsl.glsl_corpus import BOUNDS, EXACT, Bound

CHAPTERS = ("types", "qualifiers", "operators", "statements", "built-in variables", "built-in functions",
            "versions", "denormals", "compilers")
VERSIONS = ("110", "120", "130", "140", "150", "330", "400", "410", "420", "430", "440", "450", "460")


@dataclass(frozen=True)
class Program:
    """One corpus program: GLSL sources, uniforms and render state overrides."""

    chapter: str
    name: str
    vertex: str
    fragment: str
    bound: Bound = EXACT
    uniforms: dict[str, Any] = field(default_factory=dict)
    state: dict[str, Any] = field(default_factory=dict)
    mode: str = "triangles"
    known: str = ""          # a documented difference from llvmpipe (README, "GLSL on the CPU"): why
    suspicious: bool = False # makes NaN or infinity from finite values on purpose (pipeline check reports it)

    @property
    def id(self) -> str:
        return f"{self.chapter.replace(' ', '_')}-{self.name}"


def _header(version: str) -> str:
    return f"#version {version}\n" if version else ""


def vertex_source(version: str = "330 core", decl: str = "", body: str = "") -> str:
    """The corpus vertex shader: attributes a, b (vec4), ia (ivec4), ua (uvec4) and position; ``body`` may
    set ``r``, a flat vec4 the fragment template shows."""
    return f"""{_header(version)}in vec4 position;
in vec4 a;
in vec4 b;
in ivec4 ia;
in uvec4 ua;
out vec4 va;
out vec4 vb;
flat out ivec4 via;
flat out uvec4 vua;
noperspective out vec4 vn;
flat out vec4 r;
{decl}
void main() {{
    va = a;
    vb = b;
    via = ia;
    vua = ua;
    vn = a;
    r = vec4(0.0);
{body}
    gl_Position = position;
}}
"""


def fragment_source(version: str = "330 core", decl: str = "", body: str = "    o = r;") -> str:
    """The corpus fragment shader: the vertex template's varyings in, ``o`` out."""
    return f"""{_header(version)}in vec4 va;
in vec4 vb;
flat in ivec4 via;
flat in uvec4 vua;
noperspective in vec4 vn;
flat in vec4 r;
out vec4 o;
{decl}
void main() {{
{body}
}}
"""


def fragment(chapter: str, name: str, body: str, decl: str = "", bound: Bound = EXACT,
             version: str = "330 core", **kw) -> Program:
    """A case computed in the fragment shader (``o = ...``)."""
    return Program(chapter, name, vertex_source(version), fragment_source(version, decl, body), bound, **kw)


def vertex(chapter: str, name: str, body: str, decl: str = "", bound: Bound = EXACT,
           version: str = "330 core", **kw) -> Program:
    """A case computed in the vertex shader (``r = ...``), passed flat to the fragment shader."""
    return Program(chapter, name, vertex_source(version, decl, body), fragment_source(version), bound, **kw)


def program(chapter: str, name: str, vs: str, fs: str, bound: Bound = EXACT, **kw) -> Program:
    return Program(chapter, name, vs, fs, bound, **kw)


def corpus() -> list[Program]:
    """Every case, in chapter order; the same list on every call."""
    return [*_types(), *_qualifiers(), *_operators(), *_statements(), *_builtin_variables(),
            *_builtin_functions(), *_versions(), *_denormals(), *_compilers()]


# --- 4. Variables and types ---------------------------------------------------------------------------

def _types() -> list[Program]:
    c = "types"
    out = [
        fragment(c, "scalars_and_vectors", "    float f = va.x; int i = via.x; uint u = vua.y; bool t = f > 0.0;\n"
                 "    o = vec4(f, float(i), float(u), t ? 1.0 : 0.0);"),
        fragment(c, "vector_constructors", "    vec3 v = vec3(va.xy, 2.0); vec2 w = vec2(vb); ivec2 k = ivec2(va.zw * 4.0);\n"
                 "    o = vec4(v.z + w.y, float(k.x), float(k.y), vec4(1.5).w);"),
        fragment(c, "matrix_constructors", "    mat2 m = mat2(va); mat3 n = mat3(2.0); mat2x3 p = mat2x3(vb.xyz, va.xyz);\n"
                 "    mat3 q = mat3(m); mat2 s = mat2(n);\n"
                 "    o = vec4(m[1][0] + q[2][2], n[1][1] + s[0][0], p[1][2], q[0][1]);", bound=BOUNDS["arith"]),
        fragment(c, "matrix_column_and_element", "    mat3 m = mat3(va.xyz, vb.xyz, va.zxy); m[1] = vec3(9.0); m[2][0] = -3.0;\n"
                 "    o = vec4(m[0][1], m[1][2], m[2][0], m[2].y);"),
        fragment(c, "non_square_matrices", "    mat3x2 m = mat3x2(va.xy, vb.xy, va.zw); mat2x3 t = transpose(m);\n"
                 "    vec2 p = m * vb.xyz; vec3 q = t * va.xy; o = vec4(p, q.z + (m * t)[1][0], 1.0);",
                 bound=Bound(ulp=4, abs=1e-5)),
        fragment(c, "arrays_constant_index", "    float w[3] = float[3](va.x, vb.y, 4.0); w[1] += 1.0;\n"
                 "    o = vec4(w[0], w[1], w[2], float(w.length()));", bound=BOUNDS["arith"]),
        fragment(c, "arrays_dynamic_index", "    vec2 w[4] = vec2[](va.xy, vb.xy, va.zw, vb.zw);\n"
                 "    int k = int(gl_FragCoord.x) % 4; w[k] *= 2.0;\n"
                 "    o = vec4(w[k], w[(k + 1) % 4].x, float(k));", bound=BOUNDS["arith"]),
        fragment(c, "arrays_of_arrays", "    float g[2][3] = float[2][3](float[3](1.0, 2.0, 3.0), float[3](va.x, va.y, va.z));\n"
                 "    int k = int(gl_FragCoord.y) % 3;\n"
                 "    o = vec4(g[1][k], g[0][2 - k], float(g.length()), float(g[0].length()));", version="430"),
        fragment(c, "array_of_matrices", "    mat2 m[2] = mat2[2](mat2(va), mat2(vb)); int k = int(gl_FragCoord.x) % 2;\n"
                 "    o = vec4(m[k][1], m[1 - k][0][1], m[1][1][0]);"),
        fragment(c, "structs", "    S s = S(va.x, vb.xy, via.x); S t = s; t.v.y = 7.0;\n"
                 "    o = vec4(s.f + t.v.y, t.v.x, float(t.i), s == t ? 1.0 : 0.0);",
                 decl="struct S { float f; vec2 v; int i; };", bound=BOUNDS["arith"]),
        fragment(c, "nested_structs_and_arrays", "    Outer q; q.inner[0] = Inner(va.xyz, 1); q.inner[1] = Inner(vb.xyz, 2);\n"
                 "    q.scale = vb.w; int k = int(gl_FragCoord.x) % 2;\n"
                 "    o = vec4(q.inner[k].p * q.scale, float(q.inner[1 - k].id));",
                 decl="struct Inner { vec3 p; int id; };\nstruct Outer { Inner inner[2]; float scale; };",
                 bound=BOUNDS["arith"]),
        fragment(c, "struct_equality", "    S s = S(va.xy, via.xy); S t = S(va.xy, via.xy + ivec2(0, abs(via.z) % 2));\n"
                 "    o = vec4(s == t ? 1.0 : 0.0, s != t ? 1.0 : 0.0, float(abs(via.z) % 2), 0.0);",
                 decl="struct S { vec2 v; ivec2 k; };"),
        fragment(c, "implicit_conversions", "    int i = via.x; uint u = vua.x; float f = i; float g = u;\n"
                 "    vec2 v = ivec2(i, 2); uint w = i + u;\n"
                 "    o = vec4(f + v.y, g, float(w), float(uvec2(3u, 4u) + 1u == uvec2(4u, 5u)));", version="400"),
        fragment(c, "integer_wrap", "    int i = 2147483647 + via.x * via.x; uint u = 4294967295u + vua.x;\n"
                 "    o = vec4(float(i >> 16), float(u & 0xffffu), float(-2147483647 - 1 == i - i - 2147483647 - 1), 0.0);"),
        fragment(c, "const_and_const_arrays", "    const float k[3] = float[3](0.5, 0.25, 0.125); const vec2 z = vec2(k[1], 3.0);\n"
                 "    o = vec4(k[int(gl_FragCoord.x) % 3] * va.x, z, float(k.length()));", bound=BOUNDS["arith"]),
        fragment(c, "bool_vectors", "    bvec3 t = greaterThan(va.xyz, vb.xyz); bvec2 f = bvec2(via.x, 0);\n"
                 "    o = vec4(any(t), all(t), not(t).x, f.x);"),
        fragment(c, "global_initialisers", "    o = vec4(g, h.y, float(n), q[1]);",
                 decl="float g = 2.5;\nvec2 h = vec2(1.0, -4.0);\nint n = 3 * 2;\nconst float q[2] = float[2](7.0, 8.0);"),
    ]
    # Uniform initialisers of every type (GLSL 4.60, 4.3.5): set none of them; GL uses the initialiser.
    out += [
        fragment(c, "uniform_initialiser_scalars", "    o = vec4(uf, float(ui), float(uu), ub ? 1.0 : 0.0);",
                 decl="uniform float uf = 1.25;\nuniform int ui = -3;\nuniform uint uu = 7u;\nuniform bool ub = true;"),
        fragment(c, "uniform_initialiser_vectors", "    o = vec4(uv.xy, float(uiv.z), uv.w);",
                 decl="uniform vec4 uv = vec4(0.5, -1.0, 2.0, 8.0);\nuniform ivec3 uiv = ivec3(1, 2, 3);"),
        fragment(c, "uniform_initialiser_matrices", "    o = vec4(m2[1][0], m3[2][1], m23[1][2], m3[0][0]);",
                 decl="uniform mat2 m2 = mat2(1.0, 2.0, 3.0, 4.0);\nuniform mat3 m3 = mat3(5.0);\n"
                      "uniform mat2x3 m23 = mat2x3(1, 2, 3, 4, 5, 6);"),
        fragment(c, "uniform_initialiser_arrays", "    o = vec4(w[2], mats[1][0][1], mats[0][1][1], float(ks[1]));",
                 decl="uniform float w[3] = float[3](0.25, 0.5, 0.75);\n"
                      "uniform mat2 mats[2] = mat2[2](mat2(1.0, 2.0, 3.0, 4.0), mat2(5.0, 6.0, 7.0, 8.0));\n"
                      "uniform int ks[2] = int[2](10, 20);"),
        fragment(c, "uniform_initialiser_struct", "    o = vec4(light.color, light.power);",
                 decl="struct Light { vec3 color; float power; };\n"
                      "uniform Light light = Light(vec3(0.1, 0.2, 0.3), 4.0);"),
        fragment(c, "uniform_initialiser_array_of_structs", "    o = vec4(ls[0].color.x, ls[1].color.y, ls[1].power, ls[0].power);",
                 decl="struct Light { vec3 color; float power; };\n"
                      "uniform Light ls[2] = Light[2](Light(vec3(0.1), 1.0), Light(vec3(0.5, 0.6, 0.7), 2.0));"),
        fragment(c, "uniform_initialiser_overridden", "    o = vec4(uf, uv);",
                 decl="uniform float uf = 1.25;\nuniform vec3 uv = vec3(1.0, 2.0, 3.0);",
                 uniforms={"uv": [9.0, 8.0, 7.0]}),
        program(c, "uniform_initialiser_in_one_stage", vertex_source("330 core", "uniform float shared_k;",
                                                                     "    r = vec4(shared_k);"),
                fragment_source("330 core", "uniform float shared_k = 0.75;", "    o = r + vec4(shared_k);")),
    ]
    return out


# --- 4.3 storage qualifiers, 4.5 interpolation qualifiers: varyings of every type --------------------------

def _qualifiers() -> list[Program]:
    c = "qualifiers"
    pairs = {
        "float": ("float", "a.x", "vec4(v)"),
        "vec3": ("vec3", "a.xyz * b.w", "vec4(v, 1.0)"),
        "mat2": ("mat2", "mat2(a)", "vec4(v[0], v[1])"),
        "mat3": ("mat3", "mat3(a.xyz, b.xyz, a.wzy)", "vec4(v[0][1], v[1][2], v[2][0], v[2][2])"),
        "mat4": ("mat4", "mat4(a, b, a.yxwz, b.wzyx)", "v[1] + v[2] * 0.5 + vec4(v[3][0])"),
        "mat2x3": ("mat2x3", "mat2x3(a.xyz, b.xyz)", "vec4(v[0][2], v[1][0], v[1][2], v[0][0])"),
        "mat4x2": ("mat4x2", "mat4x2(a, b)", "vec4(v[0][1], v[1][0], v[2][1], v[3][0])"),
        "float_array": ("float[3]", None, "vec4(v[0], v[1], v[2], 1.0)"),
        "vec2_array": ("vec2[2]", None, "vec4(v[0], v[1])"),
        "mat3_array": ("mat3[2]", None, "vec4(v[0][0][1], v[0][1][0], v[1][2][1], v[1][1][2])"),
        "mat2x3_array": ("mat2x3[2]", None, "vec4(v[0][1][2], v[1][0][1], v[1][1][0], v[0][0][2])"),
    }
    writes = {
        "float_array": "    v[0] = a.x; v[1] = b.y; v[2] = a.z * b.z;",
        "vec2_array": "    v[0] = a.xy; v[1] = b.zw;",
        "mat3_array": "    v[0] = mat3(a.xyz, b.xyz, a.zxy); v[1] = mat3(b.xyz, a.wzx, b.yyw);",
        "mat2x3_array": "    v[0] = mat2x3(a.xyz, b.xyz); v[1] = mat2x3(b.wzy, a.yzw);",
    }
    out = []
    for name, (glsl, expr, show) in pairs.items():
        base, dims = (glsl.split("[")[0], "[" + glsl.split("[")[1]) if "[" in glsl else (glsl, "")
        for qualifier in ("", "flat ", "noperspective ", "centroid "):
            decl = f"{qualifier}out {base} v{dims};"
            body = writes.get(name, f"    v = {expr};")
            vs = vertex_source("330 core", decl, body)
            fs = fragment_source("330 core", decl.replace("out ", "in "), f"    o = {show};")
            out.append(program(c, f"varying_{name}_{qualifier.strip() or 'smooth'}", vs, fs, BOUNDS["arith"]))
    struct = "struct S { float f; vec2 v; mat2 m; };"
    out += [
        program(c, "varying_struct", vertex_source("330 core", f"{struct}\nout S s;",
                                                   "    s.f = a.x; s.v = b.xy; s.m = mat2(a.zw, b.zw);"),
                fragment_source("330 core", f"{struct}\nin S s;", "    o = vec4(s.f, s.v.y, s.m[1]);"), BOUNDS["arith"]),
        program(c, "varying_struct_flat", vertex_source("330 core", f"{struct}\nflat out S s;",
                                                        "    s.f = a.x; s.v = b.xy; s.m = mat2(a.zw, b.zw);"),
                fragment_source("330 core", f"{struct}\nflat in S s;", "    o = vec4(s.f, s.v.y, s.m[1]);")),
        program(c, "varying_array_of_structs", vertex_source("330 core", f"{struct}\nout S s[2];",
                "    s[0] = S(a.x, b.xy, mat2(a)); s[1] = S(b.w, a.zw, mat2(b));"),
                fragment_source("330 core", f"{struct}\nin S s[2];",
                                "    o = vec4(s[0].f, s[1].v.x, s[1].m[0][1], s[0].m[1][0]);"), BOUNDS["arith"]),
        program(c, "block_named", vertex_source("330 core", "out Blk { vec3 x; float y; } ifc;",
                                                "    ifc.x = a.xyz; ifc.y = b.w;"),
                fragment_source("330 core", "in Blk { vec3 x; float y; } other_name;",
                                "    o = vec4(other_name.x, other_name.y);"), BOUNDS["arith"]),
        program(c, "block_unnamed", vertex_source("330 core", "out Blk { vec3 x; float y; };",
                                                  "    x = a.xyz; y = b.w;"),
                fragment_source("330 core", "in Blk { vec3 x; float y; };", "    o = vec4(x, y);"), BOUNDS["arith"]),
        program(c, "block_member_qualifiers", vertex_source(
                    "330 core", "out Blk { flat vec2 f; noperspective vec2 n; smooth vec2 s; flat int k; } ifc;",
                    "    ifc.f = a.xy; ifc.n = a.zw; ifc.s = b.xy; ifc.k = ia.x;"),
                fragment_source("330 core", "in Blk { flat vec2 f; noperspective vec2 n; smooth vec2 s; flat int k; } ifc;",
                                "    o = vec4(ifc.f.x + float(ifc.k), ifc.n.y, ifc.s);"), BOUNDS["arith"]),
        fragment(c, "uniform_block_unnamed", "    o = tint * k + vec4(float(n));",
                 decl="layout(std140) uniform Params { vec4 tint; float k; int n; };",
                 uniforms={"tint": [0.5, 0.25, 2.0, 1.0], "k": 3.0, "n": 2}),
        fragment(c, "uniform_block_named_with_struct_array_matrix",
                 "    o = vec4(p.light.color * p.light.power, p.w[2]) + p.m[1] * va.x + vec4(p.rm[0], p.rm[1]);",
                 decl="struct Light { vec3 color; float power; };\n"
                      "uniform Params { Light light; float w[3]; mat4 m; layout(row_major) mat2 rm; } p;",
                 uniforms={"Params.light.color": [0.1, 0.2, 0.3], "Params.light.power": 2.0,
                           "Params.w": [1.0, 2.0, 3.0], "Params.m": [[1, 2, 3, 4], [5, 6, 7, 8], [9, 10, 11, 12], [13, 14, 15, 16]],
                           "Params.rm": [[1, 2], [3, 4]]}, bound=Bound(ulp=2, abs=1e-5)),   # a * b + c: fused or not
        fragment(c, "uniform_block_array", "    o = vec4(sets[0].v.xy, sets[1].v.zw);",
                 decl="uniform Set { vec4 v; } sets[2];",
                 uniforms={"Set[0].v": [1, 2, 3, 4], "Set[1].v": [5, 6, 7, 8]}),
        program(c, "uniform_block_in_both_stages",
                vertex_source("330 core", "uniform Shared { vec4 offset; float scale; };", "    r = offset * scale;"),
                fragment_source("330 core", "uniform Shared { vec4 offset; float scale; };", "    o = r + offset;"),
                uniforms={"offset": [0.5, 1.0, 1.5, 2.0], "scale": 4.0}),
        program(c, "integer_varyings", vertex_source("330 core", "flat out ivec3 k; flat out uint u;",
                                                     "    k = ia.xyz * 3; u = ua.x + 1u;"),
                fragment_source("330 core", "flat in ivec3 k; flat in uint u;", "    o = vec4(vec3(k), float(u));")),
        program(c, "interpolation_qualifiers_differ_440", vertex_source("440", "flat out vec2 q;", "    q = a.xy;"),
                fragment_source("440", "in vec2 q;", "    o = vec4(q, 0.0, 1.0);"), BOUNDS["arith"]),
        program(c, "explicit_locations", vertex_source("410", "layout(location = 3) out vec2 second;\n"
                                                       "layout(location = 2) out vec2 first;",
                                                       "    first = a.xy; second = b.zw;"),
                fragment_source("410", "layout(location = 2) in vec2 first;\nlayout(location = 3) in vec2 second;",
                                "    o = vec4(first, second);"), BOUNDS["arith"]),
    ]
    return out


# --- 5. Operators and expressions -----------------------------------------------------------------------

def _operators() -> list[Program]:
    c = "operators"
    arith = BOUNDS["arith"]
    return [
        fragment(c, "float_arithmetic", "    o = va * vb + va / (abs(vb) + 1.0) - -va;", bound=BOUNDS["div"]),
        fragment(c, "integer_arithmetic", "    ivec4 k = via * 3 - via / 2 + (abs(via) + 7) % 5;\n    o = vec4(k);"),
        fragment(c, "unsigned_arithmetic", "    uvec4 u = vua * 3u - vua / 2u + vua % 7u;\n    o = vec4(u & 0xffffu);"),
        fragment(c, "integer_division_negative", "    ivec4 k = via - 10; ivec4 d = ivec4(3, -3, 4, -7);\n"
                 "    o = vec4(k / d);"),
        fragment(c, "bitwise", "    ivec4 k = (via & 0x5a) | (via ^ 0x33) ; uvec4 u = ~vua & 0xffu;\n"
                 "    o = vec4(k) + vec4(u);"),
        fragment(c, "shifts", "    ivec4 k = (via << 3) >> 1; uvec4 u = (vua >> 2u) << uvec4(1u, 2u, 3u, 4u);\n"
                 "    o = vec4(k) + vec4(u & 0xffffu) + vec4(-16 >> 2);"),
        fragment(c, "comparisons", "    o = vec4(va.x < vb.x, va.y <= vb.y, via.x == via.y, vua.z != vua.w);"),
        fragment(c, "logical_short_circuit", "    int n = 0; bool t = (va.x > 0.0) && (++n > 0); bool f = (va.y > 0.0) || (++n > 5);\n"
                 "    o = vec4(t, f, float(n), (va.x > 0.0) ^^ (va.y > 0.0));"),
        fragment(c, "ternary_and_comma", "    float x = (va.x > vb.x) ? va.x : vb.x; float y = (x += 1.0, x * 2.0);\n"
                 "    o = vec4(x, y, va.z > 0.0 ? vec2(1.0, 2.0) : vb.zw);", bound=arith),
        fragment(c, "swizzles", "    vec4 v = va.wzyx; v.xz = vb.yx; v.w += v.x; vec3 s = v.rgb; vec2 t = v.st;\n"
                 "    o = vec4(s.bg, t.ts) + v.xxyy;", bound=arith),
        fragment(c, "increment_decrement", "    int i = via.x; int a0 = i++; int a1 = ++i; float f = va.x; f--; --f;\n"
                 "    o = vec4(float(a0), float(a1), float(i), f);", bound=arith),
        fragment(c, "compound_assignment", "    vec4 v = va; v += vb; v *= 2.0; v -= va; v /= 4.0; ivec4 k = abs(via); k *= 3; k %= 7;\n"
                 "    k <<= 1; k |= 1; k &= 0xff; k ^= 2;\n    o = v + vec4(k);", bound=BOUNDS["div"]),
        fragment(c, "matrix_vector_products", "    mat4 m = mat4(va, vb, va.yzwx, vb.wxyz); mat3 n = mat3(m);\n"
                 "    o = m * va + va * m + vec4(n * vb.xyz, (vb.xyz * n).y) + (m * m)[2];", bound=Bound(ulp=8, abs=1e-4)),
        fragment(c, "matrix_componentwise", "    mat2 m = mat2(va); mat2 n = mat2(vb);\n"
                 "    mat2 p = matrixCompMult(m, n) + m / 2.0 - n * 3.0 + m + (-n);\n    o = vec4(p[0], p[1]);", bound=arith),
        fragment(c, "vector_scalar_mixes", "    o = 2.0 * va - vb / 2.0 + vec4(1.0) * va.x + va.y;", bound=arith),
        fragment(c, "precedence", "    float x = va.x + vb.x * va.y - vb.y / 2.0; bool t = va.x > 0.0 && vb.x > 0.0 || va.y < 0.0;\n"
                 "    int k = via.x + via.y << 1 & 7 | 8;\n    o = vec4(x, t, float(k), -va.z * -vb.z);", bound=arith),
        fragment(c, "integer_literals", "    o = vec4(float(0x7f), float(017), float(0xffu >> 4), float(-0x10));"),
        fragment(c, "float_literals", "    o = vec4(1e-3, 2.5E2, .5, 3.f);"),
        vertex(c, "vertex_integer_ops", "    ivec4 k = ia * ia - ia / 3 + (ia >> 1);\n    r = vec4(k);"),
        vertex(c, "vertex_float_expression", "    r = a * b - a.yzwx / (b * b + 1.0);", bound=BOUNDS["div"]),
    ]


# --- 6. Statements and structure --------------------------------------------------------------------------

def _statements() -> list[Program]:
    c = "statements"
    return [
        fragment(c, "if_else_chain", "    if (va.x > 1.0) o = vec4(1.0);\n    else if (va.x > 0.0) o = vec4(0.5);\n"
                 "    else if (va.y > 0.0) { o = vec4(0.25); o.w = 2.0; }\n    else o = vec4(-1.0);"),
        fragment(c, "for_loop_uniform_bound", "    float s = 0.0;\n    for (int i = 0; i < n; i++) s += va.x * float(i);\n    o = vec4(s);",
                 decl="uniform int n;", uniforms={"n": 5}, bound=BOUNDS["arith"]),
        fragment(c, "for_loop_varying_bound", "    float s = 0.0;\n    for (int i = 0; i < (via.x & 7); ++i) { s += 1.5; }\n"
                 "    o = vec4(s, float(via.x & 7), 0.0, 1.0);"),
        fragment(c, "while_loop", "    float x = abs(va.x) + 1.0; int steps = 0;\n"
                 "    while (x < 50.0) { x *= 1.7; steps++; }\n    o = vec4(x, float(steps), 0.0, 1.0);", bound=BOUNDS["arith"]),
        fragment(c, "do_while_loop", "    int k = 0; float x = va.y;\n    do { x = x * 0.5 + 1.0; k++; } while (k < (via.y & 3) + 1);\n"
                 "    o = vec4(x, float(k), 0.0, 1.0);", bound=BOUNDS["arith"]),
        fragment(c, "break_and_continue", "    float s = 0.0;\n    for (int i = 0; i < 10; i++) {\n"
                 "        if (i == (via.x & 3)) continue;\n        if (float(i) > abs(va.x) * 3.0) break;\n        s += float(i);\n    }\n"
                 "    o = vec4(s);"),
        fragment(c, "nested_loops", "    float s = 0.0;\n    for (int i = 0; i < 4; i++)\n        for (int j = 0; j < i; j++) {\n"
                 "            if (j == 2 && va.x > 0.0) break;\n            s += float(i * j);\n        }\n    o = vec4(s);"),
        fragment(c, "switch_with_fallthrough", "    float x = 0.0;\n    switch (via.x & 7) {\n"
                 "        case 0: x = 1.0; break;\n        case 1:\n        case 2: x = 2.0;\n        case 3: x += 3.0; break;\n"
                 "        default: x = -1.0;\n    }\n    o = vec4(x, float(via.x & 7), 0.0, 1.0);"),
        fragment(c, "switch_unsigned", "    float x;\n    switch (vua.x % 3u) { case 0u: x = 0.5; break; case 1u: x = 1.5; break; default: x = 9.0; }\n"
                 "    o = vec4(x);"),
        fragment(c, "functions_in_out_inout", "    float p; vec2 q = va.xy; float r0 = f(va.z, p, q);\n    o = vec4(r0, p, q);",
                 decl="float f(in float x, out float y, inout vec2 z) { y = x * 2.0; z = z.yx + x; return x - 1.0; }",
                 bound=BOUNDS["arith"]),
        fragment(c, "early_return", "    o = vec4(g(va.x), g(vb.x), g(-1.0), g(0.0));",
                 decl="float g(float x) { if (x < 0.0) return -x; for (int i = 0; i < 3; i++) { if (x > 1.0) return x * 2.0;"
                      " x += 0.5; } return x; }", bound=BOUNDS["arith"]),
        fragment(c, "return_from_main", "    o = vec4(1.0);\n    if (va.x > 0.0) return;\n    o = vec4(0.25, va.y, 0.0, 1.0);"),
        fragment(c, "overloading", "    o = vec4(h(va.x), h(via.x), h(va.xy).x, h(va.xy).y);",
                 decl="float h(float x) { return x + 1.0; }\nfloat h(int k) { return float(k) * 2.0; }\n"
                      "vec2 h(vec2 v) { return v.yx; }", bound=BOUNDS["arith"]),
        fragment(c, "struct_arguments_and_results", "    Ray ray = Ray(va.xyz, normalize(vb.xyz + 2.0)); Ray m = move(ray, 2.0);\n"
                 "    o = vec4(m.origin, m.direction.x);",
                 decl="struct Ray { vec3 origin; vec3 direction; };\n"
                      "Ray move(Ray r, float t) { r.origin += t * r.direction; return r; }", bound=BOUNDS["geometric"]),
        fragment(c, "array_arguments", "    float w[3] = float[3](va.x, va.y, va.z); o = vec4(total(w), w[0], 0.0, 1.0);",
                 decl="float total(float v[3]) { float s = 0.0; for (int i = 0; i < 3; i++) s += v[i]; v[0] = 9.0; return s; }",
                 bound=BOUNDS["arith"]),
        fragment(c, "discard", "    if (va.x + vb.y > 0.5) discard;\n    o = va;"),
        fragment(c, "discard_in_loop", "    for (int i = 0; i < 4; i++) { if (float(i) > abs(va.x) * 4.0) discard; }\n    o = vb;"),
        fragment(c, "discard_in_function", "    kill_if(va.y < 0.0); o = vec4(va.y);",
                 decl="void kill_if(bool c) { if (c) discard; }"),
        fragment(c, "scopes_and_shadowing", "    float x = va.x; { float x = 2.0; o.x = x; } o.y = x;\n"
                 "    for (int i = 0; i < 2; i++) { float x = float(i); o.z = x; } o.w = x + 1.0;", bound=BOUNDS["arith"]),
        fragment(c, "while_condition_declaration", "    int i = 0;\n    while (bool more = i < (via.x & 3)) { i++; }\n"
                 "    o = vec4(float(i));"),
        vertex(c, "vertex_loops_and_functions", "    float s = 0.0;\n    for (int i = 0; i < 6; i++) s += tri(float(i) * a.x);\n"
               "    r = vec4(s, float(ia.x & 3), 0.0, 1.0);",
               decl="float tri(float x) { return abs(fract(x) - 0.5); }", bound=Bound(ulp=4, abs=1e-5)),
    ]


# --- 7. Built-in variables ----------------------------------------------------------------------------------

def _builtin_variables() -> list[Program]:
    c = "built-in variables"
    clip_vs = vertex_source("330 core", "out float gl_ClipDistance[2];",
                            "    gl_ClipDistance[0] = a.x + 0.3; gl_ClipDistance[1] = b.y - a.y;")
    return [
        fragment(c, "gl_FragCoord", "    o = gl_FragCoord;"),
        fragment(c, "gl_FrontFacing", "    o = vec4(gl_FrontFacing, !gl_FrontFacing, 0.0, 1.0);", state={"cull": "none"}),
        fragment(c, "gl_PrimitiveID", "    o = vec4(float(gl_PrimitiveID));"),
        fragment(c, "sample_built_ins", "    o = vec4(float(gl_SampleID), gl_SamplePosition, float(gl_SampleMaskIn[0]));", version="400"),
        fragment(c, "gl_HelperInvocation", "    o = vec4(gl_HelperInvocation, 0.0, 0.0, 1.0);", version="450"),
        fragment(c, "gl_Layer_and_gl_ViewportIndex", "    o = vec4(float(gl_Layer), float(gl_ViewportIndex), 0.0, 1.0);",
                 version="430"),
        vertex(c, "gl_VertexID", "    r = vec4(float(gl_VertexID));"),
        vertex(c, "gl_InstanceID", "    r = vec4(float(gl_InstanceID) + 1.0);"),
        fragment(c, "gl_FragDepth", "    gl_FragDepth = abs(va.x) * 0.25; o = vec4(gl_FragDepth);",
                 state={"depth_test": "less"}),
        fragment(c, "gl_DepthRange", "    o = vec4(gl_DepthRange.near, gl_DepthRange.far, gl_DepthRange.diff, gl_FragCoord.z);",
                 state={"depth_range": (0.2, 0.9)}),
        vertex(c, "gl_DepthRange_in_vertex_shader", "    r = vec4(gl_DepthRange.near, gl_DepthRange.far, gl_DepthRange.diff, 1.0);",
               state={"depth_range": (0.75, 0.25)}),
        program(c, "gl_ClipDistance_one_plane", clip_vs, fragment_source("330 core", "", "    o = va;"),
                state={"clip_distances": (0,)}),
        program(c, "gl_ClipDistance_two_planes_read_back", clip_vs,
                fragment_source("330 core", "in float gl_ClipDistance[2];",
                                "    o = vec4(gl_ClipDistance[0], gl_ClipDistance[1], va.xy);"),
                state={"clip_distances": (0, 1)}),
        program(c, "gl_ClipDistance_read_at_its_maximum_size", clip_vs.replace("gl_ClipDistance[2];", "gl_ClipDistance[8];"),
                fragment_source("330 core", "in float gl_ClipDistance[8];",
                                "    o = vec4(gl_ClipDistance[0], gl_ClipDistance[1], gl_ClipDistance[7], va.x);"),
                state={"clip_distances": (0, 1)}),
        program(c, "gl_ClipDistance_read_but_not_written", vertex_source("330 core"),
                fragment_source("330 core", "in float gl_ClipDistance[8];",
                                "    o = vec4(gl_ClipDistance[0], gl_ClipDistance[5], va.xy);")),
        program(c, "gl_ClipDistance_second_plane_only", clip_vs, fragment_source("330 core", "", "    o = vb;"),
                state={"clip_distances": (1,)}),
        program(c, "gl_ClipDistance_written_none_enabled", clip_vs, fragment_source("330 core", "", "    o = vb;"),
                known="llvmpipe (Mesa 22.3) clips by every gl_ClipDistance written when no GL_CLIP_DISTANCEi is "
                      "enabled; GLSL 4.60 7.1.1: values for planes that are not enabled have no effect"),
        program(c, "gl_PointCoord", vertex_source("330 core", "", "    gl_PointSize = 5.0;"),
                fragment_source("330 core", "", "    o = vec4(gl_PointCoord, 0.0, 1.0);"),
                mode="points", state={"program_point_size": True}),
        program(c, "gl_PointSize", vertex_source("330 core", "", "    gl_PointSize = 1.0 + float(ia.x & 3);"),
                fragment_source("330 core", "", "    o = va;"), mode="points", state={"program_point_size": True}),
        program(c, "gl_FragColor_330", vertex_source("330 core"),
                "#version 330 core\nin vec4 va;\nvoid main() {\n    gl_FragColor = va;\n}\n"),
    ]


# --- 8. Built-in functions, through the whole draw (tests/glsl/glsl_corpus.py has them one by one) ---------------

def _builtin_functions() -> list[Program]:
    c = "built-in functions"
    return [
        fragment(c, "angle_and_trigonometry", "    vec4 x = clamp(va, -3.0, 3.0);\n"
                 "    o = vec4(sin(x.x), cos(x.y), atan(x.z, x.w + 4.0), radians(degrees(x.x)));", bound=BOUNDS["trig"]),
        fragment(c, "exponential", "    vec4 p = abs(vb) + 0.1;\n    o = vec4(pow(p.x, 1.5), exp2(clamp(va.y, -4.0, 4.0)), log2(p.z), sqrt(p.w));",
                 bound=Bound(ulp=32, abs=2 ** -20, rel=1e-5)),
        fragment(c, "common", "    o = vec4(floor(va.x) + fract(va.y), clamp(va.z, -0.5, 0.5) + mix(va.w, vb.x, 0.25),\n"
                 "             smoothstep(-1.0, 1.0, vb.y) + step(0.0, vb.z), sign(vb.w) + trunc(va.x * 3.0));",
                 bound=Bound(ulp=4, abs=1e-6)),
        fragment(c, "common_integer", "    o = vec4(abs(via.x), sign(via.y), min(via.z, via.w), clamp(via.x, -3, 3));"),
        fragment(c, "mix_with_bool", "    o = mix(va, vb, greaterThan(va, vb));"),
        fragment(c, "float_bits", "    ivec4 k = floatBitsToInt(va); uvec4 u = floatBitsToUint(vb);\n"
                 "    o = intBitsToFloat(k) + uintBitsToFloat(u) + vec4(k & 0xff) + vec4(u >> 24u);", bound=BOUNDS["arith"]),
        fragment(c, "isnan_isinf", "    float z = va.x - va.x; float inf = 1.0 / z;\n"
                 "    o = vec4(isnan(z / z), isinf(inf), isnan(va.y), isinf(va.z));", suspicious=True),
        fragment(c, "geometric", "    vec3 n = normalize(vb.xyz + 2.5);\n"
                 "    o = vec4(length(va.xyz), dot(va.xyz, n), reflect(va.xyz, n).x, cross(va.xyz, n).y);",
                 bound=BOUNDS["geometric"]),
        fragment(c, "matrix_functions", "    mat3 m = mat3(va.xyz, vb.xyz, vec3(1.0, 2.0, 4.0)) + mat3(3.0);\n"
                 "    o = vec4(determinant(m), inverse(m)[1][2], transpose(m)[0][1], outerProduct(va.xy, vb.xy)[1][0]);",
                 bound=BOUNDS["matrix"]),
        fragment(c, "vector_relational", "    bvec4 t = lessThanEqual(va, vb); bvec4 e = equal(via, ivec4(via.x));\n"
                 "    o = vec4(t) + vec4(e) * 2.0 + vec4(notEqual(vua, uvec4(vua.w)));"),
        fragment(c, "packing", "    uint p = packUnorm2x16(clamp(va.xy, 0.0, 1.0)); uint h = packHalf2x16(va.zw);\n"
                 "    o = vec4(unpackUnorm2x16(p), unpackHalf2x16(h));", version="420", bound=BOUNDS["arith"]),
        fragment(c, "integer_functions", "    uvec4 u = vua; uint carry; uint s = uaddCarry(u.x, u.y, carry);\n"
                 "    o = vec4(float(bitCount(u.z)), float(findMSB(u.w)), float(bitfieldExtract(u.x, 3, 5)), float(carry));",
                 version="400"),
        fragment(c, "wide_integer_arithmetic", "    uvec4 u = vua; uint borrow, hi, lo; int shi, slo;\n"
                 "    uint d = usubBorrow(u.x, u.y, borrow); umulExtended(u.z, u.w, hi, lo);\n"
                 "    imulExtended(via.x * 100000, via.y * 77777, shi, slo);\n"
                 "    o = vec4(float(d >> 20u) + float(borrow), float(hi >> 16u), float(lo & 0xffffu), float(shi) + float(slo & 0xff));",
                 version="400"),
        fragment(c, "bitfield_functions", "    uint v = bitfieldInsert(vua.x, vua.y, 4, 9); int s = bitfieldExtract(via.z * 1000, 2, 7);\n"
                 "    o = vec4(float(v & 0xffffu), float(s), float(bitfieldReverse(vua.w) >> 24u), float(findLSB(vua.z)));",
                 version="400"),
        fragment(c, "fma_frexp_ldexp", "    int e; float m = frexp(va.x * 100.0, e);\n"
                 "    o = vec4(fma(va.y, vb.y, va.z), m, float(e), ldexp(vb.w, 3));", version="400"),
        fragment(c, "fma_precise", "    precise float f = fma(va.y, vb.y, -va.y * vb.y + va.z * 1e-4);\n    o = vec4(f, 0.0, 0.0, 1.0);",
                 version="400"),     # glslang leaves the Fma itself undecorated: both round twice (README)
        vertex(c, "vertex_stage_functions", "    r = vec4(length(a), max(a.x, b.y), mod(a.z, 1.5), inversesqrt(abs(b.w) + 1.0));",
               bound=Bound(ulp=4, abs=1e-5)),
    ]


# --- #version: each version's own spelling ----------------------------------------------------------------

_LEGACY_VS = """#version {v}
attribute vec4 position;
attribute vec4 a;
varying vec4 va;
void main() {{
    va = a * 0.5;
    gl_Position = position;
}}
"""
_LEGACY_FS = """#version {v}
varying vec4 va;
void main() {{
    {body}
}}
"""


def _versions() -> list[Program]:
    c = "versions"
    out = [
        program(c, "110_attribute_varying_gl_FragColor", _LEGACY_VS.format(v="110"),
                _LEGACY_FS.format(v="110", body="gl_FragColor = va + vec4(0.25);"), BOUNDS["arith"]),
        program(c, "120_gl_FragData", _LEGACY_VS.format(v="120"),
                _LEGACY_FS.format(v="120", body="float w[2] = float[2](va.x, va.y); gl_FragData[0] = vec4(w[1], w[0], 1.0, 1.0);"),
                BOUNDS["arith"]),
        program(c, "130_integers_and_switch", vertex_source("130"),
                fragment_source("130", "", "    int k = via.x & 3; float x = 0.0;\n    switch (k) { case 0: x = 1.0; break; default: x = float(k); }\n"
                                           "    o = vec4(x, float(vua.x % 5u), va.xy);"), BOUNDS["arith"]),
        program(c, "140_gl_FragColor_core", vertex_source("140"),
                fragment_source("140", "", "    o = va;")),
        program(c, "150_interface_block", vertex_source("150", "out Blk { vec2 q; } ifc;", "    ifc.q = b.xy;"),
                fragment_source("150", "in Blk { vec2 q; } ifc;", "    o = vec4(ifc.q, va.xy);")),
        program(c, "330_explicit_location", vertex_source("330"),
                fragment_source("330", "", "    o = va;").replace("out vec4 o;", "layout(location = 0) out vec4 o;")),
    ]
    for v in ("400", "410", "420", "430", "440", "450", "460"):
        out.append(fragment(c, f"{v}_core", "    o = vec4(va.xy, float(findLSB(via.x | 256)), fma(va.z, vb.z, 1.0));",
                            version=f"{v} core", bound=BOUNDS["arith"]))
    out.append(fragment(c, "420_const_array_length", "    const float k[] = float[](1.0, 2.0, 3.0);\n"
                        "    o = vec4(k.length(), k[2], va.xy);", version="420"))
    out.append(fragment(c, "no_version_line", "    o = va;", version=""))
    return out


# --- Denormals: flushed in arithmetic, as llvmpipe flushes them; kept by bit casts ---------------------------

def _denormals() -> list[Program]:
    c = "denormals"
    small = {"tiny": 1e-30, "tinier": 1e-15, "huge": 1e30}
    decl = "uniform float tiny;\nuniform float tinier;\nuniform float huge;"
    return [
        fragment(c, "underflowing_product_is_zero", "    float t = abs(va.x) * tiny * tinier;\n"
                 "    o = vec4(t == 0.0, t * huge, float(floatBitsToInt(t) == 0), 1.0);", decl=decl, uniforms=small),
        fragment(c, "denormal_operand_reads_zero", "    float d = intBitsToFloat(via.x & 0x7fffff | 1);\n"
                 "    o = vec4(d * huge, float(d > 0.0), float(d + 0.0 == 0.0), float(floatBitsToInt(d) & 0xffff));",
                 decl=decl, uniforms=small),
        fragment(c, "bit_cast_round_trip_keeps_bits", "    int k = floatBitsToInt(intBitsToFloat(via.x & 0x7fffff | 1));\n"
                 "    o = vec4(float(k & 0xfff), float(k >> 12), 0.0, 1.0);"),
        vertex(c, "vertex_underflow", "    float t = a.x * tiny * tinier * tinier;\n    r = vec4(t == 0.0, t * huge, 0.0, 1.0);",
               decl=decl, uniforms=small),
    ]


# --- Where glslang, Mesa and the specification could disagree ------------------------------------------------

def _compilers() -> list[Program]:
    c = "compilers"
    return [
        fragment(c, "constant_folding_in_double", "    const float k = 0.1 * 3.0; float x = 0.1; x *= 3.0 + va.x * 0.0;\n"
                 "    o = vec4(k, x, float(k == x), 1.0);"),
        fragment(c, "constant_folding_of_denormal", "    const float t = 1e-30 * 1e-10; o = vec4(t > 0.0, t * 1e30, 0.0, 1.0);",
                 known="glslang folds constant expressions in double precision, keeping denormals; Mesa folds in "
                       "float32"),
        fragment(c, "algebraic_simplification", "    float u = 1e-30 * (1e-10 + va.x * 0.0); o = vec4(u > 0.0, u * 1e30, 0.0, 1.0);",
                 known="Mesa's optimiser folds x * 0.0 to 0.0 (and then the denormal constant); at run time it is "
                       "x * 0.0 with denormals flushed"),
        fragment(c, "constant_integer_overflow", "    const int big = 2147483647 + 1; int run = 2147483647 + (via.x - via.x + 1);\n"
                 "    o = vec4(float(big == run), float(big >> 16), 0.0, 1.0);"),
        fragment(c, "constant_float_to_int", "    const int k = int(-2.7); int r = int(-2.7 + va.x * 0.0);\n"
                 "    o = vec4(float(k), float(r), 0.0, 1.0);"),
        fragment(c, "loop_variable_scope", "    float s = 0.0;\n    for (int i = 0; i < 3; i++) { float w = float(i); s += w; }\n"
                 "    int i = 10;\n    o = vec4(s, float(i), 0.0, 1.0);"),
        fragment(c, "global_shadowed_by_local", "    float x = x + 1.0; o = vec4(x, g(), 0.0, 1.0);",
                 decl="float x = 1.0;\nfloat g() { return x; }"),
        # glslang refuses these, Mesa takes them; the source adaptation makes glslang take them too.
        fragment(c, "const_initialisers_glslang_does_not_fold",
                 "    const float h = cosh(0.5) + tanh(0.25);\n    const int k = bitCount(0x7f) + findMSB(256);\n"
                 "    o = vec4(m[0] * h, float(k) + determinant(m), float(floatBitsToInt(1.0) >> 20)) + va * 0.0;",
                 decl="const mat2 m = transpose(matrixCompMult(mat2(1.0, 2.0, 3.0, 4.0), mat2(0.5)));",
                 version="400 core", bound=BOUNDS["hyperbolic"]),
        fragment(c, "do_while_condition_outside_the_body", "    int k = 0; int n = 0;\n    do { int k = 10; n++; } while (k < 3 && n < 8);\n"
                 "    o = vec4(float(n), float(k), 0.0, 1.0) + va * 0.0;"),
        fragment(c, "out_parameter_converted_index_changed_by_the_call", "    float w[3] = float[3](0.0, 0.0, 0.0);\n"
                 "    g = 0;\n    f(w[g]);\n    o = vec4(w[0], w[1], w[2], float(g)) + va * 0.0;",
                 decl="int g;\nvoid f(out int x) { x = 7; g = 2; }", version="400 core",
                 known="glslang converts an out argument back (int to float here) after the call by evaluating the "
                       "l-value again, so w[g] is w[2]; GLSL (6.1.1) and Mesa evaluate it once, before: w[0]"),
        fragment(c, "int_of_folded_degrees", "    o = vec4(float(int(degrees(3.1415926535))), 0.0, 0.0, 1.0) + va * 0.0;",
                 known="glslang folds degrees(3.1415926535) in double precision, 179.99999998, which int() makes 179; "
                       "Mesa folds in float32 (the literal is 3.14159274): 180"),
        fragment(c, "prototype_without_body_in_dead_code", "    o = vec4(1.0); if (false) { o = vec4(unused(1.0)); }",
                 decl="float unused(float x);",
                 known="glslang refuses to link a call of a function with no body, even in dead code; Mesa removes "
                       "the dead call first and links"),
        program(c, "line_continuation_at_330", vertex_source("330"),
                fragment_source("330", "#define SCALE(x) \\\n    ((x) * 2.0 \\\n     + 1.0)", "    o = SCALE(va);")),
        program(c, "location_on_blocks_at_420", vertex_source("420 core", "layout(location = 5) out Blk { vec2 q; } ifc;",
                                                              "    ifc.q = b.xy;"),
                fragment_source("420 core", "layout(location = 5) in Blk { vec2 q; } ifc;", "    o = vec4(ifc.q, va.xy);")),
    ]
