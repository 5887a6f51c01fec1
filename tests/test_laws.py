"""laws.py (ch. 5): every law's scalar form against its array twin, bit for
bit (the heapq pattern), and the laws themselves: the thesis's damping rule
is conservative, the hysteretic one loads, unloads and goes slack."""

import math

import numpy as np
import pytest

from acme_classic import laws
from acme_classic.engines.vector import compiled
from acme_classic.materials import lattice_constants, material_of


def edge_cases(n=4000, seed=7):
    """Random δ and δ_m, and the cases a law's branches turn on: δ_m = 0,
    δ = 0, δ = δ_m, a change of sign, the slack band."""
    rng = np.random.default_rng(seed)
    delta = np.concatenate([rng.normal(0, 0.1, n), [0.0, 0.0, 0.05, -0.05, 0.02, -0.02, 0.1, -0.1]])
    dm = np.concatenate([rng.normal(0, 0.1, n) * (rng.random(n) > 0.2), [0.0, -0.03, 0.05, -0.05, 0.05, -0.05, 0.0, 0.1]])
    return delta, dm


@pytest.mark.parametrize("e", [1.0, 0.8, 0.3])
def test_hysteretic_array_law_equals_the_scalar_one(e):
    delta, dm = edge_cases()
    kc, ke = 30.0, 30.0 / e ** 2
    t, new_dm, energy = laws.tension_hysteretic_array(delta, dm, kc, ke)
    for i in range(len(delta)):
        t_s, dm_s, e_s = laws.tension_hysteretic(float(delta[i]), float(dm[i]), kc, ke)
        assert (t[i], new_dm[i]) == (t_s, dm_s), (delta[i], dm[i])
        assert energy[i] == e_s
    # the in-place form the spring pass uses, with per-spring constants
    kcs = np.full(len(delta), kc)
    kes = np.full(len(delta), ke)
    t2, dm2 = np.empty(len(delta)), dm.copy()
    scratch = [np.empty(len(delta)) for _ in range(2)]
    laws.hysteretic_law(delta, dm2, kcs, kes, t2, *scratch)
    assert np.array_equal(t2, t) and np.array_equal(dm2, new_dm)


@pytest.mark.skipif(not compiled.AVAILABLE, reason="the compiled kernels need numba (pip install -e '.[fast]')")
@pytest.mark.parametrize("e", [1.0, 0.8, 0.3])
def test_compiled_laws_equal_the_scalar_ones(e):
    """The compiled loops call ``laws``' own functions compiled by numba: the
    same bits as the scalar forms, called one by one and inside the
    vectorised row loop of the spring pass (``compiled.springs._row``)."""
    from acme_classic.engines.vector.compiled import jit, springs
    delta, dm = edge_cases()
    kc, ke = 30.0, 30.0 / e ** 2
    for i in range(0, len(delta), 7):
        d, m = float(delta[i]), float(dm[i])
        assert jit.hysteretic_step(d, m, kc, ke) == laws.hysteretic_step(d, m, kc, ke)
        assert jit.tension_thesis(d, kc, ke) == laws.tension_thesis(d, kc, ke)
    # the row loop: springs along x from the origin to (r0 + δ, 0, 0) and random directions
    n = len(delta)
    rng = np.random.default_rng(5)
    r0 = 1.0
    u = rng.normal(size=(3, n))
    u /= np.sqrt((u * u).sum(axis=0))
    x0 = rng.normal(size=(3, n))
    x1 = x0 + u * (r0 + delta)
    alive = rng.random(n) > 0.1
    aff = np.zeros(n + 1, bool)
    row_dm = dm.copy()
    F = np.zeros((5, n))
    springs._row(alive, aff[:n], aff[1:], x0[0], x0[1], x0[2], x1[0], x1[1], x1[2], row_dm, F, kc, ke, r0, True, n)
    for i in range(n):
        dx, dy, dz = (float(x1[c, i] - x0[c, i]) for c in range(3))
        dist = math.sqrt(dx * dx + dy * dy + dz * dz)
        t, new = laws.hysteretic_step(dist - r0, float(dm[i]), kc, ke)
        if alive[i]:
            assert (F[3, i], row_dm[i], F[4, i]) == (t * t, new, dist), i
            assert F[0, i] == t / dist * dx
        else:                                      # not worked: no force, δ_m kept
            assert (F[0, i], F[3, i], row_dm[i], F[4, i]) == (0.0, 0.0, dm[i], r0)
    for fraction in (0.1, 0.05):
        d, rest, rest0 = 1.1, 1.0, 1.0
        assert jit.breaks(d, rest0, fraction) == laws.breaks(d, rest0, fraction)
        for plastic in (False, True):
            assert jit.dents(d, rest, rest0, fraction, plastic) == laws.dents(d, rest, rest0, fraction, plastic)
            assert jit.dented(d, rest, rest0, fraction, plastic) == laws.dented(d, rest, rest0, fraction, plastic)


