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

import itertools
import math
import os
import shutil
from dataclasses import dataclass
from typing import ClassVar

import torch
from omegaconf import DictConfig
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import set_composite_lp_aggregate
from torchrl.envs.transforms import DoneTransform
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE

from lf_torchrl.algorithms.base import LearningCheck, LearningError, OnPolicy, OnPolicyConfig, refuse_unless, register
from lf_torchrl.algorithms.networks import JointLayout, agent_slots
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
from lf_torchrl.env.leader_follower import LeaderFollowerEnv

__all__ = ["GROUPS", "IPPO", "MAPPO", "PPOConfig", "Values", "log_probs"]


@dataclass
class PPOConfig(OnPolicyConfig):
    """MAPPO / IPPO (conf/algo/mappo.yaml, ippo.yaml): the clipped PPO objective over GAE advantages."""

    name: str = "mappo"
    # Followers share one policy and one value network (they are interchangeable; BenchMARL's default): three
    # times the samples per network. The leader, which alone sees the prey and speaks, has its own.
    share_follower_params: bool = True
    lr: float = 3e-4  # Adam, actors and values alike
    lmbda: float = 0.95  # GAE's lambda
    clip_epsilon: float = 0.2
    entropy_coef: float = 0.01  # times the Gaussian's (before tanh) plus the command's entropy
    max_grad_norm: float = 0.5  # one norm per agent
    # The values are learnt in units of this many reward units: returns here run to tens (a capture pays 3-6
    # to every predator), and Adam moves a weight by about `lr` a step, so unscaled targets are learnt slowly.
    value_scale: float = 10.0
    # torch.compile the loss (`objective`, its backward with it): faster in fp32 on a CPU, slower in bf16 (the record:
    # benchmarks/journal.md). Other digits than eager (its own footing); on a CPU it needs a C++ compiler and threads=1
    # (at more, its sums depend on the threads).
    compile: bool = False


def cpp_compiler() -> str | None:
    """The C++ compiler torch.compile's CPU backend would call ($CXX, then c++, g++, clang++), or None."""
    names = [os.environ.get("CXX", ""), "c++", "g++", "clang++"]
    return next((path for name in names if name and (path := shutil.which(name))), None)


