"""Runs from the editor: ``acme-sim`` in the background, then ``acme-animate``.

One run at a time per server.  The page's scene text is written to
``frames/edit/NAME/scene.dat`` under the start folder (NAME: the scene
file's name), and

    python -m acme_classic.commands.sim frames/edit/NAME/scene.dat -o frames/edit/NAME --force
    acme-animate frames/edit/NAME --quiet --view xy|iso   (frame_tools.animate_main in this Python)

run one after the other, each in a process group of its own, so Stop
(``SIGTERM`` to the group) ends the run and anything it started; the frames
written so far stay whole (acme-sim renames each one into place).  Progress
is the frame files that have appeared (acme-sim's own progress line, which
it prints every few seconds when stderr is not a terminal, is read too);
the summary is acme-sim's stdout line, a failure its last stderr line.
"""

import os
import re
import signal
import subprocess
import sys
import threading
import time
from collections import deque

from ..frames import list_frames
from .edits import Refused
from .files import write_new

PROGRESS_RE = re.compile(r"frame (\d+)/(\d+)")
STEM_RE = re.compile(r"^(?!\.+$)[A-Za-z0-9_.\-]{1,200}$")     # a run's NAME: not '.', '..'; no separator
# acme-animate in the Python that runs the editor (no console script needed on PATH)
ANIMATE = "import sys; from acme_classic.commands.frame_tools import animate_main; sys.exit(animate_main())"
RUNS_DIR = os.path.join("frames", "edit")
PACKAGE_PARENT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


class Runner:
    """The editor's one background run and what the page is told about it."""

    def __init__(self, root):
        self.root = os.path.realpath(root)
        self.lock = threading.Lock()
        self.proc = None
        self.run_id = 0
        self.info = {"state": "idle", "run": 0}

    def folder(self, stem):
        return os.path.join(self.root, RUNS_DIR, stem)

    def own_folder(self, stem):
        """``frames/edit/NAME/`` made (when it is not there) and checked to be the
        run's own: ``stem`` a plain name, and no part of the path from the start
        folder a symbolic link (acme-sim's ``--force`` replaces what is in it)."""
        if not STEM_RE.match(stem):
            raise Refused(400, f"refused: '{stem}' is not a plain run name")
        path = self.root
        for part in (*RUNS_DIR.split(os.sep), stem):
            path = os.path.join(path, part)
            if os.path.islink(path):
                raise Refused(403, f"refused: {os.path.relpath(path, self.root)} is a symbolic link; a run "
                              "writes only into a folder of its own (remove the link)")
            try:
                os.mkdir(path)
            except FileExistsError:
                if not os.path.isdir(path):
                    raise Refused(403, f"refused: {os.path.relpath(path, self.root)} is a file, not a run's "
                                  "folder") from None
        return path

    def start(self, text, stem, frames, view):
        with self.lock:
            if self.info["state"] in ("running", "animating"):
                raise Refused(409, "a run is going already: stop it first")
            try:
                folder = self.own_folder(stem)
                write_new(os.path.join(folder, "scene.dat"), text.encode("utf-8"))
            except OSError as exc:
                raise Refused(403, f"cannot write {os.path.join(RUNS_DIR, stem, 'scene.dat')}: "
                              f"{exc.strerror or exc}") from None
            self.run_id += 1
            self.info = {"state": "running", "run": self.run_id, "done": 0, "total": frames,
                         "folder": os.path.relpath(folder, self.root), "summary": None, "message": None,
                         "started": time.time()}
            rel = os.path.relpath(folder, self.root)          # the commands run in the start folder
            cmd = [sys.executable, "-m", "acme_classic.commands.sim", os.path.join(rel, "scene.dat"), "-o", rel,
                   "--force"]
            self.proc = self._spawn(cmd)
            threading.Thread(target=self._watch, args=(self.run_id, self.proc, rel, view), daemon=True).start()
            return self.status_locked()

    def _spawn(self, cmd):
        """``cmd`` in the start folder, in a session (process group) of its own; the
        package this editor runs from first on the path, installed or not."""
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, (PACKAGE_PARENT, os.environ.get("PYTHONPATH")))))
        return subprocess.Popen(cmd, cwd=self.root, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, start_new_session=True)

    def _read_stderr(self, run_id, proc, tail):
        """acme-sim's stderr: progress lines (``\\r`` or ``\\n`` ended) and the last lines said."""
        buffer = b""
        for chunk in iter(lambda: proc.stderr.read1(4096), b""):
            buffer += chunk
            *lines, buffer = re.split(rb"[\r\n]", buffer)
            for line in lines:
                text = line.decode("utf-8", "replace").strip()
                if not text:
                    continue
                tail.append(text)
                match = PROGRESS_RE.search(text)
                if match:
                    with self.lock:
                        if self.info["run"] == run_id:
                            self.info["done"] = max(self.info["done"], int(match.group(1)))
                            self.info["total"] = int(match.group(2))
        if buffer.strip():
            tail.append(buffer.decode("utf-8", "replace").strip())

    def _finish(self, run_id, **info):
        with self.lock:
            if self.info["run"] == run_id:
                self.info.update(info)

    def _watch(self, run_id, proc, folder, view):
        tail = deque(maxlen=20)
        reader = threading.Thread(target=self._read_stderr, args=(run_id, proc, tail), daemon=True)
        reader.start()
        out = proc.stdout.read().decode("utf-8", "replace").strip().splitlines()
        code = proc.wait()
        reader.join()
        if self.info.get("stopping"):
            return self._finish(run_id, state="stopped", message="stopped; the frames written so far stay in "
                                + self.info["folder"])
        if code != 0:
            said = [t for t in tail if not PROGRESS_RE.match(t)]
            return self._finish(run_id, state="failed", message=(said[-1] if said else f"acme-sim exit status {code}"))
        with self.lock:
            if self.info["run"] != run_id:
                return
            self.info.update(state="animating", summary=out[-1] if out else "", done=self.info["total"])
            self.proc = anim = self._spawn([sys.executable, "-c", ANIMATE, folder, "--quiet",
                                            "--view", view])
        _, err = anim.communicate()
        if self.info.get("stopping"):
            return self._finish(run_id, state="stopped", message="stopped before the animation was made")
        if anim.returncode != 0:
            lines = err.decode("utf-8", "replace").strip().splitlines()
            return self._finish(run_id, state="failed", message=lines[-1] if lines else "acme-animate failed")
        self._finish(run_id, state="done", animation=f"/api/run/animation.gif?run={run_id}")

    def status_locked(self):
        info = {k: v for k, v in self.info.items() if k not in ("stopping", "started")}
        if info["state"] == "running":
            folder = os.path.join(self.root, info["folder"])
            start = self.info["started"] - 1.0
            fresh = 0
            for path in list_frames(folder):
                try:
                    fresh += os.stat(path).st_mtime >= start
                except OSError:
                    pass
            info["done"] = max(info["done"], fresh)
        return info

    def status(self):
        with self.lock:
            return self.status_locked()

    def stop(self):
        """End the run's process group (acme-sim or acme-animate)."""
        with self.lock:
            if self.info["state"] not in ("running", "animating") or self.proc is None:
                return self.status_locked()
            self.info["stopping"] = True
            try:
                os.killpg(self.proc.pid, signal.SIGTERM)
            except (ProcessLookupError, PermissionError):
                pass
            return self.status_locked()

    def animation(self):
        """The finished run's GIF: its path."""
        with self.lock:
            if self.info["state"] != "done":
                raise Refused(404, "no finished run: its animation is made when acme-sim is done")
            return os.path.join(self.root, self.info["folder"], "animation.gif")
