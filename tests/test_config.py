"""The Hydra config: composes, builds the env it describes, and refuses bad overrides clearly."""

import pytest
from hydra import compose, initialize_config_dir
from hydra.errors import ConfigCompositionException
from omegaconf.errors import ValidationError

from lf_torchrl.algorithms import ALGORITHMS
from lf_torchrl.config import CONF_DIR, make_env, register_configs
from lf_torchrl.env.config import reward_case

register_configs()


def _compose(*overrides: str):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose(config_name="config", overrides=list(overrides))


def test_defaults_are_the_spec() -> None:
    cfg = _compose()
    assert cfg.reward.name == "case1" and cfg.curriculum.episodes == 5000
    env = make_env(cfg, num_envs=2)
    assert env.cfg.view_radius == 0.5 and env.cfg.physics.integrator == "mpe" and env.cfg.comm_force == 0.3
    assert env.n_followers == 3 and env.commands and env.batch_size == (2,)


# Paper Table III, as printed: leader (self, for a follower's capture), follower (self, for the leader's, for
# another follower's). Case 3's "other follower" cell reads 4 (the prose says 2: docs/spec.md#captures-and-rewards,
# reading=prose_case3).
TABLE_III = {
    "case1": (5, 5, 5, 5, 5),
    "case2": (3, 4, 4, 0, 2),
    "case3": (6, 4, 4, 0, 4),
    "noncom": (5, 5, 5, 5, 5),
}
PAYMENTS = ("leader_self", "leader_follower", "follower_self", "follower_leader", "follower_other")


@pytest.mark.parametrize("case", sorted(TABLE_III))
def test_each_reward_yaml_is_table_iii(case: str) -> None:
    """conf/reward/<case>.yaml is the one place a setting's values are written: Hydra's config and the
    env's `reward="<case>"` both read it."""
    env = make_env(_compose(f"reward={case}"), num_envs=1)
    assert tuple(getattr(env.reward_cfg, k) for k in PAYMENTS) == TABLE_III[case]
    assert env.commands == (case != "noncom") and env.reward_cfg.name == case
    assert reward_case(case) == env.reward_cfg


def test_overrides_reach_the_env() -> None:
    cfg = _compose(
        "env.view_radius=0.3",
        "env.n_followers=5",
        "curriculum=none",
        "reward.follower_other=2",
        "env.physics.integrator=mpe2",
    )
    env = make_env(cfg, num_envs=3)
    assert env.cfg.view_radius == 0.3 and env.n_followers == 5 and env.curriculum_cfg.episodes == 0
    assert env.reward_cfg.follower_other == 2 and env.cfg.physics.integrator == "mpe2"


def test_unknown_reward_case_fails_in_hydra() -> None:
    with pytest.raises(ConfigCompositionException, match="case9"):
        _compose("reward=case9")


def test_unknown_key_and_bad_type_fail_in_hydra() -> None:
    with pytest.raises(ConfigCompositionException) as err:
        _compose("env.view_radiu=0.3")
    assert "Key 'view_radiu' not in 'EnvConfig'" in str(err.value.__cause__)
    with pytest.raises(ConfigCompositionException) as err:
        _compose("env.n_followers=many")
    assert isinstance(err.value.__cause__, ValidationError) and "n_followers" in str(err.value.__cause__)


def test_bad_value_fails_when_the_env_is_built() -> None:
    cfg = _compose("env.view_radius=-1")
    with pytest.raises(ValueError, match=r"env\.view_radius=-1\.0 is not allowed"):
        make_env(cfg)


READINGS = {  # docs/spec.md#readings: each reading's keys (view radius, respawn, case 3's other-follower cell)
    "paper": (0.5, False, 4.0),
    "respawn": (0.5, True, 4.0),
    "narrow_view": (0.25, False, 4.0),
    "respawn_narrow": (0.25, True, 4.0),
    "prose_case3": (0.5, False, 2.0),
}


@pytest.mark.parametrize("reading", sorted(READINGS))
def test_each_reading_sets_its_keys_and_composes_with_the_rest(reading: str) -> None:
    cfg = _compose(f"reading={reading}", "reward=case3", "algo=iddpg", "env.n_followers=2")
    assert cfg.reading.name == reading and cfg.algo.name == "iddpg" and cfg.env.n_followers == 2
    assert (cfg.env.view_radius, cfg.env.capture.respawn, cfg.reward.follower_other) == READINGS[reading]
    assert _compose(f"reading={reading}", "reward=case3", "env.view_radius=0.4").env.view_radius == 0.4  # CLI wins


def test_unknown_reading_is_refused_naming_the_option() -> None:
    with pytest.raises(ConfigCompositionException, match="reading/wide_view"):
        _compose("reading=wide_view")


def test_prose_case3_reads_case3_only() -> None:
    from lf_torchrl.config import resolve_defaults

    with pytest.raises(ValueError, match=r"reading=prose_case3 reads reward=case3 only; got reward=case1"):
        resolve_defaults(_compose("reading=prose_case3", "reward=case1"))


def test_run_dirs_say_their_reading() -> None:
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        paper = compose(config_name="config", overrides=["seed=3"], return_hydra_config=True)
        respawn = compose(config_name="config", overrides=["reading=respawn", "reward=case2"], return_hydra_config=True)
    assert paper.hydra.sweep.subdir == "case1_maddpg_seed3"  # the committed grid's layout, unchanged
    assert respawn.hydra.sweep.subdir == "respawn/case2_maddpg_seed0"


def test_help_offers_the_groups_a_user_picks_and_not_the_schemas() -> None:
    import subprocess
    import sys

    out = subprocess.run(
        [sys.executable, "-m", "lf_torchrl.cli", "train", "--help"], capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stderr
    groups = out.stdout.split("== Configuration groups ==")[1].split("== Config ==")[0]
    algos = ", ".join(sorted(ALGORITHMS))  # one conf/algo/<name>.yaml per registered algorithm
    assert f"algo: {algos}\n" in groups and "reward: case1, case2, case3, noncom\n" in groups
    assert "schema" not in groups and "algo_experiment" not in groups
    assert "seed: 0" in out.stdout  # the composed config follows
