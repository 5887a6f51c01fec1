"""engines/vector/fracture.py: the numpy engine's fractures on its arrays,
held to the literal ``fracture.py`` (thesis ch. 5: a spring's break, Figure
6's separation test, the redefinition into pieces named ``ROOT.K``).

* **Engines agree.**  On brittle scenes, the numpy engine (its numpy path,
  and its compiled path where numba is installed) writes the linked
  engine's frames: the same objects and names in every frame, the same
  particles (ids) in the same order with the same classes, positions within
  1e-9; the same counts in ``stats.csv``; ``pieces.csv`` to the byte.  In
  2D under both ``separation`` methods, and on a 3D pair that breaks into
  20 pieces or more.
* **The components twins** (``compiled.pieces.components``, union-find, and
  ``fracture.components``, label hooking): one test class run against
  each (``components =``), both equal to a plain breadth-first search on
  random lattices with random broken springs and random member masks.
* **Conservation.**  A brittle pair with e = 1, no dents and no gravity
  keeps its momentum in every frame, and its energy never rises above its
  start by more than the integrator's own error (the same pair made
  unbreakable), at 5% and 15% of the wave speed, in 2D and 3D.
* **Bits.**  A 3D run killed (SIGKILL) once pieces exist, while more are
  breaking off, resumes to the bytes of a run never stopped, on both
  paths; one thread or two give the same bytes.
"""

import collections
import math
import signal
import subprocess
import sys

import numpy as np
import pytest

from acme_classic.commands.sim import main as sim_main
from acme_classic.engines.vector import compiled
from acme_classic.engines.vector import fracture as array_fracture
from acme_classic.frames import list_frames, read_frame, read_stats
from acme_classic.simulation import Simulation

from helpers import circle, parse, scene_text
from test_engines import PATHS, assert_same_run, sphere
from test_resume import CHILD, outputs

needs_numba = pytest.mark.skipif(not compiled.AVAILABLE,
                                 reason="the compiled kernels need numba (pip install -e '.[fast]')")


def circles(v, fracture=0.05, frames=5, frame_time=0.02, **globals_):
    """Two brittle circles (r = 4, 8 cells, e = 1) head on at ±v, 0.7 off centre."""
    objs = [circle("a", (14, 20), 4, (v, 0), cells=8, fracture=fracture, restitution=1),
            circle("b", (23.5, 20.7), 4, (-v, 0), cells=8, fracture=fracture, restitution=1, color="0 0 255")]
    return scene_text(objs, frames=frames, frame_time=frame_time, **globals_)


def spheres(v, fracture=0.05, frames=4, frame_time=0.02, **globals_):
    """Two brittle spheres (r = 3, 5 cells, 81 particles each, e = 1) at ±v, a little off centre."""
    objs = [sphere("a", (14, 20, 20), (v, 0, 0), cells=5, fracture=fracture, restitution=1),
            sphere("b", (20.6, 20.5, 20.3), (-v, 0, 0), cells=5, fracture=fracture, restitution=1)]
    return scene_text(objs, dim=3, frames=frames, frame_time=frame_time, **globals_)


def wave_speed(text):
    """c = l·sqrt(k/m) of the first object's axial springs (k = Y·l)."""
    obj = Simulation(parse(text), engine="numpy").world.objects.head
    m = obj.mass / obj.n_particles
    return obj.spacing * math.sqrt(obj.material.youngs * obj.spacing / m)


def run(text, out, engine="numpy", **flags):
    Simulation(parse(text), engine=engine, frame_data="full", **flags).run(str(out))
    return out


def pieces_rows(folder):
    return (folder / "pieces.csv").read_text().splitlines()[1:]


# -- the engines agree ------------------------------------------------------------------------------------------

SCENES = {   # closing at 29% of c (c ≈ 125 for the circles, 205 for the spheres)
    "2D": circles(18, frames=6),
    "2D separation thesis": circles(18, frames=6, separation="thesis"),
    "3D, 20 pieces or more": spheres(30),
}


def assert_same_particles(linked, other):
    """Every frame: the same particle ids in each object, in the same order, with the same classes."""
    for fa, fb in zip(list_frames(str(linked)), list_frames(str(other))):
        a, b = read_frame(fa), read_frame(fb)
        assert a.full and b.full and a.ids is not None
        every = sorted(int(i) for ids in a.ids for i in ids)
        assert every == list(range(len(every)))            # each particle in one object, by its own id
        assert [list(i) for i in a.ids] == [list(i) for i in b.ids], fa
        assert [list(c) for c in a.classes] == [list(c) for c in b.classes], fa


