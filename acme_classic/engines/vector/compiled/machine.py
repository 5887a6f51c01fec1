"""What this machine leaves the compiled kernels: the cores this process
may use, and how many other work keeps busy now (the default number of
threads; ``passes.ThreadChoice`` follows the machine as the run goes).
Nothing here imports numba."""

import os


def cores():
    """The cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def busy_elsewhere():
    """How many cores other work keeps busy now: the tasks running or ready
    to run besides this one (``/proc/loadavg``'s running count, at this
    instant), or the 1-minute load average, whichever is more; 0 where the
    system says neither."""
    now = 0
    try:
        with open("/proc/loadavg") as handle:
            now = max(0, int(handle.read().split()[3].split("/")[0]) - 1)
    except (OSError, ValueError, IndexError):
        pass
    try:
        load = os.getloadavg()[0]
    except (AttributeError, OSError):
        load = 0.0
    return max(now, int(load + 0.5))


def free_cores():
    """The cores this process may use that other work leaves free (at least 1):
    the compiled path's default number of threads (``passes.CompiledPass``
    then tries the other counts as the run goes, and keeps the fastest)."""
    return max(1, cores() - busy_elsewhere())
