"""HDF5 output in an H5MD-like layout, its XDMF sidecar for ParaView, and a reader.

Layout of a file written by :class:`RecorderHDF5`::

    /parameters                     attrs: scene_toml, dim, frames_per_second,
                                           every OutputInfo.attributes entry
    /model/<layer>                  attrs: name, phase, particle_count,
                                           particle_radius, particle_mass,
                                           smoothing_length, material.<key>
    /walls/position  (M, 3)         attrs of /walls: radius
    /walls/normal    (M, 3)
    /frames/step     (F,) int64     one entry per frame written (the frame index)
    /frames/time     (F,) float64
    /particles/<layer>/<field>/value  (F, N, ...)  one frame per chunk
    /particles/<layer>/<field>/step   (F,) int64
    /particles/<layer>/<field>/time   (F,) float64
    /observables/ledger/<layer>/{start,stored,in,out}  (F,) float64  mass ledger per
                                    frame [kg] (attrs: first_frame), when frames carry one

A field group carries the attribute ``first_frame``: the index of the frame in
which the field first appeared (0 unless the solver added it later), so row
``k - first_frame`` of ``value`` belongs to frame ``k``.

Crash safety: after the first frame the file is switched to SWMR mode and
flushed after every frame, so a killed run leaves every completed frame
readable (:func:`load_h5` falls back to a SWMR open for such a file).
``RecorderHDF5(path, info, keep_frames=k)`` continues such a file (killed or
closed) after its first k frames: later rows are dropped, and a file whose
writer was killed (it still carries the SWMR writer's flag, so HDF5 will not
open it for writing) is first copied into a clean file that replaces it; a file that
cannot be opened for any other reason (locked by another program, damaged, not HDF5)
stops it with :class:`~warpsph.params.ConfigError` naming the file, which is left as it
is (a missing one too: only a new run creates the file). The file
is opened with ``libver=("v110", "v114")``, not ``"latest"``, which HDF5 2.0
would write in a format that HDF5-1.14-era tools (ParaView) may not read.
"""

from __future__ import annotations

import errno
import os
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from ..params import ConfigError
from .frame import Frame, LayerInfo, OutputInfo

LIBVER = ("v110", "v114")
"""HDF5 format bounds used for every file written here."""

RESERVED_PARAMETERS = ("scene_toml", "dim", "frames_per_second")
"""Attributes of ``/parameters`` that are not ``OutputInfo.attributes`` entries."""

LEDGER_KEYS = ("start", "stored", "in", "out")
"""Entries of a layer's mass ledger (Frame.ledger), one dataset each."""

LAYER_CONSTANTS = ("phase", "particle_count", "particle_radius", "particle_mass",
                   "smoothing_length")
"""LayerInfo fields stored as attributes of ``/model/<layer>``."""


def _group_name(name: str, taken: set[str]) -> str:
    """An HDF5 link name for ``name`` that is not in ``taken`` (adds it there).

    Only letters, digits, ``_``, ``-`` and ``.`` are kept, so the dataset paths
    also read safely from the text of an XDMF DataItem (no spaces, no ``:``).
    """
    base = re.sub(r"[^A-Za-z0-9_.-]", "_", name)
    if base.strip(".") == "":
        base = "_" + base
    unique, suffix = base, 1
    while unique in taken:
        unique, suffix = f"{base}_{suffix}", suffix + 1
    taken.add(unique)
    return unique


def _attribute_value(value):
    """``value`` as something h5py can store as an attribute (str otherwise)."""
    if isinstance(value, (str, bool, int, float, np.generic, np.ndarray)):
        return value
    return str(value)


def _python_value(value):
    """An attribute read by h5py turned back into a plain Python value."""
    if isinstance(value, bytes):
        return value.decode("utf-8")
    if isinstance(value, np.generic):
        return value.item()
    return value


def _append(dataset: h5py.Dataset, value) -> None:
    """Grow ``dataset`` by one row along axis 0 and store ``value`` there."""
    row = dataset.shape[0]
    dataset.resize(row + 1, axis=0)
    dataset[row] = value


