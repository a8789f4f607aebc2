"""The figures of `decentral inspect`: activity raster, motor readouts, weights vs synapses, silencing."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from decentral.brain import BrainRNNUnion  # noqa: E402
from decentral.evaluation.connectome_weights import EdgeWeights, spearman  # noqa: E402
from decentral.evaluation.figures import PLOT_STEPS, _save  # noqa: E402
from decentral.evaluation.gait import touch_downs  # noqa: E402
from decentral.evaluation.network_trace import NetworkTrace  # noqa: E402
from decentral.io import save_png  # noqa: E402
from envs.joint_walker import AGENTS  # noqa: E402

STEPS_PER_SECOND = 50  # BipedalWalker's FPS
KNEES = (1, 3)  # agent-order indices whose gym angle carries a +1 offset


def row_order(union: BrainRNNUnion) -> tuple[np.ndarray, list[tuple[str, int, int]], list[int]]:
    """Union node indices grouped by network and, inside it, by layer; network spans and layer boundaries."""
    rows, spans, layer_edges = [], [], []
    for k, net in enumerate(union.nets):
        start = len(rows)
        for layer in net.layers:
            rows.extend(int(i) + union.node_offsets[k] for i in layer)
            layer_edges.append(len(rows))
        spans.append((net.name or f"net {k}", start, len(rows)))
    return np.array(rows), spans, layer_edges


def _motor_mask(union: BrainRNNUnion) -> np.ndarray:
    return np.concatenate([net.is_motor if net.is_motor is not None else np.zeros(net.n_nodes, bool)
                           for net in union.nets])


def activity_raster(trace: NetworkTrace, union: BrainRNNUnion, activation: str, seed: int, out: Path) -> Path:
    steps = min(trace.length, PLOT_STEPS)
    rows, spans, layer_edges = row_order(union)
    states = trace.hidden[:steps, rows].T
    seconds = steps / STEPS_PER_SECOND
    fig = plt.figure(figsize=(14, 10))
    grid = fig.add_gridspec(2, 3, height_ratios=[1, 14], width_ratios=[0.6, 40, 0.8], hspace=0.04, wspace=0.02)
    gait, raster, marks = fig.add_subplot(grid[0, 1]), fig.add_subplot(grid[1, 1]), fig.add_subplot(grid[1, 0])
    bar = fig.add_subplot(grid[1, 2])

    # Gait phase: each leg's stance (ground contact) over time, and leg 0's touch-downs across the raster.
    gait.imshow(trace.contacts[:steps].T > 0.5, aspect="auto", cmap="Greys", vmin=0, vmax=1.5,
                extent=(0, seconds, 1.5, -0.5), interpolation="nearest")
    gait.set_yticks([0, 1], ["leg 0", "leg 1"], fontsize=8)
    gait.tick_params(labelbottom=False)
    gait.set_title(f"Every BrainRNN node over evaluation episode seed {seed} (first {steps} steps); top: stance "
                   f"(leg on the ground, dark), dotted: leg 0 touch-downs", fontsize=10)
    symmetric = activation in ("tanh", "identity")
    limit = max(float(np.abs(states).max()), 1e-6) if activation == "identity" else 1.0
    image = raster.imshow(states, aspect="auto", cmap="RdBu_r" if symmetric else "viridis",
                          vmin=-limit if symmetric else 0.0, vmax=limit, interpolation="nearest",
                          extent=(0, seconds, len(rows) - 0.5, -0.5))
    for edge in layer_edges[:-1]:
        raster.axhline(edge - 0.5, color="0.35", lw=0.4)
    for _, start, _ in spans[1:]:
        raster.axhline(start - 0.5, color="black", lw=1.5)
    for t in touch_downs(trace.contacts[:steps, 0]):
        raster.axvline(t / STEPS_PER_SECOND, color="black", lw=0.6, ls=":")
    raster.set_xlabel("time (s, 50 steps per second)")
    raster.tick_params(labelleft=False, left=False)
    fig.colorbar(image, cax=bar, label=f"node state ({activation})")

    # Left strip: motor neurons in red; the network names label it.
    motor = _motor_mask(union)[rows]
    marks.imshow(motor[:, None], aspect="auto", cmap=matplotlib.colors.ListedColormap(["white", "crimson"]),
                 vmin=0, vmax=1, interpolation="nearest", extent=(0, 1, len(rows) - 0.5, -0.5))
    marks.set_xticks([])
    marks.set_yticks([(a + b - 1) / 2 for _, a, b in spans],
                     [f"{name}\n{b - a} nodes" for name, a, b in spans], fontsize=9)
    marks.set_ylabel("nodes by network (thick lines) and layer (thin lines, motor layers last);\n"
                     "red strip: motor neurons")
    gait.set_xlim(raster.get_xlim())
    return save_png(fig, out)  # not `_save`: its tight_layout does not support this gridspec (strips, colour bar)


def motor_readout(trace: NetworkTrace, readout: np.ndarray, out: Path) -> Path:
    """Each joint's motor-neuron readout (the action mean) against the action applied and the joint angle."""
    steps = min(trace.length, PLOT_STEPS)
    time = np.arange(steps) / STEPS_PER_SECOND
    fig, axes = plt.subplots(len(AGENTS), 1, figsize=(12, 9), sharex=True)
    for k, (ax, agent) in enumerate(zip(axes, AGENTS)):
        angle = trace.joint_angles[:steps, k] - (1.0 if k in KNEES else 0.0)
        ax.plot(time, readout[:steps, k], color="tab:blue", lw=1.0, label="motor-neuron readout (action mean)")
        ax.plot(time, trace.actions[:steps, k], color="tab:orange", lw=0.9, ls="--",
                label="action applied (clipped to [-1, 1])")
        ax.set_ylabel(f"{agent}\nmotor command")
        twin = ax.twinx()
        twin.plot(time, angle, color="tab:green", lw=1.0, label="joint angle")
        twin.set_ylabel("angle (rad)", color="tab:green")
        rho = spearman(readout[:steps, k], angle)
        ax.set_title(f"{agent}: readout vs joint angle, Spearman {rho:+.2f}", fontsize=9, loc="left")
        if k == 0:
            lines = ax.get_lines() + twin.get_lines()
            ax.legend(lines, [line.get_label() for line in lines], fontsize=7, loc="upper right", ncol=3)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle("Motor-neuron readout of each joint's BrainRNN, the action it became, and the joint's angle")
    return _save(fig, out)


