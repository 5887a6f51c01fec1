"""The numpy engine: the same model and the same algorithm steps as the
linked engine (``engines/linked/`` is the reference), computed on arrays laid out
as the objects' own grids.

Per interval, exactly as ``Engine.advance`` (``base.py``): the chapter 4
timestep (the same ``timestep.choose_timestep``), the update (5.5)-(5.6),
forces at the new positions (``contacts``: collision detection among
peripheral particles, bumper springs (5.2)-(5.4), walls; ``springs``:
internal springs (5.7)-(5.8) on the springs with an affected end, dents and
fractures), the second half kick of velocity Verlet, and the marking of
newly affected particles.  The arrays and their shapes: ``layout``.  The
particle nodes and the literal fracture code: ``bridge``.

Per-object arrays (K objects in the list, refreshed by ``objects_changed``):

    objs          the object list as a Python list (slot -> object)
    obj_pids      K × (n_k,) int64  each object's particle ids, in list order
    obj_fixed     (K,) bool     obj_uid (K,) int64 object ids
    obj_kc, obj_ke (K,) float64 k = Y·l and k/e² of its bumper springs
    mov_g         (M,) int64    nodes of movable particles, sorted; mov_mass their masses
"""

import math

import numpy as np

from ...classes import (AFFECTED_INTERIOR, AFFECTED_OF, AFFECTED_PERIPHERAL, COLLIDING, INTERIOR,
                        PERIPHERAL, affected, colliding, peripheral)
from ...state import ForceSummary
from ...objects import directions
from ...observer import NULL
from ...state import Activity
from ..base import Engine, Measure
from . import bridge, compiled, layout
from .bridge import Bridge
from .coasting import Coasting
from .fracture import ArrayFracture
from .contacts import Contacts
from .objects import ObjectQuestions
from .field import SmoothContacts
from .springs import SpringPass


