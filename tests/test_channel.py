"""The channel card on teams with known answers: a leader that names the prey's side and followers that go where
they are told signal, listen and influence far above the null; the same followers made deaf listen not at all;
and the bias correction on samples from known joint distributions."""

from pathlib import Path

import numpy as np
import pytest
import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from lf_torchrl.env.leader_follower import N_COMMANDS, LeaderFollowerEnv
from lf_torchrl.evaluation import channel

DIRECTIONS = torch.tensor([[0, 0], [-1, 0], [1, 0], [0, -1], [0, 1], [0, 0], [0, 0]], dtype=torch.float32)


class Scripted(TensorDictModuleBase):
    """A leader that sends the side the prey is on (left, right, down, up: its larger offset) and pushes that
    way; followers that push the way the command they hear says (`listen`), or always right (deaf)."""

    def __init__(self, env: LeaderFollowerEnv, listen: bool) -> None:
        super().__init__()
        self.prey = env.observation_layout("leader")["prey_rel_pos"]
        self.heard = env.observation_layout("followers")["command"]
        self.listen = listen
        self.in_keys = [("leader", "observation"), ("followers", "observation")]
        self.out_keys = [("leader", "action"), ("leader", "command"), ("followers", "action")]

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        rel = td.get(("leader", "observation"))[..., self.prey]  # [B, 1, 2]
        horizontal = rel[..., 0].abs() >= rel[..., 1].abs()
        ids = torch.where(horizontal, torch.where(rel[..., 0] < 0, 1, 2), torch.where(rel[..., 1] < 0, 3, 4))
        td.set(("leader", "command"), torch.nn.functional.one_hot(ids, N_COMMANDS).float())
        td.set(("leader", "action"), DIRECTIONS[ids])
        heard = td.get(("followers", "observation"))[..., self.heard].argmax(-1)  # [B, n]
        deaf = torch.tensor([1.0, 0.0]).expand(*heard.shape, 2)
        td.set(("followers", "action"), DIRECTIONS[heard] if self.listen else deaf)
        return td


def env() -> LeaderFollowerEnv:
    return LeaderFollowerEnv(None, "case2", 0, num_envs=64, seed=0)


def test_a_team_that_names_the_prey_and_listens_is_far_above_the_null() -> None:
    e = env()
    got = channel.card(Scripted(e, listen=True), e, seed=1, shuffles=50)
    for key in ("speaker_consistency", "signalling_bearing", "coordination"):
        assert got[key]["bits"] > 5 * got[key]["null_95"] + 0.1 and got[key]["p"] < 0.05, key
    assert got["speaker_consistency"]["bits"] > 1.0  # the leader's force is its command: ~log2(4) bits
    # every state: the mean distance between two of the 7 commands' pushes, (4 x 2 + 8 x sqrt 2 + 24) / 42
    assert got["listening"] == pytest.approx((8 + 8 * 2**0.5 + 24) / 42)
    assert got["influence"] > 0.5 and sum(got["sent_frequency"]) == got["games"] * got["steps"]
    assert got["sent_frequency"][0] == got["sent_frequency"][5] == got["sent_frequency"][6] == 0


def test_a_deaf_team_listens_not_at_all() -> None:
    e = env()
    got = channel.card(Scripted(e, listen=False), e, seed=1, shuffles=50)
    assert got["listening"] == 0 and got["influence"] == 0  # its actor's output ignores the command
    assert got["coordination"]["bits"] == 0  # a constant force carries nothing
    assert got["speaker_consistency"]["bits"] > 1.0  # the speaker is the same


def test_the_listening_spread_by_hand() -> None:
    forces = DIRECTIONS[:, None, None, :].expand(N_COMMANDS, 1, 1, 2)  # one state, one follower, the 7 pushes
    dist = torch.cdist(DIRECTIONS, DIRECTIONS)
    assert channel.listening(forces)["listening"] == pytest.approx(float(dist.sum() / 42))
    assert channel.listening(torch.ones(N_COMMANDS, 3, 2, 2))["listening"] == 0


