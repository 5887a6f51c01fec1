"""The spring pass (5.7)-(5.8) compiled, over the numpy pass's arrays and
grid layout (``layout``): for each half direction d the springs from node g
to g + s_d, with the hysteretic law (or the thesis's), the dent and
fracture checks, and the energy, d_min and d_max the pass reports.

In parallel (thesis ch. 7): every lattice is cut into slabs, each one layer
of its first axis (``LAYER_NODES`` nodes at least: thin lattices take a few
layers a slab), and the slabs in two colours.  A spring's second end is at
most one layer on, so two slabs of one colour never write the same node.
All even slabs of every lattice are worked at once, then all odd ones: two
waits an interval, and many more slabs than threads, dealt one at a time
to whichever thread is free (``numba.set_parallel_chunksize``), so a thread
the system takes away for a while holds up one slab, not half the pass.
Every node's sum is added in the same order whatever the number of
threads: the frames are the same to the bit with 1 thread or N.

Within a slab, the work goes chunk by chunk (``WIDTH`` nodes of its
occupied runs, ``motion.node_runs``), and for each chunk direction by
direction: a chunk's positions and accelerations and the rows one layer on
stay in the first-level cache for all of its directions.  A direction's
springs of one chunk are one loop that computes the forces, adds them to
the first ends and keeps them (branch-free, so the processor runs it in
vector registers: ``_row``), and one loop that takes them from the second
ends.  Where a lattice can dent or break, or follows the thesis's law, a
scalar loop checks each spring (``laws.breaks``, ``dents``, ``dented``)
and marks broken ones in ``events`` (``_row_checked``).

Why not the other orders (measured on the 60-cell pair, every particle
affected): direction by direction over a whole slab (the earlier form)
passes the slab through the cache 13 times; a node at a time with all its
springs (the force on the first end in registers) cannot be vectorised,
since the second ends of the springs along the rows are the next nodes.
"""

import math

import numpy as np

from .jit import (breaks, dented, dents, extremes, hysteretic_step, inline, jit, parallel, prange, summed,
                  tension_thesis, TINY_DIST)
from .motion import node_runs

WIDTH = 256               # nodes a chunk (its forces, positions and the second ends' rows stay in the L1 cache)
GAP = 64                  # occupied stretches less than this many nodes apart are one chunk (a masked spring costs
                          # less than a loop's start: measured, 24 → 64 saves a tenth of the pass on the 60-cell pair)
LAYER_NODES = 2048        # a slab holds at least this many nodes (whole layers of the first axis)


# -- the chunks, made once per lattice ------------------------------------------------------

