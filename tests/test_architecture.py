"""docs/architecture.md's toy scene, run as written: its code blocks become a package,
one registry line adds it, and the case loader, the runner and a checkpoint of its
operation treat it as any other scene."""
import re
from pathlib import Path

import pytest

from scc_dem import scenes
from scc_dem.case import case_from_dict
from scc_dem.errors import CaseError

DOC = Path(__file__).resolve().parents[1] / "docs" / "architecture.md"


@pytest.fixture
def collapse(tmp_path, monkeypatch):
    """The doc's ``scenes/collapse/*.py`` blocks written as the package ``toy_collapse``,
    registered as kind "collapse"."""
    pkg = tmp_path / "toy_collapse"
    pkg.mkdir()
    blocks = re.findall(r"```python\n# scenes/collapse/(\w+\.py)\n(.*?)```", DOC.read_text(),
                        re.S)
    assert {name for name, _ in blocks} == {"__init__.py", "keys.py", "geometry.py",
                                            "schedule.py", "scene.py"}
    for name, code in blocks:
        (pkg / name).write_text(code)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setitem(scenes.SCENES, "collapse", "toy_collapse")   # the one registry line
    return tmp_path


def test_the_toy_scene_validates_like_the_others(collapse):
    case = case_from_dict({"test": {"kind": "collapse", "column_width_mm": 50}})
    assert case.test.kind == "collapse" and case.test.si("column_width_mm") == pytest.approx(0.05)
    assert case.resolved()["test"] == {"kind": "collapse", "column_width_mm": 50.0,
                                       "column_height_mm": 60.0, "release_at_s": 0.2,
                                       "max_time_s": 0.6}
    with pytest.raises(CaseError) as err:
        case_from_dict({"test": {"kind": "collapse", "lift_time_s": 1.0}}, source="f.toml")
    assert err.value.problems == ["f.toml: test.lift_time_s: not a key of test kind "
                                  "'collapse' (it belongs to: slump)"]


def test_the_toy_scene_runs_and_its_operation_round_trips(collapse):
    from scc_dem.runner import run_case
    case = case_from_dict({"test": {"kind": "collapse"}, "simulation": {"coarse_grain": 4},
                           "output": {"directory": str(collapse / "runs"),
                                      "json_file": False}})
    res = run_case(case, quiet=True)
    assert res["kind"] == "collapse" and res["ended_by"] == "until"
    assert res["released_at_s"] == pytest.approx(0.2, abs=2 * res["time_step_s"])
    assert res["runout_mm"] > 60.0          # the column spread past its own width
    assert Path(res["output"]).is_file()
    from toy_collapse.schedule import Release
    done, fresh = Release(0.2), Release(0.2)
    done.released_at = 0.2
    fresh.load_state_dict(done.state_dict())
    assert fresh.state_dict() == {"released_at": 0.2}
