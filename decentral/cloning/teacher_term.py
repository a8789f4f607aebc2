"""A decaying behaviour-cloning term in the PPO update: the actor's mean action pulled toward a teacher's.

Issue 36's "teaching the gait before PPO, then PPO with a decaying cloning loss so the gait is not unlearned"
(the DAPG recipe, Rajeswaran et al. 2018: an imitation term whose weight decays while the policy-gradient term
takes over). The teacher is gymnasium's scripted walker (`decentral.cloning.teacher.HeuristicTeacher`), one state
machine per training environment, stepped on the states the student visits (DAgger's labels): the rollout's
observations carry its action for each state as the `teacher` group (`JointWalkerRslEnv(teacher=True)`), and
`VectorPPO.update` adds `teacher_weight * teacher_loss(mean, labels)` to each mini-batch's loss.
"""

from __future__ import annotations

import torch

TEACHER_GROUP = "teacher"
"""The observation group with the teacher's action for each state (the actors and the critic do not read it)."""


def saturating_error(mean: torch.Tensor, labels: torch.Tensor) -> torch.Tensor:
    """mean - label, with no error where a label at +-1 is overshot (the walker clips there)."""
    err = mean - labels
    err = torch.where(labels >= 1.0, err.clamp(max=0.0), err)
    return torch.where(labels <= -1.0, err.clamp(min=0.0), err)


def teacher_loss(mean: torch.Tensor, labels: torch.Tensor) -> torch.Tensor:
    """The mean squared saturating error between the actor's mean actions and the teacher's (same shapes)."""
    if mean.shape != labels.shape:
        raise ValueError(f"teacher labels of shape {tuple(labels.shape)} for action means {tuple(mean.shape)}")
    return saturating_error(mean, labels).pow(2).mean()


def teacher_weight(coef: float, decay_steps: int, env_steps: int) -> float:
    """`ppo.teacher_coef` decayed linearly to 0 over `ppo.teacher_decay_steps` env steps (0 after them)."""
    if coef <= 0.0:
        return 0.0
    return float(coef) * max(0.0, 1.0 - env_steps / max(int(decay_steps), 1))
