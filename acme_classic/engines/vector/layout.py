"""The numpy engine's layout: every object's grid as a lattice, a segment of
flat arrays.

ACME's objects *are* grids (ch. 2), so every object's cookie-cutter grid,
padded by one empty node at the high end of each axis, becomes a *lattice*:
a segment [off, off + size) of flat arrays in C order (x slowest).  A node's
neighbour in direction o is the node ``o · strides`` further on, so all
springs of one direction are two shifted views of the same array and a
spring force is

    d = q[g + s] − q[g],  f = T(|d|)·d/|d|,  a[g] += f/m,  a[g + s] −= f/m

on contiguous slices: no index lists, no scatter.  Only the positive half of
the direction slots is stored (``half``: the springs from g to g + s_d).
Empty nodes have no springs (``alive`` is False both ways), so the stencil
never reads them.  Particle ids, and so the frame order, are the linked
engine's: an object's particles are its grid's nodes in C order.

Arrays (G grid nodes of all lattices, N particles, D half directions):

    q, qd, a      (dim, G) float64  positions, velocities, accelerations
    cls           (G,) int8    class (``classes``); UNDEFINED at an empty node
    pid_of        (G,) int64   particle id, −1 at an empty node
    g_of_pid      (N,) int64   a particle's node
    obj_of        (G,) int64   slot of the node's object in the object list, −1 empty
    mass_g        (G,) float64 particle mass (0 at an empty node)
    ksum          (G,) float64 Σ k_extn of the node's springs (the stability bound)
    alive         (D, G) bool     the spring from g to g + s_d exists, unbroken
    dm            (D, G) float64  its hysteretic δ_m (``damping hysteretic`` only)
    rest          (D, G) float64  its rest length (only when an object dents)
"""


import numpy as np

from ...classes import UNDEFINED
from ...materials import rest_length
from ...objects import initial_particles, lattice_k_sums, order_of


class Lattice:
    """One object's grid as a segment [off, off + size) of the flat arrays;
    its springs' constants per half direction.  Constant through the run:
    what a lattice is doing (how many of its particles are still in the
    scene, whether all of them are affected) is the engine's (``present``,
    ``all_affected``, indexed by ``index``)."""

    def __init__(self, obj, off, half_dirs):
        grid = obj.grid
        mat = obj.material
        self.obj = obj
        self.off = off
        self.inner = grid.cell.shape
        # One empty node past the end of each axis: a shift off the grid on any
        # side lands on one of them (off the low end of an axis wraps into the
        # padding at the high end of the row before), never on a node.
        self.shape = tuple(n + 1 for n in self.inner)
        self.size = int(np.prod(self.shape))
        strides = [1] * len(self.shape)
        for axis in range(len(self.shape) - 2, -1, -1):
            strides[axis] = strides[axis + 1] * self.shape[axis + 1]
        self.shifts = [int(np.dot(o, strides)) for o in half_dirs]
        orders = [order_of(o) for o in half_dirs]
        self.kc = [mat.k_comp[k] for k in orders]
        self.ke = [mat.k_extn[k] for k in orders]
        self.rest0 = [rest_length(obj.spacing, k) for k in orders]
        self.axial = [k == 1 for k in orders]
        self.movable = not obj.fixed
        self.dent, self.fracture = mat.dent, mat.fracture
        self.n = int((grid.cell != UNDEFINED).sum())  # particles at creation
        self.invm = obj.inverse_mass              # 1/m: every particle of an object has mass m
        self.first_pid = obj.first_pid

    def flat(self, idx):
        """Flat node numbers of grid indices ``idx`` (a tuple of arrays or ints)."""
        return self.off + np.ravel_multi_index(idx, self.shape)

    @property
    def segment(self):
        return slice(self.off, self.off + self.size)


def make_lattices(world, half_dirs):
    """One lattice per grid of the object list (pieces share their parent's)."""
    lattices, off, seen = [], 0, set()
    for obj in world.objects:
        if id(obj.grid) in seen:
            continue
        seen.add(id(obj.grid))
        lat = Lattice(obj, off, half_dirs)
        lat.index = len(lattices)
        lattices.append(lat)
        off += lat.size
    return lattices, off


