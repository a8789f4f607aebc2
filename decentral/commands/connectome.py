"""`decentral connectome`: inspect a connectome and the walker wiring selected from it.

    decentral connectome summary [--source PATH | --synthetic] [--json] [--stats] [--mirror] [--hip-knee drop|delayed]
    decentral connectome synth --out DIR [--seed N] [--legs 2|6 | --scale F]
    decentral connectome plot [--source PATH | --synthetic] [--view adjacency|graph] --out FILE.png

Without --source the synthetic default is used (and labelled SYNTHETIC). `summary` always prints the
connectome's statistics first; if no walker wiring can be selected from it (e.g. a graph without motor
neurons), it then prints one line saying why on stderr and exits 2. The heavy imports (pandas,
matplotlib) happen inside the handlers so `decentral --help` stays fast.
"""

from __future__ import annotations

import argparse

from decentral.errors import UserError


def _add_source_arguments(parser: argparse.ArgumentParser) -> None:
    source = parser.add_mutually_exclusive_group()
    source.add_argument("--source", metavar="PATH",
                        help="export directory (or one of its files): neuPrint tables, MANC flat or Neo4j feather export")
    source.add_argument("--synthetic", action="store_true", help="use the synthetic MANC-like default (the default)")
    parser.add_argument("--neurons", metavar="FILE", help="neuron table, overriding the one found in --source")
    parser.add_argument("--edges", metavar="FILE", help="connection table, overriding the one found in --source")
    parser.add_argument("--roi-edges", metavar="FILE", help="per-ROI connection table, overriding the one found in --source")
    parser.add_argument("--seed", type=int, default=None, help="synthetic seed (default 0)")
    parser.add_argument("--legs", type=int, default=None, choices=(2, 6), help="synthetic legs (default 2)")
    parser.add_argument("--min-weight", type=float, default=5, metavar="N",
                        help="drop edges with fewer synapses when loading (default 5)")
    parser.add_argument("--k-hops", type=int, default=2, metavar="K",
                        help="premotor interneurons up to K synaptic hops upstream of a joint's motor pool (default 2)")
    parser.add_argument("--leg-neuropils", metavar="LIST",
                        help="walker legs' fly neuropils, e.g. LegNpT1_L,LegNpT1_R or 0=LegNpT1_L,1=LegNpT1_R "
                             "(default: every leg neuropil with motor neurons, in T1_L, T1_R, T2_L... order)")
    parser.add_argument("--mirror", action="store_true",
                        help="let two walker legs share one leg neuropil: the second gets a mirrored copy of the "
                             "first's joint networks (assumes bilateral symmetry); e.g. --leg-neuropils "
                             "LegNpT1_L,LegNpT1_L --mirror for the one-leg MANC excerpt")
    parser.add_argument("--hip-knee", choices=("drop", "delayed"), default="drop",
                        help="edges between a leg's hip and knee networks: drop them (default) or keep them as "
                             "one-tick delayed edges")


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "connectome",
        help="load, summarise, synthesise and plot connectomes",
        description="Load a connectome (or the synthetic default), select the walker's joint and coordination "
                    "subgraphs, and summarise or plot them.",
    )
    actions = parser.add_subparsers(dest="action", metavar="ACTION")

    summary = actions.add_parser("summary", help="print neuron/edge counts and the selected wiring")
    _add_source_arguments(summary)
    summary.add_argument("--json", action="store_true", help="print JSON instead of text")
    summary.add_argument("--stats", action="store_true",
                         help="also compare each leg's graph with the MANC statistics the synthetic model is calibrated on")
    summary.set_defaults(func=run_summary)

    synth = actions.add_parser("synth", help="write the synthetic MANC-like connectome (neuPrint table layout)")
    synth.add_argument("--out", required=True, metavar="DIR", help="directory to write neurons.csv, connections.csv, ...")
    synth.add_argument("--seed", type=int, default=0, help="random seed (default 0); same seed, same files")
    synth.add_argument("--legs", type=int, default=None, choices=(2, 6), help="2 = T1 left/right (default), 6 = T1-T3")
    synth.add_argument("--scale", type=float, default=None, metavar="F",
                       help="instead, the MANC-sized model (six legs plus non-leg neuropils) at F of the full size "
                            "(1 = 23,460 neurons, ~3.2M connections; 0.02-1); for scale tests and large selections")
    synth.add_argument("--force", action="store_true", help="overwrite tables already in --out")
    synth.set_defaults(func=run_synth)

    plot = actions.add_parser("plot", help="draw the selected subgraphs")
    _add_source_arguments(plot)
    plot.add_argument("--view", choices=("adjacency", "graph"), default="adjacency", help="default: adjacency")
    plot.add_argument("--out", required=True, metavar="FILE", help="image file (.png, .pdf or .svg)")
    plot.set_defaults(func=run_plot)

    parser.set_defaults(func=lambda args: (parser.print_help(), 0)[1])


