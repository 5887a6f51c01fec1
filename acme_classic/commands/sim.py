"""``acme-sim SCENE``: one scene run (``simulation.Simulation``), its frames,
``stats.csv``, ``pieces.csv`` and checkpoint in the output folder
(docs/FORMATS.md); its options are ``options.sim_parser``, its progress line
``report.Progress``, ``--plan`` is ``plan``.

Exit 0 done, 2 bad input or an output folder that must not be written (the
path and the reason, nothing half-written: ``outputs``), 3 an unstable run
(the frames so far stay), 130 Ctrl-C.  ``python -m acme_classic.commands.sim``
runs it too (acme-edit's runs do).
"""

import signal
import sys
import time

from .. import methods, outputs, runinfo
from ..checkpoint import CheckpointError
from ..errors import OptionError, SceneError, UnstableError
from ..outputs import OutputError
from ..scene import parse_scene
from ..settings import RunSettings
from ..simulation import Stopped
from .options import DEFAULT_ENGINE, sim_parser
from .report import Progress, final_name

# -- acme-sim ----------------------------------------------------------------------------

def main(argv=None):
    """``acme-sim SCENE``: 0 done, 2 bad input, 3 unstable, 130 Ctrl-C."""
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
        from ..trace import Tracer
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
    from ..engines.vector import compiled
    try:
        compiled.choose(args.kernels, args.precision)
    except ValueError as exc:
        ap.error(str(exc))
    return tracer


def _settings(args):
    """(the scene, its run's ``RunSettings``: the flags over the scene's directives)."""
    scene = parse_scene(args.scene)
    return scene, RunSettings.from_scene(scene, vars(args))


def _simulation(args, tracer):
    from ..simulation import Simulation
    return Simulation(*_settings(args), resume=args.output if args.resume else None,
                      **({"observer": tracer} if tracer else {}))


def _why_numpy(args, sim):
    """Why a run took the numpy path though nobody asked and numba is there (the summary
    line says; a scene under ``compiled.SMALL`` particles takes it by design, unsaid)."""
    from ..engines.vector import compiled
    if (args.kernels or args.precision != "double" or not compiled.AVAILABLE
            or sim.world.particle_count() < compiled.SMALL):
        return ""
    return " (numba does not import)"


PLAN_QUIET = 3.0   # seconds --plan resolves cells auto before it shows how far it is


def _plan(args):
    """``--plan``: the world built, nothing run (``plan.estimate``)."""
    from .. import resolution
    from ..simulation import prepare
    from . import plan
    bar, began = [], time.monotonic()

    def resolving(done, total, name):      # cells auto object by object, once it has taken a few seconds
        if not bar and time.monotonic() - began < PLAN_QUIET:
            return
        if not bar:
            bar.append(Progress("acme-sim --plan", total, "objects"))
        bar[0].update(done, f"'{name}' resolved")
    try:
        sim = prepare(*_settings(args), progress=None if args.quiet else resolving)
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
        from .. import resolution
        from . import plan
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
    if bar and sim.engine.kernels == "compiled":
        _err(_threads_said(sim))
    try:
        with _stop_on_signals(sim):
            stored = sim.run(folder, runinfo.recorder(folder, progress if bar else None), force=args.force)
    except Stopped as exc:
        if bar:
            bar.interrupt()
        _err(f"{exc.why} at step {exc.step}; {_kept(sim, folder)}, and a checkpoint of step {exc.step} "
             f"(--resume goes on from it)")
        return 130 if exc.why == "interrupted" else 143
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
        _err(f"cannot write {final_name(exc.filename) if exc.filename else folder}: {exc.strerror or exc}; "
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


def _threads_said(sim):
    """What the compiled path chose: its threads, and why that many."""
    from ..engines.vector import compiled
    choice = sim.engine.compiled_pass.choice
    if choice.fixed:
        return f"compiled kernels on {choice.best} thread{'s' if choice.best > 1 else ''} (--threads)"
    cores = compiled.cores()
    if choice.most == 1 and cores > 1:
        return (f"compiled kernels on 1 thread: fewer than {compiled.load().SMALL_SPRINGS:,} springs run on one "
                f"(--threads N for more)")
    busy = compiled.busy_elsewhere()
    return (f"compiled kernels on {choice.best} thread{'s' if choice.best > 1 else ''}: {cores} core"
            f"{'s' if cores > 1 else ''}, {min(busy, cores)} busy with other work; the run tries the other counts "
            f"every {choice.PROBE:g} s and keeps the fastest")


class _stop_on_signals:
    """SIGINT and SIGTERM ask the run to stop after its interval (``Simulation.
    request_stop``); a second SIGINT stops it at once (KeyboardInterrupt)."""

    def __init__(self, sim):
        self.sim = sim

    def __enter__(self):
        self.old = {}
        for sig, why in ((signal.SIGINT, "interrupted"), (signal.SIGTERM, "terminated")):
            try:
                self.old[sig] = signal.signal(sig, self._handler(why))
            except (ValueError, OSError):          # not the main thread: leave them
                pass
        return self

    def _handler(self, why):
        def handler(signum, frame):
            if self.sim.stop_request and signum == signal.SIGINT:
                raise KeyboardInterrupt
            self.sim.request_stop(why)
        return handler

    def __exit__(self, *exc):
        for sig, old in self.old.items():
            signal.signal(sig, old)
        return False


def _kept(sim, folder):
    """What a run that stopped leaves: the frames it stored, whole (or nothing)."""
    last = sim.state.frame
    if last < 0:
        return "nothing was written"
    return f"frames 0 to {last} are whole, in {folder} (--resume goes on from frame {last})"


if __name__ == "__main__":
    sys.exit(main())
