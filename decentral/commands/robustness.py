"""`decentral robustness`: trained runs on one fixed suite of bodies and disturbances, intact and lesioned."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from decentral.commands.common import add_checkpoint_option, add_workers_option
from decentral.errors import UserError


DEFAULT_LESION_CASES = "native,iid,ood"  # decentral.evaluation.robustness.DEFAULT_LESION_CASES (imports torch)


def register(subparsers: argparse._SubParsersAction) -> None:
    # No heavy import here: building the parser must stay cheap for every sub-command (the names are checked,
    # and listed in the error, when the command runs).
    parser = subparsers.add_parser(
        "robustness", help="evaluate runs on a fixed suite of bodies and perturbations, with lesions",
        description=(
            "Evaluate trained runs (and/or --pretrained NAME) on the robustness suite: the native walker, bodies "
            "inside the changing-body training ranges (iid) and beyond them (ood), and named families with a "
            "strength axis (weak_knee, short_leg, heavy_hull, low_friction, push). Every run meets the same "
            "episodes (terrain seeds and bodies). For per-joint controllers, each test-time lesion that applies "
            "(coordination_silenced, coordination_deafened, <joint>_silenced, legs_swapped) runs on the lesion "
            "cases, paired with the intact episodes. Writes to --out: robustness.csv (one row per episode), "
            "robustness.md and robustness_summary.csv (per label and case: mean over runs, 95% t-interval, "
            "falls), lesions.md and lesions.csv (paired differences, Wilcoxon and paired t across runs), "
            "robustness.png (return vs strength per family, a line per run); per-run results are cached in "
            "OUT/per_run/ so a stopped command continues. A run's label is its folder's parent for seed_N "
            "folders (ablate's layout), else its folder name; LABEL=RUN gives it another (to tell apart two "
            "studies' variants of one name)."),
    )
    parser.add_argument("run_dirs", nargs="*", metavar="[LABEL=]RUN", help="run folders, optionally labelled")
    parser.add_argument("--pretrained", action="append", default=[], metavar="NAME",
                        help="also evaluate a controller shipped with the package (repeatable)")
    parser.add_argument("--episodes", type=int, default=5, help="episodes per case (default 5)")
    parser.add_argument("--cases", default="all", metavar="NAME,...",
                        help="cases to run, comma-separated (default all: native, iid, ood, weak_knee@S, "
                             "short_leg@S, heavy_hull@S, low_friction@S, push@J; docs/guides/robustness.md)")
    parser.add_argument("--lesions", default="auto", metavar="auto|none|NAME,...",
                        help="lesions: auto (every one that applies to each run, default), none, or names, each "
                             "of which must apply to every run (coordination_silenced, coordination_deafened, "
                             "<joint>_silenced, legs_swapped)")
    parser.add_argument("--lesion-cases", default=DEFAULT_LESION_CASES, metavar="NAME,...",
                        help=f"cases the lesions run on (default {DEFAULT_LESION_CASES})")
    add_checkpoint_option(parser)
    add_workers_option(parser)
    parser.add_argument("--out", type=Path, default=Path("runs/robustness"), metavar="DIR",
                        help="output folder (default runs/robustness)")
    parser.set_defaults(func=run)


def labelled_run(text: str) -> tuple[Path, str | None]:
    """`RUN` or `LABEL=RUN` (a path that exists as written is a path, even with a `=` in it)."""
    label, sep, path = text.partition("=")
    if not sep or Path(text).exists():
        return Path(text), None
    if not label or not all(c.isalnum() or c in "_-." for c in label):
        raise UserError(f"run label {label!r} in {text!r}: expected LABEL=RUN with a label of letters, digits, "
                        f"'_', '-' or '.'")
    return Path(path), label


def _names(text: str, known, what: str) -> list[str]:
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise UserError(f"{what} is empty; expected names from: {', '.join(known)}")
    for name in names:
        if name not in known:
            raise UserError(f"unknown {what} name {name!r}; expected one of: {', '.join(known)}")
    return list(dict.fromkeys(names))


def check_distinct_runs(run_dirs: list[Path]) -> None:
    """The same run given twice would count twice in every mean and interval."""
    seen: dict[Path, Path] = {}
    for run_dir in run_dirs:
        key = Path(run_dir).resolve()
        if key in seen:
            raise UserError(f"run {run_dir} is given twice (as {seen[key]} too); each run counts once")
        seen[key] = Path(run_dir)


def run(args: argparse.Namespace) -> int:
    from decentral.commands.common import MAX_EPISODES, resolve_workers
    from decentral.assembly.checkpoint_choice import choose_checkpoint
    from decentral.evaluation.lesions import LESIONS
    from decentral.assembly.policy import load_trained_policy
    from decentral.evaluation.robustness import RunTarget, evaluate_target, label_of, policy_key, write_outputs
    from decentral.evaluation.robustness_suite import SUITE
    from decentral.io import check_writable_folder, prepare_output_folder
    from decentral.pretrained import pretrained_run_dir

    if not args.run_dirs and not args.pretrained:
        raise UserError("give at least one RUN folder or --pretrained NAME")
    if not 1 <= args.episodes <= MAX_EPISODES:
        raise UserError(f"--episodes must be in [1, {MAX_EPISODES:,}], got {args.episodes}")
    workers = resolve_workers(args.workers, 100)  # every case's episodes run in one batch
    cases = list(SUITE) if args.cases == "all" else _names(args.cases, SUITE, "--cases")
    lesion_cases = _names(args.lesion_cases, SUITE, "--lesion-cases")
    lesions = {"auto": None, "none": []}.get(args.lesions)
    if lesions is None and args.lesions != "auto":
        lesions = _names(args.lesions, LESIONS, "--lesions")

    if args.lesion_cases == DEFAULT_LESION_CASES:  # the default: those of the asked cases
        lesion_cases = [name for name in lesion_cases if name in cases] or cases[:1]
    elif lesions != [] and (outside := [name for name in lesion_cases if name not in cases]):
        raise UserError(f"--lesion-cases {outside[0]} is not one of --cases ({', '.join(cases)}): a lesion is "
                        f"compared with the intact controller on the same case")
    targets = []
    sources = [(run_dir, label or label_of(run_dir)) for run_dir, label in map(labelled_run, args.run_dirs)]
    sources += [(pretrained_run_dir(name), f"pretrained:{name}") for name in args.pretrained]
    check_distinct_runs([run_dir for run_dir, _ in sources])
    for run_dir, label in sources:
        chosen = choose_checkpoint(run_dir, args.checkpoint)  # a missing or foreign checkpoint fails here, first
        for note in chosen.notes:  # e.g. --checkpoint best in a run without best.pt: the latest is used
            print(f"decentral robustness: note: {note}", file=sys.stderr)
        seed = chosen.payload.get("config", {}).get("run", {}).get("seed")
        targets.append(RunTarget(label=label, seed=seed, source=str(run_dir),
                                 load=lambda d=run_dir: load_trained_policy(d, args.checkpoint),
                                 cache_key=policy_key(chosen.payload)))
    check_writable_folder(args.out, "robustness folder")
    prepare_output_folder(args.out, "robustness folder")
    prepare_output_folder(args.out / "per_run", "robustness cache folder")  # before the first episode
    import pandas as pd

    tables = []
    for i, target in enumerate(targets):
        tables.append(evaluate_target(target, cases, lesions, lesion_cases, args.episodes, args.out / "per_run",
                                      progress=lambda line, i=i: print(f"[{i + 1}/{len(targets)}] {line}", flush=True),
                                      workers=workers))
    paths = write_outputs(pd.concat(tables, ignore_index=True), args.out)
    print(Path(paths["summary"]).read_text(), end="")
    print(Path(paths["lesions"]).read_text(), end="")
    print(f"wrote {args.out}/: " + ", ".join(Path(p).name for p in paths.values()))
    return 0
