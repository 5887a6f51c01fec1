"""The methods (docs/methods.md, 'The nine methods'): where the thesis's own choices fail, the
standard fix is the default, and ``classic yes`` (``acme-sim --classic``)
restores every 1991 choice at once; each can also be set on its own.

    METHODS[key] = (choices, default, the 1991 choice)

docs/methods.md says why each default, with numbers;
``tools/methods_report.py`` measures them and ``tests/test_methods.py`` shows
each failure happening.
"""

from dataclasses import dataclass

METHODS = {
    "integrator": (("thesis", "verlet"), "verlet", "thesis"),
    "damping": (("thesis", "hysteretic"), "hysteretic", "thesis"),
    "timestep": (("thesis", "stable"), "stable", "thesis"),
    "springs": (("axial", "diagonal"), "diagonal", "axial"),
    "contact": (("peripheral", "all"), "all", "peripheral"),
    "dents": (("thesis", "plastic"), "plastic", "thesis"),
    "separation": (("thesis", "full"), "full", "thesis"),
    "cutter": (("thesis", "exact"), "exact", "thesis"),
    "sleep": (("off", "on"), "on", "off"),
}


def defaults():
    return {key: default for key, (_, default, _) in METHODS.items()}


def classic():
    return {key: old for key, (_, _, old) in METHODS.items()}


def choose(classic_directive=False, directives=None, classic_flag=False, overrides=None):
    """The methods in force.  Precedence, weakest first: the defaults, the
    scene's ``classic yes``, the scene's own method lines, the ``--classic``
    flag, then the single method flags (``overrides``, None = not given)."""
    chosen = defaults()
    if classic_directive:
        chosen.update(classic())
    chosen.update(directives or {})
    if classic_flag:
        chosen.update(classic())
    chosen.update({key: value for key, value in (overrides or {}).items() if value is not None})
    return chosen


def complete(partial):
    """A full set of methods from a partial one (the rest at their defaults)."""
    unknown = set(partial) - set(METHODS)
    if unknown:
        raise KeyError(f"unknown method(s): {', '.join(sorted(unknown))}")
    return dict(defaults(), **partial)


def describe(chosen):
    """``default methods``, ``1991 methods``, or what differs from the defaults."""
    if chosen == defaults():
        return "default methods"
    if chosen == classic():
        return "1991 methods"
    base, name = (classic(), "1991 methods") if sum(chosen[k] == v for k, v in classic().items()) > \
        sum(chosen[k] == v for k, v in defaults().items()) else (defaults(), "default methods")
    return name + " but " + ", ".join(f"{k} {v}" for k, v in chosen.items() if base[k] != v)


@dataclass(frozen=True)
class Choices:
    """The methods in force as the questions the code asks of them, answered
    once (``model.World.use``): each is True for the fix, False for 1991.  The
    cutter is passed on by name (``World.methods["cutter"]``)."""

    verlet: bool               # integrator verlet (else (5.5)-(5.6))
    hysteretic: bool           # damping hysteretic (else (5.9))
    stable: bool               # timestep stable (else the halving rule alone)
    diagonal: bool             # springs diagonal (else axial)
    contact_all: bool          # contact all (else (5.3) between peripheral particles)
    plastic: bool              # dents plastic (else l becomes d)
    full_separation: bool      # separation full (else Figure 6's peripheral walk)
    sleep: bool                # sleep on

    @classmethod
    def of(cls, chosen):
        return cls(verlet=chosen["integrator"] == "verlet", hysteretic=chosen["damping"] == "hysteretic",
                   stable=chosen["timestep"] == "stable", diagonal=chosen["springs"] == "diagonal",
                   contact_all=chosen["contact"] == "all", plastic=chosen["dents"] == "plastic",
                   full_separation=chosen["separation"] == "full", sleep=chosen["sleep"] == "on")
