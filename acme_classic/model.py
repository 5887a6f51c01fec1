"""The world both engines step: the object list, the voxel grid and the
scene-wide constants, built from a validated ``Scene``.

``build_world`` runs chapter 2 for every object (``creation.make_grid`` then
``objects.define_object``), inserts the objects in the doubly linked object
list, fixes the collision tolerance d_t (ch. 3) and files every peripheral
particle in its voxel list.  It also makes the checks that need the objects'
grids, as ``FILE:LINE`` errors: particle counts that would not fit in memory,
objects outside the extents, objects that overlap at the start.
"""

import math
import os

import numpy as np

from . import creation
from .errors import SceneError
from .objects import ObjectList, define_object
from .voxels import VoxelGrid

# Rough resident bytes per particle, per engine (measured on the 60-cell
# sphere pair by tools/bench.py; see README "Speed and memory").
BYTES_PER_PARTICLE = {"linked": 3700, "numpy": 800}


def _memory_bytes():
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return 8 << 30


def _fmt_bytes(n):
    for unit in ("B", "KB", "MB", "GB", "TB", "PB"):
        if n < 1024 or unit == "PB":
            return f"{n:.3g} {unit}"
        n /= 1024.0


class World:
    """Everything an engine steps: objects, voxels, constants, counters."""

    def __init__(self, scene, methods):
        self.scene = scene
        self.path = scene.path
        self.dim = scene.dim
        self.lo, self.hi = scene.lo, scene.hi
        self.methods = dict(methods)
        self.fraction = scene.fraction
        self.gravity = tuple(scene.gravity) if scene.gravity else (0.0,) * scene.dim
        self.boundary = scene.boundary
        self.objects = ObjectList()
        self.d_t = 0.0
        self.voxels = None
        self.next_pid = 0
        self.next_oid = 0
        self.time = 0.0
        self.step = 0
        self.dt = 0.0
        self.broken = 0
        self.dented = 0
        self.grids = {}          # object id -> (ObjectSpec, creation.Grid), for traces
        self.trace = None        # a trace.Tracer (acme-sim --trace), or None

    @property
    def hysteretic(self):
        return self.methods["damping"] == "hysteretic"

    @property
    def diagonal(self):
        return self.methods["springs"] == "diagonal"

    def particles(self):
        for obj in self.objects:
            yield from obj.particles()

    def particle_count(self):
        return sum(obj.n_particles for obj in self.objects)

    def gravity_reference(self):
        """The box corner furthest along g: gravitational energy is 0 there."""
        return tuple(l if g < 0 else h for g, l, h in zip(self.gravity, self.lo, self.hi))


