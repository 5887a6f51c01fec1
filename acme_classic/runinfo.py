"""``run.json``: what a run was made with, and where (docs/FORMATS.md, "run.json").

A run folder's frames say what happened; ``run.json`` beside them says what
made them, so a study can trust a folder it finds months later:

    {
     "acme_run": 1,
     "acme_classic": "0.4.0",                  the package's version (``version``)
     "started": "2026-12-18T17:30:02+00:00",   UTC, when frame 0 was stored
     "scene": "input/figure7_circles.dat", "scene_sha256": "…",
     "settings": {"engine": "numpy", "kernels": "numpy", "methods": {…}, "frames": 31, …},
     "threads": null,                          the compiled kernels' at the start (null: another path)
     "objects": {"left": {"cells": 24, "spacing": 0.5, "auto": false}, …},
     "machine": {"cores": 2, "numba": "0.60.0", "python": "3.11.2", "numpy": "2.1.0", …}
    }

``settings`` is the checkpoint's manifest (the flags that change the frames,
the methods in force among them); ``objects`` the grid each scene object was
made on (``cells`` as ``cells auto`` chose it, and the lattice spacing).  A
resumed run keeps the file and adds a line to ``resumed`` (the frame it went
on from, the date, the version and the machine).  acme-sweep adds its own
keys to the same file (the hash of the variant, its values and its row).

``recorder(folder, progress)`` is the ``Simulation.run`` progress callback
that writes the file when frame 0 is stored (or the resumed run starts),
then passes every call on to ``progress``: acme-sim and ``acme_classic.run``
both write it so.  The file is written whole (``outputs.atomic``) and
starts as ``outputs.RUN_MAGIC`` says, so the folder rules know it for
ACME's own (``--force`` removes it; a stray ``run.json`` is refused).
"""

import datetime
import json
import os
import platform

from .outputs import RUN_MAGIC, RUN_NAME, atomic
from .version import __version__

FORMAT = 1


def now():
    """The date and time, UTC, to the second (ISO 8601)."""
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


def machine():
    """The machine a run is on: its cores, whether numba is there (its
    version, or None: the numpy path only), Python, numpy, the platform."""
    from importlib import metadata
    from .engines.vector import compiled
    import numpy
    try:
        numba = metadata.version("numba") if compiled.AVAILABLE else None
    except metadata.PackageNotFoundError:
        numba = None
    try:
        usable = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        usable = os.cpu_count()
    return {"cores": os.cpu_count(), "usable_cores": usable, "numba": numba, "python": platform.python_version(),
            "numpy": numpy.__version__, "platform": platform.platform(), "host": platform.node()}


def record(sim):
    """The ``run.json`` of a run (a ``simulation.Simulation``) at its start."""
    manifest = sim.manifest()
    spacing = {obj.name: obj.spacing for obj in sim.world.objects}
    objects = {spec.name: {"cells": spec.cells, "spacing": spacing.get(spec.name), "auto": bool(spec.auto)}
               for spec in sim.scene.objects}
    threads = getattr(sim.engine, "threads", None) if sim.kernels == "compiled" else None
    return {"acme_run": FORMAT, "acme_classic": __version__, "started": now(), "scene": sim.scene.path,
            "scene_sha256": manifest["scene"], "settings": manifest["flags"], "threads": threads,
            "objects": objects, "machine": machine()}


def dumps(info):
    """``info`` as run.json's text (its first key ``acme_run``)."""
    info = dict({"acme_run": FORMAT}, **info)
    text = json.dumps(info, indent=1) + "\n"
    assert text.startswith(RUN_MAGIC)
    return text


def write(folder, info):
    """``folder``'s run.json, whole or not at all."""
    with atomic(os.path.join(folder, RUN_NAME), encoding="utf-8") as handle:
        handle.write(dumps(info))


def read(folder):
    """``folder``'s run.json as a dict, or None where there is none (a run
    made before it, or not ACME's)."""
    try:
        with open(os.path.join(folder, RUN_NAME), encoding="utf-8") as handle:
            text = handle.read()
    except (OSError, UnicodeDecodeError):
        return None
    return loads(text)


def loads(text):
    """run.json's text as a dict, or None if it is not ACME's."""
    if not text.startswith(RUN_MAGIC):
        return None
    try:
        info = json.loads(text)
    except ValueError:
        return None
    return info if isinstance(info, dict) else None


def started(folder, sim):
    """Write ``folder``'s run.json for ``sim`` as it starts: a new run's
    record, or for a resumed run the one there with a line added to
    ``resumed``."""
    if sim.resumed_from is None:
        write(folder, record(sim))
        return
    info = read(folder) or record(sim)
    info.setdefault("resumed", []).append({"frame": sim.resumed_from, "date": now(), "acme_classic": __version__,
                                           "machine": machine()})
    write(folder, info)


def recorder(folder, progress=None):
    """A ``Simulation.run`` progress callback ``(done, sim)`` that writes
    ``folder``'s run.json at its first call (frame 0 stored, or the resumed
    run started: ``started``), and passes every call on to ``progress``."""
    state = {"written": False}

    def callback(done, sim):
        if not state["written"]:
            state["written"] = True
            started(folder, sim)
        if progress:
            progress(done, sim)
    return callback
