"""Figures for the core issue: discretisation errors and the Figure 7 run.

    python tools/core_report.py

Prints particle counts and area/volume errors of a circle, a sphere and a
non-convex polygon at two resolutions, then runs input/figure7_circles.dat on
the linked engine and prints its momentum drift and time per interval.
"""

import math
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from acme_classic.creation import UNDEFINED, make_grid          # noqa: E402
from acme_classic.frames import read_stats                      # noqa: E402
from acme_classic.scene import parse_scene, parse_scene_text    # noqa: E402
from acme_classic.simulation import Simulation                  # noqa: E402

SHAPES = {
    "circle r=10": (2, "circle\n center 50 50\n radius 10", math.pi * 100),
    "sphere r=10": (3, "sphere\n center 50 50 50\n radius 10", 4 / 3 * math.pi * 1000),
    "notched square (area 65)": (2, "polygon\n vertex 40 40\n vertex 50 40\n vertex 50 50\n vertex 45 43\n"
                                    " vertex 40 50", 65.0),
}


def discretisation(cells_list=(20, 40)):
    print("shape                      cells  particles  area/volume error")
    for name, (dim, body, exact) in SHAPES.items():
        ext = "0 0 100 100" if dim == 2 else "0 0 0 100 100 100"
        for cells in cells_list:
            text = f"extents {ext}\nobject a\n type {body}\n mass 1\n youngs 1\n restitution 1\n cells {cells}\nend\n"
            grid = make_grid(parse_scene_text(text).objects[0])
            n = int((grid.cell != UNDEFINED).sum())
            print(f"{name:26s} {cells:5d} {n:10d}  {n * grid.spacing ** dim / exact - 1:+.2%}")


def figure7(engine="linked"):
    scene = parse_scene(os.path.join(os.path.dirname(__file__), "..", "input", "figure7_circles.dat"))
    sim = Simulation(scene, engine=engine)
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        sim.run(out)
        wall = time.perf_counter() - start
        stats = read_stats(out)
    p0 = [stats[0][f"momentum_{a}"] for a in "xy"]
    drift = max(math.hypot(row["momentum_x"] - p0[0], row["momentum_y"] - p0[1]) for row in stats)
    contact = [row for row in stats if row["colliding_pairs"] > 0]
    print(f"\nFigure 7 ({engine}): {stats[-1]['particles']:.0f} particles, {sim.state.step} intervals, "
          f"{wall:.2f} s wall, {1000 * wall / sim.state.step:.2f} ms per interval")
    print(f"  momentum drift (max |p - p0| over frames, |p_each| = 2): {drift:.3g}")
    print(f"  kinetic energy {stats[0]['kinetic']:.4g} -> {stats[-1]['kinetic']:.4g}; "
          f"contact frames {len(contact)}")


if __name__ == "__main__":
    discretisation()
    figure7()
