"""What the editor's page draws (thesis ch. 2, seen from outside): a parsed
``Scene`` as JSON, an object's cookie-cutter lattice, and moving an object
by editing its shape lines.

Every object is sent with the geometry the page needs to draw it to scale:

    circle, sphere   {"kind": "round", "center": [x, y(, z)], "radius": r}
    polygon          {"kind": "polygon", "vertices": [[x, y], ...]}
    mesh             {"kind": "mesh", "vertices": [[x, y, z], ...], "faces": [[0, 1, 2, 3], ...]}
    curve            {"kind": "curve", "points": [[x, y], ...]}          the NURBS sampled
    surface          {"kind": "surface", "grid": [[[x, y, z], ...], ...]} sampled on a u × v grid

one entry per shape (``shape`` lines), plus its colour, velocity, the box
that holds the drawn geometry (the velocity arrow starts at its centre), the
attribute lines as written and the block's text.  NURBS are sampled with
``shapes.nurbs`` (the same evaluator the cutter uses), coarsely: the drawing
needs a few hundred points, not the cutter's l/2.5 spacing.

The lattice is ``creation.make_grid`` itself, at the object's ``cells`` and
the scene's cutter: the particle positions and which are peripheral.  Grids
are cached by what they depend on (type, cells, shape lines, cutter), so
moving one object does not cut the others again.
"""

import numpy as np

from .. import creation
from ..classes import PERIPHERAL, UNDEFINED
from ..scene import GLOBAL_KEYWORDS, TYPE_NAMES
from ..shapes import nurbs
from .limits import Flights

CURVE_SAMPLES = 160
SURFACE_SAMPLES = (25, 17)          # u × v points of a drawn spline surface
COORD_KEYS = ("center", "vertex", "control")   # shape lines that hold a position
# Attribute lines the page's form shows (in this order); shape data of the first shape after them.
FORM_KEYS = ("type", "velocity", "spin", "color", "mass", "youngs", "restitution", "dent", "yield",
             "fracture", "strength", "toughness", "cells", "fixed", "friction")
SHAPE_FORM_KEYS = {0: ("center", "radius"), 1: ("center", "radius"), 4: ("degree",), 5: ("degree", "size")}
DIRECTIVE_ORDER = ("extents", "frames", "interval", "frame_time", "fraction", "voxels", "gravity", "boundary",
                   "classic")


def fmt(x):
    """A coordinate as the editor writes it: at most 12 significant digits, no -0."""
    text = f"{round(float(x), 9):.12g}"
    return "0" if text == "-0" else text


def _list(values, digits=6):
    return [round(float(v), digits) for v in values]


# -- the scene as JSON ---------------------------------------------------------------

def shape_json(obj_type, shape):
    """One shape's drawing geometry (module docstring)."""
    if obj_type in (0, 1):
        return {"kind": "round", "center": _list(shape.center), "radius": float(shape.radius)}
    if obj_type == 2:
        return {"kind": "polygon", "vertices": [_list(v) for v in shape.vertices]}
    if obj_type == 3:
        numbers = {v.number: i for i, v in enumerate(shape.vertices_3d)}
        faces = [[numbers[n] for n in poly.loop] for _, poly in sorted(shape.polygons.items())]
        return {"kind": "mesh", "vertices": [_list(v.point) for v in shape.vertices_3d], "faces": faces}
    if obj_type == 4:
        pts = nurbs.curve_points(shape, CURVE_SAMPLES)
        return {"kind": "curve", "points": [_list(p) for p in pts]}
    grid = nurbs.surface_points(shape, *SURFACE_SAMPLES)
    return {"kind": "surface", "grid": [[_list(p) for p in row] for row in grid]}


def shape_points(geom):
    """Every point of a shape's drawing geometry, (n, dim)."""
    if geom["kind"] == "round":
        c, r = np.array(geom["center"]), geom["radius"]
        return np.array([c - r, c + r])
    if geom["kind"] == "surface":
        return np.array(geom["grid"]).reshape(-1, 3)
    return np.array(geom.get("vertices") or geom.get("points"))


def box_of(shapes):
    """(lo, hi) of the drawn shapes together."""
    pts = np.concatenate([shape_points(g) for g in shapes])
    return pts.min(axis=0), pts.max(axis=0)


