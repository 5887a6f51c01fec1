"""Measure how the impact errors fall with ``cells`` and write the data
``cells auto`` chooses from (``acme_classic/data/resolution.json``).

    python tools/resolution_fit.py            # the full sweep (about 10 minutes on 2 cores)
    python tools/resolution_fit.py --quick    # fewer rungs, to a scratch file

Two reference impacts under the default methods (numpy engine, ``sleep off``):

* **2D, contact time**: two identical rods (20 × 4) end on, t/(2L/c) with L
  the length the rod's particles stand for and c = l·√(k/m) its lattice's wave
  speed (thesis ch. 5: k = Y·l).  The converged reference is the finest rung
  (128 cells): from 32 cells on the ratio stays 1.05-1.07, a bar five times as
  long as it is wide being no 1D rod (its lateral inertia lengthens the
  contact), so 2L/c is the grid's limit only for thinner rods.  Error:
  |t_N/t_128 − 1|.
* **3D, restitution**: two spheres (radius 30, e = 0.8) head on.  The converged
  reference is the restitution on the finest grid measured (``REFERENCE_CELLS``).
  Error: |e_N/e_ref − 1|.

Each at relative speeds of 1%, 5%, 10% and 20% of c.  Besides the table, each
speed row gets a fitted law err ≈ C·cells^−p (least squares in logs over the
finer half of the rungs), used only beyond the finest rung measured.
"""

import argparse
import json
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from acme_classic.scene import parse_scene_text          # noqa: E402
from acme_classic.simulation import Simulation           # noqa: E402

DATA = os.path.join(os.path.dirname(HERE), "acme_classic", "data", "resolution.json")
FRACTIONS = (0.01, 0.05, 0.1, 0.2)
ROD_RUNGS = (10, 12, 16, 20, 24, 32, 40, 48, 64, 80, 96, 128)
SPHERE_RUNGS = (4, 5, 6, 8, 10, 12, 16, 20, 24)
REFERENCE_CELLS = 32
ROD = dict(length=20.0, width=4.0, youngs=100.0, mass=1.0)
SPHERE = dict(radius=30.0, mass=1000.0, youngs=10000.0, restitution=0.8)


def _objects_text(dim, extents, objects, accuracy=None):
    lines = ["extents " + " ".join(f"{x:g}" for x in extents), "sleep off"]
    if accuracy is not None:
        lines.append(f"accuracy {accuracy}")
    for name, attrs in objects:
        lines.append(f"object {name}")
        for key, value in attrs:
            lines.append(f"  {key} {value}")
        lines.append("end")
    return "\n".join(lines) + "\n"


def rods_text(cells, speed, accuracy=None):
    """Two rods end on, each at ``speed`` toward the other; ``cells`` may be "auto"."""
    L, w = ROD["length"], ROD["width"]
    l = L / (cells if cells != "auto" else 40)
    gap, x0 = 1.5 * l, 5.0
    objs = []
    for name, start, v in (("a", x0, speed), ("b", x0 + L + gap, -speed)):
        objs.append((name, [("type", "polygon"), ("velocity", f"{v!r} 0"), ("mass", ROD["mass"]),
                            ("youngs", ROD["youngs"]), ("restitution", 1.0), ("cells", cells),
                            ("vertex", f"{start} 10"), ("vertex", f"{start + L} 10"),
                            ("vertex", f"{start + L} {10 + w}"), ("vertex", f"{start} {10 + w}")]))
    return _objects_text(2, (0, 0, 2 * L + 10 + gap, 2 * w + 20), objs, accuracy)


def spheres_text(cells, speed, accuracy=None):
    """Two spheres head on, each at ``speed``, 1.5 spacings apart; ``cells`` may be "auto"."""
    r = SPHERE["radius"]
    l = 2 * r / (cells if cells != "auto" else 16)
    objs = []
    for name, center, u in (("a", (2.5 * r, 2 * r, 2 * r), speed), ("b", (4.5 * r + 1.5 * l, 2 * r, 2 * r), -speed)):
        objs.append((name, [("type", "sphere"), ("center", " ".join(repr(x) for x in center)), ("radius", r),
                            ("velocity", f"{u!r} 0 0"), ("mass", SPHERE["mass"]), ("youngs", SPHERE["youngs"]),
                            ("restitution", SPHERE["restitution"]), ("cells", cells)]))
    return _objects_text(3, (0, 0, 0, 8 * r, 4 * r, 4 * r), objs, accuracy)


def wave_speed(text):
    """c = l·√(k/m) of the first object's lattice as built (thesis ch. 5: k = Y·l)."""
    return Simulation(parse_scene_text(text, "<scene>"), engine="numpy").world.objects.head.wave_speed


def at_fraction(make, cells, fraction):
    """The scene from ``make`` with each object at fraction/2 of its lattice's c."""
    return make(cells, 0.5 * fraction * wave_speed(make(cells, 1.0)))


