"""What the numpy engine answers about one object (``sleep.py`` asks as an
object falls asleep, is moved rigidly and wakes; ``simulation`` when an
object leaves the extents): its particles' state, the energy in its
springs, its classes, its departure.  A part of ``VectorEngine``.
"""

import numpy as np

from ... import laws, sleep
from ...classes import AFFECTED_OF, UNAFFECTED_OF, UNDEFINED, affected


class ObjectQuestions:
    def _nodes_of(self, obj):
        return self.g_of_pid[self.obj_pids[self.objs.index(obj)]]

    def object_state(self, obj):
        self.settle(obj)
        g = self._nodes_of(obj)             # (np.take copies, and gathers faster than q[:, g])
        return np.take(self.mass_g, g), np.take(self.q, g, axis=1).T, np.take(self.qd, g, axis=1).T

    def rigid_motion(self, obj):
        """``Engine.rigid_motion``; on the compiled path the sums are one loop
        over the object's particles, not gathered copies of them."""
        if self.compiled_pass is None:
            return super().rigid_motion(obj)
        self.settle(obj)
        M, c, V, S, A, lo, hi = self.compiled_pass.moments(self._nodes_of(obj))
        L, I, omega, W = sleep.spin_of(S, A)
        k_int = self.compiled_pass.internal_energy(self._nodes_of(obj), c, V, W)
        return M, float((hi - lo).max()), (c, V, L, I, omega, k_int)

    def first_position(self, obj):
        pids = self.obj_pids[self.objs.index(obj)]
        if not len(pids):
            return None
        g = self.g_of_pid[pids[:1]]
        return self.coasting.positions(g, self.q[:, g])[:, 0].tolist()

    def set_object_state(self, obj, x, v):
        self.settle(obj)
        g = self._nodes_of(obj)
        self.q[:, g] = x.T
        self.qd[:, g] = v.T

    def object_spring_energy(self, obj):
        self.settle(obj)
        g = np.sort(self._nodes_of(obj))
        lat = self.lattice_at(int(g[0]))
        total = 0.0
        for d, shift in enumerate(lat.shifts):
            src = g[self.alive[d][g]]
            if not len(src):
                continue
            diff = self.q[:, src + shift] - self.q[:, src]
            delta = np.sqrt(np.einsum("ij,ij->j", diff, diff)) - (self.rest[d][src] if self.rest is not None
                                                                   else lat.rest0[d])
            kc, ke = np.full(len(src), lat.kc[d]), np.full(len(src), lat.ke[d])
            if self.hysteretic:
                energy = laws.tension_hysteretic_array(delta, self.dm[d][src].astype(np.float64), kc, ke)[2]
            else:
                energy = laws.tension_thesis_array(delta, kc, ke)[1]
            total += float(energy.sum())
        return total

    def depart(self, obj):
        self.settle(obj)
        g = self._nodes_of(obj)
        super().depart(obj)
        lat = self.lattice_at(int(g.min()))
        self.present[lat.index] -= len(g)
        self.cls[g] = UNDEFINED
        self.qd[:, g] = 0.0
        self.a[:, g] = 0.0
        self.mass_g[g] = 0.0
        for alive in self.alive:
            alive[g] = False               # every spring of the object starts at one of its nodes
        self.objects_changed()
        self.contacts.peripherals_changed()

    def _reclass(self, obj, mapping):
        self.settle(obj)
        g = self._nodes_of(obj)
        cls = self.cls[g]
        for old, new in mapping.items():
            cls[cls == old] = new
        self.cls[g] = cls
        lat = self.lattice_at(int(g.min()))
        if lat.movable:
            self.all_affected[lat.index] = int(affected(self.cls[lat.segment]).sum()) == self.present[lat.index]
        self._count_affected()

    def unaffect(self, obj):
        self._reclass(obj, UNAFFECTED_OF)

    def affect_all(self, obj):
        self._reclass(obj, AFFECTED_OF)
