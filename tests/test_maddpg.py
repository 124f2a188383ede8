"""The MADDPG loss's semantics, checked with numbers: who gets which gradient, and from which actions."""

import re
from unittest import mock

import pytest
import torch

from lf_torchrl.algorithms import networks as models
from lf_torchrl.algorithms.maddpg_loss import MADDPGLoss
from lf_torchrl.algorithms.networks import (
    Actors,
    AgentEnsemble,
    Critics,
    JointLayout,
    Policy,
    act,
    clip_grad_norm_per_agent,
)
from lf_torchrl.env.leader_follower import LeaderFollowerEnv

B = 32


def _setup(centralised: bool = True, reward: str = "case1", share: bool = False):
    torch.manual_seed(0)
    env = LeaderFollowerEnv(reward=reward, num_envs=B, seed=0)
    layout = JointLayout.of(env)
    actors = Actors(layout, (16, 16), share)
    critics = Critics(layout, (16, 16), centralised, share)
    loss = MADDPGLoss(actors, critics, centralised=centralised)
    policy = Policy(actors, env.commands, noise_std=0.1, gumbel_tau=1.0)
    with torch.no_grad():
        td = env.step(policy(env.reset()))
    return env, layout, loss, td


def _actor_grads(loss: MADDPGLoss, objective: torch.Tensor) -> list[torch.Tensor]:
    params = loss.actor_parameters()
    grads = torch.autograd.grad(objective, params, allow_unused=True)
    return [torch.zeros_like(p) if g is None else g for p, g in zip(params, grads, strict=True)]


def test_layout_is_the_papers_107_wide_critic_input() -> None:
    _, layout, _, _ = _setup()
    assert layout.joint_obs == 20 + 3 * 24 and layout.joint_act == 2 + 7 + 3 * 2
    assert layout.joint_obs + layout.joint_act == 107


@pytest.mark.parametrize("agent", range(4))
def test_actor_gradient_of_agent_i_reaches_only_actor_i(agent: int) -> None:
    _, _, loss, td = _setup()
    out = loss(td)
    for grad in _actor_grads(loss, out["actor_loss_per_agent"][agent]):
        per_slot = grad.flatten(1).abs().sum(1)  # [agents]
        assert per_slot[agent] > 0
        assert torch.all(per_slot[torch.arange(4) != agent] == 0)


def test_actor_loss_uses_other_agents_actions_from_the_batch() -> None:
    _, _, loss, td = _setup()
    base = loss(td)["actor_loss_per_agent"].detach()
    torch.manual_seed(1)  # the Gumbel draw of the leader's fresh command, held fixed below
    base = loss(td)["actor_loss_per_agent"].detach()
    changed = td.clone()
    changed["followers", "action"][:, 0] = -changed["followers", "action"][:, 0]  # follower 0's stored action
    torch.manual_seed(1)
    after = loss(changed)["actor_loss_per_agent"].detach()
    assert after[1] == pytest.approx(base[1].item())  # follower 0 uses its own fresh action, not the stored one
    assert (after[[0, 2, 3]] - base[[0, 2, 3]]).abs().min() > 0  # the others see follower 0's stored action


def test_td_target_uses_the_target_actors() -> None:
    _, _, loss, td = _setup()
    torch.manual_seed(2)
    base = loss(td)["critic_loss_per_agent"].detach()
    with torch.no_grad():
        for p in loss.actor_parameters():
            p.add_(0.5)  # the online actors change ...
    torch.manual_seed(2)
    assert torch.equal(loss(td)["critic_loss_per_agent"].detach(), base)  # ... the critic loss does not
    with torch.no_grad():
        for p in loss.target_actor_params.values(True, True):
            if not p.is_floating_point():
                continue
            p.add_(0.5)
    torch.manual_seed(2)
    assert (loss(td)["critic_loss_per_agent"].detach() - base).abs().min() > 0


