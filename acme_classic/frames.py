"""Chapter 6, "Animation": the frame files and ``stats.csv`` (docs/FORMATS.md).

"Results from the simulation are stored in data files and animation is a
post-simulation function based on the data files."  One file per stored
frame: the scene extents (so the boundaries can be drawn), the number of
objects, and per object its name, colour, particle count and the positions
of its particles:

    ACME-FRAME 1
    frame 12
    step 120
    time 0.0123456789
    extents 0 0 0 40 40 40
    objects 2
    object ball_a 255 0 0 1234
    x y z                 (one line per particle, 10 significant digits)
    ...

Files are ``frame0000.txt``, ``frame0001.txt``, … (at least 4 digits).  Every
file, ``stats.csv`` included, is written to a temporary name in the same
folder and renamed (``outputs.atomic``), so a file on disk is always whole.

Extension, ``acme-sim --frame-data full``: each particle line also carries
its velocity and its class (``classes``: 1 peripheral, 2 interior, 5
colliding, 6 affected interior, 7 affected peripheral, 8 colliding interior),
after a ``#``, and the first line announces them:

    ACME-FRAME 1 # columns x y z # vx vy vz class
    ...
    4.25 3.5 2.0 # -1.5 0 0.25 7

A reader of the plain format that drops what follows a ``#`` (as scene files do), or
reads the first 2 or 3 numbers of a line, reads the positions unchanged.

Full frames also end each line with the particle's id (``... class id``,
announced as ``# vx vy vz class id``): an integer every particle gets at
creation, 0 to N − 1 in frame 0's order, that follows it through fracture,
pieces and redefinition (``state.State`` is indexed by it).  Full frames
written before the id column (``... class``) still read, their ids None;
``frame_ids`` gives a frame's ids either way, from frame 0's order where
the frame does not carry them.

``read_frame`` parses a frame back (for the animator and the tests) and
raises ``FrameError`` naming the file and line of anything malformed (a
count below 0, extents not finite or empty, a colour beyond 0..255, a number
not finite, a line too many or too few); ``read_run`` also refuses a frame
that cannot follow the one before it in one run.
"""

import math
import os

import numpy as np

# The names of a run's files and the way every file is written live in ``outputs``
# (what may be written); kept importable from here.
from .outputs import CHECKPOINT_NAME, FRAME_MAGIC as MAGIC, FRAME_RE, PIECES_NAME, STATS_NAME  # noqa: F401
from .outputs import OutputError, atomic  # noqa: F401

BLOCK = 8192         # particles formatted at a time
STATS_COLUMNS = ("frame", "step", "time", "dt", "kinetic", "potential", "momentum_x", "momentum_y",
                 "momentum_z", "objects", "particles", "springs", "broken", "dented",
                 "colliding_pairs", "affected", "sleeping", "dropped", "gravity")
PIECES_COLUMNS = ("piece", "parent", "step", "time", "particles")


class FrameError(Exception):
    """A malformed frame file: ``path:line: message``."""

    def __init__(self, path, line, message):
        self.path, self.line, self.message = path, line, message
        where = f"{path}:{line}" if line else f"{path}"
        super().__init__(f"{where}: {message}")


def frame_name(number, total):
    width = max(4, len(str(max(0, total - 1))))
    return f"frame{number:0{width}d}.txt"


def format_positions(positions, extra=None):
    """Positions (n × dim, array or nested lists) as text lines; with
    ``extra`` (n × k: velocities then the class), those after a ``#``."""
    arr = np.asarray(positions, dtype=np.float64)
    if arr.size == 0:
        return ""
    if arr.ndim == 1:
        arr = arr[None, :]
    line = " ".join(["%.10g"] * arr.shape[1])
    if extra is not None:
        extra = np.asarray(extra, dtype=np.float64)
        line += " # " + " ".join(["%.10g"] * (extra.shape[1] - 1) + ["%d"])
        arr = np.concatenate([arr, extra], axis=1)
    line += "\n"                                         # one %-format per block: fast
    return (line * arr.shape[0]) % tuple(arr.ravel().tolist())


def format_block(positions, extra=None, formatter=None):
    """``format_positions``'s text, made by ``formatter`` where one is given
    (the compiled path's, ``engines.vector.compiled.text.format_rows``: the
    same bytes); the rows it leaves (numbers out of its exact range) are
    formatted here."""
    if formatter is None:
        return format_positions(positions, extra)
    arr = np.asarray(positions, dtype=np.float64)
    values = arr if extra is None else np.concatenate([arr, np.asarray(extra, dtype=np.float64)], axis=1)
    data, bad = formatter(values, arr.shape[1])
    text = data.decode("ascii")
    if len(bad):
        lines = text.splitlines(keepends=True)
        for i in bad.tolist():
            lines[i] = format_positions(arr[i:i + 1], None if extra is None else values[i:i + 1, arr.shape[1]:])
        text = "".join(lines)
    return text


