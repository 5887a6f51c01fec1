"""``acme-sim --plan`` against the real run, side by side.

    python tools/plan_check.py                       # the shipped scenes that run in under a minute
    python tools/plan_check.py input/two_spheres_60.dat --markdown

Each scene is planned (``plan.estimate``) and then run in a child process
(``acme-sim -o TMP --quiet``), whose peak resident memory (VmHWM: ``ru_maxrss`` would count the parent it was forked from),
interval count (the summary line's steps) and wall time are measured.

``--unbreakable`` runs each scene a second time with its fracture
thresholds 0 (``fracture 0``, no ``strength`` or ``toughness``): the wall
time of the brittle run over the unbreakable one's is what fracture costs.
"""

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)

from acme_classic.commands import plan                            # noqa: E402
from acme_classic.scene import parse_scene               # noqa: E402
from acme_classic.simulation import prepare               # noqa: E402

SCENES = ["figure7_circles", "two_spheres_20", "shatter", "ball_drop", "polygons", "nurbs_blob",
          "brittle_plate", "tin_stretch", "auto_cells"]


# The child: acme-sim, then its peak resident memory (VmHWM) on stderr.
CHILD = ("import sys; from acme_classic.commands.sim import main as sim_main; rc = sim_main(sys.argv[1:]); "
         "sys.stdout.flush(); sys.stderr.write('MAXRSS %s\\n' % [l.split()[1] for l in open('/proc/self/status') "
         "if l.startswith('VmHWM')][0]); sys.exit(rc)")


def measure(path, extra=(), out=None):
    """(intervals, peak bytes, wall seconds) of a real run in a child process,
    into ``out`` (a temporary folder when None)."""
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        done = subprocess.run([sys.executable, "-c", CHILD, path, "-o", str(out or tmp), "--force", "--quiet",
                               *extra], capture_output=True, text=True)
        wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise RuntimeError(f"{path}: {done.stderr.strip()}")
    steps = int(re.search(r"(\d+) steps", done.stdout).group(1))
    rss = int(re.search(r"MAXRSS (\d+)", done.stderr).group(1)) * 1024
    return steps, rss, wall


def check(path, extra=()):
    sim = prepare(parse_scene(path))
    est = plan.estimate(sim)
    steps, rss, wall = measure(path, extra)
    return {"scene": os.path.basename(path), "particles": est.particles, "springs": est.springs,
            "intervals": (est.intervals, steps), "memory": (est.memory, rss), "wall": (est.wall, wall),
            "path": est.path}


def unbreakable(path, folder):
    """A copy of the scene at ``path`` in ``folder`` with nothing that breaks."""
    with open(path) as handle:
        lines = handle.read().splitlines()
    out = []
    for line in lines:
        word = line.split("#", 1)[0].split()
        if word and word[0] == "fracture":
            line = line[:len(line) - len(line.lstrip())] + "fracture 0"
        elif word and word[0] in ("strength", "toughness"):
            continue
        out.append(line)
    copy = os.path.join(folder, os.path.basename(path))
    with open(copy, "w") as handle:
        handle.write("\n".join(out) + "\n")
    return copy


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenes", nargs="*", help="scene files (default: a set of the shipped ones)")
    ap.add_argument("--markdown", action="store_true", help="a Markdown table")
    ap.add_argument("--unbreakable", action="store_true", help="each scene again with its fracture thresholds 0: "
                    "its intervals and wall time, and the brittle run's wall over it")
    args = ap.parse_args(argv)
    paths = args.scenes or [os.path.join(ROOT, "input", n + ".dat") for n in SCENES]
    head = ("scene", "particles", "path", "intervals plan / run", "memory plan / peak MB", "wall plan / run s")
    if args.unbreakable:
        head += ("unbreakable: intervals, wall s", "wall / unbreakable")
    rows = []
    for p in paths:
        r = check(p)
        (ie, ir), (me, mr), (we, wr) = r["intervals"], r["memory"], r["wall"]
        row = (r["scene"], f"{r['particles']:,}", r["path"], f"{ie:,} / {ir:,} ({ie / ir - 1:+.0%})",
               f"{me / 1e6:.0f} / {mr / 1e6:.0f} ({me / mr - 1:+.0%})", f"{we:.2g} / {wr:.2g}")
        if args.unbreakable:
            with tempfile.TemporaryDirectory() as tmp:
                steps, _, wall = measure(unbreakable(p, tmp))
            row += (f"{steps:,}, {wall:.2g}", f"{wr / wall:.2f}")
        rows.append(row)
        if not args.markdown:
            print("  ".join(rows[-1]), flush=True)
    if args.markdown:
        print("| " + " | ".join(head) + " |")
        print("|" + "---|" * len(head))
        for row in rows:
            print("| " + " | ".join(row) + " |")


if __name__ == "__main__":
    main()
