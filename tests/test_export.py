"""acme-export (acme_classic/export.py): the frames read back by code nobody
here wrote, ASE's extended-XYZ reader and VTK's own XML PolyData reader (the
library ParaView is built on), both test-only extras (``pip install -e .[test]``)."""

import os
import xml.etree.ElementTree as ET

import ase.io
import numpy as np
import pytest
import vtk
from vtk.util.numpy_support import vtk_to_numpy

from acme_classic.commands.sim import main as sim_main
from acme_classic.commands.frame_tools import export_main
from acme_classic.export import CLASS_NAME
from acme_classic.frames import list_frames, read_frame

from helpers import circle, scene_text
from test_engines import sphere

SPHERES = scene_text([sphere("a", (14, 20, 20), (6, 0, 0), cells=6, fracture=0.02),
                      sphere("b", (26, 20.5, 20), (-6, 0, 0), cells=6)], dim=3, frames=5, frame_time=0.25)
CIRCLES = scene_text([circle("a", (14, 20), 4, (3, 0), cells=8), circle("b", (26, 20), 4, (-3, 0), cells=8)],
                     frames=4, frame_time=0.3)


@pytest.fixture(scope="module")
def run3d(tmp_path_factory):
    """A small 3D run that collides and cracks, frames with --frame-data full."""
    root = tmp_path_factory.mktemp("export3d")
    (root / "s.dat").write_text(SPHERES)
    assert sim_main([str(root / "s.dat"), "-o", str(root / "f"), "--quiet", "--frame-data", "full"]) == 0
    return root / "f"


def frames_of(folder):
    return [read_frame(p) for p in list_frames(str(folder))]


def flat(frame):
    pos = np.concatenate([p for _, _, p in frame.objects])
    names = [name for name, _, p in frame.objects for _ in range(len(p))]
    piece = [i for i, (_, _, p) in enumerate(frame.objects) for _ in range(len(p))]
    color = np.concatenate([np.tile(rgb, (len(p), 1)) for _, rgb, p in frame.objects])
    return pos, names, piece, color


def test_ase_reads_every_frame_particle_and_property(run3d, capsys):
    assert export_main([str(run3d), "--quiet"]) == 0
    assert "5 frames" in capsys.readouterr().out
    atoms = ase.io.read(str(run3d / "export.xyz"), ":")
    frames = frames_of(run3d)
    assert len(atoms) == len(frames) == 5
    assert max(len(f.objects) for f in frames) > 2                 # the run cracked: pieces are objects
    for a, f in zip(atoms, frames):
        pos, names, piece, color = flat(f)
        assert len(a) == len(pos)
        assert np.abs(a.positions - pos).max() < 1e-9
        assert list(a.arrays["object"]) == names
        assert list(a.arrays["piece"]) == piece
        assert np.abs(a.arrays["color"] - color / 255.0).max() < 1e-6
        assert np.abs(a.arrays["velo"] - np.concatenate(f.velocities)).max() < 1e-9
        assert list(a.arrays["class"]) == [CLASS_NAME[c] for c in np.concatenate(f.classes)]
        assert a.info["Time"] == pytest.approx(f.time, abs=1e-12) and a.info["Step"] == f.step
        assert a.info["Frame"] == f.number
        assert np.allclose(a.cell.lengths(), [40, 40, 40]) and not a.pbc.any()


