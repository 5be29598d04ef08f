"""The case-file reference, docs/case-files.md, generated from the key tables
(``python -m scc_dem.case > docs/case-files.md``; a test checks the committed file)."""
from __future__ import annotations

from .catalog import CORE_SECTIONS, SECTIONS, kind_key, test_kinds, test_section
from .schema import Key
from .sections import DEFAULT_RECIPE, SECTION_DOCS

_DOC_INTRO = """\
# Case files

<!-- Generated from the key tables (scc_dem/case/sections.py, scc_dem/scenes/<kind>/keys.py)
by `python -m scc_dem.case > docs/case-files.md`; a test fails when this file and the code
differ. Edit the key tables. -->

A case is one TOML file with up to five sections: `[mix]`, `[paste]`, `[test]`,
`[simulation]`, `[output]`. Every key below has a default (or is optional), so an empty
file is a valid case: the paper's mix A with paste N3 in the 2D slump test. Units are part
of the key names (`_mm`, `_g_cm3`, `_pa`, `_s`); values are plain numbers. Integers are
accepted where a number is expected; `true`/`false` are not numbers.

```toml
[mix]
aggregate_min_diameter_mm = 1.4
aggregate_max_diameter_mm = 1.7
grading = "volume-uniform"

[paste]
characteristic_stress_pa = 22

[test]
kind = "slump"
```

`sccdem check CASE` validates a file and prints the resolved case (every key with its
effective value and where it came from) and the derived mix quantities. Every problem is
reported at once, one line each, as `FILE: section.key: what is wrong (expected …)`, and
the command exits with code 2:

```
cases/x.toml: mix.aggregate_max_diameter: unknown key (did you mean 'aggregate_max_diameter_mm'?)
cases/x.toml: paste.characteristic_stress_pa: expected a number, got 'abc'
cases/x.toml: test.lift_time_s: not a key of test kind 'vfunnel' (it belongs to: slump)
cases/x.toml: line 3, column 7: malformed TOML: expected newline or end of document after a \
statement
```

**Overrides.** `--set section.key=value` (repeatable) changes any key from the command
line, after the file is read and before it is validated; the value is read as a TOML value
(`0.36`, `true`, `[1.4, 1.7]`, `"text"`), and anything that is not TOML is taken as a
plain string (`--set mix.grading=number-uniform`). Nested keys work:
`--set paste.recipe.cement.volume_fraction=0.36`. Problems with a key set on the command line
(by `--set` or by an option such as `sccdem mix --bulk-density`) say `FILE (command line)`.

**Sums.** `V_s + V_pt + air`, the class volume fractions and the recipe volume fractions
must each add up to 1 within 0.001.
"""

_TYPE_DOC = {"float": "number", "int": "integer", "int|auto": 'integer or "auto"',
             "bool": "boolean", "str": "string",
             "list[float]": "list of numbers", "list[str]": "list of strings", "table": "table"}


def _toml_literal(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_literal(v) for v in value) + "]"
    if isinstance(value, float):
        return f"{value:.10g}" if value != round(value) or abs(value) >= 1e15 else f"{value:.1f}"
    return str(value)


def _doc_row(k: Key) -> str:
    default = k.default_text if k.default_text else f"`{_toml_literal(k.default)}`"
    allowed = k.check.expected if k.check else ""
    if k.choices:
        allowed = ", ".join(_toml_literal(c) for c in k.choices)
    if k.type == "list[float]" and allowed:
        allowed = f"each {allowed}"
    if k.type == "list[str]" and allowed:
        allowed = f"each of {allowed}"
    return (f"| `{k.name}` | {_TYPE_DOC[k.type]} | {default} | {k.unit or '—'} | "
            f"{allowed or '—'} | {k.doc} |")


_HEAD = "| key | type | default | unit | allowed | meaning |\n|---|---|---|---|---|---|"


def case_reference_markdown() -> str:
    """docs/case-files.md: the intro above and one table per section (for [test], one per
    registered kind), from the key tables."""
    out = [_DOC_INTRO]
    for section in SECTIONS:
        out.append(f"## [{section}]\n\n{SECTION_DOCS[section]}\n")
        if section == "test":
            out.append(_HEAD)
            out.append(_doc_row(kind_key()))
            for kind in test_kinds():
                out.append(f"\n### kind = \"{kind}\"\n\n{_HEAD}")
                out += [_doc_row(k) for k in test_section(kind).keys[1:]]
            out.append("")
            continue
        out.append(_HEAD)
        out += [_doc_row(k) for k in CORE_SECTIONS[section].keys]
        out.append("")
        if section == "paste":
            out.append(_recipe_doc())
    return "\n".join(out).rstrip() + "\n"


def _recipe_doc() -> str:
    rows = "\n".join(f"| {name} | {c['volume_fraction']:g} | {c['density_g_cm3']:g} |"
                     for name, c in DEFAULT_RECIPE.items())
    return f"""### [paste.recipe]

One entry per component, each a table with `volume_fraction` (volume per unit paste
volume, 0 … 1) and `density_g_cm3` (> 0, g/cm³); the fractions must add up to 1 ± 0.001.
The paste density is the volume-weighted mean Σ f_i ρ_i / Σ f_i, unless
`paste.density_g_cm3` is given. A `[paste.recipe]` in the file replaces the whole default
recipe; `--set paste.recipe.NAME.KEY=…` changes one entry of the effective recipe.

```toml
[paste.recipe]
cement = {{ volume_fraction = 0.365, density_g_cm3 = 3.15 }}
water = {{ volume_fraction = 0.413, density_g_cm3 = 1.00 }}
```

Default: the paper's Table 2. Its three proportions add up to 0.992; the 0.008 remainder is
taken as the superplasticizer, at an assumed density of 1.07 g/cm³ (typical of
polycarboxylate ether solutions). That gives ρ_p = 2.136 g/cm³ (PHYSICS.md quotes ≈ 2.13 from
the three main components alone).

| component | volume_fraction | density_g_cm3 |
|---|---|---|
{rows}
"""
