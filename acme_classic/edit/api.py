"""What the editor's page asks the server (``acme-edit``'s JSON API), and
the one rule for files: only the scene file the editor was given, or a new
file it creates in the folder it started in, is ever written; nothing
outside that folder is read (but the scene given).

    GET  /api/scene?file=REL    a scene file's text, version and scene (default: the one given)
    GET  /api/files             the .dat files under the start folder
    GET  /api/new?dim=2|3       the text of a new scene
    POST /api/edit              an edit of the page's text (``edits``)
    POST /api/template          an object block to paste, {"text", "kind"}
    POST /api/lattice           {"text", "name"}: the particles the cutter makes of an object
    POST /api/check             {"text"}: the start checks that fail (``start_checks``)
    POST /api/save              {"file", "text", "base"} or {"name", "text"}: write the scene
    POST /api/run · GET /api/run · POST /api/run/stop · GET /api/run/animation.gif   (``runs``)

A version is a hash of a file's bytes.  The page sends the version it
loaded with each save; a save whose version is not the file's current one
(another tab or another program saved in between) is refused with 409, and
the page says so: no save is lost silently.
"""

import hashlib
import os
import re
import threading

from .. import creation, resolution
from ..commands.document import SceneText
from ..errors import SceneError
from ..settings import RunSettings
from . import edits, start_checks, templates
from .edits import Refused, parse, string
from .files import write_new
from .geometry import GridCache, grid_key, lattice_json, scene_json
from .limits import Flights, Superseded, TimeUp, Watchdog
from .runs import Runner

NEW_NAME_RE = re.compile(r"^[A-Za-z0-9_\-][A-Za-z0-9_.\-]*\.dat$")
RUN_NAME_RE = re.compile(r"^(?!\.+$)[A-Za-z0-9_.\-]{1,200}$")     # a plain stem: not '.', '..', '...'

SKIP_DIRS = {"frames", "node_modules", "__pycache__"}
MAX_FILES = 300
TIME_LIMIT = 300.0           # seconds a request may take (limits): mesh_die.dat with cells auto resolves in 50-90 s
# The requests that parse, resolve or cut, under the time limit, and what the page is told took too long.
LIMITED = {"load": "reading the scene", "new": "the new scene", "edit": "the edit", "template": "the object block",
           "lattice": "the lattice", "check": "the start checks"}
# What resolution.resolve never reads: a change of these alone keeps the cells it chose.
NOT_RESOLVED = {"objects", "text", "lines", "last_line", "frames", "color", "line", "shapes"}


def _frozen(value):
    if isinstance(value, dict):
        return tuple(sorted((k, _frozen(v)) for k, v in value.items()))
    if isinstance(value, (list, tuple)):
        return tuple(_frozen(v) for v in value)
    return value


def resolution_key(scene, cutter):
    """What ``resolution.resolve`` reads of ``scene``: every field but a colour,
    the frame count, line numbers and the text itself (so comments and layout),
    and every shape's numbers (``geometry.grid_key``)."""
    fields = lambda record: tuple((k, _frozen(v)) for k, v in sorted(vars(record).items()) if k not in NOT_RESOLVED)
    return (cutter, fields(scene), tuple((fields(o), grid_key(o, cutter)) for o in scene.objects))


class ResolutionFailed(Refused):
    """``cells auto`` could not be resolved: what acme-sim would stop with."""


def _resolve(scene, cutter):
    """``resolution.resolve`` of ``scene``: (every object's cells, its warnings), or the ResolutionFailed."""
    try:
        choices = resolution.resolve(scene, cutter)
    except creation.ShellLeak as exc:
        return ResolutionFailed(422, f"{scene.path}: cells auto: {exc}")
    except SceneError as exc:
        return ResolutionFailed(422, str(exc), line=exc.line)
    warnings = [f"cells auto: '{c.name}': {c.warning}" for c in choices or () if getattr(c, "warning", "")]
    return [c.cells for c in choices], warnings


def version_of(data):
    """The version of a file's bytes (None: no file)."""
    return None if data is None else hashlib.sha256(data).hexdigest()[:20]


def _read(full):
    try:
        with open(full, "rb") as handle:
            return handle.read()
    except FileNotFoundError:
        return None
    except OSError as exc:
        raise Refused(403, f"cannot read {os.path.basename(full)}: {exc.strerror}") from None


def run_name(file):
    """The run's NAME (its folder ``frames/edit/NAME/``): the scene file's stem,
    any character but letters, digits, _ - . made _ (``untitled`` for a new
    scene).  Refused when nothing plain is left: '.' or '..' would put acme-sim's
    ``--force`` on frames/edit/ itself or on the start folder's own frames/."""
    if file is None:
        return "untitled"
    if not isinstance(file, str) or "\0" in file or "\\" in file:
        raise Refused(400, "'file' must be the scene file's name (a run's name is its stem)")
    stem = re.sub(r"[^A-Za-z0-9_.\-]", "_", os.path.splitext(os.path.basename(file))[0])
    if not RUN_NAME_RE.match(stem):
        raise Refused(400, f"refused: '{file}' gives no plain run name (a file stem of letters, digits, _ - ., "
                      "not '.' or '..'); save the scene under a name first")
    return stem


