"""outputs.py: nothing a user has is lost.  No command writes over one of a
run's own files, replaces a FIFO, a device, a symlink or a folder with a
file of its own, writes frames among a user's files, removes with
``--force`` what it did not write, or resumes a run whose frames are
missing; ``Simulation.run`` keeps the same rules as ``acme-sim``."""

import os
import shutil
import stat

import pytest

from acme_classic import outputs
from acme_classic.commands.frame_tools import animate_main, export_main
from acme_classic.commands.sim import main as sim_main
from acme_classic.frames import list_frames

from helpers import circle, parse, scene_text

TWO = scene_text([circle("left", (14, 20), 4, (2, 0), cells=6), circle("right", (26, 20), 4, (-2, 0), cells=6)],
                 frames=3, frame_time=0.2)


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """One finished 3-frame run, copied by ``fresh`` for each test."""
    base = tmp_path_factory.mktemp("made")
    (base / "scene.dat").write_text(TWO)
    assert sim_main([str(base / "scene.dat"), "-o", str(base / "run"), "--quiet"]) == 0
    return base


@pytest.fixture()
def fresh(made, tmp_path):
    shutil.copy(made / "scene.dat", tmp_path / "scene.dat")
    shutil.copytree(made / "run", tmp_path / "run", symlinks=True)
    return tmp_path


def contents(folder):
    return {n: (folder / n).read_bytes() for n in sorted(os.listdir(folder)) if (folder / n).is_file()}


def one_line(capsys):
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    return err


# -- an output that names one of a run's own files --------------------------------------

SPELLINGS = {
    "relative": lambda d: "run/frame0001.txt",
    "absolute": lambda d: str(d / "run" / "frame0001.txt"),
    "dotted": lambda d: "./run/../run/./frame0001.txt",
    "symlinked folder": lambda d: (os.symlink(d / "run", d / "link"), "link/frame0001.txt")[1],
    "symlink to it": lambda d: (os.symlink(d / "run" / "frame0001.txt", d / "out.gif"), "out.gif")[1],
    "checkpoint": lambda d: "run/checkpoint.npz",
    "stats": lambda d: "run/stats.csv",
    "pieces": lambda d: "run/pieces.csv",
    "a later frame": lambda d: "run/frame0007.txt",
    "a temporary": lambda d: "run/.frame0001.txt.tmp",
}


@pytest.mark.parametrize("spelling", list(SPELLINGS))
@pytest.mark.parametrize("tool", ["animate", "export xyz", "export vtk"])
def test_an_output_that_names_a_run_file_is_refused_and_the_run_resumes_whole(fresh, capsys, monkeypatch, tool,
                                                                              spelling):
    monkeypatch.chdir(fresh)
    target = SPELLINGS[spelling](fresh)
    before = contents(fresh / "run")
    if tool == "animate":
        code = animate_main(["run", "-o", target, "--quiet"])
    else:
        code = export_main(["run", "-o", target, "--quiet", "--format", tool.split()[1]])
    assert code == 2
    line = one_line(capsys)
    assert "run's own" in line, line
    assert contents(fresh / "run") == before
    assert sim_main(["scene.dat", "-o", "run", "--quiet", "--resume"]) == 0


def test_png_through_a_symlink_onto_a_frame_is_refused(fresh, capsys):
    run = fresh / "run"
    os.symlink(run / "frame0002.txt", run / "frame0000.png")
    before = (run / "frame0002.txt").read_bytes()
    assert animate_main([str(run), "--png", "--quiet"]) == 2
    assert "run's own" in one_line(capsys)
    assert (run / "frame0002.txt").read_bytes() == before and os.path.islink(run / "frame0000.png")


# -- the node at the path: FIFO, device, symlink, folder --------------------------------

@pytest.mark.parametrize("tool", ["animate", "export"])
def test_a_fifo_is_refused_without_hanging_and_stays_a_fifo(fresh, capsys, tool):
    fifo = fresh / "pipe"
    os.mkfifo(fifo)
    main = animate_main if tool == "animate" else export_main
    assert main([str(fresh / "run"), "-o", str(fifo), "--quiet"]) == 2
    assert "FIFO" in one_line(capsys)
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert not [n for n in os.listdir(fresh) if n.endswith(".tmp")]


def test_a_device_is_refused_and_stays_a_device(fresh, capsys):
    dev = fresh / "null"
    try:
        os.mknod(dev, stat.S_IFCHR | 0o666, os.makedev(1, 3))      # a /dev/null of our own
    except (PermissionError, OSError):
        pytest.skip("creating a device node needs root")
    assert export_main([str(fresh / "run"), "-o", str(dev), "--quiet"]) == 2
    assert "device" in one_line(capsys)
    assert stat.S_ISCHR(os.lstat(dev).st_mode)


