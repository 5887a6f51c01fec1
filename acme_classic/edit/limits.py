"""Time limits for the editor's requests, and work done once for all of them.

Every request that parses, resolves ``cells auto`` or cuts lattices runs
in a thread of its own under a deadline (``Watchdog.run``).  Past it the
request is answered 503 with what took too long and its work is stopped: a
runaway (a resolution that never ends) cannot keep a thread spinning,
taking the processor from every later request.

How a thread is stopped: Python has no way to kill a thread, so the
watchdog (one thread) raises ``TimeUp`` *in* the thread doing the request's work
(``PyThreadState_SetAsyncExc``, CPython's own mechanism for asynchronous
exceptions).  The exception arrives at the thread's next bytecode: a
Python loop ends within milliseconds, a long numpy call when it returns.
It is a ``BaseException``, so no ``except Exception`` in the work swallows
it, and it is raised again every ``KICK`` seconds until the work lets go
of its deadline.  Letting go (``disarm``) clears one that is on its way, so
it never lands in the answer.  Why not a worker process per request: it
would cost a fresh interpreter and numpy (a third of a second) for every
edit and lose the grids cut so far; why not a deadline the work checks
itself: the work is the package's own cutter and resolution, which know
nothing of requests.

A page sends its requests on channels (its checks, its lattice of one
object): a new request on a channel, for another text, supersedes the one
still running there (``Superseded`` is raised in it): the page wants only
the newest, and a drag that makes ten texts must not leave ten resolutions
sharing the processor.

``Flights`` is a cache whose every value is made once: a request that wants
a value another request is making waits for it instead of making it again
(three requests a text, the checks and each object's lattice, need one
resolution).  A value whose making was stopped is not kept: one superseded
is made again by the next request that wants it; one past its time limit
stops its waiters too (they would wait as long).
"""

import ctypes
import threading
import time
from collections import OrderedDict

KICK = 0.5                   # seconds between raises in a thread that has not stopped yet
WAIT_STEP = 0.05             # a waiting request wakes this often (an exception for it can then arrive)
GRACE = 1.0                  # seconds past a deadline the caller waits for the work to stop


class TimeLimit(BaseException):
    """Raised in a request's thread by the watchdog (never by the work itself)."""


class TimeUp(TimeLimit):
    """The request's time limit is over."""


class Superseded(TimeLimit):
    """A newer request on the same channel wants the thread's time."""


def _raise_in(thread_id, exc_type):
    """``exc_type`` raised in thread ``thread_id`` at its next bytecode (None: clear one on its way)."""
    try:
        set_async = ctypes.pythonapi.PyThreadState_SetAsyncExc
    except AttributeError:                   # not CPython: the answer still comes at the limit
        return
    set_async(ctypes.c_ulong(thread_id), None if exc_type is None else ctypes.py_object(exc_type))


class Deadline:
    """One request's deadline: its thread, when, its channel, and what has been raised in it."""

    def __init__(self, seconds, channel, key):
        self.thread_id = threading.get_ident()
        self.seconds = seconds
        self.when = time.monotonic() + seconds
        self.channel, self.key = channel, key
        self.cause = None                    # TimeUp or Superseded once decided
        self.fired = False
        self.next_kick = 0.0


