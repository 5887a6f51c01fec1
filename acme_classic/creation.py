"""Chapter 2, "Creating Particle Systems": the cookie-cutter grid, the
scan-line shell, the ray-parity seed and the flood fill.

Steps, as the thesis gives them:

1. **Grid.**  A grid exactly the size of the object's extents, ``cells`` cells
   along the largest extent; the other axes get as many cells of the same size
   as cover their extent (the grid is centred on it).  Grid nodes are the
   candidate particles, spaced l = largest extent / cells apart; l is the
   initial spring length.  Every cell starts ``UNDEFINED``.
2. **Shell.**  Every row of grid nodes is a horizontal scan-line, every column
   a vertical one (and in 3D every depth line a depth scan-line).  Where a
   scan-line meets the shape's boundary, the crossing is rounded to the
   nearest node, which becomes ``PERIPHERAL``.  Because every row and every
   column is used and the grid matches the extents, the shell is closed.
3. **Seed.**  A cell is inside when a ray from it to infinity (along +x)
   crosses the boundary an odd number of times.
4. **Flood fill** from the seed, 4-connected in 2D and 6-connected in 3D,
   stopping at the shell: the filled cells become ``INTERIOR``.
5. **Several shapes** (``shape`` lines): each shape gets its own shell and
   fill; a cell is a particle when it lies on any shape's shell or inside an
   odd number of shapes (even-odd rule), so a shape inside another makes a
   hollow object like the thesis's egg shell.

Deviation: the thesis seeds one flood fill per shape.  A shell can cut the
interior of a non-convex shape into pieces at a narrow neck, and one seed
would then leave a piece empty, so every undefined cell the parity test puts
inside and no fill has reached yet seeds a fill of its own.  The parity test
for a whole grid row costs one scan-line's crossings.

Deviation: the parity ray counts crossings with the shape's boundary itself
(the same crossings that made the shell) rather than runs of shell cells,
whose count is ambiguous where the shell runs along the ray.
"""

import bisect
import itertools
import math
from dataclasses import dataclass

import numpy as np

from .shapes import MODULES

from .classes import INTERIOR, PERIPHERAL, UNDEFINED  # the grid cells, in the shared encoding


class ShellLeak(Exception):
    """The shell has a gap: the flood fill reached the grid's border."""


@dataclass
class Grid:
    """The cookie-cutter grid of one object.

    ``origin`` is the position of node (0, 0[, 0]); node ``idx`` sits at
    ``origin + idx * spacing``.  ``cell`` holds UNDEFINED/PERIPHERAL/INTERIOR
    per node, shape ``shape`` (nodes per axis).
    """

    origin: tuple
    spacing: float
    cell: np.ndarray
    shell_of_shape: list = None     # per shape: boolean shell mask
    seeds: list = None              # per shape: seed indices used

    @property
    def dim(self):
        return self.cell.ndim

    def position(self, idx):
        return tuple(o + i * self.spacing for o, i in zip(self.origin, idx))

    def nodes(self, which):
        """Indices (a tuple of arrays) and positions (n, dim) of the nodes
        where ``which`` holds, in C order: the particle order."""
        idx = np.nonzero(which)
        pos = np.stack([o + i * self.spacing for o, i in zip(self.origin, idx)], axis=1)
        return idx, pos


def object_bounds(obj):
    """Extents of all of an object's shapes together."""
    module = MODULES[obj.type]
    los, his = zip(*(module.bounds(s) for s in obj.shapes))
    dim = len(los[0])
    return (tuple(min(lo[a] for lo in los) for a in range(dim)),
            tuple(max(hi[a] for hi in his) for a in range(dim)))


def grid_shape(obj):
    """Nodes per axis, origin and spacing of the object's grid (step 1)."""
    lo, hi = object_bounds(obj)
    extent = [h - l for l, h in zip(lo, hi)]
    spacing = max(extent) / obj.cells
    counts, origin = [], []
    for axis, ext in enumerate(extent):
        n = obj.cells if ext == max(extent) else max(1, math.ceil(ext / spacing - 1e-9))
        centre = 0.5 * (lo[axis] + hi[axis])
        counts.append(n + 1)
        origin.append(centre - 0.5 * n * spacing)
    return tuple(counts), tuple(origin), spacing


def _lines(counts, axis):
    """Index tuples of the other axes, one per scan-line along ``axis``."""
    return itertools.product(*(range(n) for a, n in enumerate(counts) if a != axis))


def _node(line, axis, i):
    idx = list(line)
    idx.insert(axis, i)
    return tuple(idx)


