"""The paper's claims checked on synthetic records: each verdict (holds / does not hold / not
separable / not testable) for each test (greater, highest, increasing); the claims, pairs and
Table II numbers of conf/table/paper.yaml; the authors' aggregates beside the paper's columns."""

import json
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from polo.errors import ConfigError
from polo.metrics.claims import check_claims, parse_claims, verdict
from polo.metrics.paired import paired_difference
from polo.metrics.report import to_markdown
from polo.metrics.table import build_table, paired_rows
from polo.results import append_jsonl
from polo.testing import make

ROOT = Path(__file__).resolve().parents[1]
PAPER = OmegaConf.to_container(OmegaConf.load(ROOT / "conf" / "table" / "paper.yaml"))
N = 40


def _write_row(sweep: Path, agent: str, beta, wins: int, detector: str = "detic_like"):
    """A row of N test episodes of which the first ``wins`` succeed (so rows share their
    successes: A with 30 vs B with 10 differs on 20 episodes, all A's)."""
    d = sweep / f"{agent}_b{beta}_{detector}"
    d.mkdir(parents=True)
    for i in range(N):
        s = float(i < wins)
        append_jsonl(d / "episodes.jsonl", {
            "episode_id": f"test_e{i:03d}", "split": "test", "agent": agent, "beta": beta,
            "uses_beta": beta is not None, "detector": detector, "success": s, "spl": 0.5 * s,
            "e_d": 2.0, "cp_d": 0.02, "explored_area": 20.0 + wins, "checked_area": 0.1 * wins,
            "path_length": 10.0, "steps": 3, "explored_curve": [1.0], "checked_curve": [0.1]})


def _sweep(tmp_path, rows) -> Path:
    s = tmp_path / "sweep"
    s.mkdir(parents=True, exist_ok=True)
    for row in rows:
        _write_row(s, *row)
    return s


def _claim(test, rows, **kw):
    return {"claims": [{"id": "X", "claim": "x", "test": test, "rows": rows, **kw}],
            "names": {"polonet": "POLoNet", "polo_r": "POLo-R", "fbe": "FBE"}}


A, B, C = {"agent": "polonet", "beta": 5.0}, {"agent": "polo_r", "beta": 5.0}, {"agent": "fbe"}


# -- the rule, on paired differences -------------------------------------------------------------
def _diff(a_wins, b_wins, n=N):
    return paired_difference({i: float(i < a_wins) for i in range(n)},
                             {i: float(i < b_wins) for i in range(n)})


def test_verdict_rule():
    up, down, tie = _diff(30, 10), _diff(10, 30), _diff(28, 30)
    assert up.p_mcnemar < 0.05 and down.p_mcnemar < 0.05 and tie.p_mcnemar > 0.05
    assert verdict([(up, True)], []) == "holds"
    assert verdict([(up, True), (down, True)], []) == "does not hold"
    assert verdict([(up, True), (tie, True)], []) == "not separable at n=40"
    assert verdict([(up, True), (_diff(3, 2, n=12), True)], []) == "not separable at n=12"
    # a missing row leaves the claim untestable unless a tested difference already refutes it
    assert verdict([(up, True), (None, True)], ["rows missing: FBE"]) == \
        "not testable: rows missing: FBE"
    assert verdict([(down, True), (None, True)], ["rows missing: FBE"]) == "does not hold"
    # a difference the claim does not need cannot make it hold, but can refute it
    assert verdict([(up, True), (tie, False)], []) == "holds"
    assert verdict([(up, True), (down, False)], []) == "does not hold"


# -- each test on records ------------------------------------------------------------------------
@pytest.mark.parametrize(("a_wins", "b_wins", "expected"), [
    (30, 10, "holds"), (10, 30, "does not hold"), (28, 30, "not separable at n=40"),
    (30, None, "not testable: rows missing: POLo-R β=5"),
])
def test_greater(tmp_path, a_wins, b_wins, expected):
    rows = [("polonet", 5.0, a_wins)] + ([("polo_r", 5.0, b_wins)] if b_wins is not None else [])
    [c] = check_claims(build_table(_sweep(tmp_path, rows)), _claim("greater", [A, B]))
    assert c["verdict"] == expected
    if b_wins is not None:
        [d] = c["comparisons"]
        assert (d["a"], d["b"], d["n"]) == ("POLoNet β=5", "POLo-R β=5", N)
        assert d["diff_pp"] == pytest.approx(100 * (a_wins - b_wins) / N)


