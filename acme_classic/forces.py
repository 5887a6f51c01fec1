"""Chapter 5, "Computing Forces": bumper springs and internal springs, walked
over the linked lists (the laws themselves are in ``laws``).

* (5.2) two bumper springs in series: k_new = k_A·k_B/(k_A + k_B), for
  k_comp and for k_extn alike (``laws.series``).
* (5.3) |f_ab| = k_new·(d_t − d) while d < d_t, f_ba = −f_ab.
* (5.7) |f_i| = k·(l_i − d_i) along the line to neighbour i; (5.8)
  a = Σ f_i / m.
* (5.4) a_a ← a_a + f_ab/m_a: every acceleration is found before any
  position or velocity changes (the engines' update comes after).

Only affected particles (colliding, affected peripheral, affected interior)
get internal forces: the springs with at least one affected end are found,
each once, from one end.  A spring between an affected and an unaffected
particle is at rest (both ends have moved rigidly so far), up to rounding;
its force, that rounding, still goes to both ends (f_ba = −f_ab), so
momentum is conserved to summation rounding, not to stiffness × rounding.

Deviation: ``boundary wall`` (an extension) gives every peripheral particle a
bumper spring against each wall of the box: rest length d_t/2 (one bumper
spring, where two objects meet with two), the object's k.

Deviation (``contact all``, the default): ``smooth_bumper_forces`` replaces
(5.3)'s point bumpers by bumpers pressed by the other body's smoothed surface
(the laws and why: ``contact``).

Extension (thesis ch. 7, future directions): friction.  Where an object has
``friction`` μ > 0, each pressing smoothed bumper and wall bumper keeps a
tangential spring at its contact point (``_friction``, ``_wall_friction``;
the laws ``contact.slip`` and ``contact.fit_weights``).
"""

import math

from . import contact, laws
from .classes import COLLIDING, affected


class ForceSummary:
    """What one force evaluation saw, for the timestep (ch. 4) and the stats.
    Both engines fill one."""

    __slots__ = ("d_min", "d_max", "energy", "k_particle_max", "bumpers", "contact_gap", "closest")

    def __init__(self):
        self.contact_gap = math.inf  # how far the nearest new contact is from starting
        self.d_min = math.inf       # over axial springs evaluated and collision pairs
        self.d_max = 0.0            # over axial springs evaluated
        self.energy = 0.0           # elastic energy, springs and bumpers
        self.k_particle_max = 0.0   # max over particles of Σ k / m (bumpers included)
        self.bumpers = 0
        self.closest = None         # (d / l, name, name): the nearest two particles of different objects

    def to_json(self):
        return {k: getattr(self, k) for k in self.__slots__}

    @classmethod
    def from_json(cls, d):
        summary = cls()
        for k, v in d.items():
            setattr(summary, k, tuple(v) if k == "closest" and v is not None else v)
        return summary


def bumper_constants(mat_a, mat_b):
    """(5.2): (k_comp, k_extn) of two objects' bumper springs in series."""
    return (laws.series(mat_a.bumper_comp, mat_b.bumper_comp),
            laws.series(mat_a.bumper_extn, mat_b.bumper_extn))


def push(a, b, d, t):
    """(5.4) a pair's force T along the line, on both ends: f_ab = T·(x_b − x_a)/d
    (T < 0 pushes), f_ba = −f_ab; fixed objects do not move."""
    scale = t / d
    pa, pb = a.pos, b.pos
    if not a.obj.fixed:
        inv = scale / a.mass
        acc = a.acc
        for i in range(len(pa)):
            acc[i] += inv * (pb[i] - pa[i])
    if not b.obj.fixed:
        inv = scale / b.mass
        acc = b.acc
        for i in range(len(pa)):
            acc[i] -= inv * (pb[i] - pa[i])


def _note_closest(summary, a, b, d):
    if a.obj.id != b.obj.id:
        ratio = d / min(a.obj.spacing, b.obj.spacing)
        if summary.closest is None or ratio < summary.closest[0]:
            summary.closest = (ratio, a.obj.name, b.obj.name)


