"""The linked engine (``--engine linked``): the thesis's lists, walked
literally, the readable reference that ``--trace`` follows.

    engine.py    LinkedEngine: one time interval in the thesis's order
    forces.py    ch. 5 the internal springs over the particle lists
    bumpers.py   ch. 5 the external forces: bumper springs (both contact methods) and walls

Its twin is ``engines/vector/``, the same model on arrays; the laws both
call are ``laws`` and ``contact``.
"""

from .engine import LinkedEngine

__all__ = ["LinkedEngine"]
