"""The pictures the README and docs show, each from a run of a shipped scene.

    python tools/figures.py                   # docs/first_scene.png and docs/figure7.png
    python tools/figures.py --spheres60       # docs/spheres60.png too (the 60-cell pair: minutes)

A picture is frames of the run side by side, drawn by ``acme-animate``'s own
renderer (``animate.Renderer``), the frames picked by time.
"""

import argparse
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)

from PIL import Image                                    # noqa: E402

from acme_classic.animate import Renderer                # noqa: E402
from acme_classic.frames import list_frames, read_frame  # noqa: E402

FIGURES = {
    # output: (scene, the frames to show, view, extra acme-sim flags)
    "first_scene.png": ("input/first_scene.dat", (0, 10, 20), "xy", ()),
    "figure7.png": ("input/figure7_circles.dat", (0, 12, 30), "xy", ()),
    "spheres60.png": ("input/two_spheres_60.dat", (0, 10, 20), "xy", ()),
}


def figure(name, size=(320, 320)):
    scene, picks, view, flags = FIGURES[name]
    with tempfile.TemporaryDirectory() as out:
        subprocess.run([sys.executable, "-m", "acme_classic.commands.sim", os.path.join(ROOT, scene), "-o", out,
                        "--force", "--quiet", *flags], check=True)
        paths = list_frames(out)
        frames = [read_frame(paths[i]) for i in picks]
    renderer = Renderer(frames[0], size, view)
    images = [renderer.draw(f) for f in frames]
    sheet = Image.new("RGB", (size[0] * len(images), size[1]), "white")
    for i, im in enumerate(images):
        sheet.paste(im.convert("RGB"), (i * size[0], 0))
    path = os.path.join(ROOT, "docs", name)
    sheet.save(path, optimize=True)
    print(f"wrote {os.path.relpath(path, ROOT)} ({scene}, frames {', '.join(map(str, picks))})")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--spheres60", action="store_true", help="also the 60-cell sphere pair (minutes)")
    args = ap.parse_args(argv)
    for name in ("first_scene.png", "figure7.png") + (("spheres60.png",) if args.spheres60 else ()):
        figure(name)


if __name__ == "__main__":
    main()
