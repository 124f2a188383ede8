"""MADDPG (centralised critics) and IDDPG (each critic sees its own agent only) for S seeds stacked.

The networks are `networks`' ensembles ([S * agents, ...] weights), the loss `maddpg_loss.MADDPGLoss`,
one fused Adam per role, the targets soft-updated by one `_foreach_lerp_`. One update (Lowe et al. 2017, Alg. 1):
  y = r + gamma * Q'(o', mu'(o'))       critics:  min (Q(o, a) - y)^2
  actors: max Q(o, mu(o)) (Gumbel straight-through for the command), each agent's gradients clipped
  targets: theta' <- tau * theta + (1 - tau) * theta'
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import ClassVar

import torch
from omegaconf import DictConfig
from tensordict import TensorDictBase
from torchrl.objectives import SoftUpdate

from lf_torchrl.algorithms.base import LearningCheck, OffPolicy, OffPolicyConfig, register
from lf_torchrl.algorithms.maddpg_loss import MADDPGLoss
from lf_torchrl.algorithms.networks import Actors, Critics, JointLayout, Policy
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


def round_flops(layout: JointLayout, hidden: tuple[int, ...], batch: int, centralised: bool = True) -> dict:
    """Matmul FLOPs of one update round of one seed, from the layout: forward and backward passes.

    A linear layer [B, i] x [i, o] costs 2 B i o forward; its backward costs as much again for the
    weight gradient and again for the input gradient, where that is needed.
    """
    A = layout.n_agents
    c_obs = layout.joint_obs if centralised else layout.max_obs
    c_act = layout.joint_act if centralised else layout.max_act
    actor = [layout.max_obs, *hidden, layout.max_act]
    rest = [*hidden, 1]  # the critic after its first layer

    def lin(i: int, o: int) -> int:
        return 2 * batch * i * o * A

    actor_fwd = sum(lin(i, o) for i, o in itertools.pairwise(actor))
    rest_fwd = sum(lin(i, o) for i, o in itertools.pairwise(rest))
    critic_fwd = lin(c_obs, hidden[0]) + lin(c_act, hidden[0]) + rest_fwd
    forward = 2 * actor_fwd + 2 * critic_fwd + lin(c_act, hidden[0]) + rest_fwd  # targets, critic, actor, Q(fresh)
    critic_bwd = lin(c_obs, hidden[0]) + lin(c_act, hidden[0]) + 2 * rest_fwd  # dW everywhere, dX past layer 1
    through_critic = lin(c_act, hidden[0]) + rest_fwd  # the actor loss: dX only, critic frozen
    actor_bwd = 2 * actor_fwd - lin(actor[0], actor[1])  # no input gradient for the observations
    return {"forward": forward, "backward": critic_bwd + through_critic + actor_bwd}


def matmul_shapes(
    layout: JointLayout, hidden: tuple[int, ...], batch: int, n_seeds: int, centralised: bool = True
) -> list[tuple[int, ...]]:
    """The (batch, m, k, n) of every bmm in a round's forward pass (backward shapes are their transposes)."""
    A = layout.n_agents * n_seeds
    actor = [layout.max_obs, *hidden, layout.max_act]
    width = layout.joint_obs + layout.joint_act if centralised else layout.max_obs + layout.max_act
    critic = [width, *hidden, 1]
    return [(A, batch, i, o) for dims in (actor, critic) for i, o in itertools.pairwise(dims)]


@dataclass
class MADDPGConfig(OffPolicyConfig):
    """docs/spec.md#learning: MADDPG with openai/maddpg's defaults; `algo=iddpg` gives each critic only its own view."""

    name: str = "maddpg"
    lr_actor: float = 1e-2
    lr_critic: float = 1e-2
    tau: float = 0.01  # soft update of target actors and critics
    grad_clip: float = 0.5
    grad_clip_per_tensor: bool = False  # False: one norm per agent; True: each weight tensor (openai/maddpg)
    actor_reg: float = 1e-3  # times mean(pre-activation^2)
    noise_std: float = 0.1  # Gaussian exploration noise on the tanh force
    gumbel_tau: float = 1.0  # temperature of the command head's Gumbel-softmax


