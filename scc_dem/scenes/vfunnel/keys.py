"""The V-funnel test's [test] keys (EN 12350-9): the funnel, the fill, the gate, the
end of the discharge; the spec they become, the check across them, the fill height's default."""
from __future__ import annotations

from ...case.consistency import check_frame_interval, check_opening
from ...case.schema import (NON_NEGATIVE, OPEN_FRACTION, POSITIVE, Checker, Key,
                             kind_keys, overfill_key, test_spec)

KIND = "vfunnel"

KEYS = kind_keys(
    KIND,
    Key("test", "top_width_mm", "float", 515.0, "mm",
        "V-funnel width at the top (EN 12350-9: 515 × 75 mm)", POSITIVE),
    Key("test", "outlet_width_mm", "float", 65.0, "mm",
        "width of the outlet (EN 12350-9: 65 × 75 mm), less than the top width", POSITIVE),
    Key("test", "taper_height_mm", "float", 450.0, "mm",
        "height of the tapering part (EN 12350-9: 450 mm)", POSITIVE),
    Key("test", "outlet_height_mm", "float", 150.0, "mm",
        "height of the straight outlet below the taper, down to the gate (EN 12350-9: 150 mm)",
        POSITIVE),
    Key("test", "depth_mm", "float", 75.0, "mm", "funnel depth (out of the plane in 2D)",
        POSITIVE),
    Key("test", "strike_off", "bool", True, "",
        "fill to the brim as EN 12350-9 does: pour test.overfill × the mix's count, let it come "
        "to rest with the gate shut, strike off at the fill height and scale the element masses to "
        "ρ·V (scenes/strike_off.py); the gate then opens at once. false: pour the mix's count "
        "and open the gate after rest_time_s"),
    overfill_key("2 in 2D, 1.4 in 3D"),
    Key("test", "fill_height_mm", "float", None, "mm",
        "fill height above the gate", POSITIVE,
        default_text="whole funnel (outlet + taper height)"),
    Key("test", "rest_time_s", "float", 1.0, "s",
        "rest after filling before the gate opens (settling under gravity)", NON_NEGATIVE),
    Key("test", "gate_opens", "bool", True, "",
        "false keeps the gate shut (a control run: nothing may leave)"),
    Key("test", "empty_mass_fraction", "float", 0.005, "",
        "the funnel counts as empty when less than this fraction of the mass is left above "
        "the gate (a few stray elements on the walls do not hold up the flow time)",
        OPEN_FRACTION),
    Key("test", "blocked_after_s", "float", 1.0, "s",
        "the discharge counts as stopped (blocked) when no mass leaves for this long while "
        "what is left has stopped (test.draining_speed_mm_s)", POSITIVE),
    Key("test", "draining_speed_mm_s", "float", 2.0, "mm/s",
        "what is left above the gate is still draining, not blocked, while it descends at "
        "least this fast (mass-weighted mean): a film of elements sliding down the walls "
        "leaves slowly but has not stopped (docs/vfunnel.md); 0 = judge by the mass alone",
        NON_NEGATIVE),
    Key("test", "max_time_s", "float", 30.0, "s",
        "stop the V-funnel run here; VF2 ends at 25 s, so 30 s still classifies", POSITIVE),
)


VFunnelTest = test_spec(
    "VFunnelTest", KEYS,
    "[test] of kind 'vfunnel'; ``fill_height_mm`` resolved (the whole funnel when not "
    "given).", __name__)


def check(t: dict, c: Checker) -> None:
    """The outlet is narrower than the top; the fill is not above the funnel."""
    if c.ok("test.outlet_width_mm", "test.top_width_mm") \
            and t["outlet_width_mm"] >= t["top_width_mm"]:
        c.problem("test.outlet_width_mm", "not narrower than the top (expected "
                                          "less than top_width_mm)")
    full = None
    if c.ok("test.fill_height_mm", "test.taper_height_mm", "test.outlet_height_mm"):
        full = t["taper_height_mm"] + t["outlet_height_mm"]
    if full is not None and t["fill_height_mm"] is not None and t["fill_height_mm"] > full:
        c.problem("test.fill_height_mm", f"{t['fill_height_mm']:g} is above the "
                                         f"funnel (expected ≤ {full:g} mm)")


def check_case(case, c: Checker) -> None:
    """Frames within the run; the outlet passes the grains, coarse-grained too."""
    t = case.test
    check_frame_interval(case, t.max_time_s if t.gate_opens else
                         t.rest_time_s + t.blocked_after_s, c)
    check_opening(case, t.outlet_width_mm * 1e-3, "the outlet", "test.outlet_width_mm", c)


def resolve(t: dict, context: dict) -> None:
    """No fill height: the whole funnel."""
    if t["fill_height_mm"] is None:
        t["fill_height_mm"] = t["taper_height_mm"] + t["outlet_height_mm"]
