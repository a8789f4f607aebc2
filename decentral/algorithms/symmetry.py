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

from envs.joint_walker.spec import AGENTS, GYM_OBS_DIM, JOINT_ANGLE, LEG_CONTACT

_LEG_0 = list(range(int(JOINT_ANGLE[0]), LEG_CONTACT[0] + 1))  # 4..8
_LEG_1 = list(range(int(JOINT_ANGLE[2]), LEG_CONTACT[1] + 1))  # 9..13
OBS_MIRROR = list(range(GYM_OBS_DIM))
OBS_MIRROR[_LEG_0[0]:_LEG_0[-1] + 1], OBS_MIRROR[_LEG_1[0]:_LEG_1[-1] + 1] = _LEG_1, _LEG_0
ACTION_MIRROR = [AGENTS.index(f"{a[:-1]}{1 - int(a[-1])}") for a in AGENTS]  # hip_0 <-> hip_1, knee_0 <-> knee_1
AGENT_MIRROR = {a: AGENTS[k] for a, k in zip(AGENTS, ACTION_MIRROR)}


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
