"""The shape of every object in a frame file: its extent, its area or volume
(particles × l^dim), and how far it is sheared (the slope of x against y).

    python tools/frame_shape.py frames/walk/frame0030.txt

Used by WALKTHROUGH.md to show an axial lattice folding, a tin flattening."""

import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from acme_classic.frames import read_frame          # noqa: E402


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    for path in argv:
        frame = read_frame(path)
        for name, _, pts in frame.objects:
            extent = np.ptp(pts, axis=0)
            shear = np.polyfit(pts[:, 1], pts[:, 0], 1)[0] if len(pts) > 2 and np.ptp(pts[:, 1]) > 0 else 0.0
            size = " x ".join(f"{x:.3g}" for x in extent)
            print(f"{name}: {len(pts)} particles, extent {size}, shear dx/dy {shear:+.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
