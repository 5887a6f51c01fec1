"""The numpy engine's smoothed bumpers (``contact all``, the default): the
array twin of ``forces.smooth_bumper_forces``, with the laws of ``contact``.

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

import numpy as np

from ... import contact, laws
from . import layout
from ...classes import RELEASED_OF, colliding, peripheral, COLLIDING, COLLIDING_INTERIOR

EMPTY = (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))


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
        body_of_obj = np.array([o.body for o in eng.objs], dtype=np.int64)
        self.body_of = np.where(occupied, body_of_obj[np.maximum(eng.obj_of, 0)], -1)
        self.spacing_of_obj = np.array([o.spacing for o in eng.objs])
        g = np.flatnonzero(occupied)
        order = np.argsort(self.body_of[g], kind="stable")
        self.by_body = g[order]
        b = self.body_of[self.by_body]
        self.starts = np.flatnonzero(np.r_[True, np.diff(b) != 0])
        self.bodies = b[self.starts]

    # -- the pairs within two spacings -------------------------------------------
    def _candidates(self, reach, cracked):
        eng = self.eng
        nodes, starts, bodies = self.by_body, self.starts, self.bodies
        ends = np.r_[starts[1:], len(nodes)]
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
        dim = eng.dim
        cells = np.floor((eng.q[:, cand].T - np.asarray(eng.world.lo)) / reach).astype(np.int64)
        cells -= cells.min(axis=0)
        span = cells.max(axis=0) + 3
        strides = np.cumprod(np.concatenate(([1], span[:-1])))
        key = (cells + 1) @ strides
        order = np.argsort(key, kind="stable")
        skey, snode = key[order], cand[order]
        offsets = np.array(np.meshgrid(*[(-1, 0, 1)] * dim, indexing="ij")).reshape(dim, -1).T @ strides
        target = (skey[:, None] + offsets[None, :]).ravel()
        lo = np.searchsorted(skey, target, side="left")
        count = np.searchsorted(skey, target, side="right") - lo
        rep = np.repeat(np.repeat(np.arange(len(skey)), len(offsets)), count)
        within = np.arange(len(rep)) - np.repeat(np.cumsum(count) - count, count)
        other = np.repeat(lo, count) + within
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

    # -- the bumpers --------------------------------------------------------------
    def evaluate(self, summary, broken, newly_cracked, cracked):
        """Forces of the smoothed bumpers into ``eng.a``; the classes of the
        particles they push; returns the pairs and the colliding objects."""
        eng = self.eng
        dim, NB = eng.dim, self.n_bodies
        self.friction_rows = None
        released = colliding(eng.cls)
        if released.any():
            for c, to in RELEASED_OF.items():
                eng.cls[eng.cls == c] = to
        reach = contact.SUPPORT * eng.world.d_t
        pa, pb, pd = self._pairs(reach, cracked)
        gap = float(self.spacing_of_obj.min())
        colliding_objs = np.zeros(len(eng.objs), dtype=bool)
        if len(pa):
            diffobj = eng.obj_of[pa] != eng.obj_of[pb]
            if diffobj.any():
                ratio = pd[diffobj] / np.minimum(self.spacing_of_obj[eng.obj_of[pa[diffobj]]],
                                                 self.spacing_of_obj[eng.obj_of[pb[diffobj]]])
                i = int(np.argmin(ratio))
                summary.closest = (float(ratio[i]), eng.objs[eng.obj_of[pa[diffobj][i]]].name,
                                   eng.objs[eng.obj_of[pb[diffobj][i]]].name)
        if len(pa) == 0:
            self.keys, self.key_dm, self.key_offset = np.zeros(0, np.int64), np.zeros(0), np.zeros(0)
            self.key_xi = np.zeros((dim, 0))
            self.core_keys, self.core_dm, self.core_rest = np.zeros(0, np.int64), np.zeros(0), np.zeros(0)
            self.pairs = EMPTY
            summary.contact_gap = min(summary.contact_gap, gap)
            return colliding_objs
        t_core, core_ke, is_core = self._cores(pa, pb, pd, broken, newly_cracked, summary)
        # directed contributions: src's bumper in the field of oth's body
        pair_id = np.concatenate([np.arange(len(pa))] * 2)
        src, oth, d = np.concatenate([pa, pb]), np.concatenate([pb, pa]), np.concatenate([pd, pd])
        lo_ = self.spacing_of_obj[eng.obj_of[oth]]
        inside = d < contact.SUPPORT * lo_
        pair_id, src, oth, d, lo_ = (x[inside] for x in (pair_id, src, oth, d, lo_))
        w, w1, w2 = contact.weights_array(d, lo_, dim)
        body_src, body_oth = self.body_of[src], self.body_of[oth]
        key_all = eng.pid_of[src] * NB + body_oth
        keys, inv = np.unique(key_all, return_inverse=True)
        phi = np.bincount(inv, weights=w, minlength=len(keys))
        first = np.zeros(len(keys), np.int64)
        first[inv[::-1]] = np.arange(len(inv))[::-1]           # a contribution of each key
        k_src, k_oth = src[first], oth[first]
        k_l = lo_[first]
        s = contact.depth(phi, k_l, dim)
        dm, offset, xi = self._state(keys)
        self_key = body_src[first] == body_oth[first]
        fresh = self_key & np.isin(body_oth[first], np.fromiter(newly_cracked, np.int64, len(newly_cracked)))
        offset = np.where(fresh, np.maximum(0.0, s), offset)
        if broken:
            code = np.array([min(x, y) * len(eng.g_of_pid) + max(x, y) for x, y in broken], dtype=np.int64)
            ps, po = eng.pid_of[src], eng.pid_of[oth]
            lost = np.bincount(inv, weights=w * np.isin(np.minimum(ps, po) * len(eng.g_of_pid) + np.maximum(ps, po), code),
                               minlength=len(keys))
            jump = self_key & ~fresh & (lost > 0)
            offset[jump] += np.maximum(0.0, s[jump]) - np.maximum(0.0, contact.depth(phi[jump] - lost[jump], k_l[jump], dim))
        offset = contact.young_offset_array(offset, s)
        c = s - offset
        touch = c > 0.0
        if (~touch).any():
            gap = min(gap, float((-c[~touch]).min()))
        summary.contact_gap = min(summary.contact_gap, gap)
        so, oo = eng.obj_of[k_src], eng.obj_of[k_oth]
        kc = 0.5 * laws.series(eng.obj_kc[so], eng.obj_kc[oo])
        ke = 0.5 * laws.series(eng.obj_ke[so], eng.obj_ke[oo])
        delta = np.where(touch, -c, 0.0)
        if eng.hysteretic:
            t, dm, energy = laws.tension_hysteretic_array(delta, np.where(touch, dm, 0.0), kc, ke)
        else:
            t, energy = laws.tension_thesis_array(delta, kc, ke)
        summary.energy += float(energy[touch].sum())
        keep = touch | (offset > 0.0)
        if eng.world.friction:
            xi = self._friction(keys, inv, touch, t, kc, ke, phi, src, oth, d, w, w1, k_src, k_oth, xi, summary)
        self.keys, self.key_dm = keys[keep], np.where(touch, dm, 0.0)[keep]
        self.key_offset = offset[keep]
        self.key_xi = np.where(touch, xi, 0.0)[:, keep]
        # pair tensions, forces (5.4)
        live = touch[inv]
        t_pair = np.bincount(pair_id[live], weights=contact.pair_tension(t[inv][live], w1[live]), minlength=len(pa)).astype(float)
        t_pair += t_core
        pushed = is_core.copy()
        pushed[pair_id[live]] = True
        a, b, dd, tp = pa[pushed], pb[pushed], pd[pushed], t_pair[pushed]
        self.pairs = (a, b, dd)
        eng.push_pairs(a, b, dd, tp)
        if len(a):
            summary.bumpers += len(a)
            summary.d_min = min(summary.d_min, float(dd.min()))
            nodes = np.unique(np.concatenate([a, b]))
            per = peripheral(eng.cls[nodes])
            eng.cls[nodes] = np.where(per, COLLIDING, COLLIDING_INTERIOR)
            colliding_objs[eng.obj_of[nodes]] = True
            # the stable timestep's bound (Gershgorin): each bumper's row and its contributors'
            g1 = np.bincount(inv[live], weights=w1[live], minlength=len(keys))
            g2 = np.bincount(inv[live], weights=w2[live], minlength=len(keys))
            rows = np.zeros(eng.G)
            np.add.at(rows, k_src[touch], contact.stiffness_bound(ke, t, g1, g2)[touch])
            ki = inv[live]
            np.add.at(rows, oth[live], 2.0 * ke[ki] * g1[ki] * w1[live] + np.abs(t[ki]) * w2[live])
            if self.friction_rows is not None:
                rows += self.friction_rows
            np.add.at(rows, pa[is_core], core_ke)
            np.add.at(rows, pb[is_core], core_ke)
            if self.friction_rows is not None:           # the fits' particles feel friction too
                nodes = np.union1d(nodes, np.flatnonzero(self.friction_rows))
            movable = nodes[~eng.obj_fixed[eng.obj_of[nodes]]]
            if len(movable):
                wmax = ((eng.ksum[movable] + rows[movable]) / eng.mass_g[movable]).max()
                summary.k_particle_max = max(summary.k_particle_max, float(wmax))
        return colliding_objs

    def _cores(self, pa, pb, pd, broken, newly_cracked, summary):
        """The core bumpers of pairs closer than ``contact.CORE``·l: their
        tensions (per pair), k_extn and which pairs they are."""
        eng = self.eng
        sa, sb = eng.obj_of[pa], eng.obj_of[pb]
        core = contact.CORE * np.minimum(self.spacing_of_obj[sa], self.spacing_of_obj[sb])
        is_core = pd < core
        t_core = np.zeros(len(pa))
        if not is_core.any():
            self.core_keys, self.core_dm, self.core_rest = np.zeros(0, np.int64), np.zeros(0), np.zeros(0)
            return t_core, np.zeros(0), is_core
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
        if eng.hysteretic:
            t, dm, energy = laws.tension_hysteretic_array(d - rest, dm, kc, ke)
        else:
            t, energy = laws.tension_thesis_array(d - rest, kc, ke)
        summary.energy += float(energy.sum())
        t_core[is_core] = t
        order = np.argsort(codes)
        self.core_keys, self.core_dm, self.core_rest = codes[order], dm[order], rest[order]
        return t_core, ke, is_core

    def _state(self, keys):
        dm, offset, xi = np.zeros(len(keys)), np.zeros(len(keys)), np.zeros((self.eng.dim, len(keys)))
        if len(self.keys):
            pos = np.minimum(np.searchsorted(self.keys, keys), len(self.keys) - 1)
            hit = self.keys[pos] == keys
            dm[hit] = self.key_dm[pos[hit]]
            offset[hit] = self.key_offset[pos[hit]]
            xi[:, hit] = self.key_xi[:, pos[hit]]
        return dm, offset, xi

    def _friction(self, keys, inv, touch, t, kc, ke, phi, src, oth, d, w, w1, k_src, k_oth, xi, summary):
        """The tangential springs of the pressing bumpers (``contact.slip``;
        the array twin of ``forces._friction``): at each bumper's contact
        point, A's and B's velocities from their linear fits, forces shared by
        the fits' weights into ``eng.a``, the stiffness into
        ``self.friction_rows``; returns every key's new ξ."""
        eng = self.eng
        dim = eng.dim
        so = eng.obj_of[k_src]
        mu = np.minimum(eng.obj_friction[so], eng.obj_friction[eng.obj_of[k_oth]])
        act = touch & (mu > 0.0)
        if not act.any():
            return np.zeros_like(xi)
        live = act[inv]
        ki, s_, o_, dd, ww, ww1 = inv[live], src[live], oth[live], d[live], w[live], w1[live]
        K = len(keys)
        along = np.where(dd > 0.0, ww1 / np.where(dd > 0.0, dd, 1.0), 0.0)
        grad = np.stack([np.bincount(ki, weights=along * (eng.q[c, o_] - eng.q[c, s_]), minlength=K)
                         for c in range(dim)])
        size = np.sqrt((grad * grad).sum(axis=0))
        act &= size > 0.0
        idx = np.flatnonzero(act)
        if not len(idx):
            return np.zeros_like(xi)
        local = np.full(K, -1, np.int64)
        local[idx] = np.arange(len(idx))
        n = grad[:, idx] / size[idx]
        ga = k_src[idx]
        x_c = eng.q[:, ga] + 0.5 * eng.obj_spacing[so[idx]] * n
        # A: the particle and its lattice neighbours; B: the particles it presses
        self.friction_rows = np.zeros(eng.G)
        a_group, a_nodes = layout.lattice_neighbours(eng, ga)
        gam = contact.fit_weights_array(eng.q[:, a_nodes], a_group, np.ones(len(a_nodes)), x_c)
        keep = local[ki] >= 0
        c_group, c_nodes, c_w = local[ki[keep]], o_[keep], ww[keep]
        near_of, b_nodes = layout.lattice_neighbours(eng, c_nodes)   # B: the pressed particles and their neighbours
        b_group = c_group[near_of]
        b_w = (c_w / np.bincount(near_of, minlength=len(c_nodes)))[near_of]
        order = np.argsort(b_group, kind="stable")
        b_group, b_nodes, b_w = b_group[order], b_nodes[order], b_w[order]
        beta = contact.fit_weights_array(eng.q[:, b_nodes], b_group, b_w, x_c)
        new_xi = hold(eng, [(a_group, a_nodes, gam, 1.0), (b_group, b_nodes, beta, -1.0)], n, xi[:, idx],
                      kc[idx], ke[idx], mu[idx] * np.abs(t[idx]) * size[idx], summary, self.friction_rows)
        out = np.zeros_like(xi)
        out[:, idx] = new_xi
        return out


