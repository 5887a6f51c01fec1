"""Polygons (type 2), thesis ch. 2 "Polygons and Polygonal Meshes".

Horizontal and vertical scan-lines are intersected with the polygon's edges;
each crossing, rounded to the nearest cell, is a peripheral cell.  Vertices are
added to the shell too, since a sharp spike between two scan-lines would
otherwise leave a gap.  The parity test counts crossings with the half-open
rule (an edge owns its lower end), so a ray through a vertex counts once.
"""

import numpy as np


def crossing_edges(points):
    """The first two edges of the closed loop ``points`` (2D) that cross or
    touch without being neighbours along the loop: (i, j, point), edge i
    joining points i and i + 1, the smallest i and then the smallest j; None
    for a simple polygon.

    Every pair would be O(n²) (a 5,000-vertex outline: 12 million pairs, minutes in
    Python), so a sweep along x finds the pairs whose boxes overlap (edges sorted by
    their left end; each meets only those starting before its right end), ``_meet_mask``
    tests them together and ``_segments_meet`` gives the first one's point."""
    n = len(points)
    if n < 4:
        return None                           # a triangle's edges are all neighbours
    P = np.asarray(points, dtype=np.float64)
    Q = np.roll(P, -1, axis=0)
    lo, hi = np.minimum(P, Q), np.maximum(P, Q)
    slack = 1e-9 * max(float(np.abs(P).max()), 1e-300)   # the tests' tolerances reach a hair past a box
    lo, hi = lo - slack, hi + slack
    order = np.argsort(lo[:, 0], kind="stable")
    starts = lo[order, 0]
    ends = np.searchsorted(starts, hi[order, 0], side="right")   # sorted edges a < b < ends[a] overlap on x
    hits = []
    chunk = 1 << 21
    a = 0
    while a < n:
        counts = np.maximum(ends[a:] - np.arange(a, n) - 1, 0)
        total = np.cumsum(counts)
        stop = a + max(1, int(np.searchsorted(total, chunk, side="right")))
        counts = counts[:stop - a]
        first = np.repeat(np.arange(a, stop), counts)
        second = first + 1 + (np.arange(len(first)) - np.repeat(np.cumsum(counts) - counts, counts))
        i, j = order[first], order[second]
        i, j = np.minimum(i, j), np.maximum(i, j)
        keep = ((lo[i, 1] <= hi[j, 1]) & (lo[j, 1] <= hi[i, 1]) & (j - i > 1) & ~((i == 0) & (j == n - 1)))
        i, j = i[keep], j[keep]
        met = _meet_mask(P[i], Q[i], P[j], Q[j])
        hits.extend(zip(i[met].tolist(), j[met].tolist()))
        a = stop
    for i, j in sorted(hits):
        hit = _segments_meet(points[i], points[(i + 1) % n], points[j], points[(j + 1) % n])
        if hit is not None:
            return i, j, hit
    return None


def _meet_mask(p, q, r, s):
    """``_segments_meet(p, q, r, s) is not None`` for arrays of segments (k, 2),
    the same arithmetic."""
    d1, d2, w = q - p, s - r, r - p
    den = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    scale = np.maximum(np.abs(d1[:, 0]) + np.abs(d1[:, 1]), np.abs(d2[:, 0]) + np.abs(d2[:, 1])) ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        parallel = np.abs(den) <= 1e-14 * scale
        collinear = np.abs(w[:, 0] * d1[:, 1] - w[:, 1] * d1[:, 0]) <= 1e-14 * scale
        length2 = d1[:, 0] * d1[:, 0] + d1[:, 1] * d1[:, 1]
        on = np.zeros(len(p), dtype=bool)
        for point in (r, s):
            t = ((point[:, 0] - p[:, 0]) * d1[:, 0] + (point[:, 1] - p[:, 1]) * d1[:, 1]) / length2
            on |= (0.0 <= t) & (t <= 1.0)
        t = (w[:, 0] * d2[:, 1] - w[:, 1] * d2[:, 0]) / den
        u = (w[:, 0] * d1[:, 1] - w[:, 1] * d1[:, 0]) / den
        crossing = (0.0 <= t) & (t <= 1.0) & (0.0 <= u) & (u <= 1.0)
    return np.where(parallel, collinear & (length2 != 0.0) & on, crossing)