def _parse_leg_map(text: str | None):
    if text is None:
        return None
    mapping: dict[int, str] = {}
    for position, item in enumerate(part.strip() for part in text.split(",")):
        if not item:
            raise UserError(f"--leg-neuropils {text!r}: empty entry")
        if "=" in item:
            leg, neuropil = item.split("=", 1)
            try:
                leg_index = int(leg)
            except ValueError:
                raise UserError(f"--leg-neuropils {text!r}: {leg!r} is not a walker leg number") from None
        else:
            leg_index, neuropil = position, item
        if leg_index in mapping:
            raise UserError(f"--leg-neuropils {text!r}: walker leg {leg_index} given twice")
        mapping[leg_index] = neuropil.strip()
    return mapping


def _load(args: argparse.Namespace):
    from decentral.connectome.sources import SYNTHETIC, ConnectomeRequest, is_synthetic, open_connectome

    source = SYNTHETIC if args.source is None else args.source
    if not is_synthetic(source) and (args.seed is not None or args.legs is not None):
        raise UserError("--seed and --legs apply to the synthetic connectome, not to --source")
    return open_connectome(ConnectomeRequest(source, min_weight=args.min_weight,
                                             synthetic_seed=0 if args.seed is None else args.seed,
                                             synthetic_legs=2 if args.legs is None else args.legs,
                                             neurons=args.neurons, edges=args.edges, roi_edges=args.roi_edges,
                                             what="--source"))


def _wiring(args: argparse.Namespace, connectome):
    from decentral.connectome import default_leg_map, select_walker_wiring

    mapping = _parse_leg_map(args.leg_neuropils) or default_leg_map(connectome)
    return select_walker_wiring(connectome, mapping, k_hops=args.k_hops, min_weight=args.min_weight,
                                mirror=args.mirror, hip_knee=args.hip_knee)


def _statistics(connectome) -> dict:
    from decentral.connectome.stats import view_statistics
    from decentral.connectome.synthetic import CALIBRATION

    per_leg = {leg: view_statistics(connectome, leg) for leg in connectome.leg_neuropils()}
    return {"targets_manc_standard_leg": {k: {"value": v, "tolerance": t} for k, (v, t) in CALIBRATION.items()},
            "legs": per_leg}


def _fmt(value) -> str:
    if isinstance(value, float):
        return f"{value:.3f}" if abs(value) < 10 else f"{value:,.1f}"
    return f"{value:,}" if isinstance(value, int) else str(value)


