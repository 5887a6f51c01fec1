"""The numpy engine's spring pass: (5.7)-(5.8) on every living spring with an
affected end, dents and fractures checked as each length is measured.

A direction's springs are two shifted views of the position array
(``layout``).  They are worked in chunks that stay in the processor's cache,
over the flat range that holds affected particles only (unaffected springs
are at rest and get no work, as in the thesis); a chunk with few active
springs (early in a contact) gathers just those by index instead, from all
directions together.  On a big scene the pass is split over two threads
(numpy releases the interpreter lock in its loops), by lattice or by
direction, in a fixed way: how the work is split depends on the scene only
(``THREADED``), and the workers only run the jobs, so the result is the same
to the bit with one thread or two, and does not depend on thread timing.

Each force law comes from ``laws`` (``hysteretic_law``, ``thesis_law``,
``breaks``, which takes arrays too, ``dents_array``), the array twins of the linked
engine's.

``precision single`` (``acme-sim --precision single``; not the default):
the end-to-end vectors are taken in float64 from the float64 positions and
rounded to float32, and the lengths, the law, δ_m and the spring forces are
float32, summed per lattice in float32 and added to the float64
accelerations once; energies are summed pairwise (float32 rounding then
grows as log n) or, per spring constant, in float64.  Positions, velocities
and the integration stay float64.  A length then carries a rounding of about
6·10⁻⁸ of itself, so a spring's δ about 10⁻⁷ l: what that costs the frames is
measured in docs/performance.md and ``tests/test_vectorised.py``.
"""

import math
import os
from dataclasses import dataclass, field

import numpy as np

from ... import laws
from .layout import affected_range

# Nodes per slice.  Smaller slices stay in cache, but numpy's cost per call and
# the two threads' contention for the interpreter lock outweigh that here
# (measured on the 60-cell pair, every particle affected: 8192 → 192 ms,
# 65536 → 101 ms, 131072 → 87 ms, 524288 → 94 ms an interval).
CHUNK = 131072
THREADED = 2_000_000 # springs (worked or masked) in a pass worth splitting over two threads
SPARSE = 0.3         # gather a chunk's active springs when fewer than this fraction are active
TINY_DIST = 1e-200   # stands in for d = 0 in T/d (then d's components are 0 and so is f)
WORKERS = 2 if (os.cpu_count() or 1) >= 2 else 1


@dataclass
class PassTotals:
    """What one worker's share of the pass found."""

    energy: float = 0.0
    d_min: float = math.inf          # over axial springs worked
    d_max: float = 0.0
    dented: int = 0
    broken: list = field(default_factory=list)     # (node g, half direction d)
    merges: list = field(default_factory=list)     # (lattice, private acceleration sum)


@dataclass
class Block:
    """The springs a kernel call works: constants per direction (scalars) or
    per spring (arrays), and the per-spring state it updates in place."""

    kc: object
    ke: object
    rest0: object
    axial: object
    dm: object              # δ_m per spring, or None (damping thesis)
    rest: object            # rest lengths per spring, or rest0 (nothing dents)
    act: object             # mask of the springs worked, or None: all
    keep: bool = False      # some springs not worked are alive: they keep their δ_m