def _colliding(sim):
    return sim.engine.measure().colliding_pairs


def contact_time(text, limit=400000):
    """The rods' contact time over 2L/c, minus 1."""
    sim = Simulation(parse_scene_text(text, "<rods>"), engine="numpy")
    obj = sim.world.objects.head
    c = obj.wave_speed
    sim.engine.sync()
    xs = [p.pos[0] for p in obj.particles()]
    L = max(xs) - min(xs) + obj.spacing
    start = None
    for _ in range(limit):
        sim.step()
        pairs = _colliding(sim)
        if pairs and start is None:
            start = sim.state.time - sim.state.dt
        elif start is not None and not pairs:
            t = sim.state.time - 0.5 * sim.state.dt - start
            return t / (2 * L / c) - 1.0
    raise RuntimeError("the rods did not part")


def restitution(text, limit=400000):
    """The spheres' restitution: relative speed after over before."""
    sim = Simulation(parse_scene_text(text, "<spheres>"), engine="numpy")
    eng = sim.engine

    def relative():
        va, vb = (float(np.average(eng.qd[0, eng.g_of_pid[pids]])) for pids in eng.obj_pids)
        return vb - va

    before, touched = relative(), False
    for _ in range(limit):
        sim.step()
        pairs = _colliding(sim)
        touched = touched or pairs > 0
        if touched and not pairs:
            return -relative() / before
    raise RuntimeError("the spheres did not part")


def fit_law(rungs, errors):
    """err ≈ C·cells^−p over the finer half (at least three rungs): (C, p)."""
    pts = [(n, e) for n, e in zip(rungs, errors) if e > 0][-max(3, len(rungs) // 2):]
    x = np.log([n for n, _ in pts])
    y = np.log([e for _, e in pts])
    slope, icpt = np.polyfit(x, y, 1)
    p = max(0.25, -float(slope))            # an error that does not fall is extrapolated as slowly falling
    c = float(max(np.exp(y + p * x)))       # the envelope: the law is at or above every point fitted
    return c, p


def _rows(dim, rungs, fractions, measure, make, ref_cells, log):
    """Measured values per fraction and rung, the reference per fraction, the errors."""
    values, refs, errors, laws = [], [], [], []
    for f in fractions:
        row = []
        for n in rungs:
            t0 = time.perf_counter()
            row.append(measure(at_fraction(make, n, f)))
            log(f"{dim}D {f:4.0%} of c  cells {n:4d}  value {row[-1]:.5f}  ({time.perf_counter() - t0:.1f} s)")
        ref = row[-1] if ref_cells is None else measure(at_fraction(make, ref_cells, f))
        errs = [abs(v / ref - 1.0) for v in row]
        log(f"{dim}D {f:4.0%} of c  reference {ref:.5f}  errors " + " ".join(f"{e:.4f}" for e in errs))
        values.append(row)
        refs.append(ref)
        errors.append(errs)
        laws.append(fit_law(rungs, errs))
    return {"rungs": list(rungs), "values": values, "reference": refs, "errors": errors, "laws": laws}


def sweep(rungs_2d, rungs_3d, fractions, ref_cells, log, dims=(2, 3)):
    out = {"fractions": list(fractions)}
    if 2 in dims:
        out["2"] = {"measure": "rods 20 x 4 end on: contact time / (2L/c); reference the finest rung",
                    **_rows(2, rungs_2d, fractions, lambda text: 1.0 + contact_time(text), rods_text, None, log)}
    if 3 in dims:
        out["3"] = {"measure": f"spheres r = 30, e = 0.8 head on: restitution; reference {ref_cells} cells",
                    "reference_cells": ref_cells,
                    **_rows(3, rungs_3d, fractions, restitution, spheres_text, ref_cells, log)}
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="three rungs a dimension, two speeds, to --output")
    ap.add_argument("--dims", default="2,3", help="the dimensions to sweep (2,3)")
    ap.add_argument("--output", default=None, help=f"where to write (default {os.path.relpath(DATA)})")
    args = ap.parse_args(argv)
    dims = tuple(int(d) for d in args.dims.split(","))
    if args.quick:
        data = sweep((10, 16, 24), (6, 8, 10), (0.05, 0.1), 16, print, dims)
        output = args.output or "resolution_quick.json"
    else:
        data = sweep(ROD_RUNGS, SPHERE_RUNGS, FRACTIONS, REFERENCE_CELLS, print, dims)
        output = args.output or DATA
    data["command"] = "python tools/resolution_fit.py"
    os.makedirs(os.path.dirname(os.path.abspath(output)), exist_ok=True)
    with open(output, "w", encoding="utf-8") as handle:
        json.dump(data, handle, indent=1)
        handle.write("\n")
    print(f"wrote {output}")


if __name__ == "__main__":
    main()
