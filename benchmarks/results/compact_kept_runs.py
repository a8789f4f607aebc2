"""Bring the kept run folders under benchmarks/results/ to the form `decentral.pretrained.strip_run_folder` writes
today: `metrics.csv` gzip-compressed as `metrics.csv.gz` and the stripped checkpoints' zip records deflated
(`decentral.pretrained.compact_run_folder`; issue 49, kept runs were ~330 KB each). A kept run folder is one
with `checkpoints/` and a `metrics.csv`; run again, it finds nothing left to do.

    python benchmarks/results/compact_kept_runs.py [FOLDER ...]   (default: benchmarks/results)
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # run from a checkout without installing

from decentral.pretrained import compact_run_folder  # noqa: E402


def kept_run_folders(root: Path) -> list[Path]:
    return sorted(p.parent for p in Path(root).rglob("metrics.csv") if (p.parent / "checkpoints").is_dir())


def main(argv: list[str]) -> int:
    roots = [Path(a) for a in argv] or [Path(__file__).resolve().parent]
    before = after = 0
    folders = [folder for root in roots for folder in kept_run_folders(root)]
    for folder in folders:
        sizes = compact_run_folder(folder)
        before += sum(b for b, _ in sizes.values())
        after += sum(a for _, a in sizes.values())
    print(f"{len(folders)} kept run folders: metrics and checkpoints {before / 1e6:.1f} MB -> {after / 1e6:.1f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
