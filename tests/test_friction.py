"""Friction (thesis ch. 7, future directions; ``friction.slip``): a tangential
spring on every pressing bumper, capped by Coulomb's law, at the contact
point.  Blocks slide to rest at μ·g, balls roll at (2/3)·g·sin θ (disc) and
(5/7)·g·sin θ (sphere) when tan θ < 3μ (3.5μ), slide when it is above that;
μ = 0 changes nothing; sliding never makes energy; momentum and angular
momentum are kept exactly; the scalar laws and their array twins agree bit
for bit.  (Both engines give the same frames with friction:
tests/test_engines.py, "2D friction" and "3D friction".)"""

import math

import numpy as np
import pytest

from acme_classic import friction
from acme_classic.simulation import Simulation

from friction_scenes import G, acceleration, block_scene, deceleration, resting, rolling, track
from helpers import circle, parse, scene_text


# -- the laws and their twins ---------------------------------------------------------

def test_slip_scalar_and_array_agree_bit_for_bit():
    rng = np.random.default_rng(5)
    for dim in (2, 3):
        k = 200
        xi, du = rng.normal(0, 0.01, (dim, k)), rng.normal(0, 0.01, (dim, k))
        n = rng.normal(size=(dim, k))
        n /= np.sqrt((n * n).sum(0))
        k_t, cap, c_t = rng.uniform(10, 100, k), rng.uniform(0, 1, k), rng.uniform(0, 5, k)
        cap[:50] = 1e-9                                       # slipping
        cap[50:100] = 1e9                                     # sticking
        xa, fa, ea = friction.slip_array(xi, du, n, k_t, cap, c_t)
        for j in range(k):
            xs, fs, es = friction.slip(list(xi[:, j]), list(du[:, j]), list(n[:, j]), k_t[j], cap[j], c_t[j])
            assert list(xa[:, j]) == xs and list(fa[:, j]) == fs and ea[j] == es
        size = np.sqrt((fa * fa).sum(0))
        assert np.all(size <= cap * (1 + 1e-12))             # Coulomb: |f| ≤ μ|F_n|
        assert np.allclose((xa * n).sum(0), 0, atol=1e-15)    # the stretch lies in the tangent plane


def test_dashpot_gives_the_bumper_its_restitution_and_agrees_with_its_twin():
    k_t, mass = np.array([50.0, 80.0, 120.0]), np.array([0.01, 0.02, 0.5])
    for e in (1.0, 0.8, 0.3):
        kc, ke = np.full(3, 100.0), np.full(3, 100.0 / e ** 2)
        arr = friction.dashpot_array(k_t, kc, ke, mass, 1e-3)
        for j in range(3):
            assert friction.dashpot(k_t[j], kc[j], ke[j], mass[j], 1e-3) == pytest.approx(arr[j], rel=1e-14, abs=0)
        # a particle of that mass on that spring and dashpot bounces back with e
        zeta = arr[0] * 1e-3 / (2 * math.sqrt(k_t[0] * mass[0]))
        assert math.exp(-math.pi * zeta / math.sqrt(1 - zeta * zeta)) == pytest.approx(e, rel=1e-12)
    assert friction.dashpot(50.0, 100.0, 200.0, 0.01, 0.0) == 0.0


def test_slip_sticks_stores_and_slides_at_the_cap():
    n = [0.0, 1.0]
    xi, f, e = friction.slip([0.0, 0.0], [0.01, 0.0], n, 100.0, 10.0)
    assert xi == [0.01, 0.0] and f == [-1.0, -0.0] and e == pytest.approx(0.005)      # sticks: f = −k_t·ξ
    xi, f, e = friction.slip(xi, [0.5, 0.3], n, 100.0, 10.0)                           # normal part ignored
    assert f == pytest.approx([-10.0, 0.0]) and xi == pytest.approx([0.1, 0.0])      # slides: |f| = cap
    xi, f, e = friction.slip(xi, [0.0, 0.0], [math.sqrt(0.5), math.sqrt(0.5)], 100.0, 10.0)
    assert math.hypot(*xi) < 0.1                                                      # turning only shortens it


