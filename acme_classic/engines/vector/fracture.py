"""Fractures, the separation test and redefinition (thesis ch. 5) on the
numpy engine's arrays: the array twin of ``acme_classic/fracture.py``, which
stays the linked engine's and the reference.  The same breaks in the same
order, the same pieces with the same names and particles, in the same
object-list order, without a particle node.

* **A broken spring** (``break_springs``): the spring pass marks it; here it
  leaves ``alive``, both ends' Σk lose its k_extn, and an end it exposes
  becomes peripheral (``fracture.SpringCheck.break_spring``'s rules, both
  ``separation`` methods), in the linked engine's order: objects in list
  order, particles in list order, directions in slot order.  The events
  for the contacts (the pair, the exposed particles, the newly cracked
  body) and the objects to test go into the same ``SpringCheck``.
* **Testing for separation** (Figure 6, ``separate``).  The chain walk's
  answer is the count of peripheral particles the queue reaches from the
  object's first peripheral particle (its seed): under ``separation full``
  the peripheral particles of the seed's connected component over the
  living springs, under ``separation thesis`` the size of the seed's
  component among peripheral particles alone (Figure 6's queue takes them
  only).  Fewer than the object's peripheral count: broken.  The
  components come from union-find (``compiled/pieces.py``) or its numpy
  twin here (``components``: labels spread to the smallest index, with
  pointer jumping).  Under ``separation full`` an object whose every spring
  broken in this interval still has a path of two springs between its ends
  is whole without a walk (``_detours``), as a walk would find.
* **Redefining an object**: its pieces are the components over all its
  particles, ordered by their first particle in list order (the walk
  starts its queues in list order), each keeping its particles' list
  order: ``SimObject.piece`` makes each, named ``ROOT.K`` and logged in
  ``RunState.pieces`` as ``fracture.redefine`` does.

An object's peripheral list is kept as ``peripheral_pids`` (creation order,
then the exposed particles as they are exposed; a piece's in list order),
its particles as ``member_pids``: what ``state.ObjectRecord`` records.
"""

import numpy as np

from ...classes import EXPOSED_OF, affected, peripheral
from ...objects import SimObject, order_of


def components(nodes, alive, shifts, member):
    """``compiled.pieces.components`` on arrays: for each node of ``nodes``
    (sorted), the index of the first node of its component over the springs
    alive between two nodes of ``member``."""
    n = len(nodes)
    us, vs = [], []
    for d, s in enumerate(shifts):
        i = np.flatnonzero(member & alive[d][nodes])
        h = nodes[i] + s
        j = np.searchsorted(nodes, h)
        ok = j < n
        ok[ok] = nodes[j[ok]] == h[ok]
        i, j = i[ok], j[ok]
        keep = member[j]
        us.append(i[keep])
        vs.append(j[keep])
    u = np.concatenate(us) if us else np.zeros(0, np.int64)
    v = np.concatenate(vs) if vs else np.zeros(0, np.int64)
    label = np.arange(n)
    while True:
        lu, lv = label[u], label[v]
        hi, lo = np.maximum(lu, lv), np.minimum(lu, lv)
        moved = hi != lo
        if not moved.any():
            return label
        np.minimum.at(label, hi[moved], lo[moved])     # hook the larger label under the smaller
        while True:                                     # and jump to the roots
            jumped = label[label]
            if np.array_equal(jumped, label):
                break
            label = jumped


