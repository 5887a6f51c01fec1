"""Where acme_classic may write: one home for "may this path be written?",
asked by every command and by ``Simulation.run`` (docs/FORMATS.md, "What
the commands write").

Three rules, so that nothing a user has is lost:

* **A file is written whole, and never replaces what the path is.**
  ``atomic`` writes to a temporary ``.NAME.tmp`` beside the file and renames
  it onto the path.  A symlink is followed: the temporary goes beside its
  final target and is renamed onto that, so the link stays a link.  A FIFO,
  a device, a socket or a folder at the path is refused (``OutputError``):
  renaming would replace the node with a regular file, and writing through
  a FIFO nobody reads would hang.  The temporary is made new (``O_EXCL``),
  never through a symlink, never blocking.
* **A run's own files are the run's.**  An ACME run folder (``is_run``) is a
  folder holding ``checkpoint.npz`` or a frame file whose first line is the
  frame header: one of its frame files (any ``frameNNNN.txt``),
  ``stats.csv``, ``pieces.csv``, ``checkpoint.npz``, ``run.json`` or their temporaries is
  never the output of another command (``check_output``), however the path
  is spelt (relative, absolute, through ``..`` or a symlink).
* **A run writes into an empty folder or over its own run.**
  ``run_folder_refusal`` is acme-sim's and ``Simulation.run``'s rule: a
  folder that does not exist is made; an empty one is used (hidden files,
  names starting with ``.``, subfolders, such as the editor's ``frames/edit``,
  and the scene file being run do not count);
  one holding a run is refused unless ``force``, which removes only the
  files ACME wrote (``ours``: a file counts as ACME's when its name is one
  ACME gives and its first bytes are what ACME writes there); any other
  non-empty folder is refused, ``force`` or not.  ``resume_refusal`` refuses
  to go on with a run whose stored frames are missing, or whose folder holds
  a run file ACME did not write (going on would write through it).

Glossary: *run file*, a file a run writes (frames, ``stats.csv``,
``pieces.csv``, ``checkpoint.npz``, ``run.json``: what the run was made
with, ``runinfo``); *ACME file*, a run file or what
acme-animate writes beside the frames (``animation.gif``,
``frameNNNN.png``); *temporary*, ``.NAME.tmp`` of any of them.
"""

import contextlib
import os
import re
import stat

FRAME_MAGIC = "ACME-FRAME 1"
FRAME_RE = re.compile(r"^frame(\d{4,})\.txt$")
PNG_RE = re.compile(r"^frame\d{4,}\.png$")
STATS_NAME = "stats.csv"
PIECES_NAME = "pieces.csv"
CHECKPOINT_NAME = "checkpoint.npz"    # the run's state at its last frame (``checkpoint``)
RUN_NAME = "run.json"                 # what the run was made with and where (``runinfo``)
RUN_MAGIC = '{\n "acme_run": '         # how run.json starts (``runinfo.write``)
GIF_NAME = "animation.gif"

# What each kind of ACME file starts with (a CSV: its header's first columns).
SIGNATURES = {"frame": FRAME_MAGIC.encode(), "stats": b"frame,step,time,", "pieces": b"piece,parent,",
              "checkpoint": b"PK\x03\x04", "gif": b"GIF8", "png": b"\x89PNG\r\n\x1a\n", "run": RUN_MAGIC.encode()}
RUN_KINDS = ("frame", "stats", "pieces", "checkpoint", "run")


class OutputError(Exception):
    """An output that cannot or must not be written: one line, exit 2."""


# -- names and contents ---------------------------------------------------------------

def kind_of(name):
    """The kind of ACME file ``name`` names (``SIGNATURES``' keys,
    ``"temporary"`` for the temporary of one), or None."""
    if FRAME_RE.match(name):
        return "frame"
    if PNG_RE.match(name):
        return "png"
    known = {STATS_NAME: "stats", PIECES_NAME: "pieces", CHECKPOINT_NAME: "checkpoint", GIF_NAME: "gif",
             RUN_NAME: "run"}
    if name in known:
        return known[name]
    if name.startswith(".") and name.endswith(".tmp") and kind_of(name[1:-4]) not in (None, "temporary"):
        return "temporary"
    return None


def is_run_name(name):
    """Whether ``name`` is one a run writes (a run file or its temporary)."""
    kind = kind_of(name)
    return kind in RUN_KINDS or (kind == "temporary" and kind_of(name[1:-4]) in RUN_KINDS)


