"""Speed against accuracy: the 1991 methods and the fixes on a problem with
an analytic answer, swept on Dask through ``acme-sweep`` (``acme_classic.commands.sweep``).

    python tools/speed_accuracy.py --out DIR [--quick] [--engine linked] [--workers N | --scheduler ADDRESS]

Two identical elastic rods (e = 1) hit end on; they stay in contact for
2L/c, c = l·√(k/m) (L the length the rod's columns of particles represent,
their count × l: cells + 1 columns under ``cutter thesis``, cells under the
default ``exact``).  Beside them, the issue's 3D sphere pair (radius 30, Y = 10^4,
±26: 5% of the wave speed, e = 0.8) on 12-40 cells with the default contact
and the thesis's (``contact peripheral``): restitution and contact time
against the finest default run, in ``DIR/speed_accuracy_spheres.csv``; a run
that locks is marked.  For every method × cells × fraction p the script runs the
collision, times it, and writes ``DIR/speed_accuracy.csv`` with

    method, cells, fraction, wall_s, steps, contact_time_error, energy_drift, status

(``energy_drift`` = |E_after − E_before| / E_before, the elastic collision's
energy error; ``status`` is ``ok`` or ``unstable``) and
``DIR/speed_accuracy.png``: contact-time error against wall time, log axes,
one series per method, drawn with Pillow.  It prints, for a 5% contact-time
error, the least wall time each method needed.  ``--quick`` runs a small sweep.

Every collision is one ``acme-sim`` run of a sweep (``DIR/runs/rods`` and
``DIR/runs/spheres``, each with its ``sweep.csv``; rerun into the same DIR
and the finished runs are kept), on a local cluster of ``--workers`` (default:
one per core) or the cluster at ``--scheduler``; the numbers are then read
from each run's ``stats.csv`` and frames (``acme_classic.commands.measures``).  The
runs step exactly as the old in-process loop did (``interval`` mode, so
storing frames changes no interval); what a run cannot do is stop when the
contact ends, so:

* Rods: a frame every interval (``interval 1``) and 8·cells + 40 of them
  (the contacts end by 7.1·cells intervals; the 1991 methods' by 54).  The
  contact time is then to the interval, as before: from the start of the
  first interval with colliding pairs to the middle of the first without;
  L, the energy and ``steps`` are those of that frame.  A contact that has
  not ended by the last frame is ``unstable``, as the old loop called one
  that never ended (the 1991 methods at 80 cells and p = 0.05 were stopped
  by the instability check at 2,181 intervals; here by the last frame).
* Spheres: a frame every K = max(1, cells // 8) intervals and enough frames
  for (23 + cells/8)·cells + 40 intervals (measured at 12-40 cells, the
  contacts end by (20 + cells/8)·cells + 12: the contact lasts longer and the
  intervals in it get shorter as the grid gets finer).  The contact time
  (first frame in contact to first frame out of it) is then good to K
  intervals, under 0.6% of it (about 20·cells intervals long); at 12-15 cells
  it is to the interval.  Restitution is measured from the
  centres' free flight before and after (``measures.restitution``, the old
  loop's (v_b − v_a)/52 at separation), the closest approach over the frames
  in contact (every K intervals; the old loop looked every 5).  A pair still
  in contact at the last frame is LOCKED.
* ``wall_s`` is the acme-sim run's wall time on its worker (building the
  world and writing frames included), pro rata to the intervals up to the
  end of contact; the workers share the machine, so it is noisier than a
  serial loop's.
"""

import argparse
import csv
import math
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests"))

from acme_classic.commands import measures, sweep                # noqa: E402
from acme_classic.frames import read_frame, read_stats  # noqa: E402
from helpers import rods_scene                          # noqa: E402

# acme-sim flags of each method (the old loop's full method sets, given as flags)
METHODS = {
    "classic (1991)": ["--classic"],
    # the thesis's lattice and contact with the fixed integrator, damping and timestep
    "verlet+stable, axial": ["--springs", "axial", "--contact", "peripheral"],
    "default (verlet+stable, diagonal)": [],
}
COLOURS = [(220, 60, 50), (60, 140, 220), (40, 170, 90), (200, 150, 30)]
ROD_YOUNGS, ROD_MASS = 100.0, 1.0          # rods_scene's defaults: k = Y·l, m = mass / particles


