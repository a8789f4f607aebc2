"""`decentral train`: train a controller into a run folder (resumable)."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from decentral.commands.common import add_config_options
from decentral.config import load_config
from decentral.errors import UserError


def register(subparsers: argparse._SubParsersAction) -> None:
    from decentral.assembly.run_identity import CHANGEABLE_ON_RESUME

    parser = subparsers.add_parser(
        "train", help="train a controller with shared-critic PPO",
        description=(
            "Train the controller the config describes (default: per-joint BrainRNNs + coordination on the "
            "embedded synthetic connectome) with shared-critic PPO. Writes into the run folder: config.yaml "
            "(fully resolved), metrics.csv, tensorboard/, checkpoints/model_N.pt every run.save_interval "
            "iterations, and exported/policy.pt at the end. Ctrl-C saves a checkpoint first."
        ),
    )
    add_config_options(parser, default=None, config_help=(
        "YAML config (default: the package's own defaults, which configs/default.yaml repeats, so the command "
        "works from any folder; with --resume: the run's own config.yaml); every key is documented in "
        "docs/reference/config.md"))
    parser.add_argument("--run-dir", type=Path, default=None, metavar="DIR",
                        help="run folder (default: runs/<run.name>)")
    parser.add_argument("--resume", action="store_true",
                        help="continue the run in --run-dir from its latest checkpoint (iteration, optimiser, "
                             "normalisers, schedule phase, RNG) with the run's own config.yaml; run.iterations is "
                             f"the total to reach; --set may change only {', '.join(CHANGEABLE_ON_RESUME)}")
    parser.add_argument("--force", action="store_true",
                        help="start a fresh run in a run folder that is not empty: deletes the earlier run's outputs "
                             f"there, a trained or a cloned one ({', '.join(PREVIOUS_OUTPUTS)}; nothing else), "
                             "only once every input is checked and the new run is built; an input inside them (a "
                             "run.init_checkpoint in that folder) is refused: copy it elsewhere first")
    parser.set_defaults(func=run)


#: What a run folder holds from an earlier run, of `train` or of `clone` (its cloning.json: a fresh run in the
#: folder is not a clone any more); `train --force` removes these (and nothing else) before it starts.
PREVIOUS_OUTPUTS = ("checkpoints", "tensorboard", "exported", "eval", "inspect", "metrics.csv", "config.yaml",
                    "done.json", "run_id", "cloning.json")


def refuse_multi_process() -> None:
    """No config key asks for multi-GPU training (`assembly.parts.rsl_train_cfg` passes rsl_rl `multi_gpu: None`), but a
    `torchrun` launch (WORLD_SIZE > 1) would start several processes, each silently training its own copy
    into the same run folder, with no gradient all-reduce between them."""
    world = os.environ.get("WORLD_SIZE", "1").strip() or "1"
    if world != "1":
        raise UserError(f"WORLD_SIZE={world}: multi-process (multi-GPU) training is not supported; decentral "
                        "trains in one process (run it without torchrun / unset WORLD_SIZE)")


def run(args: argparse.Namespace) -> int:
    from decentral.runners import run_lock

    refuse_multi_process()
    if args.resume and args.force:
        raise UserError("--force starts a fresh run and --resume continues one: use one at a time")
    if args.resume:
        run_dir = args.run_dir or Path("runs") / load_config(args.config, args.overrides).run.name
    else:
        config = load_config(args.config, args.overrides)
        run_dir = args.run_dir or Path("runs") / config.run.name
    check_run_folder_writable(run_dir)
    if args.force and not args.resume:  # a config check: before the lock, so that nothing at all is written
        check_inputs_outside(run_dir, config)
    with run_lock.locked(run_dir):  # held until training ends: a second writer fails at once
        resume_from = None
        if args.resume:
            from decentral.runners.resume import resume_point

            point = resume_point(run_dir, args.config, args.overrides)
            config, resume_from = point.config, point.checkpoint
        else:
            check_fresh_run_folder(run_dir, args.force)
            from decentral.cloning.warm_start import read_init_checkpoint

            read_init_checkpoint(config)  # a missing or foreign run.init_checkpoint fails before anything is built
        from decentral.training import training_runner

        # Built before anything is deleted: building reads the wiring, the reference gait and starts the
        # environments, so a config that cannot train fails here with the earlier run still whole.
        runner = training_runner(config, run_dir)
        if not args.resume:
            from decentral.cloning.warm_start import load_initial_actor

            load_initial_actor(runner.alg.actor, config, runner.controller_spec, apply=False)  # fits, or fails now
        if not args.resume and args.force:
            remove_previous_outputs(run_dir)
        warn_unreached_phases(config)  # once everything is built: an error after it would make stderr two lines
        if not args.resume:
            from decentral.cloning.warm_start import frozen_start_note

            if (note := frozen_start_note(config)) is not None:
                from tqdm import tqdm

                tqdm.write(f"decentral train: {note}", file=sys.stderr)
        last = runner.train(config.run.iterations, resume_from=resume_from)
    print(f"trained {plural(runner.current_learning_iteration, 'iteration')} ({plural(runner.env_steps, 'env step')}) "
          f"into {run_dir}; last checkpoint {last}")
    return 0


def check_run_folder_writable(run_dir: Path) -> None:
    from decentral.io import check_writable_folder

    check_writable_folder(run_dir, "run folder")
    for sub in ("checkpoints", "exported", "tensorboard"):
        if (run_dir / sub).exists():
            check_writable_folder(run_dir / sub, "run folder")
    for name in ("config.yaml", "metrics.csv", "run_id"):  # files the run writes: a folder there fails late
        if (run_dir / name).is_dir():
            raise UserError(f"{run_dir / name} is a folder, but the run writes a file there; remove or rename it")


def check_fresh_run_folder(run_dir: Path, force: bool) -> None:
    """A fresh run starts in an empty folder (but for its lock): an earlier run's files are never mixed in or
    overwritten unasked. With `force`, an earlier run's outputs are deleted, but only once the new run is built
    (`remove_previous_outputs`), never before its config has been checked in full."""
    from decentral.runners.run_lock import LOCK_NAME

    existing = sorted(p.name for p in run_dir.iterdir() if p.name != LOCK_NAME) if run_dir.is_dir() else []
    if not existing or force:
        return
    if (run_dir / "checkpoints").is_dir() and any((run_dir / "checkpoints").glob("model_*.pt")):
        raise UserError(f"run folder {run_dir} already holds checkpoints; use --resume to continue it, "
                        f"--run-dir to start a new one, or --force to delete it and start again")
    shown = ", ".join(existing[:5]) + (f" and {len(existing) - 5} more" if len(existing) > 5 else "")
    raise UserError(f"run folder {run_dir} is not empty ({shown}); a fresh run needs an empty folder: pass "
                    f"--run-dir to start elsewhere, or --force to delete the earlier run's outputs")


def plural(count: int, noun: str) -> str:
    """`1 iteration`, `3 iterations`, `1,024 env steps`."""
    return f"{count:,} {noun}{'' if count == 1 else 's'}"


def check_inputs_outside(run_dir: Path, config) -> None:
    """`--force` removes the earlier run's outputs: an input of the new run inside them (`run.init_checkpoint`,
    `env.reference`, `connectome.source` naming a file there) would be deleted before it is read, or between its
    check and its use; refused, naming it, before anything is removed."""
    from decentral.cloning.warm_start import init_checkpoint_path

    removed = [(run_dir / name).resolve() for name in PREVIOUS_OUTPUTS]
    inputs = {"run.init_checkpoint": config.run.init_checkpoint, "env.reference": config.env.reference,
              "connectome.source": config.connectome.source}
    for key, text in inputs.items():
        if not text or not (Path(text).exists() or Path(text).is_symlink()):
            continue
        paths = [Path(text).resolve()]
        if key == "run.init_checkpoint":
            paths.append(init_checkpoint_path(config).resolve())  # a run folder: the checkpoint it stands for
        for path in paths:
            inside = [r for r in removed if path == r or r in path.parents]
            if inside:
                raise UserError(f"`{key}` {text} is inside {inside[0]}, which --force deletes before this run "
                                f"starts; copy it out of {run_dir} first (or train into another --run-dir)")


def remove_previous_outputs(run_dir: Path) -> None:
    """`--force`: delete the earlier run's outputs (`PREVIOUS_OUTPUTS`), nothing else."""
    import shutil

    for name in PREVIOUS_OUTPUTS:
        path = run_dir / name
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        elif path.exists() or path.is_symlink():
            path.unlink()


