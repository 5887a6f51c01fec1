"""Chapter 5, second half: dents and stretches, fractures, testing an object
for separation (the chain algorithm of Figure 6) and redefining an object.

* **Dents and stretches.**  When a spring's length d leaves its rest length l
  by more than the dent threshold, the rest length moves (``laws.dented``):
  a group of shortened springs looks like a dent, of lengthened ones like a
  stretch.  ``dents thesis``: past dent·l, l becomes d (the spring starts
  unloaded).  Deviation, ``dents plastic`` (the default): past dent·l0, l
  moves just far enough to keep the spring at its yield force, since the
  thesis's rule crushes a spring under any sustained compression.
* **Fractures** (checked first).  When |d − l0| > fracture·l0, l0 the
  spring's length when the object was created, the spring is removed: the
  two particles drop each other as neighbours.  A particle that has lost an
  axial neighbour is on the edge of the object now: an interior one becomes
  peripheral, goes into its voxel list and the object's peripheral list, and
  the peripheral count grows.  The object is flagged for a separation test.
  What a break lets touch that did not before (the pair itself, an exposed
  particle, the pieces of a redefinition, a whole body under ``contact
  all``) is recorded as an event for the contacts, which give those
  bumpers a rest length or offset that stores nothing at first (energy never
  from nowhere: docs/methods.md, 'What `--classic` restores, and what it does not';
  ``contact``).
* **Testing for separation** (Figure 6).  A queue is seeded with one
  peripheral particle; a pointer walks the queue and appends each current
  particle's neighbours that were never queued; a running count of the
  peripheral particles queued is compared with the object's number of
  peripheral particles.  Fewer: the object is in pieces.  ``separation
  thesis`` queues peripheral neighbours only, as Figure 6 is drawn (its
  queue is of peripheral particles).  Deviation, ``separation full`` (the
  default): the queue takes every neighbour, interior ones included, and
  still counts peripheral ones.  On a curved object the peripheral particles
  are joined to each other through diagonals or interior particles, so the
  thesis's walk stops early and declares an intact object broken (measured:
  7 of the 68 peripheral particles of an intact Figure 7 circle reached with
  axial springs); the redefinition walk then finds one piece, and the object
  is redefined as one piece of itself (``NAME.1``), which is what the 1991
  program would do.
* **Redefining an object.**  The same walk, interior particles included:
  every time the queue is exhausted it holds one piece; the next queue
  starts from another particle of the old object.  The old object leaves the
  object list and its voxel lists; each piece goes in as a whole object
  named ``ROOT.K``, ROOT the scene object it came from and K counting up
  over the run (the first split of ``a`` gives ``a.1``, ``a.2``; when ``a.1``
  breaks later its pieces are ``a.3``, ``a.4`` …), keeping the colour and
  material, so names stay short however often a piece breaks again.  Each
  piece is logged (``RunState.pieces``: name, parent, step, time, particle
  count), which ``pieces.csv`` records.

Deviation (``separation full``, the default): the thesis reclassifies two
disconnected interior particles as peripheral "if both ... are attached to
peripheral particles" (``separation thesis`` does so); here the rule is the
definition of ch. 5 itself: a particle lacking a spring in one of its axial
directions is peripheral.  (The thesis's rule leaves a particle deep in a
crack interior although it lost a neighbour, and the chain count then misses
it.)  Deviation: a piece's particles keep the
order they had in the old object's particle list (the queue decides only
which piece a particle joins), so both engines list them alike.
"""

from . import laws
from .classes import EXPOSED_OF, peripheral
from .objects import SimObject
from .observer import NULL


