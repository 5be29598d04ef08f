"""The coefficients a case gets when it names none: one table per contact law, with the reason.

The keys ``paste.bond_alpha_0``, ``bond_alpha_1``, ``yield_alpha``, ``plastic_viscosity_pa_s``
and ``pressure_share`` default to "the law's value"; ``resolve_paste_coefficients`` is the one
place a scene turns that into numbers (so `sccdem check`, the run file and the contact law all
see the same ones).

two_phase_bingham (the default law) was calibrated against issue 8's item 4 with mix A and the
pastes N1–N4 (docs/validation.md has the runs):
- α0 = 1000: F_B0 = α0·Cs·πR*² is the force at which the paste is squeezed out and the cores
  touch. With α0 = 1 it was ~1 % of the weight a bottom contact carries and every contact sat
  in zone A (a frictional pile of cores); at 1000 the layers carry the buoyant weight of the
  column (docs/validation.md §2).
- α1 = α_y = 30: the bridge's cohesion and the paste contact's yield force, both per Cs·A.
  A contact's stress is not the paste's: Cs is a tensile test's characteristic stress, the
  contact area πR*² a fraction of the element's cross-section, and a network of contacts
  resists shear by far fewer of them than a continuum's area. At 150 the 3D N1 cone spread
  466 mm (below SF1), at 75 546 mm, at 50 584 mm and N4 753 mm (seed 1, s = 6, η = 5): a
  yield-stress pancake's D ∝ τ0^(−1/5) within a few per cent; 3 (a first guess) let N4 pass
  1.6 m. 30 with η = 30 (below) is the pair that passes every slump criterion of N1 and N4
  at seed 1 (docs/validation.md §2e–2f): the film's viscosity holds the early flow back, so
  the yield coefficient can be lower for the same final spread.
- η = PLASTIC_VISCOSITY_PA_S = 30 Pa·s: the paste film's plastic viscosity, sheared at v_t/h
  and squeezed (6πηR*²/h). It sets t500: at η = 1 the N4 cone passed 500 mm in 0.67 s, at 5
  in 0.68–0.99 s for all four pastes (EN 206 asks t500 ≥ 1 s of any SCC class, measured
  SCC 1–6 s), at 30 N1 in 1.84 s and N4 in 1.25 s (seed 1). It costs time steps: the squeeze film's
  dashpot bounds the step above η ≈ 10 Pa·s (docs/model.md §7).
- β = the mix's paste_weight_share, 1 − V_s(ρ_s − ρ_p)/ρ (0.910 for mix A): the paste carries
  the hydrostatic pressure and the contacts the grains' buoyant weight (docs/model.md §6b).
- the walls' shares of the paste's yield and pull (``paste.wall_yield_share``,
  ``wall_cohesion_share``): 0 in the V-funnel, 1 elsewhere (WALL_SLIP_TESTS). In the funnel
  the paste slips along the dampened steel (EN 12350-9 moistens it) over a viscous layer
  and the mass descends as a plug: with the walls holding the paste as a grain does, the 2D
  N1 funnel arched over its outlet with 26 % inside; with slip it emptied (20.6 s at
  α = 150, docs/vfunnel.md; the runs at α = 50 in docs/validation.md).
  On the slump's plate the paste is sheared at its yield stress, as the Roussel–Coussot
  spread (PHYSICS §7) assumes — a plate that let it slip would spread the sample by sliding,
  not by yielding.
- the slip layer's viscosity (``paste.wall_film_share``): WALL_FILM_SHARE of the paste's in
  the V-funnel, the paste's own elsewhere. The dampened funnel's layer is water-rich (wetter
  than the paste). With the paste's own η = 30 Pa·s on the slipping walls the 2D N1 funnel
  kept 3.8 % of its mass on them (blocked, at η = 25); at 0.2 it emptied in 11.95 s
  (docs/validation.md §2e–2f).

two_phase (the paper's law, Coulomb on every contact) keeps the paper's uncalibrated α = 1,
no paste pressure and the restitution damping: it is there to reproduce the paper, whose
spread barely depends on the paste (docs/validation.md §2).
"""
from __future__ import annotations

from dataclasses import dataclass

