"""The four 1991 failures, measured (the figures in the README).

    python tools/methods_report.py

Runs the same small experiments as tests/test_methods.py and prints the
numbers: the thesis integrator's per-step energy factor, restitution of the
two damping rules, the thesis timestep against the stability bound on a
stiff slow impact, and the shear modes of the two lattices.
"""

import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:0] = [os.path.join(HERE, ".."), os.path.join(HERE, "..", "tests")]

from acme_classic.engines import make_engine                  # noqa: E402
from acme_classic.errors import UnstableError                 # noqa: E402
from acme_classic.simulation import Simulation                # noqa: E402
from helpers import bounce, parse                             # noqa: E402
from test_methods import STIFF, shear_history, spring_pair, stiffness_zero_modes   # noqa: E402


def integrator():
    for omega_t in (0.01, 0.1):
        world, omega = spring_pair(integrator="thesis", stretch=0.01)
        eng = make_engine("linked", world)
        e0 = eng.energy()
        steps = int(round(20 * 2 * math.pi / omega_t))
        for _ in range(steps):
            eng.advance(omega_t / omega)
        factor = math.exp(math.log(eng.energy() / e0) / steps)
        print(f"integrator thesis, ωt = {omega_t}: per-step energy factor 1 + {factor - 1:.4e} "
              f"(theory 1 + {omega_t ** 2 / 2:.4e}); over 10^4 steps x{factor ** 1e4:.3g}")
    world, omega = spring_pair(integrator="verlet", stretch=0.01)
    eng = make_engine("linked", world)
    e0, worst = eng.energy(), 0.0
    for _ in range(10000):
        eng.advance(0.01 / omega)
        worst = max(worst, abs(eng.energy() / e0 - 1))
    print(f"integrator verlet,  ωt = 0.01: largest energy error over 10^4 steps {worst:.2e}")


def damping():
    for e in (0.3, 0.5, 0.8, 0.95):
        v_in, thesis, _ = bounce("linked", 1.0, e, dt=4e-5, damping="thesis")
        v_in, hyst, _ = bounce("linked", 1.0, e, dt=4e-5, damping="hysteretic")
        print(f"bumper pair e = {e}: restitution thesis {thesis / -v_in:.7f}, hysteretic {hyst / -v_in:.7f}")


def timestep():
    sim = Simulation(parse(STIFF), methods={"timestep": "thesis"})
    step = None
    try:
        while sim.state.time < 40 and not sim.engine.measure().colliding_pairs:
            sim.step()
        for _ in range(100):
            sim.step()
    except UnstableError as exc:
        step = exc.step
    omega2 = sim.engine.timestep_inputs().omega2_max
    print(f"timestep thesis, stiff slow impact (v/c ~ 3e-6): the interval that began the contact had t = "
          f"{sim.state.dt:.3g}, {sim.state.dt / (2 / math.sqrt(omega2)):.0f}x the bound 2/ω_max; "
          + (f"unstable at step {step}" if step else "it did not blow up"))
    sim = Simulation(parse(STIFF))
    e0, worst = sim.engine.energy(), 0.0
    while sim.state.time < 40:
        sim.step(40 - sim.state.time)
        worst = max(worst, sim.engine.energy() / e0)
    print(f"timestep stable: completes in {sim.state.step} steps, largest energy / initial = {worst:.6f}")


def lattice():
    print(f"10x10 square lattice zero-stiffness modes: axial {stiffness_zero_modes(False)}, "
          f"diagonal {stiffness_zero_modes(True)}")
    axial, diagonal = shear_history("axial", "linked"), shear_history("diagonal", "linked")
    print(f"sheared by 0.1: axial shear stays in [{min(axial):.3f}, {max(axial):.3f}]; "
          f"diagonal comes back to {min(abs(s) for s in diagonal):.4f}")


if __name__ == "__main__":
    integrator()
    damping()
    timestep()
    lattice()
