"""ACME from Python: a scene, a run, its frames as numpy arrays (docs/api.md).

    import acme_classic as acme
    scene = acme.Scene.from_file("input/figure7_circles.dat")
    run = acme.run(scene, frames=11)          # in memory; acme.run(scene, "out/f7") writes acme-sim's folder
    run.times, run.positions(10), run.stats["kinetic"], run.measures()["restitution"]
    acme.load("out/f7").trajectory("left")    # (F, n, dim)
    sim = acme.Simulation(scene)              # by hand: sim.advance(0.5); sim.state.pos

The same model, engines and files as the commands, with no second code
path:

* ``Scene.with_values`` is ``acme-sweep --vary``'s one variant
  (``commands/variants.vary``): the same keys, the same checks.
* ``run`` builds the run as acme-sim does (its flags as keywords, checked
  by acme-sim's own option types) and runs ``simulation.Simulation.run``
  into a folder: ``out``, which then holds exactly what ``acme-sim -o out``
  writes (``run.json`` included, by the same ``runinfo.recorder``), under
  the same folder rules (a used folder is refused unless ``force=True``);
  or, with ``out=None``, a temporary folder whose files are kept in memory
  and removed, so the frames are acme-sim's to the byte either way.
* A ``Run`` reads those files with the readers the tools use
  (``frames.parse_frame``, ``commands.measures``), and its ``animate`` and
  ``export`` are acme-animate's and acme-export's.
* ``Simulation`` steps ``simulation.Simulation`` by hand and reads the
  run's ``state.State`` record (``Engine.record``): every particle by id.

Particle ids: every particle has an integer id from creation (0 to N − 1 in
frame 0's order) that follows it through fracture, pieces and
redefinition: ``Run.ids(frame)`` beside ``Run.positions(frame)``, from the
frames' id column (``frame_data="full"``) or, in plain frames, from frame
0's order for every object that has not broken (a piece's particles are −1
there).
"""

import collections
import contextlib
import os
import shutil
import tempfile
import warnings

import numpy as np

from . import runinfo
from .commands import measures as _measures
from .commands import variants
from .commands.options import DEFAULT_ENGINE, sim_parser
from .errors import SceneError, UnstableError
from .frames import (FRAME_RE, PIECES_NAME, STATS_NAME, FrameError, check_names, frame_ids,
                     parse_frame)
from .methods import METHODS
from .outputs import RUN_NAME, OutputError
from .scene import parse_scene, parse_scene_text
from .simulation import Simulation as _Loop

__all__ = ["Scene", "run", "load", "Run", "Simulation", "SceneError", "UnstableError", "OutputError", "FrameError",
           "RunWarning", "ObjectInfo"]

#: One object of a frame: its name, its particle count, its colour (r, g, b).
ObjectInfo = collections.namedtuple("ObjectInfo", "name size colour")

#: acme-sim's options that are not run() keywords, and why.
NOT_KEYWORDS = {
    "scene": "the scene is run()'s first argument",
    "output": "the folder is run()'s out=",
    "resume": "resuming a run is acme-sim --resume's",
    "plan": "a plan is acme-sim --plan's (it runs nothing)",
    "quiet": "run() prints nothing (progress= is its progress)",
    "trace": "a trace is acme-sim --trace's (it prints)",
    "trace_steps": "a trace is acme-sim --trace's (it prints)",
    "particle": "a trace is acme-sim --trace's (it prints)",
    "force": "force= is run()'s own (Simulation has no folder)",
}
INT_STATS = {"frame", "step", "objects", "particles", "springs", "broken", "dented", "colliding_pairs", "affected",
             "sleeping"}


class RunWarning(UserWarning):
    """What acme-sim says as ``warning: …`` (an overrun, a fast start, an
    object leaving the extents), said once each as a Python warning."""


# -- scenes ----------------------------------------------------------------------------

def value_text(value):
    """A Python value as scene-file words: ``(8, 0)`` -> ``"8 0"``, ``True``
    -> ``"yes"``, 0.1 -> ``"0.1"`` (the shortest text that reads back the same
    float), text as it is."""
    if isinstance(value, str):
        return value.strip()
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    if isinstance(value, (list, tuple, np.ndarray)):
        return " ".join(value_text(v) for v in value)
    raise TypeError(f"a scene value is text, a number, yes/no or a sequence of numbers, got {type(value).__name__}")


