"""lf-train end to end through hydra.compose: every setting, resume equivalence, determinism, bad input."""

import itertools
import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir

from lf_torchrl.config import CONF_DIR
from lf_torchrl.training import checkpoint
from lf_torchrl.training.loop import run
from runs import TINY, metric_rows, tiny_cfg


@pytest.mark.parametrize("reward", ["case1", "case2", "case3", "noncom"])
@pytest.mark.parametrize("algo", ["maddpg", "iddpg"])
def test_every_setting_trains_end_to_end(tmp_path: Path, reward: str, algo: str) -> None:
    summary = run(tiny_cfg(f"reward={reward}", f"algo={algo}"), tmp_path)
    assert summary["episodes"] == 16 and summary["frames"] == 800 and summary["updates"] == 6
    for name in ("config.yaml", "metrics.csv", "summary.json", "checkpoint.pt"):
        assert (tmp_path / name).is_file(), name
    rows = metric_rows(tmp_path)
    assert len(rows) == 8 and rows[-1]["loss_critic"] != "" and "eval_captures_per_episode" in rows[-1]
    assert "reward" in (tmp_path / "config.yaml").read_text()


def test_resume_ends_with_the_same_parameters(tmp_path: Path) -> None:
    straight = tmp_path / "straight"
    run(tiny_cfg(), straight)
    stopped = tmp_path / "stopped"
    assert run(tiny_cfg("experiment.stop_after_batches=3"), stopped) is None  # "preempted" after batch 3
    assert not (stopped / "summary.json").exists()
    assert checkpoint.load(stopped / "checkpoint.pt")["progress"]["batches"] == 3
    run(tiny_cfg(f"resume={stopped}"), tmp_path / "ignored")
    a = checkpoint.load(straight / "checkpoint.pt")["algorithm"]["loss"]
    b = checkpoint.load(stopped / "checkpoint.pt")["algorithm"]["loss"]
    assert a.keys() == b.keys()
    for key in a:
        assert torch.equal(a[key], b[key]), key
    assert metric_rows(straight) == metric_rows(stopped)


def test_same_seed_same_metrics_other_seed_other_metrics(tmp_path: Path) -> None:
    run(tiny_cfg("seed=5"), tmp_path / "a")
    run(tiny_cfg("seed=5"), tmp_path / "b")
    run(tiny_cfg("seed=6"), tmp_path / "c")
    assert metric_rows(tmp_path / "a") == metric_rows(tmp_path / "b") != metric_rows(tmp_path / "c")


def test_resume_auto_skips_finished_and_continues_interrupted(tmp_path: Path) -> None:
    done = run(tiny_cfg(), tmp_path / "done")
    assert run(tiny_cfg("resume=auto"), tmp_path / "done") == done
    run(tiny_cfg("experiment.stop_after_batches=2"), tmp_path / "cut")
    summary = run(tiny_cfg("resume=auto"), tmp_path / "cut")
    assert summary["episodes"] == 16 and len(metric_rows(tmp_path / "cut")) == 8


def test_bad_checkpoints_are_refused_naming_the_file(tmp_path: Path) -> None:
    with pytest.raises(checkpoint.CheckpointError, match="no checkpoint there"):
        run(tiny_cfg(f"resume={tmp_path / 'nowhere'}"), tmp_path)
    corrupt = tmp_path / "corrupt"
    corrupt.mkdir()
    (corrupt / "checkpoint.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(checkpoint.CheckpointError, match=r"corrupt/checkpoint\.pt: not a readable checkpoint"):
        run(tiny_cfg(f"resume={corrupt}"), tmp_path)
    run(tiny_cfg("experiment.stop_after_batches=2"), tmp_path / "cut")
    with pytest.raises(checkpoint.CheckpointError, match=r"another env \(env\.n_followers: checkpoint 3 vs run 2\)"):
        run(tiny_cfg("resume=auto", "env.n_followers=2"), tmp_path / "cut")
    with pytest.raises(checkpoint.CheckpointError, match=r"another algo \(algo\.centralised.*algo\.name"):
        run(tiny_cfg("resume=auto", "algo=iddpg"), tmp_path / "cut")
    with pytest.raises(checkpoint.CheckpointError, match="pass resume=auto"):
        run(tiny_cfg(), tmp_path / "cut")


def test_bad_budget_is_refused_naming_the_keys(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"experiment\.num_envs \* experiment\.steps_per_batch"):
        run(tiny_cfg("experiment.episodes=3"), tmp_path)


def _lf_train(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "lf_torchrl.cli", "train", *args]
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=600)


