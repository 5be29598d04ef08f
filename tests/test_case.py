"""Case files (scc_dem.case): schema, parsing, overrides, collected validation, docs."""
import dataclasses
import json
import math
from pathlib import Path

import pytest

from scc_dem import case as C
from scc_dem.case import (SCHEMA, Case, case_from_dict, case_reference_markdown, load_case,
                          parse_override)
from scc_dem.errors import CaseError

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "cases" / "paper_mix_A.toml"


def problems_of(data=None, overrides=(), source="f.toml") -> list[str]:
    with pytest.raises(CaseError) as err:
        case_from_dict(data or {}, source=source, overrides=overrides)
    assert str(err.value) == "\n".join(err.value.problems)
    return err.value.problems


def one_problem(data=None, overrides=()) -> str:
    found = problems_of(data, overrides)
    assert len(found) == 1, found
    return found[0]


def write(tmp_path, text, name="c.toml") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


# ----------------------------------------------------------------------------- the schema


def test_docs_match_the_schema():
    committed = (ROOT / "docs" / "case-files.md").read_text(encoding="utf-8")
    assert committed == case_reference_markdown(), \
        "regenerate: python -m scc_dem.case > docs/case-files.md"


def test_spec_fields_are_the_schema_keys():
    for section, cls in C.SPEC_CLASSES.items():
        fields = [f.name for f in dataclasses.fields(cls)]
        assert fields == list(C.KEYS[section]), section


def test_each_scene_spec_has_kind_then_its_keys():
    from scc_dem.scenes import SCENES, scene
    for kind in SCENES:
        sc = scene(kind)
        fields = [f.name for f in dataclasses.fields(sc.spec)]
        assert fields == ["kind"] + [k.name for k in sc.keys], kind
        assert all(k.section == "test" and k.kinds == (kind,) for k in sc.keys), kind


UNIT_SUFFIX = {"1/s": "_per_s", "mm": "_mm", "g/cm³": "_g_cm3", "kg/m³": "_kg_m3", "Pa": "_pa", "Pa·s": "_pa_s",
               "s": "_s", "mm/s": "_mm_s", "deg": "_deg", "N/m": "_n_m", "m/s²": "_m_s2"}


def test_every_key_documented_and_unit_in_its_name():
    for k in SCHEMA:
        assert len(k.doc) > 10, k.dotted
        if k.unit:
            assert k.name.endswith(UNIT_SUFFIX[k.unit]), k.dotted
        if k.default is None:
            assert k.default_text, f"{k.dotted}: say what an absent value means"
        if k.section == "test" and k.name != "kind":
            assert k.kinds and set(k.kinds) <= set(C.TEST_KINDS), k.dotted
    for line in case_reference_markdown().splitlines():
        if line.startswith("| `"):
            assert line.count("|") == 7, line  # no stray '|' breaking a table row


def test_defaults_are_valid_and_typed():
    c = case_from_dict({})
    assert c.mix.aggregate_min_diameter_mm == 1.4 and c.mix.grading == "volume-uniform"
    assert c.paste.characteristic_stress_pa == 22.0
    assert [p.name for p in c.paste.recipe] == ["cement", "limestone", "water",
                                                "superplasticizer"]
    assert c.test.kind == "slump" and c.test.max_time_s == 10.0
    assert c.simulation.dimension == 2 and c.simulation.tangential_stiffness_ratio == 2 / 7
    assert c.output.fields == ("position", "velocity", "radius")
    assert c.output.name == "case" and c.path is None and c.source == "<options>"
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.mix.grading = "classes"


def test_paper_case_loads_and_resolves(tmp_path):
    c = load_case(PAPER)
    assert isinstance(c, Case) and c.path == PAPER and c.output.name == "paper_mix_A"
    assert c.given["paste"]["characteristic_stress_pa"] == 22
    r = c.resolved()
    for section in C.SECTIONS:
        assert section in r
    assert set(r["mix"]) == set(C.KEYS["mix"])
    assert r["test"]["kind"] == "slump" and "top_width_mm" not in r["test"]
    assert r["paste"]["recipe"]["cement"] == {"volume_fraction": 0.365, "density_g_cm3": 3.15}
    assert r["derived"]["paste_layer_thickness_um"] == pytest.approx(108.8, abs=0.05)
    json.dumps(r)  # provenance must serialise


