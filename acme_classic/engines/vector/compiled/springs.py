"""The spring pass (5.7)-(5.8) compiled, over the numpy pass's arrays and
grid layout (``layout``): for each half direction d the springs from node g
to g + s_d, with the hysteretic law (or the thesis's), the dent and
fracture checks, and the energy, d_min and d_max the pass reports.

In parallel (thesis ch. 7): a lattice's rows (lines of nodes along its last
axis) are cut into slabs of two layers of its first axis, and the slabs in
two colours: all even slabs at once, then all odd ones.  A spring's second
end is at most one layer on, so two slabs of one colour never write the
same node, and every node's sum is added in the same order whatever the
number of threads: the frames are the same to the bit with 1 thread or N.

Within a slab, each direction's springs are worked in a few long flat
ranges (``segments``: the rows' stretches of springs at creation, joined
where few nodes lie between them; a sphere fills 52% of its box, the ranges
skip most of the rest).  A range is worked ``WIDTH`` nodes at a time: one
loop computes the forces (branch-free, so the processor runs it in vector
registers), two more add them to both ends.  Where a lattice can dent or
break, or follows the thesis's law, a scalar loop checks each spring
(``laws.breaks``, ``dents``, ``dented``) and marks broken ones for the
literal fracture code.
"""

import math

import numpy as np

from .jit import (breaks, dented, dents, hysteretic_step, inline, jit, parallel, prange, summed, tension_thesis,
                  TINY_DIST)

GAP = 24                  # stretches of springs less than this many nodes apart are worked as one range
WIDTH = 512               # nodes worked at once (the scratch forces stay in the first-level cache)


# -- the ranges, made once per lattice ------------------------------------------------------

def row_ranges(occupied, shape, shifts, off):
    """(lo, hi) (D, R) flat node ranges of each row's springs in each
    direction at creation: from the first node with a spring in that
    direction to one past the last; empty (lo = hi) where a row has none."""
    nx, ny, nz = shape if len(shape) == 3 else (shape[0], 1, shape[1])
    rows = nx * ny
    occ = occupied.reshape(-1)
    lo = np.zeros((len(shifts), rows), np.int64)
    hi = np.zeros((len(shifts), rows), np.int64)
    base = off + np.arange(rows) * nz
    for d, s in enumerate(shifts):
        has = np.zeros(len(occ), bool)
        has[:len(occ) - s] = occ[:len(occ) - s] & occ[s:]
        seg = has.reshape(rows, nz)
        any_ = seg.any(axis=1)
        first = np.argmax(seg, axis=1)
        last = nz - np.argmax(seg[:, ::-1], axis=1)
        lo[d] = np.where(any_, base + first, base)
        hi[d] = np.where(any_, base + last, base)
    return lo, hi


def segments(lo, hi, rows_per_slab, gap=GAP):
    """Each slab's springs of each direction as few long flat ranges: the
    rows' ranges of one slab joined where less than ``gap`` nodes lie
    between them (those nodes' springs are not alive: worked, they give
    nothing), so the loops run long.  Returns seg_lo, seg_hi and ptr
    (slabs, D + 1): slab k's ranges in direction d are
    seg_*[ptr[k, d]:ptr[k, d + 1]]."""
    nd, rows = lo.shape
    slabs = (rows + rows_per_slab - 1) // rows_per_slab
    seg_lo, seg_hi, ptr = [], [], np.zeros((slabs, nd + 1), np.int64)
    for k in range(slabs):
        rs = range(k * rows_per_slab, min(rows, (k + 1) * rows_per_slab))
        for d in range(nd):
            ptr[k, d] = len(seg_lo)
            for r in rs:
                a, b = int(lo[d, r]), int(hi[d, r])
                if b <= a:
                    continue
                if len(seg_lo) > ptr[k, d] and a - seg_hi[-1] < gap:
                    seg_hi[-1] = b
                else:
                    seg_lo.append(a)
                    seg_hi.append(b)
        ptr[k, nd] = len(seg_lo)
    return np.array(seg_lo, np.int64), np.array(seg_hi, np.int64), ptr


# -- the loops ------------------------------------------------------------------------------

