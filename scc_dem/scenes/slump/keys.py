"""The slump test's [test] keys (EN 12350-8): the cone, the plate, the lift, the end of the
run; the spec they become and the check across them."""
from __future__ import annotations

from ...case.consistency import check_frame_interval, check_opening
from ...case.schema import (NON_NEGATIVE, POSITIVE, Checker, Key, kind_keys, overfill_key,
                             test_spec)

KIND = "slump"

KEYS = kind_keys(
    KIND,
    Key("test", "cone_bottom_diameter_mm", "float", 200.0, "mm",
        "Abrams cone bottom diameter D0 (EN 12350-8)", POSITIVE),
    Key("test", "cone_top_diameter_mm", "float", 100.0, "mm", "Abrams cone top diameter",
        POSITIVE),
    Key("test", "cone_height_mm", "float", 300.0, "mm", "cone height H0 (EN 12350-8)",
        POSITIVE),
    Key("test", "lift_time_s", "float", 2.0, "s",
        "time to lift the cone; EN 12350-8 asks for 1–3 s", POSITIVE),
    Key("test", "base_plate_size_mm", "float", 900.0, "mm",
        "side of the square base plate (EN 12350-8: at least 900 mm)", POSITIVE),
    Key("test", "strike_off", "bool", True, "",
        "fill to the brim as EN 12350-8 does: pour test.overfill × the mix's count, settle, "
        "strike off above the cone's top and scale the element masses to ρ·V (scenes/strike_off.py); "
        "false: pour the mix's count for the cone's volume and strike nothing off"),
    overfill_key("2"),
    Key("test", "fill_settle_time_s", "float", 0.5, "s",
        "settling under gravity with the cone in place after filling, before the lift",
        NON_NEGATIVE),
    Key("test", "flow_ceased_speed_mm_s", "float", 2.0, "mm/s",
        "flow has ceased when the mean element speed, from the kinetic energy, stays below "
        "this — or, once the cone is gone, the deposit's front radius, D/2 and height move slower "
        "than this —", POSITIVE),
    Key("test", "flow_ceased_hold_s", "float", 0.2, "s", "… for this long", NON_NEGATIVE),
    Key("test", "max_time_s", "float", 10.0, "s",
        "stop the slump run here if the flow has not ceased (ended_by = max_time)", POSITIVE),
)


SlumpTest = test_spec(
    "SlumpTest", KEYS,
    "[test] of kind 'slump': the Abrams cone, its lift and the end of the flow.", __name__)


def check(t: dict, c: Checker) -> None:
    """The cone must stand on the plate."""
    if c.ok("test.base_plate_size_mm", "test.cone_bottom_diameter_mm") \
            and t["base_plate_size_mm"] <= t["cone_bottom_diameter_mm"]:
        c.problem("test.base_plate_size_mm", "the cone does not fit on the plate "
                                             "(expected more than cone_bottom_diameter_mm)")


def check_case(case, c: Checker) -> None:
    """Frames within the run; the cone's top passes the grains, coarse-grained too."""
    t = case.test
    check_frame_interval(case, t.fill_settle_time_s + t.lift_time_s + t.max_time_s, c)
    check_opening(case, t.cone_top_diameter_mm * 1e-3, "the cone's top",
                  "test.cone_top_diameter_mm", c)
