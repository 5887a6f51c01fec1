"""The grid from the accuracy asked for (thesis ch. 7: "The user should also
be relieved of supplying the grid size for an object"): ``cells auto``.

For each object with ``cells auto`` the smallest rung of ``LADDER`` that
meets the scene's ``accuracy E`` (a relative error, ``DEFAULT_ACCURACY``
unless the scene says) under every rule below is chosen; ``cells N`` keeps
its N.  The rules, in the order they are tried:

1. **geometry**: the area (2D) or volume (3D) the particles stand for,
   n·l^dim, within E of the shape's own (``area_or_volume`` of its shape
   module; for a spline or a mesh, or several shapes, the particles' measure
   on the finest rung under ``REFERENCE_NODES`` nodes);
2. **thickness**: at most ``EDGE_FRACTION`` (2/3) of the particles
   peripheral.  A long part r rows thick is 2/r edge: a rod three rows wide is
   all edge but one row (2/3, and its ends push it over), so this asks for 4
   rows across the thinnest part;
3. **impacts**: for the relative speed the object can meet another with (the
   start velocities, gravity's fall across the extents, a wall's mirror), the
   impact error the study measured at that fraction of the lattice's wave
   speed c = l·√(Y·l/m) within E.  The data (``data/resolution.json``, from
   ``tools/resolution_fit.py``): 2D, two rods' contact time; 3D, two spheres'
   restitution; each against its finest grid, at 1-20% of c.  A rung's error
   is the largest measured at it or at any finer rung (an error that falls
   unevenly is not trusted until it stays down); between two speeds the larger
   of the two rows; beyond the finest rung the fitted law C·cells^−p;
4. **consistency**: objects that can touch get spacings within
   ``SPACING_RATIO`` of each other (d_t is the largest spacing, so one coarse
   object makes every contact coarse): a ``cells auto`` object is refined
   until it is, as far as its ladder goes (past that, a warning names both);
   a ``cells N`` object that breaks it is warned of.

``resolve(scene, cutter)`` returns one ``Choice`` per object: what was
chosen and the rule that set it; the scene is left as it was read.
``resolved(scene, choices)`` is the scene with the chosen cells, a copy, what
a run builds its world from.
"""

import dataclasses
import json
import math
import os
from functools import lru_cache

import numpy as np

from . import creation
from .classes import PERIPHERAL, UNDEFINED
from .errors import SceneError
from .objects import lattice_wave_speed
from .scene import size_problem
from .shapes import MODULES

DEFAULT_ACCURACY = 0.05
SPACING_RATIO = 2.0
EDGE_FRACTION = 2.0 / 3.0
LADDER = {2: (8, 10, 12, 16, 20, 24, 32, 40, 48, 64, 80, 96, 128, 160, 192, 256, 320, 384, 512),
          3: (4, 5, 6, 8, 10, 12, 16, 20, 24, 32, 40, 48, 64, 80, 96, 128, 160, 192, 256)}
REFERENCE_NODES = 2.0e6          # the finest grid a shape without an exact measure is measured on
MAX_NODES = 4.0e7                # rungs with larger grids are not tried
DATA = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data", "resolution.json")
MEASURES = {2: "contact time", 3: "restitution"}


@dataclasses.dataclass
class Choice:
    """One object's grid: ``cells``, its spacing, and why (``rule``, ``why``)."""

    name: str
    cells: int
    spacing: float
    auto: bool
    rule: str = "given"              # geometry | thickness | impacts | consistency | coarsest | given
    why: str = ""
    checks: dict = dataclasses.field(default_factory=dict)   # rule -> the measured or predicted error
    warning: str = ""

    def lines(self):
        """The choice, then one indented line per rule (``why`` is ``; ``-separated)."""
        if not self.auto:
            return [f"'{self.name}' cells {self.cells} (l = {self.spacing:.4g})"] + (
                [f"  warning: {self.warning}"] if self.warning else [])
        head = f"'{self.name}' cells auto -> {self.cells} (l = {self.spacing:.4g}), set by {self.rule}"
        return [head] + [f"  {part}" for part in self.why.split("; ") if part] + (
            [f"  warning: {self.warning}"] if self.warning else [])


@lru_cache(maxsize=1)
def load_data(path=DATA):
    with open(path, encoding="utf-8") as handle:
        return json.load(handle)


