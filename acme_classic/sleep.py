"""Sleeping objects (``sleep on``; beyond the thesis, as Box2D's islands
sleep): model no more than the scene needs.

The thesis works only *affected* particles (ch. 5, "Marking Newly Affected
Particles"), but once a particle is affected it stays so: two objects that
collided and parted go on costing every spring every interval while their
ringing dies down.  Under ``sleep on`` an object whose internal motion has
died down moves as one rigid body until something touches it:

* **Falling asleep.**  Every ``CHECK_EVERY`` intervals each awake, movable,
  affected object out of contact is split into its rigid motion and the rest
  (``rigid_motion``): centre of mass c, velocity V, angular momentum
  L = Σ m r × v, inertia I = Σ m (|r|² 1 − r rᵀ) (2D: Σ m |r|²), ω = I⁻¹ L,
  and the internal kinetic energy K_int = ½ Σ m |v − V − ω × r|².  An object
  whose K_int stays below the tolerance (``tolerance``)

      K_tol = ½ M (A · l · ω_f)²,   ω_f = π c / D,  c = l √(k / m),

  (M its mass, D its largest extent, c the lattice's wave speed, ω_f its
  fundamental vibration frequency, A = ``AMPLITUDE`` = 10⁻⁴: a vibration of
  amplitude 10⁻⁴ l has at most this kinetic energy) for ``WINDOW`` = 2
  fundamental periods on end (so the vibration's elastic half is small too)
  may be put to sleep.  The amplitude bound is set by the object's size and
  lattice, not by its kinetic energy: what sleeping gets wrong in the frames
  is a frozen vibration, which matters in spacings whatever the object's
  speed, and an object at rest must be able to sleep too.
* **The energy bound.**  In a stiff object a vibration of 10⁻⁴ l can hold a
  good share of the scene's energy (two circles of ``youngs 1e7`` meeting at
  10⁻⁵ c ring with 5–8% of it at that amplitude), and falling asleep throws
  the ringing's kinetic energy away.  So an object sleeps only when, through
  the window, K_int also stays below ``ENERGY`` = 10⁻⁴ of the scene's energy
  (kinetic + elastic, gravity left out: its zero is arbitrary) and, where the
  object moves, of its own rigid kinetic energy ½MV² + ½ω·L.
* **As it falls asleep** its velocities become the rigid field V + ω × r
  (momentum and angular momentum unchanged to rounding; the K_int dropped,
  below both bounds, is added to ``RunState.sleep_dropped``, ``dropped`` in
  docs/FORMATS.md, 'stats.csv'), its particles unaffected and its springs unworked; its shape
  at that instant is kept, so a spinning object keeps its centrifugal
  stretch.  The elastic energy frozen in that shape (``Engine.
  object_spring_energy``) is counted in ``potential`` while it sleeps, so
  kinetic + potential + dropped is the balance a user checks.
* **Asleep**, the object's particles are placed on its rigid motion every
  interval: c(τ) = c₀ + V τ + ½ g τ², positions c(τ) + R(τ) r₀, velocities
  V + g τ + ω × R(τ) r₀.  In 2D R(τ) turns by ω τ, exact; in 3D the body turns
  with ω = R I₀⁻¹ Rᵀ L (torque-free, L constant), one Rodrigues rotation per
  interval (exact for a spin about a principal axis).
* **Waking.**  A contact (a collision pair with another object, a fixed one
  or a wall) wakes it in the force evaluation that finds the contact, once
  the contacts are known and before the internal springs are worked (so its
  springs, and the frozen energy, are back in that evaluation), with every
  particle affected again, as it was (a turning object needs its
  springs at once to hold it together, as a spinning object starts).  Its
  springs' hysteretic memory δ_m is kept through the sleep (the numpy
  engine's spring pass leaves the δ_m of springs it does not work alone, as
  the linked engine does).

The engines keep the particle state; the ``Sleeper`` asks them for one
object's masses, positions and velocities (``Engine.object_state``), sets
them (``set_object_state``) and makes its particles unaffected
(``unaffect``).  Under ``sleep off`` and ``--classic`` nothing sleeps.
"""

