"""Sleeping objects (acme_classic/sleep.py, ``sleep on``): an object whose
ringing has died down moves as one rigid body, costs no spring work, and
wakes on the next contact; what it does meanwhile matches ``sleep off``."""

import math

import numpy as np
import pytest

from acme_classic import sleep
from acme_classic.engines.vector import compiled
from acme_classic.simulation import Simulation

from helpers import circle, parse, scene_text
from test_engines import sphere


def hit_and_hit_again(sleep_mode, engine="numpy", kernels=None):
    """B (from the left at 4) hits A at rest (e = 0.5): A flies right, rings
    down and, far away, strikes a fixed disc C; B flies on the other way."""
    objs = [circle("b", (12, 20), 3, (4, 0), cells=8, youngs=40, restitution=0.5),
            circle("a", (20, 20), 3, (0, 0), cells=8, youngs=40, restitution=0.5),
            circle("c", (62, 20), 3, (0, 0), cells=8, youngs=40, restitution=0.5, fixed="yes")]
    text = scene_text(objs, extents=(0, 0, 80, 40), frames=61, frame_time=0.25, sleep=sleep_mode)
    return Simulation(parse(text), engine=engine, kernels=kernels)


def run_frames(sim):
    """Positions of every object per frame, and per frame (sleeping particles,
    colliding pairs, momentum of the movable objects)."""
    frames, info = [], []
    for number in range(sim.frames):
        if number:
            sim.advance_frame(number)
        frames.append({name: np.array(pos) for name, _, pos in sim.engine.frame_objects()})
        m = sim.engine.measure()
        info.append((sim.engine.sleeping_particles(), m.colliding_pairs, np.array(m.momentum)))
    return frames, info


def object_velocity(sim, name):
    _, _, v = sim.engine.object_state(next(o for o in sim.world.objects if o.name == name))
    return v.mean(0)


@pytest.fixture(scope="module")
def runs():
    out = {}
    for mode in ("on", "off"):
        sim = hit_and_hit_again(mode)
        out[mode] = (sim,) + run_frames(sim)
    return out


def test_a_struck_object_falls_asleep_and_matches_sleep_off_until_it_wakes(runs):
    sim_on, frames_on, info_on = runs["on"]
    sim_off, frames_off, info_off = runs["off"]
    l = sim_on.world.objects.head.spacing
    asleep = [n for n, (s, _, _) in enumerate(info_on) if s]
    assert asleep, "nothing fell asleep"
    second = next(n for n in range(asleep[0], len(info_on)) if info_on[n][1])      # A reaches C
    assert asleep[0] < second - 4
    for n in range(second):                                   # until A would have woken
        for name in ("a", "b"):
            assert np.abs(frames_on[n][name] - frames_off[n][name]).max() < 1e-3 * l, (n, name)
    assert sim_on.state.step < 0.7 * sim_off.state.step       # asleep, it costs few intervals


@pytest.mark.skipif(not compiled.AVAILABLE, reason="the compiled kernels need numba (pip install -e '.[fast]')")
def test_the_compiled_kernels_sleep_and_wake_as_the_numpy_passes(runs):
    """The compiled path measures the motion in its kick; a sleeping object's
    velocities are set after it, so the measure must be taken again."""
    _, frames_np, info_np = runs["on"]
    sim = hit_and_hit_again("on", kernels="compiled")
    assert sim.engine.kernels == "compiled"
    frames_c, info_c = run_frames(sim)
    assert [s for s, _, _ in info_c] == [s for s, _, _ in info_np] and any(s for s, _, _ in info_c)
    assert [p for _, p, _ in info_c] == [p for _, p, _ in info_np]
    diffs = [max(float(np.abs(fc[k] - fn[k]).max()) for k in fn) for fc, fn in zip(frames_c, frames_np)]
    woken = next(n for n in range(1, len(info_c)) if 0 < info_c[n][0] < info_c[n - 1][0])
    assert max(diffs[:woken]) < 1e-9, diffs[:woken]
    assert max(diffs) < 1e-7, diffs      # rounding grows through the second impact (as between the engines)


def test_the_collision_after_waking_matches_sleep_off(runs):
    (sim_on, _, info_on), (sim_off, _, _) = runs["on"], runs["off"]
    assert info_on[-1][1] == 0                                 # A bounced off C and left
    v_on, v_off = object_velocity(sim_on, "a"), object_velocity(sim_off, "a")
    assert v_on[0] < 0 and v_off[0] < 0
    assert v_on[0] == pytest.approx(v_off[0], rel=0.01)       # the same restitution to 1%


def test_momentum_is_kept_through_sleep_and_the_dropped_energy_is_below_tolerance(runs):
    sim, _, info = runs["on"]
    first = next(n for n, (_, pairs, _) in enumerate(info) if pairs)
    second = next(n for n in range(first + 10, len(info)) if info[n][1])
    for n in range(second):
        assert np.abs(info[n][2] - info[0][2]).max() < 1e-9 * 8     # B's 4 + nothing from C before A meets it
    tolerances = []
    for obj in sim.world.objects:
        if not obj.fixed:
            m, x, _ = sim.engine.object_state(obj)
            tolerances.append(sleep.tolerance(obj, float(m.sum()), sleep.extent(x))[0])
    assert 0 < sim.state.sleep_dropped < 2 * sum(tolerances)   # each object fell asleep once at most twice


