"""The numpy engine's friction (thesis ch. 7's future module): the array
twins of ``friction.bumper_hold``, ``wall_hold`` and ``hold``, with the laws of
``friction`` (``slip_array``, ``dashpot_array``, ``fit_weights_array``).
"""

import numpy as np

from ... import friction
from . import layout


def bumpers(field, fld, pr, tn, summary, dt):
    """Stage 6 of ``field.SmoothContacts``: the tangential springs of the
    pressing bumpers (``friction.slip``; the array twin of
    ``friction.bumper_hold``): at each bumper's contact point, A's and B's
    velocities from their linear fits, forces shared by the fits' weights
    into ``eng.a``, the stiffness into ``field.friction_rows``; returns every
    key's new ξ."""
    eng = field.eng
    keys, inv, touch, t, kc, ke = fld.keys, fld.inv, pr.touch, tn.t, tn.kc, tn.ke
    src, oth, d, w, w1, k_src, k_oth, xi = fld.src, fld.oth, fld.d, fld.w, fld.w1, fld.k_src, fld.k_oth, pr.xi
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
    field.friction_rows = np.zeros(eng.G)
    a_group, a_nodes = layout.lattice_neighbours(eng, ga)
    gam = friction.fit_weights_array(eng.q[:, a_nodes], a_group, np.ones(len(a_nodes)), x_c)
    keep = local[ki] >= 0
    c_group, c_nodes, c_w = local[ki[keep]], o_[keep], ww[keep]
    near_of, b_nodes = layout.lattice_neighbours(eng, c_nodes)   # B: the pressed particles and their neighbours
    b_group = c_group[near_of]
    b_w = (c_w / np.bincount(near_of, minlength=len(c_nodes)))[near_of]
    order = np.argsort(b_group, kind="stable")
    b_group, b_nodes, b_w = b_group[order], b_nodes[order], b_w[order]
    beta = friction.fit_weights_array(eng.q[:, b_nodes], b_group, b_w, x_c)
    new_xi = hold(eng, [(a_group, a_nodes, gam, 1.0), (b_group, b_nodes, beta, -1.0)], n, xi[:, idx],
                  kc[idx], ke[idx], mu[idx] * np.abs(t[idx]) * size[idx], summary, field.friction_rows, dt)
    out = np.zeros_like(xi)
    out[:, idx] = new_xi
    return out


def hold(eng, fits, n, xi, kc, ke, cap, summary, rows, dt):
    """The tangential springs at contact points (``friction.slip_array``; the
    array twin of ``friction.hold``): ``fits`` are [(fit index, node, fit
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
    du *= dt
    k_t = friction.FRICTION_STIFFNESS * kc
    c_t = np.where(inv_m > 0.0, friction.dashpot_array(k_t, kc, ke, 1.0 / np.where(inv_m > 0.0, inv_m, 1.0),
                                                      dt), 0.0)
    new_xi, f, energy = friction.slip_array(xi, du, n, k_t, cap, c_t)
    summary.energy += float(energy.sum())
    for (group, nodes, weight, sign), mov in zip(fits, movable):
        group, nodes, weight = group[mov], nodes[mov], weight[mov]
        scale = sign * weight / eng.mass_g[nodes]
        for c in range(dim):
            np.add.at(eng.a[c], nodes, f[c, group] * scale)
        np.add.at(rows, nodes, np.abs(weight) * spread[group] * k_t[group])
    return new_xi


def walls(contacts, ids, axis, side, gap, t, kc, ke, slips, rows, summary, dt):
    """The wall bumpers' tangential springs (``friction.slip``, μ the
    object's; the array twin of ``friction.wall_hold``): at the point of the
    wall each presses, the particle's body's velocity there from its linear
    fit; the stiffness into ``rows``, the new stretches into ``slips``."""
    eng = contacts.eng
    dim = eng.dim
    mu = eng.obj_friction[eng.obj_of[ids]]
    on = mu > 0.0
    if not on.any():
        return
    ids, t, kc, ke, mu, gap = ids[on], t[on], kc[on], ke[on], mu[on], gap[on]
    pids = eng.pid_of[ids]
    keys = [(int(i), axis, side) for i in pids]
    xi = np.array([contacts.wall_slips.get(k, (0.0,) * dim) for k in keys], dtype=np.float64).T.reshape(dim, len(keys))
    n = np.zeros((dim, len(ids)))
    n[axis] = -1.0 if side == 0 else 1.0          # into the wall
    x_c = eng.q[:, ids].copy()
    x_c[axis] += gap * n[axis]
    group, nodes = layout.lattice_neighbours(eng, ids)
    gam = friction.fit_weights_array(eng.q[:, nodes], group, np.ones(len(nodes)), x_c)
    new_xi = hold(eng, [(group, nodes, gam, 1.0)], n, xi, kc, ke, mu * np.abs(t), summary, rows, dt)
    slips.update((k, tuple(float(x) for x in new_xi[:, j])) for j, k in enumerate(keys))
