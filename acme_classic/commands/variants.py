"""The runs of a sweep (``acme-sweep``): every combination of the ``--vary``
values, each as the scene text and the acme-sim flags of one run.

A ``--vary`` key is a global directive by name, an object's attribute as
``OBJECT.ATTRIBUTE`` (``*.ATTRIBUTE``: every object's), or a method or
``engine`` by its acme-sim flag; values are split on commas, a value's words
on spaces (``"left.velocity=2 0,4 0"``).  Each variant is made with
``document.SceneText`` (the user's comments stay) and checked with the
scene parser before anything runs: ``plan`` raises ``SweepError`` naming
the value at fault.  ``vary`` is one variant (the Python API's
``Scene.with_values`` is it: the keys of ``--vary``, one implementation).
"""

import contextlib
import hashlib
import io
import itertools
import json
import re
from collections import namedtuple

from ..errors import SceneError
from ..methods import METHODS
from ..scene import GLOBAL_KEYWORDS, OBJECT_KEYWORDS, REPEATABLE, SHAPE_KEYWORDS, TYPE_NAMES, parse_scene_text

FLAG_CHOICES = dict({key: choices for key, (choices, _, _) in METHODS.items()}, engine=("linked", "numpy"))


class SweepError(Exception):
    """Bad input to the sweep: one line on stderr, exit 2."""


class Run(namedtuple("Run", "name values text flags")):
    """One run: its folder's name, the values it varies (key -> text), its scene text, its acme-sim flags."""

    @property
    def ident(self):
        """What the run is made from, hashed: a folder with another ident is not this run."""
        return hashlib.sha256((self.text + "\0" + json.dumps(self.flags)).encode()).hexdigest()


# -- the variants ---------------------------------------------------------------------

Axis = namedtuple("Axis", "key values kind name objects")     # a --vary: what it edits (kind, name, objects)


def parse_axis(text, scene):
    """``KEY=V1,V2,...`` against the parsed base ``scene``; SweepError names what is wrong."""
    key, eq, rest = text.partition("=")
    key = key.strip()
    values = [v.strip() for v in rest.split(",")]
    if not eq or not key or not all(values) or len(set(values)) != len(values):
        raise SweepError(f"--vary {text!r}: expected KEY=V1,V2,...: no value may be empty or given twice")
    return axis(key, values, scene)


def axis(key, values, scene):
    """The ``Axis`` of ``key`` taking ``values`` (texts) against the parsed
    ``scene``; SweepError names what is wrong."""
    if "." in key:
        obj, _, attr = key.rpartition(".")
        attr = {"colour": "color"}.get(attr.lower(), attr.lower())
        found = [o for o in scene.objects if obj in ("*", o.name)]
        if not found:
            raise SweepError(f"--vary {key}: no object '{obj}' in the scene (it has "
                             f"{', '.join(o.name for o in scene.objects)})")
        for o in found:
            allowed = (OBJECT_KEYWORDS | SHAPE_KEYWORDS[o.type]) - REPEATABLE - {"type", "colour"}
            if attr not in allowed:
                raise SweepError(f"--vary {key}: '{attr}' is not an attribute of '{o.name}' (a "
                                 f"{TYPE_NAMES[o.type]}: {', '.join(sorted(allowed))})")
        return Axis(key, values, "attribute", attr, tuple(o.name for o in found))
    name = key.lower()
    if name in FLAG_CHOICES:
        bad = [v for v in values if v not in FLAG_CHOICES[name]]
        if bad:
            raise SweepError(f"--vary {key}={bad[0]}: {name} is {' or '.join(FLAG_CHOICES[name])}")
        return Axis(key, values, "flag", name, ())
    if name in GLOBAL_KEYWORDS:
        return Axis(key, values, "directive", name, ())
    raise SweepError(f"--vary {key}: not a global directive ({', '.join(sorted(GLOBAL_KEYWORDS - set(METHODS)))}), "
                     f"a method or engine ({', '.join(FLAG_CHOICES)}) or OBJECT.ATTRIBUTE")


def apply(text, flags, pairs):
    """The scene text and flags of one variant: ``pairs`` of (Axis, value)."""
    from .document import SceneText
    doc, flags = SceneText(text), list(flags)
    for edit, value in pairs:
        if edit.kind == "flag":
            flags += [f"--{edit.name}", value]
        elif edit.kind == "directive":
            doc.set_directive(edit.name, value.split())
        else:
            for obj in edit.objects:
                doc.set_attribute(obj, edit.name, value.split())
    return doc.text(), flags


