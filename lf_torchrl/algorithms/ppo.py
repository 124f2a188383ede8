"""MAPPO (centralised critics: every agent's value sees every predator's observation) and IPPO (each value
sees its own agent only), for S seeds stacked, from TorchRL's PPO parts.

One update per collected batch (on-policy): the env's done flags expanded to each group (`DoneTransform`),
the values of every agent in one ensemble pass, `GAE` per group, advantages normalised per seed and group,
then `algo.epochs` passes over the batch in `algo.minibatches` minibatches; each group's policy
loss is a `ClipPPOLoss` that reads only its group's keys (the leader's gets its force and its command).

The policy is one `AgentEnsemble` (every agent of every seed in three batched matmuls) writing each
group's distribution parameters; `ProbabilisticTensorDictModule`s turn them into the leader's composite
distribution (a `TanhNormal` force and a `OneHotCategorical` command, one log-prob per head) and the
followers' `TanhNormal`. Collection samples those distributions by hand from each seed's own generator
(torch's distributions draw from the global one, which would tie a seed's numbers to its peers);
log-probs, modes and the loss are TorchRL's.
"""

from __future__ import annotations

import math
import os
import shutil
from dataclasses import dataclass, field
from typing import Any, ClassVar

import torch
from omegaconf import DictConfig
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import set_composite_lp_aggregate
from torchrl.envs.transforms import DoneTransform
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE

from lf_torchrl.algorithms.base import Algorithm, LearningError, Team, register
from lf_torchrl.algorithms.networks import JointLayout, clip_grad_norm_per_agent
from lf_torchrl.algorithms.ppo_policy import (
    GROUPS,
    Params,
    PPOPolicy,
    Values,
    action_keys,
    heads,
    log_prob_key,
    log_probs,
)
from lf_torchrl.algorithms.stacking import seed_optimizer, seed_slice, stack_optimizers, stack_seeds
from lf_torchrl.env.leader_follower import LeaderFollowerEnv

__all__ = ["GROUPS", "IPPO", "MAPPO", "PPOConfig", "Values", "log_probs"]
PRECISIONS = ("fp32", "bf16")


@dataclass
class PPOConfig:
    """MAPPO / IPPO (conf/algo/mappo.yaml, ippo.yaml): the clipped PPO objective over GAE advantages."""

    name: str = "mappo"
    centralised: bool = True  # each value sees every predator's observation (MAPPO); false: its own (IPPO)
    hidden: list[int] = field(default_factory=lambda: [64, 64])
    # Followers share one policy and one value network (they are interchangeable; BenchMARL's default): three
    # times the samples per network. The leader, which alone sees the prey and speaks, has its own.
    share_follower_params: bool = True
    lr: float = 3e-4  # Adam, actors and values alike
    gamma: float = 0.95
    lmbda: float = 0.95  # GAE's lambda
    clip_epsilon: float = 0.2
    epochs: int = 10  # passes over each collected batch
    minibatches: int = 4  # gradient steps per epoch, each on that share of the batch's frames (of one seed)
    entropy_coef: float = 0.01  # times the Gaussian's (before tanh) plus the command's entropy
    max_grad_norm: float = 0.5  # one norm per agent
    # The values are learnt in units of this many reward units: returns here run to tens (a capture pays 3-6
    # to every predator), and Adam moves a weight by about `lr` a step, so unscaled targets are learnt slowly.
    value_scale: float = 10.0
    precision: str = "fp32"  # fp32 | bf16: bf16 autocast of the update's matmuls; weights, Adam, losses fp32
    # torch.compile the loss (`objective`, its backward with it): faster in fp32 on a CPU, slower in bf16 (the record:
    # benchmarks/journal.md). Other digits than eager (its own footing); on a CPU it needs a C++ compiler and threads=1
    # (at more, its sums depend on the threads).
    compile: bool = False


def check(cfg: DictConfig) -> None:
    """Refuse a value the update cannot use, naming its key."""
    rules = {
        "lr": cfg.lr > 0,
        "gamma": 0 < cfg.gamma <= 1,
        "lmbda": 0 <= cfg.lmbda <= 1,
        "clip_epsilon": cfg.clip_epsilon > 0,
        "epochs": cfg.epochs >= 1,
        "minibatches": cfg.minibatches >= 1,
        "entropy_coef": cfg.entropy_coef >= 0,
        "max_grad_norm": cfg.max_grad_norm > 0,
        "value_scale": cfg.value_scale > 0,
        "hidden": len(cfg.hidden) >= 1 and all(h >= 1 for h in cfg.hidden),
    }
    for key, ok in rules.items():
        if not ok:
            raise ValueError(f"algo.{key}={cfg[key]!r} is not allowed (algo={cfg.name})")
    if cfg.precision not in PRECISIONS:
        raise ValueError(f"algo.precision={cfg.precision!r} is not allowed: one of {PRECISIONS}")


