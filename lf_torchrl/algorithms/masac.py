"""MASAC (centralised twin critics) and ISAC (each critic sees its own agent only): soft actor-critic (Haarnoja et
al. 2018) for this game's mixed action, S seeds stacked, over the same replay machinery as MADDPG.

Each predator's actor writes a tanh-Gaussian force (mean and log-std of 2 pre-tanh units) and, for the leader with
commands on, the logits of a categorical over the 7 commands. Every agent has twin critics Q_1, Q_2 and their
targets; each action head has a learned temperature (alpha_f per agent, alpha_c for the command). For agent i:

    V_i(s')    = sum_c pi_c(c|o'_L) min_k Q'_ik(o', f'(o'), c) - alpha_f,i log pi_f,i(f'_i|o'_i)
                 [leader: - alpha_c sum_c pi_c(c|o'_L) log pi_c(c|o'_L)]        f' ~ pi_f (reparametrised)
    y_i        = r_i + gamma * (1 - terminated) * V_i(s')
    L_Q(i)     = sum_k mean (Q_ik(o, a) - y_i)^2                                a: the buffer's joint action
    L_pi(i)    = mean [alpha_f,i log pi_f,i(f_i|o_i) - min_k Q_ik(o, f_i, a_-i)]    (critics frozen)
                 leader: the command's part exactly, sum_c pi_c(c) [alpha_c log pi_c(c) - min_k Q_Lk(o, f_L, c, a_-L)]
    L_alpha    = -log alpha_f,i (log pi_f,i + H_f) - log alpha_c (H_c - H(pi_c))   (targets H_f = -2, H_c = frac log 7)

The expectation over the commands is exact, not sampled: the critic's first layer is linear in the action, so its
pre-activation under each of the 7 commands is the one without a command plus that command's weight row, and only
the layers after it run seven times (`Q.per_command`). The other agents' actions in the actor loss are the
buffer's, as MADDPG's; a follower's centralised critic reads the leader's command from the buffer there, and under
every command weighted by pi_c' in the target.

Written by hand, not TorchRL's `SACLoss` / `DiscreteSACLoss`: those take one group's actor and a critic of that
group's keys, and neither mixes a Gaussian and a categorical head in one agent; here one critic spans the leader and
the followers. Sampling draws from each seed's own generator (torch's distributions draw from the global one).
"""

from __future__ import annotations

import copy
import itertools
import math
from dataclasses import dataclass
from typing import ClassVar

import torch
import torch.nn.functional as F
from omegaconf import DictConfig
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torch import nn
from torchrl.envs.utils import ExplorationType, exploration_type

from lf_torchrl.algorithms.base import LearningCheck, OffPolicy, OffPolicyConfig, refuse_unless, register
from lf_torchrl.algorithms.networks import (
    FORCE,
    AgentEnsemble,
    Critics,
    JointLayout,
    agent_slots,
    draw,
    joint_action,
    joint_obs,
    padded_obs,
)
from lf_torchrl.env.leader_follower import N_COMMANDS, LeaderFollowerEnv

LOG_STD = (-5.0, 2.0)  # the force's log-std, squashed into this range (as TorchRL's and CleanRL's SAC)


@dataclass
class MASACConfig(OffPolicyConfig):
    """docs/spec.md#max-entropy-off-policy: MASAC; `algo=isac` gives each critic only its own view."""

    name: str = "masac"
    lr_actor: float = (
        1e-2  # MADDPG's optimiser (lr and grad_clip): studies/masac_pilot chose it (case 1 learns with it)
    )
    lr_critic: float = 1e-2
    lr_alpha: float = 1e-3  # the temperatures' Adam
    tau: float = 0.01  # soft update of the target critics
    alpha_init: float = 0.1  # every temperature's start
    force_target_entropy: float = -2.0  # H_f: minus the force's dimensions
    command_target_entropy: float = 0.5  # H_c as a fraction of log 7 (the uniform command's entropy)
    grad_clip: float = 0.5  # one norm per agent, actors and critics


