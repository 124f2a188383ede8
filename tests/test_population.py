"""Seeds trained together (`experiment.seeds`) and bf16 (`algo.precision`): each seed's numbers as if alone."""

from pathlib import Path

import pytest
import torch

from lf_torchrl.algorithms import stacking
from lf_torchrl.algorithms.maddpg_loss import MADDPGLoss
from lf_torchrl.algorithms.networks import Actors, Critics, JointLayout, Policy
from lf_torchrl.env.leader_follower import LeaderFollowerEnv
from lf_torchrl.training import checkpoint
from lf_torchrl.training.build import build
from lf_torchrl.training.loop import run
from runs import metric_rows, tiny_cfg

# Float reordering only: a seed's matmuls are the same products summed in another blocking inside a
# larger batched call; after 6 updates with Adam (lr 1e-2) parameters agree to ~1e-6.
ATOL = 1e-5
NUMERIC = ("loss_critic", "loss_actor", "q_mean")


def _close_rows(a: list[dict], b: list[dict]) -> None:
    assert len(a) == len(b)
    for ra, rb in zip(a, b, strict=True):
        assert ra.keys() == rb.keys()
        for key in ra:
            if key in NUMERIC and ra[key]:
                assert float(ra[key]) == pytest.approx(float(rb[key]), rel=1e-4, abs=1e-5), key
            else:
                assert ra[key] == rb[key], key


def test_seeds_trained_together_equal_seeds_trained_alone(tmp_path: Path) -> None:
    together = run(tiny_cfg("experiment.seeds=3", "seed=4"), tmp_path / "pop" / "case1_maddpg_seed4")
    assert [s["seed"] for s in together] == [4, 5, 6]
    for seed, summary in zip((4, 5, 6), together, strict=True):
        alone = run(tiny_cfg(f"seed={seed}"), tmp_path / "alone" / f"seed{seed}")
        pop_dir = tmp_path / "pop" / f"case1_maddpg_seed{seed}"  # siblings named like separate runs
        assert summary["updates"] == alone["updates"] and summary["trained_with_seeds"] == [4, 5, 6]
        assert summary["final_eval"]["captures"] == alone["final_eval"]["captures"]
        _close_rows(metric_rows(pop_dir), metric_rows(tmp_path / "alone" / f"seed{seed}"))
        a = checkpoint.load(pop_dir / "checkpoint.pt")
        b = checkpoint.load(tmp_path / "alone" / f"seed{seed}" / "checkpoint.pt")
        assert a["config"] == b["config"]  # seed s, experiment.seeds 1: exactly a run of seed s alone
        la, lb = a["algorithm"]["loss"], b["algorithm"]["loss"]
        for key in lb:
            assert la[key].shape == lb[key].shape
            assert torch.allclose(la[key], lb[key], atol=ATOL), key
        # A seed's buffer holds its own games' transitions and nothing else. The actions' last digits differ,
        # and the game amplifies them: on an AVX2 EPYC one velocity column drifted 1.8e-4 apart over 15 steps
        # of one game (a 2-core Xeon with AVX-512 stayed under 1e-4); another seed's rows differ by ~8 (median row max).
        n = b["buffer"]["_storage"]["_len"]  # rows written (the storage is allocated whole, uninitialised)
        assert a["buffer"]["_storage"]["_len"] == n == 800
        rows_a, rows_b = (x["buffer"]["_storage"]["_storage"][:n] for x in (a, b))  # packed transitions
        assert rows_a.shape == rows_b.shape and torch.allclose(rows_a, rows_b, rtol=1e-4, atol=1e-3)


def test_one_seeds_loss_never_moves_another_seeds_weights() -> None:
    cfg = tiny_cfg("experiment.seeds=2")
    parts = build(cfg)
    with torch.no_grad():
        td = parts.env.rollout(3, parts.algorithm.policy, break_when_any_done=False)  # [2 * 4 games, 3]
    batch = td.select(*parts.transitions.keys).reshape(2, -1)  # [seeds, transitions]
    loss = parts.algorithm.loss
    out = loss(batch)
    A = loss.layout.n_agents
    params = loss.critic_parameters() + loss.actor_parameters()
    seed0 = out["critic_loss_per_agent"][:A].sum() + out["actor_loss_per_agent"][:A].sum()
    for g in torch.autograd.grad(seed0, params):
        assert g[:A].abs().sum() > 0 and torch.all(g[A:] == 0)


