"""Polygonal meshes (type 3), thesis ch. 2 "Polygons and Polygonal Meshes".

"A mesh is input by first specifying all vertices in the mesh.  Following the
vertex list is a list of edges.  An entry in the edge list consists of
pointers to both the vertices comprising the edge and the polygons containing
the edge.  The data is stored as three linked lists: a vertex list, an edge
list, and a polygon list."  Here the three lists are Python lists of records
(``Vertex``, ``Edge``, ``MeshPolygon``); each polygon is assembled from its
edges by walking them vertex to vertex into a loop.  ``face V1 V2 V3 ...``
lines are accepted instead of edges: the edge list is then derived.

A mesh must be closed: every edge is shared by exactly two polygons and every
polygon's edges form one loop; otherwise a ``FILE:LINE`` error.

The shell comes from horizontal, vertical and depth scan-lines intersected
with the polygons (each polygon fanned into triangles, vectorised with numpy
over all triangles per scan-line); the parity test for seeds uses the same
intersections with the line nudged off every edge and vertex by a tiny
irrational offset, so a ray through a shared edge is not counted twice.
"""

import math
from dataclasses import dataclass, field

import numpy as np

from . import polygon as _polygon


@dataclass
class Vertex:
    number: int
    point: tuple


@dataclass
class Edge:
    v1: int
    v2: int
    p1: int
    p2: int
    line: int


@dataclass
class MeshPolygon:
    number: int
    edges: list = field(default_factory=list)
    loop: list = field(default_factory=list)     # vertex numbers in order


def prepare(rd, obj, shape, dim):
    """Check the edge (or face) lines' sizes, then assemble the mesh."""
    for key, count in (("edge", 4), ("face", None)):
        for args, line in shape.data.get(key, []):
            if (count and len(args) != count) or (not count and len(args) < 3):
                rd.fail(line, f"{key} needs {'4 whole numbers: V1 V2 P1 P2' if count else 'at least 3 vertex numbers'}, got {len(args)}")
    assemble(rd, obj, shape)


def assemble(rd, obj, shape):
    """Build the vertex, edge and polygon lists of ``shape`` and check that
    the mesh is closed; sets ``shape.triangles`` (T, 3, 3)."""
    vertices = [Vertex(i + 1, rd.numbers(args, line, "vertex", 3))
                for i, (args, line) in enumerate(shape.data.get("vertex", []))]
    if len(vertices) < 4:
        rd.fail(shape.line, f"object '{obj.name}': a mesh needs at least 4 vertices, got {len(vertices)}")
    nv = len(vertices)
    edges_in = shape.data.get("edge", [])
    faces_in = shape.data.get("face", [])
    if edges_in and faces_in:
        rd.fail(faces_in[0][1], "give the mesh as 'edge' lines or as 'face' lines, not both")
    if not edges_in and not faces_in:
        rd.fail(shape.line, f"object '{obj.name}': a mesh needs 'edge V1 V2 P1 P2' or 'face V1 V2 V3 ...' lines")

    def vertex_number(tok, line):
        v = rd.integer(tok, line, "vertex number")
        if not 1 <= v <= nv:
            rd.fail(line, f"vertex {v} does not exist (the mesh has vertices 1..{nv})")
        return v

    edges = []
    if edges_in:
        for args, line in edges_in:
            v1, v2 = (vertex_number(t, line) for t in args[:2])
            p1, p2 = (rd.integer(t, line, "polygon number") for t in args[2:])
            if v1 == v2:
                rd.fail(line, f"edge joins vertex {v1} to itself")
            if p1 < 1 or p2 < 1:
                rd.fail(line, "polygon numbers start at 1")
            if p1 == p2:
                rd.fail(line, f"edge {v1}-{v2} is used by polygon {p1} only: the mesh is not closed")
            edges.append(Edge(v1, v2, p1, p2, line))
    else:
        owners = {}
        for number, (args, line) in enumerate(faces_in, start=1):
            loop = [vertex_number(t, line) for t in args]
            if len(set(loop)) != len(loop):
                rd.fail(line, "face repeats a vertex")
            for a, b in zip(loop, loop[1:] + loop[:1]):
                owners.setdefault(frozenset((a, b)), []).append((number, line, a, b))
        for key, users in owners.items():
            if len(users) != 2:
                number, line, a, b = users[0]
                rd.fail(line, f"edge {a}-{b} is used by {len(users)} face(s), not 2: the mesh is not closed")
            (p1, line, a, b), (p2, _, _, _) = users
            edges.append(Edge(a, b, p1, p2, line))
    polygons = {}
    for e in edges:
        for p in (e.p1, e.p2):
            polygons.setdefault(p, MeshPolygon(p)).edges.append(e)
    uses = {}
    for e in edges:
        key = frozenset((e.v1, e.v2))
        if key in uses:
            rd.fail(e.line, f"edge {e.v1}-{e.v2} is listed twice (first at line {uses[key]})")
        uses[key] = e.line
    points = {v.number: v.point for v in vertices}
    for poly in polygons.values():
        poly.loop = _loop(rd, poly)
        _check_simple(rd, obj, poly, points)
    tris = []
    for poly in sorted(polygons.values(), key=lambda p: p.number):
        loop = [points[v] for v in poly.loop]
        for i in range(1, len(loop) - 1):
            tris.append((loop[0], loop[i], loop[i + 1]))
    shape.vertices_3d = vertices
    shape.edges = edges
    shape.polygons = polygons
    shape.triangles = np.array(tris, dtype=np.float64).reshape(-1, 3, 3)


