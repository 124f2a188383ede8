"""MADDPG's round as it was before issue 25's faster one (a85ab84, MADDPG numerics 1): the reference that
the new round's losses, gradients and updates are held to (tests/test_round.py). The same code but for
names: the loss's networks swapped in with `to_module`, the observation part of the joint critic as a
broadcast matmul, the force's tanh on a strided slice, the padded observations padded, concatenated and
transposed, IDDPG's own actions sliced and padded agent by agent, each gradient scaled tensor by tensor,
and TorchRL's `SoftUpdate`."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from tensordict import TensorDict, TensorDictBase
from torchrl.objectives import SoftUpdate

from lf_torchrl.algorithms.maddpg_loss import MADDPGLoss
from lf_torchrl.algorithms.networks import FORCE, N_COMMANDS, JointLayout, gumbel_straight_through, joint_action


def padded_obs(td: TensorDictBase, layout: JointLayout, n_seeds: int = 1) -> torch.Tensor:
    leader = td.get(("leader", "observation"))
    followers = td.get(("followers", "observation"))
    width = layout.max_obs
    obs = torch.cat(
        [F.pad(leader, (0, width - leader.shape[-1])), F.pad(followers, (0, width - followers.shape[-1]))], -2
    )
    obs = obs.reshape(n_seeds, -1, *obs.shape[-2:]) if obs.dim() == 3 else obs
    return obs.transpose(1, 2).flatten(0, 1)


def critic_actions(self: MADDPGLoss, actions: torch.Tensor) -> torch.Tensor:
    if self.centralised:
        return actions.flatten(0, 1)
    width = self.layout.max_act
    own = [actions[:, a][..., self.action_slots[a, 0]] for a in range(self.layout.n_agents)]
    return torch.stack([F.pad(o, (0, width - o.shape[-1])) for o in own], 1).flatten(0, 1)


def ensemble(net: torch.nn.Module, x: torch.Tensor, start: int = 0) -> torch.Tensor:
    if start:
        x = F.relu(x)
    last = len(net.weights) - 1
    for i in range(start, last + 1):
        w, b = net.layer(i)
        x = torch.baddbmm(b, x, w)
        if i < last:
            x = x.relu_()
    return x


def observe(critic: torch.nn.Module, obs: torch.Tensor) -> torch.Tensor:
    w, b = critic.net.layer(0)
    w = w[:, : critic.obs_dim]
    if obs.shape[0] == w.shape[0]:
        return torch.baddbmm(b, obs, w)
    M, A = critic.n_seeds, critic.n_agents
    return (obs.unsqueeze(1) @ w.unflatten(0, (M, A))).flatten(0, 1) + b


def q_value(critic: torch.nn.Module, observed: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
    w, _ = critic.net.layer(0)
    return ensemble(critic.net, torch.baddbmm(observed, actions, w[:, critic.obs_dim :]), start=1)


def act(raw: torch.Tensor, layout: JointLayout, tau: float, generators: list | None = None) -> torch.Tensor:
    A = layout.n_agents
    raw = raw.unflatten(0, (-1, A))
    force = torch.tanh(raw[..., :FORCE])
    parts = [force[:, 0]]
    if layout.act_dims[0] > FORCE:
        parts.append(gumbel_straight_through(raw[:, 0, :, FORCE : FORCE + N_COMMANDS], tau, generators))
    parts.append(force[:, 1:].transpose(1, 2).flatten(-2))
    return torch.cat(parts, -1)


def losses(self: MADDPGLoss, td: TensorDictBase) -> TensorDictBase:
    """The old `MADDPGLoss.forward`, on `self`'s networks."""
    if td.batch_dims == 1:
        td = td.unsqueeze(0)
    layout, A, tau, gens = self.layout, self.layout.n_agents, self.gumbel_tau, self.generators
    obs, next_obs = padded_obs(td, layout), padded_obs(td.get("next"), layout)
    buffer_actions = joint_action(td, self.commands).unsqueeze(1)

    with torch.no_grad(), self._autocast():
        with self.target_actor_params.to_module(self.actor):
            next_actions = act(ensemble(self.actor.net, next_obs).float(), layout, tau, gens).unsqueeze(1)
        with self.target_critic_params.to_module(self.critic):
            observed_next = observe(self.critic, self._critic_inputs(td.get("next"), next_obs))
            q_next = q_value(self.critic, observed_next, critic_actions(self, next_actions.expand(-1, A, -1, -1)))
    q_next = q_next.float().unflatten(0, (-1, A))
    terminated = td.get(("next", "terminated")).to(q_next.dtype).unsqueeze(1)
    target = self._rewards(td) + self.gamma * (1.0 - terminated) * q_next

    with self._autocast():
        with self.critic_params.to_module(self.critic):
            observed = observe(self.critic, self._critic_inputs(td, obs))
            q = q_value(self.critic, observed, critic_actions(self, buffer_actions.expand(-1, A, -1, -1)))
        with self.actor_params.to_module(self.actor):
            raw = ensemble(self.actor.net, obs).float()
        fresh = act(raw, layout, tau, gens).unsqueeze(1)
        mixed = torch.where(self.action_slots, fresh, buffer_actions)
        with self.critic_params.detach().to_module(self.critic):
            q_fresh = q_value(self.critic, observed.detach(), critic_actions(self, mixed))
    q, q_fresh = q.float(), q_fresh.float()
    critic_loss = (q - target.flatten(0, 1)).pow(2).mean((1, 2))
    reg = (raw.pow(2) * self.own_outputs).sum(-1) / self.own_outputs.sum(-1)
    actor_loss = -q_fresh.mean((1, 2)) + self.actor_reg * reg.mean(-1)
    return TensorDict(
        {
            "loss_critic": critic_loss.sum(),
            "loss_actor": actor_loss.sum(),
            "critic_loss_per_agent": critic_loss,
            "actor_loss_per_agent": actor_loss,
        },
        batch_size=[],
    )


@torch.no_grad()
def clip_grad_norm_per_agent(params: list[torch.Tensor], max_norm: float, per_tensor: bool = False) -> torch.Tensor:
    grads = [p.grad for p in params if p.grad is not None]
    sq = torch.stack([g.pow(2).flatten(1).sum(1) for g in grads])
    norms = sq.sqrt() if per_tensor else sq.sum(0, keepdim=True).sqrt().expand_as(sq)
    scale = (max_norm / (norms + 1e-6)).clamp(max=1.0)
    for g, s in zip(grads, scale, strict=True):
        g.mul_(s.view(-1, *([1] * (g.dim() - 1))))
    return norms


def update(algo, batch: TensorDictBase) -> None:  # algo: an algorithms.maddpg.MADDPG
    """The old `MADDPG.update` on `algo`'s loss and optimizers, with a `SoftUpdate` of its own."""
    if not hasattr(algo, "_old_soft_update"):
        algo._old_soft_update = SoftUpdate(algo.loss, tau=algo.cfg.tau)
    out = losses(algo.loss, batch)
    algo.optimizers["actor_opt"].zero_grad(set_to_none=True)
    algo.optimizers["critic_opt"].zero_grad(set_to_none=True)
    (out["loss_critic"] + out["loss_actor"]).backward()
    clip_grad_norm_per_agent(algo.loss.critic_parameters(), algo.cfg.grad_clip, algo.cfg.grad_clip_per_tensor)
    clip_grad_norm_per_agent(algo.loss.actor_parameters(), algo.cfg.grad_clip, algo.cfg.grad_clip_per_tensor)
    algo.optimizers["critic_opt"].step()
    algo.optimizers["actor_opt"].step()
    algo._old_soft_update.step()
