"""``ResumableOptunaSweeper``: Hydra's Optuna sweeper (hydra-optuna-sweeper, the ``.[tune]``
extra) with a study that the same command resumes. Used by ``conf/experiment/tune_polonet.yaml``::

    hydra:
      sweeper:                 # the plugin's optuna config, this class as its target
        _target_: hydra_plugins.polo_optuna_sweeper.ResumableOptunaSweeper
        storage: sqlite:///${hydra.sweep.dir}/optuna.db

The plugin alone runs ``n_trials`` *more* trials every time it is started on an existing study,
and cannot open a SQLite file in a sweep dir that does not exist yet. Here:

* ``n_trials`` is the size of the whole study: a re-run runs only the trials still missing
  (complete trials count; failed ones are sampled again), so an interrupted study is finished by
  typing its command again, and a finished one does nothing but report its best trial;
* a trial left running by an interrupted sweep is closed as failed and queued again with the same
  parameters, so it resumes in its own run dir (same overrides, same directory, finished episodes
  skipped);
* a seeded sampler started on a study that already has trials is re-seeded from its seed and
  the study's trial count (``continue_sampler``): restarted as it was, it would draw its first
  parameters again and repeat trials already run (whose run dirs then answer at once). A resumed
  study is therefore reproducible from where it was interrupted, not trial for trial the
  uninterrupted one (a sampler's random stream cannot be rewound);
* the directory of a ``sqlite:///`` storage is created first;
* a study on the test split is refused: parameters are tuned on val, and test rows only use them.

Hydra finds plugins in the ``hydra_plugins`` namespace package; this module is part of it when the
repository root is on ``sys.path`` (``python run.py`` and ``python -m pytest`` from the root). It
imports only Hydra at module level, so Hydra's plugin scan works without the extra installed.
"""

from __future__ import annotations

import logging
import warnings
from pathlib import Path

from hydra.plugins.sweeper import Sweeper
from omegaconf import DictConfig, OmegaConf

log = logging.getLogger(__name__)


def sqlite_path(storage) -> Path | None:
    """The database file of a ``sqlite:///`` storage URL (None for other storages)."""
    url = str(storage or "")
    return Path(url[len("sqlite:///"):]) if url.startswith("sqlite:///") else None


def resume_study(study, n_trials: int) -> int:
    """Prepare ``study`` for a run that should bring it to ``n_trials`` complete trials: trials
    left RUNNING by an interrupted sweep become FAIL and their parameters are queued again (the
    next ``study.ask()`` returns them). Returns how many trials are still to run."""
    from optuna.exceptions import ExperimentalWarning
    from optuna.trial import TrialState

    trials = study.get_trials(deepcopy=False)
    complete = sum(t.state == TrialState.COMPLETE for t in trials)
    stale = [t for t in trials if t.state == TrialState.RUNNING]
    for t in stale:
        study.tell(t.number, state=TrialState.FAIL)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ExperimentalWarning)
            study.enqueue_trial(t.params)
    remaining = max(0, int(n_trials) - complete)
    if trials:
        log.info("study %s: %d of %d trials complete, %d interrupted trial(s) queued again; "
                 "%d to run", study.study_name, complete, n_trials, len(stale), remaining)
    return remaining


def continue_sampler(sampler, n_before: int) -> bool:
    """Re-seed ``sampler`` (and a random sampler it starts with, as TPE does) for a study that
    already holds ``n_before`` trials, deterministically: from the first draw of its own seeded
    stream, the trial count and its position. Returns whether it was re-seeded (samplers without
    a NumPy random state, and new studies, are left alone)."""
    import numpy as np

    if n_before <= 0:
        return False
    own = [sampler, getattr(sampler, "_random_sampler", None)]
    seeded = [s for s in own if isinstance(getattr(s, "_rng", None), np.random.RandomState)]
    for k, s in enumerate(seeded):
        first = int(s._rng.randint(2**31 - 1))
        s._rng = np.random.RandomState([first, int(n_before), k])
    if not seeded:
        log.warning("sampler %s has no random state to continue: a resumed study may repeat "
                    "trials", type(sampler).__name__)
    return bool(seeded)


class ResumableOptunaSweeper(Sweeper):
    """Takes the optuna sweeper's config (``hydra/sweeper=optuna``) and runs the plugin's
    sweeper on a resumed study (see the module docstring)."""

    def __init__(self, **kwargs) -> None:
        from hydra_plugins.hydra_optuna_sweeper.optuna_sweeper import OptunaSweeper

        self._sweeper = OptunaSweeper(**kwargs)
        self._impl = self._sweeper.sweeper  # the plugin's implementation: storage, n_trials, ...

    def setup(self, *, hydra_context, task_function, config: DictConfig) -> None:
        from polo.errors import ConfigError

        if OmegaConf.select(config, "runner.split", default=None) == "test":
            raise ConfigError("runner.split", "test: parameters are tuned on val (or train); "
                              "the test split only evaluates the tuned values (a row)")
        self._sweeper.setup(hydra_context=hydra_context, task_function=task_function,
                            config=config)

    def sweep(self, arguments: list[str]) -> None:
        import optuna

        impl = self._impl
        db = sqlite_path(impl.storage)
        if db is not None:
            db.parent.mkdir(parents=True, exist_ok=True)
        if impl.storage is not None:
            study = optuna.create_study(study_name=impl.study_name, storage=impl.storage,
                                        directions=impl._get_directions(), load_if_exists=True)
            n_before = len(study.get_trials(deepcopy=False))
            impl.n_trials = resume_study(study, impl.n_trials)
            continue_sampler(impl.sampler, n_before)
        return self._sweeper.sweep(arguments)
