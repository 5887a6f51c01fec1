"""The literal engine: one time interval of ACME, walking the linked lists.

This is the readable reference.  One interval, in the thesis's order:

1. **Timestep** (ch. 4): ``timestep.choose_timestep`` from d_min, d_max,
   s_max, k_max and m_min of the last force evaluation.
2. **Update** (5.5, 5.6): every movable particle, walked along its object's
   particle list.  ``integrator thesis``: p ← p + v·t + ½·a·t², v ← v + a·t.
   ``integrator verlet`` (velocity Verlet): the same position update, then
   v ← v + ½·a·t now and v ← v + ½·a_new·t after step 3.
3. **Forces at the new positions** (ch. 3 and 5): re-file peripheral
   particles in their voxel lists, build the collision list, then bumper
   forces on every colliding pair (5.2-5.4) and internal forces on every
   affected particle (5.7, 5.8); every acceleration is complete before any
   particle moves again.  Dents and fractures are checked on each spring as
   its length is measured (``fracture.SpringCheck``); objects that lost a
   spring are tested for separation and redefined (``fracture``).
4. **Marking newly affected particles** (ch. 5): neighbours of every
   affected particle are marked with the temporary classes, then the list is
   walked again to drop the temporary marks.

Deviation: the thesis integrator evaluates a(x_n) at the start of interval n;
here the evaluation at the end of interval n−1 is the same evaluation (same
positions), so both integrators share one loop.

Deviation (``integrator verlet``, the default): the thesis's update
(5.5)-(5.6) uses the acceleration at the start of the interval for the whole
velocity change; its amplification matrix for a spring has determinant
1 + (ω·t)²/2, so it gains energy every step at any t.  Velocity Verlet is the
same position update with the velocity change split over both ends of the
interval: symplectic, second order, energy bounded.
"""

import math

import numpy as np

from ... import laws, timestep
from ...nodes import empty_state, half_slots, nodes_record, restore_nodes, voxel_order
from ...classes import (AFFECTED_OF, INTERIOR, PERIPHERAL, RELEASED_OF, SETTLED_OF, TEMPORARY_OF, UNAFFECTED_OF,
                        affected, colliding, colliding_of, peripheral)
from ...fracture import SpringCheck, separate_broken_objects
from ...objects import count_springs
from ...observer import NULL
from ...state import Activity, ContactState, ForceSummary, Table
from ...voxels import CollisionList, detect_collisions, find_pairs
from ..base import Engine, Measure
from . import bumpers, forces


