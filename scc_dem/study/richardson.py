"""Richardson extrapolation: Q(h) = Q* + C·h^p through three levels, the order p estimated
from them (no assumed order), evaluated at the target level."""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class Richardson:
    """Q(h) = limit_at_0 + coefficient·h^order through three levels; ``value`` is Q(target);
    ``weights`` (w1, w2): value = w1·Q(h1) + w2·Q(h2) at that order (h1 nearest the target),
    for propagating the seed scatter."""

    levels: tuple[float, float, float]
    order: float
    coefficient: float
    limit_at_0: float
    target: float
    value: float
    weights: tuple[float, float]


def _ratio(p: float, h1: float, h2: float, h3: float) -> float:
    return (h3**p - h2**p) / (h2**p - h1**p)


def richardson(levels: Sequence[float], values: Sequence[float], target: float = 0.0,
               order_range: tuple[float, float] = (0.05, 12.0)) -> Richardson | None:
    """Extrapolate ``values`` at three ``levels`` (any spacing, > 0, distinct) to ``target``
    with Q(h) = Q0 + C·h^p, the order p estimated from the three (the ratio of successive
    differences, solved by bisection within ``order_range``).

    Returns None when no such p exists: the differences change sign (not in the asymptotic
    range) or are zero, or the ratio asks for an order outside ``order_range``."""
    if len(levels) != 3 or len(values) != 3:
        raise ValueError("Richardson extrapolation needs exactly three levels")
    pairs = sorted(zip(levels, values), key=lambda lv: abs(lv[0] - target))
    (h1, q1), (h2, q2), (h3, q3) = pairs
    if not (min(h1, h2, h3) > 0 and len({h1, h2, h3}) == 3):
        return None
    if not all(math.isfinite(q) for q in (q1, q2, q3)):
        return None
    d12, d23 = q2 - q1, q3 - q2
    if d12 == 0.0 or d23 == 0.0 or (d12 > 0) != (d23 > 0):
        return None
    # order the levels by h for the ratio; nearest-to-target stays h1 for the weights
    (a, qa), (b, qb), (c, qc) = sorted(pairs)
    rho = (qc - qb) / (qb - qa)
    lo, hi = order_range
    g_lo, g_hi = _ratio(lo, a, b, c), _ratio(hi, a, b, c)   # g increases with p
    if not g_lo <= rho <= g_hi:
        return None
    for _ in range(200):
        mid = math.sqrt(lo * hi)
        if _ratio(mid, a, b, c) < rho:
            lo = mid
        else:
            hi = mid
        if hi / lo - 1.0 < 1e-13:
            break
    p = math.sqrt(lo * hi)
    coef = (q2 - q1) / (h2**p - h1**p)
    q0 = q1 - coef * h1**p
    w2 = (target**p - h1**p) / (h2**p - h1**p)
    return Richardson((h1, h2, h3), p, coef, q0, target, q0 + coef * target**p,
                      (1.0 - w2, w2))