import math

import numpy as np

CHECK_EVERY = 10          # intervals between checks of an awake object
AMPLITUDE = 1e-4          # vibration amplitude, in spacings, below which an object may sleep
ENERGY = 1e-4             # ... and the share of the scene's (and its own rigid) energy its ringing may hold
WINDOW = 2.0              # fundamental periods K_int must stay below the tolerance


def cross2(omega, r):
    """ω × r in the plane: ω (−r_y, r_x) for rows r."""
    return omega * np.stack([-r[:, 1], r[:, 0]], axis=1)


def rigid_motion(m, x, v):
    """(c, V, L, I, ω, K_int) of particles of masses m (n,), positions and
    velocities (n, dim): the rigid part of the motion and what is left.
    The sums over particles are contractions (Σ m r rᵀ, Σ m r uᵀ), so a
    check of a 100,000-particle object costs a few passes over it; they are
    ``einsum``'s, not BLAS's: a BLAS product leaves its threads spinning
    for a while afterwards, on the cores the compiled kernels run on.  (The
    compiled path makes the same sums in a loop: ``rigid_from_sums``.)"""
    M = float(m.sum())
    c = np.einsum("i,ij->j", m, x) / M
    V = np.einsum("i,ij->j", m, v) / M
    r = x - c
    u = v - V
    mr = r * m[:, None]
    S = np.einsum("ij,ik->jk", mr, r)     # Σ m r rᵀ
    A = np.einsum("ij,ik->jk", mr, u)     # Σ m r uᵀ
    L, I, omega, W = spin_of(S, A)
    rel = u - np.einsum("ij,kj->ik", r, W)       # u − ω × r
    k_int = 0.5 * float(np.einsum("i,ij,ij->", m, rel, rel))
    return c, V, L, I, omega, k_int


def spin_of(S, A):
    """From Σ m r rᵀ and Σ m r uᵀ: the angular momentum L, the inertia I,
    ω = I⁻¹ L and W, the matrix with W r = ω × r."""
    if S.shape[0] == 2:
        L = float(A[0, 1] - A[1, 0])
        I = float(S[0, 0] + S[1, 1])
        omega = L / I if I > 0 else 0.0
        return L, I, omega, np.array([[0.0, -omega], [omega, 0.0]])
    L = np.array([A[1, 2] - A[2, 1], A[2, 0] - A[0, 2], A[0, 1] - A[1, 0]])
    I = np.eye(3) * float(np.trace(S)) - S
    omega = inverse3(I) @ L if det3(I) > 0 else np.zeros(3)
    return L, I, omega, np.array([[0.0, -omega[2], omega[1]], [omega[2], 0.0, -omega[0]], [-omega[1], omega[0], 0.0]])


def extent(x):
    """The largest extent of positions (n, dim) along an axis."""
    return max(float(np.ptp(x[:, k])) for k in range(x.shape[1]))


def det3(M):
    """The determinant of a 3 × 3 matrix, by cofactors (LAPACK's, like BLAS's
    products, wakes threads that then spin on the compiled kernels' cores)."""
    (a, b, c), (d, e, f), (g, h, i) = np.asarray(M, dtype=np.float64).tolist()
    return a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)


def inverse3(M):
    """The inverse of a 3 × 3 matrix of determinant > 0, by its adjugate."""
    (a, b, c), (d, e, f), (g, h, i) = np.asarray(M, dtype=np.float64).tolist()
    adj = np.array([[e * i - f * h, c * h - b * i, b * f - c * e],
                    [f * g - d * i, a * i - c * g, c * d - a * f],
                    [d * h - e * g, b * g - a * h, a * e - b * d]])
    return adj / det3(M)


