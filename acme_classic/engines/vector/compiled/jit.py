"""numba's decorators as the kernels use them, and the laws of ``laws``
compiled: the very functions the linked engine calls, not a copy of their
arithmetic (``tests/test_laws.py`` holds the scalar, array and compiled
forms equal bit for bit).

Every kernel is cached on disk (``cache=True``: beside these modules, or in
numba's user cache where that is not writable), so only the first run
compiles.  ``error_model="numpy"``: a division by zero gives inf or nan, as
in numpy, instead of raising (the laws never divide by zero; the spring
length is guarded by ``TINY_DIST``).  ``nogil``: a kernel lets go of the
interpreter while it runs, so the frame writer's thread formats and writes
the last frame meanwhile.
"""

import numba
from numba import njit, prange  # noqa: F401  (prange: the kernels' parallel loops)

from .... import laws

jit = njit(cache=True, error_model="numpy", nogil=True)
inline = njit(cache=True, error_model="numpy", inline="always", nogil=True)
parallel = njit(cache=True, error_model="numpy", parallel=True, nogil=True)
# Reductions, vectorised: a call of their own (an inlined function takes its caller's strict flags).
summed = njit(cache=True, error_model="numpy", nogil=True, fastmath={"reassoc", "nsz"})     # sums in any order
extremes = njit(cache=True, error_model="numpy", nogil=True, fastmath={"nnan", "nsz"})      # min / max (no NaN)

hysteretic_step = inline(laws.hysteretic_step)
tension_thesis = inline(laws.tension_thesis)
breaks = inline(laws.breaks)
dents = inline(laws.dents)
dented = inline(laws.dented)

TINY_DIST = 1e-200        # stands in for d = 0 in T/d (then d's components are 0 and so is f)


def set_threads(n):
    """Use ``n`` threads (at most the cores numba started with); returns the number used."""
    n = max(1, min(int(n), numba.config.NUMBA_NUM_THREADS))
    numba.set_num_threads(n)
    return n


def one_at_a_time():
    """A context in which a parallel loop's iterations are dealt one at a
    time to whichever thread is free (for loops of a few hundred heavy
    iterations, such as the spring pass's slabs; never around a kernel whose
    array expressions numba parallelises element by element)."""
    return numba.parallel_chunksize(1)