def test_critic_target_by_hand() -> None:
    """L_Q = mean (Q(o, a) - (r + gamma Q'(o', mu'(o'))))^2, recomputed from the modules directly."""
    _, layout, loss, td = _setup(reward="noncom")  # no command: the target actions are deterministic
    gamma = loss.gamma
    from lf_torchrl.algorithms.networks import joint_action, joint_obs, padded_obs

    with torch.no_grad():
        with loss.target_actor_params.to_module(loss.actor):
            next_forces = torch.tanh(loss.actor(padded_obs(td["next"], layout))[..., :2])  # [A, B, 2]
        next_joint = torch.cat([next_forces[a] for a in range(4)], -1)
        x_next = torch.cat([joint_obs(td["next"]), next_joint], -1).expand(4, -1, -1)
        x = torch.cat([joint_obs(td), joint_action(td, False)], -1).expand(4, -1, -1)

        def mlp(params, x):  # the critic as a plain MLP over [o, a], from its stacked weights
            w = [params["net", "weights", str(i)] for i in range(3)]
            b = [params["net", "biases", str(i)] for i in range(3)]
            h = torch.relu(torch.bmm(x, w[0]) + b[0])
            return torch.bmm(torch.relu(torch.bmm(h, w[1]) + b[1]), w[2]) + b[2]

        q_next = mlp(loss.target_critic_params, x_next)
        q = mlp(loss.critic_params, x)
        r = torch.cat([td["next", "leader", "reward"], td["next", "followers", "reward"]], 1).transpose(0, 1)
        expected = (q - (r + gamma * q_next)).pow(2).mean((1, 2))
    assert torch.allclose(loss(td)["critic_loss_per_agent"].detach(), expected, rtol=1e-5)


def test_gumbel_straight_through_is_hard_forward_and_soft_backward() -> None:
    _, layout, _, _ = _setup()
    raw = torch.randn(4, B, layout.max_act, requires_grad=True)
    command = act(raw, layout, "train", 0.0, 1.0)[0][:, 2:9]  # [M, B, joint]: the leader's command
    assert torch.equal(command.sum(-1), torch.ones(B)) and set(command.unique().tolist()) == {0.0, 1.0}
    (command * torch.arange(7.0)).sum().backward()
    assert raw.grad[0, :, 2:9].abs().sum() > 0
    greedy = act(raw.detach(), layout, "greedy", 0.0, 1.0)[0][:, 2:9]
    assert torch.equal(greedy.argmax(-1), raw[0, :, 2:9].argmax(-1))


def test_iddpg_critics_see_only_their_own_inputs() -> None:
    _, _, loss, td = _setup(centralised=False)
    torch.manual_seed(3)
    base = loss(td)["critic_loss_per_agent"].detach()
    changed = td.clone()
    changed["followers", "observation"][:, 1] += 1.0  # follower 1's observation
    changed["followers", "action"][:, 1] *= -1.0  # and its action
    torch.manual_seed(3)
    after = loss(changed)["critic_loss_per_agent"].detach()
    assert torch.equal(after[[0, 1, 3]], base[[0, 1, 3]]) and after[2] != base[2]
    maddpg = _setup(centralised=True)[2]
    torch.manual_seed(3)
    central_base = maddpg(td)["critic_loss_per_agent"].detach()
    torch.manual_seed(3)
    assert (maddpg(changed)["critic_loss_per_agent"].detach() - central_base).abs().min() > 0


def test_ensemble_matches_separate_linear_layers() -> None:
    torch.manual_seed(0)
    net = AgentEnsemble([0, 1, 2], 5, 3, (8,))
    x = torch.randn(3, 10, 5)
    for a in range(3):
        h = torch.relu(x[a] @ net.weights[0][a] + net.biases[0][a])
        assert torch.allclose(net(x)[a], h @ net.weights[1][a] + net.biases[1][a], atol=1e-6)


@pytest.mark.parametrize("precision", ["fp32", "bf16"])
@pytest.mark.parametrize("out", [1, 7, 16])
@pytest.mark.parametrize("dot", [False, True], ids=["plain", "dot_output"])
def test_a_narrow_output_layer_runs_padded_with_the_plain_layers_values_and_gradients(
    out: int, precision: str, dot: bool
) -> None:
    """An ensemble whose output is narrower than `models.NARROW` runs it padded (`narrow_output`); with `dot_output`
    (the critics', MADDPG numerics 3) a one-column layer runs in fp32 as a dot product (`models.dot_output`), in
    bf16 padded (numerics 2's bits). Either way: the values and the gradients of the plain product, here against a
    hand-written plain forward."""
    torch.manual_seed(0)
    net = AgentEnsemble([0, 1, 2, 3], 24, out, (64,), dot_output=dot)
    x = torch.randn(4, 50, 24)
    with (
        torch.autocast("cpu", dtype=torch.bfloat16, enabled=precision == "bf16"),
        mock.patch.object(models, "narrow_output", wraps=models.narrow_output) as padded,
        mock.patch.object(models, "dot_output", wraps=models.dot_output) as dotted,
    ):
        y = net(x)
        h = torch.baddbmm(net.biases[0], x, net.weights[0]).relu()
        plain = torch.baddbmm(net.biases[1], h, net.weights[1])
    as_dot = dot and out == 1 and precision == "fp32"
    assert (dotted.call_count, padded.call_count) == (as_dot, out < models.NARROW and not as_dot)
    assert y.shape == plain.shape == (4, 50, out)
    tol = {"rtol": 1e-5, "atol": 1e-5} if precision == "fp32" else {"rtol": 1e-2, "atol": 1e-2}  # bf16: 8 bits
    torch.testing.assert_close(y, plain, **tol)
    dy = torch.randn_like(y)
    params = (net.weights[1], net.biases[1], net.weights[0])
    for got, want in zip(torch.autograd.grad(y, params, dy), torch.autograd.grad(plain, params, dy), strict=True):
        assert want.abs().sum() > 0
        torch.testing.assert_close(got, want, rtol=1e-5 if precision == "fp32" else 1e-2, atol=1e-4)