class SpringCheck:
    """Called with each spring and its length as forces are found.

    Returns False when the spring broke (no force from it).  ``pending``
    collects objects to test for separation.  ``state`` is the engine's
    ``RunState`` (its ``broken``, ``dented`` and ``cracked``).  Events for the
    contacts, until they take them (``take_events``): ``broken_pairs`` (the
    two particle ids of each broken spring), ``freed`` (particle id -> the
    object id and peripheral-ness it had before an event let it touch more)
    and ``newly_cracked`` (bodies that lost their first spring).
    """

    def __init__(self, world, state):
        self.world = world
        self.state = state
        self.plastic = world.use.plastic
        self.thesis_exposure = not world.use.full_separation
        self.active = any(obj.material.dent > 0 or obj.material.fracture > 0 for obj in world.objects)
        self.pending = []
        self._pending_ids = set()
        self.broken_pairs = []
        self.freed = {}
        self.newly_cracked = set()

    def __call__(self, spring, d):
        mat = spring.a.obj.material
        if mat.fracture > 0 and laws.breaks(d, spring.rest0, mat.fracture):
            self.break_spring(spring)
            return False
        if mat.dent > 0 and laws.dents(d, spring.rest, spring.rest0, mat.dent, self.plastic):
            spring.rest, spring.dm = laws.dented(d, spring.rest, spring.rest0, mat.dent, self.plastic)
            self.state.dented += 1
        return True

    def break_spring(self, spring):
        """Remove ``spring``: both particles drop each other as neighbours."""
        a, b, da = spring.a, spring.b, spring.da
        a.neighbours[da] = a.springs[da] = None
        b.neighbours[da ^ 1] = b.springs[da ^ 1] = None
        a.k_sum -= spring.k_extn
        b.k_sum -= spring.k_extn
        self.state.broken += 1
        self.broken_pairs.append((a.id, b.id))
        if a.obj.body not in self.state.cracked:
            self.state.cracked.add(a.obj.body)
            self.newly_cracked.add(a.obj.body)
        if self.thesis_exposure:
            # "If two interior particles are disconnected in this way, they may need
            # to be reclassified as peripheral. This is true if both interior
            # particles are attached to peripheral particles."
            exposed = [] if peripheral(a.cls) or peripheral(b.cls) else \
                [p for p in (a, b) if any(q is not None and peripheral(q.cls) for q in p.neighbours)]
            exposed = exposed if len(exposed) == 2 else []
        else:
            exposed = [p for p in (a, b) if not peripheral(p.cls) and spring.axial]
        for p in exposed:
            self.freed.setdefault(p.id, (p.obj.id, False))
            expose(self.world, p)
        self.flag(a.obj)

    def flag(self, obj):
        """``obj`` lost a spring: it is tested for separation (once)."""
        if obj.id not in self._pending_ids:
            self._pending_ids.add(obj.id)
            self.pending.append(obj)

    def take_pending(self):
        """The objects flagged for a separation test since the last call."""
        pending, self.pending = self.pending, []
        self._pending_ids.clear()
        return pending

    def take_events(self):
        """(broken_pairs, freed, newly_cracked) since the last call."""
        events = (self.broken_pairs, self.freed, self.newly_cracked)
        self.broken_pairs, self.freed, self.newly_cracked = [], {}, set()
        return events

    def record(self):
        """The events not yet taken, as plain data (``state.State.events``)."""
        return {"pending": [obj.id for obj in self.pending], "broken_pairs": [list(p) for p in self.broken_pairs],
                "freed": [[pid, oid, bool(per)] for pid, (oid, per) in self.freed.items()],
                "newly_cracked": sorted(self.newly_cracked)}

    def restore(self, events):
        """Take back ``record``'s events (the objects flagged by id in the world's list)."""
        by_id = {obj.id: obj for obj in self.world.objects}
        self.pending = [by_id[i] for i in events.get("pending", ()) if i in by_id]
        self._pending_ids = {obj.id for obj in self.pending}
        self.broken_pairs = [tuple(p) for p in events.get("broken_pairs", ())]
        self.freed = {pid: (oid, per) for pid, oid, per in events.get("freed", ())}
        self.newly_cracked = set(events.get("newly_cracked", ()))


def expose(world, p):
    """An interior particle a fracture exposed becomes peripheral (ch. 5)."""
    p.cls = EXPOSED_OF[p.cls]                 # affected (or colliding) stays so
    obj = p.obj
    obj.append_peripheral(p)
    if not world.voxels.all_particles:        # under contact all it is in its list already
        world.voxels.insert(p)


