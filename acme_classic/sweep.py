"""``acme-sweep``: one scene, every combination of some values, a run of
``acme-sim`` each, on Dask distributed (docs/sweep.md is the user's page).

    acme-sweep input/figure7_circles.dat --vary left.cells=8,12 --vary contact=all,peripheral -o sweep/

A ``--vary`` key is a global directive by name, an object's attribute as
``OBJECT.ATTRIBUTE`` (``*.cells``: every object's), or a method
(``methods.METHODS``) or ``engine`` by its acme-sim flag; values are split on
commas, a value's words on spaces (``"left.velocity=2 0,4 0"``).  Each
variant is made with ``document.SceneText`` (comments stay) and checked with
``parse_scene_text`` before anything runs.  From Python (``tools/speed_accuracy.py``):

    runs = plan("scene.dat", ["left.cells=8,12"])       # or sweep.Run(name, values, text, flags) of your own
    folder = sweep.sweep(runs, "out/", workers=2)       # folder.rows: index -> the sweep.csv row

Who writes what: a run happens on a worker in a private temporary folder and
comes back as bytes; only the client writes into ``DIR``.  A run's folder
(frames, ``stats.csv``, ``scene.dat``, and ``run.json``: the hash of what it
was made from, and its row) is written under a temporary name and renamed
when whole, then ``sweep.csv`` is rewritten atomically, its rows in the order
of the combinations.  So a run Dask retries after losing its worker is
written once, a client that dies leaves whole folders only, and a rerun into
``DIR`` keeps every run whose ``run.json`` matches its scene text and flags.
"""

import argparse
import contextlib
import csv
import hashlib
import io
import itertools
import json
import os
import re
import shlex
import shutil
import signal
import sys
import tempfile
import time
import uuid
import zlib
from collections import namedtuple

from . import measures
from .errors import SceneError
from .methods import METHODS
from .scene import GLOBAL_KEYWORDS, OBJECT_KEYWORDS, REPEATABLE, SHAPE_KEYWORDS, TYPE_NAMES, parse_scene_text

SWEEP_CSV, RUN_JSON, SCENE_COPY = "sweep.csv", "run.json", "scene.dat"
FLAG_CHOICES = dict({key: choices for key, (choices, _, _) in METHODS.items()}, engine=("linked", "numpy"))
FINISHED = {"0", "2", "3"}          # acme-sim's verdicts; "lost" (its workers died) or "error" run again
RETRIES = 2                         # a task that raises (not a simulation failure: those are rows)
ALLOWED_FAILURES = 4                # workers a task may kill (or be on when they die) before it is lost
INSTALL = "pip install -e '.[cluster]'"
EPILOG = """\
examples:
  acme-sweep input/figure7_circles.dat --vary left.cells=8,12 --vary contact=all,peripheral -o sweep
  acme-sweep scene.dat --vary "left.velocity=2 0,4 0" --flags "--engine linked" -o out --workers 2
  acme-sweep scene.dat --vary "*.youngs=1000,2000" -o out --scheduler tcp://10.0.0.5:8786

Rerunning into the same DIR keeps the runs that finished.  Columns: docs/sweep.md.
"""


class SweepError(Exception):
    """Bad input to the sweep: one line on stderr, exit 2."""


class Run(namedtuple("Run", "name values text flags")):
    """One run: its folder's name, the values it varies (key -> text), its scene text, its acme-sim flags."""

    @property
    def ident(self):
        """What the run is made from, hashed: a folder with another ident is not this run."""
        return hashlib.sha256((self.text + "\0" + json.dumps(self.flags)).encode()).hexdigest()


# -- the variants ---------------------------------------------------------------------

Axis = namedtuple("Axis", "key values kind name objects")     # a --vary: what it edits (kind, name, objects)


