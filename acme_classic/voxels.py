"""Chapter 3, "Collision Detection": the voxel grid, per-voxel per-object
peripheral lists, and the collision list with its collision pair lists.

* Two objects are in contact when a pair of their particles is closer than
  the collision tolerance d_t, the largest particle separation of all objects
  (Figure 3: a particle can meet another object half way between two of its
  particles, at most d_t/2 from each).
* Only peripheral particles are tested: an object's peripheral particles are
  always nearer another object than its interior ones.
* The scene box is divided into ``voxels`` boxes per axis.  Every voxel keeps
  one list of peripheral particles per object (here a doubly linked list
  threaded through the particles, so moving a particle between voxels is O(1)).
* A voxel whose neighbourhood (the voxel and its 26 neighbours in 3-space, 8
  in the plane) holds lists of one object only needs no distance test; where
  lists of different objects meet, their particle pairs are compared with d_t.
* Every pair within d_t goes on the collision pair list of the collision-list
  element for its two objects, and both particles become ``COLLIDING``.

Deviation (``contact all``, the default): the lists hold every particle,
interior ones included, because once a surface is pressed hard a particle
can meet the other object's interior, and the smoothed bumpers (``contact``)
need the particles of the other body within two spacings of each one
(``find_pairs``); a cracked body's own particles are compared with each
other too.  The collision list then holds the pairs through which a bumper
pushes.

Deviation: when a voxel is narrower than d_t the thesis's 26 neighbours would
miss pairs, so the neighbourhood is widened to r = ceil((1 + p)·d_t / voxel
size) voxels each way (r = 1, the thesis's case, whenever voxels are at least
(1 + p)·d_t wide).  Every pair nearer than (1 + p)·d_t is then compared, which
also gives the distance to the nearest contact that the stable timestep uses.
Each unordered pair of voxels is visited once.

Deviation (``boundary open``): particles outside the scene box are put in the
edge voxel (indices clamp), so nothing is ever lost from the lists.
"""

import itertools
import math

from .classes import AFFECTED_PERIPHERAL, COLLIDING


class VoxelGrid:
    """``n`` voxels per axis over the scene box; ``lists[voxel][object id]`` is
    the head of that voxel's list of the object's peripheral particles (every
    particle when ``all_particles``)."""

    def __init__(self, lo, hi, n, d_t, clip=None, all_particles=False):
        self.lo, self.hi, self.n = lo, hi, n
        self.all_particles = all_particles
        self.dim = len(lo)
        self.size = tuple((h - l) / n for l, h in zip(lo, hi))
        # Pairs closer than ``clip`` (≥ d_t) are always compared, so the
        # distance to the nearest contact is known up to it.
        self.clip = d_t if clip is None else max(clip, d_t)
        self.reach = max(1, math.ceil(self.clip / min(self.size) - 1e-12))
        self.lists = {}
        offsets = itertools.product(range(-self.reach, self.reach + 1), repeat=self.dim)
        # Half of the neighbourhood (and the voxel itself): each unordered
        # pair of voxels is visited once.
        self.forward = [o for o in offsets if o >= (0,) * self.dim]

    def voxel_of(self, pos):
        n = self.n
        return tuple(min(n - 1, max(0, int((x - l) / s))) for x, l, s in zip(pos, self.lo, self.size))

    def insert(self, p):
        v = self.voxel_of(p.pos)
        per_object = self.lists.setdefault(v, {})
        head = per_object.get(p.obj.id)
        p.vprev, p.vnext, p.voxel = None, head, v
        if head is not None:
            head.vprev = p
        per_object[p.obj.id] = p

    def remove(self, p):
        v = p.voxel
        if v is None:
            return
        per_object = self.lists[v]
        if p.vprev is None:
            if p.vnext is None:
                del per_object[p.obj.id]
                if not per_object:
                    del self.lists[v]
            else:
                per_object[p.obj.id] = p.vnext
                p.vnext.vprev = None
        else:
            p.vprev.vnext = p.vnext
            if p.vnext is not None:
                p.vnext.vprev = p.vprev
        p.vprev = p.vnext = p.voxel = None

    def members(self, obj):
        """The particles of ``obj`` the lists hold."""
        return obj.particles() if self.all_particles else obj.peripherals()

    def update(self, obj):
        """Re-file every listed particle of ``obj`` whose voxel changed."""
        for p in self.members(obj):
            v = self.voxel_of(p.pos)
            if v != p.voxel:
                self.remove(p)
                self.insert(p)

    def remove_object(self, obj):
        for p in self.members(obj):
            self.remove(p)

    def walk(self, head):
        p = head
        while p is not None:
            yield p
            p = p.vnext

    def count(self):
        """(particle id -> number of voxel lists holding it), for invariants."""
        seen = {}
        for per_object in self.lists.values():
            for head in per_object.values():
                for p in self.walk(head):
                    seen[p.id] = seen.get(p.id, 0) + 1
        return seen