def build_world(scene, methods, engine="linked"):
    """Create and define every object of ``scene`` (ch. 2) into a ``World``.

    ``engine`` is the engine that will step it: for ``numpy`` the objects get
    no particle nodes unless one can fracture (any engine can step a world
    with nodes)."""
    world = World(scene, methods)
    path = scene.path
    limit = 0.8 * _memory_bytes()
    per_particle = BYTES_PER_PARTICLE.get(engine, 3000)
    total = 0
    for spec in scene.objects:
        estimate = creation.estimate_particles(spec)
        total += estimate
        if total * per_particle > limit:
            raise SceneError(path, spec.lines["cells"],
                             f"object '{spec.name}': cells {spec.cells} makes a grid of {estimate:.3g} cells; "
                             f"the scene would need up to {total:.3g} particles, about {_fmt_bytes(total * per_particle)} "
                             f"with the {engine} engine, more than this machine's {_fmt_bytes(limit / 0.8)} of memory")
        lo, hi = creation.object_bounds(spec)
        for axis in range(scene.dim):
            if lo[axis] < scene.lo[axis] or hi[axis] > scene.hi[axis]:
                name = "xyz"[axis]
                raise SceneError(path, spec.line,
                                 f"object '{spec.name}' lies outside the extents: {name} from {lo[axis]:g} to {hi[axis]:g}, "
                                 f"the scene from {scene.lo[axis]:g} to {scene.hi[axis]:g}")
    grids = {}
    # The numpy engine keeps particles as arrays; particle nodes are needed
    # from the start only where the literal fracture code will walk them.
    nodes = engine != "numpy" or any(spec.fracture > 0 for spec in scene.objects)
    for spec in scene.objects:
        try:
            grid = creation.make_grid(spec)
        except creation.ShellLeak as exc:
            raise SceneError(path, spec.line, f"object '{spec.name}': {exc}") from None
        obj = define_object(spec, grid, world.next_oid, world.next_pid, world.diagonal, nodes=nodes)
        world.next_oid += 1
        world.next_pid += obj.n_particles
        world.objects.append(obj)
        grids[obj.id] = (spec, grid)
    _check_overlaps(world, grids)
    world.grids = grids
    world.d_t = max(obj.spacing for obj in world.objects)
    world.voxels = VoxelGrid(scene.lo, scene.hi, scene.voxels, world.d_t, (1.0 + scene.fraction) * world.d_t)
    for obj in world.objects:
        for p in obj.peripherals():
            world.voxels.insert(p)
    _check_start_contacts(world, grids)
    return world


def _check_start_contacts(world, grids):
    """Objects whose peripheral particles start closer than d_t would start
    with compressed bumper springs, energy from nowhere: an overlap too."""
    objs = list(world.objects)
    per = [grids[o.id][1].nodes(grids[o.id][1].cell == creation.PERIPHERAL)[1] for o in objs]
    for j, b in enumerate(objs):
        for i, a in enumerate(objs[:j]):
            pa, pb = per[i], per[j]
            lo = np.maximum(pa.min(axis=0), pb.min(axis=0)) - world.d_t
            hi = np.minimum(pa.max(axis=0), pb.max(axis=0)) + world.d_t
            pa = pa[np.all((pa >= lo) & (pa <= hi), axis=1)]
            pb = pb[np.all((pb >= lo) & (pb <= hi), axis=1)]
            best = math.inf
            for start in range(0, len(pa), 256):
                diff = pa[start:start + 256, None, :] - pb[None, :, :]
                if diff.size:
                    best = min(best, float(np.sqrt((diff * diff).sum(axis=2)).min()))
            if best < world.d_t:
                later = a if grids[a.id][0].line > grids[b.id][0].line else b
                raise SceneError(world.path, grids[later.id][0].line,
                                 f"objects '{a.name}' and '{b.name}' overlap at the start: particles "
                                 f"{best:.4g} apart, closer than the collision tolerance d_t = {world.d_t:.4g} "
                                 f"(the largest particle spacing); move them apart")


def _check_overlaps(world, grids):
    """Objects that overlap at the start: a particle of one inside another's grid."""
    objs = list(world.objects)
    for j, b in enumerate(objs):
        spec_b, grid_b = grids[b.id]
        counts = np.array(grid_b.cell.shape)
        for a in objs[:j]:
            grid_a = grids[a.id][1]
            pos = grid_a.nodes(grid_a.cell != creation.UNDEFINED)[1]
            idx = np.rint((pos - np.array(grid_b.origin)) / grid_b.spacing).astype(np.int64)
            inside = np.all((idx >= 0) & (idx < counts), axis=1)
            hit = np.zeros(len(pos), dtype=bool)
            hit[inside] = grid_b.cell[tuple(idx[inside].T)] != creation.UNDEFINED
            if hit.any():
                first = pos[int(hit.argmax())]
                where = ", ".join(f"{x:g}" for x in first)
                raise SceneError(world.path, spec_b.line,
                                 f"objects '{a.name}' and '{b.name}' overlap at the start "
                                 f"(a particle of '{a.name}' at ({where}) lies inside '{b.name}')")
