"""MAPPO and IPPO (lf_torchrl/algorithms/ppo.py): GAE's done handling by hand, what each critic and each
group's loss sees, seeds together as alone, bit-identical resume, refused values, a non-finite stop."""

import json
import math
from pathlib import Path

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type

from lf_torchrl.algorithms import LearningError, ppo
from lf_torchrl.evaluation.evaluate import evaluate_run
from lf_torchrl.evaluation.policies import export
from lf_torchrl.training import checkpoint
from lf_torchrl.training.build import build
from lf_torchrl.training.loop import run
from runs import assert_reordered, metric_rows, tiny_cfg

GAMMA, LMBDA = 0.9, 0.8


def _algorithm(*overrides: str) -> ppo.MAPPO:
    return build(tiny_cfg("algo=mappo", f"algo.gamma={GAMMA}", f"algo.lmbda={LMBDA}", *overrides)).algorithm


def _by_hand(r, v, v_next, done, terminated):
    """GAE backwards in plain Python: delta_t = r_t + g V'_t (1 - term_t) - V_t; A_t = delta_t + g l (1 - done_t) A'."""
    adv, running = [0.0] * len(r), 0.0
    for t in reversed(range(len(r))):
        delta = r[t] + GAMMA * v_next[t] * (1 - terminated[t]) - v[t]
        running = delta + GAMMA * LMBDA * (1 - done[t]) * running
        adv[t] = running
    return adv


def test_a_packed_minibatch_is_the_tensordicts_own_index() -> None:
    """`Frames.gather` (one index_select a dtype) gives each seed's chosen frames, as TensorDict indexing does:
    the same values, shapes, dtypes and strides, from a batch of mixed dtypes and nested keys."""
    M, frames, g = 3, 50, torch.Generator().manual_seed(0)
    data = TensorDict(
        {
            "leader": {"observation": torch.randn(M, frames, 1, 5, generator=g), "command": torch.randn(M, frames, 7)},
            "followers": {"action_log_prob": torch.randn(M, frames, 3, generator=g)},
            "step": torch.randint(100, (M, frames), generator=g),
            "done": torch.rand(M, frames, 1, generator=g) > 0.5,
        },
        [M, frames],
    )
    idx = torch.stack([torch.randperm(frames, generator=g)[:17] for _ in range(M)])
    got = ppo.Frames(data).gather(idx)
    assert got.batch_size == idx.shape
    assert set(got.keys(True, True)) == set(data.keys(True, True))
    for m in range(M):
        for key, value in data.items(True, True):
            want = value[m, idx[m]]
            assert torch.equal(got.get(key)[m], want), key
    reference = data.reshape(-1)[(idx + frames * torch.arange(M).unsqueeze(1)).flatten()].reshape(idx.shape)
    for key, value in reference.items(True, True):
        assert got.get(key).dtype == value.dtype and got.get(key).stride() == value.stride(), key


