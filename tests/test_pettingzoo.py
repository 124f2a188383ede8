"""The PettingZoo view: PettingZoo's own API and seed tests, TorchRL's wrapper, and agreement with the env."""

import numpy as np
import pytest
import torch
from pettingzoo.test import parallel_api_test, parallel_seed_test

from lf_torchrl import LeaderFollowerEnv
from lf_torchrl.env.pettingzoo import parallel_env


@pytest.mark.parametrize("config", [{}, {"reward": "noncom", "n_followers": 2}, {"num_obstacles": 1, "curriculum": 0}])
def test_parallel_api(config: dict) -> None:
    parallel_api_test(parallel_env(**config), num_cycles=120)


def test_seed() -> None:
    parallel_seed_test(lambda: parallel_env(curriculum=0), num_cycles=120)


def test_agents_spaces_and_infos() -> None:
    env = parallel_env(n_followers=2)
    obs, infos = env.reset(seed=0)
    assert env.agents == ["leader_0", "follower_0", "follower_1"]
    assert obs["leader_0"].shape == (16,) and obs["follower_0"].shape == (20,)
    assert set(env.action_space("leader_0").keys()) == {"force", "command"}
    assert set(infos["follower_1"]) == {"captured", "sees_prey"}
    assert env.state().shape == env.state_space.shape == (4 * 4,)


def test_torchrl_pettingzoo_wrapper_wraps_it() -> None:
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper
    from torchrl.envs.utils import check_env_specs

    wrapped = PettingZooWrapper(parallel_env(), use_mask=False)
    assert wrapped.group_map == {"leader": ["leader_0"], "follower": ["follower_0", "follower_1", "follower_2"]}
    check_env_specs(wrapped)
    assert wrapped.rollout(60, break_when_any_done=True).shape[0] == 50


def test_it_plays_the_same_game_as_the_batched_env() -> None:
    """Same seed and actions: the view's rewards and observations are the TorchRL env's."""
    view = parallel_env(reward="case2", curriculum=3)
    obs, _ = view.reset(seed=5)
    env = LeaderFollowerEnv(reward="case2", curriculum=3, num_envs=1, seed=5)
    td = env.reset()
    rng = np.random.default_rng(0)
    for _ in range(50):
        assert np.allclose(obs["leader_0"], td["leader", "observation"][0, 0].numpy())
        forces = rng.uniform(-1, 1, size=(4, 2)).astype(np.float32)
        command = int(rng.integers(7))
        actions = {"leader_0": {"force": forces[0], "command": command}}
        actions.update({f"follower_{i}": forces[1 + i] for i in range(3)})
        obs, rewards, _, truncations, _ = view.step(actions)
        td["leader", "action"] = torch.tensor(forces[:1]).view(1, 1, 2)
        td["followers", "action"] = torch.tensor(forces[1:]).view(1, 3, 2)
        td["leader", "command"] = torch.nn.functional.one_hot(torch.tensor([[command]]), 7).float()
        td = env.step(td)["next"]
        assert rewards["follower_2"] == pytest.approx(td["followers", "reward"][0, 2, 0].item())
        assert np.allclose(obs["follower_1"], td["followers", "observation"][0, 1].numpy())
    assert all(truncations.values()) and view.agents == []


def test_missing_action_is_refused() -> None:
    env = parallel_env()
    env.reset(seed=0)
    with pytest.raises(KeyError, match="follower_2"):
        env.step({a: env.action_space(a).sample() for a in env.agents[:-1]})
