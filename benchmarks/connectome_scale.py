"""Connectome scale: load, summary, walker selection and controller build on MANC-sized tables.

    python benchmarks/connectome_scale.py [--sizes 0.125,0.25,0.5,1] [--config configs/large_selection.yaml]

For each size (a fraction of the full MANC: 1 = 23,460 neurons, ~3.2M weighted connections), the SYNTHETIC
scaled tables (`decentral.connectome.synthetic_scaled`, the neuPrint layout `decentral connectome synth`
writes) are generated into a temporary folder (each file written atomically; removed afterwards), then one
fresh Python process per size runs the chain and measures each stage:

- load: `load_connectome` (read and validate the three tables, threshold, annotate);
- summary: `Connectome.summary()` and its text, as `decentral connectome summary` prints it;
- selection: `select_walker_wiring` with the config's `connectome` settings, and the wiring's summary;
- build: `build_controller_spec` with the config's `brain` settings (one BrainRNN per joint + coordination).

Time is wall-clock per stage. Memory is the process's peak resident set (`resource.getrusage` ru_maxrss)
after each stage: a running maximum, so a stage's figure is the peak of the chain up to its end (the process
starts fresh for each size, after the imports, whose RSS is printed as `imports`). Generation runs in its own
process and is not part of the chain. The goal (issue 25): the chain <= 60 s and <= 4 GB at the full size,
with its cost growing about linearly in the number of edges (`s per M edges` should stay about flat).
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

DEFAULT_SIZES = "0.125,0.25,0.5,1"
GOAL_SECONDS, GOAL_BYTES = 60.0, 4e9


def _peak_rss_bytes() -> int:
    """Peak resident set of this process (ru_maxrss is KiB on Linux, bytes on macOS)."""
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return int(peak if sys.platform == "darwin" else peak * 1024)


def generate(folder: str, scale: float, seed: int) -> dict:
    from decentral.connectome.synthetic_scaled import write_scaled_connectome

    start = time.perf_counter()
    tables = write_scaled_connectome(folder, scale=scale, seed=seed)
    weights = tables.connections["weight"].to_numpy()
    return {"seconds": time.perf_counter() - start, "peak_rss": _peak_rss_bytes(), "neurons": len(tables.neurons),
            "connections": len(weights), "strong": int((weights >= 5).sum()),
            "roi_rows": len(tables.roi_connections),
            "megabytes": sum(p.stat().st_size for p in Path(folder).iterdir()) / 1e6}


def chain(folder: str, config_path: str) -> dict:
    from decentral.commands.connectome import _connectome_lines, _wiring_lines
    from decentral.config import load_config
    from decentral.connectome import load_connectome, select_walker_wiring
    from decentral.controller.build import build_controller_spec
    from decentral.assembly.parts import walker_options
    from envs.joint_walker.spec import AGENTS

    config = load_config(Path(config_path))
    cc = config.connectome
    obs_dims = {agent: walker_options(config).spec().obs_dim(agent) for agent in AGENTS}
    stages = {"imports": {"seconds": 0.0, "peak_rss": _peak_rss_bytes()}}

    def stage(name, fn):
        start = time.perf_counter()
        result = fn()
        stages[name] = {"seconds": time.perf_counter() - start, "peak_rss": _peak_rss_bytes()}
        return result

    connectome = stage("load", lambda: load_connectome(folder, min_weight=cc.min_weight))
    stage("summary", lambda: "\n".join(_connectome_lines(connectome.summary())))
    wiring = stage("selection", lambda: (lambda w: (w, "\n".join(_wiring_lines(w.summary()))))(
        select_walker_wiring(connectome, dict(cc.leg_neuropils), k_hops=cc.k_hops, min_weight=cc.min_weight,
                             mirror=cc.mirror, hip_knee=cc.hip_knee_edges))[0])
    spec = stage("build", lambda: build_controller_spec(config.brain, wiring, list(AGENTS), obs_dims))
    networks = {name: [sub.n_nodes, sub.n_edges] for name, sub in wiring.networks().items()}
    return {"stages": stages, "neurons": connectome.n_neurons, "edges": connectome.n_edges, "networks": networks,
            "interface_edges": len(wiring.interface_edges), "built_networks": len(spec.networks)}


def _child(mode: str, *args: str) -> dict:
    result = subprocess.run([sys.executable, __file__, f"--_{mode}", *args], capture_output=True, text=True, cwd=REPO)
    if result.returncode != 0:
        sys.exit(f"{mode} {' '.join(args)} failed:\n{result.stderr.strip()}")
    return json.loads(result.stdout.strip().splitlines()[-1])


def _sizes(text: str) -> list[float]:
    try:
        sizes = [float(part) for part in text.split(",") if part.strip()]
    except ValueError:
        sys.exit(f"--sizes {text!r}: expected comma-separated fractions of the full size, e.g. 0.125,1")
    if not sizes or any(not 0.02 <= s <= 1 for s in sizes):
        sys.exit(f"--sizes {text!r}: every size must be in [0.02, 1]")
    return sizes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sizes", default=DEFAULT_SIZES, help=f"fractions of the full MANC size (default {DEFAULT_SIZES})")
    parser.add_argument("--seed", type=int, default=0, help="generator seed (default 0)")
    parser.add_argument("--config", default=str(REPO / "configs" / "large_selection.yaml"),
                        help="config whose connectome (selection) and brain (build) settings are used; its "
                             "connectome.source is ignored (default configs/large_selection.yaml)")
    parser.add_argument("--_generate", nargs=3, help=argparse.SUPPRESS)
    parser.add_argument("--_chain", nargs=2, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args._generate:
        folder, scale, seed = args._generate
        print(json.dumps(generate(folder, float(scale), int(seed))))
        return
    if args._chain:
        print(json.dumps(chain(*args._chain)))
        return
    if not Path(args.config).is_file():
        sys.exit(f"--config {args.config}: no such file")
    sizes = _sizes(args.sizes)

    names = ("load", "summary", "selection", "build")
    print(f"config {Path(args.config).name} (selection and build settings), seed {args.seed}; SYNTHETIC scaled tables; "
          "time in s, peak RSS in MB = 1e6 bytes (running max of a fresh process)")
    header = (f"{'size':>6}{'neurons':>9}{'connections':>13}{'>=min_w':>10}{'gen s':>7}"
              + "".join(f"{n + ' s':>13}" for n in names) + f"{'chain s':>9}{'s/M edges':>10}"
              + f"{'imports MB':>11}" + "".join(f"{n + ' MB':>13}" for n in names))
    print(header, flush=True)
    rows = []
    for size in sizes:
        with tempfile.TemporaryDirectory(prefix="decentral-scale-") as tmp:
            gen = _child("generate", tmp, str(size), str(args.seed))
            run = _child("chain", tmp, args.config)
        st = run["stages"]
        total = sum(st[n]["seconds"] for n in names)
        per_m = total / (gen["connections"] / 1e6)
        rows.append((size, gen, run, total))
        print(f"{size:>6g}{gen['neurons']:>9,}{gen['connections']:>13,}{run['edges']:>10,}{gen['seconds']:>7.1f}"
              + "".join(f"{st[n]['seconds']:>13.2f}" for n in names) + f"{total:>9.1f}{per_m:>10.2f}"
              + f"{st['imports']['peak_rss'] / 1e6:>11,.0f}" + "".join(f"{st[n]['peak_rss'] / 1e6:>13,.0f}" for n in names),
              flush=True)
    print("\nselected networks (neurons, edges) and interface edges per size:")
    for size, _, run, _ in rows:
        nets = ", ".join(f"{name} {n:,}/{e:,}" for name, (n, e) in run["networks"].items())
        print(f"  {size:g}: {nets}; interface edges {run['interface_edges']:,}")
    size, gen, run, total = max(rows, key=lambda r: r[0])
    peak = run["stages"]["build"]["peak_rss"]
    verdict = "meets" if total <= GOAL_SECONDS and peak <= GOAL_BYTES else "misses"
    print(f"\nlargest size {size:g} ({gen['neurons']:,} neurons, {gen['connections']:,} connections): chain {total:.1f} s, "
          f"peak {peak / 1e9:.2f} GB -> {verdict} the goal (<= {GOAL_SECONDS:.0f} s, <= {GOAL_BYTES / 1e9:.0f} GB)")
    if len(rows) > 1:
        small = min(rows, key=lambda r: r[0])
        edge_ratio = gen["connections"] / small[1]["connections"]
        print(f"from size {small[0]:g} to {size:g}: connections x{edge_ratio:.1f}, chain time x{total / small[3]:.1f}")


if __name__ == "__main__":  # a user error: one line and exit 2, as under `decentral bench`
    from decentral.errors import run_main

    raise SystemExit(run_main("benchmarks/connectome_scale.py", lambda argv: main()))
