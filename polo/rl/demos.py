"""Expert demonstrations for the RL baseline: the file format (written by ``runner=demos``, read
here), the recorder that turns an episode into one, the replay of a file and DAgger's driver.

One compressed file per (expert, episode): ``<dir>/<expert>/<episode_id>.npz`` holding the
observation the RL policy sees at every step (:func:`polo.rl.obs.build_observation`) and the
expert's action there:

============  =====================  =========================================================
key           dtype, shape           meaning
============  =====================  =========================================================
image         uint8 [T, C, H, W]     policy image in [0, 1], quantized: round(255 * v)
state         float32 [T, S]         policy state vector
action        int8 [T]               the expert's :class:`polo.types.Action` at that step
episode_id    str []                 episode
expert        str []                 expert name (the key of ``runner.agents``)
goal_category str []                 goal of the episode
success       bool []                the episode ended with a successful STOP
spl           float64 []             SPL of the episode
steps         int64 []               T
code_version  str []                 :func:`polo.provenance.code_version` of the writer
obs_spec      str []                 the :class:`polo.rl.obs.ObsSpec` as JSON
============  =====================  =========================================================

Files are zip archives with fixed member timestamps, so the same command writes byte-identical
files.
"""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import numpy as np

from polo.errors import ConfigError, DataFileError
from polo.results import atomic_path
from polo.rl.obs import ObsSpec, build_observation
from polo.types import BaseAgent

ARRAY_KEYS = ("image", "state", "action")
META_KEYS = ("episode_id", "expert", "goal_category", "success", "spl", "steps", "code_version",
             "obs_spec")
_ZIP_TIME = (1980, 1, 1, 0, 0, 0)


def quantize(image: np.ndarray) -> np.ndarray:
    """float [0, 1] -> uint8 (round to the nearest of 256 levels)."""
    return np.round(np.clip(image, 0.0, 1.0) * 255.0).astype(np.uint8)


def dequantize(image: np.ndarray) -> np.ndarray:
    return image.astype(np.float32) / np.float32(255.0)


