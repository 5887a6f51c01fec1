"""animate.py (ch. 6): GIFs with one image per frame, colours where the
objects are, nearer particles drawn over farther ones, clear errors."""

import os

import numpy as np
import pytest
from PIL import Image

from acme_classic.animate import Projector
from acme_classic.commands.frame_tools import animate_main as main
from acme_classic.frames import write_frame


def disc(center, radius, spacing):
    r = np.arange(-radius, radius + 1e-9, spacing)
    g = np.array(np.meshgrid(*(r,) * len(center), indexing="ij")).reshape(len(center), -1).T
    return g[(g ** 2).sum(axis=1) <= radius ** 2] + np.asarray(center, float)


def write_run(folder, frames, dim=2):
    os.makedirs(folder, exist_ok=True)
    lo, hi = (0,) * dim, (40,) * dim
    for i, objects in enumerate(frames):
        write_frame(os.path.join(folder, f"frame{i:04d}.txt"), i, i * 10, i * 0.05, lo, hi, objects)


def test_gif_has_one_image_per_frame_and_object_colours(tmp_path, capsys):
    frames = []
    for i in range(5):
        frames.append([("red", (255, 0, 0), disc((10 + i, 20), 4, 0.5)),
                       ("blue", (0, 0, 255), disc((30 - i, 20), 4, 0.5))])
    write_run(tmp_path, frames)
    assert main([str(tmp_path), "--size", "200x160", "--quiet"]) == 0
    gif = Image.open(tmp_path / "animation.gif")
    assert gif.size == (200, 160)
    assert gif.n_frames == 5
    proj = Projector((0, 0), (40, 40), (200, 160), "xy")
    for i in range(5):
        gif.seek(i)
        rgb = gif.convert("RGB")
        for center, colour in (((10 + i, 20), (255, 0, 0)), ((30 - i, 20), (0, 0, 255))):
            x, y = proj.pixels(np.array([center], float))
            px = rgb.getpixel((int(round(x[0])), int(round(y[0]))))
            assert all(abs(a - b) < 40 for a, b in zip(px, colour)), (i, px, colour)


def test_png_per_frame(tmp_path):
    write_run(tmp_path, [[("a", (0, 255, 0), disc((20, 20), 5, 1.0))]] * 3)
    assert main([str(tmp_path), "--png", "--quiet", "-o", str(tmp_path / "x.gif")]) == 0
    assert sorted(p for p in os.listdir(tmp_path) if p.endswith(".png")) == [f"frame{i:04d}.png" for i in range(3)]
    assert Image.open(tmp_path / "x.gif").n_frames == 3


def test_nearer_sphere_is_drawn_over_the_farther_one(tmp_path):
    """xy view looks down the z axis from +z: the sphere at larger z is in front."""
    back = ("back", (255, 0, 0), disc((20, 20, 10), 5, 1.0))
    front = ("front", (0, 0, 255), disc((21, 20, 30), 5, 1.0))
    for order in ([back, front], [front, back]):          # file order must not matter
        folder = tmp_path / order[0][0]
        write_run(folder, [order], dim=3)
        assert main([str(folder), "--size", "200x200", "--quiet"]) == 0
        rgb = Image.open(folder / "animation.gif").convert("RGB")
        proj = Projector((0, 0, 0), (40, 40, 40), (200, 200), "xy")
        x, y = proj.pixels(np.array([[20.5, 20, 0]]))
        r, g, b = rgb.getpixel((int(x[0]), int(y[0])))
        assert b > 100 and r < 60, (r, g, b)


