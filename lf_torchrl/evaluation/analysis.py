"""`lf-analyze run=<dir> | sweep=<dir>`: does the channel carry information, what do commands mean,
do the predators confine the prey, and who plays which role. Numbers, written to `analysis.json`.

1. Interventions: the greedy policy with the leader's command kept, always "free", uniformly random,
   or another game's (shuffled within the batch), each with the command's push kept and removed
   (`comm_force` 0); the capture change against the unmodified policy.
2. Meaning: command frequencies; each follower's mean force given the command it hears; plug-in
   mutual information (bits) between the heard command and the follower's binned force direction
   (listener), and between the prey's bearing from the leader and the command sent (speaker), each
   beside the same estimate with the commands shuffled, which is what zero looks like.
3. Confinement: per episode, the prey's occupied area (cells of a grid) and convex-hull area under
   trained vs random predators, and the prey's mean distance to the point it flees toward.
4. Roles: per predator, mean distance to the prey and share of captures; per follower, the share of
   steps it sees the prey.
"""

from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from lf_torchrl.cli.errors import parse_args, set_threads, user_errors
from lf_torchrl.env import prey as prey_rules
from lf_torchrl.env.leader_follower import N_COMMANDS, LeaderFollowerEnv
from lf_torchrl.evaluation.captures import RandomPolicy, captured, greedy_rollout
from lf_torchrl.evaluation.evaluate import EVAL_SEED, finished_runs
from lf_torchrl.evaluation.policies import load_trained, output_path

INTERVENTIONS = ("kept", "free", "random", "shuffled")
GRID_CELLS = 26  # the occupancy grid over [-1.3, 1.3]^2: cells of 0.1 x 0.1
DIRECTION_BINS = 8  # force / bearing directions, in 45 degree sectors


class CommandIntervention(TensorDictModuleBase):
    """Wraps a policy and replaces the leader's command: kept, free, random, or another game's."""

    def __init__(self, policy: TensorDictModuleBase, mode: str, generator: torch.Generator) -> None:
        super().__init__()
        if mode not in INTERVENTIONS:
            raise ValueError(f"intervention={mode!r} is not one of {INTERVENTIONS}")
        self.policy, self.mode, self.generator = policy, mode, generator
        self.in_keys, self.out_keys = policy.in_keys, policy.out_keys

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        td = self.policy(td)
        if self.mode == "kept" or ("leader", "command") not in td.keys(True):
            return td
        command = td.get(("leader", "command"))  # [B, 1, 7]
        B = command.shape[0]
        if self.mode == "free":
            ids = torch.zeros(B, dtype=torch.long, device=command.device)
        elif self.mode == "random":
            ids = torch.randint(N_COMMANDS, (B,), generator=self.generator, device=command.device)
        else:
            ids = command.argmax(-1)[:, 0][torch.randperm(B, generator=self.generator, device=command.device)]
        td.set(("leader", "command"), torch.nn.functional.one_hot(ids, N_COMMANDS).to(command.dtype).view(B, 1, -1))
        return td


@dataclass
class Rollout:
    """Greedy episodes of every game, step by step. B games, T steps, n followers."""

    leader: torch.Tensor  # [T, B, 2] positions before each step
    followers: torch.Tensor  # [T, B, n, 2]
    prey: torch.Tensor  # [T, B, 2]
    sent: torch.Tensor | None  # [T, B] command id the leader sends at t (None: non-COM)
    heard: torch.Tensor | None  # [T, B] command id the followers observe at t
    force: torch.Tensor  # [T, B, n, 2] followers' actions
    caught: torch.Tensor  # [T, B, 1 + n] captures after each step (leader, followers)
    sees: torch.Tensor  # [T, B, n] followers see the prey after each step


