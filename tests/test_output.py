"""The run file (HDF5), its XDMF description and the progress line."""

import io
import json
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET
from pathlib import Path

import h5py
import numpy as np
import pytest
from rich.console import Console

from scc_dem.errors import SccDemError
from scc_dem.output import FIELDS, RunWriter, field_shape, read_run, write_xdmf
from scc_dem.output.hdf5 import NOT_CLOSED, partial_path
from scc_dem.progress import RunProgress

CASE = {
    "name": "n3",
    "test": {"kind": "slump", "lift_time_s": 2.0},
    "paste": {"yield_stress_pa": 22, "note": None},
    "grading": [{"d_mm": 1.4, "fraction": 0.5}, {"d_mm": 1.7, "fraction": 0.5}],
    "sizes": [1, 2.5, 3],
    "tags": ["a", "b"],
}
RESOLVED = {"mix": {"delta_m": np.float64(1.05e-4), "n_elements": np.int64(500)}, "path": Path("cases/x.toml")}


def make_writer(path, dimension, fields, n=4, **kw):
    return RunWriter(path, dimension=dimension, n_particles=n, fields=fields, kind="slump",
                     case_given=CASE, case_resolved=RESOLVED, box_lo=[-0.5] * dimension,
                     box_hi=[0.5] * dimension, creator_version="0.1.0", author="tester", **kw)


def frame_arrays(n, dimension, seed):
    rng = np.random.default_rng(seed)
    return {name: rng.normal(size=field_shape(name, n, dimension)) for name in FIELDS}


@pytest.mark.parametrize("dimension,fields", [(2, ["position", "velocity", "radius"]),
                                              (3, ["position", "angular_velocity", "force"])])
def test_layout_shapes_steps_and_only_requested_fields(tmp_path, dimension, fields):
    path = tmp_path / "run.h5"
    n = 4
    frames = [frame_arrays(n, dimension, s) for s in range(3)]
    with make_writer(path, dimension, fields, n=n) as w:
        for i, arrays in enumerate(frames):
            assert w.write_frame(10 * i, 0.5 * i, arrays) == i
    with h5py.File(path, "r") as f:
        assert f.attrs["complete"] and f.attrs["kind"] == "slump" and f.attrs["dimension"] == dimension
        assert tuple(f["h5md"].attrs["version"]) == (1, 1)
        assert f["h5md"].attrs["sccdem_schema"] == 1
        assert f["h5md/creator"].attrs["name"] == "sccdem" and f["h5md/creator"].attrs["version"] == "0.1.0"
        assert f["h5md/author"].attrs["name"] == "tester"
        box = f["particles/all/box"]
        assert box.attrs["dimension"] == dimension
        assert [b.decode() if isinstance(b, bytes) else b for b in box.attrs["boundary"]] == ["none"] * dimension
        np.testing.assert_array_equal(box["edges"][()], [1.0] * dimension)
        np.testing.assert_array_equal(box["lo"][()], [-0.5] * dimension)
        groups = {k for k in f["particles/all"] if k != "box"}
        assert groups == set(fields)
        for name in fields:
            g = f[f"particles/all/{name}"]
            np.testing.assert_array_equal(g["step"][()], [0, 10, 20])
            np.testing.assert_array_equal(g["time"][()], [0.0, 0.5, 1.0])
            assert g["step"].dtype == np.int64 and g["time"].dtype == np.float64
            v = g["value"]
            shape = field_shape(name, n, dimension)
            assert v.shape == (3, *shape) and v.dtype == np.float64
            assert v.maxshape == (None, *shape) and v.chunks == (1, *shape)
            assert v.attrs["unit"] == FIELDS[name][0]
            for i, arrays in enumerate(frames):
                np.testing.assert_array_equal(v[i], arrays[name])
        # step/time are one dataset shared by hard links, as H5MD allows
        first, second = fields[0], fields[1]
        assert f[f"particles/all/{first}/step"].id == f[f"particles/all/{second}/step"].id


def test_field_shapes_per_dimension():
    assert field_shape("position", 5, 2) == (5, 2)
    assert field_shape("angular_velocity", 5, 2) == (5, 1)
    assert field_shape("angular_velocity", 5, 3) == (5, 3)
    assert field_shape("radius", 5, 3) == (5,)
    with pytest.raises(ValueError, match="known fields"):
        field_shape("pressure", 5, 3)