def test_blocks_of_a_multi_seed_env_play_each_seeds_games() -> None:
    both = LeaderFollowerEnv(num_envs=3, seed=[7, 9], curriculum=5, env={"capture": {"respawn": True}})
    alone = [LeaderFollowerEnv(num_envs=3, seed=s, curriculum=5, env={"capture": {"respawn": True}}) for s in (7, 9)]
    assert both.batch_size == torch.Size([6])
    td, tds = both.reset(), [env.reset() for env in alone]
    for _ in range(100):  # two episodes: the second starts past each block's curriculum of 5 episodes
        action = both.rand_action(td)
        _, td = both.step_and_maybe_reset(action)
        for g, env in enumerate(alone):
            _, tds[g] = env.step_and_maybe_reset(action[3 * g : 3 * g + 3].select(*env.action_keys).clone())
            assert torch.equal(both.positions[3 * g : 3 * g + 3], env.positions)
    assert both._started == [9, 9] and both.episodes_started == 18  # three resets of three games a block


def test_game_state_of_a_block_restores_a_one_block_env() -> None:
    both = LeaderFollowerEnv(num_envs=2, seed=[1, 2])
    both.rollout(7, both.rand_action)
    one = LeaderFollowerEnv(num_envs=2, seed=0)
    one.load_game_state(both.game_state(1))
    assert torch.equal(one.positions, both.positions[2:])
    with pytest.raises(ValueError, match="this env has 1 of"):
        one.load_game_state([both.game_state(0), both.game_state(1)])


def test_the_first_reset_after_a_loaded_game_state_continues_it() -> None:
    """What resume relies on: a collector built after load_game_state starts (with a reset) from those games."""
    env = LeaderFollowerEnv(num_envs=2, seed=1)
    env.rollout(7, env.rand_action)
    saved, obs = env.game_state(), env.observe()
    other = LeaderFollowerEnv(num_envs=2, seed=5)
    other.load_game_state(saved)
    first = other.reset()
    for key in obs.keys(True, True):
        assert torch.equal(first.get(key), obs.get(key)), key
    assert torch.equal(other.positions, env.positions)
    other.reset()  # the next one starts new games
    assert not torch.equal(other.positions, env.positions)


