"""The commands (docs/FORMATS.md), in one place: ``acme-sim``, ``acme-animate`` and
``acme-export`` (their options are ``options``), the one progress reporter
they share, and the doors to ``acme-sweep`` (``sweep``) and ``acme-edit``
(``edit``).

Every command: ``main(argv=None) -> int``; errors one line on stderr in the
user's words (``acme-sim: --frames must be a whole number ≥ 1, got 'abc'``,
``scene.dat:14: restitution must be in (0, 1], got 1.7``), the nearest
option, choice or keyword suggested for a misspelt one; progress on stderr;
a one-line summary on stdout; exit 0 done, 2 bad input or an output that
cannot or must not be written (the path and the reason, nothing
half-written; what may be written is ``outputs``), 3 an unstable run
(acme-sim: the frames so far stay), 130 Ctrl-C.
"""

import math
import os
import sys
import time

from . import methods, outputs
from .checkpoint import CheckpointError
from .errors import OptionError, SceneError, UnstableError
from .frames import FrameError
from .methods import METHODS
from .outputs import OutputError
from .options import DEFAULT_ENGINE, animate_parser, export_parser, sim_parser
from .scene import parse_scene

# -- progress and the frame tools' errors ---------------------------------------------

class Progress:
    """The progress line on stderr: ``prog: done/total what  detail  rate
    left``, rewritten in place on a terminal, a line every ``every`` seconds
    (and at the end) otherwise."""

    def __init__(self, prog, total, what="frames", stream=None, every=5.0):
        self.prog, self.total, self.what = prog, total, what
        self.stream = stream or sys.stderr
        self.start = self.last = time.monotonic()
        self.first = None
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.every = 0.2 if self.tty else every

    def update(self, done, detail=""):
        now = time.monotonic()
        if self.first is None:
            self.first, self.start = done, now
        final = done >= self.total
        if not final and now - self.last < self.every:
            return
        self.last = now
        elapsed = now - self.start
        rate = (done - self.first) / elapsed if elapsed > 0 and done > self.first else 0.0
        left = (self.total - done) / rate if rate > 0 else math.nan
        text = (f"{self.prog}: {self.what[:-1]} {done}/{self.total}  {detail + '  ' if detail else ''}"
                f"{rate:.3g} {self.what}/s  " + (f"{left:.0f} s left" if math.isfinite(left) else "-- s left"))
        self.stream.write("\r" + text.ljust(100) + ("\n" if final else "") if self.tty else text + "\n")
        self.stream.flush()

    def interrupt(self):
        """Before a warning or an error line: end the line being rewritten."""
        if self.tty:
            self.stream.write("\n")