def test_the_bias_correction_on_known_joint_distributions() -> None:
    rng = np.random.default_rng(0)
    plug, corrected = [], []
    for _ in range(50):  # independent: the true information is 0
        x, y = rng.integers(0, 8, 500), rng.integers(0, 8, 500)
        p = np.histogram2d(x, y, bins=8)[0] / 500
        px, py = p.sum(1, keepdims=True), p.sum(0, keepdims=True)
        nz = p > 0
        plug.append(float((p[nz] * np.log2(p[nz] / (px @ py)[nz])).sum()))
        corrected.append(channel.information(x, y))
    assert np.mean(plug) > 0.05  # the plug-in estimate is biased up by ~(k-1)^2 / (2 N ln 2) = 0.07 bits
    assert np.mean(corrected) < 0.25 * np.mean(plug)
    x = rng.integers(0, 4, 4000)  # a deterministic copy of a uniform 4-way variable: 2 bits
    assert channel.information(x, x) == pytest.approx(2.0, abs=0.01)
    assert channel.entropy_mm(np.array([10, 10])) == pytest.approx(1 + 1 / (40 * np.log(2)))


def test_lf_analyze_writes_the_card_of_a_run_and_leaves_its_analysis(trained_run, capsys) -> None:
    import json

    from lf_torchrl.evaluation.analysis import main

    main([f"run={trained_run}", "card=only", "games=16", "threads=1"])
    got = json.loads((trained_run / "channel_card.json").read_text())
    assert got["algo"] == "maddpg" and got["games"] == 16 and len(got["sent_frequency"]) == N_COMMANDS
    assert got["speaker_consistency"]["bits"] >= 0 and 0 < got["speaker_consistency"]["p"] <= 1
    assert not (trained_run / "analysis.json").exists()  # card=only: the rest of lf-analyze did not run
    assert "card: speaker" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main([f"run={trained_run}", "card=sometimes"])


class Convention(Scripted):
    """A team whose leader names the side the prey is on from the followers' centre and whose followers, until they
    see the prey, push the way they hear; `perm` is its private code (the leader sends perm[c], the followers
    read heard h as perm^-1[h]): the same team under another language."""

    def __init__(self, env: LeaderFollowerEnv, perm: list[int]) -> None:
        super().__init__(env, listen=True)
        layout_l, layout_f = env.observation_layout("leader"), env.observation_layout("followers")
        self.mates, self.sees, self.prey_f = (
            layout_l["followers_rel_pos"],
            layout_f["prey_visible"],
            layout_f["prey_rel_pos"],
        )
        self.perm = torch.tensor(perm)
        self.inv = torch.argsort(self.perm)

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        lo = td.get(("leader", "observation"))
        rel = lo[..., self.prey] - lo[..., self.mates].unflatten(-1, (-1, 2)).mean(-2)
        horizontal = rel[..., 0].abs() >= rel[..., 1].abs()
        ids = torch.where(horizontal, torch.where(rel[..., 0] < 0, 1, 2), torch.where(rel[..., 1] < 0, 3, 4))
        td.set(("leader", "command"), torch.nn.functional.one_hot(self.perm[ids], N_COMMANDS).float())
        td.set(("leader", "action"), torch.zeros(*ids.shape, 2))
        fo = td.get(("followers", "observation"))
        heard = self.inv[fo[..., self.heard].argmax(-1)]
        toward = fo[..., self.prey_f]
        toward = toward / toward.norm(dim=-1, keepdim=True).clamp_min(1e-6)
        td.set(("followers", "action"), torch.where(fo[..., self.sees] > 0, toward, DIRECTIONS[heard]))
        return td


