"""No silent wrong answers: what a run checks as it goes, and the advice it
gives when something goes wrong (docs/FORMATS.md, 'acme-sim': the exit
status 3 and the warnings).  ``RunMonitor`` is the run loop's watch
(``simulation.Simulation`` calls it after every interval and at every
frame).

Stops (``UnstableError``, exit 3):

* a position or velocity is no longer finite;
* the total energy (kinetic + elastic + gravitational) is more than
  ``RUNAWAY`` × its largest value in the first interval;
* the interval has shrunk to ``SHRUNK`` of the first one: two particles are
  meeting and the halving rule would halve for ever;
* the halving rule found no t at all: two particles have met.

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
  1% to 20% of c);
* **friction**: friction given where the contact in force has none;
* **left NAME**: an object entirely outside the extents (``outside``,
  looked for every ``DEPART_EVERY`` intervals) stops being simulated.

``advice`` turns what went wrong into what would help *in this run*: the
methods in force and the scene's attributes decide it (``--contact all``
under the thesis's contact, ``--timestep stable`` under the halving rule
alone, the dent rule only where something dents, cells or speed otherwise).
"""

import math

import numpy as np

from .errors import UnstableError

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


class RunMonitor:
    """The stops and the warnings of one run, over its engine: what it keeps
    between intervals is the engine's ``state.RunState`` (``dt_first``,
    ``energy_start``, ``energy_ref``, ``warnings``), so a resumed run goes on
    watching where it stopped.  ``warn(text)`` hears each warning once (None:
    kept in ``warnings`` only; acme-sim points it at stderr).

        monitor.begin()                # a new run: its energy at the start
        monitor.start()                # the warnings about the scene as it starts
        monitor.after_step(dt, t_left) # after each interval: the stops, the warnings
        monitor.at_frame(objects)      # at each stored frame: overrun among all particles
    """

    def __init__(self, engine, methods, frame_time=None, warn=None):
        self.engine, self.methods, self.frame_time, self.warn = engine, methods, frame_time, warn

    @property
    def state(self):
        return self.engine.state

    def advice(self, cause):
        w = self.engine.world
        return advice(self.methods, list(w.objects), w.fraction, cause)

    def begin(self):
        """A new run's references: its energy at the start."""
        w = self.state
        w.energy_start = self.engine.energy()
        w.energy_ref = abs(w.energy_start)

    def start(self):
        """Warnings about the scene as it starts: impacts faster than the
        tested range, friction the contact in force ignores."""
        world = self.engine.world
        fast = fast_pairs(world.objects)
        if fast:
            a, b, speed, c = fast[0]
            more = f" (and {len(fast) - 1} more pair{'s' if len(fast) > 2 else ''})" if len(fast) > 1 else ""
            self.say("fast", f"'{a.name}' and '{b.name}' start approaching at up to {speed:.4g}, "
                     f"{speed / c:.2g} of the wave speed c = {c:.4g} of the slower lattice{more}",
                     f"the model is tested from 1% to {FAST:.0%} of c; faster impacts can tunnel through or "
                     f"crush the lattice: lower the speed or raise 'youngs'")
        if world.friction_given and not world.contact_all:
            self.say("friction", "friction ignored",
                     "the thesis's contact (contact peripheral, as --classic restores it) is frictionless; "
                     "friction acts under --contact all")

    def no_timestep(self, exc):
        """The ``UnstableError`` for the halving rule finding no t (``exc``,
        its ArithmeticError) in the interval being stepped."""
        w = self.state
        return UnstableError(w.step + 1, w.time, f"{exc}; two particles have met; " + self.advice("meeting"))

    def after_step(self, dt, t_left=math.inf):
        """After an interval of ``dt`` (``t_left``: what was left to the next
        frame time): ``UnstableError`` for a shrunk interval, a non-finite
        value or a runaway energy; the warnings; every ``DEPART_EVERY``
        intervals, the objects that left the extents depart."""
        w = self.state
        if w.step == 1:
            w.dt_first = dt
        elif dt < SHRUNK * w.dt_first and (not self.frame_time or dt < t_left):
            raise UnstableError(w.step, w.time,
                                f"the time interval has shrunk to {dt:.3g}, {dt / w.dt_first:.1e} of the first "
                                f"one: two particles are about to meet (d_min = "
                                f"{self.engine.timestep_inputs().d_min:.3g}); " + self.advice("meeting"))
        energy = self.engine.energy()
        if w.step <= 1:
            w.energy_ref = max(w.energy_ref, abs(energy))
        if not math.isfinite(energy):
            raise UnstableError(w.step, w.time, "a position or velocity is no longer finite; " + self.advice("runaway"))
        if w.step > 1 and energy > RUNAWAY * w.energy_ref and energy > 1e-300:
            raise UnstableError(w.step, w.time,
                                f"total energy {energy:.4g} is more than {RUNAWAY:g}x its first-interval value "
                                f"{w.energy_ref:.4g}; " + self.advice("runaway"))
        self.overrun(self.engine.summary.closest)
        if w.energy_start > 0 and energy > GAIN * w.energy_start:
            self.say("energy", f"total energy {energy / w.energy_start:.3g}x its start at step {w.step}",
                     "nothing in the model adds energy; " + self.advice("energy"))
        if w.step % DEPART_EVERY == 0:
            self.departures()

    def at_frame(self, objects):
        """At a stored frame: the overrun among all particles of different
        objects, ``objects`` (name, positions (n, dim))."""
        spacings = {obj.name: obj.spacing for obj in self.engine.world.objects}
        self.overrun(closest_between_objects(objects, spacings), "by")

    def overrun(self, closest, seen="at"):
        if closest is not None and closest[0] < OVERRUN:
            self.say("overrun", f"particles of '{closest[1]}' and '{closest[2]}' {closest[0]:.2f} l apart "
                     f"{seen} step {self.state.step}", "under a quarter of a lattice spacing: the contact is "
                     "overrun; " + self.advice("overrun"))

    def departures(self):
        """Objects entirely outside the extents stop being simulated."""
        engine, w = self.engine, self.engine.world
        for obj in engine.outside_objects():
            engine.depart(obj)
            self.say(f"left {obj.name}", f"'{obj.name}' left the extents at step {self.state.step} "
                     f"(t = {self.state.time:.6g})", "it is no longer simulated, and the frames from here on leave "
                     "it out" if len(w.objects) else "no object is left in the extents")

    def say(self, kind, short, detail):
        """Say ``short: detail`` once (``warn``); ``warnings[kind]`` keeps ``short`` for the summary."""
        if kind not in self.state.warnings:
            self.state.warnings[kind] = short
            if self.warn:
                self.warn(f"{short}: {detail}")