@pytest.mark.parametrize("name", list(SCENES))
def test_the_array_fracture_gives_the_linked_engines_pieces(tmp_path, name):
    linked = run(SCENES[name], tmp_path / "linked", engine="linked")
    rows = pieces_rows(linked)
    last = read_frame(list_frames(str(linked))[-1])
    # the scene does what its name says
    if name.startswith("3D"):
        assert len(last.objects) >= 20, len(last.objects)
    else:
        assert len(last.objects) >= 10 and any(r.split(",")[1] not in ("a", "b") for r in rows)  # pieces break again
    if name.endswith("thesis"):       # the thesis's walk declares an intact piece broken: one piece of itself
        made = collections.Counter(tuple(r.split(",")[1:3]) for r in rows)
        assert 1 in made.values(), made
    for path in PATHS:
        other = run(SCENES[name], tmp_path / path, kernels=path)
        assert_same_run(linked, other)                # names, positions within 1e-9, stats.csv's counts
        assert_same_particles(linked, other)
        assert (other / "pieces.csv").read_bytes() == (linked / "pieces.csv").read_bytes(), path


# -- the components twins ---------------------------------------------------------------------------------------

def half_directions(dim, diagonal):
    """The stencil's positive half: the offsets in {-1, 0, 1}^dim whose first nonzero is +1."""
    offsets = [o for o in np.ndindex(*(3,) * dim)]
    out = []
    for o in offsets:
        o = tuple(x - 1 for x in o)
        nz = [x for x in o if x]
        if nz and nz[0] == 1 and (diagonal or len(nz) == 1):
            out.append(o)
    return out


