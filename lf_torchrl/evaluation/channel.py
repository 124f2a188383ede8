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
  the capture interventions of `lf-analyze` mix in, plays no part. For a stochastic actor (one whose policy
  gives its force distributions, `distributions`) the same two as divergences of the action distributions, in
  bits: listening the mean KL between two commands' distributions, influence the information between a uniformly
  drawn command and the action, E_c KL(pi(.|c) || mean_c' pi(.|c')) (Jaques et al.'s causal influence with every
  command equally likely), estimated by Monte Carlo from each command's own distribution.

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
    return read_episodes(greedy_rollout(policy, env, seed), env, policy.in_keys)


def read_episodes(rollout: TensorDictBase, env: LeaderFollowerEnv, in_keys: list) -> Episodes:
    """What the card reads of a greedy rollout [games, T] of `env`'s games."""
    td = rollout.transpose(0, 1).contiguous()  # [T, B]
    followers, prey = td["followers", "position"], td["prey_position"]
    return Episodes(
        sent=td["leader", "command"][:, :, 0].argmax(-1).cpu().numpy(),
        leader_dir=direction_bin(td["leader", "action"][:, :, 0].clamp(-1, 1).cpu().numpy()),
        follower_dir=direction_bin(td["followers", "action"].clamp(-1, 1).cpu().numpy()),
        prey_bearing=direction_bin((prey.unsqueeze(2) - followers).cpu().numpy()),
        sees=(td["followers", "observation"][..., env.observation_layout("followers")["prey_visible"]][..., 0] > 0)
        .cpu()
        .numpy(),
        states=td.flatten(0, 1).select(*in_keys),
    )


def _told(states: TensorDictBase, command_slice: slice, c: int) -> TensorDictBase:
    """`states` with every follower's observation of the command replaced by command `c`."""
    td = states.clone()
    obs = td.get(("followers", "observation")).clone()
    obs[..., command_slice] = 0.0
    obs[..., command_slice.start + c] = 1.0
    td.set(("followers", "observation"), obs)
    return td


def forces_under_each_command(
    policy: TensorDictModuleBase, states: TensorDictBase, command_slice: slice
) -> torch.Tensor:
    """The followers' greedy forces with every follower told each command in turn: [7, N, n, 2]."""
    out = []
    with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
        for c in range(N_COMMANDS):
            out.append(policy(_told(states, command_slice, c)).get(("followers", "action")).clamp(-1, 1))
    return torch.stack(out)


def distributions_under_each_command(
    policy: TensorDictModuleBase, states: TensorDictBase, command_slice: slice
) -> tuple[torch.Tensor, torch.Tensor] | None:
    """The followers' force distributions (the Normal before tanh: loc and scale [7, N, n, 2]) with every follower
    told each command in turn; None for a policy that gives none (a deterministic actor)."""
    give = getattr(policy, "distributions", None)
    if give is None:
        return None
    locs, scales = [], []
    with torch.no_grad():
        for c in range(N_COMMANDS):
            p = give(_told(states, command_slice, c)).get(("params", "followers", "action"))
            locs.append(p["loc"].float())
            scales.append(p["scale"].float())
    return torch.stack(locs), torch.stack(scales)


def listening_kl(loc: torch.Tensor, scale: torch.Tensor, samples: int = 32, seed: int = 0) -> dict[str, float]:
    """From diagonal Normals under each command [7, N, n, d] (the force before tanh: a KL is the same after it,
    tanh being one-to-one): the mean KL between two commands' distributions (listening) and the mean KL of a
    command's distribution from the mixture over commands (influence, Monte Carlo with `samples` draws from each
    distribution), both in bits."""
    k = loc.shape[0]
    var = scale.pow(2)
    ratio = var.unsqueeze(1) / var.unsqueeze(0)  # [7, 7, N, n, d]: var_c / var_c'
    gap = (loc.unsqueeze(1) - loc.unsqueeze(0)).pow(2) / var.unsqueeze(0)
    pairs = 0.5 * (ratio + gap - 1 - ratio.log()).sum(-1)  # KL(p_c || p_c') of every ordered pair
    spread = pairs.sum((0, 1)) / (k * (k - 1))
    g = torch.Generator(device=loc.device).manual_seed(seed)
    flat_loc, flat_scale = loc.flatten(1, -2), scale.flatten(1, -2)  # [7, N * n, d]
    total = 0.0
    for mu, sd in zip(flat_loc.split(4096, 1), flat_scale.split(4096, 1), strict=True):  # [7, C, d] each
        eps = torch.randn(*mu.shape[:2], samples, mu.shape[-1], generator=g, device=mu.device)
        u = mu.unsqueeze(2) + sd.unsqueeze(2) * eps  # [7, C, S, d]: each command's own draws
        z = (u.unsqueeze(1) - mu[None, :, :, None]) / sd[None, :, :, None]  # scored by every command
        log_p = (-0.5 * z.pow(2) - sd[None, :, :, None].log() - 0.5 * math.log(2 * math.pi)).sum(-1)  # [7, 7, C, S]
        own = log_p.diagonal(0, 0, 1).movedim(-1, 0)  # [7, C, S]
        mixture = torch.logsumexp(log_p, 1) - math.log(k)
        total += float((own - mixture).mean(-1).sum())
    influence = total / (k * flat_loc.shape[1])
    return {"listening_kl": float(spread.mean()) / math.log(2), "influence_kl": influence / math.log(2)}


