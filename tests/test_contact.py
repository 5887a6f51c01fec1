"""contact.py and the two contacts (issue 12): the laws against their array
twins; the thesis's bumpers failing where impacts are hard (hollows to sink
into, spheres that lock) and the smoothed bumpers holding; brittle impacts
that put no energy in; the start and the breaks storing nothing."""

import math

import numpy as np
import pytest

from acme_classic import contact
from acme_classic.classes import AFFECTED_OF
from acme_classic.fracture import SpringCheck, separate_broken_objects
from acme_classic.engines import make_engine
from acme_classic.model import build_world
from acme_classic.scene import parse_scene_text
from acme_classic.simulation import Simulation
from acme_classic.state import RunState

from helpers import parse, scene_text


# -- the laws ---------------------------------------------------------------------

def test_kernel_weights_and_young_rules_equal_their_array_twins():
    q = np.concatenate([np.linspace(0, 1.2, 2001), [0.5, 1.0, 0.0]])
    w, d1, d2 = contact.kernel_array(q)
    for i, x in enumerate(q):
        assert (w[i], d1[i], d2[i]) == contact.kernel(float(x))
    r = np.linspace(0.0, 2.5, 777)
    for dim, spacing in ((2, 1.0), (3, 0.7)):
        arrays = contact.weights_array(r, spacing, dim)
        for i, x in enumerate(r):
            assert tuple(a[i] for a in arrays) == contact.weights(float(x), spacing, dim)
    rng = np.random.default_rng(5)
    off, s = rng.uniform(-0.2, 0.5, 500), rng.uniform(-0.5, 0.5, 500)
    assert all(contact.young_offset_array(off, s)[i] == contact.young_offset(off[i], s[i]) for i in range(500))
    rest, d = rng.uniform(0, 1, 500), rng.uniform(0, 1.5, 500)
    assert all(contact.young_rest_array(rest, d, 1.0)[i] == contact.young_rest(rest[i], d[i], 1.0) for i in range(500))


def face(dim, n=6, layers=4):
    r = np.arange(-n, n + 1)
    pts = np.stack([g.ravel() for g in np.meshgrid(*([r] * (dim - 1)), indexing="ij")], axis=1)
    return np.concatenate([np.c_[pts, np.full(len(pts), -z)] for z in range(layers)]).astype(float)


def rest_height(dim, lateral, law):
    """How far above a flat lattice face (spacing 1) a particle comes to rest
    under a light load: where the face first pushes it with 2% of k·l."""
    pts = face(dim)
    for h in np.linspace(1.2, -0.5, 3401):
        x = np.array(list(lateral) + [h])
        if law(pts, x) >= 0.02:
            return h
    return -math.inf


def point_bumpers(pts, x):           # (5.3): k (d_t - d) along each line, d_t = 1, k = 1
    d = x - pts
    r = np.sqrt((d * d).sum(1))
    return float((np.where(r < 1, 1 - r, 0) * d[:, -1] / r).sum())


def smoothed(pts, x):                # the smoothed bumper's push, k = 1: s · ds/dh
    dim = len(x)
    d = x - pts
    r = np.sqrt((d * d).sum(1))
    w, w1, _ = contact.weights_array(r, 1.0, dim)
    s = contact.depth(w.sum(), 1.0, dim)
    return float(max(s, 0.0) * (w1 * d[:, -1] / r).sum())


@pytest.mark.parametrize("dim,hollow,point_sink", [(2, (0.5,), 0.12), (3, (0.5, 0.5), 0.27)])
def test_point_bumpers_have_hollows_the_smoothed_surface_has_not(dim, hollow, point_sink):
    """The 1991 failure at its root: over the hollow between a face's
    particles a particle sinks deeper before point bumpers push; the smoothed
    surface is flat and lies one spacing out, like the point bumpers over a particle."""
    top = (0.0,) * (dim - 1)
    sink = rest_height(dim, top, point_bumpers) - rest_height(dim, hollow, point_bumpers)
    assert sink > point_sink
    smooth_top, smooth_hollow = rest_height(dim, top, smoothed), rest_height(dim, hollow, smoothed)
    assert abs(smooth_top - smooth_hollow) < 0.01
    assert smooth_top == pytest.approx(rest_height(dim, top, point_bumpers), abs=0.03)


