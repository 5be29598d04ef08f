"""Contact parameters shared by every law, as one typed tuple the kernels receive.

A NamedTuple (not a positional float array) keeps names inside the kernels; all fields are
floats so Numba sees a homogeneous tuple. Each law reads the fields it needs; the integer
``LAW_*`` constants select the law inside kernels. Between kernels a law travels as an empty
tuple of its own type (``LAW_TAGS``): a chunk loop given ``BinghamLaw()`` is compiled for that
law alone, and its type pickles by name, so the compiled loop caches (a jitted function passed
as an argument would not: its type changes from process to process and every run recompiles).
"""
from __future__ import annotations

import math
from typing import NamedTuple

LAW_HOOKE = 0
LAW_TWO_PHASE = 1
LAW_BINGHAM = 2        # the four-zone normal law with a yield-stress (Bingham) paste in shear
LAWS = {"hooke": LAW_HOOKE, "two_phase": LAW_TWO_PHASE, "two_phase_bingham": LAW_BINGHAM}


class HookeLaw(NamedTuple):
    """The Hooke law, as a type the compiler dispatches on (see the module docstring)."""


class TwoPhaseLaw(NamedTuple):
    """The paper's four-zone law, as a type the compiler dispatches on."""


class BinghamLaw(NamedTuple):
    """The four-zone law with the Bingham paste, as a type the compiler dispatches on."""


#: the tag of each law, by its ``LAW_*`` number
LAW_TAGS = {LAW_HOOKE: HookeLaw(), LAW_TWO_PHASE: TwoPhaseLaw(), LAW_BINGHAM: BinghamLaw()}


class ContactParams(NamedTuple):
    # --- Hooke (linear spring–dashpot, the peer-benchmark law) ---
    hooke_kn: float          # N/m, normal stiffness
    hooke_beta: float        # damping ratio ζ from the restitution coefficient
    # --- two-phase (four-zone) law, PHYSICS §3 ---
    k_a: float               # N/m, grain (zone A) stiffness
    cs: float                # Pa, the paste's characteristic stress
    alpha0: float            # F_B0 = alpha0·Cs·πR*²
    alpha1: float            # F_B1 = alpha1·Cs·πR*²
    rupture_factor: float    # 1 + θ/2 in Lian's S_rup = h + (1 + θ/2)·V_b^(1/3)
    beta_core: float         # damping ratio in zone A (from the restitution coefficient)
    beta_paste: float        # damping ratio in zones B, C (used when viscosity == 0)
    viscosity: float         # Pa·s, paste plastic viscosity; > 0 → c = 6πηR*²/h in zones B, C
                             # (two_phase_bingham: also the film's shear, c_t = η·A/h)
    ramp: float              # fraction of h over which snap-in cohesion ramps in (0 = jump)
    # --- shared ---
    kt_ratio: float          # k_t / k_n,local
    tangential_damping: float  # 1: c_t = 2ζ√(m* k_t); 0: none (LAMMPS gammat = 0)
    mu_core: float           # Coulomb coefficient when the cores touch (zone A); Hooke: μ
    mu_paste: float          # Coulomb coefficient when only the paste layers touch (B, C)
    mu_wall: float           # Coulomb coefficient against walls
    mu_roll: float           # rolling-resistance coefficient (0 = off)
    # --- two-phase Bingham law (contact.bingham): the paste yields in shear at its stress ---
    alpha_yield: float = 0.0     # F_y = alpha_yield·Cs·A, the paste contact's shear yield force
    thickness_2d: float = 0.0    # m, disc thickness t in 2D (A scaled by t/(R_i+R_j)); 0 in 3D
    wall_yield_share: float = 1.0     # a wall contact's yield: this share of F_y (and the dashpot)
    wall_cohesion_share: float = 1.0  # a wall bridge's pull: this share of the bridge's
    wall_film_share: float = 1.0      # a wall contact's film drag: this share of η·A/h


def damping_ratio(restitution: float) -> float:
    """ζ = −ln e / √(π² + ln² e) for a linear spring–dashpot (e in (0, 1]; e = 1 → 0)."""
    if restitution >= 1.0:
        return 0.0
    if restitution <= 0.0:
        raise ValueError("restitution must be > 0")
    le = math.log(restitution)
    return -le / math.sqrt(math.pi**2 + le**2)


def rupture_distance(h: float, r_star: float, rupture_factor: float = 1.0) -> float:
    """Lian et al. (1993) rupture distance with the bridge volume of the two layers over the
    contact cap: S_rup = h + (1 + θ/2)·V_b^(1/3), V_b = 2π R* δ̄², δ̄ = h/2 (PHYSICS §3), m."""
    vb = 2.0 * math.pi * r_star * (0.5 * h) ** 2
    return h + rupture_factor * vb ** (1.0 / 3.0)


def hooke_params(kn: float, restitution: float, mu: float, kt_ratio: float = 2.0 / 7.0,
                 tangential_damping: bool = False, mu_wall: float | None = None) -> ContactParams:
    """Parameters of the plain linear spring–dashpot law (LAMMPS gran/hooke/history)."""
    return ContactParams(
        hooke_kn=kn, hooke_beta=damping_ratio(restitution),
        k_a=kn, cs=0.0, alpha0=0.0, alpha1=0.0, rupture_factor=1.0, beta_core=0.0,
        beta_paste=0.0, viscosity=0.0, ramp=0.0,
        kt_ratio=kt_ratio, tangential_damping=1.0 if tangential_damping else 0.0,
        mu_core=mu, mu_paste=mu, mu_wall=mu if mu_wall is None else mu_wall, mu_roll=0.0,
    )


def two_phase_params(k_a: float, cs: float, alpha0: float = 1.0, alpha1: float = 1.0,
                     contact_angle_deg: float = 0.0, restitution: float = 0.3,
                     viscosity: float = 0.0, ramp: float = 0.0, kt_ratio: float = 2.0 / 7.0,
                     mu_core: float = 0.7, mu_paste: float = 0.5, mu_wall: float | None = None,
                     mu_roll: float = 0.1, tangential_damping: bool = True,
                     alpha_yield: float = 0.0, thickness_2d: float = 0.0,
                     wall_yield_share: float = 1.0,
                     wall_cohesion_share: float = 1.0,
                     wall_film_share: float = 1.0) -> ContactParams:
    """Parameters of the paper's two-phase law (PHYSICS §3–4) and of its Bingham variant
    (alpha_yield, thickness_2d and the wall shares; unused by the paper's law)."""
    beta = damping_ratio(restitution)
    return ContactParams(
        hooke_kn=k_a, hooke_beta=beta,
        k_a=k_a, cs=cs, alpha0=alpha0, alpha1=alpha1,
        rupture_factor=1.0 + 0.5 * math.radians(contact_angle_deg), beta_core=beta,
        beta_paste=beta, viscosity=viscosity, ramp=ramp,
        kt_ratio=kt_ratio, tangential_damping=1.0 if tangential_damping else 0.0,
        mu_core=mu_core, mu_paste=mu_paste, mu_wall=mu_paste if mu_wall is None else mu_wall,
        mu_roll=mu_roll, alpha_yield=alpha_yield, thickness_2d=thickness_2d,
        wall_yield_share=wall_yield_share, wall_cohesion_share=wall_cohesion_share,
        wall_film_share=wall_film_share,
    )
