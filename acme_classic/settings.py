"""What one run is asked to do: every setting its flags and its scene decide,
in one place.

    settings = RunSettings.from_scene(scene, {"frames": 20, "contact": "all"})
    settings.methods["contact"], settings.frames, settings.frame_time
    Simulation(scene, settings)          # or Simulation(scene, frames=20, contact="all")

acme-sim, ``--plan``, the editor, acme-sweep and Python all take a run's
settings from ``RunSettings.from_scene``, so a flag means the same thing
everywhere.  The precedence is docs/FORMATS.md's ('acme-sim'), weakest
first:

* the defaults (``DEFAULTS``; the methods': ``methods.METHODS``);
* the scene's directives: ``frames``, ``interval``, ``frame_time``,
  ``classic yes`` and the method lines (docs/FORMATS.md, 'Global
  directives');
* the flags given: ``--classic`` sets every method to its 1991 choice, and a
  single method flag given with it still wins for that method.  ``--interval
  K`` stores a frame every K intervals even where the scene says
  ``frame_time``; ``--frame-time T`` a frame every T even where it says
  ``interval`` (given both, ``--interval`` wins).

``flags`` are acme-sim's options by name (``frame_time`` or ``frame-time``,
``contact``, ``classic``...; None: not given), so ``vars()`` of acme-sim's
parsed arguments will do: the options that choose what a command does
rather than what the run computes (``output``, ``force``, ``resume``,
``plan``, ``quiet``, the trace's) are not settings and are passed over.

``kernels`` is the path asked for (None: chosen by the scene's size);
``path(particles)`` the one the run takes.
"""

import types
from dataclasses import dataclass

from .methods import METHODS, choose

CHECKPOINT_EVERY = 60.0       # seconds of wall time between checkpoints (acme-sim --checkpoint-every)
ENGINES = ("numpy", "linked")
CHOICES = {"engine": ENGINES, "kernels": (None, "compiled", "numpy"), "precision": ("double", "single"),
           "frame_data": ("positions", "full")}
# The settings that are not the scene's: their defaults (acme-sim's).
DEFAULTS = {"engine": "numpy", "kernels": None, "threads": None, "precision": "double", "frame_data": "positions",
            "checkpoint_every": CHECKPOINT_EVERY}
# acme-sim's options that are not settings of the run (what the command does with it).
NOT_SETTINGS = frozenset({"scene", "output", "force", "resume", "plan", "quiet", "trace", "trace_steps", "particle"})


@dataclass(frozen=True)
class RunSettings:
    """A run's settings, as decided (``from_scene``): what it computes and
    how.  ``methods`` is the methods in force, every one (read-only)."""

    methods: types.MappingProxyType
    frames: int
    interval: int                 # a frame every K intervals, when ``frame_time`` is None
    frame_time: float = None      # a frame every T of simulated time
    engine: str = "numpy"
    kernels: str = None           # the numpy engine's path asked for: compiled, numpy or None (by the size)
    threads: int = None           # the compiled kernels' threads (None: the free cores)
    precision: str = "double"
    frame_data: str = "positions"
    checkpoint_every: float = CHECKPOINT_EVERY
    classic: bool = False         # --classic was given (``methods`` holds what it did)

    @classmethod
    def from_scene(cls, scene, flags=None):
        """The settings of a run of ``scene`` with ``flags`` (acme-sim's
        options by name, None: not given).  ValueError for a name that is
        no acme-sim option, or a value outside its choices."""
        given = {}
        for name, value in (flags or {}).items():
            key = name.lstrip("-").replace("-", "_")
            if key in NOT_SETTINGS:
                continue
            if key not in DEFAULTS and key not in METHODS and key not in ("frames", "interval", "frame_time",
                                                                          "classic"):
                raise ValueError(f"'{name}' is not a run setting (acme-sim's options are: docs/FORMATS.md)")
            if value is not None and value is not False:
                given[key] = value
        for key, choices in CHOICES.items():
            if key in given and given[key] not in choices:
                raise ValueError(f"{key} must be one of {', '.join(c for c in choices if c)}, got '{given[key]}'")
        for key, (choices, _, _) in METHODS.items():
            if key in given and given[key] not in choices:
                raise ValueError(f"{key} must be one of {', '.join(choices)}, got '{given[key]}'")
        classic = bool(given.get("classic"))
        methods = choose(scene.classic, scene.method_directives, classic,
                         {key: given[key] for key in METHODS if key in given})
        if "interval" in given:
            interval, frame_time = given["interval"], None
        elif "frame_time" in given:
            interval, frame_time = scene.interval, given["frame_time"]
        else:
            interval, frame_time = scene.interval, scene.frame_time
        rest = {key: given.get(key, default) for key, default in DEFAULTS.items()}
        return cls(methods=types.MappingProxyType(methods), frames=given.get("frames", scene.frames),
                   interval=interval, frame_time=frame_time, classic=classic, **rest)

    @property
    def full_frames(self):
        """Frames with each particle's velocity and class (``--frame-data full``)."""
        return self.frame_data == "full"

    def path(self, particles=None):
        """The path the run takes: 'compiled' or 'numpy' on the numpy engine
        (``compiled.choose``: what was asked, else by ``particles``), 'python'
        on the linked engine."""
        if self.engine != "numpy":
            return "python"
        from .engines.vector import compiled
        return compiled.choose(self.kernels, self.precision, particles)
