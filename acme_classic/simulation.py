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

What the run checks as it goes, and the advice it gives, is ``checks``:
after every interval a non-finite value, a runaway energy or an interval
shrunk to nothing stops the run with ``UnstableError`` (the frames written
so far stay); a contact overrun, an energy gain, a start faster than the
tested range and an object leaving the extents are warned of once each
(``warnings``, and the ``warn`` callback, which acme-sim points at stderr).
An object that leaves the extents entirely stops being simulated: it leaves
the object list, so it no longer sets the interval, and the frames from then
on leave it out.
"""

import copy
import math
import os
import time

import numpy as np

from . import checkpoint, checks, outputs
from .engines import engine_class, make_engine
from .engines.vector import compiled
from .errors import UnstableError
from .frames import Writer, csv_line, frame_name, pieces_writer, stats_writer, write_frame
from .model import build_world, check_memory
from .resolution import resolve
from .observer import NULL

# Kept for callers that read them here.
RUNAWAY, SHRUNK, OVERRUN, GAIN = checks.RUNAWAY, checks.SHRUNK, checks.OVERRUN, checks.GAIN
CHECKPOINT_EVERY = 60.0       # seconds of wall time between checkpoints (acme-sim --checkpoint-every)


class Stopped(Exception):
    """The run was asked to stop (``Simulation.request_stop``, acme-sim's
    SIGINT and SIGTERM): it stopped after a whole interval, wrote what it
    had and a checkpoint of that interval (``--resume`` goes on from it)."""

    def __init__(self, why, step):
        super().__init__(why)
        self.why, self.step = why, step


class Simulation:
    """A run of one scene: ``run(folder)`` stores its frames; ``resume``
    (a folder with a checkpoint) takes a run up where it stopped."""

    def __init__(self, scene, engine="numpy", classic=False, methods=None,
                 frames=None, interval=None, frame_time=None, observer=NULL, warn=None, frame_data="positions",
                 precision="double", resume=None, kernels=None, threads=None, plan_only=False,
                 checkpoint_every=CHECKPOINT_EVERY):
        self.scene = scene
        self.checkpoint_every = checkpoint_every
        self.stop_request = None
        self.methods = scene.methods(classic, methods)
        self.frames = frames if frames is not None else scene.frames
        if interval is not None:
            self.interval, self.frame_time = interval, None
        elif frame_time is not None:
            self.interval, self.frame_time = scene.interval, frame_time
        else:
            self.interval, self.frame_time = scene.interval, scene.frame_time
        self.engine_name, self.precision, self.frame_data = engine, precision, frame_data
        self.full_frames = frame_data == "full"
        self.warn = warn
        self.engine_class = cls = engine_class(engine)
        self.resolution = resolve(scene, self.methods["cutter"]) if any(o.auto for o in scene.objects) else []
        check_memory(scene, cls.BYTES_PER_PARTICLE, engine)
        self.world = build_world(scene, self.methods)
        self.kernels = (compiled.choose(kernels, precision, self.world.particle_count()) if engine == "numpy"
                        else "python")
        if plan_only:                            # acme-sim --plan: the world, no engine (plan.estimate)
            return
        record = self._checkpoint(resume) if resume else None
        observer.built(self.world)
        self.engine = make_engine(engine, self.world, observer, precision, record and record[1:], self.kernels
                                  if engine == "numpy" else None, threads)
        self.state = self.engine.state          # the run's counters (state.RunState)
        if record:
            self.state.__dict__.update(record[0].__dict__)
            self.stats_rows = self._resumed_rows
        else:
            self.state.energy_start = self.engine.energy()
            self.state.energy_ref = abs(self.state.energy_start)
            self.state.t_next = self.frame_time if self.frame_time else 1.0
            self.stats_rows = []

    # What the run's counters are, read where the run loop reads them.
    energy_start = property(lambda self: self.state.energy_start)
    warnings = property(lambda self: self.state.warnings)

    def manifest(self):
        """What a checkpoint of this run is checked against: the scene file's
        text and every flag that changes the frames."""
        return {"scene": checkpoint.scene_hash(self.scene.text), "scene_path": self.scene.path,
                "flags": {"engine": self.engine_name, "kernels": self.kernels, "methods": self.methods,
                          "frames": self.frames, "interval": self.interval, "frame_time": self.frame_time,
                          "frame_data": self.frame_data, "precision": self.precision}}

    def _checkpoint(self, folder):
        """(RunState, State, ContactState) of ``folder``'s checkpoint, checked
        to be this run's (``checkpoint.CheckpointError`` otherwise)."""
        meta, run, state, contact = checkpoint.read(folder)
        why = checkpoint.mismatch(meta, self.manifest())
        if why:
            raise checkpoint.CheckpointError(f"cannot resume the run in {folder}: {why}")
        self._resumed_rows = meta["stats"]
        return run, state, contact

    @property
    def resumed_from(self):
        """The frame a resumed run started from (None for a fresh run)."""
        return getattr(self, "_resumed_frame", None)

    # -- stepping ------------------------------------------------------------
    def step(self, t_left=math.inf):
        """One time interval, with the instability check; returns its t."""
        try:
            dt = self.engine.advance(self.state.t_next, t_left)
        except ArithmeticError as exc:      # the halving rule found no t: particles met
            w = self.state
            raise UnstableError(w.step + 1, w.time, f"{exc}; two particles have met; " + self._advice("meeting")) \
                from None
        w = self.state
        w.t_next = 2.0 * dt
        if w.step == 1:
            w.dt_first = dt
        elif dt < checks.SHRUNK * w.dt_first and (not self.frame_time or dt < t_left):
            raise UnstableError(w.step, w.time,
                                f"the time interval has shrunk to {dt:.3g}, {dt / w.dt_first:.1e} of the first "
                                f"one: two particles are about to meet (d_min = "
                                f"{self.engine.timestep_inputs().d_min:.3g}); " + self._advice("meeting"))
        self._check()
        if self.state.step % checks.DEPART_EVERY == 0:
            self._departures()
        return dt

    def _advice(self, cause):
        return checks.advice(self.methods, list(self.world.objects), self.world.fraction, cause)

    def _check(self):
        w = self.state
        energy = self.engine.energy()
        if w.step <= 1:
            w.energy_ref = max(w.energy_ref, abs(energy))
        if not math.isfinite(energy):
            raise UnstableError(w.step, w.time, "a position or velocity is no longer finite; " + self._advice("runaway"))
        if w.step > 1 and energy > checks.RUNAWAY * w.energy_ref and energy > 1e-300:
            raise UnstableError(w.step, w.time,
                                f"total energy {energy:.4g} is more than {checks.RUNAWAY:g}x its first-interval value "
                                f"{w.energy_ref:.4g}; " + self._advice("runaway"))
        self._overrun(self.engine.summary.closest)
        if w.energy_start > 0 and energy > checks.GAIN * w.energy_start:
            self._warn("energy", f"total energy {energy / w.energy_start:.3g}x its start at step {w.step}",
                       "nothing in the model adds energy; " + self._advice("energy"))

    def _overrun(self, closest, seen="at"):
        if closest is not None and closest[0] < checks.OVERRUN:
            self._warn("overrun", f"particles of '{closest[1]}' and '{closest[2]}' {closest[0]:.2f} l apart "
                       f"{seen} step {self.state.step}", "under a quarter of a lattice spacing: the contact is "
                       "overrun; " + self._advice("overrun"))

    def _departures(self):
        """Objects entirely outside the extents stop being simulated."""
        w = self.world
        for obj in self.engine.outside_objects():
            self.engine.depart(obj)
            self._warn(f"left {obj.name}", f"'{obj.name}' left the extents at step {self.state.step} "
                       f"(t = {self.state.time:.6g})", "it is no longer simulated, and the frames from here on leave "
                       "it out" if len(w.objects) else "no object is left in the extents")

    def _start_checks(self):
        """Warnings about the scene as it starts: impacts faster than the tested range."""
        fast = checks.fast_pairs(self.world.objects)
        if fast:
            a, b, speed, c = fast[0]
            more = f" (and {len(fast) - 1} more pair{'s' if len(fast) > 2 else ''})" if len(fast) > 1 else ""
            self._warn("fast", f"'{a.name}' and '{b.name}' start approaching at up to {speed:.4g}, "
                       f"{speed / c:.2g} of the wave speed c = {c:.4g} of the slower lattice{more}",
                       f"the model is tested from 1% to {checks.FAST:.0%} of c; faster impacts can tunnel through or "
                       f"crush the lattice: lower the speed or raise 'youngs'")
        if self.world.friction_given and not self.world.contact_all:
            self._warn("friction", "friction ignored",
                       "the thesis's contact (contact peripheral, as --classic restores it) is frictionless; "
                       "friction acts under --contact all")

    def _warn(self, kind, short, detail):
        """Say ``short: detail`` once (``warn``); ``warnings[kind]`` keeps ``short`` for the summary."""
        if kind not in self.state.warnings:
            self.state.warnings[kind] = short
            if self.warn:
                self.warn(f"{short}: {detail}")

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
            while target - w.time > 1e-12 * self.frame_time:
                t_left = target - w.time
                dt = self.step(t_left)
                if dt == t_left:
                    w.time = target
                self._stop_if_asked()
        else:
            while w.step < number * self.interval:
                self.step()
                self._stop_if_asked()

    def _stop_if_asked(self):
        if self.stop_request:
            raise Stopped(self.stop_request, self.state.step)

    # -- frames and stats ------------------------------------------------------
    def frame_objects(self):
        return self.engine.frame_objects(self.full_frames)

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
        if writer is None:
            write_frame(*frame, full=self.full_frames, formatter=self._formatter())
        else:
            writer.put(lambda: write_frame(*frame, full=self.full_frames, formatter=self._formatter()))
        stats.add(self.stats_row(number), writer)
        if pieces is not None:
            new = state.pieces[len(pieces.rows) - 1:]
            pieces.rows.extend(csv_line(row) for row in new)
            if new or number == 0:
                pieces.write(writer)
        spacings = {obj.name: obj.spacing for obj in w.objects}
        self._overrun(checks.closest_between_objects([(o[0], o[2]) for o in objects], spacings), "by")
        state.frame = number
        now = time.monotonic()
        if number == 0 or last or now - getattr(self, "_checkpointed", -math.inf) >= self.checkpoint_every:
            self.save_checkpoint(folder, stats, writer)

    def save_checkpoint(self, folder, stats, writer=None):
        """The checkpoint of the run as it is now (after the frames handed to ``writer``)."""
        record = self.engine.record()
        meta = dict(self.manifest(), stats=stats.rows[1:], gravity=list(self.world.gravity))
        state = self.state
        run = copy.deepcopy(state)                              # a copy: the run goes on meanwhile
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
                self._start_checks()
                self.write(folder, 0, stats, pieces, writer, last=self.frames == 1)
                first = 1
            else:
                self._resumed_frame = first - 1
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
