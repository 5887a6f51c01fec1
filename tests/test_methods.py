"""Where the 1991 methods fail (docs/methods.md, 'The nine methods'), each failure shown
happening, each fix shown working, and accuracy against analytic results."""

import math

import numpy as np
import pytest

from acme_classic.classes import AFFECTED_OF, PERIPHERAL
from acme_classic.commands.sim import main as sim_main
from acme_classic.engines import make_engine
from acme_classic.materials import lattice_constants
from acme_classic.model import build_world
from acme_classic.objects import directions
from acme_classic.simulation import Simulation

from helpers import bounce, circle, contact_time, grid_world, parse, rod_length, rod_wave_speed, rods_scene, scene_text


# -- a mass on a spring, through the engines' own integrators -----------------

def spring_pair(k=1.0, mass=2.0, stretch=0.1, restitution=1.0, damping="thesis", integrator="thesis"):
    """One object of two particles joined by one axial spring of rest length 1
    (k = Y·l, l = 1), stretched by ``stretch``; ω² = 2k/m (reduced mass m/2).
    Both particles start affected.  Returns (world, ω)."""
    world = grid_world([{"cells": [[PERIPHERAL], [PERIPHERAL]], "origin": (10.0, 10.0), "spacing": 1.0,
                         "mass": 2 * mass, "youngs": k, "restitution": restitution}],
                       size=40.0, fraction=1.0, voxels=2, damping=damping, integrator=integrator)
    a, b = world.objects.head.particles()
    b.pos[0] += stretch
    for p in (a, b):
        p.cls = AFFECTED_OF[p.cls]
    return world, math.sqrt(2 * k / mass)


def test_thesis_integrator_gains_energy_by_its_determinant_every_step(engine):
    """(5.5)-(5.6): per-step factor 1 + (ωt)²/2, whatever t is."""
    for omega_t in (0.01, 0.1):
        world, omega = spring_pair(integrator="thesis", stretch=0.01)
        eng = make_engine(engine, world)
        dt = omega_t / omega
        e0 = eng.energy()
        steps = int(round(5 * 2 * math.pi / omega_t))          # 5 whole periods
        for _ in range(steps):
            eng.advance(dt)
        factor = math.exp(math.log(eng.energy() / e0) / steps)
        assert factor - 1 == pytest.approx(omega_t ** 2 / 2, rel=0.05)


def test_verlet_keeps_energy_and_its_error_is_second_order(engine):
    drifts = []
    for omega_t in (0.2, 0.1):
        world, omega = spring_pair(integrator="verlet")
        eng = make_engine(engine, world)
        e0 = eng.energy()
        worst = 0.0
        for _ in range(int(20 * 2 * math.pi / omega_t)):
            eng.advance(omega_t / omega)
            worst = max(worst, abs(eng.energy() / e0 - 1))
        drifts.append(worst)
    assert drifts[0] < 0.02                                  # bounded, no growth
    order = math.log(drifts[0] / drifts[1], 2)
    assert order == pytest.approx(2.0, abs=0.15)


def test_thesis_damping_keeps_all_energy_hysteretic_returns_e(engine):
    """(5.9) picks k by the sign of the displacement: a conservative spring."""
    world, omega = spring_pair(restitution=0.5, damping="thesis", integrator="verlet")
    eng = make_engine(engine, world)
    e0 = eng.energy()
    dt = 0.02 / omega
    for _ in range(int(40 * 2 * math.pi / 0.02 * math.sqrt(2))):     # 40 cycles (k_comp half the slower)
        eng.advance(dt)
    assert abs(eng.energy() / e0 - 1) < 3e-4                 # verlet's bounded O(dt²) wobble, no loss
    # The hysteretic spring from rest: released at δ = 0.1 (a turning point),
    # it passes its rest length with speed e times what an ideal spring gives.
    world, omega = spring_pair(restitution=0.5, damping="hysteretic", integrator="verlet")
    a, b = (p for p in world.objects.head.particles())
    eng = make_engine(engine, world)
    stored = 0.5 * 1.0 * 0.1 ** 2                            # ½ k δ² loaded
    for _ in range(100000):
        eng.advance(0.001 / omega)
        (pa, va), (pb, vb) = eng.particle_state(a.id), eng.particle_state(b.id)
        if math.dist(pa, pb) <= 1.0:
            break
    rel = vb[0] - va[0]
    kinetic = 0.5 * 1.0 * rel ** 2                           # ½ μ v², μ = m·m/(m + m) = 1
    # it started on the loading line at its turning point: it gives back e² of the load
    assert kinetic / stored == pytest.approx(0.25, rel=2e-3)


