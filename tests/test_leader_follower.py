"""LeaderFollowerEnv: specs, observations, commands, resets, seeding, errors and rendering."""

import math
import re

import numpy as np
import pytest
import torch
from torchrl.envs.utils import check_env_specs

from lf_torchrl import COMMANDS, LeaderFollowerEnv
from scenes import place, still_env, zero_actions


@pytest.mark.parametrize("n_followers", [1, 3, 5])
@pytest.mark.parametrize("reward", ["case2", "noncom"])
@pytest.mark.parametrize("num_envs", [1, 7])
def test_check_env_specs(n_followers: int, reward: str, num_envs: int) -> None:
    env = LeaderFollowerEnv({"n_followers": n_followers}, reward=reward, num_envs=num_envs, seed=0)
    check_env_specs(env)
    assert (
        ("leader", "command") in env.action_keys if reward != "noncom" else ("leader", "command") not in env.action_keys
    )


def test_check_env_specs_with_obstacles_respawn_and_a_visible_leader() -> None:
    env = LeaderFollowerEnv(
        {"num_obstacles": 2, "follower_sees_leader": True, "capture": {"respawn": True}}, num_envs=4, seed=0
    )
    check_env_specs(env)


def test_observation_sizes_follow_the_layout() -> None:
    for n, reward, extra, leader_dim, follower_dim in [
        (3, "case1", {}, 20, 24),  # the paper's game: 92 observation numbers in all
        (3, "noncom", {}, 20, 17),  # no command input
        (1, "case1", {}, 12, 16),
        (3, "case1", {"num_obstacles": 2, "follower_sees_leader": True}, 24, 32),
    ]:
        env = LeaderFollowerEnv({"n_followers": n, **extra}, reward=reward)
        assert env.observation_spec["leader", "observation"].shape[-1] == leader_dim
        assert env.observation_spec["followers", "observation"].shape[-1] == follower_dim
        for group, dim in (("leader", leader_dim), ("followers", follower_dim)):
            layout = env.observation_layout(group)
            assert max(s.stop for s in layout.values()) == dim


def test_observations_of_a_built_state() -> None:
    """Every slice of both observations, against the built positions and velocities."""
    env = still_env(follower_sees_leader=True)
    pos = torch.tensor([[0.1, 0.2], [0.5, 0.2], [-0.3, -0.4], [0.0, 0.9], [0.3, 0.25]])
    vel = torch.tensor([[0.01, 0.02], [0.03, 0.04], [0.05, 0.06], [0.07, 0.08], [0.09, 0.10]])
    td = env.set_entities(pos[None], vel[None], command=COMMANDS.index("come on"))
    lead, fol = td["leader", "observation"][0, 0], td["followers", "observation"][0]
    L, F = env.observation_layout("leader"), env.observation_layout("followers")
    assert torch.allclose(lead[L["self_vel"]], vel[0]) and torch.allclose(lead[L["self_pos"]], pos[0])
    assert torch.allclose(lead[L["followers_rel_pos"]], (pos[1:4] - pos[0]).flatten())
    assert torch.allclose(lead[L["followers_vel"]], vel[1:4].flatten())
    assert torch.allclose(lead[L["prey_rel_pos"]], pos[4] - pos[0]) and torch.allclose(lead[L["prey_vel"]], vel[4])
    # follower 0 at (0.5, 0.2) is 0.206 from the prey: sees it; followers 1 and 2 are farther than 0.5: do not
    assert td["followers", "sees_prey"][0, :, 0].tolist() == [True, False, False]
    assert fol[:, F["prey_visible"]].flatten().tolist() == [1.0, 0.0, 0.0]
    assert torch.allclose(fol[0, F["prey_rel_pos"]], pos[4] - pos[1]) and torch.allclose(fol[0, F["prey_vel"]], vel[4])
    assert fol[1:, F["prey_rel_pos"]].abs().sum() == 0 and fol[1:, F["prey_vel"]].abs().sum() == 0
    for j in range(3):
        me, others = 1 + j, [1 + i for i in range(3) if i != j]
        assert torch.allclose(fol[j, F["self_vel"]], vel[me]) and torch.allclose(fol[j, F["self_pos"]], pos[me])
        assert torch.allclose(fol[j, F["leader_rel_pos"]], pos[0] - pos[me])
        assert torch.allclose(fol[j, F["leader_vel"]], vel[0])
        assert torch.allclose(fol[j, F["others_rel_pos"]], (pos[others] - pos[me]).flatten())
        assert torch.allclose(fol[j, F["others_vel"]], vel[others].flatten())
        assert fol[j, F["command"]].tolist() == [0, 0, 0, 0, 0, 1, 0]
    assert torch.equal(td["followers", "position"][0], pos[1:4]) and torch.equal(td["prey_position"][0], pos[4])


