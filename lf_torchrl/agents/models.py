"""Actors, critics and the command head of SPEC §5, every predator's network batched into one.

The four predators' MLPs are one `AgentEnsemble`: weights stacked [slots, in, out] and run with
`torch.baddbmm`, so a forward of all agents is three matmuls, not twelve small ones with a Python
loop (TorchRL's `MultiAgentMLP` needs one input width for every agent; the leader's observation is
narrower than a follower's, so inputs are zero-padded to the widest and outputs cut per agent).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torch import nn
from torchrl.envs.utils import ExplorationType, exploration_type

from lf_torchrl.env.leader_follower import N_COMMANDS, LeaderFollowerEnv

FORCE = 2  # the force head: (x, y) before tanh


class AgentEnsemble(nn.Module):
    """`n_agents` independent MLPs (ReLU) evaluated together: [A, B, in] -> [A, B, out].

    `slots[a]` names the parameter set agent a uses, so agents can share one network
    (followers with `share_follower_params`) while the batch layout stays per agent.
    """

    def __init__(self, slots: list[int], in_dim: int, out_dim: int, hidden: tuple[int, ...] = (64, 64)) -> None:
        super().__init__()
        n_slots = max(slots) + 1
        self.register_buffer("slots", torch.tensor(slots), persistent=False)
        self.shared = n_slots < len(slots)
        dims = [in_dim, *hidden, out_dim]
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for fan_in, fan_out in itertools.pairwise(dims):
            bound = 1.0 / math.sqrt(fan_in)  # nn.Linear's default init
            self.weights.append(nn.Parameter(torch.empty(n_slots, fan_in, fan_out).uniform_(-bound, bound)))
            self.biases.append(nn.Parameter(torch.empty(n_slots, 1, fan_out).uniform_(-bound, bound)))

    def layer(self, i: int) -> tuple[torch.Tensor, torch.Tensor]:
        """Weight [A, in, out] and bias [A, 1, out] of layer `i`, one slice per agent."""
        w, b = self.weights[i], self.biases[i]
        if self.shared:
            w, b = w.index_select(0, self.slots), b.index_select(0, self.slots)
        return w, b

    def forward(self, x: torch.Tensor, start: int = 0) -> torch.Tensor:
        """Layers from `start` on; with `start=1`, x is the first layer's pre-activation [A, B, hidden]."""
        if start:
            x = F.relu(x)
        last = len(self.weights) - 1
        for i in range(start, last + 1):
            w, b = self.layer(i)
            x = torch.baddbmm(b, x, w)
            if i < last:
                x = F.relu(x)
        return x


@dataclass(frozen=True)
class JointLayout:
    """Where each predator's observation and action sit, for the padded and the joint (critic) views.

    Agents are ordered leader, then followers. An agent's action is its force (2) and, for the
    leader with commands on, the command one-hot (7).
    """

    obs_dims: tuple[int, ...]
    act_dims: tuple[int, ...]

    @classmethod
    def of(cls, env: LeaderFollowerEnv) -> JointLayout:
        leader = env.observation_spec["leader", "observation"].shape[-1]
        follower = env.observation_spec["followers", "observation"].shape[-1]
        n = env.n_followers
        return cls(
            obs_dims=(leader,) + (follower,) * n,
            act_dims=(FORCE + (N_COMMANDS if env.commands else 0),) + (FORCE,) * n,
        )

    @property
    def n_agents(self) -> int:
        return len(self.obs_dims)

    @property
    def max_obs(self) -> int:
        return max(self.obs_dims)

    @property
    def max_act(self) -> int:
        return max(self.act_dims)

    @property
    def joint_obs(self) -> int:
        return sum(self.obs_dims)

    @property
    def joint_act(self) -> int:
        return sum(self.act_dims)

    def action_slots(self) -> torch.Tensor:
        """[A, joint_act] bool: which joint-action columns belong to each agent."""
        mask = torch.zeros(self.n_agents, self.joint_act, dtype=torch.bool)
        start = 0
        for a, width in enumerate(self.act_dims):
            mask[a, start : start + width] = True
            start += width
        return mask


def agent_slots(n_agents: int, share_follower_params: bool) -> list[int]:
    """Parameter slot of each agent: all distinct, or the leader alone and the followers sharing one."""
    return [0] + [1] * (n_agents - 1) if share_follower_params else list(range(n_agents))


class Actors(nn.Module):
    """Every predator's actor: padded observations [A, B, max_obs] -> raw outputs [A, B, max_act].

    Raw outputs are pre-activations: force (2, through tanh) and, for the leader, command logits (7).
    """

    def __init__(self, layout: JointLayout, hidden: tuple[int, ...], share_follower_params: bool) -> None:
        super().__init__()
        self.layout = layout
        self.net = AgentEnsemble(
            agent_slots(layout.n_agents, share_follower_params), layout.max_obs, layout.max_act, hidden
        )

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.net(obs)


