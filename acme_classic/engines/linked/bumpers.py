"""Chapter 5, "Computing External Forces": bumper springs, walked over the
linked lists (the laws are in ``laws`` and ``contact``; the numpy engine's
twins are ``engines/vector/contacts.py``, the point bumpers and walls, and
``field.py``, the smoothed bumpers).

* ``contact peripheral`` (the thesis): ``point_bumpers``, (5.2)-(5.4) on the
  collision pair lists: two bumper springs in series, k_new = k_A·k_B/(k_A +
  k_B), |f_ab| = k_new·(d_t − d) while d < d_t, f_ba = −f_ab.
* ``contact all`` (the default): the smoothed bumpers, in named stages as a
  contact solver is (Box2D's prepare / solve / store): ``gather`` the pairs
  into each bumper's field contributions, ``cores`` (pairs closer than
  CORE·l), then per bumper ``press`` (its depth past the smoothed surface and
  the offset an event gave it), ``tension`` (the spring law), its ``shares``
  over the pairs it pushes through and its ``rows`` of stiffness for the
  stable timestep, and ``friction``.  ``solve`` runs them into a
  ``Solution`` (records only: nothing is written to a particle), ``apply``
  adds its forces to the particles' accelerations; the tracer reads the
  same ``Solution`` (``trace``).
* ``boundary wall``: ``wall_forces``, one bumper spring per wall, rest d_t/2.
* Friction (thesis ch. 7's future module): where an object has μ > 0, every
  pressing bumper keeps a tangential spring at its contact point
  (``friction``: the laws and the stage).

Every tension T < 0 pushes; accumulation orders (of energies, stiffness rows
and accelerations) are fixed by the lists, so a run is the same to the bit
however it is resumed.
"""

from dataclasses import dataclass, field
from typing import NamedTuple

from ... import contact, friction, laws
from ...contact import bumper_constants
from .forces import bonded, note_closest, push, stiffer


# -- contact peripheral: (5.2)-(5.4) -------------------------------------------------

def point_bumpers(collisions, d_t, hysteretic, state, young, summary):
    """(5.2)-(5.4) on every pair of every collision pair list.

    ``state`` maps (id_a, id_b) to the bumper spring's δ_m; pairs that are no
    longer in contact are dropped from it (their springs have unloaded).
    ``young`` maps (id_a, id_b) to the rest length r < d_t of a bumper whose
    pair became free to touch while closer than d_t (``contact.young_rest``);
    it is dropped at d_t.
    """
    kept, k_of, young_seen = {}, {}, {}
    for el in collisions:
        kc, ke = bumper_constants(el.obj_a.material, el.obj_b.material)
        for a, b, d in el.pairs:
            summary.bumpers += 1
            if d < summary.d_min:
                summary.d_min = d
            note_closest(summary, a, b, d)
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
    stiffer(summary, k_of)
    state.clear()
    state.update(kept)
    young.clear()               # a young pair not in the lists has been d_t apart: grown up
    young.update((key, r) for key, r in young_seen.items() if r < d_t)


# -- contact all: the smoothed bumpers, stage by stage -----------------------------------

class Contribution(NamedTuple):
    """Particle q of the body pressing a bumper, at distance d: its share of
    φ (``w``), of the depth's slope (``dsdr``) and curvature (``d2sdr2``)."""

    q: object
    d: float
    dsdr: float
    d2sdr2: float
    w: float


@dataclass
class Bumper:
    """One smoothed bumper: particle ``p`` in the field of ``body`` (an
    object of the pressing body), φ summed over its contributions."""

    key: tuple
    p: object
    body: object
    phi: float = 0.0
    contrib: list = field(default_factory=list)


class Press(NamedTuple):
    """How far a bumper is past the surface: depth s, offset o, compression c = s − o."""

    s: float
    offset: float
    c: float


class Tension(NamedTuple):
    """A bumper's spring: tension T, new δ_m, energy, and its constants."""

    t: float
    dm: float
    energy: float
    kc: float
    ke: float


