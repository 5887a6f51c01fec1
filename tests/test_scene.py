"""scene.py: the grammar of docs/FORMATS.md, 'Scene file', and its FILE:LINE errors, through acme-sim."""


import pytest

from acme_classic import methods
from acme_classic.commands.sim import main as sim_main
from acme_classic.errors import SceneError
from acme_classic.scene import parse_scene_text

GOOD = """\
extents 0 0 40 40
frames 3
object a
  type circle
  velocity 1 0
  color 255 0 0
  mass 1
  youngs 300
  restitution 0.8
  cells 6
  center 10 20
  radius 4
end
object b
  type 0
  velocity -1 0
  mass 1
  youngs 300
  restitution 0.8
  cells 6
  center 30 20
  radius 4
end
"""


def with_line(text, lineno, new):
    """GOOD with line ``lineno`` (1-based) replaced (None: deleted)."""
    lines = text.splitlines()
    if new is None:
        del lines[lineno - 1]
    else:
        lines[lineno - 1] = new
    return "\n".join(lines) + "\n"


def insert(text, lineno, new):
    lines = text.splitlines()
    lines.insert(lineno - 1, new)
    return "\n".join(lines) + "\n"


BAD = [
    # (name, scene text, expected line, words the message must contain)
    ("restitution out of range", with_line(GOOD, 9, "  restitution 1.7"), 9, "restitution must be in (0, 1]"),
    ("unknown keyword in object", with_line(GOOD, 6, "  colr 255 0 0"), 6, "unknown keyword 'colr'"),
    ("unknown global keyword", insert(GOOD, 2, "gravvity 0 -9.8"), 2, "unknown keyword"),
    ("missing mass", with_line(GOOD, 7, None), 3, "missing 'mass'"),
    ("number does not parse", with_line(GOOD, 7, "  mass one"), 7, "'one' is not a number"),
    ("velocity count", with_line(GOOD, 5, "  velocity 1 0 0"), 5, "velocity needs 2 numbers"),
    ("duplicate object name", with_line(GOOD, 14, "object a"), 14, "already used at line 3"),
    ("object without end", with_line(GOOD, 23, "  # no end"), 14, "has no 'end'"),
    ("object inside object", with_line(GOOD, 13, "  # no end"), 14, "missing 'end' for the block at line 3"),
    ("end without object", insert(GOOD, 2, "end"), 2, "'end' without an 'object'"),
    ("cells too small", with_line(GOOD, 10, "  cells 1"), 10, "cells must be at least 2"),
    ("color out of range", with_line(GOOD, 6, "  color 300 0 0"), 6, "0..255"),
    ("type out of range", with_line(GOOD, 4, "  type 7"), 4, "object type must be 0-5"),
    ("sphere in a 2D scene", with_line(GOOD, 4, "  type sphere"), 4, "needs a 3D scene"),
    ("mass not positive", with_line(GOOD, 7, "  mass -1"), 7, "mass must be > 0"),
    ("radius not positive", with_line(GOOD, 12, "  radius 0"), 12, "radius must be > 0"),
    ("frames zero", with_line(GOOD, 2, "frames 0"), 2, "frames must be at least 1"),
    ("fraction out of range", insert(GOOD, 2, "fraction 1.5"), 2, "fraction must be in (0, 1], got 1.5"),
    ("fraction of two numbers", insert(GOOD, 2, "fraction 0.5 0.5"), 2, "fraction needs one number"),
    ("accuracy out of range", insert(GOOD, 2, "accuracy 1"), 2,
     "accuracy must be in (0, 1) (a relative error, e.g. 0.05), got 1"),
    ("accuracy without a number", insert(GOOD, 2, "accuracy"), 2,
     "accuracy needs one number (a relative error, e.g. 0.05)"),
    ("frame_time zero", insert(GOOD, 2, "frame_time 0"), 2, "frame_time must be > 0, got 0"),
    ("bad method", insert(GOOD, 2, "integrator euler"), 2, "integrator must be thesis or verlet"),
    ("gravity count", insert(GOOD, 2, "gravity 0 -9.8 0"), 2, "gravity needs 2 numbers"),
    ("missing extents", with_line(GOOD, 1, "# no extents"), 3, "missing 'extents'"),
    ("bad extents", with_line(GOOD, 1, "extents 0 0 40"), 1, "extents needs 4 or 6 numbers"),
    ("attribute outside object", insert(GOOD, 2, "mass 1"), 2, "belongs inside an 'object"),
    ("global inside object", insert(GOOD, 5, "  frames 4"), 5, "global directive"),
    ("shape data for the wrong type", insert(GOOD, 12, "  vertex 1 2"), 12, "not shape data for a circle"),
    ("radius twice", insert(GOOD, 12, "  radius 3"), 13, "given twice"),
    ("missing radius", with_line(GOOD, 12, None), 3, "missing 'radius'"),
    ("polygon with two vertices",
     GOOD.replace("  type circle\n", "  type polygon\n").replace("  center 10 20\n  radius 4\n", "  vertex 1 1\n  vertex 5 1\n"),
     12, "at least 3 vertices"),
    ("curve with too few control points", with_line(GOOD, 4, "  type 4").replace(
        "  center 10 20\n  radius 4\n", "  degree 2\n  control 1 1 1\n"), 12, "needs at least 3 control points"),
    ("object outside the extents", with_line(GOOD, 11, "  center 38 20"), 3, "outside the extents"),
    ("objects overlap", with_line(GOOD, 21, "  center 14 20"), 14, "overlap at the start"),
    ("too many particles", with_line(GOOD, 10, "  cells 2000000"), 10, "would need up to"),
    ("restitution zero", with_line(GOOD, 9, "  restitution 0"), 9, "restitution must be in (0, 1]"),
    ("dent out of range", insert(GOOD, 10, "  dent 1.5"), 10, "dent must be in [0, 1)"),
    ("not finite", with_line(GOOD, 8, "  youngs inf"), 8, "not a finite number"),
    ("yield not positive", insert(GOOD, 10, "  yield 0"), 10, "yield must be > 0"),
    ("strength negative", insert(GOOD, 10, "  strength -3"), 10, "strength must be > 0"),
    ("toughness not positive", insert(GOOD, 10, "  toughness 0"), 10, "toughness must be > 0"),
    ("dent and yield", insert(insert(GOOD, 10, "  dent 0.1"), 11, "  yield 20"), 11,
     "give one of dent, yield, not dent (line 10) and yield"),
    ("strength and toughness", insert(insert(GOOD, 10, "  toughness 0.2"), 11, "  strength 20"), 11,
     "give one of fracture, strength, toughness, not toughness (line 10) and strength"),
    ("bad name", with_line(GOOD, 3, "object a/b"), 3, "object name"),
]


