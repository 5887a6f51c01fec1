"""creation.py and objects.py (ch. 2): discretised areas and volumes converge,
the shell is closed, the lists are what "Defining Objects" describes."""

import math

import pytest

from acme_classic.classes import INTERIOR, UNDEFINED, peripheral
from acme_classic.creation import make_grid
from acme_classic.model import build_world

from helpers import parse

METHODS = {"integrator": "verlet", "damping": "hysteretic", "timestep": "stable", "springs": "diagonal"}


def one_object(dim, body, cells):
    ext = "0 0 100 100" if dim == 2 else "0 0 0 100 100 100"
    text = f"extents {ext}\nobject a\n type {body[0]}\n mass 2.5\n youngs 1\n restitution 1\n cells {cells}\n"
    text += "".join(f" {line}\n" for line in body[1:]) + "end\n"
    return parse(text).objects[0]


def measure(dim, body, cells):
    spec = one_object(dim, body, cells)
    grid = make_grid(spec)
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
def test_area_and_volume_converge(dim, body, exact, cells, tolerance):
    errors = [abs(measure(dim, body, c)[1] / exact - 1) for c in cells]
    for coarse, fine in zip(errors, errors[1:]):
        assert fine < coarse, errors          # every refinement is better
    assert errors[-1] < tolerance, errors
    assert errors[0] > 2 * errors[-1], errors  # and the convergence is real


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