class Core(NamedTuple):
    """A core bumper (pair closer than CORE·l): its pair (in list order), tension and state."""

    key: tuple
    pair: tuple
    d: float
    t: float
    dm: float
    rest: float
    ke: float
    energy: float


@dataclass
class Solution:
    """Everything the smoothed bumpers of one evaluation do, in order."""

    cores: list                                   # Core, in the pairs' order
    bumpers: list                                 # (Bumper, Press, Tension or None, friction.Hold or None,
                                                  #  (own row, Σ ds/dr))
    pairs: dict                                   # (id, id) -> [a, b, d, T] pushed through, in order
    gap: float                                    # distance to the nearest new contact
    keys: dict                                    # the bumpers' new (δ_m, offset)
    cores_kept: dict                              # the cores' new (δ_m, rest)
    slips: dict                                   # the friction stretches kept


def gather(pairs, world, summary):
    """Stage 1: each bumper's field contributions, from the pairs (a, b, d)
    closer than two spacings (``voxels.find_pairs``), and the pairs close
    enough for a core bumper.  Bonded pairs of one body are left out."""
    dim = world.dim
    head = world.objects.head
    slot_of = {off: d for d, off in enumerate(head.directions)} if head is not None else {}
    field_, close = {}, []
    for a, b, d in pairs:
        if a.obj.body == b.obj.body and bonded(a, b, slot_of):
            continue
        note_closest(summary, a, b, d)
        if d < contact.CORE * min(a.obj.spacing, b.obj.spacing):
            close.append((a, b, d))
        for p, q in ((a, b), (b, a)):
            lq = q.obj.spacing
            if d >= contact.SUPPORT * lq:
                continue
            w, w1, w2 = contact.weights(d, lq, dim)
            bumper = field_.get((p.id, q.obj.body))
            if bumper is None:
                bumper = field_[(p.id, q.obj.body)] = Bumper((p.id, q.obj.body), p, q.obj)
            bumper.phi += w
            bumper.contrib.append(Contribution(q, d, w1, w2, w))
    return field_, close


def cores(close, state, freed, newly_cracked, hysteretic):
    """Stage 2: the core bumpers (two particles never meet; ``contact``)."""
    out = []
    for a, b, d in close:
        core = contact.CORE * min(a.obj.spacing, b.obj.spacing)
        key = (a.id, b.id) if a.id < b.id else (b.id, a.id)
        dm, rest = state.get(key, (0.0, core))
        if key in freed or (a.obj.body == b.obj.body and a.obj.body in newly_cracked):
            rest = min(rest, d)              # free to touch while already this close: young
        rest = contact.young_rest(rest, d, core)
        kc, ke = bumper_constants(a.obj.material, b.obj.material)
        t, dm, energy = laws.tension(d - rest, dm, kc, ke, hysteretic)
        pair = (a, b) if (a.obj.id, a.id) < (b.obj.id, b.id) else (b, a)
        out.append(Core(key, pair, d, t, dm, rest, ke, energy))
    return out


def press(bumper, keys, newly_cracked, partners, dim):
    """Stage 3: depth s past the smoothed surface, the offset an event gave
    the bumper (energy never from nowhere; ``contact.young_offset``), and
    the compression c = s − offset."""
    p, key, lb = bumper.p, bumper.key, bumper.body.spacing
    s = contact.depth(bumper.phi, lb, dim)
    offset = keys.get(key, (0.0, 0.0))[1]
    if key[1] == p.obj.body and key[1] in newly_cracked:
        offset = max(0.0, s)                 # the body's own field appears: absorb it
    elif key[1] == p.obj.body and p.id in partners:
        lost = sum(contact.weights(c.d, lb, dim)[0] for c in bumper.contrib if c.q.id in partners[p.id])
        offset += max(0.0, s) - max(0.0, contact.depth(bumper.phi - lost, lb, dim))
    offset = contact.young_offset(offset, s)
    return Press(s, offset, s - offset)


