"""Agent specification of the per-joint walker: who sees what, who drives what.

This module is the single definition of the agent split. Both the PettingZoo
``parallel_env`` and the training path ``JointWalkerVecEnv`` build their
observations and assemble their actions from a :class:`JointWalkerSpec`, so the
two cannot drift apart.

BipedalWalker-v3's 24-dim observation (gymnasium ``bipedal_walker.py``)::

     0 hull angle          1 hull angular velocity   2 hull vx   3 hull vy
     4 hip_0 angle         5 hip_0 speed             6 knee_0 angle(+1)   7 knee_0 speed
     8 leg 0 contact
     9 hip_1 angle        10 hip_1 speed            11 knee_1 angle(+1)  12 knee_1 speed
    13 leg 1 contact
    14..23 lidar fractions

Action entry ``i`` sets the motor of ``joints[i]``; gymnasium creates the joints
leg by leg (hip then knee, leg 0 first), so the action order is
``hip_0, knee_0, hip_1, knee_1``, the same as :data:`AGENTS`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from gymnasium import spaces

AGENTS: tuple[str, ...] = ("hip_0", "knee_0", "hip_1", "knee_1")

GYM_OBS_DIM = 24
HULL = (0, 1, 2, 3)  # hull angle, angular velocity, vx, vy
HULL_VX = 2
LIDAR = tuple(range(14, 24))
# Per joint, in AGENTS order: observation index of its angle and of its speed.
JOINT_ANGLE = np.array([4, 6, 9, 11])
JOINT_SPEED = np.array([5, 7, 10, 12])
LEG_CONTACT = (8, 13)  # ground contact of the lower leg, per leg
JOINT_LEG = (0, 0, 1, 1)  # which leg each agent's joint belongs to
# The leg swap, an exact symmetry of the body (both legs hang from one hull anchor): each agent's twin on the
# other leg, hip_0 <-> hip_1 and knee_0 <-> knee_1.
LEG_SWAP: tuple[int, ...] = tuple(AGENTS.index(f"{a[:-1]}{1 - int(a[-1])}") for a in AGENTS)

# Body graph: hip-knee inside a leg, hip-hip across the hull.
# It is the chain knee_0 - hip_0 - hip_1 - knee_1, so k >= 3 sees every joint.
BODY_EDGES: tuple[tuple[str, str], ...] = (("hip_0", "knee_0"), ("hip_1", "knee_1"), ("hip_0", "hip_1"))

# Bounds of BipedalWalker-v3's observation space (gymnasium declares these;
# the per-agent spaces are the matching slices of it).
_PI = math.pi
GYM_OBS_LOW = np.array(
    [-_PI, -5.0, -5.0, -5.0, -_PI, -5.0, -_PI, -5.0, 0.0, -_PI, -5.0, -_PI, -5.0, 0.0] + [-1.0] * 10,
    dtype=np.float32,
)
GYM_OBS_HIGH = np.array(
    [_PI, 5.0, 5.0, 5.0, _PI, 5.0, _PI, 5.0, 5.0, _PI, 5.0, _PI, 5.0, 5.0] + [1.0] * 10,
    dtype=np.float32,
)


def hop_distances(agent: str) -> dict[str, int]:
    """Breadth-first hop count from ``agent`` to every joint in the body graph."""
    neighbours: dict[str, list[str]] = {a: [] for a in AGENTS}
    for a, b in BODY_EDGES:
        neighbours[a].append(b)
        neighbours[b].append(a)
    dist = {agent: 0}
    frontier = [agent]
    while frontier:
        nxt = []
        for a in frontier:
            for b in neighbours[a]:
                if b not in dist:
                    dist[b] = dist[a] + 1
                    nxt.append(b)
        frontier = nxt
    return dist


def _agent_obs_indices(agent: str, k: int, lidar: bool) -> np.ndarray:
    """Observation layout of one agent (MaMuJoCo's ``agent_obsk``, in BipedalWalker terms).

    Layout: own angle, own speed, own leg's contact, hull (angle, angular
    velocity, vx, vy), then the joints within ``k`` hops (angle, speed) sorted by
    hop count and same leg before the other leg, then the other leg's contact if
    one of its joints is visible, then the 10 lidar fractions if ``lidar``.
    The ordering is mirror-symmetric: hip_0 and hip_1 (knee_0 and knee_1) get
    the same layout with the legs swapped, which makes weight sharing between
    the two legs possible.
    """
    i = AGENTS.index(agent)
    own_leg = JOINT_LEG[i]
    idx = [int(JOINT_ANGLE[i]), int(JOINT_SPEED[i]), LEG_CONTACT[own_leg], *HULL]
    dist = hop_distances(agent)
    seen = [a for a in AGENTS if a != agent and dist[a] <= k]
    seen.sort(key=lambda a: (dist[a], JOINT_LEG[AGENTS.index(a)] != own_leg))
    other_leg_seen = False
    for a in seen:
        j = AGENTS.index(a)
        idx += [int(JOINT_ANGLE[j]), int(JOINT_SPEED[j])]
        other_leg_seen |= JOINT_LEG[j] != own_leg
    if other_leg_seen:
        idx.append(LEG_CONTACT[1 - own_leg])
    if lidar:
        idx += list(LIDAR)
    return np.array(idx, dtype=np.intp)


@dataclass(frozen=True)
class JointWalkerSpec:
    """Which observation entries each agent sees and which action entry it drives.

    Args:
        neighbourhood_k: body-graph hops an agent sees beyond its own joint
            (0 = own joint, own leg contact and hull only; 3 or more = all joints).
        lidar: append the 10 lidar fractions to every agent's observation.
        include_phase_in_state: append ``sin(2 pi phase), cos(2 pi phase)`` of the
            reference gait to the global state (``state_dim`` 26 instead of 24).
        include_phase_in_obs: append the same two entries to every agent's observation: a clock that the
            decentral actors share (a rhythm command from outside the leg circuits, as a descending drive),
            so that a policy can follow a reference gait in time, as DeepMimic-style imitation does.
        leg_phase_offset: a clock per leg (with ``include_phase_in_obs``): leg 1's agents see the phase shifted by
            this fraction of a cycle, ``sin, cos(2 pi (phase + offset))``, leg 0's the phase itself. At 0.5 on the
            bilateral controller (one hip and one knee network for both legs) leg 1 runs leg 0's program half a
            cycle later, so the legs alternate by construction once the policy uses its clock; a leg swap is then
            a half-cycle shift of time (`tests/controller/test_leg_clock.py`).
    """

    neighbourhood_k: int = 1
    lidar: bool = False
    include_phase_in_state: bool = False
    include_phase_in_obs: bool = False
    leg_phase_offset: float = 0.0
    agents: tuple[str, ...] = field(default=AGENTS, init=False)
    obs_indices: dict[str, np.ndarray] = field(init=False, repr=False, compare=False)
    action_index: dict[str, int] = field(init=False, repr=False, compare=False)
    _obs_spaces: dict[str, spaces.Box] = field(init=False, repr=False, compare=False)
    _act_spaces: dict[str, spaces.Box] = field(init=False, repr=False, compare=False)
    _state_space: spaces.Box = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if isinstance(self.neighbourhood_k, bool) or not isinstance(self.neighbourhood_k, (int, np.integer)):
            raise TypeError(f"neighbourhood_k must be an int, got {self.neighbourhood_k!r}")
        if self.neighbourhood_k < 0:
            raise ValueError(f"neighbourhood_k must be >= 0, got {self.neighbourhood_k}")
        offset = float(self.leg_phase_offset)
        if not 0.0 <= offset < 1.0:
            raise ValueError(f"leg_phase_offset must be in [0, 1), got {self.leg_phase_offset}")
        if offset and not self.include_phase_in_obs:
            raise ValueError("leg_phase_offset shifts the clock of include_phase_in_obs, which is off")
        object.__setattr__(self, "leg_phase_offset", offset)
        obs_indices = {a: _agent_obs_indices(a, int(self.neighbourhood_k), bool(self.lidar)) for a in AGENTS}
        if self.include_phase_in_obs:
            # Entries 24, 25 of the gym observation with the phase features appended (sin, cos); with a clock per
            # leg, 26, 27 are leg 1's (the phase shifted by leg_phase_offset).
            clock = {0: [GYM_OBS_DIM, GYM_OBS_DIM + 1],
                     1: [GYM_OBS_DIM + 2, GYM_OBS_DIM + 3] if offset else [GYM_OBS_DIM, GYM_OBS_DIM + 1]}
            obs_indices = {a: np.concatenate([idx, clock[int(a[-1])]]) for a, idx in obs_indices.items()}
        for idx in obs_indices.values():
            idx.setflags(write=False)  # shared by every env built on this spec
        # frozen dataclass: derived fields are set once, here.
        object.__setattr__(self, "obs_indices", obs_indices)
        object.__setattr__(self, "action_index", {a: i for i, a in enumerate(AGENTS)})
        low = np.concatenate([GYM_OBS_LOW, -np.ones(4, np.float32)])  # bounds of the entries indexed above
        high = np.concatenate([GYM_OBS_HIGH, np.ones(4, np.float32)])
        object.__setattr__(
            self,
            "_obs_spaces",
            {a: spaces.Box(low[idx], high[idx], dtype=np.float32) for a, idx in obs_indices.items()},
        )
        one = np.ones(1, dtype=np.float32)
        object.__setattr__(self, "_act_spaces", {a: spaces.Box(-one, one, dtype=np.float32) for a in AGENTS})
        low, high = GYM_OBS_LOW, GYM_OBS_HIGH
        if self.include_phase_in_state:
            low = np.concatenate([low, -np.ones(2, np.float32)])
            high = np.concatenate([high, np.ones(2, np.float32)])
        object.__setattr__(self, "_state_space", spaces.Box(low, high, dtype=np.float32))

    def obs_dim(self, agent: str) -> int:
        return int(self.obs_indices[agent].shape[0])

    @property
    def state_dim(self) -> int:
        return GYM_OBS_DIM + (2 if self.include_phase_in_state else 0)

    def observation_space(self, agent: str) -> spaces.Box:
        """The agent's observation space; the same object on every call."""
        return self._obs_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        """``Box(-1, 1, (1,))``; the same object on every call."""
        return self._act_spaces[agent]

    @property
    def state_space(self) -> spaces.Box:
        return self._state_space

    def split_observation(self, obs: np.ndarray, phase: np.ndarray | float | None = None) -> dict[str, np.ndarray]:
        """Per-agent observations (new arrays) from gym observations of shape ``(24,)`` or ``(N, 24)``; ``phase``
        (the reference phase, in [0, 1)) is needed with ``include_phase_in_obs``."""
        if self.include_phase_in_obs:
            if phase is None:
                raise ValueError("split_observation needs the reference phase: the spec has include_phase_in_obs")
            clocks = [_phase_features(phase, obs.ndim)]
            if self.leg_phase_offset:  # leg 1's clock
                clocks.append(_phase_features(np.asarray(phase, dtype=np.float64) + self.leg_phase_offset, obs.ndim))
            obs = np.concatenate([obs, *clocks], axis=-1)
        if obs.ndim == 1:
            return {a: obs[idx] for a, idx in self.obs_indices.items()}
        # take() is about twice as fast as fancy indexing on (N, 24) batches.
        return {a: obs.take(idx, axis=-1) for a, idx in self.obs_indices.items()}

    def build_state(self, obs: np.ndarray, phase: np.ndarray | float | None = None) -> np.ndarray:
        """Global state for the shared critic: the gym observation (+ reference phase)."""
        if not self.include_phase_in_state:
            return obs
        return np.concatenate([obs, _phase_features(phase, obs.ndim)], axis=-1)


