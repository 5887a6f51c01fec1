"""``acme-sim SCENE --plan``: what a run will cost before it starts (thesis
ch. 7: "the most immediate drawback is the amount of time").

Nothing is stepped.  The world is built (ch. 2: ``model.build_world``, the
grids, no particle nodes), so the particle and spring counts are the run's
own.  Then:

* **memory**: ``BASE_BYTES`` (Python, numpy and this package loaded; more
  with numba) plus the engine's measured ``BYTES_PER_PARTICLE``, and
  ``FRACTURE_BYTES`` for each particle of a brittle object;
* **intervals** (ch. 4): in ``interval K`` mode exactly (N − 1)·K.  In
  ``frame_time T`` mode the timeline is foreseen: until the first contact
  (the nearest pair's gap over its closing speed, gravity included) the
  halving rule (4.5) sets t, never more than T; from then on the stable cap
  SAFETY·2/ω_max, ω² = 2·Σk·n/M of the stiffest object (the bumper springs
  of a contact stay under it, measured on Figure 7 and the sphere pairs);
* **wall time**: intervals × the cost of one, ``OVERHEAD`` + ``COST`` per
  particle, for each engine and path, measured by ``tools/bench.py`` on this
  project's machine (2 cores), besides the start, the build (``BUILD`` a
  particle) and the frames with their checkpoints (``PER_FRAME`` a particle), and
  for each brittle particle ``FRACTURE_COST`` an interval in contact.  Dents and
  friction cost more than the model knows (``tools/plan_check.py`` shows by how
  much on the shipped scenes).  The costs are an idle machine's:
  when the load average says the cores the run needs are taken (``busy``),
  the wall time says so (measured under load: 2.5-5x the estimate, 12x on
  the compiled path, whose threads wait for each other).

``estimate(prepared)`` returns a ``Plan``; ``Plan.lines()`` what ``--plan``
prints; ``Plan.short()`` the first progress line's summary.
"""

import math
import os
from dataclasses import dataclass, field

import numpy as np

from .. import timestep
from ..classes import UNDEFINED
from ..engines.vector import compiled
from ..model import fmt_bytes, memory_bytes
from ..objects import count_springs

BASE_BYTES = {"python": 36e6, "numpy": 36e6, "compiled": 160e6}   # VmHWM of small runs
# A brittle object's particles, on the numpy engine: the fracture's working arrays and the pieces
# it makes (measured: input/brittle_spheres.dat, 34,512 particles into 858 objects, peak 236 MB on
# the compiled path against the 188 MB of the same scene unbreakable).
FRACTURE_BYTES = 1.4e3
# Seconds per brittle particle per interval in contact: once the objects crack, the smoothed
# bumpers look at every particle of a cracked body and the pieces press on each other
# (measured: input/brittle_spheres.dat, 87 s for 468 intervals against 8 s for 309 unbreakable;
# ``tools/plan_check.py --unbreakable``).
FRACTURE_COST = {"python": 0.0, "numpy": 4.6e-6, "compiled": 4.6e-6}
# Seconds per particle per interval and per interval, on this project's 2-core machine (tools/bench.py:
# Figure 7 and the 20- and 60-cell sphere pairs in contact; tools/plan_check.py compares).
COST = {"python": 2.8e-5, "numpy": 2.0e-7, "compiled": 1.5e-7}
OVERHEAD = {"python": 1.0e-3, "numpy": 1.8e-3, "compiled": 1.5e-3}
FIRST_INTERVAL = {"python": 0.3, "numpy": 0.3, "compiled": 1.0}    # starting; loading the compiled kernels
BUILD = 1.1e-5          # seconds per particle to build the world and the engine's arrays
PER_FRAME = 2.3e-6      # seconds per particle per frame: the frame file and the checkpoint (60-cell pair)
HOUR = 3600.0
BUSY_MARGIN = 0.5       # load average over the cores left free for the run that makes the machine busy


@dataclass
class ObjectPlan:
    name: str
    cells: int
    spacing: float
    particles: int
    springs: int
    chosen: str = ""


