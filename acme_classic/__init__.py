"""acme_classic: ACME, "A Collision Modeling Environment" (Younkin 1991).

Objects are particle lattices joined by springs.  The package follows the
thesis chapter by chapter, flat at the root, one model and two steppers over
it; the commands and the editor sit on top (docs/architecture.md is the map):

    scene.py        the scene file (docs/FORMATS.md); methods.py the 1991 choices and their fixes
    creation.py     ch. 2 creating particle systems (grid, shell, seed, fill)
    shapes/         ch. 2 one module per object type of Table I
    objects.py      ch. 2 defining objects: objects, the object list, particle nodes
    materials.py    ch. 5 constants of an object: k = Y·l (5.1), k_extn = k/e² (5.9)
    classes.py      the particle classifications, one encoding for nodes and arrays
    model.py        what a world is: objects, d_t, the start checks
    state.py        what it is doing: a run's records, each object's activity, a force summary
    voxels.py       ch. 3 collision detection: voxel lists, the collision list
    contact.py      ch. 3, (5.2)-(5.3) the laws of contact: point bumpers, the smoothed body
    timestep.py     ch. 4 timestep computation
    laws.py         ch. 5 every force law, scalar and array twin
    fracture.py     ch. 5 dents, fractures, separation, redefinition
    friction.py     ch. 7 the friction module's laws
    resolution.py   ch. 7 cells auto: the grid from the accuracy asked for
    sleep.py        sleeping objects;  checks.py the run's stops and warnings
    checkpoint.py   a run's records at its last frame (acme-sim --resume)
    engines/        the steppers over the model, behind base.py's interface:
      linked/       the thesis's lists: engine.py, forces.py (internal springs), bumpers.py (external forces)
      vector/       the same on numpy arrays (compiled/: the numba kernels)
    simulation.py   the run loop
    frames.py       ch. 6 frame files and stats;  outputs.py where a command may write
    animate.py      ch. 6 the GIF (the only module that imports Pillow);  export.py XYZ and VTK
    observer.py     the hooks engines call;  trace.py, figure5.py, printed.py: acme-sim --trace
    errors.py       the errors a user sees, one line each
    commands/       acme-sim, acme-animate, acme-export, acme-sweep: their options, progress, --plan
    edit/           acme-edit, the scene editor in the browser (ch. 7)
    api.py          the Python API below: Scene, run, load, Run, Simulation (docs/api.md)

From Python (docs/api.md is the how-to; each name's docstring its reference):

    import acme_classic as acme
    scene = acme.Scene.from_file("input/figure7_circles.dat")
    run = acme.run(scene.with_values({"*.cells": 12}), frames=11)   # the frames in memory
    run.times, run.positions(10), run.stats["kinetic"], run.measures()
    acme.run(scene, "out/f7")           # the folder acme-sim -o out/f7 writes, byte for byte
    acme.load("out/f7").positions(10)   # a run folder, finished or running
    sim = acme.Simulation(scene)        # by hand: sim.advance(0.5); sim.state.pos
"""

from .version import __version__

__all__ = ["Scene", "run", "load", "Run", "Simulation", "SceneError", "UnstableError", "OutputError",
           "__version__"]

_API = {"Scene", "run", "load", "Run", "Simulation", "SceneError", "UnstableError", "OutputError"}


def __getattr__(name):
    """The API's names, imported when first asked for: ``import acme_classic``
    stays light (the commands import its modules without the engines)."""
    if name in _API:
        from . import api
        return getattr(api, name)
    raise AttributeError(f"module 'acme_classic' has no attribute '{name}'")


def __dir__():
    return sorted(set(globals()) | _API)
