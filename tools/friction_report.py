"""Friction against theory at two resolutions (the numbers in
docs/friction.md).

    python tools/friction_report.py [--quick]

Rows: the issue's block (6×4, e = 0.5, pushed at 4 along a fixed floor,
gravity 10) with μ = 0 under both contacts and with μ = 0.3 (deceleration
against μ·g, distance to rest against v²/(2μg)); a disc and a sphere
released on a ramp (gravity turned by θ over a fixed floor, e = 0.8) rolling
(θ = 45°, μ = 0.8: tan θ below 3μ and 3.5μ) against (2/3)·g·sin θ and
(5/7)·g·sin θ, and sliding (θ = 80°) against g·(sin θ − μ·cos θ); and the
rolling disc's rolling resistance with the material's restitution.  Numpy
engine; a few minutes (``--quick``: 2D only).
"""

import argparse
import math
import os
import sys
import time

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, "tests"))

from friction_scenes import G, acceleration, block_scene, deceleration, resting, rolling, track  # noqa: E402


def block_rows():
    rows = []
    for label, mu, cells, extra in (("μ = 0, contact all", 0.0, 12, ""),
                                    ("μ = 0, contact peripheral", 0.0, 12, "contact peripheral"),
                                    ("μ = 0.3", 0.3, 12, ""), ("μ = 0.3", 0.3, 24, "")):
        t0 = time.perf_counter()
        res, _ = track(block_scene(mu, cells=cells, extra=extra), 2.0 if mu == 0 else 2.0, "block")
        a = deceleration(res)
        theory = mu * G
        travel = res[-1, 1] - res[0, 1]
        stop = f"{travel:.3f} vs {4.0 ** 2 / (2 * mu * G):.3f}" if mu else f"v at 2 s {res[-1, 2]:.3f}"
        rows.append((f"block, {label}", cells, f"{a:.4f} ({a / G:.4f} g)", f"{theory:.2f}",
                     f"{(a - theory) / theory:+.1%}" if mu else "", stop, f"{time.perf_counter() - t0:.0f}"))
    return rows


def ramp_rows(quick):
    rows = []
    cases = [(2, 12), (2, 24)] + ([] if quick else [(3, 12), (3, 16)])
    for regime, theta, mu in (("rolls", 45.0, 0.8), ("slides", 80.0, 0.8)):
        th = math.radians(theta)
        for dim, cells in cases:
            if regime == "slides" and dim == 3 and cells > 12:
                continue
            t0 = time.perf_counter()
            res, _ = track(resting(theta, mu, cells, dim), 1.0 if regime == "rolls" else 0.8, "ball")
            a = acceleration(res)
            theory = rolling(dim) * G * math.sin(th) if regime == "rolls" else G * (math.sin(th) - mu * math.cos(th))
            late = res[:, 0] > 0.5
            ratio = float((res[late, 2] / res[late, 3]).mean()) / 3.0
            rows.append((f"{'disc' if dim == 2 else 'sphere'} {regime}, θ = {theta:g}°, μ = {mu}", cells,
                         f"{a:.4f}", f"{theory:.4f}", f"{(a - theory) / theory:+.1%}", f"v/(ωR) {ratio:.3f}",
                         f"{time.perf_counter() - t0:.0f}"))
    return rows


def resistance_rows():
    rows = []
    th = math.radians(45.0)
    theory = rolling(2) * G * math.sin(th)
    for e in (1.0, 0.8, 0.5):
        for cells in (12, 24):
            t0 = time.perf_counter()
            res, _ = track(resting(45.0, 0.8, cells, 2, e=e), 1.0, "ball")
            a = acceleration(res)
            rows.append((f"disc rolls, e = {e}", cells, f"{a:.4f}", f"{theory:.4f}", f"{(a - theory) / theory:+.1%}", "",
                         f"{time.perf_counter() - t0:.0f}"))
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="2D only")
    args = ap.parse_args(argv)
    print("| case | cells | measured (deceleration or acceleration) | theory | error | also | s |")
    print("|---|---|---|---|---|---|---|")
    for rows in (block_rows(), ramp_rows(args.quick), resistance_rows()):
        for row in rows:
            print("| " + " | ".join(str(x) for x in row) + " |")
            sys.stdout.flush()


if __name__ == "__main__":
    main()