def fsync_path(path) -> None:
    """Flush a file's (or a folder's) data to the disk (os.fsync)."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
"""The first 8 bytes of an HDF5 file (its superblock at offset 0, no user block)."""


def _left_open_by_writer(path) -> bool:
    """Whether ``path`` is a whole HDF5 file whose superblock still carries a writer's flags (a
    writer that did not close it).

    Superblocks of version 2 and 3 (written with ``LIBVER``) hold the file consistency flags in
    byte 11 (bit 0: open for writing, bit 2: open for SWMR writing), then the base, superblock
    extension and end of file addresses. HDF5 sets the flags on opening for writing and clears them on closing, so a
    file that has them was left by a killed writer (or belongs to a SWMR writer that is still
    running: the two look the same). A file shorter than its end of file address is damaged, not
    left open: a SWMR read of one can retry its metadata for minutes.
    """
    try:
        with open(path, "rb") as fh:
            head = fh.read(48)
            size = os.fstat(fh.fileno()).st_size
    except OSError:
        return False
    if len(head) < 12 or head[:8] != HDF5_SIGNATURE or head[8] < 2 or not head[11] & 0b101:
        return False
    width = head[9]  # size of offsets [bytes]
    eof = head[12 + 2 * width: 12 + 3 * width]
    return len(eof) == width and size >= int.from_bytes(eof, "little")


def _open_read(path) -> h5py.File:
    """Open ``path`` read-only, also when a writer is running or was killed.

    A file in SWMR mode whose writer has not closed it (still running, or killed)
    cannot be opened plainly; a SWMR read then sees every flushed frame.
    """
    try:
        return h5py.File(path, "r")
    except OSError:
        if not _left_open_by_writer(path):  # damaged, locked, not HDF5: a SWMR read would not help
            raise
        return h5py.File(path, "r", swmr=True)


def held_frames(path) -> int:
    """Number of frames in an output file of :class:`RecorderHDF5` (its ``/frames/time`` index),
    also while a writer holds it or after one was killed; ConfigError naming it if unreadable."""
    try:
        with _open_read(path) as file:
            return len(file["frames/time"])
    except (OSError, KeyError) as exc:
        raise ConfigError(f"{path}: cannot read the frames of this HDF5 output ({exc})") from None


class RecorderHDF5:
    """Append :class:`Frame`s to an HDF5 file (see the module docstring for the layout).

    Every frame must contain every layer of ``info`` and, per layer, at least the
    fields of that layer's first frame; a field that appears later is added.
    ``close()`` also writes the XDMF sidecar (same stem, ``.xmf``) for ParaView.
    Usable as a context manager.

    ``keep_frames``: None writes a new file; an int k continues the existing file
    at ``path`` (a resumed run) after its first k frames, dropping any later ones.
    """

    def __init__(self, path, info: OutputInfo, keep_frames: int | None = None):
        self.path = Path(path)
        """Where the file is written."""
        self.info = info
        """The static run description written in the header."""
        self.frame_count = 0
        """Number of frames written so far."""
        self._file = None
        self._closed = False
        taken: set[str] = set()
        self._layer_groups = {layer.name: _group_name(layer.name, taken)
                              for layer in info.layers}
        self._field_groups: dict[str, dict[str, str]] = {
            layer.name: {} for layer in info.layers}
        self._row_shapes: dict[tuple[str, str], tuple] = {}
        self._ledger_layers: set[str] = set()
        clash = set(RESERVED_PARAMETERS) & set(info.attributes)
        if clash:
            raise ValueError(f"OutputInfo.attributes may not use the reserved names "
                             f"{sorted(clash)}")
        if keep_frames is not None:
            self._continue(int(keep_frames))
            return
        # The header is written and the file closed again, so a run killed before
        # its first frame still leaves a clean, readable file.
        with h5py.File(self.path, "w", libver=LIBVER) as file:
            self._write_header(file)

    def _continue(self, keep: int) -> None:
        """Reopen an existing file, keep its first ``keep`` frames, and learn its fields."""
        if not self.path.is_file():
            raise ConfigError(f"{self.path}: no HDF5 output to continue (the file is missing)")
        with _open_append(self.path) as file:
            held = len(file["frames/time"])
            if held < keep:
                raise ConfigError(f"{self.path} holds {held} frames, fewer than the {keep} to keep")
            for key in ("frames/step", "frames/time"):
                file[key].resize(keep, axis=0)
            links = {_python_value(g.attrs["name"]): g.name.split("/")[-1] for g in file["model"].values()}
            if links != self._layer_groups:
                raise ValueError(f"{self.path}: layers {sorted(links)} differ from {sorted(self._layer_groups)}")
            particles = file["particles"]
            for layer_name, link in links.items():
                if link not in particles:
                    continue
                for group_link, group in list(particles[link].items()):
                    first = int(group.attrs["first_frame"])
                    if first >= keep:  # appeared after the kept frames: written again when it does
                        del particles[link][group_link]
                        continue
                    for key in ("value", "step", "time"):
                        group[key].resize(keep - first, axis=0)
                    name = _python_value(group.attrs["name"])
                    self._field_groups[layer_name][name] = group_link
                    self._row_shapes[(layer_name, name)] = group["value"].shape[1:]
            for group_link, group in list(file.get("observables/ledger", {}).items()):
                first = int(group.attrs["first_frame"])
                if first >= keep:
                    del file["observables/ledger"][group_link]
                    continue
                for key in LEDGER_KEYS:
                    group[key].resize(keep - first, axis=0)
                self._ledger_layers.add(_python_value(group.attrs["name"]))
        self.frame_count = keep

    def _write_header(self, file: h5py.File) -> None:
        """Write /parameters, /model, /walls and the empty /frames index."""
        info = self.info
        parameters = file.create_group("parameters", track_order=True)
        for key, value in info.attributes.items():
            parameters.attrs[key] = _attribute_value(value)
        parameters.attrs["scene_toml"] = info.scene_toml
        parameters.attrs["dim"] = int(info.dim)
        parameters.attrs["frames_per_second"] = float(info.frames_per_second)
        model = file.create_group("model", track_order=True)
        for layer in info.layers:
            group = model.create_group(self._layer_groups[layer.name], track_order=True)
            group.attrs["name"] = layer.name
            for key in LAYER_CONSTANTS:
                group.attrs[key] = getattr(layer, key)
            for key, value in layer.material.items():
                group.attrs[f"material.{key}"] = _attribute_value(value)
        walls = file.create_group("walls")
        walls.attrs["radius"] = float(info.wall_radius)
        walls.create_dataset("position", data=np.asarray(info.wall_position,
                                                         np.float32).reshape(-1, 3))
        walls.create_dataset("normal", data=np.asarray(info.wall_normal,
                                                       np.float32).reshape(-1, 3))
        frames = file.create_group("frames")
        frames.create_dataset("step", shape=(0,), maxshape=(None,), chunks=(1024,),
                              dtype=np.int64)
        frames.create_dataset("time", shape=(0,), maxshape=(None,), chunks=(1024,),
                              dtype=np.float64)
        file.create_group("particles", track_order=True)
        file.create_group("observables")

    def _checked_layers(self, frame: Frame) -> dict[str, dict[str, np.ndarray]]:
        """The frame's arrays, checked against ``info``: layer name -> field -> array."""
        unknown = set(frame.layers) - set(self._layer_groups)
        if unknown:
            raise ValueError(f"frame has layers {sorted(unknown)} not in OutputInfo")
        layers = {}
        for layer in self.info.layers:
            if layer.name not in frame.layers:
                raise ValueError(f"frame at step {frame.step} lacks layer {layer.name!r}")
            fields = {name: np.asarray(value)
                      for name, value in frame.layers[layer.name].items()}
            missing = set(self._field_groups[layer.name]) - set(fields)
            if missing:
                raise ValueError(f"frame at step {frame.step}, layer {layer.name!r} "
                                 f"lacks fields {sorted(missing)} written before")
            for name in ("position", "velocity", "id"):
                if name not in fields:
                    raise ValueError(f"layer {layer.name!r} lacks field {name!r}")
            for name, value in fields.items():
                if value.ndim == 0 or value.shape[0] != layer.particle_count:
                    raise ValueError(f"layer {layer.name!r} field {name!r} has shape "
                                     f"{value.shape}, expected ({layer.particle_count}, ...)")
                if value.dtype.kind not in "biuf":
                    raise ValueError(f"layer {layer.name!r} field {name!r} has dtype "
                                     f"{value.dtype}, expected a number type")
                known = self._row_shapes.get((layer.name, name))
                if known is not None and known != value.shape:
                    raise ValueError(f"layer {layer.name!r} field {name!r} changed shape "
                                     f"from {known} to {value.shape}")
            if fields["position"].shape[1:] != (3,):
                raise ValueError(f"layer {layer.name!r}: position must be (N, 3)")
            layers[layer.name] = fields
        return layers

    def _create_fields(self, new: list[tuple[str, str, np.ndarray]], new_ledger=()) -> None:
        """Create the datasets of fields (and ledgers) seen for the first time, then (re)enter SWMR.

        No object can be created in SWMR mode, so the file is closed and reopened.
        """
        if self._file is not None:
            self._file.close()
        self._file = h5py.File(self.path, "a", libver=LIBVER)
        for layer_name in new_ledger:
            if layer_name not in self._layer_groups:
                raise ValueError(f"frame ledger has layer {layer_name!r} not in OutputInfo")
            group = self._file.require_group("observables/ledger").create_group(self._layer_groups[layer_name])
            group.attrs["name"] = layer_name
            group.attrs["first_frame"] = self.frame_count
            for key in LEDGER_KEYS:
                group.create_dataset(key, shape=(0,), maxshape=(None,), chunks=(1024,), dtype=np.float64)
            self._ledger_layers.add(layer_name)
        particles = self._file["particles"]
        for layer_name, name, value in new:
            link = self._layer_groups[layer_name]
            if link in particles:
                layer_group = particles[link]
            else:
                layer_group = particles.create_group(link, track_order=True)
            groups = self._field_groups[layer_name]
            groups[name] = _group_name(name, set(groups.values()))
            group = layer_group.create_group(groups[name])
            group.attrs["name"] = name
            group.attrs["first_frame"] = self.frame_count
            row_shape = value.shape
            self._row_shapes[(layer_name, name)] = row_shape
            # A fixed dimension may not be smaller than its chunk, hence None for 0.
            group.create_dataset("value", shape=(0, *row_shape),
                                 maxshape=(None, *[n if n else None for n in row_shape]),
                                 chunks=(1, *[max(n, 1) for n in row_shape]),
                                 dtype=value.dtype)
            group.create_dataset("step", shape=(0,), maxshape=(None,), chunks=(1024,),
                                 dtype=np.int64)
            group.create_dataset("time", shape=(0,), maxshape=(None,), chunks=(1024,),
                                 dtype=np.float64)
        self._file.swmr_mode = True

    def write(self, frame: Frame) -> None:
        """Append one frame and flush it to disk."""
        if self._closed:
            raise RuntimeError(f"RecorderHDF5({self.path}) is closed")
        layers = self._checked_layers(frame)
        new = [(layer_name, name, value)
               for layer_name, fields in layers.items()
               for name, value in fields.items()
               if name not in self._field_groups[layer_name]]
        new_ledger = [name for name in frame.ledger if name not in self._ledger_layers]
        if new or new_ledger or self._file is None:
            self._create_fields(new, new_ledger)
        particles = self._file["particles"]
        for layer_name, fields in layers.items():
            layer_group = particles[self._layer_groups[layer_name]]
            for name, value in fields.items():
                group = layer_group[self._field_groups[layer_name][name]]
                _append(group["value"], value)
                _append(group["step"], frame.step)
                _append(group["time"], frame.time)
        for layer_name, entries in frame.ledger.items():
            group = self._file[f"observables/ledger/{self._layer_groups[layer_name]}"]
            for key in LEDGER_KEYS:
                _append(group[key], float(entries[key]))
        # The frame index goes last: a frame counts only once all its data is in.
        _append(self._file["frames/step"], frame.step)
        _append(self._file["frames/time"], frame.time)
        self._file.flush()
        self.frame_count += 1

    def sync(self) -> None:
        """Flush the frames written so far to the disk (fsync), e.g. before a checkpoint counts them."""
        if self._file is not None:
            self._file.flush()
            os.fsync(self._file.id.get_vfd_handle())

    def close(self) -> None:
        """Close the file and write the XDMF sidecar next to it (idempotent)."""
        if self._closed:
            return
        self._closed = True
        if self._file is not None:
            self._file.close()
            self._file = None
        write_xdmf(self.path)

    def __enter__(self) -> RecorderHDF5:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _open_append(path: Path) -> h5py.File:
    """Open an existing output file for appending, without ever putting anything in its place
    but a copy of itself.

    A file whose writer was killed keeps the writer's flags and HDF5 will not open it for
    writing: it is copied into a clean file that replaces it (:func:`_rebuild`). Any other
    failure (locked by another program, damaged, unreadable, not HDF5) raises ConfigError
    naming the file and leaves it as it is.
    """
    try:
        return h5py.File(path, "a", libver=LIBVER)
    except OSError as exc:
        reason = exc
        if exc.errno in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK) and "lock" in str(exc):
            why = "another program holds it open (HDF5's file lock); close that program and try again"
        elif _left_open_by_writer(path):
            try:
                _rebuild(path)  # replaces the file only once the copy is complete
            except (OSError, KeyError, RuntimeError) as again:  # h5py's errors for an unreadable object
                reason = again
                why = "its writer did not close it and it cannot be read for a clean copy either"
            else:
                return h5py.File(path, "a", libver=LIBVER)
        else:
            why = "it is damaged, unreadable or not an HDF5 file"
    raise ConfigError(f"{path}: cannot open the HDF5 output to continue it: {why} ({reason}); the file is "
                      "left as it is")