def _stiffer(summary, extra):
    for p, k in extra.items():
        w = (p.k_sum + k) / p.mass
        if w > summary.k_particle_max:
            summary.k_particle_max = w


def bumper_forces(collisions, d_t, hysteretic, state, young, summary):
    """(5.2)-(5.4) on every pair of every collision pair list.

    ``state`` maps (id_a, id_b) to the bumper spring's δ_m; pairs that are no
    longer in contact are dropped from it (their springs have unloaded).
    ``young`` maps (id_a, id_b) to the rest length r < d_t of a bumper whose
    pair became free to touch while closer than d_t (``contact.young_rest``);
    it is dropped at d_t.
    """
    kept = {}
    k_of = {}
    young_seen = {}
    for el in collisions:
        kc, ke = bumper_constants(el.obj_a.material, el.obj_b.material)
        for a, b, d in el.pairs:
            summary.bumpers += 1
            if d < summary.d_min:
                summary.d_min = d
            _note_closest(summary, a, b, d)
            if d == 0.0:
                continue                      # coincident: no direction to push
            key = (a.id, b.id) if a.id < b.id else (b.id, a.id)
            rest = d_t
            if key in young:
                rest = young_seen[key] = contact.young_rest(young[key], d, d_t)
            t, dm, energy = laws.tension(d - rest, state.get(key, 0.0), kc, ke, hysteretic)   # (5.3)
            if hysteretic:
                kept[key] = dm
            summary.energy += energy
            push(a, b, d, t)
            for p in (a, b):
                if not p.obj.fixed:
                    k_of[p] = k_of.get(p, 0.0) + ke
    _stiffer(summary, k_of)
    state.clear()
    state.update(kept)
    young.clear()               # a young pair not in the lists has been d_t apart: grown up
    young.update((key, r) for key, r in young_seen.items() if r < d_t)


def bonded(a, b, slot_of):
    """Two particles of one body that its own field leaves out of each
    other's: lattice neighbours whose spring is there, or never was one
    (the diagonals of an axial lattice)."""
    off = tuple(j - i for i, j in zip(a.index, b.index))
    if max(abs(o) for o in off) > 1:
        return False
    slot = slot_of.get(off)
    return slot is None or a.springs[slot] is not None


