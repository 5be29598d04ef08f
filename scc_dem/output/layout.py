"""The run file's layout and names: schema and H5MD versions, the frame fields and their
shapes, the units expected, the partial file's name (the layout itself: ``output.hdf5``)."""

from __future__ import annotations

from pathlib import Path

SCHEMA_VERSION = 1
#: The root attribute ``stopped`` until the writer closes the file: a file that says so while
#: no run writes it was left by a killed process.
NOT_CLOSED = "not closed: still running, or the process was killed"
H5MD_VERSION = (1, 1)

#: Time-dependent per-element fields a run may write: name -> (unit, kind).
#: kind "vector": (N, dimension); "rotation": (N, 1) in 2D, (N, 3) in 3D; "scalar": (N,).
FIELDS: dict[str, tuple[str, str]] = {
    "position": ("m", "vector"),
    "velocity": ("m/s", "vector"),
    "angular_velocity": ("rad/s", "rotation"),
    "radius": ("m", "scalar"),
    "force": ("N", "vector"),
}

#: Units of the observables and constants the scenes are expected to write.
KNOWN_UNITS: dict[str, str] = {
    "kinetic_energy": "J",
    "spread_diameter": "m",
    "front_diameter": "m",
    "deposit_height": "m",
    "mass_left": "kg",
    "cone_height": "m",
    "wall_height": "m",
    "gate_opening": "m",
    "mean_height": "m",
    "mass": "kg",
    "radius": "m",
}


def field_shape(name: str, n_particles: int, dimension: int) -> tuple[int, ...]:
    """Shape of one frame of field ``name`` for ``n_particles`` elements."""
    if name not in FIELDS:
        raise ValueError(f"unknown field {name!r}; known fields: {', '.join(FIELDS)}")
    kind = FIELDS[name][1]
    if kind == "vector":
        return (n_particles, dimension)
    if kind == "rotation":
        return (n_particles, 1 if dimension == 2 else 3)
    return (n_particles,)


def partial_path(path: str | Path) -> Path:
    """Where the run file ``path`` is written until it is complete: ``NAME.partial.h5``."""
    path = Path(path)
    return path.with_name(f"{path.stem}.partial{path.suffix or '.h5'}")
