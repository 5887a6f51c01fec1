"""creation.py and objects.py (ch. 2): discretised areas and volumes converge,
the shell is closed, the lists are what "Defining Objects" describes."""

import math

import pytest

import numpy as np

from acme_classic.classes import INTERIOR, UNDEFINED, peripheral
from acme_classic.creation import make_grid
from acme_classic.model import build_world

from cutter_shapes import cutter_shapes, grid_of, measure_text, transform
from helpers import parse

METHODS = {"integrator": "verlet", "damping": "hysteretic", "timestep": "stable", "springs": "diagonal"}


def one_object(dim, body, cells):
    ext = "0 0 100 100" if dim == 2 else "0 0 0 100 100 100"
    text = f"extents {ext}\nobject a\n type {body[0]}\n mass 2.5\n youngs 1\n restitution 1\n cells {cells}\n"
    text += "".join(f" {line}\n" for line in body[1:]) + "end\n"
    return parse(text).objects[0]


def measure(dim, body, cells, cutter="exact"):
    spec = one_object(dim, body, cells)
    grid = make_grid(spec, cutter)
    n = int((grid.cell != UNDEFINED).sum())
    return n, n * grid.spacing ** dim


CIRCLE = ("circle", "center 50 50", "radius 10")
SPHERE = ("sphere", "center 50 50 50", "radius 10")
# A non-convex polygon: a square with a V cut into its top (area 100 - 35 = 65).
NOTCH = ("polygon", "vertex 40 40", "vertex 50 40", "vertex 50 50", "vertex 45 43", "vertex 40 50")


@pytest.mark.parametrize("dim,body,exact,cells,tolerance", [
    (2, CIRCLE, math.pi * 100, (10, 20, 40, 80), 0.03),
    (3, SPHERE, 4 / 3 * math.pi * 1000, (10, 20, 40), 0.07),
    (2, NOTCH, 65.0, (10, 20, 40, 80, 160), 0.03),
])
def test_thesis_cutter_converges_from_above(dim, body, exact, cells, tolerance):
    """``cutter thesis``: nodes on the outline are particles, a skin of up to
    l/2: every resolution overshoots, by less each refinement (as l)."""
    errors = [measure(dim, body, c, "thesis")[1] / exact - 1 for c in cells]
    assert all(e > 0 for e in errors), errors                  # always too big: the skin
    for coarse, fine in zip(errors, errors[1:]):
        assert fine < coarse, errors
    assert errors[-1] < tolerance, errors
    assert errors[0] > 2 * errors[-1], errors


# Every object type at two resolutions (tools/cutter_report.py prints the table):
# name -> (dim, type, shape lines, exact area or volume, cells, tolerance of cutter exact)
SHAPES = cutter_shapes()


@pytest.mark.parametrize("name", list(SHAPES))
def test_exact_cutter_has_no_skin(name):
    """``cutter exact``: the particles are the cell centres inside the shape;
    count × l^dim is within the tolerance of the true area or volume at both
    resolutions (the 30-cell circle and sphere within 3%, the egg shell within
    6% at 40 cells), and nearer than the thesis's cutter, which overshoots."""
    dim, kind, body, exact, cells_list, tolerance = SHAPES[name]
    for cells in cells_list:
        n, v = measure_text(dim, kind, body, cells, "exact")
        n_thesis, v_thesis = measure_text(dim, kind, body, cells, "thesis")
        assert abs(v / exact - 1) < tolerance, (cells, v / exact - 1)
        assert v_thesis / exact - 1 > abs(v / exact - 1), (cells, v / exact - 1, v_thesis / exact - 1)
        assert n < n_thesis


