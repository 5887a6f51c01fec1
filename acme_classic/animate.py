"""The animator (thesis ch. 6), with Pillow: frame files in, an animated GIF
(and optionally one PNG per frame) out.

"After the simulation is done and all frames have been generated ... frames
are read from file and displayed on the screen consecutively."  Here the
screen is an image: the scene box, and every particle as a dot in its
object's colour, sized to the object's lattice spacing.  3D scenes are
projected for a view (``xy``, ``xz``, ``yz`` or ``iso``; ``iso`` stands the
scene upright, its up, opposite its gravity, straight up on the image);
nearer particles are drawn over farther ones (a per-pixel depth test) and
shaded by depth, so a sphere reads as a sphere.

Frames are streamed: one frame file is read, drawn into a numpy image buffer
(vectorised, no per-particle Python loop), reduced to a palette image and
handed on; only the small palette images are kept for the GIF.

Colours (``--colour-by``): ``thesis`` (the default) draws every particle in
its object's colour, pieces in their parent's (ch. 6: "the appropriate object
color"); ``piece`` gives every object of a frame its own hue, so the pieces
the chain algorithm found stand apart; ``class`` colours each particle by its
classification (frames made with ``acme-sim --frame-data full``).

This is the only module that imports Pillow; the simulator core never does.
"""

import math
import os
import time

import numpy as np

from .frames import FrameError, read_run, run_frames
from .outputs import atomic, check_output

try:
    from PIL import Image, ImageDraw
except ImportError:  # pragma: no cover - pillow is a dependency
    Image = ImageDraw = None

# --colour-by class: (name, colour) per class code (``classes``).
CLASS_COLOURS = {1: ("peripheral", (90, 140, 220)), 2: ("interior", (120, 120, 130)),
                 5: ("colliding peripheral", (235, 60, 50)), 6: ("affected interior", (230, 200, 60)),
                 7: ("affected peripheral", (240, 140, 40)), 8: ("colliding interior", (220, 60, 200))}
COLOUR_BY = ("thesis", "piece", "class")

BACKGROUND = (16, 16, 20)
BOX = (110, 110, 120)
CAPTION = (230, 230, 230)

# View: (right axis, up axis, toward-viewer axis) as unit vectors.
VIEWS = {
    "xy": ((1, 0, 0), (0, 1, 0), (0, 0, 1)),
    "xz": ((1, 0, 0), (0, 0, 1), (0, -1, 0)),
    "yz": ((0, 1, 0), (0, 0, 1), (1, 0, 0)),
}


def _iso_axes(up=(0.0, 1.0, 0.0)):
    """(right, screen up, toward the viewer) of the isometric view with the
    scene's ``up`` straight up on the image.  The viewer looks down at
    atan(1/√2) = 35.26° (toward·up = 1/√3, as (1, 1, 1) is to an axis),
    from the horizontal direction nearest (1, 1, 1): with y up that is the
    classic view along (1, 1, 1)."""
    up = np.asarray(up, dtype=float)
    up = up / np.linalg.norm(up)
    level = np.ones(3) - (np.ones(3) @ up) * up             # (1, 1, 1) made horizontal
    if np.linalg.norm(level) < 1e-9:                         # up along (1, 1, 1) itself
        level = np.array([1.0, -1.0, 0.0])
    level /= np.linalg.norm(level)
    toward = (up + math.sqrt(2.0) * level) / math.sqrt(3.0)
    screen_up = up - (up @ toward) * toward
    screen_up /= np.linalg.norm(screen_up)
    return np.cross(screen_up, toward), screen_up, toward


def scene_up(folder):
    """The scene's up for ``--view iso``: opposite its gravity, as the run's
    checkpoint records it; +y without gravity or a checkpoint
    (docs/FORMATS.md, "Axes, up and units")."""
    from .checkpoint import read_manifest
    gravity = (read_manifest(folder) or {}).get("gravity") or ()
    g = np.asarray(gravity, dtype=float)
    if len(g) != 3 or not np.isfinite(g).all() or not g.any():
        return (0.0, 1.0, 0.0)
    return tuple(-g / np.linalg.norm(g))


