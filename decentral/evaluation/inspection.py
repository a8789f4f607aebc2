"""`decentral inspect`: what the BrainRNNs of a trained run do, written to RUN_DIR/inspect/.

- `activity_raster.png`: every node's state over the first evaluation episode, rows grouped by network
  and layer, motor neurons marked, each leg's stance on the time axis;
- `motor_readout.png`: each joint's motor-neuron readout against the action applied and the joint angle;
- `weights_vs_synapses.png`: |trained| and |initial| edge weight against the edge's synapse count, per
  network and for the interface edges, with Spearman rank correlations;
- `silencing.png`: the drop in return when one network's k most active interneurons (mean |state| over the
  unsilenced episodes) are clamped to 0, against k random interneurons of the same network;
- `inspect.json`: the numbers behind every figure.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import torch

from decentral.errors import UserError
from decentral.evaluation import inspect_figures as figures
from decentral.evaluation.connectome_weights import edge_weights, initial_union, spearman, weight_summary
from decentral.evaluation.network_trace import NetworkTrace, record_episodes, union_of
from decentral.assembly.policy import TrainedPolicy, load_trained_policy
from decentral.io import atomic_write_text, prepare_output_folder
from envs.joint_walker import AGENTS


def readouts(trace: NetworkTrace, policy: TrainedPolicy) -> np.ndarray:
    """(T, 4) each agent's readout of its network's output (motor) nodes: the action mean before clipping."""
    union = policy.actor.union
    columns = []
    for net_index in policy.actor.agent_net:
        net = union.nets[net_index]
        states = trace.hidden[:, union.node_offsets[net_index] + net.output_nodes]
        weight = net.readout_weight.detach().numpy()
        columns.append(states @ weight.T + net.readout_bias.detach().numpy())
    return np.concatenate(columns, axis=1)


def interneurons(union, k: int) -> np.ndarray:
    net = union.nets[k]
    return np.flatnonzero(~net.is_motor) if net.is_motor is not None else np.arange(net.n_nodes)


def silencing_study(policy: TrainedPolicy, baseline: list[NetworkTrace], seeds: list[int], k: int) -> dict:
    """Per network: the drop in return with its k most active / k random interneurons clamped to 0."""
    union = union_of(policy)
    activity = np.abs(np.concatenate([t.hidden for t in baseline])).astype(np.float64).mean(0)
    base = np.array([t.native_return for t in baseline])
    rng = np.random.default_rng(seeds[0])
    result = {"k": k, "episodes": len(seeds), "seeds": seeds, "unsilenced_return": float(base.mean()),
              "unsilenced_returns": base.round(4).tolist(),
              "activity": "mean |node state| over the unsilenced episodes",
              "drop_std": "sample standard deviation over episodes of the paired drop (same seed), ddof=1",
              "networks": {}}
    for n, net in enumerate(union.nets):
        candidates = interneurons(union, n)
        local_activity = activity[union.node_offsets[n] + candidates]
        chosen = {"most_active": candidates[np.argsort(-local_activity, kind="stable")[:k]],
                  "random": np.sort(rng.choice(candidates, size=min(k, candidates.size), replace=False))}
        entry = {"interneurons": int(candidates.size)}
        for key, nodes in chosen.items():
            returns = np.array([t.native_return for t in record_episodes(policy, seeds, {n: nodes.tolist()})])
            drops = base - returns
            entry[key] = {"k": int(nodes.size), "nodes": nodes.tolist(),
                          "mean_abs_state": activity[union.node_offsets[n] + nodes].round(4).tolist(),
                          "return": float(returns.mean()), "returns": returns.round(4).tolist(),
                          "drop": float(drops.mean()),
                          "drop_std": float(drops.std(ddof=1)) if drops.size > 1 else None}
        result["networks"][net.name or f"net {n}"] = entry
    return result


def network_summary(union, first: NetworkTrace) -> list[dict]:
    rows = []
    for k, net in enumerate(union.nets):
        states = first.hidden[:, union.node_offsets[k]:union.node_offsets[k + 1]].astype(np.float64)
        motor = int(net.is_motor.sum()) if net.is_motor is not None else 0
        rows.append({"name": net.name, "nodes": net.n_nodes, "motor_neurons": motor,
                     "interneurons": net.n_nodes - motor, "layers": net.n_layers, "edges": net.n_edges,
                     "input_nodes": int(net.input_nodes.size), "mean_abs_state": float(np.abs(states).mean()),
                     "layer_sizes": [int(len(layer)) for layer in net.layers]})
    return rows


def readout_summary(first: NetworkTrace, readout: np.ndarray) -> dict:
    summary = {}
    for k, agent in enumerate(AGENTS):
        angle = first.joint_angles[:, k] - (1.0 if k in figures.KNEES else 0.0)
        summary[agent] = {"spearman_readout_vs_angle": spearman(readout[:, k], angle),
                          "spearman_readout_vs_speed": spearman(readout[:, k], first.joint_speeds[:, k]),
                          "clipped_fraction": float((np.abs(readout[:, k]) > 1).mean()),
                          "readout_range": [float(readout[:, k].min()), float(readout[:, k].max())]}
    return summary


def inspect_run(run_dir: Path, episodes: int = 3, k: int = 5, seed: int = 12345,
                checkpoint: Path | str | None = None) -> dict:
    if episodes < 1:
        raise UserError(f"--episodes must be >= 1, got {episodes}")
    if k < 0:
        raise UserError(f"--k must be >= 0, got {k}")
    run_dir = Path(run_dir)
    policy = load_trained_policy(run_dir, checkpoint)
    union = union_of(policy)
    out = prepare_output_folder(run_dir / "inspect", "inspection folder")  # before the episodes run
    # As in training: one thread is fastest for these small networks (measured 2 ms vs 33 ms per step on two
    # busy cores with torch's default of one thread per core).
    torch.set_num_threads(policy.config.run.torch_threads)
    seeds = [seed + i for i in range(episodes)]
    baseline = record_episodes(policy, seeds)
    first = baseline[0]
    readout = readouts(first, policy)
    initial, initial_source = initial_union(policy, run_dir)
    groups = edge_weights(union, initial)
    silencing = silencing_study(policy, baseline, seeds, k)

    activation = union.nets[0].activation
    written = [
        figures.activity_raster(first, union, activation, seeds[0], out / "activity_raster.png"),
        figures.motor_readout(first, readout, out / "motor_readout.png"),
        figures.weights_vs_synapses(groups, initial_source, out / "weights_vs_synapses.png"),
        figures.silencing(silencing, out / "silencing.png"),
    ]
    touch_downs = [figures.touch_downs(first.contacts[:, leg]).tolist() for leg in range(2)]
    report = {
        "run_dir": str(run_dir), "checkpoint": str(policy.checkpoint), "iteration": policy.iteration,
        "checkpoint_choice": policy.choice, "episodes": episodes, "seeds": seeds, "k": k,
        "networks": network_summary(union, first),
        "activity": {"episode_seed": seeds[0], "steps": first.length, "plotted_steps": min(first.length,
                     figures.PLOT_STEPS), "return": first.native_return, "activation": activation,
                     "stance_fraction": first.contacts.astype(np.float64).mean(0).round(4).tolist(), "touch_downs": touch_downs},
        "readout": readout_summary(first, readout),
        "weights": {"initial_source": initial_source,
                    "groups": {g.name: weight_summary(g) for g in groups}},
        "silencing": silencing,
        "files": [str(p) for p in written],
    }
    atomic_write_text(out / "inspect.json", json.dumps(_finite(report), indent=2) + "\n")
    return report


def _finite(value):
    """NaN (an undefined correlation) as JSON null, so that the file is strict JSON."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite(v) for v in value]
    return value
