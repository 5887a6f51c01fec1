"""The start checks of ``model.build_world`` (an object too small for where
it stands or outside the extents, a shell that leaks, an object with no
particles, objects that overlap, voxels too fine, particles that start
closer than the collision tolerance d_t), all of them at once and with a
place to mark.

``build_world`` stops at the first failure, which is what ``acme-sim``
prints; the editor wants every failure, drawn where it is.  Both take them
from ``model.start_problems``, the editor on the grids of its cache
(``geometry.GridCache``), each problem as

    {"kind": "size" | "outside" | "leak" | "empty" | "overlap" | "voxels" | "contact" | "skipped",
     "objects": [names], "message": "FILE:LINE: ...", "line": LINE,
     "points": [[x, y(, z)], ...], "box": [lo, hi] (outside)}

so the first problem is the message ``acme-sim`` would stop with
(``tests/test_start_checks.py``).  A scene bigger than ``PARTICLE_LIMIT``
(the grids' upper bound) is not cut here: one ``skipped`` problem says so.
"""

from .. import creation
from ..errors import SceneError
from ..model import start_problems

PARTICLE_LIMIT = 400_000


def _json(path, problem):
    out = dict(kind=problem.kind, objects=list(problem.objects), line=problem.line,
               message=str(SceneError(path, problem.line, problem.message)),
               points=[[round(float(x), 6) for x in p] for p in problem.points])
    if problem.box is not None:
        out["box"] = problem.box
    return out


def start_checks(scene, cache):
    """Every start check that fails, in the order ``build_world`` makes them."""
    methods = scene.methods()
    total = sum(creation.estimate_particles(spec, "thesis") for spec in scene.objects)
    cut = total <= PARTICLE_LIMIT
    problems = [_json(scene.path, p) for p in start_problems(scene, methods, cache, grids=cut)]
    if not cut:
        problems.append(dict(kind="skipped", objects=[], line=None, points=[],
                             message=str(SceneError(scene.path, None, f"overlaps not checked in the editor: the "
                                                    f"grids hold up to {total:,} nodes (more than "
                                                    f"{PARTICLE_LIMIT:,})"))))
    return problems
