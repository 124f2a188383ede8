"""The batched physics against PettingZoo's `mpe2` simple_tag_v3, step for step."""

import numpy as np
import pytest
import torch
from mpe2 import simple_tag_v3
from tensordict import TensorDict

from lf_torchrl import LeaderFollowerEnv
from lf_torchrl.env import physics, prey

N_FOLLOWERS = 3
STEPS = 50


def _mpe2_action(force: np.ndarray) -> np.ndarray:
    """A force in [-1, 1]^2 as mpe2's continuous action [no-op, left, right, down, up]."""
    fx, fy = force
    return np.array([0.0, max(-fx, 0.0), max(fx, 0.0), max(-fy, 0.0), max(fy, 0.0)], dtype=np.float32)


def _mpe2_state(world) -> tuple[np.ndarray, np.ndarray]:
    return np.stack([a.state.p_pos for a in world.agents]), np.stack([a.state.p_vel for a in world.agents])


def _prey_push(env: LeaderFollowerEnv) -> np.ndarray:
    """The force direction our scripted prey applies in the env's current state (unit or zero), [2]."""
    pos = env.positions[0].T.unsqueeze(-1)  # [2, E, 1]
    P = env.n_predators
    target = prey.escape_target(pos[:, :P], prey.waypoints(env.cfg.prey.waypoint_offset))
    return prey.push_toward(pos[:, P], target, 1.0, env.cfg.prey.arrive_radius)[:, 0].numpy()


def _actions(env: LeaderFollowerEnv, forces: np.ndarray) -> TensorDict:
    td = TensorDict(
        {
            ("leader", "action"): torch.tensor(forces[:1]).view(1, 1, 2),
            ("followers", "action"): torch.tensor(forces[1:]).view(1, -1, 2),
        },
        batch_size=[1],
    )
    if env.commands:
        td["leader", "command"] = torch.nn.functional.one_hot(torch.tensor([[0]]), 7).float()  # "free": no push
    return td


def _run(seed: int, reward: str, resync: bool) -> tuple[float, float, int]:
    """Step our env and mpe2 side by side; max |pos| and |vel| gaps, and how many steps had contacts."""
    ref = simple_tag_v3.parallel_env(
        num_good=1, num_adversaries=N_FOLLOWERS + 1, num_obstacles=0, max_cycles=STEPS, continuous_actions=True
    )
    ref.reset(seed=seed)
    world = ref.unwrapped.world
    names = [a.name for a in world.agents]  # adversary_0..3 (leader, followers), then agent_0 (prey)
    env = LeaderFollowerEnv({"physics": {"integrator": "mpe2"}}, reward=reward, curriculum=0, num_envs=1)
    pos, vel = _mpe2_state(world)
    env.set_entities(torch.tensor(pos)[None], torch.tensor(vel)[None], command=0)
    rng = np.random.default_rng(seed)
    gap_pos = gap_vel = 0.0
    contacts = 0
    for _ in range(STEPS):
        if resync:
            env.set_entities(torch.tensor(pos)[None], torch.tensor(vel)[None], command=0)
        # Forces past [-1, 1] test the clipping; half the time the followers rush the leader, so bodies touch.
        forces = rng.uniform(-1.5, 1.5, size=(N_FOLLOWERS + 1, 2)).astype(np.float32)
        if rng.random() < 0.5:
            forces[1:] = np.sign(pos[:1] - pos[1 : N_FOLLOWERS + 1])
        actions = {name: _mpe2_action(f) for name, f in zip(names, forces, strict=False)}
        actions[names[-1]] = _mpe2_action(_prey_push(env))
        contact = physics.contact_forces(env.positions[0].T.unsqueeze(-1), env._size, env._pairs, 100.0, 1e-3)
        contacts += int(bool((contact.abs() > 1e-3).any()))
        env.step(_actions(env, forces))
        ref.step(actions)
        pos, vel = _mpe2_state(world)
        gap_pos = max(gap_pos, float(np.abs(env.positions[0].numpy() - pos).max()))
        gap_vel = max(gap_vel, float(np.abs(env.velocities[0].numpy() - vel).max()))
    return gap_pos, gap_vel, contacts


@pytest.mark.parametrize("reward", ["noncom", "case1"])
@pytest.mark.parametrize("seed", range(6))
def test_each_step_matches_mpe2(seed: int, reward: str) -> None:
    """From mpe2's state each step, one step of ours lands where mpe2's does (float32 rounding)."""
    gap_pos, gap_vel, _ = _run(seed, reward, resync=True)
    assert gap_pos < 1e-6 and gap_vel < 1e-5, (gap_pos, gap_vel)


@pytest.mark.parametrize("seed", range(6))
def test_trajectories_match_mpe2(seed: int) -> None:
    """A whole 50-step episode run free from the same initial state and forces stays on mpe2's path."""
    gap_pos, gap_vel, _ = _run(seed, "noncom", resync=False)
    assert gap_pos < 1e-3 and gap_vel < 1e-2, (gap_pos, gap_vel)


def test_the_reference_runs_exercise_contacts() -> None:
    assert sum(_run(seed, "noncom", resync=True)[2] for seed in range(6)) > 0


def test_contact_force_matches_the_formula() -> None:
    """Two overlapping discs: force = contact_force * k * softplus(-(dist - dmin) / k) along the centre line."""
    pos = torch.tensor([[0.0, 0.1], [0.0, 0.0]]).view(2, 2, 1)  # x, y of two entities, one game
    size = torch.tensor([0.075, 0.05])
    force = physics.contact_forces(pos, size, physics.contact_pairs(2, 0), 100.0, 1e-3)[:, :, 0]
    dist, dmin, k = 0.1, 0.125, 1e-3
    magnitude = 100.0 * k * np.logaddexp(0.0, -(dist - dmin) / k)
    np.testing.assert_allclose(force.numpy(), [[-magnitude, magnitude], [0.0, 0.0]], rtol=1e-5)


def test_obstacles_push_but_do_not_move() -> None:
    env = LeaderFollowerEnv({"num_obstacles": 1}, curriculum=0, num_envs=1, seed=0)
    env.reset()
    start = env.positions[0, -1].clone()
    for _ in range(20):
        env.step(env.rand_action())
    assert torch.equal(env.positions[0, -1], start)
    assert torch.equal(env.velocities[0, -1], torch.zeros(2))


def test_mpe_integrator_moves_with_the_new_velocity() -> None:
    """The original MPE order: v' = v(1 - damping) + F/m dt, capped; p' = p + v' dt."""
    pos, vel = torch.zeros(2, 1, 1), torch.tensor([0.5, 0.0]).view(2, 1, 1)
    force = torch.tensor([3.0, 4.0]).view(2, 1, 1)
    one = torch.ones(1, 1)
    new_pos, new_vel = physics.integrate(pos, vel, force, one, one, 0.25, 0.1, position_first=False)
    expected_vel = torch.tensor([0.5 * 0.75 + 0.3, 0.4])
    assert torch.allclose(new_vel.flatten(), expected_vel)
    assert torch.allclose(new_pos.flatten(), expected_vel * 0.1)
    capped_pos, capped_vel = physics.integrate(pos, vel, 100 * force, one, one, 0.25, 0.1, position_first=False)
    assert torch.allclose(physics.norm(capped_vel), torch.ones(1, 1))
    first_pos, _ = physics.integrate(pos, vel, force, one, one, 0.25, 0.1, position_first=True)
    assert torch.allclose(first_pos.flatten(), torch.tensor([0.05, 0.0]))
    assert capped_pos.abs().max() <= 0.1 + 1e-6