def test_view_masking_at_the_radius() -> None:
    """The prey is seen strictly within view_radius: 0.49 yes, 0.5 and 0.51 no."""
    env = still_env()
    place(env, (0.8, 0.8), [(0.49, 0.0), (0.0, 0.5), (-0.51, 0.0)], (0.0, 0.0))
    td = env.step(zero_actions(env))["next"]
    assert td["followers", "sees_prey"][0, :, 0].tolist() == [True, False, False]
    prey_rel = td["followers", "observation"][0, :, env.observation_layout("followers")["prey_rel_pos"]]
    assert prey_rel[0].tolist() == pytest.approx([-0.49, 0.0]) and prey_rel[1:].abs().sum() == 0
    wide = still_env(view_radius=0.6)
    place(wide, (0.8, 0.8), [(0.49, 0.0), (0.0, 0.5), (-0.51, 0.0)], (0.0, 0.0))
    assert wide.step(zero_actions(wide))["next", "followers", "sees_prey"].all()


@pytest.mark.parametrize("command", range(7))
def test_each_command_pushes_the_followers(command: int) -> None:
    """From rest, a follower's velocity after one step is comm_force * direction * dt (paper Table II)."""
    env = still_env()
    leader, followers = np.array([0.0, 0.0]), np.array([[0.3, 0.4], [-0.6, 0.0], [0.0, -0.2]])
    place(env, tuple(leader), [tuple(f) for f in followers], (0.9, -0.9))
    td = env.step(zero_actions(env, command))["next"]
    to_leader = (leader - followers) / np.linalg.norm(leader - followers, axis=1, keepdims=True)
    direction = {
        0: np.zeros((3, 2)),
        1: np.tile([-1.0, 0.0], (3, 1)),
        2: np.tile([1.0, 0.0], (3, 1)),
        3: np.tile([0.0, -1.0], (3, 1)),
        4: np.tile([0.0, 1.0], (3, 1)),
        5: to_leader,
        6: -to_leader,
    }[command]
    np.testing.assert_allclose(env.velocities[0, 1:4].numpy(), 0.3 * 0.1 * direction, atol=1e-7)
    assert torch.equal(env.velocities[0, 0], torch.zeros(2))  # the leader feels nothing
    command_obs = td["followers", "observation"][0, :, env.observation_layout("followers")["command"]]
    assert (command_obs == torch.nn.functional.one_hot(torch.tensor(command), 7)).all()  # seen from the next obs


def test_non_com_has_no_command_and_no_push() -> None:
    env = still_env("noncom")
    assert "command" not in env.observation_layout("followers")
    pos = torch.tensor([(0.0, 0.0), (0.3, 0.4), (-0.6, 0.0), (0.0, -0.2), (0.9, -0.9)])
    env.set_entities(pos[None], command=COMMANDS.index("come on"))  # a stale command must not push either
    env.step(zero_actions(env))
    assert env.velocities.abs().sum() == 0


def test_out_of_range_forces_are_clipped() -> None:
    results = []
    for force in (1.0, 7.5):
        env = still_env()
        place(env, (0.0, 0.0), [(0.3, 0.4), (-0.6, 0.0), (0.0, -0.2)], (0.9, -0.9))
        td = zero_actions(env)
        td["leader", "action"][:] = force
        td["followers", "action"][:] = -force
        env.step(td)
        results.append(env.velocities)
    assert torch.equal(*results)
    assert results[0][0, 0].tolist() == pytest.approx([0.3, 0.3])  # accel 3 * dt 0.1