def write_frame(path, number, step, time, lo, hi, objects, full=False, formatter=None):
    """``objects``: iterable of (name, (r, g, b), positions[, velocities,
    classes[, ids]]); ``full``: the velocities, classes and (where every
    object gives them) ids after a ``#``; ``formatter``: ``format_block``'s."""
    objects = list(objects)
    dim = len(lo)
    magic = MAGIC
    with_ids = full and all(len(o) > 5 for o in objects)
    if full:
        magic += " # " + " ".join(full_columns(dim, with_ids))
    with atomic(path) as handle:
        handle.write(f"{magic}\nframe {number}\nstep {step}\ntime {time:.12g}\n"
                     + "extents " + " ".join(f"{x:.12g}" for x in (*lo, *hi)) + "\n"
                     + f"objects {len(objects)}\n")
        for name, color, positions, *more in objects:
            count = len(positions)
            handle.write(f"object {name} {color[0]} {color[1]} {color[2]} {count}\n")
            extra = None
            if full:
                extra = np.concatenate([np.asarray(more[0], float).reshape(count, dim),
                                        np.asarray(more[1], float).reshape(count, 1)]
                                       + ([np.asarray(more[2], float).reshape(count, 1)] if with_ids else []), axis=1)
            step_ = BLOCK if formatter is None else 16 * BLOCK
            for start in range(0, count, step_):       # a block at a time: big frames stay small in memory
                handle.write(format_block(positions[start:start + step_],
                                          None if extra is None else extra[start:start + step_], formatter))


def full_columns(dim, ids=True):
    """What the first line of a full frame announces after its first ``#``:
    ``columns x y z # vx vy vz class id`` (without ``id``: a full frame
    written before the id column)."""
    axes = "xyz"[:dim]
    return ["columns", *axes, "#", *("v" + a for a in axes), "class", *(["id"] if ids else [])]


def list_frames(folder):
    """Frame files in ``folder``, sorted by frame number."""
    try:
        names = os.listdir(folder)
    except OSError:
        return []
    found = [(int(m.group(1)), name) for name in names if (m := FRAME_RE.match(name))]
    return [os.path.join(folder, name) for _, name in sorted(found)]


def csv_line(values):
    """One CSV line: whole numbers as they are, floats to 10 digits, text as it is."""
    return ",".join(str(v) if isinstance(v, (int, np.integer, str)) else f"{v:.10g}" for v in values)


class TableWriter:
    """Accumulates the rows of a CSV table (``stats.csv``, ``pieces.csv``)
    and rewrites the file atomically with every row so far."""

    def __init__(self, folder, name, columns, rows=()):
        self.path = os.path.join(folder, name)
        self.columns = columns
        self.rows = [",".join(columns), *rows]

    def add(self, row, writer=None):
        """Append a row (a dict by column, or a sequence in column order) and
        rewrite (now, or by ``writer``, a ``Writer``, from a copy of the rows)."""
        values = [row[key] for key in self.columns] if isinstance(row, dict) else list(row)
        self.rows.append(csv_line(values))
        self.write(writer)

    def write(self, writer=None):
        if writer is not None:
            writer.put(self._write, list(self.rows))
        else:
            self._write(self.rows)

    def _write(self, rows):
        with atomic(self.path) as handle:
            handle.write("\n".join(rows) + "\n")


class Writer:
    """Frames, tables and checkpoints written on a thread of their own, in
    the order they were handed over, while the run steps on (the kernels let
    go of the interpreter: ``engines/vector/compiled/jit.py``).  What is handed
    over is a copy: the positions of a frame, the rows of a table as they
    are.  A write that fails is raised by the next ``put`` or by ``drain``;
    ``drain`` waits until everything handed over is on disk."""

    def __init__(self):
        from concurrent.futures import ThreadPoolExecutor
        self._pool = ThreadPoolExecutor(1, thread_name_prefix="acme-writer")
        self._pending = []

    def put(self, job, *args):
        self._raise_failed(block=False)
        self._pending.append(self._pool.submit(job, *args))

    def drain(self):
        self._raise_failed(block=True)

    def close(self):
        """Wait for what was handed over, then stop the thread (raising a failed write)."""
        try:
            self.drain()
        finally:
            self._pool.shutdown(wait=True)

    def _raise_failed(self, block):
        keep = []
        failure = None
        for f in self._pending:
            if block or f.done():
                exc = f.exception()
                failure = failure or exc
            else:
                keep.append(f)
        self._pending = keep
        if failure is not None:
            for f in keep:
                f.cancel()
            raise failure


