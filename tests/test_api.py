"""The Python API (``acme_classic/api.py``, docs/api.md): every code block of
the page runs; ``run(scene)`` writes acme-sim's frames byte for byte; a
particle's id follows it across a fracture; the keywords are acme-sim's
flags; ``__version__`` is the installed metadata's."""

import importlib.metadata
import importlib.util
import os
import re
import sys
import types

import numpy as np
import pytest

import acme_classic as acme
from acme_classic import api, checkpoint, runinfo
from acme_classic.commands import variants
from acme_classic.commands.sim import main as sim_main
from acme_classic.frames import list_frames

from test_measures import CRACK          # a brittle plate a ball breaks in two

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PAGE = os.path.join(ROOT, "docs", "api.md")
FIGURE7 = os.path.join(ROOT, "input", "figure7_circles.dat")

SPHERES = """\
# two small spheres, one brittle (test_api)
extents 0 0 0 20 20 20
frames 3
frame_time 0.1
object a
  type sphere
  velocity 6 0 0
  color 200 50 50
  mass 1
  youngs 100
  restitution 0.8
  fracture 0.02
  cells 4
  center 7.6 10 10
  radius 2
end
object b
  type sphere
  velocity -6 0 0
  color 50 50 200
  mass 1
  youngs 100
  restitution 0.8
  cells 4
  center 12.4 10.3 10
  radius 2
end
"""



def code_blocks(path):
    """The ```python blocks of a page: (first line number, code)."""
    with open(path, encoding="utf-8") as handle:
        text = handle.read()
    return [(text[:m.start()].count("\n") + 2, m.group(1)) for m in re.finditer(r"```python\n(.*?)```", text, re.S)]


def files(folder, leave=("checkpoint.npz", "run.json")):
    """{name: bytes} of a run folder's files (its frames, stats.csv, pieces.csv)."""
    return {n: open(os.path.join(folder, n), "rb").read() for n in sorted(os.listdir(folder))
            if n not in leave and not n.startswith(".")}


# -- the page ---------------------------------------------------------------------------

