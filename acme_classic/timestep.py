"""Chapter 4, "Timestep Computation": the halving rule, and the stability cap.

The thesis bounds how far a particle may move in one interval: no more than
a fraction p of d_min, the smallest separation of two particles.  The worst
case is two particles approaching with the largest relative speed s_max and
the largest acceleration a_max:

    (4.1) a = f/m             (4.2) f = k·x
    (4.3) x = d_max − d_min   (4.4) f_max = k_max·(d_max − d_min)
    a_max = f_max / m_min
    (4.5) ℓ = s_max·t + ½·a_max·t²;  halve t until ℓ < p·d_min.

Which reading of the open points is implemented, and why:

* **d_min, d_max** range over the springs that exist (axial springs, the
  thesis's; a diagonal spring's length is not a particle separation in its
  sense) and, for d_min, over the colliding pairs too ("d_min could in fact
  be a separation of particles belonging to different objects").  Springs of
  unaffected particles are at their creation length l, so they enter as l
  without being measured.  This is the thesis's "equilibrium spring length"
  vs "amount of compression" reading of (4.3).
* **s_max** is the largest relative speed of any two particles, bounded in
  O(n) by the diagonal of the bounding box of all velocity vectors (never
  less than the true value, at most √dim times it; exact for head-on
  motion).  Relative speeds between objects must count, or approaching
  objects with unstrained springs would get an unbounded t.  Fixed objects
  and, under ``boundary wall``, the walls count as particles at rest.
* **k_max**: ``timestep thesis`` takes it as written, "the spring constants of
  the objects (an attribute for each object)", k = Y·l; ``timestep stable``
  the largest constant in use, k_extn = k_comp/e² (the stiffer of the two,
  diagonals included).  **m_min** the smallest particle mass.
* **a_max** also includes |g| under ``gravity`` (a falling object approaches
  a fixed floor with that relative acceleration; Deviation: gravity is an
  extension).
* **Starting t** (docs/FORMATS.md, 'Choices where the thesis is silent';
  ``starting_t``): twice the previous interval's t; the first time, the frame
  period (``frame_time``) or 1 (``interval`` mode).  Never past the next
  frame time in ``frame_time`` mode (``choose_timestep``'s ``t_left``).

``timestep stable`` (the default) keeps the rule and caps t at
SAFETY·2/ω_max wherever a spring can act (see ``choose_timestep``), the explicit integrators' stability bound, with the
per-particle (Gershgorin) bound ω_max² ≤ max_i 2·Σ_j k_ij / m_i over each
particle's springs and bumper springs (k_ij = k_extn, the stiffer constant).
The halving rule bounds displacement, not stiffness: in a stiff, slow impact
it can pick t far above 2/ω_max, and the run explodes.
"""

import math

SAFETY = 0.5         # fraction of the stability bound 2/ω_max that ``stable`` allows
MAX_HALVINGS = 2000  # t can be halved to ~1e-600 of its start: a bound, never reached


def starting_t(frame_time=None, last=None):
    """The t the halving rule starts an interval from: twice ``last``, the
    previous interval's t; for the first interval (``last`` None) the frame
    period ``frame_time``, or 1 in ``interval`` mode (``frame_time`` None).
    So t can grow again after a contact ends."""
    if last is not None:
        return 2.0 * last
    return frame_time if frame_time else 1.0


def halving_rule(t_start, s_max, a_max, d_min, fraction):
    """(4.5): halve t from ``t_start`` until ℓ = s_max·t + ½·a_max·t² < p·d_min.

    Returns (t, [(t, ℓ), ...]) with every trial, for tracing.
    """
    limit = fraction * d_min
    t = t_start
    trials = []
    for _ in range(MAX_HALVINGS):
        ell = s_max * t + 0.5 * a_max * t * t
        trials.append((t, ell))
        if ell < limit:
            return t, trials
        t *= 0.5
    raise ArithmeticError(f"timestep rule found no t: d_min = {d_min:g}, s_max = {s_max:g}, a_max = {a_max:g}")


