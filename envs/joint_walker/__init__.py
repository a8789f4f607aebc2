"""BipedalWalker-v3 with one agent per joint (PettingZoo conventions).

- ``parallel_env(**kwargs)``: a PettingZoo ParallelEnv; ``env(**kwargs)``: the AEC
  version (PettingZoo's converter plus its usual wrappers); ``raw_env(**kwargs)``:
  the AEC version without wrappers. ``render_mode="human"`` opens a pygame window like
  gymnasium's BipedalWalker (drawn at every step); ``"rgb_array"`` returns frames from ``render()``.
- ``JointWalkerVecEnv``: the batched training path, same agent spec and rewards.
- ``JointWalkerSpec``: which observation entries each agent sees, which action entry it drives.
- ``RewardWeights``: per-agent weights of the native, goal and imitation rewards.
- ``ReferenceGait`` / ``load_reference_gait`` / ``default_reference_gait`` / ``alternating_reference_gait`` /
  ``convert_seed_reference``: the reference gait for the imitation and goal rewards.
"""

from .parallel import JointWalkerParallelEnv, env, metadata, parallel_env, raw_env
from .reference import (
    NAMED_GAITS,
    ReferenceGait,
    alternating_reference_gait,
    convert_seed_reference,
    default_reference_gait,
    gait_from_trajectory,
    load_reference_gait,
    procedural_gait,
    record_gait,
)
from .rewards import SEED_IMITATION_WEIGHTS, RewardWeights
from .spec import AGENTS, JointWalkerSpec, WalkerOptions
from .vector import JointWalkerVecEnv

__all__ = [
    "NAMED_GAITS",
    "AGENTS",
    "JointWalkerParallelEnv",
    "JointWalkerSpec",
    "JointWalkerVecEnv",
    "WalkerOptions",
    "ReferenceGait",
    "RewardWeights",
    "SEED_IMITATION_WEIGHTS",
    "convert_seed_reference",
    "alternating_reference_gait",
    "default_reference_gait",
    "env",
    "gait_from_trajectory",
    "load_reference_gait",
    "metadata",
    "parallel_env",
    "procedural_gait",
    "raw_env",
    "record_gait",
]
