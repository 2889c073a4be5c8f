"""Behaviour cloning of the recurrent RL policy on expert demonstrations (``runner=train_rl``).

The policy is sb3-contrib's ``RecurrentActorCriticPolicy`` (:func:`polo.rl.policy.policy_kwargs`);
cloning trains its actor side only (features extractor, actor LSTM, actor MLP, action head) with
a cross-entropy loss on the expert's action at every step of whole demonstration episodes. The
LSTM runs over each episode from its first step, in chunks of ``seq_len`` steps with the hidden
state carried (and detached) from chunk to chunk: truncated back-propagation through time, the
same state the policy keeps when it acts. Episodes are padded to the longest of their batch and
padded steps are masked out of the loss.

Written here rather than with the ``imitation`` library: its BC trainer is for feed-forward SB3
policies (one observation -> one action), not for a recurrent policy whose state has to be carried
through an episode.

``stop_weight`` up-weights the one STOP per episode: it is 1 action in a few hundred, and a policy
that samples its actions needs a STOP probability that is near zero until the goal is in reach.
``failed="no_stop"`` also clones the unsuccessful demonstrations, minus their final (wrong) STOP:
how an expert explores is worth learning even when its episode ends badly.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from polo.errors import ConfigError, check_choice, check_int, check_range
from polo.types import Action


@dataclass(frozen=True)
class BCParams:
    """Behaviour-cloning settings (``runner.bc.<field>``).

    Args:
        epochs: passes over the training episodes.
        learning_rate: Adam's learning rate.
        batch_episodes: episodes per gradient batch.
        seq_len: steps per truncated-BPTT chunk.
        stop_weight: weight of the STOP class in the cross-entropy (the others weigh 1).
        val_fraction: share of the episodes held out (by a hash of the episode id) to pick the
            best epoch by validation loss.
        failed: "skip" the unsuccessful demonstrations, or clone them "no_stop" (all steps but a
            final STOP).
        failed_weight: with ``failed="no_stop"``, the loss weight of a step of an unsuccessful
            demonstration (a successful one's weigh 1): most expert steps are in failed
            searches, and the approach + STOP that ends a success is what the policy lacks.
        max_grad_norm: gradient clipping.
    """

    epochs: int
    learning_rate: float
    batch_episodes: int
    seq_len: int
    stop_weight: float
    val_fraction: float
    failed: str
    max_grad_norm: float
    failed_weight: float = 1.0

    def __post_init__(self) -> None:
        k = "runner.bc."
        for name in ("epochs", "batch_episodes", "seq_len"):
            object.__setattr__(self, name, check_int(k + name, getattr(self, name), 1))
        check_range(k + "learning_rate", self.learning_rate, 0, lo_open=True)
        check_range(k + "stop_weight", self.stop_weight, 0, lo_open=True)
        check_range(k + "val_fraction", self.val_fraction, 0, 0.9)
        check_choice(k + "failed", self.failed, ("skip", "no_stop"))
        check_range(k + "max_grad_norm", self.max_grad_norm, 0, lo_open=True)
        check_range(k + "failed_weight", self.failed_weight, 0, 1, lo_open=True)
        for name in ("learning_rate", "stop_weight", "val_fraction", "max_grad_norm",
                     "failed_weight"):
            object.__setattr__(self, name, float(getattr(self, name)))


def select_episodes(demos: Sequence[dict], failed: str, failed_weight: float = 1.0) -> list[dict]:
    """The demonstrations to clone, each with a ``weight_mask`` [T] (the loss weight of each
    step: 1, ``failed_weight`` in an unsuccessful demonstration, 0 = not in the loss)."""
    out = []
    for d in demos:
        mask = np.ones(int(d["steps"]), dtype=np.float32)
        if not d["success"]:
            if failed == "skip":
                continue
            mask *= np.float32(failed_weight)
            if len(mask) and int(d["action"][-1]) == int(Action.STOP):
                mask[-1] = 0.0
        if mask.sum() > 0:
            out.append({**d, "weight_mask": mask})
    return out


def split_episodes(demos: Sequence[dict], val_fraction: float) -> tuple[list[dict], list[dict]]:
    """(train, val) by a stable hash of (expert, episode id): the same split on every machine."""
    train, val = [], []
    for d in demos:
        h = zlib.crc32(f"{d['expert']}/{d['episode_id']}".encode()) / 2**32
        (val if h < val_fraction else train).append(d)
    if not train:
        raise ConfigError("runner.bc.val_fraction", "leaves no training episodes")
    return train, val


def _batch(episodes: Sequence[dict]):
    """Padded arrays of a batch: image [B, T, ...], state [B, T, S], action [B, T], mask [B, T]."""
    t_max = max(int(e["steps"]) for e in episodes)
    b = len(episodes)
    img = np.zeros((b, t_max, *episodes[0]["image"].shape[1:]), dtype=np.float32)
    state = np.zeros((b, t_max, episodes[0]["state"].shape[1]), dtype=np.float32)
    action = np.zeros((b, t_max), dtype=np.int64)
    mask = np.zeros((b, t_max), dtype=np.float32)
    for i, e in enumerate(episodes):
        t = int(e["steps"])
        img[i, :t], state[i, :t], action[i, :t] = e["image"], e["state"], e["action"]
        mask[i, :t] = e["weight_mask"]
    return img, state, action, mask


def actor_parameters(policy) -> list:
    """The parameters behaviour cloning trains (and PPO's critic warm-up freezes)."""
    modules = [policy.pi_features_extractor, policy.lstm_actor, policy.mlp_extractor.policy_net,
               policy.action_net]
    seen, params = set(), []
    for m in modules:
        for p in m.parameters():
            if id(p) not in seen:
                seen.add(id(p))
                params.append(p)
    return params


def _episode_logits(policy, img, state, seq_len: int, train: bool, step_fn=None):
    """Run the actor over padded episodes chunk by chunk; yields (t0, t1, logits [B, L, A])."""
    import torch
    from stable_baselines3.common.policies import BaseModel

    b, t_max = img.shape[:2]
    lstm = policy.lstm_actor
    h = torch.zeros(lstm.num_layers, b, lstm.hidden_size)
    c = torch.zeros_like(h)
    for t0 in range(0, t_max, seq_len):
        t1 = min(t0 + seq_len, t_max)
        n = t1 - t0
        obs = {"image": torch.from_numpy(img[:, t0:t1].reshape(b * n, *img.shape[2:])),
               "state": torch.from_numpy(state[:, t0:t1].reshape(b * n, state.shape[2]))}
        with torch.set_grad_enabled(train):
            feats = BaseModel.extract_features(policy, obs, policy.pi_features_extractor)
            feats = feats.reshape(b, n, -1).transpose(0, 1)
            out, (h, c) = lstm(feats, (h, c))
            latent = policy.mlp_extractor.forward_actor(out.transpose(0, 1).reshape(b * n, -1))
            logits = policy.action_net(latent).reshape(b, n, -1)
        yield t0, t1, logits
        h, c = h.detach(), c.detach()


def _step_losses(logits, action, weights):
    """Weighted cross-entropy of every step: [B, L] from logits [B, L, A] and actions [B, L]."""
    import torch

    return torch.nn.functional.cross_entropy(logits.reshape(-1, logits.shape[-1]),
                                             action.reshape(-1), weight=weights,
                                             reduction="none").reshape(action.shape)


def evaluate(policy, episodes: Sequence[dict], params: BCParams) -> dict:
    """Masked loss, accuracy and STOP recall / false-STOP rate of the argmax over ``episodes``."""
    import torch

    weights = _class_weights(policy, params)
    tot = {"loss": 0.0, "n": 0.0, "correct": 0.0, "stop_true": 0.0, "stop_hit": 0.0,
           "stop_false": 0.0, "nonstop": 0.0}
    policy.set_training_mode(False)
    for i in range(0, len(episodes), params.batch_episodes):
        img, state, action, mask = _batch(episodes[i:i + params.batch_episodes])
        for t0, t1, logits in _episode_logits(policy, img, state, params.seq_len, train=False):
            a = torch.from_numpy(action[:, t0:t1])
            m = torch.from_numpy(mask[:, t0:t1])
            ce = _step_losses(logits, a, weights)
            pred = logits.argmax(-1)
            is_stop = (a == int(Action.STOP)).float() * m
            tot["loss"] += float((ce * m).sum())
            tot["n"] += float(m.sum())
            tot["correct"] += float(((pred == a).float() * m).sum())
            tot["stop_true"] += float(is_stop.sum())
            tot["stop_hit"] += float(((pred == int(Action.STOP)).float() * is_stop).sum())
            nonstop = (a != int(Action.STOP)).float() * m
            tot["nonstop"] += float(nonstop.sum())
            tot["stop_false"] += float(((pred == int(Action.STOP)).float() * nonstop).sum())
    n = max(tot["n"], 1.0)
    return {
        "loss": tot["loss"] / n,
        "accuracy": tot["correct"] / n,
        "stop_recall": tot["stop_hit"] / tot["stop_true"] if tot["stop_true"] else math.nan,
        "false_stop_rate": tot["stop_false"] / tot["nonstop"] if tot["nonstop"] else math.nan,
        "steps": int(tot["n"]),
    }


def _class_weights(policy, params: BCParams):
    import torch

    w = torch.ones(policy.action_space.n)
    w[int(Action.STOP)] = params.stop_weight
    return w


def behaviour_clone(
    policy,
    demos: Sequence[dict],
    params: BCParams,
    *,
    seed: int,
    on_epoch: Callable[[dict], None] | None = None,
    progress: bool = False,
) -> dict:
    """Clone ``demos`` (dicts of :func:`polo.rl.demos.read_demo`) into ``policy``'s actor.

    The actor ends with the weights of the epoch with the lowest validation loss (the last epoch
    without a validation split). ``on_epoch`` receives one row per epoch (train loss, the
    validation metrics of :func:`evaluate`). Returns a summary: episodes and steps used, the best
    epoch and its validation metrics.
    """
    import copy

    import torch
    from tqdm.auto import tqdm

    episodes = select_episodes(demos, params.failed, params.failed_weight)
    if not episodes:
        raise ConfigError("runner.bc.demos_dir", "holds no demonstrations to clone (no successful "
                          "episodes; set runner.bc.failed=no_stop to use the others)")
    train, val = split_episodes(episodes, params.val_fraction)
    rng = np.random.default_rng(seed)
    torch.manual_seed(seed)
    # SB3 initialises the action head with gain 0.01 (near-uniform first actions for PPO), which
    # also scales every gradient reaching the LSTM and the features by 0.01: cloning then sits on
    # the constant-marginal plateau for epochs. A unit-gain head starts it learning at once.
    torch.nn.init.orthogonal_(policy.action_net.weight, gain=1.0)
    torch.nn.init.zeros_(policy.action_net.bias)
    actor = actor_parameters(policy)
    opt = torch.optim.Adam(actor, lr=params.learning_rate)
    weights = _class_weights(policy, params)
    best, best_state, best_row = math.inf, None, None
    n_steps = int(sum(e["weight_mask"].sum() for e in train))
    bar = tqdm(total=params.epochs, desc="behaviour cloning", unit="epoch", disable=not progress,
               dynamic_ncols=True)
    for epoch in range(1, params.epochs + 1):
        policy.set_training_mode(True)
        order = rng.permutation(len(train))
        loss_sum, w_sum = 0.0, 0.0
        for i in range(0, len(order), params.batch_episodes):
            batch = [train[j] for j in order[i:i + params.batch_episodes]]
            img, state, action, mask = _batch(batch)
            for t0, t1, logits in _episode_logits(policy, img, state, params.seq_len, True):
                a = torch.from_numpy(action[:, t0:t1])
                m = torch.from_numpy(mask[:, t0:t1])
                if float(m.sum()) == 0:
                    continue
                ce = _step_losses(logits, a, weights)
                loss = (ce * m).sum() / m.sum()
                opt.zero_grad()
                loss.backward()
                torch.nn.utils.clip_grad_norm_(actor, params.max_grad_norm)
                opt.step()
                loss_sum += loss.item() * float(m.sum())
                w_sum += float(m.sum())
        row = {"epoch": epoch, "bc/train_loss": loss_sum / max(w_sum, 1.0)}
        if val:
            row.update({f"bc/val_{k}": v for k, v in evaluate(policy, val, params).items()})
        score = row.get("bc/val_loss", -epoch)
        if score < best:
            best, best_row = score, row
            best_state = copy.deepcopy(policy.state_dict())
        if on_epoch is not None:
            on_epoch(row)
        bar.update(1)
        bar.set_postfix(loss=f"{row['bc/train_loss']:.3f}",
                        val=f"{row.get('bc/val_loss', math.nan):.3f}")
    bar.close()
    if best_state is not None:
        policy.load_state_dict(best_state)
    policy.set_training_mode(False)
    return {
        "bc_episodes": len(train),
        "bc_val_episodes": len(val),
        "bc_steps": n_steps,
        "bc_demo_env_steps": int(sum(int(e["steps"]) for e in train)),
        "bc_best_epoch": best_row["epoch"],
        **{k: v for k, v in best_row.items() if k.startswith("bc/val_")},
    }


__all__ = ["BCParams", "actor_parameters", "behaviour_clone", "evaluate", "select_episodes",
           "split_episodes"]