@pytest.mark.parametrize("case", ["missing", "empty", "truncated", "garbage"])
def test_malformed_input_is_one_clear_line(tmp_path, capsys, case):
    folder = tmp_path / "run"
    if case != "missing":
        folder.mkdir()
    if case in ("truncated", "garbage"):
        write_run(folder, [[("a", (0, 255, 0), disc((20, 20), 5, 1.0))]] * 2)
        path = folder / "frame0001.txt"
        lines = path.read_text().splitlines()
        if case == "truncated":
            path.write_text("\n".join(lines[:20]) + "\n")
        else:
            lines[3] = "time soon"
            path.write_text("\n".join(lines) + "\n")
    rc = main([str(folder), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    if case in ("truncated", "garbage"):
        assert "frame0001.txt:" in err
    if case == "garbage":
        assert "frame0001.txt:4:" in err


@pytest.mark.parametrize("spacing_px", [1.3, 1.6, 1.9])
def test_particles_a_pixel_or_two_apart_leave_no_gaps(tmp_path, spacing_px):
    """A dense lattice drawn at 1-2 pixels per spacing covers its object:
    no background pixel inside it (no moiré of dark lines)."""
    size = 200
    spacing = spacing_px * 40 / size / 0.9           # the box takes about 90% of the image
    write_run(tmp_path, [[("a", (0, 255, 0), disc((20, 20), 10, spacing))]])
    assert main([str(tmp_path), "--png", "--quiet", "--size", f"{size}x{size}", "-o", str(tmp_path / "x.gif")]) == 0
    rgb = np.asarray(Image.open(tmp_path / "frame0000.png").convert("RGB")).astype(int)
    proj = Projector((0, 0), (40, 40), (size, size), "xy")
    x, y = proj.pixels(np.array([[20.0, 20.0], [27.0, 20.0]]))
    cx, cy, r = int(round(x[0])), int(round(y[0])), int(abs(x[1] - x[0]))
    inner = rgb[cy - r:cy + r, cx - r:cx + r]        # a square well inside the disc
    assert (inner[..., 1] > 100).all(), np.argwhere(inner[..., 1] <= 100)[:5]


def colours_at(gif, proj, points):
    rgb = gif.convert("RGB")
    x, y = proj.pixels(np.asarray(points, float))
    return [rgb.getpixel((int(round(a)), int(round(b)))) for a, b in zip(x, y)]


def test_colour_by_piece_and_by_class(tmp_path, capsys):
    """``--colour-by thesis`` draws two pieces of one parent in its colour;
    ``piece`` in two different colours; ``class`` each particle by its class
    (frames with velocities and classes, as ``--frame-data full`` writes)."""
    from acme_classic.animate import CLASS_COLOURS
    left, right = disc((12, 20), 4, 0.5), disc((28, 20), 4, 0.5)
    classes = [np.where(np.abs(pts[:, 0] - c) > 3.6, 7, 2).astype(np.int8) for pts, c in ((left, 12), (right, 28))]
    objects = [("rock.1", (200, 120, 40), left, np.zeros_like(left), classes[0]),
               ("rock.2", (200, 120, 40), right, np.zeros_like(right), classes[1])]
    os.makedirs(tmp_path, exist_ok=True)
    write_frame(os.path.join(tmp_path, "frame0000.txt"), 0, 0, 0.0, (0, 0), (40, 40), objects, full=True)
    proj = Projector((0, 0), (40, 40), (200, 200), "xy")
    centres = [(12, 20), (28, 20)]
    seen = {}
    for mode in ("thesis", "piece", "class"):
        out = str(tmp_path / f"{mode}.gif")
        assert main([str(tmp_path), "-o", out, "--size", "200x200", "--quiet", "--colour-by", mode]) == 0
        seen[mode] = colours_at(Image.open(out), proj, centres + [(8.0, 20), (32.0, 20)])
    near = lambda a, b: max(abs(x - y) for x, y in zip(a, b)) <= 12        # GIF palette rounding
    assert near(seen["thesis"][0], (200, 120, 40)) and near(seen["thesis"][1], (200, 120, 40))
    assert not near(seen["piece"][0], seen["piece"][1])
    assert near(seen["class"][0], CLASS_COLOURS[2][1]) and near(seen["class"][1], CLASS_COLOURS[2][1])
    assert near(seen["class"][2], CLASS_COLOURS[7][1]) and near(seen["class"][3], CLASS_COLOURS[7][1])


def test_colour_by_class_needs_full_frames(tmp_path, capsys):
    write_run(tmp_path, [[("a", (255, 0, 0), disc((10, 20), 4, 0.5))]])
    assert main([str(tmp_path), "--quiet", "--colour-by", "class"]) == 2
    assert "--frame-data full" in capsys.readouterr().err
    assert not os.path.exists(tmp_path / "animation.gif")


def test_colour_by_class_draws_a_key_of_every_class_colour(tmp_path):
    """The key, top right: a swatch of each class's colour (the thesis's names beside them)."""
    from acme_classic.animate import CLASS_COLOURS
    pts = disc((20, 20), 4, 0.5)
    objects = [("a", (200, 120, 40), pts, np.zeros_like(pts), np.full(len(pts), 2, np.int8))]
    write_frame(os.path.join(tmp_path, "frame0000.txt"), 0, 0, 0.0, (0, 0), (40, 40), objects, full=True)
    assert main([str(tmp_path), "--size", "400x300", "--quiet", "--colour-by", "class", "--png"]) == 0
    image = np.asarray(Image.open(tmp_path / "frame0000.png").convert("RGB")).astype(int)
    corner = image[:90, 200:]                                  # the key's corner, away from the disc
    for name, rgb in CLASS_COLOURS.values():
        hits = (np.abs(corner - np.array(rgb)).max(axis=2) <= 2).sum()
        assert hits >= 30, (name, hits)                       # an 8-pixel swatch
    assert main([str(tmp_path), "--size", "400x300", "--quiet", "--png", "-o", str(tmp_path / "t.gif")]) == 0
    plain = np.asarray(Image.open(tmp_path / "frame0000.png").convert("RGB")).astype(int)[:90, 200:]
    assert (np.abs(plain - np.array(CLASS_COLOURS[5][1])).max(axis=2) <= 2).sum() == 0    # no key without it


@pytest.mark.parametrize("up", [(0, 1, 0), (0, 0, 1), (1, 0, 0), (0, -1, 0), (0.6, 0.8, 0)])
def test_iso_puts_up_straight_up_on_the_image(up):
    """--view iso: the scene's up (opposite its gravity) is straight up on the
    image, seen from 35.26° above the horizontal (an isometric view)."""
    up = np.asarray(up, float) / np.linalg.norm(up)
    proj = Projector((0, 0, 0), (40, 40, 40), (300, 300), "iso", up=up)
    base = np.array([20.0, 20.0, 20.0])
    x, y = proj.pixels(np.array([base, base + 5 * up]))
    assert abs(x[1] - x[0]) < 1e-9 and y[1] < y[0] - 1
    assert proj.toward @ up == pytest.approx(1 / np.sqrt(3))
    assert proj.right @ up == pytest.approx(0, abs=1e-12)


@pytest.mark.parametrize("gravity, axis", [("0 -9.8 0", 1), ("0 0 -9.8", 2)])
def test_iso_draws_a_scene_upright_for_its_gravity(tmp_path, gravity, axis):
    """Two spheres one above the other (along the axis opposite the scene's
    gravity): under --view iso the upper one is drawn straight above the lower."""
    from acme_classic.commands.sim import main as sim_main
    from helpers import scene_text
    low, high = [20, 20, 20], [20, 20, 20]
    low[axis], high[axis] = 11, 29
    objs = [{"name": n, "type": "sphere", "velocity": "0 0 0", "color": c, "mass": 1, "youngs": 300,
             "restitution": 0.8, "cells": 4, "center": " ".join(map(str, p)), "radius": 3}
            for n, c, p in (("low", "255 0 0", low), ("high", "0 0 255", high))]
    (tmp_path / "s.dat").write_text(scene_text(objs, dim=3, frames=2, frame_time=0.001, gravity=gravity))
    out = tmp_path / "run"
    assert sim_main([str(tmp_path / "s.dat"), "-o", str(out), "--quiet"]) == 0
    assert main([str(out), "--view", "iso", "--png", "--size", "200x200", "--quiet"]) == 0
    rgb = np.asarray(Image.open(out / "frame0000.png").convert("RGB")).astype(int)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    centres = []
    for mask in ((r > 60) & (r > 2 * np.maximum(g, b)), (b > 60) & (b > 2 * np.maximum(r, g))):
        ys, xs = np.nonzero(mask)
        assert len(xs) > 20
        centres.append((xs.mean(), ys.mean()))
    (x_low, y_low), (x_high, y_high) = centres
    assert y_high < y_low - 20 and abs(x_high - x_low) < 3, centres
