"""Polygons (type 2), thesis ch. 2 "Polygons and Polygonal Meshes".

Horizontal and vertical scan-lines are intersected with the polygon's edges;
each crossing, rounded to the nearest cell, is a peripheral cell.  Vertices are
added to the shell too, since a sharp spike between two scan-lines would
otherwise leave a gap.  The parity test counts crossings with the half-open
rule (an edge owns its lower end), so a ray through a vertex counts once.
"""


def prepare(rd, obj, shape, dim):
    """Check a polygon's vertices (three or more, not all on one line)."""
    entries = shape.data.get("vertex", [])
    verts = [rd.numbers(args, line, "vertex", 2) for args, line in entries]
    if len(verts) < 3:
        line = entries[-1][1] if entries else shape.line
        rd.fail(line, f"object '{obj.name}': a polygon needs at least 3 vertices, got {len(verts)}")
    area = 0.5 * sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in zip(verts, verts[1:] + verts[:1]))
    if abs(area) <= 1e-12 * max(1.0, max(abs(c) for v in verts for c in v)) ** 2:
        rd.fail(entries[0][1], f"object '{obj.name}': polygon has zero area (its vertices are on one line)")
    shape.vertices = verts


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
