"""Training path: many per-joint walkers stepped together, returning batched arrays.

``JointWalkerVecEnv`` runs ``num_envs`` raw gymnasium ``BipedalWalker``s (no
gym wrappers: the time limit is its own step counter) and returns, per step,
per-agent observation arrays, the global state, per-agent rewards, and
terminated / truncated flags, resetting finished environments automatically.
It uses the same :class:`~envs.joint_walker.spec.JointWalkerSpec` and the same
reward equations as ``parallel_env``: with the same seeds and actions both give
the same observations and rewards.

Physics can run in several processes (``workers > 1``): the envs are split into ``workers`` shares, the
first stepped in the calling process while worker processes step the others at the same time (the calling
process does not wait idle on the pipes). Observation splitting and rewards always run in the calling
process, on the whole batch at once. The physics of every env is the same wherever it runs, so the results
do not depend on ``workers`` (tested).
"""

from __future__ import annotations

import multiprocessing as mp
import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from . import gait_terms
from . import rewards as R
from .body import Body, BodyRanges, make_walker, resolve_body_ranges, seen
from .lidar import TerrainLidar
from .parallel import DEFAULT_MAX_CYCLES, resolve_reference
from .reference import ReferenceGait
from .spec import AGENTS, GYM_OBS_DIM, HULL_VX, JOINT_ANGLE, JOINT_SPEED, JointWalkerSpec


LIDAR_START = GYM_OBS_DIM - 10  # gym's observation ends with the ten lidar fractions


