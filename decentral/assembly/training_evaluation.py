"""The figures of an evaluation during training, and which evaluation is the best so far (`run.best_by`).

What the runner logs in metrics.csv (`EVAL_COLUMNS`) and stores in `checkpoints/best.pt`, and what the evaluator
(`decentral.evaluation.during_training`) returns: a `TrainingEvaluation`. It lives here, below both, so that
neither imports the other.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass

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