# -- the impact rule: the study's errors -------------------------------------------------
def _envelope(rungs, errors, cells):
    """The largest error measured at ``cells`` or any finer rung (inf below the first)."""
    if cells < rungs[0]:
        return math.inf
    return max(e for n, e in zip(rungs, errors) if n >= cells) if cells <= rungs[-1] else None


def impact_error(dim, cells, fraction, data=None):
    """The impact error predicted at ``cells`` and ``fraction`` of c: (error, how)."""
    data = data or load_data()
    table = data[str(dim)]
    fractions, rungs = data["fractions"], table["rungs"]
    below = [i for i, f in enumerate(fractions) if f <= fraction] or [0]
    above = [i for i, f in enumerate(fractions) if f >= fraction] or [len(fractions) - 1]
    rows = sorted({below[-1], above[0]})
    out, how = 0.0, "measured"
    for i in rows:
        err = _envelope(rungs, table["errors"][i], cells)
        if err is None:
            c, p = table["laws"][i]
            err, how = c * cells ** -p, f"law {c:.3g}·cells^-{p:.2f}"
        out = max(out, err)
    return out, how


def data_fractions(data=None):
    return (data or load_data())["fractions"]


def start_speed(scene, spec, cutter="exact"):
    """How fast ``spec`` can be moving when it meets something: its start speed,
    plus the fall across the extents under gravity (0 for a fixed object)."""
    if spec.fixed:
        return 0.0
    g = math.sqrt(sum(x * x for x in scene.gravity)) if scene.gravity else 0.0
    v = math.sqrt(sum(x * x for x in spec.velocity))
    if g:
        axis = max(range(scene.dim), key=lambda a: abs(scene.gravity[a]))
        lo, hi = creation.object_bounds(spec, cutter)
        drop = lo[axis] - scene.lo[axis] if scene.gravity[axis] < 0 else scene.hi[axis] - hi[axis]
        v = math.sqrt(v * v + 2.0 * g * max(drop, 0.0))      # the fall to the extents' floor
    return v


def impact_speed(scene, spec, cutter="exact", speeds=None):
    """The largest relative speed ``spec`` can meet another object (or a wall) with:
    start speeds, plus the fall across the extents under gravity.  ``speeds``: every
    object's ``start_speed``, when the caller has them (one pass, not one per object)."""
    if speeds is None:
        speeds = [start_speed(scene, o, cutter) for o in scene.objects]
    own = next(v for o, v in zip(scene.objects, speeds) if o is spec)
    others = [v for o, v in zip(scene.objects, speeds) if o is not spec and not (o.fixed and spec.fixed)]
    best = max((own + v for v in others), default=0.0)
    if scene.boundary != "open":
        best = max(best, 2.0 * own)
    return best


# -- the geometry rules ------------------------------------------------------------------
def _with_cells(spec, cells):
    return dataclasses.replace(spec, cells=cells)


def nodes_at(spec, cells, cutter):
    counts, _, _ = creation.grid_shape(_with_cells(spec, cells), cutter)
    return float(np.prod(counts, dtype=np.float64))


def lattice(spec, cells, cutter):
    """(particles, peripheral particles, spacing) of ``spec``'s grid at ``cells``."""
    grid = creation.make_grid(_with_cells(spec, cells), cutter)
    filled = grid.cell != UNDEFINED
    return int(filled.sum()), int((grid.cell == PERIPHERAL).sum()), grid.spacing


def exact_measure(spec, dim, cutter):
    """The shape's own area or volume, or the particles' on the finest affordable rung."""
    module = MODULES[spec.type]
    if len(spec.shapes) == 1 and hasattr(module, "area_or_volume"):
        return module.area_or_volume(spec.shapes[0], dim), "exact"
    fine = max((n for n in LADDER[dim] if nodes_at(spec, n, cutter) <= REFERENCE_NODES), default=LADDER[dim][0])
    n, _, l = lattice(spec, fine, cutter)
    return n * l ** dim, f"{fine}-cell grid's"


def wave_speed(spec, particles, spacing):
    """c of ``spec``'s lattice at ``spacing`` before the object exists (k = Y·l, (5.1))."""
    return lattice_wave_speed(spacing, spec.youngs * spacing, particles, spec.mass)


