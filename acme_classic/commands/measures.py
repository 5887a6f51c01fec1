"""The study's measures of one finished run: a folder of frame files and
``stats.csv`` (docs/FORMATS.md), read back, never the simulation itself.

    from acme_classic.commands.measures import measure_run
    measure_run("sweep/left.cells=8")     # {'restitution': 0.78, 'contact_time': 0.21, ...}

Everything comes from the files, so a run made anywhere (a sweep's worker,
``acme-sim`` by hand, an old folder) is measured the same way, and
``acme-sweep`` and the tools share one definition of each number:

* A **body** is every object whose name has the same root before the first
  ``.``: the pieces ``a.1``, ``a.2`` of a broken ``a`` are still body ``a``.
  A body's centre is the plain mean of its particles' positions (the
  particles of one scene object all have the same mass, and so have its
  pieces).
* **Contact** is read from ``stats.csv``'s ``colliding_pairs`` column: a frame
  is in contact when it is not 0.  It changed somewhere between two stored
  frames, so each end of a contact is put at the midpoint between the frame
  before and the frame after; ``contact_time`` is the first contact's
  duration, good to half a frame period at each end (store a frame every
  interval, ``interval 1``, to have it to the interval).
* **Restitution** e = −(Δv_after·n)/(Δv_before·n) for exactly two bodies, Δv
  the velocity of body B's centre relative to body A's and n the unit vector
  from A's centre to B's in the last frame before the first contact.  Δv is
  taken just before the contact and just after it: at the contact's two ends
  (the midpoints ``contact_time`` uses), from the last ``FIT`` frames before
  it and the first ``FIT`` after it (out of contact).  In free flight under
  a constant acceleration (gravity, the same before and after) a centre's
  velocity is a straight line in time and its position a parabola, so each
  body is one least-squares fit over the frames on both sides, one
  acceleration and a velocity at each end (``end_velocities``):
  ``restitution_from`` says which frames it fitted, ``"velocities"`` (the
  frames' own, ``--frame-data full``) or ``"positions"`` (the centres');
  ``"displacement"`` where two frames a side of positions leave no
  acceleration to fit (a straight line: exact only without gravity).  The
  contact's ends are known to half a frame period: store frames more often
  for a sharper e.
* **Fragments per body**: at the last frame, ``BODY.fragments`` the objects
  of a body (1 for a body that never broke, 0 for one that left the
  extents) and ``BODY.largest`` the particles of its largest one;
  ``first_break`` the time of the first broken spring (stats.csv's
  ``broken``: the midpoint between the last frame with none and the first
  with one, good to half a frame period).
* **The grid used**: ``BODY.cells_used``, the cells each scene object was
  made with (what ``cells auto`` chose), from the run's ``run.json``.
* **Closest approach**: the least distance between particles of different
  bodies over the frames in contact (over all frames when there is none), in
  length units and in lattice spacings; the spacing is d_t, the largest of
  the objects' lattice spacings in frame 0 (the gap between neighbouring grid
  coordinates: frame 0 is the creation lattice).
* **Energy** is ``kinetic + potential + gravity + dropped``, the balance of
  ``stats.csv`` (docs/FORMATS.md) and the total the acme-sim summary line
  prints; a column an older ``stats.csv`` lacks counts 0.
* **Broken** springs and **pieces** (objects, every body's together) from the last row.

A measure that does not apply (one body, no contact, a contact that never
ends) is None.
"""

import math
import os

import numpy as np

from .. import runinfo
from ..export import lattice_spacing  # noqa: F401  (measures.lattice_spacing, as the tools call it)
from ..frames import FRAME_RE, read_frame, read_stats

MEASURES = ("frames", "steps", "time", "particles", "energy_start", "energy_end", "restitution", "restitution_from",
            "contact_time", "closest_spacings", "closest_length", "broken", "first_break", "pieces")
BODY_MEASURES = ("fragments", "largest", "cells_used")
FIT = 3             # frames each side of a contact that restitution fits


def body_columns(names):
    """The per-body measures' keys, ``BODY.fragments`` …, for bodies ``names``."""
    return [f"{name}.{m}" for name in names for m in BODY_MEASURES]


def body_of(name):
    """The body an object belongs to: its name's root before the first '.'."""
    return name.split(".", 1)[0]


def frame_paths(folder):
    """{frame number: path} of the frame files in ``folder``."""
    try:
        names = os.listdir(folder)
    except OSError:
        return {}
    return {int(m.group(1)): os.path.join(folder, n) for n in names if (m := FRAME_RE.match(n))}


def energy(row):
    """The energy balance of a stats row: kinetic + elastic + gravitational +
    what sleep dropped (a column an older ``stats.csv`` lacks counts 0)."""
    return row["kinetic"] + row["potential"] + row.get("gravity", 0.0) + row.get("dropped", 0.0)


