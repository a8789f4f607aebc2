"""Bring the kept run folders under benchmarks/results/ to the form `decentral.pretrained.strip_run_folder` writes
today (`decentral.pretrained.compact_run_folder`): the training curve thinned to the columns a kept run's readers
use (`decentral.pretrained.KEPT_METRICS_COLUMNS`, every row, each cell as logged) and gzip-compressed as
`metrics.csv.gz`, and the stripped checkpoints re-pickled with protocol 4 and their zip records deflated (issue 49:
kept runs were ~330 KB each, ~155-180 KB after the first conversion, which compressed the curve and deflated the
checkpoints, ~100 KB after the second). A kept run folder is one with `checkpoints/` and a `metrics.csv` or
`metrics.csv.gz`; run again, it finds nothing left to do.

    python benchmarks/results/compact_kept_runs.py [FOLDER ...]   (default: benchmarks/results)
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # run from a checkout without installing

from decentral.pretrained import compact_run_folder  # noqa: E402


def kept_run_folders(root: Path) -> list[Path]:
    found = {p.parent for name in ("metrics.csv", "metrics.csv.gz") for p in Path(root).rglob(name)}
    return sorted(folder for folder in found if (folder / "checkpoints").is_dir())


def main(argv: list[str]) -> int:
    roots = [Path(a) for a in argv] or [Path(__file__).resolve().parent]
    before = after = changed = 0
    folders = [folder for root in roots for folder in kept_run_folders(root)]
    for folder in folders:
        sizes = compact_run_folder(folder)
        changed += bool(sizes)
        before += sum(b for b, _ in sizes.values())
        after += sum(a for _, a in sizes.values())
    print(f"{len(folders)} kept run folders, {changed} converted: metrics and checkpoints {before / 1e6:.1f} MB -> "
          f"{after / 1e6:.1f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
