"""One shape of every object type, and the cutter experiments on them, for
tests/test_creation.py and tools/cutter_report.py (ch. 2)."""

import math

import numpy as np

from acme_classic.creation import UNDEFINED, make_grid
from acme_classic.scene import parse_scene_text

H = 0.5 ** 0.5
CIRCLE_CTRL = [(1, 0, 1), (1, 1, H), (0, 1, 1), (-1, 1, H), (-1, 0, 1), (-1, -1, H), (0, -1, 1), (1, -1, H), (1, 0, 1)]
SEMI_CTRL = [(0, -1, 1), (1, -1, H), (1, 0, 1), (1, 1, H), (0, 1, 1)]
KNOTS_9 = "0 0 0 0.25 0.25 0.5 0.5 0.75 0.75 1 1 1"
CUBE_VERTS = ["30 30 30", "50 30 30", "50 50 30", "30 50 30", "30 30 50", "50 30 50", "50 50 50", "30 50 50"]
CUBE_FACES = ["1 2 3 4", "5 6 7 8", "1 2 6 5", "2 3 7 6", "3 4 8 7", "4 1 5 8"]
OCTA = 10.0
OCTA_VERTS = [f"{50 + OCTA} 50 50", f"{50 - OCTA} 50 50", f"50 {50 + OCTA} 50", f"50 {50 - OCTA} 50",
              f"50 50 {50 + OCTA}", f"50 50 {50 - OCTA}"]
OCTA_FACES = ["1 3 5", "3 2 5", "2 4 5", "4 1 5", "1 3 6", "3 2 6", "2 4 6", "4 1 6"]


def nurbs_circle(r, cx=50.0, cy=50.0):
    """An exact NURBS circle (9 control points, degree 2)."""
    return " degree 2\n" + "".join(f" control {cx + r * x} {cy + r * y} {w}\n" for x, y, w in CIRCLE_CTRL) + \
        f" knots {KNOTS_9}\n"


def nurbs_sphere(r, c=50.0):
    """An exact NURBS sphere (9 × 5 control points, degree 2 × 2)."""
    lines = [" degree 2 2", " size 9 5"]
    for x, y, wu in CIRCLE_CTRL:
        for rho, z, wv in SEMI_CTRL:
            lines.append(f" control {c + r * x * rho} {c + r * y * rho} {c + r * z} {wu * wv}")
    lines += [f" knots_u {KNOTS_9}", " knots_v 0 0 0 0.5 0.5 1 1 1"]
    return "\n".join(lines) + "\n"


def cutter_shapes():
    """name -> (dim, type, shape lines, exact area or volume, two resolutions,
    the largest |error| ``cutter exact`` may make at them)."""
    return {
        "circle r=20": (2, "circle", " center 50 50\n radius 20\n", math.pi * 400, (15, 30), 0.03),
        "sphere r=10": (3, "sphere", " center 50 50 50\n radius 10\n", 4 / 3 * math.pi * 1000, (15, 30), 0.03),
        "notched square": (2, "polygon", "".join(f" vertex {v}\n" for v in ("40 40", "50 40", "50 50", "45 43", "40 50")),
                           65.0, (20, 40), 0.03),
        "mesh cube 20": (3, "mesh", "".join(f" vertex {v}\n" for v in CUBE_VERTS) +
                         "".join(f" face {f}\n" for f in CUBE_FACES), 8000.0, (10, 20), 0.03),
        "mesh octahedron": (3, "mesh", "".join(f" vertex {v}\n" for v in OCTA_VERTS) +
                            "".join(f" face {f}\n" for f in OCTA_FACES), 4 / 3 * OCTA ** 3, (16, 32), 0.03),
        "NURBS circle r=20": (2, "curve", nurbs_circle(20.0), math.pi * 400, (15, 30), 0.03),
        "NURBS sphere r=10": (3, "surface", nurbs_sphere(10.0), 4 / 3 * math.pi * 1000, (12, 24), 0.03),
        "egg shell 10/8": (3, "surface", nurbs_sphere(10.0) + " shape\n" + nurbs_sphere(8.0),
                           4 / 3 * math.pi * (1000 - 512), (20, 40), 0.06),
    }


def object_text(kind, body, cells, name="a"):
    return f"object {name}\n type {kind}\n mass 1\n youngs 1\n restitution 1\n cells {cells}\n" + body + "end\n"


def scene_text(dim, objects):
    return ("extents 0 0 100 100\n" if dim == 2 else "extents 0 0 0 100 100 100\n") + "".join(objects)


def grid_of(dim, kind, body, cells, cutter="exact"):
    """(particle count, the classified grid) of one object."""
    grid = make_grid(parse_scene_text(scene_text(dim, [object_text(kind, body, cells)])).objects[0], cutter)
    return int((grid.cell != UNDEFINED).sum()), grid


def measure_text(dim, kind, body, cells, cutter="exact"):
    """(particle count, count × l^dim)."""
    n, grid = grid_of(dim, kind, body, cells, cutter)
    return n, n * grid.spacing ** dim


def transform(body, f):
    """Shape lines with f applied to every point's x coordinate."""
    out = []
    for line in body.splitlines():
        words = line.split()
        if words and words[0] in ("center", "vertex", "control"):
            words[1] = repr(float(f(float(words[1]))))
            line = " " + " ".join(words)
        out.append(line)
    return "\n".join(out) + "\n"


def first_touch(dim, cells, cutter, contact, r=8.0, speed=0.05):
    """Centre distance minus 2r, in spacings, at which two circles (spheres)
    of radius r approaching slowly head on first touch: the first interval
    after which a bumper spring acts, from the objects' centres of mass."""
    from acme_classic.simulation import Simulation
    kind = "circle" if dim == 2 else "sphere"
    l = 2 * r / cells
    gap = 2.5 * l
    rest = " 50" * (dim - 1)
    still = " 0" * (dim - 1)
    objs = [object_text(kind, f" center {50 - r - gap / 2}{rest}\n radius {r}\n velocity {speed}{still}\n", cells, "a"),
            object_text(kind, f" center {50 + r + gap / 2}{rest}\n radius {r}\n velocity {-speed}{still}\n", cells, "b")]
    sim = Simulation(parse_scene_text(scene_text(dim, objs)), engine="numpy", methods={"cutter": cutter, "contact": contact})
    while not sim.engine.measure().colliding_pairs:
        sim.step()
        if sim.state.time > 4 * l / speed:
            return math.nan
    sim.engine.sync()
    xa, xb = (float(np.mean([p.pos[0] for p in obj.particles()])) for obj in sim.world.objects)
    return (xb - xa - 2 * r) / l