def contact_frames(stats):
    """Indices of the stats rows in contact (``colliding_pairs`` > 0)."""
    return [k for k, row in enumerate(stats) if row["colliding_pairs"] > 0]


def contact_window(stats):
    """(i, j) for the first contact: i the first row in contact, j the first
    row after it out of contact (None if it never ends); None if no contact."""
    touching = contact_frames(stats)
    if not touching:
        return None
    i = touching[0]
    j = next((k for k in range(i + 1, len(stats)) if stats[k]["colliding_pairs"] == 0), None)
    return i, j


def edge(stats, k):
    """When something first seen at row k began: the midpoint between row
    k − 1 and row k (row 0's own time)."""
    return stats[k]["time"] if k == 0 else 0.5 * (stats[k - 1]["time"] + stats[k]["time"])


def contact_time(stats):
    """The first contact's duration, each end at the midpoint of the frames
    around it; None without a contact that ends."""
    window = contact_window(stats)
    if window is None or window[1] is None:
        return None
    i, j = window
    return edge(stats, j) - edge(stats, i)


def first_break(stats):
    """The time of the first broken spring (``edge`` of the first row with
    ``broken`` > 0), or None."""
    k = next((k for k, row in enumerate(stats) if row["broken"] > 0), None)
    return None if k is None else edge(stats, k)


def fragments(frame, names):
    """{body: (objects of the body in ``frame``, particles of its largest or None)} for bodies ``names``."""
    sizes = {name: [] for name in names}
    for name, _, pts in frame.objects:
        sizes.setdefault(body_of(name), []).append(len(pts))
    return {name: (len(sizes[name]), max(sizes[name]) if sizes[name] else None) for name in names}


def bodies(frame):
    """{body: (n × dim positions, n × dim velocities or None)} of a frame."""
    parts = {}
    for k, (name, _, positions) in enumerate(frame.objects):
        vel = frame.velocities[k] if frame.full else None
        parts.setdefault(body_of(name), []).append((positions, vel))
    out = {}
    for body, items in parts.items():
        pos = np.concatenate([p for p, _ in items])
        vel = None if any(v is None for _, v in items) else np.concatenate([v for _, v in items])
        out[body] = (pos, vel)
    return out


def spacing(frame0):
    """d_t: the largest lattice spacing of the objects in frame 0 (None if none has one)."""
    found = [s for _, _, pos in frame0.objects if (s := lattice_spacing(pos)) is not None]
    return max(found) if found else None


def end_velocities(start, finish, body, t_in, t_out, how):
    """A body's centre velocity at the contact's start ``t_in`` (from the
    frames ``start`` before it) and at its end ``t_out`` (from ``finish``),
    in one least-squares fit of free flight with one acceleration on both
    sides (gravity, or none): ``how`` "velocities", v = v_in + a·(t − t_in)
    before and v_out + a·(t − t_out) after, fitted to the frames' mean
    particle velocities; "positions", x = x_in + v_in·(t − t_in) + ½·a·(t −
    t_in)² and likewise after, fitted to the centre's positions.  With too
    few frames for the acceleration (one frame a side of velocities, two of
    positions) it is taken as none ("displacement": a straight line)."""
    rows, values = [], []
    for frames, at, side in ((start, t_in, 0), (finish, t_out, 1)):
        for f in frames:
            pos, vel = bodies(f)[body]
            dt = f.time - at
            if how == "velocities":
                rows.append([1.0 - side, float(side), dt])
                values.append(vel.mean(axis=0))
            else:
                rows.append([1.0 - side, (1.0 - side) * dt, float(side), side * dt, 0.5 * dt * dt])
                values.append(pos.mean(axis=0))
    rows, values = np.array(rows), np.array(values)
    speeds = [0, 1] if how == "velocities" else [1, 3]
    if len(rows) <= rows.shape[1] - 1 or (how != "velocities" and min(len(start), len(finish)) < 2):
        rows = rows[:, :-1]                                   # no acceleration: too few frames to see one
    coef = np.linalg.lstsq(rows, values, rcond=None)[0]
    return coef[speeds[0]], coef[speeds[1]], rows.shape[1] < (3 if how == "velocities" else 5)


