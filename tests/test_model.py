"""model.py: the world build (ch. 2 for every object, the object list, d_t,
the start checks) and the particle nodes made on demand."""

import pytest

from acme_classic import methods
from acme_classic.classes import peripheral
from acme_classic.errors import SceneError
from acme_classic.model import build_world, check_memory

from helpers import circle, parse, scene_text

TWO = scene_text([circle("a", (12, 20), 4, cells=8), circle("b", (28, 20), 3, cells=10, youngs=500)])


def test_build_world_defines_every_object_in_order():
    world = build_world(parse(TWO), {})
    a, b = list(world.objects)
    assert (a.name, a.id, b.name, b.id) == ("a", 0, "b", 1)
    assert a.first_pid == 0 and b.first_pid == a.n_particles
    assert world.d_t == max(a.spacing, b.spacing) == 1.0           # the largest spacing (ch. 3)
    assert b.material.youngs == 500 and b.material.bumper_comp == pytest.approx(500 * b.spacing)
    assert world.methods == methods.defaults()                     # a partial dict, completed
    assert not world.has_nodes and world.voxels is None            # what it is, not what it does


@pytest.mark.parametrize("contact", ["peripheral", "all"])
def test_make_nodes_files_the_particles_that_can_touch_once(contact):
    """The voxel lists hold the peripheral particles (the thesis), or every
    particle under ``contact all``."""
    world = build_world(parse(TWO), {"springs": "axial", "contact": contact})
    world.make_nodes()
    ids = [p.id for p in world.particles()]
    assert ids == list(range(world.particle_count()))
    counts = world.voxels.count()
    for p in world.particles():
        assert counts.get(p.id, 0) == (1 if peripheral(p.cls) or contact == "all" else 0)
    assert all(len(p.neighbours) == 4 for p in world.particles())


@pytest.mark.parametrize("a,b,words", [
    ((12, 20), (17.9, 20), "closer than the collision tolerance"),    # shapes 0.1 l into each other,
                                                                       # particles 0.9 l apart: compressed bumpers
    ((12, 20), (16, 20), "lies inside"),                               # overlapping shapes
])
def test_objects_that_start_in_contact_are_errors(a, b, words):
    text = scene_text([circle("a", a, 3, cells=6), circle("b", b, 3, cells=6)])
    with pytest.raises(SceneError) as exc:
        build_world(parse(text), {})
    assert words in str(exc.value) and str(exc.value).startswith("scene.dat:")


def test_outside_the_extents_and_too_big_for_memory():
    with pytest.raises(SceneError, match="outside the extents"):
        build_world(parse(scene_text([circle("a", (2, 20), 4)])), {})
    scene = parse(scene_text([circle("a", (20, 20), 4, cells=2000)]))
    with pytest.raises(SceneError, match="more than this machine's") as exc:
        check_memory(scene, 10 ** 9, "numpy")
    assert exc.value.line == scene.objects[0].lines["cells"]


def test_unknown_method_is_refused():
    with pytest.raises(KeyError):
        methods.complete({"integrator": "verlet", "colour": "red"})