def test_thesis_array_law_equals_the_scalar_one():
    delta, _ = edge_cases()
    kc, ke = 30.0, 30.0 / 0.64
    t, energy = laws.tension_thesis_array(delta, kc, ke)
    for i in range(len(delta)):
        t_s, e_s = laws.tension_thesis(float(delta[i]), kc, ke)
        assert t[i] == t_s
        assert energy[i] == pytest.approx(e_s, rel=1e-15, abs=1e-300)   # ½·T·δ against ½·k·δ²


def test_thresholds_and_series_arrays_equal_the_scalar_ones():
    rng = np.random.default_rng(3)
    rest0 = rng.uniform(0.5, 2.0, 3000)
    d = rest0 * rng.uniform(0.7, 1.3, 3000)
    d[:4] = rest0[:4] * np.array([1.1, 0.9, 1.1000000001, 1.0])      # on and just past the threshold
    rest = rest0 * rng.uniform(0.9, 1.1, 3000)
    for fraction in (0.1, 0.05):
        br = laws.breaks(d, rest0, fraction)           # one function for both engines: arrays and numbers
        assert br.dtype == bool and br.shape == d.shape and br[2] and not br[3]
        for i in range(len(d)):
            assert br[i] == laws.breaks(float(d[i]), float(rest0[i]), fraction)
        for plastic in (False, True):
            dn = laws.dents_array(d, rest, rest0, fraction, plastic)
            new_rest, new_dm = laws.dented_array(d, rest, rest0, fraction, plastic)
            for i in range(len(d)):
                assert dn[i] == laws.dents(float(d[i]), float(rest[i]), float(rest0[i]), fraction, plastic)
                assert (new_rest[i], new_dm[i]) == laws.dented(float(d[i]), float(rest[i]), float(rest0[i]),
                                                               fraction, plastic)
            if plastic:      # the plastic spring stays at its yield stretch, pulled either way
                assert np.allclose(np.abs(d - new_rest), fraction * rest0)
    ka, kb = rng.uniform(1, 100, 100), rng.uniform(1, 100, 100)
    s = laws.series(ka, kb)
    assert all(s[i] == laws.series(float(ka[i]), float(kb[i])) for i in range(100))


def test_tension_dispatch_and_energy():
    assert laws.tension(-0.5, 0.3, 2.0, 8.0, hysteretic=False) == (-1.0, 0.3, 0.25)     # δ_m untouched
    assert laws.tension(-0.5, 0.0, 2.0, 8.0, hysteretic=True)[:2] == (-1.0, -0.5)
    assert laws.spring_energy(-1.0, -1.0, 1.0, 4.0, True) == pytest.approx(0.125)


