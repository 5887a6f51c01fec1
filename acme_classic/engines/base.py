"""The one small interface both steppers keep.

An engine steps a ``model.World`` (what the world is) one time interval at a
time, keeping what it is doing in its own form plus a ``state.RunState``:

    engine = LinkedEngine(world)           # evaluates the forces at t = 0
    dt = engine.advance(t_start, t_left)   # one interval (ch. 4 timestep inside)
    engine.state.time, engine.state.step   # the run's counters
    m = engine.measure()                   # energies, momentum, counts (stats.csv)
    engine.frame_objects()                 # (name, colour, positions) per object
    engine.sync()                          # particle nodes hold the current state

``advance`` returns the interval's t.  Between calls the world's particle
nodes may lag behind the engine's own state (the numpy engine keeps arrays);
``sync`` brings them up to date (making them if need be) for code that reads
them.  An engine tells its ``observer`` (``observer.Observer``) what the
algorithms do; ``acme-sim --trace`` passes a ``trace.Tracer``.
"""

import math
from dataclasses import dataclass

from .. import checks, sleep, timestep
from ..observer import NULL
from ..sleep import Sleeper
from ..state import RunState


@dataclass
class Measure:
    """Scene-wide quantities at the current time (the columns of docs/FORMATS.md, 'stats.csv')."""

    kinetic: float
    potential: float          # elastic: springs and bumper springs
    gravitational: float
    momentum: tuple
    objects: int
    particles: int
    springs: int
    colliding_pairs: int
    affected: int