def unreached_phases(config) -> str | None:
    """What to say about schedule phases that start at or after the last iteration (`run.iterations`), None when
    every phase runs. A warning, not an error: a later `--resume` with more iterations reaches them (the documented
    way to lengthen a run), and tiny runs (tests, smoke checks) with the default schedule, whose second phase starts
    at iteration 20, are meant to work."""
    from decentral.controller.registry import is_single_agent
    from decentral.schedule_phases import resolve_phase_starts

    if is_single_agent(config.brain.controller):
        return None
    steps = config.env.num_envs * config.ppo.num_steps_per_env
    starts = resolve_phase_starts(config.schedule.phases, steps, config.run.iterations, "the config")
    late = [i for i, start in enumerate(starts) if start >= config.run.iterations]
    if not late:
        return None
    one = len(late) == 1
    return (f"schedule phase{'' if one else 's'} {', '.join(map(str, late))} start{'s' if one else ''} at iteration "
            f"{', '.join(str(starts[i]) for i in late)}, at or after the last of "
            f"{plural(config.run.iterations, 'iteration')}: {'it does' if one else 'they do'} not run (only "
            f"phase{'s' if late[0] > 1 else ''} {', '.join(map(str, range(late[0])))} train{'' if late[0] > 1 else 's'}) "
            f"unless the run is resumed with more iterations")


def warn_unreached_phases(config) -> None:
    """`unreached_phases` as a warning line on stderr (above the progress bar)."""
    import sys

    if (text := unreached_phases(config)) is not None:
        from tqdm import tqdm

        tqdm.write(f"decentral train: warning: {text}", file=sys.stderr)
