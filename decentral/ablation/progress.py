"""Progress of a long ablation: one line per finished run and a running count with an estimate of the time left."""

from __future__ import annotations

import math
import time
from collections.abc import Callable

from decentral.ablation.run import RunResult


def duration(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    seconds = int(round(seconds))
    if seconds < 60:
        return f"{seconds}s"
    minutes, seconds = divmod(seconds, 60)
    if minutes < 60:
        return f"{minutes}m{seconds:02d}s"
    hours, minutes = divmod(minutes, 60)
    return f"{hours}h{minutes:02d}m"


class Progress:
    """Counts runs as they end and prints `[done/total] variant seed s: final return R (...) | ETA`.

    The estimate: the runs still to train times the mean wall time of the runs trained in this call, divided
    by the runs trained at once (a run that resumes counts as a whole one, so the estimate errs long).
    """

    def __init__(self, total: int, parallel: int, log: Callable[[str], None] = print,
                 clock: Callable[[], float] = time.monotonic):
        self.total, self.parallel, self.log, self.clock = total, max(1, parallel), log, clock
        self.done = 0
        self.trained_walls: list[float] = []
        self.start = clock()

    def eta_s(self) -> float:
        left = self.total - self.done
        if left == 0:
            return 0.0
        if not self.trained_walls:
            return math.nan
        mean = sum(self.trained_walls) / len(self.trained_walls)
        return mean * math.ceil(left / self.parallel)

    def record(self, result: RunResult, budget_iterations: int) -> str:
        """Count one ended run and print its line; returns the line."""
        if result.status in ("reused", "trained"):
            self.done += 1
        if result.status == "trained":
            self.trained_walls.append(result.wall_s)
        what = {
            "reused": "finished earlier, reused" + (
                f"; its first {budget_iterations} of {result.iterations} iterations are used"
                if result.iterations > budget_iterations else ""),
            "trained": f"trained in {duration(result.wall_s)}",
            "interrupted": f"interrupted after {duration(result.wall_s)}, {result.message}",
            "not_started": "not started",
            "failed": f"FAILED after {duration(result.wall_s)}: {result.message}",
        }[result.status]
        ret = f"final return {result.final_return:.1f} " if result.status in ("reused", "trained") else ""
        line = f"[{self.done}/{self.total}] {result.variant} seed {result.seed}: {ret}({what})"
        if result.status == "trained" or (result.status == "reused" and self.trained_walls):
            line += f" | elapsed {duration(self.clock() - self.start)}, ETA {duration(self.eta_s())}"
        self.log(line)
        return line
