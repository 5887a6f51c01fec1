"""Chapter 5's laws, each written once: a scalar function for the linked engine
and the tracer, and beside it its array twin for the numpy engine (the heapq
pattern: ``tests/test_laws.py`` holds every pair to each other bit for bit).

Symbols (glossary in ``objects.py``): δ = d − l is a spring's displacement
from its rest length l at length d (for a bumper spring δ = d − d_t, for a
wall bumper δ = gap − d_t/2: compression only); T is its tension (T > 0
pulls the two ends together, T < 0 pushes them apart).

Tension laws

* ``damping thesis`` (5.9): T = k·δ with k = k_comp while δ < 0 and
  k = k_extn = k_comp/e² while δ > 0.  Conservative: a piecewise quadratic
  potential ½·k·δ², so it takes no energy out whatever e is.
* ``damping hysteretic`` (docs/methods.md, 'Damping'; Walton & Braun): while |δ| grows from 0
  the spring loads, T = k_comp·δ; from a turning point δ_m it unloads along
  T = k_comp·δ_m + k_extn·(δ − δ_m) until T = 0 at δ_0 = δ_m(1 − e²);
  between δ_0 and 0 it is slack; past 0 it loads afresh.  Reloading before
  it goes slack climbs the same unloading line back to δ_m.  The energy it
  would give back if it unloaded now is T²/(2·k_extn).  A particle pair
  bouncing on one such spring leaves with e times its approach speed.

Both laws serve internal springs (5.7), bumper springs (5.3) and wall
bumpers alike; (5.2) puts two objects' constants in series for a bumper.

Thresholds (checked as each spring's length is measured; fracture first)

* fracture: |d − l0| > fracture·l0, l0 the spring's length at creation;
* ``dents thesis``: |d − l| > dent·l, and then l becomes d.  A dented spring
  has no force left and its yield force k·dent·l shrinks with l, so a spring
  under sustained compression is crushed towards zero length;
* ``dents plastic`` (the default, elastic–perfectly plastic): |d − l| > dent·l0,
  and then l moves just far enough that |d − l| = dent·l0: the spring stays at
  its yield force k·dent·l0 while it flows.  A hysteretic spring re-rested so
  is at its yield point on its loading line, so its turning point becomes
  δ_m = d − l: unloading from there follows the unloading line, reloading
  climbs back to the yield point and flows on.  Deviation: the flow is bounded,
  l within (1 ± ``FLOW_LIMIT``)·l0, beyond which the spring is elastic again.
  A lattice of perfectly plastic central springs yields under pressure alone
  (a real metal keeps its bulk stiffness): where a contact confines it, every
  spring yields, nothing is stiff any more, and the region flows into zero
  volume (measured: a 24-cell ball with ``yield`` thrown at a plate crushed an
  axial spring to 2% of its length, exit 3).
"""

import math

import numpy as np


# -- (5.2) two bumper springs in series ----------------------------------------

def series(k_a, k_b):
    """(5.2) k_new = k_A·k_B / (k_A + k_B); numbers or arrays."""
    return k_a * k_b / (k_a + k_b)


# -- tension laws: scalar --------------------------------------------------------

def tension_thesis(delta, k_comp, k_extn):
    """(5.9): (T, energy) with k by the sign of the displacement."""
    k = k_comp if delta < 0.0 else k_extn
    return k * delta, 0.5 * k * delta * delta


def tension_hysteretic(delta, dm, k_comp, k_extn):
    """Loading/unloading rule: (T, new δ_m, energy it would give back).

    Written with the sign folded out, the form the array twin computes in
    ten passes: with s the sign of δ and a = |δ|, the turning point on this
    side is b = max(s·δ_m, a) (the δ of largest size since δ last changed
    sign, now included), and the spring sits on the unloading line through
    it, T = s·max(k_extn·a − (k_extn − k_comp)·b, 0) (T = 0 at
    δ_0 = δ_m(1 − e²): slack below).  Where it loads (fresh, past zero,
    beyond the last turning point) b = a and the line gives k_comp·δ, the
    loading line.  The new turning point is δ_m = s·b (so δ = 0 resets it)."""
    t, dm = hysteretic_step(delta, dm, k_comp, k_extn)
    return t, dm, hysteretic_energy(t * t, k_extn)


def hysteretic_step(delta, dm, k_comp, k_extn):
    """``tension_hysteretic``'s spring: (T, new δ_m).  Branch-free as written
    (the sign and both maxima are selects), so a compiled loop over springs
    runs it in vector registers (``engines/vector/compiled.py``)."""
    s = 1.0 if delta > 0.0 else (-1.0 if delta < 0.0 else 0.0)
    a = abs(delta)
    b = max(s * dm, a)
    t = s * max(k_extn * a - (k_extn - k_comp) * b, 0.0)
    return t, s * b


def hysteretic_energy(t2, k_extn):
    """What a hysteretic spring of tension T would give back if it unloaded
    now, from T² (or a sum of T² over springs of one constant): T²/(2·k_extn)."""
    return t2 / (2.0 * k_extn)


