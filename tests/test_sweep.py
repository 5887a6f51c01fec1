"""acme-sweep (``sweep``) and the measures its rows hold (``measures``).

Every sweep here is a handful of small 2D runs (two circles of a few hundred
particles, a few frames) on a cluster of 2 local workers.  Held to: a sweep
gives the same frames, stats and row values as the same runs made one by one
with acme-sim; a worker killed mid-run loses no run and writes none twice; a
failing variant is a row with its exit status; a rerun keeps what finished
and never mistakes a folder made from something else for a finished run.
"""

import csv
import filecmp
import os
import signal
import threading
import time

import numpy as np
import pytest

distributed = pytest.importorskip("distributed",
                                  reason="acme-sweep needs Dask distributed: pip install -e '.[cluster]'")

from acme_classic import __version__, runinfo                      # noqa: E402
from acme_classic.commands import measures, sweep, variants      # noqa: E402
from acme_classic.commands.sim import main as sim_main                   # noqa: E402
from acme_classic.frames import frame_name, list_frames, read_stats, write_frame   # noqa: E402

PAIR = """\
# two circles head on (test_sweep)
extents 0 0 40 24
frames {frames}
frame_time {frame_time}
object left
  type circle
  velocity 2 0
  color 200 50 50
  mass 1
  youngs 300
  restitution 0.8
  cells {cells}            # the grid
  center 12 12
  radius 6
end
object right
  type circle
  velocity -2 0
  color 50 50 200
  mass 1
  youngs 300
  restitution 0.8
  cells {right_cells}
  center {right_center}
  radius 6
end
"""


def pair(tmp_path, frames=21, frame_time=0.05, cells=10, right_cells=10, right_center="27 12"):
    path = tmp_path / "pair.dat"
    path.write_text(PAIR.format(frames=frames, frame_time=frame_time, cells=cells, right_cells=right_cells,
                                right_center=right_center))
    return str(path)


def rows(folder):
    with open(os.path.join(folder, "sweep.csv"), newline="") as handle:
        return list(csv.DictReader(handle))


@pytest.fixture(scope="module")
def cluster():
    """A cluster of 2 single-threaded workers on loopback that the tests can also talk to."""
    import dask
    with dask.config.set({"distributed.scheduler.allowed-failures": 4}):
        with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                      dashboard_address="127.0.0.1:0", silence_logs=50) as local:
            with distributed.Client(local) as client:
                yield local.scheduler_address, client


# -- measures ---------------------------------------------------------------------------

def test_measures_of_a_made_up_bounce(tmp_path):
    """Two bodies closing at 2 and parting at 1 (e = 0.5), body ``a`` broken in two pieces
    on the way out; a stats.csv without the ``dropped`` column."""
    lattice = np.array([[x, y] for x in (0.0, 0.5) for y in (0.0, 0.5)])
    times = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
    pairs = [0, 0, 3, 0, 0, 0]
    xa = [0.0, 1.0, 1.9, 1.5, 1.0, 0.5]                         # a: +1, then -0.5 after the contact
    xb = [4.0, 3.0, 2.5, 2.5, 3.0, 3.5]                         # b: -1, then +0.5
    header = "frame,step,time,dt,kinetic,potential,momentum_x,momentum_y,momentum_z,objects,particles,springs," \
             "broken,dented,colliding_pairs,affected,sleeping"
    lines = [header]
    for k, t in enumerate(times):
        a = lattice + [xa[k], 0.0]
        objects = [("a", (1, 2, 3), a)] if k < 3 else [("a.1", (1, 2, 3), a[:2]), ("a.2", (1, 2, 3), a[2:])]
        write_frame(str(tmp_path / frame_name(k, 6)), k, k, t, (-5, -5), (10, 10),
                    objects + [("b", (3, 2, 1), lattice + [xb[k], 0.0])])
        lines.append(f"{k},{k},{t},1,{4 - k * 0.1},{k * 0.05},0,0,0,{len(objects) + 1},8,8,{k // 3},0,{pairs[k]},0,0")
    (tmp_path / "stats.csv").write_text("\n".join(lines) + "\n")
    got = measures.measure_run(str(tmp_path))
    assert got["restitution"] == pytest.approx(0.5, rel=1e-9)
    assert got["contact_time"] == pytest.approx(1.0)           # 1.5 (between frames 1 and 2) to 2.5
    assert got["closest_length"] == pytest.approx(0.1) and got["closest_spacings"] == pytest.approx(0.2)
    assert (got["broken"], got["pieces"], got["frames"], got["particles"]) == (1, 3, 6, 8)
    assert got["energy_start"] == 4.0 and got["energy_end"] == pytest.approx(3.5 + 0.25)
    assert measures.body_of("a.2") == "a"


