"""Scenes for friction (``friction.slip``), shared by tests/test_friction.py
and tools/friction_report.py: a block sliding on a fixed floor, a ball on a
ramp, and what to measure in them.

The ramp is the floor with gravity turned by θ (g = g·(sin θ, −cos θ)): in
the ramp's own frame that is exactly a ramp of angle θ, and the floor's
lattice stays aligned with its surface (a lattice cut at an angle has a
staircase surface, which a ball would roll over as over cobbles).
"""

import math

import numpy as np

from acme_classic.simulation import Simulation

from helpers import parse

G = 10.0


def _object(name, kind, youngs, e, cells, mu, shape, mass=1, color="200 50 50", more=""):
    """One object block; ``shape`` its shape lines, ``more`` other attribute lines."""
    friction = f"  friction {mu}\n" if mu else ""
    return (f"object {name}\n  type {kind}\n{more}  color {color}\n  mass {mass}\n  youngs {youngs}\n"
            f"  restitution {e}\n  cells {cells}\n{friction}{shape}end\n")


def _lines(key, points):
    return "".join(f"  {key} {' '.join(str(x) for x in p)}\n" for p in points)


def _floor(kind, youngs, e, cells, mu, shape):
    return _object("floor", kind, youngs, e, cells, mu, shape, mass=10, color="120 120 120", more="  fixed yes\n")


def block_scene(mu=0.0, cells=12, e=0.5, v0=4.0, youngs=2000, extra=""):
    """The issue's block: 6×4 (``cells`` across its 6), pushed at ``v0`` along
    a fixed 60-long floor of the same spacing (10·cells cells), gravity 10."""
    floor = _floor("polygon", youngs, e, 10 * cells, mu, _lines("vertex", [(2, 0), (62, 0), (62, 2), (2, 2)]))
    block = _object("block", "polygon", youngs, e, cells, mu,
                    _lines("vertex", [(4, 2.001), (10, 2.001), (10, 6.001), (4, 6.001)]), more=f"  velocity {v0} 0\n")
    return f"extents 0 0 64 20\nframes 1000\nframe_time 0.05\ngravity 0 {-G}\n{extra}\n{floor}{block}"


def ramp_scene(theta_deg, mu, cells, dim=2, radius=3.0, youngs=2000, e=0.8, length=30.0, drop=None):
    """A disc (2D) or sphere (3D) of ``radius`` on a fixed floor, gravity
    turned by θ; ``drop``: the ball's lowest particles start this far above
    one d_t from the floor's top ones (None: a spacing, see ``resting``)."""
    th = math.radians(theta_deg)
    l = 2 * radius / cells
    lift = 1 + radius + (l if drop is None else drop)
    gravity = f"gravity {G * math.sin(th)} {-G * math.cos(th)}" + (" 0" if dim == 3 else "")
    head = f"frames 1000\nframe_time 0.05\n{gravity}\n"
    fc = int(round(length / l))
    if dim == 2:
        floor = _floor("polygon", youngs, e, fc, mu,
                       _lines("vertex", [(2, -1), (length + 2, -1), (length + 2, 1), (2, 1)]))
        ball = _object("ball", "circle", youngs, e, cells, mu, f"  center 6 {lift}\n  radius {radius}\n")
        return f"extents 0 -3 {length + 4} 12\n{head}{floor}{ball}"
    w = 2 * radius + 4 * l
    verts = [(2, -1, 0), (length + 2, -1, 0), (length + 2, 1, 0), (2, 1, 0),
             (2, -1, w), (length + 2, -1, w), (length + 2, 1, w), (2, 1, w)]
    faces = [(1, 2, 3, 4), (5, 8, 7, 6), (1, 5, 6, 2), (2, 6, 7, 3), (3, 7, 8, 4), (4, 8, 5, 1)]
    floor = _floor("mesh", youngs, e, fc, mu, _lines("vertex", verts) + _lines("face", faces))
    ball = _object("ball", "sphere", youngs, e, cells, mu, f"  center 6 {lift} {w / 2}\n  radius {radius}\n")
    return f"extents 0 -3 -1 {length + 4} 12 {w + 1}\n{head}{floor}{ball}"


def resting(theta_deg, mu, cells, dim=2, **kw):
    """``ramp_scene`` with the ball's lowest particles exactly d_t above the
    floor's top ones (touching, nothing pressed), found by building it once."""
    radius = kw.get("radius", 3.0)
    l = 2 * radius / cells
    sim = Simulation(parse(ramp_scene(theta_deg, mu, cells, dim, **kw)), engine="numpy")
    eng = sim.engine
    ball = [i for i, o in enumerate(eng.objs) if o.name == "ball"][0]
    b = np.flatnonzero(eng.obj_of == ball)
    f = np.flatnonzero((eng.obj_of >= 0) & (eng.obj_of != ball))
    gap = eng.q[1, b].min() - eng.q[1, f].max()
    return ramp_scene(theta_deg, mu, cells, dim, drop=l - (gap - sim.world.d_t * (1 + 1e-6)), **kw)


def track(text, t_end, name, engine="numpy", every=0.02, check=None):
    """Step a scene to ``t_end``; every ``every`` of time record (t, centre
    x, its velocity, ω about z, centre y) of object ``name``.  ``check(sim)``
    is called after every interval."""
    sim = Simulation(parse(text), engine=engine)
    eng = sim.engine
    obj = [o for o in sim.world.objects if o.name == name][0]
    out, next_t = [], 0.0
    while sim.state.time < t_end:
        sim.step()
        if check is not None:
            check(sim)
        if sim.state.time >= next_t - 1e-12:
            m, x, v = eng.object_state(obj)
            M = m.sum()
            c = (m[:, None] * x).sum(0) / M
            vc = (m[:, None] * v).sum(0) / M
            r, u = x - c, v - vc
            lz = (m * (r[:, 0] * u[:, 1] - r[:, 1] * u[:, 0])).sum()
            iz = (m * (r[:, 0] ** 2 + r[:, 1] ** 2)).sum()
            out.append((sim.state.time, c[0], vc[0], -lz / iz, c[1]))
            next_t += every
    return np.array(out), sim


def deceleration(res, t0=0.3, v_min=0.3):
    """The block's deceleration: a straight line through v(t) while it slides."""
    sel = (res[:, 0] > t0) & (res[:, 2] > v_min)
    return -np.polyfit(res[sel, 0], res[sel, 2], 1)[0]


def acceleration(res, t0=0.2):
    """The ball's centre acceleration: a parabola through x(t) after t0."""
    sel = res[:, 0] >= t0
    return 2 * np.polyfit(res[sel, 0], res[sel, 1], 2)[0]


def rolling(dim):
    """a/(g sin θ) of a ball rolling without slipping: disc 2/3, sphere 5/7."""
    return 2 / 3 if dim == 2 else 5 / 7