# -- choosing ----------------------------------------------------------------------------
def _rules(scene, spec, cells, cutter, accuracy, reference, speed, data):
    """Every rule at ``cells``: ({rule: (error or measure, passes, text)}, the
    impact's fraction of c, 0 when nothing can hit the object)."""
    dim = scene.dim
    n, edge, l = lattice(spec, cells, cutter)
    out = {}
    measure = n * l ** dim
    err = abs(measure / reference[0] - 1.0) if reference[0] > 0 else math.inf
    out["geometry"] = (err, err <= accuracy, f"geometry: {'area' if dim == 2 else 'volume'} within {err:.1%} of "
                                            f"the {reference[1]} {'area' if dim == 2 else 'volume'}")
    frac = edge / max(n, 1)
    out["thickness"] = (frac, frac <= EDGE_FRACTION, f"thickness: {frac:.0%} of {n} particles peripheral "
                                                   f"(at most 2/3: 4 rows across)")
    fraction = 0.0
    if speed > 0 and n > 0:                          # no particles at all: the geometry rule fails
        fraction = speed / wave_speed(spec, n, l)
        err, how = impact_error(dim, cells, fraction, data)
        out["impacts"] = (err, err <= accuracy, f"impacts: {MEASURES[dim]} within {err:.1%} at {fraction:.1%} of c "
                                                f"({how}, {dim}D study)")
    return out, fraction


def _copy(scene):
    """``scene`` with copies of its object blocks (their cells may be set)."""
    return dataclasses.replace(scene, objects=[dataclasses.replace(spec) for spec in scene.objects])


def resolved(scene, choices):
    """A copy of ``scene`` whose ``cells auto`` objects have the cells
    ``choices`` (``resolve``'s) give them; ``scene`` itself is not changed."""
    out = _copy(scene)
    for spec, choice in zip(out.objects, choices):
        if spec.auto:
            spec.cells = choice.cells
    return out


def resolve(scene, cutter="exact", data=None, progress=None):
    """The cells of every ``cells auto`` object: a ``Choice`` per object
    (``resolved`` makes the scene with them; ``scene`` is not changed).
    ``progress(done, total, name)``, if given, after each object (a scene of
    a thousand auto objects tries some eight thousand grids: seconds)."""
    scene = _copy(scene)                          # (worked on: the refinement sets cells as it goes)
    accuracy = scene.accuracy if scene.accuracy is not None else DEFAULT_ACCURACY
    top = max(data_fractions(data))
    choices = []
    ladder = LADDER[scene.dim]
    speeds = [start_speed(scene, o, cutter) for o in scene.objects]
    for done, spec in enumerate(scene.objects):
        if progress and done:
            progress(done, len(scene.objects), scene.objects[done - 1].name)
        problem = size_problem(spec, cutter)
        if problem:
            raise SceneError(scene.path, spec.line, problem)
        extent = max(h - l for l, h in zip(*creation.object_bounds(spec, cutter)))
        if not spec.auto:
            choices.append(Choice(spec.name, spec.cells, extent / spec.cells, False))
            continue
        reference = exact_measure(spec, scene.dim, cutter)
        speed = impact_speed(scene, spec, cutter, speeds)
        chosen, rules, fraction, coarser = None, {}, 0.0, None      # coarser: (cells, its failing rules' texts)
        for cells in ladder:
            if nodes_at(spec, cells, cutter) > MAX_NODES:
                break
            rules, fraction = _rules(scene, spec, cells, cutter, accuracy, reference, speed, data)
            bad = [k for k, (_, ok, _) in rules.items() if not ok]
            if not bad:
                chosen = cells
                break
            coarser = (cells, bad, [rules[k][2] for k in bad])
        checks = {k: v[0] for k, v in rules.items()}
        if chosen is None:
            chosen = coarser[0] if coarser else ladder[0]
            warning = (f"no rung up to {chosen} cells meets accuracy {accuracy:g} ({'; '.join(coarser[2])})"
                       if coarser else "")
            choice = Choice(spec.name, chosen, extent / chosen, True, "coarsest", "the finest rung tried",
                            checks, warning)
        else:
            why = "; ".join(text for _, _, text in rules.values())
            if coarser:
                why += f"; one rung coarser, {coarser[0]} cells: " + ", ".join(coarser[2])
            choice = Choice(spec.name, chosen, extent / chosen, True, coarser[1][0] if coarser else "coarsest", why,
                            checks)
        if fraction > top:
            choice.warning = "; ".join(w for w in (choice.warning, (
                f"it can meet others at {fraction:.0%} of its lattice's c, beyond the {top:.0%} the impact "
                f"study measured: the error above is the {top:.0%} row's")) if w)
        choices.append(choice)
        spec.cells = chosen
    if progress:
        progress(len(scene.objects), len(scene.objects), scene.objects[-1].name)
    _consistency(scene, choices, cutter)
    return choices


