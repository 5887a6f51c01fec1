"""A scene file as the user wrote it, edited line by line (``acme-edit``,
``acme-sweep``).

``scene.parse_scene_text`` turns text into a validated ``Scene`` and forgets
the text; this module keeps the text and changes only the lines an edit
touches, so comments, blank lines, the order of attributes and the spelling
of keywords stay where the user put them.  A comment inside an object block
belongs to that block: it goes when the object is deleted, is copied when it
is duplicated, and stays in place when an attribute of the object changes.

    doc = SceneText(open("input/figure7_circles.dat").read())
    doc.set_attribute("left", "velocity", ["3", "0"])   # the 'velocity' line, its comment kept
    doc.set_directive("frames", ["21"])                  # a global directive, replaced or added
    parse_scene_text(doc.text())                         # the edited scene, checked as usual

An object's own attributes (``mass``, ``cells`` …) may stand anywhere in its
block; shape data (``center``, ``radius``, ``vertex`` …) belongs to a shape:
a line ``shape`` starts another one, whose lines the edits leave alone
unless asked for that shape (``shape=1`` is the second).  Keywords compare
case-insensitively, ``colour`` is ``color``.  Line endings (``\n`` or
``\r\n``) are kept as the file has them.

Why it is one of the commands' modules: it is the scene file as a command
works on it, not the thesis's model (``scene`` is that, and the simulation
never reads this), and both its users are commands: acme-sweep writes its
variants with it (``variants``) and acme-edit its edits (``edit.edits``).
Kept here, the editor reaches into the commands (for this and for
``options.Parser``) and the commands never reach into the editor: the
imports go one way.
"""

import re
from dataclasses import dataclass

from ..scene import ALL_SHAPE_KEYWORDS

NAME_RE = re.compile(r"^[A-Za-z0-9_.\-]+$")
ALIASES = {"colour": "color"}


def _key(word):
    word = word.lower()
    return ALIASES.get(word, word)


def _split(line):
    """(words, comment) of a line: the comment keeps its '#'."""
    body, hash_, comment = line.partition("#")
    return body.split(), hash_ + comment


@dataclass
class Block:
    """An object block: line indices of its ``object`` and ``end`` lines."""

    name: str
    start: int
    end: int


