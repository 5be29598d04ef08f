"""Start a scene from a given packing: ``[initial] state = "FILE"``.

The scene builds its container and walls as usual, then takes the elements' positions (and,
where the file has them, velocities, angular velocities and core radii) from FILE instead
of its own filling — to reuse one settled fill across a sweep of Cs, or to start from the
same packing as another code. FILE (relative to the case file's folder) is

- an sccdem run file (``.h5``): its last complete frame; ``radius`` from the frame or the
  per-element constant, ``velocity`` and ``angular_velocity`` when written;
- a LAMMPS data file (any other name), ``atom_style sphere``: the ``Atoms`` section's
  ``id type diameter density x y z`` rows (sorted by id), the core radius = diameter / 2,
  and the ``Velocities`` section (``id vx vy vz wx wy wz``) when present. A 2D case reads
  LAMMPS's x–y plane as its x–z plane (y is the vertical there), and z must be 0.

Each element's paste layer is the mix's (scaled by coarse_grain), its mass follows from its
core radius by the scene's own rule (the two-phase element of PHYSICS §2, or the grain
density of a paste-free scene); the LAMMPS density column is not used. Without radii in the
file, the element count must be the scene's own and its radii are kept.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..errors import SccDemError
from ..mix import element_mass


def initial_path(case) -> Path:
    """FILE of ``[initial] state``, relative to the case file's folder."""
    p = Path(case.initial.state)
    if not p.is_absolute() and case.path is not None:
        p = Path(case.path).parent / p
    return p


def read_run_file_state(path: Path, dimension: int) -> dict:
    from ..output.hdf5 import read_run
    run = read_run(path)
    if run["dimension"] != dimension:
        raise SccDemError(f"initial.state: {path} is a {run['dimension']}D run, the case "
                          f"is {dimension}D")
    if not len(run["frame_times"]) or "position" not in run["fields"]:
        raise SccDemError(f"initial.state: {path} holds no position frame")
    frame = run["frame"](-1)
    out = {"position": frame["position"]}
    if "radius" in frame:
        out["radius"] = frame["radius"]
    elif "radius" in run["constants"]:
        out["radius"] = run["constants"]["radius"]
    for name in ("velocity", "angular_velocity"):
        if name in frame:
            out[name] = frame[name]
    return out


def read_lammps_data(path: Path, dimension: int) -> dict:
    """The Atoms (atom_style sphere) and Velocities sections of a LAMMPS data file."""
    try:
        lines = path.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as err:
        raise SccDemError(f"initial.state: cannot read {path} ({err})") from None
    sections: dict[str, list[list[float]]] = {}
    current = None
    for number, raw in enumerate(lines[1:], start=2):       # line 1 is the title
        line = raw.split("#")[0].strip()
        if not line:
            continue
        head = line.split()[0]
        if head in ("Atoms", "Velocities", "Masses", "Bonds", "Angles", "Ellipsoids"):
            current = head
            sections[current] = []
            style = raw.split("#")[1].strip() if "#" in raw else ""
            if head == "Atoms" and style and style != "sphere":
                raise SccDemError(f"initial.state: {path}, line {number}: Atoms # {style} "
                                  f"(expected atom_style sphere)")
            continue
        if current is None:
            continue                                        # header: counts and box
        try:
            sections[current].append([float(v) for v in line.split()])
        except ValueError:
            raise SccDemError(f"initial.state: {path}, line {number}: not a row of numbers "
                              f"in section {current}") from None
    atoms = sections.get("Atoms")
    if not atoms:
        raise SccDemError(f"initial.state: {path}: no Atoms section (expected a LAMMPS data "
                          f"file, atom_style sphere, or an sccdem .h5 run file)")
    if any(len(r) < 7 for r in atoms):
        raise SccDemError(f"initial.state: {path}: Atoms rows need id type diameter density "
                          f"x y z (atom_style sphere)")
    a = np.array([r[:7] for r in atoms])
    a = a[np.argsort(a[:, 0], kind="stable")]
    xyz = a[:, 4:7]
    if dimension == 2:
        if np.any(xyz[:, 2] != 0.0):
            raise SccDemError(f"initial.state: {path}: a 2D case needs z = 0 for every atom "
                              f"(LAMMPS 2D: the x–y plane)")
        position = xyz[:, :2]
    else:
        position = xyz
    out = {"position": position, "radius": 0.5 * a[:, 2]}
    vel = sections.get("Velocities")
    if vel:
        v = np.array([r[:7] for r in vel if len(r) >= 7])
        if len(v) != len(a):
            raise SccDemError(f"initial.state: {path}: {len(v)} velocity rows for {len(a)} "
                              f"atoms")
        v = v[np.argsort(v[:, 0], kind="stable")]
        out["velocity"] = v[:, 1:3] if dimension == 2 else v[:, 1:4]
        # LAMMPS 2D rotates about z (out of its plane), which is our y
        out["angular_velocity"] = v[:, 6:7] if dimension == 2 else v[:, 4:7]
    return out


def initial_state(case, positions, elements, log=None):
    """(positions, elements, velocity or None, angular velocity or None) of the case's
    ``[initial] state`` file, in place of the scene's own ``positions`` and ``elements``."""
    from .common import Elements, out_of_plane_thickness
    path = initial_path(case)
    dim = case.simulation.dimension
    if not path.is_file():
        raise SccDemError(f"initial.state: no such file {path}")
    data = (read_run_file_state(path, dim) if path.suffix in (".h5", ".hdf5")
            else read_lammps_data(path, dim))
    pos = np.ascontiguousarray(data["position"], dtype=float)
    n = len(pos)
    if n < 1 or pos.shape[1] != dim or not np.all(np.isfinite(pos)):
        raise SccDemError(f"initial.state: {path}: expected finite {dim}D positions")
    radius = data.get("radius")
    if radius is None:
        if n != len(elements.radius):
            raise SccDemError(f"initial.state: {path} has {n} elements without radii, the "
                              f"scene {len(elements.radius)} (expected the same count)")
        new = elements
    else:
        radius = np.ascontiguousarray(radius, dtype=float).reshape(-1)
        if len(radius) != n or not np.all(radius > 0):
            raise SccDemError(f"initial.state: {path}: expected one positive radius per "
                              f"element")
        layer = np.full(n, float(elements.layer.max()) if len(elements.layer) else 0.0)
        if layer[0] > 0.0:
            thick = out_of_plane_thickness(case) if dim == 2 else None
            mass = np.atleast_1d(element_mass(radius, case.mix_result, dim, thick))
        else:       # plain grains: the scene's grain density
            volume = (4.0 / 3.0 * math.pi * elements.radius**3 if dim == 3
                      else math.pi * elements.radius**2)
            density = float(np.mean(elements.mass / volume))
            mass = density * (4.0 / 3.0 * math.pi * radius**3 if dim == 3
                              else math.pi * radius**2)
        new = Elements(radius, layer, np.asarray(mass, float))
    velocity = data.get("velocity")
    omega = data.get("angular_velocity")
    if log is not None:
        log(f"initial state: {n} elements from {path}"
            + (" with velocities" if velocity is not None else ""))
    return pos, new, velocity, omega