def test_crossplay_of_a_team_with_itself_is_its_self_play_and_a_private_code_is_regained_by_relabelling() -> None:
    # no push (a code is only a code), and a narrow view, so that the followers need the leader to find the prey
    e = LeaderFollowerEnv({"comm_force": 0.0, "view_radius": 0.25}, "case2", 0, num_envs=200, seed=0)
    plain = Convention(e, list(range(N_COMMANDS)))
    private = Convention(e, [0, 2, 1, 4, 3, 5, 6])  # left <-> right, down <-> up
    got = channel.crossplay([plain, private], e, seed=5)
    cap, rel = np.array(got["captures"]), np.array(got["relabelled"])
    assert cap[0, 0] == cap[1, 1]  # the same team in two languages plays the same
    assert cap[0, 1] < 0.5 * cap[0, 0] and cap[1, 0] < 0.5 * cap[0, 0]  # a private code loses captures off the diagonal
    assert rel[0, 1] == cap[0, 0] and rel[1, 0] == cap[0, 0]  # relabelled to the other's meanings: regained exactly
    meaning = channel.team_tables(plain, e, 5)[0]
    assert list(channel.relabelling(meaning, channel.team_tables(private, e, 5)[1])[1:5]) == [2, 1, 4, 3]


def test_the_cards_of_a_folder_are_summed_up_per_setting(tmp_path) -> None:
    import json

    from lf_torchrl.reporting.cards import cards_md

    for seed, bits in enumerate((0.2, 0.4, 0.6)):
        card = {"reward": "case2", "algo": "mappo", "listening": 0.1 * seed, "influence": 0.05}
        card.update({k: {"bits": bits, "p": 0.01 if seed else 0.5} for k in channel_info_keys()})
        (tmp_path / f"s{seed}").mkdir()
        (tmp_path / f"s{seed}" / "policy.channel_card.json").write_text(json.dumps(card))
    text = cards_md(tmp_path)
    assert "| case2 | mappo | 3 | 0.400 [" in text and "; 2/3 above null" in text and "| 0.100 [" in text
    from lf_torchrl.reporting.cards import channel_section

    crossplay = {"self_play_mean": 50.0, "cross_play_mean": 30.0, "relabelled_cross_play_mean": 31.5}
    (tmp_path / "crossplay_case2_mappo.json").write_text(json.dumps(crossplay))
    agreement = {
        "meaning": [None, 0.5, 0.7, None, None, None, None],
        "meaning_relabelled": [None, 0.9, 0.9] + [None] * 4,
    }
    agreement["null"] = {k: {"mean": 0.3, "p95": 0.4} for k in ("meaning", "meaning_relabelled")}
    lexicon = {"algo": "mappo", "settings": {"case2": {"agreement": agreement}}}
    (tmp_path / "lexicon_mappo.json").write_text(json.dumps(lexicon))
    (row,) = [line for line in channel_section(tmp_path) if line.startswith("| mappo")]
    assert row.startswith("| mappo | case2 | 3 | 0.400 [") and "| 50.0 / 30.0 / 31.5 |" in row
    assert "| 0.60 (null 0.30, 95% 0.40) / 0.90 (null 0.30, 95% 0.40) |" in row
    (tmp_path / "bad.channel_card.json").write_text("{}")
    with pytest.raises(ValueError, match=r"bad\.channel_card\.json: not a channel card"):
        cards_md(tmp_path)


def channel_info_keys() -> tuple[str, ...]:
    from lf_torchrl.reporting.cards import INFORMATION

    return INFORMATION


def test_the_divergences_against_torch_and_known_mixtures() -> None:
    from torch.distributions import Independent, Normal, kl_divergence

    g = torch.Generator().manual_seed(0)
    loc, scale = torch.randn(N_COMMANDS, 5, 3, 2, generator=g), torch.rand(N_COMMANDS, 5, 3, 2, generator=g) + 0.2
    dist = [Independent(Normal(loc[c], scale[c]), 1) for c in range(N_COMMANDS)]
    pairs = [kl_divergence(dist[c], dist[d]).mean() for c in range(N_COMMANDS) for d in range(N_COMMANDS) if c != d]
    got = channel.listening_kl(loc, scale, samples=256)
    assert got["listening_kl"] == pytest.approx(float(torch.stack(pairs).mean()) / np.log(2), rel=1e-5)
    assert 0 < got["influence_kl"] < np.log2(N_COMMANDS)
    same = channel.listening_kl(loc[:1].expand_as(loc), scale[:1].expand_as(scale))
    assert same["listening_kl"] == pytest.approx(0, abs=1e-6) and same["influence_kl"] == pytest.approx(0, abs=1e-6)
    apart = torch.arange(N_COMMANDS, dtype=torch.float32).view(-1, 1, 1, 1).expand(-1, 4, 2, 2) * 100
    # seven distributions that never overlap: a uniform command is read off the action exactly, log2 7 bits
    assert channel.listening_kl(apart, torch.ones_like(apart))["influence_kl"] == pytest.approx(np.log2(7), abs=1e-4)


