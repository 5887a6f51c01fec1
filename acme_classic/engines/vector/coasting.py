"""Lattices that coast: model no more than a scene needs, before anything
touches an object.

The thesis works only affected particles' forces (ch. 5), but it still
moves every particle every interval (5.5)-(5.6).  An object nothing has
touched yet is one velocity: all its particles unaffected, none colliding,
every one moving with the velocity it was given, under gravity alone.  The
update moves them all by the same step.  So while such an object's lattice
*coasts*, the numpy engine keeps its common velocity v and the shift s its
particles have moved since it began to coast, and leaves their arrays
alone: an interval costs it a few scalar operations.

* Its box is the box it began with, plus s: the contact search
  (``field``) and the walls (``contacts``) see it without a particle, and
  the moment its box comes within reach of another body's or a wall, it
  stops coasting (``settle``: its particles take s and v) before the
  search looks at its particles.
* What it adds to the energies and the momentum is its mass's: ½·M·|v|²,
  M·v, and gravity's M·g·(reference − centre).
* Frames, the state records and the other readers of its particles take
  the arrays plus s (``positions``, ``velocities``); a reader that changes
  them, or a sleep or departure check, settles it first.  A checkpoint
  records the coasting lattices as they are (``record``), so a resumed run
  goes on to the bit.

A lattice begins to coast at the end of an interval in which it qualifies:
movable, one object holding all its particles, none of them affected or
colliding or asleep, every velocity equal (checked once, when it begins),
and not held: a lattice settled because its box came within reach of
another body's is held for ``HOLD`` intervals, or it would begin again at
once and be settled again in the next interval, both costing a pass over
its particles (on the 60-cell pair, 85 ms an interval of the approach).
Only under ``contact all``: the thesis's contact between peripheral
particles reads every peripheral particle every interval.

Deviation: the thesis adds every interval's step to every particle; a
coasting lattice's particles take the sum of the steps once, so their
positions differ by rounding (the engines agree within 1e-9).
"""

import numpy as np

from ...classes import affected, colliding

HOLD = 50      # intervals a lattice settled by a near body waits before it may coast again