def make_shell(module, shape, counts, origin, spacing):
    """Step 2: the scan-line shell of one shape, a boolean mask."""
    dim = len(counts)
    shell = np.zeros(counts, dtype=bool)
    for axis in range(dim):
        others = [a for a in range(dim) if a != axis]
        for line in _lines(counts, axis):
            fixed = [origin[a] + j * spacing for a, j in zip(others, line)]
            for x in module.crossings(shape, axis, fixed):
                n = int(round((x - origin[axis]) / spacing))
                if 0 <= n < counts[axis]:
                    shell[_node(line, axis, n)] = True
    for point in getattr(module, "extra_shell", lambda s: [])(shape):
        idx = tuple(int(round((p - o) / spacing)) for p, o in zip(point, origin))
        if all(0 <= i < n for i, n in zip(idx, counts)):
            shell[idx] = True
    return shell


def flood_fill(shell, seed, filled):
    """Step 4: fill from ``seed`` through 4/6-connected neighbours, stopping at
    the shell.  Marks ``filled`` in place; returns False if the fill reached the
    grid's border (the shell was not closed)."""
    counts = shell.shape
    dim = len(counts)
    stack = [seed]
    filled[seed] = True
    closed = True
    while stack:
        idx = stack.pop()
        for axis in range(dim):
            for step in (-1, 1):
                j = idx[axis] + step
                if not 0 <= j < counts[axis]:
                    closed = False          # walked off the grid: a leak
                    continue
                nb = idx[:axis] + (j,) + idx[axis + 1:]
                if not shell[nb] and not filled[nb]:
                    filled[nb] = True
                    stack.append(nb)
    return closed


def fill_shape(module, shape, shell, origin, spacing):
    """Steps 3-4 for one shape: find seeds by ray parity and flood-fill from
    each.  Returns (interior mask, seeds)."""
    counts = shell.shape
    filled = np.zeros(counts, dtype=bool)
    seeds = []
    parity = getattr(module, "parity_crossings", module.crossings)
    for line in _lines(counts, 0):
        fixed = [origin[a] + j * spacing for a, j in zip(range(1, len(counts)), line)]
        ray = sorted(parity(shape, 0, fixed))
        if not ray:
            continue
        for i in range(counts[0]):
            idx = (i,) + tuple(line)
            if shell[idx] or filled[idx]:
                continue
            x = origin[0] + i * spacing
            beyond = len(ray) - bisect.bisect_right(ray, x)   # crossings from x to +inf
            if beyond % 2 == 1:                               # odd: inside, a seed
                seeds.append(idx)
                if not flood_fill(shell, idx, filled):
                    raise ShellLeak(f"the shape is not closed: the flood fill from cell {idx} leaked out of the grid")
    return filled, seeds


def make_grid(obj):
    """Steps 1-5 for an object: the classified cookie-cutter grid."""
    module = MODULES[obj.type]
    counts, origin, spacing = grid_shape(obj)
    any_shell = np.zeros(counts, dtype=bool)
    parity = np.zeros(counts, dtype=np.int32)
    shells, all_seeds = [], []
    for shape in obj.shapes:
        shape.grid_spacing = spacing            # spline shapes sample points at this spacing
        band = getattr(module, "band_shell", lambda *a: None)(shape, counts, origin, spacing)
        try:
            if band is None:
                raise ShellLeak("no band shell")
            shell = band
            interior, seeds = fill_shape(module, shape, shell, origin, spacing)
        except ShellLeak:
            shell = make_shell(module, shape, counts, origin, spacing)
            interior, seeds = fill_shape(module, shape, shell, origin, spacing)
        any_shell |= shell
        parity += interior
        shells.append(shell)
        all_seeds.append(seeds)
    filled = any_shell | (parity % 2 == 1)
    cell = np.where(filled, INTERIOR, UNDEFINED).astype(np.int8)
    cell[any_shell] = PERIPHERAL
    # A particle that lacks a neighbour on some axis is on the edge of the
    # object whatever made it: peripheral (ch. 5: a peripheral particle "does
    # not have springs connecting it to neighbors in all six directions").
    exposed = np.zeros(counts, dtype=bool)
    padded = np.pad(filled, 1, constant_values=False)
    for axis in range(len(counts)):
        for step in (-1, 1):
            shifted = np.roll(padded, step, axis=axis)[tuple(slice(1, -1) for _ in counts)]
            exposed |= filled & ~shifted
    cell[exposed] = PERIPHERAL
    return Grid(origin=origin, spacing=spacing, cell=cell, shell_of_shape=shells, seeds=all_seeds)


def estimate_particles(obj):
    """Upper bound on the particle count (grid nodes), without building the grid."""
    counts, _, _ = grid_shape(obj)
    return int(np.prod(counts, dtype=np.float64))
