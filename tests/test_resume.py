"""checkpoint.py and ``acme-sim --resume``: a run killed at any moment (SIGKILL,
also in the middle of writing its checkpoint) resumes from its last whole
frame and writes the same frames, ``stats.csv`` and ``pieces.csv`` to the
byte as the run that was never stopped; on both engines, for a scene that
fractures into pieces, one with friction, one whose objects fall asleep
and a 3D contact.  A checkpoint of another scene, other flags, or one that
is damaged is refused (exit 2, saying which)."""

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from acme_classic.commands.sim import main as sim_main
from acme_classic.frames import CHECKPOINT_NAME, list_frames

from helpers import circle, scene_text
from test_engines import SCENES, sphere

# The child run: acme-sim, killed with SIGKILL at a chosen moment.
CHILD = textwrap.dedent('''
    import os, signal, sys
    import numpy as np
    from acme_classic import frames, simulation
    from acme_classic.commands import sim
    mode, n = sys.argv[1], int(sys.argv[2])
    calls = {"n": 0}

    def hit():
        calls["n"] += 1
        return calls["n"] == n

    def die():
        os.kill(os.getpid(), signal.SIGKILL)

    if mode == "checkpoint":                 # in the middle of the n-th checkpoint write
        real_savez = np.savez
        def savez(handle, **arrays):
            if hit():
                handle.write(b"PK\\x03\\x04 half of a checkpoint")
                handle.flush()
                die()
            return real_savez(handle, **arrays)
        np.savez = savez
    elif mode == "frame":                    # right after the n-th frame file, before its stats row
        real_frame = simulation.write_frame
        def write_frame(*args, **kw):
            real_frame(*args, **kw)
            if hit():
                die()
        simulation.write_frame = write_frame
    elif mode == "stats":                    # after the n-th stats.csv, before pieces.csv and the checkpoint
        real_write = frames.TableWriter._write
        def write(self, rows):
            real_write(self, rows)
            if self.path.endswith("stats.csv") and hit():
                die()
        frames.TableWriter._write = write
    sys.exit(sim.main(sys.argv[3:]))
''')


def sleepers(frames=26):
    """B hits A at rest (e = 0.5): A flies on, rings down and falls asleep (frame 15)."""
    objs = [circle("b", (12, 20), 3, (4, 0), cells=8, youngs=40, restitution=0.5),
            circle("a", (20, 20), 3, (0, 0), cells=8, youngs=40, restitution=0.5),
            circle("c", (62, 20), 3, (0, 0), cells=8, youngs=40, restitution=0.5, fixed="yes")]
    return scene_text(objs, extents=(0, 0, 80, 40), frames=frames, frame_time=0.25)


BRITTLE = scene_text([circle("a", (22, 20), 5, (0, 0), cells=12, youngs=300, restitution=1, fracture=0.05),
                      circle("ball", (12, 20), 3, (30, 0), cells=8, youngs=3000, restitution=1)],
                     frames=7, frame_time=0.04)
SPHERES = scene_text([sphere("a", (14, 20, 20), (3, 0, 0), cells=5), sphere("b", (26, 20.5, 20), (-3, 0, 0), cells=5)],
                     dim=3, frames=5, frame_time=0.3)
CASES = {                       # scene, the moment the child dies (mode, which one), per engine
    "fracture": (BRITTLE, {"numpy": ("checkpoint", 5), "linked": ("frame", 5)}),
    "friction": (SCENES["2D friction"], {"numpy": ("stats", 3), "linked": ("checkpoint", 2)}),
    "sleep": (sleepers(), {"numpy": ("timer", 20), "linked": ("checkpoint", 19)}),
    "3D contact": (SPHERES, {"numpy": ("frame", 2), "linked": ("stats", 2)}),
}


def outputs(folder):
    names = sorted(n for n in os.listdir(folder) if n.startswith("frame") or n.endswith(".csv"))
    return {n: (folder / n).read_bytes() for n in names}


def child(scene, out, engine, mode, n, every="0"):
    """The run killed at the n-th moment of ``mode`` (a checkpoint every ``every`` s: 0, with every frame)."""
    argv = [str(scene), "-o", str(out), "--quiet", "--engine", engine, "--checkpoint-every", every]
    if mode == "timer":                    # killed mid-interval, once frame n is on disk
        run = subprocess.Popen([sys.executable, "-m", "acme_classic.commands.sim", *argv])
        target = out / f"frame{n:04d}.txt"
        deadline = time.monotonic() + 300
        while not target.exists() and run.poll() is None and time.monotonic() < deadline:
            time.sleep(0.002)
        run.send_signal(signal.SIGKILL)
        return run.wait()
    return subprocess.run([sys.executable, "-c", CHILD, mode, str(n), *argv]).returncode


@pytest.mark.parametrize("engine", ["numpy", "linked"])
@pytest.mark.parametrize("case", list(CASES))
def test_a_killed_run_resumes_to_the_same_bytes(tmp_path, capsys, case, engine):
    text, moments = CASES[case]
    mode, n = moments[engine]
    scene = tmp_path / "scene.dat"
    scene.write_text(text)
    whole = tmp_path / "whole"
    assert sim_main([str(scene), "-o", str(whole), "--quiet", "--engine", engine]) == 0
    out = tmp_path / "killed"
    assert child(scene, out, engine, mode, n) == -signal.SIGKILL
    before = len(list_frames(str(out)))
    assert 0 < before < len(list_frames(str(whole)))
    capsys.readouterr()
    assert sim_main([str(scene), "-o", str(out), "--engine", engine, "--resume", "--checkpoint-every", "0"]) == 0
    summary = capsys.readouterr().out
    assert "resumed from frame" in summary
    assert outputs(out) == outputs(whole)
    assert not [n for n in os.listdir(out) if n.endswith(".tmp")]
    if case == "fracture":
        assert b"a.1," in outputs(whole)["pieces.csv"]        # it did break into pieces