@pytest.mark.parametrize("e", [0.3, 0.8])
def test_bumper_restitution_thesis_vs_hysteretic(engine, e):
    _, thesis_out, _ = bounce(engine, 1.0, e, dt=2e-4, damping="thesis")
    _, hyst_out, _ = bounce(engine, 1.0, e, dt=2e-4, damping="hysteretic")
    assert thesis_out == pytest.approx(1.0, abs=1e-3)       # never approaches e
    assert hyst_out == pytest.approx(e, abs=1e-4)


# -- the timestep rule on a stiff, slow impact --------------------------------

STIFF = scene_text([circle("left", (15.6005, 20), 4, (0.01, 0), cells=8, youngs=1e6),
                    circle("right", (24.3995, 20), 4, (-0.01, 0), cells=8, youngs=1e6)],
                   frames=3, frame_time=20.0)


def test_thesis_timestep_exceeds_the_stability_bound_and_explodes(tmp_path, capsys, engine):
    sim = Simulation(parse(STIFF), engine=engine, methods={"timestep": "thesis"})
    from acme_classic.errors import UnstableError
    exploded = False
    while sim.state.time < 40 and not sim.engine.measure().colliding_pairs:
        try:
            sim.step()
        except UnstableError:
            exploded = True
            break
    # the interval that began the contact, against the bound with the contact's springs
    omega2 = sim.engine.timestep_inputs().omega2_max
    ratio = sim.state.dt / (2 / math.sqrt(omega2))
    assert ratio > 10, ratio             # the halving rule chose > 10x the explicit bound
    for _ in range(50):
        if exploded:
            break
        try:
            sim.step()
        except UnstableError:
            exploded = True
    assert exploded
    path = tmp_path / "stiff.dat"
    path.write_text(STIFF)
    rc = sim_main([str(path), "-o", str(tmp_path / "o"), "--quiet", "--timestep", "thesis", "--engine", engine])
    err = capsys.readouterr().err
    assert rc == 3 and "--timestep stable" in err and "unstable at step" in err


def test_stable_timestep_completes_the_stiff_impact_with_bounded_energy(tmp_path, engine):
    sim = Simulation(parse(STIFF), engine=engine)
    e0 = sim.engine.energy()
    contact, worst = False, 0.0
    while sim.state.time < 40.0:
        sim.step(40.0 - sim.state.time)
        contact = contact or sim.engine.measure().colliding_pairs > 0
        worst = max(worst, sim.engine.energy() / e0)
    assert contact
    assert worst < 1.001                   # hysteretic: energy never grows


# -- shear stiffness of the lattice --------------------------------------------

def stiffness_zero_modes(diagonal, n=10):
    dirs = directions(2, diagonal)
    k = lattice_constants(1.0, 1.0, 2, diagonal)
    index = {(i, j): a for a, (i, j) in enumerate((i, j) for i in range(n) for j in range(n))}
    K = np.zeros((2 * n * n, 2 * n * n))
    for (i, j), a in index.items():
        for off in dirs[::2]:
            b = index.get((i + off[0], j + off[1]))
            if b is None:
                continue
            u = np.array(off, float) / np.linalg.norm(off)
            block = k[sum(1 for o in off if o)] * np.outer(u, u)
            for x, y, sign in ((a, a, 1), (b, b, 1), (a, b, -1), (b, a, -1)):
                K[2 * x:2 * x + 2, 2 * y:2 * y + 2] += sign * block
    w = np.linalg.eigvalsh(K)
    return int((w < 1e-9 * w.max()).sum())


