"""The laws of contact between particles that no spring joins (ch. 3 and
(5.2)-(5.3)), each a scalar function with its array twin beside it.

``contact peripheral`` (the thesis, 5.3 as written): a bumper spring between
two peripheral particles of different objects closer than d_t, with rest
length d_t and the two objects' constants in series (5.2).

``contact all`` (the default): a bumper spring on *every* particle, pressed
by the smoothed body of every other object near it, and by its own object's
where that object has cracked.

Why not the thesis's bumpers between all pairs.  A particle sitting over the
hollow between four particles of a flat lattice face is farther from each of
them than one sitting over a particle, so point bumpers of range d_t let it
sink 0.28 l deeper (3D, light load; 0.13 l in 2D) before they push back; under
load the head-on position is unstable (a compressed bumper has the lateral
stiffness −F/d), the contact layers shear into each other's hollows, and hard
impacts lose their energy into that rearrangement or lock
(``tools/methods_report.py`` measures the corrugation; README "Where the 1991
methods fail").  A smoothed body has no hollows.

The smoothed body.  The density of body B's particles, with the cubic-spline
(M4) kernel W of support H = 2·l_B (l_B its spacing):

    φ_B(x) = Σ_b W(|x − x_b| / H) / φ0,    W(q) = 1 − 6q² + 6q³ (q < ½), 2(1 − q)³ (q < 1)

normalised by its value φ0 at a node of a full lattice, is 1 inside B (to
0.2%), ½ half a spacing outside its outermost layer of particles, and 0 two
spacings out; its level surfaces over a face are flat to 0.01·l whether
above a particle or above a hollow (the kernel is wide enough to smooth the
lattice out).  The bumper of particle a touches B where φ_B(x_a) > φ_c, the
level one spacing from a face of B, so two flat faces touch when their outer
layers are l apart, as the thesis's bumpers do.  Its compression is

    s = (φ_B(x_a) − φ_c) · l_B / g_c          (g_c = |dφ/dh| at φ_c, per spacing)

which is the depth past that surface (d_t − d for head-on particles of two
flat faces).  The tension T(−s) comes from the spring law in use
(``laws.tension``, δ = −s) with half the thesis's series constant (a's
bumper in B's field and b's in A's act together: k_A·k_B/(k_A + k_B)/2 each,
so two faces pressed together store what two thesis bumpers do).  Its energy
is U(s); the force on a is −∂U/∂x_a and it is made of pair forces along the
lines to B's particles, equal and opposite, so momentum and angular
momentum are kept exactly:

    f_ab = t_ab · (x_b − x_a) / |x_b − x_a|,   t_ab = T · (l_B/g_c) · |W'(r/H)| / (H·φ0)

(t_ab < 0 pushes, as a bumper's T does).  The engines add t_ab to the pair
exactly as a point bumper's tension.

The core.  The kernel is flat at its centre, so a particle driven onto a
lattice site of the other body (in a violent fracture, say) feels no push out,
and its pair with the particle sitting there pushes less the closer they
are.  So every such pair closer than ``CORE``·l (l the smaller spacing) also
gets a point bumper of rest length CORE·l and the thesis's series constant:
two particles never meet.  It never acts in ordinary contact (two faces
pressed at 5% of the wave speed keep their particles 0.55 l or more apart),
so it adds no hollows.

Energy never comes from nowhere: where an event (a spring breaking, an object
cracking) lets particles press each other that did not before, the bumper
gets an ``offset`` o equal to the depth that appeared, so its compression
s − o is unchanged; o then shrinks to the smallest depth the particle reaches
(``young_offset``), and at 0 the bumper is an ordinary one.  Under ``contact
peripheral`` the same rule is a pair's rest length r < d_t, growing to the
largest distance reached (``young_rest``).
"""

import math

import numpy as np

from . import laws

SUPPORT = 2.0            # kernel support H / l
CORE = 0.5               # rest length of the core bumper, per spacing


# -- the kernel ---------------------------------------------------------------------

def kernel(q):
    """M4 cubic spline of support 1: (W, dW/dq, d²W/dq²) at q = r/H."""
    if q >= 1.0:
        return 0.0, 0.0, 0.0
    if q < 0.5:
        return 1.0 - 6.0 * q * q + 6.0 * q * q * q, -12.0 * q + 18.0 * q * q, -12.0 + 36.0 * q
    u = 1.0 - q
    return 2.0 * u * u * u, -6.0 * u * u, 12.0 * u


def kernel_array(q):
    """``kernel`` on an array of q."""
    w, d1, d2 = np.zeros_like(q), np.zeros_like(q), np.zeros_like(q)
    a = q < 0.5
    b = (q >= 0.5) & (q < 1.0)
    qa = q[a]
    w[a] = 1.0 - 6.0 * qa * qa + 6.0 * qa * qa * qa
    d1[a] = -12.0 * qa + 18.0 * qa * qa
    d2[a] = -12.0 + 36.0 * qa
    u = 1.0 - q[b]
    w[b] = 2.0 * u * u * u
    d1[b] = -6.0 * u * u
    d2[b] = 12.0 * u
    return w, d1, d2


def _lattice(dim, n=5):
    r = np.arange(-n, n + 1, dtype=float)
    return np.stack([g.ravel() for g in np.meshgrid(*([r] * dim), indexing="ij")], axis=1)


