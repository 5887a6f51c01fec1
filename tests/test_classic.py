"""``--classic`` is the whole 1991 ACME (methods.py,
docs/methods.md): on every shipped scene it sets each method to its 1991 choice
and, with them, the thesis's reading of the details those methods carry.

* ``timestep thesis``: (4.4)'s k_max is "the spring constants of the objects",
  k = Y·l, not the stiffest constant in use (k/e²).
* ``springs axial``: every particle node has the thesis's 4 (3D: 6) pointers.
* ``contact peripheral``: the voxel lists hold peripheral particles only (ch. 3).
* ``cutter thesis``: ch. 2's cookie cutter (nodes on the extents, crossings
  rounded to the nearest node): the 1991 particle counts.
* ``separation thesis``: the chain walk queues peripheral particles only (so an
  intact curved object flagged for a test is declared broken and redefined as
  one piece of itself), and an exposed pair becomes peripheral only "if both
  interior particles are attached to peripheral particles".
"""

import glob
import os

import numpy as np
import pytest

from acme_classic import methods
from acme_classic.classes import peripheral
from acme_classic.fracture import SpringCheck, chain_count, separate_broken_objects
from acme_classic.model import build_world
from acme_classic.scene import parse_scene
from acme_classic.simulation import Simulation
from acme_classic.state import RunState

from helpers import parse, scene_text

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENES = sorted(glob.glob(os.path.join(ROOT, "input", "*.dat")))
BIG = {"two_spheres_60.dat"}           # 235,378 particles: no particle nodes (25 s to make)


def test_every_shipped_scene_is_checked():
    assert len(SCENES) >= 20
    assert "walk_crack.dat" in {os.path.basename(p) for p in SCENES}


def test_classic_sets_every_method_to_its_1991_choice():
    assert methods.choose(classic_flag=True) == methods.classic()
    assert methods.choose(classic_directive=True) == methods.classic()
    assert all(methods.classic()[k] != methods.defaults()[k] for k in methods.METHODS)
    # a single method flag given with --classic still wins for that method
    assert methods.choose(classic_flag=True, overrides={"springs": "diagonal"})["springs"] == "diagonal"


@pytest.mark.parametrize("path", SCENES, ids=os.path.basename)
def test_classic_uses_the_thesis_reading_on_every_shipped_scene(path):
    scene = parse_scene(path)
    sim = Simulation(scene, engine="numpy", classic=True)
    world = sim.world
    assert world.methods == methods.classic()
    # (4.4): k_max is the objects' own constant k = Y·l
    k_objects = max(spec.youngs * obj.spacing for spec, obj in zip(scene.objects, world.objects))
    assert sim.engine.timestep_inputs().k_max == pytest.approx(k_objects, rel=1e-12)
    default = Simulation(scene, engine="numpy", methods=methods.defaults())     # the stiffest constant in use
    assert default.engine.timestep_inputs().k_max == max(o.material.k_max for o in default.world.objects)
    if os.path.basename(path) in BIG:
        return
    world = build_world(sim.scene, methods.classic())      # (cells auto resolved: the run's copy of the scene)
    world.make_nodes()
    for obj in world.objects:
        for p in obj.particles():
            assert len(p.neighbours) == 2 * obj.dim                   # axial springs only
    listed = world.voxels.count()                                   # particle id -> lists holding it
    classes = {p.id: p.cls for obj in world.objects for p in obj.particles()}
    assert set(listed.values()) == {1}
    assert set(listed) == {i for i, cls in classes.items() if peripheral(cls)}
    check = SpringCheck(world, RunState())
    assert check.thesis_exposure
    # flag every (intact) object for a separation test: the thesis walk decides
    expected = {}
    for obj in world.objects:
        count, _ = chain_count(obj, thesis=True)
        expected[obj.name] = count < obj.n_peripheral
        check.pending.append(obj)
    separate_broken_objects(world, check)
    names = [o.name for o in world.objects]
    for name, declared_broken in expected.items():
        assert (name + ".1" in names) == declared_broken
        assert (name in names) != declared_broken