def test_si_conversion():
    c = case_from_dict({})
    assert c.test.si("cone_height_mm") == pytest.approx(0.3)
    assert c.mix.si("specific_density_g_cm3") == pytest.approx(2560.0)
    assert c.paste.si("bridge_contact_angle_deg") == 0.0
    assert c.test.si("flow_ceased_speed_mm_s") == pytest.approx(2e-3)
    assert c.simulation.si("gravity_m_s2") == 9.81
    assert c.simulation.si("time_step_s") is None


def test_resolved_defaults():
    c = case_from_dict({"simulation": {"friction_paste": 0.4, "coarse_grain": 2}})
    assert c.simulation.friction_wall == 0.4
    assert c.simulation.out_of_plane_thickness_mm == pytest.approx(
        4 / 3 * 2 * c.mix_result.mean_core_radius_m * 1e3)
    assert case_from_dict({"simulation": {"dimension": 3}}).simulation \
        .out_of_plane_thickness_mm is None
    v = case_from_dict({"test": {"kind": "vfunnel"}})
    assert v.test.fill_height_mm == 600.0 and v.test.max_time_s == 30.0
    assert v.resolved()["test"]["max_time_s"] == 30.0


# ----------------------------------------------------------------------------- overrides


@pytest.mark.parametrize("text, keys, value", [
    ("mix.bulk_density_g_cm3=1.6", ("mix", "bulk_density_g_cm3"), 1.6),
    ("simulation.dimension=3", ("simulation", "dimension"), 3),
    ("output.plots=true", ("output", "plots"), True),
    ("mix.grading=number-uniform", ("mix", "grading"), "number-uniform"),
    ('output.name="a b"', ("output", "name"), "a b"),
    ("mix.class_diameters_mm=[1.4, 1.7]", ("mix", "class_diameters_mm"), [1.4, 1.7]),
    ("output.directory=1\nb = 2", ("output", "directory"), "1\nb = 2"),
    (" paste.recipe.cement.volume_fraction = 0.36", ("paste", "recipe", "cement",
                                                     "volume_fraction"), 0.36),
])
def test_parse_override(text, keys, value):
    assert parse_override(text) == (keys, value)


@pytest.mark.parametrize("text", ["mix", "mix=1", "=1", "mix..x=1", ".x=2"])
def test_malformed_override(text):
    with pytest.raises(CaseError, match="expected section.key=value"):
        parse_override(text)


def test_overrides_apply_in_order_over_the_file(tmp_path):
    p = write(tmp_path, "[paste]\ncharacteristic_stress_pa = 37\n")
    c = load_case(p, ["paste.characteristic_stress_pa=29", "paste.characteristic_stress_pa=11"])
    assert c.paste.characteristic_stress_pa == 11.0
    assert c.given["paste"]["characteristic_stress_pa"] == 11
    assert c.overrides == ("paste.characteristic_stress_pa=29",
                           "paste.characteristic_stress_pa=11")


def test_nested_override_edits_the_default_recipe():
    c = case_from_dict({}, overrides=["paste.recipe.cement.volume_fraction=0.357",
                                      "paste.recipe.superplasticizer.volume_fraction=0.016"])
    fr = {p.name: p.volume_fraction for p in c.paste.recipe}
    assert fr == {"cement": 0.357, "limestone": 0.214, "water": 0.413,
                  "superplasticizer": 0.016}


def test_override_problems_say_command_line():
    msg = one_problem(overrides=["mix.bulk_density_g_cm3=abc"])
    assert msg == "f.toml (command line): mix.bulk_density_g_cm3: expected a number, got 'abc'"
    msg = one_problem({"mix": {"grading": "number-uniform"}}, overrides=["mix.grading.x=1"])
    assert msg == "f.toml (command line): mix.grading: is not a table, cannot set mix.grading.x"


# ----------------------------------------------------------------------------- problems


