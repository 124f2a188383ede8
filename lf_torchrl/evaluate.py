"""Evaluation: captures by capturer under a policy, deterministic and batched; `lf-evaluate`.

    lf-evaluate run=outputs/train/case1_maddpg_seed0            # -> <run>/eval.json
    lf-evaluate sweep=outputs/sweeps/<date> episodes=2000        # every run of a sweep

The paper's protocol (SPEC §6): 100,000 steps with the deterministic policy, no curriculum, here
2,000 games of one 50-step episode each from a fixed seed, beside the same count for random-action
predators and for the run's untrained initial actors, in the same games.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

from lf_torchrl.env.leader_follower import LeaderFollowerEnv

EVAL_SEED = 20_190_701  # the evaluation games: the same for every run and baseline


class RandomPolicy(TensorDictModuleBase):
    """Uniform random forces and commands: the baseline predators of the same game."""

    def __init__(self, env: LeaderFollowerEnv) -> None:
        super().__init__()
        self.env = env
        self.in_keys, self.out_keys = [], list(env.action_keys)

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        return self.env.rand_action(td)


@torch.no_grad()
def capture_stats(
    policy: TensorDictModuleBase, env: LeaderFollowerEnv, seed: int, episodes: int = 1, record: int = 0
) -> dict:
    """`episodes` full episodes of every game, greedy, from a fixed seed: captures by capturer.

    Per-episode means (and their spread over episodes) of all captures, the leader's and the
    followers' (each follower's too), and the share of follower-steps that see the prey. With
    `record` > 0 the first `record` games' first episode is kept as trajectories for loci plots.
    """
    counts, seen, paths = _play(policy, env, seed, episodes, record)
    out = _summarize(counts, seen, env.cfg.max_steps)
    if record:
        out["trajectories"] = _stack_paths(paths)
    return out


@torch.no_grad()
def block_capture_stats(
    policy: TensorDictModuleBase, env: LeaderFollowerEnv, seed: int, episodes: int = 1
) -> list[dict]:
    """`capture_stats` of each block of games of a multi-seed env (one block per seed), in block order."""
    counts, seen, _ = _play(policy, env, seed, episodes, 0)
    G = env.games_per_group
    return [
        _summarize(counts[:, g * G : (g + 1) * G], seen[g * G : (g + 1) * G], env.cfg.max_steps)
        for g in range(env.groups)
    ]


def _play(policy, env: LeaderFollowerEnv, seed: int, episodes: int, record: int):
    """Greedy episodes: captures [episodes, B, 1 + n] (leader, followers), steps seeing the prey [B, n], paths."""
    env.set_seed(seed)
    td = env.reset()
    B, n, T = env.batch_size[0], env.n_followers, env.cfg.max_steps
    per_episode = torch.zeros(episodes, B, 1 + n, device=env.device)
    seen = torch.zeros(B, n, device=env.device)
    paths = []
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        for e in range(episodes):
            for _ in range(T):
                if e == 0 and record:
                    paths.append(_snapshot(td, record))
                td = env.step(policy(td))["next"]
                per_episode[e, :, :1] += td["leader", "captured"][..., 0]
                per_episode[e, :, 1:] += td["followers", "captured"][..., 0]
                seen += td["followers", "sees_prey"][..., 0]
            td = env.reset()
    return per_episode.cpu(), seen.cpu(), paths


def _summarize(per_episode: torch.Tensor, seen: torch.Tensor, T: int) -> dict:
    counts = per_episode.flatten(0, 1)  # [episodes * B, 1 + n]
    total = counts.sum(-1)
    episodes = per_episode.shape[0]
    sees = seen.mean(0) / (episodes * T)  # [n]: share of steps each follower sees the prey
    spread = counts.shape[0] > 1
    return {
        "episodes": counts.shape[0],
        "steps": counts.shape[0] * T,
        "captures": int(total.sum()),
        "captures_per_episode": total.mean().item(),
        "captures_per_episode_std": total.std().item() if spread else 0.0,
        "captures_per_episode_ci95": 1.96 * total.std().item() / math.sqrt(counts.shape[0]) if spread else 0.0,
        "leader_captures_per_episode": counts[:, 0].mean().item(),
        "follower_captures_per_episode": counts[:, 1:].sum(-1).mean().item(),
        "each_follower_captures_per_episode": counts[:, 1:].mean(0).tolist(),
        "leader_share": (counts[:, 0].sum() / total.sum().clamp_min(1)).item(),
        "follower_sees_prey": sees.mean().item(),
        "each_follower_sees_prey": sees.tolist(),
    }


def _snapshot(td: TensorDictBase, games: int) -> dict:
    return {
        "leader": td["leader", "position"][:games, 0].tolist(),
        "followers": td["followers", "position"][:games].tolist(),
        "prey": td["prey_position"][:games].tolist(),
        "sees": td["followers", "sees_prey"][:games, :, 0].tolist(),
    }


def _stack_paths(paths: list[dict]) -> list[dict]:
    """Per game: lists over time of leader [T, 2], followers [T, n, 2], prey [T, 2], sees [T, n]."""
    games = len(paths[0]["prey"])
    return [{k: [step[k][g] for step in paths] for k in paths[0]} for g in range(games)]


def evaluate_run(run_dir: Path, episodes: int = 2000, seed: int = EVAL_SEED, record: int = 4) -> dict:
    """eval.json of one run: the final checkpoint's greedy policy, random predators, the untrained actors."""
    from lf_torchrl import checkpoint
    from lf_torchrl.config import saved_config
    from lf_torchrl.train import build

    payload = checkpoint.load(run_dir / checkpoint.CHECKPOINT)
    cfg = saved_config(payload["config"])
    cfg.experiment.eval_games = 1  # build() makes a small in-training eval env we do not use
    untrained = build(cfg)  # seeded as the run was: its initial actors
    trained = build(cfg)
    trained.loss.load_state_dict(payload["loss"])
    env = LeaderFollowerEnv(cfg.env, cfg.reward, 0, num_envs=episodes, device=cfg.device, seed=seed)
    start = time.perf_counter()
    result = {
        "run": str(run_dir),
        "reward": cfg.reward.name,
        "algo": cfg.algo.name,
        "seed": cfg.seed,
        "trained_episodes": payload["progress"]["frames"] // env.cfg.max_steps,
        "eval_seed": seed,
        "trained": capture_stats(trained.policy, env, seed, record=record),
    }
    result["eval_wall_s"] = round(time.perf_counter() - start, 3)
    with torch.random.fork_rng(devices=[]):  # random actions from a fixed seed: the same baseline every time
        torch.manual_seed(seed)
        result["random"] = capture_stats(RandomPolicy(env), env, seed)
    result["untrained"] = capture_stats(untrained.policy, env, seed)
    result["trained_over_random"] = result["trained"]["captures_per_episode"] / max(
        result["random"]["captures_per_episode"], 1e-9
    )
    (run_dir / "eval.json").write_text(json.dumps(result, indent=2) + "\n")
    return result


