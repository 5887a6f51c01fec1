"""What a world *is*: the objects' lattices, materials and constants, the
scene-wide constants (d_t, the methods as ``use``), the object list and the
voxel grid, built from a validated ``Scene``.  What it is *doing*
(positions, velocities, classes, springs, contacts, counters) is in the
records of ``state``; each engine steps it in its own working form and
writes it to them (a checkpoint) or reads it back.

``build_world`` runs chapter 2 for every object (``creation.make_grid`` then
``objects.define_object``), inserts the objects in the doubly linked object
list and fixes the collision tolerance d_t (ch. 3).  Before, it makes the
start checks (``start_problems``: objects outside the extents or with no
particles, objects that overlap at the start, ...) and raises the first that
fails as a ``FILE:LINE`` error; the editor lists them all.  ``check_memory`` (called
before, with the engine's cost per particle) refuses scenes that would not
fit in memory.

Particle nodes and the thesis's voxel lists are made by
``World.make_nodes``, when an engine needs them: the linked engine walks
them; the numpy engine keeps arrays and makes them only for the literal
fracture code or a reader that asks (``Engine.sync``).
"""

import math
import os
from dataclasses import dataclass, field

import numpy as np

from . import contact, creation
from .classes import PERIPHERAL, UNDEFINED
from .errors import SceneError
from .methods import Choices, complete
from .objects import ObjectList, define_object, define_particles
from .scene import size_problem
from .voxels import VoxelGrid


