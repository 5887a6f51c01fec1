"""Per-interval time of both engines on the same scenes, in one run.

    python tools/bench.py [--quick] [--scene FILE ...]

For each scene and engine a fresh process builds the world, steps one
interval (timed apart: the compiled path loads its kernels from numba's
cache in it), steps on to the first contact timing the approach intervals, then times the first contact
intervals (``--contact N``, the same intervals for both engines).  Then
every particle is marked affected, as it is a few dozen intervals into a
contact, and ``--late N`` intervals are timed where every spring is worked
(both engines from the same state).  Printed, as a Markdown
table: build time, ms per interval before and during contact for each engine,
their ratio, spring-updates per second (springs in the scene × intervals /
stepping time) and peak resident memory per particle (the whole process's
peak, interpreter included, divided by the particles).

``--long CELLS`` instead runs the issue's long run on the numpy engine: the
sphere pair of tests/test_contact.py (radius 30, Y = 10⁴, ±26, e = 0.8) on
CELLS-cell grids through approach, contact, parting and 0.45 s of flight
after it, once with ``sleep on`` and once with ``sleep off`` (fresh
processes): wall time, intervals (and how many of them in contact),
peak memory, particles asleep at the end.

``--precision single`` times the numpy engine with its float32 spring pass
(``acme-sim --precision single``) instead, in both modes; ``--precision
both`` adds its rows after the float64 ones.

The numpy engine is timed on both its paths: the numpy passes and, where
numba is installed, the compiled kernels (``engines/vector/compiled``) on
one thread and on every core (``--threads N`` for another count).
``--warp`` adds, where ``warp-lang`` is installed, the same lattice stepped
brute force by NVIDIA Warp with the same hysteretic law (``warp_peer.py``:
every spring every step on one core), in the all-affected columns, so a
peer stands in the same table measured in the same run; with ``--long`` it
adds the time Warp's brute force needs for the long run's intervals.

``--under-load`` runs every row with one busy process per core beside it
(a Python loop that never sleeps), as a user's machine is when other work
runs: the compiled default must hold against the numpy path there too.
Every table then ends with the ratio of each row's all-affected interval to
the plain Warp kernel's measured beside it (``Warp/this``: above 1 is faster
than Warp).

The linked engine is slow on big scenes; ``--linked-contact`` limits its
contact intervals (default 3 on scenes over 100,000 particles).  Ratios
measured in one run are what to compare: these machines are shared and noisy.
"""

import argparse
import contextlib
import importlib.util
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


def measure(path, engine, contact, late, precision="double", kernels=None, threads=None):
    """Run in a child process: prints one JSON line."""
    from acme_classic.scene import parse_scene
    from acme_classic.simulation import Simulation
    t0 = time.perf_counter()
    sim = Simulation(parse_scene(path), engine=engine, precision=precision, kernels=kernels, threads=threads)
    build = time.perf_counter() - t0
    m = sim.engine.measure()
    out = {"particles": m.particles, "springs": m.springs, "build": build}
    t0 = time.perf_counter()
    sim.step()                                  # (the compiled path loads its kernels here)
    out["first"] = time.perf_counter() - t0
    t0, n = time.perf_counter(), 0
    while not sim.engine.summary.bumpers:      # (not measure(): it counts every spring)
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
    out["kernels"], out["threads"] = sim.engine.kernels, sim.engine.threads
    print(json.dumps(out))


def long_run(cells, sleep_mode, precision="double", flight=0.45, kernels=None, threads=None):
    """Run in a child process: the issue's long run; prints one JSON line."""
    sys.path.insert(0, os.path.join(ROOT, "tests"))
    from helpers import parse
    from test_contact import sphere_pair
    from acme_classic.simulation import Simulation
    t0 = time.perf_counter()
    text, _ = sphere_pair(cells, e=0.8)
    sim = Simulation(parse(text), engine="numpy", methods={"sleep": sleep_mode}, precision=precision,
                     kernels=kernels, threads=threads)
    eng, touched, parted, first = sim.engine, False, None, None
    e0 = eng.energy()
    while parted is None or sim.state.time < parted + flight:
        sim.step()
        pairs = len(eng.pairs[0])          # (not measure(): it counts every spring)
        if pairs and first is None:
            first = sim.state.step
        touched = touched or pairs > 0
        if touched and not pairs and parted is None:
            contact_steps = sim.state.step - first
        if touched and not pairs and parted is None:
            parted = sim.state.time
        if sim.state.time > 5.0:
            break
    m = eng.measure()
    print(json.dumps({"cells": cells, "sleep": sleep_mode, "particles": m.particles, "springs": m.springs,
                      "precision": precision, "contact_steps": contact_steps, "kernels": sim.engine.kernels,
                      "threads": sim.engine.threads,
                      "wall": time.perf_counter() - t0, "steps": sim.state.step, "parted": parted,
                      "end": sim.state.time, "asleep": eng.sleeping_particles(), "energy": eng.energy() / e0,
                      "peak_rss": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024}))


