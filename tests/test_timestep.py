"""timestep.py (ch. 4): the halving rule (4.5) and the stability cap."""

import math

import pytest

from acme_classic.simulation import Simulation
from acme_classic import timestep
from acme_classic.timestep import SAFETY, TimestepInputs, choose_timestep, halving_rule, velocity_spread

from helpers import circle, parse, scene_text


def test_halving_rule_returns_the_first_t_that_fits():
    s, a, d_min, p = 3.0, 50.0, 0.2, 0.5
    t, trials = halving_rule(1.0, s, a, d_min, p)
    assert s * t + 0.5 * a * t * t < p * d_min                # (4.5) holds
    assert s * 2 * t + 0.5 * a * 4 * t * t >= p * d_min       # and t is the first halving that fits
    assert [tr[0] for tr in trials] == [1.0 / 2 ** i for i in range(len(trials))]


def test_stable_cap_and_where_it_applies():
    inputs = TimestepInputs(d_min=1.0, d_max=1.0, s_max=0.1, k_max=1.0, m_min=1.0, gravity=0.0,
                            omega2_max=1e6, springs_act=True)
    t, trials, why = choose_timestep(inputs, 1.0, 0.5, stable=True)
    assert t == pytest.approx(SAFETY * 2 / 1e3) and why == timestep.BY_CAP
    t_thesis, trials, why = choose_timestep(inputs, 1.0, 0.5, stable=False)
    assert t_thesis == 1.0 and why == timestep.BY_RULE         # 0.1 < 0.5: the rule alone takes t = 1
    assert trials == [(1.0, 0.1, timestep.FITS)]
    # Nothing affected and the nearest contact 10 units away: no cap needed.
    far = TimestepInputs(1.0, 1.0, 0.1, 1.0, 1.0, 0.0, 1e6, springs_act=False, contact_gap=10.0)
    assert choose_timestep(far, 1.0, 0.5, stable=True)[0] == 1.0
    # A contact that could begin within the interval: halved until it cannot
    # (gap 0.02: s_max·t < 0.02 first at t = 1/8, above the cap 0.001) ...
    near = TimestepInputs(1.0, 1.0, 0.1, 1.0, 1.0, 0.0, 1e6, springs_act=False, contact_gap=0.02)
    t, trials, why = choose_timestep(near, 1.0, 0.5, stable=True)
    assert t == 0.125 and 0.1 * t < 0.02 <= 0.1 * 2 * t and why == timestep.WAITING
    # each trial carries its own verdict: the rule takes t = 1, a contact could begin, ...
    assert [(tr[0], tr[2]) for tr in trials] == [(1.0, timestep.NEAR), (0.5, timestep.NEAR), (0.25, timestep.NEAR),
                                                 (0.125, timestep.CLEAR)]
    # ... or, when the gap is tiny, until the cap (the first halving at or under it)
    touching = TimestepInputs(1.0, 1.0, 0.1, 1.0, 1.0, 0.0, 1e6, springs_act=False, contact_gap=1e-9)
    t, trials, _ = choose_timestep(touching, 1.0, 0.5, stable=True)
    cap = SAFETY * 2 / 1e3
    assert t == 2.0 ** -10 and t <= cap < 2 * t and 0.1 * t >= 1e-9
    assert trials[-1][2] == timestep.AT_CAP
    # and the frame boundary, last
    t, _, why = choose_timestep(far, 1.0, 0.5, stable=True, t_left=0.3)
    assert (t, why) == (0.3, timestep.BY_FRAME)


def test_velocity_spread_bounds_relative_speeds():
    vs = [(1.0, 0.0), (-1.0, 0.0), (0.0, 0.5)]
    s = velocity_spread(vs)
    true = max(math.dist(a, b) for a in vs for b in vs)
    assert true <= s <= math.sqrt(2) * true


def test_first_t_and_doubling():
    """t starts at the frame period (or 1), then twice the previous t."""
    text = scene_text([circle("a", (10, 20), 3, (1, 0), cells=6), circle("b", (30, 20), 3, (-1, 0), cells=6)],
                      frame_time=0.1)
    sim = Simulation(parse(text), classic=True)
    dt = sim.step(math.inf)
    assert dt == 0.1                       # 2 * 0.1 moves 0.2 < 0.5 * l = 0.5: no halving
    text = text.replace("frame_time 0.1", "interval 1")
    sim = Simulation(parse(text), classic=True)
    assert sim.step() == 0.125             # from 1: s_max = 2 and 2·t < p·l = 0.5 first holds at 1/8
    assert sim.state.t_next == 0.25              # the next interval starts from twice that


def test_the_starting_t_rule():
    """Twice the last interval's t; the first: the frame period, or 1 in interval mode."""
    assert timestep.starting_t(0.04) == 0.04
    assert timestep.starting_t(None) == 1.0
    assert timestep.starting_t(0.04, 0.003) == timestep.starting_t(None, 0.003) == 0.006
