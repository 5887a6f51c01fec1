"""Frames for the tools people already use (beyond the thesis's ch. 6).

The thesis stores each frame in a data file and animates them afterwards;
this module turns a folder of those frame files into what OVITO, ParaView,
ASE and VMD open:

* ``xyz`` (the default): one extended-XYZ file holding every frame.  Per
  frame a count line, then a comment line in the ``key=value`` form those
  readers parse::

      Lattice="40 0 0 0 40 0 0 0 40" Origin="0 0 0" pbc="F F F" Time=0.12 Step=40 Frame=3
      Properties=species:S:1:pos:R:3:object:S:1:piece:I:1:color:R:3[:velo:R:3:class:S:1]

  and one line per particle: ``X`` (a placeholder element; the particles are
  not atoms), its position (z = 0 in 2D), the name of its object (a piece
  ``ball.2`` is its own object), the object's index in the frame (``piece``),
  the object's colour as three fractions (OVITO's ``Color``), the particle's
  ``id`` (OVITO's Particle Identifier: the id it has from creation, through
  fracture, ``frames.frame_ids``) and a ``radius`` of half its object's
  lattice spacing (so neighbours touch), and from frames made with
  ``acme-sim --frame-data full`` its velocity and its class (``peripheral``,
  ``interior``, ``affected``, ``colliding``).  The scene box is the cell
  (``Origin`` its lower corner; in 2D a slab of depth 1 around z = 0).

  Ids: full frames carry every particle's; plain frames (the thesis's) only
  say it by frame 0's order, so there an object that has not broken has its
  ids and a piece's particles are −1 (the summary line says in how many frames).  The
  spacing is read from frame 0, the creation lattice: a piece has its
  scene object's; an object of one particle gets the largest spacing of the
  others (d_t), or 1.
* ``vtk``: one VTK XML PolyData file (``.vtp``) per frame, the particles as
  vertices with the same point data (``piece``, ``color`` as bytes, ``id``, ``radius``,
  ``velocity``, ``class`` as the code of ``acme_classic/classes.py`` and
  ``class_name``'s index), the object names in the field data, and a ``.pvd``
  collection with each frame's time, for ParaView.

Frames are read one at a time (``frames.read_frame``) and written as they
are read, so memory holds one frame.  Everything is written under a
temporary name and renamed when whole: a malformed frame (reported with its
file and line) leaves nothing half-written behind.  Plain text and XML, the
standard library and numpy only.
"""

import math
import os
import shutil
import time

import numpy as np

from .classes import (AFFECTED_INTERIOR, AFFECTED_INTERIOR_TEMP, AFFECTED_PERIPHERAL, AFFECTED_PERIPHERAL_TEMP,
                      COLLIDING, COLLIDING_INTERIOR, INTERIOR, PERIPHERAL)
from .frames import FrameError, check_names, frame_ids, frame_number, list_frames, read_frame, read_run
from .outputs import atomic, check_output

FORMATS = ("xyz", "vtk")

#: A frame file's class code -> the four classes a viewer colours by.
CLASS_NAME = {PERIPHERAL: "peripheral", INTERIOR: "interior", AFFECTED_INTERIOR: "affected",
              AFFECTED_PERIPHERAL: "affected", AFFECTED_INTERIOR_TEMP: "affected", AFFECTED_PERIPHERAL_TEMP: "affected",
              COLLIDING: "colliding", COLLIDING_INTERIOR: "colliding"}
CLASS_INDEX = {"peripheral": 0, "interior": 1, "affected": 2, "colliding": 3}


class ExportError(Exception):
    """A request that cannot be carried out (bad --frames, an output in the way)."""


def parse_range(text):
    """``--frames A:B`` (frame numbers, both ends included, either may be
    left out) or ``N``: (first, last) with None for an open end."""
    try:
        if ":" in text:
            a, b = text.split(":", 1)
            first, last = (int(a) if a.strip() else None), (int(b) if b.strip() else None)
        else:
            first = last = int(text)
    except ValueError:
        raise ExportError(f"--frames must be A:B, A: , :B or N (frame numbers), got '{text}'") from None
    if (first is not None and first < 0) or (last is not None and last < 0):
        raise ExportError(f"--frames takes frame numbers >= 0, got '{text}'")
    if first is not None and last is not None and last < first:
        raise ExportError(f"--frames {text}: the last frame comes before the first")
    return first, last