class SoftActors(nn.Module):
    """Every predator's actor for `n_seeds` seeds: padded observations [M * A, B, max_obs] -> raw [M * A, B, out]:
    the force's mean (2) and log-std (2) before tanh, and for the leader with commands the 7 command logits."""

    def __init__(self, layout: JointLayout, cfg: DictConfig, n_seeds: int, generators: list) -> None:
        super().__init__()
        self.layout, self.n_seeds = layout, n_seeds
        self.commands = layout.act_dims[0] > FORCE
        out = 2 * FORCE + (N_COMMANDS if self.commands else 0)
        slots = agent_slots(layout.n_agents, cfg.share_follower_params)
        self.net = AgentEnsemble(slots, layout.max_obs, out, tuple(cfg.hidden), n_seeds, generators)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.net(obs)


@dataclass
class Heads:
    """The distributions an actor pass gives, per seed: force [M, A, B, 2] (mean, std before tanh) and command
    probabilities [M, B, 7] (None under non-COM)."""

    mean: torch.Tensor
    std: torch.Tensor
    log_std: torch.Tensor
    logits: torch.Tensor | None

    @classmethod
    def of(cls, raw: torch.Tensor, n_agents: int) -> Heads:
        raw = raw.float().unflatten(0, (-1, n_agents))  # [M, A, B, out]
        lo, hi = LOG_STD
        log_std = lo + 0.5 * (hi - lo) * (torch.tanh(raw[..., FORCE : 2 * FORCE]) + 1)
        logits = raw[:, 0, :, 2 * FORCE :] if raw.shape[-1] > 2 * FORCE else None
        return cls(raw[..., :FORCE], log_std.exp(), log_std, logits)

    def force(self, generators: list[torch.Generator] | None) -> tuple[torch.Tensor, torch.Tensor]:
        """A reparametrised force sample tanh(mean + std * eps) [M, A, B, 2] and its log-prob [M, A, B]."""
        eps = draw(torch.randn, self.mean.shape, generators, self.mean)
        u = self.mean + self.std * eps
        # log N(u; mean, std) - log |d tanh(u)/du|, the latter as 2 (log 2 - u - softplus(-2u)) (stable)
        log_prob = -0.5 * eps.pow(2) - self.log_std - 0.5 * math.log(2 * math.pi)
        log_prob = log_prob - 2 * (math.log(2) - u - F.softplus(-2 * u))
        return torch.tanh(u), log_prob.sum(-1)

    def command(self) -> tuple[torch.Tensor, torch.Tensor]:
        """The command's probabilities and log-probabilities [M, B, 7]."""
        log_p = self.logits.log_softmax(-1)
        return log_p.exp(), log_p


