"""How fast two spheres stop ringing after they part: what decides whether
``sleep on`` can put them to sleep during the long run's flight.

    python tools/ringing_report.py [CELLS ...]      (default 16 30)

The long run's pair (tests/test_contact.py ``sphere_pair``: radius 30, Y = 10⁴,
±26, e = 0.8) with ``sleep off``, on CELLS-cell grids, through the contact and
0.45 s of flight.  After the spheres part, in windows of 0.1 s: the largest
internal kinetic energy K_int of sphere a (its motion relative to its rigid
motion, ``sleep.rigid_motion``), that over its rigid kinetic energy, and the
vibration amplitude it stands for, A = √(2·K_int/M)/ω_f in spacings (the
form of ``sleep.tolerance``, which puts an object to sleep below A = 10⁻⁴ for
two fundamental periods).  Prints a Markdown table.
"""

import math
import os
import sys

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, "tests"))

from helpers import parse               # noqa: E402
from test_contact import sphere_pair    # noqa: E402

from acme_classic.simulation import Simulation              # noqa: E402
from acme_classic.sleep import AMPLITUDE, extent, rigid_motion, tolerance   # noqa: E402

WINDOW = 0.1
FLIGHT = 0.45


def ringing(cells):
    text, l = sphere_pair(cells, e=0.8)
    sim = Simulation(parse(text), engine="numpy", methods={"sleep": "off"})
    eng = sim.engine
    touched, parted, peaks = False, None, {}
    while parted is None or sim.state.time < parted + FLIGHT:
        sim.step()
        pairs = len(eng.pairs[0])
        touched = touched or pairs > 0
        if touched and not pairs and parted is None:
            parted = sim.state.time
        if parted is None or sim.state.step % 5:
            continue
        obj = eng.objs[0]
        m, x, v = eng.object_state(obj)
        _, V, _, _, _, k_int = rigid_motion(m, x, v)
        M = float(m.sum())
        k_tol, window = tolerance(obj, M, extent(x))
        omega_f = 2.0 * 2.0 * math.pi / window
        key = min(int((sim.state.time - parted) / WINDOW), int(FLIGHT / WINDOW) - 1)
        row = (k_int, k_int / (0.5 * M * float(V @ V)), math.sqrt(2.0 * k_int / M) / omega_f / l, k_tol)
        if key not in peaks or row[0] > peaks[key][0]:
            peaks[key] = row
    return parted, peaks


def main(argv=None):
    cells_list = [int(a) for a in (argv if argv is not None else sys.argv[1:])] or [16, 30]
    print(f"| cells | parted at t | s after parting | largest K_int | K_int / K_rigid | amplitude A / l "
          f"| sleep tolerance K_tol (A = {AMPLITUDE:g} l) |")
    print("|---|---|---|---|---|---|---|")
    for cells in cells_list:
        parted, peaks = ringing(cells)
        n = int(FLIGHT / WINDOW)
        for key in sorted(peaks):
            k_int, rel, amp, k_tol = peaks[key]
            hi = FLIGHT if key == n - 1 else (key + 1) * WINDOW
            print(f"| {cells} | {parted:.3f} | {key * WINDOW:.1f}–{hi:.2f} | {k_int:.3g} | {rel:.2e} | {amp:.2e} | "
                  f"{k_tol:.3g} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
