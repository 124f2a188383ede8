"""Evaluation counts against cases with a known answer, and lf-evaluate on a trained run."""

import json
from pathlib import Path

import pytest
import torch
from tensordict.nn import TensorDictModuleBase

from lf_torchrl.env.leader_follower import LeaderFollowerEnv
from lf_torchrl.evaluation.captures import capture_stats
from lf_torchrl.evaluation.evaluate import evaluate_run, finished_runs, main
from scenes import STILL, zero_actions


class StandStill(TensorDictModuleBase):
    """A scripted policy: no force, command "free"."""

    def __init__(self, env: LeaderFollowerEnv) -> None:
        super().__init__()
        self.env, self.in_keys, self.out_keys = env, [], list(env.action_keys)

    def forward(self, td):
        return td.update(zero_actions(self.env))


def test_everyone_on_the_prey_captures_every_step() -> None:
    """All bodies start within 1e-3 of the centre, nothing moves: 4 captures a step, 200 an episode."""
    env = LeaderFollowerEnv({**STILL, "init_range": 1e-3, "max_steps": 50}, curriculum=0, num_envs=3, seed=0)
    stats = capture_stats(StandStill(env), env, seed=1, episodes=2, record=2)
    assert stats["episodes"] == 6 and stats["steps"] == 300
    assert stats["captures"] == 6 * 200 and stats["captures_per_episode"] == 200.0
    assert stats["leader_captures_per_episode"] == 50.0 and stats["follower_captures_per_episode"] == 150.0
    assert stats["each_follower_captures_per_episode"] == [50.0, 50.0, 50.0]
    assert stats["leader_share"] == pytest.approx(0.25) and stats["follower_sees_prey"] == pytest.approx(1.0)
    assert stats["captures_per_episode_std"] == 0.0
    paths = stats["trajectories"]
    assert len(paths) == 2 and len(paths[0]["prey"]) == 50 and len(paths[0]["followers"][0]) == 3


def test_sight_and_touch_are_counted_apart() -> None:
    """With view_radius 0 followers never see the prey, even while they sit on it and catch it every step."""
    cfg = {**STILL, "init_range": 1e-3, "view_radius": 0.0}
    env = LeaderFollowerEnv(cfg, curriculum=0, num_envs=2, seed=0)
    stats = capture_stats(StandStill(env), env, seed=1)
    assert stats["follower_sees_prey"] == 0.0 and stats["captures_per_episode"] == 200.0


def test_lf_evaluate_writes_eval_json_with_baselines(trained_run: Path) -> None:
    main([f"run={trained_run}", "episodes=40"])
    result = json.loads((trained_run / "eval.json").read_text())
    for section in ("trained", "random", "untrained"):
        assert result[section]["episodes"] == 40 and result[section]["steps"] == 2000
    assert result["trained_episodes"] == 16 and len(result["trained"]["trajectories"]) == 4
    again = evaluate_run(trained_run, episodes=40)
    assert again["trained"] == result["trained"]  # a fixed evaluation seed: the same numbers
    before = torch.get_num_threads()
    try:  # threads=1 (beside a training) runs on one thread and counts the same
        main([f"run={trained_run}", "episodes=40", "threads=1"])
        assert torch.get_num_threads() == 1
        assert json.loads((trained_run / "eval.json").read_text())["trained"] == result["trained"]
    finally:
        torch.set_num_threads(before)


def test_lf_evaluate_refuses_bad_arguments(tmp_path: Path, capsys) -> None:
    for argv, message in (
        (["runs=x"], "Could not override 'runs' (Key 'runs' not in 'EvaluateArgs')"),  # lf-train's grammar
        (["run=x", "episodes=abc"], "Value 'abc' of type 'str' could not be converted to Integer"),
        (["run"], "Error parsing override 'run'"),
        (["episodes=40"], "usage: lf-evaluate"),
        ([f"sweep={tmp_path}"], "no finished run"),
        ([f"run={tmp_path}"], "checkpoint.pt: no checkpoint there"),
        (["run=x", "threads=-1"], "threads=-1 is not allowed"),
    ):
        with pytest.raises(SystemExit) as exit_:
            main(argv)
        err = capsys.readouterr().err.strip()
        assert exit_.value.code == 2 and err.startswith("lf-evaluate: error: ") and message in err
        assert "\n" not in err and "Traceback" not in err