@inline
def _row(al, ag, ah, x0, y0, z0, x1, y1, z1, dm, F, kc, ke, r0, all_aff, n):
    """n springs of one direction, the hysteretic law: F[0:3] the forces on
    the first ends (times 1/m), F[3] T², F[4] the length (r0 where the
    spring is not worked).  In 2D z0 and z1 are the same array, so dz = 0
    and the length is the 2-component one to the bit.  No branches inside
    the loop (the mask and the law are selects)."""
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
    the energy (thesis).  Returns the dents made."""
    made = 0
    for i in range(n):
        m = al[i] and (all_aff or ag[i] or ah[i])
        dist = _length(x0, x1, i, dim)
        rest_i = rest[i] if use_rest else r0
        if m and fracture > 0.0 and breaks(dist, r0, fracture):
            events[i] = 1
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
    return made


@summed
def _sum(x, n):
    s = 0.0
    for i in range(n):
        s += x[i]
    return s


@jit
def _slab(q, acc, alive, dm, rest, aff, events, seg_lo, seg_hi, ptr, shifts, kc, ke, rest0, axial, flags,
          thresholds, rng, out_e, out_ext, out_dented, slab, F):
    """Every direction of one slab: its ranges, ``F``'s width at a time;
    only the nodes of ``rng`` (the lattice's affected stretch) and their
    springs' other ends."""
    dim = q.shape[0]
    width = F.shape[1]
    all_aff, hysteretic, use_rest, checked = flags[0], flags[1], flags[2], flags[3]
    fracture, dent, plastic = thresholds[0], thresholds[1], thresholds[2] > 0.0
    z = dim - 1 if dim == 3 else 0                # 2D: the third component is x at both ends, dz = 0
    dmin, dmax, made = math.inf, 0.0, 0
    for d in range(shifts.shape[0]):
        sh = shifts[d]
        e = 0.0
        for k in range(ptr[slab, d], ptr[slab, d + 1]):
            start, stop = max(seg_lo[k], rng[0] - sh), min(seg_hi[k], rng[1])
            for lo in range(start, stop, width):
                hi = min(stop, lo + width)
                n = hi - lo
                al, ag, ah = alive[d, lo:hi], aff[lo:hi], aff[lo + sh:hi + sh]
                if checked or not hysteretic:
                    made += _row_checked(al, ag, ah, q[:, lo:hi], q[:, lo + sh:hi + sh], dm[d, lo:hi],
                                         rest[d, lo:hi], F, kc[d], ke[d], rest0[d], all_aff, hysteretic,
                                         use_rest, fracture, dent, plastic, events[d, lo:hi], n, dim)
                else:
                    _row(al, ag, ah, q[0, lo:hi], q[1, lo:hi], q[z, lo:hi], q[0, lo + sh:hi + sh],
                         q[1, lo + sh:hi + sh], q[z, lo + sh:hi + sh] if dim == 3 else q[z, lo:hi],
                         dm[d, lo:hi], F, kc[d], ke[d], rest0[d], all_aff, n)
                for c in range(dim):
                    a, b, f = acc[c, lo:hi], acc[c, lo + sh:hi + sh], F[c]
                    for i in range(n):
                        a[i] += f[i]
                    for i in range(n):
                        b[i] -= f[i]
                e += _sum(F[3], n)
                if axial[d]:
                    for i in range(n):
                        v = F[4, i]
                        dmin = min(dmin, v)
                        dmax = max(dmax, v)
        out_e[slab, d] = e
    out_ext[slab, 0], out_ext[slab, 1] = dmin, dmax
    out_dented[slab] = made


@parallel
def springs(q, acc, alive, dm, rest, aff, events, seg_lo, seg_hi, ptr, shifts, kc, ke, rest0, axial, flags,
            thresholds, rng, out_e, out_ext, out_dented, width):
    """The spring pass over one lattice: all even slabs at once, then all
    odd ones.  Per slab: each direction's Σ T² (or energy) in ``out_e``,
    the axial lengths' extremes in ``out_ext``, the dents in ``out_dented``."""
    slabs = ptr.shape[0]
    for colour in range(2):
        for k in prange((slabs - colour + 1) // 2):
            slab = 2 * k + colour
            F = np.empty((5, width))
            _slab(q, acc, alive, dm, rest, aff, events, seg_lo, seg_hi, ptr, shifts, kc, ke, rest0, axial, flags,
                  thresholds, rng, out_e, out_ext, out_dented, slab, F)
