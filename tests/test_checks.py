"""checks.py: no silent wrong answers.  The advice of exit 3 and of the
warnings fits the run (the methods in force, the scene's attributes); an
impact faster than the tested range is warned of at the start, naming c; an
object that leaves the extents stops being simulated (a warning, a line in
the summary, out of the frames, no longer setting the interval); particles
of two objects that come too close are seen under every contact rule."""

import os

import numpy as np
import pytest

from acme_classic import checks
from acme_classic.commands.sim import main as sim_main
from acme_classic.frames import list_frames, read_frame, read_stats

from helpers import circle, scene_text

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def sim(tmp_path, scene, *flags):
    path = scene if os.path.isabs(str(scene)) else tmp_path / "scene.dat"
    if not os.path.isabs(str(scene)):
        path.write_text(scene)
    out = tmp_path / "out"
    rc = sim_main([str(path), "-o", str(out), "--quiet", "--force", *flags])
    return rc, out


def test_exit_3_under_the_thesis_contact_names_contact_all_not_dents(tmp_path, capsys):
    """``walk_lock.dat --contact peripheral``: the walkthrough's locked circles;
    nothing in the scene dents."""
    rc, _ = sim(tmp_path, os.path.join(REPO, "input", "walk_lock.dat"), "--contact", "peripheral")
    err = capsys.readouterr().err
    assert rc == 3
    last = err.strip().splitlines()[-1]
    assert "--contact all" in last and "dent" not in last, last


def test_exit_3_under_classic_names_the_1991_methods_in_force_but_no_dent_rule(tmp_path, capsys):
    """``ball_drop.dat --classic``, the second example of ``acme-sim --help``."""
    rc, _ = sim(tmp_path, os.path.join(REPO, "input", "ball_drop.dat"), "--classic")
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert rc == 3
    assert "--integrator verlet" in last and "--contact all" in last
    assert "dent" not in last, last


def test_the_dent_rule_is_advised_where_something_dents():
    """Only an object that dents makes the dent rule (or raising 'dent') advice."""
    class Obj:
        def __init__(self, name, dent):
            self.name = name
            self.material = type("M", (), {"dent": dent})()
    plain, tin = [Obj("a", 0.0)], [Obj("a", 0.0), Obj("tin", 0.02)]
    defaults = {"dents": "plastic", "contact": "all", "timestep": "stable", "integrator": "verlet"}
    assert "dent" not in checks.advice(defaults, plain, 0.5, "meeting")
    assert "cells" in checks.advice(defaults, plain, 0.5, "meeting")
    assert "raise its 'dent' (now 0.02)" in checks.advice(defaults, tin, 0.5, "meeting")
    assert "--dents plastic" in checks.advice(dict(defaults, dents="thesis"), tin, 0.5, "meeting")
    assert "--dents plastic" not in checks.advice(dict(defaults, dents="thesis"), plain, 0.5, "meeting")
    assert "--timestep stable" in checks.advice(dict(defaults, timestep="thesis"), plain, 0.5, "runaway")
    assert "fraction" in checks.advice(defaults, plain, 0.5, "runaway")


def ball_and_disc(speed, extents=(0, 0, 80, 40), **globals_):
    disc = circle("disc", (40, 20), 5, (0, 0), cells=12, youngs=300, restitution=1, fracture=0.1)
    ball = circle("ball", (30, 20), 2, (speed, 0), cells=6, youngs=300, restitution=1)
    return scene_text([disc, ball], extents=extents, **globals_)


def test_an_impact_far_above_the_wave_speed_is_warned_of_at_the_start_naming_c(tmp_path, capsys):
    rc, out = sim(tmp_path, ball_and_disc(30000, frames=4, frame_time=0.002))
    err = capsys.readouterr().err
    assert rc == 0
    first = err.strip().splitlines()[0]
    assert "'disc' and 'ball' start approaching at up to 3e+04" in first and "wave speed c =" in first
    assert "tested from 1% to 20% of c" in first


def test_impacts_within_the_tested_range_are_not_warned_of(tmp_path, capsys):
    rc, _ = sim(tmp_path, ball_and_disc(3, frames=3, frame_time=0.05))
    assert rc == 0 and "wave speed" not in capsys.readouterr().err