def weights_vs_synapses(groups: list[EdgeWeights], initial_source: str, out: Path) -> Path:
    cols = 3
    rows = int(np.ceil(len(groups) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(14, 4.2 * rows), squeeze=False)
    for ax, group in zip(axes.flat, groups):
        if group.synapses.size == 0:
            ax.set_title(f"{group.name}: no edges")
            continue
        rho_init, rho_trained = (spearman(group.synapses, np.abs(w)) for w in (group.initial, group.trained))
        ax.scatter(group.synapses, np.abs(group.initial), s=7, color="0.6", alpha=0.6,
                   label=f"initial, Spearman {rho_init:+.2f}")
        ax.scatter(group.synapses, np.abs(group.trained), s=7, color="tab:red", alpha=0.6,
                   label=f"trained, Spearman {rho_trained:+.2f}")
        ax.set(xscale="log", title=f"{group.name} ({group.synapses.size} edges)",
               xlabel="synapse count of the edge (log)", ylabel="|weight|")
        ax.legend(fontsize=8)
    for ax in list(axes.flat)[len(groups):]:
        ax.axis("off")
    fig.suptitle(f"Edge weight magnitude vs the connectome's synapse count (initial weights: {initial_source})",
                 fontsize=10)
    return _save(fig, out)


def silencing(result: dict, out: Path) -> Path:
    names = list(result["networks"])
    x = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(10, 4.8))
    for shift, key, label, color in ((-0.2, "most_active", "k most active interneurons", "tab:red"),
                                     (0.2, "random", "k random interneurons (control)", "tab:grey")):
        drops = [result["networks"][n][key]["drop"] for n in names]
        errors = [result["networks"][n][key]["drop_std"] or 0.0 for n in names]  # None: one episode
        ax.bar(x + shift, drops, 0.4, yerr=errors, capsize=3, color=color, label=label)
    ax.axhline(0, color="black", lw=0.8)
    ax.set_xticks(x, [f"{n}\n(k = {result['networks'][n]['most_active']['k']})" for n in names])
    ax.set_ylabel("drop in return (unsilenced - silenced)\npositive: silencing hurts")
    ax.set_title(f"Silencing (clamping to 0) k = {result['k']} interneurons of one network at a time\n"
                 f"{result['episodes']} episodes (seeds {result['seeds'][0]}..{result['seeds'][-1]}), "
                 f"unsilenced return {result['unsilenced_return']:.1f}; bars: mean over episodes, whiskers: sample std",
                 fontsize=10)
    ax.legend(fontsize=8)
    return _save(fig, out)
