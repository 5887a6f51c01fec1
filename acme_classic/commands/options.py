"""The commands' options (every one is listed in docs/FORMATS.md, and
``tests/test_docs.py`` holds the page to the parsers): ``Parser``, whose
errors are one line in the user's words with the nearest option or choice
suggested, the argparse types, and the parsers of acme-sim, acme-animate and
acme-export.  acme-sweep's (``sweep.parser``) and acme-edit's
(``edit.parser``) are ``Parser``s too, with these types.
"""

import argparse
import re

from ..errors import suggest
from ..methods import METHODS
from ..version import __version__

DEFAULT_ENGINE = "numpy"

SIM_EPILOG = """\
examples:
  acme-sim input/figure7_circles.dat            frames into frames/
  acme-sim input/ball_drop.dat -o out/drop --classic --force
  acme-sim input/figure7_circles.dat --frames 20 --frame-time 0.05
  acme-sim input/two_spheres_60.dat -o out/s60 --resume     after it died

Flags override the scene's directives.  --classic restores every 1991 method
choice (the methods above); a single method flag given with it still wins for
that method.  Scene, frame and stats formats, every flag: docs/FORMATS.md.
"""


class Parser(argparse.ArgumentParser):
    """argparse with errors as one line in the user's words, no usage dump,
    and the nearest known option or choice suggested for a misspelt one;
    every command's ``--version`` (``PROG VERSION`` on stdout, exit 0)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.add_argument("--version", action="version", version=f"%(prog)s {__version__}",
                          help="print the version of acme_classic and exit")

    def error(self, message):
        self.exit(2, f"{self.prog}: {self.reword(message)}\n")

    def options(self):
        return [o for action in self._actions for o in action.option_strings if o.startswith("--")]

    def flags(self):
        """{dest: action} of every option (``--frame-time``: ``frame_time``), --help and --version aside."""
        return {a.dest: a for a in self._actions if a.option_strings and a.dest not in ("help", "version")}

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


def not_negative(text):
    """An argparse type: a finite number ≥ 0."""
    try:
        value = float(text)
    except ValueError:
        value = None
    if value is None or not 0 <= value < float("inf"):
        raise argparse.ArgumentTypeError(f"must be a number ≥ 0, got '{text}'")
    return value


def positive(text):
    """An argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        value = None
    if value is None or not 0 < value < float("inf"):
        raise argparse.ArgumentTypeError(f"must be a number > 0, got '{text}'")
    return value