@dataclass
class Plan:
    objects: list
    particles: int
    springs: int
    memory: float
    memory_limit: float
    intervals: int
    exact_intervals: bool
    wall: float
    path: str
    timeline: str
    warnings: list = field(default_factory=list)
    busy: str = ""                   # ``busy``: the load the wall time does not allow for, or ""

    def short(self):
        return (f"plan: {self.particles:,} particles, {self.springs:,} springs, "
                f"{'' if self.exact_intervals else '~'}{self.intervals:,} intervals, ~{_wall(self.wall)}"
                f"{' (' + self.busy + ')' if self.busy else ''}, ~{fmt_bytes(self.memory)}")

    def lines(self):
        out = [f"{'object':<16} {'cells':>6} {'spacing':>10} {'particles':>11} {'springs':>11}"]
        for o in self.objects:
            out.append(f"{o.name:<16} {o.cells:>6} {o.spacing:>10.4g} {o.particles:>11,} {o.springs:>11,}"
                       + (f"   {o.chosen}" if o.chosen else ""))
        out.append(f"{'total':<16} {'':>6} {'':>10} {self.particles:>11,} {self.springs:>11,}")
        out.append(f"memory    ~{fmt_bytes(self.memory)} (this machine: {fmt_bytes(self.memory_limit)})")
        out.append(f"intervals {'' if self.exact_intervals else '~'}{self.intervals:,}  ({self.timeline})")
        out.append(f"wall time ~{_wall(self.wall)} on the {self.path} path" + (f"; {self.busy}" if self.busy else ""))
        out += [f"warning: {w}" for w in self.warnings]
        return out


def busy(threads):
    """'the machine is busy (load L on C cores): expect longer' when the 1-minute
    load average leaves fewer than ``threads`` of this process's C cores free
    (with BUSY_MARGIN to spare), else '' (and '' where the system has no load average)."""
    try:
        load = os.getloadavg()[0]
    except (AttributeError, OSError):
        return ""
    cores = compiled.cores()
    if load < cores - min(threads, cores) + BUSY_MARGIN:
        return ""
    return f"the machine is busy (load {load:.1f} on {cores} core{'s' if cores != 1 else ''}): expect longer"


def _wall(seconds):
    if seconds < 60:
        return f"{seconds:.2g} s"
    if seconds < HOUR:
        return f"{seconds / 60:.2g} min"
    return f"{seconds / HOUR:.3g} h"


def _pow2_fraction(period, t):
    """The t the doubling and halving settle on: period/2^k ≤ t."""
    if t >= period:
        return period
    return period / 2.0 ** math.ceil(math.log2(period / t) - 1e-12)


def _time_to_close(sep, closing, accel):
    """When a gap ``sep`` closes at speed ``closing`` and acceleration ``accel``
    (both toward each other): sep = closing·t + ½·accel·t², or inf if never.
    Numbers or arrays alike."""
    sep, closing, accel = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (sep, closing, accel)))
    with np.errstate(divide="ignore", invalid="ignore"):
        rooted = (-closing + np.sqrt(np.maximum(closing * closing + 2 * accel * sep, 0.0))) / accel
        coasting = np.where(closing > 0, sep / closing, math.inf)
    out = np.where(accel > 0, rooted, coasting)
    return float(out) if out.ndim == 0 else out


def _first_contact(world):
    """The time until the first pair of objects that can touch closes its gap
    (their boxes' separation less d_t), at the start velocities and gravity."""
    objs = list(world.objects)
    g = np.array(world.gravity, dtype=float)
    boxes = [o.grid.nodes(o.grid.cell != UNDEFINED)[1] for o in objs]
    lo = np.array([b.min(0) for b in boxes])
    hi = np.array([b.max(0) for b in boxes])
    v = np.array([o.spec.velocity for o in objs], dtype=float)
    fixed = np.array([o.fixed for o in objs])
    if any(any(o.spec.spin) for o, f in zip(objs, fixed) if not f):
        return 0.0                           # a spinning object's springs act from the start
    best = math.inf
    if world.scene.boundary != "open":       # the walls: the box's gap to the extents along v and g
        free = ~fixed
        for gap, sign in ((lo[free] - np.array(world.lo), -1.0), (np.array(world.hi) - hi[free], 1.0)):
            sep = gap - world.d_t
            if (sep <= 0).any():
                return 0.0
            best = min(best, float(np.min(_time_to_close(sep, sign * v[free], sign * g), initial=math.inf)))
    n = len(objs)
    for i in range(n - 1):                   # every pair (i, j > i), a row at a time
        j = np.arange(i + 1, n)
        j = j[~(fixed[i] & fixed[j])]        # two fixed objects never meet
        if len(j) == 0:
            continue
        gap = np.maximum(lo[j] - hi[i], lo[i] - hi[j])
        axis = np.argmax(gap, axis=1)
        rows = np.arange(len(j))
        sep = gap[rows, axis] - world.d_t
        if (sep <= 0).any():
            return 0.0
        side = np.where(lo[j, axis] - hi[i, axis] >= lo[i, axis] - hi[j, axis], 1.0, -1.0)
        closing = side * (v[i, axis] - v[j, axis])
        g_i = 0.0 if fixed[i] else g[axis]
        accel = side * (g_i - np.where(fixed[j], 0.0, g[axis]))
        best = min(best, float(_time_to_close(sep, closing, accel).min()))
    return best