def test_every_code_block_of_the_api_page_runs(tmp_path, monkeypatch, capsys):
    """docs/api.md's blocks in order, in one namespace, from a folder holding
    the repository's input/ (the plot needs matplotlib, not a dependency: skipped without it)."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "input").symlink_to(os.path.join(ROOT, "input"))
    blocks = code_blocks(PAGE)
    assert len(blocks) >= 5
    namespace = {}
    for line, code in blocks:
        if "matplotlib" in code and importlib.util.find_spec("matplotlib") is None:
            continue
        exec(compile(code, f"{PAGE}:{line}", "exec"), namespace)
    said = capsys.readouterr().out
    assert "<Run out/f7: 11 frames, t = 0.6>" in said and "(896, 2) 0.6" in said
    assert namespace["positions"].shape == (896, 2) and list(namespace["ids"]) == list(range(896))
    assert len(list_frames(str(tmp_path / "out" / "f7"))) == 11
    assert namespace["sim"].steps > 0 and namespace["state"].pos.shape == (224, 2)
    if importlib.util.find_spec("matplotlib"):
        assert (tmp_path / "out" / "f7_energy.png").stat().st_size > 1000


def test_the_package_exports_its_api_and_the_installed_version():
    assert acme.__version__ == importlib.metadata.version("acme_classic")
    assert {"Scene", "run", "load", "Run", "Simulation", "__version__"} <= set(acme.__all__)
    assert set(acme.__all__) <= set(dir(acme))
    assert all(getattr(acme, name) is not None for name in acme.__all__)
    assert acme.Scene is api.Scene and acme.Simulation is api.Simulation


@pytest.mark.parametrize("command", ["sim", "animate", "export", "sweep", "edit"])
def test_every_command_says_the_installed_version(command, capsys):
    from acme_classic.commands import frame_tools, sim, sweep
    from acme_classic import edit
    main = {"sim": sim.main, "animate": frame_tools.animate_main, "export": frame_tools.export_main,
            "sweep": sweep.main, "edit": edit.main}[command]
    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0
    assert capsys.readouterr().out == f"acme-{command} {acme.__version__}\n"


# -- run() is acme-sim ------------------------------------------------------------------

@pytest.mark.parametrize("text, flags", [(None, {"frames": 6}), (SPHERES, {"frame_data": "full"})],
                         ids=["figure 7", "3D fracture"])
def test_run_writes_acme_sims_frames_byte_for_byte(tmp_path, text, flags):
    if text is None:
        scene, path = acme.Scene.from_file(FIGURE7), FIGURE7
    else:
        path = str(tmp_path / "s.dat")
        with open(path, "w") as handle:
            handle.write(text)
        scene = acme.Scene.from_file(path)
    argv = [w for k, v in flags.items() for w in (f"--{k.replace('_', '-')}", str(v))]
    assert sim_main([path, "-o", str(tmp_path / "sim"), "--quiet", *argv]) == 0
    made = files(str(tmp_path / "sim"))
    memory = acme.run(scene, **flags)
    assert memory.folder is None and dict((n, d) for n, d in memory._files.items() if n in made) == made
    assert len(memory) == len([n for n in made if n.startswith("frame")])
    if text is not None:
        assert memory.stats["broken"][-1] > 0 and len(memory.objects(-1)) > 2        # it broke
        return
    out = acme.run(scene, tmp_path / "api", **flags)
    assert files(str(tmp_path / "api")) == made and out.folder == str(tmp_path / "api")
    ours, theirs = runinfo.read(str(tmp_path / "api")), runinfo.read(str(tmp_path / "sim"))
    assert {k: v for k, v in ours.items() if k != "started"} == {k: v for k, v in theirs.items() if k != "started"}
    assert checkpoint.read_manifest(str(tmp_path / "api"))["version"] == acme.__version__


def test_a_used_folder_is_refused_unless_force_and_another_folder_always(tmp_path):
    scene = acme.Scene.from_file(FIGURE7).with_values({"*.cells": 8})
    acme.run(scene, tmp_path / "out", frames=2)
    before = files(str(tmp_path / "out"), leave=())
    with pytest.raises(acme.OutputError, match="already holds 2 frame"):
        acme.run(scene, tmp_path / "out", frames=3)
    assert files(str(tmp_path / "out"), leave=()) == before
    assert len(acme.run(scene, tmp_path / "out", frames=3, force=True)) == 3
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("mine")
    with pytest.raises(acme.OutputError, match="not an ACME run"):
        acme.run(scene, tmp_path / "mine", frames=2, force=True)
    assert os.listdir(tmp_path / "mine") == ["notes.txt"]


def test_the_keywords_are_acme_sims_flags_checked_as_acme_sim_checks_them(tmp_path):
    scene = acme.Scene.from_file(FIGURE7)
    with pytest.raises(TypeError, match="no keyword frame=.*frames"):
        acme.run(scene, frame=3)
    with pytest.raises(TypeError, match="out="):
        acme.run(scene, output="x")
    with pytest.raises(ValueError, match="frames must be a whole number ≥ 1, got '0'"):
        acme.run(scene, frames=0)
    with pytest.raises(ValueError, match="contact must be one of peripheral, all, got 'some'"):
        acme.Simulation(scene, contact="some")
    with pytest.raises(ValueError, match="numpy engine"):
        acme.run(scene, engine="linked", precision="single")
    with pytest.raises(ValueError, match="sets contact"):
        acme.run(scene.with_values({"contact": "all"}), contact="peripheral")
    sim = acme.Simulation(scene, engine="linked", classic=True, frames=3, interval=2)
    assert type(sim.loop.engine).__name__ == "LinkedEngine"
    assert sim.loop.methods["contact"] == "peripheral" and sim.loop.frames == 3 and sim.loop.frame_time is None


def test_an_unstable_run_raises_with_the_frames_stored_until_then(tmp_path):
    """The 1991 methods on Figure 7's circles: the run goes unstable (acme-sim's exit 3)."""
    scene = acme.Scene.from_file(FIGURE7).with_values({"*.cells": 8})
    with pytest.raises(acme.UnstableError) as failed:
        acme.run(scene, classic=True, frames=40, frame_time=0.05)
    partial = failed.value.run
    assert 1 <= len(partial) < 40 and partial.folder is None
    assert partial.times[-1] <= failed.value.time and partial.stats["step"][-1] < failed.value.step


# -- scenes -----------------------------------------------------------------------------

def test_with_values_is_acme_sweeps_variant(tmp_path):
    scene = acme.Scene.from_file(FIGURE7)
    variant = scene.with_values({"left.velocity": (3, 0.5), "*.cells": 12, "contact": "all", "frames": 21})
    (run,) = variants.plan(FIGURE7, ["left.velocity=3 0.5", "*.cells=12", "contact=all", "frames=21"])
    assert variant.text == run.text and variant.flags == {"contact": "all"} and run.flags == ["--contact", "all"]
    assert variant.parse().objects[0].velocity == (3.0, 0.5) and variant.parse().frames == 21
    assert variant.path == f"{FIGURE7} with left.velocity=3 0.5 *.cells=12 contact=all frames=21"
    assert scene.with_values({"left.fixed": True}).parse().objects[0].fixed
    assert scene.with_values({"left.mass": 0.1}).parse().objects[0].mass == 0.1
    with pytest.raises(ValueError, match="no object 'lft'"):
        scene.with_values({"lft.cells": 8})
    with pytest.raises(ValueError, match=r"with left.restitution=1.7:\d+: restitution must be in \(0, 1\]"):
        scene.with_values({"left.restitution": 1.7})
    with pytest.raises(acme.SceneError, match="<text>:1"):
        acme.Scene.from_text("extents 0 0\n")
    assert acme.Scene.from_text(open(FIGURE7).read()).objects == ["left", "right"]


# -- a Run's arrays -----------------------------------------------------------------------

@pytest.fixture(scope="module")
def crack(tmp_path_factory):
    """The plate a ball breaks, full frames, in a folder."""
    folder = tmp_path_factory.mktemp("crack") / "run"
    return acme.run(acme.Scene.from_text(CRACK, "crack.dat"), folder, frame_data="full")


def test_a_runs_arrays_are_its_frames_in_file_order(crack):
    frame = crack.frame(3)
    assert crack.times.tolist() == pytest.approx([0, 0.25, 0.5, 0.75])
    assert np.array_equal(crack.positions(3), np.concatenate([p for _, _, p in frame.objects]))
    assert np.array_equal(crack.velocities(3), np.concatenate(frame.velocities))
    assert [(o.name, o.size, o.colour) for o in crack.objects(3)] == [(n, len(p), c) for n, c, p in frame.objects]
    assert np.array_equal(crack.positions(3, object="ball"), frame.objects[[n for n, _, _ in frame.objects]
                                                                         .index("ball")][2])
    assert crack.stats["particles"].tolist() == [48] * 4 and crack.stats.dtype["broken"] == np.int64
    assert crack.pieces["parent"][0] == "plate" and crack.pieces["particles"].sum() >= 16
    assert crack.info["acme_classic"] == acme.__version__ and crack.info["objects"]["plate"]["cells"] == 8
    m = crack.measures()
    assert m["plate.fragments"] == len([o for o in crack.objects(3) if o.name.startswith("plate")]) >= 2
    _, _, state, _ = checkpoint.read(crack.folder)                 # the checkpoint holds the ids too
    assert [(r.name, len(r.members)) for r in state.objects] == [(o.name, o.size) for o in crack.objects(3)]
    assert state.objects[[r.name for r in state.objects].index("ball")].members == crack.ids(3, "ball").tolist()
    loaded = acme.load(crack.folder)
    assert np.array_equal(loaded.positions(2), crack.positions(2)) and len(loaded) == 4
    with pytest.raises(KeyError, match="no object 'nope'"):
        crack.positions(0, object="nope")


def test_stats_are_a_dataframe_when_pandas_is_installed(crack, monkeypatch):
    made = []
    fake = types.SimpleNamespace(DataFrame=lambda array: made.append(array) or "frame")
    monkeypatch.setitem(sys.modules, "pandas", fake)
    assert crack.stats == "frame" and made[0].dtype.names[:3] == ("frame", "step", "time")
    monkeypatch.setitem(sys.modules, "pandas", None)                  # not installed: a structured array
    assert crack.stats["time"].tolist() == pytest.approx([0, 0.25, 0.5, 0.75])


def test_a_run_in_memory_animates_and_exports(crack, tmp_path):
    import ase.io
    memory = acme.run(acme.Scene.from_text(CRACK), frames=2)
    assert memory.animate(tmp_path / "a.gif").endswith("a.gif") and (tmp_path / "a.gif").stat().st_size > 0
    memory.export(tmp_path / "a.xyz")
    atoms = ase.io.read(str(tmp_path / "a.xyz"), ":")
    assert len(atoms) == 2 and list(atoms[1].arrays["id"]) == list(range(48))
    with pytest.raises(ValueError, match="in memory"):
        memory.animate(tmp_path / "b.gif", png=True)


# -- ids across a fracture ---------------------------------------------------------------

def test_a_particles_id_follows_it_across_the_break_by_id_and_by_position():
    """Stepped by hand over the interval the plate breaks in: every particle
    is in exactly one object after it, its pieces hold the plate's ids, and
    each particle is where its own motion takes it: the particle nearest to
    where a particle's position and velocity say it goes is itself."""
    sim = acme.Simulation(acme.Scene.from_text(CRACK))
    before = sim.state
    while len(sim.state.objects) == 2:
        before = sim.state
        sim.step()
        assert sim.time < 0.75, "the plate did not break"
    after, dt = sim.state, sim.dt
    plate = set(next(o for o in before.objects if o.name == "plate").members)
    pieces = [o for o in after.objects if o.name.startswith("plate.")]
    assert len(pieces) >= 2 and set().union(*(o.members for o in pieces)) == plate
    members = [i for o in after.objects for i in o.members]
    assert sorted(members) == list(range(48))                      # each particle in one object
    guess = before.pos + before.vel * dt + 0.5 * before.acc * dt ** 2
    nearest = np.argmin(((after.pos[None, :, :] - guess[:, None, :]) ** 2).sum(-1), axis=1)
    assert (nearest == np.arange(48)).all()
    moved = np.linalg.norm(after.pos - before.pos, axis=1)
    assert moved.max() < 0.2 * 1.5                                # a fifth of a spacing in one interval
    for piece in pieces:                                          # frame order is the piece's ids
        assert np.array_equal(sim.ids(piece.name), piece.members)
        assert np.array_equal(sim.positions(piece.name), after.pos[piece.members])


