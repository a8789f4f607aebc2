"""Deterministic evaluation episodes, recorded step by step: one at a time in the PettingZoo environment
(`run_episode`: frames, a live window), or many at once in the batched walker (`run_episodes`: one batched actor
step per tick over a vector of walkers, the same seeds, bodies and lesions; what evaluations use).

Both give the same episodes: `tests/evaluation/test_evaluation_batched.py` checks them episode by episode."""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from decentral.assembly.parts import load_reference, walker_options
from decentral.assembly.policy import TrainedPolicy
from decentral.evaluation.gait import GAIT_KIND, episode_gait, summarise_gait
from decentral.evaluation.standard import standard_figures
from envs.joint_walker import AGENTS, JointWalkerVecEnv, parallel_env
from envs.joint_walker.body import Body, BodyRanges
from envs.joint_walker.spec import JOINT_ANGLE, JOINT_SPEED, LEG_CONTACT


@dataclass
class EpisodeTrace:
    """One episode: per-step joint angles, speeds and actions (agent order), leg contacts, hull x, and its summary."""

    joint_angles: np.ndarray
    joint_speeds: np.ndarray
    actions: np.ndarray
    hull_velocity: np.ndarray
    hull_x: np.ndarray
    native_return: float
    length: int
    fell: bool
    pose_rewards: np.ndarray = field(default_factory=lambda: np.zeros((0, len(AGENTS))), repr=False)
    """Per step and joint (agent order): r_P of report eq. 1 against the run's reference gait."""
    velocity_rewards: np.ndarray = field(default_factory=lambda: np.zeros((0, len(AGENTS))), repr=False)
    """Per step and joint: r_V of report eq. 1."""
    contacts: np.ndarray = field(default_factory=lambda: np.zeros((0, len(LEG_CONTACT))), repr=False)
    """Per step: ground contact (1.0 / 0.0) of leg 0 and leg 1 after the step (observation indices 8, 13)."""
    frames: list[np.ndarray] = field(default_factory=list, repr=False)
    body: dict | None = None
    """The episode's body (`Body.as_dict`) when the walker's body is perturbed, else None."""

    @property
    def distance(self) -> float:
        return float(self.hull_x[-1] - self.hull_x[0])


def run_episode(policy: TrainedPolicy, seed: int, record_frames: bool = False, max_frames: int = 600,
                live: bool = False, body: Body | None = None) -> EpisodeTrace:
    """One deterministic episode; `live` shows it in a window as it runs (render_mode "human", 50 steps/s).

    `body`: this body (`Body()`: the native walker) instead of one drawn from the run's own `env.body` ranges."""
    options = walker_options(policy.config).as_kwargs()
    if body is not None:
        options["body"] = None if body.is_native else BodyRanges.fixed(body)
    env = parallel_env(**options, reference=load_reference(policy.config),
                       render_mode="human" if live else "rgb_array" if record_frames else None)
    obs, reset_infos = env.reset(seed=seed)
    policy.reset([seed])
    walker = env.unwrapped_walker  # hull position and fall flag are not in the observation
    angles, speeds, actions, velocity, hull_x, frames = [], [], [], [], [walker.hull.position.x], []
    pose, joint_velocity, contacts = [], [], []
    total, fell = 0.0, False
    state = env.state()
    try:
        while env.agents:
            reference = np.concatenate([env.reference_actions()[a] for a in AGENTS])
            action = policy.act(obs, state, reference)
            if record_frames and len(frames) < max_frames:
                frames.append(env.render())
            obs, rewards, terminations, truncations, infos = env.step(
                {agent: action[i : i + 1] for i, agent in enumerate(AGENTS)})
            state = env.state()
            raw = env.observation  # the gym observation the action led to, without observation noise
            angles.append(raw[JOINT_ANGLE])
            speeds.append(raw[JOINT_SPEED])
            contacts.append(raw[list(LEG_CONTACT)])
            velocity.append(raw[2:4])
            actions.append(action)
            hull_x.append(walker.hull.position.x)
            total += infos[AGENTS[0]]["reward_native"]
            pose.append([infos[a]["reward_pose"] for a in AGENTS])
            joint_velocity.append([infos[a]["reward_velocity"] for a in AGENTS])
            fell = bool(walker.game_over or walker.hull.position.x < 0)
    finally:
        env.close()
    return EpisodeTrace(joint_angles=np.array(angles), joint_speeds=np.array(speeds), actions=np.array(actions),
                        hull_velocity=np.array(velocity), hull_x=np.array(hull_x), native_return=total,
                        length=len(actions), fell=fell, pose_rewards=np.array(pose),
                        velocity_rewards=np.array(joint_velocity), contacts=np.array(contacts), frames=frames,
                        body=reset_infos[AGENTS[0]].get("body"))