def parse_axis(text, scene):
    """``KEY=V1,V2,...`` against the parsed base ``scene``; SweepError names what is wrong."""
    key, eq, rest = text.partition("=")
    key = key.strip()
    values = [v.strip() for v in rest.split(",")]
    if not eq or not key or not all(values) or len(set(values)) != len(values):
        raise SweepError(f"--vary {text!r}: expected KEY=V1,V2,... with no value empty or twice")
    if "." in key:
        obj, _, attr = key.rpartition(".")
        attr = {"colour": "color"}.get(attr.lower(), attr.lower())
        found = [o for o in scene.objects if obj in ("*", o.name)]
        if not found:
            raise SweepError(f"--vary {key}: no object '{obj}' in the scene (it has "
                             f"{', '.join(o.name for o in scene.objects)})")
        for o in found:
            allowed = (OBJECT_KEYWORDS | SHAPE_KEYWORDS[o.type]) - REPEATABLE - {"type", "colour"}
            if attr not in allowed:
                raise SweepError(f"--vary {key}: '{attr}' is not an attribute of '{o.name}' (a "
                                 f"{TYPE_NAMES[o.type]}: {', '.join(sorted(allowed))})")
        return Axis(key, values, "attribute", attr, tuple(o.name for o in found))
    name = key.lower()
    if name in FLAG_CHOICES:
        bad = [v for v in values if v not in FLAG_CHOICES[name]]
        if bad:
            raise SweepError(f"--vary {key}={bad[0]}: {name} is {' or '.join(FLAG_CHOICES[name])}")
        return Axis(key, values, "flag", name, ())
    if name in GLOBAL_KEYWORDS:
        return Axis(key, values, "directive", name, ())
    raise SweepError(f"--vary {key}: not a global directive ({', '.join(sorted(GLOBAL_KEYWORDS - set(METHODS)))}), "
                     f"a method or engine ({', '.join(FLAG_CHOICES)}) or OBJECT.ATTRIBUTE")


def apply(text, flags, pairs):
    """The scene text and flags of one variant: ``pairs`` of (Axis, value)."""
    from .document import SceneText
    doc, flags = SceneText(text), list(flags)
    for axis, value in pairs:
        if axis.kind == "flag":
            flags += [f"--{axis.name}", value]
        elif axis.kind == "directive":
            doc.set_directive(axis.name, value.split())
        else:
            for obj in axis.objects:
                doc.set_attribute(obj, axis.name, value.split())
    return doc.text(), flags


def run_name(values, taken):
    """A folder name from the values (``left.cells=8_contact=all``), unique among ``taken``."""
    label = "_".join(re.sub(r"[^A-Za-z0-9.=,+-]", "_", f"{k.replace('*', 'all')}={v}") for k, v in values.items())
    name = label[:100] or "run"
    if name in taken or len(label) > 100 or name.startswith("."):
        name = f"{name.lstrip('.')[:91]}-{hashlib.sha1(json.dumps(values).encode()).hexdigest()[:8]}"
    taken.add(name)
    return name


def check_flags(flags, axes):
    """acme-sim flags for every run: parsed as acme-sim would, less the ones the sweep sets."""
    from .cli import sim_parser
    said = io.StringIO()
    try:
        with contextlib.redirect_stderr(said):
            args = sim_parser().parse_args(["scene.dat", *flags])
    except SystemExit:
        raise SweepError(f"--flags: {said.getvalue().strip().splitlines()[-1]}") from None
    if args.output != "frames":
        raise SweepError("--flags: -o is the sweep's (each run gets its own folder under DIR)")
    for name in ("trace", "particle", "resume", "plan"):
        if getattr(args, name, None):
            raise SweepError(f"--flags: --{name.replace('_', '-')} cannot be used in a sweep")
    for axis in axes:
        if axis.kind == "directive" and getattr(args, axis.name, None) not in (None, False):
            raise SweepError(f"--vary {axis.key}: --{axis.name.replace('_', '-')} in --flags would override it")


def plan(scene_path, varies, flags=()):
    """The runs of ``acme-sweep SCENE --vary ...``, every variant checked (SweepError if one is bad)."""
    try:
        with open(scene_path, encoding="utf-8") as handle:
            text = handle.read()
    except (OSError, UnicodeDecodeError) as exc:
        raise SweepError(f"cannot read scene file {scene_path}: {getattr(exc, 'strerror', None) or exc}") from None
    axes = [parse_axis(v, _check(text, scene_path)) for v in varies]
    keys = [a.key for a in axes]
    if len(set(keys)) != len(keys):
        raise SweepError(f"--vary {next(k for k in keys if keys.count(k) > 1)} is given twice")
    check_flags(list(flags), axes)
    for axis in axes:                                   # each value alone, to name the one at fault
        for value in axis.values:
            _check(apply(text, [], [(axis, value)])[0], f"{scene_path} with {axis.key}={value}")
    runs, taken = [], set()
    for combo in itertools.product(*(a.values for a in axes)):
        values = dict(zip(keys, combo))
        variant, run_flags = apply(text, flags, list(zip(axes, combo)))
        _check(variant, f"{scene_path} with " + " ".join(f"{k}={v}" for k, v in values.items()))
        runs.append(Run(run_name(values, taken), values, variant, run_flags))
    return runs


