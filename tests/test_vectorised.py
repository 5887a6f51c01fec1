"""The numpy engine's own machinery: worlds without particle nodes, the
grid layout, and the ways it splits the spring pass (in place or gathered,
one thread or two) giving the same motion."""

import numpy as np
import pytest

import acme_classic.engines.vector.springs as V
from acme_classic.engines import make_engine
from acme_classic.model import build_world
from acme_classic.simulation import Simulation

from helpers import circle, collide_frames, parse, scene_text
from test_engines import sphere

METHODS = {"integrator": "verlet", "damping": "hysteretic", "timestep": "stable", "springs": "diagonal"}
SPHERES = scene_text([sphere("a", (14, 20, 20), (3, 0, 0), cells=8), sphere("b", (26, 20.5, 20), (-3, 0, 0), cells=8)],
                     dim=3, frames=4, frame_time=0.3)
FLOOR = scene_text([{"name": "floor", "type": "polygon", "mass": 10, "youngs": 300, "restitution": 0.8,
                     "cells": 30, "fixed": "yes", "vertex": ["2 1", "38 1", "38 3", "2 3"]},
                    circle("ball", (20, 7), 2.5, (0, -6), cells=10)], frames=4, frame_time=0.2)


def test_a_world_for_the_numpy_engine_has_no_particle_nodes_until_synced():
    world = build_world(parse(SPHERES), METHODS)
    eng = make_engine("numpy", world)
    assert all(obj.head is None and obj.n_particles > 0 for obj in world.objects)
    eng.sync()
    assert sum(1 for _ in world.particles()) == world.particle_count()
    for p in world.particles():
        pos, vel = eng.particle_state(p.id)
        assert p.pos == pos and p.vel == vel


def test_arrays_from_the_grids_equal_arrays_from_the_nodes():
    """Built straight from the grids (no nodes) or from define_object's
    nodes, the engine starts from the same state, spring for spring."""
    for text in (SPHERES, FLOOR, open("input/tin_stretch.dat").read(), open("input/mesh_die.dat").read()):
        a = make_engine("numpy", build_world(parse(text), METHODS))
        with_nodes = build_world(parse(text), METHODS)
        with_nodes.make_nodes()
        b = make_engine("numpy", with_nodes)
        assert a.bridge.nodes is None and b.bridge.nodes is not None
        for name in ("q", "qd", "a", "cls", "pid_of", "g_of_pid", "mass_g", "obj_of", "ksum"):
            assert np.array_equal(getattr(a, name), getattr(b, name)), name      # to the bit
        for x, y in zip(a.alive, b.alive):
            assert np.array_equal(x, y)
        assert a.measure().springs == sum(1 for obj in b.world.objects for _ in obj.springs())


def run(text, steps, monkeypatch, **settings):
    for key, value in settings.items():
        monkeypatch.setattr(V, key, value)
    sim = Simulation(parse(text), engine="numpy")
    for _ in range(steps):
        sim.step()
    return sim.engine.q.copy(), sim.state.time


@pytest.mark.parametrize("text", [SPHERES, FLOOR], ids=["two lattices", "one movable lattice"])
def test_threads_and_gathering_do_not_change_the_motion(text, monkeypatch):
    """Two threads (whole lattices, or one lattice's directions with a
    private sum) and gathered or in-place chunks: the same motion to
    rounding, through the contact."""
    ref, t_ref = run(text, 60, monkeypatch, THREADED=10 ** 12, SPARSE=0.3)
    sim = Simulation(parse(text), engine="numpy")
    while not sim.engine.measure().colliding_pairs:
        sim.step()
    assert sim.state.step < 60                     # the runs below go through the contact
    for settings in ({"THREADED": 0}, {"SPARSE": 0.0}, {"SPARSE": 2.0}, {"CHUNK": 97, "THREADED": 0}):
        monkeypatch.setattr(V, "THREADED", 10 ** 12)
        monkeypatch.setattr(V, "SPARSE", 0.3)
        monkeypatch.setattr(V, "CHUNK", V.CHUNK)
        q, t = run(text, 60, monkeypatch, **settings)
        assert t == pytest.approx(t_ref, rel=1e-12)
        assert np.abs(q - ref).max() < 1e-9, settings


def collide(text, precision, monkeypatch, **settings):
    """``helpers.collide_frames`` with the spring pass's settings patched;
    the pair must part."""
    for key, value in settings.items():
        monkeypatch.setattr(V, key, value)
    frames, e_peak, dv, parted, sim = collide_frames(text, precision)
    assert parted
    return frames, e_peak, dv, sim.engine


@pytest.mark.parametrize("e, v", [(1.0, 26.0), (0.8, 26.0), (0.8, 106.0)], ids=["e=1 5% c", "e=0.8 5% c", "e=0.8 20% c"])
def test_single_precision_follows_double_through_an_impact(e, v, monkeypatch):
    """``precision single`` (float32 spring pass, float64 state): through a
    3D impact at 5% and 20% of c, every interval's positions within 1e-4 of a
    spacing of the float64 run, the same energy peak and restitution to 1e-5
    (measured: 2e-7 to 1e-5 l; tools/precision_report.py), both split over
    two threads with their private float32 sums.  Its forces are float32:
    the runs are not the same to the bit."""
    from test_contact import sphere_pair
    text, l = sphere_pair(8, e=e, v=v)
    fd, ed, rd, _ = collide(text, "double", monkeypatch, THREADED=0)
    fs, es, rs, eng = collide(text, "single", monkeypatch, THREADED=0)
    assert eng.springs.scratch()[0][0].dtype == np.float32 and eng.dm[0].dtype == np.float32
    assert eng.q.dtype == np.float64
    assert len(fs) == len(fd)
    diff = max(float(np.abs(a - b).max()) for a, b in zip(fd, fs)) / l
    assert 0.0 < diff < 1e-4
    assert es == pytest.approx(ed, abs=1e-5)
    assert rs / (2 * v) == pytest.approx(rd / (2 * v), abs=1e-5)


def test_single_precision_is_the_numpy_engines():
    with pytest.raises(ValueError, match="numpy engine"):
        Simulation(parse(SPHERES), engine="linked", precision="single")
    with pytest.raises(ValueError, match="precision must be one of"):
        Simulation(parse(SPHERES), engine="numpy", precision="half")
