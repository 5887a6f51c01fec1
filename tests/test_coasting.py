"""Lattices that coast (``engines/vector/coasting.py``): an object nothing has
touched yet costs the numpy engine no work per particle, and the frames,
energies and momentum are still the linked engine's within 1e-9."""

import numpy as np
import pytest

from acme_classic.engines.vector import compiled
from acme_classic.simulation import Simulation

from helpers import circle, parse, scene_text
from test_engines import assert_same_run, sphere

PATHS = ["numpy"] + (["compiled"] if compiled.AVAILABLE else [])

FALL = scene_text([circle("ball", (20, 12), 3, (2, 0), cells=8), circle("far", (8, 30), 2, (-1, 3), cells=6)],
                  boundary="wall", gravity="0 -9.8", frames=8, frame_time=0.15)
MEET = scene_text([sphere("a", (12, 20, 20), (4, 0, 0)), sphere("b", (28, 20.5, 20), (-4, 0, 0))], dim=3,
                  frames=6, frame_time=0.4)


@pytest.mark.parametrize("kernels", PATHS)
def test_a_coasting_lattice_leaves_its_particles_alone_until_something_comes_near(kernels):
    sim = Simulation(parse(MEET), engine="numpy", kernels=kernels)
    eng = sim.engine
    sim.step()
    assert eng.coasting.on.all()
    q0 = eng.q.copy()
    before = np.concatenate([o[2] for o in eng.frame_objects()])
    for _ in range(5):
        sim.step()
    assert np.array_equal(eng.q, q0)                          # the arrays wait
    after = np.concatenate([o[2] for o in eng.frame_objects()])
    assert np.allclose(after[:, 0] - before[:, 0], np.where(before[:, 0] < 20, 1, -1) * (after[0, 0] - before[0, 0]))
    while eng.coasting.on.any():                              # until the spheres come within reach
        assert not eng.measure().colliding_pairs
        sim.step()
    gap = min(o[2][:, 0].min() for o in eng.frame_objects()[1:]) - eng.frame_objects()[0][2][:, 0].max()
    assert 0 < gap < 3 * sim.world.d_t                        # settled as the search's reach met the other


@pytest.mark.parametrize("scene", [FALL, MEET], ids=["walls and gravity", "3D meeting"])
def test_coasting_gives_the_linked_engine_s_frames(tmp_path, scene):
    Simulation(parse(scene), engine="linked").run(str(tmp_path / "linked"))
    for kernels in PATHS:
        Simulation(parse(scene), engine="numpy", kernels=kernels).run(str(tmp_path / kernels))
        assert_same_run(tmp_path / "linked", tmp_path / kernels)


def test_a_ball_falling_in_walls_settles_before_it_reaches_the_floor():
    sim = Simulation(parse(FALL), engine="numpy", kernels="numpy")
    eng = sim.engine
    sim.step()
    assert eng.coasting.on.all()
    while eng.coasting.on[0]:
        sim.step()
        y = eng.frame_objects()[0][2][:, 1].min()
        assert y > 0.0
    assert eng.frame_objects()[0][2][:, 1].min() > 0.2 * sim.world.d_t
