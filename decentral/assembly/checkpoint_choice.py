"""Which checkpoint of a run `evaluate`, `inspect`, `reference` and the pretrained export use (`--checkpoint`).

A choice is `best` (`checkpoints/best.pt`: the highest evaluation return during training), `latest` (the newest
readable `checkpoints/model_N.pt`), an iteration number N (`checkpoints/model_N.pt`) or a checkpoint file. With
no choice, a run that has a `best.pt` uses it and any other run its latest checkpoint. A run without `best.pt`
(trained with `run.eval_interval: 0`, or before evaluation during training existed) falls back to its latest
checkpoint, for `best` too, and says so: the reason is part of every result (`ChosenCheckpoint.reason`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from decentral.assembly.run_identity import check_checkpoint_identity
from decentral.errors import UserError
from decentral.assembly.checkpoint import (
    best_checkpoint_path,
    check_checkpoint_in_run,
    checkpoint_path,
    checkpoints_newest_first,
    load_checkpoint,
)

CHOICES = "best, latest, an iteration number or a checkpoint file"


@dataclass(frozen=True)
class ChosenCheckpoint:
    path: Path
    payload: dict
    reason: str
    """`best.pt (iteration 600): the run's best evaluation during training, ...` for the user to read."""
    notes: list[str] = field(default_factory=list)
    """What did not go as asked (unreadable newer checkpoints skipped, no best.pt), for stderr."""


#: How each `run.best_by` rule picks best.pt, for the reason a result reports.
BEST_BY_RULE = {"return": "the highest mean return",
                "alternating": "an alternating gait first, then the highest mean return"}


def describe_best(payload: dict) -> str:
    """`the run's best evaluation during training (run.best_by: return, the highest mean return): return 307.2
    (20 episodes, seeds 1000000-1000019; ...)`."""
    config = payload.get("config") if isinstance(payload.get("config"), dict) else {}
    by = (config.get("run") or {}).get("best_by", "return") if isinstance(config.get("run"), dict) else "return"
    rule = f" (run.best_by: {by}, {BEST_BY_RULE.get(by, 'its rule')})"
    figures = payload.get("evaluation") or {}
    if not isinstance(figures, dict) or "mean_return" not in figures:  # validated on load: check_best_evaluation
        return f"the run's best evaluation during training{rule}"
    episodes, seed = figures.get("episodes"), figures.get("seed")
    seeds = f", seeds {seed}-{seed + episodes - 1}" if episodes and seed is not None else ""
    count = f"{episodes} episodes" if episodes else "episodes not recorded"
    return (f"the run's best evaluation during training{rule}: return {figures['mean_return']:.1f} "
            f"({count}{seeds}; selected on those seeds, so optimistic there)")


def newest_readable(run_dir: Path) -> tuple[Path, dict, list[str]]:
    """(path, payload, notes) of the run's newest checkpoint that can be read.

    An unreadable newest checkpoint (truncated by a full disk, copied in half) is named in `notes` and the
    previous one is used; if none can be read, the error names the newest.
    """
    found = checkpoints_newest_first(run_dir)
    if not found:
        raise UserError(f"run folder {run_dir} has no checkpoint in {run_dir / 'checkpoints'} (train it first)")
    notes: list[str] = []
    for path in found:
        try:
            payload = load_checkpoint(path)
        except UserError as error:
            notes.append(str(error))
            continue
        if notes:
            skipped = ", ".join(p.name for p in found[: len(notes)])
            notes.append(f"using {path.name} instead of the unreadable {skipped}")
        return path, payload, notes
    more = f" (nor can the {len(found) - 1} older one(s))" if len(found) > 1 else ""
    raise UserError(f"{notes[0]}{more}")


def _latest(run_dir: Path, why: str, notes: list[str]) -> ChosenCheckpoint:
    path, payload, skipped = newest_readable(run_dir)
    return ChosenCheckpoint(path, payload, f"{path.name} (iteration {payload['iteration']}): {why}",
                            notes + skipped)


def _iteration_range(run_dir: Path) -> str:
    found = sorted(int(p.stem.split("_")[1]) for p in checkpoints_newest_first(run_dir))
    if not found:
        return "it has none"
    return f"it has {len(found)}: iterations {', '.join(map(str, found[:6]))}{', ...' if len(found) > 6 else ''}"


def choose_checkpoint(run_dir: Path | None, choice: str | Path | None = None) -> ChosenCheckpoint:
    """The checkpoint `choice` names in `run_dir` (see the module docstring); one-line errors otherwise, also for
    a checkpoint that is in the folder but another run's (`decentral.assembly.run_identity`)."""
    chosen = _choose(run_dir, choice)
    if run_dir is not None:
        check_checkpoint_identity(run_dir, chosen.path, chosen.payload)
    return chosen


def _is_iteration(text: str) -> bool:
    return text.isascii() and text.isdigit()  # `²`.isdigit() is True too, and int() refuses it


def _choose(run_dir: Path | None, choice: str | Path | None) -> ChosenCheckpoint:
    if choice is not None and not isinstance(choice, str):  # a path given by code
        choice = str(choice)
    text = None if choice is None else choice.strip()
    if text is not None and text not in ("best", "latest") and not _is_iteration(text):
        path = Path(text)
        if path.is_file():
            if run_dir is not None:  # results are labelled as run_dir's: another run's checkpoint is refused
                check_checkpoint_in_run(run_dir, path)
            return ChosenCheckpoint(path, load_checkpoint(path), f"{path}: the given file")
        if path.suffix == ".pt" or "/" in text or path.exists():
            raise UserError(f"--checkpoint {text}: checkpoint file not found" if not path.exists() else
                            f"--checkpoint {text} is not a file")
        raise UserError(f"--checkpoint {text!r}: expected {CHOICES}")
    if run_dir is None:
        raise UserError(f"--checkpoint {text or 'best'} needs a run folder")
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise UserError(f"run folder {run_dir} not found")
    if text is not None and _is_iteration(text):
        path = checkpoint_path(run_dir, int(text))
        if not path.is_file():
            raise UserError(f"--checkpoint {text}: {run_dir} has no {path.relative_to(run_dir)} "
                            f"({_iteration_range(run_dir)})")
        payload = load_checkpoint(path)
        return ChosenCheckpoint(path, payload, f"{path.name} (iteration {payload['iteration']}): asked for")
    if text == "latest":
        return _latest(run_dir, "the latest checkpoint, asked for", [])
    best = best_checkpoint_path(run_dir)
    if best.is_file():
        payload = load_checkpoint(best)
        why = "asked for" if text == "best" else "the default where a run has one"
        return ChosenCheckpoint(best, payload, f"best.pt (iteration {payload['iteration']}): {describe_best(payload)}"
                                f"; {why}")
    missing = (f"{run_dir} has no checkpoints/best.pt (trained with run.eval_interval 0 or before evaluation "
               f"during training existed)")
    if text == "best":
        return _latest(run_dir, f"the latest checkpoint, because {missing}", [f"{missing}: using the latest"])
    return _latest(run_dir, f"the latest checkpoint, the default where a run has no best.pt", [])