def spinner(dim, engine, sleep_mode="on"):
    if dim == 2:
        objs = [circle("s", (20, 20), 3, (0.5, 0), cells=8, youngs=200, restitution=0.5, spin=2)]
        text = scene_text(objs, extents=(0, 0, 200, 40), frames=2, frame_time=6.0, sleep=sleep_mode)
    else:
        objs = [sphere("s", (20, 20, 20), (0.5, 0, 0), cells=6, youngs=300, restitution=0.5, spin="0 0 2")]
        text = scene_text(objs, dim=3, extents=(0, 0, 0, 200, 40, 40), frames=2, frame_time=4.0, sleep=sleep_mode)
    return Simulation(parse(text), engine=engine)


def angular_momentum(m, x, v):
    r = x - (m[:, None] * x).sum(0) / m.sum()
    if x.shape[1] == 2:
        return np.array([(m * (r[:, 0] * v[:, 1] - r[:, 1] * v[:, 0])).sum()])
    return (m[:, None] * np.cross(r, v)).sum(0)


@pytest.mark.parametrize("dim", [2, 3])
def test_a_spinning_object_asleep_keeps_its_angular_momentum_and_shape(dim, engine):
    """A spinning lattice's ringing below its springs' peak load is elastic
    (hysteresis takes energy only past the peak), so it does not die down by
    itself within the default tolerance: put it to sleep by hand after 0.5 s."""
    sim = spinner(dim, engine)
    eng = sim.engine
    (obj,) = list(sim.world.objects)
    m, x0, v0 = eng.object_state(obj)
    L0, P0 = angular_momentum(m, x0, v0), (m[:, None] * v0).sum(0)
    while sim.state.time < 0.5 and not eng.sleeping_particles():
        sim.step()
    if not eng.sleeping_particles():                 # 2D: by hand (3D: it fell asleep by itself)
        dropped = eng.sleeper.fall_asleep(obj, sim.state.time)
        assert dropped == sim.state.sleep_dropped > 0
    m, x1, v1 = eng.object_state(obj)
    L1 = angular_momentum(m, x1, v1)
    assert np.abs(L1 - L0).max() < 1e-9 * np.abs(L0).max()      # kept across the fall into sleep
    assert np.abs((m[:, None] * v1).sum(0) - P0).max() < 1e-12
    shape = np.sqrt(((x1[:, None] - x1[None]) ** 2).sum(-1))
    steps = 10000 if engine == "numpy" and dim == 2 else 1000
    for _ in range(steps):
        eng.advance(1e-3, 1e-3)
    assert eng.sleeping_particles() == obj.n_particles           # nothing woke it
    m, x2, v2 = eng.object_state(obj)
    assert np.abs(angular_momentum(m, x2, v2) - L0).max() < 1e-9 * np.abs(L0).max()
    assert np.abs(np.sqrt(((x2[:, None] - x2[None]) ** 2).sum(-1)) - shape).max() < 1e-9   # rigid
    r1, r2 = x1 - x1.mean(0), x2 - x2.mean(0)
    k = int(np.argmax(r1[:, 0] ** 2 + r1[:, 1] ** 2))         # the particle farthest from the spin axis
    turned = math.atan2(r2[k, 1], r2[k, 0]) - math.atan2(r1[k, 1], r1[k, 0])
    expected = 2.0 * steps * 1e-3                             # ω = 2 for steps × 10⁻³
    assert math.cos(turned - expected) > 0.99, (turned, expected)   # it turned at the rate it spun


def test_sleep_off_and_classic_keep_every_affected_particle_affected():
    for methods in ({"sleep": "off"}, None):
        sim = spinner(2, "numpy", sleep_mode="off" if methods else "on")
        if methods is None:
            sim = Simulation(sim.scene, engine="numpy", classic=True)
        assert sim.engine.sleeper is None
        while sim.state.step < 30:
            sim.step()
        assert sim.engine.sleeping_particles() == 0 and sim.engine.measure().affected == sim.world.particle_count()


