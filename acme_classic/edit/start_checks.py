"""The start checks of ``model.build_world`` (objects outside the extents, a
shell that leaks, objects that overlap, particles that start closer than the
collision tolerance d_t), all of them at once and with a place to mark.

``build_world`` stops at the first failure, which is what ``acme-sim``
prints; the editor wants every failure, drawn where it is.  So the same
tests are made here on the same grids (``creation.make_grid`` at the scene's
cutter, through the editor's grid cache), in the same order and with the
same messages, each problem carrying the points to mark:

    {"kind": "outside" | "leak" | "overlap" | "contact" | "skipped",
     "objects": [names], "message": "FILE:LINE: ...", "line": LINE,
     "points": [[x, y(, z)], ...], "box": [lo, hi] (outside)}

The first problem is the message ``acme-sim`` would stop with
(``tests/test_edit_server.py`` holds them equal on scenes that fail each way).
A scene bigger than ``PARTICLE_LIMIT`` (the grids' upper bound) is not cut
here: one ``skipped`` problem says so.
"""

import math

import numpy as np

from .. import creation
from ..classes import PERIPHERAL, UNDEFINED
from ..errors import SceneError

PARTICLE_LIMIT = 400_000


def _problem(kind, path, line, message, objects, points=(), **extra):
    return dict(kind=kind, objects=list(objects), message=str(SceneError(path, line, message)), line=line,
                points=[[round(float(x), 6) for x in p] for p in points], **extra)


def outside(scene, cache, cutter):
    """``build_world``'s first test: every object inside the extents."""
    out = []
    for spec in scene.objects:
        lo, hi = cache.bounds(spec, cutter)
        for axis in range(scene.dim):
            if lo[axis] < scene.lo[axis] or hi[axis] > scene.hi[axis]:
                name = "xyz"[axis]
                out.append(_problem(
                    "outside", scene.path, spec.line,
                    f"object '{spec.name}' lies outside the extents: {name} from {lo[axis]:g} to {hi[axis]:g}, "
                    f"the scene from {scene.lo[axis]:g} to {scene.hi[axis]:g}", [spec.name],
                    box=[[float(v) for v in lo], [float(v) for v in hi]]))
                break
    return out


def overlap(scene, a, b, grid_a, grid_b):
    """``model._check_overlaps`` for one pair: a particle of ``a`` inside ``b``'s grid."""
    counts = np.array(grid_b.cell.shape)
    pos = grid_a.nodes(grid_a.cell != UNDEFINED)[1]
    idx = np.rint((pos - np.array(grid_b.origin)) / grid_b.spacing).astype(np.int64)
    inside = np.all((idx >= 0) & (idx < counts), axis=1)
    hit = np.zeros(len(pos), dtype=bool)
    hit[inside] = grid_b.cell[tuple(idx[inside].T)] != UNDEFINED
    if not hit.any():
        return None
    first = pos[int(hit.argmax())]
    where = ", ".join(f"{x:g}" for x in first)
    return _problem("overlap", scene.path, b.line,
                    f"objects '{a.name}' and '{b.name}' overlap at the start "
                    f"(a particle of '{a.name}' at ({where}) lies inside '{b.name}')",
                    [a.name, b.name], [first] + list(pos[hit][1::max(1, int(hit.sum()) // 40)]))


def closest(pa, pb, d_t):
    """The closest pair of points of ``pa`` and ``pb`` as ``model._check_start_contacts``
    looks for it (only the points within d_t of both clouds' overlap box): (distance, p, q)."""
    lo = np.maximum(pa.min(axis=0), pb.min(axis=0)) - d_t
    hi = np.minimum(pa.max(axis=0), pb.max(axis=0)) + d_t
    pa = pa[np.all((pa >= lo) & (pa <= hi), axis=1)]
    pb = pb[np.all((pb >= lo) & (pb <= hi), axis=1)]
    best, pair = math.inf, None
    for start in range(0, len(pa), 256):
        diff = pa[start:start + 256, None, :] - pb[None, :, :]
        if diff.size:
            dist = np.sqrt((diff * diff).sum(axis=2))
            k = int(dist.argmin())
            if float(dist.flat[k]) < best:
                i, j = divmod(k, dist.shape[1])
                best, pair = float(dist.flat[k]), (pa[start + i], pb[j])
    return best, pair


def contacts(scene, specs, grids, skip):
    """``model._check_start_contacts``: peripheral particles of two objects closer than d_t."""
    d_t = max(g.spacing for g in grids)
    per = [g.nodes(g.cell == PERIPHERAL)[1] for g in grids]
    out = []
    for j, b in enumerate(specs):
        for i, a in enumerate(specs[:j]):
            if (i, j) in skip:
                continue
            best, pair = closest(per[i], per[j], d_t)
            if best < d_t:
                later = a if a.line > b.line else b
                out.append(_problem(
                    "contact", scene.path, later.line,
                    f"objects '{a.name}' and '{b.name}' overlap at the start: particles "
                    f"{best:.4g} apart, closer than the collision tolerance d_t = {d_t:.4g} "
                    f"(the largest particle spacing); move them apart", [a.name, b.name], pair))
    return out


def start_checks(scene, cache):
    """Every start check that fails, in the order ``build_world`` makes them."""
    cutter = scene.methods()["cutter"]
    problems = outside(scene, cache, cutter)
    total = sum(creation.estimate_particles(spec, "thesis") for spec in scene.objects)
    if total > PARTICLE_LIMIT:
        problems.append(_problem("skipped", scene.path, None, f"overlaps not checked in the editor: the grids "
                                 f"hold up to {total:,} nodes (more than {PARTICLE_LIMIT:,})", []))
        return problems
    grids = []
    for spec in scene.objects:
        grid = cache.grid(spec, cutter)
        if isinstance(grid, creation.ShellLeak):
            problems.append(_problem("leak", scene.path, spec.line, f"object '{spec.name}': {grid}", [spec.name]))
            grid = None
        grids.append(grid)
    # build_world stops at the first failure; the editor looks on wherever it has two grids.
    specs = scene.objects
    hits = set()
    for j, b in enumerate(specs):
        for i, a in enumerate(specs[:j]):
            if grids[i] is None or grids[j] is None:
                continue
            found = overlap(scene, a, b, grids[i], grids[j])
            if found:
                problems.append(found)
                hits.add((i, j))
    good = [k for k, g in enumerate(grids) if g is not None]
    if len(good) > 1:
        sub = {(good.index(i), good.index(j)) for i, j in hits if i in good and j in good}
        problems += contacts(scene, [specs[k] for k in good], [grids[k] for k in good], sub)
    return problems
