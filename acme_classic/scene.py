"""The scene file (docs/FORMATS.md, 'Scene file'): plain text in, a validated ``Scene`` out.

The thesis read "all user input ... entirely from a data file before anything
else is done" (ch. 7).  This module is that data file's grammar:

    extents 0 0 40 40            # 4 numbers: 2D scene, 6 numbers: 3D scene
    frames 50
    object left                  # one block per object (ch. 2 attributes)
      type circle
      velocity 2 0
      color 255 0 0
      mass 1
      youngs 2000
      restitution 0.8
      cells 20
      center 10 20
      radius 6
    end

Every error is a ``SceneError`` naming ``FILE:LINE`` and what is wrong; the
whole file is checked before any object is created, so a bad scene writes
nothing.  Each shape type checks its own data (``prepare`` in its module of
``shapes/``).  Geometry that needs the object grid (overlaps, particle counts)
is checked later by ``model.build_world`` / ``model.check_memory`` with the
same kind of error.

Required in an object block: ``type``, ``mass``, ``youngs``, ``restitution``,
``cells`` (a whole number, or ``auto``: the grid from the scene's
``accuracy``, see ``resolution``) and the shape data.  Optional: ``velocity`` (0), ``spin`` (0),
``color`` (255 255 255), ``dent`` (0, never), ``fracture`` (0, never),
``fixed`` (no), ``friction`` (0, frictionless as in the thesis).
"""

import math
import re
import unicodedata
from dataclasses import dataclass, field

from .creation import object_bounds
from .errors import Reader, SceneError, suggest
from .methods import METHODS, choose
from .shapes import MODULES

# ---------------------------------------------------------------------------
# Table I of the thesis: object types and identification numbers.
TYPE_NAMES = {0: "circle", 1: "sphere", 2: "polygon", 3: "mesh", 4: "curve", 5: "surface"}
TYPE_IDS = {name: num for num, name in TYPE_NAMES.items()}
TYPE_DIM = {0: 2, 1: 3, 2: 2, 3: 3, 4: 2, 5: 3}

GLOBAL_KEYWORDS = {
    "extents", "frames", "interval", "fraction", "voxels", "frame_time",
    "gravity", "boundary", "classic", "accuracy", *METHODS,
}
# Object attributes that are one number: (attribute on ObjectSpec, the test, what it must be).
NUMBER_ATTRIBUTES = {
    "mass": ("mass", lambda v: v > 0, "must be > 0"),
    "youngs": ("youngs", lambda v: v > 0, "must be > 0"),
    "restitution": ("restitution", lambda v: 0 < v <= 1, "must be in (0, 1]"),
    "dent": ("dent", lambda v: 0 <= v < 1, "must be in [0, 1) (a fraction of the rest length)"),
    "fracture": ("fracture", lambda v: v >= 0, "must be >= 0 (a fraction of the creation length)"),
    "yield": ("yield_stress", lambda v: v > 0, "must be > 0 (a stress, in the units of youngs)"),
    "strength": ("strength", lambda v: v > 0, "must be > 0 (a stress, in the units of youngs)"),
    "toughness": ("toughness", lambda v: v > 0, "must be > 0 (an energy per unit area of crack; per unit length in 2D)"),
    "friction": ("friction", lambda v: 0 <= v < math.inf, "must be >= 0 (Coulomb's coefficient μ)"),
}
# At most one of each group: the threshold as a fraction, or the material property it comes from.
EXCLUSIVE = (("dent", "yield"), ("fracture", "strength", "toughness"))
OBJECT_KEYWORDS = {"type", "velocity", "spin", "color", "colour", "cells", "fixed", *NUMBER_ATTRIBUTES}
# Shape data keywords, by the object type they belong to.
SHAPE_KEYWORDS = {
    0: {"center", "radius"},
    1: {"center", "radius"},
    2: {"vertex"},
    3: {"vertex", "edge", "face"},
    4: {"degree", "control", "knots"},
    5: {"degree", "size", "control", "knots_u", "knots_v"},
}
ALL_SHAPE_KEYWORDS = set().union(*SHAPE_KEYWORDS.values())
# Shape keywords that may appear many times in one shape.
REPEATABLE = {"vertex", "edge", "face", "control"}

