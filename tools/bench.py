"""Per-interval time of both engines on the same scenes, in one run.

    python tools/bench.py [--quick] [--scene FILE ...]

For each scene and engine a fresh process builds the world, steps it to the
first contact timing the approach intervals, then times the first contact
intervals (``--contact N``, the same intervals for both engines).  Then
every particle is marked affected, as it is a few dozen intervals into a
contact, and ``--late N`` intervals are timed where every spring is worked
(both engines from the same state).  Printed, as a Markdown
table: build time, ms per interval before and during contact for each engine,
their ratio, spring-updates per second (springs in the scene × intervals /
stepping time) and peak resident memory per particle (the whole process's
peak, interpreter included, divided by the particles).

The linked engine is slow on big scenes; ``--linked-contact`` limits its
contact intervals (default 3 on scenes over 100,000 particles).  Ratios
measured in one run are what to compare: these machines are shared and noisy.
"""

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import time

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
sys.path.insert(0, ROOT)

DEFAULT = ["input/figure7_circles.dat", "input/two_spheres_20.dat", "input/two_spheres_60.dat"]


def measure(path, engine, contact, late):
    """Run in a child process: prints one JSON line."""
    from acme_classic.scene import parse_scene
    from acme_classic.simulation import Simulation
    t0 = time.perf_counter()
    sim = Simulation(parse_scene(path), engine=engine)
    build = time.perf_counter() - t0
    m = sim.engine.measure()
    out = {"particles": m.particles, "springs": m.springs, "build": build}
    t0, n = time.perf_counter(), 0
    while not sim.engine.measure().colliding_pairs:
        sim.step()
        n += 1
    out["approach"] = (time.perf_counter() - t0) / max(n, 1)
    out["approach_n"] = n
    t0 = time.perf_counter()
    for _ in range(contact):
        sim.step()
    out["contact"] = (time.perf_counter() - t0) / contact
    out["contact_n"] = contact
    if late:
        sim.engine.mark_all_affected()
        t0 = time.perf_counter()
        for _ in range(late):
            sim.step()
        out["late"] = (time.perf_counter() - t0) / late
        out["late_n"] = late
    out["peak_rss"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    print(json.dumps(out))


def child(path, engine, contact, late):
    cmd = [sys.executable, os.path.abspath(__file__), "--child", path, engine, str(contact), str(late)]
    done = subprocess.run(cmd, cwd=ROOT, stdout=subprocess.PIPE, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def cpu_name():
    try:
        with open("/proc/cpuinfo") as handle:
            for line in handle:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "cpu"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scene", action="append", help="scene files (default: Figure 7, 20- and 60-cell spheres)")
    ap.add_argument("--contact", type=int, default=20, help="contact intervals timed (default 20)")
    ap.add_argument("--late", type=int, default=10, help="intervals timed with every particle affected (default 10)")
    ap.add_argument("--linked-contact", type=int, default=None,
                    help="contact (and late) intervals for the linked engine on scenes over 100,000 particles "
                    "(default 3, and 2)")
    ap.add_argument("--quick", action="store_true", help="Figure 7 and the 20-cell spheres only, fewer intervals")
    ap.add_argument("--child", nargs=4, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        path, engine, contact, late = args.child
        measure(path, engine, int(contact), int(late))
        return 0
    scenes = args.scene or (DEFAULT[:2] if args.quick else DEFAULT)
    contact = 5 if args.quick else args.contact
    late = 3 if args.quick else args.late
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, {cpu_name()}; "
          f"Python {platform.python_version()}; numpy {__import__('numpy').__version__}")
    print()
    print("| scene | particles | springs | engine | build s | approach ms/interval | contact ms/interval (n) "
          "| contact spring-updates/s | all affected ms/interval | all affected spring-updates/s "
          "| linked/numpy: approach, contact, all affected | peak memory per particle |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for path in scenes:
        vec = child(path, "numpy", contact, late)
        n_linked, late_linked = contact, late
        if vec["particles"] > 100000:
            n_linked = args.linked_contact or 3
            late_linked = min(late, 2)
        lin = child(path, "linked", n_linked, late_linked)
        if n_linked != contact:          # the same intervals for both engines
            vec_same = child(path, "numpy", n_linked, 0)
            vec["contact"] = vec_same["contact"]
            vec["contact_n"] = n_linked
        name = os.path.basename(path)
        for label, r in (("linked", lin), ("numpy", vec)):
            ratio = ""
            if label == "numpy":
                ratio = (f"{lin['approach'] / vec['approach']:.0f}x, {lin['contact'] / vec['contact']:.0f}x, "
                         + (f"{lin['late'] / vec['late']:.0f}x" if "late" in lin and "late" in vec else "-"))
            late_ms = f"{1000 * r['late']:.1f} ({r['late_n']})" if "late" in r else ""
            late_rate = f"{r['springs'] / r['late']:.3g}" if "late" in r else ""
            print(f"| {name} | {r['particles']} | {r['springs']} | {label} | {r['build']:.1f} | "
                  f"{1000 * r['approach']:.2f} | {1000 * r['contact']:.1f} ({r['contact_n']}) | "
                  f"{r['springs'] / r['contact']:.3g} | {late_ms} | {late_rate} | {ratio} | "
                  f"{r['peak_rss'] / r['particles'] / 1024:.2f} KB |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