class Stochastic(Scripted):
    """`Scripted` with Gaussian followers: the mean of their force is 3x the push they would make, scale 0.5."""

    def distributions(self, td: TensorDictBase) -> TensorDictBase:
        forces = self(td.clone()).get(("followers", "action"))
        params = {"followers": {"action": {"loc": 3 * forces, "scale": torch.full_like(forces, 0.5)}}}
        td.set("params", params)
        return td


def test_a_stochastic_listener_influences_by_its_distributions_and_a_deaf_one_not_at_all() -> None:
    e = env()
    listens = channel.card(Stochastic(e, listen=True), e, seed=1, shuffles=10)
    deaf = channel.card(Stochastic(e, listen=False), e, seed=1, shuffles=10)
    assert listens["influence_kl"] > 1.0 and listens["listening_kl"] > 10  # pushes 3 apart at scale 0.5
    assert deaf["influence_kl"] == pytest.approx(0, abs=1e-6) and deaf["listening_kl"] == 0
    assert "influence_kl" not in channel.card(Scripted(e, listen=True), e, seed=1, shuffles=10)  # deterministic


def test_the_curve_entries_of_a_team_are_its_card() -> None:
    from lf_torchrl.evaluation.captures import greedy_rollout

    e = env()
    team = Stochastic(e, listen=True)
    got = channel.curve_entries(greedy_rollout(team, e, 1), team, e, shuffles=10)
    card = channel.card(team, e, seed=1, shuffles=10)
    assert len(got) == 1
    for key in ("speaker_consistency", "signalling_bearing", "signalling_sight", "coordination"):
        assert got[0][key] == card[key]["bits"] and got[0][f"{key}_null95"] >= 0
    for key in ("listening", "influence", "listening_kl"):
        assert got[0][key] == pytest.approx(card[key], rel=1e-6)
    assert got[0]["influence_kl"] == pytest.approx(card["influence_kl"], rel=1e-3)  # other Monte Carlo draws


def test_emergence_onsets_on_curves_with_known_answers() -> None:
    from lf_torchrl.reporting.emergence import Curve, column_summary

    frames = [100, 200, 300, 400]

    def curve(seed: int, signalling: list[float], influence: list[float]) -> Curve:
        entries = {"signalling_bearing": signalling, "signalling_bearing_null95": [0.05] * 4, "influence": influence}
        return Curve(Path(f"s{seed}"), "case2", "mappo", seed, frames, entries)

    untrained = [{"signalling_bearing": 0.1, "influence": 0.02}, {"signalling_bearing": 0.08, "influence": 0.03}]
    got = column_summary(
        [
            curve(0, [0.09, 0.2, 0.3, 0.4], [0.01, 0.01, 0.05, 0.06]),  # signals at 200, listened to at 300: formed 300
            curve(1, [0.2, 0.3, 0.3, 0.3], [0.01, 0.02, 0.03, 0.02]),  # signals, never above the influence bar 0.03
            curve(2, [0.2, 0.05, 0.2, 0.2], [0.1, 0.1, 0.1, 0.1]),  # listened to throughout, signals again from 300
        ],
        untrained,
    )
    assert got["bars"] == {"signalling_bearing": 0.1, "influence": 0.03}
    by_seed = {s["seed"]: s for s in got["seeds"]}
    assert (by_seed[0]["signals_first"], by_seed[0]["listened_first"], by_seed[0]["formed_from"]) == (200, 300, 300)
    assert by_seed[1]["listened_first"] is None and by_seed[1]["formed_from"] is None
    assert (by_seed[2]["signals_first"], by_seed[2]["formed_from"]) == (100, 300)
    assert got["formed"] == 2 and (got["signalling_first"], got["listening_first"], got["together"]) == (1, 0, 1)


