"""Evaluation during training: deterministic episodes of the runner's current policy.

Every `run.eval_interval` iterations and once at the end, the runner hands its actor to a `TrainingEvaluator`,
which copies the weights into an evaluation actor of its own (so the training actor's recurrent state is untouched)
and runs `run.eval_episodes` deterministic episodes with `decentral evaluate`'s code (`rollout.run_episodes`, all
at once) on seeds `run.eval_seed + i`, which training never uses. The RNG states of torch, numpy and Python are
saved before and restored after, so a run trains identically with evaluation on or off. The figures, and how the
best of them is chosen, are `decentral.assembly.training_evaluation`'s; `decentral.training` gives the runner
this evaluator.
"""

from __future__ import annotations

import time

import numpy as np
import torch

from decentral.assembly.checkpoint import rng_state, set_rng_state
from decentral.assembly.parts import RunParts
from decentral.assembly.policy import TrainedPolicy
from decentral.assembly.training_evaluation import TrainingEvaluation
from decentral.evaluation.gait import flat_gait
from decentral.evaluation.rollout import run_episodes, summarise


class TrainingEvaluator:
    """Evaluates the runner's actor in place; built once per run (the evaluation actor is reused)."""

    def __init__(self, parts: RunParts) -> None:
        self.config = parts.config
        self.multi_agent = parts.multi_agent
        # Built inside the RNG guard too: building an actor draws its initial weights (the MLP controllers from
        # torch's global RNG), which would otherwise make a run train differently with evaluation on and off.
        saved = rng_state()
        try:
            self.actor = parts.build_actor()
        finally:
            set_rng_state(saved)
        self.actor.eval()

    def due(self, iterations_done: int, total_iterations: int) -> bool:
        interval = self.config.run.eval_interval
        return interval > 0 and (iterations_done % interval == 0 or iterations_done == total_iterations)

    def evaluate(self, actor: torch.nn.Module, learning: np.ndarray, iteration: int,
                 env_steps: int) -> TrainingEvaluation:
        start = time.perf_counter()
        saved = rng_state()
        try:
            self.actor.load_state_dict(actor.state_dict())
            policy = TrainedPolicy(config=self.config, actor=self.actor, multi_agent=self.multi_agent,
                                   learning=np.array(learning, copy=True), iteration=iteration, checkpoint=None)
            seed = self.config.run.eval_seed
            episodes = run_episodes(policy, [seed + i for i in range(self.config.run.eval_episodes)])
        finally:
            set_rng_state(saved)
        summary = summarise(episodes)
        return TrainingEvaluation(iteration=iteration, env_steps=env_steps, mean_return=summary["mean_return"],
                                  std_return=summary["std_return"], falls=summary["falls"],
                                  mean_distance=summary["mean_distance"], mean_length=summary["mean_length"],
                                  episodes=summary["episodes"], seed=seed, seconds=time.perf_counter() - start,
                                  returns=summary["returns"], gait=flat_gait(summary["gait"]))
