"""``sccdem mix`` and ``sccdem check``: a mix's excess-paste characterization, and a case
file validated and printed resolved. Neither imports Numba."""
from pathlib import Path
from typing import Annotated, Optional

import typer

from ..case import Case, KEYS, parse_override
from ..mix import MixResult
from . import JsonOption, SetOption, app, format_value, load_case_or_exit, print_json
from . import print_table, user_errors

# ----------------------------------------------------------------------------- mix


def mix_rows(r: MixResult) -> list[tuple[str, str, str, str]]:
    """(quantity, symbol, value, unit) rows of the excess-paste characterization."""
    return [
        ("grading", "", r.grading, ""),
        ("aggregate volume fraction", "V_s", f"{100 * r.aggregate_fraction:.2f}", "%"),
        ("total paste volume fraction", "V_pt", f"{100 * r.total_paste_fraction:.2f}", "%"),
        ("packing density ρ_b/ρ_s", "ζ", f"{r.packing_density:.4f}", ""),
        ("void paste", "V_pv", f"{100 * r.void_paste_fraction:.2f}", "%"),
        ("excess paste", "V_pex", f"{100 * r.excess_paste_fraction:.2f}", "%"),
        ("paste-layer thickness", "δ_pex", f"{1e6 * r.paste_layer_thickness_m:.1f}", "µm"),
        ("grains per litre", "ΣN", f"{r.total_count_per_litre:.4g}", "1/L"),
        ("mean core diameter (by number)", "2R̄", f"{2e3 * r.mean_core_radius_m:.4f}", "mm"),
        (f"paste density ({r.paste_density_source})", "ρ_p",
         f"{r.paste_density_kg_m3 / 1e3:.4f}", "g/cm³"),
        ("mixture density", "ρ", f"{r.mixture_density_kg_m3:.1f}", "kg/m³"),
        ("element mass per core volume", "ρ_e", f"{r.element_density_kg_m3:.1f}", "kg/m³"),
        ("paste's share of the weight", "β", f"{r.paste_weight_share:.4f}", ""),
    ]


def print_mix(r: MixResult, title: str) -> None:
    """The mix table, and the per-class counts when there are few classes."""
    print_table(mix_rows(r), ("quantity", "symbol", "value", "unit"), title)
    n = len(r.class_diameters_m)
    if n <= 16:
        rows = [(f"{1e3 * d:.4g}", f"{100 * f:.2f}", f"{1e-3 * c:.5g}")
                for d, f, c in zip(r.class_diameters_m, r.class_volume_fractions,
                                   r.class_counts_per_m3)]
        print_table(rows, ("diameter (mm)", "volume (%)", "grains per litre"),
                    "size classes")
    else:
        typer.echo(f"{n} size classes (bins); --json lists each one.")


MIX_OPTIONS = {  # option → (case key, metavar, help)
    "aggregate_min_mm": ("mix.aggregate_min_diameter_mm", "MM", "smallest grain diameter"),
    "aggregate_max_mm": ("mix.aggregate_max_diameter_mm", "MM", "largest grain diameter"),
    "grading": ("mix.grading", "KIND", "volume-uniform, number-uniform or classes"),
    "specific_density": ("mix.specific_density_g_cm3", "G_CM3",
                         "specific density of the aggregate ρ_s"),
    "bulk_density": ("mix.bulk_density_g_cm3", "G_CM3", "bulk density of the aggregate ρ_b"),
    "aggregate_fraction": ("mix.aggregate_volume_fraction", "FRACTION",
                           "aggregate volume fraction V_s"),
    "paste_fraction": ("mix.paste_volume_fraction", "FRACTION",
                       "total paste volume fraction V_pt"),
    "paste_density": ("paste.density_g_cm3", "G_CM3",
                      "paste density ρ_p (instead of the recipe's)"),
}


def _opt(name: str):
    key, metavar, help_ = MIX_OPTIONS[name]
    # str, not float: the value goes through the case validation like --set, so a bad one
    # gets the same one-line message naming the key.
    return Annotated[Optional[str], typer.Option(
        metavar=metavar, show_default=False, help=f"{help_[:1].upper()}{help_[1:]} ({key}).")]


@app.command("mix")
@user_errors
def mix_command(
    case: Annotated[Optional[Path], typer.Argument(
        help="Case file; without one, the defaults (the paper's mix A) and the options.",
        show_default=False)] = None,
    aggregate_min_mm: _opt("aggregate_min_mm") = None,
    aggregate_max_mm: _opt("aggregate_max_mm") = None,
    grading: _opt("grading") = None,
    specific_density: _opt("specific_density") = None,
    bulk_density: _opt("bulk_density") = None,
    aggregate_fraction: _opt("aggregate_fraction") = None,
    paste_fraction: _opt("paste_fraction") = None,
    paste_density: _opt("paste_density") = None,
    set_: SetOption = [],
    json_: JsonOption = False,
):
    """Excess-paste characterization of a mix (packing, paste layer, grain counts).

    Packing density, void and excess paste, grain count per size class and per litre,
    paste-layer thickness, paste and mixture density. The options override the case file's
    keys (short for --set); a case file is needed only for a classes grading or a recipe.
    """
    options = {"aggregate_min_mm": aggregate_min_mm, "aggregate_max_mm": aggregate_max_mm,
               "grading": grading, "specific_density": specific_density,
               "bulk_density": bulk_density, "aggregate_fraction": aggregate_fraction,
               "paste_fraction": paste_fraction, "paste_density": paste_density}
    overrides = [f"{MIX_OPTIONS[name][0]}={value}" for name, value in options.items()
                 if value is not None] + list(set_)
    c = load_case_or_exit(case, overrides)
    if json_:
        print_json({"case": c.source, **c.mix_result.to_dict()})
    else:
        print_mix(c.mix_result, f"excess paste — {c.source}")


# ----------------------------------------------------------------------------- check


def _origins(c: Case) -> dict[str, str]:
    """section.key → 'command line' or 'file' for the keys the user gave."""
    out = {}
    for section, table in c.given.items():
        if isinstance(table, dict):
            for name in table:
                out[f"{section}.{name}"] = "file"
    for text in c.overrides:
        keys, _ = parse_override(text)
        out[".".join(keys[:2])] = "command line"
    return out


@app.command("check")
@user_errors
def check_command(
    case: Annotated[Path, typer.Argument(help="Case file to validate.", show_default=False)],
    set_: SetOption = [],
    json_: JsonOption = False,
):
    """Validate a case file and print the resolved case, derived quantities included."""
    c = load_case_or_exit(case, set_)
    resolved = c.resolved()
    if json_:
        print_json(resolved)
        return
    origins = _origins(c)
    for section in KEYS:
        rows = []
        for name, value in resolved[section].items():
            unit = KEYS[section][name][0].unit
            if name == "recipe":
                value = ", ".join(f"{n} {v['volume_fraction']:g} @ {v['density_g_cm3']:g}"
                                  for n, v in value.items())
                unit = "fraction @ g/cm³"
            key = KEYS[section][name][0]
            origin = origins.get(f"{section}.{name}")
            if origin is None:
                origin = "derived" if key.default is None and value is not None else "default"
            rows.append((name, value if isinstance(value, str) else format_value(value),
                         unit, origin))
        print_table(rows, ("key", "value", "unit", "from"), f"[{section}]")
    print_mix(c.mix_result, f"derived — {c.source}")
    typer.echo(f"{c.source}: valid")
