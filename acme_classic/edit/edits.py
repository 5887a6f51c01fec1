"""The edits the page makes to the scene text, each one checked by the
project's own parser (``scene.parse_scene_text``).

The page holds the scene *text* and sends it with every edit; the edit is
made on a ``document.SceneText`` of it (only the lines it touches change,
comments stay) and the result parsed again.  A text that parses comes back
with the scene as JSON (``geometry.scene_json``); one that does not comes
back as the parser's ``FILE:LINE: message`` and the field it concerns, and
the page keeps the text it had: a rejected edit changes nothing.

    {"op": "set", "name": "left", "key": "restitution", "value": "0.7"}   an attribute ('' removes it)
    {"op": "set", "key": "frames", "value": "21"}                           a global directive
    {"op": "rename", "name": "left", "new": "ball"}
    {"op": "move", "name": "left", "delta": [1.5, 0]}                       every shape line moves
    {"op": "velocity", "name": "left", "value": [3, 0]}
    {"op": "add", "kind": "circle", "at": [10, 20]}                         also sphere, mesh, curve, surface
    {"op": "add", "kind": "polygon", "vertices": [[0, 0], [4, 0], [0, 3]]}
    {"op": "paste", "block": "object ... end"}                              one or more blocks, appended
    {"op": "replace", "name": "left", "block": "object ... end"}
    {"op": "duplicate", "name": "left"}  ·  {"op": "delete", "name": "left"}
    {"op": "text", "value": "..."}                                          the whole text (undo, the text panel)
"""

import math
import re

import numpy as np

from ..commands.document import SceneText
from ..errors import SceneError
from ..scene import parse_scene_text
from . import templates
from .geometry import box_of, fmt, shape_json, translate_object

KEY_RE = re.compile(r"^[A-Za-z_]+$")
MAX_TEXT = 2_000_000


class Refused(Exception):
    """A request the editor will not do: an HTTP status, a one-line message, more fields for the page."""

    def __init__(self, status, message, **extra):
        super().__init__(message)
        self.status = status
        self.message = message
        self.extra = extra


def string(body, key, required=True):
    value = body.get(key)
    if value is None and not required:
        return None
    if not isinstance(value, str):
        raise Refused(400, f"'{key}' must be a string")
    if len(value) > MAX_TEXT:
        raise Refused(413, f"'{key}' is longer than {MAX_TEXT} characters")
    return value


def one_line(body, key):
    value = string(body, key)
    if "\n" in value or "\r" in value:
        raise Refused(400, f"'{key}' must be one line")
    if "#" in value:
        raise Refused(400, f"'{key}': '#' would start a comment; leave it out")
    return value


def numbers(body, key, count):
    value = body.get(key)
    if (not isinstance(value, list) or len(value) != count
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value)):
        raise Refused(400, f"'{key}' must be {count} finite numbers")
    return [float(v) for v in value]


def parse(text, path):
    """The scene of ``text``, or a 422 with the parser's message.  ``cells auto``
    is left unresolved (drawing and editing need no cells): ``api.Editor.resolved``
    resolves it for the lattice and the checks, once a text."""
    try:
        return parse_scene_text(text, path)
    except SceneError as exc:
        raise Refused(422, str(exc), line=exc.line) from None


def _object(doc, body):
    name = string(body, "name")
    if name not in doc.names():
        raise Refused(404, f"no object '{name}' in the scene")
    return name


def _field(doc, name, line):
    """The keyword of line ``line`` (1-based) when it lies in object ``name``
    (or, for ``name`` None, before the first object): the field an error concerns."""
    if not line or line > len(doc.lines):
        return None
    words = doc.lines[line - 1].partition("#")[0].split()
    if not words:
        return None
    blocks = doc.blocks()
    if name is None:
        inside = not blocks or line - 1 < blocks[0].start
    else:
        inside = any(b.name == name and b.start <= line - 1 <= b.end for b in blocks)
    key = words[0].lower()
    return ("name" if key == "object" else "color" if key == "colour" else key) if inside else None


