"""The numpy engine's smoothed bumpers (``contact all``, the default): the
array twin of ``bumpers.solve`` and ``apply``, stage by stage under the same
names (gather, cores, press, tension, rows, friction; each returns a small
record of arrays), with the laws of ``contact``.

Candidates: the particles of each body (a scene object with all its pieces)
inside another body's box grown by two spacings (bodies far apart get no
pair tests), and every particle of a cracked body (it may touch itself).  A
hash of cells of that size finds the pairs within two spacings; pairs of one
body whose spring is there (or never was) are left out of each other's
field.  Each pair then gives up to two directed contributions, one to each
end's bumper in the other's field, keyed (particle id, body):

    key state     keys (K,) int64 pid·B + body, sorted; key_dm (K,) δ_m; key_offset (K,) offset
    core state    core_keys (C,) int64 min(pid)·N + max(pid), sorted; core_dm (C,); core_rest (C,)
    pairs         (a, b, d) nodes and distances of the pairs a bumper pushes through
"""

from typing import NamedTuple

import numpy as np

from ... import contact, laws
from . import friction as tangential
from .cells import binned
from ...classes import RELEASED_OF, colliding, peripheral, COLLIDING, COLLIDING_INTERIOR

EMPTY = (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))


class Field(NamedTuple):
    """Stage 1's record: the directed contributions (pair, src, oth, d and
    their kernel shares w, ds/dr, d²s/dr²) and the bumpers they make (sorted
    keys pid·B + body, each contribution's bumper ``inv``, φ, and per bumper
    its particle, one pressing node, the pressing body's spacing, whether it
    is its own body's field)."""

    pair_id: np.ndarray
    src: np.ndarray
    oth: np.ndarray
    d: np.ndarray
    w: np.ndarray
    w1: np.ndarray
    w2: np.ndarray
    keys: np.ndarray
    inv: np.ndarray
    phi: np.ndarray
    k_src: np.ndarray
    k_oth: np.ndarray
    k_l: np.ndarray
    self_key: np.ndarray


class Cores(NamedTuple):
    """Stage 2's: the core bumpers' tension per pair, their k_extn, which pairs."""

    t: np.ndarray
    ke: np.ndarray
    is_core: np.ndarray


class Press(NamedTuple):
    """Stage 3's: per bumper depth s, offset, compression c, whether it
    touches, and its δ_m and ξ from the last evaluation."""

    s: np.ndarray
    offset: np.ndarray
    c: np.ndarray
    touch: np.ndarray
    dm: np.ndarray
    xi: np.ndarray


class Tension(NamedTuple):
    """Stage 4's: per bumper T, new δ_m and the constants."""

    t: np.ndarray
    dm: np.ndarray
    kc: np.ndarray
    ke: np.ndarray


