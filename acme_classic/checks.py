"""No silent wrong answers: what a run checks as it goes, and the advice it
gives when something goes wrong (SPEC §1 "unstable", and the warnings).

Stops (``UnstableError``, exit 3; ``simulation.Simulation._check``):

* a position or velocity is no longer finite;
* the total energy (kinetic + elastic + gravitational) is more than
  ``RUNAWAY`` × its largest value in the first interval;
* the interval has shrunk to ``SHRUNK`` of the first one: two particles are
  meeting and the halving rule would halve for ever.

Warnings, each said once, and the run goes on:

* **overrun**: particles of two objects closer than ``OVERRUN`` of a lattice
  spacing.  Seen every interval among the pairs the contact rule in force
  watches (under ``contact peripheral`` only peripheral particles), and at
  every stored frame among *all* particles of different objects
  (``closest_between_objects``), so a particle that slipped past the
  peripheral layer is seen too;
* **energy**: the total energy more than ``GAIN`` × its start (no force of the
  model adds energy);
* **fast**: at the start, two objects approaching faster than ``FAST`` × the
  wave speed c of the slower lattice (the range the model is tested in:
  1% to 20% of c), and objects leaving the extents for good (``outside``).

``advice`` turns what went wrong into what would help *in this run*: the
methods in force and the scene's attributes decide it (``--contact all``
under the thesis's contact, ``--timestep stable`` under the halving rule
alone, the dent rule only where something dents, cells or speed otherwise).
"""

import math

import numpy as np

RUNAWAY = 100.0    # energy above this many times its first-interval value: unstable
SHRUNK = 1e-10     # an interval this much shorter than the first: particles are meeting
OVERRUN = 0.25     # particles of two objects closer than this many spacings: warn
GAIN = 1.05        # total energy above this many times its start: warn
FAST = 0.2         # relative speed above this share of the wave speed: outside the tested range
DEPART_EVERY = 10  # intervals between the checks for objects that left the extents

# What would help, by the method in force: (method, value) -> advice.
TIPS = {
    ("contact", "peripheral"): "the thesis's contact between peripheral particles lets a particle slip between "
                               "the other object's and nothing pushes it out: use --contact all",
    ("timestep", "thesis"): "the thesis's timestep rule bounds displacement, not stiffness: use --timestep stable",
    ("integrator", "thesis"): "the thesis's integrator gains energy every step: use --integrator verlet",
    ("dents", "thesis"): "the thesis's dent rule leaves a dented spring with no force, so a sustained "
                         "compression crushes it: use --dents plastic",
}
# Which causes each method can be behind.
CAUSES = {
    "meeting": (("contact", "peripheral"), ("dents", "thesis"), ("integrator", "thesis"), ("timestep", "thesis")),
    "runaway": (("timestep", "thesis"), ("integrator", "thesis"), ("contact", "peripheral")),
    "energy": (("timestep", "thesis"), ("integrator", "thesis"), ("contact", "peripheral")),
    "overrun": (("contact", "peripheral"),),
}


def advice(methods, objects, fraction, cause):
    """What would help, in this run, with ``cause`` ('meeting', 'runaway',
    'energy', 'overrun'): the 1991 methods in force that can be behind it,
    then the scene's own knobs."""
    denting = [o for o in objects if o.material.dent > 0]
    tips = [TIPS[m] for m in CAUSES[cause] if methods.get(m[0]) == m[1] and (m[0] != "dents" or denting)]
    if cause == "meeting" and denting and methods.get("dents") != "thesis":
        o = min(denting, key=lambda o: o.material.dent)
        tips.append(f"a spring may be crushed where '{o.name}' dents: raise its 'dent' (now {o.material.dent:g}) "
                    "or lower the impact speed")
    if not tips:
        if cause in ("runaway", "energy"):
            tips.append(f"lower 'fraction' (now {fraction:g}) or give the objects more cells")
        else:
            tips.append("give the objects more cells or lower the impact speed")
    return "; ".join(tips)


