"""The Leader-Follower predator-prey game as a batched TorchRL environment (docs/spec.md#the-game-4)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
import torch
import torch.nn.functional as F
from tensordict import TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, OneHot, Unbounded
from torchrl.envs import EnvBase

from lf_torchrl.env import physics, prey
from lf_torchrl.env.config import (
    CurriculumConfig,
    EnvConfig,
    RewardConfig,
    reward_case,
    to_config,
)
from lf_torchrl.env.observations import N_COMMANDS, Observations, exact_matmul
from lf_torchrl.env.rewards import boundary_penalty, capture_rewards
from lf_torchrl.env.state import GameStateAccess

COMMANDS = ("free", "left", "right", "down", "up", "come on", "far away")  # paper Table II (N_COMMANDS)
COME_ON, FAR_AWAY = 5, 6
# Fixed push of commands 0-4; 5 and 6 point along the follower-leader line and are added apart.
_COMMAND_DIRECTIONS = ((0.0, 0.0), (-1.0, 0.0), (1.0, 0.0), (0.0, -1.0), (0.0, 1.0), (0.0, 0.0), (0.0, 0.0))


class LeaderFollowerEnv(GameStateAccess, EnvBase):
    """One leader and `n` followers chase a faster scripted prey, in `num_envs` games at once.

    Groups and keys (B = num_envs, n = n_followers, O = num_obstacles):

    - `("leader", "observation")` [B, 1, 8 + 2O + 4n]: self vel (2), self pos (2), obstacle rel pos (2O),
      followers' rel pos (2n), followers' vel (2n), prey rel pos (2), prey vel (2).
    - `("followers", "observation")` [B, n, ...]: self vel (2), self pos (2), obstacle rel pos (2O),
      [leader rel pos (2), leader vel (2) if `follower_sees_leader`], other followers' rel pos (2(n-1)),
      other followers' vel (2(n-1)), prey rel pos (2), prey vel (2) (both zero unless the prey is
      within `view_radius`), prey visible (1), [leader's last command one-hot (7) if commands are on].
    - `("leader", "action")`, `("followers", "action")` [.., 2]: force in [-1, 1]^2 (clipped), times accel.
    - `("leader", "command")` [B, 1, 7]: one-hot of paper Table II (absent in the non-COM setting). It
      pushes every follower with `comm_force` in this step and appears in the next observation.
    - `(group, "reward")` [.., 1]; root `done` / `terminated` / `truncated` [B, 1] (truncation only).
    - Per-step info: `(group, "captured")` [.., 1] bool, `("followers", "sees_prey")` [B, n, 1] bool,
      `(group, "position")` [.., 2], `"prey_position"` [B, 2] and, with obstacles, `"obstacle_position"` [B, O, 2].

    `observation_layout(group)` gives the same slices by name. Relative positions are other - self.
    The curriculum covers the first `curriculum.episodes` episodes started across the whole batch.
    """

    batch_locked = True
    metadata: ClassVar[dict] = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        env: EnvConfig | dict | None = None,
        reward: RewardConfig | str | dict = "case1",
        curriculum: CurriculumConfig | dict | int | None = None,
        *,
        num_envs: int = 1,
        device: torch.device | str = "cpu",
        seed: int | Sequence[int] | None = None,
        render_mode: str | None = None,
        compile_kernel: bool = False,
    ) -> None:
        if not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs={num_envs!r} is not allowed: an integer >= 1")
        seeds = list(seed) if isinstance(seed, Sequence) else [seed]
        if not seeds:
            raise ValueError("seed=[] is not allowed: an int, None, or a non-empty list of ints (one per seed)")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode={render_mode!r} is not allowed: None or 'rgb_array'")
        self.cfg: EnvConfig = to_config(EnvConfig, env, "env")
        self.reward_cfg: RewardConfig = (
            reward_case(reward) if isinstance(reward, str) else to_config(RewardConfig, reward, "reward")
        )
        if isinstance(curriculum, int) and not isinstance(curriculum, bool):
            curriculum = CurriculumConfig(episodes=curriculum)
        self.curriculum_cfg: CurriculumConfig = to_config(CurriculumConfig, curriculum, "curriculum")
        self.render_mode = render_mode
        self.n_seeds, self.games_per_seed = len(seeds), num_envs
        super().__init__(device=device, batch_size=torch.Size([num_envs * len(seeds)]))

        cfg = self.cfg
        self.n_followers = n = cfg.n_followers
        self.n_predators = n + 1
        self.n_agents = n + 2  # predators and the prey move; obstacles do not
        self.commands = self.reward_cfg.commands
        self._build_constants()
        self._make_specs()

        B, E = self.batch_size[0], self.n_agents + cfg.num_obstacles
        self._rngs = [torch.Generator(device=self.device) for _ in seeds]  # seed g's games draw from its own
        for g, s in zip(self._rngs, seeds, strict=True):
            g.manual_seed(int(torch.empty((), dtype=torch.int64).random_().item()) if s is None else s)
        # Game state laid out [2, E, B] (see `physics`): entities are leader, followers, prey, obstacles.
        self._pos = torch.zeros(2, E, B, device=self.device)
        self._vel = torch.zeros(2, E, B, device=self.device)
        self._t = torch.zeros(B, dtype=torch.long, device=self.device)
        self._command = self._free_command().expand(B, -1).clone()
        self._in_curriculum = torch.zeros(B, dtype=torch.bool, device=self.device)
        self._curriculum_over = self.curriculum_cfg.episodes == 0
        self._started = [0] * self.n_seeds  # episodes started in each seed's games; drives its curriculum
        self._continue_on_reset = False  # set by load_game_state: the next full reset continues those games
        # The physics-to-observation kernel is pure, so torch.compile can fuse it whole (benchmarks/journal.md).
        self._advance = torch.compile(self._advance_eager, dynamic=False) if compile_kernel else self._advance_eager

    # ---------------------------------------------------------------- construction

    def _build_constants(self) -> None:
        cfg, dev = self.cfg, self.device
        pred, prey_cfg = cfg.predator, cfg.prey
        bodies = [pred] * self.n_predators + [prey_cfg]
        self._size = torch.tensor([b.size for b in bodies] + [cfg.obstacle_size] * cfg.num_obstacles, device=dev)  # [E]
        self._inv_mass = torch.tensor([[1.0 / b.mass] for b in bodies], device=dev)  # [A, 1]
        self._max_speed = torch.tensor([[b.max_speed] for b in bodies], device=dev)  # [A, 1]
        self._obs = Observations(self.n_followers, cfg.num_obstacles, cfg.follower_sees_leader, self.commands, dev)
        self._pairs = physics.contact_pairs(self.n_agents, cfg.num_obstacles, dev)  # [2, n_pairs]
        self._catch_dist = pred.size + prey_cfg.size
        self._waypoints = prey.waypoints(prey_cfg.waypoint_offset, dev)  # [2, 9]
        self._command_dirs = torch.tensor(_COMMAND_DIRECTIONS, device=dev)  # [7, 2]

    def observation_layout(self, group: str) -> dict[str, slice]:
        """Name -> slice of the observation vector of `group` ("leader" or "followers")."""
        return self._obs.layout(group)

    def _make_specs(self) -> None:
        B, n, dev = self.batch_size[0], self.n_followers, self.device
        obs_dim = {g: self._obs.dim(g) for g in ("leader", "followers")}

        def group_obs(group: str, k: int) -> Composite:
            entries = {
                "observation": Unbounded((B, k, obs_dim[group]), device=dev),
                "captured": Categorical(2, (B, k, 1), dtype=torch.bool, device=dev),
                "position": Unbounded((B, k, 2), device=dev),
            }
            if group == "followers":
                entries["sees_prey"] = Categorical(2, (B, k, 1), dtype=torch.bool, device=dev)
            return Composite(entries, shape=(B, k), device=dev)

        self.observation_spec = Composite(
            leader=group_obs("leader", 1),
            followers=group_obs("followers", n),
            prey_position=Unbounded((B, 2), device=dev),
            shape=(B,),
            device=dev,
        )
        if self.cfg.num_obstacles:
            self.observation_spec["obstacle_position"] = Unbounded((B, self.cfg.num_obstacles, 2), device=dev)
        leader_actions = {"action": Bounded(-1.0, 1.0, (B, 1, 2), device=dev)}
        if self.commands:
            leader_actions["command"] = OneHot(N_COMMANDS, (B, 1, N_COMMANDS), dtype=torch.float32, device=dev)
        self.action_spec = Composite(
            leader=Composite(leader_actions, shape=(B, 1), device=dev),
            followers=Composite(action=Bounded(-1.0, 1.0, (B, n, 2), device=dev), shape=(B, n), device=dev),
            shape=(B,),
            device=dev,
        )
        self.reward_spec = Composite(
            leader=Composite(reward=Unbounded((B, 1, 1), device=dev), shape=(B, 1), device=dev),
            followers=Composite(reward=Unbounded((B, n, 1), device=dev), shape=(B, n), device=dev),
            shape=(B,),
            device=dev,
        )
        self.done_spec = Composite(
            {key: Categorical(2, (B, 1), dtype=torch.bool, device=dev) for key in ("done", "terminated", "truncated")},
            shape=(B,),
            device=dev,
        )

    # ---------------------------------------------------------------- TorchRL API

    @property
    def episodes_started(self) -> int:
        """Episodes started over the whole batch (every seed's games)."""
        return sum(self._started)

    def _set_seed(self, seed: int | None) -> None:
        """Seed every seed's generator with `seed`: all then play the same games."""
        if seed is not None:
            for g in self._rngs:
                g.manual_seed(seed)

    def _rand(self, *lead: int) -> torch.Tensor:
        """Uniform [*lead, B] in [0, 1), seed g's games from seed g's generator."""
        draws = [torch.rand(*lead, self.games_per_seed, generator=g, device=self.device) for g in self._rngs]
        return draws[0] if len(draws) == 1 else torch.cat(draws, -1)

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs: Any) -> TensorDictBase:
        mask = None if tensordict is None else tensordict.get("_reset", None)
        if mask is None and self._continue_on_reset:  # a collector built after load_game_state starts from there
            self._continue_on_reset = False
            return self.observe()
        if mask is None:
            mask = torch.ones(self.batch_size, dtype=torch.bool, device=self.device)
        self._reset_games(mask.reshape(self.batch_size))
        return self._obs.pack(
            self._observation(self._pos, self._vel, self._command, self._no_capture(), None, exact_matmul(self.device))
        )

    def _reset_games(self, mask: torch.Tensor) -> None:
        """New episodes in the games where `mask` [B] is True; the other games are untouched."""
        cfg, A = self.cfg, self.n_agents
        E = self._pos.shape[1]
        fresh = self._rand(2, E) * 2 - 1
        fresh[:, :A] *= cfg.init_range
        fresh[:, A:] *= 0.9  # obstacles, as MPE places them
        self._pos = torch.where(mask, fresh, self._pos)
        self._vel = torch.where(mask, 0.0, self._vel)
        self._t = torch.where(mask, 0, self._t)
        self._command = torch.where(mask.unsqueeze(-1), self._free_command(), self._command)
        # Episode indices over each seed's games, in game order; the curriculum covers each seed's first `episodes`.
        per_seed = mask.view(self.n_seeds, -1)
        started = torch.tensor(self._started, device=self.device).unsqueeze(1)
        index = (started + torch.cumsum(per_seed, 1) - 1).flatten()
        active = mask & (index < self.curriculum_cfg.episodes)
        self._in_curriculum = torch.where(mask, active, self._in_curriculum)
        self._started = [s + int(c) for s, c in zip(self._started, per_seed.sum(1).tolist(), strict=True)]
        if not self._curriculum_over:
            self._curriculum_over = min(self._started) >= self.curriculum_cfg.episodes and not bool(
                self._in_curriculum.any()
            )

    def _free_command(self) -> torch.Tensor:
        free = torch.zeros(N_COMMANDS, device=self.device)
        free[0] = 1.0
        return free

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        leader_force = tensordict.get(("leader", "action"))  # [B, 1, 2]
        follower_force = tensordict.get(("followers", "action"))  # [B, n, 2]
        command = tensordict.get(("leader", "command")) if self.commands else self._command  # [B, 1, 7]
        leader_force, follower_force, command = self._as_state_dtype(leader_force, follower_force, command)
        spot = None
        if self.cfg.capture.respawn:
            spot = (self._rand(2) * 2 - 1) * self.cfg.init_range
        self._pos, self._vel, self._command, out = self._advance(
            self._pos,
            self._vel,
            self._in_curriculum,
            leader_force,
            follower_force,
            command,
            spot,
            exact_matmul(self.device),
        )
        self._t = self._t + 1
        out["done"] = (self._t >= self.cfg.max_steps).unsqueeze(-1)
        return self._obs.pack(out)

    def _advance_eager(
        self,
        pos: torch.Tensor,
        vel: torch.Tensor,
        in_curriculum: torch.Tensor,
        leader_force: torch.Tensor,
        follower_force: torch.Tensor,
        command: torch.Tensor,
        spot: torch.Tensor | None,
        exact_matmul: bool,
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, dict[str, torch.Tensor]]:
        """One step of every game: new (pos, vel, command one-hot) and the step's outputs. Pure."""
        cfg, P, A = self.cfg, self.n_predators, self.n_agents
        predators = torch.cat([leader_force, follower_force], 1).permute(2, 1, 0)  # [2, P, B]
        force = torch.cat(
            [
                predators.clamp(-1.0, 1.0) * cfg.predator.accel,
                self._prey_force(pos[:, :P], pos[:, P], in_curriculum).unsqueeze(1),
            ],
            1,
        )  # [2, A, B]
        command = F.one_hot(command.reshape(-1, N_COMMANDS).argmax(-1), N_COMMANDS).to(pos.dtype)  # [B, 7]
        if self.commands:
            push = self._command_push(command, pos[:, :1], pos[:, 1:P])  # [2, n, B]
            force = force + F.pad(push, (0, 0, 1, 1))
        contact = physics.contact_forces(
            pos, self._size, self._pairs, cfg.physics.contact_force, cfg.physics.contact_margin
        )
        new_pos, new_vel = physics.integrate(
            pos[:, :A],
            vel[:, :A],
            force + contact[:, :A],
            self._inv_mass,
            self._max_speed,
            cfg.physics.damping,
            cfg.physics.dt,
            position_first=cfg.physics.integrator == "mpe2",
        )
        prey_dist = physics.norm(new_pos[:, :P] - new_pos[:, P:])  # [P, B]
        caught = prey_dist < self._catch_dist
        if spot is not None:  # capture.respawn: the prey jumps to `spot` [2, B], at rest
            respawn = caught.any(0)
            new_pos = torch.cat([new_pos[:, :P], torch.where(respawn, spot, new_pos[:, P]).unsqueeze(1)], 1)
            new_vel = torch.cat([new_vel[:, :P], torch.where(respawn, 0.0, new_vel[:, P]).unsqueeze(1)], 1)
            prey_dist = None
        pos = torch.cat([new_pos, pos[:, A:]], 1)
        vel = torch.cat([new_vel, vel[:, A:]], 1)
        return pos, vel, command, self._observation(pos, vel, command, caught, prey_dist, exact_matmul, rewards=True)

    # ---------------------------------------------------------------- game pieces

    def _as_state_dtype(self, *actions: torch.Tensor) -> list[torch.Tensor]:
        """Actions in the game's dtype (numpy's float64 included); a non-float or non-finite one is refused,
        but for an integer or bool command that is one-hot (what TorchRL's `OneHotCategorical` samples)."""
        out = []
        for key, value in zip(
            (("leader", "action"), ("followers", "action"), ("leader", "command")), actions, strict=True
        ):
            if key == ("leader", "command") and not value.is_floating_point():
                one_hot = ((value == 0) | (value == 1)).all() and (value.sum(-1) == 1).all()
                if not bool(one_hot):
                    raise ValueError(
                        f"action {key} has dtype {value.dtype} but is not one-hot: an integer or bool command "
                        f"needs exactly one 1 among its {N_COMMANDS} entries (a float command is read by its argmax)"
                    )
                value = value.to(self._pos.dtype)
            if not value.is_floating_point():
                raise ValueError(
                    f"action {key} has dtype {value.dtype}: a float tensor is expected ({self._pos.dtype})"
                )
            if not bool(torch.isfinite(value).all()):
                raise ValueError(f"non-finite value in action {key}: {value[~torch.isfinite(value)][:4].tolist()}")
            out.append(value.to(self._pos.dtype))
        return out

    def _prey_force(self, predators: torch.Tensor, prey_pos: torch.Tensor, in_curriculum: torch.Tensor) -> torch.Tensor:
        """The scripted prey's push [B, 2]: escape, or seek the nearest predator under the curriculum."""
        target = prey.escape_target(predators, self._waypoints)
        arrive: torch.Tensor | float = self.cfg.prey.arrive_radius
        if not self._curriculum_over:
            seek = in_curriculum  # [B]
            target = torch.where(seek, prey.nearest(prey_pos, predators), target)
            arrive = torch.where(seek, 0.0, arrive)
        return prey.push_toward(prey_pos, target, self.cfg.prey.accel, arrive)

    def _command_push(self, command: torch.Tensor, leader: torch.Tensor, followers: torch.Tensor) -> torch.Tensor:
        """Force of the command one-hot [B, 7] on each follower: leader [2, 1, B], followers [2, n, B]."""
        fixed = (command @ self._command_dirs).T.unsqueeze(1)  # [2, 1, B]
        toward = command[:, COME_ON] - command[:, FAR_AWAY]  # [B]
        return self.cfg.comm_force * (fixed + toward * physics.unit(leader - followers))

    def _no_capture(self) -> torch.Tensor:
        return torch.zeros(self.n_predators, self.batch_size[0], dtype=torch.bool, device=self.device)

    def _observation(
        self,
        pos: torch.Tensor,
        vel: torch.Tensor,
        command: torch.Tensor,
        caught: torch.Tensor,
        prey_dist: torch.Tensor | None,
        exact_matmul: bool,
        rewards: bool = False,
    ) -> dict[str, torch.Tensor]:
        """Observations, info and (if `rewards`) rewards of a state, as flat tensors. Pure.

        pos, vel [2, E, B]; command [B, 7]; caught [P, B]; prey_dist [P, B] or None to compute it.
        """
        cfg, n, P = self.cfg, self.n_followers, self.n_predators
        B = pos.shape[-1]
        if prey_dist is None:
            prey_dist = physics.norm(pos[:, :P] - pos[:, P : P + 1])
        seen = (prey_dist[1:] < cfg.view_radius).to(pos.dtype)  # [n, B]
        state = self._obs.state(pos, vel, command, seen)
        leader_obs = self._obs.select(state, "leader", exact_matmul).view(B, 1, -1)
        follower_obs = self._obs.select(state, "followers", exact_matmul).view(B, n, -1)
        out = {
            "leader_obs": leader_obs,
            "follower_obs": follower_obs,
            "caught": caught.T,
            "sees": seen.T > 0,
            "positions": pos.permute(2, 1, 0),  # [B, E, 2]
        }
        if rewards:
            caught_f = caught.to(pos.dtype)
            leader_r, follower_r = capture_rewards(caught_f[:1], caught_f[1:], self.reward_cfg)
            penalty = boundary_penalty(pos[:, :P], self.reward_cfg.penalty_bound, self.reward_cfg.penalty_weight)
            out["leader_reward"] = (leader_r - penalty[:1]).T
            out["follower_reward"] = (follower_r - penalty[1:]).T
        return out

    # ---------------------------------------------------------------- rendering

    def render(self, env_index: int = 0, size: int = 400) -> np.ndarray:
        """One game as an RGB frame [size, size, 3] (uint8), drawn headless from the live state."""
        return self.draw(self._pos[:, :, env_index].T.cpu().numpy(), size)

    def draw(self, pos: np.ndarray, size: int = 400) -> np.ndarray:
        """The frame of one game whose entities stand at `pos` [E, 2]: leader, followers, prey, obstacles."""
        from lf_torchrl.env.render import draw_frame

        P = self.n_predators
        sees = np.hypot(*(pos[1:P] - pos[P]).T) < self.cfg.view_radius
        return draw_frame(
            leader=pos[0],
            followers=pos[1:P],
            follower_sees=sees,
            prey=pos[P],
            obstacles=pos[P + 1 :],
            sizes=self._size.cpu().numpy(),
            view_radius=self.cfg.view_radius,
            bound=self.reward_cfg.penalty_bound,
            size=size,
        )