# -- the edits: each changes ``doc`` and returns the object to select (or None) -----------

def op_set(doc, scene, body):
    key = one_line(body, "key").lower()
    if not KEY_RE.match(key):
        raise Refused(400, f"'{key}' is not a keyword")
    words = one_line(body, "value").split()
    if body.get("name") is None:
        if words:
            doc.set_directive(key, words)
        else:
            doc.remove_directive(key)
        return None
    name = _object(doc, body)
    shape = body.get("shape", 0)
    count = len(next(o for o in scene.objects if o.name == name).shapes)
    if not isinstance(shape, int) or not 0 <= shape < count:
        raise Refused(400, f"'shape' must be 0..{count - 1}")
    if words:
        doc.set_attribute(name, key, words, shape)
    else:
        doc.remove_attribute(name, key, shape)
    return name


def op_rename(doc, scene, body):
    """A new name on the ``object`` line; a name ``SceneText`` will not take
    is written as it is, for the parser to say what is wrong with it."""
    name, new = _object(doc, body), one_line(body, "new").strip()
    try:
        doc.rename_object(name, new)
    except ValueError:
        start = doc.block(name).start
        comment = doc.lines[start].partition("#")[2]
        doc.lines[start] = f"object {new}" + (f" #{comment}" if comment else "")
    return new


def op_move(doc, scene, body):
    name = _object(doc, body)
    translate_object(doc, name, numbers(body, "delta", scene.dim))
    return name


def op_velocity(doc, scene, body):
    name = _object(doc, body)
    doc.set_attribute(name, "velocity", [fmt(v) for v in numbers(body, "value", scene.dim)])
    return name


def _boxes(scene):
    """Every object's drawn box, by name."""
    return {o.name: box_of([shape_json(o.type, s) for s in o.shapes]) for o in scene.objects}


def _meets(lo, hi, boxes):
    return any(np.all(lo <= q) and np.all(p <= hi) for p, q in boxes)


def _free_spot(scene, size):
    """A point where a new object of ``size`` meets no other object's box
    (scanning the box from the lower left), else the box's middle."""
    lo, hi = np.array(scene.lo), np.array(scene.hi)
    boxes = list(_boxes(scene).values())
    fractions = np.linspace(0.15, 0.85, 8)
    for fy in fractions:
        for fx in fractions:
            at = 0.5 * (lo + hi)
            at[:2] = lo[:2] + np.array([fx, fy]) * (hi[:2] - lo[:2])
            reach = 1.2 * size
            if np.all(lo <= at - reach) and np.all(at + reach <= hi) and not _meets(at - reach, at + reach, boxes):
                return [round(float(x), 3) for x in at]
    return [0.5 * (a + b) for a, b in zip(scene.lo, scene.hi)]


def new_block(scene, kind, at=None, vertices=None):
    """A new object block of ``kind`` for ``scene``: a free name and colour, a
    size from the box, at ``at`` (or a free spot); ``cells auto`` when an
    object of the scene has it, else the template's cells."""
    if kind not in templates.KINDS:
        raise Refused(400, f"'kind' must be one of {', '.join(templates.KINDS)}")
    names = {o.name for o in scene.objects}
    size = round(0.125 * min(h - l for l, h in zip(scene.lo, scene.hi)), 3)
    if at is None:
        at = _free_spot(scene, size)
    return templates.object_block(kind, templates.free_name(kind, names), scene.dim, at, size,
                                  templates.free_colour(o.color for o in scene.objects), vertices,
                                  "auto" if any(o.auto for o in scene.objects) else None)


