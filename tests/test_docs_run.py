"""Every command of the README's and docs' shell blocks runs as written from a fresh directory,
and the paths the text names exist afterwards (slow: each is a real run, small where the text
allows). The first-hour commands run in an empty directory; the rest run in groups
(``tests/docs_cases.py``), each in a copy of the docs and assets with small-size overrides; a
command no test can run is excused there with its reason, and the fast check here fails on a
documented command that is neither run nor excused.

Each command is taken from the docs' shell blocks (so an edit there is what is run), executed in
an empty working directory with ``runner.episodes=1`` (the text's episode counts only set how
long it runs: run dirs are named without them), and then the run's closing line and the paths
the text names (``outputs/eval/default/``, the README's recording file, the export beside it)
are checked on disk.
"""

from __future__ import annotations

import glob
import os
import re
import shlex
import shutil
import subprocess
import sys
import time
from pathlib import Path

import docs_cases
import pytest
from test_docs_commands import COMMANDS, ROOT, _blocks

# (file, documented command, the paths its text names, relative to the working directory)
FIRST_HOUR = [
    ("README.md", "python run.py", ["outputs/eval/default/summary.json",
                                    "outputs/eval/default/episodes.jsonl"]),
    ("README.md", "python run.py agent=oracle runner.episodes=5", []),
    ("README.md", "python run.py agent=polo_r agent.beta=5 detector=gt", []),
    ("README.md", "python run.py runner=house sim.seed=7", []),
    ("README.md", "python run.py agent=polonet agent.beta=3", []),
    ("README.md", "python run.py -m agent=fbe,rl,polonet", []),
    ("README.md", "python run.py agent=polo_r runner.episodes=2 recorder=rerun",
     ["outputs/eval/agent=polo_r/recordings/val_h20000_e000.rrd"]),
    ("docs/recordings.md", "python run.py agent=fbe recorder=rerun recorder.episodes=5",
     ["outputs/eval/agent=fbe/recordings/val_h20000_e000.rrd"]),
    ("docs/recordings.md", "python run.py agent=polo_r runner.episodes=3 recorder=rerun",
     ["outputs/eval/agent=polo_r/recordings/val_h20000_e000.rrd"]),
    ("docs/recordings.md",
     "python run.py agent=fbe recorder=rerun recorder.voxels_every=0 recorder.log_detections=false",
     ["outputs/eval/agent=fbe/recordings/val_h20000_e000.rrd"]),
    ("docs/search.md",
     "python run.py agent=polo_r detector=gt runner.split=val runner.episodes=10 runner.trace=true",
     ["outputs/eval/agent=polo_r,detector=gt,runner.split=val,runner.trace=true/traces/"
      "val_h20000_e000.json.gz"]),
]


def _documented(where: str, command: str) -> str:
    found = [c for f, c in COMMANDS if f == where and " ".join(c.split()) == command]
    assert found, f"{where} no longer documents `{command}`: update FIRST_HOUR"
    return found[0]


def _run(words: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "MUJOCO_GL": "egl", "PYTHONPATH": str(ROOT)}
    return subprocess.run(words, cwd=cwd, env=env, capture_output=True, text=True, timeout=900)


@pytest.mark.slow
@pytest.mark.parametrize("where,command,paths", FIRST_HOUR,
                         ids=[c.removeprefix("python run.py").strip() or "main job"
                              for _, c, _ in FIRST_HOUR])
