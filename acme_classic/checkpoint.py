"""Checkpoints: a run's records (``state``) at its last stored frame, so a
run that dies (Ctrl-C, a killed job, a full disk, a power cut) resumes from
there and writes the same frames to the bit (``acme-sim --resume``).

With every frame the run writes ``checkpoint.npz`` beside ``stats.csv``:
``RunState``, ``State`` and ``ContactState`` as numpy arrays plus a JSON
manifest (what the run was made from: the scene file's text, hashed, the
flags that change its frames, the format), written to a temporary name and
renamed, as the frames are.  Only the latest is kept.  The order on disk is
frame, ``stats.csv``, ``pieces.csv``, checkpoint: a run killed anywhere,
even in the middle of a write, leaves a whole checkpoint of some frame n
and every frame up to n whole; resuming replays from n (rewriting frame
n + 1 to the same bytes if it was there).

``nodes_record`` and ``restore_nodes`` turn the thesis's particle nodes and
object list into ``State`` and back, for both engines (the numpy engine
keeps nodes where objects can fracture).  ``read`` refuses a checkpoint of
another format, scene or set of flags (``CheckpointError``, exit 2).
"""

import hashlib
import json
import os
import zipfile

import numpy as np

from .version import __version__
from .frames import CHECKPOINT_NAME
from .outputs import atomic
from .objects import SimObject
from .state import CONTACT_TABLES, Asleep, ContactState, ObjectRecord, RunState, State, Table

FORMAT = 1
ARRAYS = ("pos", "vel", "acc", "cls", "ksum", "alive", "dm", "rest")


class CheckpointError(Exception):
    """A checkpoint that cannot be resumed from: one line, exit 2."""


def scene_hash(text):
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


# -- the particle nodes <-> State ------------------------------------------------------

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

def write(folder, manifest, run, state, contact):
    """``checkpoint.npz`` in ``folder``, whole or not at all."""
    arrays = {name: getattr(state, name) for name in ARRAYS if getattr(state, name) is not None}
    for i, rec in enumerate(state.objects):
        arrays[f"objects/{i}/members"] = np.asarray(rec.members, np.int64)
        arrays[f"objects/{i}/peripherals"] = np.asarray(rec.peripherals, np.int64)
    for i, rec in enumerate(state.asleep):
        for key, value in rec.arrays.items():
            arrays[f"asleep/{i}/{key}"] = value
    for name, table in contact.tables.items():
        arrays[f"contact/{name}/keys"] = table.keys
        for key, value in table.columns.items():
            arrays[f"contact/{name}/{key}"] = value
    meta = dict(manifest, format=FORMAT, version=__version__, run=run.to_json(),
                objects=[dict(r.to_json(), members=None, peripherals=None) for r in state.objects],
                asleep=[{"oid": r.oid, "scalars": r.scalars} for r in state.asleep],
                next_oid=state.next_oid, summary=state.summary, events=state.events,
                quiet_since=list(state.quiet_since.items()), sleep_steps=state.sleep_steps, extra=state.extra,
                contact=sorted(contact.tables))
    arrays["manifest"] = np.frombuffer(json.dumps(meta).encode("utf-8"), dtype=np.uint8)
    with atomic(os.path.join(folder, CHECKPOINT_NAME), "wb", fsync=True) as handle:
        np.savez(handle, **arrays)


def read(folder):
    """(manifest, RunState, State, ContactState) of ``folder``'s checkpoint."""
    path = os.path.join(folder, CHECKPOINT_NAME)
    if not os.path.exists(path):
        raise CheckpointError(f"{folder} holds no checkpoint ({CHECKPOINT_NAME}): nothing to resume (a run "
                              f"writes one with every frame it stores)")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
        meta = json.loads(arrays.pop("manifest").tobytes().decode("utf-8"))
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError, UnicodeDecodeError) as exc:
        raise CheckpointError(f"{path} is damaged ({exc.__class__.__name__}: {exc}); resume cannot use it") from None
    if meta.get("format") != FORMAT:
        raise CheckpointError(f"{path} is of checkpoint format {meta.get('format')}, this acme_classic reads "
                              f"format {FORMAT}: run the scene again")
    state = State(**{name: arrays[name] for name in ARRAYS if name in arrays})
    state.objects = [ObjectRecord(**dict(r, members=arrays[f"objects/{i}/members"].tolist(),
                                         peripherals=arrays[f"objects/{i}/peripherals"].tolist()))
                     for i, r in enumerate(meta["objects"])]
    state.asleep = [Asleep(r["oid"], {k.split("/", 2)[2]: v for k, v in arrays.items() if k.startswith(f"asleep/{i}/")},
                           r["scalars"]) for i, r in enumerate(meta["asleep"])]
    state.next_oid, state.summary, state.events = meta["next_oid"], meta["summary"], meta["events"]
    state.quiet_since = dict((int(k), v) for k, v in meta["quiet_since"])
    state.sleep_steps, state.extra = meta["sleep_steps"], meta["extra"]
    contact = ContactState()
    for name in meta["contact"]:
        width, columns = CONTACT_TABLES[name]
        table = Table.__new__(Table)
        table.keys = arrays[f"contact/{name}/keys"].reshape(-1, width)
        table.columns = {c: arrays[f"contact/{name}/{c}"] for c in columns}
        contact.tables[name] = table
    return meta, RunState.from_json(meta["run"]), state, contact


def read_manifest(folder):
    """The manifest of ``folder``'s checkpoint alone, its arrays left unread
    (what the run was made from, and its ``gravity``, for the animator);
    None when there is none or it cannot be read."""
    try:
        with zipfile.ZipFile(os.path.join(folder, CHECKPOINT_NAME)) as archive, archive.open("manifest.npy") as handle:
            data = np.lib.format.read_array(handle, allow_pickle=False)
        return json.loads(data.tobytes().decode("utf-8"))
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError, UnicodeDecodeError):
        return None


def mismatch(meta, manifest):
    """What differs between a checkpoint's manifest and this run's, or None."""
    if meta.get("scene") != manifest["scene"]:
        return "it was made from another scene file (or this one has changed since)"
    for key, value in manifest["flags"].items():
        if meta["flags"].get(key) != value:
            return f"it was made with {key} {meta['flags'].get(key)!r}, this run asks for {value!r}"
    return None
