"""Reading and writing the games of a `LeaderFollowerEnv` from outside its step: built states for tests
and evaluation, and each seed's whole game state for checkpoints. A mixin: it works on the env's own state
(`_pos`, `_vel` [2, E, B], `_t`, `_command`, `_in_curriculum`, the seeds' `_rngs` and `_started`)."""

from __future__ import annotations

from typing import Any

import torch
import torch.nn.functional as F
from tensordict import TensorDictBase

from lf_torchrl.env.observations import N_COMMANDS, exact_matmul


class GameStateAccess:
    """`positions`, `velocities`, `set_entities`, `observe`, `game_state` and `load_game_state`."""

    @property
    def positions(self) -> torch.Tensor:
        """Entity positions [B, E, 2]: leader, followers, prey, then obstacles."""
        return self._pos.permute(2, 1, 0).clone()

    @property
    def velocities(self) -> torch.Tensor:
        """Entity velocities [B, E, 2], in the order of `positions`."""
        return self._vel.permute(2, 1, 0).clone()

    def set_entities(
        self, positions: torch.Tensor, velocities: torch.Tensor | None = None, command: int | None = None
    ) -> TensorDictBase:
        """Put every game in a built state ([B, E, 2] in the order of `positions`); returns its observation."""
        shape = (self.batch_size[0], self._pos.shape[1], 2)
        positions = torch.as_tensor(positions, dtype=torch.float32, device=self.device)
        velocities = torch.zeros(shape) if velocities is None else velocities
        velocities = torch.as_tensor(velocities, dtype=torch.float32, device=self.device)
        if positions.shape != shape or velocities.shape != shape:
            raise ValueError(
                f"positions and velocities must have shape {shape}, got {tuple(positions.shape)}, "
                f"{tuple(velocities.shape)}"
            )
        self._pos = positions.permute(2, 1, 0).contiguous()
        self._vel = velocities.permute(2, 1, 0).contiguous()
        if command is not None:
            self._command = F.one_hot(torch.full(self.batch_size, command, device=self.device), N_COMMANDS).float()
        return self._obs.pack(
            self._observation(self._pos, self._vel, self._command, self._no_capture(), None, exact_matmul(self.device))
        )

    def observe(self) -> TensorDictBase:
        """The current observation of every game, without stepping (captures read as none)."""
        return self._obs.pack(
            self._observation(self._pos, self._vel, self._command, self._no_capture(), None, exact_matmul(self.device))
        )

    def game_state(self, m: int = 0) -> dict[str, Any]:
        """Everything that decides the future of seed `m`'s games, as a one-seed env holds it: for checkpoints."""
        games = slice(m * self.games_per_seed, (m + 1) * self.games_per_seed)
        in_curriculum = self._in_curriculum[games].clone()
        return {
            "pos": self._pos[..., games].clone(),
            "vel": self._vel[..., games].clone(),
            "t": self._t[games].clone(),
            "command": self._command[games].clone(),
            "in_curriculum": in_curriculum,
            "rng": self._rngs[m].get_state(),
            "episodes_started": self._started[m],
            "curriculum_over": self._started[m] >= self.curriculum_cfg.episodes and not bool(in_curriculum.any()),
        }

    def load_game_state(self, state: dict[str, Any] | list[dict[str, Any]]) -> None:
        """Restore `game_state()` of every seed (a list, one per seed; a dict for a one-seed env). The next
        full `reset()` continues these games instead of starting new ones, so a collector built afterwards
        (its first act is a reset) picks up where the saved run stopped.

        Refuses a state of another shape, naming it.
        """
        states = state if isinstance(state, list) else [state]
        want = (*self._pos.shape[:2], self.games_per_seed)
        if len(states) != self.n_seeds or any(tuple(s["pos"].shape) != want for s in states):
            shapes = [tuple(s["pos"].shape) for s in states]
            raise ValueError(
                f"game state has {len(states)} seed(s) of shape {shapes} (xy, entities, games); "
                f"this env has {self.n_seeds} of {want}"
            )
        dev = self.device

        def cat(key: str) -> torch.Tensor:
            return torch.cat([s[key].to(dev) for s in states], -1 if key in ("pos", "vel") else 0)

        self._pos, self._vel, self._t, self._command = cat("pos"), cat("vel"), cat("t"), cat("command")
        self._in_curriculum = cat("in_curriculum")
        for g, s in zip(self._rngs, states, strict=True):
            try:
                g.set_state(s["rng"])
            except RuntimeError:  # a state of another device type (CUDA's Philox, the CPU's Mersenne twister):
                g.manual_seed(int(s["rng"].long().sum()))  # seeded from it, deterministic but not the same stream
        self._started = [int(s["episodes_started"]) for s in states]
        self._continue_on_reset = True
        self._curriculum_over = all(bool(s["curriculum_over"]) for s in states)
