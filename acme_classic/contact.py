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
(``tools/methods_report.py`` measures the corrugation; docs/methods.md).  A smoothed body has no hollows.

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


import numpy as np

from . import laws
from .classes import AFFECTED_INTERIOR, COLLIDING, affected, peripheral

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


def bumper_constants(mat_a, mat_b):
    """(5.2): (k_comp, k_extn) of two objects' bumper springs in series."""
    return (laws.series(mat_a.bumper_comp, mat_b.bumper_comp),
            laws.series(mat_a.bumper_extn, mat_b.bumper_extn))


def smooth_constants(kc_a, kc_b, ke_a, ke_b):
    """(k_comp, k_extn) of a smoothed bumper: half the thesis's series
    constants (5.2) of the two objects, since a's bumper in B's field and b's
    in A's act together.  Numbers or arrays."""
    return 0.5 * laws.series(kc_a, kc_b), 0.5 * laws.series(ke_a, ke_b)


def wall_rest(d_t):
    """A wall bumper's rest length: half the collision tolerance, one bumper
    spring where two objects meet with two (``boundary wall``)."""
    return 0.5 * d_t


def wall_stop(v, side):
    """The velocity along a wall's axis of a particle found past the wall's
    plane (``boundary wall``), which is put back on the plane: its velocity
    into the wall is taken away.  The wall is rigid behind its bumper: a load
    the bumper cannot hold within d_t/2 (a lone particle a heavy piece presses
    down, a crushed lattice) meets the wall itself, a perfectly inelastic stop
    that only takes energy out.  The array twin is ``wall_stop_array``."""
    if side == 0:
        return v if v > 0.0 else 0.0
    return v if v < 0.0 else 0.0


def wall_stop_array(v, side):
    return np.where(v > 0.0, v, 0.0) if side == 0 else np.where(v < 0.0, v, 0.0)


def wall_class(c):
    """The class of a particle a wall bumper pushes: a peripheral particle
    collides (``COLLIDING``, as in a collision pair list); an interior one
    (a crushed lattice's, or one a piece brought to the wall) is affected,
    so its springs act.  The array twin is ``wall_class_array``."""
    return COLLIDING if peripheral(c) else (c if affected(c) else AFFECTED_INTERIOR)


def wall_class_array(c):
    return np.where(peripheral(c), COLLIDING, np.where(affected(c), c, AFFECTED_INTERIOR)).astype(c.dtype)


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
