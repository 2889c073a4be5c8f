"""Every option of every config group composes and instantiates; bad values give one line."""

import os
import subprocess
import sys
from pathlib import Path

import pytest
from hydra.utils import instantiate
from omegaconf import OmegaConf

from polo.testing import CONF_DIR as CONF
from polo.testing import compose_config

ROOT = Path(__file__).resolve().parents[1]

# options that need an artifact that a test machine may lack are still composed; their
# instantiation is covered by their own tests
GROUPS = ["sim", "detector", "mapper", "planner", "agent", "recorder", "logger", "scorer"]


def _options(group: str) -> list[str]:
    return sorted(p.stem for p in (CONF / group).glob("*.yaml"))


def _compose(overrides, tmp_path):
    return compose_config(overrides, tmp_path)


def _instantiate_node(cfg, key):
    return instantiate(OmegaConf.select(cfg, key))


@pytest.mark.parametrize("group", [g for g in GROUPS if (CONF / g).is_dir()])
def test_every_option_composes_and_instantiates(group, tmp_path):
    opts = _options(group)
    assert opts, f"config group {group} has no options"
    for opt in opts:
        if group == "scorer":  # scorers live inside map agents
            cfg = _compose(["agent=polo_r", f"scorer@agent.scorer={opt}"], tmp_path)
            obj = _instantiate_node(cfg, "agent.scorer")
            assert hasattr(obj, "score"), opt
            continue
        cfg = _compose([f"{group}={opt}"], tmp_path)
        obj = _instantiate_node(cfg, group)
        if opt == "none":
            assert obj is None
        else:
            assert obj is not None, f"{group}={opt}"