def _check(text, where):
    try:
        return parse_scene_text(text, where)
    except SceneError as exc:
        raise SweepError(str(exc)) from None


# -- on a worker ----------------------------------------------------------------------

def run_variant(name, text, flags, compress=False):
    """One run, on a worker: the scene written into a private temporary folder,
    acme-sim run there, its files' bytes (zlib-compressed with ``compress``:
    worth it across a network, not on loopback), exit status, message, wall
    time and measures returned to the client.

    In-process (``cli.sim_main``), not a subprocess: killing the worker then
    kills its run with it (a child process would go on as an orphan, holding
    a core), and a worker's later runs start warm (no interpreter to start,
    numpy and any compiled kernels already loaded)."""
    from .cli import sim_main
    with tempfile.TemporaryDirectory(prefix="acme-sweep-") as tmp:
        scene, out = os.path.join(tmp, SCENE_COPY), os.path.join(tmp, "run")
        with open(scene, "w", encoding="utf-8") as handle:
            handle.write(text)
        said = io.StringIO()
        start = time.perf_counter()
        with contextlib.redirect_stderr(said), contextlib.redirect_stdout(io.StringIO()):
            try:
                status = sim_main([scene, "-o", out, "--quiet", *flags])
            except SystemExit as exc:               # argparse: check_flags lets nothing through, normally
                status = exc.code if isinstance(exc.code, int) else 2
        message = " | ".join(line.replace(out, name).replace(scene, f"{name}/{SCENE_COPY}").removeprefix("acme-sim: ")
                             for line in said.getvalue().splitlines() if line.strip())
        result = {"status": status, "message": message, "wall_s": time.perf_counter() - start, "measures": {},
                  "files": {}, "compressed": compress}
        if os.path.exists(os.path.join(out, "stats.csv")):
            try:
                result["measures"] = measures.measure_run(out)
            except Exception as exc:                # a measure's failure must not lose the run
                result["message"] = " | ".join(filter(None, [result["message"], f"measures failed: {exc!r}"]))
        for fname in sorted(os.listdir(out)) if os.path.isdir(out) else []:
            if not fname.startswith("."):
                with open(os.path.join(out, fname), "rb") as handle:
                    data = handle.read()
                    result["files"][fname] = zlib.compress(data, 1) if compress else data
    return result


# -- the client: DIR ------------------------------------------------------------------

def _cell(value):
    return "" if value is None else f"{value:.10g}" if isinstance(value, float) else str(value)


class Folder:
    """``DIR``: the runs' folders and ``sweep.csv``.  ``rows`` maps a run's
    index to its row (strings): the runs kept from before, then each one done."""

    def __init__(self, path, runs):
        self.path, self.runs = path, runs
        for junk in os.listdir(path) if os.path.isdir(path) else []:    # what a client that died was writing
            if junk.startswith((".tmp-", ".old-")):
                shutil.rmtree(os.path.join(path, junk), ignore_errors=True)
        keys = list(dict.fromkeys(k for run in runs for k in run.values))
        self.columns = ["run", *keys, "status", "message", "wall_s", *measures.MEASURES]
        self.rows = {}
        for k, run in enumerate(runs):
            try:
                with open(os.path.join(path, run.name, RUN_JSON), encoding="utf-8") as handle:
                    record = json.load(handle)
            except (OSError, ValueError):
                continue
            if record.get("ident") == run.ident and str(record.get("row", {}).get("status")) in FINISHED:
                self.rows[k] = record["row"]
        self.kept, self.workers = len(self.rows), 0
        self.todo = [k for k in range(len(runs)) if k not in self.rows]

    def row(self, run, result):
        """Run ``run``'s sweep.csv row (strings) from a worker's ``result``."""
        out = {"run": run.name, **run.values, "status": result["status"], "message": result["message"],
               "wall_s": result.get("wall_s"), **result.get("measures", {})}
        return {key: _cell(out.get(key)) for key in self.columns}

    def write_run(self, k, result):
        """A finished run: its folder whole under a temporary name, renamed into place, then its row."""
        run = self.runs[k]
        row = self.row(run, result)
        final = os.path.join(self.path, run.name)
        tmp = os.path.join(self.path, f".tmp-{run.name}-{uuid.uuid4().hex[:8]}")
        os.makedirs(tmp)
        files = dict(result["files"], **{SCENE_COPY: run.text.encode()})
        files[RUN_JSON] = json.dumps({"ident": run.ident, "scene_sha256": hashlib.sha256(run.text.encode()).hexdigest(),
                                      "flags": run.flags, "values": run.values, "row": row}, indent=1).encode()
        for fname, data in files.items():
            with open(os.path.join(tmp, fname), "wb") as handle:
                handle.write(zlib.decompress(data) if result.get("compressed") and fname in result["files"] else data)
        old = os.path.join(self.path, f".old-{run.name}-{uuid.uuid4().hex[:8]}")
        if os.path.lexists(final):                  # from another scene or flags: replaced, never mixed
            os.replace(final, old)
        os.replace(tmp, final)
        shutil.rmtree(old, ignore_errors=True)
        self.add(k, row)

    def add(self, k, row):
        """Record run ``k``'s row and rewrite ``sweep.csv``."""
        self.rows[k] = row
        self.save()

    def save(self):
        """``sweep.csv`` rewritten atomically: the rows known, in the order of the runs."""
        os.makedirs(self.path, exist_ok=True)
        tmp = os.path.join(self.path, f".{SWEEP_CSV}.tmp")
        with open(tmp, "w", newline="", encoding="utf-8") as handle:
            writer = csv.DictWriter(handle, fieldnames=self.columns, restval="", extrasaction="ignore")
            writer.writeheader()
            writer.writerows(self.rows[i] for i in sorted(self.rows))
        os.replace(tmp, os.path.join(self.path, SWEEP_CSV))


