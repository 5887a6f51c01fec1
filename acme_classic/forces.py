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
"""

import math

from . import laws
from .classes import COLLIDING, affected


class ForceSummary:
    """What one force evaluation saw, for the timestep (ch. 4) and the stats.
    Both engines fill one."""

    __slots__ = ("d_min", "d_max", "energy", "k_particle_max", "bumpers", "contact_gap")

    def __init__(self):
        self.contact_gap = math.inf  # how far the nearest new contact is from starting
        self.d_min = math.inf       # over axial springs evaluated and collision pairs
        self.d_max = 0.0            # over axial springs evaluated
        self.energy = 0.0           # elastic energy, springs and bumpers
        self.k_particle_max = 0.0   # max over particles of Σ k / m (bumpers included)
        self.bumpers = 0


def bumper_constants(mat_a, mat_b):
    """(5.2): (k_comp, k_extn) of two objects' bumper springs in series."""
    return (laws.series(mat_a.bumper_comp, mat_b.bumper_comp),
            laws.series(mat_a.bumper_extn, mat_b.bumper_extn))


def bumper_forces(collisions, d_t, hysteretic, state, summary):
    """(5.2)-(5.4) on every pair of every collision pair list.

    ``state`` maps (id_a, id_b) to the bumper spring's δ_m; pairs that are no
    longer in contact are dropped from it (their springs have unloaded).
    """
    kept = {}
    k_of = {}
    for el in collisions:
        oa, ob = el.obj_a, el.obj_b
        kc, ke = bumper_constants(oa.material, ob.material)
        for a, b, d in el.pairs:
            summary.bumpers += 1
            if d < summary.d_min:
                summary.d_min = d
            if d == 0.0:
                continue                      # coincident: no direction to push
            key = (a.id, b.id)
            t, dm, energy = laws.tension(d - d_t, state.get(key, 0.0), kc, ke, hysteretic)   # (5.3)
            if hysteretic:
                kept[key] = dm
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
    """Bumper springs against the box walls (``boundary wall``).  Returns the
    ids of the objects touching a wall (their touching particles collide)."""
    rest = 0.5 * d_t
    kept = {}
    touching_objects = set()
    for obj in objects:
        if obj.fixed:
            continue
        kc, ke = obj.material.bumper_comp, obj.material.bumper_extn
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
            if touching:
                p.cls = COLLIDING
                touching_objects.add(obj.id)
                w = (p.k_sum + 2 * len(pos) * ke) / p.mass
                if w > summary.k_particle_max:
                    summary.k_particle_max = w
    state.clear()
    state.update(kept)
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
