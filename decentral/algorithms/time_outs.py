"""Bootstrapping episodes cut by the time limit from the critic's value of the state they ended in.

A truncated episode did not end: its last reward is followed by the discounted value of the state the last
action led to, V(s_{t+1}). rsl_rl's PPO adds gamma * V(s_t) instead (the value of the state *before* the
last step, which it has at hand); the environment reports the real final state, so we use it.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict


def bootstrap_time_outs(critic, gamma: float, rewards: torch.Tensor, extras: dict) -> tuple[torch.Tensor, dict]:
    """Add gamma * V(final state) to the rewards of timed-out envs; returns (rewards, extras without time-outs).

    `rewards` is (E,) or (E, A); the critic returns (E, 1) or (E, A). `extras["final_state"]` is a TensorDict
    of the critic's observation groups for the state each action led to.
    """
    if "time_outs" not in extras:
        return rewards, extras
    time_outs = extras["time_outs"].to(rewards.device).float()
    rest = {key: value for key, value in extras.items() if key not in ("time_outs", "final_state")}
    if not time_outs.any():
        return rewards, rest
    if "final_state" not in extras:
        raise ValueError("time-outs need extras['final_state'] (the state each action led to) to bootstrap from")
    final: TensorDict = extras["final_state"]
    hidden = critic.get_hidden_state()
    with torch.inference_mode():
        values = critic(final).detach()
    critic.reset(hidden_state=hidden)  # a recurrent critic's rollout state must not see this extra pass
    values = values.reshape(rewards.shape[0], -1)
    bonus = gamma * values * time_outs.reshape(-1, 1)
    return rewards + bonus.reshape(rewards.shape), rest
