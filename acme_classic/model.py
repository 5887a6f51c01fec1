"""What a world *is*: the objects' lattices, materials and constants, the
scene-wide constants (d_t, the methods as ``use``), the object list and the
voxel grid, built from a validated ``Scene``.  What it is *doing*
(positions, velocities, classes, springs, contacts, counters) is in the
records of ``state``; each engine steps it in its own working form and
writes it to them (a checkpoint) or reads it back.

``build_world`` runs chapter 2 for every object (``creation.make_grid`` then
``objects.define_object``), inserts the objects in the doubly linked object
list and fixes the collision tolerance d_t (ch. 3).  It also makes the
checks that need the objects' grids, as ``FILE:LINE`` errors: objects outside
the extents, objects that overlap at the start.  ``check_memory`` (called
before, with the engine's cost per particle) refuses scenes that would not
fit in memory.

Particle nodes and the thesis's voxel lists are made by
``World.make_nodes``, when an engine needs them: the linked engine walks
them; the numpy engine keeps arrays and makes them only for the literal
fracture code or a reader that asks (``Engine.sync``).
"""

import math
import os

import numpy as np

from . import contact, creation
from .classes import PERIPHERAL, UNDEFINED
from .errors import SceneError
from .methods import Choices, complete
from .objects import ObjectList, define_object, define_particles
from .scene import size_problem
from .voxels import VoxelGrid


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
    """The scene's objects and constants: what an engine steps."""

    def __init__(self, scene, methods):
        self.scene = scene
        self.path = scene.path
        self.dim = scene.dim
        self.lo, self.hi = scene.lo, scene.hi
        self.methods = complete(methods)     # a partial dict: the rest at their defaults
        self.use = Choices.of(self.methods)  # the same as the questions the code asks
        self.fraction = scene.fraction
        self.gravity = tuple(scene.gravity) if scene.gravity else (0.0,) * scene.dim
        self.boundary = scene.boundary
        self.objects = ObjectList()
        self.d_t = 0.0
        self.voxels = None          # the thesis's voxel lists, made with the particle nodes
        self.next_oid = 0           # redefinition gives pieces new object ids

    @property
    def hysteretic(self):
        return self.use.hysteretic

    @property
    def diagonal(self):
        return self.use.diagonal

    @property
    def contact_all(self):
        return self.use.contact_all

    @property
    def friction_given(self):
        """Some object has μ > 0."""
        return any(obj.friction > 0.0 for obj in self.objects)

    @property
    def friction(self):
        """Friction acts (``friction.slip``): some object has μ > 0, under
        ``contact all`` (the thesis's contact, restored by ``--classic``, is
        frictionless and ignores μ)."""
        return self.contact_all and self.friction_given

    def particles(self):
        for obj in self.objects:
            yield from obj.particles()

    def particle_count(self):
        return sum(obj.n_particles for obj in self.objects)

    def gravity_reference(self):
        """The box corner furthest along g: gravitational energy is 0 there."""
        return tuple(l if g < 0 else h for g, l, h in zip(self.gravity, self.lo, self.hi))

    def voxel_reach(self):
        """How far apart two particles are compared in the voxel lists: the smoothed
        contact's support (``contact all``), or d_t and the next interval's motion."""
        return contact.SUPPORT * self.d_t if self.contact_all else (1.0 + self.fraction) * self.d_t

    @property
    def has_nodes(self):
        return self.objects.head is not None and self.objects.head.head is not None

    def make_nodes(self):
        """Define every object's particle nodes (``objects.define_particles``)
        and file the peripheral ones in the voxel lists (ch. 3)."""
        if self.voxels is None:
            every = self.contact_all
            self.voxels = VoxelGrid(self.lo, self.hi, self.scene.voxels, self.d_t, self.voxel_reach(),
                                    all_particles=every)
        for obj in self.objects:
            if obj.head is None:
                define_particles(obj)
            for p in self.voxels.members(obj):
                self.voxels.insert(p)


MAX_NEIGHBOURHOOD = 13 ** 3       # voxels a voxel is compared with (13³: six voxels each way in 3D)


def _neighbourhood(size, clip, dim):
    """How many voxels of ``size`` a voxel's particles are compared across (``VoxelGrid.reach``)."""
    return (2 * max(1, math.ceil(clip / size - 1e-12)) + 1) ** dim


