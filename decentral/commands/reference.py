"""`decentral reference`: record a reference gait from a trained run, or convert the seed's arrays."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from decentral.commands.common import add_checkpoint_option
from decentral.errors import UserError


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "reference", help="record or convert reference gaits (.npz)",
        description="Reference gaits in the joint_walker .npz format (see docs/guides/walker.md, 'Reference gait').",
    )
    sub = parser.add_subparsers(dest="reference_command", metavar="ACTION", required=True)
    record = sub.add_parser(
        "record", help="record the gait of a trained run",
        description=("Run RUN_DIR's deterministic policy in BipedalWalker, skip the start-up, estimate the gait "
                     "period by autocorrelation and write one cycle (angles, speeds, hull velocity, actions)."))
    record.add_argument("run_dir", type=Path, metavar="RUN_DIR")
    record.add_argument("--out", type=Path, required=True, metavar="FILE.npz")
    add_checkpoint_option(record)
    record.add_argument("--seed", type=int, default=0, help="environment seed (default 0)")
    record.add_argument("--steps", type=int, default=800, help="steps to run (default 800)")
    record.add_argument("--skip", type=int, default=200, help="start-up steps left out (default 200)")
    record.set_defaults(func=run_record)
    convert = sub.add_parser(
        "convert", help="convert the seed project's states/actions .npy arrays",
        description="Convert BW_ref_states2.npy (501 x 24) and BW_ref_actions2.npy (500 x 4) into a gait .npz.")
    convert.add_argument("--states", type=Path, required=True)
    convert.add_argument("--actions", type=Path, required=True)
    convert.add_argument("--out", type=Path, required=True, metavar="FILE.npz")
    convert.add_argument("--whole-episode", action="store_true", help="keep all 500 steps as the 'cycle'")
    convert.set_defaults(func=run_convert)


def _is_gait_file(path: Path) -> bool:
    """An existing `--out` is replaced only if it is a gait file (this command's own output)."""
    from envs.joint_walker.reference import load_reference_gait

    try:
        load_reference_gait(path)
    except Exception:  # np.load and the gait's checks raise many types for a foreign file
        return False
    return True


def check_out(out: Path, inputs: tuple = ()) -> None:
    from decentral.io import check_output_file

    check_output_file(out, "--out", is_own=_is_gait_file, inputs=inputs,
                      hint="pass a new .npz path (an existing --out is replaced only if it is a gait file)")


MIN_RECORDED_STEPS = 32  # after --skip: the period estimate needs a few cycles of the ~16-step gait


def check_record_options(args: argparse.Namespace) -> None:
    if not 0 <= args.seed < 2**32:
        raise UserError(f"--seed must be in [0, 2**32), got {args.seed}")
    if not 1 <= args.steps <= 100_000:
        raise UserError(f"--steps must be in [1, 100000], got {args.steps}")
    if not 0 <= args.skip or args.steps - args.skip < MIN_RECORDED_STEPS:
        raise UserError(f"--skip must be >= 0 and leave at least {MIN_RECORDED_STEPS} of the --steps to cut a cycle "
                        f"from, got --skip {args.skip} with --steps {args.steps}")


def run_record(args: argparse.Namespace) -> int:
    import warnings

    import numpy as np

    from decentral.assembly.policy import load_trained_policy
    from decentral.assembly.parts import walker_options
    from envs.joint_walker.reference import record_gait

    check_record_options(args)
    check_out(args.out)  # before the rollout: a bad --out fails at once, and no checkpoint is written over
    policy = load_trained_policy(args.run_dir, args.checkpoint)
    for note in policy.notes:  # e.g. --checkpoint best in a run without best.pt: the latest is used
        print(f"decentral reference: note: {note}", file=sys.stderr)
    if phase_on := policy.config.env.phase_inputs():
        raise UserError(f"reference record: runs trained with env.{phase_on[0]} are not supported")
    spec = walker_options(policy.config).spec()
    policy.reset()
    zeros = np.zeros(4, dtype=np.float32)
    try:
        with warnings.catch_warnings(), np.errstate(all="ignore"):  # the error below says it in one line
            warnings.simplefilter("ignore")
            gait = record_gait(lambda obs: policy.act(spec.split_observation(obs), obs, zeros), seed=args.seed,
                               steps=args.steps, skip=args.skip,
                               source=f"recorded from {args.run_dir} (iteration {policy.iteration}), "
                                      f"seed {args.seed}")
    except (RuntimeError, ValueError) as error:
        raise UserError(f"reference record: {' '.join(str(error).split())}") from None
    gait.save(args.out)
    print(f"wrote {args.out}: {gait.cycle_length}-step cycle, mean forward speed {gait.mean_forward_speed:.3f}")
    return 0


def run_convert(args: argparse.Namespace) -> int:
    from envs.joint_walker.reference import convert_seed_reference

    for path in (args.states, args.actions):
        if not path.is_file():
            raise UserError(f"reference convert: {path} not found")
    check_out(args.out, inputs=(args.states, args.actions))
    try:
        gait = convert_seed_reference(args.states, args.actions, whole_episode=args.whole_episode)
    except ValueError as error:
        raise UserError(f"reference convert: {error}") from None
    gait.save(args.out)
    print(f"wrote {args.out}: {gait.cycle_length}-step cycle, mean forward speed {gait.mean_forward_speed:.3f}")
    return 0
