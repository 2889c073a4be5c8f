"""Every command of the docs' shell blocks (README.md, docs/**, the asset READMEs) and who runs
it: ``test_docs_run.py`` (as written, with small-size overrides), another test that runs it
(``ELSEWHERE``), or nobody, with the reason (``EXCUSED``).

A command is a shell-block line whose program is ``python``, ``rerun``, ``polo-export-rrd``,
``cp``, ``git``, ``mkdir``, ``ln`` or a ``scripts/*.sh`` (after any ``NAME=value`` prefixes); a
block's ``NAME=value`` lines are substituted into the lines after them, a
``for x in a b; do ... done`` loop is expanded over its values, and ``$PWD`` stays ``$PWD`` (the
run test puts its working directory there).
"""

from __future__ import annotations

import re
import shlex

from test_docs_commands import DOCS, ROOT, _blocks

PROGRAM = re.compile(r"^(?:[A-Z_]+=(?:\"[^\"]*\"|\S+)\s+)*(python|rerun|polo-export-rrd|cp|git|"
                     r"mkdir|ln|scripts/\S+\.sh)(\s|$)")


def _substitute(line: str, env: dict[str, str]) -> str:
    return re.sub(r"\$\{?([A-Za-z_]+)\}?", lambda m: env.get(m.group(1), m.group(0)), line)


def _unquote(value: str) -> str:
    try:
        return " ".join(shlex.split(value))
    except ValueError:
        return value


def documented() -> list[tuple[str, str]]:
    """(file, command) of every command in the docs' shell blocks, in order of appearance."""
    out = []
    for path in DOCS:
        where = str(path.relative_to(ROOT))
        for block in _blocks(path):
            env: dict[str, str] = {}
            loop: tuple[str, list[str]] | None = None
            for line in re.sub(r"\\\n\s*", " ", block).splitlines():
                line = re.split(r"\s+#", line)[0].strip()
                if line == "done":
                    loop = None
                    continue
                head = re.fullmatch(r"for ([a-z_]+) in (.*); do", line)
                if head:
                    loop = (head.group(1), head.group(2).split())
                    continue
                assign = re.fullmatch(r"([A-Z_]+)=(\"[^\"]*\"|'[^']*'|\S+)", line)
                if assign:
                    env[assign.group(1)] = _substitute(_unquote(assign.group(2)), env)
                    continue
                closes = line.endswith("; done")
                line = line.removesuffix("; done").strip()
                values = loop[1] if loop else [None]
                for value in values:
                    env_v = {**env, **({loop[0]: value} if loop else {})}
                    for part in line.split("&&") if "setup.sh" not in line else [line]:
                        part = re.sub(r"\s{2,}", " ", _substitute(part.strip(), env_v))
                        if PROGRAM.match(part):
                            out.append((where, part))
                if closes:
                    loop = None
    return out


# Commands another test runs as written (a regex on the command -> that test).
ELSEWHERE = {
    r"python run\.py runner=table runner\.sweep_dir=docs/results/\S+"
    r"( runner\.accept_code_change=true)?":
        "tests/test_published_rebuild.py::test_a_published_table_rebuilds_from_its_records "
        "(the rebuilt table.md is the committed one, byte for byte)",
}

# Commands no test can run, each with its reason; asserted to be exactly this set.
EXCUSED = {
    "scripts/setup.sh && python run.py":
        "installs the project and its extras with pip: needs the network (the `python run.py` "
        "after it runs as the first-hour main job)",
    ('scripts/setup.sh --dev && MUJOCO_GL=egl python -m pytest -q -m "not slow" -n 2 '
     '--dist loadfile'):
        "pip install (network), then the whole fast suite this suite already is",
    "rerun outputs/eval/agent=polo_r/recordings/val_h20000_e000.rrd":
        "opens the Rerun viewer (a GUI window) and blocks until it is closed",
    "rerun outputs/eval/<run>/recordings/val_h20000_e001.rrd":
        "opens the Rerun viewer (a GUI window) and blocks until it is closed",
    "rerun --web-viewer outputs/eval/<run>/recordings/*.rrd":
        "serves the web viewer until stopped",
    "python run.py experiment=paper_table hydra/launcher=ray_local 'runner.shard=range(4)' "
    "runner.num_shards=4": "the Ray launcher plugin (the ray extra) is not installed",
    "python run.py experiment=paper_table hydra/launcher=ray_local "
    "hydra.launcher.ray.init.address=auto 'runner.shard=range(16)' runner.num_shards=16":
        "a running Ray cluster (and the ray extra)",
    "python run.py experiment=paper_table hydra/launcher=ray_local":
        "the Ray launcher plugin (the ray extra) is not installed",
    "python run.py experiment=paper_table hydra/launcher=slurm "
    "hydra.launcher.partition=<partition> 'runner.shard=range(8)' runner.num_shards=8":
        "submits to a Slurm cluster (sbatch); its local twin slurm_local is run",
}