def tension(bumper, press_, keys, hysteretic):
    """Stage 4: the pressed bumper's spring, half the series constants."""
    mat_a, mat_b = bumper.p.obj.material, bumper.body.material
    kc, ke = contact.smooth_constants(mat_a.bumper_comp, mat_b.bumper_comp, mat_a.bumper_extn, mat_b.bumper_extn)
    t, dm, energy = laws.tension(-press_.c, keys.get(bumper.key, (0.0, 0.0))[0], kc, ke, hysteretic)
    return Tension(t, dm, energy, kc, ke)


def rows(bumper, tension_):
    """Stage 5: the stiffness the bumper adds to its own particle's row
    (Gershgorin, for the stable timestep), and Σ ds/dr, which each
    contributor's share (``contact.contributor_bound``) needs."""
    g1 = sum(c.dsdr for c in bumper.contrib)
    g2 = sum(c.d2sdr2 for c in bumper.contrib)
    return contact.stiffness_bound(tension_.ke, tension_.t, g1, g2), g1


def solve(pairs, world, history, events, hysteretic, summary, dt):
    """Every stage for one evaluation: a ``Solution``, nothing applied.
    ``history`` is (keys, cores, slips) of the last evaluation; ``events``
    (broken pairs, newly cracked bodies) what a fracture let touch."""
    keys, core_state, slips = history
    broken, newly_cracked = events
    field_, close = gather(pairs, world, summary)
    freed = {tuple(sorted(pair)) for pair in broken}
    core_records = cores(close, core_state, freed, newly_cracked, hysteretic)
    partners = {}                            # a broken spring's ends: each adds to the other's field
    for ia, ib in broken:
        partners.setdefault(ia, set()).add(ib)
        partners.setdefault(ib, set()).add(ia)
    gap = min(obj.spacing for obj in world.objects)
    new_keys, new_slips, records = dict(keys), {}, []
    pair_t = {}
    for rec in core_records:
        a, b = rec.pair
        pair_t.setdefault((a.id, b.id), [a, b, rec.d, 0.0])[3] += rec.t
    for bumper in field_.values():
        pr = press(bumper, keys, newly_cracked, partners, world.dim)
        if pr.c <= 0.0:
            gap = min(gap, -pr.c)
            if pr.offset > 0.0:
                new_keys[bumper.key] = (0.0, pr.offset)
            else:
                new_keys.pop(bumper.key, None)
            records.append((bumper, pr, None, None, None))
            continue
        tn = tension(bumper, pr, keys, hysteretic)
        new_keys[bumper.key] = (tn.dm, pr.offset)
        hold = None
        mu = min(bumper.p.obj.friction, bumper.body.friction) if world.friction else 0.0
        if mu > 0.0:
            hold = friction.bumper_hold(bumper, tn, mu, slips.get(bumper.key), dt)
            new_slips[bumper.key] = hold.xi
        for c in bumper.contrib:
            p, q = bumper.p, c.q
            pair = (p, q) if (p.obj.id, p.id) < (q.obj.id, q.id) else (q, p)
            pair_t.setdefault((pair[0].id, pair[1].id), [pair[0], pair[1], c.d, 0.0])[3] += \
                contact.pair_tension(tn.t, c.dsdr)
        records.append((bumper, pr, tn, hold, rows(bumper, tn)))
    kept_cores = {rec.key: (rec.dm, rec.rest) for rec in core_records}
    return Solution(core_records, records, pair_t, gap, new_keys, kept_cores, new_slips)