def chain_count(obj, log=None, thesis=False):
    """Figure 6: the number of peripheral particles reachable from one.

    ``thesis``: only peripheral neighbours go on the queue (Figure 6 as drawn).
    Returns (count, queue) so callers and traces can see the walk;
    ``log(pointer, current, appended, count)`` (a trace) is told every move
    of the pointer, and ``log(None, seed, [], 1)`` the seed.
    """
    seed = obj.peripheral_head
    if seed is None:
        return 0, []
    queue = [seed]
    queued = {seed.id}
    count = 1
    pointer = 0
    if log:
        log(None, seed, [], count)
    while pointer < len(queue):
        current = queue[pointer]
        appended = []
        for q in current.neighbours:
            if q is not None and q.id not in queued and (not thesis or peripheral(q.cls)):
                queued.add(q.id)
                queue.append(q)
                appended.append(q)
                if peripheral(q.cls):
                    count += 1
        if log:
            log(pointer, current, appended, count)
        pointer += 1
    return count, queue


def is_broken(obj, thesis=False):
    """The separation test: fewer peripheral particles reached than exist."""
    count, _ = chain_count(obj, thesis=thesis)
    return count < obj.n_peripheral


def find_pieces(obj):
    """Redefinition walk: a list of pieces, each a list of particles (in the
    order of the old particle list), in the order the queues found them."""
    piece_of = {}
    pieces = []
    for start in obj.particles():
        if start.id in piece_of:
            continue
        number = len(pieces)
        queue = [start]
        piece_of[start.id] = number
        pointer = 0
        while pointer < len(queue):
            for q in queue[pointer].neighbours:
                if q is not None and q.id not in piece_of:
                    piece_of[q.id] = number
                    queue.append(q)
            pointer += 1
        pieces.append([])
    for p in obj.particles():
        pieces[piece_of[p.id]].append(p)
    return pieces


def redefine(world, obj, pieces, freed=None, state=None, when=(0, 0.0)):
    """Replace ``obj`` in the object list by one object per piece.  ``freed``
    (a dict) gets each particle's old object id and peripheral-ness.  The
    pieces are named ``ROOT.K`` from ``state``'s count of ROOT's pieces
    (``RunState.piece_count``; without a state K counts from 1) and logged
    in ``state.pieces`` with ``when`` = (step, time)."""
    if freed is not None:
        for p in obj.particles():
            freed.setdefault(p.id, (obj.id, peripheral(p.cls)))
    world.voxels.remove_object(obj)
    after = obj.prev
    world.objects.remove(obj)
    pmass = obj.particle_mass
    root = obj.spec.name
    made = []
    for number, particles in enumerate(pieces, start=1):
        if state is not None:
            state.piece_count[root] = number = state.piece_count.get(root, 0) + 1
            state.pieces.append((f"{root}.{number}", obj.name, when[0], when[1], len(particles)))
        piece = SimObject.piece(obj, f"{root}.{number}", world.next_oid, pmass * len(particles), 0.0)
        world.next_oid += 1
        for p in particles:
            p.prev = p.next = p.next_peripheral = None
            p.obj = piece
            piece.append(p)
            if peripheral(p.cls):
                piece.append_peripheral(p)
            if peripheral(p.cls) or world.voxels.all_particles:
                world.voxels.insert(p)
        piece.k_sum_max = max(p.k_sum for p in particles)
        world.objects.insert(piece, after=after)
        after = piece
        made.append(piece)
    return made


def separate_broken_objects(world, check, observer=NULL, when=(0, 0.0)):
    """Test every flagged object for separation and redefine those that broke,
    ``when`` = (step, time) of the interval that broke them.  Returns the
    pieces made (new objects), in object-list order."""
    made = []
    thesis = not world.use.full_separation
    for obj in check.take_pending():
        if not obj.n_particles:
            continue
        mine = {p.id for p in obj.particles()}
        broken = [(a, b) for a, b in check.broken_pairs if a in mine]
        count, _ = chain_count(obj, observer.chain_start(obj, broken), thesis)
        pieces = None
        if count < obj.n_peripheral:          # fewer reached than exist: broken
            pieces = redefine(world, obj, find_pieces(obj), check.freed, check.state, when)
            made += pieces
        observer.chain_end(obj, count, pieces)
    return made


__all__ = ["SpringCheck", "separate_broken_objects", "chain_count", "is_broken", "find_pieces",
           "redefine", "expose"]