# -- the client: Dask -----------------------------------------------------------------

@contextlib.contextmanager
def connect(workers=None, scheduler=None):
    """A Dask client: to the cluster at ``scheduler``, or to a local cluster of
    ``workers`` single-threaded worker processes (default: one per core), on
    loopback only; shut down on the way out, Ctrl-C included."""
    try:
        import dask
        from distributed import Client, LocalCluster
    except ImportError:
        raise SweepError(f"the sweep runs on Dask distributed, which is not installed: {INSTALL}") from None
    if scheduler:
        try:
            with dask.config.set({"distributed.comm.timeouts.connect": "10s"}):
                client = Client(scheduler, timeout="10s")
        except (OSError, ValueError) as exc:
            raise SweepError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
        with contextlib.closing(client):
            yield client
        return
    n = workers or os.cpu_count() or 1
    env = {} if "NUMBA_NUM_THREADS" in os.environ else {"NUMBA_NUM_THREADS": str(max(1, (os.cpu_count() or 1) // n))}
    with dask.config.set({"distributed.scheduler.allowed-failures": ALLOWED_FAILURES}):
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address="127.0.0.1:0", silence_logs=50, env=env, preload=[__name__])
    try:
        with Client(cluster) as client:
            yield client
    finally:
        cluster.close()


def dask_setup(worker):
    """Dask's preload hook, on each local worker: Ctrl-C reaches the whole
    terminal's process group, and the client shuts the workers down itself."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def progress_line(total, quiet=False):
    """``update(done, failed, lost)``: the sweep's progress on stderr, in place on a terminal, else every 5 s."""
    start, last, tty = time.monotonic(), [0.0], sys.stderr.isatty()

    def update(done, failed, lost):
        now = time.monotonic()
        if quiet or (done < total and now - last[0] < (0.2 if tty else 5.0)):
            return
        last[0], elapsed = now, now - start
        text = (f"acme-sweep: {done}/{total} runs, {failed} failed, {lost} lost, {elapsed:.0f} s, "
                f"{elapsed / done * (total - done):.0f} s left")
        sys.stderr.write(("\r" + text.ljust(90) + ("\n" if done >= total else "")) if tty else text + "\n")
        sys.stderr.flush()
    return update


def run_sweep(folder, client, retries=RETRIES, quiet=False):
    """Run on ``client``'s cluster what ``folder`` does not hold yet, writing each run as it comes back."""
    from distributed import as_completed
    runs = folder.runs
    remote = any(not w.startswith(("tcp://127.", "inproc://")) for w in client.scheduler_info().get("workers", {}))
    futures = {client.submit(run_variant, runs[k].name, runs[k].text, runs[k].flags, remote, retries=retries,
                             pure=False, key=f"acme-run-{runs[k].name[:60]}-{uuid.uuid4().hex[:8]}"): k
               for k in folder.todo}
    progress, failed, lost = progress_line(len(futures), quiet), 0, 0
    try:
        for done, future in enumerate(as_completed(list(futures)), start=1):
            k = futures.pop(future)
            try:
                result = future.result()
            except Exception as exc:                # KilledWorker after ALLOWED_FAILURES, or a crash retried
                lost += 1
                status = "lost" if type(exc).__name__ == "KilledWorker" else "error"
                folder.add(k, folder.row(runs[k], {"status": status, "message": f"{type(exc).__name__}: {exc}"}))
            else:
                failed += result["status"] != 0
                folder.write_run(k, result)
            future.release()
            progress(done, failed, lost)
    except BaseException:
        client.cancel(list(futures))
        raise
    return folder


def sweep(runs, out, client=None, workers=None, scheduler=None, quiet=False):
    """Make the ``runs`` into ``out`` (a ``Folder``): on ``client`` if given,
    else on a cluster ``connect`` opens (only if a run is left to do)."""
    folder = Folder(out, runs)
    with contextlib.nullcontext(client) if client or not folder.todo else connect(workers, scheduler) as client:
        folder.save()               # the kept rows only: rows of runs not in this sweep go
        if folder.todo:
            folder.workers = len(client.scheduler_info().get("workers", {}))
            run_sweep(folder, client, quiet=quiet)
    return folder


# -- the command ----------------------------------------------------------------------

def parser():
    """acme-sweep's arguments."""
    from .cli import _positive_int
    ap = argparse.ArgumentParser(prog="acme-sweep", epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter,
                                 description="Run an ACME scene for every combination of the --vary values, on "
                                 "Dask distributed: each run in a folder under DIR, a row per run in DIR/sweep.csv.")
    ap.add_argument("scene", help="scene file (docs/FORMATS.md)")
    ap.add_argument("--vary", action="append", default=[], metavar="KEY=V1,V2,...", help="a directive (frames=21,41), "
                    "OBJECT.ATTRIBUTE (left.cells=8,12; *.cells: every object's; \"left.velocity=2 0,4 0\"), or a "
                    "method or engine by its acme-sim flag (contact=all,peripheral); repeat for more")
    ap.add_argument("--flags", default="", metavar='"..."',
                    help="acme-sim flags for every run, e.g. \"--engine linked\" (one flag alone: --flags=--classic)")
    ap.add_argument("-o", "--output", required=True, metavar="DIR", help="folder for the runs and sweep.csv")
    ap.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask cluster (tcp://host:8786), "
                    "acme_classic installed on its workers; default: a local cluster")
    ap.add_argument("--workers", type=_positive_int, metavar="N", help="local cluster workers (default: one per core)")
    ap.add_argument("--quiet", action="store_true", help="no progress line on stderr")
    return ap


def _err(message):
    sys.stderr.write(f"acme-sweep: {message}\n")


def main(argv=None):
    """``acme-sweep SCENE --vary ... -o DIR``: 0 when every run has its row, 1 if one was lost, 2 bad input, 130 Ctrl-C."""
    args = parser().parse_args(argv)
    start = time.monotonic()
    try:
        try:
            flags = shlex.split(args.flags)
        except ValueError as exc:
            raise SweepError(f"--flags: {exc}") from None
        runs = plan(args.scene, args.vary, flags)
        folder = sweep(runs, args.output, workers=args.workers, scheduler=args.scheduler, quiet=args.quiet)
    except SweepError as exc:
        _err(str(exc))
        return 2
    except KeyboardInterrupt:
        _err(f"interrupted; the runs finished so far are whole in {args.output}: rerun the same command to go on")
        return 130
    except OSError as exc:
        _err(f"cannot write to {args.output}: {exc.strerror or exc}")
        return 2
    statuses = [folder.rows[k]["status"] for k in sorted(folder.rows)]
    lost = statuses.count("lost") + statuses.count("error")
    try:
        where = f" on {folder.workers} workers" if folder.workers else ""
        print(f"{len(runs)} runs: {statuses.count('0')} ok, {len(statuses) - statuses.count('0') - lost} failed, "
              f"{lost} lost, {folder.kept} kept from before; {time.monotonic() - start:.1f} s{where} -> "
              f"{os.path.join(args.output, SWEEP_CSV)}")
    except BrokenPipeError:
        pass
    return 1 if lost else 0
