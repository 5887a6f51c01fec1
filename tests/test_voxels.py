"""voxels.py (ch. 3) on its own: the per-voxel per-object lists, and the
collision list against brute force, with the thesis's neighbourhood and with
voxels narrower than (1 + p)·d_t (the widened one)."""

import itertools
import math
import random

import numpy as np
import pytest

from acme_classic.classes import COLLIDING, PERIPHERAL
from acme_classic.voxels import VoxelGrid, detect_collisions

from helpers import grid_world


def scatter(n, seed, size=10.0, dim=2):
    """``n`` one-particle objects at random places: every pair is of two objects."""
    rng = random.Random(seed)
    one = np.full((1,) * dim, PERIPHERAL)
    return grid_world([{"cells": one, "origin": tuple(rng.uniform(0, size) for _ in range(dim)), "spacing": 1.0,
                        "mass": 1.0, "youngs": 1.0, "restitution": 1.0} for _ in range(n)], dim=dim, size=size)


def brute_force(world):
    ps = list(world.particles())
    pairs = {}
    for a, b in itertools.combinations(ps, 2):
        if a.obj.id > b.obj.id:
            a, b = b, a
        pairs[a.id, b.id] = math.dist(a.pos, b.pos)
    return pairs


def check_lists(world, grid):
    counts = grid.count()
    for p in world.particles():
        assert counts.get(p.id) == 1
        assert p.voxel == grid.voxel_of(p.pos)


@pytest.mark.parametrize("n_voxels,dim", [(4, 2), (16, 2), (3, 3), (12, 3)])
def test_collision_list_is_every_pair_within_d_t(n_voxels, dim):
    for seed in range(5):
        world = scatter(120 if dim == 2 else 200, seed, dim=dim)
        d_t = world.d_t
        clip = 1.5 * d_t
        grid = VoxelGrid(world.lo, world.hi, n_voxels, d_t, clip)
        # r = 1 (the thesis's 26 / 8 neighbours) when voxels are at least (1 + p)·d_t wide
        assert grid.reach == max(1, math.ceil(clip / (10.0 / n_voxels) - 1e-12))
        for p in world.particles():
            grid.insert(p)
        check_lists(world, grid)
        collisions = detect_collisions(grid, world.objects, d_t)
        found = [(a.id, b.id, d) for el in collisions for a, b, d in el.pairs]
        truth = brute_force(world)
        assert sorted((a, b) for a, b, _ in found) == sorted(k for k, d in truth.items() if d < d_t)
        assert len(found) == len({(a, b) for a, b, _ in found})               # each pair once
        assert all(d == pytest.approx(truth[a, b], rel=1e-12) for a, b, d in found)
        for el in collisions:
            assert el.obj_a.id < el.obj_b.id
        assert collisions.gap == pytest.approx(min(min(truth.values()), clip), rel=1e-12)
        colliding = {i for a, b, _ in found for i in (a, b)}
        assert {p.id for p in world.particles() if p.cls == COLLIDING} == colliding
        assert collisions.object_ids() == {p.obj.id for p in world.particles() if p.id in colliding}


def test_lists_follow_particles_and_empty_lists_go():
    world = scatter(40, 9)
    grid = VoxelGrid(world.lo, world.hi, 5, 1.0)
    for p in world.particles():
        grid.insert(p)
    rng = random.Random(2)
    for _ in range(20):
        for p in world.particles():
            p.pos = [x + rng.uniform(-1.5, 1.5) for x in p.pos]        # some leave the box: clamped
        for obj in world.objects:
            grid.update(obj)
        check_lists(world, grid)
        assert all(per_object for per_object in grid.lists.values())   # no empty voxel kept
    for obj in world.objects:
        grid.remove_object(obj)
    assert grid.lists == {} and grid.count() == {}