def owner(where: str, command: str, first_hour: set[tuple[str, str]],
          groups: dict[str, list[str]]) -> str:
    """Who runs ``command``: ``run:<group>``, ``first-hour``, ``elsewhere:<test>`` or
    ``excused:<reason>``; '' when nobody does."""
    if (where, " ".join(command.split())) in first_hour:
        return "first-hour"
    if command in EXCUSED:
        return f"excused:{EXCUSED[command]}"
    for pattern, test in ELSEWHERE.items():
        if re.fullmatch(pattern, command):
            return f"elsewhere:{test}"
    if re.match(r"(polo-export-rrd|python -m polo\.viz\.rrd_export) ", command):
        return "elsewhere:tests/test_docs_run.py::test_a_recording_exports_as_the_docs_say"
    if "scripts/trace_calibration.py" in command:
        return "elsewhere:tests/test_docs_run.py::test_a_trace_calibrates_as_the_docs_say"
    for group, patterns in groups.items():
        if any(re.search(p, command) for p in patterns):
            return f"run:{group}"
    return ""
EXCUSED.update({
    "python run.py runner=train data.data_dir=$PWD/outputs/polonet_data_v3 ...":
        "an abbreviation (`...`) of the full training commands below it, which are run",
    "python run.py runner=eval_polonet runner.data_dir=$PWD/outputs/polonet_data_v3 ...":
        "an abbreviation (`...`) of the full evaluation command below it, which is run",
})

# The run cases: each group's commands run in order in one working directory (so a datagen, a
# training and its evaluation chain as in the text); a command belongs to the first group with
# a matching pattern.
GROUPS: dict[str, list[str]] = {
    # first, in a workspace of its own: the other groups publish small runs over the archives
    "verify": [r"scripts/verify_records\.py"],
    "speed_baseline": [r"^python benchmarks/agent_loop\.py --baseline"],
    "speed": [r"^python benchmarks/"],
    "probe": [r"scripts/probe_decision\.py"],
    "rl_more": [r"outputs/train_rl/continued", r"dagger1", r"demos_near", r"demos_all",
                r"runner\.driver=polo/assets/rl/policy\.zip"],
    "rl": [r"runner=demos", r"runner=train_rl", r"^git show e81faee",
           r"polo/assets/rl/policy\.zip$",
           r"^python run\.py agent=rl ", r"'\+row=rl'$"],
    "tune": [r"tune_polonet", r"polonet_tuned'$"],
    "polonet_v6": [r"polonet_data_v6", r"v6_rank"],
    "polonet_asset": [r"v3_rank", r"v3_l1", r"protocol=v1\" scripts/polonet_data",
                      r"polonet_v2\.pt"],
    "beta_sens": [r"polonet_data_p0001"],
    "polonet_v3": [r"polonet_data", r"polonet_scaling", r"v3_rank/polonet\.pt polo/"],
    "table_quick": [r"experiment=paper_table_quick"],
    "table_fp32": [r"paper_table_fp32|test200_fp32"],
    "table_v1": [r"protocol=v1 hydra\.sweep\.dir=multirun/paper_table_v1", r"test200_v1 --base"],
    "table_rows": [r"^python run\.py -m protocol=v1", r"outputs/test200"],
    "slurm_local": [r"slurm_local"],
    "table_shards": [r"experiment=paper_table .*runner\.shard="],
    "table": [r"experiment=paper_table", r"multirun/paper_table", r"scripts/old_new\.py"],
    "stall_2d": [r"multirun/(floor2d|support2d|lambda2d)"],
    "stall_search": [r"agent=polo_r detector=gt hydra/launcher=joblib hydra\.launcher\.n_jobs=2$",
                     r"checked,combined'$", r"stall_ablation\.py multirun/stall_ablation$"],
    "stall_val100_polonet": [r"agent=polonet .*stall_ablation_val100"],
    "stall_val100": [r"stall_ablation_val100"],
    "stall_gt": [r"stall_ablation .*detector=gt"],
    "stall": [r"stall_ablation", r"scripts/give_up\.py"],
}

