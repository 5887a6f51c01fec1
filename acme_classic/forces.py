"""Chapter 5, "Computing Forces": bumper springs, internal springs and the two
damping rules, walked over the linked lists.

Force laws.  Write δ = d − l for a spring of rest length l at length d (for a
bumper spring δ = d − d_t, compression only) and T for its tension (T > 0
pulls the two particles together, T < 0 pushes them apart).

* ``damping thesis`` (5.9): T = k·δ with k = k_comp while δ < 0 and
  k = k_extn = k_comp/e² while δ > 0.  A bumper spring is never extended, so
  it is always k_comp.  Both are conservative (a piecewise quadratic
  potential ½·k·δ²): this rule takes no energy out, whatever e is.
* ``damping hysteretic`` (SPEC §1, Walton & Braun): while |δ| grows from 0
  the spring loads, T = k_comp·δ; from a turning point δ_m it unloads along
  T = k_comp·δ_m + k_extn·(δ − δ_m) until T = 0 at δ_0 = δ_m(1 − e²); between
  δ_0 and 0 it is slack; past 0 it loads afresh.  Reloading before it goes
  slack climbs the same unloading line back to δ_m.  The energy it would give
  back if it unloaded now is T²/(2·k_extn).  A particle pair bouncing on one
  such spring leaves with e times its approach speed.  It is applied to
  internal springs, bumper springs and wall bumpers alike.

Forces.

* (5.2) two bumper springs in series: k_new = k_A·k_B/(k_A + k_B), for
  k_comp and for k_extn alike.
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
"""

import math

from .objects import AFFECTED, COLLIDING


def tension_thesis(delta, k_comp, k_extn):
    """(5.9): (T, energy) with k by the sign of the displacement."""
    k = k_comp if delta < 0.0 else k_extn
    return k * delta, 0.5 * k * delta * delta


def tension_hysteretic(delta, dm, k_comp, k_extn):
    """Loading/unloading rule: (T, new δ_m, energy it would give back)."""
    if dm == 0.0 or (delta > 0.0) != (dm > 0.0) or abs(delta) >= abs(dm):
        # Loading: fresh, past zero, or beyond the last turning point.
        t = k_comp * delta
        return t, delta, t * t / (2.0 * k_extn)
    t = k_comp * dm + k_extn * (delta - dm)          # unloading line
    if (t > 0.0) != (dm > 0.0):
        return 0.0, dm, 0.0                           # slack between δ_0 and 0
    return t, dm, t * t / (2.0 * k_extn)


def spring_energy(delta, dm, k_comp, k_extn, hysteretic):
    """Elastic energy of a spring in its current state, without changing it."""
    if hysteretic:
        return tension_hysteretic(delta, dm, k_comp, k_extn)[2]
    return tension_thesis(delta, k_comp, k_extn)[1]


def series(k_a, k_b):
    """(5.2) two springs in series."""
    return k_a * k_b / (k_a + k_b)


class ForceSummary:
    """What one force evaluation saw, for the timestep (ch. 4) and the stats."""

    __slots__ = ("d_min", "d_max", "energy", "k_particle_max", "bumpers", "contact_gap")

    def __init__(self):
        self.contact_gap = math.inf  # how far the nearest new contact is from starting
        self.d_min = math.inf       # over axial springs evaluated and collision pairs
        self.d_max = 0.0            # over axial springs evaluated
        self.energy = 0.0           # elastic energy, springs and bumpers
        self.k_particle_max = 0.0   # max over particles of Σ k / m (bumpers included)
        self.bumpers = 0