@pytest.mark.parametrize(("wins", "expected"), [
    ({"polonet": 30, "polo_r": 10, "fbe": 5}, "holds"),
    ({"polonet": 30, "polo_r": 29, "fbe": 5}, "not separable at n=40"),
    ({"polonet": 20, "polo_r": 10, "fbe": 35}, "does not hold"),
    ({"polonet": 30, "polo_r": 10}, "not testable: rows missing: FBE"),
    ({"polonet": 10, "polo_r": 30}, "does not hold"),  # decided although FBE is missing
])
def test_highest(tmp_path, wins, expected):
    beta = {"polonet": 5.0, "polo_r": 5.0, "fbe": None}
    table = build_table(_sweep(tmp_path, [(a, beta[a], w) for a, w in wins.items()]))
    [c] = check_claims(table, _claim("highest", [A, B, C]))
    assert c["verdict"] == expected
    rivals = {"polo_r": "POLo-R β=5", "fbe": "FBE"}  # the subject against each present rival
    assert [d["b"] for d in c["comparisons"]] == [n for a, n in rivals.items() if a in wins]


@pytest.mark.parametrize(("wins", "expected"), [
    ((10, 20, 30), "holds"),
    ((10, 30, 29), "not separable at n=40"),  # the last step is a tie
    ((30, 20, 10), "does not hold"),
    ((10, 20, None), "not testable: rows missing: POLoNet β=5"),
])
def test_increasing(tmp_path, wins, expected):
    rows = [("polonet", b, w) for b, w in zip((1.0, 3.0, 5.0), wins, strict=True) if w is not None]
    specs = [{"agent": "polonet", "beta": b} for b in (1.0, 3.0, 5.0)]
    [c] = check_claims(build_table(_sweep(tmp_path, rows)), _claim("increasing", specs))
    assert c["verdict"] == expected
    pairs = [(d["a"], d["b"], d["needed"]) for d in c["comparisons"]]
    if None not in wins:  # each step, then the span (which can refute but is not needed)
        assert pairs == [("POLoNet β=3", "POLoNet β=1", True), ("POLoNet β=5", "POLoNet β=3", True),
                         ("POLoNet β=5", "POLoNet β=1", False)]


def test_rows_of_other_settings_or_splits_do_not_count(tmp_path):
    s = _sweep(tmp_path, [("polonet", 5.0, 30), ("polo_r", 5.0, 10, "gt")])
    [c] = check_claims(build_table(s), _claim("greater", [A, B]))
    assert c["verdict"] == "not testable: rows missing: POLo-R β=5"  # only a gt POLo-R row


def test_ranks_are_evidence_with_the_papers_rank(tmp_path):
    table = build_table(_sweep(tmp_path, [("polonet", 5.0, 20), ("polo_r", 5.0, 30)]))
    paper = _claim("greater", [A, B], rank={"metrics": ["cp_d", "spl"], "among": [A, B, C]})
    paper["rows"] = [{**A, "cp_d": 0.044, "spl": 0.083}, {**B, "cp_d": 0.040, "spl": 0.066},
                     {**C, "cp_d": 0.010, "spl": 0.049}]
    [c] = check_claims(table, paper)
    cp, spl = c["ranks"]
    assert (cp["metric"], cp["rank"], cp["of"], cp["best"]) == ("cp_d", 2, 2, "POLo-R β=5")
    assert cp["value"] == pytest.approx(0.1 * 20 / 10.0) and cp["missing"] == ["FBE"]
    assert (cp["paper_rank"], cp["paper_of"]) == (1, 3) and spl["rank"] == 2
    assert c["verdict"] == "does not hold"  # ranks never enter it: the success test does
    md = "\n".join(to_markdown(table, paper).splitlines())
    assert "CP/D (Σ/Σ) rank: POLoNet β=5 is 2nd of 2 rows" in md and "in the paper 1st of 3" in md


