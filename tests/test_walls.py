"""``boundary wall``: nothing leaves the box.

Held to, on both engines: every particle of a movable object meets the walls
(not only the peripheral ones: a crushed lattice or a piece brings interior
particles to a wall first); a particle a load drives past a wall's plane is
stopped on it (``contact.wall_stop``); and brittle objects shattered inside
walls keep every particle inside the extents in every frame.
"""

import numpy as np
import pytest

from acme_classic import checks, contact
from acme_classic.classes import AFFECTED_OF, INTERIOR, PERIPHERAL
from acme_classic.engines import make_engine
from acme_classic.frames import list_frames, read_frame
from acme_classic.simulation import Simulation

from helpers import grid_world, parse, scene_text


# -- the mechanism, on a hand-made world ------------------------------------------

def walled(objects, **kw):
    world = grid_world(objects, **kw)
    world.boundary = "wall"
    return world


def acceleration(eng, pid):
    if hasattr(eng, "g_of_pid"):
        return eng.a[:, eng.g_of_pid[pid]].tolist()
    return next(p.acc for p in eng.world.particles() if p.id == pid)


def block(y0):
    """A 3 x 3 block (spacing 1, one particle of mass 1 per node, k = 100),
    its one interior particle (pid 4) moved to height ``y0`` above the floor."""
    cells = np.full((3, 3), PERIPHERAL)
    cells[1, 1] = INTERIOR
    obj = {"cells": cells, "origin": (4.0, 3.0), "spacing": 1.0, "mass": 9.0, "youngs": 100.0, "restitution": 1.0}
    return obj, y0


def block_world(y0, boundary):
    """``block`` in a box with walls or open, every particle affected (its
    springs act in both, so the walls are the only difference)."""
    obj, _ = block(y0)
    world = walled([obj]) if boundary == "wall" else grid_world([obj])
    for p in world.particles():
        if p.id == 4:
            assert p.cls == INTERIOR
            p.pos[1] = y0
        p.cls = AFFECTED_OF[p.cls]
    return world


def test_the_walls_push_an_interior_particle_too(engine):
    """The block's interior particle pressed into the floor's bumper (gap 0.3,
    rest d_t/2 = 0.5): the wall pushes it out with k·(rest − gap)/m, as it
    would a peripheral one (before: only peripheral particles met the walls)."""
    accel = {}
    for boundary in ("open", "wall"):
        eng = make_engine(engine, block_world(0.3, boundary))
        eng.evaluate()
        accel[boundary] = acceleration(eng, 4)
    k, m = 100.0, 1.0
    assert accel["wall"][1] - accel["open"][1] == pytest.approx(k * (0.5 - 0.3) / m, rel=1e-12)
    assert accel["wall"][0] == accel["open"][0]


@pytest.mark.parametrize("axis, side, start, velocity, stopped", [
    (1, 0, (5.0, -0.2), (2.0, -3.0), (2.0, 0.0)),       # under the floor, moving down and right
    (0, 1, (10.3, 5.0), (4.0, 1.0), (0.0, 1.0)),         # past the right wall, moving out
    (1, 0, (5.0, -0.2), (2.0, 3.0), (2.0, 3.0)),         # under the floor, already coming back
])
def test_a_particle_past_a_wall_is_stopped_on_its_plane(engine, axis, side, start, velocity, stopped):
    """A lone particle found past a wall's plane (a load drove it through the
    wall's bumper) is put on the plane, its velocity into the wall taken
    away, the rest kept; the bumper, fully pressed, then pushes it in."""
    one = np.full((1, 1), PERIPHERAL)
    world = walled([{"cells": one, "origin": start, "spacing": 1.0, "mass": 1.0, "youngs": 100.0,
                     "restitution": 0.5, "velocity": velocity}])
    eng = make_engine(engine, world)
    eng.evaluate()
    pos, vel = eng.particle_state(0)
    on_plane = list(start)
    on_plane[axis] = (0.0, 10.0)[side]
    assert list(pos) == on_plane and list(vel) == list(stopped)
    push = acceleration(eng, 0)[axis]
    assert push == pytest.approx((1 if side == 0 else -1) * 100.0 * 0.5, rel=1e-12)     # k·d_t/2 inwards
    for _ in range(20):
        eng.advance(1e-3)
        pos, _ = eng.particle_state(0)
        assert 0.0 <= pos[axis] <= 10.0


def test_the_wall_rules_equal_their_array_twins():
    codes = np.arange(9, dtype=np.int8)
    assert contact.wall_class_array(codes).tolist() == [contact.wall_class(int(c)) for c in codes]
    assert contact.wall_class_array(codes).dtype == codes.dtype
    v = np.array([-2.0, -0.0, 0.0, 3.0])
    for side in (0, 1):
        assert contact.wall_stop_array(v, side).tolist() == [contact.wall_stop(float(x), side) for x in v]


# -- brittle objects shattered inside walls -----------------------------------------

