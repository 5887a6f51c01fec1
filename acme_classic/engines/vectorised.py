"""The numpy engine: the same model and the same algorithm steps as the
linked engine (``linked.py`` is the reference), computed on arrays laid out
as the objects' own grids.

Per interval, exactly as ``Engine.advance`` (base.py): the chapter 4 timestep
(the same ``timestep.choose_timestep``), the update (5.5)-(5.6), forces at
the new positions (collision detection among peripheral particles, bumper
springs (5.2)-(5.4), internal springs (5.7)-(5.8) on the springs with an
affected end, dents and fractures), the second half kick of velocity Verlet,
and the marking of newly affected particles.

Layout.  ACME's objects *are* grids (ch. 2), so every object's cookie-cutter
grid, padded by one empty node at the high end of each axis, becomes a
*lattice*: a segment of flat arrays in C order (x slowest).  A node's
neighbour in direction o is
the node ``o · strides`` further on, so all springs of one direction are two
shifted views of the same array and a spring force is

    d = q[g + s] − q[g],  f = T(|d|)·d/|d|,  a[g] += f/m,  a[g + s] −= f/m

on contiguous slices: no index lists, no scatter.  A direction's springs are
kept in arrays indexed by their first node g: ``alive`` (exists, unbroken),
``dm`` (hysteretic δ_m) and, where objects dent, ``rest``.  Empty nodes
have no springs (``alive`` is False both ways), so the stencil never reads
them.  Slices are worked in chunks that stay in the processor's cache, over
the flat range that holds affected particles only (unaffected springs are at
rest and get no work, as in the thesis); a chunk with few active springs
(early in a contact) gathers just those by index instead.  On a big scene
the pass is split over two threads (numpy releases the interpreter lock in
its loops), by lattice or by direction, in a fixed way: the result does not
depend on thread timing.

Arrays (G grid nodes of all lattices, N particles):

    q, qd, a      (dim, G) positions, velocities, accelerations
    cls           (G,) class code, −1 for an empty node
    pid_of        (G,) particle id, −1 empty    g_of_pid (N,) its node
    obj_of        (G,) slot of the node's object in the object list
    ksum          (G,) Σ k_extn of its springs (the stability bound)
    alive[d], dm[d], rest[d]   (G,) per half direction d (springs from g to g + s_d)

Particle ids, and so the frame order, are the linked engine's: an object's
particles are its grid's nodes in C order.

Collision detection: the thesis's voxels are a broad phase; here the boxes
of each object's peripheral particles, grown by (1 + p)·d_t, say which
particles can be near another object at all (objects far apart get no pair
tests), and a hash of cells of size (1 + p)·d_t compares those with the
ones in their own and the neighbouring cells.  The result is the same
collision pair list, and the same distance to the nearest contact.

Particle nodes.  When no object can fracture the world has no particle
nodes at all (``define_object(nodes=False)``): the arrays are the particles.
``sync()`` makes the nodes on first use, for code that reads them.  When an
object can fracture, the nodes exist from the start and rare events go
through the literal code: a broken spring is removed with
``fracture.SpringCheck.break_spring`` and objects that broke are redefined
with ``fracture.separate_broken_objects``; the arrays then take the objects'
new membership.  So pieces, names and particle orders are the linked
engine's by construction.
"""

import math
import os

import numpy as np

from ..fracture import SpringCheck, separate_broken_objects
from ..objects import (AFFECTED_INTERIOR, AFFECTED_PERIPHERAL, COLLIDING, INTERIOR, PERIPHERAL,
                       define_object, directions, lattice_constants, spin_velocity)
from ..creation import PERIPHERAL as G_PER, UNDEFINED
from ..voxels import CollisionElement
from .base import Engine, Measure

# class codes; "affected" is code >= C_COL
C_EMPTY, C_PER, C_INT, C_COL, C_AFP, C_AFI = -1, 0, 1, 2, 3, 4
CODE = {PERIPHERAL: C_PER, INTERIOR: C_INT, COLLIDING: C_COL, AFFECTED_PERIPHERAL: C_AFP,
        AFFECTED_INTERIOR: C_AFI}
NAME = {v: k for k, v in CODE.items()}
CHUNK = 65536        # nodes per slice: big enough for two threads, small enough for the cache
THREADED = 2_000_000 # springs (worked or masked) in a pass worth splitting over two threads
SPARSE = 0.3         # gather a chunk's active springs when fewer than this fraction are active
TINY_DIST = 1e-200   # stands in for d = 0 in T/d (then d's components are 0 and so is f)
WORKERS = 2 if (os.cpu_count() or 1) >= 2 else 1


class _Summary:
    def __init__(self):
        self.d_min = math.inf
        self.d_max = 0.0
        self.energy = 0.0
        self.k_particle_max = 0.0
        self.contact_gap = math.inf


