"""Policy files: a finished run's actors exported, evaluated and analysed exactly as the run, refused when foreign."""

import json
import shutil
from pathlib import Path

import pytest
import torch

from lf_torchrl.algorithms import ALGORITHMS
from lf_torchrl.evaluation import analysis as analyze
from lf_torchrl.evaluation import evaluate
from lf_torchrl.evaluation.policies import load_trained, output_path, read, untrained_team
from lf_torchrl.training.build import build
from lf_torchrl.training.checkpoint import CheckpointError

TRAINED_OVERRIDES = ("reward=case2",)  # the conftest trained_run: a case 2 team


@pytest.fixture(scope="module")
def policy(trained_run: Path, tmp_path_factory) -> Path:
    evaluate.main([f"run={trained_run}", "episodes=20"])  # its eval.json travels with the export
    path = tmp_path_factory.mktemp("policies") / "case2.pt"
    evaluate.main([f"run={trained_run}", f"export={path}"])
    evaluate.main([f"run={path}", "episodes=30"])  # -> case2.eval.json, the file's own game
    return path


@pytest.mark.parametrize("algo", sorted(ALGORITHMS))
def test_a_team_alone_is_the_actors_its_run_starts_from(algo: str) -> None:
    """Evaluation builds the actors alone (no critics, targets, optimizers or buffers), with the weights the
    whole algorithm draws for them first: the untrained baseline of eval.json is the run's own start."""
    from runs import tiny_cfg

    cfg = tiny_cfg(f"algo={algo}", "seed=3", "experiment.seeds=1")
    whole = build(cfg).algorithm
    start = whole.actor_weights(whole.state(0))
    team = untrained_team(cfg).state()
    assert team.keys() == start.keys() and all(torch.equal(team[k], start[k]) for k in start)
    assert sum(p.numel() for p in untrained_team(cfg).actors.parameters()) == sum(v.numel() for v in start.values())


def _one_error_line(capsys, call, message: str, tool: str = "lf-evaluate") -> None:
    with pytest.raises(SystemExit) as exit_:
        call()
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert exit_.value.code == 2 and err.startswith(f"{tool}: error: ") and message in err, err


def test_a_policy_file_evaluates_and_analyses_as_its_run(trained_run: Path, policy: Path) -> None:
    payload = read(policy)  # weights_only: plain data and tensors
    assert policy.stat().st_size < 300_000 and payload["config"]["reward"]["name"] == "case2"
    assert payload["exported_from"] == str(trained_run) and payload["summary"]["episodes"] == 16
    assert payload["eval"]["episodes"] == 20 and "trajectories" not in payload["eval"]
    assert payload["actor"] and all(k.startswith("actor_params.") for k in payload["actor"])  # no critics, targets
    from_run = evaluate.evaluate_run(trained_run, episodes=30)
    from_file = evaluate.evaluate_run(policy, episodes=30)
    assert output_path(policy, "eval.json") == policy.with_name("case2.eval.json")
    assert json.loads(policy.with_name("case2.eval.json").read_text())["trained"] == from_run["trained"]
    for section in ("trained", "random", "untrained"):
        assert from_file[section] == from_run[section]
    a, b = analyze.analyze_run(trained_run, games=20), analyze.analyze_run(policy, games=20)
    assert {k: v for k, v in a.items() if k != "run"} == {k: v for k, v in b.items() if k != "run"}
    assert policy.with_name("case2.analysis.json").is_file()


def test_a_policy_plays_another_game_of_the_same_shape(policy: Path) -> None:
    own = policy.with_name("case2.eval.json").read_text()
    evaluate.main([f"run={policy}", "episodes=10", "env.view_radius=.25"])
    other = json.loads(policy.with_name("case2@view_radius=0.25.eval.json").read_text())
    assert other["trained"]["episodes"] == 10 and other["overrides"] == {"env.view_radius": ".25"}
    assert policy.with_name("case2.eval.json").read_text() == own and json.loads(own)["overrides"] == {}
    blind = evaluate.evaluate_run(policy, episodes=10, overrides={"env.view_radius": "0"})
    assert blind["trained"]["follower_sees_prey"] == 0.0  # the override took effect: followers see nothing