def test_constants_are_the_levels_of_a_lattice():
    """φ = 1 at a node of a full lattice, φ_c one spacing above a face, where the
    depth is 0 and grows as fast as the particle goes in."""
    for dim in (2, 3):
        _, phic, gc = contact.CONSTANTS[dim]
        full = face(dim, layers=13) + np.r_[[0.0] * (dim - 1), 6.0]
        pts = face(dim, layers=6)

        def phi(points, h):
            x = np.r_[[0.0] * (dim - 1), h]
            return contact.weights_array(np.sqrt(((points - x) ** 2).sum(1)), 1.0, dim)[0].sum()
        assert phi(full, 0.0) == pytest.approx(1.0, rel=1e-9)
        assert phi(pts, 1.0) == pytest.approx(phic, rel=1e-9)
        assert contact.depth(phi(pts, 1.0), 1.0, dim) == pytest.approx(0.0, abs=1e-12)
        assert contact.depth(phi(pts, 0.999), 1.0, dim) == pytest.approx(0.001, rel=2e-3)   # slope 1 at onset


# -- spheres that lock ----------------------------------------------------------------

def sphere_pair(cells, e=1.0, v=26.0, r=30.0, contact_method="all", shift=0.0):
    """The issue's spheres: radius 30, mass 1000, Y = 10⁴ (c ≈ 1,063), head on at
    ±v (±26: 4.9% of c relative), 1.5 spacings apart."""
    l = 2 * r / cells
    a, b = (2.5 * r, 2 * r, 2 * r), (4.5 * r + 1.5 * l, 2 * r + shift * l, 2 * r + shift * l)
    objs = [{"name": n, "type": "sphere", "center": " ".join(map(str, c)), "radius": r, "velocity": f"{u} 0 0",
             "mass": 1000, "youngs": 10000, "restitution": e, "cells": cells}
            for n, c, u in (("a", a, v), ("b", b, -v))]
    return scene_text(objs, dim=3, extents=(0, 0, 0, 8 * r, 4 * r, 4 * r), contact=contact_method), l


def collide(text, t_max=0.6):
    """Step through the collision: (parted, restitution, closest approach / l,
    largest energy / start)."""
    sim = Simulation(parse(text), engine="numpy")
    e0, emax, closest, touched = sim.engine.energy(), 0.0, math.inf, False
    while sim.state.time < t_max:
        sim.step()
        emax = max(emax, sim.engine.energy())
        c = sim.engine.summary.closest
        closest = min(closest, c[0]) if c else closest
        pairs = sim.engine.measure().colliding_pairs
        touched = touched or pairs > 0
        if touched and not pairs:
            break
    eng = sim.engine
    va, vb = (float(np.average(eng.qd[0, eng.g_of_pid[pids]])) for pids in eng.obj_pids)
    return touched and not pairs, (vb - va) / 52.0, closest, emax / e0


def closest_particles(eng, l):
    """The nearest two particles of the two objects, from the positions, in spacings."""
    a, b = (eng.q[:, eng.g_of_pid[pids]].T for pids in eng.obj_pids)
    lo, hi = np.maximum(a.min(0), b.min(0)) - l, np.minimum(a.max(0), b.max(0)) + l
    a, b = a[np.all((a >= lo) & (a <= hi), 1)], b[np.all((b >= lo) & (b <= hi), 1)]
    if not len(a) or not len(b):
        return math.inf
    return min(float(np.sqrt(((a[i:i + 256, None] - b[None]) ** 2).sum(-1)).min()) for i in range(0, len(a), 256)) / l


def test_spheres_part_again_at_5_percent_of_c_and_keep_apart():
    text, _ = sphere_pair(32)
    parted, e, closest, emax = collide(text)
    assert parted and e > 0.97                      # elastic: the bounce keeps its energy
    assert closest > 0.5 and emax < 1.001


