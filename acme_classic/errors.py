"""Errors the user sees: one line each, never a traceback.

``SceneError`` is bad input (SPEC §1 "Bad input"): it carries the file and the
line so the message reads ``scene.dat:14: restitution must be in (0, 1], got 1.7``
and the command exits with status 2 before anything is written.

``UnstableError`` is a simulation that went non-finite or whose energy ran away
(SPEC §1 "unstable"): exit status 3, the step, and the option that would help.
"""


import difflib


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
