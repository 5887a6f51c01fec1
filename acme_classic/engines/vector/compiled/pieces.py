"""The separation test and the redefinition walk (thesis ch. 5, Figure 6)
compiled: the pieces of one object as the connected components of its
living springs, by union-find (``engines/vector/fracture.py`` says what
the answer is and holds the numpy path's twin).

"The testing for a broken object could also be done in parallel as well as
the redefinition of broken objects." (thesis, ch. 7)  One object's walk is
a few passes over its nodes; the objects broken in one interval are few, so
one thread an object (the loop over nodes is what costs, and it is
linear).
"""

import numpy as np

from .jit import jit


@jit
def _find(parent, i):
    while parent[i] != i:
        parent[i] = parent[parent[i]]           # path halving
        i = parent[i]
    return i


@jit
def components(nodes, alive, shifts, member):
    """Labels (n,) of the object's ``nodes`` (sorted): for each node, the
    index in ``nodes`` of the first node of its component (the smallest),
    over the springs alive between two nodes of ``member`` (a mask over the
    nodes: all of them, or the peripheral ones for the thesis's walk; a node
    outside the mask is its own component)."""
    n = len(nodes)
    parent = np.arange(n)
    for d in range(shifts.shape[0]):
        s = shifts[d]
        j = 0
        for i in range(n):                      # the other ends run in order: one pointer follows them
            if not member[i]:
                continue
            g = nodes[i]
            if not alive[d, g]:
                continue
            h = g + s
            while j < n and nodes[j] < h:
                j += 1
            if j >= n or nodes[j] != h or not member[j]:
                continue
            a, b = _find(parent, i), _find(parent, j)
            if a != b:
                if a < b:
                    parent[b] = a
                else:
                    parent[a] = b
    out = np.empty(n, np.int64)
    for i in range(n):
        out[i] = _find(parent, i)
    return out
