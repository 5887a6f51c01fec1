"""acme_classic: ACME, "A Collision Modeling Environment" (Younkin 1991).

Objects are particle lattices joined by springs.  The package follows the
thesis chapter by chapter:

    scene.py       the data file (SPEC §1)
    creation.py    ch. 2 creating particle systems (grid, shell, seed, fill)
    shapes/        ch. 2 one module per object type of Table I
    objects.py     ch. 2 defining objects: particle nodes, object list
    voxels.py      ch. 3 collision detection
    timestep.py    ch. 4 timestep computation
    forces.py      ch. 5 computing forces, energy loss
    fracture.py    ch. 5 dents, fractures, separation, redefinition
    engines/       the steppers (linked lists; numpy)
    frames.py      ch. 6 frame files and stats
    simulation.py  the run loop
    cli.py         acme-sim
"""

__version__ = "0.1.0"
