"""MASAC / ISAC checked with numbers: the tanh-Gaussian's log-prob against TorchRL's, the exact expectation over the
7 commands against seven critic passes, the soft target and the temperatures' gradients by hand, and the policy's
samples against its distributions."""

import math

import pytest
import torch
from omegaconf import OmegaConf
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import TanhNormal

from lf_torchrl.algorithms import ALGORITHMS
from lf_torchrl.algorithms.masac import MASAC, Heads, MASACConfig
from lf_torchrl.algorithms.networks import FORCE, joint_action, joint_obs, padded_obs
from lf_torchrl.env.leader_follower import N_COMMANDS, LeaderFollowerEnv

B = 16


def _algo(name: str = "masac", reward: str = "case2", seeds: tuple[int, ...] = (0,)):
    cfg = OmegaConf.structured(MASACConfig(name=name, centralised=name == "masac", hidden=[16, 16]))
    env = LeaderFollowerEnv(reward=reward, num_envs=B * len(seeds), seed=list(seeds))
    algo = ALGORITHMS[name](cfg, env, list(seeds))
    with torch.no_grad():
        td = env.step(algo.policy(env.reset()))
    return algo, env, td.reshape(len(seeds), B)


def test_the_force_log_prob_is_torchrls_tanh_normal() -> None:
    torch.manual_seed(0)
    raw = torch.randn(4, 8, 2 * FORCE + N_COMMANDS) * 0.5  # one seed, 4 agents, 8 rows: std ~0.1-0.5
    heads = Heads.of(raw, 4)
    force, log_prob = heads.force([torch.Generator().manual_seed(1)])
    reference = TanhNormal(heads.mean, heads.std, low=-1.0, high=1.0, safe_tanh=False)
    expected = reference.log_prob(force.clamp(-1 + 1e-6, 1 - 1e-6)).squeeze(-1)
    # TorchRL inverts tanh from the squashed value: equal to float precision away from the bounds
    inside = force.abs().amax(-1) < 0.999
    assert inside.float().mean() > 0.9
    torch.testing.assert_close(log_prob[inside], expected[inside], atol=2e-3, rtol=1e-4)


@pytest.mark.parametrize("name", ["masac", "isac"])
def test_the_value_under_each_command_is_seven_critic_passes(name: str) -> None:
    algo, _, td = _algo(name)
    loss, A = algo.loss, algo.layout.n_agents
    obs = padded_obs(td, algo.layout)
    inputs = joint_obs(td) if loss.centralised else obs
    force = torch.rand(1, A, B, FORCE) * 2 - 1
    zero = torch.zeros(1, B, N_COMMANDS)
    base = loss._critic_actions(loss._joint(force, zero).unsqueeze(1).expand(-1, A, -1, -1))
    with torch.no_grad():
        observed = loss.critic.observe(inputs, None)
        q7 = loss.critic.per_command(observed, base, loss.command_columns, loss.sees_command)  # [A, 7, B, 1]
        for c in range(N_COMMANDS):
            one_hot = torch.nn.functional.one_hot(torch.full((1, B), c), N_COMMANDS).float()
            actions = loss._critic_actions(loss._joint(force, one_hot).unsqueeze(1).expand(-1, A, -1, -1))
            q, _ = loss.critic(observed, actions)
            sees = loss.sees_command.view(-1, 1, 1)
            expected = torch.where(sees, q, loss.critic(observed, base)[0])  # a critic blind to it: no command
            torch.testing.assert_close(q7[:, c], expected, atol=1e-5, rtol=1e-5)
    if name == "isac":  # a follower's own critic does not see the command: one value, seven times
        assert torch.equal(q7[1:, 0], q7[1:, 3]) and not torch.equal(q7[0, 0], q7[0, 3])


