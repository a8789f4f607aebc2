"""Reference gaits for the imitation and goal rewards: format, loader, converters.

A reference gait is one gait cycle of ``T`` steps, in gym observation units and
agent order (hip_0, knee_0, hip_1, knee_1). At episode step ``t`` (``t = 0`` is
the reset observation) the environment compares the walker with row
``t mod T`` (:meth:`ReferenceGait.phase_index`); ``phase = (t mod T) / T``.

``.npz`` format (``np.load(path, allow_pickle=False)`` reads it):

=====================  =========  ==========================================
key                    shape      meaning
=====================  =========  ==========================================
``format``             ()         ``"joint_walker_reference_gait/1"``
``joint_angles``       (T, 4)     joint angles, observation units (knee + 1)
``joint_speeds``       (T, 4)     joint speeds, observation units
``hull_velocity``      (T, 2)     hull vx, vy, observation units
``actions``            (T, 4)     action taken at each row, in [-1, 1]
``mean_forward_speed`` ()         mean hull vx over the cycle (eq. 2's v_ref)
``cycle_length``       ()         T
``source``             ()         free text: where the gait comes from
=====================  =========  ==========================================

Row ``t`` holds the observation *before* ``actions[t]`` is applied, so a
frozen agent that plays ``actions[phase_index(t)]`` replays the recorded gait.
"""

from __future__ import annotations

import functools
import os
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .spec import HULL_VX, JOINT_ANGLE, JOINT_SPEED

FORMAT = "joint_walker_reference_gait/1"
#: The project's own reference gait, once one is recorded from a trained policy.
SHIPPED_GAIT_PATH = Path(__file__).with_name("data") / "reference_gait.npz"
#: An alternating gait (the hips swing in anti-phase and pass each other), recorded from the project's first walker
#: that alternates (data/README.md): the reference of `env.reference: alternating`, for imitating alternation.
ALTERNATING_GAIT_PATH = Path(__file__).with_name("data") / "reference_gait_alternating.npz"

_ARRAY_FIELDS = {"joint_angles": 4, "joint_speeds": 4, "hull_velocity": 2, "actions": 4}