def select(paths, frames):
    first, last = frames if frames else (None, None)
    return [p for p in paths if (first is None or frame_number(p) >= first) and (last is None or frame_number(p) <= last)]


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


class Particles:
    """What a frame's particles need beyond the frame: frame 0, the run's
    creation lattice, for their ids in plain frames and their objects'
    spacings (``radius``)."""

    def __init__(self, first):
        self.first = first
        found = {name: lattice_spacing(pts) for name, _, pts in first.objects}
        known = [s for s in found.values() if s is not None]
        fallback = max(known) if known else 1.0
        self.spacing = {name: s if s is not None else fallback for name, s in found.items()}
        self.fallback = fallback

    def radius(self, name):
        """Half the lattice spacing of object ``name`` (a piece ``ROOT.K``: its scene object's)."""
        while name not in self.spacing:
            head, _, tail = name.rpartition(".")
            if not head or not tail.isdigit():
                return 0.5 * self.fallback
            name = head
        return 0.5 * self.spacing[name]


def _columns(frame, particles):
    """The frame's particles as flat arrays: positions (n, 3), names, piece
    index, colour (n, 3) bytes, id, radius, and with full data velocities
    (n, 3) and class codes."""
    dim = frame.dim
    n = sum(len(p) for _, _, p in frame.objects)
    pos = np.zeros((n, 3))
    piece = np.empty(n, dtype=np.int64)
    color = np.empty((n, 3), dtype=np.int64)
    ids = np.concatenate(frame_ids(frame, particles.first)) if n else np.zeros(0, np.int64)
    radius = np.empty(n)
    names = []
    vel = np.zeros((n, 3)) if frame.full else None
    cls = np.empty(n, dtype=np.int64) if frame.full else None
    at = 0
    for index, (name, rgb, pts) in enumerate(frame.objects):
        k = len(pts)
        pos[at:at + k, :dim] = pts
        piece[at:at + k] = index
        color[at:at + k] = rgb
        radius[at:at + k] = particles.radius(name)
        names.extend([name] * k)
        if frame.full:
            vel[at:at + k, :dim] = frame.velocities[index]
            cls[at:at + k] = frame.classes[index]
        at += k
    if frame.full:
        unknown = sorted(set(cls.tolist()) - set(CLASS_NAME))
        if unknown:
            raise FrameError(frame.path, None, f"unknown particle class {unknown[0]} (known: {sorted(CLASS_NAME)})")
    return pos, names, piece, color, ids, radius, vel, cls


def _box(frame):
    """Origin and edge lengths of the scene box, 3D (2D: depth 1 around z = 0)."""
    lo, hi = list(frame.lo), list(frame.hi)
    if frame.dim == 2:
        lo, hi = lo + [-0.5], hi + [0.5]
    return lo, [b - a for a, b in zip(lo, hi)]


def _num(x):
    return repr(float(x)) if math.isfinite(x) else "nan"


def xyz_frame(frame, particles=None):
    """One frame as extended-XYZ text (count line, comment line, particles);
    ``particles``: the run's ``Particles`` (default: ``frame``, a frame 0)."""
    pos, names, piece, color, ids, radius, vel, cls = _columns(frame, particles or Particles(frame))
    lo, size = _box(frame)
    props = "species:S:1:pos:R:3:object:S:1:piece:I:1:color:R:3:id:I:1:radius:R:1"
    if frame.full:
        props += ":velo:R:3:class:S:1"
    lattice = " ".join(_num(v) for v in (size[0], 0, 0, 0, size[1], 0, 0, 0, size[2]))
    comment = (f'Lattice="{lattice}" Origin="{" ".join(_num(v) for v in lo)}" pbc="F F F" '
               f"Time={_num(frame.time)} Step={frame.step} Frame={frame.number} Properties={props}")
    lines = [str(len(names)), comment]
    pos, piece, frac = pos.tolist(), piece.tolist(), (color / 255.0).tolist()      # Python floats: repr is exact
    ids, radius = ids.tolist(), radius.tolist()
    vel, cls = (vel.tolist(), cls.tolist()) if frame.full else (None, None)
    for i, name in enumerate(names):
        (x, y, z), (r, g, b) = pos[i], frac[i]
        row = f"X {x!r} {y!r} {z!r} {name} {piece[i]} {r:.6g} {g:.6g} {b:.6g} {ids[i]} {radius[i]!r}"
        if frame.full:
            u, v, w = vel[i]
            row += f" {u!r} {v!r} {w!r} {CLASS_NAME[cls[i]]}"
        lines.append(row)
    return "\n".join(lines) + "\n"


