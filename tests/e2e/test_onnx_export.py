"""`exported/policy.onnx`: written by `decentral train`, and onnxruntime reproduces the PyTorch policy on the
observations of a recorded episode (actions and hidden state to 1e-5).

The decentral policy is the session's `tiny_run` (trained with export on, hips first then all); the MLP baseline
trains here, in this process.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from conftest import TINY, run_cli
from tensordict import TensorDict

onnx = pytest.importorskip("onnx")
ort = pytest.importorskip("onnxruntime")

from decentral.assembly.policy import load_trained_policy  # noqa: E402
from envs.joint_walker import AGENTS, parallel_env  # noqa: E402



def train_tiny_mlp(folder: Path) -> Path:
    """2 iterations of the MLP baseline, exported (one agent: it learns all joints from the start)."""
    run = folder / "mlp"
    result = run_cli("train", "--config", "configs/default.yaml", "--run-dir", run, *TINY,
                     "--set", "brain.controller=mlp", "--set", "run.iterations=2", "--set", "run.export=true",
                     "--set", "schedule.phases=[{start_iteration: 0, learn: [all]}]")
    assert result.returncode == 0, result.stderr
    return run


def record_episode(run: Path, seed: int = 3) -> tuple[list[dict], np.ndarray, np.ndarray]:
    """Observations of one episode under the PyTorch actor the export was made from (the last checkpoint, not
    best.pt), with its action means and hidden states."""
    policy = load_trained_policy(run, "latest")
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


def test_decentral_policy_onnx_matches_pytorch_on_a_recorded_episode(tiny_run):
    run = tiny_run
    path = run / "exported" / "policy.onnx"
    assert path.is_file() and (run / "exported" / "policy.pt").is_file()
    model = onnx.load(str(path))
    onnx.checker.check_model(model)
    meta = {p.key: parse(p.value) for p in model.metadata_props}
    assert meta["agents"] == list(AGENTS) and meta["inputs"] == ["obs", "hidden"]
    assert meta["outputs"] == ["actions", "hidden_out"] and meta["hidden_init"] == "zeros"

    layout = meta["observation_layout"]  # enough to build `obs` from plain gymnasium observations
    assert [len(layout["agent_entries"][a]) for a in AGENTS] == meta["obs_dims"]
    from envs.joint_walker.spec import JointWalkerSpec

    spec = JointWalkerSpec(1, False)
    gym_obs = np.random.default_rng(0).normal(size=24).astype(np.float32)
    built = np.concatenate([gym_obs[layout["agent_entries"][a]] for a in AGENTS])
    np.testing.assert_array_equal(built, np.concatenate([spec.split_observation(gym_obs)[a] for a in AGENTS]))
    assert layout["phase_in_obs"] is False and layout["cycle_length"] > 1

    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    assert [i.name for i in session.get_inputs()] == ["obs", "hidden"]
    assert [o.name for o in session.get_outputs()] == ["actions", "hidden_out"]
    assert session.get_inputs()[0].shape == ["batch", sum(meta["obs_dims"])]

    check_replays_episode(run, session, meta["hidden_size"])


def check_replays_episode(run: Path, session, hidden_size: int) -> None:
    """onnxruntime, fed the observations of a recorded episode, gives the PyTorch actor's actions and states."""
    observations, means, hidden = record_episode(run)
    assert len(observations) > 20  # a real episode, not a single step
    h = np.zeros((1, hidden_size), dtype=np.float32)
    onnx_actions, onnx_hidden = [], []
    for step in observations:
        obs = np.concatenate([step[a] for a in AGENTS], axis=1).astype(np.float32)
        actions, h = session.run(["actions", "hidden_out"], {"obs": obs, "hidden": h})
        onnx_actions.append(actions[0])
        onnx_hidden.append(h[0])
    np.testing.assert_allclose(np.array(onnx_actions), means, atol=1e-5, rtol=0)
    np.testing.assert_allclose(np.array(onnx_hidden), hidden, atol=1e-5, rtol=0)
    assert np.abs(np.diff(means, axis=0)).max() > 1e-3  # the actions vary, so the check means something


def test_bilateral_policy_onnx_matches_pytorch(tmp_path):
    """The export of a bilateral controller (shared networks, tied edges) against its untied evaluation copy."""
    run = tmp_path / "bilateral"
    result = run_cli("train", "--config", "configs/bilateral.yaml", "--run-dir", run, *TINY,
                     "--set", "run.iterations=2", "--set", "run.export=true")
    assert result.returncode == 0, result.stderr
    session = ort.InferenceSession(str(run / "exported" / "policy.onnx"), providers=["CPUExecutionProvider"])
    meta = {p.key: parse(p.value) for p in onnx.load(str(run / "exported" / "policy.onnx")).metadata_props}
    check_replays_episode(run, session, meta["hidden_size"])


def test_mlp_baseline_policy_onnx_matches_pytorch(tmp_path):
    run = train_tiny_mlp(tmp_path)
    session = ort.InferenceSession(str(run / "exported" / "policy.onnx"), providers=["CPUExecutionProvider"])
    assert [i.name for i in session.get_inputs()] == ["obs"]
    assert [o.name for o in session.get_outputs()] == ["actions"]
    observations, means, _ = record_episode(run)
    states = np.concatenate([step["state"] for step in observations]).astype(np.float32)
    (actions,) = session.run(["actions"], {"obs": states})  # no state: the whole episode as one batch
    np.testing.assert_allclose(actions, means, atol=1e-5, rtol=0)
