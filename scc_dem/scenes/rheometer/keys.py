"""The virtual rheometer's [test] keys: the shear box (in mean element diameters, so the
cell scales with coarse graining), the confining stresses, the shear rates and the travel
per stage; the spec they become and the check across them."""
from __future__ import annotations

from ...case.schema import NON_NEGATIVE, OPEN_FRACTION, POSITIVE, Check, Checker, Key, kind_keys, test_spec

KIND = "rheometer"
AT_LEAST_EIGHT = Check("≥ 8", lambda v: v >= 8)

KEYS = kind_keys(
    KIND,
    Key("test", "loading", "str", "piston", "",
        "what loads the sample: 'piston', a servo-controlled piston at each of "
        "normal_stresses_pa, without gravity and without the paste's pressure (the contacts "
        "carry the stress); 'gravity', the sample's own weight with the paste's pressure on, "
        "no piston, the shear plane shear_plane_depth_diameters below the settled surface "
        "(normal_stresses_pa is not used: the layer above sets the stress, as in a slump's "
        "deposit)", choices=("piston", "gravity")),
    Key("test", "shear_plane_depth_diameters", "float", 3.0, "",
        "loading = 'gravity': depth of the shear plane below the settled surface, in mean "
        "outer element diameters (a slump deposit is 2–3 thick)", POSITIVE),
    Key("test", "box_width_diameters", "float", 20.0, "",
        "inner width of the shear box (3D: diameter of the ring), in mean outer element "
        "diameters 2(R̄ + δ)", AT_LEAST_EIGHT),
    Key("test", "sample_height_diameters", "float", 16.0, "",
        "height of the consolidated sample, in mean outer element diameters; the box splits "
        "at its middle", AT_LEAST_EIGHT),
    Key("test", "normal_stresses_pa", "list[float]", (250.0, 1000.0), "Pa",
        "confining (normal) stresses the piston holds, in this order; two or more tell a "
        "yield-stress fluid (strength independent of pressure) from a frictional material",
        POSITIVE),
    Key("test", "shear_rates_per_s", "list[float]", (1.0, 3.0), "1/s",
        "nominal shear rates γ̇ = V/H (box speed over sample height) of the flow curve",
        POSITIVE),
    Key("test", "shear_travel_diameters", "float", 4.0, "",
        "how far the upper box travels at each rate, in mean outer diameters (alternate "
        "stages run back and forth, so the halves never part by more than this)", POSITIVE),
    Key("test", "preshear_travel_diameters", "float", 0.0, "",
        "a pre-shear at the highest rate over this travel (mean outer diameters) before the "
        "flow curve at each normal stress, as rheometry pre-shears a sample: the first stage "
        "of a fresh sample measures its peak, the flow curve its flowing strength; recorded "
        "in flow_curve with preshear = true, left out of the fits (0: none)", NON_NEGATIVE),
    Key("test", "measure_fraction", "float", 0.5, "",
        "the last fraction of each stage's travel over which the stresses are averaged",
        OPEN_FRACTION),
    Key("test", "consolidation_time_s", "float", 1.0, "s",
        "longest time the piston gets to bring the sample to each normal stress (it stops "
        "sooner once the stress has held within 5 % for 0.05 s)", POSITIVE),
    Key("test", "settle_time_s", "float", 0.05, "s",
        "rest after each consolidation, at the normal stress, before the box moves",
        NON_NEGATIVE),
)


RheometerTest = test_spec(
    "RheometerTest", KEYS,
    "[test] of kind 'rheometer': a direct shear box under a servo-controlled piston, or "
    "loaded by gravity.", __name__)


def check(t: dict, c: Checker) -> None:
    """At least one stress and one rate; the travel must stay well inside the box; under
    gravity loading at least two diameters of sample below the shear plane."""
    if c.ok("test.loading", "test.shear_plane_depth_diameters", "test.sample_height_diameters") \
            and t["loading"] == "gravity" \
            and t["shear_plane_depth_diameters"] > t["sample_height_diameters"] - 2.0:
        c.problem("test.shear_plane_depth_diameters",
                  f"{t['shear_plane_depth_diameters']:g} leaves less than two diameters of "
                  f"sample below the shear plane (expected at most sample_height_diameters − 2 "
                  f"= {t['sample_height_diameters'] - 2.0:g})")
    for name in ("normal_stresses_pa", "shear_rates_per_s"):
        if c.ok(f"test.{name}") and not t[name]:
            c.problem(f"test.{name}", "is empty (expected at least one value)")
    for name in ("shear_travel_diameters", "preshear_travel_diameters"):
        if c.ok(f"test.{name}", "test.box_width_diameters") \
                and t[name] > 0.3 * t["box_width_diameters"]:
            c.problem(f"test.{name}",
                      f"{t[name]:g} opens the box too far (expected at most "
                      f"0.3 × box_width_diameters = {0.3 * t['box_width_diameters']:g})")