def hysteretic_law(delta, dm, kc, ke, t, tmp, tmp2, b1, b2, b3):
    """``forces.tension_hysteretic`` on arrays, in place: T into ``t``, the
    new δ_m into ``dm``; the rest are scratch arrays of the same length."""
    # Unloading where δ has δ_m's sign and |δ| < |δ_m| (so δ_m ≠ 0);
    # loading everywhere else: fresh, past zero, beyond δ_m.
    np.greater(delta, 0.0, out=b1)
    np.greater(dm, 0.0, out=b3)
    np.equal(b1, b3, out=b1)
    np.abs(delta, out=tmp)
    np.abs(dm, out=tmp2)
    np.less(tmp, tmp2, out=b2)
    b1 &= b2                                  # unloading region
    np.subtract(delta, dm, out=tmp)
    tmp *= ke
    np.multiply(dm, kc, out=tmp2)
    tmp += tmp2                               # the unloading line
    np.greater(tmp, 0.0, out=b2)
    np.not_equal(b2, b3, out=b2)
    np.copyto(tmp, 0.0, where=b2)             # slack between δ_0 and 0
    np.multiply(delta, kc, out=t)             # loading
    np.copyto(t, tmp, where=b1)
    np.logical_not(b1, out=b1)
    np.copyto(dm, delta, where=b1)            # δ_m follows while loading


def thesis_law(delta, kc, ke, t, tmp, b1):
    """(5.9) on arrays, in place: T = k·δ, k = k_comp while δ < 0, k_extn after."""
    np.multiply(delta, ke, out=t)
    np.less(delta, 0.0, out=b1)
    np.multiply(delta, kc, out=tmp)
    np.copyto(t, tmp, where=b1)


def _hysteretic(delta, dm, kc, ke):
    """(T, new δ_m, energy it would give back) for bumper springs."""
    n = len(delta)
    t, new_dm = np.empty(n), np.array(dm, dtype=np.float64)
    hysteretic_law(delta, new_dm, kc, ke, t, np.empty(n), np.empty(n), *np.empty((3, n), dtype=bool))
    return t, new_dm, t * t / (2.0 * ke)


def _thesis(delta, kc, ke):
    """(T, energy) for bumper springs: a piecewise quadratic potential."""
    n = len(delta)
    t = np.empty(n)
    thesis_law(delta, kc, ke, t, np.empty(n), np.empty(n, dtype=bool))
    return t, 0.5 * t * delta


class Lattice:
    """One object's grid as a segment [off, off + size) of the flat arrays."""

    def __init__(self, obj, off, half_dirs, diagonal):
        grid = obj.grid
        self.obj = obj
        self.off = off
        self.inner = grid.cell.shape
        # One empty node past the end of each axis: a shift off the grid on any
        # side lands on one of them (off the low end of an axis wraps into the
        # padding at the high end of the row before), never on a node.
        self.shape = tuple(n + 1 for n in self.inner)
        self.size = int(np.prod(self.shape))
        strides = [1] * len(self.shape)
        for axis in range(len(self.shape) - 2, -1, -1):
            strides[axis] = strides[axis + 1] * self.shape[axis + 1]
        self.shifts = [int(np.dot(o, strides)) for o in half_dirs]
        consts = lattice_constants(obj.youngs, obj.spacing, len(self.shape), diagonal)
        e2 = obj.restitution ** 2
        orders = [sum(1 for x in o if x) for o in half_dirs]
        self.kc = [consts[k] for k in orders]
        self.ke = [consts[k] / e2 for k in orders]
        self.rest0 = [obj.spacing * math.sqrt(k) for k in orders]
        self.axial = [k == 1 for k in orders]
        self.movable = not obj.fixed
        self.dent, self.fracture = obj.dent, obj.fracture
        self.n = int((grid.cell != UNDEFINED).sum())
        mass = obj.spec.mass if obj.spec is not None else obj.mass
        self.invm = self.n / mass          # 1/m: every particle of an object has mass m
        self.first_pid = obj.first_pid
        self.all_affected = False


def _grid_from_nodes(obj):
    """A grid for an object made by hand from particle nodes (tests): the
    nodes' indices classify it."""
    from ..creation import Grid, INTERIOR as G_INT
    ps = list(obj.particles())
    dim = obj.dim
    shape = tuple(max(p.index[a] for p in ps) + 1 for a in range(dim))
    cell = np.zeros(shape, dtype=np.int8)
    for p in ps:
        cell[tuple(p.index)] = G_PER if p.peripheral else G_INT
    obj.grid = Grid(origin=(0.0,) * dim, spacing=obj.spacing, cell=cell)
    obj.first_pid = min(p.id for p in ps)
    obj.spec = None


