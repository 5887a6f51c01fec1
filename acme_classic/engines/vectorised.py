"""The numpy engine: the same model and the same algorithm steps as the
linked engine (``linked.py`` is the reference), computed on arrays.

Per interval, exactly as ``Engine.advance`` (base.py): the chapter 4 timestep
(the same ``timestep.choose_timestep``), the update (5.5)-(5.6), forces at
the new positions (collision detection among peripheral particles, bumper
springs (5.2)-(5.4), internal springs (5.7)-(5.8) on the springs with an
affected end, dents and fractures), the second half kick of velocity Verlet,
and the marking of newly affected particles.

Arrays, by entity (shape, units):

    particle_q      (N, dim) positions        particle_qd   (N, dim) velocities
    particle_a      (N, dim) accelerations    particle_mass (N,)
    particle_cls    (N,) class code (below)   particle_obj  (N,) object slot
    spring_a/b      (S,) particle indices     spring_rest, spring_rest0 (S,) lengths
    spring_kc/ke    (S,) k_comp, k_extn       spring_dm (S,) hysteretic δ_m
    spring_alive    (S,) not broken           spring_axial (S,)

Collision detection: the thesis's voxels are a broad phase; here a hash of
cells of size h = (1 + p)·d_t plays that part (a peripheral particle is
compared with those in its own and the neighbouring cells).  The result is
the same collision pair list, and the same distance to the nearest contact
(``contact_gap``, which both engines clip at p·d_t, beyond which no
timestep decision depends on it).

Rare events go through the literal code: when springs break, the broken
springs are applied to the world's particle nodes with
``fracture.SpringCheck.break_spring`` and objects that broke are redefined
with ``fracture.separate_broken_objects``, then the arrays' object
bookkeeping is rebuilt.  So pieces, names and particle orders are the
linked engine's by construction.
"""

import math

import numpy as np


from ..fracture import separate_broken_objects, SpringCheck
from ..objects import (AFFECTED_INTERIOR, AFFECTED_PERIPHERAL, COLLIDING, INTERIOR, PERIPHERAL)
from ..voxels import CollisionElement
from .base import Engine, Measure

# class codes
C_PER, C_INT, C_COL, C_AFP, C_AFI = 0, 1, 2, 3, 4
CODE = {PERIPHERAL: C_PER, INTERIOR: C_INT, COLLIDING: C_COL, AFFECTED_PERIPHERAL: C_AFP,
        AFFECTED_INTERIOR: C_AFI}
NAME = {v: k for k, v in CODE.items()}


class _Summary:
    def __init__(self):
        self.d_min = math.inf
        self.d_max = 0.0
        self.energy = 0.0
        self.k_particle_max = 0.0
        self.contact_gap = math.inf


def _scatter(index, values, n):
    """Σ values (m, dim) into n rows by index (one flattened bincount)."""
    dim = values.shape[1]
    flat = (index[:, None] * dim + np.arange(dim)[None, :]).ravel()
    return np.bincount(flat, weights=values.ravel(), minlength=n * dim).reshape(n, dim)


def _hysteretic(delta, dm, kc, ke):
    """Vectorised ``forces.tension_hysteretic``: (T, new δ_m, energy)."""
    loading = (dm == 0.0) | ((delta > 0.0) != (dm > 0.0)) | (np.abs(delta) >= np.abs(dm))
    t_unload = kc * dm + ke * (delta - dm)
    slack = (t_unload > 0.0) != (dm > 0.0)
    t = np.where(loading, kc * delta, np.where(slack, 0.0, t_unload))
    new_dm = np.where(loading, delta, dm)
    return t, new_dm, t * t / (2.0 * ke)


def _thesis(delta, kc, ke):
    k = np.where(delta < 0.0, kc, ke)
    t = k * delta
    return t, 0.5 * k * delta * delta