def test_the_soft_target_and_the_temperatures_gradients_by_hand() -> None:
    algo, _, td = _algo("masac")
    loss, A = algo.loss, algo.layout.n_agents
    with torch.no_grad():
        loss.log_alpha_force.fill_(math.log(0.3))
        loss.log_alpha_command.fill_(math.log(0.2))
    gens_state = [g.get_state() for g in algo.generators]
    out = loss(td, algo.autocast)
    # the command temperature's gradient is H(pi_c) - H_c, the force one's -(log pi_f + H_f), averaged
    g_force, g_command = torch.autograd.grad(out["loss"], [loss.log_alpha_force, loss.log_alpha_command])
    target_c = 0.5 * math.log(N_COMMANDS)
    torch.testing.assert_close(g_command, out["entropy_command"] - target_c)
    assert g_force.shape == (A,) and torch.isfinite(g_force).all()

    # the target by hand: the same draws (generators rewound), a loop over the commands
    for g, s in zip(algo.generators, gens_state, strict=True):
        g.set_state(s)
    with torch.no_grad():
        nxt = Heads.of(loss.actor(padded_obs(td.get("next"), algo.layout)), A)
        force, log_pf = nxt.force(algo.generators)
        p, log_p = nxt.command()
        observed = loss.target.observe(joint_obs(td.get("next")), None)
        v = torch.zeros(1, A, B)
        for c in range(N_COMMANDS):
            one_hot = torch.nn.functional.one_hot(torch.full((1, B), c), N_COMMANDS).float()
            actions = loss._critic_actions(loss._joint(force, one_hot).unsqueeze(1).expand(-1, A, -1, -1))
            q = loss.target(observed, actions)[0].view(1, A, B)
            v += p[..., c].unsqueeze(1) * q
        v -= 0.3 * log_pf
        v[:, 0] -= 0.2 * (p * log_p).sum(-1)
        rewards = torch.cat([td.get(("next", "leader", "reward")), td.get(("next", "followers", "reward"))], -2)
        y = rewards.squeeze(-1).transpose(1, 2) + 0.95 * v  # [1, A, B]
        buffer = joint_action(td, True).unsqueeze(1).expand(-1, A, -1, -1)
        _, qs = loss.critic(loss.critic.observe(joint_obs(td), None), loss._critic_actions(buffer))
        critic_loss = sum((q.view(1, A, B) - y).pow(2).mean(-1) for q in qs).flatten()
    torch.testing.assert_close(out["critic_loss_per_agent"], critic_loss, atol=1e-4, rtol=1e-5)


def test_the_actor_loss_reaches_the_leaders_command_logits_without_sampling() -> None:
    algo, _, td = _algo("masac")
    loss = algo.loss
    out = loss(td, algo.autocast)
    last = loss.actor.net.weights[-1]  # the output layer, [agents, hidden, out]
    (last_w,) = torch.autograd.grad(out["loss"], [last])  # only the actor loss reaches the actors
    last_w = last_w.view(1, 4, 16, -1)  # [seeds, agents, hidden, out]
    command_cols = slice(2 * FORCE, 2 * FORCE + N_COMMANDS)
    assert last_w[0, 0, :, command_cols].abs().sum() > 0  # the leader's command logits learn from Q
    assert last_w[0, 1:, :, command_cols].abs().sum() == 0  # a follower has no command


def test_the_policy_samples_its_distributions_and_plays_their_modes() -> None:
    algo, env, _ = _algo("masac", seeds=(0,))
    td = env.reset()
    heads = Heads.of(algo.policy.actors(padded_obs(td, algo.layout, 1)), algo.layout.n_agents)
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        greedy = algo.policy(td.clone())
    torch.testing.assert_close(greedy["followers", "action"], torch.tanh(heads.mean[0, 1:]).transpose(0, 1))
    assert torch.equal(greedy["leader", "command"].argmax(-1).squeeze(-1), heads.logits[0].argmax(-1))
    counts = torch.zeros(B, N_COMMANDS)
    for _ in range(400):
        counts += algo.policy(td.clone())["leader", "command"].squeeze(1)
    p, _ = heads.command()
    assert (counts / 400 - p[0]).abs().max() < 0.1  # 400 draws a game: within ~4 standard errors


def test_isac_refuses_the_centralised_flag_and_masac_a_bad_temperature(tmp_path) -> None:
    from lf_torchrl.training.loop import run
    from runs import tiny_cfg

    with pytest.raises(ValueError, match=r"algo\.centralised=True contradicts algo\.name=isac: algo=masac"):
        run(tiny_cfg("algo=isac", "algo.centralised=true"), tmp_path / "a")
    with pytest.raises(ValueError, match=r"algo\.alpha_init=0\.0 is not allowed"):
        run(tiny_cfg("algo=masac", "algo.alpha_init=0.0"), tmp_path / "b")
    assert MASAC.centralised and not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