def stability_cap(omega2_max):
    """SAFETY·2/ω_max, or infinity when no spring acts."""
    if omega2_max <= 0.0:
        return math.inf
    return SAFETY * 2.0 / math.sqrt(omega2_max)


def omega2_bound(k_sum, particles, mass):
    """ω² ≤ 2·Σk/m, m = M/n: the Gershgorin bound of the stiffest particle of
    an object of ``particles`` particles and mass M whose springs sum to
    ``k_sum`` (k_extn, the stiffer constant)."""
    return 2.0 * k_sum * particles / mass


def velocity_spread(velocities):
    """s_max bound: the diagonal of the bounding box of the velocity vectors."""
    lo = hi = None
    for v in velocities:
        if lo is None:
            lo, hi = list(v), list(v)
            continue
        for i, x in enumerate(v):
            if x < lo[i]:
                lo[i] = x
            elif x > hi[i]:
                hi[i] = x
    if lo is None:
        return 0.0
    return math.sqrt(sum((h - l) ** 2 for l, h in zip(lo, hi)))


class TimestepInputs:
    """The quantities (4.1)-(4.5) and the cap need, gathered by an engine."""

    __slots__ = ("d_min", "d_max", "s_max", "k_max", "m_min", "gravity", "omega2_max",
                 "springs_act", "contact_gap")

    def __init__(self, d_min, d_max, s_max, k_max, m_min, gravity, omega2_max,
                 springs_act=True, contact_gap=0.0):
        self.d_min, self.d_max, self.s_max = d_min, d_max, s_max
        self.k_max, self.m_min, self.gravity = k_max, m_min, gravity
        self.omega2_max = omega2_max
        self.springs_act = springs_act      # some movable particle is affected
        self.contact_gap = contact_gap      # distance before the nearest new contact

    def a_max(self):
        return self.k_max * max(0.0, self.d_max - self.d_min) / self.m_min + self.gravity


# What each trial of t was judged, and why the interval's t is what it is (for traces).
HALVE, FITS = "halve: l >= p*d_min", "keep: l < p*d_min"
NEAR, CLEAR, AT_CAP = "halve: a contact could begin", "keep: no contact can begin", "keep: t is under the stable cap"
BY_RULE, BY_CAP, BY_FRAME, WAITING = "rule", "cap", "frame", "waiting"


def choose_timestep(inputs, t_start, fraction, stable, t_left=math.inf):
    """One interval's t: the halving rule, the stable cap, the frame boundary.

    Returns (t, trials, why): ``trials`` lists every t tried with its ℓ and
    its own verdict (``HALVE``/``FITS`` by (4.5); ``NEAR``/``CLEAR``/``AT_CAP``
    while no spring acts), ``why`` what chose the t returned (``BY_RULE``,
    ``BY_CAP``, ``BY_FRAME``, ``WAITING``).

    The cap matters only where a spring can act.  When no movable particle is
    affected, every object moves rigidly and only a contact beginning during
    the interval could make a spring act; so the halving goes on while such
    a contact is possible (ℓ(t) ≥ the gap to the nearest contact) and t is
    still above the cap.  An approach then runs at the thesis's t, and the
    interval in which a contact can begin is stable.
    """
    a_max = inputs.a_max()
    t, rule = halving_rule(t_start, inputs.s_max, a_max, inputs.d_min, fraction)
    trials = [[t_, ell, HALVE] for t_, ell in rule]
    trials[-1][2] = FITS
    why = BY_RULE
    if stable:
        cap = stability_cap(inputs.omega2_max)
        if inputs.springs_act:
            if cap < t:
                t, why = cap, BY_CAP
        else:
            why = WAITING
            while True:
                ell = inputs.s_max * t + 0.5 * a_max * t * t
                if ell < inputs.contact_gap:
                    trials[-1][2] = CLEAR
                    break
                if t <= cap:
                    trials[-1][2] = AT_CAP
                    break
                trials[-1][2] = NEAR
                t *= 0.5
                trials.append([t, inputs.s_max * t + 0.5 * a_max * t * t, CLEAR])
    if t_left < t:
        t, why = t_left, BY_FRAME
    return t, [tuple(x) for x in trials], why
