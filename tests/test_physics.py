"""Physics of the core model, written once and run against every engine
(the ``engine`` fixture): momentum, deformation, rebound, restitution of the
hysteretic bumper spring, energy with verlet, the voxel-list invariant."""

import math

import pytest

from acme_classic.classes import COLLIDING, peripheral
from acme_classic.simulation import Simulation

from helpers import bounce, circle, parse, scene_text


def head_on(cells=8, **kw):
    return parse(scene_text([circle("left", (14, 20), 4, (2, 0), cells=cells, **kw),
                             circle("right", (26, 20), 4, (-2, 0), cells=cells, color="50 50 200", **kw)]))


def mean_velocity(obj):
    ps = list(obj.particles())
    return [sum(p.vel[i] for p in ps) / len(ps) for i in range(obj.dim)]


def max_strain(obj):
    return max(abs(math.dist(s.a.pos, s.b.pos) - s.rest) / s.rest for s in obj.springs())


def check_voxel_lists(world):
    """Every particle the lists hold (peripheral ones; all under contact all)
    is in exactly one list, its own voxel's; no other particle is in one."""
    counts = world.voxels.count()
    for obj in world.objects:
        for p in obj.particles():
            if peripheral(p.cls) or world.voxels.all_particles:
                assert counts.get(p.id) == 1, f"particle {p.id} in {counts.get(p.id)} voxel lists"
                assert p.voxel == world.voxels.voxel_of(p.pos)
            else:
                assert p.id not in counts


class TestCollision:
    def test_head_on_collision(self, engine):
        sim = Simulation(head_on(), engine=engine)
        sim.engine.sync()                  # the numpy engine makes particle nodes on first sync
        w = sim.world
        left, right = list(w.objects)
        p0 = sim.engine.measure().momentum
        mass = sum(p.mass for p in w.particles())
        assert mass == pytest.approx(2.0, rel=1e-12)
        saw_contact = False
        strain = {"left": 0.0, "right": 0.0}
        for _ in range(4000):
            sim.step()
            sim.engine.sync()
            if sim.engine.measure().colliding_pairs:
                saw_contact = True
                for obj in w.objects:
                    strain[obj.name] = max(strain[obj.name], max_strain(obj))
                check_voxel_lists(w)
            m = sim.engine.measure().momentum
            # momentum is conserved to rounding error, every step
            assert all(abs(a - b) < 1e-12 for a, b in zip(m, p0)), (m, p0)
            if saw_contact and not sim.engine.measure().colliding_pairs and sim.state.time > 1.5:
                break
        assert saw_contact, "the collision was never detected"
        assert strain["left"] > 0.01 and strain["right"] > 0.01, strain   # both deform
        assert mean_velocity(left)[0] < -0.5 and mean_velocity(right)[0] > 0.5   # and move apart
        check_voxel_lists(w)

    def test_voxel_lists_after_every_update(self, engine):
        sim = Simulation(head_on(cells=6), engine=engine)
        for _ in range(300):
            sim.step()
            sim.engine.sync()
            check_voxel_lists(sim.world)

    def test_colliding_particles_are_peripheral_pairs(self, engine):
        sim = Simulation(head_on(cells=6), engine=engine)
        while not sim.engine.measure().colliding_pairs:
            sim.step()
        sim.engine.sync()
        colliding = [p for p in sim.world.particles() if p.cls == COLLIDING]
        assert colliding and all(p in set(sim.world.objects.head.peripherals()) or
                                 p in set(sim.world.objects.tail.peripherals()) for p in colliding)
        d_t = sim.world.d_t
        left, right = list(sim.world.objects)
        for p in colliding:
            other = right if p.obj is left else left
            assert min(math.dist(p.pos, q.pos) for q in other.peripherals()) < d_t


class TestBumperSpring:
    """A particle pair on one bumper spring (docs/methods.md, 'Damping')."""

    @pytest.mark.parametrize("e", [0.3, 0.5, 0.8, 0.95])
    def test_hysteretic_restitution_is_e(self, engine, e):
        # The numpy engine at the two ends of the range and at 5x the interval (its per-interval
        # overhead makes this 2-particle bounce 10x the linked engine's time; at dt = 2e-4 the
        # restitution is within 1e-7 of e as well); the linked engine at every e.
        if engine == "numpy" and e in (0.5, 0.8):
            pytest.skip("the numpy engine is checked at e = 0.3 and 0.95 (the same law; test_laws holds the twins)")
        v_in, v_out, _ = bounce(engine, 1.0, e, dt=2e-4 if engine == "numpy" else 4e-5)
        assert v_out / -v_in == pytest.approx(e, abs=1e-6)

    def test_elastic_verlet_keeps_energy(self, engine):
        v_in, v_out, _ = bounce(engine, 1.0, 1.0, dt=3e-4)
        assert (v_out / v_in) ** 2 == pytest.approx(1.0, abs=1e-4)

    def test_thesis_damping_takes_no_energy_out(self, engine):
        """(5.9) chooses k by the sign of the displacement: a bumper spring is
        always compressed, so it is an ideal spring and e has no effect."""
        v_in, v_out, _ = bounce(engine, 1.0, 0.5, dt=3e-4, damping="thesis")
        assert v_out / -v_in == pytest.approx(1.0, abs=1e-4)


class TestExtensions:
    def test_ball_dropped_on_fixed_floor_bounces(self, engine):
        text = scene_text([
            {"name": "floor", "type": "polygon", "mass": 10, "youngs": 300, "restitution": 0.8, "cells": 40,
             "fixed": "yes", "vertex": ["2 1", "38 1", "38 3", "2 3"]},
            circle("ball", (20, 8), 3, (0, 0), cells=8),
        ], gravity="0 -9.8")
        sim = Simulation(parse(text), engine=engine)
        sim.engine.sync()                  # the numpy engine makes particle nodes on first sync
        floor, ball = list(sim.world.objects)
        floor_pos = [list(p.pos) for p in floor.particles()]
        lowest, rebound = math.inf, False
        for _ in range(5000):
            sim.step()
            sim.engine.sync()
            y = min(p.pos[1] for p in ball.particles())
            lowest = min(lowest, y)
            if mean_velocity(ball)[1] > 1.0:
                rebound = True
                break
        assert rebound, "the ball never bounced"
        assert lowest > 3.0, "the ball went into the floor"
        assert [list(p.pos) for p in floor.particles()] == floor_pos      # fixed: never moves

    def test_wall_boundary_keeps_particles_in_the_box(self, engine):
        text = scene_text([circle("ball", (35, 20), 3, (6, 0), cells=6)], boundary="wall")
        sim = Simulation(parse(text), engine=engine)
        while sim.state.time < 3.0:            # one bounce off the right wall, not yet at the left one
            sim.step()
        sim.engine.sync()
        (ball,) = list(sim.world.objects)
        assert mean_velocity(ball)[0] < -1.0
        assert all(p.pos[0] < 40 for p in ball.particles())