def test_an_object_that_leaves_the_extents_stops_being_simulated(tmp_path, capsys):
    """The ball thrown at 30000 tunnels out of the box: from the check after
    it left, it is out of the frames and stats, and it no longer sets the
    interval: the ball at 30000 took hundreds of intervals a frame, the disc
    it grazed takes a few.""" 
    rc, out = sim(tmp_path, ball_and_disc(30000, frames=12, frame_time=0.002))
    captured = capsys.readouterr()
    assert rc == 0
    assert "'ball' left the extents at step" in captured.err and "no longer simulated" in captured.err
    assert "'ball' left the extents" in captured.out           # the summary line says so too
    frames = [read_frame(p) for p in list_frames(str(out))]
    names = [[o[0] for o in f.objects] for f in frames]
    assert names[0] == ["disc", "ball"] and names[-1] == ["disc"]
    gone = next(i for i, n in enumerate(names) if n == ["disc"])
    assert all(n == ["disc"] for n in names[gone:])
    stats = read_stats(str(out))
    assert stats[-1]["objects"] == 1 and stats[-1]["particles"] == len(frames[-1].objects[0][2])
    steps = [int(r["step"]) for r in stats]
    assert steps[1] - steps[0] > 100
    assert all(b - a <= 10 for a, b in zip(steps[gone + 1:], steps[gone + 2:])), steps
    assert steps[-1] < 2000


@pytest.mark.parametrize("engine", ["linked", "numpy"])
def test_both_engines_let_the_same_object_go_at_the_same_step(tmp_path, capsys, engine):
    rc, out = sim(tmp_path, ball_and_disc(30000, frames=6, frame_time=0.002), "--engine", engine)
    assert rc == 0
    err = capsys.readouterr().err
    step = int(err.split("'ball' left the extents at step ")[1].split()[0])
    assert step % checks.DEPART_EVERY == 0
    assert read_stats(str(out))[-1]["objects"] == 1


def test_closest_between_objects_sees_every_pair_of_different_objects():
    rng = np.random.default_rng(1)
    a = rng.uniform(0, 10, (400, 2))
    b = rng.uniform(0, 10, (300, 2))
    d = np.sqrt(((a[:, None, :] - b[None, :, :]) ** 2).sum(-1))
    spacings = {"a": 1.0, "b": 2.0}
    found = checks.closest_between_objects([("a", a), ("b", b)], spacings, limit=0.25)
    assert found is not None and found[1:] == ("a", "b")
    assert found[0] == pytest.approx(d.min() / 1.0)
    far = checks.closest_between_objects([("a", a), ("b", b + 100)], spacings)
    assert far is None
    assert checks.closest_between_objects([("a", a)], spacings) is None


def test_the_overrun_under_the_thesis_contact_is_seen_between_any_particles(tmp_path, capsys):
    """``walk_lock`` under ``contact peripheral``: the circles half-overlap
    before the run stops; the warning comes first, naming the overrun and
    ``--contact all``."""
    rc, _ = sim(tmp_path, os.path.join(REPO, "input", "walk_lock.dat"), "--contact", "peripheral", "--frames", "12")
    err = capsys.readouterr().err
    assert rc == 0
    assert "particles of 'left' and 'right'" in err and "l apart" in err
    assert "contact is overrun" in err and "--contact all" in err


def test_the_monitor_watches_an_engine_stepped_by_hand(monkeypatch):
    """checks.RunMonitor without the run loop: each warning once through
    ``warn``, kept in the engine's RunState (a checkpoint carries it); the
    first interval's t and energy as the references; a runaway energy as
    UnstableError with the advice of the methods in force."""
    from acme_classic import timestep
    from acme_classic.engines import make_engine
    from acme_classic.errors import UnstableError
    from acme_classic.model import build_world
    from helpers import parse
    scene = parse(ball_and_disc(300, frames=3, frame_time=0.01, contact="peripheral"))
    engine = make_engine("numpy", build_world(scene, scene.methods()))
    said = []
    monitor = checks.RunMonitor(engine, scene.methods(), frame_time=0.01, warn=said.append)
    monitor.begin()
    assert engine.state.energy_start == engine.energy() > 0
    monitor.start()
    monitor.start()
    assert len(said) == 1 and said[0].startswith("'disc' and 'ball' start approaching at up to 300")
    assert list(engine.state.warnings) == ["fast"]
    t, steps = timestep.starting_t(0.01), []
    for _ in range(3):
        steps.append(engine.advance(t))
        t = timestep.starting_t(0.01, steps[-1])
        monitor.after_step(steps[-1])
    assert engine.state.dt_first == steps[0] and engine.state.step == 3     # the first interval's t, kept
    monkeypatch.setattr(engine, "energy", lambda: 1e3 * engine.state.energy_ref)
    engine.advance(t)
    with pytest.raises(UnstableError, match="more than 100x its first-interval value.*use --contact all"):
        monitor.after_step(engine.state.dt)
