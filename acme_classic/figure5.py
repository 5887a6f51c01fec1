"""Figure 5, "Forces On A Particle From Neighbors": one particle's force
from each of its neighbours' springs (5.7) and from its bumper springs
(5.3), summed, as ``acme-sim --trace forces`` prints them.  The tensions
come from ``laws``, the functions the engine calls; under ``contact all``
the bumpers' from the evaluation's ``bumpers.Solution``, the very stages the
engine applied (friction included), so the terms sum to the engine's
acceleration (``tests/test_trace.py`` holds them to 1e-9).
"""

import math

from . import contact, laws
from .classes import affected
from .contact import bumper_constants
from .printed import direction as _direction, g as _g, g4 as _g4, vec as _vec


def force_terms(world, engine, p, solution=None, collisions=None):
    """Figure 5 for particle ``p`` after the linked engine's evaluation:
    [(description, force vector or None)], one per neighbour spring (None:
    not computed, the spring is at rest), bumper spring and gravity.  The
    tensions come from ``laws``, the same functions the engine calls; under
    ``contact all`` the bumpers' from the evaluation's ``bumpers.Solution``."""
    obj = p.obj
    terms = []
    computed = dict((o.id, act) for o, act in engine.activity())[obj.id].springs_act
    hysteretic = engine.hysteretic
    zero = [0.0] * world.dim
    for d, q in enumerate(p.neighbours):
        if q is None:
            continue
        s = p.springs[d]
        label = _direction(obj.directions[d])
        if not computed or (not affected(p.cls) and not affected(q.cls)):
            terms.append((f"spring {label:<6} to {q.id:<5} neither end affected: at rest, not computed", None))
            continue
        dist = math.dist(p.pos, q.pos)
        delta = dist - s.rest
        t = laws.tension(delta, s.dm, s.k_comp, s.k_extn, hysteretic)[0]
        f = [t / dist * (b - a) for a, b in zip(p.pos, q.pos)] if dist else zero
        terms.append((f"spring {label:<6} to {q.id:<5} d = {dist:<10.6g} rest {s.rest:<8.6g} "
                      f"d-l = {_g4(delta):<10} T = {_g4(t):<10} f = {_vec(f)}", f))
    if world.contact_all:
        terms += smooth_terms(world, p, solution)
    else:
        terms += point_terms(world, engine, p, collisions)
    if any(world.gravity):
        g = [p.mass * x for x in world.gravity]
        terms.append((f"gravity m*g = {_vec(g)}", g))
    return terms


def point_terms(world, engine, p, collisions):
    """Figure 5's bumper terms under ``contact peripheral``: (5.3) with each
    particle of the collision pair lists that p is in."""
    history = engine.contact_state()
    young = history.table("young").to_dict(("rest",))
    state = history.table("bumpers").to_dict(("dm",))
    zero, terms = [0.0] * world.dim, []
    for el in collisions or ():
        kc, ke = bumper_constants(el.obj_a.material, el.obj_b.material)
        for a, b, dist in el.pairs:
            if p is not a and p is not b:
                continue
            other = b if p is a else a
            key = (a.id, b.id) if a.id < b.id else (b.id, a.id)
            rest = young.get(key, (world.d_t,))[0]
            t = laws.tension(dist - rest, state.get(key, (0.0,))[0], kc, ke, engine.hysteretic)[0]
            f = [t / dist * (y - x) for x, y in zip(p.pos, other.pos)] if dist else zero
            mark = f" (young, rest {_g(rest)})" if rest < world.d_t else ""
            terms.append((f"bumper with {other.id:<4} ('{other.obj.name}') d = {dist:<10.6g} d_t {_g(world.d_t)}{mark}  "
                          f"k_new = {_g(kc)} T = {_g4(t):<10} f = {_vec(f)}", f))
    return terms


def _along(t, d, frm, to):
    """The force T/d·(to − frm) a pair's tension T puts on the particle at ``frm``."""
    return [t / d * (y - x) for x, y in zip(frm, to)] if d else [0.0] * len(frm)


def _add(f, g):
    return [a + b for a, b in zip(f, g)]


def smooth_terms(world, p, solution):
    """Figure 5's bumper terms under ``contact all``, from the evaluation's
    ``bumpers.Solution`` (the same stages the engine applied): p's own
    smoothed bumpers (pressed by another body, or its own when cracked), its
    share of the bumpers it presses, its core bumpers, and the friction of
    every tangential spring whose fit p is in."""
    if solution is None:
        return []
    terms, shares, dim = [], {}, world.dim
    for bumper, pr, tn, hold, _ in solution.bumpers:
        if tn is None:
            continue
        if bumper.p is p:
            f = [0.0] * dim
            for c in bumper.contrib:
                f = _add(f, _along(contact.pair_tension(tn.t, c.dsdr), c.d, p.pos, c.q.pos))
            terms.append((f"bumper in the field of '{bumper.body.name}': phi = {_g4(bumper.phi)}, depth s = "
                          f"{_g4(pr.s)}, offset {_g4(pr.offset)}, T = {_g4(tn.t)}, through {len(bumper.contrib)} "
                          f"pairs: f = {_vec(f)}", f))
        for c in bumper.contrib:
            if c.q is p:
                entry = shares.setdefault(bumper.p.obj.name, [0, [0.0] * dim])
                entry[0] += 1
                entry[1] = _add(entry[1], _along(contact.pair_tension(tn.t, c.dsdr), c.d, p.pos, bumper.p.pos))
    for name, (n, f) in sorted(shares.items()):
        terms.append((f"pressing {n} bumper(s) of '{name}': f = {_vec(f)}", f))
    for rec in solution.cores:
        if p in rec.pair:
            q = rec.pair[1] if rec.pair[0] is p else rec.pair[0]
            f = _along(rec.t, rec.d, p.pos, q.pos)
            terms.append((f"core bumper with {q.id} d = {_g(rec.d)} rest {_g(rec.rest)} T = {_g4(rec.t)} "
                          f"f = {_vec(f)}", f))
    for bumper, _, _, hold, _ in solution.bumpers:
        for q, a in (hold.shares if hold else ()):
            if q is p:
                f = [x * p.mass for x in a]
                terms.append((f"friction at the contact of particle {bumper.p.id}'s bumper in '{bumper.body.name}': "
                              f"f = {_vec(f)}", f))
    return terms


def sum_forces(world, engine, p, solution=None, collisions=None):
    total = [0.0] * world.dim
    for _, f in force_terms(world, engine, p, solution, collisions):
        if f is not None:
            total = [x + y for x, y in zip(total, f)]
    return total