class Projector:
    """Scene coordinates -> pixel coordinates and depth for one view;
    ``up``, the scene's up (``scene_up``), is straight up in ``iso``."""

    def __init__(self, lo, hi, size, view, margin=12, caption=18, up=None):
        self.dim = len(lo)
        if self.dim == 2:
            self.right, self.up, self.toward = np.array([1.0, 0.0]), np.array([0.0, 1.0]), None
        elif view == "iso":
            self.right, self.up, self.toward = _iso_axes((0.0, 1.0, 0.0) if up is None else up)
        else:
            self.right, self.up, self.toward = (np.asarray(v, float) for v in VIEWS[view])
        grids = np.meshgrid(*[(a, b) for a, b in zip(lo, hi)], indexing="ij")
        self.corners = np.array(grids, dtype=float).reshape(self.dim, -1).T
        u, v = self.corners @ self.right, self.corners @ self.up
        self.u0, self.v1 = u.min(), v.max()
        width, height = size
        span_u, span_v = max(u.max() - self.u0, 1e-12), max(self.v1 - v.min(), 1e-12)
        self.scale = min((width - 2 * margin) / span_u, (height - 2 * margin - caption) / span_v)
        self.off_x = (width - self.scale * span_u) / 2
        self.off_y = caption + (height - caption - self.scale * span_v) / 2
        if self.toward is not None:
            w = self.corners @ self.toward
            self.w0, self.w1 = w.min(), w.max()

    def pixels(self, pts):
        """(n, dim) points -> float pixel x, y arrays (y grows downwards)."""
        x = self.off_x + (pts @ self.right - self.u0) * self.scale
        y = self.off_y + (self.v1 - pts @ self.up) * self.scale
        return x, y

    def depth(self, pts):
        """0 at the far side of the box, 1 at the near side (3D); ones in 2D."""
        if self.toward is None:
            return np.ones(len(pts))
        return (pts @ self.toward - self.w0) / max(self.w1 - self.w0, 1e-12)


def _disk_offsets(radius):
    """Pixel offsets of a particle's disk.  Below a radius of one pixel the
    disk is a square as wide as the spacing (1 or 2 pixels), so particles
    1-2 pixels apart still cover the object without a moiré of gaps."""
    if radius < 1.0:
        side = 2 if radius > 0.5 else 1
        dy, dx = np.mgrid[0:side, 0:side]
        return dx.ravel(), dy.ravel()
    r = max(0, int(math.ceil(radius - 0.5)))
    dy, dx = np.mgrid[-r:r + 1, -r:r + 1]
    keep = dx * dx + dy * dy <= max(radius, 0.5) ** 2 + 0.25
    return dx[keep], dy[keep]


def _spacing(points, dim):
    """Typical lattice spacing of an object: median nearest-neighbour distance
    of a sample of its particles."""
    n = len(points)
    if n < 2:
        return 1.0
    rng = np.random.default_rng(0)
    sample = points[rng.choice(n, size=min(n, 64), replace=False)]
    best = np.full(len(sample), np.inf)
    for start in range(0, n, 20000):
        chunk = points[start:start + 20000]
        d2 = ((sample[:, None, :] - chunk[None, :, :]) ** 2).sum(axis=2)
        d2[d2 == 0] = np.inf
        best = np.minimum(best, d2.min(axis=1))
    finite = best[np.isfinite(best)]
    return float(np.sqrt(np.median(finite))) if len(finite) else 1.0


def piece_colour(index):
    """A distinct bright hue for the index-th object of a frame (golden-angle steps)."""
    h = (index * 0.618033988749895) % 1.0
    i, f = int(h * 6), h * 6 - int(h * 6)
    v, s = 235, 0.75
    p, q, t = v * (1 - s), v * (1 - s * f), v * (1 - s * (1 - f))
    return [(v, t, p), (q, v, p), (p, v, t), (p, q, v), (t, p, v), (v, p, q)][i % 6]


