"""Per-interval time of both engines on the same scenes, in one run.

    python tools/bench.py [--steps N] [SCENE ...]

For each scene both engines step to the first contact, then N intervals of
contact are timed.  Prints ms per interval for each engine, their ratio and
the numpy engine's spring-updates per second (springs in the scene ×
intervals / stepping time).  Ratios measured in one run are what to compare:
these machines are shared and noisy.
"""

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from acme_classic.scene import parse_scene          # noqa: E402
from acme_classic.simulation import Simulation      # noqa: E402

DEFAULT = ["input/figure7_circles.dat", "input/two_spheres_small.dat"]


def per_interval(scene_path, engine, steps):
    sim = Simulation(parse_scene(scene_path), engine=engine)
    while not sim.engine.measure().colliding_pairs:
        sim.step()
    start = time.perf_counter()
    for _ in range(steps):
        sim.step()
    return (time.perf_counter() - start) / steps, sim.engine.measure()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenes", nargs="*", default=DEFAULT)
    ap.add_argument("--steps", type=int, default=100)
    args = ap.parse_args(argv)
    print("| scene | particles | springs | linked ms/interval | numpy ms/interval | ratio | numpy spring-updates/s |")
    print("|---|---|---|---|---|---|---|")
    for path in args.scenes:
        linked, m = per_interval(path, "linked", args.steps)
        vector, _ = per_interval(path, "numpy", args.steps)
        print(f"| {os.path.basename(path)} | {m.particles} | {m.springs} | {1000 * linked:.2f} | "
              f"{1000 * vector:.2f} | {linked / vector:.1f}x | {m.springs / vector:.3g} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
