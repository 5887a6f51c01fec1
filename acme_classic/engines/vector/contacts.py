"""The numpy engine's contacts: collision detection (ch. 3), bumper springs
(5.2)-(5.4) and wall bumpers, on arrays.

Collision detection: the thesis's voxels are a broad phase; here the boxes
of each object's peripheral particles, grown by (1 + p)·d_t, say which
particles can be near another object at all (objects far apart get no pair
tests), and a hash of cells of size (1 + p)·d_t compares those with the
ones in their own and the neighbouring cells.  The result is the linked
engine's collision pair list (the same pairs, in the same order of particle
ids) and the same distance to the nearest contact.

Contact state kept from interval to interval (``Contacts``):

    per_g          (P,) int64   nodes of peripheral particles
    pairs          (a, b, d)    this evaluation's collision pairs: nodes, nodes, distances
    bumper_keys    (B,) int64   min(pid)·N + max(pid) of the bumper springs in contact, sorted
    bumper_dm      (B,) float64 their hysteretic δ_m
    young_keys     (Y,) int64   the same code for young bumpers, sorted; young_rest (Y,) their rest lengths
    wall_state     {(pid, axis, side): δ_m}
"""

import math

import numpy as np

from ... import contact, laws
from . import friction as tangential
from .cells import binned
from ...classes import peripheral

EMPTY = (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))