def _consistency(scene, choices, cutter):
    """Refine auto objects until spacings of objects that can touch are within SPACING_RATIO.

    An object only ever moves up its ladder, and only when that makes it finer, so the
    passes end: at most one per rung of every object.  An object whose ladder runs out
    (its finest rung, or the finest under ``MAX_NODES``, is still too coarse) stays
    there with a warning naming the object it cannot match."""
    specs = scene.objects
    ladder = LADDER[scene.dim]
    spacings = [c.spacing for c in choices]
    ran_out = {}                     # object index -> the warning of a ladder that ran out
    for _ in range(len(specs) * len(ladder) + 1):
        changed = False
        finest = _finest_others(specs, spacings)
        for i, (spec, ch) in enumerate(zip(specs, choices)):
            if finest[i] is None:
                continue
            near, j = finest[i]
            other = specs[j].name
            if ch.spacing <= SPACING_RATIO * near * (1 + 1e-9):
                ran_out.pop(i, None)
                continue
            if not ch.auto:
                ch.warning = (f"its spacing is {ch.spacing / near:.2g}x '{other}''s (more than "
                              f"{SPACING_RATIO:g}x: every contact is as coarse as d_t = the largest spacing); "
                              f"give it cells auto or more cells")
                continue
            extent = ch.spacing * ch.cells
            affordable = [n for n in ladder if n > ch.cells and nodes_at(spec, n, cutter) <= MAX_NODES]
            finer = [n for n in affordable if extent / n <= SPACING_RATIO * near * (1 + 1e-9)]
            cells = finer[0] if finer else (affordable[-1] if affordable else ch.cells)
            if cells != ch.cells:
                ch.cells, ch.spacing, ch.rule = cells, extent / cells, "consistency"
                ch.why = (f"spacing within {SPACING_RATIO:g}x of '{other}''s l = {near:.4g} "
                          f"(objects that can touch); its own rules asked for less")
                spec.cells, spacings[i] = cells, ch.spacing
                finest = _finest_others(specs, spacings)
                changed = True
            if not finer:
                ch.why = (f"as fine as its ladder goes towards '{other}''s l = {near:.4g} "
                          f"(objects that can touch); its own rules asked for less")
                ran_out[i] = (f"its finest rung, {ch.cells} cells (l = {ch.spacing:.4g}), is still "
                              f"{ch.spacing / near:.2g}x '{other}''s spacing, more than {SPACING_RATIO:g}x: every "
                              f"contact with '{other}' is as coarse as d_t = {ch.spacing:.4g}; give '{spec.name}' "
                              f"cells {math.ceil(extent / (SPACING_RATIO * near) - 1e-9)} or more, or '{other}' "
                              f"fewer cells")
        if not changed:
            break
    for i, text in ran_out.items():
        choices[i].warning = "; ".join(w for w in (choices[i].warning, text) if w)


def _finest_others(specs, spacings):
    """For each object, (the finest spacing among the others it can touch, that one's
    index), or None; ties go to the first name.  From the two finest of all objects and
    the two finest movable ones, so a pass costs O(n log n), not O(n²)."""
    def two_finest(indices):
        return sorted(indices, key=lambda k: (spacings[k], specs[k].name))[:2]
    every = two_finest(range(len(specs)))
    movable = two_finest([k for k, s in enumerate(specs) if not s.fixed])
    out = []
    for i, spec in enumerate(specs):
        pool = movable if spec.fixed else every                 # two fixed objects never touch
        j = next((k for k in pool if k != i), None)
        out.append(None if j is None else (spacings[j], j))
    return out


def report(scene, choices):
    """The lines a run prints: one per object with cells auto (and every warning)."""
    accuracy = scene.accuracy if scene.accuracy is not None else DEFAULT_ACCURACY
    out = []
    for c in choices:
        if c.auto or c.warning:
            lines = c.lines()
            out += [(f"cells auto (accuracy {accuracy:g}): " if c.auto else "") + lines[0]] + lines[1:]
    return out