class TwinCritics(nn.Module):
    """Q_1 and Q_2 of every predator (`Critics` each), and their values under each command (`per_command`)."""

    def __init__(self, layout: JointLayout, cfg: DictConfig, centralised: bool, n_seeds: int, gens: list) -> None:
        super().__init__()
        hidden, share = tuple(cfg.hidden), cfg.share_follower_params
        self.q1 = Critics(layout, hidden, centralised, share, n_seeds, gens)
        self.q2 = Critics(layout, hidden, centralised, share, n_seeds, gens)
        self.obs_dim = self.q1.obs_dim

    def observe(self, inputs: torch.Tensor, params: TensorDictBase | None) -> list[torch.Tensor]:
        return [q.observe(inputs, _part(params, k)) for k, q in (("q1", self.q1), ("q2", self.q2))]

    def forward(self, observed: list[torch.Tensor], actions: torch.Tensor, params: TensorDictBase | None = None):
        """min(Q_1, Q_2) and both: [M * A, B, 1] each, from `observe`'s output and actions [M * A, B, act_dim]."""
        pairs = zip((("q1", self.q1), ("q2", self.q2)), observed, strict=True)
        qs = [q(o, actions, _part(params, k)) for (k, q), o in pairs]
        return torch.minimum(*qs), qs

    def per_command(
        self,
        observed: list[torch.Tensor],
        actions: torch.Tensor,
        columns: slice,
        sees: torch.Tensor,
        params: TensorDictBase | None = None,
    ) -> torch.Tensor:
        """min(Q_1, Q_2) of each agent under each of the 7 commands [M * A, 7, B, 1]: `actions` with zeros in the
        command's `columns`, each agent's first-layer pre-activation plus command c's weight row where `sees`
        [M * A] is set. An agent whose critic does not see the command (a follower in the actor loss, where it
        reads the buffer's command; every follower of ISAC) is run once and its value repeated seven times."""
        out = []
        every = bool(sees.all())
        for (k, q), o in zip((("q1", self.q1), ("q2", self.q2)), observed, strict=True):
            net = _part(_part(params, k), "net")
            w, _ = q.net.layer(0, net)
            w_act = w[:, self.obs_dim :]  # [M * A, act_dim, H]
            pre = torch.baddbmm(o, actions, w_act)  # [M * A, B, H]
            if every:
                pre = (pre.unsqueeze(1) + w_act[:, columns].unsqueeze(2)).flatten(1, 2)  # [M * A, 7 * B, H]
                out.append(q.net(pre, start=1, params=net).unflatten(1, (N_COMMANDS, -1)))
                continue
            seen = (pre[sees].unsqueeze(1) + w_act[sees][:, columns].unsqueeze(2)).flatten(1, 2)  # [R, 7 * B, H]
            seen = self._later(q, seen, net, sees).unflatten(1, (N_COMMANDS, -1))  # [R, 7, B, 1]
            once = self._later(q, pre[~sees], net, ~sees).unsqueeze(1).expand(-1, N_COMMANDS, -1, -1)
            value = seen.new_empty(pre.shape[0], N_COMMANDS, pre.shape[1], 1)
            value = value.index_put((sees.nonzero().squeeze(1),), seen).index_put(((~sees).nonzero().squeeze(1),), once)
            out.append(value)
        return torch.minimum(*out)

    @staticmethod
    def _later(q: Critics, x: torch.Tensor, net: TensorDictBase | None, rows: torch.Tensor) -> torch.Tensor:
        """The layers after the first of critic `q` for the agent rows `rows` [M * A] alone (x: their
        pre-activations [R, ., H]), with each row's own weights."""
        n = len(q.net.weights)
        per_row = [q.net.layer(i, net) for i in range(1, n)]
        sub = TensorDict(
            {
                "weights": {str(i): w[rows] for i, (w, _) in enumerate(per_row, 1)},
                "biases": {str(i): b[rows] for i, (_, b) in enumerate(per_row, 1)},
            }
        )
        return q.net(x, start=1, per_slot=True, params=sub)


def _part(params: TensorDictBase | None, key: str) -> TensorDictBase | None:
    return None if params is None else params.get(key)


class SoftPolicy(TensorDictModuleBase):
    """The predators' joint policy for collectors and evaluation: under TorchRL's RANDOM exploration type it samples
    (a tanh-Gaussian force, a categorical command), each seed's block of games from its own generator; under
    DETERMINISTIC it plays tanh of the mean and the most likely command."""

    def __init__(self, actors: SoftActors, commands: bool, generators: list[torch.Generator]) -> None:
        super().__init__()
        self.actors, self.commands, self.generators = actors, commands, generators
        self.in_keys = [("leader", "observation"), ("followers", "observation")]
        self.out_keys = [("leader", "action"), ("followers", "action")] + ([("leader", "command")] if commands else [])

    def distributions(self, td: TensorDictBase) -> TensorDictBase:
        """`td` with each group's force distribution, the Normal before tanh ("params", group, "action", "loc" |
        "scale"): what the channel card's divergences read."""
        layout, M = self.actors.layout, self.actors.n_seeds
        heads = Heads.of(self.actors(padded_obs(td, layout, M)), layout.n_agents)
        loc, scale = (
            t.transpose(1, 2).flatten(0, 1).reshape(*td.batch_size, layout.n_agents, FORCE)
            for t in (heads.mean, heads.std)
        )  # [M, A, B, 2] -> [.., A, 2]
        groups = {"leader": slice(0, 1), "followers": slice(1, None)}
        params = {g: {"action": {"loc": loc[..., s, :], "scale": scale[..., s, :]}} for g, s in groups.items()}
        td.set("params", TensorDict(params, td.batch_size))
        return td

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        layout, M = self.actors.layout, self.actors.n_seeds
        greedy = exploration_type() in (ExplorationType.DETERMINISTIC, ExplorationType.MODE)
        heads = Heads.of(self.actors(padded_obs(td, layout, M)), layout.n_agents)
        force = torch.tanh(heads.mean) if greedy else heads.force(self.generators)[0]  # [M, A, B, 2]
        dtype = td.get(("leader", "observation")).dtype
        force = force.transpose(1, 2).flatten(0, 1).to(dtype)  # [M * B, A, 2]
        td.set(("leader", "action"), force[:, :1])
        td.set(("followers", "action"), force[:, 1:])
        if self.commands:
            logits = heads.logits  # [M, B, 7]
            if not greedy:  # Gumbel-max: a categorical sample from each seed's generator
                uniform = draw(torch.rand, logits.shape, self.generators, logits).clamp_(min=torch.finfo().tiny)
                logits = logits - uniform.log_().neg_().log_()
            command = F.one_hot(logits.argmax(-1), N_COMMANDS).to(dtype)
            td.set(("leader", "command"), command.flatten(0, 1).unsqueeze(1))
        return td


