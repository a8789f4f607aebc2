"""`decentral inspect`: the BrainRNNs of a trained run: activity, readouts, weights, which neurons matter."""

from __future__ import annotations

import argparse
from pathlib import Path

from decentral.commands.common import add_checkpoint_option


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "inspect", help="look inside a trained decentral controller (figures + JSON)",
        description=(
            "Run RUN_DIR's deterministic policy for N evaluation episodes, recording every BrainRNN node, and "
            "write RUN_DIR/inspect/: activity_raster.png (every node over the first episode, grouped by network "
            "and layer, motor neurons marked, leg stance on the time axis), motor_readout.png (each joint's "
            "motor-neuron readout vs its action and joint angle), weights_vs_synapses.png (|trained| and "
            "|initial| edge weights vs synapse count, Spearman rank correlations), silencing.png (drop in "
            "return when a network's K most active interneurons are clamped to 0, vs K random ones) and "
            "inspect.json with the numbers. Needs a decentral controller run."
        ),
    )
    parser.add_argument("run_dir", type=Path, metavar="RUN_DIR", help="a run folder written by `decentral train`")
    parser.add_argument("--episodes", type=int, default=3, help="evaluation episodes per condition (default 3)")
    parser.add_argument("--k", type=int, default=5, help="interneurons silenced per network (default 5)")
    parser.add_argument("--seed", type=int, default=12345, help="seed of the first episode; episode i uses seed+i")
    add_checkpoint_option(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from decentral.commands.common import check_episode_options, lock_if_inside
    from decentral.evaluation.inspection import inspect_run

    check_episode_options(args.episodes, args.seed)
    if not args.run_dir.is_dir():
        from decentral.errors import UserError

        raise UserError(f"run folder {args.run_dir} not found")
    with lock_if_inside(args.run_dir, args.run_dir / "inspect", "inspect"):
        report = inspect_run(args.run_dir, episodes=args.episodes, k=args.k, seed=args.seed,
                             checkpoint=args.checkpoint)
    silencing = report["silencing"]
    print(f"checkpoint {report['checkpoint_choice']}")
    print(f"{args.run_dir} (iteration {report['iteration']}): unsilenced return {silencing['unsilenced_return']:.1f} "
          f"over {report['episodes']} episodes")
    for name, entry in silencing["networks"].items():
        top, rnd = entry["most_active"], entry["random"]
        print(f"  {name:<20} silencing {top['k']} most active interneurons: drop {top['drop']:+.1f}; "
              f"{rnd['k']} random: drop {rnd['drop']:+.1f}")
    for name, summary in report["weights"]["groups"].items():
        def fmt(rho):
            return "n/a" if rho is None or rho != rho else f"{rho:+.2f}"
        print(f"  {name:<20} |weight| vs synapses, Spearman: trained {fmt(summary['spearman_trained'])}, "
              f"initial {fmt(summary['spearman_initial'])}")
    out = Path(args.run_dir) / "inspect"
    print(f"wrote {out}/: " + ", ".join(Path(p).name for p in report["files"]) + ", inspect.json")
    return 0
