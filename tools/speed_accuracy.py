"""Speed against accuracy: the 1991 methods and the fixes on a problem with
an analytic answer.

    python tools/speed_accuracy.py --out DIR [--quick] [--engine linked]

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
error, the least wall time each method needed.  ``--quick`` runs a small
sweep in well under a minute.
"""

import argparse
import csv
import math
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests"))

from acme_classic import methods as _methods            # noqa: E402
from acme_classic.errors import UnstableError          # noqa: E402
from acme_classic.scene import parse_scene_text        # noqa: E402
from acme_classic.simulation import Simulation         # noqa: E402
from helpers import contact_time, rod_length, rod_wave_speed, rods_scene   # noqa: E402

METHODS = {
    "classic (1991)": _methods.classic(),
    # the thesis's lattice and contact with the fixed integrator, damping and timestep
    "verlet+stable, axial": dict(_methods.defaults(), springs="axial", contact="peripheral"),
    "default (verlet+stable, diagonal)": _methods.defaults(),
}
COLOURS = [(220, 60, 50), (60, 140, 220), (40, 170, 90), (200, 150, 30)]


def one_run(method, cells, fraction, engine):
    text = rods_scene(cells, frames=2, fraction=fraction)
    sim = Simulation(parse_scene_text(text, "<rods>"), engine=engine, methods=METHODS[method])
    e0 = sim.engine.energy()
    start = time.perf_counter()
    status, error, drift = "ok", math.nan, math.nan
    try:
        t = contact_time(sim, limit=400000)
        length = rod_length(sim)
        error = abs(t / (2 * length / rod_wave_speed(sim)) - 1)
        drift = abs(sim.engine.energy() / e0 - 1)
    except (UnstableError, AssertionError):
        status = "unstable"
    return {"method": method, "cells": cells, "fraction": fraction, "wall_s": time.perf_counter() - start,
            "steps": sim.state.step, "contact_time_error": error, "energy_drift": drift, "status": status}


SPHERE_METHODS = {"default (contact all)": {}, "contact peripheral (1991)": {"contact": "peripheral"}}


def sphere_run(method, cells, engine="numpy"):
    """The issue's sphere pair (radius 30, Y = 10^4, ±26: 5% of c, e = 0.8):
    restitution, contact time, closest approach, or LOCKED."""
    from test_contact import closest_particles, sphere_pair
    text, l = sphere_pair(cells, e=0.8)
    sim = Simulation(parse_scene_text(text, "<spheres>"), engine=engine, methods=SPHERE_METHODS[method])
    start, touched, t_on, closest, pairs = time.perf_counter(), False, None, math.inf, 0
    while sim.state.time < 0.6:
        sim.step()
        pairs = sim.engine.measure().colliding_pairs
        if pairs and not touched:
            touched, t_on = True, sim.state.time
        if touched and sim.state.step % 5 == 0:
            closest = min(closest, closest_particles(sim.engine, l))
        if touched and not pairs:
            break
    eng = sim.engine
    va, vb = (sum(eng.qd[0, eng.g_of_pid[p]]) / len(p) for p in eng.obj_pids)
    parted = touched and not pairs
    return {"method": method, "cells": cells, "wall_s": time.perf_counter() - start, "steps": sim.state.step,
            "parted": parted, "restitution": float(vb - va) / 52.0,
            "contact_time": sim.state.time - t_on if parted else math.nan, "closest": closest}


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


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True, metavar="DIR", help="folder for speed_accuracy.csv and .png")
    ap.add_argument("--quick", action="store_true", help="a small sweep (under a minute)")
    ap.add_argument("--engine", default="linked")
    args = ap.parse_args(argv)
    cells_list = (10, 20) if args.quick else (10, 20, 40, 80)
    fractions = (0.5, 0.1) if args.quick else (0.5, 0.2, 0.05)
    os.makedirs(args.out, exist_ok=True)
    rows = []
    for method in METHODS:
        for fraction in fractions:
            for cells in cells_list:
                row = one_run(method, cells, fraction, args.engine)
                rows.append(row)
                print(f"{method:36s} cells {cells:3d} p {fraction:<5g} {row['status']:8s} "
                      f"wall {row['wall_s']:7.2f} s  steps {row['steps']:7d}  "
                      f"error {row['contact_time_error']:.3g}  drift {row['energy_drift']:.3g}", flush=True)
    with open(os.path.join(args.out, "speed_accuracy.csv"), "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    spheres = []
    for method in SPHERE_METHODS:
        for cells in ((12, 16) if args.quick else (12, 16, 20, 24, 32, 40)):
            row = sphere_run(method, cells)
            spheres.append(row)
            print(f"spheres {method:28s} cells {cells:3d} {'parted' if row['parted'] else 'LOCKED':7s} "
                  f"wall {row['wall_s']:7.2f} s  restitution {row['restitution']:.4f}  "
                  f"contact time {row['contact_time']:.4f}  closest {row['closest']:.3f} l", flush=True)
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
