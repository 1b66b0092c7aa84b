"""Watch expressions: a small GLSL-like expression language over a shader's variables, safe to take from a
user (parsed here, never handed to Python's ``eval``) and evaluated for every invocation at once.

>>> import numpy as np
>>> e = parse_watch("length(n.xy) > 0.5 && !(k == 2)")
>>> sorted(e.names)
['k', 'n']
>>> e.evaluate({"n": np.array([[0.3, 0.4, 0.0], [0.6, 0.0, 1.0]]), "k": np.array([2, 1])}).tolist()
[False, True]

Grammar: numbers (``1``, ``2.5``, ``1e-3``), ``true``/``false``, variable
names, ``.x``/``.xyz``/``.rgba``/``.stpq`` swizzles and struct members,
``[i]`` indexing, calls of ``abs min max clamp length dot normalize floor
ceil fract sqrt pow mix step sin cos exp log any all``, unary ``- ! +``,
``* / %``, ``+ -``, ``< <= > >=``, ``== !=``, ``&&``, ``||`` with GLSL's
precedence, and parentheses. Values are arrays with the invocations on axis
0; a vector is (N, n).
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pipeline.errors import InputError, shown
from pipeline.glsl.executor import transcendental


class WatchError(InputError):
    """A watch expression that does not parse, or names what the shader does not have."""


_TOKEN = re.compile(r"\s*(?:(?P<number>\d+\.?\d*(?:[eE][-+]?\d+)?|\.\d+(?:[eE][-+]?\d+)?)|(?P<name>[A-Za-z_]\w*)"
                    r"|(?P<op>&&|\|\||==|!=|<=|>=|[-+*/%<>!().,\[\]]))")
_SWIZZLE_SETS = ("xyzw", "rgba", "stpq")
_BINARY = [("||",), ("&&",), ("==", "!="), ("<", "<=", ">", ">="), ("+", "-"), ("*", "/", "%")]


def _length(v: np.ndarray) -> np.ndarray:
    return np.sqrt((v * v).sum(-1)) if v.ndim > 1 else np.abs(v)


FUNCTIONS: dict[str, Callable[..., np.ndarray]] = {
    "abs": np.abs, "min": np.minimum, "max": np.maximum, "floor": np.floor, "ceil": np.ceil,
    "fract": lambda x: x - np.floor(x), "sqrt": np.sqrt, "sin": np.sin, "cos": np.cos, "length": _length,
    # As the executor computes them (llvmpipe's polynomials, in float32): a watch of pow(x, y) shows what the
    # shader's pow gave.
    "pow": transcendental.power, "exp": transcendental.exp, "log": transcendental.log,
    "clamp": lambda x, lo, hi: np.minimum(np.maximum(x, lo), hi),
    "dot": lambda a, b: (a * b).sum(-1) if np.ndim(a) > 1 else a * b,
    "normalize": lambda v: v / _length(v)[..., None] if v.ndim > 1 else np.sign(v),
    "mix": lambda a, b, t: a * (1 - t) + b * t, "step": lambda edge, x: (x >= edge).astype(np.float32),
    "any": lambda v: v.any(-1), "all": lambda v: v.all(-1),
}


@dataclass(frozen=True)
class Watch:
    """A parsed watch expression: ``text``, the variable ``names`` it reads, and its tree."""

    text: str
    tree: tuple
    names: set[str] = field(default_factory=set)

    def evaluate(self, variables: Mapping[str, Any], members: Callable[[Any, str], Any] | None = None) -> np.ndarray:
        """The expression's value per invocation; ``variables`` maps names to arrays (or struct values,
        whose members ``members(value, name)`` gives)."""
        with np.errstate(all="ignore"):
            return np.asarray(_evaluate(self.tree, variables, members, self.text))


def parse_watch(text: str) -> Watch:
    """Parse ``text``; a WatchError says where it stops making sense."""
    if not isinstance(text, str) or not text.strip():
        raise WatchError("a watch expression is needed, e.g. 'normal.z' or 'color.r > 0.5'")
    tokens = _tokens(text)
    parser = _Parser(tokens, text)
    tree = parser.expression(0)
    if parser.peek() is not None:
        raise WatchError(f"{text!r}: unexpected {parser.peek()[1]!r} at column {parser.peek()[2] + 1}")
    if _depth(tree) > MAX_DEPTH:          # a sum of 1000 terms, a chain of 1000 swizzles: evaluated by recursion
        raise WatchError(f"{shown(text, 60)}: more than {MAX_DEPTH} operations deep; a watch is a short expression")
    names: set[str] = set()
    _collect(tree, names)
    return Watch(text, tree, names)


def _tokens(text: str) -> list[tuple[str, str, int]]:
    out, position = [], 0
    while position < len(text):
        if text[position:].strip() == "":
            break
        m = _TOKEN.match(text, position)
        if m is None or m.end() == position:
            column = position + len(text[position:]) - len(text[position:].lstrip())
            raise WatchError(f"{text!r}: cannot read {text[column]!r} at column {column + 1}")
        kind = m.lastgroup
        out.append((kind, m.group(kind), m.start(kind)))
        position = m.end()
    return out


# How deep a watch may nest (parentheses, calls, indices, unary operators: the parser recurses into them) and
# how deep its tree may be (a sum of n terms is n deep: the evaluator recurses); Python's stack ends near 1000.
MAX_NESTING = 32
MAX_DEPTH = 256


class _Parser:
    def __init__(self, tokens: list[tuple[str, str, int]], text: str) -> None:
        self.tokens, self.i, self.text = tokens, 0, text
        self.nesting = 0

    def nested(self, column: int) -> None:
        """One level deeper into parentheses, a call, an index or a unary operator; too deep is an error."""
        self.nesting += 1
        if self.nesting > MAX_NESTING:
            raise WatchError(f"{shown(self.text, 60)}: nested more than {MAX_NESTING} deep at column {column + 1}; "
                             "a watch is a short expression")

    def peek(self) -> tuple[str, str, int] | None:
        return self.tokens[self.i] if self.i < len(self.tokens) else None

    def take(self, value: str | None = None) -> tuple[str, str, int]:
        token = self.peek()
        if token is None:
            raise WatchError(f"{self.text!r}: ends too soon" + (f", {value!r} expected" if value else ""))
        if value is not None and token[1] != value:
            raise WatchError(f"{self.text!r}: {value!r} expected at column {token[2] + 1}, got {token[1]!r}")
        self.i += 1
        return token

    def expression(self, level: int) -> tuple:
        if level == len(_BINARY):
            return self.unary()
        left = self.expression(level + 1)
        while (token := self.peek()) is not None and token[0] == "op" and token[1] in _BINARY[level]:
            self.take()
            left = ("binary", token[1], left, self.expression(level + 1))
        return left

    def unary(self) -> tuple:
        token = self.peek()
        if token is not None and token[0] == "op" and token[1] in ("-", "!", "+"):
            self.take()
            self.nested(token[2])
            node = ("unary", token[1], self.unary())
            self.nesting -= 1
            return node
        return self.postfix(self.primary())

    def primary(self) -> tuple:
        kind, value, column = self.take()
        if kind == "number":
            return ("number", float(value) if any(c in value for c in ".eE") else int(value))
        if kind == "name":
            if value in ("true", "false"):
                return ("number", value == "true")
            if (token := self.peek()) is not None and token[1] == "(":
                if value not in FUNCTIONS:
                    raise WatchError(f"{self.text!r}: no function {value!r} in watches; they have "
                                     f"{', '.join(sorted(FUNCTIONS))}")
                self.take("(")
                self.nested(column)
                args = [self.expression(0)]
                while self.peek() is not None and self.peek()[1] == ",":
                    self.take(",")
                    args.append(self.expression(0))
                self.take(")")
                self.nesting -= 1
                return ("call", value, args)
            return ("name", value)
        if value == "(":
            self.nested(column)
            inner = self.expression(0)
            self.take(")")
            self.nesting -= 1
            return inner
        raise WatchError(f"{self.text!r}: unexpected {value!r} at column {column + 1}")

    def postfix(self, node: tuple) -> tuple:
        while (token := self.peek()) is not None and token[1] in (".", "["):
            self.take()
            if token[1] == ".":
                kind, member, column = self.take()
                if kind != "name":
                    raise WatchError(f"{self.text!r}: a member or swizzle name expected at column {column + 1}")
                node = ("member", node, member)
            else:
                self.nested(token[2])
                node = ("index", node, self.expression(0))
                self.take("]")
                self.nesting -= 1
        return node


def _depth(tree: tuple) -> int:
    """How many nodes deep ``tree`` is, counted without recursion."""
    deepest, stack = 0, [(tree, 1)]
    while stack:
        node, depth = stack.pop()
        deepest = max(deepest, depth)
        for part in node[1:]:
            for child in (part if isinstance(part, list) else [part]):
                if isinstance(child, tuple):
                    stack.append((child, depth + 1))
    return deepest


def _collect(tree: tuple, names: set[str]) -> None:
    if tree[0] == "name":
        names.add(tree[1])
    for part in tree[1:]:
        if isinstance(part, tuple):
            _collect(part, names)
        elif isinstance(part, list):
            for p in part:
                _collect(p, names)


_OPERATORS: dict[str, Callable[[Any, Any], Any]] = {
    "+": np.add, "-": np.subtract, "*": np.multiply, "/": np.divide, "%": np.mod, "<": np.less,
    "<=": np.less_equal, ">": np.greater, ">=": np.greater_equal, "==": np.equal, "!=": np.not_equal,
    "&&": np.logical_and, "||": np.logical_or}


def _broadcast(a: Any, b: Any) -> tuple[Any, Any]:
    """A scalar per invocation (N,) against a vector (N, n): the scalar on every component."""
    a, b = np.asarray(a), np.asarray(b)
    if a.ndim == 1 and b.ndim == 2 and len(a) == len(b):
        a = a[:, None]
    elif b.ndim == 1 and a.ndim == 2 and len(a) == len(b):
        b = b[:, None]
    return a, b


def _evaluate(tree: tuple, variables: Mapping[str, Any], members, text: str) -> Any:
    kind = tree[0]
    if kind == "number":
        return np.asarray(tree[1])
    if kind == "name":
        if tree[1] not in variables:
            raise WatchError(f"{text!r}: no variable {tree[1]!r} here; there are {', '.join(sorted(variables))}")
        return variables[tree[1]]
    if kind == "unary":
        value = np.asarray(_evaluate(tree[2], variables, members, text))
        return -value if tree[1] == "-" else np.logical_not(value) if tree[1] == "!" else value
    if kind == "binary":
        a, b = _broadcast(_evaluate(tree[2], variables, members, text), _evaluate(tree[3], variables, members, text))
        return _OPERATORS[tree[1]](a, b)
    if kind == "call":
        args = [np.asarray(_evaluate(a, variables, members, text)) for a in tree[2]]
        try:
            return FUNCTIONS[tree[1]](*args)
        except (TypeError, ValueError) as exc:
            raise WatchError(f"{text!r}: {tree[1]}() cannot take these arguments ({exc})") from None
    if kind == "member":
        value = _evaluate(tree[1], variables, members, text)
        name = tree[2]
        if isinstance(value, (list, dict)):
            if members is None:
                raise WatchError(f"{text!r}: no member {name!r}")
            return members(value, name)
        value = np.asarray(value)
        for letters in _SWIZZLE_SETS:
            if all(c in letters for c in name) and len(name) <= 4:
                picks = [letters.index(c) for c in name]
                if value.ndim < 2 or max(picks) >= value.shape[-1]:
                    raise WatchError(f"{text!r}: .{name} of a value with "
                                     f"{value.shape[-1] if value.ndim >= 2 else 1} component(s)")
                return value[..., picks[0]] if len(picks) == 1 else value[..., picks]
        raise WatchError(f"{text!r}: .{name} is not a swizzle of a vector")
    if kind == "index":
        value = np.asarray(_evaluate(tree[1], variables, members, text))
        index = np.asarray(_evaluate(tree[2], variables, members, text)).astype(np.int64)
        if value.ndim < 2:
            raise WatchError(f"{text!r}: only vectors, matrices and arrays can be indexed")
        index = np.clip(index, 0, value.shape[1] - 1)
        if index.ndim == 0:
            return value[:, int(index)]
        return value[np.arange(len(value)), np.broadcast_to(index, (len(value),))]
    raise WatchError(f"{text!r}: cannot evaluate {kind}")