def write_demo(path: str | Path, *, image, state, action, **meta) -> int:
    """Write one episode (keys of the module table) atomically; return the file's bytes."""
    path = Path(path)
    data = {"image": quantize(np.asarray(image)),
            "state": np.asarray(state, dtype=np.float32),
            "action": np.asarray(action, dtype=np.int8)}
    missing = [k for k in META_KEYS if k not in meta]
    if missing:
        raise ValueError(f"write_demo: missing metadata {missing}")
    data.update({k: np.asarray(meta[k]) for k in META_KEYS})
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp, zipfile.ZipFile(tmp, "w",
                                                    compression=zipfile.ZIP_DEFLATED) as z:
        for k, v in data.items():  # like np.savez_compressed, minus the wall-clock timestamps
            buf = io.BytesIO()
            np.lib.format.write_array(buf, v, allow_pickle=False)
            info = zipfile.ZipInfo(f"{k}.npy", date_time=_ZIP_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            z.writestr(info, buf.getvalue())
    return path.stat().st_size


def read_demo(path: str | Path) -> dict:
    """One episode: ``image`` float32 [T, C, H, W] dequantized, ``state``, ``action``, metadata
    as Python scalars; DataFileError naming the file if it is missing or corrupt."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            d = {k: z[k] for k in (*ARRAY_KEYS, *META_KEYS)}
    except FileNotFoundError:
        raise DataFileError(f"{path}: demonstration file not found; make it with "
                            "python run.py runner=demos") from None
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError) as exc:
        raise DataFileError(f"{path}: corrupt demonstration file ({type(exc).__name__}); "
                            "delete it and re-run the same runner=demos command to regenerate "
                            "it") from None
    out = {"image": dequantize(d["image"]), "state": d["state"].astype(np.float32),
           "action": d["action"].astype(np.int64)}
    for k in META_KEYS:
        out[k] = d[k].item()
    out["obs_spec"] = json.loads(out["obs_spec"])
    if not (len(out["image"]) == len(out["state"]) == len(out["action"]) == out["steps"]):
        raise DataFileError(f"{path}: corrupt demonstration file (array lengths disagree)")
    return out


def demo_files(directory: str | Path) -> list[Path]:
    """Every ``<expert>/<episode>.npz`` under ``directory`` (a ``demos/`` dir), sorted."""
    return sorted(Path(directory).glob("*/*.npz"))


def load_demos(directory: str | Path, only_success: bool = True) -> list[dict]:
    """All episodes under ``directory`` (``<output_dir>/demos``), sorted by expert and episode;
    only the successful ones unless ``only_success=False``."""
    directory = Path(directory)
    if not directory.is_dir():
        raise DataFileError(f"{directory}: no demonstrations directory; make it with "
                            "python run.py runner=demos")
    eps = [read_demo(f) for f in demo_files(directory)]
    return [e for e in eps if e["success"] or not only_success]


class DemoRecorder:
    """A :class:`polo.types.Recorder` that keeps the RL observation and the action of each step.

    ``labels``: an object whose ``last_label`` is the action to record for the step just taken
    (a :class:`DaggerDriver`: the expert's choice where the learner drove); None records the
    executed action. The observation's previous action is always the executed one.
    ``step_offset`` is added to the step count the observation's step fraction is built from.
    """

    def __init__(self, spec: ObsSpec, labels=None, step_offset: int = 0):
        self.spec = spec
        self.step_offset = int(step_offset)
        self.labels = labels
        self.images: list[np.ndarray] = []
        self.states: list[np.ndarray] = []
        self.actions: list[int] = []
        self._executed: list[int] = []
        self._start = None
        self._goal = ""
        self.errors: dict[str, int] = {}  # it logs nothing that can fail

    def start_episode(self, episode, house, truth) -> None:
        self.images, self.states, self.actions, self._executed = [], [], [], []
        self._start, self._goal = None, episode.goal_category

    def log_step(self, step, percept, action, info, metrics) -> None:
        if self._start is None:
            self._start = percept.obs.pose  # the episode start: the env's GPS origin
        o = build_observation(self.spec, percept.obs, percept.detection, start=self._start,
                              step=step + self.step_offset, goal_category=self._goal,
                              prev_action=self._executed[-1] if self._executed else None)
        self.images.append(o["image"])
        self.states.append(o["state"])
        self._executed.append(int(action))
        self.actions.append(int(action if self.labels is None else self.labels.last_label))

    def end_episode(self, result: dict) -> None:
        return None


def files_summary(files: list[Path]) -> dict:
    """Counts of demonstration ``files``: episodes, successful ones, steps, bytes on disk."""
    metas = [read_demo(f) for f in files]
    steps = sum(m["steps"] for m in metas)
    size = sum(f.stat().st_size for f in files)
    return {"episodes": len(metas),
            "successful_episodes": int(sum(bool(m["success"]) for m in metas)),
            "steps": int(steps),
            "successful_steps": int(sum(m["steps"] for m in metas if m["success"])),
            "bytes": int(size),
            "bytes_per_step": size / steps if steps else None}


class ReplayAgent(BaseAgent):
    """Executes the recorded actions of one demonstration (no map, no planning) and reports the
    recorded label of each step as :attr:`last_label` (for :class:`DemoRecorder`)."""

    name = "replay"

    def __init__(self, executed: np.ndarray, labels: np.ndarray):
        self.executed, self.labels = np.asarray(executed), np.asarray(labels)
        self._t = 0
        self.last_label: int | None = None

    def reset(self, task, camera) -> None:
        self._t, self.last_label = 0, None

    def act(self, percept):
        from polo.types import Action

        if self._t >= len(self.executed):
            raise RuntimeError("replay ran past the recorded actions")
        a = int(self.executed[self._t])
        self.last_label = int(self.labels[self._t])
        self._t += 1
        return Action(a)


def executed_actions(demo: dict, max_steps: int | None) -> np.ndarray:
    """The actions a demonstration's robot executed. Expert-driven files store them; DAgger
    files store the expert's labels, and the executed action of step t is the previous-action
    one-hot of step t + 1 (the last step executed STOP when the episode ended before
    ``max_steps``, else its label; no observation follows it)."""
    from polo.rl.obs import N_ACTIONS
    from polo.types import Action

    labels = np.asarray(demo["action"], dtype=np.int64)
    if not str(demo["expert"]).split("_near")[0].endswith("_dagger"):
        return labels
    if not demo["obs_spec"].get("prev_action", False):
        raise ConfigError("runner.replay_from", f"{demo['expert']}/{demo['episode_id']}: a DAgger "
                          "file without the previous-action feature cannot be replayed")
    prev = np.asarray(demo["state"])[:, -N_ACTIONS:]
    out = labels.copy()
    out[:-1] = prev[1:].argmax(axis=1)
    ended_early = max_steps is None or len(labels) < max_steps
    out[-1] = int(Action.STOP) if ended_early else labels[-1]
    return out


class DaggerDriver(BaseAgent):
    """DAgger's data collection as an agent: the ``learner`` (an ``agent=rl`` policy) drives
    and the ``expert`` labels. Both see every percept (the expert keeps its own map along the
    learner's path); each step executes the learner's action, or with probability ``mix`` the
    expert's, and :attr:`last_label` is the expert's choice there."""

    def __init__(self, expert, learner, mix: float):
        self.expert, self.learner, self.mix = expert, learner, float(mix)
        self.uses_maps = bool(expert.uses_maps)
        self.name = f"{expert.name}_dagger"
        self._rng = np.random.default_rng(0)
        self.last_label: int | None = None
        self.last_info = None

    def seed(self, seed: int) -> None:
        for a in (self.expert, self.learner):
            a.seed(seed)
        self._rng = np.random.default_rng(seed + 1)

    def reset(self, task, camera) -> None:
        self.expert.reset(task, camera)
        self.learner.reset(task, camera)
        self.last_label = None

    def act(self, percept):
        label = self.expert.act(percept)
        mine = self.learner.act(percept)
        action = label if self._rng.random() < self.mix else mine
        self.learner._prev_action = int(action)  # the learner observes what was executed
        self.last_label = int(label)
        self.last_info = self.expert.last_info
        return action