def rod_runs(cells_list, fractions, engine):
    """The rods' sweep: method × fraction × cells, a frame every interval."""
    runs, taken = [], set()
    for method, flags in METHODS.items():
        for fraction in fractions:
            for cells in cells_list:
                values = {"method": method, "cells": str(cells), "fraction": f"{fraction:g}"}
                text = rods_scene(cells, frames=8 * cells + 40, fraction=fraction)
                runs.append(sweep.Run(sweep.run_name(values, taken), values, text, flags + ["--engine", engine]))
    return runs


def _window(stats):
    """(first row in contact, first row after it out of contact or None)."""
    return measures.contact_window(stats) or (None, None)


def _pro_rata(wall, stats, row):
    return wall * stats[row]["step"] / max(1.0, stats[-1]["step"])


def rod_row(folder, row):
    """The old loop's row for one rods run, from its folder and sweep row."""
    stats = read_stats(folder) if os.path.exists(os.path.join(folder, "stats.csv")) else []
    i, j = _window(stats)
    out = {"method": row["method"], "cells": int(row["cells"]), "fraction": float(row["fraction"]),
           "wall_s": float(row["wall_s"] or "nan"), "steps": int(stats[-1]["step"]) if stats else 0,
           "contact_time_error": math.nan, "energy_drift": math.nan, "status": "unstable"}
    if j is None:
        return out
    t = stats[j]["time"] - 0.5 * stats[j]["dt"] - (stats[i]["time"] - stats[i]["dt"])
    first, end = read_frame(_frame(folder, stats[0])), read_frame(_frame(folder, stats[j]))
    rod0 = first.objects[0][2]
    l = measures.lattice_spacing(rod0)
    xs = end.objects[0][2][:, 0]
    length = float(xs.max() - xs.min()) + l
    wave_speed = l * math.sqrt(ROD_YOUNGS * l / (ROD_MASS / len(rod0)))
    e0, e1 = (stats[k]["kinetic"] + stats[k]["potential"] for k in (0, j))
    out.update(wall_s=_pro_rata(out["wall_s"], stats, j), steps=int(stats[j]["step"]), status="ok",
               contact_time_error=abs(t / (2 * length / wave_speed) - 1), energy_drift=abs(e1 / e0 - 1))
    return out


def _frame(folder, stats_row):
    return measures.frame_paths(folder)[int(stats_row["frame"])]


SPHERE_METHODS = {"default (contact all)": [], "contact peripheral (1991)": ["--contact", "peripheral"]}


