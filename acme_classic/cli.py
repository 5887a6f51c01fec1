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

from .errors import OptionError, SceneError, UnstableError
from .frames import STATS_NAME, list_frames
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


def _positive_int(text):
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {text}")
    return value


def _positive_float(text):
    value = float(text)
    if not value > 0 or value != value or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text}")
    return value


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
    ap = argparse.ArgumentParser(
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
    ap.add_argument("--particle", metavar="ID", type=int,
                    help="the particle whose forces --trace forces prints (default: the first colliding one)")
    ap.add_argument("--frame-data", choices=["positions", "full"], default="positions",
                    help="positions (the thesis's frame, the default) or full: each particle's velocity and class too, after "
                    "a '#' on its line (for acme-animate --colour-by class; docs/FORMATS.md)")
    ap.add_argument("--force", action="store_true", help="replace frames already in the output folder (their "
                    "stats.csv, and the animation.gif and frameNNNN.png acme-animate made from them, go too)")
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
    try:
        scene = parse_scene(args.scene)
        sim = Simulation(scene, engine=args.engine, classic=args.classic,
                         methods={key: getattr(args, key) for key in METHODS},
                         frames=args.frames, interval=args.interval, frame_time=args.frame_time,
                         frame_data=args.frame_data, precision=args.precision,
                         **({"observer": tracer} if tracer else {}))
    except SceneError as exc:
        sys.stderr.write(f"{exc}\n")
        return 2
    except OptionError as exc:          # an option that the scene makes wrong (--particle)
        _err(str(exc))
        return 2
    folder = args.output
    existing = list_frames(folder)
    stats_path = os.path.join(folder, STATS_NAME)
    if existing or os.path.exists(stats_path):
        if not args.force:
            _err(f"{folder} already holds {len(existing)} frame file(s); use --force to replace them, "
                 f"or -o to choose another folder")
            return 2
        for path in existing + ([stats_path] if os.path.exists(stats_path) else []) + derived_files(folder):
            os.remove(path)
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
        _err(f"interrupted at step {sim.state.step}; the frames written so far are whole, in {folder}")
        return 130
    except OSError as exc:
        _err(f"cannot write frames to {folder}: {exc.strerror or exc}")
        return 2
    try:
        m = sim.methods
        said = f"  (warning: {'; '.join(sim.warnings.values())})" if sim.warnings else ""
        print(f"{stored} frames, {sim.state.step} steps, t = {sim.state.time:.6g}, "
              f"{sim.world.particle_count()} particles, energy {sim.energy_start:.6g} -> {sim.engine.energy():.6g} "
              f"-> {folder}  [{methods.describe(m)}{', single precision' if args.precision == 'single' else ''}]"
              f"{said}")
    except BrokenPipeError:
        pass
    return 0


if __name__ == "__main__":
    sys.exit(sim_main())