class VectorEngine(Engine):
    """Steps the world with numpy arrays; the world's nodes are synced on demand."""

    name = "numpy"

    def __init__(self, world):
        super().__init__(world)
        self.check = SpringCheck(world)
        self.nodes = sorted(world.particles(), key=lambda p: p.id)      # array index = particle id
        n = len(self.nodes)
        if any(p.id != i for i, p in enumerate(self.nodes)):
            raise ValueError("particle ids must be 0..N-1")
        dim = world.dim
        self.q = np.array([p.pos for p in self.nodes], dtype=np.float64).reshape(n, dim)
        self.qd = np.array([p.vel for p in self.nodes], dtype=np.float64).reshape(n, dim)
        self.a = np.zeros((n, dim))
        self.mass = np.array([p.mass for p in self.nodes], dtype=np.float64)
        self.cls = np.array([CODE[p.cls] for p in self.nodes], dtype=np.int8)
        self.k_sum = np.array([p.k_sum for p in self.nodes], dtype=np.float64)
        springs = [s for obj in world.objects for s in obj.springs()]
        self.spring_nodes = springs
        self.sa = np.array([s.a.id for s in springs], dtype=np.int64)
        self.sb = np.array([s.b.id for s in springs], dtype=np.int64)
        self.rest = np.array([s.rest for s in springs], dtype=np.float64)
        self.rest0 = np.array([s.rest0 for s in springs], dtype=np.float64)
        self.kc = np.array([s.k_comp for s in springs], dtype=np.float64)
        self.ke = np.array([s.k_extn for s in springs], dtype=np.float64)
        self.axial = np.array([s.axial for s in springs], dtype=bool)
        self.dm = np.array([s.dm for s in springs], dtype=np.float64)
        self.alive = np.ones(len(springs), dtype=bool)
        self.gravity = np.array(world.gravity, dtype=np.float64)
        self.bumper_keys = np.zeros(0, dtype=np.int64)
        self.bumper_dm = np.zeros(0)
        self.wall_state = {}
        self.pairs = (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))
        self._objects_changed()
        self._measure_motion()
        self.evaluate()

    # -- object bookkeeping ----------------------------------------------------
    def _objects_changed(self):
        w = self.world
        self.objs = list(w.objects)
        n = len(self.nodes)
        self.obj_slot = np.zeros(n, dtype=np.int64)
        for slot, obj in enumerate(self.objs):
            members = np.fromiter((p.id for p in obj.particles()), dtype=np.int64, count=obj.n_particles)
            self.obj_slot[members] = slot
        self.obj_id = np.array([o.id for o in self.objs], dtype=np.int64)
        self.obj_fixed = np.array([o.fixed for o in self.objs], dtype=bool)
        self.obj_k = np.array([o.k for o in self.objs], dtype=np.float64)
        self.obj_e2 = np.array([o.restitution ** 2 for o in self.objs], dtype=np.float64)
        self.obj_dent = np.array([o.dent for o in self.objs], dtype=np.float64)
        self.obj_fracture = np.array([o.fracture for o in self.objs], dtype=np.float64)
        self.obj_invm = np.array([o.n_particles / o.mass for o in self.objs], dtype=np.float64)
        self.movable = ~self.obj_fixed[self.obj_slot]
        self.pobj_id = self.obj_id[self.obj_slot]

    # -- forces --------------------------------------------------------------------
    def _detect(self):
        """Collision pairs (ch. 3) among peripheral particles, and the gap."""
        w = self.world
        d_t = w.d_t
        clip = (1.0 + w.fraction) * d_t
        per = np.nonzero((self.cls == C_PER) | (self.cls == C_COL) | (self.cls == C_AFP))[0]
        dim = w.dim
        empty = (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))
        if len(per) < 2:
            return empty, math.inf
        cells = np.floor((self.q[per] - np.asarray(w.lo)) / clip).astype(np.int64)
        cells -= cells.min(axis=0)
        span = cells.max(axis=0) + 3
        strides = np.cumprod(np.concatenate(([1], span[:-1])))
        key = (cells + 1) @ strides
        order = np.argsort(key, kind="stable")
        skey, sper = key[order], per[order]
        ia, ib = [], []
        for off in np.array(np.meshgrid(*[(-1, 0, 1)] * dim, indexing="ij")).reshape(dim, -1).T:
            target = skey + off @ strides
            lo = np.searchsorted(skey, target, side="left")
            hi = np.searchsorted(skey, target, side="right")
            count = hi - lo
            if not count.any():
                continue
            rep = np.repeat(np.arange(len(skey)), count)
            start = np.repeat(lo, count)
            within = np.arange(len(rep)) - np.repeat(np.cumsum(count) - count, count)
            ia.append(sper[rep])
            ib.append(sper[start + within])
        a = np.concatenate(ia)
        b = np.concatenate(ib)
        keep = self.pobj_id[a] < self.pobj_id[b]
        a, b = a[keep], b[keep]
        diff = self.q[b] - self.q[a]
        d2 = np.einsum("ij,ij->i", diff, diff)
        gap = math.sqrt(min(float(d2.min()), clip * clip)) if len(d2) else clip
        close = d2 < d_t * d_t
        a, b, d = a[close], b[close], np.sqrt(d2[close])
        if self.check.separated and len(a):
            sep = self.check.separated
            ok = np.array([(int(x), int(y)) not in sep for x, y in zip(a, b)], dtype=bool)
            a, b, d = a[ok], b[ok], d[ok]
        order = np.lexsort((b, a))
        return (a[order], b[order], d[order]), gap

    def _forget_separated(self):
        sep = self.check.separated
        if not sep:
            return
        pairs = np.array(sorted(sep), dtype=np.int64)
        diff = self.q[pairs[:, 1]] - self.q[pairs[:, 0]]
        near = np.einsum("ij,ij->i", diff, diff) <= self.world.d_t ** 2
        self.check.separated = {(int(x), int(y)) for (x, y), k in zip(pairs, near) if k}

    def evaluate(self):
        w = self.world
        n, dim = self.q.shape
        self.a[:] = 0.0
        self.a[self.movable] = self.gravity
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
            colliding_objs[self.obj_slot[pa]] = True
            colliding_objs[self.obj_slot[pb]] = True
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
        sa, sb = self.obj_slot[pa], self.obj_slot[pb]
        ka, kb = self.obj_k[sa], self.obj_k[sb]
        kc = ka * kb / (ka + kb)
        kea, keb = ka / self.obj_e2[sa], kb / self.obj_e2[sb]
        ke = kea * keb / (kea + keb)
        summary.d_min = min(summary.d_min, float(pd.min()))
        delta = pd - w.d_t
        if self.hysteretic:
            keys = pa * len(self.nodes) + pb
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
        diff = self.q[pb] - self.q[pa]
        n = len(self.nodes)
        fa = (scale / self.mass[pa])[:, None] * diff
        fb = (scale / self.mass[pb])[:, None] * diff
        ma, mb = ~self.obj_fixed[sa], ~self.obj_fixed[sb]
        ma_nz, mb_nz = ma & nz, mb & nz
        self.a += _scatter(pa[ma_nz], fa[ma_nz], n) - _scatter(pb[mb_nz], fb[mb_nz], n)
        kextra = np.bincount(np.concatenate([pa[ma_nz], pb[mb_nz]]),
                             weights=np.concatenate([ke[ma_nz], ke[mb_nz]]), minlength=n)
        touched = kextra > 0
        if touched.any():
            wmax = ((self.k_sum[touched] + kextra[touched]) / self.mass[touched]).max()
            summary.k_particle_max = max(summary.k_particle_max, float(wmax))

    def _walls(self, summary, colliding_objs):
        w = self.world
        rest = 0.5 * w.d_t
        per = np.nonzero(((self.cls == C_PER) | (self.cls == C_COL) | (self.cls == C_AFP)) & self.movable)[0]
        lo, hi = np.asarray(w.lo), np.asarray(w.hi)
        kc = self.obj_k[self.obj_slot[per]]
        ke = kc / self.obj_e2[self.obj_slot[per]]
        touching = np.zeros(len(per), dtype=bool)
        kept = {}
        for axis in range(w.dim):
            for side in (0, 1):
                gap = self.q[per, axis] - lo[axis] if side == 0 else hi[axis] - self.q[per, axis]
                far = gap >= rest
                if far.any():
                    summary.contact_gap = min(summary.contact_gap, float((gap[far] - rest).min()))
                near = np.nonzero(~far)[0]
                if not len(near):
                    continue
                delta = gap[near] - rest
                ids = per[near]
                if self.hysteretic:
                    dm = np.array([self.wall_state.get((int(i), axis, side), 0.0) for i in ids])
                    t, dm, energy = _hysteretic(delta, dm, kc[near], ke[near])
                    kept.update({(int(i), axis, side): float(x) for i, x in zip(ids, dm)})
                else:
                    t, energy = _thesis(delta, kc[near], ke[near])
                summary.energy += float(energy.sum())
                push = -t / self.mass[ids]
                self.a[ids, axis] += push if side == 0 else -push
                touching[near] = True
        self.wall_state = kept
        if touching.any():
            ids = per[touching]
            self.cls[ids] = C_COL
            colliding_objs[self.obj_slot[ids]] = True
            wmax = ((self.k_sum[ids] + 2 * w.dim * ke[touching]) / self.mass[ids]).max()
            summary.k_particle_max = max(summary.k_particle_max, float(wmax))

    def _internal(self, summary):
        affected = self.cls >= C_COL
        sa, sb = self.sa, self.sb
        live = self.alive & (affected[sa] | affected[sb]) & ~self.obj_fixed[self.obj_slot[sa]]
        idx = np.nonzero(live)[0]
        if not len(idx):
            return
        a, b = sa[idx], sb[idx]
        diff = self.q[b] - self.q[a]
        dist = np.sqrt(np.einsum("ij,ij->i", diff, diff))
        if self.check.active:
            slot = self.obj_slot[a]
            frac, dent = self.obj_fracture[slot], self.obj_dent[slot]
            broken = (frac > 0) & (np.abs(dist - self.rest0[idx]) > frac * self.rest0[idx])
            dented = ~broken & (dent > 0) & (np.abs(dist - self.rest[idx]) > dent * self.rest[idx])
            if dented.any():
                j = idx[dented]
                self.rest[j] = dist[dented]
                self.dm[j] = 0.0
                self.world.dented += int(dented.sum())
            if broken.any():
                self._break(idx[broken])
                keep = ~broken
                idx, a, b, diff, dist = idx[keep], a[keep], b[keep], diff[keep], dist[keep]
        delta = dist - self.rest[idx]
        if self.hysteretic:
            t, self.dm[idx], energy = _hysteretic(delta, self.dm[idx], self.kc[idx], self.ke[idx])
        else:
            t, energy = _thesis(delta, self.kc[idx], self.ke[idx])
        summary.energy += float(energy.sum())
        ax = self.axial[idx]
        if ax.any():
            summary.d_min = min(summary.d_min, float(dist[ax].min()))
            summary.d_max = max(summary.d_max, float(dist[ax].max()))
        nz = (t != 0.0) & (dist != 0.0)
        inv = np.where(nz, t / np.where(dist != 0.0, dist, 1.0), 0.0) * self.obj_invm[self.obj_slot[a]]
        f = inv[:, None] * diff
        n = len(self.nodes)
        self.a += _scatter(a, f, n) - _scatter(b, f, n)

    # -- fractures: through the literal code -------------------------------------
    def _break(self, springs):
        for j in springs:
            s = self.spring_nodes[j]
            for p in (s.a, s.b):
                p.cls = NAME[int(self.cls[p.id])]
                p.pos = self.q[p.id].tolist()
            self.check.break_spring(s)
            self.alive[j] = False
            for p in (s.a, s.b):
                self.cls[p.id] = CODE[p.cls]
                self.k_sum[p.id] = p.k_sum

    def _separate(self):
        self.sync()
        separate_broken_objects(self.world, self.check)
        self._objects_changed()

    # -- the interval ------------------------------------------------------------
    def _update(self, dt, kick):
        m = self.movable
        self.q[m] += self.qd[m] * dt + self.a[m] * (0.5 * dt * dt)
        self.qd[m] += self.a[m] * kick

    def _kick(self, kick):
        m = self.movable
        self.qd[m] += self.a[m] * kick

    def _mark_newly_affected(self):
        affected = self.cls >= C_COL
        sa, sb = self.sa[self.alive], self.sb[self.alive]
        newly = np.zeros(len(self.cls), dtype=bool)
        newly[sb[affected[sa]]] = True
        newly[sa[affected[sb]]] = True
        newly &= ~affected & self.movable
        self.cls[newly & (self.cls == C_PER)] = C_AFP
        self.cls[newly & (self.cls == C_INT)] = C_AFI
        counts = np.bincount(self.obj_slot[self.cls >= C_COL], minlength=len(self.objs))
        for obj, c, fixed in zip(self.objs, counts, self.obj_fixed):
            if not fixed:
                obj.n_affected = int(c)

    def _measure_motion(self):
        m = self.movable
        self.kinetic = float(0.5 * (self.mass[m] * np.einsum("ij,ij->i", self.qd[m], self.qd[m])).sum())
        vels = self.qd[m]
        extra = []
        if self.obj_fixed.any() or self.world.boundary == "wall":
            extra.append(np.zeros((1, self.world.dim)))
        allv = np.concatenate([vels] + extra) if extra else vels
        if len(allv):
            span = allv.max(axis=0) - allv.min(axis=0)
            self.s_max = math.sqrt(float((span * span).sum()))
        else:
            self.s_max = 0.0

    # -- measurements --------------------------------------------------------------
    def _gravitational(self):
        w = self.world
        if not any(w.gravity):
            return 0.0
        ref = np.array(w.gravity_reference())
        m = self.movable
        return float((self.mass[m] * ((ref - self.q[m]) @ self.gravity)).sum())

    def measure(self):
        m = self.movable
        mom = (self.mass[m, None] * self.qd[m]).sum(axis=0)
        return Measure(kinetic=self.kinetic, potential=self.summary.energy, gravitational=self._gravitational(),
                       momentum=tuple(float(x) for x in mom), objects=len(self.objs),
                       particles=len(self.nodes), springs=int(self.alive.sum()),
                       colliding_pairs=len(self.pairs[0]), affected=int((self.cls >= C_COL).sum()))

    def collision_list(self):
        self.sync()
        elements = {}
        for a, b, d in zip(*self.pairs):
            pa, pb = self.nodes[a], self.nodes[b]
            key = (pa.obj.id, pb.obj.id)
            if key not in elements:
                elements[key] = CollisionElement(pa.obj, pb.obj)
            elements[key].pairs.append((pa, pb, float(d)))
        return list(elements.values())

    def sync(self):
        """Write the arrays back into the world's particle nodes and springs."""
        q, qd, a = self.q.tolist(), self.qd.tolist(), self.a.tolist()
        for i, p in enumerate(self.nodes):
            p.pos, p.vel, p.acc = q[i], qd[i], a[i]
            p.cls = NAME[int(self.cls[i])]
        for j, s in enumerate(self.spring_nodes):
            s.rest, s.dm = float(self.rest[j]), float(self.dm[j])
        for obj in self.world.objects:          # the thesis's voxel lists, for the world's readers
            self.world.voxels.update(obj)

    def state(self, pid):
        return self.q[pid].tolist(), self.qd[pid].tolist()
