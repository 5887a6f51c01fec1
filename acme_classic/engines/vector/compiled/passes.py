"""The engine's side of the compiled kernels: what each lattice's loops
need, made once when the engine is built (from the lattices' occupancy at
creation: nodes never gain a particle or a spring), and the calls the numpy
engine makes instead of its array passes (``springs.SpringPass.run``,
``engine._update``, ``_kick``, ``measure_motion``, ``field._pairs``).
"""

import time

import numpy as np

from .... import laws
from . import field, motion, springs
from .jit import one_at_a_time, set_threads
from .machine import cores, free_cores


class Plan:
    """One lattice's loops: its springs' chunks by slab (``springs.chunks``),
    its particles' runs and blocks, and the per-block outputs of the motion
    kernels."""

    def __init__(self, eng, lat):
        occupied = eng.cls[lat.segment] != 0
        self.c_lo, self.c_hi, self.ptr = springs.chunks(occupied, lat.shape, lat.off)
        self.run_lo, self.run_hi = motion.node_runs(occupied, lat.off)
        self.blocks = motion.blocks(self.run_lo, self.run_hi)
        nb = len(self.blocks) - 1
        self.out_k, self.out_lo, self.out_hi = np.zeros(nb), np.zeros((nb, eng.dim)), np.zeros((nb, eng.dim))


class Slabs:
    """Every movable lattice's slabs in one table, the even slabs of all of
    them first, then the odd ones (``springs.springs``' two phases); the
    springs' constants per lattice and direction (k/m folded in, as the
    numpy pass does); the per-slab outputs."""

    def __init__(self, eng, lattices, plans):
        nd = len(eng.half)
        L = len(eng.lattices)
        self.shifts = np.zeros((L, nd), np.int64)
        self.kc, self.ke, self.rest0 = np.zeros((L, nd)), np.zeros((L, nd)), np.ones((L, nd))
        self.thresholds = np.zeros((L, 3))
        self.axial = np.asarray(eng.lattices[0].axial if eng.lattices else [], np.bool_)
        lo, hi, ptr, lat_of, colours = [], [], [0], [], ([], [])
        for lat, p in zip(lattices, plans):
            i = lat.index
            self.shifts[i] = lat.shifts
            self.kc[i] = np.asarray(lat.kc, np.float64) * lat.invm
            self.ke[i] = np.asarray(lat.ke, np.float64) * lat.invm
            self.rest0[i] = lat.rest0
            self.thresholds[i] = (lat.fracture, lat.dent, float(eng.bridge.check.plastic))
            for k in range(len(p.ptr) - 1):
                colours[k % 2].append((i, p.c_lo[p.ptr[k]:p.ptr[k + 1]], p.c_hi[p.ptr[k]:p.ptr[k + 1]]))
        for i, a, b in colours[0] + colours[1]:
            lo.append(a)
            hi.append(b)
            ptr.append(ptr[-1] + len(a))
            lat_of.append(i)
        empty = np.zeros(0, np.int64)
        self.c_lo = np.concatenate(lo) if lo else empty
        self.c_hi = np.concatenate(hi) if hi else empty
        self.ptr = np.array(ptr, np.int64)
        self.lat_of = np.array(lat_of, np.int64)
        self.phase_ptr = np.array([0, len(colours[0]), len(colours[0]) + len(colours[1])], np.int64)
        slabs = len(lat_of)
        self.out_e = np.zeros((slabs, nd))
        self.out_ext = np.zeros((slabs, 2))
        self.out_dented = np.zeros(slabs, np.int64)
        self.out_broken = np.zeros(slabs, np.int64)
        self.flags = np.zeros((L, 4), np.bool_)
        self.rng = np.zeros((L, 2), np.int64)


