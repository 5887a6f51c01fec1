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
  from A's centre to B's in the last frame before the first contact.  The
  velocities are the frames' own (``--frame-data full``) or else the centres'
  displacement over time: from frame 0 to the last frame before contact, and
  over the last two frames, which must both be out of contact.  That is exact
  in free flight and so assumes no gravity.
* **Closest approach**: the least distance between particles of different
  bodies over the frames in contact (over all frames when there is none), in
  length units and in lattice spacings; the spacing is d_t, the largest of
  the objects' lattice spacings in frame 0 (the gap between neighbouring grid
  coordinates: frame 0 is the creation lattice).
* **Energy** is ``kinetic + potential + gravity + dropped``, the balance of
  ``stats.csv`` (docs/FORMATS.md) and the total the acme-sim summary line
  prints; a column an older ``stats.csv`` lacks counts 0.
* **Broken** springs and **pieces** (objects) from the last row.

A measure that does not apply (one body, no contact, a contact that never
ends) is None.
"""

import math
import os

import numpy as np

from ..frames import FRAME_RE, read_frame, read_stats

MEASURES = ("frames", "steps", "time", "particles", "energy_start", "energy_end", "restitution",
            "contact_time", "closest_spacings", "closest_length", "broken", "pieces")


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


def contact_time(stats):
    """The first contact's duration, each end at the midpoint of the frames
    around it; None without a contact that ends."""
    window = contact_window(stats)
    if window is None or window[1] is None:
        return None
    i, j = window

    def edge(k):
        return stats[k]["time"] if k == 0 else 0.5 * (stats[k - 1]["time"] + stats[k]["time"])
    return edge(j) - edge(i)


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


def lattice_spacing(positions):
    """An object's lattice spacing from its creation positions: the least gap
    between distinct grid coordinates along any axis (None for one particle)."""
    best = None
    for axis in range(positions.shape[1]):
        values = np.unique(positions[:, axis])
        gaps = np.diff(values)
        gaps = gaps[gaps > 1e-6 * max(1.0, float(np.abs(values).max(initial=0.0)))]
        if len(gaps):
            best = float(gaps.min()) if best is None else min(best, float(gaps.min()))
    return best


def spacing(frame0):
    """d_t: the largest lattice spacing of the objects in frame 0 (None if none has one)."""
    found = [s for _, _, pos in frame0.objects if (s := lattice_spacing(pos)) is not None]
    return max(found) if found else None


def centre_velocity(frames, body):
    """A body's centre velocity: from one full frame its particles' mean
    velocity, else from two frames the centre's displacement over the time
    between them."""
    if len(frames) == 1:
        return bodies(frames[0])[body][1].mean(axis=0)
    a, b = (bodies(f)[body][0].mean(axis=0) for f in frames)
    return (b - a) / (frames[1].time - frames[0].time)


def restitution(stats, read):
    """e of the bounce between exactly two bodies, or None (see the module
    docstring); ``read(k)`` returns the frame of stats row k."""
    window = contact_window(stats)
    last = len(stats) - 1
    if window is None or window[1] is None or window[0] < 1 or stats[last]["colliding_pairs"]:
        return None
    i = window[0]
    f0, end = read(0), read(last)
    names = sorted(bodies(f0))
    if len(names) != 2 or sorted(bodies(end)) != names:
        return None
    if f0.full and end.full:
        start, finish = [f0], [end]
    elif i >= 2 and stats[last - 1]["colliding_pairs"] == 0 and last - 1 > i:
        start, finish = [f0, read(i - 1)], [read(last - 1), end]
    else:
        return None
    pa, pb = (bodies(read(i - 1))[n][0].mean(axis=0) for n in names)
    normal = (pb - pa) / np.linalg.norm(pb - pa)
    a, b = names
    v_in = centre_velocity(start, b) - centre_velocity(start, a)
    v_out = centre_velocity(finish, b) - centre_velocity(finish, a)
    approach = float(v_in @ normal)
    return -float(v_out @ normal) / approach if approach < 0 else None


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
    """Every measure of the run in ``folder`` (``MEASURES``), None where one does not apply."""
    stats = read_stats(folder)
    out = dict.fromkeys(MEASURES)
    if not stats:
        return out
    paths, cache = frame_paths(folder), {}

    def read(k):
        number = int(stats[k]["frame"])
        if number not in cache:
            if len(cache) > 8:
                cache.clear()
            cache[number] = read_frame(paths[number])
        return cache[number]
    first, last = stats[0], stats[-1]
    out.update(frames=len(stats), steps=int(last["step"]), time=last["time"], particles=int(first["particles"]),
               energy_start=energy(first), energy_end=energy(last), broken=int(last["broken"]),
               pieces=int(last["objects"]), contact_time=contact_time(stats))
    if 0 in paths and len(bodies(read(0))) >= 2:
        unit = spacing(read(0))
        out["closest_length"], out["closest_spacings"] = closest(stats, read, unit)
        out["restitution"] = restitution(stats, read)
    return out