class Contacts:
    def __init__(self, eng):
        self.eng = eng
        self.bumper_keys = np.zeros(0, dtype=np.int64)
        self.bumper_dm = np.zeros(0)
        self.young_keys = np.zeros(0, dtype=np.int64)
        self.young_rest = np.zeros(0)
        self.wall_state = {}
        self.wall_slips = {}            # friction: (pid, axis, side) -> a wall bumper's tangential stretch ξ
        self.pairs = EMPTY
        self.peripherals_changed()

    def peripherals_changed(self):
        self.per_g = np.flatnonzero(peripheral(self.eng.cls))
        self._groups = None

    def objects_changed(self):
        self._groups = None

    # -- ch. 3: the collision pair list ----------------------------------------
    def detect(self):
        """Collision pairs (ch. 3) among peripheral particles, and the gap."""
        eng = self.eng
        w = eng.world
        d_t = w.d_t
        clip = (1.0 + w.fraction) * d_t
        if len(self.per_g) < 2 or len(eng.objs) < 2:
            return EMPTY, clip
        per = self._near_other_objects(clip)
        if len(per) < 2:
            return EMPTY, clip
        cells = binned(eng.q, per, w.lo, clip)
        sper = cells.node
        sobj = eng.obj_of[sper]
        rep, other = cells.pairs()          # every particle against its own and the 3^dim - 1 neighbouring cells
        keep = eng.obj_uid[sobj[rep]] < eng.obj_uid[sobj[other]]
        a, b = sper[rep[keep]], sper[other[keep]]
        diff = eng.q[:, b] - eng.q[:, a]
        d2 = np.einsum("ij,ij->j", diff, diff)
        gap = math.sqrt(min(float(d2.min()), clip * clip)) if len(d2) else clip
        close = d2 < d_t * d_t
        a, b, d = a[close], b[close], np.sqrt(d2[close])
        order = np.lexsort((eng.pid_of[b], eng.pid_of[a]))
        return (a[order], b[order], d[order]), gap

    def code(self, a, b):
        """min(pid)·N + max(pid) of node pairs: a pair's key whatever its order."""
        pa, pb = self.eng.pid_of[a], self.eng.pid_of[b]
        return np.minimum(pa, pb) * len(self.eng.g_of_pid) + np.maximum(pa, pb)

    def young_pairs(self, pa, pb, pd, freed):
        """Pairs an event let touch while closer than d_t: a young bumper with
        their distance as rest length (``contact.young_rest``)."""
        if not freed or not len(pa):
            return
        eng = self.eng
        ids = np.fromiter(freed, dtype=np.int64, count=len(freed))
        near = np.isin(eng.pid_of[pa], ids) | np.isin(eng.pid_of[pb], ids)
        codes, rests = [], []
        for a, b, d in zip(pa[near], pb[near], pd[near]):
            (oa, per_a), (ob, per_b) = (freed.get(int(eng.pid_of[g]), (eng.objs[eng.obj_of[g]].id, True))
                                        for g in (a, b))
            if not (oa != ob and per_a and per_b):              # it could not touch before
                codes.append(int(self.code(a, b)))
                rests.append(float(d))
        if codes:
            old = ~np.isin(codes, self.young_keys)
            keys = np.concatenate([self.young_keys, np.array(codes)[old]])
            rest = np.concatenate([self.young_rest, np.array(rests)[old]])
            order = np.argsort(keys)
            self.young_keys, self.young_rest = keys[order], rest[order]

    def _near_other_objects(self, clip):
        """The peripheral nodes that could be within ``clip`` of another
        object's: inside the box of that object's peripheral particles grown
        by ``clip`` (objects far from each other get no pair tests)."""
        eng = self.eng
        if self._groups is None:
            objs = eng.obj_of[self.per_g]
            order = np.argsort(objs, kind="stable")
            sorted_g = self.per_g[order]
            starts = np.flatnonzero(np.r_[True, np.diff(objs[order]) != 0])
            self._groups = (sorted_g, starts, objs[order][starts])
        sorted_g, starts, slots = self._groups
        if len(slots) < 2:
            return sorted_g[:0]
        dim = eng.dim
        q = [eng.q[c, sorted_g] for c in range(dim)]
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

    # -- (5.2)-(5.4): bumper springs ---------------------------------------------
    def bumpers(self, pa, pb, pd, summary):
        eng = self.eng
        w = eng.world
        if len(pa) == 0:
            self.bumper_keys, self.bumper_dm = np.zeros(0, np.int64), np.zeros(0)
            self.young_keys, self.young_rest = np.zeros(0, np.int64), np.zeros(0)
            return
        sa, sb = eng.obj_of[pa], eng.obj_of[pb]
        kc = laws.series(eng.obj_kc[sa], eng.obj_kc[sb])                  # (5.2)
        ke = laws.series(eng.obj_ke[sa], eng.obj_ke[sb])
        summary.d_min = min(summary.d_min, float(pd.min()))
        ratio = pd / np.minimum(eng.obj_spacing[sa], eng.obj_spacing[sb])
        i = int(np.argmin(ratio))
        summary.closest = (float(ratio[i]), eng.objs[sa[i]].name, eng.objs[sb[i]].name)
        keys = self.code(pa, pb)
        rest = np.full(len(pd), w.d_t)
        if len(self.young_keys):
            pos = np.minimum(np.searchsorted(self.young_keys, keys), len(self.young_keys) - 1)
            hit = self.young_keys[pos] == keys
            rest[hit] = contact.young_rest_array(self.young_rest[pos[hit]], pd[hit], w.d_t)
            young = rest[hit] < w.d_t        # a young pair not in the list has been d_t apart: grown up
            order = np.argsort(keys[hit][young])
            self.young_keys, self.young_rest = keys[hit][young][order], rest[hit][young][order]
        delta = pd - rest                                                 # (5.3)
        dm = np.zeros(len(keys))
        if eng.hysteretic and len(self.bumper_keys):
            pos = np.minimum(np.searchsorted(self.bumper_keys, keys), len(self.bumper_keys) - 1)
            hit = self.bumper_keys[pos] == keys
            dm[hit] = self.bumper_dm[pos[hit]]
        t, dm, energy = laws.tension_array(delta, dm, kc, ke, eng.hysteretic)
        if eng.hysteretic:
            order = np.argsort(keys)
            self.bumper_keys, self.bumper_dm = keys[order], dm[order]
        summary.energy += float(energy.sum())
        eng.push_pairs(pa, pb, pd, t)                                     # (5.4)
        nz = pd != 0.0
        ma, mb = ~eng.obj_fixed[sa] & nz, ~eng.obj_fixed[sb] & nz
        ids = np.concatenate([pa[ma], pb[mb]])
        if len(ids):
            uniq, inv = np.unique(ids, return_inverse=True)
            kextra = np.bincount(inv, weights=np.concatenate([ke[ma], ke[mb]]))
            wmax = ((eng.ksum[uniq] + kextra) / eng.mass_g[uniq]).max()
            summary.k_particle_max = max(summary.k_particle_max, float(wmax))

    # -- boundary wall ----------------------------------------------------------------
    def _walls_near_coasting(self, rest, lo, hi, summary):
        """A coasting lattice (``coasting``) whose box comes within a wall
        bumper's rest length of a wall stops coasting; the others' nearest
        particle to a wall is their box's side."""
        eng = self.eng
        c = eng.coasting
        settled = False
        for i in np.flatnonzero(c.on):
            b_lo, b_hi = c.box(int(i))
            gap = float(min((b_lo - lo).min(), (hi - b_hi).min()))
            if gap < rest:
                c.settle(int(i), near=True)
                settled = True
            else:
                summary.contact_gap = min(summary.contact_gap, gap - rest)
        if settled:
            eng.active_changed()

    def walls(self, summary, colliding_objs, dt=0.0):
        """``bumpers.wall_forces`` on arrays: every particle of a movable
        object against every wall (a crushed lattice or a piece can bring an
        interior particle to a wall first)."""
        eng = self.eng
        w = eng.world
        rest = contact.wall_rest(w.d_t)
        lo, hi = np.asarray(w.lo), np.asarray(w.hi)
        self._walls_near_coasting(rest, lo, hi, summary)
        nodes = eng.active_g
        kc = eng.obj_kc[eng.obj_of[nodes]]
        ke = eng.obj_ke[eng.obj_of[nodes]]
        touching = np.zeros(len(nodes), dtype=bool)
        kept = {}
        friction = w.friction
        slips = {}
        rows = np.zeros(eng.G) if friction else None
        for axis in range(w.dim):
            for side in (0, 1):
                gap = eng.q[axis, nodes] - lo[axis] if side == 0 else hi[axis] - eng.q[axis, nodes]
                past = gap < 0.0
                if past.any():                    # stopped on the plane (``contact.wall_stop``)
                    ids = nodes[past]
                    eng.q[axis, ids] = lo[axis] if side == 0 else hi[axis]
                    eng.qd[axis, ids] = contact.wall_stop_array(eng.qd[axis, ids], side)
                    gap[past] = 0.0
                far = gap >= rest
                if far.any():
                    summary.contact_gap = min(summary.contact_gap, float((gap[far] - rest).min()))
                near = np.nonzero(~far)[0]
                if not len(near):
                    continue
                delta = gap[near] - rest
                ids = nodes[near]
                pids = eng.pid_of[ids]
                dm = np.array([self.wall_state.get((int(i), axis, side), 0.0) for i in pids])
                t, dm, energy = laws.tension_array(delta, dm, kc[near], ke[near], eng.hysteretic)
                if eng.hysteretic:
                    kept.update({(int(i), axis, side): float(x) for i, x in zip(pids, dm)})
                summary.energy += float(energy.sum())
                push = -t / eng.mass_g[ids]
                eng.a[axis, ids] += push if side == 0 else -push
                touching[near] = True
                if friction:
                    tangential.walls(self, ids, axis, side, gap[near], t, kc[near], ke[near], slips, rows, summary, dt)
        self.wall_state = kept
        self.wall_slips = slips
        if touching.any():
            ids = nodes[touching]
            eng.cls[ids] = contact.wall_class_array(eng.cls[ids])
            colliding_objs[eng.obj_of[ids]] = True
            wmax = ((eng.ksum[ids] + contact.wall_stiffness(w.dim, ke[touching])) / eng.mass_g[ids]).max()
            summary.k_particle_max = max(summary.k_particle_max, float(wmax))
        if friction and rows.any():
            held = np.flatnonzero(rows)
            summary.k_particle_max = max(summary.k_particle_max,
                                         float(((eng.ksum[held] + rows[held]) / eng.mass_g[held]).max()))