def slab_layers(shape):
    """Layers of the first axis in a slab: one, or as many as make ``LAYER_NODES``."""
    layer = int(np.prod(shape[1:]))
    return max(1, -(-LAYER_NODES // layer))


def chunks(occupied, shape, off, width=WIDTH, gap=GAP):
    """The lattice's occupied runs (joined across gaps under ``gap`` nodes)
    cut at slab boundaries and into pieces of at most ``width`` nodes: (lo, hi) flat node ranges and ptr (slabs + 1,):
    slab k's chunks are lo[ptr[k]:ptr[k + 1]].  Every spring's first end is
    an occupied node, so the chunks hold every spring."""
    run_lo, run_hi = node_runs(occupied, off, gap)
    slab_nodes = slab_layers(shape) * int(np.prod(shape[1:]))
    size = int(np.prod(shape))
    slabs = -(-size // slab_nodes)
    lo, hi, ptr = [], [], [0]
    r = 0
    for k in range(slabs):
        a, b = off + k * slab_nodes, off + min(size, (k + 1) * slab_nodes)
        while r < len(run_lo) and run_hi[r] <= a:
            r += 1
        j = r
        while j < len(run_lo) and run_lo[j] < b:
            x0, x1 = max(int(run_lo[j]), a), min(int(run_hi[j]), b)
            for c in range(x0, x1, width):
                lo.append(c)
                hi.append(min(x1, c + width))
            j += 1
        ptr.append(len(lo))
    return np.array(lo, np.int64), np.array(hi, np.int64), np.array(ptr, np.int64)


# -- the loops ------------------------------------------------------------------------------

@inline
def _row(al, ag, ah, x0, y0, z0, x1, y1, z1, dm, F, kc, ke, r0, all_aff, n):
    """n springs of one direction, the hysteretic law: F[0:3] the forces on
    the first ends (times 1/m), F[3] T², F[4] the length (r0 where the
    spring is not worked).  In 2D z0 and z1 are the same array, so dz = 0
    and the length is the 2-component one to the bit.  No branches inside
    the loop (the mask and the law are selects).  (``_row_breaking`` repeats
    its lines rather than sharing them through a function: a loop whose
    body calls one, even inlined, is no longer vectorised by numba.)"""
    for i in range(n):
        m = al[i] & (all_aff | ag[i] | ah[i])
        dx = x1[i] - x0[i]
        dy = y1[i] - y0[i]
        dz = z1[i] - z0[i]
        dist = math.sqrt(dx * dx + dy * dy + dz * dz)
        old = dm[i]
        t, new = hysteretic_step(dist - r0, old, kc, ke)
        t = t if m else 0.0
        dm[i] = new if m else old
        s = t / max(dist, TINY_DIST)
        F[0, i] = s * dx
        F[1, i] = s * dy
        F[2, i] = s * dz
        F[3, i] = t * t
        F[4, i] = dist if m else r0


@inline
def _row_breaking(al, ag, ah, x0, y0, z0, x1, y1, z1, dm, F, ev, kc, ke, r0, all_aff, fracture, n):
    """``_row`` where springs can break but not dent (a brittle lattice under
    the hysteretic law): fracture first (``laws.breaks``: the spring is
    marked in ``ev`` and gives no force), branch-free like ``_row``.
    Returns the springs broken."""
    count = 0
    for i in range(n):
        m = al[i] & (all_aff | ag[i] | ah[i])
        dx = x1[i] - x0[i]
        dy = y1[i] - y0[i]
        dz = z1[i] - z0[i]
        dist = math.sqrt(dx * dx + dy * dy + dz * dz)
        brk = m & breaks(dist, r0, fracture)
        ev[i] = 1 if brk else 0
        count += 1 if brk else 0
        m = m & (brk ^ True)
        old = dm[i]
        t, new = hysteretic_step(dist - r0, old, kc, ke)
        t = t if m else 0.0
        dm[i] = new if m else old
        s = t / max(dist, TINY_DIST)
        F[0, i] = s * dx
        F[1, i] = s * dy
        F[2, i] = s * dz
        F[3, i] = t * t
        F[4, i] = dist if m else r0
    return count


@inline
def _length(x0, x1, i, dim):
    """|x1 − x0| of spring i (2 or 3 components)."""
    dx = x1[0, i] - x0[0, i]
    dy = x1[1, i] - x0[1, i]
    if dim == 2:
        return math.sqrt(dx * dx + dy * dy)
    dz = x1[2, i] - x0[2, i]
    return math.sqrt(dx * dx + dy * dy + dz * dz)


@inline
def _row_checked(al, ag, ah, x0, x1, dm, rest, F, kc, ke, r0, all_aff, hysteretic, use_rest, fracture, dent,
                 plastic, events, n, dim):
    """``_row`` where springs can break or dent, or the law is the thesis's:
    fracture first (the spring is marked in ``events`` and gives no force),
    then dents (its rest length and δ_m move).  F[3] is T² (hysteretic) or
    the energy (thesis).  Returns (the dents made, the springs broken)."""
    made = 0
    broke = 0
    for i in range(n):
        m = al[i] and (all_aff or ag[i] or ah[i])
        dist = _length(x0, x1, i, dim)
        rest_i = rest[i] if use_rest else r0
        if m and fracture > 0.0 and breaks(dist, r0, fracture):
            events[i] = 1
            broke += 1
            m = False
        if m and dent > 0.0 and dents(dist, rest_i, r0, dent, plastic):
            rest_i, new_dm = dented(dist, rest_i, r0, dent, plastic)
            rest[i] = rest_i
            if hysteretic:
                dm[i] = new_dm
            made += 1
        if hysteretic:
            old = dm[i]
            t, new = hysteretic_step(dist - rest_i, old, kc, ke)
            dm[i] = new if m else old
            e = t * t
        else:
            t, e = tension_thesis(dist - rest_i, kc, ke)
        t = t if m else 0.0
        s = t / max(dist, TINY_DIST)
        for c in range(dim):
            F[c, i] = s * (x1[c, i] - x0[c, i])
        F[3, i] = e if m else 0.0
        F[4, i] = dist if m else r0
    return made, broke


@summed
def _sum(x, n):
    """Σ x[:n] in any order (vectorised; the same order every run)."""
    s = 0.0
    for i in range(n):
        s += x[i]
    return s


@extremes
def _extremes(x, n, lo, hi):
    """min(lo, x[:n]), max(hi, x[:n]) (vectorised)."""
    for i in range(n):
        lo = min(lo, x[i])
        hi = max(hi, x[i])
    return lo, hi


@jit
def _slab(q, acc, alive, dm, rest, aff, events, c_lo, c_hi, ptr, slab, lat, shifts, kc, ke, rest0, axial, flags,
          thresholds, rng, out_e, out_ext, out_dented, out_broken, F):
    """Every chunk of one slab of lattice ``lat``, each in every direction;
    only the nodes of ``rng[lat]`` (the lattice's affected stretch) and
    their springs' other ends."""
    dim = q.shape[0]
    three = dim == 3
    nd = shifts.shape[1]
    all_aff, hysteretic, use_rest, checked = flags[lat, 0], flags[lat, 1], flags[lat, 2], flags[lat, 3]
    fracture, dent, plastic = thresholds[lat, 0], thresholds[lat, 1], thresholds[lat, 2] > 0.0
    r_lo, r_hi = rng[lat, 0], rng[lat, 1]
    z = dim - 1 if three else 0                   # 2D: the third component is x at both ends, dz = 0
    dmin, dmax, made, broke = math.inf, 0.0, 0, 0
    for d in range(nd):
        out_e[slab, d] = 0.0
    for k in range(ptr[slab], ptr[slab + 1]):
        for d in range(nd):
            sh = shifts[lat, d]
            lo, hi = max(c_lo[k], r_lo - sh), min(c_hi[k], r_hi)
            if hi <= lo:
                continue
            n = hi - lo
            al, ag, ah = alive[d, lo:hi], aff[lo:hi], aff[lo + sh:hi + sh]
            if checked and hysteretic and dent == 0.0:
                broke += _row_breaking(alive[d, lo:hi], aff[lo:hi], aff[lo + sh:hi + sh], q[0, lo:hi], q[1, lo:hi],
                              q[z, lo:hi], q[0, lo + sh:hi + sh], q[1, lo + sh:hi + sh],
                              q[z, lo + sh:hi + sh] if three else q[z, lo:hi], dm[d, lo:hi], F, events[d, lo:hi],
                              kc[lat, d], ke[lat, d], rest0[lat, d], all_aff, fracture, n)
            elif checked or not hysteretic:
                m_, b_ = _row_checked(al, ag, ah, q[:, lo:hi], q[:, lo + sh:hi + sh], dm[d, lo:hi], rest[d, lo:hi], F,
                                     kc[lat, d], ke[lat, d], rest0[lat, d], all_aff, hysteretic, use_rest, fracture,
                                     dent, plastic, events[d, lo:hi], n, dim)
                made += m_
                broke += b_
            else:
                _row(al, ag, ah, q[0, lo:hi], q[1, lo:hi], q[z, lo:hi], q[0, lo + sh:hi + sh],
                     q[1, lo + sh:hi + sh], q[z, lo + sh:hi + sh] if three else q[z, lo:hi], dm[d, lo:hi], F,
                     kc[lat, d], ke[lat, d], rest0[lat, d], all_aff, n)
            for c in range(dim):
                a, b, f = acc[c, lo:hi], acc[c, lo + sh:hi + sh], F[c]
                for i in range(n):
                    a[i] += f[i]
                for i in range(n):
                    b[i] -= f[i]
            out_e[slab, d] += _sum(F[3], n)
            if axial[d]:
                dmin, dmax = _extremes(F[4], n, dmin, dmax)
    out_ext[slab, 0], out_ext[slab, 1] = dmin, dmax
    out_dented[slab] = made
    out_broken[slab] = broke


@parallel
def springs(q, acc, alive, dm, rest, aff, events, c_lo, c_hi, ptr, slab_lat, phase_ptr, shifts, kc, ke, rest0,
            axial, flags, thresholds, rng, out_e, out_ext, out_dented, out_broken, width):
    """The spring pass over the slabs of ``slab_lat`` (each slab's lattice):
    the slabs phase_ptr[0]:phase_ptr[1] (one colour) at once, then
    phase_ptr[1]:phase_ptr[2] (the other).  Per slab: each direction's Σ T²
    (or energy) in ``out_e``, the axial lengths' extremes in ``out_ext``,
    the dents in ``out_dented``, the springs broken in ``out_broken``.  Constants are per lattice (rows) and
    direction (columns)."""
    for colour in range(2):
        for k in prange(phase_ptr[colour], phase_ptr[colour + 1]):
            F = np.empty((5, width))
            _slab(q, acc, alive, dm, rest, aff, events, c_lo, c_hi, ptr, k, slab_lat[k], shifts, kc, ke, rest0,
                  axial, flags, thresholds, rng, out_e, out_ext, out_dented, out_broken, F)
