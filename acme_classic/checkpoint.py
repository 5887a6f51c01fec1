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

This module is the file format only: the engines write their working
form into the records (``nodes`` for the particle nodes).  ``read``
refuses a checkpoint of another format, scene or set of flags
(``CheckpointError``, exit 2).
"""

import hashlib
import json
import os
import zipfile

import numpy as np

from .version import __version__
from .frames import CHECKPOINT_NAME
from .outputs import atomic
from .state import CONTACT_TABLES, Asleep, ContactState, ObjectRecord, RunState, State, Table

FORMAT = 1
ARRAYS = ("pos", "vel", "acc", "cls", "ksum", "alive", "dm", "rest")


class CheckpointError(Exception):
    """A checkpoint that cannot be resumed from: one line, exit 2."""


def scene_hash(text):
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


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
