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

The steps above are ``cutter thesis``.  Rounding every crossing to the
nearest node puts the nodes on the outline (and up to half a spacing outside
it) into the object: every object carries a skin of up to l/2, its particle
count × l^dim overshoots the area or volume by the skin's share (a 30-cell
sphere by 9%), and since bumpers act out to d_t = l its contact surface sits
up to a whole spacing outside the shape.

Deviation (``cutter exact``, the default): the same steps on a grid whose
nodes are the centres of its cells, so each particle stands for one cell of
volume l^dim:

1. **Grid.**  ``cells`` cells along the largest extent, exactly covering it;
   the other axes get as many cells of the same size as cover their extent
   (centred).  Node (0, 0[, 0]) is the centre of the first cell.
2. **Shell.**  Along every scan-line each crossing is rounded *inward*, to
   the nearest node on the inside of the boundary (``inward_node``); a node
   is on the boundary when it is within ``ON_BOUNDARY``·l of it, and then it
   counts as inside whichever way the shape is mirrored or shifted.  The
   shell nodes are then the inside nodes that have an outside neighbour.
3. **Seed**, 4. **flood fill**, 5. **several shapes**: as above, with the
   ray parity evaluated for every node (one scan-line's crossings per row).

The particles are then the cell centres inside the shape: count × l^dim
converges to the area or volume with no outward bias, the outer layer lies
about l/2 inside the outline, and two objects whose outer layers are d_t = l
apart touch where their shapes meet (two spheres of radius r when their
centres are 2r apart).  Spline shapes get a grid sized by their own extents
(``bounds_exact``), not by their control points' hull.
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


ON_BOUNDARY = 1e-7      # a node this close to the boundary (per spacing) is on it: inside


def object_bounds(obj, cutter="exact"):
    """Extents of all of an object's shapes together (``cutter exact``: the
    shapes' own extents; ``thesis``: what bounds them, a spline's control hull)."""
    module = MODULES[obj.type]
    bounds = getattr(module, "bounds_exact", module.bounds) if cutter == "exact" else module.bounds
    los, his = zip(*(bounds(s) for s in obj.shapes))
    dim = len(los[0])
    return (tuple(min(lo[a] for lo in los) for a in range(dim)),
            tuple(max(hi[a] for hi in his) for a in range(dim)))


def grid_shape(obj, cutter="exact"):
    """Nodes per axis, origin and spacing of the object's grid (step 1):
    ``thesis``, the nodes of n cells (n + 1 a side, the outer ones on the
    extents); ``exact``, the centres of n cells."""
    lo, hi = object_bounds(obj, cutter)
    extent = [h - l for l, h in zip(lo, hi)]
    spacing = max(extent) / obj.cells
    nodes_of = (lambda n: n + 1) if cutter == "thesis" else (lambda n: n)
    counts, origin = [], []
    for axis, ext in enumerate(extent):
        n = obj.cells if ext == max(extent) else max(1, math.ceil(ext / spacing - 1e-9))
        centre = 0.5 * (lo[axis] + hi[axis])
        counts.append(nodes_of(n))
        origin.append(centre - 0.5 * (nodes_of(n) - 1) * spacing)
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


def inward_node(x, entering, origin, spacing):
    """``cutter exact``, step 2: the node a scan-line crossing at ``x`` is
    rounded to, the nearest one on the inside (up the line where the line
    enters the shape, down it where the line leaves), as an index.  A node
    within ON_BOUNDARY·l of the crossing is on the boundary and is it."""
    u = (x - origin) / spacing
    return math.ceil(u - ON_BOUNDARY) if entering else math.floor(u + ON_BOUNDARY)


def ray_crossings(module):
    """The crossings function ``cutter exact`` uses: a line's crossings with
    the shape itself (for spline shapes, with its sampled points joined)."""
    return getattr(module, "ray_crossings", module.crossings)


def inside_mask(module, shape, counts, origin, spacing):
    """``cutter exact``, step 3 for every node: the ray parity along +x, one
    scan-line's crossings per grid row.  A node on the boundary (within
    ON_BOUNDARY·l) is inside: the row is looked at just left and just right of
    each node, and the ray just either side of it on the other axes (at
    offsets in the irrational ratio 1 : √2, so no ray runs along an edge).

    The crossings are asked row by row; the parities of all rows are then
    counted together (a node's count is the crossings beyond it, ``c > x``)."""
    dim = len(counts)
    tol = ON_BOUNDARY * spacing
    xs = origin[0] + np.arange(counts[0]) * spacing
    probes = np.concatenate([xs - tol, xs + tol])          # each node looked at just left and just right
    offsets = list(itertools.product(*((-tol * f, tol * f) for f in (1.0, math.sqrt(2.0))[:dim - 1])))
    crossings = ray_crossings(module)
    fixed = []
    for line in _lines(counts, 0):
        base = [origin[a] + j * spacing for a, j in zip(range(1, dim), line)]
        fixed += [[b + o for b, o in zip(base, off)] for off in offsets]
    many = getattr(module, "ray_crossings_many", None)          # a shape that meets many lines at once
    rays = many(shape, 0, np.array(fixed)) if many else [crossings(shape, 0, f) for f in fixed]
    width = max((len(r) for r in rays), default=0)
    inside = np.zeros(counts, dtype=bool)
    if width == 0:
        return inside
    table = np.full((len(rays), width), -np.inf)            # padding is never beyond a node
    for k, ray in enumerate(rays):
        table[k, :len(ray)] = ray
    per_line = len(offsets)
    block = max(per_line, (1 << 22) // (width * len(probes)) // per_line * per_line)
    rows = inside.reshape(counts[0], -1)                     # column m: the m-th line in C order
    for first in range(0, len(rays), block):
        part = table[first:first + block]
        beyond = (part[:, :, None] > probes[None, None, :]).sum(axis=1)     # (rays, 2·nx)
        odd = (beyond % 2 == 1).reshape(-1, per_line, 2, counts[0]).any(axis=(1, 2))   # (lines, nx)
        start = first // per_line
        rows[:, start:start + len(odd)] = odd.T
    return inside


def scanline_shell(inside):
    """``cutter exact``, step 2: along every scan-line the first and last node
    of each run of inside nodes (each crossing rounded inward, to the
    ``inward_node``), i.e. the inside nodes with an outside neighbour."""
    shell = np.zeros(inside.shape, dtype=bool)
    for axis in range(inside.ndim):
        before = [slice(None)] * inside.ndim
        after = [slice(None)] * inside.ndim
        before[axis], after[axis] = slice(None, -1), slice(1, None)
        before, after = tuple(before), tuple(after)
        outside_next = np.ones(inside.shape, dtype=bool)     # past the grid's border: outside
        outside_next[before] = ~inside[after]
        outside_prev = np.ones(inside.shape, dtype=bool)
        outside_prev[after] = ~inside[before]
        shell |= inside & (outside_next | outside_prev)
    return shell


def region_seeds(region):
    """The seed of every 4- (3D: 6-) connected region of ``region`` (a boolean
    grid), the node a flood fill over the nodes in C order would start it from:
    each region's first node in C order, the seeds in that order.

    The same answer as filling from every node not filled yet, without visiting
    nodes one by one in Python (a 128³ sphere is two million): the region is cut
    into runs along the last axis, runs on neighbouring lines that share a
    column are joined (union-find over the runs, a few per line), and a region's
    seed is the start of its first run."""
    counts = region.shape
    width = counts[-1]
    lines = region.reshape(-1, width).astype(np.int8)
    edges = np.zeros((len(lines), width + 1), dtype=np.int8)      # +1 where a run starts, -1 past its end
    edges[:, :-1] = lines
    edges[:, 1:] -= lines
    row, start = np.nonzero(edges == 1)                  # runs [start, stop) on line ``row``, row-major order
    stop = np.nonzero(edges == -1)[1]
    if len(row) == 0:
        return []
    parent = np.arange(len(row))
    key_start, key_stop = row * (width + 1) + start, row * (width + 1) + stop
    line_index = np.array(np.unravel_index(row, counts[:-1])).T if len(counts) > 1 else None
    for axis in range(len(counts) - 1):                  # neighbouring lines: one step along another axis
        stride = int(np.prod(counts[axis + 1:-1], dtype=np.int64))
        ok = line_index[:, axis] + 1 < counts[axis]
        target = (row + stride) * (width + 1)
        first = np.searchsorted(key_stop, target + start, side="right")   # runs there ending past our start
        last = np.searchsorted(key_start, target + stop, side="left")     # ... and starting before our stop
        n = np.where(ok, np.maximum(last - first, 0), 0)
        a = np.repeat(np.arange(len(row)), n)
        b = np.repeat(first, n) + (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n))
        for i, j in zip(a.tolist(), b.tolist()):
            ri, rj = _root(parent, i), _root(parent, j)
            if ri != rj:
                parent[max(ri, rj)] = min(ri, rj)        # the earlier run is the root: the region's first
    roots = sorted({_root(parent, i) for i in range(len(row))})
    return [tuple(int(x) for x in np.unravel_index(int(row[r]) * width + int(start[r]), counts)) for r in roots]


def _root(parent, i):
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


def _exact_grid(obj, module, counts, origin, spacing):
    """Steps 2-5 of ``cutter exact``: inside by parity (even-odd over the
    shapes), the shell rounded inward, seeds and flood fills for the rest."""
    inside = np.zeros(counts, dtype=bool)
    for shape in obj.shapes:
        shape.grid_spacing = spacing
        inside ^= inside_mask(module, shape, counts, origin, spacing)
    shell = scanline_shell(inside)
    seeds = region_seeds(inside & ~shell)
    cell = np.where(inside, INTERIOR, UNDEFINED).astype(np.int8)
    cell[shell] = PERIPHERAL
    return Grid(origin=origin, spacing=spacing, cell=cell, seeds=[seeds])


def make_grid(obj, cutter="exact"):
    """Steps 1-5 for an object: the classified cookie-cutter grid."""
    module = MODULES[obj.type]
    counts, origin, spacing = grid_shape(obj, cutter)
    if cutter == "exact":
        return _exact_grid(obj, module, counts, origin, spacing)
    any_shell = np.zeros(counts, dtype=bool)
    parity = np.zeros(counts, dtype=np.int32)
    all_seeds = []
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
    return Grid(origin=origin, spacing=spacing, cell=cell, seeds=all_seeds)


def estimate_particles(obj, cutter="exact"):
    """Upper bound on the particle count (grid nodes), without building the grid."""
    counts, _, _ = grid_shape(obj, cutter)
    return int(np.prod(counts, dtype=np.float64))