def tension(delta, dm, k_comp, k_extn, hysteretic):
    """Either law: (T, new δ_m, energy); the thesis law keeps δ_m as it is."""
    if hysteretic:
        return tension_hysteretic(delta, dm, k_comp, k_extn)
    t, energy = tension_thesis(delta, k_comp, k_extn)
    return t, dm, energy


# -- tension laws: arrays, in place (the spring pass's inner loop) ---------------

def hysteretic_law(delta, dm, kc, ke, t, tmp, sign):
    """``tension_hysteretic`` on arrays, in place: T into ``t``, the new δ_m
    into ``dm``; ``tmp`` and ``sign`` are float scratch arrays of the same
    length (``delta`` is left alone).  The same arithmetic as the scalar law,
    so bit for bit its twin, in ten float passes a processor runs without
    branching (which springs load is close to random along a ringing
    lattice, and a masked copy on a random mask costs twenty plain passes)
    and without the interpreter lock (so two threads share the work).
    δ = 0 resets δ_m, as in the scalar law: the spring pass keeps the δ_m
    of the springs it does not work itself."""
    np.sign(delta, out=sign)                  # s
    np.abs(delta, out=tmp)                    # a
    dm *= sign
    np.maximum(dm, tmp, out=dm)               # b = max(s·δ_m, a)
    np.multiply(tmp, ke, out=t)
    np.multiply(dm, ke - kc, out=tmp)
    t -= tmp
    np.maximum(t, 0.0, out=t)                 # the unloading line through b, slack below 0
    t *= sign
    dm *= sign                                # δ_m = s·b


def thesis_law(delta, kc, ke, t, tmp, b1):
    """``tension_thesis`` on arrays, in place: T = k·δ, k = k_comp while
    δ < 0, k_extn after."""
    np.multiply(delta, ke, out=t)
    np.less(delta, 0.0, out=b1)
    np.multiply(delta, kc, out=tmp)
    np.copyto(t, tmp, where=b1)


# -- tension laws: arrays, allocating (bumpers and walls) ------------------------

def tension_hysteretic_array(delta, dm, kc, ke):
    """``tension_hysteretic`` on arrays: (T, new δ_m, energy)."""
    n = len(delta)
    t, new_dm = np.empty(n), np.array(dm, dtype=np.float64)
    hysteretic_law(delta, new_dm, kc, ke, t, np.empty(n), np.empty(n))
    return t, new_dm, t * t / (2.0 * ke)


def tension_thesis_array(delta, kc, ke):
    """``tension_thesis`` on arrays: (T, energy), a piecewise quadratic potential."""
    n = len(delta)
    t = np.empty(n)
    thesis_law(delta, kc, ke, t, np.empty(n), np.empty(n, dtype=bool))
    return t, 0.5 * t * delta


def tension_array(delta, dm, kc, ke, hysteretic):
    """Either law on arrays: (T, new δ_m, energy); the thesis law keeps δ_m
    as it is (``dm`` may then be None).  The array twin of ``tension``."""
    if hysteretic:
        return tension_hysteretic_array(delta, dm, kc, ke)
    t, energy = tension_thesis_array(delta, kc, ke)
    return t, dm, energy


def spring_energy(delta, dm, k_comp, k_extn, hysteretic):
    """Elastic energy of a spring in its current state, without changing it."""
    return tension(delta, dm, k_comp, k_extn, hysteretic)[2]


# -- dents and fractures -----------------------------------------------------------

def breaks(d, rest0, fracture):
    """Fracture (checked first): |d − l0| > fracture·l0.  Numbers or arrays."""
    return abs(d - rest0) > fracture * rest0


FLOW_LIMIT = 0.5     # ``dents plastic``: a rest length stays within (1 ± FLOW_LIMIT)·l0


def dents(d, rest, rest0, dent, plastic):
    """Dent or stretch: |d − l| > dent·l (thesis); plastic: |d − l| > dent·l0
    and the rest length can still flow that way (within (1 ± FLOW_LIMIT)·l0)."""
    if not plastic:
        return abs(d - rest) > dent * rest
    if d < rest:
        return rest - d > dent * rest0 and rest > (1.0 - FLOW_LIMIT) * rest0
    return d - rest > dent * rest0 and rest < (1.0 + FLOW_LIMIT) * rest0


def dents_array(d, rest, rest0, dent, plastic):
    if not plastic:
        return np.abs(d - rest) > dent * rest
    return (((rest - d > dent * rest0) & (rest > (1.0 - FLOW_LIMIT) * rest0))
            | ((d - rest > dent * rest0) & (rest < (1.0 + FLOW_LIMIT) * rest0)))


def dented(d, rest, rest0, dent, plastic):
    """(new rest length, new δ_m) of a spring that dents at length d."""
    if not plastic:
        return d, 0.0
    new = min(max(d - math.copysign(dent * rest0, d - rest), (1.0 - FLOW_LIMIT) * rest0),
              (1.0 + FLOW_LIMIT) * rest0)
    return new, d - new


def dented_array(d, rest, rest0, dent, plastic):
    if not plastic:
        return d.copy(), np.zeros_like(d)
    new = np.minimum(np.maximum(d - np.copysign(dent * rest0, d - rest), (1.0 - FLOW_LIMIT) * rest0),
                     (1.0 + FLOW_LIMIT) * rest0)
    return new, d - new
