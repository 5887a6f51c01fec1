"""The 1991 failures, measured (the figures in docs/methods.md).

    python tools/methods_report.py [integrator damping timestep lattice contact separation]

Runs the same small experiments as tests/test_methods.py and
tests/test_contact.py and prints the numbers: the thesis integrator's
per-step energy factor, restitution of the two damping rules, the thesis
timestep against the stability bound on a stiff slow impact, the shear modes
of the two lattices, and the contact: the hollows point bumpers leave, the
issue's sphere pair at 16-40 cells and brittle circles under both contacts,
and the separation walks (Figure 6) on the shipped scenes' intact objects.
``contact`` takes several minutes (the 40-cell spheres).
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


def contact_report():
    import test_contact as tc
    for dim, hollow in ((2, (0.5,)), (3, (0.5, 0.5))):
        top = (0.0,) * (dim - 1)
        point = tc.rest_height(dim, top, tc.point_bumpers) - tc.rest_height(dim, hollow, tc.point_bumpers)
        smooth = tc.rest_height(dim, top, tc.smoothed) - tc.rest_height(dim, hollow, tc.smoothed)
        print(f"contact, {dim}D face at light load: a particle over a hollow sinks {point:.3f} l deeper than over a "
              f"particle with point bumpers, {abs(smooth):.3f} l with the smoothed surface")
    for method in ("peripheral", "all"):
        for cells in (16, 24, 32, 40):
            for e in (1.0, 0.8):
                text, l = tc.sphere_pair(cells, e=e, contact_method=method)
                sim = Simulation(parse(text), engine="numpy")
                e0, closest, touched, start = sim.engine.energy(), math.inf, False, time.perf_counter()
                while sim.state.time < 0.6:
                    sim.step()
                    pairs = sim.engine.measure().colliding_pairs
                    touched = touched or pairs > 0
                    if touched and sim.state.step % 5 == 0:
                        closest = min(closest, tc.closest_particles(sim.engine, l))
                    if touched and not pairs:
                        break
                eng = sim.engine
                va, vb = (float(np.average(eng.qd[0, eng.g_of_pid[p]])) for p in eng.obj_pids)
                parted = touched and not pairs
                print(f"contact {method:10} spheres {cells} cells e = {e}: {'parted' if parted else 'LOCKED'} at "
                      f"t = {sim.state.time:.3f}, restitution {(vb - va) / 52:.4f}, kinetic energy after "
                      f"{eng.measure().kinetic / e0:.3f}, closest approach {closest:.3f} l "
                      f"({time.perf_counter() - start:.0f} s)", flush=True)
    for method in ("peripheral", "all"):
        for v in (12, 20, 30):
            sim = Simulation(tc.brittle_pair(2, v, 14).scene, engine="numpy", methods={"contact": method})
            e0, worst, note = sim.engine.energy(), 0.0, ""
            try:
                while sim.state.time < 0.4:
                    sim.step()
                    worst = max(worst, sim.engine.energy() / e0)
            except UnstableError as exc:
                note = f"; exit 3 at step {exc.step} ({str(exc.message).split(':')[0]})"
            sizes = [o.n_particles for o in sim.world.objects]
            print(f"contact {method:10} brittle circles ±{v}: largest energy / start {worst:.4f}, "
                  f"{len(sizes)} objects, {sum(n for n in sizes if n < 5)} particles in pieces under 5{note}")


def separation_report():
    """Figure 6 on intact objects: how many peripheral particles each walk reaches."""
    from acme_classic.fracture import chain_count
    from acme_classic.model import build_world
    from acme_classic.scene import parse_scene
    for name in ("figure7_circles", "walk_circles", "polygons", "two_spheres_small"):
        scene = parse_scene(os.path.join(HERE, "..", "input", name + ".dat"))
        for springs, cutter in (("axial", "thesis"), ("diagonal", "thesis"), ("axial", "exact"), ("diagonal", "exact")):
            world = build_world(scene, {"springs": springs, "cutter": cutter})
            world.make_nodes()
            for obj in world.objects:
                thesis, _ = chain_count(obj, thesis=True)
                full, _ = chain_count(obj)
                print(f"separation {name:18} {obj.name:8} {springs:8} cutter {cutter:6}: thesis walk {thesis} of "
                      f"{obj.n_peripheral} peripheral particles ({'one piece' if thesis == obj.n_peripheral else 'BROKEN'}), "
                      f"full walk {full} of {obj.n_peripheral}")


if __name__ == "__main__":
    import numpy as np
    import time
    chosen = sys.argv[1:] or ["integrator", "damping", "timestep", "lattice", "contact", "separation"]
    for name in chosen:
        {"integrator": integrator, "damping": damping, "timestep": timestep, "lattice": lattice,
         "contact": contact_report, "separation": separation_report}[name]()
