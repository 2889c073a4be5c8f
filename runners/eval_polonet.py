"""``runner=eval_polonet``: POLoNet test-set MAE (the paper's ablation table) and decision regret.

Rows: one per checkpoint in ``checkpoints`` (keys ``polonet``, ``wo_skip``, ``wo_augment`` are
the paper's rows POLoNet, w/o skip connections, w/o data augmentation; other keys are shown as
they are). A row whose checkpoint is null is reported as skipped, and one whose file fails to load
as such, except the first: its null is the shipped network (the scorer's rule), its failure an
error.

* MAE: mean |prediction - exact| over the labelled cells of the test pairs, per channel and both,
  in *normalised label units* (labels divided by the per-channel ``label_scale`` of the first
  row's checkpoint, so every row is measured on the same scale). The paper's numbers (0.0117,
  0.0258, 0.0190) are on the paper's own scale, so compare ratios between rows, not values.
* Decision regret for each beta in ``betas`` and lambda in ``lambdas``: over the labelled cells
  reachable from the robot, the exact score is ``(e + beta x) exp(-lambda d)`` with ``d`` the
  geodesic path cost stored in the pair; regret = (exact max - exact score at POLoNet's argmax) /
  exact max, averaged over test pairs (0 = POLoNet picks the exact POLo goal). A uniformly random
  pick is reported as a reference row.
* Beta sensitivity of the exact labels (no model involved): for each beta after the first, the
  share of test pairs whose exact argmax differs from the exact argmax at the first beta, and the
  regret of keeping that first-beta goal, also among the pairs with any exploitation (beta can
  only matter there). Near 0 means beta does not change POLo's decisions on this data (the
  exploitation sum is too small beside the exploration sum), whatever the model.

Writes ``polonet_eval.md`` and ``polonet_eval.json`` into the run directory; the measurements are
:mod:`polo.learning.evaluation`'s.
"""

from __future__ import annotations

import json
import logging
import time
from pathlib import Path

import numpy as np
import torch

from polo.errors import ConfigError, DataFileError, check_range
from polo.learning.checkpoint import resolve_checkpoint
from polo.learning.data import open_split
from polo.learning.evaluation import evaluate_pairs, markdown, summary_metrics
from polo.learning.precision import resolve as resolve_precision
from polo.provenance import code_version, strip_cwd

log = logging.getLogger(__name__)

# the keys of the paper mapping (conf/table/polonet_ablation.yaml) the runner reads
PAPER_KEYS = ("rows",)


class EvalPolonetRunner:
    """Evaluate POLoNet checkpoints on the test pairs of ``data_dir/<split>``.

    Args:
        data_dir: datagen output directory.
        checkpoints: row name -> polonet-v1 checkpoint, as the scorer's ``checkpoint`` names it
            (a bare name: a file of ``polo/assets/polonet``); null: row skipped, except the
            first row's, which is then the shipped network.
        output_dir: run directory for the tables.
        split: which split to evaluate (test).
        betas, lambdas: decision-regret grid.
        batch_size: pairs per forward pass.
        max_pairs: evaluate at most this many pairs (None: all).
        device, num_threads: torch settings.
        precision: ``auto`` / ``bf16`` / ``fp32`` (:mod:`polo.learning.precision`).
        sample_candidates: the reference row "POLo-R": exact POLo on this many labelled cells
            drawn uniformly per pair (its decision's regret against the best labelled cell).
        metrics_path: also write the summary ``metrics.json`` here (test/train pair counts, MAE
            and median regret per row; e.g. ``docs/results/polonet/metrics.json``).
    """

    def __init__(self, *, data_dir: str, output_dir: str, checkpoints: dict[str, str | None],
                 split: str, betas: list[float], lambdas: list[float], batch_size: int,
                 max_pairs: int | None, device: str, num_threads: int | None, precision: str,
                 sample_candidates: int, metrics_path: str | None, seed: int, paper: dict,
                 config: dict | None = None):
        checkpoints = {k: resolve_checkpoint(v) if v or i == 0 else None
                       for i, (k, v) in enumerate(dict(checkpoints or {}).items())}
        rows = dict((paper or {}).get("rows") or {})
        if any(not isinstance(r, dict) or "name" not in r for r in rows.values()):
            raise ConfigError("runner.paper.rows", "each row needs a name (and the paper's mae)")
        # config key -> (row name, paper MAE)
        self.paper_rows = {k: (str(r["name"]), r.get("mae")) for k, r in rows.items()}
        if not any(checkpoints.values()):
            raise ConfigError("runner.checkpoints", "no row has a checkpoint")
        for b in betas:
            check_range("runner.betas", b, 0)
        for lam in lambdas:
            check_range("runner.lambdas", lam, 0)
        check_range("runner.batch_size", batch_size, 1)
        if max_pairs is not None:
            check_range("runner.max_pairs", max_pairs, 1)
        self.data_dir, self.output_dir = Path(data_dir), Path(output_dir)
        self.checkpoints, self.split = checkpoints, split
        self.betas, self.lambdas = [float(b) for b in betas], [float(v) for v in lambdas]
        self.batch_size, self.max_pairs = int(batch_size), max_pairs
        check_range("runner.sample_candidates", sample_candidates, 1)
        self.device, self.num_threads, self.seed = device, num_threads, seed
        self.precision = resolve_precision(precision, torch.device(device).type,
                                           key="runner.precision")
        self.sample_candidates = int(sample_candidates)
        self.metrics_path = metrics_path
        self.config = config or {}

    def run(self) -> dict:
        if self.num_threads is not None:
            torch.set_num_threads(int(self.num_threads))
        split_dir = self.data_dir / self.split
        if not split_dir.is_dir():
            raise DataFileError(f"{split_dir}: no {self.split} pairs; make them with python "
                                "run.py runner=datagen")
        arrays = open_split(split_dir)
        n = len(arrays["inputs"])
        idx = np.arange(n if self.max_pairs is None else min(n, self.max_pairs))
        t0 = time.time()
        ev = evaluate_pairs(arrays, idx, checkpoints=self.checkpoints,
                            paper_rows=self.paper_rows, betas=self.betas, lambdas=self.lambdas,
                            batch_size=self.batch_size, device=self.device,
                            precision=self.precision, sample_candidates=self.sample_candidates,
                            seed=self.seed)
        result = {"split": self.split, **ev, "betas": self.betas, "lambdas": self.lambdas,
                  "seconds": round(time.time() - t0, 1), "code_version": code_version(),
                  "config": strip_cwd(self.config)}
        self.output_dir.mkdir(parents=True, exist_ok=True)
        (self.output_dir / "polonet_eval.json").write_text(json.dumps(result, indent=1))
        (self.output_dir / "polonet_eval.md").write_text(markdown(result))
        metrics = summary_metrics(result, self.paper_rows)
        (self.output_dir / "metrics.json").write_text(json.dumps(metrics, indent=1))
        if self.metrics_path:
            Path(self.metrics_path).parent.mkdir(parents=True, exist_ok=True)
            Path(self.metrics_path).write_text(json.dumps(metrics, indent=1) + "\n")
        log.info("\n%s", markdown(result))
        return result
