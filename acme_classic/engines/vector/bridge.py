"""The bridge between the numpy engine's arrays and the thesis's particle nodes.

The numpy engine keeps no particle nodes: the arrays are the particles,
and fractures are worked on them (``fracture``, the array twin of the
literal code).  ``sync()`` makes the nodes when something asks for them (a
reader of the world's object list, the collision list, a user's Python
code): the scene's objects' nodes are defined, then given the arrays'
state and the object list as it is now (``nodes.restore_nodes``, the
same conversion a checkpoint takes), so pieces have their nodes too.
"""


import numpy as np

from ...nodes import empty_state, object_record, restore_nodes
from ...classes import affected
from ...objects import SimObject, define_particles
from ...state import ForceSummary
from ...fracture import SpringCheck
from ...state import ContactState, Table


class Bridge:
    def __init__(self, eng):
        self.eng = eng
        w = eng.world
        self.check = SpringCheck(w, eng.state)
        self.nodes = {p.id: p for p in w.particles()} if w.has_nodes else None
        self.originals = {obj.id: obj for obj in w.objects}          # the scene's objects (ids are bodies)

    def sync(self):
        """The world's particle nodes, made (or made again, if the object
        list changed since) and holding the arrays' state now."""
        eng = self.eng
        w = eng.world
        if self.nodes is not None and all(obj.head is not None or not obj.n_particles for obj in w.objects):
            self._write_nodes()
            return
        st, _ = record(eng)
        for obj in self.originals.values():               # fresh nodes of the whole grid, then the records'
            obj.head = obj.tail = obj.peripheral_head = obj.peripheral_tail = None
            define_particles(obj)
        for obj in list(w.objects):
            w.objects.remove(obj)
        for obj in self.originals.values():
            w.objects.append(obj)
        if w.voxels is None:
            w.make_nodes()                        # (the voxel grid; the nodes are there)
        restore_nodes(w, st)
        self.nodes = {p.id: p for p in w.particles()}
        eng.objects_changed()

    def _write_nodes(self):
        eng = self.eng
        w = eng.world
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


# -- the records (state.State, state.ContactState) -------------------------------------

def record(eng):
    """The numpy engine's arrays as ``state.State`` and ``ContactState``."""
    w = eng.world
    g = eng.g_of_pid
    nd = len(eng.half)
    st = empty_state(len(g), eng.dim, nd, eng.hysteretic, eng.rest is not None)
    st.pos[:], st.vel[:], st.acc[:] = eng.q[:, g].T, eng.qd[:, g].T, eng.a[:, g].T
    st.cls[:], st.ksum[:] = eng.cls[g], eng.ksum[g]
    for d in range(nd):
        st.alive[:, d] = eng.alive[d][g]
        if eng.dm is not None:
            st.dm[:, d] = eng.dm[d][g]
        if eng.rest is not None:
            st.rest[:, d] = eng.rest[d][g]
    st.objects = [object_record(obj, pids, obj.peripheral_pids) for obj, pids in zip(eng.objs, eng.obj_pids)]
    for rec, hit in zip(st.objects, eng.obj_colliding):
        rec.colliding = bool(hit)
    st.next_oid = w.next_oid
    st.summary = eng.summary.to_json()
    st.events = eng.bridge.check.record()
    st.extra.update(eng.coasting.record())
    if eng.sleeper:
        eng.sleeper.record(st)
    return st, contact_record(eng)