@pytest.mark.parametrize("dim", [2, 3])
def test_exact_cutter_is_unbiased(dim):
    """Over circles (spheres) placed at random against the lattice, the
    exact cutter's mean signed area (volume) error is near zero; the thesis
    cutter's is its skin, several per cent."""
    rng = np.random.default_rng(1991)
    kind = "circle" if dim == 2 else "sphere"
    errors = {"thesis": [], "exact": []}
    for _ in range(24 if dim == 2 else 8):
        r = rng.uniform(6.0, 9.0)
        centre = " ".join(f"{50 + x:.6f}" for x in rng.uniform(-0.5, 0.5, dim))
        exact = math.pi * r * r if dim == 2 else 4 / 3 * math.pi * r ** 3
        for cutter in errors:
            errors[cutter].append(measure_text(dim, kind, f" center {centre}\n radius {r:.6f}\n", 12, cutter)[1] / exact - 1)
    mean = {c: float(np.mean(e)) for c, e in errors.items()}
    assert abs(mean["exact"]) < 0.01, mean
    assert mean["thesis"] > 0.10 and mean["thesis"] > 10 * abs(mean["exact"]), mean


@pytest.mark.parametrize("name", ["notched square", "mesh octahedron", "NURBS circle r=20", "circle r=20"])
def test_mirror_and_whole_spacing_shift_give_the_same_lattice(name):
    """Rounding decides no shape: the mirror image and a copy shifted by whole
    spacings give the same count and the mirrored or shifted particles."""
    dim, kind, body, _, cells_list, _ = SHAPES[name]
    cells = cells_list[0]
    n, grid = grid_of(dim, kind, body, cells)
    pts = grid.nodes(grid.cell != UNDEFINED)[1]
    l = grid.spacing
    mirrored = grid_of(dim, kind, transform(body, lambda x: 100.0 - x), cells)[1]
    shifted = grid_of(dim, kind, transform(body, lambda x: x + 3 * l), cells)[1]
    for other, back in ((mirrored, lambda q: np.c_[100.0 - q[:, :1], q[:, 1:]]),
                        (shifted, lambda q: np.c_[q[:, :1] - 3 * l, q[:, 1:]])):
        q = back(other.nodes(other.cell != UNDEFINED)[1])
        assert len(q) == n
        assert np.allclose(np.array(sorted(map(tuple, q))), np.array(sorted(map(tuple, pts))), atol=1e-9)


def test_rounding_decides_no_shape():
    """A circle of radius 3 on 5 cells: its scan-line crossings fall exactly
    halfway between nodes, so the thesis's nearest-node rounding goes one way
    or the other by floating-point noise as the circle moves by fractions of
    a spacing (24, 28 or 32 particles); the exact cutter gives 21 every time."""
    counts = {"thesis": set(), "exact": set()}
    for shift in (0.0, 0.1, 0.25, 0.3, 0.37, 0.5, 0.77, 0.9, 13.7):
        body = f" center {50 + shift} {50 - 0.7 * shift}\n radius 3\n"
        for cutter in counts:
            counts[cutter].add(grid_of(2, "circle", body, 5, cutter)[0])
    assert len(counts["thesis"]) > 1
    assert counts["exact"] == {21}


def test_two_circles_and_two_spheres_touch_when_their_centres_are_2r_apart():
    """Approaching slowly, two objects of radius r first touch (a bumper
    spring acts) at centre distance 2r + 1 l with the thesis's cutter (its
    skin) and within l/2 of 2r with the exact one, under both contacts."""
    from cutter_shapes import first_touch
    for dim in (2, 3):
        for contact in ("peripheral", "all"):
            assert first_touch(dim, 16, "thesis", contact) == pytest.approx(1.0, abs=0.05)
            assert abs(first_touch(dim, 16, "exact", contact)) < 0.5


def test_hollow_object_by_even_odd_rule():
    """Two nested circles in one object: a ring, empty in the middle."""
    spec = one_object(2, ("circle", "center 50 50", "radius 10", "shape", "center 50 50", "radius 6"), 60)
    grid = make_grid(spec)
    filled = grid.cell != UNDEFINED
    centre = tuple(int(round((50 - o) / grid.spacing)) for o in grid.origin)
    assert not filled[centre]
    area = filled.sum() * grid.spacing ** 2
    assert area == pytest.approx(math.pi * (100 - 36), rel=0.08)


