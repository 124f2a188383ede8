"""The algorithm contract, over every registered algorithm: a new one is tested the moment it registers.

Each: builds over the game; a seed's state round-trips; a 2-seed population trains what two single runs train; a
run stopped and resumed is bit-identical; its team ships as a policy file that plays as the run does; a bad value
of its config is refused before any work, naming the key."""

import pytest
import torch

from lf_torchrl.algorithms import ALGORITHMS
from lf_torchrl.env.leader_follower import LeaderFollowerEnv
from lf_torchrl.evaluation import evaluate
from lf_torchrl.evaluation.captures import capture_stats
from lf_torchrl.evaluation.policies import load_trained
from lf_torchrl.training import checkpoint
from lf_torchrl.training.build import build
from lf_torchrl.training.loop import run
from runs import assert_reordered, metric_rows, tiny_cfg

NAMES = sorted(ALGORITHMS)


def cfg_of(name: str, *overrides: str):
    return tiny_cfg(f"algo={name}", *overrides)


def tensors(state: dict) -> dict[str, torch.Tensor]:
    """Every tensor of a nested state, by its path."""
    out = {}
    for k, v in state.items():
        if isinstance(v, torch.Tensor):
            out[k] = v
        elif isinstance(v, dict):
            out.update({f"{k}.{kk}": vv for kk, vv in tensors(v).items()})
    return out


def test_the_registry_holds_every_algorithm_module() -> None:
    assert {"maddpg", "iddpg", "mappo", "ippo", "masac", "isac"} <= set(ALGORITHMS)
    for name, cls in ALGORITHMS.items():
        assert cls.name == name and isinstance(cls.off_policy, bool) and cls.numerics >= 1
        assert cls.learns is not None and cls.learns.over_random > 1  # its own "it learns" budget (slow)


@pytest.mark.parametrize("name", NAMES)
def test_it_builds_and_a_seeds_state_round_trips(name: str) -> None:
    parts = build(cfg_of(name, "experiment.seeds=2"))
    algo = parts.algorithm
    assert len(algo.generators) == 2 and (len(parts.buffers) == 2) == algo.off_policy
    states = [algo.state(0), algo.state(1)]
    other = build(cfg_of(name, "experiment.seeds=2", "seed=5")).algorithm  # other weights, then loaded
    other.load_states(states)
    for m in (0, 1):
        a, b = tensors(states[m]), tensors(other.state(m))
        assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    assert not all(torch.equal(tensors(states[0])[k], tensors(states[1])[k]) for k in tensors(states[0]))


@pytest.mark.parametrize("name", NAMES)
def test_a_population_trains_what_its_seeds_train_alone(name: str, tmp_path) -> None:
    run(cfg_of(name, "experiment.seeds=2"), tmp_path / "pop" / "r_seed0")
    for seed in (0, 1):
        run(cfg_of(name, f"seed={seed}"), tmp_path / f"alone{seed}")
        together = checkpoint.load(tmp_path / "pop" / f"r_seed{seed}" / checkpoint.CHECKPOINT)
        alone = checkpoint.load(tmp_path / f"alone{seed}" / checkpoint.CHECKPOINT)
        lr = max(v for k, v in together["config"]["algo"].items() if k.startswith("lr") and isinstance(v, float))
        weights = ALGORITHMS[name].actor_weights
        assert_reordered(weights(alone["algorithm"]), weights(together["algorithm"]), lr)
        assert len(metric_rows(tmp_path / f"alone{seed}")) == len(metric_rows(tmp_path / "pop" / f"r_seed{seed}"))


@pytest.mark.parametrize("name", NAMES)
def test_a_stopped_run_resumes_bit_identical(name: str, tmp_path) -> None:
    run(cfg_of(name, "experiment.save_buffer=true"), tmp_path / "straight")
    run(cfg_of(name, "experiment.save_buffer=true", "experiment.stop_after_batches=4"), tmp_path / "cut")
    run(cfg_of(name, "experiment.save_buffer=true", "resume=auto"), tmp_path / "cut")
    a = tensors(checkpoint.load(tmp_path / "straight" / checkpoint.CHECKPOINT))
    b = tensors(checkpoint.load(tmp_path / "cut" / checkpoint.CHECKPOINT))
    learned = [k for k in a if not k.startswith(("rng", "env", "buffer"))]
    assert learned and all(torch.equal(a[k], b[k]) for k in learned)
    assert metric_rows(tmp_path / "straight") == metric_rows(tmp_path / "cut")


