"""What a world is *doing*, apart from what it is (``model.World``: the
objects' lattices, materials and constants, fixed at the build).

Three records hold everything a run changes, and nothing else does:

* ``RunState``: the run's counters (time, step, the last interval, springs
  broken and dented, bodies cracked, energy dropped by sleep, the pieces
  named so far) and the run loop's own (the next starting interval, the
  first interval, the energies the instability check compares, the
  warnings said, the last frame stored).
* ``State``: every particle's position, velocity, acceleration, class and
  Σk, every spring's life, δ_m and rest length, the object list (which
  particles each object and piece holds, in list order), the sleeping
  objects, the last force evaluation's summary and the fracture events not
  yet taken.  Particles are indexed by id (``N`` of them: every particle
  the scene created), springs by (particle id, half direction d): the
  spring from particle i in direction ``directions[2·d]`` (a positive
  offset, so i is the spring's first end).
* ``ContactState``: the contacts' history between intervals, keyed alike in
  both engines: the point bumpers' δ_m and young rest lengths (a pair of
  particle ids), the smoothed bumpers' δ_m, offset and friction stretch
  (particle id, body), the core bumpers' δ_m and rest (a pair), the wall
  bumpers' δ_m and stretch (particle id, axis, side).

Each engine steps the world in its own working form (the linked engine's
particle nodes and dicts, the numpy engine's arrays over the objects'
grids) and writes it to these records (``Engine.record``) or reads it back
from them (``Engine.restore``): a checkpoint is the three records
(``checkpoint``), and a run resumed from one goes on to the bit.
``Activity`` is what the chapter 4 timestep needs of each object,
``ForceSummary`` what one force evaluation saw (both engines fill one).
"""

import math
from dataclasses import dataclass, field

import numpy as np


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
    # the run loop's (simulation.Simulation)
    t_next: float = 1.0             # the next interval's starting t (ch. 4: twice the last one)
    dt_first: float = 0.0           # the first interval's t (an interval shrunk to nothing: unstable)
    energy_start: float = 0.0
    energy_ref: float = 0.0         # the largest |energy| of the first interval (runaway check)
    warnings: dict = field(default_factory=dict)      # kind -> the short text said, in the order said
    frame: int = -1                 # the last frame stored

    def when(self, dt):
        """(step, time) of the interval of length ``dt`` being stepped now."""
        return self.step + 1 if dt else self.step, self.time + dt

    def to_json(self):
        d = dict(self.__dict__)
        d["cracked"] = sorted(self.cracked)
        d["pieces"] = [list(p) for p in self.pieces]
        d["warnings"] = list(self.warnings.items())
        return d

    @classmethod
    def from_json(cls, d):
        d = dict(d)
        d["cracked"] = set(d["cracked"])
        d["pieces"] = [tuple(p) for p in d["pieces"]]
        d["warnings"] = dict(d["warnings"])
        return cls(**d)


@dataclass
class Activity:
    """One object's motion as the timestep sees it (per interval)."""

    n_affected: int = 0
    colliding: bool = False

    @property
    def springs_act(self):
        """Some particle of the object gets internal or bumper forces."""
        return self.n_affected > 0 or self.colliding


class ForceSummary:
    """What one force evaluation saw, for the timestep (ch. 4) and the stats.
    Both engines fill one."""

    __slots__ = ("d_min", "d_max", "energy", "k_particle_max", "bumpers", "contact_gap", "closest")

    def __init__(self):
        self.contact_gap = math.inf  # how far the nearest new contact is from starting
        self.d_min = math.inf       # over axial springs evaluated and collision pairs
        self.d_max = 0.0            # over axial springs evaluated
        self.energy = 0.0           # elastic energy, springs and bumpers
        self.k_particle_max = 0.0   # max over particles of Σ k / m (bumpers included)
        self.bumpers = 0
        self.closest = None         # (d / l, name, name): the nearest two particles of different objects

    def to_json(self):
        return {k: getattr(self, k) for k in self.__slots__}

    @classmethod
    def from_json(cls, d):
        summary = cls()
        for k, v in d.items():
            setattr(summary, k, tuple(v) if k == "closest" and v is not None else v)
        return summary