def test_the_frames_follow_a_particle_across_the_break_by_id(crack):
    """Full frames carry each particle's id: the plate's particles are found
    in its pieces after the break, each near where it was (by position)."""
    with open(os.path.join(crack.folder, "frame0000.txt")) as handle:
        assert handle.readline() == "ACME-FRAME 1 # columns x y # vx vy class id\n"
    ids0 = crack.ids(0, object="plate")
    assert (ids0 >= 0).all()
    path = crack.trajectory("plate")                              # (F, 16, 2), followed by id
    assert path.shape == (4, len(ids0), 2) and not np.isnan(path).any()
    for k in range(1, len(crack)):
        ids, pos, vel = crack.ids(k), crack.positions(k), crack.velocities(k)
        row = {int(i): j for j, i in enumerate(ids)}
        assert all(int(i) in row for i in ids0) and sorted(ids.tolist()) == list(range(48))
        assert np.array_equal(path[k], pos[[row[int(i)] for i in ids0]])
    pieces = [o.name for o in crack.objects(-1) if o.name.startswith("plate.")]
    assert len(pieces) >= 2 and set(np.concatenate([crack.ids(-1, p) for p in pieces]).tolist()) == set(ids0.tolist())
    assert np.allclose(path[-1].mean(axis=0), np.concatenate([crack.positions(-1, p) for p in pieces]).mean(axis=0))