def test_frame_errors_write_nothing(tmp_path):
    with make_writer(tmp_path / "r.h5", 2, ["position", "velocity"]) as w:
        arrays = frame_arrays(4, 2, 0)
        del arrays["velocity"]
        with pytest.raises(ValueError, match="missing field"):
            w.write_frame(0, 0.0, arrays)
        bad = frame_arrays(4, 2, 0)
        bad["velocity"] = np.zeros((4, 3))
        with pytest.raises(ValueError, match="shape"):
            w.write_frame(0, 0.0, bad)
        assert w.frames_written == 0
    with h5py.File(tmp_path / "r.h5", "r") as f:
        assert f["particles/all/position/value"].shape[0] == 0
        assert f["particles/all/velocity/value"].shape[0] == 0


def test_2d_angular_velocity_as_flat_array(tmp_path):
    with make_writer(tmp_path / "r.h5", 2, ["angular_velocity"]) as w:
        w.write_frame(0, 0.0, {"angular_velocity": np.arange(4.0)})
    with h5py.File(tmp_path / "r.h5", "r") as f:
        np.testing.assert_array_equal(f["particles/all/angular_velocity/value"][0, :, 0], np.arange(4.0))


def test_constructor_rejects_bad_arguments(tmp_path):
    with pytest.raises(ValueError, match="known fields"):
        make_writer(tmp_path / "a.h5", 3, ["position", "stress"])
    with pytest.raises(ValueError, match="dimension"):
        make_writer(tmp_path / "b.h5", 1, ["position"])
    with pytest.raises(ValueError, match="clashes"):
        make_writer(tmp_path / "c.h5", 3, ["radius"], constants={"radius": np.ones(4)})


def test_parameters_round_trip_and_browsable(tmp_path):
    path = tmp_path / "r.h5"
    make_writer(path, 3, ["position"]).close()
    run = read_run(path)
    assert run["case_given"] == json.loads(json.dumps(CASE))
    assert run["case_resolved"] == {"mix": {"delta_m": 1.05e-4, "n_elements": 500}, "path": "cases/x.toml"}
    with h5py.File(path, "r") as f:
        given = f["parameters/case_given"]
        assert given["paste"].attrs["yield_stress_pa"] == 22
        assert "note" not in given["paste"].attrs  # None lives in the JSON only
        assert given["grading/1"].attrs["d_mm"] == 1.7
        np.testing.assert_array_equal(given.attrs["sizes"], [1, 2.5, 3])
        assert list(given.attrs["tags"]) == ["a", "b"]
        assert f["parameters/case_resolved/mix"].attrs["n_elements"] == 500


def test_results_and_observables_round_trip(tmp_path):
    path = tmp_path / "r.h5"
    with make_writer(path, 3, ["position"]) as w:
        for i in range(4):
            w.write_observables(i, 0.1 * i, {"kinetic_energy": 2.0 - i, "spread_diameter": 0.2 + 0.1 * i})
        w.write_observables(9, 0.9, {"profile": np.array([1.0, 2.0, 3.0])})
        w.write_observables(10, 1.0, {"profile": np.array([4.0, 5.0, 6.0]), "custom": 7.0}, units={"custom": "Pa"})
        with pytest.raises(ValueError, match="shape"):
            w.write_observables(11, 1.1, {"profile": np.array([1.0, 2.0])})
        w.write_results({"case": "n3", "t500_s": None, "spread_diameter_mm": 612.5, "blocked": False,
                         "steps": np.int64(1200), "nan_value": float("nan"), "extra": {"a": 1},
                         "profile_height_m": np.array([0.03, 0.02, 0.0])})
    run = read_run(path)
    obs = run["observables"]
    np.testing.assert_array_equal(obs["kinetic_energy"]["value"], [2.0, 1.0, 0.0, -1.0])
    np.testing.assert_allclose(obs["spread_diameter"]["time"], [0.0, 0.1, 0.2, 0.3])
    assert obs["profile"]["value"].shape == (2, 3)
    np.testing.assert_array_equal(obs["custom"]["step"], [10])
    res = run["results"]
    assert res["case"] == "n3" and res["t500_s"] is None and res["spread_diameter_mm"] == 612.5
    assert res["blocked"] is False and res["steps"] == 1200 and res["nan_value"] is None
    assert res["extra"] == {"a": 1}
    np.testing.assert_array_equal(res["profile_height_m"], [0.03, 0.02, 0.0])
    with h5py.File(path, "r") as f:
        assert f["observables/kinetic_energy/value"].attrs["unit"] == "J"
        assert f["observables/custom/value"].attrs["unit"] == "Pa"
        assert "unit" not in f["observables/profile/value"].attrs
        assert "t500_s" not in f["results"].attrs and f["results"].attrs["spread_diameter_mm"] == 612.5
        assert json.loads(f["results"].attrs["json"])["t500_s"] is None