class Editor:
    """The server's side of the page: files, versions, edits, lattices, checks, runs."""

    def __init__(self, root, scene_path=None):
        self.root = os.path.realpath(root)
        self.scene_path = os.path.realpath(scene_path) if scene_path else None
        self.scene_file = None
        if scene_path:
            inside = os.path.commonpath([self.scene_path, self.root]) == self.root
            self.scene_file = os.path.relpath(self.scene_path, self.root) if inside else os.path.abspath(scene_path)
        self.created = set()
        self.lock = threading.Lock()
        self.cache = GridCache()
        self.resolutions = Flights(16)
        self.watchdog = Watchdog()
        self.time_limit = TIME_LIMIT
        self.runner = Runner(self.root)

    def call(self, route, arg):
        """The answer to one request: ``route`` (a method's name) with its query or
        body, under the time limit when it is one of ``LIMITED``.  A page's
        checks, and its lattice of each object, are channels (``limits``): a newer
        text asked on one supersedes the request still running there."""
        method = getattr(self, route)
        what = LIMITED.get(route)
        if what is None:
            return method(arg)
        channel = key = None
        page, name, text = arg.get("page"), arg.get("name"), arg.get("text")
        if route in ("check", "lattice") and isinstance(page, str) and page and isinstance(text, str):
            channel = (page[:64], route, name if route == "lattice" and isinstance(name, str) else None)
            key = hashlib.sha256(text.encode("utf-8", "replace")).digest()
        try:
            return self.watchdog.run(self.time_limit, lambda: method(arg), channel, key)
        except TimeUp:
            raise Refused(503, f"{what} took longer than {self.time_limit:g} s and was stopped (the editor's time "
                          "limit for a request): give the large objects cells N, or see acme-sim SCENE --plan") \
                from None
        except Superseded:
            raise Refused(409, f"{what}: superseded by a newer request from the page", superseded=True) from None

    # -- files ---------------------------------------------------------------------
    def resolve(self, rel):
        """The full path of a file the page names (relative to the start
        folder): refused when absolute, with '..', outside the folder
        (symbolic links followed) or not a .dat file."""
        if rel is None or rel == self.scene_file:
            if self.scene_path is None:
                raise Refused(400, "no scene file yet: save it under a new name")
            return self.scene_path
        if not isinstance(rel, str) or not rel or "\0" in rel or "\\" in rel:
            raise Refused(400, "'file' must be a path relative to the start folder")
        if os.path.isabs(rel) or rel.startswith("~"):
            raise Refused(403, f"refused: '{rel}' is an absolute path; files are named relative to the start folder")
        if ".." in rel.split("/"):
            raise Refused(403, f"refused: '{rel}' has '..'; only files under the start folder are read")
        full = os.path.realpath(os.path.join(self.root, rel))
        if os.path.commonpath([full, self.root]) != self.root:
            raise Refused(403, f"refused: '{rel}' leads outside the start folder")
        if not full.endswith(".dat"):
            raise Refused(403, f"refused: '{rel}' is not a .dat scene file")
        return full

    def display(self, full):
        if full == self.scene_path:
            return self.scene_file
        return os.path.relpath(full, self.root)

    def writable(self, full):
        return full == self.scene_path or full in self.created

    def files(self, query):
        found = []
        for here, dirs, names in os.walk(self.root):
            depth = os.path.relpath(here, self.root).count(os.sep)
            dirs[:] = sorted(d for d in dirs if not d.startswith(".") and d not in SKIP_DIRS and depth < 3)
            found += [os.path.relpath(os.path.join(here, n), self.root) for n in sorted(names) if n.endswith(".dat")]
            if len(found) >= MAX_FILES:
                break
        if self.scene_file and self.scene_file not in found:
            found.insert(0, self.scene_file)
        return {"files": found[:MAX_FILES], "scene": self.scene_file}

    def _page(self, file, text, version, writable):
        out = {"file": file, "version": version, "writable": writable, "text": text}
        try:
            out.update(self._scene_of(text, file))
        except Refused as exc:
            out["error"], out["line"] = exc.message, exc.extra.get("line")
        return out

    def _scene_of(self, text, file):
        scene = parse(text, file or "<new scene>")
        return {"scene": scene_json(scene, SceneText(text))}

    def load(self, query):
        if self.scene_path is None and not query.get("file"):
            return self._page(None, templates.new_scene(2), None, False)
        full = self.resolve(query.get("file"))
        data = _read(full)
        if data is None and full != self.scene_path:
            raise Refused(404, f"no file {query.get('file')}")
        try:
            text = templates.new_scene(2) if data is None else data.decode("utf-8")
        except UnicodeDecodeError:
            raise Refused(422, f"{self.display(full)}: scene file is not UTF-8 text") from None
        return self._page(self.display(full), text, version_of(data), self.writable(full))

    def new(self, query):
        dim = query.get("dim", "2")
        if dim not in ("2", "3"):
            raise Refused(400, "'dim' must be 2 or 3")
        return self._page(None, templates.new_scene(int(dim)), None, False)

    # -- what the page asks about its text -------------------------------------------
    def edit(self, body):
        text, file = string(body, "text"), self._file_label(body)
        new, scene, selected = edits.apply_edit(text, file, body)
        return {"text": new, "scene": scene_json(scene, SceneText(new)), "selected": selected}

    def _file_label(self, body):
        file = body.get("file")
        return file if isinstance(file, str) and file else "<new scene>"

    def template(self, body):
        scene = parse(string(body, "text"), self._file_label(body))
        return {"block": edits.new_block(scene, string(body, "kind"))}

    def resolved(self, text, label):
        """(the scene of ``text``, the resolution's warnings), every ``cells auto``
        resolved as acme-sim resolves it (``resolution.resolve``), so the lattice and
        the checks are the run's: once for all requests that ask with the same
        ``resolution_key``.  ResolutionFailed (422) when it cannot be resolved."""
        scene = parse(text, label)
        if not any(o.auto for o in scene.objects):
            return scene, []
        cutter = RunSettings.from_scene(scene).methods["cutter"]        # acme-sim's, with no flags
        value = self.resolutions.get(resolution_key(scene, cutter), lambda: _resolve(scene, cutter))
        if isinstance(value, ResolutionFailed):
            raise ResolutionFailed(value.status, value.message, **value.extra)
        cells, warnings = value
        for spec, n in zip(scene.objects, cells):
            spec.cells = n
        return scene, warnings

    def lattice(self, body):
        scene, _ = self.resolved(string(body, "text"), self._file_label(body))
        name = string(body, "name")
        spec = next((o for o in scene.objects if o.name == name), None)
        if spec is None:
            raise Refused(404, f"no object '{name}' in the scene")
        estimate = creation.estimate_particles(spec, "thesis")
        if estimate > start_checks.PARTICLE_LIMIT:
            raise Refused(422, f"object '{name}': its grid holds up to {estimate:,} nodes, too many to draw "
                          f"(more than {start_checks.PARTICLE_LIMIT:,})")
        grid = self.cache.grid(spec, scene.methods()["cutter"])
        if isinstance(grid, Exception):
            raise Refused(422, f"object '{name}': {grid}")
        return dict(lattice_json(spec, grid), cutter=scene.methods()["cutter"])

    def check(self, body):
        try:
            scene, warnings = self.resolved(string(body, "text"), self._file_label(body))
        except ResolutionFailed as exc:
            line = exc.extra.get("line")
            return {"problems": [dict(kind="resolution", objects=[], message=exc.message, line=line, points=[])],
                    "warnings": []}
        return {"problems": start_checks.start_checks(scene, self.cache), "warnings": warnings}

    # -- saving ----------------------------------------------------------------------
    def save(self, body):
        text = string(body, "text")
        name = string(body, "name", required=False)
        data = text.encode("utf-8")
        with self.lock:
            if name:
                full = self._create(name.strip(), text, data)
            else:
                full = self.resolve(string(body, "file"))
                if not self.writable(full):
                    raise Refused(403, f"{self.display(full)} is read-only here (acme-edit writes only the scene "
                                  "it was given and new files): save it under a new name")
                parse(text, self.display(full))
                current = version_of(_read(full))
                if current != body.get("base"):
                    raise Refused(409, f"{self.display(full)} has changed since this page loaded it (saved from "
                                  "another tab or program): reload it to see that version, or save yours under a "
                                  "new name", version=current)
                try:
                    write_new(full, data)
                except OSError as exc:
                    raise Refused(500, f"cannot write {self.display(full)}: {exc.strerror or type(exc).__name__}") \
                        from None
        return {"file": self.display(full), "version": version_of(data), "writable": True}

    def _create(self, name, text, data):
        if not NEW_NAME_RE.match(name) or ".." in name:
            raise Refused(403, f"refused: '{name}' is not a new file name here (NAME.dat in the start folder: "
                          "letters, digits, _ - ., no '/' or '..')")
        full = os.path.join(self.root, name)
        parse(text, name)
        try:
            fd = os.open(full, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        except FileExistsError:
            raise Refused(409, f"{name} exists already: choose another name") from None
        except OSError as exc:
            raise Refused(500, f"cannot create {name}: {exc.strerror or type(exc).__name__}") from None
        try:
            with os.fdopen(fd, "wb") as handle:
                handle.write(data)
        except OSError as exc:
            os.unlink(full)
            raise Refused(500, f"cannot write {name}: {exc.strerror or type(exc).__name__}") from None
        self.created.add(full)
        return full

    # -- runs --------------------------------------------------------------------------
    def run(self, body):
        text = string(body, "text")
        scene = parse(text, self._file_label(body))
        frames = RunSettings.from_scene(scene).frames                   # the run's: acme-sim with no flags
        return self.runner.start(text, run_name(body.get("file")), frames, "xy" if scene.dim == 2 else "iso")

    def run_status(self, query):
        return self.runner.status()

    def run_stop(self, body):
        return self.runner.stop()