def smooth_bumper_forces(pairs, world, keys, cores, events, cracked, hysteretic, summary, slips=None, dt=0.0):
    """``contact all``: the smoothed bumpers of every particle near another
    body (or its own, cracked), from the ``pairs`` (a, b, d) closer than two
    spacings (``voxels.find_pairs``), and the core bumpers of pairs closer
    than ``contact.CORE``·l.  ``keys`` maps (particle id, body) to (δ_m,
    offset), ``cores`` (id, id) to (δ_m, rest); both are updated.  Where
    friction acts (``world.friction``), ``slips`` maps (particle id, body) to
    the bumper's tangential stretch ξ (``contact.slip``) and is updated; ``dt``
    is the interval's t.  Returns the collision pair lists as
    {(object id, object id): [a, b, [(a, b, d)]]}.
    """
    dim = world.dim
    broken, newly_cracked = events
    slot_of = {off: d for d, off in enumerate(world.objects.head.directions)}
    field = {}                                   # (pid, body) -> [φ, particle, body's object, [(q, d, w1, w2)]]
    tension = {}                                 # (id, id) -> [a, b, d, pair tension]
    extra = {}
    freed = {tuple(sorted(pair)) for pair in broken}
    kept_cores = {}
    for a, b, d in pairs:
        if a.obj.body == b.obj.body and bonded(a, b, slot_of):
            continue
        _note_closest(summary, a, b, d)
        core = contact.CORE * min(a.obj.spacing, b.obj.spacing)
        if d < core:                             # the core bumper: two particles never meet
            key = (a.id, b.id) if a.id < b.id else (b.id, a.id)
            dm, rest = cores.get(key, (0.0, core))
            if key in freed or (a.obj.body == b.obj.body and a.obj.body in newly_cracked):
                rest = min(rest, d)              # free to touch while already this close: young
            rest = contact.young_rest(rest, d, core)
            kc, ke = bumper_constants(a.obj.material, b.obj.material)
            t, dm, energy = laws.tension(d - rest, dm, kc, ke, hysteretic)
            summary.energy += energy
            kept_cores[key] = (dm, rest)
            pair = (a, b) if (a.obj.id, a.id) < (b.obj.id, b.id) else (b, a)
            tension.setdefault((pair[0].id, pair[1].id), [pair[0], pair[1], d, 0.0])[3] += t
            for p in (a, b):
                if not p.obj.fixed:
                    extra[p] = extra.get(p, 0.0) + ke
        for p, q in ((a, b), (b, a)):
            lq = q.obj.spacing
            if d >= contact.SUPPORT * lq:
                continue
            w, w1, w2 = contact.weights(d, lq, dim)
            entry = field.setdefault((p.id, q.obj.body), [0.0, p, q.obj, []])
            entry[0] += w
            entry[3].append((q, d, w1, w2, w))
    cores.clear()                                # a core pair not seen is CORE·l apart: unloaded, grown up
    cores.update(kept_cores)
    partners = {}                                # a broken spring's ends: each adds to the other's field
    for ia, ib in broken:
        partners.setdefault(ia, set()).add(ib)
        partners.setdefault(ib, set()).add(ia)
    gap = min(obj.spacing for obj in world.objects)
    friction = world.friction
    kept_slips = {}
    for key, (phi, p, body_obj, contrib) in field.items():
        lb = body_obj.spacing
        s = contact.depth(phi, lb, dim)
        dm, offset = keys.get(key, (0.0, 0.0))
        if key[1] == p.obj.body and key[1] in newly_cracked:
            offset = max(0.0, s)                 # the body's own field appears: absorb it
        elif key[1] == p.obj.body and p.id in partners:
            lost = sum(contact.weights(dd, lb, dim)[0] for q, dd, _, _, _ in contrib if q.id in partners[p.id])
            offset += max(0.0, s) - max(0.0, contact.depth(phi - lost, lb, dim))
        offset = contact.young_offset(offset, s)
        c = s - offset
        if c <= 0.0:
            gap = min(gap, -c)
            if offset > 0.0:
                keys[key] = (0.0, offset)
            else:
                keys.pop(key, None)
            continue
        kc, ke = bumper_constants(p.obj.material, body_obj.material)
        kc, ke = 0.5 * kc, 0.5 * ke
        t, dm, energy = laws.tension(-c, dm, kc, ke, hysteretic)
        summary.energy += energy
        keys[key] = (dm, offset)
        g1 = sum(w1 for _, _, w1, _, _ in contrib)
        g2 = sum(w2 for _, _, _, w2, _ in contrib)
        if not p.obj.fixed:
            extra[p] = extra.get(p, 0.0) + contact.stiffness_bound(ke, t, g1, g2)
        mu = min(p.obj.friction, body_obj.friction) if friction else 0.0
        if mu > 0.0:
            kept_slips[key] = _friction(p, contrib, t, mu, kc, ke, slips.get(key), dt, summary, extra)
        for q, dd, w1, w2, _ in contrib:
            pair = (p, q) if (p.obj.id, p.id) < (q.obj.id, q.id) else (q, p)
            entry = tension.setdefault((pair[0].id, pair[1].id), [pair[0], pair[1], dd, 0.0])
            entry[3] += contact.pair_tension(t, w1)
            if not q.obj.fixed:
                extra[q] = extra.get(q, 0.0) + 2.0 * ke * g1 * w1 + abs(t) * w2
    summary.contact_gap = min(summary.contact_gap, gap)
    if slips is not None:
        slips.clear()                            # a bumper no longer pressing holds nothing
        slips.update(kept_slips)
    elements = {}
    for a, b, d, t in tension.values():
        summary.bumpers += 1
        if d < summary.d_min:
            summary.d_min = d
        if t != 0.0 and d != 0.0:
            push(a, b, d, t)
        el = elements.setdefault((a.obj.id, b.obj.id), [a.obj, b.obj, []])
        el[2].append((a, b, d))
    _stiffer(summary, extra)
    return elements