def test_fit_weights_reproduce_a_linear_field_and_agree_with_their_twin():
    rng = np.random.default_rng(2)
    for dim in (2, 3):
        pts, w, target = rng.normal(size=(15, dim)), rng.uniform(0.1, 1, 15), rng.normal(size=dim)
        g = friction.fit_weights([list(p) for p in pts], list(w), list(target))
        assert sum(g) == pytest.approx(1.0, abs=1e-14)
        assert np.allclose(np.array(g) @ pts, target, atol=1e-13)                      # Σγ·x = target
        a, b = rng.normal(size=dim), rng.normal()
        assert np.array(g) @ (pts @ a + b) == pytest.approx(target @ a + b)           # linear fields exactly
        arr = friction.fit_weights_array(pts.T.copy(), np.zeros(15, np.int64), w, target[:, None])
        assert np.array_equal(arr, np.array(g))
        flat = pts.copy()
        flat[:, -1] = 0.0                                                              # points in a plane
        assert friction.fit_weights([list(p) for p in flat], list(w), list(target)) == pytest.approx(list(w / w.sum()))


# -- μ = 0: nothing changes; the frictionless block slides freely -------------------------

def test_mu_zero_changes_no_frame(tmp_path):
    plain = scene_text([circle("a", (14, 20), 4, (3, 0), cells=8), circle("b", (26, 20.4), 4, (-3, 0), cells=8)],
                       frames=5, frame_time=0.2, boundary="wall")
    zero = plain.replace("  cells 8\n", "  cells 8\n  friction 0\n")
    assert zero != plain
    for engine in ("numpy", "linked"):
        out = []
        for i, text in enumerate((plain, zero)):
            d = tmp_path / f"{engine}{i}"
            Simulation(parse(text), engine=engine).run(str(d))
            out.append({f.name: f.read_bytes() for f in d.iterdir() if f.name != "checkpoint.npz"})
        assert out[0] == out[1]


def test_frictionless_block_decelerates_less_than_two_percent_of_g():
    """The issue's block (e = 0.5, 12 cells) pushed at 4 along a fixed floor:
    the smoothed bumpers (``contact all``) have no corrugation to ride over;
    under the thesis's point bumpers (``contact peripheral``) it stops."""
    res, _ = track(block_scene(0.0, cells=12), 2.0, "block")
    assert deceleration(res) < 0.02 * G
    res, _ = track(block_scene(0.0, cells=12, extra="contact peripheral"), 1.0, "block")
    assert res[-1, 2] < 3.0                      # 1.56 measured: the lattice's corrugation, 0.16 g and more


# -- Coulomb: a sliding block ----------------------------------------------------------------

@pytest.mark.parametrize("cells", [12, 24])
def test_block_decelerates_at_mu_g_and_stops_where_kinematics_says(cells):
    mu, v0 = 0.3, 4.0
    res, _ = track(block_scene(mu, cells=cells), 2.0, "block")
    assert deceleration(res) == pytest.approx(mu * G, rel=0.05)
    travel = res[-1, 1] - res[0, 1]
    assert travel == pytest.approx(v0 ** 2 / (2 * mu * G), rel=0.05)
    assert abs(res[-1, 2]) < 0.05                # at rest, held by the sticking springs


def test_block_on_the_box_floor_decelerates_at_mu_g():
    """Walls take part the same way (``boundary wall``; μ the object's)."""
    text = """extents 0 0 40 10
boundary wall
gravity 0 -10
frames 100
frame_time 0.05
object block
  type polygon
  velocity 3 0
  mass 1
  youngs 2000
  restitution 0.5
  cells 12
  friction 0.4
  vertex 4 0.001
  vertex 10 0.001
  vertex 10 4.001
  vertex 4 4.001
end
"""
    res, _ = track(text, 1.0, "block")
    assert deceleration(res) == pytest.approx(0.4 * G, rel=0.05)


def test_sliding_never_makes_energy():
    """e = 0.5, μ = 0.3: kinetic + elastic (the tangential springs' included)
    + gravitational energy, after every interval, never above its lowest
    value so far (by more than rounding)."""
    energies = []
    res, sim = track(block_scene(0.3, cells=12), 1.6, "block", check=lambda s: energies.append(s.engine.energy()))
    e = np.array(energies)
    assert (e - np.minimum.accumulate(e)).max() < 1e-9 * e[0]
    assert e[-1] < e[0] - 0.9 * 0.5 * 4.0 ** 2          # the block's kinetic energy is gone
    assert res[-1, 2] < 0.05


# -- rolling and sliding down a ramp ---------------------------------------------------------

