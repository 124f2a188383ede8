"""Actors, critics and the command head of docs/spec.md#learning, every predator's network batched into one.

The four predators' MLPs are one `AgentEnsemble`: weights stacked [slots, in, out] and run with
`torch.baddbmm`, so a forward of all agents is three matmuls, not twelve small ones with a Python
loop (TorchRL's `MultiAgentMLP` needs one input width for every agent; the leader's observation is
narrower than a follower's, so inputs are zero-padded to the widest and outputs cut per agent).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torch import nn
from torchrl.envs.utils import ExplorationType, exploration_type

from lf_torchrl.env.leader_follower import N_COMMANDS, LeaderFollowerEnv

FORCE = 2  # the force head: (x, y) before tanh
NARROW = 16  # output layers narrower than this run padded to it (`narrow_output`)


class AgentEnsemble(nn.Module):
    """`n_seeds` x `n_agents` independent MLPs (ReLU) evaluated together: [M * A, B, in] -> [M * A, B, out].

    The ensemble holds every seed's whole team (see `experiment.seeds`); rows are seed-major (row m * A + a is
    agent a of seed m). `slots[a]` names the parameter set agent a uses within a seed, so agents can
    share one network (followers with `share_follower_params`) while the batch layout stays per agent.
    Seed m's weights are drawn from `generators[m]` (the global generator when None), in the order a
    one-seed ensemble draws them, so a seed equals the one-seed ensemble of its seed.
    """

    def __init__(
        self,
        slots: list[int],
        in_dim: int,
        out_dim: int,
        hidden: tuple[int, ...] = (64, 64),
        n_seeds: int = 1,
        generators: list[torch.Generator] | None = None,
        dot_output: bool = False,
    ) -> None:
        super().__init__()
        n_slots = max(slots) + 1
        self.n_seeds, self.n_slots = n_seeds, n_slots
        self.dot_output = dot_output and out_dim == 1  # see `forward`
        self.slots = list(slots)  # a plain list: a buffer would land in the loss's (per-seed sliced) state dict
        self.shared = n_slots < len(slots)
        gens = generators if generators is not None else [None] * n_seeds
        dims = [in_dim, *hidden, out_dim]
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for fan_in, fan_out in itertools.pairwise(dims):
            bound = 1.0 / math.sqrt(fan_in)  # nn.Linear's default init
            w = torch.empty(n_seeds, n_slots, fan_in, fan_out)
            b = torch.empty(n_seeds, n_slots, 1, fan_out)
            for m, g in enumerate(gens):
                w[m].uniform_(-bound, bound, generator=g)
                b[m].uniform_(-bound, bound, generator=g)
            self.weights.append(nn.Parameter(w.flatten(0, 1)))
            self.biases.append(nn.Parameter(b.flatten(0, 1)))

    def layer(
        self, i: int, params: TensorDictBase | None = None, per_slot: bool = False
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Weight [M * A, in, out] and bias [M * A, 1, out] of layer `i`, one slice per agent (per parameter
        slot with `per_slot`): this module's, or those of `params` (a copy of its parameters keyed as its state
        dict: a loss's target or detached one)."""
        if params is None:
            w, b = self.weights[i], self.biases[i]
        else:
            w, b = params.get(("weights", str(i))), params.get(("biases", str(i)))
        if self.shared and not per_slot:
            M = self.n_seeds
            w, b = (
                w.unflatten(0, (M, -1))[:, self.slots].flatten(0, 1),
                b.unflatten(0, (M, -1))[:, self.slots].flatten(0, 1),
            )
        return w, b

    def forward(
        self, x: torch.Tensor, start: int = 0, per_slot: bool = False, params: TensorDictBase | None = None
    ) -> torch.Tensor:
        """Layers from `start` on; with `start=1`, x is the first layer's pre-activation [M * A, B, hidden] (and
        is overwritten). `per_slot`: x is one input per parameter slot, [M * slots, B, .] (agents that share a
        network and see the same input need it once). `params`: run with these weights (see `layer`). With
        `dot_output`, a one-column output layer on the CPU in fp32 is a dot product (the function `dot_output`)."""
        if start:
            x = relu_(x)  # in place: the pre-activation is the caller's fresh sum, needed by no backward
        last = len(self.weights) - 1
        for i in range(start, last + 1):
            w, b = self.layer(i, params, per_slot)
            if i == last and x.device.type == "cpu":
                if self.dot_output and x.dtype == torch.float32:
                    return dot_output(x, w, b)
                if w.shape[-1] < NARROW:
                    return narrow_output(x, w, b)
            x = torch.baddbmm(b, x, w)
            if i < last:
                x = relu_(x)  # in place: baddbmm's backward does not need its output
        return x


