"""MAPPO's and IPPO's networks and policy, every agent of every seed batched into one ensemble each.

`Params` writes each group's distribution parameters; `heads` turns them into TorchRL distributions (the
leader's composite: a `TanhNormal` force and a `OneHotCategorical` command, one log-prob per head; the
followers' `TanhNormal`); `Values` gives every agent's V from the joint (MAPPO) or its own (IPPO) view;
`PPOPolicy` samples those distributions from each seed's own generator for collection and plays their
deterministic samples for evaluation.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from omegaconf import DictConfig
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import (
    CompositeDistribution,
    ProbabilisticTensorDictModule,
    TensorDictModuleBase,
    set_composite_lp_aggregate,
)
from tensordict.nn.utils import biased_softplus
from torch import nn
from torchrl.envs.utils import ExplorationType, exploration_type
from torchrl.modules import OneHotCategorical, TanhNormal

from lf_torchrl.algorithms.networks import (
    FORCE,
    AgentEnsemble,
    JointLayout,
    agent_slots,
    draw,
    joint_obs,
    padded_obs,
    shared_input_layer,
)
from lf_torchrl.env.leader_follower import N_COMMANDS

GROUPS = ("leader", "followers")


class Params(nn.Module):
    """Every agent's distribution parameters from its observation, all seeds in one ensemble pass: writes
    ("params", group, "action", "loc" | "scale") and ("params", "leader", "command", "logits")."""

    def __init__(self, layout: JointLayout, cfg: DictConfig, n_seeds: int, generators: list) -> None:
        super().__init__()
        self.layout, self.n_seeds = layout, n_seeds
        self.commands = layout.act_dims[0] > FORCE
        out = 2 * FORCE + (N_COMMANDS if self.commands else 0)  # loc, scale, command logits (leader only)
        slots = agent_slots(layout.n_agents, cfg.share_follower_params)
        self.net = AgentEnsemble(slots, layout.max_obs, out, tuple(cfg.hidden), n_seeds, generators)
        self.scale = biased_softplus(1.0)  # TorchRL's NormalParamExtractor mapping: scale 1 at 0, above 0.01

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        M, A = self.n_seeds, self.layout.n_agents
        raw = self.net(padded_obs(td, self.layout, M))  # [M * A, N, out]
        raw = raw.float().unflatten(0, (M, A)).transpose(1, 2).reshape(*td.batch_size, A, -1)  # [.., A, out]
        loc, scale = raw[..., :FORCE], self.scale(raw[..., FORCE : 2 * FORCE])
        params = {
            "leader": {"action": {"loc": loc[..., :1, :], "scale": scale[..., :1, :]}},
            "followers": {"action": {"loc": loc[..., 1:, :], "scale": scale[..., 1:, :]}},
        }
        if self.commands:
            params["leader"]["command"] = {"logits": raw[..., :1, 2 * FORCE :]}
        td.set("params", TensorDict(params, td.batch_size))
        return td


def heads(commands: bool) -> dict[str, ProbabilisticTensorDictModule]:
    """Each group's distribution over its actions, from the parameters `Params` wrote: the leader's force and
    command as one composite distribution (one log-prob per head), or its force alone under non-COM."""
    if not commands:
        return {"leader": force_head("leader"), "followers": force_head("followers")}
    leader = {("leader", "action"): TanhNormal, ("leader", "command"): OneHotCategorical}
    composite = ProbabilisticTensorDictModule(
        in_keys=["params"],
        out_keys=list(leader),
        distribution_class=CompositeDistribution,
        distribution_kwargs={"distribution_map": leader},
        return_log_prob=True,
    )
    return {"leader": composite, "followers": force_head("followers")}


def force_head(group: str) -> ProbabilisticTensorDictModule:
    """A group's TanhNormal force, from ("params", group, "action", "loc" | "scale")."""
    return ProbabilisticTensorDictModule(
        in_keys={"loc": ("params", group, "action", "loc"), "scale": ("params", group, "action", "scale")},
        out_keys=[(group, "action")],
        distribution_class=TanhNormal,
        return_log_prob=True,
    )