def tolerance(obj, M, size):
    """K_tol = ½ M (A·l·ω_f)², ω_f = π c / D, and the window 2·2π/ω_f;
    D the object's largest extent ``size`` (at least l)."""
    l = obj.spacing
    c = obj.wave_speed
    D = max(size, l)
    omega_f = math.pi * c / D
    return 0.5 * M * (AMPLITUDE * l * omega_f) ** 2, WINDOW * 2.0 * math.pi / omega_f


def rigid_energy(M, V, L, omega):
    """½MV² + ½ω·L: the kinetic energy of the rigid motion."""
    return 0.5 * M * float(np.dot(V, V)) + 0.5 * float(np.dot(np.atleast_1d(omega), np.atleast_1d(L)))


def rotation(axis_angle):
    """Rodrigues: the rotation matrix of the rotation vector ``axis_angle``."""
    angle = float(np.linalg.norm(axis_angle))
    if angle == 0.0:
        return np.eye(3)
    k = axis_angle / angle
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * (K @ K)


class Asleep:
    """One sleeping object's rigid motion since it fell asleep at ``t0``."""

    def __init__(self, t0, c, V, r0, L, I, omega, gravity, frozen=0.0):
        self.t0, self.c0, self.V, self.r0, self.L, self.omega = t0, c, V, r0, L, omega
        self.frozen = frozen              # elastic energy held in its shape
        self.g = gravity
        self.dim = r0.shape[1]
        if self.dim == 3:
            self.I0_inv = inverse3(I) if det3(I) > 0 else np.zeros((3, 3))
            self.R, self.t_R = np.eye(3), t0

    def arrays(self):
        """The arrays that say where it is (``restore`` takes them back)."""
        out = {"c0": self.c0, "V": self.V, "r0": self.r0, "L": np.atleast_1d(self.L),
               "omega": np.atleast_1d(self.omega), "g": self.g}
        if self.dim == 3:
            out.update(I0_inv=self.I0_inv, R=self.R)
        return {k: np.asarray(v, dtype=np.float64) for k, v in out.items()}

    def scalars(self):
        return {"t0": self.t0, "frozen": self.frozen, "t_R": getattr(self, "t_R", self.t0)}

    @classmethod
    def restore(cls, arrays, scalars):
        body = cls.__new__(cls)
        body.t0, body.frozen = scalars["t0"], scalars["frozen"]
        body.c0, body.V, body.r0, body.g = arrays["c0"], arrays["V"], arrays["r0"], arrays["g"]
        body.dim = body.r0.shape[1]
        if body.dim == 2:
            body.L, body.omega = float(arrays["L"][0]), float(arrays["omega"][0])
        else:
            body.L, body.omega = arrays["L"], arrays["omega"]
            body.I0_inv, body.R, body.t_R = arrays["I0_inv"], arrays["R"], scalars["t_R"]
        return body

    def at(self, t):
        """Positions and velocities (n, dim) at time t."""
        tau = t - self.t0
        c = self.c0 + self.V * tau + 0.5 * self.g * tau * tau
        V = self.V + self.g * tau
        if self.dim == 2:
            a = self.omega * tau
            cs, sn = math.cos(a), math.sin(a)
            r = np.stack([cs * self.r0[:, 0] - sn * self.r0[:, 1], sn * self.r0[:, 0] + cs * self.r0[:, 1]], axis=1)
            return c + r, V + cross2(self.omega, r)
        if t != self.t_R:                   # torque-free: L fixed, ω = R I0⁻¹ Rᵀ L
            omega = self.R @ (self.I0_inv @ (self.R.T @ self.L))
            self.R = rotation(omega * (t - self.t_R)) @ self.R
            self.t_R = t
        omega = self.R @ (self.I0_inv @ (self.R.T @ self.L))
        r = np.einsum("ij,kj->ik", self.r0, self.R)          # r0 Rᵀ (not BLAS: see rigid_motion)
        return c + r, V + np.cross(omega, r)