def _voxels_refused(scene, clip):
    """The message refusing ``voxels n`` when its voxels are so much smaller than the
    contact reach ``clip`` that each would be compared with more than
    MAX_NEIGHBOURHOOD others (voxels 10⁶: the lists of offsets alone never end), or None."""
    dim, n = scene.dim, scene.voxels
    width = min(h - l for l, h in zip(scene.lo, scene.hi))
    if _neighbourhood(width / n, clip, dim) <= MAX_NEIGHBOURHOOD:
        return None
    most = max(1, int(width * ((round(MAX_NEIGHBOURHOOD ** (1 / dim)) - 1) // 2) / clip))
    while most > 1 and _neighbourhood(width / most, clip, dim) > MAX_NEIGHBOURHOOD:
        most -= 1
    return (f"voxels {n}: a voxel {width / n:.3g} wide is {clip / (width / n):.3g}x smaller than the contact "
            f"reach {clip:.3g}, so each would be compared with {_neighbourhood(width / n, clip, dim):,} others; "
            f"give voxels {most} or fewer")


def check_memory(scene, bytes_per_particle, engine_name):
    """Refuse a scene whose particles would not fit in this machine's memory."""
    limit = 0.8 * _memory_bytes()
    total = 0
    for spec in scene.objects:
        estimate = creation.estimate_particles(spec, "thesis")     # the larger grid: an upper bound
        total += estimate
        if total * bytes_per_particle > limit:
            raise SceneError(scene.path, spec.lines["cells"],
                             f"object '{spec.name}': cells {spec.cells} makes a grid of {estimate:.3g} cells; "
                             f"the scene would need up to {total:.3g} particles, about "
                             f"{_fmt_bytes(total * bytes_per_particle)} with the {engine_name} engine, more than "
                             f"this machine's {_fmt_bytes(limit / 0.8)} of memory")


def build_world(scene, methods):
    """Create and define every object of ``scene`` (ch. 2) into a ``World``."""
    world = World(scene, methods)
    path = scene.path
    for spec in scene.objects:
        problem = size_problem(spec, world.methods["cutter"])
        if problem:
            raise SceneError(path, spec.line, problem)
        lo, hi = creation.object_bounds(spec, world.methods["cutter"])
        for axis in range(scene.dim):
            if lo[axis] < scene.lo[axis] or hi[axis] > scene.hi[axis]:
                name = "xyz"[axis]
                raise SceneError(path, spec.line,
                                 f"object '{spec.name}' lies outside the extents: {name} from {lo[axis]:g} to {hi[axis]:g}, "
                                 f"the scene from {scene.lo[axis]:g} to {scene.hi[axis]:g}")
    first_pid = 0
    for spec in scene.objects:
        try:
            grid = creation.make_grid(spec, world.methods["cutter"])
        except creation.ShellLeak as exc:
            raise SceneError(path, spec.line, f"object '{spec.name}': {exc}") from None
        if not (grid.cell != UNDEFINED).any():
            raise SceneError(path, spec.line, f"object '{spec.name}' has no particles: at cells {spec.cells} "
                                              f"(l = {grid.spacing:.4g}) no grid node lies inside it; give it more "
                                              f"cells" + ("" if spec.auto else " or cells auto"))
        obj = define_object(spec, grid, world.next_oid, first_pid, world.diagonal)
        world.next_oid += 1
        first_pid += obj.n_particles
        world.objects.append(obj)
    _check_overlaps(world)
    world.d_t = max(obj.spacing for obj in world.objects)
    refused = _voxels_refused(scene, max(world.voxel_reach(), world.d_t))
    if refused:
        raise SceneError(path, scene.lines.get("voxels"), refused)
    _check_start_contacts(world)
    return world


def _boxes_near(lo, hi, reach):
    """The pairs (i, j), i < j, whose boxes ``lo``/``hi`` (n, dim) come within
    ``reach`` of each other on every axis, in the order (j, then i): the only
    pairs the checks below need to look at (1,000 objects are half a million
    pairs, and a pair far apart is settled by its boxes alone)."""
    n = len(lo)
    out = []
    for j in range(1, n):
        near = np.all((lo[:j] <= hi[j] + reach) & (lo[j] <= hi[:j] + reach), axis=1)
        out.extend((int(i), j) for i in np.nonzero(near)[0])
    return out


def _check_start_contacts(world):
    """Objects whose peripheral particles start closer than d_t would start
    with compressed bumper springs, energy from nowhere: an overlap too."""
    objs = list(world.objects)
    per = [o.grid.nodes(o.grid.cell == PERIPHERAL)[1] for o in objs]
    lo = np.array([p.min(axis=0) for p in per])
    hi = np.array([p.max(axis=0) for p in per])
    for i, j in _boxes_near(lo, hi, world.d_t):
        a, b = objs[i], objs[j]
        pa, pb = per[i], per[j]
        box_lo = np.maximum(lo[i], lo[j]) - world.d_t
        box_hi = np.minimum(hi[i], hi[j]) + world.d_t
        pa = pa[np.all((pa >= box_lo) & (pa <= box_hi), axis=1)]
        pb = pb[np.all((pb >= box_lo) & (pb <= box_hi), axis=1)]
        best = math.inf
        for start in range(0, len(pa), 256):
            diff = pa[start:start + 256, None, :] - pb[None, :, :]
            if diff.size:
                best = min(best, float(np.sqrt((diff * diff).sum(axis=2)).min()))
        if best < world.d_t:
            later = a if a.spec.line > b.spec.line else b
            raise SceneError(world.path, later.spec.line,
                             f"objects '{a.name}' and '{b.name}' overlap at the start: particles "
                             f"{best:.4g} apart, closer than the collision tolerance d_t = {world.d_t:.4g} "
                             f"(the largest particle spacing); move them apart")


def _check_overlaps(world):
    """Objects that overlap at the start: a particle of one inside another's grid."""
    objs = list(world.objects)
    pos = [o.grid.nodes(o.grid.cell != UNDEFINED)[1] for o in objs]
    lo = np.array([p.min(axis=0) for p in pos])
    hi = np.array([p.max(axis=0) for p in pos])
    for i, j in _boxes_near(lo, hi, max(o.spacing for o in objs)):     # a node rounds to one within l/2
        a, grid_b = objs[i], objs[j].grid
        b = objs[j]
        counts = np.array(grid_b.cell.shape)
        idx = np.rint((pos[i] - np.array(grid_b.origin)) / grid_b.spacing).astype(np.int64)
        inside = np.all((idx >= 0) & (idx < counts), axis=1)
        hit = np.zeros(len(pos[i]), dtype=bool)
        hit[inside] = grid_b.cell[tuple(idx[inside].T)] != UNDEFINED
        if hit.any():
            first = pos[i][int(hit.argmax())]
            where = ", ".join(f"{x:g}" for x in first)
            raise SceneError(world.path, b.spec.line,
                             f"objects '{a.name}' and '{b.name}' overlap at the start "
                             f"(a particle of '{a.name}' at ({where}) lies inside '{b.name}')")
