"""Determinism (Box2D's habit): the frames of a fixed scene hash the same on
every run, with one thread or two; the linked engine's hash is pinned (pure
Python floats: the same on every machine).  On a mismatch the test prints
the actual hash, to pin after a deliberate change."""

import hashlib

import pytest

import acme_classic.engines.vector.springs as V
from acme_classic.engines.vector import compiled
from acme_classic.simulation import Simulation

from helpers import circle, parse, scene_text
from test_engines import sphere

SCENE = scene_text([circle("a", (14, 20), 4, (3, 0), cells=10, fracture=0.06),
                    circle("b", (26, 20.4), 4, (-3, 0), cells=10, spin=0.5)], frames=6, frame_time=0.12)
SPHERES = scene_text([sphere("a", (14, 20, 20), (4, 0, 0), cells=8), sphere("b", (26, 20.5, 20), (-4, 0, 0), cells=8)],
                     dim=3, frames=4, frame_time=0.2)
PINNED_LINKED = "e9f6a87b"          # first 8 hex digits of the linked engine's hash of SCENE


def frames_hash(tmp_path, text, engine, name, **kw):
    out = tmp_path / name
    Simulation(parse(text), engine=engine, **kw).run(str(out))
    h = hashlib.sha256()
    for f in sorted(out.iterdir()):
        if f.name != "checkpoint.npz":        # the outputs, not the resume state (its zip has timestamps)
            h.update(f.name.encode() + f.read_bytes())
    return h.hexdigest()


def test_linked_engine_hash_is_pinned(tmp_path):
    got = frames_hash(tmp_path, SCENE, "linked", "l1")
    assert got == frames_hash(tmp_path, SCENE, "linked", "l2")
    assert got[:8] == PINNED_LINKED, f"the linked engine's frames hash to {got[:8]} now (pinned {PINNED_LINKED})"


@pytest.mark.parametrize("text", [SCENE, SPHERES], ids=["2D fracture and spin", "3D spheres"])
def test_numpy_engine_is_the_same_every_run_and_thread_count(tmp_path, monkeypatch, text):
    monkeypatch.setattr(V, "THREADED", 0)               # split the pass into two jobs even here
    hashes = set()
    for run, workers in enumerate((1, 2, 2)):
        monkeypatch.setattr(V, "WORKERS", workers)
        hashes.add(frames_hash(tmp_path, text, "numpy", f"n{workers}-{run}"))
    assert len(hashes) == 1, hashes


@pytest.mark.skipif(not compiled.AVAILABLE, reason="the compiled kernels need numba (pip install -e '.[fast]')")
@pytest.mark.parametrize("text", [SCENE, SPHERES], ids=["2D fracture and spin", "3D spheres"])
def test_compiled_kernels_give_the_same_frames_with_one_thread_or_two(tmp_path, text):
    hashes = {threads: frames_hash(tmp_path, text, "numpy", f"c{threads}", kernels="compiled", threads=threads)
              for threads in (1, 2)}
    assert hashes[1] == hashes[2], hashes
    assert hashes[2] == frames_hash(tmp_path, text, "numpy", "c2b", kernels="compiled", threads=2)
