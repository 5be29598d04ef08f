"""The schema machinery: what a case-file key is (``Key``), its allowed range (``Check``),
the typed object a section becomes (``Spec``) and the record of one section (``Section``).

The keys themselves live with what they configure: the core sections' in
``case/sections.py``, each test kind's in its scene package (``scenes/<kind>/keys.py``).
Parsing, validation, defaults, the resolved case and docs/case-files.md all come from
those tables.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Callable, ClassVar

#: Unit of a key → factor to SI (``Spec.si``); units not listed are SI already.
TO_SI = {"mm": 1e-3, "g/cm³": 1e3, "deg": math.pi / 180.0, "mm/s": 1e-3}


@dataclass(frozen=True)
class Check:
    """An allowed range: ``ok(value)`` and the text shown as ``(expected …)`` and in the docs."""

    expected: str
    ok: Callable[[Any], bool]


POSITIVE = Check("> 0", lambda v: v > 0)
NON_NEGATIVE = Check("≥ 0", lambda v: v >= 0)
FRACTION = Check("0 … 1", lambda v: 0 <= v <= 1)
OPEN_FRACTION = Check("> 0 and < 1", lambda v: 0 < v < 1)
UNIT_FRACTION = Check("> 0 and ≤ 1", lambda v: 0 < v <= 1)
AT_LEAST_ONE = Check("≥ 1", lambda v: v >= 1)
ANGLE = Check("0 … 90", lambda v: 0 <= v <= 90)
NAME = Check("a non-empty name without '/'", lambda v: bool(v) and "/" not in v and "\\" not in v)
NON_EMPTY = Check("a non-empty string", lambda v: bool(v))


@dataclass(frozen=True)
class Key:
    """One case-file key. ``default=None``: optional, or derived as ``default_text`` says."""

    section: str
    name: str
    type: str            # float, int, bool, str, list[float], list[str], table
    default: Any
    unit: str            # "" for dimensionless or not a quantity
    doc: str
    check: Check | None = None   # for lists: each element
    choices: tuple = ()
    kinds: tuple[str, ...] = ()  # [test] keys: the kinds they belong to
    default_text: str | None = None

    @property
    def dotted(self) -> str:
        return f"{self.section}.{self.name}"


def kind_keys(kind: str, *keys: Key) -> tuple[Key, ...]:
    """A scene's [test] keys, each marked as belonging to ``kind``."""
    return tuple(dataclasses.replace(k, section="test", kinds=(kind,)) for k in keys)


def overfill_key(default_text: str) -> Key:
    """``test.overfill``, a key of the scenes that fill to the brim (scenes/strike_off.py),
    with the scene's default as ``default_text``."""
    return Key("test", "overfill", "float", None, "",
               "how many times the mix's element count for the container's volume a "
               "brim-full fill pours (strike_off = true): enough that the settled fill stands "
               "above the brim (scenes/strike_off.py; the run stops with an error where it "
               "does not), more costs settling time",
               Check("> 1 and ≤ 4", lambda v: 1 < v <= 4), default_text=default_text)


class Spec:
    """Base of the typed, frozen object a section becomes: the field names are the keys
    (``spec_class`` makes one from a key table and sets ``KEYS``, name → Key)."""

    KEYS: ClassVar[dict[str, Key]] = {}

    def si(self, name: str):
        """The value of key ``name`` in SI units (mm → m, g/cm³ → kg/m³, deg → rad, …)."""
        value = getattr(self, name)
        key = self.KEYS.get(name)
        factor = TO_SI.get(key.unit, 1.0) if key is not None else 1.0
        if value is None or factor == 1.0:
            return value
        if isinstance(value, tuple):
            return tuple(v * factor for v in value)
        return value * factor

    def as_dict(self) -> dict:
        """Every key with its effective value (tuples as lists), in schema order."""
        out = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            out[f.name] = list(v) if isinstance(v, tuple) else v
        return out


def key_table(keys) -> dict[str, Key]:
    """name → Key of one section's (or one test kind's) keys, in order."""
    return {k.name: k for k in keys}


_FIELD_TYPES = {"float": float, "int": int, "int|auto": int | str, "bool": bool, "str": str,
                "list[float]": tuple[float, ...], "list[str]": tuple[str, ...], "table": tuple}


def spec_class(name: str, keys, doc: str, module: str, base: type = Spec,
               leading: tuple = ()) -> type:
    """The frozen dataclass a section (or a test kind's [test]) becomes: one field per key,
    in the table's order, after the ``leading`` (name, type) fields (``kind`` for [test]).
    The key table is the only list of the names, so a new key is one ``Key`` line.
    ``module``: the defining module's ``__name__`` (pickling finds the class there)."""
    fields = list(leading) + [(k.name, _FIELD_TYPES[k.type] | None if k.default is None
                               else _FIELD_TYPES[k.type]) for k in keys]
    cls = dataclasses.make_dataclass(name, fields, bases=(base,), frozen=True,
                                     namespace={"__doc__": doc})
    cls.__module__ = module
    cls.KEYS = key_table(keys)
    return cls


def test_spec(name: str, keys, doc: str, module: str) -> type:
    """``spec_class`` for one test kind's [test]: the field ``kind`` first, then its keys."""
    return spec_class(name, keys, doc, module, leading=(("kind", str),))


test_spec.__test__ = False  # not a pytest test


class Checker:
    """What a cross-key check sees of the validation: ``ok(*dotted)`` (no problem reported for
    these keys yet), ``pick(*dotted)`` (the key a problem should name), ``problem(dotted,
    what)``, and ``given`` (the dotted keys present in the file or set on the command line).
    Implemented by the validator (``case/validate.py``)."""

    given: set[str]

    def ok(self, *dotted: str) -> bool:  # pragma: no cover - interface
        raise NotImplementedError

    def pick(self, *dotted: str) -> str:  # pragma: no cover - interface
        raise NotImplementedError

    def problem(self, dotted: str, what: str) -> None:  # pragma: no cover - interface
        raise NotImplementedError


@dataclass(frozen=True)
class Section:
    """One section of a case file: its name, what it is for (docs), its keys, the spec class
    its values become, a cross-key ``check(values, checker)`` run after every key was read,
    and ``resolve(values, context)`` filling the derived defaults (``context``: ``path`` and
    ``mix_result``) before the spec is built."""

    name: str
    doc: str
    keys: tuple[Key, ...]
    spec: type
    check: Callable[[dict, Checker], None] | None = None
    resolve: Callable[[dict, dict], None] | None = None