def _loop(rd, poly):
    """Walk a polygon's edges vertex to vertex; error unless one closed loop."""
    if len(poly.edges) < 3:
        rd.fail(poly.edges[0].line, f"polygon {poly.number} has {len(poly.edges)} edge(s); its edges do not form a loop")
    adjacent = {}
    for e in poly.edges:
        adjacent.setdefault(e.v1, []).append(e.v2)
        adjacent.setdefault(e.v2, []).append(e.v1)
    for v, nbs in adjacent.items():
        if len(nbs) != 2:
            line = next(e.line for e in poly.edges if v in (e.v1, e.v2))
            rd.fail(line, f"polygon {poly.number}'s edges do not form a loop (vertex {v} is on {len(nbs)} of them)")
    start = poly.edges[0].v1
    loop, prev, cur = [start], None, start
    while True:
        a, b = adjacent[cur]
        nxt = a if a != prev else b
        if nxt == start:
            break
        loop.append(nxt)
        prev, cur = cur, nxt
    if len(loop) != len(adjacent):
        rd.fail(poly.edges[0].line, f"polygon {poly.number}'s edges form more than one loop")
    return loop


def _check_simple(rd, obj, poly, points):
    """A polygon of four or more vertices whose edges cross (seen in its own
    plane: the projection that drops the axis its normal is closest to) is
    an error naming the two edges and the point (Newell's normal would
    vanish for a bow tie, whose two halves cancel, so the plane is the
    points' least-squares plane)."""
    if len(poly.loop) < 4:
        return
    loop = [points[v] for v in poly.loop]
    centred = np.array(loop) - np.mean(loop, axis=0)
    normal = np.linalg.eigh(centred.T @ centred)[1][:, 0]    # the plane's normal: least spread
    drop = int(np.argmax(np.abs(normal)))
    keep = [a for a in range(3) if a != drop]
    flat = [(p[keep[0]], p[keep[1]]) for p in loop]
    hit = _polygon.crossing_edges(flat)
    if hit is None:
        return
    i, j, point = hit
    a, b = loop[i], loop[(i + 1) % len(loop)]
    span = b[keep[0]] - a[keep[0]] if abs(b[keep[0]] - a[keep[0]]) > abs(b[keep[1]] - a[keep[1]]) else None
    t = (point[0] - a[keep[0]]) / span if span else (point[1] - a[keep[1]]) / (b[keep[1]] - a[keep[1]])
    where = tuple(a[c] + t * (b[c] - a[c]) for c in range(3))
    text = _polygon.describe_crossing(loop, poly.loop, (i, j, where))
    rd.fail(poly.edges[0].line, f"object '{obj.name}': mesh polygon {poly.number}'s {text}: a polygon's edges "
            f"must not cross")


