"""settings.py: a run's settings from its flags and its scene, one precedence
for acme-sim, --plan, the editor, acme-sweep and Python."""

import dataclasses
import os

import pytest

from acme_classic import methods, simulation
from acme_classic.commands import plan
from acme_classic.commands.options import sim_parser
from acme_classic.commands.sim import main as sim_main
from acme_classic.engines.vector import compiled
from acme_classic.settings import NOT_SETTINGS, RunSettings
from acme_classic.simulation import Simulation, prepare

from helpers import circle, parse, scene_text

PAIR = [circle("a", (14, 20), 4, (2, 0), cells=6), circle("b", (26, 20), 4, (-2, 0), cells=6)]


def test_the_defaults_then_the_scene_then_the_flags():
    plain = RunSettings.from_scene(parse(scene_text(PAIR)))
    assert dict(plain.methods) == methods.defaults()
    assert (plain.frames, plain.interval, plain.frame_time) == (100, 1, None)
    assert (plain.engine, plain.kernels, plain.threads, plain.precision, plain.frame_data) == \
        ("numpy", None, None, "double", "positions")
    scene = parse(scene_text(PAIR, frames=7, frame_time=0.05, contact="peripheral"))
    said = RunSettings.from_scene(scene)
    assert (said.frames, said.frame_time, said.methods["contact"]) == (7, 0.05, "peripheral")
    flagged = RunSettings.from_scene(scene, {"frames": 3, "contact": "all", "engine": "linked", "threads": 2})
    assert (flagged.frames, flagged.methods["contact"], flagged.engine, flagged.threads) == (3, "all", "linked", 2)
    assert RunSettings.from_scene(scene, {"frames": None, "contact": None}) == said       # None: not given


def test_classic_then_a_single_method_flag_wins():
    scene = parse(scene_text(PAIR, integrator="thesis"))
    classic = RunSettings.from_scene(scene, {"classic": True, "springs": "diagonal"})
    assert dict(classic.methods) == dict(methods.classic(), springs="diagonal") and classic.classic
    # the scene's 'classic yes' is weaker than its own method lines, which are weaker than the flags
    scene = parse(scene_text(PAIR, classic="yes", contact="all"))
    assert RunSettings.from_scene(scene).methods["contact"] == "all"
    assert RunSettings.from_scene(scene, {"classic": True}).methods["contact"] == "peripheral"


def test_interval_and_frame_time_flags_choose_the_mode():
    by_time = parse(scene_text(PAIR, frame_time=0.1, interval=4))
    s = RunSettings.from_scene(by_time, {"interval": 9})
    assert (s.interval, s.frame_time) == (9, None)                       # frames by steps, not by time
    by_steps = parse(scene_text(PAIR, interval=4))
    s = RunSettings.from_scene(by_steps, {"frame-time": 0.2})           # the option's spelling works too
    assert (s.interval, s.frame_time) == (4, 0.2)
    s = RunSettings.from_scene(by_steps, {"--interval": 3, "--frame-time": 0.2})
    assert (s.interval, s.frame_time) == (3, None)                       # given both, --interval wins


def test_every_acme_sim_option_is_a_setting_or_said_not_to_be():
    """vars() of acme-sim's arguments is a flag set: an option added to the
    parser must be decided here (a setting, or in NOT_SETTINGS)."""
    args = sim_parser().parse_args(["scene.dat", "--frames", "4", "--contact", "peripheral", "--kernels", "numpy"])
    s = RunSettings.from_scene(parse(scene_text(PAIR)), vars(args))
    assert (s.frames, s.methods["contact"], s.kernels, s.checkpoint_every) == (4, "peripheral", "numpy", 60.0)
    settings = {f.name for f in dataclasses.fields(RunSettings)} - {"methods"}
    for dest in vars(args):
        assert dest in settings or dest in methods.METHODS or dest in NOT_SETTINGS, dest


def test_unknown_names_and_values_are_refused():
    scene = parse(scene_text(PAIR))
    with pytest.raises(ValueError, match="'fps' is not a run setting"):
        RunSettings.from_scene(scene, {"fps": 3})
    with pytest.raises(ValueError, match="contact must be one of peripheral, all, got 'some'"):
        RunSettings.from_scene(scene, {"contact": "some"})
    with pytest.raises(ValueError, match="engine must be one of numpy, linked, got 'gpu'"):
        RunSettings.from_scene(scene, {"engine": "gpu"})


def test_the_settings_are_frozen():
    s = RunSettings.from_scene(parse(scene_text(PAIR)))
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.frames = 3
    with pytest.raises(TypeError):
        s.methods["contact"] = "peripheral"


def test_a_simulation_from_settings_is_the_one_from_flags():
    scene = parse(scene_text(PAIR, frames=3, frame_time=0.1))
    settings = RunSettings.from_scene(scene, {"contact": "peripheral", "frames": 2})
    a = Simulation(scene, settings)
    b = Simulation(parse(scene_text(PAIR, frames=3, frame_time=0.1)), methods={"contact": "peripheral"}, frames=2)
    assert a.settings == b.settings and a.manifest() == b.manifest()
    assert (a.frames, a.methods["contact"], a.kernels) == (2, "peripheral", "numpy")
    for _ in range(3):
        assert a.step() == b.step()
    with pytest.raises(TypeError, match="not both"):
        Simulation(scene, settings, frames=4)


def test_the_plan_builds_no_engine(tmp_path, capsys, monkeypatch):
    """--plan reads the run prepared (the world, the cells, the settings); no engine is made."""
    path = tmp_path / "s.dat"
    path.write_text(scene_text(PAIR, frames=5, interval=3))

    def no_engine(*args, **kw):
        raise AssertionError("--plan made an engine")
    monkeypatch.setattr(simulation, "make_engine", no_engine)
    assert sim_main([str(path), "--plan", "--frames", "9"]) == 0
    out = capsys.readouterr().out
    assert "intervals 24  (interval 3: (frames - 1) x 3)" in out                # the flag over the scene's frames 5


def test_the_plan_counts_the_threads_asked_for(monkeypatch):
    """--threads N leaves the other cores to other work: a load that fills
    them is no reason to say the machine is busy (the plan read no threads,
    and took every free core as the run's)."""
    scene = parse(scene_text(PAIR, frame_time=0.1))
    monkeypatch.setattr(compiled, "cores", lambda: 2)
    monkeypatch.setattr(compiled, "free_cores", lambda: 2)
    monkeypatch.setattr(os, "getloadavg", lambda: (1.2, 1.0, 1.0))
    one = dataclasses.replace(prepare(scene, RunSettings.from_scene(scene, {"threads": 1})), kernels="compiled")
    every = dataclasses.replace(prepare(scene), kernels="compiled")
    assert plan.estimate(one).busy == ""                             # 1 of 2 cores busy: the run's one is free
    assert plan.estimate(every).busy.startswith("the machine is busy (load 1.2 on 2 cores)")