def test_a_symlink_is_followed_to_its_file_and_stays_a_symlink(fresh, capsys):
    (fresh / "real").mkdir()
    real = fresh / "real" / "x.xyz"
    real.write_text("old\n")
    link = fresh / "out.xyz"
    os.symlink(real, link)
    assert export_main([str(fresh / "run"), "-o", str(link), "--quiet"]) == 0
    assert os.path.islink(link) and os.readlink(link) == str(real)
    assert real.read_text().splitlines()[1].startswith("Lattice=")          # the export, in the link's target
    dangling = fresh / "new.gif"
    os.symlink(fresh / "real" / "made.gif", dangling)
    assert animate_main([str(fresh / "run"), "-o", str(dangling), "--quiet"]) == 0
    assert os.path.islink(dangling) and (fresh / "real" / "made.gif").read_bytes()[:4] == b"GIF8"
    assert not [n for n in os.listdir(fresh / "real") if n.endswith(".tmp")]


def test_atomic_refuses_a_folder_and_a_planted_temporary(tmp_path):
    (tmp_path / "dir").mkdir()
    with pytest.raises(outputs.OutputError, match="folder"):
        with outputs.atomic(str(tmp_path / "dir")) as handle:
            handle.write("x")
    assert (tmp_path / "dir").is_dir()
    os.mkfifo(tmp_path / ".f.txt.tmp")                   # a FIFO where the temporary goes: never opened blocking
    with pytest.raises(outputs.OutputError):
        with outputs.atomic(str(tmp_path / "f.txt")) as handle:
            handle.write("x")
    assert stat.S_ISFIFO(os.lstat(tmp_path / ".f.txt.tmp").st_mode) and not (tmp_path / "f.txt").exists()


# -- resume with frames missing ----------------------------------------------------------

def test_resume_with_a_frame_missing_is_refused_naming_it(fresh, capsys):
    run = fresh / "run"
    (run / "frame0001.txt").unlink()
    before = contents(run)
    assert sim_main([str(fresh / "scene.dat"), "-o", str(run), "--quiet", "--resume"]) == 2
    line = one_line(capsys)
    assert "frame0001.txt" in line and "missing" in line, line
    assert contents(run) == before


def test_resume_with_a_frame_that_is_not_a_frame_is_refused(fresh, capsys):
    run = fresh / "run"
    (run / "frame0001.txt").write_text("3\nnot a frame\n")
    assert sim_main([str(fresh / "scene.dat"), "-o", str(run), "--quiet", "--resume"]) == 2
    assert "frame0001.txt" in one_line(capsys)


# -- output folders ----------------------------------------------------------------------

def test_a_folder_of_other_files_is_refused_even_with_force(fresh, capsys):
    mine = fresh / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("mine")
    for flags in ([], ["--force"]):
        assert sim_main([str(fresh / "scene.dat"), "-o", str(mine), "--quiet", *flags]) == 2
        assert "not an ACME run" in one_line(capsys)
        assert sorted(os.listdir(mine)) == ["thesis.tex"]


def test_a_stray_stats_csv_is_not_a_run_and_force_leaves_it(fresh, capsys):
    mine = fresh / "mine"
    mine.mkdir()
    (mine / "stats.csv").write_text("subject,score\nann,3\n")
    for flags in ([], ["--force"]):
        assert sim_main([str(fresh / "scene.dat"), "-o", str(mine), "--quiet", *flags]) == 2
        line = one_line(capsys)
        assert "0 frame file" not in line and "not an ACME run" in line, line
        assert (mine / "stats.csv").read_text() == "subject,score\nann,3\n" and os.listdir(mine) == ["stats.csv"]


def test_force_removes_only_what_acme_wrote(fresh, capsys):
    run = fresh / "run"
    (run / "notes.txt").write_text("mine")
    (run / "pieces.csv").write_text("my own table\n")            # a run's name, not ACME's content
    assert sim_main([str(fresh / "scene.dat"), "-o", str(run), "--quiet", "--force"]) == 2
    line = one_line(capsys)
    assert "pieces.csv" in line and "did not write" in line, line
    assert (run / "pieces.csv").read_text() == "my own table\n" and len(list_frames(str(run))) == 3
    (run / "pieces.csv").unlink()
    assert sim_main([str(fresh / "scene.dat"), "-o", str(run), "--quiet", "--force"]) == 0
    assert (run / "notes.txt").read_text() == "mine"


def test_the_scene_hidden_files_and_subfolders_do_not_make_a_folder_someone_elses(tmp_path):
    """The editor runs ``frames/edit/NAME/scene.dat -o frames/edit/NAME --force``,
    and leaves ``frames/edit/`` in the default output folder ``frames/``."""
    folder = tmp_path / "edit"
    folder.mkdir()
    (folder / "scene.dat").write_text(TWO)
    (folder / ".DS_Store").write_text("")
    (folder / "edit" / "old").mkdir(parents=True)
    assert sim_main([str(folder / "scene.dat"), "-o", str(folder), "--quiet", "--force"]) == 0
    assert sim_main([str(folder / "scene.dat"), "-o", str(folder), "--quiet", "--force"]) == 0
    assert len(list_frames(str(folder))) == 3 and (folder / "scene.dat").read_text() == TWO