def _intervals(sim):
    world, run = sim.world, sim.settings
    frames = run.frames
    if not run.frame_time:
        n = (frames - 1) * run.interval
        return n, True, f"interval {run.interval}: (frames - 1) x {run.interval}", n
    period = run.frame_time
    total = (frames - 1) * period
    movable = [o for o in world.objects if not o.fixed]
    if not movable or total <= 0:
        return 0, False, "nothing moves", 0
    omega2 = max(timestep.omega2_bound(o.k_sum_max, o.n_particles, o.mass) for o in movable)
    cap = timestep.stability_cap(omega2)          # a contact's bumpers stay under this bound (measured)
    velocities = [o.spec.velocity for o in world.objects]
    s_max = timestep.velocity_spread(velocities)
    d_min = min(o.spacing for o in world.objects)
    rule = world.fraction * d_min / s_max if s_max > 0 else math.inf
    t_free = _pow2_fraction(period, rule)
    t_contact = min(cap, rule, period)
    t_c = min(_first_contact(world), total)
    if run.methods.get("timestep") != "stable":
        t_contact = t_free
    g = math.sqrt(sum(x * x for x in world.gravity))
    if g and math.isfinite(t_c):
        # (4.5) with s_max growing under gravity: as many intervals as p·d_min fits in the fall,
        # each t a power-of-two fraction (√2 smaller than the rule's on average).
        fall = s_max * t_c + 0.5 * g * t_c * t_c
        free = max(t_c / t_free, math.sqrt(2.0) * fall / (world.fraction * d_min))
    else:
        free = t_c / t_free
    n = free + (total - t_c) / t_contact
    capped = run.methods.get("timestep") == "stable" and cap <= min(rule, period)
    why = (f"{t_c:.3g} s to the first contact in intervals of {t_free:.3g}, then {total - t_c:.3g} s in intervals "
           f"of {t_contact:.3g}{' (the stable cap)' if capped else ''}" if t_c < total
           else f"no contact foreseen; intervals of {t_free:.3g}")
    return int(round(n)), False, why, int(round((total - t_c) / t_contact))


def estimate(sim):
    """The plan of a run before it steps: ``sim`` a ``simulation.prepare``'s
    ``Prepared`` (the world, no engine: ``--plan``) or a ``Simulation``."""
    world = sim.world
    chosen = {c.name: c for c in sim.resolution}
    objs = []
    for o in world.objects:
        c = chosen.get(o.name)
        objs.append(ObjectPlan(o.name, o.spec.cells, o.spacing, o.n_particles, count_springs(o.grid, o.directions),
                               f"cells auto: {c.rule}" if c and c.auto else ""))
    path = sim.kernels if sim.settings.engine == "numpy" else "python"
    bpp = sim.engine_class.BYTES_PER_PARTICLE
    particles = sum(o.particles for o in objs)
    brittle = sum(o.n_particles for o in world.objects
                  if o.spec.fracture or o.spec.strength is not None or o.spec.toughness is not None)
    memory = BASE_BYTES[path] + bpp * particles + (FRACTURE_BYTES * brittle if path != "python" else 0)
    intervals, exact, why, in_contact = _intervals(sim)
    frames = sim.settings.frames
    wall = (FIRST_INTERVAL[path] + particles * (BUILD + frames * PER_FRAME)
            + intervals * (OVERHEAD[path] + particles * COST[path]) + in_contact * brittle * FRACTURE_COST[path])
    limit = memory_bytes()
    warnings = []
    if memory > 0.8 * limit:
        warnings.append(f"the run needs ~{fmt_bytes(memory)}, more than 80% of this machine's {fmt_bytes(limit)}")
    if wall > HOUR:
        warnings.append(f"the run will take ~{_wall(wall)}")
    for c in chosen.values():
        if c.warning:
            warnings.append(f"'{c.name}': {c.warning}")
    threads = (sim.settings.threads or compiled.free_cores()) if path == "compiled" else 1
    return Plan(objs, particles, sum(o.springs for o in objs), memory, limit, intervals, exact, wall, path, why,
                warnings, busy(threads))