class Scene:
    """A scene file's text, checked by the scene parser (``SceneError``, with
    ``FILE:LINE``, for anything wrong), and the acme-sim flags a variant sets
    (``with_values``' methods and engine).

    ``text`` the scene file as read, ``path`` where it came from (the name
    errors give), ``flags`` {option: value}, ``objects`` the object names,
    ``dim`` 2 or 3; ``parse()`` a new ``scene.Scene`` of it.
    """

    def __init__(self, text, path="<text>", flags=None):
        self.text, self.path, self.flags = text, path, dict(flags or {})
        parsed = self.parse()
        self.objects = [o.name for o in parsed.objects]
        self.dim = parsed.dim

    @classmethod
    def from_file(cls, path):
        """The scene in the file at ``path`` (docs/FORMATS.md)."""
        path = os.fspath(path)
        return cls(parse_scene(path).text, path)

    @classmethod
    def from_text(cls, text, name="<text>"):
        """The scene in ``text``; ``name`` is what its errors call it."""
        return cls(text, name)

    def parse(self):
        """A new ``scene.Scene`` of the text (a run changes its own: ``cells auto``)."""
        return parse_scene_text(self.text, self.path)

    def with_values(self, values):
        """A variant: ``values`` {KEY: value} set, each key as ``acme-sweep
        --vary`` takes it (``"ball.velocity": (8, 0)``, ``"*.cells": 24``,
        ``"frames": 21``, ``"contact": "all"``, ``"engine": "linked"``); a
        method or the engine becomes a flag of the runs.  ValueError names a
        key that is none or a value the scene parser refuses (with its
        ``FILE with KEY=VALUE:LINE``)."""
        texts = {key: value_text(value) for key, value in values.items()}
        try:
            text, flags = variants.vary(self.text, texts, self.path, scene=self.parse())
        except variants.SweepError as exc:
            raise ValueError(str(exc).removeprefix("--vary ")) from None
        new = dict(self.flags)
        new.update((flags[k].lstrip("-").replace("-", "_"), flags[k + 1]) for k in range(0, len(flags), 2))
        where = f"{self.path} with " + " ".join(f"{k}={v}" for k, v in texts.items())
        return Scene(text, where, new)

    def __repr__(self):
        flags = f", flags={self.flags}" if self.flags else ""
        return f"Scene({self.path!r}, {self.dim}D, objects {self.objects}{flags})"


def _as_scene(scene):
    if isinstance(scene, Scene):
        return scene
    if isinstance(scene, (str, os.PathLike)):
        return Scene.from_file(scene)
    raise TypeError(f"a Scene or a scene file's path, got {type(scene).__name__}")


# -- the flags as keywords -------------------------------------------------------------

def _options(scene, options):
    """The run's flags: the scene's (``with_values``'), then ``options``, each
    checked as acme-sim checks it (its option types and choices); TypeError
    for a keyword that is no acme-sim option, ValueError for a bad value."""
    actions = sim_parser().flags()
    given = dict(scene.flags)
    for name, value in options.items():
        if name in given and given[name] != value:
            raise ValueError(f"{name}={value!r}, but the scene's variant sets {name} {given[name]!r}")
        given[name] = value
    flags = {}
    for name, value in given.items():
        if name in NOT_KEYWORDS or name not in actions:
            why = NOT_KEYWORDS.get(name) or "acme-sim's options are docs/FORMATS.md's: " + ", ".join(
                sorted(d for d in actions if d not in NOT_KEYWORDS))
            raise TypeError(f"no keyword {name}=: {why}")
        if value is None:
            continue
        action = actions[name]
        if action.nargs == 0:                                   # --classic
            if not isinstance(value, (bool, np.bool_)):
                raise ValueError(f"{name} is True or False, got {value!r}")
            flags[name] = bool(value)
            continue
        text = value_text(value)
        try:
            converted = action.type(text) if action.type else text
        except Exception as exc:                               # argparse.ArgumentTypeError
            raise ValueError(f"{name} {exc}") from None
        if action.choices and converted not in action.choices:
            raise ValueError(f"{name} must be one of {', '.join(action.choices)}, got {text!r}")
        flags[name] = converted
    engine = flags.setdefault("engine", DEFAULT_ENGINE)
    if flags.get("precision", "double") != "double" and engine != "numpy":
        raise ValueError(f"precision={flags['precision']!r} is the numpy engine's (the linked engine is float64 "
                         f"throughout)")
    if (flags.get("kernels") or flags.get("threads")) and engine != "numpy":
        raise ValueError("kernels and threads choose the numpy engine's path (the linked engine is pure Python)")
    from .engines.vector import compiled
    compiled.choose(flags.get("kernels"), flags.get("precision", "double"))      # ValueError: no numba
    return flags


