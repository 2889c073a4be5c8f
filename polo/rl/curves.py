"""The RL baseline's learning curve from its ``train_log.jsonl`` (``runner=train_rl``)."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path


def read_train_log(path: Path) -> list[dict]:
    rows = []
    if path.exists():
        for line in path.read_text().splitlines():
            try:
                rows.append(json.loads(line))
            except ValueError:
                continue  # a torn last line after a crash
    return rows


def plot_training_curve(log_path: str | Path, out_path: str | Path, title: str = "",
                        others: Mapping[str, str | Path] | None = None,
                        label: str = "") -> None:
    """The learning curve against environment steps, BC and PPO phases marked.

    Top: success on the evaluation episodes (``eval`` rows) and the training episodes' success
    (last 100). Bottom: mean episode reward, evaluation and training. Environment steps count the
    demonstrations' steps (the experts' episodes the cloning learned from) and then PPO's.
    ``others``: label -> log of another run from the same start (e.g. another PPO setting),
    whose evaluations are drawn dashed beside this run's (``label`` names this run's).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = read_train_log(Path(log_path))
    bc_steps = max((int(r.get("bc_demo_env_steps", 0)) for r in rows if r.get("phase") == "bc"),
                   default=0)

    def x(r):
        return r.get("env_steps", bc_steps + int(r.get("timesteps", 0)))

    train = [r for r in rows if r.get("train/ep_rew_mean") is not None]
    evals = sorted((r for r in rows if r.get("eval/success") is not None), key=x)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7.0, 5.6), dpi=120, sharex=True)
    for ax in (ax1, ax2):
        if bc_steps:
            ax.axvspan(0, bc_steps, color="tab:green", alpha=0.08)
        ax.grid(alpha=0.3)
    if bc_steps:
        ax1.text(bc_steps / 2, 1.0, "behaviour cloning\n(demonstration steps)", ha="center",
                 va="top", fontsize=8, transform=ax1.get_xaxis_transform())
        ax1.axvline(bc_steps, color="tab:green", lw=0.8)
        ax2.axvline(bc_steps, color="tab:green", lw=0.8)
    warm = max((int(r.get("critic_warmup_steps", 0)) for r in rows), default=0)
    if warm:
        for ax in (ax1, ax2):
            ax.axvspan(bc_steps, bc_steps + warm, color="tab:gray", alpha=0.10)
        ax1.text(bc_steps + warm / 2, 0.86, "critic\nwarm-up", ha="center", va="top", fontsize=7,
                 transform=ax1.get_xaxis_transform())
    if evals:
        n = evals[-1].get("eval/episodes", "")
        ax1.plot([x(r) for r in evals], [100 * r["eval/success"] for r in evals], "o-",
                 color="tab:red", label=f"eval success ({evals[0].get('eval/split', 'val')}, "
                 f"{n} episodes)")
        ax2.plot([x(r) for r in evals], [r["eval/reward"] for r in evals], "o-", color="tab:red",
                 label="eval episode reward" + (f" ({label})" if label else ""))
        if label:
            ax1.lines[-1].set_label(ax1.lines[-1].get_label() + f": {label}")
    for (name, other), color in zip((others or {}).items(), ("tab:purple", "tab:brown",
                                                              "tab:pink"), strict=False):
        o_rows = read_train_log(Path(other))
        o_bc = max((int(r.get("bc_demo_env_steps", 0)) for r in o_rows
                    if r.get("phase") == "bc"), default=0)
        o_ev = sorted((r for r in o_rows if r.get("eval/success") is not None),
                      key=lambda r: r.get("env_steps", o_bc + int(r.get("timesteps", 0))))
        xs = [r.get("env_steps", o_bc + int(r.get("timesteps", 0))) for r in o_ev]
        ax1.plot(xs, [100 * r["eval/success"] for r in o_ev], "s--", color=color,
                 label=f"eval success: {name}")
        ax2.plot(xs, [r["eval/reward"] for r in o_ev], "s--", color=color,
                 label=f"eval episode reward ({name})")
    if train:
        ax1.plot([x(r) for r in train], [100 * (r["train/success"] or 0.0) for r in train],
                 color="tab:orange", alpha=0.8, label="training success (last 100 episodes)")
        ax2.plot([x(r) for r in train], [r["train/ep_rew_mean"] for r in train],
                 color="tab:blue", alpha=0.8, label="training episode reward (last 100)")
    ax1.set_ylabel("success (%)")
    ax1.set_ylim(bottom=0)
    ax2.set_ylabel("episode reward")
    ax2.set_xlabel("environment steps (demonstrations, then PPO)")
    for ax in (ax1, ax2):
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="lower right")
    ax1.set_title(title or "RL baseline on polo/ObjectNav-v0: behaviour cloning, then PPO")
    fig.tight_layout()
    fig.savefig(out_path)
    plt.close(fig)