def listening(forces: torch.Tensor) -> dict[str, float]:
    """From forces under each command [7, N, n, 2]: the mean distance between two commands' forces (listening)
    and the mean distance of a command's force from the mean over commands (causal influence)."""
    pairwise = torch.cdist(forces.permute(1, 2, 0, 3), forces.permute(1, 2, 0, 3))  # [N, n, 7, 7]
    k = forces.shape[0]
    spread = pairwise.sum((-1, -2)) / (k * (k - 1))
    influence = (forces - forces.mean(0, keepdim=True)).norm(dim=-1).mean(0)  # [N, n]
    return {"listening": float(spread.mean()), "influence": float(influence.mean())}


def information_pairs(ep: Episodes) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The (command, what it is measured against) samples of each information entry of the card."""
    sent_each = np.repeat(ep.sent[..., None], ep.follower_dir.shape[-1], -1)  # [T, B, n]: what every follower hears
    return {
        "speaker_consistency": (ep.sent, ep.leader_dir),
        "signalling_bearing": (sent_each, ep.prey_bearing),
        "signalling_sight": (sent_each, ep.sees),
        "coordination": (sent_each[:-1], ep.follower_dir[1:]),
    }


def card(policy: TensorDictModuleBase, env: LeaderFollowerEnv, seed: int, shuffles: int = 100) -> dict:
    """The channel card of the team `policy` in `env`'s games (one greedy episode of each, from `seed`)."""
    ep = episodes(policy, env, seed)
    out = {key: with_null(x, y, shuffles, seed) for key, (x, y) in information_pairs(ep).items()}
    where = env.observation_layout("followers")["command"]
    out.update(listening(forces_under_each_command(policy, ep.states, where)))
    dists = distributions_under_each_command(policy, ep.states, where)
    if dists is not None:
        out.update(listening_kl(*dists, seed=seed))
    out["games"], out["steps"] = int(ep.sent.shape[1]), int(ep.sent.shape[0])
    out["sent_frequency"] = np.bincount(ep.sent.ravel(), minlength=N_COMMANDS).tolist()
    return out


def curve_entries(
    rollout: TensorDictBase, policy: TensorDictModuleBase, env: LeaderFollowerEnv, shuffles: int = 20
) -> list[dict[str, float]]:
    """The card of each seed's team from a population's greedy rollout [M * G, T] (seed-major games, as an
    in-training evaluation plays them), flat for a metrics row: each information entry in bits and its
    permutation null's 95th percentile (`shuffles` shuffles), listening and influence (and, for a stochastic
    actor, their divergences). No generator of the run is drawn from: its training is the same with or without."""
    M = env.n_seeds
    G = rollout.shape[0] // M
    eps = [read_episodes(rollout[m * G : (m + 1) * G], env, policy.in_keys) for m in range(M)]
    states = torch.cat([ep.states for ep in eps])  # seed-major blocks, as the population's policy takes them
    where = env.observation_layout("followers")["command"]
    forces = forces_under_each_command(policy, states, where).unflatten(1, (M, -1))  # [7, M, N, n, 2]
    dists = distributions_under_each_command(policy, states, where)
    out = []
    for m, ep in enumerate(eps):
        row = {}
        for key, (x, y) in information_pairs(ep).items():
            got = with_null(x, y, shuffles, m)
            row[key], row[f"{key}_null95"] = got["bits"], got["null_95"]
        row.update(listening(forces[:, m]))
        if dists is not None:
            loc, scale = (t.unflatten(1, (M, -1))[:, m] for t in dists)
            row.update(listening_kl(loc, scale, seed=m))
        out.append(row)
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

    rows, cols = linear_sum_assignment(-(_unit(meaning) @ _unit(response).T))
    return cols[np.argsort(rows)]