class ThreadChoice:
    """How many threads the kernels use.  Given (``--threads N``): that many.
    Else it starts at the cores other work leaves free (``compiled.free_cores``)
    and, ``FIRST_PROBE`` seconds into the run and every ``PROBE`` seconds
    after, times ``TRIES`` spring passes on each count from 1 to the cores
    this process may use, then keeps the count
    that worked the most springs a second: on a machine that gets busy (or
    quiet) as the run goes, the run follows.  The frames are the same to the
    bit whatever it picks.  ``clock`` is the wall clock (a test's own)."""

    PROBE = 5.0
    FIRST_PROBE = 0.5     # the first probe soon: the cores free at the start may not stay so
    TRIES = 3

    def __init__(self, fixed=None, start=None, most=None, clock=time.perf_counter):
        self.fixed = fixed
        self.most = max(1, most or cores())
        self.best = min(self.most, fixed or start or free_cores())
        self.clock = clock
        self.next_probe = clock() + self.FIRST_PROBE
        self.trial = []                   # the counts still to time in this probe, TRIES passes each
        self.rates = {}                   # count -> springs a second measured in this probe
        self.used = {}                    # count -> spring passes run on it (the summary says the most used)

    def now(self):
        """The count for the next spring pass."""
        if self.fixed is None and not self.trial and self.most > 1 and self.clock() >= self.next_probe:
            self.trial = [n for n in range(1, self.most + 1) for _ in range(self.TRIES)]
            self.rates = {}
        return self.trial[0] if self.trial else self.best

    def done(self, threads, work, seconds):
        """A pass of ``work`` springs took ``seconds`` on ``threads``."""
        self.used[threads] = self.used.get(threads, 0) + 1
        if not self.trial or self.trial[0] != threads:
            return
        self.trial.pop(0)
        rate = work / max(seconds, 1e-9)
        self.rates[threads] = max(self.rates.get(threads, 0.0), rate)      # the best of its tries
        if not self.trial:
            self.best = max(self.rates, key=lambda n: (self.rates[n], -n))
            self.next_probe = self.clock() + self.PROBE

    @property
    def usual(self):
        """The count most passes ran on (the one chosen, before any pass)."""
        return max(self.used, key=self.used.get) if self.used else self.best


SMALL_SPRINGS = 300_000   # below this many springs the default is one thread (see CompiledPass)