def apply(solution, summary):
    """Add a ``Solution``'s energies, stiffness rows and forces, in the
    order the stages found them; returns the collision pair lists
    {(object id, object id): [a, b, [(a, b, d)]]}."""
    extra = {}
    for rec in solution.cores:
        summary.energy += rec.energy
        for p in rec.pair:
            if not p.obj.fixed:
                extra[p] = extra.get(p, 0.0) + rec.ke
    for bumper, _, tn, hold, (own, g1) in (r for r in solution.bumpers if r[2] is not None):
        summary.energy += tn.energy
        if not bumper.p.obj.fixed:
            extra[bumper.p] = extra.get(bumper.p, 0.0) + own
        if hold is not None:
            friction.apply_hold(hold, summary, extra)
        for c in bumper.contrib:
            if not c.q.obj.fixed:
                extra[c.q] = contact.contributor_bound(tn.ke, tn.t, g1, c.dsdr, c.d2sdr2, extra.get(c.q, 0.0))
    summary.contact_gap = min(summary.contact_gap, solution.gap)
    elements = {}
    for a, b, d, t in solution.pairs.values():
        summary.bumpers += 1
        if d < summary.d_min:
            summary.d_min = d
        if t != 0.0 and d != 0.0:
            push(a, b, d, t)
        elements.setdefault((a.obj.id, b.obj.id), [a.obj, b.obj, []])[2].append((a, b, d))
    stiffer(summary, extra)
    return elements


# -- boundary wall ----------------------------------------------------------------------

def wall_forces(objects, lo, hi, d_t, hysteretic, state, summary, slips=None, dt=0.0):
    """Bumper springs against the box walls (``boundary wall``).  Returns the
    ids of the objects touching a wall.  Every particle of a movable object
    meets the walls, not only the peripheral ones: a crushed lattice or a
    piece can bring an interior particle to a wall first.  A touching
    peripheral particle collides; an interior one is affected (its springs
    act).  ``slips`` (where friction acts): (id, axis, side) -> the wall
    bumper's tangential stretch ξ (``friction.slip``, μ the object's), updated."""
    rest = contact.wall_rest(d_t)
    kept, kept_slips, extra = {}, {}, {}
    touching_objects = set()
    for obj in objects:
        if obj.fixed:
            continue
        kc, ke = obj.material.bumper_comp, obj.material.bumper_extn
        mu = obj.friction if slips is not None else 0.0
        for p in obj.particles():
            if _wall_bumpers(p, lo, hi, rest, kc, ke, mu, hysteretic, state, slips, dt, kept, kept_slips, summary,
                             extra):
                p.cls = contact.wall_class(p.cls)
                touching_objects.add(obj.id)
                w = (p.k_sum + contact.wall_stiffness(len(p.pos), ke)) / p.mass
                if w > summary.k_particle_max:
                    summary.k_particle_max = w
    stiffer(summary, extra)
    state.clear()
    state.update(kept)
    if slips is not None:
        slips.clear()
        slips.update(kept_slips)
    return touching_objects


def _wall_bumpers(p, lo, hi, rest, kc, ke, mu, hysteretic, state, slips, dt, kept, kept_slips, summary, extra):
    """One particle against every wall; True if it touches one.  A particle
    found past a wall's plane is stopped on it first (``contact.wall_stop``)."""
    pos = p.pos
    touching = False
    for axis in range(len(pos)):
        for side in (0, 1):
            gap = pos[axis] - lo[axis] if side == 0 else hi[axis] - pos[axis]
            if gap < 0.0:
                pos[axis] = lo[axis] if side == 0 else hi[axis]
                p.vel[axis] = contact.wall_stop(p.vel[axis], side)
                gap = 0.0
            if gap >= rest:
                if gap - rest < summary.contact_gap:
                    summary.contact_gap = gap - rest
                continue
            key = (p.id, axis, side)
            t, dm, energy = laws.tension(gap - rest, state.get(key, 0.0), kc, ke, hysteretic)
            if hysteretic:
                kept[key] = dm
            summary.energy += energy
            push_ = -t / p.mass                 # t < 0: push away from the wall
            p.acc[axis] += push_ if side == 0 else -push_
            touching = True
            if mu > 0.0:
                h = friction.wall_hold(p, axis, side, gap, t, mu, kc, ke, slips.get(key), dt)
                friction.apply_hold(h, summary, extra)
                kept_slips[key] = h.xi
    return touching