def plate_and_ball(v, dim=2, cells=12, gravity=100.0):
    """A brittle plate (fracture 0.05) lying on the floor, a stiff ball six
    times its mass just above it, thrown down at ``v``; strong gravity loads
    the pieces onto the floor within a tenth of a second (the 1-particle chips
    under the ball are what the floor's bumper alone could not hold)."""
    length, thick, r = (8.0, 1.0, 1.5) if dim == 2 else (3.0, 1.0, 1.0)
    lp, lb = length / cells, 2 * r / (6 if dim == 2 else 4)
    y0 = 0.6 * lp
    mid = 0.5 + length / 2
    plate = {"name": "plate", "mass": 2, "youngs": 1000, "restitution": 0.5, "fracture": 0.05, "cells": cells}
    ball = {"name": "ball", "radius": r, "mass": 6, "youngs": 6000, "restitution": 0.8,
            "cells": 6 if dim == 2 else 4}
    if dim == 2:
        plate.update(type="polygon", vertex=[f"0.5 {y0}", f"{length + 0.5} {y0}", f"{length + 0.5} {y0 + thick}",
                                             f"0.5 {y0 + thick}"])
        ball.update(type="circle", center=f"{mid} {y0 + thick + r + lb}", velocity=f"0 {-v}")
        extents, g = (0, 0, length + 1, 3 * r + thick + 2), f"0 {-gravity}"
    else:
        lo, hi, top = 0.5, length + 0.5, y0 + thick
        corners = [(x, y, z) for z in (y0, top) for x, y in ((lo, lo), (hi, lo), (hi, hi), (lo, hi))]
        plate.update(type="mesh", vertex=[" ".join(map(str, c)) for c in corners],
                     face=["1 4 3 2", "5 6 7 8", "1 2 6 5", "2 3 7 6", "3 4 8 7", "4 1 5 8"])
        ball.update(type="sphere", center=f"{mid} {mid} {top + r + lb}", velocity=f"0 0 {-v}")
        extents, g = (0, 0, 0, length + 1, length + 1, 3 * r + thick + 2), f"0 0 {-gravity}"
    return scene_text([plate, ball], dim=dim, extents=extents, boundary="wall", gravity=g)


def wave_speed(dim, **kw):
    """c of the slower lattice, as the model has it (``SimObject.wave_speed``)."""
    return min(o.wave_speed for o in Simulation(parse(plate_and_ball(0.0, dim, **kw))).world.objects)


def shatter_in_walls(tmp_path, engine, fraction, dim, t_end, **kw):
    c = wave_speed(dim, **kw)
    text = plate_and_ball(fraction * c, dim, **kw).replace("extents", f"frames {round(t_end / 0.01) + 1}\n"
                                                                      "frame_time 0.01\nextents", 1)
    sim = Simulation(parse(text), engine=engine)
    assert not checks.fast_pairs(sim.world.objects)            # within the tested range at the start
    start = sim.world.particle_count()
    sim.run(str(tmp_path))
    lo, hi = np.asarray(sim.world.lo), np.asarray(sim.world.hi)
    frames = list_frames(str(tmp_path))
    assert len(frames) == round(t_end / 0.01) + 1
    for path in frames:
        frame = read_frame(path)
        pts = np.concatenate([positions for _, _, positions in frame.objects])
        assert len(pts) == start, (path, len(pts), start)                    # every particle, every frame
        assert np.all((pts >= lo) & (pts <= hi)), (path, float(np.max(np.maximum(lo - pts, pts - hi))))
    assert not [k for k in sim.warnings if k.startswith("left ")]
    return sim


@pytest.mark.parametrize("engine_name, fraction, t_end", [("numpy", 0.05, 0.17), ("linked", 0.1, 0.15),
                                                          ("numpy", 0.199, 0.12)])
def test_shattered_plate_keeps_every_particle_inside_the_walls(tmp_path, engine_name, fraction, t_end):
    """2D, 5% to 20% of c at the start (gravity adds on the way down): the
    plate breaks into many pieces, chips of one particle among them, and the
    ball presses them onto the floor.  Before, a chip went through the floor
    (by t = 0.16, 0.14, 0.10) and was dropped as 'left the extents'."""
    sim = shatter_in_walls(tmp_path, engine_name, fraction, 2, t_end)
    sizes = [o.n_particles for o in sim.world.objects]
    assert sim.state.broken > 0 and len(sizes) > 10 and min(sizes) == 1


def test_shattered_plate_keeps_every_particle_inside_the_walls_3d(tmp_path):
    """One tiny 3D case (a box plate of 5 cells, a ball of 4) at 20% of c,
    gravity doubled: before, two particles went through the floor by t = 0.08."""
    sim = shatter_in_walls(tmp_path, "numpy", 0.199, 3, 0.08, cells=5, gravity=200.0)
    assert sim.state.broken > 0 and len(sim.world.objects) > 2
