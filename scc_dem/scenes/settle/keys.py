"""The settle benchmark's [test] keys (the peers' scene): lattice, grains, box, steps;
the spec they become and the check across them."""
from __future__ import annotations

from ...case.schema import AT_LEAST_ONE, NON_NEGATIVE, POSITIVE, Checker, Key, kind_keys, test_spec

KIND = "settle"

KEYS = kind_keys(
    KIND,
    Key("test", "lattice_nx", "int", 20, "", "lattice sites along x (peer benchmark: 20)",
        AT_LEAST_ONE),
    Key("test", "lattice_ny", "int", 20, "", "lattice sites along y", AT_LEAST_ONE),
    Key("test", "lattice_nz", "int", 50, "", "lattice layers along z", AT_LEAST_ONE),
    Key("test", "lattice_spacing_mm", "float", 1.7, "mm",
        "lattice spacing a, at least grain diameter + 2·jitter so nothing starts overlapping",
        POSITIVE),
    Key("test", "grain_diameter_mm", "float", 1.55, "mm", "diameter of the monodisperse spheres",
        POSITIVE),
    Key("test", "grain_density_kg_m3", "float", 2560.0, "kg/m³", "grain density", POSITIVE),
    Key("test", "jitter_mm", "float", 0.05, "mm",
        "x, y jitter drawn uniformly from ±this at each site (without it the columns stack)",
        NON_NEGATIVE),
    Key("test", "jitter_seed", "int", 12345, "", "seed of numpy's default_rng for the jitter",
        NON_NEGATIVE),
    Key("test", "first_layer_height_mm", "float", 1.0, "mm",
        "height of the lowest layer's centres, above the grain radius", POSITIVE),
    Key("test", "box_size_mm", "float", 34.0, "mm",
        "side L of the square box (walls at 0 and L in x and y, floor at z = 0, no lid)",
        POSITIVE),
    Key("test", "steps", "int", 20000, "", "time steps of the timed run", AT_LEAST_ONE),
)


SettleTest = test_spec(
    "SettleTest", KEYS,
    "[test] of kind 'settle': the peer benchmark's lattice, grains, box and step count.", __name__)


def check(t: dict, c: Checker) -> None:
    """The lattice must not start overlapping, above the floor, inside the box."""
    if not c.ok(*(f"test.{n}" for n in ("lattice_spacing_mm", "grain_diameter_mm", "jitter_mm",
                                         "first_layer_height_mm", "box_size_mm", "lattice_nx",
                                         "lattice_ny"))):
        return
    a, d, j = t["lattice_spacing_mm"], t["grain_diameter_mm"], t["jitter_mm"]
    if d + 2 * j > a:
        c.problem("test.lattice_spacing_mm", f"{a:g} lets neighbours overlap "
                                             f"(expected ≥ grain diameter + 2·jitter"
                                             f" = {d + 2 * j:g} mm)")
    if t["first_layer_height_mm"] < d / 2:
        c.problem("test.first_layer_height_mm", "the lowest grains would cut the "
                                                f"floor (expected ≥ {d / 2:g} mm)")
    need = (max(t["lattice_nx"], t["lattice_ny"]) - 0.5) * a + d / 2 + j
    if t["box_size_mm"] < need:
        c.problem("test.box_size_mm", f"{t['box_size_mm']:g} is too small for the "
                                      f"lattice (expected ≥ {need:g} mm)")
