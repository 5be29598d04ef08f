"""Validation: every key of a case checked for type, choice and range, then the checks
across keys of each section; every problem collected before one ``CaseError`` is raised,
each one line ``FILE: section.key: what is wrong (expected …)``."""
from __future__ import annotations

import difflib
import math

from .. import mix as mixcalc
from .. import scenes
from ..errors import CaseError
from .catalog import SECTIONS, keys_by_section, schema_key, section, test_kinds
from .consistency import check_initial
from .model import Case
from .schema import Checker, Key
from .sections import RECIPE_KEYS, TEST_KIND_KEY, PasteComponent

TYPE_WORDS = {"float": "a number", "int": "an integer", "int|auto": 'an integer or "auto"',
              "bool": "true or false",
              "str": "a string", "list[float]": "a list of numbers",
              "list[str]": "a list of strings", "table": "a table"}


def _show(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list):
        return "[" + ", ".join(_show(v) for v in value) + "]"
    return str(value)


def _close(name: str, candidates) -> str | None:
    close = difflib.get_close_matches(name, [str(c) for c in candidates], n=1, cutoff=0.6)
    return close[0] if close else None


def _suggest(name: str, candidates) -> str:
    close = _close(name, candidates)
    return f" (did you mean '{close}'?)" if close else ""


def _coerce_scalar(value, type_: str):
    """(ok, value) for one scalar of ``type_``; ints are numbers, bools are not."""
    if type_ == "float":
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return math.isfinite(value), float(value)
        return False, value
    if type_ == "int":
        return isinstance(value, int) and not isinstance(value, bool), value
    if type_ == "int|auto":
        return (value == "auto" if isinstance(value, str)
                else isinstance(value, int) and not isinstance(value, bool)), value
    if type_ == "bool":
        return isinstance(value, bool), value
    if type_ == "str":
        return isinstance(value, str), value
    raise AssertionError(type_)