def _rebuild(path: Path) -> None:
    """Copy a file left open by a killed SWMR writer into a clean file that replaces it.

    HDF5 refuses to open such a file for writing (it keeps the writer's flag); it
    reads fine in SWMR mode, and ``Group.copy`` copies its objects chunk by chunk
    with their attributes, chunking and maximum shapes.
    """
    tmp = path.with_name(path.name + ".tmp")
    try:
        with _open_read(path) as src, h5py.File(tmp, "w", libver=LIBVER) as dst:
            for key, value in src.attrs.items():
                dst.attrs[key] = value
            for name in src:
                src.copy(src[name], dst, name=name)
        fsync_path(tmp)
        os.replace(tmp, path)
    except BaseException:
        if tmp.exists():
            tmp.unlink()
        raise


# XDMF number types by NumPy dtype kind.
_XDMF_NUMBER = {"f": "Float", "i": "Int", "u": "UInt"}
# XDMF attribute types by the number of components per particle.
_XDMF_ATTRIBUTE = {1: "Scalar", 3: "Vector", 6: "Tensor6", 9: "Tensor"}


def _xdmf_hdf_item(parent, file_ref: str, dataset: h5py.Dataset) -> ET.Element:
    """A DataItem pointing at a whole HDF5 dataset."""
    item = ET.SubElement(parent, "DataItem", Format="HDF",
                         Dimensions=" ".join(map(str, dataset.shape)),
                         NumberType=_XDMF_NUMBER[dataset.dtype.kind],
                         Precision=str(dataset.dtype.itemsize))
    item.text = f"{file_ref}:{dataset.name}"
    return item


