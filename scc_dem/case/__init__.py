"""Case files: TOML → typed, validated case objects; command-line overrides (``--set``).

- ``schema.py``: what a key, a check, a section spec are (the machinery);
- ``sections.py``: the keys and specs of [mix], [paste], [simulation], [output] and
  ``test.kind`` — **new keys of those sections go there**; a test kind's keys live in its
  scene package, ``scenes/<kind>/keys.py``;
- ``checks.py``: checks across the core sections' keys, and their derived defaults;
- ``catalog.py``: the sections in file order and, for [test], the scene registry's kinds;
- ``load.py``: reading the file, ``--set`` overrides; ``validate.py``: collecting every
  problem; ``model.py``: the ``Case``; ``docs.py``: docs/case-files.md
  (``python -m scc_dem.case > docs/case-files.md``).

Spec fields carry the key names, units included (``cone_height_mm``); ``spec.si(name)``
gives a value in SI units (m, kg/m³, rad, m/s).
"""
from __future__ import annotations

from .catalog import SECTIONS, schema_key, test_kinds
from .checks import SUM_TOLERANCE
from .docs import case_reference_markdown
from .load import case_from_dict, load_case, parse_override
from .model import Case
from .schema import TO_SI, Check, Key, Section, Spec, kind_keys
from .sections import (DEFAULT_RECIPE, RECIPE_KEYS, SECTION_DOCS, MixSpec, OutputSpec,
                       PasteComponent, PasteSpec, SimulationSpec)

#: The spec class of each core section ([test]'s is the kind's: ``scenes.scene(kind).spec``).
SPEC_CLASSES = {"mix": MixSpec, "paste": PasteSpec, "simulation": SimulationSpec,
                "output": OutputSpec}


def __getattr__(name: str):
    """``SCHEMA`` (every key), ``KEYS`` (section → name → keys) and ``TEST_KINDS``, built on
    first use from the sections and the scene registry (importing this package imports no
    scene)."""
    from . import catalog
    if name == "SCHEMA":
        return catalog.all_keys()
    if name == "KEYS":
        return catalog.keys_by_section()
    if name == "TEST_KINDS":
        return catalog.test_kinds()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
