"""The words of messages that read wrong ("the the", "1 runs", "a 2D frame
among 3D ones than …", "with no value empty or twice", "1 scene units"):
each said as a sentence."""

import contextlib
import os

import numpy as np
import pytest

from acme_classic.commands import sweep
from acme_classic.frames import FrameError, frame_name, read_run, write_frame

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PAIR = os.path.join(ROOT, "input", "figure7_circles.dat")


def test_a_2d_frame_after_3d_ones_is_said_in_a_sentence(tmp_path):
    write_frame(str(tmp_path / frame_name(0, 2)), 0, 0, 0.0, (0, 0, 0), (9, 9, 9), [("a", (1, 2, 3), np.ones((1, 3)))])
    write_frame(str(tmp_path / frame_name(1, 2)), 1, 1, 0.5, (0, 0), (9, 9), [("a", (1, 2, 3), np.ones((1, 2)))])
    with pytest.raises(FrameError) as caught:
        list(read_run([str(tmp_path / frame_name(k, 2)) for k in range(2)]))
    said = str(caught.value)
    assert f"a 2D frame after {frame_name(0, 2)}, a 3D one: the folder holds frames of two runs" in said, said


def test_one_run_and_one_worker_are_singular(tmp_path, capsys, monkeypatch):
    """'1 of 1 runs to make', '1 runs under way on 1 workers', '1 runs: 1 ok'."""
    class Client:
        def scheduler_info(self):
            return {"workers": {"tcp://127.0.0.1:1": {}}}

    def finished(folder, client, quiet=False):
        for k in folder.todo:
            folder.add(k, folder.row(folder.runs[k], {"status": 0, "message": ""}))
        return folder

    monkeypatch.setattr(sweep, "connect", lambda workers, scheduler: contextlib.nullcontext(Client()))
    monkeypatch.setattr(sweep, "dashboard", lambda client, local: "http://127.0.0.1:8787/status")
    monkeypatch.setattr(sweep, "run_sweep", finished)
    assert sweep.main([PAIR, "--vary", "left.cells=8", "-o", str(tmp_path / "out"), "--workers", "1"]) == 0
    said = capsys.readouterr()
    err = said.err.splitlines()
    assert err[0] == "acme-sweep: 1 of 1 run to make; starting a local Dask cluster of 1 worker", err
    assert err[1] == "acme-sweep: 1 run under way on 1 worker; dashboard http://127.0.0.1:8787/status", err
    assert said.out.startswith("1 run: 1 ok, 0 failed, 0 lost, 0 kept from before; ") and " on 1 worker -> " in said.out


def test_a_vary_with_an_empty_or_repeated_value_says_which_rule(tmp_path, capsys):
    for vary in ("left.cells=8,,10", "left.cells=8,8"):
        assert sweep.main([PAIR, "--vary", vary, "-o", str(tmp_path / "out")]) == 2
        err = capsys.readouterr().err
        assert "expected KEY=V1,V2,...: no value may be empty or given twice" in err, err


def test_the_editor_s_arrow_legend_counts_its_scene_units():
    with open(os.path.join(ROOT, "acme_classic", "edit", "static", "app.js"), encoding="utf-8") as handle:
        app = handle.read()
    assert "scene units. Drags" not in app            # '1 scene units' at an arrow scale of 1
    assert "scene unit${" in app
