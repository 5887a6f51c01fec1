"""``acme-sweep``: one scene, every combination of some values, a run of
``acme-sim`` each, on Dask distributed (docs/sweep.md is the user's page).

    acme-sweep input/figure7_circles.dat --vary left.cells=8,12 --vary contact=all,peripheral -o sweep/

A ``--vary`` key is a global directive by name, an object's attribute as
``OBJECT.ATTRIBUTE`` (``*.cells``: every object's), or a method
(``methods.METHODS``) or ``engine`` by its acme-sim flag; values are split on
commas, a value's words on spaces (``"left.velocity=2 0,4 0"``).  Each
variant is made with ``document.SceneText`` (comments stay) and checked with
``parse_scene_text`` before anything runs.  From Python (``tools/speed_accuracy.py``):

    runs = plan("scene.dat", ["left.cells=8,12"])       # variants.plan; or sweep.Run(name, values, text, flags)
    folder = sweep.sweep(runs, "out/", workers=2)       # folder.rows: index -> the sweep.csv row

Who writes what: a run happens on a worker in a private temporary folder and
comes back as bytes; only the client writes into ``DIR``.  A run's folder
(frames, ``stats.csv``, ``scene.dat``, and ``run.json``: acme-sim's record of
what made the run, with the hash of the variant, its values and its row
added) is written under a temporary name and renamed
when whole, then ``sweep.csv`` is rewritten atomically, its rows in the order
of the combinations.  So a run Dask retries after losing its worker is
written once, a client that dies leaves whole folders only, and a rerun into
``DIR`` keeps every run whose ``run.json`` matches its scene text and flags.
"""

import argparse
import contextlib
import csv
import hashlib
import importlib.util
import io
import json
import os
import shlex
import shutil
import signal
import sys
import tempfile
import time
import uuid
import zlib

from .. import runinfo
from ..errors import SceneError
from ..scene import parse_scene_text
from ..version import __version__
from . import measures
from .report import Progress
from .variants import Run, SweepError, plan, run_name  # noqa: F401  (the sweep's API: sweep.Run, sweep.plan, ...)

SWEEP_CSV, RUN_JSON, SCENE_COPY = "sweep.csv", "run.json", "scene.dat"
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


# -- on a worker ----------------------------------------------------------------------

def run_variant(name, text, flags, compress=False):
    """One run, on a worker: the scene written into a private temporary folder,
    acme-sim run there, its files' bytes (zlib-compressed with ``compress``:
    worth it across a network, not on loopback), exit status, message, wall
    time and measures returned to the client.

    In-process (``sim.main``), not a subprocess: killing the worker then
    kills its run with it (a child process would go on as an orphan, holding
    a core), and a worker's later runs start warm (no interpreter to start,
    numpy and any compiled kernels already loaded)."""
    from .sim import main as sim_main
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
                  "files": {}, "compressed": compress, "version": __version__}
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

RESULTS = ("status", "message", "wall_s", "version")


def value_columns(keys, bodies=()):
    """sweep.csv's column for each varied key: the key itself, or
    ``KEY_varied`` where the key is also the name of a result or measure
    (``--vary frames=...``: the frames asked for beside the ``frames`` stored)."""
    taken = {"run", *RESULTS, *measures.MEASURES, *measures.body_columns(bodies)}
    out = {}
    for key in keys:
        column = key
        while column in taken:
            column += "_varied"
        taken.add(column)
        out[key] = column
    return out


def numbers(text):
    """The numbers of a value's words (``"2 0"``: [2.0, 0.0]), or None if a word is not one."""
    try:
        return [float(w) for w in text.split()]
    except ValueError:
        return None


def component_names(n):
    """The names of a vector's components: x, y (and z), or 1 … n beyond three."""
    return list("xyz"[:n]) if n <= 3 else [str(k) for k in range(1, n + 1)]