def child(path, engine, contact, late, precision="double", kernels=None, threads=None):
    cmd = [sys.executable, os.path.abspath(__file__), "--child", path, engine, str(contact), str(late), precision,
           kernels or "-", str(threads or 0)]
    done = subprocess.run(cmd, cwd=ROOT, stdout=subprocess.PIPE, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def warp_child(path):
    """``warp_peer.py`` on ``path`` in a fresh process (None: warp-lang is not installed)."""
    if importlib.util.find_spec("warp") is None:
        return None
    cmd = [sys.executable, os.path.join(ROOT, "tools", "warp_peer.py"), "--scene", path]
    done = subprocess.run(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def paths(args):
    """The numpy engine's rows: (label, kernels, threads, precision)."""
    from acme_classic.engines.vector import compiled
    precisions = ["double", "single"] if args.precision == "both" else [args.precision]
    rows = [] if args.compiled_only else \
        [("numpy" if p == "double" else "numpy, single", "numpy", None, p) for p in precisions]
    if compiled.AVAILABLE and "double" in precisions and not args.no_compiled:
        many = args.threads or compiled.cores()
        for n in sorted({1, many}):
            rows.append((f"compiled, {n} thread{'s' if n > 1 else ''}", "compiled", n, "double"))
        if not args.threads and many > 1:
            rows.append(("compiled, default threads", "compiled", None, "double"))
    return rows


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
    ap.add_argument("--numpy-only", action="store_true",
                    help="the numpy engine's rows only (the linked engine needs about half an hour for its "
                    "approach on the 60-cell pair)")
    ap.add_argument("--no-compiled", action="store_true", help="leave out the compiled kernels' rows")
    ap.add_argument("--compiled-only", action="store_true", help="the compiled kernels' rows only (of the numpy "
                    "engine's paths)")
    ap.add_argument("--threads", type=int, help="the compiled rows' thread count besides 1 (default: every core)")
    ap.add_argument("--warp", action="store_true",
                    help="add NVIDIA Warp's brute force on the same lattice (needs: pip install warp-lang)")
    ap.add_argument("--under-load", action="store_true",
                    help="one busy process per core beside every row (a machine running other work)")
    ap.add_argument("--long", type=int, metavar="CELLS", help="the long run (sleep on and off) on CELLS-cell spheres")
    ap.add_argument("--precision", choices=["double", "single", "both"], default="double",
                    help="the numpy engine's spring pass: double (default), single (float32), or both")
    ap.add_argument("--markdown", action="store_true", help="for docs/performance.md: the tables (Markdown "
                    "already) under a line naming the command that made them")
    ap.add_argument("--child", nargs=7, help=argparse.SUPPRESS)
    ap.add_argument("--long-child", nargs=5, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        path, engine, contact, late, precision, kernels, threads = args.child
        measure(path, engine, int(contact), int(late), precision, None if kernels == "-" else kernels,
                int(threads) or None)
        return 0
    if args.long_child:
        cells, mode, precision, kernels, threads = args.long_child
        long_run(int(cells), mode, precision, kernels=None if kernels == "-" else kernels, threads=int(threads) or None)
        return 0
    if args.warp and importlib.util.find_spec("warp") is None:
        ap.error("--warp needs NVIDIA Warp: pip install warp-lang")
    if args.markdown:
        shown = [a for a in (argv if argv is not None else sys.argv[1:]) if a != "--markdown"]
        print("Made by `python tools/bench.py" + "".join(" " + a for a in shown) + "`")
        print()
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, {cpu_name()}; "
          f"Python {platform.python_version()}; numpy {__import__('numpy').__version__}"
          + (f"; numba {__import__('numba').__version__}" if importlib.util.find_spec("numba") else ""))
    print()
    with busy(os.cpu_count() if args.under_load else 0):
        if args.under_load:
            print(f"under load: {os.cpu_count()} busy processes beside every row")
            print()
        if args.long:
            return long_table(args)
        return scene_tables(args)


@contextlib.contextmanager
def busy(n):
    """``n`` processes spinning on the cores while the rows are measured."""
    spinners = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(n)]
    try:
        yield
    finally:
        for proc in spinners:
            proc.kill()
            proc.wait()


def scene_tables(args):
    scenes = args.scene or (DEFAULT[:2] if args.quick else DEFAULT)
    contact = 5 if args.quick else args.contact
    late = 3 if args.quick else args.late
    print("| scene | particles | springs | engine | build s (first interval) | approach ms/interval "
          "| contact ms/interval (n) "
          "| contact spring-updates/s | all affected ms/interval | all affected spring-updates/s "
          "| linked/this: approach, contact, all affected | peak memory per particle | Warp/this, all affected |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for path in scenes:
        scene_rows(args, path, contact, late)
    return 0


def scene_rows(args, path, contact, late):
    """One scene's rows: linked, the numpy engine's paths, Warp."""
    rows = [(label, child(path, "numpy", contact, late, p, kernels, threads))
            for label, kernels, threads, p in paths(args)]
    first = rows[0][1]
    n_linked, late_linked = contact, late
    if first["particles"] > 100000:
        n_linked = args.linked_contact or 3
        late_linked = min(late, 2)
    lin = None if args.numpy_only else child(path, "linked", n_linked, late_linked)
    if lin is not None and n_linked != contact:          # the same intervals for both engines
        for (label, r), (_, kernels, threads, p) in zip(rows, paths(args)):
            r["contact"] = child(path, "numpy", n_linked, 0, p, kernels, threads)["contact"]
            r["contact_n"] = n_linked
    rows = ([("linked", lin)] if lin is not None else []) + rows
    name = os.path.basename(path)
    w = warp_child(path) if args.warp else None
    for label, r in rows:
        if label.endswith("default threads"):
            label = f"compiled, default ({r['threads']} chosen)"
        ratio = ""
        if label != "linked" and lin is not None:
            ratio = (f"{lin['approach'] / r['approach']:.0f}x, {lin['contact'] / r['contact']:.0f}x, "
                     + (f"{lin['late'] / r['late']:.0f}x" if "late" in lin and "late" in r else "-"))
        late_ms = f"{1000 * r['late']:.1f} ({r['late_n']})" if "late" in r else ""
        late_rate = f"{r['springs'] / r['late']:.3g}" if "late" in r else ""
        print(f"| {name} | {r['particles']} | {r['springs']} | {label} | {r['build']:.1f} ({r['first']:.2f}) | "
              f"{1000 * r['approach']:.2f} | {1000 * r['contact']:.1f} ({r['contact_n']}) | "
              f"{r['springs'] / r['contact']:.3g} | {late_ms} | {late_rate} | {ratio} | "
              f"{r['peak_rss'] / r['particles'] / 1024:.2f} KB | "
              + (f"{w['step'] / r['late']:.2f}" if w is not None and "late" in r else "") + " |", flush=True)
    if w is not None:
        ratio = f"-, -, {lin['late'] / w['step']:.0f}x" if lin is not None and "late" in lin else ""
        print(f"| {name} | {w['particles']} | {w['springs']} | Warp {w['warp']} plain kernel | | | | | "
              f"{1000 * w['step']:.1f} (every spring) | {w['rate']:.3g} | {ratio} | | 1 |", flush=True)


def long_table(args):
    """``--long``: the long run on each path, sleep on and off; Warp's time for as many intervals."""
    print("| long run | particles | springs | path | sleep | wall s | intervals (in contact) | parted at t "
          "| end t | asleep at the end | energy end/start | peak memory per particle |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    steps = None
    rows = paths(args)
    default = any(kernels == "compiled" and threads is None for _, kernels, threads, _ in rows)
    for label, kernels, threads, precision in rows:
        if kernels == "compiled" and threads is not None and default:
            continue                                      # (one compiled row: the default threads)
        for mode in ("on", "off"):
            cmd = [sys.executable, os.path.abspath(__file__), "--long-child", str(args.long), mode, precision,
                   kernels or "-", str(threads or 0)]
            r = json.loads(subprocess.run(cmd, cwd=ROOT, stdout=subprocess.PIPE, text=True,
                                          check=True).stdout.strip().splitlines()[-1])
            steps = r["steps"]
            print(f"| spheres {r['cells']} cells, ±26 | {r['particles']} | {r['springs']} | {label} | {mode} | "
                  f"{r['wall']:.1f} | {r['steps']} ({r['contact_steps']}) | {r['parted']:.3f} | {r['end']:.3f} | "
                  f"{r['asleep']} | {r['energy']:.4f} | {r['peak_rss'] / r['particles'] / 1024:.2f} KB |", flush=True)
    if args.warp and steps:
        sys.path.insert(0, os.path.join(ROOT, "tests"))
        from test_contact import sphere_pair
        import tempfile
        with tempfile.NamedTemporaryFile("w", suffix=".dat", delete=False) as handle:
            handle.write(sphere_pair(args.long, e=0.8)[0])
        try:
            w = warp_child(handle.name)
        finally:
            os.unlink(handle.name)
        print(f"| spheres {args.long} cells, ±26 | {w['particles']} | {w['springs']} | Warp {w['warp']} brute force, "
              f"1 core | every spring | {steps * w['step']:.1f} ({w['step'] * 1000:.1f} ms a step × {steps}) | | | | | | |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