def relu_(x: torch.Tensor) -> torch.Tensor:
    """`x.relu_()`; a bf16 x on the CPU as integers (`_Bf16ReLU`), where torch's bf16 ReLU is 3-4x slower."""
    if x.dtype == torch.bfloat16 and x.device.type == "cpu":
        return _Bf16ReLU.apply(x)
    return x.relu_()


class _Bf16ReLU(torch.autograd.Function):
    """ReLU in place on a bf16 tensor's bits: a bf16 number's sign is its top bit, so read as int16 the negative
    numbers are exactly the negative integers, and clamping those at 0 writes +0.0. torch's CPU ReLU and its
    backward convert every bf16 element to fp32 and back: at the round's [40, 1024, 64] 0.83 and 0.85 ms
    against 0.22 and 0.63 ms as int16 (scratch timing, AMX Xeon). The same values and gradients, but for a
    NaN whose sign bit is set, which becomes 0 (a NaN of the matmul before reaches the loss by other units)."""

    @staticmethod
    def forward(ctx, x: torch.Tensor) -> torch.Tensor:
        x.view(torch.int16).clamp_min_(0)
        ctx.mark_dirty(x)
        ctx.save_for_backward(x)
        return x

    @staticmethod
    def backward(ctx, g: torch.Tensor) -> torch.Tensor:
        (out,) = ctx.saved_tensors
        return torch.ops.aten.threshold_backward(g.view(torch.int16), out.view(torch.int16), 0).view(torch.bfloat16)