def random_lattice(rng, dim, diagonal):
    """A random grid (padded at the high end of each axis as ``layout`` pads
    it) behind another lattice's segment in the flat arrays: its nodes, the
    springs alive (some broken at random) and the shifts."""
    inner = tuple(int(n) for n in rng.integers(2, 7 if dim == 2 else 5, size=dim))
    shape = tuple(n + 1 for n in inner)
    strides = [1] * dim
    for axis in range(dim - 2, -1, -1):
        strides[axis] = strides[axis + 1] * shape[axis + 1]
    dirs = half_directions(dim, diagonal)
    shifts = np.array([int(np.dot(o, strides)) for o in dirs], np.int64)
    off = int(rng.integers(0, 30))                    # another lattice's nodes first
    size = int(np.prod(shape))
    occupied = np.zeros(shape, bool)
    occupied[tuple(slice(0, n) for n in inner)] = rng.random(inner) < 0.85
    occupied = occupied.ravel()
    alive = np.zeros((len(shifts), off + size + 1), bool)
    for d, s in enumerate(shifts):
        alive[d, off:off + size - s] = occupied[:-s] & occupied[s:]
    alive &= rng.random(alive.shape) < rng.choice([0.3, 0.6, 0.9])       # springs broken at random
    nodes = off + np.flatnonzero(occupied)
    if len(nodes) > 3 and rng.random() < 0.3:         # a piece: some of the lattice's nodes only
        nodes = np.sort(rng.choice(nodes, size=len(nodes) // 2 + 1, replace=False))
    return nodes.astype(np.int64), alive, shifts


def breadth_first(nodes, alive, shifts, member):
    """The reference: each node's component over the springs alive between
    two member nodes, by a plain breadth-first search, labelled by its
    smallest index; a node outside ``member`` is its own component."""
    where = {int(g): i for i, g in enumerate(nodes)}
    joined = collections.defaultdict(list)
    for d, s in enumerate(shifts):
        for i, g in enumerate(nodes):
            j = where.get(int(g + s))
            if j is not None and alive[d, g] and member[i] and member[j]:
                joined[i].append(j)
                joined[j].append(i)
    label = [-1] * len(nodes)
    for start in range(len(nodes)):
        if label[start] >= 0:
            continue
        label[start] = start
        queue = collections.deque([start])
        while queue:
            for j in joined[queue.popleft()]:
                if label[j] < 0:
                    label[j] = start
                    queue.append(j)
    return np.array(label)


class ComponentsTwin:
    """Run against each twin by setting ``components``."""

    components = None

    @pytest.mark.parametrize("dim, diagonal", [(2, False), (2, True), (3, False), (3, True)])
    def test_labels_are_a_breadth_first_searchs(self, dim, diagonal):
        rng = np.random.default_rng(1991 + 10 * dim + diagonal)
        pieces = 0
        for _ in range(60):
            nodes, alive, shifts = random_lattice(rng, dim, diagonal)
            full = np.ones(len(nodes), bool)
            some = rng.random(len(nodes)) < 0.5          # the thesis's walk: peripheral particles only
            for member in (full, some):
                got = self.components(nodes, alive, shifts, member)
                want = breadth_first(nodes, alive, shifts, member)
                assert np.array_equal(got, want), (nodes, got, want)
                pieces += len(set(want.tolist())) > 1
        assert pieces > 60                                # most lattices came apart: the labels were tested


class TestNumpyComponents(ComponentsTwin):
    components = staticmethod(array_fracture.components)


@needs_numba
class TestCompiledComponents(ComponentsTwin):
    @property
    def components(self):
        from acme_classic.engines.vector.compiled import pieces
        return pieces.components


# -- conservation -----------------------------------------------------------------------------------------------

def energy_and_momentum(folder):
    rows = read_stats(str(folder))
    energy = np.array([r["kinetic"] + r["potential"] for r in rows])
    momentum = np.array([[r["momentum_x"], r["momentum_y"], r["momentum_z"]] for r in rows])
    return energy, momentum, rows


@pytest.mark.parametrize("share", [0.05, 0.15], ids=["5% of c", "15% of c"])
@pytest.mark.parametrize("dim", [2, 3], ids=["2D", "3D"])
def test_fracture_keeps_momentum_and_makes_no_energy(tmp_path, dim, share):
    """e = 1, dent 0, no gravity, a frame every 0.004 through the impact and
    the first breaks.  Momentum: constant to rounding (relative to |p0| + Σ m·|v|,
    every frame).  Energy: never above its start by more than the
    integrator's own error, the largest rise of the same pair made
    unbreakable (its trajectory is the brittle one's until the first
    break), plus test_physics's 1e-4 for an elastic verlet bounce."""
    make = circles if dim == 2 else spheres
    v = share * wave_speed(make(1))
    frames = {"frames": 41 if dim == 2 else 26, "frame_time": 0.004}
    brittle = run(make(v, **frames), tmp_path / "brittle", kernels=PATHS[-1])
    whole = run(make(v, fracture=0, **frames), tmp_path / "whole", kernels=PATHS[-1])
    energy, momentum, rows = energy_and_momentum(brittle)
    assert rows[-1]["broken"] > 0 and rows[0]["broken"] == 0
    if share > 0.1:
        assert rows[-1]["objects"] > 10                  # shattered, not only cracked
    scale = np.abs(momentum[0]).sum() + 2 * v           # two objects of mass 1 at ±v
    assert np.abs(momentum - momentum[0]).max() <= 1e-12 * scale, np.abs(momentum - momentum[0]).max() / scale
    reference, _, _ = energy_and_momentum(whole)
    integrator = max(0.0, reference.max() / reference[0] - 1)
    rise = energy / energy[0] - 1
    assert rise.max() <= integrator + 1e-4, (rise.max(), integrator, int(rise.argmax()))
    assert energy[-1] < energy[0]                        # the broken springs took their energy with them


# -- bits: resume and threads -----------------------------------------------------------------------------------

RESUMED = spheres(30, frames=6, frame_time=0.012)       # 2, 2, 2, 4, 12, 24 objects in frames 0-5


def acme_sim(*argv):
    return sim_main([*map(str, argv), "--frame-data", "full"])


def killed(scene, out, mode, n, *flags):
    """acme-sim in a child killed (SIGKILL) at test_resume's moment ``mode`` n, a checkpoint with every frame."""
    argv = [str(scene), "-o", str(out), "--quiet", "--engine", "numpy", "--checkpoint-every", "0",
            "--frame-data", "full", *flags]
    return subprocess.run([sys.executable, "-c", CHILD, mode, str(n), *argv]).returncode


@pytest.mark.parametrize("path, moment", [("numpy", ("checkpoint", 5)), pytest.param("compiled", ("frame", 5),
                                                                                     marks=needs_numba)])
def test_a_run_killed_mid_fracture_resumes_to_the_same_bytes(tmp_path, capsys, path, moment):
    """Killed while frame 4 is being stored (in its checkpoint, or between its
    frame file and its stats row): the run resumes from frame 3, with pieces
    made and more to come, and writes the bytes of a run never stopped."""
    scene = tmp_path / "scene.dat"
    scene.write_text(RESUMED)
    flags = ("--kernels", path)
    whole = tmp_path / "whole"
    assert acme_sim(scene, "-o", whole, "--quiet", "--engine", "numpy", *flags) == 0
    out = tmp_path / "killed"
    assert killed(scene, out, *moment, *flags) == -signal.SIGKILL
    capsys.readouterr()
    assert acme_sim(scene, "-o", out, "--engine", "numpy", "--resume", "--checkpoint-every", "0", *flags) == 0
    assert "resumed from frame 3," in capsys.readouterr().out
    rows = read_stats(str(whole))
    assert 2 < rows[3]["objects"] < rows[5]["objects"]            # mid-fracture: pieces, and more to come
    assert outputs(out) == outputs(whole)


@needs_numba
def test_one_thread_or_two_break_into_the_same_bytes(tmp_path):
    scene = tmp_path / "scene.dat"
    scene.write_text(RESUMED)
    got = {}
    for threads in (1, 2):
        out = tmp_path / f"t{threads}"
        assert acme_sim(scene, "-o", out, "--quiet", "--kernels", "compiled", "--threads", threads) == 0
        got[threads] = outputs(out)
    assert len(pieces_rows(tmp_path / "t1")) >= 20
    assert got[1] == got[2]
