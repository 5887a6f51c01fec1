"""The bridge between the numpy engine's arrays and the thesis's particle nodes.

When no object can fracture the world has no particle nodes at all: the
arrays are the particles.  ``sync()`` makes the nodes on first use
(``World.make_nodes``) for code that reads them, and writes the arrays into
them.  When an object can fracture, the nodes exist from the start and rare
events go through the literal code: a broken spring is removed with
``fracture.SpringCheck.break_spring`` and objects that broke are redefined
with ``fracture.separate_broken_objects``; the arrays then take the objects'
new membership.  So pieces, names and particle orders are the linked
engine's by construction.
"""


from ...fracture import SpringCheck, separate_broken_objects


class Bridge:
    def __init__(self, eng):
        self.eng = eng
        w = eng.world
        self.check = SpringCheck(w, eng.state)
        if not w.has_nodes and any(obj.material.fracture > 0 for obj in w.objects):
            w.make_nodes()          # the literal fracture code walks them
        self.nodes = {p.id: p for p in w.particles()} if w.has_nodes else None

    def break_springs(self, broken):
        """Remove broken springs in the linked engine's order (particle, slot),
        through ``SpringCheck.break_spring``; the arrays follow."""
        eng = self.eng
        broken.sort(key=lambda gd: (int(eng.pid_of[gd[0]]), gd[1]))
        exposed = False
        for g, d in broken:
            p = self.nodes[int(eng.pid_of[g])]
            s = p.springs[eng.slots[d]]
            for node in (s.a, s.b):
                gn = eng.g_of_pid[node.id]
                node.cls = int(eng.cls[gn])
                node.pos = eng.q[:, gn].tolist()
            self.check.break_spring(s)
            eng.alive[d][g] = False
            for node in (s.a, s.b):
                gn = eng.g_of_pid[node.id]
                exposed = exposed or node.cls != eng.cls[gn]
                eng.cls[gn] = node.cls
                eng.ksum[gn] = node.k_sum
        if exposed:
            eng.contacts.peripherals_changed()

    def separate(self):
        """Test the objects that lost springs for separation (Figure 6) and
        redefine those in pieces, on the nodes; the arrays take the new objects."""
        self.sync()
        separate_broken_objects(self.eng.world, self.check, self.eng.observer, self.eng.state.when(self.eng.dt_now))
        self.eng.objects_changed()

    def sync(self):
        """Write the arrays into the world's particle nodes (made on first use)."""
        eng = self.eng
        w = eng.world
        if self.nodes is None:
            w.make_nodes()
            self.nodes = {p.id: p for p in w.particles()}
        q, qd, a = eng.q.T, eng.qd.T, eng.a.T
        for pid, p in self.nodes.items():
            g = int(eng.g_of_pid[pid])
            p.pos, p.vel, p.acc = q[g].tolist(), qd[g].tolist(), a[g].tolist()
            p.cls = int(eng.cls[g])
            for d, slot in enumerate(eng.slots):
                s = p.springs[slot]
                if s is not None and s.a is p:
                    if eng.rest is not None:
                        s.rest = float(eng.rest[d][g])
                    if eng.dm is not None:
                        s.dm = float(eng.dm[d][g])
        for obj in w.objects:          # the thesis's voxel lists, for the world's readers
            w.voxels.update(obj)