@pytest.mark.parametrize("key", [("leader", "action"), ("followers", "action"), ("leader", "command")])
def test_non_finite_action_is_refused(key: tuple[str, str]) -> None:
    env = LeaderFollowerEnv(seed=0)
    td = env.rand_action(env.reset())
    td[key][..., 0] = math.nan
    with pytest.raises(ValueError, match=re.escape(f"non-finite value in action {key}")):
        env.step(td)


@pytest.mark.parametrize("dtype", [torch.int64, torch.bool])
def test_an_integer_or_bool_one_hot_command_steps_exactly_like_the_float_one(dtype: torch.dtype) -> None:
    """TorchRL's `OneHotCategorical` samples the one-hot command as int64: a valid command, read exactly."""
    outs = []
    for as_dtype in (torch.float32, dtype):
        env = LeaderFollowerEnv(num_envs=7, seed=0)
        td = env.reset()
        for step in range(5):
            actions = zero_actions(env).update(td.select(*env.observation_keys))
            actions["leader", "action"] = torch.full((7, 1, 2), 0.3)
            actions["followers", "action"] = torch.full((7, 3, 2), -0.2)
            actions["leader", "command"] = torch.nn.functional.one_hot((torch.arange(7) + step) % 7, 7)[:, None].to(
                as_dtype
            )
            td = env.step(actions)["next"]
        outs.append(td)
    assert (outs[0] == outs[1]).all()


@pytest.mark.parametrize("value", [[0, 2, 0, 0, 0, 0, 0], [1, 1, 0, 0, 0, 0, 0], [0] * 7, [-1, 1, 1, 0, 0, 0, 0]])
def test_a_non_one_hot_integer_command_is_refused_naming_the_key(value: list[int]) -> None:
    env = LeaderFollowerEnv(seed=0)
    td = env.rand_action(env.reset())
    td["leader", "command"] = torch.tensor(value).view(1, 1, 7)
    with pytest.raises(
        ValueError, match=re.escape("action ('leader', 'command') has dtype torch.int64 but is not one-hot")
    ):
        env.step(td)


def test_episodes_are_truncated_at_max_steps() -> None:
    env = LeaderFollowerEnv({"max_steps": 5}, num_envs=2, seed=0)
    rollout = env.rollout(12, break_when_any_done=False)
    truncated = rollout["next", "truncated"][:, :, 0]
    assert truncated[0].tolist() == [False] * 4 + [True] + [False] * 4 + [True] + [False] * 2
    assert torch.equal(rollout["next", "done"], rollout["next", "truncated"])
    assert not rollout["next", "terminated"].any()


def test_partial_reset_touches_only_masked_games() -> None:
    env = LeaderFollowerEnv(num_envs=3, seed=0, curriculum=0)
    td = env.reset()
    for _ in range(5):
        td = env.step(env.rand_action(td))["next"]
    td = env.step(zero_actions(env, command=COMMANDS.index("up")).update(td.select(*env.observation_keys)))["next"]
    before_pos, before_vel, before_t = env.positions, env.velocities, env._t.clone()
    mask = torch.tensor([[False], [True], [False]])
    out = env.reset(td.update({"_reset": mask}))
    after_pos, after_vel = env.positions, env.velocities
    for g in (0, 2):
        assert torch.equal(after_pos[g], before_pos[g]) and torch.equal(after_vel[g], before_vel[g])
    assert not torch.equal(after_pos[1], before_pos[1]) and after_vel[1].abs().sum() == 0
    assert env._t.tolist() == [before_t[0].item(), 0, before_t[2].item()]
    assert torch.equal(out["leader", "position"][:, 0], after_pos[:, 0])
    command = out["followers", "observation"][:, 0, env.observation_layout("followers")["command"]]
    assert command.argmax(-1).tolist() == [COMMANDS.index("up"), 0, COMMANDS.index("up")]  # reset game: "free"