class SpringPass:
    def __init__(self, eng):
        self.eng = eng
        dim = eng.dim
        self.single = eng.precision == "single"
        self.dtype = np.float32 if self.single else np.float64
        self.tiny = float(np.finfo(np.float32).tiny) if self.single else TINY_DIST
        self._size = min(CHUNK, eng.G)            # a small scene needs no bigger scratch
        self._scratch = None                      # made on the first numpy pass (the compiled path has none)
        self.sums = {}                            # (worker, lattice offset) -> float32 force sums (single)
        self._pool = None

    def scratch(self):
        """(float scratch, bool scratch), two each (a worker's), made when first needed."""
        if self._scratch is None:
            dim, size = self.eng.dim, self._size
            self._scratch = ([np.empty((5 + dim, size), dtype=self.dtype) for _ in range(2)],
                             [np.empty((2, size), dtype=bool) for _ in range(2)])
        return self._scratch

    def _private(self, worker, lat):
        """A zeroed per-lattice sum of spring forces for one worker: float64
        and fresh for a lattice split between the threads, float32 and kept
        under ``precision single``."""
        if not self.single:
            return np.zeros((self.eng.dim, lat.size))
        acc = self.sums.get((worker, lat.off))
        if acc is None or acc.shape[1] != lat.size:
            acc = self.sums[(worker, lat.off)] = np.zeros((self.eng.dim, lat.size), dtype=np.float32)
        else:
            acc.fill(0.0)
        return acc

    def run(self, summary):
        """The whole pass: split into jobs, run them, merge their totals.
        Returns the broken springs (node, half direction)."""
        eng = self.eng
        aff = eng.affected_mask()
        tasks = []
        for lat in eng.lattices:
            if lat.movable:
                rng = affected_range(lat, aff)
                if rng is not None:
                    tasks.append((lat, rng))
        if not tasks:
            return []
        if eng.compiled_pass is not None:            # the compiled kernels (``compiled``)
            return eng.compiled_pass.run(summary, aff, tasks)
        nd = len(eng.half)
        work = sum(rng[1] - rng[0] for _, rng in tasks) * nd
        if work < THREADED:                       # small: threads would only fight over the lock
            jobs = [[(lat, rng, range(nd), None) for lat, rng in tasks]]
        elif len(tasks) == 1:
            lat, rng = tasks[0]
            cut = (nd + 1) // 2
            jobs = [[(lat, rng, range(cut), None)], [(lat, rng, range(cut, nd), "own")]]
        else:
            jobs = [[], []]
            load = [0, 0]
            for lat, rng in sorted(tasks, key=lambda t: t[1][0] - t[1][1]):
                w = 0 if load[0] <= load[1] else 1
                jobs[w].append((lat, rng, range(nd), None))
                load[w] += rng[1] - rng[0]
        broken = []
        for totals in self._run(jobs, aff):
            for lat, acc in totals.merges:          # after both threads are done
                eng.a[:, lat.segment] += acc
            summary.energy += totals.energy
            summary.d_min = min(summary.d_min, totals.d_min)
            summary.d_max = max(summary.d_max, totals.d_max)
            eng.state.dented += totals.dented
            broken.extend(totals.broken)
        return broken

    def _run(self, jobs, aff):
        if len(jobs) == 1 or WORKERS < 2:         # the same jobs, one after the other
            return [self._springs(job, aff, w) for w, job in enumerate(jobs)]
        if self._pool is None:
            from concurrent.futures import ThreadPoolExecutor
            self._pool = ThreadPoolExecutor(max_workers=2)
        other = self._pool.submit(self._springs, jobs[1], aff, 1)
        mine = self._springs(jobs[0], aff, 0)
        return [mine, other.result()]

    def _springs(self, job, aff, worker):
        """One worker's share: [(lattice, range, directions, own)].

        A chunk of springs is worked in place (two shifted views of the
        arrays) when most of it is active; the active springs of chunks
        where few are are gathered by index and worked in one go."""
        eng = self.eng
        q, dim = eng.q, eng.dim
        totals = PassTotals()
        buf = self.scratch()[0][worker]
        act = self.scratch()[1][worker][0]
        for lat, rng, dirs, own in job:
            private = own is not None or self.single
            if private:                               # a private sum over this lattice's segment
                acc = self._private(worker, lat)
                base = lat.off
            else:
                acc, base = eng.a, 0
            end = lat.off + lat.size
            gathered = []                             # (direction, node indices) of sparse chunks
            for d in dirs:
                s = lat.shifts[d]
                lo_d = max(lat.off, rng[0] - s)
                hi_d = min(end - s, rng[1])
                alive = eng.alive[d]
                for lo in range(lo_d, hi_d, CHUNK):
                    hi = min(hi_d, lo + CHUNK)
                    m = hi - lo
                    keep = False
                    if eng.all_affected[lat.index]:   # every living spring is worked, in place
                        a_ = alive[lo:hi]
                    else:
                        keep = True
                        a_ = act[:m]
                        np.logical_or(aff[lo:hi], aff[lo + s:hi + s], out=a_)
                        a_ &= alive[lo:hi]
                        n_act = int(np.count_nonzero(a_))
                        if n_act == 0:
                            continue
                        if n_act < SPARSE * m:
                            idx = np.flatnonzero(a_)
                            idx += lo
                            gathered.append((d, idx))
                            continue
                    sl = slice(lo, hi)
                    diffs = [buf[5 + c, :m] for c in range(dim)]
                    for c in range(dim):
                        np.subtract(q[c, lo + s:hi + s], q[c, lo:hi], out=diffs[c])
                    block = Block(kc=lat.kc[d], ke=lat.ke[d], rest0=lat.rest0[d], axial=lat.axial[d],
                                  dm=eng.dm[d][sl] if eng.dm is not None else None,
                                  rest=eng.rest[d][sl] if eng.rest is not None else lat.rest0[d], act=a_, keep=keep)
                    f, brk, _ = self._kernel(lat, diffs, block, buf, worker, totals)
                    for j in brk:
                        totals.broken.append((lo + int(j), d))
                    for c in range(dim):
                        acc[c, lo - base:hi - base] += f[c]
                        acc[c, lo + s - base:hi + s - base] -= f[c]
            if gathered:
                self._gathered(lat, gathered, acc, base, buf, worker, totals)
            if private:
                totals.merges.append((lat, acc))
        return totals

    def _gathered(self, lat, gathered, acc, base, buf, worker, totals):
        """The active springs of sparse chunks, all directions at once."""
        eng = self.eng
        q, dim = eng.q, eng.dim
        dirs = np.concatenate([np.full(len(idx), d) for d, idx in gathered])
        idx = np.concatenate([idx for _, idx in gathered])
        shifts = np.asarray(lat.shifts)
        jdx = idx + shifts[dirs]
        n = len(idx)
        if n > buf.shape[1]:
            buf = np.empty((buf.shape[0], n), dtype=self.dtype)
        diffs = [buf[5 + c, :n] for c in range(dim)]
        for c in range(dim):
            if self.single:                           # the difference in float64, then rounded
                np.subtract(q[c][jdx], q[c][idx], out=diffs[c])
            else:
                np.take(q[c], jdx, out=diffs[c])
                diffs[c] -= q[c][idx]
        kc, ke, rest0 = (np.asarray(x)[dirs] for x in (lat.kc, lat.ke, lat.rest0))
        dm = np.concatenate([eng.dm[d][i] for d, i in gathered]) if eng.dm is not None else None
        rest = np.concatenate([eng.rest[d][i] for d, i in gathered]) if eng.rest is not None else rest0
        block = Block(kc=kc, ke=ke, rest0=rest0, axial=np.asarray(lat.axial)[dirs], dm=dm, rest=rest, act=None)
        f, brk, dnt = self._kernel(lat, diffs, block, buf, worker, totals)
        for j in brk:
            totals.broken.append((int(idx[j]), int(dirs[j])))
        start = 0
        for d, i in gathered:                         # δ_m and rest lengths back to their directions
            seg = slice(start, start + len(i))
            if dm is not None:
                eng.dm[d][i] = dm[seg]
            if eng.rest is not None:
                eng.rest[d][i] = rest[seg]
            start += len(i)
        for c in range(dim):
            np.add.at(acc[c], idx - base, f[c])
            np.subtract.at(acc[c], jdx - base, f[c])

    def _kernel(self, lat, diffs, block, buf, worker, totals):
        """Lengths, dents and fractures, the force law, (5.7)-(5.8), for the
        springs whose end-to-end vectors are ``diffs``.  Updates ``block.dm``
        and ``block.rest`` in place.  Returns the forces on the first ends
        (times 1/m, in ``diffs``) and the local indices of broken and dented
        springs."""
        m = len(diffs[0])
        bb = self.scratch()[1][worker]
        if m > bb.shape[1]:
            bb = np.empty((2, m), dtype=bool)
        b1 = bb[1, :m]
        dist, delta, t, tmp, tmp2 = buf[0, :m], buf[1, :m], buf[2, :m], buf[3, :m], buf[4, :m]
        _lengths(diffs, dist, tmp)
        act, broken, dented = self._thresholds(lat, dist, block, totals)
        dm, rest = block.dm, block.rest
        held = None
        if act is not None and not act.all():
            np.logical_not(act, out=b1)
            np.copyto(dist, rest, where=b1)           # springs not worked: d = l, so δ = 0 and T = 0
            if block.keep and dm is not None:
                held = dm[b1]                         # ... and they keep their δ_m
        np.subtract(dist, rest, out=delta)
        # The laws take k/m, so T comes out as the acceleration it gives an
        # end per unit of d/|d| (every particle of an object has mass m).
        invm = lat.invm
        if dm is not None:                            # hysteretic
            laws.hysteretic_law(delta, dm, block.kc * invm, block.ke * invm, t, tmp, tmp2)
            if held is not None:
                dm[b1] = held
        else:                                         # (5.9)
            laws.thesis_law(delta, block.kc * invm, block.ke * invm, t, tmp, b1)
        totals.energy += self._energy(t, delta, block.ke, invm, dm is not None, tmp)
        _extent(dist, block.axial, act, totals)
        # Coincident particles (d = 0, so d's components are 0) get no push,
        # as in the linked engine: T/TINY stays finite, times 0.
        if float(dist.min()) < self.tiny:
            np.maximum(dist, self.tiny, out=dist)
        np.divide(t, dist, out=t)
        for f in diffs:
            f *= t
        return diffs, broken, dented

    def _thresholds(self, lat, dist, block, totals):
        """Fracture (first), then dents (ch. 5), on the springs worked:
        returns (the mask worked on, broken, dented local indices); rest
        lengths and δ_m of dented springs move (``laws.dented_array``)."""
        act, broken, dented = block.act, (), ()
        check = self.eng.bridge.check
        if not (check.active and (lat.fracture > 0 or lat.dent > 0)):
            return act, broken, dented
        if act is None:
            act = np.ones(len(dist), dtype=bool)
        if lat.fracture > 0:
            br = act & laws.breaks(dist, block.rest0, lat.fracture)
            if br.any():
                broken = np.flatnonzero(br)
                act = act & ~br                       # (``act`` may be a view of ``alive``)
        if lat.dent > 0:
            dn = act & laws.dents_array(dist, block.rest, block.rest0, lat.dent, check.plastic)
            if dn.any():
                dented = np.flatnonzero(dn)
                r0 = block.rest0[dented] if np.ndim(block.rest0) else block.rest0
                block.rest[dented], new_dm = laws.dented_array(dist[dented], block.rest[dented], r0, lat.dent,
                                                               check.plastic)
                if block.dm is not None:
                    block.dm[dented] = new_dm
                totals.dented += len(dented)
        return act, broken, dented

    def _energy(self, t, delta, ke, invm, hysteretic, tmp):
        """The springs' elastic energy from their tensions t = T/m:
        hysteretic Σ T²/(2·k_extn) (what unloading would give back), thesis
        Σ ½·T·δ (``laws``), summed in float64 (float32 tensions: pairwise)."""
        if not hysteretic:
            return 0.5 * float(np.einsum("i,i->", t, delta, dtype=np.float64)) / invm
        if np.ndim(ke):
            return 0.5 * float(np.einsum("i,i,i->", t, t, 1.0 / ke, dtype=np.float64)) / (invm * invm)
        if self.single:                           # a pairwise sum: float32 rounding grows as log n
            np.multiply(t, t, out=tmp)
            return float(tmp.sum()) / (2.0 * ke * invm * invm)
        return float(np.einsum("i,i->", t, t)) / (2.0 * ke * invm * invm)


def _lengths(diffs, dist, tmp):
    """|d| of each spring from its end-to-end vector's components, into ``dist``."""
    np.multiply(diffs[0], diffs[0], out=dist)
    for c in range(1, len(diffs)):
        np.multiply(diffs[c], diffs[c], out=tmp)
        dist += tmp
    np.sqrt(dist, out=dist)


def _extent(dist, axial, act, totals):
    """d_min and d_max over the axial springs worked (ch. 4's inputs)."""
    ax = act
    if np.ndim(axial):
        ax = axial if act is None else (axial & act)
    elif not axial:
        return
    if ax is None:
        totals.d_min = min(totals.d_min, float(dist.min()))
        totals.d_max = max(totals.d_max, float(dist.max()))
    elif ax.any():
        totals.d_min = min(totals.d_min, float(np.min(dist, where=ax, initial=math.inf)))
        totals.d_max = max(totals.d_max, float(np.max(dist, where=ax, initial=0.0)))