def vector_columns(runs, columns):
    """{key: [(component column, index), ...]} for each varied key whose
    every value is a vector of numbers of one length (``ball.velocity``:
    ``ball.velocity.x``, ``ball.velocity.y``), beside its text column."""
    taken = set(columns.values())
    out = {}
    for key, column in columns.items():
        values = [numbers(run.values[key]) for run in runs if key in run.values]
        sizes = {len(v) for v in values if v is not None}
        if not values or any(v is None for v in values) or len(sizes) != 1 or sizes == {1}:
            continue
        names = []
        for k, part in enumerate(component_names(sizes.pop())):
            name = f"{column}.{part}"
            while name in taken:
                name += "_varied"
            taken.add(name)
            names.append((name, k))
        out[key] = names
    return out


def scene_bodies(runs):
    """The bodies (scene objects) of the runs' scenes, in scene order: every
    variant has the base scene's objects."""
    names = []
    for run in runs[:1]:
        try:
            names = [o.name for o in parse_scene_text(run.text, run.name).objects]
        except SceneError:
            names = []
    return names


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
        self.bodies = scene_bodies(runs)
        self.value_columns = value_columns(keys, self.bodies)
        self.vector_columns = vector_columns(runs, self.value_columns)
        self.columns = ["run", *(c for key, column in self.value_columns.items()
                                 for c in [column, *(name for name, _ in self.vector_columns.get(key, ()))]),
                        *RESULTS, *measures.MEASURES, *measures.body_columns(self.bodies)]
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
        out = {"run": run.name, **{self.value_columns[k]: v for k, v in run.values.items()},
               "status": result["status"], "message": result["message"], "wall_s": result.get("wall_s"),
               "version": result.get("version"), **result.get("measures", {})}
        for key, parts in self.vector_columns.items():
            components = numbers(run.values.get(key, "")) or []
            for name, k in parts:
                out[name] = components[k] if k < len(components) else None
        return {key: _cell(out.get(key)) for key in self.columns}

    def write_run(self, k, result):
        """A finished run: its folder whole under a temporary name, renamed into place, then its row."""
        run = self.runs[k]
        row = self.row(run, result)
        final = os.path.join(self.path, run.name)
        tmp = os.path.join(self.path, f".tmp-{run.name}-{uuid.uuid4().hex[:8]}")
        os.makedirs(tmp)
        files = {name: zlib.decompress(data) if result.get("compressed") else data
                 for name, data in result["files"].items()}
        files[SCENE_COPY] = run.text.encode()
        made = runinfo.loads(files.get(RUN_JSON, b"").decode("utf-8", "replace")) or {"acme_classic": __version__}
        files[RUN_JSON] = runinfo.dumps(dict(made, ident=run.ident,
                                             scene_sha256=hashlib.sha256(run.text.encode()).hexdigest(),
                                             flags=run.flags, values=run.values, row=row)).encode()
        for fname, data in files.items():
            with open(os.path.join(tmp, fname), "wb") as handle:
                handle.write(data)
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


def _count(n, word):
    """'1 run', '2 runs'."""
    return f"{n} {word}{'' if n == 1 else 's'}"


def say(text, quiet=False):
    """One line of the sweep's progress on stderr (none with ``quiet``)."""
    if not quiet:
        sys.stderr.write(f"acme-sweep: {text}\n")
        sys.stderr.flush()


def dashboard(client, local):
    """The Dask dashboard's address, and what it needs where it cannot show."""
    link = getattr(client, "dashboard_link", None) or "none"
    if local and importlib.util.find_spec("bokeh") is None:
        link += " (it needs bokeh: pip install 'bokeh>=3.1')"
    return link


def progress_line(total, quiet=False):
    """``update(done, failed, lost, name, status)``: the sweep's progress on
    stderr as each run finishes (``report.Progress``, counted from now): in
    place on a terminal, else a line a run, naming it."""
    if quiet:
        return lambda *args: None
    bar = Progress("acme-sweep", total, what="runs", every=0.0)
    bar.begin()

    def update(done, failed, lost, name="", status=""):
        detail = f"{failed} failed, {lost} lost" + (f"; {name}: {status}" if name and not bar.tty else "")
        bar.update(done, detail)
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
                status = f"exit {result['status']}"
                folder.write_run(k, result)
            future.release()
            progress(done, failed, lost, runs[k].name, status)
    except BaseException:
        client.cancel(list(futures))
        raise
    return folder