def _loop(scene, flags, warn):
    """The run loop (``simulation.Simulation``) of ``scene`` with ``flags``, as acme-sim builds it."""
    flags = dict(flags)
    methods = {key: flags.pop(key) for key in METHODS if key in flags}
    return _Loop(scene.parse(), warn=warn or _warn, methods=methods, **flags)


def _warn(message):
    warnings.warn(message, RunWarning, stacklevel=4)


# -- running ---------------------------------------------------------------------------

def run(scene, out=None, *, force=False, progress=None, warn=None, **options):
    """Run ``scene`` (a ``Scene`` or a scene file's path) and return its ``Run``.

    ``options`` are acme-sim's flags as keywords, checked as acme-sim checks
    them: ``frames=``, ``interval=``, ``frame_time=``, ``engine=``
    ("numpy", "linked"), ``kernels=``, ``threads=``, ``precision=``,
    ``frame_data=`` ("positions", "full"), ``classic=True``, each method
    (``contact="all"`` …), ``checkpoint_every=``.

    ``out=None``: the frames kept in memory (``Run.folder`` is None).  A
    folder: what ``acme-sim SCENE -o out`` writes, byte for byte, under its
    rules: a new or empty folder, or over a run there with ``force=True``
    (``OutputError`` otherwise, nothing written).

    ``progress(done, total)`` after each frame stored; ``warn(message)``
    for the run's warnings (default: ``RunWarning``, once each).  An
    unstable run raises ``UnstableError`` with ``.run``, the ``Run`` of the
    frames stored until then.
    """
    scene = _as_scene(scene)
    loop = _loop(scene, _options(scene, options), warn)
    if out is None:
        with tempfile.TemporaryDirectory(prefix="acme-run-") as tmp:
            folder = os.path.join(tmp, "run")
            try:
                _drive(loop, folder, progress, False)
            except UnstableError as exc:
                exc.run = Run(files=_files(folder))
                raise
            return Run(files=_files(folder))
    out = os.fspath(out)
    try:
        _drive(loop, out, progress, force)
    except UnstableError as exc:
        exc.run = load(out)
        raise
    return load(out)


def _drive(loop, folder, progress, force):
    def told(done, sim):
        if progress:
            progress(done, sim.frames)
    loop.run(folder, runinfo.recorder(folder, told), force=force)


def _files(folder):
    """{name: bytes} of the run files in ``folder`` (what a Run kept in memory holds)."""
    out = {}
    for name in sorted(os.listdir(folder)):
        path = os.path.join(folder, name)
        if not name.startswith(".") and os.path.isfile(path):
            with open(path, "rb") as handle:
                out[name] = handle.read()
    return out


def load(folder):
    """The ``Run`` of a run folder, finished or still running (the frames
    stored when it is called: ``load`` again for later ones).  FrameError
    for a folder with no frames or frames of two runs."""
    folder = os.fspath(folder)
    if not os.path.isdir(folder):
        raise FrameError(folder, None, "no such folder")
    return Run(folder=folder)


# -- a run's frames --------------------------------------------------------------------

