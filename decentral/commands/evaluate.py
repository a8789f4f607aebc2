"""`decentral evaluate`: deterministic episodes of a trained run, with statistics, figures and a video."""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

from decentral.commands.common import add_checkpoint_option, add_workers_option
from decentral.errors import UserError
from decentral.config.seed_blocks import STANDARD_EPISODES, STANDARD_SEED


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "evaluate", help="evaluate a trained run (statistics, figures, video)",
        description=(
            "Run the deterministic policy of a checkpoint of RUN_DIR (--checkpoint; default: checkpoints/best.pt, "
            "the best evaluation during training, where the run has one, else the latest readable "
            "checkpoints/model_N.pt) for N episodes, all at once (one batched actor step per tick), and report "
            "the standard evaluation: by default 100 episodes on the held-out seeds 7,000,000 + i that training "
            "and model selection never use, the mean return with its 95% t-interval, the fall rate with its 95% "
            "Wilson interval, the share of episodes >= 300 and whether it is solved (Gymnasium's "
            "reward_threshold: a mean >= 300 over 100 episodes); also the "
            "sample standard deviation over episodes, distance walked, episode "
            "length, the per-joint imitation score (mean r_P and r_V of report eq. 1 per joint over each "
            "episode, against the run's reference gait) and the gait measures (swing amplitudes, time at joint "
            "limits, duty factors, stepping frequencies, hip-hip phase difference, symmetry, and whether the gait "
            "alternates). Writes into RUN_DIR/eval/ (or --out): summary.json, "
            "training.png (return and losses over training), joint_angles.png, phase_portraits.png and "
            "actions.png (trained agent vs reference gait), gait_diagram.png (footfall "
            "diagram) and hip_phase.png (hip-hip phase difference), and with --video an episode.gif. --render shows the "
            "episodes live in a window instead."
        ),
    )
    parser.add_argument("run_dir", type=Path, metavar="RUN_DIR", nargs="?", default=None,
                        help="a run folder written by `decentral train`")
    parser.add_argument("--pretrained", default=None, metavar="NAME",
                        help="evaluate a controller shipped with the package instead of RUN_DIR (`default`: the "
                             "trained default config; figures go to runs/pretrained-NAME/eval unless --out)")
    parser.add_argument("--episodes", type=int, default=STANDARD_EPISODES,
                        help=f"evaluation episodes (default {STANDARD_EPISODES}, the standard evaluation)")
    parser.add_argument("--seed", type=int, default=STANDARD_SEED,
                        help=f"seed of the first episode; episode i uses seed+i (default {STANDARD_SEED:,}, the "
                             "held-out block of the standard evaluation)")
    add_workers_option(parser)
    add_checkpoint_option(parser)
    parser.add_argument("--out", type=Path, default=None, metavar="DIR",
                        help="folder for the summary and figures (default: RUN_DIR/eval)")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.add_argument("--video", action="store_true", help="also write eval/episode.gif of the first episode")
    parser.add_argument("--render", action="store_true",
                        help="show the episodes live in a window (pygame, real time) as they run")
    parser.set_defaults(func=run)


def format_return(summary: dict) -> str:
    """`268.6 ± 72.0 (mean ± sample std, n=10)`; one episode has no spread to show."""
    if summary["std_return"] is None:
        return f"{summary['mean_return']:.1f} (n=1, no spread)"
    return f"{summary['mean_return']:.1f} ± {summary['std_return']:.1f} (mean ± sample std, n={summary['episodes']})"


def format_imitation(summary: dict) -> str:
    """`imitation r_P/r_V per joint (mean over steps and episodes): hip_0 0.81/0.42, ...`."""
    joints = ", ".join(f"{agent} {terms['pose']:.2f}/{terms['velocity']:.2f}"
                       for agent, terms in summary["imitation"].items())
    return f"imitation r_P/r_V per joint (mean over steps and episodes): {joints}"


def format_gait(gait: dict) -> list[str]:
    """Two lines for the text report: `gait (steady part, mean over episodes): swing rad hip_0 0.63, ...` and
    `hip-hip phase 0.13 rad (pi = alternating), resultant 0.09, ...; alternating: no (fails ...)`."""
    def phase(value):
        return "n/a" if value is None else f"{value:.2f}"

    swing = ", ".join(f"{a} {m['swing_amplitude']:.2f}" for a, m in gait["joints"].items())
    limit = ", ".join(f"{a} {m['time_at_limit']:.2f}" for a, m in gait["joints"].items())
    legs = "; ".join(f"{leg} duty {m['duty_factor']:.2f}, {m['stepping_frequency_hz']:.2f} Hz, "
                     f"touch-downs {m['touch_downs']:.0f}" for leg, m in gait["legs"].items())
    failed = [name for name, c in gait["alternating_criteria"].items() if not c["passed"]]
    verdict = "yes" if gait["alternating"] else "no (fails " + ", ".join(failed) + ")"
    return [f"gait (steady part, mean over episodes): swing rad {swing}; time at limit {limit}; {legs}",
            f"hip-hip phase {phase(gait['hip_phase_difference'])} rad (pi = alternating), resultant "
            f"{phase(gait['hip_phase_resultant'])}, the hips pass each other {gait.get('hip_crossings_hz', 0.0):.2f} "
            f"times/s, mean hip_0 - hip_1 {gait.get('hip_offset', math.nan):.2f} rad, symmetry index "
            f"{gait['symmetry_index']['mean']:.2f} "
            f"(0 = symmetric); alternating: {verdict}"]


