"""``cells auto`` (resolution.py, thesis ch. 7) and ``acme-sim --plan`` (plan.py).

The impact scenes are the ones the data was measured on (tools/resolution_fit.py),
run here again: the chosen grid meets the accuracy against the converged
reference, the rung one coarser breaks the rule that set the choice."""

import csv
import math
import os
import re
import subprocess
import sys

import pytest

from acme_classic import resolution
from acme_classic.commands import plan
from acme_classic.scene import SceneError, parse_scene, parse_scene_text
from acme_classic.simulation import Simulation, prepare

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tools"))
import plan_check  # noqa: E402
import resolution_fit as fit  # noqa: E402

DATA = resolution.load_data()


def _coarser(dim, cells):
    ladder = resolution.LADDER[dim]
    return ladder[ladder.index(cells) - 1]


def _geometry_error(spec, cells, dim):
    n, _, l = resolution.lattice(spec, cells, "exact")
    exact = resolution.exact_measure(spec, dim, "exact")[0]
    return abs(n * l ** dim / exact - 1)


@pytest.mark.parametrize("accuracy", [0.05, 0.1])
def test_rods_at_5_percent_of_c_meet_the_accuracy_and_one_rung_coarser_does_not(accuracy):
    speed = 0.5 * 0.05 * fit.wave_speed(fit.rods_text(20, 1.0))
    scene = parse_scene_text(fit.rods_text("auto", speed, accuracy=accuracy), "<rods>")
    choice = resolution.resolve(scene)[0]
    cells, coarser = choice.cells, _coarser(2, choice.cells)
    # The chosen grid: the area within E and the contact time within E of the converged one.
    reference = 1.0 + fit.contact_time(fit.at_fraction(fit.rods_text, 128, 0.05))
    measured = 1.0 + fit.contact_time(fit.at_fraction(fit.rods_text, cells, 0.05))
    assert abs(measured / reference - 1) <= accuracy
    assert _geometry_error(scene.objects[0], cells, 2) <= accuracy
    # One rung coarser: the rule that set the choice fails, as measured.
    if choice.rule == "geometry":
        assert _geometry_error(scene.objects[0], coarser, 2) > accuracy
    else:
        assert choice.rule == "impacts", choice
        coarse = 1.0 + fit.contact_time(fit.at_fraction(fit.rods_text, coarser, 0.05))
        assert abs(coarse / reference - 1) > accuracy


@pytest.mark.parametrize("accuracy", [0.05, 0.1])
def test_spheres_at_5_percent_of_c_meet_the_accuracy_and_one_rung_coarser_does_not(accuracy):
    speed = 0.5 * 0.05 * fit.wave_speed(fit.spheres_text(8, 1.0))
    scene = parse_scene_text(fit.spheres_text("auto", speed, accuracy=accuracy), "<spheres>")
    choice = resolution.resolve(scene)[0]
    cells, coarser = choice.cells, _coarser(3, choice.cells)
    reference = DATA["3"]["reference"][DATA["fractions"].index(0.05)]       # restitution on 32 cells
    e = fit.restitution(fit.at_fraction(fit.spheres_text, cells, 0.05))
    assert abs(e / reference - 1) <= accuracy
    assert _geometry_error(scene.objects[0], cells, 3) <= accuracy
    # At 5% of c the restitution is within 5.3% from 4 cells on: the volume sets the grid.
    assert choice.rule == "geometry"
    assert _geometry_error(scene.objects[0], coarser, 3) > accuracy