class CollisionElement:
    """An element of the collision list: two objects and their collision pair
    list of (a, b, distance), a in ``obj_a``."""

    __slots__ = ("obj_a", "obj_b", "pairs", "next")

    def __init__(self, obj_a, obj_b):
        self.obj_a, self.obj_b = obj_a, obj_b
        self.pairs = []
        self.next = None


class CollisionList:
    """The linked collision list; ``head`` is its first element."""

    def __init__(self):
        self.head = None
        self._by_objects = {}
        self.gap = math.inf        # smallest distance of the pairs compared
        self.compared = 0          # particle pairs whose distance was computed

    def element(self, obj_a, obj_b):
        key = (obj_a.id, obj_b.id)
        el = self._by_objects.get(key)
        if el is None:
            el = CollisionElement(obj_a, obj_b)
            el.next, self.head = self.head, el
            self._by_objects[key] = el
        return el

    def __iter__(self):
        el = self.head
        while el is not None:
            yield el
            el = el.next

    def pair_count(self):
        return sum(len(el.pairs) for el in self)

    def object_ids(self):
        """Ids of the objects in a collision (the thesis's "colliding objects")."""
        return {obj.id for el in self for obj in (el.obj_a, el.obj_b)}


def detect_collisions(voxels, objects, d_t):
    """Build the collision list (ch. 3) from the voxel lists.

    Returns the collision list; pair particles are marked ``COLLIDING`` (its
    ``object_ids`` are the colliding objects).  Particles colliding in the
    last interval but not in this one fall back to ``AFFECTED_PERIPHERAL``.
    """
    for obj in objects:
        for p in obj.peripherals():
            if p.cls == COLLIDING:
                p.cls = AFFECTED_PERIPHERAL
    collisions = CollisionList()
    # The gap (smallest distance of the pairs compared) is clipped at
    # ``voxels.clip``: every pair nearer than that is compared.
    gap2 = voxels.clip ** 2
    d_t2 = d_t * d_t
    lists = voxels.lists
    dim = voxels.dim
    for v, here in lists.items():
        for off in voxels.forward:
            w = tuple(a + b for a, b in zip(v, off))
            there = here if off == (0,) * dim else lists.get(w)
            if not there:
                continue
            # Do lists of different objects meet here?
            for ida, head_a in here.items():
                for idb, head_b in there.items():
                    if ida == idb or (there is here and idb < ida):
                        continue
                    gap2 = _compare(voxels, collisions, head_a, head_b, d_t2, gap2)
    collisions.gap = math.sqrt(gap2)
    for el in collisions:
        for a, b, _ in el.pairs:
            a.cls = b.cls = COLLIDING
    return collisions


def _compare(voxels, collisions, head_a, head_b, d_t2, gap2):
    """Compare every particle of one voxel list with every one of another.
    Returns the smallest squared distance seen (and ``gap2``)."""
    el = None
    for a in voxels.walk(head_a):
        pa = a.pos
        for b in voxels.walk(head_b):
            collisions.compared += 1
            pb = b.pos
            d2 = 0.0
            for x, y in zip(pa, pb):
                d2 += (x - y) * (x - y)
            if d2 < gap2:
                gap2 = d2
            if d2 < d_t2:
                if a.obj.id > b.obj.id:
                    first, second = b, a
                else:
                    first, second = a, b
                if el is None:
                    el = collisions.element(first.obj, second.obj)
                el.pairs.append((first, second, math.sqrt(d2)))
    return gap2


def find_pairs(voxels, radius, cracked):
    """``contact all``: every pair (a, b, d) of listed particles closer than
    ``radius``: of different objects, or of one object whose body is in
    ``cracked``; walked voxel by voxel, each pair once."""
    r2 = radius * radius
    lists = voxels.lists
    origin = (0,) * voxels.dim
    pairs = []
    for v, here in lists.items():
        for off in voxels.forward:
            w = tuple(a + b for a, b in zip(v, off))
            there = here if off == origin else lists.get(w)
            if not there:
                continue
            for ida, head_a in here.items():
                for idb, head_b in there.items():
                    if there is here and idb < ida:
                        continue
                    if ida == idb and head_a.obj.body not in cracked:
                        continue                  # an intact object cannot touch itself
                    same_list = there is here and ida == idb
                    for i, a in enumerate(voxels.walk(head_a)):
                        pa = a.pos
                        for j, b in enumerate(voxels.walk(head_b)):
                            if same_list and j <= i:
                                continue
                            d2 = 0.0
                            for x, y in zip(pa, b.pos):
                                d2 += (x - y) * (x - y)
                            if d2 < r2:
                                pairs.append((a, b, math.sqrt(d2)))
    return pairs