def allocate(eng, n_particles):
    """The arrays of the glossary, empty."""
    G, dim, nd = eng.G, eng.dim, len(eng.half)
    eng.q = np.zeros((dim, G))
    eng.qd = np.zeros((dim, G))
    eng.a = np.zeros((dim, G))
    eng.cls = np.full(G, UNDEFINED, dtype=np.int8)
    eng.pid_of = np.full(G, -1, dtype=np.int64)
    eng.g_of_pid = np.zeros(n_particles, dtype=np.int64)
    eng.mass_g = np.zeros(G)
    eng.ksum = np.zeros(G)
    eng.alive = np.zeros((nd, G), dtype=bool)


def fill_from_grids(eng):
    """Positions, velocities, classes, masses and Σk of every lattice, from
    the objects' grids (``objects.initial_particles``, as the nodes would be)."""
    for lat in eng.lattices:
        obj = lat.obj
        idx, pos, vel, cls = initial_particles(obj)
        g = lat.flat(idx)
        n = len(g)
        eng.q[:, g] = pos.T
        eng.qd[:, g] = vel.T
        eng.cls[g] = cls
        pids = lat.first_pid + np.arange(n)
        eng.pid_of[g] = pids
        eng.g_of_pid[pids] = g
        eng.mass_g[g] = obj.particle_mass
        sums = lattice_k_sums(obj.grid.cell != UNDEFINED, obj.directions, obj.material.k_extn)
        eng.ksum[g] = sums[idx]


def fill_from_nodes(eng, nodes):
    """Lay out a world whose particle nodes exist (and may have changed since
    creation: broken springs, pieces, velocities): each node at its grid
    index in its object's lattice."""
    lat_of = {id(lat.obj.grid): lat for lat in eng.lattices}
    for pid, p in nodes.items():
        g = int(lat_of[id(p.obj.grid)].flat(tuple(p.index)))
        eng.pid_of[g] = pid
        eng.g_of_pid[pid] = g
        eng.q[:, g] = p.pos
        eng.qd[:, g] = p.vel
        eng.cls[g] = p.cls
        eng.mass_g[g] = p.mass
        eng.ksum[g] = p.k_sum


def link_springs(eng):
    """``alive``: a spring wherever both ends of a direction hold a particle."""
    occupied = eng.cls != UNDEFINED
    for lat in eng.lattices:
        occ = occupied[lat.segment]
        for d, s in enumerate(lat.shifts):
            eng.alive[d][lat.off:lat.off + lat.size - s] = occ[:-s] & occ[s:]


def springs_from_nodes(eng, nodes):
    """The springs of a world whose nodes exist: broken ones are gone; rest
    lengths and δ_m as the nodes hold them."""
    for pid, p in nodes.items():
        g = int(eng.g_of_pid[pid])
        for d, slot in enumerate(eng.slots):
            s = p.springs[slot] if slot < len(p.springs) else None
            if s is None:
                eng.alive[d][g] = False
                continue
            if eng.rest is not None:
                eng.rest[d][g] = s.rest
            if eng.dm is not None:
                eng.dm[d][g] = s.dm


def affected_range(lat, aff):
    """Flat range [lo, hi) of the lattice holding its affected nodes, or None."""
    seg = aff[lat.segment]
    first = int(seg.argmax())
    if not seg[first]:
        return None
    last = lat.size - 1 - int(seg[::-1].argmax())
    return lat.off + first, lat.off + last + 1


def lattice_neighbours(eng, g):
    """(index into ``g``, node) for each node of ``g`` and each of its
    lattice neighbours whose springs are there: the points of a body's
    linear fit around a particle (``friction.fit_weights``), sorted by index."""
    groups, nodes = [np.arange(len(g))], [g]
    for lat in eng.lattices:
        inl = np.flatnonzero((g >= lat.off) & (g < lat.off + lat.size))
        if not len(inl):
            continue
        gi = g[inl]
        for d, shift in enumerate(lat.shifts):
            alive = eng.alive[d]
            up = alive[gi]
            groups.append(inl[up])
            nodes.append(gi[up] + shift)
            back = gi - shift
            ok = back >= lat.off
            down = np.zeros(len(gi), dtype=bool)
            down[ok] = alive[back[ok]]
            groups.append(inl[down])
            nodes.append(back[down])
    group = np.concatenate(groups)
    order = np.argsort(group, kind="stable")
    return group[order], np.concatenate(nodes)[order]