def test_a_sweep_evaluates_finished_runs_and_names_the_rest(tmp_path: Path, capsys) -> None:
    for name, files in {"done": ("summary.json", "checkpoint.pt"), "running": ("checkpoint.pt",)}.items():
        (tmp_path / name).mkdir()
        for f in files:
            (tmp_path / name / f).write_text("{}")
    (tmp_path / "cloned").mkdir()  # a fresh clone: results committed, weights not
    for f in ("summary.json", "eval.json"):
        (tmp_path / "cloned" / f).write_text("{}")
    assert finished_runs(tmp_path, "lf-evaluate") == [tmp_path / "done"]
    err = capsys.readouterr().err
    assert f"{tmp_path / 'running'}: unfinished" in err and f"{tmp_path / 'cloned'}: no checkpoint.pt" in err
    assert (tmp_path / "cloned" / "eval.json").read_text() == "{}"


def test_random_baseline_is_reproducible(trained_run: Path) -> None:
    torch.manual_seed(123)
    a = evaluate_run(trained_run, episodes=20)["random"]
    torch.manual_seed(456)  # whatever the global generator holds, the baseline is drawn from the eval seed
    assert evaluate_run(trained_run, episodes=20)["random"] == a


def test_video_of_greedy_episodes(trained_run: Path) -> None:
    from PIL import Image

    from lf_torchrl.env.leader_follower import COMMANDS
    from lf_torchrl.evaluation.evaluate import load_trained
    from lf_torchrl.evaluation.video import write_gif

    main([f"run={trained_run}", "video=2", "beside_random=1"])
    with Image.open(trained_run / "episodes.gif") as gif:
        assert gif.n_frames == 2 * 50  # two games of 50 steps, one after the other
        assert gif.size[0] > 1.5 * gif.size[1]  # trained and random side by side
    cfg, _, team = load_trained(trained_run)
    env = LeaderFollowerEnv(cfg.env, cfg.reward, 0, num_envs=1, seed=3)
    captions = write_gif(trained_run / "one.gif", team.policy, env, 3, "case1")
    assert len(captions) == 50 and captions[0].startswith("game 1/1, step  1  leader says ")
    assert all(any(f'"{c}"' in text for c in COMMANDS) for text in captions)  # the command in words
    assert captions[-1].split("captures: ")[1].startswith("leader ")
    assert (trained_run / "one.gif").stat().st_size < 1_000_000


def test_counterfactual_video_plays_the_same_games_told_free_and_shuffled(trained_run: Path) -> None:
    from PIL import Image

    from lf_torchrl.evaluation.evaluate import load_trained
    from lf_torchrl.evaluation.video import write_gif

    main([f"run={trained_run}", "video=1", "counterfactual=1"])
    with Image.open(trained_run / "counterfactual.gif") as gif:
        assert gif.n_frames == 50 and gif.size[0] > 2.5 * gif.size[1]  # as sent, told free, shuffled
    cfg, _, team = load_trained(trained_run)
    env = LeaderFollowerEnv(cfg.env, cfg.reward, 0, num_envs=8, seed=3)
    captions = write_gif(trained_run / "cf.gif", team.policy, env, 3, "case1", counterfactual=True, games=1)
    assert len(captions) == 50 and captions[0].startswith("game 1/1, step  1")


def test_per_seed_videos_are_each_seeds_own_games(trained_run: Path) -> None:
    """The in-training video of each seed of a two-seed env: its first games, one after another, frame
    for frame those of the same games played alone."""
    from lf_torchrl.evaluation.evaluate import load_trained
    from lf_torchrl.evaluation.video import per_seed_videos, play

    cfg, _, team = load_trained(trained_run)
    two = LeaderFollowerEnv(cfg.env, cfg.reward, 0, num_envs=3, seed=[5, 5])
    clips = per_seed_videos(team.policy, two, seed=7, games=2, size=64)
    alone = LeaderFollowerEnv(cfg.env, cfg.reward, 0, num_envs=3, seed=5)
    frames = torch.from_numpy(play(team.policy, alone, 7, 64, drawn=[0, 1])["frames"])  # [T, 2, H, W, 3]
    expected = frames.permute(1, 0, 4, 2, 3).reshape(1, 2 * 50, 3, 64, 64)
    assert len(clips) == 2 and clips[0].dtype == torch.uint8
    assert torch.equal(clips[0], expected) and torch.equal(clips[1], expected)