class Run:
    """A run's frames, ``stats.csv``, ``pieces.csv`` and ``run.json``: from a
    folder (``load``, ``run(scene, out)``) or kept in memory (``run(scene)``).

    ``times`` (F,) the frames' times; ``frame(k)`` frame k as read
    (``frames.Frame``); ``positions(k)`` (N, dim), ``velocities(k)``,
    ``ids(k)`` (N,) and ``classes(k)`` in frame-file order (an object's
    particles in turn, its particle list's order), or one object's with
    ``object=NAME``; ``objects(k)`` the objects (``ObjectInfo``: name,
    size, colour); ``stats`` and ``pieces`` the tables; ``info`` run.json;
    ``measures()`` acme-sweep's measures; ``trajectory(name)``;
    ``animate(path)``, ``export(path)``.
    """

    def __init__(self, folder=None, files=None):
        self.folder = folder
        self._files = files
        names = self._names()
        if not names:
            raise FrameError(folder or "<run>", None, "no frame files (frameNNNN.txt): not a run folder")
        check_names([os.path.join(folder or "", n) for n in names])
        self._stats = self._table(STATS_NAME)
        self._count = min(len(names), len(self._stats[1])) if self._stats else 0
        self._frame_names = names[:self._count]
        self._cache = collections.OrderedDict()
        self.info = runinfo.loads(self._text(RUN_NAME)) if self._has(RUN_NAME) else None

    # the files, on disk or in memory
    def _names(self):
        listed = self._files if self._files is not None else os.listdir(self.folder)
        found = sorted((int(m.group(1)), n) for n in listed if (m := FRAME_RE.match(n)))
        return [n for _, n in found]

    def _has(self, name):
        return name in self._files if self._files is not None else os.path.isfile(os.path.join(self.folder, name))

    def _text(self, name):
        if self._files is not None:
            return self._files[name].decode("utf-8")
        with open(os.path.join(self.folder, name), encoding="utf-8") as handle:
            return handle.read()

    def _table(self, name):
        """(header, rows of strings) of a CSV run file, or None if there is none."""
        if not self._has(name):
            return None
        lines = [line for line in self._text(name).split("\n") if line.strip()]
        return lines[0].split(","), [line.split(",") for line in lines[1:]]

    def __len__(self):
        return self._count

    def __repr__(self):
        where = self.folder if self.folder is not None else "in memory"
        return f"<Run {where}: {self._count} frames, t = {self.times[-1] if self._count else 0:.6g}>"

    # -- frames
    def frame(self, k):
        """Frame ``k`` (a number from 0; negative counts from the end) as read: ``frames.Frame``."""
        k = range(self._count)[k]
        if k not in self._cache:
            if len(self._cache) > 16:
                self._cache.popitem(last=False)
            name = self._frame_names[k]
            self._cache[k] = parse_frame(self._text(name), os.path.join(self.folder or "<run>", name))
        return self._cache[k]

    @property
    def times(self):
        """The frames' simulated times, (F,)."""
        return self.stats_array["time"] if self._count else np.zeros(0)

    @property
    def dim(self):
        return self.frame(0).dim

    def objects(self, k):
        """The objects of frame ``k`` in file order: ``ObjectInfo`` (name, size, colour)."""
        return [ObjectInfo(name, len(pts), colour) for name, colour, pts in self.frame(k).objects]

    def _pick(self, k, arrays, per_particle, name):
        """Frame ``k``'s ``arrays`` (one per object) joined in file order, or object ``name``'s."""
        frame = self.frame(k)
        if name is None:
            return np.concatenate(arrays) if arrays else np.zeros((0,) + per_particle)
        names = [n for n, _, _ in frame.objects]
        if name not in names:
            raise KeyError(f"no object '{name}' in frame {frame.number} (it has {', '.join(names) or 'none'})")
        return arrays[names.index(name)]

    def positions(self, k, object=None):
        """Frame ``k``'s particle positions, (N, dim), in frame-file order (or ``object``'s)."""
        return self._pick(k, [p for _, _, p in self.frame(k).objects], (self.dim,), object)

    def velocities(self, k, object=None):
        """Frame ``k``'s particle velocities, (N, dim): frames made with ``frame_data="full"``."""
        frame = self.frame(k)
        if not frame.full:
            raise ValueError("these frames hold positions only: make the run with frame_data='full' "
                             "(acme-sim --frame-data full) for velocities")
        return self._pick(k, frame.velocities, (self.dim,), object)

    def classes(self, k, object=None):
        """Frame ``k``'s particle classes (``classes``' codes), (N,): full frames."""
        frame = self.frame(k)
        if not frame.full:
            raise ValueError("these frames hold positions only: make the run with frame_data='full' for classes")
        return self._pick(k, frame.classes, (), object)

    def ids(self, k, object=None):
        """Frame ``k``'s particle ids, (N,) int64, in frame-file order: the
        frames' own (full frames), else frame 0's for an object that has not
        broken and −1 for a piece's particles (``frames.frame_ids``)."""
        frame = self.frame(k)
        return self._pick(k, frame_ids(frame, self.frame(0)), (), object)

    def trajectory(self, name):
        """(F, n, dim): the positions, frame by frame, of the n particles
        object ``name`` has in the first frame it is in (a scene object:
        frame 0), followed by id through its fracture into pieces; NaN in a
        frame without the particle (before a piece is made, after it leaves
        the extents).  ValueError where the frames cannot tell which particle
        is which (pieces in plain frames: use ``frame_data="full"``)."""
        first = next((k for k in range(self._count) if name in (n for n, _, _ in self.frame(k).objects)), None)
        if first is None:
            raise KeyError(f"no object '{name}' in any frame")
        want = self.ids(first, name)
        if (want < 0).any():
            raise ValueError(f"frame {first} does not say which particles '{name}' holds (plain frames carry no "
                             f"ids for pieces): make the run with frame_data='full'")
        out = np.full((self._count, len(want), self.dim), np.nan)
        for k in range(self._count):
            ids = self.ids(k)
            where = {pid: j for j, pid in enumerate(ids.tolist()) if pid >= 0}
            rows = np.array([where.get(pid, -1) for pid in want.tolist()], dtype=np.int64)
            if (ids < 0).any() and (rows < 0).any():
                raise ValueError(f"'{name}' broke by frame {k}, and plain frames carry no ids for pieces: make "
                                 f"the run with frame_data='full' to follow it")
            found = rows >= 0
            out[k, found] = self.positions(k)[rows[found]]
        return out

    # -- tables
    @property
    def stats_array(self):
        """``stats.csv`` as a numpy structured array (one row per frame)."""
        header, rows = self._stats if self._stats else (list(_STATS_COLUMNS), [])
        rows = rows[:self._count]
        dtype = [(h, np.int64 if h in INT_STATS else np.float64) for h in header]
        return np.array([tuple(_number(v, t) for v, (_, t) in zip(r, dtype)) for r in rows], dtype=dtype)

    @property
    def stats(self):
        """``stats.csv`` (docs/FORMATS.md): a pandas DataFrame when pandas is
        installed, else a numpy structured array; ``stats["kinetic"]`` either way."""
        return _frame_or_array(self.stats_array)

    @property
    def pieces(self):
        """``pieces.csv``: a row per piece (piece, parent, step, time,
        particles); a DataFrame with pandas, else a structured array."""
        table = self._table(PIECES_NAME)
        rows = table[1] if table else []
        width = max([len(r[0]) for r in rows] + [len(r[1]) for r in rows] + [1])
        dtype = [("piece", f"U{width}"), ("parent", f"U{width}"), ("step", np.int64), ("time", np.float64),
                 ("particles", np.int64)]
        array = np.array([(r[0], r[1], int(r[2]), float(r[3]), int(r[4])) for r in rows], dtype=dtype)
        return _frame_or_array(array)

    def measures(self):
        """acme-sweep's measures of this run (``commands.measures.measure``:
        restitution, contact time, closest approach, fragments per body …; docs/sweep.md)."""
        rows = [{h: float(v) for h, v in zip(self._stats[0], r)} for r in self._stats[1][:self._count]] \
            if self._stats else []
        return _measures.measure(rows, lambda number: self.frame(number), set(range(self._count)), self.info)

    # -- the tools
    def animate(self, path, **options):
        """acme-animate's GIF of the frames at ``path``; ``options``:
        ``size=(w, h)``, ``fps=``, ``view=`` ("xy", "xz", "yz", "iso"),
        ``colour_by=`` ("thesis", "piece", "class"), ``png=True`` (a folder
        run only: the pictures go beside its frames).  Returns the path."""
        from .animate import animate
        if options.get("png") and self.folder is None:
            raise ValueError("png=True writes frameNNNN.png beside the frame files, and this run's are in memory: "
                             "run it into a folder (out=)")
        with self._on_disk() as folder:
            return animate(folder, os.fspath(path), **options)[0]

    def export(self, path, format="xyz", frames=None):
        """acme-export's file at ``path``: ``format`` "xyz" (extended XYZ,
        every frame) or "vtk" (a .pvd and its .vtp files); ``frames`` (A, B)
        the frame numbers to take, both included.  Returns the path."""
        from .export import export
        with self._on_disk() as folder:
            return export(folder, os.fspath(path), format, frames)[0]

    def _on_disk(self):
        """The run's folder: its own, or for a run in memory its files in a temporary one."""
        if self.folder is not None:
            return contextlib.nullcontext(self.folder)
        return _Written(self._files)


