"""shapes/ (ch. 2, Table I types 2-5): meshes from edge lists and face lists,
NURBS, and polygons (and mesh faces) whose edges must not cross."""

import math

import pytest

from acme_classic.commands.sim import main as sim_main
from acme_classic.creation import UNDEFINED, make_grid
from acme_classic.errors import SceneError

from cutter_shapes import CIRCLE_CTRL, KNOTS_9, nurbs_sphere
from helpers import parse, scene_text

CUBE_VERTS = ["10 10 10", "20 10 10", "20 20 10", "10 20 10", "10 10 20", "20 10 20", "20 20 20", "10 20 20"]
CUBE_FACES = ["1 2 3 4", "5 6 7 8", "1 2 6 5", "2 3 7 6", "3 4 8 7", "4 1 5 8"]
A = 6.0
OCTA_VERTS = [f"{20 + A} 20 20", f"{20 - A} 20 20", f"20 {20 + A} 20", f"20 {20 - A} 20", f"20 20 {20 + A}",
              f"20 20 {20 - A}"]
# edge V1 V2 P1 P2 over the faces (1,3,5) (3,2,5) (2,4,5) (4,1,5) (1,3,6) (3,2,6) (2,4,6) (4,1,6)
OCTA_EDGES = ["1 3 1 5", "3 2 2 6", "2 4 3 7", "4 1 4 8", "1 5 1 4", "3 5 1 2", "2 5 2 3", "4 5 3 4",
              "1 6 5 8", "3 6 5 6", "2 6 6 7", "4 6 7 8"]


def mesh_text(verts, key, items, cells=10):
    lines = ["extents 0 0 0 40 40 40", "object m", " type mesh", " mass 1", " youngs 300", " restitution 0.8",
             f" cells {cells}"]
    lines += [f" vertex {v}" for v in verts] + [f" {key} {x}" for x in items] + ["end"]
    return "\n".join(lines) + "\n"


def volume(text, cutter="exact"):
    grid = make_grid(parse(text).objects[0], cutter)
    return (grid.cell != UNDEFINED).sum() * grid.spacing ** 3


CUBE_EDGES = ["1 2 1 3", "2 3 1 4", "3 4 1 5", "4 1 1 6", "5 6 2 3", "6 7 2 4", "7 8 2 5", "8 5 2 6",
              "1 5 3 6", "2 6 3 4", "3 7 4 5", "4 8 5 6"]
OCTA_FACES = ["1 3 5", "3 2 5", "2 4 5", "4 1 5", "1 3 6", "3 2 6", "2 4 6", "4 1 6"]


@pytest.mark.parametrize("verts,key,items,exact", [
    (CUBE_VERTS, "edge", CUBE_EDGES, 1000.0),
    (OCTA_VERTS, "face", OCTA_FACES, 4 / 3 * A ** 3),
    (CUBE_VERTS, "face", CUBE_FACES, 1000.0),
    (OCTA_VERTS, "edge", OCTA_EDGES, 4 / 3 * A ** 3),
], ids=["edge-list cube", "face-list octahedron", "face-list cube", "edge-list octahedron"])
def test_mesh_volume_converges(verts, key, items, exact):
    """``cutter thesis`` overshoots by its skin and converges as l; ``exact``
    (cell centres inside) is within 3% at every resolution (the cube, whose
    faces are cell faces, exactly)."""
    thesis = [volume(mesh_text(verts, key, items, cells), "thesis") / exact - 1 for cells in (8, 16, 32)]
    assert thesis[0] > thesis[1] > thesis[2] > 0.05, thesis
    errors = [volume(mesh_text(verts, key, items, cells)) / exact - 1 for cells in (8, 16, 32)]
    assert all(abs(e) < 0.03 for e in errors[1:]) and abs(errors[0]) < 0.07, errors   # octahedron: -6.3, -1.6, -0.4%
    assert all(abs(e) < t for e, t in zip(errors, thesis)), (errors, thesis)
    if exact == 1000.0:
        assert errors == [0.0, 0.0, 0.0]