def op_add(doc, scene, body):
    kind = string(body, "kind")
    if kind == "polygon":
        vertices = body.get("vertices")
        if not isinstance(vertices, list) or len(vertices) < 3:
            raise Refused(400, "a polygon needs 'vertices': three or more [x, y]")
        vertices = [numbers({"v": v}, "v", 2) for v in vertices]
        block = new_block(scene, kind, vertices=vertices)
    else:
        block = new_block(scene, kind, numbers(body, "at", scene.dim) if "at" in body else None)
    doc.add_object(block)
    return doc.blocks()[-1].name


def _blocks_of(text):
    """The object blocks of pasted text, which must hold nothing else but comments."""
    pasted = SceneText(text)
    blocks = pasted.blocks()
    inside = set()
    for b in blocks:
        inside.update(range(b.start, b.end + 1))
    stray = [i for i, line in enumerate(pasted.lines) if i not in inside and line.partition("#")[0].strip()]
    if not blocks or stray:
        raise Refused(422, "a pasted block is 'object NAME', its lines, 'end' (comments may stand around it)",
                      field="block")
    return pasted, blocks


def op_paste(doc, scene, body):
    pasted, blocks = _blocks_of(string(body, "block"))
    doc.add_object(pasted.text())
    return blocks[0].name


def op_replace(doc, scene, body):
    name = _object(doc, body)
    pasted, blocks = _blocks_of(string(body, "block"))
    if len(blocks) != 1:
        raise Refused(422, "replace takes one object block", field="block")
    doc.replace_object(name, pasted.text())
    return blocks[0].name


def _free_offset(scene, spec):
    """Where a copy of ``spec`` can go: its box shifted by 1.1 or 2.2 of its
    width along +x, -x, +y, -y, the first inside the extents that meets no
    other object's box (else the first inside the extents, else nowhere)."""
    boxes = _boxes(scene)
    lo, hi = boxes[spec.name]
    inside = []
    for factor in (1.1, 2.2):
        for axis, sign in ((0, 1), (0, -1), (1, 1), (1, -1)):
            delta = np.zeros(scene.dim)
            delta[axis] = round(factor * (hi[axis] - lo[axis]) * sign, 6)
            a, b = lo + delta, hi + delta
            if np.all(np.array(scene.lo) <= a) and np.all(b <= np.array(scene.hi)):
                inside.append(delta.tolist())
                if not _meets(a, b, boxes.values()):
                    return delta.tolist()
    return inside[0] if inside else None


def op_duplicate(doc, scene, body):
    """A copy of an object beside it (``_free_offset``), its comments copied too."""
    name = _object(doc, body)
    spec = next(o for o in scene.objects if o.name == name)
    new = templates.free_name(name, {o.name for o in scene.objects})
    doc.duplicate_object(name, new)
    delta = _free_offset(scene, spec)
    if delta is not None:
        translate_object(doc, new, delta)
    return new


def op_delete(doc, scene, body):
    doc.remove_object(_object(doc, body))
    return None


OPS = {"set": op_set, "rename": op_rename, "move": op_move, "velocity": op_velocity, "add": op_add,
       "paste": op_paste, "replace": op_replace, "duplicate": op_duplicate, "delete": op_delete}


def apply_edit(text, path, body):
    """(new text, its parsed scene, the object to select) for one edit of ``text``."""
    op = body.get("op")
    selected = None
    if op == "text":
        new = string(body, "value")
    elif op in OPS:
        scene = parse(text, path)
        doc = SceneText(text)
        selected = OPS[op](doc, scene, body)
        new = doc.text()
    else:
        raise Refused(400, f"unknown edit '{op}' (one of {', '.join(['text', *OPS])})")
    try:
        return new, parse_scene_text(new, path), selected
    except SceneError as exc:
        name = body.get("name") if op in ("set", "rename", "replace") else None
        field = _field(SceneText(new), name if op != "rename" else body.get("new"), exc.line) \
            if op in ("set", "rename", "replace") else None
        raise Refused(422, str(exc), line=exc.line, field=field or body.get("key")) from None
