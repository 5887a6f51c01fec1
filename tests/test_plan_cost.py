"""What ``acme-sim --plan`` (and every run before its first interval) costs on
big scenes: linear in the objects, the vertices and the control points, not
quadratic (model's start checks, plan's first contact, polygon, nurbs, the
flood fill of creation).  Each fast path is held to the plain loop it
replaced, on small random inputs, and each big scene to a deadline that the
quadratic code missed by far."""

import math
import random

import numpy as np
import pytest

from acme_classic.commands import plan
from acme_classic.creation import UNDEFINED, flood_fill, make_grid, region_seeds
from acme_classic.errors import SceneError
from acme_classic.shapes import nurbs
from acme_classic.simulation import prepare

from deadlines import deadline
from helpers import parse, scene_text


def _many_circles(n, **extra):
    side = math.ceil(math.sqrt(n))
    objects = [{"name": f"o{i}", "type": "circle", "mass": 1, "youngs": 1000, "restitution": 0.8, "cells": 8,
                "velocity": f"{(-1) ** i} 0", "center": f"{10 + 30 * (i % side)} {10 + 30 * (i // side)}",
                "radius": 5} for i in range(n)]
    return scene_text(objects, extents=(0, 0, 30 * side + 10, 30 * side + 10), **extra)


def test_the_plan_of_300_objects_takes_a_second_not_half_a_minute():
    """Every pair of objects was looked at with numpy calls of its own (the
    overlap checks, the first contact): 300 objects took 22 s."""
    text = _many_circles(300, frame_time=0.1, frames=3)
    with deadline(10, "the plan of 300 objects"):
        sim = prepare(parse(text))
        est = plan.estimate(sim)
    assert est.particles == sum(o.n_particles for o in sim.world.objects) == 300 * est.objects[0].particles
    assert "no contact foreseen" in est.timeline        # 30 apart, closing at 2 for 0.2: none
    # The last two of them overlapping is still found, and named.
    crowded = text.replace("center 340 490", "center 316 490")      # o299 onto o298
    with pytest.raises(SceneError, match="objects 'o298' and 'o299' overlap at the start"):
        prepare(parse(crowded))


def test_the_first_contact_is_the_pair_loops():
    """plan._first_contact (every pair at once) against the pair and wall loop it replaced."""
    from acme_classic.model import build_world
    rng = random.Random(5)

    def by_loops(world):
        objs = list(world.objects)
        g = np.array(world.gravity)
        boxes = [(p.min(0), p.max(0), np.array(o.spec.velocity), o.fixed)
                 for o in objs for p in [o.grid.nodes(o.grid.cell != UNDEFINED)[1]]]
        best = math.inf
        for o, (lo, hi, v, fixed) in zip(objs, boxes):
            if not fixed and world.scene.boundary != "open":
                for axis in range(len(lo)):
                    for gap, sign in ((lo[axis] - world.lo[axis], -1.0), (world.hi[axis] - hi[axis], 1.0)):
                        best = min(best, plan._time_to_close(gap - world.d_t, sign * v[axis], sign * g[axis]))
        for i in range(len(objs)):
            for j in range(i + 1, len(objs)):
                (lo_a, hi_a, va, fa), (lo_b, hi_b, vb, fb) = boxes[i], boxes[j]
                if fa and fb:
                    continue
                gap = np.maximum(lo_b - hi_a, lo_a - hi_b)
                axis = int(np.argmax(gap))
                side = 1.0 if lo_b[axis] - hi_a[axis] >= lo_a[axis] - hi_b[axis] else -1.0
                accel = side * ((0 if fa else g[axis]) - (0 if fb else g[axis]))
                best = min(best, plan._time_to_close(gap[axis] - world.d_t, side * (va[axis] - vb[axis]), accel))
        return best

    for _ in range(25):
        objects = [{"name": f"o{k}", "type": "circle", "mass": 1, "youngs": 100, "restitution": 0.8, "cells": 6,
                    "center": f"{20 + 35 * k} {rng.uniform(20, 180):.3f}", "radius": f"{rng.uniform(2, 10):.3f}",
                    "velocity": f"{rng.uniform(-3, 3):.3f} {rng.uniform(-3, 3):.3f}",
                    **({"fixed": "yes"} if rng.random() < 0.3 else {})} for k in range(rng.randint(2, 5))]
        extra = {"boundary": rng.choice(["open", "wall"])}
        if rng.random() < 0.5:
            extra["gravity"] = f"{rng.uniform(-1, 1):.3f} {rng.uniform(-3, 0):.3f}"
        world = build_world(parse(scene_text(objects, extents=(0, 0, 200, 200), **extra)), {})
        assert plan._first_contact(world) == by_loops(world)


def test_a_curve_of_2000_control_points_is_cut_in_seconds_and_degree_1000_is_refused():
    """The basis was the full Cox–de Boor recursion over every control point for
    every sample (O(p·n) a point); the band of p + 1 makes it O(p²).  A degree
    past nurbs.MAX_DEGREE is a FILE:LINE error, not minutes of sampling."""
    points = [f"{50 + 40 * math.cos(2 * math.pi * i / 2000):.9f} {50 + 40 * math.sin(2 * math.pi * i / 2000):.9f} 1"
              for i in range(2000)]

    def curve(degree):
        return scene_text([{"name": "c", "type": "curve", "mass": 1, "youngs": 300, "restitution": 0.8,
                            "cells": 20, "degree": degree, "control": points}], extents=(0, 0, 100, 100))
    with deadline(10, "a curve of 2,000 control points"):
        grid = make_grid(parse(curve(nurbs.MAX_DEGREE)).objects[0])
    area = (grid.cell != UNDEFINED).sum() * grid.spacing ** 2
    assert area == pytest.approx(math.pi * 40 ** 2, rel=0.06)
    with pytest.raises(SceneError) as caught:
        parse(curve(1000))
    assert caught.value.line == 8 and f"degree must be 1 to {nurbs.MAX_DEGREE}, got 1000" in caught.value.message


