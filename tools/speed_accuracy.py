"""Speed against accuracy: the 1991 methods and the fixes on a problem with
an analytic answer.

    python tools/speed_accuracy.py --out DIR [--quick] [--engine linked]

Two identical elastic rods (e = 1) hit end on; they stay in contact for
2L/c, c = l·√(k/m) (L counted as (cells + 1)·l, the length the particles
represent).  For every method × cells × fraction p the script runs the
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
from helpers import contact_time, rod_wave_speed, rods_scene   # noqa: E402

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
        length = 20.0 + sim.world.objects.head.spacing
        error = abs(t / (2 * length / rod_wave_speed(sim)) - 1)
        drift = abs(sim.engine.energy() / e0 - 1)
    except (UnstableError, AssertionError):
        status = "unstable"
    return {"method": method, "cells": cells, "fraction": fraction, "wall_s": time.perf_counter() - start,
            "steps": sim.state.step, "contact_time_error": error, "energy_drift": drift, "status": status}


def chart(rows, path, size=(760, 520)):
    from PIL import Image, ImageDraw
    ok = [r for r in rows if r["status"] == "ok" and r["contact_time_error"] > 0]
    img = Image.new("RGB", size, (255, 255, 255))
    draw = ImageDraw.Draw(img)
    left, top, right, bottom = 80, 40, size[0] - 20, size[1] - 130
    if not ok:
        draw.text((left, top), "no stable runs", fill=(0, 0, 0))
        img.save(path)
        return
    xs = [math.log10(r["wall_s"]) for r in ok]
    ys = [math.log10(r["contact_time_error"]) for r in ok]
    x0, x1 = math.floor(min(xs)), math.ceil(max(xs))
    y0, y1 = math.floor(min(ys)), math.ceil(max(ys))
    x1, y1 = max(x1, x0 + 1), max(y1, y0 + 1)

    def px(x, y):
        return (left + (x - x0) / (x1 - x0) * (right - left), bottom - (y - y0) / (y1 - y0) * (bottom - top))

    draw.rectangle([left, top, right, bottom], outline=(0, 0, 0))
    for d in range(x0, x1 + 1):
        x, _ = px(d, y0)
        draw.line([(x, bottom), (x, bottom + 5)], fill=(0, 0, 0))
        draw.text((x - 12, bottom + 8), f"1e{d}", fill=(0, 0, 0))
    for d in range(y0, y1 + 1):
        _, y = px(x0, d)
        draw.line([(left - 5, y), (left, y)], fill=(0, 0, 0))
        draw.text((left - 40, y - 6), f"1e{d}", fill=(0, 0, 0))
    _, y5 = px(x0, math.log10(0.05))
    if top <= y5 <= bottom:
        draw.line([(left, y5), (right, y5)], fill=(180, 180, 180))
        draw.text((right - 70, y5 - 14), "5% error", fill=(120, 120, 120))
    draw.text((left, 12), "Two rods end on: contact-time error vs wall time (log-log)", fill=(0, 0, 0))
    draw.text(((left + right) // 2 - 40, bottom + 24), "wall time [s]", fill=(0, 0, 0))
    draw.text((8, top - 20), "|T/(2L/c) - 1|", fill=(0, 0, 0))
    for i, method in enumerate(METHODS):
        colour = COLOURS[i % len(COLOURS)]
        series = [r for r in ok if r["method"] == method]
        for fraction in sorted({r["fraction"] for r in series}):
            line = sorted((r for r in series if r["fraction"] == fraction), key=lambda r: r["cells"])
            pts = [px(math.log10(r["wall_s"]), math.log10(r["contact_time_error"])) for r in line]
            if len(pts) > 1:
                draw.line(pts, fill=colour, width=2)
            for x, y in pts:
                draw.ellipse([x - 3, y - 3, x + 3, y + 3], fill=colour)
        unstable = sum(1 for r in rows if r["method"] == method and r["status"] != "ok")
        ly = bottom + 48 + 18 * i
        draw.rectangle([left, ly, left + 14, ly + 10], fill=colour)
        note = f"  ({unstable} unstable runs not shown)" if unstable else ""
        draw.text((left + 22, ly - 2), f"{method}{note}", fill=(0, 0, 0))
    draw.text((left, size[1] - 20), "one line per fraction p, points: cells along the rod", fill=(90, 90, 90))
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
    chart(rows, os.path.join(args.out, "speed_accuracy.png"))
    print("\nfor a 5% contact-time error, least wall time:")
    for method in METHODS:
        good = [r for r in rows if r["method"] == method and r["status"] == "ok" and r["contact_time_error"] <= 0.05]
        best = min(good, key=lambda r: r["wall_s"]) if good else None
        print(f"  {method:36s} " + (f"{best['wall_s']:.2f} s (cells {best['cells']}, p {best['fraction']:g})"
                                    if best else "not reached in this sweep"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