def test_vtk_reads_every_vtp_and_the_pvd_collection(run3d):
    out = run3d / "spheres.pvd"
    assert export_main([str(run3d), "--format", "vtk", "-o", str(out), "--quiet"]) == 0
    frames = frames_of(run3d)
    sets = ET.parse(out).getroot().find("Collection").findall("DataSet")
    assert len(sets) == len(frames)
    for entry, f in zip(sets, frames):
        assert float(entry.get("timestep")) == pytest.approx(f.time, abs=1e-12)
        reader = vtk.vtkXMLPolyDataReader()
        reader.SetFileName(str(run3d / entry.get("file")))
        reader.Update()
        data = reader.GetOutput()
        pos, names, piece, color = flat(f)
        assert data.GetNumberOfPoints() == len(pos) and data.GetNumberOfVerts() == len(pos)
        assert np.abs(vtk_to_numpy(data.GetPoints().GetData()) - pos).max() < 1e-9
        point = data.GetPointData()
        assert list(vtk_to_numpy(point.GetArray("piece"))) == piece
        assert (vtk_to_numpy(point.GetArray("color")) == color).all()
        assert np.abs(vtk_to_numpy(point.GetArray("velocity")) - np.concatenate(f.velocities)).max() < 1e-9
        assert (vtk_to_numpy(point.GetArray("class")) == np.concatenate(f.classes)).all()
        field = data.GetFieldData()
        assert field.GetArray("TimeValue").GetValue(0) == pytest.approx(f.time, abs=1e-12)
        objects = field.GetAbstractArray("object_names")
        assert [objects.GetValue(i) for i in range(objects.GetNumberOfTuples())] == [n for n, _, _ in f.objects]


def test_plain_2d_frames_export_positions_names_and_colours(tmp_path, capsys):
    (tmp_path / "c.dat").write_text(CIRCLES)
    assert sim_main([str(tmp_path / "c.dat"), "-o", str(tmp_path / "f"), "--quiet"]) == 0
    assert export_main([str(tmp_path / "f"), "-o", str(tmp_path / "c.xyz"), "--frames", "1:2", "--quiet"]) == 0
    assert "no --frame-data full" in capsys.readouterr().out
    atoms = ase.io.read(str(tmp_path / "c.xyz"), ":")
    frames = frames_of(tmp_path / "f")[1:3]
    assert [a.info["Frame"] for a in atoms] == [1, 2]
    for a, f in zip(atoms, frames):
        pos, names, _, _ = flat(f)
        assert np.abs(a.positions[:, :2] - pos).max() < 1e-9 and not a.positions[:, 2].any()   # z = 0
        assert list(a.arrays["object"]) == names
        assert "velo" not in a.arrays and "class" not in a.arrays
    assert export_main([str(tmp_path / "f"), "--format", "vtk", "--quiet"]) == 0
    reader = vtk.vtkXMLPolyDataReader()
    reader.SetFileName(str(tmp_path / "f" / "export" / "frame0003.vtp"))
    reader.Update()
    assert reader.GetOutput().GetNumberOfPoints() == sum(len(p) for _, _, p in frames_of(tmp_path / "f")[3].objects)
    assert reader.GetOutput().GetPointData().GetArray("velocity") is None


def test_a_malformed_frame_is_exit_2_with_file_and_line_and_nothing_written(run3d, tmp_path, capsys):
    bad = tmp_path / "bad"
    bad.mkdir()
    for path in list_frames(str(run3d)):
        (bad / os.path.basename(path)).write_text(open(path).read())
    lines = (bad / "frame0002.txt").read_text().split("\n")
    lines[9] = "1.0 oops 2.0 # 0 0 0 1"
    (bad / "frame0002.txt").write_text("\n".join(lines))
    for fmt in ("xyz", "vtk"):
        assert export_main([str(bad), "--format", fmt, "--quiet"]) == 2
        err = capsys.readouterr().err
        assert "frame0002.txt:10" in err and "Traceback" not in err
        assert sorted(os.listdir(bad)) == sorted(os.path.basename(p) for p in list_frames(str(run3d)))


def test_empty_and_missing_folders_and_bad_ranges_are_exit_2(run3d, tmp_path, capsys):
    assert export_main([str(tmp_path)]) == 2
    assert "no frame files" in capsys.readouterr().err
    assert export_main([str(tmp_path / "nope")]) == 2
    assert "no such folder" in capsys.readouterr().err
    assert export_main([str(run3d), "--frames", "7:9", "-o", str(tmp_path / "x.xyz")]) == 2
    assert "selects none of the 5 frames" in capsys.readouterr().err
    assert export_main([str(run3d), "--frames", "3:1", "-o", str(tmp_path / "x.xyz")]) == 2
    assert "before the first" in capsys.readouterr().err
    assert not os.path.exists(tmp_path / "x.xyz")