def restitution(stats, read):
    """(e, how) of the first bounce between exactly two bodies, or (None,
    None) (see the module docstring); ``read(k)`` returns the frame of stats
    row k."""
    window = contact_window(stats)
    if window is None or window[1] is None or window[0] < 1:
        return None, None
    i, j = window
    before = list(range(max(0, i - FIT), i))                  # every row before the first contact is out of it
    after = []
    for k in range(j, min(len(stats), j + FIT)):
        if stats[k]["colliding_pairs"]:
            break
        after.append(k)
    start, finish = [read(k) for k in before], [read(k) for k in after]
    names = sorted(bodies(start[-1]))
    if len(names) != 2 or not finish or any(sorted(bodies(f)) != names for f in start + finish):
        return None, None
    how = "velocities" if all(f.full for f in start + finish) else "positions"
    if how == "positions" and (len(start) < 2 or len(finish) < 2):
        return None, None
    t_in, t_out = edge(stats, i), edge(stats, j)
    (va, wa, flat), (vb, wb, _) = (end_velocities(start, finish, n, t_in, t_out, how) for n in names)
    pa, pb = (bodies(start[-1])[n][0].mean(axis=0) for n in names)
    normal = (pb - pa) / np.linalg.norm(pb - pa)
    approach = float((vb - va) @ normal)
    if how == "positions" and flat:
        how = "displacement"
    return (-float((wb - wa) @ normal) / approach, how) if approach < 0 else (None, None)


def nearest(a, b, block=512):
    """The least distance between a point of ``a`` and one of ``b`` (m × dim, n × dim)."""
    best = math.inf
    for start in range(0, len(a), block):
        d2 = ((a[start:start + block, None, :] - b[None, :, :]) ** 2).sum(-1)
        best = min(best, float(d2.min()))
    return math.sqrt(best)


def _box_gap(a, b):
    lo = np.maximum(a.min(0), b.min(0))
    hi = np.minimum(a.max(0), b.max(0))
    return float(np.sqrt((np.maximum(lo - hi, 0.0) ** 2).sum()))


def closest_in_frame(frame, below=math.inf, margin=0.0):
    """The least distance between particles of different bodies in a frame,
    or ``below`` if none is nearer.  Only particles within r of the other
    body's bounding box can be nearer than r, so each pair of bodies is
    searched there, r growing until the answer is inside it."""
    parts = [pos for pos, _ in bodies(frame).values() if len(pos)]
    best = below
    for x in range(len(parts)):
        for y in range(x + 1, len(parts)):
            a, b = parts[x], parts[y]
            gap = _box_gap(a, b)
            r = gap + (margin or 0.01 * float(np.ptp(np.concatenate([a, b]), axis=0).max()) or 1.0)
            while gap < best:
                near_a = a[np.all((a >= b.min(0) - r) & (a <= b.max(0) + r), axis=1)]
                near_b = b[np.all((b >= a.min(0) - r) & (b <= a.max(0) + r), axis=1)]
                d = nearest(near_a, near_b) if len(near_a) and len(near_b) else math.inf
                if d <= r:
                    best = min(best, d)
                    break
                r = d if math.isfinite(d) else 2 * r
    return best


def closest(stats, read, unit=None):
    """Closest approach over the frames in contact (all frames if none):
    (length, length / unit), None for one body."""
    rows = contact_frames(stats) or range(len(stats))
    best = math.inf
    for k in rows:
        best = closest_in_frame(read(k), best, margin=unit or 0.0)
    if not math.isfinite(best):
        return None, None
    return best, (best / unit if unit else None)


def measure_run(folder):
    """Every measure of the run in ``folder`` (``MEASURES``, then the
    ``body_columns`` of frame 0's bodies), None where one does not apply."""
    paths = frame_paths(folder)
    return measure(read_stats(folder), lambda number: read_frame(paths[number]), set(paths), runinfo.read(folder))


def measure(stats, frame, numbers, info=None):
    """The measures of a run given as its stats rows (``frames.read_stats``'),
    ``frame(number)`` its frame of that number, ``numbers`` the numbers
    there are, and ``info`` its run.json (or None)."""
    out = dict.fromkeys(MEASURES)
    if not stats:
        return out
    cache = {}

    def read(k):
        number = int(stats[k]["frame"])
        if number not in cache:
            if len(cache) > 8:
                cache.clear()
            cache[number] = frame(number)
        return cache[number]
    first, last = stats[0], stats[-1]
    out.update(frames=len(stats), steps=int(last["step"]), time=last["time"], particles=int(first["particles"]),
               energy_start=energy(first), energy_end=energy(last), broken=int(last["broken"]),
               first_break=first_break(stats), pieces=int(last["objects"]), contact_time=contact_time(stats))
    if 0 not in numbers:
        return out
    names = list(dict.fromkeys(body_of(name) for name, _, _ in read(0).objects))
    objects = (info or {}).get("objects") or {}
    end = read(len(stats) - 1) if int(last["frame"]) in numbers else None
    pieces = fragments(end, names) if end else {}
    for name in names:
        out[f"{name}.fragments"], out[f"{name}.largest"] = pieces.get(name, (None, None))
        out[f"{name}.cells_used"] = (objects.get(name) or {}).get("cells")
    if len(names) >= 2:
        unit = spacing(read(0))
        out["closest_length"], out["closest_spacings"] = closest(stats, read, unit)
        out["restitution"], out["restitution_from"] = restitution(stats, read)
    return out