class Values(nn.Module):
    """Every agent's V, all seeds in one ensemble pass: [.., A, 1] from the joint (MAPPO) or own (IPPO) view."""

    def __init__(self, layout: JointLayout, cfg: DictConfig, n_seeds: int, generators: list) -> None:
        super().__init__()
        self.layout, self.n_seeds, self.centralised = layout, n_seeds, cfg.centralised
        in_dim = layout.joint_obs if cfg.centralised else layout.max_obs
        slots = agent_slots(layout.n_agents, cfg.share_follower_params)
        self.net = AgentEnsemble(slots, in_dim, 1, tuple(cfg.hidden), n_seeds, generators)

    def forward(self, td: TensorDictBase) -> torch.Tensor:
        """`td` [M, N] -> V [M, N, A, 1]."""
        M, A = self.n_seeds, self.layout.n_agents
        if not self.centralised:
            return self.net(padded_obs(td, self.layout, M)).unflatten(0, (M, A)).transpose(1, 2)
        # Every value reads the same joint observation, so agents sharing a network (the followers, with
        # share_follower_params) share its value: one evaluation a parameter slot, its first layer one bmm a seed.
        S = self.net.n_slots
        w, b = self.net.weights[0], self.net.biases[0]  # [M * S, J, H], [M * S, 1, H]
        x = shared_input_layer(joint_obs(td).reshape(M, -1, w.shape[1]), w, b)  # [M * S, N, H]
        v = self.net(x, start=1, per_slot=True).unflatten(0, (M, S))  # [M, S, N, 1]
        if self.net.shared:
            v = v[:, self.net.slots]  # [M, A, N, 1]
        return v.transpose(1, 2)


def action_keys(head: ProbabilisticTensorDictModule) -> list[tuple[str, str]]:
    """The actions a head draws (its out_keys less their log-probs)."""
    return [k for k in head.out_keys if not k[-1].endswith("_log_prob")]


def log_prob_key(action: tuple[str, str]) -> tuple[str, str]:
    return (*action[:-1], action[-1] + "_log_prob")


def log_probs(head: ProbabilisticTensorDictModule, td: TensorDictBase) -> TensorDictBase:
    """Per-head log-probs of the actions in `td` (("leader", "command_log_prob"), ...)."""
    keys = action_keys(head)
    with set_composite_lp_aggregate(False):
        dist = head.get_dist(td)
        if isinstance(dist, CompositeDistribution):
            return dist.log_prob(td.select(*keys))
        return TensorDict({log_prob_key(keys[0]): dist.log_prob(td.get(keys[0]))}, td.batch_size)


class PPOPolicy(TensorDictModuleBase):
    """The predators' joint stochastic policy for collectors and evaluation: samples under TorchRL's RANDOM
    exploration type (each seed's block of games from its own generator) and writes the log-probs; plays the
    distributions' deterministic samples (tanh of the mean force, the most likely command) under DETERMINISTIC."""

    def __init__(self, params: Params, heads: dict, generators: list[torch.Generator]) -> None:
        super().__init__()
        self.params, self.heads, self.generators = params, heads, generators
        self.in_keys = [("leader", "observation"), ("followers", "observation")]
        self.out_keys = [k for h in heads.values() for k in h.out_keys]  # actions and their log-probs

    def distributions(self, td: TensorDictBase) -> TensorDictBase:
        """`td` with each group's force distribution, the Normal before tanh ("params", group, "action", "loc" |
        "scale"), and the leader's command logits: what the channel card's divergences read."""
        return self.params(td)

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        self.params(td)
        greedy = exploration_type() in (ExplorationType.DETERMINISTIC, ExplorationType.MODE)
        M = self.params.n_seeds
        for group, head in self.heads.items():
            if greedy:
                with set_composite_lp_aggregate(False):
                    sample = head.get_dist(td).deterministic_sample
                keys = action_keys(head)
                sample = sample if isinstance(sample, TensorDictBase) else TensorDict({keys[0]: sample})
                dtype = td.get(("leader", "observation")).dtype  # the env's (the command's mode is an integer one-hot)
                for key in keys:
                    td.set(key, sample.get(key).to(dtype))
                continue
            p = td.get(("params", group, "action"))
            per_seed = lambda t: (M, t.shape[0] // M, *t.shape[1:])  # noqa: E731  (the env's games: M blocks)
            eps = draw(torch.randn, per_seed(p["loc"]), self.generators, p["loc"]).view_as(p["loc"])
            td.set((group, "action"), torch.tanh(p["loc"] + p["scale"] * eps))
            if ("params", group, "command") in td.keys(True):
                logits = td.get(("params", group, "command", "logits"))
                u = draw(torch.rand, per_seed(logits), self.generators, logits).view_as(logits)
                gumbel = -u.clamp_min(torch.finfo(u.dtype).tiny).log().neg().log()
                td.set((group, "command"), F.one_hot((logits + gumbel).argmax(-1), N_COMMANDS).to(logits.dtype))
            td.update(log_probs(head, td))
        td.exclude("params", inplace=True)
        return td
