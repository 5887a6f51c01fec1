"""Chapter 2, "Defining Objects": objects, the doubly linked object list,
particle nodes and springs.

Once the cookie-cutter grid is classified (``creation``), the object is
*defined* (``define_object``): it gets its material (``materials``), its
particle count, its particles' mass (the object's mass divided by the count)
and its directions of neighbours.  ``define_particles`` then does what the
thesis's definition does literally: the grid becomes a doubly linked list of
particle nodes, the peripheral particles are threaded on a list of their own,
and every node gets pointers to its neighbours and the lengths of the springs
to them.  A node holds what the thesis's node holds (position, velocity,
acceleration, class, spring lengths): the nodes are the linked engine's
working form of ``state.State`` (``nodes.nodes_record`` and
``restore_nodes`` write them to it and back).  The numpy engine keeps the
particles as arrays over the grid instead and makes nodes only when the
literal fracture code needs them.  After this, "the control data,
object extents, grid size, and even object identification number can be
forgotten": everything that happens is done to particles and springs.

Glossary (the thesis's symbols, used throughout the package)

    l        initial particle separation of an object (grid spacing)
    k        spring constant, k = Y·l (5.1); ``k_comp`` in compression
    k_extn   k_comp / e² (5.9), e the coefficient of restitution
    d_t      collision tolerance: the largest particle separation of all
             objects (ch. 3); the equilibrium length of two bumper springs
    d_min    smallest separation of two particles (ch. 4)
    d_max    largest separation of two particles (ch. 4)
    s_max    largest relative speed of two particles (ch. 4)
    p        ``fraction``: no particle may move more than p·d_min per interval

Particle classifications: ``classes``.

Deviation: the thesis stores the spring lengths in the particle node, one
per neighbour.  Here each node's ``springs[d]`` points at one ``Spring``
record shared by both ends, so a dent changes both ends at once and a
hysteretic spring keeps one state.

Deviation (``springs diagonal``, the default): besides the thesis's four (2D)
or six (3D) axial neighbours a node also points at its face-diagonal and, in
3D, body-diagonal neighbours.  Direction slots come in pairs (d, d ^ 1) that
point opposite ways; the axial ones come first.  Constants are chosen so
Young's modulus along the axes is still Y (``materials.lattice_constants``).
"""

import itertools
import math

import numpy as np

from . import classes
from .classes import INTERIOR, PERIPHERAL, UNDEFINED
from .materials import material_of, rest_length


def directions(dim, diagonal):
    """Neighbour offsets: axial first, then diagonals; slot d ^ 1 is -d."""
    axial = []
    for axis in range(dim):
        unit = [0] * dim
        unit[axis] = 1
        axial += [tuple(unit), tuple(-u for u in unit)]
    if not diagonal:
        return axial
    diag = []
    seen = set()
    for off in itertools.product((-1, 0, 1), repeat=dim):
        nonzero = sum(1 for o in off if o)
        if nonzero < 2 or off in seen:
            continue
        neg = tuple(-o for o in off)
        seen.update((off, neg))
        diag.append((nonzero, off, neg))
    diag.sort(key=lambda t: t[0])           # face diagonals, then body diagonals
    for _, off, neg in diag:
        diag_pair = (off, neg) if off > neg else (neg, off)
        axial += list(diag_pair)
    return axial


def order_of(off):
    """Neighbour order of an offset: 1 axial, 2 face diagonal, 3 body diagonal."""
    return sum(1 for o in off if o)


class Spring:
    """A spring between particles ``a`` and ``b`` (a before b in the list).

    ``rest`` is the current equilibrium length l_i (dents change it), ``rest0``
    the length at creation (fractures are measured from it:
    docs/FORMATS.md, 'Object blocks'),
    ``dm`` the hysteretic turning point δ_m (0: none).
    """

    __slots__ = ("a", "b", "da", "rest", "rest0", "k_comp", "k_extn", "axial", "dm")

    def __init__(self, a, b, da, rest, k_comp, k_extn, axial):
        self.a, self.b, self.da = a, b, da
        self.rest = self.rest0 = rest
        self.k_comp, self.k_extn = k_comp, k_extn
        self.axial = axial
        self.dm = 0.0