def _xdmf_row_item(parent, file_ref: str, dataset: h5py.Dataset, row: int) -> ET.Element:
    """A HyperSlab DataItem selecting row ``row`` of a (frames, N, ...) dataset."""
    row_shape = dataset.shape[1:]
    rank = dataset.ndim
    slab = ET.SubElement(parent, "DataItem", ItemType="HyperSlab", Type="HyperSlab",
                         Dimensions=" ".join(map(str, row_shape)))
    selection = ET.SubElement(slab, "DataItem", Format="XML", NumberType="Int",
                              Dimensions=f"3 {rank}")
    start = [row] + [0] * (rank - 1)
    stride = [1] * rank
    count = [1, *row_shape]
    selection.text = " ".join(map(str, start + stride + count))
    _xdmf_hdf_item(slab, file_ref, dataset)
    return slab


def write_xdmf(h5_path, xdmf_path=None) -> Path:
    """Write an XDMF 3 sidecar describing an HDF5 file of :class:`RecorderHDF5`.

    A temporal collection holds one spatial collection per frame; in it each layer
    is a Polyvertex grid whose geometry and attributes (fields of 1, 3, 6 or 9
    components: Scalar, Vector, Tensor6, Tensor) are HyperSlabs into the frame
    datasets, plus a static ``walls`` grid with its normals when there are walls.
    ``xdmf_path`` defaults to ``h5_path`` with the suffix ``.xmf``; the HDF5 file
    is referenced relative to it. Returns the path written.
    """
    h5_path = Path(h5_path)
    xdmf_path = h5_path.with_suffix(".xmf") if xdmf_path is None else Path(xdmf_path)
    file_ref = os.path.relpath(h5_path.resolve(), xdmf_path.resolve().parent)
    root = ET.Element("Xdmf", Version="3.0")
    domain = ET.SubElement(root, "Domain")
    series = ET.SubElement(domain, "Grid", Name="frames", GridType="Collection",
                           CollectionType="Temporal")
    with _open_read(h5_path) as file:
        times = file["frames/time"][:]
        walls = file["walls"]
        for k, time in enumerate(times):
            frame = ET.SubElement(series, "Grid", Name=f"frame_{k:06d}",
                                  GridType="Collection", CollectionType="Spatial")
            ET.SubElement(frame, "Time", Value=repr(float(time)))
            for layer_group in file["particles"].values():
                _xdmf_layer(frame, file_ref, file["model"][layer_group.name.split("/")[-1]],
                            layer_group, k)
            if walls["position"].shape[0] > 0:
                grid = ET.SubElement(frame, "Grid", Name="walls", GridType="Uniform")
                ET.SubElement(grid, "Topology", TopologyType="Polyvertex",
                              NumberOfElements=str(walls["position"].shape[0]),
                              NodesPerElement="1")
                geometry = ET.SubElement(grid, "Geometry", GeometryType="XYZ")
                _xdmf_hdf_item(geometry, file_ref, walls["position"])
                attribute = ET.SubElement(grid, "Attribute", Name="normal",
                                          AttributeType="Vector", Center="Node")
                _xdmf_hdf_item(attribute, file_ref, walls["normal"])
    ET.indent(root)
    xdmf_path.write_text('<?xml version="1.0" ?>\n' + ET.tostring(root, encoding="unicode")
                         + "\n")
    return xdmf_path


