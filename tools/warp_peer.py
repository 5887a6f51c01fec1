"""A peer to measure against: the same lattice stepped brute force by NVIDIA
Warp (``pip install warp-lang``; a tool dependency, never a run-time one),
with the same hysteretic law and velocity Verlet.

    python tools/warp_peer.py [--scene input/two_spheres_60.dat] [--steps 20]

Every spring of the scene (taken from the numpy engine's arrays, so the
lattice is ours to the spring) is worked every step, one Warp thread a
spring: its length, the hysteretic law with its turning point δ_m kept per
spring (``laws.hysteretic_step``, written again in Warp's language: it is
the peer's code, not ours), the force added to both ends with atomic adds;
then one thread a particle kicks and drifts.  Warp's CPU backend runs a
kernel's threads one after the other, so this is one core's brute force.
Prints one JSON line: particles, springs, seconds a step (the best of
three rounds of ``--steps``), spring-updates a second.  ``--law bilinear``
steps a law without state instead (k_extn stretched, k_comp pressed), a
calibration of the machine against other measurements of Warp.  ``bench.py --warp``
runs it beside our kernels.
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
    """(positions (N, 3), velocities (N, 3), ends (S, 2), rest (S,), k_comp/m (S,), k_extn/m (S,)) of a scene."""
    from acme_classic.scene import parse_scene
    from acme_classic.simulation import Simulation
    sim = Simulation(parse_scene(path), engine="numpy", kernels="numpy")
    eng = sim.engine
    nodes = np.flatnonzero(eng.mass_g > 0)
    index = np.full(eng.G, -1, np.int64)
    index[nodes] = np.arange(len(nodes))
    ends, rest, kc, ke = [], [], [], []
    for lat in eng.lattices:
        for d, s in enumerate(lat.shifts):
            g = np.flatnonzero(eng.alive[d][lat.segment]) + lat.off
            ends.append(np.stack([index[g], index[g + s]], axis=1))
            rest.append(np.full(len(g), lat.rest0[d]))
            kc.append(np.full(len(g), lat.kc[d] * lat.invm))
            ke.append(np.full(len(g), lat.ke[d] * lat.invm))
    q = np.ascontiguousarray(eng.q[:, nodes].T)
    if q.shape[1] == 2:
        q = np.concatenate([q, np.zeros((len(q), 1))], axis=1)
    qd = np.zeros_like(q)
    qd[:, :eng.dim] = eng.qd[:, nodes].T
    ends, rest, kc, ke = (np.concatenate(x) for x in (ends, rest, kc, ke))
    order = np.argsort(ends[:, 0], kind="stable")          # a particle's springs side by side (its force adds)
    return q, qd, ends[order].astype(np.int32), rest[order], kc[order], ke[order]


def run(path, steps, dt=1e-4, law="hysteretic"):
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
                kc: wp.array(dtype=wp.float64), ke: wp.array(dtype=wp.float64), dm: wp.array(dtype=wp.float64),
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
    def bilinear(q: wp.array(dtype=wp.vec3d), ends: wp.array2d(dtype=wp.int32), rest: wp.array(dtype=wp.float64),
                 kc: wp.array(dtype=wp.float64), ke: wp.array(dtype=wp.float64), dm: wp.array(dtype=wp.float64),
                 acc: wp.array(dtype=wp.vec3d)):
        i = wp.tid()
        a = ends[i, 0]
        b = ends[i, 1]
        x = q[b] - q[a]
        d = wp.length(x)
        delta = d - rest[i]
        t = wp.where(delta > wp.float64(0.0), ke[i], kc[i]) * delta     # no state: k_extn stretched, k_comp pressed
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

    q_np, qd_np, ends_np, rest_np, kc_np, ke_np = lattice(path)
    dev = "cpu"
    q = wp.array(q_np, dtype=wp.vec3d, device=dev)
    qd = wp.array(qd_np, dtype=wp.vec3d, device=dev)
    acc = wp.zeros(len(q_np), dtype=wp.vec3d, device=dev)
    ends = wp.array(ends_np, dtype=wp.int32, device=dev)
    rest, kc, ke = (wp.array(x, dtype=wp.float64, device=dev) for x in (rest_np, kc_np, ke_np))
    dm = wp.zeros(len(rest_np), dtype=wp.float64, device=dev)
    n, s = len(q_np), len(rest_np)
    dt = wp.float64(dt)

    def step():
        wp.launch(drift, dim=n, inputs=[q, qd, acc, dt], device=dev)
        wp.launch(springs if law == "hysteretic" else bilinear, dim=s, inputs=[q, ends, rest, kc, ke, dm, acc],
                  device=dev)
        wp.launch(kick, dim=n, inputs=[qd, acc, dt], device=dev)

    step()                                       # compiles (or loads Warp's kernel cache)
    wp.synchronize()
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(steps):
            step()
        wp.synchronize()
        best = min(best, (time.perf_counter() - t0) / steps)
    return {"particles": n, "springs": s, "step": best, "rate": s / best, "warp": wp.__version__, "law": law}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scene", default="input/two_spheres_60.dat")
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--law", choices=["hysteretic", "bilinear"], default="hysteretic",
                    help="hysteretic: ours, δ_m kept per spring (default); bilinear: no state (a calibration: "
                    "the issue measured Warp's with it too)")
    args = ap.parse_args(argv)
    print(json.dumps(run(os.path.join(ROOT, args.scene) if not os.path.isabs(args.scene) else args.scene,
                         args.steps, law=args.law)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
