"""Fuzzing the command line (hypothesis): random and mutated case files and --set values at
`sccdem check`, and with a short maximum time at `sccdem run`. Whatever comes in, the answer
is exit 0 or a message with exit 2 (3 for a run stopped by a stability guard) — never a
traceback, never a hang. The counts of what was tried and found are printed with -s and
kept in FUZZ_LOG for the closing note."""
from __future__ import annotations

import collections
import random
import signal
from pathlib import Path

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings, strategies as st  # noqa: E402
from typer.testing import CliRunner  # noqa: E402

from scc_dem.case.catalog import keys_by_section  # noqa: E402
from scc_dem.cli import app  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CASES = sorted((ROOT / "cases").glob("*.toml"))
runner = CliRunner(env={"COLUMNS": "200"})
#: outcome counts per test: "exit 0", "exit 2: <key or first words>", ...
FUZZ_LOG: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)
FAST = settings(max_examples=300, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])

ALL_KEYS = sorted(f"{s}.{k}" for s, keys in keys_by_section().items() for k in keys)
SECTIONS = sorted(keys_by_section())

scalars = st.one_of(
    st.integers(-10**6, 10**6), st.floats(allow_nan=True, allow_infinity=True),
    st.booleans(), st.text(min_size=1, max_size=12),
    st.sampled_from(["0", "-1", "1e308", "nan", "inf", "[1, 2]", "{a = 1}", '"x"', "true",
                     "[]", "1e-300", "slump", "vfunnel", "settle", "classes", "two_phase",
                     "hooke", '"a/b"', "[1.4, 1.7]", "[[1]]"]))


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return {float("inf"): "inf", float("-inf"): "-inf"}.get(v, "nan" if v != v else repr(v))
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str) and v[:1] in "[{\"" and v:
        return v
    return '"' + v.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def _outcome(res) -> str:
    """Classify a CliRunner result; fail on a traceback or an unexpected exit."""
    if res.exception is not None and not isinstance(res.exception, SystemExit):
        raise AssertionError(f"uncaught {type(res.exception).__name__}: {res.exception}\n"
                             f"{res.output}") from res.exception
    assert "Traceback" not in res.output, res.output
    assert res.exit_code in (0, 2, 3), (res.exit_code, res.output)
    if res.exit_code == 0:
        return "exit 0"
    line = (res.stderr.strip().splitlines() or ["(no message)"])[0]
    assert line.strip(), "an error without a message"
    # "FILE: section.key: what" -> the key, for the counts
    parts = line.split(": ")
    return f"exit {res.exit_code}: {parts[1] if len(parts) > 2 else parts[-1][:40]}"


@st.composite
def case_files(draw):
    """A random case file: known and unknown sections and keys with values of any type."""
    lines = []
    for section in draw(st.lists(st.one_of(st.sampled_from(SECTIONS), st.text("abcxyz", min_size=1, max_size=5)),
                                 max_size=4, unique=True)):
        lines.append(f"[{section}]")
        names = [k.split(".", 1)[1] for k in ALL_KEYS if k.startswith(section + ".")] or ["x"]
        for name in draw(st.lists(st.one_of(st.sampled_from(names), st.text("abc_", min_size=1, max_size=6)),
                                  max_size=5, unique=True)):
            lines.append(f"{name} = {_toml_value(draw(scalars))}")
    return "\n".join(lines) + "\n"


MUTATIONS = ("delete", "insert", "duplicate_line", "drop_line", "swap_value", "scale_number")


@st.composite
def mutated_cases(draw):
    """A real example case file, mutated a few times (characters, lines, values)."""
    path = draw(st.sampled_from(CASES))
    text = path.read_text()
    rnd = random.Random(draw(st.integers(0, 2**32 - 1)))
    for _ in range(draw(st.integers(1, 4))):
        kind = rnd.choice(MUTATIONS)
        lines = text.splitlines()
        if kind == "delete" and text:
            i = rnd.randrange(len(text))
            text = text[:i] + text[i + 1:]
        elif kind == "insert":
            i = rnd.randrange(len(text) + 1)
            text = text[:i] + rnd.choice("[]=\"'#.,-0123456789e\n ") + text[i:]
        elif kind == "duplicate_line" and lines:
            i = rnd.randrange(len(lines))
            lines.insert(i, lines[i])
            text = "\n".join(lines)
        elif kind == "drop_line" and lines:
            del lines[rnd.randrange(len(lines))]
            text = "\n".join(lines)
        elif kind in ("swap_value", "scale_number"):
            idx = [i for i, l in enumerate(lines) if "=" in l and not l.lstrip().startswith("#")]
            if idx:
                i = rnd.choice(idx)
                name, value = lines[i].split("=", 1)
                value = value.split("#")[0].strip()
                if kind == "scale_number":
                    try:
                        value = repr(float(value) * rnd.choice([-1, 0, 1e-6, 0.5, 2, 1e6]))
                    except ValueError:
                        value = '"?"'
                else:
                    value = _toml_value(draw(scalars))
                lines[i] = f"{name}= {value}"
                text = "\n".join(lines)
    return path.name, text