def test_a_collector_runs_the_env_unchanged() -> None:
    from torchrl.collectors import Collector

    env = LeaderFollowerEnv({"max_steps": 10}, num_envs=4, seed=0)
    collector = Collector(env, None, frames_per_batch=4 * 15, total_frames=4 * 30)
    batches = list(collector)
    assert len(batches) == 2 and batches[0]["next", "truncated"].sum() == 4
    collector.shutdown()


def test_same_seed_same_rollout_other_seed_other_rollout() -> None:
    def rollout(seed: int) -> torch.Tensor:
        env = LeaderFollowerEnv({"capture": {"respawn": True}}, num_envs=4, seed=seed)
        torch.manual_seed(123)  # rand_action draws from the global generator
        return env.rollout(60, break_when_any_done=False)

    a, b, c = rollout(1), rollout(1), rollout(2)
    assert (a == b).all()
    assert not torch.equal(a["next", "leader", "observation"], c["next", "leader", "observation"])


def test_curriculum_count_is_global_over_the_batch() -> None:
    env = LeaderFollowerEnv({"max_steps": 2}, curriculum=10, num_envs=4, seed=0)
    env.rollout(6, break_when_any_done=False)  # 3 resets of 4 games: episodes 0-11
    assert env.episodes_started == 12 and env._in_curriculum.tolist() == [True, True, False, False]


@pytest.mark.parametrize(
    ("env_cfg", "key"),
    [
        ({"n_followers": 0}, "env.n_followers"),
        ({"n_followers": 9}, "env.n_followers"),
        ({"view_radius": -0.1}, "env.view_radius"),
        ({"physics": {"integrator": "rk4"}}, "env.physics.integrator"),
        ({"prey": {"max_speed": 0.0}}, "env.prey.max_speed"),
        ({"num_obstacles": -1}, "env.num_obstacles"),
        ({"not_a_key": 1}, "not_a_key"),
    ],
)
def test_bad_config_names_the_key(env_cfg: dict, key: str) -> None:
    with pytest.raises(ValueError, match=key.replace(".", r"\.")):
        LeaderFollowerEnv(env_cfg)


def test_bad_reward_and_curriculum_values_name_the_key() -> None:
    with pytest.raises(ValueError, match=r"reward\.penalty_weight"):
        LeaderFollowerEnv(reward={"penalty_weight": -1.0})
    with pytest.raises(ValueError, match=r"curriculum\.episodes"):
        LeaderFollowerEnv(curriculum=-5)
    with pytest.raises(ValueError, match="num_envs"):
        LeaderFollowerEnv(num_envs=0)


def test_render_draws_every_entity_in_its_colour() -> None:
    from lf_torchrl.env import render

    env = still_env(reward="case1")
    env.render_mode = "rgb_array"
    place(env, (-0.5, -0.5), [(0.2, 0.0), (0.5, 0.5), (-0.5, 0.5)], (0.0, 0.0))
    frame = env.render(size=260)
    assert frame.shape == (260, 260, 3) and frame.dtype == np.uint8

    def pixel(x: float, y: float) -> tuple:
        col = int((x + render.CAMERA) / (2 * render.CAMERA) * 260)
        row = int((render.CAMERA - y) / (2 * render.CAMERA) * 260)
        return tuple(frame[row, col])

    assert pixel(-0.5, -0.5) == render.LEADER and pixel(0.0, 0.0) == render.PREY
    assert pixel(0.2, 0.0) != render.PREY and pixel(0.22, 0.0) == render.FOLLOWER_SEES
    assert pixel(0.5, 0.5) == render.FOLLOWER_BLIND and pixel(-0.5, 0.5) == render.FOLLOWER_BLIND