def _near(p):
    """p and its lattice neighbours whose springs are still there."""
    return [p] + [q for q, s in zip(p.neighbours, p.springs) if q is not None and s is not None]


def _lattice_fit(p, x_c):
    """The particles of p's own body that carry its motion to x_c (``_near``),
    with their ``contact.fit_weights``."""
    near = _near(p)
    return near, contact.fit_weights([q.pos for q in near], [1.0] * len(near), x_c)


def _hold(fits, n, xi, dt, kc, ke, cap, summary, extra):
    """The tangential spring at a contact point (``contact.slip``): ``fits``
    are [(particles, fit weights γ, sign)], sign +1 for the body the bumper's
    particle belongs to and −1 for the one it presses (absent for a wall);
    the relative displacement is Σ sign·Σγ·v times t, the contact point's
    effective mass 1/Σγ²/m over movable particles, and f (times the sign)
    is shared by the weights.  Returns the new stretch ξ."""
    dim = len(n)
    du = [0.0] * dim
    inv_m = 0.0                                  # 1 / the contact point's effective mass
    spread = 0.0                                 # Σ|γ|: the Gershgorin row of the combination
    for near, gammas, sign in fits:
        for q, g in zip(near, gammas):
            for c in range(dim):
                du[c] += sign * g * q.vel[c]
            if not q.obj.fixed:
                inv_m += g * g / q.mass
            spread += abs(g)
    du = [x * dt for x in du]
    k_t = contact.FRICTION_STIFFNESS * kc
    c_t = contact.dashpot(k_t, kc, ke, 1.0 / inv_m, dt) if inv_m > 0.0 else 0.0
    xi, f, energy = contact.slip(xi if xi is not None else [0.0] * dim, du, n, k_t, cap, c_t)
    summary.energy += energy
    for near, gammas, sign in fits:
        for q, g in zip(near, gammas):
            if not q.obj.fixed:
                inv = sign * g / q.mass
                for c in range(dim):
                    q.acc[c] += f[c] * inv
                extra[q] = extra.get(q, 0.0) + abs(g) * spread * k_t
    return xi


def _friction(p, contrib, t, mu, kc, ke, xi, dt, summary, extra):
    """A smoothed bumper's tangential spring (``_hold``) at the contact point
    x_c = x_p + (l/2)·n, n along Σ (ds/dr)_b·(x_b − x_p)/d (into B), the
    normal force |T|·|that|; A's and B's velocities there from their linear
    fits (``contact.fit_weights``): A's over p and its lattice neighbours, B's
    over the particles p presses and theirs.  Returns the new stretch ξ."""
    dim = len(p.pos)
    grad = [0.0] * dim
    for q, dd, w1, _, _ in contrib:
        if dd > 0.0:
            for c in range(dim):
                grad[c] += w1 * (q.pos[c] - p.pos[c]) / dd
    size = math.sqrt(sum(g * g for g in grad))
    if size == 0.0:
        return [0.0] * dim
    n = [g / size for g in grad]
    half = 0.5 * p.obj.spacing
    x_c = [p.pos[c] + half * n[c] for c in range(dim)]
    theirs, shares = [], []
    for q, _, _, _, w in contrib:
        near = _near(q)
        theirs.extend(near)
        shares.extend([w / len(near)] * len(near))
    beta = contact.fit_weights([q.pos for q in theirs], shares, x_c)
    return _hold([_lattice_fit(p, x_c) + (1.0,), (theirs, beta, -1.0)], n, xi, dt, kc, ke,
                 mu * abs(t) * size, summary, extra)