def test_the_export_carries_each_particles_id_and_a_radius_of_half_its_spacing(tmp_path, capsys):
    """OVITO's and ASE's trackers follow a particle by ``id``: in plain frames
    an unbroken object's ids are frame 0's order; ``radius`` is half the
    object's lattice spacing (cells 8 on a circle of radius 4: l = 1)."""
    (tmp_path / "c.dat").write_text(CIRCLES)
    assert sim_main([str(tmp_path / "c.dat"), "-o", str(tmp_path / "f"), "--quiet"]) == 0
    assert export_main([str(tmp_path / "f"), "-o", str(tmp_path / "c.xyz"), "--quiet"]) == 0
    assert "id -1" not in capsys.readouterr().out
    atoms = ase.io.read(str(tmp_path / "c.xyz"), ":")
    n = len(atoms[0])
    for a in atoms:
        assert list(a.arrays["id"]) == list(range(n))
        assert np.allclose(a.arrays["radius"], 0.5)
    assert export_main([str(tmp_path / "f"), "--format", "vtk", "--quiet"]) == 0
    reader = vtk.vtkXMLPolyDataReader()
    reader.SetFileName(str(tmp_path / "f" / "export" / "frame0002.vtp"))
    reader.Update()
    point = reader.GetOutput().GetPointData()
    assert list(vtk_to_numpy(point.GetArray("id"))) == list(range(n))
    assert np.allclose(vtk_to_numpy(point.GetArray("radius")), 0.5)


def test_a_piece_keeps_its_particles_ids_and_its_objects_radius_in_the_export(tmp_path, capsys):
    """Full frames carry each particle's id: a piece's particles keep theirs
    (and their scene object's spacing); in plain frames a piece's are -1,
    and the summary says in how many frames."""
    from acme_classic.frames import write_frame
    lattice = np.array([[x, y] for x in (0.0, 0.5, 1.0) for y in (0.0, 0.5)])
    zeros, cls = np.zeros((6, 2)), np.full(6, 1)
    frames = [[("a", (9, 9, 9), lattice, zeros, cls, np.arange(6)), ("b", (1, 1, 1), lattice[:1] + 5, zeros[:1],
                                                                       cls[:1], [6])],
              [("b", (1, 1, 1), lattice[:1] + 5, zeros[:1], cls[:1], [6]),
               ("a.1", (9, 9, 9), lattice[[1, 3, 5]] + 1, zeros[:3], cls[:3], [1, 3, 5]),
               ("a.2", (9, 9, 9), lattice[[0, 2, 4]] - 1, zeros[:3], cls[:3], [0, 2, 4])]]
    for full, name in ((True, "full"), (False, "plain")):
        folder = tmp_path / name
        folder.mkdir()
        for k, objects in enumerate(frames):
            write_frame(str(folder / f"frame000{k}.txt"), k, k, float(k), (-9, -9), (9, 9),
                        objects if full else [o[:3] for o in objects], full=full)
        assert export_main([str(folder), "--quiet"]) == 0
        said = capsys.readouterr().out
        atoms = ase.io.read(str(folder / "export.xyz"), ":")
        assert list(atoms[0].arrays["id"]) == list(range(7))
        assert list(atoms[1].arrays["id"]) == ([6, 1, 3, 5, 0, 2, 4] if full else [6, -1, -1, -1, -1, -1, -1])
        assert np.allclose(atoms[1].arrays["radius"], 0.25)         # a's l = 0.5; b, one particle: d_t = 0.5
        assert ("id -1 for the pieces' particles in 1 frame " in said) == (not full)
