"""`decentral clone`: teach gymnasium's scripted walker's gait to a controller by DAgger, before any PPO."""

from __future__ import annotations

import argparse
from pathlib import Path

from decentral.commands.common import add_config_options
from decentral.errors import UserError

#: What a clone folder holds; `clone --force` removes these (and nothing else) before it writes new ones.
CLONE_OUTPUTS = ("checkpoints", "config.yaml", "run_id", "cloning.json", "eval")


def register(subparsers: argparse._SubParsersAction) -> None:
    from decentral.cloning.settings import CloneSettings

    d = CloneSettings()
    parser = subparsers.add_parser(
        "clone", help="behaviour-clone the scripted walker into a controller (DAgger)",
        description=(
            "Behaviour cloning with DAgger of gymnasium's scripted walker (BipedalWalkerHeuristics, the "
            "`procedural` reference) into the config's per-joint BrainRNNs and coordination network: roll out "
            "the student in the real walker, label every visited state with the teacher's action (its state "
            "machine running alongside), aggregate, fit the action mean, repeat with the teacher acting with "
            "probability beta (decaying). Writes RUN_DIR/checkpoints/model_0.pt (evaluate it with `decentral "
            "evaluate RUN_DIR`, start PPO from it with --set run.init_checkpoint=RUN_DIR/checkpoints/model_0.pt), "
            "config.yaml, run_id and cloning.json (held-out action errors, per-iteration figures). "
            "See docs/guides/cloning.md."),
    )
    add_config_options(parser, default=None)
    parser.add_argument("--out", type=Path, required=True, metavar="RUN_DIR", help="run folder to write")
    parser.add_argument("--iterations", type=int, default=d.iterations,
                        help=f"DAgger iterations (default {d.iterations})")
    parser.add_argument("--rollout-steps", type=int, default=d.rollout_steps,
                        help=f"steps per environment per iteration, from fresh episodes (default {d.rollout_steps})")
    parser.add_argument("--num-envs", type=int, default=d.num_envs,
                        help=f"walkers per rollout (default {d.num_envs})")
    parser.add_argument("--beta", type=float, default=d.beta,
                        help=f"probability that the teacher acts in the first iteration (default {d.beta})")
    parser.add_argument("--beta-decay", type=float, default=d.beta_decay,
                        help=f"beta is multiplied by this each iteration (default {d.beta_decay})")
    parser.add_argument("--epochs", type=int, default=d.epochs,
                        help=f"passes over the aggregate per iteration (default {d.epochs})")
    parser.add_argument("--chunk", type=int, default=d.chunk,
                        help=f"truncated-BPTT chunk length in steps (default {d.chunk})")
    parser.add_argument("--batch", type=int, default=d.batch, help=f"episodes per mini-batch (default {d.batch})")
    parser.add_argument("--learning-rate", type=float, default=d.learning_rate,
                        help=f"Adam learning rate (default {d.learning_rate})")
    parser.add_argument("--heldout-envs", type=int, default=d.heldout_envs,
                        help=f"held-out episodes the action error is measured on (default {d.heldout_envs})")
    parser.add_argument("--force", action="store_true",
                        help=f"replace an earlier clone in --out: deletes its outputs ({', '.join(CLONE_OUTPUTS)}) "
                             f"once cloning has finished; a folder holding anything else (a training run's "
                             f"metrics.csv, tensorboard/, later checkpoints) is refused and left whole (`train "
                             f"--force`, by contrast, replaces a clone or a trained run)")
    parser.set_defaults(func=run)


def check_only_clone_outputs(out: Path, existing: list[str]) -> None:
    """`--force` replaces an earlier clone, nothing else: every entry of `out` must be one `clone` writes (its
    checkpoints/ only model_0.pt), and cloning.json must say it is a clone. A training run's folder is refused
    whole: deleting its checkpoints, best.pt and config would lose the run, and keeping its metrics.csv and
    tensorboard/ beside a clone would mix two runs."""
    others = [name for name in existing if name not in CLONE_OUTPUTS]
    checkpoints = out / "checkpoints"
    if checkpoints.is_dir():
        others += [f"checkpoints/{p.name}" for p in sorted(checkpoints.iterdir())
                   if p.name != "model_0.pt" and not (p.name.startswith(".") and p.name.endswith(".tmp"))]
    if not others and not (out / "cloning.json").is_file():
        others = ["no cloning.json"]
    if others:
        shown = ", ".join(others[:5]) + (f" and {len(others) - 5} more" if len(others) > 5 else "")
        raise UserError(f"--out {out} is not an earlier clone ({shown}); --force replaces only a clone's outputs "
                        f"({', '.join(CLONE_OUTPUTS)}), so nothing was deleted: pass a new folder")


def run(args: argparse.Namespace) -> int:
    import shutil

    from decentral.cloning.dagger import CloneSettings, clone
    from decentral.commands.common import config_from_args
    from decentral.io import check_writable_folder
    from decentral.runners import run_lock
    from decentral.runners.run_lock import LOCK_NAME

    config = config_from_args(args)
    settings = CloneSettings(iterations=args.iterations, rollout_steps=args.rollout_steps, num_envs=args.num_envs,
                             beta=args.beta, beta_decay=args.beta_decay, epochs=args.epochs, chunk=args.chunk,
                             batch=args.batch, learning_rate=args.learning_rate, heldout_envs=args.heldout_envs)
    settings.check()
    out: Path = args.out
    check_writable_folder(out, "--out")
    existing = sorted(p.name for p in out.iterdir() if p.name != LOCK_NAME) if out.is_dir() else []
    if existing and not args.force:
        shown = ", ".join(existing[:5]) + (f" and {len(existing) - 5} more" if len(existing) > 5 else "")
        raise UserError(f"--out {out} is not empty ({shown}); pass a new folder, or --force to replace an earlier "
                        f"clone's outputs")
    if existing:
        check_only_clone_outputs(out, existing)
    with run_lock.locked(out):
        # Cloned into a temporary folder beside --out, moved in only when complete: an interrupted clone leaves
        # --out as it was (nothing half-written), and --force deletes the earlier outputs only after success.
        tmp = out.parent / f".{out.name}.clone-tmp"
        if tmp.exists():
            shutil.rmtree(tmp)
        try:
            result = clone(config, tmp, settings, progress=config.run.progress)
            for name in CLONE_OUTPUTS:
                path = out / name
                if path.is_dir() and not path.is_symlink():
                    shutil.rmtree(path)
                elif path.exists() or path.is_symlink():
                    path.unlink()
            for item in tmp.iterdir():
                item.replace(out / item.name)
        finally:
            if tmp.exists():
                shutil.rmtree(tmp)
    f = result.figures
    checkpoint = out / result.checkpoint.relative_to(tmp)
    print(f"cloned into {checkpoint}: held-out action MSE {f['heldout_teacher_mse']:.4f} on teacher states "
          f"({f['heldout_teacher_steps']:,} steps; best constant action {f['heldout_label_variance']:.4f}), "
          f"{f['heldout_student_mse']:.4f} on the student's own states; {f['teacher_steps']:,} teacher steps of "
          f"{f['rollout_steps']:,}. Next: decentral evaluate {out}")
    return 0
