"""fracture.py (ch. 5): dents, fractures, the chain algorithm of Figure 6 and
redefinition into pieces."""

import os
import random

import pytest

from acme_classic.engines import make_engine
from acme_classic.fracture import SpringCheck, chain_count, find_pieces, is_broken, separate_broken_objects
from acme_classic.model import build_world
from acme_classic.scene import parse_scene
from acme_classic.classes import peripheral
from acme_classic.state import RunState
from acme_classic.simulation import Simulation

from helpers import circle, parse, scene_text

METHODS = {"integrator": "verlet", "damping": "hysteretic", "timestep": "stable", "springs": "diagonal"}


def nodes(scene, methods):
    """A world with its particle nodes made (the fracture code walks them)."""
    world = build_world(scene, methods)
    world.make_nodes()
    return world


def rectangle(name="beam", x0=10, x1=30, y0=18, y1=22, cells=20, **kw):
    obj = {"name": name, "type": "polygon", "color": "90 200 230", "mass": 1, "youngs": 200,
           "restitution": 0.8, "cells": cells,
           "vertex": [f"{x0} {y0}", f"{x1} {y0}", f"{x1} {y1}", f"{x0} {y1}"]}
    obj.update(kw)
    return obj


def components(obj):
    """Independent count: union-find over the springs that remain."""
    parent = {p.id: p.id for p in obj.particles()}

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for s in obj.springs():
        parent[find(s.a.id)] = find(s.b.id)
    return len({find(i) for i in parent})


@pytest.mark.parametrize("springs", ["axial", "diagonal"])
def test_chain_algorithm_matches_connected_components(springs):
    rng = random.Random(1991)
    shapes = [rectangle(cells=8, y1=21), rectangle(cells=6, x1=16, y1=16), circle("disc", (20, 20), 5, cells=8)]
    cases = 0
    for shape in shapes:
        for _ in range(70):
            world = nodes(parse(scene_text([shape])), dict(METHODS, springs=springs))
            obj = world.objects.head
            check = SpringCheck(world, RunState())
            springs_now = list(obj.springs())
            for s in rng.sample(springs_now, rng.randint(1, len(springs_now))):
                check.break_spring(s)
            n = components(obj)
            # every particle without an axial neighbour is peripheral, and listed
            for p in obj.particles():
                if any(q is None for q in p.neighbours[:2 * obj.dim]):
                    assert peripheral(p.cls)
            assert len(list(obj.peripherals())) == obj.n_peripheral
            assert is_broken(obj) == (n > 1)
            pieces = find_pieces(obj)
            assert len(pieces) == n
            assert sorted(p.id for piece in pieces for p in piece) == sorted(p.id for p in obj.particles())
            cases += 1
    assert cases >= 200


def test_split_through_the_interior_only():
    """A plug cut out of the middle: only interior springs break, yet the
    chain algorithm (seeded on the outer boundary) sees two pieces, because
    the plug's exposed particles became peripheral."""
    world = nodes(parse(scene_text([rectangle(x0=10, x1=20, y0=10, y1=20, cells=10)])), METHODS)
    obj = world.objects.head
    check = SpringCheck(world, RunState())
    inside = {p.id for p in obj.particles() if 4 <= p.index[0] <= 6 and 4 <= p.index[1] <= 6}
    cut = [s for s in obj.springs() if (s.a.id in inside) != (s.b.id in inside)]
    assert all(not peripheral(s.a.cls) and not peripheral(s.b.cls) for s in cut)
    before = obj.n_peripheral
    for s in cut:
        check.break_spring(s)
    assert obj.n_peripheral == before + 8 + 12       # the plug's ring of 8 and the hole's rim of 12
    count, queue = chain_count(obj)
    assert count == before + 12 < obj.n_peripheral              # the walk never reaches the plug
    separate_broken_objects(world, check)
    names = [o.name for o in world.objects]
    assert names == ["beam.1", "beam.2"]
    assert sorted(o.n_particles for o in world.objects) == [9, 91]     # 10 x 10 at the cell centres


