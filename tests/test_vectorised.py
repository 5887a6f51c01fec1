"""The numpy engine's own machinery: worlds without particle nodes, the
grid layout, and the ways it splits the spring pass (in place or gathered,
one thread or two) giving the same motion."""

import numpy as np
import pytest

import acme_classic.engines.vectorised as V
from acme_classic.engines import make_engine
from acme_classic.model import build_world
from acme_classic.simulation import Simulation

from helpers import circle, parse, scene_text
from test_engines import sphere

METHODS = {"integrator": "verlet", "damping": "hysteretic", "timestep": "stable", "springs": "diagonal"}
SPHERES = scene_text([sphere("a", (14, 20, 20), (3, 0, 0), cells=8), sphere("b", (26, 20.5, 20), (-3, 0, 0), cells=8)],
                     dim=3, frames=4, frame_time=0.3)
FLOOR = scene_text([{"name": "floor", "type": "polygon", "mass": 10, "youngs": 300, "restitution": 0.8,
                     "cells": 30, "fixed": "yes", "vertex": ["2 1", "38 1", "38 3", "2 3"]},
                    circle("ball", (20, 7), 2.5, (0, -6), cells=10)], frames=4, frame_time=0.2)


def test_a_world_for_the_numpy_engine_has_no_particle_nodes_until_synced():
    world = build_world(parse(SPHERES), METHODS, "numpy")
    assert all(obj.head is None and obj.n_particles > 0 for obj in world.objects)
    eng = make_engine("numpy", world)
    eng.sync()
    assert sum(1 for _ in world.particles()) == world.particle_count()
    for p in world.particles():
        pos, vel = eng.state(p.id)
        assert p.pos == pos and p.vel == vel


def test_arrays_from_the_grids_equal_arrays_from_the_nodes():
    """Built straight from the grids (no nodes) or from define_object's
    nodes, the engine starts from the same state, spring for spring."""
    for text in (SPHERES, FLOOR, open("input/tin_stretch.dat").read(), open("input/mesh_die.dat").read()):
        a = make_engine("numpy", build_world(parse(text), METHODS, "numpy"))
        b = make_engine("numpy", build_world(parse(text), METHODS, "linked"))
        assert a.nodes is None and b.nodes is not None
        for name in ("q", "qd", "a", "cls", "pid_of", "g_of_pid", "mass_g", "obj_of"):
            assert np.array_equal(getattr(a, name), getattr(b, name)), name
        np.testing.assert_allclose(a.ksum, b.ksum, rtol=1e-14)
        for x, y in zip(a.alive, b.alive):
            assert np.array_equal(x, y)
        assert a.measure().springs == sum(1 for obj in b.world.objects for _ in obj.springs())


def run(text, steps, monkeypatch, **settings):
    for key, value in settings.items():
        monkeypatch.setattr(V, key, value)
    sim = Simulation(parse(text), engine="numpy")
    for _ in range(steps):
        sim.step()
    return sim.engine.q.copy(), sim.world.time


@pytest.mark.parametrize("text", [SPHERES, FLOOR], ids=["two lattices", "one movable lattice"])
def test_threads_and_gathering_do_not_change_the_motion(text, monkeypatch):
    """Two threads (whole lattices, or one lattice's directions with a
    private sum) and gathered or in-place chunks: the same motion to
    rounding, through the contact."""
    ref, t_ref = run(text, 60, monkeypatch, THREADED=10 ** 12, SPARSE=0.3)
    sim = Simulation(parse(text), engine="numpy")
    while not sim.engine.measure().colliding_pairs:
        sim.step()
    assert sim.world.step < 60                     # the runs below go through the contact
    for settings in ({"THREADED": 0}, {"SPARSE": 0.0}, {"SPARSE": 2.0}, {"CHUNK": 97, "THREADED": 0}):
        monkeypatch.setattr(V, "THREADED", 10 ** 12)
        monkeypatch.setattr(V, "SPARSE", 0.3)
        monkeypatch.setattr(V, "CHUNK", V.CHUNK)
        q, t = run(text, 60, monkeypatch, **settings)
        assert t == pytest.approx(t_ref, rel=1e-12)
        assert np.abs(q - ref).max() < 1e-9, settings


def test_array_force_laws_equal_the_scalar_ones_exactly():
    """The in-place array laws the spring pass uses give bit for bit what
    forces.tension_hysteretic / tension_thesis give, edge cases included
    (δ_m = 0, δ = 0, δ = δ_m, a change of sign, the slack band)."""
    from acme_classic.forces import tension_hysteretic, tension_thesis
    rng = np.random.default_rng(7)
    delta = np.concatenate([rng.normal(0, 0.1, 4000), [0.0, 0.0, 0.05, -0.05, 0.02, -0.02, 0.1]])
    dm = np.concatenate([rng.normal(0, 0.1, 4000) * (rng.random(4000) > 0.2), [0.0, -0.03, 0.05, -0.05, 0.05, -0.05, 0.0]])
    kc, ke = 30.0, 30.0 / 0.64
    t, new_dm, energy = V._hysteretic(delta, dm, kc, ke)
    for i in range(len(delta)):
        t_s, dm_s, e_s = tension_hysteretic(float(delta[i]), float(dm[i]), kc, ke)
        assert (t[i], new_dm[i]) == (t_s, dm_s), (delta[i], dm[i])
        assert energy[i] == pytest.approx(e_s, rel=1e-15, abs=0)
    t, energy = V._thesis(delta, kc, ke)
    for i in range(len(delta)):
        t_s, e_s = tension_thesis(float(delta[i]), kc, ke)
        assert t[i] == t_s and energy[i] == pytest.approx(e_s, rel=1e-15, abs=1e-300)