def test_thesis_law_is_piecewise_linear_and_conservative():
    kc, ke = 2.0, 8.0
    assert laws.tension_thesis(-0.5, kc, ke) == (-1.0, 0.25)        # compressed: k_comp
    assert laws.tension_thesis(0.5, kc, ke) == (4.0, 1.0)           # extended: k_extn (5.9)
    # a load-unload cycle along the same path returns all the work: no loss
    work, prev = 0.0, 0.0
    path = [i / 1000 for i in range(1001)] + [1 - i / 1000 for i in range(1001)]
    for x in path[1:]:
        work += 0.5 * (laws.tension_thesis(prev, kc, ke)[0] + laws.tension_thesis(x, kc, ke)[0]) * (x - prev)
        prev = x
    assert abs(work) < 1e-12


def walk(path, kc, ke):
    """Drive a hysteretic spring along ``path``; returns [(δ, T)], final δ_m."""
    dm, out = 0.0, []
    for d in path:
        t, dm, _ = laws.tension_hysteretic(d, dm, kc, ke)
        out.append((d, t))
    return out, dm


def test_hysteretic_loading_unloading_slack():
    kc, e = 1.0, 0.5
    ke = kc / e ** 2
    up = [-i / 100 for i in range(0, 101)]             # compress to δ_m = -1
    down = [-1 + i / 100 for i in range(1, 100)]       # back to -0.01
    trace, dm = walk(up + down, kc, ke)
    assert dm == -1.0
    assert trace[-1][1] == 0.0                               # near δ = 0 the spring is slack
    assert laws.tension_hysteretic(0.0, dm, kc, ke)[:2] == (0.0, 0.0)   # at δ = 0 δ_m resets
    assert all(t <= 0 for _, t in trace)                     # a compressed spring never pulls

    def force(d):
        return laws.tension_hysteretic(d, dm, kc, ke)[0]
    # unloading line: T = k_comp δ_m + k_extn (δ - δ_m), zero at δ_0 = δ_m (1 - e²) = -0.75
    assert force(-0.9) == pytest.approx(kc * -1 + ke * (-0.9 + 1))
    assert force(-0.8) == pytest.approx(kc * -1 + ke * 0.2)
    assert force(-0.7) == 0.0 and force(-0.3) == 0.0          # slack between δ_0 and 0
    # energy returned = T² / (2 k_extn): at the turning point (e² of the work put in)
    assert laws.spring_energy(-1.0, -1.0, kc, ke, True) == pytest.approx(0.5 * kc * e ** 2)


def test_hysteretic_reload_climbs_the_unloading_line():
    kc, ke = 1.0, 4.0
    _, dm = walk([-0.5, -1.0, -0.9], kc, ke)
    t, dm2, _ = laws.tension_hysteretic(-0.95, dm, kc, ke)
    assert dm2 == -1.0 and t == pytest.approx(-1.0 + 4.0 * 0.05)
    t, dm3, _ = laws.tension_hysteretic(-1.2, dm2, kc, ke)        # past δ_m: loads on
    assert dm3 == -1.2 and t == pytest.approx(-1.2)
    t, dm4, _ = laws.tension_hysteretic(0.3, dm3, kc, ke)         # past zero: loads afresh
    assert dm4 == 0.3 and t == pytest.approx(0.3)


def test_series():
    assert laws.series(2.0, 2.0) == 1.0 and laws.series(1.0, 3.0) == pytest.approx(0.75)


def test_material_record():
    """k = Y·l (5.1), k_extn = k/e² (5.9) per neighbour order, the bumper's k."""
    from acme_classic.scene import ObjectSpec
    spec = ObjectSpec(name="m", line=1, youngs=200.0, restitution=0.5, mass=1.0, dent=0.1, fracture=0.2)
    mat = material_of(spec, 0.25, 3, diagonal=True)
    assert mat.k_comp == lattice_constants(200.0, 0.25, 3, True)
    assert mat.k_extn == {order: k / 0.25 for order, k in mat.k_comp.items()}
    assert (mat.bumper_comp, mat.bumper_extn) == (50.0, 200.0)
    assert mat.k_max == max(mat.k_extn.values()) and (mat.dent, mat.fracture) == (0.1, 0.2)