@pytest.mark.parametrize("dim,cells", [(2, 12), (2, 24), (3, 12)])
def test_ball_rolls_without_slipping_when_tan_theta_is_below_the_limit(dim, cells):
    theta, mu = 45.0, 0.8                 # tan θ = 1 < 3μ (disc), 3.5μ (sphere)
    res, _ = track(resting(theta, mu, cells, dim), 1.0, "ball")
    g_sin = G * math.sin(math.radians(theta))
    assert acceleration(res) == pytest.approx(rolling(dim) * g_sin, rel=0.10)
    late = res[:, 0] > 0.5
    assert np.median(res[late, 2] / res[late, 3]) == pytest.approx(3.0, rel=0.12)   # v = ωR: it rolls


def test_disc_slides_when_tan_theta_is_above_the_limit():
    theta, mu = 80.0, 0.8                 # tan θ = 5.7 > 3μ
    res, _ = track(resting(theta, mu, 24, 2), 0.8, "ball")
    th = math.radians(theta)
    assert acceleration(res) == pytest.approx(G * (math.sin(th) - mu * math.cos(th)), rel=0.05)
    assert res[-1, 2] > 1.3 * 3.0 * res[-1, 3]          # v > ωR: it slips


# -- conservation and the two engines ----------------------------------------------------------

def momenta(sim):
    p, l = np.zeros(3), np.zeros(3)
    for obj in sim.world.objects:
        m, x, v = sim.engine.object_state(obj)
        x3, v3 = np.zeros((len(m), 3)), np.zeros((len(m), 3))
        x3[:, :x.shape[1]], v3[:, :v.shape[1]] = x, v
        p += (m[:, None] * v3).sum(0)
        l += (m[:, None] * np.cross(x3, v3)).sum(0)
    return p, l


@pytest.mark.parametrize("engine", ["numpy", "linked"])
def test_friction_keeps_momentum_and_angular_momentum_every_interval(engine):
    """Two discs graze with μ = 0.5: friction spins them, and total momentum
    and angular momentum stay put after every interval (the friction force
    and its reaction act at one point, the contact)."""
    text = scene_text([circle("a", (14, 20), 4, (3, 0), cells=8, friction=0.5),
                       circle("b", (26, 22.5), 4, (-3, 0), cells=8, friction=0.5)], frames=2, frame_time=1.4)
    sim = Simulation(parse(text), engine=engine)
    p0, l0 = momenta(sim)
    worst = 0.0
    while sim.state.time < 1.4:
        sim.step()
        p, l = momenta(sim)
        worst = max(worst, float(np.abs(p - p0).max()), float(np.abs(l - l0).max()) / abs(l0[2]))
    assert worst < 1e-10
    m, x, v = sim.engine.object_state(sim.world.objects.head)
    r, u = x - x.mean(0), v - v.mean(0)
    spin = (r[:, 0] * u[:, 1] - r[:, 1] * u[:, 0]).sum() / (r * r).sum()
    assert abs(spin) > 0.05                                 # friction turned them (μ = 0: 0)


def test_the_thesis_contact_ignores_friction_and_says_so(tmp_path):
    """``contact peripheral`` (the thesis's contact, as ``--classic`` restores
    it) is frictionless: a scene with μ gives the frames of the same scene
    without it, and one warning.  (Under the whole of ``--classic`` this scene
    is unstable: the 1991 timestep and integrator.)"""
    def short(mu):                    # the block dropped from higher: the 1991 cutter's objects are bigger
        return (block_scene(mu, cells=6).replace("frames 1000\nframe_time 0.05", "frames 6\nframe_time 0.1")
                .replace(" 2.001", " 3.5").replace(" 6.001", " 7.5"))
    out = []
    for i, t in enumerate((short(0.3), short(0.0))):
        said = []
        sim = Simulation(parse(t), engine="numpy", methods={"contact": "peripheral"}, warn=said.append)
        d = tmp_path / str(i)
        sim.run(str(d))
        out.append(({f.name: f.read_bytes() for f in d.iterdir() if f.name != "checkpoint.npz"}, said))
    assert out[0][0] == out[1][0]
    assert len(out[0][1]) == 1 and "friction ignored" in out[0][1][0] and not out[1][1]
    assert not Simulation(parse(short(0.3)), engine="numpy", classic=True).world.friction
