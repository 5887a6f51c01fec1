"""Builders for small worlds and scenes used by several test modules."""

import math

import numpy as np

from acme_classic.classes import PERIPHERAL
from acme_classic.creation import Grid
from acme_classic.engines import make_engine
from acme_classic.model import World
from acme_classic.objects import define_object
from acme_classic.scene import Scene, ObjectSpec, parse_scene_text


def scene_text(objects, dim=2, extents=None, **globals_):
    """Scene file text from a list of object dicts (attribute -> value)."""
    extents = extents or ((0, 0, 40, 40) if dim == 2 else (0, 0, 0, 40, 40, 40))
    lines = ["extents " + " ".join(str(x) for x in extents)]
    for key, value in globals_.items():
        lines.append(f"{key} {value}")
    for obj in objects:
        obj = dict(obj)
        lines.append(f"object {obj.pop('name')}")
        for key, value in obj.items():
            if isinstance(value, list):
                for item in value:
                    lines.append(f"  {key} {item}")
            else:
                lines.append(f"  {key} {value}")
        lines.append("end")
    return "\n".join(lines) + "\n"


def circle(name, center, radius, velocity=(0, 0), cells=10, **kw):
    obj = {"name": name, "type": "circle", "velocity": f"{velocity[0]} {velocity[1]}",
           "color": "200 50 50", "mass": 1, "youngs": 300, "restitution": 0.8, "cells": cells,
           "center": f"{center[0]} {center[1]}", "radius": radius}
    obj.update(kw)
    return obj


def grid_world(objects, dim=2, size=10.0, fraction=0.5, voxels=4, **methods):
    """A world of tiny hand-made lattices, built as ``build_world`` builds
    one (a classified grid, ``define_object``, ``World.make_nodes``), for the
    experiments no scene file can set up.  ``objects``: dicts with ``cells``
    (an array of grid classes), ``origin``, ``spacing``, ``mass``, ``youngs``,
    ``restitution`` and optional ``velocity``.  Returns the world, nodes made."""
    scene = Scene(path="<grid world>", dim=dim, lo=(0.0,) * dim, hi=(size,) * dim, fraction=fraction, voxels=voxels)
    chosen = {"integrator": "verlet", "damping": "hysteretic", "timestep": "stable", "springs": "axial"}
    chosen.update(methods)
    world = World(scene, chosen)
    first_pid = 0
    for i, o in enumerate(objects):
        spec = ObjectSpec(name=o.get("name", f"o{i}"), line=0, type=0, velocity=tuple(o.get("velocity", (0.0,) * dim)),
                          spin=(0.0,) * (1 if dim == 2 else 3), mass=o["mass"], youngs=o["youngs"],
                          restitution=o["restitution"], cells=2)
        grid = Grid(origin=tuple(o["origin"]), spacing=o["spacing"], cell=np.asarray(o["cells"], dtype=np.int8))
        obj = define_object(spec, grid, i, first_pid, world.diagonal)
        first_pid += obj.n_particles
        world.objects.append(obj)
    world.next_oid = len(objects)
    world.d_t = max(obj.spacing for obj in world.objects)
    world.make_nodes()
    return world


def point_pair_world(speed, restitution, k=1000.0, mass=1.0, damping="hysteretic",
                     integrator="verlet", gap=0.2, dim=2):
    """Two one-particle objects approaching head on along x, one bumper
    spring between them when closer than d_t = 1 (k = Y·l with l = 1)."""
    start = 5.0 - 0.5 - gap / 2
    one = np.full((1,) * dim, PERIPHERAL)
    objects = [{"cells": one, "origin": (x,) + (5.0,) * (dim - 1), "spacing": 1.0, "mass": mass, "youngs": k,
                "restitution": restitution, "velocity": (v,) + (0.0,) * (dim - 1)}
               for x, v in ((start, speed / 2), (10.0 - start, -speed / 2))]
    return grid_world(objects, dim=dim, damping=damping, integrator=integrator)