class Particle:
    """A node of an object's doubly linked particle list (ch. 2).

    ``prev``/``next``: particle list; ``next_peripheral``: the object's
    peripheral list; ``vprev``/``vnext``/``voxel``: the voxel list it sits in
    (ch. 3); ``neighbours[d]`` and ``springs[d]`` per direction slot d;
    ``cls`` its classification (``classes``).
    """

    __slots__ = ("id", "obj", "prev", "next", "next_peripheral", "pos", "vel", "acc",
                 "cls", "neighbours", "springs", "mass", "index",
                 "vprev", "vnext", "voxel", "k_sum")

    def __init__(self, pid, obj, pos, vel, mass, index, cls, slots):
        self.id = pid
        self.obj = obj
        self.prev = self.next = self.next_peripheral = None
        self.pos = list(pos)
        self.vel = list(vel)
        self.acc = [0.0] * len(pos)
        self.cls = cls
        self.neighbours = [None] * slots
        self.springs = [None] * slots
        self.mass = mass
        self.index = index
        self.vprev = self.vnext = self.voxel = None
        self.k_sum = 0.0            # Σ k_extn of its springs (Gershgorin bound)


class SimObject:
    """An object of the scene: what it is (material, lattice, mass) and, once
    ``define_particles`` has made them, its particle lists."""

    def __init__(self, spec, oid, grid, material, directions_, first_pid, n_particles, n_peripheral):
        self.spec = spec
        self.name = spec.name
        self.id = oid
        self.color = spec.color
        self.mass = spec.mass
        self.fixed = spec.fixed
        self.friction = spec.friction            # μ (``friction.slip``)
        self.material = material
        self.grid = grid                         # the cookie-cutter grid it was cut from
        self.spacing = grid.spacing              # l
        self.dim = grid.dim
        self.directions = directions_
        self.first_pid = first_pid               # particle ids: first_pid .. in grid C order
        self.body = oid                          # the scene object it is (a piece: its parent's)
        self.n_particles = n_particles
        self.n_peripheral = n_peripheral
        self.k_sum_max = 0.0                     # max over particles of Σ k_extn
        self.prev = self.next = None             # object list
        self.head = self.tail = None             # particle list
        self.peripheral_head = None              # peripheral list
        self.peripheral_tail = None

    @classmethod
    def piece(cls, original, name, oid, mass, k_sum_max):
        """A new object of ``original``'s lattice, material and colour (a
        piece of it after a fracture, or an object a checkpoint records),
        with empty particle lists: the caller gives it its particles."""
        obj = cls.__new__(cls)
        obj.__dict__.update(original.__dict__)
        obj.name, obj.id, obj.mass, obj.k_sum_max = name, oid, mass, k_sum_max
        obj.prev = obj.next = obj.head = obj.tail = None
        obj.peripheral_head = obj.peripheral_tail = None
        obj.n_particles = obj.n_peripheral = 0
        return obj

    @property
    def particle_mass(self):
        """m: every particle of an object has the same mass, M / n."""
        return self.mass / self.n_particles

    @property
    def inverse_mass(self):
        """1/m = n / M, what the force passes multiply by."""
        return self.n_particles / self.mass

    @property
    def wave_speed(self):
        """c = l·√(k/m) of the object's lattice, k = Y·l (5.1): the speed of a
        wave along its axial springs."""
        return lattice_wave_speed(self.spacing, self.material.bumper_comp, self.n_particles, self.mass)

    def append(self, particle):
        particle.prev = self.tail
        if self.tail is None:
            self.head = particle
        else:
            self.tail.next = particle
        self.tail = particle
        self.n_particles += 1

    def append_peripheral(self, particle):
        """Thread ``particle`` on the end of the peripheral list."""
        particle.next_peripheral = None
        if self.peripheral_tail is None:
            self.peripheral_head = particle
        else:
            self.peripheral_tail.next_peripheral = particle
        self.peripheral_tail = particle
        self.n_peripheral += 1

    def particles(self):
        p = self.head
        while p is not None:
            yield p
            p = p.next

    def peripherals(self):
        p = self.peripheral_head
        while p is not None:
            yield p
            p = p.next_peripheral

    def springs(self):
        """Every spring once (from its ``a`` end)."""
        for p in self.particles():
            for d, s in enumerate(p.springs):
                if s is not None and s.a is p and s.da == d:
                    yield s