def _ascii_array(values, fmt="{!r}"):
    """Numbers as VTK ascii text; floats as their shortest exact repr."""
    values = values.tolist() if isinstance(values, np.ndarray) else values
    return " ".join(fmt.format(v) for v in values)


def _strings_array(name, strings):
    """A VTK XML ascii String array: each string's bytes, NUL-terminated."""
    codes = []
    for s in strings:
        codes.extend(s.encode("utf-8"))
        codes.append(0)
    return (f'<Array type="String" Name="{name}" NumberOfTuples="{len(strings)}" format="ascii">\n'
            f"{' '.join(str(c) for c in codes)}\n</Array>\n")


def vtp_frame(frame, particles=None):
    """One frame as a VTK XML PolyData document (ascii); ``particles`` as ``xyz_frame``'s."""
    pos, names, piece, color, ids, radius, vel, cls = _columns(frame, particles or Particles(frame))
    n = len(names)
    out = ['<?xml version="1.0"?>\n',
           '<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="UInt64">\n',
           "<PolyData>\n<FieldData>\n",
           f'<DataArray type="Float64" Name="TimeValue" NumberOfTuples="1" format="ascii">{_num(frame.time)}</DataArray>\n',
           f'<DataArray type="Int64" Name="step" NumberOfTuples="1" format="ascii">{frame.step}</DataArray>\n',
           f'<DataArray type="Int64" Name="frame" NumberOfTuples="1" format="ascii">{frame.number}</DataArray>\n',
           _strings_array("object_names", [name for name, _, _ in frame.objects]),
           "</FieldData>\n",
           f'<Piece NumberOfPoints="{n}" NumberOfVerts="{n}" NumberOfLines="0" NumberOfStrips="0" NumberOfPolys="0">\n',
           "<Points>\n",
           f'<DataArray type="Float64" Name="Points" NumberOfComponents="3" format="ascii">\n'
           f"{_ascii_array(pos.ravel())}\n</DataArray>\n",
           "</Points>\n",
           "<Verts>\n",
           f'<DataArray type="Int64" Name="connectivity" format="ascii">{_ascii_array(range(n), "{}")}</DataArray>\n',
           f'<DataArray type="Int64" Name="offsets" format="ascii">{_ascii_array(range(1, n + 1), "{}")}</DataArray>\n',
           "</Verts>\n",
           '<PointData Scalars="piece">\n',
           f'<DataArray type="Int32" Name="piece" format="ascii">{_ascii_array(piece, "{}")}</DataArray>\n',
           f'<DataArray type="UInt8" Name="color" NumberOfComponents="3" format="ascii">'
           f'{_ascii_array(color.ravel(), "{}")}</DataArray>\n',
           f'<DataArray type="Int64" Name="id" format="ascii">{_ascii_array(ids, "{}")}</DataArray>\n',
           f'<DataArray type="Float64" Name="radius" format="ascii">{_ascii_array(radius)}</DataArray>\n']
    if frame.full:
        out += [f'<DataArray type="Float64" Name="velocity" NumberOfComponents="3" format="ascii">\n'
                f"{_ascii_array(vel.ravel())}\n</DataArray>\n",
                f'<DataArray type="Int32" Name="class" format="ascii">{_ascii_array(cls, "{}")}</DataArray>\n',
                f'<DataArray type="Int32" Name="class_index" format="ascii">'
                f'{_ascii_array([CLASS_INDEX[CLASS_NAME[int(c)]] for c in cls], "{}")}</DataArray>\n']
    out += ["</PointData>\n</Piece>\n</PolyData>\n</VTKFile>\n"]
    return "".join(out)


