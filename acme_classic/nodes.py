"""The thesis's particle nodes and object list (ch. 2, "Defining Objects")
to the records of ``state`` and back, for both engines: the linked engine
walks the nodes, so its checkpoint is written from them and read back into
them; the numpy engine makes nodes only when asked (``engines/vector/
bridge.py``) and uses ``restore_nodes`` to make them, pieces included, from
its records.

    st = nodes.empty_state(n, dim, half, hysteretic, dents)
    nodes.nodes_record(world, st)       # the nodes and the object list into st
    nodes.restore_nodes(world, st)      # and back
"""

import numpy as np

from .objects import SimObject
from .state import ObjectRecord, State


def half_slots(world):
    """The even direction slots (positive offsets): half direction d is slot 2·d."""
    return list(range(0, len(world.objects.head.directions), 2)) if world.objects.head else []


def nodes_record(world, state):
    """Fill ``state`` (a ``State`` whose arrays are allocated) from the
    world's particle nodes and object list."""
    slots = half_slots(world)
    for obj in world.objects:
        for p in obj.particles():
            i = p.id
            state.pos[i], state.vel[i], state.acc[i] = p.pos, p.vel, p.acc
            state.cls[i], state.ksum[i] = p.cls, p.k_sum
            for d, slot in enumerate(slots):
                s = p.springs[slot] if slot < len(p.springs) else None
                if s is not None and s.a is p:
                    state.alive[i, d] = True
                    if state.dm is not None:
                        state.dm[i, d] = s.dm
                    if state.rest is not None:
                        state.rest[i, d] = s.rest
    state.objects = [object_record(obj, [p.id for p in obj.particles()]) for obj in world.objects]
    state.next_oid = world.next_oid


def object_record(obj, members, peripherals=None):
    """``obj`` as a ``state.ObjectRecord``: its particles ``members`` and its
    peripheral list (``peripherals``, ids in list order, or its nodes')."""
    if peripherals is None:
        peripherals = [p.id for p in obj.peripherals()]
    return ObjectRecord(obj.name, obj.id, obj.body, obj.mass, obj.k_sum_max, list(map(int, members)),
                        list(map(int, peripherals)))


def restore_nodes(world, state):
    """Put the world's particle nodes and object list back as ``state`` has
    them: every node's data and springs, the objects (pieces made from their
    scene object's record), their particle and peripheral lists in order."""
    originals = {obj.id: obj for obj in world.objects}          # the fresh world: ids are bodies
    nodes = {p.id: p for obj in originals.values() for p in obj.particles()}
    slots = half_slots(world)
    for i, p in nodes.items():
        p.pos, p.vel, p.acc = state.pos[i].tolist(), state.vel[i].tolist(), state.acc[i].tolist()
        p.cls, p.k_sum = int(state.cls[i]), float(state.ksum[i])
        for d, slot in enumerate(slots):
            s = p.springs[slot] if slot < len(p.springs) else None
            if s is None or s.a is not p:
                continue
            if not state.alive[i, d]:
                q = s.b
                p.neighbours[slot] = p.springs[slot] = None
                q.neighbours[slot ^ 1] = q.springs[slot ^ 1] = None
                continue
            if state.dm is not None:
                s.dm = float(state.dm[i, d])
            if state.rest is not None:
                s.rest = float(state.rest[i, d])
    if world.voxels is not None:
        world.voxels.lists.clear()
        for p in nodes.values():
            p.vprev = p.vnext = p.voxel = None
    for obj in list(world.objects):
        world.objects.remove(obj)
    for rec in state.objects:
        world.objects.append(_object_from(originals[rec.body], rec, nodes))
    world.next_oid = state.next_oid
    if world.voxels is not None:
        _restore_voxels(world, state, nodes)


def _object_from(original, rec, nodes):
    obj = SimObject.piece(original, rec.name, rec.oid, rec.mass, rec.k_sum_max)
    for i in rec.members:
        p = nodes[i]
        p.prev = p.next = p.next_peripheral = None
        p.obj = obj
        obj.append(p)
    for i in rec.peripherals:
        obj.append_peripheral(nodes[i])
    return obj


def voxel_order(world):
    """The voxel lists as [(voxel, object id, [particle ids in list order])] in
    the lists' own order (it decides the order pairs are found in)."""
    vox = world.voxels
    return [[list(v), oid, [p.id for p in vox.walk(head)]] for v, per in vox.lists.items() for oid, head in per.items()]


def _restore_voxels(world, state, nodes):
    vox = world.voxels
    order = state.extra.get("voxels")
    if order is None:                              # the numpy engine: membership only
        for obj in world.objects:
            for p in vox.members(obj):
                vox.insert(p)
        return
    for v, oid, pids in order:
        for i in reversed(pids):                   # insert puts a particle at the head
            vox.insert(nodes[i])
            nodes[i].voxel = tuple(v)


def empty_state(n, dim, half, hysteretic, dents):
    return State(pos=np.zeros((n, dim)), vel=np.zeros((n, dim)), acc=np.zeros((n, dim)),
                 cls=np.zeros(n, np.int8), ksum=np.zeros(n), alive=np.zeros((n, half), bool),
                 dm=np.zeros((n, half)) if hysteretic else None, rest=np.zeros((n, half)) if dents else None)


# -- the file ------------------------------------------------------------------------------