class ObjectList:
    """The doubly linked list of objects (ch. 2)."""

    def __init__(self):
        self.head = self.tail = None
        self.count = 0

    def insert(self, obj, after=None):
        """Insert ``obj`` after ``after``, or at the head when ``after`` is None."""
        obj.prev = after
        obj.next = self.head if after is None else after.next
        if obj.next is not None:
            obj.next.prev = obj
        else:
            self.tail = obj
        if after is None:
            self.head = obj
        else:
            after.next = obj
        self.count += 1

    def append(self, obj):
        """Insert ``obj`` at the end of the list."""
        self.insert(obj, after=self.tail)

    def remove(self, obj):
        if obj.prev is None:
            self.head = obj.next
        else:
            obj.prev.next = obj.next
        if obj.next is None:
            self.tail = obj.prev
        else:
            obj.next.prev = obj.prev
        obj.prev = obj.next = None
        self.count -= 1

    def __iter__(self):
        obj = self.head
        while obj is not None:
            nxt = obj.next
            yield obj
            obj = nxt

    def __len__(self):
        return self.count


def spin_velocity(spin, r):
    """ω × r: the velocity a spin gives a particle at offset ``r`` (its
    components, numbers or arrays) from the centroid; in 2D ω is one number."""
    if len(r) == 2:
        w = spin[0]
        return [-w * r[1], w * r[0]]
    wx, wy, wz = spin
    return [wy * r[2] - wz * r[1], wz * r[0] - wx * r[2], wx * r[1] - wy * r[0]]


def lattice_wave_speed(spacing, k, particles, mass):
    """c = l·√(k/m), m = M/n: the speed of a wave along a lattice's axial springs
    (``SimObject.wave_speed``; ``resolution`` asks it of grids not yet objects)."""
    return spacing * math.sqrt(k * (particles / mass))


def lattice_k_sums(occupied, dirs, k_extn):
    """Σ k_extn over each grid node's springs (the Gershgorin bound of the
    stable timestep), from the occupancy alone.

    The sum is taken in the order ``define_particles`` creates the springs
    (nodes in C order, each creating its springs to later nodes in slot
    order), so it equals, to the last bit, what a node accumulates: first
    its springs from earlier nodes (most negative flat shift first), then
    its own in slot order."""
    shape = occupied.shape
    strides = [int(np.prod(shape[a + 1:])) for a in range(len(shape))]
    shift = [sum(o * s for o, s in zip(off, strides)) for off in dirs]
    earlier = sorted((d for d in range(len(dirs)) if shift[d] < 0), key=lambda d: shift[d])
    later = [d for d in range(len(dirs)) if shift[d] > 0]
    pad = np.pad(occupied, 1)
    sums = np.zeros(shape)
    for d in earlier + later:
        off = dirs[d]
        neighbour = pad[tuple(slice(1 + o, n + 1 + o) for o, n in zip(off, shape))]
        sums += k_extn[order_of(off)] * (occupied & neighbour)
    return sums


def count_springs(grid, dirs):
    """How many springs ``define_particles`` makes on a grid: one per pair of
    occupied nodes one direction apart (each pair once)."""
    occupied = grid.cell != UNDEFINED
    shape = occupied.shape
    pad = np.pad(occupied, 1)
    total = 0
    for off in dirs[::2]:
        neighbour = pad[tuple(slice(1 + o, n + 1 + o) for o, n in zip(off, shape))]
        total += int((occupied & neighbour).sum())
    return total


def initial_particles(obj):
    """Grid indices, positions, velocities and classes of ``obj``'s particles
    at the start, in particle order (the grid's C order), as arrays.

    Velocities are the object's ``velocity`` plus ``spin`` × (p − c), c the
    centroid of the particles; a fixed object's are 0.  A spinning object is
    stressed from the start (its springs supply the centripetal force), so
    its particles start affected."""
    spec, grid = obj.spec, obj.grid
    dim = grid.dim
    idx, pos = grid.nodes(grid.cell != UNDEFINED)
    n = len(pos)
    vel = np.empty((n, dim))
    vel[:] = spec.velocity
    if any(spec.spin):
        # The centroid summed particle by particle, as the thesis's list walk would.
        centroid = [sum(pos[:, a].tolist()) / n for a in range(dim)]
        spun = spin_velocity(spec.spin, [pos[:, a] - centroid[a] for a in range(dim)])
        for a in range(dim):
            vel[:, a] += spun[a]
    if spec.fixed:
        vel[:] = 0.0
    per = grid.cell[idx] == PERIPHERAL
    cls = np.where(per, PERIPHERAL, INTERIOR).astype(np.int8)
    if any(spec.spin) and not spec.fixed:
        cls = np.where(per, classes.AFFECTED_PERIPHERAL, classes.AFFECTED_INTERIOR).astype(np.int8)
    return idx, pos, vel, cls


def define_object(spec, grid, oid, first_pid, diagonal):
    """Define the object an ObjectSpec and its classified grid describe (ch. 2):
    material, directions, counts, and the stiffest particle's Σ k_extn."""
    dim = grid.dim
    dirs = directions(dim, diagonal)
    material = material_of(spec, grid.spacing, dim, diagonal)
    occupied = grid.cell != UNDEFINED
    obj = SimObject(spec, oid, grid, material, dirs, first_pid,
                    n_particles=int(occupied.sum()), n_peripheral=int((grid.cell == PERIPHERAL).sum()))
    obj.k_sum_max = float(lattice_k_sums(occupied, dirs, material.k_extn).max())
    return obj


def define_particles(obj):
    """The thesis's "Defining Objects" proper: the grid becomes the object's
    doubly linked particle list (and peripheral list) of nodes with
    neighbour pointers and springs.  Returns the particles."""
    grid, mat, dirs = obj.grid, obj.material, obj.directions
    idx, pos, vel, cls = initial_particles(obj)
    indices = [tuple(int(i) for i in ix) for ix in zip(*idx)]
    n = len(indices)
    pmass = obj.particle_mass                     # n_particles is the grid's count here
    k_sums = lattice_k_sums(grid.cell != UNDEFINED, dirs, mat.k_extn)
    obj.n_particles = obj.n_peripheral = 0
    by_index = {}
    for i, (ix, pid) in enumerate(zip(indices, range(obj.first_pid, obj.first_pid + n))):
        p = Particle(pid, obj, pos[i].tolist(), vel[i].tolist(), pmass, ix, int(cls[i]), len(dirs))
        p.k_sum = float(k_sums[ix])
        obj.append(p)
        by_index[ix] = p
        if classes.peripheral(p.cls):
            obj.append_peripheral(p)
    # Neighbour pointers and springs.
    for p in obj.particles():
        for d, off in enumerate(dirs):
            if p.neighbours[d] is not None:
                continue
            q = by_index.get(tuple(i + o for i, o in zip(p.index, off)))
            if q is None:
                continue
            order = order_of(off)
            s = Spring(p, q, d, rest_length(grid.spacing, order), mat.k_comp[order], mat.k_extn[order], order == 1)
            p.neighbours[d], p.springs[d] = q, s
            q.neighbours[d ^ 1], q.springs[d ^ 1] = p, s
    return list(obj.particles())
