"""The numpy engine (``--engine numpy``, the default), in rooms:

    layout.py    the objects' grids as lattices: segments of flat arrays (the array glossary)
    contacts.py  collision detection (ch. 3), bumper springs (5.2)-(5.4), walls
    springs.py   the spring pass (5.7)-(5.8): chunks, threads, dents and fractures
    bridge.py    the particle nodes, and fractures through the literal fracture code
    engine.py    VectorEngine: the interval (update, forces, kick, marking), measurements
"""

from .engine import VectorEngine

__all__ = ["VectorEngine"]
