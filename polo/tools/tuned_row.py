"""The best trial of a tuning study (``experiment=tune_polonet``) and the results-table row that
evaluates its parameters on the test split.

    python scripts/tuned_row.py multirun/tune_polonet           # print the best trial + the row
    python scripts/tuned_row.py multirun/tune_polonet --write   # write conf/row/polonet_tuned.yaml
    python scripts/tuned_row.py multirun/tune_polonet --publish docs/results/tune_polonet

The study is read from ``<sweep dir>/optuna.db`` (it may still be running: the best complete trial
so far is shown, with how many trials are complete). The row takes the agent and detector of the
best trial's run dir (its ``run_config.json``) and is named ``<agent>_tuned``: its own table row
(``conf/table/paper.yaml`` names it, e.g. "POLoNet (tuned on val)"). Then
``python run.py experiment=paper_table '+row=polonet_tuned'`` runs it on the test split into the
table's sweep dir. Needs the tune extra (optuna).

``--publish DIR`` writes the study's records, small enough to commit: ``trials.csv`` (every
complete trial: parameters, success with its Wilson 95% interval, SPL, E/D and CP/D as ratios of
sums), ``trial_episodes.jsonl.gz`` (every trial's episode records, each tagged with its trial
number and parameters; each trial's mean success is checked against the value the study holds),
``study.png`` (success over the search space and trial by trial) and ``README.md``.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path

from polo.config import CONF_DIR

ROOT = CONF_DIR.parent  # the checkout: conf/row/ is written there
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
    provenance = (f"Study {study.study_name}: the best of {complete} complete trials (trial "
                  f"{best.number}), success {best.value:.3f} on {episodes} "
                  f"{cfg['runner']['split']} episodes.")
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


def trial_records(sweep: Path, study) -> tuple[list[tuple[object, Path, list[dict]]], dict]:
    """Every complete trial of ``study`` with its run dir and episode records, in trial order, and
    ``{trial: earlier trial}`` for trials that repeated an earlier one's parameters (so its run
    dir: they are left out of the first list). Raises SystemExit when a trial's run dir is missing
    or its records do not give its value."""
    from optuna.trial import TrialState

    from polo.results import read_jsonl

    out, repeats, seen = [], {}, {}
    for t in sorted(study.get_trials(deepcopy=False), key=lambda t: t.number):
        if t.state != TrialState.COMPLETE:
            continue
        found = trial_run_dir(sweep, t.params)
        if found is None:
            raise SystemExit(f"error: no run dir under {sweep} holds trial {t.number}'s "
                             f"parameters {t.params}")
        if found[0] in seen:
            repeats[t.number] = seen[found[0]]
            continue
        seen[found[0]] = t.number
        recs, _ = read_jsonl(found[0] / "episodes.jsonl")
        mean = sum(float(r["success"]) for r in recs) / max(len(recs), 1)
        if not recs or not math.isclose(mean, float(t.value), abs_tol=1e-9):
            raise SystemExit(f"error: {found[0]}/episodes.jsonl gives success {mean:.4f} over "
                             f"{len(recs)} episodes, but the study holds {t.value:.4f} for trial "
                             f"{t.number}: the run dir is not that trial's")
        out.append((t, found[0], recs))
    if not out:
        raise SystemExit("error: no complete trial yet")
    return out, repeats


def trial_rows(trials) -> list[dict]:
    """One summary row per trial: parameters, success + Wilson 95%, SPL, ratio-of-sums E/D, CP/D
    (aggregated as the results table does: :class:`polo.metrics.table.Row`)."""
    from polo.metrics.table import Row

    rows = []
    for t, run_dir, recs in trials:
        row = Row(agent="", beta=None, detector="", split="", episodes=recs)
        lo, hi = row.wilson()
        rows.append({
            "trial": t.number, **{k: float(v) for k, v in t.params.items()},
            "episodes": len(recs), "successes": row.successes,
            "success": row.successes / len(recs), "success_lo": lo, "success_hi": hi,
            **{k: row.authors(k) for k in ("spl", "e_d", "cp_d")},
            "run_dir": run_dir.name,
        })
    return rows


def plot_study(rows: list[dict], best: int, path: Path) -> None:
    """Left: success over the (beta, lambda) plane; right: success trial by trial, best so far."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = [k for k in rows[0] if k.startswith("agent.")]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    ax = axes[0]
    if len(keys) >= 2:
        x, y = ([r[keys[0]] for r in rows], [r[keys[1]] for r in rows])
        sc = ax.scatter(x, y, c=[100 * r["success"] for r in rows], cmap="viridis", s=60,
                        edgecolors="k", linewidths=0.5)
        b = next(r for r in rows if r["trial"] == best)
        ax.scatter([b[keys[0]]], [b[keys[1]]], marker="*", s=320, facecolors="none",
                   edgecolors="r", linewidths=1.5, label=f"best (trial {best})")
        for r in rows:
            ax.annotate(str(r["trial"]), (r[keys[0]], r[keys[1]]), fontsize=7,
                        xytext=(4, 3), textcoords="offset points")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(keys[0])
        ax.set_ylabel(keys[1])
        fig.colorbar(sc, ax=ax, label="val success (%)")
        ax.legend(loc="best", fontsize=8)
    ax = axes[1]
    t = [r["trial"] for r in rows]
    s = [100 * r["success"] for r in rows]
    err = [[100 * (r["success"] - r["success_lo"]) for r in rows],
           [100 * (r["success_hi"] - r["success"]) for r in rows]]
    ax.errorbar(t, s, yerr=err, fmt="o", ms=4, capsize=2, label="trial (Wilson 95%)")
    ax.step(t, [max(s[: i + 1]) for i in range(len(s))], where="post", color="r",
            label="best so far")
    ax.set_xlabel("trial")
    ax.set_ylabel(f"val success (%), {rows[0]['episodes']} episodes")
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def publish_study(sweep: Path, study, out: Path) -> list[dict]:
    """Write the study's records into ``out`` (see the module docstring); return the trial rows."""
    from polo.results import write_records

    trials, repeats = trial_records(sweep, study)
    rows = trial_rows(trials)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "trials.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    write_records(out / "trial_episodes.jsonl.gz",
                  [{**r, "trial": t.number, "params": dict(t.params)} for t, _, recs in trials
                   for r in sorted(recs, key=lambda r: r["episode_id"])])
    best = study.best_trial.number
    best = repeats.get(best, best)
    plot_study(rows, best, out / "study.png")
    keys = [k for k in rows[0] if k.startswith("agent.")]
    lines = [f"# Tuning study `{study.study_name}` ({len(rows)} complete trials)", "",
             f"Written by `python scripts/tuned_row.py {_shown(sweep)} --publish {_shown(out)}`"
             f" from the study's database and run dirs. Each trial: {rows[0]['episodes']} "
             "val episodes (the same for every trial); E/D and CP/D are ratios of sums.", "",
             *([f"Trials {', '.join(f'{k} (= {v})' for k, v in repeats.items())} repeated the "
                "parameters of an earlier trial, so they took its run dir and result; each is "
                "listed once, as the earlier trial.", ""] if repeats else []),
             "![study](study.png)", "",
             "| trial | " + " | ".join(keys) + " | success % [Wilson 95%] | SPL | E/D | CP/D |",
             "| --- | " + " | ".join("---" for _ in keys) + " | --- | --- | --- | --- |"]
    for r in sorted(rows, key=lambda r: (-r["success"], r["trial"])):
        mark = " (best)" if r["trial"] == best else ""
        lines.append(f"| {r['trial']}{mark} | " + " | ".join(f"{r[k]:.3g}" for k in keys)
                     + f" | {100 * r['success']:.1f} [{100 * r['success_lo']:.1f}, "
                     f"{100 * r['success_hi']:.1f}] | {r['spl']:.3f} | {r['e_d']:.2f} | "
                     f"{r['cp_d']:.3f} |")
    (out / "README.md").write_text("\n".join(lines) + "\n")
    print(f"published {len(rows)} trials -> {_shown(out)}")
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("sweep_dir", type=Path, help="the study's sweep dir (multirun/tune_polonet)")
    ap.add_argument("--study", default=None, help="study name (when optuna.db holds several)")
    ap.add_argument("--write", action="store_true", help="write the row into conf/row/")
    ap.add_argument("--publish", type=Path, default=None, metavar="DIR",
                    help="write the study's records (trials.csv, episodes, plot) into DIR")
    args = ap.parse_args(argv)
    study = load_study(args.sweep_dir, args.study)
    text, path = best_row(args.sweep_dir, study)
    if args.publish is not None:
        publish_study(args.sweep_dir, study, args.publish)
    if args.write:
        path.write_text(text)
        print(f"wrote {path.relative_to(ROOT)}")
    else:
        print(f"\n--- {path.relative_to(ROOT)} ---\n{text}", end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