@pytest.mark.parametrize("engine_name", ["linked", "numpy"])
def test_momentum_and_angular_momentum_through_sleep_and_wake(engine_name):
    """B strikes A (e = 0.5, a little off centre); both ring down and fall
    asleep; D, coming the other way, wakes A.  Nothing is fixed and there are
    no walls, so the total momentum and angular momentum (about the origin)
    stay what they were, in every frame, asleep, awake and in between."""
    objs = [circle("b", (12, 20), 3, (4, 0), cells=8, youngs=40, restitution=0.5),
            circle("a", (20, 20.5), 3, (0, 0), cells=8, youngs=40, restitution=0.5),
            circle("d", (75, 20), 3, (-3, 0), cells=8, youngs=40, restitution=0.5)]
    sim = Simulation(parse(scene_text(objs, extents=(0, 0, 100, 40), frames=41, frame_time=0.25)), engine=engine_name)
    eng = sim.engine

    def totals():
        P, L = np.zeros(2), 0.0
        for obj in sim.world.objects:
            m, x, v = eng.object_state(obj)
            P += (m[:, None] * v).sum(0)
            L += float((m * (x[:, 0] * v[:, 1] - x[:, 1] * v[:, 0])).sum())
        return P, L

    P0, L0 = totals()
    slept, woke = False, False
    for number in range(1, sim.frames):
        sim.advance_frame(number)
        P, L = totals()
        assert np.abs(P - P0).max() < 1e-11 and abs(L - L0) < 1e-10 * 80, (number, P - P0, L - L0)   # |L_b| = 80
        asleep = {o.name for o in sim.world.objects if o.id in eng.sleeper.asleep}
        slept = slept or "a" in asleep
        woke = woke or (slept and "a" not in asleep)
    assert slept and woke


def stiff_pair():
    """Two stiff circles (radius 6, 8 cells, youngs 1e5, e = 1) meeting slowly
    (±0.5, v/c ≈ 5·10⁻⁴): their ringing after the contact is tiny in spacings
    (below the amplitude bound) and a good share of the scene's energy."""
    objs = [circle(name, (x, 20), 6, (v, 0), cells=8, youngs=1e5, restitution=1)
            for name, x, v in (("a", 20.0, 0.5), ("b", 32.75, -0.5))]
    return parse(scene_text(objs, extents=(0, 0, 80, 40), frames=21, frame_time=0.05))


def test_sleep_drops_no_more_than_its_energy_bound_and_stats_balance_with_dropped(tmp_path, monkeypatch):
    """With the amplitude bound alone both circles fall asleep 0.3 s after
    they meet and K + P ends 1.5% low; with the energy bound nothing that
    holds more than ``sleep.ENERGY`` of the energy is thrown away: in
    ``stats.csv`` kinetic + potential + dropped stays at the start's."""
    from acme_classic.frames import read_stats
    balance = {}
    for bound in ("amplitude only", "energy too"):
        if bound == "amplitude only":
            monkeypatch.setattr(sleep, "ENERGY", math.inf)
        else:
            monkeypatch.undo()
        sim = Simulation(stiff_pair(), engine="numpy")
        sim.run(str(tmp_path / bound.replace(" ", "_")))
        rows = read_stats(str(tmp_path / bound.replace(" ", "_")))
        e0 = rows[0]["kinetic"] + rows[0]["potential"]
        assert rows[-1]["dropped"] == pytest.approx(sim.state.sleep_dropped, rel=1e-9, abs=1e-300)
        balance[bound] = ([(r["kinetic"] + r["potential"]) / e0 for r in rows],
                          [(r["kinetic"] + r["potential"] + r["dropped"]) / e0 for r in rows], rows[-1]["dropped"] / e0)
    kp, kpd, dropped = balance["amplitude only"]
    assert kp[-1] < 0.99 and kpd[-1] == pytest.approx(1.0, abs=2e-3)      # what it threw away, counted
    kp, kpd, dropped = balance["energy too"]
    assert dropped <= 2 * sleep.ENERGY
    assert min(kpd) > 0.998 and max(kpd) < 1.002 and kp[-1] > 0.998


@pytest.mark.skipif(not compiled.AVAILABLE, reason="the compiled kernels need numba (pip install -e '.[fast]')")
@pytest.mark.parametrize("dim", [2, 3])
def test_the_compiled_sleep_check_weighs_what_rigid_motion_weighs(dim):
    """The compiled path's one-loop sums give the rigid motion and the
    internal energy ``sleep.rigid_motion`` gives from the gathered arrays."""
    if dim == 2:
        text = scene_text([circle("a", (20, 20), 4, (3, -1), cells=10, spin=0.7)], frames=3, frame_time=0.1)
    else:
        text = scene_text([sphere("a", (20, 20, 20), (3, -1, 0.5), cells=6, spin="0.2 -0.4 0.7")], dim=3,
                          frames=3, frame_time=0.1)
    sim = Simulation(parse(text), engine="numpy", kernels="compiled")
    for _ in range(5):
        sim.step()
    eng = sim.engine
    obj = next(iter(sim.world.objects))
    m, x, v = eng.object_state(obj)
    want = sleep.rigid_motion(m, x, v)
    M, size, got = eng.rigid_motion(obj)
    assert M == pytest.approx(float(m.sum()), rel=1e-14) and size == pytest.approx(sleep.extent(x), rel=1e-14)
    for a, b in zip(got[:5], want[:5]):
        assert np.allclose(a, b, rtol=1e-12, atol=1e-12)
    assert got[5] == pytest.approx(want[5], rel=1e-9)
    assert want[5] > 1e-6 * sleep.rigid_energy(M, want[1], want[2], want[4])   # a spinning, ringing object
