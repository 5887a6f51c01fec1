"""``acme-animate`` and ``acme-export``: the frame tools, which read the
frame files of a run (``frames``) and write a GIF (``animate``) or files for
OVITO, ASE, VMD and ParaView (``export``); their options are ``options``.

A malformed frame or an output that cannot be written is exit 2 with one
line on stderr, Ctrl-C 130; on success a one-line summary on stdout.
"""

import os
import sys

from ..frames import FrameError
from ..outputs import OutputError
from .options import animate_parser, export_parser
from .report import Progress, final_name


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
        where = final_name(exc.filename) if exc.filename else target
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


def frame_progress(prog, quiet):
    """The frame tools' progress callback ``(done, total, elapsed)``."""
    bar = {}

    def progress(done, total, elapsed):
        if not quiet:
            bar.setdefault("p", Progress(prog, total, every=2.0)).update(done)
    return progress


def animate_main(argv=None):
    """``acme-animate DIR``: the frames as an animated GIF (``animate``)."""
    from ..animate import animate, output_path
    args = animate_parser().parse_args(argv)
    progress = frame_progress("acme-animate", args.quiet)
    return run_frame_tool(
        "acme-animate",
        lambda: animate(args.folder, args.output, args.size, args.fps, args.view, args.png, progress, args.colour_by),
        output_path(args.folder, args.output), lambda done: f"{done[1]} frames -> {done[0]}")


def export_main(argv=None):
    """``acme-export DIR``: the frames for OVITO, ASE, VMD or ParaView (``export``)."""
    from ..export import ExportError, export, parse_range
    args = export_parser().parse_args(argv)
    progress = frame_progress("acme-export", args.quiet)

    def action():
        frames = parse_range(args.frames) if args.frames else None
        return export(args.folder, args.output, args.format, frames, progress)

    def summary(done):
        out, n, full, unknown = done
        what = "positions, velocities, classes" if full else "positions (no --frame-data full: no velocities or classes)"
        ids = (f"; id -1 for the pieces' particles in {unknown} frame{'s' if unknown != 1 else ''} (plain frames "
               f"do not say which particle went where: --frame-data full does)" if unknown else "")
        return f"{n} frames -> {out}  [{what}, ids{ids}]"
    target = args.output or os.path.join(args.folder, "export.xyz" if args.format == "xyz" else "export.pvd")
    return run_frame_tool("acme-export", action, target, summary, errors=(ExportError,))
