"""The coefficients a case gets when it names none (scc_dem/paste/coefficients.py,
docs/model.md §6c): the calibrated law's table, the paper's law's, what a case gives, and
where the paste's pressure is never on."""

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from scc_dem.case import load_case
from scc_dem.cli import app
from scc_dem.paste.coefficients import LAW_DEFAULTS, resolve_paste_coefficients

ROOT = Path(__file__).resolve().parents[1]
SMALL = ROOT / "cases" / "slump_small.toml"
RHEO = ROOT / "cases" / "rheometer_N3.toml"


def test_the_default_law_is_the_calibrated_one():
    case = load_case(SMALL)
    assert case.simulation.contact_law == "two_phase_bingham"
    co = resolve_paste_coefficients(case)
    d = LAW_DEFAULTS["two_phase_bingham"]
    assert (co.alpha0, co.alpha1, co.yield_alpha, co.viscosity_pa_s) == \
        (d.alpha0, d.alpha1, d.yield_alpha, d.viscosity_pa_s)
    # β from the mix: 1 − V_s(ρ_s − ρ_p)/ρ, 0.910 for mix A
    assert co.pressure_share == pytest.approx(case.mix_result.paste_weight_share)
    assert co.pressure_share == pytest.approx(0.910, abs=1e-3)


def test_the_papers_law_keeps_its_own_defaults():
    co = resolve_paste_coefficients(load_case(SMALL, ["simulation.contact_law=two_phase"]))
    assert (co.alpha0, co.alpha1, co.yield_alpha, co.viscosity_pa_s, co.pressure_share) == \
        (1.0, 1.0, 0.0, 0.0, 0.0)


def test_a_case_value_wins_and_the_pressure_is_off_where_it_must_be():
    co = resolve_paste_coefficients(load_case(SMALL, ["paste.bond_alpha_1=40",
                                                      "paste.pressure_share=0",
                                                      "paste.plastic_viscosity_pa_s=2"]))
    assert (co.alpha1, co.pressure_share, co.viscosity_pa_s) == (40.0, 0.0, 2.0)
    assert co.alpha0 == LAW_DEFAULTS["two_phase_bingham"].alpha0
    # the rheometer's piston loads the contacts; the Hooke benchmark has no paste
    assert resolve_paste_coefficients(load_case(RHEO)).pressure_share == 0.0
    hooke = load_case(SMALL, ["simulation.contact_law=hooke", "paste.pressure_share=0.5"])
    assert resolve_paste_coefficients(hooke).pressure_share == 0.0


def test_check_shows_the_values_a_run_will_use():
    res = CliRunner().invoke(app, ["check", str(SMALL), "--json"])
    assert res.exit_code == 0, res.output
    paste = json.loads(res.stdout)["paste"]
    d = LAW_DEFAULTS["two_phase_bingham"]
    assert paste["bond_alpha_0"] == d.alpha0 and paste["yield_alpha"] == d.yield_alpha
    assert paste["plastic_viscosity_pa_s"] == d.viscosity_pa_s
    assert 0.9 < paste["pressure_share"] < 0.92
    res = CliRunner().invoke(app, ["check", str(SMALL), "--json", "--set",
                                   "simulation.contact_law=two_phase"])
    paste = json.loads(res.stdout)["paste"]
    assert paste["bond_alpha_0"] == 1.0 and paste["plastic_viscosity_pa_s"] is None


VFUNNEL = ROOT / "cases" / "vfunnel_N1.toml"


def test_the_paste_slips_on_the_funnel_not_on_the_plate():
    """The walls' shares default by test: 0 in the V-funnel (the paste slides on the
    dampened steel as a plug), 1 on the slump's plate (sheared at its yield stress, as the
    Roussel–Coussot spread assumes); a case value wins; what the law gets is what is resolved."""
    from scc_dem.scenes.common import contact_parameters

    funnel = resolve_paste_coefficients(load_case(VFUNNEL))
    assert (funnel.wall_yield_share, funnel.wall_cohesion_share) == (0.0, 0.0)
    slump = resolve_paste_coefficients(load_case(SMALL))
    assert (slump.wall_yield_share, slump.wall_cohesion_share) == (1.0, 1.0)
    given = resolve_paste_coefficients(load_case(VFUNNEL, ["paste.wall_yield_share=0.5"]))
    assert (given.wall_yield_share, given.wall_cohesion_share) == (0.5, 0.0)
    # the paper's law has no yield to share: it reports 1 whatever the test
    paper = resolve_paste_coefficients(load_case(VFUNNEL, ["simulation.contact_law=two_phase"]))
    assert (paper.wall_yield_share, paper.wall_cohesion_share) == (1.0, 1.0)

    class _Elements:      # the few fields contact_parameters reads
        radius = np.full(3, 1e-3)
        outer_radius = np.full(3, 1.2e-3)
    _, params = contact_parameters(load_case(VFUNNEL), _Elements(), 0.5)
    assert (params.wall_yield_share, params.wall_cohesion_share) == (0.0, 0.0)
    _, params = contact_parameters(load_case(SMALL), _Elements(), 0.3)
    assert (params.wall_yield_share, params.wall_cohesion_share) == (1.0, 1.0)


def test_the_wall_film_share_defaults_to_the_funnels_slip_layer():
    """paste.wall_film_share (the slip layer's share of the film viscosity) defaults to
    WALL_FILM_SHARE where the paste slips on the walls (the V-funnel) and to 1 elsewhere,
    the case's value wins, it reaches the contact law, and the paper's law reports 1."""
    from scc_dem.paste.coefficients import WALL_FILM_SHARE
    from scc_dem.scenes.common import contact_parameters

    assert 0.0 < WALL_FILM_SHARE < 1.0
    assert resolve_paste_coefficients(load_case(VFUNNEL)).wall_film_share == WALL_FILM_SHARE
    assert resolve_paste_coefficients(load_case(SMALL)).wall_film_share == 1.0
    assert resolve_paste_coefficients(load_case(
        VFUNNEL, ["paste.wall_film_share=1"])).wall_film_share == 1.0
    given = load_case(VFUNNEL, ["paste.wall_film_share=0.35"])
    assert resolve_paste_coefficients(given).wall_film_share == 0.35
    assert resolve_paste_coefficients(load_case(
        VFUNNEL, ["paste.wall_film_share=0.35", "simulation.contact_law=two_phase"])).wall_film_share == 1.0

    class _Elements:
        radius = np.full(3, 1e-3)
        outer_radius = np.full(3, 1.2e-3)
    _, params = contact_parameters(given, _Elements(), 0.5)
    assert params.wall_film_share == 0.35