def stats_writer(folder, rows=()):
    """The writer of ``stats.csv`` (docs/FORMATS.md)."""
    return TableWriter(folder, STATS_NAME, STATS_COLUMNS, rows)


def pieces_writer(folder, rows=()):
    """The writer of ``pieces.csv``: a row per piece when it appears (docs/FORMATS.md)."""
    return TableWriter(folder, PIECES_NAME, PIECES_COLUMNS, rows)


def read_stats(folder):
    """stats.csv as a list of dicts of floats (ints where whole)."""
    path = os.path.join(folder, STATS_NAME)
    with open(path, encoding="ascii") as handle:
        header = handle.readline().strip().split(",")
        out = []
        for line in handle:
            if line.strip():
                out.append({k: float(v) for k, v in zip(header, line.strip().split(","))})
    return out


class Frame:
    """A frame read back: header values and per-object (name, colour,
    positions); with ``--frame-data full``, ``velocities``, ``classes`` and
    ``ids`` (lists in object order; ``ids`` None in a full frame written
    before the id column), else None."""

    def __init__(self, path, number, step, time, lo, hi, objects, velocities=None, classes=None, ids=None):
        self.path, self.number, self.step, self.time = path, number, step, time
        self.lo, self.hi, self.objects = lo, hi, objects
        self.velocities, self.classes, self.ids = velocities, classes, ids

    @property
    def full(self):
        return self.velocities is not None

    @property
    def dim(self):
        return len(self.lo)


def read_frame(path):
    """Parse one frame file; raises FrameError on anything malformed."""
    try:
        with open(path, encoding="ascii") as handle:
            text = handle.read()
    except (OSError, UnicodeDecodeError) as exc:
        raise FrameError(path, None, f"cannot read frame file: {exc}") from None
    return parse_frame(text, path)


