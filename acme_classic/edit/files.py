"""How the editor writes a file: whole or not at all, and only where it means to.

``write_new(path, data)`` writes ``data`` under a temporary name beside
``path`` and renames it over ``path``: a scene on disk is always a whole
file, the old one or the new.  The temporary name is random and opened with
``O_CREAT | O_EXCL | O_NOFOLLOW``, so a file or a symbolic link planted at a
name the editor would use (another user's, in a shared folder) is never
followed: the open fails on it or it is simply not the name chosen.  The new
file keeps the mode of the one it replaces (0644 less the umask for a new one).
"""

import os
import secrets

NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)


def write_new(path, data):
    """Write ``data`` (bytes) to ``path`` through a fresh temporary file beside it."""
    folder, base = os.path.split(path)
    try:
        mode = os.stat(path).st_mode & 0o7777
    except FileNotFoundError:
        mode = None
    for _ in range(8):
        tmp = os.path.join(folder, f".{base}.{secrets.token_hex(6)}.acme-edit.tmp")
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | NOFOLLOW, 0o644)
            break
        except FileExistsError:
            continue
    else:
        raise FileExistsError(f"no free temporary name beside {base}")
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            if mode is not None:
                os.fchmod(handle.fileno(), mode)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
