"""``acme-sim --trace WHAT``: the 1991 algorithms, printed as they run.

What each kind prints (on stdout), in the words of the thesis:

* ``grid`` (ch. 2, Figures 1-2): every object's cookie-cutter grid as a
  character map (``.`` undefined, ``o`` peripheral, ``#`` interior, ``S``
  the seed of a flood fill), the scan-line crossings of its middle row, and
  the particle counts.  A 3D object shows its middle depth slice.
* ``voxels`` (ch. 3): the per-voxel per-object peripheral lists.
* ``collisions`` (ch. 3): the collision list, one element per pair of
  objects in contact, and its collision pair list (particle, particle, d).
* ``timestep`` (ch. 4): d_min, d_max, s_max, k_max, m_min and a_max, then the
  halving sequence of t with ℓ (4.5) against p·d_min, and what chose t.
* ``forces`` (ch. 5, Figure 5): the force on one particle from each of its
  neighbours' springs and from its bumper springs, their sum, and the
  acceleration the engine found.
* ``chain`` (ch. 5, Figure 6): the separation test's queue, pointer and
  running count of peripheral particles, and the pieces of a redefinition.

The trace follows the linked engine, whose lists these are.  Per-interval
kinds print for the evaluations of steps ``first``..``last`` (``--trace-steps``);
step 0 is the evaluation before the first interval.  A ``Tracer`` is the
engine's observer (``observer.Observer``): the engine calls it, it never
reaches into the engine's work except to read.
"""

import math
import os
import sys

from . import creation, timestep
from .classes import NAME
from .errors import OptionError
from .figure5 import force_terms, sum_forces
from .printed import g as _g, count as _count, vec as _vec
from .objects import count_springs
from .observer import Observer
from .scene import TYPE_NAMES
from .shapes import MODULES

KINDS = ("grid", "voxels", "collisions", "timestep", "forces", "chain")
MAX_PAIRS = 12          # collision pairs listed per element; the rest are counted


def parse_kinds(text):
    """``grid,timestep`` or ``all`` -> a set of kinds; ValueError names a bad one."""
    kinds = set()
    for word in text.split(","):
        word = word.strip().lower()
        if word == "all":
            kinds.update(KINDS)
        elif word in KINDS:
            kinds.add(word)
        else:
            raise ValueError(f"unknown trace '{word}' (choose from {', '.join(KINDS)}, all)")
    return kinds


def parse_steps(text):
    """``5`` (from step 5 on) or ``5:8`` -> (first, last)."""
    first, _, last = text.partition(":")
    first = int(first) if first else 0
    last = int(last) if last else math.inf
    if first < 0 or last < first:
        raise ValueError(f"bad step range '{text}' (FIRST or FIRST:LAST, 0 <= FIRST <= LAST)")
    return first, last


