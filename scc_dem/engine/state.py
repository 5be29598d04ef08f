"""Particle state as contiguous arrays.

Coordinates: 3D stores (x, y, z); 2D stores (x, z) — discs whose centres move in the vertical
x–z plane, as in the paper's PFC2D runs — and one rotation (about y). The vertical axis is
always the last column. 2D allocates no third axis.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FLOAT = np.float64


@dataclass
class State:
    """Per-element arrays (SI units).

    position          (N, D) float64, m
    velocity          (N, D) float64, m/s
    angular_velocity  (N, R) float64, rad/s; R = 1 in 2D (rotation about y), 3 in 3D
    force             (N, D) float64, N    (contact + gravity, from the last force pass)
    torque            (N, R) float64, N·m
    radius            (N,)   float64, m    grain core radius R_i
    layer             (N,)   float64, m    paste-layer thickness δ_i (0 for plain grains)
    mass              (N,)   float64, kg   grain plus its share of all the paste (PHYSICS §2)
    inertia           (N,)   float64, kg·m² solid sphere (3D) / disc (2D) of radius R_i + δ_i
    """

    position: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    force: np.ndarray
    torque: np.ndarray
    radius: np.ndarray
    layer: np.ndarray
    mass: np.ndarray
    inertia: np.ndarray

    @property
    def dimension(self) -> int:
        return self.position.shape[1]

    @property
    def n(self) -> int:
        return self.position.shape[0]

    @property
    def outer_radius(self) -> np.ndarray:
        return self.radius + self.layer

    def kinetic_energy(self) -> float:
        """Translational plus rotational kinetic energy, J."""
        # sums, not np.dot: a BLAS dot may be threaded, and its order (round-off) would then
        # depend on the machine; the rest watches compare this energy with thresholds
        v2 = np.einsum("ij,ij->i", self.velocity, self.velocity)
        w2 = np.einsum("ij,ij->i", self.angular_velocity, self.angular_velocity)
        return 0.5 * float(np.sum(self.mass * v2)) + 0.5 * float(np.sum(self.inertia * w2))

    def potential_energy(self, gravity: np.ndarray) -> float:
        """Gravitational potential energy relative to height 0, J (gravity vector in m/s²)."""
        g_dot_x = np.einsum("ij,j->i", self.position, np.asarray(gravity, float))
        return -float(np.sum(self.mass * g_dot_x))


def make_state(position, radius, layer=None, mass=None, density=None, velocity=None) -> State:
    """Build a State, coercing and checking arrays once at the boundary.

    Either ``mass`` (kg per element) or ``density`` (kg/m³ of the core sphere, for plain grains)
    must be given. Inertia: solid sphere 2/5 m r² (3D) or disc 1/2 m r² (2D), r = R + δ.
    """
    pos = np.ascontiguousarray(position, dtype=FLOAT)
    if pos.ndim != 2 or pos.shape[1] not in (2, 3):
        raise ValueError(f"position must be (N, 2) or (N, 3), got {pos.shape}")
    n, dim = pos.shape
    rad = np.ascontiguousarray(np.broadcast_to(np.asarray(radius, FLOAT), (n,)), dtype=FLOAT).copy()
    lay = np.zeros(n) if layer is None else np.broadcast_to(np.asarray(layer, FLOAT), (n,)).copy()
    if mass is None:
        if density is None:
            raise ValueError("give mass or density")
        mass = density * 4.0 / 3.0 * np.pi * rad**3
    m = np.broadcast_to(np.asarray(mass, FLOAT), (n,)).copy()
    outer = rad + lay
    inertia = (0.4 if dim == 3 else 0.5) * m * outer**2
    rdim = 3 if dim == 3 else 1
    vel = np.zeros((n, dim)) if velocity is None else np.ascontiguousarray(velocity, dtype=FLOAT).copy()
    return State(
        position=pos.copy(), velocity=vel, angular_velocity=np.zeros((n, rdim)),
        force=np.zeros((n, dim)), torque=np.zeros((n, rdim)),
        radius=rad, layer=np.ascontiguousarray(lay), mass=m, inertia=inertia,
    )
