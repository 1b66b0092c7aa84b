"""Untrusted mesh files: a malformed OBJ, PLY, STL or VTK file is a MeshError that names the file and what is
wrong (the line of an OBJ statement, the face of a PLY), never a crash inside VTK's readers (out-of-range faces
corrupted the heap there: SIGABRT or SIGSEGV) nor a silently partial mesh. Each hostile file is read in a
process of its own, so one that still crashed would fail its test instead of killing pytest."""

from __future__ import annotations

import multiprocessing
import struct
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.errors import SceneError
from pipeline.scene import load_scene, meshes
from pipeline.scene.meshes import MeshError, read

TRIANGLE = b"v 0 0 0\nv 1 0 0\nv 0 1 0\n"
XYZ = b"element vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
FACES = b"element face %d\nproperty list uchar int vertex_indices\n"
CORNERS = struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0)


def ascii_ply(header: bytes, body: bytes) -> bytes:
    return b"ply\nformat ascii 1.0\n" + header + b"end_header\n" + body


def binary_ply(header: bytes, body: bytes, order: str = "little") -> bytes:
    return b"ply\nformat binary_%s_endian 1.0\n" % order.encode() + header + b"end_header\n" + body


def binary_stl(counted: int, held: int, header: bytes = b"") -> bytes:
    facet = struct.pack("<12fH", 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0)
    return header.ljust(80, b" ") + struct.pack("<I", counted) + facet * held


LEGACY_VTK = b"# vtk DataFile Version 3.0\nhostile\nASCII\nDATASET %s\nPOINTS 3 float\n0 0 0 1 0 0 0 1 0\n%s"
VTP = b"""<?xml version="1.0"?>
<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="UInt64">
<PolyData><Piece NumberOfPoints="3" NumberOfPolys="1">
<Points><DataArray type="Float32" NumberOfComponents="3" format="ascii">0 0 0 1 0 0 0 1 0</DataArray></Points>
<Polys><DataArray type="Int64" Name="connectivity" format="ascii">0 1 100</DataArray>
<DataArray type="Int64" Name="offsets" format="ascii">3</DataArray></Polys>
</Piece></PolyData></VTKFile>
"""