def run_name(values, taken):
    """A folder name from the values (``left.cells=8_contact=all``), unique among ``taken``."""
    label = "_".join(re.sub(r"[^A-Za-z0-9.=,+-]", "_", f"{k.replace('*', 'all')}={v}") for k, v in values.items())
    name = label[:100] or "run"
    if name in taken or len(label) > 100 or name.startswith("."):
        name = f"{name.lstrip('.')[:91]}-{hashlib.sha1(json.dumps(values).encode()).hexdigest()[:8]}"
    taken.add(name)
    return name


# acme-sim flags that make no sense in a sweep, and why (``check_flags``)
REFUSED = {
    "output": "-o is the sweep's: each run gets its own folder under DIR",
    "resume": "--resume cannot be used in a sweep: each run starts afresh in its own folder (to go on with a "
              "sweep cut short, run the same acme-sweep command again: it keeps the runs that finished)",
    "force": "--force cannot be used in a sweep: each run writes a fresh folder (a rerun into the same DIR "
             "keeps the runs that finished and replaces the rest)",
    "plan": "--plan cannot be used in a sweep: it runs nothing (acme-sim SCENE --plan prints one run's plan)",
    "trace": "--trace cannot be used in a sweep: a run's stdout is not kept (trace one run with acme-sim)",
    "particle": "--particle cannot be used in a sweep: it goes with --trace (trace one run with acme-sim)",
}


def check_flags(flags, axes):
    """acme-sim flags for every run: parsed as acme-sim would, less the ones
    the sweep sets or that make no sense in it (``REFUSED``)."""
    from .options import sim_parser
    said = io.StringIO()
    ap = sim_parser()
    ap.set_defaults(output=None)                # -o given at all, even as its default, is refused
    try:
        with contextlib.redirect_stderr(said), contextlib.redirect_stdout(io.StringIO()):
            args = ap.parse_args(["scene.dat", *flags])
    except SystemExit as exc:
        if not exc.code:                            # --help, --version: they print, and run nothing
            raise SweepError("--flags: --help and --version print acme-sim's help or version and run nothing: "
                             "not flags for a sweep's runs") from None
        raise SweepError(f"--flags: {said.getvalue().strip().splitlines()[-1]}") from None
    for name, why in REFUSED.items():
        given = getattr(args, name, None)
        if given is not None and given is not False:        # (--particle 0 is given)
            raise SweepError(f"--flags: {why}")
    for axis in axes:
        if axis.kind == "directive" and getattr(args, axis.name, None) not in (None, False):
            raise SweepError(f"--vary {axis.key}: --{axis.name.replace('_', '-')} in --flags would override it")


def vary(text, values, where="<scene>", flags=(), scene=None):
    """(scene text, acme-sim flags) of the variant of ``text`` with
    ``values`` ({KEY: value text}, each key as ``--vary`` takes it) on top
    of ``flags``, checked with the scene parser: SweepError names the key,
    or the value and line at fault.  ``scene``: ``text`` already parsed."""
    scene = scene or _check(text, where)
    pairs = [(axis(key, [value], scene), value) for key, value in values.items()]
    variant, variant_flags = apply(text, flags, pairs)
    _check(variant, f"{where} with " + " ".join(f"{k}={v}" for k, v in values.items()))
    return variant, variant_flags


def plan(scene_path, varies, flags=()):
    """The runs of ``acme-sweep SCENE --vary ...``, every variant checked (SweepError if one is bad)."""
    if not varies:
        raise SweepError("no --vary: a sweep runs the scene for every combination of the --vary KEY=V1,V2,... "
                         "values (for one run, use acme-sim)")
    try:
        with open(scene_path, encoding="utf-8") as handle:
            text = handle.read()
    except (OSError, UnicodeDecodeError) as exc:
        raise SweepError(f"cannot read scene file {scene_path}: {getattr(exc, 'strerror', None) or exc}") from None
    base = _check(text, scene_path)
    axes = [parse_axis(v, base) for v in varies]
    keys = [a.key for a in axes]
    if len(set(keys)) != len(keys):
        raise SweepError(f"--vary {next(k for k in keys if keys.count(k) > 1)} is given twice")
    check_flags(list(flags), axes)
    for one in axes:                                    # each value alone, to name the one at fault
        for value in one.values:
            vary(text, {one.key: value}, scene_path, scene=base)
    runs, taken = [], set()
    for combo in itertools.product(*(a.values for a in axes)):
        values = dict(zip(keys, combo))
        variant, run_flags = vary(text, values, scene_path, flags, scene=base)
        runs.append(Run(run_name(values, taken), values, variant, run_flags))
    return runs


def _check(text, where):
    try:
        return parse_scene_text(text, where)
    except SceneError as exc:
        raise SweepError(str(exc)) from None
