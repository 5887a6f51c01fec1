"""Object types of Table I, one module per type (thesis ch. 2).

Each shape module answers two questions about one closed shape, which is all
the cookie-cutter of ``creation`` needs:

``bounds(shape) -> (lo, hi)``
    the shape's extents (the grid is placed exactly on them);
``crossings(shape, axis, fixed) -> [coordinate, ...]``
    where a scan-line along ``axis`` meets the boundary; ``fixed`` holds the
    line's coordinates on the other axes in increasing axis order.  The same
    crossings give the shell (rounded to the nearest cell) and the ray-parity
    test for a seed (odd count beyond the cell: inside).

``prepare(rd, obj, shape, dim)``
    checks the shape's data lines (``scene``'s reader gives FILE:LINE
    errors) and stores what the other two need on ``shape``.

``extra_shell(shape)`` (optional) lists boundary points that scan-lines can
miss, such as polygon vertices; ``parity_crossings`` (optional) is the
version of ``crossings`` the seed's ray-parity test uses;
``ray_crossings_many(shape, axis, lines)`` (optional) answers ``cutter
exact``'s rays for many lines at once (an (R, dim − 1) array), the same
values as one line at a time.
"""

from . import mesh as _mesh
from . import nurbs as _nurbs
from . import polygon as _polygon
from . import round as _round

# type id -> module
MODULES = {0: _round, 1: _round, 2: _polygon, 3: _mesh, 4: _nurbs, 5: _nurbs}