def cpp_compiler() -> str | None:
    """The C++ compiler torch.compile's CPU backend would call ($CXX, then c++, g++, clang++), or None."""
    names = [os.environ.get("CXX", ""), "c++", "g++", "clang++"]
    return next((path for name in names if name and (path := shutil.which(name))), None)


@register
class MAPPO(Algorithm):
    """On-policy: each collected batch is used for `algo.epochs` passes, then dropped."""

    name: ClassVar[str] = "mappo"
    off_policy: ClassVar[bool] = False
    centralised: ClassVar[bool] = True
    schema: ClassVar[type] = PPOConfig
    # 2: the followers' shared value is evaluated once (it sees the same joint view); 3: output layers run
    # padded to 16 columns (`models.narrow_output`)
    numerics: ClassVar[int] = 3

    def __init__(self, cfg: DictConfig, env: LeaderFollowerEnv, seeds: list[int]) -> None:
        super().__init__(cfg, env, seeds)
        check(cfg)
        if cfg.centralised != self.centralised:
            raise ValueError(
                f"algo.centralised={cfg.centralised} contradicts algo.name={self.name}: "
                f"{'algo=mappo' if cfg.centralised else 'algo=ippo'} is that algorithm"
            )
        M = len(seeds)
        init = [torch.Generator().manual_seed(s) for s in seeds]  # weights; then each seed's learning generator
        self.layout = JointLayout.of(env)
        self.params = Params(self.layout, cfg, M, init).to(env.device)  # drawn first: `team` draws the same
        self.values = Values(self.layout, cfg, M, init).to(env.device)
        self.generators = [
            torch.Generator(device=env.device).manual_seed(int(torch.randint(2**62, (), generator=g))) for g in init
        ]
        self.heads = heads(env.commands)
        self.policy = PPOPolicy(self.params, self.heads, self.generators)
        self.done = {g: DoneTransform(reward_key=(g, "reward"), done_keys=["done", "terminated"]) for g in GROUPS}
        self.gae = {g: GAE(gamma=cfg.gamma, lmbda=cfg.lmbda, value_network=None) for g in GROUPS}
        self.losses = {}
        for g in GROUPS:
            self.gae[g].set_keys(
                reward=(g, "reward"),
                done=(g, "done"),
                terminated=(g, "terminated"),
                value=(g, "state_value"),
                advantage=(g, "advantage"),
                value_target=(g, "value_target"),
            )
            head = self.heads[g]
            self.losses[g] = ClipPPOLoss(
                head, None, clip_epsilon=cfg.clip_epsilon, entropy_bonus=False, reduction="none", functional=False
            )
            keys = action_keys(head)  # several heads: a list of keys (a composite); one: the key itself
            self.losses[g].set_keys(
                advantage=(g, "advantage"),
                action=keys if len(keys) > 1 else keys[0],
                sample_log_prob=[log_prob_key(k) for k in keys] if len(keys) > 1 else log_prob_key(keys[0]),
            )
        self.actor_opt = torch.optim.Adam(self.params.parameters(), lr=cfg.lr, fused=True)
        self.critic_opt = torch.optim.Adam(self.values.parameters(), lr=cfg.lr, fused=True)
        self.gradient_steps = 0
        # The constants `objective` reads, as plain numbers (an OmegaConf lookup would break a compiled graph).
        self.value_scale, self.entropy_coef = float(cfg.value_scale), float(cfg.entropy_coef)
        self.bf16 = cfg.precision == "bf16"
        if cfg.compile:
            if env.device.type == "cpu" and cpp_compiler() is None:
                raise ValueError("algo.compile=true needs a C++ compiler on a CPU (none of $CXX, c++, g++, clang++)")
            self.objective = torch.compile(self.objective)  # compiled at the first gradient step
            self.compiled = True

    # ------------------------------------------------------------------ the update

    def update(self, batch: TensorDictBase) -> TensorDictBase:
        """`algo.epochs` passes over the batch just collected ([S * games, steps]); the last minibatch's losses."""
        cfg = self.cfg
        data = Frames(self.advantages(batch))  # [M, frames]
        frames = data.shape[1]
        if cfg.minibatches > frames:
            raise ValueError(
                f"algo.minibatches={cfg.minibatches} is more than a batch's {frames} frames per seed "
                "(experiment.num_envs * experiment.steps_per_batch)"
            )
        size = frames // cfg.minibatches  # a remainder of frames sits out that epoch
        losses = None
        for _ in range(cfg.epochs):
            order = torch.stack([torch.randperm(frames, generator=g, device=data.device) for g in self.generators])
            for i in range(cfg.minibatches):
                losses = self.step(data.gather(order[:, i * size : (i + 1) * size]))
        return losses

    @torch.no_grad()
    def advantages(self, batch: TensorDictBase) -> TensorDictBase:
        """The batch as [M, frames] with every group's done, value, advantage (normalised) and value target."""
        M = len(self.seeds)
        games, steps = batch.shape[0] // M, batch.shape[1]
        data = batch.reshape(M, games, steps)  # seed m's games are block m
        for g in GROUPS:
            self.done[g](data)
        with self.autocast():
            now = self.values(data.reshape(M, -1)).float() * self.value_scale
            after = self.values(data["next"].reshape(M, -1)).float() * self.value_scale
        for v, td in ((now, data), (after, data["next"])):
            v = v.unflatten(1, (games, steps))
            td.set(("leader", "state_value"), v[..., :1, :])
            td.set(("followers", "state_value"), v[..., 1:, :])
        for g in GROUPS:
            self.gae[g](data, time_dim=2)
        keep = [(g, k) for g in GROUPS for k in ("observation", "advantage", "value_target")]
        keep += [k for head in self.heads.values() for a in action_keys(head) for k in (a, log_prob_key(a))]
        data = data.select(*keep).reshape(M, -1)  # what the minibatches need: gathered 40 times a batch
        for g in GROUPS:  # per seed and group, over the batch's frames and the group's agents
            adv = data.get((g, "advantage"))
            mean = adv.mean(dim=(1, 2, 3), keepdim=True)
            std = adv.std(dim=(1, 2, 3), keepdim=True)
            data.set((g, "advantage"), (adv - mean) / std.clamp_min(1e-8))
        return data

    def step(self, mb: TensorDictBase) -> TensorDictBase:
        """One gradient step of every seed's actors and values from a minibatch [M, b]."""
        total, out = self.objective(mb)
        self.check_finite(out)
        self.actor_opt.zero_grad(set_to_none=True)
        self.critic_opt.zero_grad(set_to_none=True)
        total.sum().backward()  # seeds' losses are separate terms of separate weights: each gets its own gradient
        for net in (self.params.net, self.values.net):  # one norm per agent (per ensemble slot)
            clip_grad_norm_per_agent(net.parameters(), self.cfg.max_grad_norm)
        self.actor_opt.step()
        self.critic_opt.step()
        self.gradient_steps += 1
        return TensorDict({k: v.detach() for k, v in out.items()}, [len(self.seeds)])

    def objective(self, mb: TensorDictBase) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """Every seed's total loss [M] and its terms, from a minibatch [M, b]: a pure function of the weights and
        the minibatch (no config lookups, no Python branch on a tensor), so that `torch.compile` traces it whole."""
        with self.autocast():
            self.params(mb)
            value = self.values(mb)
        out = {}
        with set_composite_lp_aggregate(False):
            for g in GROUPS:
                lo = self.losses[g](mb)["loss_objective"].float()  # [M, b, agents]
                out[f"loss_objective_{g}"] = lo.mean(dim=(1, 2))
        v = value.float()
        target = torch.cat([mb.get(("leader", "value_target")), mb.get(("followers", "value_target"))], -2)
        out["loss_critic"] = (v - target / self.value_scale).pow(2).mean(dim=(1, 2, 3))
        entropy = self.entropy(mb.get("params"))
        out.update(entropy)
        loss_entropy = -self.entropy_coef * sum(entropy.values())
        total = out["loss_objective_leader"] + out["loss_objective_followers"] + out["loss_critic"] + loss_entropy
        return total, out

    def entropy(self, params: TensorDictBase) -> dict[str, torch.Tensor]:
        """Per seed: the Gaussians' entropy before the tanh (closed form; TorchRL estimates TanhNormal's by
        sampling the global generator) averaged over agents, and the command's."""
        scale = torch.cat([params["leader", "action", "scale"], params["followers", "action", "scale"]], -2).float()
        gauss = (0.5 + 0.5 * math.log(2 * math.pi) + scale.log()).sum(-1)  # [M, b, A]
        out = {"entropy_force": gauss.mean(dim=(1, 2))}
        if ("leader", "command") in params.keys(True):
            logits = params["leader", "command", "logits"].float()
            logp = logits.log_softmax(-1)
            out["entropy_command"] = -(logp.exp() * logp).sum(-1).mean(dim=(1, 2))
        return out

    def check_finite(self, out: dict[str, torch.Tensor]) -> None:
        """A non-finite loss, or a command distribution collapsed to one command, stops the run here."""
        for key, value in out.items():
            if not torch.isfinite(value).all():
                bad = [self.seeds[m] for m in (~torch.isfinite(value)).nonzero()[:, 0].tolist()]
                raise LearningError(f"{key} is not finite at gradient step {self.gradient_steps} (seeds {bad})")
        if "entropy_command" in out and (out["entropy_command"] < 1e-6).any():
            bad = [self.seeds[m] for m in (out["entropy_command"] < 1e-6).nonzero()[:, 0].tolist()]
            raise LearningError(
                f"entropy_command is at zero at gradient step {self.gradient_steps} (seeds {bad}): the leader's "
                "command distribution collapsed; raise algo.entropy_coef"
            )

    def autocast(self) -> torch.autocast:
        device = self.params.net.weights[0].device.type
        return torch.autocast(device, dtype=torch.bfloat16, enabled=self.bf16)

    def scalars(self, losses: TensorDictBase) -> dict[str, list[float]]:
        return {k: v.tolist() for k, v in losses.items()}

    # ------------------------------------------------------------------ per-seed state

    def state(self, m: int) -> dict[str, Any]:
        M = len(self.seeds)
        return {
            "actor": seed_slice(self.params.state_dict(), m, M),
            "values": seed_slice(self.values.state_dict(), m, M),
            "actor_opt": seed_optimizer(self.actor_opt.state_dict(), m, M),
            "critic_opt": seed_optimizer(self.critic_opt.state_dict(), m, M),
            "gradient_steps": self.gradient_steps,
        }

    def load_states(self, states: list[dict[str, Any]]) -> None:
        self.params.load_state_dict(stack_seeds([s["actor"] for s in states]))
        self.values.load_state_dict(stack_seeds([s["values"] for s in states]))
        self.actor_opt.load_state_dict(stack_optimizers([s["actor_opt"] for s in states]))
        self.critic_opt.load_state_dict(stack_optimizers([s["critic_opt"] for s in states]))
        self.gradient_steps = states[0]["gradient_steps"]

    @classmethod
    def actor_weights(cls, state: dict[str, Any]) -> dict[str, torch.Tensor]:
        return dict(state["actor"])

    @classmethod
    def team(cls, cfg: DictConfig, env: LeaderFollowerEnv, seeds: list[int]) -> Team:
        params = Params(JointLayout.of(env), cfg, len(seeds), [torch.Generator().manual_seed(s) for s in seeds])
        sampling = [torch.Generator(device=env.device).manual_seed(s) for s in seeds]  # exploring only
        return Team(PPOPolicy(params.to(env.device), heads(env.commands), sampling), params)