# name: (file name, its bytes, what the message must say after "mesh file '<path>'")
HOSTILE = {
    "OBJ face past the last vertex": ("a.obj", TRIANGLE + b"f 1 2 100\n",
                                      ["line 4: the face names vertex 100, but the file has 3 vertices"]),
    "OBJ quad past the last vertex": ("a.obj", TRIANGLE + b"f 1 2 3 100\n", ["line 4", "vertex 100"]),
    "OBJ zero-based face": ("a.obj", TRIANGLE + b"f 0 1 2\n", ["line 4: vertex index 0: OBJ counts from 1"]),
    "OBJ negative index before the start": ("a.obj", TRIANGLE + b"f -1 -2 -4\n",
                                            ["line 4: the face names vertex -4, 4 back, but the file has "
                                             "3 vertices before it"]),
    "OBJ negative index before its vertices": ("a.obj", b"f -1 -2 -3\n" + TRIANGLE, ["line 1", "vertex -1"]),
    "OBJ texture coordinate past the last": ("a.obj", TRIANGLE + b"vt 0 0\nf 1/1 2/9 3/1\n",
                                             ["line 5: the face names texture coordinate 9, but the file has "
                                              "1 texture coordinate"]),
    "OBJ normal past the last": ("a.obj", TRIANGLE + b"vn 0 0 1\nf 1//1 2//1 3//2\n", ["line 5", "normal 2"]),
    "OBJ index past 64 bits": ("a.obj", TRIANGLE + b"f 1 2 99999999999999999999\n",
                               ["vertex 99999999999999999999"]),
    "OBJ non-numeric corner": ("a.obj", TRIANGLE + b"f 1 2 x\n", ["line 4: 'x' is not a face corner"]),
    "OBJ corner of four parts": ("a.obj", TRIANGLE + b"f 1/1/1/1 2 3\n", ["line 4: '1/1/1/1' is not a face corner"]),
    "OBJ corners that differ": ("a.obj", TRIANGLE + b"vt 0 0\nf 1/1 2 3/1\n",
                                ["line 5: the face's corners do not all give the same data"]),
    "OBJ face of two corners": ("a.obj", TRIANGLE + b"f 1 2\n", ["line 4: a face needs at least 3 vertices"]),
    "OBJ line past the last vertex": ("a.obj", TRIANGLE + b"l 1 50\n", ["line 4: the line names vertex 50"]),
    "OBJ point past the last vertex": ("a.obj", TRIANGLE + b"p 50\n", ["line 4: the point names vertex 50"]),
    "OBJ face past the end, with a comment": ("a.obj", TRIANGLE + b"f 1 2 100 # the last\n", ["line 4", "100"]),
    "OBJ face continued past the end": ("a.obj", TRIANGLE + b"f 1 2 \\\n 100\n", ["line 4", "vertex 100"]),
    "OBJ garbage line": ("a.obj", b"\x00\xff\xfe garbage\n" + TRIANGLE + b"f 1 2 3\n",
                         ["line 1: '\\x00\u00ff\u00fe' is not an OBJ statement"]),
    "OBJ that is a PNG": ("a.obj", b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", ["line 1", "is not an OBJ statement"]),
    "OBJ non-numeric vertex": ("a.obj", b"v 0 0 zz\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", ["cannot read", "L.1"]),
    "OBJ empty": ("a.obj", b"", ["has no triangles"]),
    "PLY face past the last vertex": ("a.ply", ascii_ply(XYZ + FACES % 1, b"0 0 0\n1 0 0\n0 1 0\n3 0 1 100\n"),
                                      ["face 0 names vertex 100, but the file has 3 vertices (0 to 2)"]),
    "binary PLY face past the last vertex": ("a.ply", binary_ply(XYZ + FACES % 1, CORNERS + struct.pack(
        "<Biii", 3, 0, 1, 100000)), ["face 0 names vertex 100000"]),
    "big-endian PLY face past the last vertex": ("a.ply", binary_ply(XYZ + FACES % 1, struct.pack(
        ">9f", 0, 0, 0, 1, 0, 0, 0, 1, 0) + struct.pack(">Biii", 3, 0, 1, 3), "big"), ["face 0 names vertex 3"]),
    "binary PLY negative index": ("a.ply", binary_ply(XYZ + FACES % 1, CORNERS + struct.pack("<Biii", 3, 0, 1, -5)),
                                  ["face 0 names vertex -5"]),
    "PLY of 0 vertices": ("a.ply", ascii_ply(XYZ.replace(b"3", b"0") + FACES % 1, b"3 0 1 2\n"),
                          ["declares 0 vertices"]),
    "binary PLY with fewer vertices than declared": ("a.ply", binary_ply(XYZ.replace(b"3", b"1000000") + FACES % 1,
                                                                         CORNERS + struct.pack("<Biii", 3, 0, 1, 2)),
                                                     ["the header declares 1000000 vertex rows, but the file holds 4"]),
    "binary PLY with fewer faces than declared": ("a.ply", binary_ply(XYZ + FACES % 1000000,
                                                                      CORNERS + struct.pack("<Biii", 3, 0, 1, 2)),
                                                  ["the header declares 1000000 face rows, but the file holds 1"]),
    "binary PLY list longer than the file": ("a.ply", binary_ply(XYZ + FACES % 1, CORNERS + struct.pack(
        "<Biii", 255, 0, 1, 2)), ["the header declares 1 face row, but the file holds 0"]),
    "binary PLY list of negative length": ("a.ply", binary_ply(
        XYZ + b"element face 1\nproperty list char int vertex_indices\n", CORNERS + struct.pack("<bi", -1, 0)),
        ["face 0: list 'vertex_indices' has length -1"]),
    "PLY faces before vertices": ("a.ply", ascii_ply(FACES % 1 + XYZ, b"3 0 1 2\n0 0 0\n1 0 0\n0 1 0\n"),
                                  ["declares its faces before its vertices"]),
    "PLY face of 300 corners": ("a.ply", ascii_ply(XYZ + b"element face 1\nproperty list int int vertex_indices\n",
                                                   b"0 0 0\n1 0 0\n0 1 0\n300" + b" 0 1 2" * 100 + b"\n"),
                                ["face 0 has 300 corners; a face has 3 to 255"]),
    "PLY element of no properties": ("a.ply", ascii_ply(XYZ + b"element nothing 1000000000\n" + FACES % 1,
                                                       b"0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"),
                                     ["element 'nothing' has no properties"]),
    "PLY vertices declared twice": ("a.ply", ascii_ply(XYZ + XYZ.replace(b"3", b"1000") + FACES % 1, b""),
                                    ["header line 7: element 'vertex' is declared twice"]),
    "PLY floating-point indices": ("a.ply", ascii_ply(XYZ + b"element face 1\nproperty list uchar float "
                                                      b"vertex_indices\n", b"0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"),
                                   ["vertex_indices are floating-point numbers"]),
    "PLY index that is no whole number": ("a.ply", ascii_ply(XYZ + FACES % 1, b"0 0 0\n1 0 0\n0 1 0\n3 0 1 1.5\n"),
                                          ["list 'vertex_indices' holds '1.5'"]),
    "PLY list length past its type": ("a.ply", ascii_ply(XYZ + FACES % 1, b"0 0 0\n1 0 0\n0 1 0\n300 0 1 2\n"),
                                      ["face 0: list 'vertex_indices' has length '300'"]),
    "PLY non-numeric vertex": ("a.ply", ascii_ply(XYZ + FACES % 1, b"0 0 zz\n1 0 0\n0 1 0\n3 0 1 2\n"),
                               ["'zz' in the body is not a number"]),
    "PLY empty": ("a.ply", b"", ["is not a PLY file"]),
    "STL truncated": ("a.stl", binary_stl(1000, 10),
                      ["its header counts 1000 triangles (50084 bytes), but the file has 584 bytes (10 triangles)"]),
    "STL truncated, with a 'solid' header": ("a.stl", binary_stl(1000, 10, b"solid by an exporter"),
                                             ["1000 triangles", "(10 triangles)"]),
    "STL longer than counted": ("a.stl", binary_stl(10, 12), ["counts 10 triangles", "(12 triangles)"]),
    "STL counting 2^32 - 1 triangles": ("a.stl", binary_stl(2**32 - 1, 1), ["4294967295 triangles"]),
    "STL empty": ("a.stl", b"", ["has 0 bytes: too few for an STL file"]),
    "legacy VTK polygon past the last point": ("a.vtk", LEGACY_VTK % (b"POLYDATA", b"POLYGONS 1 4\n3 0 1 100\n"),
                                               ["has 3 points, but its polygon 0 names point 100"]),
    "legacy VTK cell past the last point": ("a.vtk", LEGACY_VTK % (b"UNSTRUCTURED_GRID",
                                                                   b"CELLS 1 4\n3 0 1 100\nCELL_TYPES 1\n5\n"),
                                            ["has 3 points, but its cell 0 names point 100"]),
    "VTP polygon past the last point": ("a.vtp", VTP, ["has 3 points, but its polygon 0 names point 100"]),
}


def _message(path: str) -> str:
    """What read() says of the file: its MeshError's message (run in a worker process)."""
    try:
        read(path)
    except MeshError as exc:
        return str(exc)
    return "read without an error"


def _scene_error(path: str) -> tuple[str, str]:
    """The key and message of the SceneError load_scene() raises for the scene file (run in a worker process)."""
    try:
        load_scene(path)
    except SceneError as exc:
        return exc.key, str(exc)
    return "", "loaded without an error"


def _in_a_worker(workers, function, path: Path):
    """``function(path)`` in a process of its own: a crash there is a BrokenProcessPool here, not a dead pytest."""
    with ProcessPoolExecutor(1, mp_context=workers) as pool:
        return pool.submit(function, str(path)).result(timeout=120)


@pytest.fixture(scope="module")
def workers():
    """Processes to read hostile files in, forked from a server that has pyvista loaded."""
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(["pyvista", "pipeline.scene.meshes"])
    return context


@pytest.mark.parametrize("name", HOSTILE)
def test_a_hostile_mesh_file_is_a_named_error(tmp_path, workers, name):
    file, data, words = HOSTILE[name]
    path = tmp_path / file
    path.write_bytes(data)
    message = _in_a_worker(workers, _message, path)
    assert message.startswith((f"mesh file {str(path)!r}", f"cannot read mesh file {str(path)!r}")), message
    assert "\n" not in message
    for word in words:
        assert word in message, f"{word!r} not in {message!r}"


# Files as writers write them, and as VTK reads them: still read, the same as before.
VALID = {
    "OBJ with negative indices": ("a.obj", TRIANGLE + b"f -3 -2 -1\n", 1),
    "OBJ face before its vertices": ("a.obj", b"f 1 2 3\n" + TRIANGLE, 1),
    "OBJ with texture coordinates and normals": ("a.obj", TRIANGLE + b"vt 0 0\nvt 1 0\nvt 0 1\nvn 0 0 1\n"
                                                 b"f 1/1/1 2/2/1 3/3/1\n", 1),
    "OBJ with normals alone": ("a.obj", TRIANGLE + b"vn 0 0 1\nf 1//1 2//1 3//-1\n", 1),
    "OBJ with comments, groups and indented lines": ("a.obj", b"# a triangle\ng one\n  v 0 0 0\nv 1 0 0 # x\n"
                                                     b"v 0 1 0\ns off\nusemtl red\nf 1 2 3\n", 1),
    "OBJ with a face continued on the next line": ("a.obj", TRIANGLE + b"v 1 1 0\nf 1 2 \\\n 3 4\n", 2),
    "OBJ with CRLF line ends and vertex colours": ("a.obj", b"v 0 0 0 1 0 0\r\nv 1 0 0 0 1 0\r\nv 0 1 0 0 0 1\r\n"
                                                   b"f 1 2 3\r\n", 1),
    "PLY with rows across lines and blank lines": ("a.ply", ascii_ply(XYZ + FACES % 1, b"0 0 0 1 0 0\n\n0 1 0\n"
                                                                      b"3 0 1 2\n"), 1),
    "PLY with CRLF line ends": ("a.ply", ascii_ply(XYZ + FACES % 1, b"0 0 0\r\n1 0 0\r\n0 1 0\r\n3 0 1 2\r\n")
                                .replace(b"\n", b"\r\n"), 1),
    "PLY of triangles and quads": ("a.ply", ascii_ply(XYZ.replace(b"3", b"4") + FACES % 2,
                                                      b"0 0 0\n1 0 0\n0 1 0\n1 1 0\n3 0 1 2\n4 0 1 3 2\n"), 3),
    "binary PLY of triangles and quads": ("a.ply", binary_ply(XYZ.replace(b"3", b"4") + FACES % 2, struct.pack(
        "<12f", 0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0) + struct.pack("<Biii", 3, 0, 1, 2) + struct.pack(
        "<Biiii", 4, 0, 1, 3, 2)), 3),
    "big-endian PLY": ("a.ply", binary_ply(XYZ + FACES % 1, struct.pack(">9f", 0, 0, 0, 1, 0, 0, 0, 1, 0)
                                           + struct.pack(">Biii", 3, 0, 1, 2), "big"), 1),
    "PLY with vertex_index": ("a.ply", ascii_ply(XYZ + FACES.replace(b"indices", b"index") % 1,
                                                 b"0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"), 1),
    "binary STL with a 'solid' header": ("a.stl", binary_stl(10, 10, b"solid by an exporter"), 10),
    "ASCII STL": ("a.stl", b"solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\n"
                           b"endloop\nendfacet\nendsolid t\n", 1),
}


@pytest.mark.parametrize("name", VALID)
def test_a_well_formed_mesh_file_is_read(tmp_path, name):
    file, data, triangles = VALID[name]
    path = tmp_path / file
    path.write_bytes(data)
    mesh = read(path)
    assert len(mesh.triangles) == triangles
    assert mesh.triangles.min() >= 0 and mesh.triangles.max() < len(mesh.positions)


def test_a_scene_names_its_hostile_mesh_by_key(tmp_path, workers):
    (tmp_path / "bad.obj").write_bytes(TRIANGLE + b"f 1 2 100\n")
    (tmp_path / "scene.toml").write_text('[camera]\neye = [0, 0, 5]\ntarget = [0, 0, 0]\n[[objects]]\n'
                                         'mesh = "bad.obj"\n')
    key, message = _in_a_worker(workers, _scene_error, tmp_path / "scene.toml")
    assert key == "objects[0].mesh"
    assert message == (f"{tmp_path / 'scene.toml'}: objects[0].mesh: mesh file {str(tmp_path / 'bad.obj')!r}: "
                       "line 4: the face names vertex 100, but the file has 3 vertices")


def test_a_large_obj_is_checked_at_once_and_its_one_bad_face_named(tmp_path, workers):
    """180,000 faces: the OBJ check runs in NumPy over the whole file, not a statement at a time."""
    n = 300
    grid = np.arange(n * n).reshape(n, n) + 1
    quads = np.stack([grid[:-1, :-1], grid[:-1, 1:], grid[1:, 1:], grid[1:, :-1]], -1).reshape(-1, 4)
    faces = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    text = "".join(f"v {i % n} {i // n} 0\n" for i in range(n * n)) + "".join(f"f {a} {b} {c}\n" for a, b, c in faces)
    (tmp_path / "grid.obj").write_text(text)
    assert len(read(tmp_path / "grid.obj").triangles) == len(faces)
    (tmp_path / "bad.obj").write_text(text + f"f 1 2 {n * n + 1}\n")
    assert _in_a_worker(workers, _message, tmp_path / "bad.obj").endswith(
        f"line {n * n + len(faces) + 1}: the face names vertex {n * n + 1}, but the file has {n * n} vertices")


CORNERS_SEEN = st.sampled_from(["1", "2", "3", "4", "-1", "-3", "-4", "0", "1/1", "2/-1", "3/2", "1//1", "2//-2",
                                "1/1/1", "3/2/1", "-1/-1/-1", "1/", "/1", "1//", "1/2/", "1-2", "--1", "-", "x",
                                "1.5", "1///2", "1/2/3/4", "99999999999999999999", "+1"])
STATEMENTS = st.one_of(
    st.sampled_from(["v 0 0 0", "vt 0 0", "vn 0 0 1", "# a comment", "g group", "", "  v 1 0 0", "s 1", "bogus"]),
    st.tuples(st.sampled_from(["f", "l", "p", "  f", "f\t"]), st.lists(CORNERS_SEEN, max_size=5),
              st.sampled_from(["", " # after", " \\"])).map(lambda t: f"{t[0]} {' '.join(t[1])}{t[2]}"))


def _verdict(check, data: bytes) -> str | None:
    try:
        check(data, "mesh file 'x'")
    except MeshError as exc:
        return str(exc)
    return None


@settings(max_examples=400)
@given(st.lists(STATEMENTS, max_size=12))
def test_the_check_at_once_agrees_with_the_check_one_statement_at_a_time(statements):
    """The NumPy check over the whole file says what checking each statement in turn says: the same first error,
    or none."""
    data = "\n".join(statements).encode()
    at_once = _verdict(meshes._check_obj, data)
    in_turn = _verdict(lambda d, what: meshes._check_obj_statements(meshes._obj_statements(d), what), data)
    assert at_once == in_turn


@settings(max_examples=300)
@given(st.integers(0, 4), st.lists(st.lists(st.integers(-2, 6), max_size=5), max_size=4), st.integers(0, 3))
def test_ascii_ply_rows_read_as_lines_agree_with_rows_read_as_words(vertices, faces, dropped):
    """A body whose rows are lines is read at once; the same words on one line, row by row: the same verdict."""
    header = XYZ.replace(b"vertex 3", b"vertex %d" % vertices) + FACES % len(faces)
    rows = [b"0 0 0"] * vertices + [b" ".join(b"%d" % n for n in [len(face), *face]) for face in faces]
    words = b"\n".join(rows).split(b" ")
    body = b" ".join(words[:len(words) - dropped])
    assert _verdict(meshes._check_ply, ascii_ply(header, body)) == _verdict(
        meshes._check_ply, ascii_ply(header, body.replace(b"\n", b" ")))
