"""tools/: the speed/accuracy sweep runs and writes what it promises."""

import csv
import os
import sys

from PIL import Image

TOOLS = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "tools")
sys.path.insert(0, TOOLS)

import speed_accuracy  # noqa: E402


def test_speed_accuracy_quick(tmp_path, capsys):
    assert speed_accuracy.main(["--out", str(tmp_path), "--quick"]) == 0
    with open(tmp_path / "speed_accuracy.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert {"method", "cells", "fraction", "wall_s", "contact_time_error", "energy_drift"} <= set(rows[0])
    assert {r["method"] for r in rows} == set(speed_accuracy.METHODS)
    # the fixes converge where the 1991 methods do not
    default = [float(r["contact_time_error"]) for r in rows if r["method"].startswith("verlet+stable")]
    classic = [float(r["contact_time_error"]) for r in rows if r["method"].startswith("classic")
               and r["status"] == "ok"]
    assert max(default) < 0.09 and min(classic) > 0.1          # 8.0% at 10 cells, 4.2% at 20
    assert Image.open(tmp_path / "speed_accuracy.png").size == (1280, 520)
    with open(tmp_path / "speed_accuracy_spheres.csv") as handle:
        spheres = list(csv.DictReader(handle))
    assert {r["method"] for r in spheres} == set(speed_accuracy.SPHERE_METHODS)
    assert all(r["parted"] == "True" for r in spheres)          # at 12 and 16 cells even the thesis's contact parts
    assert "5% contact-time error" in capsys.readouterr().out
