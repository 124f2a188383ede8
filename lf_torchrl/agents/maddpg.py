"""MADDPG (Lowe et al. 2017) as a TorchRL `LossModule` spanning the leader and followers groups.

TorchRL has no MADDPG loss, and its multi-agent recipes keep a critic inside one group; here every
predator's critic sees both groups. For agent i (SPEC §5, one line per equation):

    y_i       = r_i + gamma * (1 - terminated) * Q'_i(o', mu'_1(o'_1), ..., mu'_N(o'_N))
    L_Q(i)    = mean (Q_i(o, a_1, ..., a_N) - y_i)^2
    L_mu(i)   = -mean Q_i(o, a_1, ..., mu_i(o_i), ..., a_N) + reg * mean(pre-activation_i^2)

where a_j are the replay buffer's actions and mu_i(o_i) agent i's fresh action. With
`centralised=False` (IDDPG) Q_i sees only (o_i, a_i). Episodes end by truncation only, so the target
always bootstraps (`terminated` is False in this game). Targets are soft-updated by
`torchrl.objectives.SoftUpdate`.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictParams
from torchrl.objectives import LossModule

from lf_torchrl.agents.models import Actors, Critics, JointLayout, act, joint_action, joint_obs, padded_obs


class MADDPGLoss(LossModule):
    """Critic and actor losses of every predator from one replay batch; per-agent values in the output."""

    actor: Actors
    critic: Critics
    actor_params: TensorDictParams
    critic_params: TensorDictParams
    target_actor_params: TensorDictParams
    target_critic_params: TensorDictParams

    def __init__(
        self,
        actors: Actors,
        critics: Critics,
        *,
        centralised: bool = True,
        gamma: float = 0.95,
        actor_reg: float = 1e-3,
        gumbel_tau: float = 1.0,
    ) -> None:
        super().__init__()
        self.layout: JointLayout = actors.layout
        self.commands = self.layout.act_dims[0] > self.layout.act_dims[1]
        self.centralised, self.gamma, self.actor_reg, self.gumbel_tau = centralised, gamma, actor_reg, gumbel_tau
        self.convert_to_functional(actors, "actor", create_target_params=True)
        self.convert_to_functional(critics, "critic", create_target_params=True)
        layout = self.layout
        self.register_buffer("action_slots", layout.action_slots().unsqueeze(1), persistent=False)  # [A, 1, joint]
        own = torch.zeros(layout.n_agents, layout.max_act, dtype=torch.bool)  # outputs each agent really uses
        for a, width in enumerate(layout.act_dims):
            own[a, :width] = True
        self.register_buffer("own_outputs", own.unsqueeze(1), persistent=False)  # [A, 1, max_act]

    def actor_parameters(self) -> list[torch.nn.Parameter]:
        """The trainable tensors of every actor (ensembles: slot a is agent a's)."""
        return [p for p in self.actor_params.values(True, True) if p.requires_grad]

    def critic_parameters(self) -> list[torch.nn.Parameter]:
        """The trainable tensors of every critic."""
        return [p for p in self.critic_params.values(True, True) if p.requires_grad]

    # ---------------------------------------------------------------- pieces

    def _rewards(self, td: TensorDictBase) -> torch.Tensor:
        """r_i per agent: [A, B, 1]."""
        leader, followers = td.get(("next", "leader", "reward")), td.get(("next", "followers", "reward"))
        return torch.cat([leader, followers], 1).transpose(0, 1)

    def _critic_inputs(self, td: TensorDictBase, padded: torch.Tensor) -> torch.Tensor:
        """What each Q_i observes: the joint observation [B, joint_obs] (MADDPG) or its own [A, B, max_obs]."""
        return joint_obs(td) if self.centralised else padded

    def _critic_actions(self, actions: torch.Tensor) -> torch.Tensor:
        """Joint actions [A, B, joint_act] as each Q_i takes them: all (MADDPG) or its own slot, left-aligned."""
        if self.centralised:
            return actions
        own = [actions[a][:, self.action_slots[a, 0]] for a in range(self.layout.n_agents)]
        return torch.stack([F.pad(o, (0, self.layout.max_act - o.shape[-1])) for o in own])

    # ---------------------------------------------------------------- the losses

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        A = self.layout.n_agents
        obs, next_obs = padded_obs(td, self.layout), padded_obs(td.get("next"), self.layout)
        buffer_actions = joint_action(td, self.commands).expand(A, -1, -1)  # [A, B, joint_act]

        with torch.no_grad():
            with self.target_actor_params.to_module(self.actor):
                raw_next = self.actor(next_obs)
            next_actions = torch.cat(act(raw_next, self.layout, "train", 0.0, self.gumbel_tau), -1)
            with self.target_critic_params.to_module(self.critic):
                observed_next = self.critic.observe(self._critic_inputs(td.get("next"), next_obs))
                q_next = self.critic(observed_next, self._critic_actions(next_actions.expand(A, -1, -1)))
            terminated = td.get(("next", "terminated")).to(q_next.dtype)  # [B, 1]: always 0 here
            target = self._rewards(td) + self.gamma * (1.0 - terminated) * q_next

        with self.critic_params.to_module(self.critic):
            observed = self.critic.observe(self._critic_inputs(td, obs))
            q = self.critic(observed, self._critic_actions(buffer_actions))
        critic_loss = (q - target).pow(2).mean((1, 2))  # [A]

        with self.actor_params.to_module(self.actor):
            raw = self.actor(obs)
        fresh = torch.cat(act(raw, self.layout, "train", 0.0, self.gumbel_tau), -1).expand(A, -1, -1)
        # Agent i's critic gets agent i's fresh action and everyone else's from the buffer; the critic is
        # frozen here (detached weights and observation term), so this loss trains the actors only.
        mixed = torch.where(self.action_slots, fresh, buffer_actions)
        with self.critic_params.detach().to_module(self.critic):
            q_fresh = self.critic(observed.detach(), self._critic_actions(mixed))
        reg = (raw.pow(2) * self.own_outputs).sum(-1) / self.own_outputs.sum(-1)  # [A, B]
        actor_loss = -q_fresh.mean((1, 2)) + self.actor_reg * reg.mean(-1)  # [A]

        return TensorDict(
            {
                "loss_critic": critic_loss.sum(),
                "loss_actor": actor_loss.sum(),
                "critic_loss_per_agent": critic_loss,
                "actor_loss_per_agent": actor_loss,
                "q_mean": q.detach().mean(),
            },
            batch_size=[],
        )


@torch.no_grad()
def clip_grad_norm_per_agent(params, max_norm: float, per_tensor: bool = False) -> torch.Tensor:
    """Clip each agent's gradients to `max_norm`; returns the norms before clipping.

    Parameters are ensembles, [slots, ...]: slot s of every tensor is agent s's. By default an agent's
    norm is taken over all its tensors, as `clip_grad_norm_` would for its own network; `per_tensor`
    clips each of its tensors on its own, as openai/maddpg's per-variable `clip_by_norm` does.
    """
    grads = [p.grad for p in params if p.grad is not None]
    sq = torch.stack([g.pow(2).flatten(1).sum(1) for g in grads])  # [tensors, slots]
    norms = sq.sqrt() if per_tensor else sq.sum(0, keepdim=True).sqrt().expand_as(sq)
    scale = (max_norm / (norms + 1e-6)).clamp(max=1.0)
    for g, s in zip(grads, scale, strict=True):
        g.mul_(s.view(-1, *([1] * (g.dim() - 1))))
    return norms