def test_compiled_kernel_matches_eager() -> None:
    """`compile_kernel=True` runs the same game (torch.compile of the pure step), to float rounding."""
    outs = []
    for compiled in (False, True):
        # 5-step episodes and a 40-episode curriculum: the rollout crosses the switch to escaping.
        env = LeaderFollowerEnv({"max_steps": 5}, num_envs=16, seed=3, curriculum=40, compile_kernel=compiled)
        torch.manual_seed(0)
        outs.append(env.rollout(30, break_when_any_done=False))
    eager, compiled = outs
    for key in [("next", "leader", "observation"), ("next", "followers", "reward"), ("next", "followers", "captured")]:
        torch.testing.assert_close(compiled[key], eager[key], atol=1e-5, rtol=1e-5)


def test_matmul_and_gather_observations_are_identical() -> None:
    """The 0/+1/-1 matmul path (full precision) and the gather path (TF32 / bf16 settings) agree bit for bit."""
    outs = []
    previous = torch.get_float32_matmul_precision()
    for precision in ("highest", "medium"):
        torch.set_float32_matmul_precision(precision)
        try:
            env = LeaderFollowerEnv({"num_obstacles": 1, "follower_sees_leader": True}, num_envs=5, seed=1)
            torch.manual_seed(0)
            outs.append(env.rollout(20, break_when_any_done=False))
        finally:
            torch.set_float32_matmul_precision(previous)
    for group in ("leader", "followers"):
        assert torch.equal(outs[0]["next", group, "observation"], outs[1]["next", group, "observation"])
    assert outs[0]["next", "followers", "observation"].is_contiguous()


def test_default_mpe_integrator_moves_with_the_new_velocity_in_the_env() -> None:
    """One env step from a moving state: v' = v (1 - damping) + F dt, then p' = p + v' dt (original MPE)."""
    env = still_env()
    pos = torch.tensor([(0.0, 0.0), (0.5, 0.5), (-0.5, 0.5), (0.5, -0.5), (-0.8, -0.8)])
    vel = torch.tensor([(0.4, 0.0), (0.0, 0.2), (0.0, 0.0), (0.1, 0.1), (0.0, 0.0)])
    env.set_entities(pos[None], vel[None], command=0)
    td = zero_actions(env)
    td["leader", "action"][:] = torch.tensor([1.0, 0.0])
    env.step(td)
    v_leader = torch.tensor([0.4 * 0.75 + 3.0 * 0.1, 0.0])
    assert torch.allclose(env.velocities[0, 0], v_leader)
    assert torch.allclose(env.positions[0, 0], v_leader * 0.1)
    assert torch.allclose(env.positions[0, 1], pos[1] + vel[1] * 0.75 * 0.1)
    mpe2 = still_env(physics={"contact_force": 0.0, "integrator": "mpe2"})
    mpe2.set_entities(pos[None], vel[None], command=0)
    mpe2.step(td)
    assert torch.allclose(mpe2.positions[0, 0], pos[0] + vel[0] * 0.1)  # position first: the old velocity


def test_capture_and_penalty_are_judged_after_the_move() -> None:
    """A predator that reaches the prey (or leaves the field) during the step is paid (or charged) for it."""
    env = still_env()
    pos = torch.tensor([(0.0, 0.0), (0.6, 0.6), (-0.6, 0.6), (0.87, -0.6), (0.18, 0.0)])
    vel = torch.tensor([(1.0, 0.0), (0.0, 0.0), (0.0, 0.0), (1.0, 0.0), (0.0, 0.0)])
    td = env.set_entities(pos[None], vel[None], command=0)
    assert not td["leader", "captured"].any()  # 0.18 apart before the step
    out = env.step(zero_actions(env))["next"]  # the leader moves 0.075 closer: 0.105 < 0.125
    assert out["leader", "captured"].all()
    assert out["leader", "reward"].item() == pytest.approx(5.0)
    # follower 2 moves from x = 0.87 to 0.945: charged 10 * 0.045 (plus the leader's capture, paid to it)
    assert out["followers", "reward"][0, 2, 0].item() == pytest.approx(5.0 - 0.45, abs=1e-5)