def _xdmf_layer(frame: ET.Element, file_ref: str, model: h5py.Group,
                layer_group: h5py.Group, k: int) -> None:
    """Add the Polyvertex grid of one layer at frame ``k`` (skipped if it has no position)."""
    fields = {_python_value(group.attrs["name"]): group for group in layer_group.values()}
    position = fields.get("position")
    if position is None or k < position.attrs["first_frame"]:
        return
    count = position["value"].shape[1]
    grid = ET.SubElement(frame, "Grid", Name=_python_value(model.attrs["name"]),
                         GridType="Uniform")
    ET.SubElement(grid, "Topology", TopologyType="Polyvertex",
                  NumberOfElements=str(count), NodesPerElement="1")
    geometry = ET.SubElement(grid, "Geometry", GeometryType="XYZ")
    _xdmf_row_item(geometry, file_ref, position["value"], k - position.attrs["first_frame"])
    for name, group in fields.items():
        value = group["value"]
        row = k - int(group.attrs["first_frame"])
        components = int(np.prod(value.shape[2:], dtype=np.int64))
        if (name == "position" or row < 0 or value.ndim > 3
                or components not in _XDMF_ATTRIBUTE or value.dtype.kind not in _XDMF_NUMBER):
            continue
        attribute = ET.SubElement(grid, "Attribute", Name=name,
                                  AttributeType=_XDMF_ATTRIBUTE[components], Center="Node")
        _xdmf_row_item(attribute, file_ref, value, row)


