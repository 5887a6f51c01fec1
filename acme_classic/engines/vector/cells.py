"""The numpy engine's cell hash (ch. 3: the voxels' job, done with cells of
the search's own size): particles binned into cubes of side ``size``, so
the pairs closer than it are found among each cell and its 3^dim − 1
neighbours.  The point contacts (``contacts``) and the smoothed bumpers
(``field``, and its compiled search) share it.

    cells = binned(q, nodes, lo, size)          # nodes sorted by cell
    i, j = cells.pairs()                        # every pair of neighbouring-cell nodes, both ways
"""

from dataclasses import dataclass

import numpy as np


@dataclass
class Binned:
    """Nodes sorted by cell: ``key`` (n,) their cells' keys, ``node`` (n,)
    the nodes in that order, ``offsets`` (3^dim,) the keys' steps to the
    neighbouring cells and the cell itself, ``count`` how many keys there
    can be (a table of that size indexes them)."""

    key: np.ndarray
    node: np.ndarray
    offsets: np.ndarray
    count: int

    def pairs(self):
        """(i, j) indices into ``node``: every node with every node of its cell
        and of its neighbouring cells (itself included, each pair both ways),
        i in order, then the cells in ``offsets`` order, then j in order."""
        target = (self.key[:, None] + self.offsets[None, :]).ravel()
        lo = np.searchsorted(self.key, target, side="left")
        count = np.searchsorted(self.key, target, side="right") - lo
        i = np.repeat(np.repeat(np.arange(len(self.key)), len(self.offsets)), count)
        within = np.arange(len(i)) - np.repeat(np.cumsum(count) - count, count)
        return i, np.repeat(lo, count) + within


def binned(q, nodes, lo, size):
    """``nodes`` binned into cells of side ``size`` from the corner ``lo``
    (positions ``q``, (dim, G)), sorted by cell (stable: node order within one)."""
    dim = q.shape[0]
    cells = np.floor((q[:, nodes].T - np.asarray(lo)) / size).astype(np.int64)
    cells -= cells.min(axis=0)
    span = cells.max(axis=0) + 3
    strides = np.cumprod(np.concatenate(([1], span[:-1])))
    key = (cells + 1) @ strides
    order = np.argsort(key, kind="stable")
    offsets = np.array(np.meshgrid(*[(-1, 0, 1)] * dim, indexing="ij")).reshape(dim, -1).T @ strides
    return Binned(key[order], nodes[order], offsets, int(np.prod(span)))
