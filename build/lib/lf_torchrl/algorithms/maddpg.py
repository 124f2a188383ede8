"""MADDPG (centralised critics) and IDDPG (each critic sees its own agent only) for S seeds stacked.

The networks are `agents.models`' ensembles ([S * agents, ...] weights), the loss `agents.maddpg.MADDPGLoss`,
one fused Adam per role, the targets soft-updated by one `_foreach_lerp_`. One update (Lowe et al. 2017, Alg. 1):
  y = r + gamma * Q'(o', mu'(o'))       critics:  min (Q(o, a) - y)^2
  actors: max Q(o, mu(o)) (Gumbel straight-through for the command), each agent's gradients clipped
  targets: theta' <- tau * theta + (1 - tau) * theta'
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

import torch
from omegaconf import DictConfig
from tensordict import TensorDictBase
from torchrl.objectives import SoftUpdate

from lf_torchrl.algorithms.base import Algorithm, Team, register
from lf_torchrl.algorithms.maddpg_loss import MADDPGLoss
from lf_torchrl.algorithms.networks import Actors, Critics, JointLayout, Policy, clip_grad_norm_per_agent
from lf_torchrl.algorithms.stacking import seed_optimizer, seed_slice, stack_optimizers, stack_seeds
from lf_torchrl.env.leader_follower import LeaderFollowerEnv

ACTOR = "actor_params."  # the loss's state-dict prefix of the actors' weights (targets excluded)


class FusedSoftUpdate(SoftUpdate):
    """TorchRL's `SoftUpdate`, theta' <- theta' + tau (theta - theta'), as one `_foreach_lerp_` over the 24 target
    tensors (`SoftUpdate.step` lerps each role's TensorDict of them: 0.84 ms a step against 0.12 ms, one seed,
    one thread, timed in one process). Every source tensor trains (no frozen part), so every pair is updated."""

    def __init__(self, loss: MADDPGLoss, tau: float) -> None:
        super().__init__(loss, tau=tau)
        self.tau = tau
        self.sources = [*loss.actor_params.values(True, True), *loss.critic_params.values(True, True)]
        self.targets = [
            *(loss.target_actor_params.get(k) for k in loss.actor_params.keys(True, True)),
            *(loss.target_critic_params.get(k) for k in loss.critic_params.keys(True, True)),
        ]

    @torch.no_grad()
    def step(self) -> None:
        torch._foreach_lerp_(self.targets, self.sources, self.tau)


@dataclass
class MADDPGConfig:
    """docs/spec.md#learning: MADDPG with openai/maddpg's defaults; `algo=iddpg` gives each critic only its own view."""

    name: str = "maddpg"
    centralised: bool = True  # the critic sees every predator's observation and action
    hidden: list[int] = field(default_factory=lambda: [64, 64])
    lr_actor: float = 1e-2
    lr_critic: float = 1e-2
    gamma: float = 0.95
    batch_size: int = 1024
    tau: float = 0.01  # soft update of target actors and critics
    buffer_size: int = 1_000_000
    grad_clip: float = 0.5
    grad_clip_per_tensor: bool = False  # False: one norm per agent; True: each weight tensor (openai/maddpg)
    actor_reg: float = 1e-3  # times mean(pre-activation^2)
    frames_per_update: int = 100  # one update of every agent per this many transitions
    learning_starts: int | None = None  # transitions before the first update; None: batch_size * 50
    noise_std: float = 0.1  # Gaussian exploration noise on the tanh force
    gumbel_tau: float = 1.0  # temperature of the command head's Gumbel-softmax
    share_follower_params: bool = False
    precision: str = "fp32"  # fp32 | bf16: autocast of the update's matmuls (weights, Adam, targets, losses stay fp32)