def test_measures_that_do_not_apply_are_empty(tmp_path):
    path = pair(tmp_path, frames=3, frame_time=0.1)
    assert sim_main([path, "-o", str(tmp_path / "run"), "--quiet"]) == 0
    got = measures.measure_run(str(tmp_path / "run"))              # the circles have not met by t = 0.2
    assert got["restitution"] is None and got["contact_time"] is None
    assert got["closest_spacings"] > 1 and got["steps"] > 0


# -- bad input --------------------------------------------------------------------------

@pytest.mark.parametrize("vary, said", [
    (["lft.cells=8"], "no object 'lft'"),
    (["left.colr=8"], "'colr' is not an attribute of 'left'"),
    (["left.restitution=0.5,1.7"], "with left.restitution=1.7:11: restitution must be in (0, 1]"),
    (["contact=all,some"], "contact=some: contact is peripheral or all"),
    (["left.cells"], "expected KEY=V1,V2"),
    (["nonsense=1"], "not a global directive"),
])
def test_a_bad_vary_is_exit_2_before_anything_runs(tmp_path, capsys, vary, said):
    argv = [pair(tmp_path)] + [w for v in vary for w in ("--vary", v)] + ["-o", str(tmp_path / "out")]
    assert sweep.main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("acme-sweep: ") and said in err and err.count("\n") == 1
    assert not (tmp_path / "out").exists()


