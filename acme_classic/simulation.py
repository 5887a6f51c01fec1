"""The run: build the world, step it, store frames (thesis ch. 6 loop).

    scene = parse_scene("input/figure7_circles.dat")
    run = Simulation(scene)         # engine="numpy"; engine="linked" walks the lists
    run.run("frames/")              # frame files + stats.csv
    run.state.time, run.state.step  # the run's counters (state.RunState)

"A count of the number of frames that has been generated is maintained.
After an update for a time interval has been completed, the count is checked
with the user-supplied frame interval to see if the frame should be saved."

``frames N`` stores N frames in all, frame 0 (the scene before the first
interval) included, so a run is (N − 1)·K intervals in ``interval K`` mode,
or lasts (N − 1)·T of simulated time in ``frame_time T`` mode.

Instability (SPEC §1): after every interval the total energy (kinetic +
elastic + gravitational) is compared with the largest value it had in the
first interval; more than 100 times that, or anything non-finite, stops the
run with ``UnstableError`` naming the step and the option that would help.
The frames written so far stay.

No silent wrong answers: two things that are not instabilities but mean the
answer is wrong are reported once each (``warnings``, and the ``warn``
callback, which acme-sim points at stderr) and the run goes on: particles of
two objects closer than a quarter of a lattice spacing (a contact overrun),
and a total energy more than 5% above its start (no force of the model adds
energy: springs and bumpers are conservative or dissipative, gravity is
counted in the total).
"""

import math
import os
import sys
import time as _time

from .engines import engine_class
from .errors import UnstableError
from .frames import StatsWriter, frame_name, write_frame
from .model import build_world, check_memory
from .observer import NULL

RUNAWAY = 100.0
SHRUNK = 1e-10     # an interval this much shorter than the first: particles are meeting
OVERRUN = 0.25     # particles of two objects closer than this many spacings: warn
GAIN = 1.05        # total energy above this many times its start: warn