def test_plain_frames_follow_an_unbroken_object_and_say_when_they_cannot(tmp_path):
    plain = acme.run(acme.Scene.from_text(CRACK), frames=4)
    ball = plain.trajectory("ball")
    assert ball.shape == (4, 32, 2) and np.array_equal(ball[2], plain.positions(2, object="ball"))
    assert (plain.ids(-1, "ball") >= 0).all() and (plain.ids(-1, [o.name for o in plain.objects(-1)][0]) < 0).all()
    with pytest.raises(ValueError, match="frame_data='full'"):
        plain.trajectory("plate")


def test_stepping_to_a_frame_is_the_state_that_frame_stores():
    scene = acme.Scene.from_file(FIGURE7).with_values({"*.cells": 8})
    sim = acme.Simulation(scene, frames=4)
    sim.advance_frame(3)
    run = acme.run(scene, frames=4, frame_data="full")
    assert sim.time == pytest.approx(run.times[3], abs=1e-12) and sim.steps == run.stats["step"][3]
    assert np.allclose(sim.positions(), run.positions(3), rtol=1e-9, atol=1e-9)
    assert np.array_equal(sim.ids(), run.ids(3))
    told = []
    sim.advance(sim.time + 0.1, progress=lambda t, target: told.append((t, target)))
    assert told and told[-1][0] >= told[-1][1] and all(t < target for t, target in told[:-1])
