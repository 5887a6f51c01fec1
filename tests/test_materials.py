"""Materials (issue 13): plastic dents that do not crush, and thresholds from
material properties: ``yield``, ``strength``, ``toughness`` (thesis ch. 7)."""


import numpy as np
import pytest

from acme_classic import laws
from acme_classic.classes import AFFECTED_OF
from acme_classic.engines import make_engine
from acme_classic.errors import UnstableError
from acme_classic.fracture import SpringCheck
from acme_classic.model import build_world
from acme_classic.simulation import Simulation
from acme_classic.state import RunState

from helpers import parse, scene_text


# -- the dent laws ------------------------------------------------------------------

def squeeze(plastic, load, k=10.0, dent=0.05):
    """The length a spring of rest 1 (k, dent) comes to under a compressive
    ``load``, quasi-statically: it compresses until its force carries the load,
    dents when past its threshold, and again, until it no longer dents."""
    rest, d = 1.0, 1.0
    for _ in range(10000):
        d = rest - load / k                     # where the spring balances the load
        if d <= 0.0:
            return 0.0                          # crushed to nothing
        if not laws.dents(d, rest, 1.0, dent, plastic):
            return d
        rest, _ = laws.dented(d, rest, 1.0, dent, plastic)
    return d


def test_the_thesis_dent_rule_crushes_a_spring_the_plastic_one_holds():
    """Under a load a little above the yield force k·dent·l the thesis's spring
    re-rests at its length, has no force, compresses again, and is crushed; the
    plastic spring carries any load up to its yield force k·dent·l0 at a
    finite length, and flows no further than its flow limit."""
    assert squeeze(False, 0.6) == 0.0                              # crushed
    assert squeeze(True, 0.4) == pytest.approx(0.96)              # elastic: 0.4 / k below its rest length
    assert squeeze(True, 0.5) >= 1 - laws.FLOW_LIMIT - 0.05 - 1e-12   # at yield it flows, bounded
    assert squeeze(True, 0.6) > 0.4                                # not crushed


def test_a_plastic_spring_unloads_and_reloads_through_its_yield_point():
    """Loaded past yield the hysteretic spring sits at its yield point on the
    loading line (δ_m = ±dent·l0); unloading follows the unloading line,
    reloading climbs back to the yield force, never above it."""
    kc, ke, dent = 10.0, 10.0 / 0.64, 0.05
    rest, dm, top = 1.0, 0.0, 0.0
    for d in np.r_[np.linspace(1.0, 1.12, 50), np.linspace(1.12, 1.05, 30), np.linspace(1.05, 1.15, 40)]:
        if laws.dents(d, rest, 1.0, dent, True):
            rest, dm = laws.dented(d, rest, 1.0, dent, True)
            assert dm == pytest.approx(dent) and d - rest == pytest.approx(dent)
        t, dm, energy = laws.tension_hysteretic(d - rest, dm, kc, ke)
        top = max(top, t)
    assert top == pytest.approx(kc * dent)      # the yield force k·dent·l0, never more
    assert rest > 1.09                          # a permanent stretch


# -- the tin ------------------------------------------------------------------------

def tin_pair(dents, cutter="exact"):
    """The issue's tin: a disc of radius 7 on 14 cells (Y = 300, e = 0.8,
    ``dent 0.02``) thrown at ±8 against a harder disc."""
    objs = [{"name": name, "type": "circle", "center": f"{x} 14", "radius": 7, "velocity": f"{v} 0", "mass": 1,
             "youngs": 300, "restitution": 0.8, "dent": dent, "cells": 14}
            for name, x, v, dent in (("tin", 17.5, 8, 0.02), ("hard", 33.0, -8, 0.0))]
    return parse(scene_text(objs, extents=(0, 0, 56, 28), frames=101, frame_time=0.01, dents=dents, cutter=cutter))


def tin_flattening(sim):
    """Run the tin through its frames: (the tin's loss of width along the
    impact axis, the largest rise of the total energy)."""
    e0, worst, widths = sim.engine.energy(), 0.0, []
    for number in range(0, sim.frames):
        while sim.state.time < number * sim.frame_time - 1e-12:
            sim.step(number * sim.frame_time - sim.state.time)
            worst = max(worst, sim.engine.energy() / e0 - 1)
        name, _, pos = next(o for o in sim.engine.frame_objects() if o[0] == "tin")
        widths.append(float(np.ptp(np.asarray(pos)[:, 0])))
    return widths[0] - np.asarray(widths), worst


def test_the_thesis_dent_rule_crushes_the_tin():
    """On the thesis's own lattice (its cutter) the rule crushes a spring to
    nothing and the interval shrinks until the run stops; on the exact
    cutter's lattice it completes, but the tin keeps yielding at forces that
    shrink with its springs and ends flattened twice as much as the plastic
    rule's (2.0 against 0.9: see the next test)."""
    sim = Simulation(tin_pair("thesis", cutter="thesis"), engine="numpy")
    with pytest.raises(UnstableError, match="shrunk"):
        while sim.state.time < 0.44:
            sim.step()
    flattening, worst = tin_flattening(Simulation(tin_pair("thesis"), engine="numpy"))
    assert worst <= 1e-9 and flattening[-1] > 1.7


def test_the_plastic_tin_completes_flattened_for_good(engine):
    sim = Simulation(tin_pair("plastic"), engine=engine)
    flattening, worst = tin_flattening(sim)
    assert worst <= 1e-9                        # plastic flow and hysteresis only take energy out
    assert 0.5 < flattening[-1] < 1.2           # dented along the impact axis (0.91: 7% of its width)
    assert np.ptp(flattening[-10:]) < 0.01 * flattening[-1]   # and it stays so, its ringing died down
    assert sim.state.dented > 1000


