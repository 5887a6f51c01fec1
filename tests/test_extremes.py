"""Numbers inside a keyword's own range but extreme (errors.Reader, scene's size
check, model's start checks, nurbs' sampling): every one is refused with
FILE:LINE and the range that works, exit 2, through ``acme-sim`` and
``acme-sim --plan`` alike; the edges of that range run."""

import csv
import math

import pytest

from acme_classic.commands.sim import main as sim_main

from deadlines import deadline

TWO_CIRCLES = """extents 0 0 40 40
frames 3
object a
  type circle
  velocity 1 0
  mass 1
  youngs 300
  restitution 0.8
  cells 6
  center 10 20
  radius 4
end
object b
  type circle
  velocity -1 0
  mass 1
  youngs 300
  restitution 0.8
  cells 6
  center 30 20
  radius 4
end
"""
CUBE = """extents 0 0 0 40 40 40
frames 3
object m
  type mesh
  mass 1
  youngs 300
  restitution 0.8
  cells 6
  vertex 10 10 10
  vertex 20 10 10
  vertex 20 20 10
  vertex 10 20 10
  vertex 10 10 20
  vertex 20 10 20
  vertex 20 20 20
  vertex 10 20 20
  face 1 2 3 4
  face 5 6 7 8
  face 1 2 6 5
  face 2 3 7 6
  face 3 4 8 7
  face 4 1 5 8
end
"""
CURVE = """extents 0 0 40 40
frames 3
object c
  type curve
  mass 1
  youngs 300
  restitution 0.8
  cells 10
  degree 2
  control 10 10 W1
  control 30 10 W2
  control 30 30 W1
  control 10 30 W2
end
"""
RANGE = "a number must be 0 or 1e-30 to 1e30 in magnitude"


def _one(text, old, new):
    assert old in text, old
    return text.replace(old, new, 1)


EXTREME = [
    # (name, scene, line, words the message must hold)
    ("restitution 1e-200", _one(TWO_CIRCLES, "restitution 0.8", "restitution 1e-200"), 8,
     "restitution must be in (0, 1], and " + RANGE),
    ("velocity 1e200 0", _one(TWO_CIRCLES, "velocity 1 0", "velocity 1e200 0"), 5, RANGE),
    ("gravity 0 -1e308", _one(TWO_CIRCLES, "frames 3\n", "frames 3\ngravity 0 -1e308\n"), 3, RANGE),
    ("mass 1e-320", _one(TWO_CIRCLES, "mass 1", "mass 1e-320"), 6, "mass must be > 0, and " + RANGE),
    ("youngs 1e308", _one(TWO_CIRCLES, "youngs 300", "youngs 1e308"), 7, RANGE),
    ("radius 1e-16", _one(TWO_CIRCLES, "radius 4", "radius 1e-16"), 3,
     "object 'a' is 0 across at coordinates up to 20: too small for where it stands (an object must be at least "
     "1e-07 of its coordinates across"),
    ("mesh vertex at 1e308", _one(CUBE, "vertex 20 20 20", "vertex 1e308 20 20"), 15, RANGE),
    ("control point at 1e308", _one(CURVE, "control 30 30 W1", "control 1e308 30 W1").replace("W1", "1").replace(
        "W2", "1"), 12, RANGE),
    ("weights 1e-300 and 1e300", CURVE.replace("W1", "1e-300").replace("W2", "1e300"), 10, RANGE),
    ("an object with no particles", CURVE.replace("W1", "1e30").replace("W2", "1e-30"), 3,
     "object 'c' has no particles: at cells 10 (l = 2) no grid node lies inside it"),
    ("voxels 1e6", _one(TWO_CIRCLES, "frames 3\n", "frames 3\nvoxels 1000000\n"), 3,
     "voxels 1000000: a voxel 4e-05 wide is"),
]


@pytest.mark.parametrize("name,text,line,words", EXTREME, ids=[e[0] for e in EXTREME])
@pytest.mark.parametrize("plan", [False, True], ids=["run", "plan"])
def test_an_extreme_number_is_refused_with_its_line_and_the_range_that_works(tmp_path, capsys, name, text, line,
                                                                             words, plan):
    path = tmp_path / "scene.dat"
    path.write_text(text)
    out = tmp_path / "out"
    with deadline(20, name):
        rc = sim_main([str(path), "--plan"] if plan else [str(path), "-o", str(out), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert rc == 2, err
    assert err.startswith(f"{path}:{line}: ") and words in err, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert not out.exists()


EDGES = [
    ("youngs 1e30, mass 1e-30", TWO_CIRCLES.replace("youngs 300", "youngs 1e30").replace("mass 1", "mass 1e-30")),
    ("youngs 1e-30, mass 1e30", TWO_CIRCLES.replace("youngs 300", "youngs 1e-30").replace("mass 1", "mass 1e30")),
    ("velocity 1e30 against walls", _one(_one(TWO_CIRCLES, "velocity 1 0", "velocity 1e30 0"), "frames 3\n",
                                         "frames 3\nboundary wall\n")),
    ("restitution 1e-30, gravity 1e30", _one(_one(TWO_CIRCLES, "restitution 0.8", "restitution 1e-30"), "frames 3\n",
                                             "frames 3\ngravity 0 -1e30\n")),
    ("a circle of radius 1e-30 at the origin", _one(_one(TWO_CIRCLES, "radius 4", "radius 1e-30"), "center 10 20",
                                                    "center 0 0").replace("extents 0 0 40 40", "extents -1 -1 40 40")),
    ("weights 1e30 and 1e-30", CURVE.replace("W1", "1e-30").replace("W2", "1e30")),
    ("a weight of 1e8", CURVE.replace("W1", "1", 1).replace("W2", "1").replace("W1", "1e8")),
]


@pytest.mark.parametrize("name,text", EDGES, ids=[e[0] for e in EDGES])
def test_the_edges_of_the_range_run(tmp_path, capsys, name, text):
    """At 1e±30 the products the model forms stay finite: the run and the plan end
    (a weight of 1e8 once sampled the curve for minutes, doubling everywhere)."""
    path = tmp_path / "scene.dat"
    path.write_text(text)
    with deadline(20, name):
        assert sim_main([str(path), "--plan"]) == 0
        rc = sim_main([str(path), "-o", str(tmp_path / "out"), "--quiet", "--frames", "2"])
    err = capsys.readouterr().err
    assert rc in (0, 3), err
    assert "Traceback" not in err
    if rc == 0:                                   # 3 is an instability said as such; 0 must be finite
        with open(tmp_path / "out" / "stats.csv") as handle:
            rows = list(csv.DictReader(handle))
        assert all(math.isfinite(float(row[key])) for row in rows for key in ("time", "dt", "kinetic", "potential"))