known_key = st.sampled_from(ALL_KEYS)
# nine keys of ten known (hypothesis does not weight one_of's branches evenly)
any_key = st.integers(0, 9).flatmap(lambda i: known_key if i else st.text("abc._", max_size=12))
sets = st.lists(st.tuples(any_key,
                          st.one_of(scalars.map(str), scalars.map(_toml_value))),
                max_size=3)


def _set_args(pairs) -> list[str]:
    out = []
    for key, value in pairs:
        out += ["--set", f"{key}={value}" if key else value]
    return out


@FAST
@given(text=case_files())
def test_random_case_files(tmp_path_factory, text):
    f = tmp_path_factory.mktemp("fz") / "case.toml"
    f.write_text(text)
    FUZZ_LOG["random files"][_outcome(runner.invoke(app, ["check", str(f), "--json"]))] += 1


@FAST
@given(case=mutated_cases(), pairs=sets)
def test_mutated_case_files_and_sets(tmp_path_factory, case, pairs):
    name, text = case
    f = tmp_path_factory.mktemp("fz") / name
    f.write_text(text)
    res = runner.invoke(app, ["check", str(f), *_set_args(pairs)])
    FUZZ_LOG["mutated files + --set"][_outcome(res)] += 1


@FAST
@given(case=st.sampled_from(CASES), pairs=sets)
def test_set_values_on_every_example_case(case, pairs):
    res = runner.invoke(app, ["check", str(case), "--json", *_set_args(pairs)])
    FUZZ_LOG["--set on examples"][_outcome(res)] += 1


#: keys a short fuzzed run may take (sizes kept small: the run must end in seconds)
RUN_KEYS = {
    "simulation.seed": st.integers(-5, 10**9).map(str),
    "simulation.time_step_safety": st.sampled_from(["0.05", "0.1", "0.5", "0.9", "1.5", "-1", "0"]),
    "simulation.restitution": st.sampled_from(["0", "0.01", "0.3", "0.99", "1", "2"]),
    "simulation.friction_core": st.sampled_from(["0", "0.7", "5", "-0.1"]),
    "simulation.rolling_friction": st.sampled_from(["0", "0.1", "3"]),
    "simulation.gravity_m_s2": st.sampled_from(["0", "9.81", "100", "-9.81"]),
    "paste.characteristic_stress_pa": st.sampled_from(["0", "11", "37", "1e4", "-1"]),
    "simulation.max_overlap_fraction": st.sampled_from(["0.01", "0.25", "0.9", "2"]),
    "output.fields": st.sampled_from(['["position"]', '["force", "angular_velocity"]', '[]',
                                      '["nope"]']),
    "output.frame_interval_s": st.sampled_from(["0", "0.01", "0.05", "100", "-1"]),
}


class _Hang(Exception):
    pass


def _alarm(signum, frame):
    raise _Hang("the run did not end within 120 s")


@settings(max_examples=24, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(kind=st.sampled_from(["slump", "settle"]),
       chosen=st.dictionaries(st.sampled_from(sorted(RUN_KEYS)), st.just(None), max_size=3),
       data=st.data())
def test_short_runs_with_fuzzed_sets(tmp_path_factory, kind, chosen, data):
    out = tmp_path_factory.mktemp("run")
    if kind == "slump":
        base = ["run", "cases/slump_small.toml", "--set", "test.fill_settle_time_s=0.02",
                "--set", "test.lift_time_s=0.02", "--set", "test.max_time_s=0.03",
                "--set", "output.frame_interval_s=0.01"]
    else:
        base = ["run", "cases/bench_settle.toml"] + [a for k in "xyz" for a in
                                                      ("--set", f"test.lattice_n{k}=3")] \
               + ["--set", "test.steps=200"]
    extra = []
    for key in chosen:
        extra += ["--set", f"{key}={data.draw(RUN_KEYS[key], label=key)}"]
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(120)
    try:
        res = runner.invoke(app, [*base, "--quiet", "--set", f"output.directory={out}", *extra])
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    if isinstance(res.exception, _Hang):
        raise AssertionError(f"hang: {extra}")
    FUZZ_LOG[f"short {kind} runs"][_outcome(res)] += 1


def teardown_module(module):
    for test, counts in FUZZ_LOG.items():
        total = sum(counts.values())
        print(f"\nfuzz {test}: {total} inputs")
        for what, n in counts.most_common():
            print(f"  {n:4d}  {what}")