def ball_on_plate(cells, v=3.0, youngs=1000.0, yield_stress=20.0):
    """A ball of radius 1 with ``yield`` thrown at 3 (4.6% of c) at a fixed plate
    of the same spacing."""
    l = 2.0 / cells
    plate_cells = int(round(2.4 / l))
    ball = {"name": "ball", "type": "sphere", "center": f"2 2 {0.8 + 1 + 1.5 * l}", "radius": 1, "velocity": f"0 0 {-v}",
            "mass": 1, "youngs": youngs, "restitution": 0.8, "yield": yield_stress, "cells": cells}
    plate = {"name": "plate", "type": "mesh", "mass": 10, "youngs": youngs, "restitution": 0.8, "cells": plate_cells,
             "fixed": "yes", "vertex": [f"{x} {y} {z}" for z in (0.5, 0.8) for x, y in ((0.8, 0.8), (3.2, 0.8), (3.2, 3.2), (0.8, 3.2))],
             "face": ["1 4 3 2", "5 6 7 8", "1 2 6 5", "2 3 7 6", "3 4 8 7", "4 1 5 8"]}
    return parse(scene_text([plate, ball], dim=3, extents=(0, 0, 0, 4, 4, 4)))


def flattening(cells):
    sim = Simulation(ball_on_plate(cells), engine="numpy")
    eng = sim.engine
    ball = eng.g_of_pid[next(p for o, p in zip(eng.objs, eng.obj_pids) if o.name == "ball")]
    e0, worst, touched = eng.energy(), 0.0, False
    while sim.state.time < 0.6:
        sim.step()
        worst = max(worst, eng.energy() / e0 - 1)
        pairs = eng.measure().colliding_pairs
        touched = touched or pairs > 0
        if touched and not pairs:
            break
    assert worst <= 1e-9 and eng.qd[2, ball].mean() > 0          # it bounced, and lost energy only
    return (2.0 - float(np.ptp(eng.q[2, ball]))) / 2.0


def test_dent_depth_converges_with_cells():
    """The dent's depth as the spacing halves: measured 19.1%, 14.7%, 11.9% of
    the diameter at 8, 16, 32 cells (12.8% at 24), each change smaller than
    the one before by a factor near 0.65 (the first order a spacing-sized
    contact zone gives), so the depth has a limit, about 7%."""
    depth = {cells: flattening(cells) for cells in (8, 16, 32)}
    assert all(d > 0.05 for d in depth.values()), depth
    first, second = depth[8] - depth[16], depth[16] - depth[32]
    assert 0 < second < 0.8 * first, depth


# -- toughness -----------------------------------------------------------------------

def notched_strip(cells, toughness=0.05, pull=1.5):
    """A strip 20 x 4 (Y = 1000, e = 1) cut across half its width at its middle,
    its two halves pulled apart by a uniform stretching velocity (ends at ±pull)."""
    obj = {"name": "strip", "type": "polygon", "mass": 1, "youngs": 1000, "restitution": 1, "toughness": toughness,
           "cells": cells, "vertex": ["1 1", "21 1", "21 5", "1 5"]}
    world = build_world(parse(scene_text([obj], extents=(0, 0, 22, 6))), {})
    world.make_nodes()
    (strip,) = list(world.objects)
    l = strip.spacing
    xs = sorted({round(p.pos[0], 9) for p in strip.particles()})
    plane = xs[len(xs) // 2 - 1] + 0.5 * l
    across = [s for s in strip.springs() if (s.a.pos[0] < plane) != (s.b.pos[0] < plane)]
    check = SpringCheck(world, RunState())
    for s in across:
        if min(s.a.pos[1], s.b.pos[1]) < 3 - 1e-9:          # the pre-crack: the lower half
            check.break_spring(s)
    for p in strip.particles():
        p.vel[0] = pull * (p.pos[0] - 11.0) / 10.0
        p.cls = AFFECTED_OF[p.cls]
    return world, len(across) - check.state.broken


def test_toughness_is_the_energy_per_unit_crack_length():
    """Pulled apart, the ligament (2 of the strip's 4 width) breaks along the
    plane of the pre-crack, and the energy that went into it, the drop of the
    total energy (e = 1: nothing else takes any), is G per unit length.  The
    lattice's two faces bounding the ligament miss the diagonals an infinite
    lattice would have across them, so the measure converges from below as
    the spacing shrinks: measured 0.0415, 0.0447, 0.0469 at 40, 80, 160 cells
    (160 is 8 s on numpy, left out here)."""
    engine = "numpy"      # 8x the time on the linked engine, whose fracture test_engines holds to this one
    toughness = {}
    for cells in (40, 80):
        world, ligament_springs = notched_strip(cells)
        eng = make_engine(engine, world)
        e0 = eng.energy()
        while len(world.objects) == 1 and eng.state.time < 1.0:
            eng.advance(1.0)
        assert len(world.objects) == 2
        assert eng.state.broken == ligament_springs      # a clean crack: just the springs across the ligament
        toughness[cells] = (e0 - eng.energy()) / 2.0
    assert toughness[40] == pytest.approx(0.05, rel=0.2), toughness
    assert toughness[80] == pytest.approx(0.05, rel=0.12), toughness
    assert toughness[40] < toughness[80] < 0.05, toughness          # converging from below