class SmoothContacts:
    def __init__(self, eng):
        self.eng = eng
        self.keys = np.zeros(0, np.int64)
        self.key_dm = np.zeros(0)
        self.key_offset = np.zeros(0)
        self.key_xi = np.zeros((eng.dim, 0))          # friction: each key's tangential stretch ξ
        self.core_keys = np.zeros(0, np.int64)
        self.core_dm = np.zeros(0)
        self.core_rest = np.zeros(0)
        self.pairs = EMPTY
        self.n_bodies = 1 + max(obj.body for obj in eng.world.objects)
        self.objects_changed()

    def objects_changed(self):
        eng = self.eng
        occupied = eng.obj_of >= 0
        body_of_obj = np.array([o.body for o in eng.objs] or [-1], dtype=np.int64)    # (no object left: none)
        self.body_of = np.where(occupied, body_of_obj[np.maximum(eng.obj_of, 0)], -1)
        self.spacing_of_obj = np.array([o.spacing for o in eng.objs])
        g = np.flatnonzero(occupied)
        order = np.argsort(self.body_of[g], kind="stable")
        self.by_body = g[order]
        b = self.body_of[self.by_body]
        self.starts = np.flatnonzero(np.r_[len(b) > 0, np.diff(b) != 0])     # (no particle left: no body)
        self.bodies = b[self.starts]
        self.in_node_order = bool(np.all(np.diff(self.by_body) > 0))     # (then a subset needs no sort)

    # -- the pairs within two spacings -------------------------------------------
    def _moving(self):
        """(nodes, starts, bodies) of ``by_body`` without the coasting lattices'
        bodies (``coasting``: their particles wait; their boxes stand in)."""
        on = self.eng.coasting.on
        key = on.tobytes()
        if getattr(self, "_moving_key", None) != key or self._moving_of is not self.by_body:
            coasting = self._coasting_bodies()
            keep = ~np.isin(self.body_of[self.by_body], coasting)
            nodes = self.by_body[keep]
            b = self.body_of[nodes]
            starts = np.flatnonzero(np.r_[True, np.diff(b) != 0]) if len(nodes) else np.zeros(0, np.int64)
            self._moving_sets = (nodes, starts, b[starts])
            self._moving_key, self._moving_of = key, self.by_body
        return self._moving_sets

    def _coasting_bodies(self):
        c, eng = self.eng.coasting, self.eng
        return np.array([eng.objs[int(c.slot[i])].body for i in np.flatnonzero(c.on)], np.int64)

    def _settle_near(self, reach):
        """A coasting lattice whose box comes within ``reach`` of another body's
        stops coasting (``coasting``), so the search sees its particles."""
        eng = self.eng
        c = eng.coasting
        if not c.on.any():
            return
        lats = np.flatnonzero(c.on)
        boxes = {int(eng.objs[int(c.slot[i])].body): c.box(i) for i in lats}
        nodes, starts, bodies = self._moving()
        if len(nodes):
            q = [eng.q[k, nodes] for k in range(eng.dim)]
            lo = np.stack([np.minimum.reduceat(x, starts) for x in q], axis=1)
            hi = np.stack([np.maximum.reduceat(x, starts) for x in q], axis=1)
            for b, l, h in zip(bodies.tolist(), lo, hi):
                boxes[b] = (l, h)
        near = set()
        items = list(boxes.items())
        for i, (bi, (li, hi_)) in enumerate(items):
            for bj, (lj, hj) in items[i + 1:]:
                if np.all(li - reach <= hj) and np.all(lj - reach <= hi_):
                    near.update((bi, bj))
        settled = False
        for i in lats:
            if int(eng.objs[int(c.slot[i])].body) in near:
                c.settle(int(i), near=True)
                settled = True
        if settled:
            eng.active_changed()

    def _candidates(self, reach, cracked):
        eng = self.eng
        self._settle_near(reach)
        nodes, starts, bodies = self._moving()
        if not len(nodes):
            return nodes
        ends = np.r_[starts[1:], len(nodes)]
        if eng.compiled_pass is not None:             # the same loops compiled (``compiled.field``)
            is_cracked = np.array([int(b) in cracked for b in bodies], dtype=bool)
            return eng.compiled_pass.candidates(nodes, starts, ends, reach, is_cracked, self.in_node_order)
        q = [eng.q[c, nodes] for c in range(eng.dim)]
        lo = np.stack([np.minimum.reduceat(x, starts) for x in q], axis=1) - reach
        hi = np.stack([np.maximum.reduceat(x, starts) for x in q], axis=1) + reach
        keep = []
        for i, body in enumerate(bodies):
            seg = slice(starts[i], ends[i])
            if int(body) in cracked:
                keep.append(nodes[seg])
                continue
            others = np.all((lo <= hi[i]) & (hi >= lo[i]), axis=1)
            others[i] = False
            inside = np.zeros(ends[i] - starts[i], dtype=bool)
            for j in np.flatnonzero(others):
                box = np.ones_like(inside)
                for c in range(eng.dim):
                    box &= (q[c][seg] >= lo[j, c]) & (q[c][seg] <= hi[j, c])
                inside |= box
            keep.append(nodes[seg][inside])
        return np.sort(np.concatenate(keep)) if keep else nodes[:0]

    def _pairs(self, reach, cracked):
        """Pairs (a, b, d) of nodes closer than ``reach``: of two bodies, or of
        one cracked body and not bonded."""
        eng = self.eng
        cand = self._candidates(reach, cracked)
        if len(cand) < 2:
            return EMPTY
        cells = binned(eng.q, cand, eng.world.lo, reach)
        skey, snode = cells.key, cells.node
        if eng.compiled_pass is not None:             # the same pairs, compiled
            return eng.compiled_pass.neighbours(skey, snode, cells.offsets, reach, self.body_of, cracked,
                                                self.n_bodies, cells.count)   # (the bonded pairs left out as found)
        rep, other = cells.pairs()
        a, b = snode[rep], snode[other]
        keep = a < b
        a, b = a[keep], b[keep]
        ba, bb = self.body_of[a], self.body_of[b]
        same = ba == bb
        if same.any():                               # one object touches itself only once cracked
            one = eng.obj_of[a] == eng.obj_of[b]
            ok = ~(same & one) | np.isin(ba, np.fromiter(cracked, dtype=np.int64, count=len(cracked)))
            a, b, same = a[ok], b[ok], same[ok]
            bonded = np.zeros(len(a), dtype=bool)
            bonded[same] = self._bonded(a[same], b[same])
            a, b = a[~bonded], b[~bonded]
        diff = eng.q[:, b] - eng.q[:, a]
        d2 = np.einsum("ij,ij->j", diff, diff)
        close = d2 < reach * reach
        return a[close], b[close], np.sqrt(d2[close])

    def _bonded(self, a, b):
        """Pairs of one lattice that its own field leaves out of each other's:
        neighbours whose spring is there, or never was one (axial lattices' diagonals)."""
        eng = self.eng
        out = np.zeros(len(a), dtype=bool)
        for lat in eng.lattices:
            inl = (a >= lat.off) & (a < lat.off + lat.size)
            if not inl.any():
                continue
            ia = np.array(np.unravel_index(a[inl] - lat.off, lat.shape))
            ib = np.array(np.unravel_index(b[inl] - lat.off, lat.shape))
            stencil = np.abs(ib - ia).max(axis=0) <= 1
            bonded = stencil.copy()                  # never a spring unless it is one of the lattice's
            flat = b[inl] - a[inl]                   # > 0: a before b
            for d, s in enumerate(lat.shifts):
                hit = stencil & (flat == s)
                if hit.any():
                    bonded[hit] = eng.alive[d][a[inl][hit]]
            out[inl] = bonded
        return out

    # -- the bumpers, stage by stage (``bumpers.py`` names the same stages) ----------
    def evaluate(self, summary, broken, newly_cracked, cracked, dt=0.0):
        """Forces of the smoothed bumpers into ``eng.a``; the classes of the
        particles they push; returns which objects collide."""
        eng = self.eng
        self.friction_rows = None
        released = colliding(eng.cls)
        if released.any():
            for c, to in RELEASED_OF.items():
                eng.cls[eng.cls == c] = to
        pa, pb, pd = self._pairs(contact.SUPPORT * eng.world.d_t, cracked)
        gap = float(self.spacing_of_obj.min())
        colliding_objs = np.zeros(len(eng.objs), dtype=bool)
        if len(pa) == 0:
            self._forget()
            summary.contact_gap = min(summary.contact_gap, gap)
            return colliding_objs
        self._note_closest(pa, pb, pd, summary)
        cores = self._cores(pa, pb, pd, broken, newly_cracked, summary)
        fld = self._gather(pa, pb, pd)
        pr = self._press(fld, broken, newly_cracked)
        if (~pr.touch).any():
            gap = min(gap, float((-pr.c[~pr.touch]).min()))
        summary.contact_gap = min(summary.contact_gap, gap)
        tn = self._tension(fld, pr, summary)
        xi = tangential.bumpers(self, fld, pr, tn, summary, dt) if eng.world.friction else pr.xi
        keep = pr.touch | (pr.offset > 0.0)
        self.keys, self.key_dm = fld.keys[keep], np.where(pr.touch, tn.dm, 0.0)[keep]
        self.key_offset = pr.offset[keep]
        self.key_xi = np.where(pr.touch, xi, 0.0)[:, keep]
        a, b = self._push(pa, pb, pd, fld, pr, tn, cores, summary)
        if len(a):
            nodes = np.unique(np.concatenate([a, b]))
            per = peripheral(eng.cls[nodes])
            eng.cls[nodes] = np.where(per, COLLIDING, COLLIDING_INTERIOR)
            colliding_objs[eng.obj_of[nodes]] = True
            self._rows(nodes, pa, pb, fld, pr, tn, cores, summary)
        return colliding_objs

    def _forget(self):
        """No pair within two spacings: no bumper, core or stretch is kept."""
        dim = self.eng.dim
        self.keys, self.key_dm, self.key_offset = np.zeros(0, np.int64), np.zeros(0), np.zeros(0)
        self.key_xi = np.zeros((dim, 0))
        self.core_keys, self.core_dm, self.core_rest = np.zeros(0, np.int64), np.zeros(0), np.zeros(0)
        self.pairs = EMPTY

    def _note_closest(self, pa, pb, pd, summary):
        """The nearest two particles of different objects, in spacings (the overrun warning)."""
        eng = self.eng
        diffobj = eng.obj_of[pa] != eng.obj_of[pb]
        if diffobj.any():
            ratio = pd[diffobj] / np.minimum(self.spacing_of_obj[eng.obj_of[pa[diffobj]]],
                                             self.spacing_of_obj[eng.obj_of[pb[diffobj]]])
            i = int(np.argmin(ratio))
            summary.closest = (float(ratio[i]), eng.objs[eng.obj_of[pa[diffobj][i]]].name,
                               eng.objs[eng.obj_of[pb[diffobj][i]]].name)

    def _gather(self, pa, pb, pd):
        """Stage 1: the directed contributions (src's bumper in the field of
        oth's body) and the bumpers they make, keyed (particle id, body)."""
        eng = self.eng
        pair_id = np.concatenate([np.arange(len(pa))] * 2)
        src, oth, d = np.concatenate([pa, pb]), np.concatenate([pb, pa]), np.concatenate([pd, pd])
        lo_ = self.spacing_of_obj[eng.obj_of[oth]]
        inside = d < contact.SUPPORT * lo_
        pair_id, src, oth, d, lo_ = (x[inside] for x in (pair_id, src, oth, d, lo_))
        w, w1, w2 = contact.weights_array(d, lo_, eng.dim)
        keys, inv = np.unique(eng.pid_of[src] * self.n_bodies + self.body_of[oth], return_inverse=True)
        first = np.zeros(len(keys), np.int64)
        first[inv[::-1]] = np.arange(len(inv))[::-1]           # a contribution of each key
        return Field(pair_id, src, oth, d, w, w1, w2, keys, inv, np.bincount(inv, weights=w, minlength=len(keys)),
                     src[first], oth[first], lo_[first], self.body_of[src[first]] == self.body_of[oth[first]])

    def _press(self, fld, broken, newly_cracked):
        """Stage 3: each bumper's depth, offset (energy never from nowhere) and compression."""
        eng, dim = self.eng, self.eng.dim
        s = contact.depth(fld.phi, fld.k_l, dim)
        dm, offset, xi = self._state(fld.keys)
        fresh = fld.self_key & np.isin(self.body_of[fld.k_oth], np.fromiter(newly_cracked, np.int64, len(newly_cracked)))
        offset = np.where(fresh, np.maximum(0.0, s), offset)
        if broken:
            n = len(eng.g_of_pid)
            code = np.array([min(x, y) * n + max(x, y) for x, y in broken], dtype=np.int64)
            ps, po = eng.pid_of[fld.src], eng.pid_of[fld.oth]
            lost = np.bincount(fld.inv, weights=fld.w * np.isin(np.minimum(ps, po) * n + np.maximum(ps, po), code),
                               minlength=len(fld.keys))
            jump = fld.self_key & ~fresh & (lost > 0)
            offset[jump] += np.maximum(0.0, s[jump]) - np.maximum(0.0, contact.depth(fld.phi[jump] - lost[jump],
                                                                                      fld.k_l[jump], dim))
        offset = contact.young_offset_array(offset, s)
        c = s - offset
        return Press(s, offset, c, c > 0.0, dm, xi)

    def _tension(self, fld, pr, summary):
        """Stage 4: the pressed bumpers' springs, half the series constants."""
        eng = self.eng
        so, oo = eng.obj_of[fld.k_src], eng.obj_of[fld.k_oth]
        kc, ke = contact.smooth_constants(eng.obj_kc[so], eng.obj_kc[oo], eng.obj_ke[so], eng.obj_ke[oo])
        delta = np.where(pr.touch, -pr.c, 0.0)
        t, dm, energy = laws.tension_array(delta, np.where(pr.touch, pr.dm, 0.0), kc, ke, eng.hysteretic)
        summary.energy += float(energy[pr.touch].sum())
        return Tension(t, dm, kc, ke)

    def _push(self, pa, pb, pd, fld, pr, tn, cores, summary):
        """(5.4): each pair's tension, its bumpers' shares and its core's, on both ends."""
        live = pr.touch[fld.inv]
        t_pair = np.bincount(fld.pair_id[live], weights=contact.pair_tension(tn.t[fld.inv][live], fld.w1[live]),
                             minlength=len(pa)).astype(float)
        t_pair += cores.t
        pushed = cores.is_core.copy()
        pushed[fld.pair_id[live]] = True
        a, b, dd, tp = pa[pushed], pb[pushed], pd[pushed], t_pair[pushed]
        self.pairs = (a, b, dd)
        self.eng.push_pairs(a, b, dd, tp)
        if len(a):
            summary.bumpers += len(a)
            summary.d_min = min(summary.d_min, float(dd.min()))
        return a, b

    def _rows(self, nodes, pa, pb, fld, pr, tn, cores, summary):
        """Stage 5: the stable timestep's bound (Gershgorin): each bumper's row,
        its contributors', the cores' and friction's."""
        eng = self.eng
        live = pr.touch[fld.inv]
        g1 = np.bincount(fld.inv[live], weights=fld.w1[live], minlength=len(fld.keys))
        g2 = np.bincount(fld.inv[live], weights=fld.w2[live], minlength=len(fld.keys))
        rows = np.zeros(eng.G)
        np.add.at(rows, fld.k_src[pr.touch], contact.stiffness_bound(tn.ke, tn.t, g1, g2)[pr.touch])
        ki = fld.inv[live]
        np.add.at(rows, fld.oth[live], contact.contributor_bound(tn.ke[ki], tn.t[ki], g1[ki], fld.w1[live], fld.w2[live]))
        if self.friction_rows is not None:
            rows += self.friction_rows
        np.add.at(rows, pa[cores.is_core], cores.ke)
        np.add.at(rows, pb[cores.is_core], cores.ke)
        if self.friction_rows is not None:           # the fits' particles feel friction too
            nodes = np.union1d(nodes, np.flatnonzero(self.friction_rows))
        movable = nodes[~eng.obj_fixed[eng.obj_of[nodes]]]
        if len(movable):
            wmax = ((eng.ksum[movable] + rows[movable]) / eng.mass_g[movable]).max()
            summary.k_particle_max = max(summary.k_particle_max, float(wmax))

    def _cores(self, pa, pb, pd, broken, newly_cracked, summary):
        """Stage 2: the core bumpers of pairs closer than ``contact.CORE``·l:
        their tensions (per pair), k_extn and which pairs they are."""
        eng = self.eng
        sa, sb = eng.obj_of[pa], eng.obj_of[pb]
        core = contact.CORE * np.minimum(self.spacing_of_obj[sa], self.spacing_of_obj[sb])
        is_core = pd < core
        t_core = np.zeros(len(pa))
        if not is_core.any():
            self.core_keys, self.core_dm, self.core_rest = np.zeros(0, np.int64), np.zeros(0), np.zeros(0)
            return Cores(t_core, np.zeros(0), is_core)
        a, b, d, c = pa[is_core], pb[is_core], pd[is_core], core[is_core]
        n = len(eng.g_of_pid)
        ia, ib = eng.pid_of[a], eng.pid_of[b]
        codes = np.minimum(ia, ib) * n + np.maximum(ia, ib)
        dm, rest = np.zeros(len(a)), c.copy()
        if len(self.core_keys):
            pos = np.minimum(np.searchsorted(self.core_keys, codes), len(self.core_keys) - 1)
            hit = self.core_keys[pos] == codes
            dm[hit], rest[hit] = self.core_dm[pos[hit]], self.core_rest[pos[hit]]
        young = np.zeros(len(a), dtype=bool)
        if broken:
            young |= np.isin(codes, np.array([min(x, y) * n + max(x, y) for x, y in broken], dtype=np.int64))
        if newly_cracked:
            body = self.body_of[a]
            young |= (body == self.body_of[b]) & np.isin(body, np.fromiter(newly_cracked, np.int64, len(newly_cracked)))
        rest[young] = np.minimum(rest[young], d[young])          # free to touch while this close: young
        rest = contact.young_rest_array(rest, d, c)
        sa, sb = sa[is_core], sb[is_core]
        kc = laws.series(eng.obj_kc[sa], eng.obj_kc[sb])
        ke = laws.series(eng.obj_ke[sa], eng.obj_ke[sb])
        t, dm, energy = laws.tension_array(d - rest, dm, kc, ke, eng.hysteretic)
        summary.energy += float(energy.sum())
        t_core[is_core] = t
        order = np.argsort(codes)
        self.core_keys, self.core_dm, self.core_rest = codes[order], dm[order], rest[order]
        return Cores(t_core, ke, is_core)

    def _state(self, keys):
        dm, offset, xi = np.zeros(len(keys)), np.zeros(len(keys)), np.zeros((self.eng.dim, len(keys)))
        if len(self.keys):
            pos = np.minimum(np.searchsorted(self.keys, keys), len(self.keys) - 1)
            hit = self.keys[pos] == keys
            dm[hit] = self.key_dm[pos[hit]]
            offset[hit] = self.key_offset[pos[hit]]
            xi[:, hit] = self.key_xi[:, pos[hit]]
        return dm, offset, xi