def bounds(shape):
    pts = shape.triangles.reshape(-1, 3)
    return tuple(pts.min(axis=0)), tuple(pts.max(axis=0))


def _nudged(triangles, axis, fixed):
    """The line moved off every edge and vertex by a tiny irrational offset."""
    b, c = [a for a in range(3) if a != axis]
    scale = max(1e-12, float(np.ptp(triangles[:, :, b])) + float(np.ptp(triangles[:, :, c])))
    return fixed[0] + 1.234567e-7 * scale * 2 ** 0.5, fixed[1] + 1.234567e-7 * scale * 3 ** 0.5


def triangle_crossings(triangles, axis, fixed, nudge=False):
    """Where the line along ``axis`` through ``fixed`` (the other two
    coordinates) meets the triangles; vectorised over triangles."""
    if len(triangles) == 0:
        return []
    b, c = [a for a in range(3) if a != axis]
    fb, fc = _nudged(triangles, axis, fixed) if nudge else fixed
    p0, p1, p2 = triangles[:, 0], triangles[:, 1], triangles[:, 2]

    def edge(pa, pb):
        return (pb[:, b] - pa[:, b]) * (fc - pa[:, c]) - (pb[:, c] - pa[:, c]) * (fb - pa[:, b])

    e0, e1, e2 = edge(p0, p1), edge(p1, p2), edge(p2, p0)
    inside = ((e0 >= 0) & (e1 >= 0) & (e2 >= 0)) | ((e0 <= 0) & (e1 <= 0) & (e2 <= 0))
    normal = np.cross(p1 - p0, p2 - p0)
    inside &= np.abs(normal[:, axis]) > 1e-300
    if not inside.any():
        return []
    n, q = normal[inside], p0[inside]
    t = q[:, axis] - (n[:, b] * (fb - q[:, b]) + n[:, c] * (fc - q[:, c])) / n[:, axis]
    return sorted(t.tolist())


