"""A peer to measure against: the same lattice stepped brute force by NVIDIA
Warp (``pip install warp-lang``; a tool dependency, never a run-time one),
with the same hysteretic law and velocity Verlet.

    python tools/warp_peer.py [--scene input/two_spheres_60.dat] [--steps 10] [--variant plain|per-spring]

Every spring of the scene (taken from the numpy engine's arrays, so the
lattice is ours to the spring) is worked every step, one Warp thread a
spring: its length, the hysteretic law with its turning point δ_m kept per
spring (``laws.hysteretic_step``, written again in Warp's language: it is
the peer's code, not ours), the force added to both ends with atomic adds;
then one thread a particle kicks and drifts.  Warp's CPU backend runs a
kernel's threads one after the other, so this is one core's brute force.

``--variant plain`` (the default) is the peer a skilled Warp user writes:
the springs stored direction by direction (each lattice's springs of one
direction side by side, in the order of their first ends), every spring
reading its two int32 ends, its float64 rest length and its float64 δ_m,
and the constants of its direction (k_comp/m, k_extn/m) passed as scalars,
one launch a direction.  ``--variant per-spring`` reads the two constants
from per-spring arrays and sorts all springs by their first end (what an
earlier version of this peer did: about 1.6× slower, not the peer to beat).

Prints one JSON line: particles, springs, seconds a step (the best of five
rounds of ``--steps`` after three warm-up steps), spring-updates a second.
``--law bilinear`` steps a law without state instead (k_extn stretched,
k_comp pressed), a calibration of the machine against other measurements of
Warp.  ``bench.py --warp`` runs it beside our kernels.
"""

import argparse
import json
import os
import sys
import time

import numpy as np

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
sys.path.insert(0, ROOT)


def lattice(path):
    """(positions (N, 3), velocities (N, 3), blocks) of a scene: one block per
    lattice and direction, (ends (S, 2) int32, rest (S,), k_comp/m, k_extn/m),
    the ends in the order of the first one."""
    from acme_classic.scene import parse_scene
    from acme_classic.simulation import Simulation
    sim = Simulation(parse_scene(path), engine="numpy", kernels="numpy")
    eng = sim.engine
    nodes = np.flatnonzero(eng.mass_g > 0)
    index = np.full(eng.G, -1, np.int64)
    index[nodes] = np.arange(len(nodes))
    blocks = []
    for lat in eng.lattices:
        for d, s in enumerate(lat.shifts):
            g = np.flatnonzero(eng.alive[d][lat.segment]) + lat.off
            if len(g):
                ends = np.stack([index[g], index[g + s]], axis=1).astype(np.int32)
                blocks.append((ends, np.full(len(g), lat.rest0[d]), lat.kc[d] * lat.invm, lat.ke[d] * lat.invm))
    q = np.ascontiguousarray(eng.q[:, nodes].T)
    if q.shape[1] == 2:
        q = np.concatenate([q, np.zeros((len(q), 1))], axis=1)
    qd = np.zeros_like(q)
    qd[:, :eng.dim] = eng.qd[:, nodes].T
    return q, qd, blocks


