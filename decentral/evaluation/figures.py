"""Figures of the kind the report used (section 4.2), drawn for a trained agent against the reference gait.

- `training.png`: mean return and losses over training (from `metrics.csv`);
- `joint_angles.png`: each joint's angle over time;
- `phase_portraits.png`: hip 0 vs hip 1, knee 0 vs knee 1, and each joint's angle vs angular velocity;
- `actions.png`: each joint's action (torque command) over time;
- `gait_diagram.png`: the footfall diagram, each leg's ground contact over the whole episode as horizontal bars;
- `hip_phase.png`: both hip angles, and hip_0's minus hip_1's instantaneous phase over the steady part
  (`decentral.evaluation.gait`) against the alternating band pi +- pi/4.
Trained agent solid, reference gait dashed; the per-joint figures show the first `PLOT_STEPS` steps, so a
1600-step episode stays readable. Every file is written atomically.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from decentral.evaluation import gait  # noqa: E402
from decentral.evaluation.rollout import EpisodeTrace  # noqa: E402
from decentral.io import atomic_path, save_png  # noqa: E402
from envs.joint_walker import AGENTS  # noqa: E402


PLOT_STEPS = 400


def _first_steps(trace: EpisodeTrace) -> EpisodeTrace:
    n = min(trace.length, PLOT_STEPS)
    return EpisodeTrace(joint_angles=trace.joint_angles[:n], joint_speeds=trace.joint_speeds[:n],
                        actions=trace.actions[:n], hull_velocity=trace.hull_velocity[:n], hull_x=trace.hull_x[:n + 1],
                        native_return=trace.native_return, length=n, fell=trace.fell, contacts=trace.contacts[:n])


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    return save_png(fig, path)


def _tile(reference: np.ndarray, length: int) -> np.ndarray:
    reps = int(np.ceil(length / len(reference)))
    return np.tile(reference, (reps, 1))[:length]


def training_curves(metrics_csv: Path, out: Path) -> Path:
    data = pd.read_csv(metrics_csv)
    fig, axes = plt.subplots(1, 3, figsize=(14, 3.8))
    axes[0].plot(data["env_steps"], data["mean_return"])
    axes[0].set(title="mean return (last 100 episodes)", xlabel="env steps")
    shaped = [c for c in data.columns if c.startswith("shaped_return.")]
    for column in shaped:
        axes[1].plot(data["env_steps"], data[column], label=column.split(".", 1)[1], lw=0.8)
    axes[1].set(title="per-agent shaped return", xlabel="env steps")
    if shaped:
        axes[1].legend(fontsize=7)
    for column, label in (("loss.value", "value loss"), ("loss.surrogate", "surrogate loss")):
        if column in data:
            axes[2].plot(data["env_steps"], data[column], label=label)
    axes[2].set(title="losses", xlabel="env steps", yscale="symlog")
    axes[2].legend(fontsize=7)
    for boundary in data.index[data["phase"].diff().fillna(0) != 0]:
        for ax in axes:
            ax.axvline(data["env_steps"][boundary], color="grey", ls=":", lw=0.8)
    return _save(fig, out)


def _per_joint_series(trained: np.ndarray, reference: np.ndarray, ylabel: str, out: Path,
                      ylim: tuple[float, float] | None = None) -> Path:
    """One panel per joint over time: trained (solid) against the reference tiled to the same length."""
    ref = _tile(reference, len(trained))
    fig, axes = plt.subplots(len(AGENTS), 1, figsize=(10, 7), sharex=True)
    for k, (ax, agent) in enumerate(zip(axes, AGENTS)):
        ax.plot(trained[:, k], lw=0.8, label="trained")
        ax.plot(ref[:, k], "--", lw=0.8, label="reference", alpha=0.7)
        ax.set(ylabel=f"{agent}\n{ylabel}", ylim=ylim)
    axes[0].legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("step")
    return _save(fig, out)


def joint_angles(trace: EpisodeTrace, reference, out: Path) -> Path:
    return _per_joint_series(_first_steps(trace).joint_angles, reference.joint_angles, "angle", out)


def phase_portraits(trace: EpisodeTrace, reference, out: Path) -> Path:
    trace = _first_steps(trace)
    ref_a, ref_v = reference.joint_angles, reference.joint_speeds
    a, v = trace.joint_angles, trace.joint_speeds
    fig, axes = plt.subplots(2, 3, figsize=(13, 8))
    pairs = [(axes[0, 0], 0, 2, "hip 0 vs hip 1 (angle)"), (axes[1, 0], 1, 3, "knee 0 vs knee 1 (angle)")]
    for ax, i, j, title in pairs:
        ax.plot(a[:, i], a[:, j], lw=0.8, label="trained")
        ax.plot(ref_a[:, i], ref_a[:, j], "--", lw=1.2, label="reference")
        ax.set(title=title, xlabel=AGENTS[i], ylabel=AGENTS[j])
    for ax, k in zip([axes[0, 1], axes[0, 2], axes[1, 1], axes[1, 2]], range(len(AGENTS))):
        ax.plot(a[:, k], v[:, k], lw=0.8, label="trained")
        ax.plot(ref_a[:, k], ref_v[:, k], "--", lw=1.2, label="reference")
        ax.set(title=f"{AGENTS[k]}: angle vs angular velocity", xlabel="angle", ylabel="angular velocity")
    axes[0, 0].legend(fontsize=7)
    return _save(fig, out)


def actions(trace: EpisodeTrace, reference, out: Path) -> Path:
    return _per_joint_series(_first_steps(trace).actions, reference.actions, "action", out, ylim=(-1.1, 1.1))


def _shade_transient(ax, steady_from: int, fps: float) -> None:
    if steady_from > 0:
        ax.axvspan(0, steady_from / fps, color="grey", alpha=0.12, lw=0)


def gait_diagram(trace: EpisodeTrace, out: Path, fps: float = gait.FPS) -> Path:
    """Footfall diagram: a bar wherever a leg touches the ground, over the whole episode (time in s); the
    start-up transient that the gait measures leave out is shaded."""
    fig, ax = plt.subplots(figsize=(10, 2.4))
    on = np.asarray(trace.contacts) > 0.5
    for row, leg in enumerate(gait.LEGS):
        padded = np.concatenate([[False], on[:, row], [False]])
        changes = np.flatnonzero(padded[1:] != padded[:-1])  # alternately stance starts and ends
        bars = [(start / fps, (end - start) / fps) for start, end in zip(changes[::2], changes[1::2])]
        ax.broken_barh(bars, (row - 0.35, 0.7), color=f"C{row}")
    _shade_transient(ax, gait.steady_part(trace.length).start, fps)
    ax.set(yticks=range(len(gait.LEGS)), yticklabels=gait.LEGS, ylim=(-0.6, len(gait.LEGS) - 0.4),
           xlim=(0, max(trace.length, 1) / fps), xlabel="time (s)",
           title="footfall diagram: bars = leg on the ground (shaded: start-up transient, not measured)")
    ax.invert_yaxis()
    return _save(fig, out)


def hip_phase(trace: EpisodeTrace, out: Path, fps: float = gait.FPS) -> Path:
    """Top: both hip angles over the episode. Bottom: hip_0's minus hip_1's instantaneous (Hilbert) phase over
    the steady part, with its circular mean and resultant; the band is the alternating target pi +- pi/4."""
    fig, (angles, phase) = plt.subplots(2, 1, figsize=(10, 5.5), sharex=True)
    time = np.arange(trace.length) / fps
    for k in gait.HIPS:
        angles.plot(time, trace.joint_angles[:, k], lw=0.8, label=AGENTS[k])
    angles.set(ylabel="hip angle (rad)")
    angles.legend(fontsize=7, loc="upper right")
    steady_from = gait.steady_part(trace.length).start
    for ax in (angles, phase):
        _shade_transient(ax, steady_from, fps)
    phase.axhspan(gait.PHASE_TARGET - gait.PHASE_TOLERANCE, gait.PHASE_TARGET + gait.PHASE_TOLERANCE,
                  color="green", alpha=0.12, lw=0, label="alternating: pi +- pi/4")
    title = "hip_0 minus hip_1 phase"
    if trace.length - steady_from >= gait.MIN_PHASE_STEPS:
        steps, difference = gait.hip_phase_series(trace.joint_angles)
        mean, resultant = gait.circular_mean(difference)
        phase.plot(steps / fps, difference, ".", ms=1.5, color="C2", label="per step")
        phase.axhline(mean, color="k", lw=1, ls="--", label=f"circular mean {mean:.2f} rad")
        title += f" (steady part): circular mean {mean:.2f} rad, resultant {resultant:.2f}"
    phase.set(xlim=(0, max(trace.length, 1) / fps), ylim=(0, 2 * np.pi), yticks=[0, np.pi / 2, np.pi, 3 * np.pi / 2, 2 * np.pi],
              yticklabels=["0", "pi/2", "pi", "3pi/2", "2pi"], ylabel="phase difference (rad)", xlabel="time (s)",
              title=title)
    phase.legend(fontsize=7, loc="upper right")
    return _save(fig, out)


def write_gif(frames: list[np.ndarray], out: Path, every: int = 2, fps: int = 25) -> Path:
    """An animated GIF of the rendered frames (every `every`-th frame, half resolution)."""
    import imageio.v2 as imageio

    small = [f[::2, ::2] for f in frames[::every]]
    with atomic_path(out) as tmp:
        imageio.mimsave(tmp, small, format="GIF", duration=1000 / fps, loop=0)
    return out
