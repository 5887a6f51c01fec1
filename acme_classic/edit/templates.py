"""Object blocks and scenes the editor writes for the user to start from
(docs/FORMATS.md, 'Object blocks': one block per object type).

``object_block(kind, name, ...)`` returns the text of an ``object NAME ...
end`` block placed at a point: a circle or sphere of radius ``size``, a
polygon through the vertices the user clicked, a mesh box, a closed cubic
NURBS curve (periodic knots: 8 control points on a circle) or the exact
rational quadratic NURBS sphere (9 × 5 control points, the construction of
``input/egg_shell.dat``).  ``new_scene(dim)`` is a box with one object in it.
"""

import math

from .geometry import fmt

PALETTE = ((230, 60, 40), (40, 90, 230), (60, 160, 90), (200, 70, 160), (230, 170, 40),
           (40, 180, 190), (150, 90, 220), (160, 160, 160))
KINDS = {"circle": 0, "sphere": 1, "polygon": 2, "mesh": 3, "curve": 4, "surface": 5}
MATERIAL = ("mass 1", "youngs 300", "restitution 0.8")
CELLS = {2: 16, 3: 10}
S = math.sqrt(0.5)


def free_colour(used):
    """The first palette colour no object uses yet (the palette again when all are)."""
    used = {tuple(c) for c in used}
    for colour in PALETTE:
        if colour not in used:
            return colour
    return PALETTE[len(used) % len(PALETTE)]


def free_name(base, names):
    """``base`` (trailing digits dropped) and the first number that makes it unused: ``circle1``."""
    stem = base.rstrip("0123456789") or "object"
    k = 1
    while f"{stem}{k}" in names:
        k += 1
    return f"{stem}{k}"


def _line(key, *values):
    return "  " + " ".join([key, *(fmt(v) if isinstance(v, float) else str(v) for v in values)])


def _box_mesh(at, h):
    x, y, z = at
    corners = [(x - h, y - h, z - h), (x + h, y - h, z - h), (x + h, y + h, z - h), (x - h, y + h, z - h),
               (x - h, y - h, z + h), (x + h, y - h, z + h), (x + h, y + h, z + h), (x - h, y + h, z + h)]
    faces = ("1 4 3 2", "5 6 7 8", "1 2 6 5", "2 3 7 6", "3 4 8 7", "4 1 5 8")
    return [_line("vertex", *map(float, c)) for c in corners] + [_line("face", f) for f in faces]


def _curve(at, r):
    lines = [_line("degree", 3)]
    for k in range(8):
        a = 2 * math.pi * k / 8
        lines.append(_line("control", at[0] + r * math.cos(a), at[1] + r * math.sin(a), 1))
    return lines


def _sphere_surface(at, r):
    """The rational quadratic sphere: a circle (9 points) in u swept along a
    half circle (5 points, bottom to top) in v, weights the products."""
    ring = ((1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1), (1, 0))
    ring_w = (1, S, 1, S, 1, S, 1, S, 1)
    profile = ((0, -1), (1, -1), (1, 0), (1, 1), (0, 1))
    profile_w = (1, S, 1, S, 1)
    lines = [_line("degree", 2, 2), _line("size", 9, 5)]
    for (cx, cz), wu in zip(ring, ring_w):
        for (rho, cy), wv in zip(profile, profile_w):
            lines.append(_line("control", at[0] + r * rho * cx, at[1] + r * cy, at[2] + r * rho * cz,
                               f"{wu * wv:.9f}"))
    lines.append("  knots_u 0 0 0 0.25 0.25 0.5 0.5 0.75 0.75 1 1 1")
    lines.append("  knots_v 0 0 0 0.5 0.5 1 1 1")
    return lines


def shape_lines(kind, at, size, vertices=None):
    """The shape data lines of a new object of ``kind`` at ``at``."""
    if kind in ("circle", "sphere"):
        return [_line("center", *map(float, at)), _line("radius", float(size))]
    if kind == "polygon":
        if vertices is None:              # a triangle around ``at``
            vertices = [(at[0] + size * math.cos(a), at[1] + size * math.sin(a))
                        for a in (-math.pi / 6, math.pi / 2, 7 * math.pi / 6)]
        return [_line("vertex", *map(float, v)) for v in vertices]
    if kind == "mesh":
        return _box_mesh(at, float(size) * 0.8)
    if kind == "curve":
        return _curve(at, float(size) * 1.15)
    return _sphere_surface(at, float(size))


def object_block(kind, name, dim, at, size, colour, vertices=None, cells=None):
    """An object block of ``kind`` (a word of ``KINDS``) named ``name``, with
    ``cells`` (a number or ``auto``; default ``CELLS[dim]``)."""
    lines = [f"object {name}", f"  type {kind}", "  velocity " + " ".join(["0"] * dim),
             "  color " + " ".join(str(c) for c in colour), *("  " + m for m in MATERIAL),
             f"  cells {cells or CELLS[dim]}"]
    lines += shape_lines(kind, at, size, vertices)
    lines.append("end")
    return "\n".join(lines) + "\n"


def new_scene(dim):
    """A new scene: a 40-unit box, a few frames, one object in its middle."""
    box = "0 0 40 40" if dim == 2 else "0 0 0 40 40 40"
    head = ("# A new scene (acme-edit).\n"
            f"extents {box}\n"
            "frames 21\n"
            "frame_time 0.05\n\n")
    kind = "circle" if dim == 2 else "sphere"
    return head + object_block(kind, f"{kind}1", dim, (20.0,) * dim, 5.0, PALETTE[0])