@pytest.mark.parametrize("end", ["truncated", "terminated"])
def test_gae_with_the_done_handling_matches_a_hand_computation(end: str) -> None:
    """One game, 3 steps; the episode ends after step 2 (a time limit: bootstrap from V of the last observation;
    a termination: no bootstrap), and step 3 starts the next one."""
    algo = _algorithm()
    r = {"leader": [1.0, 2.0, 0.5], "followers": [[0.0, 1.0, 2.0], [3.0, 0.0, 1.0], [1.0, 1.0, 0.0]]}
    v = {"leader": [0.5, 1.5, -1.0], "followers": [[1.0, 0.0, 2.0], [0.5, 0.5, 0.5], [2.0, 1.0, 0.0]]}
    v_next = {"leader": [1.5, 4.0, 0.25], "followers": [[0.5, 0.5, 0.5], [3.0, 2.0, 1.0], [1.0, 0.0, 2.0]]}
    done, terminated = [0, 1, 0], [0, 1 if end == "terminated" else 0, 0]
    lead = lambda x: torch.tensor(x).view(1, 3, 1, 1)  # noqa: E731  [games, steps, agents, 1]
    foll = lambda x: torch.tensor(x).view(1, 3, 3, 1)  # noqa: E731
    flag = lambda x: torch.tensor(x, dtype=torch.bool).view(1, 3, 1)  # noqa: E731
    td = TensorDict(
        {
            "leader": {"state_value": lead(v["leader"])},
            "followers": {"state_value": foll(v["followers"])},
            "next": {
                "leader": {"reward": lead(r["leader"]), "state_value": lead(v_next["leader"])},
                "followers": {"reward": foll(r["followers"]), "state_value": foll(v_next["followers"])},
                "done": flag(done),
                "terminated": flag(terminated),
            },
        },
        [1, 3],
    )
    for g in ppo.GROUPS:  # the algorithm's own DoneTransform and GAE
        algo.done[g](td)
        algo.gae[g](td)
    expected = _by_hand(r["leader"], v["leader"], v_next["leader"], done, terminated)
    assert td["leader", "advantage"].flatten().tolist() == pytest.approx(expected, abs=1e-6)
    for i in range(3):
        column = [row[i] for row in r["followers"]], [row[i] for row in v["followers"]]
        expected = _by_hand(*column, [row[i] for row in v_next["followers"]], done, terminated)
        assert td["followers", "advantage"][0, :, i, 0].tolist() == pytest.approx(expected, abs=1e-6)
    assert td["followers", "value_target"].allclose(td["followers", "advantage"] + td["followers", "state_value"])
    # the step after the end is not reached back into: A_2 is its own delta, A_1 no later term
    assert td["leader", "advantage"][0, 1, 0, 0].item() == pytest.approx(
        r["leader"][1] + (0 if end == "terminated" else GAMMA * v_next["leader"][1]) - v["leader"][1]
    )


@pytest.mark.parametrize(("name", "centralised"), [("mappo", True), ("ippo", False)])
def test_a_mappo_value_sees_every_agent_an_ippo_value_only_its_own(name: str, centralised: bool) -> None:
    algo = _algorithm(f"algo={name}") if name == "mappo" else build(tiny_cfg("algo=ippo")).algorithm
    env = build(tiny_cfg(f"algo={name}")).env
    td = env.reset()[:1].unsqueeze(0)  # [M=1, N=1]
    obs = {g: td.get((g, "observation")).clone().requires_grad_() for g in ppo.GROUPS}
    for g in ppo.GROUPS:
        td.set((g, "observation"), obs[g])
    values = algo.values(td)[0, 0, :, 0]  # [A]
    A = values.shape[0]
    for i in range(A):
        grads = torch.autograd.grad(values[i], [obs["leader"], obs["followers"]], retain_graph=True)
        per_agent = torch.cat([grads[0][0, 0].abs().sum(-1), grads[1][0, 0].abs().sum(-1)])  # [A]: d V_i / d o_j
        for j in range(A):
            if centralised or i == j:
                assert per_agent[j] > 0, (i, j)
            else:
                assert per_agent[j] == 0, (i, j)


@pytest.mark.parametrize(
    "overrides",
    [["algo=mappo"], ["algo=mappo", "algo.share_follower_params=false"], ["algo=ippo"]],
    ids=["mappo_shared", "mappo_own", "ippo"],
)
def test_every_value_is_its_agents_own_mlp_by_hand(overrides: list[str]) -> None:
    """V of agent a of seed m = the ReLU MLP of a's parameter slot of seed m on a's view (the joint observation,
    or its own padded), computed agent by agent with plain matmuls: MAPPO's followers, which share a value
    network and its input, get it from one evaluation."""
    from lf_torchrl.algorithms.networks import agent_slots, joint_obs, padded_obs

    parts = build(tiny_cfg(*overrides, "experiment.seeds=2"))
    algo, layout = parts.algorithm, parts.algorithm.layout
    with torch.no_grad():
        td = parts.env.rollout(3, algo.policy, break_when_any_done=False).reshape(2, -1)  # [M, games * steps]
        got = algo.values(td)  # [M, N, A, 1]
        net, cfg = algo.values.net, algo.cfg
        slots = agent_slots(layout.n_agents, cfg.share_follower_params)
        own = padded_obs(td, layout).unflatten(0, (2, layout.n_agents))  # [M, A, N, max_obs]
        for m in range(2):
            for a, slot in enumerate(slots):
                x = joint_obs(td)[m] if cfg.centralised else own[m, a]
                for i in range(len(net.weights)):
                    w, b = net.weights[i][m * net.n_slots + slot], net.biases[i][m * net.n_slots + slot, 0]
                    x = x @ w + b
                    x = x.relu() if i < len(net.weights) - 1 else x
                assert torch.allclose(got[m, :, a], x, rtol=1e-5, atol=1e-6), (m, a)


