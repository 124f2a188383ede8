"""MADDPG's round (issue 25) against the round it replaced (tests/reference_round.py) on fixed batches: the same
losses and gradients, and the same weights after updates, up to float reordering (numerics 2: the output layers
run padded to 16 columns, `models.narrow_output`; numerics 3: the critics' one column a dot product in fp32,
`models.dot_output`)."""

import pytest
import reference_round
import torch

from lf_torchrl.training.build import build
from runs import tiny_cfg

# Up to numerics 1, on a 2-core AVX-512 Xeon, both rounds made the same bits, fp32 and bf16, every case below,
# after five updates too. The padded output layers (numerics 2) and the critics' dot product (numerics 3) reorder
# the sums; the tolerances admit that and another machine's blocking: losses and gradients to ~1e-5 relative. After
# five updates each tensor's weights agree to 1e-2 of how far they moved, not element by element: Adam's first
# steps are lr * g / (|g| + 1e-8), so a gradient that cancels to ~1e-9 takes a step its rounding decides (seen,
# numerics 3, shared followers, AVX2 EPYC: -2.24e-9 against -1.99e-9 in a critic's first layer, its grads otherwise
# 1e-7 of their scale apart; 1.6e-3 of the movement after five updates, the other cases ~1e-6).
CASES = {
    "maddpg": [],
    "iddpg": ["algo=iddpg"],
    "shared": ["algo.share_follower_params=true"],
    "noncom": ["reward=noncom"],
}


def _pair(*overrides: str):
    """Two identical MADDPG learners of two seeds (weights, generators) and a batch [2, 256] of their games."""
    cfg = tiny_cfg("experiment.seeds=2", "experiment.num_envs=64", "algo.hidden=[64,64]", *overrides)
    a, b = build(cfg), build(cfg)
    with torch.no_grad():
        td = a.env.rollout(4, a.algorithm.policy, break_when_any_done=False)
    for g_a, g_b in zip(a.algorithm.generators, b.algorithm.generators, strict=True):
        g_b.set_state(g_a.get_state())  # the rollout drew exploration noise from a's generators only
    return a.algorithm, b.algorithm, td.select(*a.transitions.keys).reshape(2, -1)


def _grads(loss, out) -> list[torch.Tensor]:
    params = loss.critic_parameters() + loss.actor_parameters()
    return list(torch.autograd.grad(out["loss_critic"] + out["loss_actor"], params))


@pytest.mark.parametrize("case", list(CASES))
def test_losses_and_gradients_equal_the_old_rounds(case: str) -> None:
    new, old, batch = _pair(*CASES[case])
    got, want = new.loss(batch), reference_round.losses(old.loss, batch)
    for key in ("critic_loss_per_agent", "actor_loss_per_agent"):
        torch.testing.assert_close(got[key], want[key], rtol=1e-5, atol=1e-6)
    for g_new, g_old in zip(_grads(new.loss, got), _grads(old.loss, want), strict=True):
        assert g_old.abs().sum() > 0
        torch.testing.assert_close(g_new, g_old, rtol=1e-4, atol=1e-6)


@pytest.mark.parametrize("case", list(CASES))
def test_updates_equal_the_old_rounds(case: str) -> None:
    """Clip, Adam and the soft update too: five updates from the same start end at the same weights and targets."""
    new, old, batch = _pair(*CASES[case])
    start = {k: v.clone() for k, v in new.loss.state_dict().items()}
    for _ in range(5):
        new.update(batch)
        reference_round.update(old, batch)
    got, want = new.loss.state_dict(), old.loss.state_dict()
    for key, value in want.items():
        moved = (value - start[key]).norm()
        assert moved > 0, key  # every tensor moved (targets included)
        assert (got[key] - value).norm() < 1e-2 * moved, key


def test_bf16_losses_and_gradients_equal_the_old_rounds() -> None:
    new, old, batch = _pair("algo.precision=bf16")
    got, want = new.loss(batch), reference_round.losses(old.loss, batch)
    for key in ("critic_loss_per_agent", "actor_loss_per_agent"):
        torch.testing.assert_close(got[key], want[key], rtol=1e-3, atol=1e-4)  # one bf16 rounding (~4e-3) apart
    for g_new, g_old in zip(_grads(new.loss, got), _grads(old.loss, want), strict=True):
        torch.testing.assert_close(g_new, g_old, rtol=1e-2, atol=1e-3)