class Simulation:
    def __init__(self, scene, engine="numpy", classic=False, methods=None,
                 frames=None, interval=None, frame_time=None, observer=NULL, warn=None, frame_data="positions",
                 precision="double"):
        self.scene = scene
        self.methods = scene.methods(classic, methods)
        self.frames = frames if frames is not None else scene.frames
        if interval is not None:
            self.interval, self.frame_time = interval, None
        elif frame_time is not None:
            self.interval, self.frame_time = scene.interval, frame_time
        else:
            self.interval, self.frame_time = scene.interval, scene.frame_time
        cls = engine_class(engine)
        if precision != "double" and engine != "numpy":
            raise ValueError(f"precision {precision} is the numpy engine's (the linked engine is float64 throughout)")
        check_memory(scene, cls.BYTES_PER_PARTICLE, engine)
        self.world = build_world(scene, self.methods)
        observer.built(self.world)
        self.engine = cls(self.world, observer, precision=precision) if precision != "double" else \
            cls(self.world, observer)
        self.state = self.engine.state          # time, step, dt, broken, dented
        self.energy_start = self.engine.energy()
        self.energy_ref = abs(self.energy_start)
        self.warnings = {}          # kind -> message, each said once
        self.warn = warn
        self.full_frames = frame_data == "full"
        self.t_next = self.frame_time if self.frame_time else 1.0

    # -- stepping ------------------------------------------------------------
    def step(self, t_left=math.inf):
        """One time interval, with the instability check; returns its t."""
        try:
            dt = self.engine.advance(self.t_next, t_left)
        except ArithmeticError as exc:      # the halving rule found no t: particles met
            w = self.state
            raise UnstableError(w.step + 1, w.time, f"{exc}; two particles have met; " + self._remedy()) from None
        self.t_next = 2.0 * dt
        if self.state.step == 1:
            self.dt_first = dt
        elif dt < SHRUNK * self.dt_first and (not self.frame_time or dt < t_left):
            w = self.state
            raise UnstableError(w.step, w.time,
                                f"the time interval has shrunk to {dt:.3g}, {dt / self.dt_first:.1e} of the first "
                                f"one: two particles are about to meet (d_min = "
                                f"{self.engine.timestep_inputs().d_min:.3g}), e.g. a spring crushed by repeated "
                                f"dents; raise 'dent', lower the impact speed, or give the objects more cells")
        self._check()
        return dt

    def _check(self):
        w = self.state
        energy = self.engine.energy()
        if w.step <= 1:
            self.energy_ref = max(self.energy_ref, abs(energy))
        if not math.isfinite(energy):
            raise UnstableError(w.step, w.time, "a position or velocity is no longer finite; " + self._remedy())
        if w.step > 1 and energy > RUNAWAY * self.energy_ref and energy > 1e-300:
            raise UnstableError(w.step, w.time,
                                f"total energy {energy:.4g} is more than {RUNAWAY:g}x its first-interval value "
                                f"{self.energy_ref:.4g}; " + self._remedy())
        closest = self.engine.summary.closest
        if closest is not None and closest[0] < OVERRUN:
            self._warn("overrun", f"particles of '{closest[1]}' and '{closest[2]}' {closest[0]:.2f} l apart "
                       f"at step {w.step}", "under a quarter of a lattice spacing: the contact is overrun; "
                       + self._contact_remedy())
        if self.energy_start > 0 and energy > GAIN * self.energy_start:
            self._warn("energy", f"total energy {energy / self.energy_start:.3g}x its start at step {w.step}",
                       "nothing in the model adds energy; " + self._remedy(contact=True))

    def _warn(self, kind, short, detail):
        """Say ``short: detail`` once (``warn``); ``warnings[kind]`` keeps ``short`` for the summary."""
        if kind not in self.warnings:
            self.warnings[kind] = short
            if self.warn:
                self.warn(f"{short}: {detail}")

    def _contact_remedy(self):
        if self.methods["contact"] == "peripheral":
            return "the thesis's contact between peripheral particles lets particles through: use --contact all"
        return "give the objects more cells or lower the impact speed"

    def _remedy(self, contact=False):
        m = self.methods
        tips = []
        if m["timestep"] == "thesis":
            tips.append("the thesis timestep rule ignores stiffness: use --timestep stable")
        if m["integrator"] == "thesis":
            tips.append("the thesis integrator gains energy every step: use --integrator verlet")
        if contact and m["contact"] == "peripheral":
            tips.append("the thesis's contact lets particles through and pieces meet inside each other: "
                        "use --contact all")
        if not tips:
            tips.append(f"lower 'fraction' (now {self.world.fraction:g}) or give the objects more cells")
        return "; ".join(tips)

    def advance_frame(self, number):
        """Step until frame ``number`` is due."""
        if self.frame_time:
            target = number * self.frame_time
            w = self.state
            while target - w.time > 1e-12 * self.frame_time:
                t_left = target - w.time
                dt = self.step(t_left)
                if dt == t_left:
                    w.time = target
        else:
            for _ in range(self.interval):
                self.step()

    # -- frames and stats ------------------------------------------------------
    def frame_objects(self):
        return self.engine.frame_objects(self.full_frames)

    def stats_row(self, number):
        m = self.engine.measure()
        w = self.state
        mom = tuple(m.momentum) + (0.0,) * (3 - len(m.momentum))
        return {"frame": number, "step": w.step, "time": w.time, "dt": w.dt,
                "kinetic": m.kinetic, "potential": m.potential,
                "momentum_x": mom[0], "momentum_y": mom[1], "momentum_z": mom[2],
                "objects": m.objects, "particles": m.particles, "springs": m.springs,
                "broken": w.broken, "dented": w.dented, "colliding_pairs": m.colliding_pairs,
                "affected": m.affected, "sleeping": self.engine.sleeping_particles()}

    def write(self, folder, number, stats):
        w, state = self.world, self.state
        write_frame(os.path.join(folder, frame_name(number, self.frames)), number, state.step, state.time,
                    w.lo, w.hi, self.frame_objects(), full=self.full_frames)
        stats.add(self.stats_row(number))

    def run(self, folder, progress=None):
        """Store all frames in ``folder``; returns the number stored."""
        if self.world.friction_given and not self.world.contact_all:
            self._warn("friction", "friction ignored",
                       "the thesis's contact (contact peripheral, as --classic restores it) is frictionless; "
                       "friction acts under --contact all")
        os.makedirs(folder, exist_ok=True)
        stats = StatsWriter(folder)
        self.write(folder, 0, stats)
        if progress:
            progress.update(1, self)
        for number in range(1, self.frames):
            self.advance_frame(number)
            self.write(folder, number, stats)
            if progress:
                progress.update(number + 1, self)
        return self.frames


class Progress:
    """A progress line on stderr: frames done, simulated time, particles,
    rate, time left.  Rewritten in place on a terminal, one line every few
    seconds otherwise."""

    def __init__(self, total, stream=None):
        self.total = total
        self.stream = stream or sys.stderr
        self.start = _time.monotonic()
        self.last = 0.0
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()

    def update(self, done, sim):
        now = _time.monotonic()
        final = done >= self.total
        if not final and now - self.last < (0.2 if self.tty else 5.0):
            return
        self.last = now
        elapsed = now - self.start
        rate = (done - 1) / elapsed if elapsed > 0 and done > 1 else 0.0
        left = (self.total - done) / rate if rate > 0 else float("nan")
        w = sim.state
        text = (f"frame {done}/{self.total}  t={w.time:.6g}  step {w.step}  "
                f"particles {sim.world.particle_count()}  {rate:.3g} frames/s  "
                + (f"{left:.0f} s left" if math.isfinite(left) else "-- s left"))
        if self.tty:
            self.stream.write("\r" + text.ljust(100) + ("\n" if final else ""))
        else:
            self.stream.write(text + "\n")
        self.stream.flush()
