"""A PettingZoo `ParallelEnv` view of the same game, one game at a time on the CPU.

It drives a `LeaderFollowerEnv` with `num_envs=1`, so the two can never disagree about the rules.
Agents are `leader_0`, `follower_0`, ...; the prey is scripted and is not an agent.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import torch
from gymnasium import spaces
from pettingzoo import ParallelEnv
from tensordict import TensorDict

from lf_torchrl.env.leader_follower import N_COMMANDS, LeaderFollowerEnv


class LeaderFollowerParallelEnv(ParallelEnv):
    """The Leader-Follower game through the PettingZoo parallel API.

    The leader's action is `{"force": Box(-1, 1, (2,)), "command": Discrete(7)}` (a plain force Box in
    the non-COM setting); a follower's is a force Box. Infos carry `captured` and, for followers,
    `sees_prey`. `state()` is every entity's position and velocity.
    """

    metadata: ClassVar[dict] = {
        "name": "leader_follower_v0",
        "render_modes": ["rgb_array"],
        "is_parallelizable": True,
        "render_fps": 10,
    }

    def __init__(
        self,
        reward: Any = "case1",
        curriculum: Any = None,
        render_mode: str | None = None,
        device: str = "cpu",
        **env: Any,
    ) -> None:
        self._env = LeaderFollowerEnv(env, reward, curriculum, num_envs=1, device=device, render_mode=render_mode)
        self.render_mode = render_mode
        n = self._env.n_followers
        self.possible_agents = ["leader_0"] + [f"follower_{i}" for i in range(n)]
        self.agents: list[str] = []
        obs_spec = self._env.observation_spec
        dims = {
            "leader": obs_spec["leader", "observation"].shape[-1],
            "followers": obs_spec["followers", "observation"].shape[-1],
        }
        force = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
        leader_action = (
            spaces.Dict({"force": force, "command": spaces.Discrete(N_COMMANDS)}) if self._env.commands else force
        )
        self.observation_spaces = {
            a: spaces.Box(-np.inf, np.inf, (dims["leader" if a == "leader_0" else "followers"],), dtype=np.float32)
            for a in self.possible_agents
        }
        self.action_spaces = {a: leader_action if a == "leader_0" else force for a in self.possible_agents}
        n_state = 4 * self._env.positions.shape[1]
        self.state_space = spaces.Box(-np.inf, np.inf, (n_state,), dtype=np.float32)
        self._last: TensorDict | None = None

    def observation_space(self, agent: str) -> spaces.Space:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space:
        return self.action_spaces[agent]

    def reset(self, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        if seed is not None:
            self._env.set_seed(seed)
        self._last = self._env.reset()
        self.agents = self.possible_agents[:]
        return self._observations(self._last), self._infos(self._last)

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        if not self.agents:
            raise RuntimeError("step() called on a finished episode: call reset() first")
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise KeyError(f"no action for agents {missing}: every live agent acts each step")
        leader = actions["leader_0"]
        leader_force = leader["force"] if self._env.commands else leader
        followers = np.stack([np.asarray(actions[a], dtype=np.float32) for a in self.possible_agents[1:]])
        td = TensorDict(
            {
                ("leader", "action"): torch.as_tensor(np.asarray(leader_force, dtype=np.float32)).view(1, 1, 2),
                ("followers", "action"): torch.as_tensor(followers).view(1, -1, 2),
            },
            batch_size=[1],
        )
        if self._env.commands:
            command = torch.zeros(1, 1, N_COMMANDS)
            command[0, 0, int(leader["command"])] = 1.0
            td["leader", "command"] = command
        out = self._env.step(td.to(self._env.device))["next"]
        self._last = out
        rewards = {"leader_0": float(out["leader", "reward"][0, 0, 0])}
        rewards.update(
            {a: float(r) for a, r in zip(self.possible_agents[1:], out["followers", "reward"][0, :, 0], strict=True)}
        )
        truncated = bool(out["truncated"][0, 0])
        terminations = dict.fromkeys(self.agents, False)
        truncations = dict.fromkeys(self.agents, truncated)
        observations, infos = self._observations(out), self._infos(out)
        if truncated:
            self.agents = []
        return observations, rewards, terminations, truncations, infos

    def _observations(self, td: TensorDict) -> dict[str, np.ndarray]:
        obs = {"leader_0": td["leader", "observation"][0, 0].cpu().numpy()}
        followers = td["followers", "observation"][0].cpu().numpy()
        obs.update(dict(zip(self.possible_agents[1:], followers, strict=True)))
        return obs

    def _infos(self, td: TensorDict) -> dict[str, dict]:
        infos = {"leader_0": {"captured": bool(td["leader", "captured"][0, 0, 0])}}
        for i, a in enumerate(self.possible_agents[1:]):
            infos[a] = {
                "captured": bool(td["followers", "captured"][0, i, 0]),
                "sees_prey": bool(td["followers", "sees_prey"][0, i, 0]),
            }
        return infos

    def state(self) -> np.ndarray:
        return torch.cat([self._env.positions[0], self._env.velocities[0]], 0).flatten().cpu().numpy()

    def render(self) -> np.ndarray | None:
        return None if self.render_mode is None else self._env.render()

    def close(self) -> None:
        pass


def parallel_env(**config: Any) -> LeaderFollowerParallelEnv:
    """The game as a PettingZoo ParallelEnv; `config` takes env keys, `reward`, `curriculum`, `render_mode`."""
    return LeaderFollowerParallelEnv(**config)
