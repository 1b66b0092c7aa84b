"""A generated corpus of small GLSL shaders, each run by our executor and by llvmpipe.

Each :class:`Case` is one shader with its inputs and the accuracy bound its
outputs are compared to. Bounds follow the GLSL 3.30 precision rules
(section 4.1.10) and are listed in ``BOUNDS``; integers and booleans are
compared exactly.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

F32 = np.float32


@dataclass(frozen=True)
class Bound:
    """A float result passes when within ``ulp`` ULP or within ``abs + rel * |reference|``."""

    ulp: int = 0
    abs: float = 0.0
    rel: float = 0.0


EXACT = Bound()
# GLSL 3.30 4.1.10: + - * are correctly rounded, / is 2.5 ULP, inversesqrt 2 ULP,
# sin/cos absolute 2^-11 in [-pi, pi]; the rest "inherited" from the formulas
# they are defined by. The bounds below are those rules made concrete for the
# input ranges used here; two implementations may each use their whole bound.
# exp, exp2, log, log2 and pow are EXACT: the executor computes llvmpipe's own
# polynomials (pipeline.glsl.executor.transcendental, tests/glsl/test_transcendental.py).
BOUNDS = {
    "arith": Bound(ulp=2),
    "div": Bound(ulp=3),
    "sqrt": Bound(ulp=3), "inversesqrt": Bound(ulp=4),
    "trig": Bound(abs=2 ** -10),         # sin, cos (2^-11 each side)
    "inverse_trig": Bound(abs=2 ** -9, rel=1e-5),
    "hyperbolic": Bound(abs=1e-5, rel=1e-5),
    "geometric": Bound(ulp=4, abs=1e-6),  # length, distance, normalize, reflect, refract...
    "matrix": Bound(abs=1e-5, rel=1e-5),  # determinant, inverse: depend on conditioning
}


@dataclass
class Case:
    """One shader of the corpus."""

    name: str
    stage: str
    source: str
    inputs: dict[str, tuple[str, str]]   # name -> (glsl type, value kind)
    bound: Bound = EXACT
    uniforms: dict[str, object] = field(default_factory=dict)
    n: int = 97


# --- input values ------------------------------------------------------------

def values(kind: str, glsl: str, n: int, rng: np.random.Generator) -> np.ndarray:
    """Input data of a given kind for ``n`` invocations."""
    comps = {"float": 1, "vec2": 2, "vec3": 3, "vec4": 4, "int": 1, "ivec2": 2, "ivec3": 3, "ivec4": 4,
             "uint": 1, "uvec2": 2, "uvec3": 3, "uvec4": 4}[glsl]
    shape = (n,) if comps == 1 else (n, comps)
    if glsl.startswith("i") or glsl == "int":
        if kind == "small":
            return rng.integers(-20, 21, size=shape).astype(np.int32)
        if kind == "nonzero":
            v = rng.integers(-50, 51, size=shape).astype(np.int32)
            return np.where(v == 0, 7, v).astype(np.int32)
        if kind == "shift":
            return rng.integers(0, 32, size=shape).astype(np.int32)
        if kind == "positive":
            return rng.integers(0, 1000, size=shape).astype(np.int32)
        v = rng.integers(-2**31, 2**31, size=shape, dtype=np.int64)
        v.flat[:6] = [2**31 - 1, -2**31, 0, -1, 1, 2**30][: v.size]
        return v.astype(np.int32)
    if glsl.startswith("u"):
        if kind == "shift":
            return rng.integers(0, 32, size=shape).astype(np.uint32)
        if kind == "nonzero":
            return rng.integers(1, 1000, size=shape).astype(np.uint32)
        if kind in ("small", "positive"):
            return rng.integers(0, 100, size=shape).astype(np.uint32)
        v = rng.integers(0, 2**32, size=shape, dtype=np.uint64)
        v.flat[:4] = [2**32 - 1, 0, 1, 2**31][: v.size]
        return v.astype(np.uint32)
    if kind == "any":
        v = rng.normal(0, 10, size=shape)
        v.flat[:8] = [0.0, -0.0, 1.0, -1.0, 0.5, 1e-30, -1e30, 3.0][: v.size]
    elif kind == "unit":            # [-1, 1]
        v = rng.uniform(-1, 1, size=shape)
    elif kind == "positive":
        v = np.exp(rng.uniform(-8, 8, size=shape))
    elif kind == "angle":           # [-pi, pi], where sin/cos bounds hold
        v = rng.uniform(-np.pi, np.pi, size=shape)
    elif kind == "exp":             # arguments for exp without overflow
        v = rng.uniform(-20, 20, size=shape)
    elif kind == "nonzero":
        v = rng.normal(0, 10, size=shape)
        v = np.where(np.abs(v) < 1e-3, 1.0, v)
    elif kind == "special":         # inf, nan, zeros and overflow
        v = rng.normal(0, 10, size=shape)
        special = np.array([np.inf, -np.inf, np.nan, 0.0, -0.0, 3.4e38, -3.4e38, 1e-40])
        v.flat[: min(v.size, 3 * len(special))] = np.resize(special, min(v.size, 3 * len(special)))
    elif kind == "zero":            # +0 and -0
        v = np.where(rng.random(size=shape) < 0.5, 0.0, -0.0)
    elif kind == "mix01":
        v = rng.uniform(0, 1, size=shape)
    elif kind == "gt1":
        v = rng.uniform(1, 20, size=shape)
    else:
        raise KeyError(kind)
    return v.astype(F32)


# --- templates -----------------------------------------------------------------

def vertex_case(name, out_type, expr, inputs, bound=EXACT, prelude="", body=None, uniforms=None, n=97,
                version="") -> Case:
    """A vertex shader computing ``r = expr`` from the named inputs (GLSL 3.30 unless ``version`` says)."""
    ins = "\n".join(f"in {t} {k};" for k, (t, _) in inputs.items())
    flat = "flat " if out_type.startswith(("i", "u", "b")) else ""
    out_decl = f"{flat}out {out_type} r;" if not out_type.startswith("b") else "flat out int r;"
    assign = body if body is not None else f"    r = {expr};"
    uni = "".join(f"uniform {t} {k};\n" for k, (t, _) in (uniforms or {}).items())
    header = f"#version {version} core\n" if version else ""
    src = f"{header}{ins}\n{uni}{out_decl}\n{prelude}\nvoid main() {{\n{assign}\n    gl_Position = vec4(0.0, 0.0, 0.0, 1.0);\n}}\n"
    return Case(name, "vertex", src, inputs, bound, {k: v for k, (_, v) in (uniforms or {}).items()}, n)


def corpus() -> list[Case]:
    """All cases; the list is the same on every call."""
    cases: list[Case] = []
    add = cases.append
    ftypes = ["float", "vec2", "vec3", "vec4"]

    # Float arithmetic: + - * / and unary minus, scalars and vectors.
    for t in ftypes:
        for op, nm in (("+", "add"), ("-", "sub"), ("*", "mul")):
            add(vertex_case(f"f{nm}_{t}", t, f"a {op} b", {"a": (t, "any"), "b": (t, "any")}, BOUNDS["arith"]))
        add(vertex_case(f"fdiv_{t}", t, "a / b", {"a": (t, "any"), "b": (t, "nonzero")}, BOUNDS["div"]))
        add(vertex_case(f"fneg_{t}", t, "-a", {"a": (t, "any")}))
        add(vertex_case(f"fscale_{t}", t, "a * 2.5 - b * 0.125", {"a": (t, "any"), "b": (t, "any")}, BOUNDS["arith"]))
        add(vertex_case(f"special_{t}", t, "a * b + a", {"a": (t, "special"), "b": (t, "special")}, BOUNDS["arith"]))
        # Zeros come from the inputs: Mesa folds a literal "b - b" away (x / 0 is undefined in GLSL).
        add(vertex_case(f"divzero_{t}", t, "a / b", {"a": (t, "special"), "b": (t, "zero")}, BOUNDS["div"]))
    add(vertex_case("fmod_scalar_vec", "vec3", "mod(a, 2.5)", {"a": ("vec3", "any")}, Bound(ulp=2, abs=1e-5)))

    # Built-in functions, each for float and vec3.
    functions = [
        ("radians(a)", "any", BOUNDS["arith"]), ("degrees(a)", "any", BOUNDS["arith"]),
        ("sin(a)", "angle", BOUNDS["trig"]), ("cos(a)", "angle", BOUNDS["trig"]),
        ("tan(a * 0.4)", "angle", BOUNDS["inverse_trig"]),
        ("asin(a)", "unit", BOUNDS["inverse_trig"]), ("acos(a)", "unit", BOUNDS["inverse_trig"]),
        ("atan(a)", "any", BOUNDS["inverse_trig"]), ("atan(a, b)", "nonzero", BOUNDS["inverse_trig"]),
        ("sinh(a)", "unit", BOUNDS["hyperbolic"]), ("cosh(a)", "unit", BOUNDS["hyperbolic"]),
        ("tanh(a)", "unit", BOUNDS["hyperbolic"]), ("asinh(a)", "unit", BOUNDS["hyperbolic"]),
        ("acosh(a)", "gt1", BOUNDS["hyperbolic"]), ("atanh(a * 0.9)", "unit", BOUNDS["hyperbolic"]),
        ("pow(a, b)", "positive_pow", EXACT), ("exp(a)", "exp", EXACT),
        ("log(a)", "positive", EXACT), ("exp2(a)", "exp", EXACT),
        ("log2(a)", "positive", EXACT), ("sqrt(a)", "positive", BOUNDS["sqrt"]),
        ("inversesqrt(a)", "positive", BOUNDS["inversesqrt"]),
        ("abs(a)", "any", EXACT), ("sign(a)", "any", EXACT), ("floor(a)", "any", EXACT),
        ("ceil(a)", "any", EXACT), ("fract(a)", "any", Bound(ulp=2, abs=1e-6)), ("trunc(a)", "any", EXACT),
        ("round(a)", "any", EXACT), ("roundEven(a)", "any", EXACT),
        ("mod(a, b)", "nonzero", Bound(ulp=2, abs=1e-4, rel=1e-6)), ("min(a, b)", "any", EXACT),
        ("max(a, b)", "any", EXACT), ("clamp(a, -1.5, 1.5)", "any", EXACT),
        ("mix(a, b, 0.3)", "any", Bound(ulp=3, abs=1e-6)), ("step(a, b)", "any", EXACT),
        ("smoothstep(-2.0, 3.0, a)", "any", Bound(ulp=4, abs=1e-6)),
        ("a * b + a", "any", BOUNDS["arith"]),
    ]
    for expr, kind, bound in functions:
        fname = expr.split("(")[0].strip() or "expr"
        for t in ("float", "vec3"):
            b_kind = "gt1" if kind == "positive_pow" else kind
            a_kind = "positive" if kind == "positive_pow" else kind
            ins = {"a": (t, a_kind), "b": (t, "unit" if kind == "positive_pow" else b_kind)}
            add(vertex_case(f"fn_{fname}_{t}_{len(cases)}", t, expr, ins, bound))
    # Geometric functions.
    for t in ("vec2", "vec3", "vec4"):
        g = BOUNDS["geometric"]
        add(vertex_case(f"length_{t}", "float", "length(a)", {"a": (t, "any")}, g))
        add(vertex_case(f"distance_{t}", "float", "distance(a, b)", {"a": (t, "any"), "b": (t, "any")}, g))
        add(vertex_case(f"dot_{t}", "float", "dot(a, b)", {"a": (t, "any"), "b": (t, "any")}, Bound(ulp=2, abs=1e-4)))
        add(vertex_case(f"normalize_{t}", t, "normalize(a)", {"a": (t, "nonzero")}, g))
        add(vertex_case(f"reflect_{t}", t, "reflect(a, normalize(b))", {"a": (t, "unit"), "b": (t, "nonzero")}, g))
        add(vertex_case(f"refract_{t}", t, "refract(normalize(a), normalize(b), 0.66)",
                        {"a": (t, "nonzero"), "b": (t, "nonzero")}, g))
        add(vertex_case(f"faceforward_{t}", t, "faceforward(a, b, a + b)", {"a": (t, "unit"), "b": (t, "unit")}))
    add(vertex_case("cross", "vec3", "cross(a, b)", {"a": ("vec3", "any"), "b": ("vec3", "any")}, Bound(ulp=2, abs=1e-4)))

    # Integer arithmetic, wrapping, shifts and bits.
    for t in ("int", "ivec3", "uint", "uvec2"):
        for op, nm in (("+", "add"), ("-", "sub"), ("*", "mul"), ("&", "and"), ("|", "or"), ("^", "xor")):
            add(vertex_case(f"i{nm}_{t}", t, f"a {op} b", {"a": (t, "any"), "b": (t, "any")}))
        add(vertex_case(f"idiv_{t}", t, "a / b", {"a": (t, "any"), "b": (t, "nonzero")}))
        if t[0] == "u":
            add(vertex_case(f"imod_{t}", t, "a % b", {"a": (t, "positive"), "b": (t, "nonzero")}))
        else:   # GLSL leaves % of negative operands undefined: keep both non-negative
            add(vertex_case(f"imod_{t}", t, "a % (abs(b) + 1)", {"a": (t, "positive"), "b": (t, "small")}))
        add(vertex_case(f"ishl_{t}", t, "a << b", {"a": (t, "any"), "b": (t, "shift")}))
        add(vertex_case(f"ishr_{t}", t, "a >> b", {"a": (t, "any"), "b": (t, "shift")}))
        add(vertex_case(f"inot_{t}", t, "~a", {"a": (t, "any")}))
        add(vertex_case(f"ineg_{t}", t, "-a", {"a": (t, "any")}))
        add(vertex_case(f"imin_{t}", t, "min(a, b)", {"a": (t, "any"), "b": (t, "any")}))
        add(vertex_case(f"imax_{t}", t, "max(a, b)", {"a": (t, "any"), "b": (t, "any")}))
        add(vertex_case(f"iclamp_{t}", t, "clamp(a, b, b + 50" + ("u" if t[0] == "u" else "") + ")",
                        {"a": (t, "small"), "b": (t, "small")}))
        add(vertex_case(f"ioverflow_{t}", t, "a * a + b * 65537" + ("u" if t[0] == "u" else ""),
                        {"a": (t, "any"), "b": (t, "any")}))
    for t in ("int", "ivec2"):
        add(vertex_case(f"iabs_{t}", t, "abs(a)", {"a": (t, "any")}))
        add(vertex_case(f"isign_{t}", t, "sign(a)", {"a": (t, "any")}))
        add(vertex_case(f"idivneg_{t}", t, "a / b", {"a": (t, "small"), "b": (t, "nonzero")}))
        add(vertex_case(f"iremneg_{t}", t, "a - (a / b) * b", {"a": (t, "small"), "b": (t, "nonzero")}))

    # Comparisons, logic and selection.
    for t, kind in (("float", "special"), ("int", "small"), ("uint", "small")):
        for op, nm in (("<", "lt"), ("<=", "le"), (">", "gt"), (">=", "ge"), ("==", "eq"), ("!=", "ne")):
            add(vertex_case(f"cmp_{nm}_{t}", "int", f"int(a {op} b)", {"a": (t, kind), "b": (t, kind)}))
    for fn in ("lessThan", "lessThanEqual", "greaterThan", "greaterThanEqual", "equal", "notEqual"):
        add(vertex_case(f"vcmp_{fn}", "ivec3", f"ivec3({fn}(a, b))", {"a": ("vec3", "special"), "b": ("vec3", "special")}))
    add(vertex_case("any_all_not", "ivec3", "ivec3(int(any(lessThan(a, b))), int(all(lessThan(a, b))), "
                    "int(any(not(lessThan(a, b)))))", {"a": ("vec3", "any"), "b": ("vec3", "any")}))
    add(vertex_case("logic_ops", "int", "int((a < b) && !(b < 0.0) || (a == 0.0) ^^ (b > 1.0))",
                    {"a": ("float", "any"), "b": ("float", "any")}))
    add(vertex_case("ternary", "vec3", "a.x > b.x ? a : b", {"a": ("vec3", "any"), "b": ("vec3", "any")}))
    add(vertex_case("mix_bool", "vec3", "mix(a, b, lessThan(a, b))", {"a": ("vec3", "any"), "b": ("vec3", "any")}))
    add(vertex_case("isnan_isinf", "ivec2", "ivec2(int(isnan(a)), int(isinf(a)))", {"a": ("float", "special")}))

    # Conversions and bit casts.
    f_small, i_small, u_any = ("float", "unit"), ("int", "small"), ("uint", "any")
    conversions = [
        ("int", "int(a * 1000.0)", {"a": f_small}), ("uint", "uint(abs(a) * 1000.0)", {"a": f_small}),
        ("float", "float(i)", {"i": i_small}), ("float", "float(u)", {"u": u_any}),
        ("int", "int(a > 0.0)", {"a": f_small}), ("float", "float(i > 3)", {"i": i_small}),
        ("int", "floatBitsToInt(a)", {"a": ("float", "special")}),
        ("uint", "floatBitsToUint(a)", {"a": ("float", "special")}),
        ("float", "intBitsToFloat(i & 0x3fffffff)", {"i": ("int", "any")}),
        ("float", "uintBitsToFloat(u & 0x3fffffffu)", {"u": u_any}),
        ("uint", "uint(i)", {"i": ("int", "any")}), ("int", "int(u)", {"u": u_any}),
        ("ivec3", "ivec3(v * 100.0)", {"v": ("vec3", "unit")}), ("vec2", "vec2(ivec2(i, -i))", {"i": i_small}),
        ("bvec2", "bvec2(a, i)", {"a": f_small, "i": i_small}),
    ]
    for k, (out_t, expr, ins) in enumerate(conversions):
        if out_t == "bvec2":
            add(vertex_case(f"conv_{k:02d}", "ivec2", f"ivec2({expr})", ins))
        else:
            add(vertex_case(f"conv_{k:02d}", out_t, expr, ins))

    # Matrices: products, transpose, outerProduct, determinant, inverse, non-square.
    mats = [("mat2", 2, 2), ("mat3", 3, 3), ("mat4", 4, 4), ("mat2x3", 2, 3), ("mat3x4", 3, 4), ("mat4x2", 4, 2)]
    for name, cols, rows in mats:
        vin = f"vec{cols}"
        add(vertex_case(f"mat_vec_{name}", f"vec{rows}", "m * v", {"v": (vin, "any")}, Bound(ulp=2, abs=1e-4),
                        uniforms={"m": (name, "matrix")}))
        add(vertex_case(f"vec_mat_{name}", f"vec{cols}", "w * m", {"w": (f"vec{rows}", "any")}, Bound(ulp=2, abs=1e-4),
                        uniforms={"m": (name, "matrix")}))
        add(vertex_case(f"transpose_{name}", f"vec{cols}", "transpose(m) * w", {"w": (f"vec{rows}", "any")},
                        Bound(ulp=2, abs=1e-4), uniforms={"m": (name, "matrix")}))
        add(vertex_case(f"outer_{name}", f"vec{rows}", f"outerProduct(a, b)[{cols - 1}] + outerProduct(a, b)[0]",
                        {"a": (f"vec{rows}", "any"), "b": (f"vec{cols}", "any")}, Bound(ulp=2, abs=1e-4)))
        add(vertex_case(f"mat_scalar_{name}", f"vec{rows}", "(m * s)[0] + matrixCompMult(m, m)[1]",
                        {"s": ("float", "any")}, Bound(ulp=2, abs=1e-4), uniforms={"m": (name, "matrix")}))
        add(vertex_case(f"mat_build_{name}", f"vec{rows}", f"({name}(s) * v)",
                        {"s": ("float", "any"), "v": (vin, "any")}, Bound(ulp=2, abs=1e-4)))
    for name, n in (("mat2", 2), ("mat3", 3), ("mat4", 4)):
        build = f"{name}(" + ", ".join(f"v.{'xyzw'[i % 4]} + {float(i) * 0.37:.2f}" for i in range(n * n)) + ")"
        add(vertex_case(f"determinant_{name}", "float", f"determinant({build})", {"v": ("vec4", "unit")}, BOUNDS["matrix"]))
        add(vertex_case(f"inverse_{name}", f"vec{n}", f"inverse({build} + {name}(4.0))[0]", {"v": ("vec4", "unit")},
                        BOUNDS["matrix"]))
        add(vertex_case(f"mat_mat_{name}", f"vec{n}", "", {"s": ("float", "any")},
                        Bound(abs=1e-4, rel=1e-5), uniforms={"m": (name, "matrix")},
                        body="    r = (m * m)[1] * s;"))

    # Composites: swizzles, constructors, arrays with dynamic indices, structs.
    add(vertex_case("swizzle", "vec4", "a.wzyx + a.xxyy * b.yyzz", {"a": ("vec4", "any"), "b": ("vec4", "any")}, BOUNDS["arith"]))
    add(vertex_case("swizzle_write", "vec4", "", {"a": ("vec4", "any")},
                    body="    vec4 t = a; t.zx = a.xy * 2.0; t.w = -t.y; r = t;"))
    add(vertex_case("construct", "vec4", "vec4(a.xy, b, 1.0) + vec4(b) + vec4(vec3(a.z), 0.5)",
                    {"a": ("vec3", "any"), "b": ("float", "any")}, BOUNDS["arith"]))
    add(vertex_case("array_dynamic", "float", "", {"i": ("int", "small"), "a": ("vec4", "any")},
                    body="    float w[5] = float[5](a.x, a.y, a.z, a.w, 9.0);\n    r = w[abs(i) % 5];"))
    add(vertex_case("array_dynamic_write", "vec4", "", {"i": ("int", "small"), "a": ("vec4", "any")},
                    body="    vec4 w[3] = vec4[3](a, -a, a * 2.0);\n    w[abs(i) % 3].y = 100.0;\n"
                         "    r = w[0] + w[1] + w[2];"))
    add(vertex_case("vector_dynamic", "vec4", "", {"i": ("int", "small"), "a": ("vec4", "any")},
                    body="    vec4 t = a;\n    t[abs(i) % 4] = 7.0;\n    r = t + vec4(a[abs(i + 1) % 4]);"))
    add(vertex_case("struct_local", "vec3", "", {"a": ("vec3", "any"), "s": ("float", "any")},
                    prelude="struct P { vec3 pos; float w; int k[2]; };",
                    body="    P p = P(a, s, int[2](1, 2));\n    p.pos.y += p.w;\n    p.k[1] = 5;\n"
                         "    r = p.pos * float(p.k[0] + p.k[1]);"))
    add(vertex_case("struct_uniform_array", "vec3", "", {"i": ("int", "small"), "a": ("vec3", "any")},
                    prelude="struct L { vec3 color; float power; };\nuniform L lights[3];",
                    body="    int k = abs(i) % 3;\n    r = a * lights[k].color * lights[k].power + lights[2 - k].color;"))
    add(vertex_case("matrix_column_dynamic", "vec3", "", {"i": ("int", "small")},
                    uniforms={"m": ("mat3", "matrix")}, body="    r = m[abs(i) % 3] + vec3(m[1][abs(i) % 3]);"))
    add(vertex_case("uniform_float_array", "float", "", {"i": ("int", "small")},
                    prelude="uniform float weights[4];", body="    r = weights[abs(i) % 4] * 2.0;"))

    # Control flow: divergent ifs, loops with per-invocation trip counts, switch, calls.
    cf = {
        "nested_if": "    if (a > 0.0) { if (b > 0.0) r = a + b; else r = a - b; }\n"
                     "    else if (b > 1.0) { r = b * 2.0; } else { r = -1.0; }",
        "loop_data_trip": "    r = 0.0;\n    for (int k = 0; k < abs(i) % 17; k++) { r += a * float(k); }",
        "while_loop": "    float x = abs(a) + 1.0;\n    int steps = 0;\n"
                      "    while (x > 0.01 && steps < 100) { x *= 0.5; steps++; }\n    r = float(steps) + x;",
        "do_while": "    int k = abs(i) % 5;\n    r = 0.0;\n    do { r += 1.5; k--; } while (k > 0);",
        "break_continue": "    r = 0.0;\n    for (int k = 0; k < 20; k++) {\n        if (k % 3 == abs(i) % 3) continue;\n"
                          "        if (float(k) > abs(a)) break;\n        r += float(k);\n    }",
        "nested_loops": "    r = 0.0;\n    for (int x = 0; x < abs(i) % 4 + 1; x++)\n"
                        "        for (int y = 0; y <= x; y++) { if (y == 2) break; r += float(x * y) + a; }",
        "switch_fallthrough": "    switch (abs(i) % 6) {\n    case 0: r = 1.0; break;\n    case 1: r = a;\n"
                              "    case 2: r = a * 2.0; break;\n    case 3: case 4: r = b; break;\n    default: r = -5.0;\n    }",
        "early_return": "    r = helper(a, b);",
        "inout_params": "    float x = a, y = b;\n    swap(x, y);\n    float m;\n    split(x, m);\n    r = x + y * 10.0 + m;",
        "loop_return": "    r = first_over(a, i);",
        "nested_calls": "    r = outer(a, b);",
        "discard_like_select": "    r = (a > b) ? sqrt(abs(a)) : b * b;",
        "loop_phi": "    float s = 0.0, t = 1.0;\n    for (int k = 0; k < 8; k++) { float u = s + t * a; t = s; s = u; }\n    r = s;",
    }
    preludes = {
        "early_return": "float helper(float x, float y) {\n    if (x > y) return x;\n    if (x < -5.0) { return -x; }\n"
                        "    for (int k = 0; k < 10; k++) { if (float(k) > y) return float(k); }\n    return y;\n}",
        "inout_params": "void swap(inout float p, inout float q) { float t = p; p = q; q = t; }\n"
                        "void split(inout float v, out float whole) { whole = floor(v); v = v - whole; }",
        "loop_return": "float first_over(float x, int n) {\n    for (int k = 0; k < 40; k++) {\n"
                       "        if (float(k * k) > abs(x) * float(abs(n) % 5)) return float(k);\n    }\n    return -1.0;\n}",
        "nested_calls": "float sq(float x) { return x * x; }\nfloat inner(float x) { return x > 0.0 ? sq(x) : -sq(x); }\n"
                        "float outer(float x, float y) { return inner(x) + inner(y) * 0.5; }",
    }
    for name, body in cf.items():
        add(vertex_case(f"cf_{name}", "float", "", {"a": ("float", "any"), "b": ("float", "any"), "i": ("int", "small")},
                        Bound(ulp=4, abs=1e-5), prelude=preludes.get(name, ""), body=body))

    # GLSL 4.x built-ins (fma, frexp, bit operations, packing), compiled at #version 420.
    v420 = [
        ("fma", "float", "fma(a, b, a)", {"a": ("float", "any"), "b": ("float", "any")}, Bound(ulp=2, abs=1e-6)),
        ("frexp", "vec2", "", {"a": ("float", "any")}, EXACT, "    int e;\n    float m = frexp(a, e);\n    r = vec2(m, float(e));"),
        ("ldexp", "float", "ldexp(a, i)", {"a": ("float", "unit"), "i": ("int", "small")}, EXACT),
        ("findLSB", "int", "findLSB(i)", {"i": ("int", "any")}, EXACT),
        ("findMSB_int", "int", "findMSB(i)", {"i": ("int", "any")}, EXACT),
        ("findMSB_uint", "int", "findMSB(u)", {"u": ("uint", "any")}, EXACT),
        ("bitCount", "int", "bitCount(i)", {"i": ("int", "any")}, EXACT),
        ("uaddCarry", "uvec2", "", {"u": ("uint", "any"), "w": ("uint", "any")}, EXACT,
         "    uint carry;\n    uint s = uaddCarry(u, w, carry);\n    r = uvec2(s, carry);"),
        ("usubBorrow", "uvec2", "", {"u": ("uint", "any"), "w": ("uint", "any")}, EXACT,
         "    uint borrow;\n    uint d = usubBorrow(u, w, borrow);\n    r = uvec2(d, borrow);"),
        ("umulExtended", "uvec2", "", {"u": ("uint", "any"), "w": ("uint", "any")}, EXACT,
         "    uint hi, lo;\n    umulExtended(u, w, hi, lo);\n    r = uvec2(hi, lo);"),
        ("imulExtended", "ivec2", "", {"i": ("int", "any"), "j": ("int", "any")}, EXACT,
         "    int hi, lo;\n    imulExtended(i, j, hi, lo);\n    r = ivec2(hi, lo);"),
        ("bitfieldReverse", "uint", "bitfieldReverse(u)", {"u": ("uint", "any")}, EXACT),
        ("bitfieldExtract_int", "int", "bitfieldExtract(i, 3, 9)", {"i": ("int", "any")}, EXACT),
        ("bitfieldExtract_uint", "uint", "bitfieldExtract(u, 5, 20)", {"u": ("uint", "any")}, EXACT),
        ("bitfieldInsert", "uint", "bitfieldInsert(u, w, 4, 11)", {"u": ("uint", "any"), "w": ("uint", "any")}, EXACT),
        ("packUnorm2x16", "uint", "packUnorm2x16(a)", {"a": ("vec2", "mix01")}, EXACT),
        ("packSnorm2x16", "uint", "packSnorm2x16(a)", {"a": ("vec2", "unit")}, EXACT),
        ("packUnorm4x8", "uint", "packUnorm4x8(a)", {"a": ("vec4", "mix01")}, EXACT),
        ("packSnorm4x8", "uint", "packSnorm4x8(a)", {"a": ("vec4", "unit")}, EXACT),
        ("unpackUnorm4x8", "vec4", "unpackUnorm4x8(u)", {"u": ("uint", "any")}, Bound(ulp=1)),
        ("unpackSnorm2x16", "vec2", "unpackSnorm2x16(u)", {"u": ("uint", "any")}, Bound(ulp=1)),
        ("unpackSnorm4x8", "vec4", "unpackSnorm4x8(u)", {"u": ("uint", "any")}, Bound(ulp=1)),
        ("unpackUnorm2x16", "vec2", "unpackUnorm2x16(u)", {"u": ("uint", "any")}, Bound(ulp=1)),
        ("packHalf2x16", "uint", "packHalf2x16(a)", {"a": ("vec2", "unit")}, EXACT),
        ("unpackHalf2x16", "vec2", "unpackHalf2x16(u & 0x3bff3bffu)", {"u": ("uint", "any")}, EXACT),
    ]
    for name, out_t, expr, ins, bound, *body in v420:
        add(vertex_case(f"glsl420_{name}", out_t, expr, ins, bound, body=body[0] if body else None, version="420"))
    add(vertex_case("modf", "vec2", "", {"a": ("float", "any")}, EXACT,
                    body="    float whole;\n    float frac = modf(a, whole);\n    r = vec2(frac, whole);"))
    add(vertex_case("private_global", "float", "", {"a": ("float", "any")}, BOUNDS["arith"],
                    prelude="float counter = 1.0;\nvoid bump(float x) { counter = counter * 2.0 + x; }",
                    body="    bump(a);\n    if (a > 0.0) bump(1.0);\n    r = counter;"))
    add(vertex_case("const_array", "float", "", {"i": ("int", "small")}, EXACT,
                    prelude="const float table[4] = float[4](0.5, 1.5, -2.0, 8.0);",
                    body="    r = table[abs(i) % 4] + table[3];"))

    # Random arithmetic expression trees.
    rng = np.random.default_rng(2026)
    for k in range(60):
        expr = _random_expr(rng, depth=4)
        add(vertex_case(f"tree_{k:02d}", "float", expr, {"a": ("float", "unit"), "b": ("float", "unit"),
                                                           "c": ("float", "unit")}, Bound(ulp=8, abs=1e-5)))

    # Fragment shaders: discard, gl_FragCoord, front facing, several outputs.
    frag = {
        "discard": ("in vec4 v;\nout vec4 color;\nvoid main() {\n    if (v.x < 0.0) discard;\n    color = v * 2.0;\n}\n",
                    {"v": ("vec4", "unit")}),
        "discard_in_function": ("in vec4 v;\nout vec4 color;\nvoid check(float x) { if (x > 0.5) discard; }\n"
                                "void main() {\n    check(v.y);\n    color = vec4(v.y);\n}\n", {"v": ("vec4", "unit")}),
        "discard_in_loop": ("in vec4 v;\nout vec4 color;\nvoid main() {\n    float s = 0.0;\n"
                            "    for (int k = 0; k < 10; k++) { s += v.x; if (s > 2.0) discard; }\n    color = vec4(s);\n}\n",
                            {"v": ("vec4", "mix01")}),
        "frag_coord": ("in float v;\nout vec4 color;\nvoid main() {\n    color = vec4(gl_FragCoord.xy * 0.01, gl_FragCoord.z, v);\n}\n",
                       {"v": ("float", "unit")}),
        "front_facing": ("in float v;\nout vec4 color;\nvoid main() {\n    color = gl_FrontFacing ? vec4(v) : vec4(-v);\n}\n",
                         {"v": ("float", "unit")}),
        "two_outputs": ("in vec3 v;\nlayout(location = 0) out vec4 color;\nlayout(location = 1) out vec4 extra;\n"
                        "void main() {\n    color = vec4(normalize(v), 1.0);\n    extra = vec4(length(v));\n}\n",
                        {"v": ("vec3", "nonzero")}),
        "int_output": ("flat in ivec2 k;\nout ivec4 color;\nvoid main() {\n    color = ivec4(k * 3, k.x ^ k.y, -k.y);\n}\n",
                       {"k": ("ivec2", "small")}),
        "early_return_main": ("in vec4 v;\nout vec4 color;\nvoid main() {\n    color = vec4(1.0);\n"
                              "    if (v.z > 0.0) return;\n    color = v;\n}\n", {"v": ("vec4", "unit")}),
        "gl_fragcolor": ("in vec4 v;\nvoid main() {\n    gl_FragColor = v.wzyx;\n}\n", {"v": ("vec4", "unit")}),
    }
    for name, (src, ins) in frag.items():
        add(Case(f"frag_{name}", "fragment", src, ins, Bound(ulp=2, abs=1e-6)))
    return cases


_BINARY = ["+", "-", "*"]
_FUNCS2 = ["min", "max"]
_FUNCS1 = ["abs", "floor", "fract", "-"]


def _random_expr(rng: np.random.Generator, depth: int) -> str:
    """A random float expression of a, b, c and constants: + - * min max abs floor ?: and loops-free."""
    if depth == 0 or rng.random() < 0.15:
        choice = rng.integers(0, 4)
        return ["a", "b", "c", f"{rng.uniform(-2, 2):.3f}"][choice]
    kind = rng.integers(0, 10)
    left, right = _random_expr(rng, depth - 1), _random_expr(rng, depth - 1)
    if kind < 5:
        return f"({left} {_BINARY[rng.integers(0, 3)]} {right})"
    if kind < 7:
        return f"{_FUNCS2[rng.integers(0, 2)]}({left}, {right})"
    if kind < 9:
        f = _FUNCS1[rng.integers(0, 4)]
        return f"(-({left}))" if f == "-" else f"{f}({left})"
    return f"(({left}) > ({right}) ? {left} : {right} * 0.5)"
