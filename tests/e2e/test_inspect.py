"""`decentral inspect` on a tiny 2-iteration run: files, JSON keys, and the silencing machinery itself."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch

from decentral.evaluation.connectome_weights import initial_union, spearman
from decentral.evaluation.inspection import readouts
from decentral.evaluation.network_trace import record_episode, silenced
from decentral.assembly.policy import load_trained_policy
from decentral.evaluation.rollout import run_episode

REPO = Path(__file__).resolve().parents[2]
TINY_CONFIG = """\
brain: {{controller: {controller}}}
env: {{num_envs: 4, max_cycles: 120}}
ppo: {{num_steps_per_env: 16, num_mini_batches: 2, num_learning_epochs: 1}}
schedule:
  phases: [{{start_iteration: 0, learn: [hip]}}, {{start_iteration: 1, learn: [all]}}]
run: {{iterations: 2, save_interval: 1, progress: false, export: false}}
"""
FIGURES = ("activity_raster.png", "motor_readout.png", "weights_vs_synapses.png", "silencing.png")


from conftest import run_cli as cli  # noqa: E402  (in-process: these tests check what inspect writes)


def train_tiny(folder: Path, controller: str = "decentral") -> Path:
    config = folder / f"{controller}.yaml"
    text = TINY_CONFIG.format(controller=controller)
    if controller == "mlp":  # one agent: a per-joint schedule is refused for it
        text = text.replace("learn: [hip]}, {start_iteration: 1, learn: [all]}", "learn: [all]}")
    config.write_text(text)
    result = cli("train", "--config", str(config), "--run-dir", str(folder / controller))
    assert result.returncode == 0, result.stderr
    return folder / controller


@pytest.fixture(scope="module")
def own_run(tiny_run, tmp_path_factory) -> Path:
    """A copy of the session's tiny run (hips first, then all; two checkpoints): inspect writes into it."""
    return Path(shutil.copytree(tiny_run, tmp_path_factory.mktemp("inspect") / "run"))


def test_inspect_writes_figures_and_json(own_run):
    result = cli("inspect", str(own_run), "--episodes", "2", "--k", "2")
    assert result.returncode == 0, result.stderr
    assert "unsilenced return" in result.stdout and "Spearman" in result.stdout
    out = own_run / "inspect"
    for name in FIGURES:
        assert (out / name).stat().st_size > 10_000, name
    report = json.loads((out / "inspect.json").read_text())
    assert {"run_dir", "checkpoint", "iteration", "episodes", "seeds", "k", "networks", "activity", "readout",
            "weights", "silencing", "files"} <= set(report)
    assert report["k"] == 2 and report["episodes"] == 2 and report["seeds"] == [12345, 12346]
    names = [net["name"] for net in report["networks"]]
    assert names == ["hip_0", "knee_0", "hip_1", "knee_1", "coordination"]
    assert set(report["readout"]) == {"hip_0", "knee_0", "hip_1", "knee_1"}
    assert {"spearman_readout_vs_angle", "clipped_fraction"} <= set(report["readout"]["hip_0"])
    assert report["weights"]["initial_source"].startswith("rebuilt from")
    assert set(report["weights"]["groups"]) == set(names) | {"interface (delayed)"}
    for group in report["weights"]["groups"].values():
        assert {"edges", "spearman_trained", "spearman_initial", "relative_change"} <= set(group)
        assert -1 <= group["spearman_trained"] <= 1 and -1 <= group["spearman_initial"] <= 1
    silencing = report["silencing"]
    assert silencing["k"] == 2 and silencing["episodes"] == 2 and set(silencing["networks"]) == set(names)
    for entry in silencing["networks"].values():
        for key in ("most_active", "random"):
            assert entry[key]["k"] == 2 and len(entry[key]["nodes"]) == 2 and len(entry[key]["returns"]) == 2
            assert entry[key]["drop"] == pytest.approx(silencing["unsilenced_return"] - entry[key]["return"])
        active = entry["most_active"]["mean_abs_state"]
        assert active == sorted(active, reverse=True)  # the k most active, most active first
        assert np.mean(active) >= np.mean(entry["random"]["mean_abs_state"])  # no k others are more active

    # Silencing nothing (k = 0) gives the unsilenced return, for every network.
    result = cli("inspect", str(own_run), "--episodes", "1", "--k", "0")
    assert result.returncode == 0, result.stderr
    zero = json.loads((out / "inspect.json").read_text())["silencing"]
    assert zero["unsilenced_returns"] == silencing["unsilenced_returns"][:1]
    for entry in zero["networks"].values():
        assert entry["most_active"]["k"] == 0 and entry["most_active"]["drop"] == 0.0
        assert entry["most_active"]["returns"] == zero["unsilenced_returns"]