@pytest.mark.parametrize(("claim", "match"), [
    ({"id": "X", "test": "bigger", "rows": [A, B]}, "X: test 'bigger'"),
    ({"id": "X", "test": "greater", "rows": [A, B, C]}, "X: test greater needs 2 rows"),
    ({"id": "X", "test": "highest", "rows": [A]}, "needs at least 2 rows"),
    ({"id": "X", "test": "greater", "rows": [A, B], "why": 1}, r"X: unknown key\(s\) \['why'\]"),
    ({"id": "X", "test": "greater", "rows": [A, {"beta": 5}]}, "X.rows: expected a row"),
    ({"id": "X", "test": "greater", "rows": [A, B], "rank": {"metrics": ["fps"]}},
     r"X.rank.metrics: \['fps'\]"),
])
def test_malformed_claims_stop_in_one_line(claim, match):
    with pytest.raises(ConfigError, match=match):
        parse_claims([claim])


def test_runner_refuses_a_malformed_claim(tmp_path):
    with pytest.raises(ConfigError, match="runner.paper.claims"):
        make("runner", ["runner=table"], sweep_dir=str(tmp_path),
             paper={"claims": [{"id": "C9", "test": "greater", "rows": [A]}]})


# -- the paper's claims, pairs and numbers -------------------------------------------------------
TABLE_II = {  # (agent, beta, detector): success %, SPL, E/D, CP/D of the paper's Table II
    ("rl", None, "detic_like"): (12.50, 0.060, 1.91, 0.014),
    ("fbe", None, "detic_like"): (10.99, 0.049, 0.98, 0.010),
    ("max_coverage", None, "detic_like"): (12.95, 0.051, 3.49, 0.021),
    ("max_prob", None, "detic_like"): (10.94, 0.054, 3.80, 0.040),
    ("polo_2d", 5.0, "detic_like"): (13.20, 0.050, 4.48, 0.033),
    ("polo_r", 5.0, "detic_like"): (17.71, 0.066, 3.17, 0.040),
    ("polonet", 1.0, "detic_like"): (16.23, 0.055, 3.30, 0.037),
    ("polonet", 3.0, "detic_like"): (17.71, 0.083, 3.35, 0.040),
    ("polonet", 5.0, "detic_like"): (20.31, 0.083, 3.52, 0.044),
    ("polonet", 5.0, "gt"): (56.7, None, None, None),
}


def test_paper_rows_are_table_ii():
    got = {(r["agent"], r.get("beta"), r.get("detector", "detic_like")):
           tuple(r.get(k) for k in ("success", "spl", "e_d", "cp_d")) for r in PAPER["rows"]}
    assert got == TABLE_II
    beta_free = set(PAPER["legacy_beta_free"])  # agents without beta have beta null, and only they
    assert all((b is None) == (a in beta_free) for a, b, _ in TABLE_II)


# every row of Table II plus the ground-truth rows of FBE and POLoNet beta 5
PAPER_SWEEP = [(a, b, 20, d) for a, b, d in TABLE_II] + [("fbe", None, 20, "gt")]


def test_paper_pairs(tmp_path):
    table = build_table(_sweep(tmp_path, PAPER_SWEEP))
    got = [(a.agent, a.beta, a.detector, b.agent, b.beta, b.detector)
           for a, b, _ in paired_rows(table, PAPER, PAPER["order"])]
    assert len(got) == len(set(got)) and not {(*x[3:], *x[:3]) for x in got} & set(got)
    ref = ("polonet", 5.0, "detic_like")
    # POLoNet beta 5 against every other DETIC row (never a ground-truth one) ...
    assert {x[3:] for x in got if x[:3] == ref} == {k for k in TABLE_II if k[2] == "detic_like"
                                                    and k != ref}
    # ... and the pairs the paper compares
    assert {("polo_r", 5.0, "detic_like", "polo_2d", 5.0, "detic_like"),
            ("polonet", 3.0, "detic_like", "polonet", 1.0, "detic_like"),
            ("polonet", 1.0, "detic_like", "polo_r", 5.0, "detic_like"),
            ("polonet", 3.0, "detic_like", "polo_r", 5.0, "detic_like"),
            ("fbe", None, "gt", "fbe", None, "detic_like"),
            ("polonet", 5.0, "gt", "polonet", 5.0, "detic_like")} <= set(got)


