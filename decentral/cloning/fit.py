"""Fitting the actor's action mean to the teacher's labels, and the action error it reaches.

The loss is the squared error of the action mean, with one exception that matters for this teacher: the walker
clips actions to [-1, 1] and the heuristic's labels often sit exactly there (its PD terms saturate), so where a
label is +-1 a mean beyond it is not an error (the executed action is the same) and is not pulled back. Inside
[-1, 1] it is the plain MSE. The reported *action error* is the MSE of the executed (clipped) action.

The networks are recurrent, so the fit runs whole episodes forward in time (`BrainRNNUnion.forward_sequence`),
cut into chunks of `chunk` steps: each chunk starts from the state the previous chunk ended in, detached
(truncated backpropagation through time), and the optimiser steps once per chunk. The observation normalisers
are set from the aggregated data before fitting and held still during it.
"""

from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict

from decentral.cloning.teacher_term import saturating_error
from decentral.cloning.dataset import Episode, padded
from envs.joint_walker import AGENTS


def _means(actor, obs: dict[str, torch.Tensor], hidden: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Action means (T, B, 4) of a chunk and the state after it."""
    length, batch = obs[AGENTS[0]].shape[:2]
    inputs = actor._net_inputs(TensorDict(obs, batch_size=[length, batch]))
    outputs, hidden = actor.union.forward_sequence(inputs, hidden)
    return actor._actions_from(outputs), hidden


def update_normalizers(actor, episodes: list[Episode]) -> None:
    """Feed every step of `episodes` to the actor's observation normalisers (what PPO does with its rollouts)."""
    if not actor.obs_normalization:
        return
    actor.train()
    data = TensorDict({a: torch.from_numpy(np.concatenate([e.obs[a] for e in episodes])) for a in AGENTS},
                      batch_size=[sum(len(e) for e in episodes)])
    actor.update_normalization(data)
    actor.eval()


def fit(actor, episodes: list[Episode], *, epochs: int, chunk: int, batch: int, optimizer: torch.optim.Optimizer,
        rng: np.random.Generator, between=lambda: None) -> float:
    """`epochs` passes over `episodes` in shuffled mini-batches of `batch` episodes, one optimiser step per chunk;
    returns the mean loss (per labelled step) of the last epoch."""
    actor.train()
    params = [p for p in actor.parameters() if p.requires_grad]
    last = float("nan")
    for _ in range(epochs):
        order = rng.permutation(len(episodes))
        total, count = 0.0, 0
        for start in range(0, len(order), batch):
            obs, labels, mask = padded([episodes[i] for i in order[start : start + batch]])
            hidden = actor.union.initial_state(labels.shape[1])
            for t0 in range(0, labels.shape[0], chunk):
                sl = slice(t0, t0 + chunk)
                m = mask[sl]
                if not m.any():
                    break
                means, hidden = _means(actor, {a: obs[a][sl] for a in AGENTS}, hidden)
                hidden = hidden.detach()
                err = saturating_error(means, labels[sl])[m]
                loss = err.square().mean()
                optimizer.zero_grad()
                loss.backward()
                torch.nn.utils.clip_grad_norm_(params, 1.0)
                optimizer.step()
                total += float(loss.detach()) * int(m.sum())
                count += int(m.sum())
                between()
        last = total / max(count, 1)
    actor.eval()
    return last


@torch.no_grad()
def action_error(actor, episodes: list[Episode], batch: int = 64) -> dict[str, float]:
    """MSE of the executed (clipped) action against the labels over every step of `episodes`, the student's
    recurrent state run along each episode from its start: overall and per agent."""
    actor.eval()
    sq = np.zeros(len(AGENTS))
    count = 0
    for start in range(0, len(episodes), batch):
        obs, labels, mask = padded(episodes[start : start + batch])
        means, _ = _means(actor, obs, actor.union.initial_state(labels.shape[1]))
        diff = (means.clamp(-1.0, 1.0) - labels)[mask]
        sq += diff.square().sum(0).double().numpy()
        count += int(mask.sum())
    per_agent = sq / max(count, 1)
    return {"mse": float(per_agent.mean()), **{f"mse.{a}": float(v) for a, v in zip(AGENTS, per_agent)},
            "steps": count}


def label_variance(episodes: list[Episode]) -> float:
    """Mean per-agent variance of the labels: the action error of the best constant action, for scale."""
    labels = np.concatenate([e.labels for e in episodes])
    return float(labels.var(axis=0).mean())