def test_an_output_folder_that_cannot_be_made_does_not_claim_frames(fresh, capsys):
    (fresh / "file").write_text("x")
    assert sim_main([str(fresh / "scene.dat"), "-o", str(fresh / "file" / "sub"), "--quiet"]) == 2
    line = one_line(capsys)
    assert "so far" not in line and "whole" not in line and "nothing was written" in line, line


def test_simulation_run_keeps_the_rules_of_acme_sim(fresh):
    from acme_classic.simulation import Simulation
    run = fresh / "run"
    before = contents(run)
    with pytest.raises(outputs.OutputError, match="already holds 3 frame"):
        Simulation(parse(TWO), frames=2).run(str(run))
    assert contents(run) == before
    Simulation(parse(TWO), frames=2).run(str(run), force=True)
    assert [os.path.basename(p) for p in list_frames(str(run))] == ["frame0000.txt", "frame0001.txt"]
    (fresh / "mine").mkdir()
    (fresh / "mine" / "a.txt").write_text("mine")
    with pytest.raises(outputs.OutputError, match="not an ACME run"):
        Simulation(parse(TWO), frames=2).run(str(fresh / "mine"), force=True)
    assert os.listdir(fresh / "mine") == ["a.txt"]


def test_resume_never_writes_through_a_file_it_did_not_make(fresh, capsys, monkeypatch):
    """A run stopped after frame 1, and a symlink planted where frame 2 goes:
    resuming would write the frame into the user's file."""
    from acme_classic.simulation import Simulation
    real = Simulation.advance_frame

    def stop_at_2(self, number):
        if number == 2:
            raise KeyboardInterrupt
        return real(self, number)
    monkeypatch.setattr(Simulation, "advance_frame", stop_at_2)
    out = fresh / "stopped"
    assert sim_main([str(fresh / "scene.dat"), "-o", str(out), "--quiet"]) == 130
    monkeypatch.undo()
    capsys.readouterr()
    (fresh / "mine.txt").write_text("mine")
    os.symlink(fresh / "mine.txt", out / "frame0002.txt")
    assert sim_main([str(fresh / "scene.dat"), "-o", str(out), "--quiet", "--resume"]) == 2
    assert "frame0002.txt" in one_line(capsys)
    assert (fresh / "mine.txt").read_text() == "mine"
    (out / "frame0002.txt").unlink()
    assert sim_main([str(fresh / "scene.dat"), "-o", str(out), "--quiet", "--resume"]) == 0
    assert contents(out)["frame0002.txt"] == contents(fresh / "run")["frame0002.txt"]


# -- run.json ----------------------------------------------------------------------------

def test_run_json_says_what_made_the_run_and_is_the_runs_own_file(fresh, capsys):
    """acme-sim writes run.json (the version, the settings and methods, the
    grids, the date, the machine); no tool writes over it, --force replaces
    it, a stray one is not ACME's, and a resumed run adds a line to it."""
    import json
    from acme_classic import __version__, runinfo
    run = fresh / "run"
    info = json.loads((run / "run.json").read_text())
    assert info["acme_run"] == 1 and info["acme_classic"] == __version__
    assert info["settings"]["methods"]["contact"] == "all" and info["settings"]["frames"] == 3
    assert info["objects"]["left"] == {"cells": 6, "spacing": pytest.approx(8 / 6), "auto": False}
    assert info["machine"]["cores"] == os.cpu_count() and "numba" in info["machine"]
    assert info["started"].endswith("+00:00") and info["scene"].endswith("scene.dat")
    assert outputs.kind_of("run.json") == "run" and outputs.written_by_acme(str(run / "run.json"))
    for tool in (["-o", str(run / "run.json")], ["-o", str(run / "run.json"), "--format", "vtk"]):
        assert export_main([str(run), "--quiet", *tool]) == 2
        assert "run's own" in one_line(capsys)
    assert runinfo.read(str(run)) == info
    assert sim_main([str(fresh / "scene.dat"), "-o", str(run), "--quiet", "--resume"]) == 0
    resumed = runinfo.read(str(run))
    assert resumed["started"] == info["started"] and [r["frame"] for r in resumed["resumed"]] == [2]
    (run / "run.json").write_text('{"mine": 1}\n')                   # a run's name, not ACME's content
    assert sim_main([str(fresh / "scene.dat"), "-o", str(run), "--quiet", "--force"]) == 2
    assert "run.json" in one_line(capsys) and (run / "run.json").read_text() == '{"mine": 1}\n'
    (run / "run.json").unlink()
    assert sim_main([str(fresh / "scene.dat"), "-o", str(run), "--quiet", "--force"]) == 0
    assert runinfo.read(str(run))["acme_classic"] == __version__
    alone = fresh / "alone"
    alone.mkdir()
    (alone / "run.json").write_text('{"mine": 1}\n')
    assert sim_main([str(fresh / "scene.dat"), "-o", str(alone), "--quiet", "--force"]) == 2
    assert "not an ACME run" in one_line(capsys) and os.listdir(alone) == ["run.json"]