@pytest.mark.parametrize("name", NAMES)
def test_its_team_ships_as_a_policy_file_and_plays_as_the_run(name: str, tmp_path) -> None:
    run(cfg_of(name), tmp_path / "run")
    evaluate.main([f"run={tmp_path / 'run'}", f"export={tmp_path / 'team.pt'}"])
    stats = []
    for source in (tmp_path / "run", tmp_path / "team.pt"):
        cfg, _, trained = load_trained(source, "test")
        stats.append(capture_stats(trained.policy, LeaderFollowerEnv(cfg.env, cfg.reward, 0, num_envs=8, seed=3), 3))
    assert stats[0] == stats[1]


@pytest.mark.parametrize("name", NAMES)
def test_a_bad_value_is_refused_naming_the_key(name: str, tmp_path) -> None:
    with pytest.raises(ValueError, match=r"algo\.precision='fp16'"):
        run(cfg_of(name, "algo.precision=fp16"), tmp_path / "bad")
    assert not (tmp_path / "bad" / "metrics.csv").exists()


def _one_batch(parts):
    """A batch an update takes: off-policy, a sample [S, batch] of the buffers the collected games filled; on-policy,
    the batch just collected [S * games, steps]. With the seed-1 part of its rewards (`seed_rows`)."""
    from torchrl.collectors import Collector

    from lf_torchrl.training.replay import extend, sample_updates

    cfg, S = parts.algorithm.cfg, len(parts.seeds)
    frames = parts.env.batch_size[0] * 25
    need = cfg.learning_starts if parts.algorithm.off_policy else frames
    batches = -(-need // (frames // S))
    collector = Collector(
        parts.env,
        parts.algorithm.policy,
        frames_per_batch=frames,
        total_frames=frames * batches,
        track_traj_ids=False,
        auto_register_policy_transforms=False,
    )
    collected = list(collector)
    collector.shutdown()
    if not parts.algorithm.off_policy:
        games = collected[-1].shape[0] // S
        return collected[-1], (slice(games, 2 * games),)
    for batch in collected:
        extend(parts.buffers, parts.transitions, batch)
    return sample_updates(parts.buffers, parts.transitions, 1, cfg.batch_size, parts.draws)[0], (1,)


@pytest.mark.parametrize("name", NAMES)
def test_one_update_changes_only_its_own_seeds_weights(name: str) -> None:
    """Two updates from one state: the same batch, and one whose seed-1 rewards are moved. Seed 0 ends bit for bit
    where it did; seed 1 does not; and the update moved seed 0 at all."""
    parts = build(cfg_of(name, "experiment.seeds=2"))
    algo = parts.algorithm
    batch, seed1 = _one_batch(parts)
    start, gens = [algo.state(m) for m in (0, 1)], [g.get_state() for g in algo.generators]
    after = []
    for bump in (0.0, 1.0):
        algo.load_states(start)
        for g, s in zip(algo.generators, gens, strict=True):
            g.set_state(s)
        data = batch.clone()
        for group in ("leader", "followers"):
            data["next", group, "reward"][seed1] += bump
        algo.update(data)
        after.append([tensors(algo.state(m)) for m in (0, 1)])
    same, bumped = after
    learned = [k for k in tensors(start[0]) if not k.startswith(tuple(o for o in algo.optimizers))]
    assert any(not torch.equal(tensors(start[0])[k], same[0][k]) for k in learned)
    assert all(torch.equal(same[0][k], bumped[0][k]) for k in same[0])
    assert any(not torch.equal(same[1][k], bumped[1][k]) for k in learned)


@pytest.mark.parametrize("name", NAMES)
def test_it_models_its_updates_cost_for_lf_bench(name: str) -> None:
    cfg = cfg_of(name)
    env = LeaderFollowerEnv(cfg.env, cfg.reward, 0, num_envs=1)
    cost = ALGORITHMS[name].update_cost(cfg.algo, env, 64)
    assert cost["flops"] > 0
    one, three = cost["shapes"](1), cost["shapes"](3)
    assert len(one) == len(three) and all(
        b3 == 3 * b1 and s1 == s3 for (b1, *s1), (b3, *s3) in zip(one, three, strict=True)
    )
    twice = ALGORITHMS[name].update_cost(cfg.algo, env, 128)["flops"]
    assert 1.5 * cost["flops"] < twice <= 2 * cost["flops"]  # linear in the rows, up to row-free terms


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_it_learns(name: str, tmp_path) -> None:
    """On its own small budget (`Algorithm.learns`), one seed of case 1 plays greedily at least the stated multiple
    of the random predators' captures. Minutes an algorithm: `pytest -m slow`."""
    check = ALGORITHMS[name].learns
    assert check is not None, f"algo={name} states no learning check (Algorithm.learns)"
    from hydra import compose, initialize_config_dir

    from lf_torchrl.config import CONF_DIR, register_configs

    register_configs()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose(config_name="config", overrides=[f"algo={name}", "reward=case1", "logger=none", *check.overrides])
    run(cfg, tmp_path / "run")
    result = evaluate.evaluate_run(tmp_path / "run", episodes=200)
    trained, random = result["trained"]["captures"], result["random"]["captures"]
    print(f"{name}: {trained} captures against random's {random} ({trained / random:.1f}x)")
    assert trained >= check.over_random * random


@pytest.mark.parametrize("name", NAMES)
def test_a_config_it_cannot_serve_is_refused_at_start_naming_the_key(name: str, tmp_path, monkeypatch) -> None:
    cls = ALGORITHMS[name]
    flipped = str(not cls.centralised).lower()
    with pytest.raises(ValueError, match=rf"algo\.centralised={not cls.centralised} contradicts algo\.name={name}"):
        run(cfg_of(name, f"algo.centralised={flipped}"), tmp_path / "flipped")
    monkeypatch.setattr(cls, "commands", False)  # an algorithm that cannot send the command: COM refused, non-COM not
    with pytest.raises(ValueError, match=rf"algo={name} cannot send the leader's command"):
        run(cfg_of(name, "reward=case2"), tmp_path / "com")
    cls.check(cfg_of(name, "reward=noncom").algo, commands=False)
    assert not (tmp_path / "flipped").exists() and not (tmp_path / "com").exists()


@pytest.mark.parametrize("name", NAMES)
def test_its_channel_curves_move_no_digit(name: str, tmp_path) -> None:
    """The channel card at each evaluation (experiment.channel_curves) reads the evaluation's games and draws from
    no generator of the run: the same weights and metrics with and without, and card_* columns on the eval rows."""
    run(cfg_of(name, "reward=case2"), tmp_path / "plain")
    run(cfg_of(name, "reward=case2", "experiment.channel_curves=true"), tmp_path / "curves")
    a = tensors(checkpoint.load(tmp_path / "plain" / checkpoint.CHECKPOINT))
    b = tensors(checkpoint.load(tmp_path / "curves" / checkpoint.CHECKPOINT))
    assert a.keys() == b.keys()
    # every tensor but the replay storage's (its rows past the filled ones are uninitialised memory): the
    # weights, optimizers, temperatures, generators' states and the game's state
    assert [k for k in a if not k.startswith("buffer") and not torch.equal(a[k], b[k])] == []
    plain, curves = metric_rows(tmp_path / "plain"), metric_rows(tmp_path / "curves")
    assert plain == [{k: v for k, v in row.items() if not k.startswith("card_")} for row in curves]
    evaluated = [row for row in curves if row["eval_captures_per_episode"]]
    assert evaluated and all(float(row["card_signalling_bearing"]) >= 0 for row in evaluated)
    stochastic = ALGORITHMS[name].__name__ not in ("MADDPG", "IDDPG")
    assert all(bool(row.get("card_influence_kl")) == stochastic for row in evaluated)