class MASACLoss(nn.Module):
    """The critics', actors' and temperatures' losses of every predator of every seed from one replay batch [M, B];
    per-agent values in the output. Seeds are separate terms of separate weights (their sum is backpropagated)."""

    def __init__(
        self, actors: SoftActors, critics: TwinCritics, cfg: DictConfig, centralised: bool, generators: list
    ) -> None:
        super().__init__()
        layout = self.layout = actors.layout
        M, A, device = actors.n_seeds, layout.n_agents, actors.net.weights[0].device
        self.actor, self.critic = actors, critics
        self.target = copy.deepcopy(critics).requires_grad_(False)
        self.commands, self.centralised, self.generators = actors.commands, centralised, generators
        self.gamma = cfg.gamma
        self.log_alpha_force = nn.Parameter(torch.full((M * A,), math.log(cfg.alpha_init), device=device))
        self.log_alpha_command = nn.Parameter(torch.full((M,), math.log(cfg.alpha_init), device=device))
        self.force_target = float(cfg.force_target_entropy)
        self.command_target = float(cfg.command_target_entropy) * math.log(N_COMMANDS)
        self.register_buffer("action_slots", layout.action_slots().unsqueeze(1).to(device), persistent=False)
        columns = torch.full((A, layout.max_act), layout.joint_act)  # ISAC: each agent's own action, padded
        for a, slot in enumerate(layout.action_slots()):
            columns[a, : int(slot.sum())] = slot.nonzero().squeeze(1)
        self.register_buffer("own_actions", columns[:, None].to(device), persistent=False)
        self.command_columns = slice(FORCE, FORCE + N_COMMANDS)  # in the joint action and in the leader's own
        leader = torch.zeros(M, A, dtype=torch.bool)
        leader[:, 0] = True
        sees = torch.ones(M, A, dtype=torch.bool) if centralised else leader  # whose critic reads the command
        self.register_buffer("leader_rows", leader.flatten().to(device), persistent=False)
        self.register_buffer("sees_command", sees.flatten().to(device), persistent=False)

    def actor_parameters(self) -> list[nn.Parameter]:
        return list(self.actor.parameters())

    def critic_parameters(self) -> list[nn.Parameter]:
        return list(self.critic.parameters())

    def alpha_parameters(self) -> list[nn.Parameter]:
        return [self.log_alpha_force, self.log_alpha_command]

    def target_pairs(self) -> tuple[list[torch.Tensor], list[torch.Tensor]]:
        return list(self.target.parameters()), list(self.critic.parameters())

    def _critic_actions(self, actions: torch.Tensor) -> torch.Tensor:
        """Joint actions [M, A, B, joint_act] as each Q_i takes them, [M * A, B, .]: all (MASAC) or its own (ISAC)."""
        if self.centralised:
            return actions.flatten(0, 1)
        padded = F.pad(actions, (0, 1))  # a zero column at joint_act, where `own_actions` points for padding
        return padded.gather(-1, self.own_actions.expand(*actions.shape[:-1], -1)).flatten(0, 1)

    def _joint(self, force: torch.Tensor, command: torch.Tensor | None) -> torch.Tensor:
        """Forces [M, A, B, 2] (and a command [M, B, 7]) -> joint actions [M, B, joint_act] (`JointLayout` order)."""
        parts = [force[:, 0]] + ([command] if command is not None else []) + [force[:, 1:].transpose(1, 2).flatten(-2)]
        return torch.cat(parts, -1)

    def forward(self, td: TensorDictBase, autocast) -> TensorDictBase:
        if td.batch_dims == 1:  # one seed's batch [B]
            td = td.unsqueeze(0)
        layout, A, gens = self.layout, self.layout.n_agents, self.generators
        obs, next_obs = padded_obs(td, layout), padded_obs(td.get("next"), layout)  # [M * A, B, max_obs]
        inputs = joint_obs if self.centralised else None
        alpha_f = self.log_alpha_force.detach().exp().unflatten(0, (-1, A))  # [M, A]
        alpha_c = self.log_alpha_command.detach().exp()  # [M]
        rewards = torch.cat([td.get(("next", "leader", "reward")), td.get(("next", "followers", "reward"))], -2)
        rewards = rewards.transpose(1, 2)  # [M, A, B, 1]

        # ---- the soft target
        with torch.no_grad(), autocast():
            nxt = Heads.of(self.actor(next_obs), A)
            force, log_pf = nxt.force(gens)  # [M, A, B, 2], [M, A, B]
            entropy_term = alpha_f[..., None] * log_pf  # [M, A, B]
            zero = nxt.mean.new_zeros(nxt.mean.shape[0], nxt.mean.shape[2], N_COMMANDS) if self.commands else None
            actions = self._critic_actions(self._joint(force, zero).unsqueeze(1).expand(-1, A, -1, -1))
            observed = self.target.observe(inputs(td.get("next")) if inputs else next_obs, None)
            if self.commands:
                p, log_p = nxt.command()  # [M, B, 7]
                q7 = self.target.per_command(observed, actions, self.command_columns, self.sees_command)
                q7 = q7.float().unflatten(0, (-1, A)).squeeze(-1)  # [M, A, 7, B]
                q_next = (q7 * p.transpose(1, 2).unsqueeze(1)).sum(2)  # [M, A, B]: exact over the commands
                command_term = alpha_c[:, None] * (p * log_p).sum(-1)  # [M, B]
                entropy_term = entropy_term + F.pad(command_term.unsqueeze(1), (0, 0, 0, A - 1))
            else:
                q_next = self.target(observed, actions)[0].float().unflatten(0, (-1, A)).squeeze(-1)
        terminated = td.get(("next", "terminated")).float().squeeze(-1).unsqueeze(1)  # [M, 1, B]: always 0 here
        target = rewards.squeeze(-1) + self.gamma * (1.0 - terminated) * (q_next - entropy_term)  # [M, A, B]

        # ---- the critics
        buffer = joint_action(td, self.commands).unsqueeze(1)  # [M, 1, B, joint_act]
        with autocast():
            observed = self.critic.observe(inputs(td) if inputs else obs, None)
            _, qs = self.critic(observed, self._critic_actions(buffer.expand(-1, A, -1, -1)))
        y = target.flatten(0, 1).unsqueeze(-1)  # [M * A, B, 1]
        critic_loss = sum((q.float() - y).pow(2).mean((1, 2)) for q in qs)  # [M * A]

        # ---- the actors (critics frozen: detached weights and observation terms)
        frozen = TensorDict.from_module(self.critic).detach()
        observed = [o.detach() for o in observed]
        with autocast():
            now = Heads.of(self.actor(obs), A)
            force, log_pf = now.force(gens)
            # Agent i's critic gets agent i's fresh action and everyone else's from the buffer; the leader's own
            # command columns are zeros, for `per_command` to enumerate (a follower's critic reads the buffer's).
            zero = now.mean.new_zeros(now.mean.shape[0], now.mean.shape[2], N_COMMANDS) if self.commands else None
            mixed = torch.where(self.action_slots, self._joint(force, zero).unsqueeze(1), buffer)  # [M, A, B, J]
            if self.commands:
                p, log_p = now.command()
                q7 = self.critic.per_command(
                    observed, self._critic_actions(mixed), self.command_columns, self.leader_rows, frozen
                )
                q7 = q7.float().unflatten(0, (-1, A)).squeeze(-1)  # [M, A, 7, B]
                q_leader = (q7[:, 0] * p.transpose(1, 2)).sum(1)  # [M, B]: exact over the leader's commands
                q_fresh = torch.cat([q_leader.unsqueeze(1), q7[:, 1:, 0]], 1)  # a follower's 7 values are one
                command_term = alpha_c[:, None] * (p * log_p).sum(-1)  # [M, B]
            else:
                q_fresh = self.critic(observed, self._critic_actions(mixed), frozen)[0].float()
                q_fresh = q_fresh.unflatten(0, (-1, A)).squeeze(-1)  # [M, A, B]
        actor_loss = alpha_f[..., None] * log_pf - q_fresh  # [M, A, B]
        if self.commands:
            actor_loss = actor_loss + F.pad(command_term.unsqueeze(1), (0, 0, 0, A - 1))
        actor_loss = actor_loss.mean(-1).flatten()  # [M * A]

        # ---- the temperatures
        alpha_loss = -(self.log_alpha_force * (log_pf.detach().flatten(0, 1) + self.force_target).mean(-1))  # [M*A]
        out = {"entropy_force": -log_pf.detach().mean((1, 2))}
        alpha_c_loss = torch.zeros_like(self.log_alpha_command)
        if self.commands:
            entropy_c = -(p * log_p).sum(-1).detach().mean(-1)  # [M]
            alpha_c_loss = self.log_alpha_command * (entropy_c - self.command_target)
            out["entropy_command"] = entropy_c
        q_mean = torch.stack([q.detach().float() for q in qs]).mean(0).unflatten(0, (-1, A)).mean((1, 2, 3))
        return TensorDict(
            {
                "loss": critic_loss.sum() + actor_loss.sum() + alpha_loss.sum() + alpha_c_loss.sum(),
                "critic_loss_per_agent": critic_loss.detach(),
                "actor_loss_per_agent": actor_loss.detach(),
                "q_mean_per_seed": q_mean,
                "alpha_force_per_seed": alpha_f.mean(1),
                "alpha_command_per_seed": alpha_c,
                **out,
            },
            batch_size=[],
        )


