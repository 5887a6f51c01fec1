"""forces.py (ch. 5): the two spring laws, and the bumper spring in series."""

import pytest

from acme_classic.forces import series, spring_energy, tension_hysteretic, tension_thesis


def test_thesis_law_is_piecewise_linear_and_conservative():
    kc, ke = 2.0, 8.0
    assert tension_thesis(-0.5, kc, ke) == (-1.0, 0.25)        # compressed: k_comp
    assert tension_thesis(0.5, kc, ke) == (4.0, 1.0)           # extended: k_extn (5.9)
    # a load-unload cycle along the same path returns all the work: no loss
    work, prev = 0.0, 0.0
    path = [i / 1000 for i in range(1001)] + [1 - i / 1000 for i in range(1001)]
    for x in path[1:]:
        work += 0.5 * (tension_thesis(prev, kc, ke)[0] + tension_thesis(x, kc, ke)[0]) * (x - prev)
        prev = x
    assert abs(work) < 1e-12


def walk(path, kc, ke):
    """Drive a hysteretic spring along ``path``; returns [(δ, T)], final δ_m."""
    dm, out = 0.0, []
    for d in path:
        t, dm, _ = tension_hysteretic(d, dm, kc, ke)
        out.append((d, t))
    return out, dm


def test_hysteretic_loading_unloading_slack():
    kc, e = 1.0, 0.5
    ke = kc / e ** 2
    up = [-i / 100 for i in range(0, 101)]             # compress to δ_m = -1
    down = [-1 + i / 100 for i in range(1, 101)]       # back to 0
    trace, dm = walk(up + down, kc, ke)
    assert dm == -1.0
    assert trace[-1] == (0.0, 0.0) or abs(trace[-1][0]) < 1e-12
    assert all(t <= 0 for _, t in trace)                     # a compressed spring never pulls

    def force(d):
        return tension_hysteretic(d, dm, kc, ke)[0]
    # unloading line: T = k_comp δ_m + k_extn (δ - δ_m), zero at δ_0 = δ_m (1 - e²) = -0.75
    assert force(-0.9) == pytest.approx(kc * -1 + ke * (-0.9 + 1))
    assert force(-0.8) == pytest.approx(kc * -1 + ke * 0.2)
    assert force(-0.7) == 0.0 and force(-0.3) == 0.0          # slack between δ_0 and 0
    # energy returned = T² / (2 k_extn): at the turning point (e² of the work put in)
    assert spring_energy(-1.0, -1.0, kc, ke, True) == pytest.approx(0.5 * kc * e ** 2)


def test_hysteretic_reload_climbs_the_unloading_line():
    kc, ke = 1.0, 4.0
    _, dm = walk([-0.5, -1.0, -0.9], kc, ke)
    t, dm2, _ = tension_hysteretic(-0.95, dm, kc, ke)
    assert dm2 == -1.0 and t == pytest.approx(-1.0 + 4.0 * 0.05)
    t, dm3, _ = tension_hysteretic(-1.2, dm2, kc, ke)        # past δ_m: loads on
    assert dm3 == -1.2 and t == pytest.approx(-1.2)
    t, dm4, _ = tension_hysteretic(0.3, dm3, kc, ke)         # past zero: loads afresh
    assert dm4 == 0.3 and t == pytest.approx(0.3)


def test_series():
    assert series(2.0, 2.0) == 1.0 and series(1.0, 3.0) == pytest.approx(0.75)
