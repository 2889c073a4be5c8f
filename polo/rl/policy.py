"""The RL policy's feature extractor and the policy file's load/save helpers.

A small CNN for the ``[2, 32, 24]`` depth + goal-mask image (SB3's NatureCNN needs >= 36 px) and
an MLP for the state vector; their features are concatenated. The shipped policy is recurrent
(sb3-contrib's ``RecurrentPPO``, ``MultiInputLstmPolicy``): the features feed an LSTM on the actor
side and another on the critic side, each with its own feature extractor, so PPO's value loss
never moves the features that behaviour cloning trained. Memory-less PPO policy files (the
previous baseline) still load.
"""

from __future__ import annotations

import io
import zipfile
from pathlib import Path

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from polo.errors import CheckpointError
from polo.provenance import file_digest
from polo.rl.obs import ObsSpec, observation_space

TRAIN_COMMAND = "python run.py runner=train_rl"
DEFAULT_POLICY = str(Path(__file__).resolve().parent.parent / "assets" / "rl" / "policy.zip")
SPEC_ATTRIBUTE = "polo_obs_spec"  # model attribute saved in the SB3 zip with the obs spec
STOP_ATTRIBUTE = "polo_stop_threshold"  # ... with the policy's STOP rule (choose_action)


class ObjectNavExtractor(BaseFeaturesExtractor):
    """Features for the ``{"image", "state"}`` observation of :mod:`polo.rl.obs`."""

    def __init__(
        self, observation_space: spaces.Dict, cnn_features: int = 128, state_features: int = 64
    ):
        super().__init__(observation_space, features_dim=cnn_features + state_features)
        c, h, w = observation_space["image"].shape
        self.cnn = nn.Sequential(
            nn.Conv2d(c, 16, kernel_size=5, stride=2, padding=2),
            nn.ReLU(),
            nn.Conv2d(16, 32, kernel_size=3, stride=2, padding=1),
            nn.ReLU(),
            nn.Conv2d(32, 32, kernel_size=3, stride=2, padding=1),
            nn.ReLU(),
            nn.Flatten(),
        )
        with torch.no_grad():
            n_flat = self.cnn(torch.zeros(1, c, h, w)).shape[1]
        self.cnn_head = nn.Sequential(nn.Linear(n_flat, cnn_features), nn.ReLU())
        n_state = observation_space["state"].shape[0]
        self.state_mlp = nn.Sequential(nn.Linear(n_state, state_features), nn.ReLU())

    def forward(self, observations: dict[str, torch.Tensor]) -> torch.Tensor:
        img = self.cnn_head(self.cnn(observations["image"]))
        return torch.cat([img, self.state_mlp(observations["state"])], dim=1)


ALGORITHMS = ("recurrent_ppo", "ppo")


def policy_kwargs(algo: str = "recurrent_ppo", lstm_hidden_size: int = 128) -> dict:
    """SB3 ``policy_kwargs`` of the policy ``algo`` trains (see :data:`ALGORITHMS`)."""
    kw = {
        "features_extractor_class": ObjectNavExtractor,
        "net_arch": {"pi": [64], "vf": [64]},
    }
    if algo == "recurrent_ppo":
        kw.update(lstm_hidden_size=int(lstm_hidden_size), n_lstm_layers=1, shared_lstm=False,
                  enable_critic_lstm=True, share_features_extractor=False)
    return kw


def algorithm_class(algo: str):
    """The SB3 algorithm class of ``algo``."""
    if algo == "recurrent_ppo":
        from sb3_contrib import RecurrentPPO

        return RecurrentPPO
    if algo == "ppo":
        from stable_baselines3 import PPO

        return PPO
    raise ValueError(f"unknown RL algorithm {algo!r}; expected one of {ALGORITHMS}")


def zip_data(path) -> dict:
    """The ``data`` record SB3 saves in a model zip (class names, timesteps, attributes)."""
    import json

    with zipfile.ZipFile(path) as z:
        return json.loads(z.read("data"))


def policy_algorithm(path) -> str:
    """Which algorithm wrote the SB3 zip at ``path`` (from its saved policy class's module)."""
    data = zip_data(path)
    module = str(data.get("policy_class", {}).get("__module__", ""))
    return "recurrent_ppo" if module.startswith("sb3_contrib") else "ppo"


def is_recurrent(model) -> bool:
    return hasattr(model.policy, "lstm_actor")


def load_policy(path: str | Path, *, device: str = "cpu", env=None):
    """Load a policy file written by ``runner=train_rl`` (recurrent or memory-less PPO);
    returns ``(model, ObsSpec)`` (:func:`load_policy_file` with the file's digest too)."""
    model, spec, _ = load_policy_file(path, device=device, env=env)
    return model, spec


