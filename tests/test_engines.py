"""The two engines give the same frames: same objects, pieces and names in
every frame, positions within 1e-9 (the numpy engine sums forces in another
order, so the two differ by rounding only).  The numpy engine is checked on
both its paths: the numpy passes and, where numba is installed, the compiled
kernels (``engines.vector.compiled``)."""

import os

import numpy as np
import pytest

from acme_classic.engines.vector import compiled
from acme_classic.frames import read_frame, read_stats, list_frames
from acme_classic.simulation import Simulation

from helpers import circle, parse, scene_text

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def sphere(name, c, v, cells=5, **kw):
    obj = {"name": name, "type": "sphere", "velocity": " ".join(map(str, v)), "mass": 1, "youngs": 300,
           "restitution": 0.8, "cells": cells, "center": " ".join(map(str, c)), "radius": 3}
    obj.update(kw)
    return obj


SCENES = {
    "circles 2D": scene_text([circle("left", (14, 20), 4, (2, 0), cells=8),
                              circle("right", (26, 20), 4, (-2, 0), cells=8, color="0 0 255")],
                             frames=8, frame_time=0.15),
    "spheres 3D": scene_text([sphere("a", (14, 20, 20), (3, 0, 0)), sphere("b", (26, 20.5, 20), (-3, 0, 0))],
                             dim=3, frames=6, frame_time=0.3),
    "classic methods": scene_text([circle("left", (14, 20), 4, (2, 0), cells=8),
                                   circle("right", (26, 20), 4, (-2, 0), cells=8)],
                                  frames=6, frame_time=0.15, classic="yes", fraction=0.05),
    "dents (stretches) and spin": open(os.path.join(REPO, "input", "tin_stretch.dat")).read().replace(
        "frames 31", "frames 6"),
    "gravity and a fixed floor": open(os.path.join(REPO, "input", "ball_drop.dat")).read().replace(
        "frames 31", "frames 14"),
    "fracture and pieces": open(os.path.join(REPO, "input", "shatter.dat")).read().replace("frames 31", "frames 7"),
    "wall and spin": scene_text([circle("ball", (33, 20), 3, (6, 0), cells=6, spin=1.5)],
                                boundary="wall", frames=6, frame_time=0.25, gravity="0 -2"),
    "3D pieces": scene_text([sphere("a", (14, 20, 20), (12, 0, 0), fracture=0.08),
                             sphere("b", (26, 20, 20), (-12, 0, 0), fracture=0.08)],
                            dim=3, frames=5, frame_time=0.1),
    "2D friction": scene_text([circle("a", (14, 6), 4, (3, 0), cells=8, friction=0.5),
                               circle("b", (26, 8.5), 4, (-3, 0), cells=8, friction=0.4, spin=1)],
                              boundary="wall", gravity="0 -5", frames=6, frame_time=0.25),
    "3D friction": scene_text([sphere("a", (14, 20, 20), (4, 0, 0), friction=0.5),
                               sphere("b", (26, 22, 20.5), (-4, 0, 0), friction=0.5, spin="0 0 1")],
                              dim=3, frames=5, frame_time=0.25),
}


PATHS = ["numpy"] + (["compiled"] if compiled.AVAILABLE else [])


@pytest.mark.parametrize("name", list(SCENES))
def test_engines_give_the_same_frames(tmp_path, name):
    Simulation(parse(SCENES[name]), engine="linked").run(str(tmp_path / "linked"))
    for path in PATHS:
        sim = Simulation(parse(SCENES[name]), engine="numpy", kernels=path)
        assert sim.kernels == path
        sim.run(str(tmp_path / path))
        assert_same_run(tmp_path / "linked", tmp_path / path)


def assert_same_run(linked, other):
    fa_all, fb_all = list_frames(str(linked)), list_frames(str(other))
    assert len(fa_all) == len(fb_all) > 1
    worst = 0.0
    for fa, fb in zip(fa_all, fb_all):
        a, b = read_frame(fa), read_frame(fb)
        assert (a.step, a.time) == (b.step, pytest.approx(b.time, abs=1e-12))
        assert [o[0] for o in a.objects] == [o[0] for o in b.objects]
        for (_, ca, pa), (_, cb, pb) in zip(a.objects, b.objects):
            assert ca == cb and pa.shape == pb.shape
            if len(pa):
                worst = max(worst, float(np.abs(pa - pb).max()))
    assert worst < 1e-9, (str(other), worst)
    sa, sb = read_stats(str(linked)), read_stats(str(other))
    assert len(sa) == len(sb)
    for ra, rb in zip(sa, sb):
        for key in ("objects", "particles", "springs", "broken", "dented", "colliding_pairs", "affected"):
            assert ra[key] == rb[key], (key, ra, rb)
        assert ra["kinetic"] == pytest.approx(rb["kinetic"], rel=1e-9, abs=1e-12)
        assert ra["potential"] == pytest.approx(rb["potential"], rel=1e-7, abs=1e-10)


def test_fracture_scene_really_breaks():
    """The equivalence above covers pieces: the shatter scene makes them."""
    sim = Simulation(parse(SCENES["fracture and pieces"]), engine="numpy")
    while sim.state.time < 0.18:
        sim.step()
    assert sim.state.broken > 0 and len(sim.world.objects) > 2
    sim3 = Simulation(parse(SCENES["3D pieces"]), engine="numpy")
    while sim3.state.time < 0.4:
        sim3.step()
    assert sim3.state.broken > 0
