"""The GPU path: every test runs on each available device (the CPU always, CUDA where there is one)."""

from pathlib import Path

import pytest
import torch

from lf_torchrl.env.leader_follower import LeaderFollowerEnv
from lf_torchrl.evaluation.evaluate import evaluate_run
from lf_torchrl.training import checkpoint
from lf_torchrl.training.loop import run
from runs import tiny_cfg

DEVICES = ["cpu"] + (["cuda"] if torch.cuda.is_available() else [])


@pytest.mark.parametrize("device", DEVICES)
def test_env_on_the_device_equals_the_env_on_the_cpu(device: str) -> None:
    """From the same state, the same actions: positions agree to 1e-5 over a whole episode (float32
    kernels differ in the last bits between devices; contacts amplify that only slowly)."""
    envs = [LeaderFollowerEnv(reward="case2", num_envs=64, seed=5, device=d) for d in ("cpu", device)]
    envs[0].reset()
    envs[1].load_game_state(envs[0].game_state())  # the CPU's games on the device (its generator reseeded)
    td = envs[0].observe()
    gen = torch.Generator().manual_seed(0)
    for _ in range(envs[0].cfg.max_steps):  # no reset inside: resets draw from each device's own generator
        action = envs[0].rand_action(td)
        action["leader", "action"] = torch.rand(64, 1, 2, generator=gen) * 2 - 1
        action["followers", "action"] = torch.rand(64, 3, 2, generator=gen) * 2 - 1
        td = envs[0].step(action)["next"]
        out = envs[1].step(action.to(device))["next"]
        assert torch.allclose(envs[0].positions, envs[1].positions.cpu(), atol=1e-5)
        assert torch.allclose(td["followers", "observation"], out["followers", "observation"].cpu(), atol=1e-5)


@pytest.mark.parametrize("device", DEVICES)
def test_a_run_on_the_device_resumes_and_evaluates_on_the_cpu(tmp_path: Path, device: str) -> None:
    cut = tmp_path / "cut"
    assert run(tiny_cfg(f"device={device}", "experiment.stop_after_batches=4"), cut) is None
    assert checkpoint.load(cut / "checkpoint.pt")["config"]["device"] == device
    summary = run(tiny_cfg("device=cpu", f"resume={cut}"), tmp_path / "ignored")  # continued on the CPU
    assert summary["episodes"] == 16
    result = evaluate_run(cut, episodes=20)
    assert result["trained"]["episodes"] == 20 and result["trained_episodes"] == 16