def test_a_policy_of_another_game_shape_is_refused_naming_the_key(policy: Path, capsys) -> None:
    _one_error_line(
        capsys,
        lambda: evaluate.main([f"run={policy}", "env.n_followers=2"]),
        "its actors take another game shape (env.n_followers: trained with 3, asked for 2)",
    )
    _one_error_line(capsys, lambda: evaluate.main([f"run={policy}", "env.bogus=1"]), "env.bogus=1: only existing env.*")
    with pytest.raises(ValueError, match=r"algo\.lr_actor=1: only existing env\.\* keys may be overridden"):
        load_trained(policy, overrides={"algo.lr_actor": "1"})
    _one_error_line(
        capsys,
        lambda: evaluate.main([f"run={policy.with_name('cas2.pt')}"]),  # a mistyped file, not a run dir
        f"{policy.with_name('cas2.pt')}: no policy file there",
    )
    _one_error_line(
        capsys,
        lambda: evaluate.main([f"run={policy}", f"export={policy.with_name('x.pt')}", "env.view_radius=0.2"]),
        "export= writes the run's actors as they are",
    )


def test_export_refuses_an_unfinished_run_and_loading_refuses_a_foreign_file(
    trained_run: Path, policy: Path, tmp_path: Path, capsys
) -> None:
    unfinished = tmp_path / "unfinished"
    unfinished.mkdir()
    shutil.copy(trained_run / "checkpoint.pt", unfinished / "checkpoint.pt")
    _one_error_line(
        capsys,
        lambda: evaluate.main([f"run={unfinished}", f"export={tmp_path / 'p.pt'}"]),
        f"{unfinished}: not a finished run (no summary.json)",
    )
    assert not (tmp_path / "p.pt").exists()
    whole = read(policy)
    torch.save({**whole, "actor": dict(list(whole["actor"].items())[:2])}, tmp_path / "partial.pt")
    with pytest.raises(CheckpointError, match=r"no weights for actor_params\..*not a whole team"):
        load_trained(tmp_path / "partial.pt")
    torch.save({"format": 1, "something": torch.zeros(2)}, tmp_path / "foreign.pt")
    (tmp_path / "corrupt.pt").write_bytes(b"not a zip")
    for name, message in (("foreign.pt", "not an lf-torchrl policy file"), ("corrupt.pt", "not a readable policy")):
        with pytest.raises(CheckpointError, match=message):
            read(tmp_path / name)
        argv = [f"run={tmp_path / name}"]
        _one_error_line(capsys, lambda argv=argv: evaluate.main(argv), f"{tmp_path / name}: {message}")


def test_a_video_of_a_policy_file(policy: Path) -> None:
    from PIL import Image

    path = evaluate.video_run(policy, games=1)
    assert path == policy.with_name("case2.episodes.gif")
    with Image.open(path) as gif:
        assert gif.n_frames == 50


SHIPPED = Path(__file__).parent.parent / "studies" / "paper_grid" / "policies"


def test_every_committed_policy_file_loads() -> None:
    files = sorted(SHIPPED.glob("*.pt"))
    assert {"case1.pt", "case2.pt", "case3.pt", "noncom.pt", "case2_mappo.pt", "case2_masac.pt"} <= {
        p.name for p in files
    }
    for path in files:
        cfg, payload, _ = load_trained(path)
        assert payload["kind"] == "lf-torchrl policy" and cfg.algo.name in ALGORITHMS, path


@pytest.mark.parametrize("name", ["case2", "case2_mappo", "case2_masac"])
def test_a_committed_team_still_plays_as_its_evaluation_says(name: str, tmp_path: Path) -> None:
    """A shipped team (MADDPG's, MAPPO's, MASAC's) makes with today's code the captures its committed eval.json records,
    in the same 2,000 evaluation games (another CPU's digits may move a capture or two)."""
    committed = SHIPPED / f"{name}.pt"
    recorded = json.loads(committed.with_name(f"{committed.stem}.eval.json").read_text())["trained"]
    copy = tmp_path / committed.name
    shutil.copy(committed, copy)
    now = evaluate.evaluate_run(copy, episodes=recorded["episodes"], record=0)["trained"]
    assert now["captures"] == pytest.approx(recorded["captures"], rel=2e-3)
    assert now["leader_captures_per_episode"] == pytest.approx(
        recorded["leader_captures_per_episode"], rel=0.05, abs=0.01
    )
