"""The study's measures (``commands/measures.py``: ``measure_run``, the
columns of acme-sweep's sweep.csv and ``Run.measures()``) on real runs: a
ball bouncing under gravity, and a plate a ball breaks."""

import os

import numpy as np
import pytest

from acme_classic import runinfo
from acme_classic.commands import measures
from acme_classic.commands.sim import main as sim_main
from acme_classic.frames import list_frames, read_frame, read_stats

DROP = """\
# a ball dropped on a fixed floor under gravity (test_measures)
extents 0 0 20 12
frames 11
frame_time 0.08
gravity 0 -9.8
object floor
  type polygon
  color 120 120 120
  mass 10
  youngs 300
  restitution 0.8
  cells 10
  fixed yes
  vertex 2 1
  vertex 18 1
  vertex 18 3
  vertex 2 3
end
object ball
  type circle
  velocity 0 -4
  color 220 180 30
  mass 0.5
  youngs 300
  restitution 0.8
  cells 5
  center 10 6
  radius 1.5
end
"""

CRACK = """\
# a brittle plate a ball breaks in two (test_measures)
extents 0 0 30 20
frames 4
frame_time 0.25
object plate
  type polygon
  color 200 200 200
  mass 4
  youngs 200
  restitution 0.8
  fracture 0.05
  cells 8
  vertex 14 4
  vertex 17 4
  vertex 17 16
  vertex 14 16
end
object ball
  type circle
  velocity 8 0
  color 220 60 40
  mass 2
  youngs 300
  restitution 0.8
  cells 6
  center 11 10.2
  radius 2
end
"""


def made(tmp_path, text, name, *flags):
    scene = tmp_path / f"{name}.dat"
    scene.write_text(text)
    out = tmp_path / name
    assert sim_main([str(scene), "-o", str(out), "--quiet", *flags]) == 0
    return str(out)


def coarse_view(folder, every):
    """Every ``every``-th frame of a run, as positions only: (stats rows, frame(number), numbers)."""
    stats = read_stats(folder)[::every]
    paths = list_frames(folder)[::every]
    rows = [dict(row, frame=k) for k, row in enumerate(stats)]

    def frame(number):
        f = read_frame(paths[number])
        f.number, f.velocities, f.classes, f.ids = number, None, None, None
        return f
    return rows, frame, set(range(len(rows)))


def test_restitution_under_gravity_from_the_velocities_just_before_and_after_the_contact(tmp_path):
    """Frames every 0.01 with their velocities, and every 8th of them (0.08:
    the contact lasts 0.2) with positions only: the fit over the frames
    around the contact carries gravity, and the two give one e.  Taken as
    free flight without gravity (a straight line through the positions), the
    coarse frames would be 8% off."""
    out = made(tmp_path, DROP, "fine", "--frame-time", "0.01", "--frames", "81", "--frame-data", "full")
    fine = measures.measure_run(out)
    rows, frame, numbers = coarse_view(out, 8)
    coarse = measures.measure(rows, frame, numbers, runinfo.read(out))
    assert (coarse["restitution_from"], fine["restitution_from"]) == ("positions", "velocities")
    assert 0.5 < fine["restitution"] < 0.8
    assert coarse["restitution"] == pytest.approx(fine["restitution"], rel=0.015)
    stats = read_stats(out)                               # the fine frames' own velocities, no fit at all
    window = measures.contact_window(stats)
    vy = [read_frame(list_frames(out)[k]).velocities[1][:, 1].mean() for k in (window[0] - 1, window[1])]
    assert fine["restitution"] == pytest.approx(-vy[1] / vy[0], rel=0.03)
    i, j = measures.contact_window(rows)                  # no acceleration: 8% off
    line = [np.diff([frame(k).objects[1][2][:, 1].mean() for k in ks])[0] / 0.08
            for ks in ((i - 2, i - 1), (j, j + 1))]
    assert abs(-line[1] / line[0] - fine["restitution"]) > 0.06 * fine["restitution"]
    assert (fine["floor.cells_used"], fine["ball.cells_used"]) == (10, 5)
    assert (fine["floor.fragments"], fine["ball.fragments"], fine["first_break"]) == (1, 1, None)


def test_the_grid_used_is_the_one_cells_auto_chose(tmp_path):
    from acme_classic.resolution import resolve
    from acme_classic.scene import parse_scene_text
    text = DROP.replace("  cells 5\n", "  cells auto\n")
    got = measures.measure_run(made(tmp_path, text, "auto", "--frames", "1"))
    (_, chosen), = [(c.name, c.cells) for c in resolve(parse_scene_text(text)) if c.auto]
    assert got["ball.cells_used"] == chosen == runinfo.read(str(tmp_path / "auto"))["objects"]["ball"]["cells"]
    assert got["floor.cells_used"] == 10 and got["frames"] == 1


def test_fragments_per_body_the_largest_and_the_first_broken_spring(tmp_path):
    out = made(tmp_path, CRACK, "crack")
    got = measures.measure_run(out)
    last = read_frame(list_frames(out)[-1])
    plate = [len(p) for name, _, p in last.objects if measures.body_of(name) == "plate"]
    assert got["pieces"] == len(last.objects) == 1 + len(plate) and len(plate) >= 2
    assert (got["plate.fragments"], got["plate.largest"]) == (len(plate), max(plate))
    assert (got["ball.fragments"], got["ball.largest"]) == (1, 32)
    stats = read_stats(out)
    k = next(k for k, row in enumerate(stats) if row["broken"] > 0)
    assert got["first_break"] == pytest.approx((stats[k - 1]["time"] + stats[k]["time"]) / 2)
    with open(os.path.join(out, "pieces.csv")) as handle:
        first_piece = float(handle.read().splitlines()[1].split(",")[3])
    assert got["first_break"] <= first_piece                  # a spring breaks before a piece comes loose
    assert got["plate.cells_used"] == 8 and got["restitution"] is None
    assert list(got)[-6:] == measures.body_columns(["plate", "ball"])