@dataclass
class Run:
    """A run read back from an HDF5 file of :class:`RecorderHDF5` (see :func:`load_h5`).

    Header data is loaded at once; frame data is read from the file on demand.
    """

    path: Path
    """The HDF5 file."""
    dim: int
    """Spatial dimension, 2 or 3."""
    scene_toml: str
    """The scene as a TOML document."""
    frames_per_second: float
    """Output frame rate of the run."""
    attributes: dict
    """Extra run metadata (``OutputInfo.attributes``)."""
    layers: dict[str, dict]
    """layer name -> LayerInfo constants (phase, particle_count, particle_radius,
    particle_mass, smoothing_length, material dict), in the written order."""
    walls: dict[str, np.ndarray]
    """``position`` and ``normal`` of the wall particles, (M, 3) each."""
    wall_radius: float
    """Half the wall particle spacing [m]."""
    times: np.ndarray
    """Simulated time of every frame [s], (F,) float64."""
    steps: np.ndarray
    """Solver step of every frame, (F,) int64."""
    ledgers: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    """Mass ledger per layer: layer name -> ``start``/``stored``/``in``/``out`` arrays
    [kg], one entry per frame from the layer's first ledger on (empty if none was written)."""
    _groups: dict = field(default_factory=dict, repr=False)
    # layer name -> (layer group path, field name -> (field group path, first_frame))

    def __len__(self) -> int:
        return len(self.times)

    def frame(self, k: int) -> Frame:
        """Frame ``k`` (negative counts from the end) as a :class:`Frame`."""
        if not -len(self) <= k < len(self):
            raise IndexError(f"frame {k} out of range for {len(self)} frames")
        k %= len(self)
        layers = {}
        with _open_read(self.path) as file:
            for layer_name, (_, fields) in self._groups.items():
                layers[layer_name] = {
                    name: file[f"{group}/value"][k - first]
                    for name, (group, first) in fields.items() if k >= first}
        return Frame(step=int(self.steps[k]), time=float(self.times[k]), layers=layers)

    def field(self, layer: str, name: str) -> np.ndarray:
        """All frames of one field, shape (frames, N, ...).

        Row 0 is the frame in which the field first appeared (frame 0 as a rule).
        """
        group, first = self._groups[layer][1][name]
        with _open_read(self.path) as file:
            return file[f"{group}/value"][:max(len(self) - first, 0)]

    def output_info(self) -> OutputInfo:
        """The run's header as an :class:`OutputInfo` (e.g. to convert it to USD)."""
        return OutputInfo(
            dim=self.dim,
            layers=[LayerInfo(name=name, **constants)
                    for name, constants in self.layers.items()],
            wall_position=self.walls["position"], wall_normal=self.walls["normal"],
            wall_radius=self.wall_radius, scene_toml=self.scene_toml,
            frames_per_second=self.frames_per_second, attributes=dict(self.attributes))