NAME_RE = re.compile(r"^[A-Za-z0-9_.\-]+$")
# A line ends at \n (a \r before it is dropped); every other control character (C0 but the tab,
# DEL, C1) and the Unicode line and paragraph separators is refused where it stands: str.splitlines()
# would break a line there that no editor, grep or diff shows as broken.
HIDDEN_RE = re.compile("[\x00-\x08\x0a-\x1f\x7f-\x9f\u2028\u2029]")


@dataclass
class Shape:
    """One closed shape of an object: its data lines, keyword -> [(values, line)].
    ``cache`` holds what its shape module works out once from them (a spline's
    samples and extents, a polygon's edges)."""

    line: int
    data: dict = field(default_factory=dict)
    cache: dict = field(default_factory=dict, compare=False, repr=False)

    def one(self, key):
        """The single (values, line) of ``key``, or None."""
        entries = self.data.get(key)
        return entries[0] if entries else None


@dataclass
class ObjectSpec:
    """An object block as the user wrote it (ch. 2 "object attributes")."""

    name: str
    line: int
    type: int = None
    velocity: tuple = None
    spin: tuple = None
    color: tuple = (255, 255, 255)
    mass: float = None
    youngs: float = None
    restitution: float = None
    dent: float = 0.0
    fracture: float = 0.0
    yield_stress: float = None       # ``yield``: dent = yield / youngs
    strength: float = None           # fracture = strength / youngs
    toughness: float = None          # fracture from the energy per unit crack area (materials)
    cells: int = None
    auto: bool = False               # ``cells auto``: ``resolution.resolve`` sets cells (ch. 7)
    fixed: bool = False
    friction: float = 0.0            # Coulomb's μ against other objects and walls (ch. 7's friction module)
    shapes: list = field(default_factory=list)
    lines: dict = field(default_factory=dict)   # attribute -> line number


@dataclass
class Scene:
    """A validated scene: global directives and object blocks (docs/FORMATS.md, 'Scene file')."""

    path: str
    dim: int = None
    lo: tuple = None
    hi: tuple = None
    frames: int = 100
    interval: int = 1
    fraction: float = 0.5
    voxels: int = 8
    accuracy: float = None           # ``accuracy E``: the relative error ``cells auto`` meets (resolution)
    frame_time: float = None
    gravity: tuple = None
    boundary: str = "open"
    classic: bool = False
    method_directives: dict = field(default_factory=dict)   # as written
    objects: list = field(default_factory=list)
    lines: dict = field(default_factory=dict)
    last_line: int = 1
    text: str = ""                   # the file as read (a checkpoint is checked against it)

    def methods(self, classic_flag=False, overrides=None):
        """The methods in force (``methods.choose``): defaults, then the
        scene's ``classic yes``, its own method lines, the ``--classic`` flag,
        the single flags (``overrides``)."""
        return choose(self.classic, self.method_directives, classic_flag, overrides)