@pytest.mark.parametrize("body,dim", [(CIRCLE, 2), (SPHERE, 3), (NOTCH, 2)])
def test_shell_closed_and_classification(body, dim):
    spec = one_object(dim, body, 15)
    grid = make_grid(spec)
    assert all(len(seeds) >= 1 for seeds in grid.seeds)
    cell = grid.cell
    # Every filled cell missing an axial neighbour is peripheral, and the
    # grid's border holds no interior cell (the fill never leaked).
    import numpy as np
    padded = np.pad(cell != UNDEFINED, 1)
    for axis in range(dim):
        for step in (-1, 1):
            nb = np.roll(padded, step, axis)[tuple(slice(1, -1) for _ in range(dim))]
            assert not ((cell == INTERIOR) & ~nb).any()
    for axis in range(dim):
        for end in (0, -1):
            assert not (np.take(cell, end, axis=axis) == INTERIOR).any()


def test_defining_objects_lists_and_masses():
    scene = parse("extents 0 0 0 100 100 100\nobject a\n type sphere\n mass 2.5\n youngs 4\n"
                  " restitution 0.5\n cells 8\n center 50 50 50\n radius 10\nend\n")
    world = build_world(scene, METHODS)
    assert not world.has_nodes                 # the model alone: nodes are made when asked
    world.make_nodes()
    (obj,) = list(world.objects)
    particles = list(obj.particles())
    # the doubly linked particle list
    assert particles[0].prev is None and particles[-1].next is None
    assert all(p.next.prev is p for p in particles[:-1])
    assert obj.n_particles == len(particles)
    # mass of a particle = object mass / particle count; they add up
    assert sum(p.mass for p in particles) == pytest.approx(2.5, rel=1e-12)
    # peripheral list holds exactly the peripheral particles
    peripherals = list(obj.peripherals())
    assert len(peripherals) == obj.n_peripheral
    assert {p.id for p in peripherals} == {p.id for p in particles if peripheral(p.cls)}
    # neighbour pointers are mutual and the spring lengths are l (axial) / l·√2, l·√3
    l = obj.spacing
    assert l == pytest.approx(20 / 8)
    for p in particles:
        for d, q in enumerate(p.neighbours):
            if q is not None:
                assert q.neighbours[d ^ 1] is p and q.springs[d ^ 1] is p.springs[d]
                order = sum(1 for o in obj.directions[d] if o)
                assert p.springs[d].rest == pytest.approx(l * math.sqrt(order))
        # interior particles have all six axial neighbours
        if not peripheral(p.cls):
            assert all(q is not None for q in p.neighbours[:6])
    # spring constant (5.1) for the bumpers; k_extn = k_comp / e² (5.9)
    assert obj.material.bumper_comp == pytest.approx(4 * l)
    s = next(obj.springs())
    assert s.k_extn == pytest.approx(s.k_comp / 0.25)


def test_axial_lattice_has_thesis_springs():
    scene = parse("extents 0 0 100 100\nobject a\n type circle\n mass 1\n youngs 3\n restitution 1\n"
                  " cells 10\n center 50 50\n radius 10\nend\n")
    world = build_world(scene, dict(METHODS, springs="axial"))
    world.make_nodes()
    (obj,) = list(world.objects)
    assert len(obj.directions) == 4
    assert all(s.k_comp == pytest.approx(3 * obj.spacing) for s in obj.springs())


def test_spin_gives_rigid_rotation_velocities():
    scene = parse("extents 0 0 100 100\nobject a\n type circle\n mass 1\n youngs 3\n restitution 1\n"
                  " cells 10\n center 50 50\n radius 10\n velocity 1 2\n spin 0.5\nend\n")
    world = build_world(scene, METHODS)
    world.make_nodes()
    for p in world.particles():
        rx, ry = p.pos[0] - 50, p.pos[1] - 50
        assert p.vel[0] == pytest.approx(1 - 0.5 * ry, abs=1e-9)
        assert p.vel[1] == pytest.approx(2 + 0.5 * rx, abs=1e-9)
