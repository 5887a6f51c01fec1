"""What a world is doing, apart from what it is (``model.World``).

``RunState`` holds the counters of a run: the simulated time, the number of
intervals stepped, the last interval's t, and the springs broken and dented
since the start (SPEC §3 ``broken``, ``dented``), and which of the scene's
objects (bodies, with all their pieces) have cracked.  Each engine owns one; the
per-particle state (positions, velocities, accelerations, classes) lives in
the engine's own form: the particle nodes for the linked engine, arrays for
the numpy engine.  ``Activity`` is what the chapter 4 timestep needs to know
of each object's motion: how many of its particles are affected, and
whether it is in a collision.
"""

from dataclasses import dataclass, field


@dataclass
class RunState:
    time: float = 0.0
    step: int = 0
    dt: float = 0.0
    broken: int = 0
    dented: int = 0
    cracked: set = field(default_factory=set)      # bodies (scene objects) that have lost a spring
    sleep_dropped: float = 0.0      # internal kinetic energy removed when objects fell asleep (sleep.py)
    piece_count: dict = field(default_factory=dict)   # scene object name -> pieces named after it so far
    pieces: list = field(default_factory=list)        # (name, parent, step, time, particles) per piece made

    def when(self, dt):
        """(step, time) of the interval of length ``dt`` being stepped now."""
        return self.step + 1 if dt else self.step, self.time + dt


@dataclass
class Activity:
    """One object's motion as the timestep sees it (per interval)."""

    n_affected: int = 0
    colliding: bool = False

    @property
    def springs_act(self):
        """Some particle of the object gets internal or bumper forces."""
        return self.n_affected > 0 or self.colliding
