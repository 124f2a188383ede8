"""Rewards of every setting, hand-computed from paper Table III and eq. 8-11, for built states."""

import pytest
import torch

from lf_torchrl.env.config import reward_case
from lf_torchrl.env.rewards import boundary_penalty, capture_rewards
from scenes import place, still_env, zero_actions

PREY = (0.0, 0.0)
TOUCH = 0.1  # < 0.075 + 0.05: a capture
FAR = [(0.6, 0.6), (-0.6, 0.6), (0.6, -0.6)]

# (leader, [follower 0, 1, 2]) for: leader alone catches; follower 0 alone; leader + followers 0 and 1.
EXPECTED = {
    "case1": {"leader": (5, [5, 5, 5]), "follower": (5, [5, 5, 5]), "three": (15, [15, 15, 15])},
    "case2": {"leader": (3, [0, 0, 0]), "follower": (4, [4, 2, 2]), "three": (11, [6, 6, 4])},
    "case3": {"leader": (6, [0, 0, 0]), "follower": (4, [4, 4, 4]), "three": (14, [8, 8, 8])},
    "noncom": {"leader": (5, [5, 5, 5]), "follower": (5, [5, 5, 5]), "three": (15, [15, 15, 15])},
}


def _rewards(reward, leader, followers):
    env = still_env(reward)
    place(env, leader, followers, PREY)
    out = env.step(zero_actions(env))["next"]
    assert torch.equal(env.positions[0, 4], torch.tensor(PREY))  # the built state stayed put
    return out["leader", "reward"][0, 0, 0].item(), out["followers", "reward"][0, :, 0].tolist(), out


@pytest.mark.parametrize("case", sorted(EXPECTED))
def test_capture_payments(case: str) -> None:
    scenes = {
        "leader": ((TOUCH, 0.0), FAR),
        "follower": ((0.6, 0.0), [(0.0, TOUCH), FAR[1], FAR[2]]),
        "three": ((TOUCH, 0.0), [(0.0, TOUCH), (-TOUCH, 0.0), FAR[2]]),
    }
    for scene, (leader, followers) in scenes.items():
        r_leader, r_followers, out = _rewards(case, leader, followers)
        assert (r_leader, r_followers) == EXPECTED[case][scene], scene
    captured = out["followers", "captured"][0, :, 0].tolist()
    assert captured == [True, True, False] and out["leader", "captured"].item()


def test_case3_prose_reading_of_other_follower() -> None:
    """`reward.follower_other=2` gives the prose's "same as Case 2" for a follower paid for another's catch."""
    case = reward_case("case3")
    case.follower_other = 2.0
    _, r_followers, _ = _rewards(case, (0.6, 0.0), [(0.0, TOUCH), FAR[1], FAR[2]])
    assert r_followers == [4, 2, 2]


def test_no_capture_no_reward_inside_the_field() -> None:
    r_leader, r_followers, _ = _rewards("case1", (0.5, 0.0), FAR)
    assert (r_leader, r_followers) == (0, [0, 0, 0])


def test_boundary_penalty_out_of_the_field() -> None:
    """P = 10 * (max(0, |x| - 0.9) + max(0, |y| - 0.9)), charged to each agent for its own position."""
    r_leader, r_followers, _ = _rewards("case1", (1.2, -0.95), [(0.89, 0.89), (-1.0, 0.0), (0.6, 0.6)])
    assert r_leader == pytest.approx(-3.5, abs=1e-5)
    assert r_followers == pytest.approx([0.0, -1.0, 0.0], abs=1e-5)


def test_penalty_and_payments_as_functions() -> None:
    pos = torch.tensor([[1.2, 0.0, -0.5], [-0.95, 0.91, 2.0]])  # [2, 3]: x row, y row
    assert boundary_penalty(pos, 0.9, 10.0).tolist() == pytest.approx([3.5, 0.1, 11.0], abs=1e-5)
    leader, followers = capture_rewards(
        torch.tensor([[1.0]]), torch.tensor([[1.0], [0.0], [1.0]]), reward_case("case2")
    )
    assert leader.item() == 3 + 2 * 4
    assert followers.flatten().tolist() == [4 + 2, 2 * 2, 4 + 2]


def test_unknown_reward_case_is_refused() -> None:
    with pytest.raises(ValueError, match=r"reward='case9'.*case1"):
        still_env("case9")
