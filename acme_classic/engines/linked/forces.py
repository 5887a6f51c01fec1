"""Chapter 5, "Computing Forces": the linked engine's internal springs,
walked over the lists, and what its force passes share (the laws themselves
are in ``laws``; the bumper springs, external forces, are in ``bumpers``;
what an evaluation saw is a ``state.ForceSummary``).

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
"""

import math

from ... import laws
from ...classes import affected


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


def note_closest(summary, a, b, d):
    """Keep the nearest two particles of different objects, in spacings (the overrun warning)."""
    if a.obj.id != b.obj.id:
        ratio = d / min(a.obj.spacing, b.obj.spacing)
        if summary.closest is None or ratio < summary.closest[0]:
            summary.closest = (ratio, a.obj.name, b.obj.name)


def stiffer(summary, extra):
    """Raise the stable timestep's bound by particles' added bumper stiffness ``extra``."""
    for p, k in extra.items():
        w = (p.k_sum + k) / p.mass
        if w > summary.k_particle_max:
            summary.k_particle_max = w


def bonded(a, b, slot_of):
    """Two particles of one body that its own field leaves out of each
    other's: lattice neighbours whose spring is there, or never was one
    (the diagonals of an axial lattice)."""
    off = tuple(j - i for i, j in zip(a.index, b.index))
    if max(abs(o) for o in off) > 1:
        return False
    slot = slot_of.get(off)
    return slot is None or a.springs[slot] is not None


def internal_forces(obj, hysteretic, summary, spring_check=None):
    """(5.7)-(5.8) for every affected particle of ``obj``, walking its list.

    ``spring_check(spring, d)`` is the seam for dents and fractures (ch. 5,
    second half): it is called with each spring's current length before its
    force is found and returns False when the spring has just broken.
    """
    inv_mass = obj.inverse_mass                  # every particle of an object has mass m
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
