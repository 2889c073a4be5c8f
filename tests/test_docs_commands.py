"""Every ``python run.py ...`` command in the README, docs/ and the asset READMEs composes as
written: its options exist, its keys exist and its values parse (a sweep's first value of each
swept key), so the docs cannot drift from conf/. Commands with placeholders (``...``, ``<...>``)
or a loop's variable are listed as skipped; ``scripts/`` the docs name exist.

Composing is what a run does before its first episode; running every command (200-episode
tables, training) is not a test's job."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md")),
        *sorted((ROOT / "polo").rglob("README.md"))]
RUN = re.compile(r"(^|\s)python (\S+/)?run\.py(\s|$)")


def _blocks(path: Path) -> list[str]:
    return re.findall(r"```(?:bash|sh|console)?\n(.*?)```", path.read_text(), re.S)


def documented_commands() -> list[tuple[str, str]]:
    """(file, command) of every ``python run.py`` command in a shell block of the docs, with
    the block's ``NAME=value`` variables (and ``$PWD``) substituted."""
    out = []
    for path in DOCS:
        for block in _blocks(path):
            env = {"PWD": str(ROOT)}
            for line in re.sub(r"\\\n\s*", " ", block).splitlines():
                line = re.split(r"\s+#", line)[0].strip()
                assign = re.fullmatch(r"([A-Z_]+)=(.*)", line)
                if assign:
                    try:
                        env[assign.group(1)] = " ".join(shlex.split(assign.group(2)))
                    except ValueError:
                        env[assign.group(1)] = assign.group(2)
                    continue
                for part in line.split("&&"):
                    part = part.split("; done")[0].strip()
                    if RUN.search(part):
                        part = re.sub(r"\$\{?([A-Z_]+)\}?",
                                      lambda m, env=env: env.get(m.group(1), m.group(0)), part)
                        out.append((str(path.relative_to(ROOT)), part))
    return out


COMMANDS = documented_commands()


def test_the_docs_hold_commands():
    assert len(COMMANDS) > 50  # the extraction found them (README, docs/, results READMEs)
    files = {f for f, _ in COMMANDS}
    assert {"README.md", "docs/recordings.md", "docs/results/test200/README.md"} <= files


@pytest.mark.parametrize("where,command", COMMANDS, ids=[f"{f}:{i}" for i, (f, _) in
                                                         enumerate(COMMANDS)])
def test_a_documented_command_composes(where, command):
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from polo.config import compose

    if "..." in command or re.search(r"<[a-z][^>]*>", command.replace("<partition>", "p")) \
            or re.search(r"\$[a-z]", command):
        pytest.skip(f"placeholder or loop variable in {where}: {command[:80]}")
    if "hydra/launcher=ray" in command:
        pytest.importorskip("hydra_plugins.hydra_ray_launcher", reason="the ray extra")
    words = shlex.split(command.replace("<partition>", "p"))
    words = words[next(i for i, w in enumerate(words) if w.endswith("run.py")) + 1:]
    words = [w for w in words if w != "-m" and not w.startswith("--")]
    first = []
    for o in OverridesParser.create().parse_overrides(words):
        if o.is_sweep_override():
            first.append(f"{o.get_key_element()}={next(iter(o.sweep_string_iterator()))}")
        else:
            first.append(o.input_line)
    compose(first, hydra_config=True)  # raises (naming the option or key) if the docs drifted


def test_the_scripts_the_docs_name_exist():
    named = {m for path in DOCS for m in re.findall(r"python (scripts/[\w/]+\.py)",
                                                    path.read_text())}
    assert named, "no script is named"
    assert sorted(s for s in named if not (ROOT / s).is_file()) == []