def test_a_thin_plate_and_a_fat_ball_get_spacings_within_the_ratio():
    text = fit._objects_text(2, (0, 0, 60, 40), [
        ("plate", [("type", "polygon"), ("mass", 1), ("youngs", 100), ("restitution", 0.8), ("cells", "auto"),
                   ("fixed", "yes"), ("vertex", "5 10"), ("vertex", "55 10"), ("vertex", "55 10.5"),
                   ("vertex", "5 10.5")]),
        ("ball", [("type", "circle"), ("mass", 1), ("youngs", 100), ("restitution", 0.8), ("cells", "auto"),
                  ("velocity", "0 -0.1"), ("center", "30 25"), ("radius", 10)])])
    scene = parse_scene_text(text, "<plate and ball>")
    plate, ball = resolution.resolve(scene)
    assert math.ceil(0.5 / plate.spacing - 1e-9) >= 4               # 4 rows across the plate's 0.5
    assert ball.spacing <= resolution.SPACING_RATIO * plate.spacing * (1 + 1e-9)
    assert ball.rule == "consistency"
    # Without the plate the ball alone would be far coarser: the ratio is what refined it.
    alone = parse_scene_text(text[:text.index("object plate")] + text[text.index("object ball"):], "<ball>")
    assert resolution.resolve(alone)[0].spacing > 2 * ball.spacing


def test_cells_auto_and_accuracy_in_the_scene_file():
    good = fit.rods_text("auto", 1.0, accuracy=0.1)
    assert parse_scene_text(good).objects[0].auto
    with pytest.raises(SceneError, match=r"accuracy must be in \(0, 1\)"):
        parse_scene_text(good.replace("accuracy 0.1", "accuracy 2"))
    with pytest.raises(SceneError, match="cells needs one whole number, or auto"):
        parse_scene_text(good.replace("cells auto", "cells auto 3", 1))