class LinkedEngine(Engine):
    """Steps the world by walking its object, particle and voxel lists."""

    name = "linked"
    BYTES_PER_PARTICLE = 3700      # measured on the 60-cell sphere pair (docs/performance.md)

    kernels, threads = "python", 1    # pure Python: it walks the lists

    def __init__(self, world, observer=NULL, precision="double", record=None, kernels=None, threads=None):
        if precision != "double":
            raise ValueError(f"precision {precision} is the numpy engine's (the linked engine is float64 throughout)")
        super().__init__(world, observer)
        if not world.has_nodes:
            world.make_nodes()
        self.bumper_state = {}          # (id_a, id_b) -> δ_m of a bumper spring (contact peripheral)
        self.young = {}                 # (id_a, id_b) -> rest length of a young bumper (contact peripheral)
        self.keys = {}                  # (id, body) -> (δ_m, offset) of a smoothed bumper (contact all)
        self.cores = {}                 # (id_a, id_b) -> (δ_m, rest) of a core bumper (contact all)
        self.wall_state = {}            # (id, axis, side) -> δ_m of a wall bumper
        self.slips = {}                 # (id, body) -> tangential stretch ξ of a smoothed bumper (friction)
        self.wall_slips = {}            # (id, axis, side) -> ξ of a wall bumper (friction)
        self.spring_check = SpringCheck(world, self.state)
        self.collisions = CollisionList()
        self.solution = None            # the smoothed bumpers' last ``bumpers.Solution`` (contact all)
        self.summary = None
        self.kinetic = 0.0
        self.s_max = 0.0
        self._activity = {}             # object id -> Activity
        self.n_ids = world.particle_count()    # particle ids 0 .. n_ids − 1, whatever leaves later
        if record is not None:
            self.restore(*record)
            return
        present = {}
        for obj in world.objects:
            self._count(obj)
            present[obj.body] = present.get(obj.body, 0) + sum(1 for _ in obj.springs())
        for obj in world.objects:       # a world handed over with springs already broken
            if present[obj.body] < count_springs(obj.grid, obj.directions):
                self.state.cracked.add(obj.body)
                self.spring_check.newly_cracked.add(obj.body)     # its overlaps store nothing
        self.measure_motion()
        self.evaluate()

    # -- the records (state.State, state.ContactState) ------------------------
    def record(self):
        w = self.world
        st = empty_state(self.n_ids, w.dim, len(half_slots(w)), self.hysteretic,
                                    any(obj.material.dent > 0 for obj in w.objects))
        nodes_record(w, st)
        for rec in st.objects:
            rec.colliding = self._activity[rec.oid].colliding
        st.summary = self.summary.to_json()
        st.events = self.spring_check.record()
        st.extra["voxels"] = voxel_order(w)
        if self.sleeper:
            self.sleeper.record(st)
        return st, self.contact_state()

    def contact_state(self):
        """The contacts' history as ``state.ContactState`` (its dicts, keyed alike)."""
        dim = self.world.dim
        tables = {"bumpers": Table.from_dict({k: (v,) for k, v in self.bumper_state.items()}, ("dm",), 2),
                  "young": Table.from_dict({k: (v,) for k, v in self.young.items()}, ("rest",), 2),
                  "smooth": Table.from_dict({k: (dm, off, tuple(self.slips.get(k, (0.0,) * dim)), float(k in self.slips))
                                             for k, (dm, off) in self.keys.items()}, ("dm", "offset", "xi", "held"), 2),
                  "cores": Table.from_dict(self.cores, ("dm", "rest"), 2),
                  "walls": Table.from_dict({k: (self.wall_state.get(k, 0.0), tuple(self.wall_slips.get(k, (0.0,) * dim)),
                                                float(k in self.wall_slips))
                                            for k in {**self.wall_state, **self.wall_slips}}, ("dm", "xi", "held"), 3)}
        return ContactState(tables)

    def restore(self, st, contact):
        """Take up the run ``st`` and ``contact`` record (a checkpoint)."""
        w = self.world
        restore_nodes(w, st)
        colliding = {rec.oid: rec.colliding for rec in st.objects}
        for obj in w.objects:
            self._count(obj)
            self._activity[obj.id].colliding = colliding[obj.id]
        self.summary = ForceSummary.from_json(st.summary)
        self.spring_check.restore(st.events)
        self.bumper_state = {k: v[0] for k, v in contact.table("bumpers").to_dict(("dm",)).items()}
        self.young = {k: v[0] for k, v in contact.table("young").to_dict(("rest",)).items()}
        smooth = contact.table("smooth").to_dict(("dm", "offset", "xi", "held"))
        self.keys = {k: (dm, off) for k, (dm, off, _, _) in smooth.items()}
        self.slips = {k: list(xi) for k, (_, _, xi, held) in smooth.items() if held}
        self.cores = contact.table("cores").to_dict(("dm", "rest"))
        walls = contact.table("walls").to_dict(("dm", "xi", "held"))
        self.wall_state = {k: dm for k, (dm, _, _) in walls.items()}
        self.wall_slips = {k: list(xi) for k, (_, xi, held) in walls.items() if held}
        if self.sleeper:
            self.sleeper.restore(st)
        self.measure_motion()

    def _count(self, obj, hit=False):
        """An object's activity from its particles' classes."""
        n = sum(1 for p in obj.particles() if affected(p.cls))
        hit = hit or any(colliding(p.cls) for p in obj.particles())
        self._activity[obj.id] = Activity(n, hit)

    def activity(self):
        return [(obj, self._activity[obj.id]) for obj in self.world.objects]

    # -- step 3: forces ----------------------------------------------------
    def evaluate(self, dt=0.0):
        """Accelerations of every particle at the current positions."""
        w = self.world
        g = w.gravity
        for obj in w.objects:
            if obj.fixed:
                continue
            for p in obj.particles():
                p.acc = list(g)
        for obj in w.objects:
            w.voxels.update(obj)
        broken, freed, newly_cracked = self.spring_check.take_events()
        summary = ForceSummary()
        if w.contact_all:
            self.collisions = self._smooth_contacts(summary, broken, newly_cracked, dt)
            self.observer.voxels(w)
            self.observer.collisions(w, self.collisions)
        else:
            self.collisions = detect_collisions(w.voxels, w.objects, w.d_t)
            self._young_pairs(freed)
            self.observer.voxels(w)
            self.observer.collisions(w, self.collisions)
            summary.contact_gap = self.collisions.gap - w.d_t
            bumpers.point_bumpers(self.collisions, w.d_t, self.hysteretic, self.bumper_state, self.young, summary)
        colliding = self.collisions.object_ids()
        if w.boundary == "wall":
            colliding |= bumpers.wall_forces(w.objects, w.lo, w.hi, w.d_t, self.hysteretic, self.wall_state, summary,
                                             self.wall_slips if w.friction else None, dt)
        for obj in w.objects:
            act = self._activity[obj.id]
            act.colliding = obj.id in colliding
        self.wake_touched()
        check = self.spring_check if self.spring_check.active else None
        for obj in w.objects:
            if not obj.fixed and self._activity[obj.id].springs_act:
                forces.internal_forces(obj, self.hysteretic, summary, check)
        self.summary = summary
        self.observer.forces(w, self, self.solution)
        if self.spring_check.pending:
            for piece in separate_broken_objects(w, self.spring_check, self.observer,
                                                  self.state.when(dt)):
                self._count(piece)

    def _smooth_contacts(self, summary, broken, newly_cracked, dt):
        """``contact all``: the smoothed bumpers, solved stage by stage
        (``bumpers.solve``) and applied, and the collision list of the pairs
        they push through."""
        w = self.world
        for p in w.particles():
            if colliding(p.cls):
                p.cls = RELEASED_OF[p.cls]
        pairs = find_pairs(w.voxels, w.voxels.clip, self.state.cracked)
        self.solution = bumpers.solve(pairs, w, (self.keys, self.cores, self.slips), (broken, newly_cracked),
                                      self.hysteretic, summary, dt)
        self.keys, self.cores, self.slips = self.solution.keys, self.solution.cores_kept, self.solution.slips
        elements = bumpers.apply(self.solution, summary)
        collisions = CollisionList()
        collisions.gap = min((d for a, b, d in pairs if a.obj.id != b.obj.id), default=w.voxels.clip)
        for (ida, idb), (oa, ob, found) in sorted(elements.items()):
            el = collisions.element(oa, ob)
            el.pairs.extend(found)
            for a, b, _ in found:
                for p in (a, b):
                    if not colliding(p.cls):
                        p.cls = colliding_of(peripheral(p.cls))
        return collisions

    def _young_pairs(self, freed):
        """``contact peripheral``: pairs an event (an exposed particle, a
        redefinition) let touch while closer than d_t get a young bumper
        whose rest length is their distance (``contact.young_rest``)."""
        if not freed:
            return
        for el in self.collisions:
            for a, b, d in el.pairs:
                if a.id not in freed and b.id not in freed:
                    continue
                (oa, pa), (ob, pb) = (freed.get(p.id, (p.obj.id, True)) for p in (a, b))
                if not (oa != ob and pa and pb):              # it could not touch before
                    self.young.setdefault((a.id, b.id) if a.id < b.id else (b.id, a.id), d)

    # -- step 2: the update (5.5)-(5.6) ------------------------------------
    def _update(self, dt, kick):
        half = 0.5 * dt * dt
        for obj in self.world.objects:
            if obj.fixed:
                continue
            for p in obj.particles():
                pos, vel, acc = p.pos, p.vel, p.acc
                for i in range(len(pos)):
                    pos[i] += vel[i] * dt + acc[i] * half
                    vel[i] += acc[i] * kick

    def _kick(self, kick):
        for obj in self.world.objects:
            if obj.fixed:
                continue
            for p in obj.particles():
                vel, acc = p.vel, p.acc
                for i in range(len(vel)):
                    vel[i] += acc[i] * kick

    # -- step 4: marking newly affected particles --------------------------
    def _mark_newly_affected(self):
        for obj in self.world.objects:
            act = self._activity[obj.id]
            if obj.fixed or not act.springs_act:
                continue
            for p in obj.particles():
                if affected(p.cls):
                    for q in p.neighbours:
                        if q is not None and q.cls in (PERIPHERAL, INTERIOR):
                            q.cls = TEMPORARY_OF[q.cls]
            count = 0
            for p in obj.particles():
                p.cls = SETTLED_OF.get(p.cls, p.cls)
                if affected(p.cls):
                    count += 1
            act.n_affected = count

    # -- measurements --------------------------------------------------------
    def measure_motion(self):
        """Kinetic energy, and s_max from the velocities (a fixed object's are 0)."""
        kinetic = 0.0
        # The box walls (``boundary wall``) are at rest, like a fixed object.
        velocities = [(0.0,) * self.world.dim] if self.world.boundary == "wall" else []
        for obj in self.world.objects:
            if obj.fixed:
                velocities.append((0.0,) * obj.dim)
                continue
            m = obj.particle_mass
            for p in obj.particles():
                v = p.vel
                kinetic += 0.5 * m * sum(x * x for x in v)
                velocities.append(v)
        self.kinetic = kinetic
        self.s_max = timestep.velocity_spread(velocities)

    def _gravitational(self):
        w = self.world
        if not any(w.gravity):
            return 0.0
        ref = w.gravity_reference()
        total = 0.0
        for obj in w.objects:
            if obj.fixed:
                continue
            m = obj.particle_mass
            for p in obj.particles():
                total += m * sum(g * (r - x) for g, r, x in zip(w.gravity, ref, p.pos))
        return total

    def mark_all_affected(self):
        for obj in self.world.objects:
            if not obj.fixed:
                for p in obj.particles():
                    p.cls = AFFECTED_OF.get(p.cls, p.cls)
                self._count(obj, self._activity[obj.id].colliding)

    # -- sleep.py's questions -------------------------------------------------------
    def object_state(self, obj):
        ps = list(obj.particles())
        return (np.full(len(ps), obj.particle_mass), np.array([p.pos for p in ps], dtype=np.float64),
                np.array([p.vel for p in ps], dtype=np.float64))

    def first_position(self, obj):
        return next((list(p.pos) for p in obj.particles()), None)

    def set_object_state(self, obj, x, v):
        for p, xi, vi in zip(obj.particles(), x.tolist(), v.tolist()):
            p.pos[:] = xi
            p.vel[:] = vi

    def object_spring_energy(self, obj):
        total = 0.0
        for s in obj.springs():
            d = math.dist(s.a.pos, s.b.pos)
            total += laws.spring_energy(d - s.rest, s.dm, s.k_comp, s.k_extn, self.hysteretic)
        return total

    def depart(self, obj):
        super().depart(obj)
        self._activity.pop(obj.id, None)

    def unaffect(self, obj):
        for p in obj.particles():
            p.cls = UNAFFECTED_OF.get(p.cls, p.cls)
        self._count(obj)

    def affect_all(self, obj):
        for p in obj.particles():
            p.cls = AFFECTED_OF.get(p.cls, p.cls)
        self._count(obj, self._activity[obj.id].colliding)

    def particle_state(self, pid):
        if not hasattr(self, "_by_id") or self._by_id_count != self.world.particle_count():
            self._by_id = {p.id: p for p in self.world.particles()}
            self._by_id_count = len(self._by_id)
        p = self._by_id[pid]
        return p.pos, p.vel

    def collision_list(self):
        """The collision list of the last force evaluation (ch. 3)."""
        return self.collisions

    def frame_objects(self, full=False):
        if not full:
            return [(obj.name, obj.color, [p.pos for p in obj.particles()]) for obj in self.world.objects]
        return [(obj.name, obj.color, [p.pos for p in obj.particles()], [p.vel for p in obj.particles()],
                 [p.cls for p in obj.particles()], [p.id for p in obj.particles()]) for obj in self.world.objects]

    def measure(self):
        w = self.world
        momentum = [0.0, 0.0, 0.0]
        springs = n_affected = particles = 0
        for obj in w.objects:
            particles += obj.n_particles
            m = obj.particle_mass
            for p in obj.particles():
                if affected(p.cls):
                    n_affected += 1
                for d, s in enumerate(p.springs):
                    if s is not None and s.a is p and s.da == d:
                        springs += 1
                if not obj.fixed:
                    for i, v in enumerate(p.vel):
                        momentum[i] += m * v
        return Measure(kinetic=self.kinetic, potential=self.potential(),
                       gravitational=self._gravitational(), momentum=tuple(momentum),
                       objects=len(w.objects), particles=particles, springs=springs,
                       colliding_pairs=self.collisions.pair_count(), affected=n_affected)
