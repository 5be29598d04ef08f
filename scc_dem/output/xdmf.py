"""An XDMF description of a run file, so ParaView opens the trajectory directly.

The ``.xdmf`` file holds no data: a temporal collection with one uniform grid per
frame, each a Polyvertex topology (one vertex per element) whose geometry and
attributes are HyperSlab selections of frame i in the run's HDF5 datasets, referenced
by the HDF5 file's name relative to the ``.xdmf`` file. It can be rewritten at any
time from the ``.h5`` alone, also for an interrupted run (it covers the frames there).

Choices (see docs/output.md):

- 3D: GeometryType XYZ from ``/particles/all/position/value``.
- 2D: GeometryType XY from the (x, z) columns: ParaView shows the vertical z as its y
  axis (vertical on screen in the default 2D view) and puts every disc at its z = 0.
- Vectors: 3D velocity, force and angular velocity are 3-component Vector attributes.
  2D vectors are written one Scalar attribute per component (``velocity_x``,
  ``velocity_z``, ...) because VTK vectors must have 3 components; the 2D angular
  velocity is a Scalar (``angular_velocity``, about the y axis).
- ``radius`` (time-dependent field or per-element constant) and other constants such
  as ``mass`` are Scalar attributes; the paste layer δ is in the HDF5 file's
  ``/particles/all`` attribute ``paste_layer_thickness``.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import h5py

from scc_dem.errors import SccDemError

_AXES = {2: ("x", "z"), 3: ("x", "y", "z")}


def _shape_text(shape) -> str:
    return " ".join(str(int(s)) for s in shape)


def _hdf_item(parent, h5_ref: str, path: str, shape) -> ET.Element:
    item = ET.SubElement(parent, "DataItem", Dimensions=_shape_text(shape), NumberType="Float",
                         Precision="8", Format="HDF")
    item.text = f"{h5_ref}:{path}"
    return item


def _hyperslab(parent, h5_ref: str, path: str, full_shape, start, count) -> ET.Element:
    """A HyperSlab DataItem selecting ``count`` values from ``start`` (stride 1) of the
    dataset; its Dimensions are the selected shape with unit axes dropped."""
    out_shape = [c for c in count if c != 1] or [1]
    slab = ET.SubElement(parent, "DataItem", ItemType="HyperSlab", Dimensions=_shape_text(out_shape), Type="HyperSlab")
    sel = ET.SubElement(slab, "DataItem", Dimensions=f"3 {len(full_shape)}", Format="XML")
    sel.text = "\n".join([_shape_text(start), _shape_text([1] * len(full_shape)), _shape_text(count)])
    _hdf_item(slab, h5_ref, path, full_shape)
    return slab


def write_xdmf(h5_path: str | Path, xdmf_path: str | Path | None = None) -> Path:
    """Write the XDMF 3 description of run file ``h5_path``; returns its path (default:
    beside it, same stem, ``.xdmf``). The run must have position frames."""
    h5_path = Path(h5_path)
    xdmf_path = h5_path.with_suffix(".xdmf") if xdmf_path is None else Path(xdmf_path)
    ref = Path(os.path.relpath(h5_path.resolve(), xdmf_path.resolve().parent)).as_posix()
    from scc_dem.output.hdf5 import open_run_file
    with open_run_file(h5_path) as f:
        part = f.get("particles/all")
        if part is None or "position" not in part:
            raise SccDemError(f"{h5_path}: no position frames, nothing for ParaView to show")
        dim = int(f.attrs["dimension"])
        n = int(f.attrs["n_particles"])
        fields = {k: part[k]["value"].shape for k in part if isinstance(part[k], h5py.Group) and "value" in part[k]}
        n_frames = min([part["position/step"].shape[0]] + [s[0] for s in fields.values()])
        times = part["position/time"][:n_frames]
        constants = {k: part[k].shape for k in part if isinstance(part[k], h5py.Dataset) and part[k].shape == (n,)}

    root = ET.Element("Xdmf", Version="3.0")
    domain = ET.SubElement(root, "Domain")
    series = ET.SubElement(domain, "Grid", Name="particles", GridType="Collection", CollectionType="Temporal")
    for i in range(n_frames):
        grid = ET.SubElement(series, "Grid", Name=f"frame_{i}", GridType="Uniform")
        ET.SubElement(grid, "Time", Value=repr(float(times[i])))
        ET.SubElement(grid, "Topology", TopologyType="Polyvertex", NumberOfElements=str(n), NodesPerElement="1")
        geom = ET.SubElement(grid, "Geometry", GeometryType="XYZ" if dim == 3 else "XY")
        pshape = fields["position"]
        _hyperslab(geom, ref, "/particles/all/position/value", pshape, [i, 0, 0], [1, n, dim])
        for name, shape in fields.items():
            if name == "position":
                continue
            path = f"/particles/all/{name}/value"
            if len(shape) == 2:  # (frames, N): scalar per element
                att = ET.SubElement(grid, "Attribute", Name=name, AttributeType="Scalar", Center="Node")
                _hyperslab(att, ref, path, shape, [i, 0], [1, n])
            elif shape[2] == 3:
                att = ET.SubElement(grid, "Attribute", Name=name, AttributeType="Vector", Center="Node")
                _hyperslab(att, ref, path, shape, [i, 0, 0], [1, n, 3])
            elif shape[2] == 1:
                att = ET.SubElement(grid, "Attribute", Name=name, AttributeType="Scalar", Center="Node")
                _hyperslab(att, ref, path, shape, [i, 0, 0], [1, n, 1])
            else:
                for c, axis in enumerate(_AXES[dim]):
                    att = ET.SubElement(grid, "Attribute", Name=f"{name}_{axis}", AttributeType="Scalar", Center="Node")
                    _hyperslab(att, ref, path, shape, [i, 0, c], [1, n, 1])
        for name, shape in constants.items():
            att = ET.SubElement(grid, "Attribute", Name=name, AttributeType="Scalar", Center="Node")
            _hdf_item(att, ref, f"/particles/all/{name}", shape)

    ET.indent(root)
    xdmf_path.parent.mkdir(parents=True, exist_ok=True)
    with open(xdmf_path, "wb") as out:
        out.write(b'<?xml version="1.0" ?>\n<!DOCTYPE Xdmf SYSTEM "Xdmf.dtd" []>\n')
        out.write(ET.tostring(root, encoding="utf-8"))
        out.write(b"\n")
    return xdmf_path