def test_a_first_hour_command_runs_as_documented(tmp_path, where, command, paths):
    words = shlex.split(_documented(where, command))
    if not any(w.startswith("runner=") and w != "runner=eval" for w in words):
        words = [w for w in words if not w.startswith("runner.episodes=")] + ["runner.episodes=1"]
    proc = _run([sys.executable, str(ROOT / "run.py"), *words[2:]], tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    tail = (proc.stdout + proc.stderr).strip().splitlines()
    assert not [w for w in tail if "Traceback" in w], proc.stderr[-3000:]
    last = proc.stdout.strip().splitlines()[-3:] + proc.stderr.strip().splitlines()[-3:]
    named = [p for ln in last
             for p in re.findall(r"((?:outputs|multirun)/\S+?)[;,]?(?=\s|$)", ln)]
    assert named, f"no closing line naming what was written: {last}"
    for p in named:
        assert (tmp_path / p).exists(), f"the closing line names {p}: missing"
    for p in paths:
        assert (tmp_path / p).exists(), f"{where} names {p}: missing after `{command}`"


@pytest.mark.slow
def test_a_recording_exports_as_the_docs_say(tmp_path):
    run = _documented("docs/recordings.md",
                      "python run.py agent=fbe recorder=rerun recorder.episodes=5")
    proc = _run([sys.executable, str(ROOT / "run.py"), *shlex.split(run)[2:],
                 "runner.episodes=1"], tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    rrd = tmp_path / "outputs/eval/agent=fbe/recordings/val_h20000_e000.rrd"
    text = (ROOT / "docs/recordings.md").read_text()
    export = r"(?:polo-export-rrd|python -m polo\.viz\.rrd_export)"
    docs = re.findall(rf"^({export} [^#\n]*?)\s*(?:#.*)?$", text, re.M)
    assert len(docs) >= 3, docs
    for doc in docs:
        for placeholder in ("outputs/eval/<run>/recordings/val_h20000_e001.rrd",
                            "outputs/eval/<run>/recordings/*.rrd", "<file>.rrd"):
            doc = doc.replace(placeholder, str(rrd))
        words = shlex.split(doc)
        words = words[3:] if words[0] == "python" else words[1:]
        if "--format" in words and words[words.index("--format") + 1] == "mp4":
            pytest.importorskip("av", reason="mp4 export needs the video extra")
        proc = _run([sys.executable, "-m", "polo.viz.rrd_export", *words], tmp_path)
        assert proc.returncode == 0, proc.stderr[-2000:]
        assert " frames -> " in proc.stdout
    assert rrd.with_suffix(".gif").is_file()  # "-> val_h20000_e001.gif beside it"


@pytest.mark.slow
def test_a_trace_calibrates_as_the_docs_say(tmp_path):
    run = _documented("docs/search.md", "python run.py agent=polo_r detector=gt runner.split=val "
                      "runner.episodes=10 runner.trace=true")
    words = [w for w in shlex.split(run)[2:] if not w.startswith("runner.episodes=")]
    proc = _run([sys.executable, str(ROOT / "run.py"), *words, "runner.episodes=1"], tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    calib = [c for f, c in _script_lines("docs/search.md") if "trace_calibration.py" in c]
    assert calib, "docs/search.md no longer shows scripts/trace_calibration.py"
    words = shlex.split(calib[0])
    proc = _run([sys.executable, str(ROOT / words[1]), *words[2:]], tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert (tmp_path / words[words.index("--out") + 1]).is_file()


def _script_lines(where: str) -> list[tuple[str, str]]:
    """(file, line) of the ``python scripts/...`` lines of a doc's shell blocks (continuations
    joined)."""
    out = []
    for block in _blocks(ROOT / where):
        for line in re.sub(r"\\\n\s*", " ", block).splitlines():
            line = re.split(r"\s+#", line)[0].strip()
            if line.startswith("python scripts/"):
                out.append((where, line))
    return out


DOCUMENTED = docs_cases.documented()
FIRST = {(f, c) for f, c, _ in FIRST_HOUR}


def _owners() -> dict[tuple[str, str], str]:
    return {(f, c): docs_cases.owner(f, c, FIRST, docs_cases.GROUPS) for f, c in DOCUMENTED}


def test_every_documented_command_is_run_or_excused():
    owners = _owners()
    assert len(DOCUMENTED) > 100, len(DOCUMENTED)
    assert sorted(k for k, v in owners.items() if not v) == [], "neither run nor excused"
    excused = {c for (_, c), v in owners.items() if v.startswith("excused:")}
    assert excused == set(docs_cases.EXCUSED), "an excuse no documented command needs"
    used = {v.removeprefix("run:") for v in owners.values() if v.startswith("run:")}
    assert used == set(docs_cases.GROUPS), "a group with no command"


def _workspace(tmp: Path) -> Path:
    """A fresh clone's working tree, as the docs' commands see it: code linked, the files they
    read or write (docs/, scripts/, polo/assets/) copied."""
    for name in ("run.py", "runners", "conf", "hydra_plugins", "benchmarks", "pyproject.toml"):
        (tmp / name).symlink_to(ROOT / name)
    for name in ("docs", "scripts", "polo/assets"):
        shutil.copytree(ROOT / name, tmp / name, symlinks=True)
    return tmp


def _group_commands(group: str) -> list[tuple[str, str]]:
    owners = _owners()
    return [(f, c) for f, c in DOCUMENTED if owners[(f, c)] == f"run:{group}"]


@pytest.mark.slow
@pytest.mark.parametrize("group", list(docs_cases.GROUPS))
def test_a_group_of_documented_commands_runs(tmp_path, group):
    ws = _workspace(tmp_path)
    git = subprocess.run(["git", "rev-parse", "--absolute-git-dir"], cwd=ROOT,
                         capture_output=True, text=True).stdout.strip()
    conf = {p: p.read_bytes() for p in (ROOT / "conf").rglob("*.yaml")}
    try:
        _run_group(group, ws, git)
    finally:  # tuned_row.py --write writes the checkout's conf/row/ (as on a clone): undo it
        for p, text in conf.items():
            if p.read_bytes() != text:
                p.write_bytes(text)
        for p in set((ROOT / "conf").rglob("*.yaml")) - set(conf):
            p.unlink()


def _run_group(group: str, ws: Path, git: str) -> None:
    log: list[str] = []
    for where, command in _group_commands(group):
        line, extra = docs_cases.small(command, str(ws))
        env = {**os.environ, "MUJOCO_GL": "egl", "PYTHONPATH": str(ROOT), **extra,
               **({"GIT_DIR": git} if line.startswith("git ") else {})}
        start = time.monotonic()
        proc = subprocess.run(["bash", "-c", line], cwd=ws, env=env, capture_output=True,
                              text=True, timeout=900)
        log.append(f"{time.monotonic() - start:6.1f} s  {where}: {line[:150]}")
        print(log[-1], flush=True)
        text = proc.stdout + proc.stderr
        assert proc.returncode == 0, f"{where}: `{line}`\n{text[-3000:]}"
        assert "Traceback" not in text and "job failed" not in text, f"{where}: `{line}`\n" \
            + text[-3000:]
        last = text.strip().splitlines()[-3:]
        named = [p for ln in last
                 for p in re.findall(r"((?:outputs|multirun)/\S+?)[;,:]?(?=\s|$)", ln)]
        for p in named + docs_cases.named_paths(command):
            assert glob.glob(str(ws / p) + "*"), f"{where}: `{command}` names {p}: missing"
