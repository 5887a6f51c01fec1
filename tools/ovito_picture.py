"""A picture of a 3D run drawn by OVITO, headless, from the file acme-export writes.

    python tools/ovito_picture.py FRAMES_DIR [--frame N] [--radius R] [-o docs/ovito_spheres.png]
        [--size W H] [--closer F] [--dark] [--no-ao] [--cell]

Loads ``FRAMES_DIR/export.xyz`` (extended XYZ; docs/FORMATS.md, acme-export) with
``ovito.io.import_file``: OVITO maps its ``pos``, ``velo``, ``species`` and ``color``
columns to Position, Velocity, Particle Type and Color by itself. Each particle is drawn
as a sphere of radius ``--radius`` (default: half the nearest-neighbour distance, about
half the lattice spacing), in its object's colour, in perspective from an oblique
direction, by OVITO's Tachyon ray tracer, to a 640x360 PNG (``--size W H``) on a white
background with ambient occlusion. The frame is ``--frame N``, or by default the one of
deepest contact: the frame where the centres of the two largest objects are nearest
(the middle frame for a single object). When ``FRAMES_DIR/export.xyz`` is missing it is
made first by acme-export, if acme_classic can be imported (or ``acme-export`` is on
PATH); otherwise run ``acme-export FRAMES_DIR`` first.

For the docs only, not run in CI and not a dependency of the package. It needs OVITO's
Python module and, on Debian, a software Vulkan driver for OVITO's renderers, e.g. in a
venv of its own:

    apt-get install -y mesa-vulkan-drivers
    python3 -m venv /tmp/ovenv && /tmp/ovenv/bin/pip install ovito
    acme-sim input/two_spheres_20.dat -o /tmp/ov/s20 --force --quiet --frame-data full
    acme-export /tmp/ov/s20
    /tmp/ovenv/bin/python tools/ovito_picture.py /tmp/ov/s20 -o docs/ovito_spheres.png
"""

import argparse
import importlib.util
import os
import shutil
import subprocess
import sys

import numpy as np


def make_export(folder):
    """Write ``folder/export.xyz`` with acme-export; False when there is no acme-export here."""
    if importlib.util.find_spec("acme_classic") is not None:
        command = [sys.executable, "-c", ("import sys; from acme_classic.commands.frame_tools import export_main; "
                   "sys.exit(export_main())"), folder]
    elif shutil.which("acme-export"):
        command = [shutil.which("acme-export"), folder]
    else:
        return False
    print(f"ovito_picture: {os.path.join(folder, 'export.xyz')} missing, running acme-export", file=sys.stderr)
    subprocess.run(command, check=True)
    return True


def strings(prop):
    """A string property (``object``) as a NumPy array of str; OVITO's are not exposed as arrays."""
    return np.array([str(s) for s in prop])


def nearest_neighbour_distance(positions, sample=400, seed=0):
    """The median distance from a particle to its nearest neighbour, over a sample of particles."""
    n = len(positions)
    if n < 2:
        return 1.0
    pick = np.random.default_rng(seed).choice(n, size=min(sample, n), replace=False)
    d2 = ((positions[pick, None, :] - positions[None, :, :]) ** 2).sum(axis=2)
    d2[np.arange(len(pick)), pick] = np.inf
    return float(np.median(np.sqrt(d2.min(axis=1))))


def centre_distance(data):
    """Distance between the centres of the two largest objects of a frame; None for fewer than two."""
    if "object" not in data.particles:
        return None
    names = strings(data.particles["object"])
    kinds, counts = np.unique(names, return_counts=True)
    if len(kinds) < 2:
        return None
    a, b = kinds[np.argsort(counts)[::-1][:2]]
    pos = np.asarray(data.particles.positions)
    return float(np.linalg.norm(pos[names == a].mean(axis=0) - pos[names == b].mean(axis=0)))


def deepest_contact(pipeline):
    """The frame whose two largest objects' centres are nearest; the middle frame if undefined."""
    frames = pipeline.source.num_frames
    gaps = [centre_distance(pipeline.compute(f)) for f in range(frames)]
    if any(g is None for g in gaps):
        return frames // 2
    return int(np.argmin(gaps))


