"""WALKTHROUGH.md can never go stale: every ``$ `` command of its console
blocks runs from the repository root and must print exactly what the page
shows (stderr merged into stdout, as on a terminal)."""

import importlib.util
import os

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
spec = importlib.util.spec_from_file_location("walkthrough", os.path.join(ROOT, "tools", "walkthrough.py"))
walkthrough = importlib.util.module_from_spec(spec)
spec.loader.exec_module(walkthrough)

with open(walkthrough.PAGE, encoding="utf-8") as fh:
    PAGE = fh.read()
COMMANDS = [cmd for _, cmds in walkthrough.page_blocks(PAGE) for cmd in cmds]


def test_the_page_has_a_traced_run_for_every_chapter():
    for chapter in range(2, 7):
        section = PAGE.split(f"## Chapter {chapter}")[1].split("\n## ")[0]
        assert "$ acme-" in section, f"chapter {chapter} has no command"
    traced = " ".join(cmd for cmd, _ in COMMANDS)
    for kind in ("grid", "voxels", "collisions", "timestep", "forces", "chain"):
        assert kind in traced, kind


@pytest.mark.parametrize("command,expected", COMMANDS, ids=[c for c, _ in COMMANDS])
def test_command_prints_what_the_page_shows(command, expected):
    assert walkthrough.run(command) == expected


# Every 1991 failure of docs/methods.md, 'The nine methods', on a tiny scene, failing: the flag
# that selects the 1991 method and what the console block around it prints.
FAILURES = {
    "integrator": ("--integrator thesis", "the thesis's integrator gains energy every step"),
    "damping": ("--damping thesis", "energy 4 -> 4.00038"),       # e = 0.8 never acts
    "timestep": ("--timestep thesis", "unstable at step 4"),
    "springs": ("--springs axial", "block: 36 particles, extent 5.23 x 2.29, shear dx/dy +0.807"),  # folded flat
    "contact": ("--contact peripheral", "unstable at step"),
    "dents": ("--dents thesis", "unstable at step"),
    "separation": ("walk_crack.dat", "counted: broken\n  redefined: 'left.1' (61 particles"),
    "cutter": ("--cutter thesis", "left: 61 particles, extent 6 x 6"),          # 2r across: the skin
    "sleep": ("--sleep off", "1075 steps"),                                     # affected for good
}


def test_every_1991_failure_is_shown_failing_on_a_tiny_scene():
    from acme_classic.methods import METHODS
    assert set(FAILURES) == set(METHODS)
    blocks = [(m.group(1), cmds) for m, cmds in walkthrough.page_blocks(PAGE)]
    for key, (flag, shows) in FAILURES.items():
        found = [(body, cmds) for body, cmds in blocks if any(flag in c for c, _ in cmds)]
        assert found, f"no command with {flag}"
        body, cmds = found[0]
        assert shows in body, key
        assert all("input/walk_" in c for c, _ in cmds if c.startswith("acme-sim")), key
    assert "Where the thesis's" in PAGE


def test_figures_5_and_6_come_in_the_thesis_form_first():
    """The first grid, forces and chain traces on the page are of the 1991
    methods (axial springs, point bumpers, the thesis's walk)."""
    for kind in ("grid", "forces", "chain"):
        first = next(c for c, _ in COMMANDS if f"--trace {kind}" in c or f"--trace grid,{kind}" in c)
        assert "--classic" in first, first
    grid = next(out for c, out in COMMANDS if "--trace grid" in c and "--classic" in c)
    assert "axial k = 30" in grid and "diagonal" not in grid.split("springs:")[1].split("\n")[0]


def test_the_energy_experiment_runs_through_the_bounce(tmp_path):
    """The chapter 5 energy experiment runs 60 frames of walk_circles: the
    circles meet, part (about frame 24, as the page says) and are apart at
    the end, so the energy printed is after the bounce."""
    from acme_classic.frames import read_stats
    from acme_classic.scene import parse_scene
    from acme_classic.simulation import Simulation
    assert "input/walk_circles.dat -o frames/walk --force --quiet --frames 60\n" in PAGE
    sim = Simulation(parse_scene(os.path.join(ROOT, "input", "walk_circles.dat")), frames=60)
    sim.run(str(tmp_path))
    rows = read_stats(str(tmp_path))
    pairs = [r["colliding_pairs"] for r in rows]
    first = pairs.index(next(p for p in pairs if p > 0))
    parted = first + pairs[first:].index(0)
    assert 22 <= parted <= 26 and not any(pairs[parted:])
    assert "part at about frame 24" in PAGE or "they part at about frame 24" in PAGE
    energy = [r["kinetic"] + r["potential"] for r in rows]
    assert energy[-1] == pytest.approx(1.97730, abs=1e-4)
    assert 0.5 < energy[parted] / energy[0] < 0.7            # a bounce with e = 0.8 keeps about e² = 0.64