def test_edge_list_builds_the_three_lists():
    scene = parse(mesh_text(OCTA_VERTS, "edge", OCTA_EDGES))
    shape = scene.objects[0].shapes[0]
    assert len(shape.vertices_3d) == 6 and len(shape.edges) == 12 and len(shape.polygons) == 8
    assert all(len(p.loop) == 3 for p in shape.polygons.values())


BAD_MESHES = [
    ("edge used by one polygon", mesh_text(OCTA_VERTS, "edge", ["1 3 1 1"] + OCTA_EDGES[1:]), 14, "not closed"),
    ("edge names one polygon twice", mesh_text(OCTA_VERTS, "edge", ["1 3 1 5", "3 2 2 6", "2 4 3 7", "4 1 4 8",
                                                                "1 5 1 4", "3 5 2 2", "2 5 2 3", "4 5 3 4",
                                                                "1 6 5 8", "3 6 5 6", "2 6 6 7", "4 6 7 8"]),
     19, "not closed"),
    ("open face list", mesh_text(CUBE_VERTS, "face", CUBE_FACES[:-1]), 16, "not closed"),
    ("vertex out of range", mesh_text(CUBE_VERTS, "face", CUBE_FACES[:-1] + ["4 1 5 9"]), 21, "does not exist"),
    ("edge and face both", mesh_text(CUBE_VERTS, "face", CUBE_FACES).replace(" face 1 2 3 4", " edge 1 2 1 2\n face 1 2 3 4"),
     17, "not both"),
    ("loop broken", mesh_text(OCTA_VERTS, "edge", ["1 3 1 5", "3 2 2 6", "2 4 3 7", "4 1 4 8", "1 5 1 4",
                                                   "3 5 1 2", "2 5 2 3", "4 5 3 4", "1 6 5 8", "3 6 5 6",
                                                   "2 6 6 7", "4 6 7 8", "1 2 9 10"]), 26, "do not form a loop"),
]



# -- NURBS ---------------------------------------------------------------------------



def base(kind, cells, dim=2):
    ext = "0 0 40 40" if dim == 2 else "0 0 0 40 40 40"
    return f"extents {ext}\nobject a\n type {kind}\n mass 1\n youngs 1\n restitution 1\n cells {cells}\n"


def nurbs_circle(cells, r=8.0):
    ctrl = "".join(f" control {20 + r * x} {20 + r * y} {w}\n" for x, y, w in CIRCLE_CTRL)
    return base("curve", cells) + f" degree 2\n{ctrl} knots {KNOTS_9}\nend\n"


def sphere_shape(r):
    return nurbs_sphere(r, c=20.0)


def count(text, cutter="exact"):
    grid = make_grid(parse(text).objects[0], cutter)
    return int((grid.cell != UNDEFINED).sum()), grid


@pytest.mark.parametrize("cells", [10, 20, 40])
def test_exact_nurbs_circle_matches_a_circle(cells):
    n, _ = count(nurbs_circle(cells))
    m, _ = count(base("circle", cells) + " center 20 20\n radius 8\nend\n")
    assert n == pytest.approx(m, rel=0.05)


@pytest.mark.parametrize("cutter", ["thesis", "exact"])
def test_exact_nurbs_sphere_matches_a_sphere(cutter):
    """``cutter thesis``: within a few percent from 16 cells on (measured:
    +14% at 8, +4.4% at 16, +3.2% at 24 cells; its shell of sampled points is
    a band of nodes within 0.56 l of the samples, thicker than a scan-line
    shell).  ``exact``: the sphere's own particles to 1% (the inside test of
    the sampled surface, no band)."""
    excess = []
    for cells in (8, 16):
        n, _ = count(base("surface", cells, 3) + sphere_shape(8.0) + "end\n", cutter)
        m, _ = count(base("sphere", cells, 3) + " center 20 20 20\n radius 8\nend\n", cutter)
        excess.append(n / m - 1)
    if cutter == "thesis":
        assert abs(excess[1]) < 0.05 and abs(excess[1]) < abs(excess[0]), excess
    else:
        assert all(abs(e) < 0.01 for e in excess), excess