def test_the_thesis_contact_lets_the_same_spheres_interpenetrate():
    text, l = sphere_pair(32, contact_method="peripheral")
    sim = Simulation(parse(text), engine="numpy")
    closest = math.inf
    while sim.state.time < 0.3 and closest > 0.1:
        sim.step()
        if sim.state.step % 10 == 0:
            closest = min(closest, closest_particles(sim.engine, l))
    assert closest < 0.1                            # particles of the two spheres nearly meet


def test_sphere_restitution_converges_with_cells_and_none_locks():
    bounces = {}
    for cells in (16, 24, 32):
        parted, e, closest, _ = collide(sphere_pair(cells, e=0.8)[0])
        assert parted and closest > 0.5, cells
        bounces[cells] = e
    assert abs(bounces[32] - bounces[24]) < 0.002, bounces                   # converged to 0.3%
    assert abs(bounces[32] - bounces[24]) < abs(bounces[24] - bounces[16]), bounces   # and converging
    assert all(0.77 < e < 0.8 for e in bounces.values()), bounces           # e = 0.8, less lattice ringing


# -- brittle impacts -----------------------------------------------------------------

def brittle_pair(dim, v, cells, r=7.0, fracture=0.1, engine="numpy"):
    l = 2 * r / cells
    typ = "circle" if dim == 2 else "sphere"
    centres = [(2.5 * r,) + (2 * r,) * (dim - 1), (4.5 * r + 1.5 * l,) + (2 * r,) * (dim - 1)]
    objs = [{"name": n, "type": typ, "center": " ".join(map(str, c)), "radius": r,
             "velocity": " ".join([str(u)] + ["0"] * (dim - 1)), "mass": 1, "youngs": 300, "restitution": 1,
             "fracture": fracture, "cells": cells} for n, c, u in (("a", centres[0], v), ("b", centres[1], -v))]
    ext = (0, 0, 8 * r, 4 * r) if dim == 2 else (0, 0, 0, 8 * r, 4 * r, 4 * r)
    return Simulation(parse(scene_text(objs, dim=dim, extents=ext)), engine=engine)


def connected(obj):
    seen, stack = {obj.head.id}, [obj.head]
    while stack:
        for q in stack.pop().neighbours:
            if q is not None and q.id not in seen:
                seen.add(q.id)
                stack.append(q)
    return len(seen) == obj.n_particles


def shatter_and_check(sim, t_max):
    m0 = sim.engine.measure()
    e0, worst = sim.engine.energy(), 0.0
    while sim.state.time < t_max:
        sim.step()
        worst = max(worst, sim.engine.energy() / e0 - 1)          # every interval, not only the end
    m = sim.engine.measure()
    assert worst < 0.01, worst                                   # with e = 1 no energy appears
    assert m.particles == m0.particles
    assert sum(o.mass for o in sim.world.objects) == pytest.approx(2.0, rel=1e-12)
    assert np.allclose(m.momentum, m0.momentum, atol=1e-9)
    sim.engine.sync()
    assert all(connected(o) for o in sim.world.objects)          # every piece one lattice
    return sorted((o.n_particles for o in sim.world.objects), reverse=True)


@pytest.mark.parametrize("v", [12, 16, 21.5])
def test_brittle_circles_put_no_energy_in(v, engine):
    """Circles of radius 7, c ≈ 215: springs first break near ±12; ±21.5 is 20% of c."""
    sim = brittle_pair(2, v, 14, engine=engine)
    whole = [o.n_particles for o in sim.world.objects]
    sizes = shatter_and_check(sim, 0.25)
    assert sim.state.broken > 0
    if v == 12:
        assert sizes[:2] == whole                               # cracked, not dust


@pytest.mark.parametrize("v", [25, 45, 65])
def test_brittle_spheres_put_no_energy_in(v):
    """Spheres of radius 7 on 8 cells, c ≈ 656: springs first break near ±25; ±65 is 20% of c."""
    sim = brittle_pair(3, v, 8)
    whole = [o.n_particles for o in sim.world.objects]
    sizes = shatter_and_check(sim, 0.12)
    assert sim.state.broken > 0
    assert sum(sizes[:2]) > 0.8 * sum(sizes)                     # most of the mass in the two big pieces
    if v == 25:
        assert sizes[:2] == whole                               # cracked, not dust