@register
class MAPPO(OnPolicy):
    """A stochastic policy and a value per predator, learned from each batch just collected."""

    name: ClassVar[str] = "mappo"
    centralised: ClassVar[bool] = True
    schema: ClassVar[type] = PPOConfig
    compiles: ClassVar[bool] = True
    # 2: the followers' shared value is evaluated once (it sees the same joint view); 3: output layers run
    # padded to 16 columns (`models.narrow_output`)
    numerics: ClassVar[int] = 3
    actor_state: ClassVar[str] = "actor"
    counters: ClassVar[tuple[str, ...]] = ("gradient_steps",)
    # 5,000 episodes of its protocol: its pilot's and replicate's greedy captures are 20-35x random's there (at 2,000
    # episodes, 1.1-1.2x: too early)
    learns: ClassVar[LearningCheck] = LearningCheck(("experiment=ppo", "experiment.episodes=5000"), 4.0)

    @classmethod
    def check(cls, cfg: DictConfig, commands: bool) -> None:
        super().check(cfg, commands)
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
        }
        refuse_unless(cfg, rules)

    def __init__(self, cfg: DictConfig, env: LeaderFollowerEnv, seeds: list[int]) -> None:
        super().__init__(cfg, env, seeds)
        M = len(seeds)
        self.layout = JointLayout.of(env)
        self.params = self.actors(cfg, env, self.init)  # drawn first: `team` draws the same
        self.values = Values(self.layout, cfg, M, self.init).to(env.device)
        self.generators = self.learning_generators()
        self.policy = self.play(self.params, cfg, env, self.generators)
        self.heads = self.policy.heads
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
        self.networks = {"actor": self.params, "values": self.values}
        self.optimizers = {
            "actor_opt": torch.optim.Adam(self.params.parameters(), lr=cfg.lr, fused=True),
            "critic_opt": torch.optim.Adam(self.values.parameters(), lr=cfg.lr, fused=True),
        }
        self.gradient_steps = 0
        # The constants `objective` reads, as plain numbers (an OmegaConf lookup would break a compiled graph).
        self.value_scale, self.entropy_coef = float(cfg.value_scale), float(cfg.entropy_coef)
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
        # seeds' losses are separate terms of separate weights: each gets its own gradient; one norm per agent
        clip = self.cfg.max_grad_norm
        self.optimizer_step(
            total.sum(), [(self.params.net.parameters(), clip, False), (self.values.net.parameters(), clip, False)]
        )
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

    def scalars(self, losses: TensorDictBase) -> dict[str, list[float]]:
        return {k: v.tolist() for k, v in losses.items()}

    # ------------------------------------------------------------------ the actors alone

    @classmethod
    def actors(cls, cfg: DictConfig, env: LeaderFollowerEnv, init: list[torch.Generator]) -> Params:
        return Params(JointLayout.of(env), cfg, len(init), init).to(env.device)

    @classmethod
    def play(cls, actors: Params, cfg: DictConfig, env: LeaderFollowerEnv, generators: list) -> PPOPolicy:
        return PPOPolicy(actors, heads(env.commands), generators)

    @classmethod
    def update_cost(cls, cfg: DictConfig, env: LeaderFollowerEnv, rows: int) -> dict:
        """The whole update's matmuls, minibatches of `rows` frames a seed (`update_flops`, `ppo_shapes`)."""
        layout = JointLayout.of(env)
        return {"flops": update_flops(layout, cfg, rows), "shapes": lambda seeds: ppo_shapes(layout, cfg, rows, seeds)}


@register
class IPPO(MAPPO):
    """MAPPO with decentralised values: V_i sees only agent i's observation."""

    name: ClassVar[str] = "ippo"
    centralised: ClassVar[bool] = False
    numerics: ClassVar[int] = 2  # MAPPO's 2 changed its centralised values only; 2: MAPPO's 3 (padded outputs)


def ppo_shapes(layout: JointLayout, cfg, rows: int, n_seeds: int) -> list[tuple[int, ...]]:
    """The (batch, m, k, n) of every bmm of a PPO gradient step's forward: the actor of every agent, the values
    of every agent (IPPO) or of every parameter slot (MAPPO: agents sharing a value network share its input)."""
    A = layout.n_agents * n_seeds
    slots = max(agent_slots(layout.n_agents, cfg.share_follower_params)) + 1
    actor = [layout.max_obs, *cfg.hidden, 2 * 2 + (layout.act_dims[0] - 2)]
    values = [layout.joint_obs if cfg.centralised else layout.max_obs, *cfg.hidden, 1]
    V = slots * n_seeds if cfg.centralised else A
    return [(n, rows, i, o) for n, dims in ((A, actor), (V, values)) for i, o in itertools.pairwise(dims)]


def step_flops(layout: JointLayout, cfg, rows: int) -> int:
    """Matmul FLOPs of one seed's gradient step on `rows` frames: forward, dW everywhere, dX past each network's
    first layer (an observation needs no gradient)."""
    layers = len(cfg.hidden) + 1  # of each network
    shapes = ppo_shapes(layout, cfg, rows, 1)
    return sum((2 if i % layers == 0 else 3) * 2 * b * m * k * n for i, (b, m, k, n) in enumerate(shapes))


def update_flops(layout: JointLayout, cfg, rows: int) -> int:
    """Matmul FLOPs of one seed's whole update (`cfg.epochs` x `cfg.minibatches` gradient steps on `rows` frames);
    GAE's value passes left out."""
    return step_flops(layout, cfg, rows) * cfg.epochs * cfg.minibatches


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
