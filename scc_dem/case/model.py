"""A validated case: the typed sections, the case as given, the mix computed from it."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .. import mix as mixcalc
from ..mix import MixResult
from .catalog import SECTIONS
from .schema import Spec
from .sections import MixSpec, OutputSpec, PasteSpec, SimulationSpec


@dataclass(frozen=True)
class Case:
    """A validated case. ``given``: the case as the user gave it (file plus --set);
    ``mix_result``: the excess-paste characterization of ``mix`` with ``paste``."""

    path: Path | None
    given: dict
    mix: MixSpec
    paste: PasteSpec
    test: Spec          # the kind's spec (scenes/<kind>/keys.py), ``test.kind`` first
    simulation: SimulationSpec
    output: OutputSpec
    overrides: tuple[str, ...] = ()
    source: str = "<options>"
    mix_result: MixResult | None = dataclasses.field(default=None, repr=False)
    initial: Spec | None = None     # [initial]: the starting packing (None in old callers)

    def __post_init__(self):
        if self.mix_result is None:
            object.__setattr__(self, "mix_result", mixcalc.characterize(self.mix, self.paste))

    def resolved(self) -> dict:
        """Every key with its effective value, plus ``derived`` (the mix computation):
        the provenance a run records."""
        out: dict[str, Any] = {"case": self.source, "overrides": list(self.overrides)}
        for name in SECTIONS:
            spec = getattr(self, name)
            if spec is not None:
                out[name] = spec.as_dict()
        # the keys left to the contact law's defaults get the values the run will use
        from ..paste.coefficients import resolve_paste_coefficients
        for key, value in resolve_paste_coefficients(self).to_dict().items():
            if out["paste"].get(key) is None:
                out["paste"][key] = value
        out["derived"] = self.mix_result.to_dict()
        return out

