"""PettingZoo ParallelEnv: BipedalWalker-v3 with one agent per joint."""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

import numpy as np
from gymnasium import logger
from gymnasium.envs.box2d.bipedal_walker import BipedalWalker
from pettingzoo import ParallelEnv
from pettingzoo.utils import wrappers
from pettingzoo.utils.conversions import parallel_to_aec_wrapper

from . import gait_terms
from . import rewards as R
from .body import Body, BodyRanges, PerturbedWalker, make_walker, resolve_body_ranges, seen
from .reference import NAMED_GAITS, ReferenceGait, default_reference_gait, load_reference_gait
from .spec import AGENTS, JointWalkerSpec, WalkerOptions

metadata = {
    "render_modes": ["human", "rgb_array"],
    "name": "joint_walker_v0",
    "is_parallelizable": True,
    "render_fps": 50,
}

#: BipedalWalker-v3's registered time limit.
DEFAULT_MAX_CYCLES = WalkerOptions.max_cycles


def resolve_reference(reference: ReferenceGait | str | os.PathLike | None) -> ReferenceGait:
    """A ReferenceGait from a gait, a name of `NAMED_GAITS` (``"default"``, ``"alternating"``, ``"procedural"``:
    the names `env.reference` accepts), a path to a ``.npz`` gait, or None (the default gait)."""
    if reference is None:
        return default_reference_gait()
    if isinstance(reference, ReferenceGait):
        return reference
    if isinstance(reference, str) and reference in NAMED_GAITS:
        return NAMED_GAITS[reference]()
    if isinstance(reference, (str, os.PathLike)):
        return load_reference_gait(reference)
    raise TypeError(f"reference must be a ReferenceGait, a path or None, got {type(reference).__name__}")