def test_unsilenced_episode_is_the_evaluation_episode(own_run):
    policy = load_trained_policy(own_run, "latest")  # phase 1: every agent acts
    union = policy.actor.union
    for seed in (12345, 7):
        evaluated = run_episode(policy, seed=seed)  # what `decentral evaluate` runs
        nothing = record_episode(policy, seed, silence={k: [] for k in range(len(union.nets))})
        assert nothing.native_return == evaluated.native_return
        np.testing.assert_array_equal(nothing.actions, evaluated.actions)
    # The recorded states are the ones the actions were read out from.
    readout = readouts(nothing, policy)
    free = np.abs(readout) < 1
    np.testing.assert_allclose(nothing.actions[free], readout[free], atol=1e-5)


def test_silencing_clamps_nodes_to_zero_and_restores_the_weights(own_run):
    policy = load_trained_policy(own_run, "latest")  # phase 1: every agent acts
    union = policy.actor.union
    before = {name: p.detach().clone() for name, p in union.named_parameters()}
    silence = {0: [0, 1, 2], 4: [0, 5]}
    trace = record_episode(policy, 12345, silence=silence)
    columns = [union.node_offsets[k] + i for k, nodes in silence.items() for i in nodes]
    assert np.all(trace.hidden[:, columns] == 0)
    plain = record_episode(policy, 12345)
    assert np.abs(plain.hidden[:, columns]).max() > 0.01  # those nodes are active when not silenced
    assert not np.array_equal(plain.hidden, trace.hidden)  # and silencing them changes the others
    for name, p in union.named_parameters():
        assert torch.equal(p, before[name]), name  # the context manager put every weight back
    with silenced(union, {0: [3]}):
        net = union.nets[0]
        assert (net.edge_weight[net.edge_index[0] == 3] == 0).all()


def test_initial_weights_are_those_training_started_from(own_run):
    from decentral.assembly.checkpoint import load_checkpoint
    from decentral.runners.train_runner import DecentralRunner

    policy = load_trained_policy(own_run, "latest")  # phase 1: every agent acts
    payload = load_checkpoint(policy.checkpoint)
    runner = DecentralRunner(policy.config, None, controller_spec=payload["controller_spec"], num_envs=2)
    fresh = runner.alg.get_policy().union
    rebuilt, source = initial_union(policy, own_run)
    assert "controller spec" in source
    for (name, a), (_, b) in zip(fresh.named_parameters(), rebuilt.named_parameters()):
        assert torch.equal(a, b), name
    trained = dict(policy.actor.union.named_parameters())
    assert any(not torch.equal(trained[name], p) for name, p in rebuilt.named_parameters())  # training moved them


def test_spearman():
    x = np.arange(10.0)
    assert spearman(x, x**3) == pytest.approx(1.0)
    assert spearman(x, -np.exp(x)) == pytest.approx(-1.0)
    assert np.isnan(spearman(x, np.ones(10)))


def test_inspect_needs_a_decentral_run(tmp_path):
    run = train_tiny(tmp_path, "mlp")
    result = cli("inspect", str(run), "--episodes", "1")
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1 and "brain.controller: decentral" in result.stderr
    bad = cli("inspect", str(run), "--k", "-1")
    assert bad.returncode == 2 and "--k" in bad.stderr