def default_workers(episodes: int) -> int:
    """Physics processes for a batched evaluation of `episodes`: 2 on a machine with >= 4 cores for >= 20
    episodes, else 1. Two workers and the main process (the actors, the rewards) need three cores: on the 2 cores
    of the development machine 1 worker was faster with the project's walker tick (medians of 12.6 s against 14.2 s
    for 100 episodes, four alternating rounds: docs/results/throughput.md), and a process costs ~1 s to start."""
    return 2 if (os.cpu_count() or 1) >= 4 and episodes >= 20 else 1


#: Episodes run at once by `run_episodes` (more only cost memory: the physics is stepped one walker at a time).
EPISODE_BATCH = 100


def run_episodes(policy: TrainedPolicy, seeds: list[int], bodies: list[Body] | None = None,
                 batch: int = EPISODE_BATCH, workers: int = 1,
                 on_step: Callable[[int, np.ndarray], None] | None = None) -> list[EpisodeTrace]:
    """Deterministic episodes on `seeds` (episode i on terrain seed `seeds[i]`), `batch` at a time: the same
    episodes as `run_episode(policy, seed)` for each seed, with one batched actor step per tick.

    `bodies`: episode i's body (`Body()`: the native walker) instead of one drawn from the run's `env.body`.
    `workers`: processes stepping the physics (`JointWalkerVecEnv`; 1 = in this process), for idle cores: the
    physics, one walker after another, is what bounds a batched evaluation.
    `on_step(start, running)`: called after each batched actor step of the batch whose first episode is
    `seeds[start]` (`running`: which of its episodes that step acts for), e.g. to record the actor's state."""
    seeds = [int(s) for s in seeds]
    if bodies is not None and len(bodies) != len(seeds):
        raise ValueError(f"run_episodes got {len(bodies)} bodies for {len(seeds)} seeds")
    episodes: list[EpisodeTrace] = []
    for start in range(0, len(seeds), batch):
        chunk = None if bodies is None else bodies[start:start + batch]
        hook = None if on_step is None else (lambda running, start=start: on_step(start, running))
        episodes += _run_batch(policy, seeds[start:start + batch], chunk, workers, hook)
    return episodes


