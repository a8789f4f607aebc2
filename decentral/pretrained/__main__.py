"""Ship a finished run as a pretrained controller: `python -m decentral.pretrained RUN_DIR [options]`.

Strips the chosen checkpoint (`decentral.pretrained.strip_checkpoint`), evaluates it deterministically and
writes PROVENANCE.md (the training command, seed, budget, commit, wiring and the evaluation figures).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import decentral.pretrained as pretrained
from decentral.config.seed_blocks import STANDARD_EPISODES, STANDARD_SEED
from decentral.errors import UserError, run_main
from decentral.pretrained import check_name, ship_run


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m decentral.pretrained", description=__doc__)
    parser.add_argument("run_dir", type=Path, help="a finished run folder (runs/NAME)")
    parser.add_argument("--checkpoint", default=None, metavar="best|latest|N|PATH",
                        help="default: the run's best.pt where it has one, else its latest checkpoint")
    parser.add_argument("--name", default="default",
                        help="the folder it is written to, decentral/pretrained/NAME, and the name `decentral "
                             "evaluate --pretrained NAME` takes (default: default, the controller the package "
                             "ships); a name that is already shipped is refused unless --force is given")
    parser.add_argument("--force", action="store_true",
                        help="replace the shipped controller NAME (e.g. re-ship `default`)")
    parser.add_argument("--episodes", type=int, default=STANDARD_EPISODES,
                        help=f"episodes of the standard evaluation written into PROVENANCE.md "
                             f"(default: {STANDARD_EPISODES})")
    parser.add_argument("--command", default="", help="the command that trained the run, for the provenance")
    args = parser.parse_args(argv)
    check_name(args.name)  # before the evaluation: the name picks the folder that is replaced
    if not 1 <= args.episodes <= 10_000:
        raise UserError(f"--episodes must be in [1, 10000], got {args.episodes}")
    if (pretrained.PRETRAINED_DIR / args.name / "checkpoints").is_dir() and not args.force:
        raise UserError(f"pretrained controller {args.name!r} is already shipped "
                        f"({pretrained.PRETRAINED_DIR / args.name}); pass --name NEW for a new one, or --force to "
                        f"replace it")

    from decentral.assembly.policy import load_trained_policy
    from decentral.evaluation.rollout import default_workers, run_episodes, summarise
    from decentral.evaluation.standard import standard_line

    policy = load_trained_policy(args.run_dir, args.checkpoint)
    summary = summarise(run_episodes(policy, [STANDARD_SEED + i for i in range(args.episodes)],
                                     workers=default_workers(args.episodes)))
    config = policy.config
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                            cwd=pretrained.PRETRAINED_DIR).stdout.strip() or "unknown"
    steps = int(policy.iteration) * config.env.num_envs * config.ppo.num_steps_per_env
    provenance = f"""# Pretrained controller `{args.name}`

Shipped with the package; evaluate it with `decentral evaluate --pretrained {args.name}`.

- Trained by the project: `{args.command or '(command not recorded)'}`
- Run folder it came from: `{args.run_dir}`, checkpoint `{policy.checkpoint.name}` (iteration {policy.iteration},
  {steps:,} env steps; chosen as {policy.choice}), seed run.seed = {config.run.seed}, brain.seed = {config.brain.seed}
- Wiring: connectome.source = `{config.connectome.source}`{' (synthetic MANC-like, not real fly wiring)'
  if config.connectome.source == 'synthetic' else ''}, coordination `{config.brain.coordination}`,
  init `{config.brain.init}`, hip-knee edges `{config.connectome.hip_knee_edges}`
- Code: commit {commit} (shipped {time.strftime('%Y-%m-%d')})
- Checkpoint stripped to the actor, the controller spec and the config (no critic, no optimiser state).

The standard evaluation (`decentral evaluate --pretrained {args.name}`): {summary['episodes']} deterministic
episodes on the held-out seeds {STANDARD_SEED:,}-{STANDARD_SEED + args.episodes - 1:,}: {standard_line(summary)};
sample std over episodes {summary['std_return'] or 0:.1f}, mean distance {summary['mean_distance']:.1f}, mean length
{summary['mean_length']:.0f} steps.
"""
    figures = {"iteration": int(policy.iteration), "env_steps": steps, "eval_seed": STANDARD_SEED, **{
        k: summary[k] for k in ("episodes", "mean_return", "std_return", "falls", "mean_distance", "returns",
                                "return_ci95", "fall_rate", "fall_rate_ci95", "share_300", "solved")}}
    folder = ship_run(Path(args.run_dir), policy.checkpoint, args.name, provenance, figures)
    print(provenance)
    print(f"wrote {folder}")
    return 0


if __name__ == "__main__":
    sys.exit(run_main("python -m decentral.pretrained", main))