def parser():
    p = argparse.ArgumentParser(prog="ovito_picture.py", description=__doc__.splitlines()[0])
    p.add_argument("folder", metavar="FRAMES_DIR", help="a run's frames folder (with export.xyz, or made here)")
    p.add_argument("--frame", type=int, help="the frame to draw (default: the frame of deepest contact)")
    p.add_argument("--radius", type=float, help="particle radius (default: half the nearest-neighbour distance)")
    p.add_argument("--size", type=int, nargs=2, default=(640, 360), metavar=("W", "H"), help="image size (640 360)")
    p.add_argument("--closer", type=float, default=0.72, help="camera distance after zoom_all, as a fraction (0.72)")
    p.add_argument("--dark", action="store_true", help="a dark background instead of white")
    p.add_argument("--no-ao", action="store_true", help="no ambient occlusion (faster)")
    p.add_argument("--cell", action="store_true", help="draw the scene box too (then no --closer)")
    p.add_argument("-o", "--output", default=os.path.join("docs", "ovito_spheres.png"), help="the PNG to write")
    return p


def main(argv=None):
    args = parser().parse_args(argv)
    try:
        from ovito.io import import_file
        from ovito.vis import TachyonRenderer, Viewport
    except ImportError:
        sys.exit("ovito_picture: needs OVITO's Python module: pip install ovito (and, on Debian, "
                 "apt-get install mesa-vulkan-drivers)")

    source = os.path.join(args.folder, "export.xyz")
    if not os.path.isfile(source):
        if not os.path.isdir(args.folder):
            sys.exit(f"ovito_picture: {args.folder}: no such folder")
        if not make_export(args.folder):
            sys.exit(f"ovito_picture: {source} missing and acme_classic is not importable here: "
                     f"run `acme-export {args.folder}` first")

    pipeline = import_file(source)
    frames = pipeline.source.num_frames
    frame = deepest_contact(pipeline) if args.frame is None else args.frame
    if not 0 <= frame < frames:
        sys.exit(f"ovito_picture: --frame {frame}: {source} has frames 0 to {frames - 1}")
    data = pipeline.compute(frame)
    if "Color" not in data.particles:
        sys.exit(f"ovito_picture: {source} has no color column (not written by acme-export?)")
    positions = np.asarray(data.particles.positions)
    radius = args.radius or 0.5 * nearest_neighbour_distance(positions)
    flat = np.ptp(positions[:, 2]) == 0                     # a 2D run: z = 0 everywhere

    pipeline.source.data.particles.vis.radius = radius      # visual elements live on the source's data
    if pipeline.source.data.cell is not None:
        pipeline.source.data.cell.vis.enabled = args.cell
        pipeline.source.data.cell.vis.rendering_color = (0.7, 0.7, 0.7) if args.dark else (0.0, 0.0, 0.0)
    pipeline.add_to_scene()

    if flat:
        viewport = Viewport(type=Viewport.Type.Top)
    else:                                                   # from the front (-y), a little from +x and above
        viewport = Viewport(type=Viewport.Type.Perspective, camera_dir=(-0.35, 1.0, -0.5), fov=np.radians(35))
    viewport.zoom_all(size=tuple(args.size))
    if not flat and not args.cell:                          # zoom_all fits a bounding sphere: come closer
        centre = positions.mean(axis=0)
        viewport.camera_pos = tuple(centre + (np.asarray(viewport.camera_pos) - centre) * args.closer)

    out = os.path.abspath(args.output)
    os.makedirs(os.path.dirname(out), exist_ok=True)
    viewport.render_image(size=tuple(args.size), filename=out, frame=frame,
                          background=(0.08, 0.08, 0.1) if args.dark else (1.0, 1.0, 1.0),
                          renderer=TachyonRenderer(ambient_occlusion=not args.no_ao, antialiasing=True))
    print(f"{args.output}  [frame {frame} of {frames}, {data.particles.count} particles, radius {radius:.3g}]")
    return 0


if __name__ == "__main__":
    sys.exit(main())
