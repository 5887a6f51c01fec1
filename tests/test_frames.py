"""frames.py and acme-sim end to end (docs/FORMATS.md, 'Frame files', 'stats.csv' and
'Commands'): files, headers, stats,
overwrite protection, exit codes."""

import os

import numpy as np
import pytest

from acme_classic.commands.sim import main as sim_main
from acme_classic.frames import STATS_COLUMNS, FrameError, list_frames, read_frame, read_stats

from helpers import circle, scene_text

TWO = scene_text([circle("left", (14, 20), 4, (2, 0), cells=6), circle("right", (26, 20), 4, (-2, 0), cells=6)],
                 frames=6, frame_time=0.2)


def run(tmp_path, text=TWO, *flags):
    scene = tmp_path / "scene.dat"
    scene.write_text(text)
    out = tmp_path / "out"
    rc = sim_main([str(scene), "-o", str(out), "--quiet", *flags])
    return rc, out


def test_frames_and_stats_layout(tmp_path):
    rc, out = run(tmp_path)
    assert rc == 0
    names = sorted(os.listdir(out))
    assert names == (["checkpoint.npz"] + [f"frame{i:04d}.txt" for i in range(6)]
                     + ["pieces.csv", "run.json", "stats.csv"])   # no temporaries
    lines = (out / "frame0000.txt").read_text().splitlines()
    assert lines[:6] == ["ACME-FRAME 1", "frame 0", "step 0", "time 0", "extents 0 0 40 40", "objects 2"]
    assert lines[6].startswith("object left 200 50 50 ")
    frame = read_frame(str(out / "frame0005.txt"))
    assert frame.number == 5 and frame.time == pytest.approx(1.0) and frame.dim == 2
    assert [name for name, _, _ in frame.objects] == ["left", "right"]
    stats = read_stats(str(out))
    assert (out / "stats.csv").read_text().splitlines()[0] == ",".join(STATS_COLUMNS)
    assert [row["frame"] for row in stats] == list(range(6))
    assert [row["time"] for row in stats] == pytest.approx([0, 0.2, 0.4, 0.6, 0.8, 1.0])
    assert all(row["momentum_z"] == 0 for row in stats)
    # the objects collided: pairs seen, and particle counts match the frames
    assert max(row["colliding_pairs"] for row in stats) > 0
    assert stats[0]["particles"] == sum(len(pos) for _, _, pos in frame.objects)


def test_frame_positions_keep_nine_digits(tmp_path, engine):
    from acme_classic.simulation import Simulation
    from helpers import parse
    sim = Simulation(parse(TWO), frames=3, engine=engine)
    sim.run(str(tmp_path / "o"))
    frame = read_frame(str(tmp_path / "o" / "frame0002.txt"))
    sim.engine.sync()
    assert len(frame.objects) == len(sim.world.objects) == 2
    for obj, (name, color, pos) in zip(sim.world.objects, frame.objects):
        assert name == obj.name and color == obj.color
        assert len(pos) == obj.n_particles == len(list(obj.particles()))
        for p, q in zip(obj.particles(), pos):
            assert q == pytest.approx(p.pos, rel=1e-9, abs=0)


def test_interval_mode_counts_intervals(tmp_path):
    text = TWO.replace("frame_time 0.2", "interval 3")
    rc, out = run(tmp_path, text)
    assert rc == 0
    assert [row["step"] for row in read_stats(str(out))] == [0, 3, 6, 9, 12, 15]


def test_flags_override_directives(tmp_path):
    rc, out = run(tmp_path, TWO, "--frames", "3", "--interval", "2", "--classic")
    assert rc == 0
    assert [row["step"] for row in read_stats(str(out))] == [0, 2, 4]


