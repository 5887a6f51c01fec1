"""Friction (thesis ch. 7's future module: "a module that computes
frictional forces due to objects sliding across one another"): the laws,
each scalar with its array twin (``tests/test_laws.py``, ``test_friction.py``
hold them to each other), and the linked engine's tangential springs (the
numpy engine's are ``engines/vector/friction.py``).

Where an object has ``friction`` μ > 0, every pressing bumper (a smoothed
bumper under ``contact all``, a wall bumper) keeps a tangential spring from
interval to interval at its contact point (Cundall & Strack 1979), capped
by Coulomb's law; the bodies' velocities there are linear fits of their
particles' (``fit_weights``), and the force is shared by the same weights,
so momentum and angular momentum are kept exactly.  Under ``contact
peripheral`` (the thesis's contact, ``--classic``) μ is ignored.
"""

import math
from typing import NamedTuple

import numpy as np

# -- the tangential spring (Cundall & Strack 1979) ------------------------------------------
#
# A bumper that presses also holds: a tangential spring on the particle's
# displacement relative to the surface it presses, kept from interval to
# interval with the bumper's own state, and capped by Coulomb's law.  Each
# interval, with n the surface's unit normal (the direction of the bumper's
# push, reversed: from the particle into the other body):
#
#     ξ ← ξ − (ξ·n)·n                 the stretch turned into the tangent plane
#     ξ ← ξ + du − (du·n)·n           du: this interval's relative displacement
#     f = −k_t·ξ                      on the particle; −f on what it presses
#     |f| > μ·|F_n|:  f ← μ|F_n|·f/|f|, ξ ← −f/k_t     (slipping)
#
# Sticking stores ½·k_t·|ξ|² and gives it back; slipping throws away what
# the cap cuts off; turning ξ into the new tangent plane only shortens it.
# So friction never makes energy.  du is the particle's velocity relative
# to the surface times the interval's t (velocity Verlet's half-step
# velocity, exactly the interval's displacement), both bodies' velocities
# taken at the contact point from their linear fits (``fit_weights`` below),
# and f and −f are shared by the fits' weights: so momentum is kept exactly,
# the work of f is exactly f·du, and since both act at the same point no
# couple is left over: angular momentum is kept exactly too.
# μ of a contact is the smaller of the two objects'; a wall's is the object's.

FRICTION_STIFFNESS = 0.5    # k_t / k_comp of the bumper the tangential spring rides on


def dashpot(k_t, k_comp, k_extn, mass, dt):
    """The tangential dashpot's constant over the interval's t (``slip``'s
    c_t): the damping ratio that gives a particle of ``mass`` on a spring
    k_t the restitution e = √(k_comp/k_extn) of the bumper it rides on,
    ζ = −ln e / √(π² + ln² e), so c_t = 2ζ·√(k_t·mass)/t (0 when e = 1 or
    t = 0).  Numbers."""
    if dt <= 0.0:
        return 0.0
    log_e = 0.5 * math.log(k_comp / k_extn)
    zeta = -log_e / math.sqrt(math.pi * math.pi + log_e * log_e)
    return 2.0 * zeta * math.sqrt(k_t * mass) / dt


def dashpot_array(k_t, k_comp, k_extn, mass, dt):
    """``dashpot`` on arrays (``dt`` a number)."""
    if dt <= 0.0:
        return np.zeros(np.shape(k_t))
    log_e = 0.5 * np.log(k_comp / k_extn)
    zeta = -log_e / np.sqrt(math.pi * math.pi + log_e * log_e)
    return 2.0 * zeta * np.sqrt(k_t * mass) / dt