def test_every_problem_collected_at_once():
    found = problems_of({
        "mix": {"aggregate_max_diameter": 1.7, "bulk_density_g_cm3": "x", "grading_bins": 2.5},
        "paste": {"characteristic_stress_pa": -1},
        "output": {"fields": ["position", "velocty"]},
        "simulaton": {},
    })
    assert found == [
        "f.toml: simulaton: unknown section (did you mean 'simulation'?)",
        "f.toml: mix.aggregate_max_diameter: unknown key (did you mean "
        "'aggregate_max_diameter_mm'?)",
        "f.toml: mix.bulk_density_g_cm3: expected a number, got 'x'",
        "f.toml: mix.grading_bins: expected an integer, got 2.5",
        "f.toml: paste.characteristic_stress_pa: -1 is out of range (expected ≥ 0)",
        "f.toml: output.fields[1]: 'velocty' is not a choice (expected one of 'position', "
        "'velocity', 'angular_velocity', 'radius', 'force'; did you mean 'velocity'?)",
    ]


def test_types():
    assert case_from_dict({"mix": {"bulk_density_g_cm3": 2}}).mix.bulk_density_g_cm3 == 2.0
    assert isinstance(case_from_dict({"mix": {"bulk_density_g_cm3": 2}}).mix
                      .bulk_density_g_cm3, float)
    assert one_problem({"mix": {"bulk_density_g_cm3": True}}).endswith(
        "mix.bulk_density_g_cm3: expected a number, got true")
    assert one_problem({"output": {"plots": 1}}).endswith("expected true or false, got 1")
    assert one_problem({"output": {"directory": 3}}).endswith("expected a string, got 3")
    assert one_problem({"output": {"snapshot_times_s": 1.0}}).endswith(
        "output.snapshot_times_s: expected a list of numbers, got 1.0")
    assert one_problem({"mix": {"specific_density_g_cm3": math.nan}}).endswith(
        "expected a finite number, got nan")
    assert one_problem({"mix": 3}) == "f.toml: mix: expected a table [mix], got 3"
    assert "expected a table of components" in one_problem({"paste": {"recipe": 1}})


def test_unknown_key_without_a_close_match():
    assert one_problem({"mix": {"zzz": 1}}) == "f.toml: mix.zzz: unknown key"


def test_key_of_another_test_kind():
    assert one_problem({"test": {"kind": "vfunnel", "lift_time_s": 2.0}}) == \
        "f.toml: test.lift_time_s: not a key of test kind 'vfunnel' (it belongs to: slump)"
    assert "belongs to: slump, vfunnel" in one_problem(
        {"test": {"kind": "settle", "max_time_s": 2.0}})
    assert "test.kind: 'cone' is not a choice" in one_problem({"test": {"kind": "cone"}})