def run(args: argparse.Namespace) -> int:
    from decentral.commands.common import check_episode_options, lock_if_inside, resolve_workers

    check_episode_options(args.episodes, args.seed)
    args.workers = resolve_workers(args.workers, args.episodes)
    if args.render and args.video:
        raise UserError("--render shows the episodes in a window and --video records a GIF: use one at a time")
    from decentral.assembly.policy import load_trained_policy
    from decentral.io import check_writable_folder, prepare_output_folder

    if (args.run_dir is None) == (args.pretrained is None):
        raise UserError("give a RUN_DIR or --pretrained NAME (one of them)")
    if args.pretrained is not None:
        from decentral.pretrained import pretrained_run_dir

        args.run_dir = pretrained_run_dir(args.pretrained)
        args.out = args.out or Path("runs") / f"pretrained-{args.pretrained}" / "eval"
    out = args.out or Path(args.run_dir) / "eval"
    if not Path(args.run_dir).is_dir():  # reported by the checkpoint lookup, before any folder is made
        load_trained_policy(args.run_dir, args.checkpoint)
    hint = "" if args.out else "pass --out DIR to write elsewhere"
    check_writable_folder(out, "evaluation folder", hint)
    with lock_if_inside(args.run_dir, out, "evaluate"):
        policy = load_trained_policy(args.run_dir, args.checkpoint)
        prepare_output_folder(out, "evaluation folder", hint)
        return _evaluate(args, policy, out)


def _live_episodes(policy, seeds: list[int]) -> list:
    """The episodes shown in a window; a window that cannot open (no display for the SDL video driver asked for,
    e.g. SDL_VIDEODRIVER=x11 without an X server) is a one-line error, before any file is written."""
    import pygame

    from decentral.evaluation.rollout import run_episode

    try:
        return [run_episode(policy, seed=seed, live=True) for seed in seeds]
    except pygame.error as error:
        driver = os.environ.get("SDL_VIDEODRIVER", "the default")
        raise UserError(f"--render cannot open a window ({error}; SDL video driver {driver}): run where a "
                        f"display is available, or use --video for a GIF") from None


def _evaluate(args: argparse.Namespace, policy, out: Path) -> int:
    from decentral.evaluation import figures
    from decentral.evaluation.rollout import run_episode, run_episodes, summarise
    from decentral.evaluation.standard import standard_line
    from decentral.io import atomic_write_text
    from decentral.assembly.parts import load_reference

    for note in policy.notes:
        print(f"decentral evaluate: note: {note}", file=sys.stderr)
    seeds = [args.seed + i for i in range(args.episodes)]
    if args.render:  # live, one after the other in a window
        episodes = _live_episodes(policy, seeds)
    else:
        episodes = run_episodes(policy, seeds, workers=args.workers)
        if args.video:  # the same first episode again, one at a time, for its frames
            episodes[0] = run_episode(policy, seed=seeds[0], record_frames=True)
    summary = summarise(episodes)
    summary.update({"run_dir": str(args.run_dir), "checkpoint": str(policy.checkpoint),
                    "iteration": policy.iteration, "checkpoint_choice": policy.choice, "seed": args.seed,
                    "checkpoint_notes": policy.notes})
    out.mkdir(parents=True, exist_ok=True)
    reference = load_reference(policy.config)
    first = episodes[0]
    written = [
        figures.joint_angles(first, reference, out / "joint_angles.png"),
        figures.phase_portraits(first, reference, out / "phase_portraits.png"),
        figures.actions(first, reference, out / "actions.png"),
        figures.gait_diagram(first, out / "gait_diagram.png"),
        figures.hip_phase(first, out / "hip_phase.png"),
    ]
    from decentral.evaluation.training_evaluations import metrics_file

    metrics = None if args.run_dir is None else metrics_file(args.run_dir)  # a kept run's is metrics.csv.gz
    if metrics is not None:
        written.append(figures.training_curves(metrics, out / "training.png"))
    if args.video:
        written.append(figures.write_gif(first.frames, out / "episode.gif"))
    summary["files"] = [str(p) for p in written]
    from decentral import strict_json

    # Strict JSON: an undefined figure (the interval of one episode) is null, not NaN.
    atomic_write_text(out / "summary.json", strict_json.dumps(summary, indent=2) + "\n")
    if args.json:
        print(strict_json.dumps(summary, indent=2))
    else:
        print(f"checkpoint {policy.choice}")
        standard = "the standard evaluation" if (args.episodes, args.seed) == (STANDARD_EPISODES, STANDARD_SEED) \
            else "not the standard evaluation (--episodes/--seed changed)"
        print(f"{args.episodes} deterministic episodes, seeds {seeds[0]}-{seeds[-1]} ({standard}): "
              f"{standard_line(summary)}")
        print(f"{args.run_dir} (iteration {policy.iteration}): return {format_return(summary)}, mean distance "
              f"{summary['mean_distance']:.1f}, falls {summary['falls']} of {summary['episodes']}, mean length "
              f"{summary['mean_length']:.0f} steps")
        print(format_imitation(summary))
        for line in format_gait(summary["gait"]):
            print(line)
        print(f"wrote {out}/: " + ", ".join(p.name for p in written) + ", summary.json")
    return 0
