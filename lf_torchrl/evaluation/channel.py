"""The channel card of a trained team: does a command mean anything, and does anyone listen?

The measures of the emergent-communication literature (Lowe et al. 2019, "On the pitfalls of measuring emergent
communication"; Jaques et al. 2019), from greedy episodes of the team:

- speaker consistency: I(command sent; the leader's own force direction);
- positive signalling: I(command; what the leader sees that the followers do not): the prey's bearing from each
  follower, and whether that follower sees it;
- instantaneous coordination: I(command at t; each follower's force direction at t+1);
- positive listening and causal influence, at the policy level: hold each visited state fixed and feed each
  follower's actor every one of the seven commands. Listening is the mean spread of its force across commands
  (the mean distance between the forces two commands give), influence the mean distance of the force under a
  command from the mean force over commands. Both read the actor alone, so the command's physical push, which
  the capture interventions of `lf-analyze` mix in, plays no part.

Every information estimate is in bits, Miller-Madow bias-corrected, beside a permutation null (the same estimate
with the command shuffled over the samples); listening and influence beside the same measures with the
followers' observations given the command they heard, which is zero by construction for a deaf team.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

from lf_torchrl.env.leader_follower import N_COMMANDS, LeaderFollowerEnv
from lf_torchrl.evaluation.analysis import direction_bin, joint_counts
from lf_torchrl.evaluation.captures import greedy_rollout


def entropy_mm(counts: np.ndarray) -> float:
    """Miller-Madow entropy in bits from counts: the plug-in estimate plus (occupied bins - 1) / (2 N ln 2)."""
    counts = counts[counts > 0].astype(float)
    n = counts.sum()
    if n == 0:
        return 0.0
    p = counts / n
    return float(-(p * np.log2(p)).sum() + (len(counts) - 1) / (2 * n * math.log(2)))


def information(x: np.ndarray, y: np.ndarray) -> float:
    """I(X; Y) in bits from paired discrete samples, each entropy Miller-Madow corrected (clipped at 0)."""
    joint = joint_counts(x, y)
    if joint.size == 0:
        return 0.0
    mi = entropy_mm(joint.sum(1)) + entropy_mm(joint.sum(0)) - entropy_mm(joint.ravel())
    return max(0.0, mi)


def with_null(x: np.ndarray, y: np.ndarray, shuffles: int = 100, seed: int = 0) -> dict[str, float]:
    """`information(x, y)`, the mean and 95th percentile of its permutation null (x shuffled), and the p of the
    estimate under that null (with the +1 that keeps it above 0)."""
    rng = np.random.default_rng(seed)
    x, y = np.asarray(x).ravel(), np.asarray(y).ravel()
    got = information(x, y)
    null = np.array([information(rng.permutation(x), y) for _ in range(shuffles)])
    return {
        "bits": got,
        "null_mean": float(null.mean()),
        "null_95": float(np.quantile(null, 0.95)),
        "p": float((1 + (null >= got).sum()) / (1 + shuffles)),
    }


@dataclass
class Episodes:
    """What the card reads of greedy episodes: [T, B] time first."""

    sent: np.ndarray  # [T, B] command the leader sends
    leader_dir: np.ndarray  # [T, B] direction bin of the leader's force
    follower_dir: np.ndarray  # [T, B, n] direction bins of the followers' forces
    prey_bearing: np.ndarray  # [T, B, n] direction bin of the prey from each follower
    sees: np.ndarray  # [T, B, n] whether each follower sees the prey
    states: TensorDictBase  # the visited states, flat [T * B]


def episodes(policy: TensorDictModuleBase, env: LeaderFollowerEnv, seed: int) -> Episodes:
    """One greedy episode of every game of `env` (a COM setting), kept for the card."""
    if not env.commands:
        raise ValueError(f"reward={env.reward_cfg.name}: non-COM has no commands to read")
    td = greedy_rollout(policy, env, seed).transpose(0, 1).contiguous()  # [T, B]
    followers, prey = td["followers", "position"], td["prey_position"]
    return Episodes(
        sent=td["leader", "command"][:, :, 0].argmax(-1).cpu().numpy(),
        leader_dir=direction_bin(td["leader", "action"][:, :, 0].clamp(-1, 1).cpu().numpy()),
        follower_dir=direction_bin(td["followers", "action"].clamp(-1, 1).cpu().numpy()),
        prey_bearing=direction_bin((prey.unsqueeze(2) - followers).cpu().numpy()),
        sees=(td["followers", "observation"][..., env.observation_layout("followers")["prey_visible"]][..., 0] > 0)
        .cpu()
        .numpy(),
        states=td.flatten(0, 1).select(*policy.in_keys),
    )


def forces_under_each_command(
    policy: TensorDictModuleBase, states: TensorDictBase, command_slice: slice
) -> torch.Tensor:
    """The followers' greedy forces with every follower told each command in turn: [7, N, n, 2]."""
    out = []
    with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
        for c in range(N_COMMANDS):
            td = states.clone()
            obs = td.get(("followers", "observation")).clone()
            obs[..., command_slice] = 0.0
            obs[..., command_slice.start + c] = 1.0
            td.set(("followers", "observation"), obs)
            out.append(policy(td).get(("followers", "action")).clamp(-1, 1))
    return torch.stack(out)


def listening(forces: torch.Tensor) -> dict[str, float]:
    """From forces under each command [7, N, n, 2]: the mean distance between two commands' forces (listening)
    and the mean distance of a command's force from the mean over commands (causal influence)."""
    pairwise = torch.cdist(forces.permute(1, 2, 0, 3), forces.permute(1, 2, 0, 3))  # [N, n, 7, 7]
    k = forces.shape[0]
    spread = pairwise.sum((-1, -2)) / (k * (k - 1))
    influence = (forces - forces.mean(0, keepdim=True)).norm(dim=-1).mean(0)  # [N, n]
    return {"listening": float(spread.mean()), "influence": float(influence.mean())}


