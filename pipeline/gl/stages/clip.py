"""Stage 4, clipping in homogeneous clip space against the six planes of the view volume.

Triangles here; lines are cut along their length and points kept or dropped
whole (:func:`clip_lines`, :func:`clip_points`).

Sutherland-Hodgman, vectorised over all triangles that cross a plane, in
float32 with the operand order of Mesa's draw module (so that new vertices
round as llvmpipe's do): the distance to a plane is dp = w +- coordinate, a
vertex is inside when dp >= 0, and a new vertex on an edge from ``a`` to
``b`` is ``b + t (a - b)`` with t taken from the side that keeps it small.
Smooth varyings are interpolated with the same t, linearly in clip space;
``noperspective`` ones with the t of the new vertex's place between the two
in window space, so that they stay linear on the screen (GL 4.6, 13.7).
Vertices
with w <= 0 are outside the near or a side plane, so they are always clipped
away and never divided by. The clipped polygon is cut into a fan whose
triangles keep the provoking vertex's flat varyings.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np

from pipeline.gl.stages.records import ClipPrimitives, Primitives, ShadedVertices
from pipeline.gl.state import MAX_CLIP_DISTANCES

# (sign, axis): dp = w + sign * pos[axis]; in Mesa's order x <= w, x >= -w, y <= w, y >= -w, z >= -w, z <= w.
PLANES = ((-1, 0), (1, 0), (-1, 1), (1, 1), (1, 2), (-1, 2))
MAX_VERTICES = 2 * (len(PLANES) + MAX_CLIP_DISTANCES) + 1     # Mesa's MAX_CLIPPED_VERTICES
CLIP_DISTANCE = "gl_ClipDistance"      # the varying that carries the vertex shader's clip distances
F32 = np.float32


def _finite_vertices(shaded: ShadedVertices, user_planes: tuple[int, ...]) -> np.ndarray:
    """(N,) bool: the vertex's position and each enabled clip distance are finite.

    Only they decide which primitives are dropped, as in llvmpipe: a NaN or an
    infinity in any other varying is interpolated as it is (NaN reaches the
    fragments that read it). llvmpipe counts a non-finite clip distance as
    outside its plane and then drops the primitive when it meets it while
    clipping: the same end.
    """
    finite = np.all(np.isfinite(shaded.pos_clip), axis=1)
    if user_planes:
        finite &= np.all(np.isfinite(shaded.varyings[CLIP_DISTANCE][:, list(user_planes)]), axis=1)
    return finite


def _planes(user_planes: tuple[int, ...], depth_clamp: bool = False) -> list[tuple[int, int]]:
    """The planes to clip against, in Mesa's order: the view volume's six (four with GL_DEPTH_CLAMP,
    which turns off the near and far planes), then each enabled GL_CLIP_DISTANCEi as (0, i)."""
    volume = [p for p in PLANES if p[1] != 2] if depth_clamp else list(PLANES)
    return volume + [(0, i) for i in sorted(user_planes)]


def _distance(pos: np.ndarray, plane: tuple[int, int], clip_distance: np.ndarray | None = None) -> np.ndarray:
    """Signed distance of each vertex to ``plane`` (inside when >= 0): w +- a coordinate, or the clip
    distance the vertex shader wrote for a user plane (0, i)."""
    sign, axis = plane
    if sign == 0:
        return clip_distance[..., axis].astype(F32, copy=False)  # type: ignore[index]
    coord = pos[..., axis] if sign > 0 else -pos[..., axis]
    return (coord + pos[..., 3]).astype(F32, copy=False)


def clip_triangles(shaded: ShadedVertices, primitives: Primitives, interpolation: Mapping[str, str],
                   user_planes: tuple[int, ...] = (), provoking_vertex: str = "last",
                   edge_flags: bool = False, depth_clamp: bool = False) -> ClipPrimitives:
    """The triangles of ``primitives`` clipped to the view volume and the enabled user clip planes
    (``user_planes``: the i of each GL_CLIP_DISTANCEi, read from varying ``gl_ClipDistance``);
    non-finite ones are dropped.

    ``interpolation`` maps each varying to its qualifier ("smooth", "flat" or
    "noperspective"); a varying missing from it is smooth. The provoking
    vertex is each triangle's last, or its first with ``provoking_vertex="first"``.
    With ``edge_flags`` (polygon mode line or point) the result says which
    edges (and their first vertices) the unfilled stage draws, as Mesa's
    clipper flags them (:func:`_clip_polygons`).
    """
    flat = {k for k, v in interpolation.items() if v == "flat"}
    linear = {k for k, v in interpolation.items() if v == "noperspective"}
    planes = _planes(user_planes, depth_clamp)
    first = provoking_vertex == "first"
    clip_distance = shaded.varyings.get(CLIP_DISTANCE)
    # Finiteness and outcodes (a bit per plane the vertex is outside) per vertex, then per triangle.
    vertex_finite = _finite_vertices(shaded, user_planes)
    vertex_code = np.zeros(len(shaded.pos_clip), dtype=np.uint16)
    for bit, plane in enumerate(planes):
        vertex_code |= (_distance(shaded.pos_clip, plane, clip_distance) < 0).astype(np.uint16) << np.uint16(bit)
    v = primitives.vertices
    finite = np.take(vertex_finite, v).all(axis=1)
    dropped = primitives.primitive_id[~finite]
    if not finite.all():
        v, prim = np.compress(finite, v, axis=0), np.compress(finite, primitives.primitive_id)
    else:
        prim = primitives.primitive_id
    # np.take rather than fancy indexing: the same rows, several times faster.
    pos = np.take(shaded.pos_clip, v, axis=0)                         # (P, 3, 4)
    smooth = {k: np.take(a, v, axis=0) for k, a in shaded.varyings.items() if k not in flat}
    provoking = {k: np.take(a, v[:, 0 if first else 2], axis=0) for k, a in shaded.varyings.items() if k in flat}
    codes = np.take(vertex_code, v)
    rejected = (codes[:, 0] & codes[:, 1] & codes[:, 2]) != 0
    crossing = ~rejected & ((codes[:, 0] | codes[:, 1] | codes[:, 2]) != 0)
    inside = ~rejected & ~crossing

    if not crossing.any() and not rejected.any():            # nothing to clip: keep the arrays as they are
        edges = np.ones((len(prim), 3), bool) if edge_flags else None
        return ClipPrimitives(pos.astype(F32, copy=False), smooth, prim, provoking, dropped, edges=edges)
    out_pos = [pos[inside]]
    out_var = {k: [a[inside]] for k, a in smooth.items()}
    out_prov = {k: [a[inside]] for k, a in provoking.items()}
    out_prim = [prim[inside]]
    out_made = [np.zeros((int(inside.sum()), 3), bool)]
    out_edges = [np.ones((int(inside.sum()), 3), bool)]
    if crossing.any():
        clipmask = codes[crossing, 0] | codes[crossing, 1] | codes[crossing, 2]
        c_pos, c_var, c_prim, c_made, c_edges = _clip_polygons(pos[crossing], {k: a[crossing] for k, a in smooth.items()},
                                                      prim[crossing], linear, planes, clipmask, first, edge_flags)
        out_pos.append(c_pos)
        out_made.append(c_made)
        out_edges.append(c_edges)
        for k in smooth:
            out_var[k].append(c_var[k])
        owner = np.searchsorted(prim[crossing], c_prim)
        for k, a in provoking.items():
            out_prov[k].append(a[crossing][owner])
        out_prim.append(c_prim)
    order = np.argsort(np.concatenate(out_prim), kind="stable")      # back into draw order
    return ClipPrimitives(
        np.concatenate(out_pos)[order].astype(F32, copy=False),
        {k: np.concatenate(parts)[order] for k, parts in out_var.items()},
        np.concatenate(out_prim)[order],
        {k: np.concatenate(parts)[order] for k, parts in out_prov.items()},
        dropped,
        np.concatenate(out_made)[order],
        edges=np.concatenate(out_edges)[order] if edge_flags else None,
    )


def _lerp(t: np.ndarray, out: np.ndarray, inn: np.ndarray) -> np.ndarray:
    """Mesa's LINTERP(t, out, in) = out + t * (in - out), in float32."""
    t = t.reshape(t.shape + (1,) * (out.ndim - t.ndim))
    with np.errstate(invalid="ignore", over="ignore"):    # unused slots may hold anything
        return (out + t * (inn - out)).astype(out.dtype)