def object_json(spec, doc):
    """An object for the page: what it is, what to draw, what the form shows."""
    shapes = [shape_json(spec.type, s) for s in spec.shapes]
    lo, hi = box_of(shapes)
    attrs = {}
    for key in FORM_KEYS + SHAPE_FORM_KEYS.get(spec.type, ()):
        words = doc.attribute(spec.name, key)
        attrs[key] = None if words is None else " ".join(words)
    return {"name": spec.name, "type": spec.type, "type_name": TYPE_NAMES[spec.type], "line": spec.line,
            "color": list(spec.color), "velocity": _list(spec.velocity), "fixed": spec.fixed,
            "cells": spec.cells, "shapes": shapes, "box": [_list(lo), _list(hi)],
            "anchor": _list(0.5 * (lo + hi)), "attrs": attrs, "block": doc.object_text(spec.name)}


def scene_json(scene, doc):
    """The whole scene for the page (``scene`` parsed from ``doc``'s text)."""
    keys = list(DIRECTIVE_ORDER) + sorted(GLOBAL_KEYWORDS - set(DIRECTIVE_ORDER))
    directives = {}
    for key in keys:
        words = doc.directive(key)
        directives[key] = None if words is None else " ".join(words)
    return {"dim": scene.dim, "lo": _list(scene.lo), "hi": _list(scene.hi), "frames": scene.frames,
            "methods": scene.methods(), "directives": directives,
            "objects": [object_json(spec, doc) for spec in scene.objects]}


# -- moving an object ----------------------------------------------------------------

def translate_object(doc, name, delta):
    """Move object ``name`` by ``delta`` (dim numbers): every ``center``,
    ``vertex`` and ``control`` line of every shape gets its first dim
    numbers shifted (a control point's weight stays), in place, its
    indentation and comment kept."""
    block = doc.block(name)
    for i in range(block.start + 1, block.end):
        line = doc.lines[i]
        body, hash_, comment = line.partition("#")
        words = body.split()
        if not words or words[0].lower() not in COORD_KEYS:
            continue
        try:
            moved = [fmt(float(w) + d) for w, d in zip(words[1:], delta)]
        except ValueError:
            continue                       # not a number: the parser has said so already
        words[1:1 + len(moved)] = moved
        lead = line[:len(line) - len(line.lstrip())]
        gap = body[len(body.rstrip()):] or " "
        doc.lines[i] = lead + " ".join(words) + ((gap + hash_ + comment) if hash_ else "")


# -- lattices ------------------------------------------------------------------------

def grid_key(spec, cutter):
    """What an object's grid depends on: type, cells, every shape line's words, the cutter."""
    shapes = tuple(tuple((key, tuple(tuple(args) for args, _ in entries)) for key, entries in sorted(s.data.items()))
                   for s in spec.shapes)
    return (spec.type, spec.cells, shapes, cutter)


class GridCache:
    """``creation.make_grid`` and ``creation.object_bounds`` results by
    ``grid_key``, the last ``size`` of them, each cut once (``limits.Flights``:
    a grid two requests ask for at once is cut by one, waited for by the other)."""

    def __init__(self, size=64):
        self.flights = Flights(size)

    def grid(self, spec, cutter):
        """The classified grid, or the ``creation.ShellLeak`` it raised."""
        def make():
            try:
                return creation.make_grid(spec, cutter)
            except creation.ShellLeak as exc:
                return exc
        return self.flights.get(("grid",) + grid_key(spec, cutter), make)

    def bounds(self, spec, cutter):
        return self.flights.get(("bounds",) + grid_key(spec, cutter), lambda: creation.object_bounds(spec, cutter))


def lattice_json(spec, grid):
    """The particles the cutter makes of ``spec``: positions (flat, dim per
    particle) and a 0/1 per particle, 1 = peripheral."""
    idx, pos = grid.nodes(grid.cell != UNDEFINED)
    peripheral = grid.cell[idx] == PERIPHERAL
    return {"name": spec.name, "cells": spec.cells, "spacing": float(grid.spacing), "dim": grid.dim,
            "counts": [int(n) for n in grid.cell.shape], "particles": int(len(pos)),
            "peripheral_count": int(peripheral.sum()), "points": _list(pos.ravel()),
            "peripheral": peripheral.astype(int).tolist()}
