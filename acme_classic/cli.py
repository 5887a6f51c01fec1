"""Command-line entry points (SPEC §4).

``acme-sim SCENE``: simulate a scene file into a folder of frame files and
``stats.csv``.  Exit status 0 on success, 2 on bad input (``FILE:LINE:
message``, nothing written), 3 when the run becomes unstable (the frames so
far stay), 130 on Ctrl-C (the frames so far stay whole).
"""

import argparse
import os
import re
import sys

from .checkpoint import CheckpointError
from .errors import OptionError, SceneError, UnstableError, suggest
from .frames import CHECKPOINT_NAME, FRAME_RE, PIECES_NAME, STATS_NAME
from . import methods
from .methods import METHODS
from .scene import parse_scene

DEFAULT_ENGINE = "numpy"

EPILOG = """\
examples:
  acme-sim input/figure7_circles.dat            frames into frames/
  acme-sim input/ball_drop.dat -o out/drop --classic --force
  acme-sim input/figure7_circles.dat --frames 20 --frame-time 0.05

Flags override the scene's directives.  --classic restores every 1991 method
choice (the methods above); a single method flag given with it still wins for
that method.  Scene, frame and stats formats: docs/FORMATS.md.
"""


class Parser(argparse.ArgumentParser):
    """argparse with errors as one line in the user's words (``acme-sim:
    --frames must be a whole number ≥ 1, got 'abc'``), no usage dump, and the
    nearest known option or choice suggested for a misspelt one."""

    def error(self, message):
        self.exit(2, f"{self.prog}: {self.reword(message)}\n")

    def options(self):
        return [o for action in self._actions for o in action.option_strings if o.startswith("--")]

    def reword(self, message):
        m = re.match(r"argument (\S+): (.*)$", message, re.S)
        if m:
            names, rest = m.groups()
            name = max(names.split("/"), key=len)
            choice = re.match(r"invalid choice: '?([^']*?)'? \(choose from (.*)\)$", rest, re.S)
            if choice:
                given, options = choice.group(1), [o.strip(" '\"") for o in choice.group(2).split(",")]
                return f"{name} must be one of {', '.join(options)}, got '{given}'" + suggest(given, options)
            return f"{name} {rest}"
        m = re.match(r"unrecognized arguments: (.*)$", message, re.S)
        if m:
            word = m.group(1).split()[0]
            if word.startswith("-"):
                return f"unknown option '{word}'" + suggest(word.split("=")[0], self.options()) + \
                    f" ({self.prog} --help lists them)"
            return f"unexpected argument '{word}' ({self.prog} --help for usage)"
        return f"{message} ({self.prog} --help for usage)"


def whole(minimum=1):
    """An argparse type: a whole number ≥ ``minimum``."""
    def parse(text):
        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or value < minimum:
            raise argparse.ArgumentTypeError(f"must be a whole number ≥ {minimum}, got '{text}'")
        return value
    return parse


def positive(text):
    """An argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        value = None
    if value is None or not 0 < value < float("inf"):
        raise argparse.ArgumentTypeError(f"must be a number > 0, got '{text}'")
    return value


_positive_int = whole(1)
_positive_float = positive


def _trace_option(name):
    """An argparse type from ``trace.parse_kinds`` / ``trace.parse_steps``."""
    def parse(text):
        from . import trace
        try:
            return getattr(trace, name)(text)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
    return parse


def sim_parser():
    ap = Parser(
        prog="acme-sim", description="Simulate an ACME scene (Younkin 1991): objects as particle lattices "
        "joined by springs, colliding, denting and breaking.  Writes one frame file per stored frame "
        "and stats.csv.", epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene", help="scene file (see README, 'Scene files')")
    ap.add_argument("-o", "--output", default="frames", metavar="DIR", help="output folder (default: frames)")
    ap.add_argument("--engine", choices=["linked", "numpy"],
                    help=f"stepper: linked (the thesis's lists, the readable reference) or numpy (the same "
                    f"frames, vectorised); default {DEFAULT_ENGINE}")
    ap.add_argument("--precision", choices=["double", "single"], default="double",
                    help="numpy engine: single works the spring pass in float32 (positions, velocities and "
                    "sums stay float64), faster on big scenes, its frames no longer within 1e-9 of the "
                    "linked engine's (README, 'Speed and memory'); default double")
    ap.add_argument("--frames", type=_positive_int, metavar="N", help="frames to store, frame 0 included")
    ap.add_argument("--interval", type=_positive_int, metavar="K", help="store a frame every K time intervals")
    ap.add_argument("--frame-time", type=_positive_float, metavar="T", help="store a frame every T of simulated time")
    ap.add_argument("--classic", action="store_true", help="every 1991 method choice at once: "
                    + ", ".join(f"{k} {c}" for k, (_, _, c) in METHODS.items())
                    + " (README: 'Where the 1991 methods fail', and what --classic does not restore)")
    for key, (choices, default, classic) in METHODS.items():
        ap.add_argument(f"--{key}", choices=choices, help=f"default {default}; 1991: {classic}")
    ap.add_argument("--trace", metavar="WHAT", type=_trace_option("parse_kinds"),
                    help="print what the 1991 algorithms do, on stdout: grid, voxels, collisions, timestep, "
                    "forces, chain, or all (several: grid,timestep); follows the linked engine")
    ap.add_argument("--trace-steps", metavar="FIRST[:LAST]", type=_trace_option("parse_steps"), default=(0, float("inf")),
                    help="trace the evaluations of these steps only (0 = before the first interval)")
    ap.add_argument("--particle", metavar="ID", type=whole(0),
                    help="the particle whose forces --trace forces prints (default: the first colliding one)")
    ap.add_argument("--frame-data", choices=["positions", "full"], default="positions",
                    help="positions (the thesis's frame, the default) or full: each particle's velocity and class too, after "
                    "a '#' on its line (for acme-animate --colour-by class; docs/FORMATS.md)")
    ap.add_argument("--force", action="store_true", help="replace frames already in the output folder (their "
                    "stats.csv, pieces.csv and checkpoint, and the animation.gif and frameNNNN.png acme-animate made "
                    "from them, go too)")
    ap.add_argument("--resume", action="store_true", help="continue the run in the output folder from its last "
                    "whole frame (its checkpoint); the frames are the same to the bit as a run never stopped. The "
                    "scene file and the flags must be the run's")
    ap.add_argument("--quiet", action="store_true", help="no progress line on stderr")
    return ap


def derived_files(folder):
    """What acme-animate made from the frames being replaced (its default
    names only): ``animation.gif`` and ``frameNNNN.png``."""
    try:
        names = os.listdir(folder)
    except OSError:
        return []
    return [os.path.join(folder, n) for n in sorted(names)
            if n == "animation.gif" or re.fullmatch(r"frame\d{4,}\.png", n)]


def _clear_output(folder, force):
    """Make ``folder`` ready for a run: refuse one that holds frames without
    ``force``, with it remove the old run's files (``run_files``).  Returns
    the refusal's message, or None.  Nothing is removed unless everything
    can be: a folder that cannot be written is refused as it is."""
    old = run_files(folder)
    if not old:
        if os.path.exists(folder) and not os.path.isdir(folder):
            return f"cannot write frames to {folder}: it is a file, not a folder"
        return None
    frames = [p for p in old if FRAME_RE.match(os.path.basename(p))]
    if not force:
        return (f"{folder} already holds {len(frames)} frame file(s); use --force to replace them, "
                f"or -o to choose another folder")
    if not os.access(folder, os.W_OK | os.X_OK):
        return f"cannot replace the frames in {folder}: {os.strerror(13)} (the folder is not writable)"
    for path in old:
        try:
            os.remove(path)
        except OSError as exc:
            return f"cannot remove {path}: {exc.strerror or exc}"
    return None


def run_files(folder):
    """What a run (and acme-animate after it) left in ``folder``: frame files,
    ``stats.csv``, ``pieces.csv``, the checkpoint, ``animation.gif`` and
    ``frameNNNN.png``.  Anything else there is the user's and stays."""
    try:
        names = sorted(os.listdir(folder))
    except OSError:
        return []
    keep = {STATS_NAME, PIECES_NAME, CHECKPOINT_NAME}
    return [os.path.join(folder, n) for n in names if FRAME_RE.match(n) or n in keep] + derived_files(folder)