def written_by_acme(path, kind=None):
    """Whether the regular file ``path`` starts as ACME writes a file of its
    name's kind (a temporary: by its name alone)."""
    kind = kind or kind_of(os.path.basename(path))
    if kind is None:
        return False
    try:
        if not stat.S_ISREG(os.lstat(path).st_mode):
            return False
        if kind == "temporary":
            return True
        want = SIGNATURES[kind]
        with open(path, "rb") as handle:
            return handle.read(len(want)) == want
    except OSError:
        return False


def is_run(folder):
    """Whether ``folder`` holds an ACME run: its checkpoint, or a frame file
    that starts with the frame header (a stray ``stats.csv`` is not one)."""
    try:
        names = os.listdir(folder)
    except OSError:
        return False
    return any(kind_of(n) in ("frame", "checkpoint") and written_by_acme(os.path.join(folder, n)) for n in names)


# -- the node at a path -----------------------------------------------------------------

def _describe(mode):
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def real_target(path):
    """The path a write to ``path`` lands on: ``path``, or through symlinks
    their final target.  Raises OutputError when that is not a regular file
    (or nothing yet)."""
    real = os.path.realpath(path)
    try:
        mode = os.stat(real).st_mode
    except FileNotFoundError:
        return real
    except OSError as exc:
        raise OutputError(f"cannot write {path}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(mode):
        via = f" ({path} leads there)" if real != os.path.abspath(path) else ""
        raise OutputError(f"cannot write {real}{via}: it is {_describe(mode)}, not a file; acme_classic writes "
                          f"only regular files, and never replaces another kind of node")
    return real


def _open_temporary(tmp, mode, encoding):
    """Open the temporary ``tmp`` for writing: a stale one (a killed write's)
    is replaced if it is a file or a symlink, anything else refused; made
    new (``O_EXCL``: a regular file of ours), never following a symlink,
    never blocking."""
    with contextlib.suppress(FileNotFoundError):
        old = os.lstat(tmp).st_mode
        if not (stat.S_ISREG(old) or stat.S_ISLNK(old)):
            raise OutputError(f"cannot write {tmp}: it is {_describe(old)}, where acme_classic puts its temporary "
                              f"file: remove it")
        os.unlink(tmp)

    def opener(name, flags):
        return os.open(name, flags | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_EXCL, 0o666)
    handle = open(tmp, mode, encoding=None if "b" in mode else encoding, opener=opener)
    return handle


@contextlib.contextmanager
def atomic(path, mode="w", encoding="ascii", fsync=False):
    """A file to write that appears at ``path`` whole, or not at all (a
    failed write leaves neither the file nor its temporary behind).  A
    symlink at ``path`` is followed and stays; a FIFO, device, socket or
    folder there is refused (OutputError) and stays as it is."""
    real = real_target(path)
    folder, name = os.path.split(real)
    tmp = os.path.join(folder, f".{name}.tmp")
    handle = _open_temporary(tmp, mode, encoding)
    try:
        with handle:
            yield handle
            if fsync:
                handle.flush()
                os.fsync(handle.fileno())
        real_target(real)                  # still a file (or nothing) at the moment of the rename
        os.replace(tmp, real)
    except BaseException:
        with contextlib.suppress(OSError):
            os.remove(tmp)
        raise


# -- what the frame tools may write ------------------------------------------------------

def check_output(path, inputs=()):
    """Refuse (OutputError) an output ``path`` of acme-animate or acme-export
    that is, or leads through symlinks to, a run file of an ACME run folder
    (``is_run``) or of one of the ``inputs`` folders; or a FIFO, device or
    folder.  Returns the path the write lands on."""
    real = real_target(path)
    folder, name = os.path.split(real)
    if is_run_name(name):
        ins = {os.path.realpath(f) for f in inputs}
        if folder in ins or is_run(folder):
            via = f" ({path} leads there)" if os.path.abspath(path) != real else ""
            raise OutputError(f"refusing to write {real}{via}: it is one of the run's own files in {folder} "
                              f"(frames, stats.csv, pieces.csv, checkpoint.npz, run.json): choose another output "
                              f"name")
    return real


# -- what a run may write into ----------------------------------------------------------

def _survey(folder, keep):
    """(ours, others) in ``folder``: ACME's files, and everything else that
    counts (not hidden, not a subfolder unless it has a run file's name, not
    one of ``keep``)."""
    keep = {os.path.realpath(k) for k in keep if k}
    ours, others = [], []
    for name in sorted(os.listdir(folder)):
        path = os.path.join(folder, name)
        if os.path.realpath(path) in keep:
            continue
        if written_by_acme(path):
            ours.append(path)
        elif not name.startswith(".") and (is_run_name(name) or not os.path.isdir(path)):
            others.append(path)
    return ours, others


def run_folder_refusal(folder, force, keep=()):
    """Why a new run must not write into ``folder`` (a sentence), or None;
    with ``force`` and a run there, also the ACME files to remove (see the
    module docstring).  ``keep``: paths that do not count (the scene file).
    Reads only: ``prepare_run_folder`` acts on the answer."""
    refusal, _ = _plan(folder, force, keep)
    return refusal


def _plan(folder, force, keep):
    if not os.path.lexists(folder):
        return None, []
    if not os.path.isdir(folder):
        what = _describe(os.stat(folder).st_mode) if os.path.exists(folder) else "a broken symlink"
        return f"cannot write frames to {folder}: it is {what}, not a folder", []
    try:
        ours, others = _survey(folder, keep)
    except OSError as exc:
        return f"cannot read the folder {folder}: {exc.strerror or exc}", []
    run = [p for p in ours if kind_of(os.path.basename(p)) in ("frame", "checkpoint")]
    if not run:
        counted = others + [p for p in ours if kind_of(os.path.basename(p)) != "temporary"]
        if counted:
            names = ", ".join(os.path.basename(p) for p in counted[:3]) + (", …" if len(counted) > 3 else "")
            return (f"{folder} is not empty and is not an ACME run (it holds {names}; no frame files, no "
                    f"checkpoint): write the frames into a new or empty folder"), []
        return None, ours
    frames = [p for p in ours if kind_of(os.path.basename(p)) == "frame"]
    if not force:
        return (f"{folder} already holds {len(frames)} frame file(s) of an ACME run; use --force to replace "
                f"them, --resume to go on with them, or -o to choose another folder"), []
    clash = [p for p in others if is_run_name(os.path.basename(p))]
    if clash:
        return (f"{clash[0]} has the name of a run's file, but ACME did not write it (it does not start as one "
                f"does): move it away, --force removes only what ACME wrote"), []
    if ours and not os.access(folder, os.W_OK | os.X_OK):
        return f"cannot replace the frames in {folder}: {os.strerror(13)} (the folder is not writable)", []
    return None, ours


def prepare_run_folder(folder, force=False, keep=()):
    """Make ``folder`` ready for a new run, or raise OutputError saying why
    not: made if missing; with ``force`` the old run's ACME files removed
    (nothing is removed unless the folder passes)."""
    refusal, remove = _plan(folder, force, keep)
    if refusal:
        raise OutputError(refusal)
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create the folder {folder}: {exc.strerror or exc} (nothing was written)") from None
    for path in remove:
        try:
            os.remove(path)
        except OSError as exc:
            raise OutputError(f"cannot remove {path}: {exc.strerror or exc}") from None


def resume_refusal(folder, names):
    """Why the run in ``folder`` cannot go on from its checkpoint, whose
    frames are ``names`` (frame 0 to the checkpoint's), or None: a frame
    file of those missing, or any run file there that ACME did not write (a
    user's file, a symlink), which going on would write through or leave
    standing as a frame."""
    missing = [n for n in names if not os.path.lexists(os.path.join(folder, n))]
    try:
        present = sorted(os.listdir(folder))
    except OSError as exc:
        return f"cannot read the folder {folder}: {exc.strerror or exc}"
    foreign = [n for n in present if is_run_name(n) and kind_of(n) != "temporary"
               and not written_by_acme(os.path.join(folder, n))]
    if not missing and not foreign:
        return None

    def listed(found, one, many):
        shown = ", ".join(found[:4]) + (f" and {len(found) - 4} more" if len(found) > 4 else "")
        return f"{shown} {one if len(found) == 1 else many}"
    what = "; ".join(filter(None, [listed(missing, "is missing", "are missing") if missing else "",
                                   listed(foreign, "was not written by ACME", "were not written by ACME")
                                   if foreign else ""]))
    return (f"cannot resume the run in {folder}: {what} (its checkpoint is of {names[-1]}, and needs every frame "
            f"up to it, ACME's own); run the scene again with --force")