def relative_velocity(eng):
    (_, va), (_, vb) = eng.particle_state(0), eng.particle_state(1)
    return vb[0] - va[0]


def distance(eng):
    (pa, _), (pb, _) = eng.particle_state(0), eng.particle_state(1)
    return math.dist(pa, pb)


def bounce(engine_name, speed, restitution, dt, **kw):
    """Run a pair through one bounce at fixed dt; (v_in, v_out, engine)."""
    world = point_pair_world(speed, restitution, **kw)
    eng = make_engine(engine_name, world)
    v_in = relative_velocity(eng)
    for _ in range(10_000_000):
        eng.advance(dt)
        if distance(eng) > 1.001 and relative_velocity(eng) > 0:     # (no bumper past d_t = 1)
            break
    return v_in, relative_velocity(eng), eng


def parse(text):
    return parse_scene_text(text, "scene.dat")


def rods_scene(cells, speed=1.0, length=20.0, width=2.0, youngs=100.0, restitution=1.0, mass=1.0, **globals_):
    """Two identical rods, end on, approaching at ``speed`` each."""
    l = length / cells
    gap = 1.5 * l
    x0 = 5.0
    rods = []
    for name, start, v in (("a", x0, speed), ("b", x0 + length + gap, -speed)):
        rods.append({"name": name, "type": "polygon", "velocity": f"{v} 0", "color": "200 200 200",
                     "mass": mass, "youngs": youngs, "restitution": restitution, "cells": cells,
                     "vertex": [f"{start} 10", f"{start + length} 10", f"{start + length} {10 + width}",
                                f"{start} {10 + width}"]})
    return scene_text(rods, extents=(0, 0, 2 * length + 10 + gap, 2 * width + 20), **globals_)


def contact_time(sim, limit=200000):
    """Simulated time from the first interval with colliding pairs to the
    first without after it."""
    start = None
    for _ in range(limit):
        sim.step()
        pairs = sim.engine.measure().colliding_pairs
        if pairs and start is None:
            start = sim.state.time - sim.state.dt
        elif start is not None and not pairs:
            return sim.state.time - 0.5 * sim.state.dt - start
    raise AssertionError("contact did not end")


def rod_length(sim):
    """The length the first rod's particles stand for: its columns of
    particles × l (cells + 1 columns under ``cutter thesis``, whose nodes sit
    on both end faces; cells under ``exact``, at the cells' centres)."""
    sim.engine.sync()
    obj = sim.world.objects.head
    xs = [p.pos[0] for p in obj.particles()]
    return max(xs) - min(xs) + obj.spacing


def rod_wave_speed(sim):
    """c = l·sqrt(k/m) for the axial springs of the first rod (k = Y·l)."""
    obj = sim.world.objects.head
    m = obj.mass / obj.n_particles
    return obj.spacing * math.sqrt(obj.material.youngs * obj.spacing / m)


def collide_frames(text, precision="double", t_max=0.6):
    """Step a head-on pair (numpy engine, ``sleep off``) through its collision
    until it parts or t_max: (positions of every interval, largest energy
    over the start, relative x velocity b − a after, parted, the simulation)."""
    from acme_classic.simulation import Simulation
    sim = Simulation(parse(text), engine="numpy", precision=precision, methods={"sleep": "off"})
    eng = sim.engine
    e0, emax, touched, pairs, frames = eng.energy(), 0.0, False, 0, []
    while sim.state.time < t_max:
        sim.step()
        emax = max(emax, eng.energy())
        frames.append(eng.q[:, eng.g_of_pid].copy())
        pairs = len(eng.pairs[0])
        touched = touched or pairs > 0
        if touched and not pairs:
            break
    va, vb = (float(np.average(eng.qd[0, eng.g_of_pid[p]])) for p in eng.obj_pids)
    return frames, emax / e0, vb - va, touched and not pairs, sim