def test_axial_lattice_has_no_shear_stiffness():
    assert stiffness_zero_modes(False) == 20          # every row and column slides freely
    assert stiffness_zero_modes(True) == 3            # only rigid motions


def shear_history(springs, engine):
    text = scene_text([{"name": "sq", "type": "polygon", "mass": 1, "youngs": 100, "restitution": 1,
                        "cells": 10, "vertex": ["15 15", "25 15", "25 25", "15 25"]}])
    world = build_world(parse(text), {"integrator": "verlet", "damping": "hysteretic",
                                      "timestep": "stable", "springs": springs})
    world.make_nodes()
    obj = world.objects.head
    for p in obj.particles():
        p.pos[0] += 0.1 * (p.pos[1] - 20.0)              # shear by 0.1
        p.cls = AFFECTED_OF[p.cls]
    eng = make_engine(engine, world)
    history = []
    for _ in range(600):
        eng.advance(0.01)
        eng.sync()
        ps = list(obj.particles())
        y = np.array([p.pos[1] for p in ps])
        x = np.array([p.pos[0] for p in ps])
        history.append(np.polyfit(y, x, 1)[0])           # dx/dy: the shear
    return history


def test_sheared_axial_lattice_stays_sheared_diagonal_springs_back(engine):
    axial = shear_history("axial", engine)
    diagonal = shear_history("diagonal", engine)
    assert min(axial) > 0.07                             # stays sheared
    assert min(abs(s) for s in diagonal) < 0.02          # springs back through zero


# -- accuracy against analytic results -----------------------------------------

def test_rod_contact_time_converges_to_2L_over_c(engine):
    """Two identical rods hit end on stay in contact for 2L/c, c = l·√(k/m),
    L the length the rod's columns of particles stand for (``rod_length``):
    the thesis's lattice with the thesis's contact, and the default lattice
    with the default contact."""
    errors = {}
    contact = {"axial": "peripheral", "diagonal": "all"}
    for springs in ("axial", "diagonal"):
        for cells in (10, 20, 40):
            sim = Simulation(parse(rods_scene(cells, frames=2)), engine=engine,
                             methods={"springs": springs, "contact": contact[springs]})
            length = rod_length(sim)
            errors[springs, cells] = abs(contact_time(sim) / (2 * length / rod_wave_speed(sim)) - 1)
    for springs in ("axial", "diagonal"):
        e = [errors[springs, c] for c in (10, 20, 40)]
        assert e[0] > e[1] > e[2], (springs, e)
    assert errors["axial", 20] < 0.06
    assert errors["diagonal", 40] < 0.08


def test_wave_speed_along_a_rod(engine):
    """A rod hit at one end: the front reaches the far end after L/c."""
    cells = 40
    text = rods_scene(cells, speed=0.5, frames=2)
    sim = Simulation(parse(text), engine=engine, methods={"springs": "axial"})
    sim.engine.sync()                  # the numpy engine makes particle nodes on first sync
    a, b = list(sim.world.objects)
    far = max(b.particles(), key=lambda p: p.pos[0]).id
    c = rod_wave_speed(sim)
    start = None
    for _ in range(20000):
        sim.step()
        if start is None and sim.engine.measure().colliding_pairs:
            start = sim.state.time
        if start is not None and sim.engine.particle_state(far)[1][0] > -0.5 + 0.05:
            break
    travel = sim.state.time - start
    assert travel == pytest.approx(20.0 / c, rel=0.1)