def _run(*args, cwd=ROOT, timeout=240):
    env = {**os.environ, "MUJOCO_GL": "egl", "WANDB_MODE": "offline"}
    return subprocess.run([sys.executable, "run.py", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout, env=env)


@pytest.mark.parametrize(
    "override,key",
    [
        ("sim.forward_step=-0.25", "sim.forward_step"),
        ("sim.camera.hfov_deg=200", "sim.camera.hfov_deg"),
        ("sim.max_steps=0", "sim.max_steps"),
        ("sim.goal_categories=[cup,unicorn]", "sim.goal_categories"),
        ("agent=base/scorer_agent", "agent.name"),  # the shared base names no agent (??? values)
        ("seed=abc", "seed"),
        ("agent.beta=inf", "agent.beta"),  # JSON would hold it as null: never resumable
        ("agent.lambda_=nan", "agent.lambda_"),
        # what Hydra refuses while composing: one line and exit 2 as well
        ("detector=nonexistent", "choices: detic_like, gt"),
        ("runner.bogus=1", "+runner.bogus=1"),
        ("runner.episodes=[1", "[1"),
    ],
)
def test_out_of_range_values_stop_with_one_line(override, key, tmp_path):
    r = _run(override, "runner.episodes=1", f"hydra.run.dir={tmp_path}")
    assert r.returncode == 2, r.stderr[-2000:]
    lines = [ln for ln in r.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, r.stderr
    assert key in lines[0]


def test_unknown_option_lists_choices(tmp_path):
    r = _run("agent=nope", f"hydra.run.dir={tmp_path}")
    assert r.returncode == 2
    assert r.stderr.startswith("error: Could not find 'agent/nope' (choices: fbe,")
    assert "oracle" in r.stderr and "base" not in r.stderr  # the shared base is no choice
    # in a sweep too, before any job runs
    r = _run("-m", "agent=random,nope", "runner.episodes=1", f"hydra.sweep.dir={tmp_path}/s")
    assert r.returncode == 2 and "agent/nope" in r.stderr, r.stderr[-2000:]
    assert not [d for d in (tmp_path / "s").iterdir() if d.is_dir()]


def test_a_joblib_sweep_of_zero_jobs_is_one_line(tmp_path):
    r = _run("-m", "agent=random", "runner.episodes=1", "hydra/launcher=joblib",
             "hydra.launcher.n_jobs=0", f"hydra.sweep.dir={tmp_path}/s")
    assert r.returncode == 2, r.stderr[-2000:]
    lines = [ln for ln in r.stderr.strip().splitlines() if ln.strip()]
    assert lines == [ln for ln in lines if "hydra.launcher.n_jobs: 0 runs no job" in ln], lines
    assert not list((tmp_path / "s").glob("*/run_request.json"))  # no job ran


@pytest.mark.parametrize("sig,code,says", [("SIGINT", 130, "interrupted"),
                                           ("SIGTERM", 143, "terminated")])
def test_ctrl_c_ends_in_one_line_and_keeps_the_episodes_written(tmp_path, sig, code, says):
    """Ctrl-C (SIGINT) and a cluster's preemption (SIGTERM)."""
    import signal
    import time

    env = {**os.environ, "MUJOCO_GL": "egl"}
    # 200 episodes of up to 200 steps: minutes of work, so a loaded machine that is slow to
    # see the first record cannot let the run finish before the signal
    proc = subprocess.Popen([sys.executable, "run.py", "agent=random", "runner.episodes=200",
                             "runner.max_steps=200", "runner.progress=false",
                             f"hydra.run.dir={tmp_path}"], cwd=ROOT, env=env,
                            stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True,
                            # as from a terminal: a shell's background job starts with SIGINT
                            # ignored, and Python then never raises KeyboardInterrupt
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    records = tmp_path / "episodes.jsonl"
    deadline = time.time() + 300
    try:
        while time.time() < deadline and not (records.exists()
                                              and records.read_text().count("\n")):
            assert proc.poll() is None, proc.stderr.read()[-2000:]
            time.sleep(0.2)
        # the signal lands in the episode loop, never in start-up (imports, numba's compile)
        assert records.exists(), "no episode written in 300 s"
        proc.send_signal(getattr(signal, sig))
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == code, err[-2000:]
    assert "Traceback" not in err and err.strip().splitlines()[-1].startswith(says)
    kept = [ln for ln in records.read_text().splitlines() if ln.strip()]
    assert kept and all(ln.startswith("{") and ln.endswith("}") for ln in kept)


@pytest.mark.parametrize("agent", ["polo_r", "polo_exact", "polo_2d", "max_coverage"])
def test_shared_physical_values_have_one_owner(agent, tmp_path):
    """Camera height, depth range and robot height are the simulator's, referenced elsewhere."""
    from polo.testing import compose_config

    cfg = compose_config([f"agent={agent}", "recorder=rerun", "sim.camera.mount_height=1.2",
                          "sim.camera.max_depth=8", "sim.robot_height=1.3",
                          "sim.camera.hfov_deg=50"], tmp_path)
    sc = cfg.agent.scorer
    assert sc.range_m == 8
    if "camera_height" in sc:
        assert sc.camera_height == 1.2
    assert cfg.mapper.robot_height == 1.3
    cam = cfg.recorder.camera
    assert (cam.mount_height, cam.max_depth, cfg.recorder.robot_height, cam.hfov_deg) == (
        1.2, 8, 1.3, 50)


def test_scorer_delta_must_be_above_the_mapper_prior(tmp_path):
    """The delta / p0 relation is checked at start-up, where the scorer meets the mapper."""
    r = _run("agent=polo_r", "mapper.p0=0.1", "runner.episodes=1", f"hydra.run.dir={tmp_path}")
    assert r.returncode == 2, r.stderr[-2000:]
    lines = [ln for ln in r.stderr.strip().splitlines() if ln.strip() and "OpenGL" not in ln]
    assert len(lines) == 1 and "agent.scorer.delta" in lines[0] and "mapper.p0" in lines[0]
    ok = _run("agent=max_coverage", "mapper.p0=0.1", "runner.episodes=1", "runner.max_steps=3",
              f"hydra.run.dir={tmp_path / 'gain'}")
    assert ok.returncode == 0, ok.stderr[-2000:]  # one-sum scorers have no exploitation sum


def test_a_full_or_read_only_disk_ends_in_one_line(tmp_path):
    """Before Hydra has set the run dir up, or inside a run: one line, exit 2 (a tmpfs of 8 KiB
    and a read-only one; skipped where this user may not mount)."""
    import errno

    from polo.config import os_error_line

    assert "No space left" in os_error_line(OSError(errno.ENOSPC, "No space left on device"))
    assert os_error_line(ValueError("x")) is None
    mounts = []
    for name, opts in (("full", "size=8k"), ("ro", "ro")):
        d = tmp_path / name
        d.mkdir()
        if subprocess.run(["mount", "-t", "tmpfs", "-o", opts, "tmpfs", str(d)],
                          capture_output=True).returncode != 0:
            pytest.skip("cannot mount a tmpfs here")
        mounts.append(d)
    try:
        for d, why in zip(mounts, ("No space left", "Read-only"), strict=True):
            r = _run("agent=random", "runner.episodes=1", "runner.max_steps=2",
                     f"hydra.run.dir={d}/run")
            lines = [ln for ln in r.stderr.splitlines() if ln.strip() and "OpenGL" not in ln]
            assert r.returncode == 2 and len(lines) == 1 and why in lines[0], r.stderr[-2000:]
    finally:
        for d in mounts:
            subprocess.run(["umount", str(d)], capture_output=True)


@pytest.mark.parametrize("size", ["64k", "96k", "160k"])
def test_a_disk_that_fills_during_a_sweep_leaves_no_traceback_or_torn_file(tmp_path, size):
    """Wherever the disk fills (Hydra's set-up of a job, a job's results, the table): no
    traceback, exit 1 (a job or the table failed) or 2 (Hydra's set-up), no empty error.txt, no
    temporary file, every recorded line whole. Skipped where this user may not mount."""
    d = tmp_path / "disk"
    d.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(d)],
                      capture_output=True).returncode != 0:
        pytest.skip("cannot mount a tmpfs here")
    try:
        r = _run("-m", "agent=random,fbe", "runner.episodes=3", "runner.max_steps=50",
                 "runner.progress=false", f"hydra.sweep.dir={d}/sw")
        out = r.stdout + r.stderr
        assert r.returncode in (1, 2), out[-3000:]
        assert "Traceback" not in out and "Logging error" not in out, out[-3000:]
        assert "No space left" in out or "no space left" in out
        assert not [f for f in d.rglob("error.txt") if f.stat().st_size == 0]
        assert not list(d.rglob("*.tmp"))
        for f in d.rglob("episodes.jsonl"):
            assert all(ln.startswith("{") and ln.endswith("}")
                       for ln in f.read_text().splitlines())
    finally:
        subprocess.run(["umount", str(d)], capture_output=True)