class SceneText:
    """Scene text, line by line; every edit returns nothing and changes the lines."""

    def __init__(self, text=""):
        self.lines = text.splitlines()
        self.trailing_newline = text.endswith("\n") or not text
        self.newline = "\r\n" if "\r\n" in text else "\n"

    def text(self):
        nl = self.newline
        return nl.join(self.lines) + (nl if self.trailing_newline and self.lines else "")

    # -- finding things --------------------------------------------------------------
    def blocks(self):
        """The object blocks in file order (a block without 'end' runs to the last line)."""
        out, current = [], None
        for i, line in enumerate(self.lines):
            words, _ = _split(line)
            if not words:
                continue
            key = words[0].lower()
            if key == "object" and current is None:
                current = Block(words[1] if len(words) > 1 else "", i, len(self.lines) - 1)
            elif key == "end" and current is not None:
                current.end = i
                out.append(current)
                current = None
        if current is not None:
            out.append(current)
        return out

    def names(self):
        return [b.name for b in self.blocks()]

    def block(self, name):
        for b in self.blocks():
            if b.name == name:
                return b
        raise KeyError(f"no object '{name}' in the scene")

    def _global_range(self):
        blocks = self.blocks()
        return range(0, blocks[0].start if blocks else len(self.lines))

    def _find(self, indices, key):
        for i in indices:
            words, _ = _split(self.lines[i])
            if words and _key(words[0]) == key:
                return i
        return None

    def _shape_ranges(self, block):
        """Line ranges of the block's shapes: the first begins after 'object'."""
        cuts = [block.start + 1]
        for i in range(block.start + 1, block.end):
            words, _ = _split(self.lines[i])
            if words and words[0].lower() == "shape":
                cuts.append(i + 1)
        ends = [c - 1 for c in cuts[1:]] + [block.end]
        return [range(a, b) for a, b in zip(cuts, ends)]

    def directive(self, key):
        """The words of a global directive, or None."""
        i = self._find(self._global_range(), _key(key))
        return None if i is None else _split(self.lines[i])[0][1:]

    def _range(self, block, key, shape):
        """Where ``key`` lives in ``block``: the whole block for an object's own
        attribute, the ``shape``-th shape's lines for shape data."""
        if key in ALL_SHAPE_KEYWORDS:
            return self._shape_ranges(block)[shape]
        return range(block.start + 1, block.end)

    def attribute(self, name, key, shape=0):
        """The words of an object's attribute (shape data: in its ``shape``-th shape), or None."""
        key = _key(key)
        i = self._find(self._range(self.block(name), key, shape), key)
        return None if i is None else _split(self.lines[i])[0][1:]

    def object_text(self, name):
        b = self.block(name)
        return "\n".join(self.lines[b.start:b.end + 1]) + "\n"

    # -- edits -----------------------------------------------------------------------
    def _replace(self, i, key, words, indent):
        old_words, comment = _split(self.lines[i])
        lead = self.lines[i][:len(self.lines[i]) - len(self.lines[i].lstrip())] if old_words else indent
        keyword = old_words[0] if old_words else key
        self.lines[i] = lead + " ".join([keyword, *words]) + ((" " + comment) if comment else "")

    def set_directive(self, key, words):
        """Replace a global directive's values, or add it after the last one."""
        key = _key(key)
        rng = self._global_range()
        i = self._find(rng, key)
        if i is not None:
            self._replace(i, key, [str(w) for w in words], "")
            return
        last = None
        for j in rng:
            if _split(self.lines[j])[0]:
                last = j
        at = 0 if last is None else last + 1
        self.lines.insert(at, " ".join([key, *map(str, words)]))

    def remove_directive(self, key):
        i = self._find(self._global_range(), _key(key))
        if i is not None:
            del self.lines[i]

    def set_attribute(self, name, key, words, shape=0):
        """Replace an attribute's values in object ``name``, or add the line
        (before the end of the shape it belongs to, or of the first shape:
        the next 'shape' line or 'end')."""
        key = _key(key)
        b = self.block(name)
        rng = self._shape_ranges(b)[shape if key in ALL_SHAPE_KEYWORDS else 0]
        i = self._find(self._range(b, key, shape), key)
        indent = self._indent(b)
        if i is not None:
            self._replace(i, key, [str(w) for w in words], indent)
            return
        at = rng.stop
        if b.end == len(self.lines) - 1 and not _split(self.lines[b.end])[0][:1] == ["end"]:
            at = b.end + 1
        self.lines.insert(at, indent + " ".join([key, *map(str, words)]))

    def remove_attribute(self, name, key, shape=0):
        key = _key(key)
        i = self._find(self._range(self.block(name), key, shape), key)
        if i is not None:
            del self.lines[i]

    def _indent(self, block):
        for i in range(block.start + 1, block.end):
            line = self.lines[i]
            if line.strip():
                return line[:len(line) - len(line.lstrip())]
        return "  "

    def add_object(self, text):
        """Append an object block (text from ``object NAME`` to ``end``)."""
        new = text.rstrip("\n").splitlines()
        if self.lines and self.lines[-1].strip():
            self.lines.append("")
        self.lines.extend(new)

    def replace_object(self, name, text):
        b = self.block(name)
        self.lines[b.start:b.end + 1] = text.rstrip("\n").splitlines()

    def remove_object(self, name):
        """Delete an object block, its comments with it (and one blank line after it)."""
        b = self.block(name)
        end = b.end + 1
        if end < len(self.lines) and not self.lines[end].strip():
            end += 1
        del self.lines[b.start:end]

    def rename_object(self, name, new):
        if not NAME_RE.match(new):
            raise ValueError(f"object name '{new}' may hold only letters, digits, _ - .")
        if new != name and new in self.names():
            raise ValueError(f"object name '{new}' is already used")
        b = self.block(name)
        words, comment = _split(self.lines[b.start])
        lead = self.lines[b.start][:len(self.lines[b.start]) - len(self.lines[b.start].lstrip())]
        self.lines[b.start] = lead + f"{words[0]} {new}" + ((" " + comment) if comment else "")

    def duplicate_object(self, name, new):
        """A copy of object ``name`` named ``new``, appended (its comments copied too)."""
        self.add_object(self.object_text(name))
        last = self.blocks()[-1]
        line = self.lines[last.start]
        words, comment = _split(line)
        lead = line[:len(line) - len(line.lstrip())]
        self.lines[last.start] = lead + f"{words[0]} {new}" + ((" " + comment) if comment else "")
