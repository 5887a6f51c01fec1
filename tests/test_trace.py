"""``acme-sim --trace``: what it prints is what the engine did."""

import io
import math
import os
import re
import subprocess
import sys

import pytest

from acme_classic.commands.sim import main as sim_main
from acme_classic.classes import COLLIDING
from acme_classic.scene import parse_scene
from acme_classic.simulation import Simulation
from acme_classic.figure5 import force_terms, sum_forces
from acme_classic.trace import Tracer, parse_kinds, parse_steps

from helpers import circle, parse, scene_text

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def scene(name):
    return parse_scene(os.path.join(REPO, "input", name))


def test_figure5_forces_on_every_particle_sum_to_the_engines_acceleration():
    """Recomputing each particle's forces neighbour by neighbour (Figure 5)
    gives the acceleration the linked engine stored, in and out of contact."""
    for methods in ({}, {"damping": "thesis", "springs": "axial"}, {"contact": "peripheral"}):
        sim = Simulation(scene("walk_circles.dat"), engine="linked", methods=methods)
        checked = colliding = 0
        for _ in range(12):
            sim.step()
            sim.engine.evaluate()              # same positions: classes as of this evaluation
            for p in sim.world.particles():
                total = sum_forces(sim.world, sim.engine, p, sim.engine.solution, sim.engine.collisions)
                a = [f / p.mass for f in total]
                assert all(math.isclose(x, y, rel_tol=1e-9, abs_tol=1e-9) for x, y in zip(a, p.acc)), (p.id, a, p.acc)
                checked += 1
                colliding += p.cls == COLLIDING
        assert checked == 12 * sim.world.particle_count() and colliding > 0


def test_figure5_sums_to_the_engines_acceleration_with_friction_too():
    """Two spinning circles graze each other with μ = 0.5: every particle's
    terms, friction included, sum to the acceleration the engine applied."""

    text = scene_text([circle("a", (14, 20), 4, (3, 0), cells=8, friction=0.5, spin=1),
                       circle("b", (26, 22.5), 4, (-3, 0), cells=8, friction=0.5, spin=-1)], frames=2, frame_time=1)
    sim = Simulation(parse(text), engine="linked")
    rubbed = 0
    while sim.state.time < 1.0 and rubbed < 40:
        sim.step()
        for p in sim.world.particles():
            terms = force_terms(sim.world, sim.engine, p, sim.engine.solution, sim.engine.collisions)
            total = [sum(f[c] for _, f in terms if f is not None) for c in range(2)]
            assert all(math.isclose(x / p.mass, y, rel_tol=1e-9, abs_tol=1e-9) for x, y in zip(total, p.acc)), p.id
            rubbed += any(text.startswith("friction") for text, _ in terms)
    assert rubbed >= 40


def test_grid_map_shows_every_particle_once():
    out = io.StringIO()
    sim = Simulation(scene("walk_circles.dat"), engine="linked", observer=Tracer({"grid"}, out=out))
    text = out.getvalue()
    for obj in sim.world.objects:
        block = text.split(f"grid of '{obj.name}'")[1].split("grid of")[0]
        rows = [line.strip() for line in block.splitlines() if re.fullmatch(r"\s+[.o#S ]+", line)]
        cells = "".join(rows).replace(" ", "")
        assert cells.count("o") == obj.n_peripheral
        assert cells.count("#") + cells.count("S") == obj.n_particles - obj.n_peripheral
        assert cells.count("S") == 1


def test_chain_trace_counts_agree_with_the_pieces_made():
    out = io.StringIO()
    sim = Simulation(scene("walk_rod.dat"), engine="linked", observer=Tracer({"chain"}, out=out))
    for _ in range(40):
        sim.step()
    tests = re.findall(r"queue exhausted: (\d+) of (\d+) peripheral particles counted: (\w+)", out.getvalue())
    assert tests and any(v == "broken" for _, _, v in tests)
    for reached, total, verdict in tests:
        assert (int(reached) < int(total)) == (verdict == "broken")
    made = re.findall(r"'(rod[.\d]+)' \(", out.getvalue())
    names = {obj.name for obj in sim.world.objects}
    broke_again = {parent for _, parent, _, _, _ in sim.state.pieces}
    leaves = {n for n in made if n not in broke_again}
    assert leaves == names and broke_again - {"rod"}           # pieces broke again, and kept short names


def test_trace_options_are_checked(tmp_path, capsys):
    path = os.path.join(REPO, "input", "walk_circles.dat")
    out = str(tmp_path / "o")
    for argv in (["--trace", "voxel"], ["--particle", "3"], ["--trace", "grid", "--engine", "numpy"],
                 ["--trace", "grid", "--trace-steps", "5:2"]):
        with pytest.raises(SystemExit) as exc:
            sim_main([path, "-o", out, "--quiet"] + argv)
        assert exc.value.code == 2
        err = capsys.readouterr().err
        assert err.startswith("acme-sim: ") and len(err.strip().splitlines()) == 1, err
    assert not os.path.exists(out)
    assert parse_kinds("all") == set(parse_kinds("grid,voxels,collisions,timestep,forces,chain"))
    assert parse_steps("4") == (4, math.inf) and parse_steps("4:6") == (4, 6)


def test_a_closed_pipe_ends_the_trace_without_a_traceback(tmp_path):
    """``acme-sim … --trace grid | head -2``: the reader goes away; the run
    finishes quietly (its frames whole, exit 0), no BrokenPipeError."""
    path = os.path.join(REPO, "input", "walk_circles.dat")
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    run = subprocess.Popen([sys.executable, "-m", "acme_classic.commands.sim", path, "-o", str(tmp_path / "o"),
                            "--quiet", "--frames", "3", "--trace", "all"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    first = run.stdout.readline()
    run.stdout.close()                                    # the reader has gone
    err = run.stderr.read().decode()
    assert run.wait(timeout=120) == 0, err
    assert first.startswith(b"grid of 'left'")
    assert "Traceback" not in err and "BrokenPipe" not in err
    assert len([n for n in os.listdir(tmp_path / "o") if n.startswith("frame")]) == 3


def test_particle_out_of_range_says_no_such_particle(tmp_path, capsys):
    path = os.path.join(REPO, "input", "walk_circles.dat")
    assert sim_main([path, "-o", str(tmp_path / "o"), "--quiet", "--trace", "forces", "--particle", "999"]) == 2
    assert "--particle 999: no such particle (the scene has particles 0..103)" in capsys.readouterr().err
    assert not os.path.exists(tmp_path / "o")
