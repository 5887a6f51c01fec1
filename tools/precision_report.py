"""What ``--precision single`` costs and gains: the numpy engine's spring pass
in float32 against float64, on the same scenes, in one run.

    python tools/precision_report.py [--quick]

For each scene (head-on sphere pairs of tests/test_contact.py and a 2D disc
pair, impact speeds 1 %, 5 % and 20 % of the wave speed c, e = 1 and 0.8,
several resolutions) both precisions step through the collision until the
objects part (or t_max): the largest difference of any particle's position
between the two runs over every stored interval, in lattice spacings; the
largest total energy over its start (e = 1: no force of the model adds
energy, so it measures the rounding); the restitution (relative velocity after
over before) of each; the wall time of each and their ratio.  Prints a
Markdown table.
"""

import argparse
import math
import os
import sys
import time

import numpy as np

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, "tests"))

from helpers import collide_frames, parse, scene_text   # noqa: E402
from test_contact import sphere_pair    # noqa: E402

from acme_classic.simulation import Simulation  # noqa: E402

def wave_speed(text):
    """c = l·√(k/m) of the first object's lattice (``sleep.tolerance``)."""
    obj = next(iter(Simulation(parse(text), engine="numpy").world.objects))
    return obj.spacing * math.sqrt(obj.material.bumper_comp * obj.n_particles / obj.mass)


def disc_pair(cells, e, v):
    """Two discs of radius 10, Y = 10⁴, mass 100, head on at ±v."""
    r, l = 10.0, 20.0 / cells
    objs = [{"name": n, "type": "circle", "center": f"{cx} {2 * r}", "radius": r, "velocity": f"{u} 0",
             "mass": 100, "youngs": 10000, "restitution": e, "cells": cells}
            for n, cx, u in (("a", 2.5 * r, v), ("b", 4.5 * r + 1.5 * l, -v))]
    return scene_text(objs, dim=2, extents=(0, 0, 8 * r, 4 * r)), l


def run(text, precision, t_max):
    t0 = time.perf_counter()
    frames, e_peak, dv, _, sim = collide_frames(text, precision, t_max)
    return frames, e_peak, dv, time.perf_counter() - t0, sim.state.step


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="the smallest resolutions only")
    args = ap.parse_args(argv)
    cases = []
    for cells in ((8,) if args.quick else (8, 16)):
        for frac in (0.01, 0.05, 0.20):
            for e in (1.0, 0.8):
                cases.append(("spheres", cells, frac, e))
    for cells in ((16,) if args.quick else (16, 32)):
        for frac in (0.01, 0.20):
            cases.append(("discs", cells, frac, 1.0))
    print("| scene | cells | impact / c | e | intervals | max position difference / l | E_max/E0 double "
          "| E_max/E0 single | restitution double | restitution single | s double | s single | double/single |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for kind, cells, frac, e in cases:
        make = (lambda v: sphere_pair(cells, e=e, v=v)) if kind == "spheres" else (lambda v: disc_pair(cells, e, v))
        c = wave_speed(make(1.0)[0])
        v = 0.5 * frac * c
        text, l = make(v)
        size = 60.0 if kind == "spheres" else 20.0
        t_max = 6.0 * size / c + 3.0 * l / v
        fd, ed, rd, wd, nd = run(text, "double", t_max)
        fs, es, rs, ws, ns = run(text, "single", t_max)
        n = min(len(fd), len(fs))
        diff = max(float(np.abs(a - b).max()) for a, b in zip(fd[:n], fs[:n])) / l
        print(f"| {kind} | {cells} | {frac:.0%} | {e} | {nd}/{ns} | {diff:.2e} | {ed:.6f} | {es:.6f} | "
              f"{rd / (2 * v):.5f} | {rs / (2 * v):.5f} | {wd:.1f} | {ws:.1f} | {wd / ws:.2f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
