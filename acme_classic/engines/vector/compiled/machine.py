"""What this machine leaves the compiled kernels: the cores this process
may use, and how many other work keeps busy now (the default number of
threads; ``passes.ThreadChoice`` follows the machine as the run goes).
Nothing here imports numba."""

import os
import time


def cores():
    """The cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def busy_elsewhere(samples=5, apart=0.002):
    """How many cores other work keeps busy now: the tasks running or ready
    to run besides this one (``/proc/loadavg``'s running count), the least
    of ``samples`` looks ``apart`` seconds apart (one look catches a
    process that only woke for a moment).  Where the system has no such
    count, the 1-minute load average; 0 where it says neither.  Not the load
    average where the count is there: it lags a minute behind, and a run
    started just after another ended would take one core for two."""
    counts = []
    for i in range(samples):
        try:
            with open("/proc/loadavg") as handle:
                counts.append(max(0, int(handle.read().split()[3].split("/")[0]) - 1))
        except (OSError, ValueError, IndexError):
            break
        if i + 1 < samples:
            time.sleep(apart)
    if counts:
        return min(counts)
    try:
        return int(os.getloadavg()[0] + 0.5)
    except (AttributeError, OSError):
        return 0


def free_cores():
    """The cores this process may use that other work leaves free (at least 1):
    the compiled path's default number of threads (``passes.CompiledPass``
    then tries the other counts as the run goes, and keeps the fastest)."""
    return max(1, cores() - busy_elsewhere())