def test_respawn_moves_a_caught_prey_and_stops_it() -> None:
    env = still_env(num_envs=2, capture={"respawn": True})
    pos = torch.tensor(
        [
            [(0.1, 0.0), (0.6, 0.6), (-0.6, 0.6), (0.6, -0.6), (0.0, 0.0)],
            [(0.5, 0.0), (0.6, 0.6), (-0.6, 0.6), (0.6, -0.6), (0.0, 0.0)],
        ]
    )
    vel = torch.zeros(2, 5, 2)
    vel[:, 4] = torch.tensor([0.05, 0.0])
    env.set_entities(pos, vel, command=0)
    out = env.step(zero_actions(env))["next"]
    assert out["leader", "captured"][:, 0, 0].tolist() == [True, False]
    assert out["leader", "reward"][0].item() == pytest.approx(5.0)  # paid once, for the capture
    assert not torch.allclose(env.positions[0, 4], torch.zeros(2), atol=0.05)  # game 0's prey jumped
    assert torch.equal(env.velocities[0, 4], torch.zeros(2))
    assert torch.allclose(env.positions[1, 4], torch.tensor([0.05 * 0.75 * 0.1, 0.0]))  # game 1: drifts, damped
    assert torch.equal(out["prey_position"], env.positions[:, 4])


@pytest.mark.parametrize("capturer", [1, 2, 3])
def test_each_follower_alone_is_paid_as_the_capturer(capturer: int) -> None:
    env = still_env("case2")
    pos = torch.tensor([(0.6, 0.0), (0.6, 0.6), (-0.6, 0.6), (0.6, -0.6), (0.0, 0.0)])
    pos[capturer] = torch.tensor([0.0, 0.1])
    env.set_entities(pos[None], command=0)
    out = env.step(zero_actions(env))["next"]
    expected = [2.0, 2.0, 2.0]
    expected[capturer - 1] = 4.0
    assert out["followers", "reward"][0, :, 0].tolist() == expected and out["leader", "reward"].item() == 4.0
    assert out["followers", "captured"][0, :, 0].tolist() == [j == capturer - 1 for j in range(3)]


def test_obstacles_push_agents_and_appear_in_observations() -> None:
    env = still_env(num_obstacles=1, physics={"contact_force": 100.0})
    # the leader overlaps the obstacle (0.075 + 0.2 = 0.275 > 0.27): pushed left, along the centre line
    pos = torch.tensor([(0.0, 0.0), (0.6, 0.6), (-0.6, 0.6), (0.6, -0.6), (-0.9, -0.9), (0.27, 0.0)])
    td = env.set_entities(pos[None], command=0)
    layout = env.observation_layout("leader")
    assert torch.allclose(td["leader", "observation"][0, 0, layout["obstacles_rel_pos"]], pos[5] - pos[0])
    f_layout = env.observation_layout("followers")
    assert torch.allclose(td["followers", "observation"][0, 1, f_layout["obstacles_rel_pos"]], pos[5] - pos[2])
    assert torch.equal(td["obstacle_position"][0, 0], pos[5])
    env.step(zero_actions(env))
    push = 100.0 * 1e-3 * math.log1p(math.exp((0.275 - 0.27) / 1e-3))  # k * softplus(penetration / k)
    assert env.velocities[0, 0].tolist() == pytest.approx([-push * 0.1, 0.0], rel=1e-4)
    assert torch.equal(env.positions[0, 5], pos[5])


def test_float64_actions_step_as_float32() -> None:
    """numpy's default dtype: cast to the game's float32, the same step; an integer action is refused."""
    envs = [LeaderFollowerEnv(num_envs=4, seed=3) for _ in range(2)]
    tds = [env.reset() for env in envs]
    action = envs[0].rand_action(tds[0].clone())
    wide = action.clone()
    for key in envs[0].action_keys:
        wide[key] = wide[key].double()
    a, b = envs[0].step(action)["next"], envs[1].step(wide)["next"]
    assert torch.equal(a["followers", "observation"], b["followers", "observation"])
    assert b["followers", "observation"].dtype == torch.float32
    bad = action.clone()
    bad["leader", "action"] = torch.ones(4, 1, 2, dtype=torch.long)
    with pytest.raises(ValueError, match=r"action \('leader', 'action'\) has dtype torch.int64"):
        envs[0].step(bad)
