"""Checks across the keys of the core sections (sums of fractions, densities, the excess
paste, the grading's keys, the time step), and the derived defaults they resolve. Each
check sees the section's values and a ``schema.Checker``; a scene's [test] checks are in
its ``scenes/<kind>/keys.py``."""
from __future__ import annotations

from .. import mix as mixcalc
from .schema import Checker

SUM_TOLERANCE = 1e-3


def check_mix(m: dict, c: Checker) -> None:
    f = ("mix.aggregate_volume_fraction", "mix.paste_volume_fraction",
         "mix.air_volume_fraction")
    if c.ok(*f):
        total = m["aggregate_volume_fraction"] + m["paste_volume_fraction"] \
            + m["air_volume_fraction"]
        if abs(total - 1.0) > SUM_TOLERANCE:
            c.problem(c.pick(f[1], f[0], f[2]), f"aggregate {m['aggregate_volume_fraction']:g} + paste "
                                f"{m['paste_volume_fraction']:g} + air "
                                f"{m['air_volume_fraction']:g} = {total:.4g} "
                                f"(expected a sum of 1 ± {SUM_TOLERANCE:g})")
    dens = ("mix.specific_density_g_cm3", "mix.bulk_density_g_cm3")
    dens_ok = c.ok(*dens)
    if dens_ok and m["bulk_density_g_cm3"] > m["specific_density_g_cm3"]:
        dens_ok = False
        c.problem(dens[1], f"{m['bulk_density_g_cm3']:g} is above the specific density "
                              f"{m['specific_density_g_cm3']:g} (expected bulk ≤ specific "
                              "density: the packing density ζ = ρ_b/ρ_s cannot exceed 1)")
    if dens_ok and c.ok(*f):
        zeta = mixcalc.packing_density(m["bulk_density_g_cm3"], m["specific_density_g_cm3"])
        v_pv = mixcalc.void_paste_fraction(zeta, m["aggregate_volume_fraction"])
        if m["paste_volume_fraction"] - v_pv <= 0.0:
            c.problem("mix.paste_volume_fraction", mixcalc.no_excess_paste_message(
                m["paste_volume_fraction"], v_pv).split(": ", 1)[1])
    _check_grading(m, c)


def _check_grading(m: dict, c: Checker) -> None:
    classes = ("mix.class_diameters_mm", "mix.class_volume_fractions")
    if not c.ok("mix.grading"):
        return
    if m["grading"] == "classes":
        for d in ("mix.aggregate_min_diameter_mm", "mix.aggregate_max_diameter_mm"):
            if d in c.given:
                c.problem(d, "not used with grading = \"classes\" (expected "
                                "class_diameters_mm, or a range grading)")
        for d in classes:
            if m[d.split(".")[1]] is None and c.ok(d):
                c.problem(d, "missing (expected a list, needed with grading = \"classes\")")
        if not c.ok(*classes) or None in (m["class_diameters_mm"],
                                              m["class_volume_fractions"]):
            return
        nd, nf = len(m["class_diameters_mm"]), len(m["class_volume_fractions"])
        if nd == 0:
            c.problem(classes[0], "empty (expected at least one class)")
        elif nd != nf:
            c.problem(classes[1], f"{nf} fractions for {nd} diameters (expected one "
                                     "volume fraction per class diameter)")
        else:
            total = sum(m["class_volume_fractions"])
            if abs(total - 1.0) > SUM_TOLERANCE:
                c.problem(classes[1], f"fractions add up to {total:.4g} "
                                         f"(expected a sum of 1 ± {SUM_TOLERANCE:g})")
    else:
        for d in classes:
            if d in c.given:
                c.problem(d, f"only used with grading = \"classes\" (grading is "
                                f"'{m['grading']}')")
        r = ("mix.aggregate_min_diameter_mm", "mix.aggregate_max_diameter_mm")
        lo, hi = m["aggregate_min_diameter_mm"], m["aggregate_max_diameter_mm"]
        if c.ok(*r) and lo >= hi:
            c.problem(c.pick(r[1], r[0]),
                         f"minimum {lo:g} mm is not below the maximum {hi:g} mm (expected "
                         "min < max; a single size is grading = \"classes\")")


def check_paste(p: dict, c: Checker) -> None:
    recipe = p["recipe"]
    if c.ok("paste.recipe") and recipe:
        total = sum(part.volume_fraction for part in recipe)
        if abs(total - 1.0) > SUM_TOLERANCE:
            c.problem("paste.recipe", f"volume fractions add up to {total:.4g} "
                                         f"(expected a sum of 1 ± {SUM_TOLERANCE:g})")


def check_simulation(s: dict, c: Checker) -> None:
    if c.ok("simulation.neighbor_skin_fraction", "simulation.neighbor_skin_max_fraction") and \
            s["neighbor_skin_max_fraction"] < s["neighbor_skin_fraction"]:
        c.problem("simulation.neighbor_skin_max_fraction",
                  f"{s['neighbor_skin_max_fraction']:g} is below neighbor_skin_fraction "
                  f"({s['neighbor_skin_fraction']:g}) (expected at least that: the skin's "
                  f"largest width)")
    if s["force_time_step"] and s["time_step_s"] is None and \
            c.ok("simulation.time_step_s"):
        c.problem("simulation.force_time_step",
                     "true without a time step (expected simulation.time_step_s as well)")


def resolve_simulation(sim: dict, context: dict) -> None:
    """friction_wall defaults to friction_paste; a 2D disc is 4/3 of the mean core radius
    (scaled by coarse_grain) thick unless given."""
    if sim["friction_wall"] is None:
        sim["friction_wall"] = sim["friction_paste"]
    if sim["out_of_plane_thickness_mm"] is None and sim["dimension"] == 2:
        sim["out_of_plane_thickness_mm"] = (4.0 / 3.0 * sim["coarse_grain"]
                                            * context["mix_result"].mean_core_radius_m * 1e3)


def resolve_output(out: dict, context: dict) -> None:
    """The run's files are named after the case file unless output.name is given."""
    if out["name"] is None:
        path = context["path"]
        out["name"] = path.stem if path else "case"