def test_no_vary_is_exit_2_and_runs_nothing(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(sweep, "connect", _no_cluster)
    assert sweep.main([pair(tmp_path), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("acme-sweep: no --vary") and err.count("\n") == 1
    assert not (tmp_path / "out").exists()


def _no_cluster(*args, **kwargs):
    raise AssertionError("a cluster was started for a sweep that is bad input")


@pytest.mark.parametrize("flags, said", [
    (["--flags", "--resume"], "--flags: --resume"),             # a flag as the value, without '='
    (["--flags=--resume --engine linked"], "--flags: --resume"),
    (["--flags", "--force"], "--flags: --force"),
    (["--flags", "--plan"], "--flags: --plan"),
    (["--flags", "-o elsewhere"], "--flags: -o"),
    (["--flags", "--output=elsewhere"], "--flags: -o"),
    (["--flags", "--frames"], "--flags: acme-sim: --frames"),   # acme-sim's own complaint, one line
])
def test_flags_that_make_no_sense_in_a_sweep_are_exit_2_before_any_cluster(tmp_path, capsys, monkeypatch, flags,
                                                                          said):
    monkeypatch.setattr(sweep, "connect", _no_cluster)
    argv = [pair(tmp_path), "--vary", "frames=2,3", *flags, "-o", str(tmp_path / "out")]
    assert sweep.main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("acme-sweep: " + said) and err.count("\n") == 1, err
    assert not (tmp_path / "out").exists()


def test_a_refused_flag_says_one_line_and_leaks_nothing(tmp_path):
    """The command itself: one line on stderr, no traceback, no warning of a
    leaked semaphore at exit (no cluster was started to leak one)."""
    import subprocess
    import sys
    main = "import sys; from acme_classic.commands.sweep import main; sys.exit(main())"
    done = subprocess.run([sys.executable, "-c", main, pair(tmp_path), "--vary", "frames=2,3", "--flags", "--resume",
                           "-o", str(tmp_path / "out")], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr == f"acme-sweep: --flags: {variants.REFUSED['resume']}\n"


def test_a_varied_column_and_a_measured_column_of_one_name_are_two_columns(tmp_path):
    """``--vary frames=...``: the value asked for and the frames the run
    stored are different things (a run that goes unstable stores fewer)."""
    runs = sweep.plan(pair(tmp_path), ["frames=3,5", "left.cells=8"])
    folder = sweep.Folder(str(tmp_path / "out"), runs)
    assert len(set(folder.columns)) == len(folder.columns)
    assert folder.columns[:3] == ["run", "frames_varied", "left.cells"]
    row = folder.row(runs[1], {"status": 3, "message": "unstable", "wall_s": 0.5, "measures": {"frames": 2}})
    assert (row["frames_varied"], row["frames"], row["left.cells"], row["status"]) == ("5", "2", "8", "3")


def test_a_varied_vector_is_a_number_column_per_component_beside_its_text(tmp_path):
    runs = sweep.plan(pair(tmp_path), ["left.velocity=2 0,3 0.5", "left.cells=8", "right.cells=8,10"])
    folder = sweep.Folder(str(tmp_path / "out"), runs)
    assert folder.columns[:6] == ["run", "left.velocity", "left.velocity.x", "left.velocity.y", "left.cells",
                                  "right.cells"]
    assert "version" in folder.columns and folder.columns[-6:] == measures.body_columns(["left", "right"])
    row = folder.row(runs[2], {"status": 0, "message": "", "wall_s": 0.5, "version": "9.9", "measures": {}})
    assert (row["left.velocity"], row["left.velocity.x"], row["left.velocity.y"]) == ("3 0.5", "3", "0.5")
    assert row["version"] == "9.9"


def test_a_sweep_run_json_is_acme_sims_with_the_sweeps_keys(tmp_path):
    runs = sweep.plan(pair(tmp_path), ["left.cells=8"])
    folder = sweep.Folder(str(tmp_path / "out"), runs)
    made = runinfo.dumps({"acme_classic": "9.9", "settings": {"frames": 21}})
    folder.write_run(0, {"status": 0, "message": "", "wall_s": 0.5, "measures": {}, "compressed": False,
                         "files": {"run.json": made.encode(), "stats.csv": b"frame,step,time\n"}})
    text = (tmp_path / "out" / runs[0].name / "run.json").read_text()
    record = runinfo.loads(text)
    assert record["acme_classic"] == "9.9" and record["settings"] == {"frames": 21}
    assert record["ident"] == runs[0].ident and record["values"] == {"left.cells": "8"} and record["row"]["run"]
    assert sweep.Folder(str(tmp_path / "out"), runs).kept == 1          # a rerun keeps it


def test_an_output_that_cannot_be_written_is_exit_2_before_any_cluster(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(sweep, "connect", _no_cluster)
    (tmp_path / "file").write_text("")
    assert sweep.main([pair(tmp_path), "--vary", "frames=2,3", "-o", str(tmp_path / "file" / "out")]) == 2
    assert capsys.readouterr().err.startswith(f"acme-sweep: cannot write to {tmp_path / 'file' / 'out'}")


def test_a_missing_scene_is_exit_2(tmp_path, capsys):
    assert sweep.main([str(tmp_path / "none.dat"), "--vary", "frames=2", "-o", str(tmp_path / "out")]) == 2
    assert "cannot read scene file" in capsys.readouterr().err


# -- the sweep against acme-sim, run by run ---------------------------------------------

def test_a_sweep_is_the_same_runs_as_acme_sim_one_by_one(tmp_path, capsys):
    path = pair(tmp_path)
    out = tmp_path / "sweep"
    argv = [path, "--vary", "left.cells=8,10", "--vary", "contact=all,peripheral", "-o", str(out), "--workers", "2"]
    assert sweep.main(argv) == 0
    said = capsys.readouterr()
    assert "4 runs: 4 ok" in said.out
    lines = said.err.splitlines()                   # progress from the start, then a line a run
    assert lines[0] == "acme-sweep: 4 of 4 runs to make; starting a local Dask cluster of 2 workers"
    assert lines[1].startswith("acme-sweep: 4 runs under way on 2 workers; dashboard http://127.0.0.1:")
    assert [line.split("  ")[0] for line in lines[2:]] == [f"acme-sweep: run {k}/4" for k in range(1, 5)]
    assert all(": exit 0  " in line for line in lines[2:])
    table = rows(out)
    assert [(r["left.cells"], r["contact"]) for r in table] == [("8", "all"), ("8", "peripheral"),
                                                               ("10", "all"), ("10", "peripheral")]
    for row in table:
        serial = tmp_path / "serial" / row["run"]
        scene = tmp_path / f"{row['run']}.dat"
        scene.write_text(PAIR.format(frames=21, frame_time=0.05, cells=row["left.cells"], right_cells=10,
                                     right_center="27 12"))
        assert sim_main([str(scene), "-o", str(serial), "--contact", row["contact"]]) == 0
        summary = capsys.readouterr().out                       # "21 frames, S steps, ..., P particles, ..."
        made = out / row["run"]
        names = [os.path.basename(p) for p in list_frames(str(serial))] + ["stats.csv"]
        assert [os.path.basename(p) for p in list_frames(str(made))] == names[:-1]
        match, mismatch, errors = filecmp.cmpfiles(made, serial, names, shallow=False)
        assert not mismatch and not errors, (row["run"], mismatch, errors)
        expected = {key: sweep._cell(value) for key, value in measures.measure_run(str(serial)).items()}
        assert {key: row[key] for key in expected} == expected
        assert row["status"] == "0" and f"{row['steps']} steps" in summary
        assert row["version"] == __version__ and row["left.cells_used"] == row["left.cells"]
        record = runinfo.read(str(made))                 # acme-sim's run.json, the sweep's keys added
        assert record["settings"]["methods"]["contact"] == row["contact"] and record["row"] == row
        assert record["objects"] == runinfo.read(str(serial))["objects"]
        assert f"{row['particles']} particles" in summary
        assert float(row["wall_s"]) > 0


# -- failures, reruns, a worker lost ----------------------------------------------------

def test_a_failing_variant_is_a_row_and_a_rerun_keeps_what_finished(tmp_path, capsys, cluster):
    address, _ = cluster
    path, out = pair(tmp_path, frames=16), str(tmp_path / "sweep")
    argv = [path, "--vary", "classic=no,yes", "--vary", "right.center=27 12,20 12", "-o", out,
            "--scheduler", address, "--quiet"]
    assert sweep.main(argv) == 0
    status = {(r["classic"], r["right.center"]): r for r in rows(out)}
    assert [s["status"] for s in status.values()] == ["0", "2", "3", "2"]
    assert "overlap" in status["no", "20 12"]["message"] and "unstable" in status["yes", "27 12"]["message"]
    assert len(list_frames(os.path.join(out, status["yes", "27 12"]["run"]))) > 0     # its frames so far stay
    before = {r["run"]: os.stat(os.path.join(out, r["run"], "run.json")).st_mtime_ns for r in rows(out)}
    capsys.readouterr()
    assert sweep.main(argv[:4] + ["right.center=27 12,20 12,28 12"] + argv[5:]) == 0
    assert "4 kept from before" in capsys.readouterr().out
    after = rows(out)
    assert len(after) == 6 and [r["right.center"] for r in after[:3]] == ["27 12", "20 12", "28 12"]
    assert all(os.stat(os.path.join(out, run, "run.json")).st_mtime_ns == t for run, t in before.items())
    # the same folders from other flags are not finished runs: they run again
    assert sweep.main(argv + ["--flags=--engine linked"]) == 0
    assert "4 runs: 1 ok, 3 failed, 0 lost, 0 kept" in capsys.readouterr().out
    assert all(r["status"] != "" for r in rows(out)) and len(rows(out)) == 4


def test_a_frames_sweep_has_the_frames_asked_for_and_the_frames_stored(tmp_path, capsys, cluster):
    address, _ = cluster
    path, out = pair(tmp_path, frame_time=0.02), str(tmp_path / "sweep")
    assert sweep.main([path, "--vary", "frames=2,3", "-o", out, "--scheduler", address]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err[0] == f"acme-sweep: 2 of 2 runs to make; connecting to the Dask scheduler at {address}"
    assert err[1].startswith("acme-sweep: 2 runs under way on 2 workers; dashboard http")
    with open(os.path.join(out, "sweep.csv"), newline="") as handle:
        header = next(csv.reader(handle))
    assert len(header) == len(set(header)) and header[:2] == ["run", "frames_varied"]
    assert [(r["frames_varied"], r["frames"]) for r in rows(out)] == [("2", "2"), ("3", "3")]


def _executing(dask_worker):
    return [str(ts.key) for ts in dask_worker.state.executing]


def test_a_worker_killed_mid_run_loses_no_run(tmp_path, cluster):
    address, client = cluster
    path, out = pair(tmp_path, frames=13, frame_time=0.25, cells=20, right_cells=20), str(tmp_path / "sweep")
    argv = [path, "--vary", "left.restitution=0.7,0.8,0.9,1", "-o", out, "--scheduler", address, "--quiet"]
    done = []
    thread = threading.Thread(target=lambda: done.append(sweep.main(argv)))
    thread.start()
    seen, killed, deadline = {}, None, time.monotonic() + 60
    while killed is None and thread.is_alive() and time.monotonic() < deadline:
        now = time.monotonic()
        for worker, keys in client.run(_executing).items():
            for key in keys:
                if now - seen.setdefault((worker, key), now) > 1.0:      # a run a second under way
                    killed = worker, key
        time.sleep(0.2)
    if killed:
        os.kill(client.run(os.getpid, workers=[killed[0]])[killed[0]], signal.SIGKILL)
    thread.join(120)
    assert killed, "no worker was caught running a task"
    assert done == [0]
    table = rows(out)
    assert sorted(r["left.restitution"] for r in table) == ["0.7", "0.8", "0.9", "1"]      # every row once
    assert all(r["status"] == "0" for r in table)
    for r in table:                                               # every folder whole
        folder = os.path.join(out, r["run"])
        assert len(list_frames(folder)) == len(read_stats(folder)) == 13
    assert not [n for n in os.listdir(out) if n.startswith(".")]