_STATS_COLUMNS = ("frame", "step", "time")


def _number(text, kind):
    return int(float(text)) if kind is np.int64 else float(text)


def _frame_or_array(array):
    try:
        import pandas
    except ImportError:
        return array
    return pandas.DataFrame(array)


class _Written:
    """A run kept in memory, written into a temporary folder for a tool that reads folders."""

    def __init__(self, files):
        self.files = files

    def __enter__(self):
        self.tmp = tempfile.mkdtemp(prefix="acme-run-")
        folder = os.path.join(self.tmp, "run")
        os.mkdir(folder)
        for name, data in self.files.items():
            with open(os.path.join(folder, name), "wb") as handle:
                handle.write(data)
        return folder

    def __exit__(self, *exc):
        shutil.rmtree(self.tmp, ignore_errors=True)
        return False


# -- stepping by hand ------------------------------------------------------------------

class Simulation:
    """A run stepped by hand, for a notebook: the run acme-sim would make of
    ``scene`` with ``options`` (``run``'s keywords), stepped interval by
    interval, its state read as arrays.

        sim = Simulation(scene)
        sim.advance(0.5)                       # whole intervals until t >= 0.5
        sim.time, sim.steps, sim.state.pos     # state.State: every particle by id
        sim.positions("left"), sim.objects()

    ``step()`` one interval (the chapter 4 timestep, forces, fracture: one
    ``Engine.advance``); ``advance(t, progress=)`` whole intervals until the
    simulated time is ``t`` or past it, ``progress(time, t)`` after each;
    ``advance_frame(n)`` on to frame n as the run steps to it, so the
    state there is the one frame n of ``run`` stores.  ``state`` is
    the ``state.State`` record now (``pos``, ``vel``, ``acc`` (N, dim) and
    ``cls`` (N,) indexed by particle id; ``objects`` the object list with
    each object's ids, ``members``).  ``loop`` is the ``simulation.Simulation``
    underneath.  An unstable interval raises ``UnstableError``.
    """

    def __init__(self, scene, warn=None, **options):
        self.scene = _as_scene(scene)
        self.loop = _loop(self.scene, _options(self.scene, options), warn)
        self._record = None

    @property
    def time(self):
        return self.loop.state.time

    @property
    def steps(self):
        """Time intervals stepped so far."""
        return self.loop.state.step

    @property
    def dt(self):
        """The last interval's length."""
        return self.loop.state.dt

    def step(self):
        """One time interval; returns its length."""
        self._record = None
        return self.loop.step()

    def advance(self, t, progress=None):
        """Whole intervals until the simulated time is ``t`` or past it (the
        intervals the run takes: no interval is cut short); returns the time."""
        while self.loop.state.time < t:
            self.step()
            if progress:
                progress(self.loop.state.time, t)
        return self.loop.state.time

    def advance_frame(self, number):
        """On to frame ``number`` as the run steps to it, frame after frame (in
        ``frame_time`` mode the interval before each frame ends on it), so
        from the start, or from a frame reached so, the state is the one
        ``run`` stores as frame ``number``; returns the time."""
        self._record = None
        for k in range(1, number + 1):                  # a frame already passed returns at once
            self.loop.advance_frame(k)
        return self.loop.state.time

    @property
    def state(self):
        """The ``state.State`` record now: particles by id (``pos``, ``vel``,
        ``acc``, ``cls``), springs, the object list (``objects``: name,
        ``members`` ids in list order)."""
        if self._record is None:
            self._record = self.loop.engine.record()[0]
        return self._record

    def objects(self):
        """The objects now, in list order: ``ObjectInfo`` (name, size, colour)."""
        colour = {obj.name: tuple(obj.color) for obj in self.loop.world.objects}
        return [ObjectInfo(rec.name, len(rec.members), colour.get(rec.name)) for rec in self.state.objects]

    def ids(self, object=None):
        """The particle ids in frame order (every object's in turn), or ``object``'s."""
        records = self.state.objects
        if object is not None:
            found = [r for r in records if r.name == object]
            if not found:
                raise KeyError(f"no object '{object}' now (there are {', '.join(r.name for r in records)})")
            records = found
        return np.array([i for r in records for i in r.members], dtype=np.int64)

    def positions(self, object=None):
        """Positions now, (N, dim) in frame order (or ``object``'s)."""
        return self.state.pos[self.ids(object)]

    def velocities(self, object=None):
        """Velocities now, (N, dim) in frame order (or ``object``'s)."""
        return self.state.vel[self.ids(object)]

    def __repr__(self):
        return f"<Simulation {self.scene.path}: t = {self.time:.6g}, {self.steps} steps>"

