"""What each agent observes (docs/spec.md#observations-and-actions), as named parts of a flat state: one gather,
or one 0/+1/-1 matmul, per group and step, then packed into the env's nested TensorDict. `LeaderFollowerEnv`
holds one `Observations` and documents the keys.

The state rows [rows, B] of a step are, in order: positions x, y and velocities x, y of every entity
(4E rows; entities are leader, followers, prey, obstacles), a row of zeros, whether each follower sees
the prey (n), the leader's command one-hot (7), then the prey's relative position x, y and velocity
x, y as each follower sees them (4n; zero while it is out of view). Every observation entry is
`state[plus] - state[minus]` of two of those rows.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase

N_COMMANDS = 7  # paper Table II


class Observations:
    """The observation of every agent of the leader's and the followers' group, from the state rows."""

    def __init__(
        self, n_followers: int, num_obstacles: int, follower_sees_leader: bool, commands: bool, device: torch.device
    ) -> None:
        self.n, self.n_obstacles = n_followers, num_obstacles
        self.sees_leader, self.commands, self.device = follower_sees_leader, commands, device
        self.P, self.A = n_followers + 1, n_followers + 2  # predators; agents that move (predators, prey)
        self.E = self.A + num_obstacles
        self.index = {g: self._index(g) for g in ("leader", "followers")}
        self.matrix = {g: self._matrix(g) for g in ("leader", "followers")}

    def terms(self, group: str, me: int = 0) -> list[tuple[str, list[tuple[int, int]]]]:
        """The observation of agent `me` of `group` as named parts of (plus, minus) state rows."""
        n, P, A, E = self.n, self.P, self.A, self.E
        zero, seen, cmd = 4 * E, 4 * E + 1, 4 * E + 1 + n
        masked = cmd + N_COMMANDS  # the prey as follower j sees it: rel pos x, y, then vel x, y (n rows each)

        def absolute(kind: int, entities: list[int]) -> list[tuple[int, int]]:  # kind 0: pos, 2: vel
            return [(kind * E + c * E + e, zero) for e in entities for c in (0, 1)]

        def relative(entities: list[int]) -> list[tuple[int, int]]:
            return [(c * E + e, c * E + me) for e in entities for c in (0, 1)]

        obstacles = list(range(A, E))
        if group == "leader":
            followers = list(range(1, P))
            return [
                ("self_vel", absolute(2, [me])),
                ("self_pos", absolute(0, [me])),
                ("obstacles_rel_pos", relative(obstacles)),
                ("followers_rel_pos", relative(followers)),
                ("followers_vel", absolute(2, followers)),
                ("prey_rel_pos", relative([P])),
                ("prey_vel", absolute(2, [P])),
            ]
        if group != "followers":
            raise ValueError(f"group={group!r} is not a group: 'leader' or 'followers'")
        j = me - 1
        others = [e for e in range(1, P) if e != me]
        terms = [
            ("self_vel", absolute(2, [me])),
            ("self_pos", absolute(0, [me])),
            ("obstacles_rel_pos", relative(obstacles)),
        ]
        if self.sees_leader:
            terms += [("leader_rel_pos", relative([0])), ("leader_vel", absolute(2, [0]))]
        terms += [
            ("others_rel_pos", relative(others)),
            ("others_vel", absolute(2, others)),
            ("prey_rel_pos", [(masked + c * n + j, zero) for c in (0, 1)]),  # zero while out of view
            ("prey_vel", [(masked + (2 + c) * n + j, zero) for c in (0, 1)]),  # zero while out of view
            ("prey_visible", [(seen + j, zero)]),
        ]
        if self.commands:
            terms.append(("command", [(cmd + c, zero) for c in range(N_COMMANDS)]))
        return terms

    def layout(self, group: str) -> dict[str, slice]:
        """Name -> slice of the observation vector of `group` ("leader" or "followers")."""
        layout, start = {}, 0
        for name, columns in self.terms(group, me=0 if group == "leader" else 1):
            if columns:
                layout[name] = slice(start, start + len(columns))
            start += len(columns)
        return layout

    def dim(self, group: str) -> int:
        return max(s.stop for s in self.layout(group).values())

    def state(self, pos: torch.Tensor, vel: torch.Tensor, command: torch.Tensor, seen: torch.Tensor) -> torch.Tensor:
        """The state rows [rows, B] of positions and velocities [2, E, B], command [B, 7], seen [n, B]."""
        P, B = self.P, pos.shape[-1]
        return torch.cat(
            [
                torch.cat([pos, vel]).flatten(0, 1),  # positions x, y, velocities x, y: [4E, B]
                seen.new_zeros(1, B),
                seen,
                command.T,
                ((pos[:, P : P + 1] - pos[:, 1:P]) * seen).flatten(0, 1),  # prey rel pos, as each follower sees it
                (vel[:, P : P + 1] * seen).flatten(0, 1),  # prey vel, as each follower sees it
            ]
        )

    def select(self, state: torch.Tensor, group: str, exact_matmul: bool) -> torch.Tensor:
        """The observations of `group` from the state rows [rows, B]: [B, k * obs_dim], contiguous.

        A 0/+1/-1 matmul writes the [B, D] result in one BLAS call, and is exact (each entry is one
        a - b) as long as float32 matmuls run at full precision; under TF32 / bf16 matmul settings
        the gather below gives the same numbers.
        """
        if exact_matmul:
            return state.T @ self.matrix[group]
        plus, minus = self.index[group]
        return (state.index_select(0, plus) - state.index_select(0, minus)).T.contiguous()

    def pack(self, out: dict[str, torch.Tensor]) -> TensorDictBase:
        """The kernel's flat outputs (observations, info, rewards, done) as the env's nested TensorDict."""
        n, P, dev = self.n, self.P, self.device
        caught, positions = out["caught"].unsqueeze(-1), out["positions"]
        B = positions.shape[0]
        leader = {"observation": out["leader_obs"], "captured": caught[:, :1], "position": positions[:, :1]}
        followers = {
            "observation": out["follower_obs"],
            "captured": caught[:, 1:],
            "sees_prey": out["sees"].unsqueeze(-1),
            "position": positions[:, 1:P],
        }
        if "leader_reward" in out:
            leader["reward"] = out["leader_reward"].unsqueeze(-1)
            followers["reward"] = out["follower_reward"].unsqueeze(-1)
        done = out.get("done")
        if done is None:
            done = torch.zeros(B, 1, dtype=torch.bool, device=dev)
        out_td = {
            "leader": TensorDict(leader, batch_size=(B, 1), device=dev),
            "followers": TensorDict(followers, batch_size=(B, n), device=dev),
            "prey_position": positions[:, P],
            "done": done,
            "terminated": torch.zeros_like(done),
            "truncated": done,
        }
        if self.n_obstacles:
            out_td["obstacle_position"] = positions[:, P + 1 :]
        return TensorDict(out_td, batch_size=(B,), device=dev)

    def _index(self, group: str) -> torch.Tensor:
        """(plus, minus) state rows of every observation entry of `group`: [2, k * obs_dim]."""
        agents = [0] if group == "leader" else list(range(1, self.P))
        columns = [pair for me in agents for _, part in self.terms(group, me) for pair in part]
        return torch.tensor(columns, dtype=torch.long, device=self.device).T.contiguous()

    def _matrix(self, group: str) -> torch.Tensor:
        """The same selection as a 0/+1/-1 matrix [rows, k * obs_dim]: observation = state.T @ matrix."""
        plus, minus = self.index[group]
        n_rows = 4 * self.E + 1 + 5 * self.n + N_COMMANDS
        cols = torch.arange(plus.numel(), device=self.device)
        matrix = torch.zeros(n_rows, plus.numel(), device=self.device)
        matrix.index_put_((plus, cols), torch.tensor(1.0, device=self.device), accumulate=True)
        matrix.index_put_((minus, cols), torch.tensor(-1.0, device=self.device), accumulate=True)
        return matrix


def exact_matmul(device: torch.device) -> bool:
    """Whether float32 matmuls on `device` run at full precision (no TF32 / bf16 shortcuts)."""
    if torch.get_float32_matmul_precision() != "highest":
        return False
    return not (device.type == "cuda" and torch.backends.cuda.matmul.allow_tf32)
