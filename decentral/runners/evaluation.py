"""Evaluation during training: deterministic episodes of the current policy, and the best checkpoint so far.

Every `run.eval_interval` iterations and once at the end, the runner copies the actor's weights into an
evaluation actor of its own (so the training actor's recurrent state is untouched) and runs
`run.eval_episodes` deterministic episodes with `decentral evaluate`'s code (`evaluation.rollout.run_episodes`,
all at once) on seeds `run.eval_seed + i`, which training never uses. The RNG states of torch, numpy and Python are saved
before and restored after, so a run trains identically with evaluation on or off.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np
import torch

from decentral.config import Config
from decentral.runners.checkpoint import rng_state, set_rng_state

#: Gait measures of an evaluation kept in metrics.csv (`decentral.evaluation.gait.flat_gait` names), so that
#: learning and ablation tables can show how the gait changed over training.
EVAL_GAIT = ("swing.hip_0", "swing.hip_1", "at_limit.max", "hip_phase", "hip_phase_R", "symmetry", "alternating")

#: `run.best_by`: an evaluation's ranking key from its mean return and its gait verdict (`alternating`, 1.0 when
#: the gait alternates). The larger key is the better evaluation; a tie keeps the earlier one.
BEST_BY: dict[str, Callable[[float, float], tuple]] = {
    "return": lambda mean_return, alternating: (mean_return,),
    "alternating": lambda mean_return, alternating: (alternating == 1.0, mean_return),
}


def best_key(evaluation: dict, by: str) -> tuple:
    """The `run.best_by` ranking key of an evaluation's figures (`TrainingEvaluation.as_dict()`, or the
    `evaluation` entry of a `best.pt`). A best.pt written before the gait measures has no `gait`: its gait
    counts as not alternating."""
    gait = evaluation.get("gait") or {}
    return BEST_BY[by](evaluation["mean_return"], gait.get("alternating", 0.0))


def best_in_metrics(metrics, by: str) -> int | None:
    """The iteration count (checkpoint `model_N.pt`) whose evaluation `run.best_by: by` ranks first, from a run's
    metrics.csv (a DataFrame): the same choice the runner makes for `best.pt`, made again after training, e.g.
    for a run trained under the other rule. None when the run has no evaluation."""
    best, best_iterations = None, None
    for row in metrics.loc[metrics["eval_return"].notna()].to_dict("records"):
        key = BEST_BY[by](row["eval_return"], row["eval_gait.alternating"])
        if best is None or key > best:
            best, best_iterations = key, int(row["iteration"]) + 1  # row N = the policy after N + 1 iterations
    return best_iterations


#: metrics.csv columns of an evaluation (empty in the rows of iterations without one).
EVAL_COLUMNS = ("eval_return", "eval_return_std", "eval_falls", "eval_distance", "eval_length", "eval_s",
                *(f"eval_gait.{name}" for name in EVAL_GAIT))


@dataclass(frozen=True)
class TrainingEvaluation:
    """The figures of one evaluation during training, of the policy after `iteration` iterations."""

    iteration: int
    env_steps: int
    mean_return: float
    std_return: float | None
    falls: int
    mean_distance: float
    mean_length: float
    episodes: int
    seed: int
    seconds: float
    returns: list[float]
    gait: dict[str, float]
    """The episodes' gait summary as a flat row (`decentral.evaluation.gait.flat_gait`)."""

    def columns(self) -> dict[str, float]:
        return {"eval_return": self.mean_return,
                "eval_return_std": float("nan") if self.std_return is None else self.std_return,
                "eval_falls": self.falls, "eval_distance": self.mean_distance, "eval_length": self.mean_length,
                "eval_s": self.seconds, **{f"eval_gait.{name}": self.gait[name] for name in EVAL_GAIT}}

    def as_dict(self) -> dict:
        return asdict(self)

    def line(self) -> str:
        spread = "" if self.std_return is None else f" ± {self.std_return:.1f}"
        return (f"evaluation: return {self.mean_return:.1f}{spread} (mean ± sample std, {self.episodes} "
                f"deterministic episodes, seeds {self.seed}-{self.seed + self.episodes - 1}), falls {self.falls}, "
                f"distance {self.mean_distance:.1f} ({self.seconds:.1f} s)")


class TrainingEvaluator:
    """Evaluates the runner's actor in place; built once per run (the evaluation actor is reused)."""

    def __init__(self, config: Config, controller_spec) -> None:
        from decentral.evaluation.policy import build_actor

        self.config = config
        self.multi_agent = controller_spec is not None
        # Built inside the RNG guard too: building an actor draws its initial weights (the MLP controllers from
        # torch's global RNG), which would otherwise make a run train differently with evaluation on and off.
        saved = rng_state()
        try:
            self.actor = build_actor(config, controller_spec)
        finally:
            set_rng_state(saved)
        self.actor.eval()

    def due(self, iterations_done: int, total_iterations: int) -> bool:
        interval = self.config.run.eval_interval
        return interval > 0 and (iterations_done % interval == 0 or iterations_done == total_iterations)

    def evaluate(self, actor: torch.nn.Module, learning: np.ndarray, iteration: int,
                 env_steps: int) -> TrainingEvaluation:
        from decentral.evaluation.gait import flat_gait
        from decentral.evaluation.policy import TrainedPolicy
        from decentral.evaluation.rollout import run_episodes, summarise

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