def finished_runs(sweep: Path, tool: str) -> list[Path]:
    """The sweep's runs with summary.json and checkpoint.pt; each run left out is named, never lost.

    An unfinished run would be judged from a partial checkpoint; a finished one without its weights
    (they are not committed: a fresh clone has none) keeps the eval.json / analysis.json it has.
    """
    from lf_torchrl import checkpoint

    runs, dirs = [], {p.parent for name in ("summary.json", checkpoint.CHECKPOINT) for p in sweep.glob(f"*/{name}")}
    for run_dir in sorted(dirs):
        finished, weights = (run_dir / "summary.json").is_file(), (run_dir / checkpoint.CHECKPOINT).is_file()
        if finished and weights:
            runs.append(run_dir)
        elif weights:
            print(f"[{tool}] {run_dir}: unfinished (no summary.json); left out", file=sys.stderr)
        elif finished:
            print(f"[{tool}] {run_dir}: no checkpoint.pt; left out, its results kept", file=sys.stderr)
    return runs


def main(argv: list[str] | None = None) -> None:
    """`lf-evaluate run=<dir> | sweep=<dir> [episodes=2000] [seed=...]`."""
    args = dict(a.split("=", 1) for a in (sys.argv[1:] if argv is None else argv) if "=" in a)
    unknown = set(args) - {"run", "sweep", "episodes", "seed"}
    if unknown or not ({"run", "sweep"} & set(args)):
        raise SystemExit(
            f"usage: lf-evaluate run=<run dir> | sweep=<sweep dir> [episodes=N] [seed=S]; got {unknown or args}"
        )
    runs = [Path(args["run"])] if "run" in args else finished_runs(Path(args["sweep"]), "lf-evaluate")
    if not runs:
        raise SystemExit(f"sweep={args['sweep']}: no finished run (summary.json and checkpoint.pt) under it")
    for run_dir in runs:
        res = evaluate_run(run_dir, int(args.get("episodes", 2000)), int(args.get("seed", EVAL_SEED)))
        t, r = res["trained"], res["random"]
        print(
            f"{run_dir}: {t['captures_per_episode']:.2f} captures/episode "
            f"(leader {t['leader_captures_per_episode']:.2f}, followers {t['follower_captures_per_episode']:.2f}); "
            f"random {r['captures_per_episode']:.2f} -> {res['trained_over_random']:.1f}x; {res['eval_wall_s']} s",
            file=sys.stderr,
        )


if __name__ == "__main__":
    main()