class Critics(nn.Module):
    """Every predator's Q(o, a): observations and actions in, [A, B, 1] out.

    MADDPG (`centralised`): every Q_i sees the joint observation and joint action; IDDPG: its own.
    The first layer is split into an observation part and an action part, so the update computes
    the observation part once and reuses it for the actor's pass, where only the actions change.
    """

    def __init__(self, layout: JointLayout, hidden: tuple[int, ...], centralised: bool, share_follower_params: bool):
        super().__init__()
        self.obs_dim = layout.joint_obs if centralised else layout.max_obs
        act_dim = layout.joint_act if centralised else layout.max_act
        self.net = AgentEnsemble(agent_slots(layout.n_agents, share_follower_params), self.obs_dim + act_dim, 1, hidden)

    def observe(self, obs: torch.Tensor) -> torch.Tensor:
        """First-layer pre-activation of the observations, bias included: [B, D] (shared) or [A, B, D] -> [A, B, H]."""
        w, b = self.net.layer(0)
        return torch.matmul(obs, w[:, : self.obs_dim]) + b

    def forward(self, observed: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """Q from `observe(obs)` [A, B, H] and actions [A, B, act_dim]: [A, B, 1]."""
        w, _ = self.net.layer(0)
        return self.net(torch.baddbmm(observed, actions, w[:, self.obs_dim :]), start=1)


def padded_obs(td: TensorDictBase, layout: JointLayout) -> torch.Tensor:
    """Observations of every agent, zero-padded to the widest: [A, B, max_obs]."""
    leader = td.get(("leader", "observation"))  # [B, 1, D_L]
    followers = td.get(("followers", "observation"))  # [B, n, D_F]
    width = layout.max_obs
    leader = F.pad(leader, (0, width - leader.shape[-1]))
    followers = F.pad(followers, (0, width - followers.shape[-1]))
    return torch.cat([leader, followers], 1).transpose(0, 1)


def joint_obs(td: TensorDictBase) -> torch.Tensor:
    """Every agent's observation side by side, as the centralised critic sees it: [B, joint_obs]."""
    return torch.cat(
        [td.get(("leader", "observation")).flatten(1), td.get(("followers", "observation")).flatten(1)], -1
    )


def joint_action(td: TensorDictBase, commands: bool) -> torch.Tensor:
    """Every agent's action side by side, in `JointLayout` order: [B, joint_act]."""
    parts = [td.get(("leader", "action")).flatten(1)]
    if commands:
        parts.append(td.get(("leader", "command")).flatten(1))
    parts.append(td.get(("followers", "action")).flatten(1))
    return torch.cat(parts, -1)


def act(raw: torch.Tensor, layout: JointLayout, mode: str, noise_std: float, tau: float) -> list[torch.Tensor]:
    """Raw outputs [A, B, max_act] -> each agent's action [B, act_dim], in `JointLayout` order.

    mode "explore": force tanh + Gaussian noise (clipped to [-1, 1]), command Gumbel-softmax with a
    hard one-hot forward and a soft gradient (straight-through); "train": the same without force noise,
    for the actor and target updates; "greedy": tanh force, argmax command.
    """
    force = torch.tanh(raw[..., :FORCE])  # [A, B, 2]
    if mode == "explore" and noise_std > 0:
        force = (force + noise_std * torch.randn_like(force)).clamp(-1.0, 1.0)
    actions = [force[a] for a in range(layout.n_agents)]
    if layout.act_dims[0] > FORCE:
        logits = raw[0, :, FORCE : FORCE + N_COMMANDS]
        if mode == "greedy":
            command = F.one_hot(logits.argmax(-1), N_COMMANDS).to(logits.dtype)
        else:
            command = gumbel_straight_through(logits, tau)
        actions[0] = torch.cat([force[0], command], -1)
    return actions


def gumbel_straight_through(logits: torch.Tensor, tau: float) -> torch.Tensor:
    """Gumbel-softmax with a hard one-hot forward and the soft sample's gradient (straight-through).

    The same estimator as `F.gumbel_softmax(hard=True)`; the noise is drawn as -log(-log U) because
    torch's `exponential_` sampler is about 3x slower on the CPU, and this runs twice per update.
    """
    uniform = torch.rand_like(logits).clamp_(min=torch.finfo(logits.dtype).tiny)
    soft = ((logits - uniform.log_().neg_().log_()) / tau).softmax(-1)
    hard = F.one_hot(soft.argmax(-1), logits.shape[-1]).to(soft.dtype)
    return hard - soft.detach() + soft


class Policy(TensorDictModuleBase):
    """The predators' joint policy for collectors and evaluation: observations in, env actions out.

    It explores (Gaussian force noise, Gumbel command) under TorchRL's RANDOM exploration type, the
    collector's default, and acts greedily (tanh, argmax) under DETERMINISTIC.
    """

    def __init__(self, actors: Actors, commands: bool, noise_std: float, gumbel_tau: float) -> None:
        super().__init__()
        self.actors, self.commands = actors, commands
        self.noise_std, self.gumbel_tau = noise_std, gumbel_tau
        self.in_keys = [("leader", "observation"), ("followers", "observation")]
        self.out_keys = [("leader", "action"), ("followers", "action")] + ([("leader", "command")] if commands else [])

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        layout = self.actors.layout
        mode = "greedy" if exploration_type() in (ExplorationType.DETERMINISTIC, ExplorationType.MODE) else "explore"
        actions = act(self.actors(padded_obs(td, layout)), layout, mode, self.noise_std, self.gumbel_tau)
        B = actions[0].shape[0]
        td.set(("leader", "action"), actions[0][:, :FORCE].reshape(B, 1, FORCE))
        if self.commands:
            td.set(("leader", "command"), actions[0][:, FORCE:].reshape(B, 1, N_COMMANDS))
        td.set(("followers", "action"), torch.stack(actions[1:], 1))
        return td
