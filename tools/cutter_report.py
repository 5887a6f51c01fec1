"""The cookie cutter measured: area/volume errors and first contact (ch. 2).

    python tools/cutter_report.py [volumes] [touch] [mirror]

``volumes``: particle count × l^dim against the shape's exact area or volume,
for every object type at two resolutions, with ``cutter thesis`` (nodes on
the outline are particles: an outward skin) and ``cutter exact`` (the cells'
centres inside the shape).  ``touch``: the centre distance at which two
circles and two spheres approaching slowly first touch, in spacings beyond
2r, under each cutter and contact method.  ``mirror``: a shape and its mirror
image give the same particle count.  The shapes and experiments are
``tests/cutter_shapes.py``; ``tests/test_creation.py`` asserts them.
"""

import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:0] = [os.path.join(HERE, ".."), os.path.join(HERE, "..", "tests")]

from cutter_shapes import cutter_shapes, first_touch, measure_text, transform   # noqa: E402


def volumes():
    print(f"{'shape':20} {'cells':>5}  {'thesis: particles':>17} {'error':>8}   {'exact: particles':>16} {'error':>8}")
    for name, (dim, kind, body, exact, cells_list, _) in cutter_shapes().items():
        for cells in cells_list:
            row = []
            for cutter in ("thesis", "exact"):
                n, v = measure_text(dim, kind, body, cells, cutter)
                row.append(f"{n:17d} {v / exact - 1:+8.2%}")
            print(f"{name:20} {cells:5d}  {row[0]}   {row[1]}", flush=True)


def touch():
    for dim in (2, 3):
        for cells in (16, 32):
            for cutter in ("thesis", "exact"):
                for contact in ("peripheral", "all"):
                    gap = first_touch(dim, cells, cutter, contact)
                    print(f"{'circles' if dim == 2 else 'spheres'} r = 8, {cells} cells, cutter {cutter:6}, contact "
                          f"{contact:10}: first touch at centres 2r {gap:+.3f} l apart", flush=True)


def mirror():
    for name, (dim, kind, body, _, cells_list, _) in cutter_shapes().items():
        cells = cells_list[0]
        flipped = transform(body, lambda x: 100.0 - x)
        out = []
        for cutter in ("thesis", "exact"):
            a, b = measure_text(dim, kind, body, cells, cutter)[0], measure_text(dim, kind, flipped, cells, cutter)[0]
            out.append(f"{cutter} {a} / mirrored {b}")
        print(f"{name:20} cells {cells}: " + "; ".join(out))


if __name__ == "__main__":
    for part in sys.argv[1:] or ["volumes", "touch", "mirror"]:
        {"volumes": volumes, "touch": touch, "mirror": mirror}[part]()