def test_refuses_to_overwrite_without_force(tmp_path, capsys):
    rc, out = run(tmp_path)
    assert rc == 0
    before = (out / "frame0003.txt").read_text()
    rc, _ = run(tmp_path, TWO.replace("frames 6", "frames 2"))
    assert rc == 2 and "--force" in capsys.readouterr().err
    assert (out / "frame0003.txt").read_text() == before
    (out / "animation.gif").write_bytes(b"GIF89a")  # what acme-animate made of the old frames
    (out / "frame0005.png").write_bytes(b"\x89PNG\r\n\x1a\n")
    (out / "notes.txt").write_text("mine")
    rc, _ = run(tmp_path, TWO.replace("frames 6", "frames 2"), "--force")
    assert rc == 0
    assert len(list_frames(str(out))) == 2          # old frames replaced, not mixed
    assert not (out / "animation.gif").exists() and not (out / "frame0005.png").exists()
    assert (out / "notes.txt").read_text() == "mine"      # anything else stays


def test_unstable_run_exits_3_and_keeps_frames(tmp_path, capsys):
    """A stiff slow impact with the 1991 timestep rule explodes at contact."""
    stiff = scene_text([circle("left", (15.2, 20), 4, (0.01, 0), cells=6, youngs=1e6),
                        circle("right", (24.8, 20), 4, (-0.01, 0), cells=6, youngs=1e6)],
                       frames=30, frame_time=2)
    rc, out = run(tmp_path, stiff, "--classic")
    err = capsys.readouterr().err
    assert rc == 3
    assert "unstable at step" in err and "--timestep stable" in err
    frames = list_frames(str(out))
    assert frames and all(read_frame(f) for f in frames)    # whole and readable
    assert len(read_stats(str(out))) == len(frames)


def test_read_frame_reports_file_and_line(tmp_path):
    rc, out = run(tmp_path)
    path = out / "frame0001.txt"
    lines = path.read_text().splitlines()
    lines[9] = "1.0 abc"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(FrameError) as info:
        read_frame(str(path))
    assert f"{path}:10:" in str(info.value)
    path.write_text("\n".join(lines[:8]) + "\n")
    with pytest.raises(FrameError, match="ends early"):
        read_frame(str(path))


def test_frame_digits_grow_with_frame_count(tmp_path):
    text = TWO.replace("frames 6", "frames 12000").replace("frame_time 0.2", "frame_time 1e-9")
    rc, out = run(tmp_path, text, "--frames", "3")
    assert rc == 0
    from acme_classic.frames import frame_name
    assert frame_name(5, 12000) == "frame00005.txt" and frame_name(5, 10) == "frame0005.txt"


def test_full_frames_carry_velocities_and_classes_that_agree_with_the_run(tmp_path, engine):
    """``--frame-data full``: the positions are those of the plain frames to
    the bit, Σ m·v over the velocities is stats.csv's momentum, the classes are
    the particles' own (codes of ``classes``), and a plain reader that drops
    what follows '#' reads the positions unchanged."""
    from acme_classic.commands.sim import main as sim_main
    from acme_classic.classes import COLLIDING, PERIPHERAL
    scene = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "input", "walk_circles.dat")
    plain, full = str(tmp_path / "plain"), str(tmp_path / "full")
    for out, data in ((plain, "positions"), (full, "full")):
        assert sim_main([scene, "-o", out, "--quiet", "--engine", engine, "--frames", "4", "--frame-data", data]) == 0
    rows = read_stats(full)
    assert rows == read_stats(plain)
    for i, row in enumerate(rows):
        a, b = read_frame(os.path.join(plain, f"frame{i:04d}.txt")), read_frame(os.path.join(full, f"frame{i:04d}.txt"))
        assert not a.full and b.full
        for (na, ca, pa), (nb, cb, pb) in zip(a.objects, b.objects):
            assert (na, ca) == (nb, cb) and np.array_equal(pa, pb)
        m = 1.0 / 61                                          # each circle: mass 1 over 61 particles
        momentum = sum(m * v.sum(axis=0) for v in b.velocities)
        assert momentum == pytest.approx([row["momentum_x"], row["momentum_y"]], abs=1e-8)
        codes = np.concatenate(b.classes)
        assert set(codes) <= {1, 2, 5, 6, 7, 8}
        assert (np.count_nonzero(codes >= 5) == row["affected"])
        if i == 0:
            assert set(codes) == {PERIPHERAL, 2}               # nothing affected before the first interval
        with open(os.path.join(full, f"frame{i:04d}.txt")) as fh:
            first, *rest = fh.read().split("\n")
        assert first == "ACME-FRAME 1 # columns x y # vx vy class id"
        stripped = os.path.join(str(tmp_path), "stripped.txt")
        with open(stripped, "w") as fh:
            fh.write("\n".join([first.split("#")[0].strip()] + [r.split("#")[0].rstrip() for r in rest]))
        c = read_frame(stripped)
        assert all(np.array_equal(pa, pc) for (_, _, pa), (_, _, pc) in zip(a.objects, c.objects))
    assert row["colliding_pairs"] > 0 and COLLIDING in codes      # the last frame is in contact