def image_size(text):
    """An argparse type: WxH pixels, each 16 to 8192."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be WxH, like 640x480, got '{text}'") from None
    if not (16 <= w <= 8192 and 16 <= h <= 8192):
        raise argparse.ArgumentTypeError(f"must be between 16x16 and 8192x8192, got '{text}'")
    return w, h


def _trace_option(name):
    """An argparse type from ``trace.parse_kinds`` / ``trace.parse_steps``."""
    def parse(text):
        from .. import trace
        try:
            return getattr(trace, name)(text)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
    return parse


def sim_parser():
    ap = Parser(
        prog="acme-sim", description="Simulate an ACME scene (Younkin 1991): objects as particle lattices "
        "joined by springs, colliding, denting and breaking.  Writes one frame file per stored frame, "
        "stats.csv, pieces.csv and a checkpoint to resume from.", epilog=SIM_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    add = ap.add_argument
    add("scene", help="scene file (docs/FORMATS.md)")
    add("-o", "--output", default="frames", metavar="DIR", help="output folder (default: frames)")
    add("--engine", choices=["linked", "numpy"], help="stepper: linked (the thesis's lists, the readable "
        f"reference) or numpy (the same frames, on arrays); default {DEFAULT_ENGINE}")
    add("--precision", choices=["double", "single"], default="double", help="numpy engine: single works the "
        "spring pass in float32 (positions, velocities and sums stay float64); default double")
    add("--kernels", choices=["compiled", "numpy"], help="numpy engine: compiled (numba, every core; the default "
        "where numba is installed: pip install -e '.[fast]') or numpy (array passes)")
    add("--threads", type=whole(1), metavar="N", help="threads of the compiled kernels (default: every core); "
        "the frames are the same with any number")
    add("--frames", type=whole(1), metavar="N", help="frames to store, frame 0 included")
    add("--interval", type=whole(1), metavar="K", help="store a frame every K time intervals")
    add("--frame-time", type=positive, metavar="T", help="store a frame every T of simulated time")
    add("--classic", action="store_true", help="every 1991 method choice at once: "
        + ", ".join(f"{k} {c}" for k, (_, _, c) in METHODS.items()))
    for key, (choices, default, classic) in METHODS.items():
        add(f"--{key}", choices=choices, help=f"default {default}; 1991: {classic}")
    add("--trace", metavar="WHAT", type=_trace_option("parse_kinds"), help="print what the 1991 algorithms do, "
        "on stdout: grid, voxels, collisions, timestep, forces, chain, or all (several: grid,timestep); "
        "follows the linked engine")
    add("--trace-steps", metavar="FIRST[:LAST]", type=_trace_option("parse_steps"), default=(0, float("inf")),
        help="trace the evaluations of these steps only (0 = before the first interval)")
    add("--particle", metavar="ID", type=whole(0), help="the particle whose forces --trace forces prints "
        "(default: the first colliding one)")
    add("--frame-data", choices=["positions", "full"], default="positions", help="positions (the thesis's "
        "frame, the default) or full: each particle's velocity, class and id too, after a '#' on its line")
    add("--force", action="store_true", help="replace frames already in the output folder (their stats.csv, "
        "pieces.csv and checkpoint, and the animation.gif and frameNNNN.png acme-animate made, go too)")
    add("--resume", action="store_true", help="continue the run in the output folder from its checkpoint: "
        "the same frames to the bit as a run never stopped; the scene file and the flags must be the run's")
    add("--checkpoint-every", type=not_negative, metavar="SECONDS", default=60.0, help="write the checkpoint "
        "--resume goes on from with the first frame stored after every SECONDS of wall time (default 60; 0: "
        "with every frame), with the first frame and the last, and on Ctrl-C or SIGTERM: a run killed outright "
        "loses at most that much work")
    add("--plan", action="store_true", help="run nothing: print each object's cells, spacing, particles and "
        "springs, the memory, intervals and wall time the run will take (cells auto resolved), then exit")
    add("--quiet", action="store_true", help="no progress line on stderr")
    return ap


def frames_parser(prog, description, examples, output):
    """A frame tool's parser (acme-animate, acme-export): its run folder and
    ``-o``; the tool adds its own options, then ``--quiet`` (``quiet``)."""
    ap = Parser(prog=prog, description=description, epilog="examples:\n" + "".join(f"  {e}\n" for e in examples),
                formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("folder", metavar="DIR", help="folder of frameNNNN.txt files (one run's)")
    ap.add_argument("-o", "--output", metavar="FILE", help=output)
    return ap


def quiet(ap):
    ap.add_argument("--quiet", action="store_true", help="no progress on stderr")
    return ap


def animate_parser():
    from ..animate import COLOUR_BY
    ap = frames_parser(
        "acme-animate", "Animate the frame files of an acme-sim run with Pillow: an animated GIF (and with --png "
        "one PNG per frame) showing the scene box and every particle in its object's colour.",
        ["acme-animate frames/", "acme-animate out/spheres --view iso --size 800x600 --png"],
        "GIF to write (default DIR/animation.gif)")
    add = ap.add_argument
    add("--size", type=image_size, default=(512, 512), metavar="WxH", help="image size (default 512x512)")
    add("--fps", type=positive, metavar="N", help="frames per second (default: real time from the frames' "
        "simulated times, 2-50 fps)")
    add("--view", choices=["xy", "xz", "yz", "iso"], default="xy", help="projection of a 3D scene")
    add("--png", action="store_true", help="also write DIR/frameNNNN.png for every frame")
    add("--colour-by", "--color-by", choices=COLOUR_BY, default="thesis", help="thesis: each object's colour, "
        "pieces their parent's (default); piece: every object its own hue; class: each particle by its "
        "classification, with a key (frames from --frame-data full)")
    return quiet(ap)


def export_parser():
    from ..export import FORMATS
    ap = frames_parser(
        "acme-export", "Convert the frame files of an acme-sim run for OVITO, ParaView, ASE or VMD: one "
        "extended-XYZ file with every frame (xyz), or one VTK PolyData file per frame and a .pvd collection "
        "(vtk): positions, object names, colours, each particle's id and a radius of half its object's spacing, "
        "and velocities and classes when the frames were made with acme-sim --frame-data full.",
        ["acme-export frames/                      # frames/export.xyz",
         "acme-export frames/ --format vtk          # frames/export.pvd + frames/export/*.vtp",
         "acme-export out/spheres -o spheres.xyz --frames 10:20"],
        "file to write (default DIR/export.xyz, or DIR/export.pvd with its .vtp files in DIR/export/)")
    add = ap.add_argument
    add("--format", choices=FORMATS, default="xyz", help="xyz (extended XYZ, default) or vtk (.vtp + .pvd)")
    add("--frames", metavar="A:B", help="only frames A to B (frame numbers, both included; A: or :B leave an "
        "end open; N one frame)")
    return quiet(ap)
