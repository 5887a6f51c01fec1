"""Polygons (type 2), thesis ch. 2 "Polygons and Polygonal Meshes".

Horizontal and vertical scan-lines are intersected with the polygon's edges;
each crossing, rounded to the nearest cell, is a peripheral cell.  Vertices are
added to the shell too, since a sharp spike between two scan-lines would
otherwise leave a gap.  The parity test counts crossings with the half-open
rule (an edge owns its lower end), so a ray through a vertex counts once.
"""


def crossing_edges(points):
    """The first two edges of the closed loop ``points`` (2D) that cross or
    touch without being neighbours along the loop: (i, j, point), edge i
    joining points i and i + 1; None for a simple polygon.  O(n²): loops are
    typed by hand."""
    n = len(points)
    for i in range(n):
        p, q = points[i], points[(i + 1) % n]
        for j in range(i + 2, n):
            if i == 0 and j == n - 1:
                continue                      # the last edge meets the first at vertex 0
            r, s = points[j], points[(j + 1) % n]
            hit = _segments_meet(p, q, r, s)
            if hit is not None:
                return i, j, hit
    return None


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


def _edges(shape):
    verts = shape.vertices
    return zip(verts, verts[1:] + verts[:1])


def crossings(shape, axis, fixed):
    (s,) = fixed                      # the line's coordinate on the other axis
    other = 1 - axis
    out = []
    for p, q in _edges(shape):
        a, b = p[other], q[other]
        if a == b:
            continue                  # parallel to the scan-line
        lo, hi = (a, b) if a < b else (b, a)
        if lo <= s < hi:              # half-open: each vertex belongs to one edge
            t = (s - a) / (b - a)
            out.append(p[axis] + t * (q[axis] - p[axis]))
    return sorted(out)


def extra_shell(shape):
    return list(shape.vertices)


def area_or_volume(shape, dim):
    verts = shape.vertices
    return abs(0.5 * sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in zip(verts, verts[1:] + verts[:1])))