@pytest.mark.parametrize("data, key, words", [
    ({"mix": {"paste_volume_fraction": 0.55}}, "mix.paste_volume_fraction",
     "= 1.05 (expected a sum of 1 ± 0.001)"),
    ({"mix": {"aggregate_volume_fraction": 0.55}}, "mix.aggregate_volume_fraction",
     "expected a sum of 1"),
    ({"mix": {"bulk_density_g_cm3": 2.6}}, "mix.bulk_density_g_cm3",
     "above the specific density"),
    ({"mix": {"paste_volume_fraction": 0.25, "air_volume_fraction": 0.25}},
     "mix.paste_volume_fraction", "no excess paste, the mixture cannot flow"),
    ({"mix": {"aggregate_min_diameter_mm": 1.7}}, "mix.aggregate_min_diameter_mm",
     "minimum 1.7 mm is not below the maximum 1.7 mm"),
    ({"mix": {"aggregate_max_diameter_mm": 1.2}}, "mix.aggregate_max_diameter_mm",
     "is not below the maximum 1.2 mm"),
    ({"mix": {"aggregate_min_diameter_mm": 0}}, "mix.aggregate_min_diameter_mm",
     "0 is out of range (expected > 0)"),
    ({"mix": {"specific_density_g_cm3": -2.56}}, "mix.specific_density_g_cm3",
     "(expected > 0)"),
    ({"paste": {"density_g_cm3": 0}}, "paste.density_g_cm3", "(expected > 0)"),
    ({"mix": {"grading": "classes", "class_diameters_mm": [1.4, 1.7],
              "class_volume_fractions": [0.5, 0.4]}}, "mix.class_volume_fractions",
     "fractions add up to 0.9"),
    ({"mix": {"grading": "classes", "class_diameters_mm": [1.4, 1.7],
              "class_volume_fractions": [1.0]}}, "mix.class_volume_fractions",
     "1 fractions for 2 diameters"),
    ({"mix": {"grading": "classes", "class_diameters_mm": [1.4, -1.7],
              "class_volume_fractions": [0.5, 0.5]}}, "mix.class_diameters_mm[1]",
     "-1.7 is out of range"),
    ({"mix": {"grading": "classes", "class_volume_fractions": [1.0]}},
     "mix.class_diameters_mm", "missing"),
    ({"mix": {"grading": "classes", "class_diameters_mm": [1.5],
              "class_volume_fractions": [1.0], "aggregate_max_diameter_mm": 1.7}},
     "mix.aggregate_max_diameter_mm", "not used with grading = \"classes\""),
    ({"mix": {"class_diameters_mm": [1.5]}}, "mix.class_diameters_mm",
     "only used with grading = \"classes\""),
    ({"paste": {"recipe": {"cement": {"volume_fraction": 1.0, "density_g_cm3": 0}}}},
     "paste.recipe.cement.density_g_cm3", "0 is out of range (expected > 0)"),
    ({"paste": {"recipe": {"cement": {"volume_fraction": 0.9, "density_g_cm3": 3.15}}}},
     "paste.recipe", "volume fractions add up to 0.9"),
    ({"paste": {"recipe": {"cement": {"volume_fraction": 1.0, "density": 3.15}}}},
     "paste.recipe.cement.density", "unknown key (did you mean 'density_g_cm3'?)"),
    ({"paste": {"recipe": {}}}, "paste.recipe", "no components"),
    ({"simulation": {"force_time_step": True}}, "simulation.force_time_step",
     "expected simulation.time_step_s"),
    ({"simulation": {"dimension": 1}}, "simulation.dimension", "expected one of 2, 3"),
    ({"test": {"kind": "vfunnel", "outlet_width_mm": 600}}, "test.outlet_width_mm",
     "not narrower"),
    ({"test": {"kind": "vfunnel", "fill_height_mm": 700}}, "test.fill_height_mm",
     "above the funnel"),
    ({"test": {"kind": "slump", "base_plate_size_mm": 150}}, "test.base_plate_size_mm",
     "does not fit"),
    ({"test": {"kind": "settle", "grain_diameter_mm": 1.65, "lattice_nx": 10,
               "lattice_ny": 10}}, "test.lattice_spacing_mm",
     "overlap"),
    ({"test": {"kind": "settle", "box_size_mm": 30}}, "test.box_size_mm", "too small"),
    ({"output": {"name": "a/b"}}, "output.name", "'a/b' is not allowed"),
])
def test_each_bad_input_names_its_key(data, key, words):
    msg = one_problem(data)
    assert msg.startswith(f"f.toml: {key}: "), msg
    assert words in msg, msg
    assert "\n" not in msg


def test_settle_defaults_are_the_peer_scene():
    t = case_from_dict({"test": {"kind": "settle"}}).test
    assert (t.lattice_nx, t.lattice_ny, t.lattice_nz) == (20, 20, 50)
    assert t.lattice_spacing_mm == 1.7 and t.grain_diameter_mm == 1.55
    assert t.box_size_mm == pytest.approx(20 * 1.7) and t.steps == 20000


# ----------------------------------------------------------------------------- files


def test_malformed_toml_gives_line_and_column(tmp_path):
    p = write(tmp_path, "[mix]\nbulk_density_g_cm3 = 1.69 2\n")
    with pytest.raises(CaseError) as err:
        load_case(p)
    assert err.value.problems == [f"{p}: line 2, column 27: malformed TOML: expected newline "
                                  "or end of document after a statement"]
    p = write(tmp_path, 'x = "abc', "end.toml")
    with pytest.raises(CaseError, match=r"end.toml: line 1, column 9: malformed TOML"):
        load_case(p)


def test_unreadable_files(tmp_path):
    with pytest.raises(CaseError, match="no such file"):
        load_case(tmp_path / "missing.toml")
    with pytest.raises(CaseError, match="it is a directory"):
        load_case(tmp_path)
    p = tmp_path / "bin.toml"
    p.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(CaseError, match="not a text file"):
        load_case(p)


def test_file_problems_name_the_file(tmp_path):
    p = write(tmp_path, "[mix]\nbulk_density_g_cm3 = 3.0\n")
    with pytest.raises(CaseError) as err:
        load_case(p)
    assert err.value.problems[0].startswith(f"{p}: mix.bulk_density_g_cm3: 3 is above")