def load_policy_file(path: str | Path, *, device: str = "cpu", env=None):
    """:func:`load_policy`, returning ``(model, ObsSpec, digest)``: the digest of the bytes
    loaded (:func:`polo.provenance.file_digest`, part of a run's identity).

    Raises :class:`CheckpointError` (one line naming the file and the command that makes one)
    when the file is missing, corrupt, or not a POLo RL policy.
    """
    path = Path(path)
    hint = f"train one with: {TRAIN_COMMAND} (then set agent.policy_path)"
    if not path.is_file():
        raise CheckpointError(f"RL policy not found: {path}; {hint}")
    try:
        data = path.read_bytes()  # loaded from these bytes, which the run's identity hashes
        if not zipfile.is_zipfile(io.BytesIO(data)):
            raise ValueError("not a zip archive")
        model = algorithm_class(policy_algorithm(io.BytesIO(data))).load(
            io.BytesIO(data), env=env, device=device)
    except Exception as exc:  # noqa: BLE001 - any failure to load is a bad file
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise CheckpointError(f"corrupt RL policy {path} ({msg}); {hint}") from None
    raw = getattr(model, SPEC_ATTRIBUTE, None)
    if not isinstance(raw, dict):
        raise CheckpointError(f"{path} is not a POLo RL policy (no observation spec); {hint}")
    try:
        spec = ObsSpec.from_dict(raw)
    except Exception as exc:  # noqa: BLE001
        raise CheckpointError(f"{path}: bad observation spec ({exc}); {hint}") from None
    if model.observation_space != observation_space(spec):
        raise CheckpointError(f"{path}: observation space does not match its spec; {hint}")
    return model, spec, file_digest(data)


def choose_action(probs: np.ndarray, rng: np.random.Generator, *, deterministic: bool,
                  stop_threshold: float | None) -> int:
    """An action from the policy's probabilities ``probs`` [A].

    ``stop_threshold`` None: sample (or with ``deterministic`` take the argmax over) every action.
    Otherwise STOP is chosen exactly when its probability reaches the threshold, and the move is
    sampled (or argmax-ed) among the other actions: a sampled STOP would otherwise end episodes
    at random, since a small STOP probability at each of 1,250 steps adds up.
    """
    from polo.types import Action

    p = np.asarray(probs, dtype=np.float64)
    stop = int(Action.STOP)
    if stop_threshold is not None:
        if p[stop] >= stop_threshold:
            return stop
        p = p.copy()
        p[stop] = 0.0
    if deterministic:
        return int(np.argmax(p))
    return int(rng.choice(len(p), p=p / p.sum()))


class PolicyActor:
    """Acts with a loaded policy one observation at a time, carrying a recurrent policy's LSTM
    state through the episode (:meth:`reset` starts a new one). Used by ``agent=rl`` and by the
    training runner's evaluation, so both act alike.

    Args:
        model: an SB3 model (:func:`load_policy`), recurrent or not.
        deterministic, stop_threshold: see :func:`choose_action`; ``stop_threshold="policy"``
            takes the rule stored in the policy file (``runner.stop_threshold`` of its training).
    """

    def __init__(self, model, *, deterministic: bool, stop_threshold: float | str | None):
        from polo.errors import ConfigError, check_range

        if stop_threshold == "policy":
            stop_threshold = getattr(model, STOP_ATTRIBUTE, None)
        elif isinstance(stop_threshold, str):
            raise ConfigError("agent.stop_threshold", f"{stop_threshold!r}: expected 'policy', "
                              "a number in (0, 1] or null")
        if stop_threshold is not None:
            check_range("agent.stop_threshold", stop_threshold, 0, 1, lo_open=True)
        self.model = model
        self.recurrent = is_recurrent(model)
        self.deterministic = bool(deterministic)
        self.stop_threshold = None if stop_threshold is None else float(stop_threshold)
        self.rng = np.random.default_rng(0)
        self._lstm = None

    def reset(self, seed: int | None = None) -> None:
        self._lstm = None
        if seed is not None:
            self.rng = np.random.default_rng(seed)

    def probabilities(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        """Action probabilities at ``observation``; a recurrent policy advances its state."""
        policy = self.model.policy
        obs_t, _ = policy.obs_to_tensor(observation)
        with torch.no_grad():
            if self.recurrent:
                start = self._lstm is None
                if start:
                    lstm = policy.lstm_actor
                    z = torch.zeros(lstm.num_layers, 1, lstm.hidden_size, device=policy.device)
                    self._lstm = (z, z.clone())
                dist, self._lstm = policy.get_distribution(
                    obs_t, self._lstm, torch.tensor([float(start)], device=policy.device))
            else:
                dist = policy.get_distribution(obs_t)
            probs = dist.distribution.probs
        return probs[0].cpu().numpy().astype(np.float64)

    def act(self, observation: dict[str, np.ndarray]) -> int:
        return choose_action(self.probabilities(observation), self.rng,
                             deterministic=self.deterministic, stop_threshold=self.stop_threshold)