def sweep(runs, out, client=None, workers=None, scheduler=None, quiet=False):
    """Make the ``runs`` into ``out`` (a ``Folder``): on ``client`` if given,
    else on a cluster ``connect`` opens (only if a run is left to do).  Says
    on stderr (not with ``quiet``) what it starts, the cluster and its
    dashboard once it is up, then each run as it finishes."""
    folder = Folder(out, runs)
    folder.save()                   # the kept rows only (rows of runs not in this sweep go); DIR is writable
    todo, kept = len(folder.todo), f" ({folder.kept} kept from before)" if folder.kept else ""
    if todo and not client:
        where = (f"connecting to the Dask scheduler at {scheduler}" if scheduler else
                 f"starting a local Dask cluster of {_count(workers or os.cpu_count() or 1, 'worker')}")
        say(f"{todo} of {_count(len(runs), 'run')} to make{kept}; {where}", quiet)
    with contextlib.nullcontext(client) if client or not folder.todo else connect(workers, scheduler) as client:
        if folder.todo:
            folder.workers = len(client.scheduler_info().get("workers", {}))
            say(f"{_count(todo, 'run')} under way on {_count(folder.workers, 'worker')}; dashboard "
                f"{dashboard(client, not scheduler)}",
                quiet)
            run_sweep(folder, client, quiet=quiet)
    return folder


# -- the command ----------------------------------------------------------------------

def parser():
    """acme-sweep's arguments."""
    from .options import Parser, whole
    ap = Parser(prog="acme-sweep", epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter,
                                 description="Run an ACME scene for every combination of the --vary values, on "
                                 "Dask distributed: each run in a folder under DIR, a row per run in DIR/sweep.csv.")
    ap.add_argument("scene", help="scene file (docs/FORMATS.md)")
    ap.add_argument("--vary", action="append", default=[], metavar="KEY=V1,V2,...", help="a directive (frames=21,41), "
                    "OBJECT.ATTRIBUTE (left.cells=8,12; *.cells: every object's; \"left.velocity=2 0,4 0\"), or a "
                    "method or engine by its acme-sim flag (contact=all,peripheral); repeat for more")
    ap.add_argument("--flags", default="", metavar='"..."',
                    help="acme-sim flags for every run, e.g. \"--engine linked\" or --classic (not -o, --resume, "
                    "--force, --plan, --trace: the sweep's business)")
    ap.add_argument("-o", "--output", required=True, metavar="DIR", help="folder for the runs and sweep.csv")
    ap.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask cluster (tcp://host:8786), "
                    "acme_classic installed on its workers; default: a local cluster")
    ap.add_argument("--workers", type=whole(1), metavar="N", help="local cluster workers (default: one per core)")
    ap.add_argument("--quiet", action="store_true", help="no progress line on stderr")
    return ap


def _flags_joined(argv):
    """``--flags VALUE`` as ``--flags=VALUE``: the value is acme-sim's flags,
    which start with a dash, and argparse would take ``--flags --resume`` for
    two options of acme-sweep."""
    out, i = [], 0
    while i < len(argv):
        if argv[i] == "--flags" and i + 1 < len(argv):
            out.append("--flags=" + argv[i + 1])
            i += 2
        else:
            out.append(argv[i])
            i += 1
    return out


def _err(message):
    sys.stderr.write(f"acme-sweep: {message}\n")


def main(argv=None):
    """``acme-sweep SCENE --vary ... -o DIR``: 0 when every run has its row, 1 if one was lost, 2 bad input, 130 Ctrl-C."""
    args = parser().parse_args(_flags_joined(sys.argv[1:] if argv is None else argv))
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
        where = f" on {_count(folder.workers, 'worker')}" if folder.workers else ""
        print(f"{_count(len(runs), 'run')}: {statuses.count('0')} ok, "
              f"{len(statuses) - statuses.count('0') - lost} failed, "
              f"{lost} lost, {folder.kept} kept from before; {time.monotonic() - start:.1f} s{where} -> "
              f"{os.path.join(args.output, SWEEP_CSV)}")
    except BrokenPipeError:
        pass
    return 1 if lost else 0