def _run(path, tmp_path, *extra):
    done = subprocess.run([sys.executable, "-m", "acme_classic.commands.sim", path, "-o", str(tmp_path / "out"),
                           "--force", *extra], capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    return done


FRACTURE_3D = fit._objects_text(3, (0, 0, 0, 40, 20, 20), [
    (name, [("type", "sphere"), ("center", c), ("radius", 5), ("velocity", v), ("mass", 1), ("youngs", 400),
            ("restitution", 0.8), ("fracture", 0.01), ("cells", 8)])
    for name, c, v in (("a", "12 10 10", "6 0 0"), ("b", "26 10 10", "-6 0 0"))]).replace(
    "sleep off", "frames 13\nframe_time 0.04")


@pytest.mark.parametrize("name", ["figure7_circles.dat", "two_spheres_20.dat", "fracture_3d"])
def test_the_plan_counts_the_run_and_foresees_its_intervals_and_memory(name, tmp_path):
    if name == "fracture_3d":
        path = tmp_path / "fracture_3d.dat"
        path.write_text(FRACTURE_3D)
        path = str(path)
    else:
        path = os.path.join(ROOT, "input", name)
    sim = prepare(parse_scene(path))
    est = plan.estimate(sim)
    real = Simulation(parse_scene(path))
    m = real.engine.measure()
    assert (est.particles, est.springs) == (m.particles, m.springs)
    assert [o.particles for o in est.objects] == [o.n_particles for o in real.world.objects]
    steps, peak, _ = plan_check.measure(path, out=tmp_path / "out")      # the run in a child, its VmHWM
    assert abs(est.intervals / steps - 1) <= 0.2, (est.intervals, steps, est.timeline)
    assert abs(est.memory / peak - 1) <= 0.25, (est.memory, peak)
    if name == "fracture_3d":                         # it does fracture: springs broken, pieces made
        with open(tmp_path / "out" / "stats.csv") as handle:
            rows = list(csv.DictReader(handle))
        assert int(rows[-1]["broken"]) > 0 and int(rows[-1]["objects"]) > 2


def test_the_plan_counts_what_fracture_costs(tmp_path):
    """input/brittle_spheres.dat shatters into 858 objects: measured 87 s for
    468 intervals against 8 s for 309 with its fracture thresholds 0
    (``tools/plan_check.py --unbreakable``), peak 236 MB against 188.  The
    plan foresees the same intervals for both but a brittle particle's cost
    in every interval of contact, and its memory."""
    path = os.path.join(ROOT, "input", "brittle_spheres.dat")
    brittle = plan.estimate(prepare(parse_scene(path)))
    whole = plan.estimate(prepare(parse_scene(plan_check.unbreakable(path, str(tmp_path)))))
    assert brittle.intervals == whole.intervals
    assert 5 < brittle.wall / whole.wall < 20, (brittle.wall, whole.wall)          # measured 10.9
    assert brittle.memory - whole.memory == pytest.approx(plan.FRACTURE_BYTES * brittle.particles)
    assert 0.5 < brittle.memory / 236e6 < 2 and 0.5 < brittle.wall / 87 < 2, (brittle.memory, brittle.wall)


def test_plan_prints_and_runs_nothing(tmp_path):
    out = tmp_path / "nothing"
    done = subprocess.run([sys.executable, "-m", "acme_classic.commands.sim",
                           os.path.join(ROOT, "input", "auto_cells.dat"), "--plan", "-o", str(out)],
                          capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    assert "'ball' cells auto -> " in done.stdout and "set by" in done.stdout
    assert re.search(r"^total\s+[\d,]+\s+[\d,]+$", done.stdout, re.M)
    assert "intervals ~" in done.stdout and "wall time ~" in done.stdout and "memory" in done.stdout
    assert not out.exists()


def test_the_run_prints_its_choices_and_plan_first(tmp_path):
    done = _run(os.path.join(ROOT, "input", "auto_cells.dat"), tmp_path, "--frames", "2")
    lines = [l for l in done.stderr.splitlines() if l.startswith("acme-sim:")]
    assert lines[0].startswith("acme-sim: cells auto (accuracy 0.05): 'ball' cells auto -> ")
    plan_at = next(i for i, l in enumerate(lines) if l.startswith("acme-sim: plan: "))
    assert all(l.startswith("acme-sim:   ") or "cells auto" in l for l in lines[1:plan_at])   # the choices, then the plan
    assert math.isfinite(float(re.search(r"(\d+) frames", done.stdout).group(1)))


BEAM_AND_BALL = """extents 0 0 2100 100
object beam
  type polygon
  mass 1
  youngs 1000
  restitution 0.8
  cells auto
  vertex 10 10
  vertex 2010 10
  vertex 2010 30
  vertex 10 30
end
object ball
  type circle
  mass 1
  youngs 1000
  restitution 0.8
  cells auto
  center 100 60
  radius 1
end
"""


def test_consistency_ends_when_a_ladder_runs_out_and_says_which_two_conflict(tmp_path):
    """A beam 2,000 long cannot come within 2x of a ball of radius 1's spacing
    on any rung (it would need 4,000 cells): the refinement used to go round
    for ever.  It must stop at the beam's finest rung and warn naming both."""
    path = tmp_path / "beam.dat"
    path.write_text(BEAM_AND_BALL)
    done = subprocess.run([sys.executable, "-m", "acme_classic.commands.sim", str(path), "--plan"],
                          capture_output=True, text=True, cwd=ROOT, timeout=30)
    assert done.returncode == 0, done.stderr
    scene = parse_scene_text(BEAM_AND_BALL, "beam.dat")
    beam, ball = resolution.resolve(scene)
    assert beam.cells == resolution.LADDER[2][-1] and beam.rule == "consistency"
    assert beam.spacing > resolution.SPACING_RATIO * ball.spacing           # what could not be met ...
    assert "'ball'" in beam.warning and str(beam.cells) in beam.warning     # ... is said, naming the other
    assert "warning: 'beam':" in done.stdout and "'ball'" in done.stdout


def test_the_plan_says_when_the_machine_is_busy(monkeypatch):
    """The costs are an idle machine's: under load the run took 2.5-5x the
    estimate (12x on the compiled path), so a busy load average is said beside it."""
    from acme_classic.engines.vector import compiled
    sim = prepare(parse_scene(os.path.join(ROOT, "input", "figure7_circles.dat")))
    monkeypatch.setattr(compiled, "cores", lambda: 2)
    monkeypatch.setattr(os, "getloadavg", lambda: (4.1, 3.0, 2.0))
    busy = plan.estimate(sim)
    wall = next(line for line in busy.lines() if line.startswith("wall time"))
    assert wall.endswith("; the machine is busy (load 4.1 on 2 cores): expect longer"), wall
    assert "machine is busy (load 4.1 on 2 cores)" in busy.short()
    monkeypatch.setattr(os, "getloadavg", lambda: (0.2, 0.3, 0.2))
    idle = plan.estimate(sim)
    assert not any("busy" in line for line in idle.lines()) and "busy" not in idle.short()
    assert idle.wall == busy.wall                  # the estimate itself is the idle machine's


def test_the_plan_calls_an_interval_s_length_an_interval():
    """'at t = 0.0125' read as a moment of the run; it is the length of each interval."""
    sim = prepare(parse_scene(os.path.join(ROOT, "input", "figure7_circles.dat")))
    timeline = plan.estimate(sim).timeline
    assert re.fullmatch(r"[\d.e+-]+ s to the first contact in intervals of [\d.e+-]+, then [\d.e+-]+ s in intervals "
                        r"of [\d.e+-]+ \(the stable cap\)", timeline), timeline
    assert "t =" not in timeline


def test_a_measured_reference_reads_once_the():
    """A shape without an exact area is measured on its finest affordable grid:
    'within 0.1% of the 512-cell grid's area', once 'the the 512-cell grid's'."""
    text = """extents 0 0 40 40
object ring
  type polygon
  mass 1
  youngs 300
  restitution 0.8
  cells auto
  vertex 5 5
  vertex 35 5
  vertex 35 35
  vertex 5 35
  shape
  vertex 15 15
  vertex 25 15
  vertex 25 25
  vertex 15 25
end
"""
    (choice,) = resolution.resolve(parse_scene_text(text, "ring.dat"))
    said = "\n".join(choice.lines())
    assert re.search(r"geometry: area within [\d.]+% of the \d+-cell grid's area", said), said
    assert not re.search(r"\bthe the\b", said), said


def test_the_plan_shows_how_far_cells_auto_is_once_it_takes_a_while(tmp_path, capsys, monkeypatch):
    """acme-sim --plan passes resolve's progress on: a line naming the objects
    resolved once it has taken PLAN_QUIET seconds (here none), and nothing
    when it is quicker or --quiet."""
    from acme_classic.commands import sim
    path = tmp_path / "beam.dat"
    path.write_text(BEAM_AND_BALL.replace("radius 1\n", "radius 5\n"))
    assert sim.main([str(path), "--plan", "--quiet"]) == 0
    assert "resolved" not in capsys.readouterr().err
    monkeypatch.setattr(sim, "PLAN_QUIET", 0.0)
    assert sim.main([str(path), "--plan"]) == 0
    err = capsys.readouterr().err
    assert "acme-sim --plan: object 2/2" in err and "'ball' resolved" in err


def test_resolve_returns_the_cells_and_leaves_the_scene_as_read():
    """The scene a user parsed keeps ``cells auto`` (None) after resolve and
    after a run is made of it; the run's scene is a copy with the cells."""
    scene = parse_scene(os.path.join(ROOT, "input", "auto_cells.dat"))
    choices = resolution.resolve(scene)
    assert [o.cells for o in scene.objects] == [None, None] and all(c.cells > 0 for c in choices)
    sim = Simulation(scene)
    assert [o.cells for o in scene.objects] == [None, None]
    assert [o.cells for o in sim.scene.objects] == [c.cells for c in choices]
    assert [o.spec.cells for o in sim.world.objects] == [c.cells for c in choices]


def test_resolve_says_how_far_it_is():
    """A thousand auto objects take seconds: ``progress`` hears of each one done."""
    heard = []
    scene = parse_scene_text(BEAM_AND_BALL.replace("radius 1\n", "radius 5\n"), "beam.dat")
    resolution.resolve(scene, progress=lambda done, total, name: heard.append((done, total, name)))
    assert heard == [(1, 2, "beam"), (2, 2, "ball")]
