"""Pinned fingerprints of the simulator: the same seeds must keep giving the same houses, episodes
and motion. A refactor that changes one of these changes recorded results; update the pins only
for an intended change of behaviour (and say so in the commit)."""

from __future__ import annotations

import hashlib

import pytest

from polo.testing import make_sim
from polo.types import Action, Pose


def _sha(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@pytest.fixture(scope="module")
def sim():
    return make_sim(["sim.backend=raycast", "sim.camera.width=8", "sim.camera.height=6"])


def test_house_is_pinned(sim) -> None:
    house = sim.house_for_seed(0)
    assert _sha(house.mjcf) == "a6e3e292340f3f93"  # camera pose / FOV left to sim.camera
    assert _sha(repr(house.instances)) == "3d89ad559ce54271"
    assert _sha(repr((house.rooms, house.doors))) == "6b37e47d0d1699f2"


def test_episodes_are_pinned(sim) -> None:
    val = sim.episodes("val", 3)
    assert [(e.episode_id, e.goal_category, e.receptacle_category) for e in val] == [
        ("val_h20000_e000", "vase", "dresser"),
        ("val_h20000_e001", "cellphone", "nightstand"),
        ("val_h20000_e002", "book", "bed"),
    ]
    assert _sha(repr(val)) == "644456863b37cfcb"
    assert _sha(repr(sim.episodes("test", 2))) == "6c33e7933b9503d5"


def test_motion_is_pinned(sim) -> None:
    sim.reset(sim.episodes("val", 1)[0])
    poses = [sim.step(Action(a)).pose for a in [1, 1, 2, 1, 1, 3, 1, 1, 1, 1, 2, 1, 1, 1]]
    assert poses[-1] == Pose(x=4.390603692046562, y=2.3924553198135667, yaw=-2.2174334967608944)
    assert _sha(repr(poses)) == "a87de2981f0e2399"