def _connectome_lines(c: dict) -> list[str]:
    label = f"[SYNTHETIC] {c['source']}" if c["synthetic"] else c["source"]
    files = ", ".join(f"{role}={path.rsplit('/', 1)[-1]}" for role, path in c["files"].items())
    dropped = c["dropped"]
    lines = [
        f"source:        {label}",
        f"format:        {c['layout']} ({files})",
        f"neurons:       {c['neurons']:,} ({c['motor_neurons']} motor, {c['inter_leg_neurons']} inter-leg, "
        f"{c['neurons_without_leg_neuropil']} without a leg neuropil)",
        f"edges:         {c['edges']:,} with >= {c['min_weight']:g} synapses ({c['synapses']:,} synapses); dropped below "
        f"threshold: {dropped['edges_below_min_weight']:,} edges ({dropped['synapses_below_min_weight']:,.0f} synapses)"
        + (f", {dropped['roi_rows_of_dropped_edges']:,} per-ROI rows" if "roi_rows_of_dropped_edges" in dropped else ""),
        "transmitters:  " + ", ".join(f"{k} {v}" for k, v in c["transmitters"].items())
        + " (non-motor; from " + ", ".join(f"{k} {v}" for k, v in c["transmitter_sources"].items()) + ")",
        "leg neuropils: " + "; ".join(
            f"{leg} {d['motor_neurons']} MN / {d['local_interneurons']} local IN / {d['inter_leg_neurons_with_soma_here']} inter-leg"
            for leg, d in c["legs"].items()) + " (from " + ", ".join(f"{k} {v}" for k, v in c["neuropil_sources"].items()) + ")",
    ]
    if not c["legs"]:
        lines[-1] = "leg neuropils: none (no neuron has a leg neuropil)"
    return lines


def _wiring_lines(w: dict) -> list[str]:
    lines = [
        f"walker wiring: k_hops {w['k_hops']}, min_weight {w['min_weight']:g}, legs "
        + ", ".join(f"{k}={v}" for k, v in w["leg_neuropils"].items()),
    ]
    for leg, original in w["mirrored_legs"].items():
        lines.append(f"  mirrored: walker leg {leg}'s networks are a copy of leg {original}'s (same neurons, edges and "
                     "synapse counts; node ids negated); this assumes bilateral symmetry")
    lines.append(f"  {'network':<14}{'neuropil':<12}{'neurons':>8}{'MN':>5}{'IN':>5}{'edges':>7}{'synapses':>10}")
    for name, j in w["joints"].items():
        lines.append(f"  {name:<14}{j['neuropil']:<12}{j['neurons']:>8}{j['motor_neurons']:>5}{j['interneurons']:>5}"
                     f"{j['edges']:>7}{j['synapses']:>10,}" + (f"  (mirror of {j['mirror_of']})" if j["mirror_of"] else ""))
    co = w["coordination"]
    lines.append(f"  {'coordination':<14}{'(inter-leg)':<12}{co['neurons']:>8}{0:>5}{co['neurons']:>5}{co['edges']:>7}{co['synapses']:>10,}")
    ie = w["interface_edges"]
    lines.append(f"  interface edges: {ie['total']:,} (joint->coordination {ie['joint_to_coordination']:,}, "
                 f"coordination->joint {ie['coordination_to_joint']:,})")
    hk = w["hip_knee_edges"]
    hk_pairs = ", ".join(f"{k} {v}" for k, v in hk["pairs"].items())
    what = ("kept as one-tick delayed edges between each leg's hip and knee networks" if hk["mode"] == "delayed"
            else "dropped (--hip-knee delayed keeps them)")
    lines.append(f"  hip-knee edges ({hk['mode']}): {hk['edges']:,} ({hk['synapses']:,} synapses"
                 + (f": {hk_pairs}" if hk_pairs else "") + f"), {what}")
    d = w["dropped"]
    pairs = ", ".join(f"{k} {v}" for k, v in d.items() if "->" in k)
    lines.append(f"  left out: {d['joint_to_joint_edges']:,} joint-to-joint edges ({d['joint_to_joint_synapses']:,} synapses"
                 + (f": {pairs}" if pairs else "") + f"); {d['local_interneurons_beyond_k_hops']} local interneurons beyond "
                 f"{w['k_hops']} hops; {d['inter_leg_neurons_without_interface']} inter-leg neurons without interface edges")
    for name, j in w["joints"].items():
        lines.append(f"  {name} motor pools: " + ", ".join(f"{p} {n}" for p, n in j["motor_pools"].items()))
    return lines