def test_the_critics_and_only_they_run_their_one_column_as_a_dot_product() -> None:
    layout = JointLayout(obs_dims=(6, 8, 8), act_dims=(4, 2, 2))
    assert Critics(layout, (16,), centralised=True, share_follower_params=False).net.dot_output
    assert not Actors(layout, (16,), share_follower_params=False).net.dot_output


@pytest.mark.parametrize("precision", ["fp32", "bf16"])
def test_the_shared_input_layer_makes_the_plain_sums_values_and_gradients_bit_for_bit(precision: str) -> None:
    """`shared_input_layer` adds each network's bias while it lays the product out per network, in the product's
    dtype (`_PerNetworkBias`): under bf16 autocast that is bf16, where `h + b` would give fp32. The values (as the
    next matmul reads them) and the gradients of w and b equal the plain expression's, bit for bit."""
    torch.manual_seed(0)
    M, K, B, J, H = 3, 4, 50, 30, 16
    x, a, wa = torch.randn(M, B, J), torch.randn(M * K, B, 5), torch.randn(M * K, 5, H)

    def plain(x, w, b):
        h = torch.bmm(x, w.unflatten(0, (M, K)).transpose(1, 2).reshape(M, J, K * H))
        return h.unflatten(-1, (K, H)).transpose(1, 2).reshape(M * K, -1, H) + b

    results = []
    for layer in (plain, models.shared_input_layer):
        w = torch.randn(M * K, J, H, generator=torch.Generator().manual_seed(1)).requires_grad_()
        b = torch.randn(M * K, 1, H, generator=torch.Generator().manual_seed(2)).requires_grad_()
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=precision == "bf16"):
            observed = layer(x, w, b)
            y = models.relu_(torch.baddbmm(observed, a, wa))  # as the critics read it
        (y.float() ** 2).sum().backward()
        results.append((observed.to(y.dtype), y, w.grad, b.grad))
    assert results[1][0].dtype == (torch.bfloat16 if precision == "bf16" else torch.float32)
    for got, want in zip(results[1], results[0], strict=True):
        assert torch.equal(got, want)


def test_the_bf16_relu_is_torchs_in_values_and_gradient() -> None:
    """`models.relu_` on a bf16 tensor runs on its bits as int16 (`_Bf16ReLU`): the values, the in-place write and
    the gradient of torch's ReLU, on normal numbers, zeros of both signs, infinities and subnormals."""
    special = torch.tensor([0.0, -0.0, float("inf"), float("-inf"), 1e-40, -1e-40, 3.0, -3.0])
    x = torch.cat([special, torch.randn(1000)]).bfloat16()
    ours, theirs = x.clone().requires_grad_(), x.clone().requires_grad_()
    a, b = ours * 1, theirs * 1  # non-leaf, as the ensembles' pre-activations are
    out = models.relu_(a)
    assert out is a and out.dtype == torch.bfloat16
    assert torch.equal(out, torch.relu(b)) and not (out.view(torch.int16) < 0).any()  # no -0.0 left either
    g = torch.randn(x.shape).bfloat16()
    out.backward(g)
    b.relu_().backward(g)
    assert torch.equal(ours.grad, theirs.grad)


def test_shared_follower_params_are_one_network() -> None:
    _, _, loss, td = _setup(share=True)
    assert loss.actor_parameters()[0].shape[0] == 2  # leader, followers
    out = loss(td)
    for grad in _actor_grads(loss, out["actor_loss_per_agent"][2]):
        assert grad[0].abs().sum() == 0 and grad[1].abs().sum() > 0


def test_grad_clip_is_per_agent() -> None:
    w = torch.nn.Parameter(torch.zeros(3, 2))
    w.grad = torch.tensor([[3.0, 4.0], [0.3, 0.4], [0.0, 6.0]])
    norms = clip_grad_norm_per_agent([w], 1.0)
    assert norms[0].tolist() == pytest.approx([5.0, 0.5, 6.0])
    assert w.grad.norm(dim=1).tolist() == pytest.approx([1.0, 0.5, 1.0], abs=1e-5)