def hold(eng, fits, n, xi, kc, ke, cap, summary, rows):
    """The tangential springs at contact points (``contact.slip_array``; the
    array twin of ``forces._hold``): ``fits`` are [(fit index, node, fit
    weight γ, sign)], sign +1 for the bumper particle's body and −1 for the
    body it presses; the relative displacements are Σ sign·Σγ·v times t, the
    effective masses 1/Σγ²/m over movable particles; f (times the sign) is
    shared by the weights into ``eng.a``, the stiffness into ``rows``.
    Returns the new stretches ξ."""
    dim, m = eng.dim, xi.shape[1]
    du = np.zeros((dim, m))
    inv_m, spread = np.zeros(m), np.zeros(m)
    movable = []
    for group, nodes, weight, sign in fits:
        mov = ~eng.obj_fixed[eng.obj_of[nodes]]
        movable.append(mov)
        for c in range(dim):
            du[c] += np.bincount(group, weights=sign * weight * eng.qd[c, nodes], minlength=m)
        inv_m += np.bincount(group, weights=np.where(mov, weight * weight / eng.mass_g[nodes], 0.0), minlength=m)
        spread += np.bincount(group, weights=np.abs(weight), minlength=m)
    du *= eng.dt_now
    k_t = contact.FRICTION_STIFFNESS * kc
    c_t = np.where(inv_m > 0.0, contact.dashpot_array(k_t, kc, ke, 1.0 / np.where(inv_m > 0.0, inv_m, 1.0),
                                                      eng.dt_now), 0.0)
    new_xi, f, energy = contact.slip_array(xi, du, n, k_t, cap, c_t)
    summary.energy += float(energy.sum())
    for (group, nodes, weight, sign), mov in zip(fits, movable):
        group, nodes, weight = group[mov], nodes[mov], weight[mov]
        scale = sign * weight / eng.mass_g[nodes]
        for c in range(dim):
            np.add.at(eng.a[c], nodes, f[c, group] * scale)
        np.add.at(rows, nodes, np.abs(weight) * spread[group] * k_t[group])
    return new_xi