@dataclass(frozen=True, eq=False)
class ReferenceGait:
    """One cycle of a reference gait (see the module docstring for units and layout)."""

    joint_angles: np.ndarray
    joint_speeds: np.ndarray
    hull_velocity: np.ndarray
    actions: np.ndarray
    mean_forward_speed: float
    cycle_length: int
    source: str = ""

    def __post_init__(self) -> None:
        length = int(self.cycle_length)
        if length < 1:
            raise ValueError(f"cycle_length must be >= 1, got {self.cycle_length}")
        for name, width in _ARRAY_FIELDS.items():
            arr = np.array(getattr(self, name), dtype=np.float32)  # a private, read-only copy
            if arr.shape != (length, width):
                raise ValueError(f"ReferenceGait.{name} must have shape ({length}, {width}), got {arr.shape}")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"ReferenceGait.{name} has non-finite values")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        if np.any(np.abs(self.actions) > 1.0):
            raise ValueError("ReferenceGait.actions must lie in [-1, 1] (clip raw policy outputs first)")
        if not np.isfinite(self.mean_forward_speed):
            raise ValueError("mean_forward_speed must be finite")
        object.__setattr__(self, "cycle_length", length)
        object.__setattr__(self, "mean_forward_speed", float(self.mean_forward_speed))
        object.__setattr__(self, "source", str(self.source))

    def phase_index(self, step):
        """Row of the gait aligned with episode step ``step`` (int or integer array)."""
        if isinstance(step, (int, np.integer)):
            return int(step) % self.cycle_length
        return np.asarray(step) % self.cycle_length

    def phase(self, step):
        """Phase in [0, 1) of episode step ``step`` (int or integer array)."""
        return self.phase_index(step) / self.cycle_length

    def save(self, path: str | os.PathLike) -> Path:
        """Write the ``.npz`` file atomically (a temporary file in the same folder, then rename)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        try:
            with os.fdopen(fd, "wb") as f:
                np.savez(
                    f,
                    format=np.array(FORMAT),
                    joint_angles=self.joint_angles,
                    joint_speeds=self.joint_speeds,
                    hull_velocity=self.hull_velocity,
                    actions=self.actions,
                    mean_forward_speed=np.array(self.mean_forward_speed),
                    cycle_length=np.array(self.cycle_length),
                    source=np.array(self.source),
                )
            umask = os.umask(0)  # mkstemp makes 0600 files: give it the permissions a plain open() would
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        return path


def load_reference_gait(path: str | os.PathLike) -> ReferenceGait:
    """Read a gait written by :meth:`ReferenceGait.save`."""
    with np.load(path, allow_pickle=False) as data:
        fmt = str(data["format"]) if "format" in data else "<missing>"
        if fmt != FORMAT:
            raise ValueError(f"{path}: not a reference gait file (format {fmt!r}, expected {FORMAT!r})")
        return ReferenceGait(
            joint_angles=data["joint_angles"],
            joint_speeds=data["joint_speeds"],
            hull_velocity=data["hull_velocity"],
            actions=data["actions"],
            mean_forward_speed=float(data["mean_forward_speed"]),
            cycle_length=int(data["cycle_length"]),
            source=str(data["source"]),
        )


def estimate_cycle_length(angles: np.ndarray, min_period: int = 8, max_period: int | None = None, rel: float = 0.8) -> int:
    """Gait period in steps, from the autocorrelation of the joint angles ``(T, J)``.

    Takes the *smallest* lag at a local maximum of the autocorrelation whose
    value is at least ``rel`` times the largest one: multiples of the period
    score about as high as the period itself, and the fundamental is wanted.
    """
    x = np.asarray(angles, dtype=np.float64)
    x = x - x.mean(axis=0)
    n = x.shape[0]
    max_period = n // 2 if max_period is None else min(max_period, n - 1)
    energy = np.mean(np.sum(x * x, axis=1))
    if energy == 0.0 or max_period <= min_period:
        raise ValueError("cannot estimate a cycle length: trajectory too short or constant")
    lags = np.arange(min_period - 1, max_period + 2)
    ac = np.array([np.mean(np.sum(x[:-k] * x[k:], axis=1)) for k in lags]) / energy
    peaks = [i for i in range(1, len(lags) - 1) if ac[i] >= ac[i - 1] and ac[i] >= ac[i + 1] and ac[i] > 0]
    if not peaks:
        raise ValueError("cannot estimate a cycle length: no periodicity found")
    best = max(ac[i] for i in peaks)
    return int(next(lags[i] for i in peaks if ac[i] >= rel * best))


def gait_from_trajectory(
    states: np.ndarray,
    actions: np.ndarray,
    *,
    skip: int = 0,
    cycle_length: int | None = None,
    source: str = "",
) -> ReferenceGait:
    """Cut one gait cycle out of a recorded trajectory.

    Args:
        states: gym observations ``(T or T + 1, 24)``; ``states[t]`` is the one
            ``actions[t]`` was taken from.
        actions: ``(T, 4)``; clipped to [-1, 1] (BipedalWalker only uses the
            sign and the clipped magnitude, so clipping does not change the motion).
        skip: initial steps left out (start-up transient) from the period
            estimate and from the cycle.
        cycle_length: the period; estimated by :func:`estimate_cycle_length` if None.

    Of all windows of one period after ``skip``, the one whose end state is
    closest to its start state (joint angles and speeds) is kept, so the cycle
    wraps around with the smallest jump.
    """
    states = np.asarray(states, dtype=np.float64)
    actions = np.clip(np.asarray(actions, dtype=np.float64), -1.0, 1.0)
    t = actions.shape[0]
    if states.ndim != 2 or states.shape[1] != 24 or states.shape[0] not in (t, t + 1):
        raise ValueError(f"states must have shape ({t} or {t + 1}, 24), got {states.shape}")
    if actions.ndim != 2 or actions.shape[1] != 4:
        raise ValueError(f"actions must have shape (T, 4), got {actions.shape}")
    joints = np.concatenate([states[:, JOINT_ANGLE], states[:, JOINT_SPEED]], axis=1)
    if cycle_length is None:
        cycle_length = estimate_cycle_length(states[skip:t, JOINT_ANGLE])
    length = int(cycle_length)
    last_start = min(t - length, states.shape[0] - 1 - length)  # window end state must exist
    if last_start < skip:
        # No state after the window (e.g. a whole recorded episode): take the last full window.
        last_start = t - length
        if last_start < skip:
            raise ValueError(f"trajectory of {t} steps is too short for skip={skip} and a {length}-step cycle")
        start = last_start
    else:
        starts = np.arange(skip, last_start + 1)
        jump = np.sum((joints[starts + length] - joints[starts]) ** 2, axis=1)
        start = int(starts[np.argmin(jump)])
    window = slice(start, start + length)
    return ReferenceGait(
        joint_angles=states[window, JOINT_ANGLE],
        joint_speeds=states[window, JOINT_SPEED],
        hull_velocity=states[window, HULL_VX : HULL_VX + 2],
        actions=actions[window],
        mean_forward_speed=float(states[window, HULL_VX].mean()),
        cycle_length=length,
        source=f"{source} [steps {start}..{start + length - 1}]" if source else f"steps {start}..{start + length - 1}",
    )


def convert_seed_reference(
    states_npy: str | os.PathLike,
    actions_npy: str | os.PathLike,
    *,
    skip: int = 100,
    whole_episode: bool = False,
) -> ReferenceGait:
    """Convert the seed project's arrays (``BW_ref_states2.npy`` 501 x 24, ``BW_ref_actions2.npy`` 500 x 4).

    The actions are the seed policy's raw means (|a| up to ~12) and are clipped
    to [-1, 1]. By default one cycle is cut out after ``skip`` start-up steps
    (period from the autocorrelation, about 16 steps: the seed gait is
    asymmetric, hip_1 does the stepping). With ``whole_episode=True`` the 500
    recorded steps are the "cycle", which reproduces the seed's own alignment
    (reference state ``t`` at episode step ``t``) for up to 500 steps.
    """
    states = np.load(states_npy, allow_pickle=False)
    actions = np.load(actions_npy, allow_pickle=False)
    source = f"seed reference {Path(states_npy).name} + {Path(actions_npy).name}"
    if whole_episode:
        return gait_from_trajectory(states, actions, skip=0, cycle_length=actions.shape[0], source=source)
    return gait_from_trajectory(states, actions, skip=skip, source=source)


def record_gait(
    policy: Callable[[np.ndarray], np.ndarray],
    *,
    seed: int = 0,
    steps: int = 600,
    skip: int = 200,
    hardcore: bool = False,
    cycle_length: int | None = None,
    source: str = "",
) -> ReferenceGait:
    """Run ``policy`` (gym observation -> 4 actions) in the raw BipedalWalker and cut one cycle.

    This is how the project records its own gait from a trained policy: the
    recorded angles, speeds and actions come from the real physics, so they
    are consistent with each other.
    """
    from .walker import Walker

    env = Walker(hardcore=hardcore)
    try:
        obs, _ = env.reset(seed=seed)
        states, actions = [obs], []
        for t in range(steps):
            action = np.asarray(policy(obs), dtype=np.float32).reshape(4)
            actions.append(action)
            obs, _, terminated, _, _ = env.step(action)
            states.append(obs)
            if terminated:
                raise RuntimeError(f"the walker fell or finished at step {t + 1} of {steps} while recording a gait")
    finally:
        env.close()
    return gait_from_trajectory(np.array(states), np.array(actions), skip=skip, cycle_length=cycle_length, source=source)


def procedural_gait() -> ReferenceGait:
    """The default gait until the project ships a recorded one.

    Procedure: run gymnasium's own scripted walking controller
    (``BipedalWalkerHeuristics``, a hip/knee PD state machine) in the normal
    terrain with seed 0 for 1000 steps, drop the first 200 (start-up), estimate
    the period (63 steps: one stride of each leg) by autocorrelation and keep
    the cycle that wraps around with the smallest jump. The controller reacts
    to contacts, so its strides vary (26 to 76 steps per leg); 800 steps are
    enough for the one-stride period to dominate the autocorrelation. Deterministic for a
    given gymnasium/Box2D version. A PD controller tracking open-loop
    phase-shifted sinusoids was tried first: it fell or barely moved.
    """
    from gymnasium.envs.box2d.bipedal_walker import BipedalWalkerHeuristics

    controller = BipedalWalkerHeuristics()
    return record_gait(
        lambda obs: controller.step_heuristic(obs).copy(),
        seed=0,
        steps=1000,
        skip=200,
        source="procedural: gymnasium BipedalWalkerHeuristics, seed 0",
    )


@functools.lru_cache(maxsize=1)
def default_reference_gait() -> ReferenceGait:
    """The shipped gait ``data/reference_gait.npz`` if present, else :func:`procedural_gait` (cached)."""
    if SHIPPED_GAIT_PATH.is_file():
        return load_reference_gait(SHIPPED_GAIT_PATH)
    return procedural_gait()


@functools.lru_cache(maxsize=1)
def alternating_reference_gait() -> ReferenceGait:
    """The shipped alternating gait ``data/reference_gait_alternating.npz`` (cached)."""
    return load_reference_gait(ALTERNATING_GAIT_PATH)


#: The reference gaits `env.reference` can name instead of a file path (`procedural`: the default of runs before
#: the recorded gait shipped).
NAMED_GAITS = {"default": default_reference_gait, "alternating": alternating_reference_gait,
               "procedural": procedural_gait}
