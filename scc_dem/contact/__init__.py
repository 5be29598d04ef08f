"""Contact laws: scalar force functions (formula in each docstring) chosen by name per run."""
from .params import LAWS, LAW_BINGHAM, LAW_HOOKE, LAW_TWO_PHASE, ContactParams, damping_ratio, hooke_params, rupture_distance, two_phase_params

__all__ = ["LAWS", "LAW_BINGHAM", "LAW_HOOKE", "LAW_TWO_PHASE", "ContactParams", "damping_ratio",
           "hooke_params", "two_phase_params", "rupture_distance", "law_id"]


def law_id(name: str) -> int:
    """Integer flag of a law name; an unknown name lists the known ones."""
    try:
        return LAWS[name]
    except KeyError:
        from ..errors import SccDemError
        raise SccDemError(f"unknown contact law '{name}' (known: {', '.join(sorted(LAWS))})") from None