def test_precision_single_runs_and_says_so(tmp_path, capsys):
    """``--precision single`` writes the same files, says so in the summary,
    and is refused with the linked engine (nothing written)."""
    rc, out = run(tmp_path, TWO, "--precision", "single")
    assert rc == 0 and "single precision" in capsys.readouterr().out
    single = read_frame(str(out / "frame0005.txt"))
    rc, ref = run(tmp_path, TWO, "--force")
    double = read_frame(str(ref / "frame0005.txt"))
    for (_, _, a), (_, _, b) in zip(single.objects, double.objects):
        assert np.abs(np.asarray(a) - np.asarray(b)).max() < 1e-5
    with pytest.raises(SystemExit) as exc:
        sim_main([str(tmp_path / "scene.dat"), "-o", str(tmp_path / "lk"), "--engine", "linked", "--precision", "single"])
    assert exc.value.code == 2 and not (tmp_path / "lk").exists()
    assert "numpy engine" in capsys.readouterr().err


def two_runs_in_one_folder(tmp_path, how):
    """A folder holding the frames of two runs, as users have made them."""
    import shutil
    for sub in ("a", "b"):
        (tmp_path / sub).mkdir()
    rc, a = run(tmp_path / "a")
    assert rc == 0
    rc, b = run(tmp_path / "b", TWO.replace("extents 0 0 40 40", "extents 0 0 50 40") if how == "extents" else TWO)
    assert rc == 0
    if how == "appended":              # B's frames numbered on from A's: its time starts again at 0
        for i, path in enumerate(list_frames(str(b))):
            text = open(path).read().replace(f"frame {i}\n", f"frame {6 + i}\n", 1)
            (a / f"frame{6 + i:04d}.txt").write_text(text)
        return a, a / "frame0006.txt", "time 0 is not after"
    if how == "extents":               # the same numbers, one file replaced by B's
        shutil.copy(b / "frame0003.txt", a / "frame0003.txt")
        return a, a / "frame0003.txt", "other extents than frame0002.txt"
    shutil.copy(b / "frame0002.txt", a / "frame00000.txt")     # a 5-digit frame 0 (a longer run's)
    return a, a / "frame00000.txt", "frame 0 after frame0000.txt"