def _text_summary(report: dict) -> str:
    lines = _connectome_lines(report["connectome"])
    if report.get("wiring") is not None:
        lines += ["", *_wiring_lines(report["wiring"])]
    if "statistics" in report:
        stats = report["statistics"]
        legs = list(stats["legs"])
        lines += ["", "per-leg statistics (neurons whose home is the leg) vs MANC standard_leg (STATS.md):",
                  f"  {'statistic':<36}{'MANC':>10}{'tol':>8}" + "".join(f"{leg:>12}" for leg in legs)]
        for key, target in stats["targets_manc_standard_leg"].items():
            values = "".join(f"{_fmt(stats['legs'][leg].get(key, float('nan'))):>12}" for leg in legs)
            lines.append(f"  {key:<36}{_fmt(target['value']):>10}{_fmt(target['tolerance']):>8}{values}")
    return "\n".join(lines)


def run_summary(args: argparse.Namespace) -> int:
    """Statistics first; a wiring that cannot be selected (no motor neurons, ...) is then a one-line error, exit 2."""
    connectome = _load(args)
    report: dict = {"connectome": connectome.summary(), "wiring": None}
    try:
        report["wiring"] = _wiring(args, connectome).summary()
        failure = None
    except UserError as error:
        failure = error
    if args.stats:
        report["statistics"] = _statistics(connectome)
    if failure is not None:
        report["wiring_error"] = str(failure)
    from decentral import strict_json

    print(strict_json.dumps(report, indent=2) if args.json else _text_summary(report), flush=True)
    if failure is not None:
        raise failure
    return 0


def run_synth(args: argparse.Namespace) -> int:
    from decentral.connectome import generate_synthetic_tables, write_synthetic_connectome

    if args.scale is not None:
        return _run_scaled_synth(args)
    args.legs = 2 if args.legs is None else args.legs
    out = write_synthetic_connectome(args.out, seed=args.seed, legs=args.legs, overwrite=args.force)
    tables = generate_synthetic_tables(args.seed, args.legs)
    strong = int((tables.connections["weight"] >= 5).sum())
    print(f"wrote SYNTHETIC connectome to {out}: {len(tables.neurons)} neurons, {len(tables.connections)} connections "
          f"({strong} with >= 5 synapses), {len(tables.roi_connections)} per-ROI rows (seed {args.seed}, {args.legs} legs)")
    return 0


def run_plot(args: argparse.Namespace) -> int:
    from decentral.connectome.plot import plot_wiring

    connectome = _load(args)
    wiring = _wiring(args, connectome)
    out = plot_wiring(wiring, args.out, view=args.view)
    print(f"wrote {args.view} view of {len(wiring.networks())} networks "
          f"({sum(s.n_nodes for s in wiring.networks().values())} neurons) to {out}")
    return 0


def _run_scaled_synth(args: argparse.Namespace) -> int:
    from decentral.connectome.synthetic_scaled import LEGS, check_scale, write_scaled_connectome

    if args.legs is not None and args.legs != LEGS:
        raise UserError(f"--legs {args.legs} with --scale: the scaled model always has {LEGS} legs (T1-T3)")
    tables = write_scaled_connectome(args.out, scale=check_scale(args.scale), seed=args.seed, overwrite=args.force)
    strong = int((tables.connections["weight"] >= 5).sum())
    print(f"wrote SYNTHETIC connectome to {args.out}: {len(tables.neurons):,} neurons, {len(tables.connections):,} "
          f"connections ({strong:,} with >= 5 synapses), {len(tables.roi_connections):,} per-ROI rows "
          f"(scale {tables.scale:g}, seed {args.seed}, {LEGS} legs)")
    return 0