@register
class IPPO(MAPPO):
    """MAPPO with decentralised values: V_i sees only agent i's observation."""

    name: ClassVar[str] = "ippo"
    centralised: ClassVar[bool] = False
    numerics: ClassVar[int] = 2  # MAPPO's 2 changed its centralised values only; 2: MAPPO's 3 (padded outputs)


class Frames:
    """A batch's frames [M, frames] packed row by row into one [M * frames, F] tensor a dtype, so that a minibatch is
    one `index_select` (a TensorDict's index reads each of its dozen leaves on its own: 0.14 against 0.9 ms a
    minibatch of one seed, scratch timing on an AVX2 EPYC). The minibatch's leaves are the same numbers as the
    TensorDict's own indexing gives, contiguous as those are."""

    def __init__(self, data: TensorDictBase) -> None:
        self.shape, self.device = data.shape, data.device
        rows = data.shape.numel()
        groups: dict[torch.dtype, dict] = {}  # leaves by dtype, in the batch's key order
        for key, leaf in data.items(True, True):
            groups.setdefault(leaf.dtype, {})[key] = leaf
        self.packs = []  # (keys, trailing shapes, [rows, F]) a dtype
        for leaves in groups.values():
            packed = torch.cat([x.reshape(rows, -1) for x in leaves.values()], -1)
            self.packs.append((list(leaves), [x.shape[data.batch_dims :] for x in leaves.values()], packed))

    def gather(self, idx: torch.Tensor) -> TensorDictBase:
        """Frames `idx[m]` of seed m's row: [M, b]."""
        M, frames = self.shape
        rows = (idx + frames * torch.arange(M, device=idx.device).unsqueeze(1)).flatten()
        out = TensorDict(batch_size=idx.shape, device=self.device)
        for keys, shapes, packed in self.packs:
            parts = packed.index_select(0, rows).split([s.numel() for s in shapes], -1)
            for key, shape, part in zip(keys, shapes, parts, strict=True):
                out.set(key, part.reshape(*idx.shape, *shape).contiguous())
        return out
