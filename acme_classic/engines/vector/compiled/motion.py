"""The update (5.5)-(5.6), the kick and the motion the timestep needs
(ch. 4), compiled, over the nodes that hold particles.

Each movable lattice's particles lie in runs of nodes (``node_runs``: the
rows' occupied stretches, joined where few empty nodes lie between); the
runs are dealt into blocks of about ``BLOCK`` nodes (``blocks``), and the
blocks run in parallel.  A node is written by its own block only, and every
sum (Σ m·v²) is made per block and added in block order, so the results
are the same with any number of threads.
"""

import math

import numpy as np

from .jit import jit, parallel, prange

GAP = 24                  # occupied stretches less than this many nodes apart are one run
BLOCK = 16384             # nodes per parallel block


def node_runs(occupied, off, gap=GAP):
    """(lo, hi) flat ranges covering the ``True`` nodes of a lattice's
    segment (``occupied``, flat), joined where less than ``gap`` empty nodes
    lie between two."""
    occ = np.asarray(occupied, bool).reshape(-1)
    edges = np.diff(np.concatenate(([0], occ.view(np.int8), [0])))
    lo, hi = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    if len(lo) > 1:
        join = lo[1:] - hi[:-1] < gap
        keep_lo = np.concatenate(([True], ~join))
        keep_hi = np.concatenate((~join, [True]))
        lo, hi = lo[keep_lo], hi[keep_hi]
    return lo.astype(np.int64) + off, hi.astype(np.int64) + off


def blocks(lo, hi, size=BLOCK):
    """ptr (n_blocks + 1,): block k's runs are lo[ptr[k]:ptr[k + 1]] (about
    ``size`` nodes a block, whole runs)."""
    ptr, count = [0], 0
    for i in range(len(lo)):
        count += int(hi[i] - lo[i])
        if count >= size:
            ptr.append(i + 1)
            count = 0
    if ptr[-1] != len(lo):
        ptr.append(len(lo))
    return np.array(ptr, np.int64)


@parallel
def prepare(a, gravity, movable, lo, hi, ptr):
    """The accelerations before the forces: gravity on movable particles, 0
    elsewhere in the runs."""
    dim = a.shape[0]
    for k in prange(len(ptr) - 1):
        for r in range(ptr[k], ptr[k + 1]):
            for c in range(dim):
                g_c = gravity[c]
                for g in range(lo[r], hi[r]):
                    a[c, g] = g_c if movable[g] else 0.0


@parallel
def update(q, qd, a, lo, hi, ptr, dt, kick, verlet, gravity, movable):
    """(5.5)-(5.6): velocity Verlet's kick then p + v·t, or the thesis's
    p + v·t + a·t²/2 and v + a·t; then, the old accelerations used, the
    new ones start as ``prepare`` starts them (one pass, not two)."""
    dim = q.shape[0]
    half = 0.5 * dt * dt
    for k in prange(len(ptr) - 1):
        for r in range(ptr[k], ptr[k + 1]):
            for c in range(dim):
                g_c = gravity[c]
                for g in range(lo[r], hi[r]):
                    if verlet:
                        qd[c, g] += a[c, g] * kick
                        q[c, g] += qd[c, g] * dt
                    else:
                        q[c, g] += qd[c, g] * dt
                        q[c, g] += a[c, g] * half
                        qd[c, g] += a[c, g] * kick
                    a[c, g] = g_c if movable[g] else 0.0


@parallel
def kick_motion(qd, a, mass, lo, hi, ptr, kick, do_kick, out_k, out_lo, out_hi):
    """Velocity Verlet's second half kick v ← v + a·kick (when ``do_kick``),
    then per block Σ m·v² and each velocity component's extremes over the
    particles (mass > 0)."""
    dim = qd.shape[0]
    for k in prange(len(ptr) - 1):
        s = 0.0
        for c in range(dim):
            vmin, vmax = math.inf, -math.inf
            for r in range(ptr[k], ptr[k + 1]):
                for g in range(lo[r], hi[r]):
                    if do_kick:
                        qd[c, g] += a[c, g] * kick
                    v = qd[c, g]
                    m = mass[g]
                    s += m * v * v
                    if m > 0.0:
                        vmin = min(vmin, v)
                        vmax = max(vmax, v)
            out_lo[k, c], out_hi[k, c] = vmin, vmax
        out_k[k] = s


@jit
def moments(q, qd, mass, nodes):
    """One object's rigid motion's sums (``sleep.rigid_motion``), over its
    nodes in order: M, centre c, velocity V, Σ m r rᵀ and Σ m r uᵀ (r = x − c,
    u = v − V), and the positions' extremes."""
    dim = q.shape[0]
    M = 0.0
    c, V = np.zeros(dim), np.zeros(dim)
    lo, hi = np.full(dim, math.inf), np.full(dim, -math.inf)
    for g in nodes:
        m = mass[g]
        M += m
        for k in range(dim):
            x = q[k, g]
            c[k] += m * x
            V[k] += m * qd[k, g]
            lo[k] = min(lo[k], x)
            hi[k] = max(hi[k], x)
    c /= M
    V /= M
    S, A = np.zeros((dim, dim)), np.zeros((dim, dim))
    r, u = np.empty(dim), np.empty(dim)
    for g in nodes:
        m = mass[g]
        for k in range(dim):
            r[k] = q[k, g] - c[k]
            u[k] = qd[k, g] - V[k]
        for j in range(dim):
            mr = m * r[j]
            for k in range(dim):
                S[j, k] += mr * r[k]
                A[j, k] += mr * u[k]
    return M, c, V, S, A, lo, hi


@jit
def internal_energy(q, qd, mass, nodes, c, V, W):
    """½ Σ m |v − V − ω × r|², ω × r = W r (W the cross-product matrix of ω;
    in 2D W = ω [[0, −1], [1, 0]])."""
    dim = q.shape[0]
    k_int = 0.0
    r = np.empty(dim)
    for g in nodes:
        for k in range(dim):
            r[k] = q[k, g] - c[k]
        s = 0.0
        for j in range(dim):
            w = 0.0
            for k in range(dim):
                w += W[j, k] * r[k]
            e = qd[j, g] - V[j] - w
            s += e * e
        k_int += mass[g] * s
    return 0.5 * k_int
