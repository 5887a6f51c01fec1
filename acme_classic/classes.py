"""Particle classifications (thesis ch. 2, ch. 3 and ch. 5 "Marking Newly
Affected Particles"): one encoding, shared by the cookie-cutter grids, the
linked engine's particle nodes and the numpy engine's arrays.

A grid cell is ``UNDEFINED`` (outside the object; in the numpy engine's
arrays, a node with no particle), ``PERIPHERAL`` (on the edge) or
``INTERIOR``.  Once objects move, a particle is also ``COLLIDING`` (the
thesis's "colliding peripheral": in a collision pair list; under ``contact
all`` an interior particle can be ``COLLIDING_INTERIOR``), ``AFFECTED_*``
(internal forces act on it) or, while neighbours of affected particles are
being marked, ``AFFECTED_*_TEMP``.

The codes are small integers chosen so that the two questions every engine
asks are arithmetic, the same expression for one particle and for an array:

    peripheral(c)  ==  c odd          (c & 1)
    affected(c)    ==  c >= COLLIDING

``NAME`` gives the thesis's words for traces.
"""

UNDEFINED = 0                    # grid: outside; arrays: an empty node
PERIPHERAL = 1
INTERIOR = 2
AFFECTED_PERIPHERAL_TEMP = 3     # marked this interval; affected from the next one
AFFECTED_INTERIOR_TEMP = 4
COLLIDING = 5                    # "colliding peripheral": in a collision pair list
AFFECTED_INTERIOR = 6
AFFECTED_PERIPHERAL = 7
COLLIDING_INTERIOR = 8           # contact all: an interior particle in a collision pair list

NAME = {
    UNDEFINED: "undefined",
    PERIPHERAL: "peripheral",
    INTERIOR: "interior",
    AFFECTED_PERIPHERAL_TEMP: "affected peripheral temporary",
    AFFECTED_INTERIOR_TEMP: "affected interior temporary",
    COLLIDING: "colliding peripheral",
    AFFECTED_INTERIOR: "affected interior",
    AFFECTED_PERIPHERAL: "affected peripheral",
    COLLIDING_INTERIOR: "colliding interior",
}

# Unaffected class -> its affected (and temporary) counterpart.
AFFECTED_OF = {PERIPHERAL: AFFECTED_PERIPHERAL, INTERIOR: AFFECTED_INTERIOR}
TEMPORARY_OF = {PERIPHERAL: AFFECTED_PERIPHERAL_TEMP, INTERIOR: AFFECTED_INTERIOR_TEMP}
SETTLED_OF = {AFFECTED_PERIPHERAL_TEMP: AFFECTED_PERIPHERAL, AFFECTED_INTERIOR_TEMP: AFFECTED_INTERIOR}
# A colliding particle whose collision ended: still affected.
RELEASED_OF = {COLLIDING: AFFECTED_PERIPHERAL, COLLIDING_INTERIOR: AFFECTED_INTERIOR}
# An affected or colliding particle made unaffected again (``sleep on``: its object fell asleep).
UNAFFECTED_OF = {AFFECTED_PERIPHERAL: PERIPHERAL, AFFECTED_INTERIOR: INTERIOR, AFFECTED_PERIPHERAL_TEMP: PERIPHERAL,
                 AFFECTED_INTERIOR_TEMP: INTERIOR, COLLIDING: PERIPHERAL, COLLIDING_INTERIOR: INTERIOR}
# An interior particle a fracture exposed (ch. 5): the peripheral class of the same standing.
EXPOSED_OF = {INTERIOR: PERIPHERAL, AFFECTED_INTERIOR: AFFECTED_PERIPHERAL,
              AFFECTED_INTERIOR_TEMP: AFFECTED_PERIPHERAL_TEMP, COLLIDING_INTERIOR: COLLIDING}


def peripheral(c):
    """On the edge of its object: a particle's class or an integer array of them."""
    return (c & 1) == 1


def affected(c):
    """Colliding or affected (internal forces act on it); scalar or array."""
    return c >= COLLIDING


def colliding(c):
    """In a collision pair list (peripheral or interior); scalar or array."""
    return (c == COLLIDING) | (c == COLLIDING_INTERIOR)


def colliding_of(peripheral_):
    """The colliding class of a particle that is (or is not) peripheral."""
    return COLLIDING if peripheral_ else COLLIDING_INTERIOR