def contact_record(eng):
    n = len(eng.g_of_pid)
    c, tables = eng.contacts, {}
    tables["bumpers"] = Table(np.stack([c.bumper_keys // n, c.bumper_keys % n], axis=1), dm=c.bumper_dm)
    tables["young"] = Table(np.stack([c.young_keys // n, c.young_keys % n], axis=1), rest=c.young_rest)
    dim = eng.dim
    walls = {k: (c.wall_state.get(k, 0.0), tuple(c.wall_slips.get(k, (0.0,) * dim)), float(k in c.wall_slips))
             for k in {**c.wall_state, **c.wall_slips}}
    tables["walls"] = Table.from_dict(walls, ("dm", "xi", "held"), 3)
    f = eng.field
    if f is not None:
        nb = f.n_bodies
        tables["smooth"] = Table(np.stack([f.keys // nb, f.keys % nb], axis=1), dm=f.key_dm, offset=f.key_offset,
                                 xi=f.key_xi.T, held=np.ones(len(f.keys)))
        tables["cores"] = Table(np.stack([f.core_keys // n, f.core_keys % n], axis=1), dm=f.core_dm, rest=f.core_rest)
    return ContactState(tables)


def restore(eng, st, contact):
    """Take up a checkpoint's records: nodes (where objects can fracture) and
    object list first, then the arrays, then the contacts' history."""
    w = eng.world
    if eng.bridge.nodes is not None:
        restore_nodes(w, st)
    else:                                     # the object list as the records have it: pieces made anew
        originals = eng.bridge.originals
        for obj in list(w.objects):
            w.objects.remove(obj)
        for rec in st.objects:
            obj = originals[rec.oid] if rec.oid == rec.body and rec.oid in originals else \
                SimObject.piece(originals[rec.body], rec.name, rec.oid, rec.mass, rec.k_sum_max)
            obj.n_particles = len(rec.members)
            obj.member_pids = np.asarray(rec.members, np.int64)
            obj.peripheral_pids = list(rec.peripherals)
            obj.n_peripheral = len(rec.peripherals)
            w.objects.append(obj)
        w.next_oid = st.next_oid
    g = eng.g_of_pid
    eng.q[:, g], eng.qd[:, g], eng.a[:, g] = st.pos.T, st.vel.T, st.acc.T
    eng.cls[g], eng.ksum[g] = st.cls, st.ksum
    for d in range(len(eng.half)):
        eng.alive[d][g] = st.alive[:, d]
        if eng.dm is not None:
            eng.dm[d][g] = st.dm[:, d]
        if eng.rest is not None:
            eng.rest[d][g] = st.rest[:, d]
    present = np.zeros(len(g), bool)
    for rec in st.objects:
        present[rec.members] = True
    eng.mass_g[g[~present]] = 0.0
    for lat in eng.lattices:
        eng.present[lat.index] = int(present[lat.first_pid:lat.first_pid + lat.n].sum())
    eng.objects_changed()
    eng.obj_colliding = np.array([rec.colliding for rec in st.objects], dtype=bool)
    eng.summary = ForceSummary.from_json(st.summary)
    eng.bridge.check.restore(st.events)
    _contact_restore(eng, contact)
    for lat in eng.lattices:
        if lat.movable:
            eng.all_affected[lat.index] = int(affected(eng.cls[lat.segment]).sum()) == eng.present[lat.index]
    eng.contacts.peripherals_changed()
    if eng.sleeper:
        eng.sleeper.restore(st)
    eng.measure_motion()


def _contact_restore(eng, contact):
    n = len(eng.g_of_pid)
    c = eng.contacts
    t = contact.table("bumpers")
    c.bumper_keys, c.bumper_dm = t.keys[:, 0] * n + t.keys[:, 1], t.columns["dm"]
    t = contact.table("young")
    c.young_keys, c.young_rest = t.keys[:, 0] * n + t.keys[:, 1], t.columns["rest"]
    walls = contact.table("walls").to_dict(("dm", "xi", "held"))
    c.wall_state = {k: dm for k, (dm, _, _) in walls.items()}
    c.wall_slips = {k: tuple(xi) for k, (_, xi, held) in walls.items() if held}
    f = eng.field
    if f is not None:
        t = contact.table("smooth")
        f.keys = t.keys[:, 0] * f.n_bodies + t.keys[:, 1]
        f.key_dm, f.key_offset = t.columns["dm"], t.columns["offset"]
        f.key_xi = t.columns["xi"].reshape(len(f.keys), eng.dim).T.copy()
        t = contact.table("cores")
        f.core_keys, f.core_dm, f.core_rest = t.keys[:, 0] * n + t.keys[:, 1], t.columns["dm"], t.columns["rest"]
