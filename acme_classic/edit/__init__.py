"""``acme-edit [SCENE]``: the scene editor in the browser (thesis ch. 7).

"An interface should be developed so that the user can create objects,
edit them, move them, and delete them interactively before the simulation
begins."  This is that interface: a local web server (``server``, the
standard library's, on 127.0.0.1) serving one page (``static/``: plain
HTML, CSS and JavaScript, nothing fetched from outside) that draws the
scene to scale and edits its text through the project's own parser
(``edits``), shows the lattice the cutter makes and the start checks that
would fail (``geometry``, ``start_checks``), saves the file (``api``, ``files``) and
runs it (``runs``); every request that parses, resolves or cuts has a time
limit (``limits``).  docs/editor.md is the user's page.

    acme-edit input/figure7_circles.dat          prints the URL to open, with its token
    acme-edit --open                             a new scene, in the default browser
"""

import argparse
import os
import signal
import sys
import threading

from ..commands.options import Parser, whole

EPILOG = """\
examples:
  acme-edit input/figure7_circles.dat      edit a scene; open the URL it prints
  acme-edit new_scene.dat --open           a new scene, saved as new_scene.dat
  acme-edit --port 8765                    a fixed port (default: a free one)

Only SCENE (or a new NAME.dat in the current folder) is written; runs go to
frames/edit/NAME/.  The URL carries a token that every request needs
(docs/editor.md: the security model).  Ctrl-C stops the server.
"""


def parser():
    ap = Parser(
        prog="acme-edit", description="Edit an ACME scene in the browser: draw it to scale, move objects and "
        "set their velocities by dragging, add, duplicate and delete objects, edit attributes checked by the "
        "scene parser, see the particle lattice and the start checks, save and run it.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene", nargs="?", help="scene file to edit (created on the first save if it does not exist)")
    ap.add_argument("--port", type=whole(0), default=0, help="port on 127.0.0.1 (default: a free one)")
    ap.add_argument("--open", action="store_true", help="open the editor in the default web browser")
    return ap


def _err(message):
    sys.stderr.write(f"acme-edit: {message}\n")


def _terminate(signum, frame):
    raise KeyboardInterrupt


def main(argv=None):
    args = parser().parse_args(argv)
    from .api import Editor
    from .server import EditorServer
    if args.scene is not None:
        if os.path.isdir(args.scene):
            _err(f"{args.scene} is a folder; give a scene file")
            return 2
        folder = os.path.dirname(os.path.abspath(args.scene))
        if not os.path.isdir(folder):
            _err(f"cannot create {args.scene}: no folder {folder}")
            return 2
    if not 0 <= args.port <= 65535:
        _err(f"--port must be 0..65535, got {args.port}")
        return 2
    try:
        server = EditorServer(Editor(os.getcwd(), args.scene), args.port)
    except OSError as exc:
        _err(f"cannot listen on 127.0.0.1:{args.port}: {exc.strerror or exc}")
        return 2
    main_thread = threading.current_thread() is threading.main_thread()
    old = signal.signal(signal.SIGTERM, _terminate) if main_thread else None
    try:
        try:
            print(f"acme-edit: {args.scene or 'a new scene'} at {server.url}  (Ctrl-C to stop)", flush=True)
        except BrokenPipeError:
            pass
        if args.open:
            import webbrowser
            threading.Thread(target=webbrowser.open, args=(server.url,), daemon=True).start()
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, old)
        server.editor.runner.stop()
        server.server_close()
    return 0