@pytest.mark.parametrize("rule,rest_after", [("thesis", 1.08), ("plastic", 1.07)])
def test_fracture_is_measured_from_the_creation_length(rule, rest_after):
    """A dent threshold below the fracture threshold still lets a spring break.
    The thesis's rule re-rests the spring at d; the plastic one keeps it at its
    yield stretch, dent·l0 short of d, with its turning point there."""
    world = nodes(parse(scene_text([rectangle(cells=4, dent=0.01, fracture=0.1)])), dict(METHODS, dents=rule))
    state = RunState()
    check = SpringCheck(world, state)
    s = next(world.objects.head.springs())
    l0 = s.rest0
    for d in (1.02 * l0, 1.04 * l0, 1.06 * l0, 1.08 * l0):
        assert check(s, d)                    # each step dents (|d - l| > 1% of l or l0) and re-rests
    assert s.rest == pytest.approx(rest_after * l0) and state.dented == 4
    assert s.dm == (0.0 if rule == "thesis" else pytest.approx(0.01 * l0))
    assert not check(s, 1.105 * l0)           # 10.5% past l0: breaks
    assert state.broken == 1


def test_spinning_object_stretches_dents_and_breaks(engine):
    text = scene_text([rectangle(cells=20, dent=0.01, fracture=0.1, spin=3.0)], frames=2)
    sim = Simulation(parse(text), engine=engine)
    for _ in range(400):
        sim.step()
        if sim.state.broken:
            break
    assert sim.state.dented > 0 and sim.state.broken > 0


def totals(world):
    mass = sum(p.mass for p in world.particles())
    mom = [sum(p.mass * p.vel[i] for p in world.particles()) for i in range(world.dim)]
    return world.particle_count(), mass, mom


def test_brittle_impact_breaks_into_pieces_and_loses_nothing(engine):
    text = open("input/shatter.dat").read()
    sim = Simulation(parse(text), engine=engine)
    sim.engine.sync()                                   # (the numpy engine makes nodes when asked)
    n0, m0, p0 = totals(sim.world)
    names = set()
    while sim.state.time < 0.3:
        sim.step()
        sim.engine.sync()
        names.update(o.name for o in sim.world.objects)
    n1, m1, p1 = totals(sim.world)
    assert sim.state.broken > 50
    assert len(sim.world.objects) > 3
    assert {"beam.1", "beam.2", "ball"} <= names
    assert all(n.startswith("beam.") or n == "ball" for n in (o.name for o in sim.world.objects))
    assert n1 == n0 and m1 == pytest.approx(m0, rel=1e-12)
    assert sum(o.mass for o in sim.world.objects) == pytest.approx(m0, rel=1e-12)
    assert all(abs(a - b) < 1e-9 for a, b in zip(p1, p0)), (p1, p0)


def test_pieces_of_one_parent_collide(engine):
    """Cut a beam in two: the pieces fly apart, bounce off the walls, and
    meet again; their exposed faces (interior particles before the cut) are
    peripheral now and the collision is detected."""
    text = scene_text([rectangle(x0=12, x1=28, y0=18, y1=22, cells=16, velocity="0 0")], boundary="wall")
    world = nodes(parse(text), METHODS)
    obj = world.objects.head
    check = SpringCheck(world, RunState())
    mid = 20.0
    cut = [s for s in obj.springs() if (s.a.pos[0] < mid - 1e-9) != (s.b.pos[0] < mid - 1e-9)]
    for s in cut:
        check.break_spring(s)
    separate_broken_objects(world, check)
    left, right = list(world.objects)
    assert (left.name, right.name) == ("beam.1", "beam.2")
    exposed = {p.id for p in left.particles() if p.pos[0] > mid - 1.5 and 18.5 < p.pos[1] < 21.5}
    assert exposed and all(peripheral(p.cls) for p in left.particles() if p.id in exposed)
    for p in left.particles():
        p.vel = [-4.0, 0.0]
    for p in right.particles():
        p.vel = [4.0, 0.0]
    eng = make_engine(engine, world)
    met = False
    for _ in range(20000):
        eng.advance(0.01)
        if eng.state.time > 1.0 and eng.measure().colliding_pairs:
            eng.sync()
            colliding = {a.id for el in eng.collision_list() for a, b, _ in el.pairs
                         if {el.obj_a.name, el.obj_b.name} == {"beam.1", "beam.2"}}
            if colliding:
                met = bool(colliding & exposed)
                break
    assert met


