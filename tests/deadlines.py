"""``deadline(seconds)``: a block that must end in time, for the costs that once grew
without a word (a scene that took minutes fails here in seconds, not after minutes)."""

import contextlib
import signal


class Overdue(AssertionError):
    pass


@contextlib.contextmanager
def deadline(seconds, what="the block"):
    def overdue(signum, frame):
        raise Overdue(f"{what} took more than {seconds} s")
    previous = signal.signal(signal.SIGALRM, overdue)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
