"""Animated episodes of a trained run: `lf-evaluate run=<dir> video=K [beside_random=1] [counterfactual=1]` ->
`<dir>/episodes.gif`.

K greedy evaluation games played one after another, drawn by the env's headless renderer (leader
purple, prey green, followers red while they see the prey and black otherwise, their view circles),
captioned with the step, the command the followers hear in words and each predator's running capture
count; optionally the same games under random predators beside them, or (`counterfactual`) the same games
with the followers told "free" throughout and told another game's command (shuffled), so that what the
channel does is seen. Written by matplotlib's PillowWriter (Pillow's GIF encoder), not by hand.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from tensordict.nn import TensorDictModuleBase

from lf_torchrl.env.leader_follower import COMMANDS, LeaderFollowerEnv
from lf_torchrl.evaluation.captures import RandomPolicy, captured, greedy_rollout


def play(
    policy: TensorDictModuleBase, env: LeaderFollowerEnv, seed: int, size: int, drawn: list[int] | None = None
) -> dict:
    """Every game of `env` for one greedy episode (`captures.greedy_rollout`): frames [T, len(drawn), size,
    size, 3] of the games `drawn` (default: all) after each step, the command sent and the running capture
    count of each predator at every step."""
    td = greedy_rollout(policy, env, seed)  # [games, T]
    after = td["next"]
    parts = [after["leader", "position"], after["followers", "position"], after["prey_position"].unsqueeze(-2)]
    if (obstacles := after.get("obstacle_position", None)) is not None:
        parts.append(obstacles)
    pos = torch.cat(parts, -2).cpu().numpy()  # [games, T, entities, 2]
    games, T = pos.shape[:2]
    drawn = list(range(games)) if drawn is None else drawn
    frames = np.stack([np.stack([env.draw(pos[g, t], size) for g in drawn]) for t in range(T)])
    sent = td["leader", "command"][:, :, 0].argmax(-1).T.tolist() if env.commands else [[None] * games] * T
    running = captured(td).int().cumsum(1).transpose(0, 1).tolist()  # [T][games][predators]
    return {"frames": frames, "commands": sent, "counts": running}


def per_seed_videos(
    policy: TensorDictModuleBase, env: LeaderFollowerEnv, seed: int, games: int, size: int = 128
) -> list[torch.Tensor]:
    """For each seed of `env`: its first `games` greedy games one after another, as the uint8
    video [1, T * games, 3, size, size] that TorchRL's `Logger.log_video` takes."""
    k, G = min(games, env.games_per_seed), env.games_per_seed
    frames = play(policy, env, seed, size, [b * G + g for b in range(env.n_seeds) for g in range(k)])["frames"]
    T = frames.shape[0]
    clips = frames.reshape(T, env.n_seeds, k, size, size, 3).transpose(1, 2, 0, 5, 3, 4)  # [seeds, k, T, 3, H, W]
    return [torch.from_numpy(np.ascontiguousarray(c.reshape(1, k * T, 3, size, size))) for c in clips]


def caption(step: int, command: int | None, counts: list[int]) -> str:
    """The text under a frame: step, the command in words (paper Table II), captures so far."""
    said = "nothing (non-COM)" if command is None else f'"{COMMANDS[command]}"'
    followers = " ".join(str(c) for c in counts[1:])
    return f"step {step:2d}  leader says {said}\ncaptures: leader {counts[0]}, followers {followers}"


def write_gif(
    path: Path,
    trained: TensorDictModuleBase,
    env: LeaderFollowerEnv,
    seed: int,
    title: str,
    random: bool = False,
    size: int = 200,
    fps: int = 10,
    counterfactual: bool = False,
    games: int | None = None,
) -> list[str]:
    """Write the GIF of `env`'s first `games` games (default: all) played in turn; returns every frame's caption
    (trained panel). `counterfactual`: beside it the same games with the command forced to "free" and shuffled
    across `env`'s games (`lf_torchrl.evaluation.analysis.CommandIntervention`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter

    drawn = list(range(env.batch_size[0] if games is None else games))
    panels = [("as sent" if counterfactual else "trained", play(trained, env, seed, size, drawn))]
    if counterfactual:
        from lf_torchrl.evaluation.analysis import CommandIntervention

        for name, mode in (("told free", "free"), ("told another game's", "shuffled")):
            told = CommandIntervention(trained, mode, torch.Generator(device=env.device).manual_seed(seed))
            panels.append((name, play(told, env, seed, size, drawn)))
    if random:
        with torch.random.fork_rng(devices=[]):  # the same random predators every time
            torch.manual_seed(seed)
            panels.append(("random predators", play(RandomPolicy(env), env, seed, size, drawn)))
    T, games = panels[0][1]["frames"].shape[:2]
    fig, axes = plt.subplots(1, len(panels), figsize=(2.6 * len(panels), 3.1), dpi=80, squeeze=False)
    images, texts = [], []
    for ax, (name, _) in zip(axes[0], panels, strict=True):
        images.append(ax.imshow(np.zeros((size, size, 3), dtype=np.uint8)))
        texts.append(ax.text(0.0, -0.04, "", transform=ax.transAxes, va="top", fontsize=6.5, family="monospace"))
        ax.set_title(f"{title}: {name}" if len(panels) > 1 else title, fontsize=7)
        ax.set_xticks([])
        ax.set_yticks([])
    fig.subplots_adjust(left=0.02, right=0.98, top=0.92, bottom=0.16, wspace=0.05)
    captions = [  # [panel][frame]: games one after another
        [
            f"game {g + 1}/{games}, " + caption(t + 1, data["commands"][t][g], data["counts"][t][g])
            for g in range(games)
            for t in range(T)
        ]
        for _, data in panels
    ]

    def draw(i: int) -> list:
        game, t = divmod(i, T)
        for k, (_, data) in enumerate(panels):
            images[k].set_data(data["frames"][t, game])
            texts[k].set_text(captions[k][i])
        return images + texts

    FuncAnimation(fig, draw, frames=T * games, blit=False).save(path, writer=PillowWriter(fps=fps))
    plt.close(fig)
    return captions[0]