def _wall_friction(p, axis, side, gap, t, mu, kc, ke, xi, dt, summary, extra):
    """A wall bumper's tangential spring (``_hold``), at the point of the
    wall it presses, the particle's velocity there from its body's linear
    fit; the wall does not move.  Returns the new stretch ξ."""
    n = [0.0] * len(p.pos)
    n[axis] = -1.0 if side == 0 else 1.0         # into the wall
    x_c = list(p.pos)
    x_c[axis] += gap * n[axis]
    return _hold([_lattice_fit(p, x_c) + (1.0,)], n, xi, dt, kc, ke, mu * abs(t), summary, extra)


def wall_forces(objects, lo, hi, d_t, hysteretic, state, summary, slips=None, dt=0.0):
    """Bumper springs against the box walls (``boundary wall``).  Returns the
    ids of the objects touching a wall (their touching particles collide).
    ``slips`` (where friction acts): (id, axis, side) -> the wall bumper's
    tangential stretch ξ (``contact.slip``, μ the object's), updated."""
    rest = 0.5 * d_t
    kept = {}
    kept_slips = {}
    extra = {}
    touching_objects = set()
    for obj in objects:
        if obj.fixed:
            continue
        kc, ke = obj.material.bumper_comp, obj.material.bumper_extn
        mu = obj.friction if slips is not None else 0.0
        for p in obj.peripherals():
            pos = p.pos
            touching = False
            for axis in range(len(pos)):
                for side, gap in ((0, pos[axis] - lo[axis]), (1, hi[axis] - pos[axis])):
                    if gap >= rest:
                        if gap - rest < summary.contact_gap:
                            summary.contact_gap = gap - rest
                        continue
                    key = (p.id, axis, side)
                    t, dm, energy = laws.tension(gap - rest, state.get(key, 0.0), kc, ke, hysteretic)
                    if hysteretic:
                        kept[key] = dm
                    summary.energy += energy
                    push = -t / p.mass                 # t < 0: push away from the wall
                    p.acc[axis] += push if side == 0 else -push
                    touching = True
                    if mu > 0.0:
                        kept_slips[key] = _wall_friction(p, axis, side, gap, t, mu, kc, ke, slips.get(key), dt,
                                                         summary, extra)
            if touching:
                p.cls = COLLIDING
                touching_objects.add(obj.id)
                w = (p.k_sum + 2 * len(pos) * ke) / p.mass
                if w > summary.k_particle_max:
                    summary.k_particle_max = w
    _stiffer(summary, extra)
    state.clear()
    state.update(kept)
    if slips is not None:
        slips.clear()
        slips.update(kept_slips)
    return touching_objects


def internal_forces(obj, hysteretic, summary, spring_check=None):
    """(5.7)-(5.8) for every affected particle of ``obj``, walking its list.

    ``spring_check(spring, d)`` is the seam for dents and fractures (ch. 5,
    second half): it is called with each spring's current length before its
    force is found and returns False when the spring has just broken.
    """
    inv_mass = obj.n_particles / obj.mass        # every particle of an object has mass m
    energy_sum, d_min, d_max = 0.0, summary.d_min, summary.d_max
    dims = range(obj.dim)
    dist_of = math.dist
    for p in obj.particles():
        if not affected(p.cls):
            continue
        pp, pa = p.pos, p.acc
        for d, q in enumerate(p.neighbours):
            if q is None:
                continue
            s = p.springs[d]
            if s.a is not p and affected(q.cls):
                continue                          # found from its other end
            qp = q.pos
            dist = dist_of(pp, qp)
            if spring_check is not None and not spring_check(s, dist):
                continue
            t, s.dm, energy = laws.tension(dist - s.rest, s.dm, s.k_comp, s.k_extn, hysteretic)   # (5.7)
            energy_sum += energy
            if s.axial:
                if dist < d_min:
                    d_min = dist
                if dist > d_max:
                    d_max = dist
            if t == 0.0 or dist == 0.0:
                continue
            inv = t / dist * inv_mass             # (5.8): a = Σ f_i / m
            qa = q.acc
            for i in dims:
                f = inv * (qp[i] - pp[i])
                pa[i] += f
                qa[i] -= f                        # f_ba = -f_ab, whatever q's class
    summary.energy += energy_sum
    summary.d_min, summary.d_max = d_min, d_max