def slip(xi, du, n, k_t, cap, c_t=0.0):
    """One interval of a tangential spring (numbers: ``xi``, ``du``, ``n``
    sequences of the scene's dimension; ``c_t`` the dashpot's constant over
    the interval's t, so that its force is −c_t·du_t).  Returns (new ξ, force
    on the particle, energy stored)."""
    dim = len(n)
    xn = 0.0
    dn = 0.0
    for c in range(dim):
        xn += xi[c] * n[c]
        dn += du[c] * n[c]
    dt_ = [du[c] - dn * n[c] for c in range(dim)]
    xi = [xi[c] - xn * n[c] + dt_[c] for c in range(dim)]
    f = [-k_t * xi[c] - c_t * dt_[c] for c in range(dim)]
    size2 = 0.0
    for c in range(dim):
        size2 += f[c] * f[c]
    size = math.sqrt(size2)
    if size > cap:                             # slipping: the force the cap allows, the spring shrunk alike
        scale = cap / size
        xi = [x * scale for x in xi]
        f = [x * scale for x in f]
    energy = 0.0
    for c in range(dim):
        energy += xi[c] * xi[c]
    return xi, f, 0.5 * k_t * energy


def slip_array(xi, du, n, k_t, cap, c_t=0.0):
    """``slip`` on arrays: ``xi``, ``du``, ``n`` of shape (dim, K); ``k_t``,
    ``cap``, ``c_t`` (K,) or numbers.  Returns (new ξ, forces, energies),
    the same arithmetic."""
    dim = len(n)
    xn = xi[0] * n[0]
    dn = du[0] * n[0]
    for c in range(1, dim):
        xn = xn + xi[c] * n[c]
        dn = dn + du[c] * n[c]
    dt_ = np.stack([du[c] - dn * n[c] for c in range(dim)])
    xi = np.stack([xi[c] - xn * n[c] + dt_[c] for c in range(dim)])
    f = -k_t * xi - c_t * dt_
    size2 = f[0] * f[0]
    for c in range(1, dim):
        size2 = size2 + f[c] * f[c]
    size = np.sqrt(size2)
    over = size > cap
    if over.any():
        scale = np.ones_like(size)
        scale[over] = cap[over] / size[over]
        xi = xi * scale
        f = f * scale
    energy = xi[0] * xi[0]
    for c in range(1, dim):
        energy = energy + xi[c] * xi[c]
    return xi, f, 0.5 * k_t * energy


# -- where a contact is: linear fits of a body's motion ------------------------------
#
# A particle's bumper and the surface it presses meet half a spacing out
# from the particle, x_c = x_a + (l_A/2)·n, not at the particle itself.  Each
# body's velocity there is its particles' linear fit (a weighted least-squares
# plane, moving least squares of order 1) evaluated at x_c: weights γ_j with
# Σγ_j = 1 and Σγ_j·x_j = x_c, exact for a body translating and turning
# rigidly.  For A, a and its lattice neighbours (equal weights); for B, the
# particles whose field a presses (weights W_b).  The friction force f on A
# and −f on B are then shared by the same γ: both act at x_c, so momentum
# and angular momentum are kept exactly, and their work is f·(v_A − v_B)(x_c)
# exactly.  A disc that rolls without slipping rolls on its surface (radius
# R), not on its outer particles (R − l/2).  Where a body's points do not
# span the space (fewer than dim + 1, or in a line) the fit is their weighted
# mean.

FIT_CONDITION = 1e-6     # det C / (tr C / dim)^dim below this: the points do not span


def _solve(cm, r):
    """z = C⁻¹·r by cofactors (2 or 3 dimensions), or None when C is singular
    to ``FIT_CONDITION`` (numbers)."""
    if len(r) == 2:
        (a, b), (c, d) = cm
        det = a * d - b * c
        scale = 0.5 * (a + d)
        if not det > FIT_CONDITION * scale * scale:
            return None
        return [(d * r[0] - b * r[1]) / det, (a * r[1] - c * r[0]) / det]
    (a, b, c), (d, e, f), (g, h, i) = cm
    A, B, C = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * A + b * B + c * C
    scale = (a + e + i) / 3.0
    if not det > FIT_CONDITION * scale * scale * scale:
        return None
    D, E, F = c * h - b * i, a * i - c * g, b * g - a * h
    G, H, I = b * f - c * e, c * d - a * f, a * e - b * d
    return [(A * r[0] + D * r[1] + G * r[2]) / det,
            (B * r[0] + E * r[1] + H * r[2]) / det,
            (C * r[0] + F * r[1] + I * r[2]) / det]