def test_cli_rejects_bad_overrides_with_hydras_message(tmp_path: Path) -> None:
    bad = _lf_train("reward=case9", cwd=tmp_path)
    assert bad.returncode != 0 and "Could not find 'reward/case9'" in bad.stderr
    bad = _lf_train("algo.lr_actor=fast", cwd=tmp_path)
    assert bad.returncode != 0 and "algo.lr_actor" in bad.stderr


def test_two_job_joblib_multirun_and_its_rerun(tmp_path: Path) -> None:
    sweep = tmp_path / "sweep"
    args = ["-m", *TINY, "experiment.episodes=8", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2", "seed=0,1"]
    first = _lf_train(*args, f"hydra.sweep.dir={sweep}", cwd=tmp_path)
    assert first.returncode == 0, first.stderr[-2000:]
    summaries = sorted(sweep.glob("*/summary.json"))
    assert [p.parent.name for p in summaries] == ["case1_maddpg_seed0", "case1_maddpg_seed1"]
    seeds = {json.loads(p.read_text())["seed"] for p in summaries}
    assert seeds == {0, 1}
    again = _lf_train(*args, "resume=auto", f"hydra.sweep.dir={sweep}", cwd=tmp_path)
    assert again.returncode == 0 and again.stderr.count("is finished; skipping") == 2


@pytest.mark.parametrize("mode", ["sweep", "population", "lone"])
def test_a_stopped_run_names_the_command_that_finishes_it(tmp_path: Path, mode: str) -> None:
    """After a SIGTERM: a sweep's own command with resume=auto; a population's own overrides with resume=auto
    in its run dir; `resume=<dir>` for a lone seed (tests/test_launchers.py sends the real signal)."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode
    from omegaconf import OmegaConf

    from lf_torchrl.training.loop import finish_command

    given = ["reward=case1,case2", "seed=range(10)"] if mode == "sweep" else ["reward=case2", "experiment.seeds=3"]
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose(config_name="config", overrides=[] if mode == "sweep" else given, return_hydra_config=True)
    cfg.hydra.mode = RunMode.MULTIRUN if mode == "sweep" else RunMode.RUN
    cfg.hydra.sweep.dir = str(tmp_path)
    sweep_overrides = {"hydra": ["hydra/launcher=joblib", f"hydra.sweep.dir={tmp_path}"], "task": given}
    OmegaConf.save({"hydra": {"overrides": sweep_overrides}}, tmp_path / "multirun.yaml")  # as Hydra's sweeper does
    HydraConfig.instance().set_config(cfg)
    try:
        command = finish_command(tmp_path / "case2_maddpg_seed0", 1 if mode == "lone" else 3)
    finally:
        HydraConfig.instance().cfg = None
    assert (
        command
        == {
            "sweep": f"lf-train -m hydra/launcher=joblib reward=case1,case2 'seed=range(10)' resume=auto "
            f"hydra.sweep.dir={tmp_path}",
            "population": "lf-train reward=case2 experiment.seeds=3 resume=auto "
            f"hydra.run.dir={tmp_path}/case2_maddpg_seed0",
            "lone": f"lf-train resume={tmp_path}/case2_maddpg_seed0",
        }[mode]
    )


def test_logger_backends(tmp_path: Path, monkeypatch) -> None:
    """csv writes TorchRL's per-metric files; an unknown backend or a missing package is named up front."""
    run(tiny_cfg("logger=csv", "experiment.episodes=8"), tmp_path / "csv")
    assert (tmp_path / "csv" / "torchrl_logs" / "scalars" / "train_captures_per_episode.csv").is_file()
    assert not [p for p in (tmp_path / "csv" / "torchrl_logs").rglob("*") if "video" in str(p) and p.is_file()]
    with pytest.raises(ValueError, match=r"logger\.backend='mlflowz' is not allowed"):
        run(tiny_cfg("logger.backend=mlflowz"), tmp_path / "bad")
    with pytest.raises(ValueError, match=r"logger\.video_games=-1 is not allowed"):
        run(tiny_cfg("logger=tensorboard", "logger.video_games=-1"), tmp_path / "bad")
    assert not (tmp_path / "bad" / "config.yaml").exists()  # refused before any work
    monkeypatch.setitem(sys.modules, "moviepy", None)  # as where the extra is not installed
    with pytest.raises(ImportError, match=r"logger=tensorboard needs its package: pip install -e '\.\[tensorboard\]'"):
        run(tiny_cfg("logger=tensorboard"), tmp_path / "bad")


def test_tensorboard_logs_each_seeds_evaluation_video(tmp_path: Path) -> None:
    """Two evaluations of a two-seed population: each seed's event file holds its own two GIFs of 2 games
    (their frames: tests/test_evaluate.py::test_per_seed_videos_are_each_seeds_own_games)."""
    import io

    from PIL import Image
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    run(tiny_cfg("logger=tensorboard", "logger.video_games=2", "experiment.seeds=2"), tmp_path / "r_seed0")
    gifs = []
    for seed in (0, 1):
        events = EventAccumulator(str(tmp_path / f"r_seed{seed}" / "torchrl_logs"), size_guidance={"images": 0})
        events.Reload()
        videos = events.Images("eval/episodes")
        assert [v.step for v in videos] == [8 * 50, 16 * 50]  # at each evaluation, by frames
        with Image.open(io.BytesIO(videos[-1].encoded_image_string)) as gif:  # moviepy merges repeated frames
            assert gif.format == "GIF" and 10 < gif.n_frames <= 2 * 50 and gif.size == (128, 128)
        gifs.append(videos[-1].encoded_image_string)
        assert "eval_captures_per_episode" in events.Tags()["scalars"]
    assert gifs[0] != gifs[1]  # each seed's own team


def test_wandb_offline_logs_each_evaluation_video(tmp_path: Path, monkeypatch) -> None:
    """logger=wandb with WANDB_MODE=offline: no account, no network, from the suite's empty home. The run's
    offline record and one mp4 per in-training evaluation (moviepy) land in the run dir."""
    import wandb

    monkeypatch.setenv("WANDB_MODE", "offline")
    run(tiny_cfg("logger=wandb"), tmp_path / "r")
    wandb.finish()
    (offline,) = (tmp_path / "r" / "wandb").glob("offline-run-*")
    assert next(offline.glob("run-*.wandb")).stat().st_size > 0
    videos = sorted((offline / "files" / "media" / "videos" / "eval").glob("episodes_*.mp4"))
    assert len(videos) == 2 and all(v.stat().st_size > 1000 for v in videos)  # evaluations at episodes 8 and 16
    assert len((tmp_path / "r" / "metrics.csv").read_text().splitlines()) == 1 + 8


def test_resume_without_buffer_refills_before_updating(tmp_path: Path) -> None:
    cut = tmp_path / "cut"
    run(tiny_cfg("experiment.save_buffer=false", "experiment.stop_after_batches=4"), cut)
    updates_at_stop = checkpoint.load(cut / "checkpoint.pt")["progress"]["updates"]
    summary = run(tiny_cfg("experiment.save_buffer=false", "resume=auto"), cut)
    progress = checkpoint.load(cut / "checkpoint.pt")["progress"]
    # The first batch after the resume leaves 100 < 200 transitions in the buffer: its update is skipped,
    # not run on a near-empty buffer; from the second on (200 in) updates resume, one per batch.
    assert updates_at_stop == 2 and progress["skipped_updates"] == 1 and summary["updates"] == 2 + 3


def test_refused_resume_keeps_the_runs_config_and_checks_the_seed(tmp_path: Path) -> None:
    cut = tmp_path / "cut"
    run(tiny_cfg("experiment.stop_after_batches=2"), cut)
    before = (cut / "config.yaml").read_text()
    with pytest.raises(checkpoint.CheckpointError, match=r"another seed \(seed: checkpoint 0 vs run 1\)"):
        run(tiny_cfg("resume=auto", "seed=1"), cut)
    with pytest.raises(checkpoint.CheckpointError, match="another reward"):
        run(tiny_cfg("resume=auto", "reward=case2"), cut)
    assert (cut / "config.yaml").read_text() == before


def test_resume_of_a_finished_run_without_weights_returns_its_summary(tmp_path: Path) -> None:
    done = tmp_path / "done"
    summary = run(tiny_cfg(), done)
    (done / "checkpoint.pt").unlink()  # as in the committed results: no weights
    assert run(tiny_cfg(f"resume={done}"), tmp_path / "other") == summary


def test_evaluation_every_few_episodes_even_below_a_batch(tmp_path: Path) -> None:
    run(tiny_cfg("experiment.eval_every_episodes=3"), tmp_path)  # 2 episodes a batch: evaluate every other batch
    rows = metric_rows(tmp_path)
    evaluated = [int(r["episodes"]) for r in rows if r["eval_captures_per_episode"]]
    assert evaluated == [4, 6, 10, 12, 16]


def test_resume_auto_never_skips_into_another_configs_run(tmp_path: Path) -> None:
    run(tiny_cfg(), tmp_path / "done")
    with pytest.raises(
        checkpoint.CheckpointError, match=r"another env \(env\.view_radius: checkpoint 0\.5 vs run 0\.3\)"
    ):
        run(tiny_cfg("resume=auto", "env.view_radius=0.3"), tmp_path / "done")


def test_threads_follow_the_cores_other_processes_leave_free() -> None:
    """threads: follow (lf_torchrl/runtime/threads.py), from /proc readings of (busy, total, own) ticks on 2 cores."""
    from lf_torchrl.runtime.threads import FreeCores

    readings = iter([(0, 0, 0), (200, 200, 200), (400, 400, 300), (500, 600, 400), (560, 800, 420)])
    cores = FreeCores(cores=2, read=lambda: next(readings))
    assert cores.threads() == 2  # both cores busy, all of it this run's
    assert cores.threads() == 1  # half of the busy time another process's: one core taken
    assert cores.threads() == 2  # the other process is gone
    assert cores.threads() == 2  # a little background (0.2 of a core) takes no core
    real = FreeCores()
    assert 1 <= real.threads() <= real.cores


class _Cap:
    """FreeCores' stand-in: 2 cores, and as many free as `free` says."""

    cores, free = 2, 2

    def threads(self) -> int:
        return self.free


def test_threads_follow_keeps_the_count_that_trains_fastest_and_follows_a_change_of_the_host() -> None:
    """lf_torchrl/runtime/threads.py's Threads on a model host: each batch takes the seconds `cost[n]` at n threads."""
    from lf_torchrl.runtime.threads import Threads

    cap = _Cap()
    chooser = Threads(free=cap, shortest=2, longest=8)
    cost = {1: 1.0, 2: 3.0}  # a host that takes half the cycles away: two threads wait for each other
    counts = [chooser.threads()]  # the first batch: nothing measured yet, every core
    for _ in range(40):
        counts.append(chooser.threads(cost[counts[-1]], kind=50))
    assert counts[:3] == [2, 1, 1]  # each count tried, then the faster kept
    probes = [i for i, n in enumerate(counts) if i > 0 and n == 2]  # single batches at the slower count
    assert [b - a for a, b in itertools.pairwise(probes)] == [4, 8, 8, 8, 8]  # each lost: rarer, up to `longest`
    cost = {1: 1.0, 2: 0.6}  # the host gives the cycles back: two threads are faster now
    for _ in range(16):
        counts.append(chooser.threads(cost[counts[-1]], kind=50))
    assert counts[-16:].index(2) <= 8 and counts[-8:].count(2) >= 6  # seen at the next probe, and kept
    # another kind of batch (before learning starts: no updates) is measured on its own: 0.2 s at two threads, so
    # one thread next (untried at this kind), 0.1 s, so one thread kept
    assert counts[-1] == 2 and chooser.threads(0.2, kind=0) == 1 and chooser.threads(0.1, kind=0) == 1
    cap.free = 1  # another process takes a core: one thread, whatever was measured
    assert {chooser.threads(0.1, kind=0) for _ in range(10)} == {1}