def run_frame_tool(prog, action, target, summary, errors=()):
    """Run a frames tool's ``action()``: a malformed frame (``FrameError``, or
    one of ``errors``) or an output that cannot be written is exit 2 with one
    line on stderr, Ctrl-C 130; on success ``summary(result)`` on stdout."""
    try:
        result = action()
    except (FrameError, OutputError) + tuple(errors) as exc:
        sys.stderr.write(f"{prog}: {exc}\n")
        return 2
    except OSError as exc:
        where = _final_name(exc.filename) if exc.filename else target
        sys.stderr.write(f"{prog}: cannot write {where}: {exc.strerror or exc}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write(f"{prog}: interrupted\n")
        return 130
    try:
        print(summary(result))
    except BrokenPipeError:
        pass
    return 0


def _final_name(path):
    """The file a temporary ``.NAME.tmp`` (``frames.atomic``) stands for."""
    folder, name = os.path.split(path)
    if name.startswith(".") and name.endswith(".tmp"):
        return os.path.join(folder, name[1:-4])
    return path


def frame_progress(prog, quiet):
    """The frame tools' progress callback ``(done, total, elapsed)``."""
    bar = {}

    def progress(done, total, elapsed):
        if not quiet:
            bar.setdefault("p", Progress(prog, total, every=2.0)).update(done)
    return progress


# -- acme-sim ----------------------------------------------------------------------------

def sim_main(argv=None):
    try:
        return _sim_main(argv)
    except KeyboardInterrupt:
        sys.stderr.write("\n")
        _err("interrupted")
        return 130


def _err(message):
    sys.stderr.write(f"acme-sim: {message}\n")


def _sim_main(argv):
    ap = sim_parser()
    args = ap.parse_args(argv)
    tracer = _check_options(ap, args)
    if args.plan:
        return _plan(args)
    try:
        sim = _simulation(args, tracer)
    except SceneError as exc:
        sys.stderr.write(f"{exc}\n")
        return 2
    except (OptionError, CheckpointError) as exc:      # an option the scene makes wrong (--particle), a checkpoint
        _err(str(exc))
        return 2
    refused = None if args.resume else outputs.run_folder_refusal(args.output, args.force, keep=[args.scene])
    if refused:
        _err(refused)
        return 2
    return _run(sim, args)


def _check_options(ap, args):
    """Options that contradict each other; the tracer ``--trace`` asks for."""
    tracer = None
    if args.trace:
        from .trace import Tracer
        if args.engine == "numpy":
            ap.error("--trace follows the linked engine's lists: leave out --engine numpy")
        args.engine = "linked"
        tracer = Tracer(args.trace, particle=args.particle, steps=args.trace_steps)
    elif args.particle is not None:
        ap.error("--particle chooses the particle --trace forces prints: give --trace forces too")
    args.engine = args.engine or DEFAULT_ENGINE
    if args.precision != "double" and args.engine != "numpy":
        ap.error(f"--precision {args.precision} is the numpy engine's (the linked engine is float64 throughout)")
    if args.resume and args.force:
        ap.error("--resume continues the run in the output folder, --force replaces it: give one of them")
    if (args.kernels or args.threads) and args.engine != "numpy":
        ap.error("--kernels and --threads choose the numpy engine's path (the linked engine is pure Python)")
    from .engines.vector import compiled
    try:
        compiled.choose(args.kernels, args.precision)
    except ValueError as exc:
        ap.error(str(exc))
    return tracer


def _simulation(args, tracer, plan_only=False):
    from .simulation import Simulation
    return Simulation(parse_scene(args.scene), engine=args.engine, classic=args.classic,
                      methods={key: getattr(args, key) for key in METHODS},
                      frames=args.frames, interval=args.interval, frame_time=args.frame_time,
                      frame_data=args.frame_data, precision=args.precision, kernels=args.kernels, threads=args.threads,
                      resume=args.output if args.resume else None, plan_only=plan_only,
                      **({"observer": tracer} if tracer else {}))


def _why_numpy(args, sim):
    """Why a run took the numpy path though nobody asked and numba is there (the summary
    line says; a scene under ``compiled.SMALL`` particles takes it by design, unsaid)."""
    from .engines.vector import compiled
    if (args.kernels or args.precision != "double" or not compiled.AVAILABLE
            or sim.world.particle_count() < compiled.SMALL):
        return ""
    return " (numba does not import)"


def _plan(args):
    """``--plan``: the world built, nothing run (``plan.estimate``)."""
    from . import plan, resolution
    try:
        sim = _simulation(args, None, plan_only=True)
        estimate = plan.estimate(sim)
    except SceneError as exc:
        sys.stderr.write(f"{exc}\n")
        return 2
    try:
        for line in resolution.report(sim.scene, sim.resolution):
            print(line)
        for line in estimate.lines():
            print(line)
    except BrokenPipeError:
        pass
    return 0


def _run(sim, args):
    folder = args.output
    bar = None if args.quiet else Progress("acme-sim", sim.frames)
    if bar:
        from . import plan, resolution
        for line in resolution.report(sim.scene, sim.resolution):
            _err(line)
        try:
            _err(plan.estimate(sim).short())
        except Exception as exc:                     # an estimate never stops a run
            _err(f"plan: no estimate ({exc})")

    def progress(done, sim):
        w = sim.state
        bar.update(done, f"t={w.time:.6g}  step {w.step}  particles {sim.world.particle_count()}")

    def warn(message):
        if bar:
            bar.interrupt()
        _err(f"warning: {message}")
    sim.warn = warn
    try:
        stored = sim.run(folder, progress if bar else None, force=args.force)
    except OutputError as exc:
        if bar:
            bar.interrupt()
        _err(str(exc))
        return 2
    except UnstableError as exc:
        if bar:
            bar.interrupt()
        _err(f"{exc}; frames written so far are in {folder}")
        return 3
    except KeyboardInterrupt:
        sys.stderr.write("\n")
        _err(f"interrupted at step {sim.state.step}; {_kept(sim, folder)}")
        return 130
    except OSError as exc:
        _err(f"cannot write {_final_name(exc.filename) if exc.filename else folder}: {exc.strerror or exc}; "
             f"{_kept(sim, folder)}")
        return 2
    said = f"  (warning: {'; '.join(sim.warnings.values())})" if sim.warnings else ""
    resumed = f"resumed from frame {sim.resumed_from}, " if sim.resumed_from is not None else ""
    single = ", single precision" if args.precision == "single" else ""
    path = {"compiled": f", compiled, {sim.engine.threads} thread{'s' if sim.engine.threads > 1 else ''}",
            "numpy": ", numpy" + _why_numpy(args, sim)}.get(sim.engine.kernels, "")
    try:
        print(f"{stored} frames, {resumed}{sim.state.step} steps, t = {sim.state.time:.6g}, "
              f"{sim.world.particle_count()} particles, energy {sim.energy_start:.6g} -> {sim.balance():.6g} "
              f"-> {folder}  [{methods.describe(sim.methods)}{single}{path}]{said}")
    except BrokenPipeError:
        pass
    return 0


def _kept(sim, folder):
    """What a run that stopped leaves: the frames it stored, whole (or nothing)."""
    last = sim.state.frame
    if last < 0:
        return "nothing was written"
    return f"frames 0 to {last} are whole, in {folder} (--resume goes on from frame {last})"


# -- acme-animate, acme-export -------------------------------------------------------------

def animate_main(argv=None):
    """``acme-animate DIR``: the frames as an animated GIF (``animate``)."""
    from .animate import animate, output_path
    args = animate_parser().parse_args(argv)
    progress = frame_progress("acme-animate", args.quiet)
    return run_frame_tool(
        "acme-animate",
        lambda: animate(args.folder, args.output, args.size, args.fps, args.view, args.png, progress, args.colour_by),
        output_path(args.folder, args.output), lambda done: f"{done[1]} frames -> {done[0]}")


def export_main(argv=None):
    """``acme-export DIR``: the frames for OVITO, ASE, VMD or ParaView (``export``)."""
    from .export import ExportError, export, parse_range
    args = export_parser().parse_args(argv)
    progress = frame_progress("acme-export", args.quiet)

    def action():
        frames = parse_range(args.frames) if args.frames else None
        return export(args.folder, args.output, args.format, frames, progress)

    def summary(done):
        out, n, full = done
        what = "positions, velocities, classes" if full else "positions (no --frame-data full: no velocities or classes)"
        return f"{n} frames -> {out}  [{what}]"
    target = args.output or os.path.join(args.folder, "export.xyz" if args.format == "xyz" else "export.pvd")
    return run_frame_tool("acme-export", action, target, summary, errors=(ExportError,))


# -- the other doors ---------------------------------------------------------------------

def sweep_main(argv=None):
    """``acme-sweep SCENE --vary ...``: many runs on Dask (``sweep``)."""
    from .sweep import main
    return main(argv)


def edit_main(argv=None):
    """``acme-edit [SCENE]``: the scene editor in the browser (``edit``)."""
    from .edit import main
    return main(argv)


if __name__ == "__main__":
    sys.exit(sim_main())
