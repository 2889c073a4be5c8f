"""``agent=rl``: the end-to-end RL baseline (behaviour cloning + PPO, recurrent policy).

Rebuilds the training environment's observation (:func:`polo.rl.obs.build_observation`, the same
function) from the percept, its own record of the start pose and its step count, and asks the
policy for an action; a recurrent policy's LSTM state is carried from step to step and reset at
every episode. No maps, no ground truth.
"""

from __future__ import annotations

import numpy as np

from polo.types import Action, AgentInfo, BaseAgent, CameraSpec, Percept, Pose, Task


class RLAgent(BaseAgent):
    """A trained policy acting on depth + goal mask + GPS/compass.

    Args:
        name: label of the agent in results.
        policy_path: SB3 policy zip written by ``runner=train_rl`` (recurrent or memory-less);
            None = the packaged one (``polo/assets/rl/policy.zip``).
        deterministic: take the most probable action (else sample, seeded per episode).
        stop_threshold: "policy" = the STOP rule stored with the policy by its training
            (``runner.stop_threshold``); a number in (0, 1]: STOP exactly when its probability
            reaches it, the move sampled among the others; None = STOP sampled like any action
            (:func:`polo.rl.policy.choose_action`).
        device: torch device of the policy.
        num_threads: torch intra-op threads (None: leave torch's setting alone); a process-wide
            torch setting, as the POLoNet scorer's.
    """

    def __init__(
        self,
        *,
        name: str,
        policy_path: str | None,
        deterministic: bool,
        stop_threshold: float | str | None,
        device: str,
        num_threads: int | None,
    ):
        import torch

        from polo.errors import check_choice, check_range
        from polo.rl.policy import DEFAULT_POLICY, PolicyActor, load_policy_file

        check_choice("agent.device", str(device).split(":")[0], ("cpu", "cuda", "mps"))
        if num_threads is not None:
            check_range("agent.num_threads", num_threads, 1)
            torch.set_num_threads(int(num_threads))
        self.name = name
        self.policy_path = str(policy_path or DEFAULT_POLICY)
        self.model, self.spec, digest = load_policy_file(self.policy_path, device=device)
        self.loaded_files = {"agent.policy_path": digest}  # the run's identity
        self.actor = PolicyActor(self.model, deterministic=deterministic,
                                 stop_threshold=stop_threshold)
        self.recurrent = self.actor.recurrent
        self._task: Task | None = None
        self._start: Pose | None = None
        self._steps = 0
        self._prev_action: int | None = None
        self.last_info: AgentInfo | None = None

    def seed(self, seed: int) -> None:
        self.actor.reset(seed)

    def reset(self, task: Task, camera: CameraSpec) -> None:
        self._task = task
        self._start = None
        self._steps = 0
        self._prev_action: int | None = None
        self.actor.reset()
        self.last_info = AgentInfo(mode="rl")

    def observation(self, percept: Percept) -> dict[str, np.ndarray]:
        """The policy input for ``percept`` (the env's observation at the same step)."""
        from polo.rl.obs import build_observation

        if self._task is None:
            raise RuntimeError("RLAgent.act called before reset")
        if self._start is None:
            self._start = percept.obs.pose
        return build_observation(
            self.spec,
            percept.obs,
            percept.detection,
            start=self._start,
            step=self._steps,
            goal_category=self._task.goal_category,
            prev_action=self._prev_action,
        )

    def act(self, percept: Percept) -> Action:
        action = self.actor.act(self.observation(percept))
        self._steps += 1
        self._prev_action = action
        self.last_info = AgentInfo(mode="stop" if action == Action.STOP else "rl")
        return Action(action)
