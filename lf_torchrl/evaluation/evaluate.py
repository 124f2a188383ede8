"""Evaluation: captures by capturer under a policy, deterministic and batched; `lf-evaluate`.

    lf-evaluate run=studies/paper_run/case1_maddpg_seed0            # -> <run>/eval.json
    lf-evaluate sweep=outputs/sweeps/<date> episodes=2000        # every run of a sweep
    lf-evaluate run=studies/paper_grid/policies/case1.pt              # a shipped policy file (evaluation/policies.py)
    lf-evaluate run=<dir> export=<file.pt>                       # write a finished run's actors to a policy file

The paper's protocol (docs/spec.md#protocol): 100,000 steps with the deterministic policy, no curriculum, here
2,000 games of one 50-step episode each from a fixed seed, beside the same count for random-action
predators and for the run's untrained initial actors, in the same games.
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import torch
from omegaconf import OmegaConf

from lf_torchrl.cli.errors import parse_args, set_threads, user_errors
from lf_torchrl.env.leader_follower import LeaderFollowerEnv
from lf_torchrl.evaluation.captures import RandomPolicy, capture_stats
from lf_torchrl.evaluation.policies import export, load_trained, output_path, untrained_team
from lf_torchrl.training import checkpoint

EVAL_SEED = 20_190_701  # the evaluation games: the same for every run and baseline


@dataclass
class EvaluateArgs:
    """lf-evaluate's arguments (and `env.<key>=<value>`: the same team in another game)."""

    run: str | None = None  # a run dir or a policy file
    sweep: str | None = None  # every finished run under it
    episodes: int = 2000  # games of one episode each (100,000 steps)
    seed: int = EVAL_SEED  # the games' seed (the paper grid's evaluation seed by default)
    video: int | None = None  # this many greedy games as a GIF
    beside_random: bool = False  # with video: random predators in the same games beside them
    counterfactual: bool = False  # with video (COM): the same games with the command forced "free" and shuffled
    export: str | None = None  # write the run's actors to this policy file
    threads: int = 0  # torch threads (0: torch's default, every core); 1 beside a training


def video_run(
    run_dir: Path,
    games: int,
    seed: int = EVAL_SEED,
    random: bool = False,
    overrides: dict | None = None,
    counterfactual: bool = False,
) -> Path:
    """`<run>/episodes.gif` (`<name>.episodes.gif` beside a policy file): `games` greedy evaluation
    episodes of the trained team, and with `random` the same games under random predators beside them; with
    `counterfactual` (`counterfactual.gif`) the same games with the command forced "free" and shuffled beside
    them (shuffled across 100 games played at once, of which the first `games` are drawn)."""
    from lf_torchrl.evaluation.video import write_gif

    cfg, _, trained = load_trained(run_dir, "lf-evaluate", overrides)
    if counterfactual and cfg.reward.name == "noncom":
        raise ValueError("counterfactual=true: reward=noncom sends no command to intervene on")
    played = max(games, 100) if counterfactual else games
    env = LeaderFollowerEnv(cfg.env, cfg.reward, 0, num_envs=played, device=cfg.device, seed=seed)
    path = output_path(run_dir, "counterfactual.gif" if counterfactual else "episodes.gif", overrides)
    title = f"{cfg.reward.name} seed {cfg.seed}"
    write_gif(path, trained.policy, env, seed, title, random, counterfactual=counterfactual, games=games)
    return path