def fit_weights(points, weights, target):
    """γ_j for the points (sequences of dim numbers) with base weights
    ``weights`` so that Σγ_j·v_j is the weighted linear fit of values v_j
    evaluated at ``target`` (Σγ_j = 1, Σγ_j·x_j = target)."""
    dim = len(target)
    total = 0.0
    for w in weights:
        total += w
    ws = [w / total for w in weights]
    mean = [0.0] * dim
    for w, x in zip(ws, points):
        for c in range(dim):
            mean[c] += w * x[c]
    cm = [[0.0] * dim for _ in range(dim)]
    for w, x in zip(ws, points):
        for r in range(dim):
            for c in range(dim):
                cm[r][c] += w * (x[r] - mean[r]) * (x[c] - mean[c])
    z = _solve(cm, [target[c] - mean[c] for c in range(dim)])
    if z is None:
        return ws
    out = []
    for w, x in zip(ws, points):
        lift = 0.0
        for c in range(dim):
            lift += (x[c] - mean[c]) * z[c]
        out.append(w * (1.0 + lift))
    return out


def fit_weights_array(points, group, weights, targets):
    """``fit_weights`` for many fits at once: ``points`` (dim, M), ``group``
    (M,) the fit each point belongs to (0 … K−1), ``weights`` (M,),
    ``targets`` (dim, K).  Returns γ (M,), the same arithmetic."""
    dim, K = targets.shape
    total = np.bincount(group, weights=weights, minlength=K)
    ws = weights / total[group]
    mean = np.stack([np.bincount(group, weights=ws * points[c], minlength=K) for c in range(dim)])
    dev = points - mean[:, group]
    cm = [[np.bincount(group, weights=ws * dev[r] * dev[c], minlength=K) for c in range(dim)] for r in range(dim)]
    r = targets - mean
    with np.errstate(divide="ignore", invalid="ignore"):
        if dim == 2:
            (a, b), (c, d) = cm
            det = a * d - b * c
            scale = 0.5 * (a + d)
            ok = det > FIT_CONDITION * scale * scale
            z = [(d * r[0] - b * r[1]) / det, (a * r[1] - c * r[0]) / det]
        else:
            (a, b, c), (d, e, f), (g, h, i) = cm
            A, B, C = e * i - f * h, f * g - d * i, d * h - e * g
            det = a * A + b * B + c * C
            scale = (a + e + i) / 3.0
            ok = det > FIT_CONDITION * scale * scale * scale
            D, E, F = c * h - b * i, a * i - c * g, b * g - a * h
            G, H, I = b * f - c * e, c * d - a * f, a * e - b * d
            z = [(A * r[0] + D * r[1] + G * r[2]) / det,
                 (B * r[0] + E * r[1] + H * r[2]) / det,
                 (C * r[0] + F * r[1] + I * r[2]) / det]
    lift = dev[0] * np.where(ok, z[0], 0.0)[group]
    for c in range(1, dim):
        lift = lift + dev[c] * np.where(ok, z[c], 0.0)[group]
    return np.where(ok[group], ws * (1.0 + lift), ws)


class Hold(NamedTuple):
    """A tangential spring's interval (``hold``): new ξ, energy, the
    accelerations it gives [(particle, a vector)] and the stiffness rows
    [(particle, k)]; nothing is applied until ``apply_hold``."""

    xi: list
    energy: float
    shares: list
    rows: list


# -- the linked engine's tangential springs --------------------------------------------

def _near(p):
    """p and its lattice neighbours whose springs are still there."""
    return [p] + [q for q, s in zip(p.neighbours, p.springs) if q is not None and s is not None]


def _lattice_fit(p, x_c):
    """The particles of p's own body that carry its motion to x_c (``_near``),
    with their ``fit_weights``."""
    near = _near(p)
    return near, fit_weights([q.pos for q in near], [1.0] * len(near), x_c)