def _minibatch(algo: ppo.MAPPO) -> TensorDict:
    """A collected batch's minibatch as the update sees it: [M, frames] with advantages and log-probs."""
    env = build(tiny_cfg("algo=mappo")).env
    with torch.no_grad():
        batch = env.rollout(5, algo.policy, break_when_any_done=False)  # [4 games, 5 steps]
    return algo.advantages(batch)


def test_each_groups_loss_reaches_only_its_own_agents() -> None:
    algo = _algorithm()
    mb = _minibatch(algo)
    slots = torch.tensor(algo.params.net.slots)  # agent -> its parameter slot (followers share one)
    for g, mine in (("leader", slots[:1]), ("followers", slots[1:])):
        algo.params(mb)
        loss = algo.losses[g](mb)["loss_objective"].mean()
        grads = torch.autograd.grad(loss, list(algo.params.net.weights), allow_unused=True)
        for grad in grads:
            touched = grad.flatten(1).abs().sum(1) > 0  # per slot
            assert touched[mine].all() and touched.sum() == len(set(mine.tolist())), g
    # the leader's loss reads its command's log-prob, the followers' does not
    algo.params(mb)
    before = {g: algo.losses[g](mb)["loss_objective"].mean().item() for g in ppo.GROUPS}
    mb.set(("leader", "command_log_prob"), mb.get(("leader", "command_log_prob")) - 0.1)
    algo.params(mb)
    after = {g: algo.losses[g](mb)["loss_objective"].mean().item() for g in ppo.GROUPS}
    assert after["leader"] != before["leader"] and after["followers"] == before["followers"]


def test_the_collecting_policy_writes_its_own_log_probs_and_greedy_plays_the_modes() -> None:
    algo = _algorithm()
    env = build(tiny_cfg("algo=mappo")).env
    td = algo.policy(env.reset())
    assert "params" not in td  # the collector stores actions and log-probs, not the parameters
    algo.params(td)
    for head in algo.heads.values():
        again = ppo.log_probs(head, td)
        for key in again.keys(True, True):
            assert torch.allclose(again.get(key), td.get(key)), key
    assert td["leader", "command"].sum(-1).eq(1).all()  # a one-hot
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        greedy = algo.policy(env.reset())
    algo.params(greedy)
    assert torch.allclose(greedy["followers", "action"], greedy["params", "followers", "action", "loc"].tanh())
    assert greedy["leader", "command"].argmax(-1).equal(greedy["params", "leader", "command", "logits"].argmax(-1))


@pytest.mark.parametrize("name", ["mappo", "ippo"])
def test_seeds_trained_together_equal_seeds_trained_alone(tmp_path: Path, name: str) -> None:
    together = run(tiny_cfg(f"algo={name}", "experiment.seeds=2", "seed=3"), tmp_path / "pop" / "run_seed3")
    alone = run(tiny_cfg(f"algo={name}", "seed=4"), tmp_path / "alone")
    assert together[1]["final_eval"]["captures"] == alone["final_eval"]["captures"]
    rows_a, rows_b = metric_rows(tmp_path / "pop" / "run_seed4"), metric_rows(tmp_path / "alone")
    assert [r["train_captures_per_episode"] for r in rows_a] == [r["train_captures_per_episode"] for r in rows_b]
    for ra, rb in zip(rows_a, rows_b, strict=True):
        assert float(ra["loss_critic"]) == pytest.approx(float(rb["loss_critic"]), rel=1e-4, abs=1e-5)
    a = checkpoint.load(tmp_path / "pop" / "run_seed4" / "checkpoint.pt")["algorithm"]["actor"]
    b = checkpoint.load(tmp_path / "alone" / "checkpoint.pt")["algorithm"]["actor"]
    assert_reordered(a, b, lr=3e-4)