# Placeholders the text leaves to the reader, filled with what the group made.
PLACEHOLDERS = {"<finished rows>": "fbe"}

EVAL_SMALL = {"runner.episodes": "1", "runner.max_steps": "20"}
SMALL = {
    "demos": {"runner.episodes": "1", "runner.max_steps": "20"},
    "train_rl": {"runner.episodes": "2", "runner.bc.epochs": "1",
                 "runner.eval_episodes": "0", "runner.n_steps": "32", "runner.batch_size": "16",
                 "runner.n_epochs": "1"},
    "train": {"runner.max_epochs": "1", "runner.max_steps": "-1", "runner.warmup_steps": "1",
              "runner.val_check_interval": "null"},
    "eval_polonet": {"runner.max_pairs": "4"},
    "table": {},
}
FLAGS_SMALL = {"--episodes": "1", "--max-steps": "20", "--max-pairs": "4", "--step": "20",
               "--top": "5"}
# env of scripts/polonet_data.sh: a handful of episodes of each split, short rollouts
DATAGEN_SMALL = {"TRAIN_EPISODES": "2", "VAL_EPISODES": "1", "TEST_EPISODES": "1",
                 "DATAGEN_EXTRA": "runner.max_steps=20"}


def _key(word: str) -> str:
    return word.split("=", 1)[0].lstrip("+~") if "=" in word else ""


def small(command: str, pwd: str) -> tuple[str, dict[str, str]]:
    """The shell line to run for ``command`` (small sizes appended) and the extra environment."""
    for placeholder, value in PLACEHOLDERS.items():
        command = command.replace(placeholder, value)
    command = command.replace("$PWD", pwd)
    env: dict[str, str] = {}
    while m := re.match(r"([A-Z_]+)=(\"[^\"]*\"|\S+)\s+", command):
        env[m.group(1)] = m.group(2).strip('"')
        command = command[m.end():]
    words = shlex.split(command)
    if words[0].endswith("polonet_data.sh"):
        extra = " ".join(filter(None, [env.get("DATAGEN_EXTRA"), DATAGEN_SMALL["DATAGEN_EXTRA"]]))
        env = {**env, **DATAGEN_SMALL, "DATAGEN_EXTRA": extra}
        return command, env
    if words[:2] == ["python", "run.py"]:
        runner = next((w.split("=", 1)[1] for w in words if w.startswith("runner=")), "eval")
        sizes = SMALL.get(runner, EVAL_SMALL)
        if runner == "train_rl" and "runner.total_timesteps=0" not in words:
            sizes = {**sizes, "runner.total_timesteps": "64", "runner.critic_warmup_steps": "0"}
        if "experiment=tune_polonet" in words:
            sizes = {**sizes, "hydra.sweeper.n_trials": "1"}
        words = [w for w in words if _key(w) not in sizes]
        words += [f"{k}={v}" for k, v in sizes.items()]
        return shlex.join(words), env
    if words[0] == "python":
        # a command that names an episode keeps the episode count that reaches it
        names_episode = any(re.fullmatch(r"(train|val|test)_h\d+_e\d+", w) for w in words)
        for i, w in enumerate(words[:-1]):
            if w in FLAGS_SMALL and not (w == "--episodes" and names_episode):
                words[i + 1] = FLAGS_SMALL[w]
        return shlex.join(words), env
    return command, env  # a shell line (cp, ln, git show > file): as written


def named_paths(command: str) -> list[str]:
    """The paths ``command`` itself says it writes: its run / sweep dir, ``--out``, ``--publish``,
    a redirect, a copy's target."""
    words = shlex.split(command.replace("$PWD/", ""))
    out = [w.split("=", 1)[1] for w in words
           if _key(w) in ("hydra.run.dir", "hydra.sweep.dir")]
    out += [words[i + 1] for i, w in enumerate(words[:-1]) if w in ("--out", "--publish", ">")]
    if words[0] == "cp":
        out.append(words[-1])
    return [p for p in out if "$" not in p and not p.startswith("/")]
