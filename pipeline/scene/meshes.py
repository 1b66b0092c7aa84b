"""Meshes for scenes: pyvista's built-in shapes, files pyvista reads, and its shipped examples.

Every mesh becomes a :class:`Mesh`: triangles only, model-space positions,
one normal per vertex (pyvista's where the mesh has them, computed with
sharp edges kept otherwise), texture coordinates where the mesh has them,
and per-vertex colours for the coloured coordinate axes. pyvista is imported
here only, on first use, since it takes a while to import.

Mesh files are untrusted input (a course hands them out, a CI job renders
what a pull request brings), and VTK's readers trust them: a face that names
a vertex the file lacks corrupts the heap inside VTK's OBJ and PLY readers,
and a truncated binary STL is read as the triangles that are there. So OBJ,
PLY and STL files are checked before VTK parses them, every dataset's cells
are checked against its points before any filter follows them, and VTK's own
errors become a :class:`MeshError` that names the file.
"""

from __future__ import annotations

import re
import struct
from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.errors import PipelineError, shown

# Edges sharper than this (degrees) get a normal per face, so a cone's base
# or a cylinder's caps look flat while their sides look round.
FEATURE_ANGLE = 40.0
# Built-in shapes fit the unit cube centred on the origin; curved ones are
# made with this many segments unless a scene says otherwise.
DEFAULT_RESOLUTION = 32


class MeshError(PipelineError, ValueError):
    """A mesh could not be made or read, or has no triangles."""


@dataclass(frozen=True)
class Mesh:
    """An indexed triangle mesh in model space, ready to be drawn."""

    positions: np.ndarray               # (N, 3) float32, model space
    normals: np.ndarray                 # (N, 3) float32, unit length, model space
    texcoords: np.ndarray | None        # (N, 2) float32, where the mesh has them
    colors: np.ndarray | None           # (N, 3) float32 in [0, 1], where the mesh has them
    triangles: np.ndarray               # (F, 3) int64, counter-clockwise seen from outside

    def edges(self) -> np.ndarray:
        """(E, 2) the triangles' edges, each once: what ``lines`` mode draws."""
        pairs = np.concatenate([self.triangles[:, [0, 1]], self.triangles[:, [1, 2]], self.triangles[:, [2, 0]]])
        return np.unique(np.sort(pairs, axis=1), axis=0)