@pytest.mark.parametrize("name", ["mappo", "ippo"])
def test_non_com_trains_a_leader_with_no_command_and_a_population_equals_its_seeds(tmp_path: Path, name: str) -> None:
    """Under non-COM the leader's head is its force alone (no composite distribution, no command)."""
    algo = _algorithm(f"algo={name}", "reward=noncom")
    assert ("leader", "command") not in algo.policy(build(tiny_cfg(f"algo={name}", "reward=noncom")).env.reset())
    together = run(tiny_cfg(f"algo={name}", "reward=noncom", "experiment.seeds=2"), tmp_path / "pop" / "run_seed0")
    alone = run(tiny_cfg(f"algo={name}", "reward=noncom", "seed=1"), tmp_path / "alone")
    assert together[1]["final_eval"]["captures"] == alone["final_eval"]["captures"]
    a = checkpoint.load(tmp_path / "pop" / "run_seed1" / "checkpoint.pt")["algorithm"]["actor"]
    b = checkpoint.load(tmp_path / "alone" / "checkpoint.pt")["algorithm"]["actor"]
    assert_reordered(a, b, lr=3e-4)
    rows = metric_rows(tmp_path / "alone")
    assert all(math.isfinite(float(r["loss_objective_leader"])) for r in rows) and "entropy_command" not in rows[-1]
    greedy = evaluate_run(tmp_path / "alone", episodes=8, record=0)["trained"]
    assert greedy["episodes"] == 8 and 0 <= greedy["leader_share"] <= 1  # its greedy team plays and is scored


def _stops_and_resumes_to(straight: Path, summary: dict, *overrides: str) -> None:
    """A run of `overrides` stopped after 3 batches and resumed ends as `straight` did, bit for bit: its final
    evaluation (`summary`'s), every metrics row and every weight."""
    stopped = straight.parent / "stopped"
    assert run(tiny_cfg(*overrides, "experiment.stop_after_batches=3"), stopped) is None
    assert run(tiny_cfg(*overrides, "resume=auto"), stopped)["final_eval"] == summary["final_eval"]
    assert metric_rows(stopped) == metric_rows(straight)
    a, b = (checkpoint.load(d / "checkpoint.pt")["algorithm"] for d in (stopped, straight))
    for part in ("actor", "values"):
        for key in a[part]:
            assert a[part][key].equal(b[part][key]), (part, key)


def test_resume_is_bit_identical(tmp_path: Path) -> None:
    _stops_and_resumes_to(tmp_path / "straight", run(tiny_cfg("algo=mappo"), tmp_path / "straight"), "algo=mappo")


@pytest.mark.parametrize(
    ("override", "key"),
    [
        ("algo.epochs=0", "algo.epochs=0"),
        ("algo.clip_epsilon=-0.1", "algo.clip_epsilon=-0.1"),
        ("algo.lmbda=1.5", "algo.lmbda=1.5"),
        ("algo.precision=fp16", "algo.precision='fp16'"),
        ("algo.centralised=false", "algo.centralised=False contradicts algo.name=mappo"),
        ("algo.minibatches=1000", "algo.minibatches=1000"),
    ],
)
def test_bad_algo_values_are_refused_naming_the_key(tmp_path: Path, override: str, key: str) -> None:
    with pytest.raises(ValueError, match=key.replace("(", r"\(").replace("[", r"\[")):
        run(tiny_cfg("algo=mappo", override), tmp_path / "run")


@pytest.mark.skipif(ppo.cpp_compiler() is None, reason="torch.compile on a CPU needs a C++ compiler (the next test)")
def test_a_compiled_loss_trains_as_eager_up_to_reordering_on_its_own_footing_and_resumes_bit_for_bit(
    tmp_path: Path,
) -> None:
    """`algo.compile=true` runs `objective` through torch.compile: the same training up to float reordering (the
    weights after every update of the tiny run), recorded as its own footing (eager's does not change), and a
    stopped compiled run resumes to the straight one's numbers, bit for bit."""
    eager = run(tiny_cfg("algo=mappo", "threads=1"), tmp_path / "eager")
    # threads=0, the old name of follow: compiled, it runs at 1 (as auto and follow do)
    compiled = run(tiny_cfg("algo=mappo", "algo.compile=true", "threads=0"), tmp_path / "compiled")
    assert "threads: 1\n" in (tmp_path / "compiled" / "config.yaml").read_text()
    assert eager["provenance"]["compiled"] is False and " compiled " not in eager["provenance"]["footing"]
    assert compiled["provenance"]["compiled"] is True
    assert compiled["provenance"]["footing"].startswith(f"n{ppo.MAPPO.numerics} fp32 compiled ")
    rows_e, rows_c = metric_rows(tmp_path / "eager"), metric_rows(tmp_path / "compiled")
    assert len(rows_e) == len(rows_c) > 0
    for re_, rc in zip(rows_e, rows_c, strict=True):
        assert float(rc["loss_critic"]) == pytest.approx(float(re_["loss_critic"]), rel=1e-4, abs=1e-5)
    a, b = (checkpoint.load(tmp_path / d / "checkpoint.pt")["algorithm"]["actor"] for d in ("compiled", "eager"))
    assert_reordered(a, b, lr=3e-4)
    _stops_and_resumes_to(tmp_path / "compiled", compiled, "algo=mappo", "algo.compile=true", "threads=1")


