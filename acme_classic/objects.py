"""Chapter 2, "Defining Objects": particle nodes, springs, objects and the
doubly linked object list.

Once the cookie-cutter grid is classified (``creation``), the object is
*defined*: the grid becomes a doubly linked list of particle nodes, the
peripheral particles are threaded on a list of their own, every node gets
pointers to its neighbours and the lengths of the springs to them, and each
particle gets the object's mass divided by the particle count.  After this,
"the control data, object extents, grid size, and even object identification
number can be forgotten": everything that happens is done to particles and
springs.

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

Particle classifications (ch. 3 and ch. 5 "Marking Newly Affected Particles"):
``PERIPHERAL``, ``INTERIOR``, ``COLLIDING`` (colliding peripheral),
``AFFECTED_PERIPHERAL``, ``AFFECTED_INTERIOR`` and the two temporary marks
used while neighbours of affected particles are marked.

Deviation: the thesis stores the spring lengths in the particle node, one
per neighbour.  Here each node's ``springs[d]`` points at one ``Spring``
record shared by both ends, and ``spring_length(d)`` reads its length, so a
dent changes both ends at once and a hysteretic spring keeps one state.

Deviation (``springs diagonal``, the default): besides the thesis's four (2D)
or six (3D) axial neighbours a node also points at its face-diagonal and, in
3D, body-diagonal neighbours.  Direction slots come in pairs (d, d ^ 1) that
point opposite ways; the axial ones come first.  Constants are chosen so
Young's modulus along the axes is still Y with an isotropic lattice (see
``lattice_constants``).
"""

import itertools
import math

# Particle classifications.
PERIPHERAL = "peripheral"
INTERIOR = "interior"
COLLIDING = "colliding peripheral"
AFFECTED_PERIPHERAL = "affected peripheral"
AFFECTED_INTERIOR = "affected interior"
AFFECTED_PERIPHERAL_TEMP = "affected peripheral temporary"
AFFECTED_INTERIOR_TEMP = "affected interior temporary"

AFFECTED = frozenset({COLLIDING, AFFECTED_PERIPHERAL, AFFECTED_INTERIOR})
PERIPHERAL_CLASSES = frozenset({PERIPHERAL, COLLIDING, AFFECTED_PERIPHERAL, AFFECTED_PERIPHERAL_TEMP})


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


def lattice_constants(youngs, spacing, dim, diagonal):
    """Spring constants per neighbour order: {1: axial, 2: face diag, 3: body diag}.

    ``springs axial`` (the thesis): k = Y·l on the axial springs (5.1).  In 3D
    a simple cubic lattice then has Young's modulus Y along its axes (stress
    k·l·ε / l² = Y·ε); in 2D the sheet is one spacing thick, E_2D = Y·l.

    ``springs diagonal``: an isotropic central-force lattice with the same
    Young's modulus along the axes.  From the energy density of the bonds,
    C_ijkl = Σ k L² n_i n_j n_k n_l / V:

    * 2D (axial k_a, diagonals k_d): C11 = k_a + k_d, C12 = C44 = k_d,
      isotropic when k_a = 2·k_d; then E = k_a(k_a + 2k_d)/(k_a + k_d) = (4/3)k_a,
      so k_a = (3/4)·Y·l and k_d = (3/8)·Y·l.  Poisson's ratio 1/3.
    * 3D (axial k_a, face k_f, body k_b; k_f = k_b = k_d):
      C11 = (k_a + 2k_f + 4k_b/3)/l, C12 = C44 = (k_f + 4k_b/3)/l, isotropic
      when k_a = k_f + 8k_b/3 = (11/3)k_d; then E = (35/6)·k_d/l, so
      k_d = (6/35)·Y·l and k_a = (22/35)·Y·l.  Poisson's ratio 1/4.

    (Central forces alone cannot give another Poisson's ratio on an isotropic
    lattice: the Cauchy relation C12 = C44 holds.)
    """
    k = youngs * spacing
    if not diagonal:
        return {1: k}
    if dim == 2:
        return {1: 0.75 * k, 2: 0.375 * k}
    return {1: 22.0 / 35.0 * k, 2: 6.0 / 35.0 * k, 3: 6.0 / 35.0 * k}