def test_the_band_of_the_basis_is_the_full_recursion():
    def full(knots, p, u):                 # the recursion over every basis function, as it was
        knots = np.asarray(knots, dtype=np.float64)
        m = len(knots) - 1
        hi = knots[m - p]
        uu = np.where(u >= hi, np.nextafter(hi, -np.inf), u)
        N = ((knots[None, :-1] <= uu[:, None]) & (uu[:, None] < knots[None, 1:])).astype(np.float64)
        for k in range(1, p + 1):
            left_den, right_den = knots[k:-1] - knots[:-k - 1], knots[k + 1:] - knots[1:-k]
            with np.errstate(divide="ignore", invalid="ignore"):
                left = np.where(left_den > 0, (uu[:, None] - knots[None, :-k - 1]) / left_den, 0.0)
                right = np.where(right_den > 0, (knots[None, k + 1:] - uu[:, None]) / right_den, 0.0)
            N = left * N[:, :-1] + right * N[:, 1:]
        return N

    rng = np.random.default_rng(3)
    for trial in range(300):
        p = int(rng.integers(1, 6))
        n = int(rng.integers(p + 1, p + 10))
        knots = ([float(j) for j in range(n + p + 1)] if trial % 3 == 0 else
                 sorted(rng.integers(0, 5, size=n + p + 1).astype(float).tolist()) if trial % 3 == 1 else
                 [0.0] * (p + 1) + sorted(rng.random(n - p - 1).tolist()) + [1.0] * (p + 1))
        u0, u1 = knots[p], knots[len(knots) - p - 1]
        if not u1 > u0:
            continue
        u = np.concatenate([np.linspace(u0, u1, int(rng.integers(2, 30))), rng.uniform(u0, u1, 5)])
        assert np.array_equal(nurbs.basis_matrix(knots, p, u), full(knots, p, u)), (p, knots)


def test_region_seeds_are_the_flood_fills_and_a_96_cell_sphere_is_cut_in_seconds():
    """cutter exact's seeds came from a flood fill in Python from every node no
    fill had reached (a 96-cell sphere: half a million nodes one by one)."""
    def by_fills(region):
        filled, seeds = np.zeros(region.shape, dtype=bool), []
        for idx in zip(*np.nonzero(region)):
            if not filled[idx]:
                seeds.append(tuple(int(i) for i in idx))
                flood_fill(~region, seeds[-1], filled)
        return seeds

    rng = np.random.default_rng(4)
    for _ in range(200):
        region = rng.random(tuple(rng.integers(1, 8, size=rng.integers(1, 4)))) < rng.uniform(0.2, 0.8)
        assert region_seeds(region) == by_fills(region)
    sphere = scene_text([{"name": "s", "type": "sphere", "mass": 1, "youngs": 300, "restitution": 0.8,
                          "cells": 96, "center": "20 20 20", "radius": 10}], dim=3)
    with deadline(5, "a 96-cell sphere"):
        grid = make_grid(parse(sphere).objects[0])
    assert len(grid.seeds[0]) == 1
    assert (grid.cell != UNDEFINED).sum() * grid.spacing ** 3 == pytest.approx(4 / 3 * math.pi * 1000, rel=0.01)


def test_a_mesh_meets_many_rays_at_once_as_it_meets_one():
    """cutter exact asks a mesh (and a sampled surface) for every row's rays in one
    call (a 3D mesh at cells auto: 68,000 calls of its own, 20 s); the answers
    are the one-line answers, value for value."""
    from acme_classic.shapes import mesh
    from cutter_shapes import nurbs_sphere
    from test_shapes import CUBE_FACES, CUBE_VERTS, mesh_text
    rng = np.random.default_rng(6)
    cube = parse(mesh_text(CUBE_VERTS, "face", CUBE_FACES)).objects[0].shapes[0]
    ball = parse("extents 0 0 0 100 100 100\nobject s\n type surface\n mass 1\n youngs 300\n restitution 0.8\n"
                 " cells 10\n" + nurbs_sphere(10) + "end\n").objects[0].shapes[0]
    ball.grid_spacing = 1.0
    for shape, one, many, (lo, hi) in ((cube, mesh.crossings, mesh.crossings_many, (5, 25)),
                                       (ball, nurbs.ray_crossings, nurbs.ray_crossings_many, (38, 62))):
        for axis in range(3):
            lines = np.concatenate([rng.uniform(lo, hi, (60, 2)), rng.integers(lo, hi, (20, 2)).astype(float)])
            assert many(shape, axis, lines) == [one(shape, axis, list(line)) for line in lines]


def test_a_mesh_scene_at_cells_auto_is_planned_in_seconds():
    """input/mesh_die.dat with cells auto: 36 s before the first word (and as long
    in the editor, before its first check)."""
    import os
    with open(os.path.join(os.path.dirname(__file__), "..", "input", "mesh_die.dat"), encoding="utf-8") as handle:
        text = handle.read()
    auto = "\n".join("  cells auto" if line.strip().startswith("cells ") else line for line in text.splitlines())
    with deadline(10, "mesh_die.dat at cells auto"):
        sim = prepare(parse(auto + "\n"))
    assert [c.rule for c in sim.resolution] == ["geometry", "thickness"]
    slab, die = sim.world.objects
    assert math.ceil(3 / slab.spacing - 1e-9) >= 4          # 4 rows across the slab's 3