def test_the_sleep_case_sleeps_and_the_fracture_case_breaks(tmp_path):
    """The cases above test what they say: something is asleep when the child dies."""
    from acme_classic.frames import read_stats
    for text, frame in ((sleepers(), 18), (BRITTLE, 3)):
        scene = tmp_path / "s.dat"
        scene.write_text(text)
        out = tmp_path / f"o{frame}"
        assert sim_main([str(scene), "-o", str(out), "--quiet"]) == 0
        row = read_stats(str(out))[frame]
        assert row["sleeping"] > 0 if text != BRITTLE else row["objects"] > 2


@pytest.fixture()
def stopped(tmp_path):
    """A run of 6 frames stopped after frame 3 (its checkpoint is frame 3's)."""
    scene = tmp_path / "scene.dat"
    scene.write_text(SCENES["circles 2D"])
    out = tmp_path / "out"
    assert child(scene, out, "numpy", "frame", 5) == -signal.SIGKILL
    return scene, out


def refused(capsys, argv, words):
    try:
        code = sim_main(argv)
    except SystemExit as exc:               # an option error: argparse exits
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err, err
    return err


def test_resume_refuses_another_scene_other_flags_and_a_damaged_checkpoint(stopped, capsys):
    scene, out = stopped
    base = [str(scene), "-o", str(out), "--quiet", "--resume"]
    before = outputs(out)
    scene.write_text(scene.read_text().replace("velocity -2 0", "velocity -2.5 0"))
    refused(capsys, base, "made from another scene file")
    scene.write_text(SCENES["circles 2D"])
    refused(capsys, base + ["--contact", "peripheral"], "made with methods")
    refused(capsys, base + ["--frames", "9"], "made with frames 8, this run asks for 9")
    refused(capsys, base + ["--engine", "linked"], "made with engine 'numpy'")
    refused(capsys, base + ["--force"], "--resume continues the run")
    assert outputs(out) == before                                # nothing written
    path = out / CHECKPOINT_NAME
    data = path.read_bytes()
    path.write_bytes(data[:len(data) // 2])
    refused(capsys, base, "is damaged")
    path.unlink()
    refused(capsys, base, "holds no checkpoint")
    assert outputs(out) == before


def test_resume_of_a_finished_run_writes_nothing_new(tmp_path, capsys):
    scene = tmp_path / "scene.dat"
    scene.write_text(SCENES["circles 2D"])
    out = tmp_path / "out"
    assert sim_main([str(scene), "-o", str(out), "--quiet"]) == 0
    before = outputs(out)
    capsys.readouterr()
    assert sim_main([str(scene), "-o", str(out), "--quiet", "--resume"]) == 0
    assert "resumed from frame 7" in capsys.readouterr().out
    assert outputs(out) == before


def test_checkpoints_come_by_the_clock_and_a_kill_loses_only_what_came_after(tmp_path, capsys):
    """By default the checkpoint comes with the first frame, the last, and
    the first frame after each minute: a quick run killed after frame 5 has
    only frame 0's, goes on from there and writes the same bytes."""
    scene = tmp_path / "scene.dat"
    scene.write_text(SCENES["circles 2D"])
    whole = tmp_path / "whole"
    assert sim_main([str(scene), "-o", str(whole), "--quiet"]) == 0
    out = tmp_path / "killed"
    assert child(scene, out, "numpy", "frame", 6, every="60") == -signal.SIGKILL
    assert len(list_frames(str(out))) == 6
    capsys.readouterr()
    assert sim_main([str(scene), "-o", str(out), "--resume"]) == 0
    assert "resumed from frame 0," in capsys.readouterr().out
    assert outputs(out) == outputs(whole)


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_stops_the_run_whole_with_a_checkpoint_of_its_last_interval(tmp_path, capsys, sig, code):
    """Ctrl-C or SIGTERM: the run stops after the interval it is in, with its
    frames whole and a checkpoint of that interval (between two frames), and
    --resume goes on from it to the same bytes as a run never stopped."""
    scene = tmp_path / "scene.dat"
    scene.write_text(SCENES["circles 2D"].replace("frames 8", "frames 40"))      # a few seconds on the linked engine
    whole = tmp_path / "whole"
    assert sim_main([str(scene), "-o", str(whole), "--quiet", "--engine", "linked"]) == 0
    out = tmp_path / "stopped"
    run = subprocess.Popen([sys.executable, "-m", "acme_classic.commands.sim", str(scene), "-o", str(out),
                            "--engine", "linked"], stderr=subprocess.PIPE, text=True)
    target = out / "frame0002.txt"
    deadline = time.monotonic() + 300
    while not target.exists() and run.poll() is None and time.monotonic() < deadline:
        time.sleep(0.002)
    run.send_signal(sig)
    _, err = run.communicate()
    assert run.returncode == code, err
    assert "a checkpoint of step" in err and "--resume goes on from it" in err
    assert 2 <= len(list_frames(str(out))) < len(list_frames(str(whole)))
    capsys.readouterr()
    assert sim_main([str(scene), "-o", str(out), "--engine", "linked", "--resume"]) == 0
    assert outputs(out) == outputs(whole)