def test_tuned_row_is_paired_with_the_fixed_betas_whatever_its_beta(tmp_path):
    table = build_table(_sweep(tmp_path, [("polonet", 1.0, 25), ("polonet", 3.0, 22),
                                          ("polonet", 5.0, 20), ("polonet_tuned", 2.37, 30)]))
    got = {(a.agent, a.beta, b.agent, b.beta): d for a, b, d in paired_rows(table, PAPER)}
    assert {("polonet_tuned", 2.37, "polonet", 1.0), ("polonet_tuned", 2.37, "polonet", 3.0),
            ("polonet", 5.0, "polonet_tuned", 2.37)} <= set(got)
    assert got[("polonet_tuned", 2.37, "polonet", 1.0)].diff == pytest.approx(5 / N)
    # `any` still needs a beta: an agent without one is not a tuned row's match
    from polo.metrics.table import matches

    [fbe] = [r for r in build_table(_sweep(tmp_path / "b", [("fbe", None, 3)])).rows]
    assert not matches(fbe, {"agent": "fbe", "beta": "any"})


def test_paper_pairs_skip_absent_rows(tmp_path):
    table = build_table(_sweep(tmp_path, [("polonet", 3.0, 20), ("polo_r", 5.0, 25)]))
    got = [(a.agent, a.beta, b.agent) for a, b, _ in paired_rows(table, PAPER)]
    assert got == [("polonet", 3.0, "polo_r")]
    assert paired_rows(build_table(_sweep(tmp_path / "one", [("fbe", None, 3)])), PAPER) == []


def test_paper_claims_on_a_full_sweep(tmp_path):
    """Every row of the paper present with equal success: each claim is tested and none is
    separable; the runner writes the section and claims.json."""
    claims = parse_claims(PAPER["claims"])
    assert [c.id for c in claims] == ["C1", "C2", "C3", "C4", "C5"]
    for c in claims:  # every row a claim names is a row of the paper
        assert all(any((r["agent"], r.get("beta"), r.get("detector", "detic_like")) == k
                       for k in TABLE_II) for r in c.rows), c.id
    assert len(claims[0].rows) == 9  # C1: POLoNet beta 5 against the 8 other DETIC rows
    s = _sweep(tmp_path, PAPER_SWEEP)
    make("runner", ["runner=table"], sweep_dir=str(s), plot=False).run()
    got = json.loads((s / "claims.json").read_text())
    assert [c["verdict"] for c in got] == ["not separable at n=40"] * 5
    c5 = got[4]
    assert c5["rows"][0]["paper"] == {"success": 56.7} and c5["rows"][1]["success"] == 50.0
    md = (s / "table.md").read_text()
    assert "## Claims" in md and md.count("not separable at n=40") >= 10
    assert "### C4: POLoNet beats POLo-R" in md


def test_paper_claims_not_testable_without_their_rows(tmp_path):
    s = _sweep(tmp_path, [("polonet", 5.0, 30), ("max_coverage", None, 10)])
    got = {c["id"]: c["verdict"] for c in check_claims(build_table(s), PAPER)}
    assert got["C1"] == ("not testable: rows missing: RL (BC), FBE, Max Object Prob., "
                         "POLo-2D β=5, POLo-R β=5, POLoNet β=1, POLoNet β=3")
    assert got["C5"] == "not testable: rows missing: POLoNet β=5 (gt)"
    s = _sweep(tmp_path / "b", [("polonet", 5.0, 10), ("max_coverage", None, 30)])
    assert check_claims(build_table(s), PAPER)[0]["verdict"] == "does not hold"


def test_authors_aggregates_beside_the_papers_columns(tmp_path):
    s = _sweep(tmp_path, [("polonet", 5.0, 20), ("polo_2d", 5.0, 10)])
    md = to_markdown(build_table(s), PAPER, PAPER["order"])
    authors, means = md.split("## Per-episode means")
    assert "ratios of sums" in authors and "Table II (Wang & Soh, ICRA 2024" in authors
    # ours (ratio of sums: (20 + 20) m² / 10 m) beside the paper's 3.52
    assert "| 50.0 [35.2, 64.8] | 20.31 | 0.250 | 0.083 | 4.00 | 3.52 | 0.200 | 0.044 |" in authors
    assert "the paper does not state POLo-2D's beta" in authors  # the note under its row
    line = next(ln for ln in means.splitlines() if ln.startswith("| POLoNet"))
    assert "50.0 ± " in line and "20.31" not in line  # per-episode means, without paper numbers
    assert "E/D (per-episode mean)" in means and "not the paper's measure" in means


def test_a_sweep_without_claim_rows_gets_no_claims(tmp_path):
    s = _sweep(tmp_path, [("random", None, 3)])
    make("runner", ["runner=table"], sweep_dir=str(s), plot=False).run()
    assert "## Claims" not in (s / "table.md").read_text() and not (s / "claims.json").exists()