class VectorEngine(Engine):
    """Steps the world with numpy arrays over the objects' grids."""

    name = "numpy"

    def __init__(self, world):
        super().__init__(world)
        self.check = SpringCheck(world)
        dim = world.dim
        self.dim = dim
        dirs = directions(dim, world.diagonal)
        self.slots = list(range(0, len(dirs), 2))                   # positive offsets: even slots
        self.half = [dirs[d] for d in self.slots]
        self.nodes = None
        if any(True for obj in world.objects if obj.head is not None):
            self.nodes = {p.id: p for p in world.particles()}
        self.lattices = []
        off = 0
        seen = set()
        for obj in world.objects:
            if getattr(obj, "grid", None) is None:
                _grid_from_nodes(obj)
            if id(obj.grid) in seen:         # a piece of an object already laid out
                continue
            seen.add(id(obj.grid))
            lat = Lattice(obj, off, self.half, world.diagonal)
            self.lattices.append(lat)
            off += lat.size
        G = off
        self.G = G
        n = world.particle_count()
        self.q = np.zeros((dim, G))
        self.qd = np.zeros((dim, G))
        self.a = np.zeros((dim, G))
        self.cls = np.full(G, C_EMPTY, dtype=np.int8)
        self.pid_of = np.full(G, -1, dtype=np.int64)
        self.g_of_pid = np.zeros(n, dtype=np.int64)
        self.mass_g = np.zeros(G)
        self.ksum = np.zeros(G)
        if self.nodes is None:
            for lat in self.lattices:
                self._fill(lat)
        else:
            self._place_nodes()
        self.occupied = self.cls != C_EMPTY
        nd = len(self.half)
        self.alive = [np.zeros(G, dtype=bool) for _ in range(nd)]
        for lat in self.lattices:
            seg = slice(lat.off, lat.off + lat.size)
            occ = self.occupied[seg]
            for d, s in enumerate(lat.shifts):
                self.alive[d][lat.off:lat.off + lat.size - s] = occ[:-s] & occ[s:]
        self.dm = [np.zeros(G) for _ in range(nd)] if self.hysteretic else None
        self.denting = any(lat.dent > 0 for lat in self.lattices)
        self.rest = None
        if self.denting:
            self.rest = [np.zeros(G) for _ in range(nd)]
            for lat in self.lattices:
                for d in range(nd):
                    self.rest[d][lat.off:lat.off + lat.size] = lat.rest0[d]
        if self.nodes is None:
            self._k_sums()
        else:
            self._from_nodes()
        self.gravity = np.array(world.gravity, dtype=np.float64)
        self.bumper_keys = np.zeros(0, dtype=np.int64)
        self.bumper_dm = np.zeros(0)
        self.wall_state = {}
        self.pairs = (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))
        self.buffers = [np.empty((5 + dim, CHUNK)) for _ in range(2)]
        self.bool_buffers = [np.empty((4, CHUNK), dtype=bool) for _ in range(2)]
        self._pool = None
        self._objects_changed()
        self._peripherals_changed()
        self._measure_motion()
        self.evaluate()

    # -- building the arrays from the grids --------------------------------------
    def _fill(self, lat):
        """Positions, velocities and classes of one lattice, as ``define_object``."""
        obj, grid = lat.obj, lat.obj.grid
        dim = self.dim
        idx, pos = grid.nodes(grid.cell != UNDEFINED)      # C order: the particle order
        pos = pos.T
        g = lat.off + np.ravel_multi_index(idx, lat.shape)
        n = len(g)
        spec = obj.spec
        vel = np.empty((dim, n))
        for axis in range(dim):
            vel[axis] = spec.velocity[axis]
        if any(spec.spin):
            r = pos - pos.mean(axis=1)[:, None]
            for axis, spun in enumerate(spin_velocity(spec.spin, r)):
                vel[axis] += spun
        if spec.fixed:
            vel[:] = 0.0
        self.q[:, g] = pos
        self.qd[:, g] = vel
        per = grid.cell[idx] == G_PER
        cls = np.where(per, C_PER, C_INT).astype(np.int8)
        if any(spec.spin) and not spec.fixed:
            cls = np.where(per, C_AFP, C_AFI).astype(np.int8)
        self.cls[g] = cls
        pids = lat.first_pid + np.arange(n)
        self.pid_of[g] = pids
        self.g_of_pid[pids] = g
        self.mass_g[g] = spec.mass / n

    def _place_nodes(self):
        """Lay out a world whose particle nodes exist (and may have changed
        since creation: broken springs, pieces, velocities): each node at its
        grid index in its object's lattice."""
        lat_of = {id(lat.obj.grid): lat for lat in self.lattices}
        for pid, p in self.nodes.items():
            lat = lat_of[id(p.obj.grid)]
            g = lat.off + int(np.ravel_multi_index(tuple(p.index), lat.shape))
            self.pid_of[g] = pid
            self.g_of_pid[pid] = g
            self.q[:, g] = p.pos
            self.qd[:, g] = p.vel
            self.cls[g] = CODE[p.cls]
            self.mass_g[g] = p.mass
            self.ksum[g] = p.k_sum

    def _from_nodes(self):
        """The springs of a world whose nodes exist: broken ones are gone."""
        for pid, p in self.nodes.items():
            g = int(self.g_of_pid[pid])
            for d, slot in enumerate(self.slots):
                s = p.springs[slot] if slot < len(p.springs) else None
                if s is None:
                    self.alive[d][g] = False
                    continue
                if self.rest is not None:
                    self.rest[d][g] = s.rest
                if self.dm is not None:
                    self.dm[d][g] = s.dm

    def _k_sums(self):
        """Σ k_extn over each node's living springs (recomputed after breaks)."""
        self.ksum[:] = 0.0
        for lat in self.lattices:
            o, e = lat.off, lat.off + lat.size
            for d, s in enumerate(lat.shifts):
                k = lat.ke[d] * self.alive[d][o:e - s]
                self.ksum[o:e - s] += k
                self.ksum[o + s:e] += k

    # -- object bookkeeping ----------------------------------------------------
    def _objects_changed(self):
        w = self.world
        self.objs = list(w.objects)
        self.obj_of = np.full(self.G, -1, dtype=np.int64)
        self.obj_pids = []
        for slot, obj in enumerate(self.objs):
            if self.nodes is not None:
                pids = np.fromiter((p.id for p in obj.particles()), dtype=np.int64, count=obj.n_particles)
            else:
                pids = obj.first_pid + np.arange(obj.n_particles)
            self.obj_pids.append(pids)
            self.obj_of[self.g_of_pid[pids]] = slot
        self.obj_fixed = np.array([o.fixed for o in self.objs], dtype=bool)
        self.obj_k = np.array([o.k for o in self.objs], dtype=np.float64)
        self.obj_e2 = np.array([o.restitution ** 2 for o in self.objs], dtype=np.float64)
        self.obj_uid = np.array([o.id for o in self.objs], dtype=np.int64)
        self.mov_g = np.sort(np.concatenate([self.g_of_pid[p] for p, o in zip(self.obj_pids, self.objs)
                                             if not o.fixed] or [np.zeros(0, np.int64)]))
        self.mov_mass = self.mass_g[self.mov_g]
        self._per_groups = None

    def _peripherals_changed(self):
        c = self.cls
        self.per_g = np.flatnonzero((c == C_PER) | (c == C_COL) | (c == C_AFP))
        self._per_groups = None

    # -- forces --------------------------------------------------------------------
    def _detect(self):
        """Collision pairs (ch. 3) among peripheral particles, and the gap."""
        w = self.world
        d_t = w.d_t
        clip = (1.0 + w.fraction) * d_t
        per = self.per_g
        dim = self.dim
        empty = (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))
        if len(per) < 2 or len(self.objs) < 2:
            return empty, clip
        per = self._near_other_objects(clip)
        if len(per) < 2:
            return empty, clip
        qp = self.q[:, per]
        cells = np.floor((qp.T - np.asarray(w.lo)) / clip).astype(np.int64)
        cells -= cells.min(axis=0)
        span = cells.max(axis=0) + 3
        strides = np.cumprod(np.concatenate(([1], span[:-1])))
        key = (cells + 1) @ strides
        order = np.argsort(key, kind="stable")
        skey, sper = key[order], per[order]
        sobj = self.obj_of[sper]
        # every particle against its own and the 3^dim - 1 neighbouring cells, at once
        offsets = np.array(np.meshgrid(*[(-1, 0, 1)] * dim, indexing="ij")).reshape(dim, -1).T @ strides
        target = (skey[:, None] + offsets[None, :]).ravel()
        lo = np.searchsorted(skey, target, side="left")
        count = np.searchsorted(skey, target, side="right") - lo
        rep = np.repeat(np.repeat(np.arange(len(skey)), len(offsets)), count)
        within = np.arange(len(rep)) - np.repeat(np.cumsum(count) - count, count)
        other = np.repeat(lo, count) + within
        keep = self.obj_uid[sobj[rep]] < self.obj_uid[sobj[other]]
        a, b = sper[rep[keep]], sper[other[keep]]
        diff = self.q[:, b] - self.q[:, a]
        d2 = np.einsum("ij,ij->j", diff, diff)
        gap = math.sqrt(min(float(d2.min()), clip * clip)) if len(d2) else clip
        close = d2 < d_t * d_t
        a, b, d = a[close], b[close], np.sqrt(d2[close])
        if self.check.separated and len(a):
            sep = self.check.separated
            pa, pb = self.pid_of[a], self.pid_of[b]
            ok = np.array([(int(x), int(y)) not in sep for x, y in zip(pa, pb)], dtype=bool)
            a, b, d = a[ok], b[ok], d[ok]
        order = np.lexsort((self.pid_of[b], self.pid_of[a]))
        return (a[order], b[order], d[order]), gap

    def _near_other_objects(self, clip):
        """The peripheral nodes that could be within ``clip`` of another
        object's: inside the box of that object's peripheral particles grown
        by ``clip`` (objects far from each other get no pair tests)."""
        if self._per_groups is None:
            objs = self.obj_of[self.per_g]
            order = np.argsort(objs, kind="stable")
            sorted_g = self.per_g[order]
            starts = np.flatnonzero(np.r_[True, np.diff(objs[order]) != 0])
            self._per_groups = (sorted_g, starts, objs[order][starts])
        sorted_g, starts, slots = self._per_groups
        if len(slots) < 2:
            return sorted_g[:0]
        dim = self.dim
        q = [self.q[c, sorted_g] for c in range(dim)]
        lo = np.stack([np.minimum.reduceat(q[c], starts) for c in range(dim)], axis=1) - clip
        hi = np.stack([np.maximum.reduceat(q[c], starts) for c in range(dim)], axis=1) + clip
        ends = np.r_[starts[1:], len(sorted_g)]
        keep = []
        for i in range(len(slots)):
            others = np.all((lo[:, None, :] <= hi[i]) & (hi[:, None, :] >= lo[i]), axis=2)[:, 0]
            others[i] = False
            if not others.any():
                continue
            seg = slice(starts[i], ends[i])
            inside = np.zeros(ends[i] - starts[i], dtype=bool)
            for j in np.flatnonzero(others):
                box = np.ones_like(inside)
                for c in range(dim):
                    x = q[c][seg]
                    box &= (x >= lo[j, c]) & (x <= hi[j, c])
                inside |= box
            keep.append(sorted_g[seg][inside])
        if not keep:
            return sorted_g[:0]
        return np.sort(np.concatenate(keep))

    def _forget_separated(self):
        sep = self.check.separated
        if not sep:
            return
        pairs = np.array(sorted(sep), dtype=np.int64)
        ga, gb = self.g_of_pid[pairs[:, 0]], self.g_of_pid[pairs[:, 1]]
        diff = self.q[:, gb] - self.q[:, ga]
        near = np.einsum("ij,ij->j", diff, diff) <= self.world.d_t ** 2
        self.check.separated = {(int(x), int(y)) for (x, y), k in zip(pairs, near) if k}

    def evaluate(self):
        w = self.world
        self.a[:] = 0.0
        for axis in range(self.dim):
            if self.gravity[axis]:
                self.a[axis, self.mov_g] = self.gravity[axis]
        self._forget_separated()
        (pa, pb, pd), gap = self._detect()
        summary = _Summary()
        summary.contact_gap = gap - w.d_t
        # classification: last interval's colliding fall back; the new pairs collide
        self.cls[self.cls == C_COL] = C_AFP
        colliding_objs = np.zeros(len(self.objs), dtype=bool)
        if len(pa):
            self.cls[pa] = C_COL
            self.cls[pb] = C_COL
            colliding_objs[self.obj_of[pa]] = True
            colliding_objs[self.obj_of[pb]] = True
        self.pairs = (pa, pb, pd)
        self._bumpers(pa, pb, pd, summary)
        if w.boundary == "wall":
            self._walls(summary, colliding_objs)
        for obj, c in zip(self.objs, colliding_objs):
            obj.colliding = bool(c)
        self._internal(summary)
        self.summary = summary
        if self.check.pending:
            self._separate()

    def _bumpers(self, pa, pb, pd, summary):
        w = self.world
        if len(pa) == 0:
            self.bumper_keys, self.bumper_dm = np.zeros(0, np.int64), np.zeros(0)
            return
        sa, sb = self.obj_of[pa], self.obj_of[pb]
        ka, kb = self.obj_k[sa], self.obj_k[sb]
        kc = ka * kb / (ka + kb)
        kea, keb = ka / self.obj_e2[sa], kb / self.obj_e2[sb]
        ke = kea * keb / (kea + keb)
        summary.d_min = min(summary.d_min, float(pd.min()))
        delta = pd - w.d_t
        if self.hysteretic:
            keys = self.pid_of[pa] * len(self.g_of_pid) + self.pid_of[pb]
            dm = np.zeros(len(keys))
            if len(self.bumper_keys):
                pos = np.searchsorted(self.bumper_keys, keys)
                pos = np.minimum(pos, len(self.bumper_keys) - 1)
                hit = self.bumper_keys[pos] == keys
                dm[hit] = self.bumper_dm[pos[hit]]
            t, dm, energy = _hysteretic(delta, dm, kc, ke)
            order = np.argsort(keys)
            self.bumper_keys, self.bumper_dm = keys[order], dm[order]
        else:
            t, energy = _thesis(delta, kc, ke)
        summary.energy += float(energy.sum())
        nz = pd != 0.0
        scale = np.where(nz, t / np.where(nz, pd, 1.0), 0.0)
        diff = self.q[:, pb] - self.q[:, pa]
        ma, mb = ~self.obj_fixed[sa] & nz, ~self.obj_fixed[sb] & nz
        for axis in range(self.dim):
            np.add.at(self.a[axis], pa[ma], (scale / self.mass_g[pa])[ma] * diff[axis, ma])
            np.subtract.at(self.a[axis], pb[mb], (scale / self.mass_g[pb])[mb] * diff[axis, mb])
        ids = np.concatenate([pa[ma], pb[mb]])
        if len(ids):
            uniq, inv = np.unique(ids, return_inverse=True)
            kextra = np.bincount(inv, weights=np.concatenate([ke[ma], ke[mb]]))
            wmax = ((self.ksum[uniq] + kextra) / self.mass_g[uniq]).max()
            summary.k_particle_max = max(summary.k_particle_max, float(wmax))

    def _walls(self, summary, colliding_objs):
        w = self.world
        rest = 0.5 * w.d_t
        per = self.per_g[~self.obj_fixed[self.obj_of[self.per_g]]]
        lo, hi = np.asarray(w.lo), np.asarray(w.hi)
        kc = self.obj_k[self.obj_of[per]]
        ke = kc / self.obj_e2[self.obj_of[per]]
        touching = np.zeros(len(per), dtype=bool)
        kept = {}
        for axis in range(w.dim):
            for side in (0, 1):
                gap = self.q[axis, per] - lo[axis] if side == 0 else hi[axis] - self.q[axis, per]
                far = gap >= rest
                if far.any():
                    summary.contact_gap = min(summary.contact_gap, float((gap[far] - rest).min()))
                near = np.nonzero(~far)[0]
                if not len(near):
                    continue
                delta = gap[near] - rest
                ids = per[near]
                if self.hysteretic:
                    pids = self.pid_of[ids]
                    dm = np.array([self.wall_state.get((int(i), axis, side), 0.0) for i in pids])
                    t, dm, energy = _hysteretic(delta, dm, kc[near], ke[near])
                    kept.update({(int(i), axis, side): float(x) for i, x in zip(pids, dm)})
                else:
                    t, energy = _thesis(delta, kc[near], ke[near])
                summary.energy += float(energy.sum())
                push = -t / self.mass_g[ids]
                self.a[axis, ids] += push if side == 0 else -push
                touching[near] = True
        self.wall_state = kept
        if touching.any():
            ids = per[touching]
            self.cls[ids] = C_COL
            colliding_objs[self.obj_of[ids]] = True
            wmax = ((self.ksum[ids] + 2 * w.dim * ke[touching]) / self.mass_g[ids]).max()
            summary.k_particle_max = max(summary.k_particle_max, float(wmax))

    def _affected_range(self, lat, aff):
        """Flat range [lo, hi) of the lattice holding its affected nodes."""
        seg = aff[lat.off:lat.off + lat.size]
        first = int(seg.argmax())
        if not seg[first]:
            return None
        last = lat.size - 1 - int(seg[::-1].argmax())
        return lat.off + first, lat.off + last + 1

    def _internal(self, summary):
        """(5.7)-(5.8) on every living spring with an affected end, by direction
        and chunk; dents and fractures checked as each length is measured.

        The work is split over two threads (numpy releases the interpreter
        lock inside its loops): whole lattices when several are affected,
        otherwise the directions of one lattice, the second thread then
        summing into its own buffer.  Every split is fixed by the scene, so
        results do not depend on thread timing."""
        aff = self.cls >= C_COL
        tasks = []
        for lat in self.lattices:
            if lat.movable:
                rng = self._affected_range(lat, aff)
                if rng is not None:
                    tasks.append((lat, rng))
        if not tasks:
            return
        nd = len(self.half)
        work = sum(rng[1] - rng[0] for _, rng in tasks) * nd
        if WORKERS < 2 or work < THREADED:        # small: threads would only fight over the lock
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
        results = self._run(jobs, aff)
        broken = []
        for energy, d_min, d_max, dented, brk, merges in results:
            for lat, acc in merges:          # after both threads are done
                self.a[:, lat.off:lat.off + lat.size] += acc
            summary.energy += energy
            summary.d_min = min(summary.d_min, d_min)
            summary.d_max = max(summary.d_max, d_max)
            self.world.dented += dented
            broken.extend(brk)
        if broken:
            self._break(broken)

    def _run(self, jobs, aff):
        if len(jobs) == 1:
            return [self._springs(jobs[0], aff, 0)]
        if self._pool is None:
            from concurrent.futures import ThreadPoolExecutor
            self._pool = ThreadPoolExecutor(max_workers=2)
        other = self._pool.submit(self._springs, jobs[1], aff, 1)
        mine = self._springs(jobs[0], aff, 0)
        return [mine, other.result()]

    def _springs(self, job, aff, worker):
        """One worker's share of the spring pass: [(lattice, range, directions, acc)].

        A chunk of springs is worked in place (two shifted views of the
        arrays) when most of it is active.  The active springs of chunks
        where few are (as early in a contact) are gathered by index, from
        all directions together, and worked in one go."""
        q, dim = self.q, self.dim
        out = [0.0, math.inf, 0.0, 0, [], []]         # energy, d_min, d_max, dented, broken, merges
        buf = self.buffers[worker]
        act = self.bool_buffers[worker][0]
        for lat, rng, dirs, own in job:
            if own is None:
                acc, base = self.a, 0
            else:                                     # a private sum over this lattice's segment
                acc = np.zeros((dim, lat.size))
                base = lat.off
            end = lat.off + lat.size
            gathered = []                             # (direction, node indices) of sparse chunks
            for d in dirs:
                s = lat.shifts[d]
                lo_d = max(lat.off, rng[0] - s)
                hi_d = min(end - s, rng[1])
                alive = self.alive[d]
                for lo in range(lo_d, hi_d, CHUNK):
                    hi = min(hi_d, lo + CHUNK)
                    m = hi - lo
                    if lat.all_affected:              # every living spring is worked, in place
                        a_, n_act = alive[lo:hi], m
                    else:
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
                    dm = self.dm[d][sl] if self.dm is not None else None
                    rest = self.rest[d][sl] if self.rest is not None else lat.rest0[d]
                    f, brk, dnt = self._kernel(lat, diffs, lat.kc[d], lat.ke[d], lat.rest0[d], lat.axial[d],
                                               dm, rest, a_, buf, worker, out)
                    for j in brk:
                        out[4].append((lo + int(j), d))
                    if len(dnt) and self.dm is not None:
                        self.dm[d][lo + dnt] = 0.0
                    for c in range(dim):
                        acc[c, lo - base:hi - base] += f[c]
                        acc[c, lo + s - base:hi + s - base] -= f[c]
            if gathered:
                self._gathered(lat, gathered, acc, base, buf, worker, out)
            if own is not None:
                out[5].append((lat, acc))
        return tuple(out)

    def _gathered(self, lat, gathered, acc, base, buf, worker, out):
        """The active springs of sparse chunks, all directions at once."""
        q, dim = self.q, self.dim
        dirs = np.concatenate([np.full(len(idx), d) for d, idx in gathered])
        idx = np.concatenate([idx for _, idx in gathered])
        shifts = np.asarray(lat.shifts)
        jdx = idx + shifts[dirs]
        n = len(idx)
        if n > buf.shape[1]:
            buf = np.empty((buf.shape[0], n))
        diffs = [buf[5 + c, :n] for c in range(dim)]
        for c in range(dim):
            np.take(q[c], jdx, out=diffs[c])
            diffs[c] -= q[c][idx]
        kc, ke, rest0 = (np.asarray(x)[dirs] for x in (lat.kc, lat.ke, lat.rest0))
        axial = np.asarray(lat.axial)[dirs]
        dm = np.concatenate([self.dm[d][i] for d, i in gathered]) if self.dm is not None else None
        rest = np.concatenate([self.rest[d][i] for d, i in gathered]) if self.rest is not None else rest0
        f, brk, dnt = self._kernel(lat, diffs, kc, ke, rest0, axial, dm, rest, None, buf, worker, out)
        for j in brk:
            out[4].append((int(idx[j]), int(dirs[j])))
        start = 0
        for d, i in gathered:                         # δ_m and rest lengths back to their directions
            seg = slice(start, start + len(i))
            if dm is not None:
                self.dm[d][i] = dm[seg]
            if self.rest is not None:
                self.rest[d][i] = rest[seg]
            start += len(i)
        for c in range(dim):
            np.add.at(acc[c], idx - base, f[c])
            np.subtract.at(acc[c], jdx - base, f[c])

    def _kernel(self, lat, diffs, kc, ke, rest0, axial, dm, rest, act, buf, worker, out):
        """Lengths, dents and fractures, the force law, (5.7)-(5.8), for the
        springs whose end-to-end vectors are ``diffs``.  ``kc``, ``ke``,
        ``rest0`` and ``axial`` are per direction (scalars) or per spring;
        ``dm`` and ``rest`` are updated in place; ``act`` masks the springs
        worked (None: all).  Returns the forces on the first ends (times
        1/m, in ``diffs``) and the local indices of broken and dented springs."""
        m = len(diffs[0])
        bb = self.bool_buffers[worker]
        if m > bb.shape[1]:
            bb = np.empty((4, m), dtype=bool)
        b1, b2, b3 = bb[1, :m], bb[2, :m], bb[3, :m]
        dist, delta, t, tmp, tmp2 = buf[0, :m], buf[1, :m], buf[2, :m], buf[3, :m], buf[4, :m]
        np.multiply(diffs[0], diffs[0], out=dist)
        for c in range(1, len(diffs)):
            np.multiply(diffs[c], diffs[c], out=tmp)
            dist += tmp
        np.sqrt(dist, out=dist)
        broken = dented = ()
        if self.check.active and (lat.fracture > 0 or lat.dent > 0):
            if act is None:
                act = np.ones(m, dtype=bool)
            if lat.fracture > 0:
                br = act & (np.abs(dist - rest0) > lat.fracture * rest0)
                if br.any():
                    broken = np.flatnonzero(br)
                    act = act & ~br                   # (``act`` may be a view of ``alive``)
            if lat.dent > 0:
                dn = act & (np.abs(dist - rest) > lat.dent * rest)
                if dn.any():
                    dented = np.flatnonzero(dn)
                    rest[dented] = dist[dented]
                    if dm is not None:
                        dm[dented] = 0.0
                    out[3] += len(dented)
        np.subtract(dist, rest, out=delta)
        if act is not None:
            delta *= act                              # springs not worked: δ = 0, T = 0
        if dm is not None:                            # hysteretic
            hysteretic_law(delta, dm, kc, ke, t, tmp, tmp2, b1, b2, b3)
            if np.ndim(ke):
                out[0] += 0.5 * float(np.einsum("i,i,i->", t, t, 1.0 / ke))
            else:
                out[0] += float(np.einsum("i,i->", t, t)) / (2.0 * ke)
        else:                                         # (5.9)
            thesis_law(delta, kc, ke, t, tmp, b1)
            out[0] += 0.5 * float(np.einsum("i,i->", t, delta))
        ax = act
        if np.ndim(axial):
            ax = axial if act is None else (axial & act)
        elif not axial:
            ax = False
        if ax is None:
            out[1] = min(out[1], float(dist.min()))
            out[2] = max(out[2], float(dist.max()))
        elif ax is not False and ax.any():
            out[1] = min(out[1], float(np.min(dist, where=ax, initial=math.inf)))
            out[2] = max(out[2], float(np.max(dist, where=ax, initial=0.0)))
        # Coincident particles (d = 0, so d's components are 0) get no push,
        # as in the linked engine: T/TINY stays finite, times 0.
        np.maximum(dist, TINY_DIST, out=dist)
        np.divide(t, dist, out=t)
        t *= lat.invm
        for f in diffs:
            f *= t
        return diffs, broken, dented

    # -- fractures: through the literal code -------------------------------------
    def _break(self, broken):
        """Remove broken springs in the linked engine's order (particle, slot)."""
        broken.sort(key=lambda gd: (int(self.pid_of[gd[0]]), gd[1]))
        exposed = False
        for g, d in broken:
            p = self.nodes[int(self.pid_of[g])]
            s = p.springs[self.slots[d]]
            for node in (s.a, s.b):
                node.cls = NAME[int(self.cls[self.g_of_pid[node.id]])]
                node.pos = self.q[:, self.g_of_pid[node.id]].tolist()
            self.check.break_spring(s)
            self.alive[d][g] = False
            for node in (s.a, s.b):
                gn = self.g_of_pid[node.id]
                code = CODE[node.cls]
                exposed = exposed or code != self.cls[gn]
                self.cls[gn] = code
                self.ksum[gn] = node.k_sum
        if exposed:
            self._peripherals_changed()

    def _separate(self):
        self.sync()
        separate_broken_objects(self.world, self.check)
        self._objects_changed()

    # -- the interval ------------------------------------------------------------
    def _update(self, dt, kick):
        half = 0.5 * dt * dt
        for lat in self.lattices:
            if not lat.movable:
                continue
            seg = slice(lat.off, lat.off + lat.size)
            for c in range(self.dim):
                q, qd, a = self.q[c, seg], self.qd[c, seg], self.a[c, seg]
                q += qd * dt
                q += a * half
                qd += a * kick

    def _kick(self, kick):
        for lat in self.lattices:
            if lat.movable:
                seg = slice(lat.off, lat.off + lat.size)
                self.qd[:, seg] += self.a[:, seg] * kick

    def _mark_newly_affected(self):
        aff = self.cls >= C_COL
        newly = np.zeros(self.G, dtype=bool)
        for lat in self.lattices:
            if not lat.movable or lat.all_affected:
                continue
            rng = self._affected_range(lat, aff)
            if rng is None:
                continue
            end = lat.off + lat.size
            for d, s in enumerate(lat.shifts):
                lo, hi = max(lat.off, rng[0] - s), min(end - s, rng[1])
                if lo >= hi:
                    continue
                alive = self.alive[d][lo:hi]
                newly[lo:hi] |= alive & aff[lo + s:hi + s]
                newly[lo + s:hi + s] |= alive & aff[lo:hi]
        newly &= ~aff
        self.cls[newly & (self.cls == C_PER)] = C_AFP
        self.cls[newly & (self.cls == C_INT)] = C_AFI
        aff |= newly
        for lat in self.lattices:            # every particle affected: nothing left to mark
            if lat.movable and not lat.all_affected:
                lat.all_affected = int(aff[lat.off:lat.off + lat.size].sum()) == lat.n
        counts = np.bincount(self.obj_of[aff], minlength=len(self.objs))
        for obj, c in zip(self.objs, counts):
            if not obj.fixed:
                obj.n_affected = int(c)

    def _measure_motion(self):
        g = self.mov_g
        kinetic, span2 = 0.0, 0.0
        at_rest = self.obj_fixed.any() or self.world.boundary == "wall"
        for c in range(self.dim):
            v = self.qd[c, g]
            kinetic += float(np.einsum("i,i->", self.mov_mass * v, v))
            if len(v):
                lo, hi = float(v.min()), float(v.max())
                if at_rest:
                    lo, hi = min(lo, 0.0), max(hi, 0.0)
                span2 += (hi - lo) ** 2
        self.kinetic = 0.5 * kinetic
        self.s_max = math.sqrt(span2)

    # -- measurements --------------------------------------------------------------
    def _gravitational(self):
        w = self.world
        if not any(w.gravity):
            return 0.0
        ref = np.array(w.gravity_reference())
        g = self.mov_g
        return float((self.mass_g[g] * (self.gravity @ (ref[:, None] - self.q[:, g]))).sum())

    def measure(self):
        g = self.mov_g
        mom = [float(np.einsum("i,i->", self.mov_mass, self.qd[c, g])) for c in range(self.dim)]
        springs = sum(int(x.sum()) for x in self.alive)
        return Measure(kinetic=self.kinetic, potential=self.summary.energy, gravitational=self._gravitational(),
                       momentum=tuple(float(x) for x in mom), objects=len(self.objs),
                       particles=len(self.g_of_pid), springs=springs,
                       colliding_pairs=len(self.pairs[0]), affected=int((self.cls >= C_COL).sum()))

    def frame_objects(self):
        """(name, colour, positions) per object in the list, from the arrays."""
        out = []
        for obj, pids in zip(self.objs, self.obj_pids):
            out.append((obj.name, obj.color, self.q[:, self.g_of_pid[pids]].T))
        return out

    def collision_list(self):
        self.sync()
        elements = {}
        for a, b, d in zip(*self.pairs):
            pa, pb = self.nodes[int(self.pid_of[a])], self.nodes[int(self.pid_of[b])]
            key = (pa.obj.id, pb.obj.id)
            if key not in elements:
                elements[key] = CollisionElement(pa.obj, pb.obj)
            elements[key].pairs.append((pa, pb, float(d)))
        return list(elements.values())

    # -- particle nodes ------------------------------------------------------------
    def _make_nodes(self):
        """Define the particle nodes of a world built without them (no fracture
        possible: the objects are still the scene's, one per lattice)."""
        w = self.world
        self.nodes = {}
        for lat in self.lattices:
            obj = lat.obj
            made = define_object(obj.spec, obj.grid, obj.id, obj.first_pid, w.diagonal)
            for p in made.particles():
                p.obj = obj
                self.nodes[p.id] = p
            obj.head, obj.tail = made.head, made.tail
            obj.peripheral_head, obj.peripheral_tail = made.peripheral_head, made.peripheral_tail
            for p in obj.peripherals():
                w.voxels.insert(p)

    def sync(self):
        """Write the arrays into the world's particle nodes (made on first use)."""
        if self.nodes is None:
            self._make_nodes()
        q, qd, a = self.q.T, self.qd.T, self.a.T
        for pid, p in self.nodes.items():
            g = int(self.g_of_pid[pid])
            p.pos, p.vel, p.acc = q[g].tolist(), qd[g].tolist(), a[g].tolist()
            p.cls = NAME[int(self.cls[g])]
            for d, slot in enumerate(self.slots):
                s = p.springs[slot]
                if s is not None and s.a is p:
                    if self.rest is not None:
                        s.rest = float(self.rest[d][g])
                    if self.dm is not None:
                        s.dm = float(self.dm[d][g])
        for obj in self.world.objects:          # the thesis's voxel lists, for the world's readers
            self.world.voxels.update(obj)

    def state(self, pid):
        g = self.g_of_pid[pid]
        return self.q[:, g].tolist(), self.qd[:, g].tolist()