def parse_frame(text, path="<frame>"):
    """A frame file's text parsed (``read_frame``; ``path`` names it in a FrameError)."""
    lines = text.split("\n")
    pos = 0

    def next_line(what):
        nonlocal pos
        if pos >= len(lines) or (pos == len(lines) - 1 and lines[pos] == ""):
            raise FrameError(path, pos + 1, f"file ends early: expected {what}")
        pos += 1
        return lines[pos - 1]

    def keyed(key, count, cast):
        line = next_line(f"'{key}' line")
        words = line.split()
        if not words or words[0] != key or (count is not None and len(words) != count + 1):
            raise FrameError(path, pos, f"expected '{key}' with {count} value(s), got '{line[:60]}'")
        try:
            return [cast(w) for w in words[1:]]
        except ValueError:
            raise FrameError(path, pos, f"bad number in '{line[:60]}'") from None

    first = next_line("the header 'ACME-FRAME 1'")
    if first.split("#")[0].strip() != MAGIC:
        raise FrameError(path, 1, f"not an ACME frame file (first line must be '{MAGIC}')")
    full = "#" in first
    (number,) = keyed("frame", 1, int)
    if number < 0:
        raise FrameError(path, pos, f"the frame number must be 0 or more, got {number}")
    (step,) = keyed("step", 1, int)
    if step < 0:
        raise FrameError(path, pos, f"the step must be 0 or more, got {step}")
    (time,) = keyed("time", 1, float)
    if not math.isfinite(time):
        raise FrameError(path, pos, f"the time must be a finite number, got {time}")
    ext = keyed("extents", None, float)
    if len(ext) not in (4, 6):
        raise FrameError(path, pos, f"extents needs 4 or 6 numbers, got {len(ext)}")
    dim = len(ext) // 2
    if not all(math.isfinite(x) for x in ext) or any(ext[dim + a] <= ext[a] for a in range(dim)):
        raise FrameError(path, pos, f"extents must be finite, each upper bound above its lower one, got "
                         f"'{lines[pos - 1][:60]}'")
    announced = first.split("#", 1)[1].split() if full else []
    if full and announced not in (full_columns(dim), full_columns(dim, ids=False)):
        raise FrameError(path, 1, f"unknown columns announced: '{first[:80]}'")
    with_ids = announced[-1:] == ["id"]
    (count,) = keyed("objects", 1, int)
    if count < 0:
        raise FrameError(path, pos, f"the object count must be 0 or more, got {count}")
    objects, velocities, classes, ids = [], [], [], []
    for _ in range(count):
        line = next_line("an 'object NAME R G B N' line")
        words = line.split()
        if len(words) != 6 or words[0] != "object":
            raise FrameError(path, pos, f"expected 'object NAME R G B N', got '{line[:60]}'")
        try:
            color = tuple(int(w) for w in words[2:5])
            n = int(words[5])
        except ValueError:
            raise FrameError(path, pos, f"bad number in '{line[:60]}'") from None
        if not all(0 <= c <= 255 for c in color):
            raise FrameError(path, pos, f"a colour is 3 whole numbers 0..255, got '{' '.join(words[2:5])}'")
        if n < 0:
            raise FrameError(path, pos, f"the particle count must be 0 or more, got {n}")
        start = pos
        block = lines[start:start + n]
        if len(block) < n or (n and block[-1] == "" and start + n == len(lines)):
            raise FrameError(path, len(lines), f"file ends early: object '{words[1]}' needs {n} particle lines")
        width = 2 * dim + 1 + with_ids if full else dim
        arr = _parse_block(path, [row.replace("#", " ") for row in block] if full else block, start, n, width)
        finite = np.isfinite(arr).all(axis=1)
        if not finite.all():
            bad = int(np.argmin(finite))
            raise FrameError(path, start + bad + 1, f"a particle's numbers must be finite, got '{block[bad][:60]}'")
        if full:
            velocities.append(arr[:, dim:2 * dim])
            classes.append(arr[:, 2 * dim].astype(np.int8))
            if with_ids:
                column = arr[:, 2 * dim + 1]
                wrong = np.flatnonzero((column < 0) | (column != np.floor(column)))
                if len(wrong):
                    raise FrameError(path, start + int(wrong[0]) + 1, f"a particle id is a whole number 0 or more, "
                                     f"got '{block[int(wrong[0])][:60]}'")
                ids.append(column.astype(np.int64))
            arr = arr[:, :dim]
        pos = start + n
        objects.append((words[1], color, arr))
    extra = next((k for k in range(pos, len(lines)) if lines[k].strip()), None)
    if extra is not None:
        raise FrameError(path, extra + 1, f"a line after the last object's particles: '{lines[extra][:60]}' (a "
                         f"particle or object count too small, or lines added)")
    return Frame(path, number, step, time, tuple(ext[:dim]), tuple(ext[dim:]), objects,
                 velocities if full else None, classes if full else None, ids if with_ids else None)


def frame_ids(frame, first=None):
    """The particle ids of ``frame``, an int64 array per object in object
    order: the frame's own (full frames), else taken from ``first``, the
    run's frame 0.  Ids are given at creation in frame 0's order, 0 to
    N − 1, so an object that has not broken (frame 0's name and particle
    count) has its ids there; the particles of a piece cannot be known from
    plain frames, and are −1 (``--frame-data full`` writes every id)."""
    if frame.ids is not None:
        return list(frame.ids)
    base = frame if first is None else first
    if base.number != 0:
        raise ValueError(f"{frame.path}: its ids come from frame 0 (plain frames carry none), not frame {base.number}")
    if base.ids is not None:
        known = {name: ids for (name, _, _), ids in zip(base.objects, base.ids)}
    else:
        known, start = {}, 0
        for name, _, pts in base.objects:
            known[name] = np.arange(start, start + len(pts), dtype=np.int64)
            start += len(pts)
    return [known[name] if name in known and len(known[name]) == len(pts) else np.full(len(pts), -1, np.int64)
            for name, _, pts in frame.objects]


def frame_number(path):
    """The frame number a frame file's name gives."""
    return int(FRAME_RE.match(os.path.basename(path)).group(1))


def check_names(paths):
    """The frame files of a folder (``list_frames``) must be numbered 0, 1,
    2 … without gaps: one run's frames.  Raises FrameError naming the first
    file that breaks the run."""
    for expected, path in enumerate(paths):
        number = frame_number(path)
        if number != expected:
            after = f"after {os.path.basename(paths[expected - 1])}" if expected else "as the first frame"
            raise FrameError(path, None, f"frame {number} {after}: the frames of one run are numbered 0, 1, 2 … "
                             f"(frames missing, or files of two runs in one folder)")