@pytest.mark.parametrize("how", ["appended", "extents", "two frame 0s"])
@pytest.mark.parametrize("tool", ["acme-animate", "acme-export"])
def test_a_folder_of_two_runs_is_refused_naming_the_first_file_that_breaks_it(tmp_path, capsys, how, tool):
    from acme_classic.commands.frame_tools import animate_main as animate
    from acme_classic.commands.frame_tools import export_main as export
    folder, culprit, words = two_runs_in_one_folder(tmp_path, how)
    capsys.readouterr()
    main = animate if tool == "acme-animate" else export
    assert main([str(folder), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"{tool}: {culprit}") and words in err, err
    assert not [n for n in os.listdir(folder) if n.startswith(("animation", "export", "."))]


def test_pieces_csv_names_every_piece_root_k_with_its_parent_step_time_and_size(tmp_path, engine):
    """A brittle disc hit hard: every piece at any depth is ``disc.K``, K
    counting up over the run, and ``pieces.csv`` has a row for each, its
    parent a name that existed before it."""
    from acme_classic.frames import PIECES_NAME
    disc = circle("disc", (22, 20), 5, (0, 0), cells=12, youngs=300, restitution=1, fracture=0.05)
    ball = circle("ball", (12, 20), 3, (30, 0), cells=8, youngs=3000, restitution=1)
    rc, out = run(tmp_path, scene_text([disc, ball], frames=6, frame_time=0.04), "--engine", engine)
    assert rc == 0
    rows = [line.split(",") for line in (out / PIECES_NAME).read_text().splitlines()]
    assert rows[0] == ["piece", "parent", "step", "time", "particles"]
    pieces = rows[1:]
    assert len(pieces) >= 3
    assert [p[0] for p in pieces] == [f"disc.{k}" for k in range(1, len(pieces) + 1)]
    seen = {"disc"}
    for name, parent, step, time, particles in pieces:
        assert parent in seen and int(particles) >= 1 and float(time) > 0 and int(step) > 0
        seen.add(name)
    assert any(p[1] != "disc" for p in pieces)                 # a piece broke again: still disc.K
    last = read_frame(list_frames(str(out))[-1])
    assert all(n == "ball" or (n.startswith("disc.") and n.count(".") == 1) for n, _, _ in last.objects)
    total = {n: len(p) for n, _, p in last.objects}
    sizes = {p[0]: int(p[4]) for p in pieces}
    assert all(total[n] == sizes[n] for n in total if n != "ball")


def _mutate(lines, how):
    """A frame file's lines (2D, two objects) damaged as hand-made folders are."""
    lines = list(lines)
    first = next(i for i, line in enumerate(lines) if line.startswith("object "))
    if how == "negative objects":
        lines[5] = "objects -5"
        return lines, 6
    if how == "zero extents":
        lines[4] = "extents 0 0 0 0"
        return lines, 5
    if how == "nan extents":
        lines[4] = "extents 0 0 nan 40"
        return lines, 5
    if how == "colour 999":
        words = lines[first].split()
        lines[first] = " ".join(["object", words[1], "999", *words[3:]])
        return lines, first + 1
    if how == "negative particles":
        words = lines[first].split()
        lines[first] = " ".join([*words[:5], "-3"])
        return lines, first + 1
    if how in ("nan coordinate", "inf coordinate"):
        lines[first + 2] = "nan 20" if how == "nan coordinate" else "12 -inf"
        return lines, first + 3
    if how == "extra particle line":
        lines.insert(len(lines), "12.5 20")
        return lines, len(lines)
    raise ValueError(how)


DAMAGE = ["negative objects", "zero extents", "nan extents", "colour 999", "negative particles", "nan coordinate",
          "inf coordinate", "extra particle line"]


@pytest.mark.parametrize("how", DAMAGE)
def test_a_damaged_frame_is_a_frame_error_at_its_line(tmp_path, how):
    rc, out = run(tmp_path, TWO, "--frames", "2")
    assert rc == 0
    path = out / "frame0001.txt"
    lines, line = _mutate(path.read_text().splitlines(), how)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(FrameError) as info:
        read_frame(str(path))
    assert str(info.value).startswith(f"{path}:{line}: "), str(info.value)


@pytest.mark.parametrize("how", DAMAGE)
@pytest.mark.parametrize("tool", ["acme-animate", "acme-export"])
def test_the_frame_tools_say_where_a_hand_made_frame_is_wrong(tmp_path, capsys, tool, how):
    from acme_classic.commands.frame_tools import animate_main, export_main
    rc, out = run(tmp_path, TWO, "--frames", "2")
    assert rc == 0
    path = out / "frame0000.txt"
    lines, line = _mutate(path.read_text().splitlines(), how)
    path.write_text("\n".join(lines) + "\n")
    capsys.readouterr()
    main = animate_main if tool == "acme-animate" else export_main
    assert main([str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == err.splitlines()[0] and err.startswith(f"{tool}: {path}:{line}: "), err


def test_a_frame_of_another_run_with_the_same_extents_is_refused(tmp_path, capsys):
    """Another 2D scene in the same box: other objects, other particle counts."""
    import shutil
    from acme_classic.frames import read_run
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    rc, a = run(tmp_path / "a", TWO, "--frames", "3")
    other = scene_text([circle("ball", (10, 20), 3, (1, 0), cells=8), circle("right", (26, 20), 4, (-2, 0), cells=8)],
                       frames=3, frame_time=0.2)
    rc2, b = run(tmp_path / "b", other)
    assert rc == rc2 == 0
    shutil.copy(b / "frame0002.txt", a / "frame0002.txt")
    with pytest.raises(FrameError, match="frame0001.txt") as info:
        list(read_run(list_frames(str(a))))
    assert str(info.value).startswith(str(a / "frame0002.txt"))
    shutil.copy(b / "frame0001.txt", a / "frame0001.txt")   # and the frame before it of the same other run too
    with pytest.raises(FrameError):
        list(read_run(list_frames(str(a))))


def test_stats_gravity_column_closes_the_balance_the_summary_and_sweep_report(tmp_path, capsys):
    """A disc falling under gravity, nothing to hit: kinetic + potential grows
    as it falls, kinetic + potential + gravity + dropped stays; the summary
    line's energies and acme-sweep's measures are that same sum."""
    import re
    from acme_classic.commands.measures import measure_run
    fall = scene_text([circle("disc", (20, 30), 3, (1, 0), cells=6)], frames=4, frame_time=0.2, gravity="0 -2")
    rc, out = run(tmp_path, fall)
    assert rc == 0
    header = (out / "stats.csv").read_text().splitlines()[0].split(",")
    assert header[-1] == "gravity" and tuple(header) == STATS_COLUMNS
    rows = read_stats(str(out))
    balance = [r["kinetic"] + r["potential"] + r["gravity"] + r["dropped"] for r in rows]
    assert rows[0]["gravity"] == pytest.approx(1 * 2 * 30, rel=0.02)       # m·|g|·height above the floor y = 0
    assert rows[-1]["kinetic"] + rows[-1]["potential"] > 1.5 * (rows[0]["kinetic"] + rows[0]["potential"])
    assert balance == pytest.approx([balance[0]] * len(rows), rel=1e-6)
    start, end = map(float, re.search(r"energy (\S+) -> (\S+) ", capsys.readouterr().out).groups())
    assert (start, end) == (pytest.approx(balance[0], rel=1e-5), pytest.approx(balance[-1], rel=1e-5))
    got = measure_run(str(out))
    assert (got["energy_start"], got["energy_end"]) == (pytest.approx(balance[0]), pytest.approx(balance[-1]))
    (tmp_path / "flat").mkdir()
    rc, flat = run(tmp_path / "flat", TWO, "--frames", "2")
    assert rc == 0 and all(r["gravity"] == 0 for r in read_stats(str(flat)))



# -- particle ids ---------------------------------------------------------------------

def _full_objects():
    """Two objects as ``Engine.frame_objects(full=True)`` gives them, with ids."""
    a = (np.array([[1.0, 2.0], [1.5, 2.0]]), np.array([[0.25, 0.0], [0.5, -1.0]]), np.array([1, 7]), np.array([0, 1]))
    b = (np.array([[5.0, 5.0]]), np.array([[-1.0, 0.0]]), np.array([5]), np.array([2]))
    return [("a", (1, 2, 3), *a), ("b.1", (4, 5, 6), *b)]


def test_full_frames_carry_each_particles_id_and_read_it_back(tmp_path):
    from acme_classic.frames import frame_ids, write_frame
    path = str(tmp_path / "frame0003.txt")
    write_frame(path, 3, 30, 0.5, (0, 0), (10, 10), _full_objects(), full=True)
    lines = open(path).read().splitlines()
    assert lines[0] == "ACME-FRAME 1 # columns x y # vx vy class id"
    assert lines[7] == "1 2 # 0.25 0 1 0" and lines[10] == "5 5 # -1 0 5 2"
    frame = read_frame(path)
    assert [i.tolist() for i in frame.ids] == [[0, 1], [2]] and frame.ids[0].dtype == np.int64
    assert [c.tolist() for c in frame.classes] == [[1, 7], [5]]
    assert [i.tolist() for i in frame_ids(frame)] == [[0, 1], [2]]
    # the thesis's frame is unchanged: no '#', no id
    write_frame(path, 3, 30, 0.5, (0, 0), (10, 10), [(n, c, p) for n, c, p, *_ in _full_objects()])
    assert open(path).read().splitlines()[0] == "ACME-FRAME 1" and "#" not in open(path).read()
    assert read_frame(path).ids is None


def test_full_frames_made_before_the_id_column_still_read(tmp_path):
    """A full frame of ``... class`` (no id): positions, velocities and classes as ever, ids None."""
    path = tmp_path / "frame0000.txt"
    path.write_text("ACME-FRAME 1 # columns x y # vx vy class\nframe 0\nstep 0\ntime 0\nextents 0 0 10 10\n"
                    "objects 1\nobject a 1 2 3 2\n1 2 # 0.25 0 1\n1.5 2 # 0.5 -1 7\n")
    frame = read_frame(str(path))
    assert frame.full and frame.ids is None and frame.classes[0].tolist() == [1, 7]
    assert frame.velocities[0].tolist() == [[0.25, 0.0], [0.5, -1.0]]


def test_ids_of_plain_frames_come_from_frame_0_and_a_piece_has_none(tmp_path):
    """Ids are given at creation in frame 0's order: an object with frame 0's
    name and count has frame 0's; a piece's particles are unknown (−1)."""
    from acme_classic.frames import frame_ids, write_frame
    pts = np.zeros((3, 2))
    write_frame(str(tmp_path / "frame0000.txt"), 0, 0, 0.0, (0, 0), (9, 9), [("a", (1, 1, 1), pts[:2]),
                                                                            ("b", (2, 2, 2), pts)])
    write_frame(str(tmp_path / "frame0001.txt"), 1, 5, 1.0, (0, 0), (9, 9), [("b", (2, 2, 2), pts),
                                                                            ("a.1", (1, 1, 1), pts[:1])])
    first, later = (read_frame(str(tmp_path / f"frame000{k}.txt")) for k in (0, 1))
    assert [i.tolist() for i in frame_ids(first)] == [[0, 1], [2, 3, 4]]
    assert [i.tolist() for i in frame_ids(later, first)] == [[2, 3, 4], [-1]]
    with pytest.raises(ValueError, match="frame 0"):
        frame_ids(later)


@pytest.mark.parametrize("row", ["1 2 # 0.25 0 1 -1", "1 2 # 0.25 0 1 0.5"])
def test_an_id_that_is_not_a_whole_number_is_a_frame_error_at_its_line(tmp_path, row):
    path = tmp_path / "frame0000.txt"
    path.write_text("ACME-FRAME 1 # columns x y # vx vy class id\nframe 0\nstep 0\ntime 0\nextents 0 0 10 10\n"
                    f"objects 1\nobject a 1 2 3 1\n{row}\n")
    with pytest.raises(FrameError, match=r"frame0000.txt:8: a particle id is a whole number"):
        read_frame(str(path))


def test_the_compiled_frame_text_writes_the_ids_to_the_byte():
    compiled_text = pytest.importorskip("acme_classic.engines.vector.compiled.text")
    from acme_classic.engines.vector import compiled
    if not compiled.AVAILABLE:
        pytest.skip("the compiled frame text needs numba")
    from acme_classic.frames import format_block, format_positions
    rng = np.random.default_rng(1)
    pos, extra = rng.normal(size=(50, 3)) * 10, np.concatenate([rng.normal(size=(50, 3)), np.full((50, 1), 7),
                                                              np.arange(10 ** 9, 10 ** 9 + 50)[:, None]], axis=1)
    assert format_block(pos, extra, compiled_text.format_rows) == format_positions(pos, extra)