def test_lf_report_draws_the_emergence_of_a_run_trained_with_channel_curves(tmp_path) -> None:
    from lf_torchrl.reporting.report import main
    from lf_torchrl.training.loop import run
    from runs import tiny_cfg

    run(
        tiny_cfg("algo=mappo", "reward=case2", "experiment.seeds=2", "experiment.channel_curves=true"),
        tmp_path / "r_seed0",
    )
    main([f"emergence={tmp_path}"])
    text = (tmp_path / "emergence.md").read_text()
    assert "| case2 | mappo | 2 |" in text and "| case2 | mappo | 1 |" in text  # the column, and seed 1's row
    assert (tmp_path / "fig_emergence_mappo.png").stat().st_size > 10_000
    with pytest.raises(SystemExit):  # a folder without card_* columns: one line naming it
        main([f"emergence={tmp_path / 'nothing'}"])


def test_a_lexicon_agrees_across_teams_of_one_language_and_again_after_relabelling_a_private_one(tmp_path) -> None:
    e = LeaderFollowerEnv({"comm_force": 0.0, "view_radius": 0.25}, "case2", 0, num_envs=100, seed=0)
    plain = channel.team_lexicon(Convention(e, list(range(N_COMMANDS))), e, 5)
    private = channel.team_lexicon(Convention(e, [0, 2, 1, 4, 3, 5, 6]), e, 5)  # left <-> right, down <-> up
    assert sum(plain["sent"]) == pytest.approx(1) and plain["sent"][0] == plain["sent"][5] == 0  # it names 4 sides
    assert plain["meaning"][1][0] < -0.5 and plain["meaning"][2][0] > 0.5  # "left": the prey is to the left
    same = channel.lexicon_stability([plain, plain])
    assert same["meaning"][1:5] == pytest.approx([1.0] * 4) and same["meaning"][0] is None  # nobody sends "free"
    mixed = channel.lexicon_stability([plain, private])
    assert max(mixed["meaning"][1:5]) < 0.5  # as labelled, "left" means left to one team and right to the other
    assert mixed["meaning_relabelled"][1:5] == pytest.approx([1.0] * 4)  # the same four meanings under other names
    # the null: two seeds' random directions agree by |cos(angle / 2)|, 2 / pi on average; relabelling finds more
    everything = {"sent": [1 / 7] * 7, "meaning": plain["meaning"], "response": plain["response"]}
    null = channel.lexicon_stability([everything, everything], null=2000)["null"]
    assert null["meaning"]["mean"] == pytest.approx(2 / np.pi, abs=0.01)
    assert null["meaning_relabelled"]["mean"] > null["meaning"]["mean"] + 0.1


def test_lf_analyze_writes_the_lexicon_of_a_folder_of_teams(trained_run, tmp_path) -> None:
    import json

    from lf_torchrl.evaluation.analysis import main
    from lf_torchrl.evaluation.policies import export

    export(trained_run, tmp_path / "a" / "policy.pt")
    main([f"lexicon={tmp_path}", "algo=maddpg", "games=8", "threads=1"])
    got = json.loads((tmp_path / "lexicon_maddpg.json").read_text())
    (setting,) = got["settings"].values()
    assert len(setting["teams"]) == 1 and len(setting["teams"][0]["meaning"]) == N_COMMANDS
    assert (tmp_path / "fig_lexicon_maddpg.png").stat().st_size > 10_000
    with pytest.raises(SystemExit):  # no team of that algorithm: one line naming the folder
        main([f"lexicon={tmp_path}", "algo=mappo"])