def sphere_runs(cells_list):
    """The issue's sphere pair (radius 30, Y = 10^4, ±26: 5% of c, e = 0.8), numpy engine."""
    from test_contact import sphere_pair
    runs, taken = [], set()
    for method, flags in SPHERE_METHODS.items():
        for cells in cells_list:
            text, _ = sphere_pair(cells, e=0.8)
            every = max(1, cells // 8)
            intervals = (23 + cells / 8) * cells + 40
            text = text.replace("extents", f"interval {every}\nframes {math.ceil(intervals / every) + 1}\nextents", 1)
            values = {"method": method, "cells": str(cells)}
            runs.append(sweep.Run(sweep.run_name(values, taken), values, text, flags + ["--engine", "numpy"]))
    return runs


def sphere_row(folder, row):
    """Restitution, contact time, closest approach (spacings) or LOCKED, from the run's folder."""
    stats = read_stats(folder)
    i, j = _window(stats)
    parted = j is not None
    return {"method": row["method"], "cells": int(row["cells"]),
            "wall_s": _pro_rata(float(row["wall_s"]), stats, j if parted else -1),
            "steps": int(stats[j if parted else -1]["step"]), "parted": parted,
            "restitution": float(row["restitution"] or "nan"),       # the sweep's measures (on the worker)
            "contact_time": stats[j]["time"] - stats[i]["time"] if parted else math.nan,
            "closest": float(row["closest_spacings"] or "nan")}


class Panel:
    """One log-log panel: error against wall time."""

    def __init__(self, draw, box, xs, ys, title, ylabel):
        self.draw, (self.left, self.top, self.right, self.bottom) = draw, box
        self.x0, self.x1 = math.floor(min(xs)), max(math.ceil(max(xs)), math.floor(min(xs)) + 1)
        self.y0, self.y1 = math.floor(min(ys)), max(math.ceil(max(ys)), math.floor(min(ys)) + 1)
        d, (left, top, right, bottom) = draw, box
        d.rectangle([left, top, right, bottom], outline=(0, 0, 0))
        for k in range(self.x0, self.x1 + 1):
            x, _ = self.px(k, self.y0)
            d.line([(x, bottom), (x, bottom + 5)], fill=(0, 0, 0))
            d.text((x - 12, bottom + 8), f"1e{k}", fill=(0, 0, 0))
        for k in range(self.y0, self.y1 + 1):
            _, y = self.px(self.x0, k)
            d.line([(left - 5, y), (left, y)], fill=(0, 0, 0))
            d.text((left - 40, y - 6), f"1e{k}", fill=(0, 0, 0))
        _, y5 = self.px(self.x0, math.log10(0.05))
        if top <= y5 <= bottom:
            d.line([(left, y5), (right, y5)], fill=(180, 180, 180))
            d.text((right - 70, y5 - 14), "5% error", fill=(120, 120, 120))
        d.text((left, top - 28), title, fill=(0, 0, 0))
        d.text(((left + right) // 2 - 40, bottom + 24), "wall time [s]", fill=(0, 0, 0))
        d.text((left - 72, top - 14), ylabel, fill=(0, 0, 0))

    def px(self, x, y):
        return (self.left + (x - self.x0) / (self.x1 - self.x0) * (self.right - self.left),
                self.bottom - (y - self.y0) / (self.y1 - self.y0) * (self.bottom - self.top))

    def series(self, points, colour, hollow=False):
        pts = [self.px(x, y) for x, y in points]
        if len(pts) > 1 and not hollow:
            self.draw.line(pts, fill=colour, width=2)
        for x, y in pts:
            box = [x - 3, y - 3, x + 3, y + 3]
            self.draw.ellipse(box, outline=colour, fill=None if hollow else colour, width=2)

    def legend(self, i, colour, text):
        ly = self.bottom + 48 + 18 * i
        self.draw.rectangle([self.left, ly, self.left + 14, ly + 10], fill=colour)
        self.draw.text((self.left + 22, ly - 2), text, fill=(0, 0, 0))


def chart(rows, spheres, path, size=(1280, 520)):
    """The rods' contact-time error and the spheres' bounce and contact time,
    each against wall time, side by side."""
    from PIL import Image, ImageDraw
    img = Image.new("RGB", size, (255, 255, 255))
    draw = ImageDraw.Draw(img)
    ok = [r for r in rows if r["status"] == "ok" and r["contact_time_error"] > 0]
    half = size[0] // 2
    if ok:
        panel = Panel(draw, (80, 50, half - 20, size[1] - 130), [math.log10(r["wall_s"]) for r in ok],
                      [math.log10(r["contact_time_error"]) for r in ok],
                      "Two rods end on: contact-time error vs wall time", "|T/(2L/c) - 1|")
        for i, method in enumerate(METHODS):
            colour = COLOURS[i % len(COLOURS)]
            series = [r for r in ok if r["method"] == method]
            for fraction in sorted({r["fraction"] for r in series}):
                line = sorted((r for r in series if r["fraction"] == fraction), key=lambda r: r["cells"])
                panel.series([(math.log10(r["wall_s"]), math.log10(r["contact_time_error"])) for r in line], colour)
            unstable = sum(1 for r in rows if r["method"] == method and r["status"] != "ok")
            panel.legend(i, colour, method + (f"  ({unstable} unstable runs not shown)" if unstable else ""))
        draw.text((80, size[1] - 20), "one line per fraction p, points: cells along the rod", fill=(90, 90, 90))
    errors = [r for r in spheres if r["parted"] and r.get("bounce_error", 0) > 0]
    if errors:
        ys = [math.log10(v) for r in errors for v in (r["bounce_error"], r["contact_time_error"]) if v > 0]
        panel = Panel(draw, (half + 80, 50, size[0] - 20, size[1] - 130),
                      [math.log10(r["wall_s"]) for r in spheres], ys + [math.log10(0.3)],
                      "Two spheres at 5% of c, e = 0.8: against the finest default run", "rel. error")
        for i, method in enumerate(SPHERE_METHODS):
            colour = COLOURS[(i + 2) % len(COLOURS)]
            line = sorted((r for r in errors if r["method"] == method), key=lambda r: r["cells"])
            panel.series([(math.log10(r["wall_s"]), math.log10(r["bounce_error"])) for r in line], colour)
            panel.series([(math.log10(r["wall_s"]), math.log10(r["contact_time_error"])) for r in line
                          if r["contact_time_error"] > 0], colour, hollow=True)
            for r in spheres:
                if r["method"] == method and not r["parted"]:
                    x, y = panel.px(math.log10(r["wall_s"]), panel.y1)
                    draw.line([(x - 5, y - 5), (x + 5, y + 5)], fill=colour, width=3)
                    draw.line([(x - 5, y + 5), (x + 5, y - 5)], fill=colour, width=3)
                    draw.text((x - 20, y + 8), f"locked {r['cells']}", fill=colour)
            panel.legend(i, colour, method)
        draw.text((half + 80, size[1] - 20), "filled: restitution, hollow: contact time; points: cells 12-40; "
                  "x: the spheres lock", fill=(90, 90, 90))
    img.save(path)


def run_all(args, cells_list, fractions, sphere_cells):
    """Both sweeps on one cluster; the rows the old loop made, in its order."""
    rods, spheres = rod_runs(cells_list, fractions, args.engine), sphere_runs(sphere_cells)
    where = {"rods": os.path.join(args.out, "runs", "rods"), "spheres": os.path.join(args.out, "runs", "spheres")}
    with sweep.connect(args.workers, args.scheduler) as client:
        made = {kind: sweep.sweep(runs, where[kind], client=client, quiet=args.quiet)
                for kind, runs in (("spheres", spheres), ("rods", rods))}
    for kind, folder in made.items():
        bad = [r for r in folder.rows.values() if r["status"] not in ("0", "3")]
        if bad:
            raise SystemExit(f"speed_accuracy: {kind} run {bad[0]['run']} failed: {bad[0]['message']}")
    rows = [rod_row(os.path.join(where["rods"], run.name), made["rods"].rows[k]) for k, run in enumerate(rods)]
    spheres = [sphere_row(os.path.join(where["spheres"], run.name), made["spheres"].rows[k])
               for k, run in enumerate(spheres)]
    return rows, spheres


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True, metavar="DIR", help="folder for speed_accuracy.csv and .png")
    ap.add_argument("--quick", action="store_true", help="a small sweep (well under a minute)")
    ap.add_argument("--engine", default="linked", help="the rods' engine (the spheres run on numpy)")
    ap.add_argument("--workers", type=int, metavar="N", help="local cluster workers (default: one per core)")
    ap.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask cluster instead (tcp://host:8786)")
    ap.add_argument("--quiet", action="store_true", help="no sweep progress line")
    args = ap.parse_args(argv)
    cells_list = (10, 20) if args.quick else (10, 20, 40, 80)
    fractions = (0.5, 0.1) if args.quick else (0.5, 0.2, 0.05)
    sphere_cells = (12, 16) if args.quick else (12, 16, 20, 24, 32, 40)
    os.makedirs(args.out, exist_ok=True)
    try:
        rows, spheres = run_all(args, cells_list, fractions, sphere_cells)
    except sweep.SweepError as exc:
        sys.stderr.write(f"speed_accuracy: {exc}\n")
        return 2
    for row in rows:
        print(f"{row['method']:36s} cells {row['cells']:3d} p {row['fraction']:<5g} {row['status']:8s} "
              f"wall {row['wall_s']:7.2f} s  steps {row['steps']:7d}  "
              f"error {row['contact_time_error']:.3g}  drift {row['energy_drift']:.3g}")
    with open(os.path.join(args.out, "speed_accuracy.csv"), "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    for row in spheres:
        print(f"spheres {row['method']:28s} cells {row['cells']:3d} {'parted' if row['parted'] else 'LOCKED':7s} "
              f"wall {row['wall_s']:7.2f} s  restitution {row['restitution']:.4f}  "
              f"contact time {row['contact_time']:.4f}  closest {row['closest']:.3f} l")
    ref = max((r for r in spheres if r["method"] == next(iter(SPHERE_METHODS)) and r["parted"]),
              key=lambda r: r["cells"])
    for r in spheres:
        r["bounce_error"] = abs(r["restitution"] / ref["restitution"] - 1) if r["parted"] else math.nan
        r["contact_time_error"] = abs(r["contact_time"] / ref["contact_time"] - 1) if r["parted"] else math.nan
    with open(os.path.join(args.out, "speed_accuracy_spheres.csv"), "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(spheres[0]))
        writer.writeheader()
        writer.writerows(spheres)
    chart(rows, spheres, os.path.join(args.out, "speed_accuracy.png"))
    print("\nfor a 5% contact-time error, least wall time:")
    for method in METHODS:
        good = [r for r in rows if r["method"] == method and r["status"] == "ok" and r["contact_time_error"] <= 0.05]
        best = min(good, key=lambda r: r["wall_s"]) if good else None
        print(f"  {method:36s} " + (f"{best['wall_s']:.2f} s (cells {best['cells']}, p {best['fraction']:g})"
                                    if best else "not reached in this sweep"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
