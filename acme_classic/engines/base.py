"""The one small interface both steppers keep.

An engine steps a ``model.World`` one time interval at a time:

    engine = LinkedEngine(world)       # evaluates the forces at t = 0
    dt = engine.advance(t_start, t_left)   # one interval (ch. 4 timestep inside)
    m = engine.measure()               # energies, momentum, counts (SPEC §3)
    engine.sync()                      # particle nodes hold the current state

``advance`` returns the interval's t.  Between calls the world's particle
nodes may lag behind the engine's own state (the numpy engine keeps arrays);
``sync`` brings them up to date before frames are written from them.
"""

from dataclasses import dataclass


@dataclass
class Measure:
    """Scene-wide quantities at the current time (SPEC §3 columns)."""

    kinetic: float
    potential: float          # elastic: springs and bumper springs
    gravitational: float
    momentum: tuple
    objects: int
    particles: int
    springs: int
    colliding_pairs: int
    affected: int

    @property
    def total(self):
        return self.kinetic + self.potential + self.gravitational


class Engine:
    """Base class: the interface, and the method choices every engine reads."""

    name = "base"

    def __init__(self, world):
        self.world = world
        self.verlet = world.methods["integrator"] == "verlet"
        self.hysteretic = world.methods["damping"] == "hysteretic"
        self.stable = world.methods["timestep"] == "stable"

    def advance(self, t_start, t_left):
        raise NotImplementedError

    def measure(self):
        raise NotImplementedError

    def sync(self):
        """Bring the world's particle nodes up to date (nothing to do here)."""

    def state(self, pid):
        """(position, velocity) of particle ``pid`` now, without a full sync."""
        raise NotImplementedError
