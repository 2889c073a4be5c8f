"""The RL baseline's observation, built in one place for the env and the agent.

An observation is a dict of two arrays:

* ``image`` float32 ``[C, H, W]`` in [0, 1]: channel 0 the depth image (planar metres / max depth,
  no return -> 1), channel 1 the detector's goal score ``s_goal`` and, with
  ``ObsSpec.receptacle``, channel 2 its receptacle score ``s_recp`` (the goal's receptacle
  category, as the paper's RL policy sees a receptacle mask); all downsampled from the camera
  image by area binning (mean for depth, max for the scores so a few-pixel detection of a
  small object survives the downsampling).
* ``state`` float32 ``[7 + C]``: GPS + compass relative to the episode start, in the start frame
  (forward and left offsets / ``position_scale``, sin and cos of the heading change), the fraction
  of the step budget used, the collision flag, the strongest goal score in the full-resolution
  image, a one-hot of the goal category over ``goal_categories`` and, with
  ``ObsSpec.prev_action``, a one-hot of the previous action (all zeros at the first step), as
  habitat's ObjectNav policies get it: a policy that samples its actions cannot otherwise tell
  what it just did, and experts act in runs (turn until aligned, then go).

The :class:`ObsSpec` is stored with a trained policy so that the agent rebuilds exactly the
observation the policy was trained on.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from polo.errors import ConfigError, check_range
from polo.types import Detection, Observation, Pose

# Goal object categories of the generated houses; the one-hot's order.
DEFAULT_GOAL_CATEGORIES: tuple[str, ...] = (
    "cup",
    "bowl",
    "apple",
    "teapot",
    "cellphone",
    "book",
    "bottle",
    "toy",
    "shoe",
    "vase",
)

STATE_FEATURES = (
    "forward",
    "left",
    "sin_dyaw",
    "cos_dyaw",
    "step_fraction",
    "collided",
    "max_goal_score",
)
N_ACTIONS = 4  # polo.types.Action
POSITION_CLIP = 3.0  # |offset| / position_scale is clipped here (30 m with the default scale)


@dataclass(frozen=True)
class ObsSpec:
    """How raw sensing becomes the policy's observation.

    Args:
        width, height: size of the downsampled images (the camera image is binned to this).
        max_depth: depth normaliser, metres (the camera's range); no return counts as max_depth.
        max_steps: step budget the step fraction is relative to (the training horizon).
        position_scale: metres per unit of the GPS features.
        goal_categories: categories of the goal one-hot, in order; others give all zeros.
        prev_action: append a one-hot of the previous action to the state.
        receptacle: add the detector's receptacle score as a third image channel.
    """

    width: int = 24
    height: int = 32
    max_depth: float = 10.0
    max_steps: int = 500
    position_scale: float = 10.0
    goal_categories: tuple[str, ...] = field(default=DEFAULT_GOAL_CATEGORIES)
    prev_action: bool = False
    receptacle: bool = False

    def __post_init__(self) -> None:
        check_range("rl.obs.width", self.width, 1)
        check_range("rl.obs.height", self.height, 1)
        check_range("rl.obs.max_depth", self.max_depth, 0, lo_open=True)
        check_range("rl.obs.max_steps", self.max_steps, 1)
        check_range("rl.obs.position_scale", self.position_scale, 0, lo_open=True)
        object.__setattr__(self, "goal_categories", tuple(self.goal_categories))
        object.__setattr__(self, "prev_action", bool(self.prev_action))
        object.__setattr__(self, "receptacle", bool(self.receptacle))
        if len(set(self.goal_categories)) != len(self.goal_categories):
            raise ConfigError("rl.obs.goal_categories", "categories must be unique")

    @property
    def channels(self) -> int:
        """Image channels: depth, goal score (and receptacle score)."""
        return 3 if self.receptacle else 2

    @property
    def state_size(self) -> int:
        return len(STATE_FEATURES) + len(self.goal_categories) + (N_ACTIONS if self.prev_action
                                                                 else 0)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["goal_categories"] = list(self.goal_categories)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> ObsSpec:
        return cls(
            **{**d, "goal_categories": tuple(d.get("goal_categories", DEFAULT_GOAL_CATEGORIES))}
        )


def observation_space(spec: ObsSpec):
    """The Gymnasium space of :func:`build_observation`'s output."""
    from gymnasium import spaces

    return spaces.Dict(
        {
            "image": spaces.Box(0.0, 1.0, (spec.channels, spec.height, spec.width),
                                dtype=np.float32),
            "state": spaces.Box(
                -POSITION_CLIP, POSITION_CLIP, (spec.state_size,), dtype=np.float32
            ),
        }
    )


def _bin_edges(n_in: int, n_out: int) -> np.ndarray:
    """Start index of each of ``n_out`` near-equal bins over ``n_in`` (every bin non-empty)."""
    if n_out >= n_in:
        return np.arange(n_in)
    return np.floor(np.arange(n_out) * (n_in / n_out)).astype(np.int64)


def downsample(image: np.ndarray, height: int, width: int, *, reduce: str) -> np.ndarray:
    """Area-bin ``image`` [H, W] to ``[height, width]`` with ``reduce`` = "mean" or "max".

    Sizes need not divide; an output larger than the input keeps the input size along that axis.
    """
    ufunc = np.add if reduce == "mean" else np.maximum
    ey, ex = _bin_edges(image.shape[0], height), _bin_edges(image.shape[1], width)
    out = ufunc.reduceat(ufunc.reduceat(image, ey, axis=0), ex, axis=1)
    if reduce == "mean":
        ny = np.diff(np.append(ey, image.shape[0]))
        nx = np.diff(np.append(ex, image.shape[1]))
        out = out / (ny[:, None] * nx[None, :])
    if out.shape != (height, width):  # upsampling: nearest-neighbour repeat
        iy = np.minimum(np.arange(height) * out.shape[0] // height, out.shape[0] - 1)
        ix = np.minimum(np.arange(width) * out.shape[1] // width, out.shape[1] - 1)
        out = out[iy][:, ix]
    return out


def relative_pose(start: Pose, pose: Pose) -> tuple[float, float, float]:
    """``pose`` in the frame of ``start``: (forward m, left m, heading change rad in (-pi, pi])."""
    dx, dy = pose.x - start.x, pose.y - start.y
    c, s = math.cos(start.yaw), math.sin(start.yaw)
    dyaw = math.atan2(math.sin(pose.yaw - start.yaw), math.cos(pose.yaw - start.yaw))
    return c * dx + s * dy, -s * dx + c * dy, dyaw


def build_observation(
    spec: ObsSpec,
    obs: Observation,
    detection: Detection,
    *,
    start: Pose,
    step: int,
    goal_category: str,
    prev_action: int | None = None,
) -> dict[str, np.ndarray]:
    """The policy input at one step (see the module docstring); ``step`` = actions taken so far,
    ``prev_action`` the last of them (None at the first step; read only with
    ``spec.prev_action``)."""
    depth = np.asarray(obs.depth, dtype=np.float32)
    depth = np.where(np.isfinite(depth), np.clip(depth, 0.0, spec.max_depth), spec.max_depth)
    depth = downsample(depth / spec.max_depth, spec.height, spec.width, reduce="mean")
    s_goal = np.clip(np.nan_to_num(np.asarray(detection.s_goal, dtype=np.float32)), 0.0, 1.0)
    channels = [depth, downsample(s_goal, spec.height, spec.width, reduce="max")]
    if spec.receptacle:
        s_recp = np.clip(np.nan_to_num(np.asarray(detection.s_recp, dtype=np.float32)), 0.0, 1.0)
        channels.append(downsample(s_recp, spec.height, spec.width, reduce="max"))
    image = np.clip(np.stack(channels), 0.0, 1.0).astype(np.float32)

    fwd, left, dyaw = relative_pose(start, obs.pose)
    one_hot = np.zeros(len(spec.goal_categories), dtype=np.float32)
    if goal_category in spec.goal_categories:
        one_hot[spec.goal_categories.index(goal_category)] = 1.0
    state = np.array(
        [
            fwd / spec.position_scale,
            left / spec.position_scale,
            math.sin(dyaw),
            math.cos(dyaw),
            min(step / spec.max_steps, 1.0),
            float(obs.collided),
            float(s_goal.max()) if s_goal.size else 0.0,
        ],
        dtype=np.float32,
    )
    parts = [state, one_hot]
    if spec.prev_action:
        parts.append(prev_action_one_hot(prev_action))
    state = np.clip(np.concatenate(parts), -POSITION_CLIP, POSITION_CLIP)
    return {"image": image, "state": state.astype(np.float32)}


def prev_action_one_hot(prev_action: int | None) -> np.ndarray:
    """float32 [N_ACTIONS]: one-hot of ``prev_action``; zeros for None (the first step)."""
    out = np.zeros(N_ACTIONS, dtype=np.float32)
    if prev_action is not None:
        out[int(prev_action)] = 1.0
    return out


def with_prev_action(states: np.ndarray, actions: np.ndarray) -> np.ndarray:
    """The states [T, S] of one episode recorded without ``prev_action``, with the one-hot of
    the previous action (from the episode's actions [T]) appended: what
    :func:`build_observation` returns with ``prev_action`` on."""
    t = len(actions)
    extra = np.zeros((t, N_ACTIONS), dtype=np.float32)
    if t > 1:
        extra[np.arange(1, t), np.asarray(actions[:-1], dtype=np.int64)] = 1.0
    return np.concatenate([np.asarray(states, dtype=np.float32), extra], axis=1)