@dataclass
class ObjectRecord:
    """One object of the object list: its name, ids, mass, the ids of its
    particles and of its peripheral particles in list order, its activity."""

    name: str
    oid: int
    body: int
    mass: float
    k_sum_max: float
    members: list
    peripherals: list
    colliding: bool = False

    def to_json(self):
        return dict(self.__dict__)


@dataclass
class Asleep:
    """A sleeping object's rigid motion (``sleep.Asleep``'s fields)."""

    oid: int
    arrays: dict                    # name -> numpy array (c0, V, r0, L, omega, g, I0_inv, R)
    scalars: dict                   # t0, t_R, frozen


@dataclass
class State:
    """Particles by id, springs by (id, half direction), and the object list."""

    pos: np.ndarray                 # (N, dim) float64
    vel: np.ndarray                 # (N, dim)
    acc: np.ndarray                 # (N, dim)
    cls: np.ndarray                 # (N,) int8 (``classes``)
    ksum: np.ndarray                # (N,) Σ k_extn of each particle's springs
    alive: np.ndarray               # (N, D) bool
    dm: np.ndarray = None           # (N, D) δ_m (damping hysteretic)
    rest: np.ndarray = None         # (N, D) rest lengths (when something dents)
    objects: list = field(default_factory=list)       # ObjectRecord, in object-list order
    next_oid: int = 0
    summary: dict = field(default_factory=dict)       # the last ``ForceSummary``
    asleep: list = field(default_factory=list)        # Asleep
    quiet_since: dict = field(default_factory=dict)   # object id -> time its ringing fell below the bounds
    sleep_steps: int = 0
    events: dict = field(default_factory=dict)        # fracture events not yet taken (``fracture.SpringCheck``)
    extra: dict = field(default_factory=dict)         # an engine's own (the linked engine's voxel lists' order)


class Table:
    """Keyed rows: ``keys`` (K, width) int64 sorted lexicographically, and
    columns of K values (or K × dim)."""

    def __init__(self, keys, **columns):
        keys = np.asarray(keys, dtype=np.int64)
        order = np.lexsort(keys.T[::-1]) if len(keys) else np.zeros(0, np.int64)
        self.keys = keys[order]
        self.columns = {k: np.asarray(v, dtype=np.float64)[order] for k, v in columns.items()}

    @classmethod
    def from_dict(cls, rows, names, width):
        """From {key tuple: value tuple (one per name; a sequence for a vector column)}."""
        keys = np.array(list(rows), dtype=np.int64).reshape(-1, width)
        values = list(rows.values())
        return cls(keys, **{n: np.array([v[i] for v in values], dtype=np.float64) for i, n in enumerate(names)})

    def to_dict(self, names):
        """{key tuple: value tuple} (floats; vector columns as tuples)."""
        out = {}
        for i, key in enumerate(self.keys.tolist()):
            out[tuple(key)] = tuple(_scalar(self.columns[n][i]) for n in names)
        return out

    def __len__(self):
        return len(self.keys)


def _scalar(x):
    return tuple(x.tolist()) if np.ndim(x) else float(x)


CONTACT_TABLES = {             # name -> (key width, columns)
    "bumpers": (2, ("dm",)),
    "young": (2, ("rest",)),
    "smooth": (2, ("dm", "offset", "xi", "held")),
    "cores": (2, ("dm", "rest")),
    "walls": (3, ("dm", "xi", "held")),
}


@dataclass
class ContactState:
    """The contacts' history between intervals, keyed alike in both engines
    (``CONTACT_TABLES``): bumpers (id, id) δ_m, young (id, id) rest, smooth
    (id, body) δ_m, offset, ξ, cores (id, id) δ_m, rest, walls (id, axis,
    side) δ_m, ξ.  A pair's ids are in increasing order; ``held`` is 1 where
    a friction stretch is kept (0: none, whatever ξ says)."""

    tables: dict = field(default_factory=dict)        # name -> Table

    def table(self, name):
        width, columns = CONTACT_TABLES[name]
        return self.tables.get(name) or Table(np.zeros((0, width), np.int64),
                                              **{c: np.zeros(0) for c in columns})