@register
class MASAC(OffPolicy):
    """Stochastic actors and twin soft critics per predator, learned from each seed's replay buffer."""

    name: ClassVar[str] = "masac"
    schema: ClassVar[type] = MASACConfig
    centralised: ClassVar[bool] = True
    actor_state: ClassVar[str] = "loss"
    actor_prefix: ClassVar[str] = "actor."
    # The others' margin: at the pilot's settings the slow test measured 12.8x random's greedy captures after 5,000
    # episodes of case 1 (MADDPG 9x); at the first settings (lr 1e-3, grad_clip 10) it had measured 1.7x.
    learns: ClassVar[LearningCheck] = LearningCheck(("experiment.episodes=5000", "experiment.num_envs=50"), 4.0)

    @classmethod
    def check(cls, cfg: DictConfig, commands: bool) -> None:
        super().check(cfg, commands)
        rules = {
            "lr_actor": cfg.lr_actor > 0,
            "lr_critic": cfg.lr_critic > 0,
            "lr_alpha": cfg.lr_alpha >= 0,
            "tau": 0 < cfg.tau <= 1,
            "alpha_init": cfg.alpha_init > 0,
            "command_target_entropy": 0 <= cfg.command_target_entropy <= 1,
            "grad_clip": cfg.grad_clip > 0,
        }
        refuse_unless(cfg, rules)

    def __init__(self, cfg: DictConfig, env: LeaderFollowerEnv, seeds: list[int]) -> None:
        super().__init__(cfg, env, seeds)
        self.layout = JointLayout.of(env)
        actors = self.actors(cfg, env, self.init)
        critics = TwinCritics(self.layout, cfg, self.centralised, len(seeds), self.init).to(env.device)
        self.generators = self.learning_generators()
        self.policy = self.play(actors, cfg, env, self.generators)
        self.loss = MASACLoss(actors, critics, cfg, self.centralised, self.generators)
        self.networks = {"loss": self.loss}  # actors, twin critics, their targets, the temperatures
        self.optimizers = {
            "actor_opt": torch.optim.Adam(self.loss.actor_parameters(), lr=cfg.lr_actor, fused=True),
            "critic_opt": torch.optim.Adam(self.loss.critic_parameters(), lr=cfg.lr_critic, fused=True),
            "alpha_opt": torch.optim.Adam(self.loss.alpha_parameters(), lr=cfg.lr_alpha),
        }

    def update(self, batch: TensorDictBase) -> TensorDictBase:
        """One update of every agent's critics, actor and temperatures (of every seed), then the soft target update."""
        losses = self.loss(batch, self.autocast)
        clip = self.cfg.grad_clip
        self.optimizer_step(
            losses["loss"], [(self.loss.critic_parameters(), clip, False), (self.loss.actor_parameters(), clip, False)]
        )
        with torch.no_grad():
            torch._foreach_lerp_(*self.loss.target_pairs(), self.cfg.tau)
        return losses

    def scalars(self, losses: TensorDictBase) -> dict[str, list[float]]:
        M, A = len(self.seeds), self.layout.n_agents
        out = {
            "loss_critic": losses["critic_loss_per_agent"].view(M, A).sum(1).tolist(),
            "loss_actor": losses["actor_loss_per_agent"].view(M, A).sum(1).tolist(),
            "q_mean": losses["q_mean_per_seed"].tolist(),
            "alpha_force": losses["alpha_force_per_seed"].tolist(),
            "entropy_force": losses["entropy_force"].tolist(),
        }
        if "entropy_command" in losses:
            out["alpha_command"] = losses["alpha_command_per_seed"].tolist()
            out["entropy_command"] = losses["entropy_command"].tolist()
        return out

    @classmethod
    def actors(cls, cfg: DictConfig, env: LeaderFollowerEnv, init: list[torch.Generator]) -> SoftActors:
        return SoftActors(JointLayout.of(env), cfg, len(init), init).to(env.device)

    @classmethod
    def play(cls, actors: SoftActors, cfg: DictConfig, env: LeaderFollowerEnv, generators: list) -> SoftPolicy:
        return SoftPolicy(actors, env.commands, generators)

    @classmethod
    def update_cost(cls, cfg: DictConfig, env: LeaderFollowerEnv, rows: int) -> dict:
        """One update's matmuls on `rows` transitions a seed: the actor on o' and o, the twin critics' first layer
        on (o', a'), (o, a) and (o, a~), the layers after it on the target's 7 commands (a blind critic's once) and
        the actor pass's (the leader's 7, a follower's once)."""
        layout, hidden = JointLayout.of(env), tuple(cfg.hidden)
        A, C = layout.n_agents, N_COMMANDS if env.commands else 1
        once = (C + A - 1) / A  # later-layer passes an agent, on average, where only the leader's runs C times
        target = C if cls.centralised else once
        width = layout.joint_obs + layout.joint_act if cls.centralised else layout.max_obs + layout.max_act
        actor = [layout.max_obs, *hidden, 2 * FORCE + (N_COMMANDS if env.commands else 0)]
        rest = [*hidden, 1]

        def fwd(dims: list[int], n: int) -> int:
            return sum(2 * n * i * o * A for i, o in itertools.pairwise(dims))

        first = 2 * rows * width * hidden[0] * A
        forward = 2 * fwd(actor, rows) + 2 * (3 * first + fwd(rest, rows) * (target + 1 + once))
        backward = 2 * fwd(actor, rows) + 2 * (2 * first + 2 * fwd(rest, rows) * (once + 1))  # dW and dX, roughly

        def shapes(seeds: int) -> list[tuple[int, ...]]:
            n = A * seeds
            nets = ((actor, rows), ([width, *hidden, 1], rows), ([*hidden, 1], C * rows))
            return [(n, b, i, o) for dims, b in nets for i, o in itertools.pairwise(dims)]

        return {"flops": int(forward + backward), "shapes": shapes}


@register
class ISAC(MASAC):
    """MASAC with decentralised critics: Q_i sees only agent i's observation and action."""

    name: ClassVar[str] = "isac"
    centralised: ClassVar[bool] = False