def narrow_output(x: torch.Tensor, w: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """x W + b for an output layer narrower than `NARROW` columns, its weights zero-padded to `NARROW` and the
    output cut back: torch's CPU bmm runs a 7-column (or 1-column) product at a third to a half the speed
    of a 16-column one, in the forward and in the weights' gradient (`python benchmarks/narrow_matmul.py`; on
    an AVX2 EPYC). The padded columns' gradients are zero and never reach a parameter. CPU only: a GPU's
    matmuls were not measured narrow."""
    out = w.shape[-1]
    pad = NARROW - out
    return torch.baddbmm(F.pad(b, (0, pad)), x, F.pad(w, (0, pad)))[..., :out]


def dot_output(x: torch.Tensor, w: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """x w + b for a one-column output layer, x [N, B, H] and w [N, H, 1], as a dot product per row: a sixteenth of
    the padded product's flops (`narrow_output`), and its backward two elementwise passes. MADDPG's critics at ten
    seeds, fp32, one thread, forward and backward: 10.6 against 16.2 ms (scratch timing); `python
    benchmarks/round_ab.py` (against a85ab84's round) 1.10-1.15x before, 1.21-1.23x after, one seed and ten (a 2-core
    AVX2 EPYC). CPU fp32 only: bf16 (kept padded, its bits unchanged) and a GPU were not measured."""
    return (x * w.transpose(1, 2)).sum(-1, keepdim=True) + b


@torch.no_grad()
def clip_grad_norm_per_agent(params, max_norm: float, per_tensor: bool = False) -> torch.Tensor:
    """Clip each agent's gradients to `max_norm`; returns the norms before clipping.

    Parameters are ensembles, [slots, ...]: slot s of every tensor is agent s's. By default an agent's
    norm is taken over all its tensors, as `clip_grad_norm_` would for its own network; `per_tensor`
    clips each of its tensors on its own, as openai/maddpg's per-variable `clip_by_norm` does.
    """
    grads = [p.grad for p in params if p.grad is not None]
    if not grads:
        return torch.zeros(0)
    sq = torch.stack([g.pow(2).flatten(1).sum(1) for g in grads])  # [tensors, slots]
    norms = sq.sqrt() if per_tensor else sq.sum(0, keepdim=True).sqrt().expand_as(sq)
    scale = (max_norm / (norms + 1e-6)).clamp_(max=1.0)
    torch._foreach_mul_(grads, [s.view(-1, *([1] * (g.dim() - 1))) for g, s in zip(grads, scale, strict=True)])
    return norms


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
    """Every predator's actor, for `n_seeds` seeds: padded observations [M * A, B, max_obs] -> raw [M * A, B, max_act].

    Raw outputs are pre-activations: force (2, through tanh) and, for the leader, command logits (7).
    """

    def __init__(
        self,
        layout: JointLayout,
        hidden: tuple[int, ...],
        share_follower_params: bool,
        n_seeds: int = 1,
        generators: list[torch.Generator] | None = None,
    ) -> None:
        super().__init__()
        self.layout, self.n_seeds = layout, n_seeds
        slots = agent_slots(layout.n_agents, share_follower_params)
        self.net = AgentEnsemble(slots, layout.max_obs, layout.max_act, hidden, n_seeds, generators)

    def forward(self, obs: torch.Tensor, params: TensorDictBase | None = None) -> torch.Tensor:
        """`params`: run with these weights (keyed as this module's state dict: a loss's target actors)."""
        return self.net(obs, params=None if params is None else params.get("net"))


class Critics(nn.Module):
    """Every predator's Q(o, a), for `n_seeds` seeds: observations and actions in, [M * A, B, 1] out.

    MADDPG (`centralised`): every Q_i sees its seed's joint observation and joint action; IDDPG: its own.
    The first layer is split into an observation part and an action part, so the update computes
    the observation part once and reuses it for the actor's pass, where only the actions change.
    """

    def __init__(
        self,
        layout: JointLayout,
        hidden: tuple[int, ...],
        centralised: bool,
        share_follower_params: bool,
        n_seeds: int = 1,
        generators: list[torch.Generator] | None = None,
    ) -> None:
        super().__init__()
        self.n_seeds, self.n_agents = n_seeds, layout.n_agents
        self.obs_dim = layout.joint_obs if centralised else layout.max_obs
        act_dim = layout.joint_act if centralised else layout.max_act
        slots = agent_slots(layout.n_agents, share_follower_params)
        self.net = AgentEnsemble(slots, self.obs_dim + act_dim, 1, hidden, n_seeds, generators, dot_output=True)

    def observe(self, obs: torch.Tensor, params: TensorDictBase | None = None) -> torch.Tensor:
        """First-layer pre-activation of the observations, bias in: [M * A, B, D] (IDDPG) or [M, B, D] (the joint
        view, which every agent of a seed reads: one matmul a seed against its agents' weights side by side)
        -> [M * A, B, H]. `params`: as in `forward`."""
        w, b = self.net.layer(0, None if params is None else params.get("net"))
        w = w[:, : self.obs_dim]
        if obs.shape[0] == w.shape[0]:  # one input per agent (IDDPG)
            return torch.baddbmm(b, obs, w)
        return shared_input_layer(obs, w, b)

    def forward(
        self, observed: torch.Tensor, actions: torch.Tensor, params: TensorDictBase | None = None
    ) -> torch.Tensor:
        """Q from `observe(obs)` [M * A, B, H] and actions [M * A, B, act_dim]: [M * A, B, 1]. `params`: run with
        these weights (keyed as this module's state dict: a loss's target or detached critics)."""
        net = None if params is None else params.get("net")
        w, _ = self.net.layer(0, net)
        return self.net(torch.baddbmm(observed, actions, w[:, self.obs_dim :]), start=1, params=net)


def shared_input_layer(x: torch.Tensor, w: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """A first layer whose K networks a seed all read the seed's one input: x [M, B, J], w [M * K, J, H], b [M * K,
    1, H] -> x W_k + b_k [M * K, B, H], one matmul a seed against the K weights side by side (a bmm a network
    would first copy x K times)."""
    M, (J, H) = x.shape[0], w.shape[1:]
    K = w.shape[0] // M
    h = torch.bmm(x, w.unflatten(0, (M, K)).transpose(1, 2).reshape(M, J, K * H))  # [M, B, K * H]
    return _PerNetworkBias.apply(h, b, M, K)


class _PerNetworkBias(torch.autograd.Function):
    """h [M, B, K * H] -> h's K blocks per network plus their bias, [M * K, B, H], stored in h's dtype: under bf16
    autocast that is bf16, the value the next matmul would cast an fp32 sum to (`h + b` would promote to fp32,
    and every reader would cast it back). The same numbers as
    `h.unflatten(-1, (K, H)).transpose(1, 2).reshape(M * K, -1, H) + b`, and the same gradients, bit for bit."""

    @staticmethod
    def forward(ctx, h: torch.Tensor, b: torch.Tensor, M: int, K: int) -> torch.Tensor:
        B, H = h.shape[1], b.shape[-1]
        ctx.shape = (M, K, B, H)
        blocks = h.view(M, B, K, H).transpose(1, 2)
        if h.dtype == b.dtype:  # one pass
            out = h.new_empty(M * K, B, H)
            if torch.compiler.is_compiling():  # torch 2.13 traces the `out=` view below wrongly for M > 1
                out.view(M, K, B, H).copy_(blocks + b.view(M, K, 1, H))
            else:
                torch.add(blocks, b.view(M, K, 1, H), out=out.view(M, K, B, H))
            return out
        # bf16 h: upcast while laid out, sum in place, round back. In one pass (a strided bf16 tensor plus an fp32
        # one into bf16) torch converts one element at a time: 3.0 against 1.7 ms at ten seeds (scratch, AMX Xeon).
        total = blocks.to(b.dtype, memory_format=torch.contiguous_format).add_(b.view(M, K, 1, H))
        return total.view(M * K, B, H).to(h.dtype)

    @staticmethod
    def backward(ctx, g: torch.Tensor):
        M, K, B, H = ctx.shape
        grad_h = g.reshape(M, K, B, H).transpose(1, 2).reshape(M, B, K * H) if ctx.needs_input_grad[0] else None
        grad_b = g.float().sum(1, keepdim=True) if ctx.needs_input_grad[1] else None  # as `h + b` sums it
        return grad_h, grad_b, None, None


def padded_obs(td: TensorDictBase, layout: JointLayout, n_seeds: int = 1) -> torch.Tensor:
    """Observations of every agent, zero-padded to the widest: [M * A, B, max_obs].

    `td` has batch [M, B], or [M * B] (a collector's flat batch, seed-major) with `n_seeds` given.
    """
    leader = td.get(("leader", "observation"))  # [.., 1, D_L]
    followers = td.get(("followers", "observation"))  # [.., n, D_F]
    if leader.dim() == 3:  # [M * B, .., D]
        leader, followers = (x.reshape(n_seeds, -1, *x.shape[1:]) for x in (leader, followers))
    M, B = leader.shape[:2]
    # written once into place (a pad, a concatenation and a transpose would copy it three times), zeros only
    # where an agent's observation is narrower than the widest
    obs = leader.new_empty(M, layout.n_agents, B, layout.max_obs)
    lead, follow = leader.shape[-1], followers.shape[-1]
    obs[:, :1, :, :lead] = leader.transpose(1, 2)
    obs[:, :1, :, lead:] = 0.0
    obs[:, 1:, :, :follow] = followers.transpose(1, 2)
    obs[:, 1:, :, follow:] = 0.0
    return obs.flatten(0, 1)


def joint_obs(td: TensorDictBase) -> torch.Tensor:
    """Every agent's observation side by side, as the centralised critic sees it: [.., joint_obs]."""
    return torch.cat(
        [td.get(("leader", "observation")).flatten(-2), td.get(("followers", "observation")).flatten(-2)], -1
    )


def joint_action(td: TensorDictBase, commands: bool) -> torch.Tensor:
    """Every agent's action side by side, in `JointLayout` order: [.., joint_act]."""
    parts = [td.get(("leader", "action")).flatten(-2)]
    if commands:
        parts.append(td.get(("leader", "command")).flatten(-2))
    parts.append(td.get(("followers", "action")).flatten(-2))
    return torch.cat(parts, -1)


def draw(
    sample: Callable[..., torch.Tensor],
    shape: tuple[int, ...],
    generators: list[torch.Generator] | None,
    like: torch.Tensor,
) -> torch.Tensor:
    """`sample` (torch.rand / torch.randn) of [M, *shape], seed m from `generators[m]` (all global when None)."""
    kw = {"device": like.device, "dtype": like.dtype}
    if generators is None:
        return sample(shape, **kw)
    return torch.stack([sample(shape[1:], generator=g, **kw) for g in generators])


def act(
    raw: torch.Tensor,
    layout: JointLayout,
    mode: str,
    noise_std: float,
    tau: float,
    generators: list[torch.Generator] | None = None,
) -> torch.Tensor:
    """Raw outputs [M * A, B, max_act] -> every seed's joint action [M, B, joint_act] (`JointLayout` order).

    mode "explore": force tanh + Gaussian noise (clipped to [-1, 1]), command Gumbel-softmax with a
    hard one-hot forward and a soft gradient (straight-through); "train": the same without force noise,
    for the actor and target updates; "greedy": tanh force, argmax command. Seed m's noise comes
    from `generators[m]`.
    """
    A = layout.n_agents
    raw = raw.unflatten(0, (-1, A))  # [M, A, B, max_act]
    force = torch.tanh(raw[..., :FORCE].contiguous())  # [M, A, B, 2]; tanh of a strided slice is ~15x slower
    if mode == "explore" and noise_std > 0:
        force = (force + noise_std * draw(torch.randn, force.shape, generators, force)).clamp(-1.0, 1.0)
    parts = [force[:, 0]]
    if layout.act_dims[0] > FORCE:
        logits = raw[:, 0, :, FORCE : FORCE + N_COMMANDS]  # [M, B, 7]
        if mode == "greedy":
            parts.append(F.one_hot(logits.argmax(-1), N_COMMANDS).to(logits.dtype))
        else:
            parts.append(gumbel_straight_through(logits, tau, generators))
    parts.append(force[:, 1:].transpose(1, 2).flatten(-2))  # followers: [M, B, 2n]
    return torch.cat(parts, -1)


def gumbel_straight_through(
    logits: torch.Tensor, tau: float, generators: list[torch.Generator] | None = None
) -> torch.Tensor:
    """Gumbel-softmax [M, B, K] with a hard one-hot forward and the soft sample's gradient (straight-through).

    The same estimator as `F.gumbel_softmax(hard=True)`; the noise is drawn as -log(-log U) because
    torch's `exponential_` sampler is about 3x slower on the CPU, and this runs twice per update.
    """
    uniform = draw(torch.rand, logits.shape, generators, logits).clamp_(min=torch.finfo(logits.dtype).tiny)
    soft = ((logits - uniform.log_().neg_().log_()) / tau).softmax(-1)
    hard = F.one_hot(soft.argmax(-1), logits.shape[-1]).to(soft.dtype)
    return hard - soft.detach() + soft


class Policy(TensorDictModuleBase):
    """The predators' joint policy for collectors and evaluation: observations in, env actions out.

    It explores (Gaussian force noise, Gumbel command) under TorchRL's RANDOM exploration type, the
    collector's default, and acts greedily (tanh, argmax) under DETERMINISTIC. With M seeds
    the env's batch is M blocks of games, seed-major; block m is played by seed m's actors and
    explores with `generators[m]`.
    """

    def __init__(
        self,
        actors: Actors,
        commands: bool,
        noise_std: float,
        gumbel_tau: float,
        generators: list[torch.Generator] | None = None,
    ) -> None:
        super().__init__()
        self.actors, self.commands = actors, commands
        self.noise_std, self.gumbel_tau, self.generators = noise_std, gumbel_tau, generators
        self.in_keys = [("leader", "observation"), ("followers", "observation")]
        self.out_keys = [("leader", "action"), ("followers", "action")] + ([("leader", "command")] if commands else [])

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        layout, M = self.actors.layout, self.actors.n_seeds
        mode = "greedy" if exploration_type() in (ExplorationType.DETERMINISTIC, ExplorationType.MODE) else "explore"
        raw = self.actors(padded_obs(td, layout, M))
        joint = act(raw, layout, mode, self.noise_std, self.gumbel_tau, self.generators).flatten(0, 1)  # [M * B, joint]
        td.set(("leader", "action"), joint[:, None, :FORCE])
        at = FORCE
        if self.commands:
            td.set(("leader", "command"), joint[:, None, FORCE : FORCE + N_COMMANDS])
            at += N_COMMANDS
        td.set(("followers", "action"), joint[:, at:].unflatten(-1, (-1, FORCE)))
        return td