def fast_pairs(objects):
    """[(a, b, relative speed, c)], fastest first, for pairs of objects that
    start approaching each other (their centres' gap closing) faster than
    ``FAST``·c, c the smaller of their lattices' wave speeds.  The speed of a
    spinning object's rim counts: |v_a − v_b| + ω_a·R_a + ω_b·R_b bounds the
    relative speed of any two of their particles."""
    out = []
    objs = list(objects)
    for j, b in enumerate(objs):
        for a in objs[:j]:
            va = np.zeros(a.dim) if a.fixed else np.asarray(a.spec.velocity, float)
            vb = np.zeros(b.dim) if b.fixed else np.asarray(b.spec.velocity, float)
            gap = _centre(b) - _centre(a)
            rim = _rim_speed(a) + _rim_speed(b)
            if float(gap @ (vb - va)) >= 0.0 and not rim:
                continue                              # moving apart, or side by side
            rel = float(np.linalg.norm(vb - va)) + rim
            c = min(a.wave_speed, b.wave_speed)
            if rel > FAST * c:
                out.append((a, b, rel, c))
    return sorted(out, key=lambda t: -t[2] / t[3])


def _centre(obj):
    grid = obj.grid
    return np.asarray(grid.origin, float) + 0.5 * obj.spacing * (np.asarray(grid.cell.shape) - 1)


def _rim_speed(obj):
    if obj.fixed or not any(obj.spec.spin):
        return 0.0
    cell = np.asarray(obj.grid.cell.shape) * obj.spacing
    return math.sqrt(sum(w * w for w in obj.spec.spin)) * 0.5 * float(np.linalg.norm(cell))


def inside(position, lo, hi):
    """True when ``position`` (dim,) lies inside the box (None: no particle, not inside)."""
    return position is not None and all(a <= x <= b for x, a, b in zip(position, lo, hi))


def outside(positions, lo, hi):
    """True when every one of ``positions`` (n, dim) lies outside the box."""
    pts = np.asarray(positions)
    if not len(pts):
        return False
    inside = np.all((pts >= np.asarray(lo)) & (pts <= np.asarray(hi)), axis=1)
    return not inside.any()


def closest_between_objects(objects, spacings, limit=OVERRUN):
    """The nearest two particles of different objects, in spacings (the
    smaller of their two objects'), if closer than ``limit``: (ratio, name,
    name) or None.  ``objects``: (name, positions (n, dim)); a cell hash of
    cells ``limit`` × the largest spacing wide finds the pairs."""
    objects = [(name, np.asarray(pos, dtype=np.float64)) for name, pos in objects if len(pos)]
    if len(objects) < 2:
        return None
    pts = np.concatenate([p for _, p in objects])
    owner = np.concatenate([np.full(len(p), i) for i, (_, p) in enumerate(objects)])
    space = np.array([spacings[name] for name, _ in objects])
    h = limit * float(space.max())
    dim = pts.shape[1]
    cells = np.floor((pts - pts.min(axis=0)) / h).astype(np.int64)
    span = cells.max(axis=0) + 3
    strides = np.cumprod(np.concatenate(([1], span[:-1])))
    key = (cells + 1) @ strides
    order = np.argsort(key, kind="stable")
    skey = key[order]
    offsets = np.array(np.meshgrid(*[(-1, 0, 1)] * dim, indexing="ij")).reshape(dim, -1).T @ strides
    offsets = offsets[offsets >= 0]                    # each unordered pair of cells once (and a cell with itself)
    best = None
    for off in offsets:
        lo = np.searchsorted(skey, skey + off, side="left")
        hi = np.searchsorted(skey, skey + off, side="right")
        count = hi - lo
        if not count.any():
            continue
        rep = np.repeat(np.arange(len(skey)), count)
        other = np.repeat(lo, count) + (np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count))
        if off == 0:
            keep = rep < other
            rep, other = rep[keep], other[keep]
        i, j = order[rep], order[other]
        diff = owner[i] != owner[j]
        i, j = i[diff], j[diff]
        if not len(i):
            continue
        ratio = np.sqrt(((pts[i] - pts[j]) ** 2).sum(axis=1)) / np.minimum(space[owner[i]], space[owner[j]])
        k = int(np.argmin(ratio))
        if ratio[k] < limit and (best is None or ratio[k] < best[0]):
            best = (float(ratio[k]), objects[owner[i[k]]][0], objects[owner[j[k]]][0])
    return best