class CompiledPass:
    """The numpy engine's passes on the compiled kernels; ``threads`` given
    (``--threads``) fixes the count, None lets ``ThreadChoice`` choose.  A
    scene of fewer than ``SMALL_SPRINGS`` springs runs on one thread unless
    told otherwise: waking a second thread for each of an interval's
    parallel loops costs more than it shares out there (measured: Figure 7
    under the thesis's methods 41 s on two threads, 36 s on one and 37 s on
    the numpy path; the 20-cell pair's all-affected interval 3.8 ms on two,
    3.1 on one), and a probe by the spring pass alone would not see it."""

    def __init__(self, eng, threads=None):
        self.eng = eng
        small = threads is None and sum(int(alive.sum()) for alive in eng.alive) < SMALL_SPRINGS
        self.choice = ThreadChoice(threads, most=1 if small else None)
        self.threads = set_threads(self.choice.best)
        self.plans = [Plan(eng, lat) if lat.movable else None for lat in eng.lattices]
        self.slabs = Slabs(eng, *zip(*self._movable_plans())) if self._movable_plans() else None
        nd = len(eng.half)
        self.none = np.zeros((nd, 1))                 # stands in for δ_m or rest lengths not kept
        checked = any(lat.dent > 0 or lat.fracture > 0 for lat in eng.lattices)
        self.events = np.zeros((nd, eng.G) if checked else (nd, 1), np.int8)
        self._movable_of = None                       # (the engine's mov_g it was made from, its node mask)
        self.cracked_body = np.zeros(0, np.bool_)
        self.prepared = False                         # the update has started the accelerations already
        self._pair_room = 0                           # pairs a candidate needed room for (for the next search)
        self._pieces = None                           # (the field's nodes by body, their parallel pieces)

    def _movable(self):
        eng = self.eng
        if self._movable_of is None or self._movable_of[0] is not eng.mov_g:
            mask = np.zeros(eng.G, np.bool_)
            mask[eng.mov_g] = True
            self._movable_of = (eng.mov_g, mask)
        return self._movable_of[1]

    def _movable_plans(self):
        return [(lat, p) for lat, p in zip(self.eng.lattices, self.plans) if p is not None]

    def _moving_plans(self):
        """The movable lattices' plans but the coasting ones' (``coasting``: their particles wait)."""
        on = self.eng.coasting.on
        return [(lat, p) for lat, p in self._movable_plans() if not on[lat.index]]

    # -- the spring pass -------------------------------------------------------------------
    def run(self, summary, aff, tasks):
        """Work ``tasks`` [(lattice, affected flat range)] (``SpringPass.run``),
        every lattice's slabs in one call; returns the broken springs [(node, d)]."""
        eng = self.eng
        check = eng.bridge.check
        dm = eng.dm if eng.dm is not None else self.none
        rest = eng.rest if eng.rest is not None else self.none
        sl = self.slabs
        sl.rng[:] = 0
        sl.flags[:] = False
        work = 0
        for lat, rng in tasks:
            checked = check.active and (lat.fracture > 0 or lat.dent > 0)
            sl.flags[lat.index] = (bool(eng.all_affected[lat.index]), eng.dm is not None, eng.rest is not None, checked)
            sl.rng[lat.index] = rng
            work += rng[1] - rng[0]
        threads = self.choice.now()
        if threads != self.threads:
            self.threads = set_threads(threads)
        start = time.perf_counter()
        with one_at_a_time():
            springs.springs(eng.q, eng.a, eng.alive, dm, rest, aff, self.events, sl.c_lo, sl.c_hi, sl.ptr, sl.lat_of,
                            sl.phase_ptr, sl.shifts, sl.kc, sl.ke, sl.rest0, sl.axial, sl.flags, sl.thresholds, sl.rng,
                            sl.out_e, sl.out_ext, sl.out_dented, sl.out_broken, springs.WIDTH)
        self.choice.done(threads, work, time.perf_counter() - start)
        broken = []
        for lat, rng in tasks:
            mine = sl.lat_of == lat.index
            per_d = sl.out_e[mine].sum(axis=0)
            if eng.dm is not None:
                energy = sum(laws.hysteretic_energy(float(per_d[d]), float(sl.ke[lat.index, d]))
                             for d in range(len(per_d)))
            else:
                energy = float(per_d.sum())
            summary.energy += energy / lat.invm
            summary.d_min = min(summary.d_min, float(sl.out_ext[mine, 0].min()))
            summary.d_max = max(summary.d_max, float(sl.out_ext[mine, 1].max()))
            eng.state.dented += int(sl.out_dented[mine].sum())
            if sl.flags[lat.index, 3] and sl.out_broken[mine].any():
                d_idx, g_idx = np.nonzero(self.events[:, lat.off:lat.off + lat.size])
                if len(g_idx):
                    self.events[d_idx, g_idx + lat.off] = 0
                    broken.extend(zip((g_idx + lat.off).tolist(), d_idx.tolist()))
        return broken

    # -- the interval's other passes ----------------------------------------------------------
    def prepare(self, gravity):
        """a ← gravity on the movable particles, 0 on the rest of the runs
        (done already when the update came just before)."""
        if self.prepared:
            self.prepared = False
            return
        eng = self.eng
        movable = self._movable()
        for _, p in self._moving_plans():
            motion.prepare(eng.a, gravity, movable, p.run_lo, p.run_hi, p.blocks)

    def update(self, dt, kick, verlet):
        """The update, and ``prepare`` for the evaluation that follows."""
        eng = self.eng
        movable = self._movable()
        for _, p in self._moving_plans():
            motion.update(eng.q, eng.qd, eng.a, p.run_lo, p.run_hi, p.blocks, dt, kick, verlet, eng.gravity, movable)
        self.prepared = True

    def kick_motion(self, kick):
        """The second half kick (``kick`` None: none) and then, over every
        movable lattice, (Σ m·v², per-component minima, maxima over the particles)."""
        eng = self.eng
        k_sum, lo, hi = 0.0, np.full(eng.dim, np.inf), np.full(eng.dim, -np.inf)
        for _, p in self._moving_plans():
            motion.kick_motion(eng.qd, eng.a, eng.mass_g, p.run_lo, p.run_hi, p.blocks, kick or 0.0,
                               kick is not None, p.out_k, p.out_lo, p.out_hi)
            k_sum += float(p.out_k.sum())
            lo, hi = np.minimum(lo, p.out_lo.min(axis=0, initial=np.inf)), \
                np.maximum(hi, p.out_hi.max(axis=0, initial=-np.inf))
        return k_sum, lo, hi

    # -- the sleep check's sums ---------------------------------------------------------------
    def moments(self, nodes):
        eng = self.eng
        return motion.moments(eng.q, eng.qd, eng.mass_g, nodes)

    def internal_energy(self, nodes, c, V, W):
        eng = self.eng
        return motion.internal_energy(eng.q, eng.qd, eng.mass_g, nodes, c, V, W)

    # -- the smoothed bumpers' pair search -----------------------------------------------------
    def _stencils(self):
        """Per lattice: its segment's bounds, the positive flat shifts of its
        stencil (every offset of −1..1 but 0) and the half direction of each
        (−1: no spring there ever, as an axial lattice's diagonals)."""
        if getattr(self, "_stencil_table", None) is None:
            import itertools
            eng = self.eng
            offsets = [o for o in itertools.product((-1, 0, 1), repeat=eng.dim) if any(o)]
            positive = [o for o in offsets if tuple(-x for x in o) > o]       # one of each ± pair: b after a
            L, S = len(eng.lattices), len(positive)
            bounds = np.array([lat.off for lat in eng.lattices] + [eng.lattices[-1].off + eng.lattices[-1].size]
                              if eng.lattices else [0], np.int64)
            stencil, direction = np.zeros((L, S), np.int64), np.full((L, S), -1, np.int64)
            for k, lat in enumerate(eng.lattices):
                strides = [int(np.prod(lat.shape[a + 1:])) for a in range(eng.dim)]
                for j, o in enumerate(positive):
                    shift = sum(x * s for x, s in zip(o, strides))
                    if shift < 0:
                        shift, o = -shift, tuple(-x for x in o)
                    stencil[k, j] = shift
                    if shift in lat.shifts:
                        direction[k, j] = lat.shifts.index(shift)
            self._stencil_table = (bounds, stencil, direction)
        return self._stencil_table


    def candidates(self, nodes, starts, ends, reach, cracked, in_order):
        """``field._candidates``: sorted nodes; ``cracked`` per body in ``starts``
        order; ``in_order``: ``nodes`` are sorted already (so is a subset)."""
        q = self.eng.q
        if self._pieces is None or self._pieces[0] is not nodes:
            self._pieces = (nodes, field.chunks(starts, ends))
        pieces = self._pieces[1]
        lo, hi = field.boxes(q, nodes, pieces, len(starts), reach)
        keep = nodes[field.inside(q, nodes, *pieces, lo, hi, cracked)]
        return keep if in_order else np.sort(keep)

    def neighbours(self, skey, snode, offsets, reach, body_of, cracked_bodies, n_bodies, cells):
        """``field._pairs``' pairs, the bonded ones left out as they are found;
        ``cells``: how many cell keys there are (a table of that size, where
        it is not too big for the candidates)."""
        if len(self.cracked_body) != n_bodies:
            self.cracked_body = np.zeros(n_bodies, np.bool_)
        self.cracked_body[:] = False
        for b in cracked_bodies:
            self.cracked_body[b] = True
        dense = cells if cells <= 8 * len(skey) + (1 << 20) else 0
        bounds, stencil, direction = self._stencils()
        if getattr(self, "_bonds", None) is None:
            self._bonds = field.bond_table(bounds, stencil, direction)
        a, b, d, self._pair_room = field.neighbours(skey, snode, self.eng.q, offsets, reach * reach, body_of,
                                                    self.eng.obj_of, self.cracked_body, dense, bounds, self._bonds,
                                                    self.eng.alive, room=max(self._pair_room, 4))
        return a, b, d