def test_seed_slices_round_trip() -> None:
    state = {"w": torch.arange(12.0).view(6, 2), "b": torch.arange(6.0).view(6, 1, 1)}
    parts = [stacking.seed_slice(state, m, 3) for m in range(3)]
    assert parts[1]["w"].tolist() == [[4.0, 5.0], [6.0, 7.0]]
    back = stacking.stack_seeds(parts)
    assert all(torch.equal(back[k], state[k]) for k in state)


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("experiment.seeds=0", r"experiment\.seeds=0 is not allowed: an integer >= 1"),
        ("algo.precision=fp16", r"algo\.precision='fp16' is not allowed: one of \('fp32', 'bf16'\)"),
    ],
)
def test_bad_seeds_or_precision_is_refused_naming_the_key(tmp_path: Path, override: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        run(tiny_cfg(override), tmp_path / "x_seed0")
    assert not list(tmp_path.rglob("config.yaml"))  # before any work


def test_a_population_that_cannot_fit_is_refused_before_any_work(tmp_path: Path) -> None:
    with pytest.raises(MemoryError, match=r"experiment\.seeds=2: the replay buffers need .* GiB a seed"):
        run(tiny_cfg("experiment.seeds=2", "algo.buffer_size=1000000000000"), tmp_path / "x_seed0")
    assert not list(tmp_path.iterdir())  # no run dir made, not even an empty one


def test_a_resumed_population_is_bit_identical(tmp_path: Path) -> None:
    straight = run(tiny_cfg("experiment.seeds=2"), tmp_path / "straight" / "r_seed0")
    assert run(tiny_cfg("experiment.seeds=2", "experiment.stop_after_batches=3"), tmp_path / "cut" / "r_seed0") == [
        None,
        None,
    ]
    resumed = run(tiny_cfg("experiment.seeds=2", "resume=auto"), tmp_path / "cut" / "r_seed0")
    assert [s["updates"] for s in resumed] == [s["updates"] for s in straight]
    for seed in (0, 1):
        a = checkpoint.load(tmp_path / "straight" / f"r_seed{seed}" / "checkpoint.pt")["algorithm"]["loss"]
        b = checkpoint.load(tmp_path / "cut" / f"r_seed{seed}" / "checkpoint.pt")["algorithm"]["loss"]
        assert all(torch.equal(a[k], b[k]) for k in a)
    # A finished seed is skipped, an unfinished one trained: seed 1 alone resumes from its checkpoint.
    again = run(tiny_cfg("experiment.seeds=2", "resume=auto"), tmp_path / "cut" / "r_seed0")
    assert again == resumed


def test_bf16_losses_and_gradients_are_close_to_fp32() -> None:
    """bf16 keeps 8 bits of mantissa (relative rounding ~4e-3 a value): over three layers of 64 the
    losses agree to ~2% and each gradient tensor points the same way (cosine > 0.99)."""
    torch.manual_seed(0)
    env = LeaderFollowerEnv(reward="case2", num_envs=256, seed=0)
    layout = JointLayout.of(env)
    actors, critics = Actors(layout, (64, 64), False), Critics(layout, (64, 64), True, False)
    with torch.no_grad():
        td = env.rollout(4, Policy(actors, True, 0.1, 1.0), break_when_any_done=False).reshape(-1)
    out, grads = {}, {}
    for precision in ("fp32", "bf16"):
        loss = MADDPGLoss(actors, critics, precision=precision)
        params = loss.critic_parameters() + loss.actor_parameters()
        torch.manual_seed(1)  # the same Gumbel draws
        res = loss(td)
        out[precision] = res
        grads[precision] = torch.autograd.grad(res["loss_critic"] + res["loss_actor"], params)
    for key in ("critic_loss_per_agent", "actor_loss_per_agent"):
        assert torch.allclose(out["bf16"][key].detach(), out["fp32"][key].detach(), rtol=0.02, atol=1e-3), key
    for g16, g32 in zip(grads["bf16"], grads["fp32"], strict=True):
        assert g16.dtype == torch.float32  # master weights and their gradients stay fp32
        assert torch.nn.functional.cosine_similarity(g16.flatten(), g32.flatten(), 0) > 0.99


def test_resume_auto_across_readings_in_one_sweep(tmp_path: Path) -> None:
    """Two readings of one sweep dir: each finishes into its own folder, and the rerun skips both."""
    import subprocess
    import sys

    from runs import TINY

    sweep = tmp_path / "sweep"
    args = [
        "-m",
        *TINY,
        "experiment.episodes=8",
        "reading=paper,narrow_view",
        "resume=auto",
        f"hydra.sweep.dir={sweep}",
    ]
    cmd = [sys.executable, "-m", "lf_torchrl.cli", "train", *args]
    first = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert first.returncode == 0, first.stderr[-2000:]
    # Not a terminal: plain progress lines, no bar redrawn with carriage returns.
    assert "[lf-train] narrow_view/case1_maddpg_seed0" not in first.stderr  # the run dir's own name
    assert "[lf-train] case1_maddpg_seed0: episode 8/8" in first.stderr and "\r" not in first.stderr
    assert sorted(str(p.parent.relative_to(sweep)) for p in sweep.rglob("summary.json")) == [
        "case1_maddpg_seed0",
        "narrow_view/case1_maddpg_seed0",
    ]
    assert "view_radius: 0.25" in (sweep / "narrow_view" / "case1_maddpg_seed0" / "config.yaml").read_text()
    again = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0 and again.stderr.count("is finished; skipping") == 2