def builtin(shape: str, resolution: int | None = None) -> Mesh:
    """One of :data:`pipeline.scene.schema.BUILTIN_MESHES`, made by pyvista, y up."""
    import pyvista as pv

    n = resolution or DEFAULT_RESOLUTION
    makers: dict[str, Any] = {
        "cube": lambda: pv.Cube(clean=False),
        "sphere": lambda: pv.Sphere(radius=0.5, theta_resolution=n, phi_resolution=n),
        "plane": lambda: pv.Plane(direction=(0, 1, 0), i_resolution=max(1, n // 4), j_resolution=max(1, n // 4)),
        "cylinder": lambda: pv.Cylinder(direction=(0, 1, 0), radius=0.5, height=1.0, resolution=n),
        "cone": lambda: pv.Cone(direction=(0, 1, 0), radius=0.5, height=1.0, resolution=n),
        "torus": lambda: pv.ParametricTorus(ringradius=0.35, crosssectionradius=0.15, u_res=n, v_res=n, w_res=n)
                 .rotate_x(90, inplace=False),
        "arrow": lambda: pv.Arrow(direction=(1, 0, 0), shaft_resolution=n, tip_resolution=n),
        "axes": lambda: _axes(pv, n),
    }
    return from_pyvista(makers[shape](), f"built-in {shape!r}")


def _axes(pv: Any, n: int) -> Any:
    """Three unit arrows along x, y and z, coloured red, green and blue."""
    parts = []
    for direction in np.eye(3):
        arrow = pv.Arrow(direction=direction, shaft_resolution=n, tip_resolution=n, shaft_radius=0.03,
                         tip_radius=0.08, tip_length=0.2)
        arrow.point_data["colors"] = np.tile(direction, (arrow.n_points, 1))
        parts.append(arrow)
    return parts[0].merge(parts[1:])


def example(name: str) -> Mesh:
    """A mesh shipped inside pyvista's wheel (``pyvista.examples``), so no download is needed."""
    import pyvista.examples

    file = {"globe": "globe.vtk"}.get(name, f"{name}.ply")
    return read(Path(pyvista.examples.__file__).parent / file)


def read(path: str | Path) -> Mesh:
    """A mesh file pyvista reads (OBJ, PLY, STL, VTK/VTP, glTF...), triangulated, checked before and after VTK
    reads it."""
    import pyvista as pv

    path = Path(path)
    what = f"mesh file {str(path)!r}"
    if not path.is_file():
        raise MeshError(f"{what} does not exist")
    data = _vtk_read(path, what, _check_file(path, what))
    if isinstance(data, pv.MultiBlock):      # glTF scenes and other multi-part files
        for part in _parts(data):
            _check_cells(part, what)
        data = data.combine(merge_points=False)
    return from_pyvista(data, what)


def _check_file(path: Path, what: str) -> dict[str, Any]:
    """Check an OBJ, PLY or STL file before VTK parses it; the settings VTK's reader then needs."""
    check = _FILE_CHECKS.get(path.suffix.lower())
    if check is None:
        return {}
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise MeshError(f"cannot read {what}: {exc.strerror}") from None
    return check(data, what)


def _vtk_read(path: Path, what: str, settings: dict[str, Any]) -> Any:
    """The dataset VTK's reader for the file's extension makes; VTK's first error, if any, as a MeshError
    (VTK logs its errors and returns what it has, often nothing). Making the reader already parses an XML
    file's header, so the catcher and the silenced stderr (VTK's output window prints there, beside our one
    line) hold from the start."""
    import pyvista as pv

    from pipeline.images.files import c_stderr_quiet

    failure = None
    with c_stderr_quiet(), pv.vtk_verbosity("off"), pv.VtkErrorCatcher(send_to_logging=False) as caught:
        try:
            reader = pv.get_reader(path)
            for name, value in settings.items():
                getattr(reader.reader, f"Set{name}")(value)
            data = reader.read()
        except Exception as exc:   # pyvista and VTK raise many kinds for unreadable files
            failure = exc
    if caught.error_events:        # the first says most: the later ones are the pipeline giving up
        raise MeshError(f"cannot read {what}: {_first_line(caught.error_events[0].alert)}")
    if failure is not None:
        raise MeshError(f"cannot read {what}: {_first_line(failure)}") from None
    return data


def _first_line(message: object) -> str:
    return str(message).strip().split("\n")[0]


def _parts(data: Any) -> Iterator[Any]:
    """The datasets of a (nested) MultiBlock."""
    import pyvista as pv

    for block in data:
        if isinstance(block, pv.MultiBlock):
            yield from _parts(block)
        elif block is not None:
            yield block


def _check_cells(data: Any, what: str) -> None:
    """Every cell names points the dataset has: VTK's filters (extract_surface, triangulate) follow the ids
    unchecked, so one out of range corrupts memory there."""
    import pyvista as pv

    for kind, cells in _cell_arrays(data):
        offsets = np.asarray(pv.convert_array(cells.GetOffsetsArray()), np.int64)
        ids = np.asarray(pv.convert_array(cells.GetConnectivityArray()), np.int64)
        ends = offsets if len(offsets) else np.zeros(1, np.int64)
        if ends[0] != 0 or ends[-1] != len(ids) or (np.diff(ends) < 0).any():
            raise MeshError(f"{what}: its {kind} offsets do not cover its {len(ids)} point ids")
        bad = np.flatnonzero((ids < 0) | (ids >= data.n_points))
        if len(bad):
            cell = int(np.searchsorted(ends, bad[0], side="right")) - 1
            raise MeshError(f"{what} has {_count(data.n_points, 'point')}, but its {kind} {cell} names point "
                            f"{ids[bad[0]]}")


def _cell_arrays(data: Any) -> list[tuple[str, Any]]:
    """The vtkCellArrays that list a dataset's cells by point id, by the kind of cell; other datasets (images,
    structured grids) have implicit cells."""
    import pyvista as pv

    if isinstance(data, pv.PolyData):
        return [("vertex cell", data.GetVerts()), ("line", data.GetLines()), ("polygon", data.GetPolys()),
                ("triangle strip", data.GetStrips())]
    if isinstance(data, pv.UnstructuredGrid):
        return [("cell", data.GetCells())]
    return []


_PLURALS = {"vertex": "vertices"}


def _count(n: int, noun: str) -> str:
    """``n noun``, plural unless n is 1: 3 vertices, 1 point, 0 normals."""
    return f"{n} {noun if n == 1 else _PLURALS.get(noun, noun + 's')}"


def from_pyvista(data: Any, what: str) -> Mesh:
    """Any pyvista dataset as a :class:`Mesh`: its surface, triangulated, with normals."""
    import pyvista as pv

    _check_cells(data, what)
    surface = data if isinstance(data, pv.PolyData) else data.extract_surface()
    surface = surface.triangulate()
    triangles = np.asarray(surface.regular_faces if surface.n_cells else np.zeros((0, 3)), np.int64)
    if len(triangles) == 0:
        raise MeshError(f"{what} has no triangles ({surface.n_points} points, {surface.n_cells} cells)")
    if "Normals" not in surface.point_data:
        surface = surface.compute_normals(cell_normals=False, split_vertices=True, feature_angle=FEATURE_ANGLE,
                                          consistent_normals=True, auto_orient_normals=False)
        triangles = np.asarray(surface.regular_faces, np.int64)
    positions = np.asarray(surface.points, np.float32)
    if not np.isfinite(positions).all():
        raise MeshError(f"{what} has non-finite vertex positions")
    texcoords = surface.active_texture_coordinates
    colors = surface.point_data.get("colors")
    return Mesh(positions=positions,
                normals=np.asarray(surface.point_data["Normals"], np.float32),
                texcoords=None if texcoords is None else np.asarray(texcoords, np.float32)[:, :2],
                colors=None if colors is None else np.asarray(colors, np.float32)[:, :3],
                triangles=triangles)


# --- OBJ: the statements as VTK reads them, checked at once over the whole file -------------------------------

# The statements of Wavefront's OBJ specification; VTK reads v, vt, vn, f, l, p, g, usemtl and mtllib and
# skips the rest. A line that starts with anything else is not OBJ (a binary file, a byte-order mark...).
_OBJ_STATEMENTS = frozenset(b"v vt vn vp cstype deg bmat step p l f curv curv2 surf parm trim hole scrv sp end con "
                            b"g s mg o bevel c_interp d_interp lod usemtl mtllib shadow_obj trace_obj ctech stech "
                            b"call csh".split())
# What faces, lines and points index, in a corner's order (v/vt/vn).
_OBJ_DATA = {b"v": "vertex", b"vt": "texture coordinate", b"vn": "normal"}
# Elements: their name, fewest corners, and the corners they take, by which of v, vt and vn a corner gives.
_OBJ_ELEMENTS = {
    b"f": ("face", 3, {(True,): "v", (True, True): "v/vt", (True, True, True): "v/vt/vn",
                       (True, False, True): "v//vn"}),
    b"l": ("line", 2, {(True,): "v", (True, True): "v/vt"}),
    b"p": ("point", 1, {(True,): "v"}),
}
# Each line's first word (as VTK's parser takes it; 11 bytes tell every statement from every other word), and
# the text after the keyword of each f, l and p statement.
_OBJ_KEYWORD = re.compile(rb"(?m)^[ \t\r\f\v]*(\S{0,11})")
_OBJ_ELEMENT_TEXT = re.compile(rb"(?m)^[ \t\r\f\v]*(?:f|l|p)(?![^\s])([^\n]*)")
_OBJ_CONTINUED = re.compile(rb"(?m)^[ \t\r\f\v]*(?:f|l|p)(?![^\s])[^\n]*\\[ \t\r\f\v]*$")
_OBJ_INDEX = re.compile(rb"-?[0-9]+")
_OBJ_CHUNK = 2**16             # f, l and p statements checked together
# The bytes of an element's corners, by kind.
_OTHER, _SPACE, _DIGIT, _MINUS, _SLASH, _END = range(6)
_OBJ_BYTES = np.zeros(256, np.uint8)
_OBJ_BYTES[list(b" \t\r\f\v")] = _SPACE
_OBJ_BYTES[list(b"0123456789")] = _DIGIT
_OBJ_BYTES[[ord("-"), ord("/"), ord("\n")]] = _MINUS, _SLASH, _END


def _check_obj(data: bytes, what: str) -> dict[str, Any]:
    """Refuse an OBJ file VTK's reader would crash on or misread: an index outside the vertices, texture
    coordinates or normals (positive ones count from 1 over the whole file, negative ones back from the
    statement), a malformed corner, a line that is no OBJ statement. Numbers VTK cannot parse it reports
    itself, with the line."""
    if b"\\" in data and _OBJ_CONTINUED.search(data):
        _check_obj_statements(_obj_statements(data), what)
    else:
        _check_obj_lines(data, what)
    return {}


def _check_obj_lines(data: bytes, what: str) -> None:
    """Every line at once in NumPy (a million faces take a second); a line not plainly right is then checked
    alone, which says what is wrong with it."""
    found, keyword_of_line = np.unique(np.array(_OBJ_KEYWORD.findall(data)), return_inverse=True)
    keywords = found[keyword_of_line]
    counts = np.cumsum([keyword_of_line == np.searchsorted(found, kind) if kind in found else
                        np.zeros(len(keywords), bool) for kind in _OBJ_DATA], axis=1)   # v, vt, vn up to each line
    known = np.array([k in _OBJ_STATEMENTS or k == b"" or k.startswith(b"#") for k in found])
    plain = known[keyword_of_line]
    elements = np.flatnonzero(np.array([k in _OBJ_ELEMENTS for k in found])[keyword_of_line])
    texts = _OBJ_ELEMENT_TEXT.findall(data)
    for i in range(0, len(texts), _OBJ_CHUNK):          # in chunks, to keep the arrays a few MB
        chunk = elements[i:i + _OBJ_CHUNK]
        plain[chunk] = _obj_plain_elements(texts[i:i + _OBJ_CHUNK], keywords[chunk], counts[:, chunk], counts[:, -1])
    lines = data.split(b"\n") if not plain.all() else []
    totals = Counter(dict(zip(_OBJ_DATA, counts[:, -1].tolist())))
    for line in np.flatnonzero(~plain):
        before = dict(zip(_OBJ_DATA, counts[:, line].tolist()))
        _check_obj_statement(_obj_words(lines[line]), before, totals, what, int(line) + 1)


def _obj_plain_elements(texts: list[bytes], keywords: np.ndarray, before: np.ndarray,
                        totals: np.ndarray) -> np.ndarray:
    """Which f, l and p statements (their text after the keyword) are plainly right: corners of whole numbers
    in one form the statement takes, enough of them, every index naming what the file has (``before``: the
    v, vt and vn before each statement, (3, statements); ``totals``: in the file)."""
    text = np.frombuffer(b"\n".join(texts) + b"\n", np.uint8)
    kind = _OBJ_BYTES[text]
    ends = np.flatnonzero(kind == _END)                           # one per statement
    minus = np.flatnonzero(kind == _MINUS)                        # a minus starts a number: after a space or slash
    kind[minus[(kind[minus + 1] != _DIGIT) | (kind[minus - 1] == _DIGIT) | (kind[minus - 1] == _MINUS)]] = _OTHER
    first, statement, form, malformed = _obj_corners(kind, ends)
    wrong = np.zeros(len(texts), bool)
    wrong[np.searchsorted(ends, np.flatnonzero(kind == _OTHER))] = True
    wrong[statement[malformed]] = True
    form_of = np.zeros(len(texts), np.int64)
    form_of[statement] = form
    least, most_form = (np.select([keywords == b"f", keywords == b"l"], choices, default)
                        for choices, default in (([3, 2], 1), ([3, 1], 0)))
    wrong |= (np.bincount(statement, minlength=len(texts)) < least) | (form_of > most_form)
    wrong[_obj_unnamed(text, kind, first, statement, before, totals)] = True
    return ~wrong


def _obj_corners(kind: np.ndarray, ends: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Each corner (a run of digits, minus signs and slashes in the statements' bytes, by ``kind``): its first
    byte, its statement, its form (0: v, 1: v/vt, 2: v/vt/vn, 3: v//vn), and whether it is malformed or
    unlike its statement's first corner."""
    word = (kind == _DIGIT) | (kind == _MINUS) | (kind == _SLASH)
    first = np.flatnonzero(word & ~np.r_[False, word[:-1]])
    last = np.flatnonzero(word & ~np.r_[word[1:], False])
    statement = np.searchsorted(ends, first)
    slashes = np.flatnonzero(kind == _SLASH)
    doubles = slashes[kind[slashes + 1] == _SLASH]
    n_slashes, n_doubles = (np.searchsorted(at, last, "right") - np.searchsorted(at, first) for at in (slashes, doubles))
    form = n_slashes + n_doubles
    malformed = ((kind[first] == _SLASH) | (kind[last] != _DIGIT) | (n_slashes > 2) | (n_doubles > 1)
                 | ((n_doubles == 1) & (n_slashes != 2)) | (form != form[np.searchsorted(statement, statement)]))
    return first, statement, form, malformed


def _obj_unnamed(text: np.ndarray, kind: np.ndarray, first: np.ndarray, statement: np.ndarray,
                 before: np.ndarray, totals: np.ndarray) -> np.ndarray:
    """The statements with an index that names none of the file's vertices, texture coordinates or normals:
    each number of a corner is v, vt or vn by the slashes before it in the corner."""
    numeric = (kind == _DIGIT) | (kind == _MINUS)
    starts = np.flatnonzero(numeric & ~np.r_[False, numeric[:-1]])
    values = _whole_numbers(text, starts, np.flatnonzero(numeric & ~np.r_[numeric[1:], False]) + 1)
    corner = np.searchsorted(first, starts, "right") - 1
    slashes = np.flatnonzero(kind == _SLASH)
    slot = np.minimum(np.searchsorted(slashes, starts) - np.searchsorted(slashes, first[corner]), 2)
    at = statement[corner]
    named = ((values >= 1) & (values <= totals[slot])) | ((values <= -1) & (-values <= before[slot, at]))  # NaN: no
    return at[~named]


def _obj_statements(data: bytes) -> list[tuple[int, list[bytes]]]:
    """The file's statements as (line number, words), one by one: f, l and p statements go on over a line
    ending in a backslash."""
    statements: list[tuple[int, list[bytes]]] = []
    pending: tuple[int, list[bytes]] | None = None
    for number, line in enumerate(data.split(b"\n"), start=1):
        words = _obj_words(line)
        if pending is not None:
            number, words = pending[0], pending[1] + words
            pending = None
        if words and words[-1] == b"\\" and words[0] in _OBJ_ELEMENTS:
            pending = number, words[:-1]
        elif words:
            statements.append((number, words))
    if pending is not None:
        statements.append(pending)
    return statements


def _obj_words(line: bytes) -> list[bytes]:
    """A line's words, split as VTK splits them (at ASCII white space), up to a word that starts a comment."""
    words = line.split()
    return words[:next((i for i, w in enumerate(words) if w.startswith(b"#")), len(words))]


def _check_obj_statements(statements: list[tuple[int, list[bytes]]], what: str) -> None:
    totals = Counter(words[0] for _, words in statements)
    before = dict.fromkeys(_OBJ_DATA, 0)
    for number, words in statements:
        _check_obj_statement(words, before, totals, what, number)
        if words[0] in before:
            before[words[0]] += 1


def _check_obj_statement(words: list[bytes], before: dict[bytes, int], totals: Counter[bytes], what: str,
                         number: int) -> None:
    """One statement (line ``number``): a known one, and for a face, line or point its corners' form and each
    index against the file's vertices, texture coordinates and normals."""
    keyword = words[0]
    if keyword not in _OBJ_STATEMENTS:
        raise MeshError(f"{what}: line {number}: {shown(keyword.decode('latin-1'))} is not an OBJ statement")
    if keyword not in _OBJ_ELEMENTS:
        return
    name, least, forms = _OBJ_ELEMENTS[keyword]
    corners = words[1:]
    if len(corners) < least:
        raise MeshError(f"{what}: line {number}: a {name} needs at least {_count(least, 'vertex')}, "
                        f"got {len(corners)}")
    first = None
    for corner in corners:
        parts = corner.split(b"/")
        given = tuple(map(bool, parts))          # which of v, vt and vn the corner gives
        if given not in forms or not all(map(_OBJ_INDEX.fullmatch, filter(None, parts))):
            raise MeshError(f"{what}: line {number}: {shown(corner.decode('latin-1'))} is not a {name} corner "
                            f"({', '.join(forms.values())}, in whole numbers)")
        if first is None:
            first = given
        elif given != first:
            raise MeshError(f"{what}: line {number}: the {name}'s corners do not all give the same data "
                            f"({shown(b' '.join(corners).decode('latin-1'))})")
        for kind, index in zip(_OBJ_DATA, parts):
            if index and not 0 < int(index) <= totals[kind] and not 0 < -int(index) <= before[kind]:
                raise MeshError(f"{what}: line {number}: {_obj_index_error(int(index), kind, before, totals, name)}")


def _obj_index_error(index: int, kind: bytes, before: dict[bytes, int], totals: Counter[bytes], name: str) -> str:
    """Why ``index`` names none of the file's vertices, texture coordinates or normals."""
    noun = _OBJ_DATA[kind]
    if index == 0:
        return f"{noun} index 0: OBJ counts from 1 (and back from -1)"
    if index < 0:
        return f"the {name} names {noun} {index}, {-index} back, but the file has {_count(before[kind], noun)} before it"
    return f"the {name} names {noun} {index}, but the file has {_count(totals[kind], noun)}"


# --- PLY: the header, and the body walked element by element ------------------------------------------------

_PLY_FORMATS = {"ascii": "", "binary_little_endian": "<", "binary_big_endian": ">"}
_PLY_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2",
              "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
              "float": "f4", "float32": "f4", "double": "f8", "float64": "f8"}
# The face element's list of vertex indices, under the names VTK reads, and the most corners VTK reads of a face.
_PLY_INDICES = ("vertex_indices", "vertex_index")
_PLY_MOST_CORNERS = 255


@dataclass(frozen=True)
class _PlyProperty:
    """One property of a PLY element: a value, or a list (``length`` is the type of its length)."""

    name: str
    item: str                      # NumPy type code, without byte order
    length: str | None = None


@dataclass
class _PlyElement:
    """One element of a PLY header: its name, how many rows the header declares, and their properties."""

    name: str
    rows: int
    properties: list[_PlyProperty] = field(default_factory=list)

    @property
    def lists(self) -> list[_PlyProperty]:
        return [p for p in self.properties if p.length is not None]


# Each list property's values, by name: (the rows' lengths, all items one row after the other).
_Lists = dict[str, tuple[np.ndarray, np.ndarray]]


def _check_ply(data: bytes, what: str) -> dict[str, Any]:
    """Refuse a PLY file VTK's reader would crash on or misread: a body shorter than the header declares, a
    face naming a vertex the file lacks, no vertices, an element or property declared twice."""
    order, elements, start = _ply_header(data, what)
    vertex = next((e for e in elements if e.name == "vertex"), None)
    if vertex is None or not {"x", "y", "z"} <= {p.name for p in vertex.properties}:
        raise MeshError(f"{what} has no vertex element with x, y and z properties")
    if vertex.rows == 0:
        raise MeshError(f"{what} declares 0 vertices")
    if any(e.name == "face" for e in elements[:elements.index(vertex)]):
        raise MeshError(f"{what} declares its faces before its vertices; VTK reads the vertices first")
    face = next((e for e in elements if e.name == "face"), None)
    indices = face and next((p for p in face.lists if p.name in _PLY_INDICES), None)
    if indices and indices.item[0] == "f":
        raise MeshError(f"{what}: the faces' {indices.name} are floating-point numbers; they must be integers")
    words = None if order else _Words.of(memoryview(data)[start:], what)
    position = start if order else 0
    for element in elements:
        if words is None:
            position, lists = _ply_binary_rows(data, position, element, order, what)
        else:
            position, lists = _ply_ascii_rows(words, position, element, what)
        if indices and element is face:
            _check_ply_faces(*lists[indices.name], vertex.rows, what)
    return {}


def _ply_header(data: bytes, what: str) -> tuple[str, list[_PlyElement], int]:
    """The body's byte order ("" for ASCII), the elements, and where the body starts."""
    end = re.search(rb"^end_header[ \t\r]*\n", data, re.MULTILINE)
    if not data.startswith(b"ply") or end is None:
        raise MeshError(f"{what} is not a PLY file: it needs a header from 'ply' to 'end_header'")
    order, elements = None, []
    for number, raw in enumerate(data[:end.start()].split(b"\n")[1:], start=2):
        line = raw.decode("latin-1")
        words = line.split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        if words[0] == "format" and len(words) == 3 and words[1] in _PLY_FORMATS:
            order = _PLY_FORMATS[words[1]]
        elif words[0] == "element" and len(words) == 3 and words[2].isdigit():
            if any(e.name == words[1] for e in elements):
                raise MeshError(f"{what}: header line {number}: element {words[1]!r} is declared twice")
            elements.append(_PlyElement(words[1], int(words[2])))
        elif words[0] == "property" and elements and (prop := _ply_property(words)) is not None:
            if any(p.name == prop.name for p in elements[-1].properties):
                raise MeshError(f"{what}: header line {number}: property {prop.name!r} is declared twice")
            elements[-1].properties.append(prop)
        else:
            raise MeshError(f"{what}: header line {number}: {shown(line.strip())} is not a PLY header line")
    if order is None:
        raise MeshError(f"{what}: the PLY header has no 'format ascii|binary_little_endian|binary_big_endian' line")
    bare = next((e for e in elements if not e.properties), None)
    if bare is not None:       # rows of nothing: as many as the header likes, all in no bytes
        raise MeshError(f"{what}: element {bare.name!r} has no properties")
    return order, elements, end.end()


def _ply_property(words: list[str]) -> _PlyProperty | None:
    """``property TYPE NAME`` or ``property list LENGTH-TYPE TYPE NAME`` (an integer length), else None."""
    if len(words) == 3 and words[1] in _PLY_TYPES:
        return _PlyProperty(words[2], _PLY_TYPES[words[1]])
    if len(words) == 5 and words[1] == "list" and _PLY_TYPES.get(words[2], "f")[0] in "iu" and words[3] in _PLY_TYPES:
        return _PlyProperty(words[4], _PLY_TYPES[words[3]], _PLY_TYPES[words[2]])
    return None


def _ply_binary_rows(data: bytes, pos: int, element: _PlyElement, order: str, what: str) -> tuple[int, _Lists]:
    """Where the element's rows end, from byte ``pos``, and its lists: at once where every row's lists have
    the first row's lengths (most files: every face a triangle), else row by row."""
    if not element.rows:
        return pos, _ply_walk_binary(data, pos, element, order, 0, what)[1]
    lengths = {name: int(n[0]) for name, (n, _) in _ply_walk_binary(data, pos, element, order, 1, what)[1].items()}
    row = np.dtype([f for i, p in enumerate(element.properties) for f in
                    ([(f"v{i}", order + p.item)] if p.length is None else
                     [(f"n{i}", order + p.length), (f"v{i}", order + p.item, (lengths[p.name],))])])
    end = pos + element.rows * row.itemsize
    if end <= len(data):
        table = np.frombuffer(data, row, element.rows, pos)
        lists = {p.name: (table[f"n{i}"].astype(np.int64), table[f"v{i}"].reshape(-1))
                 for i, p in enumerate(element.properties) if p.length is not None}
        if all((n == lengths[name]).all() for name, (n, _) in lists.items()):
            return end, lists
    if not element.lists:
        raise _ply_truncated(element, (len(data) - pos) // row.itemsize, what)
    return _ply_walk_binary(data, pos, element, order, element.rows, what)


def _ply_walk_binary(data: bytes, pos: int, element: _PlyElement, order: str, rows: int,
                     what: str) -> tuple[int, _Lists]:
    """The first ``rows`` rows from byte ``pos``, one by one: where they end, and their lists."""
    spans: dict[str, tuple[list[int], list[int]]] = {p.name: ([], []) for p in element.lists}
    sizes = [(p, np.dtype(p.item).itemsize, p.length and struct.Struct(order + np.dtype(p.length).char))
             for p in element.properties]
    for index in range(rows):
        for p, size, length in sizes:
            if length:
                if pos + length.size > len(data):
                    raise _ply_truncated(element, index, what)
                n = length.unpack_from(data, pos)[0]
                if n < 0:
                    raise MeshError(f"{what}: {element.name} {index}: list {p.name!r} has length {n}")
                spans[p.name][0].append(pos + length.size)
                spans[p.name][1].append(n)
                pos += length.size + n * size
            else:
                pos += size
        if pos > len(data):
            raise _ply_truncated(element, index, what)
    raw = np.frombuffer(data, np.uint8)
    lists = {}
    for p in element.lists:
        starts, lengths = (np.array(v, np.int64) for v in spans[p.name])
        size = np.dtype(p.item).itemsize
        at = _item_positions(starts, lengths, size)[:, None] + np.arange(size)
        lists[p.name] = (lengths, raw[at].reshape(-1).view(order + p.item))
    return pos, lists


def _ply_ascii_rows(words: _Words, pos: int, element: _PlyElement, what: str) -> tuple[int, _Lists]:
    """Where the element's rows end, from word ``pos`` (VTK reads an ASCII body as words, whatever its
    lines), and its lists: at once where each row is a line of its own (as writers write them), else row by
    row."""
    lines = words.line_starts
    k = int(np.searchsorted(lines, pos))
    if k + element.rows < len(lines) and lines[k] == pos:
        lists = _ply_ascii_lines(words, lines[k:k + element.rows], lines[k + 1:k + element.rows + 1], element, what)
        if lists is not None:
            return int(lines[k + element.rows]), lists
    return _ply_walk_ascii(words, pos, element, element.rows, what)


def _ply_ascii_lines(words: _Words, starts: np.ndarray, ends: np.ndarray, element: _PlyElement,
                     what: str) -> _Lists | None:
    """The element's lists, read at once, if each row is the line of words from ``starts`` to ``ends``;
    else None."""
    at, spans = starts.copy(), {}
    for p in element.properties:
        if p.length is not None:
            n = words.integers(np.minimum(at, len(words) - 1))
            if not ((n >= 0) & (n <= np.iinfo(p.length).max) & (at < ends)).all():
                return None
            spans[p.name] = at + 1, n.astype(np.int64)
            at = at + spans[p.name][1]
        at = at + 1
    if (at != ends).any():
        return None
    return {p.name: (spans[p.name][1], _ply_ascii_items(words, _item_positions(*spans[p.name], 1), p, what))
            for p in element.lists}


def _ply_walk_ascii(words: _Words, pos: int, element: _PlyElement, rows: int, what: str) -> tuple[int, _Lists]:
    """The first ``rows`` rows from word ``pos``, one by one: where they end, and their lists."""
    spans: dict[str, tuple[list[int], list[int]]] = {p.name: ([], []) for p in element.lists}
    for index in range(rows):
        for p in element.properties:
            if pos >= len(words):
                raise _ply_truncated(element, index, what)
            if p.length is not None:
                n = words.integers(np.array([pos]))[0]
                if not 0 <= n <= np.iinfo(p.length).max:
                    raise MeshError(f"{what}: {element.name} {index}: list {p.name!r} has length "
                                    f"{shown(words.word(pos))}, not a whole number in the range of {p.length}")
                spans[p.name][0].append(pos + 1)
                spans[p.name][1].append(int(n))
                pos += int(n)
            pos += 1
        if pos > len(words):
            raise _ply_truncated(element, index, what)
    lists = {}
    for p in element.lists:
        starts, lengths = (np.array(v, np.int64) for v in spans[p.name])
        lists[p.name] = (lengths, _ply_ascii_items(words, _item_positions(starts, lengths, 1), p, what))
    return pos, lists


def _ply_ascii_items(words: _Words, positions: np.ndarray, p: _PlyProperty, what: str) -> np.ndarray:
    """The words at ``positions``, items of a list: an integer list's as integers, whole numbers in the range of
    its type (other lists' as whole numbers, NaN where they are none: only face indices are used)."""
    items = words.integers(positions)
    if p.item[0] not in "iu":
        return items
    info = np.iinfo(p.item)
    bad = np.flatnonzero(~((items >= info.min) & (items <= info.max)))
    if len(bad):
        raise MeshError(f"{what}: list {p.name!r} holds {shown(words.word(positions[bad[0]]))}, not a whole "
                        f"number in the range of {p.item}")
    return items.astype(np.int64)


_WHITE = np.zeros(256, bool)
_WHITE[list(b" \t\n\r\f\v")] = True
_STRAY = ~_WHITE                      # the bytes of no decimal number, nan or inf
_STRAY[list(b"0123456789+-.eEnNaAiIfF")] = False
_MOST_DIGITS = 12      # of a whole number read from text: more than any count or index a file can hold


@dataclass(frozen=True)
class _Words:
    """The words of an ASCII body, split at white space as VTK splits them: where each starts and ends, and
    which starts a line (``line_starts``: the first word of each line that has one, then the word count)."""

    text: np.ndarray
    starts: np.ndarray
    ends: np.ndarray
    line_starts: np.ndarray

    @classmethod
    def of(cls, body: memoryview, what: str) -> _Words:
        """The words of ``body``, which must all be numbers as far as their bytes tell."""
        text = np.frombuffer(body, np.uint8)
        white = np.r_[True, _WHITE[text], True]        # a word starts after white space and ends before it
        starts, ends = np.flatnonzero(white[:-1] > white[1:]), np.flatnonzero(white[:-1] < white[1:])
        del white
        if _STRAY[text].any():
            i = int(np.searchsorted(ends, np.argmax(_STRAY[text]), "right"))
            raise MeshError(f"{what}: {shown(bytes(body[starts[i]:ends[i]]).decode('latin-1'))} in the body is "
                            "not a number")
        line = np.searchsorted(np.flatnonzero(text == ord("\n")), starts)
        firsts = np.flatnonzero(np.r_[True, line[1:] != line[:-1]])[:len(starts)]
        return cls(text, starts, ends, np.r_[firsts, len(starts)])

    def __len__(self) -> int:
        return len(self.starts)

    def word(self, index: int) -> str:
        return self.text[self.starts[index]:self.ends[index]].tobytes().decode("latin-1")

    def integers(self, index: np.ndarray) -> np.ndarray:
        """The words at ``index`` as whole numbers (float64), NaN where a word is none."""
        return _whole_numbers(self.text, self.starts[index], self.ends[index])


def _whole_numbers(text: np.ndarray, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """The whole numbers (a minus or not, then digits) written in ``text[starts[i]:ends[i]]``, as float64, read
    in NumPy a digit at a time; NaN for a word that is none, infinity past 12 digits."""
    if not len(starts):
        return np.zeros(0)
    minus = text[starts] == ord("-")
    first = starts + minus
    length = ends - first
    value, whole = np.zeros(len(starts)), length > 0
    for column in range(min(int(length.max()), _MOST_DIGITS)):
        inside = column < length
        digit = text[np.minimum(first + column, len(text) - 1)].astype(np.int64) - ord("0")
        whole &= ~inside | ((digit >= 0) & (digit <= 9))
        value = np.where(inside, value * 10 + digit, value)
    value[length > _MOST_DIGITS] = np.inf
    return np.where(whole, np.where(minus, -value, value), np.nan)


def _item_positions(starts: np.ndarray, lengths: np.ndarray, size: int) -> np.ndarray:
    """Where each item of lists of ``lengths`` items of ``size`` starting at ``starts`` lies, in order."""
    first = np.cumsum(lengths) - lengths
    return np.repeat(starts, lengths) + (np.arange(int(lengths.sum())) - np.repeat(first, lengths)) * size


def _ply_truncated(element: _PlyElement, held: int, what: str) -> MeshError:
    return MeshError(f"{what}: the header declares {_count(element.rows, element.name + ' row')}, but the file "
                     f"holds {held} (it is truncated, or the header is wrong)")


def _check_ply_faces(lengths: np.ndarray, items: np.ndarray, vertices: int, what: str) -> None:
    """Each face has 3 to 255 corners, each the index of one of the file's vertices."""
    odd = np.flatnonzero((lengths < 3) | (lengths > _PLY_MOST_CORNERS))
    if len(odd):
        raise MeshError(f"{what}: face {odd[0]} has {_count(int(lengths[odd[0]]), 'corner')}; a face has 3 to "
                        f"{_PLY_MOST_CORNERS}, the most VTK's reader takes")
    bad = np.flatnonzero((items < 0) | (items >= vertices))
    if len(bad):
        face = int(np.searchsorted(np.cumsum(lengths), bad[0], side="right"))
        raise MeshError(f"{what}: face {face} names vertex {shown(items[bad[0]])}, but the file has "
                        f"{_count(vertices, 'vertex')} (0 to {vertices - 1})")


# --- STL: a binary file's triangle count against its size ----------------------------------------------------

_STL_HEADER, _STL_TRIANGLE = 84, 50       # bytes: 80 of header and the triangle count; 12 floats and 2 bytes each


def _check_stl(data: bytes, what: str) -> dict[str, Any]:
    """Refuse a binary STL whose header counts other triangles than the file holds (VTK reads what is there,
    so a truncated file would render in part); read an ASCII one strictly (VTK would retry a broken one as
    binary)."""
    if data.startswith(b"solid") and b"\0" not in data:   # a binary file's zero bytes: its floats, its attribute count
        return {"RelaxedConformance": False}
    if len(data) < _STL_HEADER:
        raise MeshError(f"{what} has {_count(len(data), 'byte')}: too few for an STL file (a binary one's header "
                        f"is {_STL_HEADER})")
    count = int.from_bytes(data[80:84], "little")
    held, over = divmod(len(data) - _STL_HEADER, _STL_TRIANGLE)
    if (count, over) != (held, 0):
        rest = f" and {_count(over, 'byte')}" if over else ""
        raise MeshError(f"{what}: its header counts {_count(count, 'triangle')} ({_STL_HEADER + _STL_TRIANGLE * count} "
                        f"bytes), but the file has {len(data)} bytes ({_count(held, 'triangle')}{rest})")
    return {}


_FILE_CHECKS: dict[str, Callable[[bytes, str], dict[str, Any]]] = {
    ".obj": _check_obj, ".ply": _check_ply, ".stl": _check_stl}
