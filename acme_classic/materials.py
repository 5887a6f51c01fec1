"""What an object is made of: the constants chapter 5 derives from the user's
attributes, made once per object (``material_of``) and read by everyone.

* (5.1) k = Y·l, l the object's initial particle separation (its grid
  spacing), for the thesis's axial springs and for its bumper springs.
* (5.9) k_extn = k_comp / e², e the coefficient of restitution: the stiffer
  constant, used while a spring is longer than its rest length (damping
  thesis) or while it unloads (damping hysteretic).  This is the only place
  the restitution becomes a spring constant.
* ``springs diagonal`` (the default): the face and body diagonals get
  springs too, with constants chosen by ``lattice_constants`` so that
  Young's modulus along the axes is still Y.
* The dent and fracture thresholds, fractions of a spring's length, given
  as such or from material properties (thesis ch. 7: "it would be more useful
  to derive the thresholds from some material property"): ``yield`` Y_s gives
  dent = Y_s / Y, ``strength`` S gives fracture = S / Y, and ``toughness`` G
  the breaking stretch that makes a crack cost G per unit area at any
  ``cells`` (``breaking_stretch``).
"""

import math
from dataclasses import dataclass


def lattice_constants(youngs, spacing, dim, diagonal):
    """Spring constants per neighbour order: {1: axial, 2: face diag, 3: body diag}.

    ``springs axial`` (the thesis): k = Y·l on the axial springs (5.1).  In 3D
    a simple cubic lattice then has Young's modulus Y along its axes (stress
    k·l·ε / l² = Y·ε); in 2D the sheet is one spacing thick, E_2D = Y·l.

    ``springs diagonal``: an isotropic central-force lattice with the same
    Young's modulus along the axes.  From the energy density of the bonds,
    C_ijkl = Σ k L² n_i n_j n_k n_l / V:

    * 2D (axial k_a, diagonals k_d): C11 = k_a + k_d, C12 = C44 = k_d,
      isotropic when k_a = 2·k_d; then E = k_a(k_a + 2k_d)/(k_a + k_d) = (4/3)k_a,
      so k_a = (3/4)·Y·l and k_d = (3/8)·Y·l.  Poisson's ratio 1/3.
    * 3D (axial k_a, face k_f, body k_b; k_f = k_b = k_d):
      C11 = (k_a + 2k_f + 4k_b/3)/l, C12 = C44 = (k_f + 4k_b/3)/l, isotropic
      when k_a = k_f + 8k_b/3 = (11/3)k_d; then E = (35/6)·k_d/l, so
      k_d = (6/35)·Y·l and k_a = (22/35)·Y·l.  Poisson's ratio 1/4.

    (Central forces alone cannot give another Poisson's ratio on an isotropic
    lattice: the Cauchy relation C12 = C44 holds.)
    """
    k = youngs * spacing
    if not diagonal:
        return {1: k}
    if dim == 2:
        return {1: 0.75 * k, 2: 0.375 * k}
    return {1: 22.0 / 35.0 * k, 2: 6.0 / 35.0 * k, 3: 6.0 / 35.0 * k}


def rest_length(spacing, order):
    """A spring's length at creation: l·√order (axial l, face diagonal √2·l,
    body diagonal √3·l)."""
    return spacing * math.sqrt(order)


def crossing_springs(dim, order):
    """How many spring directions of neighbour ``order`` cross a lattice plane
    (normal along an axis): of the C(dim, k)·2^(k−1) directions of order k,
    the share k/dim that has a component along the normal.  3D: 1 axial, 4 face
    and 4 body diagonals; 2D: 1 axial, 2 diagonals."""
    return math.comb(dim, order) * 2 ** (order - 1) * order // dim


def breaking_stretch(toughness, k_comp, spacing, dim):
    """The fracture threshold f (a stretch |d − l0|/l0) for which opening a
    crack costs ``toughness`` G per unit area (per unit length in 2D).

    A crack along a lattice plane is crossed, per unit area, by one spring per
    l^(dim−1) in each direction with a component along its normal
    (``crossing_springs``), each of rest length L = l·√k and constant k_k.  A
    spring breaks when stretched by f·L, having taken the work ½·k_k·(f·L)²
    (it loads with k_comp).  So

        G = f² / (2·l^(dim−1)) · Σ_k n_k · k_k · k·l²,   f = √(2·G·l^(dim−1) / Σ_k n_k·k_k·k·l²)

    With the diagonal lattice's constants (3D: k_a = 22/35·Y·l, k_f = k_b = 6/35·Y·l)
    Σ = (22 + 48 + 72)/35·Y·l³ and f = √(35·G / (71·Y·l)); with the axial lattice
    f = √(2·G / (Y·l)).  f grows as 1/√l: a finer lattice's springs must
    stretch further to take the same energy per area.  (In 2D the sheet is one
    spacing thick, k = Y·l, and f = √(8·G/(9·Y·l²)) with diagonals.)  A crack
    at an angle to the lattice planes crosses springs differently; the
    derivation is for the planes."""
    total = sum(crossing_springs(dim, order) * k * order * spacing ** 2 for order, k in k_comp.items())
    return math.sqrt(2.0 * toughness * spacing ** (dim - 1) / total)


@dataclass(frozen=True)
class Material:
    """The spring constants and thresholds of one object (all read-only).

    ``k_comp[order]``, ``k_extn[order]``: internal springs by neighbour order
    (1 axial, 2 face diagonal, 3 body diagonal); ``bumper_comp``,
    ``bumper_extn``: k = Y·l and k/e² of the object's bumper springs;
    ``k_max``: the stiffest constant in use (k_max of (4.4) under ``timestep
    stable``; ``timestep thesis`` reads it as the thesis does, the object's
    spring constant k = Y·l, ``bumper_comp``);
    ``dent``, ``fracture``: thresholds (0: never), as given or derived.
    """

    youngs: float
    restitution: float
    spacing: float
    k_comp: dict
    k_extn: dict
    bumper_comp: float
    bumper_extn: float
    k_max: float
    dent: float
    fracture: float


def material_of(spec, spacing, dim, diagonal):
    """The Material of an object block (``scene.ObjectSpec``) on a lattice of ``spacing``."""
    consts = lattice_constants(spec.youngs, spacing, dim, diagonal)
    e2 = spec.restitution ** 2
    k = spec.youngs * spacing                               # (5.1)
    dent = spec.dent if spec.yield_stress is None else spec.yield_stress / spec.youngs
    fracture = spec.fracture
    if spec.strength is not None:
        fracture = spec.strength / spec.youngs
    elif spec.toughness is not None:
        fracture = breaking_stretch(spec.toughness, consts, spacing, dim)
    return Material(youngs=spec.youngs, restitution=spec.restitution, spacing=spacing,
                    k_comp=consts, k_extn={order: c / e2 for order, c in consts.items()},   # (5.9)
                    bumper_comp=k, bumper_extn=k / e2,
                    k_max=max(consts.values()) / e2, dent=dent, fracture=fracture)
