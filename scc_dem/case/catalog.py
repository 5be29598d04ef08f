"""Where the case loader finds its keys: the sections in file order, and for [test] the
chosen kind's keys from the scene registry (``scenes.SCENES``). The loader knows sections
and the registry, never a particular scene.

``SCHEMA`` (every key) and ``KEYS`` (section → name → the keys of that name; a [test] name
may belong to several kinds) are built on first use, so that importing the case package
imports no scene.
"""
from __future__ import annotations

import dataclasses
from functools import cache

from .. import scenes
from .checks import check_mix, check_paste, check_simulation, resolve_output, resolve_simulation
from .schema import Key, Section
from .sections import (INITIAL_KEYS, MIX_KEYS, OUTPUT_KEYS, PASTE_KEYS, SECTION_DOCS,
                       SIMULATION_KEYS, TEST_KIND_KEY, InitialSpec, MixSpec, OutputSpec,
                       PasteSpec, SimulationSpec)

SECTIONS = ("mix", "paste", "test", "simulation", "output", "initial")

CORE_SECTIONS = {
    "mix": Section("mix", SECTION_DOCS["mix"], MIX_KEYS, MixSpec, check_mix),
    "paste": Section("paste", SECTION_DOCS["paste"], PASTE_KEYS, PasteSpec, check_paste),
    "simulation": Section("simulation", SECTION_DOCS["simulation"], SIMULATION_KEYS,
                          SimulationSpec, check_simulation, resolve_simulation),
    "output": Section("output", SECTION_DOCS["output"], OUTPUT_KEYS, OutputSpec,
                      resolve=resolve_output),
    "initial": Section("initial", SECTION_DOCS["initial"], INITIAL_KEYS, InitialSpec),
}


def test_kinds() -> tuple[str, ...]:
    """The registered scenes' kinds, in registry order."""
    return tuple(scenes.SCENES)


test_kinds.__test__ = False  # not a pytest test


def kind_key() -> Key:
    """``test.kind``, its choices the registered kinds."""
    return dataclasses.replace(TEST_KIND_KEY, choices=test_kinds())


def test_section(kind: str) -> Section:
    """[test] for one kind: ``kind`` and the scene's own keys, its spec, check and resolve."""
    return _test_section(kind, tuple(scenes.SCENES.items()))


@cache
def _test_section(kind: str, registry) -> Section:
    sc = scenes.scene(kind)
    return Section("test", SECTION_DOCS["test"], (kind_key(), *sc.keys), sc.spec, sc.check,
                   sc.resolve)


test_section.__test__ = False  # not a pytest test


def section(name: str, kind: str) -> Section:
    """The record of section ``name`` (for [test], of test kind ``kind``)."""
    return test_section(kind) if name == "test" else CORE_SECTIONS[name]


def all_keys() -> tuple[Key, ...]:
    """Every key: the core sections', ``test.kind``, each kind's [test] keys (registry
    order); the order of docs/case-files.md."""
    return _all_keys(tuple(scenes.SCENES.items()))


def keys_by_section() -> dict[str, dict[str, list[Key]]]:
    """section → key name → every Key of that name (several for a [test] name shared by
    kinds, e.g. ``max_time_s``)."""
    return _keys_by_section(tuple(scenes.SCENES.items()))


# cached per state of the registry (kind → package pairs), so a scene registered at run
# time (a test, a plug-in) is seen at once
@cache
def _all_keys(registry) -> tuple[Key, ...]:
    out: list[Key] = []
    for name in SECTIONS:
        if name == "test":
            out.append(kind_key())
            for kind, _ in registry:
                out += test_section(kind).keys[1:]
        else:
            out += CORE_SECTIONS[name].keys
    return tuple(out)


@cache
def _keys_by_section(registry) -> dict[str, dict[str, list[Key]]]:
    out: dict[str, dict[str, list[Key]]] = {s: {} for s in SECTIONS}
    for k in _all_keys(registry):
        out[k.section].setdefault(k.name, []).append(k)
    return out


def schema_key(section: str, name: str, kind: str | None = None) -> Key:
    """The schema entry of ``section.name`` (for [test], the one of ``kind``)."""
    entries = keys_by_section()[section][name]
    for k in entries:
        if not k.kinds or kind in k.kinds:
            return k
    return entries[0]