class VectorEngine(ObjectQuestions, Engine):
    """Steps the world with numpy arrays over the objects' grids."""

    name = "numpy"
    BYTES_PER_PARTICLE = 800       # measured on the 60-cell sphere pair (docs/performance.md)

    PRECISIONS = ("double", "single")

    def __init__(self, world, observer=NULL, precision="double", record=None, kernels=None, threads=None):
        super().__init__(world, observer)
        if precision not in self.PRECISIONS:
            raise ValueError(f"unknown precision '{precision}' (choose from {', '.join(self.PRECISIONS)})")
        self.precision = precision          # of the spring pass (``springs``); the state is float64
        # the path: 'compiled' (numba, ``compiled``) or 'numpy' (the array passes)
        self.kernels = compiled.choose(kernels, precision, world.particle_count())
        dim = world.dim
        self.dim = dim
        dirs = directions(dim, world.diagonal)
        self.slots = list(range(0, len(dirs), 2))                   # positive offsets: even slots
        self.half = [dirs[d] for d in self.slots]
        self.bridge = Bridge(self)
        self.lattices, self.G = layout.make_lattices(world, self.half)
        self.present = np.array([lat.n for lat in self.lattices])       # particles of each lattice still in the scene
        self.all_affected = np.zeros(len(self.lattices), dtype=bool)    # every one of them affected: no marking
        layout.allocate(self, world.particle_count())
        nodes = self.bridge.nodes
        if nodes is None:
            layout.fill_from_grids(self)
        else:
            layout.fill_from_nodes(self, nodes)
        layout.link_springs(self)
        expected = [sum(int(self.alive[d][lat.segment].sum()) for d in range(len(self.half))) for lat in self.lattices]
        nd = len(self.half)
        dm_type = np.float32 if precision == "single" else np.float64
        self.dm = np.zeros((nd, self.G), dtype=dm_type) if self.hysteretic else None
        self.rest = None
        if any(lat.dent > 0 for lat in self.lattices):
            self.rest = np.zeros((nd, self.G))
            for lat in self.lattices:
                for d in range(nd):
                    self.rest[d][lat.segment] = lat.rest0[d]
        if nodes is not None:
            layout.springs_from_nodes(self, nodes)
            for lat, n in zip(self.lattices, expected):   # a world handed over with springs already broken
                if sum(int(self.alive[d][lat.segment].sum()) for d in range(nd)) < n:
                    self.state.cracked.add(lat.obj.body)
                    self.bridge.check.newly_cracked.add(lat.obj.body)   # its overlaps store nothing
        self.gravity = np.array(world.gravity, dtype=np.float64)
        self._scratch_buf = None             # the numpy path's update scratch, made when first needed
        self.springs = SpringPass(self)
        self.compiled_pass = None
        if self.kernels == "compiled":
            self.compiled_pass = compiled.load().CompiledPass(self, threads)
        self._motion = None                 # the compiled path's kick measures the motion too: held for measure_motion
        self.coasting = Coasting(self)
        self.fracture = ArrayFracture(self, self.bridge.check)
        self.objects_changed()
        self.contacts = Contacts(self)
        self.field = SmoothContacts(self) if world.contact_all else None
        if record is not None:
            bridge.restore(self, *record)
            self.coasting.restore(record[0].extra)
            self.active_changed()
            self.measure_motion()
            return
        self.measure_motion()
        self.evaluate()

    @property
    def threads(self):
        """The threads the compiled kernels use (most of the time, once some ran); 1 on the numpy path."""
        return self.compiled_pass.choice.usual if self.compiled_pass else 1

    def record(self):
        """(state.State, state.ContactState) of the run now (a checkpoint)."""
        return bridge.record(self)

    def affected_mask(self):
        return affected(self.cls)

    # -- object bookkeeping ----------------------------------------------------
    def objects_changed(self):
        """The object list changed (start, redefinition): per-object arrays."""
        objs = self.objs = list(self.world.objects)
        self.obj_of = np.full(self.G, -1, dtype=np.int64)
        self.obj_pids = []
        for slot, obj in enumerate(objs):
            if obj.head is not None:                  # its nodes say (a world handed over, or synced)
                obj.member_pids = np.fromiter((p.id for p in obj.particles()), dtype=np.int64, count=obj.n_particles)
                obj.peripheral_pids = [p.id for p in obj.peripherals()]
            elif getattr(obj, "member_pids", None) is None:          # a scene object, as created
                obj.member_pids = obj.first_pid + np.arange(obj.n_particles)
                obj.peripheral_pids = obj.member_pids[peripheral(self.cls[self.g_of_pid[obj.member_pids]])].tolist()
            pids = obj.member_pids
            self.obj_pids.append(pids)
            self.obj_of[self.g_of_pid[pids]] = slot
        self.obj_fixed = np.array([o.fixed for o in objs], dtype=bool)
        self.obj_friction = np.array([o.friction for o in objs], dtype=np.float64)
        self.obj_kc = np.array([o.material.bumper_comp for o in objs], dtype=np.float64)
        self.obj_ke = np.array([o.material.bumper_extn for o in objs], dtype=np.float64)
        self.obj_spacing = np.array([o.spacing for o in objs], dtype=np.float64)
        self.obj_uid = np.array([o.id for o in objs], dtype=np.int64)
        self.mov_g = np.sort(np.concatenate([self.g_of_pid[p] for p, o in zip(self.obj_pids, objs)
                                             if not o.fixed] or [np.zeros(0, np.int64)]))
        self.mov_mass = self.mass_g[self.mov_g]
        self.obj_colliding = np.array([np.any(colliding(self.cls[self.g_of_pid[p]])) for p in self.obj_pids],
                                      dtype=bool)
        self._count_affected()
        self.coasting.objects_changed()
        self.active_changed()
        if hasattr(self, "contacts"):
            self.contacts.objects_changed()
        if getattr(self, "field", None) is not None:
            self.field.objects_changed()

    def active_changed(self):
        """The movable nodes of the lattices that do not coast (``active_g``)."""
        on = self.coasting.on
        if not on.any():
            self.active_g = self.mov_g
            return
        keep = np.ones(len(self.mov_g), dtype=bool)
        for i in np.flatnonzero(on):
            lat = self.lattices[i]
            lo, hi = np.searchsorted(self.mov_g, [lat.off, lat.off + lat.size])
            keep[lo:hi] = False
        self.active_g = self.mov_g[keep]

    def lattice_at(self, g):
        """The lattice holding node ``g``."""
        for lat in self.lattices:
            if lat.off <= g < lat.off + lat.size:
                return lat
        raise KeyError(g)

    def settle(self, obj=None):
        """Every coasting lattice (or ``obj``'s) stops coasting (``coasting``):
        for a reader or a writer of particles that cannot take them as they are."""
        c = self.coasting
        if not c.on.any():
            return
        if obj is None:
            c.settle_all()
        else:
            slot = self.objs.index(obj)
            for i in np.flatnonzero(c.on & (c.slot == slot)):
                c.settle(int(i))
        self.active_changed()

    def _count_affected(self):
        aff = affected(self.cls)
        counts = np.bincount(self.obj_of[aff], minlength=len(self.objs))
        self.obj_affected = np.where(self.obj_fixed, 0, counts)

    def activity(self):
        return [(obj, Activity(int(n), bool(c)))
                for obj, n, c in zip(self.objs, self.obj_affected, self.obj_colliding)]

    # -- forces --------------------------------------------------------------------
    def evaluate(self, dt=0.0):
        w = self.world
        if self.compiled_pass is not None:
            self.compiled_pass.prepare(self.gravity)
        else:
            self.a[:] = 0.0
            for axis in range(self.dim):
                if self.gravity[axis]:
                    self.a[axis, self.mov_g] = self.gravity[axis]
        broken, freed, newly_cracked = self.bridge.check.take_events()
        summary = ForceSummary()
        if self.field is not None:                # contact all: the smoothed bumpers
            colliding_objs = self.field.evaluate(summary, broken, newly_cracked, self.state.cracked, dt)
        else:                                     # contact peripheral: (5.3) as written
            (pa, pb, pd), gap = self.contacts.detect()
            summary.contact_gap = gap - w.d_t
            # classification: last interval's colliding fall back; the new pairs collide
            self.cls[self.cls == COLLIDING] = AFFECTED_PERIPHERAL
            colliding_objs = np.zeros(len(self.objs), dtype=bool)
            if len(pa):
                self.cls[pa] = COLLIDING
                self.cls[pb] = COLLIDING
                colliding_objs[self.obj_of[pa]] = True
                colliding_objs[self.obj_of[pb]] = True
            self.contacts.pairs = (pa, pb, pd)
            self.contacts.young_pairs(pa, pb, pd, freed)
            self.contacts.bumpers(pa, pb, pd, summary)
        if w.boundary == "wall":
            self.contacts.walls(summary, colliding_objs, dt)
        self.obj_colliding = colliding_objs
        self.wake_touched()
        broken = self.springs.run(summary)
        if broken:
            self.fracture.break_springs(broken)
        self.summary = summary
        if self.bridge.check.pending:
            self.fracture.separate(self.state.when(dt))

    @property
    def pairs(self):
        """This evaluation's collision pairs (nodes a, nodes b, distances)."""
        return self.field.pairs if self.field is not None else self.contacts.pairs

    def push_pairs(self, pa, pb, pd, t):
        """(5.4) pair forces of tension t along the lines a -> b, on both ends
        (``forces.push`` on arrays); coincident pairs and fixed objects get none."""
        nz = pd != 0.0
        scale = np.where(nz, t / np.where(nz, pd, 1.0), 0.0)
        diff = self.q[:, pb] - self.q[:, pa]
        ma, mb = ~self.obj_fixed[self.obj_of[pa]] & nz, ~self.obj_fixed[self.obj_of[pb]] & nz
        for axis in range(self.dim):
            np.add.at(self.a[axis], pa[ma], (scale / self.mass_g[pa])[ma] * diff[axis, ma])
            np.subtract.at(self.a[axis], pb[mb], (scale / self.mass_g[pb])[mb] * diff[axis, mb])

    # -- the interval ------------------------------------------------------------
    def _scratch(self, lat):
        """A (dim, size) float scratch array for a lattice's segment (reused)."""
        if self._scratch_buf is None:
            self._scratch_buf = np.empty((self.dim, max((x.size for x in self.lattices), default=0)))
        return self._scratch_buf[:, :lat.size]

    def _update(self, dt, kick):
        self.coasting.update(dt, kick, self.verlet)
        if self.compiled_pass is not None:
            self.compiled_pass.update(dt, kick, self.verlet)
            return
        half = 0.5 * dt * dt
        for lat in self.lattices:
            if not lat.movable or self.coasting.on[lat.index]:
                continue
            seg = lat.segment
            q, qd, a = self.q[:, seg], self.qd[:, seg], self.a[:, seg]
            tmp = self._scratch(lat)
            if self.verlet:                      # velocity Verlet: p + t·(v + a·t/2), the same sum
                np.multiply(a, kick, out=tmp)
                qd += tmp
                np.multiply(qd, dt, out=tmp)
                q += tmp
                continue
            np.multiply(qd, dt, out=tmp)
            q += tmp
            np.multiply(a, half, out=tmp)
            q += tmp
            np.multiply(a, kick, out=tmp)
            qd += tmp

    def _kick(self, kick):
        self.coasting.kick(kick)
        if self.compiled_pass is not None:
            self._motion = self.compiled_pass.kick_motion(kick)
            return
        for lat in self.lattices:
            if lat.movable and not self.coasting.on[lat.index]:
                seg = lat.segment
                tmp = self._scratch(lat)
                np.multiply(self.a[:, seg], kick, out=tmp)
                self.qd[:, seg] += tmp

    def _mark_newly_affected(self):
        self._mark()
        if self.coasting.allowed and not self.coasting.on.all():
            before = self.coasting.on.copy()
            self.coasting.begin_where_they_can()
            if (before != self.coasting.on).any():
                self.active_changed()
                self._motion = None              # (the kick measured them as particles)

    def _mark(self):
        if all(self.all_affected[lat.index] for lat in self.lattices if lat.movable):
            return                           # nothing left to mark; the counts stand
        aff = affected(self.cls)
        newly = np.zeros(self.G, dtype=bool)
        for lat in self.lattices:
            if not lat.movable or self.all_affected[lat.index]:
                continue
            rng = layout.affected_range(lat, aff)
            if rng is None:
                continue
            end = lat.off + lat.size
            for d, s in enumerate(lat.shifts):
                lo, hi = max(lat.off, rng[0] - s), min(end - s, rng[1])
                if lo >= hi:
                    continue
                alive = self.alive[d][lo:hi]
                newly[lo:hi] |= alive & aff[lo + s:hi + s]
                newly[lo + s:hi + s] |= alive & aff[lo:hi]
        newly &= ~aff
        self.cls[newly & (self.cls == PERIPHERAL)] = AFFECTED_PERIPHERAL
        self.cls[newly & (self.cls == INTERIOR)] = AFFECTED_INTERIOR
        aff |= newly
        for lat in self.lattices:            # every particle affected: nothing left to mark
            if lat.movable and not self.all_affected[lat.index]:
                self.all_affected[lat.index] = int(aff[lat.segment].sum()) == self.present[lat.index]
        self._count_affected()

    def measure_motion(self):
        """Kinetic energy and s_max (``timestep.velocity_spread``) of the
        movable particles.  Over each movable lattice's segment: its empty
        nodes have mass 0 and velocity 0, so they add nothing to the energy
        and change a component's range only where it does not straddle 0
        (then the particles alone are measured)."""
        at_rest = self.obj_fixed.any() or self.world.boundary == "wall"
        movable = [lat for lat in self.lattices if lat.movable and not self.coasting.on[lat.index]]
        kinetic = 0.0
        lo = [math.inf] * self.dim
        hi = [-math.inf] * self.dim
        if self.compiled_pass is not None:
            self._compiled_motion(at_rest)
            return
        for lat in movable:
            seg = lat.segment
            m = self.mass_g[seg]
            for c in range(self.dim):
                v = self.qd[c, seg]
                kinetic += float(np.einsum("i,i,i->", m, v, v))
                lo[c], hi[c] = min(lo[c], float(v.min())), max(hi[c], float(v.max()))
        k_coast, lo_coast, hi_coast = self.coasting.motion()
        kinetic += k_coast
        lo, hi = [min(x, float(y)) for x, y in zip(lo, lo_coast)], [max(x, float(y)) for x, y in zip(hi, hi_coast)]
        span2 = 0.0
        g = self.active_g
        for c in range(self.dim):
            if not len(self.mov_g):
                continue
            if not at_rest and not (lo[c] < 0.0 < hi[c]):
                v = self.qd[c, g]                # the segments' zeros may stand out here
                lo[c], hi[c] = float(lo_coast[c]), float(hi_coast[c])
                if len(v):
                    lo[c], hi[c] = min(lo[c], float(v.min())), max(hi[c], float(v.max()))
            if at_rest:
                lo[c], hi[c] = min(lo[c], 0.0), max(hi[c], 0.0)
            span2 += (hi[c] - lo[c]) ** 2
        self.kinetic = 0.5 * kinetic
        self.s_max = math.sqrt(span2)

    def _compiled_motion(self, at_rest):
        """``measure_motion`` from the compiled kick's measure (or a fresh
        one: before the first kick, or once sleeping objects were placed,
        which sets their velocities).  Its extremes are over the particles
        alone, so they need no second look."""
        motion, self._motion = self._motion, None
        if motion is None or (self.sleeper and self.sleeper.asleep):
            motion = self.compiled_pass.kick_motion(None)
        kinetic, lo, hi = motion
        k_coast, lo_coast, hi_coast = self.coasting.motion()
        kinetic, lo, hi = kinetic + k_coast, np.minimum(lo, lo_coast), np.maximum(hi, hi_coast)
        span2 = 0.0
        for c in range(self.dim):
            if lo[c] > hi[c]:                     # no movable particle
                continue
            lo_c, hi_c = (min(lo[c], 0.0), max(hi[c], 0.0)) if at_rest else (lo[c], hi[c])
            span2 += (hi_c - lo_c) ** 2
        self.kinetic = 0.5 * kinetic
        self.s_max = math.sqrt(span2)

    # -- measurements --------------------------------------------------------------
    def _gravitational(self):
        w = self.world
        if not any(w.gravity):
            return 0.0
        ref = np.array(w.gravity_reference())
        g = self.active_g
        energy = float((self.mass_g[g] * np.einsum("i,ij->j", self.gravity, ref[:, None] - self.q[:, g])).sum())
        c = self.coasting
        if c.on.any():                            # Σ m g·(ref − x) = g·(M ref − Σ m x)
            energy += float(self.gravity @ (c.mass[c.on].sum() * ref - c.mass_moment()))
        return energy

    def measure(self):
        g = self.active_g
        mom = [float(np.einsum("i,i->", self.mass_g[g], self.qd[c, g])) for c in range(self.dim)]
        if self.coasting.on.any():
            mom = [x + float(y) for x, y in zip(mom, self.coasting.momentum())]
        springs = sum(int(x.sum()) for x in self.alive)
        return Measure(kinetic=self.kinetic, potential=self.potential(), gravitational=self._gravitational(),
                       momentum=tuple(float(x) for x in mom), objects=len(self.objs),
                       particles=sum(len(p) for p in self.obj_pids), springs=springs,
                       colliding_pairs=len(self.pairs[0]), affected=int(affected(self.cls).sum()))

    def frame_objects(self, full=False):
        """(name, colour, positions[, velocities, classes, ids]) per object in the list, from the arrays."""
        out = []
        for obj, pids in zip(self.objs, self.obj_pids):
            g = self.g_of_pid[pids]
            out.append((obj.name, obj.color, self.coasting.positions(g, self.q[:, g]).T)
                       + ((self.coasting.velocities(g, self.qd[:, g]).T, self.cls[g], pids) if full else ()))
        return out

    def collision_list(self):
        """The collision list of the last evaluation, as the linked engine's elements."""
        from ...voxels import CollisionElement
        self.sync()
        nodes = self.bridge.nodes
        elements = {}
        for a, b, d in zip(*self.pairs):
            pa, pb = nodes[int(self.pid_of[a])], nodes[int(self.pid_of[b])]
            key = (pa.obj.id, pb.obj.id)
            if key not in elements:
                elements[key] = CollisionElement(pa.obj, pb.obj)
            elements[key].pairs.append((pa, pb, float(d)))
        return list(elements.values())

    def mark_all_affected(self):
        self.settle()
        movable = ~self.obj_fixed[np.maximum(self.obj_of, 0)] & (self.obj_of >= 0)
        for c, to in AFFECTED_OF.items():
            self.cls[movable & (self.cls == c)] = to
        self._count_affected()

    def sync(self):
        self.settle()
        self.bridge.sync()

    def particle_state(self, pid):
        self.settle()
        g = self.g_of_pid[pid]
        return self.q[:, g].tolist(), self.qd[:, g].tolist()