def test_td_target_uses_the_target_critics() -> None:
    _, _, loss, td = _setup()
    torch.manual_seed(4)
    base = loss(td)["critic_loss_per_agent"].detach()
    with torch.no_grad():
        for p in loss.target_critic_params.values(True, True):
            if p.is_floating_point():
                p.mul_(1.5)
    torch.manual_seed(4)
    assert (loss(td)["critic_loss_per_agent"].detach() - base).abs().min() > 0


def test_padded_observations_are_each_agents_own_then_zeros() -> None:
    """`padded_obs` writes into uninitialised memory: each agent's row is its observation, then exact zeros to the
    widest, whatever the memory held before (here: NaN, freed just before, so that malloc hands it back)."""
    _, layout, _, td = _setup()
    rows = (B, layout.n_agents, layout.max_obs)
    for _ in range(3):
        del_me = torch.full(rows, float("nan"))
        del del_me
        obs = models.padded_obs(td, layout)  # [A, B, max_obs]
        leader, followers = td["leader", "observation"][:, 0], td["followers", "observation"]
        assert torch.equal(obs[0, :, : leader.shape[-1]], leader)
        assert torch.equal(obs[1:].transpose(0, 1), followers)
        assert (obs[0, :, leader.shape[-1] :] == 0).all() and not obs.isnan().any()


def test_actor_regulariser_by_hand() -> None:
    _, layout, loss, td = _setup(reward="noncom")  # no Gumbel draw: the actor loss is deterministic
    with_reg = loss(td)["actor_loss_per_agent"].detach()
    loss.actor_reg = 0.0
    without = loss(td)["actor_loss_per_agent"].detach()
    from lf_torchrl.algorithms.networks import padded_obs

    with torch.no_grad(), loss.actor_params.to_module(loss.actor):
        raw = loss.actor(padded_obs(td, layout))[..., :2]  # each agent's force pre-activation
    assert torch.allclose(with_reg - without, 1e-3 * raw.pow(2).mean((1, 2)), rtol=1e-4)


def test_one_update_soft_updates_the_targets() -> None:
    """After an update, target = (1 - tau) * old target + tau * new online parameters (tau 0.01)."""
    from lf_torchrl.algorithms import make_algorithm
    from runs import tiny_cfg

    env, _, _, td = _setup()
    algorithm = make_algorithm(tiny_cfg("algo.tau=0.01").algo, env, [0])
    loss = algorithm.loss
    old_target = loss.target_critic_params.clone()
    before = loss.critic_params.clone()
    algorithm.update(td)
    for key, new in loss.critic_params.items(True, True):
        if not new.is_floating_point():
            continue
        assert not torch.equal(new, before[key])  # the critic moved
        expected = 0.99 * old_target[key] + 0.01 * new
        assert torch.allclose(loss.target_critic_params[key], expected, atol=1e-6)


def test_algo_name_picks_the_class_and_a_contradicting_flag_is_refused() -> None:
    from lf_torchrl.algorithms import ALGORITHMS, make_algorithm
    from runs import tiny_cfg

    env = LeaderFollowerEnv(num_envs=2, seed=0)
    assert {"iddpg", "ippo", "maddpg", "mappo"} <= set(ALGORITHMS)
    assert type(make_algorithm(tiny_cfg("algo=iddpg").algo, env, [0])).__name__ == "IDDPG"
    assert not make_algorithm(tiny_cfg("algo=iddpg").algo, env, [0]).loss.centralised
    with pytest.raises(ValueError, match=r"algo\.centralised=False contradicts algo\.name=maddpg"):
        make_algorithm(tiny_cfg("algo.centralised=false").algo, env, [0])
    bad = tiny_cfg()
    bad.algo.name = "mappo9"
    allowed = re.escape(str(tuple(sorted(ALGORITHMS))))
    with pytest.raises(ValueError, match=rf"algo\.name='mappo9' is not allowed: one of {allowed}"):
        make_algorithm(bad.algo, env, [0])


def test_grad_clip_per_tensor() -> None:
    w = torch.nn.Parameter(torch.zeros(2, 2))
    b = torch.nn.Parameter(torch.zeros(2, 1))
    w.grad, b.grad = torch.tensor([[3.0, 4.0], [0.3, 0.4]]), torch.tensor([[12.0], [0.0]])
    clip_grad_norm_per_agent([w, b], 1.0, per_tensor=True)
    assert w.grad.norm(dim=1).tolist() == pytest.approx([1.0, 0.5], abs=1e-5)
    assert b.grad.flatten().tolist() == pytest.approx([1.0, 0.0], abs=1e-5)
