"""MADDPG (Lowe et al. 2017) as a TorchRL `LossModule` spanning the leader and followers groups.

TorchRL has no MADDPG loss, and its multi-agent recipes keep a critic inside one group; here every
predator's critic sees both groups. For agent i (docs/spec.md#learning, one line per equation):

    y_i       = r_i + gamma * (1 - terminated) * Q'_i(o', mu'_1(o'_1), ..., mu'_N(o'_N))
    L_Q(i)    = mean (Q_i(o, a_1, ..., a_N) - y_i)^2
    L_mu(i)   = -mean Q_i(o, a_1, ..., mu_i(o_i), ..., a_N) + reg * mean(pre-activation_i^2)

where a_j are the replay buffer's actions and mu_i(o_i) agent i's fresh action. With
`centralised=False` (IDDPG) Q_i sees only (o_i, a_i). Episodes end by truncation only, so the target
always bootstraps (`terminated` is False in this game). The target networks are the loss's target
parameters (TorchRL's `convert_to_functional`), passed to the networks, not swapped in.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictParams
from torchrl.objectives import LossModule

from lf_torchrl.algorithms.base import PRECISIONS
from lf_torchrl.algorithms.networks import Actors, Critics, JointLayout, act, joint_action, joint_obs, padded_obs


class MADDPGLoss(LossModule):
    """Critic and actor losses of every predator from one replay batch; per-agent values in the output.

    With `n_seeds` M > 1 (seeds trained together) the batch is [M, B], seed m's transitions only, and
    every seed is its own MADDPG: its critics see only its own agents, and since the losses are summed,
    no seed's loss reaches another's weights. `precision="bf16"` runs the networks' matmuls under
    bf16 autocast; weights, targets and losses stay fp32. `generators` (one per seed) draw the
    Gumbel noise; None uses torch's global generator.
    """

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
        precision: str = "fp32",
        generators: list[torch.Generator] | None = None,
    ) -> None:
        super().__init__()
        if precision not in PRECISIONS:
            raise ValueError(f"algo.precision={precision!r} is not allowed: one of {PRECISIONS}")
        self.layout: JointLayout = actors.layout
        self.n_seeds = actors.n_seeds
        self.commands = self.layout.act_dims[0] > self.layout.act_dims[1]
        self.centralised, self.gamma, self.actor_reg, self.gumbel_tau = centralised, gamma, actor_reg, gumbel_tau
        self.precision, self.generators = precision, generators
        self.convert_to_functional(actors, "actor", create_target_params=True)
        self.convert_to_functional(critics, "critic", create_target_params=True)
        layout, device = self.layout, actors.net.weights[0].device  # the networks' device: the loss is not moved
        self.register_buffer("action_slots", layout.action_slots().unsqueeze(1).to(device), persistent=False)
        own = torch.zeros(layout.n_agents, layout.max_act, dtype=torch.bool)  # outputs each agent really uses
        for a, width in enumerate(layout.act_dims):
            own[a, :width] = True
        self.register_buffer("own_outputs", own.unsqueeze(1).repeat(self.n_seeds, 1, 1).to(device), persistent=False)
        columns = torch.full((layout.n_agents, layout.max_act), layout.joint_act)  # IDDPG: each agent's own action
        for a, slot in enumerate(layout.action_slots()):
            columns[a, : int(slot.sum())] = slot.nonzero().squeeze(1)
        self.register_buffer("own_actions", columns[:, None].to(device), persistent=False)  # [A, 1, max_act]

    def actor_parameters(self) -> list[torch.nn.Parameter]:
        """The trainable tensors of every actor (ensembles: row m * A + a is seed m's agent a)."""
        return [p for p in self.actor_params.values(True, True) if p.requires_grad]

    def critic_parameters(self) -> list[torch.nn.Parameter]:
        """The trainable tensors of every critic."""
        return [p for p in self.critic_params.values(True, True) if p.requires_grad]

    # ---------------------------------------------------------------- pieces

    def _autocast(self):
        device = self.action_slots.device.type
        return torch.autocast(device, dtype=torch.bfloat16, enabled=self.precision == "bf16")

    def _rewards(self, td: TensorDictBase) -> torch.Tensor:
        """r_i per agent: [M, A, B, 1]."""
        leader, followers = td.get(("next", "leader", "reward")), td.get(("next", "followers", "reward"))
        return torch.cat([leader, followers], -2).transpose(1, 2)

    def _critic_inputs(self, td: TensorDictBase, padded: torch.Tensor) -> torch.Tensor:
        """What each Q_i observes: its seed's joint observation [M, B, joint_obs] (MADDPG) or its own [M*A, B, D]."""
        return joint_obs(td) if self.centralised else padded

    def _critic_actions(self, actions: torch.Tensor) -> torch.Tensor:
        """Joint actions [M, A, B, joint_act] as each Q_i takes them, [M * A, B, .]: all (MADDPG) or its own slot."""
        if self.centralised:
            return actions.flatten(0, 1)
        padded = F.pad(actions, (0, 1))  # a zero column at joint_act, where `own_actions` points for padding
        return padded.gather(-1, self.own_actions.expand(*actions.shape[:-1], -1)).flatten(0, 1)

    # ---------------------------------------------------------------- the losses

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        if td.batch_dims == 1:  # one seed's batch [B]
            td = td.unsqueeze(0)
        layout, A, tau, gens = self.layout, self.layout.n_agents, self.gumbel_tau, self.generators
        obs, next_obs = padded_obs(td, layout), padded_obs(td.get("next"), layout)  # [M * A, B, max_obs]
        buffer_actions = joint_action(td, self.commands).unsqueeze(1)  # [M, 1, B, joint_act]

        actor, critic = self.actor, self.critic  # their own weights; a target or frozen copy is passed in
        with torch.no_grad(), self._autocast():
            next_actions = act(actor(next_obs, self.target_actor_params).float(), layout, "train", 0.0, tau, gens)
            next_actions = self._critic_actions(next_actions.unsqueeze(1).expand(-1, A, -1, -1))
            observed_next = critic.observe(self._critic_inputs(td.get("next"), next_obs), self.target_critic_params)
            q_next = critic(observed_next, next_actions, self.target_critic_params)
        q_next = q_next.float().unflatten(0, (-1, A))  # [M, A, B, 1]
        terminated = td.get(("next", "terminated")).to(q_next.dtype).unsqueeze(1)  # [M, 1, B, 1]: always 0 here
        target = self._rewards(td) + self.gamma * (1.0 - terminated) * q_next

        with self._autocast():
            observed = critic.observe(self._critic_inputs(td, obs))
            q = critic(observed, self._critic_actions(buffer_actions.expand(-1, A, -1, -1)))
            raw = actor(obs).float()  # the heads (tanh, Gumbel) run in fp32
            fresh = act(raw, layout, "train", 0.0, tau, gens).unsqueeze(1)  # [M, 1, B, joint_act]
            # Agent i's critic gets agent i's fresh action and everyone else's from the buffer; the critic is
            # frozen here (detached weights and observation term), so this loss trains the actors only.
            mixed = torch.where(self.action_slots, fresh, buffer_actions)  # [M, A, B, joint_act]
            q_fresh = critic(observed.detach(), self._critic_actions(mixed), self.critic_params.detach())
        q, q_fresh = q.float(), q_fresh.float()
        critic_loss = (q - target.flatten(0, 1)).pow(2).mean((1, 2))  # [M * A]
        reg = (raw.pow(2) * self.own_outputs).sum(-1) / self.own_outputs.sum(-1)  # [M * A, B]
        actor_loss = -q_fresh.mean((1, 2)) + self.actor_reg * reg.mean(-1)  # [M * A]

        return TensorDict(
            {
                "loss_critic": critic_loss.sum(),
                "loss_actor": actor_loss.sum(),
                "critic_loss_per_agent": critic_loss,
                "actor_loss_per_agent": actor_loss,
                "q_mean": q.detach().mean(),
                "q_mean_per_seed": q.detach().unflatten(0, (-1, A)).mean((1, 2, 3)),
            },
            batch_size=[],
        )