class Tracer(Observer):
    def __init__(self, kinds, out=None, particle=None, steps=(0, math.inf)):
        self.kinds = set(kinds)
        self.out = out or sys.stdout
        self.particle = particle
        self.first, self.last = steps
        self.step = 0
        self.collision_list = None      # the last evaluation's collision list (ch. 3), as the engine reported it

    def step_started(self, step):
        self.step = step

    def on(self, kind):
        return kind in self.kinds and (kind == "grid" or self.first <= self.step <= self.last)

    def say(self, text=""):
        if self.out is None:
            return
        try:
            self.out.write(text + "\n")
        except BrokenPipeError:         # `acme-sim ... --trace grid | head`: the reader has gone
            self.closed()

    def closed(self):
        """Stop tracing, and point stdout at /dev/null so nothing else fails on it."""
        self.out = None
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except (OSError, ValueError):
            pass

    # -- ch. 2 ----------------------------------------------------------------
    def built(self, world):
        self.cutter = world.methods["cutter"]
        count = world.particle_count()
        if self.particle is not None and not 0 <= self.particle < count:
            raise OptionError(f"--particle {self.particle}: no such particle (the scene has particles 0..{count - 1})")
        if "grid" not in self.kinds:
            return
        for obj in world.objects:
            spec, grid = obj.spec, obj.grid
            cell = grid.cell
            counts = cell.shape
            self.say(f"grid of '{obj.name}' ({TYPE_NAMES[spec.type]}, cells {spec.cells}): "
                     + " x ".join(str(n) for n in counts) + f" nodes, l = {_g(grid.spacing)}, "
                     f"node (0{', 0' * (grid.dim - 1)}) at {_vec(grid.origin)}")
            self._scanline(spec, grid)
            plane = cell if grid.dim == 2 else cell[:, :, counts[2] // 2]
            seeds = {s for shape_seeds in grid.seeds for s in shape_seeds}
            if grid.dim == 3:
                k = counts[2] // 2
                self.say(f"  middle depth slice, z = {_g(grid.origin[2] + k * grid.spacing)} (node k = {k}):")
                seeds = {s[:2] for s in seeds if s[2] == k}
            for j in range(plane.shape[1] - 1, -1, -1):
                row = []
                for i in range(plane.shape[0]):
                    c = plane[i, j]
                    row.append("S" if (i, j) in seeds else ".o#"[c])
                self.say("  " + " ".join(row))
            n_per = int((cell == creation.PERIPHERAL).sum())
            n_int = int((cell == creation.INTERIOR).sum())
            self.say(f"  {n_per} peripheral + {n_int} interior = {n_per + n_int} particles; "
                     f"flood-fill seeds {sorted(s for shape_seeds in grid.seeds for s in shape_seeds)}")
            mat = obj.material
            names = {1: "axial", 2: "face diagonal" if grid.dim == 3 else "diagonal", 3: "body diagonal"}
            ks = ", ".join(f"{names[order]} k = {_g(k)} (k_extn = k/e^2 = {_g(mat.k_extn[order])})"
                           for order, k in sorted(mat.k_comp.items()))
            self.say(f"  defined: {obj.n_particles} particles (ids {obj.first_pid}..{obj.first_pid + obj.n_particles - 1} "
                     f"in the grid's order, x slowest), {count_springs(grid, obj.directions)} springs, "
                     f"m = {_g(obj.particle_mass)} each")
            self.say(f"  springs: {ks}; bumper k = Y*l = {_g(mat.bumper_comp)}")

    def _scanline(self, spec, grid):
        module = MODULES[spec.type]
        counts = grid.cell.shape
        j = counts[1] // 2
        fixed = [grid.origin[1] + j * grid.spacing]
        if grid.dim == 3:
            fixed.append(grid.origin[2] + (counts[2] // 2) * grid.spacing)
        exact = self.cutter == "exact"
        hits, nodes = [], []
        for shape in spec.shapes:
            mine = sorted((creation.ray_crossings(module) if exact else module.crossings)(shape, 0, fixed))
            hits += mine
            if exact:       # rounded inward: up where the line enters, down where it leaves
                nodes += [creation.inward_node(x, k % 2 == 0, grid.origin[0], grid.spacing) for k, x in enumerate(mine)]
            else:           # rounded to the nearest node
                nodes += [int(round((x - grid.origin[0]) / grid.spacing)) for x in mine]
        where = f"y = {_g(fixed[0])}" + (f", z = {_g(fixed[1])}" if grid.dim == 3 else "")
        how = "the nearest inside" if exact else "the nearest"
        self.say(f"  horizontal scan-line j = {j} ({where}) meets the boundary at x = "
                 + ", ".join(_g(x) for x in hits) + f" -> {how} nodes, peripheral: i = "
                 + ", ".join(str(n) for n in nodes))

    # -- ch. 3 ----------------------------------------------------------------
    def voxels(self, world):
        if not self.on("voxels"):
            return
        vox = world.voxels
        names = {obj.id: obj.name for obj in world.objects}
        size = " x ".join(_g(s) for s in vox.size)
        self.say(f"voxels at step {self.step}: {vox.n} per axis, each {size}; neighbourhood "
                 f"{2 * vox.reach + 1}^{vox.dim} voxels")
        for v in sorted(vox.lists):
            parts = []
            for oid, head in sorted(vox.lists[v].items()):
                ids = [p.id for p in vox.walk(head)]
                if ids:
                    parts.append(f"{names.get(oid, oid)}: " + " ".join(str(i) for i in ids))
            if parts:
                self.say(f"  voxel {v}  " + " | ".join(parts))

    def collisions(self, world, collisions):
        self.collision_list = collisions
        if not self.on("collisions"):
            return
        elements = list(collisions)
        which = "" if world.contact_all else " peripheral"
        reach = "2*d_t" if world.contact_all else "(1+p)*d_t"
        if elements:
            near = ""
        elif collisions.gap < world.voxels.clip:
            near = f"; the nearest{which} pair of two objects is {_g(collisions.gap)} apart"
        else:
            near = f"; no{which} pair of two objects within {reach} = {_g(world.voxels.clip)}"
        self.say(f"collision list at step {self.step}: {len(elements)} element(s), d_t = {_g(world.d_t)}{near}")
        if not world.contact_all:
            objs = list(world.objects)
            brute = sum(a.n_peripheral * b.n_peripheral for i, a in enumerate(objs) for b in objs[i + 1:])
            self.say(f"  {collisions.compared} pairs of peripheral particles compared (all pairs of two objects: {brute})")
        for el in elements:
            self.say(f"  '{el.obj_a.name}' x '{el.obj_b.name}': {len(el.pairs)} pair(s)")
            for a, b, d in el.pairs[:MAX_PAIRS]:
                self.say(f"    particle {a.id} - particle {b.id}   d = {_g(d)}")
            if len(el.pairs) > MAX_PAIRS:
                self.say(f"    ... and {len(el.pairs) - MAX_PAIRS} more")

    # -- ch. 4 ----------------------------------------------------------------
    def timestep(self, world, inputs, dt, trials, why):
        if not self.on("timestep"):
            return
        limit = world.fraction * inputs.d_min
        a_max = inputs.a_max()
        cap = timestep.stability_cap(inputs.omega2_max)
        self.say(f"timestep for step {self.step}: d_min {_g(inputs.d_min)}, d_max {_g(inputs.d_max)}, "
                 f"s_max {_g(inputs.s_max)}, k_max {_g(inputs.k_max)}, m_min {_g(inputs.m_min)} "
                 f"-> a_max {_g(a_max)}; p*d_min = {_g(limit)}")
        for t, ell, verdict in trials:
            if verdict in (timestep.NEAR, timestep.CLEAR, timestep.AT_CAP):
                side = ">=" if ell >= inputs.contact_gap else "<"
                verdict = f"{side} gap to the nearest contact {_g(inputs.contact_gap)}: {verdict.split(': ')[0]}" \
                    + (" (stable: t is under the cap)" if verdict == timestep.AT_CAP else " (stable)")
            else:
                verdict = ("< p*d_min: keep" if verdict == timestep.FITS else ">= p*d_min: halve")
            self.say(f"  t = {t:<12.6g} ell = {ell:<12.6g} {verdict}")
        if why == timestep.BY_CAP:
            self.say(f"  springs act: the stable cap 0.5*2/w_max = {_g(cap)} < {_g(trials[-1][0])}: t = {_g(dt)}")
        elif why == timestep.BY_FRAME:
            self.say(f"  the next frame is {_g(dt)} away: t = {_g(dt)}")
        elif why == timestep.WAITING:
            self.say(f"  t = {_g(dt)} (no spring acts yet; the stable cap {_g(cap)} applies once one does)")
        else:
            note = f" (under the stable cap {_g(cap)})" if math.isfinite(cap) and world.use.stable else ""
            self.say(f"  t = {_g(dt)}{note}")

    # -- ch. 5 ----------------------------------------------------------------
    def forces(self, world, engine, solution=None):
        if not self.on("forces"):
            return
        p = self._chosen(world)
        if p is None:
            if self.step == self.first:
                self.say(f"forces at step {self.step}: no colliding particle yet (choose one with --particle ID)")
            return
        obj = p.obj
        self.say(f"forces on particle {p.id} of '{obj.name}' ({NAME[p.cls]}) at step {self.step}, "
                 f"m = {_g(p.mass)}, at {_vec(p.pos)}:")
        if obj.fixed:
            self.say("  a fixed object: it never moves")
            return
        for text, _ in force_terms(world, engine, p, solution, self.collision_list):
            self.say("  " + text)
        if world.boundary == "wall":
            self.say("  (wall bumpers, if touching, are in the engine's a)")
        total = sum_forces(world, engine, p, solution, self.collision_list)
        self.say(f"  sum f = {_vec(total)};  a = sum f / m = {_vec([x / p.mass for x in total])};  "
                 f"engine's a = {_vec(p.acc)}")

    def _chosen(self, world):
        if self.particle is not None:
            for p in world.particles():
                if p.id == self.particle:
                    return p
            return None
        for el in self.collision_list or ():
            for a, b, d in el.pairs:
                return a if not a.obj.fixed else b
        return None

    def chain_start(self, obj, broken=()):
        if self.on("chain"):
            self.say(f"separation test of '{obj.name}' at step {self.step}: {obj.n_particles} particles, "
                     f"{obj.n_peripheral} peripheral")
            if broken:
                self.say("  springs broken in this interval (Figure 6a): " + " ".join(f"{a}-{b}" for a, b in broken))
            return self._chain_log
        return None

    def _chain_log(self, pointer, current, appended, count):
        if pointer is None:
            self.say(f"  queue seeded with peripheral particle {current.id}; count 1")
            return
        added = " ".join(str(q.id) for q in appended) or "-"
        self.say(f"  pointer {pointer:<3} at {current.id:<4} queue += {added:<24} count {count}")

    def chain_end(self, obj, count, pieces):
        if not self.on("chain"):
            return
        if pieces is None:
            self.say(f"  queue exhausted: {count} of {obj.n_peripheral} peripheral particles counted: one piece")
        else:
            self.say(f"  queue exhausted: {count} of {obj.n_peripheral} peripheral particles counted: broken")
            self.say("  redefined: " + ", ".join(f"'{piece.name}' ({_count(piece.n_particles, 'particle')}, "
                                                    f"{piece.n_peripheral} peripheral)" for piece in pieces))


__all__ = ["Tracer", "KINDS", "parse_kinds", "parse_steps"]
