"""acme_classic: ACME, "A Collision Modeling Environment" (Younkin 1991).

Objects are particle lattices joined by springs.  The package follows the
thesis chapter by chapter, one model and two steppers over it:

    scene.py       the data file (SPEC §1); methods.py the 1991 choices and their fixes
    creation.py    ch. 2 creating particle systems (grid, shell, seed, fill)
    shapes/        ch. 2 one module per object type of Table I
    objects.py     ch. 2 defining objects: objects, the object list, particle nodes
    materials.py   ch. 5 constants of an object: k = Y·l (5.1), k_extn = k/e² (5.9)
    classes.py     the particle classifications, one encoding for nodes and arrays
    model.py       what a world is: objects, d_t, the start checks
    state.py       what it is doing: a run's counters, each object's activity
    voxels.py      ch. 3 collision detection: voxel lists, the collision list
    timestep.py    ch. 4 timestep computation
    laws.py        ch. 5 every force law, scalar and array twin
    forces.py      ch. 5 computing forces over the linked lists
    fracture.py    ch. 5 dents, fractures, separation, redefinition
    engines/       the steppers: linked.py (the lists), vector/ (numpy), base.py
    frames.py      ch. 6 frame files and stats
    simulation.py  the run loop;  cli.py acme-sim
    observer.py    the hooks engines call;  trace.py acme-sim --trace prints them
    animate.py     acme-animate (the only module that imports Pillow)
"""

__version__ = "0.1.0"