FIGURE7 = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "input", "figure7_circles.dat")


@pytest.mark.parametrize("separation", ["thesis", "full"])
def test_the_thesis_walk_declares_an_intact_figure7_circle_broken(separation):
    """Figure 6 as drawn queues peripheral particles only.  On the thesis's own
    circle with its own (axial) lattice the peripheral particles are joined
    through interior ones, so the walk reaches 7 of 68 and the intact circle
    is "broken"; the full walk reaches all 68.  With diagonal springs the rim
    is joined along itself and both walks see one piece.  (The thesis's
    circle, so the thesis's cutter.)"""
    for springs, thesis_reaches in (("axial", 7), ("diagonal", 68)):
        world = nodes(parse_scene(FIGURE7), dict(METHODS, springs=springs, separation=separation, cutter="thesis"))
        check = SpringCheck(world, RunState())
        for obj in world.objects:
            assert obj.n_peripheral == 68
            reached, _ = chain_count(obj, thesis=separation == "thesis")
            assert reached == (thesis_reaches if separation == "thesis" else 68)
            assert len(find_pieces(obj)) == 1
            check.pending.append(obj)
        separate_broken_objects(world, check)             # two intact circles flagged for a test
        falsely_broken = separation == "thesis" and springs == "axial"
        assert [o.name for o in world.objects] == (["left.1", "right.1"] if falsely_broken else ["left", "right"])
        assert [o.n_particles for o in world.objects] == [489, 489]


@pytest.mark.parametrize("separation", ["thesis", "full"])
@pytest.mark.parametrize("springs", ["axial", "diagonal"])
def test_both_walks_find_the_pieces_of_a_real_fracture(separation, springs):
    """A beam cut through at x = 17 and x = 23: both walks say broken, and the
    redefinition makes the three pieces, whatever the walk."""
    world = nodes(parse(scene_text([rectangle(cells=20)])), dict(METHODS, springs=springs, separation=separation))
    obj = world.objects.head
    check = SpringCheck(world, RunState())
    assert chain_count(obj, thesis=separation == "thesis")[0] == obj.n_peripheral   # straight edges: intact
    for cut in (17.0, 23.0):
        for s in list(obj.springs()):
            if (s.a.pos[0] < cut - 1e-9) != (s.b.pos[0] < cut - 1e-9):
                check.break_spring(s)
    reached, _ = chain_count(obj, thesis=separation == "thesis")
    assert reached < obj.n_peripheral
    separate_broken_objects(world, check)
    assert [o.name for o in world.objects] == ["beam.1", "beam.2", "beam.3"]
    # 20 columns x 4 rows at the cell centres, l = 1 from x = 10.5: 7 columns left of 17, 6 up to 23, 7 after
    assert sorted(o.n_particles for o in world.objects) == [6 * 4, 7 * 4, 7 * 4]


@pytest.mark.parametrize("engine_name", ["linked", "numpy"])
def test_a_false_break_in_a_run_under_classic(engine_name):
    """``input/walk_crack.dat`` under the 1991 methods: at step 7 three springs
    inside each circle break, neither comes apart, and the thesis walk
    redefines each as one piece of itself; with ``separation full`` they stay."""
    scene = parse_scene(os.path.join(os.path.dirname(FIGURE7), "walk_crack.dat"))
    for separation, names in (("thesis", ["left.1", "right.1"]), ("full", ["left", "right"])):
        sim = Simulation(scene, engine=engine_name, classic=True, methods={"separation": separation})
        while sim.state.step < 7:
            sim.step()
        sim.engine.sync()
        assert sim.state.broken == 6
        assert [o.name for o in sim.world.objects] == names
        assert [o.n_particles for o in sim.world.objects] == [61, 61]