def _screen_t(t: np.ndarray, out: np.ndarray, inn: np.ndarray, new: np.ndarray) -> np.ndarray:
    """Where the new clip position ``new`` lies between ``out`` and ``inn`` in window space.

    Measured on x/w, or on y/w where the two ends have the same x/w, in Mesa's
    float32 arithmetic; where both are equal the clip-space ``t`` stands.
    Mesa picks the axis by comparing clip-space x instead, so an edge along a
    side plane (x = w at both ends, as the clipper's own vertices often are)
    gives it 0/0 and a NaN varying; here such an edge measures on y.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        coord = [(p[..., :2] / p[..., 3:4]).astype(F32, copy=False) for p in (out, inn, new)]
        screen = ((coord[2] - coord[0]) / (coord[1] - coord[0])).astype(F32, copy=False)
    use_x = coord[0][..., 0] != coord[1][..., 0]
    use_y = ~use_x & (coord[0][..., 1] != coord[1][..., 1])
    return np.where(use_x, screen[..., 0], np.where(use_y, screen[..., 1], t)).astype(F32, copy=False)


def _clip_polygons(pos: np.ndarray, varyings: dict[str, np.ndarray], prim: np.ndarray, linear: set[str],
                   planes: list[tuple[int, int]], clipmask: np.ndarray, first: bool = False,
                   edge_flags: bool = False):
    """Clip triangles that cross planes; return the fan triangles of what is left, the polygon's
    first vertex (where the provoking vertex's flat varyings go) last in each, or first with ``first``.

    Returns positions (F, 3, 4), varyings, primitive ids (F,), which fan
    vertices the clipper made (F, 3) and, with ``edge_flags``, which fan edges polygon mode draws (F, 3).

    The edges follow Mesa's do_clip_tri and emit_poly: each polygon vertex
    carries the flag of the edge that starts at it and a vertex flag; a new
    vertex on a view-volume plane gets the edge flag of the edge it cut and
    no vertex flag where the polygon goes out (the piece along the plane is
    not an edge of the triangle), the vertex flag of the edge's start where
    it comes back in; on a user plane, both flags. A fan triangle draws its
    outer edges only, each where both flags of its start are set.
    """
    m = len(pos)
    names = list(varyings)
    # Polygons as fixed-size vertex lists: data[:, slot] with a count per polygon.
    poly = {"pos": np.zeros((m, MAX_VERTICES, 4), F32)}
    poly["pos"][:, :3] = pos
    poly["made"] = np.zeros((m, MAX_VERTICES), bool)        # rides along: True for every new vertex
    if edge_flags:
        poly["edge"] = np.zeros((m, MAX_VERTICES), bool)    # the edge from this vertex to the next is drawn
        poly["edge"][:, :3] = True
        poly["vflag"] = poly["edge"].copy()                 # the vertex's own edge flag
    for k in names:
        a = varyings[k]
        poly[k] = np.zeros((m, MAX_VERTICES) + a.shape[2:], a.dtype)
        poly[k][:, :3] = a
    count = np.full(m, 3)
    rows = np.arange(m)
    # Mesa's do_clip_tri gives up on (drops) a triangle whose polygon would outgrow MAX_CLIPPED_VERTICES,
    # or whose new vertices would outgrow its MAX_CLIPPED_VERTICES + 1 temporaries: with coordinates near
    # float32's limits the distances' roundings can cut one polygon again and again.
    made = np.zeros(m, np.int64)
    for bit, plane in enumerate(planes):
        dp_all = _distance(poly["pos"], plane, poly.get(CLIP_DISTANCE))       # (m, MAX)
        # As Mesa's do_clip_tri: only the planes some vertex of the triangle was outside of are
        # clipped against (the others leave the polygon as it is), and a polygon with a vertex at
        # an infinite or NaN distance from one of them (coordinates near float32's limit overflow
        # w + x) is dropped.
        in_mask = ((clipmask >> bit) & 1).astype(bool)
        live = np.arange(MAX_VERTICES)[None, :] < count[:, None]
        with np.errstate(invalid="ignore"):
            count = np.where(in_mask & np.any(live & ~np.isfinite(dp_all), axis=1), 0, count)
        dp_all = np.where(in_mask[:, None], dp_all, F32(1))
        new = {k: np.zeros_like(a) for k, a in poly.items()}
        new_count = np.zeros(m, dtype=np.int64)
        lost = np.zeros(m, bool)
        for i in range(int(count.max(initial=0))):          # the longest polygon's vertices, no more
            # Mesa's walk: edges (0 -> 1), (1 -> 2), ..., (n-1 -> 0); for each, the start
            # vertex if inside, then the crossing point if the edge crosses the plane.
            active = i < count
            prev_slot = np.full(m, i)
            cur = np.where(i + 1 < count, i + 1, 0)
            dp_prev = dp_all[:, i]
            dp = dp_all[rows, cur]
            keep_prev = active & (dp_prev >= 0)
            lost |= keep_prev & (new_count >= MAX_VERTICES)
            keep_prev &= ~lost
            # Mesa's DIFFERENT_SIGNS(dp, dp_prev): dp * dp_prev <= 0 and dp - dp_prev != 0, which is
            # also true where one is zero (a duplicate vertex, no area) and false where one is NaN.
            with np.errstate(invalid="ignore", over="ignore"):
                cross = active & (dp * dp_prev <= 0) & (dp - dp_prev != 0)
            for k in poly:
                new[k][rows[keep_prev], new_count[keep_prev]] = poly[k][rows[keep_prev], prev_slot[keep_prev]]
            new_count += keep_prev
            lost |= cross & ((made >= MAX_VERTICES + 1) | (new_count >= MAX_VERTICES))
            cross &= ~lost
            made += cross
            if cross.any():
                denom = (dp - dp_prev).astype(F32, copy=False)
                going_out = dp < 0
                with np.errstate(divide="ignore", invalid="ignore"):
                    # Which end plays "out" in LINTERP, as Mesa chooses it to keep t small.
                    from_vert = np.where(going_out, -dp < dp_prev, ~(-dp_prev < dp))
                    t = np.where(from_vert, dp / denom, -dp_prev / denom).astype(F32, copy=False)
                ends = {}
                for k in ["pos"] + names:
                    cur_v = poly[k][rows, cur]
                    prev_v = poly[k][:, i]
                    ends[k] = (np.where(_bcast(from_vert, cur_v), cur_v, prev_v),
                               np.where(_bcast(from_vert, cur_v), prev_v, cur_v))
                new_pos = _lerp(t, *ends["pos"])
                t_screen = _screen_t(t, *ends["pos"], new_pos) if linear & set(names) else t
                for k in ["pos"] + names:
                    value = new_pos if k == "pos" else _lerp(t_screen if k in linear else t, *ends[k])
                    new[k][rows[cross], new_count[cross]] = value[cross]
                new["made"][rows[cross], new_count[cross]] = True
                if edge_flags:
                    user = plane[0] == 0
                    new["edge"][rows[cross], new_count[cross]] = (poly["edge"][:, i] | (going_out & user))[cross]
                    new["vflag"][rows[cross], new_count[cross]] = np.where(going_out, user,
                                                                           poly["vflag"][:, i])[cross]
                new_count += cross
        poly, count = new, np.where(lost, 0, new_count)
    keep = count >= 3
    tri_counts = np.where(keep, count - 2, 0)
    owner = np.repeat(rows, tri_counts)
    k_index = np.arange(tri_counts.sum()) - np.repeat(np.cumsum(tri_counts) - tri_counts, tri_counts) + 2
    # As Mesa's emit_poly: fan triangle i is (v[i-1], v[i], v[0]), or (v[0], v[i-1], v[i]) provoking first.
    hub = np.zeros_like(k_index)
    slots = np.stack([hub, k_index - 1, k_index] if first else [k_index - 1, k_index, hub], axis=1)
    out_pos = poly["pos"][owner[:, None], slots]
    out_var = {k: poly[k][owner[:, None], slots] for k in names}
    edges = _fan_edges(poly["edge"] & poly["vflag"], owner, k_index, count[owner], first) if edge_flags else None
    return out_pos, out_var, prim[owner], poly["made"][owner[:, None], slots], edges


def _fan_edges(drawn: np.ndarray, owner: np.ndarray, i: np.ndarray, n: np.ndarray, first: bool) -> np.ndarray:
    """(F, 3) bool: edge k of fan triangle i (slot k to slot k + 1) is an outer edge of its polygon of ``n``
    vertices whose start is ``drawn`` (edge and vertex flags). As emit_poly: triangle i holds the polygon's
    edge (i-1, i), the first one (0, 1) too and the last one (n-1, 0) the last."""
    def edge(j: np.ndarray) -> np.ndarray:
        return drawn[owner, j]

    middle = edge(i - 1)
    opening = (i == 2) & edge(np.zeros_like(i))
    closing = (i == n - 1) & edge(i)
    # Slots (v[i-1], v[i], v[0]) provoking last, (v[0], v[i-1], v[i]) first.
    return np.stack([opening, middle, closing] if first else [middle, closing, opening], axis=1)


def _bcast(mask: np.ndarray, like: np.ndarray) -> np.ndarray:
    return mask.reshape(mask.shape + (1,) * (like.ndim - 1))


def clip_points(shaded: ShadedVertices, primitives: Primitives, interpolation: Mapping[str, str],
                user_planes: tuple[int, ...] = (), provoking_vertex: str = "last",
                depth_clamp: bool = False, visibility: Callable[..., np.ndarray] | None = None) -> ClipPrimitives:
    """The points of ``primitives`` whose vertex lies in the view volume; non-finite ones are dropped.

    A point is kept or discarded whole, by its centre (GL 4.6, 13.7.1), as
    llvmpipe does; a wide point near the border still covers pixels outside
    the viewport (the rasteriser bounds it by the framebuffer). A vertex with
    w <= 0 is outside at least one plane (or, at the origin, dropped as such).
    ``visibility`` says which vertices are inside (:func:`point_visibility` or
    its compiled twin).
    """
    flat = {k for k, v in interpolation.items() if v == "flat"}
    v = primitives.vertices[:, 0]
    vertex_finite = _finite_vertices(shaded, user_planes)
    visible = (visibility or point_visibility)(shaded.pos_clip, shaded.varyings.get(CLIP_DISTANCE), vertex_finite,
                                               _planes(user_planes, depth_clamp))
    finite, inside = np.take(vertex_finite, v), np.take(visible, v)
    keep = np.take(v, np.nonzero(inside)[0])
    sizes = None if shaded.point_size is None else np.take(shaded.point_size, keep)
    return ClipPrimitives(np.take(shaded.pos_clip, keep, axis=0)[:, None].astype(F32, copy=False),
                          {k: np.take(a, keep, axis=0)[:, None] for k, a in shaded.varyings.items() if k not in flat},
                          primitives.primitive_id[inside],
                          {k: np.take(a, keep, axis=0) for k, a in shaded.varyings.items() if k in flat},
                          primitives.primitive_id[~finite], point_size=sizes)


def clip_lines(shaded: ShadedVertices, primitives: Primitives, interpolation: Mapping[str, str],
               user_planes: tuple[int, ...] = (), provoking_vertex: str = "last",
               depth_clamp: bool = False, fractions: Callable[..., tuple[np.ndarray, np.ndarray, np.ndarray]]
               | None = None) -> ClipPrimitives:
    """The lines of ``primitives`` cut to the view volume (Mesa's do_clip_line); non-finite ones are dropped.

    Each plane an end lies outside moves that end in along the line, by the
    largest fraction any plane asks for (t0 for the first end, t1 for the
    second); a line with t0 + t1 >= 1 is outside and dropped. A moved end is
    ``end + t (other - end)`` in float32, its varyings with the same t
    (noperspective ones with the t of its place on the screen). ``fractions``
    finds the t (:func:`line_fractions` or its compiled twin).
    """
    fractions = fractions or line_fractions
    flat = {k for k, v in interpolation.items() if v == "flat"}
    linear = {k for k, v in interpolation.items() if v == "noperspective"}
    v = primitives.vertices
    finite = np.take(_finite_vertices(shaded, user_planes), v).all(axis=1)
    dropped = primitives.primitive_id[~finite]
    v, prim = v[finite], primitives.primitive_id[finite]
    clip_distance = None if CLIP_DISTANCE not in shaded.varyings else np.take(shaded.varyings[CLIP_DISTANCE], v, axis=0)
    pos = np.take(shaded.pos_clip, v, axis=0).astype(F32, copy=False)         # (L, 2, 4)
    smooth = {k: np.take(a, v, axis=0) for k, a in shaded.varyings.items() if k not in flat}
    end = 0 if provoking_vertex == "first" else 1      # the provoking vertex's end
    provoking = {k: np.take(a, v[:, end], axis=0) for k, a in shaded.varyings.items() if k in flat}
    t, keep, outside = fractions(pos, clip_distance, _planes(user_planes, depth_clamp))
    pos, t, outside, prim = pos[keep], t[keep], outside[keep], prim[keep]
    smooth = {k: a[keep] for k, a in smooth.items()}
    provoking = {k: a[keep] for k, a in provoking.items()}
    new_pos = pos.copy()
    new_var = {k: a.copy() for k, a in smooth.items()}
    for end in (0, 1):
        moved = outside[:, end]
        if not moved.any():
            continue
        te, start, towards = t[moved, end], pos[moved, end], pos[moved, 1 - end]
        new_pos[moved, end] = _lerp(te, start, towards)
        t_screen = _screen_t(te, start, towards, new_pos[moved, end]) if linear & set(smooth) else te
        for k, a in smooth.items():
            new_var[k][moved, end] = _lerp(t_screen if k in linear else te, a[moved, end], a[moved, 1 - end])
    return ClipPrimitives(new_pos, new_var, prim, provoking, dropped, outside)


def line_fractions(pos: np.ndarray, clip_distance: np.ndarray | None,
                   planes: list[tuple[int, int]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For lines (L, 2, 4) in clip space: how far each end moves towards the other (L, 2) float32, which
    lines stay (L,) and which ends lie outside some plane (L, 2), plane after plane in Mesa's order."""
    t = np.zeros((len(pos), 2), F32)
    keep = np.ones(len(pos), bool)
    outside = np.zeros((len(pos), 2), bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        for plane in planes:                                # t0 + t1 checked after each
            dp = _distance(pos, plane, clip_distance)       # (L, 2)
            out = dp < 0
            outside |= out
            keep &= ~(out.any(axis=1) & ~np.isfinite(dp).all(axis=1))      # as Mesa: an infinite distance drops it
            for end in (0, 1):
                other = 1 - end
                step = (dp[:, end] / (dp[:, end] - dp[:, other])).astype(F32, copy=False)
                t[:, end] = np.where(out[:, end], np.maximum(t[:, end], step), t[:, end])
            keep &= (t[:, 0] + t[:, 1] < 1) | ~outside.any(axis=1)
    keep &= ~np.isnan(t).any(axis=1)
    return t, keep, outside


def point_visibility(pos_clip: np.ndarray, clip_distance: np.ndarray | None, finite: np.ndarray,
                     planes: list[tuple[int, int]]) -> np.ndarray:
    """(N,) bool: the vertex (N, 4) is finite (``finite``), has w > 0 and lies inside every plane."""
    inside = finite & (pos_clip[:, 3] > 0)
    for plane in planes:
        inside &= _distance(pos_clip, plane, clip_distance) >= 0
    return inside
