"""The smoothed bumpers' pair search compiled (``engines/vector/field.py``
says what it finds; these loops find the same pairs in the same order).

``boxes`` and ``inside``: the candidates, the particles of each body inside
another body's box grown by two spacings (and every particle of a cracked
body).  ``neighbours``: over the candidates sorted by cell of that size,
each candidate against the 3^dim cells around its own, keeping the pairs a
before b closer than the reach that are of two bodies, or of two objects
of one body, or of one cracked body (bonded pairs of one lattice are left
out afterwards, by ``field._bonded``, as on the numpy path).
"""

import math

import numpy as np

from .jit import jit, parallel, prange


CHUNK = 8192              # nodes per parallel piece of a body


def chunks(starts, ends, size=CHUNK):
    """(lo, hi, body index) of pieces of at most ``size`` nodes, each within one body."""
    lo, hi, body = [], [], []
    for i, (s, e) in enumerate(zip(starts, ends)):
        for k in range(int(s), int(e), size):
            lo.append(k)
            hi.append(min(int(e), k + size))
            body.append(i)
    return np.array(lo, np.int64), np.array(hi, np.int64), np.array(body, np.int64)


@parallel
def _chunk_boxes(q, nodes, c_lo, c_hi, out_lo, out_hi):
    dim = q.shape[0]
    for k in prange(len(c_lo)):
        mn = np.full(dim, math.inf)
        mx = np.full(dim, -math.inf)
        for i in range(c_lo[k], c_hi[k]):
            g = nodes[i]
            for c in range(dim):
                x = q[c, g]
                mn[c] = min(mn[c], x)
                mx[c] = max(mx[c], x)
        out_lo[k], out_hi[k] = mn, mx


def boxes(q, nodes, pieces, n_bodies, reach):
    """(lo, hi) (bodies, dim): each body's box grown by ``reach``."""
    c_lo, c_hi, c_body = pieces
    dim = q.shape[0]
    out_lo, out_hi = np.empty((len(c_lo), dim)), np.empty((len(c_lo), dim))
    _chunk_boxes(q, nodes, c_lo, c_hi, out_lo, out_hi)
    lo, hi = np.full((n_bodies, dim), np.inf), np.full((n_bodies, dim), -np.inf)
    np.minimum.at(lo, c_body, out_lo)
    np.maximum.at(hi, c_body, out_hi)
    return lo - reach, hi + reach


@parallel
def inside(q, nodes, c_lo, c_hi, c_body, lo, hi, cracked):
    """A mask over ``nodes`` (sorted by body): the particles inside another
    body's box, and every particle of a cracked body."""
    dim = q.shape[0]
    nb = lo.shape[0]
    keep = np.zeros(len(nodes), np.bool_)
    for k in prange(len(c_lo)):
        i = c_body[k]
        if cracked[i]:
            keep[c_lo[k]:c_hi[k]] = True
            continue
        for j in range(nb):
            if j == i:
                continue
            overlap = True
            for c in range(dim):
                overlap = overlap and lo[j, c] <= hi[i, c] and hi[j, c] >= lo[i, c]
            if not overlap:
                continue
            for n in range(c_lo[k], c_hi[k]):
                g = nodes[n]
                box = True
                for c in range(dim):
                    x = q[c, g]
                    box = box and lo[j, c] <= x <= hi[j, c]
                keep[n] = keep[n] or box
    return keep


@jit
def _bonded(a, b, lat_off, stencil, stencil_dir, alive):
    """``field._bonded`` for one pair a < b of one body: of one lattice, a
    stencil neighbour (one of its positive flat shifts: the padding makes
    the shift say the offset), and its spring there or never one."""
    L = len(lat_off) - 1
    for k in range(L):
        if lat_off[k] <= a < lat_off[k + 1]:
            if not (lat_off[k] <= b < lat_off[k + 1]):
                return False
            delta = b - a
            for j in range(stencil.shape[1]):
                if stencil[k, j] == delta:
                    d = stencil_dir[k, j]
                    return d < 0 or alive[d, a]
            return False
    return False


@jit
def neighbours(skey, snode, q, offsets, reach2, body_of, obj_of, cracked_body, dense, cap, lat_off, stencil,
               stencil_dir, alive):
    """Pairs (a, b, d) of candidates in neighbouring cells, a < b, closer
    than √reach2, not of one object of one uncracked body: for each
    candidate in cell order, the cells in ``offsets`` order, the others in
    cell order.  ``dense`` > 0: the keys run below it, so a table of each
    key's first candidate finds a cell at once (else a binary search).  A
    candidate's own object's candidates in a cell (one run: the candidates
    are in node order within a cell, and an object's nodes are one lattice)
    are stepped over at once.  Pairs of one cracked body that are bonded
    (``_bonded``) are left out as they are found.  At most ``cap`` pairs are
    written; the count returned is of all of them (more than ``cap``: call
    again with room)."""
    n = len(skey)
    dim = q.shape[0]
    first = np.empty(dense + 1 if dense > 0 else 1, np.int64)
    if dense > 0:
        j = 0
        for k in range(dense + 1):
            while j < n and skey[j] < k:
                j += 1
            first[k] = j
    sobj = np.empty(n, np.int64)                 # the candidates' objects, in cell order
    for j in range(n):
        sobj[j] = obj_of[snode[j]]
    run_end = np.empty(n, np.int64)              # where the run of one object's candidates in one cell ends
    for j in range(n - 1, -1, -1):
        same = j + 1 < n and skey[j + 1] == skey[j] and sobj[j + 1] == sobj[j]
        run_end[j] = run_end[j + 1] if same else j + 1
    A = np.empty(cap, np.int64)
    B = np.empty(cap, np.int64)
    D = np.empty(cap)
    m = 0
    for i in range(n):
        a = snode[i]
        oa = sobj[i]
        own = not cracked_body[body_of[a]]             # its own object's candidates are skipped, run by run
        for o in range(len(offsets)):
            target = skey[i] + offsets[o]
            if dense > 0:
                j, stop = first[target], first[target + 1]
            else:
                j = np.searchsorted(skey, target)
                stop = j
                while stop < n and skey[stop] == target:
                    stop += 1
            while j < stop:
                b = snode[j]
                if own and sobj[j] == oa:
                    j = run_end[j]
                    continue
                j += 1
                if a >= b:
                    continue
                d2 = 0.0
                for c in range(dim):
                    x = q[c, b] - q[c, a]
                    d2 += x * x
                if d2 < reach2:
                    if not own and body_of[b] == body_of[a] and _bonded(a, b, lat_off, stencil, stencil_dir, alive):
                        continue
                    if m < cap:                   # (arrays grown inside the loop would cost it ten times over)
                        A[m], B[m], D[m] = a, b, math.sqrt(d2)
                    m += 1
    k = min(m, cap)
    return A[:k].copy(), B[:k].copy(), D[:k].copy(), m
