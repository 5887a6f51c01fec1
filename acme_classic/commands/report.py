"""What a command tells the user on stderr: the one progress line every
command shows (``Progress``: acme-sim's frames, acme-animate's and
acme-export's, acme-sweep's runs) and the file an error names (``final_name``).
"""

import math
import os
import sys
import time


class Progress:
    """The progress line on stderr: ``prog: done/total what  detail  rate
    left``, rewritten in place on a terminal, a line every ``every`` seconds
    (and at the end) otherwise.  The rate counts from ``begin``, or from the
    first ``update``."""

    def __init__(self, prog, total, what="frames", stream=None, every=5.0):
        self.prog, self.total, self.what = prog, total, what
        self.stream = stream or sys.stderr
        self.start = self.last = time.monotonic()
        self.first = None
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.every = 0.2 if self.tty else every

    def begin(self, done=0):
        """Count the rate from now, ``done`` already done (nothing is written)."""
        self.first, self.start = done, time.monotonic()

    def update(self, done, detail=""):
        now = time.monotonic()
        if self.first is None:
            self.first, self.start = done, now
        final = done >= self.total
        if not final and now - self.last < self.every:
            return
        self.last = now
        elapsed = now - self.start
        rate = (done - self.first) / elapsed if elapsed > 0 and done > self.first else 0.0
        left = (self.total - done) / rate if rate > 0 else math.nan
        text = (f"{self.prog}: {self.what[:-1]} {done}/{self.total}  {detail + '  ' if detail else ''}"
                f"{rate:.3g} {self.what}/s  " + (f"{left:.0f} s left" if math.isfinite(left) else "-- s left"))
        self.stream.write("\r" + text.ljust(100) + ("\n" if final else "") if self.tty else text + "\n")
        self.stream.flush()

    def interrupt(self):
        """Before a warning or an error line: end the line being rewritten."""
        if self.tty:
            self.stream.write("\n")


def final_name(path):
    """The file a temporary ``.NAME.tmp`` (``frames.atomic``) stands for."""
    folder, name = os.path.split(path)
    if name.startswith(".") and name.endswith(".tmp"):
        return os.path.join(folder, name[1:-4])
    return path
