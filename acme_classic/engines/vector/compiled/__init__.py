"""The numpy engine's hot loops compiled by numba and run on every core
(the optional extra ``fast``: ``pip install -e '.[fast]'``).

"The ACME system is highly parallel in nature.  The task of updating a
single particle is a completely independent event.  The acceleration of
every particle could be found simultaneously.  Updating the positions and
velocities could be done immediately afterwards, also simultaneously."
(thesis, ch. 7)

The numpy engine has two paths over the same arrays (``layout``): its numpy
passes, and these kernels:

    jit.py      the laws of ``laws`` compiled (the same functions the linked
                engine calls), and the decorators
    springs.py  the spring pass (5.7)-(5.8) with its dent and fracture checks,
                in slabs of two colours on every core
    motion.py   the accelerations' start (gravity), the update (5.5)-(5.6),
                the kick and the motion the timestep needs (ch. 4)
    field.py    the smoothed bumpers' pair search (the candidates in the
                other bodies' boxes, the cells within two spacings)
    passes.py   the engine's side: what each lattice's loops need, made once

Which path runs (``choose``): the compiled one where numba is importable
and the scene has at least ``SMALL`` particles, the numpy one otherwise;
``--kernels`` forces either.  Below ``SMALL`` particles loading numba costs
more than the kernels save (measured: docs/performance.md).  numba
is imported only when the compiled path is chosen, so a run on the numpy
path or on the linked engine never pays for it.
"""

import importlib.util
import os

from .machine import busy_elsewhere, cores, free_cores  # noqa: F401  (what a run may use)

SMALL = 4000              # particles: below, the default path is numpy (loading numba costs more than it saves)


def _findable():
    if os.environ.get("ACME_KERNELS", "") == "numpy":      # CI's second pass: the numpy path alone
        return False
    return importlib.util.find_spec("numba") is not None


AVAILABLE = _findable()


def choose(kernels, precision, particles=None):
    """The path the numpy engine takes: ``kernels`` if given ('compiled'
    needs numba and double precision: ValueError otherwise), else
    'compiled' where numba is importable, the spring pass is double and the
    scene has at least ``SMALL`` particles (``particles`` None: not known
    yet, taken as large), else 'numpy'."""
    if kernels not in (None, "compiled", "numpy"):
        raise ValueError(f"unknown kernels '{kernels}' (compiled or numpy)")
    if kernels == "compiled" and not AVAILABLE:
        raise ValueError("--kernels compiled needs numba: pip install -e '.[fast]'")
    if kernels == "compiled" and precision != "double":
        raise ValueError("--kernels compiled works in double precision (--precision single is the numpy path's)")
    if kernels == "compiled" and particles is not None and _broken():
        raise ValueError(f"--kernels compiled: numba is installed but does not import ({_broken()})")
    if kernels is not None:
        return kernels
    small = particles is not None and particles < SMALL
    if not AVAILABLE or precision != "double" or small:
        return "numpy"
    return "numpy" if particles is not None and _broken() else "compiled"


_IMPORT = []


def _broken():
    """Why numba does not import here (None: it does); tried once, when a run is about to use it."""
    if not _IMPORT:
        try:
            import numba  # noqa: F401
            _IMPORT.append(None)
        except Exception as exc:      # an install numba cannot run on (say, a numpy it does not support)
            _IMPORT.append(f"{type(exc).__name__}: {exc}")
    return _IMPORT[0]


def load():
    """The compiled side (imports numba): ``passes.CompiledPass``."""
    from . import passes
    return passes
