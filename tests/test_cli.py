"""commands/: the commands' errors as a user meets them: one line in their own
words (no usage dump, no traceback), a suggestion for a misspelt option,
choice or keyword, and every write failure exit 2 with the path and the
reason, nothing half-written left behind."""

import errno
import os

import pytest

from acme_classic.commands import sim
from acme_classic.commands.frame_tools import animate_main
from acme_classic.commands.frame_tools import export_main
from acme_classic.frames import list_frames

from helpers import circle, scene_text

TWO = scene_text([circle("left", (14, 20), 4, (2, 0), cells=6), circle("right", (26, 20), 4, (-2, 0), cells=6)],
                 frames=3, frame_time=0.2)


def one_line(capsys):
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err and "usage:" not in err
    return lines[0]


@pytest.mark.parametrize("flags, words", [
    (["--frames", "abc"], "acme-sim: --frames must be a whole number ≥ 1, got 'abc'"),
    (["--frames", "0"], "acme-sim: --frames must be a whole number ≥ 1, got '0'"),
    (["--frame-time", "-2"], "acme-sim: --frame-time must be a number > 0, got '-2'"),
    (["--engine", "nump"], "acme-sim: --engine must be one of linked, numpy, got 'nump'; did you mean 'numpy'?"),
    (["--contact", "peripherl"], "did you mean 'peripheral'?"),
    (["--framez", "3"], "did you mean '--frames'?"),
    (["--fram", "3"], "could match --frames, --frame-time"),
    (["--intervall", "3"], "did you mean '--interval'?"),
])
def test_bad_flag_values_are_one_line_in_the_users_words(tmp_path, capsys, flags, words):
    scene = tmp_path / "scene.dat"
    scene.write_text(TWO)
    with pytest.raises(SystemExit) as info:
        sim.main([str(scene), *flags])
    assert info.value.code == 2
    line = one_line(capsys)
    assert words in line, line
    assert "_positive_int" not in line and "invalid" not in line


def test_bad_values_of_the_frame_tools_are_one_line_too(tmp_path, capsys):
    for main, argv in ((animate_main, [str(tmp_path), "--fps", "zero"]),
                       (animate_main, [str(tmp_path), "--view", "top"]),
                       (export_main, [str(tmp_path), "--format", "vtu"])):
        with pytest.raises(SystemExit) as info:
            main(argv)
        assert info.value.code == 2
        assert one_line(capsys).startswith(("acme-animate: --", "acme-export: --"))


@pytest.mark.parametrize("line, near", [("  velocty 2 0", "velocity"), ("  raduis 4", "radius"),
                                        ("  restitutoin 1", "restitution"), ("  cels 4", "cells")])
def test_a_misspelt_keyword_gets_the_nearest_known_one(tmp_path, capsys, line, near):
    text = TWO.replace("  cells 6\n", f"  cells 6\n{line}\n", 1)
    scene = tmp_path / "scene.dat"
    scene.write_text(text)
    assert sim.main([str(scene), "-o", str(tmp_path / "out"), "--quiet"]) == 2
    assert f"did you mean '{near}'?" in one_line(capsys)
    assert not (tmp_path / "out").exists()


def test_force_into_a_folder_that_cannot_be_written_is_exit_2_naming_the_path(tmp_path, capsys, monkeypatch):
    """``acme-sim scene -o RO --force`` with RO read-only: a clean exit 2, the
    old frames untouched (root ignores file modes, so the refusal is simulated
    where the program asks: os.access and os.remove)."""
    scene = tmp_path / "scene.dat"
    scene.write_text(TWO)
    out = tmp_path / "RO"
    assert sim.main([str(scene), "-o", str(out), "--quiet"]) == 0
    before = {p: open(p).read() for p in list_frames(str(out))}
    monkeypatch.setattr(os, "access", lambda path, mode: False)
    assert sim.main([str(scene), "-o", str(out), "--quiet", "--force"]) == 2
    line = one_line(capsys)
    assert str(out) in line and "Permission denied" in line
    assert {p: open(p).read() for p in list_frames(str(out))} == before
    monkeypatch.undo()

    def refuse(path):
        raise PermissionError(errno.EACCES, "Permission denied", path)
    monkeypatch.setattr(os, "remove", refuse)
    assert sim.main([str(scene), "-o", str(out), "--quiet", "--force"]) == 2
    line = one_line(capsys)
    assert "cannot remove" in line and str(out) in line and "Permission denied" in line


def test_a_frame_that_cannot_be_written_is_exit_2_with_its_path_and_no_temporary_left(tmp_path, capsys, monkeypatch):
    import acme_classic.frames as frames
    scene = tmp_path / "scene.dat"
    scene.write_text(TWO)
    real = frames.format_positions
    calls = {"n": 0}

    def full_disk(*args, **kw):          # the third frame's particles hit a full disk
        calls["n"] += 1
        if calls["n"] == 5:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(*args, **kw)
    monkeypatch.setattr(frames, "format_positions", full_disk)
    out = tmp_path / "out"
    assert sim.main([str(scene), "-o", str(out), "--quiet"]) == 2
    line = one_line(capsys)
    assert "No space left on device" in line and str(out) in line
    assert not [n for n in os.listdir(out) if n.endswith(".tmp")]
    assert all(os.path.getsize(p) for p in list_frames(str(out)))


@pytest.mark.parametrize("tool", ["animate", "export"])
def test_frame_tools_name_the_file_they_cannot_write(tmp_path, capsys, monkeypatch, tool):
    scene = tmp_path / "scene.dat"
    scene.write_text(TWO)
    out = tmp_path / "out"
    assert sim.main([str(scene), "-o", str(out), "--quiet"]) == 0
    real_open = open

    def refuse(path, mode="r", *args, **kw):
        if "w" in mode:
            raise PermissionError(errno.EACCES, "Permission denied", path)
        return real_open(path, mode, *args, **kw)
    monkeypatch.setattr("builtins.open", refuse)
    main = animate_main if tool == "animate" else export_main
    assert main([str(out), "--quiet"]) == 2
    line = one_line(capsys)
    target = out / ("animation.gif" if tool == "animate" else "export.xyz")
    assert f"cannot write {target}: Permission denied" in line, line
    monkeypatch.undo()
    assert not [n for n in os.listdir(out) if n.endswith(".tmp") or n.startswith("animation") or n.startswith("export")]