def _segments_meet(p, q, r, s):
    """Where segments pq and rs meet (a point), or None."""
    d1 = (q[0] - p[0], q[1] - p[1])
    d2 = (s[0] - r[0], s[1] - r[1])
    den = d1[0] * d2[1] - d1[1] * d2[0]
    w = (r[0] - p[0], r[1] - p[1])
    scale = max(abs(d1[0]) + abs(d1[1]), abs(d2[0]) + abs(d2[1])) ** 2
    if abs(den) <= 1e-14 * scale:             # parallel: they meet only if collinear and overlapping
        if abs(w[0] * d1[1] - w[1] * d1[0]) > 1e-14 * scale:
            return None
        length2 = d1[0] * d1[0] + d1[1] * d1[1]
        if length2 == 0.0:
            return None                       # a repeated vertex: no edge to cross
        for point in (r, s):
            t = ((point[0] - p[0]) * d1[0] + (point[1] - p[1]) * d1[1]) / length2
            if 0.0 <= t <= 1.0:
                return tuple(point)
        return None
    t = (w[0] * d2[1] - w[1] * d2[0]) / den
    u = (w[0] * d1[1] - w[1] * d1[0]) / den
    if 0.0 <= t <= 1.0 and 0.0 <= u <= 1.0:
        return (p[0] + t * d1[0], p[1] + t * d1[1])
    return None


def describe_crossing(points, numbers, hit):
    """'edges V1-V2 and V3-V4 cross at (x, y)' for ``crossing_edges``'s answer."""
    i, j, point = hit
    n = len(points)
    return (f"edges {numbers[i]}-{numbers[(i + 1) % n]} and {numbers[j]}-{numbers[(j + 1) % n]} cross at "
            f"({', '.join(f'{c:g}' for c in point)})")


def prepare(rd, obj, shape, dim):
    """Check a polygon's vertices: three or more, edges that do not cross, not all on one line."""
    entries = shape.data.get("vertex", [])
    verts = [rd.numbers(args, line, "vertex", 2) for args, line in entries]
    if len(verts) < 3:
        line = entries[-1][1] if entries else shape.line
        rd.fail(line, f"object '{obj.name}': a polygon needs at least 3 vertices, got {len(verts)}")
    scale = max(1.0, max(abs(c) for v in verts for c in v))
    if all(abs(_cross(verts[0], verts[1], v)) <= 1e-12 * scale * scale for v in verts[2:]):
        rd.fail(entries[0][1], f"object '{obj.name}': polygon has zero area (its vertices are on one line)")
    hit = crossing_edges(verts)
    if hit is not None:
        rd.fail(entries[hit[0]][1], f"object '{obj.name}': the polygon's "
                f"{describe_crossing(verts, list(range(1, len(verts) + 1)), hit)} (vertices numbered from 1 "
                f"in the order given): a polygon's edges must not cross")
    shape.vertices = verts


def _cross(a, b, c):
    """(b − a) × (c − a): twice the signed area of triangle abc."""
    return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])


def bounds(shape):
    xs = [v[0] for v in shape.vertices]
    ys = [v[1] for v in shape.vertices]
    return (min(xs), min(ys)), (max(xs), max(ys))


class Outline:
    """A closed polyline standing in for a polygon shape (a curve's samples):
    what ``crossings`` and ``bounds`` read of one."""

    def __init__(self, vertices):
        self.vertices = vertices
        self.cache = {}


def _edge_arrays(shape):
    """The edges as two (n, 2) arrays of their ends, made once per vertex list."""
    cached = shape.cache.get("edges")
    if cached is None or cached[0] is not shape.vertices:
        p = np.asarray(shape.vertices, dtype=np.float64).reshape(-1, 2)
        cached = shape.cache["edges"] = (shape.vertices, p, np.roll(p, -1, axis=0))
    return cached[1], cached[2]


def crossings(shape, axis, fixed):
    """Where the scan-line along ``axis`` at ``fixed`` meets the edges, in
    increasing order; all edges at once, the arithmetic of one edge at a time."""
    (s,) = fixed                      # the line's coordinate on the other axis
    other = 1 - axis
    p, q = _edge_arrays(shape)
    a, b = p[:, other], q[:, other]
    # Half-open: each vertex belongs to one edge; an edge parallel to the line meets it nowhere.
    on = (a != b) & (np.minimum(a, b) <= s) & (s < np.maximum(a, b))
    a, b = a[on], b[on]
    t = (s - a) / (b - a)
    return sorted((p[on, axis] + t * (q[on, axis] - p[on, axis])).tolist())


def extra_shell(shape):
    return list(shape.vertices)


def area_or_volume(shape, dim):
    verts = shape.vertices
    return abs(0.5 * sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in zip(verts, verts[1:] + verts[:1])))
