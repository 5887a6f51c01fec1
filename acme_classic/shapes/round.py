"""Circles (type 0) and spheres (type 1), thesis ch. 2 "Circles and Spheres".

A scan-line through the centre's neighbourhood meets the boundary where
|p - c| = r: along ``axis`` the two crossings are c_axis ± sqrt(r² - ρ²), ρ the
line's distance from the centre on the other axes.  Horizontal and vertical
scan-lines give a closed circle; a sphere adds the depth scan-lines.
"""

import math


def prepare(rd, obj, shape, dim):
    """Check a circle's or sphere's data (``center``, ``radius > 0``) as FILE:LINE errors."""
    args, line = rd.need(obj, shape, "center")
    shape.center = rd.numbers(args, line, "center", dim)
    args, line = rd.need(obj, shape, "radius")
    (radius,) = rd.numbers(args, line, "radius", 1)
    if radius <= 0:
        rd.fail(line, f"radius must be > 0, got {args[0]}")
    shape.radius = radius


def bounds(shape):
    c, r = shape.center, shape.radius
    return tuple(x - r for x in c), tuple(x + r for x in c)


def crossings(shape, axis, fixed):
    c, r = shape.center, shape.radius
    others = [c[a] for a in range(len(c)) if a != axis]
    rho2 = sum((f - o) ** 2 for f, o in zip(fixed, others))
    h2 = r * r - rho2
    if h2 < 0:
        return []
    h = math.sqrt(h2)
    return [c[axis] - h, c[axis] + h]


def area_or_volume(shape, dim):
    """Exact area (2D) or volume (3D), for tests and reports."""
    r = shape.radius
    return math.pi * r * r if dim == 2 else 4.0 / 3.0 * math.pi * r ** 3