class Engine:
    """Base class: the interface, the method choices every engine reads, the
    chapter 4 inputs and the interval's order of steps.

    An engine supplies ``activity()`` (each object's ``state.Activity``),
    ``evaluate()`` (forces at the current positions, into ``self.summary``,
    a ``state.ForceSummary``), ``_update``, ``_kick``,
    ``_mark_newly_affected``, ``measure_motion`` (``self.kinetic``,
    ``self.s_max``), ``_gravitational``, ``measure``, ``frame_objects``,
    ``sync`` and ``particle_state``."""

    name = "base"
    BYTES_PER_PARTICLE = 3000      # resident memory per particle, for the scene's memory check

    def __init__(self, world, observer=NULL):
        self.world = world
        self.observer = observer
        self.state = RunState()
        self.verlet, self.hysteretic, self.stable = world.use.verlet, world.use.hysteretic, world.use.stable
        self.sleeper = Sleeper(self) if world.use.sleep else None

    def activity(self):
        """[(object, state.Activity)] for every object in the list."""
        raise NotImplementedError

    def timestep_inputs(self):
        """d_min, d_max, s_max, k_max, m_min (ch. 4) and ω_max² for the cap.

        ``springs_act`` says whether any movable particle is affected and
        ``contact_gap`` how far the nearest new contact is (see
        ``timestep.choose_timestep``).
        """
        w = self.world
        s = self.summary
        d_min, d_max = s.d_min, s.d_max
        k_max, m_min, omega2 = 0.0, math.inf, 2.0 * s.k_particle_max
        springs_act = False
        activity = self.activity()
        for obj, act in activity:
            if act.n_affected < obj.n_particles:
                d_min = min(d_min, obj.spacing)     # unaffected springs are at rest
                d_max = max(d_max, obj.spacing)
            # (4.4): the thesis compares "the spring constants of the objects", k = Y·l;
            # the stable rule the stiffest constant in use.
            k_max = max(k_max, obj.material.k_max if self.stable else obj.material.bumper_comp)
            if not obj.fixed:
                m_min = min(m_min, obj.particle_mass)
                springs_act = springs_act or act.springs_act
        if not math.isfinite(m_min):
            m_min = 1.0
        for obj, _ in activity:
            if not obj.fixed:
                omega2 = max(omega2, timestep.omega2_bound(obj.k_sum_max, obj.n_particles, obj.mass))
        gravity = math.sqrt(sum(x * x for x in w.gravity))
        return timestep.TimestepInputs(d_min, d_max, self.s_max, k_max, m_min, gravity, omega2,
                                       springs_act, s.contact_gap)

    def advance(self, t_start, t_left=math.inf):
        """One time interval, in the thesis's order; returns its t.

        (ch. 4) t from the halving rule; (5.5)-(5.6) the update; the forces at
        the new positions (ch. 3, ch. 5); the second half kick of velocity
        Verlet; marking newly affected particles (ch. 5).
        """
        w, state = self.world, self.state
        inputs = self.timestep_inputs()
        dt, trials, why = timestep.choose_timestep(inputs, t_start, w.fraction, self.stable, t_left)
        self.observer.step_started(state.step + 1)
        self.observer.timestep(w, inputs, dt, trials, why)
        kick = 0.5 * dt if self.verlet else dt
        sleeper = self.sleeper
        self._update(dt, kick)
        if sleeper and sleeper.asleep:
            sleeper.place(state.time + dt)         # sleeping objects move as rigid bodies (sleep.py)
        self.evaluate(dt)
        if self.verlet:
            self._kick(kick)
        if sleeper and sleeper.asleep:
            sleeper.place(state.time + dt)
        self._mark_newly_affected()
        self.measure_motion()
        state.time += dt
        state.step += 1
        state.dt = dt
        if sleeper and sleeper.check(state.time):
            self.measure_motion()
        return dt

    def wake_touched(self):
        """Inside ``evaluate``, once the contacts are known and before the
        internal springs are worked: wake the sleeping objects in contact, so
        their springs are worked in this evaluation already (``sleep.py``)."""
        if self.sleeper and self.sleeper.asleep:
            self.sleeper.wake_touched()

    def sleeping_particles(self):
        """Particles of sleeping objects now (``sleeping`` in docs/FORMATS.md, 'stats.csv')."""
        return self.sleeper.sleeping_particles() if self.sleeper else 0

    def frozen_energy(self):
        """The elastic energy held in the shapes of sleeping objects (their
        springs are not worked, so the force pass does not count it)."""
        return self.sleeper.frozen_energy() if self.sleeper else 0.0

    def potential(self):
        """Elastic energy of every spring and bumper (``potential`` in docs/FORMATS.md, 'stats.csv')."""
        return self.summary.energy + self.frozen_energy()

    def scene_energy(self):
        """Kinetic + elastic energy now (gravity's left out: its zero is arbitrary)."""
        return self.kinetic + self.potential()

    def freeze_out(self, energy):
        """An object fell asleep after the last evaluation worked its springs:
        their ``energy`` is now frozen in its shape (``sleep``), not in the pass."""
        self.summary.energy -= energy

    # -- objects that leave the extents ----------------------------------------------
    def outside_objects(self):
        """Movable objects whose every particle is outside the extents."""
        w = self.world
        out = []
        for obj, _ in self.activity():
            if obj.fixed or checks.inside(self.first_position(obj), w.lo, w.hi):
                continue                          # (one particle inside: the object has not left)
            if checks.outside(self.object_state(obj)[1], w.lo, w.hi):
                out.append(obj)
        return out

    def depart(self, obj):
        """``obj`` stops being simulated: it leaves the object list (and the
        voxel lists), so it no longer sets the interval nor appears in frames."""
        w = self.world
        if w.voxels is not None:
            w.voxels.remove_object(obj)
        w.objects.remove(obj)
        if self.sleeper:
            self.sleeper.forget(obj)
        if not w.objects:                  # nothing left: no interval will measure it again
            self.kinetic = 0.0
            self.summary.energy = 0.0

    # -- what the Sleeper (sleep.py) asks of an engine ------------------------------
    def object_state(self, obj):
        """(masses (n,), positions (n, dim), velocities (n, dim)) of one object, copies."""
        raise NotImplementedError

    def set_object_state(self, obj, x, v):
        raise NotImplementedError

    def rigid_motion(self, obj):
        """(M, largest extent, ``sleep.rigid_motion``'s (c, V, L, I, ω, K_int))
        of ``obj`` now: what the sleep check weighs."""
        m, x, v = self.object_state(obj)
        return float(m.sum()), sleep.extent(x), sleep.rigid_motion(m, x, v)

    def first_position(self, obj):
        """The position (dim,) of ``obj``'s first particle (None: it has none)."""
        raise NotImplementedError

    def object_spring_energy(self, obj):
        """The elastic energy of ``obj``'s springs now (what falling asleep freezes)."""
        raise NotImplementedError

    def unaffect(self, obj):
        """Every particle of ``obj`` back to its unaffected class (it fell asleep)."""
        raise NotImplementedError

    def affect_all(self, obj):
        """Every particle of ``obj`` affected (a turning object woke)."""
        raise NotImplementedError

    def _update(self, dt, kick):
        """(5.5) p <- p + v t + a t^2 / 2 ; (5.6) v <- v + a * kick, movable particles."""
        raise NotImplementedError

    def _kick(self, kick):
        """v <- v + a * kick (velocity Verlet's second half)."""
        raise NotImplementedError

    def energy(self):
        """Total energy now (kinetic + elastic + gravitational): the
        instability check's measure (docs/FORMATS.md, 'What the commands write':
        exit status 3)."""
        return self.kinetic + self.potential() + self._gravitational()

    def measure(self):
        raise NotImplementedError

    def frame_objects(self, full=False):
        """(name, colour, positions) of every object in the list, for a frame;
        ``full``: (name, colour, positions, velocities, classes, particle ids)."""
        raise NotImplementedError

    def mark_all_affected(self):
        """Every movable particle affected, as the marking (ch. 5) reaches
        after about as many intervals as an object is cells across (benchmarks)."""
        raise NotImplementedError

    def sync(self):
        """Bring the world's particle nodes up to date (nothing to do here)."""

    def particle_state(self, pid):
        """(position, velocity) of particle ``pid`` now, without a full sync."""
        raise NotImplementedError