def bumper_forces(collisions, d_t, hysteretic, state, summary):
    """(5.2)-(5.4) on every pair of every collision pair list.

    ``state`` maps (id_a, id_b) to the bumper spring's δ_m; pairs that are no
    longer in contact are dropped from it (their springs have unloaded).
    """
    kept = {}
    k_of = {}
    for el in collisions:
        oa, ob = el.obj_a, el.obj_b
        kc = series(oa.k, ob.k)
        ke = series(oa.k / oa.restitution ** 2, ob.k / ob.restitution ** 2)
        for a, b, d in el.pairs:
            summary.bumpers += 1
            if d < summary.d_min:
                summary.d_min = d
            if d == 0.0:
                continue                      # coincident: no direction to push
            delta = d - d_t
            if hysteretic:
                key = (a.id, b.id)
                t, dm, energy = tension_hysteretic(delta, state.get(key, 0.0), kc, ke)
                kept[key] = dm
            else:
                t, energy = tension_thesis(delta, kc, ke)
            summary.energy += energy
            scale = t / d
            pa, pb = a.pos, b.pos
            if not oa.fixed:
                inv = scale / a.mass
                acc = a.acc
                for i in range(len(pa)):
                    acc[i] += inv * (pb[i] - pa[i])
                k_of[a] = k_of.get(a, 0.0) + ke
            if not ob.fixed:
                inv = scale / b.mass
                acc = b.acc
                for i in range(len(pa)):
                    acc[i] -= inv * (pb[i] - pa[i])
                k_of[b] = k_of.get(b, 0.0) + ke
    for p, k in k_of.items():
        w = (p.k_sum + k) / p.mass
        if w > summary.k_particle_max:
            summary.k_particle_max = w
    state.clear()
    state.update(kept)


def wall_forces(objects, lo, hi, d_t, hysteretic, state, summary):
    """Bumper springs against the box walls (``boundary wall``)."""
    rest = 0.5 * d_t
    kept = {}
    for obj in objects:
        if obj.fixed:
            continue
        kc = obj.k
        ke = kc / obj.restitution ** 2
        for p in obj.peripherals():
            pos = p.pos
            touching = False
            for axis in range(len(pos)):
                for side, gap in ((0, pos[axis] - lo[axis]), (1, hi[axis] - pos[axis])):
                    if gap >= rest:
                        if gap - rest < summary.contact_gap:
                            summary.contact_gap = gap - rest
                        continue
                    delta = gap - rest
                    if hysteretic:
                        key = (p.id, axis, side)
                        t, dm, energy = tension_hysteretic(delta, state.get(key, 0.0), kc, ke)
                        kept[key] = dm
                    else:
                        t, energy = tension_thesis(delta, kc, ke)
                    summary.energy += energy
                    push = -t / p.mass                 # t < 0: push away from the wall
                    p.acc[axis] += push if side == 0 else -push
                    touching = True
            if touching:
                p.cls = COLLIDING
                obj.colliding = True
                w = (p.k_sum + 2 * len(pos) * ke) / p.mass
                if w > summary.k_particle_max:
                    summary.k_particle_max = w
    state.clear()
    state.update(kept)


def internal_forces(obj, hysteretic, summary, spring_check=None):
    """(5.7)-(5.8) for every affected particle of ``obj``, walking its list.

    ``spring_check(spring, d)`` is the seam for dents and fractures (ch. 5,
    second half): it is called with each spring's current length before its
    force is found and returns False when the spring has just broken.
    """
    if obj.fixed or obj.n_affected == 0 and not obj.colliding:
        return
    inv_mass = obj.n_particles / obj.mass        # every particle of an object has mass m
    energy_sum, d_min, d_max = 0.0, summary.d_min, summary.d_max
    dims = range(obj.dim)
    dist_of = math.dist
    for p in obj.particles():
        if p.cls not in AFFECTED:
            continue
        pp, pa = p.pos, p.acc
        for d, q in enumerate(p.neighbours):
            if q is None:
                continue
            s = p.springs[d]
            if s.a is not p and q.cls in AFFECTED:
                continue                          # found from its other end
            qp = q.pos
            dist = dist_of(pp, qp)
            if spring_check is not None and not spring_check(s, dist):
                continue
            delta = dist - s.rest                 # (5.7): |f_i| = k (l_i - d_i)
            if hysteretic:
                t, s.dm, energy = tension_hysteretic(delta, s.dm, s.k_comp, s.k_extn)
            else:
                t, energy = tension_thesis(delta, s.k_comp, s.k_extn)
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
