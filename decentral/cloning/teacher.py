"""The teacher: gymnasium's scripted walker (`BipedalWalkerHeuristics`), one state machine per environment.

The heuristic is stateful (which leg swings, which of its three states it is in, the supporting knee's target),
and its state advances only from the observations it is given. In DAgger the walker is driven by the student, so
each environment's teacher must be stepped on every state that environment visits, in order, and restarted with
the episode: then its label for a state is the action gymnasium's own controller would take there, given the
same history. The gymnasium class itself is used (not a re-implementation), so the labels are its actions
exactly, quirks included (a knee target of exactly 0.0 counts as no target in its `if knee_targ[0]:`).
"""

from __future__ import annotations

import numpy as np

from envs.joint_walker.spec import GYM_OBS_DIM


def _fresh():
    from gymnasium.envs.box2d.bipedal_walker import BipedalWalkerHeuristics

    return BipedalWalkerHeuristics()


class HeuristicTeacher:
    """`n` copies of gymnasium's heuristic walker controller, one per environment of a batch."""

    def __init__(self, n: int) -> None:
        self.n = int(n)
        self.controllers = [_fresh() for _ in range(self.n)]

    def reset(self, done: np.ndarray | None = None) -> None:
        """Restart the state machines of the environments where `done` (all when None): a new episode."""
        rows = range(self.n) if done is None else np.flatnonzero(done)
        for j in rows:
            self.controllers[j] = _fresh()

    def label(self, gym_obs: np.ndarray) -> np.ndarray:
        """The teacher's actions (n, 4) in agent order for the gym observations (n, 24) the walkers are in now;
        advances every state machine by one step (so call it exactly once per environment step)."""
        gym_obs = np.asarray(gym_obs)
        if gym_obs.shape != (self.n, GYM_OBS_DIM):
            raise ValueError(f"expected gym observations of shape ({self.n}, {GYM_OBS_DIM}), got {gym_obs.shape}")
        # The heuristic returns its own action array (and keeps it as state): copy it out.
        return np.stack([np.array(c.step_heuristic(s), dtype=np.float32) for c, s in zip(self.controllers, gym_obs)])
