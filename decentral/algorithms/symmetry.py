"""Leg-swap symmetry of BipedalWalker for rsl_rl's `Symmetry` extension (`ppo.symmetry`, the MLP baseline).

The walker's two legs hang from one hull anchor, so exchanging them is an exact symmetry of the body and of the
native reward: the mirrored observation swaps leg 0's block (hip angle, hip speed, knee angle, knee speed,
contact: indices 4-8) with leg 1's (9-13) and keeps the hull and lidar; the mirrored action swaps (hip_0, knee_0)
with (hip_1, knee_1), and the per-agent observation groups are exchanged the same way. rsl_rl calls `mirror_walker(env=, obs=, actions=)` with a batch and expects the original
batch followed by its mirrored copy.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict

from envs.joint_walker.spec import AGENTS, GYM_OBS_DIM, JOINT_ANGLE, JOINT_SPEED, LEG_CONTACT, LEG_SWAP

ACTION_MIRROR = list(LEG_SWAP)
AGENT_MIRROR = {a: AGENTS[k] for a, k in zip(AGENTS, LEG_SWAP)}
OBS_MIRROR = list(range(GYM_OBS_DIM))  # each joint's angle and speed from its twin's, the contacts exchanged
for _i, _j in enumerate(LEG_SWAP):
    OBS_MIRROR[JOINT_ANGLE[_i]], OBS_MIRROR[JOINT_SPEED[_i]] = int(JOINT_ANGLE[_j]), int(JOINT_SPEED[_j])
OBS_MIRROR[LEG_CONTACT[0]], OBS_MIRROR[LEG_CONTACT[1]] = LEG_CONTACT[1], LEG_CONTACT[0]


def mirrored_state(state: torch.Tensor) -> torch.Tensor:
    """The walker observation (..., 24) with the legs exchanged."""
    if state.shape[-1] != GYM_OBS_DIM:
        raise ValueError(f"leg-swap symmetry needs the {GYM_OBS_DIM}-entry walker observation, got {state.shape[-1]} "
                         f"(the reference-gait phase in the state has no leg-swap image)")
    return state[..., OBS_MIRROR]


def mirror_walker(env=None, obs: TensorDict | None = None, actions: torch.Tensor | None = None):
    """(observations, actions), each the original batch followed by its leg-swapped copy (None stays None)."""
    obs_out = None
    if obs is not None:
        mirrored = obs.clone()
        for key in obs.keys():
            if key in AGENT_MIRROR:  # per-agent groups: their layouts are mirror images (envs/joint_walker/spec.py)
                mirrored[key] = obs[AGENT_MIRROR[key]]
            elif key == "state":
                mirrored[key] = mirrored_state(obs[key])
            else:
                raise ValueError(f"no leg-swap image known for observation group {key!r}")
        obs_out = torch.cat([obs, mirrored], dim=0)
    actions_out = None if actions is None else torch.cat([actions, actions[..., ACTION_MIRROR]], dim=0)
    return obs_out, actions_out