class Builder(Checker):
    """Collects every problem of one case, then builds the specs or raises CaseError."""

    def __init__(self, source: str, path, from_set: set[str], problems: list[str]):
        self.source, self.path, self.from_set, self.problems = source, path, from_set, problems
        self.bad: set[str] = set()  # dotted keys with a problem: cross-checks skip them
        self.given: set[str] = set()

    def problem(self, dotted: str, what: str):
        sec_key = ".".join(dotted.split(".")[:2]).split("[")[0]
        where = f"{self.source} (command line)" if sec_key in self.from_set else self.source
        self.problems.append(f"{where}: {dotted}: {what}")
        self.bad.add(sec_key)

    def value(self, key: Key, raw, dotted: str | None = None):
        """Type-check and range-check ``raw`` for ``key``; problems recorded; value or None."""
        dotted = dotted or key.dotted
        if key.type.startswith("list["):
            if not isinstance(raw, list):
                self.problem(dotted, f"expected {TYPE_WORDS[key.type]}, got {_show(raw)}")
                return None
            items = []
            for i, item in enumerate(raw):
                v = self._scalar(key, item, f"{dotted}[{i}]", key.type[5:-1])
                items.append(v)
            return None if dotted in self.bad else tuple(items)
        return self._scalar(key, raw, dotted, key.type)

    def _scalar(self, key: Key, raw, dotted: str, type_: str):
        ok, v = _coerce_scalar(raw, type_)
        if not ok:
            finite = type_ == "float" and isinstance(raw, float)
            word = "a finite number" if finite else TYPE_WORDS[type_]
            self.problem(dotted, f"expected {word}, got {_show(raw)}")
            return None
        if key.choices and v not in key.choices:
            listed = ", ".join(_show(c) for c in key.choices)
            close = _close(v, key.choices) if isinstance(v, str) else None
            hint = f"; did you mean '{close}'?" if close else ""
            self.problem(dotted, f"{_show(raw)} is not a choice (expected one of {listed}{hint})")
            return None
        if key.check and not key.check.ok(v):
            what = "out of range" if type_ in ("float", "int", "int|auto") else "not allowed"
            self.problem(dotted, f"{_show(raw)} is {what} (expected {key.check.expected})")
            return None
        return v

    # -- sections

    def build(self, data: dict, overrides: tuple[str, ...]) -> Case:
        values: dict[str, dict] = {s: {} for s in SECTIONS}
        for name, table in data.items():
            if name not in SECTIONS:
                hint = _suggest(name, SECTIONS) or f" (expected one of {', '.join(SECTIONS)})"
                self.problem(name, f"unknown section{hint}")
            elif not isinstance(table, dict):
                self.problem(name, f"expected a table [{name}], got {_show(table)}")
        kind = self._test_kind(data)
        for name in SECTIONS:
            table = data.get(name, {})
            # a section that is not a table was reported; its keys take their defaults
            self._section(name, table if isinstance(table, dict) else {}, values[name], kind)
        # an unknown kind was reported; the default kind's checks still run
        kind = kind or TEST_KIND_KEY.default
        for name in SECTIONS:
            check = section(name, kind).check
            if check is not None:
                check(values[name], self)
        if self.problems:
            raise CaseError(self.problems)
        specs = {"mix": section("mix", kind).spec(**values["mix"]),
                 "paste": section("paste", kind).spec(**values["paste"])}
        context = {"path": self.path, "mix_result": mixcalc.characterize(specs["mix"],
                                                                           specs["paste"])}
        for name in ("test", "simulation", "output", "initial"):
            sec = section(name, kind)
            if sec.resolve is not None:
                sec.resolve(values[name], context)
            specs[name] = sec.spec(**values[name])
        case = Case(path=self.path, given=data, overrides=overrides, source=self.source,
                    mix_result=context["mix_result"], **specs)
        case_check = scenes.scene(kind).case_check   # across sections, on the built case
        if case_check is not None:
            case_check(case, self)
        check_initial(case, self)
        if self.problems:
            raise CaseError(self.problems)
        return case

    def _test_kind(self, data) -> str | None:
        table = data.get("test", {})
        raw = table.get("kind", TEST_KIND_KEY.default) if isinstance(table, dict) \
            else TEST_KIND_KEY.default
        ok = _coerce_scalar(raw, "str")[0] and raw in test_kinds()
        return raw if ok else None

    def _section(self, name: str, table: dict, out: dict, kind: str | None):
        known = keys_by_section()[name]
        for key_name, raw in table.items():
            dotted = f"{name}.{key_name}"
            if key_name not in known:
                self.problem(dotted, f"unknown key{_suggest(key_name, known)}")
                continue
            key = schema_key(name, key_name, kind)
            if name == "test" and key.kinds and kind is not None and kind not in key.kinds:
                owners = ", ".join(k for e in known[key_name] for k in e.kinds)
                self.problem(dotted, f"not a key of test kind '{kind}' (it belongs to: {owners})")
                continue
            self.given.add(dotted)
            if key.type == "table":
                out[key_name] = self._recipe(raw, dotted)
            else:
                out[key_name] = self.value(key, raw, dotted)
        for key in section(name, kind or TEST_KIND_KEY.default).keys:
            if key.name not in out:
                if key.type == "table":
                    out[key.name] = self._recipe(key.default, key.dotted)
                else:
                    out[key.name] = key.default

    def _recipe(self, raw, dotted: str):
        if not isinstance(raw, dict):
            self.problem(dotted, f"expected a table of components, got {_show(raw)}")
            return ()
        if not raw:
            self.problem(dotted, "no components (expected at least one "
                                 "{ volume_fraction = …, density_g_cm3 = … })")
        parts = []
        for name, comp in raw.items():
            where = f"{dotted}.{name}"
            if not isinstance(comp, dict):
                self.problem(where, "expected a table { volume_fraction = …, density_g_cm3 = … }, "
                                f"got {_show(comp)}")
                continue
            got, meant = {}, set()
            for k, v in comp.items():
                if k not in RECIPE_KEYS:
                    meant.add(_close(k, RECIPE_KEYS))
                    self.problem(f"{where}.{k}", f"unknown key{_suggest(k, RECIPE_KEYS)}")
                else:
                    got[k] = self.value(RECIPE_KEYS[k], v, f"{where}.{k}")
            for k, key in RECIPE_KEYS.items():
                if k not in comp and k not in meant:
                    self.problem(f"{where}.{k}", f"missing (expected a number "
                                                 f"{key.check.expected}: {key.doc})")
            if all(got.get(k) is not None for k in RECIPE_KEYS):
                parts.append(PasteComponent(name, got["volume_fraction"], got["density_g_cm3"]))
        return tuple(parts)

    # -- what the cross-key checks (schema.Checker) use

    def ok(self, *dotted: str) -> bool:
        return not any(d in self.bad for d in dotted)

    def pick(self, *dotted: str) -> str:
        """The key a cross-key problem names: the first set on the command line, else the
        first given in the file, else the first."""
        for pool in (self.from_set, self.given):
            for d in dotted:
                if d in pool:
                    return d
        return dotted[0]