def hold(fits, n, xi, dt, kc, ke, cap):
    """The tangential spring at a contact point (``slip``): ``fits``
    are [(particles, fit weights γ, sign)], sign +1 for the body the bumper's
    particle belongs to and −1 for the one it presses (absent for a wall);
    the relative displacement is Σ sign·Σγ·v times t, the contact point's
    effective mass 1/Σγ²/m over movable particles, and f (times the sign)
    is shared by the weights.  A ``Hold``; nothing is applied."""
    dim = len(n)
    du = [0.0] * dim
    inv_m = 0.0                                  # 1 / the contact point's effective mass
    spread = 0.0                                 # Σ|γ|: the Gershgorin row of the combination
    for near, gammas, sign in fits:
        for q, g in zip(near, gammas):
            for c in range(dim):
                du[c] += sign * g * q.vel[c]
            if not q.obj.fixed:
                inv_m += g * g / q.mass
            spread += abs(g)
    du = [x * dt for x in du]
    k_t = FRICTION_STIFFNESS * kc
    c_t = dashpot(k_t, kc, ke, 1.0 / inv_m, dt) if inv_m > 0.0 else 0.0
    xi, f, energy = slip(xi if xi is not None else [0.0] * dim, du, n, k_t, cap, c_t)
    shares, row_k = [], []
    for near, gammas, sign in fits:
        for q, g in zip(near, gammas):
            if not q.obj.fixed:
                inv = sign * g / q.mass
                shares.append((q, [f[c] * inv for c in range(dim)]))
                row_k.append((q, abs(g) * spread * k_t))
    return Hold(xi, energy, shares, row_k)


def apply_hold(h, summary, extra):
    """A ``Hold``'s energy, accelerations and stiffness rows, in its order."""
    summary.energy += h.energy
    for (q, a), (_, k) in zip(h.shares, h.rows):
        acc = q.acc
        for c in range(len(a)):
            acc[c] += a[c]
        extra[q] = extra.get(q, 0.0) + k


def bumper_hold(bumper, tn, mu, xi, dt):
    """A smoothed bumper's tangential spring (``bumpers.solve``'s last stage) (``hold``) at the
    contact point x_c = x_p + (l/2)·n, n along Σ (ds/dr)_b·(x_b − x_p)/d (into
    B), the normal force |T|·|that|; A's and B's velocities there from their
    linear fits (``fit_weights``): A's over p and its lattice
    neighbours, B's over the particles p presses and theirs."""
    p = bumper.p
    dim = len(p.pos)
    grad = [0.0] * dim
    for c in bumper.contrib:
        if c.d > 0.0:
            for k in range(dim):
                grad[k] += c.dsdr * (c.q.pos[k] - p.pos[k]) / c.d
    size = math.sqrt(sum(g * g for g in grad))
    if size == 0.0:
        return Hold([0.0] * dim, 0.0, [], [])
    n = [g / size for g in grad]
    half = 0.5 * p.obj.spacing
    x_c = [p.pos[k] + half * n[k] for k in range(dim)]
    theirs, shares = [], []
    for c in bumper.contrib:
        near = _near(c.q)
        theirs.extend(near)
        shares.extend([c.w / len(near)] * len(near))
    beta = fit_weights([q.pos for q in theirs], shares, x_c)
    return hold([_lattice_fit(p, x_c) + (1.0,), (theirs, beta, -1.0)], n, xi, dt, tn.kc, tn.ke,
                mu * abs(tn.t) * size)


def wall_hold(p, axis, side, gap, t, mu, kc, ke, xi, dt):
    """A wall bumper's tangential spring (``hold``), at the point of the
    wall it presses, the particle's velocity there from its body's linear
    fit; the wall does not move."""
    n = [0.0] * len(p.pos)
    n[axis] = -1.0 if side == 0 else 1.0         # into the wall
    x_c = list(p.pos)
    x_c[axis] += gap * n[axis]
    return hold([_lattice_fit(p, x_c) + (1.0,)], n, xi, dt, kc, ke, mu * abs(t))