def run(path, steps, dt=1e-4, law="hysteretic", variant="plain"):
    import warp as wp
    wp.config.quiet = True
    wp.init()

    @wp.func
    def hysteretic(delta: wp.float64, dm: wp.float64, kc: wp.float64, ke: wp.float64):
        s = wp.where(delta > wp.float64(0.0), wp.float64(1.0), wp.float64(0.0)) - \
            wp.where(delta < wp.float64(0.0), wp.float64(1.0), wp.float64(0.0))      # (branch-free: δ's sign is random)
        a = wp.abs(delta)
        b = wp.max(s * dm, a)
        t = s * wp.max(ke * a - (ke - kc) * b, wp.float64(0.0))
        return t, s * b

    @wp.kernel
    def springs(q: wp.array(dtype=wp.vec3d), ends: wp.array2d(dtype=wp.int32), rest: wp.array(dtype=wp.float64),
                dm: wp.array(dtype=wp.float64), kc: wp.float64, ke: wp.float64, acc: wp.array(dtype=wp.vec3d)):
        i = wp.tid()
        a = ends[i, 0]
        b = ends[i, 1]
        x = q[b] - q[a]
        d = wp.length(x)
        t, new = hysteretic(d - rest[i], dm[i], kc, ke)
        dm[i] = new
        f = x * (t / wp.max(d, wp.float64(1e-200)))
        wp.atomic_add(acc, a, f)
        wp.atomic_sub(acc, b, f)

    @wp.kernel
    def bilinear(q: wp.array(dtype=wp.vec3d), ends: wp.array2d(dtype=wp.int32), rest: wp.array(dtype=wp.float64),
                 dm: wp.array(dtype=wp.float64), kc: wp.float64, ke: wp.float64, acc: wp.array(dtype=wp.vec3d)):
        i = wp.tid()
        a = ends[i, 0]
        b = ends[i, 1]
        x = q[b] - q[a]
        d = wp.length(x)
        delta = d - rest[i]
        t = wp.where(delta > wp.float64(0.0), ke, kc) * delta     # no state: k_extn stretched, k_comp pressed
        f = x * (t / wp.max(d, wp.float64(1e-200)))
        wp.atomic_add(acc, a, f)
        wp.atomic_sub(acc, b, f)

    @wp.kernel
    def springs_per_spring(q: wp.array(dtype=wp.vec3d), ends: wp.array2d(dtype=wp.int32),
                           rest: wp.array(dtype=wp.float64), kc: wp.array(dtype=wp.float64),
                           ke: wp.array(dtype=wp.float64), dm: wp.array(dtype=wp.float64),
                           acc: wp.array(dtype=wp.vec3d)):
        i = wp.tid()
        a = ends[i, 0]
        b = ends[i, 1]
        x = q[b] - q[a]
        d = wp.length(x)
        t, new = hysteretic(d - rest[i], dm[i], kc[i], ke[i])
        dm[i] = new
        f = x * (t / wp.max(d, wp.float64(1e-200)))
        wp.atomic_add(acc, a, f)
        wp.atomic_sub(acc, b, f)

    @wp.kernel
    def drift(q: wp.array(dtype=wp.vec3d), qd: wp.array(dtype=wp.vec3d), acc: wp.array(dtype=wp.vec3d),
              dt: wp.float64):
        i = wp.tid()
        v = qd[i] + acc[i] * (wp.float64(0.5) * dt)
        qd[i] = v
        q[i] = q[i] + v * dt
        acc[i] = wp.vec3d(wp.float64(0.0), wp.float64(0.0), wp.float64(0.0))

    @wp.kernel
    def kick(qd: wp.array(dtype=wp.vec3d), acc: wp.array(dtype=wp.vec3d), dt: wp.float64):
        i = wp.tid()
        qd[i] = qd[i] + acc[i] * (wp.float64(0.5) * dt)

    q_np, qd_np, blocks = lattice(path)
    dev = "cpu"
    q = wp.array(q_np, dtype=wp.vec3d, device=dev)
    qd = wp.array(qd_np, dtype=wp.vec3d, device=dev)
    acc = wp.zeros(len(q_np), dtype=wp.vec3d, device=dev)
    n, s = len(q_np), sum(len(b[1]) for b in blocks)
    dt = wp.float64(dt)
    if variant == "plain":
        launches = []
        kernel = springs if law == "hysteretic" else bilinear
        for ends_np, rest_np, kc, ke in blocks:
            ends = wp.array(ends_np, dtype=wp.int32, device=dev)
            rest = wp.array(rest_np, dtype=wp.float64, device=dev)
            dm = wp.zeros(len(rest_np), dtype=wp.float64, device=dev)
            launches.append((len(rest_np), [q, ends, rest, dm, wp.float64(kc), wp.float64(ke), acc]))
    else:
        ends_np = np.concatenate([b[0] for b in blocks])
        rest_np = np.concatenate([b[1] for b in blocks])
        kc_np = np.concatenate([np.full(len(b[1]), b[2]) for b in blocks])
        ke_np = np.concatenate([np.full(len(b[1]), b[3]) for b in blocks])
        order = np.argsort(ends_np[:, 0], kind="stable")
        ends = wp.array(ends_np[order], dtype=wp.int32, device=dev)
        rest, kcs, kes = (wp.array(x[order], dtype=wp.float64, device=dev) for x in (rest_np, kc_np, ke_np))
        dm = wp.zeros(s, dtype=wp.float64, device=dev)
        kernel = springs_per_spring
        launches = [(s, [q, ends, rest, kcs, kes, dm, acc])]

    def step():
        wp.launch(drift, dim=n, inputs=[q, qd, acc, dt], device=dev)
        for count, inputs in launches:
            wp.launch(kernel, dim=count, inputs=inputs, device=dev)
        wp.launch(kick, dim=n, inputs=[qd, acc, dt], device=dev)

    for _ in range(3):                           # compiles (or loads Warp's kernel cache), warms up
        step()
    wp.synchronize()
    best = np.inf
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(steps):
            step()
        wp.synchronize()
        best = min(best, (time.perf_counter() - t0) / steps)
    return {"particles": n, "springs": s, "step": best, "rate": s / best, "warp": wp.__version__, "law": law,
            "variant": variant}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scene", default="input/two_spheres_60.dat")
    ap.add_argument("--steps", type=int, default=10)
    ap.add_argument("--law", choices=["hysteretic", "bilinear"], default="hysteretic",
                    help="hysteretic: ours, δ_m kept per spring (default); bilinear: no state (a calibration: "
                    "the issue measured Warp's with it too)")
    ap.add_argument("--variant", choices=["plain", "per-spring"], default="plain",
                    help="plain: springs direction by direction, constants per direction (default, the peer); "
                    "per-spring: constants from per-spring arrays, springs sorted by first end")
    args = ap.parse_args(argv)
    print(json.dumps(run(os.path.join(ROOT, args.scene) if not os.path.isabs(args.scene) else args.scene,
                         args.steps, law=args.law, variant=args.variant)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