def triangle_crossings_many(triangles, axis, fb, fc):
    """``triangle_crossings`` of many lines at once (their coordinates ``fb``,
    ``fc``, arrays of R): R sorted lists, each value the one line's arithmetic."""
    b, c = [a for a in range(3) if a != axis]
    p0, p1, p2 = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    normal = np.cross(p1 - p0, p2 - p0)
    facing = np.abs(normal[:, axis]) > 1e-300
    out = []
    step = max(1, (1 << 20) // max(len(triangles), 1))
    for first in range(0, len(fb), step):
        lb, lc = fb[first:first + step, None], fc[first:first + step, None]

        def edge(pa, pb):
            return (pb[:, b] - pa[:, b]) * (lc - pa[:, c]) - (pb[:, c] - pa[:, c]) * (lb - pa[:, b])

        e0, e1, e2 = edge(p0, p1), edge(p1, p2), edge(p2, p0)
        inside = (((e0 >= 0) & (e1 >= 0) & (e2 >= 0)) | ((e0 <= 0) & (e1 <= 0) & (e2 <= 0))) & facing
        with np.errstate(divide="ignore", invalid="ignore"):
            t = p0[:, axis] - (normal[:, b] * (lb - p0[:, b]) + normal[:, c] * (lc - p0[:, c])) / normal[:, axis]
        out.extend(sorted(row[hit].tolist()) for row, hit in zip(t, inside))
    return out


class TriangleIndex:
    """Triangles hashed by their extent across each axis, so that a line along
    the axis is tested against the few triangles near it, not all of them
    (a sampled spline surface has 10⁵ or more).  The hash cells are as wide
    as the widest triangle, so each triangle lies in at most 2 × 2 of them and
    a point's cell holds every triangle whose extent contains the point: the
    crossings are exactly those of all the triangles."""

    def __init__(self, triangles):
        self.triangles = triangles
        self._tables = {}

    def _table(self, axis):
        if axis not in self._tables:
            bc = [a for a in range(3) if a != axis]
            lo = self.triangles[:, :, bc].min(axis=1)
            hi = self.triangles[:, :, bc].max(axis=1)
            size = max(float((hi - lo).max()), 1e-12)
            corner = lo.min(axis=0)
            ilo = np.floor((lo - corner) / size).astype(np.int64)
            ihi = np.floor((hi - corner) / size).astype(np.int64)
            width = int(ihi[:, 1].max()) + 3
            keys, which = [], []
            for di in (0, 1):
                for dj in (0, 1):
                    ok = (ilo[:, 0] + di <= ihi[:, 0]) & (ilo[:, 1] + dj <= ihi[:, 1])
                    keys.append((ilo[ok, 0] + di) * width + ilo[ok, 1] + dj)
                    which.append(np.nonzero(ok)[0])
            keys, which = np.concatenate(keys), np.concatenate(which)
            order = np.argsort(keys, kind="stable")
            self._tables[axis] = (corner, size, width, keys[order], which[order])
        return self._tables[axis]

    def crossings(self, axis, fixed, nudge=False):
        tris = self.triangles
        if len(tris) == 0:
            return []
        if nudge:
            fixed = _nudged(tris, axis, fixed)
        corner, size, width, keys, which = self._table(axis)
        i, j = (int(math.floor((f - c) / size)) for f, c in zip(fixed, corner))
        key = i * width + j
        near = which[np.searchsorted(keys, key, "left"):np.searchsorted(keys, key, "right")]
        return triangle_crossings(tris[np.sort(near)], axis, fixed) if len(near) else []


    def crossings_many(self, axis, lines, nudge=False):
        """``crossings`` of many lines (an (R, 2) array of their coordinates on
        the other axes): the lines that fall in one hash cell are met together."""
        tris = self.triangles
        lines = np.asarray(lines, dtype=np.float64).reshape(-1, 2)
        if len(tris) == 0:
            return [[] for _ in lines]
        fb, fc = lines[:, 0], lines[:, 1]
        if nudge:
            fb, fc = _nudged(tris, axis, (fb, fc))
        corner, size, width, keys, which = self._table(axis)
        cell = np.floor((fb - corner[0]) / size).astype(np.int64) * width + np.floor(
            (fc - corner[1]) / size).astype(np.int64)
        out = [[] for _ in lines]
        for key in np.unique(cell):
            near = which[np.searchsorted(keys, key, "left"):np.searchsorted(keys, key, "right")]
            if len(near):
                rows = np.nonzero(cell == key)[0]
                for r, got in zip(rows, triangle_crossings_many(tris[np.sort(near)], axis, fb[rows], fc[rows])):
                    out[r] = got
        return out


def _index(shape):
    if getattr(shape, "triangle_index", None) is None:
        shape.triangle_index = TriangleIndex(shape.triangles)
    return shape.triangle_index


def crossings(shape, axis, fixed):
    return _index(shape).crossings(axis, fixed)


def crossings_many(shape, axis, lines):
    return _index(shape).crossings_many(axis, lines)


ray_crossings_many = crossings_many      # cutter exact's rays: the crossings themselves, many lines at once


def parity_crossings(shape, axis, fixed):
    return _index(shape).crossings(axis, fixed, nudge=True)


def extra_shell(shape):
    return [v.point for v in shape.vertices_3d]

