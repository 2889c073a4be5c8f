"""Paired statistics of success: Wilson interval, Newcombe's paired interval, exact McNemar."""

import math

import numpy as np
import pytest

from polo.metrics.paired import mcnemar_exact, paired_difference, wilson


def test_wilson_known_values():
    lo, hi = wilson(5, 10)
    assert lo == pytest.approx(0.2366, abs=1e-4) and hi == pytest.approx(0.7634, abs=1e-4)
    lo, hi = wilson(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-4)
    assert all(math.isnan(v) for v in wilson(0, 0))


def test_mcnemar_exact_is_the_binomial_tail():
    assert mcnemar_exact(7, 0) == pytest.approx(2 / 2**7)  # 0.0156
    assert mcnemar_exact(0, 0) == 1.0 and mcnemar_exact(3, 3) == 1.0
    # b=2, c=8: 2 * P(X <= 2), X ~ Bin(10, 0.5) = 2 * 56 / 1024
    assert mcnemar_exact(2, 8) == pytest.approx(112 / 1024)


def test_paired_difference_counts_and_symmetry():
    a = {"e1": 1, "e2": 1, "e3": 0, "e4": 0, "e5": 1, "x": 1}
    b = {"e1": 1, "e2": 0, "e3": 1, "e4": 0, "e5": 0}
    d = paired_difference(a, b)
    assert d.n == 5 and (d.a_only, d.b_only) == (2, 1)
    assert d.diff == pytest.approx(0.6 - 0.4) and d.lo < d.diff < d.hi
    r = paired_difference(b, a)
    assert r.diff == pytest.approx(-d.diff)
    assert (r.lo, r.hi) == pytest.approx((-d.hi, -d.lo))
    same = paired_difference(a, a)
    assert same.diff == 0 and same.lo <= 0 <= same.hi and same.p_mcnemar == 1.0


def test_paired_interval_covers_about_95_percent():
    rng = np.random.default_rng(0)
    n, trials, hits = 60, 1500, 0
    # correlated pairs: P(both)=0.3, P(A only)=0.2, P(B only)=0.1, P(neither)=0.4
    probs = [0.3, 0.2, 0.1, 0.4]
    true = (0.3 + 0.2) - (0.3 + 0.1)
    for _ in range(trials):
        cells = rng.choice(4, size=n, p=probs)
        a = {str(i): float(c in (0, 1)) for i, c in enumerate(cells)}
        b = {str(i): float(c in (0, 2)) for i, c in enumerate(cells)}
        d = paired_difference(a, b)
        hits += d.lo <= true <= d.hi
    assert 0.93 <= hits / trials <= 0.98, hits / trials


def test_old_new_table_pairs_each_row_on_common_episodes():
    from polo.metrics.ablation import old_new_markdown

    def rec(i, s):
        return {"episode_id": f"e{i}", "success": float(s), "spl": 0.5 * s, "path_length": 10.0,
                "explored_area": 20.0, "explored_curve": [0.0] * 400 if not s else [float(i)]}

    new = {"fbe": [rec(i, i < 8) for i in range(10)], "only_new": [rec(0, 1)]}
    old = {"fbe": [rec(i, i < 4) for i in range(12)]}
    md = old_new_markdown(new, old)
    lines = md.strip().splitlines()
    assert len(lines) == 3 and "only_new" not in md  # one row both hold
    row = lines[2].split(" | ")
    assert row[1] == "10" and row[2] == "80.0 / 40.0" and row[3].startswith("+40.0 [")
    assert ", 4 / 0, p 0.12" in row[3]
    assert row[4] == "2 / 6"  # stalled from the curves: 400 steps without gain
