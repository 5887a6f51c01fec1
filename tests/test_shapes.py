"""shapes/ (ch. 2, Table I types 3-5): meshes from edge lists and face lists."""

import pytest

from acme_classic.cli import sim_main
from acme_classic.creation import UNDEFINED, make_grid

from helpers import parse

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


def volume(text):
    grid = make_grid(parse(text).objects[0])
    return (grid.cell != UNDEFINED).sum() * grid.spacing ** 3


@pytest.mark.parametrize("verts,key,items,exact", [
    (CUBE_VERTS, "face", CUBE_FACES, 1000.0),
    (OCTA_VERTS, "edge", OCTA_EDGES, 4 / 3 * A ** 3),
], ids=["face-list cube", "edge-list octahedron"])
def test_mesh_volume_converges(verts, key, items, exact):
    errors = [abs(volume(mesh_text(verts, key, items, cells)) / exact - 1) for cells in (8, 16, 32)]
    assert errors[0] > errors[1] > errors[2], errors
    assert errors[2] < 0.12, errors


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


@pytest.mark.parametrize("name,text,line,words", BAD_MESHES, ids=[b[0] for b in BAD_MESHES])
def test_malformed_mesh_is_a_file_line_error(tmp_path, capsys, name, text, line, words):
    path = tmp_path / "scene.dat"
    path.write_text(text)
    rc = sim_main([str(path), "-o", str(tmp_path / "o"), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and err.startswith(f"{path}:{line}: ") and words in err, err
    assert len(err.splitlines()) == 1