@pytest.mark.parametrize(
    ("override", "message"),
    [("threads=1", r"algo.compile=true needs a C\+\+ compiler"), ("threads=2", r"algo.compile=true needs threads=1")],
)
def test_compile_without_a_cpp_compiler_or_at_more_threads_is_refused(
    tmp_path: Path, monkeypatch, override: str, message: str
) -> None:
    monkeypatch.setattr(ppo, "cpp_compiler", lambda: None)
    with pytest.raises(ValueError, match=message):
        run(tiny_cfg("algo=mappo", "algo.compile=true", override), tmp_path / "run")
    assert not (tmp_path / "run" / "checkpoint.pt").exists()  # refused before any training


def test_a_non_finite_loss_stops_the_run_after_a_checkpoint(tmp_path: Path, monkeypatch) -> None:
    real = ppo.Values.forward
    calls = {"n": 0}

    def poisoned(self, td):  # finite for the first batch's update, NaN from the second
        calls["n"] += 1
        out = real(self, td)
        return out * math.nan if calls["n"] > 6 else out

    monkeypatch.setattr(ppo.Values, "forward", poisoned)
    with pytest.raises(
        LearningError, match=r"loss_\w+ is not finite at gradient step \d+ \(seeds \[0\]\) \(batch 2\); checkpointed"
    ):
        run(tiny_cfg("algo=mappo"), tmp_path / "run")
    assert (tmp_path / "run" / "checkpoint.pt").is_file() and not (tmp_path / "run" / "summary.json").exists()


def test_a_mappo_team_ships_as_a_policy_file_and_evaluates_the_same(tmp_path: Path) -> None:
    run(tiny_cfg("algo=mappo"), tmp_path / "run")
    path = export(tmp_path / "run", tmp_path / "team.pt")
    from_run = evaluate_run(tmp_path / "run", episodes=20, record=0)
    from_file = evaluate_run(path, episodes=20, record=0)
    assert from_file["trained"] == from_run["trained"]
    assert from_run["trained"] != from_run["untrained"]


def test_lf_bench_times_the_on_policy_loop(tmp_path: Path, capsys) -> None:
    from lf_torchrl.bench import command as bench
    from lf_torchrl.bench.summary import summary
    from runs import TINY_PPO

    overrides = [o for o in TINY_PPO if not o.startswith(("logger", "experiment.eval", "experiment.checkpoint"))]
    out = tmp_path / "bench.json"
    bench.main(
        [
            "train",
            "--seeds",
            "2",
            "--windows",
            "1",
            "--batches",
            "1",
            "--threads",
            "1",
            "--out",
            str(out),
            "algo=mappo",
            *overrides,
        ]
    )
    result = json.loads(out.read_text())
    assert list(result["cases"]) == ["1_fp32", "2_fp32", "2_bf16"]
    for case in result["cases"].values():
        assert case["update_s"] > 0 and case["fraction_of_bmm_rate"] > 0
        assert case["projected_run_s_per_seed"] == pytest.approx(case["projected_run_s"] / case["seeds"], abs=0.1)
    assert result["machine"]["cpu_model"]
    table = summary(result).splitlines()  # on stderr, after the JSON: the update's seconds a case
    assert "\n".join(table) in capsys.readouterr().err and table[1].split()[:3] == ["case", "update", "s"]
    assert table[2].split()[:2] == ["1_fp32", f"{result['cases']['1_fp32']['update_s']:.3f}"]