def _run_batch(policy: TrainedPolicy, seeds: list[int], bodies: list[Body] | None,
               workers: int = 1, on_step: Callable[[np.ndarray], None] | None = None) -> list[EpisodeTrace]:
    options = walker_options(policy.config)
    ranges = options.body
    given = None
    if bodies is not None:
        # A perturbable walker given a native body is the native walker (envs.joint_walker.body), so one set of
        # perturbable walkers serves every body; the episodes of native bodies report no body, as `run_episode`.
        perturbed = next((body for body in bodies if not body.is_native), None)
        ranges = None if perturbed is None else BodyRanges.fixed(perturbed)
        given = None if perturbed is None else list(bodies)
    n = len(seeds)
    env = JointWalkerVecEnv(n, workers=max(1, min(int(workers), n)), **{**options.as_kwargs(), "body": ranges},
                            reference=load_reference(policy.config), lidar_rays=policy.reads_lidar, auto_reset=False)
    try:
        obs, state = env.reset(seeds, given)
        reported = [None] * n
        if ranges is not None:  # the bodies the episodes were given or drew
            reported = [body if bodies is None or not bodies[j].is_native else None
                        for j, body in enumerate(env.reset_bodies)]
        policy.reset(seeds)
        rows = {name: [] for name in ("angles", "speeds", "contacts", "velocity", "actions", "hull_x", "pose",
                                      "joint_velocity", "native")}
        start_x = env.reset_hull_x
        length = np.zeros(n, dtype=np.int64)
        fell = np.zeros(n, dtype=bool)
        running = np.ones(n, dtype=bool)
        while running.any():
            action = policy.act(obs, state, env.reference_actions())
            if on_step is not None:
                on_step(running.copy())
            obs, state, _, terminated, truncated, infos = env.step(action, active=running)  # finished: left
            raw = infos["stepped_observation"]
            rows["angles"].append(raw[:, JOINT_ANGLE])
            rows["speeds"].append(raw[:, JOINT_SPEED])
            rows["contacts"].append(raw[:, list(LEG_CONTACT)])
            rows["velocity"].append(raw[:, 2:4])
            rows["actions"].append(action)
            rows["hull_x"].append(infos["hull_x"])
            rows["pose"].append(infos["reward_pose"])
            rows["joint_velocity"].append(infos["reward_velocity"])
            rows["native"].append(infos["reward_native"])
            length[running] += 1
            fell[running] = infos["fell"][running]
            running &= ~(terminated | truncated)
    finally:
        env.close()
    arrays = {name: np.stack(values, axis=1) for name, values in rows.items()}  # (n, steps, ...)
    traces = []
    for j in range(n):
        steps = length[j]
        hull_x = np.concatenate([[start_x[j]], arrays["hull_x"][j, :steps]])
        traces.append(EpisodeTrace(
            joint_angles=arrays["angles"][j, :steps], joint_speeds=arrays["speeds"][j, :steps],
            actions=arrays["actions"][j, :steps], hull_velocity=arrays["velocity"][j, :steps], hull_x=hull_x,
            native_return=float(sum(arrays["native"][j, :steps].tolist())), length=int(steps), fell=bool(fell[j]),
            pose_rewards=arrays["pose"][j, :steps], velocity_rewards=arrays["joint_velocity"][j, :steps],
            contacts=arrays["contacts"][j, :steps], body=reported[j]))
    return traces


def imitation_score(episode: EpisodeTrace) -> dict[str, dict[str, float]]:
    """`{agent: {"pose": mean r_P, "velocity": mean r_V}}` over the episode's steps (report eq. 1, per joint)."""
    pose, velocity = episode.pose_rewards.mean(axis=0), episode.velocity_rewards.mean(axis=0)
    return {agent: {"pose": float(pose[i]), "velocity": float(velocity[i])} for i, agent in enumerate(AGENTS)}


def summarise(episodes: list[EpisodeTrace]) -> dict:
    """Episode statistics; `std_return` is the sample standard deviation (ddof 1), None for one episode; the
    standard evaluation's interval, fall rate, share >= 300 and verdict (`decentral.evaluation.standard`).

    `imitation` is the per-joint imitation score: each episode's mean r_P and r_V per joint, then their mean
    over episodes (`imitation_per_episode` keeps each episode's). `gait` is the gait measures' summary over the
    episodes (`decentral.evaluation.gait`, defined in `gait_kind`; `gait_per_episode` keeps each episode's)."""
    returns = np.array([e.native_return for e in episodes])
    gaits = [episode_gait(e.joint_angles, e.contacts) for e in episodes]
    per_episode = [imitation_score(e) for e in episodes]
    imitation = {agent: {term: float(np.mean([score[agent][term] for score in per_episode]))
                         for term in ("pose", "velocity")} for agent in AGENTS}
    return {
        "episodes": len(episodes),
        "mean_return": float(returns.mean()),
        "std_return": float(returns.std(ddof=1)) if len(returns) > 1 else None,
        "std_return_kind": "sample standard deviation over episodes (ddof=1)",
        "mean_distance": float(np.mean([e.distance for e in episodes])),
        "falls": int(sum(e.fell for e in episodes)),
        **standard_figures(returns, int(sum(e.fell for e in episodes))),
        "mean_length": float(np.mean([e.length for e in episodes])),
        "returns": returns.round(2).tolist(),
        "imitation": imitation,
        "imitation_kind": "per joint: mean over each episode's steps of r_P and r_V (report eq. 1, each in [0, 1], "
                          "1 = the reference gait's pose / joint speed), then the mean over episodes",
        "imitation_per_episode": [{agent: {term: round(v, 4) for term, v in terms.items()}
                                   for agent, terms in score.items()} for score in per_episode],
        "gait": summarise_gait(gaits),
        "gait_kind": GAIT_KIND,
        "gait_per_episode": gaits,
        **({"bodies": [e.body for e in episodes]} if any(e.body for e in episodes) else {}),
    }