class Spring:
    """A spring between particles ``a`` and ``b`` (a before b in the list).

    ``rest`` is the current equilibrium length l_i (dents change it), ``rest0``
    the length at creation (fractures are measured from it, SPEC §5),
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
    (ch. 3); ``neighbours[d]`` and ``springs[d]`` per direction slot d.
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

    def spring_length(self, d):
        """The equilibrium length of the spring in direction slot ``d``."""
        spring = self.springs[d]
        return None if spring is None else spring.rest

    @property
    def peripheral(self):
        return self.cls in PERIPHERAL_CLASSES


class SimObject:
    """An object of the scene: its material and its particle lists."""

    def __init__(self, spec, oid, spacing, dim, directions_):
        self.spec = spec
        self.name = spec.name
        self.id = oid
        self.color = spec.color
        self.mass = spec.mass
        self.youngs = spec.youngs
        self.restitution = spec.restitution
        self.dent = spec.dent
        self.fracture = spec.fracture
        self.fixed = spec.fixed
        self.spacing = spacing                   # l
        self.k = spec.youngs * spacing           # (5.1), used by bumper springs
        self.dim = dim
        self.directions = directions_
        self.prev = self.next = None             # object list
        self.head = self.tail = None             # particle list
        self.peripheral_head = None              # peripheral list
        self.peripheral_tail = None
        self.n_particles = 0
        self.n_peripheral = 0
        self.n_affected = 0
        self.colliding = False
        self.needs_separation_test = False
        self.k_sum_max = 0.0                     # max over particles of Σ k_extn
        self.k_spring_max = 0.0                  # k_max of (4.4): the stiffest spring constant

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


def grid_k_sums(occupied, dirs, consts, e2):
    """Σ k_extn over each grid node's springs, from the occupancy alone."""
    import numpy as np
    shape = occupied.shape
    pad = np.pad(occupied, 1)
    sums = np.zeros(shape)
    for off in dirs:
        order = sum(1 for o in off if o)
        shifted = pad[tuple(slice(1 + o, n + 1 + o) for o, n in zip(off, shape))]
        sums += (consts[order] / e2) * (occupied & shifted)
    return sums


def define_object(spec, grid, oid, first_pid, diagonal, nodes=True):
    """Turn a classified grid into a defined object (ch. 2 "Defining Objects").

    Particle velocities are the object's ``velocity`` plus ``spin`` × (p - c),
    c the centroid of the particles.

    ``nodes=False`` (the numpy engine, when no object of the scene can
    fracture): the object gets its counts and constants but no particle
    nodes; the engine holds the particles as arrays over ``obj.grid`` and
    makes the nodes only if asked (``Engine.sync``).
    """
    from .creation import PERIPHERAL as G_PER, UNDEFINED
    dim = grid.dim
    dirs = directions(dim, diagonal)
    obj = SimObject(spec, oid, grid.spacing, dim, dirs)
    obj.spec, obj.grid, obj.first_pid = spec, grid, first_pid
    consts = lattice_constants(spec.youngs, grid.spacing, dim, diagonal)
    e2 = spec.restitution ** 2
    if not nodes:
        occupied = grid.cell != UNDEFINED
        obj.n_particles = int(occupied.sum())
        obj.n_peripheral = int((grid.cell == G_PER).sum())
        obj.k_sum_max = float(grid_k_sums(occupied, dirs, consts, e2).max())
        obj.k_spring_max = max(consts.values()) / e2
        if any(spec.spin) and not spec.fixed:
            obj.n_affected = obj.n_particles
        return obj

    cell = grid.cell
    indices = [tuple(int(i) for i in idx) for idx in zip(*(cell != UNDEFINED).nonzero())]
    n = len(indices)
    pmass = spec.mass / n
    positions = [grid.position(idx) for idx in indices]
    centroid = [sum(p[a] for p in positions) / n for a in range(dim)]

    by_index = {}
    for pid, (idx, pos) in enumerate(zip(indices, positions), start=first_pid):
        vel = list(spec.velocity)
        if any(spec.spin):
            spun = spin_velocity(spec.spin, [pos[a] - centroid[a] for a in range(dim)])
            vel = [v + s for v, s in zip(vel, spun)]
        cls = PERIPHERAL if cell[idx] == G_PER else INTERIOR
        p = Particle(pid, obj, pos, vel, pmass, idx, cls, len(dirs))
        obj.append(p)
        by_index[idx] = p
        if cls == PERIPHERAL:
            obj.append_peripheral(p)

    # Neighbour pointers and springs.
    for p in obj.particles():
        for d, off in enumerate(dirs):
            if p.neighbours[d] is not None:
                continue
            q = by_index.get(tuple(i + o for i, o in zip(p.index, off)))
            if q is None:
                continue
            order = sum(1 for o in off if o)
            k = consts[order]
            s = Spring(p, q, d, grid.spacing * math.sqrt(order), k, k / e2, order == 1)
            p.neighbours[d], p.springs[d] = q, s
            q.neighbours[d ^ 1], q.springs[d ^ 1] = p, s
            p.k_sum += s.k_extn
            q.k_sum += s.k_extn
    obj.k_sum_max = max((p.k_sum for p in obj.particles()), default=0.0)
    obj.k_spring_max = max(consts.values()) / e2
    if any(spec.spin) and not spec.fixed:
        # A spinning object is stressed from the start (its springs supply the
        # centripetal force), so every particle is affected.
        for p in obj.particles():
            p.cls = AFFECTED_PERIPHERAL if p.cls == PERIPHERAL else AFFECTED_INTERIOR
        obj.n_affected = n
    if spec.fixed:
        for p in obj.particles():
            p.vel = [0.0] * dim
    return obj
