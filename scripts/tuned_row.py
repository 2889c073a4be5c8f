"""The best trial of a tuning study (``experiment=tune_polonet``) and the results-table row that
evaluates its parameters on the test split.

    python scripts/tuned_row.py multirun/tune_polonet           # print the best trial + the row
    python scripts/tuned_row.py multirun/tune_polonet --write   # write conf/row/polonet_tuned.yaml

The study is read from ``<sweep dir>/optuna.db`` (it may still be running: the best complete trial
so far is shown, with how many trials are complete). The row takes the agent and detector of the
best trial's run dir (its ``run_config.json``) and is named ``<agent>_tuned``: its own table row
(``conf/table/paper.yaml`` names it, e.g. "POLoNet (tuned on val)"). Then
``python run.py experiment=paper_table '+row=polonet_tuned'`` runs it on the test split into the
table's sweep dir. Needs the tune extra (optuna).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# an unfilled value: not a number, so a run of the row fails on it, saying what to do (OmegaConf's
# "???" would not do: merged over the agent's default it leaves the default in place)
PLACEHOLDER = "untuned (python scripts/tuned_row.py multirun/tune_polonet --write)"
UNTUNED = "Not tuned yet: a run of this row stops at its first untuned value."

ROW = """\
# @package _global_
# Results-table row: {title}, {detector} perception; {keys}
# are the best trial's of the tuning study on the val split in {sweep}
# (conf/experiment/tune_polonet.yaml), written by
#   python scripts/tuned_row.py {sweep} --write
# {provenance}
# Run it on the test split (the table never tunes on test):
#   python run.py experiment=paper_table '+row={row}'
defaults:
  - override /agent: {agent}
  - override /detector: {detector}
  - _self_

{values}"""


def row_text(agent: str, detector: str, params: dict, sweep: str, provenance: str,
             title: str | None = None) -> str:
    """The row YAML for ``params`` (dotted config keys -> values; PLACEHOLDER for unfilled)."""
    tree: dict = {"agent": {"name": f"{agent}_tuned"}}
    for key, value in params.items():
        node = tree
        *parents, leaf = key.split(".")
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = value

    def lines(node: dict, indent: str = "") -> list[str]:
        out = []
        for k, v in node.items():
            if isinstance(v, dict):
                out += [f"{indent}{k}:", *lines(v, indent + "  ")]
            else:
                out.append(f"{indent}{k}: {v if isinstance(v, str) else json.dumps(v)}")
        return out

    return ROW.format(title=title or f"{agent} (tuned on val)", detector=detector,
                      keys=", ".join(params), sweep=sweep, provenance=provenance,
                      row=f"{agent}_tuned", agent=agent, values="\n".join(lines(tree)) + "\n")


def _select(cfg: dict, key: str):
    node = cfg
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def trial_run_dir(sweep: Path, params: dict) -> tuple[Path, dict] | None:
    """The run dir (and its run config) whose config holds exactly ``params``."""
    for path in sorted(sweep.glob("*/run_config.json")):
        try:
            cfg = json.loads(path.read_text())
        except (OSError, ValueError):
            continue
        if all(_select(cfg, k) == v for k, v in params.items()):
            return path.parent, cfg
    return None


def load_study(sweep: Path, name: str | None = None):
    import optuna

    db = sweep / "optuna.db"
    if not db.is_file():
        raise SystemExit(f"error: {db} does not exist (run the study first: python run.py "
                         "experiment=tune_polonet)")
    storage = f"sqlite:///{db}"
    names = [s.study_name for s in optuna.get_all_study_summaries(storage)]
    if name is None and len(names) != 1:
        raise SystemExit(f"error: {db} holds the studies {names}; choose one with --study")
    return optuna.load_study(study_name=name or names[0], storage=storage)


def best_row(sweep: Path, study) -> tuple[str, Path]:
    """Print the study's state and best trial; return the row YAML and where it belongs."""
    from optuna.trial import TrialState

    trials = study.get_trials(deepcopy=False)
    count = {s: sum(t.state == s for t in trials) for s in TrialState}
    complete = count[TrialState.COMPLETE]
    print(f"study {study.study_name} ({sweep}): {complete} complete, "
          f"{count[TrialState.FAIL]} failed, {count[TrialState.RUNNING]} running")
    if not complete:
        raise SystemExit("error: no complete trial yet")
    best = study.best_trial
    print(f"best: trial {best.number}, value {best.value:.4f}, params {best.params}")
    found = trial_run_dir(sweep, best.params)
    if found is None:
        raise SystemExit(f"error: no run dir under {sweep} holds the parameters {best.params}")
    run_dir, cfg = found
    agent, detector = cfg["agent"]["name"], cfg["runner"]["labels"]["detector"]
    episodes = len(json.loads((run_dir / "run_request.json").read_text())["episode_ids"])
    print(f"run dir: {run_dir}")
    provenance = (f"Study {study.study_name}: trial {best.number} of {complete} complete, "
                  f"success {best.value:.3f} on {episodes} {cfg['runner']['split']} episodes.")
    text = row_text(agent, detector, best.params, _shown(sweep), provenance, title=_title(agent))
    return text, ROOT / "conf" / "row" / f"{agent}_tuned.yaml"


def _shown(path: Path) -> str:
    """``path`` relative to the repository when it is inside it (no machine paths in conf/)."""
    try:
        return str(path.resolve().relative_to(ROOT))
    except ValueError:
        return str(path)


def _title(agent: str) -> str | None:
    from omegaconf import OmegaConf

    names = OmegaConf.load(ROOT / "conf" / "table" / "paper.yaml").get("names") or {}
    return names.get(f"{agent}_tuned")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("sweep_dir", type=Path, help="the study's sweep dir (multirun/tune_polonet)")
    ap.add_argument("--study", default=None, help="study name (when optuna.db holds several)")
    ap.add_argument("--write", action="store_true", help="write the row into conf/row/")
    args = ap.parse_args(argv)
    text, path = best_row(args.sweep_dir, load_study(args.sweep_dir, args.study))
    if args.write:
        path.write_text(text)
        print(f"wrote {path.relative_to(ROOT)}")
    else:
        print(f"\n--- {path.relative_to(ROOT)} ---\n{text}", end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