def _constants(dim):
    """φ0 (the kernel sum at a node of a full lattice of spacing 1), φ_c (the
    normalised sum one spacing above a face) and g_c (its slope there)."""
    pts = _lattice(dim)
    phi0 = float(kernel_array(np.sqrt((pts ** 2).sum(1)) / SUPPORT)[0].sum())
    face = pts[pts[:, -1] <= 0]

    def level(h):
        x = np.zeros(dim)
        x[-1] = h
        return float(kernel_array(np.sqrt(((face - x) ** 2).sum(1)) / SUPPORT)[0].sum()) / phi0
    step = 1e-6
    return phi0, level(1.0), (level(1.0 - step) - level(1.0 + step)) / (2 * step)


# φ0, φ_c, g_c per dimension: 2D (2.20101, 0.159247, 0.506114), 3D (3.14151, 0.149689, 0.510035)
CONSTANTS = {2: _constants(2), 3: _constants(3)}


# -- smoothed bumpers ------------------------------------------------------------------

def weights(r, spacing, dim):
    """A particle at distance r from one of body B's: its share of φ_B, of
    the depth's slope ds/dr (≥ 0, along the line to it) and |d²s/dr²| (for
    the stiffness bound), with s's scale l_B/g_c.  Scalar."""
    phi0, _, gc = CONSTANTS[dim]
    h = SUPPORT * spacing
    w, d1, d2 = kernel(r / h)
    scale = spacing / gc
    return w / phi0, scale * -d1 / (h * phi0), scale * abs(d2) / (h * h * phi0)


def weights_array(r, spacing, dim):
    """``weights`` on arrays (``spacing`` a number or an array of the same length)."""
    phi0, _, gc = CONSTANTS[dim]
    h = SUPPORT * spacing
    w, d1, d2 = kernel_array(r / h)
    scale = spacing / gc
    return w / phi0, scale * -d1 / (h * phi0), scale * np.abs(d2) / (h * h * phi0)


def depth(phi, spacing, dim):
    """s = (φ − φ_c)·l/g_c: how far past B's smoothed surface (numbers or arrays)."""
    _, phic, gc = CONSTANTS[dim]
    return (phi - phic) * (spacing / gc)


def young_offset(offset, s):
    """The offset after the particle reaches depth s: it shrinks to the
    smallest depth reached, never below 0 (numbers)."""
    return max(0.0, min(offset, s))


def young_offset_array(offset, s):
    return np.maximum(0.0, np.minimum(offset, s))


def young_rest(rest, d, d_t):
    """A young point bumper's rest length after its pair is d apart: it grows
    to the largest distance reached, at most d_t (numbers)."""
    return min(d_t, max(rest, d))


def young_rest_array(rest, d, d_t):
    return np.minimum(d_t, np.maximum(rest, d))


def smooth_constants(kc_a, kc_b, ke_a, ke_b):
    """(k_comp, k_extn) of a smoothed bumper: half the thesis's series
    constants (5.2) of the two objects, since a's bumper in B's field and b's
    in A's act together.  Numbers or arrays."""
    return 0.5 * laws.series(kc_a, kc_b), 0.5 * laws.series(ke_a, ke_b)


def wall_rest(d_t):
    """A wall bumper's rest length: half the collision tolerance, one bumper
    spring where two objects meet with two (``boundary wall``)."""
    return 0.5 * d_t


def wall_stiffness(dim, k_extn):
    """A wall-touching particle's added row (Gershgorin): one bumper of
    ``k_extn`` per wall of the box it may press, 2·dim of them."""
    return 2 * dim * k_extn


def contributor_bound(k_extn, tension, g1, dsdr, d2sdr2, row=0.0):
    """A smoothed bumper's share of the stiffness of one particle b of the
    body it presses (``stiffness_bound``'s other half), 2·k·(Σ ds/dr)·(ds/dr)_b
    + |T|·(d²s/dr²)_b, added to b's ``row`` so far (term by term, the order
    the linked engine's rows are summed in).  Numbers or arrays."""
    return row + 2.0 * k_extn * g1 * dsdr + abs(tension) * d2sdr2


def stiffness_bound(k_extn, tension, g1, g2):
    """A bound on the stiffness a smoothed bumper adds to its own particle's
    row (Gershgorin, for the stable timestep): its spring along the gradient
    and the curvature of its depth, 2·k·(Σ ds/dr)² + |T|·Σ d²s/dr²; each
    contributing particle b gets 2·k·(Σ ds/dr)·(ds/dr)_b + |T|·(d²s/dr²)_b.
    Numbers or arrays."""
    return 2.0 * k_extn * g1 * g1 + abs(tension) * g2


def pair_tension(tension, dsdr):
    """t_ab: the share of a smoothed bumper's tension T carried by the pair
    whose ds/dr is ``dsdr`` (T < 0 pushes; numbers or arrays)."""
    return tension * dsdr



# -- friction (thesis ch. 7, future directions; Cundall & Strack 1979) -------------------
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
# velocity, exactly the interval's displacement).  For a smoothed bumper
# (``contact all``) the surface's motion is its particles' weighted by their
# share of φ, ŵ_b = W_b/Σ W, and −f is shared among them the same way, so
# momentum is kept exactly and the work of f is exactly f·du.  (Angular
# momentum is not kept exactly: f and its reaction act about a spacing apart
# along n, a couple of size l·|f|; particles have no spin to take it.)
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