def _phase_features(phase: np.ndarray | float, ndim: int) -> np.ndarray:
    """``sin(2 pi phase), cos(2 pi phase)`` as float32: ``(2,)`` for one observation (a scalar phase), ``(N, 2)``
    for a batch (phases ``(N,)``)."""
    angle = 2.0 * np.pi * np.asarray(phase, dtype=np.float64)
    extra = np.stack([np.sin(angle), np.cos(angle)], axis=-1).astype(np.float32)
    if extra.ndim != ndim:
        raise ValueError(f"phase of shape {np.shape(phase)} does not match observations with {ndim} dimension(s)")
    return extra


@dataclass(frozen=True)
class WalkerOptions:
    """The options that define a per-joint walker, in one place: `parallel_env(**options.as_kwargs())` and
    `JointWalkerVecEnv(n, **options.as_kwargs())` build the same walker, and `spec()` its agent split."""

    hardcore: bool = False
    max_cycles: int = 1600  # BipedalWalker-v3's own time limit
    neighbourhood_k: int = 1
    lidar: bool = False
    include_phase_in_state: bool = False
    include_phase_in_obs: bool = False
    leg_phase_offset: float = 0.0
    body: object = None  # envs.joint_walker.body.BodyRanges, or None: the native walker

    def spec(self) -> JointWalkerSpec:
        return JointWalkerSpec(self.neighbourhood_k, self.lidar, self.include_phase_in_state, self.include_phase_in_obs,
                               self.leg_phase_offset)

    def as_kwargs(self) -> dict:
        return {"hardcore": self.hardcore, "max_cycles": self.max_cycles, "neighbourhood_k": self.neighbourhood_k,
                "lidar": self.lidar, "include_phase_in_state": self.include_phase_in_state,
                "include_phase_in_obs": self.include_phase_in_obs, "leg_phase_offset": self.leg_phase_offset,
                "body": self.body}
