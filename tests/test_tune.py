"""Tuning on val (experiment=tune_polonet): the objective a run returns, the experiment's search
space, the resumable Optuna sweeper (hydra_plugins/polo_optuna_sweeper.py), the tuned test row
(conf/row/polonet_tuned.yaml, written by scripts/tuned_row.py) and a tiny real study (slow).
Tests that need the tune extra skip without it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import warnings
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from polo.config import objective_of
from polo.errors import ConfigError
from polo.metrics.episode import METRIC_KEYS
from polo.testing import CONF_DIR, compose_config

ROOT = Path(__file__).resolve().parents[1]
ROW = CONF_DIR / "row" / "polonet_tuned.yaml"


def _script():
    from polo.tools import tuned_row

    return tuned_row


def _optuna():
    pytest.importorskip("hydra_plugins.hydra_optuna_sweeper",
                        reason="the tune extra is not installed (pip install -e '.[tune]')")
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    return optuna


def test_objective_is_a_number_of_the_runner_result():
    summary = {"agent": "polonet", "success": 0.25, "spl": 0.1, "metrics": {}}
    assert objective_of(summary, None) is summary  # other runners: their result, unchanged
    assert objective_of(summary, "success") == 0.25
    with pytest.raises(ConfigError, match="objective.*'sucess'.*spl, success"):
        objective_of(summary, "sucess")
    with pytest.raises(ConfigError, match="objective"):
        objective_of(None, "success")  # e.g. a runner that returns nothing


def test_objective_is_not_part_of_a_run_dirs_identity():
    from polo.provenance import config_hash

    cfg = {"runner": {"split": "val"}, "seed": 0}
    assert config_hash({**cfg, "objective": "success"}) == config_hash(cfg)


def test_tune_experiment_search_space_names_real_keys():
    _optuna()
    cfg = compose_config(["experiment=tune_polonet"])
    assert str(cfg.hydra.mode).endswith("MULTIRUN")
    assert cfg.runner.split == "val" and cfg.runner.episodes == 50
    assert cfg.objective in METRIC_KEYS and cfg.hydra.sweeper.direction == "maximize"
    sweeper = cfg.hydra.sweeper
    assert sweeper._target_ == "hydra_plugins.polo_optuna_sweeper.ResumableOptunaSweeper"
    assert sweeper.sampler._target_.endswith("TPESampler") and sweeper.sampler.seed is not None
    assert sweeper.storage == f"sqlite:///{cfg.hydra.sweep.dir}/optuna.db"
    assert sweeper.n_trials == 20 and sweeper.study_name
    assert set(sweeper.params) == {"agent.beta", "agent.lambda_"}
    for key, space in sweeper.params.items():
        value = OmegaConf.select(cfg, key, default=None)
        assert isinstance(value, float), f"{key} is not a float of the composed config"
        assert space.startswith("tag(log, interval(")
    # the tuned row sets exactly the tuned keys: untuned until the study fills them in, then
    # values inside the search space
    row = OmegaConf.load(ROW)
    values = {k: OmegaConf.select(row, k) for k in sweeper.params}
    assert set(values) == set(sweeper.params) == set(_row_values())
    if values != dict.fromkeys(sweeper.params, _script().PLACEHOLDER):
        for key, space in sweeper.params.items():
            lo, hi = (float(x) for x in space.split("interval(")[1].rstrip(")").split(","))
            assert lo <= values[key] <= hi, (key, values[key], space)


def test_search_space_of_a_command_line_sweep_is_added(tmp_path):
    """The delta of a scorer that has one (POLo-R) joins the space from the command line."""
    _optuna()
    from hydra_plugins.hydra_optuna_sweeper._impl import create_params_from_overrides

    cfg = compose_config(["experiment=tune_polonet", "agent=polo_r"])
    args = [f"{k}={v}" for k, v in cfg.hydra.sweeper.params.items()]
    space, fixed = create_params_from_overrides(
        [*args, "agent.scorer.delta=tag(log, interval(0.005, 0.3))"])
    assert set(space) == {"agent.beta", "agent.lambda_", "agent.scorer.delta"} and not fixed
    assert space["agent.scorer.delta"].low > cfg.mapper.p0  # delta > p0 in the whole range
    assert OmegaConf.select(cfg, "agent.scorer.delta") is not None


def test_sweeper_refuses_to_tune_on_test():
    _optuna()
    from hydra.utils import instantiate

    cfg = compose_config(["experiment=tune_polonet", "runner.split=test"])
    sweeper = instantiate(cfg.hydra.sweeper)
    with pytest.raises(ConfigError, match="runner.split"):
        sweeper.setup(hydra_context=None, task_function=None, config=cfg)


def test_resume_counts_complete_trials_and_requeues_interrupted_ones(tmp_path):
    optuna = _optuna()
    from optuna.distributions import UniformDistribution
    from optuna.trial import TrialState

    from hydra_plugins.polo_optuna_sweeper import resume_study, sqlite_path

    storage = f"sqlite:///{tmp_path}/optuna.db"
    assert sqlite_path(storage) == tmp_path / "optuna.db" and sqlite_path(None) is None
    study = optuna.create_study(study_name="s", storage=storage, direction="maximize")
    space = {"agent.beta": UniformDistribution(0.5, 20.0)}
    done = study.ask(space)
    study.tell(done, 0.5)
    stale = study.ask(space)  # the sweep was killed while this trial ran
    assert resume_study(study, 4) == 3
    assert [t.state for t in study.trials] == [TrialState.COMPLETE, TrialState.FAIL,
                                               TrialState.WAITING]
    assert study.ask(space).params == stale.params  # the same run dir resumes
    assert resume_study(optuna.load_study(study_name="s", storage=storage), 1) == 0


def _row_values() -> dict:
    row = OmegaConf.load(ROW)
    return {"agent.beta": row.agent.beta, "agent.lambda_": row.agent.lambda_}


def test_tuned_row_file_is_the_scripts_template():
    m = _script()
    params = _row_values()
    tuned = params != {"agent.beta": m.PLACEHOLDER, "agent.lambda_": m.PLACEHOLDER}
    provenance = m.UNTUNED
    if tuned:  # written by --write from the study: its provenance line names the best trial
        assert all(isinstance(v, float) for v in params.values()), params
        [provenance] = [line[2:] for line in ROW.read_text().splitlines()
                        if line.startswith("# Study tune_polonet: the best of ")]
    assert ROW.read_text() == m.row_text("polonet", "detic_like", params, "multirun/tune_polonet",
                                         provenance, title=m._title("polonet"))
    filled = OmegaConf.create(m.row_text("polonet", "detic_like", {"agent.beta": 2.5,
                                                                  "agent.lambda_": 0.05},
                                         "multirun/tune_polonet", "Study ..."))
    assert filled.agent == {"name": "polonet_tuned", "beta": 2.5, "lambda_": 0.05}
    names = OmegaConf.load(CONF_DIR / "table" / "paper.yaml")
    assert names.names.polonet_tuned == "POLoNet (tuned on val)"
    assert "polonet_tuned" in names.order


def test_tuned_row_is_a_test_row_with_the_studys_best_values_or_refuses_to_run():
    from polo.testing import make

    m = _script()
    overrides = ["experiment=paper_table", "+row=polonet_tuned"]
    cfg = compose_config(overrides)
    assert cfg.agent.name == "polonet_tuned" and cfg.runner.split == "test"
    params = _row_values()
    if params == {"agent.beta": m.PLACEHOLDER, "agent.lambda_": m.PLACEHOLDER}:
        with pytest.raises(ConfigError, match=r"agent\.(beta|lambda_).*untuned \(python scripts"):
            make("agent", overrides)  # not POLoNet's defaults under the tuned row's name
        return
    # the published study (docs/results/tune_polonet/trials.csv) holds the row's values as its
    # best trial: the row is the study's, not hand-edited
    import csv

    with open(ROOT / "docs" / "results" / "tune_polonet" / "trials.csv") as f:
        trials = list(csv.DictReader(f))
    best = max(trials, key=lambda t: (float(t["success"]), -int(t["trial"])))
    for key, value in params.items():
        assert float(best[key]) == pytest.approx(value, rel=1e-5), key
    agent = make("agent", overrides)
    assert (agent.beta, agent.lambda_) == (params["agent.beta"], params["agent.lambda_"])


def _run(*args, cwd=ROOT, timeout=900):
    env = {**os.environ, "MUJOCO_GL": "egl"}
    return subprocess.run([sys.executable, *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=timeout)


@pytest.mark.slow
def test_tiny_study_runs_resumes_and_gives_a_row(tmp_path):
    optuna = _optuna()
    sweep = tmp_path / "study"
    args = (str(ROOT / "run.py"), "experiment=tune_polonet", "hydra.sweeper.n_trials=2",
            "runner.episodes=1", "runner.max_steps=20", f"hydra.sweep.dir={sweep}")
    r = _run(*args)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "is launching 2 jobs" in r.stdout + r.stderr  # one batch of 2 trials through joblib
    trials = optuna.load_study(study_name="tune_polonet", storage=f"sqlite:///{sweep}/optuna.db"
                               ).trials
    assert [t.state.name for t in trials] == ["COMPLETE", "COMPLETE"]
    for t in trials:
        assert 0.0 <= t.value <= 1.0 and set(t.params) == {"agent.beta", "agent.lambda_"}
    runs = sorted(p.parent for p in sweep.glob("*/episodes.jsonl"))
    assert len(runs) == 2
    for run in runs:
        [rec] = [json.loads(line) for line in (run / "episodes.jsonl").read_text().splitlines()]
        assert rec["episode_id"].startswith("val_") and rec["agent"] == "polonet"
    best = OmegaConf.load(sweep / "optimization_results.yaml")
    assert set(best.best_params) == {"agent.beta", "agent.lambda_"}
    assert (sweep / "table.md").exists()
    before = {run: (run / "episodes.jsonl").read_bytes() for run in runs}
    r = _run(*args)  # the same command: the study is complete, nothing runs again
    assert r.returncode == 0, r.stderr[-3000:]
    log = r.stdout + r.stderr
    assert "2 of 2 trials complete" in log and "is launching" not in log
    assert {run: (run / "episodes.jsonl").read_bytes() for run in runs} == before
    r = _run(str(ROOT / "scripts" / "tuned_row.py"), str(sweep))
    assert r.returncode == 0, r.stderr[-3000:]
    row = OmegaConf.create(r.stdout.split("--- conf/row/polonet_tuned.yaml ---\n", 1)[1])
    assert row.agent.name == "polonet_tuned"
    assert {"agent.beta": row.agent.beta, "agent.lambda_": row.agent.lambda_} == dict(
        best.best_params)


def _fake_trial_dir(sweep: Path, beta: float, lam: float, successes: list[int]) -> Path:
    run = sweep / f"agent.beta={beta},agent.lambda_={lam}"
    run.mkdir(parents=True)
    cfg = {"agent": {"name": "polonet", "beta": beta, "lambda_": lam},
           "runner": {"split": "val", "labels": {"detector": "detic_like"}}}
    (run / "run_config.json").write_text(json.dumps(cfg))
    recs = [{"episode_id": f"val_h{j:05d}_e000", "success": float(s), "spl": 0.5 * s,
             "path_length": 2.0 + j, "explored_area": 4.0, "checked_area": 0.1 * s}
            for j, s in enumerate(successes)]
    (run / "episodes.jsonl").write_text("".join(json.dumps(r) + "\n" for r in recs))
    return run


def test_publish_study_writes_checked_trial_records_table_and_plot(tmp_path):
    import csv
    import gzip

    optuna = _optuna()
    from optuna.distributions import LogUniformDistribution  # optuna 2.x (the sweeper's pin)

    m = _script()
    sweep, out = tmp_path / "sweep", tmp_path / "out"
    space = {"agent.beta": LogUniformDistribution(0.5, 20.0),
             "agent.lambda_": LogUniformDistribution(0.01, 1.0)}
    study = optuna.create_study(study_name="s", direction="maximize")
    runs = []
    for beta, lam, succ in [(1.0, 0.1, [1, 0, 0, 1]), (3.0, 0.05, [1, 1, 1, 0])]:
        runs.append(_fake_trial_dir(sweep, beta, lam, succ))
        with warnings.catch_warnings():  # create_trial / add_trial are "experimental" in 2.x
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            study.add_trial(optuna.trial.create_trial(
                params={"agent.beta": beta, "agent.lambda_": lam}, distributions=space,
                value=sum(succ) / len(succ)))
    with warnings.catch_warnings():  # a resumed study that repeated trial 1's parameters
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        study.add_trial(optuna.trial.create_trial(
            params={"agent.beta": 3.0, "agent.lambda_": 0.05}, distributions=space, value=0.75))
    rows = m.publish_study(sweep, study, out)
    assert [(r["trial"], r["successes"], r["episodes"]) for r in rows] == [(0, 2, 4), (1, 3, 4)]
    assert "Trials 2 (= 1) repeated the parameters" in (out / "README.md").read_text()
    # ratios of sums, not means of ratios: 16 m^2 over 2+3+4+5 = 14 m
    assert rows[0]["e_d"] == pytest.approx(16.0 / 14.0)
    assert rows[1]["cp_d"] == pytest.approx(0.3 / 14.0)
    lo, hi = rows[1]["success_lo"], rows[1]["success_hi"]
    assert lo < 0.75 < hi and 0.0 < lo and hi < 1.0
    with open(out / "trials.csv") as f:
        table = list(csv.DictReader(f))
    assert [(t["trial"], float(t["agent.beta"]), t["successes"]) for t in table] == [
        ("0", 1.0, "2"), ("1", 3.0, "3")]
    with gzip.open(out / "trial_episodes.jsonl.gz", "rt") as f:
        recs = [json.loads(line) for line in f]
    assert len(recs) == 8
    assert {(r["trial"], r["params"]["agent.beta"]) for r in recs} == {(0, 1.0), (1, 3.0)}
    assert (out / "study.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    readme = (out / "README.md").read_text()
    assert "| 1 (best) | 3 | 0.05 | 75.0 [" in readme
    assert str(tmp_path) not in (out / "trials.csv").read_text()  # run dir names, not paths
    # records that do not give the study's value are refused, naming the run dir
    (runs[0] / "episodes.jsonl").write_text(json.dumps(
        {"episode_id": "val_h00000_e000", "success": 0.0, "spl": 0.0, "path_length": 1.0,
         "explored_area": 1.0, "checked_area": 0.0}) + "\n")
    with pytest.raises(SystemExit, match=r"gives success 0\.0000 over 1 episodes.*holds 0\.5000"):
        m.publish_study(sweep, study, out)


def test_a_resumed_seeded_sampler_does_not_repeat_the_studys_first_trials(tmp_path):
    optuna = _optuna()
    from optuna.distributions import LogUniformDistribution

    from hydra_plugins.polo_optuna_sweeper import continue_sampler

    space = {"agent.beta": LogUniformDistribution(0.5, 20.0),
             "agent.lambda_": LogUniformDistribution(0.01, 1.0)}
    storage = f"sqlite:///{tmp_path}/optuna.db"
    first = optuna.create_study(study_name="s", storage=storage, direction="maximize",
                                sampler=optuna.samplers.TPESampler(seed=0))
    for v in (0.4, 0.6):
        first.tell(first.ask(space), v)
    run_params = [t.params for t in first.trials]

    def restarted(continued: bool):
        sampler = optuna.samplers.TPESampler(seed=0)  # the sweep's config, instantiated again
        study = optuna.load_study(study_name="s", storage=storage, sampler=sampler)
        assert continue_sampler(sampler, len(study.trials) if continued else 0) is continued
        return sampler, study

    # as the plugin restarts it, the seeded sampler draws the study's first trial again
    _, plain = restarted(False)
    assert plain.ask(space).params == run_params[0]
    plain.tell(plain.trials[-1].number, state=optuna.trial.TrialState.FAIL)
    # continued, it draws new parameters
    _, study = restarted(True)
    assert study.ask(space).params not in run_params
    # deterministically: two restarts from the same point draw the same stream
    a, b = optuna.samplers.TPESampler(seed=0), optuna.samplers.TPESampler(seed=0)
    assert continue_sampler(a, 3) and continue_sampler(b, 3)
    assert a._rng.rand() == b._rng.rand()
    assert a._random_sampler._rng.rand() == b._random_sampler._rng.rand()
    c, plain_sampler = optuna.samplers.TPESampler(seed=0), optuna.samplers.TPESampler(seed=0)
    continue_sampler(c, 4)
    assert c._random_sampler._rng.rand() != plain_sampler._random_sampler._rng.rand()


def test_sweeper_config_gives_a_seeded_sampler_that_can_be_continued():
    _optuna()
    from hydra.utils import instantiate

    from hydra_plugins.polo_optuna_sweeper import continue_sampler

    cfg = compose_config(["experiment=tune_polonet"])
    sweeper = instantiate(cfg.hydra.sweeper)
    assert continue_sampler(sweeper._impl.sampler, 4)
