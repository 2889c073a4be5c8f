"""Statistics of success on the same episodes: Wilson intervals, paired differences, McNemar.

Every row of a results table runs the same episodes, so two rows are compared episode by episode:
the success difference gets Newcombe's score interval for paired proportions (his method 10,
Statistics in Medicine 1998) and the exact McNemar test (a two-sided binomial test on the
discordant episodes). Both are exact enough at n = 20..200, where a Wald interval is not.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

Z95 = 1.959963984540054


def wilson(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a proportion (as fractions); (nan, nan) when n == 0."""
    if n <= 0:
        return math.nan, math.nan
    p = successes / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, centre - half), min(1.0, centre + half)


def mcnemar_exact(b: int, c: int) -> float:
    """Two-sided exact McNemar p-value from the discordant counts ``b`` and ``c``."""
    n = b + c
    if n == 0:
        return 1.0
    k = min(b, c)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2.0**n
    return min(1.0, 2.0 * tail)


@dataclass(frozen=True)
class PairedDiff:
    """Success of row A minus row B on their common episodes."""

    n: int  # common episodes
    success_a: float
    success_b: float
    diff: float  # success_a - success_b (fraction)
    lo: float  # 95% interval of diff (Newcombe, method 10)
    hi: float
    a_only: int  # episodes A solved and B did not
    b_only: int
    p_mcnemar: float


def paired_difference(a: dict[str, float], b: dict[str, float]) -> PairedDiff:
    """Compare two {episode_id: success in {0, 1}} maps on their common episodes."""
    ids = sorted(set(a) & set(b))
    n = len(ids)
    if n == 0:
        nan = math.nan
        return PairedDiff(0, nan, nan, nan, nan, nan, 0, 0, nan)
    sa = [a[i] >= 0.5 for i in ids]
    sb = [b[i] >= 0.5 for i in ids]
    both = sum(x and y for x, y in zip(sa, sb, strict=True))
    a_only = sum(x and not y for x, y in zip(sa, sb, strict=True))
    b_only = sum(y and not x for x, y in zip(sa, sb, strict=True))
    neither = n - both - a_only - b_only
    p1, p2 = (both + a_only) / n, (both + b_only) / n
    l1, u1 = wilson(both + a_only, n)
    l2, u2 = wilson(both + b_only, n)
    den = (both + a_only) * (b_only + neither) * (both + b_only) * (a_only + neither)
    phi = (both * neither - a_only * b_only) / math.sqrt(den) if den > 0 else 0.0
    d = p1 - p2
    lo = d - math.sqrt(max(0.0, (p1 - l1) ** 2 - 2 * phi * (p1 - l1) * (u2 - p2) + (u2 - p2) ** 2))
    hi = d + math.sqrt(max(0.0, (u1 - p1) ** 2 - 2 * phi * (u1 - p1) * (p2 - l2) + (p2 - l2) ** 2))
    return PairedDiff(n, p1, p2, d, max(-1.0, lo), min(1.0, hi), a_only, b_only,
                      mcnemar_exact(a_only, b_only))