def pvd(entries):
    """The ``.pvd`` collection: (time, relative file name) per frame."""
    rows = "".join(f'  <DataSet timestep="{_num(t)}" group="" part="0" file="{name}"/>\n' for t, name in entries)
    return ('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n'
            f"<Collection>\n{rows}</Collection>\n</VTKFile>\n")


def _frames(paths, progress, start):
    """The frames of ``paths`` read one at a time and checked to be one run's
    (``frames.read_run``); progress after each is written."""
    for count, frame in enumerate(read_run(paths), start=1):
        yield frame
        if progress:
            progress(count, len(paths), time.monotonic() - start)


def export(folder, output=None, fmt="xyz", frames=None, progress=None):
    """Convert ``folder``'s frames; returns (output path, frames written,
    full, frames where a piece's particles have no id)."""
    if fmt not in FORMATS:
        raise ExportError(f"unknown format '{fmt}' (xyz or vtk)")
    paths = list_frames(folder)
    if not paths:
        raise FrameError(folder, None, "no frame files (frameNNNN.txt) in this folder" if os.path.isdir(folder)
                         else "no such folder")
    check_names(paths)
    chosen = select(paths, frames)
    if not chosen:
        raise ExportError(f"--frames selects none of the {len(paths)} frames "
                          f"({frame_number(paths[0])}..{frame_number(paths[-1])}) in {folder}")
    if output is None:
        output = os.path.join(folder, "export.xyz" if fmt == "xyz" else "export.pvd")
    output = os.path.abspath(output)
    parent = os.path.dirname(output)
    if not os.path.isdir(parent):
        raise ExportError(f"cannot write {output}: no folder {parent}")
    check_output(output, [folder])                 # never one of a run's own files, a FIFO or a device
    start = time.monotonic()
    particles = Particles(read_frame(paths[0]))
    if fmt == "xyz":
        return _export_xyz(chosen, output, progress, start, particles)
    return _export_vtk(chosen, output, progress, start, particles)


def _unknown(frame, particles):
    """1 if ``frame`` cannot give some particle's id (a piece of a plain frame), else 0."""
    return int(any((i < 0).any() for i in frame_ids(frame, particles.first)))


def _export_xyz(paths, output, progress, start, particles):
    unknown = 0
    with atomic(output, "w", encoding="utf-8") as out:
        for frame in _frames(paths, progress, start):
            out.write(xyz_frame(frame, particles))
            unknown += _unknown(frame, particles)
    return output, len(paths), frame.full, unknown


def _export_vtk(paths, output, progress, start, particles):
    stem = os.path.splitext(os.path.basename(output))[0]
    data_dir = os.path.join(os.path.dirname(output), stem)
    if os.path.lexists(data_dir) and (os.path.islink(data_dir) or not os.path.isdir(data_dir)
                                      or any(not n.endswith(".vtp") for n in os.listdir(data_dir))):
        raise ExportError(f"{data_dir} is in the way: it would hold the .vtp files, and is not a folder of them")
    tmp_dir = os.path.join(os.path.dirname(output), f".{stem}.vtp.tmp")
    shutil.rmtree(tmp_dir, ignore_errors=True)
    os.mkdir(tmp_dir)
    entries, unknown = [], 0
    try:
        for frame in _frames(paths, progress, start):
            name = os.path.splitext(os.path.basename(frame.path))[0] + ".vtp"
            with open(os.path.join(tmp_dir, name), "w", encoding="utf-8") as out:
                out.write(vtp_frame(frame, particles))
            entries.append((frame.time, f"{stem}/{name}"))
            unknown += _unknown(frame, particles)
        with atomic(output, "w", encoding="utf-8") as out:     # the collection renamed last
            out.write(pvd(entries))
            if os.path.isdir(data_dir):
                shutil.rmtree(data_dir)
            os.replace(tmp_dir, data_dir)
    finally:
        shutil.rmtree(tmp_dir, ignore_errors=True)
    return output, len(paths), frame.full, unknown