def load_h5(path) -> Run:
    """Read the header and frame index of an HDF5 file written by :class:`RecorderHDF5`.

    Also works on a file whose writer is still running or was killed: it then
    holds every frame flushed so far.
    """
    with _open_read(path) as file:
        parameters = {key: _python_value(value) for key, value in file["parameters"].attrs.items()}
        layers, groups = {}, {}
        for group in file["model"].values():
            attrs = {key: _python_value(value) for key, value in group.attrs.items()}
            name = attrs.pop("name")
            material = {key[len("material."):]: attrs.pop(key)
                        for key in list(attrs) if key.startswith("material.")}
            layers[name] = {**attrs, "material": material}
            fields = {}
            particles = file["particles"]
            link = group.name.split("/")[-1]
            if link in particles:
                for field_group in particles[link].values():
                    fields[_python_value(field_group.attrs["name"])] = (
                        field_group.name, int(field_group.attrs["first_frame"]))
            groups[name] = (f"/particles/{link}", fields)
        ledgers = {}
        n_frames = len(file["frames/time"])
        for group in file.get("observables/ledger", {}).values():
            rows = max(n_frames - int(group.attrs["first_frame"]), 0)
            ledgers[_python_value(group.attrs["name"])] = {key: group[key][:rows] for key in LEDGER_KEYS}
        # With a killed writer a field may hold one row more than the index: the
        # index is written last, so it bounds the complete frames.
        return Run(
            path=Path(path),
            dim=int(parameters.pop("dim")),
            scene_toml=parameters.pop("scene_toml"),
            frames_per_second=float(parameters.pop("frames_per_second")),
            attributes=parameters,
            layers=layers,
            walls={"position": file["walls/position"][:], "normal": file["walls/normal"][:]},
            wall_radius=float(_python_value(file["walls"].attrs["radius"])),
            times=file["frames/time"][:],
            steps=file["frames/step"][:],
            ledgers=ledgers,
            _groups=groups,
        )