def rollout(policy: TensorDictModuleBase, env: LeaderFollowerEnv, seed: int) -> Rollout:
    """One greedy episode of every game from a fixed seed (`captures.greedy_rollout`), every step kept."""
    td = greedy_rollout(policy, env, seed).transpose(0, 1).contiguous()  # [T, B]: time first
    cmd_slice = env.observation_layout("followers").get("command")
    heard = None if cmd_slice is None else td["followers", "observation"][:, :, 0, cmd_slice].argmax(-1)
    return Rollout(
        leader=td["leader", "position"][:, :, 0].cpu(),
        followers=td["followers", "position"].cpu(),
        prey=td["prey_position"].cpu(),
        sent=td["leader", "command"][:, :, 0].argmax(-1).cpu() if env.commands else None,
        heard=None if heard is None else heard.cpu(),
        force=td["followers", "action"].clamp(-1, 1).cpu(),
        caught=captured(td).cpu(),
        sees=td["next", "followers", "sees_prey"][..., 0].cpu(),
    )


def joint_counts(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The contingency table of paired discrete samples: counts [values of x, values of y] (empty: [0, 0])."""
    x, y = np.asarray(x).ravel(), np.asarray(y).ravel()
    if x.size == 0:
        return np.zeros((0, 0))
    _, xi = np.unique(x, return_inverse=True)
    _, yi = np.unique(y, return_inverse=True)
    joint = np.zeros((xi.max() + 1, yi.max() + 1))
    np.add.at(joint, (xi, yi), 1.0)
    return joint


def mutual_information(x: np.ndarray, y: np.ndarray) -> float:
    """Plug-in estimate of I(X; Y) in bits from paired discrete samples."""
    joint = joint_counts(x, y)
    if joint.size == 0:
        return 0.0
    joint /= joint.sum()
    px, py = joint.sum(1, keepdims=True), joint.sum(0, keepdims=True)
    nz = joint > 0
    return float((joint[nz] * np.log2(joint[nz] / (px @ py)[nz])).sum())


def direction_bin(vec: np.ndarray) -> np.ndarray:
    """Sector (of DIRECTION_BINS) of the angle of vectors [..., 2]; zero vectors get their own bin."""
    angle = np.arctan2(vec[..., 1], vec[..., 0])
    sector = np.floor((angle + math.pi) / (2 * math.pi) * DIRECTION_BINS).astype(int) % DIRECTION_BINS
    return np.where(np.hypot(vec[..., 0], vec[..., 1]) < 1e-6, DIRECTION_BINS, sector)


def occupied_area(path: np.ndarray, cells: int = GRID_CELLS, extent: float = 1.3) -> float:
    """Area of the grid cells (of side 2 * extent / cells) that a path [T, 2] visits."""
    idx = np.clip(np.floor((path + extent) / (2 * extent) * cells).astype(int), 0, cells - 1)
    visited = {(int(i), int(j)) for i, j in idx}
    return len(visited) * (2 * extent / cells) ** 2


def hull_area(path: np.ndarray) -> float:
    """Area of the convex hull of a path [T, 2] (0 when it is a point or a line)."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        return float(ConvexHull(path).volume)
    except (QhullError, ValueError):
        return 0.0


def speaker_listener(r: Rollout, seed: int = 0) -> dict:
    """Mutual information of the channel, each beside its shuffled-command baseline."""
    if r.sent is None:
        return {}
    rng = np.random.default_rng(seed)
    bearing = direction_bin((r.prey - r.leader).numpy())  # [T, B]
    sent = r.sent.numpy()
    heard = r.heard.numpy()
    heard_force = direction_bin(r.force.numpy())  # [T, B, n]
    listener = [mutual_information(heard, heard_force[..., j]) for j in range(heard_force.shape[-1])]
    listener_null = [
        mutual_information(rng.permutation(heard.ravel()), heard_force[..., j]) for j in range(heard_force.shape[-1])
    ]
    return {
        "speaker_bits": mutual_information(bearing, sent),
        "speaker_bits_shuffled": mutual_information(bearing, rng.permutation(sent.ravel())),
        "listener_bits_per_follower": listener,
        "listener_bits_shuffled": listener_null,
    }


def meaning(r: Rollout) -> dict:
    """Command frequencies and each follower's mean force given the command it hears."""
    if r.sent is None:
        return {}
    freq = np.bincount(r.sent.numpy().ravel(), minlength=N_COMMANDS) / r.sent.numel()
    heard = r.heard.numpy()
    force = r.force.numpy()  # [T, B, n, 2]
    mean_force = {}
    for c in range(N_COMMANDS):
        mask = heard == c
        if mask.any():
            mean_force[str(c)] = force[mask].mean(0).tolist()  # [n, 2]
    return {"command_frequency": freq.tolist(), "follower_mean_force_given_heard_command": mean_force}


def confinement(r: Rollout, waypoint_offset: float) -> dict:
    """Prey's occupied area and hull area per episode, and its mean distance to its escape point."""
    prey = r.prey.numpy()  # [T, B, 2]
    areas = [occupied_area(prey[:, b]) for b in range(prey.shape[1])]
    hulls = [hull_area(prey[:, b]) for b in range(prey.shape[1])]
    predators = torch.cat([r.leader.unsqueeze(2), r.followers], 2)  # [T, B, P, 2]
    points = prey_rules.waypoints(waypoint_offset)
    targets = torch.stack([prey_rules.escape_target(p.permute(2, 1, 0), points).T for p in predators])  # [T, B, 2]
    to_target = (targets - r.prey).norm(dim=-1)
    return {
        "occupied_area": float(np.mean(areas)),
        "hull_area": float(np.mean(hulls)),
        "distance_to_escape_point": float(to_target.mean()),
    }


def roles(r: Rollout) -> dict:
    predators = torch.cat([r.leader.unsqueeze(2), r.followers], 2)  # [T, B, P, 2]
    dist = (predators - r.prey.unsqueeze(2)).norm(dim=-1).mean((0, 1))  # [P]
    caught = r.caught.float().sum((0, 1))
    return {
        "mean_distance_to_prey": dist.tolist(),
        "capture_share": (caught / caught.sum().clamp_min(1)).tolist(),
        "follower_sees_prey": r.sees.float().mean((0, 1)).tolist(),
    }


def captures_per_episode(r: Rollout) -> float:
    return float(r.caught.float().sum() / r.caught.shape[1])


def analyze_run(run_dir: Path, games: int = 1000, seed: int = EVAL_SEED, overrides: dict | None = None) -> dict:
    """analysis.json of one trained run (or policy file; `overrides`: env.* keys of another game)."""
    from omegaconf import OmegaConf

    cfg, _, team = load_trained(run_dir, "lf-analyze", overrides)
    result = {"run": str(run_dir), "reward": cfg.reward.name, "seed": cfg.seed, "games": games}
    result["overrides"] = overrides or {}

    env = LeaderFollowerEnv(cfg.env, cfg.reward, 0, num_envs=games, device=cfg.device, seed=seed)
    base_rollout = rollout(team.policy, env, seed)
    base = captures_per_episode(base_rollout)
    interventions = {}
    for push in ("kept", "removed"):
        env_cfg = OmegaConf.to_container(cfg.env)
        env_cfg["comm_force"] = env_cfg["comm_force"] if push == "kept" else 0.0
        env = LeaderFollowerEnv(env_cfg, cfg.reward, 0, num_envs=games, device=cfg.device, seed=seed)
        for mode in INTERVENTIONS:
            gen = torch.Generator(device=env.device).manual_seed(seed)
            r = rollout(CommandIntervention(team.policy, mode, gen), env, seed)
            interventions[f"{mode}/push_{push}"] = captures_per_episode(r) - base
    result["captures_per_episode"] = base
    result["intervention_change"] = interventions
    result["meaning"] = meaning(base_rollout)
    result["information"] = speaker_listener(base_rollout)
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        random = rollout(RandomPolicy(env), env, seed)
    result["confinement"] = {
        "trained": confinement(base_rollout, cfg.env.prey.waypoint_offset),
        "random": confinement(random, cfg.env.prey.waypoint_offset),
    }
    result["roles"] = roles(base_rollout)
    output_path(run_dir, "analysis.json", overrides).write_text(json.dumps(result, indent=2) + "\n")
    return result


@dataclass
class AnalyzeArgs:
    """lf-analyze's arguments (and `env.<key>=<value>`: the same team in another game)."""

    run: str | None = None  # a run dir or a policy file
    sweep: str | None = None  # every finished run under it
    games: int = 1000  # games of one episode each for the analysis, the card, cross-play and the lexicon
    threads: int = 0  # torch threads (0: torch's default, every core); 1 beside a training
    card: str = "off"  # the channel card (evaluation/channel.py) -> channel_card.json: off, also, or only
    crossplay: str | None = None  # a folder of one setting's teams (policy files): their cross-play matrix
    lexicon: str | None = None  # a folder of teams (policy files) of one algorithm: each COM setting's lexicon
    reward: str | None = None  # with crossplay: the setting (its teams among the folder's)
    algo: str | None = None  # with crossplay: the algorithm (its teams among the folder's)


def write_card(run_dir: Path, games: int, seed: int, overrides: dict | None = None) -> dict:
    """The channel card of a run's or a policy file's team, written to `channel_card.json` beside its results."""

    from lf_torchrl.evaluation.channel import card

    cfg, _, trained = load_trained(run_dir, "lf-analyze", overrides)
    env = LeaderFollowerEnv(cfg.env, cfg.reward, 0, num_envs=games, device=cfg.device, seed=seed)
    out = {
        "run": str(run_dir),
        "reward": cfg.reward.name,
        "algo": cfg.algo.name,
        "seed": cfg.seed,
        **card(trained.policy, env, seed),
    }
    output_path(run_dir, "channel_card.json", overrides).write_text(json.dumps(out, indent=2) + "\n")
    return out


def write_crossplay(folder: Path, reward: str | None, algo: str | None, games: int, seed: int) -> dict:
    """The cross-play matrix of the teams (policy files) of one setting and algorithm under `folder`, written to
    `<folder>/crossplay_<reward>_<algo>.json`."""
    from lf_torchrl.evaluation.channel import crossplay

    if reward is None or algo is None:
        raise ValueError("crossplay=<folder> needs reward=<setting> and algo=<algorithm>: one setting's teams")
    chosen = policy_files(folder).get((reward, algo), [])
    if len(chosen) < 2:
        raise FileNotFoundError(f"crossplay={folder}: {len(chosen)} policy files of {reward} x {algo}; it needs two")
    loaded = [load_trained(f, "lf-analyze") for f in chosen]
    cfg = loaded[0][0]
    env = LeaderFollowerEnv(cfg.env, cfg.reward, 0, num_envs=games, device=cfg.device, seed=seed)
    out = {"teams": [str(f) for f in chosen], "seeds": [c.seed for c, _, _ in loaded], "games": games}
    out.update(crossplay([team.policy for _, _, team in loaded], env, seed))
    cap, rel = np.array(out["captures"]), np.array(out["relabelled"])
    off = ~np.eye(len(chosen), dtype=bool)
    out["self_play_mean"], out["cross_play_mean"] = float(np.diag(cap).mean()), float(cap[off].mean())
    out["relabelled_cross_play_mean"] = float(rel[off].mean())
    (folder / f"crossplay_{reward}_{algo}.json").write_text(json.dumps(out, indent=2) + "\n")
    print(
        f"[lf-analyze] cross-play of {len(chosen)} {reward} x {algo} teams: self-play {out['self_play_mean']:.2f} "
        f"captures/episode, cross-play {out['cross_play_mean']:.2f}, "
        f"relabelled {out['relabelled_cross_play_mean']:.2f}",
        file=sys.stderr,
    )
    return out


def policy_files(folder: Path) -> dict[tuple[str, str], list[Path]]:
    """The policy files under `folder`, by (setting, algorithm), in path order."""
    from lf_torchrl.evaluation.policies import read

    found: dict[tuple[str, str], list[Path]] = {}
    for f in sorted(folder.rglob("*.pt")):
        if f.name != "checkpoint.pt":
            config = read(f)["config"]
            found.setdefault((config["reward"]["name"], config["algo"]["name"]), []).append(f)
    return found


def write_lexicon(folder: Path, algo: str | None, games: int, seed: int) -> dict:
    """Each COM setting's lexicon over the teams (policy files) of `algo` under `folder`: every team's table and
    the seeds' agreement per command (`channel.lexicon_stability`), to `<folder>/lexicon_<algo>.json`, drawn in
    `<folder>/fig_lexicon_<algo>.png`."""
    from lf_torchrl.evaluation.channel import lexicon_stability, team_lexicon
    from lf_torchrl.reporting.figures import fig_lexicon

    if algo is None:
        raise ValueError("lexicon=<folder> needs algo=<algorithm>: the teams of one algorithm")
    files = {r: fs for (r, a), fs in policy_files(folder).items() if a == algo and r != "noncom"}
    if not files:
        raise FileNotFoundError(f"lexicon={folder}: no policy file of a COM setting x {algo} under it")
    out = {"algo": algo, "games": games, "settings": {}}
    for reward, chosen in sorted(files.items()):
        teams = []
        for f in chosen:
            cfg, _, team = load_trained(f, "lf-analyze")
            env = LeaderFollowerEnv(cfg.env, cfg.reward, 0, num_envs=games, device=cfg.device, seed=seed)
            teams.append({"team": str(f), "seed": cfg.seed, **team_lexicon(team.policy, env, seed)})
        out["settings"][reward] = {"teams": teams, "agreement": lexicon_stability(teams)}
        agreed = [x for x in out["settings"][reward]["agreement"]["meaning"] if x is not None]
        print(
            f"[lexicon] {reward} x {algo}: {len(teams)} teams, the seeds' agreement on a command's meaning "
            f"{np.mean(agreed) if agreed else float('nan'):.2f} (1: all the same)",
            file=sys.stderr,
        )
    (folder / f"lexicon_{algo}.json").write_text(json.dumps(out, indent=2) + "\n")
    fig_lexicon(out, folder / f"fig_lexicon_{algo}.png")
    return out


@user_errors("lf-analyze")
def main(argv: list[str] | None = None) -> None:
    """`lf-analyze run=<dir or policy file> | sweep=<dir> [games=1000] [env.<key>=<value> ...]`."""
    a, overrides = parse_args(argv, AnalyzeArgs, "lf-analyze", free=("env.",))
    set_threads(a.threads, "lf-analyze")
    if a.crossplay is not None:
        write_crossplay(Path(a.crossplay), a.reward, a.algo, a.games, EVAL_SEED)
        return
    if a.lexicon is not None:
        write_lexicon(Path(a.lexicon), a.algo, a.games, EVAL_SEED)
        return
    if overrides:
        print(f"[lf-analyze] in another game: {' '.join(f'{k}={v}' for k, v in overrides.items())}", file=sys.stderr)
    if (a.run is None) == (a.sweep is None) or (overrides and a.run is None):
        raise ValueError(
            "usage: lf-analyze run=<run dir or policy file> | sweep=<sweep dir> [games=N] "
            f"[env.<key>=<value> with run=]; got {' '.join(sys.argv[1:] if argv is None else argv)}"
        )
    runs = [Path(a.run)] if a.run is not None else finished_runs(Path(a.sweep), "lf-analyze")
    if not runs:
        raise FileNotFoundError(f"sweep={a.sweep}: no finished run (summary.json and checkpoint.pt) under it")
    if a.card not in ("off", "also", "only"):
        raise ValueError(f"card={a.card!r} is not allowed: off, also (beside analysis.json) or only")
    for run_dir in runs:
        if a.card != "off":
            c = write_card(run_dir, a.games, EVAL_SEED, overrides)
            print(
                f"{run_dir}: card: speaker {c['speaker_consistency']['bits']:.3f} bits, signalling "
                f"{c['signalling_bearing']['bits']:.3f}, coordination {c['coordination']['bits']:.3f}, listening "
                f"{c['listening']:.3f}, influence {c['influence']:.3f}",
                file=sys.stderr,
            )
            if a.card == "only":
                continue
        res = analyze_run(run_dir, a.games, EVAL_SEED, overrides)
        info = res["information"]
        print(
            f"{run_dir}: {res['captures_per_episode']:.2f} captures/episode; "
            + ", ".join(f"{k} {v:+.2f}" for k, v in res["intervention_change"].items())
            + (
                f"; speaker {info['speaker_bits']:.3f} bits (shuffled {info['speaker_bits_shuffled']:.3f})"
                if info
                else ""
            ),
            file=sys.stderr,
        )


if __name__ == "__main__":
    main()
