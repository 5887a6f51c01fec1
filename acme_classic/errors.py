"""Errors the user sees: one line each, never a traceback.

``SceneError`` is bad input (docs/FORMATS.md, 'Bad input'): it carries the file and the
line so the message reads ``scene.dat:14: restitution must be in (0, 1], got 1.7``
and the command exits with status 2 before anything is written.

``UnstableError`` is a simulation that went non-finite or whose energy ran away
(docs/FORMATS.md, 'What the commands write'): exit status 3, the step, and the option that would help.
"""


import difflib
import math


def suggest(word, known):
    """``; did you mean 'velocity'?`` for the nearest of ``known``, or ''."""
    near = difflib.get_close_matches(word.lower(), sorted(known), n=1, cutoff=0.6)
    return f"; did you mean '{near[0]}'?" if near else ""


class SceneError(Exception):
    """Bad scene input at ``path:line``."""

    def __init__(self, path, line, message):
        self.path = path
        self.line = line
        self.message = message
        super().__init__(self.__str__())

    def __str__(self):
        if self.line is None:
            return f"{self.path}: {self.message}"
        return f"{self.path}:{self.line}: {self.message}"


class OptionError(ValueError):
    """A command-line option the scene makes wrong (``--particle 999``): exit status 2."""


class UnstableError(Exception):
    """The run became unstable at ``step``; ``message`` names the remedy."""

    def __init__(self, step, time, message):
        self.step = step
        self.time = time
        self.message = message
        super().__init__(f"unstable at step {step} (t = {time:.6g}): {message}")


# Every number of a scene is 0 or between SMALLEST and LARGEST in magnitude.  Products of
# ten such numbers stay inside float64 (1e±308), and the model's quantities are products of
# a few: k = Y·l, ω² = 2·Σk·n/M, ½·m·v², ½·k·x², m·g·h, k/e² (a 1e308 youngs, a 1e-320
# mass, a 1e-200 restitution, a 1e200 velocity overflowed or divided by zero in them).
SMALLEST, LARGEST = 1e-30, 1e30
RANGE = "0 or 1e-30 to 1e30 in magnitude"


class Reader:
    """Reads numbers and words of a scene file's lines; every failure is a
    ``SceneError`` at ``path:line`` (the scene parser and the shape modules
    share one)."""

    def __init__(self, path):
        self.path = path

    def fail(self, line, message):
        raise SceneError(self.path, line, message)

    def number(self, token, line, what, must=None):
        """``token`` as a float: finite, and 0 or within SMALLEST..LARGEST in
        magnitude (``must``, the keyword's own range, is said beside it)."""
        try:
            value = float(token)
        except ValueError:
            self.fail(line, f"{what}: '{token}' is not a number")
        if not math.isfinite(value):
            self.fail(line, f"{what}: '{token}' is not a finite number")
        if value != 0.0 and not SMALLEST <= abs(value) <= LARGEST:
            self.fail(line, f"{what}: {token} is out of the range that works: "
                            + (f"{what} {must}, and " if must else "") + f"a number must be {RANGE}")
        return value

    def integer(self, token, line, what):
        value = self.number(token, line, what)
        if value != int(value):
            self.fail(line, f"{what} must be a whole number, got {token}")
        return int(value)

    def numbers(self, tokens, line, what, count=None):
        if count is not None and len(tokens) not in (count if isinstance(count, tuple) else (count,)):
            want = " or ".join(str(c) for c in (count if isinstance(count, tuple) else (count,)))
            self.fail(line, f"{what} needs {want} numbers, got {len(tokens)}")
        return tuple(self.number(tok, line, what) for tok in tokens)

    def need(self, obj, shape, key):
        """The single (values, line) of shape data ``key``, or an error naming the shape."""
        entry = shape.one(key)
        if entry is None:
            where = "object" if shape.line == obj.line else "shape"
            self.fail(shape.line, f"object '{obj.name}': {where} is missing '{key}'")
        return entry

    def yes_no(self, tokens, line, what):
        if len(tokens) != 1 or tokens[0].lower() not in ("yes", "no"):
            self.fail(line, f"{what} must be yes or no, got '{' '.join(tokens)}'")
        return tokens[0].lower() == "yes"