@pytest.mark.parametrize("name,text,line,words", BAD, ids=[b[0] for b in BAD])
def test_bad_scene_exits_2_with_file_line(tmp_path, capsys, name, text, line, words):
    path = tmp_path / "scene.dat"
    path.write_text(text)
    out = tmp_path / "out"
    rc = sim_main([str(path), "-o", str(out), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert err.startswith(f"{path}:{line}: "), err
    assert words in err, err
    assert "Traceback" not in err
    assert len(err.splitlines()) == 1
    assert not out.exists(), "nothing may be written on bad input"


def test_good_scene_parses():
    scene = parse_scene_text(GOOD, "scene.dat")
    assert scene.dim == 2 and scene.frames == 3
    a, b = scene.objects
    assert (a.name, a.type, a.velocity, a.color) == ("a", 0, (1.0, 0.0), (255, 0, 0))
    assert b.type == 0 and b.color == (255, 255, 255)      # default colour
    assert a.shapes[0].center == (10.0, 20.0) and a.shapes[0].radius == 4.0


def test_keywords_are_case_insensitive_and_comments_ignored():
    text = GOOD.replace("type circle", "TYPE Circle  # the thesis's id 0").replace("frames 3", "FRAMES 3")
    scene = parse_scene_text(text, "scene.dat")
    assert scene.objects[0].type == 0 and scene.frames == 3


def test_methods_precedence():
    scene = parse_scene_text(insert(insert(GOOD, 2, "classic yes"), 3, "integrator verlet"), "s")
    assert scene.methods() == dict(methods.classic(), integrator="verlet")
    assert methods.classic() == {"integrator": "thesis", "damping": "thesis", "timestep": "thesis", "springs": "axial",
                                 "contact": "peripheral", "dents": "thesis", "separation": "thesis",
                                 "cutter": "thesis", "sleep": "off"}
    plain = parse_scene_text(GOOD, "s")
    assert plain.methods() == {"integrator": "verlet", "damping": "hysteretic", "timestep": "stable",
                               "springs": "diagonal", "contact": "all", "dents": "plastic", "separation": "full",
                               "cutter": "exact", "sleep": "on"}
    assert plain.methods(classic_flag=True, overrides={"springs": "diagonal"})["springs"] == "diagonal"
    assert plain.methods(classic_flag=True)["damping"] == "thesis"


def test_missing_file_is_a_clear_error(tmp_path, capsys):
    rc = sim_main([str(tmp_path / "nope.dat"), "-o", str(tmp_path / "o"), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 2 and "cannot read scene file" in err and "Traceback" not in err


def test_material_properties_give_the_thresholds_they_stand_for():
    """yield / youngs and strength / youngs are the dent and fracture
    thresholds exactly; toughness gives a breaking stretch that grows as the
    spacing shrinks (1/√l in 3D)."""
    from acme_classic.model import build_world
    text = insert(insert(GOOD, 10, "  yield 6"), 11, "  strength 45")
    world = build_world(parse_scene_text(text, "s"), {})
    mat = world.objects.head.material
    assert mat.dent == 6 / 300 and mat.fracture == 45 / 300
    sphere = """extents 0 0 0 40 40 40\nobject b\n type sphere\n center 20 20 20\n radius 5\n mass 1\n youngs 300
 restitution 1\n toughness 0.5\n cells CELLS\nend\n"""
    f8, f16 = (build_world(parse_scene_text(sphere.replace("CELLS", str(n)), "s"), {}).objects.head.material.fracture
               for n in (8, 16))
    l8 = 10 / 8
    assert f8 == pytest.approx((35 * 0.5 / (71 * 300 * l8)) ** 0.5, rel=1e-12)   # the diagonal lattice's f
    assert f16 / f8 == pytest.approx(2 ** 0.5, rel=1e-12)


# -- lines end at \n (and \r\n) only ------------------------------------------------------
HIDDEN = ["\u2028", "\u2029", "\x85", "\x0b", "\x0c", "\x1c", "\x00", "\x7f", "\x9b", "\r"]


@pytest.mark.parametrize("char", HIDDEN, ids=[f"U+{ord(c):04X}" for c in HIDDEN])
def test_a_hidden_line_break_is_an_error_on_the_line_an_editor_shows(tmp_path, capsys, char):
    """``# comment<U+2028>gravity 0 -50`` is one line in every editor and in
    grep: a comment.  str.splitlines() would apply the gravity and count one
    line more; the parser must refuse it on the comment's own line."""
    text = insert(GOOD, 2, f"# a comment{char}gravity 0 -50")
    path = tmp_path / "scene.dat"
    path.write_bytes(text.encode("utf-8"))
    rc = sim_main([str(path), "-o", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert rc == 2, err
    assert err.startswith(f"{path}:2: "), err
    assert f"U+{ord(char):04X}" in err and "column 12" in err, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err


def test_crlf_lines_and_tabs_parse_and_count_as_an_editor_counts():
    crlf = GOOD.replace("  mass 1\n", "\tmass\t1\n").replace("\n", "\r\n")
    scene = parse_scene_text(crlf, "scene.dat")
    assert scene.objects[0].mass == 1.0 and scene.last_line == GOOD.count("\n")
    with pytest.raises(SceneError) as caught:
        parse_scene_text(with_line(GOOD, 20, "  mass -1").replace("\n", "\r\n"), "scene.dat")
    assert caught.value.line == 20


def test_a_frame_file_given_as_a_scene_is_called_a_frame_file(tmp_path, capsys):
    """It was 'unknown keyword 'ACME-FRAME'; did you mean 'frames'?'."""
    scene = tmp_path / "scene.dat"
    scene.write_text(GOOD)
    assert sim_main([str(scene), "-o", str(tmp_path / "run"), "--quiet", "--frames", "1"]) == 0
    capsys.readouterr()
    (frame,) = (tmp_path / "run").glob("frame*.txt")
    assert sim_main([str(frame), "--plan"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"{frame}:1: this is a frame file") and "did you mean" not in err, err