@register
class MADDPG(OffPolicy):
    """Deterministic actors and one critic per predator, learned from each seed's replay buffer."""

    name: ClassVar[str] = "maddpg"
    schema: ClassVar[type] = MADDPGConfig
    centralised: ClassVar[bool] = True  # each critic sees every predator's observation and action
    # 2: output layers run padded to 16 columns (`models.narrow_output`); 3: in fp32 on the CPU the critics' one
    # column is a dot product (`models.dot_output`; bf16 makes numerics 2's bits). IDDPG too.
    numerics: ClassVar[int] = 3
    actor_state: ClassVar[str] = "loss"
    actor_prefix: ClassVar[str] = ACTOR
    # 5,000 episodes: the paper protocol's first eighth, where its replicate runs' greedy captures are ~20x random's
    learns: ClassVar[LearningCheck] = LearningCheck(("experiment.episodes=5000", "experiment.num_envs=50"), 4.0)

    def __init__(self, cfg: DictConfig, env: LeaderFollowerEnv, seeds: list[int]) -> None:
        super().__init__(cfg, env, seeds)
        M = len(seeds)
        self.layout = JointLayout.of(env)
        actors = self.actors(cfg, env, self.init)
        hidden = tuple(cfg.hidden)
        critics = Critics(self.layout, hidden, self.centralised, cfg.share_follower_params, M, self.init)
        critics = critics.to(env.device)
        self.generators = self.learning_generators()
        self.policy = self.play(actors, cfg, env, self.generators)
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
        self.networks = {"loss": self.loss}  # the actors, critics and their targets
        self.optimizers = {
            "actor_opt": torch.optim.Adam(self.loss.actor_parameters(), lr=cfg.lr_actor, fused=True),
            "critic_opt": torch.optim.Adam(self.loss.critic_parameters(), lr=cfg.lr_critic, fused=True),
        }
        self.target_updater = FusedSoftUpdate(self.loss, tau=cfg.tau)

    def update(self, batch: TensorDictBase) -> TensorDictBase:
        """One update of every agent's critic and actor (of every seed), then the soft target update."""
        losses = self.loss(batch)
        # The actor loss sees detached critic params, so one backward gives each optimizer its own gradients.
        clip, per_tensor = self.cfg.grad_clip, self.cfg.grad_clip_per_tensor
        self.optimizer_step(
            losses["loss_critic"] + losses["loss_actor"],
            [(self.loss.critic_parameters(), clip, per_tensor), (self.loss.actor_parameters(), clip, per_tensor)],
        )
        self.target_updater.step()
        return losses

    def scalars(self, losses: TensorDictBase) -> dict[str, list[float]]:
        M, A = len(self.seeds), self.layout.n_agents
        return {
            "loss_critic": losses["critic_loss_per_agent"].detach().view(M, A).sum(1).tolist(),
            "loss_actor": losses["actor_loss_per_agent"].detach().view(M, A).sum(1).tolist(),
            "q_mean": losses["q_mean_per_seed"].tolist(),
        }

    @classmethod
    def actors(cls, cfg: DictConfig, env: LeaderFollowerEnv, init: list[torch.Generator]) -> Actors:
        return Actors(JointLayout.of(env), tuple(cfg.hidden), cfg.share_follower_params, len(init), init).to(env.device)

    @classmethod
    def play(cls, actors: Actors, cfg: DictConfig, env: LeaderFollowerEnv, generators: list) -> Policy:
        return Policy(actors, env.commands, cfg.noise_std, cfg.gumbel_tau, generators)

    @classmethod
    def update_cost(cls, cfg: DictConfig, env: LeaderFollowerEnv, rows: int) -> dict:
        """One update round's matmuls on `rows` transitions a seed (`round_flops`, `matmul_shapes`)."""
        layout, hidden, batch = JointLayout.of(env), tuple(cfg.hidden), rows
        flops = round_flops(layout, hidden, batch, cls.centralised)
        return {
            "flops": flops["forward"] + flops["backward"],
            "shapes": lambda seeds: matmul_shapes(layout, hidden, batch, seeds, cls.centralised),
        }


@register
class IDDPG(MADDPG):
    """MADDPG with decentralised critics: Q_i sees only agent i's observation and action."""

    name: ClassVar[str] = "iddpg"
    centralised: ClassVar[bool] = False