def test_read_run_frames_constants_and_delta(tmp_path):
    path = tmp_path / "r.h5"
    frames = [frame_arrays(4, 2, s) for s in range(2)]
    with make_writer(path, 2, ["position", "velocity"], constants={"radius": np.full(4, 1e-3), "mass": np.ones(4)},
                     paste_layer_thickness=1e-4) as w:
        for i, a in enumerate(frames):
            w.write_frame(i, 0.25 * i, a)
    run = read_run(path)
    assert run["complete"] and run["kind"] == "slump" and run["dimension"] == 2 and run["n_particles"] == 4
    assert sorted(run["fields"]) == ["position", "velocity"]
    np.testing.assert_array_equal(run["frame_times"], [0.0, 0.25])
    np.testing.assert_array_equal(run["frame"](-1)["position"], frames[1]["position"])
    np.testing.assert_array_equal(run["constants"]["radius"], np.full(4, 1e-3))
    assert run["paste_layer_thickness"] == 1e-4
    with pytest.raises(IndexError):
        run["frame"](2)


def test_interrupted_run_stays_readable(tmp_path):
    """A process that dies without closing (os._exit skips every cleanup) leaves a file
    with its flushed frames and complete = False."""
    path = tmp_path / "crash.h5"
    script = textwrap.dedent(f"""
        import os, numpy as np
        from scc_dem.output import RunWriter
        w = RunWriter({str(path)!r}, dimension=3, n_particles=3, fields=["position", "velocity"], kind="vfunnel",
                      case_given={{}}, case_resolved={{}}, box_lo=[0, 0, 0], box_hi=[1, 1, 1], creator_version="0")
        for i in range(2):
            w.write_frame(i, 0.1 * i, {{"position": np.full((3, 3), i), "velocity": np.zeros((3, 3))}})
            w.write_observables(i, 0.1 * i, {{"mass_left": 5.0 - i}})
        os._exit(3)
    """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 3, proc.stderr
    assert not path.exists()                 # only a complete run gets the final name
    run = read_run(partial_path(path))
    assert run["complete"] is False and run["kind"] == "vfunnel"
    assert run["stopped"] == NOT_CLOSED
    assert len(run["frame_times"]) == 2
    np.testing.assert_array_equal(run["frame"](1)["position"], np.ones((3, 3)))
    np.testing.assert_array_equal(run["observables"]["mass_left"]["value"], [5.0, 4.0])


def test_exception_inside_context_marks_incomplete(tmp_path):
    path = tmp_path / "r.h5"
    with pytest.raises(RuntimeError):
        with make_writer(path, 2, ["position"]) as w:
            w.write_frame(0, 0.0, frame_arrays(4, 2, 0))
            raise RuntimeError("blew up")
    run = read_run(partial_path(path))
    assert run["complete"] is False and len(run["frame_times"]) == 1
    assert run["stopped"] == "error: RuntimeError: blew up"


def test_read_run_refuses_missing_and_foreign_files(tmp_path):
    with pytest.raises(SccDemError, match="no such"):
        read_run(tmp_path / "absent.h5")
    with h5py.File(tmp_path / "other.h5", "w") as f:
        f["x"] = 1
    with pytest.raises(SccDemError, match="not an sccdem"):
        read_run(tmp_path / "other.h5")
    (tmp_path / "text.h5").write_text("hello")
    with pytest.raises(SccDemError, match="not a readable"):
        read_run(tmp_path / "text.h5")


# ---------------------------------------------------------------------------- XDMF
def write_demo(tmp_path, dimension, fields, frames=3, n=5, **kw):
    path = tmp_path / f"demo{dimension}.h5"
    with make_writer(path, dimension, fields, n=n, **kw) as w:
        for i in range(frames):
            w.write_frame(i, 0.1 * i, frame_arrays(n, dimension, i))
    return path


def check_xdmf_references(xdmf_path):
    """Every HDF DataItem names an existing dataset of the stated dimensions; every
    hyperslab selects inside it and states the selected shape. Returns the tree."""
    tree = ET.parse(xdmf_path)
    items = list(tree.iter("DataItem"))
    assert items
    for item in items:
        if item.get("Format") != "HDF":
            continue
        fname, dpath = item.text.strip().split(":", 1)
        h5file = Path(xdmf_path).parent / fname
        with h5py.File(h5file, "r") as f:
            assert dpath in f, dpath
            assert tuple(int(s) for s in item.get("Dimensions").split()) == f[dpath].shape
    for slab in (i for i in items if i.get("ItemType") == "HyperSlab"):
        sel, data = list(slab)
        start, stride, count = (np.array(row.split(), dtype=int) for row in sel.text.strip().splitlines())
        full = np.array(data.get("Dimensions").split(), dtype=int)
        assert np.all(start + (count - 1) * stride < full)
        assert [int(s) for s in slab.get("Dimensions").split()] == [c for c in count if c != 1]
    return tree


@pytest.mark.parametrize("dimension", [2, 3])
def test_xdmf_describes_every_frame(tmp_path, dimension):
    fields = ["position", "velocity", "angular_velocity", "radius", "force"]
    h5 = write_demo(tmp_path, dimension, fields, constants={"mass": np.ones(5)})
    xdmf = write_xdmf(h5)
    assert xdmf == h5.with_suffix(".xdmf")
    tree = check_xdmf_references(xdmf)
    series = tree.find("Domain/Grid")
    assert series.get("CollectionType") == "Temporal"
    grids = series.findall("Grid")
    assert [float(g.find("Time").get("Value")) for g in grids] == pytest.approx([0.0, 0.1, 0.2])
    for g in grids:
        assert g.find("Topology").get("TopologyType") == "Polyvertex"
        assert g.find("Topology").get("NumberOfElements") == "5"
        assert g.find("Geometry").get("GeometryType") == ("XY" if dimension == 2 else "XYZ")
    names = {a.get("Name"): a.get("AttributeType") for a in grids[0].findall("Attribute")}
    if dimension == 2:
        assert names == {"velocity_x": "Scalar", "velocity_z": "Scalar", "force_x": "Scalar", "force_z": "Scalar",
                         "angular_velocity": "Scalar", "radius": "Scalar", "mass": "Scalar"}
    else:
        assert names == {"velocity": "Vector", "force": "Vector", "angular_velocity": "Vector",
                         "radius": "Scalar", "mass": "Scalar"}


def test_xdmf_in_another_folder_and_without_positions(tmp_path):
    h5 = write_demo(tmp_path, 3, ["position"])
    xdmf = write_xdmf(h5, tmp_path / "views" / "run.xdmf")
    ref = next(i.text.strip() for i in ET.parse(xdmf).iter("DataItem") if i.get("Format") == "HDF")
    assert ref.startswith("../demo3.h5:")
    check_xdmf_references(xdmf)
    with make_writer(tmp_path / "nopos.h5", 3, ["velocity"]) as w:
        w.write_frame(0, 0.0, frame_arrays(4, 3, 0))
    with pytest.raises(SccDemError, match="no position"):
        write_xdmf(tmp_path / "nopos.h5")


def test_xdmf_opens_in_vtk(tmp_path):
    """ParaView's XDMF reader is VTK's; runs only where VTK is installed."""
    xdmf_mod = pytest.importorskip("vtkmodules.vtkIOXdmf2")
    from vtkmodules.util.numpy_support import vtk_to_numpy

    h5 = write_demo(tmp_path, 2, ["position", "velocity"])
    reader = xdmf_mod.vtkXdmfReader()
    reader.SetFileName(str(write_xdmf(h5)))
    reader.UpdateTimeStep(0.2)
    out = reader.GetOutputDataObject(0)
    with h5py.File(h5, "r") as f:
        pos = f["particles/all/position/value"][2]
        vx = f["particles/all/velocity/value"][2, :, 0]
    np.testing.assert_allclose(vtk_to_numpy(out.GetPoints().GetData())[:, :2], pos)
    np.testing.assert_allclose(vtk_to_numpy(out.GetPointData().GetArray("velocity_x")), vx)


# ------------------------------------------------------------------------ progress
class FakeClock:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


def test_progress_estimates_from_simulated_time():
    clock = FakeClock()
    buf = io.StringIO()
    console = Console(file=buf, width=120, force_terminal=False)
    with RunProgress(2.0, "slump N1", console=console, clock=clock) as p:
        clock.now += 10.0
        p.update(0.5, 5000)
        assert p.steps_per_second == pytest.approx(500.0)
        assert p.time_left_s == pytest.approx(30.0)  # 1.5 s left at 0.05 s simulated per wall second
        p.log("cone lifted [not markup]")
    text = buf.getvalue()
    assert "slump N1" in text and "cone lifted [not markup]" in text and "2.000 s" in text


def test_quiet_progress_prints_nothing(capsys):
    buf = io.StringIO()
    with RunProgress(1.0, "quiet run", quiet=True, console=Console(file=buf)) as p:
        p.update(0.5, 10)
        p.log("should not appear")
    assert buf.getvalue() == ""
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err == ""


def test_default_console_is_stderr(capsys):
    with RunProgress(1.0, "to stderr") as p:
        p.log("a line")
    captured = capsys.readouterr()
    assert captured.out == ""
    assert "a line" in captured.err