@pytest.mark.parametrize("name,thesis,exact", [("figure7_circles.dat", 978, 896), ("two_spheres_small.dat", 2186, 1824),
                                                ("walk_circles.dat", 122, 104), ("polygons.dat", 242, 190)])
def test_classic_builds_the_objects_of_the_thesis_cutter(name, thesis, exact):
    scene = parse_scene(os.path.join(ROOT, "input", name))
    assert Simulation(scene, engine="numpy", classic=True).world.particle_count() == thesis
    assert Simulation(scene, engine="numpy", methods={"cutter": "thesis"}).world.particle_count() == thesis
    assert Simulation(scene, engine="numpy").world.particle_count() == exact


def test_the_thesis_exposure_rule():
    """Figure 6a's reclassification: two interior particles disconnected by a
    break become peripheral under ``separation thesis`` only when both are
    attached to peripheral particles; under ``full`` any particle that lost an
    axial spring is peripheral (ch. 5's definition)."""
    square = {"name": "sq", "type": "polygon", "color": "90 200 230", "mass": 1, "youngs": 200,
              "restitution": 0.8, "cells": 8, "vertex": ["10 10", "18 10", "18 18", "10 18"]}
    found = {}
    for separation in ("thesis", "full"):
        world = build_world(parse(scene_text([square])), dict(methods.classic(), separation=separation))
        world.make_nodes()
        obj = world.objects.head
        by_index = {p.index: p for p in obj.particles()}
        check = SpringCheck(world, RunState())
        for (a, b) in (((1, 1), (2, 1)), ((4, 4), (5, 4))):     # both touching the rim; deep inside
            pa, pb = by_index[a], by_index[b]
            assert not peripheral(pa.cls) and not peripheral(pb.cls)
            spring = next(s for s in pa.springs if s is not None and s.b is pb)
            check.break_spring(spring)
        found[separation] = {i for i in ((1, 1), (2, 1), (4, 4), (5, 4)) if peripheral(by_index[i].cls)}
        assert obj.n_peripheral == 32 + len(found[separation])
    assert found["thesis"] == {(1, 1), (2, 1)}
    assert found["full"] == {(1, 1), (2, 1), (4, 4), (5, 4)}


def test_figure7_classic_shows_the_thesis_figure_under_its_own_methods(tmp_path):
    """``input/figure7_classic.dat``: the thesis's Figure 7 under ``classic
    yes``, to its end with exit 0: the circles touch, deform near the point
    of impact (the near side flattens, the far side keeps its curve) and
    part, the total energy within 5% of its start in every frame."""
    from acme_classic.commands.sim import main as sim_main
    from acme_classic.frames import list_frames, read_frame, read_stats
    out = tmp_path / "f7"
    assert sim_main([os.path.join(ROOT, "input", "figure7_classic.dat"), "-o", str(out), "--quiet"]) == 0
    rows = read_stats(str(out))
    e0 = rows[0]["kinetic"] + rows[0]["potential"]
    energy = [(r["kinetic"] + r["potential"]) / e0 for r in rows]
    assert max(energy) < 1.05 and min(energy) > 0.99, energy
    touching = [r["frame"] for r in rows if r["colliding_pairs"]]
    assert touching and rows[-1]["colliding_pairs"] == 0 and touching[-1] < rows[-1]["frame"]
    widths = []
    for path in list_frames(str(out)):
        (_, _, left), _ = read_frame(path).objects
        widths.append(np.ptp(left[:, 0]))
    deepest = int(np.argmin(widths))
    spacing = 12 / 24
    assert deepest in touching and widths[deepest] < widths[0] - 0.8 * spacing     # flattened by most of a spacing
    (_, _, start), _ = read_frame(list_frames(str(out))[0]).objects
    (_, _, now), _ = read_frame(list_frames(str(out))[deepest]).objects
    u = now - start
    u -= u.mean(axis=0)                                   # the circle's motion as a whole taken out
    size = np.sqrt((u * u).sum(axis=1))
    near, far = start[:, 0] > np.percentile(start[:, 0], 80), start[:, 0] < np.percentile(start[:, 0], 20)
    assert size[near].mean() > 2 * size[far].mean()      # most of the deformation near the point of impact
