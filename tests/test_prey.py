"""The scripted prey: its chosen point, its push, and the curriculum's switch."""

import itertools

import numpy as np
import pytest
import torch

from lf_torchrl import LeaderFollowerEnv
from lf_torchrl.env import prey
from scenes import place, zero_actions


def _brute_force_choice(predators: np.ndarray, offset: float = 0.5) -> tuple[float, float]:
    """The nine-point rule written out plainly: the point farthest, in summed distance, from all predators."""
    best, best_sum = None, -1.0
    for x, y in itertools.product((-offset, 0.0, offset), repeat=2):
        total = sum(np.hypot(px - x, py - y) for px, py in predators)
        if total > best_sum:
            best, best_sum = (x, y), total
    return best


def test_escape_point_for_built_predators() -> None:
    cases = {
        ((0.6, 0.6), (0.5, 0.2), (0.2, 0.5), (0.4, 0.4)): (-0.5, -0.5),  # all up-right: flee down-left
        ((-0.7, 0.1), (-0.6, -0.2), (-0.8, 0.0), (-0.5, 0.1)): (0.5, -0.5),  # all left, a bit high: right, low
        ((0.3, 0.9), (0.2, 0.8), (0.1, 0.7), (0.2, 0.8)): (-0.5, -0.5),  # on top, right of centre: bottom-left
    }
    for predators, expected in cases.items():
        pred = torch.tensor(predators).T.unsqueeze(-1)  # [2, P, 1]
        target = prey.escape_target(pred, prey.waypoints(0.5))[:, 0]
        assert target.tolist() == pytest.approx(expected)
        assert tuple(target.tolist()) == pytest.approx(_brute_force_choice(np.array(predators)))


def test_escape_point_matches_the_rule_on_random_states() -> None:
    rng = np.random.default_rng(0)
    predators = rng.uniform(-1, 1, size=(200, 4, 2)).astype(np.float32)
    targets = prey.escape_target(torch.tensor(predators).permute(2, 1, 0), prey.waypoints(0.5)).T
    for pred, target in zip(predators, targets, strict=True):
        assert tuple(target.tolist()) == pytest.approx(_brute_force_choice(pred))


def test_prey_pushes_toward_its_point_with_full_force() -> None:
    """From rest, one MPE step gives the prey velocity accel * dt toward the chosen point."""
    env = LeaderFollowerEnv({"physics": {"contact_force": 0.0}}, curriculum=0, seed=0)
    place(env, (0.6, 0.6), [(0.5, 0.2), (0.2, 0.5), (0.4, 0.4)], (0.1, 0.0))
    env.step(zero_actions(env))
    direction = np.array([-0.6, -0.5]) / np.hypot(0.6, 0.5)  # toward (-0.5, -0.5)
    np.testing.assert_allclose(env.velocities[0, 4].numpy(), 4.0 * 0.1 * direction, rtol=1e-5)


def test_prey_rests_within_the_arrive_radius() -> None:
    env = LeaderFollowerEnv({"physics": {"contact_force": 0.0}}, curriculum=0, seed=0)
    place(env, (0.6, 0.6), [(0.5, 0.2), (0.2, 0.5), (0.4, 0.4)], (-0.47, -0.5))  # 0.03 from (-0.5, -0.5)
    env.step(zero_actions(env))
    assert torch.equal(env.velocities[0, 4], torch.zeros(2))


def _prey_velocity_after_one_step(env: LeaderFollowerEnv) -> torch.Tensor:
    """Velocity of every game's prey after one step from a built state: [B, 2]."""
    place(env, (0.6, 0.0), [(0.0, 0.3), (0.0, -0.6), (-0.6, 0.0)], (0.0, 0.0))
    env.step(zero_actions(env))
    return env.velocities[:, 4]


def test_curriculum_prey_seeks_the_nearest_predator() -> None:
    env = LeaderFollowerEnv({"physics": {"contact_force": 0.0}}, curriculum=1, seed=0)
    env.reset()
    velocity = _prey_velocity_after_one_step(env)[0]
    assert velocity.tolist() == pytest.approx([0.0, 0.4])  # toward the follower at (0, 0.3)


def test_curriculum_switches_at_the_exact_episode() -> None:
    """Episodes are counted over the batch: with 5 curriculum episodes and 3 games, the 6th episode escapes."""
    env = LeaderFollowerEnv({"physics": {"contact_force": 0.0}}, curriculum=5, num_envs=3, seed=0)
    env.reset()  # episodes 0, 1, 2
    assert env._in_curriculum.tolist() == [True, True, True]
    seeking = torch.tensor([0.0, 0.4])
    assert torch.allclose(_prey_velocity_after_one_step(env), seeking.expand(3, 2))
    env.reset(env.full_done_spec.zero().update({"_reset": torch.tensor([[True], [False], [True]])}))  # episodes 3, 4
    assert env._in_curriculum.tolist() == [True, True, True] and env.episodes_started == 5
    env.reset(env.full_done_spec.zero().update({"_reset": torch.tensor([[False], [True], [False]])}))  # episode 5
    assert env._in_curriculum.tolist() == [True, False, True]
    velocity = _prey_velocity_after_one_step(env)
    assert torch.allclose(velocity[0], seeking) and not torch.allclose(velocity[1], seeking)
    env.reset()  # episodes 6, 7, 8: the curriculum is over for good
    assert env._in_curriculum.tolist() == [False, False, False] and env._curriculum_over


def test_curriculum_off_means_escape_from_the_first_episode() -> None:
    env = LeaderFollowerEnv({"physics": {"contact_force": 0.0}}, curriculum=0, num_envs=2, seed=0)
    env.reset()
    assert not env._in_curriculum.any()
    assert not torch.allclose(_prey_velocity_after_one_step(env)[0], torch.tensor([0.0, 0.4]))