def evaluate_run(
    run_dir: Path, episodes: int = 2000, seed: int = EVAL_SEED, record: int = 4, overrides: dict | None = None
) -> dict:
    """eval.json of one run (or policy file): the trained greedy policy, random predators, the untrained actors."""
    cfg, payload, trained = load_trained(run_dir, "lf-evaluate", overrides)
    untrained = untrained_team(cfg)  # seeded as the run was: its initial actors
    env = LeaderFollowerEnv(cfg.env, cfg.reward, 0, num_envs=episodes, device=cfg.device, seed=seed)
    start = time.perf_counter()
    result = {
        "run": str(run_dir),
        "reward": cfg.reward.name,
        "algo": cfg.algo.name,
        "seed": cfg.seed,
        "trained_episodes": payload["progress"]["frames"] // env.cfg.max_steps,
        "overrides": overrides or {},  # env.* keys of another game than the one trained in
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
    output_path(run_dir, "eval.json", overrides).write_text(json.dumps(result, indent=2) + "\n")
    return result


def finished_runs(sweep: Path, tool: str) -> list[Path]:
    """The sweep's runs with summary.json and checkpoint.pt; each run left out is named, never lost.

    An unfinished run would be judged from a partial checkpoint; a finished one without its weights
    (they are not committed: a fresh clone has none) keeps the eval.json / analysis.json it has.
    """
    names = ("summary.json", checkpoint.CHECKPOINT)
    runs, dirs = [], {p.parent for name in names for p in sweep.rglob(name)}  # readings nest: <reading>/<run>
    for run_dir in sorted(dirs):
        finished, weights = (run_dir / "summary.json").is_file(), (run_dir / checkpoint.CHECKPOINT).is_file()
        if finished and weights:
            runs.append(run_dir)
        elif weights:
            print(f"[{tool}] {run_dir}: unfinished (no summary.json); left out", file=sys.stderr)
        elif finished:
            print(f"[{tool}] {run_dir}: no checkpoint.pt; left out, its results kept", file=sys.stderr)
    return runs


@user_errors("lf-evaluate")
def main(argv: list[str] | None = None) -> None:
    """`lf-evaluate run=<dir or policy file> | sweep=<dir> [episodes=2000] [seed=...] [env.<key>=<value> ...]`;
    `run=... video=K [beside_random=true]`; `run=<dir> export=<policy file>`. lf-train's override grammar."""
    a, overrides = parse_args(argv, EvaluateArgs, "lf-evaluate", free=("env.",))
    set_threads(a.threads, "lf-evaluate")
    default = EvaluateArgs()
    given = {k for k, v in OmegaConf.to_container(a).items() if v != getattr(default, k)}
    if overrides:
        print(f"[lf-evaluate] in another game: {' '.join(f'{k}={v}' for k, v in overrides.items())}", file=sys.stderr)
    one_run_only = bool({"video", "export"} & given) and a.run is None
    if (a.run is None) == (a.sweep is None) or one_run_only or (overrides and a.sweep is not None):
        raise ValueError(
            "usage: lf-evaluate run=<run dir or policy file> | sweep=<sweep dir> [episodes=N] [seed=S] "
            "[env.<key>=<value> with run=], or lf-evaluate run=... video=K [beside_random=true], or "
            f"lf-evaluate run=<run dir> export=<policy file>; got {' '.join(sys.argv[1:] if argv is None else argv)}"
        )
    if a.export is not None and (overrides or given - {"run", "export", "threads"}):
        raise ValueError(f"export= writes the run's actors as they are: no other argument goes with it; got {given}")
    if a.export is not None:
        path = export(Path(a.run), Path(a.export))
        print(f"{path}: the actors of {a.run}, {path.stat().st_size / 1e3:.0f} KB", file=sys.stderr)
        return
    if a.video is not None:
        path = video_run(Path(a.run), a.video, a.seed, a.beside_random, overrides, a.counterfactual)
        print(f"{path}: {a.video} greedy episodes, {path.stat().st_size / 1e6:.2f} MB", file=sys.stderr)
        return
    runs = [Path(a.run)] if a.run is not None else finished_runs(Path(a.sweep), "lf-evaluate")
    if not runs:
        raise FileNotFoundError(f"sweep={a.sweep}: no finished run (summary.json and checkpoint.pt) under it")
    for run_dir in runs:
        res = evaluate_run(run_dir, a.episodes, a.seed, 4, overrides)
        t, r = res["trained"], res["random"]
        print(
            f"{run_dir}: {t['captures_per_episode']:.2f} captures/episode "
            f"(leader {t['leader_captures_per_episode']:.2f}, followers {t['follower_captures_per_episode']:.2f}); "
            f"random {r['captures_per_episode']:.2f} -> {res['trained_over_random']:.1f}x; {res['eval_wall_s']} s",
            file=sys.stderr,
        )


if __name__ == "__main__":
    main()
