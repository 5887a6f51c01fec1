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
def _prepare(skey, snode, q, obj_of, body_of, lat_off, dense):
    """What the search reads, in cell order: each key's first candidate
    (``dense``), the candidates' objects, bodies, lattices and positions,
    and where each run of one object's candidates in one cell ends."""
    n = len(skey)
    dim = q.shape[0]
    first = np.empty(dense + 1 if dense > 0 else 1, np.int64)
    if dense > 0:
        j = 0
        for k in range(dense + 1):
            while j < n and skey[j] < k:
                j += 1
            first[k] = j
    sobj = np.empty(n, np.int64)
    sbody = np.empty(n, np.int64)
    slat = np.empty(n, np.int64)
    spos = np.empty((n, dim))
    L = len(lat_off) - 1
    for j in range(n):
        g = snode[j]
        sobj[j] = obj_of[g]
        sbody[j] = body_of[g]
        lat = -1
        for k in range(L):
            if lat_off[k] <= g < lat_off[k + 1]:
                lat = k
        slat[j] = lat
        for c in range(dim):
            spos[j, c] = q[c, g]
    run_end = np.empty(n, np.int64)
    for j in range(n - 1, -1, -1):
        same = j + 1 < n and skey[j + 1] == skey[j] and sobj[j + 1] == sobj[j]
        run_end[j] = run_end[j + 1] if same else j + 1
    return first, sobj, sbody, slat, spos, run_end


@parallel
def _search(skey, snode, offsets, reach2, cracked_body, dense, first, sobj, sbody, slat, spos, run_end, chunk,
            bond_dir, bond_span, alive, cap, A, B, D, counts):
    """The pairs the candidates of chunk k (``chunk`` apart) find, into
    A/B/D[k·cap:], their number in counts[k] (more than cap: call again).
    For each candidate in cell order: the candidates after it in its own
    cell, then those of the cells at the positive half of the offsets."""
    n = len(skey)
    dim = spos.shape[1]
    chunks = (n + chunk - 1) // chunk
    fwd = np.array([o for o in offsets if o > 0], np.int64)
    for k in prange(chunks):
        m = 0
        base = k * cap
        i = k * chunk
        end = min(n, (k + 1) * chunk)
        while i < end:                               # a cell's candidates: i .. ie
            key = skey[i]
            ie = i
            while ie < n and skey[ie] == key:
                ie += 1
            for i2 in range(i, min(ie, end)):
                a = snode[i2]
                oa = sobj[i2]
                ba = sbody[i2]
                la = slat[i2]
                own = not cracked_body[ba]
                xa, ya, za = spos[i2, 0], spos[i2, 1], spos[i2, 2] if dim == 3 else 0.0
                for o in range(-1, len(fwd)):
                    if o < 0:
                        j, stop = i2 + 1, ie
                    elif dense > 0:
                        target = key + fwd[o]
                        j, stop = first[target], first[target + 1]
                    else:                            # (keys too spread for a table: a binary search)
                        target = key + fwd[o]
                        j = np.searchsorted(skey, target)
                        stop = j
                        while stop < n and skey[stop] == target:
                            stop += 1
                    while j < stop:
                        if own and sobj[j] == oa:
                            j = run_end[j]
                            continue
                        dx = spos[j, 0] - xa
                        dy = spos[j, 1] - ya
                        d2 = dx * dx + dy * dy
                        if dim == 3:
                            dz = spos[j, 2] - za
                            d2 += dz * dz
                        jj = j
                        j += 1
                        if d2 >= reach2:
                            continue
                        b = snode[jj]
                        lo_, hi_ = (a, b) if a < b else (b, a)
                        if not own and sbody[jj] == ba and slat[jj] == la and la >= 0:
                            delta = hi_ - lo_
                            if delta < bond_span:
                                dd = bond_dir[la, delta]
                                if dd == -2 or (dd >= 0 and alive[dd, lo_]):
                                    continue
                        if m < cap:
                            A[base + m], B[base + m], D[base + m] = lo_, hi_, math.sqrt(d2)
                        m += 1
            i = ie if ie <= end else end
        counts[k] = m


def bond_table(lat_off, stencil, stencil_dir):
    """Per lattice, by positive flat shift δ < span: the half direction of the
    stencil neighbour δ on (≥ 0), −2 for a stencil neighbour no spring ever
    joins (an axial lattice's diagonals), −1 for no stencil neighbour."""
    span = int(stencil.max()) + 1 if stencil.size else 1
    table = np.full((len(stencil), span), -1, np.int64)
    for k in range(len(stencil)):
        for j in range(stencil.shape[1]):
            table[k, stencil[k, j]] = stencil_dir[k, j] if stencil_dir[k, j] >= 0 else -2
    return table, span


def neighbours(skey, snode, q, offsets, reach2, body_of, obj_of, cracked_body, dense, lat_off, bonds, alive,
               room=4, chunk=1024):
    """Pairs (a, b, d) of candidates in neighbouring cells, a < b, closer
    than √reach2, not of one object of one uncracked body, and not bonded
    (``bond_table``): for each candidate in cell order, the candidates after
    it in its own cell, then the cells at the positive half of ``offsets``:
    each pair of candidates once, as (smaller node, larger node).  ``dense`` > 0: the keys
    run below it, so a table of each key's first candidate finds a cell at
    once (else a binary search).  A candidate's own object's candidates in a
    cell (one run: the candidates are in node order within a cell, and an
    object's nodes are one lattice) are stepped over at once.  Chunks of
    ``chunk`` candidates are searched in parallel, each into room for
    ``room`` pairs a candidate, and joined in order: the pairs come out in
    the serial search's order.  Returns (a, b, d, the pairs a candidate
    needed room for)."""
    bond_dir, bond_span = bonds
    first, sobj, sbody, slat, spos, run_end = _prepare(skey, snode, q, obj_of, body_of, lat_off, dense)
    n = len(skey)
    chunks = max(1, (n + chunk - 1) // chunk)
    while True:
        cap = room * chunk
        A = np.empty(chunks * cap, np.int64)
        B = np.empty(chunks * cap, np.int64)
        D = np.empty(chunks * cap)
        counts = np.zeros(chunks, np.int64)
        _search(skey, snode, offsets, reach2, cracked_body, dense, first, sobj, sbody, slat, spos, run_end, chunk,
                bond_dir, bond_span, alive, cap, A, B, D, counts)
        if counts.max(initial=0) <= cap:
            break
        room = -(-int(counts.max()) // chunk) * 2
    keep = np.concatenate([np.arange(k * cap, k * cap + counts[k]) for k in range(chunks)]) if n else \
        np.zeros(0, np.int64)
    return A[keep], B[keep], D[keep], room