@pytest.mark.parametrize("name", ["shatter", "egg_shell", "walk_rod"])
def test_shipped_brittle_scenes_keep_or_lower_their_energy(name):
    sim = Simulation(parse_scene_text(open(f"input/{name}.dat").read(), name), engine="numpy")
    e0, worst = sim.engine.energy(), 0.0
    for number in range(1, min(sim.frames, 7)):                  # through the first breaks
        sim.advance_frame(number)
        worst = max(worst, sim.engine.energy() / e0 - 1)
    assert sim.state.broken > 0 and worst < 1e-3, worst


def all_particles_closest(eng):
    """The nearest two particles of the whole scene, any objects or pieces, in spacings."""
    q = eng.q[:, eng.g_of_pid[np.concatenate(eng.obj_pids)]].T
    d = np.sqrt(((q[:, None] - q[None]) ** 2).sum(-1))
    np.fill_diagonal(d, math.inf)
    return float(d.min())                            # l = 1 in brittle_pair(r=7, cells=14)


@pytest.mark.parametrize("contact_method", ["peripheral", "all"])
def test_the_thesis_contact_lets_brittle_pieces_pass_through_each_other(contact_method):
    """±20 (19% of c): under (5.3) between peripheral particles only, a particle
    of one piece reaches another piece's interior, where nothing pushes back,
    and passes within a few hundredths of a spacing of its particles (or two
    meet and the run stops); contact between all particles keeps them apart."""
    from acme_classic.errors import UnstableError
    sim = Simulation(brittle_pair(2, 20, 14).scene, engine="numpy", methods={"contact": contact_method})
    closest = math.inf
    try:
        while sim.state.time < 0.25:
            sim.step()
            if sim.state.step % 5 == 0:
                closest = min(closest, all_particles_closest(sim.engine))
    except UnstableError:
        closest = 0.0                                # two particles met
    if contact_method == "peripheral":
        assert closest < 0.1, closest
    else:
        assert closest > 0.3, closest


# -- events that store nothing ------------------------------------------------------------

def test_a_crack_opened_under_compression_stores_no_energy(engine):
    """A beam squeezed to 90% of its length and cut through its middle: the
    cut's two faces are closer than a spacing, inside each other's smoothed
    surfaces and cores, yet the contact that appears stores nothing (energy never
    from nowhere: docs/methods.md, 'What `--classic` restores, and what it does not')."""
    text = scene_text([{"name": "beam", "type": "polygon", "mass": 1, "youngs": 200, "restitution": 1, "cells": 20,
                        "fracture": 0.5, "vertex": ["10 18", "30 18", "30 22", "10 22"]}])
    world = build_world(parse(text), {})
    world.make_nodes()
    (beam,) = list(world.objects)
    for p in beam.particles():
        p.pos[0] = 20.0 + 0.9 * (p.pos[0] - 20.0)
        p.cls = AFFECTED_OF[p.cls]                    # stressed: every spring is worked
    check = SpringCheck(world, RunState())
    for s in [s for s in beam.springs() if (s.a.pos[0] < 20 - 1e-9) != (s.b.pos[0] < 20 - 1e-9)]:
        check.break_spring(s)
    separate_broken_objects(world, check)
    assert len(world.objects) == 2
    springs = sum(0.5 * s.k_comp * (math.dist(s.a.pos, s.b.pos) - s.rest) ** 2 for o in world.objects
                  for s in o.springs())
    eng = make_engine(engine, world)
    e0 = eng.energy()
    assert e0 == pytest.approx(springs, rel=1e-9)     # the faces' overlap stores nothing
    worst, pressed = 0.0, 0
    for _ in range(300):
        eng.advance(1.0)
        worst = max(worst, eng.energy() / e0 - 1)
        pressed = max(pressed, eng.measure().colliding_pairs)
    assert pressed > 0                                # the halves spring back into each other ...
    assert worst < 1e-3                               # ... and no energy comes of it