class JointWalkerParallelEnv(ParallelEnv):
    """BipedalWalker-v3 split into four agents, ``hip_0, knee_0, hip_1, knee_1``.

    Each agent drives one motor (``Box(-1, 1, (1,))``) and sees its own joint,
    its leg's contact, the hull and the joints within ``neighbourhood_k`` hops
    (see :class:`~envs.joint_walker.spec.JointWalkerSpec`). Rewards are per agent
    (see :mod:`envs.joint_walker.rewards`); ``infos[agent]`` carries every term.
    All agents start and end together: the episode ends when the walker falls
    or reaches the end (terminated) or after ``max_cycles`` steps (truncated).

    Args:
        hardcore: BipedalWalker's hardcore terrain.
        max_cycles: steps before truncation (BipedalWalker-v3's limit is 1600).
        neighbourhood_k: body-graph hops each agent observes (0 = local only).
        lidar: add the 10 lidar fractions to every agent's observation.
        reward_weights: one RewardWeights for all agents or ``{agent: RewardWeights}``.
        reference: reference gait (ReferenceGait, a name: ``default``, ``alternating``, ``procedural``, or a
            ``.npz`` path); None = the default gait.
        include_phase_in_state: append the reference phase (sin, cos) to ``state()``.
        include_phase_in_obs: append it to every agent's observation too (a clock the actors share).
        leg_phase_offset: a clock per leg: leg 1's agents see the phase shifted by this fraction of a cycle
            (`JointWalkerSpec`).
        body: ranges the body is drawn from at every reset (`envs.joint_walker.body.BodyRanges`, or a mapping of
            config keys); None or native ranges: the native walker, unchanged.
        render_mode: None, ``"human"`` (a pygame window, drawn at every reset and step and paced at
            ``render_fps``, like gymnasium's BipedalWalker; ``render()`` then returns None) or
            ``"rgb_array"`` (``render()`` returns the frame).
    """

    metadata = metadata

    def __init__(
        self,
        *,
        hardcore: bool = False,
        max_cycles: int = DEFAULT_MAX_CYCLES,
        neighbourhood_k: int = 1,
        lidar: bool = False,
        reward_weights: R.RewardWeights | Mapping | None = None,
        reference: ReferenceGait | str | os.PathLike | None = None,
        include_phase_in_state: bool = False,
        include_phase_in_obs: bool = False,
        leg_phase_offset: float = 0.0,
        body: BodyRanges | Mapping | None = None,
        render_mode: str | None = None,
    ):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        if int(max_cycles) < 1:
            raise ValueError(f"max_cycles must be >= 1, got {max_cycles}")
        self.spec = JointWalkerSpec(neighbourhood_k, lidar, include_phase_in_state, include_phase_in_obs,
                                    leg_phase_offset)
        self.hardcore = bool(hardcore)
        self.max_cycles = int(max_cycles)  # public: pettingzoo's parallel_api_test sets it
        self.render_mode = render_mode
        self.possible_agents = list(AGENTS)
        self.agents: list[str] = []
        self.reference = resolve_reference(reference)
        # Reference rows as Python floats for the per-step reward arithmetic.
        self._ref_angles = self.reference.joint_angles.astype(np.float64).tolist()
        self._ref_speeds = self.reference.joint_speeds.astype(np.float64).tolist()
        self._weights = R.resolve_weights(reward_weights)
        self._table = R.WeightTable(self._weights)
        self._pending_weights: dict[str, R.RewardWeights] | None = None
        self.body_ranges = resolve_body_ranges(body)
        self._walker = make_walker(self.body_ranges, render_mode=render_mode, hardcore=self.hardcore)
        self._action = np.zeros(len(AGENTS), dtype=np.float32)
        self._action_items = tuple(self.spec.action_index.items())
        self._obs = np.zeros(24, dtype=np.float32)  # the clean gym observation: rewards, gait terms, traces
        self._seen = self._obs  # the same with the body's observation noise: what the actors and the critic get
        self._steps = 0
        self._gait = gait_terms.GaitSignals(1, self.reference)
        self.state_space = self.spec.state_space
        self._display_checked = False

    # ----- spaces --------------------------------------------------------------

    def observation_space(self, agent: str):
        return self.spec.observation_space(agent)

    def action_space(self, agent: str):
        return self.spec.action_space(agent)

    # ----- reward weights -----------------------------------------------------

    @property
    def reward_weights(self) -> dict[str, R.RewardWeights]:
        """Weights in use for the current episode."""
        return dict(self._weights)

    def set_reward_weights(self, weights: R.RewardWeights | Mapping) -> None:
        """Schedule new weights (all agents, or ``{agent: RewardWeights}`` for some).

        They take effect at the next :meth:`reset`, so an episode's return is
        always computed with one set of weights.
        """
        base = self._pending_weights if self._pending_weights is not None else self._weights
        self._pending_weights = R.resolve_weights(weights, base)

    # ----- episode ------------------------------------------------------------

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode. ``options={"reward_weights": ...}`` sets new weights first; ``options={"body": Body}``
        gives this episode that body instead of one drawn from ``body`` (the env must have been made with
        non-native ``body`` ranges). The infos carry the episode's ``body`` when the ranges are not native."""
        body = (options or {}).get("body")
        if body is not None and not isinstance(self._walker, PerturbedWalker):
            raise ValueError("reset(options={'body': ...}) needs an env made with body ranges (body=BodyRanges(...))")
        if options and "reward_weights" in options:
            self.set_reward_weights(options["reward_weights"])
        if self._pending_weights is not None:
            self._weights, self._pending_weights = self._pending_weights, None
            self._table = R.WeightTable(self._weights)
        if body is not None:
            self._obs, reset_info = self._walker.reset(seed=seed, body=body)
        else:
            self._obs, reset_info = self._walker.reset(seed=seed)  # in "human" mode this draws the first frame
        self._seen = seen(self._walker, self._obs)
        if self.render_mode == "human" and not self._display_checked:
            self._display_checked = True
            _warn_if_no_display()
        self._steps = 0
        self._gait.reset(self._obs[None])
        self.agents = list(self.possible_agents)
        infos = {a: {"phase": 0.0} for a in self.agents}
        if "body" in reset_info:
            for a in self.agents:
                infos[a]["body"] = reset_info["body"]
        return self._observe(0.0), infos

    def step(self, actions: Mapping[str, Any]):
        """Apply every agent's action, advance the physics one step (1/50 s)."""
        if not self.agents:
            raise RuntimeError("step() called with no live agents: the episode has ended, call reset()")
        act = self._action
        for agent, i in self._action_items:  # the spec's wiring: entry i drives gym's joints[i]
            try:
                act[i : i + 1] = actions[agent]
            except KeyError:
                raise KeyError(f"missing action for agent {agent!r}; every live agent acts each step") from None
        obs, native, terminated, _, _ = self._walker.step(act)
        self._obs = obs
        self._seen = seen(self._walker, obs)
        self._steps += 1
        truncated = self._steps >= self.max_cycles

        # Reward terms against the reference row aligned with this step.
        p = self._steps % self.reference.cycle_length
        native = float(native)
        total, goal, pose, vel = R.step_rewards(
            self._table, obs.tolist(), native, self._ref_angles[p], self._ref_speeds[p], self.reference.mean_forward_speed
        )
        phase = p / self.reference.cycle_length

        observations = self._observe(phase)
        rewards = {a: total[i] for i, a in enumerate(AGENTS)}
        terminations = dict.fromkeys(AGENTS, bool(terminated))
        truncations = dict.fromkeys(AGENTS, truncated)
        infos = {
            a: {
                "reward_native": native,
                "reward_goal": goal,
                "reward_pose": pose[i],
                "reward_velocity": vel[i],
                "phase": phase,
            }
            for i, a in enumerate(AGENTS)
        }
        if self._table.gait_on:  # off by default: the rewards above are then exactly the native / eq. 1-2 terms
            signals = self._gait.step(obs[None], np.array([phase]))  # a batch of one environment
            gait = R.gait_rewards(self._table, signals)[0]
            for i, a in enumerate(AGENTS):
                rewards[a] += float(gait[i])
                for name, value in signals.items():  # at_limit is per joint, the other signals are shared
                    infos[a][f"reward_{name}"] = float(value[0, i] if value.ndim == 2 else value[0])
        if terminated or truncated:
            self.agents = []
        return observations, rewards, terminations, truncations, infos

    def _observe(self, phase: float) -> dict[str, np.ndarray]:
        """The agents' observations of the current gym observation, at reference phase `phase` (the step's own,
        passed in rather than computed again on this hot path)."""
        return self.spec.split_observation(self._seen, phase)

    def state(self) -> np.ndarray:
        """The full 24-dim gym observation (+ sin/cos of the reference phase) for a shared critic, as the networks
        see it (with the body's observation noise, if any)."""
        return self.spec.build_state(self._seen, self.reference.phase(self._steps))

    @property
    def observation(self) -> np.ndarray:
        """The current 24-dim gym observation without observation noise (what the rewards are computed from)."""
        return self._obs.copy()

    @property
    def phase(self) -> float:
        """Reference phase in [0, 1) of the current observation."""
        return self.reference.phase(self._steps)

    def reference_actions(self) -> dict[str, np.ndarray]:
        """The reference gait's action for each agent at the current phase (for frozen agents)."""
        row = self.reference.actions[self.reference.phase_index(self._steps)]
        return {a: row[i : i + 1].copy() for i, a in enumerate(AGENTS)}

    def render(self):
        if self.render_mode is None:
            logger.warn("render() called without a render_mode; create the env with render_mode='human' "
                        "(a window) or 'rgb_array' (frames)")
            return None
        return self._walker.render()  # "human": draws the current frame into the window and returns None

    def close(self) -> None:
        self._walker.close()

    @property
    def unwrapped_walker(self) -> BipedalWalker:
        """The underlying gymnasium BipedalWalker (for inspection and tests)."""
        return self._walker.walker if isinstance(self._walker, PerturbedWalker) else self._walker

    @property
    def body(self) -> Body:
        """The current episode's body (the native one unless the env has body ranges)."""
        return self._walker.body if isinstance(self._walker, PerturbedWalker) else Body()


def _warn_if_no_display() -> None:
    """SDL falls back to an invisible display when there is none; say so instead of showing nothing."""
    import pygame

    driver = pygame.display.get_driver() if pygame.display.get_init() else None
    if driver in ("offscreen", "dummy"):
        logger.warn(f"render_mode='human' found no display (SDL video driver {driver!r}), so no window is shown; "
                    "use render_mode='rgb_array' for frames")


def parallel_env(**kwargs) -> JointWalkerParallelEnv:
    """The per-joint walker as a PettingZoo ParallelEnv (see :class:`JointWalkerParallelEnv`)."""
    return JointWalkerParallelEnv(**kwargs)


def raw_env(**kwargs):
    """AEC version without wrappers (PettingZoo's parallel-to-AEC converter)."""
    return parallel_to_aec_wrapper(JointWalkerParallelEnv(**kwargs))


def env(**kwargs):
    """AEC version with PettingZoo's usual wrappers (action clipping, call-order checks)."""
    aec = raw_env(**kwargs)
    aec = wrappers.ClipOutOfBoundsWrapper(aec)
    return wrappers.OrderEnforcingWrapper(aec)
