"""Per-iteration metrics: one row per iteration in `metrics.csv` and the same scalars in TensorBoard."""

from __future__ import annotations

import csv
from pathlib import Path

from decentral.io import atomic_write_text


class MetricsLogger:
    """Appends rows to `metrics.csv` (columns fixed by the first row) and mirrors them to TensorBoard."""

    def __init__(self, run_dir: Path, tensorboard: bool = True) -> None:
        self.path = Path(run_dir) / "metrics.csv"
        self.columns: list[str] | None = None
        self.writer = None
        if tensorboard:
            from torch.utils.tensorboard import SummaryWriter

            self.writer = SummaryWriter(log_dir=str(Path(run_dir) / "tensorboard"), flush_secs=10)
        if self.path.exists():
            with self.path.open() as f:
                header = f.readline().strip()
            self.columns = header.split(",") if header else None

    def truncate_after(self, iteration: int) -> None:
        """On resume, drop rows logged after the checkpoint so the CSV has each iteration once."""
        if not self.path.exists():
            return
        with self.path.open() as f:
            rows = list(csv.reader(f))
        if not rows:
            return
        header, body = rows[0], rows[1:]
        kept = [r for r in body if r and int(r[0]) <= iteration]
        lines = [",".join(header)] + [",".join(r) for r in kept]
        atomic_write_text(self.path, "\n".join(lines) + "\n")

    def log(self, row: dict[str, float]) -> None:
        if self.columns is None:
            self.columns = list(row)
            atomic_write_text(self.path, ",".join(self.columns) + "\n")
        elif any(column not in self.columns for column in row):
            self._add_columns([column for column in row if column not in self.columns])
        with self.path.open("a") as f:
            f.write(",".join(_fmt(row.get(c, "")) for c in self.columns) + "\n")
        if self.writer is not None:
            step = int(row["iteration"])
            for key, value in row.items():
                if key != "iteration" and isinstance(value, (int, float)) and value == value:
                    self.writer.add_scalar(key.replace(".", "/"), value, step)

    def _add_columns(self, new: list[str]) -> None:
        """A resumed run logs columns its metrics.csv lacks (written by an older version): add them, empty in the
        rows already there, so that no figure is dropped."""
        with self.path.open() as f:
            rows = list(csv.reader(f))
        self.columns = self.columns + new
        lines = [",".join(self.columns)] + [",".join(r + [""] * len(new)) for r in rows[1:] if r]
        atomic_write_text(self.path, "\n".join(lines) + "\n")

    def text(self, tag: str, text: str, step: int) -> None:
        if self.writer is not None:
            self.writer.add_text(tag, text, step)

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()


def check_metrics_file(path: Path) -> None:
    """Before a resume writes anything: every row of `metrics.csv` starts with an iteration number (a damaged
    row would otherwise fail `truncate_after` after config.yaml was rewritten)."""
    from decentral.errors import UserError

    path = Path(path)
    if not path.exists():
        return
    try:
        with path.open(newline="") as f:
            rows = list(csv.reader(f))
    except (OSError, UnicodeDecodeError, csv.Error) as error:
        raise UserError(f"{path} cannot be read ({type(error).__name__}: {str(error)[:200]}); restore it or move "
                        f"it away to resume without the earlier rows") from None
    if rows and (not rows[0] or rows[0][0] != "iteration"):
        raise UserError(f"{path} does not start with its header (`iteration,...`); restore it or move it away to "
                        f"resume without the earlier rows")
    for line, row in enumerate(rows[1:], start=2):
        if row and not row[0].strip().isdigit():
            raise UserError(f"{path} line {line} is not a metrics row (first field {row[0][:50]!r}, expected an "
                            f"iteration number); fix or delete that line, then resume again")


def _fmt(value) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)