def memory_bytes():
    """This machine's memory (8 GB where it cannot be read)."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return 8 << 30


def fmt_bytes(n):
    """``n`` bytes in three digits: ``1.5 GB``."""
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
        return voxel_reach(self.contact_all, self.fraction, self.d_t)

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


def voxel_reach(contact_all, fraction, d_t):
    """How far apart two particles are compared in the voxel lists: the smoothed
    contact's support (``contact all``), or d_t and the next interval's motion."""
    return contact.SUPPORT * d_t if contact_all else (1.0 + fraction) * d_t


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
    limit = 0.8 * memory_bytes()
    total = 0
    for spec in scene.objects:
        estimate = creation.estimate_particles(spec, "thesis")     # the larger grid: an upper bound
        total += estimate
        if total * bytes_per_particle > limit:
            raise SceneError(scene.path, spec.lines["cells"],
                             f"object '{spec.name}': cells {spec.cells} makes a grid of {estimate:.3g} cells; "
                             f"the scene would need up to {total:.3g} particles, about "
                             f"{fmt_bytes(total * bytes_per_particle)} with the {engine_name} engine, more than "
                             f"this machine's {fmt_bytes(limit / 0.8)} of memory")


class Cuts:
    """The cutter's results for the start checks, each object's made once:
    ``grid`` the classified grid or the ``creation.ShellLeak`` it raised,
    ``bounds`` the extents (the editor's ``geometry.GridCache`` answers the same
    two questions from its cache)."""

    def __init__(self):
        self.grids = {}

    def grid(self, spec, cutter):
        key = (id(spec), cutter)
        if key not in self.grids:
            try:
                self.grids[key] = creation.make_grid(spec, cutter)
            except creation.ShellLeak as exc:
                self.grids[key] = exc
        return self.grids[key]

    def bounds(self, spec, cutter):
        return creation.object_bounds(spec, cutter)


def build_world(scene, methods):
    """Create and define every object of ``scene`` (ch. 2) into a ``World``;
    the first start check that fails (``start_problems``) is the ``SceneError``."""
    world = World(scene, methods)
    cuts = Cuts()
    for problem in start_problems(scene, world.methods, cuts):
        raise SceneError(scene.path, problem.line, problem.message)
    first_pid = 0
    for spec in scene.objects:
        obj = define_object(spec, cuts.grid(spec, world.methods["cutter"]), world.next_oid, first_pid, world.diagonal)
        world.next_oid += 1
        first_pid += obj.n_particles
        world.objects.append(obj)
    world.d_t = max(obj.spacing for obj in world.objects)
    return world


@dataclass
class StartProblem:
    """A start check that failed: its ``kind`` (``size``, ``outside``, ``leak``,
    ``empty``, ``overlap``, ``voxels``, ``contact``), the scene line and the
    message of its ``SceneError``, the objects it names, and where to mark it
    (``points``: the particle at fault first, or the closest pair; ``box``:
    an object's extents)."""
    kind: str
    line: object
    message: str
    objects: list = field(default_factory=list)
    points: list = field(default_factory=list)
    box: object = None


def start_problems(scene, methods, cuts, grids=True):
    """Every start check of ``scene`` that fails, in the order ``build_world``
    makes them: each object's size and place in the extents; then (with
    ``grids``) each object's grid (a shell that leaks, no particles), objects
    that overlap (a particle of one inside another's grid), ``voxels`` too
    fine for the contact reach, and objects whose peripheral particles start
    closer than d_t.  ``cuts`` gives the grids and bounds (``Cuts``).  Past
    a failed object the checks go on with the others, so every failure is
    found (the editor lists them all)."""
    cutter = complete(methods)["cutter"]
    cut = []
    for spec in scene.objects:
        lo, hi = cuts.bounds(spec, cutter)
        problem = size_problem(spec, cutter, (lo, hi))
        if problem:
            yield StartProblem("size", spec.line, problem, [spec.name])
            continue
        cut.append(spec)
        for axis in range(scene.dim):
            if lo[axis] < scene.lo[axis] or hi[axis] > scene.hi[axis]:
                name = "xyz"[axis]
                yield StartProblem("outside", spec.line,
                                   f"object '{spec.name}' lies outside the extents: {name} from {lo[axis]:g} to "
                                   f"{hi[axis]:g}, the scene from {scene.lo[axis]:g} to {scene.hi[axis]:g}",
                                   [spec.name], box=[[float(v) for v in lo], [float(v) for v in hi]])
                break
    if not grids:
        return
    specs, made = [], []
    for spec in cut:
        grid = cuts.grid(spec, cutter)
        if isinstance(grid, creation.ShellLeak):
            yield StartProblem("leak", spec.line, f"object '{spec.name}': {grid}", [spec.name])
        elif not (grid.cell != UNDEFINED).any():
            yield StartProblem("empty", spec.line,
                               f"object '{spec.name}' has no particles: at cells {spec.cells} (l = "
                               f"{grid.spacing:.4g}) no grid node lies inside it; give it more cells"
                               + ("" if spec.auto else " or cells auto"), [spec.name])
        else:
            specs.append(spec)
            made.append(grid)
    if not made:
        return
    overlapping = set()
    for i, j, problem in _overlaps(specs, made):
        overlapping.add((i, j))
        yield problem
    d_t = max(grid.spacing for grid in made)
    use = Choices.of(complete(methods))
    refused = _voxels_refused(scene, max(voxel_reach(use.contact_all, scene.fraction, d_t), d_t))
    if refused:
        yield StartProblem("voxels", scene.lines.get("voxels"), refused)
    yield from _start_contacts(specs, made, d_t, overlapping)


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


def _closest(pa, pb, box_lo, box_hi):
    """The closest pair of points of ``pa`` and ``pb`` among those inside the box
    ``box_lo``..``box_hi``: (distance, (p, q)), or (inf, None)."""
    pa = pa[np.all((pa >= box_lo) & (pa <= box_hi), axis=1)]
    pb = pb[np.all((pb >= box_lo) & (pb <= box_hi), axis=1)]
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


def _start_contacts(specs, grids, d_t, skip):
    """Objects whose peripheral particles start closer than d_t would start
    with compressed bumper springs, energy from nowhere: an overlap too (the
    pairs in ``skip`` overlap already)."""
    per = [g.nodes(g.cell == PERIPHERAL)[1] for g in grids]
    lo = np.array([p.min(axis=0) for p in per])
    hi = np.array([p.max(axis=0) for p in per])
    for i, j in _boxes_near(lo, hi, d_t):
        if (i, j) in skip:
            continue
        a, b = specs[i], specs[j]
        best, pair = _closest(per[i], per[j], np.maximum(lo[i], lo[j]) - d_t, np.minimum(hi[i], hi[j]) + d_t)
        if best < d_t:
            later = a if a.line > b.line else b
            yield StartProblem("contact", later.line,
                               f"objects '{a.name}' and '{b.name}' overlap at the start: particles "
                               f"{best:.4g} apart, closer than the collision tolerance d_t = {d_t:.4g} "
                               f"(the largest particle spacing); move them apart", [a.name, b.name], list(pair))


def _overlaps(specs, grids):
    """Objects that overlap at the start, a particle of one inside another's
    grid: (i, j, StartProblem) for each such pair, i < j."""
    pos = [g.nodes(g.cell != UNDEFINED)[1] for g in grids]
    lo = np.array([p.min(axis=0) for p in pos])
    hi = np.array([p.max(axis=0) for p in pos])
    for i, j in _boxes_near(lo, hi, max(g.spacing for g in grids)):     # a node rounds to one within l/2
        a, b, grid_b = specs[i], specs[j], grids[j]
        counts = np.array(grid_b.cell.shape)
        idx = np.rint((pos[i] - np.array(grid_b.origin)) / grid_b.spacing).astype(np.int64)
        inside = np.all((idx >= 0) & (idx < counts), axis=1)
        hit = np.zeros(len(pos[i]), dtype=bool)
        hit[inside] = grid_b.cell[tuple(idx[inside].T)] != UNDEFINED
        if hit.any():
            first = pos[i][int(hit.argmax())]
            where = ", ".join(f"{x:g}" for x in first)
            yield i, j, StartProblem("overlap", b.line,
                                     f"objects '{a.name}' and '{b.name}' overlap at the start "
                                     f"(a particle of '{a.name}' at ({where}) lies inside '{b.name}')",
                                     [a.name, b.name], [first] + list(pos[i][hit][1::max(1, int(hit.sum()) // 40)]))
