"""``runner=table``: turn a sweep dir into ``table.md``, ``table.csv`` and ``curves.png``.

    python run.py runner=table runner.sweep_dir=multirun/paper_table

Every run dir's ``episodes.jsonl`` is read; shards of one config merge into one row (runs that
differ in any other key are separate rows, labelled by what differs), duplicate episode ids count
once, corrupt trailing lines are reported and skipped, jobs that left an ``error.txt`` are listed
as failed and runs missing requested episodes as incomplete. The same runner is called by
``runners.callbacks.TableCallback`` at the end of every multirun.
"""

from __future__ import annotations

import logging
from pathlib import Path

from polo.errors import ConfigError
from polo.metrics.claims import parse_claims
from polo.metrics.report import write_table
from polo.metrics.table import PAPER_KEYS

log = logging.getLogger(__name__)


class TableRunner:
    """Aggregate a sweep directory into the results table.

    Args:
        sweep_dir: the Hydra sweep dir (or any dir holding run dirs with ``episodes.jsonl``).
        output_dir: where the table files go (None = ``sweep_dir``).
        paper: the paper's numbers and row names (``conf/table/paper.yaml``): ``names`` maps an
            agent to its display name, ``order`` lists agents in table order, ``rows`` holds
            ``{agent, beta, detector, success, spl, e_d, cp_d}`` entries (unknown ones omitted),
            ``paired_reference`` and ``paired_pairs`` the rows compared episode by episode,
            ``claims`` the paper's claims checked on the test split (polo/metrics/claims.py).
        plot: write ``curves.png``.
        accept_code_change: build rows whose episodes came from different code (``code_hash``)
            instead of refusing.
        config: the resolved config (set by run.py; unused).
    """

    def __init__(
        self,
        *,
        sweep_dir: str,
        output_dir: str | None,
        paper: dict | None,
        plot: bool,
        accept_code_change: bool,
        config: dict | None = None,
    ):
        if sweep_dir is None or str(sweep_dir) in ("", "???"):
            raise ConfigError("runner.sweep_dir", "not set; pass runner.sweep_dir=<sweep dir>")
        self.sweep_dir = Path(sweep_dir)
        if not self.sweep_dir.is_dir():
            what = "is not a directory" if self.sweep_dir.exists() else "does not exist"
            raise ConfigError("runner.sweep_dir", f"{self.sweep_dir} {what}")
        self.output_dir = Path(output_dir) if output_dir else self.sweep_dir
        if paper is not None and not isinstance(paper, dict):
            raise ConfigError("runner.paper", f"expected a mapping, got {type(paper).__name__}")
        unknown = sorted(set(paper or {}) - set(PAPER_KEYS))
        if unknown:
            raise ConfigError("runner.paper", f"unknown key(s) {unknown}; known: "
                              f"{list(PAPER_KEYS)}")
        self.paper = paper or {}
        parse_claims(self.paper.get("claims"))  # a malformed claim stops here, in one line
        self.plot = plot
        self.accept_code_change = bool(accept_code_change)
        self.config = config or {}

    def run(self) -> dict:
        return write_table(self.sweep_dir, self.output_dir, paper=self.paper, plot=self.plot,
                           accept_code_change=self.accept_code_change)