def parse_scene(path):
    """Read and validate the scene file at ``path``."""
    try:
        with open(path, encoding="utf-8", newline="") as handle:     # no newline translation: a lone \r
            text = handle.read()                                      # is refused where it stands
    except OSError as exc:
        raise SceneError(path, None, f"cannot read scene file: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise SceneError(path, None, "scene file is not UTF-8 text") from None
    return parse_scene_text(text, path)


def parse_scene_text(text, path="<scene>"):
    """Parse scene text; ``path`` is used in error messages."""
    rd = Reader(path)
    scene = Scene(path=path, text=text.replace("\r\n", "\n"))      # the text a checkpoint is checked against
    current = None          # ObjectSpec being read
    shape = None            # its current Shape
    names = {}

    lines = split_lines(text)
    for lineno, raw in enumerate(lines, start=1):
        hidden = HIDDEN_RE.search(raw)
        if hidden:
            char = hidden.group()
            rd.fail(lineno, f"column {hidden.start() + 1} holds the control character U+{ord(char):04X} "
                            f"({unicodedata.name(char, _CONTROL_NAMES.get(char, 'a control character'))}); "
                            f"a scene line ends only at a newline: remove it")
        tokens = raw.split("#", 1)[0].split()
        if not tokens:
            continue
        key, args = tokens[0].lower(), tokens[1:]
        if key == "acme-frame":
            rd.fail(lineno, "this is a frame file (what acme-sim writes, 'ACME-FRAME 1'), not a scene file: give "
                            "acme-sim the scene that made it, and acme-animate or acme-export the folder of frames")

        if key == "object":
            if current is not None:
                rd.fail(lineno, f"'object' inside object '{current.name}' (missing 'end' for the block at line {current.line})")
            if len(args) != 1:
                rd.fail(lineno, "object needs exactly one name: object NAME")
            name = args[0]
            if not NAME_RE.match(name):
                rd.fail(lineno, f"object name '{name}' may hold only letters, digits, _ - .")
            if name in names:
                rd.fail(lineno, f"object name '{name}' is already used at line {names[name]}")
            names[name] = lineno
            current = ObjectSpec(name=name, line=lineno)
            shape = Shape(line=lineno)
            current.shapes.append(shape)
            continue

        if key == "end":
            if current is None:
                rd.fail(lineno, "'end' without an 'object' block")
            if args:
                rd.fail(lineno, "'end' takes no arguments")
            current.lines["end"] = lineno
            scene.objects.append(current)
            current = shape = None
            continue

        if current is None:
            if key in GLOBAL_KEYWORDS:
                _global_directive(rd, scene, key, args, lineno)
            elif key in OBJECT_KEYWORDS or key in ALL_SHAPE_KEYWORDS or key == "shape":
                rd.fail(lineno, f"'{key}' is an object attribute; it belongs inside an 'object NAME ... end' block")
            else:
                rd.fail(lineno, f"unknown keyword '{tokens[0]}'"
                        + suggest(key, GLOBAL_KEYWORDS | OBJECT_KEYWORDS | ALL_SHAPE_KEYWORDS | {"object"}))
            continue

        # Inside an object block.
        if key == "shape":
            if args:
                rd.fail(lineno, "'shape' takes no arguments")
            if not shape.data:
                rd.fail(lineno, "'shape' starts another shape, but the one before it has no data yet")
            shape = Shape(line=lineno)
            current.shapes.append(shape)
        elif key in OBJECT_KEYWORDS:
            _object_attribute(rd, scene, current, key, args, lineno)
        elif key in ALL_SHAPE_KEYWORDS:
            if key not in REPEATABLE and key in shape.data:
                rd.fail(lineno, f"'{key}' given twice in one shape (first at line {shape.data[key][0][1]}); start another with 'shape'")
            shape.data.setdefault(key, []).append((args, lineno))
        elif key in GLOBAL_KEYWORDS:
            rd.fail(lineno, f"'{key}' is a global directive; it belongs before the object blocks, not inside object '{current.name}'")
        else:
            shape_words = SHAPE_KEYWORDS.get(current.type, ALL_SHAPE_KEYWORDS)
            rd.fail(lineno, f"unknown keyword '{tokens[0]}' in object '{current.name}'"
                    + suggest(key, OBJECT_KEYWORDS | shape_words | {"end", "shape"}))

    if current is not None:
        rd.fail(current.line, f"object '{current.name}' has no 'end'")
    scene.last_line = max(1, len(lines))
    _validate(rd, scene)
    return scene


_CONTROL_NAMES = {"\x0b": "LINE TABULATION", "\x0c": "FORM FEED", "\r": "CARRIAGE RETURN", "\x85": "NEXT LINE",
                  "\x1c": "FILE SEPARATOR", "\x1d": "GROUP SEPARATOR", "\x1e": "RECORD SEPARATOR",
                  "\x00": "NULL", "\x7f": "DELETE"}


def split_lines(text):
    r"""The lines an editor shows: split at \n only, a \r\n's \r dropped, no empty
    line after a final newline."""
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    return [line[:-1] if line.endswith("\r") else line for line in lines]


# The global directives of one number: (its range, the range in words, what it is).
ONE_NUMBER = {
    "accuracy": (lambda v: 0 < v < 1, "in (0, 1)", " (a relative error, e.g. 0.05)"),
    "fraction": (lambda v: 0 < v <= 1, "in (0, 1]", ""),
    "frame_time": (lambda v: v > 0, "> 0", ""),
}


def _global_directive(rd, scene, key, args, line):
    if key in scene.lines:
        rd.fail(line, f"'{key}' given twice (first at line {scene.lines[key]})")
    scene.lines[key] = line
    if key == "extents":
        vals = rd.numbers(args, line, "extents", (4, 6))
        dim = len(vals) // 2
        lo, hi = vals[:dim], vals[dim:]
        for axis in range(dim):
            if not hi[axis] > lo[axis]:
                rd.fail(line, f"extents: upper corner must exceed lower corner on axis {'xyz'[axis]} ({lo[axis]} >= {hi[axis]})")
        scene.dim, scene.lo, scene.hi = dim, lo, hi
    elif key in ("frames", "interval", "voxels"):
        if len(args) != 1:
            rd.fail(line, f"{key} needs one whole number")
        value = rd.integer(args[0], line, key)
        if value < 1:
            rd.fail(line, f"{key} must be at least 1, got {value}")
        setattr(scene, key, value)
    elif key in ONE_NUMBER:
        within, must, hint = ONE_NUMBER[key]
        if len(args) != 1:
            rd.fail(line, f"{key} needs one number{hint}")
        value = rd.number(args[0], line, key)
        if not within(value):
            rd.fail(line, f"{key} must be {must}{hint}, got {args[0]}")
        setattr(scene, key, value)
    elif key == "gravity":
        scene.gravity = rd.numbers(args, line, "gravity", (2, 3))
    elif key == "boundary":
        if len(args) != 1 or args[0].lower() not in ("open", "wall"):
            rd.fail(line, f"boundary must be open or wall, got '{' '.join(args)}'")
        scene.boundary = args[0].lower()
    elif key == "classic":
        scene.classic = rd.yes_no(args, line, "classic")
    else:  # a method
        choices = METHODS[key][0]
        if len(args) != 1 or args[0].lower() not in choices:
            rd.fail(line, f"{key} must be {' or '.join(choices)}, got '{' '.join(args)}'")
        scene.method_directives[key] = args[0].lower()


def _object_attribute(rd, scene, obj, key, args, line):
    if key == "colour":
        key = "color"
    if key in obj.lines:
        rd.fail(line, f"'{key}' given twice in object '{obj.name}' (first at line {obj.lines[key]})")
    obj.lines[key] = line
    if key == "type":
        if len(args) != 1:
            rd.fail(line, "type needs one value: 0-5 or circle, sphere, polygon, mesh, curve, surface")
        word = args[0].lower()
        if word in TYPE_IDS:
            obj.type = TYPE_IDS[word]
        else:
            try:
                obj.type = int(word)
            except ValueError:
                rd.fail(line, f"unknown object type '{args[0]}' (0-5 or circle, sphere, polygon, mesh, curve, surface)")
            if obj.type not in TYPE_NAMES:
                rd.fail(line, f"object type must be 0-5, got {args[0]}")
    elif key in ("velocity", "spin"):
        obj.lines[key] = line
        setattr(obj, key, rd.numbers(args, line, key))
    elif key == "color":
        if len(args) != 3:
            rd.fail(line, f"color needs 3 numbers (red green blue), got {len(args)}")
        rgb = tuple(rd.integer(tok, line, "color") for tok in args)
        if any(not 0 <= c <= 255 for c in rgb):
            rd.fail(line, f"color values must be in 0..255, got {' '.join(args)}")
        obj.color = rgb
    elif key in NUMBER_ATTRIBUTES:
        name, ok, must = NUMBER_ATTRIBUTES[key]
        if len(args) != 1:
            rd.fail(line, f"{key} needs one number")
        value = rd.number(args[0], line, key, must)
        if not ok(value):
            rd.fail(line, f"{key} {must}, got {args[0]}")
        setattr(obj, name, value)
    elif key == "cells":
        if len(args) != 1:
            rd.fail(line, "cells needs one whole number, or auto")
        if args[0].lower() == "auto":
            obj.auto, obj.cells = True, None
            return
        value = rd.integer(args[0], line, "cells")
        if value < 2:
            rd.fail(line, f"cells must be at least 2, got {value}")
        obj.cells = value
    elif key == "fixed":
        obj.fixed = rd.yes_no(args, line, "fixed")


def _validate(rd, scene):
    """Whole-scene checks once every line is read."""
    if scene.dim is None:
        where = scene.objects[0].line if scene.objects else scene.last_line
        rd.fail(where, "missing 'extents' (x0 y0 x1 y1 for 2D, x0 y0 z0 x1 y1 z1 for 3D)")
    dim = scene.dim
    if scene.gravity is not None and len(scene.gravity) != dim:
        rd.fail(scene.lines["gravity"], f"gravity needs {dim} numbers in a {dim}D scene, got {len(scene.gravity)}")
    if not scene.objects:
        rd.fail(scene.last_line, "the scene has no objects (add an 'object NAME ... end' block)")
    for obj in scene.objects:
        for attr in ("type", "mass", "youngs", "restitution", "cells"):
            if getattr(obj, attr) is None and not (attr == "cells" and obj.auto):
                rd.fail(obj.line, f"object '{obj.name}' is missing '{attr}'")
        for group in EXCLUSIVE:
            given = sorted((obj.lines[k], k) for k in group if k in obj.lines)
            if len(given) > 1:
                (first_line, first), (line, key) = given[0], given[1]
                rd.fail(line, f"object '{obj.name}': give one of {', '.join(group)}, not {first} (line "
                        f"{first_line}) and {key}")
        tname = TYPE_NAMES[obj.type]
        if TYPE_DIM[obj.type] != dim:
            rd.fail(obj.lines["type"], f"object '{obj.name}': a {tname} (type {obj.type}) needs a {TYPE_DIM[obj.type]}D scene, but extents make this one {dim}D")
        obj.velocity = _vector(rd, obj, "velocity", dim, dim)
        obj.spin = _vector(rd, obj, "spin", 1 if dim == 2 else 3, dim)
        allowed = SHAPE_KEYWORDS[obj.type]
        for shape in obj.shapes:
            for key, entries in shape.data.items():
                if key not in allowed:
                    rd.fail(entries[0][1], f"'{key}' is not shape data for a {tname} (type {obj.type}); a {tname} takes {', '.join(sorted(allowed))}")
            MODULES[obj.type].prepare(rd, obj, shape, dim)
        _check_size(rd, obj)


# An object's lattice needs digits to itself: at least RELATIVE_SIZE of its coordinates
# across leaves 1e-7/512 ≈ 2e-10 of them to a spacing of the finest cells auto rung, a
# millionth of it still above float64's 2.2e-16 (an object 1e-16 across at x = 10 is 0
# across in floating point, and its grid had no nodes).
RELATIVE_SIZE = 1e-7


def size_problem(obj, cutter, bounds=None):
    """Why ``obj`` cannot be cut into cells where it stands under ``cutter`` (too
    small for its coordinates, or an outline that is not finite), or None;
    ``bounds``, its extents under ``cutter`` if they are at hand."""
    lo, hi = bounds or object_bounds(obj, cutter)
    extent = max(h - l for l, h in zip(lo, hi))
    scale = max(max(abs(x) for x in lo), max(abs(x) for x in hi))
    if not (math.isfinite(extent) and math.isfinite(scale)):
        return f"object '{obj.name}': its outline is not finite"
    if not extent > 0 or extent < RELATIVE_SIZE * scale:
        return (f"object '{obj.name}' is {extent:.3g} across at coordinates up to {scale:.3g}: too small for "
                f"where it stands (an object must be at least {RELATIVE_SIZE:g} of its coordinates across, here "
                f"{RELATIVE_SIZE * scale:.3g}); make it bigger or move it nearer the origin")
    return None


def _check_size(rd, obj):
    """At parse time, the shapes' data as given (a spline's control hull): cheap.  A
    spline's own outline, which takes sampling, is checked where its grid is made
    (``model.build_world``, ``resolution.resolve``)."""
    problem = size_problem(obj, "thesis")
    if problem:
        rd.fail(obj.line, problem)


def _vector(rd, obj, key, count, dim):
    value = getattr(obj, key)
    if value is None:
        return (0.0,) * count
    if len(value) != count:
        rd.fail(obj.lines[key], f"{key} needs {count} number{'s' if count > 1 else ''} in a {dim}D scene, got {len(value)}")
    return value