class ArrayFracture:
    """The numpy engine's fractures (the module docstring)."""

    def __init__(self, eng, check):
        self.eng = eng
        self.check = check                      # fracture.SpringCheck: the events and the counters
        self.thesis = not eng.world.use.full_separation
        self.kernel = None
        if eng.compiled_pass is not None:
            from .compiled import pieces
            self.kernel = pieces.components
        self.connected = set()                  # object ids known to be in one piece (full separation)

    # -- a broken spring ----------------------------------------------------------------
    def break_springs(self, broken):
        """Remove the broken springs [(node, half direction)], in the linked engine's order."""
        eng = self.eng
        order = sorted(broken, key=self._found_at)
        exposed_any = False
        for g, d in order:
            exposed_any |= self._break(int(g), int(d))
        if exposed_any:
            eng.contacts.peripherals_changed()

    def _found_at(self, gd):
        """Where the linked engine finds spring (g, d) as it walks: its object's
        place in the list, then the particle it is measured from (its first end
        if that is affected, else its second: ``forces.internal_forces``) and
        that particle's direction slot."""
        eng = self.eng
        g, d = gd
        slot = eng.slots[d]
        if affected(eng.cls[g]):
            return int(eng.obj_of[g]), int(eng.pid_of[g]), slot
        h = g + eng.lattice_at(g).shifts[d]
        return int(eng.obj_of[g]), int(eng.pid_of[h]), slot + 1

    def _break(self, g, d):
        eng, check = self.eng, self.check
        lat = eng.lattice_at(g)
        h = g + lat.shifts[d]
        obj = eng.objs[eng.obj_of[g]]
        eng.alive[d][g] = False
        k = obj.material.k_extn[order_of(eng.half[d])]
        eng.ksum[g] -= k
        eng.ksum[h] -= k
        state = check.state
        state.broken += 1
        pa, pb = int(eng.pid_of[g]), int(eng.pid_of[h])
        check.broken_pairs.append((pa, pb))
        if obj.body not in state.cracked:
            state.cracked.add(obj.body)
            check.newly_cracked.add(obj.body)
        if self.thesis:
            ends = [] if peripheral(eng.cls[g]) or peripheral(eng.cls[h]) else \
                [x for x in (g, h) if peripheral(eng.cls[self._neighbours(x)]).any()]
            ends = ends if len(ends) == 2 else []
        else:
            ends = [x for x in (g, h) if not peripheral(eng.cls[x]) and lat.axial[d]]
        for x in ends:
            pid = int(eng.pid_of[x])
            check.freed.setdefault(pid, (obj.id, False))
            eng.cls[x] = EXPOSED_OF[int(eng.cls[x])]
            obj.peripheral_pids.append(pid)
            obj.n_peripheral += 1
        check.flag(obj)
        return bool(ends)

    def _neighbours(self, g):
        """The nodes node ``g``'s living springs join it to (every direction)."""
        eng = self.eng
        lat = eng.lattice_at(g)
        out = []
        for d, s in enumerate(lat.shifts):
            if eng.alive[d][g]:
                out.append(g + s)
            if g - s >= lat.off and eng.alive[d][g - s]:
                out.append(g - s)
        return np.array(out, np.int64)

    def _detours(self, g, h):
        """Whether g and h are still joined through one other node (then the
        break cannot have split the object)."""
        a, b = set(self._neighbours(g).tolist()), set(self._neighbours(h).tolist())
        return bool(a & b)

    # -- testing for separation and redefining ----------------------------------------------
    def separate(self, when):
        """Test every object flagged since the last call (Figure 6) and redefine
        those in pieces; the engine takes the new object list."""
        eng, check = self.eng, self.check
        observer = eng.observer
        pending = check.take_pending()
        broken_now = list(check.broken_pairs)
        changed = False
        for obj in pending:
            if not obj.n_particles or obj not in eng.objs:
                continue
            mine = set(obj.member_pids.tolist())
            pairs = [(a, b) for a, b in broken_now if a in mine]
            observer.chain_start(obj, pairs)
            count, labels, nodes = self._count(obj, pairs)
            pieces = None
            if count < obj.n_peripheral:
                pieces = self._redefine(obj, nodes, labels, when)
                changed = True
            else:
                self.connected.add(obj.id)
            observer.chain_end(obj, count, pieces)
        if changed:
            eng.objects_changed()

    def _count(self, obj, pairs):
        """(the chain walk's count, labels over all particles or None, the object's nodes)."""
        eng = self.eng
        nodes = np.sort(eng.g_of_pid[obj.member_pids])
        if not obj.peripheral_pids:
            return 0, None, nodes
        if not self.thesis and obj.id in self.connected and all(self._pair_detours(a, b) for a, b in pairs):
            return obj.n_peripheral, None, nodes
        lat = eng.lattice_at(int(nodes[0]))
        shifts = np.asarray(lat.shifts, np.int64)
        seed = int(np.searchsorted(nodes, eng.g_of_pid[obj.peripheral_pids[0]]))
        everyone = np.ones(len(nodes), bool)
        labels = self._components(nodes, shifts, everyone)
        per = peripheral(eng.cls[nodes])
        if self.thesis:
            walk = self._components(nodes, shifts, per)
            return int((walk == walk[seed]).sum()), labels, nodes
        return int((per & (labels == labels[seed])).sum()), labels, nodes

    def _pair_detours(self, a, b):
        eng = self.eng
        g, h = int(eng.g_of_pid[a]), int(eng.g_of_pid[b])
        return self._detours(g, h)

    def _components(self, nodes, shifts, member):
        eng = self.eng
        if self.kernel is not None:
            return self.kernel(nodes, eng.alive, shifts, member)
        return components(nodes, eng.alive, shifts, member)

    def _redefine(self, obj, nodes, labels, when):
        """``fracture.redefine`` on arrays: ``obj`` leaves the object list, its
        pieces (the components, in the order of their first particles) go in
        its place, named ``ROOT.K``."""
        eng, check = self.eng, self.check
        world, state = eng.world, check.state
        pids = eng.pid_of[nodes]                      # nodes are in list (pid) order within the lattice
        cls = eng.cls[nodes]
        per = peripheral(cls)
        for pid, p in zip(pids.tolist(), per.tolist()):
            check.freed.setdefault(pid, (obj.id, bool(p)))
        firsts, inverse = np.unique(labels, return_inverse=True)     # component labels are first indices
        after = obj.prev
        world.objects.remove(obj)
        root = obj.spec.name
        pmass = obj.particle_mass
        made = []
        for k in range(len(firsts)):
            mine = inverse == k
            members = pids[mine]
            number = state.piece_count.get(root, 0) + 1
            state.piece_count[root] = number
            name = f"{root}.{number}"
            state.pieces.append((name, obj.name, when[0], when[1], int(mine.sum())))
            piece = SimObject.piece(obj, name, world.next_oid, pmass * int(mine.sum()),
                                    float(eng.ksum[nodes[mine]].max()))
            world.next_oid += 1
            piece.n_particles = int(mine.sum())
            piece.member_pids = members.copy()
            piece.peripheral_pids = members[per[mine]].tolist()
            piece.n_peripheral = len(piece.peripheral_pids)
            world.objects.insert(piece, after=after)
            after = piece
            made.append(piece)
            self.connected.add(piece.id)
        return made