class WalkerBatch:
    """``n`` raw BipedalWalkers with step counters, time-limit truncation and auto-reset.

    Physics only: no rewards beyond gym's native one, no observation splitting.
    Runs in the main process or inside a worker process.
    """

    def __init__(self, n: int, hardcore: bool = False, max_cycles: int = DEFAULT_MAX_CYCLES,
                 body: BodyRanges | None = None, lidar_rays: bool = True, auto_reset: bool = True):
        self.n = n
        self.auto_reset = bool(auto_reset)  # False: a finished walker stays at its episode's end (until `reset`)
        self.max_cycles = int(max_cycles)
        self.perturbed = body is not None and not body.is_native
        # Without ray casts (an evaluation whose actors read no lidar: the critic, which does, is not run) the
        # walkers report NaN lidar, in the clean observations and in what the networks see. On the ordinary terrain
        # of native bodies the rays are cast for the whole batch at once instead (`TerrainLidar`: bitwise Box2D's
        # fractions, at a tenth of the cost): the walkers skip theirs and the batch fills the lidar in.
        self.lidar = TerrainLidar(n) if lidar_rays and not hardcore and not self.perturbed else None
        walker_rays = lidar_rays and self.lidar is None
        self.envs = [make_walker(body or BodyRanges(), hardcore=hardcore, lidar_rays=walker_rays) for _ in range(n)]
        self.steps = np.zeros(n, dtype=np.int64)
        self.returns = np.zeros(n, dtype=np.float64)
        self._last = np.zeros((n, GYM_OBS_DIM), dtype=np.float32)  # each walker's current observation, for
        self._last_seen = self._last  # the walkers that `step(active=...)` leaves where they are

    def reset(self, seeds: Sequence[int | None], bodies: Sequence[Body | None] | None = None
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, list | None]:
        """Reset every walker (walker j with `seeds[j]` and, with body ranges, `bodies[j]` instead of a drawn
        body); returns the clean observations, what the networks see of them (`body.seen`), the hulls' x and,
        with body ranges, each walker's body (`Body.as_dict`; else None)."""
        obs = np.empty((self.n, GYM_OBS_DIM), dtype=np.float32)
        shown = obs if not self.perturbed else np.empty_like(obs)
        for j, (env, seed) in enumerate(zip(self.envs, seeds)):
            body = None if bodies is None else bodies[j]
            obs[j] = env.reset(seed=seed)[0] if body is None else env.reset(seed=seed, body=body)[0]
            if self.perturbed:
                shown[j] = seen(env, obs[j])
        if self.lidar is not None:
            self._cast_rays(obs, np.arange(self.n), reset=True)
        self.steps[:] = 0
        self.returns[:] = 0.0
        self._last, self._last_seen = obs, shown
        hull_x = np.array([env.hull.position.x for env in self.envs], dtype=np.float64)
        return obs, shown, hull_x, [env.body.as_dict() for env in self.envs] if self.perturbed else None

    def step(self, actions: np.ndarray, active: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
        """Step every walker (or those where `active`, (n,) bools, is True: the others stay where they are, with
        a reward of 0 and no step counted; an evaluation leaves its finished episodes so); finished ones are
        reset (their next reset continues their RNG).

        Returns ``(stepped_obs, next_obs, native, terminated, truncated, stepped_steps,
        next_steps, episode_return, episode_length, stepped_seen, next_seen, hull_x, fell, episode_body)``:
        ``stepped_*`` describe the observation the action led to (the final one for finished walkers),
        ``next_*`` the observation to act on next (a new episode's first one for
        finished walkers); ``*_seen`` are the same observations as the networks see them (with the body's
        observation noise; the very arrays ``*_obs`` without it); ``hull_x`` and ``fell`` (game over or off the
        left edge) describe the stepped state, before any reset. Episode entries are NaN / -1 for walkers that
        did not finish; ``episode_body`` is None, or with body ranges a list with each finished walker's body
        (`Body.as_dict`).
        """
        n = self.n
        stepped = np.empty((n, GYM_OBS_DIM), dtype=np.float32)
        stepped_seen = stepped if not self.perturbed else np.empty_like(stepped)
        native = np.empty(n, dtype=np.float64)
        terminated = np.empty(n, dtype=bool)
        hull_x = np.empty(n, dtype=np.float64)
        hull_y = np.empty(n, dtype=np.float64)  # for the batched lidar
        fell = np.empty(n, dtype=bool)
        for j, env in enumerate(self.envs):
            if active is not None and not active[j]:
                stepped[j], native[j], terminated[j], hull_x[j], fell[j] = self._last[j], 0.0, False, np.nan, False
                if self.perturbed:
                    stepped_seen[j] = self._last_seen[j]
                continue
            obs, reward, term, _, _ = env.step(actions[j])
            stepped[j] = obs
            native[j] = reward
            terminated[j] = term
            position = env.hull.position
            x = position.x
            hull_x[j] = x
            hull_y[j] = position.y
            fell[j] = env.game_over or x < 0
            if self.perturbed:
                stepped_seen[j] = seen(env, obs)
        if self.lidar is not None:
            stepping = np.arange(n) if active is None else np.flatnonzero(active)
            self._cast_rays(stepped, stepping, np.stack([hull_x[stepping], hull_y[stepping]], axis=-1))
        self.steps += 1 if active is None else np.asarray(active, dtype=np.int64)
        self.returns += native
        stepped_steps = self.steps.copy()
        truncated = stepped_steps >= self.max_cycles
        if active is not None:
            truncated &= np.asarray(active, dtype=bool)
        done = terminated | truncated
        episode_return = np.full(n, np.nan)
        episode_length = np.full(n, -1, dtype=np.int64)
        next_obs, next_seen = stepped, stepped_seen
        episode_body = None
        finished = np.flatnonzero(done)
        if finished.size:
            episode_return[finished] = self.returns[finished]
            episode_length[finished] = self.steps[finished]
            if self.perturbed:
                episode_body = [self.envs[j].body.as_dict() if done[j] else None for j in range(n)]
        if finished.size and self.auto_reset:  # without it (an evaluation) a walker stays at its episode's end
            next_obs = stepped.copy()
            next_seen = next_obs if not self.perturbed else stepped_seen.copy()
            for j in finished:
                next_obs[j] = self.envs[j].reset()[0]
                if self.perturbed:
                    next_seen[j] = seen(self.envs[j], next_obs[j])
            if self.lidar is not None:
                self._cast_rays(next_obs, finished, reset=True)
            self.steps[finished] = 0
            self.returns[finished] = 0.0
        self._last, self._last_seen = next_obs, next_seen
        return (
            stepped,
            next_obs,
            native,
            terminated,
            truncated,
            stepped_steps,
            self.steps.copy(),
            episode_return,
            episode_length,
            stepped_seen,
            next_seen,
            hull_x,
            fell,
            episode_body,
        )

    def _cast_rays(self, obs: np.ndarray, walkers: np.ndarray, position: np.ndarray | None = None,
                   reset: bool = False) -> None:
        """Fill the lidar entries of `obs` rows `walkers` from their hulls' positions (`position`, else read from the
        walkers) with `TerrainLidar`; after a reset their new terrains are loaded first."""
        if walkers.size == 0:
            return
        if reset:
            for j in walkers:
                self.lidar.load(int(j), self.envs[j])
        if position is None:
            position = [tuple(self.envs[j].hull.position) for j in walkers]
        obs[walkers, LIDAR_START:] = self.lidar.fractions(np.asarray(position, dtype=np.float32), walkers)

    def close(self) -> None:
        for env in self.envs:
            env.close()


def _answer(batch: WalkerBatch, command: str, payload):
    """A share's answer to ("step", actions or (actions, active)) or ("reset", [(seed, body), ...]), in a worker
    process or in this one."""
    if command == "step":
        actions, active = payload if isinstance(payload, tuple) else (payload, None)
        return batch.step(actions, active)
    if command == "reset":
        seeds, bodies = zip(*payload)
        return batch.reset(seeds, None if all(b is None for b in bodies) else bodies)
    raise ValueError(f"unknown command {command!r}")


def _worker(conn, n: int, hardcore: bool, max_cycles: int, body: BodyRanges | None, lidar_rays: bool = True,
            auto_reset: bool = True) -> None:
    """Worker process loop: owns a WalkerBatch, answers ("reset", seeds) / ("step", actions) / ("close", None)."""
    batch = WalkerBatch(n, hardcore, max_cycles, body, lidar_rays, auto_reset)
    try:
        while True:
            cmd, payload = conn.recv()
            if cmd == "close":
                break
            conn.send(_answer(batch, cmd, payload))
    except (EOFError, KeyboardInterrupt):
        pass
    finally:
        batch.close()
        conn.close()


class _RemoteBatch:
    """A WalkerBatch in a worker process, driven over a pipe."""

    def __init__(self, ctx, n: int, hardcore: bool, max_cycles: int, body: BodyRanges | None,
                 lidar_rays: bool = True, auto_reset: bool = True):
        self.n = n
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(target=_worker,
                                   args=(child, n, hardcore, max_cycles, body, lidar_rays, auto_reset), daemon=True)
        self.process.start()
        child.close()

    def send(self, cmd: str, payload: Any) -> None:
        self.conn.send((cmd, payload))

    def recv(self):
        try:
            return self.conn.recv()
        except (EOFError, ConnectionError) as e:
            code = self.process.exitcode
            raise RuntimeError(f"walker worker process {self.process.pid} died (exit code {code})") from e

    def close(self) -> None:
        try:
            self.conn.send(("close", None))
        except (BrokenPipeError, OSError):
            pass
        self.process.join(timeout=5)
        if self.process.is_alive():
            self.process.terminate()
        self.conn.close()


class JointWalkerVecEnv:
    """``num_envs`` per-joint walkers with batched, auto-resetting steps.

    Args:
        num_envs: number of environment copies.
        seed: env ``j`` is reset with ``seed + j`` at the first reset (later
            episodes continue each env's RNG, exactly like repeated
            ``parallel_env.reset()`` calls). None: unseeded.
        workers: processes stepping the physics (1 = in this process).
        start_method: multiprocessing start method for ``workers > 1``
            (default ``"spawn"``: safe with torch and threads already running).
        hardcore: as for ``parallel_env``.
        max_cycles: as for ``parallel_env``.
        neighbourhood_k: as for ``parallel_env``.
        lidar: as for ``parallel_env``.
        reward_weights: as for ``parallel_env``.
        reference: as for ``parallel_env``.
        include_phase_in_state: as for ``parallel_env``.
        include_phase_in_obs: as for ``parallel_env``.
        leg_phase_offset: as for ``parallel_env``.
        body: as for ``parallel_env``: env ``j``'s bodies are the ones ``parallel_env(body=...)`` draws after
            ``reset(seed=seed + j)`` and the resets that follow.
        lidar_rays: False skips the walkers' ten lidar ray casts (~40% of a walker's step) and reports the
            lidar entries of observations and state as NaN: for evaluations whose actors read no lidar (the
            per-joint controllers without ``lidar``); the physics, rewards and every other entry are unchanged.
        auto_reset: False leaves a finished env at its episode's end (its returned ``obs`` / ``state`` are the
            final ones) instead of starting its next episode, which an evaluation never plays: stepping it again
            before ``reset`` raises, so leave it out with ``active``.

    ``step`` returns ``(obs, state, rewards, terminated, truncated, infos)``:

    - ``obs[agent]``: ``(num_envs, spec.obs_dim(agent))`` float32;
    - ``state``: ``(num_envs, spec.state_dim)`` float32;
    - ``rewards``: ``(num_envs, 4)`` float32, columns in AGENTS order;
    - ``terminated`` / ``truncated``: ``(num_envs,)`` bool (truncated = time limit);
    - ``infos``: ``reward_native`` ``(N,)``, ``reward_goal`` ``(N,)``,
      ``reward_pose`` ``(N, 4)``, ``reward_velocity`` ``(N, 4)``, ``phase`` ``(N,)``
      (of the returned observation), ``final_observation`` (per-agent dict) and
      ``final_state``: the observation each action led to (for a finished env,
      its last one, for bootstrapping a truncated episode; when no env finished
      they are the very arrays returned as ``obs`` / ``state``), ``_episode`` (N,) bool:
      envs that finished, with ``episode_return`` (native gym return) and
      ``episode_length``, NaN / -1 elsewhere; ``stepped_observation`` (N, 24): the gym observation each action
      led to, without observation noise; ``hull_x`` (N,) and ``fell`` (N,) bool (game over, or off the left
      edge): of the state each action led to; with body ranges also ``episode_body`` (per env: the finished
      episode's ``Body.as_dict()``, None elsewhere).

    For finished envs the returned ``obs`` / ``state`` already belong to the next episode.
    """

    def __init__(
        self,
        num_envs: int,
        seed: int | None = None,
        workers: int = 1,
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
        start_method: str | None = None,
        lidar_rays: bool = True,
        auto_reset: bool = True,
    ):
        if int(num_envs) < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        if not 1 <= int(workers) <= int(num_envs):
            raise ValueError(f"workers must be in [1, num_envs={num_envs}], got {workers}")
        if int(max_cycles) < 1:
            raise ValueError(f"max_cycles must be >= 1, got {max_cycles}")
        self.num_envs = int(num_envs)
        self.seed = seed
        self.spec = JointWalkerSpec(neighbourhood_k, lidar, include_phase_in_state, include_phase_in_obs,
                                    leg_phase_offset)
        self.agents = AGENTS
        self._max_cycles = int(max_cycles)
        self.reference = resolve_reference(reference)
        self._ref_angles = self.reference.joint_angles.astype(np.float64)
        self._ref_speeds = self.reference.joint_speeds.astype(np.float64)
        self._weights = R.resolve_weights(reward_weights)
        self._table = R.WeightTable(self._weights)
        self._steps = np.zeros(self.num_envs, dtype=np.int64)
        self._gait = gait_terms.GaitSignals(self.num_envs, self.reference)
        self._needs_reset = True
        self._seeded = False
        self.auto_reset = bool(auto_reset)
        self._ended = np.zeros(self.num_envs, dtype=bool)  # without auto-reset: envs whose episode ended
        self.body_ranges = resolve_body_ranges(body)
        body_ranges = None if self.body_ranges.is_native else self.body_ranges

        self._local: WalkerBatch | None = None
        self._remotes: list[_RemoteBatch] = []
        if not lidar_rays and lidar:
            raise ValueError("lidar_rays=False leaves the lidar unread, but lidar=True puts it in the agents' "
                             "observations")
        self.lidar_rays = bool(lidar_rays)
        # The first share in this process, one worker process per other share.
        sizes = [len(c) for c in np.array_split(np.arange(self.num_envs), int(workers))]
        self._local = WalkerBatch(sizes[0], hardcore, self._max_cycles, body_ranges, self.lidar_rays, auto_reset)
        if len(sizes) > 1:
            ctx = mp.get_context(start_method or "spawn")
            try:
                self._remotes = [_RemoteBatch(ctx, n, hardcore, self._max_cycles, body_ranges, self.lidar_rays,
                                              auto_reset) for n in sizes[1:]]
            except BaseException:
                self.close()
                raise
        self.workers = int(workers)

    @property
    def max_cycles(self) -> int:
        """Episode step limit (fixed at construction: the walkers may live in worker processes)."""
        return self._max_cycles

    # ----- reward weights -----------------------------------------------------

    @property
    def reward_weights(self) -> dict[str, R.RewardWeights]:
        return dict(self._weights)

    def set_reward_weights(self, weights: R.RewardWeights | Mapping) -> None:
        """New weights (all agents, or ``{agent: RewardWeights}`` for some), used from the next ``step``.

        Unlike ``parallel_env`` (next reset), this applies immediately: the
        envs of a batch are at different points of their episodes, so there
        is no common episode boundary to wait for.
        """
        self._weights = R.resolve_weights(weights, self._weights)
        self._table = R.WeightTable(self._weights)

    # ----- stepping -----------------------------------------------------------

    def reset(self, seed: int | Sequence[int] | None = None, bodies: Sequence[Body | None] | None = None
              ) -> tuple[dict[str, np.ndarray], np.ndarray]:
        """Reset every env; returns ``(obs, state)``. ``seed`` seeds env ``j`` with ``seed + j``, or is one seed
        per env. ``bodies`` (with body ranges only): env ``j``'s body for this episode instead of a drawn one
        (None entries draw), as ``parallel_env.reset(options={"body": ...})``."""
        if seed is None and not self._seeded and self.seed is not None:
            seed = self.seed
        if seed is None:
            seeds = [None] * self.num_envs
        elif np.ndim(seed) == 0:
            seeds = [int(seed) + j for j in range(self.num_envs)]
        else:
            seeds = [int(s) for s in seed]
            if len(seeds) != self.num_envs:
                raise ValueError(f"reset got {len(seeds)} seeds for {self.num_envs} envs")
        if bodies is not None:
            if len(bodies) != self.num_envs:
                raise ValueError(f"reset got {len(bodies)} bodies for {self.num_envs} envs")
            if self.body_ranges.is_native and any(b is not None for b in bodies):
                raise ValueError("reset(bodies=...) needs an env made with body ranges (body=BodyRanges(...))")
        self._seeded = True
        if not self._remotes:
            obs, shown, hull_x, drawn = self._local.reset(seeds, bodies)
        else:
            pairs = list(zip(seeds, bodies if bodies is not None else [None] * self.num_envs))
            replies = self._on_shares("reset", pairs)
            obs, shown, hull_x = (np.concatenate(part) for part in list(zip(*replies))[:3])
            drawn = None if replies[0][3] is None else [body for reply in replies for body in reply[3]]
        self.reset_hull_x = hull_x
        """The hulls' x at the last reset (an evaluation's distance starts there)."""
        self.reset_bodies = drawn
        """With body ranges, each env's body at the last reset (`Body.as_dict`); else None."""
        self._steps[:] = 0
        self._obs = obs
        self._gait.reset(obs)
        self._needs_reset = False
        self._ended[:] = False
        phase = self.reference.phase(self._steps)
        return self.spec.split_observation(shown, phase), self.spec.build_state(shown, phase)

    def step(self, actions: np.ndarray, active: np.ndarray | None = None):
        """Apply ``actions`` ``(num_envs, 4)`` (columns in AGENTS order, i.e. spec.action_index).

        ``active`` ((num_envs,) bools): step only these envs; the others stay where they are (reward 0, no step
        counted), e.g. an evaluation's finished episodes."""
        if self._needs_reset:
            raise RuntimeError("call reset() before step()")
        actions = np.asarray(actions, dtype=np.float32)
        if actions.shape != (self.num_envs, len(AGENTS)):
            raise ValueError(f"actions must have shape ({self.num_envs}, {len(AGENTS)}), got {actions.shape}")
        stepping = self._ended if active is None else self._ended & np.asarray(active, dtype=bool)
        if stepping.any():
            raise RuntimeError(f"env {int(np.flatnonzero(stepping)[0])}'s episode has ended and auto_reset is off: "
                               "reset() first, or leave it out with `active`")
        if not self._remotes:
            out = self._local.step(actions, active)
        else:
            replies = self._on_shares("step", actions) if active is None else \
                self._on_shares("step", actions, np.asarray(active, dtype=bool))
            bodies = [reply[-1] for reply in replies]
            shares = [self._local.n] + [r.n for r in self._remotes]
            out = (*(np.concatenate(field) for field in zip(*(reply[:-1] for reply in replies))),
                   None if all(b is None for b in bodies) else
                   [row for b, n in zip(bodies, shares) for row in (b if b is not None else [None] * n)])
        (stepped, next_obs, native, terminated, truncated, stepped_steps, next_steps, ep_return, ep_length,
         stepped_seen, next_seen, hull_x, fell, ep_body) = out

        # Rewards of the transition, against the reference row aligned with the stepped observation.
        p = stepped_steps % self.reference.cycle_length
        stepped_phase = p / self.reference.cycle_length
        goal = R.goal_reward(stepped[:, HULL_VX], self.reference.mean_forward_speed)
        pose = R.pose_reward(stepped[:, JOINT_ANGLE], self._ref_angles[p])
        vel = R.velocity_reward(stepped[:, JOINT_SPEED], self._ref_speeds[p])
        rewards = R.combine(self._table, native, goal, pose, vel)
        gait_infos = {}
        if self._table.gait_on:  # off by default: the rewards are then exactly the native / eq. 1-2 terms
            signals = self._gait.step(stepped, stepped_phase)
            rewards = rewards + R.gait_rewards(self._table, signals)
            gait_infos = {f"reward_{name}": value for name, value in signals.items()}
        finished = terminated | truncated
        if finished.any():
            self._gait.reset(next_obs, finished)
            if not self.auto_reset:
                self._ended |= finished
        rewards = rewards.astype(np.float32)

        self._steps = next_steps
        self._obs = next_obs
        spec = self.spec
        phase = self.reference.phase(next_steps)
        # The networks get what they see (observation noise included); the rewards above used the clean one.
        obs = spec.split_observation(next_seen, phase)
        state = spec.build_state(next_seen, phase)
        if next_obs is stepped:
            # No env finished: the final observation is the returned one (same arrays, not copies).
            final_obs, final_state = obs, state
        else:
            final_obs = spec.split_observation(stepped_seen, stepped_phase)
            final_state = spec.build_state(stepped_seen, stepped_phase)
        infos = {
            "reward_native": native,
            "reward_goal": goal,
            "reward_pose": pose,
            "reward_velocity": vel,
            "phase": phase,
            "final_observation": final_obs,
            "final_state": final_state,
            "_episode": terminated | truncated,
            "episode_return": ep_return,
            "episode_length": ep_length,
            "stepped_observation": stepped,
            "hull_x": hull_x,
            "fell": fell,
            **gait_infos,
        }
        if ep_body is not None:
            infos["episode_body"] = ep_body
        return obs, state, rewards, terminated, truncated, infos

    def _on_shares(self, command: str, *columns) -> list:
        """Send each worker its slice of each of `columns` (one row per env; one column as is, several as a
        tuple), run this process's share meanwhile, then collect the replies in env order (this share first)."""
        start = self._local.n
        for remote in self._remotes:
            parts = tuple(column[start : start + remote.n] for column in columns)
            remote.send(command, parts[0] if len(parts) == 1 else parts)
            start += remote.n
        mine = tuple(column[: self._local.n] for column in columns)
        local = _answer(self._local, command, mine[0] if len(mine) == 1 else mine)
        return [local] + [remote.recv() for remote in self._remotes]

    @property
    def gym_observation(self) -> np.ndarray:
        """``(num_envs, 24)``: each env's current gym observation, without observation noise (what a scripted
        controller alongside the walkers reads, e.g. the cloning teacher)."""
        return self._obs

    @property
    def native_weights(self) -> np.ndarray:
        """``(4,)``: each agent's current weight of the native reward (``reward.native``, per schedule phase)."""
        return self._table.native

    def reference_actions(self) -> np.ndarray:
        """``(num_envs, 4)``: the reference gait's action at each env's current phase (for frozen agents)."""
        return self.reference.actions[self.reference.phase_index(self._steps)]

    @property
    def phase(self) -> np.ndarray:
        """``(num_envs,)``: reference phase of the current observations."""
        return self.reference.phase(self._steps)

    def close(self) -> None:
        if self._local is not None:
            self._local.close()
            self._local = None
        for remote in self._remotes:
            remote.close()
        self._remotes = []

    def __enter__(self) -> JointWalkerVecEnv:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass
