"""One owner per value: the YAML under ``conf/`` owns every value it sets.

Every YAML file under ``conf/`` is composed (as its option of its group) and every node with a
``_target_`` in the result (nested nodes too) is checked against the signature of its target:

* (a) every key is a parameter of the target (no unknown keys);
* (b) no key the YAML sets has a default in the signature (no second owner);
* (c) every required parameter is set (Hydra would fail at run time otherwise).

Targets taking ``**kwargs`` pass only where :data:`KWARGS` says where those keywords go. Plain
mappings that a runner reads key by key (``runner.splits`` ...) may hold only keys the runner
declares (:data:`READ_KEYS`). The runners themselves are ``_target_`` nodes (``run.py``
instantiates ``cfg.runner``), so their keys are checked like any component's. ``hydra/launcher``
options configure Hydra's plugins: their keys must be fields of the plugin's own schema.
"""

from __future__ import annotations

import dataclasses
import inspect
from pathlib import Path

import pytest
from hydra.utils import get_object as _locate
from omegaconf import OmegaConf

from polo.testing import CONF_DIR, compose_config

# targets with **kwargs: the callables (parameter dataclasses) whose parameters those keywords are
KWARGS = {
    "polo.agents.map_agent.ScorerAgent": ["polo.agents.map_agent.MapAgent"],  # super().__init__
    "polo.agents.map_agent.FrontierAgent": ["polo.agents.map_agent.MapAgent"],  # super().__init__
    "runners.train.TrainRunner": ["polo.learning.system.LossParams"],
    "runners.train_rl.TrainRLRunner": ["polo.rl.env.EnvParams", "polo.rl.training.PPOParams"],
}

# runner parameters that are plain mappings read key by key: (target, parameter) -> the keys the
# runner reads. (runner.labels of runner=eval is not here: any key is copied into every record.)
READ_KEYS = {
    ("runners.datagen.DatagenRunner", "splits"): "runners.datagen.SPLITS",
    ("runners.eval_polonet.EvalPolonetRunner", "paper"): "runners.eval_polonet.PAPER_KEYS",
    ("runners.table.TableRunner", "paper"): "polo.metrics.table.PAPER_KEYS",
    ("runners.train_rl.TrainRLRunner", "bc"): "polo.rl.training.BC_KEYS",
}

HYDRA_KEYS = {"_target_", "_recursive_", "_convert_", "_partial_", "_args_"}
# groups of conf/config.yaml's defaults list (chosen with group=option; others with +group=option)
MAIN_GROUPS = {"sim", "detector", "mapper", "planner", "agent", "recorder", "logger", "runner",
               "protocol", "paths", "experiment"}


def _yaml_files() -> list[Path]:
    return sorted(p for p in CONF_DIR.rglob("*.yaml"))


def _overrides(path: Path) -> list[str] | None:
    """The composition that includes ``path`` (None: a Hydra launcher option, checked by
    test_launcher_options_set_only_fields_of_the_plugin)."""
    rel = path.relative_to(CONF_DIR)
    if rel.parts[0] == "hydra":
        return None
    if len(rel.parts) == 1:
        return []  # config.yaml
    group, option = "/".join(rel.parts[:-1]), path.stem
    return [f"{group}={option}" if group in MAIN_GROUPS else f"+{group}={option}"]


def _targets(node, path=""):
    """(path, node) of every mapping with a ``_target_`` below ``node`` (plain containers); of
    Hydra's own node only our callbacks."""
    if isinstance(node, dict):
        if "_target_" in node:
            yield path, node
        for k, v in node.items():
            if path == "" and k == "hydra":
                v, k = {"callbacks": (v or {}).get("callbacks") or {}}, "hydra"
            yield from _targets(v, f"{path}.{k}".lstrip("."))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _targets(v, f"{path}[{i}]")


def _parameters(target: str) -> tuple[dict[str, inspect.Parameter], bool]:
    """The keyword parameters of ``target`` (through documented ``**kwargs``) and whether it
    takes undocumented ``**kwargs``."""
    params, loose = {}, False
    for name in [target, *KWARGS.get(target, [])]:
        fn = _locate(name)
        sig = inspect.signature(fn)
        for p in sig.parameters.values():
            if p.kind == p.VAR_KEYWORD:
                loose |= name == target and target not in KWARGS
            elif p.kind != p.VAR_POSITIONAL:
                params.setdefault(p.name, p)
    return params, loose


def _missing_plugin(exc: Exception) -> bool:
    """A composition that failed only because a Hydra plugin of an optional extra is not
    installed (``experiment=tune_polonet`` without ``.[tune]``: no ``hydra/sweeper/optuna``)."""
    from hydra.errors import MissingConfigException

    return isinstance(exc, MissingConfigException) and "Could not find 'hydra/" in str(exc)


# YAML files the nodes fixture could not compose for want of a Hydra plugin -> why
LEFT_OUT: dict[str, str] = {}