#: η of the paste film for two_phase_bingham when the case gives none, Pa·s
PLASTIC_VISCOSITY_PA_S = 30.0


@dataclass(frozen=True)
class LawDefaults:
    alpha0: float
    alpha1: float
    yield_alpha: float
    viscosity_pa_s: float       # 0: the zone B/C damping from the restitution coefficient
    pressure_from_mix: bool     # True: β = the mix's paste_weight_share; False: 0


LAW_DEFAULTS = {
    "two_phase_bingham": LawDefaults(1000.0, 30.0, 30.0, PLASTIC_VISCOSITY_PA_S, True),
    "two_phase": LawDefaults(1.0, 1.0, 0.0, 0.0, False),
    "hooke": LawDefaults(1.0, 1.0, 0.0, 0.0, False),
}


#: the tests whose walls let the paste slip by default (two_phase_bingham; reason above)
WALL_SLIP_TESTS = frozenset({"vfunnel"})

#: the slip layer's viscosity there, as a share of the paste's (paste.wall_film_share)
WALL_FILM_SHARE = 0.2


@dataclass(frozen=True)
class PasteCoefficients:
    """What the contact law and the paste's pressure of one run use."""
    alpha0: float
    alpha1: float
    yield_alpha: float
    viscosity_pa_s: float
    pressure_share: float
    wall_yield_share: float = 1.0
    wall_cohesion_share: float = 1.0
    wall_film_share: float = 1.0

    def to_dict(self) -> dict:
        return {"bond_alpha_0": self.alpha0, "bond_alpha_1": self.alpha1,
                "yield_alpha": self.yield_alpha,
                # None: no film viscosity, the zone B/C damping comes from the restitution
                "plastic_viscosity_pa_s": self.viscosity_pa_s or None,
                "pressure_share": self.pressure_share,
                "wall_yield_share": self.wall_yield_share,
                "wall_cohesion_share": self.wall_cohesion_share,
                "wall_film_share": self.wall_film_share}


def resolve_paste_coefficients(case) -> PasteCoefficients:
    """The case's values where it gives them, the law's defaults (above) where not. The
    yield coefficient only acts in two_phase_bingham; the paste's pressure is never on with
    the Hooke benchmark law or in the rheometer's piston-loaded box (it is on in the box
    loaded by gravity, ``test.loading = "gravity"``, whose sample is to carry its weight as
    a slump's deposit does)."""
    law = case.simulation.contact_law
    d = LAW_DEFAULTS[law]
    p = case.paste

    def given(value, default):
        return float(default if value is None else value)

    share = p.pressure_share
    if share is None:
        share = case.mix_result.paste_weight_share if d.pressure_from_mix else 0.0
    piston_cell = case.test.kind == "rheometer" and case.test.loading == "piston"
    if law == "hooke" or piston_cell:
        # the Hooke benchmark has no paste; the rheometer's piston loads the contacts, so it
        # measures the strength against the effective pressure (docs/model.md §6b)
        share = 0.0
    bingham = law == "two_phase_bingham"
    # only two_phase_bingham reads the shares; the other laws report 1 (nothing changed)
    slips = bingham and case.test.kind in WALL_SLIP_TESTS
    wall_default = 0.0 if slips else 1.0
    return PasteCoefficients(
        alpha0=given(p.bond_alpha_0, d.alpha0), alpha1=given(p.bond_alpha_1, d.alpha1),
        yield_alpha=given(p.yield_alpha, d.yield_alpha) if bingham else 0.0,
        viscosity_pa_s=given(p.plastic_viscosity_pa_s, d.viscosity_pa_s),
        pressure_share=float(share),
        wall_yield_share=given(p.wall_yield_share, wall_default) if bingham else 1.0,
        wall_cohesion_share=given(p.wall_cohesion_share, wall_default) if bingham else 1.0,
        wall_film_share=given(p.wall_film_share,
                              WALL_FILM_SHARE if slips else 1.0) if bingham else 1.0)


__all__ = ["LAW_DEFAULTS", "LawDefaults", "PasteCoefficients", "PLASTIC_VISCOSITY_PA_S",
           "resolve_paste_coefficients", "WALL_FILM_SHARE", "WALL_SLIP_TESTS"]
