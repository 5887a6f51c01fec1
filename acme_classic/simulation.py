"""The run: build the world, step it, store frames (thesis ch. 6 loop).

    scene = parse_scene("input/figure7_circles.dat")
    run = Simulation(scene)         # engine="numpy"; engine="linked" walks the lists
    run.run("frames/")              # frame files + stats.csv + pieces.csv
    run.state.time, run.state.step  # the run's counters (state.RunState)

"A count of the number of frames that has been generated is maintained.
After an update for a time interval has been completed, the count is checked
with the user-supplied frame interval to see if the frame should be saved."

``frames N`` stores N frames in all, frame 0 (the scene before the first
interval) included, so a run is (N − 1)·K intervals in ``interval K`` mode,
or lasts (N − 1)·T of simulated time in ``frame_time T`` mode.

The run is put together from the modules that own each concern:

* what it is asked to do: ``settings.RunSettings`` (the flags over the
  scene's directives over the defaults);
* the run before its engine (the cells ``cells auto`` chose, the world, the
  path): ``prepare``, which ``acme-sim --plan`` reads too;
* where each interval's t starts: ``timestep.starting_t``;
* the stops and the warnings: ``checks.RunMonitor``.  After every interval a
  non-finite value, a runaway energy or an interval shrunk to nothing stops
  the run with ``UnstableError`` (the frames written so far stay); a contact
  overrun, an energy gain, a start faster than the tested range and an
  object leaving the extents are warned of once each (``warnings``, and the
  ``warn`` callback, which acme-sim points at stderr).  An object that
  leaves the extents entirely stops being simulated: it leaves the object
  list, so it no longer sets the interval, and the frames from then on leave
  it out.

``Simulation`` is the loop: ``step``, ``advance_frame``, ``write`` (frames,
tables and checkpoints by a ``frames.Writer`` thread) and ``run``.
"""

import copy
import math
import os
import time
from dataclasses import dataclass

import numpy as np

from . import checkpoint, outputs, timestep
from .checks import RunMonitor
from .engines import engine_class, make_engine
from .frames import Writer, csv_line, frame_name, pieces_writer, stats_writer, write_frame
from .model import build_world, check_memory
from .observer import NULL
from .resolution import resolve, resolved
from .settings import RunSettings


class Stopped(Exception):
    """The run was asked to stop (``Simulation.request_stop``, acme-sim's
    SIGINT and SIGTERM): it stopped after a whole interval, wrote what it
    had and a checkpoint of that interval (``--resume`` goes on from it)."""

    def __init__(self, why, step):
        super().__init__(why)
        self.why, self.step = why, step


@dataclass
class Prepared:
    """A run before its engine: the scene, its ``settings``, the cells ``cells
    auto`` chose (``resolution``: ``resolution.resolve``'s), the ``world``
    (``model.build_world``) and the path the engine will take (``kernels``:
    compiled, numpy or python).  What ``commands/plan.estimate`` reads; a
    ``Simulation`` has the same attributes."""

    scene: object
    settings: RunSettings
    resolution: list
    world: object
    kernels: str

    @property
    def engine_class(self):
        return engine_class(self.settings.engine)


def prepare(scene, settings=None, progress=None):
    """``scene`` resolved, checked and built as a run with ``settings``
    (None: the scene's own, ``RunSettings.from_scene(scene)``) builds it: no
    engine, nothing stepped; ``progress(done, total, name)`` after each
    ``cells auto`` object is resolved.  SceneError for a scene that cannot run."""
    settings = settings or RunSettings.from_scene(scene)
    cls = engine_class(settings.engine)
    resolution = []
    if any(o.auto for o in scene.objects):
        resolution = resolve(scene, settings.methods["cutter"], progress=progress)
        scene = resolved(scene, resolution)          # (a copy: the scene given stays as it was read)
    check_memory(scene, cls.BYTES_PER_PARTICLE, settings.engine)
    world = build_world(scene, dict(settings.methods))
    return Prepared(scene, settings, resolution, world, settings.path(world.particle_count()))