class Coasting:
    """Which lattices coast, with their common velocity and their shift."""

    def __init__(self, eng):
        self.eng = eng
        L, dim = len(eng.lattices), eng.dim
        self.on = np.zeros(L, dtype=bool)
        self.v = np.zeros((L, dim))            # the common velocity
        self.shift = np.zeros((L, dim))        # how far its particles moved since it began to coast
        self.box0 = np.zeros((L, 2, dim))      # its particles' box when it began
        self.mass = np.zeros(L)                # Σ m of its particles
        self.mx0 = np.zeros((L, dim))          # Σ m x of its particles when it began
        self.held = np.zeros(L, np.int64)      # the step before which it may not begin again (``HOLD``)
        self.allowed = eng.world.contact_all

    # -- beginning and ending --------------------------------------------------------------
    def objects_changed(self):
        """The object list changed: each lattice's one object (its slot), or -1
        (none, or pieces)."""
        eng = self.eng
        self.slot = np.full(len(eng.lattices), -1, np.int64)
        count = np.zeros(len(eng.lattices), np.int64)
        for slot, pids in enumerate(eng.obj_pids):
            if len(pids):
                i = self._lattice_at(int(eng.g_of_pid[pids[0]]))
                count[i] += 1
                self.slot[i] = slot
        self.slot[count != 1] = -1
        self.movable = np.array([lat.movable for lat in eng.lattices], dtype=bool)

    def _lattice_at(self, g):
        for lat in self.eng.lattices:
            if lat.off <= g < lat.off + lat.size:
                return lat.index
        raise KeyError(g)

    def begin_where_they_can(self):
        """At the end of an interval: the lattices that qualify begin to coast."""
        eng = self.eng
        if not self.allowed:
            return
        ok = ~self.on & self.movable & (self.slot >= 0) & (self.held <= eng.state.step)
        if not ok.any():
            return
        slot = np.maximum(self.slot, 0)
        ok &= (eng.obj_affected[slot] == 0) & ~eng.obj_colliding[slot] & ~eng.obj_fixed[slot]
        for i in np.flatnonzero(ok):
            slot = int(self.slot[i])
            obj = eng.objs[slot]
            if eng.sleeper and obj.id in eng.sleeper.asleep:
                continue
            g = eng.g_of_pid[eng.obj_pids[slot]]
            if len(g) != eng.present[i] or affected(eng.cls[g]).any() or colliding(eng.cls[g]).any():
                continue
            vel = eng.qd[:, g]
            v = vel[:, 0].copy()
            if not np.all(vel == v[:, None]):
                continue
            pos = eng.q[:, g]
            m = eng.mass_g[g]
            self.on[i] = True
            self.v[i] = v
            self.shift[i] = 0.0
            self.box0[i, 0], self.box0[i, 1] = pos.min(axis=1), pos.max(axis=1)
            self.mass[i] = float(m.sum())
            self.mx0[i] = np.einsum("ij,j->i", pos, m)     # (not BLAS: its threads spin on after, on the kernels' cores)

    def settle(self, i, near=False):
        """Lattice ``i`` stops coasting: its particles take the shift and the
        velocity; ``near``: because another body came within reach (then it
        is held, ``HOLD``)."""
        if not self.on[i]:
            return
        if near:
            self.held[i] = self.eng.state.step + HOLD
        eng = self.eng
        g = self._nodes(i)
        for c in range(eng.dim):
            eng.q[c, g] += self.shift[i, c]
            eng.qd[c, g] = self.v[i, c]
        self.on[i] = False
        self.shift[i] = 0.0

    def settle_all(self):
        for i in np.flatnonzero(self.on):
            self.settle(int(i))

    def _nodes(self, i):
        eng = self.eng
        return eng.g_of_pid[eng.obj_pids[int(self.slot[i])]]

    # -- an interval -----------------------------------------------------------------------
    def update(self, dt, kick, verlet):
        """(5.5)-(5.6) for the common velocity: the shift takes the step."""
        if not self.on.any():
            return
        g = self.eng.gravity
        for i in np.flatnonzero(self.on):
            if verlet:
                self.v[i] += g * kick
                self.shift[i] += self.v[i] * dt
            else:
                self.shift[i] += self.v[i] * dt
                self.shift[i] += g * (0.5 * dt * dt)
                self.v[i] += g * kick

    def kick(self, kick):
        if self.on.any():
            self.v[self.on] += self.eng.gravity * kick

    # -- what the rest of the engine reads -------------------------------------------------
    def box(self, i):
        """(lo, hi) of lattice ``i``'s particles now."""
        return self.box0[i, 0] + self.shift[i], self.box0[i, 1] + self.shift[i]

    def motion(self):
        """(Σ m·|v|², per-component minima, maxima) of the coasting lattices."""
        dim = self.eng.dim
        lo, hi = np.full(dim, np.inf), np.full(dim, -np.inf)
        k = 0.0
        for i in np.flatnonzero(self.on):
            k += self.mass[i] * float(self.v[i] @ self.v[i])
            lo, hi = np.minimum(lo, self.v[i]), np.maximum(hi, self.v[i])
        return k, lo, hi

    def momentum(self):
        return (self.mass[self.on, None] * self.v[self.on]).sum(axis=0) if self.on.any() else 0.0

    def mass_moment(self):
        """Σ m x of the coasting lattices' particles now."""
        return (self.mx0[self.on] + self.mass[self.on, None] * self.shift[self.on]).sum(axis=0) if self.on.any() \
            else 0.0

    def lattice_of_nodes(self, g):
        """The index of each node's lattice (-1: none)."""
        eng = self.eng
        out = np.full(len(g), -1, np.int64)
        for lat in eng.lattices:
            out[(g >= lat.off) & (g < lat.off + lat.size)] = lat.index
        return out

    def positions(self, g, q):
        """``q`` (dim, n), the positions of nodes ``g`` as the arrays hold
        them, with the coasting lattices' shift added (a copy)."""
        if not self.on.any():
            return q
        q = q.copy()
        lat = self.lattice_of_nodes(g)
        for i in np.flatnonzero(self.on):
            mine = lat == i
            q[:, mine] += self.shift[i][:, None]
        return q

    def velocities(self, g, v):
        if not self.on.any():
            return v
        v = v.copy()
        lat = self.lattice_of_nodes(g)
        for i in np.flatnonzero(self.on):
            v[:, lat == i] = self.v[i][:, None]
        return v

    # -- the state records ---------------------------------------------------------------
    def record(self):
        """The coasting lattices as plain data (``state.State.extra``: JSON, floats to the bit)."""
        return {"coast_on": self.on.tolist(), "coast_v": self.v.tolist(), "coast_shift": self.shift.tolist(),
                "coast_box0": self.box0.tolist(), "coast_mass": self.mass.tolist(), "coast_mx0": self.mx0.tolist(),
                "coast_held": self.held.tolist()}

    def restore(self, extra):
        if "coast_on" not in extra:
            return
        self.on = np.asarray(extra["coast_on"], dtype=bool).copy()
        self.v = np.asarray(extra["coast_v"], dtype=np.float64).reshape(len(self.on), -1).copy()
        self.shift = np.asarray(extra["coast_shift"], dtype=np.float64).reshape(self.v.shape).copy()
        self.box0 = np.asarray(extra["coast_box0"], dtype=np.float64).reshape(len(self.on), 2, -1).copy()
        self.mass = np.asarray(extra["coast_mass"], dtype=np.float64).copy()
        self.mx0 = np.asarray(extra["coast_mx0"], dtype=np.float64).reshape(self.v.shape).copy()
        self.held = np.asarray(extra.get("coast_held", [0] * len(self.on)), dtype=np.int64).copy()
