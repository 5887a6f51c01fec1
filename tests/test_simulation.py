"""simulation.py, the run loop (ch. 6): when frames are stored, frame_time
landing exactly on the frame times, the instability checks, Ctrl-C."""

import pytest

from acme_classic import simulation
from acme_classic.commands.sim import main as sim_main
from acme_classic.errors import UnstableError
from acme_classic.frames import list_frames, read_frame, read_run, read_stats, run_frames
from acme_classic.simulation import Simulation

from helpers import circle, parse, scene_text

PAIR = [circle("a", (14, 20), 4, (2, 0), cells=8), circle("b", (26, 20), 4, (-2, 0), cells=8)]


def test_frame_time_lands_every_frame_on_its_time(tmp_path, engine):
    T = 0.037
    sim = Simulation(parse(scene_text(PAIR, frames=12, frame_time=T)), engine=engine)
    sim.run(str(tmp_path))
    frames = [read_frame(f) for f in list_frames(str(tmp_path))]
    assert [f.number for f in frames] == list(range(12))
    assert all(abs(f.time - f.number * T) <= 1e-9 * T for f in frames)      # landed, not overshot
    rows = read_stats(str(tmp_path))
    assert [r["step"] for r in rows] == [f.step for f in frames]
    assert all(b["step"] > a["step"] for a, b in zip(rows, rows[1:]))


def test_interval_mode_stores_every_k_intervals(tmp_path):
    sim = Simulation(parse(scene_text(PAIR, frames=5, interval=7)), engine="numpy")
    sim.run(str(tmp_path))
    assert [read_frame(f).step for f in list_frames(str(tmp_path))] == [0, 7, 14, 21, 28]


def test_a_run_whose_objects_all_leave_goes_on_with_empty_frames(tmp_path, engine):
    """Every object leaves the extents: the frames still due are written,
    empty, at their times (nothing to step), and they read back as one run."""
    gone = [circle("a", (10, 20), 3, (30, 0), cells=6), circle("b", (30, 20), 3, (-30, 0), cells=6)]
    sim = Simulation(parse(scene_text(gone, frames=4, frame_time=2)), engine=engine)
    sim.run(str(tmp_path))
    frames = list(read_run(run_frames(str(tmp_path))))          # one run, as acme-animate reads it
    assert [f.time for f in frames] == [0, 2, 4, 6]
    assert frames[0].objects and not frames[-1].objects
    rows = read_stats(str(tmp_path))
    assert rows[-1]["particles"] == 0 and rows[-1]["kinetic"] == 0 and rows[-1]["potential"] == 0
    assert sim.balance() == 0


def test_runaway_energy_and_shrinking_intervals_stop_the_run(monkeypatch):
    sim = Simulation(parse(scene_text(PAIR, frames=3, frame_time=0.2)), engine="numpy")
    sim.step()
    monkeypatch.setattr(sim.engine, "energy", lambda: 1e9)          # as if the energy ran away
    with pytest.raises(UnstableError, match="more than 100x its first-interval value"):
        sim.step()
    sim = Simulation(parse(scene_text(PAIR, frames=3)), engine="numpy")
    sim.step()
    def tiny(t_start, t_left=None):
        sim.state.step += 1
        return 1e-12 * sim.state.dt_first

    monkeypatch.setattr(sim.engine, "advance", tiny)
    with pytest.raises(UnstableError, match="shrunk to"):
        sim.step()


def test_ctrl_c_exits_130_with_whole_frames(tmp_path, capsys, monkeypatch):
    path = tmp_path / "s.dat"
    path.write_text(scene_text(PAIR, frames=6, frame_time=0.1))
    calls = {"n": 0}
    real = Simulation.advance_frame

    def interrupted(self, number):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        return real(self, number)

    monkeypatch.setattr(simulation.Simulation, "advance_frame", interrupted)
    rc = sim_main([str(path), "-o", str(tmp_path / "o"), "--quiet"])
    assert rc == 130 and "interrupted at step" in capsys.readouterr().err
    frames = list_frames(str(tmp_path / "o"))
    assert len(frames) == 3 and all(read_frame(f) for f in frames)        # each whole
