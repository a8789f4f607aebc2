"""`exported/policy.onnx`: written by `decentral train`, and onnxruntime reproduces the PyTorch policy on the
observations of a recorded episode (actions and hidden state to 1e-5)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from tensordict import TensorDict

onnx = pytest.importorskip("onnx")
ort = pytest.importorskip("onnxruntime")

from decentral.evaluation.policy import load_trained_policy  # noqa: E402
from envs.joint_walker import AGENTS, parallel_env  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
TINY_CONFIG = """\
brain: {{controller: {controller}}}
env: {{num_envs: 4, max_cycles: 150}}
ppo: {{num_steps_per_env: 16, num_mini_batches: 2, num_learning_epochs: 1}}
schedule:
  phases: [{{start_iteration: 0, learn: [hip]}}, {{start_iteration: 1, learn: [all]}}]
run: {{iterations: 2, save_interval: 1, progress: false}}
"""


def train_tiny(folder: Path, controller: str) -> Path:
    config = folder / f"{controller}.yaml"
    text = TINY_CONFIG.format(controller=controller)
    if controller == "mlp":  # one agent: a per-joint schedule is refused for it
        text = text.replace("learn: [hip]}, {start_iteration: 1, learn: [all]}", "learn: [all]}")
    config.write_text(text)
    run = folder / controller
    result = subprocess.run([sys.executable, "-m", "decentral.cli", "train", "--config", str(config),
                             "--run-dir", str(run)], cwd=REPO, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    return run


def record_episode(run: Path, seed: int = 3) -> tuple[list[dict], np.ndarray, np.ndarray]:
    """Observations of one episode under the PyTorch actor, with its action means and hidden states."""
    policy = load_trained_policy(run)
    env = parallel_env(max_cycles=policy.config.env.max_cycles, neighbourhood_k=policy.config.env.neighbourhood_k)
    obs, _ = env.reset(seed=seed)
    policy.reset()
    observations, means, hidden = [], [], []
    with torch.no_grad():
        while env.agents:
            groups = {a: torch.as_tensor(obs[a]).reshape(1, -1) for a in AGENTS}
            groups["state"] = torch.as_tensor(env.state()).reshape(1, -1)
            observations.append({k: v.numpy().copy() for k, v in groups.items()})
            mean = policy.actor(TensorDict(groups, batch_size=[1])).numpy()[0]
            means.append(mean)
            state = getattr(policy.actor, "hidden_state", None)
            hidden.append(state[0, 0].numpy().copy() if state is not None else np.zeros(0))
            obs, *_ = env.step({a: np.clip(mean[i : i + 1], -1, 1) for i, a in enumerate(AGENTS)})
    env.close()
    return observations, np.array(means), np.array(hidden)


def parse(value: str):
    """metadata_props values: JSON for lists and numbers, plain text for names."""
    try:
        return json.loads(value)
    except ValueError:
        return value


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("onnx")


def test_decentral_policy_onnx_matches_pytorch_on_a_recorded_episode(runs):
    run = train_tiny(runs, "decentral")
    path = run / "exported" / "policy.onnx"
    assert path.is_file() and (run / "exported" / "policy.pt").is_file()
    model = onnx.load(str(path))
    onnx.checker.check_model(model)
    meta = {p.key: parse(p.value) for p in model.metadata_props}
    assert meta["agents"] == list(AGENTS) and meta["inputs"] == ["obs", "hidden"]
    assert meta["outputs"] == ["actions", "hidden_out"] and meta["hidden_init"] == "zeros"

    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    assert [i.name for i in session.get_inputs()] == ["obs", "hidden"]
    assert [o.name for o in session.get_outputs()] == ["actions", "hidden_out"]
    assert session.get_inputs()[0].shape == ["batch", sum(meta["obs_dims"])]

    observations, means, hidden = record_episode(run)
    assert len(observations) > 20  # a real episode, not a single step
    h = np.zeros((1, meta["hidden_size"]), dtype=np.float32)
    onnx_actions, onnx_hidden = [], []
    for step in observations:
        obs = np.concatenate([step[a] for a in AGENTS], axis=1).astype(np.float32)
        actions, h = session.run(["actions", "hidden_out"], {"obs": obs, "hidden": h})
        onnx_actions.append(actions[0])
        onnx_hidden.append(h[0])
    np.testing.assert_allclose(np.array(onnx_actions), means, atol=1e-5, rtol=0)
    np.testing.assert_allclose(np.array(onnx_hidden), hidden, atol=1e-5, rtol=0)
    assert np.abs(np.diff(means, axis=0)).max() > 1e-3  # the actions vary, so the check means something


def test_mlp_baseline_policy_onnx_matches_pytorch(runs):
    run = train_tiny(runs, "mlp")
    session = ort.InferenceSession(str(run / "exported" / "policy.onnx"), providers=["CPUExecutionProvider"])
    assert [i.name for i in session.get_inputs()] == ["obs"]
    assert [o.name for o in session.get_outputs()] == ["actions"]
    observations, means, _ = record_episode(run)
    states = np.concatenate([step["state"] for step in observations]).astype(np.float32)
    (actions,) = session.run(["actions"], {"obs": states})  # no state: the whole episode as one batch
    np.testing.assert_allclose(actions, means, atol=1e-5, rtol=0)