def _err(message):
    sys.stderr.write(f"acme-sim: {message}\n")


def sim_main(argv=None):
    try:
        return _sim_main(argv)
    except KeyboardInterrupt:
        sys.stderr.write("\n")
        _err("interrupted")
        return 130


def _sim_main(argv):
    ap = sim_parser()
    args = ap.parse_args(argv)
    from .simulation import Progress, Simulation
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
    folder = args.output
    try:
        scene = parse_scene(args.scene)
        sim = Simulation(scene, engine=args.engine, classic=args.classic,
                         methods={key: getattr(args, key) for key in METHODS},
                         frames=args.frames, interval=args.interval, frame_time=args.frame_time,
                         frame_data=args.frame_data, precision=args.precision,
                         resume=folder if args.resume else None, **({"observer": tracer} if tracer else {}))
    except SceneError as exc:
        sys.stderr.write(f"{exc}\n")
        return 2
    except (OptionError, CheckpointError) as exc:      # an option the scene makes wrong (--particle), a checkpoint
        _err(str(exc))
        return 2
    refused = None if args.resume else _clear_output(folder, args.force)
    if refused:
        _err(refused)
        return 2
    progress = None if args.quiet else Progress(sim.frames)

    def warn(message):
        if progress and progress.tty:
            sys.stderr.write("\n")
        _err(f"warning: {message}")
    sim.warn = warn
    try:
        stored = sim.run(folder, progress)
    except UnstableError as exc:
        if progress and progress.tty:
            sys.stderr.write("\n")
        _err(f"{exc}; frames written so far are in {folder}")
        return 3
    except KeyboardInterrupt:
        sys.stderr.write("\n")
        _err(f"interrupted at step {sim.state.step}; the frames written so far are whole, in {folder} "
             f"(--resume goes on from the last one)")
        return 130
    except OSError as exc:
        _err(f"cannot write {exc.filename or folder}: {exc.strerror or exc}; the frames written so far are whole, "
             f"in {folder}")
        return 2
    try:
        m = sim.methods
        said = f"  (warning: {'; '.join(sim.warnings.values())})" if sim.warnings else ""
        resumed = f"resumed from frame {sim.resumed_from}, " if sim.resumed_from is not None else ""
        print(f"{stored} frames, {resumed}{sim.state.step} steps, t = {sim.state.time:.6g}, "
              f"{sim.world.particle_count()} particles, energy {sim.energy_start:.6g} -> {sim.engine.energy():.6g} "
              f"-> {folder}  [{methods.describe(m)}{', single precision' if args.precision == 'single' else ''}]"
              f"{said}")
    except BrokenPipeError:
        pass
    return 0


def animate_main(argv=None):
    """``acme-animate DIR``: the frames as an animated GIF (``animate``)."""
    from .animate import main
    return main(argv)


def export_main(argv=None):
    """``acme-export DIR``: the frames for OVITO, ASE, VMD or ParaView (``export``)."""
    from .export import main
    return main(argv)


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