def test_periodic_default_knots_close_the_curve():
    ctrl = "".join(f" control {20 + 6 * math.cos(a)} {20 + 6 * math.sin(a)} 1\n"
                   for a in [2 * math.pi * k / 8 for k in range(8)])
    n, grid = count(base("curve", 20) + f" degree 3\n{ctrl}end\n")
    assert n > 100 and grid.cell[tuple(s // 2 for s in grid.cell.shape)] != UNDEFINED


def test_egg_shell_is_hollow_and_its_volume_converges():
    exact = 4 / 3 * math.pi * (8 ** 3 - 6 ** 3)
    errors = []
    for cells in (12, 24):
        n, grid = count(base("surface", cells, 3) + sphere_shape(8.0) + " shape\n" + sphere_shape(6.0) + "end\n")
        centre = tuple(int(round((20 - o) / grid.spacing)) for o in grid.origin)
        assert grid.cell[centre] == UNDEFINED                   # hollow
        errors.append(abs(n * grid.spacing ** 3 / exact - 1))
    assert errors[1] < 0.7 * errors[0], errors                # converges (a thick point shell: see above)


BAD_NURBS = [
    ("knots wrong length", nurbs_circle(10).replace(f" knots {KNOTS_9}", " knots 0 0 0 1 1 1"), 18, "needs 12 values"),
    ("knots decreasing", nurbs_circle(10).replace(f" knots {KNOTS_9}", " knots 0 0 0 0.5 0.25 0.5 0.5 0.75 0.75 1 1 1"),
     18, "non-decreasing"),
    ("weight not positive", nurbs_circle(10).replace(" control 28.0 20.0 1\n", " control 28.0 20.0 0\n", 1), 9,
     "weight must be > 0"),
    ("too few control points", base("curve", 10) + " degree 3\n control 1 1 1\n control 2 2 1\n control 3 1 1\nend\n",
     11, "at least 4 control points"),
    ("open curve", nurbs_circle(10).replace(" control 28.0 20.0 1\n", " control 28.0 21.0 1\n", 1).replace(
        " control 28.0 20.0 1\n knots", " control 27.0 20.0 1\n knots"), 18, "not closed"),
    ("surface control count", base("surface", 8, 3) + sphere_shape(8.0).replace(" size 9 5", " size 9 6") + "end\n",
     54, "needs 54 control points"),
    ("surface knots wrong length", base("surface", 8, 3) + sphere_shape(8.0).replace(
        " knots_v 0 0 0 0.5 0.5 1 1 1", " knots_v 0 0 0 1 1 1") + "end\n", 56, "knots_v needs 8 values"),
]


@pytest.mark.parametrize("name,text,line,words", BAD_MESHES + BAD_NURBS,
                         ids=[b[0] for b in BAD_MESHES + BAD_NURBS])
def test_malformed_mesh_or_nurbs_is_a_file_line_error(tmp_path, capsys, name, text, line, words):
    path = tmp_path / "scene.dat"
    path.write_text(text)
    rc = sim_main([str(path), "-o", str(tmp_path / "o"), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and err.startswith(f"{path}:{line}: ") and words in err, err
    assert len(err.splitlines()) == 1


def test_a_polygon_whose_edges_cross_is_refused_naming_the_edges_and_the_point(tmp_path, capsys):
    """A bow tie, (5,5) (15,15) (15,5) (5,15), is not a zero-area polygon: its edges cross."""
    from acme_classic.commands.sim import main as sim_main
    bow = {"name": "bow", "type": "polygon", "mass": 1, "youngs": 10, "restitution": 1, "cells": 10,
           "vertex": ["5 5", "15 15", "15 5", "5 15"]}
    scene = tmp_path / "scene.dat"
    scene.write_text(scene_text([bow]))
    assert sim_main([str(scene), "-o", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"{scene}:8: object 'bow': the polygon's edges 1-2 and 3-4 cross at (10, 10) (vertices numbered "
                   "from 1 in the order given): a polygon's edges must not cross")
    line = dict(bow, vertex=["5 5", "10 10", "15 15"])
    scene.write_text(scene_text([line]))
    assert sim_main([str(scene), "-o", str(tmp_path / "out"), "--quiet"]) == 2
    assert "zero area (its vertices are on one line)" in capsys.readouterr().err


def test_a_mesh_face_whose_edges_cross_is_refused():
    """A closed pyramid whose square base is given as a bow tie."""
    faces = ["1 2 4 3", "1 2 5", "2 4 5", "4 3 5", "3 1 5"]
    mesh = {"name": "m", "type": "mesh", "mass": 1, "youngs": 10, "restitution": 1, "cells": 6,
            "vertex": ["0 0 0", "1 0 0", "1 1 0", "0 1 0", "0.5 0.5 1"], "face": faces}
    with pytest.raises(SceneError) as info:
        parse(scene_text([mesh], dim=3))
    assert "mesh polygon 1's edges 2-4 and 3-1 cross at (0.5, 0.5, 0)" in str(info.value)
    parse(scene_text([dict(mesh, face=["1 2 3 4", "1 2 5", "2 3 5", "3 4 5", "4 1 5"])], dim=3))   # the square: fine


def _outline(n, radius=40.0, wobble=0.05):
    return [(50 + radius * math.cos(2 * math.pi * i / n) * (1 + wobble * math.sin(14 * math.pi * i / n)),
             50 + radius * math.sin(2 * math.pi * i / n) * (1 + wobble * math.sin(14 * math.pi * i / n)))
            for i in range(n)]


def _polygon_text(points, cells=20):
    return scene_text([{"name": "p", "type": "polygon", "mass": 1, "youngs": 300, "restitution": 0.8, "cells": cells,
                        "vertex": [f"{x!r} {y!r}" for x, y in points]}], extents=(0, 0, 100, 100))


def test_a_polygon_of_10000_vertices_is_checked_and_cut_in_seconds():
    """Checking that no two edges cross was every pair (10,000 vertices: 50
    million pairs, minutes); a scan-line met every edge in Python."""
    from deadlines import deadline
    from acme_classic.model import build_world
    points = _outline(10_000)
    with deadline(10, "a 10,000-vertex polygon"):
        world = build_world(parse(_polygon_text(points)), {})
        crossed = list(points)
        crossed[7000], crossed[7001] = crossed[7001], crossed[7000]       # two edges now cross
        with pytest.raises(SceneError) as caught:
            parse(_polygon_text(crossed))
    assert "edges 7000-7001 and 7002-7003 cross" in caught.value.message     # the first pair, numbered from 1
    assert caught.value.line == 2 + 6 + 6999
    area = (world.objects.head.grid.cell != UNDEFINED).sum() * world.objects.head.spacing ** 2
    assert area == pytest.approx(math.pi * 40 ** 2, rel=0.05)


def test_polygon_crossings_and_the_crossing_test_agree_with_one_edge_at_a_time():
    """The vectorised scan-line crossings and crossing test against the loop
    they replaced (heapq's habit: the plain version is the reference)."""
    import random
    from acme_classic.shapes import polygon

    def crossings_loop(vertices, axis, s):
        out = []
        for p, q in zip(vertices, vertices[1:] + vertices[:1]):
            a, b = p[1 - axis], q[1 - axis]
            if a != b and min(a, b) <= s < max(a, b):
                out.append(p[axis] + (s - a) / (b - a) * (q[axis] - p[axis]))
        return sorted(out)

    def first_pair_loop(points):
        n = len(points)
        for i in range(n):
            for j in range(i + 2, n):
                if not (i == 0 and j == n - 1):
                    hit = polygon._segments_meet(points[i], points[(i + 1) % n], points[j], points[(j + 1) % n])
                    if hit is not None:
                        return i, j, hit
        return None

    rng = random.Random(7)
    for _ in range(400):
        points = [(float(rng.randint(0, 4)), float(rng.randint(0, 4))) if rng.random() < 0.5 else
                  (rng.uniform(0, 4), rng.uniform(0, 4)) for _ in range(rng.randint(3, 9))]
        assert polygon.crossing_edges(points) == first_pair_loop(points), points
        shape = polygon.Outline(points)
        for axis in (0, 1):
            s = float(rng.randint(0, 4)) if rng.random() < 0.5 else rng.uniform(0, 4)
            assert polygon.crossings(shape, axis, [s]) == crossings_loop(points, axis, s)