class Renderer:
    """Draws frames of one run with a fixed view, size, dot sizes and colouring."""

    def __init__(self, first, size, view, colour_by="thesis", up=None):
        if colour_by == "class" and not first.full:
            raise FrameError(first.path, None, "--colour-by class needs the particles' classes: make the frames "
                             "with acme-sim --frame-data full")
        self.colour_by = colour_by
        self.size = size
        self.view = view if first.dim == 3 else "xy"
        self.proj = Projector(first.lo, first.hi, size, self.view, up=up)
        self.spacing = {}
        for name, _, pts in first.objects:
            self.spacing[name] = _spacing(pts, first.dim)

    def spacing_of(self, name, pts, dim):
        """Dot size of an object; a piece (``a.1``) takes its parent's."""
        key = name
        while key not in self.spacing and "." in key:
            key = key.rsplit(".", 1)[0]
        if key not in self.spacing:
            self.spacing[key] = _spacing(pts, dim)
        return self.spacing[key]

    def draw(self, frame):
        width, height = self.size
        proj = self.proj
        keys, depths, colors = [], [], []
        for index, (name, color, pts) in enumerate(frame.objects):
            if len(pts) == 0:
                continue
            if self.colour_by == "piece":
                color = piece_colour(index)
            elif self.colour_by == "class":
                table = np.zeros((9, 3))
                for code, (_, rgb) in CLASS_COLOURS.items():
                    table[code] = rgb
                color = table[frame.classes[index]]           # one colour per particle
            x, y = proj.pixels(pts)
            depth = proj.depth(pts)
            radius = 0.5 * self.spacing_of(name, pts, frame.dim) * proj.scale
            dx, dy = _disk_offsets(max(radius, 0.5))
            px = (np.rint(x)[:, None] + dx[None, :]).astype(np.int64)
            py = (np.rint(y)[:, None] + dy[None, :]).astype(np.int64)
            inside = (px >= 0) & (px < width) & (py >= 0) & (py < height)
            key = (py * width + px)[inside]
            dep = np.broadcast_to(depth[:, None], px.shape)[inside]
            if frame.dim == 3:
                # Depth shading over the object's own depth range: the near
                # side of a sphere bright, its rim dark, so it reads as a sphere.
                d_lo, d_span = depth.min(), max(np.ptp(depth), 1e-12)
                shade = 0.25 + 0.75 * (dep - d_lo) / d_span
            else:
                shade = np.ones_like(dep)
            base = np.asarray(color, float)
            if base.ndim == 2:                                # per particle: spread over its pixels
                base = np.broadcast_to(base[:, None, :], px.shape + (3,))[inside]
            rgb = np.clip(base.reshape(-1, 3) * shade[:, None], 0, 255)
            keys.append(key)
            depths.append(dep)
            colors.append(rgb)
        backdrop = Image.new("RGB", (width, height), BACKGROUND)
        self._draw_box(ImageDraw.Draw(backdrop))                  # behind the particles
        buf = np.asarray(backdrop, dtype=np.uint8).reshape(height * width, 3).copy()
        if keys:
            key = np.concatenate(keys)
            dep = np.concatenate(depths)
            rgb = np.concatenate(colors)
            # Depth test: per pixel keep the nearest (largest depth) sample.
            order = np.lexsort((-dep, key))
            key, rgb = key[order], rgb[order]
            first = np.ones(len(key), dtype=bool)
            first[1:] = key[1:] != key[:-1]
            buf[key[first]] = rgb[first].astype(np.uint8)
        image = Image.fromarray(buf.reshape(height, width, 3), "RGB")
        draw = ImageDraw.Draw(image)
        draw.text((6, 3), f"frame {frame.number}   t = {frame.time:.5g}", fill=CAPTION)
        if self.colour_by == "class":
            self._draw_key(draw)
        return image

    def _draw_key(self, draw):
        """The class colours' key, top right: a swatch and the thesis's name per class."""
        width = self.size[0]
        size, line = 8, 11
        longest = max(len(name) for name, _ in CLASS_COLOURS.values())
        left = width - 12 - size - 4 - 6 * longest
        for row, (name, rgb) in enumerate(CLASS_COLOURS.values()):
            y = 3 + row * line
            draw.rectangle([left, y + 1, left + size, y + 1 + size], fill=rgb)
            draw.text((left + size + 4, y), name, fill=CAPTION)

    def _draw_box(self, draw):
        proj = self.proj
        corners = proj.corners
        x, y = proj.pixels(corners)
        n = len(corners)
        for i in range(n):
            for j in range(i + 1, n):
                if np.count_nonzero(corners[i] != corners[j]) == 1:      # an edge of the box
                    draw.line([(x[i], y[i]), (x[j], y[j])], fill=BOX, width=1)


def _durations(times, fps):
    """Per-frame GIF durations in ms."""
    if fps:
        return [max(20, int(round(1000 / fps)))] * len(times)
    steps = np.diff(times) if len(times) > 1 else np.array([0.05])
    period = float(np.median(steps)) if len(steps) and np.median(steps) > 0 else 0.05
    ms = min(500, max(20, int(round(period * 1000))))
    return [ms] * len(times)


def animate(folder, output=None, size=(512, 512), fps=None, view="xy", png=False, progress=None, colour_by="thesis",
            up=None):
    """Animate ``folder``; returns (output path, frame count).  ``up``: the
    scene's up for ``iso`` (default ``scene_up(folder)``)."""
    paths = run_frames(folder)
    output = output_path(folder, output)
    for path in [output] + [png_path(p) for p in paths if png]:    # refused before anything is drawn
        check_output(path, [folder])
    renderer = None
    images, times = [], []
    start = time.monotonic()
    for count, frame in enumerate(read_run(paths), start=1):
        if renderer is None:
            renderer = Renderer(frame, size, view, colour_by, scene_up(folder) if up is None else up)
        image = renderer.draw(frame)
        if png:
            with atomic(png_path(frame.path), "wb") as handle:
                image.save(handle, format="PNG")
        images.append(image.quantize(colors=255, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE))
        times.append(frame.time)
        if progress:
            progress(count, len(paths), time.monotonic() - start)
    durations = _durations(times, fps)
    with atomic(output, "wb") as handle:
        images[0].save(handle, format="GIF", save_all=True, append_images=images[1:], duration=durations,
                       loop=0, disposal=1, optimize=False)
    return output, len(images)


def png_path(frame_path):
    """``--png``: the picture of a frame, ``frameNNNN.png`` beside its file."""
    return os.path.splitext(frame_path)[0] + ".png"


def output_path(folder, output=None):
    """The GIF to write: ``output``, or ``DIR/animation.gif``."""
    return output or os.path.join(folder, "animation.gif")