class Watchdog:
    """The deadlines of the requests running now, and the thread that enforces them."""

    def __init__(self):
        self.cond = threading.Condition()
        self.active = set()
        self.channels = {}
        self.thread = None

    def arm(self, seconds, channel=None, key=None):
        """A deadline for the calling thread; on ``channel`` the request with another ``key`` is superseded."""
        deadline = Deadline(seconds, channel, key)
        with self.cond:
            if self.thread is None:
                self.thread = threading.Thread(target=self._loop, name="acme-edit watchdog", daemon=True)
                self.thread.start()
            if channel is not None:
                old = self.channels.get(channel)
                if old is not None and old.key != key and old.cause is None:
                    old.cause, old.next_kick = Superseded, 0.0
                self.channels[channel] = deadline
            self.active.add(deadline)
            self.cond.notify()
        return deadline

    def disarm(self, deadline):
        """The request is done with its deadline: nothing more is raised in its thread."""
        with self.cond:
            self.active.discard(deadline)
            if deadline.channel is not None and self.channels.get(deadline.channel) is deadline:
                del self.channels[deadline.channel]
            if deadline.fired:
                _raise_in(deadline.thread_id, None)
            self.cond.notify()

    def limit(self, seconds, channel=None, key=None):
        """``with watchdog.limit(s):`` the block runs under a deadline of ``s`` seconds."""
        return _Limit(self, seconds, channel, key)

    def run(self, seconds, work, channel=None, key=None):
        """``work()`` in a thread of its own under a deadline of ``seconds``: its
        value, or what it raised.  The caller is answered at the deadline even when
        the work is inside a long C call then (``TimeUp`` here ``GRACE`` seconds
        past it); the work itself stops when it next runs Python."""
        box, done = {}, threading.Event()

        def run_it():
            try:
                with self.limit(seconds, channel, key):
                    box["value"] = work()
            except BaseException as exc:
                box["error"] = exc
            finally:
                done.set()
        threading.Thread(target=run_it, name="acme-edit request", daemon=True).start()
        if not done.wait(seconds + GRACE):
            raise TimeUp
        if "error" in box:
            raise box["error"]
        return box["value"]

    def _loop(self):
        with self.cond:
            while True:
                now = time.monotonic()
                wake = None
                for d in list(self.active):
                    if d.cause is None and now >= d.when:
                        d.cause = TimeUp
                    if d.cause is None:
                        at = d.when
                    else:
                        if now >= d.next_kick:
                            _raise_in(d.thread_id, d.cause)
                            d.fired, d.next_kick = True, now + KICK
                        at = d.next_kick
                    wake = at if wake is None else min(wake, at)
                self.cond.wait(None if wake is None else max(0.001, wake - now))


class _Limit:
    def __init__(self, watchdog, seconds, channel, key):
        self.watchdog, self.args = watchdog, (seconds, channel, key)
        self.deadline = None

    def __enter__(self):
        self.deadline = self.watchdog.arm(*self.args)
        return self.deadline

    def __exit__(self, exc_type, exc, tb):
        self.watchdog.disarm(self.deadline)
        return False


class Flights:
    """The last ``size`` values by key, each made once (the module docstring)."""

    def __init__(self, size=64):
        self.size = size
        self.lock = threading.Lock()
        self.done = OrderedDict()
        self.making = {}

    def get(self, key, make):
        """The value for ``key``: kept, being made (then waited for), or made here by ``make()``."""
        while True:
            with self.lock:
                if key in self.done:
                    self.done.move_to_end(key)
                    return self.done[key]
                flight = self.making.get(key)
                mine = flight is None
                if mine:
                    flight = self.making[key] = _Flight()
            if mine:
                return self._make(key, flight, make)
            while not flight.event.wait(WAIT_STEP):
                pass
            if flight.error is None:
                return flight.value
            if not issubclass(flight.error, Superseded):      # stopped at its limit, or a bug: the same here
                raise flight.error
            # its maker was superseded: made again, by this request or another waiter

    def _make(self, key, flight, make):
        try:
            value = make()
        except BaseException as exc:
            with self.lock:
                del self.making[key]
            flight.error = type(exc) if isinstance(exc, TimeLimit) else exc
            flight.event.set()
            raise
        with self.lock:
            self.done[key] = value
            while len(self.done) > self.size:
                self.done.popitem(last=False)
            del self.making[key]
        flight.value = value
        flight.event.set()
        return value


class _Flight:
    def __init__(self):
        self.event = threading.Event()
        self.value = None
        self.error = None