def team_tables(policy: TensorDictModuleBase, env: LeaderFollowerEnv, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A team's command-meaning table (its leader's) and response table (its followers'), from its own games."""
    got = team_lexicon(policy, env, seed)
    return np.array(got["meaning"]), np.array(got["response"])


def team_lexicon(policy: TensorDictModuleBase, env: LeaderFollowerEnv, seed: int) -> dict[str, list]:
    """A team's lexicon from one greedy episode of each of `env`'s games: for each command, how often its leader
    sends it (`sent`, a share), where the prey is when it does (`meaning`: the mean unit vector from the followers'
    centre to the prey, [7, 2]) and what hearing it does to the followers (`response`: their mean force under it
    less their mean over commands, the state held, [7, 2])."""
    rollout = greedy_rollout(policy, env, seed)
    ep = read_episodes(rollout, env, policy.in_keys)
    td = rollout.transpose(0, 1)
    meaning = leader_meaning(ep, td["followers", "position"].cpu().numpy(), td["prey_position"].cpu().numpy())
    response = follower_response(
        forces_under_each_command(policy, ep.states, env.observation_layout("followers")["command"])
    )
    sent = np.bincount(ep.sent.ravel(), minlength=N_COMMANDS) / ep.sent.size
    return {"sent": sent.tolist(), "meaning": meaning.tolist(), "response": response.tolist()}


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-9)


def lexicon_stability(lexicons: list[dict], used: float = 0.01, null: int = 200, seed: int = 0) -> dict:
    """How much the seeds agree on each command: the mean resultant length of their unit meaning (and response)
    vectors over the seeds that send it in at least `used` of steps (1: every seed means the same direction by
    it; None: fewer than two seeds send it), as labelled and after relabelling every seed's commands onto the
    first seed's meanings (the same directions under other labels count as shared). Unrelated directions agree
    too (two random ones 2/pi on average), and relabelling picks the best match, so `null` holds both means over
    commands for meanings drawn at random (uniform directions, the same commands sent), `null` draws: their mean
    and 95th percentile."""
    meanings = [_unit(np.array(x["meaning"])) for x in lexicons]
    responses = [_unit(np.array(x["response"])) for x in lexicons]
    sent = [np.array(x["sent"]) for x in lexicons]
    got = _agreement(meanings, sent, used)
    rng = np.random.default_rng(seed)
    draws = []
    for _ in range(null):
        angles = rng.uniform(0, 2 * np.pi, (len(meanings), N_COMMANDS))
        drawn = [np.stack([np.cos(a), np.sin(a)], -1) for a in angles]
        draws.append([_mean(v) for v in _agreement(drawn, sent, used).values()])
    draws = np.array(draws)  # [null, 2]: labelled, relabelled
    return {
        **got,
        "response": _agreement(responses, sent, used, relabel=False)["meaning"],
        "null": {
            key: {"mean": float(draws[:, k].mean()), "p95": float(np.quantile(draws[:, k], 0.95))}
            for k, key in enumerate(("meaning", "meaning_relabelled"))
        }
        if null
        else None,
    }


def _mean(values: list[float | None]) -> float:
    kept = [v for v in values if v is not None]
    return float(np.mean(kept)) if kept else float("nan")


def _agreement(
    meanings: list[np.ndarray], sent: list[np.ndarray], used: float, relabel: bool = True
) -> dict[str, list[float | None]]:
    """Per command, the resultant length of the seeds' unit vectors [7, 2] among the seeds that send it, as labelled
    ("meaning") and relabelled onto the first seed's ("meaning_relabelled")."""

    def resultant(vectors: list[np.ndarray], users: list[np.ndarray]) -> list[float | None]:
        out = []
        for c in range(N_COMMANDS):
            picked = [v[c] for v, u in zip(vectors, users, strict=True) if u[c] >= used]
            out.append(float(np.linalg.norm(np.mean(picked, 0))) if len(picked) > 1 else None)
        return out

    if not relabel:
        return {"meaning": resultant(meanings, sent)}
    maps = [np.arange(N_COMMANDS)] + [relabelling(m, meanings[0]) for m in meanings[1:]]  # seed's c -> first's
    aligned = [m[np.argsort(p)] for m, p in zip(meanings, maps, strict=True)]  # row c: what the seed sends as c0
    aligned_sent = [s[np.argsort(p)] for s, p in zip(sent, maps, strict=True)]
    return {"meaning": resultant(meanings, sent), "meaning_relabelled": resultant(aligned, aligned_sent)}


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
