"""The paper's numbers of a row, the names of rows and specs, and the cells of the table."""

from __future__ import annotations

import math

from polo.metrics.rows import AUTHORS, COLUMNS, NOISY_DETECTOR, Row, _beta, _fmt_beta


def paper_entry(paper: dict | None, spec: dict) -> dict:
    """The entry of the paper's ``rows`` with the agent, beta and detector of ``spec`` ({} if
    none)."""
    for p in (paper or {}).get("rows", []) or []:
        if (p.get("agent") == spec.get("agent") and _beta(p.get("beta")) == _beta(spec.get("beta"))
                and p.get("detector", NOISY_DETECTOR) == spec.get("detector", NOISY_DETECTOR)):
            return p
    return {}


def paper_numbers(paper: dict | None, spec: dict) -> dict:
    """The paper's numbers for a row spec: ``{metric: value}``; unknown metrics are absent."""
    return {k: float(v) for k, v in paper_entry(paper, spec).items()
            if k in dict.fromkeys(c[0] for c in COLUMNS) and v is not None}


def _spec(row: Row) -> dict:
    return {"agent": row.agent, "beta": row.beta, "detector": row.detector}


def paper_lookup(paper: dict | None, row: Row) -> dict:
    """The paper's numbers for a row: ``{metric: value}``; unknown metrics are absent. Only a
    test-split row with the paper's settings (no variant label) is compared with the paper."""
    if row.split != "test" or row.label:
        return {}
    return paper_numbers(paper, _spec(row))


def display_name(paper: dict | None, agent: str) -> str:
    return str(((paper or {}).get("names") or {}).get(agent, agent))


def spec_name(paper: dict | None, spec: dict) -> str:
    """``POLoNet β=5``, ``FBE (gt)``: a row spec's name (the noisy detector is not named)."""
    beta = _beta(spec.get("beta"))
    det = spec.get("detector", NOISY_DETECTOR)
    return (display_name(paper, str(spec.get("agent")))
            + ("" if beta is None else f" β={_fmt_beta(beta)}")
            + ("" if det == NOISY_DETECTOR else f" ({det})"))


def _fmt(m: float, h: float, decimals: int) -> str:
    if math.isnan(m):
        return "n/a"
    if math.isnan(h):
        return f"{m:.{decimals}f}"
    return f"{m:.{decimals}f} ± {h:.{decimals}f}"


def _fmt_paper(v: float | None, decimals: int) -> str:
    """A paper number with at least the column's decimals and as many as the paper prints."""
    if v is None:
        return "n/a"
    s = f"{v:.{decimals}f}"
    return s if float(s) == v else f"{v:g}"


def success_wilson(row: Row) -> str:
    """``52.5 [45.6, 59.3]``: success (%) with its Wilson 95% interval."""
    lo, hi = row.wilson()
    return "n/a" if not row.episodes else (f"{100 * row.successes / len(row.episodes):.1f} "
                                           f"[{100 * lo:.1f}, {100 * hi:.1f}]")


def _agent_name(paper: dict | None, r: Row) -> str:
    """Display name of a row's agent, with the label of what sets the row apart (if any)."""
    return display_name(paper, r.agent) + (f" [{r.label}]" if r.label else "")


def row_name(paper: dict | None, r: Row) -> str:
    """``POLoNet β=5 (gt) [agent.lambda_=0.2]``: a row's name in the pair and claim lists."""
    return spec_name(paper, _spec(r)) + (f" [{r.label}]" if r.label else "")


def _table(head: list[str], body: list[list[str]]) -> list[str]:
    return (["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
            + ["| " + " | ".join(cells) + " |" for cells in body])


AUTHORS_HEAD = [t for (_, title), c in zip(AUTHORS, COLUMNS, strict=True)
                for t in (title, f"Paper {c[1]}")]


def authors_cells(row: Row | None, paper_nums: dict) -> list[str]:
    """Cells under :data:`AUTHORS_HEAD`: each aggregate as the authors compute it (n/a for an
    absent row), then the paper's number."""
    cells = []
    for (key, _), (_, _, _, d) in zip(AUTHORS, COLUMNS, strict=True):
        if row is None:
            ours = "n/a"
        else:
            ours = success_wilson(row) if key == "success" else _fmt(row.authors(key), math.nan, d)
        cells += [ours, _fmt_paper(paper_nums.get(key), d)]
    return cells