class Simulation:
    """A run of one scene with ``settings`` (a ``RunSettings``), or with
    acme-sim's flags as keywords (``engine=``, ``frames=``, ``contact=``...;
    ``methods={...}`` the method flags as one dict): ``run(folder)`` stores its
    frames; ``resume`` (a folder with a checkpoint) takes a run up where it
    stopped (``resumed_from``: the frame it started from; None for a new run)."""

    def __init__(self, scene, settings=None, observer=NULL, warn=None, resume=None, **flags):
        if settings is None:
            flags.update(flags.pop("methods", None) or {})
            settings = RunSettings.from_scene(scene, flags)
        elif flags:
            raise TypeError(f"Simulation: give the settings or the flags ({', '.join(flags)}), not both")
        ready = prepare(scene, settings)
        self.scene, self.settings, self.resolution, self.world, self.kernels = (
            ready.scene, settings, ready.resolution, ready.world, ready.kernels)
        self.methods = dict(settings.methods)
        self.stop_request, self.resumed_from, self._checkpointed = None, None, -math.inf
        record = self._checkpoint(resume) if resume else None
        observer.built(self.world)
        self.engine = make_engine(settings.engine, self.world, observer, settings.precision, record and record[1:3],
                                  self.kernels if settings.engine == "numpy" else None, settings.threads)
        self.state = self.engine.state          # the run's counters (state.RunState)
        self.monitor = RunMonitor(self.engine, self.methods, settings.frame_time, warn)
        if record:
            self.state.__dict__.update(record[0].__dict__)
            self.stats_rows = record[3]
        else:
            self.monitor.begin()
            self.state.t_next = timestep.starting_t(settings.frame_time)
            self.stats_rows = []

    # What the run loop reads of its settings and its counters.
    frames = property(lambda self: self.settings.frames)
    interval = property(lambda self: self.settings.interval)
    frame_time = property(lambda self: self.settings.frame_time)
    engine_class = Prepared.engine_class
    energy_start = property(lambda self: self.state.energy_start)
    warnings = property(lambda self: self.state.warnings)

    @property
    def warn(self):
        """Told each warning once (``checks.RunMonitor.warn``)."""
        return self.monitor.warn

    @warn.setter
    def warn(self, callback):
        self.monitor.warn = callback

    def manifest(self):
        """What a checkpoint of this run is checked against: the scene file's
        text and every flag that changes the frames."""
        s = self.settings
        return {"scene": checkpoint.scene_hash(self.scene.text), "scene_path": self.scene.path,
                "flags": {"engine": s.engine, "kernels": self.kernels, "methods": self.methods,
                          "frames": s.frames, "interval": s.interval, "frame_time": s.frame_time,
                          "frame_data": s.frame_data, "precision": s.precision}}

    def _checkpoint(self, folder):
        """(RunState, State, ContactState, stats rows) of ``folder``'s checkpoint,
        checked to be this run's (``checkpoint.CheckpointError`` otherwise)."""
        meta, run, state, contact = checkpoint.read(folder)
        why = checkpoint.mismatch(meta, self.manifest())
        if why:
            raise checkpoint.CheckpointError(f"cannot resume the run in {folder}: {why}")
        return run, state, contact, meta["stats"]

    # -- stepping ------------------------------------------------------------
    def step(self, t_left=math.inf):
        """One time interval, checked (``checks.RunMonitor.after_step``); returns its t."""
        try:
            dt = self.engine.advance(self.state.t_next, t_left)
        except ArithmeticError as exc:      # the halving rule found no t: particles met
            raise self.monitor.no_timestep(exc) from None
        self.state.t_next = timestep.starting_t(self.frame_time, dt)
        self.monitor.after_step(dt, t_left)
        return dt

    def request_stop(self, why="interrupted"):
        """Ask the run to stop after the interval it is stepping (from a signal
        handler: the run stops whole, ``Stopped``)."""
        self.stop_request = why

    def advance_frame(self, number):
        """Step until frame ``number`` is due (from wherever the run is: a
        run resumed from a checkpoint between two frames goes on from there)."""
        w = self.state
        if self.frame_time:
            target = number * self.frame_time
            while target - w.time > 1e-12 * self.frame_time and self.world.objects:
                t_left = target - w.time
                dt = self.step(t_left)
                if dt == t_left:
                    w.time = target
                self._stop_if_asked()
            if not self.world.objects:     # every object left the extents: nothing to step, the frames empty
                w.time = max(w.time, target)
        else:
            while w.step < number * self.interval and self.world.objects:
                self.step()
                self._stop_if_asked()
            if not self.world.objects:
                w.time += max(0, number * self.interval - w.step) * w.dt
                w.step = max(w.step, number * self.interval)

    def _stop_if_asked(self):
        if self.stop_request:
            raise Stopped(self.stop_request, self.state.step)

    # -- frames and stats ------------------------------------------------------
    def frame_objects(self):
        return self.engine.frame_objects(self.settings.full_frames)

    def balance(self):
        """The energy balance now, the summary line's: kinetic + elastic +
        gravitational (``engine.energy``) + what falling asleep dropped, the
        sum of ``stats.csv``'s kinetic, potential, gravity and dropped."""
        return self.engine.energy() + self.state.sleep_dropped

    def stats_row(self, number):
        m = self.engine.measure()
        w = self.state
        mom = tuple(m.momentum) + (0.0,) * (3 - len(m.momentum))
        return {"frame": number, "step": w.step, "time": w.time, "dt": w.dt,
                "kinetic": m.kinetic, "potential": m.potential,
                "momentum_x": mom[0], "momentum_y": mom[1], "momentum_z": mom[2],
                "objects": m.objects, "particles": m.particles, "springs": m.springs,
                "broken": w.broken, "dented": w.dented, "colliding_pairs": m.colliding_pairs,
                "affected": m.affected, "sleeping": self.engine.sleeping_particles(),
                "dropped": w.sleep_dropped, "gravity": m.gravitational}

    def write(self, folder, number, stats, pieces=None, writer=None, last=False):
        """Frame ``number``, its stats row, the pieces so far and (when one is
        due: the first frame, the last, and every ``checkpoint_every``
        seconds) the checkpoint, in that order, each file whole or not at
        all; by ``writer`` (a ``frames.Writer``) from copies, while the run
        goes on, or now."""
        w, state = self.world, self.state
        objects = [(name, color, *(np.array(x) for x in data))     # copies: the run goes on meanwhile
                   for name, color, *data in self.frame_objects()]
        path = os.path.join(folder, frame_name(number, self.frames))
        frame = (path, number, state.step, state.time, w.lo, w.hi, objects)
        full, formatter = self.settings.full_frames, self._formatter()
        if writer is None:
            write_frame(*frame, full=full, formatter=formatter)
        else:
            writer.put(lambda: write_frame(*frame, full=full, formatter=formatter))
        stats.add(self.stats_row(number), writer)
        if pieces is not None:
            new = state.pieces[len(pieces.rows) - 1:]
            pieces.rows.extend(csv_line(row) for row in new)
            if new or number == 0:
                pieces.write(writer)
        self.monitor.at_frame([(o[0], o[2]) for o in objects])
        state.frame = number
        if number == 0 or last or time.monotonic() - self._checkpointed >= self.settings.checkpoint_every:
            self.save_checkpoint(folder, stats, writer)

    def save_checkpoint(self, folder, stats, writer=None):
        """The checkpoint of the run as it is now (after the frames handed to ``writer``)."""
        record = self.engine.record()
        meta = dict(self.manifest(), stats=stats.rows[1:], gravity=list(self.world.gravity))
        run = copy.deepcopy(self.state)                         # a copy: the run goes on meanwhile
        if writer is None:
            checkpoint.write(folder, meta, run, *record)
        else:
            writer.put(checkpoint.write, folder, meta, run, *record)
        self._checkpointed = time.monotonic()

    def _formatter(self):
        """The compiled path's frame text (the same bytes, faster), or None."""
        if self.kernels != "compiled":
            return None
        from .engines.vector.compiled import text
        return text.format_rows

    def run(self, folder, progress=None, force=False):
        """Store all frames in ``folder`` (a resumed run: the ones after its
        checkpoint's); ``progress(frames done, self)`` after each.  Returns
        the number of frames.

        The folder rules are acme-sim's (``outputs``): a new run writes into
        a new or empty folder, or over a run there with ``force`` (which
        removes only the files ACME wrote); a resumed run needs every frame
        up to its checkpoint's.  ``outputs.OutputError`` says why not,
        before anything is written."""
        first = self.state.frame + 1
        if first == 0:
            outputs.prepare_run_folder(folder, force, keep=[self.scene.path])
        else:
            refusal = outputs.resume_refusal(folder, [frame_name(n, self.frames) for n in range(first)])
            if refusal:
                raise outputs.OutputError(refusal)
        stats = stats_writer(folder, self.stats_rows)
        pieces = pieces_writer(folder, [csv_line(row) for row in self.state.pieces])
        writer = Writer()
        try:
            if first == 0:
                self.monitor.start()
                self.write(folder, 0, stats, pieces, writer, last=self.frames == 1)
                first = 1
            else:
                self.resumed_from = first - 1              # the frame a resumed run started from
            if progress:
                progress(first, self)
            for number in range(first, self.frames):
                try:
                    self.advance_frame(number)
                except Stopped:                   # after a whole interval: its checkpoint, after the frames
                    self.save_checkpoint(folder, stats, writer)
                    raise
                self.write(folder, number, stats, pieces, writer, last=number == self.frames - 1)
                if progress:
                    progress(number + 1, self)
        finally:
            writer.close()
        return self.frames