@register
class MADDPG(Algorithm):
    """Off-policy: transitions go to one replay buffer a seed, and an update runs every
    `algo.frames_per_update` collected frames once `algo.learning_starts` are in."""

    name: ClassVar[str] = "maddpg"
    off_policy: ClassVar[bool] = True
    schema: ClassVar[type] = MADDPGConfig
    centralised: ClassVar[bool] = True  # each critic sees every predator's observation and action
    # 2: output layers run padded to 16 columns (`models.narrow_output`); 3: in fp32 on the CPU the critics' one
    # column is a dot product (`models.dot_output`; bf16 makes numerics 2's bits). IDDPG too.
    numerics: ClassVar[int] = 3

    def __init__(self, cfg: DictConfig, env: LeaderFollowerEnv, seeds: list[int]) -> None:
        super().__init__(cfg, env, seeds)
        if cfg.centralised != self.centralised:
            raise ValueError(
                f"algo.centralised={cfg.centralised} contradicts algo.name={self.name}: "
                f"{'algo=maddpg' if cfg.centralised else 'algo=iddpg'} is that algorithm"
            )
        M = len(seeds)
        # Per seed: weights from a CPU generator seeded with it, then a generator on the env's device, seeded
        # from that one, for everything random in learning: so a seed's numbers do not depend on its peers.
        init = [torch.Generator().manual_seed(s) for s in seeds]
        self.layout = JointLayout.of(env)
        actors = self.actors(cfg, env, init)
        hidden = tuple(cfg.hidden)
        critics = Critics(self.layout, hidden, self.centralised, cfg.share_follower_params, M, init).to(env.device)
        self.generators = [
            torch.Generator(device=env.device).manual_seed(int(torch.randint(2**62, (), generator=g))) for g in init
        ]
        self.policy = Policy(actors, env.commands, cfg.noise_std, cfg.gumbel_tau, self.generators)
        self.loss = MADDPGLoss(
            actors,
            critics,
            centralised=self.centralised,
            gamma=cfg.gamma,
            actor_reg=cfg.actor_reg,
            gumbel_tau=cfg.gumbel_tau,
            precision=cfg.precision,
            generators=self.generators,
        )
        self.actor_opt = torch.optim.Adam(self.loss.actor_parameters(), lr=cfg.lr_actor, fused=True)
        self.critic_opt = torch.optim.Adam(self.loss.critic_parameters(), lr=cfg.lr_critic, fused=True)
        self.target_updater = FusedSoftUpdate(self.loss, tau=cfg.tau)

    def update(self, batch: TensorDictBase) -> TensorDictBase:
        """One update of every agent's critic and actor (of every seed), then the soft target update."""
        losses = self.loss(batch)
        self.actor_opt.zero_grad(set_to_none=True)
        self.critic_opt.zero_grad(set_to_none=True)
        # The actor loss sees detached critic params, so one backward gives each optimizer its own gradients.
        (losses["loss_critic"] + losses["loss_actor"]).backward()
        clip_grad_norm_per_agent(self.loss.critic_parameters(), self.cfg.grad_clip, self.cfg.grad_clip_per_tensor)
        clip_grad_norm_per_agent(self.loss.actor_parameters(), self.cfg.grad_clip, self.cfg.grad_clip_per_tensor)
        self.critic_opt.step()
        self.actor_opt.step()
        self.target_updater.step()
        return losses

    def scalars(self, losses: TensorDictBase) -> dict[str, list[float]]:
        M, A = len(self.seeds), self.layout.n_agents
        return {
            "loss_critic": losses["critic_loss_per_agent"].detach().view(M, A).sum(1).tolist(),
            "loss_actor": losses["actor_loss_per_agent"].detach().view(M, A).sum(1).tolist(),
            "q_mean": losses["q_mean_per_seed"].tolist(),
        }

    def state(self, m: int) -> dict[str, Any]:
        M = len(self.seeds)
        return {
            "loss": seed_slice(self.loss.state_dict(), m, M),
            "actor_opt": seed_optimizer(self.actor_opt.state_dict(), m, M),
            "critic_opt": seed_optimizer(self.critic_opt.state_dict(), m, M),
        }

    def load_states(self, states: list[dict[str, Any]]) -> None:
        self.loss.load_state_dict(stack_seeds([s["loss"] for s in states]))
        self.actor_opt.load_state_dict(stack_optimizers([s["actor_opt"] for s in states]))
        self.critic_opt.load_state_dict(stack_optimizers([s["critic_opt"] for s in states]))

    @classmethod
    def actor_weights(cls, state: dict[str, Any]) -> dict[str, torch.Tensor]:
        return {k: v for k, v in state["loss"].items() if k.startswith(ACTOR)}

    @staticmethod
    def actors(cfg: DictConfig, env: LeaderFollowerEnv, init: list[torch.Generator]) -> Actors:
        """Every seed's actors, drawn first from its weight generator (`init`: one a seed)."""
        return Actors(JointLayout.of(env), tuple(cfg.hidden), cfg.share_follower_params, len(init), init).to(env.device)

    @classmethod
    def team(cls, cfg: DictConfig, env: LeaderFollowerEnv, seeds: list[int]) -> Team:
        actors = cls.actors(cfg, env, [torch.Generator().manual_seed(s) for s in seeds])
        noise = [torch.Generator(device=env.device).manual_seed(s) for s in seeds]  # exploring only; greedy draws none
        return Team(Policy(actors, env.commands, cfg.noise_std, cfg.gumbel_tau, noise), actors, ACTOR)


@register
class IDDPG(MADDPG):
    """MADDPG with decentralised critics: Q_i sees only agent i's observation and action."""

    name: ClassVar[str] = "iddpg"
    centralised: ClassVar[bool] = False