def card(policy: TensorDictModuleBase, env: LeaderFollowerEnv, seed: int, shuffles: int = 100) -> dict:
    """The channel card of the team `policy` in `env`'s games (one greedy episode of each, from `seed`)."""
    ep = episodes(policy, env, seed)
    n = ep.follower_dir.shape[-1]
    sent_each = np.repeat(ep.sent[..., None], n, -1)  # [T, B, n]: the command every follower hears
    out = {
        "speaker_consistency": with_null(ep.sent, ep.leader_dir, shuffles, seed),
        "signalling_bearing": with_null(sent_each, ep.prey_bearing, shuffles, seed),
        "signalling_sight": with_null(sent_each, ep.sees, shuffles, seed),
        "coordination": with_null(sent_each[:-1], ep.follower_dir[1:], shuffles, seed),
    }
    forces = forces_under_each_command(policy, ep.states, env.observation_layout("followers")["command"])
    out.update(listening(forces))
    out["games"], out["steps"] = int(ep.sent.shape[1]), int(ep.sent.shape[0])
    out["sent_frequency"] = np.bincount(ep.sent.ravel(), minlength=N_COMMANDS).tolist()
    return out


# ---------------------------------------------------------------- cross-play: is the language shared?


class Mixed(TensorDictModuleBase):
    """A team of one seed's leader and another's followers: the leader's force and command from `leader`, the
    followers' forces from `followers`; `relabel[c]` is sent where the leader would send c (None: as it is)."""

    def __init__(
        self, leader: TensorDictModuleBase, followers: TensorDictModuleBase, relabel: np.ndarray | None = None
    ) -> None:
        super().__init__()
        self.leader, self.followers = leader, followers
        self.relabel = None if relabel is None else torch.as_tensor(relabel, dtype=torch.long)
        self.in_keys, self.out_keys = leader.in_keys, leader.out_keys

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        spoken = self.leader(td.clone())
        command = spoken.get(("leader", "command"))
        if self.relabel is not None:
            ids = self.relabel.to(command.device)[command.argmax(-1)]
            command = torch.nn.functional.one_hot(ids, N_COMMANDS).to(command.dtype)
        td = self.followers(td)
        td.set(("leader", "action"), spoken.get(("leader", "action")))
        td.set(("leader", "command"), command)
        return td


def leader_meaning(ep: Episodes, followers: np.ndarray, prey: np.ndarray) -> np.ndarray:
    """What each command says, as its leader uses it: the mean unit vector from the followers' centre to the prey
    when it is sent [7, 2] (zero for a command never sent). `followers` [T, B, n, 2], `prey` [T, B, 2]."""
    to_prey = prey - followers.mean(-2)
    to_prey = to_prey / np.maximum(np.linalg.norm(to_prey, axis=-1, keepdims=True), 1e-9)
    out = np.zeros((N_COMMANDS, 2))
    for c in range(N_COMMANDS):
        sent = ep.sent == c
        if sent.any():
            out[c] = to_prey[sent].mean(0)
    return out


def follower_response(forces: torch.Tensor) -> np.ndarray:
    """What hearing each command does to the followers: the mean force under it less the mean force over all
    commands, over the visited states and the followers [7, 2] (from `forces_under_each_command`)."""
    return (forces - forces.mean(0, keepdim=True)).mean((1, 2)).cpu().numpy()


def relabelling(meaning: np.ndarray, response: np.ndarray) -> np.ndarray:
    """The one-to-one map from a leader's commands to a listener's that best matches what the leader means by each
    to what the listener does on hearing it (most cosine similarity in total; scipy's assignment solver)."""
    from scipy.optimize import linear_sum_assignment

    def unit(v: np.ndarray) -> np.ndarray:
        return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-9)

    rows, cols = linear_sum_assignment(-(unit(meaning) @ unit(response).T))
    return cols[np.argsort(rows)]


def team_tables(policy: TensorDictModuleBase, env: LeaderFollowerEnv, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A team's command-meaning table (its leader's) and response table (its followers'), from its own games."""
    td = greedy_rollout(policy, env, seed).transpose(0, 1).contiguous()
    ep = episodes(policy, env, seed)
    meaning = leader_meaning(ep, td["followers", "position"].cpu().numpy(), td["prey_position"].cpu().numpy())
    response = follower_response(
        forces_under_each_command(policy, ep.states, env.observation_layout("followers")["command"])
    )
    return meaning, response


def crossplay(teams: list[TensorDictModuleBase], env: LeaderFollowerEnv, seed: int) -> dict[str, list[list[float]]]:
    """Greedy captures per episode with the leader of team i and the followers of team j [S, S] (the diagonal is
    self-play), as they are and with each leader's commands relabelled to the other team's meanings."""
    from lf_torchrl.evaluation.captures import capture_stats

    tables = [team_tables(t, env, seed) for t in teams]
    S = len(teams)
    plain, relabelled = np.zeros((S, S)), np.zeros((S, S))
    for i in range(S):
        for j in range(S):
            plain[i, j] = capture_stats(Mixed(teams[i], teams[j]), env, seed)["captures_per_episode"]
            relabel = None if i == j else relabelling(tables[i][0], tables[j][1])
            relabelled[i, j] = (
                plain[i, j]
                if i == j
                else capture_stats(Mixed(teams[i], teams[j], relabel), env, seed)["captures_per_episode"]
            )
    return {"captures": plain.tolist(), "relabelled": relabelled.tolist()}