@pytest.fixture(scope="module")
def nodes():
    """[(yaml file, composition, node path, target, keys)] over every YAML under conf/ (those
    needing an uninstalled Hydra plugin left out, in LEFT_OUT)."""
    out = []
    for f in _yaml_files():
        ov = _overrides(f)
        if ov is None:
            continue
        try:
            composed = compose_config(ov)
        except Exception as exc:
            if _missing_plugin(exc):
                LEFT_OUT[f.relative_to(CONF_DIR).as_posix()] = str(exc).strip().splitlines()[0]
                continue
            raise
        cfg = OmegaConf.to_container(composed, resolve=False)
        for path, node in _targets(cfg):
            keys = [k for k in node if k not in HYDRA_KEYS]
            out.append((f.relative_to(CONF_DIR).as_posix(), " ".join(ov), path, node["_target_"],
                        keys, node))
    return out


def _offenders(nodes) -> dict[str, list[str]]:
    """Offences by kind, one line per (target, key), naming the first node that shows it."""
    found: dict[str, dict[tuple, str]] = {"unknown": {}, "restated": {}, "missing": {},
                                          "kwargs": {}}

    def add(kind, target, key, what, path, ov):
        found[kind].setdefault((target, key), f"{target}: {what} ({path} of {ov or 'defaults'})")

    for _, ov, path, target, keys, _node in nodes:
        params, loose = _parameters(target)
        if loose:
            add("kwargs", target, None, "undocumented **kwargs (see KWARGS)", path, ov)
        for k in keys:
            p = params.get(k)
            if p is None:
                if not loose:
                    add("unknown", target, k, f"{k} is not a parameter", path, ov)
            elif p.default is not inspect.Parameter.empty:
                add("restated", target, k, f"{k} = {p.default!r} in Python as well", path, ov)
        for name, p in params.items():
            if p.default is inspect.Parameter.empty and name not in keys and name != "self":
                add("missing", target, name, f"required {name} is not set", path, ov)
    return {kind: sorted(v.values()) for kind, v in found.items() if v}


def _report(found) -> str:
    lines = []
    for kind, items in found.items():
        lines.append(f"{kind} ({len(items)}):")
        lines += [f"  {x}" for x in items]
    return "\n".join(lines)


def test_every_yaml_file_is_composed(nodes):
    composed = {f for f, *_ in nodes}
    skipped = {f.relative_to(CONF_DIR).as_posix() for f in _yaml_files() if _overrides(f) is None}
    with_target = {f.relative_to(CONF_DIR).as_posix() for f in _yaml_files()
                   if "_target_" in (OmegaConf.to_container(OmegaConf.load(f)) or {})}
    assert with_target - skipped <= composed
    assert all(s.startswith("hydra/") for s in skipped)


def test_configs_of_optional_plugins_compose(nodes):
    """Configs that need an optional extra's Hydra plugin (the Optuna sweeper: '.[tune]') are
    checked like the others where it is installed, and skipped, named, where it is not."""
    if LEFT_OUT:
        pytest.skip("Hydra plugin not installed: " + "; ".join(f"{f} ({why})"
                                                            for f, why in LEFT_OUT.items()))


def test_yaml_is_the_only_owner_of_its_values(nodes):
    found = _offenders(nodes)
    assert not found, "config keys against their targets' signatures:\n" + _report(found)


def test_plain_mappings_hold_the_keys_their_runner_reads(nodes):
    bad = []
    for _, ov, path, target, _keys, node in nodes:
        for (t, param), declared in READ_KEYS.items():
            if t != target:
                continue
            want = set(_locate(declared))
            got = node.get(param)
            if not isinstance(got, dict):
                bad.append(f"{path}.{param} [{ov}]: not a mapping")
            elif not set(got) <= want:
                bad.append(f"{path}.{param} [{ov}]: keys {sorted(set(got) - want)} are not "
                           f"read ({declared}: {sorted(want)})")
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize("path", sorted(p.relative_to(CONF_DIR).as_posix()
                                         for p in (CONF_DIR / "hydra").rglob("*.yaml")))
def test_launcher_options_set_only_fields_of_the_plugin(path):
    from hydra.errors import MissingConfigException

    group, option = path.rsplit("/", 1)
    try:
        composed = compose_config([f"{group}={Path(option).stem}"]).hydra.launcher
    except MissingConfigException as exc:  # the plugin is not installed (ray)
        pytest.skip(str(exc).splitlines()[0])
    mine = OmegaConf.to_container(OmegaConf.load(CONF_DIR / path))
    unknown = sorted(set(mine) - {"defaults"} - set(composed))
    assert not unknown, f"{path}: {unknown} are not fields of {composed._target_}"


def test_param_dataclasses_have_no_defaults():
    """The schemas behind documented **kwargs hold YAML-set values only: no defaults."""
    for names in KWARGS.values():
        for name in names:
            obj = _locate(name)
            if dataclasses.is_dataclass(obj):
                with_default = [f.name for f in dataclasses.fields(obj)
                                if f.default is not dataclasses.MISSING
                                or f.default_factory is not dataclasses.MISSING]
                assert not with_default, f"{name}: {with_default}"


def _planted(*, a, b=2):
    return a, b


def test_the_check_finds_a_planted_disagreement():
    """A YAML key with a Python default, an unknown key and a missing one are all reported."""
    planted = [("x.yaml", "", "x", f"{__name__}._planted", ["b", "zzz"], {})]
    found = _offenders(planted)
    name = f"{__name__}._planted"
    assert found == {"restated": [f"{name}: b = 2 in Python as well (x of defaults)"],
                     "unknown": [f"{name}: zzz is not a parameter (x of defaults)"],
                     "missing": [f"{name}: required a is not set (x of defaults)"]}