def run_frames(folder):
    """The frame files of the one run in ``folder``: ``list_frames``, numbered
    0, 1, 2 … (``check_names``); FrameError if there are none or no folder."""
    paths = list_frames(folder)
    if not paths:
        raise FrameError(folder, None, "no frame files (frameNNNN.txt) in this folder" if os.path.isdir(folder)
                         else "no such folder")
    check_names(paths)
    return paths


def read_run(paths):
    """The frames of ``paths`` read one at a time (``read_frame``), each
    checked to continue the one before it: its number is its file name's and
    the one before plus one, its time and step later, its dimension, extents
    and columns the same, its objects the ones before (``_other_objects``).
    Raises FrameError naming the first file that does not (frames of two
    runs in one folder, say)."""
    prev = None
    for path in paths:
        frame = read_frame(path)
        if frame.number != frame_number(path):
            raise FrameError(path, 2, f"says frame {frame.number}, but its name says frame {frame_number(path)}")
        if prev is not None:
            _check_continues(prev, frame)
        yield frame
        prev = frame


def _check_continues(prev, frame):
    before = os.path.basename(prev.path)
    if frame.number != prev.number + 1:
        raise FrameError(frame.path, 2, f"frame {frame.number} follows frame {prev.number} ({before}): frames are "
                         f"missing, or the folder holds two runs")
    if not frame.time > prev.time:
        raise FrameError(frame.path, 4, f"time {frame.time:.12g} is not after {prev.time:.12g} in {before}: the "
                         f"folder holds frames of two runs")
    if not (frame.step > prev.step or frame.step == prev.step and not prev.objects):   # (nothing left to step)
        raise FrameError(frame.path, 3, f"step {frame.step} is not after step {prev.step} in {before}: the folder "
                         f"holds frames of two runs")
    if (frame.lo, frame.hi) != (prev.lo, prev.hi):
        what = (f"a {frame.dim}D frame after {before}, a {prev.dim}D one" if frame.dim != prev.dim
                else f"other extents than {before}")
        raise FrameError(frame.path, 5, f"{what}: the folder holds frames of two runs")
    if frame.full != prev.full:
        raise FrameError(frame.path, 1, f"{'with' if frame.full else 'without'} --frame-data full columns, unlike "
                         f"{before}: make every frame of the folder in one run")
    why = _other_objects(prev, frame)
    if why:
        raise FrameError(frame.path, 6, f"{why} in {before}: the folder holds frames of two runs")


def _roots(name):
    """The names an object's pieces may be named after: the object's own, and
    for a piece ``ROOT.K`` its ROOT (docs/FORMATS.md, frame files)."""
    head, _, tail = name.rpartition(".")
    return {name, head} if head and tail.isdigit() else {name}


def _other_objects(prev, frame):
    """Why ``frame``'s objects cannot follow ``prev``'s in one run, or None.
    From one frame to the next an object stays as it was (its name, colour
    and particle count), breaks into pieces ``ROOT.K`` of its colour, or
    leaves; the particles never grow in number."""
    was = {name: (color, len(pts)) for name, color, pts in prev.objects}
    for name, color, pts in frame.objects:
        if name in was:
            if was[name] != (color, len(pts)):
                return (f"object '{name}' has colour {' '.join(map(str, color))} and {len(pts)} particles, "
                        f"not colour {' '.join(map(str, was[name][0]))} and {was[name][1]} as")
            continue
        head, _, tail = name.rpartition(".")
        parents = [c for n, (c, _) in was.items() if head and tail.isdigit() and head in _roots(n)]
        if color not in parents:
            return f"object '{name}' is neither an object nor a piece of one (ROOT.K, in its colour)"
    now, then = sum(len(p) for _, _, p in frame.objects), sum(n for _, n in was.values())
    if now > then:
        return f"{now} particles, more than the {then}"
    return None


def _parse_block(path, block, start, n, dim):
    """n particle lines of dim numbers each, fast; the slow walk only to name
    the bad line."""
    words = " ".join(block).split()
    if len(words) == n * dim:
        try:
            return np.array(words, dtype=np.float64).reshape(n, dim)
        except ValueError:
            pass
    for i, row in enumerate(block):
        vals = row.split()
        if len(vals) != dim:
            raise FrameError(path, start + i + 1, f"particle line needs {dim} numbers, got '{row[:60]}'")
        try:
            [float(x) for x in vals]
        except ValueError:
            raise FrameError(path, start + i + 1, f"bad number in particle line '{row[:60]}'") from None
    raise FrameError(path, start + 1, "bad particle lines")
