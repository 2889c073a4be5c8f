"""One owner per value, YAML against YAML: a config that builds on another (its defaults list)
does not restate a value the other already sets, and a results-table row states only what differs
from its agent. (A YAML value restated as a Python signature default: ``test_config.py``.)"""

from __future__ import annotations

from pathlib import Path

import pytest
from omegaconf import OmegaConf

from polo.config import CONF_DIR


def _flat(node, prefix="") -> dict[str, str]:
    """Dotted key -> the value as written (interpolations unresolved), lists kept whole."""
    out = {}
    for k, v in node.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flat(v, key + "."))
        else:
            out[key] = str(v)
    return out


def _load(path: Path) -> dict:
    return OmegaConf.to_container(OmegaConf.load(path), resolve=False)


def _direct_bases(path: Path, group: str) -> list[Path]:
    """The configs ``path``'s defaults list places at its own package (``x@_here_`` or a bare
    name of its group), in order: what it builds on."""
    out = []
    for entry in _load(path).get("defaults", []) or []:
        if not isinstance(entry, str) or entry == "_self_":
            continue
        name, _, package = entry.partition("@")
        if package not in ("", "_here_"):
            continue
        base = (CONF_DIR / f"{name.lstrip('/')}.yaml" if name.startswith("/")
                else CONF_DIR / group / f"{name}.yaml")
        if base.is_file():
            out.append(base)
    return out


def _own(path: Path) -> dict[str, str]:
    return _flat({k: v for k, v in _load(path).items() if k != "defaults"})


def _effective(path: Path, group: str) -> dict[str, str]:
    """The values ``path`` ends with: its bases composed in order, then its own."""
    out: dict[str, str] = {}
    for base in _direct_bases(path, group):
        out.update(_effective(base, group))
    out.update(_own(path))
    return out


@pytest.mark.parametrize("group", ["agent", "scorer", "protocol", "mapper", "runner"])
def test_a_config_restates_no_value_of_what_it_builds_on(group):
    restated = []
    for path in sorted((CONF_DIR / group).rglob("*.yaml")):
        inherited: dict[str, str] = {}
        for base in _direct_bases(path, group):
            inherited.update(_effective(base, group))
        restated += [f"{path.relative_to(CONF_DIR)}: {k} = {v} (inherited)"
                     for k, v in _own(path).items() if inherited.get(k) == v]
    assert restated == []


def test_a_row_states_only_what_differs_from_its_agent():
    restated, rows = [], sorted((CONF_DIR / "row").glob("*.yaml"))
    assert rows
    for row in rows:
        cfg = _load(row)
        agent = next(e["override /agent"] for e in cfg["defaults"]
                     if isinstance(e, dict) and "override /agent" in e)
        base = _effective(CONF_DIR / "agent" / f"{agent}.yaml", "agent")
        restated += [f"row/{row.name}: agent.{k} = {v} (as agent/{agent})"
                     for k, v in _flat(cfg.get("agent") or {}).items() if base.get(k) == v]
    assert restated == []


def test_the_check_finds_a_restated_value(tmp_path, monkeypatch):
    """The check can fail: a copy of fbe.yaml that restates the map-agent base's p_stop."""
    conf = tmp_path / "conf"
    (conf / "agent" / "base").mkdir(parents=True)
    for name in ("fbe.yaml", "base/map_agent.yaml"):
        (conf / "agent" / name).write_text((CONF_DIR / "agent" / name).read_text())
    fbe = conf / "agent" / "fbe.yaml"
    fbe.write_text(fbe.read_text() + "p_stop: 0.6\n")
    monkeypatch.setitem(globals(), "CONF_DIR", conf)
    with pytest.raises(AssertionError, match="p_stop = 0.6"):
        test_a_config_restates_no_value_of_what_it_builds_on("agent")
