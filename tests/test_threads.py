"""How many threads the compiled kernels use (``compiled.passes.ThreadChoice``,
``compiled.free_cores``): a given count is kept; otherwise the run starts on
the cores other work leaves free and follows the machine as it gets busy or
quiet, keeping whichever count works the most springs a second."""

import pytest

from acme_classic.engines.vector import compiled

pytestmark = pytest.mark.skipif(not compiled.AVAILABLE, reason="the compiled kernels need numba")


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def run(choice, clock, seconds_on, passes, work=1000):
    """``passes`` spring passes, each taking ``seconds_on(threads)``; the counts used."""
    used = []
    for _ in range(passes):
        n = choice.now()
        dt = seconds_on(n)
        clock.t += dt
        choice.done(n, work, dt)
        used.append(n)
    return used


def test_a_given_count_is_kept_whatever_the_timings():
    from acme_classic.engines.vector.compiled.passes import ThreadChoice
    clock = Clock()
    choice = ThreadChoice(fixed=2, most=2, clock=clock)
    used = run(choice, clock, lambda n: 1.0 if n == 2 else 0.1, 40)
    assert set(used) == {2} and choice.usual == 2


def test_a_busy_machine_moves_the_run_to_one_thread_and_a_quiet_one_back():
    from acme_classic.engines.vector.compiled.passes import ThreadChoice
    clock = Clock()
    choice = ThreadChoice(start=2, most=2, clock=clock)
    quiet = lambda n: 0.010 / n                       # two threads twice as fast
    busy = lambda n: 0.010 if n == 1 else 0.030       # a descheduled thread holds up the other
    first = run(choice, clock, quiet, 600)
    assert first[0] == 2 and choice.best == 2
    run(choice, clock, busy, 1200)
    assert choice.best == 1
    late = run(choice, clock, busy, 200)
    assert late.count(1) > 0.9 * len(late)            # probes aside, one thread
    run(choice, clock, quiet, 2000)
    assert choice.best == 2


def test_free_cores_leave_out_what_other_work_keeps_busy(monkeypatch):
    from acme_classic.engines.vector.compiled import machine
    monkeypatch.setattr(machine, "cores", lambda: 2)
    monkeypatch.setattr(machine, "busy_elsewhere", lambda: 0)
    assert machine.free_cores() == 2
    monkeypatch.setattr(machine, "busy_elsewhere", lambda: 1)
    assert machine.free_cores() == 1
    monkeypatch.setattr(machine, "busy_elsewhere", lambda: 5)
    assert machine.free_cores() == 1