class Sleeper:
    """Puts objects to sleep, moves them, wakes them (the module docstring)."""

    def __init__(self, engine):
        self.engine = engine
        self.asleep = {}          # object id -> Asleep
        self.quiet_since = {}     # object id -> time since which K_int < K_tol
        self.steps = 0

    def sleeping_particles(self):
        return sum(obj.n_particles for obj in self.engine.world.objects if obj.id in self.asleep)

    def frozen_energy(self):
        """The elastic energy frozen in the shapes of the sleeping objects."""
        return sum(body.frozen for body in self.asleep.values())

    def record(self, st):
        """Write the sleeping objects and the quiet clocks into ``st`` (``state.State``)."""
        from .state import Asleep as Record
        st.asleep = [Record(oid, body.arrays(), body.scalars()) for oid, body in self.asleep.items()]
        st.quiet_since = dict(self.quiet_since)
        st.sleep_steps = self.steps

    def restore(self, st):
        self.asleep = {rec.oid: Asleep.restore(rec.arrays, rec.scalars) for rec in st.asleep}
        self.quiet_since = {int(k): v for k, v in st.quiet_since.items()}
        self.steps = st.sleep_steps

    def forget(self, obj):
        """``obj`` left the scene (it left the extents)."""
        self.asleep.pop(obj.id, None)
        self.quiet_since.pop(obj.id, None)

    def place(self, t):
        """Positions and velocities of every sleeping object at time t."""
        for obj in self.engine.world.objects:
            body = self.asleep.get(obj.id)
            if body is not None:
                x, v = body.at(t)
                self.engine.set_object_state(obj, x, v)

    def wake_touched(self):
        """Wake every sleeping object the last evaluation found in contact."""
        for obj, act in self.engine.activity():
            body = self.asleep.get(obj.id)
            if body is not None and (act.colliding or act.n_affected):
                del self.asleep[obj.id]
                self.engine.affect_all(obj)

    def check(self, t):
        """Every CHECK_EVERY intervals: put quiet objects to sleep; True if one fell asleep."""
        fell = False
        self.steps += 1
        if self.steps % CHECK_EVERY:
            return False
        live = {obj.id for obj in self.engine.world.objects}
        for key in [k for k in self.asleep if k not in live]:   # objects redefined since (a piece is new)
            del self.asleep[key]
        scene = None
        for obj, act in self.engine.activity():
            if obj.fixed or obj.id in self.asleep or not act.n_affected or act.colliding:
                self.quiet_since.pop(obj.id, None)
                continue
            M, size, motion = self.engine.rigid_motion(obj)
            k_tol, window = tolerance(obj, M, size)
            if scene is None:
                scene = self.engine.scene_energy()
            c, V, L, I, omega, k_int = motion
            own = rigid_energy(M, V, L, omega)
            if k_int >= k_tol or k_int >= ENERGY * scene or (own > 0.0 and k_int >= ENERGY * own):
                self.quiet_since.pop(obj.id, None)
                continue
            since = self.quiet_since.setdefault(obj.id, t)
            if t - since < window:
                continue
            del self.quiet_since[obj.id]
            self.fall_asleep(obj, t, motion=motion)
            fell = True
        return fell

    def fall_asleep(self, obj, t, x=None, motion=None):
        """Put ``obj`` to sleep now: its velocities become its rigid field
        (the internal kinetic energy dropped is counted), its particles
        unaffected.  ``x`` and ``motion`` (``rigid_motion``), if the caller
        has them.  Returns the energy dropped."""
        if x is None:
            m, x, v = self.engine.object_state(obj)
            if motion is None:
                motion = rigid_motion(m, x, v)
        c, V, L, I, omega, k_int = motion
        frozen = self.engine.object_spring_energy(obj)
        body = Asleep(t, c, V, x - c, L, I, omega, np.array(self.engine.world.gravity, dtype=np.float64), frozen)
        self.asleep[obj.id] = body
        self.engine.freeze_out(frozen)            # the last evaluation worked these springs: now they are frozen
        self.quiet_since.pop(obj.id, None)
        self.engine.state.sleep_dropped += k_int
        _, v_rigid = body.at(t)
        self.engine.set_object_state(obj, x, v_rigid)
        self.engine.unaffect(obj)
        return k_int
